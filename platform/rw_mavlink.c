/* rw_mavlink.c - MAVLink 2 on the companion computer: the pose track, the
 * decoder and the link (rw_mavlink.h, docs/mavlink.md). The frames are
 * parsed and packed by the `common` dialect's headers, which the build
 * generates with pymavlink's mavgen (build/mavlink). */
/* cfmakeraw, CRTSCTS, the higher baud constants */
#define _DEFAULT_SOURCE
#include "rw_mavlink.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <common/mavlink.h>

#include "rw_error.h"

/* ---- link specification ---- */

static speed_t baud_const(int baud)
{
    switch (baud) {
    case 9600:
        return B9600;
    case 19200:
        return B19200;
    case 38400:
        return B38400;
    case 57600:
        return B57600;
    case 115200:
        return B115200;
    case 230400:
        return B230400;
    case 460800:
        return B460800;
    case 500000:
        return B500000;
    case 921600:
        return B921600;
    case 1000000:
        return B1000000;
    case 1500000:
        return B1500000;
    case 2000000:
        return B2000000;
    default:
        return 0;
    }
}

/* "HOST:PORT" (the last ':' splits, so "[::1]:14550" works without the brackets' help). */
static int host_port(const char *s, const char *what, rw_mav_spec *o, char *err, size_t errlen)
{
    const char *c = strrchr(s, ':');
    if (!c || c == s) {
        rw_errf(err, errlen, "%s: expected %s:HOST:PORT", s, what);
        return RW_EINVAL;
    }
    size_t hl = (size_t)(c - s);
    if (s[0] == '[' && hl >= 2 && s[hl - 1] == ']') {
        s++;
        hl -= 2;
    }
    if (hl >= sizeof o->host) {
        rw_errf(err, errlen, "%s: host name too long", s);
        return RW_EINVAL;
    }
    memcpy(o->host, s, hl);
    o->host[hl] = 0;
    char *end;
    long port = strtol(c + 1, &end, 10);
    if (*end || c[1] == 0 || port < 1 || port > 65535) {
        rw_errf(err, errlen, "%s:%s: the port '%s' is not 1-65535", what, s, c + 1);
        return RW_EINVAL;
    }
    o->port = (int)port;
    return RW_OK;
}

int rw_mav_spec_parse(const char *s, rw_mav_spec *o, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    if (!strncmp(s, "serial:", 7)) {
        o->kind = RW_MAV_SERIAL;
        const char *p = s + 7;
        const char *c = strrchr(p, ':');
        size_t pl = c ? (size_t)(c - p) : strlen(p);
        o->baud = 57600;
        if (c) {
            char *end;
            long b = strtol(c + 1, &end, 10);
            if (*end || c[1] == 0 || !baud_const((int)b)) {
                rw_errf(err, errlen,
                        "%s: the baud '%s' is not one of 9600, 19200, 38400, 57600, 115200, "
                        "230400, 460800, 500000, 921600, 1000000, 1500000, 2000000",
                        s, c + 1);
                return RW_EINVAL;
            }
            o->baud = (int)b;
        }
        if (pl == 0 || pl >= sizeof o->path) {
            rw_errf(err, errlen, "%s: expected serial:DEVICE[:BAUD]", s);
            return RW_EINVAL;
        }
        memcpy(o->path, p, pl);
        o->path[pl] = 0;
        return RW_OK;
    }
    if (!strncmp(s, "udp:", 4)) {
        o->kind = RW_MAV_UDP;
        return host_port(s + 4, "udp", o, err, errlen);
    }
    if (!strncmp(s, "udpout:", 7)) {
        o->kind = RW_MAV_UDPOUT;
        return host_port(s + 7, "udpout", o, err, errlen);
    }
    rw_errf(err, errlen,
            "%s: a MAVLink link is serial:DEVICE[:BAUD], udp:HOST:PORT or udpout:HOST:PORT", s);
    return RW_EINVAL;
}

/* ---- series ---- */

static int series_init(rw_mav_series *s, size_t size, size_t cap, int grow)
{
    memset(s, 0, sizeof *s);
    s->v = malloc(size * cap);
    if (!s->v)
        return RW_ENOMEM;
    s->cap = cap;
    s->size = size;
    s->grow = grow;
    return RW_OK;
}

static void *series_at(const rw_mav_series *s, size_t i)
{
    return (char *)s->v + ((s->head + i) % s->cap) * s->size;
}

const void *rw_mav_series_at(const rw_mav_series *s, size_t i)
{
    return series_at(s, i);
}

static double series_t(const rw_mav_series *s, size_t i)
{
    return *(const double *)series_at(s, i); /* every sample starts with its time */
}

/* Append (samples out of time order are dropped: a duplicate or a late packet). */
static void series_add(rw_mav_series *s, const void *x)
{
    if (s->n && *(const double *)x <= series_t(s, s->n - 1))
        return;
    if (s->n == s->cap) {
        if (s->grow) {
            void *nv = realloc(s->v, s->size * s->cap * 2);
            if (!nv)
                return; /* the log is cut here; its samples so far stay */
            s->v = nv;
            s->cap *= 2;
        } else {
            s->head = (s->head + 1) % s->cap;
            s->n--;
        }
    }
    memcpy(series_at(s, s->n), x, s->size);
    s->n++;
}

/* The index of the last sample at or before t, or -1 (t before the first). */
static long series_find(const rw_mav_series *s, double t)
{
    long lo = 0, hi = (long)s->n - 1, best = -1;
    while (lo <= hi) {
        long mid = (lo + hi) / 2;
        if (series_t(s, (size_t)mid) <= t) {
            best = mid;
            lo = mid + 1;
        } else {
            hi = mid - 1;
        }
    }
    return best;
}

