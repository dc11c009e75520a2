#!/usr/bin/env python3
"""mav_autopilot.py: a simulated autopilot, the independent MAVLink peer of `ripwatch run --mavlink`.

It flies the pose of a DJI-style SRT (one block per video frame, as ripwatch-synth writes it) as vehicle
sysid 1 (--sysid), MAVLink 2, dialect common, and logs what the companion sends it.

CLI:
  mav_autopilot.py --srt FILE.srt --fps F --connect udpout:127.0.0.1:PORT | udpin:0.0.0.0:PORT |
                   serial:DEVICE:BAUD
                   [--duration S] [--yaw-turn-at S --yaw-turn-deg D] [--gimbal-frame vehicle|earth]
                   [--garbage] [--drop-at S --drop-for S] [--reboot-at S] [--stop-pose-at S]
                   [--log FILE.jsonl] [--sysid 1] [--boot-ms B] [--seed N]

Sent (compid 1, MAV_COMP_ID_AUTOPILOT1, unless said otherwise):
  HEARTBEAT 1 Hz: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base_mode SAFETY_ARMED|CUSTOM_MODE_ENABLED,
      custom_mode PX4 AUTO.LOITER, system_status MAV_STATE_ACTIVE.
  GLOBAL_POSITION_INT 10 Hz: lat/lon degE7, alt = abs_alt mm (MSL), relative_alt = rel_alt mm, vx vy vz 0,
      hdg = vehicle yaw cdeg 0..35999.
  ATTITUDE 20 Hz: roll 0, pitch 0, yaw = gimbal yaw - 30 deg in rad, -pi..pi; rates 0.
  GIMBAL_DEVICE_ATTITUDE_STATUS 10 Hz from compid 154 (MAV_COMP_ID_GIMBAL): flags ROLL_LOCK|PITCH_LOCK|
      YAW_IN_VEHICLE_FRAME, q = qz(gimbal yaw - vehicle yaw) * qy(gb_pitch) * qx(gb_roll) (w, x, y, z; FRD
      body to NED, ZYX); with --gimbal-frame earth: YAW_IN_EARTH_FRAME and q's yaw is the absolute gimbal yaw.
      Angular velocities NaN, failure_flags 0, delta_yaw = vehicle yaw rad, delta_yaw_velocity NaN,
      gimbal_device_id 0, target 0/0.
  SYSTEM_TIME 1 Hz: time_unix_usec (this host's clock), time_boot_ms.
  time_boot_ms is this autopilot's own boot clock: it starts at a random offset (--boot-ms to fix it).
Answered:
  TIMESYNC with tc1 == 0 -> TIMESYNC(tc1 = boot time ns, ts1 = the request's ts1, extension fields
      target_system/target_component = the requester's ids, appended by hand: the common.xml of pymavlink
      2.4.50 has only tc1 and ts1). A request whose target extension names another component is ignored.
  COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL (511) for GLOBAL_POSITION_INT, ATTITUDE,
      GIMBAL_DEVICE_ATTITUDE_STATUS, SYSTEM_TIME: param2 = interval us, 0 = default, -1 = disable ->
      COMMAND_ACK ACCEPTED; 511 for another message id -> DENIED; any other command -> UNSUPPORTED.
      The ACK is addressed to the sender; a COMMAND_LONG for another system or component is ignored.
Faults: --yaw-turn-at/--yaw-turn-deg (a step of the absolute gimbal yaw, the vehicle turning with it),
  --garbage (random bytes and a frame with a corrupted CRC every 0.5 s), --drop-at/--drop-for (nothing sent,
  whatever arrives is discarded), --reboot-at (boot clock back to 0, sequence numbers back to 0, stream rates
  back to their defaults),
  --stop-pose-at (only HEARTBEAT from then on; requests are still answered).
--log: JSON lines (the file is truncated at start), each flushed: start, statustext, heartbeat,
  set_message_interval, timesync, command, bad_data, fault, summary.
The SRT pose is indexed by elapsed time * fps, clamped to the last block.
"""

import argparse
import json
import math
import os
import random
import signal
import struct
import sys
import time

os.environ['MAVLINK20'] = '1'
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

# the SRT reader and the quaternions are the tlog writer's (tools/srt2tlog.py)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'tools'))
from srt2tlog import parse_srt, quat_zyx, wrap_pi  # noqa: E402

COMP_AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1
COMP_GIMBAL = mavlink.MAV_COMP_ID_GIMBAL
VEHICLE_YAW_OFFSET_DEG = -30.0          # the vehicle's heading = the gimbal's absolute yaw + this
PX4_CUSTOM_AUTO_LOITER = (4 << 16) | (3 << 24)

