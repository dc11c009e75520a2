/* rw_mqtt.c - the MQTT publisher (see rw_mqtt.h): a bounded queue the callers
 * fill, one thread that owns the libmosquitto client and empties it. */
#include "rw_mqtt.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mosquitto.h>

#include "rw_error.h"

#define LOOP_MS 50           /* the thread sees new messages and close this often */
#define KEEPALIVE_S 30       /* MQTT keep-alive: a broker silent for about twice this is dropped */
#define CONNECT_TIMEOUT_S 10 /* a connection with no CONNACK by then is abandoned */
#define BACKOFF_MIN_S 1.0
#define BACKOFF_MAX_S 30.0
#define MQTT_MAX_PACKET 268435455L /* MQTT's largest remaining length */

typedef struct msg {
    long seq; /* 1, 2, ... in publishing order */
    int mid;  /* libmosquitto's message id while in flight */
    size_t len;
    char *payload; /* after the topic, in the same block */
    char topic[];
} msg;

struct rw_mqtt {
    char host[256];
    int port;
    char hp[300]; /* "HOST:PORT" for messages */
    char *client_id;
    pthread_t thread;
    /* under mu: the queue (a ring of cap), the counters, the state line */
    pthread_mutex_t mu;
    pthread_cond_t cv; /* close(), to a thread waiting to retry */
    msg **pend;
    int cap, head, npend, nfl;
    long published, delivered, dropped;
    int connected;
    double down_t0;
    int stop;
    double deadline;
    char status[640];
    int status_seq;
    /* the thread's own */
    struct mosquitto *mosq;
    msg *fl[RW_MQTT_INFLIGHT];
    int up, lost;
    char reason[256];
    double attempt_t, backoff;
};

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static pthread_once_t lib_once = PTHREAD_ONCE_INIT;
static void lib_init(void)
{
    mosquitto_lib_init();
}

int rw_mqtt_parse_spec(const char *spec, char *host, size_t hostlen, int *port, char *err,
                       size_t errlen)
{
    const char *h = spec ? spec : "", *after;
    size_t hl;
    if (*h == '[') {
        const char *close = strchr(h, ']');
        if (!close || (close[1] != '\0' && close[1] != ':')) {
            rw_errf(err, errlen, "MQTT broker '%s': an IPv6 address is written [ADDR]:PORT", h);
            return RW_EINVAL;
        }
        h++;
        hl = (size_t)(close - h);
        after = close + 1;
    } else {
        const char *colon = strchr(h, ':');
        if (colon && strchr(colon + 1, ':')) {
            rw_errf(err, errlen, "MQTT broker '%s': an IPv6 address is written [ADDR]:PORT", h);
            return RW_EINVAL;
        }
        hl = colon ? (size_t)(colon - h) : strlen(h);
        after = h + hl;
    }
    if (hl == 0 || hl >= hostlen) {
        rw_errf(err, errlen, "MQTT broker '%s': expected HOST[:PORT] (%s)", spec ? spec : "",
                hl ? "host name too long" : "no host");
        return RW_EINVAL;
    }
    long pt = RW_MQTT_PORT;
    if (*after == ':') {
        char *end;
        errno = 0;
        pt = strtol(after + 1, &end, 10);
        if (after[1] < '0' || after[1] > '9' || *end || errno || pt < 1 || pt > 65535) {
            rw_errf(err, errlen, "MQTT broker '%s': the port must be a number 1..65535", spec);
            return RW_EINVAL;
        }
    }
    memcpy(host, h, hl);
    host[hl] = '\0';
    *port = (int)pt;
    return 0;
}

int rw_mqtt_topic_check(const char *topic, char *err, size_t errlen)
{
    if (!topic || !*topic) {
        rw_errf(err, errlen, "MQTT topic is empty");
        return RW_EINVAL;
    }
    size_t n = strlen(topic);
    if (n > 65535) {
        rw_errf(err, errlen, "MQTT topic '%.40s...' is %zu bytes (at most 65535)", topic, n);
        return RW_EINVAL;
    }
    if (mosquitto_validate_utf8(topic, (int)n) != MOSQ_ERR_SUCCESS) {
        rw_errf(err, errlen, "MQTT topic '%s' is not valid UTF-8", topic);
        return RW_EINVAL;
    }
    if (strpbrk(topic, "+#") || mosquitto_pub_topic_check(topic) != MOSQ_ERR_SUCCESS) {
        rw_errf(err, errlen,
                "MQTT topic '%s': '+' and '#' are wildcards, not allowed in a topic "
                "to publish to",
                topic);
        return RW_EINVAL;
    }
    return 0;
}


