/* rw_hs_coef_neon.c - the hand-written AArch64 NEON kernel of the
 * Horn-Schunck data term's coefficient rows (rw_hs_coef.c's coef_pixel,
 * the definition: the same bits), 8 pixels at a time in one pass over a
 * row, as two vectors of 4 int32 lanes: clz by clz, the variable shifts by
 * ushl (a negative count shifts right), the 64-bit products of the
 * reciprocal and the gains by umull, their high words by uzp2. The tail
 * past the last full block is the plain C (rw_hs_coef_px). And gradient
 * constancy's rows (gc_px_range and tensor_px, rw_hs_coef.c), 8 pixels a
 * block in int64 lanes, two to a vector, by the AVX2 kernel's steps
 * (rw_hs_coef_avx2.c): 32 x 32 -> 64-bit products (smull / umull) where
 * both factors fit 32 bits, a 35 x 24-bit one from two of them, the
 * leading bit of an int64 from clz of its two halves, both branches of
 * ratio_of computed and selected; the reciprocals by rw_fixed_neon.h's
 * rw_recip_q30_neon. rw_hs_kernels_of (rw_hs.c) chooses them; the windowed
 * tensor's rows are the plain C in the NEON set. */
#include "rw_hs_internal.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

#include "rw_fixed_neon.h"


/* (a * y + r) >> 47 per uint32 lane (64-bit products, result < 2^17). */
static inline uint32x4_t gain_q15(uint32x4_t a, uint32x4_t y, uint64x2_t r)
{
    uint64x2_t lo = vaddq_u64(vmull_u32(vget_low_u32(a), vget_low_u32(y)), r);
    uint64x2_t hi = vaddq_u64(vmull_high_u32(a, y), r);
    return vshrq_n_u32(vuzp2q_u32(vreinterpretq_u32_u64(lo), vreinterpretq_u32_u64(hi)), 15);
}

static inline int32x4_t neg_if(int32x4_t x, uint32x4_t m) /* m ? -x : x */
{
    return vbslq_s32(m, vnegq_s32(x), x);
}

static inline int32x4_t du16_lo(uint16x8_t a, uint16x8_t b) /* a - b, lanes 0-3 */
{
    return vreinterpretq_s32_u32(vsubl_u16(vget_low_u16(a), vget_low_u16(b)));
}

static inline int32x4_t du16_hi(uint16x8_t a, uint16x8_t b) /* a - b, lanes 4-7 */
{
    return vreinterpretq_s32_u32(vsubl_high_u16(a, b));
}

/* The coefficients of 4 pixels from Ix, Iy, P (after the scaling shift),
 * their pull (lu, lv; base: a base flow) and alpha^2: coef_pixel's steps.
 * o: Gxx - 32768, Gxy, Gyy - 32768, Ku, Kv. */
