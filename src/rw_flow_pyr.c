/* rw_flow_pyr.c - the pyramid, warping, flow resampling, residual and
 * median kernels of rw_flow.h. Plain C; the loops are written once and
 * compiled for the baseline and, on x86-64, also for AVX2 (same source, same
 * bits); the bicubic warp and the residual's bilinear and linearised rows
 * also have hand-written AVX2 blocks, and the warp's blocks that share their
 * integer displacement and the residual's out-of-frame flags, linearised
 * and bilinear rows NEON ones on AArch64 (rw_flow_pyr_neon.c),
 * giving the same bits (tests/test_flow.c and tests/test_flow_simd.c
 * compare them). */
#include <string.h>

#include "rw_flow.h"
#include "rw_fixed.h"

#include "rw_flow_neon.h" /* the NEON rows (AArch64) */
#include "rw_simd.h"      /* RW_SIMD_X86, RW_AVX2_FN, RW_SIMD_NEON */
#if RW_SIMD_X86
#include <immintrin.h>
#endif

void rw_flow_decimate(const uint16_t *s, int w, int h, uint8_t *dst)
{
    int dw = (w + 1) / 2, dh = (h + 1) / 2;
    for (int y = 0; y < dh; y++) {
        const uint16_t *r = s + (size_t)(2 * y) * w;
        uint8_t *o = dst + (size_t)y * dw;
        for (int x = 0; x < dw; x++)
            o[x] = (uint8_t)((r[2 * x] + 128) >> 8);
    }
}

/* Cubic-convolution weights (Keys, a = -1/2) of taps -1, 0, 1, 2 for the
 * fraction f (Q10), in Q14, summing to exactly 2^14:
 *   w-1 = (-f^3 + 2f^2 - f)/2, w0 = (3f^3 - 5f^2 + 2)/2,
 *   w1 = (-3f^3 + 4f^2 + f)/2,  w2 = (f^3 - f^2)/2.
 * In Q30 (f in Q10) the numerators factor so that they fit 32 bits:
 *   -f^3 + 2^11 f^2 - 2^20 f = -f (2^10 - f)^2      (|.| < 2^30)
 *   f^3 - 2^10 f^2 = f^2 (f - 2^10)                  (|.| < 2^30)
 *   -3 f^3 + 2^12 f^2 + 2^20 f = f (2^20 + 2^12 f - 3 f^2), >= 0 and
 *     below 2^31 - 2^16 for f <= 1023, so unsigned with the rounding;
 * to Q14 with /2 folded in: (n + 2^16) >> 17, floor (arithmetic shift). */
static inline void cubic_w(int32_t f, int32_t *w)
{
    int32_t g = 1024 - f;
    int32_t a = (-f * (g * g) + 65536) >> 17;
    int32_t d = ((f * f) * (f - 1024) + 65536) >> 17;
    int32_t c =
        (int32_t)(((uint32_t)f * (uint32_t)(1048576 + 4096 * f - 3 * f * f) + 65536u) >> 17);
    w[0] = a;
    w[2] = c;
    w[3] = d;
    w[1] = 16384 - a - c - d;
}

/* Bicubic sample (cubic convolution, clamped taps), Q8 in and out: rows
 * first (Q8 x Q14 -> rounded to Q8, |sum| < 65535 * 1.25 * 2^14 < 2^31),
 * then the column; saturated to uint16. Where all 16 taps are inside
 * (1 <= xi <= w - 3, 1 <= yi <= h - 3) they are read without clamping. */
