/* test_sources.c - frame sources: the Y4M reader and writer, and the
 * OpenCV source and shim (real AVI, one whose header states more frames
 * than it holds, PNG image sequences starting anywhere, FFmpeg's log, PNG
 * codec, Farneback). Every test writes its own input files into a mkdtemp
 * directory, reads them back and compares bytes; broken files are made on
 * purpose and must be refused with a message naming the file and frame. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include "rw_cv.h"
#include "rw_cv_tools.h"
#include "rw_error.h"
#include "rw_frame.h"
#include "rw_log.h"
#include "rw_source.h"
#include "rw_y4m.h"

/* ---- helpers ------------------------------------------------------------ */

static char g_dir[256];

static const char *tpath(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", g_dir, name);
    return buf[k];
}

static void write_file(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    if (len)
        assert_int_equal(fwrite(data, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
}

static uint8_t *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    assert_int_equal(fseek(f, 0, SEEK_END), 0);
    long n = ftell(f);
    assert_true(n >= 0);
    rewind(f);
    uint8_t *d = malloc((size_t)n + 1);
    assert_non_null(d);
    assert_int_equal(fread(d, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *len = (size_t)n;
    return d;
}

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

#define assert_contains(hay, needle)                                                               \
    do {                                                                                           \
        const char *h_ = (hay), *n_ = (needle);                                                    \
        if (!strstr(h_, n_))                                                                       \
            fail_msg("message \"%s\" does not contain \"%s\"", h_, n_);                            \
    } while (0)

/* Known plane bytes: plane p, column x, row y, frame f. */
static uint8_t pv(int p, int x, int y, int f)
{
    return (uint8_t)(p * 80 + x * 5 + y * 17 + f * 29 + 3);
}

static void plane_dims(rw_pixfmt fmt, int w, int h, int p, int *pw, int *ph)
{
    if (p == 0 || fmt == RW_PIX_YUV444) {
        *pw = w;
        *ph = h;
    } else {
        *pw = (w + 1) / 2;
        *ph = (h + 1) / 2;
    }
}

static int nplanes(rw_pixfmt fmt)
{
    return fmt == RW_PIX_GRAY8 ? 1 : 3;
}

/* Raw frame payload (planes packed) for hand-made files. */
static size_t make_payload(uint8_t *buf, rw_pixfmt fmt, int w, int h, int f)
{
    size_t o = 0;
    for (int p = 0; p < nplanes(fmt); p++) {
        int pw, ph;
        plane_dims(fmt, w, h, p, &pw, &ph);
        for (int y = 0; y < ph; y++)
            for (int x = 0; x < pw; x++)
                buf[o++] = pv(p, x, y, f);
    }
    return o;
}

static void check_frame(const rw_frame *fr, rw_pixfmt fmt, int w, int h, int f)
{
    assert_int_equal(fr->fmt, fmt);
    assert_int_equal(fr->width, w);
    assert_int_equal(fr->height, h);
    for (int p = 0; p < nplanes(fmt); p++) {
        int pw, ph;
        plane_dims(fmt, w, h, p, &pw, &ph);
        assert_non_null(fr->plane[p]);
        assert_true(fr->stride[p] >= pw);
        for (int y = 0; y < ph; y++)
            for (int x = 0; x < pw; x++) {
                uint8_t got = fr->plane[p][(size_t)y * (size_t)fr->stride[p] + (size_t)x];
                if (got != pv(p, x, y, f))
                    fail_msg("frame %d plane %d (%d,%d): got %u want %u", f, p, x, y, got,
                             pv(p, x, y, f));
            }
    }
}

/* Hand-made Y4M: header line, then nframes of "FRAME<fparams>\n" + payload. */
static void write_y4m(const char *path, const char *header, const char *fparams, rw_pixfmt fmt,
                      int w, int h, int nframes, size_t cut_last)
{
    size_t cap = strlen(header) + (size_t)nframes * (64 + (size_t)w * (size_t)h * 3);
    uint8_t *d = malloc(cap), *payload = malloc((size_t)w * (size_t)h * 3);
    assert_non_null(d);
    assert_non_null(payload);
    size_t n = strlen(header);
    memcpy(d, header, n);
    for (int f = 0; f < nframes; f++) {
        n += (size_t)sprintf((char *)d + n, "FRAME%s\n", fparams);
        size_t pl = make_payload(payload, fmt, w, h, f);
        memcpy(d + n, payload, pl);
        n += pl;
    }
    assert_true(cut_last <= n);
    write_file(path, d, n - cut_last);
    free(payload);
    free(d);
}

/* Open must fail with rc and a message containing the path and want. */
static void expect_open_fail(const char *path, int rc, const char *want)
{
    rw_source *src = (rw_source *)1;
    char err[768];
    int r = rw_source_open(&src, path, err, sizeof err);
    if (r != rc)
        fail_msg("%s: open returned %d (%s), want %d; err \"%s\"", path, r, rw_strerror(r), rc,
                 err);
    assert_null(src);
    assert_contains(err, path);
    assert_contains(err, want);
    assert_null(strchr(err, '\n'));
}

static int rm_tree_files(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    struct dirent *e;
    char p[1024];
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        if (unlink(p) != 0)
            rm_tree_files(p); /* a folder */
    }
    closedir(d);
    return rmdir(dir);
}

static int group_setup(void **state)
{
    (void)state;
    const char *t = getenv("TMPDIR");
    snprintf(g_dir, sizeof g_dir, "%s/rw_sources_XXXXXX", t && *t ? t : "/tmp");
    return mkdtemp(g_dir) ? 0 : -1;
}

static int group_teardown(void **state)
{
    (void)state;
    return rm_tree_files(g_dir) == 0 ? 0 : -1;
}

/* ---- Y4M writer + reader round trips -------------------------------------- */

static void roundtrip_writer(rw_pixfmt fmt, const char *cs_tag, const char *name)
{
    const int w = 7, h = 5, nf = 3;
    const char *path = tpath(name);
    char tmp[600];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);

    rw_y4m_writer *wr = NULL;
    assert_int_equal(rw_y4m_writer_open(&wr, path, w, h, 25, 1, fmt), RW_OK);
    assert_non_null(wr);
    assert_true(file_exists(tmp));
    assert_false(file_exists(path)); /* nothing under the final name yet */

    /* planes with padded strides; the padding must not reach the file */
    uint8_t *buf[3];
    int stride[3];
    for (int p = 0; p < 3; p++) {
        int pw, ph;
        plane_dims(fmt, w, h, p, &pw, &ph);
        stride[p] = pw + 3;
        buf[p] = malloc((size_t)stride[p] * (size_t)ph);
        assert_non_null(buf[p]);
    }
    for (int f = 0; f < nf; f++) {
        rw_frame fr;
        memset(&fr, 0, sizeof fr);
        fr.fmt = fmt;
        fr.width = w;
        fr.height = h;
        for (int p = 0; p < nplanes(fmt); p++) {
            int pw, ph;
            plane_dims(fmt, w, h, p, &pw, &ph);
            memset(buf[p], 0xEE, (size_t)stride[p] * (size_t)ph);
            for (int y = 0; y < ph; y++)
                for (int x = 0; x < pw; x++)
                    buf[p][y * stride[p] + x] = pv(p, x, y, f);
            fr.plane[p] = buf[p];
            fr.stride[p] = stride[p];
        }
        assert_int_equal(rw_y4m_writer_frame(wr, &fr), RW_OK);
    }
    assert_int_equal(rw_y4m_writer_close(wr), RW_OK);
    assert_true(file_exists(path));
    assert_false(file_exists(tmp));
    for (int p = 0; p < 3; p++)
        free(buf[p]);

    /* the exact header, and the exact file size */
    size_t len;
    uint8_t *d = slurp(path, &len);
    char want[128];
    int hl = snprintf(want, sizeof want, "YUV4MPEG2 W7 H5 F25:1 Ip A1:1 %s XCOLORRANGE=LIMITED\n",
                      cs_tag);
    assert_memory_equal(d, want, (size_t)hl);
    size_t payload = 0;
    for (int p = 0; p < nplanes(fmt); p++) {
        int pw, ph;
        plane_dims(fmt, w, h, p, &pw, &ph);
        payload += (size_t)pw * (size_t)ph;
    }
    assert_int_equal(len, (size_t)hl + (size_t)nf * (6 + payload));
    free(d);

    rw_source *src = NULL;
    char err[768];
    assert_int_equal(rw_source_open(&src, path, err, sizeof err), RW_OK);
    assert_string_equal(src->ops->kind, "y4m");
    assert_int_equal(src->width, w);
    assert_int_equal(src->height, h);
    assert_true(fabs(src->fps - 25.0) < 1e-9);
    /* a regular Y4M file: the frame count follows from its size */
    assert_int_equal(src->frames_expected, nf);
    for (int f = 0; f < nf; f++) {
        rw_frame fr;
        int rc = rw_source_read(src, &fr);
        if (rc != RW_OK)
            fail_msg("frame %d: %d %s", f + 1, rc, src->err);
        assert_int_equal(fr.full_range, 0);
        check_frame(&fr, fmt, w, h, f);
    }
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF); /* stays at the end */
    assert_int_equal(src->frames, nf);
    rw_source_close(src);
}

