/* rw_texture.c - structure-texture split of a grey frame (rw_texture.h). */
#include "rw_texture.h"

#include <string.h>

#include "rw_simd.h"

void rw_texture_layout(rw_texture *t, rw_arena *a, int w, int h)
{
    memset(t, 0, sizeof *t);
    t->w = w;
    t->h = h;
    t->hsum = rw_arena_array(a, (size_t)w * h, sizeof *t->hsum);
    t->col = rw_arena_array(a, (size_t)w, sizeof *t->col);
    t->out = rw_arena_alloc(a, (size_t)w * h);
    t->simd = rw_simd_have_avx2();
}

void rw_texture_reset(rw_texture *t, int r, double contrast, double tau_frames)
{
    t->r = r < 1 ? 1 : r > RW_TEXTURE_MAX_R ? RW_TEXTURE_MAX_R : r;
    t->contrast = contrast;
    t->tau_frames = tau_frames < 1 ? 1 : tau_frames;
    t->mean_abs = 0;
    t->gain = 1;
}

static inline int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* The box sum at x of one row with clamped (replicated) taps. */
static uint16_t hsum_edge(const uint8_t *row, int w, int r, int x)
{
    uint32_t s = 0;
    for (int d = -r; d <= r; d++)
        s += row[clampi(x + d, 0, w - 1)];
    return (uint16_t)s;
}

/* Horizontal box sums of one row, edges replicated: the interior [xa, xb)
 * as 2r + 1 shifted adds (vectorised), the ends with clamped taps. The same
 * sums as a running sum would give; at most 33 x 255 < 2^16. */
static void hsum_row(const uint8_t *restrict row, int w, int r, uint16_t *restrict o)
{
    int xa = r < w ? r : w, xb = w - r > xa ? w - r : xa;
    for (int x = xa; x < xb; x++)
        o[x] = row[x - r];
    for (int d = -r + 1; d <= r; d++)
        for (int x = xa; x < xb; x++)
            o[x] = (uint16_t)(o[x] + row[x + d]);
    for (int x = 0; x < xa; x++)
        o[x] = hsum_edge(row, w, r, x);
    for (int x = xb; x < w; x++)
        o[x] = hsum_edge(row, w, r, x);
}

/* One output row and its sum of |tv|. |tv| <= 255 area and |k| <= 16 * 65536
 * / area + 1 (the caller's gain is at most 16; clamped below), so
 * |tv k| + 2^15 < 2^31: int32 throughout. abs: |tv| < 2^19, and a row has at
 * most 4096 pixels (input.max_side), so the row's sum is below 2^31. */
static void out_row(int w, const uint8_t *restrict row, const int32_t *restrict col, int32_t area,
                    int32_t k, uint8_t *restrict o, uint32_t *abs_out)
{
    uint32_t abs_sum = 0;
    for (int x = 0; x < w; x++) {
        int32_t tv = (int32_t)row[x] * area - col[x];
        abs_sum += (uint32_t)(tv < 0 ? -tv : tv);
        int32_t v = 128 + ((tv * k + (1 << 15)) >> 16);
        o[x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
    }
    *abs_out = abs_sum;
}

static void col_update(int w, int32_t *restrict col, const uint16_t *restrict add,
                       const uint16_t *restrict sub)
{
    for (int x = 0; x < w; x++)
        col[x] += (int32_t)add[x] - (int32_t)sub[x];
}

static RW_ALWAYS_INLINE void kernel_body(const uint8_t *g, int w, int h, int r, int32_t k_q16,
                                         uint16_t *hsum, int32_t *col, uint8_t *out, uint64_t *res)
{
    const int n = 2 * r + 1, area = n * n;
    const int32_t kmax = (16 * 65536 + area / 2) / area + 1; /* once per frame */
    int32_t k = k_q16 > kmax ? kmax : k_q16 < -kmax ? -kmax : k_q16;
    for (int y = 0; y < h; y++)
        hsum_row(g + (size_t)y * w, w, r, hsum + (size_t)y * w);
    /* vertical running sums per column */
    for (int x = 0; x < w; x++)
        col[x] = 0;
    for (int d = -r; d <= r; d++) {
        const uint16_t *hr = hsum + (size_t)clampi(d, 0, h - 1) * w;
        for (int x = 0; x < w; x++)
            col[x] += hr[x];
    }
    uint64_t abs_sum = 0;
    for (int y = 0; y < h; y++) {
        uint32_t a;
        out_row(w, g + (size_t)y * w, col, area, k, out + (size_t)y * w, &a);
        abs_sum += a;
        col_update(w, col, hsum + (size_t)clampi(y + r + 1, 0, h - 1) * w,
                   hsum + (size_t)clampi(y - r, 0, h - 1) * w);
    }
    *res = abs_sum / (uint64_t)area;
}

/* baseline and AVX2 builds (rw_simd.h), the same bits (test_texture) */
RW_SIMD_PAIR(kernel,
             (const uint8_t *g, int w, int h, int r, int32_t k_q16, uint16_t *hsum, int32_t *col,
              uint8_t *out, uint64_t *res),
             (g, w, h, r, k_q16, hsum, col, out, res))

uint64_t rw_texture_kernel_simd(const uint8_t *g, int w, int h, int r, int32_t k_q16,
                                uint16_t *hsum, int32_t *col, uint8_t *out, int simd)
{
    uint64_t res;
    RW_SIMD_CALL(simd, kernel, (g, w, h, r, k_q16, hsum, col, out, &res));
    return res;
}

uint64_t rw_texture_kernel(const uint8_t *g, int w, int h, int r, int32_t k_q16, uint16_t *hsum,
                           int32_t *col, uint8_t *out)
{
    return rw_texture_kernel_simd(g, w, h, r, k_q16, hsum, col, out, rw_simd_have_avx2());
}

void rw_texture_frame(rw_texture *t, const uint8_t *g)
{
    const int n = 2 * t->r + 1;
    double gain = 1;
    if (t->contrast > 0 && t->mean_abs > 0) {
        gain = t->contrast / t->mean_abs;
        gain = gain < 0.25 ? 0.25 : gain > 16 ? 16 : gain;
    }
    int32_t k = (int32_t)(gain * 65536.0 / (n * n) + 0.5);
    uint64_t s = rw_texture_kernel_simd(g, t->w, t->h, t->r, k, t->hsum, t->col, t->out, t->simd);
    double m = (double)s / ((double)t->w * t->h);
    if (t->contrast > 0 && t->mean_abs <= 0) {
        /* the first frame: scale it by its own contrast, start the average */
        t->mean_abs = m > 0.05 ? m : 0.05;
        gain = t->contrast / t->mean_abs;
        gain = gain < 0.25 ? 0.25 : gain > 16 ? 16 : gain;
        k = (int32_t)(gain * 65536.0 / (n * n) + 0.5);
        rw_texture_kernel_simd(g, t->w, t->h, t->r, k, t->hsum, t->col, t->out, t->simd);
    } else if (t->contrast > 0) {
        t->mean_abs += (m - t->mean_abs) / t->tau_frames;
        if (t->mean_abs < 0.05)
            t->mean_abs = 0.05;
    }
    t->gain = gain;
}
