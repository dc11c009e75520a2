/* test_mavlink.c - the MAVLink pose track, decoder, telemetry-log reader and
 * link (platform/rw_mavlink.c, platform/rw_tlog.c).
 *
 * Frames are packed with the `common` dialect's generated headers (the same
 * ones the decoder parses with; pymavlink is the independent peer of the
 * end-to-end test, tests/e2e/mavlink.sh). Checked here: the link
 * specifications; the camera pose from GLOBAL_POSITION_INT, ATTITUDE and the
 * gimbal's attitude in the vehicle's and the earth's frame (interpolated,
 * the longitude across 180 degrees, straight down, stale after stale_s);
 * set-points told from measurements; messages of other systems and of ground
 * stations ignored; a reboot; TIMESYNC's offset; bad CRCs and garbage
 * counted and skipped; telemetry logs good, cut, damaged and refused; and
 * the link itself on loopback UDP: HEARTBEAT, the rate requests, the pose,
 * STATUSTEXT de-duplicated. */
#define _DEFAULT_SOURCE
#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <common/mavlink.h>

#include "rw_error.h"
#include "test_assert.h"
#include "rw_mavlink.h"
#include "rw_tlog.h"

/* ---- helpers ------------------------------------------------------------ */


static size_t frame(uint8_t *buf, const mavlink_message_t *m)
{
    return mavlink_msg_to_send_buffer(buf, m);
}

static void feed_msg(rw_mav_track *tr, const mavlink_message_t *m, double t)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    size_t n = frame(buf, m);
    rw_mav_feed(tr, 0, buf, n, t);
}

static void heartbeat(rw_mav_track *tr, int sys, int comp, int type, int ap, double t)
{
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack((uint8_t)sys, (uint8_t)comp, &m, (uint8_t)type, (uint8_t)ap, 0, 0,
                               MAV_STATE_ACTIVE);
    feed_msg(tr, &m, t);
}

static void gpi(rw_mav_track *tr, int sys, uint32_t boot_ms, double lat, double lon, double rel,
                double msl, double t)
{
    mavlink_message_t m;
    mavlink_msg_global_position_int_pack((uint8_t)sys, 1, &m, boot_ms, (int32_t)lround(lat * 1e7),
                                         (int32_t)lround(lon * 1e7), (int32_t)lround(msl * 1000),
                                         (int32_t)lround(rel * 1000), 0, 0, 0, UINT16_MAX);
    feed_msg(tr, &m, t);
}

static void attitude(rw_mav_track *tr, int sys, uint32_t boot_ms, double yaw_deg, double t)
{
    mavlink_message_t m;
    mavlink_msg_attitude_pack((uint8_t)sys, 1, &m, boot_ms, 0, 0, (float)(yaw_deg * M_PI / 180), 0,
                              0, 0);
    feed_msg(tr, &m, t);
}

/* q = qz(yaw) qy(pitch) qx(roll), degrees */
static void quat(double yaw, double pitch, double roll, float q[4])
{
    double cy = cos(yaw * M_PI / 360), sy = sin(yaw * M_PI / 360);
    double cp = cos(pitch * M_PI / 360), sp = sin(pitch * M_PI / 360);
    double cr = cos(roll * M_PI / 360), sr = sin(roll * M_PI / 360);
    q[0] = (float)(cy * cp * cr + sy * sp * sr);
    q[1] = (float)(cy * cp * sr - sy * sp * cr);
    q[2] = (float)(cy * sp * cr + sy * cp * sr);
    q[3] = (float)(sy * cp * cr - cy * sp * sr);
}

static void gimbal(rw_mav_track *tr, int sys, int comp, uint32_t boot_ms, uint16_t flags,
                   double yaw, double pitch, double roll, float delta_yaw, double t)
{
    mavlink_message_t m;
    float q[4];
    quat(yaw, pitch, roll, q);
    mavlink_msg_gimbal_device_attitude_status_pack((uint8_t)sys, (uint8_t)comp, &m, 0, 0, boot_ms,
                                                   flags, q, NAN, NAN, NAN, 0, delta_yaw, NAN, 0);
    feed_msg(tr, &m, t);
}

