/* rw_motion.c - global image translation between two frames (rw_motion.h). */
#include "rw_motion.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"
#include "rw_simd.h" /* RW_SIMD_PAIR, RW_SIMD_CALL */

#define STILL_SEA_MAX 0.10 /* a block with at most this share of sea is still */
#define LK_TEX_MIN 0.5     /* block texture: smaller eigenvalue, (grey/px)^2 */

void rw_motion_params_default(rw_motion_params *p)
{
    p->radius_px = 24;
    p->min_land_blocks = 8;
}

static int top_for(int w, int h, int radius)
{
    int top = 0;
    while (top + 1 < RW_MOTION_MAX_LEVELS && (radius >> top) > 3 && (w >> (top + 1)) >= 32 &&
           (h >> (top + 1)) >= 24)
        top++;
    return top;
}

void rw_motion_layout(rw_motion *m, rw_arena *a, int w, int h, int radius_px)
{
    memset(m, 0, sizeof *m);
    m->w = w;
    m->h = h;
    m->simd = rw_simd_have_avx2();
    m->top = top_for(w, h, radius_px);
    m->lw[0] = w;
    m->lh[0] = h;
    for (int l = 1; l <= m->top; l++) {
        m->lw[l] = m->lw[l - 1] / 2;
        m->lh[l] = m->lh[l - 1] / 2;
        m->p0[l] = rw_arena_array(a, (size_t)m->lw[l] * m->lh[l], sizeof(uint16_t));
        m->p1[l] = rw_arena_array(a, (size_t)m->lw[l] * m->lh[l], sizeof(uint16_t));
    }
    m->shifted = rw_arena_array(a, (size_t)w * h, sizeof(uint16_t));
    m->bw = (w + RW_MOTION_BLOCK - 1) / RW_MOTION_BLOCK;
    m->bh = (h + RW_MOTION_BLOCK - 1) / RW_MOTION_BLOCK;
    size_t nb = (size_t)(m->bw > 0 ? m->bw : 1) * (m->bh > 0 ? m->bh : 1);
    m->still = rw_arena_alloc(a, nb);
    /* one slot per block of a level: B = max(4, 16 >> l) on a frame halved
     * l times, so no level has more blocks than the full frame's */
    m->bdx = rw_arena_array(a, nb, sizeof(double));
    m->bdy = rw_arena_array(a, nb, sizeof(double));
    m->scratch = rw_arena_array(a, nb, sizeof(double));
    m->blk_ok = rw_arena_alloc(a, nb);
    m->nbands = 1;
    m->band_min_px = RW_MOTION_BAND_MIN_PX;
}

void rw_motion_set_bands(rw_motion *m, const rw_runner *r, int nb)
{
    m->runner = r;
    m->nbands = nb < 1 ? 1 : (nb > RW_MAX_BANDS ? RW_MAX_BANDS : nb);
}

/* The bands of a run over n rows (of pixels or of blocks) that covers px
 * pixels: at most one a row, one below band_min_px. */
static int bands_for(const rw_motion *m, int n, long px)
{
    if (px < m->band_min_px)
        return 1;
    return m->nbands < n ? m->nbands : (n < 1 ? 1 : n);
}

/* 2x2 box average, rounded half up; odd last row/column dropped; output
 * rows y0 <= y < y1. */
static void reduce(const uint16_t *s, int w, uint16_t *d, int dw, int y0, int y1)
{
    for (int y = y0; y < y1; y++) {
        const uint16_t *a = s + (size_t)(2 * y) * w, *b = a + w;
        uint16_t *o = d + (size_t)y * dw;
        for (int x = 0; x < dw; x++)
            o[x] =
                (uint16_t)(((uint32_t)a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1] + 2) >> 2);
    }
}

static inline int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static void shift_rows(const uint16_t *f1, int w, int h, double dx, double dy, uint16_t *out,
                       int ya, int yb, int simd);

void rw_motion_shift(const uint16_t *f1, int w, int h, double dx, double dy, uint16_t *out)
{
    shift_rows(f1, w, h, dx, dy, out, 0, h, rw_simd_have_avx2());
}

/* n output pixels from rows a, b whose taps are a[x], a[x + 1], b[x],
 * b[x + 1] (all inside): restrict, so it vectorises. */
