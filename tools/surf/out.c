/* out.c - writers (out.h). */
#include "out.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"

void sf_bprintf(sf_buf *b, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = b->cap - b->n;
        int k = vsnprintf(b->p ? b->p + b->n : NULL, b->p ? room : 0, fmt, ap);
        va_end(ap);
        if (k < 0)
            sf_die(1, "text formatting failed");
        if (b->p && (size_t)k < room) {
            b->n += (size_t)k;
            return;
        }
        size_t nc = b->cap ? b->cap * 2 : 4096;
        while (nc < b->n + (size_t)k + 1)
            nc *= 2;
        char *q = realloc(b->p, nc);
        if (!q)
            sf_die(1, "out of memory");
        b->p = q;
        b->cap = nc;
    }
}

void sf_bfree(sf_buf *b)
{
    free(b->p);
    b->p = NULL;
    b->n = b->cap = 0;
}

int sf_write_atomic(const char *path, const void *data, size_t n)
{
    size_t pl = strlen(path);
    char *tmp = malloc(pl + 16);
    if (!tmp) {
        errno = ENOMEM;
        return -1;
    }
    memcpy(tmp, path, pl);
    memcpy(tmp + pl, ".tmp-surf", 10);
    FILE *f = fopen(tmp, "wb");
    if (!f) {
        int e = errno;
        free(tmp);
        errno = e;
        return -1;
    }
    int bad = n && fwrite(data, 1, n, f) != n;
    int e = errno;
    if (fclose(f) != 0 && !bad) {
        bad = 1;
        e = errno;
    }
    if (!bad && rename(tmp, path) != 0) {
        bad = 1;
        e = errno;
    }
    if (bad)
        remove(tmp);
    free(tmp);
    errno = e;
    return bad ? -1 : 0;
}

int sf_write_pgm(const char *path, const uint8_t *pix, int w, int h)
{
    char head[64];
    int hl = snprintf(head, sizeof head, "P5\n%d %d\n255\n", w, h);
    size_t n = (size_t)hl + (size_t)w * h;
    uint8_t *b = malloc(n);
    if (!b) {
        errno = ENOMEM;
        return -1;
    }
    memcpy(b, head, (size_t)hl);
    memcpy(b + hl, pix, (size_t)w * h);
    int r = sf_write_atomic(path, b, n);
    int e = errno;
    free(b);
    errno = e;
    return r;
}

int sf_write_pfm3(const char *path, const float *pix, int w, int h)
{
    char head[64];
    int hl = snprintf(head, sizeof head, "PF\n%d %d\n-1.0\n", w, h);
    size_t row = (size_t)w * 3, n = (size_t)hl + 4 * row * h;
    uint8_t *b = malloc(n);
    if (!b) {
        errno = ENOMEM;
        return -1;
    }
    memcpy(b, head, (size_t)hl);
    uint8_t *o = b + hl;
    for (int y = h - 1; y >= 0; y--)
        for (size_t i = 0; i < row; i++) {
            uint32_t v;
            memcpy(&v, &pix[(size_t)y * row + i], 4);
            for (int k = 0; k < 4; k++)
                *o++ = (uint8_t)(v >> (8 * k));
        }
    int r = sf_write_atomic(path, b, n);
    int e = errno;
    free(b);
    errno = e;
    return r;
}

int sf_y4m_header(FILE *f, int w, int h, int fps_num, int fps_den)
{
    return fprintf(f, "YUV4MPEG2 W%d H%d F%d:%d Ip A1:1 C420jpeg XCOLORRANGE=LIMITED\n", w, h,
                   fps_num, fps_den) < 0
               ? -1
               : 0;
}

int sf_y4m_frame(FILE *f, const uint8_t *y, const uint8_t *cb, const uint8_t *cr, int w, int h)
{
    size_t ny = (size_t)w * h, nc = (size_t)(w / 2) * (h / 2);
    if (fwrite("FRAME\n", 1, 6, f) != 6 || fwrite(y, 1, ny, f) != ny ||
        fwrite(cb, 1, nc, f) != nc || fwrite(cr, 1, nc, f) != nc)
        return -1;
    return 0;
}

void sf_enu_to_latlon(double lat0, double lon0, double east, double north, double *lat, double *lon)
{
    const double a = 6378137.0, f = 1.0 / 298.257223563, e2 = f * (2.0 - f);
    double ph = lat0 * SF_DEG, s = sin(ph);
    double w = 1.0 - e2 * s * s;
    double M = a * (1.0 - e2) / (w * sqrt(w)), N = a / sqrt(w);
    *lat = lat0 + north / M / SF_DEG;
    *lon = lon0 + east / (N * cos(ph)) / SF_DEG;
}
