/* meta.h - the truth masks in frame 0's pixels and the clip's description
 * (scene.json, pose.ini). */
#ifndef SURF_META_H
#define SURF_META_H

#include <stddef.h>
#include <stdint.h>

#include "camera.h"
#include "fields.h"
#include "world.h"

typedef struct {
    int pixels;
    double area_m2;
    double cu, cv; /* centroid, pixels */
    double cx, cy; /* ground centroid (area weighted), m */
    double mean_v,
        mean_u; /* mean offshore / alongshore current over the mask (area weighted), m/s */
    double px_frame_mean, px_frame_median,
        px_frame_max; /* mask pixels' motion, px per frame at the output width */
} sf_ripstat;

typedef struct {
    uint8_t *rip, *water; /* 255 / 0, W x H */
    float *current;       /* W x H x 3: offshore and alongshore current (every rip at full
                             development and the alongshore current, m/s) and the pixel's
                             ground area (m^2); 0 0 0 where the pixel sees no water */
    float *ground;        /* W x H x 3: the ground point the pixel's centre sees (x, y, m),
                             and 1 (0 0 0 where its ray misses the ground) */
    int nwater, nrip;
    sf_ripstat st[SF_MAX_RIPS];
} sf_truth;

/* The rip threshold of rip r: max(0.15 m/s, 35 % of its peak). */
double sf_truth_threshold(const sf_scene *s, int r);
void sf_truth_make(sf_truth *t, const sf_scene *s, const sf_world *w, const sf_cam *cam);
void sf_truth_free(sf_truth *t);

/* ENU offset (east, north) of ground point (x, y) from the shoreline origin. */
void sf_ground_enu(const sf_scene *s, double x, double y, double *east, double *north);

/* scene.json and pose.ini text */
void sf_scene_json(char **out, size_t *n, const sf_scene *s, const sf_world *w, const sf_cam *cam,
                   const sf_fields *f, const sf_truth *t, const double *jx, const double *jy,
                   const double chop_c[2]);
void sf_pose_ini(char **out, size_t *n, const sf_scene *s, const sf_cam *cam);

#endif
