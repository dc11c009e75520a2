/* test_geo.c - the GeographicLib shim (platform/rw_geo.cpp) against
 * GeographicLib's own command-line tools, run as separate processes
 * (GeodSolve, GeodesicProj, CartConvert from geographiclib-tools), over
 * the ground a camera 100 m up sees: about 200 points within 2 km of the
 * nadir at beaches from 60 N to 34 S, and one on the antimeridian.
 *
 * Both sides get identical inputs: every number fed to a tool is printed
 * as decimal text and the shim gets strtod() of that same text (the tools
 * parse with the C++ stream, also correctly rounded). The tools print
 * lengths to 1e-9 m (-p 9) and angles to 1e-14 degree (about 1e-9 m), so
 * two correct implementations agree to a few nanometres; the requirement
 * for the lookup table is 1 cm, the tests demand a micrometre.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "rw_error.h"
#include "rw_geo.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define MAXPTS 400
#define TOL_M 1e-6      /* shim vs tools, and round trips, metres */
#define GRID_STEP 250.0 /* metres; the grid is +-2000 m, clipped to a 2 km disc */
#define REACH_M 2000.0

typedef struct {
    const char *name;
    double lat, lon;
} site;

static const site sites[] = {
    {"Outer Banks, NC", 36.18, -75.75},     {"Palm Beach, FL", 26.79, -80.03},
    {"60 N (Bergen)", 60.0, 5.3},           {"Bondi, Sydney", -33.9, 151.2},
    {"Fiji, antimeridian", -16.5, 179.995},
};
#define NSITES (sizeof sites / sizeof sites[0])

/* Worst differences over all sites, printed at the end. */
static double worst_aeqd_rev, worst_aeqd_fwd, worst_aeqd_trip, worst_direct, worst_inverse,
    worst_geod_trip, worst_enu, worst_enu_trip;

/* ---- running a tool ---- */

typedef struct {
    char text[MAXPTS * 120];
    size_t used;
    int lines;
} input_buf;

static void in_reset(input_buf *b)
{
    b->used = 0;
    b->lines = 0;
    b->text[0] = '\0';
}

/* Append one line of k numbers as fixed-point text (no exponent: the tools
 * read degrees-minutes-seconds syntax) and return the values as parsed
 * back from that text, which is what the shim must get too. */
static void in_line(input_buf *b, int k, const double *v, double *parsed)
{
    for (int j = 0; j < k; j++) {
        char tok[64];
        snprintf(tok, sizeof tok, "%.15f", v[j]);
        if (parsed)
            parsed[j] = strtod(tok, NULL);
        int n = snprintf(b->text + b->used, sizeof b->text - b->used, "%s%s", tok,
                         j + 1 < k ? " " : "\n");
        assert_true(n > 0 && (size_t)n < sizeof b->text - b->used);
        b->used += (size_t)n;
    }
    b->lines++;
}

/* Run "tool args" on the lines of in; each output line must hold at least
 * ncols numbers, which go to out. */
static void run_tool(const char *tool_args, const input_buf *in, int ncols, double out[][4])
{
    const char *tmp = getenv("TMPDIR");
    char path[512];
    snprintf(path, sizeof path, "%s/rw_test_geo_XXXXXX", tmp && *tmp ? tmp : "/tmp");
    int fd = mkstemp(path);
    if (fd < 0)
        fail_msg("cannot create a temporary file %s", path);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    assert_int_equal(fwrite(in->text, 1, in->used, f), in->used);
    assert_int_equal(fclose(f), 0);

    char cmd[768];
    snprintf(cmd, sizeof cmd, "%s --input-file %s", tool_args, path);
    FILE *p = popen(cmd, "r");
    if (!p) {
        unlink(path);
        fail_msg("cannot run '%s'", cmd);
    }
    char line[512];
    int n = 0, bad = 0;
    char bad_line[512] = "";
    while (fgets(line, sizeof line, p)) {
        char *s = line, *end;
        int j = 0;
        for (; j < ncols; j++, s = end) {
            double v = strtod(s, &end);
            if (end == s)
                break;
            if (n < MAXPTS)
                out[n][j] = v;
        }
        if (j < ncols && !bad++)
            snprintf(bad_line, sizeof bad_line, "%s", line);
        n++;
    }
    int st = pclose(p);
    unlink(path);
    if (st == -1 || !WIFEXITED(st) || WEXITSTATUS(st) != 0 || bad || n != in->lines)
        fail_msg("'%s': exit status %d, %d of %d lines, first bad line \"%s\"%s", tool_args,
                 st == -1 || !WIFEXITED(st) ? -1 : WEXITSTATUS(st), n, in->lines, bad_line,
                 st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 127
                     ? " (not installed? the tools are in geographiclib-tools: make deps)"
                     : "");
}

