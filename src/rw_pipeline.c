/* rw_pipeline.c - the core per-frame loop in one memory block. */
#include "rw_pipeline.h"

#include "rw_simd.h" /* RW_SIMD_PAIR, RW_SIMD_CALL */

#include <math.h>
#include <string.h>

#include "rw_error.h"
#include "rw_heatmap.h"
#include "rw_plane.h"

/* The motion cue's water joins the colour one (cue = auto) when colour
 * calls less than this share of the motion cue's water water and the
 * motion cue's split is at least this clear (Otsu separation). */
#define RW_CUE_COVER 0.5
#define RW_CUE_ETA 0.6

double rw_pipeline_scale_sigma(const rw_config *c, double height_m, double pitch_deg)
{
    /* along the look direction the ground sample distance is H / (f sin^2 d),
     * across it H / (f sin d) (d the depression of the optical axis): their
     * logarithms move by 2 cot d and cot d per radian of pitch; the root
     * mean square of the two is sqrt(5/2) cot d. */
    double rh = height_m > 0 && c->height_sigma_m > 0 ? c->height_sigma_m / height_m : 0;
    double d = -pitch_deg * 3.14159265358979323846 / 180.0;
    if (!(d > 0.05))
        d = 0.05;
    double rp = sqrt(2.5) * cos(d) / sin(d) * c->pitch_sigma_deg * 3.14159265358979323846 / 180.0;
    return sqrt(rh * rh + rp * rp);
}

long rw_pipeline_likelihood_frames(const rw_pipeline *p)
{
    return p->cfg.fusion_mode == RW_FUSION_CURRENT ? p->cur.frames : p->fusion.frames;
}

int rw_pipeline_set_window(rw_pipeline *p, int frames)
{
    if (p->cfg.fusion_mode == RW_FUSION_SHARE)
        return rw_fusion_set_window(&p->fusion, frames);
    if (p->window_frames <= 0 || frames < 1 || frames > p->window_frames)
        return RW_ERANGE;
    rw_current_set_window(&p->cur, frames);
    return RW_OK;
}

int rw_pipeline_window_frames(const rw_config *c, double fps)
{
    if (c->window_s <= 0)
        return 0;
    double n = c->window_s * fps + 0.5;
    return n < 1 ? 1 : (int)n;
}

/* Assign every buffer (measuring arena: only counts). */
static void layout(rw_pipeline *p, rw_arena *a)
{
    int w = p->w, h = p->h;
    size_t n = (size_t)w * h, nin = (size_t)p->in_w * p->in_h;
    rw_convert_layout_bands(&p->conv, a, p->in_w, p->in_h, w, h, p->nbands);
    rw_mask_layout(&p->mask, a, w, h);
    if (p->cfg.texture_px > 0)
        rw_texture_layout_bands(&p->tex, a, w, h, p->nbands);
    if (p->cfg.water_cue != RW_CUE_COLOUR) {
        rw_activity_layout(&p->act, a, w, h);
        p->cue_sea = rw_arena_alloc(a, n);
    }
    rw_flow_layout(&p->flow, a, w, h, p->cfg.levels, p->cfg.step + 1);
    rw_flow_bands(&p->flow, a, p->nbands);
    rw_shore_layout(&p->shore, a, w, h);
    if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
        int corr = (int)(p->cfg.corr_max_s * p->fps + 0.5);
        rw_current_layout(&p->cur, a, w, h, p->cfg.cell_px, p->window_frames, corr);
        size_t nc = (size_t)p->cur.cw * p->cur.ch;
        p->cur_z = rw_arena_array(a, nc, sizeof *p->cur_z);
        p->cur_st = rw_arena_array(a, nc, sizeof *p->cur_st);
        if (p->cfg.current_relative) {
            p->cur_ref = rw_arena_array(a, nc, sizeof *p->cur_ref);
            p->cur_ref_se = rw_arena_array(a, nc, sizeof *p->cur_ref_se);
            p->cur_glare = rw_arena_alloc(a, nc);
        }
        p->cur_tx = rw_arena_array(a, nc, sizeof *p->cur_tx);
        p->cur_ty = rw_arena_array(a, nc, sizeof *p->cur_ty);
        p->cur_ex = rw_arena_alloc(a, nc);
        p->cur_reach = rw_arena_alloc(a, nc);
    } else {
        rw_fusion_layout(&p->fusion, a, w, h, p->window_frames);
    }
    rw_regions_layout(&p->regions, a, w, h, p->cfg.max_regions);
    rw_timex_layout(&p->timex, a, w, h, p->window_frames);
    rw_glare_layout(&p->glare, a, w, h, p->window_frames);
    p->glare_prev = rw_arena_alloc(a, n);
    p->glare_flick = rw_arena_alloc(a, n);
    p->glare_mask = rw_arena_alloc(a, n);
    p->gap = rw_arena_array(a, n, sizeof *p->gap);
    p->shore_tx = rw_arena_array(a, n, sizeof *p->shore_tx);
    p->shore_ty = rw_arena_array(a, n, sizeof *p->shore_ty);
    p->ones = rw_arena_alloc(a, n);
    p->afoam = rw_arena_alloc(a, n);
    p->aseen = rw_arena_alloc(a, n);
    if (p->cfg.motion_compensate) {
        rw_motion_layout(&p->motion, a, w, h, p->cfg.motion_radius_px);
        rw_motion_set_bands(&p->motion, &p->runner, p->nbands);
        p->au = rw_arena_array(a, n, sizeof *p->au);
        p->av = rw_arena_array(a, n, sizeof *p->av);
        p->aox = rw_arena_array(a, n, sizeof *p->aox);
        p->aoy = rw_arena_array(a, n, sizeof *p->aoy);
        p->avalid = rw_arena_alloc(a, n);
    }
    p->ring_len = p->cfg.step + 1;
    p->avg_u = rw_arena_array(a, n, sizeof *p->avg_u);
    p->avg_v = rw_arena_array(a, n, sizeof *p->avg_v);
    if (p->cfg.ground_mode) {
        long cap = p->cap_cells;
        int side = 8 * (w > h ? w : h);
        if (side > RW_SHORE_MAX_DIM)
            side = RW_SHORE_MAX_DIM;
        if (side > cap)
            side = (int)cap;
        rw_lut_layout(&p->lut_slot[0], a, w, h, cap);
        rw_lut_layout(&p->lut_slot[1], a, w, h, cap);
        rw_shore_layout_cap(&p->gshore, a, cap, side);
        p->gsea = rw_arena_alloc(a, (size_t)cap);
        p->gcoast = rw_arena_alloc(a, (size_t)cap);
        p->gu = rw_arena_array(a, n, sizeof *p->gu);
        p->gv = rw_arena_array(a, n, sizeof *p->gv);
        p->gox = rw_arena_array(a, n, sizeof *p->gox);
        p->goy = rw_arena_array(a, n, sizeof *p->goy);
        p->gvalid = rw_arena_alloc(a, n);
    }
    if (!p->cfg.ground_mode) {
        p->coast = rw_arena_alloc(a, n);
        if (p->cfg.structure_px > 0)
            p->coast3 = rw_arena_alloc(a, n);
    }
    p->lik = rw_arena_alloc(a, n);
    p->lik_full = rw_arena_alloc(a, nin);
    p->bg_rgb = rw_arena_array(a, nin, 3);
    p->heat_rgb = rw_arena_array(a, nin, 3);
    p->pic_rgb = rw_arena_array(a, nin, 3);
    p->vel = rw_arena_array(a, 2 * n, sizeof *p->vel);
}

static void setup(rw_pipeline *p, const rw_config *c, int in_w, int in_h, double fps)
{
    memset(p, 0, sizeof *p);
    p->st.cue_agreement = p->st.cue_cover = 1.0; /* no motion cue yet: no disagreement */
    p->cfg = *c;
    /* the platform resolves step 0 and memory -1 with a pose; here: none */
    p->cfg.step = rw_config_auto_step(c, 0, fps);
    p->cfg.flow_memory_s = rw_config_auto_memory(c, 0, fps);
    if (c->current_relative < 0)
        p->cfg.current_relative = c->ground_mode;
    p->cfg.texture_px = rw_config_texture_px(c, p->cfg.current_relative);
    p->cfg.flow_gain = rw_config_flow_gain(c, p->cfg.texture_px);
    if (c->need_core < 0)
        p->cfg.need_core = !p->cfg.current_relative;
    p->in_w = in_w;
    p->in_h = in_h;
    p->fps = fps;
    rw_work_size(in_w, in_h, c->max_side, &p->w, &p->h);
    p->window_frames = rw_pipeline_window_frames(c, fps);
    p->cap_cells = c->max_cells > 0 ? c->max_cells : 2L * p->w * p->h;
    /* row bands: one per thread (the platform resolves threads = 0), at
     * most one per row */
    int nb = c->threads < 1 ? 1 : (c->threads > RW_MAX_BANDS ? RW_MAX_BANDS : c->threads);
    p->nbands = nb > p->h ? p->h : nb;
    rw_runner_serial(&p->runner);
}

