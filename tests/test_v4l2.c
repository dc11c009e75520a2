/* test_v4l2.c - the V4L2 frame source against a SIMULATED device.
 *
 * No camera exists on the build machines, so this test puts a simulation
 * of a V4L2 capture driver behind the module's system-call table
 * (rw_v4l2_set_sys: open, close, ioctl, mmap, munmap, poll). The simulation
 * keeps real buffer memory, queue states and sequence numbers, and can:
 * offer chosen formats and clamp sizes, grant fewer buffers, pad lines,
 * deliver bursts (processing behind), disappear mid-stream (ENODEV) and
 * come back, stall (poll times out), and interrupt poll/ioctl (EINTR) or
 * wake up with nothing ready (EAGAIN).
 *
 * Also here: the log rate limiter and sd_notify over a real AF_UNIX
 * datagram socket, and (host build only) `ripwatch run` on the simulated
 * camera through an unplug and replug. The cross build (make cross-test)
 * runs everything but the last under qemu-aarch64. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "rw_error.h"
#include "rw_log.h"
#include "rw_sdnotify.h"
#include "rw_v4l2.h"

#ifndef RW_HAVE_CXX
#define RW_HAVE_CXX 1
#endif
#if RW_HAVE_CXX
/* indented on purpose: the Makefile's cross-test filter skips tests that
 * include host-only headers at the line start */
#include "rw_live.h"
#endif

/* ---- the simulated device ------------------------------------------------ */

#define SIM_FD 42
#define SIM_MAXBUF 8

typedef struct {
    int present;    /* the device node exists */
    int open_fails; /* this many more opens fail with ENOENT */
    int is_open, opens, closes;
    uint32_t formats[8];
    int nformats;
    int max_w, max_h; /* sizes are clamped to this */
    uint32_t fmt;
    int w, h;
    int pad;   /* extra bytes per line */
    int grant; /* buffers granted (at most) */
    int nbuf;
    size_t len;
    uint8_t *mem[SIM_MAXBUF];
    int queued[SIM_MAXBUF], filled[SIM_MAXBUF];
    uint32_t seq_of[SIM_MAXBUF];
    int maps, unmaps, streaming, streamoffs;
    uint32_t seq;
    int burst;      /* frames produced per poll */
    int stall;      /* poll returns 0 */
    int gone_after; /* after this many delivered frames the device vanishes (0 = never) */
    int delivered;
    int eintr_polls, eintr_dqbuf, spurious;
    int poll_sleep_us;
} sim_dev;

static sim_dev S;

static void sim_reset(void)
{
    for (int i = 0; i < SIM_MAXBUF; i++)
        free(S.mem[i]);
    memset(&S, 0, sizeof S);
    S.present = 1;
    S.formats[0] = V4L2_PIX_FMT_MJPEG;
    S.formats[1] = V4L2_PIX_FMT_YUYV;
    S.formats[2] = V4L2_PIX_FMT_NV12;
    S.formats[3] = V4L2_PIX_FMT_GREY;
    S.nformats = 4;
    S.max_w = 64;
    S.max_h = 48;
    S.fmt = V4L2_PIX_FMT_YUYV;
    S.w = 32;
    S.h = 24;
    S.grant = 8;
    S.burst = 1;
}

static uint32_t sim_bpl(void)
{
    return (uint32_t)(S.fmt == V4L2_PIX_FMT_YUYV ? 2 * S.w : S.w) + (uint32_t)S.pad;
}

static uint32_t sim_size(void)
{
    uint32_t b = sim_bpl();
    return S.fmt == V4L2_PIX_FMT_NV12 ? b * (uint32_t)S.h + b * (uint32_t)((S.h + 1) / 2)
                                      : b * (uint32_t)S.h;
}

/* The picture of frame seq: luma (seq + x + 2y); YUYV chroma U = 64 + y
 * (so row pairs average to 64 + 2k + 1), V = 128 + pair; NV12 U = 30 +
 * pair + seq, V = 90 + row. */