static inline void coef4(int32x4_t ix, int32x4_t iy, int32x4_t p, int32x4_t lu, int32x4_t lv,
                         uint32x4_t a2, int base, int32x4_t o[5])
{
    const int32x4_t z = vdupq_n_s32(0), one = vdupq_n_s32(1);
    uint32x4_t ixx = vreinterpretq_u32_s32(vmulq_s32(ix, ix));
    uint32x4_t iyy = vreinterpretq_u32_s32(vmulq_s32(iy, iy));
    int32x4_t ixy = vmulq_s32(ix, iy);
    uint32x4_t d = vaddq_u32(a2, vaddq_u32(ixx, iyy));
    int32x4_t n = vreinterpretq_s32_u32(vclzq_u32(d));
    uint32x4_t y = rw_recip_q30_neon(vshlq_u32(d, n));
    const uint64x2_t up47 = vdupq_n_u64(((uint64_t)1 << 47) - 1), r0 = vdupq_n_u64(0);
    const uint32x4_t g32767 = vdupq_n_u32(32767);
    uint32x4_t gxx = vminq_u32(gain_q15(vshlq_u32(ixx, n), y, up47), g32767);
    uint32x4_t gyy = vminq_u32(gain_q15(vshlq_u32(iyy, n), y, up47), g32767);
    int32x4_t gxy =
        vreinterpretq_s32_u32(gain_q15(vshlq_u32(vreinterpretq_u32_s32(vabsq_s32(ixy)), n), y, r0));
    gxy = neg_if(gxy, vcltzq_s32(ixy));
    /* Cx, Cy (see coef_pixel) */
    int32x4_t e = vsubq_s32(vshrq_n_s32(vaddq_s32(n, one), 1), vdupq_n_s32(3));
    int32x4_t epos = vmaxq_s32(e, z), eneg = vmaxq_s32(vnegq_s32(e), z);
    uint32x4_t lim = vshlq_u32(vdupq_n_u32(RW_HS_K_MAX), vnegq_s32(epos));
    /* 1 << (eneg - 1), 0 for eneg = 0 (a shift by -1: right) */
    uint32x4_t rnd = vshlq_u32(vdupq_n_u32(1), vsubq_s32(eneg, one));
    int32x4_t nh = vshrq_n_s32(n, 1);
    uint32x4_t ap = vreinterpretq_u32_s32(vabsq_s32(p));
    uint32x4_t qx = vmulq_u32(vshlq_u32(vreinterpretq_u32_s32(vabsq_s32(ix)), nh), ap);
    uint32x4_t qy = vmulq_u32(vshlq_u32(vreinterpretq_u32_s32(vabsq_s32(iy)), nh), ap);
    int32x4_t nneg = vnegq_s32(eneg);
    uint32x4_t hx = vshlq_u32(vaddq_u32(rw_mulhi_u32_neon(qx, y), rnd), nneg);
    uint32x4_t hy = vshlq_u32(vaddq_u32(rw_mulhi_u32_neon(qy, y), rnd), nneg);
    int32x4_t cx = vreinterpretq_s32_u32(vshlq_u32(vminq_u32(hx, lim), epos));
    int32x4_t cy = vreinterpretq_s32_u32(vshlq_u32(vminq_u32(hy, lim), epos));
    cx = neg_if(cx, vcltzq_s32(veorq_s32(ix, p))); /* (ix < 0) != (p < 0) */
    cy = neg_if(cy, vcltzq_s32(veorq_s32(iy, p)));
    int32x4_t ku, kv;
    if (base) {
        const int32x4_t kmax = vdupq_n_s32(RW_HS_K_MAX), kmin = vdupq_n_s32(-RW_HS_K_MAX);
        ku = vminq_s32(vmaxq_s32(vsubq_s32(vshlq_n_s32(lu, 15), cx), kmin), kmax);
        kv = vminq_s32(vmaxq_s32(vsubq_s32(vshlq_n_s32(lv, 15), cy), kmin), kmax);
    } else {
        ku = vnegq_s32(cx);
        kv = vnegq_s32(cy);
    }
    const int32x4_t c32768 = vdupq_n_s32(32768);
    o[0] = vsubq_s32(vreinterpretq_s32_u32(gxx), c32768);
    o[1] = gxy;
    o[2] = vsubq_s32(vreinterpretq_s32_u32(gyy), c32768);
    o[3] = ku;
    o[4] = kv;
}

/* P = It + (Ix Lu + Iy Lv + 2048) >> 12, saturated, where Lu or Lv != 0
 * (32-bit products and sums, as the AVX2 kernel forms them). */
static inline int32x4_t linearise(int32x4_t p, int32x4_t ix, int32x4_t iy, int32x4_t lu,
                                  int32x4_t lv)
{
    int32x4_t q = vmlaq_s32(vmulq_s32(ix, lu), iy, lv);
    q = vshrq_n_s32(vaddq_s32(q, vdupq_n_s32(2048)), 12);
    int32x4_t pl = vminq_s32(vmaxq_s32(vaddq_s32(p, q), vdupq_n_s32(-65535)), vdupq_n_s32(65535));
    return vbslq_s32(vceqzq_s32(vorrq_s32(lu, lv)), p, pl);
}

