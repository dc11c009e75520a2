/* rw_fixed_neon.h - private: rw_fixed.h's division-free reciprocal for 4
 * uint32 lanes in AArch64 NEON (the same bits as rw_recip_q30: its 32-bit
 * steps, as rw_fixed_avx2.h's), for the files whose hand-written NEON
 * kernels use it (rw_fixed_neon.c, rw_hs_coef_neon.c). Include only under
 * RW_SIMD_NEON. */
#ifndef RW_FIXED_NEON_H
#define RW_FIXED_NEON_H

#include <arm_neon.h>

#include "rw_fixed.h"
#include "rw_simd.h"

/* (a * b) >> 32 per uint32 lane. */
static inline uint32x4_t rw_mulhi_u32_neon(uint32x4_t a, uint32x4_t b)
{
    return vuzp2q_u32(vreinterpretq_u32_u64(vmull_u32(vget_low_u32(a), vget_low_u32(b))),
                      vreinterpretq_u32_u64(vmull_high_u32(a, b)));
}

/* (a * b) >> 30 per uint32 lane, the low 32 bits. */
static inline uint32x4_t rw_mul_shr30_neon(uint32x4_t a, uint32x4_t b)
{
    return vshrn_high_n_u64(vshrn_n_u64(vmull_u32(vget_low_u32(a), vget_low_u32(b)), 30),
                            vmull_high_u32(a, b), 30);
}

/* rw_recip_q30 of 4 lanes. */
static inline uint32x4_t rw_recip_q30_neon(uint32x4_t m)
{
    uint32x4_t y =
        vsubq_u32(vdupq_n_u32(RW_RECIP_Q30_C1), rw_mulhi_u32_neon(vdupq_n_u32(RW_RECIP_Q30_C2), m));
    const uint32x4_t two31 = vdupq_n_u32(0x80000000u);
    for (int k = 0; k < RW_RECIP_Q30_STEPS; k++)
        y = rw_mul_shr30_neon(y, vsubq_u32(two31, rw_mulhi_u32_neon(m, y)));
    return y;
}

/* rw_recip_q30_row's NEON kernel (rw_fixed_neon.c). */
void rw_recip_q30_row_neon(const uint32_t *m, uint32_t *y, int n);

#endif