static RW_ALWAYS_INLINE void warp_px(const uint16_t *s0, const uint16_t *s1, const int16_t *u0,
                                     const int16_t *v0, int w, int h, int x, int y, uint16_t *s1w,
                                     uint8_t *oob)
{
    const int32_t xmax = (int32_t)(w - 1) << 10, ymax = (int32_t)(h - 1) << 10;
    size_t i = (size_t)y * w + x;
    int32_t sx = ((int32_t)x << 10) + u0[i], sy = ((int32_t)y << 10) + v0[i];
    if (sx < 0 || sy < 0 || sx > xmax || sy > ymax) {
        s1w[i] = s0[i];
        oob[i] = 1;
        return;
    }
    int xi = sx >> 10, yi = sy >> 10;
    int32_t wx[4], wy[4];
    cubic_w(sx & 1023, wx);
    cubic_w(sy & 1023, wy);
    int32_t acc = 0;
    if (xi >= 1 && xi <= w - 3 && yi >= 1 && yi <= h - 3) {
        const uint16_t *r = s1 + (size_t)(yi - 1) * w + (xi - 1);
        for (int j = 0; j < 4; j++, r += w) {
            int32_t row = (r[0] * wx[0] + r[1] * wx[1] + r[2] * wx[2] + r[3] * wx[3] + 8192) >> 14;
            acc += row * wy[j];
        }
    } else {
        int xs[4];
        for (int k = 0; k < 4; k++)
            xs[k] = rw_clampi(xi - 1 + k, 0, w - 1);
        for (int j = 0; j < 4; j++) {
            const uint16_t *r = s1 + (size_t)rw_clampi(yi - 1 + j, 0, h - 1) * w;
            int32_t row = (r[xs[0]] * wx[0] + r[xs[1]] * wx[1] + r[xs[2]] * wx[2] +
                           r[xs[3]] * wx[3] + 8192) >>
                          14;
            acc += row * wy[j];
        }
    }
    int32_t v = (acc + 8192) >> 14;
    s1w[i] = (uint16_t)(v < 0 ? 0 : (v > 65535 ? 65535 : v));
    oob[i] = 0;
}

static void warp_c(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                   int w, int h, uint16_t *s1w, uint8_t *oob)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            warp_px(s0, s1, u0, v0, w, h, x, y, s1w, oob);
}

#if RW_SIMD_X86
/* The cubic weights of cubic_w for 8 fractions (the same integer
 * expressions: 32-bit products, arithmetic shifts; c unsigned). */
RW_AVX2_FN static inline void cubic_w8(__m256i f, __m256i *w)
{
    const __m256i r = _mm256_set1_epi32(65536);
    __m256i g = _mm256_sub_epi32(_mm256_set1_epi32(1024), f);
    __m256i a = _mm256_srai_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_setzero_si256(),
                                          _mm256_mullo_epi32(f, _mm256_mullo_epi32(g, g))),
                         r),
        17);
    __m256i ff = _mm256_mullo_epi32(f, f);
    __m256i d = _mm256_srai_epi32(
        _mm256_add_epi32(_mm256_mullo_epi32(ff, _mm256_sub_epi32(f, _mm256_set1_epi32(1024))), r),
        17);
    __m256i q =
        _mm256_sub_epi32(_mm256_add_epi32(_mm256_set1_epi32(1048576), _mm256_slli_epi32(f, 12)),
                         _mm256_mullo_epi32(_mm256_set1_epi32(3), ff));
    __m256i c = _mm256_srli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(f, q), r), 17);
    w[0] = a;
    w[2] = c;
    w[3] = d;
    w[1] = _mm256_sub_epi32(_mm256_sub_epi32(_mm256_sub_epi32(_mm256_set1_epi32(16384), a), c), d);
}

/* acc + wy times one row of 8 pixels' 4 taps, the taps as uint16 pairs
 * (t0, t1) in p01 and (t2, t3) in p23 per 32-bit lane: two pmaddwd of the
 * taps as int16 p - 2^15 (xor 0x8000) with the weight pairs w01, w23 (each
 * weight fits int16: -1200 .. 16384); the weights sum to 2^14, so adding
 * 2^15 2^14 = 2^29 gives warp_px's row sum exactly (|.| < 2^31). */
RW_AVX2_FN static inline __m256i warp_row8(__m256i acc, __m256i p01, __m256i p23, __m256i w01,
                                           __m256i w23, __m256i wy)
{
    const __m256i flip = _mm256_set1_epi32((int)0x80008000u);
    __m256i row = _mm256_add_epi32(_mm256_madd_epi16(_mm256_xor_si256(p01, flip), w01),
                                   _mm256_madd_epi16(_mm256_xor_si256(p23, flip), w23));
    row = _mm256_srai_epi32(_mm256_add_epi32(row, _mm256_set1_epi32((1 << 29) + 8192)), 14);
    return _mm256_add_epi32(acc, _mm256_mullo_epi32(row, wy));
}

/* The sample positions (x + u, y + v) of pixels x .. x + 7 of row y, Q10,
 * from the flow rows ur, vr (AVX2 kernels below). */
RW_AVX2_FN static inline void pos8(int x, int y, const int16_t *ur, const int16_t *vr, __m256i *sx,
                                   __m256i *sy)
{
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    *sx = _mm256_add_epi32(
        _mm256_slli_epi32(_mm256_add_epi32(_mm256_set1_epi32(x), lane), 10),
        _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(ur + x))));
    *sy = _mm256_add_epi32(
        _mm256_set1_epi32(y << 10),
        _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(vr + x))));
}

