/* rw_pipeline.h - the whole per-frame loop of the core, in one block.
 *
 *   frame -> rw_convert (working grey + HSV) -> rw_mask (water, foam,
 *   persistent sea) -> rw_flow (each frame prepared once into a ring of
 *   step+1 slots; flow t - step -> t, warm start; confidence clears the
 *   fusion's valid bits where the flow is meaningless) -> rw_shore (every `interval` frames:
 *   shoreline, distance, offshore unit vectors) -> rw_fusion (hits,
 *   likelihood) ; at output time rw_regions and the pictures.
 *
 * Memory: rw_pipeline_need() gives the exact size of the one block for a
 * configuration and input size; rw_pipeline_init() carves everything out of
 * it; rw_pipeline_push() allocates nothing.
 */
#ifndef RW_PIPELINE_H
#define RW_PIPELINE_H

#include <stddef.h>
#include <stdint.h>

#include "rw_activity.h"
#include "rw_config.h"
#include "rw_convert.h"
#include "rw_current.h"
#include "rw_frame.h"
#include "rw_fusion.h"
#include "rw_flow.h"
#include "rw_lut.h"
#include "rw_mask.h"
#include "rw_motion.h"
#include "rw_regions.h"
#include "rw_runner.h"
#include "rw_shore.h"
#include "rw_texture.h"
#include "rw_glare.h"
#include "rw_timex.h"

typedef struct {
    long frames;      /* frames pushed */
    long flow_frames; /* frames that produced a flow field */
    long shore_updates;
    int n_canny, used_fallback, side_used; /* last shoreline update */
    long structure_cells;                  /* land left out of the coast at the last update */
    double sea_fraction, foam_fraction;    /* last frame */
    double hit_fraction;                   /* last fused frame, of the pixels */
    /* camera motion ([motion] compensate) */
    long motion_frames;      /* frames with an estimate */
    long motion_land_frames; /* ... decided by the land in view (else all blocks) */
    double cam_dx, cam_dy;   /* last frame-to-frame camera motion, px (working) */
    double cam_max_step;     /* largest frame-to-frame motion seen, px */
    double cam_path;         /* total path of the camera motion, px */
    long reanchors;          /* times the likelihood was shifted to follow */
    /* water and land ([mask] cue) */
    int cue_motion;         /* the last frame's water came from the motion cue */
    long cue_motion_frames; /* frames decided by it */
    double cue_agreement;   /* IoU of the colour and motion water masks, last split */
    double cue_cover;       /* share of the motion cue's water that colour calls water */
    double cue_separation;  /* the motion cue's Otsu separation, last split */
    /* sun glitter ([glare]; rw_pipeline_glare) */
    double glare_cover; /* share of the sea in view under glitter */
    long glare_sea_px;  /* the sea pixels it is a share of */
} rw_pipeline_stats;

#define RW_PIPE_MAX_RING 64 /* flow slots: step + 1 (step <= 60) */

