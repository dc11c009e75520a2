/* rw_modbus.h - the Modbus server of ripwatch (RTU on a serial device, or
 * TCP), in its own thread, through libmodbus. The register map and every
 * protocol rule are in the core (rw_regmap.h, docs/modbus.md); this module
 * opens and re-opens the link, receives, validates with rw_regmap_check and
 * answers.
 *
 * Hand-over: the frame loop fills its own snapshot and calls
 * rw_modbus_publish(), which copies it into the loop's back buffer and, under
 * a mutex held for a pointer swap only, exchanges it with the middle buffer
 * (a triple buffer). The server swaps the middle buffer with its front one
 * before answering a request. Neither side ever waits for the other's work:
 * a slow or stuck link cannot slow detection, and every answer comes from
 * one consistent snapshot.
 *
 * Settings written by a client (holding registers) are validated in the
 * server thread and handed back the same way: rw_modbus_take_settings()
 * returns the new values once, and the frame loop applies them at the next
 * frame.
 *
 * A missing, unplugged or failing serial device (or a TCP port that cannot
 * be bound) is reported on stderr once per change and in the status
 * registers, and re-opened every retry_s; it is never fatal.
 */
#ifndef RW_MODBUS_H
#define RW_MODBUS_H

#include <signal.h>
#include <stddef.h>

#include "rw_pipeline.h"
#include "rw_regmap.h"

typedef struct rw_modbus rw_modbus;

typedef struct {
    const char *spec; /* "/dev/ttyUSB0" (RTU) or "tcp:HOST:PORT" */
    int baud;
    char parity; /* 'N', 'E', 'O' */
    int data_bits, stop_bits;
    int slave; /* RTU address 1..247 */
    int rs485; /* 1 = RS-485 half-duplex mode */
    double retry_s;
    int max_alerts, heat_w, heat_h;
    rw_regmap_limits limits;
    rw_regmap_settings settings; /* initial holding registers */
} rw_modbus_params;

/* Parse "tcp:HOST:PORT" (host may be [v6]); returns 1 for TCP, 0 for a
 * serial device, RW_EINVAL with a message for a malformed TCP spec. */
int rw_modbus_parse_spec(const char *spec, char *host, size_t hostlen, int *port, char *err,
                         size_t errlen);

/* Start the server thread. Fails (RW_EINVAL, message in err) only for bad
 * parameters; a device that cannot be opened yet is retried. */
int rw_modbus_start(rw_modbus **out, const rw_modbus_params *p, char *err, size_t errlen);

/* Hand a new snapshot over (frame loop; copies, never blocks on the link). */
void rw_modbus_publish(rw_modbus *m, const rw_regmap_snapshot *s);

/* 1 and *out = the holding registers when a client wrote accepted new
 * values since the last call, else 0. */
int rw_modbus_take_settings(rw_modbus *m, rw_regmap_settings *out);

/* The link as the server sees it (for messages). */
void rw_modbus_link(rw_modbus *m, rw_regmap_link *out);

/* Stop the thread, close the link, free. NULL is fine. */
void rw_modbus_stop(rw_modbus *m);

/* ---- The feed: from the pipeline to the server (rw_modbus_feed.c) --------
 * What a ripwatch run does with the link, so the program's main stays small:
 * start the server from the configuration; before each frame apply settings
 * a client wrote (to the pipeline and the run's alert feed); after each
 * frame publish the status and, when the alert feed updated (every
 * [alerts] update_frames frames: rw_alertfeed.h), its alerts and the
 * likelihood downsampled; when a lookup table comes into use, the ground
 * block; at the end publish the final state and keep
 * serving it. */
typedef struct rw_modbus_feed rw_modbus_feed;
struct rw_alertfeed;

/* spec: --modbus argument. p: the pipeline of the run (its configuration
 * gives the link and the setting ranges); af: the run's alerts, which the
 * feed publishes (it must outlive the feed). */
int rw_modbus_feed_start(rw_modbus_feed **out, const char *spec, const rw_pipeline *p,
                         struct rw_alertfeed *af, char *err, size_t errlen);
/* Before pushing a frame: apply newly written settings to p. */
void rw_modbus_feed_before_frame(rw_modbus_feed *f, rw_pipeline *p);
/* After a frame was pushed; updated: the alert feed updated after it. */
void rw_modbus_feed_after_frame(rw_modbus_feed *f, rw_pipeline *p, int updated);
/* After the alert feed's last update and rw_pipeline_finish: the final
 * alerts and heatmap; state is RW_STATE_FINISHED or RW_STATE_ERROR. */
void rw_modbus_feed_final(rw_modbus_feed *f, const rw_pipeline *p, int state);
/* The pose's state (RW_POSE_*) and, for a live pose, its age in seconds
 * (NAN: none), published with the next status. Nothing when f is NULL. */
void rw_modbus_feed_set_pose(rw_modbus_feed *f, int pose, double age_s);
/* The ground block (docs/modbus.md) from p's lookup table in use: the
 * drone's position and the camera's angles from the table's pose, the
 * heatmap grid's footprint grounded by the table's camera
 * (rw_regmap_footprint, rw_lut_work_to_geo); all 0 without a table.
 * rw_modbus_feed_start calls it; call it again whenever another table
 * comes into use. Published with the next status. Nothing when f is NULL. */
void rw_modbus_feed_set_ground(rw_modbus_feed *f, const rw_pipeline *p);
/* known = 0: the table's position is held (a flight log or link without
 * a fix); the ground block is then all 0 until it is known again. */
void rw_modbus_feed_set_position_known(rw_modbus_feed *f, int known);
/* Keep serving the final state for hold_s seconds (< 0: until *stop);
 * settings written meanwhile are applied to p's configuration and counted. */
void rw_modbus_feed_hold(rw_modbus_feed *f, rw_pipeline *p, double hold_s,
                         volatile sig_atomic_t *stop);
void rw_modbus_feed_stop(rw_modbus_feed *f);

#endif
