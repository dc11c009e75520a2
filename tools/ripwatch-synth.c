/* ripwatch-synth.c - renders a synthetic drone clip of a beach with known rip
 * currents, the ground truth that goes with it, and the camera pose used.
 *
 *   ripwatch-synth --scene NAME --seed N --out DIR [options]
 *
 * writes DIR/video.y4m (YUV 4:2:0, BT.601 studio range), DIR/truth_rip.pgm,
 * DIR/truth_water.pgm, DIR/pose.ini (a ripwatch config: [camera], [pose]),
 * DIR/video.srt (a DJI-style flight log of the hovering camera, one block
 * per frame), DIR/scene.json and, for the jetty scene, DIR/truth_structure.pgm.
 * Everything follows from the scene name, the seed and the options: same
 * arguments, same bytes.
 *
 * Scene model (see usage() for the numbers):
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
 * Only the program's I/O goes through platform/ (files, PGM, Y4M). No rand():
 * one splitmix64 stream per purpose, seeded from --seed. */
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

#define SY_PI 3.14159265358979323846
#define SY_MAX_RIPS 4
#define RIP_TRUTH_FRACTION 0.35 /* truth_rip: jet offshore speed >= this * peak */
#define TEX_PERIOD_S 2.4        /* texture advection reset period P */
#define TEX_GAIN 0.11f          /* relative brightness per unit texture std */
#define SENSOR_NOISE 0.004f     /* std of the per-pixel sensor noise (0..1 scale) */

/* ---- deterministic random numbers ------------------------------------- */

static uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* uniform in [0, 1) */
static double rnd01(uint64_t *s)
{
    return (double)(splitmix64(s) >> 11) * (1.0 / 9007199254740992.0);
}

static double rnd_range(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * rnd01(s);
}

/* A stateless hash of a few integers, for per-period noise offsets. */
static uint64_t hash3(uint64_t a, uint64_t b, uint64_t c)
{
    uint64_t s = a * 0xD1B54A32D192ED03ull ^ b * 0xABC98388FB8FAC03ull ^ c * 0x8CB92BA72F3D8DD7ull;
    (void)splitmix64(&s);
    return splitmix64(&s);
}

/* ---- gradient noise ---------------------------------------------------- */

/* 2-D Perlin-style gradient noise on a hashed integer lattice (seeded
 * permutation, 16 unit gradients, quintic fade), period 256 lattice cells. */
typedef struct {
    uint8_t perm[512];
} sy_noise;

static const float sy_grad[16][2] = {
    {0.98079f, 0.19509f},   {0.83147f, 0.55557f},   {0.55557f, 0.83147f},   {0.19509f, 0.98079f},
    {-0.19509f, 0.98079f},  {-0.55557f, 0.83147f},  {-0.83147f, 0.55557f},  {-0.98079f, 0.19509f},
    {-0.98079f, -0.19509f}, {-0.83147f, -0.55557f}, {-0.55557f, -0.83147f}, {-0.19509f, -0.98079f},
    {0.19509f, -0.98079f},  {0.55557f, -0.83147f},  {0.83147f, -0.55557f},  {0.98079f, -0.19509f},
};

static void noise_init(sy_noise *n, uint64_t seed)
{
    uint64_t s = seed ^ 0x6E6F697365ull;
    for (int i = 0; i < 256; i++)
        n->perm[i] = (uint8_t)i;
    for (int i = 255; i > 0; i--) {
        int j = (int)(splitmix64(&s) % (uint64_t)(i + 1));
        uint8_t t = n->perm[i];
        n->perm[i] = n->perm[j];
        n->perm[j] = t;
    }
    for (int i = 0; i < 256; i++)
        n->perm[256 + i] = n->perm[i];
}

