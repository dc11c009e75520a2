/* rw_lutsetup.h - putting a lookup table into a pipeline's first table
 * slot at start-up, from a file saved by ripwatch-lut or built for a camera
 * and pose; shared by `ripwatch replay` and `ripwatch run`. */
#ifndef RW_LUTSETUP_H
#define RW_LUTSETUP_H

#include <stddef.h>

#include "rw_lutbuild.h"
#include "rw_pipeline.h"

/* Load PATH into slot 0 and use it. The table must be for the pipeline's
 * frame size and working size; err gets the reason (without the path). */
int rw_lut_setup_file(rw_pipeline *p, const char *path, char *err, size_t errlen);

/* Build for (in, pose) into slot 0 and use it. With keep, the builder (and
 * its scratch) is handed back for later rebuilds (rw_lutbuild_free it);
 * without, it is freed. err gets the reason. */
int rw_lut_setup_build(rw_pipeline *p, const rw_intrinsics *in, const rw_pose *pose,
                       rw_lutbuild **keep, char *err, size_t errlen);

/* The [flow] step (when 0) and the flow memory (when -1) for a camera and
 * pose: the ground sample distance at the image centre, per working pixel,
 * into *gsd_m (0 if the centre sees sky), cfg->step and cfg->flow_memory_s
 * set (rw_config_auto_step, rw_config_auto_memory). */
void rw_auto_step_for_camera(rw_config *cfg, const rw_intrinsics *in, const rw_pose *pose,
                             double fps, double *gsd_m);

/* The same for a saved table (its header carries the camera and pose);
 * an unreadable table leaves the step as without a pose (its load reports
 * the error). */
void rw_auto_step_for_lut_file(rw_config *cfg, const char *path, double fps, double *gsd_m);

#endif