/* 8 pixels at a time where all 8 are inside with all taps unclamped: the
 * taps by 32-bit gathers (two uint16 each), the same sums as warp_px in
 * 32-bit lanes; every other block (and the row's tail) pixel by pixel. */
RW_AVX2_FN static void warp_avx2(const uint16_t *s0, const uint16_t *s1, const int16_t *u0,
                                 const int16_t *v0, int w, int h, uint16_t *s1w, uint8_t *oob)
{
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256i one = _mm256_set1_epi32(1), lo16 = _mm256_set1_epi32(0xFFFF);
    const __m256i xhi = _mm256_set1_epi32(w - 3), yhi = _mm256_set1_epi32(h - 3);
    const __m256i wv = _mm256_set1_epi32(w), rnd = _mm256_set1_epi32(8192);
    const int *base = (const int *)(const void *)s1;
    for (int y = 0; y < h; y++) {
        int x = 0;
        for (; x + 8 <= w; x += 8) {
            size_t i = (size_t)y * w + x;
            __m256i sx, sy;
            pos8(x, y, u0 + (size_t)y * w, v0 + (size_t)y * w, &sx, &sy);
            __m256i xi = _mm256_srai_epi32(sx, 10), yi = _mm256_srai_epi32(sy, 10);
            /* inside with unclamped taps: 1 <= xi <= w - 3, 1 <= yi <= h - 3 (then
             * sx, sy are inside the frame too) */
            __m256i bad = _mm256_or_si256(
                _mm256_or_si256(_mm256_cmpgt_epi32(one, xi), _mm256_cmpgt_epi32(xi, xhi)),
                _mm256_or_si256(_mm256_cmpgt_epi32(one, yi), _mm256_cmpgt_epi32(yi, yhi)));
            if (!_mm256_testz_si256(bad, bad)) {
                for (int k = 0; k < 8; k++)
                    warp_px(s0, s1, u0, v0, w, h, x + k, y, s1w, oob);
                continue;
            }
            __m256i wx[4], wy[4];
            cubic_w8(_mm256_and_si256(sx, _mm256_set1_epi32(1023)), wx);
            cubic_w8(_mm256_and_si256(sy, _mm256_set1_epi32(1023)), wy);
            /* index of tap (-1, -1) in uint16 units */
            __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(yi, one), wv),
                                           _mm256_sub_epi32(xi, one));
            /* the weight pairs (w0, w1), (w2, w3) of warp_row8 */
            __m256i w01 =
                _mm256_or_si256(_mm256_and_si256(wx[0], lo16), _mm256_slli_epi32(wx[1], 16));
            __m256i w23 =
                _mm256_or_si256(_mm256_and_si256(wx[2], lo16), _mm256_slli_epi32(wx[3], 16));
            __m256i acc = _mm256_setzero_si256();
            /* Where the 8 pixels share the integer parts of (u, v) (a smooth
             * flow: most blocks), their taps are consecutive: tap t of pixel
             * k is r[k + t], so 4 unaligned loads per row and unpacks give
             * the pairs, no gather (a gather costs about a cycle per
             * element here). */
            __m256i rel = _mm256_sub_epi32(idx, lane);
            __m256i same =
                _mm256_cmpeq_epi32(rel, _mm256_permutevar8x32_epi32(rel, _mm256_setzero_si256()));
            if (_mm256_movemask_epi8(same) == -1) {
                const uint16_t *r = s1 + (size_t)_mm256_cvtsi256_si32(idx);
                for (int j = 0; j < 4; j++, r += w) {
                    __m128i q0 = _mm_loadu_si128((const __m128i *)r),
                            q1 = _mm_loadu_si128((const __m128i *)(r + 1));
                    __m128i q2 = _mm_loadu_si128((const __m128i *)(r + 2)),
                            q3 = _mm_loadu_si128((const __m128i *)(r + 3));
                    acc = warp_row8(
                        acc,
                        _mm256_set_m128i(_mm_unpackhi_epi16(q0, q1), _mm_unpacklo_epi16(q0, q1)),
                        _mm256_set_m128i(_mm_unpackhi_epi16(q2, q3), _mm_unpacklo_epi16(q2, q3)),
                        w01, w23, wy[j]);
                }
            } else {
                for (int j = 0; j < 4; j++) {
                    acc = warp_row8(acc, _mm256_i32gather_epi32(base, idx, 2),
                                    _mm256_i32gather_epi32(
                                        base, _mm256_add_epi32(idx, _mm256_set1_epi32(2)), 2),
                                    w01, w23, wy[j]);
                    idx = _mm256_add_epi32(idx, wv);
                }
            }
            __m256i v = _mm256_srai_epi32(_mm256_add_epi32(acc, rnd), 14);
            /* saturate to 0..65535 and narrow (packus works per 128-bit half) */
            __m256i pk = _mm256_permute4x64_epi64(_mm256_packus_epi32(v, v), 0x08);
            _mm_storeu_si128((__m128i *)(s1w + i), _mm256_castsi256_si128(pk));
            memset(oob + i, 0, 8);
        }
        for (; x < w; x++)
            warp_px(s0, s1, u0, v0, w, h, x, y, s1w, oob);
    }
}
#endif

