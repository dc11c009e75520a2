/* rw_hs.c - fixed-point Horn-Schunck level solver and streaming HS
 * (formats, scaling and overflow bounds in rw_hs.h): the state and its two
 * layouts, smoothing, the level set-up, the streaming entry, and the kernel
 * table. The coefficient rows are in rw_hs_coef.c, the iterations in
 * rw_hs_iter.c (rw_hs_internal.h lists the files).
 *
 * Each kernel exists as plain C (the definition) and, on x86-64 with GCC or
 * Clang, as an AVX2 version chosen at run time that gives the same bits (on
 * AArch64 a NEON set, rw_hs*_neon.c, in the same way).
 * Simple loops are written once as an always-inline body and compiled twice
 * (baseline and target("avx2")), so the compiler vectorises the same source
 * for both; the coefficient and iteration kernels and the state read-out
 * have hand-written AVX2 (rw_hs*_avx2.c). */
#include "rw_hs.h"
#include "rw_hs_internal.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"
#include "rw_fixed.h"
#include "rw_simd.h" /* RW_SIMD_X86, RW_AVX2_FN, RW_SIMD_NEON */

static int blocks_of(int w)
{
    return (w + 7) / 8;
}

/* Pixels per plane of the SOR layout (a multiple of 8, >= ceil(w / 2)). */
static int half_of(int w)
{
    return 8 * ((blocks_of(w) + 1) / 2);
}

/* int16 per state row: the Jacobi layout needs bw*8 + 2 RW_HS_PAD pixels,
 * SOR's two planes 2 half + 3 RW_HS_PAD (a pad before, between and after). */
static int stride_of(int w)
{
    return 2 * (2 * half_of(w) + 3 * RW_HS_PAD);
}

/* Coefficient blocks per row: even, for SOR's pairs of blocks. */
static int cpitch_of(int w)
{
    return (blocks_of(w) + 1) & ~1;
}

void rw_hs_solver_layout(rw_hs_solver *s, rw_arena *a, int w, int h)
{
    memset(s, 0, sizeof *s);
    s->cap_w = w;
    s->cap_h = h;
    s->cap_stride = stride_of(w);
    s->nbands = 1; /* rw_hs_solver_bands for more */
    size_t cells = (size_t)h * (size_t)s->cap_stride;
    s->st = rw_arena_array(a, cells, sizeof(int16_t));
    s->st2 = rw_arena_array(a, cells, sizeof(int16_t));
    s->coef = rw_arena_array(a, (size_t)h * (size_t)cpitch_of(w), sizeof(rw_hs_blk));
    s->band =
        rw_arena_array(a, (size_t)(RW_HS_TMAX - 1) * 5 * (size_t)s->cap_stride, sizeof(int16_t));
    /* padded copies of the middle rows of S0, S1 (uint16) and u0, v0 (int16) */
    s->rows = rw_arena_array(a, 2 * (size_t)(blocks_of(w) * 8 + 2 * RW_HS_PAD), sizeof(int32_t));
    /* per-row intermediates of the three-pass AVX2 coefficient kernel */
    s->t32 = rw_arena_array(a, 7 * (size_t)blocks_of(w) * 8, sizeof(int32_t));
    s->a2row = rw_arena_array(a, (size_t)blocks_of(w) * 8, sizeof(uint32_t));
    s->simd = rw_simd_have();
    /* SOR's pairs of blocks read the pad block of an odd-width row (their
     * lanes past w are discarded): defined, for the checkers */
    if (s->coef)
        memset(s->coef, 0, (size_t)h * (size_t)cpitch_of(w) * sizeof *s->coef);
    rw_hs_solver_resize(s, w, h);
}