static inline float fade5(float t)
{
    return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

/* About -0.7..0.7, standard deviation NOISE_STD (measured). Coordinates must
 * be >= 0 (callers add a large positive offset). */
#define NOISE_STD 0.215f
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

static double smoothd(double e0, double e1, double x)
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

typedef struct {
    const char *name;
    uint64_t seed;
    int width, height, frames, fps_num, fps_den;
    /* camera */
    double cam_h, pitch_deg, yaw_deg, roll_deg, hfov_deg, cam_back; /* cam at (0, -cam_back, cam_h) */
    double lat_deg, lon_deg;
    /* beach */
    double y_break;       /* outer edge of the surf zone, m offshore (mean) */
    double break_wiggle;  /* alongshore variation of the breaker line, m */
    /* waves */
    double wave_c, wave_len, wave_dir_deg, wave_phase, swell_amp;
    /* currents */
    int n_rips;
    sy_rip rip[SY_MAX_RIPS];
    double feeder_frac;  /* feeder peak speed as a fraction of the rip peak */
    double drift_u, drift_v;
    double longshore;    /* peak longshore current in the surf zone, m/s (signed) */
    /* jitter */
    double jitter_px;
    /* the conditions of the later scenes; all 0 for the first six */
    int overcast;          /* overcast palette (sy_palette) */
    double shore_r;        /* curved: radius of the circular shoreline (a headland), m; 0 = straight */
    double shore_edge_deg; /* curved: shore-normal angle where the shoreline leaves the frame */
    double drift_rate[2];  /* drift: mean image drift, px/s (x right, y down) */
    double drift_var, drift_period, drift_phase; /* drift: relative rate variation, its period s, phase */
    int n_struct;
    sy_struct st[SY_MAX_STRUCT];
    int jetty_side;        /* jetty: the rip is on the +x (1) or -x (-1) side of the jetty */
    int fps_set;           /* --fps given */
} sy_scene;

typedef struct {
    double c[3];                       /* camera centre, world */
    double fwd[3], right[3], down[3];  /* unit vectors, world */
    double f, cx, cy;                  /* focal length and principal point, px */
} sy_camera;

static const char *const scene_names[] = {"one-rip", "two-rips", "no-rip", "jitter", "oblique", "nadir",
                                          "drift",   "high",     "overcast", "jetty", "curved"};
#define N_SCENES (int)(sizeof scene_names / sizeof scene_names[0])

static double jet_sigma(const sy_scene *s, const sy_rip *r, double y)
{
    (void)s;
    return r->sigma * (1.0 + 1.3 * smoothd(r->y_widen - 6.0, r->y_widen + 18.0, y));
}

/* Axis offset of the jet at distance y offshore, and its derivative. */
static double jet_axis(const sy_scene *s, const sy_rip *r, double y, double *dxdy)
{
    double L = s->y_break + 22.0;
    double t = y / L;
    if (t < 0.0)
        t = 0.0;
    if (t > 1.0)
        t = 1.0;
    if (dxdy)
        *dxdy = (y > 0.0 && y < L) ? r->bend * 2.0 * t / L : 0.0;
    return r->x0 + r->bend * t * t;
}

/* Along-jet profile: 0 on land, rising through the swash, 1 in the surf zone,
 * fading beyond the breakers; times sigma0/sigma (flux kept as it widens). */
static double jet_axis_speed_frac(const sy_scene *s, const sy_rip *r, double y)
{
    double g = smoothd(-3.0, 3.0, y) * (1.0 - smoothd(r->y_fade + 4.0, r->y_fade + 24.0, y));
    return g * r->sigma / jet_sigma(s, r, y);
}

/* Offshore speed of jet r at (x, y) as a fraction of its peak; its axis
 * direction slope in *dxdy. */
static double jet_frac(const sy_scene *s, const sy_rip *r, double x, double y, double *dxdy)
{
    double xc = jet_axis(s, r, y, dxdy);
    double sg = jet_sigma(s, r, y);
    double xi = (x - xc) / sg;
    return jet_axis_speed_frac(s, r, y) * exp(-0.5 * xi * xi);
}

/* Shore-following coordinates of ground point (x, y). Straight shore: the
 * ground frame itself (*th = 0, *n = y). Curved shore (a headland: the
 * shoreline is the circle of radius R about (0, -R), through the origin):
 * *th = atan2(x, y + R), the angle of the local shore normal from the ground
 * y axis (clockwise, toward +x), and *n = hypot(x, y + R) - R, the distance
 * from the shoreline (offshore positive). The local offshore unit vector is
 * (sin th, cos th), the alongshore one (cos th, -sin th); along the
 * shoreline the arc length is R th. */
static void shore_coords(const sy_scene *s, double x, double y, double *th, double *n)
{
    if (s->shore_r <= 0.0) {
        *th = 0.0;
        *n = y;
        return;
    }
    double R = s->shore_r;
    *th = atan2(x, y + R);
    *n = hypot(x, y + R) - R;
}

/* Alongshore coordinate of a point at angle th, n offshore, relative to rip
 * r and expressed like the straight shore's x: x0 + the distance along the
 * circle of radius R + n from the rip's normal line (so a jet keeps its width
 * in metres as it runs out along the local normal). */
static double rip_x(const sy_scene *s, const sy_rip *r, double x, double th, double n)
{
    if (s->shore_r <= 0.0)
        return x;
    return (s->shore_r + n) * (th - r->x0 / s->shore_r) + r->x0;
}

/* Ground point of rip r's coordinates (xr as from rip_x, n offshore). */
static void rip_to_ground(const sy_scene *s, const sy_rip *r, double xr, double n, double *x, double *y)
{
    if (s->shore_r <= 0.0) {
        *x = xr;
        *y = n;
        return;
    }
    double R = s->shore_r, th = r->x0 / R + (xr - r->x0) / (R + n);
    *x = (R + n) * sin(th);
    *y = (R + n) * cos(th) - R;
}

/* Distance from (x, y) to structure k (0 inside), m. */
static double struct_dist(const sy_struct *t, double x, double y)
{
    double dx = fmax(fmax(t->x0 - x, x - t->x1), 0.0), dy = fmax(fmax(t->y0 - y, y - t->y1), 0.0);
    return hypot(dx, dy);
}

/* Index of the structure covering (x, y), or -1. */
static int struct_at(const sy_scene *s, double x, double y)
{
    for (int k = 0; k < s->n_struct; k++)
        if (x >= s->st[k].x0 && x <= s->st[k].x1 && y >= s->st[k].y0 && y <= s->st[k].y1)
            return k;
    return -1;
}

/* The steady surface current at ground point (x, y), m/s; *rip_frac gets the
 * largest jet fraction (for the truth), *gap the breaking gap weight. The
 * terms are computed in shore-following coordinates (alongshore, offshore)
 * and turned into the ground frame (the identity for a straight shore).
 * Structures: no flow through them. Within 2 m of one every term is scaled
 * down smoothly to 0 at its edge (a wall), and on the far side of a jetty
 * from the rip the jet and its feeders are blocked until past its tip. */
static void current_at(const sy_scene *s, double x, double y, double *u, double *v, double *rip_frac,
                       double *gap)
{
    double uu = s->drift_u, vv = s->drift_v, rf = 0.0, gp = 0.0;
    double th, yy; /* shore normal angle and distance offshore (straight: 0, y) */
    shore_coords(s, x, y, &th, &yy);
    double block = 1.0, wall = 1.0;
    for (int k = 0; k < s->n_struct; k++) {
        const sy_struct *t = &s->st[k];
        wall = fmin(wall, smoothd(0.0, 2.0, struct_dist(t, x, y)));
        if (t->type == ST_JETTY) {
            /* a = distance across the jetty's centre line, positive on the rip's side */
            double a = s->jetty_side * (x - 0.5 * (t->x0 + t->x1));
            double hw = 0.5 * (t->x1 - t->x0);
            block = 1.0 - smoothd(0.0, hw, -a) * (1.0 - smoothd(t->y1, t->y1 + 10.0, y));
        }
    }
    for (int k = 0; k < s->n_rips; k++) {
        const sy_rip *r = &s->rip[k];
        double xr = rip_x(s, r, x, th, yy);
        double dxdy;
        double fr = jet_frac(s, r, xr, yy, &dxdy) * block;
        double vj = r->peak * fr;
        vv += vj;
        uu += vj * dxdy;
        if (fr > rf)
            rf = fr;
        /* feeders: alongshore toward the jet in the inner surf zone */
        double xi = (xr - r->x0) / (2.6 * r->sigma);
        double fx = xi * exp(0.5 * (1.0 - xi * xi)) * block;
        double hy = yy < -1.0 ? 0.0 : exp(-((yy - 0.2 * s->y_break) / (0.18 * s->y_break)) * ((yy - 0.2 * s->y_break) / (0.18 * s->y_break)));
        uu -= s->feeder_frac * r->peak * fx * hy;
        /* breaking gap over the channel, in the surf zone */
        double xg = (xr - jet_axis(s, r, yy, NULL)) / (1.3 * r->sigma);
        double g = exp(-xg * xg);
        if (g > gp)
            gp = g;
    }
    if (s->longshore != 0.0) {
        double yb = s->y_break;
        double prof = smoothd(-1.0, 5.0, yy) * exp(-((yy - 0.55 * yb) / (0.35 * yb)) * ((yy - 0.55 * yb) / (0.35 * yb)));
        uu += s->longshore * prof;
    }
    if (s->shore_r > 0.0) {
        /* (alongshore, offshore) -> ground: alongshore (cos th, -sin th), offshore (sin th, cos th) */
        double gu = uu * cos(th) + vv * sin(th), gv = -uu * sin(th) + vv * cos(th);
        uu = gu;
        vv = gv;
    }
    if (wall < 1.0) {
        uu *= wall;
        vv *= wall;
        rf *= wall;
    }
    *u = uu;
    *v = vv;
    if (rip_frac)
        *rip_frac = rf;
    if (gap)
        *gap = gp;
}

static int scene_index(const char *name)
{
    for (int i = 0; i < N_SCENES; i++)
        if (strcmp(name, scene_names[i]) == 0)
            return i;
    return -1;
}

static void camera_setup(sy_camera *c, const sy_scene *s);
static int ground_to_pixel(const sy_camera *c, double x, double y, double *u, double *v);

/* Curved shore: the angle (deg) of the shore normal where the shoreline
 * circle of radius R leaves the frame (first point outside, going from the
 * apex toward +x; the camera is symmetric about x = 0), 90 if it does not. */
static double shore_exit_deg(const sy_camera *c, int w, int h, double R)
{
    double lo = 0.0, hi = -1.0;
    for (double d = 0.05; d < 90.0; d += 0.05) {
        double th = d * SY_PI / 180.0, u, v;
        int out = ground_to_pixel(c, R * sin(th), R * cos(th) - R, &u, &v) || u > w - 1 || v > h - 1 ||
                  u < 0 || v < 0;
        if (out) {
            hi = d;
            break;
        }
        lo = d;
    }
    if (hi < 0.0)
        return 90.0;
    for (int it = 0; it < 40; it++) {
        double d = 0.5 * (lo + hi), th = d * SY_PI / 180.0, u, v;
        int out = ground_to_pixel(c, R * sin(th), R * cos(th) - R, &u, &v) || u > w - 1 || v > h - 1 ||
                  u < 0 || v < 0;
        if (out)
            hi = d;
        else
            lo = d;
    }
    return 0.5 * (lo + hi);
}

/* Fill the scene from its name and seed. Camera and size fields that the user
 * set (>= 0 / non-NaN) are kept. The first six scenes draw from one stream in
 * a fixed order; the later ones draw the same beach from it (so drift, high,
 * overcast, jetty and curved share one-rip's waves, breaker line, drift and
 * rip strength for a seed) and their own parameters from a second stream. */
static void scene_setup(sy_scene *s)
{
    uint64_t r = s->seed * 0x2545F4914F6CDD1Dull + 0x5EED;
    uint64_t r2 = s->seed * 0x9E3779B97F4A7C15ull + 0xC0DE;
    const char *nm = s->name;
    int nadir = strcmp(nm, "nadir") == 0;
    int high = strcmp(nm, "high") == 0, jetty = strcmp(nm, "jetty") == 0;
    int curved = strcmp(nm, "curved") == 0, drift = strcmp(nm, "drift") == 0;

    if (isnan(s->cam_h))
        s->cam_h = nadir ? 90.0 : (high ? 100.0 : (jetty ? 50.0 : 45.0));
    if (isnan(s->pitch_deg))
        s->pitch_deg = nadir ? -90.0 : (jetty ? -42.0 : -50.0);
    if (isnan(s->hfov_deg))
        s->hfov_deg = 70.0;
    if (high && !s->fps_set) {
        s->fps_num = 30;
        s->fps_den = 1;
    }
    if (isnan(s->cam_back)) {
        /* put the shoreline 30 % of the height below the centre of the frame
         * (row ~0.8 h), leaving a band of sand at the bottom; a = depression
         * angle of that row (> 90 deg: it looks back, the camera is offshore).
         * curved: the apex of the headland 20 % below the centre (row ~0.7 h),
         * the shore falling away toward the bottom corners. */
        double p = s->pitch_deg * SY_PI / 180.0;
        double f = (s->width / 2.0) / tan(s->hfov_deg * SY_PI / 360.0);
        double a = -p + atan(((curved ? 0.20 : 0.30) * s->height) / f);
        s->cam_back = s->cam_h * cos(a) / sin(a);
    }
    s->yaw_deg = 90.0; /* sea to the east */
    s->roll_deg = 0.0;
    s->lat_deg = 26.793436; /* Palm Beach, FL (the paper's first site) */
    s->lon_deg = -80.031638;

    s->y_break = rnd_range(&r, 36.0, 42.0);
    s->break_wiggle = rnd_range(&r, 2.0, 4.0);
    s->wave_c = rnd_range(&r, 3.6, 4.4);
    s->wave_len = rnd_range(&r, 26.0, 34.0);
    s->wave_phase = rnd01(&r);
    s->wave_dir_deg = 0.0;
    s->swell_amp = 0.10;
    s->feeder_frac = 0.40;
    double dang = rnd_range(&r, -20.0, 20.0) * SY_PI / 180.0; /* drift: near alongshore */
    double dsp = rnd_range(&r, 0.03, 0.07) * (rnd01(&r) < 0.5 ? -1.0 : 1.0);
    s->drift_u = dsp * cos(dang);
    s->drift_v = fabs(dsp) * sin(dang);
    s->longshore = 0.0;
    s->n_rips = 0;
    s->n_struct = 0;
    s->shore_r = 0.0;
    s->overcast = strcmp(nm, "overcast") == 0;
    if (s->overcast)
        s->swell_amp = 0.06; /* flat light: the swell shows less */

    double rx0 = rnd_range(&r, -8.0, 8.0);
    if (!strcmp(nm, "one-rip") || !strcmp(nm, "jitter") || nadir || drift || high || s->overcast || jetty ||
        curved) {
        s->n_rips = 1;
        s->rip[0].x0 = rx0;
    } else if (!strcmp(nm, "two-rips")) {
        s->n_rips = 2;
        s->rip[0].x0 = -24.0 + 0.5 * rx0;
        s->rip[1].x0 = 22.0 + 0.5 * rnd_range(&r, -8.0, 8.0);
    } else if (!strcmp(nm, "oblique")) {
        double sign = rnd01(&r) < 0.5 ? -1.0 : 1.0;
        s->wave_dir_deg = sign * rnd_range(&r, 20.0, 30.0);
        s->longshore = sign * rnd_range(&r, 0.55, 0.75); /* down-drift of the waves */
    }
    double jx = 0.0, jw = 0.0, jl = 0.0;
    if (jetty) {
        /* a jetty from the beach straight out to sea near the image centre;
         * a detached breakwater on its other side, beyond the surf zone */
        jx = rnd_range(&r2, -5.0, 5.0);
        jw = rnd_range(&r2, 4.0, 6.0);
        jl = rnd_range(&r2, 50.0, 70.0);
        s->jetty_side = rnd01(&r2) < 0.5 ? -1 : 1;
        sy_struct *t = &s->st[0];
        t->type = ST_JETTY;
        t->x0 = jx - 0.5 * jw;
        t->x1 = jx + 0.5 * jw;
        t->y0 = -6.0; /* its root on the beach */
        t->y1 = jl;
        double bl = rnd_range(&r2, 20.0, 30.0), bw = rnd_range(&r2, 4.0, 6.0);
        double bx = jx - s->jetty_side * rnd_range(&r2, 30.0, 40.0), by = rnd_range(&r2, 63.0, 72.0);
        t = &s->st[1];
        t->type = ST_BREAKWATER;
        t->x0 = bx - 0.5 * bl;
        t->x1 = bx + 0.5 * bl;
        t->y0 = by - 0.5 * bw;
        t->y1 = by + 0.5 * bw;
        s->n_struct = 2;
    }
    for (int k = 0; k < s->n_rips; k++) {
        sy_rip *p = &s->rip[k];
        p->peak = rnd_range(&r, 0.80, 1.00);
        p->sigma = rnd_range(&r, 6.5, 8.0);
        p->bend = rnd_range(&r, -6.0, 6.0);
        p->y_widen = s->y_break;
        p->y_fade = s->y_break;
        if (jetty) {
            /* structurally controlled: straight along the jetty, its axis one
             * sigma off the jetty's edge, widening and slowing past the tip */
            p->bend = 0.0;
            p->x0 = jx + s->jetty_side * (0.5 * jw + p->sigma);
            p->y_widen = jl + 6.0;
            p->y_fade = jl;
        }
        /* locate peak and head along the axis */
        double best = -1.0;
        double ymax = fmax(s->y_break, p->y_fade) + 60.0;
        p->y_peak = 0.0;
        p->y_head = 0.0;
        for (double y = 0.0; y < ymax; y += 0.05) {
            double fr = jet_axis_speed_frac(s, p, y);
            if (fr > best + 1e-12) {
                best = fr;
                p->y_peak = y;
            }
            if (fr >= RIP_TRUTH_FRACTION)
                p->y_head = y;
        }
        /* the plateau spans the surf zone: report its middle as the peak */
        double lo = -1.0, hi = -1.0;
        for (double y = 0.0; y < ymax; y += 0.05) {
            if (jet_axis_speed_frac(s, p, y) >= best - 1e-6) {
                if (lo < 0.0)
                    lo = y;
                hi = y;
            }
        }
        if (lo >= 0.0)
            p->y_peak = 0.5 * (lo + hi);
    }
    if (curved) {
        /* the radius that turns the shore normal by the drawn angle where the
         * shoreline leaves the frame (bisection: the exit angle falls as R grows) */
        s->shore_edge_deg = rnd_range(&r2, 22.0, 28.0);
        sy_camera c;
        camera_setup(&c, s);
        double lo = 5.0, hi = 1e5;
        for (int it = 0; it < 80; it++) {
            double R = sqrt(lo * hi);
            if (shore_exit_deg(&c, s->width, s->height, R) > s->shore_edge_deg)
                lo = R;
            else
                hi = R;
        }
        s->shore_r = sqrt(lo * hi);
        /* the rip where the shore normal is 6-14 deg off the image vertical;
         * x0 is its arc length along the shoreline from the apex */
        double th0 = rnd_range(&r2, 6.0, 14.0) * (rnd01(&r2) < 0.5 ? -1.0 : 1.0);
        s->rip[0].x0 = s->shore_r * th0 * SY_PI / 180.0;
    }
    if (drift) {
        /* the gimbal drifts: 1.1-1.7 px/s sideways, 0.15-0.35 px/s up or
         * down, the rate varying by 20-30 % over 6-9 s */
        s->drift_rate[0] = rnd_range(&r2, 1.1, 1.7) * (rnd01(&r2) < 0.5 ? -1.0 : 1.0);
        s->drift_rate[1] = rnd_range(&r2, 0.15, 0.35) * (rnd01(&r2) < 0.5 ? -1.0 : 1.0);
        s->drift_var = rnd_range(&r2, 0.2, 0.3);
        s->drift_period = rnd_range(&r2, 6.0, 9.0);
        s->drift_phase = rnd_range(&r2, 0.0, 2.0 * SY_PI);
    }
    if (!strcmp(nm, "jitter") && isnan(s->jitter_px))
        s->jitter_px = 1.5;
    if (drift && isnan(s->jitter_px))
        s->jitter_px = 0.5;
    if (isnan(s->jitter_px))
        s->jitter_px = 0.0;
}

/* ---- camera ------------------------------------------------------------ */

static void camera_setup(sy_camera *c, const sy_scene *s)
{
    double p = s->pitch_deg * SY_PI / 180.0, yw = s->yaw_deg * SY_PI / 180.0;
    double rl = s->roll_deg * SY_PI / 180.0;
    (void)yw; /* the world frame is aligned with the heading: y = offshore */
    c->c[0] = 0.0;
    c->c[1] = -s->cam_back;
    c->c[2] = s->cam_h;
    double fwd[3] = {0.0, cos(p), sin(p)};
    double up[3] = {0.0, -sin(p), cos(p)};
    double rt[3] = {1.0, 0.0, 0.0};
    /* roll: clockwise seen from behind the camera (the top goes right) */
    for (int i = 0; i < 3; i++) {
        double r2 = cos(rl) * rt[i] - sin(rl) * up[i];
        double u2 = sin(rl) * rt[i] + cos(rl) * up[i];
        c->fwd[i] = fwd[i];
        c->right[i] = r2;
        c->down[i] = -u2;
    }
    c->f = (s->width / 2.0) / tan(s->hfov_deg * SY_PI / 360.0);
    c->cx = (s->width - 1) / 2.0;
    c->cy = (s->height - 1) / 2.0;
}

/* Ray through pixel (u, v) meets z = 0: returns 0 and the ground point and
 * range, or -1 when the ray does not go down (sky). */
static int pixel_to_ground(const sy_camera *c, double u, double v, double *x, double *y, double *range)
{
    double d[3];
    for (int i = 0; i < 3; i++)
        d[i] = c->fwd[i] * c->f + c->right[i] * (u - c->cx) + c->down[i] * (v - c->cy);
    if (d[2] > -1e-9)
        return -1;
    double t = -c->c[2] / d[2];
    *x = c->c[0] + t * d[0];
    *y = c->c[1] + t * d[1];
    if (range)
        *range = t * sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return 0;
}

/* Ground point -> pixel; -1 when behind the camera. */
static int ground_to_pixel(const sy_camera *c, double x, double y, double *u, double *v)
{
    double d[3] = {x - c->c[0], y - c->c[1], -c->c[2]};
    double zc = d[0] * c->fwd[0] + d[1] * c->fwd[1] + d[2] * c->fwd[2];
    if (zc <= 1e-9)
        return -1;
    double xc = d[0] * c->right[0] + d[1] * c->right[1] + d[2] * c->right[2];
    double yc = d[0] * c->down[0] + d[1] * c->down[1] + d[2] * c->down[2];
    *u = c->cx + c->f * xc / zc;
    *v = c->cy + c->f * yc / zc;
    return 0;
}

/* Image displacement (px) of a ground point moving at (gu, gv) m/s over dt s. */
static double image_speed(const sy_camera *c, double x, double y, double gu, double gv, double dt)
{
    double u0, v0, u1, v1;
    if (ground_to_pixel(c, x, y, &u0, &v0) || ground_to_pixel(c, x + gu * dt, y + gv * dt, &u1, &v1))
        return 0.0;
    return hypot(u1 - u0, v1 - v0);
}

/* Ground area (m^2) seen by pixel (u, v): the quadrilateral of its corners on
 * the ground; 0 if a corner is sky. */
static double pixel_area(const sy_camera *c, int u, int v)
{
    static const double du[4] = {-0.5, 0.5, 0.5, -0.5}, dv[4] = {-0.5, -0.5, 0.5, 0.5};
    double x[4], y[4];
    for (int k = 0; k < 4; k++)
        if (pixel_to_ground(c, u + du[k], v + dv[k], &x[k], &y[k], NULL))
            return 0.0;
    double a = 0.0;
    for (int k = 0; k < 4; k++)
        a += x[k] * y[(k + 1) % 4] - x[(k + 1) % 4] * y[k];
    return 0.5 * fabs(a);
}

/* Ground-frame vector (dx alongshore, dy offshore) -> east, north. The ground
 * y axis is the heading yaw (clockwise from north): unit vector (sin yaw,
 * cos yaw) in (east, north); the x axis is to the right of the heading, the
 * heading turned 90 deg clockwise: (cos yaw, -sin yaw). So
 *     east  =  dx cos(yaw) + dy sin(yaw)
 *     north = -dx sin(yaw) + dy cos(yaw). */
static void ground_vec_to_en(const sy_scene *s, double dx, double dy, double *east, double *north)
{
    double yw = s->yaw_deg * SY_PI / 180.0;
    *east = dx * cos(yw) + dy * sin(yw);
    *north = -dx * sin(yw) + dy * cos(yw);
}

/* ---- colour ------------------------------------------------------------ */

static void hsv_to_rgb(double h, double s, double v, float out[3])
{
    h = fmod(h, 360.0);
    if (h < 0)
        h += 360.0;
    double c = v * s, hp = h / 60.0;
    double x = c * (1.0 - fabs(fmod(hp, 2.0) - 1.0));
    double r = 0, g = 0, b = 0;
    if (hp < 1) {
        r = c; g = x;
    } else if (hp < 2) {
        r = x; g = c;
    } else if (hp < 3) {
        g = c; b = x;
    } else if (hp < 4) {
        g = x; b = c;
    } else if (hp < 5) {
        r = x; b = c;
    } else {
        r = c; b = x;
    }
    double m = v - c;
    out[0] = (float)(r + m);
    out[1] = (float)(g + m);
    out[2] = (float)(b + m);
}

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
 * bounds them). */
