/* rw_fusion.c - hit test and likelihood accumulation (see rw_fusion.h). */
#include "rw_fusion.h"

#include "rw_error.h"
#include "rw_plane.h"
#include "rw_simd.h" /* RW_SIMD_PAIR, RW_SIMD_CALL */

#include <math.h>
#include <string.h>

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
    f->simd = rw_simd_have_avx2();
    f->plane = 0;
    f->frames = 0;
    f->total = 0;
    f->last_hits = 0;
    double c = cos(half_angle_deg * 3.14159265358979323846 / 180.0);
    f->c2_q16 = (uint32_t)(c * c * 65536.0 + 0.5);
    double fl = floor_px * RW_QF_ONE;
    f->floor2_q20 = (int64_t)(fl * fl + 0.5);
    f->window = f->cap;
    f->decay_shift = rw_window_shift(f->window);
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

/* a + b saturated to int32 without 64-bit lanes: the wrapped sum overflowed
 * when it differs in sign from both a and b; then a's side's limit. */
static RW_ALWAYS_INLINE int32_t sat_add32(int32_t a, int32_t b)
{
    int32_t r = (int32_t)((uint32_t)a + (uint32_t)b);
    int32_t lim = (int32_t)((uint32_t)(a >> 31) ^ (uint32_t)INT32_MAX); /* a < 0: INT32_MIN */
    return ((a ^ r) & (b ^ r)) < 0 ? lim : r;
}

/* One run of pixels (len <= RW_FUSION_RUN), branch-free so that it
 * vectorises: forget the bits in `gone` (0/1 per pixel, or NULL), decay the
 * sums by 2^-ds (ds 0: none), then on valid pixels add the flow to the mean
 * sums and count, run rw_fusion_hit's test and on a hit add to the hit sums
 * and the count. hit[i] gets the 0/1 result for the bit plane. The test in
 * 32/64-bit unsigned lanes is rw_fusion_hit's exactly: |dot| <= 2^30 fits
 * int32; ff <= 2^31 fits uint32; ff >= floor2 and ff != 0 is ff >= floor32
 * = clamp(floor2, 1, 2^32 - 1) since ff < 2^32 - 1; dot^2 < 2^60 and
 * (c2 ff) << 12 < 2^60 (c2 <= 2^16) are products of two uint32. */
static RW_ALWAYS_INLINE void
fuse_run_body(int len, const rw_qf_t *restrict u, const rw_qf_t *restrict v,
              const rw_q14_t *restrict ox, const rw_q14_t *restrict oy,
              const uint8_t *restrict valid, const uint8_t *restrict gone, uint32_t *restrict hits,
              int32_t *restrict sx, int32_t *restrict sy, int32_t *restrict mx,
              int32_t *restrict my, int32_t *restrict nv, int ds, uint32_t c2, uint32_t floor32,
              uint8_t *restrict hit)
{
    if (gone)
        for (int i = 0; i < len; i++)
            hits[i] -= gone[i];
    if (ds)
        for (int i = 0; i < len; i++) {
            sx[i] -= sx[i] >> ds;
            sy[i] -= sy[i] >> ds;
            mx[i] -= mx[i] >> ds;
            my[i] -= my[i] >> ds;
            nv[i] -= nv[i] >> ds;
        }
    for (int i = 0; i < len; i++) {
        int32_t fx = u[i], fy = v[i];
        int32_t dot = fx * ox[i] + fy * oy[i];
        uint32_t ff = (uint32_t)(fx * fx) + (uint32_t)(fy * fy);
        uint32_t ad = (uint32_t)(dot > 0 ? dot : 0);
        int ok = valid[i] != 0;
        int h = ok & (dot > 0) & (ff >= floor32) & ((uint64_t)ad * ad >= ((uint64_t)c2 * ff) << 12);
        int32_t du = fx >> 2, dv = fy >> 2;
        mx[i] = sat_add32(mx[i], ok ? du : 0);
        my[i] = sat_add32(my[i], ok ? dv : 0);
        nv[i] = sat_add32(nv[i], ok ? 256 : 0); /* Q8 count, so it can decay */
        sx[i] = sat_add32(sx[i], h ? du : 0);
        sy[i] = sat_add32(sy[i], h ? dv : 0);
        hits[i] += (uint32_t)h;
        hit[i] = (uint8_t)h;
    }
}