void rw_hs_coef_row_neon(const coef_rows *r, int w, int bw, const coef_consts *c, rw_hs_blk *blk,
                         int32_t *t)
{
    (void)t; /* the AVX2 kernel's scratch: one pass here */
    int nb = w / 8, base = r->lu != NULL;
    const int32x4_t nsh = vdupq_n_s32(-c->sh); /* rshr_sh: a rounding shift right by sh */
    const int32x4_t z = vdupq_n_s32(0);
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        uint16x8_t s0l = vld1q_u16(r->s0m + x - 1), s0r = vld1q_u16(r->s0m + x + 1);
        uint16x8_t s1l = vld1q_u16(r->s1m + x - 1), s1r = vld1q_u16(r->s1m + x + 1);
        uint16x8_t s0u = vld1q_u16(r->s0u + x), s0d = vld1q_u16(r->s0d + x);
        uint16x8_t s1u = vld1q_u16(r->s1u + x), s1d = vld1q_u16(r->s1d + x);
        uint16x8_t s0c = vld1q_u16(r->s0m + x), s1c = vld1q_u16(r->s1m + x);
        int32x4_t ix[2], iy[2], p[2], lu[2] = {z, z}, lv[2] = {z, z};
        ix[0] = vaddq_s32(du16_lo(s0r, s0l), du16_lo(s1r, s1l));
        ix[1] = vaddq_s32(du16_hi(s0r, s0l), du16_hi(s1r, s1l));
        iy[0] = vaddq_s32(du16_lo(s0d, s0u), du16_lo(s1d, s1u));
        iy[1] = vaddq_s32(du16_hi(s0d, s0u), du16_hi(s1d, s1u));
        p[0] = du16_lo(s1c, s0c);
        p[1] = du16_hi(s1c, s0c);
        if (base) {
            int16x8_t l16 = vld1q_s16(r->lu + x), v16 = vld1q_s16(r->lv + x);
            lu[0] = vmovl_s16(vget_low_s16(l16));
            lu[1] = vmovl_high_s16(l16);
            lv[0] = vmovl_s16(vget_low_s16(v16));
            lv[1] = vmovl_high_s16(v16);
        }
        int32x4_t res[2][5];
        for (int k = 0; k < 2; k++) {
            ix[k] = vrshrq_n_s32(ix[k], 2); /* (ix + 2) >> 2 */
            iy[k] = vrshrq_n_s32(iy[k], 2);
            if (base)
                p[k] = linearise(p[k], ix[k], iy[k], lu[k], lv[k]);
            uint32x4_t a2 = r->a2 ? vld1q_u32(r->a2 + x + 4 * k) : vdupq_n_u32(c->a2);
            coef4(vrshlq_s32(ix[k], nsh), vrshlq_s32(iy[k], nsh), vrshlq_s32(p[k], nsh), lu[k],
                  lv[k], a2, base, res[k]);
        }
        rw_hs_blk *o = &blk[b];
        int16x8_t gxx = vmovn_high_s32(vmovn_s32(res[0][0]), res[1][0]);
        int16x8_t gxy = vmovn_high_s32(vmovn_s32(res[0][1]), res[1][1]);
        int16x8_t gyy = vmovn_high_s32(vmovn_s32(res[0][2]), res[1][2]);
        int16x8x2_t cu = {{gxx, gxy}}, cv = {{gxy, gyy}};
        vst2q_s16(o->cu, cu);
        vst2q_s16(o->cv, cv);
        vst1q_s32(o->ku, res[0][3]);
        vst1q_s32(o->ku + 4, res[1][3]);
        vst1q_s32(o->kv, res[0][4]);
        vst1q_s32(o->kv + 4, res[1][4]);
    }
    rw_hs_coef_px(r, nb * 8, w, bw, c, blk);
}
/* ---- gradient constancy: 8 pixels a block, int64 lanes ---- */

typedef int64x2_t v64;

static inline v64 k64(int64_t x)
{
    return vdupq_n_s64(x);
}

static inline v64 rnd_shr_v(v64 x, int sh) /* rnd_shr: (x + 2^(sh-1)) >> sh, arithmetic */
{
    return vshlq_s64(vaddq_s64(x, k64((int64_t)1 << (sh - 1))), k64(-sh));
}

static inline v64 neg_if64(v64 x, uint64x2_t m) /* m ? -x : x */
{
    return vbslq_s64(m, vnegq_s64(x), x);
}

static inline v64 min64(v64 a, v64 b)
{
    return vbslq_s64(vcgtq_s64(a, b), b, a);
}

static inline v64 max64(v64 a, v64 b)
{
    return vbslq_s64(vcgtq_s64(b, a), b, a);
}

static inline v64 shl64(v64 x, v64 n) /* logical shift of the bits by n (< 0: right) */
{
    return vreinterpretq_s64_u64(vshlq_u64(vreinterpretq_u64_s64(x), n));
}

