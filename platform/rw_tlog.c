/* rw_tlog.c - telemetry logs: records, the decoder, the video's start
 * (rw_tlog.h). */
#include "rw_tlog.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_file.h"

/* Record times before 2001 or after 2100 are not times of a telemetry log. */
#define T_MIN_US 978307200000000ull
#define T_MAX_US 4102444800000000ull

static unsigned long long be64(const unsigned char *p)
{
    unsigned long long v = 0;
    for (int i = 0; i < 8; i++)
        v = v << 8 | p[i];
    return v;
}

/* The length of the record at p (timestamp and packet), 0 when p is not a
 * record that fits in the n bytes left. */
static size_t record_len(const unsigned char *p, size_t n)
{
    if (n < 9)
        return 0;
    unsigned long long us = be64(p);
    if (us < T_MIN_US || us > T_MAX_US)
        return 0;
    size_t pk;
    if (p[8] == 0xFD) {
        if (n < 8 + 3)
            return 0;
        pk = 12 + (size_t)p[9] + ((p[10] & 0x01) ? 13 : 0);
    } else if (p[8] == 0xFE) {
        if (n < 8 + 2)
            return 0;
        pk = 8 + (size_t)p[9];
    } else {
        return 0;
    }
    return 8 + pk <= n ? 8 + pk : 0;
}

int rw_tlog_parse(const unsigned char *buf, size_t len, const char *name, double offset_s,
                  int want_sysid, int gimbal_mode, rw_tlog *t, char *err, size_t errlen)
{
    memset(t, 0, sizeof *t);
    if (len == 0) {
        rw_errf(err, errlen, "%s: empty file, not a telemetry log", name);
        return RW_EFORMAT;
    }
    if (!record_len(buf, len)) {
        rw_errf(err, errlen,
                "%s: not a telemetry log (a .tlog starts with an 8-byte time and a MAVLink "
                "packet)",
                name);
        return RW_EFORMAT;
    }
    if (rw_mav_track_init(&t->tr, 1024, 1, want_sysid, gimbal_mode) != RW_OK) {
        rw_errf(err, errlen, "%s: out of memory", name);
        return RW_ENOMEM;
    }
    rw_mav_feed_reset(1);
    t->first_t = NAN;
    size_t i = 0, cut = 0;
    while (i < len) {
        size_t r = record_len(buf + i, len - i);
        if (!r) {
            /* damage: to the next place a record starts (or the end) */
            size_t j = i + 1;
            while (j < len && !record_len(buf + j, len - j))
                j++;
            if (j == len && len - i < 8 + 280)
                cut = len - i; /* most likely a record cut at the end */
            t->skipped_bytes += (long)(j - i);
            i = j;
            continue;
        }
        double tt = be64(buf + i) / 1e6;
        if (isnan(t->first_t))
            t->first_t = tt;
        t->last_t = tt > t->last_t ? tt : t->last_t;
        rw_mav_feed_reset(1); /* a record is one packet: nothing carries over */
        rw_mav_feed(&t->tr, 1, buf + i + 8, r - 8, tt);
        t->records++;
        i += r;
    }
    if ((size_t)t->skipped_bytes * 2 > len) {
        rw_errf(err, errlen, "%s: %ld of %zu bytes are not telemetry records: a damaged file", name,
                t->skipped_bytes, len);
        rw_tlog_free(t);
        return RW_EFORMAT;
    }
    if (!t->tr.pos.n) {
        rw_errf(err, errlen,
                "%s: no GLOBAL_POSITION_INT of the vehicle in %ld records: the log has no "
                "position",
                name, t->records);
        rw_tlog_free(t);
        return RW_EUNSUP;
    }
    size_t nl = 0;
#define NOTE(...)                                                                                  \
    do {                                                                                           \
        if (nl < sizeof t->notes)                                                                  \
            nl += (size_t)snprintf(t->notes + nl, sizeof t->notes - nl, __VA_ARGS__);              \
    } while (0)
    if (t->skipped_bytes > (long)cut)
        NOTE("%s: %ld bytes that are not records skipped\n", name, t->skipped_bytes - (long)cut);
    if (cut)
        NOTE("%s: the last record is cut (%zu bytes): the log ends before it\n", name, cut);
    if (t->tr.bad_crc)
        NOTE("%s: %ld packets not decoded (bad CRC, or not in the common dialect)\n", name,
             t->tr.bad_crc);
    if (t->tr.reboots)
        NOTE("%s: the vehicle rebooted %ld time%s in the log (its clock followed)\n", name,
             t->tr.reboots, t->tr.reboots == 1 ? "" : "s");
    if (!isnan(offset_s)) {
        t->start_t = t->first_t + offset_s;
        t->start_from = "--tlog-offset";
    } else if (!isnan(t->tr.captured_t)) {
        t->start_t = t->tr.captured_t;
        t->start_from = "CAMERA_IMAGE_CAPTURED";
    } else if (!isnan(t->tr.trigger_t)) {
        t->start_t = t->tr.trigger_t;
        t->start_from = "CAMERA_TRIGGER";
    } else {
        t->start_t = t->first_t;
        t->start_from = "the first record";
        NOTE("%s: no --tlog-offset and no CAMERA_IMAGE_CAPTURED or CAMERA_TRIGGER: the video is "
             "taken to start at the log's first record\n",
             name);
    }
#undef NOTE
    return RW_OK;
}

int rw_tlog_load(const char *path, double offset_s, int want_sysid, int gimbal_mode, rw_tlog *out,
                 char *err, size_t errlen)
{
    memset(out, 0, sizeof *out);
    char *data;
    size_t len;
    int rc = rw_file_read_all(path, RW_TLOG_MAX_BYTES, &data, &len);
    if (rc) {
        rw_errf(err, errlen, "%s: cannot read: %s", path,
                rc == RW_ERANGE ? "larger than 2 GiB" : rw_strerror(rc));
        return rc;
    }
    rc = rw_tlog_parse((const unsigned char *)data, len, path, offset_s, want_sysid, gimbal_mode,
                       out, err, errlen);
    free(data);
    return rc;
}

void rw_tlog_free(rw_tlog *t)
{
    rw_mav_track_free(&t->tr);
}

double rw_tlog_frame_time(const rw_tlog *t, long frame, double fps)
{
    return t->start_t - t->first_t + (frame + 0.5) / fps;
}

int rw_tlog_pose_at(const rw_tlog *t, long frame, double fps, double stale_s,
                    double takeoff_height_m, double water_level_m, const rw_pose *defaults,
                    rw_pose *out, rw_mav_pose_info *info)
{
    double tt = t->start_t + (frame + 0.5) / fps;
    if (tt > t->last_t + stale_s) {
        *out = *defaults;
        memset(info, 0, sizeof *info);
        return RW_ERANGE;
    }
    return rw_mav_track_pose(&t->tr, tt, stale_s, takeoff_height_m, water_level_m, defaults, out,
                             info);
}
