/* rw_fixed.c - division-free reciprocals, ratios and integer square root
 * (rw_fixed.h; the AVX2 and NEON kernels of rw_recip_q30_row are in
 * rw_fixed_avx2.c and rw_fixed_neon.c). */
#include "rw_fixed.h"

#include <math.h>

#include "rw_simd.h"
#if RW_SIMD_X86
#include "rw_fixed_avx2.h"
#endif
#if RW_SIMD_NEON
#include "rw_fixed_neon.h"
#endif

/* Seed table: round(2^15 / (1 + (i + 0.5) / 64)) for i = 0..63, i.e. 1/x in
 * Q15 at the middle of each 1/64-wide interval of x in [1, 2). */
static const uint16_t recip_seed[64] = {
    32514, 32018, 31536, 31069, 30615, 30175, 29747, 29331, 28926, 28533, 28150, 27777, 27414,
    27060, 26715, 26379, 26052, 25732, 25420, 25116, 24818, 24528, 24245, 23967, 23697, 23432,
    23173, 22920, 22672, 22429, 22192, 21960, 21732, 21509, 21291, 21077, 20867, 20662, 20460,
    20262, 20068, 19878, 19692, 19508, 19329, 19152, 18979, 18809, 18641, 18477, 18316, 18157,
    18001, 17848, 17697, 17549, 17404, 17261, 17120, 16981, 16845, 16710, 16578, 16448,
};

uint32_t rw_recip_u32(uint32_t d, int *shift)
{
    /* Normalise d = x * 2^e with x in [1, 2): x in Q31 is xn = d << (31 - e). */
    int e = 31;
    while (!(d >> e))
        e--;
    uint64_t xn = (uint64_t)d << (31 - e);                    /* x in Q31, [2^31, 2^32) */
    uint64_t y = (uint64_t)recip_seed[(xn >> 25) & 63] << 15; /* 1/x in Q30 */
    for (int it = 0; it < 2; it++) {
        /* y = y * (2 - x*y): x*y in Q61 -> Q30 */
        uint64_t xy = (xn * y) >> 31;                  /* Q30, ~1.0 */
        uint64_t two_minus = ((uint64_t)2 << 30) - xy; /* Q30 */
        y = (y * two_minus) >> 30;
    }
    if (y > ((uint64_t)1 << 31))
        y = (uint64_t)1 << 31;
    /* 1/d = (1/x) * 2^-e = y * 2^-(30 + e) */
    *shift = 30 + e;
    return (uint32_t)y;
}

uint32_t rw_isqrt64(uint64_t x)
{
    /* A double's square root is within 1 of the answer (x rounds to 53
     * bits, the root is correctly rounded); integer steps make it exact. */
    uint64_t r = (uint64_t)sqrt((double)x);
    if (r > 0xffffffffu)
        r = 0xffffffffu;
    while (r * r > x)
        r--;
    while (r < 0xffffffffu && (r + 1) * (r + 1) <= x)
        r++;
    return (uint32_t)r;
}

void rw_recip_q30_row(const uint32_t *m, uint32_t *y, int n, int simd)
{
#if RW_SIMD_X86
    if (simd && rw_simd_have_avx2()) {
        rw_recip_q30_row_avx2(m, y, n);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (simd && rw_simd_have_neon()) {
        rw_recip_q30_row_neon(m, y, n);
        return;
    }
#endif
    (void)simd;
    for (int i = 0; i < n; i++)
        y[i] = rw_recip_q30(m[i]);
}

void rw_ratio64_batch(const uint64_t *n, const uint64_t *d, int cnt, int q, uint64_t lim, int mode,
                      uint64_t *out, int simd)
{
    enum { CHUNK = 64 };
    uint32_t md[CHUNK], y[CHUNK];
    int ed[CHUNK];
    for (int i0 = 0; i0 < cnt; i0 += CHUNK) {
        int m = cnt - i0 < CHUNK ? cnt - i0 : CHUNK;
        for (int i = 0; i < m; i++)
            md[i] = rw_mant32(d[i0 + i], &ed[i]);
        rw_recip_q30_row(md, y, m, simd); /* rw_ratio_prep's first two steps */
        for (int i = 0; i < m; i++) {
            uint64_t yy = y[i], mdd = md[i];
            uint64_t e1 = ((uint64_t)1 << 31) - ((mdd * yy) >> 32); /* third Newton step */
            rw_ratio_den r = {(yy * e1) >> 30, ed[i]};
            out[i0 + i] = rw_ratio_of(&r, n[i0 + i], q, lim, mode);
        }
    }
}
