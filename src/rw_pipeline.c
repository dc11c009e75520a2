/* rw_pipeline.c - the core per-frame loop in one memory block. */
#include "rw_pipeline.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"
#include "rw_heatmap.h"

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
    rw_convert_layout(&p->conv, a, p->in_w, p->in_h, w, h);
    rw_mask_layout(&p->mask, a, w, h);
    rw_flow_layout(&p->flow, a, w, h, p->cfg.levels, p->cfg.step + 1);
    rw_shore_layout(&p->shore, a, w, h);
    rw_fusion_layout(&p->fusion, a, w, h, p->window_frames);
    rw_regions_layout(&p->regions, a, w, h, p->cfg.max_regions);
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
        p->gu = rw_arena_array(a, n, sizeof *p->gu);
        p->gv = rw_arena_array(a, n, sizeof *p->gv);
        p->gox = rw_arena_array(a, n, sizeof *p->gox);
        p->goy = rw_arena_array(a, n, sizeof *p->goy);
        p->gvalid = rw_arena_alloc(a, n);
    }
    p->lik = rw_arena_alloc(a, n);
    p->lik_full = rw_arena_alloc(a, nin);
    p->bg_rgb = rw_arena_array(a, nin, 3);
    p->heat_rgb = rw_arena_array(a, nin, 3);
}

static void setup(rw_pipeline *p, const rw_config *c, int in_w, int in_h, double fps)
{
    memset(p, 0, sizeof *p);
    p->cfg = *c;
    p->in_w = in_w;
    p->in_h = in_h;
    p->fps = fps;
    rw_work_size(in_w, in_h, c->max_side, &p->w, &p->h);
    p->window_frames = rw_pipeline_window_frames(c, fps);
    p->cap_cells = c->max_cells > 0 ? c->max_cells : 2L * p->w * p->h;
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
    if (in_w < 1 || in_h < 1 || in_w > 16384 || in_h > 16384 || fps <= 0)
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
    rw_flow_params_from_config(c, &p->flow_p);
    if (rw_flow_params_check(&p->flow_p, NULL, 0) != RW_OK)
        return RW_EINVAL;
    p->shore_p.canny_low = c->canny_low;
    p->shore_p.canny_high = c->canny_high;
    p->shore_p.land_side = c->land_side;
    memset(p->shore.off_x, 0, (size_t)p->w * p->h * sizeof *p->shore.off_x);
    memset(p->shore.off_y, 0, (size_t)p->w * p->h * sizeof *p->shore.off_y);
    /* The noise floor is per frame; the flow spans `step` frames. On the
     * ground it is in m/s, the ground flow in metres per step. */
    rw_fusion_reset(&p->fusion, c->half_angle_deg,
                    c->ground_mode ? c->speed_min_ms * c->step / fps : c->speed_min * c->step);
    double fl = c->speed_min * c->step * RW_QF_ONE;
    p->floor2_px = (int64_t)(fl * fl + 0.5);
    memset(p->bg_rgb, 0, (size_t)in_w * in_h * 3);
    double mem_frames = c->flow_memory_s * fps;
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
    return RW_OK;
}

/* Shoreline and offshore direction on the ground raster of the table. */
static int ground_shore(rw_pipeline *p)
{
    const rw_lut *l = p->lut;
    int rc = rw_shore_resize(&p->gshore, l->gw, l->gh);
    if (rc != RW_OK)
        return rc;
    size_t nc = (size_t)l->gw * l->gh;
    /* Cells no pixel sees count as sea: they add no false shoreline next to
     * the sea, and land next to them is land on the footprint's edge. */
    for (size_t c = 0; c < nc; c++)
        p->gsea[c] = l->cell_pix[c] < 0 ? 1 : p->mask.sea[l->cell_pix[c]];
    rw_shore_params sp = p->shore_p;
    sp.land_side = RW_SIDE_AUTO;
    rc = rw_shore_update(&p->gshore, p->gsea, &sp);
    if (rc != RW_OK)
        return rc;
    int fallback = 0;
    if (p->gshore.n_canny == 0) {
        /* The paper's fallback: the land-side image edge is the shoreline.
         * Mark the cells seen from that edge as land and run again. */
        int side = p->cfg.land_side == RW_SIDE_AUTO ? RW_SIDE_BOTTOM : p->cfg.land_side;
        int w = p->w, h = p->h;
        for (size_t c = 0; c < nc; c++) {
            int32_t pi = l->cell_pix[c];
            if (pi < 0)
                continue;
            int x = pi % w, y = pi / w;
            if ((side == RW_SIDE_BOTTOM && y == h - 1) || (side == RW_SIDE_TOP && y == 0) ||
                (side == RW_SIDE_LEFT && x == 0) || (side == RW_SIDE_RIGHT && x == w - 1))
                p->gsea[c] = 0;
        }
        rc = rw_shore_update(&p->gshore, p->gsea, &sp);
        if (rc != RW_OK)
            return rc;
        fallback = 1;
        p->st.side_used = side;
    } else {
        p->st.side_used = p->gshore.side_used;
    }
    p->st.n_canny = p->gshore.n_canny;
    p->st.used_fallback = fallback;
    return RW_OK;
}

