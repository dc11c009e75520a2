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

/* floor(sqrt(x)) for 64-bit x, bit by bit (no division). */
uint32_t rw_isqrt64(uint64_t x);

#endif
