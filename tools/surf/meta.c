/* meta.c - truth masks, scene.json and pose.ini (meta.h). */
#include "meta.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "out.h"

double sf_truth_threshold(const sf_scene *s, int r)
{
    double a = 0.35 * s->rip[r].vmax;
    return a > 0.15 ? a : 0.15;
}

void sf_ground_enu(const sf_scene *s, double x, double y, double *east, double *north)
{
    double b = s->shore_heading_deg * SF_DEG;
    *east = x * cos(b) + y * sin(b);
    *north = -x * sin(b) + y * cos(b);
}

static double pixel_area(const sf_cam *cam, int u, int v)
{
    double x[4], y[4];
    double cu[4] = {-0.5, 0.5, 0.5, -0.5}, cv[4] = {-0.5, -0.5, 0.5, 0.5};
    for (int k = 0; k < 4; k++)
        if (!sf_cam_ground(cam, u + cu[k], v + cv[k], &x[k], &y[k], NULL))
            return 0.0;
    double a = 0.0;
    for (int k = 0; k < 4; k++) {
        int j = (k + 1) & 3;
        a += x[k] * y[j] - x[j] * y[k];
    }
    return fabs(0.5 * a);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

void sf_truth_make(sf_truth *t, const sf_scene *s, const sf_world *w, const sf_cam *cam)
{
    int W = cam->w, H = cam->h;
    memset(t, 0, sizeof *t);
    t->rip = sf_alloc((size_t)W * H);
    t->water = sf_alloc((size_t)W * H);
    t->current = sf_alloc(sizeof(float) * 3 * (size_t)W * H);
    t->ground = sf_alloc(sizeof(float) * 3 * (size_t)W * H);
    double fps = (double)s->fps_num / s->fps_den;
    double sum[SF_MAX_RIPS][7];
    memset(sum, 0, sizeof sum);
    double *mot[SF_MAX_RIPS];
    for (int r = 0; r < s->nrips; r++)
        mot[r] = sf_alloc(sizeof(double) * (size_t)W * H);
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            double x, y;
            size_t k = (size_t)v * W + u;
            if (!sf_cam_ground(cam, u, v, &x, &y, NULL))
                continue;
            t->ground[3 * k] = (float)x;
            t->ground[3 * k + 1] = (float)y;
            t->ground[3 * k + 2] = 1.0f;
            if (y < 0.0)
                continue;
            t->water[k] = 255;
            t->nwater++;
            /* the total current at full development (every rip and the
             * alongshore current), and the rip whose own offshore current
             * passes its threshold the most */
            double U = sf_longshore(w, y), V = 0.0, bestv = 0.0;
            int best = -1;
            for (int r = 0; r < s->nrips; r++) {
                double ur, vr;
                sf_rip_current(w, r, x, y, &ur, &vr);
                U += ur;
                V += vr;
                if (vr >= sf_truth_threshold(s, r) && vr > bestv) {
                    best = r;
                    bestv = vr;
                }
            }
            double a = pixel_area(cam, u, v);
            float *c = &t->current[3 * k];
            c[0] = (float)V;
            c[1] = (float)U;
            c[2] = (float)a;
            if (best < 0)
                continue;
            t->rip[k] = 255;
            t->nrip++;
            double *sm = sum[best];
            sm[0] += 1.0;
            sm[1] += a;
            sm[2] += u;
            sm[3] += v;
            sm[4] += a * x;
            sm[5] += a * y;
            sm[6] += a * V;
            t->st[best].mean_u += a * U;
            /* image motion of this water in one frame */
            double u2, v2, dtf = 1.0 / fps;
            if (sf_cam_project(cam, x + U * dtf, y + V * dtf, 0.0, &u2, &v2))
                mot[best][(int)sm[0] - 1] = hypot(u2 - u, v2 - v);
        }
    for (int r = 0; r < s->nrips; r++) {
        sf_ripstat *st = &t->st[r];
        double *sm = sum[r];
        st->pixels = (int)sm[0];
        st->area_m2 = sm[1];
        if (st->pixels > 0) {
            st->cu = sm[2] / sm[0];
            st->cv = sm[3] / sm[0];
            st->cx = sm[4] / sm[1];
            st->cy = sm[5] / sm[1];
            st->mean_v = sm[6] / sm[1];
            st->mean_u /= sm[1];
            qsort(mot[r], (size_t)st->pixels, sizeof(double), cmp_double);
            double ms = 0.0;
            for (int i = 0; i < st->pixels; i++)
                ms += mot[r][i];
            st->px_frame_mean = ms / st->pixels;
            st->px_frame_median = mot[r][st->pixels / 2];
            st->px_frame_max = mot[r][st->pixels - 1];
        }
        free(mot[r]);
    }
}

