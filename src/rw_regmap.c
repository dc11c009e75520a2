/* rw_regmap.c - the Modbus register map: image, validation, decoding
 * (see rw_regmap.h and docs/modbus.md). */
#include "rw_regmap.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"

int rw_regmap_init(rw_regmap_snapshot *s, int max_alerts, int gw, int gh)
{
    if (max_alerts < 1 || max_alerts > RW_REGMAP_MAX_ALERTS || gw < 1 || gh < 1 ||
        (long)gw * gh > RW_REGMAP_MAX_CELLS)
        return RW_EINVAL;
    memset(s, 0, offsetof(rw_regmap_snapshot, heat));
    s->max_alerts = max_alerts;
    s->heat_w = gw;
    s->heat_h = gh;
    memset(s->heat, 0, (size_t)gw * gh);
    return RW_OK;
}

void rw_regmap_copy(rw_regmap_snapshot *dst, const rw_regmap_snapshot *src)
{
    memcpy(dst, src, offsetof(rw_regmap_snapshot, heat));
    memcpy(dst->heat, src->heat, (size_t)src->heat_w * src->heat_h);
}

static uint32_t sat_u32(double v)
{
    if (!(v > 0))
        return 0;
    return v >= 4294967295.0 ? 4294967295u : (uint32_t)(v + 0.5);
}

static uint16_t sat_u16(double v)
{
    if (!(v > 0))
        return 0;
    return v >= 65535.0 ? 65535 : (uint16_t)(v + 0.5);
}

static int32_t deg_e7(double d)
{
    double v = floor(d * 1e7 + 0.5);
    if (v > 2147483647.0)
        return INT32_MAX;
    if (v < -2147483648.0)
        return INT32_MIN;
    return (int32_t)v;
}

static void put32(uint16_t *r, uint32_t v)
{
    r[0] = (uint16_t)(v >> 16);
    r[1] = (uint16_t)(v & 0xFFFF);
}

static int16_t sat_i16(double v)
{
    double r = floor(v + 0.5);
    if (!(r > -32768.0))
        return isnan(v) ? 0 : -32768;
    return r >= 32767.0 ? 32767 : (int16_t)r;
}

/* 0.1 degree, 0..3599 (359.97 rounds to 0) */
static uint16_t heading_dd(double deg)
{
    double h = fmod(deg, 360.0); /* NaN stays NaN: 0 */
    if (h < 0)
        h += 360;
    uint16_t hd = sat_u16(h * 10);
    return hd >= 3600 ? 0 : hd;
}

void rw_regmap_alert_from(const rw_alert *a, rw_regmap_alert *o)
{
    memset(o, 0, sizeof *o);
    o->id = a->id;
    int geo = a->obs.has_geo && !a->obs.stale;
    o->flags = (uint16_t)((a->seen ? RW_AL_FLAG_SEEN : 0) | (geo ? RW_AL_FLAG_GEO : 0));
    if (geo) {
        o->lat_e7 = deg_e7(a->obs.lat_deg);
        o->lon_e7 = deg_e7(a->obs.lon_deg);
    }
    o->area = sat_u32(a->obs.area);
    o->peak_pm = sat_u16(a->obs.peak_l * 1000);
    o->mean_pm = sat_u16(a->obs.mean_l * 1000);
    o->speed_cms = sat_u16(a->obs.speed_m_s * 100);
    o->heading_dd = heading_dd(a->obs.heading_deg);
    o->first_ds = sat_u32(a->first_seen_s * 10);
    o->last_ds = sat_u32(a->last_seen_s * 10);
    o->conf_pct = sat_u16(a->confidence * 100);
    o->rev = a->rev;
    o->evidence_c = sat_u16(a->obs.evidence * 100);
    o->speed_sd_cms = sat_u16(a->obs.speed_sigma_m_s * 100);
}