static void test_y4m_writer_420(void **state)
{
    (void)state;
    roundtrip_writer(RW_PIX_YUV420, "C420mpeg2", "w420.y4m");
}

static void test_y4m_writer_444(void **state)
{
    (void)state;
    roundtrip_writer(RW_PIX_YUV444, "C444", "w444.y4m");
}

static void test_y4m_writer_mono(void **state)
{
    (void)state;
    roundtrip_writer(RW_PIX_GRAY8, "Cmono", "wmono.y4m");
}

static void test_y4m_writer_refuses(void **state)
{
    (void)state;
    rw_y4m_writer *wr = (rw_y4m_writer *)1;
    assert_int_equal(rw_y4m_writer_open(&wr, tpath("x.y4m"), 0, 4, 25, 1, RW_PIX_YUV420),
                     RW_EINVAL);
    assert_null(wr);
    assert_int_equal(rw_y4m_writer_open(&wr, tpath("x.y4m"), 4, 4, 25, 1, RW_PIX_BGR24), RW_EUNSUP);
    assert_int_equal(rw_y4m_writer_open(&wr, tpath("no/such/dir/x.y4m"), 4, 4, 25, 1, RW_PIX_GRAY8),
                     RW_ERRNO(ENOENT));

    assert_int_equal(rw_y4m_writer_open(&wr, tpath("ab.y4m"), 4, 4, 25, 1, RW_PIX_GRAY8), RW_OK);
    uint8_t px[16] = {0};
    rw_frame fr = {.fmt = RW_PIX_GRAY8, .width = 4, .height = 3, .plane = {px}, .stride = {4}};
    assert_int_equal(rw_y4m_writer_frame(wr, &fr), RW_ESIZE);
    fr.height = 4;
    fr.fmt = RW_PIX_YUV420;
    assert_int_equal(rw_y4m_writer_frame(wr, &fr), RW_EINVAL);
    fr.fmt = RW_PIX_GRAY8;
    assert_int_equal(rw_y4m_writer_frame(wr, &fr), RW_OK);
    rw_y4m_writer_abort(wr);
    assert_false(file_exists(tpath("ab.y4m")));
    assert_false(file_exists(tpath("ab.y4m.tmp")));
}

/* ---- hand-written Y4M ------------------------------------------------------ */

