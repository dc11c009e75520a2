#!/usr/bin/env python3
"""mav_peer_selftest.py: checks mav_autopilot.py (the simulated autopilot) and srt2tlog.py with a pymavlink
client that acts as ripwatch's companion component would (sysid 1, compid 191).

CLI:
  mav_peer_selftest.py [--srt FILE.srt --fps F] [--keep DIR]

Without --srt it writes its own hovering SRT (90 blocks at 15 fps, gb_yaw 90, gb_pitch -50, the pose
ripwatch-synth's one-rip scene flies). Three runs of the peer:
  1. udpin, vehicle frame, yaw step +40 deg at 4 s: the default rates (GLOBAL_POSITION_INT 10 Hz, ATTITUDE
     20 Hz, GIMBAL_DEVICE_ATTITUDE_STATUS 10 Hz, HEARTBEAT and SYSTEM_TIME 1 Hz); SET_MESSAGE_INTERVAL of
     GLOBAL_POSITION_INT to 20 Hz (ACK ACCEPTED, the rate rises); a TIMESYNC answered with our ts1 and ids;
     an unknown command answered UNSUPPORTED; two STATUSTEXT; the pose decoded (the gimbal quaternion's yaw
     plus the vehicle yaw = the SRT's gb_yaw, then gb_yaw + 40); the peer's JSON log holding all of that.
  2. udpout (the peer sends first), earth frame, yaw step -100 deg at 1 s, reboot at 2 s, a dropped link
     2.5..3.0 s, garbage, only HEARTBEAT from 3.8 s.
  3. srt2tlog.py --camera-captured, then --check, then the tlog read back and decoded here.
Exits 0 and prints "mav_peer_selftest: PASS" when every check holds.
"""

import argparse
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time

os.environ['MAVLINK20'] = '1'
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = os.path.join(HERE, 'mav_autopilot.py')
SRT2TLOG = os.path.join(HERE, '..', '..', 'tools', 'srt2tlog.py')
COMPID = 191
BOOT_MS = 12345
FAILS = []


def check(cond, what):
    print('  %s %s' % ('ok  ' if cond else 'FAIL', what))
    if not cond:
        FAILS.append(what)