static uint8_t luma(uint32_t seq, int x, int y)
{
    return (uint8_t)(seq + (uint32_t)x + 2u * y);
}

static void sim_fill(int i, uint32_t seq)
{
    uint8_t *m = S.mem[i];
    uint32_t bpl = sim_bpl();
    memset(m, 0xEE, S.len); /* padding holds garbage */
    for (int y = 0; y < S.h; y++) {
        uint8_t *r = m + (size_t)y * bpl;
        for (int x = 0; x < S.w; x++) {
            if (S.fmt == V4L2_PIX_FMT_YUYV) {
                r[2 * x] = luma(seq, x, y);
                r[2 * x + 1] = (x & 1) ? (uint8_t)(128 + x / 2) : (uint8_t)(64 + y);
            } else {
                r[x] = luma(seq, x, y);
            }
        }
    }
    if (S.fmt == V4L2_PIX_FMT_NV12)
        for (int y = 0; y < (S.h + 1) / 2; y++) {
            uint8_t *r = m + (size_t)bpl * S.h + (size_t)y * bpl;
            for (int x = 0; x < (S.w + 1) / 2; x++) {
                r[2 * x] = (uint8_t)(30 + x + seq);
                r[2 * x + 1] = (uint8_t)(90 + y);
            }
        }
    S.filled[i] = 1;
    S.seq_of[i] = seq;
}

static int sim_open(const char *path, int flags)
{
    (void)flags;
    if (!S.present && S.gone_after > 0 && S.open_fails == 0) {
        S.present = 1; /* it vanished, and now it is plugged back in */
        S.gone_after = 0;
    }
    if (strcmp(path, "/dev/sim0") != 0 || !S.present || S.open_fails > 0) {
        if (S.open_fails > 0)
            S.open_fails--;
        errno = ENOENT;
        return -1;
    }
    assert_false(S.is_open); /* one open at a time */
    S.is_open = 1;
    S.opens++;
    S.delivered = 0;
    return SIM_FD;
}

static int sim_close(int fd)
{
    assert_int_equal(fd, SIM_FD);
    assert_true(S.is_open);
    S.is_open = 0;
    S.closes++;
    return 0;
}

static int sim_gone(void)
{
    if (S.gone_after > 0 && S.delivered >= S.gone_after)
        S.present = 0;
    return !S.present;
}

