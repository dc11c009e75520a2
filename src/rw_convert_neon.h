/* rw_convert_neon.h - private: the hand-written AArch64 NEON kernel of
 * rw_convert.c's HSV pass 2 (rw_convert_neon.c), which rw_convert.c picks
 * when its simd flag is set on an AArch64 build. Declared only under
 * RW_SIMD_NEON. */
#ifndef RW_CONVERT_NEON_H
#define RW_CONVERT_NEON_H

#include <stdint.h>

#include "rw_simd.h"

#if RW_SIMD_NEON
/* hsv_pass2 of pixels [0, n) in blocks of 8 (s holds d on entry, as pass
 * 1 left it; h2 the sector): returns the first pixel it left. */
int rw_hsv_pass2_neon(int n, const uint32_t *recip, const int16_t *num, const uint8_t *v,
                      uint8_t *h2, uint8_t *s);
#endif

#endif
