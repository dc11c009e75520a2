/* scene.c - the ten scenes of ripwatch-surf and how a seed varies them.
 *
 * Every scene starts from base(): a barred beach of slope 1:35-1:50, a bar
 * 50-70 m out, 8-10 s swell of 1.0-1.3 m, a camera 60 m up at pitch -45
 * looking roughly offshore with the beach along the bottom of the frame.
 * Each scene then sets what makes it that scene. The seed moves positions
 * and parameters within the ranges written here (and listed by --help). */
#include "scene.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common.h"

const char *const sf_scene_names[] = {"straight", "two",       "oblique", "weak",
                                      "onset",    "nadir",     "glint",   "overcast",
                                      "calm",     "longshore", NULL};

const char *sf_scene_help(void)
{
    return "scenes (each: a straight sandy beach, a shore-parallel bar 40-52 m out (60-80 m for\n"
           "two, 60-75 m for weak) with its crest 0.75-1.1 m deep, slope 1:30-1:60, 8-10 s swell\n"
           "of 1.0-1.3 m breaking on the bar and at the shore, foam and turbidity carried by the\n"
           "currents; the seed moves rips and parameters within the ranges shown):\n"
           "  straight   one rip 0.55-0.65 m/s (neck 12-18 m, bar gap 1.2-1.6x the neck),\n"
           "             camera 60 m up, pitch -45, looking offshore (+-12 deg); 30 s\n"
           "  two        two rips 0.45-0.55 and 0.65-0.75 m/s, 70-100 m apart; 80 m up,\n"
           "             pitch -35; 30 s\n"
           "  oblique    swell 13-17 deg oblique driving a 0.27-0.33 m/s alongshore current,\n"
           "             plus a rip of 0.45-0.55 m/s skewed 15-25 deg downdrift; 70 m up,\n"
           "             pitch -40, the shoreline 25-40 deg across the image; 30 s\n"
           "  weak       one weak rip 0.27-0.33 m/s seen from 100 m, pitch -45; 30 s\n"
           "  onset      a flash rip of 0.65-0.75 m/s that is absent until 10 s and ramps\n"
           "             up over 10 s (its plume starts then); 60-65 m up; 35 s\n"
           "  nadir      straight down from 100 m, beach on the left, one rip 0.55-0.65 m/s;\n"
           "             jitter 0.8 px and a slow gimbal drift of 0.3-0.6 px/s; 30 s\n"
           "  glint      the sun ahead of the camera, 30-40 deg up and 20-35 deg to one side:\n"
           "             a strong glitter path beside the rip and sparkles, wind 6-8 m/s with\n"
           "             strong onshore chop; one rip 0.45-0.55 m/s; 60 m up, pitch -40; 30 s\n"
           "  overcast   grey sky: grey-green water (HSV saturation ~0.09), grey-beige\n"
           "             sand, dim foam, haze; one rip 0.45-0.55 m/s; 30 s\n"
           "  calm       no rip: a continuous bar, swell of 0.8-1.0 m, a weak alongshore\n"
           "             drift of 0.05-0.10 m/s; 30 s\n"
           "  longshore  no rip: swell 15-20 deg oblique driving a strong 0.55-0.65 m/s\n"
           "             alongshore current, sun ahead (glint); 30 s\n";
}

static void set_rip(sf_rip *r, sf_rng *g, double x0, double vmin, double vmax, double wmin,
                    double wmax)
{
    memset(r, 0, sizeof *r);
    r->x0 = x0;
    r->vmax = sf_range(g, vmin, vmax);
    r->width = sf_range(g, wmin, wmax);
    r->gap = sf_clamp(r->width * sf_range(g, 1.2, 1.6), 10.0, 30.0);
    r->skew_deg = sf_range(g, -5.0, 5.0);
    r->t_on = 0.0;
    r->ramp_s = 10.0;
    r->puls_amp = sf_range(g, 0.10, 0.25);
    r->puls_period = sf_range(g, 60.0, 110.0);
    r->puls_phase = sf_range(g, 0.0, 2.0 * SF_PI);
}

/* The bar: given its crest position, the crest depth and the bar height,
 * the planar slope follows (h_crest + bar_h) / bar_y; it is kept within
 * 1:30-1:60 and the bar height within 0.8-1.5 m, and the crest depth
 * follows from those. */
static void set_bar(sf_scene *s, double crest_depth, double height)
{
    double sl = (crest_depth + height) / s->bar_y;
    s->slope = sf_clamp(sl, 1.0 / 60.0, 1.0 / 30.0);
    s->bar_h = sf_clamp(s->slope * s->bar_y - crest_depth, 0.8, 1.5);
    if (s->slope * s->bar_y - s->bar_h < 0.5) /* never shallower than 0.5 m at the crest */
        s->bar_h = s->slope * s->bar_y - 0.5;
    s->bar_sigma = 0.22 * s->bar_y;
}


