/* rw_log.c - levelled, rate-limited log lines (see rw_log.h). */

#include "rw_log.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define LOG_KEYS 32
#define LOG_KEY_LEN 48

typedef struct {
    char key[LOG_KEY_LEN];
    double last_print; /* when a line of this key was last printed */
    long held;         /* events held back since then */
    long failures;     /* events since the last resolve */
} log_slot;

static FILE *g_sink;
static double (*g_clock)(void);
static rw_log_level g_max = RW_LOG_INFO;
static double g_interval = 60.0;
static int g_journal = -1;
static log_slot g_slots[LOG_KEYS];

static double mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

void rw_log_set_sink(FILE *f)
{
    g_sink = f;
}
void rw_log_set_clock(double (*now_s)(void))
{
    g_clock = now_s;
}
void rw_log_set_level(rw_log_level max)
{
    g_max = max;
}
int rw_log_enabled(rw_log_level lv)
{
    return lv <= g_max;
}
void rw_log_set_repeat_interval(double s)
{
    g_interval = s > 0 ? s : 0;
}
void rw_log_set_journal(int on)
{
    g_journal = on;
}
void rw_log_reset(void)
{
    memset(g_slots, 0, sizeof g_slots);
}

static double now(void)
{
    return g_clock ? g_clock() : mono_now();
}

static const char *level_name(rw_log_level lv)
{
    switch (lv) {
    case RW_LOG_ERROR:
        return "error";
    case RW_LOG_WARN:
        return "warning";
    case RW_LOG_INFO:
        return "info";
    default:
        return "debug";
    }
}

/* One line, whatever the message holds: newlines become spaces, and the
 * line is written with a single fputs so concurrent writers do not mix. */
static void emit(rw_log_level lv, const char *msg, const char *suffix)
{
    if (lv > g_max)
        return;
    FILE *f = g_sink ? g_sink : stderr;
    int journal = g_journal >= 0 ? g_journal : getenv("JOURNAL_STREAM") != NULL;
    char line[1200];
    if (journal)
        snprintf(line, sizeof line, "<%d>%s%s\n", (int)lv, msg, suffix ? suffix : "");
    else
        snprintf(line, sizeof line, "ripwatch: %s: %s%s\n", level_name(lv), msg,
                 suffix ? suffix : "");
    size_t n = strlen(line);
    for (size_t i = 0; i + 1 < n; i++)
        if (line[i] == '\n' || line[i] == '\r')
            line[i] = ' ';
    if (n && line[n - 1] != '\n')
        line[n - 1] = '\n'; /* truncated: still one line */
    fputs(line, f);
    fflush(f);
}

void rw_log(rw_log_level lv, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(lv, msg, NULL);
}

static log_slot *slot_for(const char *key, int create)
{
    log_slot *empty = NULL, *oldest = NULL;
    for (int i = 0; i < LOG_KEYS; i++) {
        log_slot *s = &g_slots[i];
        if (s->key[0] && strncmp(s->key, key, LOG_KEY_LEN - 1) == 0)
            return s;
        if (!s->key[0] && !empty)
            empty = s;
        if (s->key[0] && (!oldest || s->last_print < oldest->last_print))
            oldest = s;
    }
    if (!create)
        return NULL;
    log_slot *s = empty ? empty : oldest; /* the table is full: reuse the stalest */
    memset(s, 0, sizeof *s);
    snprintf(s->key, sizeof s->key, "%s", key);
    return s;
}

int rw_log_limited(rw_log_level lv, const char *key, const char *fmt, ...)
{
    log_slot *s = slot_for(key, 1);
    double t = now();
    s->failures++;
    if (s->failures > 1 && t - s->last_print < g_interval) {
        s->held++;
        return 0;
    }
    char msg[1024], suffix[96] = "";
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (s->held > 0)
        snprintf(suffix, sizeof suffix, " (%ld more like this in the last %.0f s)", s->held,
                 t - s->last_print);
    emit(lv, msg, suffix);
    s->last_print = t;
    s->held = 0;
    return 1;
}

long rw_log_resolved(const char *key, const char *fmt, ...)
{
    log_slot *s = slot_for(key, 0);
    if (!s || s->failures == 0)
        return 0;
    long n = s->failures;
    char msg[1024], suffix[64];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(suffix, sizeof suffix, " (after %ld failure%s)", n, n == 1 ? "" : "s");
    emit(RW_LOG_INFO, msg, suffix);
    memset(s, 0, sizeof *s);
    return n;
}
