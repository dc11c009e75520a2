#!/usr/bin/env python3
"""srt2tlog.py: a MAVLink 2 telemetry log (.tlog) of the flight an SRT describes, and a reader to check one.

CLI:
  srt2tlog.py FILE.srt --fps F --out FILE.tlog [--start-unix T] [--boot-ms B] [--latency-ms L]
              [--camera-captured] [--gimbal-frame vehicle|earth|none] [--sysid 1] [--seed N]
  srt2tlog.py --check FILE.tlog

The tlog framing is the one MAVProxy, QGroundControl, Mission Planner and pymavlink's own logfile writer
use: each record is the receiver's clock as 8 bytes big-endian microseconds since 1970 (the low 2 bits
clear, as pymavlink writes them: its reader takes those bits as the link number) followed by the packed
MAVLink 2 frame. Records are in order of the receiver's clock.

For each SRT block k (one per video frame, t_k = k / fps; the pose is the block's, its time stamp is not used):
  GLOBAL_POSITION_INT (compid 1): time_boot_ms = B + t_k * 1000, lat/lon degE7, alt = abs_alt mm (MSL),
      relative_alt = rel_alt mm, vx vy vz 0, hdg = vehicle yaw cdeg 0..35999.
  ATTITUDE (compid 1): roll 0, pitch 0, yaw = gimbal yaw - 30 deg in rad, -pi..pi; rates 0.
  GIMBAL_DEVICE_ATTITUDE_STATUS (compid 154): flags ROLL_LOCK|PITCH_LOCK|YAW_IN_VEHICLE_FRAME and
      q = qz(gimbal yaw - vehicle yaw) * qy(gb_pitch) * qx(gb_roll) (w, x, y, z; FRD to NED, ZYX); with
      --gimbal-frame earth YAW_IN_EARTH_FRAME and q's yaw the absolute gimbal yaw. Angular velocities NaN,
      failure_flags 0, delta_yaw = vehicle yaw rad, delta_yaw_velocity NaN, gimbal_device_id 0.
  Once a second (the first block and each block whose t_k starts a new second):
  HEARTBEAT (compid 1): MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, armed, custom mode PX4 AUTO.LOITER, ACTIVE.
  SYSTEM_TIME (compid 1): time_unix_usec = (T + t_k) * 1e6 (the vehicle's clock), time_boot_ms.
  With --camera-captured, at block 0: CAMERA_IMAGE_CAPTURED (compid 100, MAV_COMP_ID_CAMERA): time_boot_ms and
      time_utc of block 0, camera_id 0, lat/lon/alt/relative_alt as above, q = the camera's attitude in the
      earth frame, image_index 0, capture_result 1, file_url empty: the video's first frame.
Receiver time of each message = T + t_k + latency, latency = L ms (default 30) + uniform +-10 ms jitter
(seeded, --seed, default 1; never below 0). Defaults: T = 1735689600 (2025-01-01T00:00:00Z), B = 60000.
--check reads a tlog back with pymavlink's own reader and prints the count of each message type.
"""

import argparse
import math
import os
import random
import re
import struct
import sys

os.environ['MAVLINK20'] = '1'
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

COMP_AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1
COMP_GIMBAL = mavlink.MAV_COMP_ID_GIMBAL
COMP_CAMERA = mavlink.MAV_COMP_ID_CAMERA
VEHICLE_YAW_OFFSET_DEG = -30.0          # the vehicle's heading = the gimbal's absolute yaw + this
PX4_CUSTOM_AUTO_LOITER = (4 << 16) | (3 << 24)
JITTER_MS = 10.0