/* The two samples around t and the weight of the second: a and b equal at the
 * ends. 0 without samples. */
static int series_bracket(const rw_mav_series *s, double t, const void **a, const void **b,
                          double *w)
{
    if (!s->n)
        return 0;
    long i = series_find(s, t);
    if (i < 0) {
        *a = *b = series_at(s, 0);
        *w = 0;
    } else if ((size_t)i == s->n - 1) {
        *a = *b = series_at(s, s->n - 1);
        *w = 0;
    } else {
        *a = series_at(s, (size_t)i);
        *b = series_at(s, (size_t)i + 1);
        double ta = series_t(s, (size_t)i), tb = series_t(s, (size_t)i + 1);
        *w = (t - ta) / (tb - ta);
    }
    return 1;
}

static double lerp_angle(double a, double b, double w)
{
    return a + w * remainder(b - a, 360.0);
}

static double wrap360(double a)
{
    a = fmod(a, 360.0);
    return a < 0 ? a + 360.0 : a;
}

/* ---- the track ---- */

/* The clock starts again (at the start, and when the vehicle reboots); the
 * samples, in the local clock, stay. */
static void clock_reset(rw_mav_track *tr)
{
    tr->have_offset = tr->offset_timesync = 0;
    tr->offset_s = 0;
    tr->min_arrival_s = INFINITY;
    for (int i = 0; i < RW_MAV_RTT_N; i++)
        tr->rtt[i] = INFINITY;
    tr->rtt_i = 0;
    tr->best_rtt_s = INFINITY;
    tr->last_boot_s = -1;
    tr->unix_minus_boot_s = NAN;
    memset(tr->ack, 0, sizeof tr->ack);
}

int rw_mav_track_init(rw_mav_track *tr, size_t cap, int grow, int want_sysid, int gimbal_mode)
{
    memset(tr, 0, sizeof *tr);
    if (series_init(&tr->pos, sizeof(rw_mav_pos), cap, grow) != RW_OK ||
        series_init(&tr->att, sizeof(rw_mav_att), cap, grow) != RW_OK ||
        series_init(&tr->gim, sizeof(rw_mav_gim), cap, grow) != RW_OK) {
        rw_mav_track_free(tr);
        return RW_ENOMEM;
    }
    tr->want_sysid = want_sysid;
    tr->gimbal_mode = gimbal_mode;
    clock_reset(tr);
    tr->captured_t = tr->trigger_t = NAN;
    tr->last_heartbeat_t = NAN;
    tr->last_seq = -1;
    return RW_OK;
}

void rw_mav_track_free(rw_mav_track *tr)
{
    free(tr->pos.v);
    free(tr->att.v);
    free(tr->gim.v);
    tr->pos.v = tr->att.v = tr->gim.v = NULL;
    tr->pos.n = tr->att.n = tr->gim.n = 0;
}


int rw_mav_track_pose(const rw_mav_track *tr, double t, double stale_s, double takeoff_height_m,
                      double water_level_m, const rw_pose *def, rw_pose *out,
                      rw_mav_pose_info *info)
{
    memset(info, 0, sizeof *info);
    info->pos_age_s = NAN;
    *out = *def;
    if (!tr->pos.n && !tr->att.n && !tr->gim.n)
        return RW_ENODEV;
    double tb = t; /* the samples are in the local clock */
    const void *a, *b;
    double w;
    out->lat_deg = out->lon_deg = NAN;
    if (series_bracket(&tr->pos, tb, &a, &b, &w)) {
        const rw_mav_pos *pa = a, *pb = b;
        /* the samples either side: a gap longer than stale_s is not
         * interpolated; the nearer one is used when it is within stale_s */
        double age_a = tb - pa->t, age_b = pb->t - tb;
        info->pos_age_s = age_a;
        if (pa != pb && pb->t - pa->t > stale_s) {
            if (age_a <= age_b)
                pb = pa, w = 0;
            else
                pa = pb, w = 0, age_a = age_b;
        }
        int fresh = pa == pb ? fabs(tb - pa->t) <= stale_s : 1;
        if (fresh && !isnan(pa->lat_deg) && !isnan(pb->lat_deg)) {
            info->has_pos = 1;
            out->lat_deg = pa->lat_deg + w * (pb->lat_deg - pa->lat_deg);
            out->lon_deg = lerp_angle(pa->lon_deg, pb->lon_deg, w);
            out->lon_deg = remainder(out->lon_deg, 360.0);
            double h = isnan(water_level_m)
                           ? pa->rel_alt_m + w * (pb->rel_alt_m - pa->rel_alt_m) + takeoff_height_m
                           : pa->msl_m + w * (pb->msl_m - pa->msl_m) - water_level_m;
            out->height_m = h;
        }
    }
    double vyaw = NAN, vpitch = 0, vroll = 0;
    if (series_bracket(&tr->att, tb, &a, &b, &w)) {
        const rw_mav_att *aa = a, *ab = b;
        vyaw = lerp_angle(aa->yaw_deg, ab->yaw_deg, w);
        vpitch = aa->pitch_deg + w * (ab->pitch_deg - aa->pitch_deg);
        vroll = aa->roll_deg + w * (ab->roll_deg - aa->roll_deg);
        info->has_att = 1;
    }
    if (tr->gimbal_mode != RW_MAV_GIMBAL_NONE && series_bracket(&tr->gim, tb, &a, &b, &w)) {
        const rw_mav_gim *ga = a, *gb = b;
        double yaw = lerp_angle(ga->yaw_deg, gb->yaw_deg, w);
        int ok = 1;
        if (ga->yaw_vehicle) {
            if (isnan(vyaw))
                ok = 0; /* a vehicle-frame yaw without the vehicle's: not usable yet */
            else
                yaw += vyaw;
        }
        if (ok) {
            out->yaw_deg = wrap360(yaw);
            out->pitch_deg = ga->pitch_deg + w * (gb->pitch_deg - ga->pitch_deg);
            out->roll_deg = ga->roll_deg + w * (gb->roll_deg - ga->roll_deg);
            info->has_gimbal = 1;
            info->setpoint = tr->gimbal_mode == RW_MAV_GIMBAL_SETPOINT ||
                             (tr->gimbal_mode == RW_MAV_GIMBAL_AUTO && ga->setpoint);
            return RW_OK;
        }
    }
    if (info->has_att) { /* the camera fixed to the vehicle: the defaults are its mount */
        out->yaw_deg = wrap360(vyaw + (isnan(def->yaw_deg) ? 0 : def->yaw_deg));
        out->pitch_deg = (isnan(def->pitch_deg) ? 0 : def->pitch_deg) + vpitch;
        if (out->pitch_deg < -90)
            out->pitch_deg = -90;
        out->roll_deg = vroll;
    }
    return RW_OK;
}

