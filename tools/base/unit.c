/* unit.c - one ripwatch unit's Modbus link (libmodbus, RTU or TCP), polled
 * in its own thread: status every poll; alerts, the ground block and the
 * heatmap when their sequence numbers change, each read again if it
 * changed while being read (a torn read). It survives timeouts, link loss
 * and ripwatch restarts: it reconnects, says so, and resynchronises. What
 * it reads goes to the hub (hub.c). The register map is docs/modbus.md
 * (decoded by rw_regmap). */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <modbus/modbus.h>

#include "base.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_modbus.h"

typedef struct {
    bs_poller *p;
    const rw_config *cfg;
    int tcp;
    char host[256];
    int tcp_port;
    modbus_t *ctx;
    int up, ever_up;
    double down_since;
    int fails;
    char last_msg[512];
    rw_regmap_snapshot st;
    int have_status;
    int glare_said; /* the station has said sun glitter covers the sea */
    uint16_t seq_done, heat_done, ground_seq;
    int have_alerts, have_heat, have_ground, have_settings;
    int ground_base; /* the status block's ground_base: 0 for a server without one */
    uint16_t regs[RW_HT_HEADER + RW_REGMAP_MAX_CELLS / 2];
    uint8_t cells[RW_REGMAP_MAX_CELLS];
    uint16_t aregs[RW_REGMAP_MAX_ALERTS * RW_ALERT_STRIDE];
} link_t;

static void link_say(link_t *l, int state, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    bs_hub *h = l->p->hub;
    bs_hub_link(h, l->p->u, state, msg);
    if (strcmp(msg, l->last_msg) == 0)
        return;
    snprintf(l->last_msg, sizeof l->last_msg, "%s", msg);
    if (!h->o.quiet) {
        char ts[32];
        bs_utc(bs_now(), ts, sizeof ts);
        fprintf(stderr, "%s ripwatch-base: %s: %s\n", ts, l->p->port, msg);
    }
}

static const char *state_name(int st)
{
    static const char *names[] = {"starting",
                                  "running",
                                  "no camera",
                                  "running without a pose",
                                  "input error (final state held)",
                                  "finished (final state held)"};
    return st >= 0 && st <= 5 ? names[st] : "unknown";
}

static void close_link(link_t *l)
{
    if (l->ctx) {
        modbus_close(l->ctx);
        modbus_free(l->ctx);
        l->ctx = NULL;
    }
}

static int open_link(link_t *l)
{
    const rw_config *c = l->cfg;
    if (l->tcp) {
        char port[16];
        snprintf(port, sizeof port, "%d", l->tcp_port);
        l->ctx = modbus_new_tcp_pi(l->host, port);
    } else {
        char par =
            c->mb_parity == RW_PARITY_EVEN ? 'E' : (c->mb_parity == RW_PARITY_ODD ? 'O' : 'N');
        l->ctx = modbus_new_rtu(l->p->port, c->mb_baud, par, c->mb_data_bits, c->mb_stop_bits);
    }
    if (!l->ctx) {
        link_say(l, BS_LINK_DOWN, "cannot set up the link: %s", modbus_strerror(errno));
        return -1;
    }
    if (!l->tcp)
        modbus_set_slave(l->ctx, c->mb_slave_id);
    uint32_t ts = (uint32_t)l->p->timeout, tu = (uint32_t)((l->p->timeout - ts) * 1e6);
    modbus_set_response_timeout(l->ctx, ts, tu);
    if (modbus_connect(l->ctx) != 0) {
        link_say(l, BS_LINK_DOWN, "cannot open: %s; retrying", modbus_strerror(errno));
        modbus_free(l->ctx);
        l->ctx = NULL;
        return -1;
    }
    if (!l->tcp && c->mb_rs485 && modbus_rtu_set_serial_mode(l->ctx, MODBUS_RTU_RS485) != 0)
        link_say(l, -1, "cannot switch to RS-485 mode: %s", modbus_strerror(errno));
    return 0;
}

/* Read nb input registers from addr in requests of at most 125. */
static int read_input(link_t *l, int addr, int nb, uint16_t *dst)
{
    for (int done = 0; done < nb;) {
        int k = nb - done > RW_MB_MAX_READ ? RW_MB_MAX_READ : nb - done;
        if (modbus_read_input_registers(l->ctx, addr + done, k, dst + done) != k)
            return -1;
        done += k;
    }
    return 0;
}

