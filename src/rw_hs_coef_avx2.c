/* rw_hs_coef_avx2.c - the hand-written AVX2 kernels of the coefficient
 * rows (rw_hs_coef.c, whose plain C is the definition: the same bits): the
 * Horn-Schunck data term 8 pixels at a time in three passes over a row,
 * gradient constancy 4 pixels at a time in int64 lanes. rw_hs_kernels_of
 * (rw_hs.c) chooses them. */
#include "rw_hs_internal.h"

#if RW_SIMD_X86
#include <immintrin.h>

#include "rw_fixed_avx2.h" /* rw_recip_q30_avx2, rw_mulhi_u32_avx2 */

/* (a * b + r) >> 47 per uint32 lane (64-bit products, result < 2^32);
 * bodd = b >> 32 per 64-bit lane, r a 64-bit constant. */
RW_AVX2_FN static inline __m256i gain_q15(__m256i a, __m256i b, __m256i bodd, __m256i r)
{
    __m256i e = _mm256_add_epi64(_mm256_mul_epu32(a, b), r);
    __m256i o = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), bodd), r);
    return _mm256_blend_epi32(_mm256_srli_epi64(e, 47), _mm256_srli_epi64(o, 15), 0xAA);
}

/* clz of 8 uint32 lanes >= 2: the exponent of an exact int -> float
 * conversion (no floating-point arithmetic). x' = (d >> 1) & ~(d >> 25) keeps
 * the leading bit of d >> 1 and, when its 24 leading bits are all ones,
 * clears every bit below them, so the conversion never rounds up to the
 * next power of two: exponent = floor(log2(d >> 1)) = 30 - clz(d). */
RW_AVX2_FN static inline __m256i clz_avx2(__m256i d)
{
    __m256i x = _mm256_srli_epi32(d, 1);
    x = _mm256_andnot_si256(_mm256_srli_epi32(x, 24), x);
    __m256i e = _mm256_srli_epi32(_mm256_castps_si256(_mm256_cvtepi32_ps(x)), 23);
    return _mm256_sub_epi32(_mm256_set1_epi32(157), e);
}

RW_AVX2_FN static inline __m256i ld_u16(const uint16_t *p)
{
    return _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)p));
}

RW_AVX2_FN static inline __m256i ld_i16(const int16_t *p)
{
    return _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)p));
}

RW_AVX2_FN static inline __m256i clampv(__m256i x, int lo, int hi)
{
    return _mm256_min_epi32(_mm256_max_epi32(x, _mm256_set1_epi32(lo)), _mm256_set1_epi32(hi));
}

RW_AVX2_FN static inline __m256i rshr_sh_v(__m256i x, int sh)
{
    if (!sh)
        return x;
    return _mm256_srai_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(1 << (sh - 1))), sh);
}

#define LD(p) _mm256_load_si256((const __m256i *)(p))
#define ST(p, v) _mm256_store_si256((__m256i *)(p), v)

/* Pass 1 over a row: Ix, Iy, P (after the alpha scaling) as int32 into t. */
RW_AVX2_FN static void coef_pass1_avx2(const coef_rows *r, int nb, const coef_consts *c, int32_t *t)
{
    const __m256i two = _mm256_set1_epi32(2);
    int n8 = nb * 8;
    int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8;
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix =
            _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0m + x + 1), ld_u16(r->s0m + x - 1)),
                             _mm256_sub_epi32(ld_u16(r->s1m + x + 1), ld_u16(r->s1m + x - 1)));
        __m256i iy = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0d + x), ld_u16(r->s0u + x)),
                                      _mm256_sub_epi32(ld_u16(r->s1d + x), ld_u16(r->s1u + x)));
        ix = _mm256_srai_epi32(_mm256_add_epi32(ix, two), 2);
        iy = _mm256_srai_epi32(_mm256_add_epi32(iy, two), 2);
        __m256i p = _mm256_sub_epi32(ld_u16(r->s1m + x), ld_u16(r->s0m + x));
        ST(tix + x, rshr_sh_v(ix, c->sh));
        ST(tiy + x, rshr_sh_v(iy, c->sh));
        ST(tp + x, rshr_sh_v(p, c->sh));
    }
}