/* ---- the decoder ---- */

static double rad2deg(double r)
{
    return r * 57.29577951308232;
}

/* Euler angles (ZYX: yaw, pitch, roll, degrees) of a unit quaternion w, x, y,
 * z in the NED / FRD convention. Within 0.05 degree of straight up or down
 * the roll is folded into the yaw (gimbal lock). 0 for a quaternion that is
 * not a rotation (NaN, zero). */
static int quat_euler(const float q[4], double *yaw, double *pitch, double *roll)
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double n = w * w + x * x + y * y + z * z;
    if (!(n > 0.5 && n < 1.5))
        return 0;
    double s = 1 / sqrt(n);
    w *= s, x *= s, y *= s, z *= s;
    double r00 = 1 - 2 * (y * y + z * z), r01 = 2 * (x * y - w * z);
    double r10 = 2 * (x * y + w * z), r11 = 1 - 2 * (x * x + z * z);
    double r20 = 2 * (x * z - w * y), r21 = 2 * (y * z + w * x), r22 = 1 - 2 * (x * x + y * y);
    if (r20 > 1)
        r20 = 1;
    if (r20 < -1)
        r20 = -1;
    *pitch = rad2deg(-asin(r20));
    if (fabs(r20) > 0.9999996) { /* |pitch| > 89.95 degrees */
        *roll = 0;
        *yaw = rad2deg(atan2(-r01, r11));
    } else {
        *roll = rad2deg(atan2(r21, r22));
        *yaw = rad2deg(atan2(r10, r00));
    }
    return 1;
}

static int is_gimbal_comp(int c)
{
    return c == MAV_COMP_ID_GIMBAL || (c >= MAV_COMP_ID_GIMBAL2 && c <= MAV_COMP_ID_GIMBAL6);
}

/* The local time of a sample that arrived at t. The autopilot's own
 * messages carry its boot clock: they drive the reboot check and the
 * arrival offset, and are placed at time_boot_ms + offset. Other components
 * (a gimbal, a camera) run clocks of their own: their samples are placed at
 * their arrival (within the link's jitter of the same clock). */
static double sample_time(rw_mav_track *tr, const mavlink_message_t *m, uint32_t ms, double t)
{
    if (m->compid != tr->autopilot_comp)
        return t;
    double bt = ms / 1000.0;
    if (tr->last_boot_s >= 0 && bt < tr->last_boot_s - 2.0) {
        tr->reboots++;
        clock_reset(tr);
    }
    if (bt > tr->last_boot_s)
        tr->last_boot_s = bt;
    double d = t - bt;
    if (d < tr->min_arrival_s)
        tr->min_arrival_s = d;
    if (!tr->offset_timesync) {
        tr->offset_s = tr->min_arrival_s;
        tr->have_offset = 1;
    }
    return bt + tr->offset_s;
}

