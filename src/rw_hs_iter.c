/* rw_hs_iter.c - the iterations of a Horn-Schunck level (rw_hs.h): Jacobi,
 * red-black SOR and HOR's damped Jacobi, fused over row bands as a
 * wavefront that makes each coefficient row as the first pass reaches it.
 * The per-row kernels are plain C (the definition) and, in
 * rw_hs_iter_avx2.c and rw_hs_iter_neon.c, hand-written AVX2 and NEON (the
 * same bits); each pass is written once and instantiated per instruction
 * set, and rw_hs_kernels_of (rw_hs.c) chooses the instance. */
#include "rw_hs_internal.h"

#include <string.h>

#include "rw_fixed.h"
#include "rw_runner.h"
#include "rw_simd.h" /* RW_SIMD_X86, RW_AVX2_FN */

/* ---- iterations --------------------------------------------------------- */

/* The rounding of iteration k (counted since the last state reset) at pixel
 * (x, y): floor((t + o) / 2^17) with o = s(x, y) XOR q_k, where q_k = frac(k /
 * phi) 2^17 (a golden-ratio sequence) and s an 8x8 ordered dither (Bayer
 * matrix B, s = 2048 B + 1024). Rounding half up (o = 2^16) leaves every
 * update smaller than half a unit stuck where the data term is weak, so the
 * iterate stops converging while the exact one goes on (on RubberWhale the
 * mean gap to the reference grows to 0.005 px after 430 iterations, 0.013
 * after 1000). With the offset equidistributed over the iterations at every
 * pixel the rounding is unbiased in time, and with it differing between
 * neighbours its errors also average out in space - which matters along an
 * edge, where the data term has no restoring force and errors that agree
 * between pixels would accumulate. */
const uint8_t rw_hs_bayer8[8][8] = {
    {0, 32, 8, 40, 2, 34, 10, 42},  {48, 16, 56, 24, 50, 18, 58, 26},
    {12, 44, 4, 36, 14, 46, 6, 38}, {60, 28, 52, 20, 62, 30, 54, 22},
    {3, 35, 11, 43, 1, 33, 9, 41},  {51, 19, 59, 27, 49, 17, 57, 25},
    {15, 47, 7, 39, 13, 45, 5, 37}, {63, 31, 55, 23, 61, 29, 53, 21},
};

static inline int32_t dither_at(int x, int y, int32_t q)
{
    return ((int32_t)rw_hs_bayer8[y & 7][x & 7] * 2048 + 1024) ^ q;
}

static RW_ALWAYS_INLINE void iter_row_c(const int16_t *up, const int16_t *mid, const int16_t *dn,
                                        const rw_hs_blk *cb, int16_t *out, int w, int bw, int y,
                                        int32_t q)
{
    (void)bw;
    for (int x = 0; x < w; x++) {
        int32_t dither = dither_at(x, y, q);
        const rw_hs_blk *b = &cb[x >> 3];
        int j = x & 7;
        int32_t su = sat16(sat16(mid[2 * x - 2] + mid[2 * x + 2]) + sat16(up[2 * x] + dn[2 * x]));
        int32_t sv =
            sat16(sat16(mid[2 * x - 1] + mid[2 * x + 3]) + sat16(up[2 * x + 1] + dn[2 * x + 1]));
        int32_t xu = b->cu[2 * j] * su + b->cu[2 * j + 1] * sv;
        int32_t xv = b->cv[2 * j] * su + b->cv[2 * j + 1] * sv;
        out[2 * x] = (int16_t)((b->ku[j] - xu + dither) >> 17);
        out[2 * x + 1] = (int16_t)((b->kv[j] - xv + dither) >> 17);
    }
}


/* ---- red-black SOR (rw_hs.h) ------------------------------------------- */

/* One pixel's SOR step from its neighbour sums (su, sv): g = the Jacobi
 * value, then du + omega (g - du), clamped; in place (m: its (u, v)). */
