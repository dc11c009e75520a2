/* rw_simd.h - the CPU's instruction sets, and one C kernel compiled twice:
 * for the baseline (SSE2 on x86-64, NEON on AArch64: what the compiler
 * vectorises at -O3 for any CPU of the architecture) and, on x86-64 with GCC
 * or clang, for AVX2, picked at run time by a flag the module keeps (set
 * from rw_simd_have_avx2(), which asks the CPU; tests set it to 0 to check
 * the baseline gives the same bits). Define RW_NO_SIMD to build the
 * baseline only.
 * On AArch64 (RW_SIMD_NEON) the Horn-Schunck solver (rw_hs*_neon.c), the
 * flow's robust weights, pulls and residual (rw_flow_lk_neon.c,
 * rw_flow_pyr_neon.c), rw_recip_q30_row (rw_fixed_neon.c) and the HSV
 * conversion's pass 2 (rw_convert_neon.c) have hand-written NEON kernels
 * beside their plain C ones: the solver's flag (and rw_flow's, which it
 * copies) and the conversion's are set from rw_simd_have(), 1 with AVX2 on
 * x86-64 or on any AArch64 build (NEON is part of the base architecture).
 *
 *   static RW_ALWAYS_INLINE void k_body(...) { ...plain C... }
 *   RW_SIMD_PAIR(k, (args), (names))   defines k_c, k_avx2 and
 *   RW_SIMD_CALL(simd, k, (names)) calls the AVX2 build when simd is set
 *   (which only rw_simd_have_avx2() may set: the CPU has AVX2), the baseline
 *   otherwise.
 * rw_hs*_avx2.c, rw_fixed_avx2.c and rw_flow*.c use RW_SIMD_X86 and
 * RW_AVX2_FN for their hand-written AVX2 kernels, the *_neon.c files
 * RW_SIMD_NEON for the NEON ones. */
#ifndef RW_SIMD_H
#define RW_SIMD_H

#include "rw_fixed.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(RW_NO_SIMD)
#define RW_SIMD_X86 1
#define RW_AVX2_FN __attribute__((target("avx2")))
#define RW_SIMD_PAIR(name, params, args)                                                           \
    static void name##_c params                                                                    \
    {                                                                                              \
        name##_body args;                                                                          \
    }                                                                                              \
    RW_AVX2_FN static void name##_avx2 params                                                      \
    {                                                                                              \
        name##_body args;                                                                          \
    }
#define RW_SIMD_CALL(simd, name, args)                                                             \
    do {                                                                                           \
        if (simd)                                                                                  \
            name##_avx2 args;                                                                      \
        else                                                                                       \
            name##_c args;                                                                         \
    } while (0)
#else
#define RW_SIMD_X86 0
#define RW_SIMD_PAIR(name, params, args)                                                           \
    static void name##_c params                                                                    \
    {                                                                                              \
        name##_body args;                                                                          \
    }
#define RW_SIMD_CALL(simd, name, args)                                                             \
    do {                                                                                           \
        (void)(simd);                                                                              \
        name##_c args;                                                                             \
    } while (0)
#endif

#if defined(__aarch64__) && !defined(RW_NO_SIMD)
#define RW_SIMD_NEON 1
#else
#define RW_SIMD_NEON 0
#endif

/* 1 if the AVX2 kernels can run here: built with them (RW_SIMD_X86) and
 * the CPU has AVX2 (CPUID); 0 otherwise. */
int rw_simd_have_avx2(void);

/* 1 if the NEON kernels are built (RW_SIMD_NEON: every AArch64 CPU has
 * them), 0 otherwise. */
int rw_simd_have_neon(void);

/* 1 if the Horn-Schunck solver has a vector kernel set for this CPU
 * (rw_simd_have_avx2() or rw_simd_have_neon()); rw_simd_name() names it:
 * "AVX2", "NEON" or "none". */
int rw_simd_have(void);
const char *rw_simd_name(void);

#endif
