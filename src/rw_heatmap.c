/* rw_heatmap.c - likelihood pictures (see rw_heatmap.h). */
#include "rw_heatmap.h"

#include <math.h>
#include <string.h>

void rw_resize_bilinear_u8(const uint8_t *src, int sw, int sh, uint8_t *dst, int dw, int dh)
{
    for (int y = 0; y < dh; y++) {
        /* source coordinate in Q8 */
        long fy = ((long)(2 * y + 1) * sh * 128) / dh - 128;
        if (fy < 0)
            fy = 0;
        int y0 = (int)(fy >> 8), wy = (int)(fy & 255);
        if (y0 >= sh - 1) {
            y0 = sh - 1;
            wy = 0;
        }
        int y1 = y0 + 1 < sh ? y0 + 1 : y0;
        for (int x = 0; x < dw; x++) {
            long fx = ((long)(2 * x + 1) * sw * 128) / dw - 128;
            if (fx < 0)
                fx = 0;
            int x0 = (int)(fx >> 8), wx = (int)(fx & 255);
            if (x0 >= sw - 1) {
                x0 = sw - 1;
                wx = 0;
            }
            int x1 = x0 + 1 < sw ? x0 + 1 : x0;
            int a = src[(size_t)y0 * sw + x0], b = src[(size_t)y0 * sw + x1];
            int c = src[(size_t)y1 * sw + x0], d = src[(size_t)y1 * sw + x1];
            int top = a * (256 - wx) + b * wx, bot = c * (256 - wx) + d * wx; /* Q8 */
            dst[(size_t)y * dw + x] = (uint8_t)((top * (256 - wy) + bot * wy + 32768) >> 16);
        }
    }
}

/* Piecewise-linear "inferno"-like map: dark purple, red, orange, yellow. */
void rw_colormap(int i, uint8_t rgb[3])
{
    static const uint8_t stops[6][3] = {{20, 11, 52},  {87, 16, 110},  {188, 55, 84},
                                        {249, 142, 9}, {252, 210, 40}, {252, 255, 164}};
    if (i < 0)
        i = 0;
    if (i > 255)
        i = 255;
    int seg = i * 5 / 256, t = i * 5 - seg * 256; /* t in 0..255 of the segment */
    if (seg >= 5) {
        seg = 4;
        t = 255;
    }
    for (int c = 0; c < 3; c++)
        rgb[c] = (uint8_t)((stops[seg][c] * (255 - t) + stops[seg + 1][c] * t + 127) / 255);
}

