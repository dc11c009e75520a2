/* rw_hs_coef.c - the coefficient rows of a Horn-Schunck level (rw_hs.h):
 * the rank-1 Horn-Schunck data term, the windowed structure tensor of
 * HOR-LK and gradient constancy, each row of 8-pixel blocks in the order
 * the iteration kernels read them. Plain C (the definition); the AVX2
 * kernels are in rw_hs_coef_avx2.c, chosen by rw_hs_kernels_of (rw_hs.c). */
#include "rw_hs_internal.h"

#include <string.h>

#include "rw_fixed.h"
#include "rw_simd.h" /* RW_SIMD_X86, RW_AVX2_FN */

/* ---- coefficients ------------------------------------------------------- */

static inline int clz32(uint32_t x) /* x > 0 */
{
#if defined(__GNUC__) || defined(__clang__)
    return __builtin_clz(x);
#else
    int n = 0;
    while (!(x & 0x80000000u)) {
        x <<= 1;
        n++;
    }
    return n;
#endif
}

static inline uint32_t mulhi32(uint32_t a, uint32_t b)
{
    return (uint32_t)(((uint64_t)a * b) >> 32);
}

static inline int32_t rshr_sh(int32_t x, int sh)
{
    return sh ? (x + (1 << (sh - 1))) >> sh : x;
}

/* One pixel: derivatives already formed. Writes lane j of block b. */
static inline void coef_pixel(int32_t ix, int32_t iy, int32_t it, int32_t lu, int32_t lv,
                              const coef_consts *c, uint32_t a2, rw_hs_blk *b, int j)
{
    int32_t p = it;
    if (lu | lv)
        p = clamp32(it + ((ix * lu + iy * lv + 2048) >> 12), -65535, 65535);
    ix = rshr_sh(ix, c->sh);
    iy = rshr_sh(iy, c->sh);
    p = rshr_sh(p, c->sh);
    uint32_t ixx = (uint32_t)(ix * ix), iyy = (uint32_t)(iy * iy);
    int32_t ixy = ix * iy;
    uint32_t d = a2 + ixx + iyy; /* a2 <= c->a2: the bounds above hold */
    int n = clz32(d);
    uint64_t y = rw_recip_q30(d << n);
    /* Gxx, Gyy rounded up and |Gxy| down: the rank-1 matrix G = g g^T / D
     * stays positive semidefinite after rounding (Gxx Gyy >= Gxy^2), so the
     * iteration never expands along the edge direction, where G has its
     * zero eigenvalue (rounding to nearest can make it slightly negative,
     * and a flat-gradient region then drifts without bound): the products
     * are exact, Pxx Pyy = Pxy^2, so ceil(Pxx) ceil(Pyy) >= floor(Pxy)^2. */
    const uint64_t up47 = ((uint64_t)1 << 47) - 1;
    uint32_t gxx = (uint32_t)(((uint64_t)(ixx << n) * y + up47) >> 47);
    uint32_t gyy = (uint32_t)(((uint64_t)(iyy << n) * y + up47) >> 47);
    uint32_t axy = (uint32_t)(ixy < 0 ? -ixy : ixy);
    int32_t gxy = (int32_t)(((uint64_t)(axy << n) * y) >> 47);
    if (ixy < 0)
        gxy = -gxy;
    if (gxx > 32767)
        gxx = 32767;
    if (gyy > 32767)
        gyy = 32767;
    /* Cx = round(|Ix P| / D 2^27) saturated to K_MAX, without 64-bit
     * intermediates: |Ix| << (n/2) < 2^16 (Ix^2 <= D), |P| < 2^16, so
     * q = (|Ix| << (n >> 1)) |P| < 2^32, and Cx = (q y >> 32) 2^(ceil(n/2) - 3)
     * (the truncated low word weighs < 2^8 of 2^27 per px). */
    int e = ((n + 1) >> 1) - 3; /* -3 .. 8 */
    int epos = e > 0 ? e : 0, eneg = e < 0 ? -e : 0;
    uint32_t lim = (uint32_t)RW_HS_K_MAX >> epos, rnd = eneg ? 1u << (eneg - 1) : 0;
    uint32_t ap = (uint32_t)(p < 0 ? -p : p);
    uint32_t qx = ((uint32_t)(ix < 0 ? -ix : ix) << (n >> 1)) * ap;
    uint32_t qy = ((uint32_t)(iy < 0 ? -iy : iy) << (n >> 1)) * ap;
    uint32_t hx = (mulhi32(qx, (uint32_t)y) + rnd) >> eneg;
    uint32_t hy = (mulhi32(qy, (uint32_t)y) + rnd) >> eneg;
    int32_t cx = (int32_t)((hx < lim ? hx : lim) << epos);
    int32_t cy = (int32_t)((hy < lim ? hy : lim) << epos);
    int32_t scx = (ix < 0) != (p < 0) ? -cx : cx;
    int32_t scy = (iy < 0) != (p < 0) ? -cy : cy;
    int32_t ku = clamp32(lu * 32768 - scx, -RW_HS_K_MAX, RW_HS_K_MAX);
    int32_t kv = clamp32(lv * 32768 - scy, -RW_HS_K_MAX, RW_HS_K_MAX);
    b->cu[2 * j] = (int16_t)((int32_t)gxx - 32768);
    b->cu[2 * j + 1] = (int16_t)gxy;
    b->cv[2 * j] = (int16_t)gxy;
    b->cv[2 * j + 1] = (int16_t)((int32_t)gyy - 32768);
    b->ku[j] = ku;
    b->kv[j] = kv;
}

