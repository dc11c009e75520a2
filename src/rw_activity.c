/* rw_activity.c - the colour-free water cue (rw_activity.h). */
#include "rw_activity.h"

#include <string.h>

#include "rw_fixed.h"
#include "rw_motion.h"

void rw_activity_layout(rw_activity *a, rw_arena *ar, int w, int h)
{
    memset(a, 0, sizeof *a);
    size_t n = (size_t)w * h;
    a->w = w;
    a->h = h;
    a->m1 = rw_arena_array(ar, n, sizeof *a->m1);
    a->m2 = rw_arena_array(ar, n, sizeof *a->m2);
    a->in = rw_arena_array(ar, n, sizeof *a->in);
    a->aligned = rw_arena_array(ar, n, sizeof *a->aligned);
    a->seen = rw_arena_alloc(ar, n);
    a->sea = rw_arena_alloc(ar, n);
}

void rw_activity_reset(rw_activity *a, double tau_frames)
{
    size_t n = (size_t)a->w * a->h;
    memset(a->m1, 0, n * sizeof *a->m1);
    memset(a->m2, 0, n * sizeof *a->m2);
    memset(a->seen, 0, n);
    memset(a->sea, 0, n);
    double g = tau_frames <= 1 ? 65536 : 65536.0 / tau_frames + 0.5;
    a->gain_q16 = g < 1 ? 1 : (int32_t)g;
    a->frames = 0;
    a->thr_bin = 0;
    a->eta = 0;
    a->n_sea = 0;
}

void rw_activity_update(rw_activity *a, const uint8_t *grey, double cx, double cy)
{
    int w = a->w, h = a->h;
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++)
        a->in[i] = (uint16_t)(grey[i] << 8);
    rw_motion_shift(a->in, w, h, cx, cy, a->aligned);
    /* pixels of the anchor this frame does not show keep their averages */
    int x0 = (int)(cx < 0 ? -cx + 1 : 0), x1 = (int)(cx > 0 ? w - cx - 1 : w);
    int y0 = (int)(cy < 0 ? -cy + 1 : 0), y1 = (int)(cy > 0 ? h - cy - 1 : h);
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > w ? w : x1;
    y1 = y1 > h ? h : y1;
    /* the frame's mean level is taken out (exposure changes, a cloud over
     * the whole view): only local change counts */
    int64_t sum = 0, cnt = 0;
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++) {
            sum += a->aligned[(size_t)y * w + x];
            cnt++;
        }
    int64_t off = cnt > 0 ? (128 << 8) - sum / cnt : 0; /* one division per frame */
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++) {
            size_t i = (size_t)y * w + x;
            int64_t v = a->aligned[i] + off; /* Q8, around grey 128 */
            v = v < 0 ? 0 : v > 65535 ? 65535 : v;
            int64_t v2 = (v * v + (1 << 7)) >> 8; /* grey^2 Q8, <= 65025 * 256 */
            if (!a->seen[i]) {
                a->m1[i] = (uint16_t)v;
                a->m2[i] = (uint32_t)v2;
                a->seen[i] = 1;
                continue;
            }
            int64_t m1 = a->m1[i], m2 = a->m2[i];
            m1 += ((v - m1) * a->gain_q16 + (1 << 15)) >> 16;
            m2 += ((v2 - m2) * a->gain_q16 + (1 << 15)) >> 16;
            a->m1[i] = (uint16_t)(m1 < 0 ? 0 : m1 > 65535 ? 65535 : m1);
            a->m2[i] = (uint32_t)(m2 < 0 ? 0 : m2);
        }
    a->frames++;
}

int rw_log2_bin(uint32_t v)
{
    if (v == 0)
        return 0;
    int e = 63 - rw_clz64((uint64_t)v); /* floor(log2 v) */
    uint32_t mant = e >= 4 ? (v >> (e - 4)) & 15u : (v << (4 - e)) & 15u;
    int b = 16 * e + (int)mant;
    return b > 255 ? 255 : b;
}

int rw_otsu(const uint32_t hist[256], double *eta)
{
    double tot = 0, sum = 0, sum2 = 0;
    for (int k = 0; k < 256; k++) {
        tot += hist[k];
        sum += (double)k * hist[k];
        sum2 += (double)k * k * hist[k];
    }
    *eta = 0;
    if (tot <= 0)
        return 0;
    double mean = sum / tot, var = sum2 / tot - mean * mean;
    double w0 = 0, s0 = 0, best = -1;
    int bt = 0;
    for (int t = 0; t < 255; t++) {
        w0 += hist[t];
        s0 += (double)t * hist[t];
        double w1 = tot - w0;
        if (w0 <= 0 || w1 <= 0)
            continue;
        double m0 = s0 / w0, m1 = (sum - s0) / w1;
        double b = w0 * w1 * (m0 - m1) * (m0 - m1) / (tot * tot);
        if (b > best) {
            best = b;
            bt = t;
        }
    }
    *eta = var > 0 && best > 0 ? best / var : 0;
    return bt;
}

static inline uint32_t variance_q8(const rw_activity *a, size_t i)
{
    int64_t m1 = a->m1[i];
    int64_t v = (int64_t)a->m2[i] - ((m1 * m1 + (1 << 7)) >> 8);
    return v < 0 ? 0 : (uint32_t)v;
}

void rw_activity_classify(rw_activity *a)
{
    size_t n = (size_t)a->w * a->h;
    uint32_t hist[256] = {0};
    for (size_t i = 0; i < n; i++)
        if (a->seen[i])
            hist[rw_log2_bin(variance_q8(a, i))]++;
    a->thr_bin = rw_otsu(hist, &a->eta);
    long ns = 0;
    for (size_t i = 0; i < n; i++) {
        uint8_t s = a->seen[i] && rw_log2_bin(variance_q8(a, i)) > a->thr_bin;
        a->sea[i] = s;
        ns += s;
    }
    a->n_sea = ns;
}

void rw_activity_shift(rw_activity *a, int sx, int sy)
{
    int w = a->w, h = a->h;
    int fwd = sy > 0 || (sy == 0 && sx > 0);
    for (int k = 0; k < h; k++) {
        int y = fwd ? k : h - 1 - k;
        for (int j = 0; j < w; j++) {
            int x = fwd ? j : w - 1 - j;
            int xs = x + sx, ys = y + sy;
            size_t i = (size_t)y * w + x;
            int in = xs >= 0 && xs < w && ys >= 0 && ys < h;
            size_t is = in ? (size_t)ys * w + xs : 0;
            a->m1[i] = in ? a->m1[is] : 0;
            a->m2[i] = in ? a->m2[is] : 0;
            a->seen[i] = in ? a->seen[is] : 0;
            a->sea[i] = in ? a->sea[is] : 0;
        }
    }
}