# message id -> default interval in seconds
STREAM_DEFAULTS = {
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.1,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 0.05,
    mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 0.1,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}


def pose_at(blocks, fps, elapsed, yaw_turn_at, yaw_turn_deg):
    """The block flown at `elapsed` s with the yaw step applied: (block, gimbal absolute yaw, vehicle yaw), deg."""
    k = min(max(int(elapsed * fps), 0), len(blocks) - 1)
    b = blocks[k]
    gyaw = b['yaw']
    if yaw_turn_at is not None and elapsed >= yaw_turn_at:
        gyaw += yaw_turn_deg
    return b, gyaw, gyaw + VEHICLE_YAW_OFFSET_DEG


def timesync_with_target(mav, tc1, ts1, target_system, target_component):
    """Pack a TIMESYNC with the target_system/target_component extension bytes after tc1, ts1.

    Uses the message's own CRC extra (extensions are outside it), the sender's seq and ids."""
    msg = mav.timesync_encode(tc1, ts1)
    payload = struct.pack('<qqBB', tc1, ts1, target_system, target_component)
    buf = msg._pack(mav, msg.crc_extra, payload)
    return buf


def raw_payload(m):
    """The received payload bytes, extension bytes included (pymavlink drops those when decoding, and its
    get_payload() starts 4 bytes early on MAVLink 2 frames)."""
    buf = bytes(m.get_msgbuf())
    if buf and buf[0] == mavlink.PROTOCOL_MARKER_V2:
        return buf[10:10 + buf[1]]
    return buf[6:6 + buf[1]] if buf else b''


