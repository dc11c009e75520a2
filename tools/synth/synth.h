/* synth.h - the parts of ripwatch-synth (tools/synth/): the scene, its
 * camera, the per-pixel field, rendering, image operations and writers.
 *
 * Scene model (see usage() in main.c for the numbers):
 *   - A pinhole camera (no lens distortion) at height H above a FLAT sea-level
 *     plane. World frame: x alongshore (image right), y offshore (the camera's
 *     heading), z up; the shoreline is y = 0 and the world origin is the
 *     shoreline point straight ahead of the camera. Pixel (0,0) is the centre
 *     of the top-left pixel; focal length f = (W/2) / tan(hfov/2).
 *   - Sand (y < 0): warm beige with a static fine texture and a darker wet band
 *     at the water line.
 *   - Water (y >= 0): blue-green, brightness modulated by a passive texture
 *     that moves with a steady current field u(x, y), by swell crests moving
 *     onshore, and by breaking-wave foam in the surf zone.
 *   - The texture is moved by "texture advection with periodic reset": two
 *     copies of a multi-octave gradient noise N sampled at p - u(p) tau_k(t),
 *     tau_k a sawtooth in [-P/2, P/2) (the copies half a period apart) with
 *     triangular crossfade weights that are 0 where tau_k resets. Apparent
 *     local motion is u everywhere; distortion stays bounded by P |grad u|.
 *     Each reset draws a fresh noise offset, so the clip never repeats.
 *   - A rip is a narrow offshore jet (Gaussian across-jet profile) from the
 *     shoreline through the surf zone to a rip head where it widens and slows
 *     (flux kept: speed * width constant), fed by alongshore feeder currents
 *     converging in the inner surf zone, with a gap in wave breaking over the
 *     channel and a slightly darker (deeper) channel. Elsewhere a weak drift.
 *   - truth_rip: water pixels where a jet's offshore speed is at least
 *     RIP_TRUTH_FRACTION of its peak (jet core from the shoreline to the head).
 *   - Camera jitter: per-frame global sub-pixel translations (AR(1) random
 *     walk, clamped), applied to the rendered image by bilinear resampling;
 *     the truth images are in the unjittered frame.
 *   - Gimbal drift (drift): a slow global image translation (a rate in px/s
 *     that varies sinusoidally) plus 0.5 px jitter, relative to frame 0. The
 *     scene is rendered with a margin around the frame and each frame is the
 *     bilinear crop at its offset, so no border is clamped; the truth images
 *     are in frame 0's pixels; video.srt logs the gimbal yaw and pitch that
 *     put frame 0's ray through (cx + dx, cy + dy) at the image centre (exact
 *     there; a pure translation only approximates a real yaw elsewhere).
 *   - Overcast (overcast): a grey, low-saturation palette (sy_palette) set
 *     after the real overcast Duck frame, softer texture and swell.
 *   - Structures (jetty): axis-aligned ground rectangles drawn as concrete or
 *     rock: not water, not rip; the current is 0 on them and falls to 0
 *     within 2 m of them (a wall); the jet runs along one side of the jetty,
 *     its axis one sigma off the edge, and is blocked from the other side
 *     until past the tip, where it widens and fades.
 *   - Curved shore (curved): the shoreline is a circle about (0, -R) (a
 *     headland); sand, surf zone, breakers, swell crests, rip, feeders and
 *     drift are laid out in shore-following coordinates (arc length,
 *     distance from the shoreline; see shore_coords) and the currents are
 *     turned by the local shore-normal angle. R is chosen so that the shore
 *     normal has turned 22-28 deg where the shoreline leaves the frame.
 *
 * The camera and the scene are the tests' own (no code from src/); only the
 * program's I/O goes through platform/ (files, PGM, Y4M, the OpenCV AVI
 * writer). No rand(): one splitmix64 stream per purpose, seeded from --seed. */
#ifndef SYNTH_H
#define SYNTH_H

#include <stddef.h>
#include <stdint.h>

#define SY_PI 3.14159265358979323846
#define SY_MAX_RIPS 4
#define RIP_TRUTH_FRACTION 0.35 /* truth_rip: jet offshore speed >= this * peak */
#define TEX_PERIOD_S 2.4        /* texture advection reset period P */
#define TEX_GAIN 0.11f          /* relative brightness per unit texture std */
#define SENSOR_NOISE 0.004f     /* std of the per-pixel sensor noise (0..1 scale) */
#define NOISE_STD 0.215f        /* standard deviation of noise2 (measured) */
#define NOISE_BIAS 4096.0f      /* keeps noise lattice coordinates positive */

/* ---- deterministic random numbers ------------------------------------- */

