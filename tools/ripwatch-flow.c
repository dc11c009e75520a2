/* ripwatch-flow - dense optical flow between two images with ripwatch's
 * fixed-point methods (or OpenCV's Farneback and DIS, for comparison),
 * written as Middlebury .flo; with --truth, the end-point error.
 *
 *   ripwatch-flow [--method M] [options] FRAME1 FRAME2 --out FLOW.flo
 *
 * FRAME1(x, y) matches FRAME2(x + u, y + v). The computation is
 * src/rw_flow.c; this file reads and writes files and times the call. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_arena.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_cv_tools.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_flow.h"

static const char *prog = "ripwatch-flow";

static void usage(FILE *to)
{
    fprintf(to,
            "usage: %s [--method M] [options] FRAME1 FRAME2 --out FLOW.flo\n"
            "\n"
            "Dense optical flow from FRAME1 to FRAME2 (PNG, PGM or anything OpenCV reads; grey\n"
            "or colour, converted to grey), written as Middlebury .flo: FRAME1(x, y) matches\n"
            "FRAME2(x + u, y + v).\n"
            "\n"
            "methods (--method):\n"
            "  hs        fixed-point Horn-Schunck, coarse to fine with warping (default)\n"
            "  hor-hs    Horn-Schunck with the second-order (HOR) smoothness beta\n"
            "  lk        dense Lucas-Kanade, windowed least squares with the eigenvalue test\n"
            "  hor-lk    Lucas-Kanade's windowed data term with the HOR smoothness\n"
            "  farneback, dis-ultrafast, dis-fast, dis-medium\n"
            "            OpenCV's methods on the same frames, for comparison (single thread)\n"
            "\n"
            "options:\n"
            "  Without --config or --set the parameters are the two-frame preset: 5 pyramid\n"
            "  levels; for hs 2 warps of 10 red-black SOR iterations each (omega 1.9) with\n"
            "  the robust smoothness 0.05, alpha 20 and gradient constancy (gradient 5,\n"
            "  brightness 0.2, zeta 4); the other methods 3 warps of 80 Jacobi\n"
            "  iterations, quadratic smoothness, alpha 14; beta 8, 3x3 median, no\n"
            "  presmoothing, Lucas-Kanade window radius 2 and eigenvalue threshold 1.\n"
            "  --config FILE       take every [flow] key from an INI file instead (the\n"
            "                      configuration's defaults for the keys it does not set;\n"
            "                      docs/config.md); warm_start does not apply to a pair\n"
            "  --set flow.KEY=V    likewise from the command line (repeatable)\n"
            "  --alpha A --beta B --iterations N --levels L --warps W --median 0|1\n"
            "  --presmooth 0|1 --lk-radius R --lk-min-eig E\n"
            "                      override one parameter (after --config/--set)\n"
            "  --omega W           hs: 0 = Jacobi iterations, 1 .. 1.99 = red-black SOR\n"
            "  --robust E          hs with SOR: edge-stopping smoothness (0 = quadratic)\n"
            "  --gradient G --brightness B --zeta Z\n"
            "                      hs: data term B (brightness constancy) + G (gradient\n"
            "                      constancy, normalised by zeta, grey/px^2); G 0 = off\n"
            "  --truth GT.flo      print the mean end-point error against a Middlebury ground\n"
            "                      truth (entries with |u| or |v| > 1e9 are unknown, left out)\n"
            "  --repeat N          run N times and report the fastest (timing)\n"
            "  --plain             plain C kernels even where AVX2 is available\n"
            "  --out FLOW.flo      output (required unless --truth is given)\n"
            "\n"
            "Prints one JSON line: method, size, time in ms, and epe with --truth.\n"
            "Exit status: 0 done, 1 unreadable input or output, 2 bad usage.\n",
            prog);
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int write_flo(const char *path, const float *uv, int w, int h)
{
    size_t n = (size_t)w * h, len = 12 + n * 8;
    uint8_t *buf = malloc(len);
    if (!buf)
        return RW_ENOMEM;
    float magic = 202021.25f;
    int32_t W = w, H = h;
    memcpy(buf, &magic, 4);
    memcpy(buf + 4, &W, 4);
    memcpy(buf + 8, &H, 4);
    memcpy(buf + 12, uv, n * 8);
    int rc = rw_file_write_atomic(path, buf, len);
    free(buf);
    return rc;
}

/* Middlebury .flo; one line in err on failure. */
static int read_flo(const char *path, float **uv, int *w, int *h, char *err, size_t errlen)
{
    char *data;
    size_t len;
    int rc = rw_file_read_all(path, (size_t)1 << 31, &data, &len);
    if (rc != RW_OK) {
        snprintf(err, errlen, "%s: %s", path, rw_strerror(rc));
        return rc;
    }
    float magic;
    int32_t W, H;
    if (len < 12) {
        snprintf(err, errlen, "%s: not a .flo file (%zu bytes)", path, len);
        free(data);
        return RW_EFORMAT;
    }
    memcpy(&magic, data, 4);
    memcpy(&W, data + 4, 4);
    memcpy(&H, data + 8, 4);
    if (magic != 202021.25f || W < 1 || H < 1 || W > 100000 || H > 100000 ||
        len != 12 + (size_t)W * H * 8) {
        snprintf(err, errlen, "%s: not a Middlebury .flo file (bad header or size)", path);
        free(data);
        return RW_EFORMAT;
    }
    *uv = malloc((size_t)W * H * 8);
    if (!*uv) {
        free(data);
        return RW_ENOMEM;
    }
    memcpy(*uv, data + 12, (size_t)W * H * 8);
    free(data);
    *w = W;
    *h = H;
    return RW_OK;
}