void rw_regmap_set_alerts(rw_regmap_snapshot *s, const rw_alert *const *list, int n, int active)
{
    rw_regmap_alert q[RW_REGMAP_MAX_ALERTS];
    if (n > s->max_alerts)
        n = s->max_alerts;
    if (n < 0)
        n = 0;
    memset(q, 0, sizeof q);
    for (int i = 0; i < n; i++)
        rw_regmap_alert_from(list[i], &q[i]);
    uint16_t act = sat_u16(active);
    if (n != s->n_alerts || act != s->active ||
        memcmp(q, s->alert, sizeof q[0] * (size_t)s->max_alerts) != 0)
        s->seq++;
    memcpy(s->alert, q, sizeof q);
    s->n_alerts = n;
    s->active = act;
}

void rw_regmap_set_heatmap(rw_regmap_snapshot *s, const uint8_t *grid, uint32_t stream_ds,
                           long frames)
{
    size_t nc = (size_t)s->heat_w * s->heat_h;
    if (memcmp(s->heat, grid, nc) != 0) {
        memcpy(s->heat, grid, nc);
        s->heat_seq++;
        s->seq++;
    }
    s->heat_ds = stream_ds;
    s->heat_frames = sat_u16((double)frames);
}

/* The ground block's registers r[0..RW_IR_GROUND_LEN) (seq excluded) of g. */
static void encode_ground(const rw_regmap_ground *g, uint16_t *r)
{
    memset(r, 0, sizeof *r * RW_IR_GROUND_LEN);
    uint16_t fl = g->flags & (RW_GR_FLAG_DRONE | RW_GR_FLAG_FOOTPRINT);
    r[RW_GR_FLAGS] = fl;
    if (fl & RW_GR_FLAG_DRONE) {
        put32(r + RW_GR_LAT, (uint32_t)deg_e7(g->lat_deg));
        put32(r + RW_GR_LON, (uint32_t)deg_e7(g->lon_deg));
        r[RW_GR_HEIGHT] = sat_u16(g->height_m * 10);
        r[RW_GR_HEADING] = heading_dd(g->heading_deg);
        r[RW_GR_PITCH] = (uint16_t)sat_i16(g->pitch_deg * 10);
    }
    if (fl & RW_GR_FLAG_FOOTPRINT)
        for (int k = 0; k < 4; k++) {
            uint16_t *q = r + RW_GR_POINTS + k * RW_GR_PT_STRIDE;
            q[RW_GR_PT_U] = sat_u16(g->pt[k].u * 100);
            q[RW_GR_PT_V] = sat_u16(g->pt[k].v * 100);
            put32(q + RW_GR_PT_LAT, (uint32_t)deg_e7(g->pt[k].lat_deg));
            put32(q + RW_GR_PT_LON, (uint32_t)deg_e7(g->pt[k].lon_deg));
        }
}

void rw_regmap_decode_ground(const uint16_t *r, rw_regmap_ground *g)
{
    memset(g, 0, sizeof *g);
    g->seq = r[RW_GR_SEQ];
    g->flags = r[RW_GR_FLAGS];
    g->lat_deg = (int32_t)rw_regmap_u32(r + RW_GR_LAT) / 1e7;
    g->lon_deg = (int32_t)rw_regmap_u32(r + RW_GR_LON) / 1e7;
    g->height_m = r[RW_GR_HEIGHT] / 10.0;
    g->heading_deg = r[RW_GR_HEADING] / 10.0;
    g->pitch_deg = (int16_t)r[RW_GR_PITCH] / 10.0;
    for (int k = 0; k < 4; k++) {
        const uint16_t *q = r + RW_GR_POINTS + k * RW_GR_PT_STRIDE;
        g->pt[k].u = q[RW_GR_PT_U] / 100.0;
        g->pt[k].v = q[RW_GR_PT_V] / 100.0;
        g->pt[k].lat_deg = (int32_t)rw_regmap_u32(q + RW_GR_PT_LAT) / 1e7;
        g->pt[k].lon_deg = (int32_t)rw_regmap_u32(q + RW_GR_PT_LON) / 1e7;
    }
}

