/* main.c - ripwatch-synth's command line: renders a synthetic drone clip of
 * a beach with known rip currents, the ground truth that goes with it, and
 * the camera pose used.
 *
 *   ripwatch-synth --scene NAME --seed N --out DIR [options]
 *
 * writes DIR/video.y4m (YUV 4:2:0, BT.601 studio range), DIR/truth_rip.pgm,
 * DIR/truth_water.pgm, DIR/pose.ini (a ripwatch config: [camera], [pose]),
 * DIR/video.srt (a DJI-style flight log of the hovering camera, one block
 * per frame), DIR/scene.json and, for the jetty scene, DIR/truth_structure.pgm.
 * Everything follows from the scene name, the seed and the options: same
 * arguments, same bytes. The scene model is described in synth.h. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_cv.h"
#include "rw_cv_tools.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_frame.h"
#include "rw_pnm.h"
#include "rw_y4m.h"
#include "synth.h"

const char *const sy_prog = "ripwatch-synth";
static void usage(FILE *to)
{
    fprintf(
        to,
        "usage: %s --scene NAME --seed N --out DIR [options]\n"
        "\n"
        "Renders a synthetic drone clip of a beach with known rip currents and writes\n"
        "  DIR/video.y4m        YUV 4:2:0, BT.601 studio range (C420mpeg2)\n"
        "  DIR/truth_rip.pgm    255 = rip (jet offshore speed >= %.0f %% of its peak), 0 "
        "elsewhere\n"
        "  DIR/truth_water.pgm  255 = water incl. foam, 0 = land (and sky)\n"
        "  DIR/pose.ini         ripwatch config: [camera] width, height, hfov_deg; [pose] "
        "lat_deg,\n"
        "                       lon_deg, height_m, yaw_deg, pitch_deg (-90 = straight down),\n"
        "                       roll_deg, takeoff_height_m = 0\n"
        "  DIR/video.srt        DJI-style flight log (bracket style, one block per frame,\n"
        "                       FrameCnt, rel_alt = height, abs_alt = height + 10, gb_yaw/\n"
        "                       gb_pitch/gb_roll): the camera hovering at the pose\n"
        "  DIR/scene.json       scene parameters: rips in ground metres and pixels, speeds in\n"
        "                       m/s and px/frame, GSD, jitter offsets; per rip the truth mask's\n"
        "                       ground centroid east/north of the camera nadir, its mean offshore\n"
        "                       speed and heading; drift: per-frame camera offsets and gimbal\n"
        "                       angles; jetty: the structures; curved: the shoreline circle\n"
        "  DIR/truth_structure.pgm  (jetty only) 255 = jetty or breakwater, 0 elsewhere\n"
        "Same arguments give the same bytes.\n"
        "\n"
        "scenes:\n"
        "  one-rip   one rip current (jet core 19-23 m wide, 0.8-1.0 m/s) with feeders\n"
        "  two-rips  two rips ~45 m apart\n"
        "  no-rip    same beach, weak drift (< 0.1 m/s) and waves only\n"
        "  jitter    one rip, camera jitter of 1.5 px\n"
        "  oblique   no rip: oblique waves (20-30 deg off shore-normal) driving a strong\n"
        "            0.55-0.75 m/s longshore current (a hard negative)\n"
        "  nadir     one rip seen straight down from 90 m\n"
        "  drift     one rip; the gimbal drifts: a global image motion of 1.1-1.7 px/s\n"
        "            sideways and 0.15-0.35 px/s up or down (the rate varying 20-30 %% over\n"
        "            6-9 s), 10-20 px over the default 10 s clip, plus 0.5 px jitter; a real\n"
        "            camera move (rendered with a margin and cropped, no smeared border);\n"
        "            truth in frame 0's pixels; video.srt logs gb_yaw/gb_pitch per frame;\n"
        "            at most 1000 px of drift (about 9000 frames at 15 fps)\n"
        "  high      one rip seen from 100 m at 30 fps (GSD 0.38 m/px; the rip's peak\n"
        "            moves 0.06-0.075 px/frame), shoreline as in one-rip\n"
        "  overcast  one rip under an overcast sky: grey-green water (HSV saturation ~0.09),\n"
        "            grey-beige sand (~0.16, a little brighter than the water), dimmer foam,\n"
        "            softer texture and swell, after the real overcast Duck frame\n"
        "  jetty     camera 50 m up, pitch -42: a concrete jetty 4-6 m wide, 50-70 m long\n"
        "            from the beach near the image centre with one rip along one side (axis\n"
        "            one sigma off its edge) running ~13 m past its tip, and a detached\n"
        "            breakwater 20-30 m x 4-6 m, 61-74 m offshore, 30-40 m alongshore on\n"
        "            the jetty's other side; no flow through either\n"
        "  curved    a curved shore (a headland, radius 70-90 m) whose normal turns 22-28\n"
        "            deg where the shoreline leaves the frame; one rip where the shore\n"
        "            normal is 6-14 deg off the image vertical, surf zone and currents\n"
        "            following the local shore\n"
        "\n"
        "options:\n"
        "  --scene NAME     scene (default one-rip)\n"
        "  --seed N         seed, 0..2^64-1 (default 1)\n"
        "  --out DIR        output directory, created if missing (required)\n"
        "  --width W        frame width, 16..7680 (default 480)\n"
        "  --height H       frame height, 16..4320 (default 270)\n"
        "  --frames N       number of frames, 1..100000 (default 150)\n"
        "  --fps F          frame rate, e.g. 15, 29.97 or 30000/1001 (default 15; 30 for 'high')\n"
        "  --jitter PX      camera jitter amplitude in px, 0..20 (default 0; 1.5 for 'jitter',\n"
        "                   0.5 for 'drift')\n"
        "  --avi            also write DIR/video.avi (Motion-JPEG through OpenCV), the same\n"
        "                   frames as an encoded video\n"
        "  --altitude M     camera height above the sea, 5..1000 m (default 45; 90 for 'nadir',\n"
        "                   100 for 'high', 50 for 'jetty')\n"
        "  --pitch DEG      optical axis above the horizon, -90..-5 (default -50; -90 for "
        "'nadir',\n"
        "                   -42 for 'jetty')\n"
        "  --hfov DEG       horizontal field of view, 20..120 (default 70)\n"
        "  --help           this text\n"
        "\n"
        "Defaults: 480x270, 15 fps, camera 45 m up, pitch -50, hfov 70 (GSD 0.17 m/px at the\n"
        "image centre; a rip moves ~0.23-0.27 px/frame at its peak). Exit: 0 done, 1 write error,\n"
        "2 bad arguments.\n",
        sy_prog, 100.0 * RIP_TRUTH_FRACTION);
}

static int bad_arg(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", sy_prog);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, " (try --help)\n");
    va_end(ap);
    return 2;
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

static long gcd_l(long a, long b)
{
    while (b) {
        long t = a % b;
        a = b;
        b = t;
    }
    return a;
}

/* "15", "29.97" (-> 2997/100) or "30000/1001" */
static int parse_fps(const char *s, int *num, int *den)
{
    const char *sl = strchr(s, '/');
    if (sl) {
        char a[32];
        size_t n = (size_t)(sl - s);
        if (n == 0 || n >= sizeof a)
            return -1;
        memcpy(a, s, n);
        a[n] = '\0';
        long nu, de;
        if (parse_long(a, 1, 1000000, &nu) || parse_long(sl + 1, 1, 1000000, &de))
            return -1;
        if ((double)nu / de < 0.1 || (double)nu / de > 1000.0)
            return -1;
        long g = gcd_l(nu, de);
        *num = (int)(nu / g);
        *den = (int)(de / g);
        return 0;
    }
    double v;
    if (parse_double(s, 0.1, 1000.0, &v))
        return -1;
    long nu = lround(v * 1000.0), de = 1000;
    if (fabs(v * 1000.0 - (double)nu) > 1e-6)
        return -1; /* more than 3 decimals: ask for N/D */
    long g = gcd_l(nu, de);
    *num = (int)(nu / g);
    *den = (int)(de / g);
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The defaults and the command line's options into *s, the output directory
 * into *out, --avi into *want_avi. Returns -1 to go on, else the exit status
 * (0 after --help, 2 for a bad argument). */
static int parse_args(int argc, char **argv, sy_scene *s, const char **out, int *want_avi)
{
    memset(s, 0, sizeof *s);
    s->def = &sy_scenes[0];
    s->name = s->def->name;
    s->seed = 1;
    s->width = 480;
    s->height = 270;
    s->frames = 150;
    s->fps_num = 15;
    s->fps_den = 1;
    s->cam_h = s->pitch_deg = s->hfov_deg = s->cam_back = s->jitter_px = NAN;
    *out = NULL;
    *want_avi = 0;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (strncmp(a, "--", 2) != 0)
            return bad_arg("unexpected argument '%s'", a);
        if (!strcmp(a, "--avi")) {
            *want_avi = 1;
            continue;
        }
        static const char *const known[] = {"--scene",    "--seed",   "--out", "--width",
                                            "--height",   "--frames", "--fps", "--jitter",
                                            "--altitude", "--pitch",  "--hfov"};
        int k = -1;
        for (int j = 0; j < (int)(sizeof known / sizeof known[0]); j++)
            if (!strcmp(a, known[j]))
                k = j;
        if (k < 0)
            return bad_arg("unknown option '%s'", a);
        if (i + 1 >= argc)
            return bad_arg("%s needs a value", a);
        const char *v = argv[++i];
        long l;
        double d;
        switch (k) {
        case 0:
            if (!scene_find(v)) {
                char list[256] = "";
                for (int q = 0; q < sy_n_scenes; q++)
                    snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", q ? ", " : "",
                             sy_scenes[q].name);
                return bad_arg("--scene: unknown scene '%s' (%s)", v, list);
            }
            s->def = scene_find(v);
            s->name = s->def->name;
            break;
        case 1: {
            char *end;
            errno = 0;
            unsigned long long u = strtoull(v, &end, 10);
            if (errno || end == v || *end || v[0] == '-')
                return bad_arg("--seed: expected a non-negative integer, got '%s'", v);
            s->seed = (uint64_t)u;
            break;
        }
        case 2:
            if (!*v)
                return bad_arg("--out: empty directory name");
            *out = v;
            break;
        case 3:
            if (parse_long(v, 16, 7680, &l))
                return bad_arg("--width: expected an integer 16..7680, got '%s'", v);
            s->width = (int)l;
            break;
        case 4:
            if (parse_long(v, 16, 4320, &l))
                return bad_arg("--height: expected an integer 16..4320, got '%s'", v);
            s->height = (int)l;
            break;
        case 5:
            if (parse_long(v, 1, 100000, &l))
                return bad_arg("--frames: expected an integer 1..100000, got '%s'", v);
            s->frames = (int)l;
            break;
        case 6:
            if (parse_fps(v, &s->fps_num, &s->fps_den))
                return bad_arg(
                    "--fps: expected a rate 0.1..1000 such as 15, 29.97 or 30000/1001, got '%s'",
                    v);
            s->fps_set = 1;
            break;
        case 7:
            if (parse_double(v, 0.0, 20.0, &d))
                return bad_arg("--jitter: expected pixels 0..20, got '%s'", v);
            s->jitter_px = d;
            break;
        case 8:
            if (parse_double(v, 5.0, 1000.0, &d))
                return bad_arg("--altitude: expected metres 5..1000, got '%s'", v);
            s->cam_h = d;
            break;
        case 9:
            if (parse_double(v, -90.0, -5.0, &d))
                return bad_arg("--pitch: expected degrees -90..-5, got '%s'", v);
            s->pitch_deg = d;
            break;
        case 10:
            if (parse_double(v, 20.0, 120.0, &d))
                return bad_arg("--hfov: expected degrees 20..120, got '%s'", v);
            s->hfov_deg = d;
            break;
        default:
            break;
        }
    }
    if (!*out)
        return bad_arg("--out DIR is required");
    return -1;
}

