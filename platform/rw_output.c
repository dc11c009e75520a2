/* rw_output.c - the output files of a run: likelihood.pgm, glare.pgm,
 * heatmap.png, the pictures, rips.json and (with a camera pose)
 * rips.geojson, each written atomically. */
#include "rw_output.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_alertfeed.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_georip.h"
#include "rw_heatmap.h"
#include "rw_picture.h"
#include "rw_pnm.h"

static const char *side_name(int s)
{
    static const char *names[] = {"auto", "bottom", "top", "left", "right"};
    return s >= 0 && s <= 4 ? names[s] : "?";
}

static void json_num(FILE *f, double v, const char *fmt)
{
    if (isfinite(v))
        fprintf(f, fmt, v);
    else
        fprintf(f, "null");
}

static void json_geo_regions(FILE *f, const rw_pipeline *p, const rw_georegion *g)
{
    double sx = rw_pipeline_sx(p), sy = rw_pipeline_sy(p);
    fprintf(f, "  \"regions\": [");
    for (int i = 0; i < p->regions.n; i++) {
        const rw_region *r = &p->regions.reg[i];
        fprintf(f,
                "%s\n    {\"id\": %d, \"centroid_px\": [%.1f, %.1f], \"area_px\": %.0f, "
                "\"bbox_px\": [%.0f, %.0f, %.0f, %.0f], \"mean_likelihood\": %.3f, "
                "\"peak_likelihood\": %.3f",
                i ? "," : "", i + 1, (r->cx + 0.5) * sx - 0.5, (r->cy + 0.5) * sy - 0.5,
                r->area_px * sx * sy, r->x0 * sx, r->y0 * sy, (r->x1 + 1) * sx - 1,
                (r->y1 + 1) * sy - 1, r->mean_l, r->peak_l);
        if (p->cfg.fusion_mode == RW_FUSION_CURRENT)
            fprintf(f,
                    ", \"evidence_peak\": %.2f, \"evidence_mean\": %.2f, "
                    "\"effective_samples\": %.1f, \"aspect\": %.2f",
                    r->z_peak, r->z_mean, r->cur_neff, isfinite(r->aspect) ? r->aspect : -1.0);
        if (g) {
            fprintf(f,
                    ", \"centroid_lat\": %.7f, \"centroid_lon\": %.7f, \"area_m2\": %.1f, "
                    "\"offshore_speed_m_s\": %.3f, \"offshore_speed_sigma_m_s\": %.3f, "
                    "\"speed_m_s\": %.3f, \"heading_deg\": %.1f, \"heading_sigma_deg\": %.1f, "
                    "\"polygon\": [",
                    g[i].lat, g[i].lon, g[i].area_m2, g[i].offshore_m_s, g[i].offshore_sigma_m_s,
                    g[i].speed_m_s, g[i].heading_deg, p->cfg.yaw_sigma_deg);
            for (int k = 0; k < g[i].npoly; k++)
                fprintf(f, "%s[%.7f, %.7f]", k ? ", " : "", g[i].poly_lat[k], g[i].poly_lon[k]);
            fprintf(f, "]}");
        } else if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
            /* the mean current in the image: px (working) per step -> input px per frame
             * (with a table the current is on the ground: null here) */
            double u = p->lut ? NAN : 1.0 / p->cfg.step * sx;
            fprintf(f, ", \"flow_direction_deg\": ");
            json_num(f, p->lut ? NAN : r->dir_deg, "%.1f");
            fprintf(f, ", \"offshore_speed_px_per_frame\": ");
            json_num(f, r->cur_w * u, "%.4f");
            fprintf(f, ", \"offshore_speed_sigma_px_per_frame\": ");
            json_num(f, r->cur_sigma * u, "%.4f");
            fprintf(f, "}");
        } else {
            fprintf(f, ", \"flow_direction_deg\": %.1f, \"flow_speed_px_per_frame\": %.4f}",
                    r->dir_deg, r->speed_px / p->cfg.step * sx);
        }
    }
    fprintf(f, "%s]", p->regions.n ? "\n  " : "");
}

/* Every alert raised in the run: when its region was first seen, raised
 * and cleared (stream seconds), and its values when raised and at its
 * strongest. */