typedef struct {
    double sky_h, sky_s, sky_ds, sky_v;           /* sky: hue, saturation at the top (+ ds at the bottom), value */
    double haze_h, haze_s, haze_v, haze_range;    /* what distance fades to, and the e-folding range, m */
    double sand_h, sand_s, sand_wet_s, sand_v, sand_tex, sand_wet_dark;
    double water_h, water_dh, water_s, water_ds, water_v, water_dv; /* shallow value, + d* * depth proxy */
    double far_h, far_s, far_v;                   /* far water, drawn flat */
    double channel_dark;                          /* darkening over a rip channel */
    float foam[3];                                /* foam colour, RGB */
    float tex_gain;                               /* water brightness per unit texture std */
} sy_palette;

static const sy_palette palette_clear = {
    208.0, 0.10, 0.06, 0.86, 208.0, 0.12, 0.86, 2500.0,
    40.0, 0.36, 0.08, 0.83, 0.035, 0.32,
    176.0, 16.0, 0.50, 0.14, 0.53, -0.12,
    192.0, 0.64, 0.41, 0.12,
    {0.92f, 0.94f, 0.93f}, TEX_GAIN,
};

static const sy_palette palette_overcast = {
    210.0, 0.03, 0.01, 0.80, 210.0, 0.03, 0.78, 900.0,
    36.0, 0.175, 0.01, 0.63, 0.03, 0.14,
    150.0, 28.0, 0.095, 0.01, 0.47, 0.03,
    195.0, 0.10, 0.55, 0.06,
    {0.80f, 0.82f, 0.85f}, 0.06f,
};

/* ---- per-pixel precomputation ------------------------------------------ */

/* PX_FAR: water so far away (a pixel covers > 0.4 swell wavelengths) that it is drawn flat */
enum { PX_SKY = 0, PX_SAND = 1, PX_WATER = 2, PX_FAR = 3, PX_STRUCT = 4 };

typedef struct {
    int w, h, n;
    int ox, oy;            /* field pixel (u, v) is camera pixel (u + ox, v + oy) */
    uint8_t *kind;
    float *gx, *gy;        /* ground point, m */
    float *cu, *cv;        /* current, m/s */
    float *ofade[4];       /* fade of each noise octave with the footprint (anti-aliasing) */
    float *base;           /* 3 per pixel: water colour before modulation, or final land/sky colour */
    float *foam_a;         /* breaking-foam amplitude */
    float *streak;         /* foam streaks carried by the rip */
    float *swash;          /* foam line at the water's edge */
    float *wphase;         /* swell phase at t = 0, cycles */
    float *front_w;        /* width of the bore front in time, s */
    uint8_t *truth_rip, *truth_water, *truth_struct;
    uint8_t *sid;          /* structure index + 1 on structure pixels, else 0 */
    float *rip_frac;
} sy_field;

static void *xcalloc(size_t n, size_t sz, int *ok)
{
    void *p = calloc(n ? n : 1, sz);
    if (!p)
        *ok = 0;
    return p;
}

static int field_alloc(sy_field *F, int w, int h)
{
    int ok = 1;
    size_t n = (size_t)w * (size_t)h;
    F->w = w;
    F->h = h;
    F->n = (int)n;
    F->kind = xcalloc(n, 1, &ok);
    F->gx = xcalloc(n, sizeof(float), &ok);
    F->gy = xcalloc(n, sizeof(float), &ok);
    F->cu = xcalloc(n, sizeof(float), &ok);
    F->cv = xcalloc(n, sizeof(float), &ok);
    for (int k = 0; k < 4; k++)
        F->ofade[k] = xcalloc(n, sizeof(float), &ok);
    F->base = xcalloc(3 * n, sizeof(float), &ok);
    F->foam_a = xcalloc(n, sizeof(float), &ok);
    F->streak = xcalloc(n, sizeof(float), &ok);
    F->swash = xcalloc(n, sizeof(float), &ok);
    F->wphase = xcalloc(n, sizeof(float), &ok);
    F->front_w = xcalloc(n, sizeof(float), &ok);
    F->truth_rip = xcalloc(n, 1, &ok);
    F->truth_water = xcalloc(n, 1, &ok);
    F->truth_struct = xcalloc(n, 1, &ok);
    F->sid = xcalloc(n, 1, &ok);
    F->rip_frac = xcalloc(n, sizeof(float), &ok);
    return ok ? RW_OK : RW_ENOMEM;
}

static void field_free(sy_field *F)
{
    free(F->kind); free(F->gx); free(F->gy); free(F->cu); free(F->cv); for (int k = 0; k < 4; k++) free(F->ofade[k]);
    free(F->base); free(F->foam_a); free(F->streak); free(F->swash); free(F->wphase); free(F->front_w);
    free(F->truth_rip); free(F->truth_water); free(F->truth_struct); free(F->sid); free(F->rip_frac);
}

/* Noise octave spacings (m) of the water texture; the sand uses its own. */
static const float oct_m[4] = {6.0f, 3.0f, 1.5f, 0.75f};
#define NOISE_BIAS 4096.0f /* keeps lattice coordinates positive */

/* Fine octaves fade out where a pixel covers more than ~1/2.5 of a cell. */
static float octave_fade(float cell_m, float foot_m)
{
    return 1.0f - smooth01(0.25f * cell_m, 0.5f * cell_m, foot_m);
}

static const sy_palette *scene_palette(const sy_scene *s)
{
    return s->overcast ? &palette_overcast : &palette_clear;
}