/* |frame 1 at (x + u, y + v) - frame 0| for the confidence, Q8: bilinear
 * (warped paths), or linearised at the unwarped frame 1 (the classic
 * streaming path: It + Ix u + Iy v with the derivatives of rw_hs.h, no
 * resampling). oob = 1 where x + u leaves the frame. */
static RW_ALWAYS_INLINE uint16_t abs_res(int32_t r)
{
    r = r < 0 ? -r : r;
    return (uint16_t)(r > 65535 ? 65535 : r);
}

/* The bilinear residual of pixel x of a row (inside: sx, sy >= 0, sx <=
 * xmax, sy <= ymax). */
static RW_ALWAYS_INLINE uint16_t bilin_px(const uint16_t *s1, const uint16_t *a, const int16_t *ur,
                                          const int16_t *vr, int w, int h, int x, int32_t sy0)
{
    int32_t sx = ((int32_t)x << 10) + ur[x], sy = sy0 + vr[x];
    int xi = sx >> 10, yi = sy >> 10, fx = sx & 1023, fy = sy & 1023;
    int xj = xi < w - 1 ? xi + 1 : xi, yj = yi < h - 1 ? yi + 1 : yi;
    const uint16_t *ra = s1 + (size_t)yi * w, *rb = s1 + (size_t)yj * w;
    int32_t p = (ra[xi] * (1024 - fx) + ra[xj] * fx + 512) >> 10;
    int32_t q = (rb[xi] * (1024 - fx) + rb[xj] * fx + 512) >> 10;
    return abs_res(((p * (1024 - fy) + q * fy + 512) >> 10) - a[x]);
}

#if RW_SIMD_X86
/* bilin_px for blocks of 8 pixels of row y whose 4 taps are all inside
 * (0 <= xi <= w - 2, 0 <= yi <= h - 2): the tap pairs (xi, xi + 1) of the
 * two rows by 32-bit gathers, and (l (1024 - f) + r f + 512) >> 10 written
 * as l + (((r - l) f + 512) >> 10), the same integer (l 1024 is a multiple
 * of 1024); blocks with a tap outside pixel by pixel. Returns the pixels
 * done (the rest, fewer than 8, are the caller's). */