static RW_ALWAYS_INLINE void bilinear_run_body(int n, const uint16_t *restrict a,
                                               const uint16_t *restrict b, uint32_t gx0,
                                               uint32_t gx1, uint32_t gy0, uint32_t gy1,
                                               uint16_t *restrict o)
{
    for (int x = 0; x < n; x++) {
        uint32_t a0 = gx0 * a[x] + gx1 * a[x + 1], a1 = gx0 * b[x] + gx1 * b[x + 1];
        o[x] = (uint16_t)((gy0 * a0 + gy1 * a1 + 32768u) >> 16);
    }
}

/* (the baseline has no 32-bit lane multiply before SSE4.1: an AVX2 build) */
RW_SIMD_PAIR(bilinear_run,
             (int n, const uint16_t *restrict a, const uint16_t *restrict b, uint32_t gx0,
              uint32_t gx1, uint32_t gy0, uint32_t gy1, uint16_t *restrict o),
             (n, a, b, gx0, gx1, gy0, gy1, o))

/* One output pixel whose taps xs, xs + 1 may leave the row (replicated). */
static inline uint16_t bilinear_edge(const uint16_t *a, const uint16_t *b, int w, int xs,
                                     uint32_t gx0, uint32_t gx1, uint32_t gy0, uint32_t gy1)
{
    int x0 = clampi(xs, 0, w - 1), x1 = clampi(xs + 1, 0, w - 1);
    uint32_t a0 = gx0 * a[x0] + gx1 * a[x1], a1 = gx0 * b[x0] + gx1 * b[x1];
    return (uint16_t)((gy0 * a0 + gy1 * a1 + 32768u) >> 16);
}

/* rw_motion_shift for the output rows ya <= y < yb only. */
static void shift_rows(const uint16_t *f1, int w, int h, double dx, double dy, uint16_t *out,
                       int ya, int yb, int simd)
{
    double fxd = floor(dx), fyd = floor(dy);
    int ix = (int)fxd, iy = (int)fyd;
    int fx = (int)((dx - fxd) * 256.0 + 0.5), fy = (int)((dy - fyd) * 256.0 + 0.5);
    if (fx == 256) {
        ix++;
        fx = 0;
    }
    if (fy == 256) {
        iy++;
        fy = 0;
    }
    if (fx == 0 && fy == 0) { /* a whole-pixel shift: copy, edges replicated */
        for (int y = ya < 0 ? 0 : ya; y < (yb > h ? h : yb); y++) {
            const uint16_t *r = f1 + (size_t)clampi(y + iy, 0, h - 1) * w;
            uint16_t *o = out + (size_t)y * w;
            for (int x = 0; x < w; x++)
                o[x] = r[clampi(x + ix, 0, w - 1)];
        }
        return;
    }
    /* Separable: a = (256 - fx) r(x0) + fx r(x1) along each row (Q8, < 2^24),
     * then (256 - fy) a0 + fy a1 (Q16). In exact integers this is the
     * bilinear sum with the weights (256 - fx)(256 - fy) ..., so no
     * intermediate rounding; a uint16 value times 65536 plus the rounding
     * half is at most 65535 * 65536 + 32768 < 2^32: uint32 never overflows.
     * Columns whose two taps are inside the row (xa <= x < xb) take no clamp,
     * so that loop vectorises; the others replicate the edge. */
    const uint32_t gx0 = (uint32_t)(256 - fx), gx1 = (uint32_t)fx;
    const uint32_t gy0 = (uint32_t)(256 - fy), gy1 = (uint32_t)fy;
    int xa = clampi(-ix, 0, w), xb = clampi(w - 1 - ix, xa, w);
    for (int y = ya < 0 ? 0 : ya; y < (yb > h ? h : yb); y++) {
        const uint16_t *r0 = f1 + (size_t)clampi(y + iy, 0, h - 1) * w;
        const uint16_t *r1 = f1 + (size_t)clampi(y + iy + 1, 0, h - 1) * w;
        uint16_t *o = out + (size_t)y * w;
        for (int x = 0; x < xa; x++)
            o[x] = bilinear_edge(r0, r1, w, x + ix, gx0, gx1, gy0, gy1);
        if (xb > xa)
            RW_SIMD_CALL(simd, bilinear_run,
                         (xb - xa, r0 + xa + ix, r1 + xa + ix, gx0, gx1, gy0, gy1, o + xa));
        for (int x = xb; x < w; x++)
            o[x] = bilinear_edge(r0, r1, w, x + ix, gx0, gx1, gy0, gy1);
    }
}