/* Pixels [x0, w) of a row, plain C; lanes of the last block past w neutral. */
void rw_hs_coef_px(const coef_rows *r, int x0, int w, int bw, const coef_consts *c, rw_hs_blk *blk)
{
    for (int x = x0; x < w; x++) {
        int32_t ix = r->s0m[x + 1] - r->s0m[x - 1] + r->s1m[x + 1] - r->s1m[x - 1];
        int32_t iy = r->s0d[x] - r->s0u[x] + r->s1d[x] - r->s1u[x];
        ix = (ix + 2) >> 2;
        iy = (iy + 2) >> 2;
        int32_t it = r->s1m[x] - r->s0m[x];
        int32_t lu = 0, lv = 0;
        if (r->lu) {
            lu = r->lu[x];
            lv = r->lv[x];
        }
        coef_pixel(ix, iy, it, lu, lv, c, r->a2 ? r->a2[x] : c->a2, &blk[x >> 3], x & 7);
    }
    for (int x = w; x < bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

void rw_hs_coef_row_c(const coef_rows *r, int w, int bw, const coef_consts *c, rw_hs_blk *blk,
                      int32_t *t)
{
    (void)t; /* the AVX2 kernel's scratch */
    rw_hs_coef_px(r, 0, w, bw, c, blk);
}

/* ---- tensor coefficients (HOR-LK's window, gradient constancy) ---------
 *
 * With a data tensor J (HOR-LK: means over the window; gradient constancy:
 * the pixel's, below) and c = alpha_eff^2, the point solve is
 * (J + cI) du = c (ut + L) - J L - b, so
 *   du' = (I - M) ut + K,  M = (J + cI)^-1 J,  K = A L - (J + cI)^-1 b,
 *   A = I - M = c (J + cI)^-1:  A11 = c (Jyy + c) / det, A22 = c (Jxx + c) / det,
 *   A12 = -c Jxy / det, det = (Jxx + c)(Jyy + c) - Jxy^2.
 * A is rounded down in Q30 and M = I - A stored as the rank-1 case stores G
 * (M11, M22 rounded up, |M12| down, so that M stays positive semidefinite).
 * All per pixel in int64 after a shift that brings every entry below 2^29;
 * the ratios are division-free and share one reciprocal of det (normalised
 * mantissas and rw_recip_q30 with a third Newton step). */

/* One pixel's coefficients from its tensor (J in Q14, b = (Jxt, Jyt) in
 * Q14 grey^2/px), c = alpha_eff^2 in Q14 and the pull (lu, lv) Q12: lane j
 * of block b. */
static RW_ALWAYS_INLINE void tensor_px(int64_t jxx, int64_t jxy, int64_t jyy, int64_t bx,
                                       int64_t by, int64_t c, int64_t lu, int64_t lvv, rw_hs_blk *b,
                                       int j)
{
    /* bring every entry below 2^29 (so that, with the 2 added below, the
     * sums Jxx + c and Jyy + c stay below 2^31: int32 factors) */
    int64_t big =
        jxx | jyy | (jxy < 0 ? -jxy : jxy) | c | (bx < 0 ? -bx : bx) | (by < 0 ? -by : by);
    int sh = big >> 29 ? 64 - rw_clz64((uint64_t)big) - 29 : 0;
    /* the signed entries by their size, so that none grows (a floor of a
     * negative jxy would, and could make det <= 0 with a small c) */
    jxx >>= sh, jyy >>= sh, c >>= sh;
    jxy = jxy < 0 ? -((-jxy) >> sh) : jxy >> sh;
    bx = bx < 0 ? -((-bx) >> sh) : bx >> sh;
    by = by < 0 ? -((-by) >> sh) : by >> sh;
    /* each entry of J lost less than one unit to the shift: 2 more on the
     * diagonal keep J >= 0 (so 0 <= M <= I, which the iteration's bounds
     * need) */
    if (sh > 0)
        jxx += 2, jyy += 2;
    if (c < 1)
        c = 1;
    int64_t det = (jxx + c) * (jyy + c) - jxy * jxy; /* > 0: J >= 0, c > 0 */
    if (det < 1)
        det = 1; /* never, with J >= 0 (the callers' margins); a guard */
    /* A = c (J + cI)^-1 in Q30 (rounded down; A <= I as J >= 0) and
     * M = I - A from it: M11, M22 rounded up, |M12| down, as stored */
    rw_ratio_den rd;
    rw_ratio_prep((uint64_t)det, &rd);
    int64_t axy = jxy < 0 ? -jxy : jxy;
    int64_t a11 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * (jyy + c)), 30, (uint64_t)1 << 30, 0);
    int64_t a22 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * (jxx + c)), 30, (uint64_t)1 << 30, 0);
    int64_t a12 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * axy), 30, (uint64_t)1 << 30, 0);
    int64_t m11 = 32768 - (a11 >> 15), m22 = 32768 - (a22 >> 15), m12 = a12 >> 15;
    m11 = m11 > 32767 ? 32767 : m11;
    m22 = m22 > 32767 ? 32767 : m22;
    m12 = m12 > 16384 ? 16384 : m12;
    if (jxy < 0)
        m12 = -m12;
    if (jxy > 0)
        a12 = -a12;
    int64_t klu = (a11 * lu + a12 * lvv) >> 15, klv = (a12 * lu + a22 * lvv) >> 15;
    /* (J + cI)^-1 b in Q27 (b is in the units of J: px after the ratio) */
    int64_t nu = (jyy + c) * bx - jxy * by, nv = (jxx + c) * by - jxy * bx;
    int64_t ku =
        (int64_t)rw_ratio_of(&rd, (uint64_t)(nu < 0 ? -nu : nu), 27, (uint64_t)RW_HS_K_MAX, 0);
    int64_t kv =
        (int64_t)rw_ratio_of(&rd, (uint64_t)(nv < 0 ? -nv : nv), 27, (uint64_t)RW_HS_K_MAX, 0);
    if (nu < 0)
        ku = -ku;
    if (nv < 0)
        kv = -kv;
    ku = klu - ku;
    kv = klv - kv;
    b->cu[2 * j] = (int16_t)((int32_t)m11 - 32768);
    b->cu[2 * j + 1] = (int16_t)m12;
    b->cv[2 * j] = (int16_t)m12;
    b->cv[2 * j + 1] = (int16_t)((int32_t)m22 - 32768);
    b->ku[j] = (int32_t)(ku > RW_HS_K_MAX ? RW_HS_K_MAX : (ku < -RW_HS_K_MAX ? -RW_HS_K_MAX : ku));
    b->kv[j] = (int32_t)(kv > RW_HS_K_MAX ? RW_HS_K_MAX : (kv < -RW_HS_K_MAX ? -RW_HS_K_MAX : kv));
}

