/* rw_y4m.c - YUV4MPEG2 reader (a frame source, see rw_source.h) and writer
 * (see rw_y4m.h).
 *
 * Stream:  "YUV4MPEG2" {' ' param} '\n'  then per frame
 *          "FRAME" {' ' param} '\n' <planes: Y, then Cb and Cr if any>
 * Stream params: W<width> H<height> F<num>:<den> I<p|?|t|b|m> A<n>:<d>
 * C<colour space> X<extension>; unknown letters are ignored as the format
 * asks. Frame params are skipped. The reader allocates its I/O buffer and
 * one frame buffer at open; read() only calls read(2). "-" reads file
 * descriptor 0 directly (buffering ahead), so nothing else may read
 * standard input, through stdio or otherwise, while the source is open. */
#include "rw_y4m.h"

#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "rw_error.h"
#include "rw_source.h"

#define Y4M_MAX_LINE 4096  /* stream or frame header line, '\n' included */
#define Y4M_MAX_DIM 16384  /* per side */
#define Y4M_IO_BYTES 65536 /* read(2) buffer */

static const char y4m_magic[] = "YUV4MPEG2";
#define Y4M_MAGIC_LEN 9

/* ---- small helpers ----------------------------------------------------- */

/* Quote up to n bytes for a message: printable ASCII as is, others \xNN. */
static const char *quote_bytes(char *out, size_t outlen, const uint8_t *b, size_t n)
{
    size_t o = 0;
    for (size_t i = 0; i < n && o + 5 < outlen; i++) {
        if (b[i] >= 0x20 && b[i] < 0x7f && b[i] != '"' && b[i] != '\\')
            out[o++] = (char)b[i];
        else
            o += (size_t)snprintf(out + o, outlen - o, "\\x%02x", b[i]);
    }
    out[o] = '\0';
    return out;
}

/* Strict unsigned decimal of the whole [s, s+n) (no sign, no spaces).
 * Returns 0 and *v, or -1. Values above 1e9 are refused. */
static int parse_uint(const char *s, size_t n, long *v)
{
    if (n == 0)
        return -1;
    long x = 0;
    for (size_t i = 0; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return -1;
        x = x * 10 + (s[i] - '0');
        if (x > 1000000000L)
            return -1;
    }
    *v = x;
    return 0;
}

/* ---- reader ------------------------------------------------------------- */

typedef struct {
    int fd;
    int own_fd;       /* 0 for standard input */
    const char *disp; /* name used in messages */
    uint8_t *io;      /* Y4M_IO_BYTES */
    size_t io_pos, io_len;
    uint8_t *frame; /* one frame, planes back to back */
    size_t frame_bytes;
    size_t plane_off[3];
    int stride[3];
    rw_pixfmt fmt;
    int full_range;
    long delivered; /* frames returned so far */
    int sticky;     /* once EOF or a fatal error: returned again */
} y4m_reader;

/* Refill the I/O buffer. Returns bytes now buffered (>0), 0 at end of
 * file, or an RW_ERRNO code. */
static long io_fill(y4m_reader *r)
{
    for (;;) {
        ssize_t n = read(r->fd, r->io, Y4M_IO_BYTES);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return RW_ERRNO(errno);
        }
        r->io_pos = 0;
        r->io_len = (size_t)n;
        return (long)n;
    }
}

/* Read up to n bytes into dst; *got is how many arrived before end of
 * file. Large remainders bypass the buffer. Returns 0 or RW_ERRNO. */
static int io_read(y4m_reader *r, uint8_t *dst, size_t n, size_t *got)
{
    size_t g = 0;
    while (g < n) {
        size_t avail = r->io_len - r->io_pos;
        if (avail > 0) {
            size_t k = avail < n - g ? avail : n - g;
            memcpy(dst + g, r->io + r->io_pos, k);
            r->io_pos += k;
            g += k;
            continue;
        }
        if (n - g >= Y4M_IO_BYTES) {
            ssize_t k = read(r->fd, dst + g, n - g);
            if (k < 0) {
                if (errno == EINTR)
                    continue;
                *got = g;
                return RW_ERRNO(errno);
            }
            if (k == 0)
                break;
            g += (size_t)k;
            continue;
        }
        long f = io_fill(r);
        if (f < 0) {
            *got = g;
            return (int)f;
        }
        if (f == 0)
            break;
    }
    *got = g;
    return RW_OK;
}

