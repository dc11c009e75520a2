/* rw_texture.c - structure-texture split of a grey frame (rw_texture.h). */
#include "rw_texture.h"

#include <string.h>

void rw_texture_layout(rw_texture *t, rw_arena *a, int w, int h)
{
    memset(t, 0, sizeof *t);
    t->w = w;
    t->h = h;
    t->hsum = rw_arena_array(a, (size_t)w * h, sizeof *t->hsum);
    t->col = rw_arena_array(a, (size_t)w, sizeof *t->col);
    t->out = rw_arena_alloc(a, (size_t)w * h);
}

void rw_texture_reset(rw_texture *t, int r, double contrast, double tau_frames)
{
    t->r = r < 1 ? 1 : r > RW_TEXTURE_MAX_R ? RW_TEXTURE_MAX_R : r;
    t->contrast = contrast;
    t->tau_frames = tau_frames < 1 ? 1 : tau_frames;
    t->mean_abs = 0;
    t->gain = 1;
}

static inline int clampi(int v, int lo, int hi) { return v < lo ? lo : v > hi ? hi : v; }

uint64_t rw_texture_kernel(const uint8_t *g, int w, int h, int r, int32_t k_q16, uint16_t *hsum,
                           int32_t *col, uint8_t *out)
{
    const int n = 2 * r + 1, area = n * n;
    /* horizontal sums, edges replicated: a running sum along the row */
    for (int y = 0; y < h; y++) {
        const uint8_t *row = g + (size_t)y * w;
        uint16_t *o = hsum + (size_t)y * w;
        uint32_t s = 0;
        for (int d = -r; d <= r; d++)
            s += row[clampi(d, 0, w - 1)];
        for (int x = 0; x < w; x++) {
            o[x] = (uint16_t)s;
            s += row[clampi(x + r + 1, 0, w - 1)];
            s -= row[clampi(x - r, 0, w - 1)];
        }
    }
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
        const uint8_t *row = g + (size_t)y * w;
        uint8_t *o = out + (size_t)y * w;
        for (int x = 0; x < w; x++) {
            int32_t tv = (int32_t)row[x] * area - col[x]; /* |tv| < 2^18 */
            abs_sum += (uint64_t)(tv < 0 ? -tv : tv);
            int64_t v = 128 + (((int64_t)tv * k_q16 + (1 << 15)) >> 16);
            o[x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
        const uint16_t *add = hsum + (size_t)clampi(y + r + 1, 0, h - 1) * w;
        const uint16_t *sub = hsum + (size_t)clampi(y - r, 0, h - 1) * w;
        for (int x = 0; x < w; x++)
            col[x] += (int32_t)add[x] - (int32_t)sub[x];
    }
    return abs_sum / (uint64_t)area;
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
    uint64_t s = rw_texture_kernel(g, t->w, t->h, t->r, k, t->hsum, t->col, t->out);
    double m = (double)s / ((double)t->w * t->h);
    if (t->contrast > 0 && t->mean_abs <= 0) {
        /* the first frame: scale it by its own contrast, start the average */
        t->mean_abs = m > 0.05 ? m : 0.05;
        gain = t->contrast / t->mean_abs;
        gain = gain < 0.25 ? 0.25 : gain > 16 ? 16 : gain;
        k = (int32_t)(gain * 65536.0 / (n * n) + 0.5);
        rw_texture_kernel(g, t->w, t->h, t->r, k, t->hsum, t->col, t->out);
    } else if (t->contrast > 0) {
        t->mean_abs += (m - t->mean_abs) / t->tau_frames;
        if (t->mean_abs < 0.05)
            t->mean_abs = 0.05;
    }
    t->gain = gain;
}