/* floor(log2 x) of 0 < x < 2^63: 63 - clz, clz from the halves' */
static inline v64 lg64(v64 x)
{
    uint64x2_t c = vreinterpretq_u64_u32(vclzq_u32(vreinterpretq_u32_s64(x)));
    uint64x2_t hi = vshrq_n_u64(c, 32), lo = vandq_u64(c, vdupq_n_u64(0xFFFFFFFFu));
    uint64x2_t z = vbslq_u64(vceqq_u64(hi, vdupq_n_u64(32)), vaddq_u64(hi, lo), hi);
    return vsubq_s64(k64(63), vreinterpretq_s64_u64(z));
}

static inline v64 mul_s32(v64 a, v64 b) /* the low 32 bits of each, signed, multiplied */
{
    return vmull_s32(vmovn_s64(a), vmovn_s64(b));
}

static inline v64 mul_u32(v64 a, v64 b) /* the low 32 bits of each, unsigned, multiplied */
{
    return vreinterpretq_s64_u64(
        vmull_u32(vmovn_u64(vreinterpretq_u64_s64(a)), vmovn_u64(vreinterpretq_u64_s64(b))));
}

/* a * b for a signed int64 |a| < 2^62 / b and 0 <= b < 2^31 */
static inline v64 mul64x32(v64 a, v64 b)
{
    v64 lo = mul_u32(a, b);
    v64 hi = vmull_s32(vshrn_n_s64(a, 32), vmovn_s64(b));
    return vaddq_s64(lo, vshlq_n_s64(hi, 32));
}

/* mant32: the 32-bit mantissa of x > 0 and its exponent e */
static inline v64 mant32_v(v64 x, v64 *e)
{
    *e = lg64(x);
    return vreinterpretq_s64_u64(
        vshrq_n_u64(vreinterpretq_u64_s64(shl64(x, vsubq_s64(k64(63), *e))), 32));
}

/* ratio_prep: y (~ 2^62 / mantissa) and the exponent ed */
static inline void ratio_prep_v(v64 d, v64 *y, v64 *ed)
{
    v64 md = mant32_v(d, ed);
    uint32x2_t m32 = vmovn_u64(vreinterpretq_u64_s64(md));
    v64 r =
        vreinterpretq_s64_u64(vmovl_u32(vget_low_u32(rw_recip_q30_neon(vcombine_u32(m32, m32)))));
    v64 e1 =
        vsubq_s64(k64((int64_t)1 << 31),
                  vreinterpretq_s64_u64(vshrq_n_u64(vreinterpretq_u64_s64(mul_u32(md, r)), 32)));
    *y = vreinterpretq_s64_u64(vshrq_n_u64(vreinterpretq_u64_s64(mul_u32(r, e1)), 30));
}

/* ratio_of, mode 0 (rounded down): n 2^q / d, n >= 0, saturated to lim */
static inline v64 ratio_of_v(v64 y, v64 ed, v64 n, int q, int64_t lim)
{
    const v64 z = k64(0), vl = k64(lim);
    uint64x2_t zero = vceqq_s64(n, z);
    v64 nn = vorrq_s64(n, vandq_s64(vreinterpretq_s64_u64(zero), k64(1))); /* lg of 1, unused */
    v64 en;
    v64 mn = mant32_v(nn, &en);
    v64 p = mul_u32(mn, y);
    v64 sh = vsubq_s64(vaddq_s64(en, k64(q - 62)), ed);
    uint64x2_t pos = vcgtq_s64(sh, k64(-1));
    v64 shp = vandq_s64(sh, vreinterpretq_s64_u64(pos));
    v64 shn = vbslq_s64(pos, z, vnegq_s64(sh));
    uint64x2_t over = vorrq_u64(vcgtq_s64(sh, k64(61)), vcgtq_s64(p, shl64(vl, vnegq_s64(shp))));
    v64 up = vbslq_s64(over, vl, shl64(p, shp));
    v64 dn = min64(shl64(p, vnegq_s64(shn)), vl);
    return vbslq_s64(zero, z, vbslq_s64(pos, up, dn));
}