/* 3x5 glyphs for labels: digits, '.', and the letters of the units. */
static const char glyph_chars[] = "0123456789.ms/pxf -";
static const uint8_t glyph[][5] = {
    {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
    {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7},
    {0, 0, 0, 0, 2}, {0, 6, 7, 5, 5}, {0, 3, 4, 1, 6}, {1, 1, 2, 4, 4}, {0, 6, 5, 6, 4},
    {0, 5, 2, 2, 5}, {3, 4, 6, 4, 4}, {0, 0, 0, 0, 0}, {0, 0, 7, 0, 0},
};

static void put_px(uint8_t *img, int w, int h, int x, int y, const uint8_t c[3])
{
    if (x < 0 || y < 0 || x >= w || y >= h)
        return;
    memcpy(img + ((size_t)y * w + x) * 3, c, 3);
}

void rw_draw_text(uint8_t *img, int w, int h, int x, int y, int scale, const char *s,
                  const uint8_t fg[3], const uint8_t bg[3])
{
    for (; *s; s++, x += 4 * scale) {
        const char *at = strchr(glyph_chars, *s);
        if (!at || !*s)
            continue;
        int g = (int)(at - glyph_chars);
        for (int ry = -1; ry < 6; ry++)
            for (int rx = -1; rx < 4; rx++) {
                int on = ry >= 0 && ry < 5 && rx >= 0 && rx < 3 && ((glyph[g][ry] >> (2 - rx)) & 1);
                for (int sy = 0; sy < scale; sy++)
                    for (int sx = 0; sx < scale; sx++)
                        put_px(img, w, h, x + rx * scale + sx, y + ry * scale + sy, on ? fg : bg);
            }
    }
}

void rw_draw_line(uint8_t *img, int w, int h, double x0, double y0, double x1, double y1, int thick,
                  const uint8_t c[3])
{
    if (!isfinite(x0) || !isfinite(y0) || !isfinite(x1) || !isfinite(y1))
        return;
    /* clip to the image grown by the line's width (Liang-Barsky), so the
     * steps below are bounded by the image's size whatever the end points */
    double m = thick + 1, lo[2] = {-m, -m}, hi[2] = {w - 1 + m, h - 1 + m};
    double t0 = 0, t1 = 1, d[2] = {x1 - x0, y1 - y0}, q0[2] = {x0, y0};
    for (int a = 0; a < 2; a++) {
        if (d[a] == 0) {
            if (q0[a] < lo[a] || q0[a] > hi[a])
                return;
            continue;
        }
        double ta = (lo[a] - q0[a]) / d[a], tb = (hi[a] - q0[a]) / d[a];
        if (ta > tb) {
            double tmp = ta;
            ta = tb;
            tb = tmp;
        }
        t0 = ta > t0 ? ta : t0;
        t1 = tb < t1 ? tb : t1;
        if (t0 > t1)
            return;
    }
    x1 = x0 + t1 * d[0];
    y1 = y0 + t1 * d[1];
    x0 += t0 * d[0];
    y0 += t0 * d[1];
    double dx = x1 - x0, dy = y1 - y0;
    double len = fabs(dx) > fabs(dy) ? fabs(dx) : fabs(dy);
    int n = len > 1e6 ? 1000000 : (int)len + 1;
    double inv = 1.0 / n;
    int r0 = -(thick - 1) / 2, r1 = thick / 2;
    for (int k = 0; k <= n; k++) {
        int x = (int)floor(x0 + dx * k * inv + 0.5), y = (int)floor(y0 + dy * k * inv + 0.5);
        for (int a = r0; a <= r1; a++)
            for (int b = r0; b <= r1; b++)
                put_px(img, w, h, x + a, y + b, c);
    }
}

void rw_heatmap_render(const uint8_t *lik, const uint8_t *bg_rgb, int w, int h, double alpha,
                       uint8_t *out_rgb)
{
    int a256 = (int)(alpha * 256 + 0.5);
    uint8_t lut[256][3];
    for (int i = 0; i < 256; i++)
        rw_colormap(i, lut[i]);
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++) {
        int l = lik[i];
        int wgt = (a256 * l + 127) / 255; /* Q8 opacity */
        for (int c = 0; c < 3; c++)
            out_rgb[3 * i + c] =
                (uint8_t)((bg_rgb[3 * i + c] * (256 - wgt) + lut[l][c] * wgt + 128) >> 8);
    }
    /* Colour bar: right edge, 60 % of the height, labels 1.0 / 0.5 / 0.0. */
    int scale = h >= 540 ? 3 : (h >= 270 ? 2 : 1);
    int bw = w / 40 > 6 ? w / 40 : 6;
    int bh = h * 6 / 10;
    int label_w = 3 * 4 * scale + 2 * scale;
    int x0 = w - bw - label_w - 4 * scale, y0 = (h - bh) / 2;
    if (x0 < 0 || bh < 8)
        return;
    const uint8_t white[3] = {255, 255, 255}, black[3] = {0, 0, 0};
    for (int y = -1; y <= bh; y++)
        for (int x = -1; x <= bw; x++) {
            if (y < 0 || y == bh || x < 0 || x == bw) {
                put_px(out_rgb, w, h, x0 + x, y0 + y, black);
                continue;
            }
            int l = bh > 1 ? 255 - (y * 255) / (bh - 1) : 255;
            put_px(out_rgb, w, h, x0 + x, y0 + y, lut[l]);
        }
    int tx = x0 + bw + 2 * scale;
    rw_draw_text(out_rgb, w, h, tx, y0, scale, "1.0", white, black);
    rw_draw_text(out_rgb, w, h, tx, y0 + bh / 2 - 2 * scale, scale, "0.5", white, black);
    rw_draw_text(out_rgb, w, h, tx, y0 + bh - 5 * scale, scale, "0.0", white, black);
}
