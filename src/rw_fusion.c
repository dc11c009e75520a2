/* rw_fusion.c - hit test and likelihood accumulation (see rw_fusion.h). */
#include "rw_fusion.h"

#include "rw_error.h"

#include <math.h>
#include <string.h>

static int window_shift(int window)
{
    int k = 0;
    while (window > 0 && (1L << (k + 1)) <= window && k < 24)
        k++;
    return window > 0 ? (k < 1 ? 1 : k) : 0;
}

void rw_fusion_layout(rw_fusion *f, rw_arena *a, int w, int h, int window_frames)
{
    size_t n = (size_t)w * h;
    f->w = w;
    f->h = h;
    f->window = window_frames;
    f->cap = window_frames;
    f->plane_bytes = (n + 7) / 8;
    f->hits = rw_arena_array(a, n, sizeof *f->hits);
    f->bits = window_frames > 0 ? rw_arena_array(a, (size_t)window_frames, f->plane_bytes) : NULL;
    f->sum_x = rw_arena_array(a, n, sizeof *f->sum_x);
    f->sum_y = rw_arena_array(a, n, sizeof *f->sum_y);
    f->mean_x = rw_arena_array(a, n, sizeof *f->mean_x);
    f->mean_y = rw_arena_array(a, n, sizeof *f->mean_y);
    f->n_valid = rw_arena_array(a, n, sizeof *f->n_valid);
}

void rw_fusion_reset(rw_fusion *f, double half_angle_deg, double floor_px)
{
    size_t n = (size_t)f->w * f->h;
    memset(f->hits, 0, n * sizeof *f->hits);
    if (f->bits)
        memset(f->bits, 0, (size_t)f->window * f->plane_bytes);
    memset(f->sum_x, 0, n * sizeof *f->sum_x);
    memset(f->sum_y, 0, n * sizeof *f->sum_y);
    memset(f->mean_x, 0, n * sizeof *f->mean_x);
    memset(f->mean_y, 0, n * sizeof *f->mean_y);
    memset(f->n_valid, 0, n * sizeof *f->n_valid);
    f->plane = 0;
    f->frames = 0;
    f->total = 0;
    f->last_hits = 0;
    double c = cos(half_angle_deg * 3.14159265358979323846 / 180.0);
    f->c2_q16 = (uint32_t)(c * c * 65536.0 + 0.5);
    double fl = floor_px * RW_QF_ONE;
    f->floor2_q20 = (int64_t)(fl * fl + 0.5);
    f->window = f->cap;
    f->decay_shift = window_shift(f->window);
}

int rw_fusion_hit(int32_t fx, int32_t fy, int32_t ox, int32_t oy, uint32_t c2_q16,
                  int64_t floor2_q20)
{
    /* f Q10 (|.| <= 2^15), o Q14 unit: dot Q24, |dot| <= 2^30 + 2^30. */
    int64_t dot = (int64_t)fx * ox + (int64_t)fy * oy;
    if (dot <= 0)
        return 0;
    int64_t ff = (int64_t)fx * fx + (int64_t)fy * fy; /* Q20, <= 2^31 */
    if (ff < floor2_q20 || ff == 0)
        return 0;
    /* cos^2 theta |f|^2 |o|^2 with |o|^2 = 2^28: c2 (Q16) ff (Q20) 2^12 is
     * Q48 like dot^2; both sides < 2^62. */
    return dot * dot >= ((int64_t)c2_q16 * ff) << 12;
}

static inline int32_t sat_add32(int32_t a, int32_t b)
{
    int64_t s = (int64_t)a + b;
    return rw_sat32(s);
}

void rw_fusion_add(rw_fusion *f, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                   const rw_q14_t *oy, const uint8_t *valid)
{
    size_t n = (size_t)f->w * f->h;
    uint8_t *plane = NULL;
    if (f->window > 0) {
        /* The ring holds the last cap frames; the window counts the last
         * `window` (<= cap) of them. Forget the frame leaving the window,
         * then reuse the oldest plane of the ring. */
        if (f->frames >= f->window) {
            int old = f->plane - f->window;
            if (old < 0)
                old += f->cap;
            const uint8_t *op = f->bits + (size_t)old * f->plane_bytes;
            for (size_t i = 0; i < n; i++)
                if (op[i >> 3] & (1u << (i & 7)))
                    f->hits[i]--;
        }
        plane = f->bits + (size_t)f->plane * f->plane_bytes;
        memset(plane, 0, f->plane_bytes);
    }
    long nh = 0;
    int ds = f->decay_shift;
    for (size_t i = 0; i < n; i++) {
        if (ds) {
            f->sum_x[i] -= f->sum_x[i] >> ds;
            f->sum_y[i] -= f->sum_y[i] >> ds;
            f->mean_x[i] -= f->mean_x[i] >> ds;
            f->mean_y[i] -= f->mean_y[i] >> ds;
            f->n_valid[i] -= f->n_valid[i] >> ds;
        }
        if (!valid[i])
            continue;
        f->mean_x[i] = sat_add32(f->mean_x[i], u[i] >> 2);
        f->mean_y[i] = sat_add32(f->mean_y[i], v[i] >> 2);
        f->n_valid[i] = sat_add32(f->n_valid[i], 256); /* Q8 count, so it can decay */
        if (!rw_fusion_hit(u[i], v[i], ox[i], oy[i], f->c2_q16, f->floor2_q20))
            continue;
        f->hits[i]++;
        nh++;
        if (plane)
            plane[i >> 3] |= (uint8_t)(1u << (i & 7));
        f->sum_x[i] = sat_add32(f->sum_x[i], u[i] >> 2);
        f->sum_y[i] = sat_add32(f->sum_y[i], v[i] >> 2);
    }
    f->last_hits = nh;
    f->total++;
    if (f->window > 0) {
        f->plane = f->plane + 1 == f->cap ? 0 : f->plane + 1;
        if (f->frames < f->window)
            f->frames++;
    } else {
        f->frames++;
    }
}