def write_srt(path, n=90, fps=15.0):
    with open(path, 'w') as f:
        for k in range(n):
            a, b = int(k * 1000 / fps), int((k + 1) * 1000 / fps)
            f.write('%d\n00:00:%02d,%03d --> 00:00:%02d,%03d\n' % (k + 1, a // 1000, a % 1000, b // 1000, b % 1000))
            f.write('<font size="28">FrameCnt: %d, DiffTime: %dms\n' % (k + 1, b - a))
            f.write('[latitude: 26.79343600] [longitude: -80.03163800] [rel_alt: 45.0000 abs_alt: 55.0000] '
                    '[gb_yaw: 90.000000 gb_pitch: -50.000000 gb_roll: 0.000000]</font>\n\n')


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def quat_euler(q):
    """(yaw, pitch, roll) in deg of q = qz(yaw) * qy(pitch) * qx(roll), q = (w, x, y, z)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def angle_diff(a, b):
    """a - b in deg, in -180..180."""
    return (a - b + 180.0) % 360.0 - 180.0


def raw_payload(m):
    buf = bytes(m.get_msgbuf())
    return buf[10:10 + buf[1]] if buf[0] == mavlink.PROTOCOL_MARKER_V2 else buf[6:6 + buf[1]]


class Companion:
    """A pymavlink client with ripwatch's ids that records what it receives with its arrival time."""

    def __init__(self, spec):
        self.conn = mavutil.mavlink_connection(spec, source_system=1, source_component=COMPID, dialect='common')
        self.conn.mav.robust_parsing = True
        self.rx = []            # (arrival time, message)
        self.next_hb = 0.0

    def heartbeat(self):
        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                     mavlink.MAV_STATE_ACTIVE)

    def pump(self, seconds, send_heartbeats=True):
        end = time.time() + seconds
        while True:
            now = time.time()
            if now >= end:
                return
            if send_heartbeats and now >= self.next_hb:
                self.heartbeat()
                self.next_hb = now + 1.0
            m = self.conn.recv_msg()
            if m is None:
                time.sleep(0.002)
                continue
            self.rx.append((now, m))

    def wait_for(self, name, seconds, pred=lambda m: True):
        end = time.time() + seconds
        start = len(self.rx)
        while time.time() < end:
            self.pump(0.02)
            for _, m in self.rx[start:]:
                if m.get_type() == name and pred(m):
                    return m
        return None

    def of(self, name, t_from=0.0, t_to=1e18):
        return [(t, m) for t, m in self.rx if m.get_type() == name and t_from <= t < t_to]


def start_peer(python, srt, fps, connect, log, extra):
    cmd = [python, PEER, '--srt', srt, '--fps', str(fps), '--connect', connect, '--log', log,
           '--boot-ms', str(BOOT_MS), '--seed', '7'] + extra
    return subprocess.Popen(cmd)


def read_log(path):
    with open(path) as f:
        return [json.loads(line) for line in f]


def pose_yaws(c, since):
    """(gimbal absolute yaw, vehicle yaw, pitch) decoded from the last gimbal status and attitude after since."""
    g = c.of('GIMBAL_DEVICE_ATTITUDE_STATUS', since)
    a = c.of('ATTITUDE', since)
    if not g or not a:
        return None
    gm, am = g[-1][1], a[-1][1]
    qyaw, qpitch, _ = quat_euler(gm.q)
    vyaw = math.degrees(am.yaw)
    if gm.flags & mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME:
        gyaw = qyaw + vyaw
    else:
        gyaw = qyaw
    return gyaw % 360.0, vyaw, qpitch, gm


def run1(python, srt, fps, tmp):
    print('run 1: udpin, vehicle frame, yaw step +40 deg at 4 s')
    port = free_udp_port()
    log = os.path.join(tmp, 'peer1.jsonl')
    peer = start_peer(python, srt, fps, 'udpin:127.0.0.1:%d' % port, log,
                      ['--duration', '9', '--yaw-turn-at', '4', '--yaw-turn-deg', '40'])
    c = Companion('udpout:127.0.0.1:%d' % port)
    try:
        first = None
        end = time.time() + 5
        while first is None and time.time() < end:   # our heartbeats reach it once it has bound the port
            c.pump(0.1)
            first = next((m for _, m in c.rx if m.get_type() == 'HEARTBEAT'), None)
        check(first is not None, 'the peer answers on udpin')
        if first is None:
            return
        check((first.get_srcSystem(), first.get_srcComponent()) == (1, 1) and first.type == 2
              and first.autopilot == mavlink.MAV_AUTOPILOT_PX4, 'HEARTBEAT from 1/1, QUADROTOR, PX4')
        t0 = time.time()
        c.pump(1.5)
        span = (t0 + 0.25, t0 + 1.25)
        rate = {n: len(c.of(n, *span)) for n in ('GLOBAL_POSITION_INT', 'ATTITUDE',
                                                   'GIMBAL_DEVICE_ATTITUDE_STATUS')}
        print('    default rates over 1 s:', rate)
        check(8 <= rate['GLOBAL_POSITION_INT'] <= 12, 'GLOBAL_POSITION_INT ~10 Hz')
        check(17 <= rate['ATTITUDE'] <= 23, 'ATTITUDE ~20 Hz')
        check(8 <= rate['GIMBAL_DEVICE_ATTITUDE_STATUS'] <= 12, 'GIMBAL_DEVICE_ATTITUDE_STATUS ~10 Hz')
        gpi = c.of('GLOBAL_POSITION_INT')[-1][1]
        check(gpi.lat == 267934360 and gpi.lon == -800316380 and gpi.alt == 55000 and gpi.relative_alt == 45000
              and gpi.hdg == 6000, 'GLOBAL_POSITION_INT lat/lon degE7, alt 55000 mm, relative_alt 45000 mm, '
              'hdg 6000 cdeg (%d %d %d %d %d)' % (gpi.lat, gpi.lon, gpi.alt, gpi.relative_alt, gpi.hdg))
        st = c.of('SYSTEM_TIME')
        check(bool(st) and abs(st[-1][1].time_unix_usec / 1e6 - time.time()) < 2.0, 'SYSTEM_TIME unix time')
        g = c.of('GIMBAL_DEVICE_ATTITUDE_STATUS')[-1][1]
        check((g.get_srcSystem(), g.get_srcComponent()) == (1, 154), 'gimbal status from 1/154')
        check(math.isnan(g.angular_velocity_x) and math.isnan(g.delta_yaw_velocity) and g.failure_flags == 0
              and g.gimbal_device_id == 0, 'gimbal angular velocities NaN, failure_flags 0, device id 0')
        ps = pose_yaws(c, t0)
        print('    pose before the turn: gimbal yaw %.3f, vehicle yaw %.3f, pitch %.3f' % ps[:3])
        check(abs(angle_diff(ps[0], 90.0)) < 0.01 and abs(angle_diff(ps[1], 60.0)) < 0.01
              and abs(ps[2] + 50.0) < 0.01, 'vehicle frame: quaternion yaw + vehicle yaw = 90, vehicle 60, '
              'pitch -50')
        check(abs(angle_diff(math.degrees(ps[3].delta_yaw), 60.0)) < 0.01, 'delta_yaw = vehicle yaw')

        # SET_MESSAGE_INTERVAL: GLOBAL_POSITION_INT at 20 Hz
        c.conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                     mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 50000, 0, 0, 0, 0, 0)
        ack = c.wait_for('COMMAND_ACK', 2, lambda m: m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL)
        check(ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED and ack.target_system == 1
              and ack.target_component == COMPID, 'SET_MESSAGE_INTERVAL acked ACCEPTED to 1/191')
        t1 = time.time()
        c.pump(1.3)
        n = len(c.of('GLOBAL_POSITION_INT', t1 + 0.2, t1 + 1.2))
        print('    GLOBAL_POSITION_INT after the request: %d in 1 s' % n)
        check(17 <= n <= 23, 'GLOBAL_POSITION_INT rose to ~20 Hz')

        # TIMESYNC
        ts1 = time.time_ns()
        c.conn.mav.timesync_send(0, ts1)
        ts = c.wait_for('TIMESYNC', 2, lambda m: m.ts1 == ts1)
        check(ts is not None, 'TIMESYNC answered with our ts1')
        if ts is not None:
            peer_ms = ts.tc1 / 1e6
            check(BOOT_MS < peer_ms < BOOT_MS + 10000, 'TIMESYNC tc1 = the boot clock in ns (%.0f ms)' % peer_ms)
            check(list(raw_payload(ts)[16:18]) == [1, COMPID], 'TIMESYNC target_system/component = 1/191 '
                  '(extension bytes %s)' % list(raw_payload(ts)[16:18]))
            gp = c.of('GLOBAL_POSITION_INT')[-1][1]
            check(abs(gp.time_boot_ms - peer_ms) < 200, 'TIMESYNC and time_boot_ms share one clock')

        # another command
        c.conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = c.wait_for('COMMAND_ACK', 2, lambda m: m.command == mavlink.MAV_CMD_DO_SET_MODE)
        check(ack is not None and ack.result == mavlink.MAV_RESULT_UNSUPPORTED, 'other command: UNSUPPORTED')

        # STATUSTEXT
        c.conn.mav.statustext_send(mavlink.MAV_SEVERITY_WARNING, b'RIP 1 conf 0.82 at 26.79344,-80.03160')
        c.conn.mav.statustext_send(mavlink.MAV_SEVERITY_INFO, b'ripwatch selftest two', 7, 0)

        # the yaw step at 4 s on the peer's clock = boot ms BOOT_MS + 4000
        ok = c.wait_for('ATTITUDE', 6, lambda m: m.time_boot_ms > BOOT_MS + 4300)
        c.pump(0.3)
        ps = pose_yaws(c, time.time() - 0.25)
        check(ok is not None and ps is not None, 'pose after the turn')
        if ps:
            print('    pose after the turn: gimbal yaw %.3f, vehicle yaw %.3f, pitch %.3f' % ps[:3])
            check(abs(angle_diff(ps[0], 130.0)) < 0.01 and abs(angle_diff(ps[1], 100.0)) < 0.01,
                  'the yaw step shows: gimbal 130 (quaternion yaw 30 + vehicle 100)')
        end = time.time() + 15
        while peer.poll() is None and time.time() < end:    # our heartbeats go on until the peer ends
            c.pump(0.1)
    finally:
        if peer.poll() is None:
            peer.terminate()
            peer.wait()
    recs = read_log(log)
    ev = lambda e: [r for r in recs if r['event'] == e]  # noqa: E731
    hb = ev('heartbeat')
    check(len(hb) >= 5 and all(r['compid'] == COMPID and r['type'] == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
                               for r in hb), 'log: %d companion HEARTBEATs, compid 191, ONBOARD_CONTROLLER'
          % len(hb))
    smi = ev('set_message_interval')
    check(len(smi) == 1 and smi[0]['msg_id'] == 33 and smi[0]['interval_us'] == 50000,
          'log: SET_MESSAGE_INTERVAL msg 33 interval 50000 us')
    tsr = [r for r in ev('timesync') if r['kind'] == 'request']
    check(len(tsr) == 1 and tsr[0]['ts1'] == ts1, 'log: the TIMESYNC request')
    sts = ev('statustext')
    check([(r['severity'], r['text'], r['id']) for r in sts]
          == [(4, 'RIP 1 conf 0.82 at 26.79344,-80.03160', 0), (6, 'ripwatch selftest two', 7)],
          'log: both STATUSTEXT, severity, text, id')
    check(len(ev('command')) == 1 and ev('command')[0]['command'] == mavlink.MAV_CMD_DO_SET_MODE,
          'log: the other command')
    summ = ev('summary')
    check(len(summ) == 1, 'log: summary line')
    if summ:
        print('    peer summary:', json.dumps(summ[0]))


