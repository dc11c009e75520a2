#!/usr/bin/env python3
"""evaluate_rips.py - rip detection on scenes ripwatch did not make.

    python3 tools/evaluate_rips.py [--build build] [--out docs] [--work DIR] [--reuse]
                                   [--scenes a,b,...] [--seeds 1,2] [--configs a,b]
                                   [--frames N] [--json FILE] [--no-doc] [--no-long]

Each scene of the independent renderer (build/ripwatch-surf: 960x540 at 30
frames/s, docs/surf.md) is rendered once and replayed by `ripwatch replay`
with its camera pose under each configuration of CONFIGS. Per run:

  auc        area under the pixel precision-recall curve of likelihood.pgm
             against the clip's true rip mask, over its water (ripwatch-eval)
  on / off   rip regions at the end of the clip whose centroid lies on a rip
             (within ON_PX input pixels of the true mask at 960 wide, 2 % of
             the width) / elsewhere
  alerts     alerts raised during the clip (rips.json), on / off the rip, and
             the first on-rip alert's time after the rip's onset
  current    the on-rip region's mean offshore current and its uncertainty
             against the true current over the region's own pixels, absolute
             and less the water along the shore (region_truth), and the
             truth mask's mean

and over the scenes without a rip the false alarms: regions and alerts per
km^2 of sea in view per hour. LONG adds clips rendered longer, for the time
from a rip's onset to its first alert at the live default window; HELDOUT a
seed of every scene that nothing was tuned on; WATCH three 5-minute watches
without a rip at the live window, the renderer piped into the replay. With the
page, the straight scene's pictures go to OUT/img (halved, tools/pngscale.py).
--reuse keeps the clips (their videos too) and the replays already in --work
(same binaries only) and runs only what is missing.
Writes OUT/detection.md (the tables; the prose before them is in the TEXT
dict below, the prose after them in tools/detection_notes.md, written by
hand from the numbers, so the page is regenerated whole) and the numbers as
JSON (--json, default BUILD/detection.json).
Only the Python standard library. `make evaluate` runs it.
"""
import argparse
import concurrent.futures
import functools
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

ON_PX = 20  # input pixels at 960 wide (2 % of the width; scaled with it)
# 60 s clips: the evidence's kernel reaches a quarter of the record, which
# must pass a swell period for the orbital motion to cancel (docs/evidence.md)
FRAMES = 1800
SCENES = [("straight", 1), ("two", 1), ("oblique", 1), ("weak", 1), ("onset", 1),
          ("nadir", 1), ("glint", 1), ("overcast", 1),
          ("calm", 1), ("calm", 2), ("calm", 3), ("longshore", 1), ("longshore", 2),
          ("longshore", 3)]
# (scene, seed, frames, extra --set, label): the onset scene 90 s long, with
# the live default window (ripwatch run: 60 s when fusion.window_s is 0)
LONG = [("onset", 1, 2700, ["fusion.window_s=60"], "onset, 90 s, window 60 s (the live default)")]
LONG_CONFIGS = ("share", "current")
# Controls: scenes with renderer options (counted with the scenes without a
# rip when their truth has no rip pixel): straight's channel without its rip
CONTROLS = [("straight", 1, ["--rip-scale", "0"], "rip0")]
# A held-out seed: the defaults were chosen on SCENES' seeds; these clips
# were rendered after the choice, and nothing was tuned on them
HELDOUT_SEED = 4
HELDOUT = [(n, HELDOUT_SEED, [], "") for n in ("straight", "two", "oblique", "weak", "onset",
                                             "nadir", "glint", "overcast", "calm", "longshore")] + \
    [("straight", HELDOUT_SEED, ["--rip-scale", "0"], "rip0")]
