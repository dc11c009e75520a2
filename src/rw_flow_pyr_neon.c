/* rw_flow_pyr_neon.c - the hand-written AArch64 NEON row kernels of
 * rw_flow_pyr.c's residual (rw_flow_neon.h; residual_body's plain C is the
 * definition: the same bits), 8 pixels a block in two vectors of 4 int32
 * lanes: the out-of-frame flags (the sample positions against the frame,
 * the masks narrowed to bytes), and the linearised residual It + Ix u + Iy v
 * (the derivatives by widening uint16 subtracts and rounding shifts, the
 * 32-bit products by mul / mla, |.| saturated to uint16 by sqxtun). The
 * bilinear residual of the warped paths is the plain C on AArch64. */
#include "rw_flow_neon.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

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
#endif