static void json_alerts(FILE *f, const rw_pipeline *p, const rw_alertfeed *af)
{
    if (!af)
        return;
    const rw_alert_record *h;
    long dropped;
    int n = rw_alertfeed_history(af, &h, &dropped);
    const rw_alerts *a = rw_alertfeed_alerts(af);
    fprintf(f,
            ",\n  \"alerts\": {\"raised\": %ld, \"active\": %d, \"not_listed\": %ld, "
            "\"persist_s\": %.4g, \"clear_s\": %.4g, \"update_s\": %.4g, \"list\": [",
            a->raised_total, rw_alerts_active(a), dropped, a->par.persist_s, a->par.clear_s,
            p->cfg.alert_update_frames / p->fps);
    for (int i = 0; i < n; i++) {
        const rw_alert_record *r = &h[i];
        fprintf(f,
                "%s\n    {\"id\": %u, \"first_seen_s\": %.2f, \"raised_s\": %.2f, "
                "\"cleared_s\": ",
                i ? "," : "", r->id, r->first_seen_s, r->raised_s);
        json_num(f, r->cleared_s, "%.2f");
        fprintf(f, ", \"last_seen_s\": %.2f", r->last_seen_s);
        const rw_alert_obs *o[2] = {&r->at_raise, &r->best};
        const char *name[2] = {"at_raise", "strongest"};
        for (int k = 0; k < 2; k++) {
            fprintf(f, ", \"%s\": {", name[k]);
            if (o[k]->has_geo && o[k]->stale)
                fprintf(f,
                        "\"lat\": null, \"lon\": null, \"position_stale\": true, "
                        "\"area_m2\": %.1f, \"offshore_speed_m_s\": %.3f, "
                        "\"offshore_speed_sigma_m_s\": %.3f, \"heading_deg\": %.1f, ",
                        o[k]->area, o[k]->speed_m_s, o[k]->speed_sigma_m_s, o[k]->heading_deg);
            else if (o[k]->has_geo)
                fprintf(f,
                        "\"lat\": %.7f, \"lon\": %.7f, \"area_m2\": %.1f, "
                        "\"offshore_speed_m_s\": %.3f, \"offshore_speed_sigma_m_s\": %.3f, "
                        "\"heading_deg\": %.1f, ",
                        o[k]->lat_deg, o[k]->lon_deg, o[k]->area, o[k]->speed_m_s,
                        o[k]->speed_sigma_m_s, o[k]->heading_deg);
            else
                fprintf(f, "\"centroid_px\": [%.1f, %.1f], \"area_px\": %.0f, ", o[k]->x, o[k]->y,
                        o[k]->area);
            if (o[k]->has_geo)
                fprintf(f, "\"centroid_px\": [%.1f, %.1f], ", o[k]->px, o[k]->py);
            fprintf(f, "\"evidence\": %.2f, \"peak_likelihood\": %.3f, \"mean_likelihood\": %.3f}",
                    o[k]->evidence, o[k]->peak_l, o[k]->mean_l);
        }
        fprintf(f, "}");
    }
    fprintf(f, "%s]}", n ? "\n  " : "");
}