static int sim_ioctl(int fd, unsigned long req, void *arg)
{
    assert_int_equal(fd, SIM_FD);
    assert_true(S.is_open);
    if (!S.present && req != VIDIOC_STREAMOFF && req != VIDIOC_REQBUFS) {
        errno = ENODEV;
        return -1;
    }
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        memset(c, 0, sizeof *c);
        snprintf((char *)c->card, sizeof c->card, "simulated camera");
        c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_DEVICE_CAPS;
        c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        if (d->index >= (uint32_t)S.nformats) {
            errno = EINVAL;
            return -1;
        }
        d->pixelformat = S.formats[d->index];
        return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT: {
        struct v4l2_format *f = arg;
        if (req == VIDIOC_S_FMT) {
            int known = 0;
            for (int i = 0; i < S.nformats; i++)
                known |= S.formats[i] == f->fmt.pix.pixelformat;
            if (known) /* an unknown format: the driver keeps its own */
                S.fmt = f->fmt.pix.pixelformat;
            S.w = (int)f->fmt.pix.width > S.max_w ? S.max_w : (int)f->fmt.pix.width;
            S.h = (int)f->fmt.pix.height > S.max_h ? S.max_h : (int)f->fmt.pix.height;
        }
        memset(&f->fmt.pix, 0, sizeof f->fmt.pix);
        f->fmt.pix.width = (uint32_t)S.w;
        f->fmt.pix.height = (uint32_t)S.h;
        f->fmt.pix.pixelformat = S.fmt;
        f->fmt.pix.field = V4L2_FIELD_NONE;
        f->fmt.pix.bytesperline = sim_bpl();
        f->fmt.pix.sizeimage = sim_size();
        return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
        struct v4l2_streamparm *p = arg;
        if (req == VIDIOC_G_PARM) {
            memset(&p->parm, 0, sizeof p->parm);
            p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
            p->parm.capture.timeperframe.numerator = 1;
            p->parm.capture.timeperframe.denominator = 30;
        } else {
            p->parm.capture.timeperframe.numerator = 1; /* grants 25 whatever is asked */
            p->parm.capture.timeperframe.denominator = 25;
        }
        return 0;
    }
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *r = arg;
        if (r->count == 0) {
            for (int i = 0; i < S.nbuf; i++) {
                free(S.mem[i]);
                S.mem[i] = NULL;
            }
            S.nbuf = 0;
            return 0;
        }
        assert_int_equal(r->memory, V4L2_MEMORY_MMAP);
        int n = (int)r->count > S.grant ? S.grant : (int)r->count;
        S.nbuf = n;
        S.len = sim_size();
        for (int i = 0; i < n; i++) {
            S.mem[i] = calloc(1, S.len);
            S.queued[i] = S.filled[i] = 0;
        }
        r->count = (uint32_t)n;
        return 0;
    }
    case VIDIOC_QUERYBUF: {
        struct v4l2_buffer *b = arg;
        assert_true(b->index < (uint32_t)S.nbuf);
        b->length = (uint32_t)S.len;
        b->m.offset = b->index * 4096u;
        return 0;
    }
    case VIDIOC_QBUF: {
        struct v4l2_buffer *b = arg;
        assert_true(b->index < (uint32_t)S.nbuf);
        assert_false(S.queued[b->index]); /* never queued twice */
        S.queued[b->index] = 1;
        S.filled[b->index] = 0;
        return 0;
    }
    case VIDIOC_DQBUF: {
        if (S.eintr_dqbuf > 0) {
            S.eintr_dqbuf--;
            errno = EINTR;
            return -1;
        }
        struct v4l2_buffer *b = arg;
        int best = -1;
        for (int i = 0; i < S.nbuf; i++)
            if (S.queued[i] && S.filled[i] && (best < 0 || S.seq_of[i] < S.seq_of[best]))
                best = i;
        if (best < 0) {
            errno = EAGAIN;
            return -1;
        }
        S.queued[best] = 0;
        b->index = (uint32_t)best;
        b->bytesused = sim_size();
        b->sequence = S.seq_of[best];
        b->flags = 0;
        S.delivered++;
        return 0;
    }
    case VIDIOC_STREAMON:
        S.streaming = 1;
        return 0;
    case VIDIOC_STREAMOFF:
        S.streaming = 0;
        S.streamoffs++;
        return 0;
    default:
        errno = ENOTTY;
        return -1;
    }
}

static void *sim_mmap(void *addr, size_t len, int prot, int flags, int fd, off_t off)
{
    (void)addr;
    (void)prot;
    (void)flags;
    assert_int_equal(fd, SIM_FD);
    int i = (int)(off / 4096);
    assert_true(i >= 0 && i < S.nbuf);
    assert_true(len <= S.len);
    S.maps++;
    return S.mem[i];
}

static int sim_munmap(void *addr, size_t len)
{
    (void)addr;
    (void)len;
    S.unmaps++;
    return 0;
}

static int sim_poll(struct pollfd *fds, nfds_t n, int timeout)
{
    (void)timeout;
    assert_int_equal(n, 1);
    assert_int_equal(fds[0].fd, SIM_FD);
    if (S.poll_sleep_us)
        usleep((useconds_t)S.poll_sleep_us);
    if (S.eintr_polls > 0) {
        S.eintr_polls--;
        errno = EINTR;
        return -1;
    }
    if (sim_gone()) {
        fds[0].revents = POLLERR;
        return 1;
    }
    if (S.stall)
        return 0; /* timed out */
    if (S.spurious > 0) {
        S.spurious--;
        fds[0].revents = POLLIN;
        return 1; /* nothing to dequeue: EAGAIN next */
    }
    assert_true(S.streaming);
    for (int k = 0; k < S.burst; k++) {
        int free_i = -1;
        for (int i = 0; i < S.nbuf && free_i < 0; i++)
            if (S.queued[i] && !S.filled[i])
                free_i = i;
        if (free_i >= 0)
            sim_fill(free_i, S.seq);
        S.seq++; /* no free buffer: the driver drops the frame */
    }
    fds[0].revents = POLLIN;
    return 1;
}

