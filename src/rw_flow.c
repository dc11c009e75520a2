/* rw_flow.c - the optical-flow dispatcher: parameters, memory, frame
 * preparation (pyramid), coarse-to-fine with warping for every method, and
 * the confidence (see rw_flow.h). */
#include "rw_flow.h"

#include <stdio.h>
#include <string.h>

#include "rw_config.h"
#include "rw_error.h"
#include "rw_simd.h" /* rw_simd_have */

static const char *const method_names[] = {"hs", "lk", "hor-hs", "hor-lk"};

const char *rw_flow_method_name(int m)
{
    return m >= 0 && m < 4 ? method_names[m] : "?";
}

int rw_flow_method_from_name(const char *name)
{
    for (int i = 0; i < 4; i++)
        if (strcmp(name, method_names[i]) == 0)
            return i;
    return -1;
}

void rw_flow_params_default(rw_flow_params *p)
{
    memset(p, 0, sizeof *p);
    p->method = RW_FM_HS;
    p->alpha = 6;
    p->beta = 0;
    p->iterations = 30;
    p->levels = 1;
    p->warps = 1;
    p->presmooth = 1;
    p->median = 0;
    p->lk_radius = 2;
    p->lk_min_eig = 1.0;
    p->conf_texture = 4.0;
    p->conf_residual = 24.0;
    p->warm = 1;
    p->gradient = 0;
    p->brightness = 1;
    p->gradient_zeta = 4;
}

void rw_flow_params_pair(rw_flow_params *p, int method)
{
    rw_flow_params_default(p);
    p->method = method;
    p->levels = 5;
    p->warps = 3;
    p->beta = 8; /* used by hor-hs and hor-lk only */
    p->median = 1;
    p->presmooth = 0;
    p->warm = 0;
    if (method == RW_FM_HS) {
        p->iterations = 10;
        p->omega = 1.9;   /* red-black SOR: 10 iterations solve a warp better than
                             80 Jacobi ones (docs/flow.md) */
        p->robust = 0.05; /* edge-stopping smoothness: motion edges stay sharp */
        p->alpha = 20;
        p->gradient = 5; /* gradient constancy beside brightness constancy */
        p->brightness = 0.2;
        p->gradient_zeta = 4;
        p->warps = 2; /* with it, 2 warps do as well as 3 did */
    } else {
        p->iterations = 80; /* Jacobi (damped for HOR), quadratic smoothness */
        p->alpha = 14;
    }
}

void rw_flow_params_from_config(const rw_config *c, rw_flow_params *p)
{
    rw_flow_params_default(p);
    p->method = c->flow_method;
    p->alpha = c->alpha;
    p->beta = c->beta;
    p->iterations = c->iterations;
    p->levels = c->levels;
    p->warps = c->warps;
    p->presmooth = c->presmooth;
    p->median = c->median;
    p->lk_radius = c->lk_radius;
    p->lk_min_eig = c->lk_min_eig;
    p->conf_texture = c->conf_texture;
    p->conf_residual = c->conf_residual;
    p->warm = c->warm_start;
    p->omega = c->flow_method == RW_FM_HS ? c->omega : 0; /* SOR is for hs only */
    p->robust = p->omega != 0 ? c->robust : 0;
    p->gradient = c->flow_method == RW_FM_HS ? c->gradient : 0;
    p->brightness = c->brightness;
    p->gradient_zeta = c->gradient_zeta;
}

static int bad(char *err, size_t errlen, const char *what)
{
    if (err && errlen)
        snprintf(err, errlen, "flow: %s", what);
    return RW_EINVAL;
}

