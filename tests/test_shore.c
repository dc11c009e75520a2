/* test_shore.c - rw_shore: exact EDT against brute force, blur against a
 * double reference, Canny points and offshore directions on synthetic
 * shorelines with analytic normals, the fallbacks, and the arena contract. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_error.h"
#include "rw_shore.h"

#define GUARD 256
#define SHORE_TEST_PI 3.14159265358979323846

/* One rw_shore laid out in malloc'd memory of exactly the measured size,
 * placed at an address that is 1 byte past a 64-byte boundary (the worst
 * misalignment the measured size must allow for), followed by GUARD bytes
 * of 0xA5. */
typedef struct {
    rw_shore s;
    uint8_t *raw;  /* malloc'd */
    uint8_t *base; /* arena start */
    size_t size;   /* measured size */
} shore_fixture;

static void fixture_init(shore_fixture *f, int w, int h)
{
    rw_arena m;
    rw_arena_measure(&m);
    rw_shore_layout(&f->s, &m, w, h);
    assert_false(m.failed);
    f->size = m.used;
    f->raw = malloc(f->size + 2 * RW_ALIGN + GUARD);
    assert_non_null(f->raw);
    uintptr_t a = ((uintptr_t)f->raw + RW_ALIGN) & ~(uintptr_t)(RW_ALIGN - 1);
    f->base = (uint8_t *)a + 1;
    memset(f->base, 0x5A, f->size);
    memset(f->base + f->size, 0xA5, GUARD);
    rw_arena ar;
    rw_arena_init(&ar, f->base, f->size);
    rw_shore_layout(&f->s, &ar, w, h);
    assert_false(ar.failed);
    assert_true(ar.used <= f->size);
}

static void fixture_check_guard(const shore_fixture *f)
{
    for (size_t i = 0; i < GUARD; i++)
        assert_int_equal(f->base[f->size + i], 0xA5);
}

static void fixture_free(shore_fixture *f)
{
    fixture_check_guard(f);
    free(f->raw);
}

static uint32_t lcg_state = 12345u;
static uint32_t lcg(void)
{
    lcg_state = lcg_state * 1664525u + 1013904223u;
    return lcg_state >> 8;
}

/* ---- (a) EDT vs brute force ---- */

static void edt_case(int w, int h, int permille, int force_none)
{
    shore_fixture f;
    fixture_init(&f, w, h);
    size_t n = (size_t)w * (size_t)h;
    uint8_t *seed = calloc(n, 1);
    uint32_t *d = malloc(n * sizeof *d);
    assert_non_null(seed);
    assert_non_null(d);
    int ns = 0;
    for (size_t i = 0; i < n; i++) {
        seed[i] = !force_none && (int)(lcg() % 1000) < permille;
        ns += seed[i];
        d[i] = seed[i] ? 0 : RW_EDT_INF;
    }
    rw_edt2(d, w, h, &f.s);
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            uint64_t best = RW_EDT_INF;
            for (int sy = 0; sy < h; sy++)
                for (int sx = 0; sx < w; sx++)
                    if (seed[(size_t)sy * w + sx]) {
                        uint64_t dd = (uint64_t)(sx - x) * (sx - x) + (uint64_t)(sy - y) * (sy - y);
                        if (dd < best)
                            best = dd;
                    }
            if (d[(size_t)y * w + x] != best)
                fail_msg("edt %dx%d seeds=%d at (%d,%d): got %u want %llu", w, h, ns, x, y,
                         d[(size_t)y * w + x], (unsigned long long)best);
        }
    }
    free(seed);
    free(d);
    fixture_free(&f);
}

static void test_edt_bruteforce(void **state)
{
    (void)state;
    static const int sizes[][2] = {{1, 1}, {1, 9},  {9, 1},   {1, 40},  {40, 1}, {2, 2},
                                   {3, 5}, {13, 9}, {31, 17}, {64, 48}, {17, 63}};
    static const int dens[] = {1, 10, 50, 300, 900};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        for (size_t k = 0; k < sizeof dens / sizeof dens[0]; k++)
            for (int rep = 0; rep < 3; rep++)
                edt_case(sizes[i][0], sizes[i][1], dens[k], 0);
    /* exactly one seed, at random places; all seeds */
    for (int rep = 0; rep < 20; rep++)
        edt_case(23, 19, 3, 0);
    edt_case(11, 7, 1000, 0);
}

/* With no seed at all every distance stays RW_EDT_INF (documented). */
static void test_edt_no_seeds(void **state)
{
    (void)state;
    static const int sizes[][2] = {{1, 1}, {1, 7}, {7, 1}, {15, 9}};
    for (size_t i = 0; i < 4; i++)
        edt_case(sizes[i][0], sizes[i][1], 0, 1);
}

