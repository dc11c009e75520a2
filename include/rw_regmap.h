/* rw_regmap.h - the Modbus register map of ripwatch (docs/modbus.md), as
 * portable code: the snapshot the frame loop hands over, the register image
 * built from it, the validation of every request (function, addresses,
 * quantities, setting values) and the decoding a client needs. No libmodbus
 * here: platform/rw_modbus.c moves bytes, this module decides what they
 * mean, so the protocol rules are unit-tested without a link.
 *
 * Words are 16-bit registers; 32-bit values take two registers, high word
 * first (the usual Modbus order). Addresses are 0-based protocol addresses.
 *
 * Input registers (function 04, read only):
 *   status      RW_IR_STATUS .. +RW_IR_STATUS_LEN
 *   ground      RW_IR_GROUND .. +RW_IR_GROUND_LEN: the drone's position, the
 *               camera's angles and four ground points of the heatmap grid
 *   alerts      RW_IR_ALERTS + slot * RW_ALERT_STRIDE, slot < max alerts
 *   heatmap     RW_IR_HEAT header, data from RW_IR_HEAT_DATA, two cells a
 *               register (even cell in the high byte), row-major
 * Holding registers (functions 03, 06, 16): the settings RW_HR_*.
 * A read must lie inside one block; anything else is an exception.
 */
#ifndef RW_REGMAP_H
#define RW_REGMAP_H

#include <stddef.h>
#include <stdint.h>

#include "rw_alerts.h"

#define RW_REGMAP_VERSION 1

/* Modbus exception codes (the standard's numbers), and RW_MB_NO_REPLY: the
 * frame is not a request (function codes 0x80..0xFF are those of exception
 * answers) and gets no answer, since its exception answer, function +
 * 0x80, does not fit a byte (libmodbus would send function - 0x80: the
 * code of another, valid function). */
enum {
    RW_MB_NO_REPLY = -1,
    RW_MB_EX_NONE = 0,
    RW_MB_EX_ILLEGAL_FUNCTION = 1,
    RW_MB_EX_ILLEGAL_ADDRESS = 2,
    RW_MB_EX_ILLEGAL_VALUE = 3,
};

/* Modbus limits (the standard's numbers). */
#define RW_MB_MAX_READ 125
#define RW_MB_MAX_WRITE 123

/* Status block (input registers). */
enum {
    RW_IR_STATUS = 0,
    RW_IR_VERSION = 0,           /* RW_REGMAP_VERSION */
    RW_IR_STATE = 1,             /* RW_STATE_* */
    RW_IR_UPTIME = 2,            /* u32 s since ripwatch started */
    RW_IR_FRAMES = 4,            /* u32 frames processed */
    RW_IR_DROPPED = 6,           /* u32 frames dropped */
    RW_IR_FPS = 8,               /* u16 processing frames per second x 100 */
    RW_IR_ACTIVE = 9,            /* u16 active (raised) alerts, may exceed the slots */
    RW_IR_SEQ = 10,              /* u16 changes whenever any alert or the heatmap changes */
    RW_IR_HEAT_SEQ_MIRROR = 11,  /* u16 the heatmap's own sequence number */
    RW_IR_STREAM_TIME = 12,      /* u32 stream time of the last frame, 0.1 s */
    RW_IR_START_UNIX = 14,       /* u32 wall-clock start, s since 1970 (UTC) */
    RW_IR_COORDS = 16,           /* 1 = positions are WGS84 lat/lon, 0 = no camera pose */
    RW_IR_SETTINGS_GEN = 17,     /* u16 settings writes applied so far */
    RW_IR_LINK_STATE = 18,       /* RW_LINK_* (this link as the server sees it) */
    RW_IR_LINK_BAD = 19,         /* u16 bad frames received (CRC, truncated, garbage), wraps */
    RW_IR_LINK_REOPENS = 20,     /* u16 times the device was (re)opened, wraps */
    RW_IR_REQUESTS = 21,         /* u16 requests answered, wraps */
    RW_IR_ALERT_SLOTS = 22,      /* u16 alert slots (configured maximum) */
    RW_IR_ALERT_STRIDE_REG = 23, /* u16 registers per alert slot */
    RW_IR_ALERT_BASE_REG = 24,   /* u16 address of slot 0 */
    RW_IR_HEAT_BASE_REG = 25,    /* u16 address of the heatmap header */
    RW_IR_HEAT_W_MIRROR = 26,
    RW_IR_HEAT_H_MIRROR = 27,
    RW_IR_LISTED = 28, /* u16 slots in use (ids in slots 0 .. listed-1) */
    RW_IR_POSE = 29, /* u16 RW_POSE_*: where the camera pose comes from, and whether it is fresh */
    RW_IR_POSE_AGE = 30, /* u16 age of a live pose, 0.1 s (saturated; 0 without a live pose) */
    RW_IR_GROUND_BASE_REG = 31, /* u16 address of the ground block (0: a server without one) */
    RW_IR_GLARE = 32, /* u16 share of the sea in view under sun glitter, 0.1 % (0 .. 1000) */
    RW_IR_STATUS_LEN = 33,
};

