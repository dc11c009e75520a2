/* test_lut.c - the lookup table's layout and file form: exact round trip,
 * the byte layout pinned field by field, every single-byte corruption and
 * truncation refused with a reason, wrong sizes named, CRC-valid but
 * out-of-range indices refused, and the measured arena size exact. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_error.h"
#include "rw_lut.h"

#define TW 37 /* odd sizes: nothing lines up by accident */
#define TH 23
#define TGW 20
#define TGH 19
#define TCAP 500L
#define HDR 256

typedef struct {
    void *mem;
    rw_lut l;
} table;

static void table_layout(table *t, int w, int h, long cap)
{
    rw_arena m;
    rw_arena_measure(&m);
    rw_lut_layout(&t->l, &m, w, h, cap);
    t->mem = malloc(m.used);
    assert_non_null(t->mem);
    rw_arena a;
    rw_arena_init(&a, t->mem, m.used);
    rw_lut_layout(&t->l, &a, w, h, cap);
    assert_false(a.failed);
    assert_non_null(t->l.cell_pix);
}

/* A deterministic pattern over the whole int32 range, negative numbers,
 * -1 (unseen) cells and awkward doubles (-0, subnormal, many digits). */
static void table_fill(table *t, uint32_t seed)
{
    rw_lut *l = &t->l;
    long n = (long)l->w * l->h, m = TGW * TGH;
    uint32_t s = seed;
    for (long i = 0; i < n; i++) {
        s = s * 1664525u + 1013904223u;
        l->pos_x[i] = (int32_t)(s ^ 0x80000000u) / 3;
        l->pos_y[i] = i == 0 ? INT32_MIN : i == 1 ? INT32_MAX : -(int32_t)(i * 7919 % 2000000);
        for (int k = 0; k < 4; k++)
            l->jac[4 * i + k] = (int32_t)((s >> k) - (uint32_t)(i * 31 + k));
        l->cell[i] = i % 5 == 0 ? -1 : (int32_t)((i * 13 + seed) % m);
    }
    for (long c = 0; c < m; c++)
        l->cell_pix[c] = c % 7 == 3 ? -1 : (int32_t)((c * 31 + seed) % n);
    l->in_w = 1920;
    l->in_h = 1080;
    l->gw = TGW;
    l->gh = TGH;
    l->cell_m = 0.5 + seed * 1e-3;
    l->gx0 = -123.456789012345678;
    l->gy0 = -0.0;
    l->in = (rw_intrinsics){1920,    1080,   1371.5, 1371.25, 959.5, 539.5,
                            -0.1234, 0.0567, 1e-310, -2.5e-4, 0.001};
    l->pose = (rw_pose){36.18, -75.75, 100.0, 123.0, -35.0, 0.25};
    l->R = 6371234.5678;
    l->q0_lat = 36.1812345678901;
    l->q0_lon = -75.7498765432109;
    l->n_ground = n - 17;
}