/* Pass 1 with a base flow: also its pull Lu, Lv into t (rows 3, 4), P
 * linearised. */
RW_AVX2_FN static void coef_pass1_base_avx2(const coef_rows *r, int nb, const coef_consts *c,
                                            int32_t *t)
{
    const __m256i two = _mm256_set1_epi32(2), r12 = _mm256_set1_epi32(2048);
    const __m256i z = _mm256_setzero_si256();
    int n8 = nb * 8;
    int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8, *tlu = t + 3 * n8, *tlv = t + 4 * n8;
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix =
            _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0m + x + 1), ld_u16(r->s0m + x - 1)),
                             _mm256_sub_epi32(ld_u16(r->s1m + x + 1), ld_u16(r->s1m + x - 1)));
        __m256i iy = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0d + x), ld_u16(r->s0u + x)),
                                      _mm256_sub_epi32(ld_u16(r->s1d + x), ld_u16(r->s1u + x)));
        ix = _mm256_srai_epi32(_mm256_add_epi32(ix, two), 2);
        iy = _mm256_srai_epi32(_mm256_add_epi32(iy, two), 2);
        __m256i p = _mm256_sub_epi32(ld_u16(r->s1m + x), ld_u16(r->s0m + x));
        __m256i lu = ld_i16(r->lu + x), lv = ld_i16(r->lv + x);
        /* P = It + (Ix Lu + Iy Lv + 2048) >> 12, saturated, where Lu or Lv != 0 */
        __m256i q = _mm256_add_epi32(_mm256_mullo_epi32(ix, lu), _mm256_mullo_epi32(iy, lv));
        q = _mm256_srai_epi32(_mm256_add_epi32(q, r12), 12);
        __m256i none = _mm256_cmpeq_epi32(_mm256_or_si256(lu, lv), z);
        p = _mm256_blendv_epi8(clampv(_mm256_add_epi32(p, q), -65535, 65535), p, none);
        ST(tix + x, rshr_sh_v(ix, c->sh));
        ST(tiy + x, rshr_sh_v(iy, c->sh));
        ST(tp + x, rshr_sh_v(p, c->sh));
        ST(tlu + x, lu);
        ST(tlv + x, lv);
    }
}

/* Pass 2: D, its normalisation n and reciprocal y, into t (rows 5, 6). */
RW_AVX2_FN static void coef_pass2_avx2(int32_t *t, int nb, const coef_consts *c,
                                       const uint32_t *a2px)
{
    int n8 = nb * 8;
    const int32_t *tix = t, *tiy = t + n8;
    int32_t *tn = t + 5 * n8, *ty = t + 6 * n8;
    __m256i a2 = _mm256_set1_epi32((int)c->a2);
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        if (a2px)
            a2 = _mm256_loadu_si256((const __m256i *)(a2px + x));
        __m256i ix = LD(tix + x), iy = LD(tiy + x);
        __m256i d = _mm256_add_epi32(
            a2, _mm256_add_epi32(_mm256_mullo_epi32(ix, ix), _mm256_mullo_epi32(iy, iy)));
        __m256i n = clz_avx2(d);
        ST(tn + x, n);
        ST(ty + x, rw_recip_q30_avx2(_mm256_sllv_epi32(d, n)));
    }
}

