/* fields.h - the ground grids the render samples: what is static (wave
 * phase function, orbital and slope factors, bottom visibility) and what the
 * currents advect frame by frame (foam, turbidity, texture coordinates).
 *
 * Grid A (spacing dA, 0.5 m by default) carries per cell the wave fields and
 * the residual-foam coverage; its rows up to y_dyn ("dynamic rows": surf
 * zone and rip head) are updated every frame. Grid B (2 m) carries the
 * suspended sediment and the two phases of Neyret's advected texture
 * coordinates. Both are semi-Lagrangian: a cell's new value is the old field,
 * bilinearly interpolated, at the point the current brings to the cell in
 * one step. */
#ifndef SURF_FIELDS_H
#define SURF_FIELDS_H

#include <math.h>

#include "camera.h"
#include "world.h"

/* what the render reads per cell of grid A (32 bytes); in the dynamic rows
 * it is rewritten every frame from the static fields below */
typedef struct {
    float pp; /* phase offset: the wave's phase is omega t - pp (Phi minus the ragged-front term) */
    float ex,
        ey; /* orbital excursion amplitude of the crest now passing, m: xi = (ex, ey) sin(phase) */
    float sa; /* its swell slope along the camera's view azimuth: slope = sa * shape(phase) */
    float st; /* its steepness class 0..7 (from H / h): the profile's shape */
    float bd; /* bottom visibility exp(-2 Kd h) (0 on land) */
    float w;  /* its whitewater, 0..1 */
    float pad;
} sf_cellA;

/* static per cell of grid A */
typedef struct {
    float phi;    /* wave phase function Phi(x, y): phase = omega t - Phi (+ ragged term) */
    float ra, rb; /* ragged-front phase fields, rad: + ra cos(nu t) + rb sin(nu t) */
    float qx, qy; /* orbital excursion per metre of wave height: xi = H q sin(phase) */
    float qa; /* swell slope along the camera's view azimuth per metre of height: H qa sin(phase) */
    float h;  /* still-water depth, m (negative on land) */
    float hn; /* nominal wave height (class 1.0), m */
    float ih; /* 1 / h in water deeper than 5 cm, else 0 */
    float k;  /* wavenumber, rad/m */
} sf_statA;

typedef struct {
    float c;        /* suspended sediment (turbidity), arbitrary units */
    float d0x, d0y; /* phase 0 texture coordinates minus ground position, m */
    float d1x, d1y; /* phase 1 */
    float pad[3];
} sf_cellB;

#define SF_ROLLER_N 4096

typedef struct {
    const sf_world *w;
    /* grid A */
    double ax0, ay0, da;
    int anx, any, any_dyn;
    sf_cellA *a;
    sf_statA *sa;
    float *F, *Fn; /* residual-foam coverage (dynamic rows), current and next */
    float *Hk[SF_NCLASS], *Wk[SF_NCLASS]; /* class heights and whitewater (dynamic rows) */
    float *Ua[SF_MAX_RIPS];               /* per rip (u, v) at unit amplitude (dynamic rows) */
    float *smod;    /* patchiness of the foam source, 0.15..1.6 (dynamic rows) */
    float *ulsA;    /* alongshore current per row */
    int *ai0, *ai1; /* per dynamic row, the columns updated frame by frame (the view and 40 m) */
    int spinning;   /* 1 while spinning up: every column */
    /* grid B */
    double bx0, by0, db;
    int bnx, bny;
    sf_cellB *b, *bn;
    float *Ub[SF_MAX_RIPS];
    float *ulsB;
    int *bA;    /* per cell of grid B, the nearest cell of grid A (-1 outside it) */
    float *src; /* sediment source per cell, 1/s */
    /* Neyret's two phases */
    double tex_period; /* s */
    long cycle[2];
    double off[2][2]; /* random texture offset of each phase's current cycle, m */
    /* waves */
    double nu;   /* ragged-front rotation rate, rad/s */
    float *mtab; /* crest height multiplier for crest n + SF_MTAB_OFF */
    float roller[SF_ROLLER_N + 1],
        rcum[SF_ROLLER_N + 1]; /* roller profile r(phase) and its integral */
    double roller_total;       /* integral of r over one period (rad) */
    double foam_rate;          /* foam source, 1/s at whitewater 1 */
    double t;                  /* time of the fields, s */
    double amp[SF_MAX_RIPS];   /* rip amplitudes at t */
} sf_fields;

#define SF_MTAB_N 8192
#define SF_MTAB_OFF 4096

/* The grids over the camera's footprint (frame 0 with a margin of margin_px
 * pixels), cropped at the scene's maximum range from the nadir. */
void sf_fields_init(sf_fields *f, const sf_world *w, const sf_cam *cam, double margin_px,
                    double view_x, double view_y);
void sf_fields_free(sf_fields *f);
/* Advance every dynamic field from f->t to t (> f->t) in one step. */
void sf_fields_step(sf_fields *f, double t);
/* Spin up from t0 (< 0) to 0 in steps of dt (turbidity and foam build up;
 * a rip with an onset is absent throughout, as its amplitude says). */
void sf_fields_spinup(sf_fields *f, double t0, double dt);
/* Neyret blend weight of phase p at time t (w0 + w1 = 1). */
double sf_tex_weight(const sf_fields *f, int p, double t);

/* roller brightness profile at phase p (radians, any value) */
static inline float sf_roller(const sf_fields *f, float p)
{
    float u = p * (float)(SF_ROLLER_N / (2.0 * 3.14159265358979323846));
    int i = (int)floorf(u);
    return f->roller[i & (SF_ROLLER_N - 1)];
}

#endif