static const rw_pose DEF = {0, 0, 50, 0, -90, 0};

/* ---- specifications ----------------------------------------------------- */

static void test_spec(void **state)
{
    (void)state;
    rw_mav_spec s;
    char err[256];
    assert_int_equal(rw_mav_spec_parse("serial:/dev/ttyAMA0:921600", &s, err, sizeof err), RW_OK);
    assert_int_equal(s.kind, RW_MAV_SERIAL);
    assert_string_equal(s.path, "/dev/ttyAMA0");
    assert_int_equal(s.baud, 921600);
    assert_int_equal(rw_mav_spec_parse("serial:/dev/ttyS1", &s, err, sizeof err), RW_OK);
    assert_int_equal(s.baud, 57600);
    assert_int_equal(rw_mav_spec_parse("udp:0.0.0.0:14540", &s, err, sizeof err), RW_OK);
    assert_int_equal(s.kind, RW_MAV_UDP);
    assert_string_equal(s.host, "0.0.0.0");
    assert_int_equal(s.port, 14540);
    assert_int_equal(rw_mav_spec_parse("udpout:[::1]:14550", &s, err, sizeof err), RW_OK);
    assert_int_equal(s.kind, RW_MAV_UDPOUT);
    assert_string_equal(s.host, "::1");
    assert_int_equal(rw_mav_spec_parse("serial:/dev/ttyS1:12345", &s, err, sizeof err), RW_EINVAL);
    assert_non_null(strstr(err, "the baud '12345' is not one of"));
    assert_int_equal(rw_mav_spec_parse("udp:0.0.0.0:99999", &s, err, sizeof err), RW_EINVAL);
    assert_non_null(strstr(err, "is not 1-65535"));
    assert_int_equal(rw_mav_spec_parse("tcp:1.2.3.4:5760", &s, err, sizeof err), RW_EINVAL);
    assert_non_null(strstr(err, "serial:DEVICE[:BAUD], udp:HOST:PORT or udpout:HOST:PORT"));
    assert_int_equal(rw_mav_spec_parse("udp:14540", &s, err, sizeof err), RW_EINVAL);
}

/* ---- the track ---------------------------------------------------------- */