static RW_ALWAYS_INLINE void sor_px(int16_t *m, const rw_hs_blk *cb, int x, int y, int32_t su,
                                    int32_t sv, int32_t q, int32_t w1)
{
    const rw_hs_blk *b = &cb[x >> 3];
    int j = x & 7;
    int32_t dither = dither_at(x, y, q);
    int32_t xu = b->cu[2 * j] * su + b->cu[2 * j + 1] * sv;
    int32_t xv = b->cv[2 * j] * su + b->cv[2 * j + 1] * sv;
    int32_t gu = (b->ku[j] - xu + dither) >> 17, gv = (b->kv[j] - xv + dither) >> 17;
    int32_t nu = gu + ((sat16(gu - m[0]) * w1 + 16384) >> 15);
    int32_t nv = gv + ((sat16(gv - m[1]) * w1 + 16384) >> 15);
    m[0] = (int16_t)clamp32(nu, -RW_HS_STATE_MAX, RW_HS_STATE_MAX);
    m[1] = (int16_t)clamp32(nv, -RW_HS_STATE_MAX, RW_HS_STATE_MAX);
}

/* The pixels of row y of colour `colour` ((x + y) & 1 == colour) moved in
 * place to du + omega (g - du), g their Jacobi value from the neighbours
 * (which are all of the other colour, so the order within the row does not
 * matter). The rows are in the SOR layout (pos_of, odd plane at ob). wt:
 * the robust weights of the row (rw_hs.h), or NULL: then the neighbour sum
 * is the plain one, sat16(sat16(l + r) + sat16(u + d)); with them
 * sat16((wl l + wr r + wu u + wd d + 2^11) >> 12), Q12 weights summing to
 * 4.0 (uniform weights give the plain sum exactly). */
static RW_ALWAYS_INLINE void sor_row_c(const int16_t *up, int16_t *mid, const int16_t *dn,
                                       const rw_hs_blk *cb, const int16_t *wt, int w, int bw,
                                       int ob, int y, int colour, int32_t q, int32_t w1)
{
    (void)bw; /* the AVX2 kernel's */
    for (int x = (y + colour) & 1; x < w; x += 2) {
        int c = pos_of(x, ob), l = pos_of(x - 1, ob), r = pos_of(x + 1, ob);
        int32_t su, sv;
        if (wt) {
            const int16_t *k = wt + 4 * x;
            su = sat16((k[0] * mid[l] + k[1] * mid[r] + k[2] * up[c] + k[3] * dn[c] + 2048) >> 12);
            sv = sat16((k[0] * mid[l + 1] + k[1] * mid[r + 1] + k[2] * up[c + 1] +
                        k[3] * dn[c + 1] + 2048) >>
                       12);
        } else {
            su = sat16(sat16(mid[l] + mid[r]) + sat16(up[c] + dn[c]));
            sv = sat16(sat16(mid[l + 1] + mid[r + 1]) + sat16(up[c + 1] + dn[c + 1]));
        }
        sor_px(mid + c, cb, x, y, su, sv, q, w1);
    }
}

/* ---- HOR: second-order (Laplacian-squared) smoothness, radius 2 ---------
 *
 * Energy (see docs/flow.md): sum rho^2 + alpha^2 |grad|^2 + beta^2 |Lap|^2,
 * discretised so that the Euler-Lagrange equation at a pixel reads
 *   Ix rho - (alpha^2/4) L u + (beta^2/16) L^2 u = 0,   L u = S4(u) - 4u,
 * whose Jacobi point solve is the HS formula with alpha^2 replaced by
 * c = alpha^2 + 1.25 beta^2 and the 4-neighbour mean by the target
 *   ut = a1 m - a2 S4(m) + a0 u,  m = S4(u)  (weights summing to 1; M = S4/4,
 *   ut = [(alpha^2 + 2 beta^2) M u - beta^2 M(M u) + beta^2/4 u] / c),
 * with M applied twice, each time with replicated borders. Plain Jacobi
 * diverges on this stencil (the checkerboard mode has gain -2.2), so the
 * step is damped by 1/2: u' = (u + uJ) / 2 (gain in [-0.6, 1]).
 *
 * Fixed point, per pixel, int64 intermediates (no overflow: |m| < 2^17,
 * weights < 2^19): ut at 2^20 per Q10 unit; uJ = (1 - Gxx) ut - Gxy vt + Ku at
 * 2^35; u' = (u 2^35 + uJ + o 2^19) >> 36, saturated to +-RW_HS_STATE_MAX.
 * Written in plain C and compiled twice (baseline, target avx2): same bits. */

