/* rw_config.h - the configuration: one struct, one table of keys.
 *
 * The INI text ("[section]", "key = value", '#' or ';' comments) is parsed
 * from memory here; reading the file is the platform's job. Every key is in
 * one table (name, type, unit, default, range, meaning), which drives the
 * parser, the command-line overrides (--set section.key=value) and the
 * generated reference docs/config.md, so they cannot drift apart.
 */
#ifndef RW_CONFIG_H
#define RW_CONFIG_H

#include <stddef.h>

#include "rw_camera.h"

#define RW_CONFIG_KEYS_MAX 256 /* room in rw_config.explicit_keys */

/* the [flow] method; the numbers are rw_flow.h's RW_FM_* */
enum { RW_FLOW_HS = 0, RW_FLOW_LK = 1, RW_FLOW_HOR_HS = 2, RW_FLOW_HOR_LK = 3 };
/* the [mask] cue */
enum { RW_CUE_AUTO = 0, RW_CUE_COLOUR = 1, RW_CUE_MOTION = 2 };
/* the [fusion] mode */
enum { RW_FUSION_SHARE = 0, RW_FUSION_CURRENT = 1 };
enum { RW_PARITY_NONE = 0, RW_PARITY_EVEN = 1, RW_PARITY_ODD = 2 };
enum { RW_CAPFMT_AUTO = 0, RW_CAPFMT_YUYV, RW_CAPFMT_NV12, RW_CAPFMT_GREY, RW_CAPFMT_MJPEG };

