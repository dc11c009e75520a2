/* rw_tlog.h - telemetry logs (.tlog, as QGroundControl, Mission Planner and
 * MAVProxy write them): the camera pose for each frame of a video recorded
 * on that flight (docs/mavlink.md).
 *
 * A .tlog is a sequence of records, each an 8-byte big-endian count of
 * microseconds since 1970 (the receiver's clock when the packet arrived)
 * followed by one MAVLink packet (1.0 or 2.0, signed or not). The packets go
 * through the same decoder as the live link (rw_mav_feed): the pose is placed
 * at the autopilot's own time_boot_ms, mapped into the record clock.
 *
 * The video's first frame: --tlog-offset S seconds after the log's first
 * record when given; else the first CAMERA_IMAGE_CAPTURED (its
 * time_boot_ms), else the first CAMERA_TRIGGER; else the log's first record
 * (a note says so). Frame k is at start + (k + 0.5) / fps, the middle of its
 * exposure, as for a .SRT.
 *
 * Refused, with one message "NAME: what is wrong" (RW_EFORMAT): an empty
 * file, a file whose first record is not a timestamp followed by a MAVLink
 * packet, a log without any position of the vehicle (RW_EUNSUP). Damage
 * inside the file (bytes that are not a record, bad CRCs, a record cut at
 * the end) is skipped to the next record and counted in the notes; a log
 * more than half of which is damage is refused.
 * This is platform code: the samples grow as needed (rw_tlog_free). */
#ifndef RW_TLOG_H
#define RW_TLOG_H

#include <stddef.h>

#include "rw_mavlink.h"

typedef struct {
    rw_mav_track tr;
    double first_t, last_t; /* the records' times, s since 1970 */
    double start_t;         /* the video's first frame, same clock */
    const char *start_from; /* "--tlog-offset", "CAMERA_IMAGE_CAPTURED", "CAMERA_TRIGGER",
                             * "the first record" */
    long records, skipped_bytes;
    char notes[512]; /* "NAME: ...\n" lines for the caller to print; "" none */
} rw_tlog;

#define RW_TLOG_MAX_BYTES ((size_t)1 << 31)

/* Load `path`. offset_s: NAN = find the start (see above). want_sysid 0 =
 * the first autopilot in the log. RW_OK, or an RW_E* code with err. */
int rw_tlog_load(const char *path, double offset_s, int want_sysid, int gimbal_mode, rw_tlog *out,
                 char *err, size_t errlen);
/* The same from memory (name in messages only). */
int rw_tlog_parse(const unsigned char *buf, size_t len, const char *name, double offset_s,
                  int want_sysid, int gimbal_mode, rw_tlog *out, char *err, size_t errlen);
void rw_tlog_free(rw_tlog *t);

/* The pose of frame `frame` (0-based) at fps (rw_mav_track_pose at its
 * time, positions stale after stale_s). RW_ERANGE after the log's end,
 * RW_ENODEV when the log has nothing at that time. */
int rw_tlog_pose_at(const rw_tlog *t, long frame, double fps, double stale_s,
                    double takeoff_height_m, double water_level_m, const rw_pose *defaults,
                    rw_pose *out, rw_mav_pose_info *info);

/* The time of frame `frame`, s after the log's first record. */
double rw_tlog_frame_time(const rw_tlog *t, long frame, double fps);

#endif
