/* rw_texture.c - structure-texture split of a grey frame (rw_texture.h). */
#include "rw_texture.h"

#include <string.h>

#include "rw_simd.h"

void rw_texture_layout(rw_texture *t, rw_arena *a, int w, int h)
{
    rw_texture_layout_bands(t, a, w, h, 1);
}

void rw_texture_layout_bands(rw_texture *t, rw_arena *a, int w, int h, int nbands)
{
    memset(t, 0, sizeof *t);
    t->w = w;
    t->h = h;
    t->nbands = nbands < 1 ? 1 : (nbands > RW_MAX_BANDS ? RW_MAX_BANDS : nbands);
    t->hsum = rw_arena_array(a, (size_t)w * h, sizeof *t->hsum);
    t->col = rw_arena_array(a, (size_t)w * t->nbands, sizeof *t->col);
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

/* The factor k clamped so that the output's arithmetic stays in 32 bits. */
static int32_t clamp_k(int r, int32_t k_q16)
{
    const int n = 2 * r + 1, area = n * n;
    const int32_t kmax = (16 * 65536 + area / 2) / area + 1; /* once per frame */
    return k_q16 > kmax ? kmax : k_q16 < -kmax ? -kmax : k_q16;
}

/* Rows y0 .. y1 - 1 of the horizontal sums. */
static RW_ALWAYS_INLINE void hsums_body(const uint8_t *g, int w, int r, uint16_t *hsum, int y0,
                                        int y1)
{
    for (int y = y0; y < y1; y++)
        hsum_row(g + (size_t)y * w, w, r, hsum + (size_t)y * w);
}

/* Output rows y0 .. y1 - 1 from the horizontal sums of rows y0 - r .. y1 + r
 * (clamped), with col (w) as the running column sums: at row y they are
 * the sums of rows y - r .. y + r exactly, however they were reached. The
 * sum of |tv| of the rows into *abs_sum (not yet divided by the area). */
static RW_ALWAYS_INLINE void vert_body(const uint8_t *g, int w, int h, int r, int32_t k,
                                       const uint16_t *hsum, int32_t *col, uint8_t *out, int y0,
                                       int y1, uint64_t *abs_out)
{
    const int n = 2 * r + 1, area = n * n;
    for (int x = 0; x < w; x++)
        col[x] = 0;
    for (int d = -r; d <= r; d++) {
        const uint16_t *hr = hsum + (size_t)clampi(y0 + d, 0, h - 1) * w;
        for (int x = 0; x < w; x++)
            col[x] += hr[x];
    }
    uint64_t abs_sum = 0;
    for (int y = y0; y < y1; y++) {
        uint32_t a;
        out_row(w, g + (size_t)y * w, col, area, k, out + (size_t)y * w, &a);
        abs_sum += a;
        col_update(w, col, hsum + (size_t)clampi(y + r + 1, 0, h - 1) * w,
                   hsum + (size_t)clampi(y - r, 0, h - 1) * w);
    }
    *abs_out = abs_sum;
}

static RW_ALWAYS_INLINE void kernel_body(const uint8_t *g, int w, int h, int r, int32_t k_q16,
                                         uint16_t *hsum, int32_t *col, uint8_t *out, uint64_t *res)
{
    const int n = 2 * r + 1, area = n * n;
    hsums_body(g, w, r, hsum, 0, h);
    uint64_t abs_sum;
    vert_body(g, w, h, r, clamp_k(r, k_q16), hsum, col, out, 0, h, &abs_sum);
    *res = abs_sum / (uint64_t)area;
}

RW_SIMD_PAIR(hsums, (const uint8_t *g, int w, int r, uint16_t *hsum, int y0, int y1),
             (g, w, r, hsum, y0, y1))
RW_SIMD_PAIR(vert,
             (const uint8_t *g, int w, int h, int r, int32_t k, const uint16_t *hsum, int32_t *col,
              uint8_t *out, int y0, int y1, uint64_t *abs_out),
             (g, w, h, r, k, hsum, col, out, y0, y1, abs_out))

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

/* The kernel in row bands: the horizontal sums, then (a second run: a
 * band's rows read the sums of the rows around it) the output rows, each
 * band with its own column sums; the bands' sums of |tv| added in band
 * order. The same bits as rw_texture_kernel_simd. */
typedef struct {
    rw_texture *t;
    const uint8_t *g;
    int32_t k;
} tex_job;

static void hsums_band(void *arg, int b, int nb)
{
    const tex_job *j = arg;
    rw_texture *t = j->t;
    RW_SIMD_CALL(t->simd, hsums,
                 (j->g, t->w, t->r, t->hsum, rw_band_lo(t->h, b, nb), rw_band_lo(t->h, b + 1, nb)));
}

static void vert_band(void *arg, int b, int nb)
{
    const tex_job *j = arg;
    rw_texture *t = j->t;
    RW_SIMD_CALL(t->simd, vert,
                 (j->g, t->w, t->h, t->r, j->k, t->hsum, t->col + (size_t)b * t->w, t->out,
                  rw_band_lo(t->h, b, nb), rw_band_lo(t->h, b + 1, nb), &t->band_abs[b]));
}

static uint64_t kernel_run(rw_texture *t, const uint8_t *g, int32_t k_q16, const rw_runner *run,
                           int nb)
{
    if (nb <= 1)
        return rw_texture_kernel_simd(g, t->w, t->h, t->r, k_q16, t->hsum, t->col, t->out, t->simd);
    tex_job j = {t, g, clamp_k(t->r, k_q16)};
    rw_run_bands(run, nb, hsums_band, &j);
    rw_run_bands(run, nb, vert_band, &j);
    uint64_t s = 0;
    for (int b = 0; b < nb; b++)
        s += t->band_abs[b];
    const int n = 2 * t->r + 1;
    return s / (uint64_t)(n * n);
}

void rw_texture_frame(rw_texture *t, const uint8_t *g)
{
    rw_texture_frame_run(t, g, NULL);
}

void rw_texture_frame_run(rw_texture *t, const uint8_t *g, const rw_runner *run)
{
    int nb = t->nbands < t->h ? t->nbands : t->h;
    const int n = 2 * t->r + 1;
    double gain = 1;
    if (t->contrast > 0 && t->mean_abs > 0) {
        gain = t->contrast / t->mean_abs;
        gain = gain < 0.25 ? 0.25 : gain > 16 ? 16 : gain;
    }
    int32_t k = (int32_t)(gain * 65536.0 / (n * n) + 0.5);
    uint64_t s = kernel_run(t, g, k, run, nb);
    double m = (double)s / ((double)t->w * t->h);
    if (t->contrast > 0 && t->mean_abs <= 0) {
        /* the first frame: scale it by its own contrast, start the average */
        t->mean_abs = m > 0.05 ? m : 0.05;
        gain = t->contrast / t->mean_abs;
        gain = gain < 0.25 ? 0.25 : gain > 16 ? 16 : gain;
        k = (int32_t)(gain * 65536.0 / (n * n) + 0.5);
        kernel_run(t, g, k, run, nb);
    } else if (t->contrast > 0) {
        t->mean_abs += (m - t->mean_abs) / t->tau_frames;
        if (t->mean_abs < 0.05)
            t->mean_abs = 0.05;
    }
    t->gain = gain;
}