/* rows[j] = state row clamp(r - 2 + j), pointer at pixel 0; r of h rows
 * (a band's: the level's row gr). */
static RW_ALWAYS_INLINE void hor_row_body(const rw_hs_solver *s, const int16_t *const *rows,
                                          const rw_hs_blk *cb, int16_t *out, int r, int h, int gr,
                                          int32_t q)
{
    int w = s->w;
    const int64_t a1 = s->hor_a1, a2 = s->hor_a2, a0 = s->hor_a0;
    /* m rows r-1, r, r+1 (clamped); each from u rows around it (clamped) */
    int mr[3];
    for (int d = 0; d < 3; d++)
        mr[d] = clampr(r + d - 1, h);
    for (int x = 0; x < w; x++) {
        int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
        int32_t mu[5], mv[5]; /* m at (r, xl), (r, x), (r, xr), (r-1, x), (r+1, x) */
        const int pos_row[5] = {mr[1], mr[1], mr[1], mr[0], mr[2]};
        const int pos_col[5] = {xl, x, xr, x, x};
        for (int k = 0; k < 5; k++) {
            int rr = pos_row[k], cc = pos_col[k];
            const int16_t *rc = rows[rr - r + 2];
            const int16_t *ru = rows[clampr(rr - 1, h) - r + 2];
            const int16_t *rd = rows[clampr(rr + 1, h) - r + 2];
            /* the halo replicates: pixel -1 = pixel 0, pixel w = pixel w-1 */
            mu[k] = rc[2 * cc - 2] + rc[2 * cc + 2] + ru[2 * cc] + rd[2 * cc];
            mv[k] = rc[2 * cc - 1] + rc[2 * cc + 3] + ru[2 * cc + 1] + rd[2 * cc + 1];
        }
        const int16_t *rc = rows[2];
        int64_t ut = a1 * mu[1] - a2 * (int64_t)(mu[0] + mu[2] + mu[3] + mu[4]) + a0 * rc[2 * x];
        int64_t vt =
            a1 * mv[1] - a2 * (int64_t)(mv[0] + mv[2] + mv[3] + mv[4]) + a0 * rc[2 * x + 1];
        const rw_hs_blk *b = &cb[x >> 3];
        int j = x & 7;
        int64_t uj = -(int64_t)b->cu[2 * j] * ut - (int64_t)b->cu[2 * j + 1] * vt +
                     (int64_t)b->ku[j] * 262144; /* 2^17 -> 2^35 per Q10 unit */
        int64_t vj = -(int64_t)b->cv[2 * j] * ut - (int64_t)b->cv[2 * j + 1] * vt +
                     (int64_t)b->kv[j] * 262144;
        int64_t dith = (int64_t)dither_at(x, gr, q) << 19;
        int64_t nu = ((int64_t)rc[2 * x] * ((int64_t)1 << 35) + uj + dith) >> 36;
        int64_t nv = ((int64_t)rc[2 * x + 1] * ((int64_t)1 << 35) + vj + dith) >> 36;
        out[2 * x] =
            (int16_t)(nu > RW_HS_STATE_MAX ? RW_HS_STATE_MAX
                                           : (nu < -RW_HS_STATE_MAX ? -RW_HS_STATE_MAX : nu));
        out[2 * x + 1] =
            (int16_t)(nv > RW_HS_STATE_MAX ? RW_HS_STATE_MAX
                                           : (nv < -RW_HS_STATE_MAX ? -RW_HS_STATE_MAX : nv));
    }
}