void rw_pipeline_set_runner(rw_pipeline *p, const rw_runner *r)
{
    if (r)
        p->runner = *r;
    else
        rw_runner_serial(&p->runner);
    p->flow.sol.runner = &p->runner;
}

size_t rw_pipeline_need(const rw_config *c, int in_w, int in_h, double fps)
{
    rw_pipeline tmp;
    setup(&tmp, c, in_w, in_h, fps);
    rw_arena a;
    rw_arena_measure(&a);
    rw_arena_alloc(&a, sizeof(rw_pipeline));
    layout(&tmp, &a);
    return a.failed ? 0 : a.used;
}

int rw_pipeline_init(rw_pipeline **out, void *mem, size_t size, const rw_config *c, int in_w,
                     int in_h, double fps)
{
    *out = NULL;
    if (in_w < 1 || in_h < 1 || in_w > 16384 || in_h > 16384 || fps <= 0 ||
        c->step + 1 > RW_PIPE_MAX_RING || c->step < 0)
        return RW_EINVAL;
    rw_arena a;
    rw_arena_init(&a, mem, size);
    rw_pipeline *p = rw_arena_alloc(&a, sizeof *p);
    if (!p)
        return RW_ENOMEM;
    setup(p, c, in_w, in_h, fps);
    layout(p, &a);
    if (a.failed)
        return RW_ENOMEM;
    p->block_size = size;
    rw_convert_init(&p->conv);
    rw_mask_reset(&p->mask);
    rw_mask_params_from(&p->mask_p, c->water_hue_min, c->water_hue_max, c->water_sat_min,
                        c->water_val_min, c->foam_sat_max, c->foam_val_min, c->sea_memory_s, fps);
    rw_flow_reset(&p->flow);
    p->flow.sol.runner = &p->runner;
    rw_flow_params_from_config(c, &p->flow_p);
    if (p->cfg.texture_px > 0)
        rw_texture_reset(&p->tex, p->cfg.texture_px, c->texture_contrast, fps);
    if (c->water_cue != RW_CUE_COLOUR)
        rw_activity_reset(&p->act, c->activity_s * fps / 2); /* updated every other frame */
    rw_motion_params_default(&p->motion_p);
    p->motion_p.radius_px = c->motion_radius_px;
    if (rw_flow_params_check(&p->flow_p, NULL, 0) != RW_OK)
        return RW_EINVAL;
    p->shore_p.canny_low = c->canny_low;
    p->shore_p.canny_high = c->canny_high;
    p->shore_p.land_side = c->land_side;
    memset(p->shore.off_x, 0, (size_t)p->w * p->h * sizeof *p->shore.off_x);
    memset(p->shore.off_y, 0, (size_t)p->w * p->h * sizeof *p->shore.off_y);
    /* The noise floor is per frame; the flow spans `step` frames. On the
     * ground it is in m/s, the ground flow in metres per step. */
    if (c->fusion_mode == RW_FUSION_CURRENT) {
        /* the flow is per step: m per step on the ground, px per step in
         * the image plane */
        double per_step = c->ground_mode ? p->cfg.step / fps : p->cfg.step;
        double clip = (c->ground_mode ? c->clip_ms : c->clip_px) * per_step * RW_QF_ONE;
        p->cur_clip_q10 = clip >= INT16_MAX ? INT16_MAX : (clip < 1 ? 1 : (int32_t)(clip + 0.5));
        p->cur_min_step = (c->ground_mode ? c->current_min_ms : c->current_min_px) * per_step;
        rw_current_reset(&p->cur, p->cur_clip_q10);
        p->cur_geom_at = -1;
    } else {
        rw_fusion_reset(&p->fusion, c->half_angle_deg,
                        c->ground_mode ? c->speed_min_ms * p->cfg.step / fps
                                       : c->speed_min * p->cfg.step);
    }
    /* Mode share: flow below the noise floor is never a hit. Mode current
     * counts every sample: the noise is zero-mean and averages out of the
     * mean, while a floor would keep only the fast excursions and bias the
     * mean towards them (docs/evidence.md). */
    double fl = c->fusion_mode == RW_FUSION_CURRENT ? 0 : c->speed_min * p->cfg.step * RW_QF_ONE;
    p->floor2_px = (int64_t)(fl * fl + 0.5);
    memset(p->bg_rgb, 0, (size_t)in_w * in_h * 3);
    rw_timex_reset(&p->timex);
    rw_glare_reset(&p->glare);
    memset(p->glare_prev, 0xFF, (size_t)p->w * p->h); /* the first frame: no flicker */
    memset(p->glare_mask, 0, (size_t)p->w * p->h);
    memset(p->ones, 1, (size_t)p->w * p->h);
    memset(p->gap, 0, (size_t)p->w * p->h * sizeof *p->gap);
    memset(p->avg_u, 0, (size_t)p->w * p->h * sizeof *p->avg_u);
    memset(p->avg_v, 0, (size_t)p->w * p->h * sizeof *p->avg_v);
    double mem_frames = p->cfg.flow_memory_s * fps;
    p->flow_gain_q8 = mem_frames <= 1 ? 256 : (int32_t)(256.0 / mem_frames + 0.5);
    if (p->flow_gain_q8 < 1)
        p->flow_gain_q8 = 1;
    *out = p;
    return RW_OK;
}

int rw_pipeline_set_background(rw_pipeline *p, const rw_frame *f)
{
    if (f->width != p->in_w || f->height != p->in_h)
        return RW_ESIZE;
    int rc = rw_frame_to_rgb(f, p->bg_rgb);
    if (rc == RW_OK)
        p->have_bg = 1;
    return rc;
}

rw_lut *rw_pipeline_lut_slot(rw_pipeline *p, int k)
{
    if (!p->cfg.ground_mode || k < 0 || k > 1)
        return NULL;
    return &p->lut_slot[k];
}

int rw_pipeline_use_lut(rw_pipeline *p, int k)
{
    rw_lut *l = rw_pipeline_lut_slot(p, k);
    /* the raster must fit the ground shoreline's buffers, in cells and in
     * cells a side, or every later frame would fail */
    if (!l || l->gw < 1 || l->gh < 1 || (long)l->gw * l->gh > p->cap_cells ||
        l->gw > p->gshore.cap_m || l->gh > p->gshore.cap_m)
        return RW_EINVAL;
    p->lut = l;
    p->have_shore = 0;
    p->shore_phase = -1;
    return RW_OK;
}

/* The shoreline's update in phases, so that no frame waits for a whole one:
 * phase 0 takes the sea mask (a copy: on the ground the raster's, in the
 * image the working one) and takes structures out of it; phases 1 ..
 * RW_SHORE_STEPS run rw_shore_update_step on that copy; the last also puts
 * the new offshore direction in use. Until then the previous one stays. */
#define SHORE_PHASES (RW_SHORE_STEPS + 1)