RW_AVX2_FN static int bilin_run_avx2(const uint16_t *s1, const uint16_t *a, const int16_t *ur,
                                     const int16_t *vr, const uint8_t *ob, int w, int h, int y,
                                     uint16_t *o)
{
    const __m256i m16 = _mm256_set1_epi32(0xFFFF);
    const __m256i f1023 = _mm256_set1_epi32(1023), half = _mm256_set1_epi32(512);
    const __m256i xlim = _mm256_set1_epi32(w - 2), ylim = _mm256_set1_epi32(h - 2);
    const __m256i vw = _mm256_set1_epi32(w);
    int x = 0;
    for (; x + 8 <= w; x += 8) {
        __m256i sx, sy;
        pos8(x, y, ur, vr, &sx, &sy);
        __m256i xi = _mm256_srai_epi32(sx, 10), yi = _mm256_srai_epi32(sy, 10);
        __m256i bad = _mm256_or_si256(
            _mm256_or_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), sx),
                            _mm256_cmpgt_epi32(_mm256_setzero_si256(), sy)),
            _mm256_or_si256(_mm256_cmpgt_epi32(xi, xlim), _mm256_cmpgt_epi32(yi, ylim)));
        if (!_mm256_testz_si256(bad, bad)) {
            for (int k = x; k < x + 8; k++)
                o[k] = ob[k] ? 0 : bilin_px(s1, a, ur, vr, w, h, k, y << 10);
            continue;
        }
        __m256i fx = _mm256_and_si256(sx, f1023), fy = _mm256_and_si256(sy, f1023);
        __m256i ia = _mm256_add_epi32(_mm256_mullo_epi32(yi, vw), xi);
        __m256i ga = _mm256_i32gather_epi32((const int *)(const void *)s1, ia, 2);
        __m256i gb =
            _mm256_i32gather_epi32((const int *)(const void *)s1, _mm256_add_epi32(ia, vw), 2);
        __m256i la = _mm256_and_si256(ga, m16), ra = _mm256_srli_epi32(ga, 16);
        __m256i lb = _mm256_and_si256(gb, m16), rb = _mm256_srli_epi32(gb, 16);
        __m256i p = _mm256_add_epi32(
            la, _mm256_srai_epi32(
                    _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(ra, la), fx), half), 10));
        __m256i q = _mm256_add_epi32(
            lb, _mm256_srai_epi32(
                    _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(rb, lb), fx), half), 10));
        __m256i r = _mm256_add_epi32(
            p, _mm256_srai_epi32(
                   _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(q, p), fy), half), 10));
        r = _mm256_abs_epi32(_mm256_sub_epi32(
            r, _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(a + x)))));
        r = _mm256_min_epi32(r, m16);
        _mm_storeu_si128(
            (__m128i *)(void *)(o + x),
            _mm_packus_epi32(_mm256_castsi256_si128(r), _mm256_extracti128_si256(r, 1)));
    }
    return x;
}
#endif

#if RW_SIMD_X86
/* The oob flags of row y for blocks of 8 pixels (residual_body's test);
 * returns the first pixel of the rest. */
RW_AVX2_FN static int oob_run_avx2(const int16_t *ur, const int16_t *vr, int w, int y, int32_t xmax,
                                   int32_t ymax, uint8_t *ob)
{
    const __m256i zero = _mm256_setzero_si256();
    const __m256i vxmax = _mm256_set1_epi32(xmax), vymax = _mm256_set1_epi32(ymax);
    int x = 0;
    for (; x + 8 <= w; x += 8) {
        __m256i sx, sy;
        pos8(x, y, ur, vr, &sx, &sy);
        __m256i bad = _mm256_or_si256(
            _mm256_or_si256(_mm256_cmpgt_epi32(zero, sx), _mm256_cmpgt_epi32(zero, sy)),
            _mm256_or_si256(_mm256_cmpgt_epi32(sx, vxmax), _mm256_cmpgt_epi32(sy, vymax)));
        __m256i m8 = _mm256_packs_epi16(_mm256_packs_epi32(bad, bad), zero);
        uint64_t f = (uint64_t)(uint32_t)_mm256_extract_epi32(m8, 0) |
                     ((uint64_t)(uint32_t)_mm256_extract_epi32(m8, 4) << 32);
        f &= 0x0101010101010101ull;
        memcpy(ob + x, &f, 8);
    }
    return x;
}

/* The linearised residual of row y's interior in blocks of 8 pixels from
 * x = 1 (the same int32 expressions as residual_body: |Ix u + Iy v| <
 * 2^31); returns the first pixel of the rest. */
RW_AVX2_FN static int lin_run_avx2(const uint16_t *a, const uint16_t *b, const uint16_t *au,
                                   const uint16_t *ad, const uint16_t *bu, const uint16_t *bd,
                                   const int16_t *ur, const int16_t *vr, int w, uint16_t *o)
{
#define U16(p) _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(p)))
#define S16(p) _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(p)))
    const __m256i two = _mm256_set1_epi32(2), half = _mm256_set1_epi32(512);
    const __m256i m16 = _mm256_set1_epi32(0xFFFF);
    int k = 1;
    for (; k + 9 <= w; k += 8) {
        __m256i ix = _mm256_srai_epi32(
            _mm256_add_epi32(_mm256_add_epi32(_mm256_sub_epi32(U16(a + k + 1), U16(a + k - 1)),
                                              _mm256_sub_epi32(U16(b + k + 1), U16(b + k - 1))),
                             two),
            2);
        __m256i iy = _mm256_srai_epi32(
            _mm256_add_epi32(_mm256_add_epi32(_mm256_sub_epi32(U16(ad + k), U16(au + k)),
                                              _mm256_sub_epi32(U16(bd + k), U16(bu + k))),
                             two),
            2);
        __m256i lin = _mm256_add_epi32(_mm256_add_epi32(_mm256_mullo_epi32(ix, S16(ur + k)),
                                                        _mm256_mullo_epi32(iy, S16(vr + k))),
                                       half);
        __m256i r =
            _mm256_add_epi32(_mm256_sub_epi32(U16(b + k), U16(a + k)), _mm256_srai_epi32(lin, 10));
        r = _mm256_min_epi32(_mm256_abs_epi32(r), m16);
        _mm_storeu_si128(
            (__m128i *)(void *)(o + k),
            _mm_packus_epi32(_mm256_castsi256_si128(r), _mm256_extracti128_si256(r, 1)));
    }
    return k;
#undef U16
#undef S16
}
#endif