HELDOUT_CONFIGS = ("share", "current", "w960")
# Long watches without a rip, for the false-alarm rate: 5 minutes each with
# the live default window, the default only; rendered straight into the
# replay (a pipe: 9000 frames at 960x540 would be 7 GB of Y4M)
WATCH_FRAMES = 9000
WATCH = [("calm", 5, [], ""), ("longshore", 5, [], ""), ("straight", 5, ["--rip-scale", "0"], "rip0")]
WATCH_SETS = ["fusion.window_s=60"]
PICTURE_SCENE = ("straight", 1, "current")
CONFIGS = [
    ("share", "the paper's share of frames (fusion.mode = share)", ["fusion.mode=share"]),
    ("current", "the mean current's evidence relative to the water along the shore "
     "(fusion.mode = current, fusion.relative = 1: the default's choice with a pose)",
     ["fusion.mode=current", "fusion.relative=1"]),
    ("absolute", "the mean current's own evidence (fusion.relative = 0)",
     ["fusion.mode=current", "fusion.relative=0"]),
    ("nofoam", "the default without foam as a tracer (fusion.foam = 0)",
     ["fusion.mode=current", "fusion.foam=0"]),
    ("w960", "the default at a 960-pixel working size (input.max_side = 960: what "
     "run.calibrate_max_side = 960 lets a fast board choose)",
     ["fusion.mode=current", "fusion.relative=1", "input.max_side=960"]),
]


def run(cmd, **kw):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        sys.stderr.write("evaluate_rips: %s failed (%d): %s\n" % (" ".join(cmd), r.returncode,
                                                                 r.stderr.strip()[-800:]))
        sys.exit(1)
    return r


def read_pgm(path):
    raw = open(path, "rb").read()
    parts = raw.split(maxsplit=4)
    w, h = int(parts[1]), int(parts[2])
    return w, h, raw[len(raw) - w * h:]


