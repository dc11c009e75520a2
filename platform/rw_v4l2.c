/* rw_v4l2.c - V4L2 memory-mapped capture (see rw_v4l2.h). */
#define _GNU_SOURCE /* O_CLOEXEC, MAP_* with _POSIX_C_SOURCE */
#include "rw_v4l2.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "rw_error.h"

#define V4L2_MAX_BUFFERS 32
#define V4L2_MAX_DIM 16384

/* ---- the system-call table --------------------------------------------- */

static int sys_open(const char *path, int flags)
{
    return open(path, flags);
}
static int sys_close(int fd)
{
    return close(fd);
}
static int sys_ioctl(int fd, unsigned long req, void *arg)
{
    return ioctl(fd, req, arg);
}
static void *sys_mmap(void *a, size_t len, int prot, int flags, int fd, off_t off)
{
    return mmap(a, len, prot, flags, fd, off);
}
static int sys_munmap(void *a, size_t len)
{
    return munmap(a, len);
}
static int sys_poll(struct pollfd *fds, nfds_t n, int t)
{
    return poll(fds, n, t);
}

static const rw_v4l2_sys real_sys = {sys_open, sys_close,  sys_ioctl,
                                     sys_mmap, sys_munmap, sys_poll};
static const rw_v4l2_sys *g_sys = &real_sys;

void rw_v4l2_set_sys(const rw_v4l2_sys *sys)
{
    g_sys = sys ? sys : &real_sys;
}

void rw_v4l2_default_params(rw_v4l2_params *p)
{
    memset(p, 0, sizeof *p);
    p->format = RW_V4L2_AUTO;
    p->buffers = 4;
    p->timeout_ms = 2000;
}

static rw_v4l2_params g_open_params;
static int g_open_params_set;

void rw_v4l2_set_open_params(const rw_v4l2_params *p)
{
    if (p) {
        g_open_params = *p;
        g_open_params_set = 1;
    } else {
        g_open_params_set = 0;
    }
}

/* ---- the source ----------------------------------------------------------- */

typedef struct {
    void *start;
    size_t length;
} v4l2_map;

typedef struct {
    const rw_v4l2_sys *sys; /* the table in force at open */
    int fd;
    uint32_t fourcc;
    int width, height;
    uint32_t bytesperline, sizeimage;
    int full_range;
    int nbuf;
    v4l2_map map[V4L2_MAX_BUFFERS];
    int streaming;
    int timeout_ms;
    uint8_t *planes; /* converted frame: Y, then Cb, Cr (4:2:0) or Y only */
    size_t ysz, csz;
    long dropped;
    long corrupt; /* buffers the driver flagged as bad or short */
    uint32_t last_seq;
    int have_seq;
    int sticky;
    char desc[160];
} v4l2_dev;

/* ioctl with EINTR retried; returns 0 or RW_ERRNO(errno). */
static int xioctl(v4l2_dev *d, unsigned long req, void *arg)
{
    int r;
    do
        r = d->sys->ioctl(d->fd, req, arg);
    while (r < 0 && errno == EINTR);
    return r < 0 ? RW_ERRNO(errno) : RW_OK;
}

static const char *fourcc_text(uint32_t f, char out[8])
{
    for (int i = 0; i < 4; i++) {
        char c = (char)((f >> (8 * i)) & 0xff);
        out[i] = (c >= 0x20 && c < 0x7f) ? c : '?';
    }
    out[4] = '\0';
    /* trailing spaces ("GREY" has none, "Y8  " has two) */
    for (int i = 3; i > 0 && out[i] == ' '; i--)
        out[i] = '\0';
    return out;
}

static uint32_t fourcc_of(int fmt)
{
    switch (fmt) {
    case RW_V4L2_YUYV:
        return V4L2_PIX_FMT_YUYV;
    case RW_V4L2_NV12:
        return V4L2_PIX_FMT_NV12;
    case RW_V4L2_GREY:
        return V4L2_PIX_FMT_GREY;
    case RW_V4L2_MJPEG:
        return V4L2_PIX_FMT_MJPEG;
    default:
        return 0;
    }
}