/* Rows y0 .. y1 - 1 (each reads its own row of u, v and the frames' rows
 * around it: row bands may run at the same time); isa: 0 the plain C, 1
 * with the AVX2 blocks, 2 with the NEON ones. */
static RW_ALWAYS_INLINE void residual_body(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                                           const int16_t *v, int w, int h, int linear,
                                           uint16_t *res, uint8_t *oob, int isa, int y0, int y1)
{
    (void)isa;
    const int32_t xmax = (int32_t)(w - 1) << 10, ymax = (int32_t)(h - 1) << 10;
    for (int y = y0; y < y1; y++) {
        const uint16_t *a = s0 + (size_t)y * w, *b = s1 + (size_t)y * w;
        const uint16_t *au = s0 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const uint16_t *ad = s0 + (size_t)(y < h - 1 ? y + 1 : h - 1) * w;
        const uint16_t *bu = s1 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const uint16_t *bd = s1 + (size_t)(y < h - 1 ? y + 1 : h - 1) * w;
        const int16_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        uint16_t *o = res + (size_t)y * w;
        uint8_t *ob = oob + (size_t)y * w;
        int32_t sy0 = (int32_t)y << 10;
        int x0 = 0, lx = 1;
#if RW_SIMD_X86
        if (isa == 1) {
            x0 = oob_run_avx2(ur, vr, w, y, xmax, ymax, ob);
            if (linear)
                lx = lin_run_avx2(a, b, au, ad, bu, bd, ur, vr, w, o);
        }
#endif
#if RW_SIMD_NEON
        if (isa == 2) {
            x0 = rw_flow_oob_run_neon(ur, vr, w, y, xmax, ymax, ob);
            if (linear)
                lx = rw_flow_lin_run_neon(a, b, au, ad, bu, bd, ur, vr, w, o);
        }
#endif
        for (int x = x0; x < w; x++) {
            int32_t sx = ((int32_t)x << 10) + ur[x], sy = sy0 + vr[x];
            ob[x] = (uint8_t)(sx < 0 || sy < 0 || sx > xmax || sy > ymax);
        }
        if (linear) {
            /* It + Ix u + Iy v, the derivatives of rw_hs.h (Q8); the
             * interior without clamps, so that it vectorises (from lx: the
             * AVX2 or NEON blocks did the pixels before it) */
            for (int x = 0; x < w; x++) {
                if (x == 1 && w > 2) {
                    for (x = lx; x < w - 1; x++) {
                        int32_t ix = (a[x + 1] - a[x - 1] + b[x + 1] - b[x - 1] + 2) >> 2;
                        int32_t iy = (ad[x] - au[x] + bd[x] - bu[x] + 2) >> 2;
                        o[x] = abs_res(b[x] - a[x] + ((ix * ur[x] + iy * vr[x] + 512) >> 10));
                    }
                }
                int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
                int32_t ix = (a[xr] - a[xl] + b[xr] - b[xl] + 2) >> 2;
                int32_t iy = (ad[x] - au[x] + bd[x] - bu[x] + 2) >> 2;
                o[x] = abs_res(b[x] - a[x] + ((ix * ur[x] + iy * vr[x] + 512) >> 10));
            }
            continue;
        }
        int x = 0;
#if RW_SIMD_X86
        if (isa == 1)
            x = bilin_run_avx2(s1, a, ur, vr, ob, w, h, y, o);
#endif
#if RW_SIMD_NEON
        if (isa == 2) /* blocks with a tap outside pixel by pixel */
            for (; x + 8 <= w; x += 8)
                if (!rw_flow_bilin8_neon(s1, a, ur, vr, w, h, y, x, o))
                    for (int k = x; k < x + 8; k++)
                        o[k] = ob[k] ? 0 : bilin_px(s1, a, ur, vr, w, h, k, sy0);
#endif
        for (; x < w; x++)
            o[x] = ob[x] ? 0 : bilin_px(s1, a, ur, vr, w, h, x, sy0);
    }
}