static void base(sf_scene *s, sf_rng *g)
{
    s->width = 960;
    s->height = 540;
    s->fps_num = 30;
    s->fps_den = 1;
    s->frames = 900;
    s->alt = 60.0;
    s->pitch_deg = -45.0;
    s->yaw_rel_deg = sf_range(g, -12.0, 12.0);
    s->roll_deg = sf_range(g, -1.0, 1.0);
    s->hfov_deg = 70.0;
    s->anchor_u = 0.5;
    s->anchor_v = 0.94;
    s->anchor_x = 0.0;
    s->anchor_y = -6.0;
    s->max_range = 400.0;

    s->bar_y = sf_range(g, 40.0, 52.0);
    set_bar(s, sf_range(g, 0.75, 1.05), sf_range(g, 0.9, 1.2));
    s->chan_depth = sf_range(g, 0.8, 1.2);

    s->wave_T = sf_range(g, 8.0, 10.0);
    s->wave_H = sf_range(g, 1.0, 1.3);
    s->wave_dir_deg = sf_range(g, -6.0, 6.0);
    s->y_off = s->bar_y + 3.5 * s->bar_sigma + 20.0;
    s->gamma_b = 0.78;
    s->gamma_s = 0.35;
    s->dally_k = 0.15;
    s->group_waves = sf_range(g, 6.0, 9.0);
    s->group_amp = 0.22;
    s->wave_rand = 0.10;
    s->runup = sf_range(g, 2.0, 4.0);

    s->nrips = 0;
    s->ls_v = sf_range(g, -0.08, 0.08);
    s->ls_ypeak = 0.6 * s->bar_y;

    s->foam_tau = sf_range(g, 40.0, 60.0);
    s->sed_tau = sf_range(g, 150.0, 240.0);
    s->spinup_s = 150.0;

    s->wind = sf_range(g, 3.0, 6.0);
    s->chop_dir_deg = sf_range(g, -30.0, 30.0);
    s->chop_gain = 1.0;

    s->overcast = 0;
    s->sun_elev_deg = sf_range(g, 35.0, 55.0);
    s->sun_az_rel_deg = sf_range(g, 100.0, 160.0) * (sf_unif(g) < 0.5 ? -1.0 : 1.0);
    s->glint_gain = 1.0;
    s->sparkle_rate = 1.0;
    s->haze_m = 3000.0;
    s->exposure = 1.0;

    s->jitter_px = 0.4;
    s->drift_px_s[0] = s->drift_px_s[1] = 0.0;
    s->noise_sigma = 1.5;
    s->jpeg_q = 80;
    s->ae_amp = 0.02;
    s->vignette = 0.2;
    s->texsize_log2 = 9;
}

static void place(sf_scene *s, const char *where, double lat, double lon, double heading)
{
    s->place = where;
    s->lat0 = lat;
    s->lon0 = lon;
    s->shore_heading_deg = heading;
}