/* Phase 0 on the ground raster of the table. */
static int ground_shore_begin(rw_pipeline *p)
{
    const rw_lut *l = p->lut;
    int rc = rw_shore_resize(&p->gshore, l->gw, l->gh);
    if (rc != RW_OK)
        return rc;
    size_t nc = (size_t)l->gw * l->gh;
    /* Cells no pixel sees count as sea (2): they add no false shoreline
     * next to the sea, and land next to them is land on the footprint's
     * edge. Land seen within two pixels of the image's land side anchors
     * the coast (3, rw_shore_coast): the beach lies behind the shoreline,
     * on that side of the view. */
    int side = p->cfg.land_side != RW_SIDE_AUTO ? p->cfg.land_side
                                                : rw_shore_land_side(p->mask.sea, p->w, p->h);
    for (size_t c = 0; c < nc; c++) {
        int32_t pi = l->cell_pix[c];
        if (pi < 0 || p->mask.sea[pi]) {
            p->gsea[c] = pi < 0 ? 2 : 1;
            continue;
        }
        int x = pi % p->w, y = pi / p->w;
        int edge = (side == RW_SIDE_BOTTOM && y >= p->h - 2) || (side == RW_SIDE_TOP && y <= 1) ||
                   (side == RW_SIDE_LEFT && x <= 1) || (side == RW_SIDE_RIGHT && x >= p->w - 2);
        p->gsea[c] = edge ? 3 : 0;
    }
    /* structures narrower than structure_m are not coast */
    int r = 0;
    if (p->cfg.structure_m > 0 && l->cell_m > 0) {
        double q = ceil((p->cfg.structure_m / l->cell_m - 1) / 2); /* clamped before the cast */
        r = q < 1 ? 1 : q > 16 ? 16 : (int)q;
    }
    p->shore_fallback = 0;
    return rw_shore_coast(&p->gshore, p->gsea, r, p->gcoast, &p->st.structure_cells);
}

/* Phase ph >= 1 on the ground raster: step ph - 1. */
static int ground_shore_step(rw_pipeline *p, int ph)
{
    const rw_lut *l = p->lut;
    rw_shore_params sp = p->shore_p;
    sp.land_side = RW_SIDE_AUTO;
    int rc = rw_shore_update_step(&p->gshore, p->gcoast, &sp, ph - 1);
    if (rc != RW_OK)
        return rc;
    if (ph == 2 && p->gshore.n_canny == 0 && !p->shore_fallback) {
        /* The paper's fallback: the land-side image edge is the shoreline.
         * Mark the cells seen from that edge as land and run again. */
        size_t nc = (size_t)l->gw * l->gh;
        int side = p->cfg.land_side == RW_SIDE_AUTO ? RW_SIDE_BOTTOM : p->cfg.land_side;
        int w = p->w, h = p->h;
        for (size_t c = 0; c < nc; c++) {
            int32_t pi = l->cell_pix[c];
            if (pi < 0)
                continue;
            int x = pi % w, y = pi / w;
            if ((side == RW_SIDE_BOTTOM && y == h - 1) || (side == RW_SIDE_TOP && y == 0) ||
                (side == RW_SIDE_LEFT && x == 0) || (side == RW_SIDE_RIGHT && x == w - 1))
                p->gcoast[c] = 0;
        }
        p->shore_fallback = 1;
        for (int k = 0; k < 2 && rc == RW_OK; k++)
            rc = rw_shore_update_step(&p->gshore, p->gcoast, &sp, k);
        if (rc != RW_OK)
            return rc;
    }
    if (ph < SHORE_PHASES - 1)
        return RW_OK;
    /* in use from now on */
    p->st.side_used = p->shore_fallback
                          ? (p->cfg.land_side == RW_SIDE_AUTO ? RW_SIDE_BOTTOM : p->cfg.land_side)
                          : p->gshore.side_used;
    p->st.n_canny = p->gshore.n_canny;
    p->st.used_fallback = p->shore_fallback;
    size_t n = (size_t)p->w * p->h;
    for (size_t i = 0; i < n; i++) {
        int32_t c = l->cell[i];
        p->gox[i] = c < 0 ? 0 : p->gshore.off_x[c];
        p->goy[i] = c < 0 ? 0 : (rw_q14_t)-p->gshore.off_y[c]; /* raster rows run south */
    }
    return RW_OK;
}

/* Phase ph in the image plane. */
static int image_shore_phase(rw_pipeline *p, int ph)
{
    size_t n = (size_t)p->w * p->h;
    if (ph == 0) {
        if (p->coast3) { /* structures are not coast (0/1 masks are 0 land / 1 sea) */
            int r = (p->cfg.structure_px + 1) / 2;
            for (size_t i = 0; i < n; i++)
                p->coast3[i] = p->mask.sea[i] != 0;
            return rw_shore_coast(&p->shore, p->coast3, r > 16 ? 16 : r, p->coast,
                                  &p->st.structure_cells);
        }
        memcpy(p->coast, p->mask.sea, n);
        return RW_OK;
    }
    int rc = rw_shore_update_step(&p->shore, p->coast, &p->shore_p, ph - 1);
    if (rc != RW_OK || ph < SHORE_PHASES - 1)
        return rc;
    p->st.n_canny = p->shore.n_canny;
    p->st.used_fallback = p->shore.used_fallback;
    p->st.side_used = p->shore.side_used;
    return RW_OK;
}

/* The shoreline of flow frame flow_index: the first one whole, at once;
 * then one begins every shore_interval flow frames and runs a phase a frame
 * (more when the interval is shorter than the phases), so it is in use
 * SHORE_PHASES - 1 frames after it began, whatever the thread count. */
static int shore_schedule(rw_pipeline *p, long flow_index)
{
    int first = !p->have_shore;
    if (first)
        p->shore_phase = 0;
    else if (flow_index % p->cfg.shore_interval == 0 && p->shore_phase < 0)
        p->shore_phase = 0;
    if (p->shore_phase < 0)
        return RW_OK;
    int interval = p->cfg.shore_interval;
    int per = first ? SHORE_PHASES : (SHORE_PHASES + interval - 1) / interval;
    for (int k = 0; k < per && p->shore_phase >= 0; k++) {
        int ph = p->shore_phase;
        int rc = p->lut ? (ph == 0 ? ground_shore_begin(p) : ground_shore_step(p, ph))
                        : image_shore_phase(p, ph);
        if (rc != RW_OK) {
            p->shore_phase = -1;
            return rc;
        }
        p->shore_phase = ph + 1 == SHORE_PHASES ? -1 : ph + 1;
        if (p->shore_phase < 0) {
            p->have_shore = 1;
            p->st.shore_updates++;
        }
    }
    return RW_OK;
}

/* Ground flow per pixel: (gu, gv) = J (u, v), Q16 m/px times Q10 px = Q26 m
 * -> Q10 m, rounded half up, saturated (int64 products: |J| < 2^31); valid
 * where the pixel is valid, on the ground raster, and its image-plane flow
 * reaches the noise floor (measurement noise is in pixels, whatever a pixel
 * covers on the ground; the floor is 0 in mode current). restrict buffers: the compiler vectorises it. */
static RW_ALWAYS_INLINE void
ground_rows_body(const int32_t *restrict jac, const int16_t *restrict u, const int16_t *restrict v,
                 const uint8_t *restrict valid, const int32_t *restrict cell, int16_t *restrict gu,
                 int16_t *restrict gv, uint8_t *restrict gvalid, size_t n, int64_t floor2)
{
    for (size_t i = 0; i < n; i++) {
        const int32_t *J = jac + 4 * i;
        int64_t ge = ((int64_t)J[0] * u[i] + (int64_t)J[1] * v[i] + (1 << 15)) >> 16;
        int64_t gn = ((int64_t)J[2] * u[i] + (int64_t)J[3] * v[i] + (1 << 15)) >> 16;
        gu[i] = (int16_t)(ge > INT16_MAX ? INT16_MAX : (ge < INT16_MIN ? INT16_MIN : ge));
        gv[i] = (int16_t)(gn > INT16_MAX ? INT16_MAX : (gn < INT16_MIN ? INT16_MIN : gn));
        int64_t ff = (int64_t)u[i] * u[i] + (int64_t)v[i] * v[i];
        gvalid[i] = (uint8_t)((valid[i] != 0) & (cell[i] >= 0) & (ff >= floor2));
    }
}
RW_SIMD_PAIR(ground_rows,
             (const int32_t *restrict jac, const int16_t *restrict u, const int16_t *restrict v,
              const uint8_t *restrict valid, const int32_t *restrict cell, int16_t *restrict gu,
              int16_t *restrict gv, uint8_t *restrict gvalid, size_t n, int64_t floor2),
             (jac, u, v, valid, cell, gu, gv, gvalid, n, floor2))

/* Band b of the ground flow (rows; each pixel is its own). */
static void ground_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    const rw_lut *l = p->lut;
    size_t o = (size_t)rw_band_lo(p->h, b, nb) * p->w;
    size_t e = (size_t)rw_band_lo(p->h, b + 1, nb) * p->w;
    RW_SIMD_CALL(p->flow.simd, ground_rows,
                 (l->jac + 4 * o, p->flow.u + o, p->flow.v + o, p->mask.valid + o, l->cell + o,
                  p->gu + o, p->gv + o, p->gvalid + o, e - o, p->floor2_px));
}

