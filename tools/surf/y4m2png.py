#!/usr/bin/env python3
"""y4m2png.py - one frame of a 4:2:0 YUV4MPEG2 clip (BT.601 studio range, as
ripwatch-surf writes it) as an RGB PNG, with the python3 standard library only.

    python3 tools/surf/y4m2png.py CLIP.y4m FRAME OUT.png [--scale N] [--crop X Y W H]
                                  [--mean K]

--scale N keeps every N-th pixel after averaging N x N blocks; --crop cuts a
rectangle (full-resolution pixels) first; --mean K averages K frames from
FRAME on (a time exposure: the breaking band and its gaps). A grey PGM mask
can be overlaid with --overlay MASK.pgm (its 255 pixels tinted red)."""
import argparse
import struct
import sys
import zlib


def read_header(f):
    line = f.readline()
    if not line.startswith(b"YUV4MPEG2"):
        sys.exit("y4m2png: not a YUV4MPEG2 file")
    w = h = None
    for tok in line.split()[1:]:
        if tok[:1] == b"W":
            w = int(tok[1:])
        elif tok[:1] == b"H":
            h = int(tok[1:])
        elif tok[:1] == b"C" and not tok.startswith(b"C420"):
            sys.exit("y4m2png: only 4:2:0 is supported")
    return w, h, len(line)


def frame(path, k):
    with open(path, "rb") as f:
        w, h, hl = read_header(f)
        fs = w * h + 2 * (w // 2) * (h // 2)
        f.seek(hl + k * (fs + 6))
        if f.read(6) != b"FRAME\n":
            sys.exit("y4m2png: no frame %d" % k)
        d = f.read(fs)
    return w, h, d


def png(path, w, h, rgb):
    raw = b"".join(b"\x00" + rgb[y * w * 3:(y + 1) * w * 3] for y in range(h))
    def chunk(t, d):
        c = struct.pack(">I", len(d)) + t + d
        return c + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(data)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("clip")
    ap.add_argument("frame", type=int)
    ap.add_argument("out")
    ap.add_argument("--scale", type=int, default=1)
    ap.add_argument("--crop", type=int, nargs=4)
    ap.add_argument("--mean", type=int, default=1)
    ap.add_argument("--overlay")
    a = ap.parse_args()
    w, h, d = frame(a.clip, a.frame)
    Y = list(d[:w * h])
    cw = w // 2
    U = d[w * h:w * h + cw * (h // 2)]
    V = d[w * h + cw * (h // 2):]
    if a.mean > 1:
        acc = [float(v) for v in Y]
        for k in range(1, a.mean):
            _, _, dk = frame(a.clip, a.frame + k)
            for i in range(w * h):
                acc[i] += dk[i]
        Y = [v / a.mean for v in acc]
    mask = None
    if a.overlay:
        m = open(a.overlay, "rb").read()
        mask = m[-w * h:]
    x0, y0, cwid, chei = (0, 0, w, h) if not a.crop else a.crop
    s = a.scale
    ow, oh = cwid // s, chei // s
    out = bytearray(ow * oh * 3)
    for oy in range(oh):
        for ox in range(ow):
            r = g = b = 0.0
            for dy in range(s):
                for dx in range(s):
                    x, y = x0 + ox * s + dx, y0 + oy * s + dy
                    yy = 1.164383 * (Y[y * w + x] - 16)
                    cb = U[(y // 2) * cw + x // 2] - 128
                    cr = V[(y // 2) * cw + x // 2] - 128
                    if a.mean > 1:
                        cb = cr = 0
                    rr = yy + 1.596027 * cr
                    gg = yy - 0.391762 * cb - 0.812968 * cr
                    bb = yy + 2.017232 * cb
                    if mask is not None and mask[y * w + x] >= 128:
                        rr, gg, bb = 0.6 * rr + 0.4 * 255, 0.6 * gg, 0.6 * bb
                    r += rr
                    g += gg
                    b += bb
            n = s * s
            i = (oy * ow + ox) * 3
            out[i] = max(0, min(255, int(r / n + 0.5)))
            out[i + 1] = max(0, min(255, int(g / n + 0.5)))
            out[i + 2] = max(0, min(255, int(b / n + 0.5)))
    png(a.out, ow, oh, bytes(out))


if __name__ == "__main__":
    main()
