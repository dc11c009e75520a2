/* rw_camera.h - the camera model and the ray/Earth intersection.
 *
 * Camera: pinhole with Brown distortion (OpenCV's k1, k2, p1, p2, k3), pixel
 * (0,0) = centre of the top-left pixel of the INPUT frame. With hfov alone,
 * fx = fy = (W/2) / tan(hfov/2) and (cx, cy) = ((W-1)/2, (H-1)/2).
 * Pose: yaw (heading of the optical axis, clockwise from true north), pitch
 * (optical axis above the horizon, -90 = straight down), roll (about the
 * optical axis, clockwise seen from behind the camera), height above the
 * water surface.
 *
 * Frames: the local level frame at the camera is ENU (x east, y north,
 * z up). The camera frame is x right, y down, z forward (OpenCV).
 *
 * The Earth is the sphere of radius R (the Gaussian mean radius of the
 * WGS84 ellipsoid at the camera's latitude, see docs/embedding.md) whose
 * surface is the water; the camera is at height h above it. A ray hits
 * the sphere where |C + t d|^2 = R^2 with C = (0, 0, R + h):
 *     t^2 - 2 t (R + h)(-d_z) + h (2R + h) = 0      (|d| = 1)
 * discriminant/4: (R+h)^2 d_z^2 - h(2R+h) >= 0, i.e. d_z <= -sin(dip) with
 * cos(dip) = R / (R + h): the horizon. The near root is the ground point.
 * This is the paper's equation with its squares restored.
 *
 * Everything here is double precision and runs at set-up (lookup-table
 * build), never per pixel per frame.
 */
#ifndef RW_CAMERA_H
#define RW_CAMERA_H

typedef struct {
    int width, height; /* input frame size the intrinsics refer to */
    double fx, fy, cx, cy;
    double k1, k2, p1, p2, k3;
} rw_intrinsics;

typedef struct {
    double lat_deg, lon_deg;
    double height_m; /* camera above the water surface */
    double yaw_deg, pitch_deg, roll_deg;
} rw_pose;

typedef struct {
    rw_intrinsics in;
    rw_pose pose;
    double R;         /* sphere radius, m */
    double rot[3][3]; /* camera -> ENU: columns are the camera axes in ENU */
} rw_camera;

/* Fill fx, fy, cx, cy from a horizontal field of view (degrees). */
void rw_intrinsics_from_hfov(rw_intrinsics *in, int width, int height, double hfov_deg);

/* Gaussian mean radius sqrt(M N) of WGS84 at a latitude (degrees). */
double rw_earth_radius(double lat_deg);

/* Build the rotation and radius. Returns RW_EINVAL for nonsense values. */
int rw_camera_init(rw_camera *c, const rw_intrinsics *in, const rw_pose *pose);

/* Distortion: normalised undistorted (x, y) -> pixel (u, v). */
void rw_camera_distort(const rw_intrinsics *in, double x, double y, double *u, double *v);
/* Inverse: pixel -> normalised undistorted, by Newton iteration. Returns 0,
 * or RW_ERANGE if it does not converge (far outside the calibrated field). */
int rw_camera_undistort(const rw_intrinsics *in, double u, double v, double *x, double *y);

/* Unit ray in ENU through pixel (u, v). */
int rw_camera_ray(const rw_camera *c, double u, double v, double d[3]);

/* Ground point of pixel (u, v) on the sphere of radius R + hp (a surface hp
 * metres above the water; 0 for the water itself), as the great-circle
 * distance s (m, measured on the water sphere R) and azimuth az (degrees
 * clockwise from north) from the camera's nadir, and the slant range.
 * Returns 0, or RW_ERANGE when the ray misses (sky). */
int rw_camera_ground(const rw_camera *c, double u, double v, double hp, double *s, double *az_deg,
                     double *range);

/* Ground sample distance at pixel (u, v): the ground distance (m) to the
 * points of (u + 1, v) and (u, v + 1), the larger of the two (for an
 * oblique camera, the along-look one). RW_ERANGE if any of them is sky. */
int rw_camera_gsd(const rw_camera *c, double u, double v, double *gsd_m);

/* A point at ENU offset e (metres, relative to the camera) -> pixel.
 * Returns RW_ERANGE if it is behind the camera. */
int rw_camera_project(const rw_camera *c, const double e[3], double *u, double *v);

/* Ground point at great-circle distance s, azimuth az from the nadir and
 * height hp above the water -> ENU offset from the camera. */
void rw_camera_ground_enu(const rw_camera *c, double s, double az_deg, double hp, double e[3]);

/* Depression of the horizon below the level plane, degrees. */
double rw_camera_dip_deg(const rw_camera *c);

#endif