/* One byte: returns 0..255, -1 at end of file, or an RW_ERRNO code
 * (always below -1). */
static int io_getc(y4m_reader *r)
{
    if (r->io_pos == r->io_len) {
        long f = io_fill(r);
        if (f < 0)
            return (int)f;
        if (f == 0)
            return -1;
    }
    return r->io[r->io_pos++];
}

/* Read the rest of a header line, up to and excluding '\n', storing at
 * most max bytes (line, if not NULL, has room for max + 1: it gets a NUL).
 * Returns 0, RW_ETRUNC (end of file first), RW_EFORMAT (longer than max)
 * or RW_ERRNO. */
static int read_line_rest(y4m_reader *r, char *line, size_t max)
{
    size_t len = 0;
    for (;;) {
        int c = io_getc(r);
        if (c == -1)
            return RW_ETRUNC;
        if (c < -1)
            return c;
        if (c == '\n')
            break;
        if (len == max)
            return RW_EFORMAT;
        if (line)
            line[len] = (char)c;
        len++;
    }
    if (line)
        line[len] = '\0';
    return RW_OK;
}

static void y4m_close(rw_source *src)
{
    if (!src)
        return;
    y4m_reader *r = src->impl;
    if (r) {
        if (r->own_fd && r->fd >= 0)
            close(r->fd);
        free(r->io);
        free(r->frame);
        free(r);
    }
    free(src);
}

static int y4m_read(rw_source *src, rw_frame *out)
{
    y4m_reader *r = src->impl;
    if (r->sticky)
        return r->sticky;
    long n = r->delivered + 1; /* the frame being read, as the user counts */
    int rc;

    /* Marker: a clean end of file is only allowed right here. */
    uint8_t mark[6];
    int c = io_getc(r);
    if (c == -1) {
        rw_errf(src->err, sizeof src->err, "%s: end of file after %ld frames", r->disp,
                r->delivered);
        return r->sticky = RW_EEOF;
    }
    if (c < -1) {
        rw_errf(src->err, sizeof src->err, "%s: frame %ld: read error: %s", r->disp, n,
                rw_strerror(c));
        return r->sticky = c;
    }
    mark[0] = (uint8_t)c;
    size_t got = 0;
    rc = io_read(r, mark + 1, 5, &got);
    if (rc != RW_OK) {
        rw_errf(src->err, sizeof src->err, "%s: frame %ld: read error: %s", r->disp, n,
                rw_strerror(rc));
        return r->sticky = rc;
    }
    size_t have = 1 + got;
    int prefix = memcmp(mark, "FRAME", have < 5 ? have : 5) == 0;
    if (have < 6 && prefix) {
        rw_errf(src->err, sizeof src->err,
                "%s: frame %ld: file ends in the frame header (truncated file)", r->disp, n);
        return r->sticky = RW_ETRUNC;
    }
    if (!prefix || have < 6 || (mark[5] != '\n' && mark[5] != ' ')) {
        char q[40];
        rw_errf(src->err, sizeof src->err,
                "%s: frame %ld: bad frame marker \"%s\" (expected \"FRAME\"; the file is corrupt "
                "or its header's size or colour space does not match the data)",
                r->disp, n, quote_bytes(q, sizeof q, mark, prefix ? have : (have < 5 ? have : 5)));
        return r->sticky = RW_EFORMAT;
    }
    if (mark[5] == ' ') {                               /* frame parameters: skipped */
        rc = read_line_rest(r, NULL, Y4M_MAX_LINE - 7); /* "FRAME " + '\n' */
        if (rc == RW_ETRUNC) {
            rw_errf(src->err, sizeof src->err,
                    "%s: frame %ld: file ends in the frame header (truncated file)", r->disp, n);
            return r->sticky = rc;
        }
        if (rc == RW_EFORMAT) {
            rw_errf(src->err, sizeof src->err,
                    "%s: frame %ld: frame header longer than %d bytes (corrupt file)", r->disp, n,
                    Y4M_MAX_LINE);
            return r->sticky = rc;
        }
        if (rc != RW_OK) {
            rw_errf(src->err, sizeof src->err, "%s: frame %ld: read error: %s", r->disp, n,
                    rw_strerror(rc));
            return r->sticky = rc;
        }
    }

    rc = io_read(r, r->frame, r->frame_bytes, &got);
    if (rc != RW_OK) {
        rw_errf(src->err, sizeof src->err, "%s: frame %ld: read error: %s", r->disp, n,
                rw_strerror(rc));
        return r->sticky = rc;
    }
    if (got < r->frame_bytes) {
        rw_errf(src->err, sizeof src->err,
                "%s: frame %ld: file ends in the middle of the frame (got %zu of %zu bytes)",
                r->disp, n, got, r->frame_bytes);
        return r->sticky = RW_ETRUNC;
    }

    memset(out, 0, sizeof *out);
    out->fmt = r->fmt;
    out->width = src->width;
    out->height = src->height;
    out->full_range = r->full_range;
    int planes = r->fmt == RW_PIX_GRAY8 ? 1 : 3;
    for (int i = 0; i < planes; i++) {
        out->plane[i] = r->frame + r->plane_off[i];
        out->stride[i] = r->stride[i];
    }
    r->delivered++;
    return RW_OK;
}

