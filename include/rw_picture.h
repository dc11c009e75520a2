/* rw_picture.h - the pictures people check rips with, drawn at the input
 * resolution over the heatmap's background (the first frame, dimmed) into
 * p->pic_rgb (docs/evidence.md shows them):
 *   rw_picture_current   the time-mean current as arrows on a grid (a
 *                        quiver plot), coloured by the evidence with the
 *                        heatmap's colour map, and a scale arrow;
 *   rw_picture_drifters  virtual drifters: particles seeded on a grid in
 *                        the surf zone (where the time-averaged foam shows
 *                        breaking) and advected through the mean current
 *                        (midpoint steps of 0.5 s, bilinear velocities) for
 *                        `seconds`; each pathline from grey to the colour of
 *                        the evidence where it ends, with a dot there;
 *   rw_picture_timex     the time-averaged foam (white) and the gap score of
 *                        its band (magenta).
 * Output time only; they read the pipeline's state after
 * rw_pipeline_update_regions (or rw_pipeline_finish). */
#ifndef RW_PICTURE_H
#define RW_PICTURE_H

#include "rw_pipeline.h"

/* How long the drifters of the outputs drift, s. */
#define RW_DRIFTER_SECONDS 120.0

void rw_picture_current(rw_pipeline *p);
/* Returns the number of drifters drawn. */
int rw_picture_drifters(rw_pipeline *p, double seconds);
void rw_picture_timex(rw_pipeline *p);

#endif