static const rw_v4l2_sys sim_sys = {sim_open, sim_close, sim_ioctl, sim_mmap, sim_munmap, sim_poll};

static int setup(void **st)
{
    (void)st;
    sim_reset();
    rw_v4l2_set_sys(&sim_sys);
    return 0;
}

static int teardown(void **st)
{
    (void)st;
    rw_v4l2_set_sys(NULL);
    sim_reset();
    return 0;
}

static int queued_count(void)
{
    int n = 0;
    for (int i = 0; i < S.nbuf; i++)
        n += S.queued[i];
    return n;
}

static rw_v4l2_params params(int w, int h, int fmt)
{
    rw_v4l2_params p;
    rw_v4l2_default_params(&p);
    p.width = w;
    p.height = h;
    p.format = fmt;
    p.timeout_ms = 100;
    return p;
}

/* ---- negotiation ----------------------------------------------------------- */

static void test_negotiation(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    /* auto prefers NV12 over YUYV and GREY (MJPEG listed first is skipped);
     * a size above the device's is clamped and reported as granted */
    rw_v4l2_params p = params(640, 480, RW_V4L2_AUTO);
    p.fps = 30;
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(S.fmt, V4L2_PIX_FMT_NV12);
    assert_int_equal(src->width, 64);
    assert_int_equal(src->height, 48);
    assert_true(src->fps == 25); /* what the driver granted */
    assert_int_equal(rw_v4l2_buffers(src), 4);
    assert_int_equal(S.maps, 4);
    assert_int_equal(queued_count(), 4);
    assert_true(S.streaming);
    assert_non_null(strstr(rw_v4l2_describe(src), "NV12 64x48"));
    rw_source_close(src);
    assert_int_equal(S.unmaps, 4);
    assert_int_equal(S.closes, 1);
    assert_false(S.streaming);

    /* a format the device does not offer: refused, listing what it has */
    sim_reset();
    S.formats[2] = V4L2_PIX_FMT_YUYV;
    S.nformats = 2; /* MJPG, YUYV */
    p = params(0, 0, RW_V4L2_GREY);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_EUNSUP);
    assert_null(src);
    assert_non_null(strstr(err, "/dev/sim0"));
    assert_non_null(strstr(err, "GREY is not offered"));
    assert_non_null(strstr(err, "MJPG, YUYV"));
    assert_int_equal(S.closes, 1);
    /* MJPEG: refused with a message */
    p = params(0, 0, RW_V4L2_MJPEG);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_EUNSUP);
    assert_non_null(strstr(err, "MJPEG"));
    /* only MJPEG offered, auto: none usable */
    S.nformats = 1;
    p = params(0, 0, RW_V4L2_AUTO);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_EUNSUP);
    assert_non_null(strstr(err, "none of the formats"));

    /* buffers: 1 granted is an error, 3 of 4 is fine */
    sim_reset();
    S.grant = 1;
    p = params(0, 0, RW_V4L2_YUYV);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_EUNSUP);
    assert_non_null(strstr(err, "granted 1 capture buffer"));
    assert_int_equal(S.maps, S.unmaps);
    assert_false(S.is_open);
    S.grant = 3;
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(rw_v4l2_buffers(src), 3);
    rw_source_close(src);
    assert_int_equal(S.maps, S.unmaps);

    /* no device: ENODEV with a hint naming it */
    S.present = 0;
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_ENODEV);
    assert_non_null(strstr(err, "/dev/sim0: cannot open"));
    assert_non_null(strstr(err, "plugged in"));
}

/* ---- streaming and conversion --------------------------------------------- */