static void residual_c(const uint16_t *s0, const uint16_t *s1, const int16_t *u, const int16_t *v,
                       int w, int h, int linear, uint16_t *res, uint8_t *oob, int y0, int y1)
{
    residual_body(s0, s1, u, v, w, h, linear, res, oob, 0, y0, y1);
}

#if RW_SIMD_X86
RW_AVX2_FN static void residual_avx2(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                                     const int16_t *v, int w, int h, int linear, uint16_t *res,
                                     uint8_t *oob, int y0, int y1)
{
    residual_body(s0, s1, u, v, w, h, linear, res, oob, 1, y0, y1);
}
#endif

#if RW_SIMD_NEON
static void residual_neon(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                          const int16_t *v, int w, int h, int linear, uint16_t *res, uint8_t *oob,
                          int y0, int y1)
{
    residual_body(s0, s1, u, v, w, h, linear, res, oob, 2, y0, y1);
}
#endif

#if RW_SIMD_X86
static int have_avx2(void)
{
    return __builtin_cpu_supports("avx2") ? 1 : 0;
}
#endif

#if RW_SIMD_NEON
/* Blocks of 8 pixels by the NEON kernel where their taps are inside and
 * consecutive, every other block (and the row's tail) pixel by pixel. */
static void warp_neon(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                      int w, int h, uint16_t *s1w, uint8_t *oob)
{
    for (int y = 0; y < h; y++) {
        size_t o = (size_t)y * w;
        int x = 0;
        for (; x + 8 <= w; x += 8) {
            if (rw_flow_warp8_neon(s1, u0 + o, v0 + o, w, h, y, x, s1w + o + x)) {
                memset(oob + o + x, 0, 8);
                continue;
            }
            for (int k = 0; k < 8; k++)
                warp_px(s0, s1, u0, v0, w, h, x + k, y, s1w, oob);
        }
        for (; x < w; x++)
            warp_px(s0, s1, u0, v0, w, h, x, y, s1w, oob);
    }
}
#endif

void rw_flow_warp(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                  int w, int h, uint16_t *s1w, uint8_t *oob, int simd)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        warp_avx2(s0, s1, u0, v0, w, h, s1w, oob);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (simd && rw_simd_have_neon()) {
        warp_neon(s0, s1, u0, v0, w, h, s1w, oob);
        return;
    }
#endif
    (void)simd;
    warp_c(s0, s1, u0, v0, w, h, s1w, oob);
}

/* One output row from coarse rows ra, rb (the same row for even y). */
static RW_ALWAYS_INLINE void upsample_row(const int16_t *ra, const int16_t *rb, int odd_y, int w,
                                          int16_t *o, int fw)
{
    /* pairs (2k, 2k + 1) whose taps k, k + 1 are inside: no clamps (the
     * loop vectorises); the rest below, clamped */
    int kin = (fw - 1) / 2 < w - 1 ? (fw - 1) / 2 : w - 1, k = 0;
    if (!odd_y)
        for (; k < kin; k++) {
            o[2 * k] = rw_sat16(2 * ra[k]);
            o[2 * k + 1] = rw_sat16(ra[k] + ra[k + 1]);
        }
    else
        for (; k < kin; k++) {
            o[2 * k] = rw_sat16(ra[k] + rb[k]);
            o[2 * k + 1] = rw_sat16((ra[k] + ra[k + 1] + rb[k] + rb[k + 1] + 1) >> 1);
        }
    for (int x = 2 * k; x < fw; x++) {
        int xa = x >> 1, xb = (x + 1) >> 1;
        if (xa > w - 1)
            xa = w - 1;
        if (xb > w - 1)
            xb = w - 1;
        int32_t v;
        if (!odd_y)
            v = (x & 1) ? ra[xa] + ra[xb] : 2 * ra[xa];
        else
            v = (x & 1) ? (ra[xa] + ra[xb] + rb[xa] + rb[xb] + 1) >> 1 : ra[xa] + rb[xa];
        o[x] = rw_sat16(v);
    }
}

void rw_flow_residual(const uint16_t *s0, const uint16_t *s1, const int16_t *u, const int16_t *v,
                      int w, int h, int linear, uint16_t *res, uint8_t *oob, int simd)
{
    rw_flow_residual_rows(s0, s1, u, v, w, h, linear, res, oob, simd, 0, h);
}

