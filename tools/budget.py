#!/usr/bin/env python3
"""budget.py - the per-device speed budget of docs/deploy.md, from counts.

    python3 tools/budget.py arm  [--size W H] [--warm N] [--frames N] --out FILE.json
        the frame loop's AArch64 instructions, counted: build-aarch64-board/ripwatch-loop
        (tools/ripwatch-loop.c linked statically against the core built as on the board,
        the commands in docs/deploy.md; --exe another) under
        qemu-aarch64 with its execution log (-d in_asm,exec,nochain: every
        translated block's guest instructions, and every execution of a block),
        the blocks executed between the program's two marks summed per function
    python3 tools/budget.py x86  [--size W H] [--warm N] [--frames N] --out FILE.json
        the same loop's x86-64 instructions under valgrind's callgrind
        (build/ripwatch-loop, collecting inside rw_pipeline_push): a run of
        warm + frames pushes less a run of warm + 1, per function
    python3 tools/budget.py table COUNTS.json
        the table of docs/deploy.md from the counts and the assumptions below

COUNTS.json holds {"x86_480": {...}, "x86_960": {...}, "arm_480": {...}}, each
{"frames": N, "functions": {name: instructions}} as the two counters write
them (tools/budget_counts.json is the committed one). Every figure the table
prints is an estimate from these counts and the ASSUMPTIONS: no ARM board was
timed.
"""
import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

# Which stage a function belongs to, by the source file that defines it
# (first match; nm -l of the program).
STAGES = [
    ("flow (Horn-Schunck, confidence)", r"/rw_(hs|flow|fixed)\w*\.[ch]$"),
    ("shoreline (every 15th frame)", r"/rw_shore\.c$"),
    ("frame conversion, masks", r"/rw_(convert|mask)\.c$"),
    ("texture", r"/rw_texture\.c$"),
    ("camera motion", r"/rw_(motion|plane)\.c$"),
    ("water cue", r"/rw_activity\.c$"),
    ("fusion, cells, time exposure, regions",
     r"/rw_(current|fusion|timex|regions|alerts|heatmap|picture)\.c$"),
    ("the per-pixel steps after the flow (rw_pipeline.c)", r"/rw_pipeline\.c$"),
]
OTHER = "the rest (the runner, libc)"

# The boards: cores, clock, and the instructions per cycle assumed for this
# loop's code on one core (integer and 128-bit NEON, load-bound kernels),
# with the reasoning in docs/deploy.md; the memory bandwidth a program can
# have (STREAM-like copy, not the interface's peak).
BOARDS = [
    # name, cores, GHz, IPC (low, high), usable memory bandwidth GB/s
    ("Raspberry Pi 4 (4x Cortex-A72, 1.8 GHz)", 4, 1.8, (1.0, 1.4), 4.0),
    ("Raspberry Pi 5 (4x Cortex-A76, 2.4 GHz)", 4, 2.4, (1.6, 2.2), 9.0),
    ("Jetson Orin Nano (6x Cortex-A78AE, 1.5 GHz)", 6, 1.5, (1.7, 2.3), 25.0),
]
# The share of a frame that does not split over threads, from this
# machine's make bench (2 threads: 1.36x at 480x270, 1.40x at 960x540, the
# region update every 15 frames included; README): Amdahl, s = 2 / speed-up - 1.
SPEEDUP_2 = {480: 1.36, 960: 1.40}
# The region update (every alerts.update_frames = 15 frames: the evidence per
# cell, the likelihood, the regions) is not in the counts (they collect
# inside rw_pipeline_push); it is added as make bench's time for it over
# 15 frames of the push's (7.18 ms / 15 over 3.60 ms at 480x270, 30.1 ms / 15
# over 13.74 ms at 960x540, on its all-water scene: the most it costs), as a
# share of the instructions.
REGION_SHARE = {480: 7.18 / 15 / 3.60, 960: 30.1 / 15 / 13.74}
# Bytes moved to and from memory per working pixel and frame (the loop's
# planes, the flow state, coefficient rows and the fusion state, each read
# and written about once a frame when they do not fit the caches).
BYTES_PER_PIXEL = 160
SIZES = {480: (480, 270), 960: (960, 540)}


def stage_of(key):
    """key: "FILE:FUNCTION" (FILE may be empty: libc, unknown)."""
    f = key.rsplit(":", 1)[0]
    for stage, pat in STAGES:
        if re.search(pat, f):
            return stage
    return OTHER


def files_of(nm, exe):
    """{function: the source file that defines it} from nm -l."""
    out = subprocess.run([nm, "-l", "--defined-only", exe], check=True, capture_output=True,
                         text=True).stdout
    files = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) >= 4 and p[1] in "tTwW" and ":" in p[3]:
            files[p[2]] = p[3].rsplit(":", 1)[0]
    return files


