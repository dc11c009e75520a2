/* rw_hs_avx2.c - the hand-written AVX2 kernel of rw_hs.c: the state read
 * out of either layout (the same bits as state_get_c; rw_hs_kernels_of
 * chooses it). */
#include "rw_hs_internal.h"

#if RW_SIMD_X86
#include <immintrin.h>

/* 16 pixels at a time: the interleaved (u, v) int16 pairs split by shifts
 * of their 32-bit lanes and packed (the values are int16: packs does not
 * saturate), added to the base flow with a saturating add (= rw_sat16 of
 * the sum). */
RW_AVX2_FN void rw_hs_state_get_avx2(const int16_t *st, int stride, int ob, int w, int h,
                                     const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v)
{
    for (int y = 0; y < h; y++) {
        const int16_t *r = st + (size_t)y * stride + 2 * RW_HS_PAD;
        size_t o = (size_t)y * w;
        int x = 0;
        for (; x + 16 <= w; x += 16) {
            __m256i a, b;
            if (ob) {
                /* the SOR layout: 8 even and 8 odd pixels, interleaved back */
                __m256i e = _mm256_loadu_si256((const __m256i *)(r + x));
                __m256i d = _mm256_loadu_si256((const __m256i *)(r + ob + x));
                __m256i lo = _mm256_unpacklo_epi32(e, d), hi = _mm256_unpackhi_epi32(e, d);
                a = _mm256_permute2x128_si256(lo, hi, 0x20);
                b = _mm256_permute2x128_si256(lo, hi, 0x31);
            } else {
                a = _mm256_loadu_si256((const __m256i *)(r + 2 * x));
                b = _mm256_loadu_si256((const __m256i *)(r + 2 * x + 16));
            }
            __m256i du = _mm256_permute4x64_epi64(
                _mm256_packs_epi32(_mm256_srai_epi32(_mm256_slli_epi32(a, 16), 16),
                                   _mm256_srai_epi32(_mm256_slli_epi32(b, 16), 16)),
                0xD8);
            __m256i dv = _mm256_permute4x64_epi64(
                _mm256_packs_epi32(_mm256_srai_epi32(a, 16), _mm256_srai_epi32(b, 16)), 0xD8);
            if (u0) {
                du = _mm256_adds_epi16(du, _mm256_loadu_si256((const __m256i *)(u0 + o + x)));
                dv = _mm256_adds_epi16(dv, _mm256_loadu_si256((const __m256i *)(v0 + o + x)));
            }
            _mm256_storeu_si256((__m256i *)(u + o + x), du);
            _mm256_storeu_si256((__m256i *)(v + o + x), dv);
        }
        for (; x < w; x++) {
            int p = ob ? pos_of(x, ob) : 2 * x;
            u[o + x] = u0 ? rw_sat16(u0[o + x] + r[p]) : r[p];
            v[o + x] = v0 ? rw_sat16(v0[o + x] + r[p + 1]) : r[p + 1];
        }
    }
}
#endif