/* k-th smallest of v[0..n-1] (v is reordered). */
static double select_k(double *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        double piv = v[(lo + hi) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < piv)
                i++;
            while (v[j] > piv)
                j--;
            if (i <= j) {
                double t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                j--;
            }
        }
        if (k <= j)
            hi = j;
        else if (k >= i)
            lo = i;
        else
            break;
    }
    return v[k];
}

static double median(const double *v, int n, double *scratch)
{
    memcpy(scratch, v, (size_t)n * sizeof *v);
    if (n % 2)
        return select_k(scratch, n, n / 2);
    double a = select_k(scratch, n, n / 2 - 1);
    double b = select_k(scratch, n, n / 2);
    return 0.5 * (a + b);
}

/* Coarse search on level l: the integer shift of +-R with the smallest mean
 * absolute difference over the used pixels, refined by parabolas. */
static void coarse_search(const rw_motion *m, int l, int R, int land, double *gx, double *gy)
{
    int w = m->lw[l], h = m->lh[l];
    const uint16_t *a = m->p0[l], *b = m->p1[l];
    int64_t best = -1;
    int bx = 0, by = 0;
    int64_t cost[2 * 8 + 1][2 * 8 + 1];
    if (R > 8)
        R = 8;
    if (land) { /* too few still pixels on this level: all of them */
        long used = 0;
        for (int y = R; y < h - R; y++)
            for (int x = R; x < w - R; x++)
                used += m->still[((y << l) / RW_MOTION_BLOCK) * m->bw + (x << l) / RW_MOTION_BLOCK];
        if (used < 64)
            land = 0;
    }
    /* the pixels that count, as a 0 / 0xFFFF mask (in m->shifted, which
     * only the Lucas-Kanade passes after this use), so that the sums below
     * are branch-free and vectorise */
    uint16_t *use = m->shifted;
    for (int y = R; y < h - R; y++) {
        int by0 = (y << l) / RW_MOTION_BLOCK;
        for (int x = R; x < w - R; x++)
            use[(size_t)y * w + x] =
                !land || m->still[by0 * m->bw + (x << l) / RW_MOTION_BLOCK] ? 0xFFFFu : 0;
    }
    for (int sy = -R; sy <= R; sy++)
        for (int sx = -R; sx <= R; sx++) {
            int64_t c = 0;
            for (int y = R; y < h - R; y++) {
                const uint16_t *ra = a + (size_t)y * w, *rb = b + (size_t)(y + sy) * w + sx;
                const uint16_t *mk = use + (size_t)y * w;
                uint32_t cr = 0; /* a row: < 2^16 pixels of < 2^16 */
                for (int x = R; x < w - R; x++) {
                    uint16_t d = (uint16_t)(ra[x] > rb[x] ? ra[x] - rb[x] : rb[x] - ra[x]);
                    cr += (uint16_t)(d & mk[x]);
                }
                c += cr;
            }
            cost[sy + R][sx + R] = c;
            if (best < 0 || c < best) {
                best = c;
                bx = sx;
                by = sy;
            }
        }
    double fx = bx, fy = by;
    if (bx > -R && bx < R) {
        double c0 = (double)cost[by + R][bx + R - 1], c1 = (double)best,
               c2 = (double)cost[by + R][bx + R + 1];
        double den = c0 - 2 * c1 + c2;
        if (den > 0)
            fx += fmax(-0.5, fmin(0.5, 0.5 * (c0 - c2) / den));
    }
    if (by > -R && by < R) {
        double c0 = (double)cost[by + R - 1][bx + R], c1 = (double)best,
               c2 = (double)cost[by + R + 1][bx + R];
        double den = c0 - 2 * c1 + c2;
        if (den > 0)
            fy += fmax(-0.5, fmin(0.5, 0.5 * (c0 - c2) / den));
    }
    *gx = fx;
    *gy = fy;
}