void rw_hs_solver_bands(rw_hs_solver *s, rw_arena *a, int nbands)
{
    s->nbands = 1;
    s->band_rows = 0;
    if (nbands <= 1 || s->cap_h < 2)
        return;
    int nb = nbands < s->cap_h ? nbands : s->cap_h;
    int w = s->cap_w;
    size_t pw = (size_t)(blocks_of(w) * 8 + 2 * RW_HS_PAD), bw8 = (size_t)blocks_of(w) * 8;
    /* a band's rows and those a pass of RW_HS_TMAX - 1 iterations reaches */
    s->band_rows = (s->cap_h + nb - 1) / nb + 2 * (2 * (RW_HS_TMAX - 1) + 1);
    s->bstate =
        rw_arena_array(a, (size_t)nb * s->band_rows * (size_t)s->cap_stride, sizeof(int16_t));
    s->brows = rw_arena_array(a, (size_t)nb * 2 * pw, sizeof(int32_t));
    s->bt32 = rw_arena_array(a, (size_t)nb * 7 * bw8, sizeof(int32_t));
    s->ba2row = rw_arena_array(a, (size_t)nb * bw8, sizeof(uint32_t));
    s->bband = rw_arena_array(a, (size_t)nb * (RW_HS_TMAX - 1) * 5 * (size_t)s->cap_stride,
                              sizeof(int16_t));
    s->nbands = nb;
}

void rw_hs_solver_resize(rw_hs_solver *s, int w, int h)
{
    s->w = w;
    s->h = h;
    s->bw = blocks_of(w);
    s->cpitch = cpitch_of(w);
    s->stride = stride_of(w);
    s->obase = 2 * (half_of(w) + RW_HS_PAD);
    s->crows = 0; /* the level's coefficients are for the old size */
}

void rw_hs_state_zero(rw_hs_solver *s)
{
    size_t cells = (size_t)s->h * (size_t)s->stride; /* the current level */
    memset(s->st, 0, cells * sizeof *s->st);
    s->phase = 0;
    if (s->sor)
        return; /* SOR reads only st (in bands it writes every row of st2, then
                   swaps them): neither st2 nor the band is read before written */
    memset(s->st2, 0, cells * sizeof *s->st2);
    /* The band too: its rows are written from pixel -1 to the end of the
     * last 8-pixel block, but the vector kernel's right-neighbour load of
     * that last block reads one pixel further, which nothing writes. The
     * value only reaches padding pixels (x >= w; the halo then overwrites
     * pixel w), so the flow does not depend on it; zeroed here, the read is
     * of defined memory (valgrind). */
    memset(s->band, 0, (size_t)(RW_HS_TMAX - 1) * 5 * (size_t)s->stride * sizeof *s->band);
    if (s->bband) /* the bands' own (rw_hs_solver_bands), likewise */
        for (int b = 0; b < s->nbands; b++)
            memset(s->bband + (size_t)b * (RW_HS_TMAX - 1) * 5 * (size_t)s->cap_stride, 0,
                   (size_t)(RW_HS_TMAX - 1) * 5 * (size_t)s->stride * sizeof *s->bband);
}

void rw_hs_state_set(rw_hs_solver *s, const rw_qf_t *u, const rw_qf_t *v)
{
    int w = s->w, ob = s->split ? s->obase : 0;
    for (int y = 0; y < s->h; y++) {
        int16_t *r = s->st + (size_t)y * s->stride + 2 * RW_HS_PAD;
        const rw_qf_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        for (int x = 0; x < w; x++) {
            int o = ob ? pos_of(x, ob) : 2 * x;
            r[o] = ur[x];
            r[o + 1] = vr[x];
        }
        if (ob)
            halo_split(r, w, ob);
        else
            halo(r, w);
    }
}

/* Re-lay the state for SOR (split = 1) or Jacobi (0): read out as planes
 * into st2 (h rows of stride >= 2 w int16, which neither iteration reads
 * before writing it) and written back in the other layout. */
static void state_relayout(rw_hs_solver *s, int split)
{
    rw_qf_t *u = s->st2, *v = s->st2 + (size_t)s->w * s->h;
    rw_hs_state_get(s, NULL, NULL, u, v);
    s->split = split;
    rw_hs_state_set(s, u, v);
}

/* ob: the SOR layout's odd-plane offset, 0 for the Jacobi layout. */
static RW_ALWAYS_INLINE void state_get_body(const int16_t *st, int stride, int ob, int w, int h,
                                            const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u,
                                            rw_qf_t *v)
{
    for (int y = 0; y < h; y++) {
        const int16_t *r = st + (size_t)y * stride + 2 * RW_HS_PAD;
        rw_qf_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        for (int x = 0; x < w; x++) {
            int o = ob ? pos_of(x, ob) : 2 * x;
            ur[x] = u0 ? rw_sat16(u0[(size_t)y * w + x] + r[o]) : r[o];
            vr[x] = v0 ? rw_sat16(v0[(size_t)y * w + x] + r[o + 1]) : r[o + 1];
        }
    }
}