/* ---- the thread ---------------------------------------------------------- */

static void note_lost(rw_mqtt *m, const char *reason)
{
    if (!m->lost) {
        m->lost = 1;
        snprintf(m->reason, sizeof m->reason, "%s", reason);
        size_t n = strlen(m->reason);
        if (n && m->reason[n - 1] == '.')
            m->reason[n - 1] = '\0';
    }
}

static void on_connect(struct mosquitto *mosq, void *obj, int rc)
{
    (void)mosq;
    rw_mqtt *m = obj;
    if (rc != 0) {
        note_lost(m, mosquitto_connack_string(rc));
        return;
    }
    m->up = 1;
    m->backoff = BACKOFF_MIN_S;
    pthread_mutex_lock(&m->mu);
    m->connected = 1;
    snprintf(m->status, sizeof m->status, "connected to %s", m->hp);
    m->status_seq++;
    pthread_mutex_unlock(&m->mu);
}

static void on_disconnect(struct mosquitto *mosq, void *obj, int rc)
{
    (void)mosq;
    note_lost(obj, rc ? mosquitto_strerror(rc) : "disconnected");
}

static void on_publish(struct mosquitto *mosq, void *obj, int mid)
{
    (void)mosq;
    rw_mqtt *m = obj;
    for (int i = 0; i < RW_MQTT_INFLIGHT; i++) {
        if (m->fl[i] && m->fl[i]->mid == mid) {
            free(m->fl[i]);
            m->fl[i] = NULL;
            pthread_mutex_lock(&m->mu);
            m->nfl--;
            m->delivered++;
            pthread_mutex_unlock(&m->mu);
            return;
        }
    }
}

/* (under mu) put x back at the front of the queue */
static void push_front(rw_mqtt *m, msg *x)
{
    m->head = (m->head + m->cap - 1) % m->cap;
    m->pend[m->head] = x;
    m->npend++;
}

/* Hand the oldest waiting messages to libmosquitto, up to RW_MQTT_INFLIGHT
 * unacknowledged. */
static void hand_over(rw_mqtt *m)
{
    for (int slot = 0; slot < RW_MQTT_INFLIGHT && !m->lost; slot++) {
        if (m->fl[slot])
            continue;
        pthread_mutex_lock(&m->mu);
        msg *x = NULL;
        if (m->npend > 0) {
            x = m->pend[m->head];
            m->head = (m->head + 1) % m->cap;
            m->npend--;
            m->nfl++;
        }
        pthread_mutex_unlock(&m->mu);
        if (!x)
            return;
        int rc = mosquitto_publish(m->mosq, &x->mid, x->topic, (int)x->len, x->payload, 1, false);
        if (rc == MOSQ_ERR_SUCCESS) {
            m->fl[slot] = x;
            continue;
        }
        pthread_mutex_lock(&m->mu);
        m->nfl--;
        if (rc == MOSQ_ERR_PAYLOAD_SIZE || rc == MOSQ_ERR_INVAL || rc == MOSQ_ERR_MALFORMED_UTF8) {
            m->dropped++; /* never sendable */
            pthread_mutex_unlock(&m->mu);
            free(x);
            continue;
        }
        push_front(m, x);
        pthread_mutex_unlock(&m->mu);
        note_lost(m, mosquitto_strerror(rc));
    }
}

static int cmp_seq_desc(const void *a, const void *b)
{
    const msg *x = *(msg *const *)a, *y = *(msg *const *)b;
    return (x->seq < y->seq) - (x->seq > y->seq);
}