static void on_message(rw_mav_track *tr, const mavlink_message_t *m, double t)
{
    if (m->msgid == MAVLINK_MSG_ID_HEARTBEAT) {
        mavlink_heartbeat_t h;
        mavlink_msg_heartbeat_decode(m, &h);
        if (h.autopilot == MAV_AUTOPILOT_INVALID || h.type == MAV_TYPE_GCS ||
            m->compid != MAV_COMP_ID_AUTOPILOT1)
            return; /* a ground station, a gimbal, a camera, a companion: not the vehicle */
        if (!tr->sysid && (!tr->want_sysid || tr->want_sysid == m->sysid)) {
            tr->sysid = m->sysid;
            tr->autopilot_comp = m->compid;
        }
        if (m->sysid == tr->sysid && m->compid == tr->autopilot_comp)
            tr->last_heartbeat_t = t;
        return;
    }
    if (!tr->sysid || m->sysid != tr->sysid) {
        tr->ignored++;
        return;
    }
    switch (m->msgid) {
    case MAVLINK_MSG_ID_GLOBAL_POSITION_INT: {
        mavlink_global_position_int_t g;
        if (m->compid != tr->autopilot_comp)
            break; /* only the autopilot's estimate */
        mavlink_msg_global_position_int_decode(m, &g);
        rw_mav_pos p = {.t = sample_time(tr, m, g.time_boot_ms, t),
                        .lat_deg = g.lat / 1e7,
                        .lon_deg = g.lon / 1e7,
                        .rel_alt_m = g.relative_alt / 1000.0,
                        .msl_m = g.alt / 1000.0};
        if ((g.lat == 0 && g.lon == 0) || fabs(p.lat_deg) > 90 || fabs(p.lon_deg) > 180)
            p.lat_deg = p.lon_deg = NAN; /* no fix */
        series_add(&tr->pos, &p);
        tr->n_pos++;
        break;
    }
    case MAVLINK_MSG_ID_ATTITUDE: {
        mavlink_attitude_t a;
        mavlink_msg_attitude_decode(m, &a);
        if (m->compid != tr->autopilot_comp || !isfinite(a.yaw) || !isfinite(a.pitch) ||
            !isfinite(a.roll))
            break;
        rw_mav_att s = {.t = sample_time(tr, m, a.time_boot_ms, t),
                        .yaw_deg = rad2deg(a.yaw),
                        .pitch_deg = rad2deg(a.pitch),
                        .roll_deg = rad2deg(a.roll)};
        series_add(&tr->att, &s);
        tr->n_att++;
        break;
    }
    case MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: {
        mavlink_gimbal_device_attitude_status_t g;
        mavlink_msg_gimbal_device_attitude_status_decode(m, &g);
        rw_mav_gim s = {0};
        if (!quat_euler(g.q, &s.yaw_deg, &s.pitch_deg, &s.roll_deg))
            break;
        s.t = sample_time(tr, m, g.time_boot_ms, t);
        int earth = (g.flags & GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME) ||
                    (!(g.flags & GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME) &&
                     (g.flags & GIMBAL_DEVICE_FLAGS_YAW_LOCK));
        /* the vehicle's yaw as the gimbal saw it; 0 is also what a sender
         * without the extension fields gives: then ATTITUDE's */
        if (!earth && (g.flags & GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME) &&
            isfinite(g.delta_yaw) && g.delta_yaw != 0)
            s.yaw_deg += rad2deg(g.delta_yaw);
        else
            s.yaw_vehicle = !earth;
        /* a gimbal component measures; the autopilot reporting for a gimbal it
         * drives (servos) may only know what it asked for */
        s.setpoint = !is_gimbal_comp(m->compid);
        if (tr->gimbal_msg && strcmp(tr->gimbal_msg, "GIMBAL_DEVICE_ATTITUDE_STATUS"))
            tr->gim.n = tr->gim.head = 0; /* the better message wins */
        tr->gimbal_msg = "GIMBAL_DEVICE_ATTITUDE_STATUS";
        tr->gimbal_comp = m->compid;
        series_add(&tr->gim, &s);
        tr->n_gim++;
        break;
    }
    case MAVLINK_MSG_ID_MOUNT_ORIENTATION: {
        if (tr->gimbal_msg && !strcmp(tr->gimbal_msg, "GIMBAL_DEVICE_ATTITUDE_STATUS"))
            break;
        mavlink_mount_orientation_t o;
        mavlink_msg_mount_orientation_decode(m, &o);
        if (!isfinite(o.pitch) || !isfinite(o.roll) || !isfinite(o.yaw))
            break;
        rw_mav_gim s = {.t = sample_time(tr, m, o.time_boot_ms, t),
                        .pitch_deg = o.pitch,
                        .roll_deg = o.roll,
                        .setpoint = 1};
        if (isfinite(o.yaw_absolute) && o.yaw_absolute != 0)
            s.yaw_deg = o.yaw_absolute;
        else {
            s.yaw_deg = o.yaw;
            s.yaw_vehicle = 1;
        }
        tr->gimbal_msg = "MOUNT_ORIENTATION";
        tr->gimbal_comp = m->compid;
        series_add(&tr->gim, &s);
        tr->n_gim++;
        break;
    }
    case MAVLINK_MSG_ID_SYSTEM_TIME: {
        mavlink_system_time_t s;
        mavlink_msg_system_time_decode(m, &s);
        if (m->compid != tr->autopilot_comp)
            break;
        sample_time(tr, m, s.time_boot_ms, t);
        if (s.time_unix_usec > 0)
            tr->unix_minus_boot_s = s.time_unix_usec / 1e6 - s.time_boot_ms / 1000.0;
        break;
    }
    case MAVLINK_MSG_ID_TIMESYNC: {
        mavlink_timesync_t s;
        mavlink_msg_timesync_decode(m, &s);
        if (s.tc1 == 0) { /* a request of the autopilot's: answered by the link */
            tr->timesync_req = s.ts1;
            tr->timesync_req_pending = 1;
            break;
        }
        /* an answer to ours: ts1 is our send time (ns of the local clock);
         * only the autopilot's (a ground station answers too, on its own clock) */
        if (m->compid != tr->autopilot_comp)
            break;
        /* an answer to ours: ts1 is our send time (ns of the local clock) */
        double sent = s.ts1 / 1e9, rtt = t - sent;
        if (rtt < 0 || rtt > 5 || !tr->timesync_ours)
            break;
        tr->n_timesync++;
        /* the last RW_MAV_RTT_N exchanges: the one of least round trip sets
         * the offset (older ones are forgotten: clocks drift) */
        int k = tr->rtt_i;
        tr->rtt[k] = rtt;
        tr->rtt_off[k] = (sent + t) / 2 - s.tc1 / 1e9;
        tr->rtt_i = (k + 1) % RW_MAV_RTT_N;
        int best = 0;
        for (int i = 1; i < RW_MAV_RTT_N; i++)
            if (tr->rtt[i] < tr->rtt[best])
                best = i;
        tr->best_rtt_s = tr->rtt[best];
        tr->offset_s = tr->rtt_off[best];
        tr->offset_timesync = tr->have_offset = 1;
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_ACK: {
        mavlink_command_ack_t a;
        mavlink_msg_command_ack_decode(m, &a);
        if (a.command == MAV_CMD_SET_MESSAGE_INTERVAL && tr->ack_pending >= 0 &&
            tr->ack_pending < 4 && m->compid == tr->autopilot_comp) {
            tr->ack[tr->ack_pending] = a.result == MAV_RESULT_ACCEPTED ? 1 : -1;
            tr->ack_pending = -1;
        }
        break;
    }
    case MAVLINK_MSG_ID_CAMERA_IMAGE_CAPTURED: {
        mavlink_camera_image_captured_t c;
        mavlink_msg_camera_image_captured_decode(m, &c);
        if (isnan(tr->captured_t))
            tr->captured_t = sample_time(tr, m, c.time_boot_ms, t);
        break;
    }
    case MAVLINK_MSG_ID_CAMERA_TRIGGER: {
        mavlink_camera_trigger_t c;
        mavlink_msg_camera_trigger_decode(m, &c);
        if (isnan(tr->trigger_t)) {
            double ts = c.time_usec / 1e6;
            if (ts > 1e9) /* UNIX time: through SYSTEM_TIME */
                ts = isnan(tr->unix_minus_boot_s) ? NAN : ts - tr->unix_minus_boot_s;
            if (m->compid != tr->autopilot_comp || !tr->have_offset)
                tr->trigger_t = t;
            else if (!isnan(ts))
                tr->trigger_t = ts + tr->offset_s;
        }
        break;
    }
    default:
        break;
    }
}

void rw_mav_feed_reset(int chan)
{
    mavlink_reset_channel_status((uint8_t)chan);
    mavlink_get_channel_status((uint8_t)chan)->parse_error = 0;
}

void rw_mav_feed(rw_mav_track *tr, int chan, const uint8_t *buf, size_t n, double t)
{
    mavlink_message_t m;
    mavlink_status_t st;
    const mavlink_status_t *cs = mavlink_get_channel_status((uint8_t)chan);
    tr->bytes += (long)n;
    for (size_t i = 0; i < n; i++) {
        int prev = cs->parse_state;
        uint8_t r = mavlink_parse_char((uint8_t)chan, buf[i], &m, &st);
        if (r == MAVLINK_FRAMING_OK) {
            tr->msgs++;
            tr->good_bytes +=
                MAVLINK_NUM_NON_PAYLOAD_BYTES + m.len +
                ((m.incompat_flags & MAVLINK_IFLAG_SIGNED) ? MAVLINK_SIGNATURE_BLOCK_LEN : 0);
            if (m.magic == MAVLINK_STX_MAVLINK1)
                tr->good_bytes -= 4; /* a 1.0 header is 4 bytes shorter */
            long reboots = tr->reboots;
            int counted = m.sysid == tr->sysid && m.compid == tr->autopilot_comp;
            on_message(tr, &m, t);
            if (counted && reboots == tr->reboots) { /* sequence gaps: packets lost */
                int gap = (m.seq - tr->last_seq - 1) & 0xff;
                if (tr->last_seq >= 0 && gap < 128) /* more: a duplicate or reordered */
                    tr->lost += gap;
                tr->last_seq = m.seq;
            } else if (counted) {
                tr->last_seq = m.seq;
            }
        } else if ((prev == MAVLINK_PARSE_STATE_GOT_CRC1 ||
                    prev == MAVLINK_PARSE_STATE_GOT_BAD_CRC1 ||
                    prev == MAVLINK_PARSE_STATE_SIGNATURE_WAIT ||
                    prev == MAVLINK_PARSE_STATE_SIGNATURE_WAIT_BAD_CRC) &&
                   (cs->parse_state == MAVLINK_PARSE_STATE_IDLE ||
                    cs->parse_state == MAVLINK_PARSE_STATE_GOT_STX)) {
            tr->bad_crc++; /* a whole frame whose CRC (or signature) did not match */
        }
    }
    tr->bad_bytes = tr->bytes - tr->good_bytes;
}

/* ---- the link ---- */

double rw_mav_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

#define TEXTQ 16

/* The streams asked for: message id and rate (the track's ack[] index). */
static const uint32_t stream_id[4] = {MAVLINK_MSG_ID_GLOBAL_POSITION_INT, MAVLINK_MSG_ID_ATTITUDE,
                                      MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS,
                                      MAVLINK_MSG_ID_SYSTEM_TIME};

struct rw_mav_link {
    rw_mav_spec spec;
    rw_mav_link_params par;
    pthread_t thread;
    pthread_mutex_t mu;
    atomic_int stop;
    atomic_int is_open; /* fd >= 0, for the other threads */
    int fd;
    struct sockaddr_storage peer;
    socklen_t peer_len;
    rw_mav_track tr;
    double next_open, next_hb, next_ts, next_req;
    int open_attempt, req_round, req_sysid, req_k, req_asked;
    long req_reboots;
    double req_sent;
    long reopens, texts_sent, texts_dropped;
    char error[512];
    /* STATUSTEXT queue, and the last sent texts for the repeat check */
    struct {
        int sev;
        char text[51];
    } q[TEXTQ];
    int qh, qn;
    double next_text;
    struct {
        char text[51];
        double t;
    } sent[TEXTQ];
    int sent_i;
};

static void set_error(rw_mav_link *l, const char *fmt, const char *a, int e)
{
    pthread_mutex_lock(&l->mu);
    rw_errf(l->error, sizeof l->error, fmt, a, e ? strerror(e) : "the device hung up");
    pthread_mutex_unlock(&l->mu);
}

static int open_serial(rw_mav_link *l)
{
    int fd = open(l->spec.path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        set_error(l, "%s: cannot open: %s", l->spec.path, errno);
        return -1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tio.c_cflag |= CLOCAL | CREAD;
        tio.c_cflag &= ~CRTSCTS;
        cfsetispeed(&tio, baud_const(l->spec.baud));
        cfsetospeed(&tio, baud_const(l->spec.baud));
        tio.c_cc[VMIN] = 0;
        tio.c_cc[VTIME] = 0;
        if (tcsetattr(fd, TCSANOW, &tio) != 0) {
            set_error(l, "%s: cannot set the line: %s", l->spec.path, errno);
            close(fd);
            return -1;
        }
    } /* not a tty (a pipe or socket in tests): used as it is */
    return fd;
}

static int resolve(const char *host, int port, int passive, struct sockaddr_storage *sa,
                   socklen_t *len, char *err, size_t errlen)
{
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = passive ? AI_PASSIVE : 0;
    char ps[16];
    snprintf(ps, sizeof ps, "%d", port);
    int rc = getaddrinfo(host[0] ? host : NULL, ps, &hints, &res);
    if (rc != 0 || !res) {
        rw_errf(err, errlen, "%s:%d: cannot resolve: %s", host, port, gai_strerror(rc));
        return RW_EINVAL;
    }
    memcpy(sa, res->ai_addr, res->ai_addrlen);
    *len = res->ai_addrlen;
    freeaddrinfo(res);
    return RW_OK;
}

static const char *kind_name(const rw_mav_spec *sp)
{
    return sp->kind == RW_MAV_UDP ? "udp" : "udpout";
}

static int open_udp(rw_mav_link *l, char *err, size_t errlen)
{
    struct sockaddr_storage sa;
    socklen_t len;
    int passive = l->spec.kind == RW_MAV_UDP;
    if (resolve(l->spec.host, l->spec.port, passive, &sa, &len, err, errlen) != RW_OK)
        return -1;
    int fd = socket(sa.ss_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        rw_errf(err, errlen, "%s:%s:%d: cannot open a socket: %s", kind_name(&l->spec),
                l->spec.host, l->spec.port, strerror(errno));
        return -1;
    }
    if (passive) {
        int one = 1;
        setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        if (bind(fd, (struct sockaddr *)&sa, len) != 0) {
            rw_errf(err, errlen, "udp:%s:%d: cannot listen: %s", l->spec.host, l->spec.port,
                    strerror(errno)); /* (only udp: listens) */
            close(fd);
            return -1;
        }
    } else {
        memcpy(&l->peer, &sa, len);
        l->peer_len = len;
    }
    return fd;
}

static void link_close(rw_mav_link *l)
{
    atomic_store(&l->is_open, 0);
    if (l->fd >= 0)
        close(l->fd);
    l->fd = -1;
}

static void link_opened(rw_mav_link *l, int fd)
{
    l->fd = fd;
    atomic_store(&l->is_open, 1);
}

/* Somewhere to send: an open device, or a UDP peer that is known. */
static int can_send(const rw_mav_link *l)
{
    return l->fd >= 0 && (l->spec.kind == RW_MAV_SERIAL || l->peer_len);
}

/* One frame out; 1 when it left whole. A serial port whose buffer is full
 * drops the frame (never half of it: a partial write is completed); a
 * serial write error closes the port for a re-open. */
static int send_msg(rw_mav_link *l, const mavlink_message_t *m)
{
    if (!can_send(l))
        return 0; /* udp: nobody has spoken yet */
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    uint16_t n = mavlink_msg_to_send_buffer(buf, m);
    if (l->spec.kind != RW_MAV_SERIAL)
        return sendto(l->fd, buf, n, 0, (struct sockaddr *)&l->peer, l->peer_len) == (ssize_t)n;
    size_t done = 0;
    for (int tries = 0; done < n && tries < 50; tries++) {
        ssize_t w = write(l->fd, buf + done, n - done);
        if (w > 0) {
            done += (size_t)w;
        } else if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            set_error(l, "%s: write failed: %s; re-opening", l->spec.path, errno);
            link_close(l);
            l->next_open = rw_mav_now() + 0.5;
            return 0;
        } else if (done == 0) {
            return 0; /* full: this frame is dropped whole */
        } else {
            struct pollfd pf = {.fd = l->fd, .events = POLLOUT};
            poll(&pf, 1, 2);
        }
    }
    return done == n;
}