int rw_flow_params_check(const rw_flow_params *p, char *err, size_t errlen)
{
    if (p->method < 0 || p->method > 3)
        return bad(err, errlen, "unknown method");
    if (!(p->alpha >= 0.1 && p->alpha <= 500))
        return bad(err, errlen, "alpha must be in 0.1 .. 500");
    if (!(p->beta >= 0 && p->beta <= 400))
        return bad(err, errlen, "beta must be in 0 .. 400");
    if ((p->method == RW_FM_HOR_HS || p->method == RW_FM_HOR_LK) && !(p->beta > 0))
        return bad(err, errlen, "the hor-* methods need beta > 0");
    if (p->alpha * p->alpha + 1.25 * p->beta * p->beta > 500.0 * 500.0)
        return bad(err, errlen, "alpha^2 + 1.25 beta^2 must be at most 500^2");
    if (!(p->omega == 0 || (p->omega >= 1 && p->omega < 2)))
        return bad(err, errlen, "omega must be 0 (Jacobi) or in 1 .. 1.99 (SOR)");
    if (p->omega != 0 && p->method != RW_FM_HS)
        return bad(err, errlen, "omega (SOR iterations) applies to method hs only");
    if (!(p->robust >= 0 && p->robust <= 10))
        return bad(err, errlen, "robust must be in 0 .. 10");
    if (p->robust > 0 && !(p->method == RW_FM_HS && p->omega != 0))
        return bad(err, errlen,
                   "robust (edge-stopping smoothness) needs method hs with SOR (omega)");
    if (!(p->gradient >= 0 && p->gradient <= 100) || !(p->brightness >= 0 && p->brightness <= 100))
        return bad(err, errlen, "gradient and brightness must be in 0 .. 100");
    if (!(p->gradient_zeta >= 0.01 && p->gradient_zeta <= 1000))
        return bad(err, errlen, "gradient_zeta must be in 0.01 .. 1000");
    if (p->gradient > 0 && p->method != RW_FM_HS)
        return bad(err, errlen, "gradient (gradient constancy) applies to method hs only");
    if (p->iterations < 1 || p->iterations > 10000)
        return bad(err, errlen, "iterations must be in 1 .. 10000");
    if (p->levels < 1 || p->levels > RW_FLOW_MAX_LEVELS)
        return bad(err, errlen, "levels must be in 1 .. 6");
    if (p->warps < 1 || p->warps > 20)
        return bad(err, errlen, "warps must be in 1 .. 20");
    if (p->lk_radius < 1 || p->lk_radius > 7)
        return bad(err, errlen, "lk_radius must be in 1 .. 7");
    if (!(p->lk_min_eig >= 0 && p->lk_min_eig <= 10000))
        return bad(err, errlen, "lk_min_eig must be in 0 .. 10000");
    if (!(p->conf_texture >= 0 && p->conf_texture <= 10000) ||
        !(p->conf_residual > 0 && p->conf_residual <= 255))
        return bad(err, errlen, "confidence parameters out of range");
    return RW_OK;
}