typedef struct rw_pipeline {
    rw_config cfg;
    int in_w, in_h, w, h;
    double fps;
    int window_frames;
    rw_convert conv;
    rw_mask mask;
    rw_mask_params mask_p;
    rw_flow flow; /* optical flow; its u, v (Q10) and conf are per flow frame */
    rw_flow_params flow_p;
    rw_shore shore;
    rw_shore_params shore_p;
    rw_fusion fusion;        /* [fusion] mode share */
    rw_current cur;          /* [fusion] mode current */
    int32_t cur_clip_q10;    /* its sample bound, the flow's Q10 per step */
    double cur_min_step;     /* its minimum current, the flow's units per step */
    double cur_rel;          /* the ground scale's relative uncertainty */
    float *cur_z;            /* its evidence per cell (update_regions) */
    rw_current_cell *cur_st; /* each cell's statistics at the last update (its regions read them) */
    float *cur_ref, *cur_ref_se; /* fusion.relative: the reference along the shore per cell */
    uint8_t *cur_glare;          /* fusion.relative: 1 = the cell is mostly under glitter */
    rw_q14_t *cur_tx, *cur_ty;   /* per cell: the shore's direction (rw_current_set_shore) */
    uint8_t *cur_ex, *cur_reach;
    long cur_geom_at;                  /* shore updates + re-anchors when it was last set */
    rw_timex timex;                    /* the time-averaged foam (both modes) */
    rw_glare glare;                    /* sun glitter's births (frame pixels, rw_glare.h) */
    uint8_t *glare_prev, *glare_flick; /* the last frame's V; this frame's births */
    uint8_t *glare_mask;               /* sea under glitter (rw_pipeline_glare), 0/255 */
    uint16_t *gap;                     /* its gap score per pixel (update_regions), Q8 */
    rw_q14_t *shore_tx, *shore_ty;     /* the shore's direction in the image (anchor), Q14 */
    uint8_t *ones, *afoam, *aseen;     /* scratch: the foam and the frame in anchor pixels */
    rw_regions regions;
    rw_texture tex;   /* what the flow sees (cfg.texture_px > 0) */
    rw_activity act;  /* the colour-free water cue (cfg.water_cue != colour) */
    uint8_t *cue_sea; /* its water in the newest frame's pixels (when it decided) */
    int cue_use;      /* the last decision: the motion cue's water is used */
    rw_motion motion;
    rw_motion_params motion_p;
    /* camera offset of the frame in each flow slot from the anchor frame,
     * px: a ground point at anchor pixel q is at q + cam in that frame */
    double cam_x[RW_PIPE_MAX_RING], cam_y[RW_PIPE_MAX_RING];
    int anchor_sx, anchor_sy;  /* round(cam) of the newest frame */
    double water_mx, water_my; /* running mean of the water-decided camera motion */
    /* the fusion's inputs in anchor coordinates (when the camera moved) */
    rw_qf_t *au, *av;
    rw_q14_t *aox, *aoy;
    uint8_t *avalid;
    const rw_q14_t *fused_ox, *fused_oy; /* offshore vectors of the last fused frame (anchor) */
    int ring_len;                        /* flow slots: step + 1 prepared frames */
    rw_qf_t *avg_u, *avg_v;              /* flow average fused (Q10) */
    int32_t flow_gain_q8;                /* its gain per frame, 256 = none */
    uint8_t *lik;                        /* working-resolution likelihood */
    uint8_t *lik_full;                   /* input-resolution likelihood */
    uint8_t *bg_rgb;                     /* input-resolution background frame */
    uint8_t *heat_rgb;                   /* input-resolution heatmap */
    uint8_t *pic_rgb;                    /* input-resolution picture (rw_picture.h) */
    float *vel;                          /* 2 planes: the mean current in px/s (rw_picture.h) */
    int have_bg, have_shore;
    /* The shoreline's update, spread over frames (rw_shore_update_step):
     * the phase to run next, -1 with none under way; the ground raster's
     * fallback (no Canny point) of the update under way. */
    int shore_phase, shore_fallback;
    /* ground plane (cfg.ground_mode): two lookup-table slots, the one in use */
    rw_lut lut_slot[2];
    rw_lut *lut; /* NULL until a table is set: image plane */
    long cap_cells;
    rw_shore gshore;     /* shoreline on the ground raster */
    uint8_t *gsea;       /* raster sea mask: 0 land, 1 sea, 2 not seen */
    uint8_t *gcoast;     /* the same with structures taken out (rw_shore_coast) */
    uint8_t *coast;      /* image plane: the sea mask the update reads (a copy) */
    uint8_t *coast3;     /* ... before structures are taken out (cfg.structure_px > 0) */
    rw_qf_t *gu, *gv;    /* ground flow, Q10 m per flow step */
    rw_q14_t *gox, *goy; /* offshore unit vector on the ground (east, north) */
    uint8_t *gvalid;
    int64_t floor2_px; /* image-plane noise floor, Q20 px^2 per step */
    rw_pipeline_stats st;
    size_t block_size;
    /* threads (rw_runner.h): the banded stages run over nbands row bands
     * ([run] threads, laid out for it) with the runner the platform set
     * (rw_pipeline_set_runner; the serial one by default) */
    rw_runner runner;
    int nbands;
    const rw_frame *band_frame; /* the frame of the run in progress */
    struct {                    /* the inputs of the run in progress (after the flow) */
        const rw_qf_t *u, *v;
        const rw_q14_t *ox, *oy;
        const uint8_t *valid;
        int32_t qx, qy; /* the camera's part of the flow, Q10 */
        int gsx, gsy;   /* the glint test: the camera's motion since the last frame, px */
        int cmin;       /* the confidence's minimum (0: none) */
        int reach;      /* the timex gap's reach, px */
        int min_frames; /* the timex fraction's minimum of frames seen */
        int pass;       /* mode current: -1 the cell sums, 0 and 1 the passes over the cells */
    } band_in;
    long band_cnt[RW_MAX_BANDS][3]; /* per band: the masks' sea, foam, valid counts */
} rw_pipeline;