/* Pass 3: the gains and the constant terms, into the blocks. */
RW_AVX2_FN static void coef_pass3_avx2(const int32_t *t, int nb, int base, rw_hs_blk *blk)
{
    int n8 = nb * 8;
    const int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8, *tlu = t + 3 * n8, *tlv = t + 4 * n8;
    const int32_t *tn = t + 5 * n8, *ty = t + 6 * n8;
    const __m256i c32768 = _mm256_set1_epi32(32768), m16 = _mm256_set1_epi32(0xFFFF);
    const __m256i g32767 = _mm256_set1_epi32(32767), one = _mm256_set1_epi32(1);
    const __m256i three = _mm256_set1_epi32(3);
    const __m256i kmax = _mm256_set1_epi32(RW_HS_K_MAX), kmin = _mm256_set1_epi32(-RW_HS_K_MAX);
    const __m256i z = _mm256_setzero_si256();
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix = LD(tix + x), iy = LD(tiy + x), p = LD(tp + x);
        __m256i n = LD(tn + x), y = LD(ty + x);
        __m256i ixx = _mm256_mullo_epi32(ix, ix), iyy = _mm256_mullo_epi32(iy, iy);
        __m256i ixy = _mm256_mullo_epi32(ix, iy);
        __m256i yodd = _mm256_srli_epi64(y, 32);
        const __m256i up47 = _mm256_set1_epi64x(((long long)1 << 47) - 1);
        __m256i gxx = _mm256_min_epu32(gain_q15(_mm256_sllv_epi32(ixx, n), y, yodd, up47), g32767);
        __m256i gyy = _mm256_min_epu32(gain_q15(_mm256_sllv_epi32(iyy, n), y, yodd, up47), g32767);
        __m256i gxy = _mm256_sign_epi32(
            gain_q15(_mm256_sllv_epi32(_mm256_abs_epi32(ixy), n), y, yodd, z), ixy);
        /* Cx, Cy (see coef_pixel) */
        __m256i e = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_add_epi32(n, one), 1), three);
        __m256i epos = _mm256_max_epi32(e, z), eneg = _mm256_max_epi32(_mm256_sub_epi32(z, e), z);
        __m256i lim = _mm256_srlv_epi32(kmax, epos);
        __m256i rnd = _mm256_sllv_epi32(one, _mm256_sub_epi32(eneg, one));
        __m256i nh = _mm256_srli_epi32(n, 1), ap = _mm256_abs_epi32(p);
        __m256i qx = _mm256_mullo_epi32(_mm256_sllv_epi32(_mm256_abs_epi32(ix), nh), ap);
        __m256i qy = _mm256_mullo_epi32(_mm256_sllv_epi32(_mm256_abs_epi32(iy), nh), ap);
        __m256i hx = _mm256_srlv_epi32(_mm256_add_epi32(rw_mulhi_u32_avx2(qx, y), rnd), eneg);
        __m256i hy = _mm256_srlv_epi32(_mm256_add_epi32(rw_mulhi_u32_avx2(qy, y), rnd), eneg);
        __m256i cx = _mm256_sllv_epi32(_mm256_min_epu32(hx, lim), epos);
        __m256i cy = _mm256_sllv_epi32(_mm256_min_epu32(hy, lim), epos);
        cx = _mm256_sign_epi32(_mm256_sign_epi32(cx, ix), p);
        cy = _mm256_sign_epi32(_mm256_sign_epi32(cy, iy), p);
        __m256i ku, kv;
        if (base) {
            ku = _mm256_sub_epi32(_mm256_slli_epi32(LD(tlu + x), 15), cx);
            kv = _mm256_sub_epi32(_mm256_slli_epi32(LD(tlv + x), 15), cy);
            ku = _mm256_min_epi32(_mm256_max_epi32(ku, kmin), kmax);
            kv = _mm256_min_epi32(_mm256_max_epi32(kv, kmin), kmax);
        } else {
            ku = _mm256_sub_epi32(z, cx);
            kv = _mm256_sub_epi32(z, cy);
        }
        __m256i cu = _mm256_or_si256(_mm256_slli_epi32(gxy, 16),
                                     _mm256_and_si256(_mm256_sub_epi32(gxx, c32768), m16));
        __m256i cv = _mm256_or_si256(_mm256_slli_epi32(_mm256_sub_epi32(gyy, c32768), 16),
                                     _mm256_and_si256(gxy, m16));
        rw_hs_blk *o = &blk[b];
        ST(o->cu, cu);
        ST(o->cv, cv);
        ST(o->ku, ku);
        ST(o->kv, kv);
    }
}

/* A row: its full blocks in three passes (t: 7 rows of bw*8 int32), the
 * tail in plain C (rw_hs_coef_px). */
RW_AVX2_FN void rw_hs_coef_row_avx2(const coef_rows *r, int w, int bw, const coef_consts *c,
                                    rw_hs_blk *blk, int32_t *t)
{
    int nb = w / 8;
    if (r->lu)
        coef_pass1_base_avx2(r, nb, c, t);
    else
        coef_pass1_avx2(r, nb, c, t);
    coef_pass2_avx2(t, nb, c, r->a2);
    coef_pass3_avx2(t, nb, r->lu != NULL, blk);
    rw_hs_coef_px(r, nb * 8, w, bw, c, blk);
}
#undef LD
#undef ST