void rw_regmap_set_ground(rw_regmap_snapshot *s, const rw_regmap_ground *g)
{
    uint16_t now[RW_IR_GROUND_LEN], was[RW_IR_GROUND_LEN];
    encode_ground(g, now);
    encode_ground(&s->ground, was);
    uint16_t seq = s->ground.seq;
    if (memcmp(now, was, sizeof now) != 0)
        seq++;
    /* held as the registers say, so that the image encodes it unchanged */
    rw_regmap_decode_ground(now, &s->ground);
    s->ground.seq = seq;
}

void rw_regmap_grid_to_work(int w, int h, int gw, int gh, double u, double v, double *x, double *y)
{
    /* rw_regmap_downsample: cell c covers source [c w / gw, (c+1) w / gw) */
    *x = u * w / gw;
    *y = v * h / gh;
}

/* Both ends of grid line v = j on the ground: their points into a, b. */
static int line_on_ground(int w, int h, int gw, int gh, int j, rw_regmap_ground_fn ground,
                          void *ctx, rw_regmap_gpoint *a, rw_regmap_gpoint *b)
{
    rw_regmap_gpoint *end[2] = {a, b};
    for (int k = 0; k < 2; k++) {
        double x, y;
        end[k]->u = k ? gw : 0;
        end[k]->v = j;
        rw_regmap_grid_to_work(w, h, gw, gh, end[k]->u, end[k]->v, &x, &y);
        if (!ground(ctx, x, y, &end[k]->lat_deg, &end[k]->lon_deg))
            return 0;
    }
    return 1;
}

int rw_regmap_footprint(int w, int h, int gw, int gh, rw_regmap_ground_fn ground, void *ctx,
                        rw_regmap_gpoint pt[4])
{
    int top = -1;
    for (int j = 0; j < gh && top < 0; j++)
        if (line_on_ground(w, h, gw, gh, j, ground, ctx, &pt[0], &pt[1]))
            top = j;
    if (top < 0)
        return 0;
    for (int j = gh; j > top; j--)
        if (line_on_ground(w, h, gw, gh, j, ground, ctx, &pt[3], &pt[2]))
            return 1;
    return 0;
}

void rw_regmap_downsample(const uint8_t *src, int w, int h, uint8_t *grid, int gw, int gh)
{
    /* In units of 1/(gw) source pixel along x: source pixel i covers
     * [i gw, (i+1) gw), cell c covers [c w, (c+1) w); likewise along y. A
     * cell's weights sum to w * h. */
    uint64_t total = (uint64_t)w * h;
    for (int cy = 0; cy < gh; cy++) {
        long y0 = (long)cy * h, y1 = (long)(cy + 1) * h;
        int ya = (int)(y0 / gh), yb = (int)((y1 + gh - 1) / gh);
        for (int cx = 0; cx < gw; cx++) {
            long x0 = (long)cx * w, x1 = (long)(cx + 1) * w;
            int xa = (int)(x0 / gw), xb = (int)((x1 + gw - 1) / gw);
            uint64_t sum = 0;
            for (int y = ya; y < yb && y < h; y++) {
                long lo = (long)y * gh > y0 ? (long)y * gh : y0;
                long hi = (long)(y + 1) * gh < y1 ? (long)(y + 1) * gh : y1;
                if (hi <= lo)
                    continue;
                uint64_t wy = (uint64_t)(hi - lo), row = 0;
                const uint8_t *r = src + (size_t)y * w;
                for (int x = xa; x < xb && x < w; x++) {
                    long l2 = (long)x * gw > x0 ? (long)x * gw : x0;
                    long h2 = (long)(x + 1) * gw < x1 ? (long)(x + 1) * gw : x1;
                    if (h2 > l2)
                        row += (uint64_t)r[x] * (uint64_t)(h2 - l2);
                }
                sum += row * wy;
            }
            grid[(size_t)cy * gw + cx] = (uint8_t)((sum + total / 2) / total);
        }
    }
}