def run2(python, srt, fps, tmp):
    print('run 2: udpout, earth frame, yaw step -100 deg at 1 s, reboot at 2 s, drop 2.5..3 s, garbage, '
          'stop pose at 3.8 s')
    port = free_udp_port()
    c = Companion('udpin:127.0.0.1:%d' % port)
    log = os.path.join(tmp, 'peer2.jsonl')
    peer = start_peer(python, srt, fps, 'udpout:127.0.0.1:%d' % port, log,
                      ['--duration', '5', '--gimbal-frame', 'earth', '--yaw-turn-at', '1', '--yaw-turn-deg',
                       '-100', '--reboot-at', '2', '--drop-at', '2.5', '--drop-for', '0.5', '--garbage',
                       '--stop-pose-at', '3.8'])
    try:
        c.pump(8)       # the peer exits after 5 s; what it sent is in c.rx
        peer.wait(timeout=10)
    finally:
        if peer.poll() is None:
            peer.terminate()
            peer.wait()
    good = [(t, m) for t, m in c.rx if m.get_type() != 'BAD_DATA']
    check(bool(good), 'the peer sends first on udpout')
    if not good:
        return
    t0 = good[0][0]
    el = lambda t: t - t0  # noqa: E731
    g = [(el(t), m) for t, m in c.of('GIMBAL_DEVICE_ATTITUDE_STATUS')]
    early = [m for t, m in g if 0.2 < t < 0.8]
    late = [m for t, m in g if 1.2 < t < 2.4]
    check(bool(early) and all(m.flags & mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
                              and not m.flags & mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME for _, m in g),
          'earth frame flag')
    if early and late:
        y0, y1 = quat_euler(early[-1].q)[0], quat_euler(late[-1].q)[0]
        print('    earth-frame quaternion yaw: %.3f before the step, %.3f after' % (y0, y1))
        check(abs(angle_diff(y0, 90.0)) < 0.01 and abs(angle_diff(y1, -10.0)) < 0.01,
              'earth frame: quaternion yaw is the absolute yaw, 90 then -10')
        check(abs(angle_diff(math.degrees(late[-1].delta_yaw), -40.0)) < 0.01, 'delta_yaw = vehicle yaw -40')
    att = [(el(t), m) for t, m in c.of('ATTITUDE')]
    before = [m for t, m in att if t < 1.9]
    after = [m for t, m in att if 2.1 < t < 2.45]
    check(bool(before) and bool(after) and before[-1].time_boot_ms > BOOT_MS + 1500
          and after[0].time_boot_ms < 600, 'reboot: time_boot_ms %d -> %d' % (
              before[-1].time_boot_ms if before else -1, after[0].time_boot_ms if after else -1))
    timed = [m for t, m in c.rx if m.get_srcComponent() == 1 and hasattr(m, 'time_boot_ms')]
    k = next((i for i, m in enumerate(timed) if m.time_boot_ms < 1000), None)
    seqs = (timed[k - 1].get_seq(), timed[k].get_seq()) if k else None
    check(bool(seqs) and seqs[0] > 20 and seqs[1] < 10, 'reboot: sequence numbers restart (%s -> %s)'
          % (seqs or (None, None)))
    all_t = sorted(el(t) for t, m in good)
    gap = max((b - a, a) for a, b in zip(all_t, all_t[1:]))
    print('    longest silence %.3f s from %.3f s' % gap)
    check(0.45 < gap[0] < 0.6 and 2.4 < gap[1] < 2.6, 'the dropped link: nothing for ~0.5 s from 2.5 s')
    bad = [m for t, m in c.rx if m.get_type() == 'BAD_DATA']
    check(len(bad) >= 4, 'garbage: %d BAD_DATA seen by pymavlink (receive errors %d)'
          % (len(bad), c.conn.mav.total_receive_errors))
    tail = {m.get_type() for t, m in c.rx if el(t) > 3.9 and m.get_type() != 'BAD_DATA'}
    check(tail == {'HEARTBEAT'}, 'after stop-pose only HEARTBEAT: %s' % sorted(tail))
    recs = read_log(log)
    faults = [r['what'] for r in recs if r['event'] == 'fault']
    check(faults == ['reboot', 'drop_start', 'drop_end', 'stop_pose'], 'log: faults %s' % faults)