/* ---- gradient constancy in AVX2: the same bits, 4 pixels in int64 lanes -
 * Every step of gc_px_range and tensor_px (rw_hs_coef.c), in the same order and formats:
 * products by pmuldq/pmuludq where both factors fit 32 bits (the bounds in
 * the comments above), a 35 x 24-bit one from two of them; arithmetic
 * shifts of int64 lanes by constants as logical shifts of x + 2^63 less
 * 2^63 >> n, by per-lane counts on the sizes (as the C does them); the
 * leading bit of an int64 (> 0) from the exponent of an exact double
 * conversion (v | 2^52 as a double, less 2^52; values >= 2^52 shifted right
 * by 12 first); both branches of ratio_of computed and selected. */
#define V64 __m256i
RW_AVX2_FN static inline V64 srai64(V64 x, int n) /* n constant, 1..63 */
{
    const V64 b = _mm256_set1_epi64x((long long)0x8000000000000000ull);
    return _mm256_sub_epi64(_mm256_srli_epi64(_mm256_xor_si256(x, b), n),
                            _mm256_set1_epi64x((long long)(0x8000000000000000ull >> n)));
}

RW_AVX2_FN static inline V64 rnd_shr_v(V64 x, int sh) /* rnd_shr */
{
    return srai64(_mm256_add_epi64(x, _mm256_set1_epi64x((long long)1 << (sh - 1))), sh);
}

RW_AVX2_FN static inline V64 abs64(V64 x)
{
    V64 neg = _mm256_cmpgt_epi64(_mm256_setzero_si256(), x);
    return _mm256_sub_epi64(_mm256_xor_si256(x, neg), neg);
}

RW_AVX2_FN static inline V64 neg_if(V64 x, V64 mask) /* mask ? -x : x */
{
    return _mm256_sub_epi64(_mm256_xor_si256(x, mask), mask);
}

RW_AVX2_FN static inline V64 min64(V64 a, V64 b)
{
    return _mm256_blendv_epi8(a, b, _mm256_cmpgt_epi64(a, b));
}

RW_AVX2_FN static inline V64 max64(V64 a, V64 b)
{
    return _mm256_blendv_epi8(a, b, _mm256_cmpgt_epi64(b, a));
}

/* floor(log2 x) of 0 < x < 2^63 */
RW_AVX2_FN static inline V64 lg64(V64 x)
{
    const V64 magic = _mm256_set1_epi64x(0x4330000000000000ll);
    V64 big = _mm256_cmpgt_epi64(x, _mm256_set1_epi64x(((long long)1 << 52) - 1));
    V64 v = _mm256_blendv_epi8(x, _mm256_srli_epi64(x, 12), big);
    __m256d d =
        _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(v, magic)), _mm256_castsi256_pd(magic));
    V64 e =
        _mm256_sub_epi64(_mm256_srli_epi64(_mm256_castpd_si256(d), 52), _mm256_set1_epi64x(1023));
    return _mm256_add_epi64(e, _mm256_and_si256(big, _mm256_set1_epi64x(12)));
}

/* (a * b) for a signed int64 |a| < 2^62 / b and 0 <= b < 2^31 */
RW_AVX2_FN static inline V64 mul64x32(V64 a, V64 b)
{
    V64 lo = _mm256_mul_epu32(a, b);
    V64 hi = _mm256_mul_epi32(_mm256_srli_epi64(a, 32), b);
    return _mm256_add_epi64(lo, _mm256_slli_epi64(hi, 32));
}

/* mant32: the 32-bit mantissa of x > 0 and its exponent e (x ~ m 2^(e - 31)) */
RW_AVX2_FN static inline V64 mant32_v(V64 x, V64 *e)
{
    *e = lg64(x);
    return _mm256_srli_epi64(_mm256_sllv_epi64(x, _mm256_sub_epi64(_mm256_set1_epi64x(63), *e)),
                             32);
}

