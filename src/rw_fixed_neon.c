/* rw_fixed_neon.c - the AArch64 NEON kernel of rw_recip_q30_row (the same
 * bits as rw_recip_q30; rw_fixed.c chooses it when simd is set on an
 * AArch64 build), 8 values a pass as two vectors of 4 uint32 lanes. */
#include "rw_simd.h"

#if RW_SIMD_NEON
#include "rw_fixed_neon.h"

void rw_recip_q30_row_neon(const uint32_t *m, uint32_t *y, int n)
{
    int i = 0;
    for (; i + 8 <= n; i += 8) {
        uint32x4_t a = rw_recip_q30_neon(vld1q_u32(m + i));
        uint32x4_t b = rw_recip_q30_neon(vld1q_u32(m + i + 4));
        vst1q_u32(y + i, a);
        vst1q_u32(y + i + 4, b);
    }
    for (; i < n; i++)
        y[i] = rw_recip_q30(m[i]);
}
#endif
