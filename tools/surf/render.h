/* render.h - one frame from the fields: per-pixel shading of water, foam,
 * beach and sky through the camera, sun glint, then the sensor (vignetting,
 * auto-exposure wander, noise, 4:2:0 BT.601 studio-range YCbCr, an 8x8 DCT
 * quantisation like a drone's video encoder). */
#ifndef SURF_RENDER_H
#define SURF_RENDER_H

#include <stdint.h>

#include "camera.h"
#include "fields.h"
#include "texture.h"

#define SF_TONE_N 16384

typedef struct {
    float lr[3];    /* sky reflected by the flat sea: Fresnel * sky radiance (RGB) */
    float gpar;     /* relative change of the reflected sky per unit slope along the view azimuth */
    float tb;       /* 1 - Fresnel: share of the water body seen */
    float th;       /* haze transmittance */
    float glint;    /* mean sun-glint radiance of the flat-sea pixel (Cox-Munk) */
    float mip;      /* texture level: log2(footprint / texel) */
    float lam;      /* share of the foam pattern's contrast lost at that level */
    uint8_t l0, lf; /* the level fetched and the blend toward the next (1/256) */
    uint8_t pad[2];
} sf_pix;

typedef struct {
    float x, y; /* pixel position */
    float e;    /* energy (radiance x pixel) */
    int life;   /* frames left */
} sf_sparkle;

typedef struct {
    const sf_scene *s;
    const sf_world *w;
    const sf_cam *cam;
    sf_fields *f;
    sf_tex tex, sand;
    double chop_c[2], chop_w[2]; /* chop bands: phase speed m/s, angular frequency rad/s */
    float wshape[8][1024];       /* swell slope profile per steepness */
    float body_slope;            /* relative brightening of the water body per unit slope */
    float *rowx, *rowy;
    int nlx, nly; /* the lattice of smooth water quantities, every 4 pixels */
    float *lat, *latrow;
    float *s_gpar, *s_tb, *s_glint, *s_lam, *s_th, *s_lr[3]; /* the per-pixel optics as arrays */
    float *rb[9], *rq;                                       /* one row's stages */
    uint8_t *rfast;
    uint8_t *latok, *latrowok;
    int W, H;
    double view_x, view_y; /* camera's horizontal viewing direction (ground) */
    double chop_x, chop_y; /* direction the chop travels */
    sf_pix *px;
    double *cdf; /* sparkle cumulative weight over pixels */
    double glint_sum;
    sf_sparkle *sp;
    int nsp, maxsp;
    float *gadd;               /* sparkle radiance per pixel (this frame) */
    float *Yp, *Cbp, *Crp;     /* planes before quantisation */
    float *noise;              /* standard normal table */
    float tone[SF_TONE_N + 1]; /* linear 0..4 -> display 0..1 */
    float sinlut[4096];
    float inv_texel[SF_TEX_LEVELS_MAX];
    float foam_w[SF_TEX_LEVELS_MAX]; /* soft-threshold width of the foam pattern per level */
    float qY[64], qC[64];            /* quantiser steps */
    float dct[64];                   /* orthonormal DCT-II basis C[k][n] */
    double *jx, *jy;                 /* camera offset per frame, px */
    int nframes;
    double ae_ph[2];
    uint64_t frame_seed;
} sf_render;

void sf_render_init(sf_render *r, const sf_scene *s, const sf_world *w, const sf_cam *cam,
                    sf_fields *f);
void sf_render_free(sf_render *r);
/* Renders frame k (time k / fps; the fields must be at that time) into the
 * 4:2:0 planes y (W x H), cb, cr ((W/2) x (H/2)). */
void sf_render_frame(sf_render *r, int k, uint8_t *y, uint8_t *cb, uint8_t *cr);
/* The camera offsets (jitter and drift) of every frame: frame k shows the
 * scene as frame 0's camera sees it at pixel (u + jx[k], v + jy[k]). */
void sf_render_offsets(const sf_scene *s, int frames, double *jx, double *jy);

#endif