/* tensor_px for 2 pixels: M11, M12, M22 (int16 values) and Ku, Kv */
static inline void tensor2_neon(v64 jxx, v64 jxy, v64 jyy, v64 bx, v64 by, v64 c, v64 lu, v64 lvv,
                                v64 out[5])
{
    const v64 z = k64(0), one = k64(1);
    v64 big = vorrq_s64(vorrq_s64(jxx, jyy), vorrq_s64(vabsq_s64(jxy), c));
    big = vorrq_s64(big, vorrq_s64(vabsq_s64(bx), vabsq_s64(by)));
    v64 sh = max64(vsubq_s64(lg64(big), k64(28)), z);
    v64 two2 = vbslq_s64(vceqq_s64(sh, z), z, k64(2));
    v64 nsh = vnegq_s64(sh);
    jxx = vaddq_s64(shl64(jxx, nsh), two2);
    jyy = vaddq_s64(shl64(jyy, nsh), two2);
    c = shl64(c, nsh);
    jxy = neg_if64(shl64(vabsq_s64(jxy), nsh), vcltzq_s64(jxy));
    bx = neg_if64(shl64(vabsq_s64(bx), nsh), vcltzq_s64(bx));
    by = neg_if64(shl64(vabsq_s64(by), nsh), vcltzq_s64(by));
    c = max64(c, one);
    v64 jxc = vaddq_s64(jxx, c), jyc = vaddq_s64(jyy, c);
    v64 det = max64(vsubq_s64(mul_u32(jxc, jyc), mul_s32(jxy, jxy)), one);
    v64 y, ed;
    ratio_prep_v(det, &y, &ed);
    v64 axy = vabsq_s64(jxy);
    const int64_t l30 = (int64_t)1 << 30;
    v64 a11 = ratio_of_v(y, ed, mul_u32(c, jyc), 30, l30);
    v64 a22 = ratio_of_v(y, ed, mul_u32(c, jxc), 30, l30);
    v64 a12 = ratio_of_v(y, ed, mul_u32(c, axy), 30, l30);
    v64 m11 = min64(vsubq_s64(k64(32768), vshrq_n_s64(a11, 15)), k64(32767));
    v64 m22 = min64(vsubq_s64(k64(32768), vshrq_n_s64(a22, 15)), k64(32767));
    v64 m12 = min64(vshrq_n_s64(a12, 15), k64(16384));
    m12 = neg_if64(m12, vcltzq_s64(jxy));
    a12 = neg_if64(a12, vcgtzq_s64(jxy));
    v64 klu = vshrq_n_s64(vaddq_s64(mul_s32(a11, lu), mul_s32(a12, lvv)), 15);
    v64 klv = vshrq_n_s64(vaddq_s64(mul_s32(a12, lu), mul_s32(a22, lvv)), 15);
    v64 nu = vsubq_s64(mul_s32(jyc, bx), mul_s32(jxy, by));
    v64 nv = vsubq_s64(mul_s32(jxc, by), mul_s32(jxy, bx));
    v64 ku = neg_if64(ratio_of_v(y, ed, vabsq_s64(nu), 27, RW_HS_K_MAX), vcltzq_s64(nu));
    v64 kv = neg_if64(ratio_of_v(y, ed, vabsq_s64(nv), 27, RW_HS_K_MAX), vcltzq_s64(nv));
    const v64 kmax = k64(RW_HS_K_MAX), kmin = k64(-RW_HS_K_MAX);
    out[0] = m11;
    out[1] = m12;
    out[2] = m22;
    out[3] = min64(max64(vsubq_s64(klu, ku), kmin), kmax);
    out[4] = min64(max64(vsubq_s64(klv, kv), kmin), kmax);
}

static inline int32x4_t ld32(const uint16_t *p) /* 4 uint16 -> int32 */
{
    return vreinterpretq_s32_u32(vmovl_u16(vld1_u16(p)));
}

static inline v64 half64(int32x4_t v, int half) /* int32 lanes 0-1 or 2-3 -> int64 */
{
    return half ? vmovl_high_s32(v) : vmovl_s32(vget_low_s32(v));
}

/* Pixels x .. x + 3 (all with both horizontal neighbours): the 5 outputs
 * of tensor_px of each, as int32 (their low 32 bits). */