/* Large distances: one seed in the corner of a long strip and of a big image. */
static void test_edt_far(void **state)
{
    (void)state;
    int w = 700, h = 500;
    shore_fixture f;
    fixture_init(&f, w, h);
    uint32_t *d = malloc((size_t)w * h * sizeof *d);
    assert_non_null(d);
    for (size_t i = 0; i < (size_t)w * h; i++)
        d[i] = RW_EDT_INF;
    d[0] = 0;
    d[(size_t)(h - 1) * w + (w - 1) - 3] = 0;
    rw_edt2(d, w, h, &f.s);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint32_t a = (uint32_t)(x * x + y * y);
            uint32_t b = (uint32_t)((x - (w - 4)) * (x - (w - 4)) + (y - (h - 1)) * (y - (h - 1)));
            assert_int_equal(d[(size_t)y * w + x], a < b ? a : b);
        }
    free(d);
    fixture_free(&f);
}

/* ---- (b) blur vs double reference ---- */

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static void blur_case(int w, int h, int binary)
{
    size_t n = (size_t)w * h;
    uint8_t *src = malloc(n), *dst = malloc(n + GUARD);
    uint16_t *tmp = malloc(n * sizeof *tmp);
    assert_non_null(src);
    assert_non_null(dst);
    assert_non_null(tmp);
    for (size_t i = 0; i < n; i++)
        src[i] = binary ? ((lcg() & 1) ? 255 : 0) : (uint8_t)lcg();
    memset(dst + n, 0xA5, GUARD);
    rw_blur5_u8(src, dst, tmp, w, h);
    static const double k[5] = {1, 4, 6, 4, 1};
    double max_err = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double acc = 0;
            for (int j = -2; j <= 2; j++)
                for (int i = -2; i <= 2; i++)
                    acc += k[j + 2] * k[i + 2] *
                           src[(size_t)clampi(y + j, 0, h - 1) * w + clampi(x + i, 0, w - 1)];
            double e = fabs(dst[(size_t)y * w + x] - acc / 256.0);
            if (e > max_err)
                max_err = e;
        }
    /* rounding to nearest: at most half an LSB (well within 1 LSB) */
    if (max_err > 0.5 + 1e-9)
        fail_msg("blur %dx%d max err %.4f LSB", w, h, max_err);
    for (int i = 0; i < GUARD; i++)
        assert_int_equal(dst[n + i], 0xA5);
    /* in place gives the same result */
    uint8_t *copy = malloc(n);
    assert_non_null(copy);
    memcpy(copy, src, n);
    rw_blur5_u8(copy, copy, tmp, w, h);
    assert_memory_equal(copy, dst, n);
    free(copy);
    free(src);
    free(dst);
    free(tmp);
}

static void test_blur_reference(void **state)
{
    (void)state;
    static const int sizes[][2] = {{1, 1}, {1, 6}, {6, 1},   {2, 3},
                                   {4, 4}, {5, 5}, {37, 23}, {64, 40}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        blur_case(sizes[i][0], sizes[i][1], 0);
        blur_case(sizes[i][0], sizes[i][1], 1);
    }
}

/* ---- helpers for the direction tests ---- */

static const rw_shore_params default_params = {100, 300, RW_SIDE_AUTO};

/* Angle in degrees between the Q14 vector (ux, uy) and (rx, ry); also checks
 * the vector has unit length within 0.1%. */
static double angle_deg(int ux, int uy, double rx, double ry)
{
    double len = sqrt((double)ux * ux + (double)uy * uy);
    if (fabs(len - 16384.0) > 16.4)
        fail_msg("vector (%d,%d) has length %.1f, want 16384", ux, uy, len);
    double dot = (ux * rx + uy * ry) / (len * sqrt(rx * rx + ry * ry));
    if (dot > 1)
        dot = 1;
    if (dot < -1)
        dot = -1;
    return acos(dot) * 180.0 / SHORE_TEST_PI;
}

/* Angle errors of one scene: mean, 90th percentile and maximum, degrees. */
typedef struct {
    double mean, p90, max;
    int n;
} angle_stats;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static angle_stats stats_of(double *e, int n)
{
    angle_stats st = {0, 0, 0, n};
    assert_true(n > 0);
    qsort(e, (size_t)n, sizeof *e, cmp_double);
    for (int i = 0; i < n; i++)
        st.mean += e[i];
    st.mean /= n;
    st.p90 = e[(n * 9) / 10];
    st.max = e[n - 1];
    return st;
}

/* ---- (c) horizontal shoreline ---- */

