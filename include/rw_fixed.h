/* rw_fixed.h - named fixed-point formats and the saturating helpers.
 *
 * Formats used across ripwatch (Qm.n: n fractional bits):
 *   rw_q4_t   int16  intensity, Q4:  0 .. 255*16 after pre-smoothing
 *   rw_qd_t   int16  image derivative, Q6 intensity/px (see rw_hs.h)
 *   rw_qf_t   int16  optical flow, Q10 px (1/1024 px, range +-32 px)
 *   rw_q14_t  int16  unit vectors, Q14 (1.0 = 16384)
 *   rw_q30_t  int32  reciprocals and gains, Q30
 * Each kernel documents which of these it reads and writes, how it rounds
 * and where it saturates.
 */
#ifndef RW_FIXED_H
#define RW_FIXED_H

#include <stdint.h>

typedef int16_t rw_q4_t;
typedef int16_t rw_qd_t;
typedef int16_t rw_qf_t;
typedef int16_t rw_q14_t;
typedef int32_t rw_q30_t;

#define RW_QF_BITS 10
#define RW_QF_ONE (1 << RW_QF_BITS)
#define RW_Q14_ONE (1 << 14)

/* Force inlining of the kernels' bodies that are written once and
 * instantiated per variant (plain C and SIMD). */
#if defined(__GNUC__) || defined(__clang__)
#define RW_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define RW_ALWAYS_INLINE inline
#endif
/* Keep a row kernel out of its caller, so the caller's live variables do
 * not take the kernel's registers (spills in the inner loop). */
#if defined(__GNUC__) || defined(__clang__)
#define RW_NOINLINE __attribute__((noinline))
#else
#define RW_NOINLINE
#endif

/* The exponential windows of the counters (rw_fusion, rw_current,
 * rw_timex, rw_glare): the decay shift of a window of `window` frames, its
 * length rounded down to a power of two (at least 1; 0 for a window of 0:
 * no decay, the whole clip), and v - v 2^-s rounded half up (s >= 1,
 * v < 2^31). */
static inline int rw_window_shift(int window)
{
    int k = 0;
    while (window > 0 && (1L << (k + 1)) <= window && k < 24)
        k++;
    return window > 0 ? (k < 1 ? 1 : k) : 0;
}
static RW_ALWAYS_INLINE uint32_t rw_decayed_u32(uint32_t v, int s)
{
    return v - (uint32_t)(((uint64_t)v + (1u << (s - 1))) >> s);
}