void sf_truth_free(sf_truth *t)
{
    free(t->rip);
    free(t->water);
    free(t->current);
    free(t->ground);
}

static double norm360(double a)
{
    a = fmod(a, 360.0);
    return a < 0.0 ? a + 360.0 : a;
}

static void latlon_of(const sf_scene *s, double x, double y, double *lat, double *lon)
{
    double e, n;
    sf_ground_enu(s, x, y, &e, &n);
    sf_enu_to_latlon(s->lat0, s->lon0, e, n, lat, lon);
}

void sf_pose_ini(char **out, size_t *n, const sf_scene *s, const sf_cam *cam)
{
    sf_buf b = {0};
    double lat, lon;
    latlon_of(s, cam->pos[0], cam->pos[1], &lat, &lon);
    sf_bprintf(&b, "; ripwatch-surf scene %s seed %llu: the camera of this clip\n", s->name,
               (unsigned long long)s->seed);
    sf_bprintf(&b, "[camera]\nwidth = %d\nheight = %d\nhfov_deg = %.6f\n\n", cam->w, cam->h,
               s->hfov_deg);
    sf_bprintf(&b,
               "[pose]\nlat_deg = %.9f\nlon_deg = %.9f\nheight_m = %.4f\nyaw_deg = %.6f\npitch_deg "
               "= %.6f\n"
               "roll_deg = %.6f\ntakeoff_height_m = 0\n",
               lat, lon, s->alt, norm360(s->shore_heading_deg + s->yaw_rel_deg), s->pitch_deg,
               s->roll_deg);
    *out = b.p;
    *n = b.n;
}

static void json_point(sf_buf *b, const sf_scene *s, const sf_cam *cam, double x, double y)
{
    double e, n, lat, lon, u = -1, v = -1;
    sf_ground_enu(s, x, y, &e, &n);
    sf_enu_to_latlon(s->lat0, s->lon0, e, n, &lat, &lon);
    double ne, nn;
    sf_ground_enu(s, x - cam->pos[0], y - cam->pos[1], &ne, &nn);
    int vis = sf_cam_project(cam, x, y, 0.0, &u, &v);
    sf_bprintf(b,
               "{\"ground_m\": [%.3f, %.3f], \"enu_from_origin_m\": [%.3f, %.3f], "
               "\"enu_from_nadir_m\": [%.3f, %.3f], "
               "\"lat_deg\": %.8f, \"lon_deg\": %.8f, \"pixel\": ",
               x, y, e, n, ne, nn, lat, lon);
    if (vis)
        sf_bprintf(b, "[%.2f, %.2f]}", u, v);
    else
        sf_bprintf(b, "null}");
}