static int cv_method(const char *m)
{
    if (!strcmp(m, "farneback"))
        return 0;
    if (!strcmp(m, "dis-ultrafast"))
        return 1;
    if (!strcmp(m, "dis-fast"))
        return 2;
    if (!strcmp(m, "dis-medium"))
        return 3;
    return -1;
}

int main(int argc, char **argv)
{
    const char *in[2] = {NULL, NULL}, *out = NULL, *truth = NULL, *cfgpath = NULL;
    const char *method = NULL;
    int repeat = 1, plain = 0, nin = 0, use_cfg = 0;
    char **sets = calloc((size_t)argc + 1, sizeof *sets);
    int nsets = 0;
    rw_flow_params p;
    /* shorthand options, applied after the configuration (if any) */
    static const char *const shortopts[] = {
        "--alpha",  "--beta",      "--iterations", "--levels",     "--warps",
        "--median", "--presmooth", "--lk-radius",  "--lk-min-eig", "--omega",
        "--robust", "--gradient",  "--brightness", "--zeta"};
    enum { NSHORT = (int)(sizeof shortopts / sizeof shortopts[0]) };
    const char *shortval[NSHORT] = {NULL};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (!strcmp(a, "--method") && has)
            method = argv[++i];
        else if (!strcmp(a, "--out") && has)
            out = argv[++i];
        else if (!strcmp(a, "--truth") && has)
            truth = argv[++i];
        else if (!strcmp(a, "--config") && has) {
            cfgpath = argv[++i];
            use_cfg = 1;
        } else if (!strcmp(a, "--set") && has) {
            sets[nsets++] = "--set";
            sets[nsets++] = argv[++i];
            use_cfg = 1;
        } else if (!strcmp(a, "--repeat") && has)
            repeat = atoi(argv[++i]);
        else if (!strcmp(a, "--plain"))
            plain = 1;
        else if (a[0] == '-' && a[1] == '-') {
            int k = -1;
            for (int s2 = 0; s2 < NSHORT; s2++)
                if (!strcmp(a, shortopts[s2]))
                    k = s2;
            if (k < 0 || !has) {
                fprintf(stderr, "%s: unknown option or missing value: %s (try --help)\n", prog, a);
                return 2;
            }
            shortval[k] = argv[++i];
        } else if (nin < 2)
            in[nin++] = a;
        else {
            fprintf(stderr, "%s: unexpected argument: %s (try --help)\n", prog, a);
            return 2;
        }
    }
    if (nin != 2 || (!out && !truth)) {
        fprintf(stderr, "%s: need FRAME1 FRAME2 and --out FLOW.flo (try --help)\n", prog);
        return 2;
    }
    if (repeat < 1)
        repeat = 1;
    char err[512];
    int cvm = -1, fm = RW_FM_HS;
    if (method) {
        cvm = cv_method(method);
        if (cvm < 0) {
            fm = rw_flow_method_from_name(method);
            if (fm < 0) {
                fprintf(stderr, "%s: unknown method '%s' (try --help)\n", prog, method);
                return 2;
            }
        }
    }
    if (use_cfg) {
        rw_config cfg;
        if (rw_config_load(&cfg, cfgpath, nsets, sets, err, sizeof err) != RW_OK) {
            fprintf(stderr, "%s: %s\n", prog, err);
            return 2;
        }
        if (method && cvm < 0)
            cfg.flow_method = fm; /* --method wins; the [flow] keys apply to it */
        rw_flow_params_from_config(&cfg, &p);
        p.warm = 0;
    } else {
        rw_flow_params_pair(&p, fm);
    }
    for (int k = 0; k < NSHORT; k++) {
        if (!shortval[k])
            continue;
        char *end;
        double v = strtod(shortval[k], &end);
        if (end == shortval[k] || *end) {
            fprintf(stderr, "%s: %s needs a number, got '%s'\n", prog, shortopts[k], shortval[k]);
            return 2;
        }
        switch (k) {
        case 0:
            p.alpha = v;
            break;
        case 1:
            p.beta = v;
            break;
        case 2:
            p.iterations = (int)v;
            break;
        case 3:
            p.levels = (int)v;
            break;
        case 4:
            p.warps = (int)v;
            break;
        case 5:
            p.median = (int)v;
            break;
        case 6:
            p.presmooth = (int)v;
            break;
        case 7:
            p.lk_radius = (int)v;
            break;
        case 8:
            p.lk_min_eig = v;
            break;
        case 9:
            p.omega = v;
            break;
        case 10:
            p.robust = v;
            break;
        case 11:
            p.gradient = v;
            break;
        case 12:
            p.brightness = v;
            break;
        default:
            p.gradient_zeta = v;
            break;
        }
    }
    if (cvm < 0 && rw_flow_params_check(&p, err, sizeof err) != RW_OK) {
        fprintf(stderr, "%s: %s\n", prog, err);
        return 2;
    }
    uint8_t *f[2];
    int w[2], h[2];
    for (int k = 0; k < 2; k++) {
        int rc = rw_cv_read_image(in[k], 1, &f[k], &w[k], &h[k]);
        if (rc != RW_OK) {
            fprintf(stderr, "%s: %s\n", prog, rw_cv_last_error());
            return 1;
        }
    }
    if (w[0] != w[1] || h[0] != h[1]) {
        fprintf(stderr, "%s: %s is %dx%d but %s is %dx%d: the frames must have the same size\n",
                prog, in[0], w[0], h[0], in[1], w[1], h[1]);
        return 1;
    }
    int W = w[0], H = h[0];
    size_t n = (size_t)W * H;
    float *gt = NULL;
    if (truth) {
        int gw, gh;
        if (read_flo(truth, &gt, &gw, &gh, err, sizeof err) != RW_OK) {
            fprintf(stderr, "%s: %s\n", prog, err);
            return 1;
        }
        if (gw != W || gh != H) {
            fprintf(stderr, "%s: %s is %dx%d but the frames are %dx%d\n", prog, truth, gw, gh, W,
                    H);
            return 1;
        }
    }
    float *uv = malloc(n * 8);
    double best = 1e30;
    if (cvm >= 0) {
        rw_cv_set_threads(0);
        for (int r = 0; r < repeat; r++) {
            double t0 = now_ms();
            int rc = cvm == 0 ? rw_cv_farneback(f[0], f[1], W, H, uv)
                              : rw_cv_dis(f[0], f[1], W, H, cvm - 1, uv);
            double t = now_ms() - t0;
            if (rc != RW_OK) {
                fprintf(stderr, "%s: %s\n", prog, rw_cv_last_error());
                return 1;
            }
            if (t < best)
                best = t;
        }
    } else {
        rw_arena a;
        rw_arena_measure(&a);
        rw_flow fl;
        rw_flow_layout(&fl, &a, W, H, p.levels, 2);
        void *mem = malloc(a.used);
        if (!mem) {
            fprintf(stderr, "%s: out of memory (%zu bytes)\n", prog, a.used);
            return 1;
        }
        rw_arena_init(&a, mem, a.used);
        rw_flow_layout(&fl, &a, W, H, p.levels, 2);
        if (plain)
            fl.simd = 0;
        p.warm = 0;
        for (int r = 0; r < repeat; r++) {
            rw_flow_reset(&fl);
            double t0 = now_ms();
            int rc = rw_flow_pair(&fl, f[0], f[1], &p);
            double t = now_ms() - t0;
            if (rc != RW_OK) {
                fprintf(stderr, "%s: %s\n", prog, rw_strerror(rc));
                return 1;
            }
            if (t < best)
                best = t;
        }
        for (size_t i = 0; i < n; i++) {
            uv[2 * i] = fl.u[i] / 1024.0f;
            uv[2 * i + 1] = fl.v[i] / 1024.0f;
        }
        free(mem);
    }
    if (out) {
        int rc = write_flo(out, uv, W, H);
        if (rc != RW_OK) {
            fprintf(stderr, "%s: %s: %s\n", prog, out, rw_strerror(rc));
            return 1;
        }
    }
    printf("{\"method\": \"%s\", \"width\": %d, \"height\": %d, \"ms\": %.3f",
           method ? method : rw_flow_method_name(p.method), W, H, best);
    if (gt) {
        double sum = 0;
        long cnt = 0;
        for (size_t i = 0; i < n; i++) {
            float gu = gt[2 * i], gv = gt[2 * i + 1];
            if (!(fabsf(gu) <= 1e9f && fabsf(gv) <= 1e9f))
                continue;
            double du = uv[2 * i] - gu, dv = uv[2 * i + 1] - gv;
            sum += sqrt(du * du + dv * dv);
            cnt++;
        }
        printf(", \"epe\": %.4f, \"known\": %ld", cnt ? sum / cnt : 0.0, cnt);
        free(gt);
    }
    printf("}\n");
    free(uv);
    free(f[0]);
    free(f[1]);
    free(sets);
    return 0;
}