/* Ground flow (J f), offshore vectors and validity per working pixel. */
static int ground_frame(rw_pipeline *p, long flow_index)
{
    int rc = shore_schedule(p, flow_index);
    if (rc != RW_OK)
        return rc;
    rw_run_bands(&p->runner, p->nbands, ground_band, p);
    return RW_OK;
}

/* dst(x, y) = src(x + sx, y + sy), 0 from outside the frame. */
/* The frame loop's small per-pixel steps, with restrict buffers and local
 * bounds so they vectorise (a store through uint8_t may alias anything, so
 * written inline on the pipeline's fields they did not). */
static void sub_sat16(int16_t *restrict a, size_t n, int32_t q)
{
    for (size_t i = 0; i < n; i++)
        a[i] = rw_sat16(a[i] - q);
}

static void clear_below(uint8_t *restrict valid, const uint8_t *restrict conf, size_t n,
                        uint8_t cmin)
{
    for (size_t i = 0; i < n; i++)
        valid[i] = conf[i] < cmin ? 0 : valid[i];
}

/* avg += (x - avg) g / 256, rounded half up, saturated: |diff g| < 2^16 2^8.
 * (32-bit lane products: the baseline has them only from SSE4.1, so an
 * AVX2 build too.) */
static RW_ALWAYS_INLINE void ema16_body(int16_t *restrict avg, const int16_t *restrict x, size_t n,
                                        int32_t g)
{
    for (size_t i = 0; i < n; i++)
        avg[i] = rw_sat16(avg[i] + (((x[i] - avg[i]) * g + 128) >> 8));
}

RW_SIMD_PAIR(ema16, (int16_t *restrict avg, const int16_t *restrict x, size_t n, int32_t g),
             (avg, x, n, g))

/* Mode current, fusion.relative: per cell the shore's direction in the
 * image (the offshore vector at the cell's centre turned by 90 degrees; on
 * the ground turned there and taken into the image through the inverse of
 * the table's Jacobian) and, from the ground length of one cell step along
 * it, the cells to leave out (fusion.rel_exclude_m) and to reach
 * (fusion.rel_reach_m); in the image plane the _px keys. */
static void current_shore(rw_pipeline *p, const rw_q14_t *ox, const rw_q14_t *oy)
{
    rw_current *c = &p->cur;
    for (int cy = 0; cy < c->ch; cy++)
        for (int cx = 0; cx < c->cw; cx++) {
            size_t k = (size_t)cy * c->cw + cx;
            p->cur_tx[k] = p->cur_ty[k] = 0;
            p->cur_ex[k] = p->cur_reach[k] = 0;
            int x = cx * c->cell - c->off_x + c->cell / 2,
                y = cy * c->cell - c->off_y + c->cell / 2;
            if (x < 0 || y < 0 || x >= p->w || y >= p->h)
                continue;
            size_t i = (size_t)y * p->w + x;
            double tx = -oy[i], ty = ox[i], step, ex_len, reach_len;
            if (tx == 0 && ty == 0)
                continue;
            if (p->lut) {
                long ic = rw_pipeline_cur_index(p, x, y);
                if (ic < 0 || p->lut->cell[ic] < 0)
                    continue;
                const int32_t *J = p->lut->jac + 4 * ic;
                double a = J[0], b = J[1], cc = J[2], d = J[3], det = a * d - b * cc;
                if (det == 0)
                    continue;
                double u = (d * tx - b * ty) / det, v = (-cc * tx + a * ty) / det;
                double len = sqrt(u * u + v * v);
                tx = u / len;
                ty = v / len;
                /* metres on the ground of one cell step along (tx, ty) */
                double ge = (a * tx + b * ty) / 65536.0, gn = (cc * tx + d * ty) / 65536.0;
                step = sqrt(ge * ge + gn * gn) * c->cell;
                ex_len = p->cfg.rel_exclude_m;
                reach_len = p->cfg.rel_reach_m;
            } else {
                double len = sqrt(tx * tx + ty * ty);
                tx /= len;
                ty /= len;
                step = c->cell;
                ex_len = p->cfg.rel_exclude_px;
                reach_len = p->cfg.rel_reach_px;
            }
            if (!(step > 0))
                continue;
            double e = ceil(ex_len / step), r = floor(reach_len / step);
            e = e > 63 ? 63 : e;
            r = r > 64 ? 64 : r;
            if (r <= e)
                continue;
            p->cur_tx[k] = (rw_q14_t)lround(tx * 16384);
            p->cur_ty[k] = (rw_q14_t)lround(ty * 16384);
            p->cur_ex[k] = (uint8_t)e;
            p->cur_reach[k] = (uint8_t)r;
        }
    rw_current_set_shore(c, p->cur_tx, p->cur_ty, p->cur_ex, p->cur_reach);
}

/* The camera's motion from the previous frame to frame t (slot), its
 * offset from the anchor, and re-anchoring when it has gone too far. */
static int track_camera(rw_pipeline *p, long t)
{
    int slot = (int)(t % p->ring_len);
    if (t == 0) {
        p->cam_x[slot] = p->cam_y[slot] = 0;
        p->anchor_sx = p->anchor_sy = 0;
        return RW_OK;
    }
    int prev = (int)((t - 1) % p->ring_len);
    const uint16_t *S0 = p->flow.S[prev * p->flow.nlev], *S1 = p->flow.S[slot * p->flow.nlev];
    /* land is what the water cue of the last frame says */
    int rc = rw_motion_estimate(&p->motion, S0, S1, p->st.cue_motion ? p->cue_sea : p->mask.sea,
                                &p->motion_p);
    if (rc != RW_OK)
        return rc;
    rw_motion *m = &p->motion;
    double dx = m->dx, dy = m->dy;
    if (!m->used_land) {
        /* The water decided: its median motion is the camera's jitter plus
         * whatever the water does as a whole (a longshore current, waves
         * running shoreward), which is steady. Only the part that changes
         * faster than motion.water_hp_s is taken for the camera's: the
         * running mean of the estimates is removed. */
        double g = 1.0 / (p->cfg.motion_water_hp_s * p->fps + 1);
        p->water_mx += g * (dx - p->water_mx);
        p->water_my += g * (dy - p->water_my);
        dx -= p->water_mx;
        dy -= p->water_my;
    }
    p->cam_x[slot] = p->cam_x[prev] + dx;
    p->cam_y[slot] = p->cam_y[prev] + dy;
    p->st.motion_frames++;
    p->st.motion_land_frames += m->used_land;
    p->st.cam_dx = dx;
    p->st.cam_dy = dy;
    double st = sqrt(dx * dx + dy * dy);
    p->st.cam_path += st;
    if (st > p->st.cam_max_step)
        p->st.cam_max_step = st;
    int sx = (int)lround(p->cam_x[slot]), sy = (int)lround(p->cam_y[slot]);
    int lim = p->cfg.motion_reanchor_px;
    if (sx > lim || sx < -lim || sy > lim || sy < -lim) {
        /* The anchor follows the camera: what was accumulated at anchor
         * pixel q + s is now at q. */
        if (p->cfg.fusion_mode == RW_FUSION_CURRENT)
            rw_current_shift(&p->cur, sx, sy);
        else
            rw_fusion_shift(&p->fusion, sx, sy);
        rw_timex_shift(&p->timex, sx, sy);
        rw_plane_shift16(p->avg_u, p->w, p->h, sx, sy);
        rw_plane_shift16(p->avg_v, p->w, p->h, sx, sy);
        if (p->cfg.water_cue != RW_CUE_COLOUR)
            rw_activity_shift(&p->act, sx, sy);
        for (int k = 0; k < p->ring_len; k++) {
            p->cam_x[k] -= sx;
            p->cam_y[k] -= sy;
        }
        p->st.reanchors++;
        sx = (int)lround(p->cam_x[slot]);
        sy = (int)lround(p->cam_y[slot]);
    }
    p->anchor_sx = sx;
    p->anchor_sy = sy;
    return RW_OK;
}

/* The colour-free water cue: the temporal variance of the grey frames in
 * the anchor's coordinates, and which cue decides water this frame. */
