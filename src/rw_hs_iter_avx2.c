/* rw_hs_iter_avx2.c - the hand-written AVX2 row kernels of the iterations
 * (rw_hs_iter.c, whose plain C is the definition: the same bits): a Jacobi
 * row 8 pixels to a vector (one pmaddwd per component), an SOR half row 8
 * pixels of its colour to a vector, and the re-ordering of a coefficient
 * row that the SOR kernel reads. The AVX2 instances of the passes
 * (rw_hs_iter.c) call them. */
#include "rw_hs_internal.h"

#if RW_SIMD_X86
#include <immintrin.h>

RW_AVX2_FN RW_NOINLINE void rw_hs_iter_row_avx2(const int16_t *up, const int16_t *mid,
                                                const int16_t *dn, const rw_hs_blk *cb,
                                                int16_t *out, int bw, int y, int32_t q)
{
    /* dither_at (rw_hs_iter.c) for x = 0..7 (the same in every block: 8 divides x) */
    const __m256i d = _mm256_xor_si256(
        _mm256_add_epi32(
            _mm256_slli_epi32(
                _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)rw_hs_bayer8[y & 7])), 11),
            _mm256_set1_epi32(1024)),
        _mm256_set1_epi32(q));
    for (int b = 0; b < bw; b++) {
        int o = 16 * b;
        __m256i s =
            _mm256_adds_epi16(_mm256_adds_epi16(_mm256_loadu_si256((const __m256i *)(mid + o - 2)),
                                                _mm256_loadu_si256((const __m256i *)(mid + o + 2))),
                              _mm256_adds_epi16(_mm256_load_si256((const __m256i *)(up + o)),
                                                _mm256_load_si256((const __m256i *)(dn + o))));
        __m256i xu = _mm256_madd_epi16(s, _mm256_load_si256((const __m256i *)cb[b].cu));
        __m256i xv = _mm256_madd_epi16(s, _mm256_load_si256((const __m256i *)cb[b].cv));
        __m256i tu =
            _mm256_add_epi32(_mm256_sub_epi32(_mm256_load_si256((const __m256i *)cb[b].ku), xu), d);
        __m256i tv =
            _mm256_add_epi32(_mm256_sub_epi32(_mm256_load_si256((const __m256i *)cb[b].kv), xv), d);
        /* tu >> 17 in the low half, tv >> 17 in the high half */
        __m256i r = _mm256_blend_epi16(_mm256_srai_epi32(tu, 17), _mm256_srai_epi32(tv, 1), 0xAA);
        _mm256_store_si256((__m256i *)(out + o), r);
    }
}

/* The robust weights of plane p's 8 pixels x = 16 m + p + 2 j (j = 0..7)
 * as the neighbour sums take them: wlo those of j = 0, 1 | 4, 5, whi of
 * j = 2, 3 | 6, 7, per pixel (wl, wr), (wu, wd) in two 32-bit lanes. The
 * 16 pixels' weights are read by four loads and each pixel's 64 bits picked
 * by unpack and permute. */
RW_AVX2_FN static inline void sor_wts_avx2(const int16_t *wt, int m, int p, __m256i *wlo,
                                           __m256i *whi)
{
    const int16_t *k = wt + 64 * m;
    __m256i w0 = _mm256_loadu_si256((const __m256i *)k),
            w1 = _mm256_loadu_si256((const __m256i *)(k + 16));
    __m256i w2 = _mm256_loadu_si256((const __m256i *)(k + 32)),
            w3 = _mm256_loadu_si256((const __m256i *)(k + 48));
    if (p) {
        *wlo = _mm256_permute4x64_epi64(_mm256_unpackhi_epi64(w0, w2), 0xD8);
        *whi = _mm256_permute4x64_epi64(_mm256_unpackhi_epi64(w1, w3), 0xD8);
    } else {
        *wlo = _mm256_permute4x64_epi64(_mm256_unpacklo_epi64(w0, w2), 0xD8);
        *whi = _mm256_permute4x64_epi64(_mm256_unpacklo_epi64(w1, w3), 0xD8);
    }
}