static int write_json(const char *path, const rw_pipeline *p, const rw_run_info *ri,
                      const rw_georegion *g)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return RW_ERRNO(errno);
    fprintf(f, "{\n  \"ripwatch_version\": \"%s\",\n  \"input\": {\"path\": ", RW_VERSION);
    rw_json_string(f, ri->input);
    fprintf(f,
            ", \"width\": %d, \"height\": %d, \"fps\": %.6g, \"fps_source\": \"%s\", "
            "\"frames\": %ld, \"frames_with_flow\": %ld, \"complete\": %s, \"error\": ",
            p->in_w, p->in_h, p->fps, ri->fps_source ? ri->fps_source : "input", p->st.frames,
            p->st.flow_frames, ri->complete ? "true" : "false");
    if (ri->error)
        rw_json_string(f, ri->error);
    else
        fprintf(f, "null");
    if (ri->sequence)
        fprintf(f, ", \"start_number\": %ld", ri->start_number);
    else
        fprintf(f, ", \"start_number\": null");
    fprintf(f, "},\n  \"working\": {\"width\": %d, \"height\": %d, \"max_side\": %d, \"chosen\": ",
            p->w, p->h, p->cfg.max_side);
    if (ri->calibration)
        fprintf(f, "\"calibration\", \"calibration\": %s},\n", ri->calibration);
    else
        fprintf(f, "\"config\"},\n");
    if (p->lut) {
        const rw_lut *l = p->lut;
        fprintf(f, "  \"coordinates\": \"ground\",\n  \"note\": \"positions in WGS84 "
                   "latitude/longitude (polygon vertices as [lat, lon]), areas in m^2, speeds "
                   "in m/s, headings in degrees clockwise from true north\",\n");
        fprintf(f, "  \"pose\": {\"source\": ");
        rw_json_string(f, ri->pose_source ? ri->pose_source : "config");
        fprintf(f,
                ", \"lat_deg\": %.7f, \"lon_deg\": %.7f, \"height_m\": %.2f, \"yaw_deg\": "
                "%.2f, \"pitch_deg\": %.2f, \"roll_deg\": %.2f, \"lut_rebuilds\": %ld, "
                "\"frames_without_position\": %ld, \"last_frame_without_position\": %s},\n",
                l->pose.lat_deg, l->pose.lon_deg, l->pose.height_m, l->pose.yaw_deg,
                l->pose.pitch_deg, l->pose.roll_deg, ri->lut_rebuilds, ri->frames_without_position,
                ri->last_without_position ? "true" : "false");
        fprintf(f,
                "  \"embedding\": {\"q0_lat\": %.7f, \"q0_lon\": %.7f, \"earth_radius_m\": "
                "%.1f, \"ground_pixels\": %ld, \"raster\": [%d, %d], \"cell_m\": %.3f},\n",
                l->q0_lat, l->q0_lon, l->R, l->n_ground, l->gw, l->gh, l->cell_m);
    } else {
        fprintf(f, "  \"coordinates\": \"image\",\n  \"note\": \"no camera pose: positions are "
                   "input pixels, directions are in the image plane (0 deg = image top, 90 = "
                   "right)\",\n");
    }
    fprintf(f, "  \"likelihood_frames\": %ld,\n", rw_pipeline_likelihood_frames(p));
    fprintf(f,
            "  \"flow_step\": {\"frames\": %d, \"chosen\": \"%s\", \"gsd_m_per_px\": %.4f, "
            "\"flow_memory_s\": %.3f},\n",
            p->cfg.step,
            p->cfg.fusion_mode == RW_FUSION_CURRENT
                ? "fusion.step_s"
                : (ri->step_auto ? (ri->gsd_m > 0 ? "auto" : "auto (no pose: 2)") : "config"),
            ri->gsd_m, p->cfg.flow_memory_s);
    static const char *const cue_names[] = {"auto", "colour", "motion"};
    fprintf(f,
            "  \"water_cue\": {\"mode\": \"%s\", \"decided_last\": \"%s\", \"motion_frames\": %ld, "
            "\"agreement\": %.3f, \"motion_water_in_colour\": %.3f, \"separation\": %.3f, "
            "\"sea_fraction\": %.3f},\n",
            cue_names[p->cfg.water_cue < 0 || p->cfg.water_cue > 2 ? 0 : p->cfg.water_cue],
            p->st.cue_motion ? "motion" : "colour", p->st.cue_motion_frames, p->st.cue_agreement,
            p->st.cue_cover, p->st.cue_separation, p->st.sea_fraction);
    fprintf(f,
            "  \"camera_motion\": {\"compensated\": %s, \"frames\": %ld, \"land_frames\": %ld, "
            "\"max_step_px\": %.3f, \"path_px\": %.2f, \"offset_px\": [%d, %d], "
            "\"reanchors\": %ld},\n",
            p->cfg.motion_compensate ? "true" : "false", p->st.motion_frames,
            p->st.motion_land_frames, p->st.cam_max_step, p->st.cam_path, p->anchor_sx,
            p->anchor_sy, p->st.reanchors);
    fprintf(f, "  \"glare\": {\"sea_fraction\": %.3f, \"sea_px\": %ld, \"warned\": %s},\n",
            p->st.glare_cover, p->st.glare_sea_px,
            rw_output_glare_note(p, NULL, 0) ? "true" : "false");
    fprintf(f,
            "  \"shore\": {\"updates\": %ld, \"canny_points\": %d, \"fallback_edge\": %s, "
            "\"land_side\": \"%s\", \"structure_cells\": %ld",
            p->st.shore_updates, p->st.n_canny, p->st.used_fallback ? "true" : "false",
            side_name(p->st.side_used), p->st.structure_cells);
    if (p->lut) {
        /* the sea in view on the ground (the last frame's sea mask): what a
         * false-alarm rate per km^2 is counted over */
        double sea = 0;
        for (size_t i = 0; i < (size_t)p->w * p->h; i++) {
            if (!p->mask.sea[i] || p->lut->cell[i] < 0)
                continue;
            const int32_t *J = p->lut->jac + 4 * i;
            sea += fabs((double)J[0] * J[3] - (double)J[1] * J[2]) / 4294967296.0;
        }
        fprintf(f, ", \"sea_area_m2\": %.0f", sea);
    }
    fprintf(f, "},\n");
    json_geo_regions(f, p, g);
    json_alerts(f, p, ri->alerts);
    fprintf(f, ",\n  \"parameters\": ");
    char cj[8192];
    rw_config_json(&p->cfg, cj, sizeof cj);
    fprintf(f, "%s\n}\n", cj);
    if (fclose(f) != 0) {
        free(buf);
        return RW_EIO;
    }
    int rc = rw_file_write_atomic(path, buf, len);
    free(buf);
    return rc;
}