void rw_flow_residual_rows(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                           const int16_t *v, int w, int h, int linear, uint16_t *res, uint8_t *oob,
                           int simd, int y0, int y1)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        residual_avx2(s0, s1, u, v, w, h, linear, res, oob, y0, y1);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (simd && rw_simd_have_neon()) {
        residual_neon(s0, s1, u, v, w, h, linear, res, oob, y0, y1);
        return;
    }
#endif
    (void)simd;
    residual_c(s0, s1, u, v, w, h, linear, res, oob, y0, y1);
}

static RW_ALWAYS_INLINE void upsample_body(const int16_t *u, int w, int h, int16_t *fu, int fw,
                                           int fh)
{
    for (int y = 0; y < fh; y++) {
        int ya = rw_clampi(y >> 1, 0, h - 1), yb = rw_clampi((y + 1) >> 1, 0, h - 1);
        upsample_row(u + (size_t)ya * w, u + (size_t)yb * w, y & 1, w, fu + (size_t)y * fw, fw);
    }
}

RW_SIMD_PAIR(upsample, (const int16_t *u, int w, int h, int16_t *fu, int fw, int fh),
             (u, w, h, fu, fw, fh))

void rw_flow_upsample(const int16_t *u, int w, int h, int16_t *fu, int fw, int fh)
{
#if RW_SIMD_X86
    RW_SIMD_CALL(have_avx2(), upsample, (u, w, h, fu, fw, fh));
#else
    upsample_c(u, w, h, fu, fw, fh);
#endif
}

#define SORT2(a, b)                                                                                \
    do {                                                                                           \
        int16_t lo_ = a < b ? a : b, hi_ = a < b ? b : a;                                          \
        a = lo_;                                                                                   \
        b = hi_;                                                                                   \
    } while (0)

/* Median of 9 by the classic 19-exchange network (Paeth), on scalars so the
 * row loop vectorises. */
static RW_ALWAYS_INLINE int16_t med9(int16_t p0, int16_t p1, int16_t p2, int16_t p3, int16_t p4,
                                     int16_t p5, int16_t p6, int16_t p7, int16_t p8)
{
    SORT2(p1, p2);
    SORT2(p4, p5);
    SORT2(p7, p8);
    SORT2(p0, p1);
    SORT2(p3, p4);
    SORT2(p6, p7);
    SORT2(p1, p2);
    SORT2(p4, p5);
    SORT2(p7, p8);
    SORT2(p0, p3);
    SORT2(p5, p8);
    SORT2(p4, p7);
    SORT2(p3, p6);
    SORT2(p1, p4);
    SORT2(p2, p5);
    SORT2(p4, p7);
    SORT2(p4, p2);
    SORT2(p6, p4);
    SORT2(p4, p2);
    return p4;
}

static RW_ALWAYS_INLINE void median_body(const int16_t *src, int16_t *dst, int w, int h)
{
    for (int y = 0; y < h; y++) {
        const int16_t *ru = src + (size_t)rw_clampi(y - 1, 0, h - 1) * w;
        const int16_t *rc = src + (size_t)y * w;
        const int16_t *rd = src + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        int16_t *o = dst + (size_t)y * w;
        if (w < 3) {
            for (int x = 0; x < w; x++) {
                int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
                o[x] = med9(ru[xl], ru[x], ru[xr], rc[xl], rc[x], rc[xr], rd[xl], rd[x], rd[xr]);
            }
            continue;
        }
        o[0] = med9(ru[0], ru[0], ru[1], rc[0], rc[0], rc[1], rd[0], rd[0], rd[1]);
        for (int x = 1; x < w - 1; x++)
            o[x] = med9(ru[x - 1], ru[x], ru[x + 1], rc[x - 1], rc[x], rc[x + 1], rd[x - 1], rd[x],
                        rd[x + 1]);
        int e = w - 1;
        o[e] = med9(ru[e - 1], ru[e], ru[e], rc[e - 1], rc[e], rc[e], rd[e - 1], rd[e], rd[e]);
    }
}

static void median_c(const int16_t *src, int16_t *dst, int w, int h)
{
    median_body(src, dst, w, h);
}

#if RW_SIMD_X86
RW_AVX2_FN static void median_avx2(const int16_t *src, int16_t *dst, int w, int h)
{
    median_body(src, dst, w, h);
}
#endif

void rw_flow_median3(const int16_t *src, int16_t *dst, int w, int h, int simd)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        median_avx2(src, dst, w, h);
        return;
    }
#endif
    (void)simd;
    median_c(src, dst, w, h);
}