static uint8_t *serialize(const rw_lut *l, size_t *len)
{
    *len = rw_lut_serialized_size(l);
    assert_int_equal(*len, HDR + 4 * (7 * (size_t)l->w * l->h + (size_t)l->gw * l->gh));
    uint8_t *buf = malloc(*len);
    assert_non_null(buf);
    assert_int_equal(rw_lut_serialize(l, buf, *len), 0);
    return buf;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t le64(const uint8_t *p)
{
    return le32(p) | (uint64_t)le32(p + 4) << 32;
}

static void put_le32(uint8_t *p, uint32_t v)
{
    for (int k = 0; k < 4; k++)
        p[k] = (uint8_t)(v >> 8 * k);
}

static uint64_t bits(double d)
{
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    return u;
}

/* After editing a file: make both checksums valid again. */
static void reseal(uint8_t *buf, size_t len)
{
    put_le32(buf + 232, rw_crc32(0, buf + HDR, len - HDR));
    put_le32(buf + 236, rw_crc32(0, buf, 236));
}

static void assert_same_table(const rw_lut *a, const rw_lut *b)
{
    size_t n = (size_t)a->w * a->h, m = (size_t)a->gw * a->gh;
    assert_int_equal(a->w, b->w);
    assert_int_equal(a->h, b->h);
    assert_int_equal(a->in_w, b->in_w);
    assert_int_equal(a->in_h, b->in_h);
    assert_int_equal(a->gw, b->gw);
    assert_int_equal(a->gh, b->gh);
    assert_int_equal(a->n_ground, b->n_ground);
    /* bit patterns, so -0 and subnormals count */
    assert_memory_equal(&a->in, &b->in, sizeof a->in);
    assert_memory_equal(&a->pose, &b->pose, sizeof a->pose);
    const double da[] = {a->cell_m, a->gx0, a->gy0, a->R, a->q0_lat, a->q0_lon};
    const double db[] = {b->cell_m, b->gx0, b->gy0, b->R, b->q0_lat, b->q0_lon};
    for (int k = 0; k < 6; k++)
        assert_int_equal(bits(da[k]), bits(db[k]));
    assert_memory_equal(a->pos_x, b->pos_x, n * 4);
    assert_memory_equal(a->pos_y, b->pos_y, n * 4);
    assert_memory_equal(a->jac, b->jac, 4 * n * 4);
    assert_memory_equal(a->cell, b->cell, n * 4);
    assert_memory_equal(a->cell_pix, b->cell_pix, m * 4);
}

static void test_crc32(void **state)
{
    (void)state;
    assert_int_equal(rw_crc32(0, "123456789", 9), 0xCBF43926u);
    assert_int_equal(rw_crc32(0, "", 0), 0);
    /* chainable */
    assert_int_equal(rw_crc32(rw_crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
    /* against a bitwise implementation of the same polynomial */
    uint8_t data[3001];
    for (size_t i = 0; i < sizeof data; i++)
        data[i] = (uint8_t)(i * 151 + (i >> 5));
    uint32_t ref = 0xffffffffu;
    for (size_t i = 0; i < sizeof data; i++) {
        ref ^= data[i];
        for (int k = 0; k < 8; k++)
            ref = (ref >> 1) ^ (0xEDB88320u & (0u - (ref & 1u)));
    }
    assert_int_equal(rw_crc32(0, data, sizeof data), ~ref);
}

static void test_round_trip_exact(void **state)
{
    (void)state;
    table a, b;
    table_layout(&a, TW, TH, TCAP);
    table_fill(&a, 7);
    size_t len;
    uint8_t *buf = serialize(&a.l, &len);

    /* the byte layout, independent of the host */
    assert_memory_equal(buf, "RWLUT1\r\n", 8);
    assert_int_equal(le32(buf + 8), RW_LUT_VERSION);
    assert_int_equal(le32(buf + 12), 256);
    const uint32_t ints[] = {TW, TH, 1920, 1080, TGW, TGH};
    for (int k = 0; k < 6; k++)
        assert_int_equal(le32(buf + 16 + 4 * k), ints[k]);
    assert_int_equal(le64(buf + 40), bits(a.l.cell_m));
    assert_int_equal(le64(buf + 48), bits(a.l.gx0));
    assert_int_equal(le64(buf + 56), bits(-0.0));
    assert_int_equal(le32(buf + 64), 1920);
    assert_int_equal(le32(buf + 68), 1080);
    assert_int_equal(le64(buf + 72), bits(1371.5)); /* fx */
    assert_int_equal(le64(buf + 136), bits(0.001)); /* k3 */
    assert_int_equal(le64(buf + 144), bits(36.18)); /* pose lat */
    assert_int_equal(le64(buf + 184), bits(0.25));  /* roll */
    assert_int_equal(le64(buf + 192), bits(a.l.R));
    assert_int_equal(le64(buf + 200), bits(a.l.q0_lat));
    assert_int_equal(le64(buf + 208), bits(a.l.q0_lon));
    assert_int_equal(le64(buf + 216), (uint64_t)(TW * TH - 17));
    assert_int_equal(le64(buf + 224), len - HDR);
    assert_int_equal(le32(buf + 232), rw_crc32(0, buf + HDR, len - HDR));
    assert_int_equal(le32(buf + 236), rw_crc32(0, buf, 236));
    for (int i = 240; i < HDR; i++)
        assert_int_equal(buf[i], 0);
    size_t n = TW * TH;
    assert_int_equal(le32(buf + HDR + 4), (uint32_t)a.l.pos_x[1]);
    assert_int_equal(le32(buf + HDR + 4 * n), (uint32_t)INT32_MIN); /* pos_y[0] */
    assert_int_equal(le32(buf + HDR + 4 * (2 * n + 5)), (uint32_t)a.l.jac[5]);
    assert_int_equal(le32(buf + HDR + 4 * (6 * n)), 0xffffffffu);     /* cell[0] = -1 */
    assert_int_equal(le32(buf + HDR + 4 * (7 * n + 3)), 0xffffffffu); /* cell_pix[3] */

    table_layout(&b, TW, TH, TCAP);
    for (long c = 0; c < TCAP; c++) /* a previous, larger raster */
        b.l.cell_pix[c] = (int32_t)c;
    char err[200] = "stale";
    assert_int_equal(rw_lut_deserialize(&b.l, buf, len, err, sizeof err), 0);
    assert_string_equal(err, "");
    assert_same_table(&a.l, &b.l);
    assert_int_equal(b.l.cap_cells, TCAP);
    for (long c = TGW * TGH; c < TCAP; c++) /* unused capacity: unseen */
        assert_int_equal(b.l.cell_pix[c], -1);

    /* byte-exact re-serialisation */
    size_t len2;
    uint8_t *buf2 = serialize(&b.l, &len2);
    assert_int_equal(len2, len);
    assert_memory_equal(buf, buf2, len);

    /* peek: the header alone is enough */
    rw_lut_info info;
    assert_int_equal(rw_lut_peek(buf, HDR, &info, err, sizeof err), 0);
    assert_int_equal(info.version, 1);
    assert_int_equal(info.w, TW);
    assert_int_equal(info.h, TH);
    assert_int_equal(info.in_w, 1920);
    assert_int_equal(info.in_h, 1080);
    assert_int_equal(info.gw, TGW);
    assert_int_equal(info.gh, TGH);
    assert_int_equal(bits(info.cell_m), bits(a.l.cell_m));
    assert_memory_equal(&info.in, &a.l.in, sizeof info.in);
    assert_memory_equal(&info.pose, &a.l.pose, sizeof info.pose);
    assert_int_equal(bits(info.q0_lat), bits(a.l.q0_lat));
    assert_int_equal(bits(info.q0_lon), bits(a.l.q0_lon));

    /* a buffer one byte short is refused, nothing written */
    memset(buf2, 0x5a, len2);
    assert_int_equal(rw_lut_serialize(&a.l, buf2, len - 1), RW_ENOMEM);
    for (size_t i = 0; i < len2; i++)
        assert_int_equal(buf2[i], 0x5a);

    free(buf2);
    free(buf);
    free(a.mem);
    free(b.mem);
}

/* Loading a bad file fails with a message and leaves the target as it
 * was: here the target holds a different table (seed 99). */
static void expect_refused(const uint8_t *buf, size_t len, int want_rc, const char *want_text)
{
    table t, ref;
    table_layout(&t, TW, TH, TCAP);
    table_fill(&t, 99);
    table_layout(&ref, TW, TH, TCAP);
    table_fill(&ref, 99);
    char err[200] = "";
    int rc = rw_lut_deserialize(&t.l, buf, len, err, sizeof err);
    if (rc >= 0 || (want_rc && rc != want_rc) || !err[0] || (want_text && !strstr(err, want_text)))
        fail_msg("len %zu: rc %d (want %d), message \"%s\" (want \"%s\")", len, rc, want_rc, err,
                 want_text ? want_text : "any");
    assert_same_table(&t.l, &ref.l);
    free(t.mem);
    free(ref.mem);
}

static void test_corruption_refused(void **state)
{
    (void)state;
    table a;
    table_layout(&a, TW, TH, TCAP);
    table_fill(&a, 7);
    size_t len;
    uint8_t *buf = serialize(&a.l, &len);
    /* every header field, both checksums and the reserved bytes ... */
    size_t pos[64];
    int np = 0;
    const size_t hdr_pos[] = {0,   5,   7,   8,   11,  12,  15,  16,  21,  27,  30,  33,  38,  40,
                              47,  50,  63,  64,  69,  72,  100, 143, 144, 170, 191, 192, 199, 207,
                              215, 216, 223, 224, 231, 232, 235, 236, 239, 240, 248, 255};
    for (size_t k = 0; k < sizeof hdr_pos / sizeof hdr_pos[0]; k++)
        pos[np++] = hdr_pos[k];
    /* ... and the payload from first to last byte, every array */
    for (int k = 0; k < 16; k++)
        pos[np++] = HDR + (size_t)k * (len - HDR - 1) / 15;
    assert_true(np >= 50);
    const uint8_t flips[] = {0x01, 0x80, 0xff};
    for (int k = 0; k < np; k++) {
        for (int f = 0; f < 3; f++) {
            buf[pos[k]] ^= flips[f];
            expect_refused(buf, len, 0, NULL);
            rw_lut_info info;
            char err[200] = "";
            if (pos[k] < HDR) {
                assert_true(rw_lut_peek(buf, len, &info, err, sizeof err) < 0);
                assert_true(err[0] != '\0');
            }
            buf[pos[k]] ^= flips[f];
        }
    }
    /* the reasons */
    buf[0] ^= 1;
    expect_refused(buf, len, RW_EFORMAT, "not a ripwatch lookup table (bad magic)");
    buf[0] ^= 1;
    buf[100] ^= 4;
    expect_refused(buf, len, RW_ECHECKSUM, "header checksum");
    buf[100] ^= 4;
    buf[HDR + 1000] ^= 4;
    expect_refused(buf, len, RW_ECHECKSUM, "checksum mismatch: the table is damaged");
    buf[HDR + 1000] ^= 4;
    buf[250] = 1;
    expect_refused(buf, len, RW_EFORMAT, "reserved");
    buf[250] = 0;
    /* a newer version, properly sealed, is named as such */
    put_le32(buf + 8, 2);
    reseal(buf, len);
    expect_refused(buf, len, RW_EUNSUP, "version 2, this ripwatch reads 1");
    put_le32(buf + 8, 1);
    reseal(buf, len);
    /* sealed but inconsistent payload size field */
    put_le32(buf + 224, (uint32_t)(len - HDR - 4));
    reseal(buf, len);
    expect_refused(buf, len, RW_EFORMAT, "payload bytes");
    put_le32(buf + 224, (uint32_t)(len - HDR));
    reseal(buf, len);
    /* sealed but impossible values */
    put_le32(buf + 32, 0); /* gw = 0 */
    reseal(buf, len);
    expect_refused(buf, len, RW_EFORMAT, "impossible sizes");
    put_le32(buf + 32, TGW);
    uint64_t nan = 0x7ff8000000000000ull;
    uint8_t saved[8];
    memcpy(saved, buf + 40, 8);
    for (int k = 0; k < 8; k++)
        buf[40 + k] = (uint8_t)(nan >> 8 * k);
    reseal(buf, len);
    expect_refused(buf, len, RW_EFORMAT, "cell size");
    /* finite and positive but absurd (the fuzzer's 2e-274 m made the
     * structure radius infinite): refused by range */
    uint64_t tiny = 0x0720000000000000ull; /* about 2e-274 */
    for (int k = 0; k < 8; k++)
        buf[40 + k] = (uint8_t)(tiny >> 8 * k);
    reseal(buf, len);
    expect_refused(buf, len, RW_EFORMAT, "cell size");
    memcpy(buf + 40, saved, 8);
    reseal(buf, len);
    /* trailing data */
    uint8_t *big = calloc(1, len + 3);
    memcpy(big, buf, len);
    expect_refused(big, len + 3, RW_EFORMAT, "3 bytes of unexpected data");
    free(big);
    /* and the original still loads */
    table b;
    table_layout(&b, TW, TH, TCAP);
    char err[200];
    assert_int_equal(rw_lut_deserialize(&b.l, buf, len, err, sizeof err), 0);
    assert_same_table(&a.l, &b.l);
    free(b.mem);
    free(buf);
    free(a.mem);
}

static void test_truncation_refused(void **state)
{
    (void)state;
    table a;
    table_layout(&a, TW, TH, TCAP);
    table_fill(&a, 3);
    size_t len;
    uint8_t *buf = serialize(&a.l, &len);
    const size_t cuts[] = {0, 1, 8, 100, 235, 255};
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; k++) {
        uint8_t *c = malloc(cuts[k] + 1); /* exact length, so ASan sees overreads */
        memcpy(c, buf, cuts[k]);
        expect_refused(c, cuts[k], RW_ETRUNC, "truncated header");
        rw_lut_info info;
        char err[100];
        assert_int_equal(rw_lut_peek(c, cuts[k], &info, err, sizeof err), RW_ETRUNC);
        free(c);
    }
    const size_t pcuts[] = {256, 257, 260, len / 2, len - 4, len - 1};
    for (size_t k = 0; k < sizeof pcuts / sizeof pcuts[0]; k++) {
        uint8_t *c = malloc(pcuts[k]);
        memcpy(c, buf, pcuts[k]);
        char want[80];
        snprintf(want, sizeof want, "truncated: %zu of %zu payload bytes", pcuts[k] - HDR,
                 len - HDR);
        expect_refused(c, pcuts[k], RW_ETRUNC, want);
        free(c);
    }
    expect_refused(NULL, 0, RW_ETRUNC, "truncated header");
    free(buf);
    free(a.mem);
}

static void test_wrong_sizes_named(void **state)
{
    (void)state;
    table a;
    table_layout(&a, TW, TH, TCAP);
    table_fill(&a, 5);
    size_t len;
    uint8_t *buf = serialize(&a.l, &len);
    char err[200];

    table w;
    table_layout(&w, TW + 1, TH, TCAP);
    assert_int_equal(rw_lut_deserialize(&w.l, buf, len, err, sizeof err), RW_ESIZE);
    assert_string_equal(err, "table is for a 37x23 working frame, this run uses 38x23");
    free(w.mem);
    table_layout(&w, TW, TH - 3, TCAP);
    assert_int_equal(rw_lut_deserialize(&w.l, buf, len, err, sizeof err), RW_ESIZE);
    assert_string_equal(err, "table is for a 37x23 working frame, this run uses 37x20");
    free(w.mem);

    /* a raster larger than this run's capacity */
    table_layout(&w, TW, TH, TGW * TGH - 1);
    assert_int_equal(rw_lut_deserialize(&w.l, buf, len, err, sizeof err), RW_ESIZE);
    assert_non_null(strstr(err, "380 cells"));
    assert_non_null(strstr(err, "379"));
    free(w.mem);

    /* peek needs no table and reports the sizes */
    rw_lut_info info;
    assert_int_equal(rw_lut_peek(buf, len, &info, err, sizeof err), 0);
    assert_int_equal(info.w, TW);
    assert_int_equal(info.h, TH);

    /* not laid out: refused, not dereferenced */
    rw_lut empty;
    memset(&empty, 0, sizeof empty);
    empty.w = TW;
    empty.h = TH;
    assert_int_equal(rw_lut_deserialize(&empty, buf, len, err, sizeof err), RW_EINVAL);
    assert_true(err[0] != '\0');
    free(buf);
    free(a.mem);
}

/* Indices that the CRC cannot catch (the file was written that way). */
static void test_sealed_bad_indices_refused(void **state)
{
    (void)state;
    table a;
    table_layout(&a, TW, TH, TCAP);
    table_fill(&a, 11);
    size_t len;
    uint8_t *buf = serialize(&a.l, &len);
    size_t n = TW * TH, m = TGW * TGH;
    const struct {
        size_t off;
        uint32_t v;
        const char *text;
    } cases[] = {
        {HDR + 4 * (6 * n + 5), (uint32_t)m, "pixel 5 names raster cell 380"},
        {HDR + 4 * (6 * n + n - 1), 0x7fffffffu, "raster cell 2147483647"},
        {HDR + 4 * (6 * n), 0xfffffffeu, "raster cell -2"}, /* -2 */
        {HDR + 4 * (7 * n + 8), (uint32_t)n, "raster cell 8 names pixel 851"},
        {HDR + 4 * (7 * n + m - 1), 0x80000000u, "pixel -2147483648"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        uint32_t old = le32(buf + cases[k].off);
        put_le32(buf + cases[k].off, cases[k].v);
        reseal(buf, len);
        expect_refused(buf, len, RW_EFORMAT, cases[k].text);
        put_le32(buf + cases[k].off, old);
    }
    reseal(buf, len);
    table b;
    table_layout(&b, TW, TH, TCAP);
    char err[200];
    assert_int_equal(rw_lut_deserialize(&b.l, buf, len, err, sizeof err), 0);

    /* serialize will not write such a table either */
    b.l.cell[3] = (int32_t)m;
    assert_int_equal(rw_lut_serialize(&b.l, buf, len), RW_EINVAL);
    b.l.cell[3] = -1;
    b.l.cell_pix[0] = -5;
    assert_int_equal(rw_lut_serialize(&b.l, buf, len), RW_EINVAL);
    b.l.cell_pix[0] = 0;
    b.l.gw = TGW + 10; /* 570 > capacity 500 */
    assert_int_equal(rw_lut_serialize(&b.l, buf, len), RW_EINVAL);
    b.l.gw = TGW;
    b.l.cell_m = 0;
    assert_int_equal(rw_lut_serialize(&b.l, buf, len), RW_EINVAL);
    free(b.mem);
    free(buf);
    free(a.mem);
}

static size_t up(size_t b)
{
    return (b + RW_ALIGN - 1) / RW_ALIGN * RW_ALIGN;
}

static void test_layout_measured_exactly(void **state)
{
    (void)state;
    const int sizes[][3] = {{TW, TH, 500}, {1, 1, 1}, {320, 180, 40000}, {17, 5, 0}};
    for (int k = 0; k < 4; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        long cap = sizes[k][2];
        size_t n = (size_t)w * h;
        rw_arena m;
        rw_arena_measure(&m);
        rw_lut l;
        memset(&l, 0x77, sizeof l);
        rw_lut_layout(&l, &m, w, h, cap);
        assert_false(m.failed);
        assert_null(l.pos_x);
        assert_null(l.pos_y);
        assert_null(l.jac);
        assert_null(l.cell);
        assert_null(l.cell_pix);
        assert_int_equal(l.w, w);
        assert_int_equal(l.h, h);
        assert_int_equal(l.cap_cells, cap);
        size_t body = 3 * up(4 * n) + up(16 * n) + up(4 * (size_t)cap);
        assert_int_equal(m.used, RW_ALIGN + body); /* RW_ALIGN: slack for a misaligned block */

        /* an aligned block of exactly the body, then guard bytes */
        const size_t guard = 256;
        size_t total = up(body + guard);
        uint8_t *mem = aligned_alloc(RW_ALIGN, total);
        assert_non_null(mem);
        memset(mem, 0xA5, total);
        rw_arena a;
        rw_arena_init(&a, mem, body);
        rw_lut_layout(&l, &a, w, h, cap);
        assert_false(a.failed);
        assert_int_equal(a.used, body);
        assert_non_null(l.pos_x);
        assert_non_null(l.jac);
        assert_true(cap == 0 || l.cell_pix != NULL);
        /* initialised to "sees nothing" */
        for (size_t i = 0; i < n; i++) {
            assert_int_equal(l.cell[i], -1);
            assert_int_equal(l.pos_x[i], 0);
        }
        for (long c = 0; c < cap; c++)
            assert_int_equal(l.cell_pix[c], -1);
        assert_int_equal(l.gw, 0);
        /* every array written in full stays inside the block */
        memset(l.pos_x, 1, 4 * n);
        memset(l.pos_y, 2, 4 * n);
        memset(l.jac, 3, 16 * n);
        memset(l.cell, 4, 4 * n);
        memset(l.cell_pix, 5, 4 * (size_t)cap);
        for (size_t i = body; i < total; i++)
            assert_int_equal(mem[i], 0xA5);
        /* the arrays do not overlap */
        assert_true((uint8_t *)l.pos_y >= (uint8_t *)(l.pos_x + n));
        assert_true((uint8_t *)l.jac >= (uint8_t *)(l.pos_y + n));
        assert_true((uint8_t *)l.cell >= (uint8_t *)(l.jac + 4 * n));
        assert_true((uint8_t *)l.cell_pix >= (uint8_t *)(l.cell + n));

        /* one byte less does not fit, and says so */
        rw_arena_init(&a, mem, body - 1);
        rw_lut_layout(&l, &a, w, h, cap);
        assert_true(a.failed);
        assert_null(l.pos_x);
        assert_null(l.cell_pix);
        /* the measured size fits any alignment of the block */
        free(mem);
        mem = malloc(m.used + 1);
        rw_arena_init(&a, mem + 1, m.used);
        rw_lut_layout(&l, &a, w, h, cap);
        assert_false(a.failed);
        assert_non_null(l.pos_x);
        free(mem);
    }
    /* nonsense sizes fail, they do not wrap */
    rw_arena m;
    rw_arena_measure(&m);
    rw_lut l;
    rw_lut_layout(&l, &m, 0, 10, 10);
    assert_true(m.failed);
    rw_arena_measure(&m);
    rw_lut_layout(&l, &m, 10, 10, -1);
    assert_true(m.failed);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32),
        cmocka_unit_test(test_round_trip_exact),
        cmocka_unit_test(test_corruption_refused),
        cmocka_unit_test(test_truncation_refused),
        cmocka_unit_test(test_wrong_sizes_named),
        cmocka_unit_test(test_sealed_bad_indices_refused),
        cmocka_unit_test(test_layout_measured_exactly),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