void rw_flow_layout(rw_flow *f, rw_arena *a, int w, int h, int levels, int slots)
{
    memset(f, 0, sizeof *f);
    if (levels < 1)
        levels = 1;
    if (levels > RW_FLOW_MAX_LEVELS)
        levels = RW_FLOW_MAX_LEVELS;
    if (slots < 2)
        slots = 2;
    f->w = w;
    f->h = h;
    f->nslots = slots;
    int lw = w, lh = h, nlev = 0;
    while (nlev < levels) {
        f->lw[nlev] = lw;
        f->lh[nlev] = lh;
        nlev++;
        if (lw < 4 || lh < 4)
            break; /* a coarser level would not have a 5x5 neighbourhood */
        lw = (lw + 1) / 2;
        lh = (lh + 1) / 2;
    }
    f->nlev = nlev;
    size_t n = (size_t)w * h;
    f->S = rw_arena_array(a, (size_t)slots * nlev, sizeof *f->S);
    for (int s = 0; s < slots; s++)
        for (int l = 0; l < nlev; l++) {
            uint16_t *p = rw_arena_array(a, (size_t)f->lw[l] * f->lh[l], sizeof(uint16_t));
            if (f->S)
                f->S[s * nlev + l] = p;
        }
    f->grey = rw_arena_alloc(a, n);
    f->tmp = rw_arena_array(a, n, sizeof(uint16_t));
    f->s1w = rw_arena_array(a, n, sizeof(uint16_t));
    f->s1shift = rw_arena_array(a, n, sizeof(uint16_t));
    f->oob = rw_arena_alloc(a, n);
    f->u0 = rw_arena_array(a, n, sizeof(int16_t));
    f->v0 = rw_arena_array(a, n, sizeof(int16_t));
    f->u1 = rw_arena_array(a, n, sizeof(int16_t));
    f->v1 = rw_arena_array(a, n, sizeof(int16_t));
    f->lu = rw_arena_array(a, n, sizeof(int16_t));
    f->lv = rw_arena_array(a, n, sizeof(int16_t));
    /* + 32: the robust weights (hs) live here and the AVX2 SOR reads a
     * row's weights in blocks of 16 pixels, up to 120 bytes past its end */
    f->jt = rw_arena_array(a, 5 * n + 32, sizeof(int32_t));
    /* the AVX2 SOR reads a row's robust weights in blocks of 16 pixels, past
     * the last row of a small level into bytes no level writes: defined once
     * here, though those lanes are discarded (memcheck cannot tell) */
    if (f->jt)
        memset(f->jt, 0, (5 * n + 32) * sizeof *f->jt);
    f->jcol = rw_arena_array(a, 5 * (size_t)w, sizeof(int64_t));
    f->jrow = rw_arena_array(a, 10 * (size_t)w, sizeof(int32_t));
    f->u = rw_arena_array(a, n, sizeof(rw_qf_t));
    f->v = rw_arena_array(a, n, sizeof(rw_qf_t));
    f->conf = rw_arena_alloc(a, n);
    f->prev_u = rw_arena_array(a, n, sizeof(rw_qf_t));
    f->prev_v = rw_arena_array(a, n, sizeof(rw_qf_t));
    f->rlut = rw_arena_array(a, RW_FLOW_RLUT + 1, sizeof(uint16_t));
    if (f->rlut)
        rw_flow_robust_table(f->rlut, RW_FLOW_ROBUST_WMIN);
    rw_hs_solver_layout(&f->sol, a, w, h);
    f->simd = rw_simd_have(); /* the AVX2 kernels on x86-64, the solver's NEON set on AArch64 */
    f->sol.simd = f->simd;
}

void rw_flow_bands(rw_flow *f, rw_arena *a, int nbands)
{
    rw_hs_solver_bands(&f->sol, a, nbands);
    f->nbands = f->sol.nbands;
    if (f->nbands <= 1)
        return;
    f->bcol = rw_arena_array(a, (size_t)f->nbands * 3 * (size_t)f->w, sizeof(int32_t));
    f->bts = rw_arena_alloc(a, (size_t)f->nbands * (size_t)((f->w + 3) / 4 + f->w));
}

void rw_flow_reset(rw_flow *f)
{
    size_t n = (size_t)f->w * f->h;
    memset(f->u, 0, n * sizeof *f->u);
    memset(f->v, 0, n * sizeof *f->v);
    memset(f->conf, 0, n);
    f->have_prev = 0;
    rw_hs_solver_resize(&f->sol, f->w, f->h);
    rw_hs_state_zero(&f->sol);
}

int rw_flow_prepare(rw_flow *f, int slot, const uint8_t *grey, int levels, int presmooth)
{
    if (slot < 0 || slot >= f->nslots || levels < 1)
        return RW_EINVAL;
    if (levels > f->nlev)
        levels = f->nlev;
    int simd = f->simd;
    const uint8_t *g = grey;
    for (int l = 0; l < levels; l++) {
        int w = f->lw[l], h = f->lh[l];
        uint16_t *S = f->S[slot * f->nlev + l];
        rw_hs_smooth(g, S, f->tmp, w, h, presmooth, simd);
        if (l + 1 < levels) {
            /* REDUCE: the 5x5 binomial (even without presmoothing), then
             * every other pixel */
            const uint16_t *blur = S;
            if (!presmooth) {
                rw_hs_smooth(g, f->s1w, f->tmp, w, h, 1, simd);
                blur = f->s1w;
            }
            rw_flow_decimate(blur, w, h, f->grey);
            g = f->grey;
        }
    }
    return RW_OK;
}

/* (u0, v0) := (u1, v1), the old planes becoming the scratch: the planes are
 * the same size (the finest level's), so swapping replaces a copy. */
static void swap_planes(rw_flow *f)
{
    int16_t *t = f->u0;
    f->u0 = f->u1;
    f->u1 = t;
    t = f->v0;
    f->v0 = f->v1;
    f->v1 = t;
}