static void water_cue(rw_pipeline *p, long t)
{
    if (p->cfg.water_cue == RW_CUE_COLOUR)
        return;
    int slot = (int)(t % p->ring_len);
    double cx = p->cfg.motion_compensate ? p->cam_x[slot] : 0;
    double cy = p->cfg.motion_compensate ? p->cam_y[slot] : 0;
    /* every other frame: the variance over a second and a half does not
     * need every frame, and this halves the cue's cost */
    if (t % 2 == 0)
        rw_activity_update(&p->act, p->conv.gray, cx, cy);
    long ready = (long)(p->cfg.activity_s * p->fps / 2);
    if (p->act.frames < ready) {
        p->st.cue_motion = 0;
        return; /* not averaged long enough yet */
    }
    size_t n = (size_t)p->w * p->h;
    /* The split and the decision every shoreline interval (they change
     * slowly); in between the decision stands and its water follows the
     * camera. */
    if ((p->act.frames == ready && t % 2 == 0) || t % p->cfg.shore_interval == 0) {
        rw_activity_classify(&p->act);
        rw_plane_gather8(p->cue_sea, p->act.sea, p->w, p->h, -p->anchor_sx, -p->anchor_sy);
        long both = 0, either = 0, nm = 0;
        for (size_t i = 0; i < n; i++) {
            both += p->mask.sea[i] & p->cue_sea[i];
            either += p->mask.sea[i] | p->cue_sea[i];
            nm += p->cue_sea[i];
        }
        double agree = either > 0 ? (double)both / either : 1.0;
        /* The cues fail in one direction each: colour misses water (grey
         * water under an overcast sky), the motion cue misses still water
         * (smooth water far out looks as still as land). So the motion cue
         * decides only when colour misses much of the water it sees, never
         * because colour sees more water than it. */
        double cover = nm > 0 ? (double)both / nm : 1.0;
        double fm = (double)nm / n;
        p->st.cue_agreement = agree;
        p->st.cue_cover = cover;
        p->st.cue_separation = p->act.eta;
        p->cue_use = p->cfg.water_cue == RW_CUE_MOTION ||
                     (cover < RW_CUE_COVER && p->act.eta >= RW_CUE_ETA && fm >= 0.05 && fm <= 0.98);
    } else if (p->cue_use) {
        /* into the newest frame's pixels: pixel x shows anchor pixel x - s */
        rw_plane_gather8(p->cue_sea, p->act.sea, p->w, p->h, -p->anchor_sx, -p->anchor_sy);
    }
    p->st.cue_motion = 0;
    if (!p->cue_use)
        return;
    /* Each cue misses water, neither invents much: the sea is the union of
     * the motion cue's and colour's. */
    long ns = 0, nv = 0;
    for (size_t i = 0; i < n; i++) {
        uint8_t sea = p->cue_sea[i] | p->mask.sea[i];
        p->mask.sea[i] = sea;
        p->cue_sea[i] = sea; /* the camera tracker's water next frame */
        p->mask.valid[i] = (uint8_t)(sea && !p->mask.foam[i]);
        ns += sea;
        nv += p->mask.valid[i];
    }
    p->mask.n_sea = ns;
    p->mask.n_valid = nv;
    p->st.sea_fraction = (double)ns / n;
    p->st.cue_motion = 1;
    p->st.cue_motion_frames++;
}

/* Band b of the frame's first stages: conversion and the masks, rows of
 * one band (both per pixel: a band reads only its own rows). */
static void convert_mask_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    int y0 = rw_band_lo(p->h, b, nb), y1 = rw_band_lo(p->h, b + 1, nb);
    rw_convert_rows(&p->conv, p->band_frame, y0, y1, b);
    rw_mask_rows(&p->mask, p->conv.hue2, p->conv.sat, p->conv.val, &p->mask_p, y0, y1,
                 p->band_cnt[b]);
}

/* Band b of the glint test against the last frame, followed by the
 * camera's motion since it (band_in.gsx, gsy). */
static void glare_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    int y0 = rw_band_lo(p->h, b, nb), y1 = rw_band_lo(p->h, b + 1, nb);
    rw_glare_rows(p->conv.val, p->glare_prev, p->glare_flick, p->w, p->h, y0, y1, p->band_in.gsx,
                  p->band_in.gsy, p->cfg.glare_level);
}

/* Band b of the per-pixel steps after the flow: the camera's part out of
 * the flow, foam as a tracer, the confidence's minimum. */
static void after_flow_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    size_t o = (size_t)rw_band_lo(p->h, b, nb) * p->w;
    size_t m = (size_t)rw_band_lo(p->h, b + 1, nb) * p->w - o;
    if (p->cfg.motion_compensate) { /* what is left is the scene's own motion */
        sub_sat16(p->flow.u + o, m, p->band_in.qx);
        sub_sat16(p->flow.v + o, m, p->band_in.qy);
    }
    /* Mode current with fusion.foam: foam is a tracer the current carries
     * (streaks through the rip neck), so persistent sea that is foam now
     * counts too. */
    if (p->cfg.fusion_mode == RW_FUSION_CURRENT && p->cfg.current_foam)
        for (size_t i = o; i < o + m; i++)
            p->mask.valid[i] |= (uint8_t)(p->mask.sea[i] & p->mask.foam[i]);
    /* Where the flow is meaningless (flat water, glare, unexplained
     * brightness change) the fusion does not count the pixel. */
    if (p->band_in.cmin > 0)
        clear_below(p->mask.valid + o, p->flow.conf + o, m, (uint8_t)p->band_in.cmin);
    /* Mode current: no samples near the frame's edge, where the flow's
     * smoothness and texture filter and the shore's distance transform are
     * cut by the frame. */
    int w = p->w, h = p->h;
    int mg = p->cfg.fusion_mode == RW_FUSION_CURRENT ? p->cfg.margin_px : 0;
    mg = rw_clampi(mg, 0, (w < h ? w : h) / 8); /* a small frame keeps its middle */
    if (mg > 0) {
        int y0 = (int)(o / (size_t)w), y1 = (int)((o + m) / (size_t)w), side = mg;
        for (int y = y0; y < y1; y++) {
            uint8_t *row = p->mask.valid + (size_t)y * w;
            if (y < mg || y >= h - mg) {
                memset(row, 0, (size_t)w);
            } else {
                memset(row, 0, (size_t)side);
                memset(row + w - side, 0, (size_t)side);
            }
        }
    }
}

/* Band b of mode current's cell sums, or of a pass over the cells
 * (band_in.pass): bands of cell rows. */
static void current_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    int cy0 = rw_band_lo(p->cur.ch, b, nb), cy1 = rw_band_lo(p->cur.ch, b + 1, nb);
    if (p->band_in.pass < 0)
        rw_current_gather(&p->cur, p->band_in.u, p->band_in.v, p->band_in.ox, p->band_in.oy,
                          p->band_in.valid, cy0, cy1);
    else
        rw_current_fold_rows(&p->cur, p->band_in.pass, cy0, cy1);
}