/* The Lucas-Kanade sums of one block (x0 <= x < x1, y0 <= y < y1, inside the
 * 1-pixel border): int32 terms, int64 products, so that the AVX2 build
 * multiplies 4 lanes at once (vpmuldq; the baseline has no signed 32x32->64
 * lane product before SSE4.1); the same bits either way. */
static RW_ALWAYS_INLINE void block_sums_body(const uint16_t *restrict a, const uint16_t *restrict s,
                                             int w, int x0, int x1, int y0, int y1,
                                             int64_t *restrict sum)
{
    int64_t sxx = 0, sxy = 0, syy = 0, sxt = 0, syt = 0;
    for (int y = y0; y < y1; y++) {
        const uint16_t *ra = a + (size_t)y * w, *rs = s + (size_t)y * w;
        for (int x = x0; x < x1; x++) {
            int32_t ix = (int32_t)ra[x + 1] - ra[x - 1] + rs[x + 1] - rs[x - 1];
            int32_t iy = (int32_t)ra[x + w] - ra[x - w] + rs[x + w] - rs[x - w];
            int32_t it = (int32_t)rs[x] - ra[x];
            sxx += (int64_t)ix * ix;
            sxy += (int64_t)ix * iy;
            syy += (int64_t)iy * iy;
            sxt += (int64_t)ix * it;
            syt += (int64_t)iy * it;
        }
    }
    sum[0] = sxx;
    sum[1] = sxy;
    sum[2] = syy;
    sum[3] = sxt;
    sum[4] = syt;
}

RW_SIMD_PAIR(block_sums,
             (const uint16_t *restrict a, const uint16_t *restrict s, int w, int x0, int x1, int y0,
              int y1, int64_t *restrict sum),
             (a, s, w, x0, x1, y0, y1, sum))

/* One Lucas-Kanade pass's work, shared by its bands. */
typedef struct {
    rw_motion *m;
    int l, land, B, nbx, nby, ya, yb;
    double gx, gy;
} lk_job;

/* Band b of nb of frame 1 shifted by (gx, gy), rows ya .. yb - 1. */
static void lk_shift_band(void *arg, int b, int nb)
{
    const lk_job *j = arg;
    rw_motion *m = j->m;
    int n = j->yb - j->ya;
    shift_rows(m->p1[j->l], m->lw[j->l], m->lh[j->l], j->gx, j->gy, m->shifted,
               j->ya + rw_band_lo(n, b, nb), j->ya + rw_band_lo(n, b + 1, nb), m->simd);
}

/* Band b of nb of the block rows, every nb-th from row b (the still blocks
 * crowd into the land's rows: interleaved rows share them out): each
 * block's increment into its slot (blk_ok 0 where it does not vote). */