static void test_pose_vehicle_frame(void **state)
{
    (void)state;
    rw_mav_track tr;
    assert_int_equal(rw_mav_track_init(&tr, 64, 0, 0, RW_MAV_GIMBAL_AUTO), RW_OK);
    rw_pose ps;
    rw_mav_pose_info info;
    assert_int_equal(rw_mav_track_pose(&tr, 100, 2, 0, NAN, &DEF, &ps, &info), RW_ENODEV);
    /* a ground station and another companion are not the vehicle */
    heartbeat(&tr, 255, 190, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 99.0);
    heartbeat(&tr, 7, 191, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 99.0);
    assert_int_equal(tr.sysid, 0);
    heartbeat(&tr, 7, 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, 99.5);
    assert_int_equal(tr.sysid, 7);
    /* boot 10.0 s arrives at local 110.0: offset 100 */
    gpi(&tr, 7, 10000, 26.0, -80.0, 40, 50, 110.0);
    gpi(&tr, 7, 10100, 26.0001, -80.0002, 42, 52, 110.1);
    attitude(&tr, 7, 10000, 60, 110.0);
    attitude(&tr, 7, 10100, 70, 110.1);
    /* vehicle frame without delta_yaw: the vehicle's yaw is added */
    gimbal(&tr, 7, MAV_COMP_ID_GIMBAL, 10000,
           GIMBAL_DEVICE_FLAGS_ROLL_LOCK | GIMBAL_DEVICE_FLAGS_PITCH_LOCK |
               GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME,
           30, -45, 0, NAN, 110.0);
    gimbal(&tr, 7, MAV_COMP_ID_GIMBAL, 10100,
           GIMBAL_DEVICE_FLAGS_ROLL_LOCK | GIMBAL_DEVICE_FLAGS_PITCH_LOCK |
               GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME,
           30, -55, 0, NAN, 110.1);
    /* another system's position is ignored */
    gpi(&tr, 9, 10050, 10, 10, 1, 1, 110.05);
    assert_true(tr.ignored >= 1);
    assert_int_equal(rw_mav_track_pose(&tr, 110.05, 2, 5, NAN, &DEF, &ps, &info), RW_OK);
    assert_true(info.has_pos && info.has_att && info.has_gimbal && !info.setpoint);
    assert_near(ps.lat_deg, 26.00005, 1e-7);
    assert_near(ps.lon_deg, -80.0001, 1e-7);
    assert_near(ps.height_m, 41 + 5, 1e-6); /* rel_alt + takeoff_height_m */
    assert_near(ps.yaw_deg, 65 + 30, 1e-3);
    assert_near(ps.pitch_deg, -50, 1e-3);
    /* water_level_m: the altitude above mean sea level less it */
    rw_mav_track_pose(&tr, 110.05, 2, 5, 3, &DEF, &ps, &info);
    assert_near(ps.height_m, 51 - 3, 1e-6);
    /* held up to stale_s after the newest sample, then no position */
    assert_int_equal(rw_mav_track_pose(&tr, 111.9, 2, 0, NAN, &DEF, &ps, &info), RW_OK);
    assert_true(info.has_pos);
    assert_near(ps.lat_deg, 26.0001, 1e-7);
    rw_mav_track_pose(&tr, 112.2, 2, 0, NAN, &DEF, &ps, &info);
    assert_false(info.has_pos);
    assert_true(isnan(ps.lat_deg));
    assert_near(info.pos_age_s, 2.1, 1e-6);
    rw_mav_track_free(&tr);
}

static void test_pose_earth_frame_and_setpoint(void **state)
{
    (void)state;
    rw_mav_track tr;
    assert_int_equal(rw_mav_track_init(&tr, 64, 0, 0, RW_MAV_GIMBAL_AUTO), RW_OK);
    rw_pose ps;
    rw_mav_pose_info info;
    heartbeat(&tr, 1, 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA, 0);
    gpi(&tr, 1, 5000, -33.9, 179.9999, 60, 60, 5.0);
    gpi(&tr, 1, 5200, -33.9, -179.9999, 60, 60, 5.2); /* across the antimeridian */
    attitude(&tr, 1, 5000, 10, 5.0);
    /* earth frame, straight down: the yaw survives the gimbal lock */
    gimbal(&tr, 1, MAV_COMP_ID_GIMBAL2, 5000, GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME, 123, -90, 0,
           NAN, 5.0);
    rw_mav_track_pose(&tr, 5.1, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_pos && info.has_gimbal && !info.setpoint);
    assert_near(fabs(ps.lon_deg), 180.0, 1e-6);
    assert_near(ps.yaw_deg, 123, 0.05);
    assert_near(ps.pitch_deg, -90, 0.05);
    /* vehicle frame with delta_yaw: the gimbal's own vehicle yaw */
    gimbal(&tr, 1, MAV_COMP_ID_GIMBAL2, 5300, GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME, 20, -30, 2,
           (float)(200 * M_PI / 180), 5.3);
    rw_mav_track_pose(&tr, 5.3, 2, 0, NAN, &DEF, &ps, &info);
    assert_near(ps.yaw_deg, 220, 1e-3);
    assert_near(ps.roll_deg, 2, 1e-3);
    /* the autopilot reporting for a gimbal it drives: a set-point (auto) */
    gimbal(&tr, 1, 1, 5400, GIMBAL_DEVICE_FLAGS_YAW_LOCK, 45, -60, 0, NAN, 5.4);
    rw_mav_track_pose(&tr, 5.4, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.setpoint);
    assert_near(ps.yaw_deg, 45, 1e-3); /* YAW_LOCK alone: earth frame */
    tr.gimbal_mode = RW_MAV_GIMBAL_MEASURED;
    rw_mav_track_pose(&tr, 5.4, 2, 0, NAN, &DEF, &ps, &info);
    assert_false(info.setpoint);
    /* gimbal = none: the camera fixed to the vehicle, the defaults its mount */
    tr.gimbal_mode = RW_MAV_GIMBAL_NONE;
    rw_pose mount = {0, 0, 50, 90, -40, 0};
    rw_mav_track_pose(&tr, 5.0, 2, 0, NAN, &mount, &ps, &info);
    assert_false(info.has_gimbal);
    assert_near(ps.yaw_deg, 100, 1e-3);
    assert_near(ps.pitch_deg, -40, 1e-3);
    rw_mav_track_free(&tr);
}

