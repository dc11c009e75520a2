/* rw_flow_pyr_neon.c - the hand-written AArch64 NEON kernels of
 * rw_flow_pyr.c's residual and bicubic warp (rw_flow_neon.h; residual_body's
 * and warp_px's plain C is the definition: the same bits), 8 pixels a block
 * in two vectors of 4 int32 lanes:
 *   the out-of-frame flags (the sample positions against the frame, the
 *     masks narrowed to bytes);
 *   the linearised residual It + Ix u + Iy v (the derivatives by widening
 *     uint16 subtracts and rounding shifts, the 32-bit products by mul /
 *     mla, |.| saturated to uint16 by sqxtun);
 *   the bilinear residual of the warped paths, blocks whose taps are all
 *     inside (the tap pairs by 32-bit lane loads, NEON has no gather; the
 *     interpolation as l + (((r - l) f + 512) >> 10), the same integer as
 *     the plain C's, as the AVX2 kernel forms it);
 *   the bicubic warp, blocks whose taps are inside and consecutive (the 8
 *     share the integer displacement: 4 loads a tap row; the cubic weights
 *     by the plain C's int32 expressions, the tap sums by smlal of the taps
 *     as int16 p - 2^15). */
#include "rw_flow_neon.h"

#if RW_SIMD_NEON
#include <arm_neon.h>
#include <stddef.h>

/* sx < 0 || sy < 0 || sx > xmax || sy > ymax per lane */
static inline uint32x4_t out4(int32x4_t sx, int32x4_t sy, int32x4_t xmax, int32x4_t ymax)
{
    return vorrq_u32(vorrq_u32(vcltzq_s32(sx), vcltzq_s32(sy)),
                     vorrq_u32(vcgtq_s32(sx, xmax), vcgtq_s32(sy, ymax)));
}

int rw_flow_oob_run_neon(const int16_t *ur, const int16_t *vr, int w, int y, int32_t xmax,
                         int32_t ymax, uint8_t *ob)
{
    const int32x4_t lane0 = {0, 1024, 2048, 3072}, lane1 = {4096, 5120, 6144, 7168};
    const int32x4_t vxmax = vdupq_n_s32(xmax), vymax = vdupq_n_s32(ymax);
    const int32x4_t sy0 = vdupq_n_s32(y << 10);
    int x = 0;
    for (; x + 8 <= w; x += 8) {
        int16x8_t u = vld1q_s16(ur + x), v = vld1q_s16(vr + x);
        int32x4_t bx = vdupq_n_s32(x << 10);
        uint32x4_t b0 = out4(vaddq_s32(vaddq_s32(bx, lane0), vmovl_s16(vget_low_s16(u))),
                             vaddq_s32(sy0, vmovl_s16(vget_low_s16(v))), vxmax, vymax);
        uint32x4_t b1 = out4(vaddq_s32(vaddq_s32(bx, lane1), vmovl_high_s16(u)),
                             vaddq_s32(sy0, vmovl_high_s16(v)), vxmax, vymax);
        uint8x8_t m = vmovn_u16(vcombine_u16(vmovn_u32(b0), vmovn_u32(b1)));
        vst1_u8(ob + x, vand_u8(m, vdup_n_u8(1)));
    }
    return x;
}

static inline int32x4_t d_lo(uint16x8_t p, uint16x8_t q) /* p - q, lanes 0-3 */
{
    return vreinterpretq_s32_u32(vsubl_u16(vget_low_u16(p), vget_low_u16(q)));
}

static inline int32x4_t d_hi(uint16x8_t p, uint16x8_t q) /* p - q, lanes 4-7 */
{
    return vreinterpretq_s32_u32(vsubl_high_u16(p, q));
}

/* min(|it + (ix u + iy v + 512) >> 10|, 65535) per lane */
static inline uint16x4_t lin4(int32x4_t ix, int32x4_t iy, int32x4_t u, int32x4_t v, int32x4_t it)
{
    int32x4_t lin = vmlaq_s32(vmulq_s32(ix, u), iy, v);
    return vqmovun_s32(vabsq_s32(vaddq_s32(it, vrshrq_n_s32(lin, 10))));
}