/* Ground block: where the drone is and where the heatmap grid lies on the
 * ground (docs/modbus.md). Point k (0 top-left, 1 top-right, 2
 * bottom-right, 3 bottom-left) starts at RW_GR_POINTS + k * RW_GR_PT_STRIDE. */
enum {
    RW_IR_GROUND = 40,
    RW_GR_SEQ = 0,     /* u16 changes whenever any other register of the block changes */
    RW_GR_FLAGS = 1,   /* RW_GR_FLAG_* */
    RW_GR_LAT = 2,     /* i32 drone latitude, 1e-7 degree */
    RW_GR_LON = 4,     /* i32 drone longitude, 1e-7 degree */
    RW_GR_HEIGHT = 6,  /* u16 camera height above the water, 0.1 m */
    RW_GR_HEADING = 7, /* u16 optical axis, 0.1 degree clockwise from true north (0..3599) */
    RW_GR_PITCH = 8,   /* i16 optical axis above the horizon, 0.1 degree (-900 = nadir) */
    RW_GR_POINTS = 10,
    RW_GR_PT_U = 0,   /* u16 grid column x 100 (0..W x 100) */
    RW_GR_PT_V = 1,   /* u16 grid row x 100 (0..H x 100) */
    RW_GR_PT_LAT = 2, /* i32 1e-7 degree */
    RW_GR_PT_LON = 4, /* i32 1e-7 degree */
    RW_GR_PT_STRIDE = 6,
    RW_IR_GROUND_LEN = RW_GR_POINTS + 4 * RW_GR_PT_STRIDE, /* 34: addresses 40..73 */
};
#define RW_GR_FLAG_DRONE 1     /* the drone's position and the camera's angles are valid */
#define RW_GR_FLAG_FOOTPRINT 2 /* the four points are valid */

/* One alert slot (offsets from its base). */
enum {
    RW_AL_ID = 0,       /* u16, 0 = empty slot */
    RW_AL_FLAGS = 1,    /* bit 0 seen by the last update, bit 1 position is lat/lon */
    RW_AL_LAT = 2,      /* i32 1e-7 degree */
    RW_AL_LON = 4,      /* i32 1e-7 degree */
    RW_AL_AREA = 6,     /* u32 m^2 (input pixels without a pose) */
    RW_AL_PEAK = 8,     /* u16 peak likelihood, 1/1000 */
    RW_AL_MEAN = 9,     /* u16 mean likelihood, 1/1000 */
    RW_AL_SPEED = 10,   /* u16 mean offshore current, cm/s */
    RW_AL_HEADING = 11, /* u16 its heading, 0.1 degree clockwise from north */
    RW_AL_FIRST = 12,   /* u32 first seen, stream time 0.1 s */
    RW_AL_LAST = 14,    /* u32 last seen, stream time 0.1 s */
    RW_AL_CONF = 16,    /* u16 confidence, percent */
    RW_AL_REV = 17,     /* u16 revision: changes when the alert changes */
    RW_AL_EVIDENCE =
        18, /* u16 evidence, 1/100 standard error ([fusion] mode current; 0 in share) */
    RW_AL_SPEED_SD = 19, /* u16 uncertainty of the offshore current (1 sigma), cm/s (0: unknown) */
    RW_ALERT_STRIDE = 20,
};
#define RW_AL_FLAG_SEEN 1
#define RW_AL_FLAG_GEO 2

#define RW_IR_ALERTS 100
#define RW_REGMAP_MAX_ALERTS 32

/* Heatmap block. */
enum {
    RW_IR_HEAT = 1000,
    RW_HT_SEQ = 0,    /* u16 heatmap sequence number */
    RW_HT_W = 1,      /* u16 grid width */
    RW_HT_H = 2,      /* u16 grid height */
    RW_HT_TIME = 3,   /* u32 stream time of the likelihood, 0.1 s */
    RW_HT_FRAMES = 5, /* u16 frames in the likelihood (saturated) */
    RW_HT_HEADER = 8,
    RW_IR_HEAT_DATA = RW_IR_HEAT + RW_HT_HEADER,
};
#define RW_REGMAP_MAX_CELLS 65536 /* 256 x 256 */