static void test_mount_orientation(void **state)
{
    (void)state;
    rw_mav_track tr;
    assert_int_equal(rw_mav_track_init(&tr, 16, 0, 0, RW_MAV_GIMBAL_AUTO), RW_OK);
    heartbeat(&tr, 1, 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA, 0);
    gpi(&tr, 1, 1000, 40, 2, 30, 30, 1.0);
    attitude(&tr, 1, 1000, 300, 1.0);
    mavlink_message_t m;
    mavlink_msg_mount_orientation_pack(1, 1, &m, 1000, 0, -70, 15, NAN);
    feed_msg(&tr, &m, 1.0);
    rw_pose ps;
    rw_mav_pose_info info;
    rw_mav_track_pose(&tr, 1.0, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_gimbal && info.setpoint);
    assert_near(ps.yaw_deg, 315, 1e-3); /* relative yaw + the vehicle's */
    assert_near(ps.pitch_deg, -70, 1e-3);
    assert_string_equal(tr.gimbal_msg, "MOUNT_ORIENTATION");
    rw_mav_track_free(&tr);
}

static void test_reboot_timesync_and_damage(void **state)
{
    (void)state;
    rw_mav_track tr;
    assert_int_equal(rw_mav_track_init(&tr, 16, 0, 0, RW_MAV_GIMBAL_AUTO), RW_OK);
    heartbeat(&tr, 1, 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, 0);
    /* arrival clock: the least delay wins */
    gpi(&tr, 1, 20000, 1, 1, 10, 10, 1000.05);
    gpi(&tr, 1, 20100, 1, 1, 10, 10, 1000.11);
    assert_near(tr.offset_s, 980.01, 1e-9);
    assert_false(tr.offset_timesync);
    /* a TIMESYNC answer: sent at local 1000.2, back at 1000.21, tc1 = boot 20.175 s */
    tr.timesync_ours = 1;
    mavlink_message_t m;
    mavlink_msg_timesync_pack(1, 1, &m, 20175000000LL, 1000200000000LL);
    feed_msg(&tr, &m, 1000.21);
    assert_true(tr.offset_timesync);
    assert_near(tr.offset_s, 1000.205 - 20.175, 1e-6);
    /* a ground station's answer is not the autopilot's clock */
    mavlink_msg_timesync_pack(255, 190, &m, 5000000000LL, 1000300000000LL);
    feed_msg(&tr, &m, 1000.31);
    assert_near(tr.offset_s, 1000.205 - 20.175, 1e-6);
    /* a frame with a bad CRC and garbage: counted, the next frame decoded */
    uint8_t buf[MAVLINK_MAX_PACKET_LEN * 2];
    mavlink_msg_global_position_int_pack(1, 1, &m, 20200, 20000000, 30000000, 0, 0, 0, 0, 0, 0);
    size_t n = frame(buf, &m);
    buf[n - 1] ^= 0x55;
    uint8_t junk[] = {0x00, 0x13, 0xfd, 0x02, 0x99};
    rw_mav_feed(&tr, 0, buf, n, 1000.3);
    rw_mav_feed(&tr, 0, junk, sizeof junk, 1000.3);
    long msgs = tr.msgs;
    gpi(&tr, 1, 20300, 3, 4, 10, 10, 1000.4);
    assert_int_equal(tr.bad_crc, 1);
    assert_true(tr.bad_bytes >= (long)(n + sizeof junk) - 2);
    assert_int_equal(tr.msgs, msgs + 1);
    assert_int_equal(tr.n_pos, 3);
    /* the vehicle reboots: time_boot_ms back to 0.5 s; the clock starts
     * again, the samples (in the local clock) stay */
    gpi(&tr, 1, 500, 5, 6, 10, 10, 1010.0);
    assert_int_equal(tr.reboots, 1);
    assert_int_equal(tr.pos.n, 4);
    assert_false(tr.offset_timesync);
    assert_near(tr.offset_s, 1009.5, 1e-9);
    rw_pose ps;
    rw_mav_pose_info info;
    rw_mav_track_pose(&tr, 1010.0, 2, 0, NAN, &DEF, &ps, &info);
    assert_near(ps.lat_deg, 5, 1e-7);
    rw_mav_track_pose(&tr, 1000.08, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_pos);
    assert_near(ps.lat_deg, 1, 1e-7); /* before the reboot: the samples of then */
    rw_mav_track_free(&tr);
}