static void state_get_c(const int16_t *st, int stride, int ob, int w, int h, const rw_qf_t *u0,
                        const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v)
{
    state_get_body(st, stride, ob, w, h, u0, v0, u, v);
}

void rw_hs_state_get(const rw_hs_solver *s, const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u,
                     rw_qf_t *v)
{
    int ob = s->split ? s->obase : 0;
    rw_hs_kernels_of(s->simd)->state_get(s->st, s->stride, ob, s->w, s->h, u0, v0, u, v);
}

/* ---- smoothing ---------------------------------------------------------- */

static RW_ALWAYS_INLINE void smooth_body(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w,
                                         int h, int presmooth)
{
    size_t n = (size_t)w * h;
    if (!presmooth) {
        for (size_t i = 0; i < n; i++)
            dst[i] = (uint16_t)(src[i] << 8);
        return;
    }
    /* Horizontal: tmp = a + 4b + 6c + 4d + e <= 16 * 255 = 4080. */
    for (int y = 0; y < h; y++) {
        const uint8_t *r = src + (size_t)y * w;
        uint16_t *t = tmp + (size_t)y * w;
        int x = 0;
        for (; x < w && x < 2; x++)
            t[x] = (uint16_t)(r[rw_clampi(x - 2, 0, w - 1)] + 4 * r[rw_clampi(x - 1, 0, w - 1)] +
                              6 * r[x] + 4 * r[rw_clampi(x + 1, 0, w - 1)] +
                              r[rw_clampi(x + 2, 0, w - 1)]);
        for (; x < w - 2; x++)
            t[x] = (uint16_t)(r[x - 2] + 4 * r[x - 1] + 6 * r[x] + 4 * r[x + 1] + r[x + 2]);
        for (; x < w; x++)
            t[x] = (uint16_t)(r[rw_clampi(x - 2, 0, w - 1)] + 4 * r[rw_clampi(x - 1, 0, w - 1)] +
                              6 * r[x] + 4 * r[rw_clampi(x + 1, 0, w - 1)] +
                              r[rw_clampi(x + 2, 0, w - 1)]);
    }
    /* Vertical: dst = the 25-tap sum, Q8 of the grey level, <= 65280. */
    for (int y = 0; y < h; y++) {
        const uint16_t *ra = tmp + (size_t)rw_clampi(y - 2, 0, h - 1) * w;
        const uint16_t *rb = tmp + (size_t)rw_clampi(y - 1, 0, h - 1) * w;
        const uint16_t *rc = tmp + (size_t)y * w;
        const uint16_t *rd = tmp + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        const uint16_t *re = tmp + (size_t)rw_clampi(y + 2, 0, h - 1) * w;
        uint16_t *o = dst + (size_t)y * w;
        for (int x = 0; x < w; x++)
            o[x] = (uint16_t)(ra[x] + 4 * rb[x] + 6 * rc[x] + 4 * rd[x] + re[x]);
    }
}

static void smooth_c(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h, int presmooth)
{
    smooth_body(src, dst, tmp, w, h, presmooth);
}

#if RW_SIMD_X86
RW_AVX2_FN static void smooth_avx2(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h,
                                   int presmooth)
{
    smooth_body(src, dst, tmp, w, h, presmooth);
}
#endif

void rw_hs_smooth(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h, int presmooth,
                  int simd)
{
    rw_hs_kernels_of(simd)->smooth(src, dst, tmp, w, h, presmooth);
}

/* ---- the level ---------------------------------------------------------- */

static int coef_setup(double alpha, coef_consts *c)
{
    if (!(alpha >= 0.1 && alpha <= 500))
        return RW_EINVAL;
    c->sh = alpha <= 128 ? 0 : (alpha <= 256 ? 1 : 2);
    double a = alpha / (double)(1 << c->sh);
    c->a2 = (uint32_t)(a * a * 65536.0 + 0.5);
    return RW_OK;
}