int main(int argc, char **argv)
{
    sy_scene s;
    const char *out;
    int want_avi;
    int ret = parse_args(argc, argv, &s, &out, &want_avi);
    if (ret >= 0)
        return ret;

    double t0 = now_s();
    scene_setup(&s);
    int drifting = s.def->cond == SY_COND_DRIFT;
    if (drifting) {
        /* the margin rendered around the frame grows with the drift */
        double ex, ey;
        drift_offset(&s, (double)(s.frames - 1) * s.fps_den / s.fps_num, &ex, &ey);
        if (fmax(fabs(ex), fabs(ey)) > 1000.0)
            return bad_arg("--frames: the drift scene's camera would drift %.0f px over %d frames; "
                           "at most 1000 px",
                           hypot(ex, ey), s.frames);
    }
    sy_camera cam;
    camera_setup(&cam, &s);
    sy_noise nz;
    noise_init(&nz, s.seed);

    int rc = rw_mkdir_p(out);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot create directory: %s\n", sy_prog, out, rw_strerror(rc));
        return 1;
    }

    /* everything below is released at done: (status 1 until the clip is written) */
    int status = 1;
    sy_field F, FB;
    memset(&F, 0, sizeof F);
    memset(&FB, 0, sizeof FB);
    float *rgbb = NULL;
    uint8_t *bgr = NULL;
    rw_y4m_writer *yw = NULL;
    rw_cv_writer *aw = NULL;
    size_t n = (size_t)s.width * (size_t)s.height;
    int cw = (s.width + 1) / 2, chh = (s.height + 1) / 2;
    float *rgb = malloc(3 * n * sizeof(float));
    float *rgb2 = malloc(3 * n * sizeof(float));
    uint8_t *yuv = malloc(n + 2 * (size_t)cw * (size_t)chh);
    double *jit = calloc(2 * (size_t)s.frames, sizeof(double));
    double *off = calloc(2 * (size_t)s.frames, sizeof(double));
    double *gimbal = drifting ? calloc(2 * (size_t)s.frames, sizeof(double)) : NULL;
    if (field_alloc(&F, s.width, s.height) || !rgb || !rgb2 || !yuv || !jit || !off ||
        (drifting && !gimbal)) {
        fprintf(stderr, "%s: out of memory for a %dx%d clip\n", sy_prog, s.width, s.height);
        goto done;
    }
    field_build(&F, &s, &cam, &nz);

    jitter_offsets(&s, jit);
    memcpy(off, jit, 2 * (size_t)s.frames * sizeof(double));
    /* drift: the offsets relative to frame 0 (which shows the reference
     * view) with the drift added, and a field rendered with a margin to crop from */
    int margin = 0;
    if (drifting) {
        margin = drift_offsets(&s, &cam, jit, off, gimbal);
        size_t nb = (size_t)(s.width + 2 * margin) * (size_t)(s.height + 2 * margin);
        rgbb = malloc(3 * nb * sizeof(float));
        if (!rgbb || field_alloc(&FB, s.width + 2 * margin, s.height + 2 * margin)) {
            fprintf(stderr, "%s: out of memory for a %dx%d clip\n", sy_prog, s.width, s.height);
            goto done;
        }
        FB.ox = FB.oy = -margin;
        field_build(&FB, &s, &cam, &nz);
    }

    char path[4200];
    snprintf(path, sizeof path, "%s/video.y4m", out);
    rc = rw_y4m_writer_open(&yw, path, s.width, s.height, s.fps_num, s.fps_den, RW_PIX_YUV420);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot create: %s\n", sy_prog, path, rw_strerror(rc));
        goto done;
    }
    if (want_avi) {
        char apath[4200];
        snprintf(apath, sizeof apath, "%s/video.avi", out);
        bgr = malloc((size_t)n * 3);
        rc = bgr ? rw_cv_writer_open(&aw, apath, s.width, s.height, (double)s.fps_num / s.fps_den)
                 : RW_ENOMEM;
        if (rc) {
            fprintf(stderr, "%s: %s: cannot create: %s\n", sy_prog, apath, rw_cv_last_error());
            rw_y4m_writer_abort(yw);
            goto done;
        }
    }
    rw_frame fr;
    memset(&fr, 0, sizeof fr);
    fr.fmt = RW_PIX_YUV420;
    fr.width = s.width;
    fr.height = s.height;
    fr.plane[0] = yuv;
    fr.plane[1] = yuv + n;
    fr.plane[2] = yuv + n + (size_t)cw * chh;
    fr.stride[0] = s.width;
    fr.stride[1] = fr.stride[2] = cw;
    fr.full_range = 0;
    for (int f = 0; f < s.frames && rc == RW_OK; f++) {
        const float *img = rgb;
        if (drifting) {
            render_frame(&FB, &s, &nz, f, rgbb);
            crop_image(rgbb, FB.w, FB.h, margin, rgb, s.width, s.height, off[2 * f],
                       off[2 * f + 1]);
        } else {
            render_frame(&F, &s, &nz, f, rgb);
            if (jit[2 * f] != 0.0 || jit[2 * f + 1] != 0.0) {
                shift_image(rgb, rgb2, s.width, s.height, jit[2 * f], jit[2 * f + 1]);
                img = rgb2;
            }
        }
        rgb_to_yuv420(img, s.width, s.height, yuv, yuv + n, yuv + n + (size_t)cw * chh);
        rc = rw_y4m_writer_frame(yw, &fr);
        if (rc == RW_OK && aw) {
            rgb_to_bgr8(img, n, bgr);
            rc = rw_cv_writer_frame(aw, bgr);
        }
    }
    if (aw && rw_cv_writer_close(aw) != RW_OK && rc == RW_OK) {
        fprintf(stderr, "%s: %s\n", sy_prog, rw_cv_last_error());
        rc = RW_EIO;
    }
    if (rc) {
        rw_y4m_writer_abort(yw);
        fprintf(stderr, "%s: %s: write failed: %s\n", sy_prog, path, rw_strerror(rc));
    } else if ((rc = rw_y4m_writer_close(yw)) != RW_OK) {
        fprintf(stderr, "%s: %s: write failed: %s\n", sy_prog, path, rw_strerror(rc));
    }
    status = rc ? 1 : 0;

    if (!status) {
        const char *names[3] = {"truth_rip.pgm", "truth_water.pgm", "truth_structure.pgm"};
        const uint8_t *imgs[3] = {F.truth_rip, F.truth_water, F.truth_struct};
        for (int k = 0; k < (s.n_struct ? 3 : 2) && !status; k++) {
            snprintf(path, sizeof path, "%s/%s", out, names[k]);
            rc = rw_pnm_write(path, imgs[k], s.width, s.height, 1);
            if (rc) {
                fprintf(stderr, "%s: %s: cannot write: %s\n", sy_prog, path, rw_strerror(rc));
                status = 1;
            }
        }
    }
    sy_stats st;
    memset(&st, 0, sizeof st);
    {
        double xa, ya, xb, yb;
        pixel_to_ground(&cam, cam.cx, cam.cy, &st.centre_x, &st.centre_y, NULL);
        if (!pixel_to_ground(&cam, cam.cx + 0.5, cam.cy, &xa, &ya, NULL) &&
            !pixel_to_ground(&cam, cam.cx - 0.5, cam.cy, &xb, &yb, NULL))
            st.gsd_across = hypot(xa - xb, ya - yb);
        if (!pixel_to_ground(&cam, cam.cx, cam.cy + 0.5, &xa, &ya, NULL) &&
            !pixel_to_ground(&cam, cam.cx, cam.cy - 0.5, &xb, &yb, NULL))
            st.gsd_along = hypot(xa - xb, ya - yb);
    }
    st.render_s = now_s() - t0;
    if (!status) {
        sy_buf jb = {0}, pb = {0}, sb = {0};
        sy_motion mo = {off, jit, gimbal, margin};
        write_scene_json(&jb, &s, &cam, &F, &mo, &st);
        write_pose_ini(&pb, &s);
        write_srt(&sb, &s, gimbal);
        status = write_text(out, "scene.json", &jb) || write_text(out, "pose.ini", &pb) ||
                 write_text(out, "video.srt", &sb);
        free(jb.d);
        free(pb.d);
        free(sb.d);
    }
    if (!status)
        printf(
            "%s: scene %s seed %llu: %d frames %dx%d at %d/%d fps, GSD %.3f m/px -> %s (%.2f s)\n",
            sy_prog, s.name, (unsigned long long)s.seed, s.frames, s.width, s.height, s.fps_num,
            s.fps_den, st.gsd_across, out, st.render_s);
done:
    field_free(&F);
    field_free(&FB);
    free(rgb);
    free(rgb2);
    free(yuv);
    free(jit);
    free(off);
    free(gimbal);
    free(rgbb);
    free(bgr);
    return status;
}