typedef struct {
    /* [input] */
    int max_side;       /* working resolution: longer side at most this, px */
    double fps;         /* 0 = take the source's rate */
    double fps_default; /* used when the source does not know its rate */
    /* [flow] */
    int flow_method; /* RW_FLOW_* */
    double alpha;    /* Horn-Schunck smoothness weight, grey levels */
    int iterations;
    int step;                             /* flow between frame t and t - step; 0 = auto */
    double step_speed_ms, step_target_px; /* auto step: current, its displacement */
    int step_max;
    int texture_px;          /* structure-texture split: box radius, 0 = off, -1 = auto */
    double texture_contrast; /* mean |texture| the gain aims at, 0 = gain 1 */
    int presmooth;           /* 5x5 binomial pre-smoothing of the grey frames */
    int warm_start;
    double beta;          /* second-order (HOR) smoothness weight, grey levels */
    int levels, warps;    /* pyramid levels, warps per level */
    int median;           /* 3x3 median of the flow after each warp */
    double omega;         /* hs: 0 = Jacobi, 1 .. 1.99 = red-black SOR */
    double robust;        /* hs + SOR, warped levels: edge-stopping smoothness */
    double gradient;      /* hs: gradient constancy weight (0 = off) */
    double brightness;    /* hs with gradient: the brightness term's weight */
    double gradient_zeta; /* hs with gradient: its normalisation, grey/px^2 */
    int lk_radius;        /* Lucas-Kanade window radius, px */
    double lk_min_eig;    /* Lucas-Kanade eigenvalue test, (grey/px)^2 */
    double conf_min;      /* the fusion ignores flow with less confidence, 0..1; -1 = auto */
    double conf_texture, conf_residual; /* the confidence's scales */
    /* [mask] */
    double water_hue_min, water_hue_max; /* degrees */
    double water_sat_min;                /* 0..1 */
    double water_val_min;                /* 0..1 */
    double foam_sat_max, foam_val_min;   /* 0..1 */
    double sea_memory_s;                 /* time constant of the persistent sea mask */
    int water_cue;                       /* RW_CUE_* */
    double activity_s;                   /* time constant of the motion cue's activity */
    /* [shore] */
    int canny_low, canny_high;
    int land_side;      /* RW_SIDE_* */
    int shore_interval; /* frames between shoreline updates */
    double structure_m; /* narrower land is not coast (ground plane) */
    int structure_px;   /* the same in the image plane */
    /* [fusion] */
    double speed_min;     /* px per frame: slower flow is noise */
    double flow_memory_s; /* time constant of the flow average fused, 0 = none, -1 = auto */
    double half_angle_deg;
    double window_s;                       /* 0 = whole clip, else sliding window of T s */
    int fusion_mode;                       /* RW_FUSION_* */
    double current_min_ms, current_min_px; /* mode current: the minimum current */
    double evidence_z;                     /* mode current: evidence at likelihood 0.5 */
    double flow_gain;      /* mode current: the flow's sub-pixel gain, divided out */
    double current_step_s; /* mode current: the flow's time base */
    int cell_px;           /* mode current: cell side */
    int current_foam;      /* mode current: foam counts as water */
    double min_watch_s;    /* mode current: watching before a cell has evidence */
    int current_relative;  /* mode current: relative to the water along the shore */
    double rel_exclude_m, rel_reach_m, rel_exclude_px, rel_reach_px;
    double corr_max_s;       /* mode current: longest autocorrelation lag */
    double clip_ms, clip_px; /* mode current: sample bound */
    int margin_px;           /* mode current: no samples this near the frame's edge */
    /* [timex] */
    double timex_reach_m, timex_reach_px; /* gap search along the shore */
    /* [glare] */
    int glare_level;       /* V at which a flickering pixel is glitter */
    double glare_rate_min; /* glint births per pixel per second of a block under glitter */
    int glare_block_px;    /* the blocks' side, working px */
    double glare_warn;     /* share of the sea under glitter that is reported */
    /* [motion] */
    int motion_compensate;    /* remove the camera's global image motion */
    int motion_radius_px;     /* search range between consecutive frames, working px */
    int motion_reanchor_px;   /* shift the likelihood to follow beyond this */
    double motion_water_hp_s; /* water-decided motion: high-pass time constant */
    /* [regions] */
    double threshold;
    int min_area_px;    /* at working resolution */
    double min_aspect;  /* mode current: across-shore over alongshore extent */
    int need_core;      /* mode current: a region must hold a cell at twice evidence_z (-1 auto) */
    double min_area_m2; /* on the ground, with a camera pose */
    int max_regions;
    /* [output] */
    double heatmap_alpha;
    /* [camera] (NAN = not given) */
    int cam_width, cam_height;
    double hfov_deg, fx, fy, cx, cy, k1, k2, p1, p2, k3;
    /* [pose] (NAN = not given) */
    double lat_deg, lon_deg, height_m, yaw_deg, pitch_deg, roll_deg;
    double takeoff_height_m, water_level_m;
    double height_sigma_m, pitch_sigma_deg, yaw_sigma_deg; /* the pose's uncertainty */
    /* [ground] */
    double max_range_m, cell_m;
    int max_cells;          /* 0 = 2 x the working pixels */
    int lut_rows_per_frame; /* rows of a rebuilt table per frame */
    double speed_min_ms;    /* noise floor on the ground, m/s */
    /* [modbus] the link to the base station (docs/modbus.md) */
    char mb_device[256]; /* [modbus] device: serial device or tcp:HOST:PORT, "" = none */
    int mb_baud;         /* RTU bits per second */
    int mb_parity;       /* RW_PARITY_* */
    int mb_data_bits, mb_stop_bits;
    int mb_slave_id;          /* RTU slave address 1..247 */
    int mb_rs485;             /* 1 = RS-485 half-duplex mode (RTS driven) */
    int mb_heat_w, mb_heat_h; /* heatmap grid served */
    double mb_retry_s;        /* re-open a missing or failed device after this */
    /* [mavlink] the link to the autopilot (platform/rw_mavlink.c, docs/mavlink.md) */
    char mav_link[256]; /* serial:DEV:BAUD, udp:HOST:PORT, udpout:HOST:PORT; "" = none */
    int mav_sysid, mav_compid;
    double mav_rate_hz, mav_stale_s, mav_frame_latency_s;
    int mav_gimbal; /* RW_MAV_GIMBAL_* (platform/rw_mavlink.h) */
    double mav_setpoint_sigma_deg, mav_text_gap_s, mav_repeat_s, mav_wait_s;
    /* [alerts] */
    int alert_max;            /* alert slots in the register map */
    int alert_update_frames;  /* frames between region updates during a run */
    double alert_min_area_m2; /* smaller ground regions raise no alert */
    double alert_persist_s;   /* a region must persist this long to raise an alert */
    double alert_clear_s;     /* an alert unseen this long is cleared */
    double alert_match_m;     /* a region within this of an alert is that alert (ground) */
    double alert_match_px;    /* the same in input pixels (no camera pose) */
    /* [live] ripwatch run (platform/rw_live.c, docs/deploy.md) */
    char live_source[256]; /* v4l2:/dev/video0, libcamera:0, file:PATH, - */
    char live_out_dir[256];
    double live_snapshot_s;      /* seconds between snapshots */
    double live_reconnect_max_s; /* longest back-off before reopening a failed camera */
    double live_log_repeat_s;    /* a repeating fault is logged at most once per this */
    /* [v4l2] capture (V4L2; width, height, fps also for libcamera) */
    int cap_width, cap_height; /* 0 = the driver's */
    double cap_fps;            /* 0 = the driver's */
    int cap_format;            /* RW_CAPFMT_* */
    int cap_buffers;
    double cap_timeout_s; /* no frame for this long = stalled */
    /* [run] how the frame loop runs (not in rips.json: no output depends on it) */
    int threads;            /* worker threads of the frame loop, 0 = the processors online */
    int calibrate;          /* run: time candidate working sizes unless max_side is set */
    int calibrate_max_side; /* ... the largest tried */
    double calibrate_fps;   /* ... the frame rate to keep up with, 0 = the input's */
    double calibrate_load;  /* ... the share of the frame interval a frame may take */
    /* not keys: set by the program */
    int ground_mode; /* 1 = a lookup table will be used */
    /* a bit per key (the table's order): set by the text or --set, not by
     * rw_config_defaults (rw_config_explicit reads it) */
    unsigned char explicit_keys[(RW_CONFIG_KEYS_MAX + 7) / 8];
} rw_config;

