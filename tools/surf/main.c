/* main.c - ripwatch-surf: command line, set-up, the frame loop.
 *
 * A second, independent renderer of drone clips of rip currents (docs/surf.md):
 * bathymetry with a barred profile and rip channels, depth-limited breaking,
 * stream-function currents, advected foam and turbidity, advected surface
 * texture, sun glint, a pinhole camera and a drone-like sensor and encoder.
 * It shares no code with the product or with ripwatch-synth. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "camera.h"
#include "common.h"
#include "fields.h"
#include "meta.h"
#include "out.h"
#include "render.h"
#include "scene.h"
#include "world.h"

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: ripwatch-surf --scene NAME --seed N --out DIR [options]\n"
        "\n"
        "An independent, physically motivated renderer of drone clips of rip currents, the\n"
        "tests' oracle (docs/surf.md). It writes\n"
        "  DIR/video.y4m        YUV4MPEG2 4:2:0 (C420jpeg: each chroma sample the mean of a 2x2\n"
        "                       block), BT.601 studio range; every frame through an 8x8 DCT\n"
        "                       quantiser like a drone's encoder (or standard output: --video -)\n"
        "  DIR/truth_rip.pgm    255 = water where a rip's offshore current (along the shore\n"
        "                       normal) is >= max(0.15 m/s, 35 %% of its peak): neck and head\n"
        "  DIR/truth_water.pgm  255 = the sea (foam included), 0 = beach\n"
        "  DIR/truth_current.pfm  per pixel, 3 floats (PFM): the offshore and alongshore\n"
        "                       current, m/s (every rip at full development and the\n"
        "                       alongshore current), and its ground area, m^2; 0 off the sea\n"
        "  DIR/truth_ground.pfm   per pixel, 3 floats: the ground point its centre sees (x\n"
        "                       alongshore, y offshore from the still-water shoreline, m) and 1;\n"
        "                       0 0 0 where its ray misses the ground\n"
        "  DIR/pose.ini         ripwatch configuration: [camera] width, height, hfov_deg; [pose]\n"
        "                       lat_deg, lon_deg, height_m, yaw_deg, pitch_deg, roll_deg,\n"
        "                       takeoff_height_m = 0\n"
        "  DIR/scene.json       every parameter: camera, ENU mapping of the ground frame, waves,\n"
        "                       currents, per rip its speed, width, onset, positions (m, lat/lon,\n"
        "                       pixels), truth centroid and mean offshore speed, the camera\n"
        "                       offsets of every frame, the truth's definitions\n"
        "The masks, pose.ini and scene.json are written before the first frame. Truth is in\n"
        "frame 0's pixels. Same arguments give the same bytes.\n"
        "\n"
        "%s"
        "\n"
        "options:\n"
        "  --scene NAME     scene (required)\n"
        "  --seed N         0..2^64-1 (default 1)\n"
        "  --out DIR        output directory, created if missing (required)\n"
        "  --video PATH     where the video goes: a file, '-' for standard output, or 'none'\n"
        "                   (default DIR/video.y4m)\n"
        "  --frames N       1..100000 (default: the scene's length, 30 s; onset 35 s)\n"
        "  --width W        even, 64..7680 (default 960)\n"
        "  --height H       even, 64..4320 (default 540)\n"
        "  --fps F          1..240, e.g. 30, 29.97 or 30000/1001 (default 30)\n"
        "  --altitude M     camera height above the sea, 20..500 m (default: the scene's)\n"
        "  --pitch DEG      optical axis above the horizon, -90..-10 (default: the scene's)\n"
        "  --rip-scale F    every rip's current times F, 0..3 (default 1); 0 keeps the\n"
        "                   channels cut through the bar but no rip flows (a control: the\n"
        "                   truth then has no rip pixel)\n"
        "  --help           this text\n"
        "\n"
        "Example: ripwatch-surf --scene straight --seed 1 --out c --video - |\n"
        "         ripwatch replay - --config c/pose.ini --out o\n"
        "Exit: 0 done, 1 write error, 2 bad arguments.\n",
        sf_scene_help());
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *e;
    errno = 0;
    long v = strtol(s, &e, 10);
    if (errno || e == s || *e || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *e;
    errno = 0;
    double v = strtod(s, &e);
    if (errno || e == s || *e || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

static int parse_fps(const char *s, int *num, int *den)
{
    const char *slash = strchr(s, '/');
    if (slash) {
        char a[32];
        size_t n = (size_t)(slash - s);
        if (n == 0 || n >= sizeof a)
            return -1;
        memcpy(a, s, n);
        a[n] = 0;
        long p, q;
        if (parse_long(a, 1, 1000000, &p) || parse_long(slash + 1, 1, 1000000, &q))
            return -1;
        if ((double)p / q < 1.0 || (double)p / q > 240.0)
            return -1;
        *num = (int)p;
        *den = (int)q;
        return 0;
    }
    double v;
    if (parse_double(s, 1.0, 240.0, &v))
        return -1;
    if (fabs(v - 29.97) < 1e-9 || fabs(v - 59.94) < 1e-9 || fabs(v - 23.976) < 1e-9) {
        *num = (int)lround(v * 1001.0 / 1000.0) * 1000;
        *den = 1001;
        return 0;
    }
    for (int d = 1; d <= 1000; d *= 10) {
        double p = v * d;
        if (fabs(p - floor(p + 0.5)) < 1e-9) {
            *num = (int)lround(p);
            *den = d;
            return 0;
        }
    }
    return -1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static char *join(const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    char *p = sf_alloc(a + b + 2);
    memcpy(p, dir, a);
    p[a] = '/';
    memcpy(p + a + 1, name, b + 1);
    return p;
}

static void bad_arg(const char *fmt, const char *a)
{
    fprintf(stderr, "ripwatch-surf: ");
    fprintf(stderr, fmt, a);
    fprintf(stderr, " (ripwatch-surf --help)\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *scene = NULL, *outdir = NULL, *video = NULL;
    uint64_t seed = 1;
    long frames = -1, width = -1, height = -1;
    int fps_num = 0, fps_den = 0;
    double alt = -1, pitch = 1, rip_scale = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (a[0] != '-' || a[1] != '-')
            bad_arg("unexpected argument '%s'", a);
        if (i + 1 >= argc)
            bad_arg("%s needs a value", a);
        const char *v = argv[++i];
        if (!strcmp(a, "--scene"))
            scene = v;
        else if (!strcmp(a, "--seed")) {
            char *e;
            errno = 0;
            unsigned long long s = strtoull(v, &e, 10);
            if (errno || e == v || *e || v[0] == '-')
                bad_arg("--seed '%s' is not a number in 0..2^64-1", v);
            seed = s;
        } else if (!strcmp(a, "--out"))
            outdir = v;
        else if (!strcmp(a, "--video"))
            video = v;
        else if (!strcmp(a, "--frames")) {
            if (parse_long(v, 1, 100000, &frames))
                bad_arg("--frames '%s' is not in 1..100000", v);
        } else if (!strcmp(a, "--width")) {
            if (parse_long(v, 64, 7680, &width) || (width & 1))
                bad_arg("--width '%s' is not an even number in 64..7680", v);
        } else if (!strcmp(a, "--height")) {
            if (parse_long(v, 64, 4320, &height) || (height & 1))
                bad_arg("--height '%s' is not an even number in 64..4320", v);
        } else if (!strcmp(a, "--fps")) {
            if (parse_fps(v, &fps_num, &fps_den))
                bad_arg("--fps '%s' is not a rate in 1..240 (e.g. 30, 29.97, 30000/1001)", v);
        } else if (!strcmp(a, "--altitude")) {
            if (parse_double(v, 20.0, 500.0, &alt))
                bad_arg("--altitude '%s' is not in 20..500 m", v);
        } else if (!strcmp(a, "--rip-scale")) {
            if (parse_double(v, 0.0, 3.0, &rip_scale))
                bad_arg("--rip-scale '%s' is not in 0..3", v);
        } else if (!strcmp(a, "--pitch")) {
            if (parse_double(v, -90.0, -10.0, &pitch))
                bad_arg("--pitch '%s' is not in -90..-10 degrees", v);
        } else
            bad_arg("unknown option '%s'", a);
    }
    if (!scene)
        bad_arg("%s", "--scene NAME is required");
    if (!outdir)
        bad_arg("%s", "--out DIR is required");
    sf_scene s;
    if (sf_scene_make(scene, seed, &s) != 0)
        bad_arg("unknown scene '%s' (straight two oblique weak onset nadir glint overcast calm "
                "longshore)",
                scene);
    if (frames > 0)
        s.frames = (int)frames;
    if (width > 0)
        s.width = (int)width;
    if (height > 0)
        s.height = (int)height;
    if (fps_num > 0) {
        double dur = (double)s.frames * s.fps_den / s.fps_num;
        s.fps_num = fps_num;
        s.fps_den = fps_den;
        if (frames <= 0)
            s.frames = (int)lround(dur * fps_num / fps_den);
        if (s.frames < 1)
            s.frames = 1;
    }
    if (alt > 0)
        s.alt = alt;
    if (pitch <= 0)
        s.pitch_deg = pitch;
    for (int r = 0; r < s.nrips; r++)
        s.rip[r].vmax *= rip_scale;

    double t0 = now_s();
    if (mkdir(outdir, 0777) != 0 && errno != EEXIST)
        sf_die(1, "cannot create the output directory %s: %s", outdir, strerror(errno));
    signal(SIGPIPE, SIG_IGN);

    /* camera: place it so the anchor pixel sees the anchor ground point */
    sf_cam cam;
    sf_cam_init(&cam, s.width, s.height, s.hfov_deg, s.alt, s.yaw_rel_deg, s.pitch_deg, s.roll_deg,
                0.0, 0.0);
    double gx, gy;
    if (!sf_cam_ground(&cam, s.anchor_u * (s.width - 1), s.anchor_v * (s.height - 1), &gx, &gy,
                       NULL))
        sf_die(2, "scene %s: at pitch %.1f the camera sees no ground at its anchor pixel", s.name,
               s.pitch_deg);
    s.aim_x = s.anchor_x - gx;
    s.aim_y = s.anchor_y - gy;
    sf_cam_init(&cam, s.width, s.height, s.hfov_deg, s.alt, s.yaw_rel_deg, s.pitch_deg, s.roll_deg,
                s.aim_x, s.aim_y);

    sf_world w;
    sf_world_init(&w, &s);
    double *jx = sf_alloc(sizeof(double) * s.frames), *jy = sf_alloc(sizeof(double) * s.frames);
    sf_render_offsets(&s, s.frames, jx, jy);
    double margin = 4.0;
    for (int k = 0; k < s.frames; k++) {
        double m = fmax(fabs(jx[k]), fabs(jy[k])) + 4.0;
        if (m > margin)
            margin = m;
    }
    sf_fields fl;
    {
        /* the camera's horizontal view direction, as the renderer takes it */
        double hx = cam.f[0], hy = cam.f[1], hn = hypot(hx, hy);
        if (hn < 1e-6) {
            hx = cam.up[0];
            hy = cam.up[1];
            hn = hypot(hx, hy);
        }
        sf_fields_init(&fl, &w, &cam, margin, hx / hn, hy / hn);
    }

    /* pose.ini first, so a reader of the piped video can open it at once;
     * then the truth masks and the description */
    char *p_rip = join(outdir, "truth_rip.pgm"), *p_water = join(outdir, "truth_water.pgm");
    char *p_cur = join(outdir, "truth_current.pfm"), *p_gnd = join(outdir, "truth_ground.pfm");
    char *p_ini = join(outdir, "pose.ini"), *p_json = join(outdir, "scene.json");
    char *txt;
    size_t n;
    sf_pose_ini(&txt, &n, &s, &cam);
    if (sf_write_atomic(p_ini, txt, n) != 0)
        sf_die(1, "cannot write %s: %s", p_ini, strerror(errno));
    free(txt);
    sf_truth truth;
    sf_truth_make(&truth, &s, &w, &cam);
    if (sf_write_pgm(p_rip, truth.rip, s.width, s.height) != 0)
        sf_die(1, "cannot write %s: %s", p_rip, strerror(errno));
    if (sf_write_pgm(p_water, truth.water, s.width, s.height) != 0)
        sf_die(1, "cannot write %s: %s", p_water, strerror(errno));
    if (sf_write_pfm3(p_cur, truth.current, s.width, s.height) != 0)
        sf_die(1, "cannot write %s: %s", p_cur, strerror(errno));
    if (sf_write_pfm3(p_gnd, truth.ground, s.width, s.height) != 0)
        sf_die(1, "cannot write %s: %s", p_gnd, strerror(errno));
    sf_render rd;
    sf_render_init(&rd, &s, &w, &cam, &fl);
    rd.jx = jx;
    rd.jy = jy;
    rd.nframes = s.frames;
    sf_scene_json(&txt, &n, &s, &w, &cam, &fl, &truth, jx, jy, rd.chop_c);
    if (sf_write_atomic(p_json, txt, n) != 0)
        sf_die(1, "cannot write %s: %s", p_json, strerror(errno));
    free(txt);

    FILE *vf = NULL;
    char *p_video = NULL;
    const char *vname = NULL;
    if (!video || strcmp(video, "none") != 0) {
        if (video && !strcmp(video, "-")) {
            vf = stdout;
            vname = "standard output";
        } else {
            p_video = video ? NULL : join(outdir, "video.y4m");
            vname = video ? video : p_video;
            vf = fopen(vname, "wb");
            if (!vf)
                sf_die(1, "cannot write %s: %s", vname, strerror(errno));
        }
        setvbuf(vf, NULL, _IOFBF, 1 << 20);
        if (sf_y4m_header(vf, s.width, s.height, s.fps_num, s.fps_den) != 0)
            sf_die(1, "writing %s: %s", vname, strerror(errno));
    }

    double t1 = now_s();
    if (vf)
        sf_fields_spinup(&fl, -s.spinup_s, 1.0);
    double t2 = now_s();
    clock_t c2 = clock();
    uint8_t *Y = sf_alloc((size_t)s.width * s.height),
            *Cb = sf_alloc((size_t)(s.width / 2) * (s.height / 2)),
            *Cr = sf_alloc((size_t)(s.width / 2) * (s.height / 2));
    double fps = (double)s.fps_num / s.fps_den;
    if (vf) {
        for (int k = 0; k < s.frames; k++) {
            if (k > 0)
                sf_fields_step(&fl, k / fps);
            sf_render_frame(&rd, k, Y, Cb, Cr);
            if (sf_y4m_frame(vf, Y, Cb, Cr, s.width, s.height) != 0)
                sf_die(1, "writing frame %d to %s: %s", k, vname, strerror(errno));
        }
        int bad = fflush(vf) != 0 || ferror(vf);
        if (vf != stdout && fclose(vf) != 0)
            bad = 1;
        if (bad)
            sf_die(1, "writing %s: %s", vname, strerror(errno));
    }
    double t3 = now_s();
    double cpu = (double)(clock() - c2) / CLOCKS_PER_SEC;
    int nf = vf ? s.frames : 0;
    fprintf(stderr,
            "ripwatch-surf: scene %s seed %llu: %d frames %dx%d at %d/%d fps -> %s (set-up %.2f s, "
            "spin-up %.2f s, "
            "%.1f ms a frame, %.1f ms of CPU)\n",
            s.name, (unsigned long long)s.seed, nf, s.width, s.height, s.fps_num, s.fps_den, outdir,
            t1 - t0, t2 - t1, nf ? 1000.0 * (t3 - t2) / nf : 0.0, nf ? 1000.0 * cpu / nf : 0.0);
    sf_render_free(&rd);
    sf_fields_free(&fl);
    sf_truth_free(&truth);
    free(Y);
    free(Cb);
    free(Cr);
    free(jx);
    free(jy);
    free(p_rip);
    free(p_water);
    free(p_cur);
    free(p_gnd);
    free(p_ini);
    free(p_json);
    free(p_video);
    return 0;
}