/* ratio_prep: y (~ 2^62 / mantissa) and the exponent ed */
RW_AVX2_FN static inline void ratio_prep_v(V64 d, V64 *y, V64 *ed)
{
    const V64 lo32 = _mm256_set1_epi64x(0xFFFFFFFFll);
    V64 e;
    V64 md = mant32_v(d, &e);
    V64 r = _mm256_and_si256(rw_recip_q30_avx2(md), lo32);
    V64 e1 = _mm256_sub_epi64(_mm256_set1_epi64x((long long)1 << 31),
                              _mm256_srli_epi64(_mm256_mul_epu32(md, r), 32));
    *y = _mm256_srli_epi64(_mm256_mul_epu32(r, e1), 30);
    *ed = e;
}

/* ratio_of, mode 0 (rounded down): n 2^q / d, n >= 0, saturated to lim */
RW_AVX2_FN static inline V64 ratio_of_v(V64 y, V64 ed, V64 n, int q, long long lim)
{
    const V64 z = _mm256_setzero_si256(), vl = _mm256_set1_epi64x(lim);
    V64 zero = _mm256_cmpeq_epi64(n, z);
    V64 nn =
        _mm256_or_si256(n, _mm256_and_si256(zero, _mm256_set1_epi64x(1))); /* lg of 1, unused */
    V64 en;
    V64 mn = mant32_v(nn, &en);
    V64 p = _mm256_mul_epu32(mn, y);
    V64 sh = _mm256_sub_epi64(_mm256_add_epi64(en, _mm256_set1_epi64x(q - 62)), ed);
    V64 pos = _mm256_cmpgt_epi64(sh, _mm256_set1_epi64x(-1));
    V64 shp = _mm256_and_si256(sh, pos), shn = _mm256_andnot_si256(pos, _mm256_sub_epi64(z, sh));
    V64 over = _mm256_or_si256(_mm256_cmpgt_epi64(sh, _mm256_set1_epi64x(61)),
                               _mm256_cmpgt_epi64(p, _mm256_srlv_epi64(vl, shp)));
    V64 up = _mm256_blendv_epi8(_mm256_sllv_epi64(p, shp), vl, over);
    V64 dn = min64(_mm256_srlv_epi64(p, shn), vl);
    return _mm256_andnot_si256(zero, _mm256_blendv_epi8(dn, up, pos));
}