/* Our system id: the vehicle's once heard, else the configured one, else 1. */
static uint8_t our_sysid(const rw_mav_link *l)
{
    return (uint8_t)(l->tr.sysid ? l->tr.sysid : l->tr.want_sysid ? l->tr.want_sysid : 1);
}

static void periodic(rw_mav_link *l, double now)
{
    mavlink_message_t m;
    uint8_t sys = our_sysid(l), comp = (uint8_t)l->par.compid;
    if (now >= l->next_hb) {
        mavlink_msg_heartbeat_pack(sys, comp, &m, MAV_TYPE_ONBOARD_CONTROLLER,
                                   MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE);
        send_msg(l, &m);
        l->next_hb = now + 1.0;
    }
    pthread_mutex_lock(&l->mu);
    int vsys = l->tr.sysid, vcomp = l->tr.autopilot_comp;
    int pending = l->tr.timesync_req_pending;
    int64_t req = l->tr.timesync_req;
    l->tr.timesync_req_pending = 0;
    if (vsys != l->req_sysid || l->tr.reboots != l->req_reboots) { /* a new vehicle or a reboot */
        l->req_sysid = vsys;
        l->req_reboots = l->tr.reboots;
        l->req_round = 0;
        l->req_k = l->req_asked = -1;
        l->next_req = now;
    }
    pthread_mutex_unlock(&l->mu);
    if (pending) {
        mavlink_msg_timesync_pack(sys, comp, &m, (int64_t)(now * 1e9), req);
        send_msg(l, &m);
    }
    if (!vsys)
        return;
    if (now >= l->next_ts) {
        pthread_mutex_lock(&l->mu);
        l->tr.timesync_ours = 1;
        long n = l->tr.n_timesync;
        pthread_mutex_unlock(&l->mu);
        mavlink_msg_timesync_pack(sys, comp, &m, 0, (int64_t)(now * 1e9));
        send_msg(l, &m);
        l->next_ts = now + (n < 10 ? 1.0 : 10.0);
    }
    /* the rates: asked when the vehicle is first heard (and after a reboot),
     * one request in flight at a time (its ACK names the command, not the
     * message), each stream not yet accepted again every 5 s, 3 rounds at most */
    pthread_mutex_lock(&l->mu);
    int answered = l->req_k >= 0 && l->tr.ack_pending < 0;
    pthread_mutex_unlock(&l->mu);
    if (l->req_k >= 0 && (answered || now - l->req_sent > 0.5)) {
        pthread_mutex_lock(&l->mu);
        l->tr.ack_pending = -1; /* a late ACK is not the next stream's */
        pthread_mutex_unlock(&l->mu);
        l->req_k++;
        if (l->req_k == 4) {
            l->req_k = -1;
            l->req_round++;
            l->next_req = now + 5.0;
        }
    } else if (l->req_k < 0 && now >= l->next_req && l->req_round < 3) {
        l->req_k = 0;
        l->req_asked = -1;
    }
    while (l->req_k >= 0 && l->req_k < 4 && l->req_k != l->req_asked) {
        pthread_mutex_lock(&l->mu);
        int done = l->tr.ack[l->req_k] > 0;
        if (!done)
            l->tr.ack_pending = l->req_k;
        pthread_mutex_unlock(&l->mu);
        if (done) {
            l->req_k++;
            if (l->req_k == 4) {
                l->req_k = -1;
                l->req_round++;
                l->next_req = now + 5.0;
            }
            continue;
        }
        int k = l->req_k;
        double hz = k == 3 ? 1.0 : l->par.rate_hz;
        mavlink_msg_command_long_pack(sys, comp, &m, (uint8_t)vsys, (uint8_t)vcomp,
                                      MAV_CMD_SET_MESSAGE_INTERVAL, 0, (float)stream_id[k],
                                      (float)(1e6 / hz), 0, 0, 0, 0, 0);
        send_msg(l, &m);
        l->req_asked = k;
        l->req_sent = now;
        break;
    }
    /* STATUSTEXT, one per text_gap_s; a text waits in the queue while there
     * is nowhere to send it (a closed port, no UDP peer yet) */
    if (now >= l->next_text && can_send(l)) {
        pthread_mutex_lock(&l->mu);
        int have = l->qn > 0;
        int sev = 0;
        char text[51];
        if (have) {
            sev = l->q[l->qh].sev;
            memcpy(text, l->q[l->qh].text, sizeof text);
        }
        pthread_mutex_unlock(&l->mu);
        if (have) {
            char field[50];
            memset(field, 0, sizeof field);
            memcpy(field, text, strnlen(text, sizeof field)); /* not NUL-terminated at 50 */
            mavlink_msg_statustext_pack(sys, comp, &m, (uint8_t)sev, field, 0, 0);
            int sent = send_msg(l, &m);
            pthread_mutex_lock(&l->mu);
            if (sent && l->qn > 0 && !strcmp(l->q[l->qh].text, text)) {
                l->qh = (l->qh + 1) % TEXTQ;
                l->qn--;
                l->texts_sent++;
            }
            pthread_mutex_unlock(&l->mu);
            l->next_text = now + (sent ? l->par.text_gap_s : 0.1);
        }
    }
}

