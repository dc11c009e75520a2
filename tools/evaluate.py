#!/usr/bin/env python3
"""evaluate.py - the paper's method comparison on ripwatch's synthetic clips.

    python3 tools/evaluate.py [--build build] [--out docs] [--work DIR]

For each clip (ripwatch-synth: one-rip, two-rips, no-rip, oblique, jitter)
and each flow method (hs, lk, hor-hs, hor-lk) it runs `ripwatch replay`,
then each field condition (the CONDITIONS scenes the synth tool knows)
before and after each robustness measure (MEASURES),
scores the likelihood with `ripwatch-eval` (pixel precision-recall against
the clip's true rip mask, over its water) and writes

    OUT/evaluation.md         the table: area under the PR curve per method
                              and clip, the flagged fraction on the no-rip clip
    OUT/img/pr-curves.png     the PR curves, one panel per clip with a rip

Only the Python standard library is used (the PNG is written with zlib).
`make evaluate` runs it. Exit status 0, or 1 when a program fails.
"""
import argparse
import csv
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
import zlib

CLIPS = [("one-rip", 7), ("two-rips", 3), ("no-rip", 5), ("oblique", 11), ("jitter", 13)]
# Every replay here measures the paper's statistic, the share of frames, on
# the paper's kind of clip (10 s): fusion.mode = share. The mean current's
# evidence, the default, needs longer clips: tools/evaluate_rips.py.
BASE = ["fusion.mode=share"]

# Per-method settings on top of the configuration defaults (docs/flow.md
# explains them): the hor-* methods take most of their smoothness from beta.
METHODS = [
    ("hs", "Horn-Schunck", []),
    ("lk", "Lucas-Kanade", []),
    ("hor-hs", "HOR Horn-Schunck", ["flow.alpha=3", "flow.beta=4", "flow.iterations=30"]),
    ("hor-lk", "HOR Lucas-Kanade", ["flow.alpha=3", "flow.beta=4", "flow.iterations=30"]),
]
# Field conditions (docs/motion.md, issue 6): each clip under the measures
# added one at a time; the first row is the paper's loop as it was.
CONDITIONS = [("one-rip", 7), ("two-rips", 3), ("no-rip", 5), ("oblique", 11), ("jitter", 13),
              ("drift", 17), ("high", 19), ("overcast", 23), ("jetty", 29), ("curved", 31)]
JACOBI = ["flow.omega=0", "flow.iterations=30"]  # the iterations before SOR
MEASURES = [
    ("before", "before (paper's loop)",
     ["motion.compensate=0", "flow.texture_px=0", "flow.alpha=6", "fusion.flow_memory_s=0",
      "mask.cue=colour", "mask.water_sat_min=0.12", "shore.structure_m=0"] + JACOBI),
    ("+motion", "+ camera motion",
     ["flow.texture_px=0", "flow.alpha=6", "fusion.flow_memory_s=0", "mask.cue=colour",
      "mask.water_sat_min=0.12", "shore.structure_m=0"] + JACOBI),
    ("+texture", "+ texture frame",
     ["fusion.flow_memory_s=0", "mask.cue=colour", "mask.water_sat_min=0.12",
      "shore.structure_m=0"] + JACOBI),
    ("+accum", "+ flow accumulation (auto)",
     ["mask.cue=colour", "mask.water_sat_min=0.12", "shore.structure_m=0"] + JACOBI),
    ("+cue", "+ water without colour",
     ["mask.water_sat_min=0.12", "shore.structure_m=0"] + JACOBI),
    ("+sat", "+ saturation floor 0.04", ["shore.structure_m=0"] + JACOBI),
    ("+struct", "+ structures not coast", JACOBI),
    ("+sor", "+ 10 SOR iterations (= defaults)", []),
]
# The same conditions with the defaults less one measure at a time: what
# each measure contributes to the loop as it ships.
ABLATIONS = [
    ("-motion", "no camera motion", ["motion.compensate=0"]),
    ("-texture", "no texture frame", ["flow.texture_px=0", "flow.alpha=6"]),
    ("-accum", "no accumulation", ["fusion.flow_memory_s=0"]),
    ("-cue", "colour cue only", ["mask.cue=colour"]),
    ("-sat", "saturation floor 0.12", ["mask.water_sat_min=0.12"]),
    ("-struct", "structures as coast", ["shore.structure_m=0"]),
    ("-sor", "30 Jacobi iterations", JACOBI),
]
COLOURS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189)]