static int read_status(link_t *l, rw_regmap_snapshot *st, rw_regmap_link *lk)
{
    uint16_t r[RW_IR_STATUS_LEN];
    if (read_input(l, RW_IR_STATUS, RW_IR_STATUS_LEN, r) != 0)
        return -1;
    if (r[RW_IR_VERSION] != RW_REGMAP_VERSION) {
        link_say(l, BS_LINK_DOWN,
                 "ripwatch serves register map version %u, this station reads version %d",
                 r[RW_IR_VERSION], RW_REGMAP_VERSION);
        return -2;
    }
    rw_regmap_decode_status(r, st, lk);
    l->ground_base = r[RW_IR_GROUND_BASE_REG];
    if (st->max_alerts > RW_REGMAP_MAX_ALERTS || st->n_alerts > st->max_alerts ||
        (long)st->heat_w * st->heat_h > RW_REGMAP_MAX_CELLS ||
        r[RW_IR_ALERT_STRIDE_REG] != RW_ALERT_STRIDE) {
        link_say(l, BS_LINK_DOWN,
                 "status block does not make sense (slots %d, listed %d, grid %dx%d)",
                 st->max_alerts, st->n_alerts, st->heat_w, st->heat_h);
        return -2;
    }
    return 0;
}

/* The ground block (docs/modbus.md), when the server has one: one request. */
static int poll_ground(link_t *l)
{
    uint16_t r[RW_IR_GROUND_LEN];
    if (read_input(l, RW_IR_GROUND, RW_IR_GROUND_LEN, r) != 0)
        return -1;
    if (l->have_ground && r[RW_GR_SEQ] == l->ground_seq)
        return 0;
    rw_regmap_ground g;
    rw_regmap_decode_ground(r, &g);
    bs_ground bg = {.drone_ok = (g.flags & RW_GR_FLAG_DRONE) != 0,
                    .footprint_ok = (g.flags & RW_GR_FLAG_FOOTPRINT) != 0,
                    .lat = g.lat_deg,
                    .lon = g.lon_deg,
                    .height_m = g.height_m,
                    .heading_deg = g.heading_deg,
                    .pitch_deg = g.pitch_deg};
    for (int k = 0; k < 4; k++) {
        bg.u[k] = g.pt[k].u;
        bg.v[k] = g.pt[k].v;
        bg.plat[k] = g.pt[k].lat_deg;
        bg.plon[k] = g.pt[k].lon_deg;
    }
    bs_hub_ground(l->p->hub, l->p->u, &bg);
    l->ground_seq = r[RW_GR_SEQ];
    l->have_ground = 1;
    return 0;
}

/* The settings: read once a connection (and after a write); a write the
 * page asked for is done here, as one request, validated whole by ripwatch. */
static int poll_settings(link_t *l)
{
    bs_hub *h = l->p->hub;
    uint16_t reg[RW_HR_COUNT];
    long id;
    if (bs_hub_settings_take(h, l->p->u, reg, &id)) {
        if (modbus_write_registers(l->ctx, RW_HR_THRESHOLD, RW_HR_COUNT, reg) == RW_HR_COUNT) {
            bs_hub_settings_done(h, l->p->u, id, RW_OK, "applied");
        } else {
            int e = errno;
            bs_hub_settings_done(h, l->p->u, id, e == EMBXILVAL ? RW_ERANGE : RW_EIO,
                                 e == EMBXILVAL ? "refused by ripwatch: a value is out of its range"
                                                : modbus_strerror(e));
            if (e != EMBXILVAL)
                return -1;
        }
        l->have_settings = 0;
    }
    if (l->have_settings)
        return 0;
    if (modbus_read_registers(l->ctx, RW_HR_THRESHOLD, RW_HR_COUNT, reg) != RW_HR_COUNT)
        return -1;
    bs_hub_settings_read(h, l->p->u, reg);
    l->have_settings = 1;
    return 0;
}