static void test_horizontal_shore(void **state)
{
    (void)state;
    int w = 64, h = 48, k = 32; /* land rows k..h-1 (bottom third) */
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h);
    assert_non_null(sea);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            sea[y * w + x] = y < k ? (x & 1 ? 1 : 200) : 0; /* any nonzero = sea */
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_int_equal(f.s.used_fallback, 0);
    assert_int_equal(f.s.side_used, RW_SIDE_BOTTOM);
    /* a blurred step has a 2-row magnitude plateau; NMS keeps one row */
    assert_true(f.s.n_canny >= w && f.s.n_canny <= 2 * w);
    for (int x = 0; x < w; x++) {
        int on_boundary = f.s.edge[(k - 1) * w + x] + f.s.edge[k * w + x];
        assert_true(on_boundary >= 1);
    }
    int n_border_land = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int land_border = !sea[y * w + x] && (x == 0 || x == w - 1 || y == 0 || y == h - 1);
            n_border_land += land_border;
            if (f.s.edge[y * w + x] && !land_border && y != k - 1 && y != k)
                fail_msg("edge point off the boundary at (%d,%d)", x, y);
            if (land_border)
                assert_int_equal(f.s.edge[y * w + x], 1);
        }
    assert_true(f.s.n_seeds >= n_border_land + w - 2);
    /* distances are exact vertical distances to the boundary seeds */
    for (int y = 0; y < k - 1; y++)
        for (int x = 0; x < w; x++) {
            uint32_t d = f.s.dist2[y * w + x];
            assert_true(d == (uint32_t)((k - 1 - y) * (k - 1 - y)) ||
                        d == (uint32_t)((k - y) * (k - y)));
        }
    /* every sea pixel, frame edge and shoreline row included, points up */
    double worst = 0;
    for (int y = 0; y < k; y++)
        for (int x = 0; x < w; x++) {
            double a = angle_deg(f.s.off_x[y * w + x], f.s.off_y[y * w + x], 0, -1);
            if (a > worst)
                worst = a;
        }
    if (worst > 2.0)
        fail_msg("horizontal shore: worst angle %.2f deg", worst);
    assert_int_equal(f.s.off_y[5 * w + 20], -16384);
    /* land pixels carry no vector */
    for (int y = k; y < h; y++)
        for (int x = 0; x < w; x++) {
            assert_int_equal(f.s.off_x[y * w + x], 0);
            assert_int_equal(f.s.off_y[y * w + x], 0);
        }
    free(sea);
    fixture_free(&f);
}

/* ---- (d) diagonal shoreline ---- */

/* The offshore field is the gradient of the exact distance to pixel-centre
 * seeds, so it is piecewise radial around the seeds that stick out of a
 * digital shoreline: each step of the staircase fans out a wedge of radial
 * directions whose half-angle shrinks only like atan(sqrt(2 step / distance)).
 * Measured with this implementation (8 px or more off the shore): straight
 * shores at any angle mean <= 2.7, p90 <= 4.8, max <= 9.8 degrees; curved
 * shores mean <= 3.4, p90 <= 7.1, max <= 15 degrees, the worst pixels next to
 * the shore, falling to ~5-8 degrees max at 30 px. So "within 5 degrees"
 * holds for the mean, and the bounds below (a little above those figures)
 * also cap the 90th percentile and the worst pixel. A sign error, a swapped
 * axis, one-sided differences on the wrong scale or a wrong distance break
 * them by far. */

/* Land where nx*x + ny*y > c (n unit, pointing into land); offshore is -n.
 * c is kept off the lattice ties so the mask does not depend on float
 * rounding. Samples: sea pixels at least dmin px from the line, margin px from
 * the frame edge, whose foot on the line is at least 4 px inside the frame
 * (beyond that the nearest shore point is where the shore leaves the frame). */
static angle_stats half_plane_case(int w, int h, double theta_deg, double dmin, int margin)
{
    double nx = cos(theta_deg * SHORE_TEST_PI / 180), ny = sin(theta_deg * SHORE_TEST_PI / 180);
    double c = nx * (w - 1) / 2.0 + ny * (h - 1) / 2.0 + 0.377;
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h);
    double *err = malloc((size_t)w * h * sizeof *err);
    assert_non_null(sea);
    assert_non_null(err);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            sea[y * w + x] = nx * x + ny * y <= c;
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_int_equal(f.s.used_fallback, 0);
    assert_true(f.s.n_canny > 0);
    int n = 0;
    for (int y = margin; y < h - margin; y++)
        for (int x = margin; x < w - margin; x++) {
            double dist = c - (nx * x + ny * y);
            double fx = x + dist * nx, fy = y + dist * ny;
            if (dist < dmin || fx < 4 || fy < 4 || fx > w - 5 || fy > h - 5)
                continue;
            err[n++] = angle_deg(f.s.off_x[y * w + x], f.s.off_y[y * w + x], -nx, -ny);
        }
    assert_true(n > 200);
    angle_stats st = stats_of(err, n);
    free(err);
    free(sea);
    fixture_free(&f);
    return st;
}