static const rw_source_ops y4m_ops = {"y4m", y4m_read, y4m_close};

size_t rw_y4m_buffered(const rw_source *src)
{
    if (!src || src->ops != &y4m_ops)
        return 0;
    const y4m_reader *r = src->impl;
    return r->io_len - r->io_pos;
}

/* Parse the stream header parameters (line holds what follows the magic,
 * without the '\n'). */
static int parse_params(const char *disp, char *line, long *w, long *h, double *fps, rw_pixfmt *fmt,
                        int *full_range, char *err, size_t errlen)
{
    int have_w = 0, have_h = 0;
    *fps = 0;
    *fmt = RW_PIX_YUV420; /* the format's default */
    *full_range = 0;
    char *p = line;
    while (*p) {
        while (*p == ' ')
            p++;
        if (!*p)
            break;
        char *tok = p;
        while (*p && *p != ' ')
            p++;
        size_t tl = (size_t)(p - tok);
        const char *val = tok + 1;
        size_t vl = tl - 1;
        switch (tok[0]) {
        case 'W':
        case 'H': {
            long v;
            if (parse_uint(val, vl, &v) != 0) {
                rw_errf(err, errlen, "%s: bad %s \"%.*s\" in the Y4M header", disp,
                        tok[0] == 'W' ? "width" : "height", (int)(tl > 40 ? 40 : tl), tok);
                return RW_EFORMAT;
            }
            if (tok[0] == 'W') {
                *w = v;
                have_w = 1;
            } else {
                *h = v;
                have_h = 1;
            }
            break;
        }
        case 'F': {
            const char *colon = memchr(val, ':', vl);
            long num, den;
            if (!colon || parse_uint(val, (size_t)(colon - val), &num) != 0 ||
                parse_uint(colon + 1, vl - (size_t)(colon - val) - 1, &den) != 0) {
                rw_errf(err, errlen,
                        "%s: bad frame rate \"%.*s\" in the Y4M header (expected F<num>:<den>)",
                        disp, (int)(tl > 40 ? 40 : tl), tok);
                return RW_EFORMAT;
            }
            *fps = (num > 0 && den > 0) ? (double)num / (double)den : 0.0;
            break;
        }
        case 'I':
            if (vl == 1 && (val[0] == 'p' || val[0] == '?'))
                break;
            if (vl == 1 && (val[0] == 't' || val[0] == 'b' || val[0] == 'm')) {
                rw_errf(err, errlen,
                        "%s: interlaced video (I%c) is not supported; deinterlace it first "
                        "(e.g. ffmpeg -vf yadif)",
                        disp, val[0]);
                return RW_EUNSUP;
            }
            rw_errf(err, errlen, "%s: bad interlace parameter \"%.*s\" in the Y4M header", disp,
                    (int)(tl > 40 ? 40 : tl), tok);
            return RW_EFORMAT;
        case 'C': {
            static const char *const c420[] = {"420", "420jpeg", "420paldv", "420mpeg2"};
            int known = 0;
            for (size_t i = 0; i < sizeof c420 / sizeof c420[0]; i++)
                if (strlen(c420[i]) == vl && memcmp(val, c420[i], vl) == 0) {
                    *fmt = RW_PIX_YUV420;
                    known = 1;
                }
            if (vl == 3 && memcmp(val, "444", 3) == 0) {
                *fmt = RW_PIX_YUV444;
                known = 1;
            }
            if (vl == 4 && memcmp(val, "mono", 4) == 0) {
                *fmt = RW_PIX_GRAY8;
                known = 1;
            }
            if (!known) {
                rw_errf(err, errlen,
                        "%s: unsupported colour space \"C%.*s\" (supported: 420, 420jpeg, "
                        "420paldv, 420mpeg2, 444, mono; 8-bit only)",
                        disp, (int)(vl > 40 ? 40 : vl), val);
                return RW_EUNSUP;
            }
            break;
        }
        case 'X':
            if (vl == 15 && memcmp(val, "COLORRANGE=FULL", 15) == 0)
                *full_range = 1;
            else if (vl == 18 && memcmp(val, "COLORRANGE=LIMITED", 18) == 0)
                *full_range = 0;
            break;
        default: /* A (aspect) and unknown parameters are ignored */
            break;
        }
    }
    if (!have_w || !have_h) {
        rw_errf(err, errlen, "%s: Y4M header has no %s (W<width> H<height> are required)", disp,
                !have_w ? "width W" : "height H");
        return RW_EFORMAT;
    }
    if (*w < 1 || *w > Y4M_MAX_DIM || *h < 1 || *h > Y4M_MAX_DIM) {
        rw_errf(err, errlen, "%s: frame size %ldx%ld out of range (1..%d per side)", disp, *w, *h,
                Y4M_MAX_DIM);
        return RW_ERANGE;
    }
    return RW_OK;
}