int rw_pipeline_push(rw_pipeline *p, const rw_frame *f)
{
    int rc = rw_convert_check(&p->conv, f);
    if (rc != RW_OK)
        return rc;
    size_t n = (size_t)p->w * p->h;
    p->band_frame = f;
    rw_run_bands(&p->runner, p->nbands, convert_mask_band, p);
    p->band_frame = NULL;
    long cnt[3] = {0, 0, 0};
    for (int b = 0; b < p->nbands; b++) /* in band order; integers: exact */
        for (int k = 0; k < 3; k++)
            cnt[k] += p->band_cnt[b][k];
    rw_mask_done(&p->mask, cnt[0], cnt[1], cnt[2]);
    p->st.sea_fraction = (double)p->mask.n_sea / n;
    p->st.foam_fraction = (double)p->mask.n_foam / n;

    /* Frame t is prepared (smoothed, its pyramid) once into slot t mod
     * ring_len. */
    long t = p->st.frames;
    const uint8_t *grey = p->conv.gray;
    if (p->cfg.texture_px > 0) {
        rw_texture_frame_run(&p->tex, grey, &p->runner);
        grey = p->tex.out;
    }
    rc = rw_flow_prepare(&p->flow, (int)(t % p->ring_len), grey, p->flow_p.levels,
                         p->flow_p.presmooth);
    if (rc != RW_OK)
        return rc;
    int comp = p->cfg.motion_compensate;
    if (comp) {
        rc = track_camera(p, t);
        if (rc != RW_OK)
            return rc;
    }
    water_cue(p, t);
    /* sun glitter: the pixels that light up from dark since the last frame */
    p->band_in.gsx = comp && t > 0 ? (int)lround(p->st.cam_dx) : 0;
    p->band_in.gsy = comp && t > 0 ? (int)lround(p->st.cam_dy) : 0;
    rw_run_bands(&p->runner, p->nbands, glare_band, p);
    rw_glare_keep(p->glare_prev, p->conv.val, n);
    rw_glare_add(&p->glare, p->glare_flick);
    p->st.frames++;

    int step = p->cfg.step;
    if (t < step)
        return RW_OK;
    if (!p->cfg.warm_start)
        rw_flow_reset(&p->flow);
    int s0 = (int)((t - step) % p->ring_len), s1 = (int)(t % p->ring_len);
    /* the camera's part of the flow over the step */
    double cx = comp ? p->cam_x[s1] - p->cam_x[s0] : 0, cy = comp ? p->cam_y[s1] - p->cam_y[s0] : 0;
    p->flow.shift_x = rw_clampi((int)lround(cx), -30, 30);
    p->flow.shift_y = rw_clampi((int)lround(cy), -30, 30);
    rc = rw_flow_compute(&p->flow, s0, s1, &p->flow_p);
    if (rc != RW_OK)
        return rc;
    p->st.flow_frames++;
    p->band_in.qx = comp ? (int32_t)lround(cx * RW_QF_ONE) : 0;
    p->band_in.qy = comp ? (int32_t)lround(cy * RW_QF_ONE) : 0;
    double conf_min = p->cfg.conf_min >= 0                      ? p->cfg.conf_min
                      : p->cfg.fusion_mode == RW_FUSION_CURRENT ? 0
                                                                : 0.05; /* -1: auto */
    int cmin = conf_min > 0 ? (int)(conf_min * 255.0 + 0.5) : 0;
    p->band_in.cmin = cmin > 255 ? 255 : cmin;
    rw_run_bands(&p->runner, p->nbands, after_flow_band, p);

    const rw_qf_t *fu, *fv;
    const rw_q14_t *ox, *oy;
    const uint8_t *valid;
    if (p->lut) {
        rc = ground_frame(p, t - step);
        if (rc != RW_OK)
            return rc;
        fu = p->gu;
        fv = p->gv;
        ox = p->gox;
        oy = p->goy;
        valid = p->gvalid;
    } else {
        rc = shore_schedule(p, t - step);
        if (rc != RW_OK)
            return rc;
        fu = p->flow.u;
        fv = p->flow.v;
        ox = p->shore.off_x;
        oy = p->shore.off_y;
        valid = p->mask.valid;
    }
    /* Into the anchor frame's coordinates: anchor pixel q is q + s now. */
    int sx = p->anchor_sx, sy = p->anchor_sy;
    if (comp && (sx || sy)) {
        int w = p->w, h = p->h;
        rw_plane_gather16(p->au, fu, w, h, sx, sy);
        rw_plane_gather16(p->av, fv, w, h, sx, sy);
        rw_plane_gather16(p->aox, ox, w, h, sx, sy);
        rw_plane_gather16(p->aoy, oy, w, h, sx, sy);
        rw_plane_gather8(p->avalid, valid, w, h, sx, sy);
        fu = p->au;
        fv = p->av;
        ox = p->aox;
        oy = p->aoy;
        valid = p->avalid;
    }
    p->fused_ox = ox;
    p->fused_oy = oy;
    /* the foam's time average, in the anchor's pixels */
    if (comp && (sx || sy)) {
        rw_plane_gather8(p->afoam, p->mask.foam, p->w, p->h, sx, sy);
        rw_plane_gather8(p->aseen, p->ones, p->w, p->h, sx, sy);
        rw_timex_add(&p->timex, p->afoam, p->aseen);
    } else {
        rw_timex_add(&p->timex, p->mask.foam, p->ones);
    }
    if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
        /* the mean current: every frame's own flow (the mean averages) */
        long geom = p->st.shore_updates + p->st.reanchors;
        if (p->cfg.current_relative && geom != p->cur_geom_at) {
            current_shore(p, ox, oy);
            p->cur_geom_at = geom;
        }
        p->band_in.u = fu;
        p->band_in.v = fv;
        p->band_in.ox = ox;
        p->band_in.oy = oy;
        p->band_in.valid = valid;
        int nb = p->nbands < p->cur.ch ? p->nbands : p->cur.ch;
        p->band_in.pass = -1; /* the cell sums */
        rw_run_bands(&p->runner, nb, current_band, p);
        p->band_in.pass = 0; /* then the two passes over the cells */
        rw_run_bands(&p->runner, nb, current_band, p);
        p->band_in.pass = 1;
        rw_run_bands(&p->runner, nb, current_band, p);
        rw_current_fold_done(&p->cur);
        return RW_OK;
    }
    /* Exponential flow average, Q10, gain Q8, round half up; the first
     * flow frame starts it. |diff * gain| < 2^16 * 2^8. */
    int32_t g = p->st.flow_frames == 1 ? 256 : p->flow_gain_q8;
    if (g != 256) {
        RW_SIMD_CALL(p->flow.simd, ema16, (p->avg_u, fu, n, g));
        RW_SIMD_CALL(p->flow.simd, ema16, (p->avg_v, fv, n, g));
        fu = p->avg_u;
        fv = p->avg_v;
    } else if (p->flow_gain_q8 != 256) { /* the first frame of an average */
        memcpy(p->avg_u, fu, n * sizeof *fu);
        memcpy(p->avg_v, fv, n * sizeof *fv);
    }
    rw_fusion_add(&p->fusion, fu, fv, ox, oy, valid);
    p->st.hit_fraction = (double)p->fusion.last_hits / n;
    return RW_OK;
}

/* Mode current: the evidence of every cell (cur_z) and the 8-bit
 * likelihood per pixel, interpolated bilinearly between the centres of the
 * cells that have statistics: with z0 = evidence_z, L = z / (2 z0) up to
 * z0 and 1 - z0 / (2 z) beyond (continuous, 0.5 at z0, rising towards 1
 * without saturating, so strong evidence still ranks). */
/* Samples a cell needs before it has evidence: none before the run has
 * watched for fusion.min_watch_s (a record shorter than a few wave periods
 * has too small a scatter for its mean), then samples from a quarter of
 * that time. */
static double current_min_weight(const rw_pipeline *p)
{
    double need = p->cfg.min_watch_s * p->fps;
    if (p->cur.frames < need)
        return INFINITY;
    return need / 4 < 1 ? 1 : need / 4;
}

/* The relative uncertainty of a mean current: the ground scale's (the
 * pose) and the flow gain's spread (RW_FLOW_GAIN_SIGMA of fusion.flow_gain). */
#define RW_FLOW_GAIN_SIGMA 0.05
static double current_rel(const rw_pipeline *p)
{
    double s = p->lut
                   ? rw_pipeline_scale_sigma(&p->cfg, p->lut->pose.height_m, p->lut->pose.pitch_deg)
                   : 0;
    double g = RW_FLOW_GAIN_SIGMA / p->cfg.flow_gain;
    return sqrt(s * s + g * g);
}

/* Cell statistics with the flow's gain divided out: the minimum current is
 * compared with the measured mean as the flow reports it (m_min times the
 * gain), and the means and errors are given in true units. */
static void current_cell(const rw_pipeline *p, int k, rw_current_cell *st)
{
    double g = p->cfg.flow_gain > 0 ? p->cfg.flow_gain : 1;
    rw_current_stats(&p->cur, k, p->cur_min_step * g, current_rel(p), current_min_weight(p), st);
    st->mean_w /= g;
    st->mean_x /= g;
    st->mean_y /= g;
    st->sd /= g;
    st->se /= g;
    st->sigma /= g;
}

/* Band b of the cells' evidence: cell rows b, b + nb, b + 2 nb, ... (each
 * cell's statistics are its own; interleaved, since the cells with
 * statistics, the water, often fill one part of the frame). */
static void current_z_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_current *c = &p->cur;
    for (int cy = b; cy < c->ch; cy += nb)
        for (int k = cy * c->cw; k < (cy + 1) * c->cw; k++) {
            current_cell(p, k, &p->cur_st[k]);
            p->cur_z[k] = p->cur_st[k].weight > 0 ? (float)p->cur_st[k].z : NAN;
        }
}

/* Band b of the likelihood per pixel, bilinear between the cells' centres
 * (reads the evidence of every cell: a run after current_z_band's). */