/* A hint for the errno of open(). */
static const char *open_hint(int e)
{
    switch (e) {
    case ENOENT:
        return " (no such device: is the camera plugged in? see v4l2-ctl --list-devices)";
    case EACCES:
    case EPERM:
        return " (add the user to the 'video' group: see docs/deploy.md)";
    case EBUSY:
        return " (another program is using the camera)";
    default:
        return "";
    }
}

static void teardown(v4l2_dev *d)
{
    if (d->fd >= 0) {
        if (d->streaming) {
            int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            xioctl(d, VIDIOC_STREAMOFF, &type); /* an unplugged device may refuse */
            d->streaming = 0;
        }
    }
    for (int i = 0; i < d->nbuf; i++) {
        if (d->map[i].start && d->map[i].start != MAP_FAILED)
            d->sys->munmap(d->map[i].start, d->map[i].length);
        d->map[i].start = NULL;
    }
    if (d->fd >= 0 && d->nbuf > 0) {
        struct v4l2_requestbuffers rb;
        memset(&rb, 0, sizeof rb);
        rb.count = 0;
        rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        rb.memory = V4L2_MEMORY_MMAP;
        xioctl(d, VIDIOC_REQBUFS, &rb);
    }
    d->nbuf = 0;
    if (d->fd >= 0)
        d->sys->close(d->fd);
    d->fd = -1;
}

static void v4l2_close(rw_source *src)
{
    if (!src)
        return;
    v4l2_dev *d = src->impl;
    if (d) {
        teardown(d);
        free(d->planes);
        free(d);
    }
    free(src);
}

/* A fatal error: the device is gone or stuck. Unmap and close now (so an
 * unplugged camera's node can go away), keep the message, stay failed. */
static int fail_dev(rw_source *src, int rc, const char *fmt, ...)
{
    v4l2_dev *d = src->impl;
    va_list ap;
    va_start(ap, fmt);
    rw_verrf(src->err, sizeof src->err, fmt, ap);
    va_end(ap);
    teardown(d);
    return d->sticky = rc;
}

static int queue(v4l2_dev *d, uint32_t index)
{
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = index;
    return xioctl(d, VIDIOC_QBUF, &b);
}

/* Convert buffer contents into d->planes. */
static void convert(v4l2_dev *d, const uint8_t *buf)
{
    int w = d->width, h = d->height, cw = (w + 1) / 2, ch = (h + 1) / 2;
    uint8_t *Y = d->planes, *U = Y + d->ysz, *V = U + d->csz;
    const uint32_t bpl = d->bytesperline;
    if (d->fourcc == V4L2_PIX_FMT_GREY) {
        for (int y = 0; y < h; y++)
            memcpy(Y + (size_t)y * w, buf + (size_t)y * bpl, (size_t)w);
    } else if (d->fourcc == V4L2_PIX_FMT_NV12) {
        for (int y = 0; y < h; y++)
            memcpy(Y + (size_t)y * w, buf + (size_t)y * bpl, (size_t)w);
        const uint8_t *uv = buf + (size_t)bpl * h;
        for (int y = 0; y < ch; y++) {
            const uint8_t *r = uv + (size_t)y * bpl;
            for (int x = 0; x < cw; x++) {
                U[(size_t)y * cw + x] = r[2 * x];
                V[(size_t)y * cw + x] = r[2 * x + 1];
            }
        }
    } else { /* YUYV: Y0 U Y1 V per pixel pair; chroma averaged over two rows */
        for (int y = 0; y < h; y++) {
            const uint8_t *r = buf + (size_t)y * bpl;
            uint8_t *yo = Y + (size_t)y * w;
            for (int x = 0; x < w; x++)
                yo[x] = r[2 * x];
        }
        for (int y = 0; y < ch; y++) {
            const uint8_t *r0 = buf + (size_t)(2 * y) * bpl;
            const uint8_t *r1 = 2 * y + 1 < h ? r0 + bpl : r0;
            for (int x = 0; x < cw; x++) {
                /* pixel pair x: bytes 4x..4x+3; an odd width's last pair is whole in memory */
                U[(size_t)y * cw + x] = (uint8_t)((r0[4 * x + 1] + r1[4 * x + 1] + 1) >> 1);
                V[(size_t)y * cw + x] = (uint8_t)((r0[4 * x + 3] + r1[4 * x + 3] + 1) >> 1);
            }
        }
    }
}