void sf_scene_json(char **out, size_t *n, const sf_scene *s, const sf_world *w, const sf_cam *cam,
                   const sf_fields *f, const sf_truth *t, const double *jx, const double *jy,
                   const double chop_c[2])
{
    sf_buf b = {0};
    double fps = (double)s->fps_num / s->fps_den;
    double yaw = norm360(s->shore_heading_deg + s->yaw_rel_deg);
    double nlat, nlon;
    latlon_of(s, cam->pos[0], cam->pos[1], &nlat, &nlon);
    sf_bprintf(&b,
               "{\n  \"generator\": \"ripwatch-surf\",\n  \"scene\": \"%s\",\n  \"seed\": %llu,\n",
               s->name, (unsigned long long)s->seed);
    sf_bprintf(&b,
               "  \"width\": %d,\n  \"height\": %d,\n  \"fps\": %.6f,\n  \"fps_num\": %d,\n  "
               "\"fps_den\": %d,\n",
               s->width, s->height, fps, s->fps_num, s->fps_den);
    sf_bprintf(&b, "  \"frames\": %d,\n  \"duration_s\": %.4f,\n", s->frames, s->frames / fps);
    sf_bprintf(&b,
               "  \"video\": {\"format\": \"YUV4MPEG2\", \"colourspace\": \"C420jpeg\", "
               "\"chroma\": \"4:2:0, each "
               "Cb/Cr sample the mean of a 2x2 block (centred, jpeg siting)\", \"matrix\": "
               "\"BT.601\", \"range\": "
               "\"studio: Y 16..235, Cb/Cr 16..240\", \"encoder\": \"every frame through an 8x8 "
               "DCT with the JPEG "
               "Annex K tables at quality %d\"},\n",
               s->jpeg_q);
    sf_bprintf(&b,
               "  \"place\": \"%s (a plausible location; the beach, bathymetry and currents are "
               "synthetic)\",\n",
               s->place);
    sf_bprintf(&b, "  \"ground_frame\": \"flat plane z = 0 at the still-water level; x alongshore, "
                   "y cross-shore "
                   "(offshore positive), metres; the still-water shoreline is y = 0\",\n");
    sf_bprintf(
        &b,
        "  \"enu\": {\"origin\": \"ground (0, 0), on the shoreline\", \"origin_lat_deg\": %.8f, "
        "\"origin_lon_deg\": %.8f, \"shore_normal_heading_deg\": %.4f, \"east\": \"x cos(b) + y "
        "sin(b)\", "
        "\"north\": \"-x sin(b) + y cos(b)\", \"b\": \"shore_normal_heading_deg (heading of +y, "
        "clockwise "
        "from north; +x is 90 deg clockwise from +y)\", \"latlon\": \"local tangent plane at the "
        "origin with "
        "the WGS84 radii of curvature (error under 1 cm within 1 km)\"},\n",
        s->lat0, s->lon0, s->shore_heading_deg);
    double cx, cy, cd, x1, y1, x2, y2, x3, y3, x4, y4;
    sf_cam_ground(cam, cam->cx, cam->cy, &cx, &cy, &cd);
    sf_cam_ground(cam, cam->cx - 0.5, cam->cy, &x1, &y1, NULL);
    sf_cam_ground(cam, cam->cx + 0.5, cam->cy, &x2, &y2, NULL);
    sf_cam_ground(cam, cam->cx, cam->cy - 0.5, &x3, &y3, NULL);
    sf_cam_ground(cam, cam->cx, cam->cy + 0.5, &x4, &y4, NULL);
    sf_bprintf(&b,
               "  \"camera\": {\"model\": \"pinhole, no distortion, f = (width/2)/tan(hfov/2), "
               "pixel (0,0) = centre "
               "of the top-left pixel, principal point at the image centre\", \"height_m\": %.4f, "
               "\"yaw_deg\": %.6f, "
               "\"yaw_rel_shore_normal_deg\": %.6f, \"pitch_deg\": %.6f, \"roll_deg\": %.6f, "
               "\"hfov_deg\": %.6f, "
               "\"focal_px\": %.6f, \"position_ground_m\": [%.4f, %.4f], \"nadir_lat_deg\": %.9f, "
               "\"nadir_lon_deg\": "
               "%.9f, \"conventions\": \"yaw: heading of the optical axis, clockwise from north; "
               "pitch: optical axis "
               "above the horizon (-90 = straight down); roll: about the optical axis, clockwise "
               "seen from behind "
               "(ripwatch's [pose] conventions)\", \"flat_ground\": \"the Earth's curvature is "
               "ignored: at 400 m the "
               "sea surface drops d^2/2R = 1.3 cm\"},\n",
               s->alt, yaw, s->yaw_rel_deg, s->pitch_deg, s->roll_deg, s->hfov_deg, cam->F,
               cam->pos[0], cam->pos[1], nlat, nlon);
    sf_bprintf(&b, "  \"gsd_m_per_px\": %.5f,\n  \"gsd_along_m_per_px\": %.5f,\n",
               hypot(x2 - x1, y2 - y1), hypot(x4 - x3, y4 - y3));
    sf_bprintf(&b,
               "  \"image_centre_ground_m\": [%.3f, %.3f],\n  \"image_centre_distance_m\": %.3f,\n",
               cx, cy, cd);
    sf_bprintf(&b,
               "  \"bathymetry\": {\"h\": \"slope y - bar_h exp(-(y - bar_y)^2 / (2 bar_sigma^2)) "
               "(1 - c(x, y)); c = "
               "1 - prod_r (1 - exp(-(x - x_r - y tan(skew_r))^2 / (2 sg_r^2))), sg_r = gap_r / "
               "2.3548; plus the "
               "channel scour chan_depth c exp(-((y - bar_y)/(0.7 bar_y))^2) smoothstep(0, 0.4 "
               "bar_y, y)\", "
               "\"chan_depth_m\": %.3f, "
               "\"slope\": %.6f, \"slope_1_in\": %.2f, \"bar_y_m\": %.3f, \"bar_h_m\": %.3f, "
               "\"bar_sigma_m\": %.3f, "
               "\"bar_crest_depth_m\": %.3f},\n",
               s->chan_depth, s->slope, 1.0 / s->slope, s->bar_y, s->bar_h, s->bar_sigma,
               s->slope * s->bar_y - s->bar_h);
    double c_off = w->omega / w->k_off;
    sf_bprintf(&b,
               "  \"waves\": {\"period_s\": %.4f, \"height_m\": %.4f, \"height_at_y_m\": %.3f, "
               "\"direction_deg\": %.4f, \"direction_note\": \"angle of travel from onshore (-y), "
               "positive toward "
               "+x, at y_off\", \"dispersion\": \"linear: omega^2 = g k tanh(k h) (sqrt(g h) in "
               "the surf zone)\", "
               "\"phase\": \"omega t - Phi(x, y), Phi = kx x - integral_0^y ky dy, kx = k "
               "sin(theta) constant "
               "(Snell), ky = k cos(theta), with the local depth\", \"speed_at_y_off_m_s\": %.4f, "
               "\"speed_at_bar_crest_m_s\": %.4f, \"breaking\": \"Dally, Dean and Dalrymple "
               "(1985): breaks when H > "
               "gamma h, dF/ds = -(K/h)(F - F_stable), F_stable from H = gamma_s h, reforms below "
               "it\", \"gamma\": "
               "%.3f, \"gamma_stable\": %.3f, \"dally_k\": %.3f, \"group_length_waves\": %.3f, "
               "\"group_amp\": %.3f, "
               "\"per_wave_spread\": %.3f, \"runup_m\": %.3f},\n",
               s->wave_T, s->wave_H, s->y_off, s->wave_dir_deg, c_off,
               w->omega / sf_wavenumber(w->omega, s->slope * s->bar_y - s->bar_h), s->gamma_b,
               s->gamma_s, s->dally_k, s->group_waves, s->group_amp, s->wave_rand, s->runup);
    sf_bprintf(
        &b,
        "  \"currents\": {\"rip\": \"psi = V s0 P(y) e(xi), xi = (x - x_r - y tan(skew)) / s(y); u "
        "= "
        "-dpsi/dy, v = dpsi/dx; e = integral of q(xi) = g(xi) - g(xi/m)/m, g(z) = exp(-z^2/2), m = "
        "%.1f "
        "(return flow); P = sin^2(pi y / (2 y_peak)) up to y_peak, exp(-((y - y_peak)/L_head)^2) "
        "beyond; s(y) = "
        "s0 (1 + (y - y_peak)/L_spread) beyond y_peak\", \"y_peak_m\": %.3f, \"L_head_m\": %.3f, "
        "\"L_spread_m\": %.3f, \"surf_zone_width_m\": %.3f, \"alongshore\": \"u(y) = V_ls (y/y_ls) "
        "exp(1 - "
        "y/y_ls)\", \"alongshore_peak_m_s\": %.4f, \"alongshore_y_m\": %.3f, \"amplitude\": \"rip "
        "r's field "
        "times a_r(t) = ramp(t) (1 + puls_amp sin(2 pi t / puls_period + puls_phase)); ramp = 0 "
        "before t_on, "
        "smoothstep over ramp_s after (1 without an onset)\"},\n",
        SF_RETURN_RATIO, w->y_peak, w->head_len, w->spread_len, w->surf_w, s->ls_v, s->ls_ypeak);
    sf_bprintf(&b, "  \"rips\": [");
    for (int r = 0; r < s->nrips; r++) {
        const sf_rip *rp = &s->rip[r];
        const sf_ripstat *st = &t->st[r];
        sf_bprintf(
            &b,
            "%s\n    {\"id\": %d, \"peak_speed_m_s\": %.4f, \"width_m\": %.3f, \"sigma_m\": %.3f, "
            "\"gap_m\": %.3f, \"skew_deg\": %.3f, \"onset_s\": %.3f, \"ramp_s\": %.3f, "
            "\"puls_amp\": %.4f, "
            "\"puls_period_s\": %.3f, \"puls_phase_rad\": %.4f, \"shore_normal_heading_deg\": "
            "%.4f,\n",
            r ? "," : "", r + 1, rp->vmax, rp->width, w->sigma0[r], rp->gap, rp->skew_deg, rp->t_on,
            rp->t_on > 0 ? rp->ramp_s : 0.0, rp->puls_amp, rp->puls_period, rp->puls_phase,
            s->shore_heading_deg);
        sf_bprintf(&b, "     \"neck_at_shore\": ");
        json_point(&b, s, cam, rp->x0, 0.0);
        sf_bprintf(&b, ",\n     \"peak\": ");
        json_point(&b, s, cam, rp->x0 + w->y_peak * tan(rp->skew_deg * SF_DEG), w->y_peak);
        sf_bprintf(&b,
                   ",\n     \"truth_pixels\": %d, \"truth_area_m2\": %.2f, \"truth_centroid_px\": "
                   "[%.2f, %.2f], "
                   "\"truth_centroid\": ",
                   st->pixels, st->area_m2, st->cu, st->cv);
        json_point(&b, s, cam, st->cx, st->cy);
        double hd = norm360(s->shore_heading_deg + atan2(st->mean_u, st->mean_v) / SF_DEG);
        sf_bprintf(
            &b,
            ",\n     \"truth_mean_offshore_m_s\": %.4f, \"truth_mean_current_m_s\": [%.4f, %.4f], "
            "\"truth_mean_heading_deg\": %.3f, \"truth_px_per_frame\": {\"mean\": %.4f, "
            "\"median\": %.4f, "
            "\"max\": %.4f, \"at_480_wide\": {\"mean\": %.4f, \"median\": %.4f, \"max\": %.4f}},\n",
            st->mean_v, st->mean_u, st->mean_v, hd, st->px_frame_mean, st->px_frame_median,
            st->px_frame_max, st->px_frame_mean * 480.0 / s->width,
            st->px_frame_median * 480.0 / s->width, st->px_frame_max * 480.0 / s->width);
        sf_bprintf(&b, "     \"amplitude_per_frame\": [");
        for (int k = 0; k < s->frames; k++)
            sf_bprintf(&b, "%s%.4f", k ? ", " : "", sf_rip_amp(w, r, k / fps));
        sf_bprintf(&b, "]}");
    }
    sf_bprintf(&b, "%s],\n", s->nrips ? "\n  " : "");
    sf_bprintf(&b,
               "  \"tracers\": {\"method\": \"semi-Lagrangian: bilinear value at the departure "
               "point x - U dt, "
               "every frame\", \"foam_grid_m\": %.3f, \"foam_grid_cells\": [%d, %d], "
               "\"foam_dynamic_rows_to_y_m\": "
               "%.2f, \"foam_lifetime_s\": %.3f, \"sediment_grid_m\": %.3f, "
               "\"sediment_lifetime_s\": %.3f, "
               "\"spinup_s\": %.1f, \"spinup_step_s\": 1.0, \"grid_origin_m\": [%.3f, %.3f]},\n",
               f->da, f->anx, f->any, f->ay0 + (f->any_dyn - 1) * f->da, s->foam_tau, f->db,
               s->sed_tau, s->spinup_s, f->ax0, f->ay0);
    double ca = s->chop_dir_deg * SF_DEG;
    sf_bprintf(&b,
               "  \"texture\": {\"method\": \"Neyret's two-phase advected texture coordinates "
               "(grid %.1f m, period "
               "%.2f s, weights 1 - |2 frac - 1|, contrast renormalised) over a periodic tile\", "
               "\"texel_m\": 0.08, "
               "\"tile_texels\": %d, \"wind_m_s\": %.3f, \"chop_direction_deg\": %.3f, "
               "\"chop_direction_note\": "
               "\"direction of travel, clockwise from onshore (-y)\", \"chop_travel_unit_ground\": "
               "[%.4f, %.4f], "
               "\"chop_gain\": %.3f, \"chop_bands_m\": [[0.35, 0.9], [0.9, 2.5]], "
               "\"chop_band_speeds_m_s\": [%.4f, "
               "%.4f], \"chop_speed_note\": \"each band is a quadrature pair a cos(w t) + b sin(w "
               "t) travelling at its mean "
               "wavenumber's deep-water phase speed sqrt(g / k), relative to the water\", "
               "\"orbital_motion\": \"water-borne fields are seen "
               "displaced by the linear orbital excursion xi = (H/2) coth(kh) sin(phase) along the "
               "wave direction, and drift with the current plus that excursion's Stokes drift "
               "(omega / k)(1 - sqrt(1 - (k |xi|)^2)) shoreward, so that a fixed point's mean "
               "velocity is the current\"},\n",
               f->db, f->tex_period, 1 << s->texsize_log2, s->wind, s->chop_dir_deg, -sin(ca),
               -cos(ca), s->chop_gain, chop_c[0], chop_c[1]);
    sf_bprintf(&b,
               "  \"light\": {\"overcast\": %s, \"sun_elevation_deg\": %.3f, "
               "\"sun_azimuth_rel_camera_deg\": %.3f, "
               "\"sun_heading_deg\": %.3f, \"glint_gain\": %.3f, \"sparkle_rate\": %.3f, "
               "\"haze_m\": %.1f},\n",
               s->overcast ? "true" : "false", s->sun_elev_deg, s->sun_az_rel_deg,
               norm360(yaw + s->sun_az_rel_deg), s->glint_gain, s->sparkle_rate, s->haze_m);
    sf_bprintf(&b,
               "  \"sensor\": {\"noise_sigma_grey\": %.3f, \"jpeg_quality\": %d, "
               "\"auto_exposure_amp\": %.3f, "
               "\"vignette\": %.3f, \"jitter_px\": %.3f, \"drift_px_s\": [%.4f, %.4f]},\n",
               s->noise_sigma, s->jpeg_q, s->ae_amp, s->vignette, s->jitter_px, s->drift_px_s[0],
               s->drift_px_s[1]);
    sf_bprintf(&b, "  \"camera_offsets_note\": \"frame k shows what frame 0's camera sees at pixel "
                   "(u + dx_k, v + "
                   "dy_k): the scene moves by (-dx_k, -dy_k) in the image; the truth is in frame "
                   "0's pixels\",\n");
    sf_bprintf(&b, "  \"camera_offsets_px\": [");
    for (int k = 0; k < s->frames; k++)
        sf_bprintf(&b, "%s[%.4f, %.4f]", k ? ", " : "", jx[k], jy[k]);
    sf_bprintf(&b, "],\n");
    sf_bprintf(&b, "  \"truth\": {\"rip\": \"truth_rip.pgm: 255 where the pixel (frame 0, its "
                   "centre) sees water (y >= "
                   "0) and some rip r's own offshore current (relative to the shore normal, fully "
                   "developed, no "
                   "pulsation) is at least max(0.15 m/s, 0.35 x its peak): the neck and head; "
                   "feeders, which run "
                   "alongshore, fall below it\", \"water\": \"truth_water.pgm: 255 where the pixel "
                   "sees the sea (y >= 0, "
                   "the still-water line; foam included, the swash on the beach not)\", \"stats\": "
                   "\"truth_* over rip "
                   "r's pixels; area, ground centroid and mean current weighted by each pixel's "
                   "ground area; the mean "
                   "current is the total current at full development\", \"thresholds_m_s\": [");
    for (int r = 0; r < s->nrips; r++)
        sf_bprintf(&b, "%s%.4f", r ? ", " : "", sf_truth_threshold(s, r));
    sf_bprintf(&b, "]},\n  \"pixels\": {\"water\": %d, \"rip\": %d, \"total\": %d}\n}\n", t->nwater,
               t->nrip, s->width * s->height);
    *out = b.p;
    *n = b.n;
}