/* ---- the wavefront ------------------------------------------------------ */

/* Coefficient row y of the level, computed the first time a pass reaches
 * it (rows in order: y <= s->crows) and kept until rw_hs_set_level: the
 * later passes and calls on the level read it. SOR's AVX2 and NEON kernels
 * want the row packed (sor_pack); the kept rows are for s->csimd's kernels. */
void rw_hs_coef_need(rw_hs_solver *s, int y, int sor_pack)
{
    if (y < s->crows)
        return;
    rw_hs_blk *row = s->coef + (size_t)y * s->cpitch;
    rw_hs_coef_row(s, y, row);
#if RW_SIMD_X86
    if (sor_pack)
        rw_hs_sor_pack_row_avx2(row, s->bw);
#elif RW_SIMD_NEON
    if (sor_pack)
        rw_hs_sor_pack_row_neon(row, s->bw);
#else
    (void)sor_pack;
#endif
    s->crows = y + 1;
}

/* T fused iterations from `in` to `out` (full state arrays). At each step
 * level k of the wavefront computes the P rows from r = P step - R (k - 1)
 * (P = 2 for HS, 1 for HOR) from level k-1's rows within R of them (R = 1
 * for HS, 2 for HOR): level k-1 made the P rows below r + R - 1 in this step
 * and the rows above in the ones before, so every row is read while it is
 * still near, and with P = 2 a step reads half as many older rows per row
 * made. The intermediate levels keep P + 2R rows in the band (row q of
 * level k in slot q mod (P + 2R)). The coefficient rows of the P rows at
 * the front come first (coef_need: made by the level's first pass, read
 * by the later ones). Each level makes its lower row first, which is the
 * row the level before made last: its coefficient row is still in L1.
 * Written once, instantiated per instruction set (isa: RW_HS_ISA_*) and R. */
/* Here on h rows from `in` to `out` (each at the start of its local row 0)
 * with the intermediate levels in `band`: the level's rows g0 .. g0 + h - 1
 * (coefficients, dither), the rows beyond them taken as replicated, and
 * only local rows o0 .. o1 - 1 written to out. On the whole level (g0 = 0,
 * the level's h, s->band) it is the pass; on a band, the rows R T and more
 * from an end that is not the level's are the pass's too (each iteration
 * reaches R rows further). The coefficient rows must be made already unless
 * g0 = 0. */
