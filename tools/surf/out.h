/* out.h - ripwatch-surf's writers: a growable text buffer, files written
 * atomically (a temporary beside the target, then rename), binary PGM, and
 * the YUV4MPEG2 stream. */
#ifndef SURF_OUT_H
#define SURF_OUT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct {
    char *p;
    size_t n, cap;
} sf_buf;

void sf_bprintf(sf_buf *b, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void sf_bfree(sf_buf *b);

/* 0, or -1 with errno set (the temporary is removed) */
int sf_write_atomic(const char *path, const void *data, size_t n);
/* binary P5, maxval 255 */
int sf_write_pgm(const char *path, const uint8_t *pix, int w, int h);
/* A colour PFM (Portable Float Map: "PF", little-endian, rows bottom to top)
 * of w x h pixels of 3 floats each, given top row first. */
int sf_write_pfm3(const char *path, const float *pix, int w, int h);

/* YUV4MPEG2 4:2:0 with C420jpeg chroma siting, progressive, square pixels,
 * studio range. 0 or -1 (errno). */
int sf_y4m_header(FILE *f, int w, int h, int fps_num, int fps_den);
int sf_y4m_frame(FILE *f, const uint8_t *y, const uint8_t *cb, const uint8_t *cr, int w, int h);

/* latitude/longitude of a point east/north metres from (lat0, lon0): the
 * local tangent plane with the WGS84 meridian and prime-vertical radii of
 * curvature at lat0 (within 1 cm over a kilometre) */
void sf_enu_to_latlon(double lat0, double lon0, double east, double north, double *lat,
                      double *lon);

#endif