static RW_ALWAYS_INLINE void tensor_row_body(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w;
    size_t o = (size_t)y * w;
    /* c in Q14: alpha_eff^2 2^14 (s->a2 is Q16 after the shift sh) */
    const int64_t c0 = ((int64_t)s->a2 << (2 * s->sh)) >> 2;
    for (int x = 0; x < w; x++) {
        int64_t lu = lv->lu ? lv->lu[o + x] : 0, lvv = lv->lu ? lv->lv[o + x] : 0;
        tensor_px(lv->jxx[o + x], lv->jxy[o + x], lv->jyy[o + x], lv->jxt[o + x], lv->jyt[o + x],
                  c0, lu, lvv, &blk[x >> 3], x & 7);
    }
    for (int x = w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

/* ---- gradient constancy (rw_hs_level.grad) ------------------------------
 *
 * The data term of pixel (x, y), both frames' derivatives averaged as the
 * Horn-Schunck one averages them (the Hessian H and the gradient's temporal
 * difference (Ixt, Iyt) from central differences, frames clamped):
 *   bright (g . d + It)^2 + grad n |H d + (Ixt, Iyt)|^2,
 *   n = zeta^2 / (Ixx^2 + 2 Ixy^2 + Iyy^2 + zeta^2)
 * (d the increment, g = (Ix, Iy)), i.e. the tensor
 *   J = bright g g^T + grad n H^T H,  b = bright It g + grad n H^T (Ixt, Iyt),
 * solved per pixel as the windowed tensor is (tensor_px). Formats: Ix, Iy,
 * It as the Horn-Schunck kernel forms them (Q8: grey/px, grey); the Hessian
 * and (Ixt, Iyt) exact in Q11 (2^11 per grey/px^2, |.| < 2^21), their
 * products exact in int64 (< 2^43) and rounded to Q14; n in Q16 (ratio64);
 * bright, grad in Q12 (s->gc_wb, s->gc_wg). Rounding each entry of J to
 * nearest leaves it off by at most e = wn / 2^17 + 1 units of Q14 (the
 * product's rounding to Q14 times wn = n grad in Q16, the two roundings
 * after it), so it can be indefinite by up to 2e: 2 + ceil(wn / 2^16) is
 * added to both diagonal entries (at most 102 units, 0.006 (grey/px)^2,
 * far below any real texture; a constant 2 is too little with small
 * alpha and strong gradient weights: det <= 0).
 * M = (J + cI)^-1 J then has 0 <= M <= I, for which |1 - M11| + |M12| is at
 * most 1.21: within the 1.25 the first-order kernels' bounds assume (the
 * rank-1 G's maximum), so Jacobi and SOR run on it unchanged. */
static RW_ALWAYS_INLINE int64_t rnd_shr(int64_t x, int sh)
{
    return (x + ((int64_t)1 << (sh - 1))) >> sh;
}

/* Pixels [x0, x1) of row y (the callers fill the lanes past w). */
static RW_ALWAYS_INLINE void gc_px_range(const rw_hs_solver *s, int y, rw_hs_blk *blk, int x0,
                                         int x1)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w, h = s->h;
    size_t o = (size_t)y * w;
    const int64_t c0 = ((int64_t)s->a2 << (2 * s->sh)) >> 2;
    const int64_t wb = s->gc_wb, wg = s->gc_wg, z2 = s->gc_z2;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *a0 = lv->s0 + (size_t)yu * w, *a1 = lv->s0 + o, *a2 = lv->s0 + (size_t)yd * w;
    const uint16_t *b0 = lv->s1 + (size_t)yu * w, *b1 = lv->s1 + o, *b2 = lv->s1 + (size_t)yd * w;
    for (int x = x0; x < x1; x++) {
        int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
        int32_t dxa = a1[xr] - a1[xl], dxb = b1[xr] - b1[xl];
        int32_t dya = a2[x] - a0[x], dyb = b2[x] - b0[x];
        int64_t ix = (dxa + dxb + 2) >> 2, iy = (dya + dyb + 2) >> 2, it = b1[x] - a1[x];
        int64_t hxx = 4 * ((int64_t)a1[xr] - 2 * a1[x] + a1[xl] + b1[xr] - 2 * b1[x] + b1[xl]);
        int64_t hyy = 4 * ((int64_t)a2[x] - 2 * a1[x] + a0[x] + b2[x] - 2 * b1[x] + b0[x]);
        int64_t hxy =
            (int64_t)a2[xr] - a2[xl] - a0[xr] + a0[xl] + b2[xr] - b2[xl] - b0[xr] + b0[xl];
        int64_t xt = 4 * (int64_t)(dxb - dxa), yt = 4 * (int64_t)(dyb - dya);
        /* n grad in Q16 (n <= 1, grad <= 100: < 2^23) */
        uint64_t nz = rw_ratio64(
            (uint64_t)z2, (uint64_t)(hxx * hxx + 2 * hxy * hxy + hyy * hyy + z2), 16, 65536, 0);
        int64_t wn = (int64_t)(nz * (uint64_t)wg) >> 12;
        /* Q22 products -> Q14 (< 2^35), times wn (Q16) -> Q14 */
        /* each entry off by at most e = wn / 2^17 + 1 units (its two
         * roundings and the brightness one): J + 2e I >= 0 */
        int64_t marg = 2 + ((wn + 65535) >> 16);
        int64_t jxx =
            rnd_shr(rnd_shr(hxx * hxx + hxy * hxy, 8) * wn, 16) + rnd_shr(ix * ix * wb, 14) + marg;
        int64_t jxy =
            rnd_shr(rnd_shr(hxx * hxy + hxy * hyy, 8) * wn, 16) + rnd_shr(ix * iy * wb, 14);
        int64_t jyy =
            rnd_shr(rnd_shr(hxy * hxy + hyy * hyy, 8) * wn, 16) + rnd_shr(iy * iy * wb, 14) + marg;
        int64_t bx = rnd_shr(rnd_shr(hxx * xt + hxy * yt, 8) * wn, 16) + rnd_shr(ix * it * wb, 14);
        int64_t by = rnd_shr(rnd_shr(hxy * xt + hyy * yt, 8) * wn, 16) + rnd_shr(iy * it * wb, 14);
        int64_t c = lv->fw ? (c0 * lv->fw[o + x] + 16384) >> 15 : c0;
        int64_t lu = lv->lu ? lv->lu[o + x] : 0, lvv = lv->lu ? lv->lv[o + x] : 0;
        tensor_px(jxx, jxy, jyy, bx, by, c, lu, lvv, &blk[x >> 3], x & 7);
    }
}

void rw_hs_gc_px(const rw_hs_solver *s, int y, rw_hs_blk *blk, int x0, int x1)
{
    gc_px_range(s, y, blk, x0, x1);
}

void rw_hs_gc_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    gc_px_range(s, y, blk, 0, s->w);
    for (int x = s->w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

/* The windowed tensor's rows: plain C, and the same compiled for AVX2. */
void rw_hs_tensor_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    tensor_row_body(s, y, blk);
}

#if RW_SIMD_X86
RW_AVX2_FN void rw_hs_tensor_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    tensor_row_body(s, y, blk);
}
#endif