int rw_hs_set_level(rw_hs_solver *s, const rw_hs_level *lv)
{
    /* the windowed tensor data term only with the HOR kernel (the pixel
     * tensor of gradient constancy runs with the first-order kernels: their
     * bounds hold for any 0 <= M <= I, see gc_px_range in rw_hs_coef.c) */
    if (!(lv->beta >= 0 && lv->beta <= 400) || (lv->jxx && !(lv->beta > 0)))
        return RW_EINVAL;
    /* every check before the solver changes: a refused level leaves it as
     * it was (the iteration and the state's layout included) */
    if (lv->grad != 0 &&
        (!(lv->grad > 0 && lv->grad <= 100) || !(lv->bright >= 0 && lv->bright <= 100) ||
         !(lv->zeta >= 0.01 && lv->zeta <= 1000) || lv->beta > 0 || lv->jxx))
        return RW_EINVAL;
    if ((lv->wts != NULL) != (lv->fw != NULL) || (lv->wts && !(lv->omega != 0)))
        return RW_EINVAL; /* the robust weights: both, and with SOR */
    if (lv->omega != 0 && (!(lv->omega >= 1 && lv->omega < 2) || lv->beta > 0 || lv->jxx))
        return RW_EINVAL;
    /* The data term's point solve sees alpha_eff^2 = alpha^2 + 1.25 beta^2
     * (the centre weight of the smoothness terms, see the HOR kernel). */
    double a2 = lv->alpha * lv->alpha + 1.25 * lv->beta * lv->beta;
    coef_consts c;
    int rc = coef_setup(lv->beta > 0 ? sqrt(a2) : lv->alpha, &c);
    if (rc != RW_OK || !(lv->alpha >= 0.1 && lv->alpha <= 500))
        return RW_EINVAL;
    s->lv = *lv;
    s->crows = 0; /* the coefficient rows are the new level's, made as the first pass goes */
    s->a2 = c.a2;
    s->sh = c.sh;
    s->gc = 0;
    if (lv->grad != 0) {
        /* gradient constancy: the first-order smoothness, pixel data term */
        s->gc = 1;
        s->gc_wb = (int32_t)floor(lv->bright * 4096.0 + 0.5);
        s->gc_wg = (int32_t)floor(lv->grad * 4096.0 + 0.5);
        s->gc_z2 = (int64_t)floor(lv->zeta * lv->zeta * 4194304.0 + 0.5);
        if (s->gc_z2 < 1)
            s->gc_z2 = 1;
    }
    s->radius = lv->beta > 0 ? 2 : 1;
    /* SOR: first order with the rank-1 data term only (the HOR stencil
     * couples pixels of the same colour, and its bounds are the damped
     * Jacobi's) */
    s->sor = 0;
    s->sor_w1 = 0;
    if (lv->omega != 0) {
        double w1 = floor((lv->omega - 1) * 32768.0 + 0.5);
        s->sor = 1;
        s->sor_w1 = (int32_t)(w1 > 32767 ? 32767 : w1);
    }
    if (lv->beta > 0) {
        /* HOR target weights in Q20: a1 m - a2 S4(m) + a0 u, m = S4(u),
         * a1 = (alpha^2 + 2 beta^2) / 4c, a2 = beta^2 / 16c, a0 = 1 - 4 a1 + 16 a2. */
        double b2 = lv->beta * lv->beta;
        s->hor_a1 = (int32_t)((lv->alpha * lv->alpha + 2 * b2) / (4 * a2) * 1048576.0 + 0.5);
        s->hor_a2 = (int32_t)(b2 / (16 * a2) * 1048576.0 + 0.5);
        s->hor_a0 = 1048576 - 4 * s->hor_a1 + 16 * s->hor_a2;
    }
    if (s->split != s->sor)
        state_relayout(s, s->sor); /* the state carries over (warm start) */
    return RW_OK;
}

/* ---- the kernel table: the choice between C, AVX2 and NEON --------------
 * The one place that picks a stage's kernels for the instruction set. The
 * plain C set is the definition; the AVX2 set (rw_hs_avx2.c,
 * rw_hs_coef_avx2.c, rw_hs_iter_avx2.c, and the plain C bodies compiled
 * for AVX2 in rw_hs.c, rw_hs_coef.c, rw_hs_iter.c) and, on AArch64
 * (RW_SIMD_NEON), the NEON set (rw_hs_neon.c, rw_hs_coef_neon.c,
 * rw_hs_iter_neon.c, the Jacobi pass body instantiated with
 * RW_HS_ISA_NEON, SOR's with its NEON row kernel) give the same bits. The
 * NEON set takes the plain C kernels of the windowed tensor and HOR (their
 * AVX2 ones are the same plain C compiled for AVX2; the baseline build is
 * already compiled for NEON). The flag is the solver's simd
 * (rw_simd_have()). */