/* The regions as a GeoJSON FeatureCollection (coordinates [lon, lat]). */
static int write_geojson(const char *path, const rw_pipeline *p, const rw_georegion *g)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return RW_ERRNO(errno);
    fprintf(f, "{\"type\": \"FeatureCollection\", \"features\": [");
    for (int i = 0; i < p->regions.n; i++) {
        const rw_region *r = &p->regions.reg[i];
        fprintf(f,
                "%s\n {\"type\": \"Feature\", \"properties\": {\"id\": %d, \"kind\": \"rip\", "
                "\"area_m2\": %.1f, \"mean_likelihood\": %.3f, \"peak_likelihood\": %.3f, "
                "\"offshore_speed_m_s\": %.3f, \"heading_deg\": %.1f, \"centroid_lat\": %.7f, "
                "\"centroid_lon\": %.7f}, \"geometry\": {\"type\": \"Polygon\", "
                "\"coordinates\": [[",
                i ? "," : "", i + 1, g[i].area_m2, r->mean_l, r->peak_l, g[i].offshore_m_s,
                g[i].heading_deg, g[i].lat, g[i].lon);
        for (int k = 0; k <= g[i].npoly && g[i].npoly > 0; k++) {
            int kk = k % g[i].npoly; /* closed ring */
            fprintf(f, "%s[%.7f, %.7f]", k ? ", " : "", g[i].poly_lon[kk], g[i].poly_lat[kk]);
        }
        fprintf(f, "]]}}");
    }
    fprintf(f, "\n]}\n");
    if (fclose(f) != 0) {
        free(buf);
        return RW_EIO;
    }
    int rc = rw_file_write_atomic(path, buf, len);
    free(buf);
    return rc;
}

/* Failures while writing: the first one's line, then the names of the
 * other files that were not written either. */
typedef struct {
    char *err;
    size_t len;
    int n;
} out_errs;

static void out_fail(out_errs *e, const char *file, const char *fmt, ...)
{
    if (e->n++ == 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->err, e->len, fmt, ap);
        va_end(ap);
        return;
    }
    size_t used = strlen(e->err);
    if (used < e->len)
        snprintf(e->err + used, e->len - used, "%s%s", e->n == 2 ? "; not written either: " : ", ",
                 file);
}

