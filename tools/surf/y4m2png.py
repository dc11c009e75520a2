#!/usr/bin/env python3
"""y4m2png.py - one frame of a 4:2:0 YUV4MPEG2 clip (BT.601 studio range, as
ripwatch-surf writes it) as an RGB PNG, with the python3 standard library only.

    python3 tools/surf/y4m2png.py CLIP.y4m FRAME OUT.png [--scale N] [--width W]
                                  [--crop X Y W H] [--mean K] [--overlay MASK.pgm]

--scale N averages N x N blocks; --width W then resamples (area average) to
W pixels across; --crop cuts a rectangle (full-resolution pixels) first; --mean K averages K frames from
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


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def png(path, w, h, rgb):
    """RGB PNG; each row with the filter (None, Sub, Up, Average, Paeth)
    whose output has the smallest sum of magnitudes"""
    rows = []
    prev = bytes(w * 3)
    for y in range(h):
        row = rgb[y * w * 3:(y + 1) * w * 3]
        cands = []
        left = bytes(3) + row[:-3]
        upleft = bytes(3) + prev[:-3]
        cands.append(bytes(row))
        cands.append(bytes((row[i] - left[i]) & 255 for i in range(len(row))))
        cands.append(bytes((row[i] - prev[i]) & 255 for i in range(len(row))))
        cands.append(bytes((row[i] - ((left[i] + prev[i]) >> 1)) & 255 for i in range(len(row))))
        cands.append(bytes((row[i] - _paeth(left[i], prev[i], upleft[i])) & 255 for i in range(len(row))))
        best = min(range(5), key=lambda k: sum(v if v < 128 else 256 - v for v in cands[k]))
        rows.append(bytes([best]) + cands[best])
        prev = row
    raw = b"".join(rows)
    def chunk(t, d):
        c = struct.pack(">I", len(d)) + t + d
        return c + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(data)


def _weights(n_in, n_out):
    """for each output sample, (input index, weight) pairs of an area average"""
    sc = n_in / n_out
    res = []
    for o in range(n_out):
        a, b = o * sc, (o + 1) * sc
        ws = []
        i = int(a)
        while i < b and i < n_in:
            w = min(b, i + 1) - max(a, i)
            if w > 0:
                ws.append((i, w / sc))
            i += 1
        res.append(ws)
    return res


def resample(rgb, w, h, nw):
    nh = max(1, round(h * nw / w))
    wx, wy = _weights(w, nw), _weights(h, nh)
    tmp = [[0.0] * (nw * 3) for _ in range(h)]
    for y in range(h):
        row = rgb[y * w * 3:(y + 1) * w * 3]
        t = tmp[y]
        for x, ws in enumerate(wx):
            for c in range(3):
                t[x * 3 + c] = sum(row[i * 3 + c] * wt for i, wt in ws)
    out = bytearray(nw * nh * 3)
    for y, ws in enumerate(wy):
        for x in range(nw * 3):
            out[y * nw * 3 + x] = max(0, min(255, int(sum(tmp[i][x] * wt for i, wt in ws) + 0.5)))
    return out, nw, nh


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("clip")
    ap.add_argument("frame", type=int)
    ap.add_argument("out")
    ap.add_argument("--scale", type=int, default=1)
    ap.add_argument("--width", type=int, help="resample (area average) to this width, keeping the aspect")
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
    if a.width and a.width < ow:
        out, ow, oh = resample(out, ow, oh, a.width)
    png(a.out, ow, oh, bytes(out))


if __name__ == "__main__":
    main()