/* Camera and pose from the configuration, for a frame of width x height
 * (the video's size wins; a [camera] width/height that disagrees is an
 * error reported in err). Returns RW_OK, RW_EKEY when a needed key is
 * missing (err says which), RW_ESIZE on a size mismatch. */
int rw_config_camera(const rw_config *c, int width, int height, rw_intrinsics *in, rw_pose *pose,
                     char *err, size_t errlen);
/* 1 when [pose] gives a complete pose (lat, lon, height, yaw, pitch). */
int rw_config_has_pose(const rw_config *c);

void rw_config_defaults(rw_config *c);

/* Parse INI text into c (on top of what c holds). name is used in messages.
 * On error returns RW_ESYNTAX / RW_EKEY / RW_ERANGE and writes one line
 * "name:line: message" into err. */
int rw_config_parse(rw_config *c, const char *text, size_t len, const char *name, char *err,
                    size_t errlen);

/* Set one key from text, e.g. ("flow", "alpha", "12"). err gets "message". */
int rw_config_set(rw_config *c, const char *section, const char *key, const char *value, char *err,
                  size_t errlen);

/* "section.key=value" (command line). */
int rw_config_set_arg(rw_config *c, const char *arg, char *err, size_t errlen);

/* 1 when the key was set in c by rw_config_set (the text, --set), 0 when it
 * holds its default (or is no key). */
int rw_config_explicit(const rw_config *c, const char *section, const char *key);

/* Cross-key checks (e.g. canny_low <= canny_high). */
int rw_config_validate(const rw_config *c, char *err, size_t errlen);

/* The key reference as Markdown (docs/config.md). Returns bytes needed
 * (excluding the NUL); writes at most len bytes. */
size_t rw_config_markdown(char *buf, size_t len);

/* The effective values as a JSON object (no newline), for rips.json. */
size_t rw_config_json(const rw_config *c, char *buf, size_t len);

/* The texture frame's box radius (flow.texture_px; -1 = auto: 4 in fusion
 * mode current with evidence relative to the water along the shore,
 * `relative` being fusion.relative as resolved, else 2). */
int rw_config_texture_px(const rw_config *c, int relative);

/* The streaming flow's gain at sub-pixel motion (fusion.flow_gain; -1 =
 * auto: measured for the texture frame's radius, texture_px as resolved). */
double rw_config_flow_gain(const rw_config *c, int texture_px);

/* The step of the flow. [fusion] mode current: step_s of frames (1 .. 60),
 * whatever [flow] step says. Mode share, the automatic [flow] step (step =
 * 0): the smallest step over which a
 * current of step_speed_ms moves step_target_px working pixels, given the
 * ground sample distance gsd_m (metres per working pixel, the coarser
 * direction at the image centre; <= 0 = unknown: 2) and the frame rate;
 * at most step_max. A step already set (> 0) is returned as it is. */
int rw_config_auto_step(const rw_config *c, double gsd_m, double fps);
/* The automatic flow memory (flow_memory_s = -1): when a current of
 * step_speed_ms moves less than speed_min px per frame, gsd_m /
 * step_speed_ms seconds (at most 2), else 0; 0 without a gsd. A memory
 * already set (>= 0) is returned as it is. */
double rw_config_auto_memory(const rw_config *c, double gsd_m, double fps);

#endif