static void check_stats(const char *what, angle_stats st, double mean_bound, double p90_bound,
                        double max_bound)
{
    print_message("      %-26s n=%5d mean %.2f p90 %.2f max %.2f deg\n", what, st.n, st.mean,
                  st.p90, st.max);
    if (st.mean > mean_bound || st.p90 > p90_bound || st.max > max_bound)
        fail_msg("%s: angle error mean %.2f p90 %.2f max %.2f deg (bounds %.0f, %.0f, %.0f)", what,
                 st.mean, st.p90, st.max, mean_bound, p90_bound, max_bound);
}

static void test_diagonal_shore(void **state)
{
    (void)state;
    static const double angles[] = {45, 30, 60, 20, 120, 150, 200, 250, 290, 330};
    for (size_t i = 0; i < sizeof angles / sizeof angles[0]; i++) {
        char name[40];
        snprintf(name, sizeof name, "half plane, normal %.0f deg", angles[i]);
        check_stats(name, half_plane_case(120, 100, angles[i], 8.0, 1), 3, 5, 11);
    }
}

/* ---- (e) curved shores ---- */

/* Disc of radius r at (cx, cy); land_inside = island, else a round bay.
 * Offshore at sea pixels with radius in [rmin, rmax] must be radial (outward
 * for an island, inward for a bay). */
static angle_stats disc_case(int w, int h, double cx, double cy, double r, int land_inside,
                             double rmin, double rmax)
{
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h);
    double *err = malloc((size_t)w * h * sizeof *err);
    assert_non_null(sea);
    assert_non_null(err);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int inside = (x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r;
            sea[y * w + x] = land_inside ? !inside : inside;
        }
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_int_equal(f.s.used_fallback, 0);
    assert_true(f.s.n_canny > 0);
    int n = 0;
    double sgn = land_inside ? 1 : -1;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double rr = sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy));
            if (!sea[y * w + x] || rr < rmin || rr > rmax)
                continue;
            err[n++] = angle_deg(f.s.off_x[y * w + x], f.s.off_y[y * w + x], sgn * (x - cx),
                                 sgn * (y - cy));
        }
    assert_true(n > 200);
    angle_stats st = stats_of(err, n);
    free(err);
    free(sea);
    fixture_free(&f);
    return st;
}

static void test_curved_shore(void **state)
{
    (void)state;
    /* island: land disc r=20 in the middle; 8..40 px off the shore, inside the frame */
    check_stats("island r=20", disc_case(128, 112, 63.3, 55.7, 20, 1, 28, 54), 5, 8, 16);
    /* round bay: sea disc r=45 with land all around; 8 px inside the shore
     * down to 12 px from the centre */
    check_stats("round bay r=45", disc_case(112, 112, 55.5, 56.2, 45, 0, 12, 37), 5, 8, 16);
}

/* ---- (f) fallbacks on an all-sea mask ---- */

static void test_all_sea_fallback(void **state)
{
    (void)state;
    int w = 40, h = 30;
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h);
    assert_non_null(sea);
    memset(sea, 1, (size_t)w * h);
    static const struct {
        int side, want_side, ux, uy;
    } cases[] = {
        {RW_SIDE_AUTO, RW_SIDE_BOTTOM, 0, -16384}, {RW_SIDE_BOTTOM, RW_SIDE_BOTTOM, 0, -16384},
        {RW_SIDE_TOP, RW_SIDE_TOP, 0, 16384},      {RW_SIDE_LEFT, RW_SIDE_LEFT, 16384, 0},
        {RW_SIDE_RIGHT, RW_SIDE_RIGHT, -16384, 0},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        rw_shore_params p = default_params;
        p.land_side = cases[c].side;
        assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
        assert_int_equal(f.s.n_canny, 0);
        assert_int_equal(f.s.used_fallback, 1);
        assert_int_equal(f.s.side_used, cases[c].want_side);
        int horiz = cases[c].want_side == RW_SIDE_LEFT || cases[c].want_side == RW_SIDE_RIGHT;
        assert_int_equal(f.s.n_seeds, horiz ? h : w);
        for (int i = 0; i < w * h; i++) {
            if (f.s.off_x[i] != cases[c].ux || f.s.off_y[i] != cases[c].uy)
                fail_msg("side %d pixel %d: (%d,%d) want (%d,%d)", cases[c].side, i, f.s.off_x[i],
                         f.s.off_y[i], cases[c].ux, cases[c].uy);
        }
        /* distance to the seeded edge */
        int y = 7, x = 11;
        uint32_t want = cases[c].want_side == RW_SIDE_BOTTOM ? (uint32_t)((h - 1 - y) * (h - 1 - y))
                        : cases[c].want_side == RW_SIDE_TOP  ? (uint32_t)(y * y)
                        : cases[c].want_side == RW_SIDE_LEFT
                            ? (uint32_t)(x * x)
                            : (uint32_t)((w - 1 - x) * (w - 1 - x));
        assert_int_equal(f.s.dist2[y * w + x], want);
    }
    free(sea);
    fixture_free(&f);
}

