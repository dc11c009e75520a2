/* texture.h - the fine, periodic surface texture (one tile, mipmapped) that
 * the render advects with the water.
 *
 * Eight 8-bit channels per texel, packed in a uint64 (channel c in byte c),
 * so that one bilinear fetch returns all of them:
 *   0, 1  wind chop, short band (0.35-0.9 m): a quadrature pair of its slope
 *         along the camera's horizontal viewing direction; a cos(w t) + b
 *         sin(w t) is the band travelling along the wind at w / k
 *   2, 3  wind chop, long band (0.9-2.5 m), the same
 *   4     foam structure: a reticulated (cellular) pattern, equalised so its
 *         values are uniform in 0..255; foam of coverage F shows where the
 *         value exceeds 255 (1 - F), so F is the covered fraction
 *   5, 6  two independent smooth noises (0.3-1.2 m), combined in time as
 *         n5 cos(w t) + n6 sin(w t): texture that decorrelates in ~1 s
 *   7     fine turbulent structure (0.1-0.6 m) for the rollers' whitewater
 * Chop and noise channels are 128 + 40 x (value / its RMS). The tile is 2^n
 * texels of texel_m metres, periodic; level l of the mip chain is the 2x2
 * box average of level l-1. */
#ifndef SURF_TEXTURE_H
#define SURF_TEXTURE_H

#include <math.h>
#include <stdint.h>

#define SF_TEX_LEVELS_MAX 12

typedef struct {
    int log2n, levels;
    double texel_m;
    uint64_t *lev[SF_TEX_LEVELS_MAX];
    uint64_t *lvp
        [SF_TEX_LEVELS_MAX]; /* the same with each row followed by a copy of its first texel (stride n + 1) */
    uint32_t *rowoff[SF_TEX_LEVELS_MAX]; /* row j's offset in lvp, j (n + 1) */
    uint32_t mask[SF_TEX_LEVELS_MAX];    /* n - 1 */
    float foam_sd[SF_TEX_LEVELS_MAX];    /* standard deviation of channel 4 (0..1) per level */
    float chop_k[2];                     /* mean wavenumber of each chop band, rad/m */
} sf_tex;

/* chop_dir: unit vector (ground x, y) the chop travels along; view: unit
 * horizontal viewing direction of the camera. */
void sf_tex_make(sf_tex *t, int log2n, double texel_m, uint64_t seed, double chop_dx,
                 double chop_dy, double view_x, double view_y);
/* The beach's tile: 0 grain (0.1-0.5 m), 1 patches (1.5-5 m), 2 ripples
 * (0.5-1.5 m, one direction), 3 blotches (0.8-3 m; looked up again at an
 * eighth of the scale, 6-24 m, for the large mottling), 4-7 unused. */
void sf_sand_make(sf_tex *t, int log2n, double texel_m, uint64_t seed);
void sf_tex_free(sf_tex *t);

#if defined(__GNUC__)
#define SF_INLINE static inline __attribute__((always_inline))
#else
#define SF_INLINE static inline
#endif

/* (a (256 - f) + b f) / 256 on each of the eight bytes (16-bit lanes, so
 * the products cannot carry into the next channel) */
SF_INLINE uint64_t sf_lerp8(uint64_t a, uint64_t b, uint64_t f)
{
    const uint64_t M = 0x00FF00FF00FF00FFull;
    uint64_t g = 256u - f;
    uint64_t lo = (((a & M) * g + (b & M) * f) >> 8) & M;
    uint64_t hi = ((((a >> 8) & M) * g + ((b >> 8) & M) * f) >> 8) & M;
    return lo | (hi << 8);
}

/* Bilinear lookup at (u, v) >= 0 in texels of level l (the tile repeats),
 * fractions in 1/256: two horizontal lerps, then a vertical one. */
SF_INLINE uint64_t sf_tex_bilin(const sf_tex *t, int l, float u, float v)
{
    uint32_t mask = t->mask[l];
    uint32_t U = (uint32_t)(u * 256.0f), V = (uint32_t)(v * 256.0f);
    uint32_t iu = U >> 8, iv = V >> 8, fx = U & 255u, fy = V & 255u;
    const uint64_t *p0 = t->lvp[l] + t->rowoff[l][iv & mask] + (iu & mask);
    const uint64_t *p1 = t->lvp[l] + t->rowoff[l][(iv + 1u) & mask] + (iu & mask);
    return sf_lerp8(sf_lerp8(p0[0], p0[1], fx), sf_lerp8(p1[0], p1[1], fx), fy);
}

/* Trilinear: ground coordinates (metres, kept positive), level l0 and the
 * fraction lf (1/256) toward level l0 + 1. */
SF_INLINE uint64_t sf_tex_tri(const sf_tex *t, float x, float y, int l0, uint64_t lf,
                              const float *inv_texel)
{
    float s0 = inv_texel[l0];
    uint64_t a = sf_tex_bilin(t, l0, x * s0, y * s0);
    if (lf == 0)
        return a;
    float s1 = inv_texel[l0 + 1];
    uint64_t b = sf_tex_bilin(t, l0 + 1, x * s1, y * s1);
    return sf_lerp8(a, b, lf);
}