def run3(python, srt, fps, tmp):
    print('run 3: srt2tlog.py and --check')
    tlog = os.path.join(tmp, 'flight.tlog')
    out = subprocess.run([python, SRT2TLOG, srt, '--fps', str(fps), '--out', tlog, '--camera-captured',
                          '--start-unix', '1735689600', '--boot-ms', '60000'],
                         capture_output=True, text=True)
    print('    ' + out.stdout.strip())
    check(out.returncode == 0, 'srt2tlog writes')
    chk = subprocess.run([python, SRT2TLOG, '--check', tlog], capture_output=True, text=True)
    print('    ' + chk.stdout.strip())
    check(chk.returncode == 0, 'srt2tlog --check reads it clean')
    log = mavutil.mavlink_connection(tlog, dialect='common')
    msgs = []
    while True:
        m = log.recv_match()
        if m is None:
            break
        msgs.append(m)
    names = [m.get_type() for m in msgs]
    n = names.count('GLOBAL_POSITION_INT')
    check(n == 90 and names.count('ATTITUDE') == 90 and names.count('GIMBAL_DEVICE_ATTITUDE_STATUS') == 90,
          'one GLOBAL_POSITION_INT, ATTITUDE and gimbal status per block')
    check(names.count('HEARTBEAT') == 6 and names.count('SYSTEM_TIME') == 6, 'HEARTBEAT, SYSTEM_TIME 1 Hz')
    cam = [m for m in msgs if m.get_type() == 'CAMERA_IMAGE_CAPTURED']
    check(len(cam) == 1 and cam[0].time_boot_ms == 60000 and cam[0].image_index == 0
          and cam[0].capture_result == 1 and cam[0].time_utc == 1735689600 * 1000000,
          'CAMERA_IMAGE_CAPTURED at block 0')
    gpi = [m for m in msgs if m.get_type() == 'GLOBAL_POSITION_INT']
    check([m.time_boot_ms for m in gpi[:3]] == [60000, 60067, 60133], 'time_boot_ms = B + k/fps*1000')
    lat = [m._timestamp - 1735689600 - (m.time_boot_ms - 60000) / 1000.0 for m in gpi]
    print('    latency: %.1f..%.1f ms' % (min(lat) * 1e3, max(lat) * 1e3))
    check(0.0195 < min(lat) and max(lat) < 0.0405, 'receiver time = T + t_k + 30 +- 10 ms')
    g = [m for m in msgs if m.get_type() == 'GIMBAL_DEVICE_ATTITUDE_STATUS'][0]
    a = [m for m in msgs if m.get_type() == 'ATTITUDE'][0]
    check(abs(angle_diff(quat_euler(g.q)[0] + math.degrees(a.yaw), 90.0)) < 0.01, 'tlog gimbal yaw 90')


def main():
    p = argparse.ArgumentParser(description='Self-check of mav_autopilot.py and srt2tlog.py.')
    p.add_argument('--srt', help='SRT to fly (default: one written here)')
    p.add_argument('--fps', type=float, default=15.0)
    p.add_argument('--keep', help='directory for the logs (default: a temporary one)')
    args = p.parse_args()
    tmp = args.keep or tempfile.mkdtemp(prefix='mavpeer.')
    os.makedirs(tmp, exist_ok=True)
    srt = args.srt
    if not srt:
        srt = os.path.join(tmp, 'hover.srt')
        write_srt(srt, 90, args.fps)
    python = sys.executable
    run1(python, srt, args.fps, tmp)
    run2(python, srt, args.fps, tmp)
    run3(python, srt, args.fps, tmp)
    if FAILS:
        print('mav_peer_selftest: FAIL (%d): %s' % (len(FAILS), '; '.join(FAILS)))
        return 1
    print('mav_peer_selftest: PASS (logs in %s)' % tmp)
    return 0


if __name__ == '__main__':
    sys.exit(main())
