/* camera.h - ripwatch-surf's own pinhole camera over a flat sea.
 *
 * Ground frame: x alongshore, y cross-shore (offshore positive), z up, the
 * still-water plane z = 0. The camera is at (px, py, alt). Its optical axis
 * has heading yaw_rel (degrees clockwise, seen from above, from the offshore
 * normal +y; +x is 90 degrees clockwise from +y) and pitch above the horizon
 * (-90 = straight down); roll turns the image about the optical axis,
 * clockwise seen from behind the camera. Axes:
 *     forward f = (sin Y cos P, cos Y cos P, sin P)
 *     right  r0 = (cos Y, -sin Y, 0)
 *     up     u0 = (-sin Y sin P, -cos Y sin P, cos P)
 *     right = r0 cos R - u0 sin R,  up = u0 cos R + r0 sin R
 * A pixel (u, v), (0, 0) the centre of the top-left pixel, looks along
 *     d = f + right (u - cx) / F - up (v - cy) / F,
 * cx = (W - 1) / 2, cy = (H - 1) / 2, F = (W / 2) / tan(hfov / 2) (square
 * pixels, no distortion). With the true heading yaw = shore heading + yaw_rel
 * and ground (x, y) rotated into east/north, these are the [pose]
 * conventions of ripwatch's configuration, so pose.ini describes this
 * camera exactly. */
#ifndef SURF_CAMERA_H
#define SURF_CAMERA_H

typedef struct {
    int w, h;
    double F, cx, cy;
    double pos[3];
    double f[3], right[3], up[3];
} sf_cam;

void sf_cam_init(sf_cam *c, int w, int h, double hfov_deg, double alt, double yaw_rel_deg,
                 double pitch_deg, double roll_deg, double px, double py);
/* The ray of pixel (u, v), not normalised (its forward component is 1). */
void sf_cam_ray(const sf_cam *c, double u, double v, double d[3]);
/* Where pixel (u, v) meets z = 0: 1 and the ground point and the distance
 * along the ray, or 0 when the ray does not go down (sky). */
int sf_cam_ground(const sf_cam *c, double u, double v, double *x, double *y, double *dist);
/* Pixel of ground point (x, y, z): 1, or 0 when it is behind the camera. */
int sf_cam_project(const sf_cam *c, double x, double y, double z, double *u, double *v);

#endif