static inline int rw_clampi(int x, int lo, int hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* Leading zero bits of x (x > 0). */
static inline int rw_clz64(uint64_t x)
{
#if defined(__GNUC__) || defined(__clang__)
    return __builtin_clzll(x);
#else
    int n = 0;
    while (!(x >> 63)) {
        x <<= 1;
        n++;
    }
    return n;
#endif
}

static inline int16_t rw_sat16(int32_t x)
{
    return (int16_t)(x > INT16_MAX ? INT16_MAX : (x < INT16_MIN ? INT16_MIN : x));
}

static inline int32_t rw_sat32(int64_t x)
{
    return (int32_t)(x > INT32_MAX ? INT32_MAX : (x < INT32_MIN ? INT32_MIN : x));
}

static inline uint8_t rw_satu8(int32_t x)
{
    return (uint8_t)(x > 255 ? 255 : (x < 0 ? 0 : x));
}

static inline int rw_satu8_int(int x)
{
    return x > 255 ? 255 : (x < 0 ? 0 : x);
}

/* Arithmetic shift right with round-half-up: (x + 2^(s-1)) >> s, s >= 1. */
static inline int64_t rw_rshr64(int64_t x, int s)
{
    return (x + ((int64_t)1 << (s - 1))) >> s;
}

/* Reciprocal without division: returns m and sets *shift so that
 * 1/d ~= m * 2^-(*shift), with m in [2^30, 2^31]. d must be >= 1.
 * Relative error below 2^-27 (table seed + two Newton steps). */
uint32_t rw_recip_u32(uint32_t d, int *shift);

/* floor(sqrt(x)) for 64-bit x, exactly: a double square root as the
 * first guess, corrected by integer steps (no division). */
uint32_t rw_isqrt64(uint64_t x);

/* ---- division-free ratios (the flow solvers' coefficient kernels) ----
 * Inline: the kernels call them once or more per pixel. */

/* The reciprocal of a normalised mantissa: m in [2^31, 2^32) -> y ~ 2^62 / m
 * (Q30 of 1/(m 2^-32)), relative error < 1.3e-5, y <= 2^31. The seed
 * 2^30 (48/17 - 32/17 x), x = m 2^-32 (max relative error 1/17), then
 * RW_RECIP_Q30_STEPS Newton steps y <- y (2 - x y), each truncated. */
#define RW_RECIP_Q30_C1 3031741621u /* round(48/17 2^30) */
#define RW_RECIP_Q30_C2 2021161080u /* round(32/17 2^30) */
#define RW_RECIP_Q30_STEPS 2

static inline uint32_t rw_recip_q30(uint32_t m)
{
    uint64_t y = RW_RECIP_Q30_C1 - (uint32_t)(((uint64_t)RW_RECIP_Q30_C2 * m) >> 32);
    for (int k = 0; k < RW_RECIP_Q30_STEPS; k++) {
        uint64_t e = ((uint64_t)1 << 31) - ((m * y) >> 32);
        y = (y * e) >> 30;
    }
    return (uint32_t)y;
}

/* 32-bit mantissa m in [2^31, 2^32) and exponent e with x ~ m 2^(e - 31)
 * (x > 0). */
static inline uint32_t rw_mant32(uint64_t x, int *e)
{
    int lz = rw_clz64(x);
    *e = 63 - lz;
    return (uint32_t)((x << lz) >> 32);
}

/* 1/d once (rw_ratio_prep), then n 2^q / d for several n (rw_ratio_of). */
typedef struct {
    uint64_t y; /* ~ 2^62 / md */
    int ed;
} rw_ratio_den;

static inline void rw_ratio_prep(uint64_t d, rw_ratio_den *r)
{
    uint64_t md = rw_mant32(d, &r->ed);
    uint64_t y = rw_recip_q30((uint32_t)md);
    uint64_t e1 = ((uint64_t)1 << 31) - ((md * y) >> 32); /* third Newton step */
    r->y = (y * e1) >> 30;
}

static inline uint64_t rw_ratio_of(const rw_ratio_den *r, uint64_t n, int q, uint64_t lim, int mode)
{
    if (n == 0)
        return 0;
    int en;
    uint64_t mn = rw_mant32(n, &en);
    uint64_t p = mn * r->y; /* ~ (mn / md) 2^62, < 2^63 */
    int sh = q + en - r->ed - 62;
    if (sh >= 0) {
        if (sh >= 62 || p > (lim >> sh))
            return lim;
        return p << sh;
    }
    sh = -sh;
    if (sh >= 63)
        return mode == 1 ? 1 : 0;
    uint64_t add = mode == 1 ? ((uint64_t)1 << sh) - 1 : (mode == 2 ? (uint64_t)1 << (sh - 1) : 0);
    uint64_t rr = (p + add) >> sh;
    return rr > lim ? lim : rr;
}

/* n 2^q / d without division (n >= 0, d > 0), rounded down (mode 0), up (1)
 * or to nearest (2), saturated to lim; relative error about 2^-30 before
 * the rounding. */
static inline uint64_t rw_ratio64(uint64_t n, uint64_t d, int q, uint64_t lim, int mode)
{
    if (n == 0)
        return 0;
    rw_ratio_den r;
    rw_ratio_prep(d, &r);
    return rw_ratio_of(&r, n, q, lim, mode);
}

/* y[i] = rw_recip_q30(m[i]) for n values, 8 at a time by AVX2 or NEON when
 * simd (and the CPU has it): the same bits. */
void rw_recip_q30_row(const uint32_t *m, uint32_t *y, int n, int simd);
/* out[i] = rw_ratio64(n[i], d[i], q, lim, mode) for cnt values (d > 0),
 * the reciprocals 8 at a time by AVX2 or NEON when simd: the same bits. */
void rw_ratio64_batch(const uint64_t *n, const uint64_t *d, int cnt, int q, uint64_t lim, int mode,
                      uint64_t *out, int simd);

#endif
