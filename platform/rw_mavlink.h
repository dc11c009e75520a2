/* rw_mavlink.h - MAVLink 2 on the companion computer: the camera's pose from
 * the autopilot (live, or from a telemetry log) and rip alerts to the ground
 * control station (docs/mavlink.md).
 *
 * Three parts:
 *   - a pose track (rw_mav_track): what the messages said, as time series
 *     in one local clock, and the camera pose at any time of it;
 *   - a decoder that turns MAVLink bytes into that track (the link and the
 *     telemetry-log reader share it; the frames are parsed by the headers
 *     mavgen generates from the `common` dialect at build time);
 *   - the link (rw_mav_link): a serial port or a UDP socket served by its own
 *     thread, which announces ripwatch as an onboard computer of the vehicle
 *     (HEARTBEAT at 1 Hz), asks for the rates it needs, aligns the clocks, and
 *     sends the alerts as STATUSTEXT.
 *
 * Messages read: HEARTBEAT (the autopilot: its system id, that it is there),
 * GLOBAL_POSITION_INT (position, altitude above home and above mean sea
 * level), ATTITUDE (the vehicle's angles), GIMBAL_DEVICE_ATTITUDE_STATUS
 * (gimbal protocol v2; its flags say whether the yaw is in the vehicle's or
 * the earth's frame) or MOUNT_ORIENTATION, SYSTEM_TIME and TIMESYNC (clocks),
 * COMMAND_ACK (of the rate requests), CAMERA_IMAGE_CAPTURED and
 * CAMERA_TRIGGER (the video's start in a telemetry log).
 *
 * Clocks: every sample is placed at the autopilot's time_boot_ms mapped into
 * the local clock (the link: CLOCK_MONOTONIC; a telemetry log: its record
 * times). The offset comes from TIMESYNC when the autopilot answers it (the
 * exchange of least round trip in the last 16, half of it taken as the
 * one-way delay), else from the arrival times (the least arrival minus
 * boot time seen, which is the offset plus the least transport delay). A
 * time_boot_ms that runs backwards by more than 2 s is a reboot of the
 * vehicle: the track and the clock start again.
 *
 * Memory: the track is sized once (rw_mav_track_init); a live link keeps
 * the last `cap` samples of each series (a ring), a telemetry log grows. */
#ifndef RW_MAVLINK_H
#define RW_MAVLINK_H

#include <stddef.h>
#include <stdint.h>

#include "rw_camera.h"
#include "rw_config.h"

/* ---- link specification ---- */

enum { RW_MAV_SERIAL = 1, RW_MAV_UDP = 2, RW_MAV_UDPOUT = 3 };

typedef struct {
    int kind;       /* RW_MAV_* */
    char path[256]; /* serial: the device */
    int baud;       /* serial: bits per second */
    char host[256]; /* udp: the address to listen on; udpout: the peer */
    int port;
} rw_mav_spec;

/* "serial:/dev/ttyAMA0:921600" (the baud may be left out: 57600),
 * "udp:0.0.0.0:14540" (listen; replies go to whoever sent last) or
 * "udpout:HOST:PORT" (send there; HEARTBEATs start the exchange).
 * RW_EINVAL with the reason in err. */
int rw_mav_spec_parse(const char *s, rw_mav_spec *out, char *err, size_t errlen);

/* ---- the pose track ---- */

typedef struct {
    double t;                /* local clock, s */
    double lat_deg, lon_deg; /* NAN: no fix */
    double rel_alt_m, msl_m; /* above home; above mean sea level */
} rw_mav_pos;

typedef struct {
    double t;
    double yaw_deg, pitch_deg, roll_deg;
} rw_mav_att;

/* A gimbal sample: the camera's angles, earth frame (yaw from north) or
 * vehicle frame (yaw from the vehicle's heading). */
typedef struct {
    double t;
    double yaw_deg, pitch_deg, roll_deg;
    int yaw_vehicle; /* 1: add the vehicle's yaw */
    int setpoint;    /* 1: the angles are what was asked for, not measured */
} rw_mav_gim;

typedef struct {
    void *v;
    size_t n, cap, head, size; /* ring: the oldest at head; size = bytes per sample */
    int grow;                  /* 1: realloc when full (a log); 0: drop the oldest (live) */
} rw_mav_series;

