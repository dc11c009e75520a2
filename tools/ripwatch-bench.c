/* ripwatch-bench - per-stage timings of the core loop, the Horn-Schunck
 * stage side by side with OpenCV's Farneback and DIS flows on the same
 * frames in the same run (all single-threaded), and the coarse-to-fine
 * cold pair against DIS MEDIUM at their end-point errors on a known motion.
 * The whole loop on 1 and 2 threads (run.threads, the platform's pool)
 * at both sizes, alternating runs in the same process, with the ratio, and
 * the camera motion alone the same way.
 * Prints a table and writes bench.json.
 *
 * usage: ripwatch-bench [--frames N] [--out FILE.json]
 *        ripwatch-bench --kernel ITERATIONS     (for callgrind, see below)
 *        ripwatch-bench --callgrind A.out B.out [--out FILE.json]
 *
 * The frames are a textured sea drifting by (0.2, -0.3) px per frame over a
 * static beach (bottom quarter), as YUV 4:2:0 at the working size, so the
 * true flow over `step` frames is known.
 *
 * Instructions per pixel-iteration: `make bench` runs --kernel 2 and
 * --kernel 32 under `valgrind --tool=callgrind --toggle-collect=rw_hs_iterate`
 * on an x86-64-v3 build and passes both outputs to --callgrind, which adds
 * (Ir(32) - Ir(2)) / (30 w h) to bench.json (both runs are one pass of the
 * wavefront, so the coefficient rows cancel), and Ir(32) / (w h) scaled to
 * 30 iterations: figures free of timing noise.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_config.h"
#include "rw_cv_tools.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_flow.h"
#include "rw_hs.h"
#include "rw_pipeline.h"
#include "rw_pool.h"
#include "rw_simd.h"

#include "loop_frames.h"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* The loop's configuration: the defaults at a working size, with the
 * evidence from the first frame on (no fusion.min_watch_s), so that the
 * region updates below do their whole work in a short run. */
static void loop_config(rw_config *cfg, int w, int h)
{
    rw_config_defaults(cfg);
    cfg->max_side = w > h ? w : h;
    cfg->min_watch_s = 0;
}

/* One frame of the loop as `ripwatch replay` and `run` drive it: the push,
 * and every alerts.update_frames frames the region update (the evidence per
 * cell, the likelihood, the regions). */