static void read_all_expect(const char *path, rw_pixfmt fmt, int w, int h, int nf, double fps,
                            int full_range)
{
    rw_source *src = NULL;
    char err[768];
    int rc = rw_source_open_y4m(&src, path, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %d %s", path, rc, err);
    assert_int_equal(src->width, w);
    assert_int_equal(src->height, h);
    assert_true(fabs(src->fps - fps) < 1e-6);
    for (int f = 0; f < nf; f++) {
        rw_frame fr;
        rc = rw_source_read(src, &fr);
        if (rc != RW_OK)
            fail_msg("%s frame %d: %d %s", path, f + 1, rc, src->err);
        assert_int_equal(fr.full_range, full_range);
        check_frame(&fr, fmt, w, h, f);
    }
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    rw_source_close(src);
}

static void test_y4m_hand_444_full_range_frame_params(void **state)
{
    (void)state;
    const char *p = tpath("h444.y4m");
    write_y4m(p, "YUV4MPEG2 W4 H2 F30000:1001 Ip A0:0 C444 XYSCSS=444 XCOLORRANGE=FULL\n",
              " Ixyz Xfoo=bar", RW_PIX_YUV444, 4, 2, 2, 0);
    read_all_expect(p, RW_PIX_YUV444, 4, 2, 2, 30000.0 / 1001.0, 1);
}

static void test_y4m_hand_default_420_odd(void **state)
{
    (void)state;
    /* no C: 4:2:0; odd sizes round the chroma up (3x3 -> 2x2); no F: fps 0;
     * extra spaces and an unknown parameter are tolerated */
    const char *p = tpath("hdef.y4m");
    write_y4m(p, "YUV4MPEG2  W3 H3  Zwhatever I?\n", "", RW_PIX_YUV420, 3, 3, 3, 0);
    read_all_expect(p, RW_PIX_YUV420, 3, 3, 3, 0.0, 0);
}

static void test_y4m_hand_mono_and_420_variants(void **state)
{
    (void)state;
    const char *p = tpath("hmono.y4m");
    write_y4m(p, "YUV4MPEG2 W5 H4 F25:1 Cmono XCOLORRANGE=LIMITED\n", "", RW_PIX_GRAY8, 5, 4, 2, 0);
    read_all_expect(p, RW_PIX_GRAY8, 5, 4, 2, 25.0, 0);
    const char *cs[] = {"C420", "C420jpeg", "C420paldv", "C420mpeg2"};
    for (size_t i = 0; i < 4; i++) {
        char hdr[128];
        snprintf(hdr, sizeof hdr, "YUV4MPEG2 W6 H4 F50:2 %s\n", cs[i]);
        write_y4m(p, hdr, "", RW_PIX_YUV420, 6, 4, 2, 0);
        read_all_expect(p, RW_PIX_YUV420, 6, 4, 2, 25.0, 0);
    }
}

static void test_y4m_truncated_last_frame(void **state)
{
    (void)state;
    const char *p = tpath("trunc.y4m");
    /* 8x4 4:2:0: 32 + 2 * 8 = 48 bytes a frame; cut 10 off the third */
    write_y4m(p, "YUV4MPEG2 W8 H4 F25:1 C420\n", "", RW_PIX_YUV420, 8, 4, 3, 10);
    rw_source *src = NULL;
    char err[768];
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    check_frame(&fr, RW_PIX_YUV420, 8, 4, 0);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    check_frame(&fr, RW_PIX_YUV420, 8, 4, 1);
    assert_int_equal(rw_source_read(src, &fr), RW_ETRUNC);
    assert_contains(src->err, p);
    assert_contains(src->err, "frame 3:");
    assert_contains(src->err, "got 38 of 48 bytes");
    assert_int_equal(rw_source_read(src, &fr), RW_ETRUNC); /* sticky */
    assert_int_equal(src->frames, 2);
    rw_source_close(src);

    /* cut inside the third frame's marker */
    write_y4m(p, "YUV4MPEG2 W8 H4 F25:1 C420\n", "", RW_PIX_YUV420, 8, 4, 3, 48 + 3);
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_ETRUNC);
    assert_contains(src->err, "frame 3:");
    assert_contains(src->err, "frame header");
    rw_source_close(src);

    /* header without its newline */
    write_file(p, "YUV4MPEG2 W8 H4", 15);
    expect_open_fail(p, RW_ETRUNC, "header");
}

