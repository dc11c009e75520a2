/* rw_convert_neon.c - the hand-written AArch64 NEON kernel of rw_convert.c's
 * HSV pass 2 (rw_convert_neon.h; hsv_pass2's plain C is the definition: the
 * same bits), 8 pixels a block in two vectors of 4 32-bit lanes: the two
 * reciprocal table reads per pixel by lane loads (ld1 {v.s}[k]: NEON has no
 * gather), s = 255 d / max and the hue's 30 num / d by 32-bit multiplies
 * and rounding shifts (urshr / srshr: the plain C's + 32768 >> 16), the hue
 * wrapped into 0..179 by compares and masks, both narrowed to bytes (the
 * plain C's truncation). */
#include "rw_convert_neon.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

/* t[ix[0]], .., t[ix[3]] */
static inline uint32x4_t look4(const uint32_t *t, const uint8_t *ix)
{
    uint32x4_t r = vld1q_dup_u32(t + ix[0]);
    r = vld1q_lane_u32(t + ix[1], r, 1);
    r = vld1q_lane_u32(t + ix[2], r, 2);
    return vld1q_lane_u32(t + ix[3], r, 3);
}

/* the hue of 4 pixels: h2 + (30 num rd + 32768) >> 16, wrapped into 0..179 */
static inline uint32x4_t hue4(uint32x4_t h2, int16x4_t num, uint32x4_t rd)
{
    const int32x4_t k180 = vdupq_n_s32(180);
    int32x4_t t = vmulq_s32(vmulq_n_s32(vmovl_s16(num), 30), vreinterpretq_s32_u32(rd));
    int32x4_t h = vaddq_s32(vreinterpretq_s32_u32(h2), vrshrq_n_s32(t, 16));
    h = vaddq_s32(h, vandq_s32(vreinterpretq_s32_u32(vcltzq_s32(h)), k180));
    h = vsubq_s32(h, vandq_s32(vreinterpretq_s32_u32(vcgeq_s32(h, k180)), k180));
    return vreinterpretq_u32_s32(h);
}

int rw_hsv_pass2_neon(int n, const uint32_t *recip, const int16_t *num, const uint8_t *v,
                      uint8_t *h2, uint8_t *s)
{
    int i = 0;
    for (; i + 8 <= n; i += 8) {
        uint16x8_t d = vmovl_u8(vld1_u8(s + i)), h = vmovl_u8(vld1_u8(h2 + i));
        int16x8_t nm = vld1q_s16(num + i);
        uint32x4_t rv0 = look4(recip, v + i), rv1 = look4(recip, v + i + 4);
        uint32x4_t rd0 = look4(recip, s + i), rd1 = look4(recip, s + i + 4);
        /* s = (255 d rv + 32768) >> 16 (< 2^25 before the shift) */
        uint32x4_t s0 = vrshrq_n_u32(vmulq_u32(vmull_n_u16(vget_low_u16(d), 255), rv0), 16);
        uint32x4_t s1 = vrshrq_n_u32(vmulq_u32(vmull_high_n_u16(d, 255), rv1), 16);
        uint32x4_t h0 = hue4(vmovl_u16(vget_low_u16(h)), vget_low_s16(nm), rd0);
        uint32x4_t h1 = hue4(vmovl_high_u16(h), vget_high_s16(nm), rd1);
        vst1_u8(s + i, vmovn_u16(vcombine_u16(vmovn_u32(s0), vmovn_u32(s1))));
        vst1_u8(h2 + i, vmovn_u16(vcombine_u16(vmovn_u32(h0), vmovn_u32(h1))));
    }
    return i;
}
#endif
