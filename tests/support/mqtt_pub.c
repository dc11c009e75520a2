/* mqtt_pub.c - a driver of platform/rw_mqtt.c for tests/e2e/mqtt.sh: opens
 * the adapter on a broker and reads commands from standard input, one a
 * line:
 *
 *   TOPIC<TAB>PAYLOAD       publish one message
 *   !stream FROM TO MS      publish GeoJSON alert events n = FROM..TO on
 *                           ripwatch/test/alerts, MS milliseconds apart
 *   !threads T N FROM       T threads at once, each publishing N events
 *                           (n = FROM + thread * N + i)
 *   !wait S                 until nothing is queued, at most S seconds
 *   !sleep MS
 *   !stats                  print "stats published P delivered D dropped X
 *                           queued Q connected C max_publish_us U" (U: the
 *                           longest rw_mqtt_publish call since the last !stats)
 *
 * Every change of the adapter's state line is printed as "status: LINE". A
 * refused message prints one line on stderr and the driver goes on.
 *
 *   mqtt_pub SPEC [CLIENT_ID [CLOSE_WAIT_S]]
 *
 * At the end of input: rw_mqtt_close(CLOSE_WAIT_S, default 5), then
 * "closed undelivered N". Exit status 2 when the adapter does not open, 1
 * when a message was refused, else 0.
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_error.h"
#include "rw_mqtt.h"

static rw_mqtt *mq;
static pthread_mutex_t out_mu = PTHREAD_MUTEX_INITIALIZER;
static long max_ns;
static int status_seen, refused, done;

static long now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long)ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* (under out_mu) */
static void print_status(void)
{
    char line[700];
    int seq = rw_mqtt_status(mq, line, sizeof line);
    if (seq != status_seen) {
        status_seen = seq;
        printf("status: %s\n", line);
        fflush(stdout);
    }
}

static void *status_thread(void *arg)
{
    (void)arg;
    for (;;) {
        pthread_mutex_lock(&out_mu);
        int stop = done;
        if (!stop)
            print_status();
        pthread_mutex_unlock(&out_mu);
        if (stop)
            return NULL;
        sleep_ms(5);
    }
}

static void publish(const char *topic, const char *payload, long lineno)
{
    long t0 = now_ns();
    int rc = rw_mqtt_publish(mq, topic, payload, strlen(payload));
    long dt = now_ns() - t0;
    pthread_mutex_lock(&out_mu);
    if (dt > max_ns)
        max_ns = dt;
    if (rc) {
        char err[300];
        if (rw_mqtt_topic_check(topic, err, sizeof err) == 0)
            snprintf(err, sizeof err, "%s", rw_strerror(rc));
        fprintf(stderr, "mqtt_pub: line %ld: %s\n", lineno, err);
        refused = 1;
    }
    pthread_mutex_unlock(&out_mu);
}

static void event(long n, long lineno)
{
    char p[300];
    snprintf(p, sizeof p,
             "{\"type\":\"Feature\",\"geometry\":{\"type\":\"Point\",\"coordinates\":[-117.2571,"
             "32.8506]},\"properties\":{\"unit\":\"test\",\"event\":\"raised\",\"n\":%ld}}",
             n);
    publish("ripwatch/test/alerts", p, lineno);
}

typedef struct {
    long from, n, lineno;
} burst;

static void *burst_thread(void *arg)
{
    const burst *b = arg;
    for (long i = 0; i < b->n; i++)
        event(b->from + i, b->lineno);
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: mqtt_pub SPEC [CLIENT_ID [CLOSE_WAIT_S]]\n");
        return 2;
    }
    char err[300];
    if (rw_mqtt_open(argv[1], argc > 2 ? argv[2] : NULL, &mq, err, sizeof err) != 0) {
        fprintf(stderr, "mqtt_pub: %s\n", err);
        return 2;
    }
    double close_wait = argc > 3 ? atof(argv[3]) : 5.0;
    pthread_t st;
    pthread_create(&st, NULL, status_thread, NULL);
    char line[4096];
    long lineno = 0;
    while (fgets(line, sizeof line, stdin)) {
        lineno++;
        line[strcspn(line, "\n")] = '\0';
        long a = 0, b = 0, c = 0;
        if (sscanf(line, "!stream %ld %ld %ld", &a, &b, &c) == 3) {
            for (long n = a; n <= b; n++) {
                event(n, lineno);
                if (c > 0)
                    sleep_ms(c);
            }
        } else if (sscanf(line, "!threads %ld %ld %ld", &a, &b, &c) == 3 && a > 0 && a <= 16) {
            pthread_t th[16];
            burst bs[16];
            for (long t = 0; t < a; t++) {
                bs[t] = (burst){c + t * b, b, lineno};
                pthread_create(&th[t], NULL, burst_thread, &bs[t]);
            }
            for (long t = 0; t < a; t++)
                pthread_join(th[t], NULL);
        } else if (sscanf(line, "!wait %ld", &a) == 1) {
            long t0 = now_ns();
            rw_mqtt_stats s;
            do {
                sleep_ms(10);
                rw_mqtt_stats_get(mq, &s);
            } while (s.queued > 0 && now_ns() - t0 < a * 1000000000L);
        } else if (sscanf(line, "!sleep %ld", &a) == 1) {
            sleep_ms(a);
        } else if (strcmp(line, "!stats") == 0) {
            rw_mqtt_stats s;
            rw_mqtt_stats_get(mq, &s);
            pthread_mutex_lock(&out_mu);
            print_status();
            printf("stats published %ld delivered %ld dropped %ld queued %ld connected %d "
                   "max_publish_us %ld\n",
                   s.published, s.delivered, s.dropped, s.queued, s.connected, max_ns / 1000);
            fflush(stdout);
            max_ns = 0;
            pthread_mutex_unlock(&out_mu);
        } else {
            char *tab = strchr(line, '\t');
            if (!tab) {
                fprintf(stderr, "mqtt_pub: line %ld: expected TOPIC<TAB>PAYLOAD or a !command\n",
                        lineno);
                refused = 1;
                continue;
            }
            *tab = '\0';
            publish(line, tab + 1, lineno);
        }
    }
    pthread_mutex_lock(&out_mu);
    done = 1;
    pthread_mutex_unlock(&out_mu);
    pthread_join(st, NULL);
    long left = rw_mqtt_close(mq, close_wait);
    printf("closed undelivered %ld\n", left);
    return refused ? 1 : 0;
}