static void check_yuyv_frame(const rw_frame *f, uint32_t seq)
{
    assert_int_equal(f->fmt, RW_PIX_YUV420);
    for (int y = 0; y < f->height; y++)
        for (int x = 0; x < f->width; x++)
            assert_int_equal(f->plane[0][(size_t)y * f->stride[0] + x], luma(seq, x, y));
    for (int y = 0; y < (f->height + 1) / 2; y++)
        for (int x = 0; x < (f->width + 1) / 2; x++) {
            assert_int_equal(f->plane[1][(size_t)y * f->stride[1] + x], 64 + 2 * y + 1);
            assert_int_equal(f->plane[2][(size_t)y * f->stride[2] + x], 128 + x);
        }
}

static void test_streaming_yuyv(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    S.pad = 24; /* lines padded: the stride must be honoured */
    rw_v4l2_params p = params(32, 24, RW_V4L2_YUYV);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    for (uint32_t k = 0; k < 10; k++) {
        rw_frame f;
        if (k == 3)
            S.eintr_polls = 2; /* EINTR retried */
        if (k == 5)
            S.spurious = 1; /* woken with nothing ready: EAGAIN is normal */
        if (k == 7)
            S.eintr_dqbuf = 1;
        assert_int_equal(rw_source_read(src, &f), RW_OK);
        assert_int_equal(f.width, 32);
        assert_int_equal(f.height, 24);
        check_yuyv_frame(&f, k);
        assert_int_equal(queued_count(), 4); /* every buffer requeued */
    }
    assert_int_equal(rw_v4l2_dropped(src), 0);
    assert_int_equal(src->frames, 10);
    rw_source_close(src);
    assert_int_equal(S.maps, 4);
    assert_int_equal(S.unmaps, 4);
    assert_int_equal(S.closes, 1);
}

static void test_nv12_and_grey(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    rw_frame f;
    S.pad = 8;
    rw_v4l2_params p = params(30, 21, RW_V4L2_NV12); /* odd height */
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    assert_int_equal(f.fmt, RW_PIX_YUV420);
    for (int y = 0; y < 21; y++)
        for (int x = 0; x < 30; x++)
            assert_int_equal(f.plane[0][(size_t)y * f.stride[0] + x], luma(0, x, y));
    for (int y = 0; y < 11; y++)
        for (int x = 0; x < 15; x++) {
            assert_int_equal(f.plane[1][(size_t)y * f.stride[1] + x], 30 + x);
            assert_int_equal(f.plane[2][(size_t)y * f.stride[2] + x], 90 + y);
        }
    rw_source_close(src);

    sim_reset();
    p = params(16, 12, RW_V4L2_GREY);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    assert_int_equal(f.fmt, RW_PIX_GRAY8);
    for (int y = 0; y < 12; y++)
        for (int x = 0; x < 16; x++)
            assert_int_equal(f.plane[0][(size_t)y * f.stride[0] + x], luma(1, x, y));
    rw_source_close(src);
}

/* Processing behind: three frames wait; the newest is delivered, two are
 * counted as dropped; a burst beyond the free buffers shows up as driver
 * sequence gaps, counted too. */
static void test_newest_first(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    rw_frame f;
    rw_v4l2_params p = params(32, 24, RW_V4L2_YUYV);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_OK); /* seq 0 */
    S.burst = 3;                                      /* seq 1, 2, 3 */
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    check_yuyv_frame(&f, 3);
    assert_int_equal(rw_v4l2_dropped(src), 2);
    assert_int_equal(queued_count(), 4);
    S.burst = 6; /* seq 4..9 into 4 buffers: 4..7 filled, 8 and 9 lost by the driver */
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    check_yuyv_frame(&f, 7);
    assert_int_equal(rw_v4l2_dropped(src), 2 + 3);
    S.burst = 1; /* seq 10: the gap 8, 9 is counted */
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    check_yuyv_frame(&f, 10);
    assert_int_equal(rw_v4l2_dropped(src), 2 + 3 + 2);
    assert_int_equal(queued_count(), 4);
    rw_source_close(src);
}