static void loop_frame(rw_pipeline *p, const rw_frame *f)
{
    rw_pipeline_push(p, f);
    if (p->st.frames % p->cfg.alert_update_frames == 0)
        rw_pipeline_update_regions(p);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* The mean of the pair sums' median: for a stage that runs every other
 * frame, per frame. */
static double median_pairs(double *v, int n)
{
    int m = n / 2;
    for (int i = 0; i < m; i++)
        v[i] = 0.5 * (v[2 * i] + v[2 * i + 1]);
    return m > 0 ? median(v, m) : 0;
}

/* Mean end-point error against the known motion over `step` frames, away
 * from the shore line (8 px) and the image border (8 px). */
static double epe_known(const float *uv, int w, int h, int step)
{
    int shore = h * 3 / 4;
    double s = 0;
    long n = 0;
    for (int j = 8; j < h - 8; j++) {
        if (abs(j - shore) < 8)
            continue;
        double gu = j < shore ? DRIFT_U * step : 0, gv = j < shore ? DRIFT_V * step : 0;
        for (int i = 8; i < w - 8; i++) {
            double du = uv[2 * (j * w + i)] - gu, dv = uv[2 * (j * w + i) + 1] - gv;
            s += sqrt(du * du + dv * dv);
            n++;
        }
    }
    return s / n;
}

typedef struct {
    int w, h;
    double convert, mask, texture, motion, cue, flow, shore_per_update, shore_amortised, fusion,
        push, loop_fps;
    double shore_step_max; /* the longest of the update's steps (rw_shore_update_step) */
    double regions;        /* one region update (rw_pipeline_update_regions) */
    double hs, farneback, dis[3], speedup;
    double hs_def, speedup_def; /* the configuration's iterations (SOR by default) */
    int def_iterations;
    double def_omega;
    double c2f, c2f_epe, dis_epe[3], fb_epe, c2f_vs_dis;
    double c2fq, c2fq_epe, c2fq_vs_dis; /* the same with quadratic smoothness */
    int c2f_levels, c2f_warps, c2f_iterations;
} result;

static void set_c2f(rw_flow_params *p)
{
    /* the coarse-to-fine setting benchmarked on a cold pair */
    rw_flow_params_default(p);
    p->levels = 4;
    p->warps = 2;
    p->iterations = 5; /* red-black SOR: as accurate as 20 Jacobi iterations here, faster */
    p->omega = 1.9;
    p->robust = 0.01; /* edge-stopping smoothness: the sand's zero flow stays out of */
    p->alpha = 30;    /* the water, so alpha can smooth the water's noise (docs/flow.md) */
    p->median = 1;
    p->presmooth = 0;
    p->warm = 0;
}

static int bench_size(int w, int h, int nframes, result *r)
{
    rw_config cfg;
    loop_config(&cfg, w, h);
    double fps = 15;
    size_t need = rw_pipeline_need(&cfg, w, h, fps);
    void *block = malloc(need);
    rw_pipeline *p;
    if (!block || rw_pipeline_init(&p, block, need, &cfg, w, h, fps) != RW_OK) {
        fprintf(stderr, "ripwatch-bench: cannot set up %dx%d\n", w, h);
        return 1;
    }
    int step = p->cfg.step; /* step 0 (auto) without a pose: 2 */
    int nf = nframes + step + 1;
    size_t n = (size_t)w * h; /* pixels of a frame's grey plane */
    uint8_t *yuv;
    rw_frame *fr;
    if (make_frames(w, h, nf, &yuv, &fr)) {
        fprintf(stderr, "ripwatch-bench: cannot allocate %d frames of %dx%d\n", nf, w, h);
        return 1;
    }
    double *t = malloc(sizeof(double) * (size_t)nframes * (11 + RW_SHORE_STEPS));
    double *tc = t + nframes, *tm = tc + nframes, *tfl = tm + nframes, *ts = tfl + nframes;
    double *tf = ts + nframes, *th = tf + nframes, *tx = th + nframes, *tmo = tx + nframes,
           *ttx = tmo + nframes, *tcu = ttx + nframes;
    double *tss[RW_SHORE_STEPS];
    for (int j = 0; j < RW_SHORE_STEPS; j++)
        tss[j] = tcu + nframes * (size_t)(j + 1);
    /* 1. The whole push, warm: the loop rate (decode excluded). */
    for (int k = 0; k <= step; k++)
        loop_frame(p, &fr[k]);
    double t_all0 = now_ms();
    for (int k = 0; k < nframes; k++) {
        double t0 = now_ms();
        loop_frame(p, &fr[step + 1 + k]);
        t[k] = now_ms() - t0;
    }
    double t_all = now_ms() - t_all0;
    r->push = median(t, nframes);
    r->loop_fps = nframes / (t_all / 1e3);
    for (int k = 0; k < nframes; k++) { /* the region update alone, on the loop's state */
        double t0 = now_ms();
        rw_pipeline_update_regions(p);
        t[k] = now_ms() - t0;
    }
    r->regions = median(t, nframes < 9 ? nframes : 9);
    /* 2. The same work stage by stage, in the loop's order (flow = prepare
     *    the new frame + the method from t - step + confidence). */
    rw_pipeline *q;
    void *block2 = malloc(need);
    rw_pipeline_init(&q, block2, need, &cfg, w, h, fps);
    for (int k = 0; k < nf; k++) {
        double t0 = now_ms();
        rw_convert_frame(&q->conv, &fr[k]);
        double t1 = now_ms();
        rw_mask_update(&q->mask, q->conv.hue2, q->conv.sat, q->conv.val, &q->mask_p);
        double t2t = now_ms();
        const uint8_t *grey = q->conv.gray;
        if (q->cfg.texture_px > 0) {
            rw_texture_frame(&q->tex, grey);
            grey = q->tex.out;
        }
        double t2 = now_ms();
        rw_flow_prepare(&q->flow, k % q->ring_len, grey, q->flow_p.levels, q->flow_p.presmooth);
        double t2m = now_ms();
        if (k >= 1 && q->cfg.motion_compensate)
            rw_motion_estimate(&q->motion, q->flow.S[((k - 1) % q->ring_len) * q->flow.nlev],
                               q->flow.S[(k % q->ring_len) * q->flow.nlev], q->mask.sea,
                               &q->motion_p);
        double t2n = now_ms();
        if (q->cfg.water_cue != RW_CUE_COLOUR) { /* the pipeline's schedule: a split per interval */
            if (k % 2 == 0)
                rw_activity_update(&q->act, q->conv.gray, 0.3, 0.2);
            if (k % q->cfg.shore_interval == 0)
                rw_activity_classify(&q->act);
        }
        double t2c = now_ms();
        if (k >= step)
            rw_flow_compute(&q->flow, (k - step) % q->ring_len, k % q->ring_len, &q->flow_p);
        double t3 = now_ms();
        double tstep[RW_SHORE_STEPS], tq = t3;
        for (int j = 0; j < RW_SHORE_STEPS; j++) {
            rw_shore_update_step(&q->shore, q->mask.sea, &q->shore_p, j);
            double tj = now_ms();
            tstep[j] = tj - tq;
            tq = tj;
        }
        double t4 = now_ms();
        rw_fusion_add(&q->fusion, q->flow.u, q->flow.v, q->shore.off_x, q->shore.off_y,
                      q->mask.valid);
        double t5 = now_ms();
        int i = k - (step + 1);
        if (i >= 0) {
            tc[i] = t1 - t0;
            tm[i] = t2t - t1;
            ttx[i] = t2 - t2t;
            tcu[i] = t2c - t2n;
            tfl[i] = (t3 - t2) - (t2c - t2m);
            tmo[i] = t2n - t2m;
            ts[i] = t4 - t3;
            for (int j = 0; j < RW_SHORE_STEPS; j++)
                tss[j][i] = tstep[j];
            tf[i] = t5 - t4;
        }
    }
    r->convert = median(tc, nframes);
    r->mask = median(tm, nframes);
    r->flow = median(tfl, nframes);
    r->motion = median(tmo, nframes);
    r->texture = median(ttx, nframes);
    r->cue = median_pairs(tcu, nframes); /* it runs every other frame */
    r->shore_per_update = median(ts, nframes);
    r->shore_amortised = r->shore_per_update / cfg.shore_interval;
    r->shore_step_max = 0;
    for (int j = 0; j < RW_SHORE_STEPS; j++) {
        double m = median(tss[j], nframes);
        r->shore_step_max = m > r->shore_step_max ? m : r->shore_step_max;
    }
    r->fusion = median(tf, nframes);
    /* 3. Horn-Schunck (30 iterations, warm, derivatives included: both
     *    frames smoothed, coefficients, iterations, flow out), then OpenCV
     *    on the same pairs. */
    rw_arena a;
    rw_arena_measure(&a);
    rw_hs hs;
    rw_hs_layout(&hs, &a, w, h);
    void *hmem = malloc(a.used);
    rw_arena_init(&a, hmem, a.used);
    rw_hs_layout(&hs, &a, w, h);
    rw_hs_reset(&hs);
    /* the figure: 30 Jacobi iterations; then the configuration's */
    rw_hs_params hp = {cfg.alpha, 30, cfg.presmooth, 0};
    rw_hs_params hd = {cfg.alpha, cfg.iterations, cfg.presmooth, cfg.omega};
    r->def_iterations = cfg.iterations;
    r->def_omega = cfg.omega;
    uint8_t *grey = malloc(n * (size_t)nf);
    for (int k = 0; k < nf; k++)
        memcpy(grey + n * (size_t)k, fr[k].plane[0], n);
    float *flow = malloc(sizeof(float) * 2 * n);
    for (int pass = 0; pass < 2; pass++) {
        rw_hs_reset(&hs);
        for (int k = 0; k < nframes; k++) {
            const uint8_t *a0 = grey + n * (size_t)(k + 1), *a1 = grey + n * (size_t)(k + 1 + step);
            double t0 = now_ms();
            rw_hs_flow(&hs, a0, a1, pass ? &hd : &hp);
            th[k] = now_ms() - t0;
        }
        *(pass ? &r->hs_def : &r->hs) = median(th, nframes);
    }
    for (int k = 0; k < nframes; k++) {
        const uint8_t *a0 = grey + n * (size_t)(k + 1), *a1 = grey + n * (size_t)(k + 1 + step);
        double t0 = now_ms();
        rw_cv_farneback(a0, a1, w, h, flow);
        tx[k] = now_ms() - t0;
    }
    r->farneback = median(tx, nframes);
    r->fb_epe = epe_known(flow, w, h, step);
    for (int d = 0; d < 3; d++) {
        for (int k = 0; k < nframes; k++) {
            const uint8_t *a0 = grey + n * (size_t)(k + 1), *a1 = grey + n * (size_t)(k + 1 + step);
            double t0 = now_ms();
            rw_cv_dis(a0, a1, w, h, d, flow);
            tx[k] = now_ms() - t0;
        }
        r->dis[d] = median(tx, nframes);
        r->dis_epe[d] = epe_known(flow, w, h, step);
    }
    r->speedup = r->farneback / r->hs;
    r->speedup_def = r->farneback / r->hs_def;
    /* 4. Coarse to fine on a cold pair against DIS MEDIUM. */
    rw_flow_params cp;
    set_c2f(&cp);
    r->c2f_levels = cp.levels;
    r->c2f_warps = cp.warps;
    r->c2f_iterations = cp.iterations;
    rw_arena_measure(&a);
    rw_flow fl;
    rw_flow_layout(&fl, &a, w, h, cp.levels, 2);
    void *fmem = malloc(a.used);
    rw_arena_init(&a, fmem, a.used);
    rw_flow_layout(&fl, &a, w, h, cp.levels, 2);
    for (int q = 0; q < 2; q++) {
        if (q) { /* the quadratic smoothness: faster, but the sand's zero flow leaks into
                    the water and a smaller alpha leaves more noise */
            cp.robust = 0;
            cp.alpha = 14;
        }
        for (int k = 0; k < nframes; k++) {
            const uint8_t *a0 = grey + n * (size_t)(k + 1), *a1 = grey + n * (size_t)(k + 1 + step);
            rw_flow_reset(&fl);
            double t0 = now_ms();
            rw_flow_pair(&fl, a0, a1, &cp);
            tx[k] = now_ms() - t0;
        }
        for (size_t i = 0; i < n; i++) {
            flow[2 * i] = fl.u[i] / 1024.0f;
            flow[2 * i + 1] = fl.v[i] / 1024.0f;
        }
        *(q ? &r->c2fq : &r->c2f) = median(tx, nframes);
        *(q ? &r->c2fq_epe : &r->c2f_epe) = epe_known(flow, w, h, step);
    }
    r->c2f_vs_dis = r->dis[2] / r->c2f;
    r->c2fq_vs_dis = r->dis[2] / r->c2fq;
    r->w = w;
    r->h = h;
    free(t);
    free(flow);
    free(grey);
    free(hmem);
    free(fmem);
    free(yuv);
    free(fr);
    free(block);
    free(block2);
    return 0;
}

/* The whole loop's frames per second on 1 and on 2 threads at w x h:
 * `rounds` runs of nframes each, alternating 1 and 2 threads, the median
 * of each (the machine's other load falls on both alike). */
static int bench_threads(int w, int h, int nframes, int rounds, double *fps1, double *fps2,
                         double *motion_ms)
{
    rw_config cfg;
    loop_config(&cfg, w, h);
    double fps = 15;
    rw_pool *pool;
    char err[256];
    if (rw_pool_start(&pool, 2, err, sizeof err) != RW_OK) {
        fprintf(stderr, "ripwatch-bench: %s\n", err);
        return 1;
    }
    rw_pipeline *p[2];
    void *block[2];
    for (int t = 0; t < 2; t++) {
        cfg.threads = t + 1;
        size_t need = rw_pipeline_need(&cfg, w, h, fps);
        block[t] = malloc(need);
        if (!block[t] || rw_pipeline_init(&p[t], block[t], need, &cfg, w, h, fps) != RW_OK) {
            fprintf(stderr, "ripwatch-bench: cannot set up %dx%d on %d threads\n", w, h, t + 1);
            return 1;
        }
        rw_runner r;
        rw_pool_runner(t ? pool : NULL, &r);
        rw_pipeline_set_runner(p[t], &r);
    }
    int nf = nframes + 3;
    uint8_t *yuv;
    rw_frame *fr;
    double *ts = malloc(sizeof(double) * 2 * (size_t)rounds);
    if (make_frames(w, h, nf, &yuv, &fr) || !ts) {
        fprintf(stderr, "ripwatch-bench: cannot allocate %d frames of %dx%d\n", nf, w, h);
        return 1;
    }
    for (int t = 0; t < 2; t++) /* the first frames: the ring fills, the flow starts */
        for (int k = 0; k < 3; k++)
            loop_frame(p[t], &fr[k]);
    for (int r = 0; r < rounds; r++)
        for (int t = 0; t < 2; t++) {
            double t0 = now_ms();
            for (int k = 0; k < nframes; k++)
                loop_frame(p[t], &fr[3 + k]);
            ts[t * rounds + r] = nframes / ((now_ms() - t0) / 1e3);
        }
    *fps1 = median(ts, rounds);
    *fps2 = median(ts + rounds, rounds);
    /* the camera motion alone (its pyramid, still blocks, shifted frames
     * and block sums are banded): 20 estimates on the loop's last pair of
     * frames with the land the loop used (as track_camera takes them),
     * alternating 1 and 2 threads */
    for (int r = 0; r < rounds; r++)
        for (int t = 0; t < 2; t++) {
            rw_pipeline *q = p[t];
            long last = q->st.frames - 1;
            const uint16_t *a = q->flow.S[((last - 1) % q->ring_len) * q->flow.nlev];
            const uint16_t *b = q->flow.S[(last % q->ring_len) * q->flow.nlev];
            const uint8_t *land = q->st.cue_motion ? q->cue_sea : q->mask.sea;
            double t0 = now_ms();
            for (int k = 0; k < 20; k++)
                rw_motion_estimate(&q->motion, a, b, land, &q->motion_p);
            ts[t * rounds + r] = (now_ms() - t0) / 20;
        }
    motion_ms[0] = median(ts, rounds);
    motion_ms[1] = median(ts + rounds, rounds);
    rw_pool_stop(pool);
    free(ts);
    free(fr);
    free(yuv);
    free(block[0]);
    free(block[1]);
    return 0;
}

/* --loop N: only the whole push at 480x270 for N frames (for perf or
 * callgrind on the loop itself). */
static int loop_only(int nframes)
{
    int w = 480, h = 270;
    rw_config cfg;
    loop_config(&cfg, w, h);
    size_t need = rw_pipeline_need(&cfg, w, h, 15);
    void *block = malloc(need);
    rw_pipeline *p;
    if (nframes < 1 || !block || rw_pipeline_init(&p, block, need, &cfg, w, h, 15) != RW_OK) {
        fprintf(stderr, "ripwatch-bench: cannot set up the loop\n");
        return 1;
    }
    uint8_t *yuv;
    rw_frame *fr;
    if (make_frames(w, h, nframes, &yuv, &fr))
        return 1;
    double t0 = now_ms();
    for (int k = 0; k < nframes; k++)
        loop_frame(p, &fr[k]);
    double t = now_ms() - t0;
    printf("loop: %d frames in %.1f ms, %.1f frames/s\n", nframes, t, nframes / (t / 1e3));
    free(fr);
    free(yuv);
    free(block);
    return 0;
}

/* --kernel N: only the Horn-Schunck iterations at 480x270 (for callgrind). */
static int kernel_only(int iterations)
{
    int w = 480, h = 270;
    size_t n = (size_t)w * h, nc = (size_t)((w + 1) / 2) * ((h + 1) / 2);
    uint8_t *y0 = malloc(n + 2 * nc), *y1 = malloc(n + 2 * nc);
    make_frame(y0, y0 + n, y0 + n + nc, w, h, 0);
    make_frame(y1, y1 + n, y1 + n + nc, w, h, 2);
    rw_arena a;
    rw_arena_measure(&a);
    rw_hs hs;
    rw_hs_layout(&hs, &a, w, h);
    void *mem = malloc(a.used);
    rw_arena_init(&a, mem, a.used);
    rw_hs_layout(&hs, &a, w, h);
    rw_hs_reset(&hs);
    rw_hs_smooth(y0, hs.s0, hs.tmp, w, h, 1, hs.sol.simd);
    rw_hs_smooth(y1, hs.s1, hs.tmp, w, h, 1, hs.sol.simd);
    rw_hs_level lv = {.s0 = hs.s0, .s1 = hs.s1, .alpha = 6};
    if (rw_hs_set_level(&hs.sol, &lv) != RW_OK)
        return 1;
    rw_hs_iterate(&hs.sol, iterations);
    printf("kernel: %d iterations at %dx%d (%s)\n", iterations, w, h,
           hs.sol.simd ? rw_simd_name() : "plain C");
    free(mem);
    free(y0);
    free(y1);
    return 0;
}

/* Ir of a callgrind output (its "totals:" or "summary:" line). */
static double callgrind_ir(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    char line[512];
    double v = -1;
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "totals:", 7) || !strncmp(line, "summary:", 8))
            v = atof(strchr(line, ':') + 1);
    fclose(f);
    return v;
}