/* Colour of structure k at ground (x, y): a concrete jetty (light grey,
 * slab joints across it every 3 m, darker weathered edges) or a rubble-mound
 * breakwater (grey-brown armour stones of 1-2.5 m, darker wet toe). */
static void struct_colour(const sy_scene *s, const sy_struct *t, const sy_noise *nz, double x, double y,
                          float foot, float out[3])
{
    float fx = (float)x + NOISE_BIAS, fy = (float)y + NOISE_BIAS;
    double edge = fmin(fmin(x - t->x0, t->x1 - x), fmin(y - t->y0, t->y1 - y)); /* m inside */
    double dim = s->overcast ? 0.93 : 1.0;
    if (t->type == ST_JETTY) {
        float n = 0.5f * noise2(nz, fx / 0.9f + 301.0f, fy / 0.9f + 17.0f) * octave_fade(0.9f, foot) +
                  0.5f * noise2(nz, fx / 4.0f + 83.0f, fy / 4.0f + 211.0f);
        double j = fmod(y - t->y0, 3.0);
        double joint = (j < 0.12 || j > 2.88) ? 0.88 : 1.0;
        double v = (0.66 + 0.05 * n / NOISE_STD) * joint * (1.0 - 0.18 * (1.0 - smoothd(0.0, 0.5, edge)));
        hsv_to_rgb(35.0, 0.05, v * dim, out);
    } else {
        float n = 0.6f * noise2(nz, fx / 2.5f + 57.0f, fy / 2.5f + 401.0f) +
                  0.4f * noise2(nz, fx / 1.2f + 91.0f, fy / 1.2f + 33.0f) * octave_fade(1.2f, foot);
        double v = (0.50 + 0.16 * n / NOISE_STD) * (1.0 - 0.30 * (1.0 - smoothd(0.0, 1.0, edge)));
        hsv_to_rgb(30.0, 0.12, fmax(0.15, v) * dim, out);
    }
}

static void field_build(sy_field *F, const sy_scene *s, const sy_camera *c, const sy_noise *nz)
{
    const sy_palette *P = scene_palette(s);
    const double dir = s->wave_dir_deg * SY_PI / 180.0;
    const double dx = sin(dir), dy = -cos(dir); /* propagation: onshore (+ alongshore) */
    float sky[3];
    for (int v = 0; v < F->h; v++) {
        for (int u = 0; u < F->w; u++) {
            int i = v * F->w + u;
            double cu_ = u + F->ox, cv_ = v + F->oy; /* camera pixel */
            double x, y, rg;
            if (pixel_to_ground(c, cu_, cv_, &x, &y, &rg)) {
                F->kind[i] = PX_SKY;
                hsv_to_rgb(P->sky_h, P->sky_s + P->sky_ds * (v + F->oy) / (double)s->height, P->sky_v, sky);
                memcpy(F->base + 3 * i, sky, sizeof sky);
                continue;
            }
            /* footprint: ground distance to the neighbouring pixels */
            double xa, ya, xb, yb;
            int du = u + 1 < F->w ? 1 : -1, dv = v + 1 < F->h ? 1 : -1;
            double foot = 1e3;
            if (!pixel_to_ground(c, cu_ + du, cv_, &xa, &ya, NULL) && !pixel_to_ground(c, cu_, cv_ + dv, &xb, &yb, NULL))
                foot = fmax(hypot(xa - x, ya - y), hypot(xb - x, yb - y));
            F->gx[i] = (float)x;
            F->gy[i] = (float)y;
            for (int k = 0; k < 4; k++)
                F->ofade[k][i] = octave_fade(oct_m[k], (float)foot);
            float haze = (float)(1.0 - exp(-rg / P->haze_range));
            hsv_to_rgb(P->haze_h, P->haze_s, P->haze_v, sky);
            float *b = F->base + 3 * i;
            float fx = (float)x + NOISE_BIAS, fy = (float)y + NOISE_BIAS;
            /* shore-following coordinates: sx alongshore, sy offshore (the
             * ground x, y for a straight shore) */
            double th, sy;
            shore_coords(s, x, y, &th, &sy);
            double sx = s->shore_r > 0.0 ? s->shore_r * th : x;
            float fsx = (float)sx + NOISE_BIAS;
            int sk = s->n_struct ? struct_at(s, x, y) : -1;
            if (sk >= 0) {
                F->kind[i] = PX_STRUCT;
                F->truth_struct[i] = 255;
                F->sid[i] = (uint8_t)(sk + 1);
                struct_colour(s, &s->st[sk], nz, x, y, (float)foot, b);
            } else if (sy < 0.0) {
                /* sand: static texture, darker wet band at the water line */
                F->kind[i] = PX_SAND;
                float t = 0.0f;
                t += 0.50f * noise2(nz, fx / 5.0f + 11.0f, fy / 5.0f + 3.0f);
                t += 0.50f * noise2(nz, fx / 1.2f + 37.0f, fy / 1.2f + 71.0f) * octave_fade(1.2f, (float)foot);
                t += 0.45f * noise2(nz, fx / 0.6f + 5.0f, fy / 0.6f + 91.0f) * octave_fade(0.6f, (float)foot);
                t += 0.35f * noise2(nz, fx / 0.3f + 53.0f, fy / 0.3f + 13.0f) * octave_fade(0.3f, (float)foot);
                t /= 0.9f * NOISE_STD * 1.8f;
                /* wet band: darkest at the water, a fairly sharp edge ~3.5 m up
                 * the beach where the last swash reached */
                double wet = (1.0 - smoothd(3.0, 3.8, -sy)) * (0.75 + 0.25 * (1.0 - smoothd(0.0, 3.5, -sy)));
                double hue = P->sand_h + 3.0 * noise2(nz, fx / 23.0f + 7.0f, fy / 23.0f + 7.0f) / NOISE_STD * 0.3;
                double sat = P->sand_s + P->sand_wet_s * wet;
                double val = (P->sand_v + P->sand_tex * t) * (1.0 - P->sand_wet_dark * wet);
                hsv_to_rgb(hue, sat, val, b);
            } else if (foot > 0.4 * s->wave_len || rg > 3000.0) {
                F->kind[i] = PX_FAR;
                F->truth_water[i] = 255;
                hsv_to_rgb(P->far_h, P->far_s, P->far_v, b);
            } else {
                F->kind[i] = PX_WATER;
                F->truth_water[i] = 255;
                double cu, cv, rf, gap;
                current_at(s, x, y, &cu, &cv, &rf, &gap);
                F->cu[i] = (float)cu;
                F->cv[i] = (float)cv;
                F->rip_frac[i] = (float)rf;
                if (rf >= RIP_TRUTH_FRACTION)
                    F->truth_rip[i] = 255;
                /* depth proxy: greener and lighter in the shallows */
                double deep = smoothd(0.0, 60.0, sy);
                double hue = P->water_h + P->water_dh * deep;
                double sat = P->water_s + P->water_ds * deep;
                double val = P->water_v + P->water_dv * deep;
                val *= 1.0 - P->channel_dark * rf * (1.0 - smoothd(s->y_break, s->y_break + 15.0, sy)); /* channel */
                hsv_to_rgb(hue, sat, val, b);
                /* swell phase: crests move along (dx, dy); on a curved shore
                 * they follow the shoreline (refracted: shore-normal everywhere) */
                /* crests wander a little alongshore and lag over the rip (wave-current
                 * interaction), so bores are not ruler-straight */
                double lin = s->shore_r > 0.0 ? -sy : dx * x + dy * y;
                F->wphase[i] = (float)(-(lin) / s->wave_len + s->wave_phase +
                                       0.035 * noise2(nz, fx / 45.0f + 61.0f, fy / 45.0f + 5.0f) / NOISE_STD +
                                       0.04 * rf);
                /* breaking: inside the (wiggly) breaker line, less in rip channels */
                double yb = s->y_break + s->break_wiggle * noise2(nz, fsx / 40.0f + 3.0f, 19.5f) / (2.0 * NOISE_STD);
                double brk = smoothd(yb + 1.0, yb - 6.0, sy);
                brk *= 0.70 + 0.30 * smoothd(0.0, yb, sy);
                brk *= 0.75 + 0.25 * (0.5 + noise2(nz, fx / 15.0f + 29.0f, fy / 15.0f + 31.0f) / (2.0 * NOISE_STD));
                brk *= 1.0 - 0.85 * gap;
                F->foam_a[i] = (float)fmax(0.0, brk);
                /* foam streaks drifting out with the jet, from the breakers to the head */
                F->streak[i] = (float)(0.35 * rf * smoothd(0.4 * s->y_break, s->y_break, sy));
                F->swash[i] = (float)(0.55 * (1.0 - smoothd(0.2, 1.6, sy)));
                /* white water where the swell washes against a structure */
                for (int k = 0; k < s->n_struct; k++) {
                    double d = struct_dist(&s->st[k], x, y);
                    if (d < 2.0)
                        F->swash[i] = (float)fmax(F->swash[i], 0.45 * (1.0 - smoothd(0.2, 1.8, d)));
                }
                F->front_w[i] = (float)fmax(0.12, 1.5 * foot / s->wave_c);
            }
            for (int k = 0; k < 3; k++)
                b[k] = b[k] * (1.0f - haze) + sky[k] * haze;
        }
    }
}

/* ---- rendering --------------------------------------------------------- */

typedef struct {
    float w[2];      /* crossfade weights */
    float tau[2];    /* advection time of each copy, s */
    float ox[2], oy[2]; /* noise offsets of each copy's current period, m */
    float norm;      /* 1 / sqrt(w0^2 + w1^2) */
} sy_adv;

static void advection_phase(sy_adv *a, double t, uint64_t seed)
{
    for (int k = 0; k < 2; k++) {
        double ph = t / TEX_PERIOD_S + 0.5 * k;
        double cyc = floor(ph);
        double fr = ph - cyc;
        a->w[k] = (float)(1.0 - fabs(2.0 * fr - 1.0));
        a->tau[k] = (float)((fr - 0.5) * TEX_PERIOD_S);
        uint64_t h = hash3(seed, (uint64_t)(int64_t)cyc, (uint64_t)k + 1);
        a->ox[k] = (float)((h >> 40) % 1500u) + (float)((h >> 8) & 0xff) / 256.0f;
        a->oy[k] = (float)((h >> 20) % 1500u) + (float)(h & 0xff) / 256.0f;
    }
    a->norm = 1.0f / sqrtf(a->w[0] * a->w[0] + a->w[1] * a->w[1]);
}

/* Texture T (std ~1) and coarse foam patchiness C (std ~1) at pixel i. */
static inline void water_texture(const sy_field *F, int i, const sy_adv *a, const sy_noise *nz, float *T,
                                 float *C)
{
    float t = 0.0f, cc = 0.0f;
    float w0 = F->ofade[0][i], w1 = F->ofade[1][i], w2 = F->ofade[2][i], w3 = F->ofade[3][i];
    for (int k = 0; k < 2; k++) {
        if (a->w[k] <= 1e-5f)
            continue;
        float px = F->gx[i] - F->cu[i] * a->tau[k] + a->ox[k] + NOISE_BIAS;
        float py = F->gy[i] - F->cv[i] * a->tau[k] + a->oy[k] + NOISE_BIAS;
        float n0 = w0 * noise2(nz, px * (1.0f / 6.0f), py * (1.0f / 6.0f));
        float n1 = w1 * noise2(nz, px * (1.0f / 3.0f) + 101.3f, py * (1.0f / 3.0f) + 47.9f);
        float tk = 0.35f * n0 + 0.60f * n1;
        if (w2 > 0.0f)
            tk += 0.55f * w2 * noise2(nz, px * (1.0f / 1.5f) + 13.7f, py * (1.0f / 1.5f) + 211.1f);
        if (w3 > 0.0f)
            tk += 0.30f * w3 * noise2(nz, px * (1.0f / 0.75f) + 177.2f, py * (1.0f / 0.75f) + 9.4f);
        t += a->w[k] * tk;
        cc += a->w[k] * (n0 + 0.5f * n1);
    }
    /* std of 0.35 n0 + 0.6 n1 + 0.55 n2 + 0.3 n3 = NOISE_STD * 0.9354 */
    *T = t * a->norm * (1.0f / (NOISE_STD * 0.9354f));
    *C = cc * a->norm * (1.0f / (NOISE_STD * 1.1180f));
}

