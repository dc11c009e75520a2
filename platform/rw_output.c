/* rw_output.c - the output files of a run: likelihood.pgm, heatmap.png,
 * rips.json and (with a camera pose) rips.geojson, each written atomically. */
#include "rw_output.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_georip.h"
#include "rw_pnm.h"

/* JSON string with escapes. */
static void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

static const char *side_name(int s)
{
    static const char *names[] = {"auto", "bottom", "top", "left", "right"};
    return s >= 0 && s <= 4 ? names[s] : "?";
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
        if (g) {
            fprintf(f,
                    ", \"centroid_lat\": %.7f, \"centroid_lon\": %.7f, \"area_m2\": %.1f, "
                    "\"offshore_speed_m_s\": %.3f, \"speed_m_s\": %.3f, \"heading_deg\": %.1f, "
                    "\"polygon\": [",
                    g[i].lat, g[i].lon, g[i].area_m2, g[i].offshore_m_s, g[i].speed_m_s,
                    g[i].heading_deg);
            for (int k = 0; k < g[i].npoly; k++)
                fprintf(f, "%s[%.7f, %.7f]", k ? ", " : "", g[i].poly_lat[k], g[i].poly_lon[k]);
            fprintf(f, "]}");
        } else {
            fprintf(f, ", \"flow_direction_deg\": %.1f, \"flow_speed_px_per_frame\": %.4f}",
                    r->dir_deg, r->speed_px / p->cfg.step * sx);
        }
    }
    fprintf(f, "%s]", p->regions.n ? "\n  " : "");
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
    json_str(f, ri->input);
    fprintf(f, ", \"width\": %d, \"height\": %d, \"fps\": %.6g, \"fps_source\": \"%s\", "
               "\"frames\": %ld, \"frames_with_flow\": %ld, \"complete\": %s, \"error\": ",
            p->in_w, p->in_h, p->fps, ri->fps_source ? ri->fps_source : "input", p->st.frames,
            p->st.flow_frames, ri->complete ? "true" : "false");
    if (ri->error)
        json_str(f, ri->error);
    else
        fprintf(f, "null");
    if (ri->sequence)
        fprintf(f, ", \"start_number\": %ld", ri->start_number);
    else
        fprintf(f, ", \"start_number\": null");
    fprintf(f, "},\n  \"working\": {\"width\": %d, \"height\": %d},\n", p->w, p->h);
    if (p->lut) {
        const rw_lut *l = p->lut;
        fprintf(f, "  \"coordinates\": \"ground\",\n  \"note\": \"positions in WGS84 "
                   "latitude/longitude (polygon vertices as [lat, lon]), areas in m^2, speeds "
                   "in m/s, headings in degrees clockwise from true north\",\n");
        fprintf(f, "  \"pose\": {\"source\": ");
        json_str(f, ri->pose_source ? ri->pose_source : "config");
        fprintf(f, ", \"lat_deg\": %.7f, \"lon_deg\": %.7f, \"height_m\": %.2f, \"yaw_deg\": "
                   "%.2f, \"pitch_deg\": %.2f, \"roll_deg\": %.2f, \"lut_rebuilds\": %ld},\n",
                l->pose.lat_deg, l->pose.lon_deg, l->pose.height_m, l->pose.yaw_deg,
                l->pose.pitch_deg, l->pose.roll_deg, ri->lut_rebuilds);
        fprintf(f, "  \"embedding\": {\"q0_lat\": %.7f, \"q0_lon\": %.7f, \"earth_radius_m\": "
                   "%.1f, \"ground_pixels\": %ld, \"raster\": [%d, %d], \"cell_m\": %.3f},\n",
                l->q0_lat, l->q0_lon, l->R, l->n_ground, l->gw, l->gh, l->cell_m);
    } else {
        fprintf(f, "  \"coordinates\": \"image\",\n  \"note\": \"no camera pose: positions are "
                   "input pixels, directions are in the image plane (0 deg = image top, 90 = "
                   "right)\",\n");
    }
    fprintf(f, "  \"likelihood_frames\": %ld,\n", p->fusion.frames);
    fprintf(f, "  \"flow_step\": {\"frames\": %d, \"chosen\": \"%s\", \"gsd_m_per_px\": %.4f, "
               "\"flow_memory_s\": %.3f},\n",
            p->cfg.step, ri->step_auto ? (ri->gsd_m > 0 ? "auto" : "auto (no pose: 2)") : "config",
            ri->gsd_m, p->cfg.flow_memory_s);
    static const char *const cue_names[] = {"auto", "colour", "motion"};
    fprintf(f, "  \"water_cue\": {\"mode\": \"%s\", \"decided_last\": \"%s\", \"motion_frames\": %ld, "
               "\"agreement\": %.3f, \"separation\": %.3f, \"sea_fraction\": %.3f},\n",
            cue_names[p->cfg.water_cue < 0 || p->cfg.water_cue > 2 ? 0 : p->cfg.water_cue],
            p->st.cue_motion ? "motion" : "colour", p->st.cue_motion_frames, p->st.cue_agreement,
            p->st.cue_separation, p->st.sea_fraction);
    fprintf(f, "  \"camera_motion\": {\"compensated\": %s, \"frames\": %ld, \"land_frames\": %ld, "
               "\"max_step_px\": %.3f, \"path_px\": %.2f, \"offset_px\": [%d, %d], "
               "\"reanchors\": %ld},\n",
            p->cfg.motion_compensate ? "true" : "false", p->st.motion_frames,
            p->st.motion_land_frames, p->st.cam_max_step, p->st.cam_path, p->anchor_sx,
            p->anchor_sy, p->st.reanchors);
    fprintf(f, "  \"shore\": {\"updates\": %ld, \"canny_points\": %d, \"fallback_edge\": %s, "
               "\"land_side\": \"%s\", \"structure_cells\": %ld},\n",
            p->st.shore_updates, p->st.n_canny, p->st.used_fallback ? "true" : "false",
            side_name(p->st.side_used), p->st.structure_cells);
    json_geo_regions(f, p, g);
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
        fprintf(f, "%s\n {\"type\": \"Feature\", \"properties\": {\"id\": %d, \"kind\": \"rip\", "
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