/* Discard the client; what was in flight waits again, in its order. */
static void end_session(rw_mqtt *m)
{
    if (m->mosq) {
        mosquitto_destroy(m->mosq);
        m->mosq = NULL;
    }
    msg *back[RW_MQTT_INFLIGHT];
    int n = 0;
    for (int i = 0; i < RW_MQTT_INFLIGHT; i++) {
        if (m->fl[i])
            back[n++] = m->fl[i];
        m->fl[i] = NULL;
    }
    qsort(back, (size_t)n, sizeof back[0], cmp_seq_desc);
    pthread_mutex_lock(&m->mu);
    for (int i = 0; i < n; i++)
        push_front(m, back[i]);
    m->nfl = 0;
    if (m->up || m->status_seq == 0) {
        if (m->up)
            m->down_t0 = mono_s();
        snprintf(m->status, sizeof m->status, "broker %s down: %s; retrying", m->hp, m->reason);
        m->status_seq++;
    }
    m->connected = 0;
    pthread_mutex_unlock(&m->mu);
    m->up = 0;
    m->lost = 0;
}

static int start_session(rw_mqtt *m)
{
    m->mosq = mosquitto_new(m->client_id, true, m);
    if (!m->mosq) {
        note_lost(m, errno == ENOMEM ? "out of memory" : "cannot create the client");
        return -1;
    }
    mosquitto_connect_callback_set(m->mosq, on_connect);
    mosquitto_disconnect_callback_set(m->mosq, on_disconnect);
    mosquitto_publish_callback_set(m->mosq, on_publish);
    m->attempt_t = mono_s();
    int rc = mosquitto_connect_async(m->mosq, m->host, m->port, KEEPALIVE_S);
    if (rc != MOSQ_ERR_SUCCESS) {
        note_lost(m, rc == MOSQ_ERR_EAI ? "cannot resolve the host name" : mosquitto_strerror(rc));
        return -1;
    }
    return 0;
}

static void *run(void *arg)
{
    rw_mqtt *m = arg;
    double next_try = 0;
    m->backoff = BACKOFF_MIN_S;
    for (;;) {
        double now = mono_s();
        pthread_mutex_lock(&m->mu);
        int stop = m->stop, empty = m->npend + m->nfl == 0;
        double deadline = m->deadline;
        if (stop && (empty || now >= deadline)) {
            pthread_mutex_unlock(&m->mu);
            break;
        }
        if (!m->mosq && now < next_try) {
            double until = stop && deadline < next_try ? deadline : next_try;
            struct timespec ts;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            double d = until - now;
            ts.tv_sec += (time_t)d;
            ts.tv_nsec += (long)((d - (double)(time_t)d) * 1e9);
            if (ts.tv_nsec >= 1000000000L) {
                ts.tv_sec++;
                ts.tv_nsec -= 1000000000L;
            }
            pthread_cond_timedwait(&m->cv, &m->mu, &ts);
            pthread_mutex_unlock(&m->mu);
            continue;
        }
        pthread_mutex_unlock(&m->mu);
        if (!m->mosq)
            start_session(m);
        if (m->mosq && !m->lost) {
            if (m->up)
                hand_over(m);
            int rc = mosquitto_loop(m->mosq, LOOP_MS, 1);
            if (rc != MOSQ_ERR_SUCCESS)
                note_lost(m, mosquitto_strerror(rc));
            else if (!m->up && mono_s() - m->attempt_t > CONNECT_TIMEOUT_S)
                note_lost(m, "no answer to CONNECT in 10 s");
        }
        if (m->lost) {
            end_session(m);
            next_try = mono_s() + m->backoff;
            m->backoff = m->backoff * 2 > BACKOFF_MAX_S ? BACKOFF_MAX_S : m->backoff * 2;
        }
    }
    if (m->mosq && m->up) {
        mosquitto_disconnect(m->mosq);
        double t0 = mono_s();
        while (!m->lost && mono_s() - t0 < 1.0 &&
               mosquitto_loop(m->mosq, LOOP_MS, 1) == MOSQ_ERR_SUCCESS)
            ;
    }
    if (m->mosq) {
        mosquitto_destroy(m->mosq);
        m->mosq = NULL;
    }
    return NULL;
}

/* ---- the callers' side --------------------------------------------------- */

static void free_all(rw_mqtt *m)
{
    for (int i = 0; i < RW_MQTT_INFLIGHT; i++)
        free(m->fl[i]);
    if (m->pend)
        for (int i = 0; i < m->npend; i++)
            free(m->pend[(m->head + i) % m->cap]);
    free(m->pend);
    free(m->client_id);
    pthread_cond_destroy(&m->cv);
    pthread_mutex_destroy(&m->mu);
    free(m);
}