void rw_hs_coef_row(rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    rw_hs_coef_row_with(s, y, blk, s->rows, s->t32, s->a2row);
}

void rw_hs_coef_row_with(const rw_hs_solver *s, int y, rw_hs_blk *blk, int32_t *rows, int32_t *t32,
                         uint32_t *a2row)
{
    const rw_hs_level *lv = &s->lv;
    const rw_hs_kernels *k = rw_hs_kernels_of(s->simd);
    if (s->gc) {
        k->gc_row(s, y, blk);
        return;
    }
    if (lv->jxx) {
        k->tensor_row(s, y, blk);
        return;
    }
    coef_consts c = {s->a2, s->sh};
    int w = s->w, h = s->h, bw = s->bw;
    int pw = bw * 8 + 2 * RW_HS_PAD; /* padded row length */
    uint16_t *p0 = (uint16_t *)rows + RW_HS_PAD;
    uint16_t *p1 = p0 + 2 * pw;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    coef_rows r;
    r.s0u = lv->s0 + (size_t)yu * w;
    r.s0d = lv->s0 + (size_t)yd * w;
    r.s1u = lv->s1 + (size_t)yu * w;
    r.s1d = lv->s1 + (size_t)yd * w;
    memcpy(p0, lv->s0 + (size_t)y * w, (size_t)w * sizeof *p0);
    memcpy(p1, lv->s1 + (size_t)y * w, (size_t)w * sizeof *p1);
    p0[-1] = p0[0];
    p0[w] = p0[w - 1];
    p1[-1] = p1[0];
    p1[w] = p1[w - 1];
    r.s0m = p0;
    r.s1m = p1;
    r.lu = lv->lu ? lv->lu + (size_t)y * w : NULL;
    r.lv = lv->lu ? lv->lv + (size_t)y * w : NULL;
    r.a2 = NULL;
    if (lv->fw) {
        /* alpha^2 W/4 (Q16 after the shift, times Q15, rounded): <= a2 */
        const uint16_t *fw = lv->fw + (size_t)y * w;
        for (int x = 0; x < w; x++)
            a2row[x] = (uint32_t)(((uint64_t)s->a2 * fw[x] + 16384) >> 15);
        r.a2 = a2row;
    }
    k->coef_row(&r, w, bw, &c, blk, t32);
}
