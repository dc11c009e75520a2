/* test_lutbuild.c - the lookup table built for a 100 m camera against
 * GeographicLib's own command-line tools (GeodesicProj, run as separate
 * processes), the choice of q0, the raster, the step-wise build, and
 * grounding points of the picture by a table's camera. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_geo.h"
#include "rw_lut.h"
#include "rw_lutbuild.h"
#include "rw_lutsetup.h"
#include "rw_pipeline.h"

#define W 320
#define H 180

typedef struct {
    rw_lut l;
    void *mem;
    rw_lutbuild *b;
    rw_intrinsics in;
    rw_pose pose;
    rw_camera cam;
} fixture;

static void build(fixture *f, double pitch)
{
    rw_intrinsics_from_hfov(&f->in, W, H, 70);
    rw_pose pose = {36.1832, -75.7519, 100.0, 82.6, pitch, -0.3};
    f->pose = pose;
    assert_int_equal(rw_camera_init(&f->cam, &f->in, &f->pose), RW_OK);
    long cap = 2L * W * H;
    rw_arena a;
    rw_arena_measure(&a);
    rw_lut_layout(&f->l, &a, W, H, cap);
    f->mem = malloc(a.used);
    rw_arena_init(&a, f->mem, a.used);
    rw_lut_layout(&f->l, &a, W, H, cap);
    rw_lutbuild_params bp = {1500, 0, cap, 8};
    assert_int_equal(rw_lutbuild_init(&f->b, W, H, W, H, &bp), RW_OK);
    char err[256];
    int rc = rw_lutbuild_run(f->b, &f->l, &f->in, &f->pose, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("build: %s", err);
}

static void done(fixture *f)
{
    rw_lutbuild_free(f->b);
    free(f->mem);
}

/* Our positions in the AEQD plane about q0 and our latitudes/longitudes
 * agree with GeodesicProj -z (forward and reverse) to 1 cm. */
static void test_against_geodesicproj(void **state)
{
    (void)state;
    fixture f;
    build(&f, -35);
    char tmp[] = "/tmp/rw_lutbuild_XXXXXX";
    int fd = mkstemp(tmp);
    assert_true(fd >= 0);
    FILE *in = fdopen(fd, "w");
    int idx[400], n = 0;
    double lat[400], lon[400];
    for (int j = 3; j < H && n < 400; j += 11)
        for (int i = 2; i < W && n < 400; i += 17) {
            int k = j * W + i;
            if (f.l.cell[k] < 0)
                continue;
            double u = i, v = j, dist; /* working = input size here */
            assert_int_equal(rw_pixel_to_geo(&f.cam, u, v, 0, &lat[n], &lon[n], &dist), RW_OK);
            fprintf(in, "%.12f %.12f\n", lat[n], lon[n]);
            idx[n++] = k;
        }
    fclose(in);
    assert_true(n > 150);
    char cmd[512];
    snprintf(cmd, sizeof cmd, "GeodesicProj -z %.12f %.12f -p 9 < %s", f.l.q0_lat, f.l.q0_lon, tmp);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    double worst = 0, range = 0;
    for (int k = 0; k < n; k++) {
        double x, y, azi, rk;
        assert_int_equal(fscanf(p, "%lf %lf %lf %lf", &x, &y, &azi, &rk), 4);
        double dx = x - f.l.pos_x[idx[k]] / 256.0, dy = y - f.l.pos_y[idx[k]] / 256.0;
        worst = fmax(worst, hypot(dx, dy));
        range = fmax(range, hypot(x, y));
    }
    assert_int_equal(pclose(p), 0);
    printf("AEQD positions vs GeodesicProj -z over %d pixels up to %.0f m from q0: worst %.4f m\n",
           n, range, worst);
    assert_true(worst <= 0.01);
    /* reverse: the table's positions back to latitude/longitude */
    in = fopen(tmp, "w");
    for (int k = 0; k < n; k++)
        fprintf(in, "%.6f %.6f\n", f.l.pos_x[idx[k]] / 256.0, f.l.pos_y[idx[k]] / 256.0);
    fclose(in);
    snprintf(cmd, sizeof cmd, "GeodesicProj -z %.12f %.12f -r -p 9 < %s", f.l.q0_lat, f.l.q0_lon,
             tmp);
    p = popen(cmd, "r");
    assert_non_null(p);
    worst = 0;
    for (int k = 0; k < n; k++) {
        double la, lo, azi, rk, s12, a1, a2;
        assert_int_equal(fscanf(p, "%lf %lf %lf %lf", &la, &lo, &azi, &rk), 4);
        assert_int_equal(rw_geo_inverse(la, lo, lat[k], lon[k], &s12, &a1, &a2), RW_OK);
        worst = fmax(worst, s12);
    }
    assert_int_equal(pclose(p), 0);
    printf("latitude/longitude vs GeodesicProj -z -r: worst %.4f m\n", worst);
    assert_true(worst <= 0.01);
    remove(tmp);
    done(&f);
}