static void lk_blocks_band(void *arg, int b, int nb)
{
    const lk_job *j = arg;
    rw_motion *m = j->m;
    int l = j->l, w = m->lw[l], h = m->lh[l], B = j->B;
    const uint16_t *a = m->p0[l];
    const uint16_t *s = m->shifted;
    for (int by = b; by < j->nby; by += nb)
        for (int bx = 0; bx < j->nbx; bx++) {
            size_t k = (size_t)by * j->nbx + bx;
            m->blk_ok[k] = 0;
            /* the block, inside the 1-pixel border the differences need */
            int x0 = bx * B, y0 = by * B, x1 = x0 + B, y1 = y0 + B;
            if (j->land) { /* still: every full-frame block it covers is */
                int still = 1;
                int fx0 = (x0 << l) / RW_MOTION_BLOCK, fx1 = ((x1 << l) - 1) / RW_MOTION_BLOCK;
                int fy0 = (y0 << l) / RW_MOTION_BLOCK, fy1 = ((y1 << l) - 1) / RW_MOTION_BLOCK;
                if (fx1 >= m->bw)
                    fx1 = m->bw - 1;
                if (fy1 >= m->bh)
                    fy1 = m->bh - 1;
                for (int yy = fy0; yy <= fy1 && still; yy++)
                    for (int xx = fx0; xx <= fx1 && still; xx++)
                        still = m->still[yy * m->bw + xx];
                if (!still)
                    continue;
            }
            if (x0 < 1)
                x0 = 1;
            if (y0 < 1)
                y0 = 1;
            if (x1 > w - 1)
                x1 = w - 1;
            if (y1 > h - 1)
                y1 = h - 1;
            if ((x1 - x0) * (y1 - y0) * 2 < B * B)
                continue;
            /* g = 4 I' (the sum of both frames' central differences), t Q8:
             * |g| < 2^19, g^2 < 2^38, a block's sums < 2^46 */
            int64_t sum[5];
            RW_SIMD_CALL(m->simd, block_sums, (a, s, w, x0, x1, y0, y1, sum));
            int64_t sxx = sum[0], sxy = sum[1], syy = sum[2], sxt = sum[3], syt = sum[4];
            /* per block: texture test and the 2x2 solve (double, once) */
            double A = (double)sxx, Bm = (double)sxy, C = (double)syy;
            double tr = A + C, det = A * C - Bm * Bm;
            double lmin = 0.5 * (tr - sqrt(fmax(0.0, tr * tr - 4 * det)));
            double scale = 16.0 * 65536.0 * (x1 - x0) * (y1 - y0); /* -> (grey/px)^2 per pixel */
            if (lmin / scale < LK_TEX_MIN || det <= 0)
                continue;
            double rx = -4.0 * (C * sxt - Bm * syt) / det;
            double ry = -4.0 * (A * syt - Bm * sxt) / det;
            if (fabs(rx) > 2.0 || fabs(ry) > 2.0)
                continue;
            m->bdx[k] = rx;
            m->bdy[k] = ry;
            m->blk_ok[k] = 1;
        }
}

/* One Lucas-Kanade pass on level l about (gx, gy) (level pixels): per-block
 * increments, their median added. Returns the number of blocks that voted. */
static int lk_pass(rw_motion *m, int l, int land, double *gx, double *gy)
{
    int w = m->lw[l], h = m->lh[l];
    /* frame 1 shifted, on the rows the voting blocks read (the still rows
     * and one on each side) */
    int ya = 0, yb = h;
    if (land) {
        ya = h;
        yb = 0;
        for (int by = 0; by < m->bh; by++)
            for (int bx = 0; bx < m->bw; bx++)
                if (m->still[by * m->bw + bx]) {
                    int r0 = ((by * RW_MOTION_BLOCK) >> l) - 1 - RW_MOTION_BLOCK;
                    int r1 = (((by + 1) * RW_MOTION_BLOCK) >> l) + 1 + RW_MOTION_BLOCK;
                    ya = r0 < ya ? r0 : ya;
                    yb = r1 > yb ? r1 : yb;
                    break;
                }
    }
    ya = ya < 0 ? 0 : ya;
    yb = yb > h ? h : yb;
    int B = (RW_MOTION_BLOCK >> l) < 4 ? 4 : RW_MOTION_BLOCK >> l;
    lk_job j = {m, l, land, B, (w + B - 1) / B, (h + B - 1) / B, ya, yb, *gx, *gy};
    if (yb > ya)
        rw_run_bands(m->runner, bands_for(m, yb - ya, (long)(yb - ya) * w), lk_shift_band, &j);
    rw_run_bands(m->runner, bands_for(m, j.nby, (long)w * h), lk_blocks_band, &j);
    /* the votes in block order, packed in place (n <= k) */
    int n = 0;
    for (int k = 0; k < j.nbx * j.nby; k++)
        if (m->blk_ok[k]) {
            m->bdx[n] = m->bdx[k];
            m->bdy[n] = m->bdy[k];
            n++;
        }
    if (n == 0)
        return 0;
    double mx = median(m->bdx, n, m->scratch), my = median(m->bdy, n, m->scratch);
    *gx += mx;
    *gy += my;
    if (l == 0) {
        for (int i = 0; i < n; i++)
            m->scratch[i] = fmax(fabs(m->bdx[i] - mx), fabs(m->bdy[i] - my));
        m->spread_px = select_k(m->scratch, n, n / 2);
    }
    return n;
}

/* Coarse search and one LK pass per level (two on the full frame), over
 * the still blocks (land) or every block; returns the blocks that voted. */