/* Unplugged mid-stream: ENODEV, reported naming the device, everything
 * released at once; reopening fails while it is away and works when it is
 * back, and streaming goes on. */
static void test_disappears_and_returns(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    rw_frame f;
    rw_v4l2_params p = params(32, 24, RW_V4L2_YUYV);
    S.gone_after = 3;
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    for (int k = 0; k < 3; k++)
        assert_int_equal(rw_source_read(src, &f), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_ENODEV);
    assert_non_null(strstr(src->err, "/dev/sim0"));
    assert_non_null(strstr(src->err, "unplugged"));
    assert_false(S.is_open); /* released at the fault, not at close */
    assert_int_equal(S.unmaps, S.maps);
    assert_int_equal(rw_source_read(src, &f), RW_ENODEV); /* sticky */
    rw_source_close(src);
    assert_int_equal(S.closes, 1);

    S.open_fails = 1; /* still away for one more try */
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_ENODEV);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    uint32_t next = S.seq;
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    check_yuyv_frame(&f, next);
    rw_source_close(src);
    assert_int_equal(S.maps, 8);
    assert_int_equal(S.unmaps, 8);
}

static void test_stall(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    rw_frame f;
    rw_v4l2_params p = params(32, 24, RW_V4L2_YUYV);
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &f), RW_OK);
    S.stall = 1;
    assert_int_equal(rw_source_read(src, &f), RW_ERRNO(ETIMEDOUT));
    assert_non_null(strstr(src->err, "/dev/sim0: no frame for 0.1 s (device stalled)"));
    assert_false(S.is_open);
    rw_source_close(src);
    /* a stall that never ends in a spurious-wakeup loop also times out */
    S.stall = 0;
    assert_int_equal(rw_source_open_v4l2(&src, "/dev/sim0", &p, err, sizeof err), RW_OK);
    S.spurious = 1000000;
    S.poll_sleep_us = 1000;
    assert_int_equal(rw_source_read(src, &f), RW_ERRNO(ETIMEDOUT));
    rw_source_close(src);
    assert_int_equal(S.maps, S.unmaps);
}

static void test_source_names(void **st)
{
    (void)st;
    char err[512];
    rw_source *src;
    /* rw_source_open's prefixes: v4l2: goes to this module (simulated) */
    assert_int_equal(rw_source_open(&src, "v4l2:/dev/sim0", err, sizeof err), RW_OK);
    assert_string_equal(src->ops->kind, "v4l2");
    rw_source_close(src);
    assert_int_equal(rw_source_open(&src, "v4l2:/dev/nothing", err, sizeof err), RW_ENODEV);
    assert_int_equal(rw_source_open(&src, "file:", err, sizeof err), RW_EINVAL);
    assert_int_not_equal(rw_source_open(&src, "file:/nonexistent.y4m", err, sizeof err), RW_OK);
    assert_non_null(strstr(err, "/nonexistent.y4m: cannot open"));
}

/* ---- log rate limiting ------------------------------------------------------ */

static double fake_now;
static double fake_clock(void)
{
    return fake_now;
}

static int count_lines(FILE *f, const char *needle)
{
    rewind(f);
    char line[2048];
    int n = 0;
    while (fgets(line, sizeof line, f))
        n += strstr(line, needle) != NULL;
    return n;
}