static int v4l2_read(rw_source *src, rw_frame *out)
{
    v4l2_dev *d = src->impl;
    if (d->sticky)
        return d->sticky;
    const char *dev = src->name;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        /* Take every filled buffer; keep the newest, requeue the others. */
        int have = -1;
        uint32_t have_used = 0;
        for (int k = 0; k < d->nbuf + 1; k++) {
            struct v4l2_buffer b;
            memset(&b, 0, sizeof b);
            b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            b.memory = V4L2_MEMORY_MMAP;
            int rc = xioctl(d, VIDIOC_DQBUF, &b);
            if (rc == RW_ERRNO(EAGAIN))
                break; /* nothing (more) ready: normal */
            if (rc != RW_OK) {
                return fail_dev(src, rc == RW_ERRNO(ENODEV) ? RW_ENODEV : rc,
                                "%s: capture failed: %s (device unplugged or failing)", dev,
                                rw_strerror(rc));
            }
            if (b.index >= (uint32_t)d->nbuf)
                return fail_dev(src, RW_EIO, "%s: driver returned buffer %u of %d", dev, b.index,
                                d->nbuf);
            if (d->have_seq && b.sequence > d->last_seq + 1)
                d->dropped += (long)(b.sequence - d->last_seq - 1); /* lost by the driver */
            d->last_seq = b.sequence;
            d->have_seq = 1;
            int bad = (b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused < d->sizeimage;
            if (bad) {
                d->corrupt++;
                if ((rc = queue(d, b.index)) != RW_OK)
                    return fail_dev(src, rc, "%s: cannot requeue a buffer: %s", dev,
                                    rw_strerror(rc));
                continue;
            }
            if (have >= 0) { /* an older frame: skip it, stay on the newest */
                d->dropped++;
                if ((rc = queue(d, (uint32_t)have)) != RW_OK)
                    return fail_dev(src, rc, "%s: cannot requeue a buffer: %s", dev,
                                    rw_strerror(rc));
            }
            have = (int)b.index;
            have_used = b.bytesused;
        }
        if (have >= 0) {
            (void)have_used;
            convert(d, d->map[have].start);
            int rc = queue(d, (uint32_t)have);
            if (rc != RW_OK)
                return fail_dev(src, rc, "%s: cannot requeue a buffer: %s", dev, rw_strerror(rc));
            memset(out, 0, sizeof *out);
            out->width = d->width;
            out->height = d->height;
            out->full_range = d->full_range;
            out->plane[0] = d->planes;
            out->stride[0] = d->width;
            if (d->fourcc == V4L2_PIX_FMT_GREY) {
                out->fmt = RW_PIX_GRAY8;
            } else {
                out->fmt = RW_PIX_YUV420;
                out->plane[1] = d->planes + d->ysz;
                out->plane[2] = d->planes + d->ysz + d->csz;
                out->stride[1] = out->stride[2] = (d->width + 1) / 2;
            }
            return RW_OK;
        }
        /* Wait for the next frame, within what is left of the timeout. */
        struct timespec t;
        clock_gettime(CLOCK_MONOTONIC, &t);
        long el = (long)((t.tv_sec - t0.tv_sec) * 1000 + (t.tv_nsec - t0.tv_nsec) / 1000000);
        long left = d->timeout_ms - el;
        if (left <= 0)
            return fail_dev(src, RW_ERRNO(ETIMEDOUT), "%s: no frame for %.1f s (device stalled)",
                            dev, d->timeout_ms / 1000.0);
        struct pollfd pf = {d->fd, POLLIN, 0};
        int r = d->sys->poll(&pf, 1, (int)left);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            int rc = RW_ERRNO(errno);
            return fail_dev(src, rc, "%s: poll failed: %s", dev, rw_strerror(rc));
        }
        if (r == 0)
            return fail_dev(src, RW_ERRNO(ETIMEDOUT), "%s: no frame for %.1f s (device stalled)",
                            dev, d->timeout_ms / 1000.0);
        /* POLLERR / POLLHUP: the next DQBUF says why. */
    }
}