static int heat_regs(int gw, int gh)
{
    return (gw * gh + 1) / 2;
}

int rw_regmap_ir_count(int max_alerts, int gw, int gh)
{
    (void)max_alerts;
    return RW_IR_HEAT_DATA + heat_regs(gw, gh);
}

static void encode_alert(const rw_regmap_alert *a, uint16_t *r)
{
    memset(r, 0, sizeof *r * RW_ALERT_STRIDE);
    r[RW_AL_ID] = a->id;
    r[RW_AL_FLAGS] = a->flags;
    put32(r + RW_AL_LAT, (uint32_t)a->lat_e7);
    put32(r + RW_AL_LON, (uint32_t)a->lon_e7);
    put32(r + RW_AL_AREA, a->area);
    r[RW_AL_PEAK] = a->peak_pm;
    r[RW_AL_MEAN] = a->mean_pm;
    r[RW_AL_SPEED] = a->speed_cms;
    r[RW_AL_HEADING] = a->heading_dd;
    put32(r + RW_AL_FIRST, a->first_ds);
    put32(r + RW_AL_LAST, a->last_ds);
    r[RW_AL_CONF] = a->conf_pct;
    r[RW_AL_REV] = a->rev;
    r[RW_AL_EVIDENCE] = a->evidence_c;
    r[RW_AL_SPEED_SD] = a->speed_sd_cms;
}

void rw_regmap_build(const rw_regmap_snapshot *s, const rw_regmap_link *link, uint16_t *ir, int n)
{
    int need = rw_regmap_ir_count(s->max_alerts, s->heat_w, s->heat_h);
    if (n < need)
        return;
    memset(ir, 0, sizeof *ir * (size_t)n);
    uint16_t *st = ir + RW_IR_STATUS;
    st[RW_IR_VERSION] = RW_REGMAP_VERSION;
    st[RW_IR_STATE] = s->state;
    put32(st + RW_IR_UPTIME, s->uptime_s);
    put32(st + RW_IR_FRAMES, s->frames);
    put32(st + RW_IR_DROPPED, s->dropped);
    st[RW_IR_FPS] = s->fps_x100;
    st[RW_IR_ACTIVE] = s->active;
    st[RW_IR_SEQ] = s->seq;
    st[RW_IR_HEAT_SEQ_MIRROR] = s->heat_seq;
    put32(st + RW_IR_STREAM_TIME, s->stream_ds);
    put32(st + RW_IR_START_UNIX, s->start_unix);
    st[RW_IR_COORDS] = s->coords;
    st[RW_IR_SETTINGS_GEN] = s->settings_gen;
    st[RW_IR_POSE] = s->pose;
    st[RW_IR_POSE_AGE] = s->pose_age_ds;
    st[RW_IR_GLARE] = s->glare_pm;
    if (link) {
        st[RW_IR_LINK_STATE] = link->state;
        st[RW_IR_LINK_BAD] = link->bad;
        st[RW_IR_LINK_REOPENS] = link->reopens;
        st[RW_IR_REQUESTS] = link->requests;
    }
    st[RW_IR_ALERT_SLOTS] = (uint16_t)s->max_alerts;
    st[RW_IR_ALERT_STRIDE_REG] = RW_ALERT_STRIDE;
    st[RW_IR_ALERT_BASE_REG] = RW_IR_ALERTS;
    st[RW_IR_HEAT_BASE_REG] = RW_IR_HEAT;
    st[RW_IR_HEAT_W_MIRROR] = (uint16_t)s->heat_w;
    st[RW_IR_HEAT_H_MIRROR] = (uint16_t)s->heat_h;
    st[RW_IR_LISTED] = (uint16_t)s->n_alerts;
    st[RW_IR_GROUND_BASE_REG] = RW_IR_GROUND;
    encode_ground(&s->ground, ir + RW_IR_GROUND);
    ir[RW_IR_GROUND + RW_GR_SEQ] = s->ground.seq;
    for (int i = 0; i < s->max_alerts; i++) {
        uint16_t *r = ir + RW_IR_ALERTS + i * RW_ALERT_STRIDE;
        if (i < s->n_alerts)
            encode_alert(&s->alert[i], r);
    }
    uint16_t *ht = ir + RW_IR_HEAT;
    ht[RW_HT_SEQ] = s->heat_seq;
    ht[RW_HT_W] = (uint16_t)s->heat_w;
    ht[RW_HT_H] = (uint16_t)s->heat_h;
    put32(ht + RW_HT_TIME, s->heat_ds);
    ht[RW_HT_FRAMES] = s->heat_frames;
    int nc = s->heat_w * s->heat_h;
    uint16_t *d = ir + RW_IR_HEAT_DATA;
    for (int k = 0; k < nc; k += 2) {
        uint16_t hi = s->heat[k], lo = k + 1 < nc ? s->heat[k + 1] : 0;
        d[k / 2] = (uint16_t)(hi << 8 | lo);
    }
}

