/* test_util.c - the small shared pieces: arena, reciprocal and square
 * root, error texts, bilinear resize and colour map, PGM/PPM files, atomic
 * writes and the output directory's check. */
#define _DEFAULT_SOURCE
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "rw_arena.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_fixed.h"
#include "rw_heatmap.h"
#include "rw_plane.h"
#include "rw_pnm.h"

static void test_arena(void **state)
{
    (void)state;
    rw_arena a;
    rw_arena_measure(&a);
    assert_null(rw_arena_alloc(&a, 10));
    assert_null(rw_arena_alloc(&a, 65));
    assert_int_equal(a.used, RW_ALIGN + 64 + 128);
    /* A misaligned block still hands out aligned pointers, within size. */
    uint8_t *mem = malloc(1000);
    rw_arena_init(&a, mem + 3, 997);
    uint8_t *p = rw_arena_alloc(&a, 100), *q = rw_arena_alloc(&a, 1);
    assert_non_null(p);
    assert_int_equal((uintptr_t)p % RW_ALIGN, 0);
    assert_int_equal((uintptr_t)q % RW_ALIGN, 0);
    assert_true(q >= p + 100);
    assert_null(rw_arena_alloc(&a, 2000));
    assert_true(a.failed);
    assert_null(rw_arena_array(&a, SIZE_MAX / 2, 4)); /* overflow */
    free(mem);
}

/* floor(sqrt(x)) bit by bit: the reference for rw_isqrt64 */
static uint32_t isqrt_bits(uint64_t x)
{
    uint64_t r = 0, bit = (uint64_t)1 << 62;
    while (bit > x)
        bit >>= 2;
    while (bit) {
        if (x >= r + bit) {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)r;
}

static void test_recip_and_isqrt(void **state)
{
    (void)state;
    double worst = 0;
    uint32_t ds[] = {1, 2, 3, 7, 40, 1000, 65535, 65536, 4097 * 4095, 0x7fffffffu, 0xffffffffu};
    for (size_t k = 0; k < sizeof ds / sizeof ds[0]; k++) {
        int s;
        uint32_t m = rw_recip_u32(ds[k], &s);
        double v = ldexp((double)m, -s) * ds[k];
        worst = fmax(worst, fabs(v - 1));
    }
    for (uint32_t d = 1; d < 3000000; d += 7919) {
        int s;
        uint32_t m = rw_recip_u32(d, &s);
        worst = fmax(worst, fabs(ldexp((double)m, -s) * d - 1));
    }
    assert_true(worst < ldexp(1, -27));
    uint64_t xs[] = {0, 1, 2, 3, 4, 15, 16, 17, 99, 1ull << 40, (1ull << 62) + 12345, UINT64_MAX};
    for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
        uint64_t r = rw_isqrt64(xs[k]);
        assert_true(r * r <= xs[k]);
        assert_true((r + 1) * (r + 1) > xs[k] || r == 0xffffffffu);
    }
    /* against the bit-by-bit root: around every square (where a double's
     * root can land on the wrong side) and on random values of every size */
    uint64_t seed = 88172645463325252ull;
    for (int k = 0; k < 200000; k++) {
        seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
        uint64_t x = seed >> (k % 64);
        if (k % 3 == 0) { /* q^2 - 1, q^2, q^2 + 1 */
            uint64_t q = x >> 32;
            x = q * q + (uint64_t)(k % 9 / 3) - 1;
        }
        assert_int_equal(rw_isqrt64(x), isqrt_bits(x));
    }
    for (uint64_t x = 0; x < 70000; x++)
        assert_int_equal(rw_isqrt64(x), isqrt_bits(x));
    assert_int_equal(rw_isqrt64(UINT64_MAX), 0xffffffffu);
    assert_int_equal(rw_isqrt64(0xfffffffe00000001ull), 0xffffffffu); /* (2^32 - 1)^2 */
    assert_int_equal(rw_isqrt64(0xfffffffe00000000ull), 0xfffffffeu);
}

static void test_strerror(void **state)
{
    (void)state;
    assert_string_equal(rw_strerror(RW_ETRUNC), "truncated data");
    assert_string_equal(rw_strerror(RW_ERRNO(ENOENT)), strerror(ENOENT));
    assert_string_equal(rw_strerror(-999), "unknown error");
    for (int e = 0; e > RW_ELAST; e--)
        assert_string_not_equal(rw_strerror(e), "unknown error");
}