static RW_ALWAYS_INLINE void iterate_pass_body(rw_hs_solver *s, const int16_t *in, int16_t *out,
                                               int16_t *band, int T, int R, int isa, int g0, int h,
                                               int o0, int o1)
{
    (void)isa; /* used only where the AVX2 or NEON kernels exist */
    int w = s->w, bw = s->bw;
    /* a constant modulus: nslot <= 5 band slots */
    const int P = R == 1 ? 2 : 1, nslot = P + 2 * R;
    size_t st = (size_t)s->stride;
    const int off = 2 * RW_HS_PAD;
    int32_t dith[RW_HS_TMAX];
    for (int k = 1; k <= T; k++)
        dith[k - 1] = dither_of(s->phase + (uint32_t)(k - 1));
    for (int step = 0; P * step - R * (T - 1) < h; step++) {
        for (int j = 0; j < P; j++)
            if (P * step + j < h)
                rw_hs_coef_need(s, g0 + P * step + j, 0);
        for (int k = 1; k <= T; k++) {
            int r0 = P * step - R * (k - 1);
            if (r0 + P - 1 < 0)
                break; /* so are the levels after it */
            for (int r = r0 + P - 1; r >= r0; r--) {
                if (r < 0 || r >= h)
                    continue;
                const int16_t *rows[5];
                for (int j = 0; j <= 2 * R; j++) {
                    int q = clampr(r - R + j, h);
                    /* unsigned moduli: a mask for Jacobi's 4 slots, a multiply else */
                    rows[j] =
                        (k == 1 ? in + (size_t)q * st
                                : band + ((size_t)(k - 2) * nslot + (unsigned)q % nslot) * st) +
                        off;
                }
                if (k == T && (r < o0 || r >= o1))
                    continue; /* another band's row */
                int16_t *dst =
                    (k == T ? out + (size_t)r * st
                            : band + ((size_t)(k - 1) * nslot + (unsigned)r % nslot) * st) +
                    off;
                int gr = g0 + r; /* the level's row */
                const rw_hs_blk *cb = s->coef + (size_t)gr * s->cpitch;
                if (R == 2)
                    hor_row_body(s, rows, cb, dst, r, h, gr, dith[k - 1]);
#if RW_SIMD_X86
                else if (isa == RW_HS_ISA_AVX2)
                    rw_hs_iter_row_avx2(rows[0], rows[1], rows[2], cb, dst, bw, gr, dith[k - 1]);
#endif
#if RW_SIMD_NEON
                else if (isa == RW_HS_ISA_NEON)
                    rw_hs_iter_row_neon(rows[0], rows[1], rows[2], cb, dst, bw, gr, dith[k - 1]);
#endif
                else
                    iter_row_c(rows[0], rows[1], rows[2], cb, dst, w, bw, gr, dith[k - 1]);
                halo(dst, w);
            }
        }
    }
}

void rw_hs_jacobi_pass_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, s->band, T, 1, RW_HS_ISA_C, 0, s->h, 0, s->h);
}

void rw_hs_hor_pass_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, s->band, T, 2, RW_HS_ISA_C, 0, s->h, 0, s->h);
}

#if RW_SIMD_X86
RW_AVX2_FN void rw_hs_jacobi_pass_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, s->band, T, 1, RW_HS_ISA_AVX2, 0, s->h, 0, s->h);
}

RW_AVX2_FN void rw_hs_hor_pass_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, s->band, T, 2, RW_HS_ISA_AVX2, 0, s->h, 0, s->h);
}
#endif

/* The passes on a band (rw_hs_iterate): R = 1 Jacobi, 2 HOR. */
static void pass_rows_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int16_t *band, int T,
                        int R, int g0, int h, int o0, int o1)
{
    if (R == 2)
        iterate_pass_body(s, in, out, band, T, 2, RW_HS_ISA_C, g0, h, o0, o1);
    else
        iterate_pass_body(s, in, out, band, T, 1, RW_HS_ISA_C, g0, h, o0, o1);
}

#if RW_SIMD_X86
RW_AVX2_FN static void pass_rows_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out,
                                      int16_t *band, int T, int R, int g0, int h, int o0, int o1)
{
    if (R == 2)
        iterate_pass_body(s, in, out, band, T, 2, RW_HS_ISA_AVX2, g0, h, o0, o1);
    else
        iterate_pass_body(s, in, out, band, T, 1, RW_HS_ISA_AVX2, g0, h, o0, o1);
}
#endif

#if RW_SIMD_NEON
/* The NEON Jacobi pass (HOR's is the plain C one: the NEON set uses
 * rw_hs_hor_pass_c, which the baseline build already compiles for NEON). */
void rw_hs_jacobi_pass_neon(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, s->band, T, 1, RW_HS_ISA_NEON, 0, s->h, 0, s->h);
}
#endif

/* SOR's plain C pass (the AVX2 one, rw_hs_sor_pass_avx2, is in
 * rw_hs_iter_avx2.c beside its row kernel, which it inlines). */
void rw_hs_sor_pass_c(rw_hs_solver *s, int T)
{
    rw_hs_sor_pass_body(s, T, 0, sor_row_c);
}