static void test_log_no_flood(void **st)
{
    (void)st;
    FILE *f = tmpfile();
    assert_non_null(f);
    rw_log_set_sink(f);
    rw_log_set_clock(fake_clock);
    rw_log_set_journal(0);
    rw_log_set_repeat_interval(60);
    rw_log_reset();
    fake_now = 1000;
    for (int i = 0; i < 500; i++) { /* a fault repeating for 50 s */
        rw_log_limited(RW_LOG_ERROR, "capture", "/dev/video0: capture failed");
        fake_now += 0.1;
    }
    assert_int_equal(count_lines(f, "capture failed"), 1);
    fake_now = 1061;
    assert_int_equal(rw_log_limited(RW_LOG_ERROR, "capture", "/dev/video0: capture failed"), 1);
    assert_int_equal(count_lines(f, "capture failed"), 2);
    assert_int_equal(count_lines(f, "(499 more like this in the last 61 s)"), 1);
    assert_int_equal(count_lines(f, "ripwatch: error: /dev/video0"), 2);
    /* another key is independent */
    assert_int_equal(rw_log_limited(RW_LOG_WARN, "behind", "dropping"), 1);
    assert_int_equal(rw_log_resolved("capture", "/dev/video0: capturing again"), 501);
    assert_int_equal(count_lines(f, "capturing again (after 501 failures)"), 1);
    assert_int_equal(rw_log_resolved("capture", "again"), 0); /* nothing to resolve */
    /* journald priorities */
    rw_log_set_journal(1);
    rw_log(RW_LOG_WARN, "two\nlines");
    assert_int_equal(count_lines(f, "<4>two lines"), 1);
    rw_log_set_sink(NULL);
    rw_log_set_clock(NULL);
    rw_log_set_journal(-1);
    rw_log_reset();
    fclose(f);
}

/* ---- sd_notify over a real datagram socket --------------------------------- */

static void test_sd_notify(void **st)
{
    (void)st;
    unsetenv("NOTIFY_SOCKET");
    assert_int_equal(rw_sd_notify("READY=1"), 0);
    char path[108];
    snprintf(path, sizeof path, "/tmp/rw-sdn-%d.sock", (int)getpid());
    unlink(path);
    int s = socket(AF_UNIX, SOCK_DGRAM, 0);
    assert_true(s >= 0);
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
    assert_int_equal(bind(s, (struct sockaddr *)&sa, sizeof sa), 0);
    setenv("NOTIFY_SOCKET", path, 1);
    assert_int_equal(rw_sd_notify("READY=1\nSTATUS=ok"), 1);
    char buf[256];
    ssize_t n = recv(s, buf, sizeof buf - 1, 0);
    assert_true(n > 0);
    buf[n] = '\0';
    assert_string_equal(buf, "READY=1\nSTATUS=ok");
    assert_int_equal(rw_sd_notifyf("STATUS=%d frames", 12), 1);
    n = recv(s, buf, sizeof buf - 1, 0);
    buf[n > 0 ? n : 0] = '\0';
    assert_string_equal(buf, "STATUS=12 frames");
    close(s);
    unlink(path);
    /* abstract namespace */
    s = socket(AF_UNIX, SOCK_DGRAM, 0);
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    char name[64];
    int nl = snprintf(name, sizeof name, "rw-sdn-abstract-%d", (int)getpid());
    memcpy(sa.sun_path + 1, name, (size_t)nl);
    assert_int_equal(bind(s, (struct sockaddr *)&sa,
                          (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + nl)),
                     0);
    char env[80];
    snprintf(env, sizeof env, "@%s", name);
    setenv("NOTIFY_SOCKET", env, 1);
    assert_int_equal(rw_sd_notify("WATCHDOG=1"), 1);
    n = recv(s, buf, sizeof buf - 1, 0);
    buf[n > 0 ? n : 0] = '\0';
    assert_string_equal(buf, "WATCHDOG=1");
    close(s);
    /* nobody listening: an error code, not a crash */
    setenv("NOTIFY_SOCKET", "/tmp/rw-sdn-nobody.sock", 1);
    assert_true(rw_sd_notify("READY=1") < 0);
    unsetenv("NOTIFY_SOCKET");
    /* watchdog period: only for this process */
    setenv("WATCHDOG_USEC", "30000000", 1);
    unsetenv("WATCHDOG_PID");
    assert_true(rw_sd_watchdog_usec() == 30000000ULL);
    setenv("WATCHDOG_PID", "1", 1);
    assert_true(rw_sd_watchdog_usec() == 0);
    unsetenv("WATCHDOG_USEC");
    unsetenv("WATCHDOG_PID");
    assert_true(rw_sd_watchdog_usec() == 0);
}

#if RW_HAVE_CXX
/* ---- ripwatch run on the simulated camera: unplug, replug ----------------- */

