/* rw_modbus.c - the Modbus RTU / TCP server thread (see rw_modbus.h); the feed
 * that fills it from a run is rw_modbus_feed.c. */
#define _DEFAULT_SOURCE /* cfmakeraw-era termios names, MSG_NOSIGNAL */
#include "rw_modbus.h"
#include "rw_mbserve.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <modbus/modbus.h>

#include "rw_error.h"

#define MAX_CLIENTS 8
#define NOISY_S 5.0 /* link state "noisy" this long after a bad frame */
#define POLL_MS 200 /* the thread looks at its stop flag this often */

struct rw_modbus {
    rw_modbus_params p;
    char spec[512];
    int tcp;
    char host[256];
    int port;
    pthread_t thread;
    int started;
    atomic_int stop;
    /* triple buffer: the loop owns back, the server front, mid is exchanged */
    pthread_mutex_t mu;
    rw_regmap_snapshot *buf[3];
    int back, mid, front, fresh, have_front;
    /* settings: accepted by the server, taken by the loop */
    rw_regmap_settings pending;
    unsigned pending_gen, taken_gen;
    rw_regmap_link link; /* under mu */
    /* server-thread only */
    modbus_t *ctx;
    modbus_mapping_t *map;
    int ir_count;
    int listen_fd;
    int clients[MAX_CLIENTS];
    int nclients;
    double last_bad;
    char last_msg[512];
};

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* One line on stderr, only when it differs from the previous one. */
static void say(rw_modbus *m, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (strcmp(msg, m->last_msg) == 0)
        return;
    snprintf(m->last_msg, sizeof m->last_msg, "%s", msg);
    fprintf(stderr, "ripwatch: modbus %s: %s\n", m->spec, msg);
}

int rw_modbus_parse_spec(const char *spec, char *host, size_t hostlen, int *port, char *err,
                         size_t errlen)
{
    if (strncmp(spec, "tcp:", 4) != 0)
        return 0;
    const char *h = spec + 4, *colon;
    size_t hl;
    if (*h == '[') {
        const char *close = strchr(h, ']');
        if (!close || close[1] != ':')
            goto bad;
        h++;
        hl = (size_t)(close - h);
        colon = close + 1;
    } else {
        colon = strrchr(h, ':');
        if (!colon)
            goto bad;
        hl = (size_t)(colon - h);
    }
    if (hl == 0 || hl >= hostlen)
        goto bad;
    char *end;
    long pt = strtol(colon + 1, &end, 10);
    if (colon[1] == '\0' || *end || pt < 1 || pt > 65535)
        goto bad;
    memcpy(host, h, hl);
    host[hl] = '\0';
    *port = (int)pt;
    return 1;
bad:
    rw_errf(err, errlen, "--modbus %s: expected tcp:HOST:PORT (port 1..65535)", spec);
    return RW_EINVAL;
}

static void set_link_state(rw_modbus *m, int state)
{
    pthread_mutex_lock(&m->mu);
    m->link.state = (uint16_t)state;
    pthread_mutex_unlock(&m->mu);
}

static void count_bad(rw_modbus *m)
{
    m->last_bad = mono_s();
    pthread_mutex_lock(&m->mu);
    m->link.bad++;
    m->link.state = RW_LINK_NOISY;
    pthread_mutex_unlock(&m->mu);
}

/* Rebuild the register image from the newest snapshot. */
static void refresh_image(rw_modbus *m)
{
    rw_regmap_link link;
    pthread_mutex_lock(&m->mu);
    if (m->fresh) {
        int t = m->front;
        m->front = m->mid;
        m->mid = t;
        m->fresh = 0;
        m->have_front = 1;
    }
    if (m->link.state == RW_LINK_NOISY && mono_s() - m->last_bad > NOISY_S)
        m->link.state = RW_LINK_OK;
    link = m->link;
    pthread_mutex_unlock(&m->mu);
    rw_regmap_build(m->buf[m->front], &link, m->map->tab_input_registers, m->ir_count);
}

static void refresh_cb(void *arg)
{
    refresh_image(arg);
}

/* One received request (req[0..len), as libmodbus framed it): served by
 * rw_mbserve_one (framing, rules, answer), then a write handed over to the
 * frame loop and the request counted. */