class Autopilot:
    def __init__(self, args):
        self.args = args
        self.blocks = parse_srt(args.srt)
        self.rng = random.Random(args.seed)
        target, kw = args.connect, {}
        if target.startswith('serial:'):  # serial:DEVICE:BAUD, e.g. one end of a pty pair
            dev, _, baud = target[len('serial:'):].rpartition(':')
            target, kw = dev, {'baud': int(baud)}
        self.conn = mavutil.mavlink_connection(target, source_system=args.sysid,
                                               source_component=COMP_AUTOPILOT, dialect='common', **kw)
        self.conn.mav.robust_parsing = True
        self.gimbal = mavlink.MAVLink(self.conn, srcSystem=args.sysid, srcComponent=COMP_GIMBAL)
        self.log_f = open(args.log, 'w', encoding='utf-8') if args.log else None
        self.t0 = time.time()
        boot_ms = args.boot_ms if args.boot_ms is not None else self.rng.randint(10000, 60000)
        self.boot_t0 = self.t0 - boot_ms / 1000.0       # host time at which the boot clock read 0
        self.intervals = dict(STREAM_DEFAULTS)          # message id -> s, or None = disabled
        self.next_due = {mid: self.t0 for mid in self.intervals}
        self.next_heartbeat = self.t0
        self.next_garbage = self.t0 + 0.5
        self.rebooted = False
        self.dropping = False
        self.pose_stopped = False
        self.counts_rx = {}
        self.counts_tx = {}
        self.bad_data = 0
        self.dropped_rx = 0
        self.log('start', connect=args.connect, sysid=args.sysid, boot_ms=boot_ms, blocks=len(self.blocks),
                 fps=args.fps, gimbal_frame=args.gimbal_frame)

    # -- helpers -------------------------------------------------------------------------------------------
    def elapsed(self, now=None):
        return (time.time() if now is None else now) - self.t0

    def boot_ms(self, now):
        return int((now - self.boot_t0) * 1000.0) & 0xFFFFFFFF

    def log(self, event, **kw):
        if not self.log_f:
            return
        rec = {'t': round(self.elapsed(), 4), 'unix': round(time.time(), 4), 'event': event}
        rec.update(kw)
        self.log_f.write(json.dumps(rec) + '\n')
        self.log_f.flush()

    def send(self, mav, msg):
        mav.send(msg)
        name = msg.get_type()
        self.counts_tx[name] = self.counts_tx.get(name, 0) + 1

    # -- sending -------------------------------------------------------------------------------------------
    def send_heartbeat(self):
        self.send(self.conn.mav, self.conn.mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            PX4_CUSTOM_AUTO_LOITER, mavlink.MAV_STATE_ACTIVE))

    def send_stream(self, mid, now):
        a = self.args
        b, gyaw_deg, vyaw_deg = pose_at(self.blocks, a.fps, self.elapsed(now), a.yaw_turn_at, a.yaw_turn_deg)
        vyaw = wrap_pi(math.radians(vyaw_deg))
        tb = self.boot_ms(now)
        mav = self.conn.mav
        if mid == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            hdg = int(round(math.degrees(vyaw) * 100.0)) % 36000
            self.send(mav, mav.global_position_int_encode(
                tb, int(round(b['lat'] * 1e7)), int(round(b['lon'] * 1e7)),
                int(round(b['abs_alt'] * 1000.0)), int(round(b['rel_alt'] * 1000.0)), 0, 0, 0, hdg))
        elif mid == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            self.send(mav, mav.attitude_encode(tb, 0.0, 0.0, vyaw, 0.0, 0.0, 0.0))
        elif mid == mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS:
            flags = mavlink.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | mavlink.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
            if a.gimbal_frame == 'earth':
                flags |= mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
                qyaw = wrap_pi(math.radians(gyaw_deg))
            else:
                flags |= mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
                qyaw = wrap_pi(math.radians(gyaw_deg) - vyaw)
            q = quat_zyx(qyaw, math.radians(b['pitch']), math.radians(b['roll']))
            nan = float('nan')
            self.send(self.gimbal, self.gimbal.gimbal_device_attitude_status_encode(
                0, 0, tb, flags, list(q), nan, nan, nan, 0, vyaw, nan, 0))
        elif mid == mavlink.MAVLINK_MSG_ID_SYSTEM_TIME:
            self.send(mav, mav.system_time_encode(int(time.time() * 1e6), tb))

    def send_garbage(self):
        n = self.rng.randint(1, 40)
        junk = bytes(self.rng.randrange(256) for _ in range(n))
        self.conn.write(junk)
        mav = self.conn.mav
        frame = bytearray(mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            PX4_CUSTOM_AUTO_LOITER, mavlink.MAV_STATE_ACTIVE).pack(mav))
        mav.seq = (mav.seq + 1) % 256          # a frame corrupted on the way still used its sequence number
        frame[-1] ^= 0x5A
        self.conn.write(bytes(frame))
        self.counts_tx['GARBAGE'] = self.counts_tx.get('GARBAGE', 0) + 1

    # -- receiving -----------------------------------------------------------------------------------------
    def handle(self, m, now):
        name = m.get_type()
        self.counts_rx[name] = self.counts_rx.get(name, 0) + 1
        if name == 'BAD_DATA':
            self.bad_data += 1
            self.log('bad_data', reason=str(getattr(m, 'reason', '')),
                     receive_errors=self.conn.mav.total_receive_errors)
            return
        src = (m.get_srcSystem(), m.get_srcComponent())
        if name == 'STATUSTEXT':
            self.log('statustext', src=src, severity=m.severity, text=m.text, id=m.id, chunk_seq=m.chunk_seq)
        elif name == 'HEARTBEAT':
            self.log('heartbeat', src=src, sysid=src[0], compid=src[1], type=m.type, autopilot=m.autopilot,
                     base_mode=m.base_mode, system_status=m.system_status, mavlink_version=m.mavlink_version)
        elif name == 'TIMESYNC':
            raw = raw_payload(m)
            tgt = list(raw[16:18]) if len(raw) > 16 else []
            self.log('timesync', src=src, tc1=m.tc1, ts1=m.ts1, target=tgt,
                     kind='request' if m.tc1 == 0 else 'response')
            if m.tc1 == 0:
                tgt_sys, tgt_comp = (tgt + [0, 0])[:2] if tgt else (0, 0)
                if tgt_sys in (0, self.args.sysid) and tgt_comp in (0, COMP_AUTOPILOT):
                    boot_ns = int((now - self.boot_t0) * 1e9)
                    mav = self.conn.mav
                    buf = timesync_with_target(mav, boot_ns, m.ts1, src[0], src[1])
                    self.conn.write(buf)
                    mav.seq = (mav.seq + 1) % 256
                    self.counts_tx['TIMESYNC'] = self.counts_tx.get('TIMESYNC', 0) + 1
        elif name == 'COMMAND_LONG':
            if m.target_system not in (0, self.args.sysid) or m.target_component not in (0, COMP_AUTOPILOT):
                return
            if m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
                mid, interval_us = int(m.param1), m.param2
                self.log('set_message_interval', src=src, msg_id=mid, interval_us=interval_us)
                if mid in self.intervals:
                    if interval_us == 0:
                        self.intervals[mid] = STREAM_DEFAULTS[mid]
                    elif interval_us < 0:
                        self.intervals[mid] = None
                    else:
                        self.intervals[mid] = interval_us / 1e6
                    self.next_due[mid] = now
                    result = mavlink.MAV_RESULT_ACCEPTED
                else:
                    result = mavlink.MAV_RESULT_DENIED
            else:
                self.log('command', src=src, command=m.command)
                result = mavlink.MAV_RESULT_UNSUPPORTED
            mav = self.conn.mav
            self.send(mav, mav.command_ack_encode(m.command, result, 0, 0, src[0], src[1]))

    def receive(self, now):
        while True:
            m = self.conn.recv_msg()
            if m is None:
                return
            if self.dropping:
                self.dropped_rx += 1
                continue
            self.handle(m, now)

    # -- faults --------------------------------------------------------------------------------------------
    def update_faults(self, now):
        a, e = self.args, self.elapsed(now)
        dropping = a.drop_at is not None and a.drop_at <= e < a.drop_at + a.drop_for
        if dropping != self.dropping:
            self.dropping = dropping
            self.log('fault', what='drop_start' if dropping else 'drop_end')
            if not dropping:                    # the streams start again now, not in a burst
                for mid in self.next_due:
                    self.next_due[mid] = now
                self.next_heartbeat = now
        if a.reboot_at is not None and not self.rebooted and e >= a.reboot_at:
            self.rebooted = True
            self.boot_t0 = now
            self.conn.mav.seq = 0
            self.gimbal.seq = 0
            self.intervals = dict(STREAM_DEFAULTS)   # a rebooted autopilot forgets the requested rates
            self.log('fault', what='reboot')
        if a.stop_pose_at is not None and not self.pose_stopped and e >= a.stop_pose_at:
            self.pose_stopped = True
            self.log('fault', what='stop_pose')

    # -- main loop -----------------------------------------------------------------------------------------
    def run(self):
        a = self.args
        end = self.t0 + a.duration
        while True:
            now = time.time()
            if now >= end:
                break
            self.update_faults(now)
            self.receive(now)
            if not self.dropping:
                if now >= self.next_heartbeat:
                    self.send_heartbeat()
                    self.next_heartbeat += 1.0
                    if self.next_heartbeat < now:
                        self.next_heartbeat = now + 1.0
                if not self.pose_stopped:
                    for mid, iv in self.intervals.items():
                        if iv is None or now < self.next_due[mid]:
                            continue
                        self.send_stream(mid, now)
                        self.next_due[mid] += iv
                        if self.next_due[mid] < now:    # fell behind: no catching-up burst
                            self.next_due[mid] = now + iv
                if a.garbage and now >= self.next_garbage:
                    self.send_garbage()
                    self.next_garbage = now + 0.5
            time.sleep(0.002)

    def finish(self):
        self.log('summary', rx=self.counts_rx, tx=self.counts_tx, bad_data=self.bad_data,
                 receive_errors=self.conn.mav.total_receive_errors, dropped_rx=self.dropped_rx)
        if self.log_f:
            self.log_f.close()
            self.log_f = None


