/* rw_pnm.c - PGM/PPM reading and atomic writing (see rw_pnm.h). */
#include "rw_pnm.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_file.h"

int rw_pnm_write(const char *path, const uint8_t *pix, int w, int h, int ch)
{
    if (w <= 0 || h <= 0 || (ch != 1 && ch != 3))
        return RW_EINVAL;
    char head[64];
    int hn = snprintf(head, sizeof head, "P%c\n%d %d\n255\n", ch == 1 ? '5' : '6', w, h);
    size_t body = (size_t)w * (size_t)h * (size_t)ch;
    uint8_t *buf = malloc((size_t)hn + body);
    if (!buf)
        return RW_ENOMEM;
    memcpy(buf, head, (size_t)hn);
    memcpy(buf + hn, pix, body);
    int rc = rw_file_write_atomic(path, buf, (size_t)hn + body);
    free(buf);
    return rc;
}

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* Next header integer after white space and '#' comments (at least one of
 * them: "P55" is not P5 of width 5). */
static int next_int(const char *d, size_t len, size_t *pos, long *out)
{
    size_t p = *pos;
    int sep = 0;
    for (;;) {
        while (p < len && is_space(d[p])) {
            p++;
            sep = 1;
        }
        if (p < len && d[p] == '#') {
            while (p < len && d[p] != '\n')
                p++;
            sep = 1;
            continue;
        }
        break;
    }
    if (!sep || p >= len || d[p] < '0' || d[p] > '9')
        return -1;
    long v = 0;
    while (p < len && d[p] >= '0' && d[p] <= '9') {
        v = v * 10 + (d[p] - '0');
        if (v > 1000000)
            return -1;
        p++;
    }
    *pos = p;
    *out = v;
    return 0;
}

int rw_pnm_read(const char *path, uint8_t **pix, int *w, int *h, int *ch, const char **why)
{
    const char *dummy;
    if (!why)
        why = &dummy;
    *why = "";
    *pix = NULL;
    char *d;
    size_t len;
    int rc = rw_file_read_all(path, (size_t)1 << 30, &d, &len);
    if (rc != RW_OK)
        return rc;
    size_t p = 2;
    long W, H, M;
    if (len < 2 || d[0] != 'P' || (d[1] != '5' && d[1] != '6')) {
        *why = "not a binary PGM/PPM file (bad magic)";
        free(d);
        return RW_EFORMAT;
    }
    int c = d[1] == '5' ? 1 : 3;
    if (next_int(d, len, &p, &W) || next_int(d, len, &p, &H) || next_int(d, len, &p, &M) ||
        W <= 0 || H <= 0) {
        *why = "malformed header";
        free(d);
        return RW_EFORMAT;
    }
    if (M != 255) {
        *why = "only maxval 255 is supported";
        free(d);
        return RW_EUNSUP;
    }
    if (p >= len || !is_space(d[p])) {
        *why = "malformed header (no white space after maxval)";
        free(d);
        return RW_EFORMAT;
    }
    p++; /* the single white-space byte after maxval */
    size_t body = (size_t)W * (size_t)H * (size_t)c;
    if (p > len || len - p < body) {
        *why = "file ends before the image data does";
        free(d);
        return RW_ETRUNC;
    }
    uint8_t *out = malloc(body);
    if (!out) {
        free(d);
        return RW_ENOMEM;
    }
    memcpy(out, d + p, body);
    free(d);
    *pix = out;
    *w = (int)W;
    *h = (int)H;
    *ch = c;
    return RW_OK;
}