static void test_own_clocks_and_gaps(void **state)
{
    (void)state;
    rw_mav_track tr;
    assert_int_equal(rw_mav_track_init(&tr, 64, 1, 0, RW_MAV_GIMBAL_AUTO), RW_OK);
    heartbeat(&tr, 1, 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, 0);
    /* a gimbal that booted 15 s after the autopilot: its time_boot_ms is its
     * own; no reboot, its samples at their arrival */
    for (int k = 0; k < 30; k++) {
        double t = 100 + 0.1 * k;
        gpi(&tr, 1, 40000 + 100 * k, 10 + 1e-5 * k, 20, 30, 30, t + 0.01);
        gimbal(&tr, 1, MAV_COMP_ID_GIMBAL, 25000 + 100 * k, GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME,
               10 + k, -60, 0, NAN, t + 0.02);
        if (k % 10 == 5) /* and one from 10 s back in its own clock: not a reboot either */
            gimbal(&tr, 1, MAV_COMP_ID_GIMBAL, 15000, GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME, 0,
                   -60, 0, NAN, t + 0.03);
    }
    assert_int_equal(tr.reboots, 0);
    assert_int_equal(tr.pos.n, 30);
    rw_pose ps;
    rw_mav_pose_info info;
    rw_mav_track_pose(&tr, 101.02, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_pos && info.has_gimbal);
    assert_near(ps.yaw_deg, 20, 1e-3);
    assert_near(ps.lat_deg, 10 + 1.01e-4, 1e-9); /* a tenth of the way to the next */
    /* a 60 s gap in the positions: stale inside it, fresh near its ends */
    gpi(&tr, 1, 103000, 11, 21, 30, 30, 163.01);
    rw_mav_track_pose(&tr, 130, 2, 0, NAN, &DEF, &ps, &info);
    assert_false(info.has_pos);
    assert_true(isnan(ps.lat_deg));
    assert_near(info.pos_age_s, 130 - 102.91, 1e-6);
    rw_mav_track_pose(&tr, 103.5, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_pos); /* 0.6 s after the last before the gap: held, not interpolated */
    assert_near(ps.lat_deg, 10 + 29e-5, 1e-9);
    rw_mav_track_pose(&tr, 162.0, 2, 0, NAN, &DEF, &ps, &info);
    assert_true(info.has_pos);
    assert_near(ps.lat_deg, 11, 1e-9);
    rw_mav_track_free(&tr);
}

/* ---- telemetry logs ------------------------------------------------------ */

static size_t put_record(uint8_t *out, double t_unix, const mavlink_message_t *m)
{
    unsigned long long us = (unsigned long long)llround(t_unix * 1e6);
    for (int i = 0; i < 8; i++)
        out[i] = (uint8_t)(us >> (56 - 8 * i));
    return 8 + frame(out + 8, m);
}