/* AUTO picks the border with the most land; ties go to the bottom. A land
 * strip on the right (then, mirrored, on the left) gives exact horizontal
 * offshore vectors on every sea pixel, including the shoreline column that
 * touches the land (one-sided difference away from the land). */
static void test_side_detection(void **state)
{
    (void)state;
    int w = 30, h = 20;
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h);
    assert_non_null(sea);
    for (int mirror = 0; mirror < 2; mirror++) {
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                sea[y * w + x] = mirror ? x >= 3 : x < w - 3;
        assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
        assert_int_equal(f.s.side_used, mirror ? RW_SIDE_LEFT : RW_SIDE_RIGHT);
        assert_int_equal(f.s.used_fallback, 0);
        assert_int_equal(f.s.n_canny, h);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int i = y * w + x;
                assert_int_equal(f.s.off_x[i], sea[i] ? (mirror ? 16384 : -16384) : 0);
                assert_int_equal(f.s.off_y[i], 0);
            }
    }
    /* one land pixel in each corner: every border counts 2 -> bottom */
    memset(sea, 1, (size_t)w * h);
    sea[0] = sea[w - 1] = sea[(h - 1) * w] = sea[h * w - 1] = 0;
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_int_equal(f.s.side_used, RW_SIDE_BOTTOM);
    /* top has the most land */
    sea[1] = 0;
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_int_equal(f.s.side_used, RW_SIDE_TOP);
    free(sea);
    fixture_free(&f);
}

/* Double threshold and hysteresis: a straight shore (Sobel magnitude 636 on
 * the kept row) with a 4x3 land bump (magnitudes up to 846 at its corners).
 * high = 800 leaves strong points only at the bump, and hysteresis must grow
 * them along the whole weak shoreline; low above 636 cuts the straight part
 * off; thresholds above everything give no Canny point and the land-side
 * fallback. */
static void test_canny_hysteresis(void **state)
{
    (void)state;
    int w = 40, h = 30, k = 20;
    shore_fixture f;
    fixture_init(&f, w, h);
    uint8_t *sea = malloc((size_t)w * h), *ref = malloc((size_t)w * h);
    assert_non_null(sea);
    assert_non_null(ref);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            sea[y * w + x] = y < k && !(y >= k - 3 && x >= 18 && x < 22);
    rw_shore_params p = {100, 300, RW_SIDE_AUTO};
    assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
    int n_all = f.s.n_canny;
    assert_true(n_all >= w);
    memcpy(ref, f.s.edge, (size_t)w * h);
    p.canny_high = 800;
    assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
    assert_int_equal(f.s.n_canny, n_all);
    assert_memory_equal(f.s.edge, ref, (size_t)w * h);
    p.canny_low = 700;
    assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
    assert_true(f.s.n_canny > 0 && f.s.n_canny < 16);
    for (int i = 0; i < w * h; i++)
        if (f.s.edge[i] && sea[i]) /* only near the bump */
            assert_true(i % w >= 14 && i % w < 26);
    p.canny_low = 900;
    p.canny_high = 1000;
    assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
    assert_int_equal(f.s.n_canny, 0);
    assert_int_equal(f.s.used_fallback, 1);
    assert_int_equal(f.s.side_used, RW_SIDE_BOTTOM);
    free(ref);
    free(sea);
    fixture_free(&f);
}

/* ---- (g) shoreline leaving the frame: land only in the lower-left corner ---- */

static void test_corner_land(void **state)
{
    (void)state;
    /* quarter disc of land r=30 centred on the lower-left corner pixel: the
     * shore enters at the left edge and leaves at the bottom edge */
    check_stats("corner quarter disc r=30", disc_case(96, 72, 0, 71, 30, 1, 38, 80), 5, 8, 16);
}

/* ---- small and degenerate sizes ---- */