int rw_flow_lin_run_neon(const uint16_t *a, const uint16_t *b, const uint16_t *au,
                         const uint16_t *ad, const uint16_t *bu, const uint16_t *bd,
                         const int16_t *ur, const int16_t *vr, int w, uint16_t *o)
{
    int k = 1;
    for (; k + 9 <= w; k += 8) {
        uint16x8_t al = vld1q_u16(a + k - 1), ar = vld1q_u16(a + k + 1), ac = vld1q_u16(a + k);
        uint16x8_t bl = vld1q_u16(b + k - 1), br = vld1q_u16(b + k + 1), bc = vld1q_u16(b + k);
        uint16x8_t pu = vld1q_u16(au + k), pd = vld1q_u16(ad + k);
        uint16x8_t qu = vld1q_u16(bu + k), qd = vld1q_u16(bd + k);
        int16x8_t u = vld1q_s16(ur + k), v = vld1q_s16(vr + k);
        /* the derivatives: (d + 2) >> 2 of the summed differences, a
         * rounding shift */
        uint16x4_t r0 = lin4(vrshrq_n_s32(vaddq_s32(d_lo(ar, al), d_lo(br, bl)), 2),
                             vrshrq_n_s32(vaddq_s32(d_lo(pd, pu), d_lo(qd, qu)), 2),
                             vmovl_s16(vget_low_s16(u)), vmovl_s16(vget_low_s16(v)), d_lo(bc, ac));
        uint16x4_t r1 = lin4(vrshrq_n_s32(vaddq_s32(d_hi(ar, al), d_hi(br, bl)), 2),
                             vrshrq_n_s32(vaddq_s32(d_hi(pd, pu), d_hi(qd, qu)), 2),
                             vmovl_high_s16(u), vmovl_high_s16(v), d_hi(bc, ac));
        vst1q_u16(o + k, vcombine_u16(r0, r1));
    }
    return k;
}
/* A uint16 pair read as one 32-bit word (the tap pairs: any alignment) */
typedef uint32_t rw_u16x2 __attribute__((may_alias, aligned(2)));

/* The tap pairs (t[i], t[i + 1]) of 4 indices, low 16 bits t[i]. */
static inline uint32x4_t pairs4(const uint16_t *t, int32x4_t i)
{
    uint32x4_t r = vdupq_n_u32(*(const rw_u16x2 *)(const void *)(t + vgetq_lane_s32(i, 0)));
    r = vsetq_lane_u32(*(const rw_u16x2 *)(const void *)(t + vgetq_lane_s32(i, 1)), r, 1);
    r = vsetq_lane_u32(*(const rw_u16x2 *)(const void *)(t + vgetq_lane_s32(i, 2)), r, 2);
    return vsetq_lane_u32(*(const rw_u16x2 *)(const void *)(t + vgetq_lane_s32(i, 3)), r, 3);
}

/* l + (((r - l) f + 512) >> 10) per lane, l and r the low and high halves
 * of each pair */
static inline int32x4_t lerp_pairs(uint32x4_t p, int32x4_t f)
{
    int32x4_t l = vreinterpretq_s32_u32(vandq_u32(p, vdupq_n_u32(0xFFFF)));
    int32x4_t r = vreinterpretq_s32_u32(vshrq_n_u32(p, 16));
    return vaddq_s32(l, vrshrq_n_s32(vmulq_s32(vsubq_s32(r, l), f), 10));
}

/* the residual of 4 pixels: sample positions sx, sy (Q10), all taps inside */
static inline uint16x4_t bilin4(const uint16_t *s1, int w, int32x4_t sx, int32x4_t sy, uint16x4_t a)
{
    const int32x4_t f1023 = vdupq_n_s32(1023);
    int32x4_t xi = vshrq_n_s32(sx, 10), yi = vshrq_n_s32(sy, 10);
    int32x4_t fx = vandq_s32(sx, f1023), fy = vandq_s32(sy, f1023);
    int32x4_t ia = vmlaq_s32(xi, yi, vdupq_n_s32(w));
    int32x4_t p = lerp_pairs(pairs4(s1, ia), fx);
    int32x4_t q = lerp_pairs(pairs4(s1 + w, ia), fx);
    int32x4_t r = vaddq_s32(p, vrshrq_n_s32(vmulq_s32(vsubq_s32(q, p), fy), 10));
    r = vsubq_s32(r, vreinterpretq_s32_u32(vmovl_u16(a)));
    return vqmovun_s32(vabsq_s32(r));
}