/* A 10 s log at 10 Hz: the vehicle at (lat0 + k * 1e-6, lon0), yaw 90,
 * camera captured at record 20 (boot 12.0 s). Returns its length. */
static size_t make_log(uint8_t *buf, int with_capture)
{
    size_t n = 0;
    mavlink_message_t m;
    double t0 = 1.8e9;
    for (int k = 0; k < 100; k++) {
        uint32_t boot = 10000 + 100 * k;
        double t = t0 + k * 0.1 + 0.02;
        if (k % 10 == 0) {
            mavlink_msg_heartbeat_pack(1, 1, &m, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, 0, 0,
                                       MAV_STATE_ACTIVE);
            n += put_record(buf + n, t, &m);
        }
        mavlink_msg_global_position_int_pack(1, 1, &m, boot, 267000000 + k * 10, -800000000, 60000,
                                             50000, 0, 0, 0, 9000);
        n += put_record(buf + n, t, &m);
        float q[4];
        quat(90, -60, 0, q);
        mavlink_msg_gimbal_device_attitude_status_pack(1, 154, &m, 0, 0, boot,
                                                       GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME, q,
                                                       NAN, NAN, NAN, 0, NAN, NAN, 0);
        n += put_record(buf + n, t, &m);
        if (with_capture && k == 20) {
            static const char url[205] = "";
            mavlink_msg_camera_image_captured_pack(1, 100, &m, boot, 0, 0, 0, 0, 0, 0, q, 0, 1,
                                                   url);
            n += put_record(buf + n, t, &m);
        }
    }
    return n;
}