int rw_source_open_y4m(rw_source **out, const char *path, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out || !path) {
        rw_errf(err, errlen, "y4m: no path given");
        return RW_EINVAL;
    }
    *out = NULL;
    int is_stdin = strcmp(path, "-") == 0;
    const char *disp = is_stdin ? "<stdin>" : path;

    rw_source *src = calloc(1, sizeof *src);
    y4m_reader *r = calloc(1, sizeof *r);
    uint8_t *io = malloc(Y4M_IO_BYTES);
    char *line = malloc(Y4M_MAX_LINE);
    if (!src || !r || !io || !line) {
        free(src);
        free(r);
        free(io);
        free(line);
        rw_errf(err, errlen, "%s: out of memory", disp);
        return RW_ENOMEM;
    }
    src->ops = &y4m_ops;
    src->impl = r;
    snprintf(src->name, sizeof src->name, "%s", path);
    src->frames_expected = -1;
    r->io = io;
    r->fd = -1;
    int rc;

    if (is_stdin) {
        r->fd = 0;
        r->own_fd = 0;
    } else {
        r->fd = open(path, O_RDONLY | O_CLOEXEC);
        if (r->fd < 0) {
            rc = RW_ERRNO(errno);
            rw_errf(err, errlen, "%s: cannot open: %s", path, rw_strerror(rc));
            goto fail;
        }
        r->own_fd = 1;
    }
    /* read() messages name the source by src->name, which lives as long */
    r->disp = is_stdin ? "<stdin>" : src->name;

    /* Magic first, so a binary file is "not Y4M" rather than "line too long". */
    size_t got = 0;
    uint8_t magic[Y4M_MAGIC_LEN + 1];
    rc = io_read(r, magic, sizeof magic, &got);
    if (rc != RW_OK) {
        rw_errf(err, errlen, "%s: read error: %s", disp, rw_strerror(rc));
        goto fail;
    }
    if (got == 0) {
        rw_errf(err, errlen, "%s: empty file (not a Y4M file)", disp);
        rc = RW_EFORMAT;
        goto fail;
    }
    if (got < sizeof magic || memcmp(magic, y4m_magic, Y4M_MAGIC_LEN) != 0 ||
        (magic[Y4M_MAGIC_LEN] != ' ' && magic[Y4M_MAGIC_LEN] != '\n')) {
        char q[64];
        rw_errf(err, errlen, "%s: not a Y4M file (bad magic \"%s\", expected \"YUV4MPEG2 \")", disp,
                quote_bytes(q, sizeof q, magic, got));
        rc = RW_EFORMAT;
        goto fail;
    }
    line[0] = '\0';
    if (magic[Y4M_MAGIC_LEN] == ' ') {
        /* the limit counts the whole line: magic, ' ', params, '\n' */
        rc = read_line_rest(r, line, Y4M_MAX_LINE - Y4M_MAGIC_LEN - 2);
        if (rc == RW_ETRUNC) {
            rw_errf(err, errlen, "%s: file ends inside the Y4M header (truncated file)", disp);
            goto fail;
        }
        if (rc == RW_EFORMAT) {
            rw_errf(err, errlen, "%s: Y4M header line longer than %d bytes", disp, Y4M_MAX_LINE);
            goto fail;
        }
        if (rc != RW_OK) {
            rw_errf(err, errlen, "%s: read error: %s", disp, rw_strerror(rc));
            goto fail;
        }
    }

    long w = 0, h = 0;
    double fps;
    rw_pixfmt fmt;
    int full_range;
    rc = parse_params(disp, line, &w, &h, &fps, &fmt, &full_range, err, errlen);
    if (rc != RW_OK)
        goto fail;

    size_t ysz = (size_t)w * (size_t)h;
    size_t cw = fmt == RW_PIX_YUV420 ? (size_t)(w + 1) / 2 : (size_t)w;
    size_t chh = fmt == RW_PIX_YUV420 ? (size_t)(h + 1) / 2 : (size_t)h;
    size_t csz = fmt == RW_PIX_GRAY8 ? 0 : cw * chh;
    r->frame_bytes = ysz + 2 * csz;
    r->frame = malloc(r->frame_bytes);
    if (!r->frame) {
        rw_errf(err, errlen, "%s: cannot allocate %zu bytes for a %ldx%ld frame", disp,
                r->frame_bytes, w, h);
        rc = RW_ENOMEM;
        goto fail;
    }
    r->fmt = fmt;
    r->full_range = full_range;
    r->plane_off[0] = 0;
    r->plane_off[1] = ysz;
    r->plane_off[2] = ysz + csz;
    r->stride[0] = (int)w;
    r->stride[1] = r->stride[2] = fmt == RW_PIX_GRAY8 ? 0 : (int)cw;
    src->width = (int)w;
    src->height = (int)h;
    src->fps = fps;
    /* A regular file whose frames carry no parameters: the count follows
     * from its size (an estimate for progress only; never trusted). */
    if (!is_stdin) {
        struct stat st;
        size_t head = Y4M_MAGIC_LEN + 1 + strlen(line) + (magic[Y4M_MAGIC_LEN] == ' ' ? 1 : 0);
        if (fstat(r->fd, &st) == 0 && S_ISREG(st.st_mode) && (size_t)st.st_size > head)
            src->frames_expected = (long)(((size_t)st.st_size - head) / (r->frame_bytes + 6));
    }
    free(line);
    *out = src;
    return RW_OK;