/* The flow of level l (u0, v0) doubled onto level l - 1, into u0, v0. */
static void to_finer(rw_flow *f, int l)
{
    int w = f->lw[l], h = f->lh[l], fw = f->lw[l - 1], fh = f->lh[l - 1];
    rw_flow_upsample(f->u0, w, h, f->u1, fw, fh);
    rw_flow_upsample(f->v0, w, h, f->v1, fw, fh);
    swap_planes(f);
}

/* The previous flow (finest level) scaled to level l: every 2^l-th pixel,
 * divided by 2^l, rounded. */
static void prev_to_level(rw_flow *f, int l)
{
    int w = f->lw[l], h = f->lh[l], step = 1 << l;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int xs = x * step < f->w ? x * step : f->w - 1;
            int ys = y * step < f->h ? y * step : f->h - 1;
            size_t i = (size_t)ys * f->w + xs;
            int32_t r = l ? 1 << (l - 1) : 0;
            f->u0[(size_t)y * w + x] = (int16_t)((f->prev_u[i] + r) >> l);
            f->v0[(size_t)y * w + x] = (int16_t)((f->prev_v[i] + r) >> l);
        }
}

/* u0 += (du, dv), saturated (du in u1, v1). */
static void add_increment(rw_flow *f, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        f->u0[i] = rw_sat16(f->u0[i] + f->u1[i]);
        f->v0[i] = rw_sat16(f->v0[i] + f->v1[i]);
    }
}

/* One warp of one level: frame 1 warped by u0, the method's increment,
 * u0 updated (and median filtered). */
static int warp_step(rw_flow *f, const uint16_t *S0, const uint16_t *S1, int l,
                     const rw_flow_params *p)
{
    int w = f->lw[l], h = f->lh[l];
    size_t n = (size_t)w * h;
    rw_flow_warp(S0, S1, f->u0, f->v0, w, h, f->s1w, f->oob, f->simd);
    int32_t *jp[5];
    for (int k = 0; k < 5; k++)
        jp[k] = f->jt + (size_t)k * n;
    if (p->method == RW_FM_LK) {
        rw_flow_tensor(S0, f->s1w, w, h, p->lk_radius, 5, jp, f->jcol, f->jrow, f->simd);
        rw_flow_lk_solve(jp, (int)n, p->lk_min_eig, f->u1, f->v1, f->oob /* reused: ok */, f->simd);
        add_increment(f, n);
    } else {
        rw_hs_solver *s = &f->sol;
        rw_hs_solver_resize(s, w, h);
        rw_hs_level lv = {.s0 = S0,
                          .s1 = f->s1w,
                          .alpha = p->alpha,
                          .omega = p->omega,
                          .grad = p->gradient,
                          .bright = p->brightness,
                          .zeta = p->gradient_zeta};
        if (p->robust > 0) { /* hs with SOR: rw_flow_params_check */
            /* the weights in the tensor planes, which hs does not use:
             * 4 int16 per pixel, fw, and the raw edge weights */
            int16_t *wts = (int16_t *)(void *)f->jt;
            uint16_t *fw = (uint16_t *)(void *)(f->jt + 2 * n);
            uint16_t *raw = (uint16_t *)(void *)(f->jt + 3 * n);
            int32_t eps = (int32_t)(p->robust * RW_QF_ONE + 0.5);
            rw_flow_robust_weights(f->u0, f->v0, w, h, eps, f->rlut, raw, wts, fw,
                                   (uint32_t *)(void *)f->jcol, f->simd);
            lv.wts = wts;
            lv.fw = fw;
        }
        if (p->method == RW_FM_HOR_HS || p->method == RW_FM_HOR_LK)
            lv.beta = p->beta;
        if (p->method == RW_FM_HOR_LK) {
            rw_flow_tensor(S0, f->s1w, w, h, p->lk_radius, 5, jp, f->jcol, f->jrow, f->simd);
            lv.jxx = jp[0];
            lv.jxy = jp[1];
            lv.jyy = jp[2];
            lv.jxt = jp[3];
            lv.jyt = jp[4];
        }
        int rc = rw_hs_set_level(s, &lv);
        if (rc != RW_OK)
            return rc;
        /* the pull of the base flow needs the level's weights: set, then fill */
        if (lv.wts) {
            rw_flow_pull_weighted(f->u0, w, h, lv.wts, f->lu, f->simd);
            rw_flow_pull_weighted(f->v0, w, h, lv.wts, f->lv, f->simd);
        } else {
            rw_flow_pull(f->u0, w, h, s, f->lu);
            rw_flow_pull(f->v0, w, h, s, f->lv);
        }
        s->lv.lu = f->lu;
        s->lv.lv = f->lv;
        rw_hs_state_zero(s);
        rw_hs_iterate(s, p->iterations);
        rw_hs_state_get(s, f->u0, f->v0, f->u1, f->v1);
        swap_planes(f);
    }
    if (p->median) {
        rw_flow_median3(f->u0, f->u1, w, h, f->simd);
        rw_flow_median3(f->v0, f->v1, w, h, f->simd);
        swap_planes(f);
    }
    return RW_OK;
}