def parse_srt(path):
    """The SRT's blocks as a list of dicts (t, lat, lon, rel_alt, abs_alt, yaw, pitch, roll), in file order."""
    with open(path, encoding='utf-8', errors='replace') as f:
        text = f.read()
    time_re = re.compile(r'(\d+):(\d+):(\d+)[,.](\d+)\s*-->')
    field_re = re.compile(r'(\w+)\s*:\s*(-?\d+(?:\.\d*)?)')
    blocks = []
    for chunk in re.split(r'\n\s*\n', text.replace('\r', '')):
        tm = time_re.search(chunk)
        if not tm:
            continue
        fields = {k.lower(): float(v) for k, v in field_re.findall(chunk[tm.end():])}
        if 'longtitude' in fields:           # a spelling some DJI firmware writes
            fields.setdefault('longitude', fields['longtitude'])
        try:
            blocks.append({
                't': int(tm.group(1)) * 3600 + int(tm.group(2)) * 60 + int(tm.group(3))
                + int(tm.group(4)) / 1000.0,
                'lat': fields['latitude'], 'lon': fields['longitude'],
                'rel_alt': fields['rel_alt'], 'abs_alt': fields['abs_alt'],
                'yaw': fields['gb_yaw'], 'pitch': fields['gb_pitch'], 'roll': fields.get('gb_roll', 0.0),
            })
        except KeyError as e:
            raise SystemExit('%s: block at %s has no %s' % (path, tm.group(0), e))
    if not blocks:
        raise SystemExit('%s: no pose blocks' % path)
    return blocks


def wrap_pi(a):
    """a (rad) wrapped to -pi..pi."""
    return math.atan2(math.sin(a), math.cos(a))


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_zyx(yaw, pitch, roll):
    """q = qz(yaw) * qy(pitch) * qx(roll), angles in rad, (w, x, y, z)."""
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    qy = (math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0)
    qx = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    return quat_mul(quat_mul(qz, qy), qx)


class Writer:
    """Packs messages as their components would, and keeps (receiver usec, order, frame) records."""

    def __init__(self, sysid):
        self.mavs = {c: mavlink.MAVLink(None, srcSystem=sysid, srcComponent=c)
                     for c in (COMP_AUTOPILOT, COMP_GIMBAL, COMP_CAMERA)}
        self.records = []
        self.counts = {}

    def add(self, comp, msg, rx_unix):
        mav = self.mavs[comp]
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        usec = int(round(rx_unix * 1e6)) & ~3
        self.records.append((usec, len(self.records), buf))
        self.counts[msg.get_type()] = self.counts.get(msg.get_type(), 0) + 1

    def write(self, path):
        self.records.sort()
        with open(path, 'wb') as f:
            for usec, _, buf in self.records:
                f.write(struct.pack('>Q', usec) + buf)


def build(args):
    blocks = parse_srt(args.srt)
    rng = random.Random(args.seed)
    w = Writer(args.sysid)
    ap = w.mavs[COMP_AUTOPILOT]
    gimbal = w.mavs[COMP_GIMBAL]
    nan = float('nan')

    def rx(t):
        lat_ms = max(0.0, args.latency_ms + rng.uniform(-JITTER_MS, JITTER_MS))
        return args.start_unix + t + lat_ms / 1000.0

    last_second = None
    for k, b in enumerate(blocks):
        t = k / args.fps
        tb = (args.boot_ms + int(round(t * 1000.0))) & 0xFFFFFFFF
        gyaw = math.radians(b['yaw'])
        vyaw = wrap_pi(math.radians(b['yaw'] + VEHICLE_YAW_OFFSET_DEG))
        lat, lon = int(round(b['lat'] * 1e7)), int(round(b['lon'] * 1e7))
        alt, rel = int(round(b['abs_alt'] * 1000.0)), int(round(b['rel_alt'] * 1000.0))
        pitch, roll = math.radians(b['pitch']), math.radians(b['roll'])
        if int(t) != last_second:
            last_second = int(t)
            w.add(COMP_AUTOPILOT, ap.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                PX4_CUSTOM_AUTO_LOITER, mavlink.MAV_STATE_ACTIVE), rx(t))
            w.add(COMP_AUTOPILOT, ap.system_time_encode(int(round((args.start_unix + t) * 1e6)), tb), rx(t))
        if k == 0 and args.camera_captured:
            q = quat_zyx(wrap_pi(gyaw), pitch, roll)
            w.add(COMP_CAMERA, w.mavs[COMP_CAMERA].camera_image_captured_encode(
                tb, int(round((args.start_unix + t) * 1e6)), 0, lat, lon, alt, rel, list(q), 0, 1, b''),
                rx(t))
        hdg = int(round(math.degrees(vyaw) * 100.0)) % 36000
        w.add(COMP_AUTOPILOT, ap.global_position_int_encode(tb, lat, lon, alt, rel, 0, 0, 0, hdg), rx(t))
        w.add(COMP_AUTOPILOT, ap.attitude_encode(tb, 0.0, 0.0, vyaw, 0.0, 0.0, 0.0), rx(t))
        if args.gimbal_frame == 'none':  # a camera fixed to the vehicle: no gimbal messages
            continue
        flags = mavlink.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | mavlink.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
        if args.gimbal_frame == 'earth':
            flags |= mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
            qyaw = wrap_pi(gyaw)
        else:
            flags |= mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
            qyaw = wrap_pi(gyaw - vyaw)
        q = quat_zyx(qyaw, pitch, roll)
        w.add(COMP_GIMBAL, gimbal.gimbal_device_attitude_status_encode(
            0, 0, tb, flags, list(q), nan, nan, nan, 0, vyaw, nan, 0), rx(t))
    w.write(args.out)
    first, last = w.records[0][0] / 1e6, w.records[-1][0] / 1e6
    print('srt2tlog: %d blocks at %g fps -> %s: %d records (%s), receiver time %.6f..%.6f, boot ms %d..%d, '
          'gimbal yaw in %s frame' % (
              len(blocks), args.fps, args.out, len(w.records),
              ', '.join('%s %d' % kv for kv in sorted(w.counts.items())), first, last, args.boot_ms,
              args.boot_ms + int(round((len(blocks) - 1) / args.fps * 1000.0)), args.gimbal_frame))
    return 0


