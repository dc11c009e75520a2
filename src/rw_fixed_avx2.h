/* rw_fixed_avx2.h - private: rw_fixed.h's division-free reciprocal for 8
 * uint32 lanes in AVX2 (the same bits as rw_recip_q30), for the files whose
 * hand-written AVX2 kernels use it (rw_fixed_avx2.c, rw_hs_coef_avx2.c).
 * Include only under RW_SIMD_X86. */
#ifndef RW_FIXED_AVX2_H
#define RW_FIXED_AVX2_H

#include <immintrin.h>

#include "rw_fixed.h"
#include "rw_simd.h"

/* (a * b) >> 32 per uint32 lane. */
RW_AVX2_FN static inline __m256i rw_mulhi_u32_avx2(__m256i a, __m256i b)
{
    __m256i e = _mm256_mul_epu32(a, b);
    __m256i o = _mm256_mul_epu32(_mm256_srli_epi64(a, 32), _mm256_srli_epi64(b, 32));
    return _mm256_blend_epi32(_mm256_srli_epi64(e, 32), o, 0xAA);
}

/* rw_recip_q30 of 8 lanes. */
RW_AVX2_FN static inline __m256i rw_recip_q30_avx2(__m256i m)
{
    __m256i y = _mm256_sub_epi32(_mm256_set1_epi32((int)RW_RECIP_Q30_C1),
                                 rw_mulhi_u32_avx2(_mm256_set1_epi32((int)RW_RECIP_Q30_C2), m));
    const __m256i two31 = _mm256_set1_epi32((int)0x80000000u);
    for (int k = 0; k < RW_RECIP_Q30_STEPS; k++) {
        __m256i e = _mm256_sub_epi32(two31, rw_mulhi_u32_avx2(m, y));
        __m256i pe = _mm256_mul_epu32(y, e);
        __m256i po = _mm256_mul_epu32(_mm256_srli_epi64(y, 32), _mm256_srli_epi64(e, 32));
        y = _mm256_blend_epi32(_mm256_srli_epi64(pe, 30), _mm256_slli_epi64(po, 2), 0xAA);
    }
    return y;
}

/* rw_recip_q30_row's AVX2 kernel (rw_fixed_avx2.c). */
void rw_recip_q30_row_avx2(const uint32_t *m, uint32_t *y, int n);

#endif
