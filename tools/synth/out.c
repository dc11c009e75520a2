/* out.c - ripwatch-synth's text outputs: scene.json (the scene's parameters
 * and truth statistics), pose.ini (a ripwatch config) and video.srt (a
 * DJI-style flight log), formatted in memory and written atomically. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "rw_error.h"
#include "rw_file.h"
#include "synth.h"

static void bprintf(sy_buf *b, const char *fmt, ...)
{
    if (b->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = b->cap - b->len;
        int n = vsnprintf(b->d ? b->d + b->len : NULL, b->d ? room : 0, fmt, ap);
        va_end(ap);
        if (n < 0) {
            b->failed = 1;
            return;
        }
        if (b->d && (size_t)n < room) {
            b->len += (size_t)n;
            return;
        }
        size_t nc = (b->cap ? b->cap * 2 : 4096) + (size_t)n;
        char *nd = realloc(b->d, nc);
        if (!nd) {
            b->failed = 1;
            return;
        }
        b->d = nd;
        b->cap = nc;
    }
}

static void json_point(sy_buf *b, const sy_camera *c, const char *key, double x, double y)
{
    double u = -1, v = -1;
    ground_to_pixel(c, x, y, &u, &v);
    bprintf(b, "\"%s\": {\"ground_m\": [%.3f, %.3f], \"pixel\": [%.2f, %.2f]}", key, x, y, u, v);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void write_scene_json(sy_buf *b, const sy_scene *s, const sy_camera *c, const sy_field *F,
                      const sy_motion *mo, const sy_stats *st)
{
    const double *jit = mo->jit;
    double dt = (double)s->fps_den / s->fps_num;
    long water = 0, riptot = 0, sand = 0, sky = 0, strc = 0;
    for (int i = 0; i < F->n; i++) {
        strc += F->kind[i] == PX_STRUCT;
        water += F->kind[i] == PX_WATER;
        sand += F->kind[i] == PX_SAND;
        sky += F->kind[i] == PX_SKY;
        riptot += F->truth_rip[i] != 0;
    }
    bprintf(b, "{\n  \"generator\": \"ripwatch-synth\",\n  \"scene\": \"%s\",\n  \"seed\": %llu,\n",
            s->name, (unsigned long long)s->seed);
    bprintf(b,
            "  \"width\": %d,\n  \"height\": %d,\n  \"frames\": %d,\n  \"fps\": %.6f,\n  "
            "\"fps_num\": %d,\n  \"fps_den\": %d,\n",
            s->width, s->height, s->frames, (double)s->fps_num / s->fps_den, s->fps_num,
            s->fps_den);
    bprintf(b, "  \"frame_format\": \"y4m C420mpeg2, BT.601 studio range (Y 16..235); chroma = "
               "mean of each 2x2 RGB block\",\n");
    bprintf(b, "  \"ground_frame\": \"flat plane z = 0 at sea level; x alongshore (image right), y "
               "offshore (along the camera heading yaw_deg), metres; shoreline y = 0; origin: the "
               "shoreline point straight ahead of the camera\",\n");
    bprintf(b, "  \"pose_convention\": \"yaw_deg: heading of the optical axis, clockwise from true "
               "north; pitch_deg: optical axis above the horizon (-90 = straight down); roll_deg: "
               "about the optical axis, clockwise seen from behind; pinhole, no distortion, f = "
               "(width/2)/tan(hfov/2), pixel (0,0) = centre of the top-left pixel\",\n");
    bprintf(b,
            "  \"camera\": {\"height_m\": %.3f, \"pitch_deg\": %.3f, \"yaw_deg\": %.3f, "
            "\"roll_deg\": %.3f, \"hfov_deg\": %.3f, \"focal_px\": %.4f, \"ground_m\": [%.3f, "
            "%.3f], \"lat_deg\": %.7f, \"lon_deg\": %.7f},\n",
            s->cam_h, s->pitch_deg, s->yaw_deg, s->roll_deg, s->hfov_deg, c->f, c->c[0], c->c[1],
            s->lat_deg, s->lon_deg);
    bprintf(b,
            "  \"gsd_m_per_px\": %.5f,\n  \"gsd_along_m_per_px\": %.5f,\n  "
            "\"image_centre_ground_m\": [%.3f, %.3f],\n",
            st->gsd_across, st->gsd_along, st->centre_x, st->centre_y);
    bprintf(b, "  \"enu_frame\": \"metres east and north of the camera nadir (the ground point "
               "below the camera, at lat_deg/lon_deg), on the flat ground plane: east = dx "
               "cos(yaw) + dy sin(yaw), north = -dx sin(yaw) + dy cos(yaw) with (dx, dy) the "
               "ground-frame offset from the nadir; headings in degrees clockwise from north\",\n");
    bprintf(b, "  \"nadir_ground_m\": [%.3f, %.3f],\n  \"nadir_enu_m\": [0.0, 0.0],\n", c->c[0],
            c->c[1]);
    bprintf(
        b,
        "  \"srt\": {\"file\": \"video.srt\", \"blocks\": %d, \"rel_alt_m\": %.4f, \"abs_alt_m\": "
        "%.4f, \"water_level_in_abs_alt_datum_m\": 10.0, \"note\": \"DJI bracket style, one block "
        "per frame, FrameCnt = frame + 1; rel_alt = height above the water (take-off at the water "
        "level: takeoff_height_m = 0); abs_alt = rel_alt + 10; gimbal angles = the pose\"},\n",
        s->frames, s->cam_h, s->cam_h + 10.0);
    double su, sv;
    if (ground_to_pixel(c, 0.0, 0.0, &su, &sv))
        sv = -1;
    if (s->shore_r > 0.0) {
        double R = s->shore_r, te = s->shore_edge_deg * SY_PI / 180.0, eu[2] = {-1, -1},
               ev[2] = {-1, -1};
        for (int k = 0; k < 2; k++)
            ground_to_pixel(c, (k ? 1.0 : -1.0) * R * sin(te), R * cos(te) - R, &eu[k], &ev[k]);
        bprintf(b,
                "  \"shoreline\": {\"type\": \"circular\", \"shape\": \"headland\", \"radius_m\": "
                "%.3f, \"centre_ground_m\": [0.0, %.3f], \"apex_ground_m\": [0.0, 0.0], "
                "\"pixel_row_at_centre_column\": %.2f, \"normal_angle_at_frame_edges_deg\": %.3f, "
                "\"frame_exit_pixels\": [[%.2f, %.2f], [%.2f, %.2f]], "
                "\"note\": \"shoreline: x^2 + (y + R)^2 = R^2; shore-following coordinates: arc "
                "length s = R atan2(x, y + R) from the apex, distance offshore n = hypot(x, y + R) "
                "- R; the shore normal at s points atan2(x, y + R) clockwise from the ground y "
                "axis; surf zone, breakers, rip, feeders and drift are laid out in (s, n) and the "
                "currents turned by the local normal angle; the frame exit pixels are where the "
                "shoreline leaves the frame, the shore normal there is "
                "normal_angle_at_frame_edges_deg off the image vertical\"},\n",
                R, -R, sv, s->shore_edge_deg, fabs(eu[0]) < 0.005 ? 0.0 : eu[0], ev[0], eu[1],
                ev[1]);
    } else {
        bprintf(b,
                "  \"shoreline\": {\"type\": \"straight\", \"y_m\": 0.0, "
                "\"pixel_row_at_centre_column\": %.2f},\n",
                sv);
    }
    bprintf(b, "  \"surf_zone_m\": [0.0, %.3f],\n", s->y_break);
    double tw = s->wave_len / s->wave_c;
    double wdir = s->wave_dir_deg * SY_PI / 180.0;
    bprintf(b,
            "  \"waves\": {\"speed_m_s\": %.3f, \"wavelength_m\": %.3f, \"period_s\": %.3f, "
            "\"direction_from_shore_normal_deg\": %.3f, \"speed_px_per_frame_at_centre\": %.4f},\n",
            s->wave_c, s->wave_len, tw, s->wave_dir_deg,
            image_speed(c, st->centre_x, st->centre_y, s->wave_c * sin(wdir),
                        -s->wave_c * cos(wdir), dt));
    bprintf(b, "  \"texture_advection\": {\"period_s\": %.3f, \"feature_size_m\": [0.75, 6.0]},\n",
            TEX_PERIOD_S);
    bprintf(b, "  \"drift_m_s\": [%.4f, %.4f],\n", s->drift_u, s->drift_v);
    if (s->longshore != 0.0) {
        double yl = 0.55 * s->y_break;
        bprintf(b,
                "  \"longshore_current\": {\"peak_m_s\": %.4f, \"peak_y_m\": %.3f, "
                "\"peak_px_per_frame_at_centre_column\": %.4f},\n",
                s->longshore, yl, image_speed(c, 0.0, yl, s->longshore, 0.0, dt));
    }
    bprintf(b,
            "  \"rip_truth_rule\": \"water pixels where a jet's offshore speed >= %.2f of its "
            "peak\",\n",
            RIP_TRUTH_FRACTION);
    bprintf(b, "  \"rip_truth_stats\": \"truth_area_m2, truth_centroid_*, truth_mean_*: over the "
               "rip's truth pixels, each weighted by its ground area (the ground quadrilateral of "
               "its corners); truth_mean_speed_m_s: mean offshore (ground y) component of the "
               "surface current; truth_mean_current_m_s: [alongshore x, offshore y]; "
               "truth_heading_deg: direction of the mean current, clockwise from north\",\n");
    bprintf(b, "  \"rips\": [");
    /* image speeds of all truth pixels, for the median */
    double *sp = malloc(sizeof(double) * (size_t)(riptot > 0 ? riptot : 1));
    for (int k = 0; k < s->n_rips; k++) {
        const sy_rip *r = &s->rip[k];
        long cnt = 0;
        int bx0 = s->width, by0 = s->height, bx1 = -1, by1 = -1;
        double wa = 0.0, wx = 0.0, wy = 0.0, wu = 0.0, wv = 0.0; /* ground-area weighted sums */
        for (int i = 0; i < F->n && sp; i++) {
            if (!F->truth_rip[i])
                continue;
            double dxdy, th, n;
            shore_coords(s, F->gx[i], F->gy[i], &th, &n);
            double fr = jet_frac(s, r, rip_x(s, r, F->gx[i], th, n), n, &dxdy);
            /* pixel belongs to this rip if this jet is the strongest there */
            int mine = 1;
            for (int q = 0; q < s->n_rips; q++)
                if (q != k &&
                    jet_frac(s, &s->rip[q], rip_x(s, &s->rip[q], F->gx[i], th, n), n, NULL) > fr)
                    mine = 0;
            if (!mine)
                continue;
            sp[cnt++] = image_speed(c, F->gx[i], F->gy[i], F->cu[i], F->cv[i], dt);
            int u = i % F->w, v = i / F->w;
            double pa = pixel_area(c, u, v), px, py;
            if (pa > 0.0 && !pixel_to_ground(c, u, v, &px, &py, NULL)) {
                wa += pa;
                wx += pa * px;
                wy += pa * py;
                wu += pa * F->cu[i];
                wv += pa * F->cv[i];
            }
            if (u < bx0)
                bx0 = u;
            if (u > bx1)
                bx1 = u;
            if (v < by0)
                by0 = v;
            if (v > by1)
                by1 = v;
        }
        double med = 0, mn = 0, mx = 0;
        if (cnt > 0) {
            qsort(sp, (size_t)cnt, sizeof(double), cmp_double);
            med = sp[cnt / 2];
            mn = sp[0];
            mx = sp[cnt - 1];
        }
        double xp, yp, xh, yh, x0g, y0g;
        rip_to_ground(s, r, jet_axis(s, r, r->y_peak, NULL), r->y_peak, &xp, &yp);
        rip_to_ground(s, r, jet_axis(s, r, r->y_head, NULL), r->y_head, &xh, &yh);
        rip_to_ground(s, r, r->x0, 0.0, &x0g, &y0g);
        double pu, pv;
        current_at(s, xp, yp, &pu, &pv, NULL, NULL);
        bprintf(b,
                "%s\n    {\"id\": %d, \"peak_speed_m_s\": %.4f, \"width_m\": %.3f, \"sigma_m\": "
                "%.3f, \"bend_m\": %.3f, \"y_head_m\": %.3f, ",
                k ? "," : "", k + 1, r->peak, 2.0 * r->sigma * sqrt(-2.0 * log(RIP_TRUTH_FRACTION)),
                r->sigma, r->bend, r->y_head);
        json_point(b, c, "shore", x0g, y0g);
        bprintf(b, ", ");
        json_point(b, c, "peak", xp, yp);
        bprintf(b, ", ");
        json_point(b, c, "head", xh, yh);
        if (s->shore_r > 0.0)
            bprintf(b, ", \"shore_arc_m\": %.3f, \"shore_normal_deg\": %.3f", r->x0,
                    r->x0 / s->shore_r * 180.0 / SY_PI);
        bprintf(
            b,
            ",\n     \"current_at_peak_m_s\": [%.4f, %.4f], \"speed_px_per_frame_at_peak\": %.4f, ",
            pu, pv, image_speed(c, xp, yp, pu, pv, dt));
        bprintf(b,
                "\"truth_pixels\": %ld, \"truth_bbox_px\": [%d, %d, %d, %d], "
                "\"truth_px_per_frame\": {\"min\": %.4f, \"median\": %.4f, \"max\": %.4f},\n     ",
                cnt, bx0, by0, bx1, by1, mn, med, mx);
        /* over this rip's truth pixels, each weighted by its ground area */
        double ce = 0.0, cn = 0.0, gxm = 0.0, gym = 0.0, mu = 0.0, mv = 0.0, ve, vn, hd = 0.0;
        if (wa > 0.0) {
            gxm = wx / wa;
            gym = wy / wa;
            mu = wu / wa;
            mv = wv / wa;
            ground_vec_to_en(s, gxm - c->c[0], gym - c->c[1], &ce, &cn);
            ground_vec_to_en(s, mu, mv, &ve, &vn);
            hd = fmod(atan2(ve, vn) * 180.0 / SY_PI + 360.0, 360.0);
        }
        bprintf(b,
                "\"truth_area_m2\": %.3f, \"truth_centroid_ground_m\": [%.3f, %.3f], "
                "\"truth_centroid_enu_m\": [%.3f, %.3f], "
                "\"truth_mean_speed_m_s\": %.4f, \"truth_mean_current_m_s\": [%.4f, %.4f], "
                "\"truth_heading_deg\": %.3f}",
                wa, gxm, gym, ce, cn, mv, mu, mv, hd);
    }
    free(sp);
    bprintf(b, "%s],\n", s->n_rips ? "\n  " : "");
    if (s->n_struct)
        bprintf(b,
                "  \"pixels\": {\"water\": %ld, \"sand\": %ld, \"sky\": %ld, \"rip\": %ld, "
                "\"structure\": %ld},\n",
                water, sand, sky, riptot, strc);
    else
        bprintf(b, "  \"pixels\": {\"water\": %ld, \"sand\": %ld, \"sky\": %ld, \"rip\": %ld},\n",
                water, sand, sky, riptot);
    if (s->n_struct) {
        bprintf(b,
                "  \"structures_note\": \"axis-aligned rectangles on the ground plane [x0, x1] x "
                "[y0, y1] m; their pixels (pixel centre inside) are 255 in truth_structure.pgm, "
                "neither water in truth_water.pgm nor rip in truth_rip.pgm; the current is 0 on "
                "them and falls smoothly to 0 within 2 m of them; the jet and its feeders do not "
                "reach the far side of the jetty before its tip\",\n");
        bprintf(b, "  \"structures\": [");
        for (int k = 0; k < s->n_struct; k++) {
            const sy_struct *t = &s->st[k];
            long cnt = 0;
            int bx0 = s->width, by0 = s->height, bx1 = -1, by1 = -1;
            for (int i = 0; i < F->n; i++) {
                if (F->sid[i] != k + 1)
                    continue;
                int u = i % F->w, v = i / F->w;
                cnt++;
                if (u < bx0)
                    bx0 = u;
                if (u > bx1)
                    bx1 = u;
                if (v < by0)
                    by0 = v;
                if (v > by1)
                    by1 = v;
            }
            bprintf(b,
                    "%s\n    {\"id\": %d, \"type\": \"%s\", \"x_m\": [%.3f, %.3f], \"y_m\": [%.3f, "
                    "%.3f], \"width_m\": %.3f, \"length_m\": %.3f, "
                    "\"connected_to_land\": %s, \"pixels\": %ld, \"bbox_px\": [%d, %d, %d, %d]",
                    k ? "," : "", k + 1, t->type == ST_JETTY ? "jetty" : "breakwater", t->x0, t->x1,
                    t->y0, t->y1, t->type == ST_JETTY ? t->x1 - t->x0 : t->y1 - t->y0,
                    t->type == ST_JETTY ? t->y1 : t->x1 - t->x0, t->y0 < 0.0 ? "true" : "false",
                    cnt, bx0, by0, bx1, by1);
            if (t->type == ST_JETTY)
                bprintf(b, ", \"rip_side\": \"%s\", \"rip_axis_from_edge_m\": %.3f",
                        s->jetty_side > 0 ? "+x" : "-x", s->n_rips ? s->rip[0].sigma : 0.0);
            bprintf(b, "}");
        }
        bprintf(b, "\n  ],\n");
    }
    bprintf(b, "  \"jitter_px\": %.3f,\n  \"jitter_offsets_px\": [", s->jitter_px);
    for (int f = 0; f < s->frames; f++)
        bprintf(b, "%s[%.4f, %.4f]", f ? ", " : "", jit[2 * f], jit[2 * f + 1]);
    bprintf(b, "],\n  \"jitter_note\": \"frame f shows the scene shifted by minus its offset "
               "(out(u,v) = scene(u+dx, v+dy)); truth images are unshifted\",\n");
    if (mo->gimbal) {
        double ex, ey;
        drift_offset(s, (double)(s->frames - 1) * s->fps_den / s->fps_num, &ex, &ey);
        bprintf(b,
                "  \"camera_drift\": {\"rate_px_s\": [%.4f, %.4f], \"rate_variation\": %.4f, "
                "\"variation_period_s\": %.3f, \"variation_phase_rad\": %.4f, "
                "\"drift_at_last_frame_px\": [%.4f, %.4f], \"total_at_last_frame_px\": [%.4f, "
                "%.4f], \"render_margin_px\": %d,\n",
                s->drift_rate[0], s->drift_rate[1], s->drift_var, s->drift_period, s->drift_phase,
                ex, ey, mo->off[2 * (s->frames - 1)], mo->off[2 * (s->frames - 1) + 1], mo->margin);
        bprintf(
            b,
            "    \"note\": \"camera_offsets_px = drift + jitter_offsets_px (the jitter taken "
            "relative to frame 0, so frame 0 has offset [0, 0]); drift(t) = rate * (t + var T/(2 "
            "pi) (cos(phase) - cos(2 pi t/T + phase))), t = frame / fps; sign as jitter_note: "
            "frame f shows frame 0's view shifted by minus its offset, out_f(u,v) = frame0(u+dx, "
            "v+dy), dx > 0: the camera turned right; truth images are in frame 0's pixels. "
            "Rendered as a pure image translation: the scene is rendered render_margin_px larger "
            "on every side and each frame is the bilinear crop at its offset (no clamped border). "
            "video.srt logs gb_yaw/gb_pitch of a camera turned to look along frame 0's ray through "
            "pixel (cx+dx, cy+dy): right at the image centre, approximate elsewhere (a real yaw of "
            "a tilted camera also rotates the image slightly about its centre)\",\n");
        bprintf(b, "    \"gb_yaw_deg\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s%.5f", f ? ", " : "", mo->gimbal[2 * f]);
        bprintf(b, "],\n    \"gb_pitch_deg\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s%.5f", f ? ", " : "", mo->gimbal[2 * f + 1]);
        bprintf(b, "]},\n  \"camera_offsets_px\": [");
        for (int f = 0; f < s->frames; f++)
            bprintf(b, "%s[%.4f, %.4f]", f ? ", " : "", mo->off[2 * f], mo->off[2 * f + 1]);
        bprintf(b, "],\n");
    }
    if (s->overcast) {
        const sy_palette *P = scene_palette(s);
        bprintf(
            b,
            "  \"palette\": {\"name\": \"overcast\", \"water_hsv_shallow\": [%.1f, %.3f, %.3f], "
            "\"water_hsv_60m\": [%.1f, %.3f, %.3f], "
            "\"sand_hsv_dry\": [%.1f, %.3f, %.3f], \"foam_rgb\": [%.3f, %.3f, %.3f], \"sky_hsv\": "
            "[%.1f, %.3f, %.3f], \"texture_gain\": %.3f, \"swell_amplitude\": %.3f, "
            "\"note\": \"before haze and texture; after tests/data/cirn-duck/00001000.jpg "
            "(overcast, Duck NC)\"},\n",
            P->water_h, P->water_s, P->water_v, P->water_h + P->water_dh, P->water_s + P->water_ds,
            P->water_v + P->water_dv, P->sand_h, P->sand_s, P->sand_v, P->foam[0], P->foam[1],
            P->foam[2], P->sky_h, P->sky_s, P->sky_v, P->tex_gain, s->swell_amp);
    }
    bprintf(b, "  \"render_seconds\": %.3f\n}\n", st->render_s);
}

