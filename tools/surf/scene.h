/* scene.h - the parameters of one clip: beach, waves, currents, tracers,
 * light, camera and sensor. scene.c draws them for a named scene from its
 * seed; everything downstream is a deterministic function of this struct. */
#ifndef SURF_SCENE_H
#define SURF_SCENE_H

#include <stdint.h>

#define SF_MAX_RIPS 4

typedef struct {
    double x0;          /* neck position alongshore at the shoreline, m */
    double vmax;        /* peak offshore speed (fully developed, no pulsation), m/s */
    double width;       /* neck width: full width at half maximum of the offshore speed, m */
    double skew_deg;    /* rip axis angle from the shore normal, toward +x positive */
    double gap;         /* bar gap (channel) width, FWHM of the bar's removal, m */
    double t_on;        /* onset time, s (0: present from the start; < 0 never happens) */
    double ramp_s;      /* onset ramp duration, s */
    double puls_amp;    /* pulsation: relative amplitude (0.25 = +-25 %) */
    double puls_period; /* s */
    double puls_phase;  /* rad */
} sf_rip;

typedef struct {
    char name[16];
    uint64_t seed;
    /* output */
    int width, height, frames;
    int fps_num, fps_den;
    /* camera: heading of the optical axis relative to the offshore shore
     * normal (clockwise seen from above), pitch, roll, field of view, height
     * above the still water, and the ground point the optical axis meets */
    double alt, pitch_deg, yaw_rel_deg, roll_deg, hfov_deg;
    double aim_x, aim_y;       /* set by main from the anchor below */
    double anchor_u, anchor_v; /* this image point (fractions of width, height) ... */
    double anchor_x, anchor_y; /* ... sees this ground point (frame 0) */
    double max_range;          /* m: the tracer grids stop here (from the nadir) */
    /* where: latitude/longitude of the shoreline origin (x = y = 0) and the
     * heading of the offshore normal, clockwise from north */
    double lat0, lon0, shore_heading_deg;
    const char *place;
    /* bathymetry */
    double slope;                   /* planar slope dh/dy */
    double bar_y, bar_h, bar_sigma; /* crest position, height, Gaussian sigma, m */
    double chan_depth;              /* rip channels' scour below the plane at the bar, m */
    /* swell */
    double wave_T, wave_H,
        wave_dir_deg; /* period s, height at y_off m, direction at y_off (toward +x positive) */
    double y_off;     /* offshore edge of the wave-height model, m */
    double gamma_b, gamma_s, dally_k; /* breaker index, stable-wave index, Dally decay */
    double group_waves, group_amp,
        wave_rand; /* wave groups: length in waves, relative amplitude; per-wave spread */
    double runup;  /* swash excursion up the beach, m */
    /* currents */
    int nrips;
    sf_rip rip[SF_MAX_RIPS];
    double ls_v;     /* peak alongshore current, m/s (+x positive) */
    double ls_ypeak; /* its cross-shore position, m */
    /* tracers */
    double foam_tau, sed_tau; /* lifetimes, s */
    double spinup_s;
    /* wind chop and surface texture */
    double wind; /* m/s at 10 m */
    double
        chop_dir_deg; /* direction the chop travels, clockwise from onshore (-y); 0 = straight onshore */
    double chop_gain; /* contrast of the chop's slope */
    /* light */
    int overcast;
    double sun_elev_deg, sun_az_rel_deg; /* sun elevation; azimuth relative to the camera heading */
    double glint_gain, sparkle_rate;
    double haze_m; /* haze visibility length (transmittance exp(-d / haze_m)) */
    double exposure;
    /* sensor */
    double jitter_px;     /* RMS of the random walk + high-frequency jitter */
    double drift_px_s[2]; /* slow gimbal drift in the image, px/s (x right, y down) */
    double noise_sigma;   /* grey levels */
    int jpeg_q;
    double ae_amp, vignette;
    int texsize_log2; /* surface texture tile 2^n texels */
} sf_scene;

/* Names of the scenes, NULL-terminated, and their one-paragraph descriptions for --help. */
extern const char *const sf_scene_names[];
const char *sf_scene_help(void);
/* Draws scene NAME's parameters from SEED at its default size and length.
 * Returns 0, or -1 for an unknown name. */
int sf_scene_make(const char *name, uint64_t seed, sf_scene *s);

#endif