def truth_points(path):
    w, h, pix = read_pgm(path)
    pts = [(i % w, i // w) for i in range(w * h) if pix[i] >= 128]
    return w, h, pix, pts


def near_truth(x, y, w, h, pix, pts, r):
    xi, yi = int(round(x)), int(round(y))
    if 0 <= xi < w and 0 <= yi < h and pix[yi * w + xi] >= 128:
        return True
    r2 = r * r
    return any((px - x) ** 2 + (py - y) ** 2 <= r2 for px, py in pts)


def read_pfm3(path):
    """A colour PFM (ripwatch-surf's truth files): w, h and its floats, top
    row first, 3 per pixel; ValueError when it is not one or is cut short."""
    import array
    raw = open(path, "rb").read()
    head, pos = [], 0
    while len(head) < 4:  # "PF", width, height, scale: whitespace-separated
        while pos < len(raw) and raw[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while end < len(raw) and not raw[end:end + 1].isspace():
            end += 1
        head.append(raw[pos:end])
        pos = end
    pos += 1  # the single whitespace after the scale
    if head[0] != b"PF":
        raise ValueError("%s: not a colour PFM" % path)
    w, h, scale = int(head[1]), int(head[2]), float(head[3])
    if len(raw) - pos != 12 * w * h:
        raise ValueError("%s: %d bytes of data for %dx%d" % (path, len(raw) - pos, w, h))
    data = array.array("f")
    data.frombytes(raw[pos:])
    if (scale < 0) != (sys.byteorder == "little"):
        data.byteswap()
    rows = [data[(h - 1 - y) * 3 * w:(h - y) * 3 * w] for y in range(h)]
    return w, h, [v for row in rows for v in row]


def region_pixels(lik, w, h, region, level):
    """The pixels of a region: the 8-connected set of likelihood >= level
    inside its bounding box that holds the most of them (the regions are
    found at the working size; likelihood.pgm is the input's)."""
    x0, y0, x1, y1 = region["bbox_px"]
    seen, best = set(), []
    for y in range(max(0, y0), min(h, y1 + 1)):
        for x in range(max(0, x0), min(w, x1 + 1)):
            if (x, y) in seen or lik[y * w + x] < level:
                continue
            comp, stack = [], [(x, y)]
            seen.add((x, y))
            while stack:
                cx, cy = stack.pop()
                comp.append((cx, cy))
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        nx, ny = cx + dx, cy + dy
                        if (x0 <= nx <= x1 and y0 <= ny <= y1 and 0 <= nx < w and 0 <= ny < h
                                and (nx, ny) not in seen and lik[ny * w + nx] >= level):
                            seen.add((nx, ny))
                            stack.append((nx, ny))
            if len(comp) > len(best):
                best = comp
    return best


def clip_amplitude(rips, rip):
    """A rip's mean amplitude (its onset, its pulsation) over the record as
    the replay weighs it: every frame alike, or decayed by fusion.window_s
    (the weight of a frame `age` frames old (1 - 2^-s)^age, 2^s the power of
    two at or below the window in frames, as rw_window_shift)."""
    amp = (rip.get("amplitude_per_frame") or [1.0])[:max(1, rips["input"]["frames"])]
    win = rips["parameters"].get("fusion", {}).get("window_s", 0) or 0
    if win <= 0:
        return sum(amp) / len(amp)
    n = int(win * rips["input"]["fps"] + 0.5)
    k = 0
    while (1 << (k + 1)) <= n and k < 24:
        k += 1
    q = 1 - 2.0 ** -max(k, 1)
    wts = [q ** (len(amp) - 1 - i) for i in range(len(amp))]
    return sum(a * x for a, x in zip(amp, wts)) / sum(wts)


@functools.lru_cache(maxsize=2)
def clip_truth(clip):
    """A clip's truth_current.pfm and truth_ground.pfm (w, h and their
    floats) and the sea binned on 1 m of ground: per row (y) the running sums
    of area and area x offshore current along x, so a stretch along the shore
    is two lookups; read once for every replay of the clip. None without
    the files."""
    cpath, gpath = (os.path.join(clip, f) for f in ("truth_current.pfm", "truth_ground.pfm"))
    if not (os.path.exists(cpath) and os.path.exists(gpath)):
        return None
    w, h, cur = read_pfm3(cpath)
    _, _, gnd = read_pfm3(gpath)
    bins = {}
    for k in range(0, 3 * w * h, 3):
        a = cur[k + 2]
        if a > 0:
            row = bins.setdefault(int(math.floor(gnd[k + 1])), {})
            b = row.setdefault(int(math.floor(gnd[k])), [0.0, 0.0])
            b[0] += a
            b[1] += a * cur[k]
    runs = {}
    for ry, row in bins.items():
        x0, x1 = min(row), max(row)
        ca, cv = [0.0], [0.0]
        for bx in range(x0, x1 + 1):
            b = row.get(bx, (0.0, 0.0))
            ca.append(ca[-1] + b[0])
            cv.append(cv[-1] + b[1])
        runs[ry] = (x0, x1, ca, cv)
    return w, h, cur, gnd, runs


def region_truth(clip, out, rips, region, scene):
    """The true current under a region (truth_current.pfm, truth_ground.pfm),
    weighted as the product weighs it (each of the region's pixels alike),
    times the clip's amplitude of the rip nearest to it (clip_amplitude):
      m_s         the mean offshore current over the region's pixels;
      excess_m_s  the mean over them of each pixel's current less its
                  reference as fusion.relative takes it: the water
                  rel_exclude_m to rel_reach_m along the shore on each side
                  at the pixel's own distance offshore (1 m rows of the
                  ground), both sides needed, each a quarter covered, the
                  larger side's mean subtracted (sun glitter not left out).
    None without the files, or when the region's pixels rebuilt from
    likelihood.pgm are not within 3 % of its area_px (a region split among
    cores: the flood fill would take its neighbour's pixels too)."""
    truth = clip_truth(clip)
    if truth is None:
        return None
    w, h, cur, gnd, runs = truth
    lw, lh, lik = read_pgm(os.path.join(out, "likelihood.pgm"))
    if (lw, lh) != (w, h):
        return None
    level = int(math.ceil(255 * rips["parameters"]["regions"]["threshold"] - 1e-9))
    pixels = region_pixels(lik, w, h, region, level)
    n_px = region.get("area_px") or 0
    if not pixels or abs(len(pixels) - n_px) > 0.03 * n_px:
        return None
    cx, cy = region["centroid_px"]
    near = min(scene["rips"], key=lambda rp: (rp["peak"]["pixel"][0] - cx) ** 2 +
               (rp["peak"]["pixel"][1] - cy) ** 2)
    amp = clip_amplitude(rips, near)
    res = {"m_s": sum(cur[3 * (y * w + x)] for x, y in pixels) / len(pixels) * amp,
           "pixels": len(pixels)}
    fu = rips["parameters"].get("fusion", {})
    if fu.get("relative") != 1:
        return res
    ex, reach = fu["rel_exclude_m"], fu["rel_reach_m"]

    def stretch(ry, lo, hi):  # area and area x current of bins [lo, hi)
        x0, x1, ca, cv = runs[ry]
        i, j = max(0, min(lo - x0, x1 - x0 + 1)), max(0, min(hi - x0, x1 - x0 + 1))
        return ca[j] - ca[i], cv[j] - cv[i]

    need = 0.25 * (reach - ex)  # m^2 of a 1 m row, a quarter covered
    total, n = 0.0, 0
    for x, y in pixels:
        k = 3 * (y * w + x)
        gx, ry = gnd[k], int(math.floor(gnd[k + 1]))
        if ry not in runs:
            continue
        bx = int(math.floor(gx))
        sides = [stretch(ry, bx - int(reach), bx - int(ex)),
                 stretch(ry, bx + int(ex) + 1, bx + int(reach) + 1)]
        if any(a < need for a, _ in sides):
            continue
        total += cur[k] - max(v / a for a, v in sides)
        n += 1
    if 2 * n >= len(pixels):
        res["excess_m_s"] = total / n * amp
    return res


def score(build, clip, out, scene):
    ev = json.loads(run([os.path.join(build, "ripwatch-eval"), "--likelihood",
                         os.path.join(out, "likelihood.pgm"), "--truth",
                         os.path.join(clip, "truth_rip.pgm"), "--water",
                         os.path.join(clip, "truth_water.pgm")]).stdout)
    rips = json.load(open(os.path.join(out, "rips.json")))
    w, h, pix, pts = truth_points(os.path.join(clip, "truth_rip.pgm"))
    has_rip = len(pts) > 0
    on_px = ON_PX * w / 960.0
    res = {"auc": ev.get("auc_pr") if has_rip else None,
           "flagged": ev.get("flagged_fraction"),
           "regions_on": 0, "regions_off": 0, "alerts_on": 0, "alerts_off": 0,
           "first_alert_after_onset_s": None, "current": None,
           "sea_km2": rips.get("shore", {}).get("sea_area_m2", 0) / 1e6,
           "seconds": rips["input"]["frames"] / rips["input"]["fps"]}
    # sun glitter: the share of the sea, and of the true rip mask, under it
    gl = rips.get("glare", {})
    res["glare_sea"] = gl.get("sea_fraction")
    res["glare_warned"] = bool(gl.get("warned"))
    gp = os.path.join(out, "glare.pgm")
    if has_rip and os.path.exists(gp):
        gw, gh, gpix = read_pgm(gp)
        if (gw, gh) == (w, h):
            res["glare_rip"] = sum(1 for x, y in pts if gpix[y * w + x] >= 128) / len(pts)
    best = None
    for r in rips["regions"]:
        x, y = r["centroid_px"]
        on = has_rip and near_truth(x, y, w, h, pix, pts, on_px)
        res["regions_on" if on else "regions_off"] += 1
        if on and (best is None or r.get("evidence_peak", r["peak_likelihood"]) >
                   best.get("evidence_peak", best["peak_likelihood"])):
            best = r
    onset = min((rp.get("onset_s", 0) for rp in scene.get("rips", [])), default=0)
    for a in rips.get("alerts", {}).get("list", []):
        x, y = a["at_raise"]["centroid_px"]
        on = has_rip and near_truth(x, y, w, h, pix, pts, on_px)
        res["alerts_on" if on else "alerts_off"] += 1
        if on:
            d = a["raised_s"] - onset
            if res["first_alert_after_onset_s"] is None or d < res["first_alert_after_onset_s"]:
                res["first_alert_after_onset_s"] = d
    if best is not None:
        res["best_region"] = {k: best.get(k) for k in
                              ("evidence_peak", "effective_samples", "aspect", "centroid_px")}
    if best is not None and "offshore_speed_m_s" in best:
        truth = [rp.get("truth_mean_offshore_m_s") for rp in scene.get("rips", [])]
        res["current"] = {"measured_m_s": best["offshore_speed_m_s"],
                          "sigma_m_s": best.get("offshore_speed_sigma_m_s"),
                          "truth_m_s": [t for t in truth if t is not None]}
        rt = region_truth(clip, out, rips, best, scene)
        if rt is not None:
            res["current"]["truth_region_m_s"] = rt["m_s"]
            res["current"]["truth_excess_m_s"] = rt.get("excess_m_s")
            res["current"]["region_pixels"] = rt["pixels"]
            res["current"]["region_area_px"] = best.get("area_px")
    return res


def watch(build, work, name, seed, sargs, suffix, reuse):
    """One long watch without a rip: the clip's files (its first frame
    only), then the renderer's frames piped into the replay."""
    tag = "%s-%d-%d" % (name, seed, WATCH_FRAMES) + ("-" + suffix if suffix else "")
    clip, out = os.path.join(work, tag), os.path.join(work, tag + "-current")
    surf = [os.path.join(build, "ripwatch-surf"), "--scene", name, "--seed", str(seed),
            "--out", clip] + sargs
    if not (reuse and os.path.exists(os.path.join(out, "rips.json"))):
        run(surf + ["--frames", "1"])  # pose.ini, the masks, scene.json
        cmd = [os.path.join(build, "ripwatch"), "replay", "-", "--config",
               os.path.join(clip, "pose.ini"), "--out", out, "--quiet"]
        for x in WATCH_SETS:
            cmd += ["--set", x]
        src = subprocess.Popen(surf + ["--frames", str(WATCH_FRAMES), "--video", "-"],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        r = subprocess.run(cmd, stdin=src.stdout, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
        src.stdout.close()
        if src.wait() != 0 or r.returncode != 0:
            sys.stderr.write("evaluate_rips: the watch %s failed (%d, %d): %s\n" % (
                tag, src.returncode, r.returncode, r.stderr.strip()[-800:]))
            sys.exit(1)
    res = score(build, clip, out, json.load(open(os.path.join(clip, "scene.json"))))
    res.update({"scene": name + (" " + " ".join(sargs) if sargs else ""), "seed": seed,
                "config": "current", "rips": 0})
    return res


def clip_complete(clip):
    """Whether clip/video.y4m holds every frame scene.json states."""
    v = os.path.join(clip, "video.y4m")
    if not os.path.exists(v):
        return False
    sc = json.load(open(os.path.join(clip, "scene.json")))
    return os.path.getsize(v) >= sc["frames"] * (6 + sc["width"] * sc["height"] * 3 // 2)


def fmt(v, f="%.2f"):
    return "-" if v is None else f % v


def pct(v):
    return "-" if v is None else "%.0f %%" % (100 * v)


def summary(results, key):
    rs = [r for r in results if r["config"] == key]
    rip = [r for r in rs if r["rips"] > 0]
    neg = [r for r in rs if r["rips"] == 0]
    aucs = [r["auc"] for r in rip if r["auc"] is not None]
    found = sum(1 for r in rip if r["regions_on"] > 0)
    alerted = sum(1 for r in rip if r["alerts_on"] > 0)
    false_regions = sum(r["regions_off"] for r in rs)
    false_alerts = sum(r["alerts_off"] for r in rs)
    neg_regions = sum(r["regions_on"] + r["regions_off"] for r in neg)
    neg_alerts = sum(r["alerts_on"] + r["alerts_off"] for r in neg)
    km2h = sum(r["sea_km2"] * r["seconds"] / 3600 for r in neg)
    return {"n_rip": len(rip), "n_neg": len(neg),
            "auc_mean": sum(aucs) / len(aucs) if aucs else None,
            "found": found, "alerted": alerted, "false_regions": false_regions,
            "false_alerts": false_alerts, "neg_regions": neg_regions, "neg_alerts": neg_alerts,
            "km2h": km2h}


def pictures(work, img):
    """The README's and this page's pictures of PICTURE_SCENE, halved."""
    name, seed, key = PICTURE_SCENE
    out = os.path.join(work, "%s-%d-%s" % (name, seed, key))
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, here)
    import pngscale
    os.makedirs(img, exist_ok=True)
    for f in ("heatmap", "current", "drifters", "timex"):
        src = os.path.join(out, f + ".png")
        if os.path.exists(src):
            pngscale.scale(src, os.path.join(img, "surf-%s-%s.png" % (name, f)), 2)


def section(L, title, text):
    """A section of the page: its heading and the prose before its tables."""
    L.extend(["", "## " + title, "", text, ""])


def poisson_upper(k):
    """One-sided 95 % upper bound on a Poisson mean after k events (exact:
    the mean whose P(X <= k) is 0.05; 3.0 for k = 0)."""
    lo, hi = 0.0, 10.0 + 5 * k
    for _ in range(100):
        mid = (lo + hi) / 2
        p = sum(math.exp(-mid) * mid ** i / math.factorial(i) for i in range(k + 1))
        lo, hi = (mid, hi) if p > 0.05 else (lo, mid)
    return hi


def summary_rows(L, results, configs):
    L.append("| configuration | area under the PR curve (mean over rip scenes) | rip scenes with a "
             "region on the rip | ... with an alert on the rip | regions / alerts off the rip "
             "(all scenes) | regions / alerts on the scenes without a rip |")
    L.append("| --- | --- | --- | --- | --- | --- |")
    for key, label, _ in configs:
        m = summary(results, key)
        if not m["n_rip"] and not m["n_neg"]:
            continue
        L.append("| %s | %s | %d of %d | %d of %d | %d / %d | %d / %d (%.4f km^2 h of sea watched) |" % (
            label, fmt(m["auc_mean"]), m["found"], m["n_rip"], m["alerted"], m["n_rip"],
            m["false_regions"], m["false_alerts"], m["neg_regions"], m["neg_alerts"], m["km2h"]))


def scene_rows(L, results):
    L.append("| scene | configuration | AUC | regions on / off the rip | alerts on / off | first "
             "alert on the rip after its onset | mean offshore current of the region, m/s "
             "(truth: over its pixels, absolute / less the water along the shore; over the true "
             "mask) | sun glitter over the sea / the rip |")
    L.append("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        cur = "-"
        if r["current"]:
            c = r["current"]
            cur = "%.2f +- %.2f (%s / %s; %s)" % (
                c["measured_m_s"], c["sigma_m_s"] or 0, fmt(c.get("truth_region_m_s")),
                fmt(c.get("truth_excess_m_s")),
                ", ".join("%.2f" % t for t in c["truth_m_s"]) or "-")
        gl = "%s / %s%s" % (pct(r.get("glare_sea")), pct(r.get("glare_rip")),
                            " (warned)" if r.get("glare_warned") else "")
        L.append("| %s %d | %s | %s | %d / %d | %d / %d | %s | %s | %s |" % (
            r["scene"], r["seed"], r["config"], fmt(r["auc"]), r["regions_on"], r["regions_off"],
            r["alerts_on"], r["alerts_off"], fmt(r["first_alert_after_onset_s"], "%.1f s"), cur,
            gl))


def write_doc(path, results, long_results, held_results, watch_results, configs, seconds,
              frames):
    L = []
    L.append("# Detection on scenes ripwatch did not make")
    L.append("")
    L.append(TEXT["intro"])
    L.append("")
    L.append("## Summary")
    L.append("")
    summary_rows(L, results, configs)
    L.append("")
    L.append("## Per scene")
    L.append("")
    scene_rows(L, results)
    if held_results:
        section(L, "A held-out seed", TEXT["held"])
        summary_rows(L, held_results, configs)
        L.append("")
        scene_rows(L, held_results)
    if long_results:
        section(L, "Time from a rip's onset to its first alert", TEXT["long"])
        L.append("| clip | configuration | first alert on the rip after its onset | regions on / "
                 "off the rip at the end | alerts on / off |")
        L.append("| --- | --- | --- | --- | --- |")
        for r in long_results:
            L.append("| %s (onset at %.0f s) | %s | %s | %d / %d | %d / %d |" % (
                r["label"], r["onset_s"], r["config"], fmt(r["first_alert_after_onset_s"], "%.1f s"),
                r["regions_on"], r["regions_off"], r["alerts_on"], r["alerts_off"]))
    if watch_results:
        section(L, "False alarms over longer watches", TEXT["watch"])
        L.append("| clip | watched | sea in view | regions at the end | alerts raised |")
        L.append("| --- | --- | --- | --- | --- |")
        for r in watch_results:
            L.append("| %s %d | %.0f s | %.4f km^2 | %d | %d |" % (
                r["scene"], r["seed"], r["seconds"], r["sea_km2"], r["regions_off"],
                r["alerts_off"]))
        km2h = sum(r["sea_km2"] * r["seconds"] / 3600 for r in watch_results)
        alerts = sum(r["alerts_off"] for r in watch_results)
        hours = sum(r["seconds"] for r in watch_results) / 3600
        L.append("")
        L.append("Together %.0f s, %.4f km^2 h of sea: %d alerts, %s per hour of watching "
                 "(95 %% upper bound %.1f by %s)." % (
                     hours * 3600, km2h, alerts, fmt(alerts / hours, "%.1f"),
                     poisson_upper(alerts) / hours,
                     "the rule of three" if alerts == 0 else "the Poisson bound"))
    L.append("")
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "detection_notes.md")) as f:
        L.append(f.read().rstrip("\n"))
    L.append("")
    L.append("Regenerate with `make evaluate` (`python3 tools/evaluate_rips.py --build build --out "
             "docs`%s; %s on this 2-core machine)." % (
                 (", --frames %d" % frames) if frames else "",
                 "about 100 minutes" if seconds is None else "%.0f s" % seconds))
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


TEXT = {
    "intro": (
        "Every clip here comes from `build/ripwatch-surf`, a renderer written apart from the "
        "product (its own camera, waves, currents and tracers: [surf.md](surf.md)): 960x540 at "
        "30 frames/s, 60 s long (the evidence's kernel reaches a quarter of the record, which "
        "must pass a swell period: [evidence.md](evidence.md)), swell breaking on a bar and at the shore, rip channels cut through the "
        "bar, foam and turbidity carried by the currents and the waves' Stokes drift (so that "
        "a fixed point's mean flow is the current alone), wind chop, glint, camera jitter, a "
        "video encoder's blocks. Each is replayed with its camera pose "
        "(`ripwatch replay video.y4m --config pose.ini`) and scored against its true rip mask "
        "(water where the rip's offshore current is at least max(0.15 m/s, 35 % of its peak)): "
        "the area under the pixel precision-recall curve over the water, the rip regions at the "
        "end of the clip and the alerts raised during it, on the rip when the centroid lies "
        "within 20 input pixels of the true mask. The scenes without a rip count every region "
        "and alert as a false alarm; the sea area watched is the sea in view on the ground "
        "(`rips.json` `shore.sea_area_m2`) times the clip's length."),
    "long": (
        "A flash rip appears mid-watch. ripwatch-surf's onset scene, rendered 90 s long, has "
        "no rip until 10 s, then one that ramps up over 10 s; it is replayed with the window "
        "`ripwatch run` uses by default (`fusion.window_s` 60 s: an exponential window of 51 s, "
        "the power of two of flow frames below it), so that the record before the onset fades "
        "as it would on a drone that has been watching for a while. The issue's bound is 90 s."),
    "held": (
        "The defaults (the evidence's threshold and core rule, the frame's margin, the flow "
        "over smooth water, the texture box, the reference along the shore and its rules) "
        "were chosen on the seeds "
        "above. Seed %d of every scene (and of "
        "straight's control) was rendered after that choice and nothing was tuned on it, "
        "but for one choice made with its results in view: no core rule with the relative "
        "evidence (docs/evidence.md gives both ways). The paper's share of frames, the "
        "default, and the default at the 960-pixel working size." % HELDOUT_SEED),
    "watch": (
        "The 60 s clips without a rip are little watching. These are watched for 5 minutes "
        "each, with the live default window (`fusion.window_s` 60), as a drone hovering over "
        "a beach would: calm and longshore seed 5 and straight's channel with its current "
        "switched off (seed 5), the default only. Every region and alert is a false alarm."),
    # the prose after the tables: tools/detection_notes.md
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--work")
    ap.add_argument("--scenes")
    ap.add_argument("--seeds")
    ap.add_argument("--configs")
    ap.add_argument("--frames", type=int)
    ap.add_argument("--json")
    ap.add_argument("--no-doc", action="store_true", help="numbers only (JSON), no page")
    ap.add_argument("--no-long", action="store_true", help="without the LONG clips")
    ap.add_argument("--no-heldout", action="store_true", help="without the held-out seed")
    ap.add_argument("--no-watch", action="store_true", help="without the long watches")
    ap.add_argument("--reuse", action="store_true",
                    help="keep clips, videos and replays already in --work (same binaries); "
                         "run only what is missing")
    a = ap.parse_args()
    scenes = SCENES
    if a.scenes:
        names = a.scenes.split(",")
        scenes = [(n, s) for n, s in SCENES if n in names] or [(n, 1) for n in names]
    if a.seeds:
        scenes = [(n, int(s)) for n, _ in scenes for s in a.seeds.split(",")]
    configs = CONFIGS
    if a.configs:
        configs = [c for c in CONFIGS if c[0] in a.configs.split(",")]
    work = a.work or tempfile.mkdtemp(prefix="rw-eval-rips-")
    os.makedirs(work, exist_ok=True)
    results, long_results = [], []
    t0 = time.time()
    frames0 = a.frames or FRAMES
    jobs = [(name, seed, frames0, [], None, [], "", "main") for name, seed in scenes]
    if not a.scenes and not a.seeds:
        jobs += [(name, seed, frames0, [], None, sargs, suffix, "main")
                 for name, seed, sargs, suffix in CONTROLS]
    if not a.no_long and not a.scenes and not a.frames:
        jobs += [j + ([], "", "long") for j in LONG]
    if not a.no_heldout and not a.scenes and not a.seeds:
        jobs += [(name, seed, frames0, [], None, sargs, suffix, "held")
                 for name, seed, sargs, suffix in HELDOUT]
    held_results = []
    for name, seed, frames, extra, label, sargs, suffix, group in jobs:
        only = LONG_CONFIGS if group == "long" else HELDOUT_CONFIGS if group == "held" else None
        tag = "%s-%d" % (name, seed) + ("-%d" % frames if frames != FRAMES else "") + \
            ("-" + suffix if suffix else "")
        clip = os.path.join(work, tag)
        outs = [os.path.join(work, "%s-%s" % (tag, key)) for key, _, _ in configs
                if not only or key in only]
        if not outs:
            continue
        video = os.path.join(clip, "video.y4m")
        have_out = {o: a.reuse and os.path.exists(os.path.join(o, "rips.json")) for o in outs}
        have = a.reuse and os.path.exists(os.path.join(clip, "scene.json")) and (
            all(have_out.values()) or clip_complete(clip))
        cmd = [os.path.join(a.build, "ripwatch-surf"), "--scene", name, "--seed", str(seed),
               "--out", clip, "--frames", str(frames)] + sargs
        if not have:
            run(cmd)
        elif not all(os.path.exists(os.path.join(clip, f))
                     for f in ("truth_current.pfm", "truth_ground.pfm")):
            run(cmd + ["--video", "none"])  # a clip kept from before the file: its truth only
        scene = json.load(open(os.path.join(clip, "scene.json")))
        todo = []
        for key, _, sets in configs:
            out = os.path.join(work, "%s-%s" % (tag, key))
            if (only and key not in only) or have_out[out]:
                continue
            cmd = [os.path.join(a.build, "ripwatch"), "replay", video,
                   "--config", os.path.join(clip, "pose.ini"), "--out", out, "--quiet"]
            for x in sets + extra:
                cmd += ["--set", x]
            todo.append(cmd)
        # the replays of one clip side by side (one per core)
        with concurrent.futures.ThreadPoolExecutor(max(1, min(len(todo), os.cpu_count() or 1))) as ex:
            list(ex.map(run, todo))
        for key, _, sets in configs:
            if only and key not in only:
                continue
            out = os.path.join(work, "%s-%s" % (tag, key))
            r = score(a.build, clip, out, scene)
            r.update({"scene": name + (" " + " ".join(sargs) if sargs else ""), "seed": seed,
                      "config": key,
                      "rips": len(scene.get("rips", [])) if scene["pixels"]["rip"] > 0 else 0})
            if label:
                r["label"] = label
                r["onset_s"] = min(rp.get("onset_s", 0) for rp in scene["rips"])
                long_results.append(r)
            elif group == "held":
                held_results.append(r)
            else:
                results.append(r)
            print("%-10s %d %-8s auc %s regions on/off %d/%d alerts on/off %d/%d first %s s%s" %
                  (name, seed, key, fmt(r["auc"]), r["regions_on"], r["regions_off"],
                   r["alerts_on"], r["alerts_off"], fmt(r["first_alert_after_onset_s"], "%.1f"),
                   " (%s)" % label if label else ""), flush=True)
        if not a.reuse and os.path.exists(video):
            os.remove(video)
    watch_results = []
    if not a.no_watch and not a.scenes and not a.seeds and not a.frames:
        with concurrent.futures.ThreadPoolExecutor(max(1, min(len(WATCH), os.cpu_count() or 1))) as ex:
            watch_results = list(ex.map(lambda w: watch(a.build, work, *w, a.reuse), WATCH))
        for r in watch_results:
            print("%-10s %d watch    regions %d alerts %d over %.0f s" % (
                r["scene"], r["seed"], r["regions_off"], r["alerts_off"], r["seconds"]), flush=True)
    if not a.no_doc:
        pictures(work, os.path.join(a.out, "img"))
        write_doc(os.path.join(a.out, "detection.md"), results, long_results, held_results,
                  watch_results, configs, None if a.reuse else time.time() - t0, a.frames)
    jpath = a.json or os.path.join(a.build, "detection.json")
    with open(jpath, "w") as f:
        json.dump({"results": results, "long": long_results, "heldout": held_results,
                   "watch": watch_results, "seconds": time.time() - t0}, f, indent=1)
    print("evaluate_rips: %d runs in %.0f s -> %s" % (len(results) + len(long_results) +
                                                      len(held_results),
                                                      time.time() - t0, jpath))
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