void write_pose_ini(sy_buf *b, const sy_scene *s)
{
    bprintf(b, "[camera]\nwidth = %d\nheight = %d\nhfov_deg = %.6f\n\n", s->width, s->height,
            s->hfov_deg);
    bprintf(b,
            "[pose]\nlat_deg = %.8f\nlon_deg = %.8f\nheight_m = %.4f\nyaw_deg = %.6f\npitch_deg = "
            "%.6f\nroll_deg = %.6f\n",
            s->lat_deg, s->lon_deg, s->cam_h, s->yaw_deg, s->pitch_deg, s->roll_deg);
    bprintf(b, "takeoff_height_m = 0\n");
}

/* Milliseconds of the start of frame k, rounded to the nearest as DJI does. */
static long long srt_ms(long long k, const sy_scene *s)
{
    long long num = s->fps_num, den = s->fps_den;
    return (k * 1000 * den * 2 + num) / (2 * num);
}

static void srt_stamp(sy_buf *b, long long ms)
{
    bprintf(b, "%02lld:%02lld:%02lld,%03lld", ms / 3600000, ms / 60000 % 60, ms / 1000 % 60,
            ms % 1000);
}

/* video.srt: a DJI bracket-style flight log (like the Air 2S / Avata ones)
 * of the camera hovering at its pose, one block per frame. Values at the
 * precision of pose.ini so that a replay from either gives the same pose. */