static int estimate(rw_motion *m, int land, const rw_motion_params *p, double *gx, double *gy)
{
    int R = (p->radius_px + (1 << m->top) - 1) >> m->top;
    coarse_search(m, m->top, R < 1 ? 1 : R, land, gx, gy);
    int n = 0;
    for (int l = m->top; l >= 0; l--) {
        if (l < m->top) {
            *gx *= 2;
            *gy *= 2;
        }
        int passes = l == 0 ? 2 : 1; /* a second pass on the full frame */
        for (int k = 0; k < passes; k++)
            n = lk_pass(m, l, land, gx, gy);
    }
    return n;
}

typedef struct {
    rw_motion *m;
    const uint8_t *sea;
    int l;
} est_job;

/* Band b of nb of pyramid level l (both frames) from level l - 1. */
static void reduce_band(void *arg, int b, int nb)
{
    const est_job *j = arg;
    rw_motion *m = j->m;
    int l = j->l, y0 = rw_band_lo(m->lh[l], b, nb), y1 = rw_band_lo(m->lh[l], b + 1, nb);
    reduce(m->p0[l - 1], m->lw[l - 1], m->p0[l], m->lw[l], y0, y1);
    reduce(m->p1[l - 1], m->lw[l - 1], m->p1[l], m->lw[l], y0, y1);
}

/* Band b of nb of the block rows: still blocks, at most STILL_SEA_MAX of
 * their pixels sea (the last row and column of blocks may be partial);
 * their count into band_still[b]. */
static void still_band(void *arg, int b, int nb)
{
    const est_job *j = arg;
    rw_motion *m = j->m;
    const uint8_t *sea = j->sea;
    int nstill = 0;
    for (int by = rw_band_lo(m->bh, b, nb); by < rw_band_lo(m->bh, b + 1, nb); by++)
        for (int bx = 0; bx < m->bw; bx++) {
            int cnt = 0;
            int x0 = bx * RW_MOTION_BLOCK, y0 = by * RW_MOTION_BLOCK;
            int x1 = x0 + RW_MOTION_BLOCK < m->w ? x0 + RW_MOTION_BLOCK : m->w;
            int y1 = y0 + RW_MOTION_BLOCK < m->h ? y0 + RW_MOTION_BLOCK : m->h;
            if (sea)
                for (int y = y0; y < y1; y++) {
                    const uint8_t *r = sea + (size_t)y * m->w;
                    for (int x = x0; x < x1; x++)
                        cnt += r[x] != 0;
                }
            int st = cnt <= (int)(STILL_SEA_MAX * (x1 - x0) * (y1 - y0));
            m->still[by * m->bw + bx] = (uint8_t)st;
            nstill += st;
        }
    m->band_still[b] = nstill;
}

int rw_motion_estimate(rw_motion *m, const uint16_t *f0, const uint16_t *f1, const uint8_t *sea,
                       const rw_motion_params *p)
{
    if (!m->shifted || m->bw < 1 || m->bh < 1)
        return RW_EINVAL;
    m->dx = m->dy = 0;
    m->blocks_used = 0;
    m->used_land = 0;
    m->spread_px = 0;
    m->p0[0] = (uint16_t *)f0;
    m->p1[0] = (uint16_t *)f1;
    for (int l = 1; l <= m->top; l++) {
        est_job j = {m, sea, l};
        rw_run_bands(m->runner, bands_for(m, m->lh[l], 4L * m->lw[l] * m->lh[l]), reduce_band, &j);
    }
    est_job j = {m, sea, 0};
    int nb = bands_for(m, m->bh, (long)m->w * m->h);
    rw_run_bands(m->runner, nb, still_band, &j);
    int nstill = 0;
    for (int b = 0; b < nb; b++) /* in band order; integers: exact */
        nstill += m->band_still[b];
    int land = sea && nstill >= p->min_land_blocks;
    double gx, gy;
    int n = estimate(m, land, p, &gx, &gy);
    if (land && n < p->min_land_blocks) {
        /* the land in view has too little texture to vote: every textured
         * block votes, and the median is the camera's motion as long as
         * the water that moves by itself is not the majority of them */
        land = 0;
        n = estimate(m, land, p, &gx, &gy);
    }
    m->dx = gx;
    m->dy = gy;
    m->blocks_used = n;
    m->used_land = land;
    return RW_OK;
}
