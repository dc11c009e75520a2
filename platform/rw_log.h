/* rw_log.h - one line per event on stderr, with a level, and no flood
 * when a fault repeats.
 *
 * Lines look like "ripwatch: warning: v4l2:/dev/video0: ..." on a terminal.
 * Under systemd (JOURNAL_STREAM set, i.e. stderr is the journal) each line
 * starts with the syslog priority "<3>", "<4>", "<6>" or "<7>" instead,
 * which journald turns into the entry's priority (journalctl -p warning).
 *
 * Rate limiting is by a caller-chosen key ("capture", "snapshot", ...):
 * rw_log_limited() prints the first event of a key, then at most one per
 * interval, saying how many were held back; rw_log_resolved() ends the
 * episode ("... recovered after N failures"). A small fixed table, no
 * allocation. */
#ifndef RW_LOG_H
#define RW_LOG_H

#include <stdio.h>

typedef enum { RW_LOG_ERROR = 3, RW_LOG_WARN = 4, RW_LOG_INFO = 6, RW_LOG_DEBUG = 7 } rw_log_level;

/* Where lines go (default stderr) and the clock used for rate limiting
 * (default CLOCK_MONOTONIC in seconds); for tests. NULL restores. */
void rw_log_set_sink(FILE *f);
void rw_log_set_clock(double (*now_s)(void));
/* Lines above this level are dropped (default RW_LOG_INFO; --verbose sets
 * RW_LOG_DEBUG). rw_log_enabled(lv): 1 when a line at lv would be printed
 * (so a caller can skip formatting one that would not). */
void rw_log_set_level(rw_log_level max);
int rw_log_enabled(rw_log_level lv);
/* Seconds between two lines of the same key (default 60). */
void rw_log_set_repeat_interval(double s);
/* 1: syslog priority prefixes; 0: "ripwatch: level: "; -1 (default):
 * prefixes when JOURNAL_STREAM is set. */
void rw_log_set_journal(int on);

void rw_log(rw_log_level lv, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Returns 1 when the line was printed, 0 when held back. */
int rw_log_limited(rw_log_level lv, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The fault of key is over: prints the line (at INFO) only when the key had
 * failed since the last rw_log_resolved(); returns the failure count. */
long rw_log_resolved(const char *key, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Forget every key (tests). */
void rw_log_reset(void);

#endif