static void test_tiny_sizes(void **state)
{
    (void)state;
    static const int sizes[][2] = {{1, 1}, {1, 2}, {2, 1}, {1, 9}, {9, 1}, {2, 2}, {3, 3}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        int w = sizes[i][0], h = sizes[i][1];
        shore_fixture f;
        fixture_init(&f, w, h);
        uint8_t sea[9];
        for (int pat = 0; pat < 8; pat++) {
            for (int j = 0; j < w * h; j++)
                sea[j] = pat == 0 ? 1 : pat == 1 ? 0 : (uint8_t)(lcg() & 1);
            for (int side = RW_SIDE_AUTO; side <= RW_SIDE_RIGHT; side++) {
                rw_shore_params p = {100, 300, side};
                assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
                assert_true(f.s.n_seeds >= 1);
                for (int j = 0; j < w * h; j++) {
                    assert_true(f.s.dist2[j] < RW_EDT_INF);
                    if (!sea[j]) {
                        assert_int_equal(f.s.off_x[j], 0);
                        assert_int_equal(f.s.off_y[j], 0);
                    }
                }
            }
        }
        if (w == 1 && h == 1) { /* single sea pixel: seeded, no direction */
            sea[0] = 1;
            assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
            assert_int_equal(f.s.used_fallback, 1);
            assert_int_equal(f.s.dist2[0], 0);
            assert_int_equal(f.s.off_x[0], 0);
            assert_int_equal(f.s.off_y[0], 0);
        }
        fixture_free(&f);
    }
}

/* ---- (h) arena contract and parameter checks ---- */

static void test_arena_exact(void **state)
{
    (void)state;
    int w = 97, h = 61;
    shore_fixture f;
    fixture_init(&f, w, h); /* exact measured size, worst misalignment, guard */
    assert_true(f.size > (size_t)w * h * 10);
    /* every buffer lies inside the block */
    const void *bufs[] = {f.s.off_x,  f.s.off_y,  f.s.edge,   f.s.dist2,  f.s.blur,
                          f.s.gx,     f.s.gy,     f.s.mag,    f.s.stack,  f.s.env_v,
                          f.s.env_zn, f.s.env_zd, f.s.line_f, f.s.line_d, f.s.dq_rows};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++) {
        assert_non_null(bufs[i]);
        assert_true((const uint8_t *)bufs[i] >= f.base &&
                    (const uint8_t *)bufs[i] < f.base + f.size);
        assert_int_equal((uintptr_t)bufs[i] % RW_ALIGN, 0);
    }
    uint8_t *sea = malloc((size_t)w * h);
    assert_non_null(sea);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            sea[y * w + x] = (y + (x >> 2)) < 45; /* staircase shore */
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    assert_true(f.s.n_canny > 0);
    fixture_check_guard(&f);
    /* all-sea and all-land exercise the fallback paths in the same block */
    memset(sea, 1, (size_t)w * h);
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    memset(sea, 0, (size_t)w * h);
    assert_int_equal(rw_shore_update(&f.s, sea, &default_params), 0);
    fixture_check_guard(&f);

    /* an aligned block one alignment unit short of the measured size fails */
    rw_arena small;
    uint8_t *aligned = (uint8_t *)(((uintptr_t)f.raw + RW_ALIGN) & ~(uintptr_t)(RW_ALIGN - 1));
    rw_arena_init(&small, aligned, f.size - RW_ALIGN - 1);
    rw_shore s2;
    rw_shore_layout(&s2, &small, w, h);
    assert_true(small.failed);
    assert_int_equal(rw_shore_update(&s2, sea, &default_params), RW_EINVAL);
    free(sea);
    fixture_free(&f);
}

static void test_bad_params(void **state)
{
    (void)state;
    shore_fixture f;
    fixture_init(&f, 8, 8);
    uint8_t sea[64];
    memset(sea, 1, sizeof sea);
    rw_shore_params p = {301, 300, RW_SIDE_AUTO};
    assert_int_equal(rw_shore_update(&f.s, sea, &p), RW_EINVAL);
    p.canny_low = 300; /* equal thresholds are fine */
    assert_int_equal(rw_shore_update(&f.s, sea, &p), 0);
    p.land_side = RW_SIDE_RIGHT + 1;
    assert_int_equal(rw_shore_update(&f.s, sea, &p), RW_EINVAL);
    p.land_side = -1;
    assert_int_equal(rw_shore_update(&f.s, sea, &p), RW_EINVAL);
    fixture_free(&f);
    /* sizes that cannot be laid out */
    rw_arena m;
    rw_shore s;
    rw_arena_measure(&m);
    rw_shore_layout(&s, &m, 0, 5);
    assert_int_equal(s.w, 0);
    p.land_side = RW_SIDE_AUTO;
    assert_int_equal(rw_shore_update(&s, sea, &p), RW_EINVAL);
}

/* Structures: a beach along the bottom (12 rows), a jetty 3 px wide from
 * it, a wide headland (30 px) from it, a detached breakwater (4 x 20) and a
 * boat (3 x 3) and a patch of water the masks missed (25 x 21, a third of
 * the beach) in the water, and a strip of cells not seen on the right.
 * With r = 2 (land narrower than 5 cells is not coast) the coast keeps the
 * beach and the headland, drops the jetty, the breakwater, the boat and the
 * patch, and
 * the unseen strip does not eat into the beach; the offshore direction
 * beside the jetty then points up (offshore from the beach), not sideways. */