static int poll_alerts(link_t *l)
{
    for (int attempt = 0; attempt < 4; attempt++) {
        rw_regmap_snapshot st;
        if (read_status(l, &st, NULL) != 0)
            return -1;
        int n = st.n_alerts;
        if (n > 0 && read_input(l, RW_IR_ALERTS, n * RW_ALERT_STRIDE, l->aregs) != 0)
            return -1;
        uint16_t seq2;
        if (modbus_read_input_registers(l->ctx, RW_IR_SEQ, 1, &seq2) != 1)
            return -1;
        if (seq2 != st.seq)
            continue; /* changed while reading: torn, read again */
        rw_regmap_alert now[RW_REGMAP_MAX_ALERTS];
        for (int i = 0; i < n; i++)
            rw_regmap_decode_alert(l->aregs + i * RW_ALERT_STRIDE, &now[i]);
        bs_hub_alerts(l->p->hub, l->p->u, now, n);
        l->seq_done = st.seq;
        l->have_alerts = 1;
        return 0;
    }
    return 0; /* changing faster than we read: next poll */
}

static void write_png(link_t *l, int w, int h)
{
    bs_hub *hub = l->p->hub;
    if (!hub->o.out)
        return;
    char path[4096];
    if (hub->n_units > 1)
        snprintf(path, sizeof path, "%s/heatmap-%s.png", hub->o.out, hub->unit[l->p->u].name);
    else
        snprintf(path, sizeof path, "%s/heatmap.png", hub->o.out);
    uint8_t *png;
    size_t len;
    if (rw_cv_encode_png(l->cells, w, h, 1, &png, &len) == RW_OK) {
        int rc = rw_file_write_atomic(path, png, len);
        free(png);
        if (rc != RW_OK)
            link_say(l, -1, "%s: %s", path, rw_strerror(rc));
    }
}

static int poll_heat(link_t *l)
{
    for (int attempt = 0; attempt < 4; attempt++) {
        uint16_t hd[RW_HT_HEADER];
        if (read_input(l, RW_IR_HEAT, RW_HT_HEADER, hd) != 0)
            return -1;
        int w = hd[RW_HT_W], h = hd[RW_HT_H];
        if (w < 1 || h < 1 || (long)w * h > RW_REGMAP_MAX_CELLS)
            return 0;
        int nreg = (w * h + 1) / 2;
        if (read_input(l, RW_IR_HEAT_DATA, nreg, l->regs) != 0)
            return -1;
        uint16_t seq2;
        if (modbus_read_input_registers(l->ctx, RW_IR_HEAT + RW_HT_SEQ, 1, &seq2) != 1)
            return -1;
        if (seq2 != hd[RW_HT_SEQ])
            continue; /* torn read: the heatmap changed between requests */
        rw_regmap_unpack_heat(l->regs, w * h, l->cells);
        l->heat_done = hd[RW_HT_SEQ];
        l->have_heat = 1;
        bs_hub_grid(l->p->hub, l->p->u, w, h, hd[RW_HT_SEQ], l->cells);
        write_png(l, w, h);
        return 0;
    }
    return 0;
}