static double wrap180(double a)
{
    double g = fmod(a, 360.0); /* DJI writes gimbal yaw in -180..180 */
    if (g > 180.0)
        g -= 360.0;
    if (g <= -180.0)
        g += 360.0;
    return g;
}

/* gimbal: per frame yaw and pitch (deg) of a drifting gimbal, or NULL (the
 * pose in every block). */
void write_srt(sy_buf *b, const sy_scene *s, const double *gimbal)
{
    double gy = wrap180(s->yaw_deg), gp = s->pitch_deg;
    for (int f = 0; f < s->frames && !b->failed; f++) {
        if (gimbal) {
            gy = wrap180(gimbal[2 * f]);
            gp = gimbal[2 * f + 1];
        }
        long long t0 = srt_ms(f, s), t1 = srt_ms(f + 1, s);
        bprintf(b, "%d\n", f + 1);
        srt_stamp(b, t0);
        bprintf(b, " --> ");
        srt_stamp(b, t1);
        bprintf(b, "\n<font size=\"28\">FrameCnt: %d, DiffTime: %lldms\n", f + 1, t1 - t0);
        bprintf(b,
                "[latitude: %.8f] [longitude: %.8f] [rel_alt: %.4f abs_alt: %.4f] "
                "[gb_yaw: %.6f gb_pitch: %.6f gb_roll: %.6f]</font>\n\n",
                s->lat_deg, s->lon_deg, s->cam_h, s->cam_h + 10.0, gy, gp, s->roll_deg);
    }
}

int write_text(const char *dir, const char *name, const sy_buf *b)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (b->failed) {
        fprintf(stderr, "%s: %s: out of memory while formatting\n", sy_prog, path);
        return 1;
    }
    int rc = rw_file_write_atomic(path, b->d, b->len);
    if (rc) {
        fprintf(stderr, "%s: %s: cannot write: %s\n", sy_prog, path, rw_strerror(rc));
        return 1;
    }
    return 0;
}