/* Holding registers: the settings. */
enum {
    RW_HR_THRESHOLD = 0,  /* likelihood threshold of regions, 1/1000 */
    RW_HR_WINDOW = 1,     /* likelihood window, 0.1 s (0 = whole run) */
    RW_HR_MIN_AREA = 2,   /* smallest region, working pixels */
    RW_HR_PERSIST = 3,    /* alert persistence, 0.1 s */
    RW_HR_CLEAR = 4,      /* alert clear time (hysteresis), 0.1 s */
    RW_HR_ALERT_AREA = 5, /* smallest region that raises an alert, m^2 (with a pose) */
    RW_HR_COUNT = 6,
};

enum {
    RW_STATE_STARTING = 0,
    RW_STATE_RUNNING = 1,
    RW_STATE_NO_CAMERA = 2,
    RW_STATE_NO_POSE = 3, /* running, image plane only: alerts have no position */
    RW_STATE_ERROR = 4,   /* the input failed; the last state is held */
    RW_STATE_FINISHED = 5 /* replay ended; the final state is held */
};

enum {
    RW_POSE_FIXED = 0, /* configuration, lookup table, flight log, or none (RW_IR_COORDS) */
    RW_POSE_LIVE = 1,  /* from the autopilot (MAVLink), fresh */
    RW_POSE_STALE =
        2, /* from the autopilot, older than [mavlink] stale_s: alerts carry no position */
};

enum {
    RW_LINK_OK = 0,
    RW_LINK_DOWN = 1,  /* device missing or failed; being re-opened */
    RW_LINK_NOISY = 2, /* bad frames in the last few seconds */
};

typedef struct {
    uint16_t id, flags;
    int32_t lat_e7, lon_e7;
    uint32_t area;
    uint16_t peak_pm, mean_pm, speed_cms, heading_dd;
    uint32_t first_ds, last_ds;
    uint16_t conf_pct, rev;
    uint16_t evidence_c, speed_sd_cms;
} rw_regmap_alert;

/* One ground point of the heatmap grid. */
typedef struct {
    double u, v;             /* grid units: column 0..W, row 0..H (the grid's corners) */
    double lat_deg, lon_deg; /* WGS84, on the water */
} rw_regmap_gpoint;

/* The ground block in client units. What a flag does not cover is 0. */
typedef struct {
    uint16_t seq;   /* RW_GR_SEQ (kept by rw_regmap_set_ground; ignored there) */
    uint16_t flags; /* RW_GR_FLAG_* */
    double lat_deg, lon_deg;
    double height_m;        /* camera above the water */
    double heading_deg;     /* optical axis, clockwise from true north, 0..360 */
    double pitch_deg;       /* optical axis above the horizon, -90 = nadir */
    rw_regmap_gpoint pt[4]; /* top-left, top-right, bottom-right, bottom-left */
} rw_regmap_ground;

typedef struct {
    uint16_t state;
    uint32_t uptime_s, frames, dropped;
    uint16_t fps_x100;
    uint16_t active;
    uint16_t seq, heat_seq;
    uint32_t stream_ds, start_unix;
    uint16_t coords;
    uint16_t settings_gen;
    uint16_t pose, pose_age_ds; /* RW_POSE_*, age of a live pose in 0.1 s */
    uint16_t glare_pm;          /* the sea under sun glitter, 0.1 % */
    int max_alerts;             /* slots, 1..RW_REGMAP_MAX_ALERTS */
    int n_alerts;               /* listed */
    rw_regmap_alert alert[RW_REGMAP_MAX_ALERTS];
    rw_regmap_ground ground; /* as quantised into the registers */
    int heat_w, heat_h;
    uint32_t heat_ds;
    uint16_t heat_frames;
    uint8_t heat[RW_REGMAP_MAX_CELLS];
} rw_regmap_snapshot;

/* What the server knows about its link. */
typedef struct {
    uint16_t state, bad, reopens, requests;
} rw_regmap_link;

/* Value limits of the settings (inclusive). */
typedef struct {
    uint16_t min[RW_HR_COUNT], max[RW_HR_COUNT];
} rw_regmap_limits;

/* A parsed, validated request. */
typedef struct {
    int fc;
    int addr, nb;
    int write; /* 1: values[0..nb) go to holding addr.. */
    uint16_t values[RW_MB_MAX_WRITE];
} rw_regmap_req;

/* Empty snapshot for a geometry (max_alerts slots, gw x gh grid). */
int rw_regmap_init(rw_regmap_snapshot *s, int max_alerts, int gw, int gh);
/* Copy the used part of src (the grid up to w*h cells). */
void rw_regmap_copy(rw_regmap_snapshot *dst, const rw_regmap_snapshot *src);

/* Quantise an alert (rounded, saturated; lat/lon 0 without a position). */
void rw_regmap_alert_from(const rw_alert *a, rw_regmap_alert *out);
/* The listed alerts and the active count; bumps seq when the alert
 * registers change. */