#define SF_CH(t, c) ((float)(((t) >> (8 * (c))) & 255u))

/* Both Neyret phases at once: the trilinear texels at (x0, y0) and (x1,
 * y1), blended wb/256 toward the second, as eight floats 0..255. With SSE2
 * the same integer arithmetic runs in 16-bit lanes (the results are
 * identical to the portable packed path). */
#if defined(__SSE2__)
#include <emmintrin.h>

SF_INLINE __m128i sf_tri16(const sf_tex *t, float x, float y, int l0, uint32_t lf,
                           const float *inv_texel);

SF_INLINE __m128i sf_bil16(const sf_tex *t, int l, float u, float v)
{
    uint32_t mask = t->mask[l];
    uint32_t U = (uint32_t)(u * 256.0f), V = (uint32_t)(v * 256.0f);
    uint32_t iu = U >> 8, iv = V >> 8;
    const uint64_t *base = t->lvp[l] + (iu & mask);
    const uint64_t *p0 = base + t->rowoff[l][iv & mask],
                   *p1 = base + t->rowoff[l][(iv + 1u) & mask];
    const __m128i z = _mm_setzero_si128(), c256 = _mm_set1_epi16(256);
    __m128i ab = _mm_loadu_si128((const __m128i *)p0), cd = _mm_loadu_si128((const __m128i *)p1);
    __m128i wx = _mm_set1_epi16((short)(U & 255u)), gx = _mm_sub_epi16(c256, wx);
    __m128i top = _mm_srli_epi16(_mm_add_epi16(_mm_mullo_epi16(_mm_unpacklo_epi8(ab, z), gx),
                                               _mm_mullo_epi16(_mm_unpackhi_epi8(ab, z), wx)),
                                 8);
    __m128i bot = _mm_srli_epi16(_mm_add_epi16(_mm_mullo_epi16(_mm_unpacklo_epi8(cd, z), gx),
                                               _mm_mullo_epi16(_mm_unpackhi_epi8(cd, z), wx)),
                                 8);
    __m128i wy = _mm_set1_epi16((short)(V & 255u)), gy = _mm_sub_epi16(c256, wy);
    return _mm_srli_epi16(_mm_add_epi16(_mm_mullo_epi16(top, gy), _mm_mullo_epi16(bot, wy)), 8);
}

SF_INLINE __m128i sf_lerp16(__m128i a, __m128i b, uint32_t f)
{
    return _mm_srli_epi16(_mm_add_epi16(_mm_mullo_epi16(a, _mm_set1_epi16((short)(256u - f))),
                                        _mm_mullo_epi16(b, _mm_set1_epi16((short)f))),
                          8);
}

SF_INLINE __m128i sf_tri16(const sf_tex *t, float x, float y, int l0, uint32_t lf,
                           const float *inv_texel)
{
    float s0 = inv_texel[l0];
    __m128i a = sf_bil16(t, l0, x * s0, y * s0);
    if (lf == 0)
        return a;
    float s1 = inv_texel[l0 + 1];
    return sf_lerp16(a, sf_bil16(t, l0 + 1, x * s1, y * s1), lf);
}

SF_INLINE void sf_tex_pair(const sf_tex *t, float x0, float y0, float x1, float y1, int l0,
                           uint32_t lf, uint32_t wb, const float *inv_texel, float *out)
{
    __m128i v = sf_lerp16(sf_tri16(t, x0, y0, l0, lf, inv_texel),
                          sf_tri16(t, x1, y1, l0, lf, inv_texel), wb);
    __m128i z = _mm_setzero_si128();
    _mm_storeu_ps(out, _mm_cvtepi32_ps(_mm_unpacklo_epi16(v, z)));
    _mm_storeu_ps(out + 4, _mm_cvtepi32_ps(_mm_unpackhi_epi16(v, z)));
}

/* one trilinear lookup as eight floats 0..255 */
SF_INLINE void sf_tex_one(const sf_tex *t, float x, float y, int l0, uint32_t lf,
                          const float *inv_texel, float *out)
{
    __m128i v = sf_tri16(t, x, y, l0, lf, inv_texel), z = _mm_setzero_si128();
    _mm_storeu_ps(out, _mm_cvtepi32_ps(_mm_unpacklo_epi16(v, z)));
    _mm_storeu_ps(out + 4, _mm_cvtepi32_ps(_mm_unpackhi_epi16(v, z)));
}
#else
SF_INLINE void sf_tex_one(const sf_tex *t, float x, float y, int l0, uint32_t lf,
                          const float *inv_texel, float *out)
{
    uint64_t v = sf_tex_tri(t, x, y, l0, lf, inv_texel);
    for (int c = 0; c < 8; c++)
        out[c] = SF_CH(v, c);
}

SF_INLINE void sf_tex_pair(const sf_tex *t, float x0, float y0, float x1, float y1, int l0,
                           uint32_t lf, uint32_t wb, const float *inv_texel, float *out)
{
    uint64_t v = sf_lerp8(sf_tex_tri(t, x0, y0, l0, lf, inv_texel),
                          sf_tex_tri(t, x1, y1, l0, lf, inv_texel), wb);
    for (int c = 0; c < 8; c++)
        out[c] = SF_CH(v, c);
}
#endif

#endif
