/* rw_mqtt.h - an MQTT publisher (libmosquitto) for the base station: each
 * alert event to a broker, QoS 1, not retained, from any thread, never
 * waiting for the broker.
 *
 * The adapter's own thread does every libmosquitto call: it connects,
 * hands messages over and reconnects with back-off (1 s, 2 s, 4 s ... 30 s;
 * 1 s again after a connection that worked). rw_mqtt_publish() copies the
 * message and appends it to a bounded queue (RW_MQTT_QUEUE_MAX messages)
 * under a mutex held for a few pointer moves, and returns. While the broker
 * is down the queue fills; when it is full the oldest message not yet
 * handed to the broker is dropped and counted. A message leaves the queue only when the broker has
 * acknowledged it (PUBACK): one sent on a connection that is lost before its
 * PUBACK is sent again on the next one (at least once: a subscriber may see
 * it twice). After its PUBACK a message is the broker's (its persistence);
 * what is still queued at rw_mqtt_close's timeout is counted and freed.
 *
 * libmosquitto 2.0 does not queue a QoS 1 message published while it has no
 * connection (mosquitto_publish returns MOSQ_ERR_NO_CONN), and when
 * mosquitto_connect_async fails at once (connection refused) its own thread
 * (mosquitto_loop_start) does not connect later when the broker comes up;
 * so the queue and the reconnection are this module's, and each connection
 * is a new libmosquitto client with a clean session. A connection with no
 * CONNACK within 10 s is abandoned and retried; the name lookup of each
 * attempt (getaddrinfo) blocks the adapter's thread, never a caller.
 */
#ifndef RW_MQTT_H
#define RW_MQTT_H

#include <stddef.h>

#define RW_MQTT_QUEUE_MAX 1000 /* messages waiting or in flight */
#define RW_MQTT_INFLIGHT 20    /* handed to the broker, not yet acknowledged */
#define RW_MQTT_PORT 1883

typedef struct rw_mqtt rw_mqtt;

typedef struct {
    int connected;       /* 1 while a connection is up (CONNACK accepted) */
    long published;      /* messages rw_mqtt_publish accepted */
    long delivered;      /* acknowledged by the broker (PUBACK) */
    long dropped;        /* pushed out of the full queue, never sent */
    long queued;         /* waiting or in flight now */
    double down_since_s; /* seconds without a connection (0 while connected) */
} rw_mqtt_stats;

/* Parse "HOST[:PORT]" (port 1..65535, default 1883; an IPv6 address in
 * brackets: "[::1]:1883", "[::1]"). RW_EINVAL with one line in err. */
int rw_mqtt_parse_spec(const char *spec, char *host, size_t hostlen, int *port, char *err,
                       size_t errlen);

/* 0 when topic may be published to: not empty, valid UTF-8, no '+' or '#',
 * at most 65535 bytes; else RW_EINVAL with one line in err. */
int rw_mqtt_topic_check(const char *topic, char *err, size_t errlen);

/* Start the adapter's thread for broker spec (rw_mqtt_parse_spec) as client
 * client_id (e.g. "ripwatch-base-HOST-PID"; NULL: libmosquitto picks one).
 * Returns at once: the first connection is attempted in the thread, and a
 * broker that is down is retried. Fails (RW_EINVAL, RW_ENOMEM, RW_ERRNO)
 * only for a bad spec or when the thread cannot start. */
int rw_mqtt_open(const char *spec, const char *client_id, rw_mqtt **out, char *err, size_t errlen);

/* Queue one message (QoS 1, not retained); payload is copied. Returns 0 at
 * once whatever the broker's state (an older message may have been dropped
 * for it: rw_mqtt_stats), RW_EINVAL for a bad topic (rw_mqtt_topic_check)
 * or a payload over MQTT's limit, RW_ENOMEM. Safe from any thread. */
int rw_mqtt_publish(rw_mqtt *m, const char *topic, const char *payload, size_t len);

void rw_mqtt_stats_get(rw_mqtt *m, rw_mqtt_stats *st);

/* The last change of state as one line ("connected to H:P", "broker H:P
 * down: REASON; retrying"); returns a counter that changes whenever the line
 * does (0 before the first), so a caller prints each once. */
int rw_mqtt_status(rw_mqtt *m, char *line, size_t len);

/* Wait at most timeout_s for the queue to be delivered (still retrying a
 * broker that is down), then disconnect, stop the thread and free (a name
 * lookup in progress can make it longer). Returns the number of messages
 * left undelivered. NULL is fine (returns 0). */
long rw_mqtt_close(rw_mqtt *m, double timeout_s);

#endif
