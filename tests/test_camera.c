/* test_camera.c - the camera model and the ray/sphere intersection on a
 * real UAV camera with surveyed ground points (CIRN Duck, tests/data/cirn-duck),
 * round trips, the analytic horizon and ground sample distance. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_camera.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_geo.h"
#include "rw_lutbuild.h"
#include "test_data.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The number after "key": at or after *pos in a JSON text. */
static double jnum(const char *text, const char **pos, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(*pos, pat);
    assert_non_null(p);
    p += strlen(pat);
    char *end;
    double v = strtod(p, &end);
    assert_true(end != p);
    *pos = end;
    (void)text;
    return v;
}

typedef struct {
    rw_camera cam;
    double gcp[5][5]; /* lat, lon, height, u, v */
} duck;

static void load_duck(duck *d)
{
    char path[512];
    snprintf(path, sizeof path, "%s/cirn-duck/gcp_fixture.json", rw_test_data());
    char *t;
    size_t len;
    assert_int_equal(rw_file_read_all(path, 1 << 20, &t, &len), RW_OK);
    const char *p = t;
    rw_intrinsics in;
    in.width = (int)jnum(t, &p, "width");
    in.height = (int)jnum(t, &p, "height");
    in.fx = jnum(t, &p, "fx");
    in.fy = jnum(t, &p, "fy");
    in.cx = jnum(t, &p, "cx");
    in.cy = jnum(t, &p, "cy");
    in.k1 = jnum(t, &p, "k1");
    in.k2 = jnum(t, &p, "k2");
    in.p1 = jnum(t, &p, "p1");
    in.p2 = jnum(t, &p, "p2");
    in.k3 = jnum(t, &p, "k3");
    rw_pose pose;
    pose.lat_deg = jnum(t, &p, "lat_deg");
    pose.lon_deg = jnum(t, &p, "lon_deg");
    pose.height_m = jnum(t, &p, "height_m");
    pose.yaw_deg = jnum(t, &p, "yaw_deg");
    pose.pitch_deg = jnum(t, &p, "pitch_deg");
    pose.roll_deg = jnum(t, &p, "roll_deg");
    assert_int_equal(rw_camera_init(&d->cam, &in, &pose), RW_OK);
    for (int k = 0; k < 5; k++) {
        d->gcp[k][0] = jnum(t, &p, "lat_deg");
        d->gcp[k][1] = jnum(t, &p, "lon_deg");
        d->gcp[k][2] = jnum(t, &p, "height_m");
        const char *q = strstr(p, "\"pixel\": [");
        assert_non_null(q);
        q += strlen("\"pixel\": [");
        char *end;
        d->gcp[k][3] = strtod(q, &end);
        d->gcp[k][4] = strtod(end + 1, &end);
        p = end;
    }
    free(t);
}

/* Each surveyed point projects within 3 px of its listed pixel; each listed
 * pixel unprojects at the point's height within 1.5 m of the point. (The
 * fixture's heights are above NAVD88 like the camera's; the water is 0.) */
static void test_duck_gcps(void **state)
{
    (void)state;
    duck d;
    load_duck(&d);
    for (int k = 0; k < 5; k++) {
        double u, v;
        assert_int_equal(rw_geo_to_pixel(&d.cam, d.gcp[k][0], d.gcp[k][1], d.gcp[k][2], &u, &v),
                         RW_OK);
        double e = hypot(u - d.gcp[k][3], v - d.gcp[k][4]);
        double lat, lon, dist, s12, a1, a2;
        assert_int_equal(
            rw_pixel_to_geo(&d.cam, d.gcp[k][3], d.gcp[k][4], d.gcp[k][2], &lat, &lon, &dist),
            RW_OK);
        assert_int_equal(rw_geo_inverse(lat, lon, d.gcp[k][0], d.gcp[k][1], &s12, &a1, &a2), RW_OK);
        printf("GCP %d: projects %.2f px from its pixel, unprojects %.2f m from the point\n", k + 1,
               e, s12);
        assert_true(e <= 3.0);
        assert_true(s12 <= 1.5);
    }
}