/* q0 minimises W(q): moving it 5 m in any direction does not lower W; it
 * beats the nadir and the camera's look point at the image centre. */
/* rw_lut_work_to_geo: at the pixels' centres the table's own positions (1
 * cm), at the picture's edges its camera's (input pixel u = x - 0.5 here),
 * and nothing where the table sees no ground (sky, beyond max_range_m) or
 * off the picture. */
static void test_work_to_geo(void **state)
{
    (void)state;
    fixture f;
    build(&f, -8); /* the top rows are sky or beyond 1500 m */
    int ground = 0, off = 0;
    for (int j = 0; j < H; j += 7)
        for (int i = 0; i < W; i += 13) {
            double lat, lon, x, y;
            int rc = rw_lut_work_to_geo(&f.l, &f.cam, i + 0.5, j + 0.5, &lat, &lon);
            if (f.l.cell[j * W + i] < 0) {
                assert_int_equal(rc, RW_ERANGE);
                off++;
                continue;
            }
            assert_int_equal(rc, RW_OK);
            assert_int_equal(rw_geo_aeqd_forward(f.l.q0_lat, f.l.q0_lon, lat, lon, &x, &y), RW_OK);
            double d = hypot(x - f.l.pos_x[j * W + i] / 256.0, y - f.l.pos_y[j * W + i] / 256.0);
            assert_true(d < 0.01);
            ground++;
        }
    assert_true(ground > 100 && off > 20);
    double lat, lon, lat2, lon2, dist;
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, W, H, &lat, &lon), RW_OK); /* last pixel */
    assert_int_equal(rw_pixel_to_geo(&f.cam, W - 0.5, H - 0.5, 0, &lat2, &lon2, &dist), RW_OK);
    assert_true(lat == lat2 && lon == lon2);
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, 0, H, &lat, &lon), RW_OK);
    assert_int_equal(rw_pixel_to_geo(&f.cam, -0.5, H - 0.5, 0, &lat2, &lon2, &dist), RW_OK);
    assert_true(lat == lat2 && lon == lon2);
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, 0, 0, &lat, &lon), RW_ERANGE); /* sky */
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, -0.01, H, &lat, &lon), RW_ERANGE);
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, W + 0.01, H, &lat, &lon), RW_ERANGE);
    assert_int_equal(rw_lut_work_to_geo(&f.l, &f.cam, 5, NAN, &lat, &lon), RW_ERANGE);
    done(&f);
}

static void test_q0_minimises_distortion(void **state)
{
    (void)state;
    fixture f;
    build(&f, -30);
    double w0 = rw_lutbuild_distortion(f.b, f.l.q0_lat, f.l.q0_lon);
    for (int d = 0; d < 8; d++) {
        double la, lo, az2;
        rw_geo_direct(f.l.q0_lat, f.l.q0_lon, d * 45.0, 5.0, &la, &lo, &az2);
        assert_true(rw_lutbuild_distortion(f.b, la, lo) >= w0 * (1 - 1e-9));
    }
    double wn = rw_lutbuild_distortion(f.b, f.pose.lat_deg, f.pose.lon_deg);
    double clat, clon, dist;
    assert_int_equal(rw_pixel_to_geo(&f.cam, W / 2.0, H / 2.0, 0, &clat, &clon, &dist), RW_OK);
    double wc = rw_lutbuild_distortion(f.b, clat, clon);
    printf("W(q0) = %.3e m, W(nadir) = %.3e m, W(image centre) = %.3e m\n", w0, wn, wc);
    assert_true(w0 < wn);
    assert_true(w0 <= wc);
    done(&f);
}

/* The raster and the pixel/cell links are consistent: a pixel's cell is
 * near its position, and a cell's pixel sees (close to) the cell centre. */
static void test_raster_links(void **state)
{
    (void)state;
    fixture f;
    build(&f, -45);
    assert_true((long)f.l.gw * f.l.gh <= f.l.cap_cells);
    long seen = 0, checked = 0;
    for (int c = 0; c < f.l.gw * f.l.gh; c++) {
        int32_t pix = f.l.cell_pix[c];
        if (pix < 0)
            continue;
        seen++;
        double cx = f.l.gx0 + (c % f.l.gw) * f.l.cell_m, cy = f.l.gy0 - (c / f.l.gw) * f.l.cell_m;
        double px = f.l.pos_x[pix] / 256.0, py = f.l.pos_y[pix] / 256.0;
        /* within the pixel's own ground footprint (its Jacobian) */
        const int32_t *J = f.l.jac + 4 * pix;
        double reach =
            (fabs((double)J[0]) + fabs((double)J[1]) + fabs((double)J[2]) + fabs((double)J[3])) /
            65536.0;
        assert_true(hypot(px - cx, py - cy) <= reach + f.l.cell_m);
        checked++;
    }
    assert_true(seen > f.l.gw * f.l.gh / 4);
    for (int k = 0; k < W * H; k++) {
        if (f.l.cell[k] < 0)
            continue;
        int c = f.l.cell[k];
        double cx = f.l.gx0 + (c % f.l.gw) * f.l.cell_m, cy = f.l.gy0 - (c / f.l.gw) * f.l.cell_m;
        assert_true(hypot(f.l.pos_x[k] / 256.0 - cx, f.l.pos_y[k] / 256.0 - cy) <= f.l.cell_m);
    }
    printf("raster %dx%d of %.3f m, %ld cells seen\n", f.l.gw, f.l.gh, f.l.cell_m, seen);
    (void)checked;
    done(&f);
}