/* Ground flow (J f), offshore vectors and validity per working pixel. */
static int ground_frame(rw_pipeline *p, long flow_index)
{
    const rw_lut *l = p->lut;
    size_t n = (size_t)p->w * p->h;
    if (!p->have_shore || flow_index % p->cfg.shore_interval == 0) {
        int rc = ground_shore(p);
        if (rc != RW_OK)
            return rc;
        p->have_shore = 1;
        p->st.shore_updates++;
        for (size_t i = 0; i < n; i++) {
            int32_t c = l->cell[i];
            p->gox[i] = c < 0 ? 0 : p->gshore.off_x[c];
            p->goy[i] = c < 0 ? 0 : (rw_q14_t)-p->gshore.off_y[c]; /* raster rows run south */
        }
    }
    for (size_t i = 0; i < n; i++) {
        const int32_t *J = l->jac + 4 * i;
        int32_t u = p->flow.u[i], v = p->flow.v[i];
        /* Q16 m/px * Q10 px = Q26 m -> Q10 m, rounded half up, saturated */
        int64_t ge = ((int64_t)J[0] * u + (int64_t)J[1] * v + (1 << 15)) >> 16;
        int64_t gn = ((int64_t)J[2] * u + (int64_t)J[3] * v + (1 << 15)) >> 16;
        p->gu[i] = rw_sat16(rw_sat32(ge));
        p->gv[i] = rw_sat16(rw_sat32(gn));
        /* The image-plane noise floor still applies: measurement noise is
         * in pixels, whatever a pixel covers on the ground. */
        int64_t ff = (int64_t)u * u + (int64_t)v * v;
        p->gvalid[i] = (uint8_t)(p->mask.valid[i] && l->cell[i] >= 0 && ff >= p->floor2_px);
    }
    return RW_OK;
}

int rw_pipeline_push(rw_pipeline *p, const rw_frame *f)
{
    int rc = rw_convert_frame(&p->conv, f);
    if (rc != RW_OK)
        return rc;
    size_t n = (size_t)p->w * p->h;
    rw_mask_update(&p->mask, p->conv.hue2, p->conv.sat, p->conv.val, &p->mask_p);
    p->st.sea_fraction = (double)p->mask.n_sea / n;
    p->st.foam_fraction = (double)p->mask.n_foam / n;

    /* Frame t is prepared (smoothed, its pyramid) once into slot t mod
     * ring_len. */
    long t = p->st.frames;
    rc = rw_flow_prepare(&p->flow, (int)(t % p->ring_len), p->conv.gray, p->flow_p.levels,
                         p->flow_p.presmooth);
    if (rc != RW_OK)
        return rc;
    p->st.frames++;

    int step = p->cfg.step;
    if (t < step)
        return RW_OK;
    if (!p->cfg.warm_start)
        rw_flow_reset(&p->flow);
    rc = rw_flow_compute(&p->flow, (int)((t - step) % p->ring_len), (int)(t % p->ring_len),
                         &p->flow_p);
    if (rc != RW_OK)
        return rc;
    p->st.flow_frames++;
    /* Where the flow is meaningless (flat water, glare, unexplained
     * brightness change) the fusion does not count the pixel. */
    if (p->cfg.conf_min > 0) {
        int cmin = (int)(p->cfg.conf_min * 255.0 + 0.5);
        for (size_t i = 0; i < n; i++)
            if (p->flow.conf[i] < cmin)
                p->mask.valid[i] = 0;
    }

    if (p->lut) {
        rc = ground_frame(p, t - step);
        if (rc != RW_OK)
            return rc;
        rw_fusion_add(&p->fusion, p->gu, p->gv, p->gox, p->goy, p->gvalid);
        p->st.hit_fraction = (double)p->fusion.last_hits / n;
        return RW_OK;
    }
    if (!p->have_shore || (t - step) % p->cfg.shore_interval == 0) {
        rc = rw_shore_update(&p->shore, p->mask.sea, &p->shore_p);
        if (rc != RW_OK)
            return rc;
        p->have_shore = 1;
        p->st.shore_updates++;
        p->st.n_canny = p->shore.n_canny;
        p->st.used_fallback = p->shore.used_fallback;
        p->st.side_used = p->shore.side_used;
    }
    /* Exponential flow average, Q10, gain Q8, round half up; the first
     * flow frame starts it. |diff * gain| < 2^16 * 2^8. */
    int32_t g = p->st.flow_frames == 1 ? 256 : p->flow_gain_q8;
    for (size_t i = 0; i < n; i++) {
        p->avg_u[i] = rw_sat16(p->avg_u[i] + (((p->flow.u[i] - p->avg_u[i]) * g + 128) >> 8));
        p->avg_v[i] = rw_sat16(p->avg_v[i] + (((p->flow.v[i] - p->avg_v[i]) * g + 128) >> 8));
    }
    rw_fusion_add(&p->fusion, p->avg_u, p->avg_v, p->shore.off_x, p->shore.off_y, p->mask.valid);
    p->st.hit_fraction = (double)p->fusion.last_hits / n;
    return RW_OK;
}

int rw_pipeline_update_regions(rw_pipeline *p)
{
    rw_fusion_likelihood(&p->fusion, p->lik);
    int thr = (int)(p->cfg.threshold * 255.0 + 0.5);
    int rc = rw_regions_find(&p->regions, p->lik, thr, p->cfg.min_area_px, p->fusion.sum_x,
                             p->fusion.sum_y, p->fusion.hits);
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
                if (p->regions.label[i] != rg->label)
                    continue;
                const int32_t *J = p->lut->jac + 4 * i;
                area += fabs((double)J[0] * J[3] - (double)J[1] * J[2]);
            }
        if (area / 4294967296.0 >= p->cfg.min_area_m2)
            p->regions.reg[keep++] = *rg;
    }
    p->regions.n = keep;
    return RW_OK;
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