/* tensor_px for 4 pixels: M11, M12, M22 (int16 values) and Ku, Kv */
RW_AVX2_FN static inline void tensor4_avx2(V64 jxx, V64 jxy, V64 jyy, V64 bx, V64 by, V64 c, V64 lu,
                                           V64 lvv, V64 out[5])
{
    const V64 z = _mm256_setzero_si256(), one = _mm256_set1_epi64x(1);
    V64 big = _mm256_or_si256(_mm256_or_si256(jxx, jyy), _mm256_or_si256(abs64(jxy), c));
    big = _mm256_or_si256(big, _mm256_or_si256(abs64(bx), abs64(by)));
    V64 sh = max64(_mm256_sub_epi64(lg64(big), _mm256_set1_epi64x(28)), z);
    V64 two2 = _mm256_andnot_si256(_mm256_cmpeq_epi64(sh, z), _mm256_set1_epi64x(2));
    jxx = _mm256_add_epi64(_mm256_srlv_epi64(jxx, sh), two2);
    jyy = _mm256_add_epi64(_mm256_srlv_epi64(jyy, sh), two2);
    c = _mm256_srlv_epi64(c, sh);
    jxy = neg_if(_mm256_srlv_epi64(abs64(jxy), sh), _mm256_cmpgt_epi64(z, jxy));
    bx = neg_if(_mm256_srlv_epi64(abs64(bx), sh), _mm256_cmpgt_epi64(z, bx));
    by = neg_if(_mm256_srlv_epi64(abs64(by), sh), _mm256_cmpgt_epi64(z, by));
    c = max64(c, one);
    V64 jxc = _mm256_add_epi64(jxx, c), jyc = _mm256_add_epi64(jyy, c);
    V64 det = max64(_mm256_sub_epi64(_mm256_mul_epu32(jxc, jyc), _mm256_mul_epi32(jxy, jxy)), one);
    V64 y, ed;
    ratio_prep_v(det, &y, &ed);
    V64 axy = abs64(jxy);
    const long long l30 = (long long)1 << 30;
    V64 a11 = ratio_of_v(y, ed, _mm256_mul_epu32(c, jyc), 30, l30);
    V64 a22 = ratio_of_v(y, ed, _mm256_mul_epu32(c, jxc), 30, l30);
    V64 a12 = ratio_of_v(y, ed, _mm256_mul_epu32(c, axy), 30, l30);
    const V64 k32768 = _mm256_set1_epi64x(32768);
    V64 m11 =
        min64(_mm256_sub_epi64(k32768, _mm256_srli_epi64(a11, 15)), _mm256_set1_epi64x(32767));
    V64 m22 =
        min64(_mm256_sub_epi64(k32768, _mm256_srli_epi64(a22, 15)), _mm256_set1_epi64x(32767));
    V64 m12 = min64(_mm256_srli_epi64(a12, 15), _mm256_set1_epi64x(16384));
    V64 jneg = _mm256_cmpgt_epi64(z, jxy), jpos = _mm256_cmpgt_epi64(jxy, z);
    m12 = neg_if(m12, jneg);
    a12 = neg_if(a12, jpos);
    V64 klu = srai64(_mm256_add_epi64(_mm256_mul_epi32(a11, lu), _mm256_mul_epi32(a12, lvv)), 15);
    V64 klv = srai64(_mm256_add_epi64(_mm256_mul_epi32(a12, lu), _mm256_mul_epi32(a22, lvv)), 15);
    V64 nu = _mm256_sub_epi64(_mm256_mul_epi32(jyc, bx), _mm256_mul_epi32(jxy, by));
    V64 nv = _mm256_sub_epi64(_mm256_mul_epi32(jxc, by), _mm256_mul_epi32(jxy, bx));
    V64 nuneg = _mm256_cmpgt_epi64(z, nu), nvneg = _mm256_cmpgt_epi64(z, nv);
    V64 ku = neg_if(ratio_of_v(y, ed, abs64(nu), 27, RW_HS_K_MAX), nuneg);
    V64 kv = neg_if(ratio_of_v(y, ed, abs64(nv), 27, RW_HS_K_MAX), nvneg);
    const V64 kmax = _mm256_set1_epi64x(RW_HS_K_MAX), kmin = _mm256_set1_epi64x(-RW_HS_K_MAX);
    out[0] = m11;
    out[1] = m12;
    out[2] = m22;
    out[3] = min64(max64(_mm256_sub_epi64(klu, ku), kmin), kmax);
    out[4] = min64(max64(_mm256_sub_epi64(klv, kv), kmin), kmax);
}

/* The low 32 bits of the int64 lanes of a and b: 8 int32, a's first. */
RW_AVX2_FN static inline __m256i pack64_avx2(V64 a, V64 b)
{
    const __m256i sel = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    return _mm256_permute2x128_si256(_mm256_permutevar8x32_epi32(a, sel),
                                     _mm256_permutevar8x32_epi32(b, sel), 0x20);
}

RW_AVX2_FN static inline V64 lo64(__m256i v) /* int32 lanes 0-3 -> int64 */
{
    return _mm256_cvtepi32_epi64(_mm256_castsi256_si128(v));
}

RW_AVX2_FN static inline V64 hi64(__m256i v) /* int32 lanes 4-7 -> int64 */
{
    return _mm256_cvtepi32_epi64(_mm256_extracti128_si256(v, 1));
}

#define HALF64(v) (half ? hi64(v) : lo64(v))

RW_AVX2_FN static inline __m256i ldu16_32(const uint16_t *p)
{
    return _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)p));
}