static void test_y4m_refused_headers(void **state)
{
    (void)state;
    const char *p = tpath("bad.y4m");
    write_file(p, "YUV4MPEG3 W8 H4\nFRAME\n", 22);
    expect_open_fail(p, RW_EFORMAT, "not a Y4M file");
    write_file(p, "\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
    expect_open_fail(p, RW_EFORMAT, "not a Y4M file");
    write_file(p, "YUV", 3);
    expect_open_fail(p, RW_EFORMAT, "not a Y4M file");
    write_file(p, "", 0);
    expect_open_fail(p, RW_EFORMAT, "empty file");
    write_file(p, "YUV4MPEG2 H4 F25:1\n", 19);
    expect_open_fail(p, RW_EFORMAT, "width");
    write_file(p, "YUV4MPEG2 W8 F25:1\n", 19);
    expect_open_fail(p, RW_EFORMAT, "height");
    write_file(p, "YUV4MPEG2\n", 10);
    expect_open_fail(p, RW_EFORMAT, "width");
    write_file(p, "YUV4MPEG2 W8x H4\n", 17);
    expect_open_fail(p, RW_EFORMAT, "W8x");
    write_file(p, "YUV4MPEG2 W-8 H4\n", 17);
    expect_open_fail(p, RW_EFORMAT, "width");
    write_file(p, "YUV4MPEG2 W20000 H4\n", 20);
    expect_open_fail(p, RW_ERANGE, "20000x4 out of range");
    write_file(p, "YUV4MPEG2 W0 H4\n", 16);
    expect_open_fail(p, RW_ERANGE, "out of range");
    write_file(p, "YUV4MPEG2 W8 H4 F25\n", 20);
    expect_open_fail(p, RW_EFORMAT, "frame rate");

    const char *bad_cs[] = {"422", "444alpha", "420p10", "411", "mono16"};
    for (size_t i = 0; i < sizeof bad_cs / sizeof bad_cs[0]; i++) {
        char h[128], want[64];
        int n = snprintf(h, sizeof h, "YUV4MPEG2 W8 H4 F25:1 C%s\n", bad_cs[i]);
        write_file(p, h, (size_t)n);
        snprintf(want, sizeof want, "unsupported colour space \"C%s\"", bad_cs[i]);
        expect_open_fail(p, RW_EUNSUP, want);
    }
    const char il[] = {'t', 'b', 'm'};
    for (size_t i = 0; i < 3; i++) {
        char h[64];
        int n = snprintf(h, sizeof h, "YUV4MPEG2 W8 H4 F25:1 I%c C420\n", il[i]);
        write_file(p, h, (size_t)n);
        expect_open_fail(p, RW_EUNSUP, "interlaced");
    }
    write_file(p, "YUV4MPEG2 W8 H4 Ix\n", 19);
    expect_open_fail(p, RW_EFORMAT, "interlace");

    /* header line longer than the limit */
    char *big = malloc(6000);
    assert_non_null(big);
    memcpy(big, "YUV4MPEG2 W8 H4 ", 16);
    memset(big + 16, 'A', 6000 - 17);
    big[5999] = '\n';
    write_file(p, big, 6000);
    expect_open_fail(p, RW_EFORMAT, "longer than");
    free(big);

    /* missing file */
    expect_open_fail(tpath("missing.y4m"), RW_ERRNO(ENOENT), "cannot open");
}

static void test_y4m_corrupt_marker(void **state)
{
    (void)state;
    const char *p = tpath("framx.y4m");
    const char *hdr = "YUV4MPEG2 W4 H2 F25:1 Cmono\n";
    uint8_t d[128];
    size_t n = strlen(hdr);
    memcpy(d, hdr, n);
    memcpy(d + n, "FRAME\n", 6);
    n += 6;
    n += make_payload(d + n, RW_PIX_GRAY8, 4, 2, 0);
    memcpy(d + n, "FRAMX\n", 6);
    n += 6;
    n += make_payload(d + n, RW_PIX_GRAY8, 4, 2, 1);
    write_file(p, d, n);

    rw_source *src = NULL;
    char err[768];
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    check_frame(&fr, RW_PIX_GRAY8, 4, 2, 0);
    assert_int_equal(rw_source_read(src, &fr), RW_EFORMAT);
    assert_contains(src->err, p);
    assert_contains(src->err, "frame 2:");
    assert_contains(src->err, "\"FRAMX\"");
    rw_source_close(src);

    /* "FRAMES" and garbage instead of the first marker */
    memcpy(d + strlen(hdr), "FRAMES", 6);
    write_file(p, d, n);
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_EFORMAT);
    assert_contains(src->err, "frame 1:");
    assert_contains(src->err, "FRAMES");
    rw_source_close(src);
    memcpy(d + strlen(hdr), "\x01\x02\n\xff\x00\x00", 6);
    write_file(p, d, n);
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_EFORMAT);
    assert_contains(src->err, "frame 1:");
    assert_contains(src->err, "\\x01\\x02\\x0a");
    assert_null(strchr(src->err, '\n'));
    rw_source_close(src);
}

/* Standard input ("-") fed through a pipe by a child that writes in small
 * pieces, so reads come back short. */
static void test_y4m_stdin_pipe(void **state)
{
    (void)state;
    const char *p = tpath("pipe.y4m");
    write_y4m(p, "YUV4MPEG2 W9 H7 F10:1 C420jpeg\n", "", RW_PIX_YUV420, 9, 7, 4, 0);
    size_t len;
    uint8_t *d = slurp(p, &len);

    int fds[2];
    assert_int_equal(pipe(fds), 0);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        close(fds[0]);
        for (size_t o = 0; o < len;) {
            size_t k = len - o < 13 ? len - o : 13;
            ssize_t wr = write(fds[1], d + o, k);
            if (wr <= 0)
                _exit(1);
            o += (size_t)wr;
            nanosleep(&(struct timespec){0, 200000}, NULL);
        }
        _exit(0);
    }
    close(fds[1]);
    int saved = dup(0);
    assert_true(saved >= 0);
    assert_int_equal(dup2(fds[0], 0), 0);
    close(fds[0]);

    rw_source *src = NULL;
    char err[768];
    int rc = rw_source_open(&src, "-", err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open -: %s", err);
    assert_string_equal(src->ops->kind, "y4m");
    assert_string_equal(src->name, "-");
    for (int f = 0; f < 4; f++) {
        rw_frame fr;
        rc = rw_source_read(src, &fr);
        if (rc != RW_OK)
            fail_msg("frame %d: %s", f + 1, src->err);
        check_frame(&fr, RW_PIX_YUV420, 9, 7, f);
    }
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    rw_source_close(src);

    assert_int_equal(dup2(saved, 0), 0);
    close(saved);
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    assert_true(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    free(d);
}

static void test_dispatch(void **state)
{
    (void)state;
    const char *p = tpath("UPPER.Y4M");
    write_y4m(p, "YUV4MPEG2 W2 H2 Cmono\n", "", RW_PIX_GRAY8, 2, 2, 1, 0);
    rw_source *src = NULL;
    char err[768];
    assert_int_equal(rw_source_open(&src, p, err, sizeof err), RW_OK);
    assert_string_equal(src->ops->kind, "y4m");
    rw_source_close(src);
    rw_source_close(NULL);
    assert_int_equal(rw_source_open(&src, "", err, sizeof err), RW_EINVAL);
    assert_null(src);
    /* a .y4m that is really something else is still read as Y4M */
    const char *q = tpath("text.y4m");
    write_file(q, "hello\n", 6);
    expect_open_fail(q, RW_EFORMAT, "not a Y4M file");
}

/* ---- OpenCV ----------------------------------------------------------------- */

static double mean_abs_diff(const uint8_t *a, int astride, const uint8_t *b, int w, int h)
{
    double s = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w * 3; x++)
            s += fabs((double)a[(size_t)y * (size_t)astride + (size_t)x] -
                      (double)b[(size_t)y * (size_t)w * 3 + (size_t)x]);
    return s / ((double)w * h * 3);
}

static void test_cv_pattern_values(void **state)
{
    (void)state;
    uint8_t px[4 * 3 * 3];
    rw_cv_test_pattern(px, 4, 3, 2);
    /* (x=3, y=1): B = 255, G = 127, R = 40 + 46 */
    const uint8_t *q = px + (1 * 4 + 3) * 3;
    assert_int_equal(q[0], 255);
    assert_int_equal(q[1], 127);
    assert_int_equal(q[2], 86);
    assert_int_equal(px[0], 0);
    assert_int_equal(px[1], 0);
}