/* The neighbour sums of 8 pixels (see sor_row_avx2). */
RW_AVX2_FN static inline __m256i sor_sum_avx2(__m256i left, __m256i right, __m256i upv, __m256i dnv,
                                              const int16_t *wt, int m, int p)
{
    if (!wt)
        return _mm256_adds_epi16(_mm256_adds_epi16(left, right), _mm256_adds_epi16(upv, dnv));
    const __m256i r12 = _mm256_set1_epi32(2048);
    __m256i wlo, whi;
    sor_wts_avx2(wt, m, p, &wlo, &whi);
    __m256i slo = _mm256_add_epi32(
        _mm256_madd_epi16(_mm256_unpacklo_epi16(left, right), _mm256_shuffle_epi32(wlo, 0xA0)),
        _mm256_madd_epi16(_mm256_unpacklo_epi16(upv, dnv), _mm256_shuffle_epi32(wlo, 0xF5)));
    __m256i shi = _mm256_add_epi32(
        _mm256_madd_epi16(_mm256_unpackhi_epi16(left, right), _mm256_shuffle_epi32(whi, 0xA0)),
        _mm256_madd_epi16(_mm256_unpackhi_epi16(upv, dnv), _mm256_shuffle_epi32(whi, 0xF5)));
    return _mm256_packs_epi32(_mm256_srai_epi32(_mm256_add_epi32(slo, r12), 12),
                              _mm256_srai_epi32(_mm256_add_epi32(shi, r12), 12));
}

/* The relaxed values of the pixels in s (neighbour sums), old (their
 * values), with the coefficients cu, cv, ku, kv and dither d in the same
 * 32-bit lanes. */
RW_AVX2_FN static inline __m256i sor_relax_avx2(__m256i s, __m256i old, __m256i cu, __m256i cv,
                                                __m256i ku, __m256i kv, __m256i d, __m256i wv)
{
    const __m256i lim = _mm256_set1_epi16(RW_HS_STATE_MAX),
                  nlim = _mm256_set1_epi16(-RW_HS_STATE_MAX);
    __m256i tu = _mm256_add_epi32(_mm256_sub_epi32(ku, _mm256_madd_epi16(s, cu)), d);
    __m256i tv = _mm256_add_epi32(_mm256_sub_epi32(kv, _mm256_madd_epi16(s, cv)), d);
    __m256i g = _mm256_blend_epi16(_mm256_srai_epi32(tu, 17), _mm256_srai_epi32(tv, 1), 0xAA);
    __m256i r = _mm256_adds_epi16(g, _mm256_mulhrs_epi16(_mm256_subs_epi16(g, old), wv));
    return _mm256_max_epi16(_mm256_min_epi16(r, lim), nlim);
}

#define SOR_LD(p) _mm256_load_si256((const __m256i *)(p))

/* The same, 8 pixels of the colour at a time. In the SOR layout a colour's
 * pixels of a row are one plane (x = 2 i + p, p = (y + colour) & 1), and
 * all their neighbours are in the other colour's planes: the left and right
 * ones in this row's other plane, one of them at an offset of one pixel
 * (an unaligned load; that plane is not written during the half-sweep, so
 * the load never waits for a store), up and down in the same plane of the
 * rows above and below. So a vector holds 8 pixels of the colour and no
 * lane is spent on the other; the coefficients are in the same order
 * (rw_hs_sor_pack_row_avx2), the dither is the pixels' own. The lanes past w
 * compute values nobody reads (the halo is written after the row). */