int main(int argc, char **argv)
{
    int frames = 40;
    const char *out = "bench.json", *cg[2] = {NULL, NULL};
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--frames") && i + 1 < argc)
            frames = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else if (!strcmp(argv[i], "--kernel") && i + 1 < argc)
            return kernel_only(atoi(argv[++i]));
        else if (!strcmp(argv[i], "--loop") && i + 1 < argc)
            return loop_only(atoi(argv[++i]));
        else if (!strcmp(argv[i], "--callgrind") && i + 2 < argc) {
            cg[0] = argv[++i];
            cg[1] = argv[++i];
        } else {
            printf(
                "usage: ripwatch-bench [--frames N] [--out FILE.json]\n"
                "       ripwatch-bench --kernel ITERATIONS | --loop FRAMES\n"
                "       ripwatch-bench --callgrind A.out B.out [--out FILE.json]\n"
                "Per-stage ms per frame (median) at 480x270 and 960x540 in the loop's order and\n"
                "their shares; Horn-Schunck (30 iterations, warm start, derivatives included)\n"
                "against OpenCV Farneback and DIS on the same frames in the same run, single-\n"
                "threaded; coarse-to-fine on a cold pair against DIS MEDIUM with both end-point\n"
                "errors on the frames' known motion. --kernel runs only the iterations (for\n"
                "callgrind), --loop only the whole push at 480x270 for N frames (for perf);\n"
                "--callgrind adds the instructions per pixel-iteration of two --kernel runs\n"
                "(2 and 32 iterations) to the JSON file.\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    if (cg[0]) {
        double a = callgrind_ir(cg[0]), b = callgrind_ir(cg[1]);
        if (a < 0 || b < 0) {
            fprintf(stderr, "ripwatch-bench: cannot read callgrind totals from %s / %s\n", cg[0],
                    cg[1]);
            return 1;
        }
        double per = (b - a) / (30.0 * 480 * 270);
        double coef = (a - 2 * per * 480 * 270) / (480.0 * 270); /* coefficient rows per px */
        printf("instructions per pixel-iteration (callgrind, x86-64-v3 build): %.2f; coefficient "
               "rows %.1f per pixel; 30 iterations with them: %.1f per pixel\n",
               per, coef, coef + 30 * per);
        char *data = NULL;
        size_t len = 0;
        if (rw_file_read_all(out, 1 << 20, &data, &len) != RW_OK || len < 2) {
            fprintf(stderr, "ripwatch-bench: %s: run the benchmark first\n", out);
            return 1;
        }
        char *end = strrchr(data, '}');
        if (!end) {
            fprintf(stderr, "ripwatch-bench: %s: not a JSON object\n", out);
            return 1;
        }
        *end = '\0';
        char *buf = malloc(len + 128);
        int m = snprintf(buf, len + 128,
                         "%s, \"hs_instructions_per_pixel_iteration\": %.3f, "
                         "\"hs_coef_instructions_per_pixel\": %.2f}\n",
                         data, per, coef);
        int rc = rw_file_write_atomic(out, buf, (size_t)m);
        free(buf);
        free(data);
        return rc == RW_OK ? 0 : 1;
    }
    if (frames < 3)
        frames = 3;
    rw_cv_set_threads(0); /* OpenCV single-threaded, as ripwatch */
    result r[2];
    int sizes[2][2] = {{480, 270}, {960, 540}};
    printf("stage (ms/frame, median of %d)     480x270    960x540\n", frames);
    for (int s = 0; s < 2; s++)
        if (bench_size(sizes[s][0], sizes[s][1], frames, &r[s]))
            return 1;
#define ROW(name, field) printf("%-34s %8.3f   %8.3f\n", name, r[0].field, r[1].field)
    printf("in the loop's order:\n");
    ROW("  convert (YUV -> grey + HSV)", convert);
    ROW("  masks (water, foam, sea)", mask);
    ROW("  texture frame", texture);
    ROW("  camera motion (global shift)", motion);
    ROW("  water without colour (activity)", cue);
    char flowlabel[64];
    snprintf(flowlabel, sizeof flowlabel, "  flow (prepare, HS %d %s it, conf.)",
             r[0].def_iterations, r[0].def_omega > 0 ? "SOR" : "Jacobi");
    ROW(flowlabel, flow);
    ROW("  shoreline (per update)", shore_per_update);
    ROW("  shoreline (amortised)", shore_amortised);
    ROW("  shoreline (longest of its steps, one a frame)", shore_step_max);
    ROW("  fusion", fusion);
    ROW("  region update (every 15 frames)", regions);
    ROW("whole push (decode excluded)", push);
    printf("%-34s %8.1f   %8.1f\n", "loop frames per second", r[0].loop_fps, r[1].loop_fps);
    double tf[2][2], tm[2][2]; /* [size][threads - 1] */
    for (int s = 0; s < 2; s++)
        if (bench_threads(sizes[s][0], sizes[s][1], frames, 7, &tf[s][0], &tf[s][1], tm[s]))
            return 1;
    printf("threads (whole loop, frames/s, median of 7 alternating runs of %d frames):\n", frames);
    printf("%-34s %8.1f   %8.1f\n", "  1 thread", tf[0][0], tf[1][0]);
    printf("%-34s %8.1f   %8.1f\n", "  2 threads", tf[0][1], tf[1][1]);
    printf("%-34s %8.2fx  %8.2fx\n", "  speed-up with 2 threads", tf[0][1] / tf[0][0],
           tf[1][1] / tf[1][0]);
    printf("%-34s %8.3f   %8.3f\n", "  camera motion alone, 1 thread, ms", tm[0][0], tm[1][0]);
    printf("%-34s %8.3f   %8.3f\n", "  ... 2 threads, ms", tm[0][1], tm[1][1]);
    printf("%-34s %8.2fx  %8.2fx\n", "  ... speed-up", tm[0][0] / tm[0][1], tm[1][0] / tm[1][1]);
    for (int s = 0; s < 2; s++) {
        double tot = r[s].convert + r[s].mask + r[s].texture + r[s].motion + r[s].cue + r[s].flow +
                     r[s].shore_amortised + r[s].fusion;
        printf(
            "share at %dx%d: convert %.0f%%, masks %.0f%%, texture %.0f%%, camera motion %.0f%%, "
            "water cue %.0f%%, flow %.0f%%, shoreline %.0f%%, fusion %.0f%%\n",
            r[s].w, r[s].h, 100 * r[s].convert / tot, 100 * r[s].mask / tot,
            100 * r[s].texture / tot, 100 * r[s].motion / tot, 100 * r[s].cue / tot,
            100 * r[s].flow / tot, 100 * r[s].shore_amortised / tot, 100 * r[s].fusion / tot);
    }
    printf("side by side (same frames, one thread):\n");
    ROW("  Horn-Schunck 30 Jacobi it, warm", hs);
    snprintf(flowlabel, sizeof flowlabel, "  Horn-Schunck %d %s it (default)", r[0].def_iterations,
             r[0].def_omega > 0 ? "SOR" : "Jacobi");
    ROW(flowlabel, hs_def);
    ROW("  OpenCV Farneback", farneback);
    ROW("  OpenCV DIS ULTRAFAST", dis[0]);
    ROW("  OpenCV DIS FAST", dis[1]);
    ROW("  OpenCV DIS MEDIUM", dis[2]);
    printf("%-34s %8.2fx  %8.2fx\n", "Horn-Schunck speed vs Farneback", r[0].speedup, r[1].speedup);
    printf("%-34s %8.2fx  %8.2fx\n", "  the default's vs Farneback", r[0].speedup_def,
           r[1].speedup_def);
    printf("cold pair, coarse to fine (%d levels, %d warps, %d SOR it) vs DIS MEDIUM:\n",
           r[0].c2f_levels, r[0].c2f_warps, r[0].c2f_iterations);
    ROW("  robust (eps 0.01, alpha 30) ms", c2f);
    ROW("  its end-point error, px", c2f_epe);
    ROW("  quadratic (alpha 14) ms", c2fq);
    ROW("  its end-point error, px", c2fq_epe);
    ROW("  DIS MEDIUM end-point error, px", dis_epe[2]);
    ROW("  Farneback end-point error, px", fb_epe);
    printf("%-34s %8.2fx  %8.2fx\n", "robust speed vs DIS MEDIUM", r[0].c2f_vs_dis,
           r[1].c2f_vs_dis);
    printf("%-34s %8.2fx  %8.2fx\n", "quadratic speed vs DIS MEDIUM", r[0].c2fq_vs_dis,
           r[1].c2fq_vs_dis);
    char json[4096];
    int n = 0;
    n += snprintf(json + n, sizeof json - (size_t)n, "{\"frames\": %d", frames);
    for (int s = 0; s < 2; s++) {
        int k = s ? 960 : 480;
        n += snprintf(
            json + n, sizeof json - (size_t)n,
            ", \"hs_ms_%d\": %.4f, \"farneback_ms_%d\": %.4f, \"speedup_vs_farneback_%d\": %.3f, "
            "\"dis_ultrafast_ms_%d\": %.4f, \"dis_fast_ms_%d\": %.4f, \"dis_medium_ms_%d\": %.4f, "
            "\"loop_fps_%d\": %.1f, \"push_ms_%d\": %.4f, \"convert_ms_%d\": %.4f, "
            "\"mask_ms_%d\": %.4f, \"texture_ms_%d\": %.4f, \"motion_ms_%d\": %.4f, \"cue_ms_%d\": "
            "%.4f, \"flow_stage_ms_%d\": %.4f, \"shore_ms_%d\": %.4f, \"shore_step_max_ms_%d\": "
            "%.4f, \"regions_ms_%d\": %.4f, "
            "\"fusion_ms_%d\": %.4f, \"c2f_ms_%d\": %.4f, \"c2f_epe_%d\": %.4f, "
            "\"dis_medium_epe_%d\": %.4f, \"farneback_epe_%d\": %.4f, "
            "\"c2f_speedup_vs_dis_medium_%d\": %.3f, \"hs_default_ms_%d\": %.4f, "
            "\"speedup_default_vs_farneback_%d\": %.3f, \"c2f_quadratic_ms_%d\": %.4f, "
            "\"c2f_quadratic_epe_%d\": %.4f",
            k, r[s].hs, k, r[s].farneback, k, r[s].speedup, k, r[s].dis[0], k, r[s].dis[1], k,
            r[s].dis[2], k, r[s].loop_fps, k, r[s].push, k, r[s].convert, k, r[s].mask, k,
            r[s].texture, k, r[s].motion, k, r[s].cue, k, r[s].flow, k, r[s].shore_per_update, k,
            r[s].shore_step_max, k, r[s].regions, k, r[s].fusion, k, r[s].c2f, k, r[s].c2f_epe, k,
            r[s].dis_epe[2], k, r[s].fb_epe, k, r[s].c2f_vs_dis, k, r[s].hs_def, k,
            r[s].speedup_def, k, r[s].c2fq, k, r[s].c2fq_epe);
    }
    for (int s = 0; s < 2; s++) {
        int k = s ? 960 : 480;
        n += snprintf(json + n, sizeof json - (size_t)n,
                      ", \"loop_fps_1thread_%d\": %.1f, \"loop_fps_2threads_%d\": %.1f, "
                      "\"thread_speedup_2_%d\": %.3f, \"motion_ms_1thread_%d\": %.4f, "
                      "\"motion_ms_2threads_%d\": %.4f",
                      k, tf[s][0], k, tf[s][1], k, tf[s][1] / tf[s][0], k, tm[s][0], k, tm[s][1]);
    }
    n += snprintf(json + n, sizeof json - (size_t)n, "}\n");
    int rc = rw_file_write_atomic(out, json, (size_t)n);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-bench: %s: %s\n", out, rw_strerror(rc));
        return 1;
    }
    printf("figures written to %s\n", out);
    return 0;
}