static void test_resize_and_colormap(void **state)
{
    (void)state;
    /* A constant image stays constant; a 2x2 upscale interpolates. */
    uint8_t src[4] = {0, 100, 200, 255}, dst[16];
    rw_resize_bilinear_u8(src, 2, 2, dst, 4, 4);
    assert_int_equal(dst[0], 0); /* corner keeps its value */
    assert_int_equal(dst[15], 255);
    assert_int_equal(dst[1], 25); /* x = 0.25 of the way from 0 to 100 */
    uint8_t c[12];
    memset(c, 77, 12);
    rw_resize_bilinear_u8(c, 4, 3, dst, 4, 4);
    for (int i = 0; i < 16; i++)
        assert_int_equal(dst[i], 77);
    /* The colour map gets brighter from 0 to 255. */
    int prev = -1;
    for (int i = 0; i < 256; i += 15) {
        uint8_t rgb[3];
        rw_colormap(i, rgb);
        int luma = 3 * rgb[0] + 6 * rgb[1] + rgb[2];
        assert_true(luma > prev);
        prev = luma;
    }
    /* Rendering: likelihood 0 leaves the background, 255 is the map. */
    int w = 64, h = 20;
    uint8_t *lik = calloc((size_t)w * h, 1), *bg = malloc((size_t)w * h * 3),
            *out = malloc((size_t)w * h * 3);
    memset(bg, 100, (size_t)w * h * 3);
    lik[0] = 255;
    rw_heatmap_render(lik, bg, w, h, 1.0, out);
    uint8_t top[3];
    rw_colormap(255, top);
    assert_memory_equal(out, top, 3);
    assert_int_equal(out[3], 100);
    free(lik);
    free(bg);
    free(out);
}

static void test_pnm_and_atomic(void **state)
{
    (void)state;
    char dir[] = "/tmp/rw_util_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256], sub[256];
    snprintf(path, sizeof path, "%s/a.pgm", dir);
    uint8_t img[6] = {1, 2, 3, 4, 5, 255};
    assert_int_equal(rw_pnm_write(path, img, 3, 2, 1), RW_OK);
    uint8_t *back;
    int w, h, ch;
    const char *why;
    assert_int_equal(rw_pnm_read(path, &back, &w, &h, &ch, &why), RW_OK);
    assert_int_equal(w, 3);
    assert_int_equal(h, 2);
    assert_int_equal(ch, 1);
    assert_memory_equal(back, img, 6);
    free(back);
    /* No temporary file is left behind. */
    char tmpname[300];
    snprintf(tmpname, sizeof tmpname, "%s/a.pgm.tmp.%ld", dir, (long)getpid());
    assert_int_not_equal(access(tmpname, F_OK), 0);
    /* Truncated and malformed files are refused with a reason. */
    FILE *f = fopen(path, "wb");
    fputs("P5\n3 2\n255\n\1\2", f);
    fclose(f);
    assert_int_equal(rw_pnm_read(path, &back, &w, &h, &ch, &why), RW_ETRUNC);
    assert_string_equal(why, "file ends before the image data does");
    f = fopen(path, "wb");
    fputs("P2\n3 2\n255\n", f);
    fclose(f);
    assert_int_equal(rw_pnm_read(path, &back, &w, &h, &ch, &why), RW_EFORMAT);
    f = fopen(path, "wb");
    fputs("P5\n3 2\n65535\n", f);
    fclose(f);
    assert_int_equal(rw_pnm_read(path, &back, &w, &h, &ch, &why), RW_EUNSUP);
    /* The header is Netpbm's: white space (or a comment) before each number
     * and exactly one white-space byte after maxval; a NUL there was taken
     * as the separator and "P53 2 255" as P5 of width 3 (found by
     * fuzz/fuzz_pnm.c). */
    static const struct {
        const char *head;
        size_t n;
        int rc;
    } hd[] = {
        {"P5 3 2 255\0abcdef", 17, RW_EFORMAT}, {"P53 2 255\nabcdef", 16, RW_EFORMAT},
        {"P5 3 2 255xabcdef", 17, RW_EFORMAT},  {"P5#c\n3 2#d\n255\nabcdef", 21, RW_OK},
        {"P5 3 2 255\rabcdef", 17, RW_OK},
    };
    for (size_t k = 0; k < sizeof hd / sizeof hd[0]; k++) {
        f = fopen(path, "wb");
        fwrite(hd[k].head, 1, hd[k].n, f);
        fclose(f);
        back = NULL;
        assert_int_equal(rw_pnm_read(path, &back, &w, &h, &ch, &why), hd[k].rc);
        if (hd[k].rc == RW_OK) {
            assert_int_equal(w * h, 6);
            assert_memory_equal(back, "abcdef", 6);
        } else {
            assert_null(back);
            assert_string_equal(why, k == 0 || k == 2
                                         ? "malformed header (no white space after maxval)"
                                         : "malformed header");
        }
        free(back);
    }
    snprintf(sub, sizeof sub, "%s/missing/x.pgm", dir);
    assert_int_equal(rw_pnm_write(sub, img, 3, 2, 1), RW_ERRNO(ENOENT));
    /* mkdir -p, and a file in the way */
    snprintf(sub, sizeof sub, "%s/x/y/z", dir);
    assert_int_equal(rw_mkdir_p(sub), RW_OK);
    assert_int_equal(rw_mkdir_p(sub), RW_OK);
    assert_int_equal(rw_mkdir_p(path), RW_ERRNO(ENOTDIR));
    /* an output directory checked up front: made, written in, nothing left */
    char msg[600];
    snprintf(sub, sizeof sub, "%s/out/a", dir);
    assert_int_equal(rw_dir_check_writable(sub, msg, sizeof msg), RW_OK);
    assert_string_equal(msg, "");
    DIR *d = opendir(sub);
    assert_non_null(d);
    int entries = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        entries += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(d);
    assert_int_equal(entries, 0);
    assert_int_equal(rw_dir_check_writable(path, msg, sizeof msg), RW_ERRNO(ENOTDIR));
    assert_non_null(strstr(msg, path));
    assert_non_null(strstr(msg, ": cannot create output directory: "));
    /* /proc takes no new directory, not even from root */
    assert_int_not_equal(rw_dir_check_writable("/proc/ro", msg, sizeof msg), RW_OK);
    assert_non_null(strstr(msg, "/proc/ro: cannot create output directory: "));
    /* a directory that exists but takes no file (root may write anywhere else) */
    int rc = rw_dir_check_writable("/proc/self", msg, sizeof msg);
    assert_int_not_equal(rc, RW_OK);
    assert_non_null(strstr(msg, "/proc/self: cannot write in the output directory: "));
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
}