static void *link_thread(void *arg)
{
    rw_mav_link *l = arg;
    while (!atomic_load(&l->stop)) {
        double now = rw_mav_now();
        if (l->fd < 0) {
            if (now < l->next_open) {
                poll(NULL, 0, 50);
                continue;
            }
            char e[512] = "";
            int fd = l->spec.kind == RW_MAV_SERIAL ? open_serial(l) : open_udp(l, e, sizeof e);
            if (fd < 0) {
                if (e[0]) {
                    pthread_mutex_lock(&l->mu);
                    snprintf(l->error, sizeof l->error, "%s", e);
                    pthread_mutex_unlock(&l->mu);
                }
                double wait = 0.5 * pow(2, l->open_attempt < 10 ? l->open_attempt : 10);
                if (wait > l->par.retry_max_s)
                    wait = l->par.retry_max_s;
                l->open_attempt++;
                l->next_open = now + wait;
                continue;
            }
            link_opened(l, fd);
            l->open_attempt = 0;
            pthread_mutex_lock(&l->mu);
            l->reopens++;
            l->error[0] = 0;
            pthread_mutex_unlock(&l->mu);
        }
        struct pollfd pf = {.fd = l->fd, .events = POLLIN};
        int pr = poll(&pf, 1, 20);
        if (pr > 0 && (pf.revents & (POLLIN | POLLHUP | POLLERR))) {
            uint8_t buf[2048];
            struct sockaddr_storage from;
            socklen_t fl = sizeof from;
            ssize_t r = l->spec.kind == RW_MAV_SERIAL
                            ? read(l->fd, buf, sizeof buf)
                            : recvfrom(l->fd, buf, sizeof buf, 0, (struct sockaddr *)&from, &fl);
            if (r > 0) {
                if (l->spec.kind == RW_MAV_UDP) { /* replies go to whoever sent last */
                    memcpy(&l->peer, &from, fl);
                    l->peer_len = fl;
                }
                pthread_mutex_lock(&l->mu);
                rw_mav_feed(&l->tr, 0, buf, (size_t)r, rw_mav_now());
                pthread_mutex_unlock(&l->mu);
            } else if (l->spec.kind == RW_MAV_SERIAL &&
                       (r == 0 || (errno != EAGAIN && errno != EINTR))) {
                /* an unplugged adapter: EIO, or end of file on a hung-up tty */
                if (r == 0)
                    set_error(l, "%s: %s; re-opening", l->spec.path, 0);
                else
                    set_error(l, "%s: read failed: %s; re-opening", l->spec.path, errno);
                link_close(l);
                l->next_open = now + 0.5;
                continue;
            }
        }
        periodic(l, rw_mav_now());
    }
    return NULL;
}