static void test_structures_not_coast(void **state)
{
    (void)state;
    enum { w = 120, h = 80 };
    shore_fixture f;
    fixture_init(&f, w, h);
    static uint8_t sea3[w * h], coast[w * h];
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int land = y >= h - 12 ||                              /* beach */
                       (x >= 30 && x < 33 && y >= 20) ||           /* jetty */
                       (x >= 70 && x < 100 && y >= 45) ||          /* headland */
                       (x >= 40 && x < 60 && y >= 8 && y < 12) ||  /* breakwater */
                       (x >= 10 && x < 13 && y >= 30 && y < 33) || /* boat */
                       (x >= 40 && x < 65 && y >= 18 && y < 39);   /* missed water */
            sea3[y * w + x] = x >= w - 6 ? 2 : land ? 0 : 1;
        }
    long removed = -1;
    assert_int_equal(rw_shore_coast(&f.s, sea3, 2, coast, &removed), RW_OK);
    assert_int_equal(coast[(h - 1) * w + 5], 0);            /* beach */
    assert_int_equal(coast[(h - 12) * w + 110], 0);         /* beach beside the unseen strip */
    assert_int_equal(coast[50 * w + 85], 0);                /* headland */
    assert_int_equal(coast[40 * w + 31], 1);                /* jetty: not coast */
    assert_int_equal(coast[10 * w + 50], 1);                /* breakwater */
    assert_int_equal(coast[31 * w + 11], 1);                /* boat */
    assert_int_equal(coast[28 * w + 52], 1);                /* missed water, a third of the beach */
    assert_int_equal(coast[5 * w + 117], 1);                /* unseen: sea for the direction */
    long expect = 3 * (h - 12 - 20) + 4 * 20 + 9 + 25 * 21; /* jetty, breakwater, boat, water */
    assert_true(removed >= expect && removed <= expect + 6); /* + the jetty's foot */
    /* the direction beside the jetty, with and without the structure step */
    rw_shore_params sp = {100, 300, RW_SIDE_AUTO};
    assert_int_equal(rw_shore_update(&f.s, coast, &sp), RW_OK);
    int i = 40 * w + 36;
    printf("  beside the jetty: offshore (%d, %d) without structures\n", f.s.off_x[i],
           f.s.off_y[i]);
    assert_true(f.s.off_y[i] < -15000); /* up, away from the beach */
    for (size_t k = 0; k < (size_t)w * h; k++)
        coast[k] = sea3[k] != 0;
    assert_int_equal(rw_shore_update(&f.s, coast, &sp), RW_OK);
    printf("  beside the jetty: offshore (%d, %d) with the jetty as coast\n", f.s.off_x[i],
           f.s.off_y[i]);
    assert_true(f.s.off_x[i] > 15000); /* away from the jetty: sideways */
    /* r = 0 keeps every land edge */
    assert_int_equal(rw_shore_coast(&f.s, sea3, 0, coast, &removed), RW_OK);
    assert_int_equal(coast[40 * w + 31], 0);
    assert_int_equal(removed, 0);
    assert_int_equal(rw_shore_coast(&f.s, sea3, 17, coast, &removed), RW_EINVAL);
    fixture_check_guard(&f);
    fixture_free(&f);
}

/* Anchors (sea3 = 3: land on the land side's edge of the view): a beach
 * along the bottom (10 rows, its bottom row the anchors), a trough of
 * smooth water the masks missed inside the surf zone (rows 40-54) that runs
 * out of the frame on the left, and a headland from the beach that reaches
 * the right edge. With anchors the trough is not coast (it touches the
 * view's edge, but only beside the sea) and the offshore direction above it
 * points up, offshore from the beach; the headland (it holds anchors) stays.
 * Without anchors the trough is coast, as before, and the direction above
 * it points away from the trough. */
