/* world.h - bathymetry, swell and mean currents of a scene (docs/surf.md
 * derives every formula used here). Ground frame: x alongshore, y offshore,
 * metres; the still-water shoreline is y = 0. */
#ifndef SURF_WORLD_H
#define SURF_WORLD_H

#include "scene.h"

#define SF_NCLASS 5         /* wave-height classes m = 0.6, 0.8, ..., 1.4 of the nominal height */
#define SF_RETURN_RATIO 5.0 /* return-flow width / rip width (sigma) */
#define SF_KTAB_DH 0.005    /* depth step of the wavenumber table, m */
#define SF_KTAB_N 8000      /* ... up to 40 m; deeper uses the solver */

typedef struct {
    const sf_scene *s;
    double omega;                         /* 2 pi / T */
    double kx;                            /* alongshore wavenumber (Snell's constant), rad/m */
    double h_off, k_off, cg_off, cos_off; /* depth, wavenumber, group speed, cos(angle) at y_off */
    double sigma_c[SF_MAX_RIPS];          /* bar-gap Gaussian sigma */
    double sigma0[SF_MAX_RIPS];           /* neck Gaussian sigma */
    double y_peak;     /* cross-shore position of the rips' peak speed (the bar crest) */
    double surf_w;     /* surf-zone width X_s = bar_y + bar_sigma */
    double head_len;   /* decay length of the rip head beyond the peak */
    double spread_len; /* length over which the head's width grows by one neck width */
    double ktab[SF_KTAB_N +
                1]; /* wavenumber at depth i * SF_KTAB_DH (linear dispersion, exact at the nodes) */
} sf_world;

void sf_world_init(sf_world *w, const sf_scene *s);
/* Still-water depth, m (negative on land): planar slope, a Gaussian bar cut by the rip channels. */
double sf_depth(const sf_world *w, double x, double y);
/* The same without the channels (the alongshore-uniform profile used for Snell's law). */
double sf_depth0(const sf_world *w, double y);
/* Linear dispersion: wavenumber of angular frequency omega at depth h (h >= 1 mm). */
double sf_wavenumber(double omega, double h);
/* The same from the scene's table (linear interpolation in depth; within
 * 1e-5 relative of the solver). */
double sf_world_k(const sf_world *w, double h);
/* Group speed / phase speed, n = (1 + 2kh / sinh 2kh) / 2. */
double sf_group_ratio(double kh);
/* sin of the wave angle at wavenumber k (Snell: k sin(theta) = kx), clamped to 0.95. */
double sf_snell_sin(const sf_world *w, double k);

/* Height multiplier of crest number n (wave groups and a per-wave spread), 0.6 .. 1.4. */
double sf_crest_mult(const sf_world *w, long n);

/* Wave-height transformation along one cross-shore line x (Dally, Dean and
 * Dalrymple 1985 with Snell refraction): fills, for the ny points
 * y0 + j dy (dy > 0, j = 0..ny-1), the height H[k][j] and the whitewater
 * W[k][j] in [0, 1] of each height class k. */
void sf_wave_column(const sf_world *w, double x, double y0, double dy, int ny, float *H[SF_NCLASS],
                    float *W[SF_NCLASS]);

/* Rip r's surface current of unit amplitude at (x, y) (its peak offshore
 * speed is the rip's vmax): (u, v) = (-d psi/dy, d psi/dx). */
void sf_rip_current(const sf_world *w, int r, double x, double y, double *u, double *v);
/* The alongshore current u(y). */
double sf_longshore(const sf_world *w, double y);
/* Rip r's amplitude at time t: onset ramp times pulsation (1 when fully developed and not pulsing). */
double sf_rip_amp(const sf_world *w, int r, double t);

#endif