def resolve(fns, files):
    """{function: n} -> {"FILE:function": n}."""
    out = collections.Counter()
    for fn, n in fns.items():
        out["%s:%s" % (files.get(fn, ""), fn)] += n
    return dict(out)


def per_stage(counts):
    out = collections.Counter()
    for fn, n in counts["functions"].items():
        out[stage_of(fn)] += n
    return {k: v / counts["frames"] for k, v in out.items()}


def count_arm(args):
    exe = args.exe or "build-aarch64-board/ripwatch-loop"
    if not os.path.exists(exe):
        sys.exit("budget.py: %s missing: build it as docs/deploy.md says (\"Speed budget "
                 "per board\", recounting)" % exe)
    d = tempfile.mkdtemp()
    fifo = os.path.join(d, "log")
    os.mkfifo(fifo)
    cmd = ["qemu-aarch64", "-d", "in_asm,exec,nochain", "-D", fifo, exe, "--size",
           str(args.size[0]), str(args.size[1]), "--warm", str(args.warm), "--frames",
           str(args.frames)]
    q = subprocess.Popen(cmd, stdout=subprocess.PIPE)
    size, name, execs = {}, {}, collections.Counter()
    state, cur, first, n = 0, None, None, 0
    with open(fifo, "r", errors="replace") as f:
        for line in f:
            if line.startswith("Trace"):
                b = line.index("[")
                pc = int(line[b + 1:line.index("]", b)].split("/")[1], 16)
                if state == 1:
                    execs[pc] += 1
                if name.get(pc) == "rw_loop_mark":
                    state += 1
                cur = None
            elif line.startswith("IN:"):
                cur, first, n = line[3:].strip(), None, 0
            elif cur is not None and line.startswith("0x"):
                if n == 0:
                    first = int(line.split(":", 1)[0], 16)
                    name[first] = cur
                n += 1
                size[first] = n
    print(q.communicate()[0].decode().strip())
    os.unlink(fifo)
    os.rmdir(d)
    fns = collections.Counter()
    for pc, c in execs.items():
        fns[name.get(pc, "?")] += c * size.get(pc, 0)
    files = files_of("aarch64-linux-gnu-nm", exe)
    return {"frames": args.frames, "size": args.size, "warm": args.warm,
            "how": "qemu-aarch64 -d in_asm,exec,nochain, " + " ".join(cmd[4:]),
            "functions": resolve(fns, files)}


def callgrind(exe, args, frames, d):
    out = os.path.join(d, "cg.%d" % frames)
    subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=rw_pipeline_push",
                    "--callgrind-out-file=" + out, exe, "--size", str(args.size[0]),
                    str(args.size[1]), "--warm", str(args.warm), "--frames", str(frames)],
                   check=True, stderr=subprocess.DEVNULL)
    txt = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=100", out],
                         check=True, capture_output=True, text=True).stdout
    fns = {}
    for line in txt.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([^)]*\)\s+(.*?):(\S+)( \[.*\])?$", line)
        if m and "PROGRAM TOTALS" not in line:
            fn = m.group(3)
            fns[fn] = fns.get(fn, 0) + int(m.group(1).replace(",", ""))
    return fns


def count_x86(args):
    exe = "build/ripwatch-loop"
    d = tempfile.mkdtemp()
    a = callgrind(exe, args, args.frames, d)
    b = callgrind(exe, args, 1, d)
    fns = {k: a.get(k, 0) - b.get(k, 0) for k in set(a) | set(b)}
    fns = {k: v for k, v in fns.items() if v > 0}
    return {"frames": args.frames - 1, "size": args.size, "warm": args.warm,
            "how": "callgrind --toggle-collect=rw_pipeline_push, %d less 1 frame after %d"
                   % (args.frames, args.warm),
            "functions": resolve(fns, files_of("nm", exe))}


def serial_share(side):
    return 2 / SPEEDUP_2[960 if side > 480 else 480] - 1


