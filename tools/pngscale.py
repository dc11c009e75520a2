#!/usr/bin/env python3
"""pngscale.py - shrink a PNG by an integer factor (box average), for the
pictures in docs/ (ripwatch writes its pictures at the input's size).

    python3 tools/pngscale.py IN.png OUT.png FACTOR

Reads 8-bit greyscale, RGB or RGBA PNGs without interlacing (what OpenCV
writes), every filter type; writes RGB or greyscale, filter 0, zlib level 9.
Only the Python standard library.
"""
import struct
import sys
import zlib


def read_png(path):
    b = open(path, "rb").read()
    if b[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("%s: not a PNG file" % path)
    pos, idat, w = 8, b"", None
    while pos + 8 <= len(b):
        n, t = struct.unpack(">I4s", b[pos:pos + 8])
        d = b[pos + 8:pos + 8 + n]
        pos += 12 + n
        if t == b"IHDR":
            w, h, depth, ctype, _, _, inter = struct.unpack(">IIBBBBB", d)
            if depth != 8 or ctype not in (0, 2, 6) or inter:
                raise ValueError("%s: only 8-bit grey/RGB/RGBA without interlacing" % path)
        elif t == b"IDAT":
            idat += d
        elif t == b"IEND":
            break
    if w is None:
        raise ValueError("%s: no IHDR" % path)
    ch = {0: 1, 2: 3, 6: 4}[ctype]
    raw = zlib.decompress(idat)
    stride = w * ch
    out = bytearray(h * stride)
    prev = bytearray(stride)
    p = 0
    for y in range(h):
        ft = raw[p]
        line = bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        if ft == 1:
            for x in range(ch, stride):
                line[x] = (line[x] + line[x - ch]) & 255
        elif ft == 2:
            for x in range(stride):
                line[x] = (line[x] + prev[x]) & 255
        elif ft == 3:
            for x in range(stride):
                a = line[x - ch] if x >= ch else 0
                line[x] = (line[x] + ((a + prev[x]) >> 1)) & 255
        elif ft == 4:
            for x in range(stride):
                a = line[x - ch] if x >= ch else 0
                c = prev[x - ch] if x >= ch else 0
                up = prev[x]
                pa, pb, pc = abs(up - c), abs(a - c), abs(a + up - 2 * c)
                pr = a if pa <= pb and pa <= pc else (up if pb <= pc else c)
                line[x] = (line[x] + pr) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return w, h, ch, out


def shrink(w, h, ch, pix, k):
    keep = 3 if ch == 4 else ch
    W, H = w // k, h // k
    out = bytearray(W * H * keep)
    kk = k * k
    for Y in range(H):
        rows = [pix[(Y * k + j) * w * ch:(Y * k + j + 1) * w * ch] for j in range(k)]
        for X in range(W):
            for c in range(keep):
                s = 0
                for r in rows:
                    s += sum(r[(X * k + i) * ch + c] for i in range(k))
                out[(Y * W + X) * keep + c] = (s + kk // 2) // kk
    return W, H, keep, out


def write_png(path, w, h, ch, pix):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    ctype = {1: 0, 3: 2}[ch]
    raw = b"".join(b"\x00" + bytes(pix[y * w * ch:(y + 1) * w * ch]) for y in range(h))
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, ctype, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def scale(src, dst, k):
    w, h, ch, pix = read_png(src)
    write_png(dst, *shrink(w, h, ch, pix, k))


if __name__ == "__main__":
    if len(sys.argv) != 4 or not sys.argv[3].isdigit() or int(sys.argv[3]) < 1:
        sys.stderr.write("usage: pngscale.py IN.png OUT.png FACTOR\n")
        sys.exit(2)
    try:
        scale(sys.argv[1], sys.argv[2], int(sys.argv[3]))
    except (OSError, ValueError, zlib.error) as e:
        sys.stderr.write("pngscale: %s\n" % e)
        sys.exit(1)