/* pixel -> ground -> pixel within 0.05 px, distorted camera, whole frame. */
static void test_round_trip(void **state)
{
    (void)state;
    duck d;
    load_duck(&d);
    double worst = 0;
    int n = 0;
    for (double v = 0; v < d.cam.in.height; v += 97)
        for (double u = 0; u < d.cam.in.width; u += 131) {
            double s, az, rg, e[3], u2, v2;
            if (rw_camera_ground(&d.cam, u, v, 0, &s, &az, &rg) != RW_OK)
                continue;
            rw_camera_ground_enu(&d.cam, s, az, 0, e);
            assert_int_equal(rw_camera_project(&d.cam, e, &u2, &v2), RW_OK);
            worst = fmax(worst, hypot(u2 - u, v2 - v));
            n++;
        }
    printf("round trip over %d pixels: worst %.2e px\n", n, worst);
    assert_true(n > 300);
    assert_true(worst < 0.05);
    /* and through latitude/longitude (GeographicLib) */
    worst = 0;
    for (double v = 1100; v < 2160; v += 211)
        for (double u = 0; u < 3840; u += 401) {
            double lat, lon, dist, u2, v2;
            assert_int_equal(rw_pixel_to_geo(&d.cam, u, v, 0, &lat, &lon, &dist), RW_OK);
            assert_int_equal(rw_geo_to_pixel(&d.cam, lat, lon, 0, &u2, &v2), RW_OK);
            worst = fmax(worst, hypot(u2 - u, v2 - v));
        }
    assert_true(worst < 0.05);
    /* distortion and its inverse */
    for (double y = -0.5; y <= 0.5; y += 0.1)
        for (double x = -0.8; x <= 0.8; x += 0.1) {
            double u, v, x2, y2;
            rw_camera_distort(&d.cam.in, x, y, &u, &v);
            assert_int_equal(rw_camera_undistort(&d.cam.in, u, v, &x2, &y2), RW_OK);
            assert_true(fabs(x2 - x) < 1e-9 && fabs(y2 - y) < 1e-9);
        }
}

/* A level camera: ground starts exactly at the analytic dip below the
 * horizontal, cos(dip) = R / (R + h). */
static void test_horizon_dip(void **state)
{
    (void)state;
    rw_intrinsics in;
    rw_intrinsics_from_hfov(&in, 1920, 1080, 60);
    double heights[] = {10, 100, 1000};
    for (int k = 0; k < 3; k++) {
        rw_pose pose = {36.0, -75.0, heights[k], 30, 0, 0};
        rw_camera c;
        assert_int_equal(rw_camera_init(&c, &in, &pose), RW_OK);
        double dip = acos(c.R / (c.R + pose.height_m));
        assert_true(fabs(rw_camera_dip_deg(&c) - dip * 180 / M_PI) < 1e-12);
        double v_h = in.cy + in.fy * tan(dip); /* rows grow downwards */
        double s, az, rg;
        assert_int_equal(rw_camera_ground(&c, in.cx, v_h + 1e-3, 0, &s, &az, &rg), RW_OK);
        assert_int_equal(rw_camera_ground(&c, in.cx, v_h - 1e-3, 0, &s, &az, &rg), RW_ERANGE);
        /* just below the horizon the ground is at the horizon distance */
        assert_int_equal(rw_camera_ground(&c, in.cx, v_h + 1e-6, 0, &s, &az, &rg), RW_OK);
        double horizon = c.R * dip;
        assert_true(fabs(s - horizon) / horizon < 0.02);
        assert_true(fabs(az - 30) < 1e-6);
        printf("h %.0f m: dip %.4f deg at row %.3f, horizon %.0f m\n", pose.height_m,
               dip * 180 / M_PI, v_h, horizon);
    }
}