static void current_lik_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_current *c = &p->cur;
    double z0 = p->cfg.evidence_z, inv = 1.0 / c->cell;
    for (int y = rw_band_lo(p->h, b, nb); y < rw_band_lo(p->h, b + 1, nb); y++) {
        double fy = (y + c->off_y + 0.5) * inv - 0.5;
        int y0 = (int)floor(fy);
        double ty = fy - y0;
        for (int x = 0; x < p->w; x++) {
            double fx = (x + c->off_x + 0.5) * inv - 0.5;
            int x0 = (int)floor(fx);
            double tx = fx - x0, zs = 0, ws = 0;
            for (int j = 0; j < 4; j++) {
                int cx = x0 + (j & 1), cy = y0 + (j >> 1);
                if (cx < 0 || cy < 0 || cx >= c->cw || cy >= c->ch)
                    continue;
                float z = p->cur_z[cy * c->cw + cx];
                if (isnan(z))
                    continue;
                double wgt = ((j & 1) ? tx : 1 - tx) * ((j >> 1) ? ty : 1 - ty);
                zs += wgt * z;
                ws += wgt;
            }
            double z = ws > 0 ? zs / ws : 0;
            double l = 255 * (z <= z0 ? z / (2 * z0) : 1 - z0 / (2 * z));
            p->lik[(size_t)y * p->w + x] = (uint8_t)(l <= 0 ? 0 : (l >= 255 ? 255 : l + 0.5));
        }
    }
}

/* fusion.relative, band b (as current_z_band): which cells are mostly under
 * sun glitter (p->glare_mask, in the frame's own pixels). */
static void current_glare_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_current *c = &p->cur;
    for (int cy = b; cy < c->ch; cy += nb)
        for (int cx = 0; cx < c->cw; cx++) {
            int n = 0, g = 0;
            for (int y = cy * c->cell - c->off_y; y < (cy + 1) * c->cell - c->off_y; y++)
                for (int x = cx * c->cell - c->off_x; x < (cx + 1) * c->cell - c->off_x; x++) {
                    long i = rw_pipeline_cur_index(p, x, y);
                    if (i < 0)
                        continue;
                    n++;
                    g += p->glare_mask[i] != 0;
                }
            p->cur_glare[(size_t)cy * c->cw + cx] = 2 * g > n;
        }
}

/* fusion.relative, band b (as current_z_band): each cell's reference along
 * the shore from every cell's statistics (a run after current_z_band's and
 * current_glare_band's). */
static void current_ref_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_current *c = &p->cur;
    for (int cy = b; cy < c->ch; cy += nb)
        for (int k = cy * c->cw; k < (cy + 1) * c->cw; k++) {
            double ref, se;
            if (p->cur_st[k].weight > 0 &&
                rw_current_reference(c, p->cur_st, p->cur_glare, k, &ref, &se)) {
                p->cur_ref[k] = (float)ref;
                p->cur_ref_se[k] = (float)se;
            } else {
                p->cur_ref[k] = NAN;
            }
        }
}

/* fusion.relative, band b: each cell's mean offshore current becomes its
 * excess over the reference, its error the two errors together (and the
 * scale error of the excess), its evidence that excess's over the minimum
 * current; a cell without a reference has none (a run after
 * current_ref_band's: it changes the statistics the references read). */
static void current_rel_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_current *c = &p->cur;
    double rel = current_rel(p), m_min = p->cur_min_step;
    for (int cy = b; cy < c->ch; cy += nb)
        for (int k = cy * c->cw; k < (cy + 1) * c->cw; k++) {
            rw_current_cell *st = &p->cur_st[k];
            if (!(st->weight > 0))
                continue;
            if (isnan(p->cur_ref[k])) {
                st->weight = 0;
                p->cur_z[k] = NAN;
                continue;
            }
            rw_current_excess(st, p->cur_ref[k], p->cur_ref_se[k], m_min, rel);
            p->cur_z[k] = (float)st->z;
        }
}

static void current_likelihood(rw_pipeline *p)
{
    int nb = p->nbands < p->cur.ch ? p->nbands : p->cur.ch;
    rw_run_bands(&p->runner, nb, current_z_band, p);
    if (p->cfg.current_relative) {
        rw_run_bands(&p->runner, nb, current_glare_band, p);
        rw_run_bands(&p->runner, nb, current_ref_band, p);
        rw_run_bands(&p->runner, nb, current_rel_band, p);
    }
    rw_run_bands(&p->runner, p->nbands, current_lik_band, p);
}

/* Mode current: each region's evidence and mean current from the cells
 * under its pixels (pixel-weighted; the uncertainty as the cells' RMS,
 * since neighbouring cells are not independent). */
static void current_region_stats(rw_pipeline *p)
{
    rw_current *c = &p->cur;
    for (int r = 0; r < p->regions.n; r++) {
        rw_region *rg = &p->regions.reg[r];
        double n = 0, zs = 0, ws = 0, s2 = 0, xs = 0, ys = 0, zmax = -INFINITY, neff = 0;
        /* the shape: moments of the pixels' positions (ground metres with a
         * table, else working pixels) and the mean offshore direction */
        double m0 = 0, mx = 0, my = 0, mxx = 0, mxy = 0, myy = 0, ox = 0, oy = 0;
        for (int y = rg->y0; y <= rg->y1; y++)
            for (int x = rg->x0; x <= rg->x1; x++) {
                size_t i = (size_t)y * p->w + x;
                if (p->regions.label[i] != rg->label)
                    continue;
                double px = x, py = y;
                if (p->lut) {
                    long ic = rw_pipeline_cur_index(p, x, y);
                    if (ic < 0 || p->lut->cell[ic] < 0)
                        continue;
                    px = p->lut->pos_x[ic] / 256.0;
                    py = p->lut->pos_y[ic] / 256.0;
                }
                m0++;
                mx += px;
                my += py;
                mxx += px * px;
                mxy += px * py;
                myy += py * py;
                if (p->fused_ox) { /* offshore: ground (east, north) or image (x, y) */
                    ox += p->fused_ox[i];
                    oy += p->fused_oy[i];
                }
                /* the cells' statistics of this update (current_z_band) */
                const rw_current_cell *st = &p->cur_st[rw_current_cell_index(c, x, y)];
                if (st->weight <= 0)
                    continue;
                n++;
                zs += st->z;
                ws += st->mean_w;
                s2 += st->sigma * st->sigma;
                xs += st->mean_x;
                ys += st->mean_y;
                if (st->z > zmax) {
                    zmax = st->z;
                    neff = st->n_eff;
                }
            }
        rg->aspect = INFINITY;
        double on = sqrt(ox * ox + oy * oy);
        if (m0 > 1 && on > 0) {
            /* ground positions run east, north; the image's y runs down, as
             * its offshore vectors do */
            double ex = mx / m0, ey = my / m0;
            double cxx = mxx / m0 - ex * ex, cxy = mxy / m0 - ex * ey, cyy = myy / m0 - ey * ey;
            double nx = ox / on, ny = oy / on; /* across the shore */
            double across = nx * nx * cxx + 2 * nx * ny * cxy + ny * ny * cyy;
            double along = ny * ny * cxx - 2 * nx * ny * cxy + nx * nx * cyy;
            rg->aspect = along > 0 ? sqrt((across > 0 ? across : 0) / along) : INFINITY;
        }
        if (n > 0) {
            rg->z_peak = zmax;
            rg->z_mean = zs / n;
            rg->cur_w = ws / n;
            rg->cur_sigma = sqrt(s2 / n);
            rg->cur_x = xs / n;
            rg->cur_y = ys / n;
            rg->cur_neff = neff;
            /* without a table the current is in image pixels: its
             * direction and speed (the share of frames takes them from its
             * flow sums; with a table rw_ground gives the heading) */
            if (!p->lut) {
                rg->dir_deg = atan2(rg->cur_x, -rg->cur_y) * 180.0 / 3.14159265358979323846;
                if (rg->dir_deg < 0)
                    rg->dir_deg += 360.0;
                rg->speed_px = sqrt(rg->cur_x * rg->cur_x + rg->cur_y * rg->cur_y);
            }
        }
    }
}