/* Is [addr, addr + nb) inside one readable input-register block? */
static int input_block_ok(int addr, int nb, int max_alerts, int gw, int gh)
{
    long end = (long)addr + nb;
    if (addr >= RW_IR_STATUS && end <= RW_IR_STATUS + RW_IR_STATUS_LEN)
        return 1;
    if (addr >= RW_IR_GROUND && end <= RW_IR_GROUND + RW_IR_GROUND_LEN)
        return 1;
    if (addr >= RW_IR_ALERTS && end <= RW_IR_ALERTS + (long)max_alerts * RW_ALERT_STRIDE)
        return 1;
    if (addr >= RW_IR_HEAT && end <= RW_IR_HEAT_DATA + heat_regs(gw, gh))
        return 1;
    return 0;
}

static int get16(const uint8_t *p)
{
    return p[0] << 8 | p[1];
}

int rw_regmap_check(const uint8_t *pdu, int len, int max_alerts, int gw, int gh,
                    const rw_regmap_limits *lim, rw_regmap_req *req)
{
    memset(req, 0, sizeof *req);
    if (len < 1)
        return RW_MB_EX_ILLEGAL_FUNCTION;
    int fc = pdu[0];
    req->fc = fc;
    if (fc & 0x80)
        return RW_MB_NO_REPLY;
    switch (fc) {
    case 0x03: /* read holding registers */
    case 0x04: /* read input registers */
        if (len != 5)
            return RW_MB_EX_ILLEGAL_VALUE;
        req->addr = get16(pdu + 1);
        req->nb = get16(pdu + 3);
        if (req->nb < 1 || req->nb > RW_MB_MAX_READ)
            return RW_MB_EX_ILLEGAL_VALUE;
        if (fc == 0x03 ? req->addr + req->nb > RW_HR_COUNT
                       : !input_block_ok(req->addr, req->nb, max_alerts, gw, gh))
            return RW_MB_EX_ILLEGAL_ADDRESS;
        return RW_MB_EX_NONE;
    case 0x06: /* write single register */
        if (len != 5)
            return RW_MB_EX_ILLEGAL_VALUE;
        req->addr = get16(pdu + 1);
        req->nb = 1;
        req->values[0] = (uint16_t)get16(pdu + 3);
        break;
    case 0x10: { /* write multiple registers */
        if (len < 6)
            return RW_MB_EX_ILLEGAL_VALUE;
        req->addr = get16(pdu + 1);
        req->nb = get16(pdu + 3);
        int bytes = pdu[5];
        if (req->nb < 1 || req->nb > RW_MB_MAX_WRITE || bytes != 2 * req->nb || len != 6 + bytes)
            return RW_MB_EX_ILLEGAL_VALUE;
        for (int i = 0; i < req->nb; i++)
            req->values[i] = (uint16_t)get16(pdu + 6 + 2 * i);
        break;
    }
    case 0x11: /* report server id */
        return len == 1 ? RW_MB_EX_NONE : RW_MB_EX_ILLEGAL_VALUE;
    default:
        return RW_MB_EX_ILLEGAL_FUNCTION;
    }
    /* A write: every register must exist and every value be in range, or
     * nothing is written. */
    if (req->addr + req->nb > RW_HR_COUNT)
        return RW_MB_EX_ILLEGAL_ADDRESS;
    for (int i = 0; i < req->nb; i++) {
        int a = req->addr + i;
        if (req->values[i] < lim->min[a] || req->values[i] > lim->max[a])
            return RW_MB_EX_ILLEGAL_VALUE;
    }
    req->write = 1;
    return RW_MB_EX_NONE;
}

