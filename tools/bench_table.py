#!/usr/bin/env python3
"""bench_table.py - the README's speed table, from the figures make bench wrote.

    python3 tools/bench_table.py --write README.md bench.json
        replace the table between the README's bench markers with the rows
        made from bench.json (what `make bench` does after measuring)
    python3 tools/bench_table.py --check README.md
        the table between the markers has exactly the rows this script
        writes, in their order, each with a figure (make test: the README's
        speed table is in the form make bench writes; its figures are of
        whichever run last wrote it)

Every row is measured side by side with what it is compared with, in the same
run of build/ripwatch-bench (one core of the machine that ran it).
"""
import json
import re
import sys

BEGIN = "<!-- make bench writes the rows below (tools/bench_table.py); do not edit them -->"
END = "<!-- end of the rows make bench writes -->"
HEAD = "| what (make bench, one core) | 480x270 | 960x540 |\n| --- | --- | --- |\n"


def rows(b):
    """(label, 480 text, 960 text) for every row, from bench.json's keys."""
    def both(fmt, key):
        return tuple(fmt % b["%s_%d" % (key, k)] for k in (480, 960))

    ipi = b.get("hs_instructions_per_pixel_iteration")
    ipi_txt = " (%.2f instructions per pixel-iteration, callgrind)" % ipi if ipi else ""
    r = [
        ("whole loop (the region update every 15 frames included), decode excluded, frames/s",) + both("%.0f", "loop_fps"),
        ("... on 2 threads, frames/s (speed-up over 1 thread, same run)",) + tuple(
            "%.0f (%.2fx)" % (b["loop_fps_2threads_%d" % k], b["thread_speedup_2_%d" % k])
            for k in (480, 960)),
        ("Horn-Schunck 30 Jacobi iterations, warm, derivatives included, ms",
         "%.2f%s" % (b["hs_ms_480"], ipi_txt), "%.2f" % b["hs_ms_960"]),
        ("... against OpenCV Farneback, same frames, one thread",) + both("%.1fx faster", "speedup_vs_farneback"),
        ("the streaming default (10 SOR iterations), ms",) + both("%.2f", "hs_default_ms"),
        ("... against OpenCV Farneback",) + both("%.1fx faster", "speedup_default_vs_farneback"),
        ("coarse to fine on a cold pair (robust), ms / against OpenCV DIS MEDIUM",
         "%.1f / %.2fx faster" % (b["c2f_ms_480"], b["c2f_speedup_vs_dis_medium_480"]),
         "%.1f / %.2fx faster" % (b["c2f_ms_960"], b["c2f_speedup_vs_dis_medium_960"])),
        ("... its end-point error / DIS MEDIUM's, px",
         "%.4f / %.4f" % (b["c2f_epe_480"], b["dis_medium_epe_480"]),
         "%.4f / %.4f" % (b["c2f_epe_960"], b["dis_medium_epe_960"])),
        ("shoreline update every 15 frames, ms: its work / the longest of the 6 frames it is spread over",)
        + tuple("%.1f / %.2f" % (b["shore_ms_%d" % k], b["shore_step_max_ms_%d" % k]) for k in (480, 960)),
        ("region update every 15 frames (the evidence per cell, the likelihood, the regions), ms",)
        + both("%.1f", "regions_ms"),
    ]
    return r


def table(b):
    return HEAD + "".join("| %s | %s | %s |\n" % row for row in rows(b))


def block(text, path):
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        sys.exit("bench_table: %s: no bench markers (%r ... %r)" % (path, BEGIN, END))
    return i + len(BEGIN) + 1, j


def main(argv):
    if len(argv) == 4 and argv[1] == "--write":
        readme, bench = argv[2], argv[3]
        try:
            b = json.load(open(bench))
            t = table(b)
        except (OSError, ValueError, KeyError) as e:
            sys.exit("bench_table: %s: %s (run build/ripwatch-bench first)" % (bench, e))
        text = open(readme).read()
        i, j = block(text, readme)
        open(readme, "w").write(text[:i] + t + text[j:])
        print("bench_table: %s: the speed table written from %s" % (readme, bench))
        return 0
    if len(argv) == 3 and argv[1] == "--check":
        readme = argv[2]
        text = open(readme).read()
        i, j = block(text, readme)
        got = text[i:j].splitlines()
        want = [label for label, _, _ in rows(AnyFigure())]
        bad = []
        if got[:2] != HEAD.splitlines():
            bad.append("the header is not %r" % HEAD.splitlines()[0])
        labels = [re.split(r"\s*\|\s*", g.strip("| "))[0] for g in got[2:]]
        if labels != want:
            bad.append("rows %s, make bench writes %s" % (labels, want))
        for g in got[2:]:
            cells = re.split(r"\s*\|\s*", g.strip("| "))
            if len(cells) != 3 or not all(re.search(r"\d", c) for c in cells[1:]):
                bad.append("row without its two figures: %r" % g)
        if bad:
            print("%s: the speed table is not what make bench writes: %s; run make bench"
                  % (readme, "; ".join(bad)))
            return 1
        print("%s: the speed table has the form make bench writes" % readme)
        return 0
    sys.stderr.write(__doc__)
    return 2


class AnyFigure(dict):
    """A bench.json whose every figure is 1: the rows' labels without a run."""

    def __missing__(self, key):
        return 1.0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