/* Band b of the shore's direction per pixel and the foam's share. */
static void timex_dir_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    int y0 = rw_band_lo(p->h, b, nb), y1 = rw_band_lo(p->h, b + 1, nb);
    /* the shore's direction in the image: the offshore vector turned by 90
     * degrees; on the ground (east, north) it is turned there and taken into
     * the image through the inverse of the table's Jacobian */
    for (int y = y0; y < y1; y++)
        for (int x = 0; x < p->w; x++) {
            size_t i = (size_t)y * p->w + x;
            double tx = -p->fused_oy[i], ty = p->fused_ox[i];
            if (p->lut) {
                long ic = rw_pipeline_cur_index(p, x, y);
                double u = 0, v = 0;
                if (ic >= 0 && p->lut->cell[ic] >= 0) {
                    const int32_t *J = p->lut->jac + 4 * ic;
                    double a = J[0], bb = J[1], c = J[2], d = J[3], det = a * d - bb * c;
                    if (det != 0) {
                        u = (d * tx - bb * ty) / det;
                        v = (-c * tx + a * ty) / det;
                    }
                }
                tx = u;
                ty = v;
            }
            double len = sqrt(tx * tx + ty * ty);
            p->shore_tx[i] = (rw_q14_t)(len > 0 ? lround(tx / len * 16384) : 0);
            p->shore_ty[i] = (rw_q14_t)(len > 0 ? lround(ty / len * 16384) : 0);
        }
    rw_timex_fraction_rows(&p->timex, p->band_in.min_frames, y0, y1);
}

/* Band b of the gap score (reads the fractions of every row: a run after
 * timex_dir_band's). */
static void timex_gap_band(void *arg, int b, int nb)
{
    rw_pipeline *p = arg;
    rw_timex_gap_rows(&p->timex, p->shore_tx, p->shore_ty, p->band_in.reach, p->gap,
                      rw_band_lo(p->h, b, nb), rw_band_lo(p->h, b + 1, nb));
}

void rw_pipeline_glare(rw_pipeline *p)
{
    double per_frame = p->cfg.glare_rate_min / p->fps; /* births per pixel per frame */
    uint32_t rate = (uint32_t)((per_frame < 1 ? per_frame : 1) * 65536.0 + 0.5);
    long sea = 0, cover = rw_glare_cover(&p->glare, p->mask.sea, p->cfg.glare_block_px, rate,
                                         p->glare_mask, &sea);
    p->st.glare_sea_px = sea;
    p->st.glare_cover = sea > 0 ? (double)cover / sea : 0;
}

/* The timex gap score per pixel, reaching timex.reach_m (ground: over the
 * raster's cell size) or timex.reach_px each side. */
void rw_pipeline_timex_gap(rw_pipeline *p)
{
    if (!p->fused_ox)
        return;
    double reach = p->lut && p->lut->cell_m > 0 ? p->cfg.timex_reach_m / p->lut->cell_m
                                                : p->cfg.timex_reach_px;
    p->band_in.reach = reach < 1 ? 1 : (reach > 4096 ? 4096 : (int)(reach + 0.5));
    p->band_in.min_frames = (int)(p->fps + 0.5);
    rw_run_bands(&p->runner, p->nbands, timex_dir_band, p);
    rw_run_bands(&p->runner, p->nbands, timex_gap_band, p);
}

int rw_pipeline_update_regions(rw_pipeline *p)
{
    rw_pipeline_glare(p);
    int cur = p->cfg.fusion_mode == RW_FUSION_CURRENT;
    if (cur)
        current_likelihood(p);
    else
        rw_fusion_likelihood(&p->fusion, p->lik);
    int thr = (int)(p->cfg.threshold * 255.0 + 0.5);
    /* mode current: a region holding several cores of twice the evidence
     * threshold (likelihood 0.75 at the default) is split among them */
    int core = (int)(255.0 * (1 - p->cfg.evidence_z / (2 * 2 * p->cfg.evidence_z)) + 0.5);
    int rc = cur ? rw_regions_find_split(&p->regions, p->lik, thr, core < thr + 1 ? thr + 1 : core,
                                         p->cfg.min_area_px, NULL, NULL, NULL)
                 : rw_regions_find(&p->regions, p->lik, thr, p->cfg.min_area_px, p->fusion.sum_x,
                                   p->fusion.sum_y, p->fusion.hits);
    if (rc == RW_OK && cur) {
        current_region_stats(p);
        /* a rip is a jet across the shore: a strip along it (the seaward
         * edge of the breaking) is not one */
        int keep = 0;
        /* and it holds a core: the threshold gives a region's extent, a
         * cell at twice the evidence its existence */
        double zcore = p->cfg.need_core ? 2 * p->cfg.evidence_z : -INFINITY;
        for (int r = 0; r < p->regions.n; r++)
            if (p->regions.reg[r].aspect >= p->cfg.min_aspect && p->regions.reg[r].z_peak >= zcore)
                p->regions.reg[keep++] = p->regions.reg[r];
        p->regions.n = keep;
    }
    if (rc != RW_OK || !p->lut || p->cfg.min_area_m2 <= 0)
        return rc;
    /* On the ground, also the smallest rip worth an alert in m^2: the area
     * of a region is the sum of |det J| (Q16 m/px squared) of its pixels. */
    int keep = 0;
    for (int r = 0; r < p->regions.n; r++) {
        const rw_region *rg = &p->regions.reg[r];
        double area = 0;
        for (int y = rg->y0; y <= rg->y1; y++)
            for (int x = rg->x0; x <= rg->x1; x++) {
                size_t i = (size_t)y * p->w + x;
                long ic = rw_pipeline_cur_index(p, x, y);
                if (p->regions.label[i] != rg->label || ic < 0)
                    continue;
                const int32_t *J = p->lut->jac + 4 * ic;
                area += fabs((double)J[0] * J[3] - (double)J[1] * J[2]);
            }
        if (area / 4294967296.0 >= p->cfg.min_area_m2)
            p->regions.reg[keep++] = *rg;
    }
    p->regions.n = keep;
    return RW_OK;
}

void rw_pipeline_mean_current(const rw_pipeline *p, int x, int y, double *vx, double *vy,
                              double *ev, int *ok)
{
    *vx = *vy = *ev = 0;
    *ok = 0;
    if (x < 0 || y < 0 || x >= p->w || y >= p->h)
        return;
    double mx, my;
    if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
        rw_current_cell st;
        int k = rw_current_cell_index(&p->cur, x, y);
        current_cell(p, k, &st);
        if (st.weight <= 0)
            return;
        mx = st.mean_x;
        my = st.mean_y;
        /* fusion.relative: the evidence of the last region update (the
         * excess over the water along the shore; none without a reference) */
        *ev = !p->cfg.current_relative ? st.z : (p->cur_st[k].weight > 0 ? p->cur_st[k].z : 0);
    } else {
        size_t i = (size_t)y * p->w + x;
        if (!p->fusion.n_valid || p->fusion.n_valid[i] <= 0)
            return;
        mx = (double)p->fusion.mean_x[i] / p->fusion.n_valid[i];
        my = (double)p->fusion.mean_y[i] / p->fusion.n_valid[i];
        *ev = p->lik[i] / 255.0;
    }
    if (p->lut) {
        /* (east, north) m per step -> px per step: J^-1 (J: Q16 m per px) */
        long ic = rw_pipeline_cur_index(p, x, y);
        if (ic < 0 || p->lut->cell[ic] < 0)
            return;
        const int32_t *J = p->lut->jac + 4 * ic;
        double a = J[0] / 65536.0, b = J[1] / 65536.0, c = J[2] / 65536.0, d = J[3] / 65536.0;
        double det = a * d - b * c;
        if (fabs(det) < 1e-12)
            return;
        double u = (d * mx - b * my) / det, v = (-c * mx + a * my) / det;
        mx = u;
        my = v;
    }
    *vx = mx * p->fps / p->cfg.step;
    *vy = my * p->fps / p->cfg.step;
    /* a pixel at the horizon's edge of the table can give a huge inverse */
    *ok = isfinite(*vx) && isfinite(*vy) && fabs(*vx) < 1e4 && fabs(*vy) < 1e4;
    if (!*ok)
        *vx = *vy = 0;
}

int rw_pipeline_finish(rw_pipeline *p)
{
    int rc = rw_pipeline_update_regions(p);
    if (rc != RW_OK)
        return rc;
    rw_resize_bilinear_u8(p->lik, p->w, p->h, p->lik_full, p->in_w, p->in_h);
    rw_heatmap_render(p->lik_full, p->bg_rgb, p->in_w, p->in_h, p->cfg.heatmap_alpha, p->heat_rgb);
    return RW_OK;
}