static inline void gc4_neon(const rw_hs_solver *s, size_t o, int x, const uint16_t *const *rw,
                            v64 c0, v64 wb, v64 wg, v64 z2, int32x4_t res[5])
{
    const rw_hs_level *lv = &s->lv;
    const uint16_t *a0 = rw[0], *a1 = rw[1], *a2 = rw[2], *b0 = rw[3], *b1 = rw[4], *b2 = rw[5];
    int32x4_t a1l = ld32(a1 + x - 1), a1c = ld32(a1 + x), a1r = ld32(a1 + x + 1);
    int32x4_t b1l = ld32(b1 + x - 1), b1c = ld32(b1 + x), b1r = ld32(b1 + x + 1);
    int32x4_t a0l = ld32(a0 + x - 1), a0c = ld32(a0 + x), a0r = ld32(a0 + x + 1);
    int32x4_t a2l = ld32(a2 + x - 1), a2c = ld32(a2 + x), a2r = ld32(a2 + x + 1);
    int32x4_t b0l = ld32(b0 + x - 1), b0c = ld32(b0 + x), b0r = ld32(b0 + x + 1);
    int32x4_t b2l = ld32(b2 + x - 1), b2c = ld32(b2 + x), b2r = ld32(b2 + x + 1);
    const int32x4_t two = vdupq_n_s32(2);
    int32x4_t dxa = vsubq_s32(a1r, a1l), dxb = vsubq_s32(b1r, b1l);
    int32x4_t dya = vsubq_s32(a2c, a0c), dyb = vsubq_s32(b2c, b0c);
    int32x4_t ix = vshrq_n_s32(vaddq_s32(vaddq_s32(dxa, dxb), two), 2);
    int32x4_t iy = vshrq_n_s32(vaddq_s32(vaddq_s32(dya, dyb), two), 2);
    int32x4_t it = vsubq_s32(b1c, a1c);
    int32x4_t hxx = vshlq_n_s32(vaddq_s32(vsubq_s32(vaddq_s32(a1r, a1l), vshlq_n_s32(a1c, 1)),
                                          vsubq_s32(vaddq_s32(b1r, b1l), vshlq_n_s32(b1c, 1))),
                                2);
    int32x4_t hyy = vshlq_n_s32(vaddq_s32(vsubq_s32(vaddq_s32(a2c, a0c), vshlq_n_s32(a1c, 1)),
                                          vsubq_s32(vaddq_s32(b2c, b0c), vshlq_n_s32(b1c, 1))),
                                2);
    int32x4_t hxy = vaddq_s32(vaddq_s32(vsubq_s32(a2r, a2l), vsubq_s32(a0l, a0r)),
                              vaddq_s32(vsubq_s32(b2r, b2l), vsubq_s32(b0l, b0r)));
    int32x4_t xt = vshlq_n_s32(vsubq_s32(dxb, dxa), 2);
    int32x4_t yt = vshlq_n_s32(vsubq_s32(dyb, dya), 2);
    /* |ix|, |iy| < 2^15, |it| < 2^16: the products fit int32 */
    int32x4_t pv[5] = {vmulq_s32(ix, ix), vmulq_s32(ix, iy), vmulq_s32(iy, iy), vmulq_s32(ix, it),
                       vmulq_s32(iy, it)};
    int32x4_t fw = lv->fw ? ld32(lv->fw + o + x) : vdupq_n_s32(0);
    int32x4_t lu = lv->lu ? vmovl_s16(vld1_s16(lv->lu + o + x)) : vdupq_n_s32(0);
    int32x4_t lvv = lv->lu ? vmovl_s16(vld1_s16(lv->lv + o + x)) : vdupq_n_s32(0);
    v64 out[2][5];
    for (int half = 0; half < 2; half++) {
        v64 Hxx = half64(hxx, half), Hyy = half64(hyy, half), Hxy = half64(hxy, half);
        v64 Xt = half64(xt, half), Yt = half64(yt, half);
        v64 den = vaddq_s64(vaddq_s64(mul_s32(Hxx, Hxx), vshlq_n_s64(mul_s32(Hxy, Hxy), 1)),
                            vaddq_s64(mul_s32(Hyy, Hyy), z2));
        v64 ry, red;
        ratio_prep_v(den, &ry, &red);
        v64 nz = ratio_of_v(ry, red, z2, 16, 65536);
        v64 wn = vreinterpretq_s64_u64(vshrq_n_u64(vreinterpretq_u64_s64(mul_u32(nz, wg)), 12));
        v64 t[5] = {vaddq_s64(mul_s32(Hxx, Hxx), mul_s32(Hxy, Hxy)),
                    vaddq_s64(mul_s32(Hxx, Hxy), mul_s32(Hxy, Hyy)),
                    vaddq_s64(mul_s32(Hxy, Hxy), mul_s32(Hyy, Hyy)),
                    vaddq_s64(mul_s32(Hxx, Xt), mul_s32(Hxy, Yt)),
                    vaddq_s64(mul_s32(Hxy, Xt), mul_s32(Hyy, Yt))};
        v64 j[5];
        for (int k = 0; k < 5; k++)
            j[k] = vaddq_s64(rnd_shr_v(mul64x32(rnd_shr_v(t[k], 8), wn), 16),
                             rnd_shr_v(mul_s32(half64(pv[k], half), wb), 14));
        v64 marg = vaddq_s64(k64(2), vreinterpretq_s64_u64(vshrq_n_u64(
                                         vreinterpretq_u64_s64(vaddq_s64(wn, k64(65535))), 16)));
        j[0] = vaddq_s64(j[0], marg);
        j[2] = vaddq_s64(j[2], marg);
        v64 c =
            lv->fw
                ? vreinterpretq_s64_u64(vshrq_n_u64(
                      vreinterpretq_u64_s64(vaddq_s64(mul64x32(c0, half64(fw, half)), k64(16384))),
                      15))
                : c0;
        tensor2_neon(j[0], j[1], j[2], j[3], j[4], c, half64(lu, half), half64(lvv, half),
                     out[half]);
    }
    for (int k = 0; k < 5; k++)
        res[k] = vmovn_high_s64(vmovn_s64(out[0][k]), out[1][k]);
}