static void handle(rw_modbus *m, const uint8_t *req, int len)
{
    rw_mbserve_ctx c = {m->p.max_alerts, m->p.heat_w, m->p.heat_h, &m->p.limits, refresh_cb, m};
    rw_mbserve_result res;
    rw_mbserve_one(m->ctx, m->tcp, m->map, req, len, &c, &res);
    if (res.ex == RW_MB_NO_REPLY) {
        count_bad(m);
        return;
    }
    if (res.ex == RW_MB_EX_NONE && res.r.write) {
        pthread_mutex_lock(&m->mu);
        for (int i = 0; i < RW_HR_COUNT; i++)
            m->pending.v[i] = m->map->tab_registers[i];
        m->pending_gen++;
        pthread_mutex_unlock(&m->mu);
    }
    pthread_mutex_lock(&m->mu);
    m->link.requests++;
    pthread_mutex_unlock(&m->mu);
}

/* Errors that mean the frame was bad, not the link. */
static int frame_error(int e)
{
    return e == ETIMEDOUT || e == EMBBADCRC || e == EMBBADDATA || e == EMBMDATA ||
           e == EMBBADSLAVE || e == EMBXILFUN || e == EMBXILVAL || e == EMBXILADD;
}

/* Sleep up to s seconds, waking early when stopped. */
static void nap(rw_modbus *m, double s)
{
    double end = mono_s() + s;
    while (!atomic_load(&m->stop) && mono_s() < end) {
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

static void rtu_close(rw_modbus *m)
{
    if (m->ctx) {
        modbus_close(m->ctx);
        modbus_free(m->ctx);
        m->ctx = NULL;
    }
}

static int rtu_open(rw_modbus *m)
{
    m->ctx = modbus_new_rtu(m->spec, m->p.baud, m->p.parity, m->p.data_bits, m->p.stop_bits);
    if (!m->ctx) {
        say(m, "cannot set up the serial port: %s; retrying every %g s", modbus_strerror(errno),
            m->p.retry_s);
        return -1;
    }
    modbus_set_slave(m->ctx, m->p.slave);
    if (modbus_connect(m->ctx) != 0) {
        say(m, "cannot open: %s; retrying every %g s (detection goes on)", modbus_strerror(errno),
            m->p.retry_s);
        modbus_free(m->ctx);
        m->ctx = NULL;
        return -1;
    }
    int rs485 = m->p.rs485;
    if (rs485 && modbus_rtu_set_serial_mode(m->ctx, MODBUS_RTU_RS485) != 0) {
        say(m, "cannot switch to RS-485 mode: %s; serving in RS-232 mode", modbus_strerror(errno));
        rs485 = 0;
    }
    modbus_set_indication_timeout(m->ctx, 0, 500000);
    modbus_set_byte_timeout(m->ctx, 0, 500000);
    /* Requests that arrived while the device was closed are stale (their
     * client has timed out): answering them now would put every later
     * answer one behind. */
    modbus_flush(m->ctx);
    pthread_mutex_lock(&m->mu);
    m->link.reopens++;
    m->link.state = RW_LINK_OK;
    pthread_mutex_unlock(&m->mu);
    say(m, "serving Modbus RTU, slave %d, %d bit/s %d%c%d%s", m->p.slave, m->p.baud, m->p.data_bits,
        m->p.parity, m->p.stop_bits, rs485 ? ", RS-485" : "");
    return 0;
}

static void rtu_loop(rw_modbus *m)
{
    uint8_t req[MODBUS_RTU_MAX_ADU_LENGTH];
    while (!atomic_load(&m->stop)) {
        if (!m->ctx && rtu_open(m) != 0) {
            set_link_state(m, RW_LINK_DOWN);
            nap(m, m->p.retry_s);
            continue;
        }
        struct pollfd pf = {modbus_get_socket(m->ctx), POLLIN, 0};
        int pr = poll(&pf, 1, POLL_MS);
        if (pr == 0 || (pr < 0 && errno == EINTR))
            continue;
        if (pr < 0 || (pf.revents & (POLLERR | POLLHUP | POLLNVAL))) {
            say(m, "device failed (%s); re-opening every %g s",
                pr < 0 ? strerror(errno) : "hang-up", m->p.retry_s);
            rtu_close(m);
            set_link_state(m, RW_LINK_DOWN);
            nap(m, m->p.retry_s);
            continue;
        }
        int rc = modbus_receive(m->ctx, req);
        if (rc > 0) {
            handle(m, req, rc);
        } else if (rc == 0) {
            /* a request for another slave: ignored, as the protocol says */
        } else if (frame_error(errno)) {
            count_bad(m);
            modbus_flush(m->ctx);
        } else {
            say(m, "device failed: %s; re-opening every %g s", modbus_strerror(errno),
                m->p.retry_s);
            rtu_close(m);
            set_link_state(m, RW_LINK_DOWN);
            nap(m, m->p.retry_s);
        }
    }
    rtu_close(m);
}

static void tcp_drop(rw_modbus *m, int k)
{
    close(m->clients[k]);
    m->clients[k] = m->clients[--m->nclients];
}

static void tcp_loop(rw_modbus *m)
{
    uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    char port[16];
    snprintf(port, sizeof port, "%d", m->port);
    m->ctx = modbus_new_tcp_pi(m->host, port);
    if (!m->ctx) {
        say(m, "cannot set up TCP: %s", modbus_strerror(errno));
        set_link_state(m, RW_LINK_DOWN);
        return;
    }
    modbus_set_indication_timeout(m->ctx, 0, 500000);
    modbus_set_byte_timeout(m->ctx, 0, 500000);
    m->listen_fd = -1;
    while (!atomic_load(&m->stop)) {
        if (m->listen_fd < 0) {
            m->listen_fd = modbus_tcp_pi_listen(m->ctx, MAX_CLIENTS);
            if (m->listen_fd < 0) {
                say(m, "cannot listen: %s; retrying every %g s", modbus_strerror(errno),
                    m->p.retry_s);
                set_link_state(m, RW_LINK_DOWN);
                nap(m, m->p.retry_s);
                continue;
            }
            pthread_mutex_lock(&m->mu);
            m->link.reopens++;
            m->link.state = RW_LINK_OK;
            pthread_mutex_unlock(&m->mu);
            say(m, "serving Modbus TCP on %s port %d", m->host, m->port);
        }
        struct pollfd pf[MAX_CLIENTS + 1];
        pf[0] = (struct pollfd){m->listen_fd, POLLIN, 0};
        for (int k = 0; k < m->nclients; k++)
            pf[k + 1] = (struct pollfd){m->clients[k], POLLIN, 0};
        int n = m->nclients;
        int pr = poll(pf, (nfds_t)n + 1, POLL_MS);
        if (pr <= 0)
            continue;
        for (int k = n - 1; k >= 0; k--) {
            if (!(pf[k + 1].revents & (POLLIN | POLLERR | POLLHUP)))
                continue;
            modbus_set_socket(m->ctx, m->clients[k]);
            int rc = modbus_receive(m->ctx, req);
            if (rc > 0 && !rw_regmap_tcp_frame_ok(req, rc)) {
                /* not Modbus (protocol id other than 0): not answered
                 * (libmodbus would echo the id in a write's answer), and
                 * the connection goes */
                count_bad(m);
                tcp_drop(m, k);
            } else if (rc > 0) {
                handle(m, req, rc);
            } else if (rc < 0) {
                /* closed by the peer, or a broken frame: the stream cannot be
                 * re-synchronised, so the connection goes */
                if (errno != ECONNRESET)
                    count_bad(m);
                tcp_drop(m, k);
            }
        }
        if (pf[0].revents & POLLIN) {
            int fd = accept(m->listen_fd, NULL, NULL);
            if (fd >= 0) {
                if (m->nclients == MAX_CLIENTS) /* the oldest is most likely dead */
                    tcp_drop(m, 0);
                m->clients[m->nclients++] = fd;
            }
        }
    }
    while (m->nclients)
        tcp_drop(m, 0);
    if (m->listen_fd >= 0)
        close(m->listen_fd);
    modbus_set_socket(m->ctx, -1);
    modbus_free(m->ctx);
    m->ctx = NULL;
}

static void *server_main(void *arg)
{
    rw_modbus *m = arg;
    if (m->tcp)
        tcp_loop(m);
    else
        rtu_loop(m);
    return NULL;
}

int rw_modbus_start(rw_modbus **out, const rw_modbus_params *p, char *err, size_t errlen)
{
    *out = NULL;
    rw_modbus *m = calloc(1, sizeof *m);
    if (!m) {
        rw_errf(err, errlen, "modbus %s: out of memory", p->spec);
        return RW_ENOMEM;
    }
    pthread_mutex_init(&m->mu, NULL);
    m->p = *p;
    snprintf(m->spec, sizeof m->spec, "%s", p->spec);
    m->p.spec = m->spec;
    int t = rw_modbus_parse_spec(p->spec, m->host, sizeof m->host, &m->port, err, errlen);
    if (t < 0) {
        rw_modbus_stop(m);
        return t;
    }
    m->tcp = t;
    if (!m->tcp && (p->slave < 1 || p->slave > 247)) {
        rw_errf(err, errlen, "modbus: slave id %d is outside 1..247", p->slave);
        rw_modbus_stop(m);
        return RW_EINVAL;
    }
    for (int i = 0; i < 3; i++) {
        m->buf[i] = malloc(sizeof *m->buf[i]);
        if (!m->buf[i]) {
            rw_errf(err, errlen, "modbus %s: out of memory", p->spec);
            rw_modbus_stop(m);
            return RW_ENOMEM;
        }
        if (rw_regmap_init(m->buf[i], p->max_alerts, p->heat_w, p->heat_h) != RW_OK) {
            rw_errf(err, errlen, "modbus: bad register map geometry (%d alerts, %dx%d grid)",
                    p->max_alerts, p->heat_w, p->heat_h);
            rw_modbus_stop(m);
            return RW_EINVAL;
        }
    }
    m->back = 0;
    m->mid = 1;
    m->front = 2;
    m->ir_count = rw_regmap_ir_count(p->max_alerts, p->heat_w, p->heat_h);
    m->map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, RW_HR_COUNT, 0, (unsigned)m->ir_count);
    if (!m->map) {
        rw_errf(err, errlen, "modbus: cannot allocate the register mapping");
        rw_modbus_stop(m);
        return RW_ENOMEM;
    }
    for (int i = 0; i < RW_HR_COUNT; i++)
        m->map->tab_registers[i] = p->settings.v[i];
    m->pending = p->settings;
    refresh_image(m);
    /* The thread takes no process signals (SIGINT/SIGTERM stay with the
     * frame loop) and gets EPIPE instead of SIGPIPE. */
    sigset_t all, old;
    sigemptyset(&all);
    sigaddset(&all, SIGINT);
    sigaddset(&all, SIGTERM);
    sigaddset(&all, SIGPIPE);
    sigaddset(&all, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &all, &old);
    int rc = pthread_create(&m->thread, NULL, server_main, m);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (rc != 0) {
        rw_errf(err, errlen, "modbus: cannot start the server thread: %s", strerror(rc));
        rw_modbus_stop(m);
        return RW_ERRNO(rc);
    }
    m->started = 1;
    *out = m;
    return RW_OK;
}

void rw_modbus_publish(rw_modbus *m, const rw_regmap_snapshot *s)
{
    if (!m)
        return;
    rw_regmap_copy(m->buf[m->back], s);
    pthread_mutex_lock(&m->mu);
    int t = m->back;
    m->back = m->mid;
    m->mid = t;
    m->fresh = 1;
    pthread_mutex_unlock(&m->mu);
}

int rw_modbus_take_settings(rw_modbus *m, rw_regmap_settings *out)
{
    if (!m)
        return 0;
    int got = 0;
    pthread_mutex_lock(&m->mu);
    if (m->pending_gen != m->taken_gen) {
        *out = m->pending;
        m->taken_gen = m->pending_gen;
        got = 1;
    }
    pthread_mutex_unlock(&m->mu);
    return got;
}

void rw_modbus_link(rw_modbus *m, rw_regmap_link *out)
{
    pthread_mutex_lock(&m->mu);
    *out = m->link;
    pthread_mutex_unlock(&m->mu);
}

void rw_modbus_stop(rw_modbus *m)
{
    if (!m)
        return;
    if (m->started) {
        atomic_store(&m->stop, 1);
        pthread_join(m->thread, NULL);
    }
    pthread_mutex_destroy(&m->mu);
    if (m->map)
        modbus_mapping_free(m->map);
    for (int i = 0; i < 3; i++)
        free(m->buf[i]);
    free(m);
}