fail:
    free(line);
    y4m_close(src);
    return rc;
}

/* ---- writer ------------------------------------------------------------- */

struct rw_y4m_writer {
    FILE *fp;
    char *path; /* final name */
    char *tmp;  /* path + ".tmp" */
    int width, height;
    rw_pixfmt fmt;
    int err; /* first write error, sticky */
};

static void writer_free(rw_y4m_writer *w)
{
    free(w->path);
    free(w->tmp);
    free(w);
}

int rw_y4m_writer_open(rw_y4m_writer **wp, const char *path, int width, int height, int fps_num,
                       int fps_den, rw_pixfmt fmt)
{
    if (!wp)
        return RW_EINVAL;
    *wp = NULL;
    if (!path || !*path || width < 1 || height < 1 || width > Y4M_MAX_DIM || height > Y4M_MAX_DIM ||
        fps_num <= 0 || fps_den <= 0)
        return RW_EINVAL;
    const char *cs;
    switch (fmt) {
    case RW_PIX_GRAY8:
        cs = "mono";
        break;
    case RW_PIX_YUV420:
        cs = "420mpeg2";
        break;
    case RW_PIX_YUV444:
        cs = "444";
        break;
    default:
        return RW_EUNSUP;
    }
    rw_y4m_writer *w = calloc(1, sizeof *w);
    if (!w)
        return RW_ENOMEM;
    size_t n = strlen(path);
    w->path = malloc(n + 1);
    w->tmp = malloc(n + 5);
    if (!w->path || !w->tmp) {
        writer_free(w);
        return RW_ENOMEM;
    }
    memcpy(w->path, path, n + 1);
    memcpy(w->tmp, path, n);
    memcpy(w->tmp + n, ".tmp", 5);
    int fd = open(w->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        int rc = RW_ERRNO(errno);
        writer_free(w);
        return rc;
    }
    w->fp = fdopen(fd, "wb");
    if (!w->fp) {
        int rc = RW_ERRNO(errno);
        close(fd);
        unlink(w->tmp);
        writer_free(w);
        return rc;
    }
    w->width = width;
    w->height = height;
    w->fmt = fmt;
    if (fprintf(w->fp, "YUV4MPEG2 W%d H%d F%d:%d Ip A1:1 C%s XCOLORRANGE=LIMITED\n", width, height,
                fps_num, fps_den, cs) < 0) {
        int rc = RW_ERRNO(errno ? errno : EIO);
        fclose(w->fp);
        unlink(w->tmp);
        writer_free(w);
        return rc;
    }
    *wp = w;
    return RW_OK;
}