/* How the gimbal's angles are taken ([mavlink] gimbal). */
enum { RW_MAV_GIMBAL_AUTO = 0, RW_MAV_GIMBAL_MEASURED, RW_MAV_GIMBAL_SETPOINT, RW_MAV_GIMBAL_NONE };

#define RW_MAV_RTT_N 16 /* TIMESYNC exchanges the offset is chosen from */

typedef struct {
    rw_mav_series pos, att, gim; /* in the local clock */
    /* the vehicle */
    int sysid;              /* 0 until an autopilot's HEARTBEAT (or the configured one) */
    int autopilot_comp;     /* the component that sent it */
    int want_sysid;         /* [mavlink] sysid; 0 = the first autopilot heard */
    int gimbal_mode;        /* RW_MAV_GIMBAL_* */
    int gimbal_comp;        /* component the gimbal samples come from, 0 = none yet */
    const char *gimbal_msg; /* "GIMBAL_DEVICE_ATTITUDE_STATUS", "MOUNT_ORIENTATION" or NULL */
    /* clock: local = boot + offset */
    int have_offset, offset_timesync;
    double offset_s;      /* local - boot */
    double min_arrival_s; /* least arrival - boot seen */
    double best_rtt_s;    /* TIMESYNC: least round trip of the recent exchanges */
    double rtt[RW_MAV_RTT_N], rtt_off[RW_MAV_RTT_N]; /* the last exchanges: round trip, offset */
    int rtt_i;
    double last_boot_s; /* the latest time_boot_ms seen, s; -1 none */
    /* telemetry-log start markers (local clock) */
    /* the first CAMERA_IMAGE_CAPTURED / CAMERA_TRIGGER, local clock; NAN */
    double captured_t, trigger_t;
    double unix_minus_boot_s; /* from SYSTEM_TIME; NAN */
    /* the link's exchanges */
    int64_t timesync_req; /* an autopilot's TIMESYNC request to answer (its ts1) */
    int timesync_req_pending, timesync_ours;
    int ack_pending; /* the stream whose rate request awaits its ACK, -1 none */
    /* counters */
    long msgs, bad_crc, bad_bytes, reboots, lost, ignored;
    long bytes,
        good_bytes; /* fed; in good frames (bad_bytes = the rest, a frame in progress included) */
    long n_pos, n_att, n_gim, n_timesync;
    int last_seq;            /* the autopilot's last sequence number, -1 none */
    double last_heartbeat_t; /* local time of the autopilot's last HEARTBEAT; NAN */
    /* the rate requests' answers: accepted (1), refused (-1), none yet (0), per stream */
    int ack[4];
} rw_mav_track;

/* Sample i (0 = the oldest) of a series. */
const void *rw_mav_series_at(const rw_mav_series *s, size_t i);

/* cap samples per series; grow = 1 for a log. RW_ENOMEM. */
int rw_mav_track_init(rw_mav_track *tr, size_t cap, int grow, int want_sysid, int gimbal_mode);
void rw_mav_track_free(rw_mav_track *tr);

/* What rw_mav_track_pose found. */
typedef struct {
    int has_pos;      /* a position at t (from samples at most stale_s older or newer) */
    int has_att;      /* the vehicle's angles */
    int has_gimbal;   /* the gimbal's angles (else the configuration's, or fixed to the vehicle) */
    int setpoint;     /* the gimbal angles are a set-point */
    double pos_age_s; /* t minus the newest position sample (negative: in the future) */
} rw_mav_pose_info;

/* The camera pose at local time t:
 *   lat/lon: the position samples either side of t, linearly (longitude the
 *     short way); the newest one held up to stale_s after it; NAN when none
 *     is within stale_s;
 *   height_m above the water: rel_alt + takeoff_height_m (relative to home),
 *     or msl - water_level_m when water_level_m is a number; defaults' when
 *     there is no position;
 *   yaw/pitch/roll: the gimbal's (earth frame; vehicle frame plus the
 *     vehicle's yaw), interpolated; without gimbal samples (or gimbal =
 *     none) the camera is fixed to the vehicle: yaw = vehicle yaw +
 *     defaults' yaw, pitch = defaults' pitch + vehicle pitch, roll = the
 *     vehicle's; without any attitude the defaults'.
 * Returns 0, or RW_ENODEV when the track has no sample at all (out = defaults). */
