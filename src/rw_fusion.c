/* rw_fusion.c - hit test and likelihood accumulation (see rw_fusion.h). */
#include "rw_fusion.h"

#include "rw_error.h"
#include "rw_simd.h"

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
    f->hitf = rw_arena_alloc(a, n);
    f->simd = rw_hs_have_simd();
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

/* hits -= the bits of an old plane (bit i & 7 of byte i >> 3 is pixel i). */
static void forget(uint32_t *restrict hits, const uint8_t *restrict op, size_t n)
{
    size_t full = n / 8;
    for (size_t j = 0; j < full; j++) {
        uint32_t byte = op[j];
        for (int k = 0; k < 8; k++)
            hits[8 * j + (size_t)k] -= (byte >> k) & 1u;
    }
    for (size_t i = 8 * full; i < n; i++)
        hits[i] -= (op[i >> 3] >> (i & 7)) & 1u;
}

/* The plane of this frame from the 0/1 hit flags (bits past n are 0). */
static void pack_bits(uint8_t *restrict plane, const uint8_t *restrict hitf, size_t n)
{
    size_t full = n / 8;
    for (size_t j = 0; j < full; j++) {
        const uint8_t *q = hitf + 8 * j;
        plane[j] = (uint8_t)(q[0] | q[1] << 1 | q[2] << 2 | q[3] << 3 | q[4] << 4 | q[5] << 5 |
                             q[6] << 6 | q[7] << 7);
    }
    if (full * 8 < n) {
        uint8_t last = 0;
        for (size_t i = 8 * full; i < n; i++)
            last |= (uint8_t)(hitf[i] << (i & 7));
        plane[full] = last;
    }
}

/* The window's decay of the five sums, every pixel: x -= x >> ds (arithmetic
 * shift). A separate pass so it vectorises (it is most of the fusion's
 * memory traffic); baseline and AVX2 builds, the same bits. */
static RW_ALWAYS_INLINE void decay_body(size_t n, int32_t *restrict sx, int32_t *restrict sy,
                                     int32_t *restrict mx, int32_t *restrict my,
                                     int32_t *restrict nv, int ds)
{
    for (size_t i = 0; i < n; i++) {
        sx[i] -= sx[i] >> ds;
        sy[i] -= sy[i] >> ds;
        mx[i] -= mx[i] >> ds;
        my[i] -= my[i] >> ds;
        nv[i] -= nv[i] >> ds;
    }
}

RW_SIMD_PAIR(decay,
             (size_t n, int32_t *restrict sx, int32_t *restrict sy, int32_t *restrict mx,
              int32_t *restrict my, int32_t *restrict nv, int ds),
             (n, sx, sy, mx, my, nv, ds))

/* The frame's accumulation over n pixels: the per-pixel rules of
 * rw_fusion.h, with restrict buffers and the pixel's hit written to hitf
 * (0/1; the bit plane is packed from it afterwards) instead of or-ed into
 * the plane (a uint8 store that may alias every field made the compiler
 * reload them per pixel); the decay is done before, by decay(). The tests
 * stay branches: branch-free forms (vectorised on int64 lanes, or scalar)
 * measured slower here (make bench: valid pixels come in runs, and the
 * flow's direction is spatially coherent). Returns the number of hits. */
static long accumulate(size_t n, const rw_qf_t *restrict u, const rw_qf_t *restrict v,
                       const rw_q14_t *restrict ox, const rw_q14_t *restrict oy,
                       const uint8_t *restrict valid, uint32_t *restrict hits,
                       int32_t *restrict sum_x, int32_t *restrict sum_y, int32_t *restrict mean_x,
                       int32_t *restrict mean_y, int32_t *restrict n_valid,
                       uint8_t *restrict hitf, uint32_t c2_q16, int64_t floor2_q20)
{
    long nh = 0;
    for (size_t i = 0; i < n; i++) {
        if (!valid[i]) {
            hitf[i] = 0;
            continue;
        }
        int32_t fx = u[i], fy = v[i];
        int32_t qx = fx >> 2, qy = fy >> 2;
        mean_x[i] = sat_add32(mean_x[i], qx);
        mean_y[i] = sat_add32(mean_y[i], qy);
        n_valid[i] = sat_add32(n_valid[i], 256);
        int hit = rw_fusion_hit(fx, fy, ox[i], oy[i], c2_q16, floor2_q20);
        hitf[i] = (uint8_t)hit;
        if (!hit)
            continue;
        hits[i]++;
        sum_x[i] = sat_add32(sum_x[i], qx);
        sum_y[i] = sat_add32(sum_y[i], qy);
        nh++;
    }
    return nh;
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
            forget(f->hits, f->bits + (size_t)old * f->plane_bytes, n);
        }
        plane = f->bits + (size_t)f->plane * f->plane_bytes;
    }
    if (f->decay_shift)
        RW_SIMD_CALL(f->simd, decay,
                     (n, f->sum_x, f->sum_y, f->mean_x, f->mean_y, f->n_valid, f->decay_shift));
    long nh = accumulate(n, u, v, ox, oy, valid, f->hits, f->sum_x, f->sum_y, f->mean_x,
                         f->mean_y, f->n_valid, f->hitf, f->c2_q16, f->floor2_q20);
    if (plane)
        pack_bits(plane, f->hitf, n);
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