void rw_hs_sor_rows_c(rw_hs_solver *s, int T, int16_t *base, int g0, int h)
{
    rw_hs_sor_rows_body(s, T, 0, sor_row_c, base, g0, h);
}

/* ---- row bands (rw_hs_solver_bands) ------------------------------------- */

/* Band b's coefficient rows of the rows not made yet (crows .. h - 1),
 * with its own scratch. */
static void coef_band(void *arg, int b, int nb)
{
    rw_hs_solver *s = arg;
    int c0 = s->crows, n = s->h - c0;
    int y0 = c0 + rw_band_lo(n, b, nb), y1 = c0 + rw_band_lo(n, b + 1, nb);
    size_t pw = (size_t)(s->bw * 8 + 2 * RW_HS_PAD), bw8 = (size_t)s->bw * 8;
    int32_t *rows = s->brows + (size_t)b * 2 * pw, *t32 = s->bt32 + (size_t)b * 7 * bw8;
    uint32_t *a2row = s->ba2row + (size_t)b * bw8;
    for (int y = y0; y < y1; y++) {
        rw_hs_blk *row = s->coef + (size_t)y * s->cpitch;
        rw_hs_coef_row_with(s, y, row, rows, t32, a2row);
#if RW_SIMD_X86
        if (s->sor && s->simd) /* as the AVX2 SOR pass's rw_hs_coef_need packs them */
            rw_hs_sor_pack_row_avx2(row, s->bw);
#elif RW_SIMD_NEON
        if (s->sor && s->simd) /* as the NEON SOR pass's rw_hs_coef_need packs them */
            rw_hs_sor_pack_row_neon(row, s->bw);
#endif
    }
}

/* The rows of band b (of the level's h) and those its copy holds: 2T + 1
 * more either side, within the level. */
typedef struct {
    rw_hs_solver *s;
    int T;
} sor_job;

static void band_span(const rw_hs_solver *s, int T, int b, int nb, int *y0, int *y1, int *a0,
                      int *a1)
{
    *y0 = rw_band_lo(s->h, b, nb);
    *y1 = rw_band_lo(s->h, b + 1, nb);
    int H = 2 * T + 1;
    *a0 = *y0 - H < 0 ? 0 : *y0 - H;
    *a1 = *y1 + H > s->h ? s->h : *y1 + H;
}

/* Band b of an SOR pass: a copy of its rows of s->st and of those the pass
 * reaches, T iterations on the copy, and its own rows of the result into
 * s->st2 (which SOR does not otherwise use): no band writes what another
 * reads, so the pass is one run, and st2 then holds every row. */
static void sor_band(void *arg, int b, int nb)
{
    const sor_job *j = arg;
    rw_hs_solver *s = j->s;
    int y0, y1, a0, a1;
    band_span(s, j->T, b, nb, &y0, &y1, &a0, &a1);
    size_t st = (size_t)s->stride;
    int16_t *copy = s->bstate + (size_t)b * s->band_rows * st;
    memcpy(copy, s->st + (size_t)a0 * st, (size_t)(a1 - a0) * st * sizeof *copy);
#if RW_SIMD_X86
    if (s->simd)
        rw_hs_sor_rows_avx2(s, j->T, copy + 2 * RW_HS_PAD, a0, a1 - a0);
    else
#elif RW_SIMD_NEON
    if (s->simd)
        rw_hs_sor_rows_neon(s, j->T, copy + 2 * RW_HS_PAD, a0, a1 - a0);
    else
#endif
        rw_hs_sor_rows_c(s, j->T, copy + 2 * RW_HS_PAD, a0, a1 - a0);
    memcpy(s->st2 + (size_t)y0 * st, copy + (size_t)(y0 - a0) * st,
           (size_t)(y1 - y0) * st * sizeof *copy);
}