int rw_y4m_writer_frame(rw_y4m_writer *w, const rw_frame *f)
{
    if (!w || !f)
        return RW_EINVAL;
    if (w->err)
        return w->err;
    if (f->fmt != w->fmt)
        return RW_EINVAL;
    if (f->width != w->width || f->height != w->height)
        return RW_ESIZE;
    int planes = w->fmt == RW_PIX_GRAY8 ? 1 : 3;
    int cw = w->fmt == RW_PIX_YUV420 ? (w->width + 1) / 2 : w->width;
    int ch = w->fmt == RW_PIX_YUV420 ? (w->height + 1) / 2 : w->height;
    for (int i = 0; i < planes; i++) {
        int pw = i == 0 ? w->width : cw;
        if (!f->plane[i] || f->stride[i] < pw)
            return RW_EINVAL;
    }
    if (fwrite("FRAME\n", 1, 6, w->fp) != 6)
        goto ioerr;
    for (int i = 0; i < planes; i++) {
        int pw = i == 0 ? w->width : cw;
        int ph = i == 0 ? w->height : ch;
        const uint8_t *row = f->plane[i];
        for (int y = 0; y < ph; y++, row += f->stride[i])
            if (fwrite(row, 1, (size_t)pw, w->fp) != (size_t)pw)
                goto ioerr;
    }
    return RW_OK;
ioerr:
    w->err = RW_ERRNO(errno ? errno : EIO);
    return w->err;
}

int rw_y4m_writer_close(rw_y4m_writer *w)
{
    if (!w)
        return RW_OK;
    int rc = w->err;
    if (rc == RW_OK && fflush(w->fp) != 0)
        rc = RW_ERRNO(errno);
    if (rc == RW_OK && fsync(fileno(w->fp)) != 0)
        rc = RW_ERRNO(errno);
    if (fclose(w->fp) != 0 && rc == RW_OK)
        rc = RW_ERRNO(errno);
    if (rc == RW_OK && rename(w->tmp, w->path) != 0)
        rc = RW_ERRNO(errno);
    if (rc != RW_OK)
        unlink(w->tmp);
    writer_free(w);
    return rc;
}

void rw_y4m_writer_abort(rw_y4m_writer *w)
{
    if (!w)
        return;
    fclose(w->fp);
    unlink(w->tmp);
    writer_free(w);
}