static void test_cv_avi_roundtrip(void **state)
{
    (void)state;
    const int w = 64, h = 48, nf = 12;
    const char *p = tpath("clip.avi");
    int rc = rw_cv_write_test_video(p, w, h, nf, 25.0);
    if (rc != RW_OK)
        fail_msg("write test video: %s", rw_cv_last_error());

    rw_source *src = NULL;
    char err[768];
    rc = rw_source_open(&src, p, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %s", p, err);
    assert_string_equal(src->ops->kind, "opencv");
    assert_int_equal(src->width, w);
    assert_int_equal(src->height, h);
    assert_true(fabs(src->fps - 25.0) < 0.01);
    assert_int_equal(src->frames_expected, nf);

    uint8_t *want = malloc((size_t)w * h * 3), *next = malloc((size_t)w * h * 3);
    assert_non_null(want);
    assert_non_null(next);
    int got = 0;
    rw_frame fr;
    while ((rc = rw_source_read(src, &fr)) == RW_OK) {
        assert_int_equal(fr.fmt, RW_PIX_BGR24);
        assert_int_equal(fr.width, w);
        assert_int_equal(fr.height, h);
        assert_true(fr.stride[0] >= w * 3);
        rw_cv_test_pattern(want, w, h, got);
        rw_cv_test_pattern(next, w, h, got + 1);
        double e = mean_abs_diff(fr.plane[0], fr.stride[0], want, w, h);
        double e2 = mean_abs_diff(fr.plane[0], fr.stride[0], next, w, h);
        if (e > 4.0)
            fail_msg("frame %d: mean abs error %.2f (MJPG should keep it small)", got + 1, e);
        assert_true(e < e2); /* it is this frame, not the next one */
        got++;
    }
    assert_int_equal(rc, RW_EEOF);
    assert_int_equal(got, nf);
    assert_int_equal(src->frames, nf);
    assert_contains(src->err, "end of video");
    rw_source_close(src);
    free(want);
    free(next);
}

static void test_cv_avi_truncated(void **state)
{
    (void)state;
    const int w = 160, h = 120, nf = 30;
    const char *full = tpath("long.avi"), *half = tpath("half.avi");
    int rc = rw_cv_write_test_video(full, w, h, nf, 25.0);
    if (rc != RW_OK)
        fail_msg("write test video: %s", rw_cv_last_error());
    size_t len;
    uint8_t *d = slurp(full, &len);
    write_file(half, d, len / 2);
    free(d);

    rw_source *src = NULL;
    char err[768];
    rc = rw_source_open(&src, half, err, sizeof err);
    if (rc != RW_OK) { /* acceptable: refused at open, clearly */
        assert_true(rc == RW_EFORMAT);
        assert_contains(err, half);
        print_message("truncated AVI refused at open: %s\n", err);
        return;
    }
    rw_frame fr;
    int got = 0;
    while ((rc = rw_source_read(src, &fr)) == RW_OK)
        got++;
    print_message("truncated AVI: %d of %d frames, then %s: %s\n", got, nf, rw_strerror(rc),
                  src->err);
    assert_true(got < nf);
    /* FFmpeg's decoder reported the cut (the last JPEG is incomplete): an
     * error, not the end of the video, at the frame of the first error */
    assert_int_equal(rc, RW_ETRUNC);
    assert_contains(src->err, half);
    assert_contains(src->err, ": video ends early or is corrupt (FFmpeg: ");
    char want[64];
    snprintf(want, sizeof want, "%d frames decoded)", got);
    assert_contains(src->err, want);
    int at = 0;
    const char *fp = strstr(src->err, ": frame ");
    assert_non_null(fp);
    assert_int_equal(sscanf(fp, ": frame %d:", &at), 1);
    assert_true(at >= 1 && at <= got + 1);
    assert_int_equal(rw_source_read(src, &fr), rc); /* sticky */
    rw_source_close(src);
}


/* Set the total-frames fields of an AVI's headers (avih dwTotalFrames, the
 * video strh dwLength, OpenDML dmlh dwTotalFrames) to n: a container that
 * states more frames than it holds. Returns how many fields were set. */
static int avi_state_frames(uint8_t *b, size_t len, size_t off, size_t end, uint32_t n)
{
    int set = 0;
    while (off + 8 <= end && end <= len) {
        uint32_t size = (uint32_t)b[off + 4] | (uint32_t)b[off + 5] << 8 |
                        (uint32_t)b[off + 6] << 16 | (uint32_t)b[off + 7] << 24;
        size_t body = off + 8;
        if (body + size > len)
            break;
        uint8_t le[4] = {(uint8_t)n, (uint8_t)(n >> 8), (uint8_t)(n >> 16), (uint8_t)(n >> 24)};
        if (!memcmp(b + off, "RIFF", 4) || !memcmp(b + off, "LIST", 4)) {
            if (memcmp(b + body, "movi", 4) != 0)
                set += avi_state_frames(b, len, body + 4, body + size, n);
        } else if (!memcmp(b + off, "avih", 4) && size >= 20) {
            memcpy(b + body + 16, le, 4);
            set++;
        } else if (!memcmp(b + off, "strh", 4) && size >= 36 && !memcmp(b + body, "vids", 4)) {
            memcpy(b + body + 32, le, 4);
            set++;
        } else if (!memcmp(b + off, "dmlh", 4) && size >= 4) {
            memcpy(b + body, le, 4);
            set++;
        }
        off = body + size + (size & 1);
    }
    return set;
}

static void test_cv_avi_states_more_frames(void **state)
{
    (void)state;
    const int w = 64, h = 48, nf = 20, stated = 31;
    const char *p = tpath("over.avi");
    int rc = rw_cv_write_test_video(p, w, h, nf, 25.0);
    if (rc != RW_OK)
        fail_msg("write test video: %s", rw_cv_last_error());
    size_t len;
    uint8_t *d = slurp(p, &len);
    assert_true(avi_state_frames(d, len, 0, len, (uint32_t)stated) >= 2);
    write_file(p, d, len);
    free(d);

    rw_source *src = NULL;
    char err[768];
    rc = rw_source_open(&src, p, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %s", p, err);
    /* OpenCV takes the header's count: the test does exercise an estimate
     * above the real number */
    assert_int_equal(src->frames_expected, stated);
    rw_frame fr;
    int got = 0;
    while ((rc = rw_source_read(src, &fr)) == RW_OK)
        got++;
    /* the decoder ended cleanly: that is the end of the video */
    assert_int_equal(got, nf);
    assert_int_equal(rc, RW_EEOF);
    char want[64];
    snprintf(want, sizeof want, "end of video after %d frames", nf);
    assert_contains(src->err, want);
    rw_source_close(src);
}

/* fd 2 into a file while fn runs; returns what was written there. */
static char *capture_stderr(void (*fn)(void *), void *arg)
{
    const char *cap = tpath("stderr.txt");
    fflush(stderr);
    int saved = dup(2);
    int fd = open(cap, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    assert_true(saved >= 0 && fd >= 0);
    dup2(fd, 2);
    close(fd);
    fn(arg);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    size_t n;
    char *text = (char *)slurp(cap, &n);
    text[n] = '\0';
    return text;
}

static void open_expect_fail(void *path)
{
    rw_source *src = NULL;
    char err[768];
    assert_int_not_equal(rw_source_open(&src, (const char *)path, err, sizeof err), RW_OK);
    assert_null(src);
}

static void test_cv_ffmpeg_log_routed(void **state)
{
    (void)state;
    /* an MP4 without its index: FFmpeg's demuxer says "moov atom not found" */
    const char *p = tpath("nomoov.mp4");
    static const uint8_t mp4[] = {0,   0,   0,   24,  'f', 't', 'y', 'p', 'i', 's', 'o', 'm',
                                  0,   0,   2,   0,   'i', 's', 'o', 'm', 'm', 'p', '4', '1',
                                  0,   0,   0,   8,   'f', 'r', 'e', 'e', 0,   0,   0,   16,
                                  'm', 'd', 'a', 't', 1,   2,   3,   4,   5,   6,   7,   8};
    write_file(p, mp4, sizeof mp4);
    const char *logp = tpath("log.txt");
    FILE *log = fopen(logp, "w+");
    assert_non_null(log);
    rw_log_set_sink(log);
    rw_log_set_journal(0);
    /* default level: nothing from FFmpeg, neither on stderr nor in the log */
    rw_log_set_level(RW_LOG_INFO);
    char *out = capture_stderr(open_expect_fail, (void *)p);
    if (out[0])
        fail_msg("stderr got \"%s\"", out);
    free(out);
    fflush(log);
    assert_int_equal(ftell(log), 0);
    /* verbose: FFmpeg's line comes through ripwatch's log, still not stderr */
    rw_log_set_level(RW_LOG_DEBUG);
    out = capture_stderr(open_expect_fail, (void *)p);
    if (out[0])
        fail_msg("stderr got \"%s\"", out);
    free(out);
    rw_log_set_level(RW_LOG_INFO);
    rw_log_set_sink(NULL);
    rw_log_set_journal(-1);
    fclose(log);
    size_t n;
    char *text = (char *)slurp(logp, &n);
    text[n] = '\0';
    assert_contains(text, "ripwatch: debug: ffmpeg: ");
    assert_contains(text, "moov atom not found\n");
    assert_true(strstr(text, "[mov,") == NULL); /* one line of ours, not FFmpeg's */
    free(text);
}

static void test_cv_refused(void **state)
{
    (void)state;
    expect_open_fail(tpath("nope.mp4"), RW_ERRNO(ENOENT), ": no such file");
    const char *t = tpath("notes.mp4");
    write_file(t, "this is a text file, not a video\n", 33);
    expect_open_fail(t, RW_EFORMAT, "cannot open as video (OpenCV could not decode it)");
    const char *e = tpath("empty.avi");
    write_file(e, "", 0);
    expect_open_fail(e, RW_EFORMAT, "cannot open as video");
    expect_open_fail(g_dir, RW_ERRNO(EISDIR), "is a directory");
    expect_open_fail(tpath("nope_%04d.png"), RW_ERRNO(ENOENT), "no such file");
    expect_open_fail(tpath("bad_%s.png"), RW_EINVAL, "pattern");
}

static void write_png(const char *path, const uint8_t *rgb, int w, int h, int ch)
{
    uint8_t *png = NULL;
    size_t n = 0;
    int rc = rw_cv_encode_png(rgb, w, h, ch, &png, &n);
    if (rc != RW_OK)
        fail_msg("encode: %s", rw_cv_last_error());
    assert_true(n > 8);
    assert_memory_equal(png, "\x89PNG\r\n\x1a\n", 8);
    write_file(path, png, n);
    free(png);
}

static void fill_rgb(uint8_t *px, int w, int h, int f)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            for (int c = 0; c < 3; c++)
                px[((size_t)y * w + x) * 3 + c] = pv(c, x, y, f);
}

static void test_cv_image_sequence(void **state)
{
    (void)state;
    const int w = 10, h = 6;
    uint8_t rgb[10 * 6 * 3];
    char name[64];
    for (int f = 0; f < 3; f++) {
        fill_rgb(rgb, w, h, f);
        snprintf(name, sizeof name, "seq_%04d.png", f);
        write_png(tpath(name), rgb, w, h, 3);
    }
    const char *pat = tpath("seq_%04d.png");
    rw_source *src = NULL;
    char err[768];
    int rc = rw_source_open(&src, pat, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %s", pat, err);
    assert_int_equal(src->width, w);
    assert_int_equal(src->height, h);
    assert_int_equal(src->frames_expected, 3);
    assert_true(src->fps == 0.0);
    rw_frame fr;
    int got = 0;
    while ((rc = rw_source_read(src, &fr)) == RW_OK) {
        assert_int_equal(fr.fmt, RW_PIX_BGR24);
        fill_rgb(rgb, w, h, got);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                const uint8_t *b = fr.plane[0] + (size_t)y * fr.stride[0] + (size_t)x * 3;
                const uint8_t *r = rgb + ((size_t)y * w + x) * 3;
                if (b[0] != r[2] || b[1] != r[1] || b[2] != r[0])
                    fail_msg("frame %d (%d,%d): BGR %u %u %u, want %u %u %u", got + 1, x, y, b[0],
                             b[1], b[2], r[2], r[1], r[0]);
            }
        got++;
    }
    assert_int_equal(rc, RW_EEOF);
    assert_int_equal(got, 3);
    rw_source_close(src);

    /* starting at 1 works too, and gray PNGs come out as BGR */
    uint8_t gray[10 * 6];
    for (int i = 0; i < w * h; i++)
        gray[i] = (uint8_t)(i * 4);
    for (int f = 1; f <= 2; f++) {
        snprintf(name, sizeof name, "g%d.png", f);
        write_png(tpath(name), gray, w, h, 1);
    }
    rc = rw_source_open(&src, tpath("g%d.png"), err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open g%%d.png: %s", err);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    for (int i = 0; i < w * h; i++) {
        const uint8_t *b = fr.plane[0] + (size_t)(i / w) * fr.stride[0] + (size_t)(i % w) * 3;
        assert_true(b[0] == gray[i] && b[1] == gray[i] && b[2] == gray[i]);
    }
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    rw_source_close(src);
}


static void test_cv_image_sequence_start(void **state)
{
    (void)state;
    const int w = 6, h = 4;
    uint8_t rgb[6 * 4 * 3];
    char name[64];
    mkdir(tpath("st"), 0755);
    /* cam0_2000 .. cam0_2003, and names that are not of the pattern */
    for (int f = 0; f < 4; f++) {
        fill_rgb(rgb, w, h, f);
        snprintf(name, sizeof name, "st/cam0_%04d.png", 2000 + f);
        write_png(tpath(name), rgb, w, h, 3);
    }
    write_png(tpath("st/cam0_12.png"), rgb, w, h, 3);   /* %04d would be cam0_0012 */
    write_png(tpath("st/cam0_1999.jpg"), rgb, w, h, 3); /* another suffix */
    write_file(tpath("st/cam0_x.png"), "x", 1);
    const char *pat = tpath("st/cam0_%04d.png");
    rw_source *src = NULL;
    char err[768];
    int rc = rw_source_open(&src, pat, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %s", pat, err);
    assert_int_equal(src->sequence, 1);
    assert_int_equal(src->start_number, 2000);
    assert_int_equal(src->frames_expected, 4);
    assert_true(src->fps == 0.0);
    rw_frame fr;
    int got = 0;
    while ((rc = rw_source_read(src, &fr)) == RW_OK) {
        fill_rgb(rgb, w, h, got);
        const uint8_t *b = fr.plane[0] + (size_t)(h - 1) * fr.stride[0] + (size_t)(w - 1) * 3;
        const uint8_t *r = rgb + ((size_t)(h - 1) * w + (w - 1)) * 3;
        assert_true(b[0] == r[2] && b[1] == r[1] && b[2] == r[0]); /* image 2000 + got */
        got++;
    }
    assert_int_equal(rc, RW_EEOF);
    assert_int_equal(got, 4);
    assert_contains(src->err, "cam0_2004.png is not there");
    rw_source_close(src);

    /* a chosen start */
    assert_int_equal(rw_source_open_at(&src, pat, 2002, err, sizeof err), RW_OK);
    assert_int_equal(src->start_number, 2002);
    assert_int_equal(src->frames_expected, 2);
    rw_source_close(src);
    assert_int_equal(rw_source_open_at(&src, pat, 7, err, sizeof err), RW_ERRNO(ENOENT));
    assert_null(src);
    assert_contains(err, "cam0_0007.png (start number 7)");
    /* %d: no padding, so cam0_12.png is image 12 (and the first) */
    assert_int_equal(rw_source_open(&src, tpath("st/cam0_%d.png"), err, sizeof err), RW_OK);
    assert_int_equal(src->start_number, 12);
    assert_int_equal(src->frames_expected, 1);
    rw_source_close(src);

    /* a gap ends the sequence, as in ffmpeg's image2 */
    remove(tpath("st/cam0_2002.png"));
    assert_int_equal(rw_source_open(&src, pat, err, sizeof err), RW_OK);
    assert_int_equal(src->frames_expected, 2);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    rw_source_close(src);

    /* a corrupt image in the sequence: an error naming it, sticky */
    write_file(tpath("st/cam0_2001.png"), "\x89PNG\r\n\x1a\n garbage", 17);
    assert_int_equal(rw_source_open(&src, pat, err, sizeof err), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_EFORMAT);
    assert_contains(src->err, "frame 2: ");
    assert_contains(src->err, "cam0_2001.png cannot be read as an image");
    assert_int_equal(rw_source_read(src, &fr), RW_EFORMAT);
    rw_source_close(src);

    /* nothing of the pattern: one line naming the folder */
    rc = rw_source_open(&src, tpath("st/other_%04d.png"), err, sizeof err);
    assert_int_equal(rc, RW_ERRNO(ENOENT));
    assert_contains(err, "other_%04d.png: no such file (no file in ");
    rc = rw_source_open(&src, tpath("nodir/cam0_%04d.png"), err, sizeof err);
    assert_int_equal(rc, RW_ERRNO(ENOENT));
    assert_contains(err, "nodir: No such file or directory");
    rc = rw_source_open(&src, tpath("run_%02d/img.png"), err, sizeof err);
    assert_int_equal(rc, RW_EINVAL);
    assert_contains(err, "the number must be in the file's name");
}

static void test_cv_image_sequence_size_change(void **state)
{
    (void)state;
    uint8_t rgb[9 * 6 * 3];
    char name[64];
    for (int f = 0; f < 3; f++) {
        int w = f == 1 ? 9 : 8;
        fill_rgb(rgb, w, 6, f);
        snprintf(name, sizeof name, "dz_%03d.png", f);
        write_png(tpath(name), rgb, w, 6, 3);
    }
    const char *pat = tpath("dz_%03d.png");
    rw_source *src = NULL;
    char err[768];
    int rc = rw_source_open(&src, pat, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("open %s: %s", pat, err);
    rw_frame fr;
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(rw_source_read(src, &fr), RW_ESIZE);
    assert_contains(src->err, pat);
    assert_contains(src->err, "frame 2: size changed from 8x6 to 9x6");
    /* not sticky: the third frame has the right size again */
    assert_int_equal(rw_source_read(src, &fr), RW_OK);
    assert_int_equal(fr.width, 8);
    assert_int_equal(rw_source_read(src, &fr), RW_EEOF);
    rw_source_close(src);
}

static void test_cv_png_roundtrip(void **state)
{
    (void)state;
    const int w = 13, h = 7;
    uint8_t rgb[13 * 7 * 3], gray[13 * 7];
    fill_rgb(rgb, w, h, 5);
    for (int i = 0; i < w * h; i++)
        gray[i] = (uint8_t)(255 - i * 2);
    write_png(tpath("rgb.png"), rgb, w, h, 3);
    write_png(tpath("gray.png"), gray, w, h, 1);

    uint8_t *px = NULL;
    int rw = 0, rh = 0;
    assert_int_equal(rw_cv_read_image(tpath("rgb.png"), 3, &px, &rw, &rh), RW_OK);
    assert_int_equal(rw, w);
    assert_int_equal(rh, h);
    assert_memory_equal(px, rgb, sizeof rgb);
    free(px);
    assert_int_equal(rw_cv_read_image(tpath("gray.png"), 1, &px, &rw, &rh), RW_OK);
    assert_memory_equal(px, gray, sizeof gray);
    free(px);
    /* gray file read as RGB: three equal channels */
    assert_int_equal(rw_cv_read_image(tpath("gray.png"), 3, &px, &rw, &rh), RW_OK);
    for (int i = 0; i < w * h; i++)
        assert_true(px[i * 3] == gray[i] && px[i * 3 + 1] == gray[i] && px[i * 3 + 2] == gray[i]);
    free(px);

    const char *missing = tpath("missing.png");
    assert_int_equal(rw_cv_read_image(missing, 3, &px, &rw, &rh), RW_ERRNO(ENOENT));
    assert_null(px);
    assert_contains(rw_cv_last_error(), missing);
    const char *txt = tpath("text.png");
    write_file(txt, "not a png", 9);
    assert_int_equal(rw_cv_read_image(txt, 1, &px, &rw, &rh), RW_EFORMAT);
    assert_contains(rw_cv_last_error(), txt);
    assert_int_equal(rw_cv_read_image(txt, 2, &px, &rw, &rh), RW_EINVAL);

    uint8_t *png = NULL;
    size_t n = 0;
    assert_int_equal(rw_cv_encode_png(rgb, 0, h, 3, &png, &n), RW_EINVAL);
    assert_int_equal(rw_cv_encode_png(rgb, w, h, 4, &png, &n), RW_EINVAL);
    assert_null(png);
}

static void test_cv_farneback_shift(void **state)
{
    (void)state;
    const int w = 64, h = 48;
    uint8_t *a = malloc((size_t)w * h), *b = malloc((size_t)w * h);
    float *flow = malloc(sizeof(float) * 2 * (size_t)w * h);
    assert_non_null(a);
    assert_non_null(b);
    assert_non_null(flow);
    /* smooth texture; b is a moved 2 px right */
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            a[y * w + x] = (uint8_t)(128 + 60 * sin(x * 0.35) * cos(y * 0.3));
            b[y * w + x] = (uint8_t)(128 + 60 * sin((x - 2) * 0.35) * cos(y * 0.3));
        }
    assert_int_equal(rw_cv_set_threads(1), RW_OK);
    assert_int_equal(rw_cv_farneback(a, b, w, h, flow), RW_OK);
    double su = 0, sv = 0;
    int n = 0;
    for (int y = 12; y < h - 12; y++)
        for (int x = 12; x < w - 12; x++) {
            su += flow[(y * w + x) * 2];
            sv += flow[(y * w + x) * 2 + 1];
            n++;
        }
    su /= n;
    sv /= n;
    if (fabs(su - 2.0) > 0.3 || fabs(sv) > 0.3)
        fail_msg("mean flow (%.3f, %.3f), want (2, 0)", su, sv);
    assert_int_equal(rw_cv_farneback(a, b, 0, h, flow), RW_EINVAL);
    assert_int_equal(rw_cv_set_threads(-1), RW_OK);
    free(a);
    free(b);
    free(flow);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_y4m_writer_420),
        cmocka_unit_test(test_y4m_writer_444),
        cmocka_unit_test(test_y4m_writer_mono),
        cmocka_unit_test(test_y4m_writer_refuses),
        cmocka_unit_test(test_y4m_hand_444_full_range_frame_params),
        cmocka_unit_test(test_y4m_hand_default_420_odd),
        cmocka_unit_test(test_y4m_hand_mono_and_420_variants),
        cmocka_unit_test(test_y4m_truncated_last_frame),
        cmocka_unit_test(test_y4m_refused_headers),
        cmocka_unit_test(test_y4m_corrupt_marker),
        cmocka_unit_test(test_y4m_stdin_pipe),
        cmocka_unit_test(test_dispatch),
        cmocka_unit_test(test_cv_pattern_values),
        cmocka_unit_test(test_cv_avi_roundtrip),
        cmocka_unit_test(test_cv_avi_truncated),
        cmocka_unit_test(test_cv_avi_states_more_frames),
        cmocka_unit_test(test_cv_ffmpeg_log_routed),
        cmocka_unit_test(test_cv_refused),
        cmocka_unit_test(test_cv_image_sequence),
        cmocka_unit_test(test_cv_image_sequence_start),
        cmocka_unit_test(test_cv_image_sequence_size_change),
        cmocka_unit_test(test_cv_png_roundtrip),
        cmocka_unit_test(test_cv_farneback_shift),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