static void test_live_reconnect(void **st)
{
    (void)st;
    assert_true(rw_live_backoff(0, 30) == 0.5);
    assert_true(rw_live_backoff(3, 30) == 4.0);
    assert_true(rw_live_backoff(10, 30) == 30.0);

    char dir[64];
    snprintf(dir, sizeof dir, "/tmp/rw-live-%d", (int)getpid());
    S.max_w = 96;
    S.max_h = 64;
    S.gone_after = 40; /* unplugged after 40 frames ... */
    S.open_fails = 1;  /* ... the first reopen fails, the next (after back-off) works */
    S.poll_sleep_us = 4000;
    char *argv[] = {"--source",   "v4l2:/dev/sim0",
                    "--out",      dir,
                    "--duration", "2.5",
                    "--set",      "v4l2.width=96",
                    "--set",      "v4l2.height=64",
                    "--set",      "v4l2.format=yuyv",
                    "--set",      "live.snapshot_s=0.3",
                    "--set",      "fusion.window_s=2",
                    "--set",      "input.fps=25",
                    "--set",      "live.reconnect_max_s=0.5",
                    NULL};
    int rc = rw_cmd_run(20, argv);
    assert_int_equal(rc, 0);
    char path[128];
    snprintf(path, sizeof path, "%s/status.json", dir);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char buf[2048];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    long frames = -1, reconnects = -1, wf = -1;
    const char *q = strstr(buf, "\"frames\": ");
    assert_non_null(q);
    frames = strtol(q + 10, NULL, 10);
    q = strstr(buf, "\"reconnects\": ");
    assert_non_null(q);
    reconnects = strtol(q + 14, NULL, 10);
    q = strstr(buf, "\"window_frames\": ");
    assert_non_null(q);
    wf = strtol(q + 17, NULL, 10);
    printf("    live on the simulated camera: %ld frames, %ld reconnects, window %ld frames, "
           "opens %d\n",
           frames, reconnects, wf, S.opens);
    assert_int_equal(reconnects, 1);
    assert_true(frames > 40 + 10); /* it went on capturing after the replug */
    assert_int_equal(wf, 50);
    /* the last snapshot: stopped by --duration, with the camera back (no error) */
    assert_true(strstr(buf, "\"state\": \"stopped\", \"reason\": \"--duration 2.5 s reached\", "
                            "\"error\": null") != NULL);
    /* the same pipeline throughout: the flow count spans the outage */
    snprintf(path, sizeof path, "%s/rips.json", dir);
    f = fopen(path, "r");
    assert_non_null(f);
    static char rj[65536];
    n = fread(rj, 1, sizeof rj - 1, f);
    rj[n] = '\0';
    fclose(f);
    q = strstr(rj, "\"frames_with_flow\": ");
    assert_non_null(q);
    long ff = strtol(q + 20, NULL, 10);
    assert_int_equal(ff, frames - 5); /* fusion.step_s 0.2 s at 25 fps: all but the first 5 */
    assert_false(S.is_open);
    assert_int_equal(S.maps, S.unmaps);
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_negotiation, setup, teardown),
        cmocka_unit_test_setup_teardown(test_streaming_yuyv, setup, teardown),
        cmocka_unit_test_setup_teardown(test_nv12_and_grey, setup, teardown),
        cmocka_unit_test_setup_teardown(test_newest_first, setup, teardown),
        cmocka_unit_test_setup_teardown(test_disappears_and_returns, setup, teardown),
        cmocka_unit_test_setup_teardown(test_stall, setup, teardown),
        cmocka_unit_test_setup_teardown(test_source_names, setup, teardown),
        cmocka_unit_test(test_log_no_flood),
        cmocka_unit_test(test_sd_notify),
#if RW_HAVE_CXX
        cmocka_unit_test_setup_teardown(test_live_reconnect, setup, teardown),
#endif
    };
    return cmocka_run_group_tests_name("v4l2 (simulated device), log, sd_notify", tests, NULL,
                                       NULL);
}