static void render_frame(const sy_field *F, const sy_scene *s, const sy_noise *nz, int frame, float *rgb)
{
    double t = (double)frame * s->fps_den / s->fps_num;
    double tw = s->wave_len / s->wave_c; /* swell period */
    float sw = (float)fmod(t / tw, 1024.0);
    float twf = (float)tw;
    sy_adv a;
    advection_phase(&a, t, s->seed);
    const sy_palette *P = scene_palette(s);
    const float *foam_rgb = P->foam;
    const float tg = P->tex_gain;
    const float amp = (float)s->swell_amp;
    uint64_t ns = hash3(s->seed, (uint64_t)frame, 0x6E6F6973ull);
    for (int i = 0; i < F->n; i++) {
        const float *b = F->base + 3 * i;
        float *o = rgb + 3 * i;
        /* sensor noise: sum of three uniforms, same on R, G, B (luma-like) */
        /* one stream over the pixels; a field with a margin (drift) keys the
         * noise by camera pixel instead, so a frame does not depend on the
         * margin (which grows with the clip's length) */
        uint64_t r = (F->ox | F->oy) ? hash3(ns, (uint64_t)(int64_t)(i % F->w + F->ox),
                                             (uint64_t)(int64_t)(i / F->w + F->oy))
                                     : splitmix64(&ns);
        float e = ((float)(r & 0xffff) + (float)((r >> 16) & 0xffff) + (float)((r >> 32) & 0xffff)) *
                      (1.0f / 65536.0f) - 1.5f;
        e *= SENSOR_NOISE * 2.0f; /* std of the sum is 0.5 */
        if (F->kind[i] != PX_WATER) {
            o[0] = b[0] + e;
            o[1] = b[1] + e;
            o[2] = b[2] + e;
            continue;
        }
        float T, C;
        water_texture(F, i, &a, nz, &T, &C);
        float ph = F->wphase[i] + sw;
        float fr = ph - floorf(ph);
        float cb = 0.5f + 0.5f * cosf(2.0f * (float)SY_PI * fr);
        float swell = 1.0f + amp * (cb * cb * cb - 0.3125f);
        float m = (1.0f + tg * T) * swell;
        float alpha = 0.0f;
        float patch = smooth01(-0.5f, 0.7f, C);
        if (F->foam_a[i] > 0.0f) {
            float sec = fr * twf; /* time since the last crest passed, s */
            float front = smooth01(0.0f, F->front_w[i], sec) * (1.0f - smooth01(0.6f, 2.0f, sec));
            float resid = 0.80f * expf(-sec * (1.0f / 2.2f)) * patch;
            alpha = F->foam_a[i] * (front * (0.7f + 0.3f * patch) + resid);
        }
        if (F->streak[i] > 0.0f)
            alpha += F->streak[i] * smooth01(0.2f, 1.4f, C);
        if (F->swash[i] > 0.0f)
            alpha += F->swash[i] * (0.4f + 0.6f * patch);
        alpha = alpha > 1.0f ? 1.0f : alpha;
        float fm = 1.0f + 0.03f * T;
        for (int k = 0; k < 3; k++)
            o[k] = (b[k] * m) * (1.0f - alpha) + foam_rgb[k] * fm * alpha + e;
    }
}

/* Shift the image by (-dx, -dy): out(u, v) = in(u + dx, v + dy), bilinear,
 * edges clamped. */
static void shift_image(const float *in, float *out, int w, int h, double dx, double dy)
{
    for (int v = 0; v < h; v++) {
        double sv = v + dy;
        if (sv < 0)
            sv = 0;
        if (sv > h - 1)
            sv = h - 1;
        int v0 = (int)sv;
        int v1 = v0 + 1 < h ? v0 + 1 : v0;
        float fy = (float)(sv - v0);
        for (int u = 0; u < w; u++) {
            double su = u + dx;
            if (su < 0)
                su = 0;
            if (su > w - 1)
                su = w - 1;
            int u0 = (int)su;
            int u1 = u0 + 1 < w ? u0 + 1 : u0;
            float fx = (float)(su - u0);
            const float *p00 = in + 3 * (v0 * w + u0), *p01 = in + 3 * (v0 * w + u1);
            const float *p10 = in + 3 * (v1 * w + u0), *p11 = in + 3 * (v1 * w + u1);
            float *o = out + 3 * (v * w + u);
            for (int k = 0; k < 3; k++) {
                float a = p00[k] + fx * (p01[k] - p00[k]);
                float b = p10[k] + fx * (p11[k] - p10[k]);
                o[k] = a + fy * (b - a);
            }
        }
    }
}

/* The window of a larger rendered image: out(u, v) = in(u + m + dx, v + m + dy),
 * bilinear; the caller makes the margin m > |dx| + 1, |dy| + 1, so every
 * sample is inside (no clamped border: the camera really moved). */
static void crop_image(const float *in, int bw, int bh, int m, float *out, int w, int h, double dx, double dy)
{
    (void)bh;
    double sv0 = m + dy, su0 = m + dx;
    int v0b = (int)floor(sv0), u0b = (int)floor(su0);
    float fy = (float)(sv0 - v0b), fx = (float)(su0 - u0b);
    for (int v = 0; v < h; v++) {
        const float *r0 = in + 3 * ((size_t)(v + v0b) * bw + u0b), *r1 = r0 + 3 * (size_t)bw;
        float *o = out + 3 * (size_t)v * w;
        for (int u = 0; u < w; u++)
            for (int k = 0; k < 3; k++) {
                float a = r0[3 * u + k] + fx * (r0[3 * u + 3 + k] - r0[3 * u + k]);
                float b = r1[3 * u + k] + fx * (r1[3 * u + 3 + k] - r1[3 * u + k]);
                o[3 * u + k] = a + fy * (b - a);
            }
    }
}

/* drift: the image offset (px) the gimbal drift has accumulated t s into the
 * clip: rate * integral of (1 + var sin(2 pi t'/T + phase)) dt' from 0. */
static void drift_offset(const sy_scene *s, double t, double *dx, double *dy)
{
    double w = 2.0 * SY_PI / s->drift_period;
    double g = t + s->drift_var / w * (cos(s->drift_phase) - cos(w * t + s->drift_phase));
    *dx = s->drift_rate[0] * g;
    *dy = s->drift_rate[1] * g;
}

static inline uint8_t clamp_u8(float v, int lo, int hi)
{
    long r = lrintf(v);
    return (uint8_t)(r < lo ? lo : (r > hi ? hi : r));
}

/* RGB (0..1) -> BT.601 studio-range Y'CbCr 4:2:0; chroma from the RGB mean of
 * each 2x2 block (clamped at odd edges). */
static void rgb_to_yuv420(const float *rgb, int w, int h, uint8_t *y, uint8_t *cb, uint8_t *cr)
{
    for (int i = 0; i < w * h; i++) {
        const float *p = rgb + 3 * i;
        y[i] = clamp_u8(16.0f + 65.481f * p[0] + 128.553f * p[1] + 24.966f * p[2], 16, 235);
    }
    int cw = (w + 1) / 2, ch = (h + 1) / 2;
    for (int j = 0; j < ch; j++) {
        int v0 = 2 * j, v1 = 2 * j + 1 < h ? 2 * j + 1 : 2 * j;
        for (int i = 0; i < cw; i++) {
            int u0 = 2 * i, u1 = 2 * i + 1 < w ? 2 * i + 1 : 2 * i;
            float m[3];
            for (int k = 0; k < 3; k++)
                m[k] = 0.25f * (rgb[3 * (v0 * w + u0) + k] + rgb[3 * (v0 * w + u1) + k] +
                                rgb[3 * (v1 * w + u0) + k] + rgb[3 * (v1 * w + u1) + k]);
            cb[j * cw + i] = clamp_u8(128.0f - 37.797f * m[0] - 74.203f * m[1] + 112.0f * m[2], 16, 240);
            cr[j * cw + i] = clamp_u8(128.0f + 112.0f * m[0] - 93.786f * m[1] - 18.214f * m[2], 16, 240);
        }
    }
}

/* ---- text outputs ------------------------------------------------------ */

typedef struct {
    char *d;
    size_t len, cap;
    int failed;
} sy_buf;

static void bprintf(sy_buf *b, const char *fmt, ...)
{
    if (b->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = b->cap - b->len;
        int n = vsnprintf(b->d ? b->d + b->len : NULL, b->d ? room : 0, fmt, ap);
        va_end(ap);
        if (n < 0) {
            b->failed = 1;
            return;
        }
        if (b->d && (size_t)n < room) {
            b->len += (size_t)n;
            return;
        }
        size_t nc = (b->cap ? b->cap * 2 : 4096) + (size_t)n;
        char *nd = realloc(b->d, nc);
        if (!nd) {
            b->failed = 1;
            return;
        }
        b->d = nd;
        b->cap = nc;
    }
}

