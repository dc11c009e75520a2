/* ripwatch-lut - build, save and query the sphere-embedding lookup table.
 *
 *   ripwatch-lut --config FILE --out FILE.lut       build and save the table
 *   ripwatch-lut --config FILE --pixel U V          latitude, longitude, ground distance
 *   ripwatch-lut --config FILE --geo LAT LON HEIGHT where a point appears
 *   ripwatch-lut --info FILE.lut                    what a saved table was built for
 *
 * The frame size comes from [camera] width and height (or --size WxH); the
 * working size from [input] max_side, as in ripwatch replay.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_camera.h"
#include "rw_cfgfile.h"
#include "rw_convert.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_lut.h"
#include "rw_lutbuild.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: ripwatch-lut --config FILE [--size WxH] [--set S.K=V]... ACTION\n"
            "       ripwatch-lut --info FILE.lut\n"
            "actions:\n"
            "  --out FILE.lut        build the lookup table for the camera and pose of the\n"
            "                        configuration and save it (ripwatch replay --lut FILE.lut)\n"
            "  --pixel U V           latitude, longitude and ground distance from the nadir (m)\n"
            "                        of input pixel (U, V); pixel (0,0) is the top-left pixel's\n"
            "                        centre; 'sky' when the ray misses the Earth\n"
            "  --geo LAT LON HEIGHT  the input pixel where a point at HEIGHT m above the water\n"
            "                        appears, or 'not visible'\n"
            "The frame size is [camera] width x height, or --size WxH.\n"
            "exit status: 0 ok, 1 the point is not visible / sky / file error, 2 usage or\n"
            "configuration error\n");
}

static int fail(int code, const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, "ripwatch-lut: ");
    fprintf(stderr, fmt, a, b);
    fputc('\n', stderr);
    return code;
}

static int num(const char *s, double *v)
{
    char *end;
    *v = strtod(s, &end);
    return end != s && *end == '\0' && isfinite(*v);
}

static int info(const char *path)
{
    char *data;
    size_t len;
    int rc = rw_file_read_all(path, (size_t)1 << 31, &data, &len);
    if (rc != RW_OK)
        return fail(1, "%s: cannot read: %s", path, rw_strerror(rc));
    rw_lut_info in;
    char err[512];
    rc = rw_lut_peek((const uint8_t *)data, len, &in, err, sizeof err);
    free(data);
    if (rc != RW_OK)
        return fail(1, "%s: %s", path, err);
    printf("version %d; frame %dx%d, working %dx%d, raster %dx%d of %.3f m\n", in.version, in.in_w,
           in.in_h, in.w, in.h, in.gw, in.gh, in.cell_m);
    printf("camera fx %.3f fy %.3f cx %.3f cy %.3f k1 %g k2 %g p1 %g p2 %g k3 %g\n", in.in.fx,
           in.in.fy, in.in.cx, in.in.cy, in.in.k1, in.in.k2, in.in.p1, in.in.p2, in.in.k3);
    printf("pose lat %.7f lon %.7f height %.2f m yaw %.2f pitch %.2f roll %.2f\n", in.pose.lat_deg,
           in.pose.lon_deg, in.pose.height_m, in.pose.yaw_deg, in.pose.pitch_deg, in.pose.roll_deg);
    printf("q0 lat %.7f lon %.7f\n", in.q0_lat, in.q0_lon);
    return 0;
}

int main(int argc, char **argv)
{
    const char *config = NULL, *out = NULL, *size = NULL;
    double pix[2] = {0, 0}, geo[3] = {0, 0, 0};
    int want_pixel = 0, want_geo = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--info") && i + 1 < argc) {
            return info(argv[i + 1]);
        } else if (!strcmp(a, "--config") && i + 1 < argc) {
            config = argv[++i];
        } else if (!strcmp(a, "--out") && i + 1 < argc) {
            out = argv[++i];
        } else if (!strcmp(a, "--size") && i + 1 < argc) {
            size = argv[++i];
        } else if (!strcmp(a, "--set") && i + 1 < argc) {
            i++; /* rw_config_load reads it */
        } else if (!strcmp(a, "--pixel") && i + 2 < argc) {
            if (!num(argv[i + 1], &pix[0]) || !num(argv[i + 2], &pix[1]))
                return fail(2, "--pixel needs two numbers, got '%s %s'", argv[i + 1], argv[i + 2]);
            want_pixel = 1;
            i += 2;
        } else if (!strcmp(a, "--geo") && i + 3 < argc) {
            if (!num(argv[i + 1], &geo[0]) || !num(argv[i + 2], &geo[1]) ||
                !num(argv[i + 3], &geo[2]))
                return fail(2, "--geo needs LAT LON HEIGHT, got '%s %s ...'", argv[i + 1],
                            argv[i + 2]);
            want_geo = 1;
            i += 3;
        } else {
            fprintf(stderr, "ripwatch-lut: unknown or incomplete argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (!config || (!out && !want_pixel && !want_geo)) {
        usage(stderr);
        return 2;
    }
    rw_config cfg;
    char err[1024];
    if (rw_config_load(&cfg, config, argc, argv, err, sizeof err) != RW_OK) {
        fprintf(stderr, "ripwatch-lut: %s\n", err);
        return 2;
    }
    int W = cfg.cam_width, H = cfg.cam_height;
    if (size && sscanf(size, "%dx%d", &W, &H) != 2)
        return fail(2, "--size needs WxH, got '%s'%s", size, "");
    if (W < 1 || H < 1)
        return fail(2, "%s: the frame size is unknown: give [camera] width and height, or --size%s",
                    config, "");
    cfg.cam_width = W;
    cfg.cam_height = H;
    rw_intrinsics in;
    rw_pose pose;
    if (rw_config_camera(&cfg, W, H, &in, &pose, err, sizeof err) != RW_OK)
        return fail(2, "%s: %s", config, err);
    rw_camera cam;
    if (rw_camera_init(&cam, &in, &pose) != RW_OK)
        return fail(2, "%s: invalid camera or pose%s", config, "");
    int status = 0;
    if (want_pixel) {
        double lat, lon, dist;
        if (rw_pixel_to_geo(&cam, pix[0], pix[1], 0, &lat, &lon, &dist) == RW_OK) {
            printf("%.8f %.8f %.3f\n", lat, lon, dist);
        } else {
            printf("sky\n");
            status = 1;
        }
    }
    if (want_geo) {
        double u, v;
        if (rw_geo_to_pixel(&cam, geo[0], geo[1], geo[2], &u, &v) == RW_OK) {
            printf("%.3f %.3f\n", u, v);
        } else {
            printf("not visible\n");
            status = 1;
        }
    }
    if (out) {
        int w, h;
        rw_work_size(W, H, cfg.max_side, &w, &h);
        long cap = cfg.max_cells > 0 ? cfg.max_cells : 2L * w * h;
        rw_arena a;
        rw_lut l;
        rw_arena_measure(&a);
        rw_lut_layout(&l, &a, w, h, cap);
        void *mem = malloc(a.used);
        if (!mem)
            return fail(1, "out of memory%s%s", "", "");
        rw_arena_init(&a, mem, a.used);
        rw_lut_layout(&l, &a, w, h, cap);
        rw_lutbuild *b;
        rw_lutbuild_params bp = {cfg.max_range_m, cfg.cell_m, cap, 8};
        int rc = rw_lutbuild_init(&b, w, h, W, H, &bp);
        if (rc == RW_OK)
            rc = rw_lutbuild_run(b, &l, &in, &pose, err, sizeof err);
        else
            rw_errf(err, sizeof err, "%s", rw_strerror(rc));
        rw_lutbuild_free(b);
        if (rc != RW_OK) {
            free(mem);
            return fail(2, "%s: cannot build the table: %s", config, err);
        }
        size_t n = rw_lut_serialized_size(&l);
        uint8_t *buf = malloc(n);
        rc = buf ? rw_lut_serialize(&l, buf, n) : RW_ENOMEM;
        if (rc == RW_OK)
            rc = rw_file_write_atomic(out, buf, n);
        free(buf);
        if (rc != RW_OK) {
            free(mem);
            return fail(1, "%s: %s", out, rw_strerror(rc));
        }
        fprintf(stderr,
                "ripwatch-lut: %s: %dx%d working pixels (%ld see the ground) of a %dx%d "
                "frame, raster %dx%d of %.3f m, q0 %.7f %.7f, %zu bytes\n",
                out, w, h, l.n_ground, W, H, l.gw, l.gh, l.cell_m, l.q0_lat, l.q0_lon, n);
        free(mem);
    }
    return status;
}