/* Block b (pixels 8b .. 8b + 7, all with both horizontal neighbours). */
RW_AVX2_FN static void gc_block_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk, int b,
                                     const uint16_t *const *rw, V64 c0, V64 wb, V64 wg, V64 z2)
{
    const rw_hs_level *lv = &s->lv;
    int x = 8 * b;
    size_t o = (size_t)y * s->w;
    const uint16_t *a0 = rw[0], *a1 = rw[1], *a2 = rw[2], *b0 = rw[3], *b1 = rw[4], *b2 = rw[5];
    __m256i a1l = ldu16_32(a1 + x - 1), a1c = ldu16_32(a1 + x), a1r = ldu16_32(a1 + x + 1);
    __m256i b1l = ldu16_32(b1 + x - 1), b1c = ldu16_32(b1 + x), b1r = ldu16_32(b1 + x + 1);
    __m256i a0l = ldu16_32(a0 + x - 1), a0c = ldu16_32(a0 + x), a0r = ldu16_32(a0 + x + 1);
    __m256i a2l = ldu16_32(a2 + x - 1), a2c = ldu16_32(a2 + x), a2r = ldu16_32(a2 + x + 1);
    __m256i b0l = ldu16_32(b0 + x - 1), b0c = ldu16_32(b0 + x), b0r = ldu16_32(b0 + x + 1);
    __m256i b2l = ldu16_32(b2 + x - 1), b2c = ldu16_32(b2 + x), b2r = ldu16_32(b2 + x + 1);
    const __m256i two = _mm256_set1_epi32(2);
    __m256i dxa = _mm256_sub_epi32(a1r, a1l), dxb = _mm256_sub_epi32(b1r, b1l);
    __m256i dya = _mm256_sub_epi32(a2c, a0c), dyb = _mm256_sub_epi32(b2c, b0c);
    __m256i ix = _mm256_srai_epi32(_mm256_add_epi32(_mm256_add_epi32(dxa, dxb), two), 2);
    __m256i iy = _mm256_srai_epi32(_mm256_add_epi32(_mm256_add_epi32(dya, dyb), two), 2);
    __m256i it = _mm256_sub_epi32(b1c, a1c);
    __m256i hxx = _mm256_slli_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_add_epi32(a1r, a1l), _mm256_slli_epi32(a1c, 1)),
                         _mm256_sub_epi32(_mm256_add_epi32(b1r, b1l), _mm256_slli_epi32(b1c, 1))),
        2);
    __m256i hyy = _mm256_slli_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_add_epi32(a2c, a0c), _mm256_slli_epi32(a1c, 1)),
                         _mm256_sub_epi32(_mm256_add_epi32(b2c, b0c), _mm256_slli_epi32(b1c, 1))),
        2);
    __m256i hxy =
        _mm256_add_epi32(_mm256_add_epi32(_mm256_sub_epi32(a2r, a2l), _mm256_sub_epi32(a0l, a0r)),
                         _mm256_add_epi32(_mm256_sub_epi32(b2r, b2l), _mm256_sub_epi32(b0l, b0r)));
    __m256i xt = _mm256_slli_epi32(_mm256_sub_epi32(dxb, dxa), 2);
    __m256i yt = _mm256_slli_epi32(_mm256_sub_epi32(dyb, dya), 2);
    /* |ix|, |iy| < 2^15, |it| < 2^16: the products fit int32 */
    __m256i pxx = _mm256_mullo_epi32(ix, ix), pxy = _mm256_mullo_epi32(ix, iy);
    __m256i pyy = _mm256_mullo_epi32(iy, iy), pxt = _mm256_mullo_epi32(ix, it);
    __m256i pyt = _mm256_mullo_epi32(iy, it);
    __m256i fw = lv->fw ? ldu16_32(lv->fw + o + x) : _mm256_setzero_si256();
    __m256i lu = lv->lu ? _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(lv->lu + o + x)))
                        : _mm256_setzero_si256();
    __m256i lvv = lv->lu ? _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(lv->lv + o + x)))
                         : _mm256_setzero_si256();
    V64 res[2][5];
    for (int half = 0; half < 2; half++) {
        V64 Hxx = HALF64(hxx), Hyy = HALF64(hyy), Hxy = HALF64(hxy), Xt = HALF64(xt),
            Yt = HALF64(yt);
        V64 den =
            _mm256_add_epi64(_mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxx),
                                              _mm256_slli_epi64(_mm256_mul_epi32(Hxy, Hxy), 1)),
                             _mm256_add_epi64(_mm256_mul_epi32(Hyy, Hyy), z2));
        V64 ry, red;
        ratio_prep_v(den, &ry, &red);
        V64 nz = ratio_of_v(ry, red, z2, 16, 65536);
        V64 wn = _mm256_srli_epi64(_mm256_mul_epu32(nz, wg), 12);
        V64 t[5] = {_mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxx), _mm256_mul_epi32(Hxy, Hxy)),
                    _mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxy), _mm256_mul_epi32(Hxy, Hyy)),
                    _mm256_add_epi64(_mm256_mul_epi32(Hxy, Hxy), _mm256_mul_epi32(Hyy, Hyy)),
                    _mm256_add_epi64(_mm256_mul_epi32(Hxx, Xt), _mm256_mul_epi32(Hxy, Yt)),
                    _mm256_add_epi64(_mm256_mul_epi32(Hxy, Xt), _mm256_mul_epi32(Hyy, Yt))};
        __m256i pv[5] = {pxx, pxy, pyy, pxt, pyt};
        V64 j[5];
        for (int k = 0; k < 5; k++)
            j[k] = _mm256_add_epi64(rnd_shr_v(mul64x32(rnd_shr_v(t[k], 8), wn), 16),
                                    rnd_shr_v(_mm256_mul_epi32(HALF64(pv[k]), wb), 14));
        V64 marg = _mm256_add_epi64(
            _mm256_set1_epi64x(2),
            _mm256_srli_epi64(_mm256_add_epi64(wn, _mm256_set1_epi64x(65535)), 16));
        j[0] = _mm256_add_epi64(j[0], marg);
        j[2] = _mm256_add_epi64(j[2], marg);
        V64 c = lv->fw
                    ? _mm256_srli_epi64(
                          _mm256_add_epi64(mul64x32(c0, HALF64(fw)), _mm256_set1_epi64x(16384)), 15)
                    : c0;
        tensor4_avx2(j[0], j[1], j[2], j[3], j[4], c, HALF64(lu), HALF64(lvv), res[half]);
    }
    __m256i m11 = pack64_avx2(res[0][0], res[1][0]), m12 = pack64_avx2(res[0][1], res[1][1]);
    __m256i m22 = pack64_avx2(res[0][2], res[1][2]);
    const __m256i c32768 = _mm256_set1_epi32(32768), m16 = _mm256_set1_epi32(0xFFFF);
    rw_hs_blk *ob = &blk[b];
    _mm256_store_si256((__m256i *)ob->cu,
                       _mm256_or_si256(_mm256_and_si256(_mm256_sub_epi32(m11, c32768), m16),
                                       _mm256_slli_epi32(m12, 16)));
    _mm256_store_si256((__m256i *)ob->cv,
                       _mm256_or_si256(_mm256_and_si256(m12, m16),
                                       _mm256_slli_epi32(_mm256_sub_epi32(m22, c32768), 16)));
    _mm256_store_si256((__m256i *)ob->ku, pack64_avx2(res[0][3], res[1][3]));
    _mm256_store_si256((__m256i *)ob->kv, pack64_avx2(res[0][4], res[1][4]));
}