int sf_scene_make(const char *name, uint64_t seed, sf_scene *s)
{
    int k = -1;
    for (int i = 0; sf_scene_names[i]; i++)
        if (strcmp(name, sf_scene_names[i]) == 0)
            k = i;
    if (k < 0)
        return -1;
    memset(s, 0, sizeof *s);
    snprintf(s->name, sizeof s->name, "%s", name);
    s->seed = seed;
    sf_rng g = sf_rng_for(seed, sf_hash_str(name), 1);
    base(s, &g);

    if (strcmp(name, "straight") == 0) {
        place(s, "Jupiter, Florida (east-facing)", 26.9342, -80.0700, 90.0);
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -10.0, 10.0), 0.55, 0.65, 12.0, 18.0);
    } else if (strcmp(name, "two") == 0) {
        place(s, "Duck, North Carolina", 36.1830, -75.7490, 72.0);
        s->bar_y = sf_range(&g, 60.0, 80.0);
        set_bar(s, sf_range(&g, 0.85, 1.1), sf_range(&g, 0.9, 1.2));
        s->alt = 80.0;
        s->pitch_deg = -35.0;
        s->anchor_v = 0.95;
        double sep = sf_range(&g, 70.0, 100.0), c = sf_range(&g, -8.0, 8.0);
        s->nrips = 2;
        int first = sf_unif(&g) < 0.5; /* which side the faster one is on */
        set_rip(&s->rip[0], &g, c - 0.5 * sep, first ? 0.45 : 0.65, first ? 0.55 : 0.75, 11.0,
                16.0);
        set_rip(&s->rip[1], &g, c + 0.5 * sep, first ? 0.65 : 0.45, first ? 0.75 : 0.55, 13.0,
                20.0);
    } else if (strcmp(name, "oblique") == 0) {
        place(s, "Torrey Pines, California (west-facing)", 32.9300, -117.2600, 265.0);
        double sg = sf_unif(&g) < 0.5 ? -1.0 : 1.0;
        s->wave_dir_deg = sg * sf_range(&g, 13.0, 17.0);
        s->ls_v = sg * sf_range(&g, 0.27, 0.33);
        s->alt = 70.0;
        s->pitch_deg = -40.0;
        s->yaw_rel_deg = sf_range(&g, 25.0, 40.0) * (sf_unif(&g) < 0.5 ? -1.0 : 1.0);
        s->anchor_v = 0.75;
        s->anchor_y = 10.0;
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -8.0, 8.0), 0.45, 0.55, 12.0, 18.0);
        s->rip[0].skew_deg = sg * sf_range(&g, 15.0, 25.0);
    } else if (strcmp(name, "weak") == 0) {
        place(s, "Ocean Beach, San Francisco (west-facing)", 37.7600, -122.5110, 270.0);
        s->alt = 100.0;
        s->bar_y = sf_range(&g, 60.0, 75.0);
        set_bar(s, sf_range(&g, 0.85, 1.1), sf_range(&g, 0.9, 1.2));
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -10.0, 10.0), 0.27, 0.33, 12.0, 18.0);
    } else if (strcmp(name, "onset") == 0) {
        place(s, "Bondi, Sydney (east-south-east-facing)", -33.8915, 151.2767, 112.0);
        s->alt = sf_range(&g, 60.0, 65.0);
        s->frames = 35 * 30;
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -10.0, 10.0), 0.65, 0.75, 12.0, 18.0);
        s->rip[0].t_on = 10.0;
        s->rip[0].ramp_s = 10.0;
        s->rip[0].puls_amp = 0.0;
    } else if (strcmp(name, "nadir") == 0) {
        place(s, "Muizenberg, False Bay (south-facing)", -34.1090, 18.4710, 170.0);
        s->alt = 100.0;
        s->pitch_deg = -90.0;
        s->yaw_rel_deg = -90.0 + sf_range(&g, -8.0, 8.0);
        s->roll_deg = 0.0;
        s->anchor_u = 0.10;
        s->anchor_v = 0.5;
        s->anchor_y = -8.0;
        s->jitter_px = 0.8;
        double a = sf_range(&g, 0.0, 2.0 * SF_PI), v = sf_range(&g, 0.3, 0.6);
        s->drift_px_s[0] = v * cos(a);
        s->drift_px_s[1] = v * sin(a);
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -12.0, 12.0), 0.55, 0.65, 12.0, 18.0);
    } else if (strcmp(name, "glint") == 0) {
        place(s, "Hossegor, France (west-facing, morning sun ahead)", 43.6650, -1.4430, 275.0);
        s->pitch_deg = -40.0;
        s->sun_elev_deg = sf_range(&g, 30.0, 40.0);
        /* the sun 20-35 deg to one side: the glitter path beside the rip */
        s->sun_az_rel_deg = sf_range(&g, 20.0, 35.0) * (sf_unif(&g) < 0.5 ? -1.0 : 1.0);
        s->wind = sf_range(&g, 6.0, 8.0);
        s->chop_dir_deg = sf_range(&g, -15.0, 15.0);
        s->chop_gain = 1.5;
        s->glint_gain = 1.0;
        s->sparkle_rate = 2.0;
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -10.0, 10.0), 0.45, 0.55, 12.0, 18.0);
    } else if (strcmp(name, "overcast") == 0) {
        place(s, "Scheveningen, Netherlands (west-north-west-facing)", 52.1100, 4.2700, 300.0);
        s->overcast = 1;
        s->haze_m = 1200.0;
        s->chop_gain = 0.7;
        s->sparkle_rate = 0.0;
        s->nrips = 1;
        set_rip(&s->rip[0], &g, sf_range(&g, -10.0, 10.0), 0.45, 0.55, 12.0, 18.0);
    } else if (strcmp(name, "calm") == 0) {
        place(s, "Waikiki, Honolulu (south-facing)", 21.2760, -157.8270, 200.0);
        s->wave_H = sf_range(&g, 0.8, 1.0);
        s->wave_dir_deg = sf_range(&g, -8.0, 8.0);
        double v = sf_range(&g, 0.05, 0.10);
        s->ls_v = s->wave_dir_deg < 0 ? -v : v;
    } else if (strcmp(name, "longshore") == 0) {
        place(s, "Cape Hatteras, North Carolina (east-south-east-facing)", 35.2500, -75.5200,
              110.0);
        double sg = sf_unif(&g) < 0.5 ? -1.0 : 1.0;
        s->wave_dir_deg = sg * sf_range(&g, 15.0, 20.0);
        s->ls_v = sg * sf_range(&g, 0.55, 0.65);
        s->sun_elev_deg = sf_range(&g, 35.0, 45.0);
        s->sun_az_rel_deg = sf_range(&g, -30.0, 30.0);
        s->glint_gain = 0.8;
        s->sparkle_rate = 1.5;
    }
    return 0;
}