int rw_mav_link_start(rw_mav_link **out, const rw_mav_spec *spec, const rw_mav_link_params *par,
                      int want_sysid, int gimbal_mode, char *err, size_t errlen)
{
    *out = NULL;
    rw_mav_link *l = calloc(1, sizeof *l);
    if (!l)
        return RW_ENOMEM;
    l->spec = *spec;
    l->par = *par;
    l->fd = -1;
    l->req_sysid = -1;
    l->req_k = l->req_asked = -1;
    if (rw_mav_track_init(&l->tr, 512, 0, want_sysid, gimbal_mode) != RW_OK) {
        free(l);
        return RW_ENOMEM;
    }
    l->tr.ack_pending = -1;
    if (spec->kind != RW_MAV_SERIAL) { /* a socket that cannot be bound is a configuration error */
        int fd = open_udp(l, err, errlen);
        if (fd < 0) {
            rw_mav_track_free(&l->tr);
            free(l);
            return RW_EIO;
        }
        link_opened(l, fd);
        l->reopens = 1;
    }
    pthread_mutex_init(&l->mu, NULL);
    if (pthread_create(&l->thread, NULL, link_thread, l) != 0) {
        link_close(l);
        pthread_mutex_destroy(&l->mu);
        rw_mav_track_free(&l->tr);
        free(l);
        rw_errf(err, errlen, "cannot start the MAVLink thread");
        return RW_ENOMEM;
    }
    *out = l;
    return RW_OK;
}