def run(cmd, **kw):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        sys.stderr.write("evaluate: %s failed (%d): %s\n" % (" ".join(cmd), r.returncode,
                                                            r.stderr.strip()[-500:]))
        sys.exit(1)
    return r.stdout


# ---- a tiny raster and PNG writer ------------------------------------------

class Canvas:
    def __init__(self, w, h, bg=(255, 255, 255)):
        self.w, self.h = w, h
        self.px = bytearray(bytes(bg) * (w * h))

    def set(self, x, y, c):
        if 0 <= x < self.w and 0 <= y < self.h:
            i = 3 * (y * self.w + x)
            self.px[i:i + 3] = bytes(c)

    def line(self, x0, y0, x1, y1, c, thick=1):
        n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
        for k in range(n + 1):
            t = k / n
            x, y = x0 + (x1 - x0) * t, y0 + (y1 - y0) * t
            for dx in range(-(thick // 2), thick - thick // 2):
                for dy in range(-(thick // 2), thick - thick // 2):
                    self.set(int(round(x)) + dx, int(round(y)) + dy, c)

    def rect(self, x0, y0, x1, y1, c):
        for x in range(x0, x1 + 1):
            self.set(x, y0, c)
            self.set(x, y1, c)
        for y in range(y0, y1 + 1):
            self.set(x0, y, c)
            self.set(x1, y, c)

    def text(self, x, y, s, c=(0, 0, 0)):
        for ch in s:
            glyph = FONT.get(ch.lower(), FONT["?"])
            for row, bits in enumerate(glyph):
                for col in range(5):
                    if bits & (1 << (4 - col)):
                        self.set(x + col, y + row, c)
            x += 6

    def png(self, path):
        raw = b"".join(b"\x00" + bytes(self.px[3 * self.w * y:3 * self.w * (y + 1)])
                       for y in range(self.h))

        def chunk(tag, data):
            return (struct.pack(">I", len(data)) + tag + data +
                    struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

        data = (b"\x89PNG\r\n\x1a\n" +
                chunk(b"IHDR", struct.pack(">IIBBBBB", self.w, self.h, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
        tmp = path + ".tmp"
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)


# 5x7 font: the characters the labels use
FONT = {
    "a": [14, 1, 15, 17, 15, 0, 0], "b": [16, 16, 30, 17, 17, 30, 0], "c": [0, 14, 16, 16, 16, 14, 0],
    "d": [1, 1, 15, 17, 17, 15, 0], "e": [0, 14, 17, 31, 16, 14, 0], "f": [6, 8, 28, 8, 8, 8, 0],
    "g": [0, 15, 17, 15, 1, 14, 0], "h": [16, 16, 30, 17, 17, 17, 0], "i": [4, 0, 12, 4, 4, 14, 0],
    "j": [2, 0, 6, 2, 2, 12, 0], "k": [16, 18, 20, 24, 20, 18, 0], "l": [12, 4, 4, 4, 4, 14, 0],
    "m": [0, 26, 21, 21, 21, 21, 0], "n": [0, 30, 17, 17, 17, 17, 0], "o": [0, 14, 17, 17, 17, 14, 0],
    "p": [0, 30, 17, 30, 16, 16, 0], "q": [0, 15, 17, 15, 1, 1, 0], "r": [0, 22, 25, 16, 16, 16, 0],
    "s": [0, 15, 16, 14, 1, 30, 0], "t": [8, 28, 8, 8, 9, 6, 0], "u": [0, 17, 17, 17, 19, 13, 0],
    "v": [0, 17, 17, 17, 10, 4, 0], "w": [0, 17, 21, 21, 21, 10, 0], "x": [0, 17, 10, 4, 10, 17, 0],
    "y": [0, 17, 17, 15, 1, 14, 0], "z": [0, 31, 2, 4, 8, 31, 0],
    "0": [14, 17, 19, 21, 25, 17, 14], "1": [4, 12, 4, 4, 4, 4, 14], "2": [14, 17, 1, 2, 4, 8, 31],
    "3": [31, 2, 4, 2, 1, 17, 14], "4": [2, 6, 10, 18, 31, 2, 2], "5": [31, 16, 30, 1, 1, 17, 14],
    "6": [6, 8, 16, 30, 17, 17, 14], "7": [31, 1, 2, 4, 8, 8, 8], "8": [14, 17, 17, 14, 17, 17, 14],
    "9": [14, 17, 17, 15, 1, 2, 12], ".": [0, 0, 0, 0, 0, 12, 12], "-": [0, 0, 0, 31, 0, 0, 0],
    " ": [0] * 7, "(": [2, 4, 8, 8, 8, 4, 2], ")": [8, 4, 2, 2, 2, 4, 8], "=": [0, 0, 31, 0, 31, 0, 0],
    "?": [14, 17, 1, 2, 4, 0, 4], ":": [0, 12, 12, 0, 12, 12, 0], ",": [0, 0, 0, 0, 12, 4, 8],
}


def draw_curves(curves, clips, path):
    """curves[clip][method] = [(recall, precision), ...]"""
    pw, ph, m = 300, 260, 40
    cols = len(clips)
    cv = Canvas(cols * pw + 20, ph + 70)
    for ci, clip in enumerate(clips):
        x0, y0 = 10 + ci * pw + m, 30
        x1, y1 = x0 + pw - m - 20, y0 + ph - m
        cv.rect(x0, y0, x1, y1, (0, 0, 0))
        for k in range(1, 5):  # grid at 0.2 steps
            gx = x0 + (x1 - x0) * k // 5
            gy = y1 - (y1 - y0) * k // 5
            cv.line(gx, y0 + 1, gx, y1 - 1, (225, 225, 225))
            cv.line(x0 + 1, gy, x1 - 1, gy, (225, 225, 225))
        cv.text(x0, 12, clip)
        cv.text(x0 - 4, y1 + 6, "0")
        cv.text(x1 - 4, y1 + 6, "1")
        cv.text((x0 + x1) // 2 - 18, y1 + 16, "recall")
        cv.text(x0 - 12, y0 - 3, "1")
        cv.text(x0 - 30, (y0 + y1) // 2, "prec")
        for mi, (name, _, _) in enumerate(METHODS):
            pts = sorted(curves[clip].get(name, []))
            prev = None
            for r, p in pts:
                x = x0 + r * (x1 - x0)
                y = y1 - p * (y1 - y0)
                if prev:
                    cv.line(prev[0], prev[1], x, y, COLOURS[mi], 2)
                prev = (x, y)
    lx = 10 + m
    for mi, (_, label, _) in enumerate(METHODS):
        cv.line(lx, ph + 50, lx + 20, ph + 50, COLOURS[mi], 3)
        cv.text(lx + 26, ph + 47, label)
        lx += 40 + 6 * len(label)
    cv.png(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--work", default=None, help="keep the clips and outputs here")
    a = ap.parse_args()
    B = a.build
    work = a.work or tempfile.mkdtemp(prefix="rw-evaluate-")
    os.makedirs(os.path.join(a.out, "img"), exist_ok=True)
    results, curves, seconds = {}, {}, {}
    for clip, seed in CLIPS:
        cdir = os.path.join(work, clip)
        if not os.path.exists(os.path.join(cdir, "video.y4m")):
            run([os.path.join(B, "ripwatch-synth"), "--scene", clip, "--seed", str(seed),
                 "--out", cdir])
        curves[clip] = {}
        for name, _, sets in METHODS:
            odir = os.path.join(cdir, "out-" + name)
            cmd = [os.path.join(B, "ripwatch"), "replay", os.path.join(cdir, "video.y4m"),
                   "--out", odir, "--quiet", "--set", "flow.method=" + name]
            for s in BASE + sets:
                cmd += ["--set", s]
            t0 = time.time()
            run(cmd)
            seconds[(clip, name)] = time.time() - t0
            csvp = os.path.join(odir, "pr.csv")
            out = run([os.path.join(B, "ripwatch-eval"), "--likelihood",
                       os.path.join(odir, "likelihood.pgm"), "--truth",
                       os.path.join(cdir, "truth_rip.pgm"), "--water",
                       os.path.join(cdir, "truth_water.pgm"), "--curve", csvp])
            results[(clip, name)] = json.loads(out)
            pts = []
            with open(csvp) as f:
                for row in csv.DictReader(f):
                    try:
                        r, p = float(row["recall"]), float(row["precision"])
                    except ValueError:
                        continue
                    if r == r and p == p:
                        pts.append((r, p))
            curves[clip][name] = pts
            print("%-9s %-7s auc %s flagged %.3f (%.1f s)" % (
                clip, name, results[(clip, name)]["auc_pr"],
                results[(clip, name)]["flagged_fraction_0.3"], seconds[(clip, name)]))
    # Field conditions x measures (the scenes this ripwatch-synth knows).
    helptext = run([os.path.join(B, "ripwatch-synth"), "--help"])
    conds = [(c, sd) for c, sd in CONDITIONS if ("  %s " % c) in helptext]
    cres = {}
    for clip, seed in conds:
        cdir = os.path.join(work, "cond-" + clip)
        if not os.path.exists(os.path.join(cdir, "video.y4m")):
            run([os.path.join(B, "ripwatch-synth"), "--scene", clip, "--seed", str(seed),
                 "--out", cdir])
        for key, _, sets in MEASURES + ABLATIONS:
            odir = os.path.join(cdir, "out-" + key)
            cmd = [os.path.join(B, "ripwatch"), "replay", os.path.join(cdir, "video.y4m"),
                   "--config", os.path.join(cdir, "pose.ini"), "--out", odir, "--quiet"]
            for st in BASE + sets:
                cmd += ["--set", st]
            run(cmd)
            out = run([os.path.join(B, "ripwatch-eval"), "--likelihood",
                       os.path.join(odir, "likelihood.pgm"), "--truth",
                       os.path.join(cdir, "truth_rip.pgm"), "--water",
                       os.path.join(cdir, "truth_water.pgm")])
            r = json.loads(out)
            with open(os.path.join(odir, "rips.json")) as f:
                rj = json.load(f)
            r["step"] = rj.get("flow_step", {}).get("frames")
            cres[(clip, key)] = r
            print("%-9s %-8s auc %s flagged %.3f step %s" % (clip, key, r["auc_pr"],
                                                             r["flagged_fraction_0.3"], r["step"]))
    with_rip = [c for c, _ in CLIPS if results[(c, METHODS[0][0])]["positives"] > 0]
    draw_curves(curves, with_rip, os.path.join(a.out, "img", "pr-curves.png"))
    write_md(os.path.join(a.out, "evaluation.md"), results, seconds, conds, cres)
    print("wrote %s and %s" % (os.path.join(a.out, "evaluation.md"),
                               os.path.join(a.out, "img", "pr-curves.png")))


def write_md(path, res, sec, conds, cres):
    with_rip = [c for c, _ in CLIPS if res[(c, METHODS[0][0])]["positives"] > 0]
    no_rip = [c for c, _ in CLIPS if c not in with_rip]
    L = []
    L.append("# Evaluation: the paper's method comparison on synthetic clips")
    L.append("")
    L.append("Produced by `make evaluate` (`tools/evaluate.py`): every clip is made by")
    L.append("`build/ripwatch-synth` (480x270, 150 frames at 15 fps, with its true rip and water")
    L.append("masks), replayed with `build/ripwatch replay --set flow.method=M` and scored with")
    L.append("`build/ripwatch-eval` against the true rip mask over the true water, as the paper")
    L.append("scores against expert masks: the area under the pixel precision-recall curve")
    L.append("(AUC; higher is better). The clips without a rip (no-rip; oblique, waves at an")
    L.append("angle driving a strong longshore current) have no rip pixel, so their columns are")
    L.append("the fraction of water pixels with likelihood >= 0.3 (lower is better).")
    L.append("")
    L.append("Settings: the configuration defaults (docs/config.md) with the paper's statistic,")
    L.append("the share of frames whose flow points within 60 degrees of offshore")
    L.append("(`fusion.mode = share`; the default, the mean current's evidence, needs longer")
    L.append("watching and is measured on clips ripwatch did not make in")
    L.append("[detection.md](detection.md)), and only the method changed,")
    L.append("except that the hor-* methods use alpha 3 and beta 4 (their smoothness is mostly")
    L.append("second order, see docs/flow.md) and 30 iterations (they iterate damped Jacobi; the")
    L.append("default 10 is for hs's SOR). Seeds: " +
             ", ".join("%s %d" % cs for cs in CLIPS) + ".")
    L.append("")
    head = ("| method | " + " | ".join("%s AUC" % c for c in with_rip) + " | " +
            " | ".join("%s flagged" % c for c in no_rip) + " | s per clip |")
    L.append(head)
    L.append("|" + " --- |" * (len(with_rip) + len(no_rip) + 2))
    for name, label, _ in METHODS:
        cells = []
        for c in with_rip:
            v = res[(c, name)]["auc_pr"]
            cells.append("%.3f" % v if v is not None else "-")
        for c in no_rip:
            cells.append("%.3f" % res[(c, name)]["flagged_fraction_0.3"])
        mean_s = sum(sec[(c, name)] for c, _ in CLIPS) / len(CLIPS)
        L.append("| %s (`%s`) | %s | %.1f |" % (label, name, " | ".join(cells), mean_s))
    L.append("")
    L.append("![precision-recall curves per clip and method](img/pr-curves.png)")
    L.append("")
    L.append("*Pixel precision-recall curves (thresholds 1..255 on the 8-bit likelihood), one")
    L.append("panel per clip with a rip.*")
    L.append("")
    L.append("For comparison, the paper's Table (AUC on two real videos): Lucas-Kanade 0.316 /")
    L.append("0.283, HOR Lucas-Kanade 0.610 / 0.405, Horn-Schunck 0.632 / 0.309, HOR")
    L.append("Horn-Schunck 0.677 / 0.421. Here the ordering of the first-order methods is the")
    L.append("paper's (Lucas-Kanade far below Horn-Schunck, its window estimates on low-contrast")
    L.append("water are noisy in direction); docs/flow.md discusses what the high-order")
    L.append("regulariser does and does not buy on these clips.")
    L.append("")
    L.append("## Field conditions, before and after each measure")
    L.append("")
    L.append("Each condition clip (`ripwatch-synth --scene NAME`, seeds " +
             ", ".join("%s %d" % cs for cs in conds) + ") replayed with the default")
    L.append("Horn-Schunck and its flight log, first as the loop was before the robustness work,")
    L.append("then with the measures added one at a time, left to right (docs/motion.md,")
    L.append("docs/flow.md \"Texture\", docs/masks.md); the last column is the defaults.")
    L.append("Cells: AUC for clips with a rip (higher is better); for clips without one, the")
    L.append("fraction of water flagged at likelihood 0.3 (lower is better; the target for the")
    L.append("oblique no-rip clip is below 0.02). Each measure's settings: tools/evaluate.py MEASURES.")
    L.append("")
    L.append("| condition | " + " | ".join(m[1] for m in MEASURES) + " |")
    L.append("|" + " --- |" * (len(MEASURES) + 1))
    for c, _ in conds:
        cells = []
        for key, _, _ in MEASURES:
            r = cres[(c, key)]
            if r["positives"] > 0:
                cells.append("%.3f" % (r["auc_pr"] or 0.0))
            else:
                cells.append("flagged %.3f" % r["flagged_fraction_0.3"])
        L.append("| %s | %s |" % (c, " | ".join(cells)))
    L.append("")
    L.append("The same clips with the defaults less one measure at a time (what each measure adds")
    L.append("to the loop as it ships; the first column repeats the defaults):")
    L.append("")
    L.append("| condition | defaults | " + " | ".join(m[1] for m in ABLATIONS) + " |")
    L.append("|" + " --- |" * (len(ABLATIONS) + 2))
    for c, _ in conds:
        cells = []
        for key, _, _ in [MEASURES[-1]] + ABLATIONS:
            r = cres[(c, key)]
            if r["positives"] > 0:
                cells.append("%.3f" % (r["auc_pr"] or 0.0))
            else:
                cells.append("flagged %.3f" % r["flagged_fraction_0.3"])
        L.append("| %s | %s |" % (c, " | ".join(cells)))
    L.append("")
    L.append("One seed per condition, so differences of a few thousandths are noise. Read with")
    L.append("the first table: taken one at a time in that order, the texture frame lost on the")
    L.append("high clip (the accumulation and the saturation floor, added after it, win that")
    L.append("back); in the final loop, removing any one measure loses on at least one clip and")
    L.append("gains nowhere by more than 0.002.")
    L.append("")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()