/* In place a(x, y) = a(x + sx, y + sy), 0 from outside: visiting the
 * pixels in the order that reads each source before it is overwritten. */
static void shift32(void *arr, int w, int h, int sx, int sy)
{
    uint32_t *a = arr;
    int fwd = sy > 0 || (sy == 0 && sx > 0);
    for (int k = 0; k < h; k++) {
        int y = fwd ? k : h - 1 - k;
        for (int j = 0; j < w; j++) {
            int x = fwd ? j : w - 1 - j;
            int xs = x + sx, ys = y + sy;
            a[(size_t)y * w + x] = (xs < 0 || xs >= w || ys < 0 || ys >= h) ? 0 : a[(size_t)ys * w + xs];
        }
    }
}

static void shift_bits(uint8_t *pl, int w, int h, int sx, int sy)
{
    int fwd = sy > 0 || (sy == 0 && sx > 0);
    for (int k = 0; k < h; k++) {
        int y = fwd ? k : h - 1 - k;
        for (int j = 0; j < w; j++) {
            int x = fwd ? j : w - 1 - j;
            int xs = x + sx, ys = y + sy;
            size_t i = (size_t)y * w + x, is = (size_t)ys * w + xs;
            int b = !(xs < 0 || xs >= w || ys < 0 || ys >= h) && (pl[is >> 3] >> (is & 7) & 1);
            pl[i >> 3] = (uint8_t)((pl[i >> 3] & ~(1u << (i & 7))) | ((unsigned)b << (i & 7)));
        }
    }
}

void rw_fusion_shift(rw_fusion *f, int sx, int sy)
{
    if (!sx && !sy)
        return;
    int w = f->w, h = f->h;
    shift32(f->hits, w, h, sx, sy);
    shift32(f->sum_x, w, h, sx, sy);
    shift32(f->sum_y, w, h, sx, sy);
    shift32(f->mean_x, w, h, sx, sy);
    shift32(f->mean_y, w, h, sx, sy);
    shift32(f->n_valid, w, h, sx, sy);
    if (f->bits)
        for (int k = 0; k < f->cap; k++)
            shift_bits(f->bits + (size_t)k * f->plane_bytes, w, h, sx, sy);
}

int rw_fusion_set_window(rw_fusion *f, int frames)
{
    if (f->cap <= 0 || frames < 1 || frames > f->cap)
        return RW_ERANGE;
    if (frames == f->window)
        return RW_OK;
    /* Recount the hits over the last min(frames, frames fused) planes: the
     * ring still holds the last cap frames, so growing the window brings
     * back frames it had forgotten. Once per change, not per frame. */
    size_t n = (size_t)f->w * f->h;
    long have = f->total < f->cap ? f->total : f->cap;
    long use = frames < have ? frames : have;
    memset(f->hits, 0, n * sizeof *f->hits);
    for (long k = 1; k <= use; k++) {
        int idx = f->plane - (int)k;
        if (idx < 0)
            idx += f->cap;
        const uint8_t *pl = f->bits + (size_t)idx * f->plane_bytes;
        for (size_t i = 0; i < n; i++)
            if (pl[i >> 3] & (1u << (i & 7)))
                f->hits[i]++;
    }
    f->window = frames;
    f->frames = use;
    f->decay_shift = window_shift(frames);
    return RW_OK;
}

void rw_fusion_likelihood(const rw_fusion *f, uint8_t *out)
{
    size_t n = (size_t)f->w * f->h;
    if (f->frames <= 0) {
        memset(out, 0, n);
        return;
    }
    /* 255 / frames in Q24, computed once (this is the only division). */
    uint64_t r = ((uint64_t)255 << 24) / (uint64_t)f->frames;
    r += 1; /* so that hits == frames gives exactly 255 after truncation */
    for (size_t i = 0; i < n; i++) {
        uint64_t l = ((uint64_t)f->hits[i] * r + ((uint64_t)1 << 23)) >> 24;
        out[i] = (uint8_t)(l > 255 ? 255 : l);
    }
}
