#!/usr/bin/env python3
"""make_variants.py - writes the variant flight logs of this folder from the
real DJI samples beside it (../), by the edits README.md states. Run it from
anywhere: python3 tests/data/dji-srt/variants/make_variants.py"""
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)


def blocks(name):
    """The blocks of a sample, each a list of lines (no blank lines)."""
    text = open(os.path.join(SRC, name), encoding="utf-8", newline="").read()
    text = text.replace("\r\n", "\n")
    return [b.split("\n") for b in text.strip("\n").split("\n\n")]


def ms(t):
    h, m, rest = t.split(":")
    s, milli = rest.split(",")
    return ((int(h) * 60 + int(m)) * 60 + int(s)) * 1000 + int(milli)


def stamp(x):
    return "%02d:%02d:%02d,%03d" % (x // 3600000, x // 60000 % 60, x // 1000 % 60, x % 1000)


def retime(b, number, shift_ms):
    """Block b renumbered, its time line moved by shift_ms."""
    t0, t1 = b[1].split(" --> ")
    return [str(number), stamp(ms(t0) + shift_ms) + " --> " + stamp(ms(t1) + shift_ms)] + b[2:]


def write(name, bl):
    with open(os.path.join(HERE, name), "w", encoding="utf-8", newline="\n") as f:
        f.write("\n\n".join("\n".join(b) for b in bl) + "\n")


# 1. mavic_pro_gps_gaps.SRT: blocks 121-160 of mavic_pro.SRT (the drone
#    moving), renumbered 1-40 and moved 120 s earlier (block 1 at 1 s as in
#    the sample); the GPS(...) of block 10 (a 1 s gap) and of blocks 20-24
#    (a 5 s gap) replaced by GPS(N/A,N/A,3).
mp = blocks("mavic_pro.SRT")
out = []
for k, b in enumerate(mp[120:160], start=1):
    b = retime(b, k, -120000)
    if k == 10 or 20 <= k <= 24:
        b = [re.sub(r"GPS\([^)]*\)", "GPS(N/A,N/A,3)", l) for l in b]
    out.append(b)
write("mavic_pro_gps_gaps.SRT", out)

# 2. avata360_joined.SRT: the 5 blocks of avata360_clip.SRT, then the same 5
#    blocks again as a second recording: numbered 6-10, FrameCnt 1-5 again,
#    time lines 208 ms later (running on after the first recording's end at
#    207 ms), latitude 0.000710 degree higher (79 m north).
av = blocks("avata360_clip.SRT")
out = [b for b in av]
for k, b in enumerate(av, start=6):
    b = retime(b, k, 208)
    b = [re.sub(r"\[latitude: ([-0-9.]+)\]", lambda m: "[latitude: %.6f]" % (float(m.group(1)) + 0.000710), l)
         for l in b]
    out.append(b)
write("avata360_joined.SRT", out)

# 3. p4_rtk_then_bracket.SRT: blocks 1-10 of p4_rtk.SRT (comma style, 0-10 s),
#    then the 5 blocks of avata360_clip.SRT (bracket style) numbered 11-15,
#    their time lines 10 s later. (The positions jump from Argentina to the
#    Netherlands: the file tests the format, not a flight.)
p4 = blocks("p4_rtk.SRT")
out = [b for b in p4[:10]]
for k, b in enumerate(av, start=11):
    out.append(retime(b, k, 10000))
write("p4_rtk_then_bracket.SRT", out)

# 4. avata360_no_fix.SRT: avata360_clip.SRT with every latitude and longitude
#    written 0.000000, as a drone without a fix writes them (a Neo 2).
out = []
for b in av:
    b = [re.sub(r"\[(latitude|longitude): [-0-9.]+\]", r"[\1: 0.000000]", l) for l in b]
    out.append(b)
write("avata360_no_fix.SRT", out)
