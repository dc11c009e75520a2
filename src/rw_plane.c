/* rw_plane.c - whole-pixel shifts of a plane, in place and out of place
 * (rw_plane.h). */
#include "rw_plane.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* The in-place shift of a plane of T: forward (rows and pixels in order)
 * when the source is after the destination, backward otherwise. */
#define PLANE_SHIFT(T)                                                                             \
    do {                                                                                           \
        T *p = a;                                                                                  \
        int fwd = sy > 0 || (sy == 0 && sx > 0);                                                   \
        for (int k = 0; k < h; k++) {                                                              \
            int y = fwd ? k : h - 1 - k;                                                           \
            for (int j = 0; j < w; j++) {                                                          \
                int x = fwd ? j : w - 1 - j;                                                       \
                int xs = x + sx, ys = y + sy;                                                      \
                p[(size_t)y * w + x] =                                                             \
                    (xs < 0 || xs >= w || ys < 0 || ys >= h) ? 0 : p[(size_t)ys * w + xs];         \
            }                                                                                      \
        }                                                                                          \
    } while (0)

void rw_plane_shift8(void *a, int w, int h, int sx, int sy)
{
    PLANE_SHIFT(uint8_t);
}

void rw_plane_shift16(void *a, int w, int h, int sx, int sy)
{
    PLANE_SHIFT(uint16_t);
}

void rw_plane_shift32(void *a, int w, int h, int sx, int sy)
{
    PLANE_SHIFT(uint32_t);
}

/* Row by row: the pixels of each row whose source is inside copied at
 * once, the rest zeroed. es: bytes per element. */
static void gather(void *dst, const void *src, size_t es, int w, int h, int sx, int sy)
{
    for (int y = 0; y < h; y++) {
        uint8_t *o = (uint8_t *)dst + (size_t)y * w * es;
        int ys = y + sy;
        if (ys < 0 || ys >= h) {
            memset(o, 0, (size_t)w * es);
            continue;
        }
        const uint8_t *r = (const uint8_t *)src + (size_t)ys * w * es;
        int a = sx < 0 ? -sx : 0, b = sx > 0 ? w - sx : w;
        if (a > w)
            a = w;
        if (b < a)
            b = a;
        memset(o, 0, (size_t)a * es);
        memcpy(o + (size_t)a * es, r + ((ptrdiff_t)a + sx) * (ptrdiff_t)es, (size_t)(b - a) * es);
        memset(o + (size_t)b * es, 0, (size_t)(w - b) * es);
    }
}

void rw_plane_gather8(void *dst, const void *src, int w, int h, int sx, int sy)
{
    gather(dst, src, 1, w, h, sx, sy);
}

void rw_plane_gather16(void *dst, const void *src, int w, int h, int sx, int sy)
{
    gather(dst, src, 2, w, h, sx, sy);
}
