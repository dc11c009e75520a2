/* rw_lutsetup.c - a lookup table into a pipeline at start-up (see rw_lutsetup.h). */
#include "rw_lutsetup.h"

#include <stdio.h>
#include <stdlib.h>

#include "rw_error.h"
#include "rw_file.h"

/* Why rw_pipeline_use_lut refused slot 0. */
static void raster_err(rw_pipeline *p, char *err, size_t errlen)
{
    const rw_lut *l = rw_pipeline_lut_slot(p, 0);
    snprintf(err, errlen,
             "the table's ground raster (%dx%d cells) does not fit this run's (%ld cells, at most "
             "%d a side)",
             l->gw, l->gh, p->cap_cells, p->gshore.cap_m);
}

int rw_lut_setup_file(rw_pipeline *p, const char *path, char *err, size_t errlen)
{
    char *data;
    size_t len;
    int rc = rw_file_read_all(path, (size_t)1 << 31, &data, &len);
    if (rc != RW_OK) {
        snprintf(err, errlen, "cannot read: %s", rw_strerror(rc));
        return rc;
    }
    rw_lut_info info;
    rc = rw_lut_peek((const uint8_t *)data, len, &info, err, errlen);
    if (rc == RW_OK && (info.in_w != p->in_w || info.in_h != p->in_h)) {
        snprintf(err, errlen, "table is for %dx%d frames, the video gives %dx%d", info.in_w,
                 info.in_h, p->in_w, p->in_h);
        rc = RW_ESIZE;
    }
    if (rc == RW_OK)
        rc =
            rw_lut_deserialize(rw_pipeline_lut_slot(p, 0), (const uint8_t *)data, len, err, errlen);
    free(data);
    if (rc == RW_OK && (rc = rw_pipeline_use_lut(p, 0)) != RW_OK)
        raster_err(p, err, errlen);
    return rc;
}

int rw_lut_setup_build(rw_pipeline *p, const rw_intrinsics *in, const rw_pose *pose,
                       rw_lutbuild **keep, char *err, size_t errlen)
{
    rw_lutbuild *b = NULL;
    rw_lutbuild_params bp = {p->cfg.max_range_m, p->cfg.cell_m, p->cap_cells, 8};
    int rc = rw_lutbuild_init(&b, p->w, p->h, p->in_w, p->in_h, &bp);
    if (rc == RW_OK)
        rc = rw_lutbuild_run(b, rw_pipeline_lut_slot(p, 0), in, pose, err, errlen);
    else
        snprintf(err, errlen, "%s", rw_strerror(rc));
    if (rc == RW_OK && (rc = rw_pipeline_use_lut(p, 0)) != RW_OK)
        raster_err(p, err, errlen);
    if (keep && rc == RW_OK)
        *keep = b;
    else
        rw_lutbuild_free(b);
    return rc;
}

void rw_auto_step_for_camera(rw_config *cfg, const rw_intrinsics *in, const rw_pose *pose,
                             double fps, double *gsd_m)
{
    rw_camera cam;
    double g = 0;
    int w, h;
    rw_work_size(in->width, in->height, cfg->max_side, &w, &h);
    if (rw_camera_init(&cam, in, pose) == RW_OK && rw_camera_gsd(&cam, in->cx, in->cy, &g) == RW_OK)
        g *= (double)in->width / w; /* metres per working pixel */
    else
        g = 0;
    if (gsd_m)
        *gsd_m = g;
    cfg->step = rw_config_auto_step(cfg, g, fps);
    cfg->flow_memory_s = rw_config_auto_memory(cfg, g, fps);
}

void rw_auto_step_for_lut_file(rw_config *cfg, const char *path, double fps, double *gsd_m)
{
    char *data;
    size_t len;
    char err[256];
    rw_lut_info info;
    if (gsd_m)
        *gsd_m = 0;
    if (rw_file_read_all(path, (size_t)1 << 31, &data, &len) != RW_OK) {
        cfg->step = rw_config_auto_step(cfg, 0, fps);
        cfg->flow_memory_s = rw_config_auto_memory(cfg, 0, fps);
        return;
    }
    int rc = rw_lut_peek((const uint8_t *)data, len, &info, err, sizeof err);
    free(data);
    if (rc != RW_OK) {
        cfg->step = rw_config_auto_step(cfg, 0, fps);
        cfg->flow_memory_s = rw_config_auto_memory(cfg, 0, fps);
        return;
    }
    rw_auto_step_for_camera(cfg, &info.in, &info.pose, fps, gsd_m);
}
