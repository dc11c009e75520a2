/* rw_activity.c - the colour-free water cue (rw_activity.h). */
#include "rw_activity.h"

#include <string.h>

#include "rw_fixed.h"
#include "rw_motion.h"
#include "rw_plane.h"
#include "rw_simd.h"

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
    a->simd = rw_simd_have_avx2();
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

/* The running means of a run of n pixels. v = aligned + off saturated to
 * 0..65535 (Q8 grey around 128); v2 = v^2 / 256 rounded (at most 2^24: the
 * square is below 2^32, uint32); m += (x - m) k / 65536 rounded, with the
 * differences int32 (|v - m1| < 2^16, |v2 - m2| < 2^25) and the products
 * int64 (k <= 2^16). A pixel seen for the first time takes the frame's
 * values as they are. Branch-free selects and restrict buffers, so the loop
 * vectorises (AVX2: 32 x 32 -> 64-bit multiplies). */
static RW_ALWAYS_INLINE void avg_run_body(int n, const uint16_t *restrict aligned, int32_t off,
                                          int32_t k, uint16_t *restrict m1, uint32_t *restrict m2,
                                          uint8_t *restrict seen)
{
    for (int i = 0; i < n; i++) {
        int32_t v = aligned[i] + off;
        v = v < 0 ? 0 : v > 65535 ? 65535 : v;
        uint32_t v2 = ((uint32_t)v * (uint32_t)v + (1u << 7)) >> 8;
        int32_t a1 = m1[i], a2 = (int32_t)m2[i];
        int32_t n1 = a1 + (int32_t)(((int64_t)(v - a1) * k + (1 << 15)) >> 16);
        int32_t n2 = a2 + (int32_t)(((int64_t)((int32_t)v2 - a2) * k + (1 << 15)) >> 16);
        n1 = n1 < 0 ? 0 : n1 > 65535 ? 65535 : n1;
        n2 = n2 < 0 ? 0 : n2;
        int s = seen[i] != 0;
        m1[i] = (uint16_t)(s ? n1 : v);
        m2[i] = s ? (uint32_t)n2 : v2;
        seen[i] = 1;
    }
}

RW_SIMD_PAIR(avg_run,
             (int n, const uint16_t *restrict aligned, int32_t off, int32_t k,
              uint16_t *restrict m1, uint32_t *restrict m2, uint8_t *restrict seen),
             (n, aligned, off, k, m1, m2, seen))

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
    /* one division per frame; off is within -32767..32768 */
    int64_t off = cnt > 0 ? (128 << 8) - sum / cnt : 0;
    for (int y = y0; y < y1; y++) {
        size_t o = (size_t)y * w + (size_t)x0;
        RW_SIMD_CALL(a->simd, avg_run,
                     (x1 - x0, a->aligned + o, (int32_t)off, a->gain_q16, a->m1 + o, a->m2 + o,
                      a->seen + o));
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
    rw_plane_shift16(a->m1, w, h, sx, sy);
    rw_plane_shift32(a->m2, w, h, sx, sy);
    rw_plane_shift8(a->seen, w, h, sx, sy);
    rw_plane_shift8(a->sea, w, h, sx, sy);
}