/* out(x, y) = s(x + sx, y + sy), edges replicated. */
static void shift_frame(const uint16_t *s, int w, int h, int sx, int sy, uint16_t *out)
{
    for (int y = 0; y < h; y++) {
        const uint16_t *r = s + (size_t)rw_clampi(y + sy, 0, h - 1) * w;
        uint16_t *o = out + (size_t)y * w;
        int a = rw_clampi(-sx, 0, w),
            b = rw_clampi(w - sx, 0, w); /* x + sx inside for a <= x < b */
        for (int x = 0; x < a; x++)
            o[x] = r[0];
        if (b > a)
            memcpy(o + a, r + a + sx, (size_t)(b - a) * sizeof *o);
        for (int x = b > a ? b : a; x < w; x++)
            o[x] = r[w - 1];
    }
}

/* The pre-shift back into the flow (Q10, saturated); pixels whose frame-1
 * match was outside the frame get no confidence. */
static void add_shift(rw_flow *f, int sx, int sy)
{
    int w = f->w, h = f->h;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            f->u[i] = rw_sat16(f->u[i] + sx * RW_QF_ONE);
            f->v[i] = rw_sat16(f->v[i] + sy * RW_QF_ONE);
            if (x + sx < 0 || x + sx >= w || y + sy < 0 || y + sy >= h)
                f->conf[i] = 0;
        }
}

/* Band b of the residual and confidence: rows of whole 4-row blocks (the
 * confidence's block rows read only their own rows of the residual). */
typedef struct {
    rw_flow *f;
    const uint16_t *S0, *S1;
    const rw_flow_params *p;
    int linear;
} finish_job;

static void finish_band(void *arg, int b, int nb)
{
    const finish_job *j = arg;
    rw_flow *f = j->f;
    int nbr = (f->h + 3) / 4, y0 = 4 * rw_band_lo(nbr, b, nb), y1 = 4 * rw_band_lo(nbr, b + 1, nb);
    y1 = y1 > f->h ? f->h : y1;
    rw_flow_residual_rows(j->S0, j->S1, f->u, f->v, f->w, f->h, j->linear, f->s1w, f->oob, f->simd,
                          y0, y1);
    rw_flow_confidence_rows(j->S0, j->S1, f->s1w, f->oob, f->w, f->h, j->p->conf_texture,
                            j->p->conf_residual, f->conf, f->bcol + (size_t)b * 3 * f->w,
                            f->bts + (size_t)b * ((f->w + 3) / 4 + f->w), f->simd, y0, y1);
}

static void finish(rw_flow *f, const uint16_t *S0, const uint16_t *S1, const rw_flow_params *p,
                   int linear)
{
    size_t n = (size_t)f->w * f->h;
    memcpy(f->prev_u, f->u, n * sizeof *f->u);
    memcpy(f->prev_v, f->v, n * sizeof *f->v);
    f->have_prev = 1;
    f->prev_levels = p->levels;
    f->prev_warps = p->warps;
    f->prev_method = p->method;
    /* confidence: texture of frame 0, residual after the final flow */
    int nbr = (f->h + 3) / 4, nb = f->nbands < nbr ? f->nbands : nbr;
    if (nb > 1) {
        finish_job j = {f, S0, S1, p, linear};
        rw_run_bands(f->sol.runner, nb, finish_band, &j);
        return;
    }
    rw_flow_residual(S0, S1, f->u, f->v, f->w, f->h, linear, f->s1w, f->oob, f->simd);
    rw_flow_confidence(S0, S1, f->s1w, f->oob, f->w, f->h, p->conf_texture, p->conf_residual,
                       f->conf, f->jrow, f->grey, f->simd);
}