int rw_regmap_tcp_frame_ok(const uint8_t *adu, int len)
{
    /* MBAP: transaction id, protocol id, length, unit id; then the PDU */
    return len >= 8 && adu[2] == 0 && adu[3] == 0;
}

void rw_regmap_decode_alert(const uint16_t *r, rw_regmap_alert *a)
{
    a->id = r[RW_AL_ID];
    a->flags = r[RW_AL_FLAGS];
    a->lat_e7 = (int32_t)rw_regmap_u32(r + RW_AL_LAT);
    a->lon_e7 = (int32_t)rw_regmap_u32(r + RW_AL_LON);
    a->area = rw_regmap_u32(r + RW_AL_AREA);
    a->peak_pm = r[RW_AL_PEAK];
    a->mean_pm = r[RW_AL_MEAN];
    a->speed_cms = r[RW_AL_SPEED];
    a->heading_dd = r[RW_AL_HEADING];
    a->first_ds = rw_regmap_u32(r + RW_AL_FIRST);
    a->last_ds = rw_regmap_u32(r + RW_AL_LAST);
    a->conf_pct = r[RW_AL_CONF];
    a->rev = r[RW_AL_REV];
    a->evidence_c = r[RW_AL_EVIDENCE];
    a->speed_sd_cms = r[RW_AL_SPEED_SD];
}

void rw_regmap_decode_status(const uint16_t *st, rw_regmap_snapshot *s, rw_regmap_link *link)
{
    s->state = st[RW_IR_STATE];
    s->uptime_s = rw_regmap_u32(st + RW_IR_UPTIME);
    s->frames = rw_regmap_u32(st + RW_IR_FRAMES);
    s->dropped = rw_regmap_u32(st + RW_IR_DROPPED);
    s->fps_x100 = st[RW_IR_FPS];
    s->active = st[RW_IR_ACTIVE];
    s->seq = st[RW_IR_SEQ];
    s->heat_seq = st[RW_IR_HEAT_SEQ_MIRROR];
    s->stream_ds = rw_regmap_u32(st + RW_IR_STREAM_TIME);
    s->start_unix = rw_regmap_u32(st + RW_IR_START_UNIX);
    s->coords = st[RW_IR_COORDS];
    s->settings_gen = st[RW_IR_SETTINGS_GEN];
    s->pose = st[RW_IR_POSE];
    s->pose_age_ds = st[RW_IR_POSE_AGE];
    s->glare_pm = st[RW_IR_GLARE];
    s->max_alerts = st[RW_IR_ALERT_SLOTS];
    s->n_alerts = st[RW_IR_LISTED];
    s->heat_w = st[RW_IR_HEAT_W_MIRROR];
    s->heat_h = st[RW_IR_HEAT_H_MIRROR];
    if (link) {
        link->state = st[RW_IR_LINK_STATE];
        link->bad = st[RW_IR_LINK_BAD];
        link->reopens = st[RW_IR_LINK_REOPENS];
        link->requests = st[RW_IR_REQUESTS];
    }
}

void rw_regmap_unpack_heat(const uint16_t *regs, int cells, uint8_t *out)
{
    for (int k = 0; k < cells; k++)
        out[k] = (uint8_t)(k % 2 == 0 ? regs[k / 2] >> 8 : regs[k / 2] & 0xFF);
}