/* rw_plane: every shift and gather against the formula out of place, for
 * sizes from 1 pixel, shifts of every sign past the plane's edges and each
 * element size. */
static uint32_t ref_at(const uint8_t *src, int es, int w, int h, int x, int y)
{
    if (x < 0 || x >= w || y < 0 || y >= h)
        return 0;
    uint32_t v = 0;
    memcpy(&v, src + ((size_t)y * w + x) * es, (size_t)es);
    return v;
}

static void test_plane(void **state)
{
    (void)state;
    enum { MAXW = 23, MAXH = 17 };
    static uint8_t orig[MAXW * MAXH * 4], a[MAXW * MAXH * 4], g[MAXW * MAXH * 4];
    uint32_t seed = 12345;
    int cases = 0;
    for (int w = 1; w <= MAXW; w += 3)
        for (int h = 1; h <= MAXH; h += 4)
            for (int sy = -h - 1; sy <= h + 1; sy++)
                for (int sx = -w - 1; sx <= w + 1; sx += 2)
                    for (int es = 1; es <= 4; es *= 2) {
                        for (size_t i = 0; i < sizeof orig; i++) {
                            seed = seed * 1664525u + 1013904223u;
                            orig[i] = (uint8_t)(seed >> 24);
                        }
                        memcpy(a, orig, sizeof a);
                        if (es == 1)
                            rw_plane_shift8(a, w, h, sx, sy);
                        else if (es == 2)
                            rw_plane_shift16(a, w, h, sx, sy);
                        else
                            rw_plane_shift32(a, w, h, sx, sy);
                        if (es < 4) {
                            memset(g, 0xa5, sizeof g);
                            if (es == 1)
                                rw_plane_gather8(g, orig, w, h, sx, sy);
                            else
                                rw_plane_gather16(g, orig, w, h, sx, sy);
                        }
                        for (int y = 0; y < h; y++)
                            for (int x = 0; x < w; x++) {
                                uint32_t want = ref_at(orig, es, w, h, x + sx, y + sy), got = 0;
                                memcpy(&got, a + ((size_t)y * w + x) * es, (size_t)es);
                                assert_int_equal(got, want);
                                if (es < 4) {
                                    got = 0;
                                    memcpy(&got, g + ((size_t)y * w + x) * es, (size_t)es);
                                    assert_int_equal(got, want);
                                }
                            }
                        /* nothing past the plane is touched */
                        size_t n = (size_t)w * h * es;
                        assert_memory_equal(a + n, orig + n, sizeof a - n);
                        cases++;
                    }
    assert_true(cases > 1000);
}

/* rw_errf: one line whatever the arguments hold (control bytes from a file
 * name or from input become '?'), cut at the buffer's size, always ended. */
static void test_errf(void **state)
{
    (void)state;
    char e[64];
    rw_errf(e, sizeof e, "%s: frame %d: %s", "clip.y4m", 16, "short");
    assert_string_equal(e, "clip.y4m: frame 16: short");
    rw_errf(e, sizeof e, "%s: bad", "a\nb\rc\td\x1b[31me\x7f");
    assert_string_equal(e, "a?b?c?d?[31me?: bad");
    char big[200];
    memset(big, 'x', sizeof big - 1);
    big[sizeof big - 1] = '\0';
    rw_errf(e, sizeof e, "%s", big);
    assert_int_equal(strlen(e), sizeof e - 1);
    rw_errf(e, 1, "%s", "anything");
    assert_string_equal(e, "");
    rw_errf(NULL, 0, "%s", "nowhere"); /* no buffer: nothing written, no crash */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_arena),          cmocka_unit_test(test_recip_and_isqrt),
        cmocka_unit_test(test_strerror),       cmocka_unit_test(test_resize_and_colormap),
        cmocka_unit_test(test_pnm_and_atomic), cmocka_unit_test(test_plane),
        cmocka_unit_test(test_errf),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