static void poll_once(link_t *l)
{
    if (!l->ctx && open_link(l) != 0)
        return;
    rw_regmap_snapshot st;
    rw_regmap_link lk;
    int rc = read_status(l, &st, &lk);
    if (rc != 0) {
        int e = errno;
        l->fails++;
        if (l->ctx) /* a late answer must not be taken for the next one */
            modbus_flush(l->ctx);
        /* a link that fails three polls in a row (or fails hard) is down;
         * re-open it so a replugged device or a restarted server is found */
        int hard = rc == -1 && (e == ECONNRESET || e == EPIPE || e == EBADF || e == EIO ||
                                e == ENOTCONN || e == ECONNREFUSED);
        if (rc == -1 && (l->fails >= 3 || hard)) {
            if (l->up) {
                l->down_since = bs_mono();
                l->up = 0;
            }
            if (l->ever_up)
                link_say(l, BS_LINK_DOWN, "link lost (%s); reconnecting", modbus_strerror(e));
            else
                link_say(l, BS_LINK_DOWN, "no answer from ripwatch (%s); retrying",
                         modbus_strerror(e));
            /* read it all again once back */
            l->have_alerts = l->have_heat = l->have_ground = l->have_settings = 0;
            close_link(l);
        } else if (rc == -1 && l->up) {
            bs_hub_link(l->p->hub, l->p->u, BS_LINK_NOISY, NULL);
        }
        return;
    }
    l->fails = 0;
    if (l->have_status && (st.start_unix != l->st.start_unix || st.uptime_s + 2 < l->st.uptime_s)) {
        link_say(l, -1, "ripwatch restarted (uptime %u s); resynchronising", st.uptime_s);
        bs_hub_clear_unit(l->p->hub, l->p->u);
        l->have_alerts = l->have_heat = l->have_ground = l->have_settings = 0;
    }
    if (!l->up) {
        if (l->ever_up)
            link_say(l, BS_LINK_OK,
                     "link restored after %.1f s: ripwatch %s, uptime %u s, %u frames, %u active "
                     "alert%s",
                     bs_mono() - l->down_since, state_name(st.state), st.uptime_s, st.frames,
                     st.active, st.active == 1 ? "" : "s");
        else
            link_say(l, BS_LINK_OK,
                     "connected: ripwatch %s, register map v%d, uptime %u s, %u frames, %u "
                     "active alert%s, heatmap %dx%d",
                     state_name(st.state), RW_REGMAP_VERSION, st.uptime_s, st.frames, st.active,
                     st.active == 1 ? "" : "s", st.heat_w, st.heat_h);
        l->up = l->ever_up = 1;
    }
    if (l->have_status && st.state != l->st.state)
        link_say(l, -1, "ripwatch is %s", state_name(st.state));
    if (l->have_status && st.pose != l->st.pose && st.pose == RW_POSE_STALE)
        link_say(l, -1, "the drone's pose is stale (%.1f s old): alerts carry no position",
                 st.pose_age_ds / 10.0);
    else if (l->have_status && st.pose != l->st.pose && l->st.pose == RW_POSE_STALE)
        link_say(l, -1, "the drone's pose is fresh again");
    /* sun glitter: said when it reaches 10 % of the sea, and when it is
     * under 5 % again (the unit's own warning starts at its [glare] warn) */
    if (l->have_status && st.glare_pm >= 100 && !l->glare_said) {
        link_say(l, -1, "sun glitter over %u %% of the sea in view: rips there can go unseen",
                 (st.glare_pm + 5) / 10);
        l->glare_said = 1;
    } else if (l->have_status && st.glare_pm < 50 && l->glare_said) {
        link_say(l, -1, "sun glitter under 5 %% of the sea again");
        l->glare_said = 0;
    }
    if (l->have_status && st.settings_gen != l->st.settings_gen)
        l->have_settings = 0; /* written by someone: read them again */
    l->st = st;
    l->have_status = 1;
    bs_hub_status(l->p->hub, l->p->u, &st, &lk);
    if (l->ground_base == RW_IR_GROUND && poll_ground(l) != 0)
        return;
    if (poll_settings(l) != 0)
        return;
    if ((!l->have_alerts || st.seq != l->seq_done) && poll_alerts(l) != 0)
        return;
    if ((!l->have_heat || st.heat_seq != l->heat_done))
        poll_heat(l);
}

static void nap(const bs_poller *p, double s)
{
    double end = bs_mono() + s;
    while (!*p->stop && bs_mono() < end) {
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

static void *run(void *arg)
{
    bs_poller *p = arg;
    link_t *l = calloc(1, sizeof *l);
    if (!l) {
        fprintf(stderr, "ripwatch-base: %s: out of memory\n", p->port);
        return NULL;
    }
    l->p = p;
    l->cfg = p->cfg;
    char err[512];
    l->tcp = rw_modbus_parse_spec(p->port, l->host, sizeof l->host, &l->tcp_port, err, sizeof err);
    l->down_since = bs_mono();
    link_say(l, BS_LINK_CONNECTING, "polling every %g s", p->interval);
    while (!*p->stop) {
        double t1 = bs_mono();
        poll_once(l);
        double left = p->interval - (bs_mono() - t1);
        if (!l->ctx) /* not even open: retry no faster than once a second */
            left = left > 1.0 ? left : 1.0;
        if (left > 0)
            nap(p, left);
    }
    close_link(l);
    free(l);
    return NULL;
}

int bs_poller_start(bs_poller *p)
{
    return pthread_create(&p->th, NULL, run, p) == 0 ? RW_OK : RW_ERRNO(EAGAIN);
}

void bs_poller_join(bs_poller *p)
{
    pthread_join(p->th, NULL);
}