/* ---- distances between nearby positions ---- */

static double dlon_deg(double a, double b)
{
    return remainder(a - b, 360.0);
}

/* Metres between two nearby points (an upper bound: radius 6400 km). */
static double sep_m(double lat1, double lon1, double lat2, double lon2)
{
    double k = 6.4e6 * M_PI / 180;
    double dn = (lat1 - lat2) * k, de = dlon_deg(lon1, lon2) * k * cos(lat1 * M_PI / 180);
    return hypot(dn, de);
}

/* Azimuth difference, degrees in (-180, 180], as metres at distance s. */
static double az_m(double a, double b, double s)
{
    return fabs(remainder(a - b, 360.0)) * M_PI / 180 * fmax(s, 1.0);
}

static void note(double *worst, double v, double tol, const char *what, const site *st, int k)
{
    if (!(v <= tol))
        fail_msg("%s at %s, point %d: %.3g m (limit %.3g m)", what, st->name, k, v, tol);
    if (v > *worst)
        *worst = v;
}

/* The ground grid: (x, y) in the AEQD plane about the site, 2 km disc. */
static int ground_grid(double xy[][2])
{
    int n = 0;
    for (double y = -REACH_M; y <= REACH_M; y += GRID_STEP)
        for (double x = -REACH_M; x <= REACH_M; x += GRID_STEP)
            if (hypot(x, y) <= REACH_M) {
                xy[n][0] = x;
                xy[n][1] = y;
                n++;
            }
    return n;
}

/* ---- azimuthal equidistant ---- */

static void test_aeqd_against_geodesicproj(void **state)
{
    (void)state;
    static double xy[MAXPTS][2], cli[MAXPTS][4], cli2[MAXPTS][4], ll[MAXPTS][2];
    static input_buf in;
    int n = ground_grid(xy);
    assert_true(n >= 190 && n <= MAXPTS);
    for (size_t s = 0; s < NSITES; s++) {
        const site *st = &sites[s];
        char args[128];

        /* reverse: plane -> lat, lon */
        in_reset(&in);
        for (int k = 0; k < n; k++)
            in_line(&in, 2, xy[k], NULL); /* multiples of 250: exact as text */
        snprintf(args, sizeof args, "GeodesicProj -z %.6f %.6f -r -p 9", st->lat, st->lon);
        run_tool(args, &in, 2, cli);
        for (int k = 0; k < n; k++) {
            double lat, lon;
            assert_int_equal(rw_geo_aeqd_reverse(st->lat, st->lon, xy[k][0], xy[k][1], &lat, &lon),
                             0);
            note(&worst_aeqd_rev, sep_m(lat, lon, cli[k][0], cli[k][1]), TOL_M,
                 "AEQD reverse vs GeodesicProj -r", st, k);
            /* round trip of the shim alone */
            double x, y;
            assert_int_equal(rw_geo_aeqd_forward(st->lat, st->lon, lat, lon, &x, &y), 0);
            note(&worst_aeqd_trip, hypot(x - xy[k][0], y - xy[k][1]), TOL_M,
                 "AEQD reverse then forward", st, k);
        }

        /* forward: lat, lon (the tool's own answers) -> plane */
        in_reset(&in);
        for (int k = 0; k < n; k++)
            in_line(&in, 2, cli[k], ll[k]);
        snprintf(args, sizeof args, "GeodesicProj -z %.6f %.6f -p 9", st->lat, st->lon);
        run_tool(args, &in, 2, cli2);
        for (int k = 0; k < n; k++) {
            double x, y;
            assert_int_equal(rw_geo_aeqd_forward(st->lat, st->lon, ll[k][0], ll[k][1], &x, &y), 0);
            note(&worst_aeqd_fwd, hypot(x - cli2[k][0], y - cli2[k][1]), TOL_M,
                 "AEQD forward vs GeodesicProj", st, k);
            /* and back to where the grid started (the text rounding of
             * lat, lon is 1e-15 degree, 1e-10 m) */
            note(&worst_aeqd_fwd, hypot(x - xy[k][0], y - xy[k][1]), TOL_M,
                 "AEQD forward vs the grid", st, k);
            double lat, lon;
            assert_int_equal(rw_geo_aeqd_reverse(st->lat, st->lon, x, y, &lat, &lon), 0);
            note(&worst_aeqd_trip, sep_m(lat, lon, ll[k][0], ll[k][1]), TOL_M,
                 "AEQD forward then reverse", st, k);
        }
        /* the centre maps to the origin */
        double x, y;
        assert_int_equal(rw_geo_aeqd_forward(st->lat, st->lon, st->lat, st->lon, &x, &y), 0);
        assert_true(fabs(x) < 1e-9 && fabs(y) < 1e-9);
    }
}