RW_AVX2_FN void rw_hs_gc_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w, h = s->h;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *rw[6] = {lv->s0 + (size_t)yu * w, lv->s0 + (size_t)y * w,
                             lv->s0 + (size_t)yd * w, lv->s1 + (size_t)yu * w,
                             lv->s1 + (size_t)y * w,  lv->s1 + (size_t)yd * w};
    const V64 c0 = _mm256_set1_epi64x(((int64_t)s->a2 << (2 * s->sh)) >> 2);
    const V64 wb = _mm256_set1_epi64x(s->gc_wb), wg = _mm256_set1_epi64x(s->gc_wg);
    const V64 z2 = _mm256_set1_epi64x(s->gc_z2);
    /* blocks 1 .. whose 8 pixels all have x + 1 < w: the vector kernel;
     * block 0 (x = 0 clamps) and the rest: the plain C (rw_hs_gc_px) */
    int b1 = (w - 1) / 8; /* blocks [1, b1): 8 b + 8 <= w - 1 */
    if (b1 < 1)
        b1 = 1;
    rw_hs_gc_px(s, y, blk, 0, 8 < w ? 8 : w);
    for (int b = 1; b < b1; b++)
        gc_block_avx2(s, y, blk, b, rw, c0, wb, wg, z2);
    if (8 * b1 < w)
        rw_hs_gc_px(s, y, blk, 8 * b1, w);
    for (int x = w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}
#undef HALF64
#undef V64
#endif