int rw_flow_compute(rw_flow *f, int slot0, int slot1, const rw_flow_params *p)
{
    int rc = rw_flow_params_check(p, NULL, 0);
    if (rc != RW_OK)
        return rc;
    if (slot0 < 0 || slot0 >= f->nslots || slot1 < 0 || slot1 >= f->nslots)
        return RW_EINVAL;
    int levels = p->levels < f->nlev ? p->levels : f->nlev;
    size_t n = (size_t)f->w * f->h;
    int hs_like = p->method != RW_FM_LK;
    f->sol.simd = f->simd;
    if (hs_like && levels == 1 && p->warps == 1 && p->method != RW_FM_HOR_LK) {
        /* The classic streaming Horn-Schunck: no warp, the iteration state
         * is the flow and carries over (warm) from the previous call. */
        rw_hs_solver *s = &f->sol;
        rw_hs_solver_resize(s, f->w, f->h);
        int cold = !p->warm || !f->have_prev || f->prev_method != p->method ||
                   f->prev_levels != 1 || f->prev_warps != 1;
        const uint16_t *S0 = f->S[slot0 * f->nlev], *S1 = f->S[slot1 * f->nlev];
        int sx = f->shift_x, sy = f->shift_y;
        if (sx || sy) {
            shift_frame(S1, f->w, f->h, sx, sy, f->s1shift);
            S1 = f->s1shift;
        }
        rw_hs_level lv = {.s0 = S0,
                          .s1 = S1,
                          .alpha = p->alpha,
                          .beta = p->method == RW_FM_HOR_HS ? p->beta : 0,
                          .omega = p->omega,
                          .grad = p->gradient,
                          .bright = p->brightness,
                          .zeta = p->gradient_zeta};
        rc = rw_hs_set_level(s, &lv);
        if (rc != RW_OK)
            return rc;
        if (cold)
            rw_hs_state_zero(s); /* after the level: what it clears depends on SOR */
        rw_hs_iterate(s, p->iterations);
        rw_hs_state_get(s, NULL, NULL, f->u, f->v);
        finish(f, S0, S1, p, 1);
        if (sx || sy)
            add_shift(f, sx, sy);
        return RW_OK;
    }
    int top = levels - 1;
    if (p->warm && f->have_prev)
        prev_to_level(f, top);
    else {
        size_t nt = (size_t)f->lw[top] * f->lh[top];
        memset(f->u0, 0, nt * sizeof *f->u0);
        memset(f->v0, 0, nt * sizeof *f->v0);
    }
    for (int l = top; l >= 0; l--) {
        if (l < top)
            to_finer(f, l + 1);
        const uint16_t *S0 = f->S[slot0 * f->nlev + l], *S1 = f->S[slot1 * f->nlev + l];
        for (int k = 0; k < p->warps; k++) {
            rc = warp_step(f, S0, S1, l, p);
            if (rc != RW_OK)
                return rc;
        }
    }
    memcpy(f->u, f->u0, n * sizeof *f->u);
    memcpy(f->v, f->v0, n * sizeof *f->v);
    finish(f, f->S[slot0 * f->nlev], f->S[slot1 * f->nlev], p, 0);
    return RW_OK;
}

int rw_flow_pair(rw_flow *f, const uint8_t *f0, const uint8_t *f1, const rw_flow_params *p)
{
    int rc = rw_flow_params_check(p, NULL, 0);
    if (rc != RW_OK)
        return rc;
    rc = rw_flow_prepare(f, 0, f0, p->levels, p->presmooth);
    if (rc == RW_OK)
        rc = rw_flow_prepare(f, 1, f1, p->levels, p->presmooth);
    if (rc == RW_OK)
        rc = rw_flow_compute(f, 0, 1, p);
    return rc;
}