/* ---- geodesics ---- */

static void test_geodesic_against_geodsolve(void **state)
{
    (void)state;
    static double q[MAXPTS][4], par[MAXPTS][4], cli[MAXPTS][4], cli2[MAXPTS][4];
    static input_buf in;
    const double dist[] = {0.5, 10, 100, 250, 500, 1000, 1500, 2000};
    for (size_t s = 0; s < NSITES; s++) {
        const site *st = &sites[s];
        int n = 0;
        for (int a = 0; a < 24; a++)
            for (int d = 0; d < 8; d++, n++) {
                q[n][0] = st->lat;
                q[n][1] = st->lon;
                q[n][2] = -180 + 15.0 * a + 0.25 * d; /* not only round azimuths */
                q[n][3] = dist[d];
            }
        in_reset(&in);
        for (int k = 0; k < n; k++)
            in_line(&in, 4, q[k], par[k]);
        run_tool("GeodSolve -p 9", &in, 3, cli);
        for (int k = 0; k < n; k++) {
            double lat2, lon2, azi2;
            assert_int_equal(
                rw_geo_direct(par[k][0], par[k][1], par[k][2], par[k][3], &lat2, &lon2, &azi2), 0);
            note(&worst_direct, sep_m(lat2, lon2, cli[k][0], cli[k][1]), TOL_M,
                 "direct vs GeodSolve", st, k);
            note(&worst_direct, az_m(azi2, cli[k][2], par[k][3]), TOL_M, "direct azi2 vs GeodSolve",
                 st, k);
            /* consistency: the inverse of the direct gives s12, azi1, azi2 back */
            double s12, a1, a2;
            assert_int_equal(rw_geo_inverse(par[k][0], par[k][1], lat2, lon2, &s12, &a1, &a2), 0);
            note(&worst_geod_trip, fabs(s12 - par[k][3]), TOL_M, "inverse(direct) distance", st, k);
            note(&worst_geod_trip, az_m(a1, par[k][2], s12), TOL_M, "inverse(direct) azi1", st, k);
            note(&worst_geod_trip, az_m(a2, azi2, s12), TOL_M, "inverse(direct) azi2", st, k);
            /* and the AEQD plane is the geodesic polar map: s (sin az, cos az) */
            double x, y, az = par[k][2] * M_PI / 180;
            assert_int_equal(rw_geo_aeqd_forward(par[k][0], par[k][1], lat2, lon2, &x, &y), 0);
            note(&worst_geod_trip, hypot(x - par[k][3] * sin(az), y - par[k][3] * cos(az)), TOL_M,
                 "AEQD vs direct", st, k);
        }

        /* inverse, from the tool's own end points */
        in_reset(&in);
        for (int k = 0; k < n; k++) {
            double v[4] = {st->lat, st->lon, cli[k][0], cli[k][1]};
            in_line(&in, 4, v, par[k]);
        }
        run_tool("GeodSolve -i -p 9", &in, 3, cli2); /* azi1 azi2 s12 */
        for (int k = 0; k < n; k++) {
            double s12, a1, a2;
            assert_int_equal(
                rw_geo_inverse(par[k][0], par[k][1], par[k][2], par[k][3], &s12, &a1, &a2), 0);
            note(&worst_inverse, fabs(s12 - cli2[k][2]), TOL_M, "inverse s12 vs GeodSolve -i", st,
                 k);
            note(&worst_inverse, az_m(a1, cli2[k][0], s12), TOL_M, "inverse azi1 vs GeodSolve -i",
                 st, k);
            note(&worst_inverse, az_m(a2, cli2[k][1], s12), TOL_M, "inverse azi2 vs GeodSolve -i",
                 st, k);
            /* the direct of the inverse lands on the point */
            double lat2, lon2;
            assert_int_equal(rw_geo_direct(par[k][0], par[k][1], a1, s12, &lat2, &lon2, NULL), 0);
            note(&worst_geod_trip, sep_m(lat2, lon2, par[k][2], par[k][3]), TOL_M,
                 "direct(inverse)", st, k);
        }
    }
}