static void test_coast_anchored(void **state)
{
    (void)state;
    enum { w = 120, h = 80 };
    shore_fixture f;
    fixture_init(&f, w, h);
    static uint8_t sea3[w * h], coast[w * h];
    for (int anchored = 1; anchored >= 0; anchored--) {
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int beach = y >= h - 10, trough = x < 70 && y >= 40 && y < 55,
                    headland = x >= 100 && y >= 50;
                sea3[y * w + x] = beach || trough || headland ? 0 : 1;
                if (anchored && !sea3[y * w + x] && y == h - 1)
                    sea3[y * w + x] = 3;
            }
        long removed = -1;
        assert_int_equal(rw_shore_coast(&f.s, sea3, 2, coast, &removed), RW_OK);
        assert_int_equal(coast[(h - 1) * w + 5], 0);      /* beach */
        assert_int_equal(coast[60 * w + 110], 0);         /* headland */
        assert_int_equal(coast[47 * w + 30], !!anchored); /* trough: coast only without anchors */
        assert_int_equal(coast[47 * w + 0], !!anchored);
        assert_int_equal(removed, anchored ? 70 * 15 : 0);
        rw_shore_params sp = {100, 300, RW_SIDE_AUTO};
        assert_int_equal(rw_shore_update(&f.s, coast, &sp), RW_OK);
        int i = 30 * w + 30; /* above the trough */
        printf("  above the trough: offshore (%d, %d) %s anchors\n", f.s.off_x[i], f.s.off_y[i],
               anchored ? "with" : "without");
        assert_true(f.s.off_y[i] < -15000); /* up in both: the trough's edge lies below too */
        i = 47 * w + 30; /* inside the trough: sea for the direction with anchors */
        if (anchored)
            assert_true(f.s.off_y[i] < -15000);
        else
            assert_int_equal(f.s.off_x[i] | f.s.off_y[i], 0); /* land: no direction */
        /* between the trough and the beach */
        i = 60 * w + 30;
        printf("  between the trough and the beach: offshore (%d, %d)\n", f.s.off_x[i],
               f.s.off_y[i]);
        if (anchored)
            assert_true(f.s.off_y[i] < -15000); /* up, away from the beach */
        else
            assert_true(f.s.off_y[i] > 15000); /* down, away from the trough: onshore */
    }
    fixture_check_guard(&f);
    fixture_free(&f);
}

/* The update in steps (rw_shore_update_step, as the pipeline spreads it
 * over frames) gives exactly the whole update's outputs, and the offshore
 * vectors change only in the last step. */
static void test_steps_equal_update(void **state)
{
    (void)state;
    enum { w = 97, h = 61 };
    shore_fixture f;
    fixture_init(&f, w, h);
    static uint8_t sea[w * h], sea2[w * h];
    static rw_q14_t ox[w * h], oy[w * h];
    static uint8_t edge[w * h];
    static uint32_t d2[w * h];
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            sea[y * w + x] = y < 40 + (int)(8 * sin(x * 0.11)) && !(x > 60 && x < 64 && y > 30);
            sea2[y * w + x] = x > 20 + y / 3; /* a different coast for the steps to replace */
        }
    rw_shore_params sp = {100, 300, RW_SIDE_AUTO};
    assert_int_equal(rw_shore_update(&f.s, sea, &sp), RW_OK);
    memcpy(ox, f.s.off_x, sizeof ox);
    memcpy(oy, f.s.off_y, sizeof oy);
    memcpy(edge, f.s.edge, sizeof edge);
    memcpy(d2, f.s.dist2, sizeof d2);
    int n_canny = f.s.n_canny, n_seeds = f.s.n_seeds, side = f.s.side_used;
    assert_true(n_canny > 50);
    assert_int_equal(rw_shore_update(&f.s, sea2, &sp), RW_OK);
    for (int k = 0; k < RW_SHORE_STEPS; k++) {
        if (k < RW_SHORE_STEPS - 1) /* still the previous coast's vectors */
            assert_true(memcmp(ox, f.s.off_x, sizeof ox) != 0);
        assert_int_equal(rw_shore_update_step(&f.s, sea, &sp, k), RW_OK);
    }
    assert_memory_equal(ox, f.s.off_x, sizeof ox);
    assert_memory_equal(oy, f.s.off_y, sizeof oy);
    assert_memory_equal(edge, f.s.edge, sizeof edge);
    assert_memory_equal(d2, f.s.dist2, sizeof d2);
    assert_int_equal(f.s.n_canny, n_canny);
    assert_int_equal(f.s.n_seeds, n_seeds);
    assert_int_equal(f.s.side_used, side);
    assert_int_equal(rw_shore_update_step(&f.s, sea, &sp, RW_SHORE_STEPS), RW_EINVAL);
    assert_int_equal(rw_shore_update_step(&f.s, sea, &sp, -1), RW_EINVAL);
    fixture_check_guard(&f);
    fixture_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_edt_bruteforce),
        cmocka_unit_test(test_edt_no_seeds),
        cmocka_unit_test(test_edt_far),
        cmocka_unit_test(test_blur_reference),
        cmocka_unit_test(test_horizontal_shore),
        cmocka_unit_test(test_diagonal_shore),
        cmocka_unit_test(test_curved_shore),
        cmocka_unit_test(test_all_sea_fallback),
        cmocka_unit_test(test_side_detection),
        cmocka_unit_test(test_canny_hysteresis),
        cmocka_unit_test(test_corner_land),
        cmocka_unit_test(test_tiny_sizes),
        cmocka_unit_test(test_arena_exact),
        cmocka_unit_test(test_bad_params),
        cmocka_unit_test(test_structures_not_coast),
        cmocka_unit_test(test_coast_anchored),
        cmocka_unit_test(test_steps_equal_update),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