/* Block b (pixels 8b .. 8b + 7, all with both horizontal neighbours). */
static void gc_block_neon(const rw_hs_solver *s, int y, rw_hs_blk *blk, int b,
                          const uint16_t *const *rw, v64 c0, v64 wb, v64 wg, v64 z2)
{
    size_t o = (size_t)y * s->w;
    int32x4_t r[2][5];
    gc4_neon(s, o, 8 * b, rw, c0, wb, wg, z2, r[0]);
    gc4_neon(s, o, 8 * b + 4, rw, c0, wb, wg, z2, r[1]);
    const int32x4_t c32768 = vdupq_n_s32(32768);
    int16x8_t m11 =
        vmovn_high_s32(vmovn_s32(vsubq_s32(r[0][0], c32768)), vsubq_s32(r[1][0], c32768));
    int16x8_t m12 = vmovn_high_s32(vmovn_s32(r[0][1]), r[1][1]);
    int16x8_t m22 =
        vmovn_high_s32(vmovn_s32(vsubq_s32(r[0][2], c32768)), vsubq_s32(r[1][2], c32768));
    rw_hs_blk *ob = &blk[b];
    int16x8x2_t cu = {{m11, m12}}, cv = {{m12, m22}};
    vst2q_s16(ob->cu, cu);
    vst2q_s16(ob->cv, cv);
    vst1q_s32(ob->ku, r[0][3]);
    vst1q_s32(ob->ku + 4, r[1][3]);
    vst1q_s32(ob->kv, r[0][4]);
    vst1q_s32(ob->kv + 4, r[1][4]);
}

void rw_hs_gc_row_neon(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w, h = s->h;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *rw[6] = {lv->s0 + (size_t)yu * w, lv->s0 + (size_t)y * w,
                             lv->s0 + (size_t)yd * w, lv->s1 + (size_t)yu * w,
                             lv->s1 + (size_t)y * w,  lv->s1 + (size_t)yd * w};
    const v64 c0 = k64(((int64_t)s->a2 << (2 * s->sh)) >> 2);
    const v64 wb = k64(s->gc_wb), wg = k64(s->gc_wg), z2 = k64(s->gc_z2);
    /* blocks 1 .. whose 8 pixels all have x + 1 < w: the vector kernel;
     * block 0 (x = 0 clamps) and the rest: the plain C (rw_hs_gc_px) */
    int b1 = (w - 1) / 8;
    if (b1 < 1)
        b1 = 1;
    rw_hs_gc_px(s, y, blk, 0, 8 < w ? 8 : w);
    for (int b = 1; b < b1; b++)
        gc_block_neon(s, y, blk, b, rw, c0, wb, wg, z2);
    if (8 * b1 < w)
        rw_hs_gc_px(s, y, blk, 8 * b1, w);
    for (int x = w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}
#endif