/* Band b of a Jacobi or HOR pass of T iterations: its rows of s->st2 from
 * s->st, through the levels of the rows R T + 1 either side (in its own
 * intermediate rows); one run, as no band writes what another reads. */
static void jacobi_band(void *arg, int b, int nb)
{
    const sor_job *j = arg;
    rw_hs_solver *s = j->s;
    int R = s->radius == 2 ? 2 : 1;
    int y0 = rw_band_lo(s->h, b, nb), y1 = rw_band_lo(s->h, b + 1, nb), H = R * j->T + 1;
    int a0 = y0 - H < 0 ? 0 : y0 - H, a1 = y1 + H > s->h ? s->h : y1 + H;
    size_t st = (size_t)s->stride;
    int16_t *band = s->bband + (size_t)b * (RW_HS_TMAX - 1) * 5 * (size_t)s->cap_stride;
    const int16_t *in = s->st + (size_t)a0 * st;
    int16_t *out = s->st2 + (size_t)a0 * st;
#if RW_SIMD_X86
    if (s->simd) {
        pass_rows_avx2(s, in, out, band, j->T, R, a0, a1 - a0, y0 - a0, y1 - a0);
        return;
    }
#elif RW_SIMD_NEON
    if (s->simd && R == 1) { /* HOR's NEON set is the plain C (rw_hs.c) */
        iterate_pass_body(s, in, out, band, j->T, 1, RW_HS_ISA_NEON, a0, a1 - a0, y0 - a0, y1 - a0);
        return;
    }
#endif
    pass_rows_c(s, in, out, band, j->T, R, a0, a1 - a0, y0 - a0, y1 - a0);
}

/* Bands in use for the level: s->nbands, fewer when the level has fewer
 * rows, or when a band's copy would not fit (a level taller than the
 * layout's, which rw_hs_solver_resize does not allow). */
static int bands_for(const rw_hs_solver *s)
{
    int nb = s->nbands < s->h ? s->nbands : s->h;
    if (nb > 1 && (s->h + nb - 1) / nb + 2 * (2 * (RW_HS_TMAX - 1) + 1) > s->band_rows)
        return 1;
    return nb;
}

void rw_hs_iterate(rw_hs_solver *s, int iterations)
{
    if (s->csimd != s->simd) { /* kept rows were made for the other kernels */
        s->crows = 0;
        s->csimd = s->simd;
    }
    const rw_hs_kernels *kn = rw_hs_kernels_of(s->simd);
    int nb = bands_for(s);
    if (nb > 1 && s->crows < s->h) { /* every coefficient row first, band by band */
        rw_run_bands(s->runner, nb, coef_band, s);
        s->crows = s->h;
    }
    while (s->sor && iterations > 0) {
        int T = iterations < RW_HS_TMAX - 1 ? iterations : RW_HS_TMAX - 1;
        if (nb > 1) {
            sor_job j = {s, T};
            rw_run_bands(s->runner, nb, sor_band, &j);
            int16_t *t = s->st; /* the new state is in st2 */
            s->st = s->st2;
            s->st2 = t;
        } else {
            kn->sor_pass(s, T);
        }
        s->phase += (uint32_t)T;
        iterations -= T;
    }
    while (iterations > 0) {
        /* Jacobi in passes of RW_HS_JPASS (its band and the coefficient rows
         * in use stay in L2), HOR of RW_HS_TMAX */
        int tmax = s->radius == 2 ? RW_HS_TMAX : RW_HS_JPASS;
        int T = iterations < tmax ? iterations : tmax;
        if (nb > 1) {
            sor_job j = {s, T};
            rw_run_bands(s->runner, nb, jacobi_band, &j);
        } else if (s->radius == 2)
            kn->hor_pass(s, s->st, s->st2, T);
        else
            kn->jacobi_pass(s, s->st, s->st2, T);
        s->phase += (uint32_t)T;
        int16_t *t = s->st;
        s->st = s->st2;
        s->st2 = t;
        iterations -= T;
    }
}