int rw_flow_bilin8_neon(const uint16_t *s1, const uint16_t *a, const int16_t *ur, const int16_t *vr,
                        int w, int h, int y, int x, uint16_t *o)
{
    const int32x4_t lane0 = {0, 1024, 2048, 3072}, lane1 = {4096, 5120, 6144, 7168};
    int16x8_t u = vld1q_s16(ur + x), v = vld1q_s16(vr + x);
    int32x4_t bx = vdupq_n_s32(x << 10), by = vdupq_n_s32(y << 10);
    int32x4_t sx0 = vaddq_s32(vaddq_s32(bx, lane0), vmovl_s16(vget_low_s16(u)));
    int32x4_t sx1 = vaddq_s32(vaddq_s32(bx, lane1), vmovl_high_s16(u));
    int32x4_t sy0 = vaddq_s32(by, vmovl_s16(vget_low_s16(v)));
    int32x4_t sy1 = vaddq_s32(by, vmovl_high_s16(v));
    /* every tap inside: sx, sy >= 0, xi <= w - 2, yi <= h - 2 */
    const int32x4_t xlim = vdupq_n_s32(w - 2), ylim = vdupq_n_s32(h - 2);
    uint32x4_t bad =
        vorrq_u32(vorrq_u32(vcltzq_s32(vorrq_s32(sx0, sx1)), vcltzq_s32(vorrq_s32(sy0, sy1))),
                  vorrq_u32(vorrq_u32(vcgtq_s32(vshrq_n_s32(sx0, 10), xlim),
                                      vcgtq_s32(vshrq_n_s32(sx1, 10), xlim)),
                            vorrq_u32(vcgtq_s32(vshrq_n_s32(sy0, 10), ylim),
                                      vcgtq_s32(vshrq_n_s32(sy1, 10), ylim))));
    if (vmaxvq_u32(bad))
        return 0;
    uint16x8_t av = vld1q_u16(a + x);
    uint16x4_t r0 = bilin4(s1, w, sx0, sy0, vget_low_u16(av));
    uint16x4_t r1 = bilin4(s1, w, sx1, sy1, vget_high_u16(av));
    vst1q_u16(o + x, vcombine_u16(r0, r1));
    return 1;
}
/* cubic_w of 4 fractions (Q10): the same int32 expressions (c unsigned),
 * the weights w0 .. w3 */
static inline void cubic4(int32x4_t f, int32x4_t wt[4])
{
    const int32x4_t r = vdupq_n_s32(65536), k1024 = vdupq_n_s32(1024);
    int32x4_t g = vsubq_s32(k1024, f), ff = vmulq_s32(f, f);
    int32x4_t a = vshrq_n_s32(vsubq_s32(r, vmulq_s32(f, vmulq_s32(g, g))), 17);
    int32x4_t d = vshrq_n_s32(vmlaq_s32(r, ff, vsubq_s32(f, k1024)), 17);
    int32x4_t q =
        vmlsq_s32(vaddq_s32(vdupq_n_s32(1048576), vshlq_n_s32(f, 12)), ff, vdupq_n_s32(3));
    uint32x4_t c = vshrq_n_u32(
        vmlaq_u32(vreinterpretq_u32_s32(r), vreinterpretq_u32_s32(f), vreinterpretq_u32_s32(q)),
        17);
    wt[0] = a;
    wt[2] = vreinterpretq_s32_u32(c);
    wt[3] = d;
    wt[1] = vsubq_s32(vsubq_s32(vsubq_s32(vdupq_n_s32(16384), a), wt[2]), d);
}

/* One row of taps of 8 pixels (their taps t at r[k + t]) against the x
 * weights as int16 (-1216 .. 18816), the taps as int16 p - 2^15 (the top
 * bit flipped): sum w (p - 2^15) + 2^29 = sum w p, as the weights sum to
 * 2^14; rounded >> 14, times the y weights, added to the accumulators. */
static inline void warp_row8(const uint16_t *r, int16x8_t w0, int16x8_t w1, int16x8_t w2,
                             int16x8_t w3, int32x4_t wy0, int32x4_t wy1, int32x4_t *acc0,
                             int32x4_t *acc1)
{
    const uint16x8_t flip = vdupq_n_u16(0x8000);
    int16x8_t q0 = vreinterpretq_s16_u16(veorq_u16(vld1q_u16(r), flip));
    int16x8_t q1 = vreinterpretq_s16_u16(veorq_u16(vld1q_u16(r + 1), flip));
    int16x8_t q2 = vreinterpretq_s16_u16(veorq_u16(vld1q_u16(r + 2), flip));
    int16x8_t q3 = vreinterpretq_s16_u16(veorq_u16(vld1q_u16(r + 3), flip));
    int32x4_t p0 = vmlal_s16(vdupq_n_s32(1 << 29), vget_low_s16(q0), vget_low_s16(w0));
    int32x4_t p1 = vmlal_high_s16(vdupq_n_s32(1 << 29), q0, w0);
    p0 = vmlal_s16(p0, vget_low_s16(q1), vget_low_s16(w1));
    p1 = vmlal_high_s16(p1, q1, w1);
    p0 = vmlal_s16(p0, vget_low_s16(q2), vget_low_s16(w2));
    p1 = vmlal_high_s16(p1, q2, w2);
    p0 = vmlal_s16(p0, vget_low_s16(q3), vget_low_s16(w3));
    p1 = vmlal_high_s16(p1, q3, w3);
    *acc0 = vmlaq_s32(*acc0, vrshrq_n_s32(p0, 14), wy0);
    *acc1 = vmlaq_s32(*acc1, vrshrq_n_s32(p1, 14), wy1);
}