static void json_point(sy_buf *b, const sy_camera *c, const char *key, double x, double y)
{
    double u = -1, v = -1;
    ground_to_pixel(c, x, y, &u, &v);
    bprintf(b, "\"%s\": {\"ground_m\": [%.3f, %.3f], \"pixel\": [%.2f, %.2f]}", key, x, y, u, v);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct {
    double gsd_across, gsd_along;   /* m/px at the image centre */
    double centre_x, centre_y;      /* ground point at the image centre */
    double render_s;
} sy_stats;

/* The camera's motion over the clip. */
typedef struct {
    const double *off;    /* per frame: the global image offset (dx, dy) applied, px */
    const double *jit;    /* per frame: its jitter part (drift: relative to frame 0) */
    const double *gimbal; /* drift: per frame the gimbal yaw and pitch logged, deg; else NULL */
    int margin;           /* drift: px rendered around the frame for the crop */
} sy_motion;

/* drift: the gimbal yaw and pitch (deg) of a camera turned, without roll, to
 * look along the frame-0 camera's ray through pixel (cx + dx, cy + dy), so that
 * the centre of the new frame shows what frame 0 showed there. For a pure
 * translation of the image this is exact at the image centre only: a real
 * yaw of a tilted camera also turns the image a little about its centre. */
static void gimbal_for_offset(const sy_scene *s, const sy_camera *c, double dx, double dy, double *yaw,
                              double *pitch)
{
    double d[3];
    for (int i = 0; i < 3; i++)
        d[i] = c->fwd[i] * c->f + c->right[i] * dx + c->down[i] * dy;
    *yaw = s->yaw_deg + atan2(d[0], d[1]) * 180.0 / SY_PI;
    *pitch = atan2(d[2], hypot(d[0], d[1])) * 180.0 / SY_PI;
}

static void write_scene_json(sy_buf *b, const sy_scene *s, const sy_camera *c, const sy_field *F,
                             const sy_motion *mo, const sy_stats *st)
{
    const double *jit = mo->jit;
    double dt = (double)s->fps_den / s->fps_num;
    long water = 0, riptot = 0, sand = 0, sky = 0, strc = 0;
    for (int i = 0; i < F->n; i++) {
        strc += F->kind[i] == PX_STRUCT;
        water += F->kind[i] == PX_WATER;
        sand += F->kind[i] == PX_SAND;
        sky += F->kind[i] == PX_SKY;
        riptot += F->truth_rip[i] != 0;
    }
    bprintf(b, "{\n  \"generator\": \"ripwatch-synth\",\n  \"scene\": \"%s\",\n  \"seed\": %llu,\n", s->name,
            (unsigned long long)s->seed);
    bprintf(b, "  \"width\": %d,\n  \"height\": %d,\n  \"frames\": %d,\n  \"fps\": %.6f,\n  \"fps_num\": %d,\n  \"fps_den\": %d,\n",
            s->width, s->height, s->frames, (double)s->fps_num / s->fps_den, s->fps_num, s->fps_den);
    bprintf(b, "  \"frame_format\": \"y4m C420mpeg2, BT.601 studio range (Y 16..235); chroma = mean of each 2x2 RGB block\",\n");
    bprintf(b, "  \"ground_frame\": \"flat plane z = 0 at sea level; x alongshore (image right), y offshore (along the camera heading yaw_deg), metres; shoreline y = 0; origin: the shoreline point straight ahead of the camera\",\n");
    bprintf(b, "  \"pose_convention\": \"yaw_deg: heading of the optical axis, clockwise from true north; pitch_deg: optical axis above the horizon (-90 = straight down); roll_deg: about the optical axis, clockwise seen from behind; pinhole, no distortion, f = (width/2)/tan(hfov/2), pixel (0,0) = centre of the top-left pixel\",\n");
    bprintf(b, "  \"camera\": {\"height_m\": %.3f, \"pitch_deg\": %.3f, \"yaw_deg\": %.3f, \"roll_deg\": %.3f, \"hfov_deg\": %.3f, \"focal_px\": %.4f, \"ground_m\": [%.3f, %.3f], \"lat_deg\": %.7f, \"lon_deg\": %.7f},\n",
            s->cam_h, s->pitch_deg, s->yaw_deg, s->roll_deg, s->hfov_deg, c->f, c->c[0], c->c[1], s->lat_deg, s->lon_deg);
    bprintf(b, "  \"gsd_m_per_px\": %.5f,\n  \"gsd_along_m_per_px\": %.5f,\n  \"image_centre_ground_m\": [%.3f, %.3f],\n",
            st->gsd_across, st->gsd_along, st->centre_x, st->centre_y);
    bprintf(b, "  \"enu_frame\": \"metres east and north of the camera nadir (the ground point below the camera, at lat_deg/lon_deg), on the flat ground plane: east = dx cos(yaw) + dy sin(yaw), north = -dx sin(yaw) + dy cos(yaw) with (dx, dy) the ground-frame offset from the nadir; headings in degrees clockwise from north\",\n");
    bprintf(b, "  \"nadir_ground_m\": [%.3f, %.3f],\n  \"nadir_enu_m\": [0.0, 0.0],\n", c->c[0], c->c[1]);
    bprintf(b, "  \"srt\": {\"file\": \"video.srt\", \"blocks\": %d, \"rel_alt_m\": %.4f, \"abs_alt_m\": %.4f, \"water_level_in_abs_alt_datum_m\": 10.0, \"note\": \"DJI bracket style, one block per frame, FrameCnt = frame + 1; rel_alt = height above the water (take-off at the water level: takeoff_height_m = 0); abs_alt = rel_alt + 10; gimbal angles = the pose\"},\n",
            s->frames, s->cam_h, s->cam_h + 10.0);
    double su, sv;
    if (ground_to_pixel(c, 0.0, 0.0, &su, &sv))
        sv = -1;
    if (s->shore_r > 0.0) {
        double R = s->shore_r, te = s->shore_edge_deg * SY_PI / 180.0, eu[2] = {-1, -1}, ev[2] = {-1, -1};
        for (int k = 0; k < 2; k++)
            ground_to_pixel(c, (k ? 1.0 : -1.0) * R * sin(te), R * cos(te) - R, &eu[k], &ev[k]);
        bprintf(b, "  \"shoreline\": {\"type\": \"circular\", \"shape\": \"headland\", \"radius_m\": %.3f, \"centre_ground_m\": [0.0, %.3f], \"apex_ground_m\": [0.0, 0.0], "
                   "\"pixel_row_at_centre_column\": %.2f, \"normal_angle_at_frame_edges_deg\": %.3f, \"frame_exit_pixels\": [[%.2f, %.2f], [%.2f, %.2f]], "
                   "\"note\": \"shoreline: x^2 + (y + R)^2 = R^2; shore-following coordinates: arc length s = R atan2(x, y + R) from the apex, distance offshore n = hypot(x, y + R) - R; the shore normal at s points atan2(x, y + R) clockwise from the ground y axis; surf zone, breakers, rip, feeders and drift are laid out in (s, n) and the currents turned by the local normal angle; the frame exit pixels are where the shoreline leaves the frame, the shore normal there is normal_angle_at_frame_edges_deg off the image vertical\"},\n",
                R, -R, sv, s->shore_edge_deg, fabs(eu[0]) < 0.005 ? 0.0 : eu[0], ev[0], eu[1], ev[1]);
    } else {
        bprintf(b, "  \"shoreline\": {\"type\": \"straight\", \"y_m\": 0.0, \"pixel_row_at_centre_column\": %.2f},\n", sv);
    }
    bprintf(b, "  \"surf_zone_m\": [0.0, %.3f],\n", s->y_break);
    double tw = s->wave_len / s->wave_c;
    double wdir = s->wave_dir_deg * SY_PI / 180.0;
    bprintf(b, "  \"waves\": {\"speed_m_s\": %.3f, \"wavelength_m\": %.3f, \"period_s\": %.3f, \"direction_from_shore_normal_deg\": %.3f, \"speed_px_per_frame_at_centre\": %.4f},\n",
            s->wave_c, s->wave_len, tw, s->wave_dir_deg,
            image_speed(c, st->centre_x, st->centre_y, s->wave_c * sin(wdir), -s->wave_c * cos(wdir), dt));
    bprintf(b, "  \"texture_advection\": {\"period_s\": %.3f, \"feature_size_m\": [0.75, 6.0]},\n", TEX_PERIOD_S);
    bprintf(b, "  \"drift_m_s\": [%.4f, %.4f],\n", s->drift_u, s->drift_v);
    if (s->longshore != 0.0) {
        double yl = 0.55 * s->y_break;
        bprintf(b, "  \"longshore_current\": {\"peak_m_s\": %.4f, \"peak_y_m\": %.3f, \"peak_px_per_frame_at_centre_column\": %.4f},\n",
                s->longshore, yl, image_speed(c, 0.0, yl, s->longshore, 0.0, dt));
    }
    bprintf(b, "  \"rip_truth_rule\": \"water pixels where a jet's offshore speed >= %.2f of its peak\",\n", RIP_TRUTH_FRACTION);
    bprintf(b, "  \"rip_truth_stats\": \"truth_area_m2, truth_centroid_*, truth_mean_*: over the rip's truth pixels, each weighted by its ground area (the ground quadrilateral of its corners); truth_mean_speed_m_s: mean offshore (ground y) component of the surface current; truth_mean_current_m_s: [alongshore x, offshore y]; truth_heading_deg: direction of the mean current, clockwise from north\",\n");
    bprintf(b, "  \"rips\": [");
    /* image speeds of all truth pixels, for the median */
    double *sp = malloc(sizeof(double) * (size_t)(riptot > 0 ? riptot : 1));
    for (int k = 0; k < s->n_rips; k++) {
        const sy_rip *r = &s->rip[k];
        long cnt = 0;
        int bx0 = s->width, by0 = s->height, bx1 = -1, by1 = -1;
        double wa = 0.0, wx = 0.0, wy = 0.0, wu = 0.0, wv = 0.0; /* ground-area weighted sums */
        for (int i = 0; i < F->n && sp; i++) {
            if (!F->truth_rip[i])
                continue;
            double dxdy, th, n;
            shore_coords(s, F->gx[i], F->gy[i], &th, &n);
            double fr = jet_frac(s, r, rip_x(s, r, F->gx[i], th, n), n, &dxdy);
            /* pixel belongs to this rip if this jet is the strongest there */
            int mine = 1;
            for (int q = 0; q < s->n_rips; q++)
                if (q != k && jet_frac(s, &s->rip[q], rip_x(s, &s->rip[q], F->gx[i], th, n), n, NULL) > fr)
                    mine = 0;
            if (!mine)
                continue;
            sp[cnt++] = image_speed(c, F->gx[i], F->gy[i], F->cu[i], F->cv[i], dt);
            int u = i % F->w, v = i / F->w;
            double pa = pixel_area(c, u, v), px, py;
            if (pa > 0.0 && !pixel_to_ground(c, u, v, &px, &py, NULL)) {
                wa += pa;
                wx += pa * px;
                wy += pa * py;
                wu += pa * F->cu[i];
                wv += pa * F->cv[i];
            }
            if (u < bx0) bx0 = u;
            if (u > bx1) bx1 = u;
            if (v < by0) by0 = v;
            if (v > by1) by1 = v;
        }
        double med = 0, mn = 0, mx = 0;
        if (cnt > 0) {
            qsort(sp, (size_t)cnt, sizeof(double), cmp_double);
            med = sp[cnt / 2];
            mn = sp[0];
            mx = sp[cnt - 1];
        }
        double xp, yp, xh, yh, x0g, y0g;
        rip_to_ground(s, r, jet_axis(s, r, r->y_peak, NULL), r->y_peak, &xp, &yp);
        rip_to_ground(s, r, jet_axis(s, r, r->y_head, NULL), r->y_head, &xh, &yh);
        rip_to_ground(s, r, r->x0, 0.0, &x0g, &y0g);
        double pu, pv;
        current_at(s, xp, yp, &pu, &pv, NULL, NULL);
        bprintf(b, "%s\n    {\"id\": %d, \"peak_speed_m_s\": %.4f, \"width_m\": %.3f, \"sigma_m\": %.3f, \"bend_m\": %.3f, \"y_head_m\": %.3f, ",
                k ? "," : "", k + 1, r->peak, 2.0 * r->sigma * sqrt(-2.0 * log(RIP_TRUTH_FRACTION)), r->sigma, r->bend, r->y_head);
        json_point(b, c, "shore", x0g, y0g);
        bprintf(b, ", ");
        json_point(b, c, "peak", xp, yp);
        bprintf(b, ", ");
        json_point(b, c, "head", xh, yh);
        if (s->shore_r > 0.0)
            bprintf(b, ", \"shore_arc_m\": %.3f, \"shore_normal_deg\": %.3f", r->x0, r->x0 / s->shore_r * 180.0 / SY_PI);
        bprintf(b, ",\n     \"current_at_peak_m_s\": [%.4f, %.4f], \"speed_px_per_frame_at_peak\": %.4f, ", pu, pv,
                image_speed(c, xp, yp, pu, pv, dt));
        bprintf(b, "\"truth_pixels\": %ld, \"truth_bbox_px\": [%d, %d, %d, %d], \"truth_px_per_frame\": {\"min\": %.4f, \"median\": %.4f, \"max\": %.4f},\n     ",
                cnt, bx0, by0, bx1, by1, mn, med, mx);
        /* over this rip's truth pixels, each weighted by its ground area */
        double ce = 0.0, cn = 0.0, gxm = 0.0, gym = 0.0, mu = 0.0, mv = 0.0, ve, vn, hd = 0.0;
        if (wa > 0.0) {
            gxm = wx / wa;
            gym = wy / wa;
            mu = wu / wa;
            mv = wv / wa;
            ground_vec_to_en(s, gxm - c->c[0], gym - c->c[1], &ce, &cn);
            ground_vec_to_en(s, mu, mv, &ve, &vn);
            hd = fmod(atan2(ve, vn) * 180.0 / SY_PI + 360.0, 360.0);
        }
        bprintf(b, "\"truth_area_m2\": %.3f, \"truth_centroid_ground_m\": [%.3f, %.3f], \"truth_centroid_enu_m\": [%.3f, %.3f], "
                   "\"truth_mean_speed_m_s\": %.4f, \"truth_mean_current_m_s\": [%.4f, %.4f], \"truth_heading_deg\": %.3f}",
                wa, gxm, gym, ce, cn, mv, mu, mv, hd);
    }
    free(sp);
    bprintf(b, "%s],\n", s->n_rips ? "\n  " : "");
    if (s->n_struct)
        bprintf(b, "  \"pixels\": {\"water\": %ld, \"sand\": %ld, \"sky\": %ld, \"rip\": %ld, \"structure\": %ld},\n", water, sand, sky, riptot, strc);
    else
        bprintf(b, "  \"pixels\": {\"water\": %ld, \"sand\": %ld, \"sky\": %ld, \"rip\": %ld},\n", water, sand, sky, riptot);
    if (s->n_struct) {
        bprintf(b, "  \"structures_note\": \"axis-aligned rectangles on the ground plane [x0, x1] x [y0, y1] m; their pixels (pixel centre inside) are 255 in truth_structure.pgm, neither water in truth_water.pgm nor rip in truth_rip.pgm; the current is 0 on them and falls smoothly to 0 within 2 m of them; the jet and its feeders do not reach the far side of the jetty before its tip\",\n");
        bprintf(b, "  \"structures\": [");
        for (int k = 0; k < s->n_struct; k++) {
            const sy_struct *t = &s->st[k];
            long cnt = 0;
            int bx0 = s->width, by0 = s->height, bx1 = -1, by1 = -1;
            for (int i = 0; i < F->n; i++) {
                if (F->sid[i] != k + 1)
                    continue;
                int u = i % F->w, v = i / F->w;
                cnt++;
                if (u < bx0) bx0 = u;
                if (u > bx1) bx1 = u;
                if (v < by0) by0 = v;
                if (v > by1) by1 = v;
            }
            bprintf(b, "%s\n    {\"id\": %d, \"type\": \"%s\", \"x_m\": [%.3f, %.3f], \"y_m\": [%.3f, %.3f], \"width_m\": %.3f, \"length_m\": %.3f, "
                       "\"connected_to_land\": %s, \"pixels\": %ld, \"bbox_px\": [%d, %d, %d, %d]",
                    k ? "," : "", k + 1, t->type == ST_JETTY ? "jetty" : "breakwater", t->x0, t->x1, t->y0, t->y1,
                    t->type == ST_JETTY ? t->x1 - t->x0 : t->y1 - t->y0, t->type == ST_JETTY ? t->y1 : t->x1 - t->x0,
                    t->y0 < 0.0 ? "true" : "false", cnt, bx0, by0, bx1, by1);
            if (t->type == ST_JETTY)
                bprintf(b, ", \"rip_side\": \"%s\", \"rip_axis_from_edge_m\": %.3f", s->jetty_side > 0 ? "+x" : "-x",
                        s->n_rips ? s->rip[0].sigma : 0.0);
            bprintf(b, "}");
        }
        bprintf(b, "\n  ],\n");
    }
    bprintf(b, "  \"jitter_px\": %.3f,\n  \"jitter_offsets_px\": [", s->jitter_px);
    for (int f = 0; f < s->frames; f++)
        bprintf(b, "%s[%.4f, %.4f]", f ? ", " : "", jit[2 * f], jit[2 * f + 1]);
    bprintf(b, "],\n  \"jitter_note\": \"frame f shows the scene shifted by minus its offset (out(u,v) = scene(u+dx, v+dy)); truth images are unshifted\",\n");
    if (mo->gimbal) {
        double ex, ey;
        drift_offset(s, (double)(s->frames - 1) * s->fps_den / s->fps_num, &ex, &ey);
        bprintf(b, "  \"camera_drift\": {\"rate_px_s\": [%.4f, %.4f], \"rate_variation\": %.4f, \"variation_period_s\": %.3f, \"variation_phase_rad\": %.4f, "
                   "\"drift_at_last_frame_px\": [%.4f, %.4f], \"total_at_last_frame_px\": [%.4f, %.4f], \"render_margin_px\": %d,\n",
                s->drift_rate[0], s->drift_rate[1], s->drift_var, s->drift_period, s->drift_phase, ex, ey,
                mo->off[2 * (s->frames - 1)], mo->off[2 * (s->frames - 1) + 1], mo->margin);
        bprintf(b, "    \"note\": \"camera_offsets_px = drift + jitter_offsets_px (the jitter taken relative to frame 0, so frame 0 has offset [0, 0]); drift(t) = rate * (t + var T/(2 pi) (cos(phase) - cos(2 pi t/T + phase))), t = frame / fps; sign as jitter_note: frame f shows frame 0's view shifted by minus its offset, out_f(u,v) = frame0(u+dx, v+dy), dx > 0: the camera turned right; truth images are in frame 0's pixels. Rendered as a pure image translation: the scene is rendered render_margin_px larger on every side and each frame is the bilinear crop at its offset (no clamped border). video.srt logs gb_yaw/gb_pitch of a camera turned to look along frame 0's ray through pixel (cx+dx, cy+dy): right at the image centre, approximate elsewhere (a real yaw of a tilted camera also rotates the image slightly about its centre)\",\n");
        bprintf(b, "    \"gb_yaw_deg\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s%.5f", f ? ", " : "", mo->gimbal[2 * f]);
        bprintf(b, "],\n    \"gb_pitch_deg\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s%.5f", f ? ", " : "", mo->gimbal[2 * f + 1]);
        bprintf(b, "]},\n  \"camera_offsets_px\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s[%.4f, %.4f]", f ? ", " : "", mo->off[2 * f], mo->off[2 * f + 1]);
        bprintf(b, "],\n");
    }
    if (s->overcast) {
        const sy_palette *P = scene_palette(s);
        bprintf(b, "  \"palette\": {\"name\": \"overcast\", \"water_hsv_shallow\": [%.1f, %.3f, %.3f], \"water_hsv_60m\": [%.1f, %.3f, %.3f], "
                   "\"sand_hsv_dry\": [%.1f, %.3f, %.3f], \"foam_rgb\": [%.3f, %.3f, %.3f], \"sky_hsv\": [%.1f, %.3f, %.3f], \"texture_gain\": %.3f, \"swell_amplitude\": %.3f, "
                   "\"note\": \"before haze and texture; after tests/data/cirn-duck/00001000.jpg (overcast, Duck NC)\"},\n",
                P->water_h, P->water_s, P->water_v, P->water_h + P->water_dh, P->water_s + P->water_ds, P->water_v + P->water_dv,
                P->sand_h, P->sand_s, P->sand_v, P->foam[0], P->foam[1], P->foam[2], P->sky_h, P->sky_s, P->sky_v,
                P->tex_gain, s->swell_amp);
    }
    bprintf(b, "  \"render_seconds\": %.3f\n}\n", st->render_s);
}

static void write_pose_ini(sy_buf *b, const sy_scene *s)
{
    bprintf(b, "[camera]\nwidth = %d\nheight = %d\nhfov_deg = %.6f\n\n", s->width, s->height, s->hfov_deg);
    bprintf(b, "[pose]\nlat_deg = %.8f\nlon_deg = %.8f\nheight_m = %.4f\nyaw_deg = %.6f\npitch_deg = %.6f\nroll_deg = %.6f\n",
            s->lat_deg, s->lon_deg, s->cam_h, s->yaw_deg, s->pitch_deg, s->roll_deg);
    bprintf(b, "takeoff_height_m = 0\n");
}

/* Milliseconds of the start of frame k, rounded to the nearest as DJI does. */
static long long srt_ms(long long k, const sy_scene *s)
{
    long long num = s->fps_num, den = s->fps_den;
    return (k * 1000 * den * 2 + num) / (2 * num);
}

static void srt_stamp(sy_buf *b, long long ms)
{
    bprintf(b, "%02lld:%02lld:%02lld,%03lld", ms / 3600000, ms / 60000 % 60, ms / 1000 % 60, ms % 1000);
}

/* video.srt: a DJI bracket-style flight log (like the Air 2S / Avata ones)
 * of the camera hovering at its pose, one block per frame. Values at the
 * precision of pose.ini so that a replay from either gives the same pose. */
static double wrap180(double a)
{
    double g = fmod(a, 360.0); /* DJI writes gimbal yaw in -180..180 */
    if (g > 180.0)
        g -= 360.0;
    if (g <= -180.0)
        g += 360.0;
    return g;
}

/* gimbal: per frame yaw and pitch (deg) of a drifting gimbal, or NULL (the
 * pose in every block). */
static void write_srt(sy_buf *b, const sy_scene *s, const double *gimbal)
{
    double gy = wrap180(s->yaw_deg), gp = s->pitch_deg;
    for (int f = 0; f < s->frames && !b->failed; f++) {
        if (gimbal) {
            gy = wrap180(gimbal[2 * f]);
            gp = gimbal[2 * f + 1];
        }
        long long t0 = srt_ms(f, s), t1 = srt_ms(f + 1, s);
        bprintf(b, "%d\n", f + 1);
        srt_stamp(b, t0);
        bprintf(b, " --> ");
        srt_stamp(b, t1);
        bprintf(b, "\n<font size=\"28\">FrameCnt: %d, DiffTime: %lldms\n", f + 1, t1 - t0);
        bprintf(b, "[latitude: %.8f] [longitude: %.8f] [rel_alt: %.4f abs_alt: %.4f] "
                   "[gb_yaw: %.6f gb_pitch: %.6f gb_roll: %.6f]</font>\n\n",
                s->lat_deg, s->lon_deg, s->cam_h, s->cam_h + 10.0, gy, gp, s->roll_deg);
    }
}

/* ---- command line ------------------------------------------------------ */

static const char *prog = "ripwatch-synth";

static void usage(FILE *to)
{
    fprintf(to,
            "usage: %s --scene NAME --seed N --out DIR [options]\n"
            "\n"
            "Renders a synthetic drone clip of a beach with known rip currents and writes\n"
            "  DIR/video.y4m        YUV 4:2:0, BT.601 studio range (C420mpeg2)\n"
            "  DIR/truth_rip.pgm    255 = rip (jet offshore speed >= %.0f %% of its peak), 0 elsewhere\n"
            "  DIR/truth_water.pgm  255 = water incl. foam, 0 = land (and sky)\n"
            "  DIR/pose.ini         ripwatch config: [camera] width, height, hfov_deg; [pose] lat_deg,\n"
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
            "  --pitch DEG      optical axis above the horizon, -90..-5 (default -50; -90 for 'nadir',\n"
            "                   -42 for 'jetty')\n"
            "  --hfov DEG       horizontal field of view, 20..120 (default 70)\n"
            "  --help           this text\n"
            "\n"
            "Defaults: 480x270, 15 fps, camera 45 m up, pitch -50, hfov 70 (GSD 0.17 m/px at the\n"
            "image centre; a rip moves ~0.23-0.27 px/frame at its peak). Exit: 0 done, 1 write error,\n"
            "2 bad arguments.\n",
            prog, 100.0 * RIP_TRUTH_FRACTION);
}

static int bad_arg(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", prog);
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

static int write_text(const char *dir, const char *name, const sy_buf *b)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (b->failed) {
        fprintf(stderr, "%s: %s: out of memory while formatting\n", prog, path);
        return 1;
    }
    int rc = rw_file_write_atomic(path, b->d, b->len);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot write: %s\n", prog, path, rw_strerror(rc));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    sy_scene s;
    memset(&s, 0, sizeof s);
    s.name = "one-rip";
    s.seed = 1;
    s.width = 480;
    s.height = 270;
    s.frames = 150;
    s.fps_num = 15;
    s.fps_den = 1;
    s.cam_h = s.pitch_deg = s.hfov_deg = s.cam_back = s.jitter_px = NAN;
    const char *out = NULL;
    int want_avi = 0;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (strncmp(a, "--", 2) != 0)
            return bad_arg("unexpected argument '%s'", a);
        if (!strcmp(a, "--avi")) {
            want_avi = 1;
            continue;
        }
        static const char *const known[] = {"--scene", "--seed", "--out", "--width", "--height", "--frames",
                                            "--fps", "--jitter", "--altitude", "--pitch", "--hfov"};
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
            if (scene_index(v) < 0) {
                char list[256] = "";
                for (int q = 0; q < N_SCENES; q++)
                    snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", q ? ", " : "", scene_names[q]);
                return bad_arg("--scene: unknown scene '%s' (%s)", v, list);
            }
            s.name = scene_names[scene_index(v)];
            break;
        case 1: {
            char *end;
            errno = 0;
            unsigned long long u = strtoull(v, &end, 10);
            if (errno || end == v || *end || v[0] == '-')
                return bad_arg("--seed: expected a non-negative integer, got '%s'", v);
            s.seed = (uint64_t)u;
            break;
        }
        case 2:
            if (!*v)
                return bad_arg("--out: empty directory name");
            out = v;
            break;
        case 3:
            if (parse_long(v, 16, 7680, &l))
                return bad_arg("--width: expected an integer 16..7680, got '%s'", v);
            s.width = (int)l;
            break;
        case 4:
            if (parse_long(v, 16, 4320, &l))
                return bad_arg("--height: expected an integer 16..4320, got '%s'", v);
            s.height = (int)l;
            break;
        case 5:
            if (parse_long(v, 1, 100000, &l))
                return bad_arg("--frames: expected an integer 1..100000, got '%s'", v);
            s.frames = (int)l;
            break;
        case 6:
            if (parse_fps(v, &s.fps_num, &s.fps_den))
                return bad_arg("--fps: expected a rate 0.1..1000 such as 15, 29.97 or 30000/1001, got '%s'", v);
            s.fps_set = 1;
            break;
        case 7:
            if (parse_double(v, 0.0, 20.0, &d))
                return bad_arg("--jitter: expected pixels 0..20, got '%s'", v);
            s.jitter_px = d;
            break;
        case 8:
            if (parse_double(v, 5.0, 1000.0, &d))
                return bad_arg("--altitude: expected metres 5..1000, got '%s'", v);
            s.cam_h = d;
            break;
        case 9:
            if (parse_double(v, -90.0, -5.0, &d))
                return bad_arg("--pitch: expected degrees -90..-5, got '%s'", v);
            s.pitch_deg = d;
            break;
        case 10:
            if (parse_double(v, 20.0, 120.0, &d))
                return bad_arg("--hfov: expected degrees 20..120, got '%s'", v);
            s.hfov_deg = d;
            break;
        default:
            break;
        }
    }
    if (!out)
        return bad_arg("--out DIR is required");

    double t0 = now_s();
    scene_setup(&s);
    if (!strcmp(s.name, "drift")) {
        /* the margin rendered around the frame grows with the drift */
        double ex, ey;
        drift_offset(&s, (double)(s.frames - 1) * s.fps_den / s.fps_num, &ex, &ey);
        if (fmax(fabs(ex), fabs(ey)) > 1000.0)
            return bad_arg("--frames: the drift scene's camera would drift %.0f px over %d frames; at most 1000 px",
                           hypot(ex, ey), s.frames);
    }
    sy_camera cam;
    camera_setup(&cam, &s);
    sy_noise nz;
    noise_init(&nz, s.seed);

    int rc = rw_mkdir_p(out);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot create directory: %s\n", prog, out, rw_strerror(rc));
        return 1;
    }

    sy_field F;
    memset(&F, 0, sizeof F);
    size_t n = (size_t)s.width * (size_t)s.height;
    int cw = (s.width + 1) / 2, chh = (s.height + 1) / 2;
    float *rgb = malloc(3 * n * sizeof(float));
    float *rgb2 = malloc(3 * n * sizeof(float));
    uint8_t *yuv = malloc(n + 2 * (size_t)cw * (size_t)chh);
    double *jit = calloc(2 * (size_t)s.frames, sizeof(double));
    double *off = calloc(2 * (size_t)s.frames, sizeof(double));
    int drifting = strcmp(s.name, "drift") == 0;
    double *gimbal = drifting ? calloc(2 * (size_t)s.frames, sizeof(double)) : NULL;
    if (field_alloc(&F, s.width, s.height) || !rgb || !rgb2 || !yuv || !jit || !off || (drifting && !gimbal)) {
        fprintf(stderr, "%s: out of memory for a %dx%d clip\n", prog, s.width, s.height);
        field_free(&F);
        free(rgb); free(rgb2); free(yuv); free(jit); free(off); free(gimbal);
        return 1;
    }
    field_build(&F, &s, &cam, &nz);

    /* jitter: AR(1) with stationary std = amplitude/2, clamped to +-amplitude */
    if (s.jitter_px > 0.0) {
        uint64_t js = s.seed ^ 0x4A49545445520000ull;
        double jx = 0, jy = 0, rho = 0.7, sd = 0.5 * s.jitter_px * sqrt(1.0 - rho * rho);
        for (int f = 0; f < s.frames; f++) {
            /* approx. normal: sum of 4 uniforms, std sqrt(4/12) */
            double ex = 0, ey = 0;
            for (int q = 0; q < 4; q++) {
                ex += rnd01(&js) - 0.5;
                ey += rnd01(&js) - 0.5;
            }
            ex /= sqrt(4.0 / 12.0);
            ey /= sqrt(4.0 / 12.0);
            jx = rho * jx + sd * ex;
            jy = rho * jy + sd * ey;
            jx = fmax(-s.jitter_px, fmin(s.jitter_px, jx));
            jy = fmax(-s.jitter_px, fmin(s.jitter_px, jy));
            jit[2 * f] = jx;
            jit[2 * f + 1] = jy;
        }
    }
    memcpy(off, jit, 2 * (size_t)s.frames * sizeof(double));
    /* drift: the offsets relative to frame 0 (which shows the reference
     * view), the drift added, a field rendered with a margin to crop from */
    sy_field FB;
    memset(&FB, 0, sizeof FB);
    float *rgbb = NULL;
    int margin = 0;
    if (drifting) {
        double mx = 0.0;
        for (int f = 0; f < s.frames; f++) {
            double ddx, ddy;
            drift_offset(&s, (double)f * s.fps_den / s.fps_num, &ddx, &ddy);
            jit[2 * f] -= off[0];
            jit[2 * f + 1] -= off[1];
            off[2 * f] = ddx + jit[2 * f];
            off[2 * f + 1] = ddy + jit[2 * f + 1];
            mx = fmax(mx, fmax(fabs(off[2 * f]), fabs(off[2 * f + 1])));
            gimbal_for_offset(&s, &cam, off[2 * f], off[2 * f + 1], &gimbal[2 * f], &gimbal[2 * f + 1]);
        }
        jit[0] = jit[1] = 0.0;
        off[0] = off[1] = 0.0;
        margin = (int)ceil(mx) + 2;
        size_t nb = (size_t)(s.width + 2 * margin) * (size_t)(s.height + 2 * margin);
        rgbb = malloc(3 * nb * sizeof(float));
        if (!rgbb || field_alloc(&FB, s.width + 2 * margin, s.height + 2 * margin)) {
            fprintf(stderr, "%s: out of memory for a %dx%d clip\n", prog, s.width, s.height);
            field_free(&F);
            field_free(&FB);
            free(rgb); free(rgb2); free(yuv); free(jit); free(off); free(gimbal); free(rgbb);
            return 1;
        }
        FB.ox = FB.oy = -margin;
        field_build(&FB, &s, &cam, &nz);
    }

    char path[4200];
    snprintf(path, sizeof path, "%s/video.y4m", out);
    rw_y4m_writer *yw = NULL;
    rc = rw_y4m_writer_open(&yw, path, s.width, s.height, s.fps_num, s.fps_den, RW_PIX_YUV420);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot create: %s\n", prog, path, rw_strerror(rc));
        field_free(&F);
        field_free(&FB);
        free(rgb); free(rgb2); free(yuv); free(jit); free(off); free(gimbal); free(rgbb);
        return 1;
    }
    rw_cv_writer *aw = NULL;
    uint8_t *bgr = NULL;
    if (want_avi) {
        char apath[4200];
        snprintf(apath, sizeof apath, "%s/video.avi", out);
        bgr = malloc((size_t)n * 3);
        rc = bgr ? rw_cv_writer_open(&aw, apath, s.width, s.height, (double)s.fps_num / s.fps_den)
                 : RW_ENOMEM;
        if (rc) {
            fprintf(stderr, "%s: %s: cannot create: %s\n", prog, apath, rw_cv_last_error());
            rw_y4m_writer_abort(yw);
            field_free(&F);
            field_free(&FB);
            free(rgb); free(rgb2); free(yuv); free(jit); free(off); free(gimbal); free(rgbb); free(bgr);
            return 1;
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
            crop_image(rgbb, FB.w, FB.h, margin, rgb, s.width, s.height, off[2 * f], off[2 * f + 1]);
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
            for (size_t i = 0; i < n; i++)
                for (int k = 0; k < 3; k++)
                    bgr[3 * i + k] = clamp_u8(255.0f * img[3 * i + 2 - k], 0, 255);
            rc = rw_cv_writer_frame(aw, bgr);
        }
    }
    if (aw && rw_cv_writer_close(aw) != RW_OK && rc == RW_OK) {
        fprintf(stderr, "%s: %s\n", prog, rw_cv_last_error());
        rc = RW_EIO;
    }
    free(bgr);
    if (rc) {
        rw_y4m_writer_abort(yw);
        fprintf(stderr, "%s: %s: write failed: %s\n", prog, path, rw_strerror(rc));
    } else if ((rc = rw_y4m_writer_close(yw)) != RW_OK) {
        fprintf(stderr, "%s: %s: write failed: %s\n", prog, path, rw_strerror(rc));
    }
    int status = rc ? 1 : 0;

    if (!status) {
        const char *names[3] = {"truth_rip.pgm", "truth_water.pgm", "truth_structure.pgm"};
        const uint8_t *imgs[3] = {F.truth_rip, F.truth_water, F.truth_struct};
        for (int k = 0; k < (s.n_struct ? 3 : 2) && !status; k++) {
            snprintf(path, sizeof path, "%s/%s", out, names[k]);
            rc = rw_pnm_write(path, imgs[k], s.width, s.height, 1);
            if (rc) {
                fprintf(stderr, "%s: %s: cannot write: %s\n", prog, path, rw_strerror(rc));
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
        printf("%s: scene %s seed %llu: %d frames %dx%d at %d/%d fps, GSD %.3f m/px -> %s (%.2f s)\n", prog,
               s.name, (unsigned long long)s.seed, s.frames, s.width, s.height, s.fps_num, s.fps_den,
               st.gsd_across, out, st.render_s);
    field_free(&F);
    field_free(&FB);
    free(rgb);
    free(rgb2);
    free(yuv);
    free(jit);
    free(off);
    free(gimbal);
    free(rgbb);
    return status;
}