static void test_tlog(void **state)
{
    (void)state;
    static uint8_t buf[200000];
    size_t n = make_log(buf, 1);
    rw_tlog tl;
    char err[512];
    assert_int_equal(
        rw_tlog_parse(buf, n, "f.tlog", NAN, 0, RW_MAV_GIMBAL_AUTO, &tl, err, sizeof err), RW_OK);
    assert_string_equal(tl.start_from, "CAMERA_IMAGE_CAPTURED");
    assert_int_equal(tl.notes[0], 0);
    rw_pose ps;
    rw_mav_pose_info info;
    /* frame 0 at 30 fps: the middle of the frame, 1/60 s after the capture (boot 12.0167 s) */
    assert_int_equal(rw_tlog_pose_at(&tl, 0, 30, 2, 0, NAN, &DEF, &ps, &info), RW_OK);
    assert_true(info.has_pos && info.has_gimbal);
    assert_near(ps.lat_deg, 26.7 + (20 + 1.0 / 6) * 1e-6, 2e-9);
    assert_near(ps.height_m, 50, 1e-6);
    assert_near(ps.yaw_deg, 90, 1e-3);
    assert_near(ps.pitch_deg, -60, 1e-3);
    /* after the log's end (and stale_s): out of range */
    assert_int_equal(rw_tlog_pose_at(&tl, 400, 30, 2, 0, NAN, &DEF, &ps, &info), RW_ERANGE);
    rw_tlog_free(&tl);
    /* --tlog-offset wins; without a camera message: the first record, with a note */
    assert_int_equal(rw_tlog_parse(buf, n, "f.tlog", 5.0, 0, 0, &tl, err, sizeof err), RW_OK);
    assert_string_equal(tl.start_from, "--tlog-offset");
    rw_tlog_free(&tl);
    size_t n2 = make_log(buf, 0);
    assert_int_equal(rw_tlog_parse(buf, n2, "g.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_OK);
    assert_string_equal(tl.start_from, "the first record");
    assert_non_null(strstr(tl.notes, "g.tlog: no --tlog-offset and no CAMERA_IMAGE_CAPTURED"));
    rw_tlog_free(&tl);
    /* cut inside the last record: read up to it, one note */
    assert_int_equal(rw_tlog_parse(buf, n2 - 7, "c.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_OK);
    assert_non_null(strstr(tl.notes, "c.tlog: the last record is cut"));
    rw_tlog_free(&tl);
    /* damage in the middle: skipped to the next record */
    memset(buf + 3000, 0xAA, 200);
    assert_int_equal(rw_tlog_parse(buf, n2, "d.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_OK);
    assert_non_null(strstr(tl.notes, "bytes that are not records skipped"));
    assert_true(tl.tr.n_pos > 90);
    rw_tlog_free(&tl);
    /* refused */
    assert_int_equal(rw_tlog_parse(buf, 0, "e.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_EFORMAT);
    assert_string_equal(err, "e.tlog: empty file, not a telemetry log");
    const char *txt = "1\n00:00:00,000 --> 00:00:00,033\n";
    assert_int_equal(
        rw_tlog_parse((const uint8_t *)txt, strlen(txt), "v.tlog", NAN, 0, 0, &tl, err, sizeof err),
        RW_EFORMAT);
    assert_non_null(strstr(err, "v.tlog: not a telemetry log"));
    memset(buf + 500, 0x11, n2 - 500);
    assert_int_equal(rw_tlog_parse(buf, n2, "h.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_EFORMAT);
    assert_non_null(strstr(err, "are not telemetry records: a damaged file"));
    /* well-formed, no position */
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack(1, 1, &m, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, 0, 0, 0);
    size_t k = put_record(buf, 1.8e9, &m);
    assert_int_equal(rw_tlog_parse(buf, k, "p.tlog", NAN, 0, 0, &tl, err, sizeof err), RW_EUNSUP);
    assert_non_null(strstr(err, "p.tlog: no GLOBAL_POSITION_INT of the vehicle in 1 records"));
}

/* ---- the link on loopback UDP ------------------------------------------ */

typedef struct {
    int fd;
    struct sockaddr_in to;
} peer;

static void peer_send(peer *p, const mavlink_message_t *m)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    size_t n = frame(buf, m);
    assert_int_equal(sendto(p->fd, buf, n, 0, (struct sockaddr *)&p->to, sizeof p->to), (ssize_t)n);
}

static void test_link_udp(void **state)
{
    (void)state;
    /* a free port */
    int probe = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t al = sizeof a;
    assert_int_equal(bind(probe, (struct sockaddr *)&a, sizeof a), 0);
    getsockname(probe, (struct sockaddr *)&a, &al);
    int port = ntohs(a.sin_port);
    close(probe);
    char spec_s[64], err[256];
    snprintf(spec_s, sizeof spec_s, "udp:127.0.0.1:%d", port);
    rw_mav_spec spec;
    assert_int_equal(rw_mav_spec_parse(spec_s, &spec, err, sizeof err), RW_OK);
    rw_mav_link_params par = {
        .compid = 191, .rate_hz = 10, .text_gap_s = 0.05, .repeat_s = 60, .retry_max_s = 1};
    rw_mav_link *l;
    assert_int_equal(rw_mav_link_start(&l, &spec, &par, 0, RW_MAV_GIMBAL_AUTO, err, sizeof err),
                     RW_OK);
    peer p = {.fd = socket(AF_INET, SOCK_DGRAM, 0), .to = a};
    mavlink_message_t m;
    int hb = 0, req = 0, texts = 0;
    mavlink_status_t st;
    for (int round = 0; round < 60; round++) { /* 3 s */
        double now = rw_mav_now();
        uint32_t boot = (uint32_t)(now * 1000) % 100000000u;
        mavlink_msg_heartbeat_pack(3, 1, &m, MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0,
                                   MAV_STATE_ACTIVE);
        peer_send(&p, &m);
        mavlink_msg_global_position_int_pack(3, 1, &m, boot, 515000000, -1000000, 20000, 15000, 0,
                                             0, 0, 0);
        peer_send(&p, &m);
        mavlink_msg_attitude_pack(3, 1, &m, boot, 0, 0, 1.0f, 0, 0, 0);
        peer_send(&p, &m);
        if (round == 30) {
            assert_int_equal(rw_mav_link_text(l, RW_MAV_CRITICAL, "RIP1 51.50000 -0.10000 0.6m/s"),
                             1);
            assert_int_equal(rw_mav_link_text(l, RW_MAV_CRITICAL, "RIP1 51.50000 -0.10000 0.6m/s"),
                             0);
        }
        struct pollfd pf = {.fd = p.fd, .events = POLLIN};
        while (poll(&pf, 1, 50) > 0) {
            uint8_t buf[2048];
            ssize_t r = recv(p.fd, buf, sizeof buf, 0);
            for (ssize_t i = 0; i < r; i++) {
                if (mavlink_parse_char(2, buf[i], &m, &st) != MAVLINK_FRAMING_OK)
                    continue;
                assert_int_equal(m.sysid, 3); /* ripwatch takes the vehicle's system id */
                assert_int_equal(m.compid, 191);
                if (m.msgid == MAVLINK_MSG_ID_HEARTBEAT) {
                    assert_int_equal(mavlink_msg_heartbeat_get_type(&m),
                                     MAV_TYPE_ONBOARD_CONTROLLER);
                    assert_int_equal(mavlink_msg_heartbeat_get_autopilot(&m),
                                     MAV_AUTOPILOT_INVALID);
                    hb++;
                } else if (m.msgid == MAVLINK_MSG_ID_COMMAND_LONG) {
                    assert_int_equal(mavlink_msg_command_long_get_command(&m),
                                     MAV_CMD_SET_MESSAGE_INTERVAL);
                    assert_int_equal(mavlink_msg_command_long_get_target_system(&m), 3);
                    if (req == 0) {
                        assert_near(mavlink_msg_command_long_get_param1(&m), 33, 0);
                        assert_near(mavlink_msg_command_long_get_param2(&m), 100000, 0);
                    }
                    req++;
                    mavlink_message_t ack;
                    mavlink_msg_command_ack_pack(3, 1, &ack, MAV_CMD_SET_MESSAGE_INTERVAL,
                                                 MAV_RESULT_ACCEPTED, 0, 0, 3, 191);
                    peer_send(&p, &ack);
                } else if (m.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
                    char text[51] = "";
                    mavlink_msg_statustext_get_text(&m, text);
                    assert_string_equal(text, "RIP1 51.50000 -0.10000 0.6m/s");
                    assert_int_equal(mavlink_msg_statustext_get_severity(&m),
                                     MAV_SEVERITY_CRITICAL);
                    texts++;
                }
            }
        }
    }
    rw_pose ps;
    rw_mav_pose_info info;
    assert_int_equal(rw_mav_link_pose(l, rw_mav_now(), 2, 2, NAN, &DEF, &ps, &info), RW_OK);
    assert_true(info.has_pos && info.has_att && !info.has_gimbal);
    assert_near(ps.lat_deg, 51.5, 1e-7);
    assert_near(ps.height_m, 15 + 2, 1e-6);
    rw_mav_link_status ls;
    rw_mav_link_status_get(l, &ls);
    assert_true(ls.connected && ls.open);
    assert_int_equal(ls.sysid, 3);
    assert_string_equal(ls.clock, "arrival"); /* this peer does not answer TIMESYNC */
    assert_int_equal(ls.texts_sent, 1);
    assert_int_equal(ls.texts_dropped, 1);
    rw_mav_link_stop(l);
    close(p.fd);
    assert_true(hb >= 2);
    assert_int_equal(req, 4); /* each stream asked once: every ACK came */
    assert_int_equal(texts, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_spec),
        cmocka_unit_test(test_pose_vehicle_frame),
        cmocka_unit_test(test_pose_earth_frame_and_setpoint),
        cmocka_unit_test(test_mount_orientation),
        cmocka_unit_test(test_reboot_timesync_and_damage),
        cmocka_unit_test(test_own_clocks_and_gaps),
        cmocka_unit_test(test_tlog),
        cmocka_unit_test(test_link_udp),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
