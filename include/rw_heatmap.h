/* rw_heatmap.h - pictures of the likelihood: bilinear upscaling to the
 * input resolution and a colour map blended over a frame, with a colour
 * bar (0 .. 1) drawn at the right edge. Output-time only. */
#ifndef RW_HEATMAP_H
#define RW_HEATMAP_H

#include <stdint.h>

/* Bilinear resize of an 8-bit plane, pixel centres aligned
 * (x_src = (x + 0.5) * sw / dw - 0.5), weights in Q8, rounded. */
void rw_resize_bilinear_u8(const uint8_t *src, int sw, int sh, uint8_t *dst, int dw, int dh);

/* The colour map, RGB for likelihood i/255. */
void rw_colormap(int i, uint8_t rgb[3]);

/* out = bg * (1 - alpha l) + cmap(l) * alpha l, then the colour bar. */
void rw_heatmap_render(const uint8_t *lik, const uint8_t *bg_rgb, int w, int h, double alpha,
                       uint8_t *out_rgb);

/* Drawing for the pictures: text in 3x5 glyphs (digits, '.', '-', ' ' and
 * the letters of "m/s px/f") scaled by `scale` on a 1-px bg border; a line
 * `thick` pixels wide; both clipped to the image. */
void rw_draw_text(uint8_t *img, int w, int h, int x, int y, int scale, const char *s,
                  const uint8_t fg[3], const uint8_t bg[3]);
void rw_draw_line(uint8_t *img, int w, int h, double x0, double y0, double x1, double y1, int thick,
                  const uint8_t c[3]);

#endif
