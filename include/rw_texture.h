/* rw_texture.h - the "texture" part of a grey frame, what the optical flow
 * is computed on: the frame minus its local mean over a (2r+1)^2 box (the
 * structure), scaled to a steady contrast, around grey 128.
 *
 * Why (docs/flow.md, "Texture"): over water the brightness changes that are
 * not motion - the shading of swell crests passing over a still pattern,
 * clouds, glare drifting - are smooth, and Horn-Schunck reads them as
 * motion along the local gradient, in random directions: a third of those
 * pixel-frames falls in the +-60 degree offshore cone. The advected foam
 * and ripple pattern that shows the current is fine-grained. Subtracting a
 * small box mean keeps the pattern and drops the shading (the
 * structure-texture split of Wedel et al., "An improved algorithm for TV-L1
 * optical flow", 2009, with a box instead of their ROF filter). The gain
 * keeps the mean absolute texture at a target, so the smoothness weight
 * alpha means the same under sun and overcast; it follows the frames'
 * contrast slowly (an exponential average), so consecutive frames get the
 * same scaling and brightness constancy holds between them.
 *
 * Fixed point: box sums exact in integers (row sums uint16 <= 33 * 255, the
 * column running sums int32); t = g (2r+1)^2 - sum, |t| < 2^18;
 * out = sat8(128 + round(t * k / 2^16)) with k = round(gain * 2^16 /
 * (2r+1)^2) (Q16, one division per frame, none per pixel); edges
 * replicated. The mean absolute t is returned for the next frame's gain.
 */
#ifndef RW_TEXTURE_H
#define RW_TEXTURE_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_runner.h"

#define RW_TEXTURE_MAX_R 16

typedef struct {
    int w, h, r;
    uint16_t *hsum;                  /* horizontal box sums, w*h */
    int nbands;                      /* row bands of rw_texture_frame_run (its column sums each) */
    int32_t *col;                    /* running column sums, w per band */
    uint64_t band_abs[RW_MAX_BANDS]; /* per band: its sum of |texture| */
    uint8_t *out;                    /* texture frame, w*h */
    double contrast;                 /* target mean |texture| after the gain, grey levels */
    double tau_frames;               /* averaging of the contrast estimate, frames */
    double mean_abs; /* averaged mean |g - box mean| of the frames so far (0: none yet) */
    double gain;     /* gain used for the last frame */
    int simd;        /* 1: the AVX2 build of the kernel (set by the layout when the CPU
                           has it; 0 = the baseline build, same bits) */
} rw_texture;

void rw_texture_layout(rw_texture *t, rw_arena *a, int w, int h);
/* The same with column sums for nbands row bands (rw_texture_frame_run). */
void rw_texture_layout_bands(rw_texture *t, rw_arena *a, int w, int h, int nbands);
/* r: box radius (1 .. RW_TEXTURE_MAX_R); contrast: target (0 = gain 1);
 * tau_frames >= 1. Forgets the contrast estimate. */
void rw_texture_reset(rw_texture *t, int r, double contrast, double tau_frames);
/* One frame: t->out = texture of g. */
void rw_texture_frame(rw_texture *t, const uint8_t *g);
/* The same in the layout's row bands with the runner run (NULL: serial):
 * the same bits as rw_texture_frame. */
void rw_texture_frame_run(rw_texture *t, const uint8_t *g, const rw_runner *run);
/* The kernel (exposed for tests): out as above for the Q16 factor k
 * (clamped to |k| <= 16 * 65536 / (2r+1)^2 + 1, a gain of 16, so the
 * products fit int32); returns the sum of |t| / (2r+1)^2 over the frame
 * (grey levels). w at most 4096. */
uint64_t rw_texture_kernel(const uint8_t *g, int w, int h, int r, int32_t k_q16, uint16_t *hsum,
                           int32_t *col, uint8_t *out);
/* The same with the build chosen: simd 1 = AVX2 (only where
 * rw_simd_have_avx2()), 0 = the baseline; rw_texture_kernel picks AVX2 when it
 * can. */
uint64_t rw_texture_kernel_simd(const uint8_t *g, int w, int h, int r, int32_t k_q16,
                                uint16_t *hsum, int32_t *col, uint8_t *out, int simd);

#endif
