/* rw_plane.h - moving a w x h plane (row-major, no padding) by whole
 * pixels: the anchored state of the pipeline's stages follows the camera's
 * shift.
 *
 *   shift   in place:      a(x, y) = a(x + sx, y + sy)
 *   gather  out of place:  dst(x, y) = src(x + sx, y + sy)
 * both 0 where (x + sx, y + sy) is outside the plane. The number is the
 * element's size in bits; the elements are copied as they are (any type of
 * that size). */
#ifndef RW_PLANE_H
#define RW_PLANE_H

/* In place, visiting the pixels in the order that reads each source before
 * it is overwritten. */
void rw_plane_shift8(void *a, int w, int h, int sx, int sy);
void rw_plane_shift16(void *a, int w, int h, int sx, int sy);
void rw_plane_shift32(void *a, int w, int h, int sx, int sy);

/* dst and src must not overlap. */
void rw_plane_gather8(void *dst, const void *src, int w, int h, int sx, int sy);
void rw_plane_gather16(void *dst, const void *src, int w, int h, int sx, int sy);

#endif