/* The relative uncertainty of a ground speed from the pose's: height_sigma /
 * height and the pitch's through the ground scale (docs/evidence.md). */
double rw_pipeline_scale_sigma(const rw_config *c, double height_m, double pitch_deg);

/* Frames in the likelihood so far (share: counted; current: flow frames,
 * decayed in a window). */
long rw_pipeline_likelihood_frames(const rw_pipeline *p);

/* A new sliding window of `frames` (1 .. the window laid out); RW_ERANGE
 * outside that or in clip mode. */
int rw_pipeline_set_window(rw_pipeline *p, int frames);

/* Window length in frames for a configuration and frame rate (0 = clip). */
int rw_pipeline_window_frames(const rw_config *c, double fps);

/* Bytes needed for the block (struct included). */
size_t rw_pipeline_need(const rw_config *c, int in_w, int in_h, double fps);

/* Build the pipeline inside mem (size bytes, any alignment). */
int rw_pipeline_init(rw_pipeline **out, void *mem, size_t size, const rw_config *c, int in_w,
                     int in_h, double fps);

/* The runner of the banded stages (copied; NULL: the serial runner). Its
 * threads may be any number: the bands are p->nbands whatever it is, and
 * the outputs are the same bits for any runner. */
void rw_pipeline_set_runner(rw_pipeline *p, const rw_runner *r);

/* One frame. RW_ESIZE if it is not in_w x in_h. */
int rw_pipeline_push(rw_pipeline *p, const rw_frame *f);

/* Keep f (input resolution) as the heatmap background. */
int rw_pipeline_set_background(rw_pipeline *p, const rw_frame *f);

/* Lookup-table slot k (0 or 1) laid out in the block (ground mode only;
 * NULL otherwise), and switching to it (takes effect at the next frame:
 * the shoreline is recomputed on its raster). RW_EINVAL when the table's
 * raster does not fit the block: more than its cells, or a side longer
 * than 8 x the longer working side (at most RW_SHORE_MAX_DIM). */
rw_lut *rw_pipeline_lut_slot(rw_pipeline *p, int k);
int rw_pipeline_use_lut(rw_pipeline *p, int k);

/* The cheap periodic update for alerts during a run: the working-resolution
 * likelihood (p->lik) and the regions (p->regions) from the current state,
 * with p->cfg.threshold and p->cfg.min_area_px; no input-size images. Does
 * not change what later frames or rw_pipeline_finish compute. */
int rw_pipeline_update_regions(rw_pipeline *p);

/* The sea under sun glitter now: p->glare_mask and p->st.glare_cover
 * from the flicker rates so far and the last frame's sea (rw_glare.h). */
void rw_pipeline_glare(rw_pipeline *p);

/* The timex gap score per pixel (p->gap, in the anchor's pixels) from the
 * time-averaged foam and the last fused frame's offshore direction, for
 * timex.png (rw_picture_timex calls it); it changes nothing else. */
void rw_pipeline_timex_gap(rw_pipeline *p);

/* The time-mean current at anchor pixel (x, y) as image motion, working
 * px per second (on the ground: the mean ground current through the
 * inverse of the table's Jacobian at that pixel); *ok 0 where there is no
 * mean (no samples, off the ground raster). *ev gets the evidence there
 * (mode current, with fusion.relative that of the last region update, 0
 * where the cell had no reference; share: the likelihood 0..1). For the
 * pictures. */
void rw_pipeline_mean_current(const rw_pipeline *p, int x, int y, double *vx, double *vy,
                              double *ev, int *ok);

/* Compute likelihood (working and input resolution), regions and the
 * heatmap picture from the current state. */
int rw_pipeline_finish(rw_pipeline *p);

/* Pixel (x, y) of the likelihood (anchor coordinates) in the newest frame,
 * as index into the working frame and the lookup table, or -1 outside it. */
static inline long rw_pipeline_cur_index(const rw_pipeline *p, int x, int y)
{
    x += p->anchor_sx;
    y += p->anchor_sy;
    return (x < 0 || y < 0 || x >= p->w || y >= p->h) ? -1 : (long)y * p->w + x;
}

/* Region centroid etc. in input pixels: scale factors. */
static inline double rw_pipeline_sx(const rw_pipeline *p)
{
    return (double)p->in_w / p->w;
}
static inline double rw_pipeline_sy(const rw_pipeline *p)
{
    return (double)p->in_h / p->h;
}

#endif