static inline int16x8_t narrow2(int32x4_t a, int32x4_t b)
{
    return vcombine_s16(vmovn_s32(a), vmovn_s32(b));
}

int rw_flow_warp8_neon(const uint16_t *s1, const int16_t *ur, const int16_t *vr, int w, int h,
                       int y, int x, uint16_t *o)
{
    const int32x4_t lane0 = {0, 1024, 2048, 3072}, lane1 = {4096, 5120, 6144, 7168};
    const int32x4_t one = vdupq_n_s32(1), f1023 = vdupq_n_s32(1023);
    int16x8_t u = vld1q_s16(ur + x), v = vld1q_s16(vr + x);
    int32x4_t bx = vdupq_n_s32(x << 10), by = vdupq_n_s32(y << 10);
    int32x4_t sx0 = vaddq_s32(vaddq_s32(bx, lane0), vmovl_s16(vget_low_s16(u)));
    int32x4_t sx1 = vaddq_s32(vaddq_s32(bx, lane1), vmovl_high_s16(u));
    int32x4_t sy0 = vaddq_s32(by, vmovl_s16(vget_low_s16(v)));
    int32x4_t sy1 = vaddq_s32(by, vmovl_high_s16(v));
    int32x4_t xi0 = vshrq_n_s32(sx0, 10), xi1 = vshrq_n_s32(sx1, 10);
    int32x4_t yi0 = vshrq_n_s32(sy0, 10), yi1 = vshrq_n_s32(sy1, 10);
    /* the taps unclamped: 1 <= xi <= w - 3, 1 <= yi <= h - 3; and the 8
     * pixels' integer displacements the same: xi - k and yi constant */
    int32x4_t xlo = vminq_s32(xi0, xi1), xhi = vmaxq_s32(xi0, xi1);
    int32x4_t ylo = vminq_s32(yi0, yi1), yhi = vmaxq_s32(yi0, yi1);
    uint32x4_t bad = vorrq_u32(vorrq_u32(vcltq_s32(xlo, one), vcgtq_s32(xhi, vdupq_n_s32(w - 3))),
                               vorrq_u32(vcltq_s32(ylo, one), vcgtq_s32(yhi, vdupq_n_s32(h - 3))));
    const int32x4_t k0 = {0, 1, 2, 3}, k1 = {4, 5, 6, 7};
    int32x4_t rx0 = vsubq_s32(xi0, k0), rx1 = vsubq_s32(xi1, k1);
    int32x4_t rx = vdupq_laneq_s32(rx0, 0), ry = vdupq_laneq_s32(yi0, 0);
    uint32x4_t same = vandq_u32(vandq_u32(vceqq_s32(rx0, rx), vceqq_s32(rx1, rx)),
                                vandq_u32(vceqq_s32(yi0, ry), vceqq_s32(yi1, ry)));
    if (vmaxvq_u32(vorrq_u32(bad, vmvnq_u32(same))))
        return 0;
    int32x4_t wx0[4], wx1[4], wy0[4], wy1[4];
    cubic4(vandq_s32(sx0, f1023), wx0);
    cubic4(vandq_s32(sx1, f1023), wx1);
    cubic4(vandq_s32(sy0, f1023), wy0);
    cubic4(vandq_s32(sy1, f1023), wy1);
    int16x8_t w0 = narrow2(wx0[0], wx1[0]), w1 = narrow2(wx0[1], wx1[1]);
    int16x8_t w2 = narrow2(wx0[2], wx1[2]), w3 = narrow2(wx0[3], wx1[3]);
    const uint16_t *r =
        s1 + (size_t)(vgetq_lane_s32(yi0, 0) - 1) * w + (vgetq_lane_s32(xi0, 0) - 1);
    int32x4_t acc0 = vdupq_n_s32(0), acc1 = vdupq_n_s32(0);
    warp_row8(r, w0, w1, w2, w3, wy0[0], wy1[0], &acc0, &acc1);
    warp_row8(r + w, w0, w1, w2, w3, wy0[1], wy1[1], &acc0, &acc1);
    warp_row8(r + 2 * (size_t)w, w0, w1, w2, w3, wy0[2], wy1[2], &acc0, &acc1);
    warp_row8(r + 3 * (size_t)w, w0, w1, w2, w3, wy0[3], wy1[3], &acc0, &acc1);
    vst1q_u16(
        o, vcombine_u16(vqmovun_s32(vrshrq_n_s32(acc0, 14)), vqmovun_s32(vrshrq_n_s32(acc1, 14))));
    return 1;
}
#endif