/* Straight down: the ground sample distance at the centre is h / f, and
 * the footprint half-width is h tan(hfov / 2) (to the Earth's curvature). */
static void test_nadir_gsd(void **state)
{
    (void)state;
    rw_intrinsics in;
    rw_intrinsics_from_hfov(&in, 1000, 800, 90); /* fx = 500 */
    rw_pose pose = {45.0, 10.0, 100.0, 0, -90, 0};
    rw_camera c;
    assert_int_equal(rw_camera_init(&c, &in, &pose), RW_OK);
    double s0, s1, az, rg;
    assert_int_equal(rw_camera_ground(&c, in.cx, in.cy, 0, &s0, &az, &rg), RW_OK);
    assert_true(s0 < 1e-6);
    assert_true(fabs(rg - 100) < 1e-6);
    assert_int_equal(rw_camera_ground(&c, in.cx + 1, in.cy, 0, &s1, &az, &rg), RW_OK);
    assert_true(fabs(s1 - 100.0 / 500.0) < 1e-6);
    assert_true(fabs(az - 90) < 1e-6); /* yaw 0, image right = east */
    /* edge of the frame: 100 tan(45 deg) = 100 m */
    assert_int_equal(rw_camera_ground(&c, in.cx + 500, in.cy, 0, &s1, &az, &rg), RW_OK);
    assert_true(fabs(s1 - 100) < 0.01);
    /* image top = north for yaw 0 looking down */
    assert_int_equal(rw_camera_ground(&c, in.cx, 0, 0, &s1, &az, &rg), RW_OK);
    assert_true(fabs(az) < 1e-6 || fabs(az - 360) < 1e-6);
    /* rw_camera_gsd: h / f straight down; tilted 40 degrees off nadir the
     * along-look distance is h / (f cos^2(40 deg)) (slant range h / cos,
     * foreshortened by another cos), larger than the across-look one */
    double g;
    assert_int_equal(rw_camera_gsd(&c, in.cx, in.cy, &g), RW_OK);
    assert_true(fabs(g - 0.2) < 1e-6);
    rw_pose tilt = {45.0, 10.0, 100.0, 0, -50, 0};
    assert_int_equal(rw_camera_init(&c, &in, &tilt), RW_OK);
    assert_int_equal(rw_camera_gsd(&c, in.cx, in.cy, &g), RW_OK);
    double c40 = cos(40 * M_PI / 180);
    assert_true(fabs(g - 100.0 / (500.0 * c40 * c40)) < 1e-3);
    /* a pixel of sky has none */
    rw_pose level = {45.0, 10.0, 100.0, 0, 0, 0};
    assert_int_equal(rw_camera_init(&c, &in, &level), RW_OK);
    assert_int_not_equal(rw_camera_gsd(&c, in.cx, 10, &g), RW_OK);
}

static void test_bad_camera(void **state)
{
    (void)state;
    rw_intrinsics in;
    rw_intrinsics_from_hfov(&in, 640, 480, 60);
    rw_pose pose = {36.0, -75.0, -5, 0, -45, 0};
    rw_camera c;
    assert_int_equal(rw_camera_init(&c, &in, &pose), RW_EINVAL);
    pose.height_m = 50;
    pose.lat_deg = 91;
    assert_int_equal(rw_camera_init(&c, &in, &pose), RW_EINVAL);
    pose.lat_deg = 36;
    in.fx = 0;
    assert_int_equal(rw_camera_init(&c, &in, &pose), RW_EINVAL);
    /* looking up: everything is sky */
    rw_intrinsics_from_hfov(&in, 640, 480, 60);
    pose.pitch_deg = 45;
    assert_int_equal(rw_camera_init(&c, &in, &pose), RW_OK);
    double s, az, rg;
    assert_int_equal(rw_camera_ground(&c, 320, 240, 0, &s, &az, &rg), RW_ERANGE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_duck_gcps),   cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_horizon_dip), cmocka_unit_test(test_nadir_gsd),
        cmocka_unit_test(test_bad_camera),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