int rw_mqtt_open(const char *spec, const char *client_id, rw_mqtt **out, char *err, size_t errlen)
{
    *out = NULL;
    rw_mqtt *m = calloc(1, sizeof *m);
    if (!m) {
        rw_errf(err, errlen, "MQTT broker %s: out of memory", spec);
        return RW_ENOMEM;
    }
    int rc = rw_mqtt_parse_spec(spec, m->host, sizeof m->host, &m->port, err, errlen);
    if (rc) {
        free(m);
        return rc;
    }
    snprintf(m->hp, sizeof m->hp, strchr(m->host, ':') ? "[%s]:%d" : "%s:%d", m->host, m->port);
    pthread_mutex_init(&m->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&m->cv, &ca);
    pthread_condattr_destroy(&ca);
    m->cap = RW_MQTT_QUEUE_MAX;
    m->pend = calloc((size_t)m->cap, sizeof *m->pend);
    m->client_id = client_id && *client_id ? strdup(client_id) : NULL;
    if (!m->pend || (client_id && *client_id && !m->client_id)) {
        free_all(m);
        rw_errf(err, errlen, "MQTT broker %s: out of memory", spec);
        return RW_ENOMEM;
    }
    m->down_t0 = mono_s();
    pthread_once(&lib_once, lib_init);
    rc = pthread_create(&m->thread, NULL, run, m);
    if (rc) {
        free_all(m);
        rw_errf(err, errlen, "MQTT broker %s: cannot start its thread: %s", spec, strerror(rc));
        return RW_ERRNO(rc);
    }
    *out = m;
    return 0;
}

int rw_mqtt_publish(rw_mqtt *m, const char *topic, const char *payload, size_t len)
{
    if (!m || rw_mqtt_topic_check(topic, NULL, 0) || (len && !payload))
        return RW_EINVAL;
    size_t tl = strlen(topic);
    if (len > (size_t)(MQTT_MAX_PACKET - 4) - tl)
        return RW_EINVAL;
    msg *x = malloc(sizeof *x + tl + 1 + len);
    if (!x)
        return RW_ENOMEM;
    memcpy(x->topic, topic, tl + 1);
    x->payload = x->topic + tl + 1;
    if (len)
        memcpy(x->payload, payload, len);
    x->len = len;
    x->mid = 0;
    msg *old = NULL;
    pthread_mutex_lock(&m->mu);
    if (m->npend + m->nfl >= m->cap && m->npend > 0) {
        old = m->pend[m->head];
        m->head = (m->head + 1) % m->cap;
        m->npend--;
        m->dropped++;
    }
    x->seq = ++m->published;
    m->pend[(m->head + m->npend) % m->cap] = x;
    m->npend++;
    pthread_mutex_unlock(&m->mu);
    free(old);
    return 0;
}

void rw_mqtt_stats_get(rw_mqtt *m, rw_mqtt_stats *st)
{
    memset(st, 0, sizeof *st);
    if (!m)
        return;
    pthread_mutex_lock(&m->mu);
    st->connected = m->connected;
    st->published = m->published;
    st->delivered = m->delivered;
    st->dropped = m->dropped;
    st->queued = m->npend + m->nfl;
    st->down_since_s = m->connected ? 0.0 : mono_s() - m->down_t0;
    pthread_mutex_unlock(&m->mu);
}

int rw_mqtt_status(rw_mqtt *m, char *line, size_t len)
{
    if (!m) {
        if (len)
            line[0] = '\0';
        return 0;
    }
    pthread_mutex_lock(&m->mu);
    if (len)
        snprintf(line, len, "%s", m->status);
    int seq = m->status_seq;
    pthread_mutex_unlock(&m->mu);
    return seq;
}

long rw_mqtt_close(rw_mqtt *m, double timeout_s)
{
    if (!m)
        return 0;
    pthread_mutex_lock(&m->mu);
    m->stop = 1;
    m->deadline = mono_s() + (timeout_s > 0 ? timeout_s : 0);
    pthread_cond_signal(&m->cv);
    pthread_mutex_unlock(&m->mu);
    pthread_join(m->thread, NULL);
    long left = m->npend;
    for (int i = 0; i < RW_MQTT_INFLIGHT; i++)
        left += m->fl[i] != NULL;
    free_all(m);
    return left;
}
