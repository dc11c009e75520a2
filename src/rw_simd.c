/* rw_simd.c - which of the kernels' instruction sets the CPU has
 * (rw_simd.h). */
#include "rw_simd.h"

int rw_simd_have_avx2(void)
{
#if RW_SIMD_X86
    return __builtin_cpu_supports("avx2") ? 1 : 0;
#else
    return 0;
#endif
}

int rw_simd_have_neon(void)
{
    return RW_SIMD_NEON;
}

int rw_simd_have(void)
{
    return rw_simd_have_avx2() || rw_simd_have_neon();
}

const char *rw_simd_name(void)
{
    if (rw_simd_have_avx2())
        return "AVX2";
    return rw_simd_have_neon() ? "NEON" : "none";
}