int rw_mav_track_pose(const rw_mav_track *tr, double t, double stale_s, double takeoff_height_m,
                      double water_level_m, const rw_pose *defaults, rw_pose *out,
                      rw_mav_pose_info *info);

/* ---- the decoder ---- */

/* Feed n bytes that arrived at local time t (a log record's time, or the
 * link's clock). chan: the parser's channel (the link uses 0, a log 1).
 * Messages from other systems than the vehicle's are counted as ignored. */
void rw_mav_feed(rw_mav_track *tr, int chan, const uint8_t *buf, size_t n, double t);
/* Start channel chan's parser afresh (a new log). */
void rw_mav_feed_reset(int chan);

/* ---- the link ---- */

typedef struct rw_mav_link rw_mav_link;

typedef struct {
    int compid;         /* ours: [mavlink] compid (191 MAV_COMP_ID_ONBOARD_COMPUTER) */
    double rate_hz;     /* asked for GLOBAL_POSITION_INT, ATTITUDE and the gimbal's */
    double text_gap_s;  /* least time between two STATUSTEXTs */
    double repeat_s;    /* the same text is not sent again within this */
    double retry_max_s; /* longest back-off before re-opening a failed serial port */
} rw_mav_link_params;

/* Open the link and start its thread. The track (sized here, `cap` samples a
 * series) is filled by the thread; read it with rw_mav_link_pose. A serial
 * device that is missing is not an error: it is retried with back-off.
 * RW_EINVAL (a bad address), RW_EIO (a socket that cannot be bound), RW_ENOMEM, with err. */
int rw_mav_link_start(rw_mav_link **out, const rw_mav_spec *spec, const rw_mav_link_params *par,
                      int want_sysid, int gimbal_mode, char *err, size_t errlen);
void rw_mav_link_stop(rw_mav_link *l);

/* Local time now (CLOCK_MONOTONIC, s): the link's clock. */
double rw_mav_now(void);

/* rw_mav_track_pose on the link's track, under its lock. */
int rw_mav_link_pose(rw_mav_link *l, double t, double stale_s, double takeoff_height_m,
                     double water_level_m, const rw_pose *defaults, rw_pose *out,
                     rw_mav_pose_info *info);

/* STATUSTEXT severities (MAV_SEVERITY). */
enum {
    RW_MAV_CRITICAL = 2,
    RW_MAV_ERROR = 3,
    RW_MAV_WARNING = 4,
    RW_MAV_NOTICE = 5,
    RW_MAV_INFO = 6
};

/* Queue one STATUSTEXT (at most 50 characters are sent). Texts sent within
 * repeat_s of the same text are dropped, and they leave at most one per
 * text_gap_s; a full queue (16) drops the oldest. Returns 1 queued, 0
 * dropped as a repeat. */
int rw_mav_link_text(rw_mav_link *l, int severity, const char *text);

/* The link's state for status.json and the log. */
typedef struct {
    int open;      /* the device or socket is open */
    int connected; /* an autopilot's HEARTBEAT within the last 3 s */
    int sysid;     /* the vehicle's, 0 = none yet */
    long msgs, bad_crc, bad_bytes, reboots, lost, reopens;
    long texts_sent, texts_dropped;
    int texts_queued;
    double pos_age_s;  /* now - the newest position sample; NAN = none */
    const char *clock; /* "timesync", "arrival" or "none" */
    double offset_s, rtt_s;
    const char *gimbal; /* "GIMBAL_DEVICE_ATTITUDE_STATUS", "MOUNT_ORIENTATION" or "none" */
    int gimbal_setpoint;
    char error[512]; /* the last fault, "" when none */
} rw_mav_link_status;
void rw_mav_link_status_get(rw_mav_link *l, rw_mav_link_status *st);

/* The link's configuration from [mavlink]. */
void rw_mav_link_params_from_config(const rw_config *cfg, rw_mav_link_params *par);

#endif