/* ---- local east-north-up ---- */

static void test_enu_against_cartconvert(void **state)
{
    (void)state;
    static double xy[MAXPTS][2], ll[MAXPTS][4], par[MAXPTS][4], cli[MAXPTS][4], enu[MAXPTS][4];
    static input_buf in;
    int n = ground_grid(xy);
    const double h0 = 100; /* the camera, above the ellipsoid */
    for (size_t s = 0; s < NSITES; s++) {
        const site *st = &sites[s];
        char args[128];
        /* ground points (height 0 .. 20 m) under the camera */
        in_reset(&in);
        for (int k = 0; k < n; k++) {
            double lat, lon;
            assert_int_equal(rw_geo_aeqd_reverse(st->lat, st->lon, xy[k][0], xy[k][1], &lat, &lon),
                             0);
            double v[3] = {lat, lon, (k % 5) * 5.0};
            in_line(&in, 3, v, ll[k]);
        }
        snprintf(args, sizeof args, "CartConvert -l %.6f %.6f %.1f -p 9", st->lat, st->lon, h0);
        run_tool(args, &in, 3, cli);
        for (int k = 0; k < n; k++) {
            double e, nn, u;
            assert_int_equal(rw_geo_geodetic_to_enu(st->lat, st->lon, h0, ll[k][0], ll[k][1],
                                                    ll[k][2], &e, &nn, &u),
                             0);
            note(&worst_enu, hypot(hypot(e - cli[k][0], nn - cli[k][1]), u - cli[k][2]), TOL_M,
                 "geodetic->ENU vs CartConvert -l", st, k);
            /* a ground point 2 km away is below the camera's level plane
             * by h0 - h plus the Earth's curvature, about d^2 / 2R */
            double d = hypot(e, nn), drop = d * d / (2 * 6.37e6);
            assert_true(fabs(u - (ll[k][2] - h0 - drop)) < 0.01 + 0.005 * drop);
            double lat, lon, h;
            assert_int_equal(rw_geo_enu_to_geodetic(st->lat, st->lon, h0, e, nn, u, &lat, &lon, &h),
                             0);
            note(&worst_enu_trip, hypot(sep_m(lat, lon, ll[k][0], ll[k][1]), h - ll[k][2]), TOL_M,
                 "ENU round trip", st, k);
        }
        /* reverse: the tool's ENU back to geodetic */
        in_reset(&in);
        for (int k = 0; k < n; k++)
            in_line(&in, 3, cli[k], par[k]);
        snprintf(args, sizeof args, "CartConvert -l %.6f %.6f %.1f -r -p 9", st->lat, st->lon, h0);
        run_tool(args, &in, 3, enu);
        for (int k = 0; k < n; k++) {
            double lat, lon, h;
            assert_int_equal(rw_geo_enu_to_geodetic(st->lat, st->lon, h0, par[k][0], par[k][1],
                                                    par[k][2], &lat, &lon, &h),
                             0);
            note(&worst_enu, hypot(sep_m(lat, lon, enu[k][0], enu[k][1]), h - enu[k][2]), TOL_M,
                 "ENU->geodetic vs CartConvert -l -r", st, k);
        }
    }
}

/* ---- bad arguments ---- */