/* Built a few rows at a time, the table is the same as built at once. */
static void test_stepwise_equals_oneshot(void **state)
{
    (void)state;
    fixture f;
    build(&f, -35);
    size_t n = rw_lut_serialized_size(&f.l);
    uint8_t *a = malloc(n), *b = malloc(n);
    assert_int_equal(rw_lut_serialize(&f.l, a, n), RW_OK);
    memset(f.l.pos_x, 0, sizeof(int32_t) * W * H);
    assert_int_equal(rw_lutbuild_start(f.b, &f.l, &f.in, &f.pose), RW_OK);
    int steps = 0, rc;
    char err[256];
    while ((rc = rw_lutbuild_step(f.b, 7, err, sizeof err)) == 0)
        steps++;
    assert_int_equal(rc, 1);
    assert_true(steps > 20);
    assert_int_equal(rw_lut_serialized_size(&f.l), n);
    assert_int_equal(rw_lut_serialize(&f.l, b, n), RW_OK);
    assert_memory_equal(a, b, n);
    free(a);
    free(b);
    done(&f);
}

/* Looking at the sky: a clear error, no table. */
static void test_no_ground(void **state)
{
    (void)state;
    rw_intrinsics in;
    rw_intrinsics_from_hfov(&in, W, H, 40);
    rw_pose pose = {36.0, -75.0, 50.0, 0, 30, 0};
    rw_lut l;
    rw_arena a;
    rw_arena_measure(&a);
    rw_lut_layout(&l, &a, W, H, 1000);
    void *mem = malloc(a.used);
    rw_arena_init(&a, mem, a.used);
    rw_lut_layout(&l, &a, W, H, 1000);
    rw_lutbuild *b;
    rw_lutbuild_params bp = {1000, 0, 1000, 8};
    assert_int_equal(rw_lutbuild_init(&b, W, H, W, H, &bp), RW_OK);
    char err[256];
    assert_int_equal(rw_lutbuild_run(b, &l, &in, &pose, err, sizeof err), RW_ERANGE);
    assert_non_null(strstr(err, "no ground"));
    rw_lutbuild_free(b);
    free(mem);
}

/* A table file whose raster is longer a side than this run's ground
 * shoreline can take is refused by rw_lut_setup_file with a message naming
 * both sizes (it loaded, then every flow frame failed; found by
 * fuzz/fuzz_lut.c; the pipeline's side of it: tests/test_pipeline.c). */
static void test_setup_file_raster_too_long(void **state)
{
    (void)state;
    int tw = 32, th = 18;
    rw_config c;
    rw_config_defaults(&c);
    c.ground_mode = 1;
    c.max_side = 32;
    size_t need = rw_pipeline_need(&c, tw, th, 15);
    void *mem = malloc(need);
    rw_pipeline *p;
    assert_int_equal(rw_pipeline_init(&p, mem, need, &c, tw, th, 15), RW_OK);
    rw_lut *l = rw_pipeline_lut_slot(p, 0);
    l->in_w = tw;
    l->in_h = th;
    l->cell_m = 2;
    l->in = (rw_intrinsics){tw, th, 30, 30, 15.5, 8.5, 0, 0, 0, 0, 0};
    l->pose = (rw_pose){26.79, -80.03, 45, 90, -50, 0};
    l->R = 6371000;
    l->q0_lat = 26.79;
    l->q0_lon = -80.03;
    l->gw = 1152; /* the run's 1152 cells, but 256 a side at most */
    l->gh = 1;
    size_t len = rw_lut_serialized_size(l);
    uint8_t *buf = malloc(len);
    assert_int_equal(rw_lut_serialize(l, buf, len), RW_OK);
    char path[] = "/tmp/rw_lutsetup_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "wb");
    assert_int_equal(fwrite(buf, 1, len, f), len);
    fclose(f);
    char err[256] = "";
    assert_int_equal(rw_lut_setup_file(p, path, err, sizeof err), RW_EINVAL);
    assert_string_equal(err, "the table's ground raster (1152x1 cells) does not fit this run's "
                             "(1152 cells, at most 256 a side)");
    assert_null(p->lut);
    remove(path);
    free(buf);
    free(mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_against_geodesicproj),       cmocka_unit_test(test_work_to_geo),
        cmocka_unit_test(test_q0_minimises_distortion),    cmocka_unit_test(test_raster_links),
        cmocka_unit_test(test_stepwise_equals_oneshot),    cmocka_unit_test(test_no_ground),
        cmocka_unit_test(test_setup_file_raster_too_long),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
