/* rw_lutbuild.h - building the sphere-embedding lookup table (rw_lut.h)
 * for a camera and pose: ray/sphere intersection per working pixel
 * (rw_camera), geodetic positions by GeographicLib (rw_geo), the centre q0
 * that minimises the paper's distortion integral W(q), the
 * azimuthal-equidistant positions about q0, the Jacobian, and the metric
 * ground raster for the shoreline.
 *
 * The build is split into steps of bounded work so that a pose that
 * changes during a flight (per-frame SRT) can be rebuilt into a second
 * table a few rows per frame while the first one is in use, then swapped:
 * rw_lutbuild_start(), then rw_lutbuild_step() until it returns 1. All
 * memory (the table and the scratch) is allocated by rw_lutbuild_init();
 * the steps allocate nothing.
 */
#ifndef RW_LUTBUILD_H
#define RW_LUTBUILD_H

#include "rw_camera.h"
#include "rw_lut.h"

typedef struct {
    double max_range_m; /* ground farther than this from the nadir is not used */
    double cell_m;      /* raster cell; 0 = automatic (median ground sample distance,
                           coarsened to fit the capacity) */
    long cap_cells;     /* raster capacity */
    int q0_samples;     /* footprint samples per side for W(q) (>= 3) */
} rw_lutbuild_params;

typedef struct rw_lutbuild rw_lutbuild;

/* Scratch for a w x h working frame of an in_w x in_h input. */
int rw_lutbuild_init(rw_lutbuild **b, int w, int h, int in_w, int in_h,
                     const rw_lutbuild_params *p);
void rw_lutbuild_free(rw_lutbuild *b);

/* Begin a build of table l (laid out for w x h and cap_cells) for a camera. */
int rw_lutbuild_start(rw_lutbuild *b, rw_lut *l, const rw_intrinsics *in, const rw_pose *pose);
/* Do about `rows` rows of work. Returns 0 while work remains, 1 when the
 * table is complete, or a negative error (err holds a message). */
int rw_lutbuild_step(rw_lutbuild *b, int rows, char *err, size_t errlen);
/* The whole build at once. */
int rw_lutbuild_run(rw_lutbuild *b, rw_lut *l, const rw_intrinsics *in, const rw_pose *pose,
                    char *err, size_t errlen);

/* The paper's distortion W(q) for the footprint samples of the current
 * build at candidate centre (lat, lon): the mean over sample pairs of
 * |geodesic distance - distance in the AEQD plane about q| (metres). */
double rw_lutbuild_distortion(rw_lutbuild *b, double lat, double lon);

/* Pixel (input coordinates) -> latitude, longitude, ground distance from
 * the nadir, for the tools. RW_ERANGE for sky. */
int rw_pixel_to_geo(const rw_camera *c, double u, double v, double hp, double *lat, double *lon,
                    double *dist_m);
/* Working-pixel coordinates (x, y) of table l (pixel edges: (0, 0) the
 * top-left corner of working pixel (0, 0), (w, h) the bottom-right corner
 * of the last; input pixel u = x in_w / w - 0.5) -> latitude and longitude
 * on the water, by the camera model the table was built from (cam:
 * rw_camera_init of l->in and l->pose). RW_ERANGE when the working pixel
 * the point lies in (the last row or column for x = w, y = h) is not
 * ground in the table (sky, beyond [ground] max_range_m) or the point's
 * ray misses the water. */
int rw_lut_work_to_geo(const rw_lut *l, const rw_camera *cam, double x, double y, double *lat,
                       double *lon);
/* Latitude, longitude, height above the water -> pixel (input
 * coordinates). RW_ERANGE when behind the camera, beyond the horizon or
 * outside the frame. */
int rw_geo_to_pixel(const rw_camera *c, double lat, double lon, double hp, double *u, double *v);

#endif