RW_AVX2_FN static void sor_row_avx2(const int16_t *up, int16_t *mid, const int16_t *dn,
                                    const rw_hs_blk *cb, const int16_t *wt, int w, int bw, int ob,
                                    int y, int colour, int32_t q, int32_t w1)
{
    (void)w;
    int p = (y + colour) & 1;
    /* dither_at(x, y) of x = 2 j + p, j = 0..7 (16 divides the rest of x) */
    const __m128i pick =
        _mm_setr_epi8((char)p, (char)(p + 2), (char)(p + 4), (char)(p + 6), (char)p, (char)(p + 2),
                      (char)(p + 4), (char)(p + 6), 0, 0, 0, 0, 0, 0, 0, 0);
    const __m256i d = _mm256_xor_si256(
        _mm256_add_epi32(
            _mm256_slli_epi32(_mm256_cvtepu8_epi32(_mm_shuffle_epi8(
                                  _mm_loadl_epi64((const __m128i *)rw_hs_bayer8[y & 7]), pick)),
                              11),
            _mm256_set1_epi32(1024)),
        _mm256_set1_epi32(q));
    const __m256i wv = _mm256_set1_epi16((int16_t)w1);
    int own = p ? ob : 0, oth = p ? 0 : ob;
    /* p = 0 (x = 2i): left = odd[i - 1], right = odd[i];
     * p = 1 (x = 2i + 1): left = even[i], right = even[i + 1] */
    const int16_t *lp = mid + oth - (p ? 0 : 2), *rp = mid + oth + (p ? 2 : 0);
    int16_t *op = mid + own;
    const int16_t *upp = up + own, *dnp = dn + own;
    int nv = (bw + 1) / 2;
    for (int m = 0; m < nv; m++) {
        int o = 16 * m;
        __m256i s = sor_sum_avx2(_mm256_loadu_si256((const __m256i *)(lp + o)),
                                 _mm256_loadu_si256((const __m256i *)(rp + o)), SOR_LD(upp + o),
                                 SOR_LD(dnp + o), wt, m, p);
        const rw_hs_blk *P = &cb[2 * m + p]; /* packed by rw_hs_sor_pack_row_avx2 */
        __m256i r = sor_relax_avx2(s, SOR_LD(op + o), SOR_LD(P->cu), SOR_LD(P->cv), SOR_LD(P->ku),
                                   SOR_LD(P->kv), d, wv);
        _mm256_store_si256((__m256i *)(op + o), r);
    }
}

/* A row of coefficients re-ordered for sor_row_avx2: in each pair of
 * blocks (2m, 2m + 1), block 2m gets the even pixels of both in order, block
 * 2m + 1 the odd ones (a row of odd bw pairs its last block with the
 * row's pad block). */
RW_AVX2_FN void rw_hs_sor_pack_row_avx2(rw_hs_blk *cb, int bw)
{
    const __m256i sel = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    for (int b = 0; b < bw; b += 2) {
        rw_hs_blk *A = &cb[b], *B = &cb[b + 1];
        int16_t *pa[4] = {A->cu, A->cv, (int16_t *)A->ku, (int16_t *)A->kv};
        int16_t *pb[4] = {B->cu, B->cv, (int16_t *)B->ku, (int16_t *)B->kv};
        for (int k = 0; k < 4; k++) {
            __m256i a = _mm256_permutevar8x32_epi32(SOR_LD(pa[k]), sel);
            __m256i c = _mm256_permutevar8x32_epi32(SOR_LD(pb[k]), sel);
            _mm256_store_si256((__m256i *)pa[k], _mm256_permute2x128_si256(a, c, 0x20));
            _mm256_store_si256((__m256i *)pb[k], _mm256_permute2x128_si256(a, c, 0x31));
        }
    }
}
#undef SOR_LD

/* SOR's AVX2 pass (rw_hs_sor_pass_body), with sor_row_avx2 inlined. */
RW_AVX2_FN void rw_hs_sor_pass_avx2(rw_hs_solver *s, int T)
{
    rw_hs_sor_pass_body(s, T, 1, sor_row_avx2);
}

/* The same on a band's copy (rw_hs_iterate). */
RW_AVX2_FN void rw_hs_sor_rows_avx2(rw_hs_solver *s, int T, int16_t *base, int g0, int h)
{
    rw_hs_sor_rows_body(s, T, 1, sor_row_avx2, base, g0, h);
}
#endif