def main(argv=None):
    p = argparse.ArgumentParser(description='Simulated MAVLink 2 autopilot flying the pose of an SRT.')
    p.add_argument('--srt', required=True, help='DJI-style SRT, one block per frame')
    p.add_argument('--fps', type=float, required=True, help='frame rate of the SRT blocks')
    p.add_argument('--connect', required=True, help='udpout:HOST:PORT (we send first), udpin:ADDR:PORT or serial:DEVICE:BAUD')
    p.add_argument('--duration', type=float, default=30.0, help='seconds to run (default 30)')
    p.add_argument('--yaw-turn-at', type=float, help='seconds after start of the gimbal yaw step')
    p.add_argument('--yaw-turn-deg', type=float, default=0.0, help='size of the yaw step, deg')
    p.add_argument('--gimbal-frame', choices=('vehicle', 'earth'), default='vehicle',
                   help='yaw frame of GIMBAL_DEVICE_ATTITUDE_STATUS (default vehicle)')
    p.add_argument('--garbage', action='store_true', help='also send random bytes and bad-CRC frames')
    p.add_argument('--drop-at', type=float, help='seconds after start of a link drop')
    p.add_argument('--drop-for', type=float, default=0.0, help='length of the link drop, s')
    p.add_argument('--reboot-at', type=float, help='seconds after start of a reboot')
    p.add_argument('--stop-pose-at', type=float, help='seconds after start from which only HEARTBEAT is sent')
    p.add_argument('--log', help='JSON-lines log of what was received')
    p.add_argument('--sysid', type=int, default=1, help='vehicle system id (default 1)')
    p.add_argument('--boot-ms', type=int, help='boot clock at start, ms (default random 10000..60000)')
    p.add_argument('--seed', type=int, help='seed of the boot offset and the garbage')
    args = p.parse_args(argv)
    if args.fps <= 0:
        p.error('--fps must be > 0')
    if args.yaw_turn_at is not None and args.yaw_turn_deg == 0.0:
        p.error('--yaw-turn-at needs --yaw-turn-deg')
    ap = Autopilot(args)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        ap.run()
    except KeyboardInterrupt:
        pass
    finally:
        ap.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
