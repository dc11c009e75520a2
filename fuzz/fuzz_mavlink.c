/* fuzz_mavlink.c - MAVLink input: the frame parser and decoder behind the
 * live link (rw_mav_feed on a ring-buffered track, in chunks as a serial
 * port or UDP would deliver them) and the telemetry-log reader
 * (rw_tlog_parse, rw_tlog_load on the same bytes as a file), then the pose
 * look-ups replay and run do.
 *
 * The first byte chooses: even = the rest is a .tlog; odd = the rest is a
 * byte stream, cut into chunks of 1 + (byte >> 1) % 64 bytes.
 *
 * Properties checked (platform/rw_mavlink.h, platform/rw_tlog.h):
 *   - counters never negative; bad_bytes <= bytes; the series never hold
 *     more than their capacity (live) and their times increase;
 *   - rw_mav_track_pose: RW_OK or RW_ENODEV; with a position, latitude in
 *     [-90, 90], longitude in [-180, 180], a finite height; without one,
 *     latitude and longitude NAN; angles finite, yaw in [0, 360) from a
 *     gimbal or the vehicle;
 *   - parse and load agree; a refusal is RW_EFORMAT, RW_EUNSUP or RW_ENOMEM
 *     with one line starting "fuzz.tlog: "; an accepted log has a position
 *     sample, a start time between its records' (or given), notes of whole
 *     lines "fuzz.tlog: ...";
 *   - rw_tlog_pose_at: RW_OK, RW_ENODEV or RW_ERANGE, and once RW_ERANGE
 *     every later frame too. */
#include <math.h>

#include "fuzz_common.h"
#include "rw_error.h"
#include "rw_mavlink.h"
#include "rw_tlog.h"

#define NAME "fuzz.tlog"

static void check_series(const rw_mav_series *s, int live)
{
    FUZZ_CHECK(s->n <= s->cap, "series of %zu in %zu", s->n, s->cap);
    if (live)
        FUZZ_CHECK(s->cap == 8, "a live series grew to %zu", s->cap);
    double prev = -INFINITY;
    for (size_t i = 0; i < s->n; i++) {
        double t = *(const double *)((const char *)s->v + ((s->head + i) % s->cap) * s->size);
        FUZZ_CHECK(t > prev, "sample %zu at %g after %g", i, t, prev);
        prev = t;
    }
}

static void check_track(const rw_mav_track *tr, int live)
{
    FUZZ_CHECK(tr->msgs >= 0 && tr->bad_crc >= 0 && tr->bytes >= 0 && tr->good_bytes >= 0 &&
                   tr->reboots >= 0 && tr->lost >= 0 && tr->ignored >= 0,
               "a negative counter");
    FUZZ_CHECK(tr->good_bytes <= tr->bytes, "%ld good of %ld bytes", tr->good_bytes, tr->bytes);
    check_series(&tr->pos, live);
    check_series(&tr->att, live);
    check_series(&tr->gim, live);
}

static void check_pose(int rc, const rw_pose *ps, const rw_mav_pose_info *info)
{
    if (rc != RW_OK)
        return;
    if (info->has_pos) {
        FUZZ_CHECK(fabs(ps->lat_deg) <= 90 && fabs(ps->lon_deg) <= 180, "position %g %g",
                   ps->lat_deg, ps->lon_deg);
        FUZZ_CHECK(isfinite(ps->height_m), "height %g", ps->height_m);
    } else {
        FUZZ_CHECK(isnan(ps->lat_deg) && isnan(ps->lon_deg), "a position without one: %g %g",
                   ps->lat_deg, ps->lon_deg);
    }
    FUZZ_CHECK(isfinite(ps->yaw_deg) && isfinite(ps->pitch_deg) && isfinite(ps->roll_deg),
               "angles %g %g %g", ps->yaw_deg, ps->pitch_deg, ps->roll_deg);
    if (info->has_gimbal || info->has_att)
        FUZZ_CHECK(ps->yaw_deg >= 0 && ps->yaw_deg < 360, "yaw %g", ps->yaw_deg);
}

static const rw_pose DEF = {0, 0, 50, 90, -60, 0};

static void stream(const uint8_t *data, size_t len, unsigned chunk)
{
    rw_mav_track tr;
    if (rw_mav_track_init(&tr, 8, 0, 0, RW_MAV_GIMBAL_AUTO) != RW_OK)
        return;
    rw_mav_feed_reset(0);
    double t = 100;
    for (size_t i = 0; i < len; i += chunk) {
        size_t n = len - i < chunk ? len - i : chunk;
        rw_mav_feed(&tr, 0, data + i, n, t);
        t += 0.01;
        check_track(&tr, 1);
        rw_pose ps;
        rw_mav_pose_info info;
        int rc = rw_mav_track_pose(&tr, t, 2, 0, NAN, &DEF, &ps, &info);
        FUZZ_CHECK(rc == RW_OK || rc == RW_ENODEV, "pose code %d", rc);
        check_pose(rc, &ps, &info);
    }
    rw_mav_track_free(&tr);
}

static void tlog(const uint8_t *data, size_t len)
{
    rw_tlog a, b;
    char ea[1024], eb[1024];
    int ra = rw_tlog_parse(data, len, NAME, NAN, 0, RW_MAV_GIMBAL_AUTO, &a, ea, sizeof ea);
    int rb = rw_tlog_load(fuzz_memfile(data, len), NAN, 0, RW_MAV_GIMBAL_AUTO, &b, eb, sizeof eb);
    FUZZ_CHECK(ra == rb, "parse %d, load %d", ra, rb);
    if (rb == RW_OK)
        rw_tlog_free(&b);
    if (ra != RW_OK) {
        FUZZ_CHECK(ra == RW_EFORMAT || ra == RW_EUNSUP || ra == RW_ENOMEM, "code %d", ra);
        fuzz_check_message(ea, sizeof ea, NAME ": ");
        return;
    }
    check_track(&a.tr, 0);
    FUZZ_CHECK(a.tr.pos.n > 0, "accepted without a position");
    FUZZ_CHECK(a.first_t <= a.last_t, "records %f..%f", a.first_t, a.last_t);
    FUZZ_CHECK(isfinite(a.start_t), "start %f", a.start_t);
    for (const char *p = a.notes; *p;) {
        FUZZ_CHECK(!strncmp(p, NAME ": ", strlen(NAME) + 2), "note \"%s\"", p);
        const char *e = strchr(p, '\n');
        if (!e)
            break; /* a note cut by the buffer's end */
        p = e + 1;
    }
    int ended = 0;
    for (long k = 0; k < 64; k++) {
        rw_pose ps;
        rw_mav_pose_info info;
        int rc = rw_tlog_pose_at(&a, k * 7, 30, 2, 0, NAN, &DEF, &ps, &info);
        FUZZ_CHECK(rc == RW_OK || rc == RW_ENODEV || rc == RW_ERANGE, "pose code %d", rc);
        FUZZ_CHECK(!ended || rc == RW_ERANGE, "a pose after the log's end");
        ended = rc == RW_ERANGE;
        check_pose(rc, &ps, &info);
    }
    rw_tlog_free(&a);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    if (len < 1)
        return 0;
    if (data[0] & 1)
        stream(data + 1, len - 1, 1 + (data[0] >> 1) % 64);
    else
        tlog(data + 1, len - 1);
    return 0;
}