void rw_mav_link_stop(rw_mav_link *l)
{
    if (!l)
        return;
    atomic_store(&l->stop, 1);
    pthread_join(l->thread, NULL);
    link_close(l);
    pthread_mutex_destroy(&l->mu);
    rw_mav_track_free(&l->tr);
    free(l);
}

int rw_mav_link_pose(rw_mav_link *l, double t, double stale_s, double takeoff_height_m,
                     double water_level_m, const rw_pose *defaults, rw_pose *out,
                     rw_mav_pose_info *info)
{
    pthread_mutex_lock(&l->mu);
    int rc =
        rw_mav_track_pose(&l->tr, t, stale_s, takeoff_height_m, water_level_m, defaults, out, info);
    pthread_mutex_unlock(&l->mu);
    return rc;
}

int rw_mav_link_text(rw_mav_link *l, int severity, const char *text)
{
    double now = rw_mav_now();
    char t[51] = "";
    snprintf(t, sizeof t, "%s", text);
    pthread_mutex_lock(&l->mu);
    for (int i = 0; i < TEXTQ; i++)
        if (l->sent[i].text[0] && !strcmp(l->sent[i].text, t) &&
            now - l->sent[i].t < l->par.repeat_s) {
            l->texts_dropped++;
            pthread_mutex_unlock(&l->mu);
            return 0;
        }
    snprintf(l->sent[l->sent_i].text, sizeof l->sent[0].text, "%s", t);
    l->sent[l->sent_i].t = now;
    l->sent_i = (l->sent_i + 1) % TEXTQ;
    if (l->qn == TEXTQ) { /* full: the oldest goes */
        l->qh = (l->qh + 1) % TEXTQ;
        l->qn--;
        l->texts_dropped++;
    }
    int k = (l->qh + l->qn) % TEXTQ;
    l->q[k].sev = severity;
    memcpy(l->q[k].text, t, sizeof t);
    l->qn++;
    pthread_mutex_unlock(&l->mu);
    return 1;
}

void rw_mav_link_status_get(rw_mav_link *l, rw_mav_link_status *s)
{
    memset(s, 0, sizeof *s);
    double now = rw_mav_now();
    pthread_mutex_lock(&l->mu);
    const rw_mav_track *tr = &l->tr;
    s->open = atomic_load(&l->is_open);
    s->connected = !isnan(tr->last_heartbeat_t) && now - tr->last_heartbeat_t < 3.0;
    s->sysid = tr->sysid;
    s->msgs = tr->msgs;
    s->bad_crc = tr->bad_crc;
    s->bad_bytes = tr->bad_bytes;
    s->reboots = tr->reboots;
    s->lost = tr->lost;
    s->reopens = l->reopens;
    s->texts_sent = l->texts_sent;
    s->texts_dropped = l->texts_dropped;
    s->texts_queued = l->qn;
    s->pos_age_s = NAN;
    if (tr->pos.n)
        s->pos_age_s = now - series_t(&tr->pos, tr->pos.n - 1);
    s->clock = !tr->have_offset ? "none" : tr->offset_timesync ? "timesync" : "arrival";
    s->offset_s = tr->offset_s;
    s->rtt_s = isfinite(tr->best_rtt_s) ? tr->best_rtt_s : NAN;
    s->gimbal = tr->gimbal_msg ? tr->gimbal_msg : "none";
    s->gimbal_setpoint = tr->gimbal_mode == RW_MAV_GIMBAL_SETPOINT ||
                         (tr->gimbal_mode == RW_MAV_GIMBAL_AUTO && tr->gim.n &&
                          ((const rw_mav_gim *)series_at(&tr->gim, tr->gim.n - 1))->setpoint);
    snprintf(s->error, sizeof s->error, "%s", l->error);
    pthread_mutex_unlock(&l->mu);
}

void rw_mav_link_params_from_config(const rw_config *cfg, rw_mav_link_params *par)
{
    par->compid = cfg->mav_compid;
    par->rate_hz = cfg->mav_rate_hz;
    par->text_gap_s = cfg->mav_text_gap_s;
    par->repeat_s = cfg->mav_repeat_s;
    par->retry_max_s = cfg->live_reconnect_max_s;
}
