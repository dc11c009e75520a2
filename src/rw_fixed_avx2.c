/* rw_fixed_avx2.c - the AVX2 kernel of rw_recip_q30_row (x86-64 with GCC
 * or clang; rw_fixed.c chooses it when the CPU has AVX2). */
#include "rw_simd.h"

#if RW_SIMD_X86
#include "rw_fixed_avx2.h"

RW_AVX2_FN void rw_recip_q30_row_avx2(const uint32_t *m, uint32_t *y, int n)
{
    int i = 0;
    for (; i + 8 <= n; i += 8)
        _mm256_storeu_si256((__m256i *)(y + i),
                            rw_recip_q30_avx2(_mm256_loadu_si256((const __m256i *)(m + i))));
    for (; i < n; i++)
        y[i] = rw_recip_q30(m[i]);
}
#endif