static const rw_source_ops v4l2_ops = {"v4l2", v4l2_read, v4l2_close};

int rw_source_open_v4l2(rw_source **out, const char *device, const rw_v4l2_params *pp, char *err,
                        size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out || !device || !*device) {
        rw_errf(err, errlen, "v4l2: no device given (e.g. v4l2:/dev/video0)");
        return RW_EINVAL;
    }
    *out = NULL;
    rw_v4l2_params p;
    if (pp)
        p = *pp;
    else if (g_open_params_set)
        p = g_open_params;
    else
        rw_v4l2_default_params(&p);
    if (p.buffers < 2 || p.buffers > V4L2_MAX_BUFFERS || p.timeout_ms <= 0 || p.width < 0 ||
        p.height < 0 || p.width > V4L2_MAX_DIM || p.height > V4L2_MAX_DIM || p.fps < 0) {
        rw_errf(err, errlen, "%s: bad capture parameters (buffers 2..%d, positive timeout)", device,
                V4L2_MAX_BUFFERS);
        return RW_EINVAL;
    }
    rw_source *src = calloc(1, sizeof *src);
    v4l2_dev *d = calloc(1, sizeof *d);
    if (!src || !d) {
        free(src);
        free(d);
        rw_errf(err, errlen, "%s: out of memory", device);
        return RW_ENOMEM;
    }
    src->ops = &v4l2_ops;
    src->impl = d;
    src->frames_expected = -1;
    snprintf(src->name, sizeof src->name, "%s", device);
    d->sys = g_sys;
    d->fd = -1;
    d->timeout_ms = p.timeout_ms;
    int rc;
    char fc[8], fc2[8];

    do
        d->fd = d->sys->open(device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    while (d->fd < 0 && errno == EINTR);
    if (d->fd < 0) {
        int e = errno;
        rc = e == ENOENT || e == ENODEV || e == ENXIO ? RW_ENODEV : RW_ERRNO(e);
        rw_errf(err, errlen, "%s: cannot open: %s%s", device, strerror(e), open_hint(e));
        goto fail;
    }

    struct v4l2_capability cap;
    memset(&cap, 0, sizeof cap);
    if ((rc = xioctl(d, VIDIOC_QUERYCAP, &cap)) != RW_OK) {
        rw_errf(err, errlen, "%s: not a V4L2 device (VIDIOC_QUERYCAP: %s)", device,
                rw_strerror(rc));
        goto fail;
    }
    uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
        rw_errf(err, errlen, "%s (%.32s): not a single-planar video capture device%s", device,
                (const char *)cap.card,
                (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
                    ? " (multi-planar only: use libcamera:N for a Raspberry Pi camera)"
                    : " (try another /dev/videoN: v4l2-ctl --list-devices)");
        rc = RW_EUNSUP;
        goto fail;
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
        rw_errf(err, errlen, "%s (%.32s): no streaming I/O (memory-mapped capture is needed)",
                device, (const char *)cap.card);
        rc = RW_EUNSUP;
        goto fail;
    }

    /* Formats offered. */
    uint32_t offered[64];
    int noff = 0;
    char list[256] = "";
    for (uint32_t i = 0; i < 64; i++) {
        struct v4l2_fmtdesc fd;
        memset(&fd, 0, sizeof fd);
        fd.index = i;
        fd.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(d, VIDIOC_ENUM_FMT, &fd) != RW_OK)
            break;
        offered[noff++] = fd.pixelformat;
        size_t l = strlen(list);
        snprintf(list + l, sizeof list - l, "%s%s", l ? ", " : "", fourcc_text(fd.pixelformat, fc));
    }
    uint32_t want = 0;
    if (p.format == RW_V4L2_AUTO) {
        static const uint32_t pref[] = {V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY};
        for (size_t k = 0; k < 3 && !want; k++)
            for (int i = 0; i < noff; i++)
                if (offered[i] == pref[k])
                    want = pref[k];
        if (!want) {
            rw_errf(err, errlen,
                    "%s (%.32s): none of the formats ripwatch reads (NV12, YUYV, GREY) is "
                    "offered; the device has: %s",
                    device, (const char *)cap.card, noff ? list : "none");
            rc = RW_EUNSUP;
            goto fail;
        }
    } else {
        want = fourcc_of(p.format);
        int found = 0;
        for (int i = 0; i < noff; i++)
            found |= offered[i] == want;
        if (!found) {
            rw_errf(err, errlen, "%s (%.32s): format %s is not offered; the device has: %s", device,
                    (const char *)cap.card, fourcc_text(want, fc), noff ? list : "none");
            rc = RW_EUNSUP;
            goto fail;
        }
    }
    if (want == V4L2_PIX_FMT_MJPEG) {
        rw_errf(err, errlen,
                "%s: MJPEG capture is not supported yet (set [v4l2] format = yuyv, nv12 or grey; "
                "the device has: %s)",
                device, list);
        rc = RW_EUNSUP;
        goto fail;
    }

    struct v4l2_format f;
    memset(&f, 0, sizeof f);
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if ((rc = xioctl(d, VIDIOC_G_FMT, &f)) != RW_OK) {
        rw_errf(err, errlen, "%s: VIDIOC_G_FMT failed: %s", device, rw_strerror(rc));
        goto fail;
    }
    if (p.width > 0)
        f.fmt.pix.width = (uint32_t)p.width;
    if (p.height > 0)
        f.fmt.pix.height = (uint32_t)p.height;
    f.fmt.pix.pixelformat = want;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if ((rc = xioctl(d, VIDIOC_S_FMT, &f)) != RW_OK) {
        rw_errf(err, errlen, "%s: cannot set %s %ux%u: %s", device, fourcc_text(want, fc),
                f.fmt.pix.width, f.fmt.pix.height, rw_strerror(rc));
        goto fail;
    }
    if (f.fmt.pix.pixelformat != want) {
        rw_errf(err, errlen, "%s: asked for %s, the driver gave %s", device, fourcc_text(want, fc),
                fourcc_text(f.fmt.pix.pixelformat, fc2));
        rc = RW_EUNSUP;
        goto fail;
    }
    if (f.fmt.pix.field != V4L2_FIELD_NONE && f.fmt.pix.field != V4L2_FIELD_ANY) {
        rw_errf(err, errlen, "%s: interlaced capture (field order %u) is not supported", device,
                f.fmt.pix.field);
        rc = RW_EUNSUP;
        goto fail;
    }
    uint32_t w = f.fmt.pix.width, h = f.fmt.pix.height;
    uint32_t min_bpl = want == V4L2_PIX_FMT_YUYV ? 2 * ((w + 1) & ~1u) : w;
    uint32_t bpl = f.fmt.pix.bytesperline ? f.fmt.pix.bytesperline : min_bpl;
    uint64_t need = want == V4L2_PIX_FMT_NV12 ? (uint64_t)bpl * h + (uint64_t)bpl * ((h + 1) / 2)
                                              : (uint64_t)bpl * h;
    if (w < 2 || h < 2 || w > V4L2_MAX_DIM || h > V4L2_MAX_DIM || bpl < min_bpl ||
        (f.fmt.pix.sizeimage && f.fmt.pix.sizeimage < need)) {
        rw_errf(err, errlen,
                "%s: driver gave an unusable format: %ux%u, %u bytes per line, %u "
                "bytes per image",
                device, w, h, bpl, f.fmt.pix.sizeimage);
        rc = RW_EFORMAT;
        goto fail;
    }
    d->fourcc = want;
    d->width = (int)w;
    d->height = (int)h;
    d->bytesperline = bpl;
    d->sizeimage = (uint32_t)need;
    d->full_range = f.fmt.pix.quantization == V4L2_QUANTIZATION_FULL_RANGE ||
                    (f.fmt.pix.quantization == V4L2_QUANTIZATION_DEFAULT &&
                     f.fmt.pix.colorspace == V4L2_COLORSPACE_JPEG);

    /* Frame rate: asked if the driver allows, then read back. */
    struct v4l2_streamparm sp;
    memset(&sp, 0, sizeof sp);
    sp.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(d, VIDIOC_G_PARM, &sp) == RW_OK) {
        if (p.fps > 0 && (sp.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
            sp.parm.capture.timeperframe.numerator = 1000;
            sp.parm.capture.timeperframe.denominator = (uint32_t)(p.fps * 1000 + 0.5);
            xioctl(d, VIDIOC_S_PARM, &sp); /* a refusal leaves the driver's rate */
        }
        struct v4l2_fract tp = sp.parm.capture.timeperframe;
        if (tp.numerator > 0 && tp.denominator > 0)
            src->fps = (double)tp.denominator / tp.numerator;
    }

    struct v4l2_requestbuffers rb;
    memset(&rb, 0, sizeof rb);
    rb.count = (uint32_t)p.buffers;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    if ((rc = xioctl(d, VIDIOC_REQBUFS, &rb)) != RW_OK) {
        rw_errf(err, errlen, "%s: memory-mapped buffers refused (VIDIOC_REQBUFS: %s)", device,
                rw_strerror(rc));
        goto fail;
    }
    d->nbuf = rb.count > V4L2_MAX_BUFFERS ? V4L2_MAX_BUFFERS : (int)rb.count;
    if (rb.count < 2) {
        rw_errf(err, errlen, "%s: the driver granted %u capture buffer%s (at least 2 are needed)",
                device, rb.count, rb.count == 1 ? "" : "s");
        rc = RW_EUNSUP;
        goto fail;
    }
    for (int i = 0; i < d->nbuf; i++) {
        struct v4l2_buffer b;
        memset(&b, 0, sizeof b);
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        b.index = (uint32_t)i;
        if ((rc = xioctl(d, VIDIOC_QUERYBUF, &b)) != RW_OK) {
            rw_errf(err, errlen, "%s: VIDIOC_QUERYBUF %d failed: %s", device, i, rw_strerror(rc));
            goto fail;
        }
        if (b.length < d->sizeimage) {
            rw_errf(err, errlen, "%s: buffer %d holds %u bytes, a frame needs %u", device, i,
                    b.length, d->sizeimage);
            rc = RW_EFORMAT;
            goto fail;
        }
        void *m = d->sys->mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, d->fd,
                               (off_t)b.m.offset);
        if (m == MAP_FAILED) {
            rc = RW_ERRNO(errno);
            rw_errf(err, errlen, "%s: cannot map buffer %d: %s", device, i, rw_strerror(rc));
            goto fail;
        }
        d->map[i].start = m;
        d->map[i].length = b.length;
    }
    for (int i = 0; i < d->nbuf; i++)
        if ((rc = queue(d, (uint32_t)i)) != RW_OK) {
            rw_errf(err, errlen, "%s: VIDIOC_QBUF failed: %s", device, rw_strerror(rc));
            goto fail;
        }
    d->ysz = (size_t)w * h;
    d->csz = want == V4L2_PIX_FMT_GREY ? 0 : (size_t)((w + 1) / 2) * ((h + 1) / 2);
    d->planes = malloc(d->ysz + 2 * d->csz);
    if (!d->planes) {
        rw_errf(err, errlen, "%s: out of memory for a %ux%u frame", device, w, h);
        rc = RW_ENOMEM;
        goto fail;
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if ((rc = xioctl(d, VIDIOC_STREAMON, &type)) != RW_OK) {
        rw_errf(err, errlen, "%s: cannot start streaming: %s", device, rw_strerror(rc));
        goto fail;
    }
    d->streaming = 1;
    src->width = (int)w;
    src->height = (int)h;
    snprintf(d->desc, sizeof d->desc, "%.32s, %s %ux%u, %.4g fps, %d buffers",
             (const char *)cap.card, fourcc_text(want, fc), w, h, src->fps, d->nbuf);
    *out = src;
    return RW_OK;

fail:
    v4l2_close(src);
    return rc;
}

long rw_v4l2_dropped(const rw_source *src)
{
    if (!src || src->ops != &v4l2_ops)
        return -1;
    return ((const v4l2_dev *)src->impl)->dropped;
}

int rw_v4l2_buffers(const rw_source *src)
{
    if (!src || src->ops != &v4l2_ops)
        return -1;
    return ((const v4l2_dev *)src->impl)->nbuf;
}

const char *rw_v4l2_describe(const rw_source *src)
{
    if (!src || src->ops != &v4l2_ops)
        return "";
    return ((const v4l2_dev *)src->impl)->desc;
}