RW_SIMD_PAIR(fuse_run,
             (int len, const rw_qf_t *restrict u, const rw_qf_t *restrict v,
              const rw_q14_t *restrict ox, const rw_q14_t *restrict oy,
              const uint8_t *restrict valid, const uint8_t *restrict gone, uint32_t *restrict hits,
              int32_t *restrict sx, int32_t *restrict sy, int32_t *restrict mx,
              int32_t *restrict my, int32_t *restrict nv, int ds, uint32_t c2, uint32_t floor32,
              uint8_t *restrict hit),
             (len, u, v, ox, oy, valid, gone, hits, sx, sy, mx, my, nv, ds, c2, floor32, hit))

enum { RW_FUSION_RUN = 256 }; /* pixels per run: a multiple of 8, so runs start on plane bytes */

void rw_fusion_add(rw_fusion *f, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                   const rw_q14_t *oy, const uint8_t *valid)
{
    size_t n = (size_t)f->w * f->h;
    uint8_t *plane = NULL;
    const uint8_t *op = NULL;
    if (f->window > 0) {
        /* The ring holds the last cap frames; the window counts the last
         * `window` (<= cap) of them. Forget the frame leaving the window,
         * then reuse the oldest plane of the ring (which may be that frame's:
         * each run reads its old bits before writing the new ones). */
        if (f->frames >= f->window) {
            int old = f->plane - f->window;
            if (old < 0)
                old += f->cap;
            op = f->bits + (size_t)old * f->plane_bytes;
        }
        plane = f->bits + (size_t)f->plane * f->plane_bytes;
    }
    uint32_t floor32 = f->floor2_q20 < 1                     ? 1u
                       : f->floor2_q20 > (int64_t)UINT32_MAX ? UINT32_MAX
                                                             : (uint32_t)f->floor2_q20;
    long nh = 0;
    uint8_t gone[RW_FUSION_RUN], hit[RW_FUSION_RUN];
    for (size_t i0 = 0; i0 < n; i0 += RW_FUSION_RUN) {
        int len = n - i0 < RW_FUSION_RUN ? (int)(n - i0) : RW_FUSION_RUN;
        int nb = (len + 7) / 8;
        size_t b0 = i0 / 8;
        if (op)
            for (int k = 0; k < nb; k++)
                for (int j = 0; j < 8; j++)
                    gone[8 * k + j] = (uint8_t)(op[b0 + k] >> j & 1);
        RW_SIMD_CALL(f->simd, fuse_run,
                     (len, u + i0, v + i0, ox + i0, oy + i0, valid + i0, op ? gone : NULL,
                      f->hits + i0, f->sum_x + i0, f->sum_y + i0, f->mean_x + i0, f->mean_y + i0,
                      f->n_valid + i0, f->decay_shift, f->c2_q16, floor32, hit));
        for (int k = len; k < 8 * nb; k++)
            hit[k] = 0;
        for (int k = 0; k < nb; k++) {
            unsigned byte = 0;
            for (int j = 0; j < 8; j++) {
                byte |= (unsigned)hit[8 * k + j] << j;
                nh += hit[8 * k + j];
            }
            if (plane)
                plane[b0 + k] = (uint8_t)byte;
        }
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

/* The bit planes: in place bit(x, y) = bit(x + sx, y + sy), 0 from outside,
 * in rw_plane_shift32's order. */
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
    rw_plane_shift32(f->hits, w, h, sx, sy);
    rw_plane_shift32(f->sum_x, w, h, sx, sy);
    rw_plane_shift32(f->sum_y, w, h, sx, sy);
    rw_plane_shift32(f->mean_x, w, h, sx, sy);
    rw_plane_shift32(f->mean_y, w, h, sx, sy);
    rw_plane_shift32(f->n_valid, w, h, sx, sy);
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
    f->decay_shift = rw_window_shift(frames);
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