int rw_output_write(const char *dir, rw_pipeline *p, const rw_run_info *ri, char *err,
                    size_t errlen)
{
    char path[4096];
    out_errs e = {err, errlen, 0};
    err[0] = '\0';
    int rc = rw_mkdir_p(dir);
    if (rc != RW_OK) {
        out_fail(&e, dir, "%s: cannot create output directory: %s", dir, rw_strerror(rc));
        return 4;
    }
    rc = rw_pipeline_finish(p);
    if (rc != RW_OK) {
        out_fail(&e, dir, "%s: cannot compute outputs: %s", dir, rw_strerror(rc));
        return 4;
    }
    /* Each file on its own: one that fails (a full disk, a failed
     * allocation) does not keep the others, above all rips.json, from being
     * written; the previous version of a file that fails stays in place. */
    snprintf(path, sizeof path, "%s/likelihood.pgm", dir);
    rc = rw_pnm_write(path, p->lik_full, p->in_w, p->in_h, 1);
    if (rc != RW_OK)
        out_fail(&e, "likelihood.pgm", "%s: %s", path, rw_strerror(rc));
    /* the sea under sun glitter, at input size (the picture buffer is free
     * until the pictures below) */
    snprintf(path, sizeof path, "%s/glare.pgm", dir);
    rw_resize_bilinear_u8(p->glare_mask, p->w, p->h, p->pic_rgb, p->in_w, p->in_h);
    rc = rw_pnm_write(path, p->pic_rgb, p->in_w, p->in_h, 1);
    if (rc != RW_OK)
        out_fail(&e, "glare.pgm", "%s: %s", path, rw_strerror(rc));
    uint8_t *png;
    size_t png_len;
    snprintf(path, sizeof path, "%s/heatmap.png", dir);
    rc = rw_cv_encode_png(p->heat_rgb, p->in_w, p->in_h, 3, &png, &png_len);
    if (rc != RW_OK) {
        out_fail(&e, "heatmap.png", "%s: cannot encode PNG: %s", path, rw_cv_last_error());
    } else {
        rc = rw_file_write_atomic(path, png, png_len);
        free(png);
        if (rc != RW_OK)
            out_fail(&e, "heatmap.png", "%s: %s", path, rw_strerror(rc));
    }
    /* The pictures people check rips with (rw_picture.h), each drawn into
     * the one picture buffer and written before the next. */
    static const char *const pics[3] = {"current.png", "drifters.png", "timex.png"};
    for (int k = 0; k < 3; k++) {
        if (k == 0)
            rw_picture_current(p);
        else if (k == 1)
            rw_picture_drifters(p, RW_DRIFTER_SECONDS);
        else
            rw_picture_timex(p);
        snprintf(path, sizeof path, "%s/%s", dir, pics[k]);
        rc = rw_cv_encode_png(p->pic_rgb, p->in_w, p->in_h, 3, &png, &png_len);
        if (rc != RW_OK) {
            out_fail(&e, pics[k], "%s: cannot encode PNG: %s", path, rw_cv_last_error());
            continue;
        }
        rc = rw_file_write_atomic(path, png, png_len);
        free(png);
        if (rc != RW_OK)
            out_fail(&e, pics[k], "%s: %s", path, rw_strerror(rc));
    }
    rw_georegion *g = NULL;
    if (p->lut) {
        snprintf(path, sizeof path, "%s/rips.geojson", dir);
        g = calloc((size_t)(p->regions.n ? p->regions.n : 1), sizeof *g);
        rc = g ? rw_georegions(p, g) : RW_ENOMEM;
        if (rc != RW_OK) {
            /* rips.json still gets the regions, in pixels */
            out_fail(&e, "rips.geojson", "%s: cannot compute the regions' ground positions: %s",
                     path, rw_strerror(rc));
            if (g)
                rw_georegions_free(g, p->regions.n);
            free(g);
            g = NULL;
        } else {
            rc = write_geojson(path, p, g);
            if (rc != RW_OK)
                out_fail(&e, "rips.geojson", "%s: %s", path, rw_strerror(rc));
        }
    }
    snprintf(path, sizeof path, "%s/rips.json", dir);
    rc = write_json(path, p, ri, g);
    if (g) {
        rw_georegions_free(g, p->regions.n);
        free(g);
    }
    if (rc != RW_OK)
        out_fail(&e, "rips.json", "%s: %s", path, rw_strerror(rc));
    return e.n ? 4 : 0;
}

int rw_output_glare_note(const rw_pipeline *p, char *buf, size_t n)
{
    double warn = p->cfg.glare_warn;
    if (!(warn > 0) || p->st.glare_cover < warn)
        return 0;
    if (buf && n)
        snprintf(buf, n,
                 "sun glitter over %.0f %% of the sea in view: a rip under it can go unseen "
                 "(the glitter moves with the chop, not the water); turn the camera away "
                 "from the sun",
                 100 * p->st.glare_cover);
    return 1;
}