def check(path):
    """Reads a tlog with pymavlink's reader; prints each type's count; non-zero if it is not a clean tlog."""
    log = mavutil.mavlink_connection(path, dialect='common')
    counts = {}
    first = last = None
    backwards = 0
    while True:
        m = log.recv_match()
        if m is None:
            break
        name = m.get_type()
        counts[name] = counts.get(name, 0) + 1
        ts = getattr(m, '_timestamp', None)
        if ts is not None:
            if last is not None and ts < last:
                backwards += 1
            first = ts if first is None else first
            last = ts
    total = sum(counts.values())
    print('%s: %d messages: %s; time %.6f..%.6f, %d steps back, %d BAD_DATA' % (
        path, total, ', '.join('%s %d' % kv for kv in sorted(counts.items())),
        first or 0.0, last or 0.0, backwards, counts.get('BAD_DATA', 0)))
    return 1 if total == 0 or backwards or counts.get('BAD_DATA', 0) else 0


def main(argv=None):
    p = argparse.ArgumentParser(description='Write a MAVLink 2 .tlog of the flight an SRT describes.')
    p.add_argument('srt', nargs='?', help='DJI-style SRT, one block per frame')
    p.add_argument('--check', metavar='TLOG', help='read TLOG back and print the count of each message type')
    p.add_argument('--fps', type=float, help='frame rate of the SRT blocks')
    p.add_argument('--out', help='the .tlog to write')
    p.add_argument('--start-unix', type=float, default=1735689600.0,
                   help='receiver clock at block 0, s since 1970 (default 1735689600)')
    p.add_argument('--boot-ms', type=int, default=60000, help='vehicle boot clock at block 0, ms (default 60000)')
    p.add_argument('--latency-ms', type=float, default=30.0, help='mean link latency, ms (default 30)')
    p.add_argument('--camera-captured', action='store_true', help='a CAMERA_IMAGE_CAPTURED at block 0')
    p.add_argument('--gimbal-frame', choices=('vehicle', 'earth', 'none'), default='vehicle',
                   help='yaw frame of GIMBAL_DEVICE_ATTITUDE_STATUS (default vehicle); none: no gimbal '
                        'messages (the camera fixed to the vehicle, 30 degrees right of its nose)')
    p.add_argument('--sysid', type=int, default=1, help='vehicle system id (default 1)')
    p.add_argument('--seed', type=int, default=1, help='seed of the latency jitter (default 1)')
    args = p.parse_args(argv)
    if args.check:
        return check(args.check)
    if not args.srt or not args.out or args.fps is None:
        p.error('FILE.srt, --fps and --out are needed (or --check FILE.tlog)')
    if args.fps <= 0:
        p.error('--fps must be > 0')
    return build(args)


if __name__ == '__main__':
    sys.exit(main())