static const rw_hs_kernels kernels_c = {
    .state_get = state_get_c,
    .smooth = smooth_c,
    .coef_row = rw_hs_coef_row_c,
    .tensor_row = rw_hs_tensor_row_c,
    .gc_row = rw_hs_gc_row_c,
    .jacobi_pass = rw_hs_jacobi_pass_c,
    .hor_pass = rw_hs_hor_pass_c,
    .sor_pass = rw_hs_sor_pass_c,
};

#if RW_SIMD_X86
static const rw_hs_kernels kernels_avx2 = {
    .state_get = rw_hs_state_get_avx2,
    .smooth = smooth_avx2,
    .coef_row = rw_hs_coef_row_avx2,
    .tensor_row = rw_hs_tensor_row_avx2,
    .gc_row = rw_hs_gc_row_avx2,
    .jacobi_pass = rw_hs_jacobi_pass_avx2,
    .hor_pass = rw_hs_hor_pass_avx2,
    .sor_pass = rw_hs_sor_pass_avx2,
};
#endif

#if RW_SIMD_NEON
static const rw_hs_kernels kernels_neon = {
    .state_get = rw_hs_state_get_neon,
    .smooth = rw_hs_smooth_neon,
    .coef_row = rw_hs_coef_row_neon,
    .tensor_row = rw_hs_tensor_row_c,
    .gc_row = rw_hs_gc_row_neon,
    .jacobi_pass = rw_hs_jacobi_pass_neon,
    .hor_pass = rw_hs_hor_pass_c,
    .sor_pass = rw_hs_sor_pass_neon,
};
#endif

const rw_hs_kernels *rw_hs_kernels_of(int simd)
{
#if RW_SIMD_X86
    if (simd)
        return &kernels_avx2;
#endif
#if RW_SIMD_NEON
    if (simd)
        return &kernels_neon;
#endif
    (void)simd;
    return &kernels_c;
}

/* ---- streaming single-level Horn-Schunck -------------------------------- */

void rw_hs_layout(rw_hs *hs, rw_arena *a, int w, int h)
{
    size_t n = (size_t)w * h;
    hs->w = w;
    hs->h = h;
    hs->u = rw_arena_array(a, n, sizeof(rw_qf_t));
    hs->v = rw_arena_array(a, n, sizeof(rw_qf_t));
    hs->s0 = rw_arena_array(a, n, sizeof(uint16_t));
    hs->s1 = rw_arena_array(a, n, sizeof(uint16_t));
    hs->tmp = rw_arena_array(a, n, sizeof(uint16_t));
    rw_hs_solver_layout(&hs->sol, a, w, h);
}

void rw_hs_reset(rw_hs *hs)
{
    size_t n = (size_t)hs->w * hs->h;
    memset(hs->u, 0, n * sizeof *hs->u);
    memset(hs->v, 0, n * sizeof *hs->v);
    rw_hs_state_zero(&hs->sol);
}

int rw_hs_flow(rw_hs *hs, const uint8_t *f0, const uint8_t *f1, const rw_hs_params *p)
{
    if (!(p->alpha >= 0.1 && p->alpha <= 500) || p->iterations < 1)
        return RW_EINVAL;
    int simd = hs->sol.simd;
    rw_hs_smooth(f0, hs->s0, hs->tmp, hs->w, hs->h, p->presmooth, simd);
    rw_hs_smooth(f1, hs->s1, hs->tmp, hs->w, hs->h, p->presmooth, simd);
    rw_hs_level lv = {.s0 = hs->s0, .s1 = hs->s1, .alpha = p->alpha, .omega = p->omega};
    int rc = rw_hs_set_level(&hs->sol, &lv);
    if (rc != RW_OK)
        return rc;
    rw_hs_iterate(&hs->sol, p->iterations);
    rw_hs_state_get(&hs->sol, NULL, NULL, hs->u, hs->v);
    return RW_OK;
}