void rw_regmap_set_alerts(rw_regmap_snapshot *s, const rw_alert *const *list, int n, int active);
/* A new likelihood grid (gw x gh as at init); bumps heat_seq and seq when
 * the cells change. */
void rw_regmap_set_heatmap(rw_regmap_snapshot *s, const uint8_t *grid, uint32_t stream_ds,
                           long frames);

/* The ground block's content (g->seq is ignored): quantised, rounded and
 * saturated as the registers hold it (the parts its flags do not cover
 * zeroed); bumps s->ground.seq when a register changes. */
void rw_regmap_set_ground(rw_regmap_snapshot *s, const rw_regmap_ground *g);

/* Grid coordinates (u, v) of a gw x gh grid over a w x h working plane ->
 * working-pixel coordinates (x, y) = (u w / gw, v h / gh), the mapping
 * rw_regmap_downsample uses: pixel edges, (0, 0) the top-left corner of
 * pixel (0, 0), (w, h) the bottom-right corner of the last; cell (i, j)
 * covers [i, i+1) x [j, j+1) in grid units. */
void rw_regmap_grid_to_work(int w, int h, int gw, int gh, double u, double v, double *x, double *y);

/* Ground position of working-pixel coordinates (x, y) (as
 * rw_regmap_grid_to_work gives them): 1 and lat/lon when the point is on
 * the ground, 0 when it is not (sky, beyond the table's range). */
typedef int (*rw_regmap_ground_fn)(void *ctx, double x, double y, double *lat_deg, double *lon_deg);

/* The four footprint points of a gw x gh grid over a w x h working plane
 * (docs/modbus.md): of the grid lines v = j (j = 0..gh) whose both ends (u
 * = 0 and u = gw) are on the ground, the top points are the ends of the
 * first (smallest j), the bottom points those of the last: the grid's
 * corners when all four are on the ground. Returns 1 and pt[0..3]
 * (top-left, top-right, bottom-right, bottom-left), or 0 when fewer than
 * two lines qualify. */
int rw_regmap_footprint(int w, int h, int gw, int gh, rw_regmap_ground_fn ground, void *ctx,
                        rw_regmap_gpoint pt[4]);

/* Area average of a w x h 8-bit plane onto gw x gh cells: cell (i, j) is the
 * exact mean over the source area [i w/gw, (i+1) w/gw) x [j h/gh, (j+1) h/gh)
 * (partial pixels weighted by their overlap), rounded half up; integer
 * arithmetic, one division per cell. */
void rw_regmap_downsample(const uint8_t *src, int w, int h, uint8_t *grid, int gw, int gh);

/* Input registers the image needs (highest address + 1). */
int rw_regmap_ir_count(int max_alerts, int gw, int gh);
/* Fill the input-register image ir[0..n) (n >= rw_regmap_ir_count). */
void rw_regmap_build(const rw_regmap_snapshot *s, const rw_regmap_link *link, uint16_t *ir, int n);

/* Settings <-> holding registers. */
typedef struct {
    uint16_t v[RW_HR_COUNT];
} rw_regmap_settings;

/* Validate one request PDU (function code and data, no address or CRC):
 * returns RW_MB_EX_NONE and fills req, the exception code to answer, or
 * RW_MB_NO_REPLY (function code 0x80..0xFF: not answered).
 * max_alerts / gw / gh give the block sizes, lim the setting ranges.
 * Function 0x11 (report server id) is accepted (answered by the transport). */
int rw_regmap_check(const uint8_t *pdu, int len, int max_alerts, int gw, int gh,
                    const rw_regmap_limits *lim, rw_regmap_req *req);

/* Modbus TCP: 1 when a received ADU (adu[0..len), MBAP header first) is a
 * Modbus frame: protocol id 0 (the standard's only value for Modbus).
 * libmodbus does not look at it, and echoes it in the answer to a write of
 * one register. */
int rw_regmap_tcp_frame_ok(const uint8_t *adu, int len);

/* Client side: decode what was read. */
void rw_regmap_decode_alert(const uint16_t *regs, rw_regmap_alert *out);
/* Status block (RW_IR_STATUS_LEN registers) into the status fields of out
 * (including max_alerts, n_alerts, heat_w/h) and link (may be NULL). */
void rw_regmap_decode_status(const uint16_t *regs, rw_regmap_snapshot *out, rw_regmap_link *link);
void rw_regmap_unpack_heat(const uint16_t *regs, int cells, uint8_t *out);
/* Ground block (RW_IR_GROUND_LEN registers from RW_IR_GROUND) into g, in
 * degrees, metres and grid units. */
void rw_regmap_decode_ground(const uint16_t *regs, rw_regmap_ground *g);

static inline uint32_t rw_regmap_u32(const uint16_t *r)
{
    return ((uint32_t)r[0] << 16) | r[1];
}

#endif