static inline uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* uniform in [0, 1) */
static inline double rnd01(uint64_t *s)
{
    return (double)(splitmix64(s) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double rnd_range(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * rnd01(s);
}

/* A stateless hash of a few integers, for per-period noise offsets. */
static inline uint64_t hash3(uint64_t a, uint64_t b, uint64_t c)
{
    uint64_t s = a * 0xD1B54A32D192ED03ull ^ b * 0xABC98388FB8FAC03ull ^ c * 0x8CB92BA72F3D8DD7ull;
    (void)splitmix64(&s);
    return splitmix64(&s);
}

/* ---- gradient noise (noise.c) ----------------------------------------- */

/* 2-D Perlin-style gradient noise on a hashed integer lattice (seeded
 * permutation, 16 unit gradients, quintic fade), period 256 lattice cells. */
typedef struct {
    uint8_t perm[512];
} sy_noise;

extern const float sy_grad[16][2];

void noise_init(sy_noise *n, uint64_t seed);

static inline float fade5(float t)
{
    return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

/* About -0.7..0.7, standard deviation NOISE_STD. Coordinates must be >= 0
 * (callers add a large positive offset). */
static inline float noise2(const sy_noise *n, float x, float y)
{
    int xi = (int)x, yi = (int)y; /* x, y >= 0: truncation is floor */
    float xf = x - (float)xi, yf = y - (float)yi;
    xi &= 255;
    yi &= 255;
    const uint8_t *p = n->perm;
    int a = p[xi] + yi, b = p[xi + 1] + yi;
    const float *g00 = sy_grad[p[a] & 15], *g01 = sy_grad[p[a + 1] & 15];
    const float *g10 = sy_grad[p[b] & 15], *g11 = sy_grad[p[b + 1] & 15];
    float n00 = g00[0] * xf + g00[1] * yf;
    float n10 = g10[0] * (xf - 1.0f) + g10[1] * yf;
    float n01 = g01[0] * xf + g01[1] * (yf - 1.0f);
    float n11 = g11[0] * (xf - 1.0f) + g11[1] * (yf - 1.0f);
    float u = fade5(xf), v = fade5(yf);
    float nx0 = n00 + u * (n10 - n00), nx1 = n01 + u * (n11 - n01);
    return nx0 + v * (nx1 - nx0);
}

static inline float smooth01(float e0, float e1, float x)
{
    float t = (x - e0) / (e1 - e0);
    t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
    return t * t * (3.0f - 2.0f * t);
}

static inline double smoothd(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return t * t * (3.0 - 2.0 * t);
}

/* ---- scene ------------------------------------------------------------- */

typedef struct {
    double x0;      /* jet axis at the shoreline, m alongshore */
    double bend;    /* axis offset at the rip head relative to x0, m */
    double peak;    /* peak offshore speed, m/s */
    double sigma;   /* across-jet Gaussian sigma in the surf zone, m */
    double y_head;  /* where the axis speed falls below RIP_TRUTH_FRACTION of peak */
    double y_peak;  /* where the axis speed peaks */
    double y_widen; /* the jet widens from y_widen - 6 to y_widen + 18 (y_break; a jetty's tip) */
    double y_fade;  /* and fades from y_fade + 4 to y_fade + 24 (y_break; past a jetty's tip) */
} sy_rip;

/* A structure: an axis-aligned rectangle on the ground, m. */
enum { ST_JETTY = 0, ST_BREAKWATER = 1 };
typedef struct {
    int type;
    double x0, x1, y0, y1;
} sy_struct;
#define SY_MAX_STRUCT 2

/* How a scene lays out its currents (drawn from the beach's stream). */
enum {
    SY_RIPS_NONE = 0, /* the beach's weak drift and waves only */
    SY_RIPS_ONE,      /* one rip */
    SY_RIPS_TWO,      /* two rips ~45 m apart */
    SY_RIPS_OBLIQUE,  /* no rip: oblique waves and a strong longshore current */
};

/* A scene's own condition, its parameters drawn from a second stream. */
enum {
    SY_COND_NONE = 0,
    SY_COND_DRIFT,  /* the gimbal drifts (a global image motion) */
    SY_COND_JETTY,  /* a jetty with the rip along it and a detached breakwater */
    SY_COND_CURVED, /* a curved shore (a headland) */
};

/* One entry of the scene table (scene.c): what a scene is, its defaults. */
typedef struct {
    const char *name;
    double cam_h;     /* default camera height, m (--altitude) */
    double pitch_deg; /* default pitch, deg (--pitch) */
    int fps;          /* default frame rate when --fps is not given; 0: the common 15 fps */
    double shore_row; /* the shoreline (curved: the headland's apex) this fraction of the
                         * height below the frame's centre, when the camera is placed */
    int rips;         /* SY_RIPS_* */
    int overcast;     /* overcast palette and flatter swell */
    double jitter_px; /* default camera jitter, px (--jitter) */
    int cond;         /* SY_COND_* */
} sy_scene_def;

extern const sy_scene_def sy_scenes[];
extern const int sy_n_scenes;

typedef struct {
    const sy_scene_def *def; /* the scene's table entry */
    const char *name;
    uint64_t seed;
    int width, height, frames, fps_num, fps_den;
    /* camera */
    double cam_h, pitch_deg, yaw_deg, roll_deg, hfov_deg,
        cam_back; /* cam at (0, -cam_back, cam_h) */
    double lat_deg, lon_deg;
    /* beach */
    double y_break;      /* outer edge of the surf zone, m offshore (mean) */
    double break_wiggle; /* alongshore variation of the breaker line, m */
    /* waves */
    double wave_c, wave_len, wave_dir_deg, wave_phase, swell_amp;
    /* currents */
    int n_rips;
    sy_rip rip[SY_MAX_RIPS];
    double feeder_frac; /* feeder peak speed as a fraction of the rip peak */
    double drift_u, drift_v;
    double longshore; /* peak longshore current in the surf zone, m/s (signed) */
    /* jitter */
    double jitter_px;
    /* the conditions of the later scenes; all 0 for the first six */
    int overcast;   /* overcast palette (sy_palette) */
    double shore_r; /* curved: radius of the circular shoreline (a headland), m; 0 = straight */
    double shore_edge_deg; /* curved: shore-normal angle where the shoreline leaves the frame */
    double drift_rate[2];  /* drift: mean image drift, px/s (x right, y down) */
    double drift_var, drift_period,
        drift_phase; /* drift: relative rate variation, its period s, phase */
    int n_struct;
    sy_struct st[SY_MAX_STRUCT];
    int jetty_side; /* jetty: the rip is on the +x (1) or -x (-1) side of the jetty */
    int fps_set;    /* --fps given */
} sy_scene;

typedef struct {
    double c[3];                      /* camera centre, world */
    double fwd[3], right[3], down[3]; /* unit vectors, world */
    double f, cx, cy;                 /* focal length and principal point, px */
} sy_camera;

/* The colours of a scene. Clear: a sunny day, blue-green water, warm beige
 * sand. Overcast (the "overcast" scene): set after the real overcast frame
 * tests/data/cirn-duck/00001000.jpg (Duck, NC). Mean HSV saturation S =
 * (max - min) / max and value V = max over hand-picked boxes of that frame
 * (box-averaged 4x to 960x540): unbroken surf-zone water S 0.086-0.094,
 * V 0.47-0.48 (its std of V 0.027); dry sand S 0.16-0.18, V 0.59-0.66; wet
 * sand S 0.14, V 0.55; foam S 0.045-0.052, V 0.85-0.95; far water under the
 * haze S 0.10-0.12, V 0.65-0.68. So: grey-green water, grey-beige sand a
 * little brighter than the water, foam a little bluish white, a grey sky,
 * and softer texture and swell contrast. The rendered frames come out at
 * water S ~0.08-0.09, V ~0.48-0.53, sand S ~0.16, V ~0.61 (tests/e2e/synth.sh
 * bounds them). The two palettes are in field.c. */
typedef struct {
    double sky_h, sky_s, sky_ds,
        sky_v; /* sky: hue, saturation at the top (+ ds at the bottom), value */
    double haze_h, haze_s, haze_v,
        haze_range; /* what distance fades to, and the e-folding range, m */
    double sand_h, sand_s, sand_wet_s, sand_v, sand_tex, sand_wet_dark;
    double water_h, water_dh, water_s, water_ds, water_v,
        water_dv;               /* shallow value, + d* * depth proxy */
    double far_h, far_s, far_v; /* far water, drawn flat */
    double channel_dark;        /* darkening over a rip channel */
    float foam[3];              /* foam colour, RGB */
    float tex_gain;             /* water brightness per unit texture std */
} sy_palette;

/* ---- per-pixel field (field.c) ----------------------------------------- */

/* PX_FAR: water so far away (a pixel covers > 0.4 swell wavelengths) that it is drawn flat */
enum { PX_SKY = 0, PX_SAND = 1, PX_WATER = 2, PX_FAR = 3, PX_STRUCT = 4 };

typedef struct {
    int w, h, n;
    int ox, oy; /* field pixel (u, v) is camera pixel (u + ox, v + oy) */
    uint8_t *kind;
    float *gx, *gy;  /* ground point, m */
    float *cu, *cv;  /* current, m/s */
    float *ofade[4]; /* fade of each noise octave with the footprint (anti-aliasing) */
    float *base;     /* 3 per pixel: water colour before modulation, or final land/sky colour */
    float *foam_a;   /* breaking-foam amplitude */
    float *streak;   /* foam streaks carried by the rip */
    float *swash;    /* foam line at the water's edge */
    float *wphase;   /* swell phase at t = 0, cycles */
    float *front_w;  /* width of the bore front in time, s */
    uint8_t *truth_rip, *truth_water, *truth_struct;
    uint8_t *sid; /* structure index + 1 on structure pixels, else 0 */
    float *rip_frac;
} sy_field;

/* ---- text outputs (out.c) ---------------------------------------------- */

typedef struct {
    char *d;
    size_t len, cap;
    int failed;
} sy_buf;

typedef struct {
    double gsd_across, gsd_along; /* m/px at the image centre */
    double centre_x, centre_y;    /* ground point at the image centre */
    double render_s;
} sy_stats;

/* The camera's motion over the clip. */
typedef struct {
    const double *off;    /* per frame: the global image offset (dx, dy) applied, px */
    const double *jit;    /* per frame: its jitter part (drift: relative to frame 0) */
    const double *gimbal; /* drift: per frame the gimbal yaw and pitch logged, deg; else NULL */
    int margin;           /* drift: px rendered around the frame for the crop */
} sy_motion;

/* scene.c */
const sy_scene_def *scene_find(const char *name);
void scene_setup(sy_scene *s);

/* model.c: the scene's currents and shore */
double jet_axis(const sy_scene *s, const sy_rip *r, double y, double *dxdy);
double jet_axis_speed_frac(const sy_scene *s, const sy_rip *r, double y);
double jet_frac(const sy_scene *s, const sy_rip *r, double x, double y, double *dxdy);
void shore_coords(const sy_scene *s, double x, double y, double *th, double *n);
double rip_x(const sy_scene *s, const sy_rip *r, double x, double th, double n);
void rip_to_ground(const sy_scene *s, const sy_rip *r, double xr, double n, double *x, double *y);
double struct_dist(const sy_struct *t, double x, double y);
int struct_at(const sy_scene *s, double x, double y);
void current_at(const sy_scene *s, double x, double y, double *u, double *v, double *rip_frac,
                double *gap);

/* camera.c: the pinhole camera and its motion */
void camera_setup(sy_camera *c, const sy_scene *s);
int pixel_to_ground(const sy_camera *c, double u, double v, double *x, double *y, double *range);
int ground_to_pixel(const sy_camera *c, double x, double y, double *u, double *v);
double image_speed(const sy_camera *c, double x, double y, double gu, double gv, double dt);
double pixel_area(const sy_camera *c, int u, int v);
void ground_vec_to_en(const sy_scene *s, double dx, double dy, double *east, double *north);
void drift_offset(const sy_scene *s, double t, double *dx, double *dy);
void gimbal_for_offset(const sy_scene *s, const sy_camera *c, double dx, double dy, double *yaw,
                       double *pitch);
void jitter_offsets(const sy_scene *s, double *jit);
int drift_offsets(const sy_scene *s, const sy_camera *c, double *jit, double *off, double *gimbal);

/* field.c */
const sy_palette *scene_palette(const sy_scene *s);
int field_alloc(sy_field *F, int w, int h);
void field_free(sy_field *F);
void field_build(sy_field *F, const sy_scene *s, const sy_camera *c, const sy_noise *nz);

/* render.c */
void render_frame(const sy_field *F, const sy_scene *s, const sy_noise *nz, int frame, float *rgb);

/* image.c */
void shift_image(const float *in, float *out, int w, int h, double dx, double dy);
void crop_image(const float *in, int bw, int bh, int m, float *out, int w, int h, double dx,
                double dy);
void rgb_to_yuv420(const float *rgb, int w, int h, uint8_t *y, uint8_t *cb, uint8_t *cr);
void rgb_to_bgr8(const float *rgb, size_t n, uint8_t *bgr);

/* main.c: the program's name in its messages */
extern const char *const sy_prog;

/* out.c */
void write_scene_json(sy_buf *b, const sy_scene *s, const sy_camera *c, const sy_field *F,
                      const sy_motion *mo, const sy_stats *st);
void write_pose_ini(sy_buf *b, const sy_scene *s);
void write_srt(sy_buf *b, const sy_scene *s, const double *gimbal);
int write_text(const char *dir, const char *name, const sy_buf *b);

#endif