def table(path):
    c = json.load(open(path))
    x = {s: per_stage(c["x86_%d" % s]) for s in SIZES}
    arm = per_stage(c["arm_480"])
    px = {s: SIZES[s][0] * SIZES[s][1] for s in SIZES}
    # the AArch64/x86-64 ratio of each stage counted in both; a stage the
    # AArch64 frames did not run takes the whole loop's ratio
    both = [k for k in arm if x[480].get(k, 0) > 0]
    overall = sum(arm[k] for k in both) / sum(x[480][k] for k in both)
    ratio = {k: (arm[k] / x[480][k] if k in arm and x[480][k] > 0 else overall) for k in x[480]}
    arm_pp = {s: sum(x[s][k] * ratio.get(k, overall) for k in x[s]) / px[s] for s in SIZES}
    out = []
    out.append("| stage | x86-64 (AVX2), instructions per pixel, 480x270 / 960x540 | AArch64 / "
               "x86-64, counted at 480x270 | AArch64, per pixel, 480x270 / 960x540 |")
    out.append("| --- | --- | --- | --- |")
    order = [k for k, _ in STAGES] + [OTHER]
    for k in sorted(order, key=lambda k: -x[480].get(k, 0)):
        if k not in x[480]:
            continue
        out.append("| %s | %.1f / %.1f | %.2f%s | %.1f / %.1f |" % (
            k, x[480][k] / px[480], x[960].get(k, 0) / px[960], ratio[k],
            "" if k in arm else " (the loop's)", x[480][k] * ratio[k] / px[480],
            x[960].get(k, 0) * ratio[k] / px[960]))
    out.append("| **the frame loop** | **%.1f / %.1f** | **%.2f** | **%.1f / %.1f** |" % (
        sum(x[480].values()) / px[480], sum(x[960].values()) / px[960],
        arm_pp[480] * px[480] / sum(x[480].values()), arm_pp[480], arm_pp[960]))
    out.append("")
    out.append("| board | 480x270, frames/s: one core / all cores | 960x540: one core / all "
               "cores | memory at 30 frames/s, 960x540 / the board's | at 30 frames/s, all "
               "cores: the calibration's choice (70 %) / the largest 16:9 size |")
    out.append("| --- | --- | --- | --- | --- |")
    arm_pp = {k: arm_pp[k] * (1 + REGION_SHARE[k]) for k in arm_pp}  # with the region update
    for name, cores, ghz, ipc, bw in BOARDS:
        cells = []
        for s in SIZES:
            sc = 1 / (serial_share(s) + (1 - serial_share(s)) / cores)
            f1 = [ghz * 1e9 * i / (arm_pp[s] * px[s]) for i in ipc]
            cells.append("%.0f-%.0f / %.0f-%.0f" % (f1[0], f1[1], f1[0] * sc, f1[1] * sc))

        def fps_at(side, i):
            w, h = side, side * 9 // 16
            pp = arm_pp[960 if side > 480 else 480]
            sc = 1 / (serial_share(side) + (1 - serial_share(side)) / cores)
            return ghz * 1e9 * i * sc / (pp * w * h)

        choice = []
        for i in ipc:
            fit = [cand for cand in (960, 720, 480, 360, 240) if fps_at(cand, i) * 0.7 >= 30]
            choice.append(str(fit[0]) if fit else "none (240 and frames dropped)")
        largest = []
        for i in ipc:
            side = 16
            while fps_at(side + 16, i) >= 30 and side < 4096:
                side += 16
            largest.append("%dx%d" % (side, side * 9 // 16))
        traffic = BYTES_PER_PIXEL * px[960] * 30 / 1e9
        out.append("| %s | %s | %s | %.1f / about %.0f GB/s | max_side %s / %s |" % (
            name, cells[0], cells[1], traffic, bw,
            choice[0] if choice[0] == choice[1] else "%s-%s" % (choice[0], choice[1]),
            " to ".join(largest)))
    out.append("")
    out.append("(ranges: the low and high instructions per cycle assumed; the frame loop's "
               "instructions plus the region update's share, %s; all cores: "
               "1 / (s + (1 - s) / cores) with the serial share s = %s)" % (
                   ", ".join("%.0f %% at %dx%d" % (100 * REGION_SHARE[s], *SIZES[s]) for s in SIZES),
                   ", ".join("%.0f %% at %dx%d" % (100 * serial_share(s), *SIZES[s]) for s in SIZES)))
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["arm", "x86", "table"])
    ap.add_argument("counts", nargs="?")
    ap.add_argument("--size", nargs=2, type=int, default=[480, 270])
    ap.add_argument("--warm", type=int, default=16)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--out")
    ap.add_argument("--exe", help="arm: the static AArch64 ripwatch-loop")
    a = ap.parse_args()
    if a.what == "table":
        print(table(a.counts or "tools/budget_counts.json"))
        return
    r = count_arm(a) if a.what == "arm" else count_x86(a)
    total = sum(r["functions"].values()) / r["frames"]
    print("%s %dx%d: %.1f M instructions per frame (%.1f per pixel)" % (
        a.what, a.size[0], a.size[1], total / 1e6, total / (a.size[0] * a.size[1])))
    if a.out:
        json.dump(r, open(a.out, "w"), indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
