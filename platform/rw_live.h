/* rw_live.h - `ripwatch run`: live mode on the companion computer.
 *
 * Frames from a camera (v4l2:/dev/videoN, libcamera:N), a Y4M stream on
 * standard input (-) or a file run through the core pipeline with a
 * sliding likelihood window ([fusion] window_s); snapshots of the outputs
 * (likelihood.pgm, heatmap.png, rips.json, rips.geojson, and status.json:
 * frames, drops, reconnects, the source's state) are written atomically to
 * the output directory every [live] snapshot_s and when it stops.
 *
 * Faults: a camera that fails (unplugged, I/O error, stalled) is logged
 * once (rate-limited while it repeats), closed and reopened with back-off
 * (0.5 s doubling to [live] reconnect_max_s); the window is kept, and a
 * camera that comes back at another size rebuilds the pipeline.
 * Signals: SIGTERM / SIGINT stop after the frame in hand and write a last
 * snapshot; SIGHUP re-reads the configuration (file and the same command
 * line): a bad one is refused and the old one kept; region, output and
 * [live] timing keys apply in place, anything else rebuilds the pipeline
 * (the window restarts, and the log says so).
 * systemd: READY=1, RELOADING=1, STOPPING=1, STATUS=..., and WATCHDOG=1 at
 * half the WatchdogSec period (rw_sdnotify.h). */
#ifndef RW_LIVE_H
#define RW_LIVE_H

/* argv: the arguments after "run". Returns the exit status: 0 stopped
 * cleanly (signal, --duration, end of a stream), 1 bad input or device, 2
 * bad usage or configuration (an output directory that cannot be created
 * or written, found before the first frame), 4 the last snapshot could not
 * be written. The last status.json says "state": "ended" (the stream or
 * file came to its end, or failed) or "stopped" (signal, --duration,
 * --max-frames), and "reason" why. */
int rw_cmd_run(int argc, char **argv);

/* Seconds to wait before reopening after `attempt` consecutive failures
 * (0, 1, 2, ...): 0.5 * 2^attempt, at most max_s. */
double rw_live_backoff(int attempt, double max_s);

#endif