static void test_invalid_input(void **state)
{
    (void)state;
    const double bad_lat[] = {NAN, INFINITY, -INFINITY, 90.000000001, -91, 1e300};
    const double bad_num[] = {NAN, INFINITY, -INFINITY};
    double a = 7, b = 8, c = 9;
    for (size_t k = 0; k < sizeof bad_lat / sizeof bad_lat[0]; k++) {
        double L = bad_lat[k];
        assert_int_equal(rw_geo_direct(L, 0, 0, 10, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_inverse(L, 0, 0, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_inverse(0, 0, L, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_forward(L, 0, 0, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_forward(0, 0, L, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_reverse(L, 0, 0, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(L, 0, 0, 1, 1, 1, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(L, 0, 0, 0, 0, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(0, 0, 0, L, 0, 0, &a, &b, &c), RW_EINVAL);
    }
    for (size_t k = 0; k < sizeof bad_num / sizeof bad_num[0]; k++) {
        double v = bad_num[k];
        assert_int_equal(rw_geo_direct(0, v, 0, 10, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_direct(0, 0, v, 10, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_direct(0, 0, 0, v, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_inverse(0, v, 0, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_inverse(0, 0, 0, v, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_forward(0, v, 0, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_forward(0, 0, 0, v, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_reverse(0, v, 0, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_reverse(0, 0, v, 0, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_aeqd_reverse(0, 0, 0, v, &a, &b), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(0, v, 0, 1, 1, 1, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(0, 0, v, 1, 1, 1, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(0, 0, 0, v, 1, 1, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(0, 0, 0, 1, v, 1, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_enu_to_geodetic(0, 0, 0, 1, 1, v, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(0, v, 0, 0, 0, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(0, 0, v, 0, 0, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(0, 0, 0, 0, v, 0, &a, &b, &c), RW_EINVAL);
        assert_int_equal(rw_geo_geodetic_to_enu(0, 0, 0, 0, 0, v, &a, &b, &c), RW_EINVAL);
    }
    /* failures leave the outputs alone */
    assert_true(a == 7 && b == 8 && c == 9);
    /* missing required outputs */
    assert_int_equal(rw_geo_direct(0, 0, 0, 10, NULL, &b, &c), RW_EINVAL);
    assert_int_equal(rw_geo_inverse(0, 0, 1, 1, NULL, &b, &c), RW_EINVAL);
    assert_int_equal(rw_geo_aeqd_forward(0, 0, 0, 0, &a, NULL), RW_EINVAL);
    assert_int_equal(rw_geo_aeqd_reverse(0, 0, 0, 0, NULL, &b), RW_EINVAL);
    assert_int_equal(rw_geo_enu_to_geodetic(0, 0, 0, 0, 0, 0, &a, &b, NULL), RW_EINVAL);
    assert_int_equal(rw_geo_geodetic_to_enu(0, 0, 0, 0, 0, 0, NULL, &b, &c), RW_EINVAL);
    /* the edges of the valid range work: poles, the antimeridian,
     * longitudes outside [-180, 180), optional azimuth outputs */
    double lat, lon, s12;
    assert_int_equal(rw_geo_direct(90, 0, 180, 1000, &lat, &lon, NULL), 0);
    assert_true(fabs(lat - (90 - 1000 / 111694.0)) < 1e-4);
    assert_int_equal(rw_geo_inverse(-90, 0, 90, 0, &s12, NULL, NULL), 0);
    assert_true(fabs(s12 - 20003931.4586) < 1e-3); /* WGS84 meridian, pole to pole */
    assert_int_equal(rw_geo_aeqd_forward(0, 179.9999, 0, -179.9999, &a, &b), 0);
    assert_true(fabs(a - 2 * 11.1319) < 1e-3 && fabs(b) < 1e-6);
    assert_int_equal(rw_geo_aeqd_reverse(10, 540, 0, 0, &lat, &lon), 0);
    assert_true(fabs(lat - 10) < 1e-12 && fabs(remainder(lon - 180, 360)) < 1e-12);
}

static int print_worst(void **state)
{
    (void)state;
    print_message("geo: worst |shim - GeographicLib tools| (m): AEQD reverse %.3g, forward %.3g, "
                  "direct %.3g, inverse %.3g, ENU %.3g\n",
                  worst_aeqd_rev, worst_aeqd_fwd, worst_direct, worst_inverse, worst_enu);
    print_message("geo: worst round trip (m): AEQD %.3g, geodesic direct/inverse %.3g, ENU %.3g\n",
                  worst_aeqd_trip, worst_geod_trip, worst_enu_trip);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_aeqd_against_geodesicproj),
        cmocka_unit_test(test_geodesic_against_geodsolve),
        cmocka_unit_test(test_enu_against_cartconvert),
        cmocka_unit_test(test_invalid_input),
    };
    return cmocka_run_group_tests(tests, NULL, print_worst);
}
