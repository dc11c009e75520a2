/* mbprobe.c - a hostile Modbus client for tests/e2e/modbus.sh: real
 * libmodbus on this end too, plus raw bytes written straight to the line.
 *
 *   mbprobe --port DEV|tcp:HOST:PORT --bad-traffic [--slave N]
 *       wrong slave id, illegal functions, illegal and overlapping addresses,
 *       too many registers, out-of-range single and multiple writes (and a
 *       read-back that nothing changed), truncated frames, bad CRC, random
 *       bytes; after each, a good request must still be answered.
 *   mbprobe --port SPEC --write ADDR=VALUE
 *       one accepted write, then wait until the status reports it applied.
 *   mbprobe --port SPEC --status
 *       print the status block and the ground block's flags and drone
 *       position as "key value" lines.
 *   mbprobe --port SPEC --dump
 *       wait (up to 120 s) until a replay reports it has finished, then print
 *       every register of the map as "address value" lines: the status block
 *       without what depends on the clock or on this client (uptime, rate,
 *       start time, link counters), the ground block, every alert slot, the
 *       heatmap's header and grid. Two builds that serve the same state
 *       print the same lines (tools/same_bits.sh).
 *   mbprobe --port SPEC --ground
 *       wait (up to 120 s) until a replay reports it has finished; reads
 *       around the ground block must be exceptions; then print the ground
 *       block decoded (rw_regmap_decode_ground) and the listed alerts'
 *       positions as "key value..." lines.
 *   mbprobe --port SPEC --poll LOG
 *       read the status block every 20 ms until SIGTERM/SIGINT (the soak
 *       test's client); LOG gets "t_s frames active state" whenever frames
 *       (every 1000th), active or state change; at the end prints "polls N",
 *       "answered N", "unanswered N", "longest_gap_s X" and exits 1 if any
 *       request went unanswered.
 * Prints "  ok: ..." / "  FAIL: ..." lines; exit status 1 if anything failed.
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <modbus/modbus.h>

#include "rw_modbus.h"
#include "rw_regmap.h"

static int fails;
static modbus_t *ctx;
static int is_tcp, slave = 1;
static char host[256];
static int tcp_port;
static const char *port;

static void check(int cond, const char *what)
{
    printf("  %s: %s\n", cond ? "ok" : "FAIL", what);
    if (!cond)
        fails++;
    fflush(stdout);
}

static void msleep(int ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static modbus_t *open_ctx(void)
{
    modbus_t *c;
    if (is_tcp) {
        char p[16];
        snprintf(p, sizeof p, "%d", tcp_port);
        c = modbus_new_tcp_pi(host, p);
    } else {
        c = modbus_new_rtu(port, 115200, 'N', 8, 1);
    }
    if (!c)
        return NULL;
    modbus_set_slave(c, slave);
    modbus_set_response_timeout(c, 0, 700000);
    for (int i = 0; i < 50; i++) { /* the server may still be starting */
        if (modbus_connect(c) == 0)
            return c;
        msleep(100);
    }
    modbus_free(c);
    return NULL;
}

/* A good request: read the status block (a few tries: after garbage the
 * server may still be discarding). */
static int status_ok(uint16_t *st)
{
    uint16_t tmp[RW_IR_STATUS_LEN];
    if (!st)
        st = tmp;
    for (int i = 0; i < 4; i++) {
        if (modbus_read_input_registers(ctx, 0, RW_IR_STATUS_LEN, st) == RW_IR_STATUS_LEN &&
            st[RW_IR_VERSION] == RW_REGMAP_VERSION)
            return 1;
        msleep(300); /* let a late answer arrive, then drop it */
        modbus_flush(ctx);
    }
    return 0;
}

static int raw_exception(const uint8_t *pdu, int len, int want)
{
    uint8_t req[MODBUS_MAX_ADU_LENGTH], rsp[MODBUS_MAX_ADU_LENGTH];
    req[0] = (uint8_t)slave;
    memcpy(req + 1, pdu, (size_t)len);
    if (modbus_send_raw_request(ctx, req, len + 1) < 0)
        return 0;
    int rc = modbus_receive_confirmation(ctx, rsp);
    int hl = modbus_get_header_length(ctx);
    return rc > hl + 1 && rsp[hl] == (pdu[0] | 0x80) && rsp[hl + 1] == want;
}

/* A raw PDU that must get no answer at all (the response times out). */
static int raw_no_answer(const uint8_t *pdu, int len)
{
    uint8_t req[MODBUS_MAX_ADU_LENGTH], rsp[MODBUS_MAX_ADU_LENGTH];
    req[0] = (uint8_t)slave;
    memcpy(req + 1, pdu, (size_t)len);
    if (modbus_send_raw_request(ctx, req, len + 1) < 0)
        return 0;
    modbus_set_response_timeout(ctx, 0, 800000);
    int rc = modbus_receive_confirmation(ctx, rsp);
    modbus_set_response_timeout(ctx, 0, 700000);
    return rc < 0 && errno == ETIMEDOUT;
}

static uint16_t crc16(const uint8_t *b, int n)
{
    uint16_t c = 0xFFFF;
    for (int i = 0; i < n; i++) {
        c ^= b[i];
        for (int k = 0; k < 8; k++)
            c = (c & 1) ? (uint16_t)((c >> 1) ^ 0xA001) : (uint16_t)(c >> 1);
    }
    return c;
}

/* Raw bytes on the RTU line; then the server must not answer. */
static int raw_silence(const uint8_t *b, int n)
{
    int fd = modbus_get_socket(ctx);
    modbus_flush(ctx);
    if (write(fd, b, (size_t)n) != n)
        return 0;
    uint8_t rsp[MODBUS_MAX_ADU_LENGTH];
    modbus_set_response_timeout(ctx, 0, 800000);
    int rc = modbus_receive_confirmation(ctx, rsp);
    modbus_set_response_timeout(ctx, 0, 700000);
    return rc < 0 && errno == ETIMEDOUT;
}

static void bad_traffic(void)
{
    uint16_t st[RW_IR_STATUS_LEN], hr[RW_HR_COUNT], hr2[RW_HR_COUNT], r[130];
    check(status_ok(st), "status block readable (map version 1)");
    unsigned frames0 = rw_regmap_u32(st + RW_IR_FRAMES), bad0 = st[RW_IR_LINK_BAD];
    printf("  frames processed when the traffic starts: %u\n", frames0);
    check(modbus_read_registers(ctx, 0, RW_HR_COUNT, hr) == RW_HR_COUNT, "settings readable");

    /* illegal functions */
    uint8_t b[8];
    check(modbus_read_bits(ctx, 0, 8, b) < 0 && errno == EMBXILFUN,
          "read coils -> ILLEGAL FUNCTION");
    check(modbus_write_bit(ctx, 0, 1) < 0 && errno == EMBXILFUN, "write coil -> ILLEGAL FUNCTION");
    uint8_t f41[] = {0x41};
    check(raw_exception(f41, 1, MODBUS_EXCEPTION_ILLEGAL_FUNCTION),
          "function 0x41 -> ILLEGAL FUNCTION");
    uint8_t f83[] = {0x83}; /* an exception answer's code: its exception answer would not fit */
    check(raw_no_answer(f83, 1), "function 0x83 -> no answer");
    check(status_ok(NULL), "good request answered after function 0x83");
    uint16_t w[2] = {1, 2};
    check(modbus_write_and_read_registers(ctx, 0, 1, w, 0, 2, r) < 0 && errno == EMBXILFUN,
          "write-and-read (0x17) -> ILLEGAL FUNCTION");
    /* illegal and overlapping addresses, quantities */
    check(modbus_read_input_registers(ctx, 80, 1, r) < 0 && errno == EMBXILADD,
          "read in the gap after the ground block -> ILLEGAL ADDRESS");
    check(modbus_read_input_registers(ctx, 30, 4, r) < 0 && errno == EMBXILADD,
          "read overlapping the end of status -> ILLEGAL ADDRESS");
    check(modbus_read_input_registers(ctx, RW_IR_GROUND + RW_IR_GROUND_LEN - 2, 4, r) < 0 &&
              errno == EMBXILADD,
          "read overlapping the end of the ground block -> ILLEGAL ADDRESS");
    check(modbus_read_input_registers(ctx, 60000, 10, r) < 0 && errno == EMBXILADD,
          "read at 60000 -> ILLEGAL ADDRESS");
    check(modbus_read_registers(ctx, 0, RW_HR_COUNT + 1, r) < 0 && errno == EMBXILADD,
          "read past the settings -> ILLEGAL ADDRESS");
    uint8_t q126[] = {0x04, 0x00, 0x00, 0x00, 126};
    check(raw_exception(q126, 5, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE),
          "read of 126 registers -> ILLEGAL DATA VALUE");
    uint8_t q0[] = {0x04, 0x00, 0x00, 0x00, 0};
    check(raw_exception(q0, 5, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE),
          "read of 0 registers -> ILLEGAL DATA VALUE");
    /* out-of-range writes change nothing */
    check(modbus_write_register(ctx, RW_HR_THRESHOLD, 1001) < 0 && errno == EMBXILVAL,
          "threshold 1001 -> ILLEGAL DATA VALUE");
    check(modbus_write_register(ctx, RW_HR_MIN_AREA, 0) < 0 && errno == EMBXILVAL,
          "minimum area 0 -> ILLEGAL DATA VALUE");
    check(modbus_write_register(ctx, RW_HR_WINDOW, (uint16_t)(hr[RW_HR_WINDOW] + 10)) < 0 &&
              errno == EMBXILVAL,
          "another window length -> ILLEGAL DATA VALUE");
    uint16_t multi[RW_HR_COUNT];
    memcpy(multi, hr, sizeof multi);
    multi[RW_HR_THRESHOLD] = 700; /* valid ... */
    multi[RW_HR_PERSIST] = 60001; /* ... but this one is not */
    check(modbus_write_registers(ctx, 0, RW_HR_COUNT, multi) < 0 && errno == EMBXILVAL,
          "multiple write with one bad value -> ILLEGAL DATA VALUE");
    check(modbus_write_register(ctx, RW_HR_COUNT + 3, 1) < 0 && errno == EMBXILADD,
          "write past the settings -> ILLEGAL ADDRESS");
    check(modbus_read_registers(ctx, 0, RW_HR_COUNT, hr2) == RW_HR_COUNT &&
              memcmp(hr, hr2, sizeof hr) == 0,
          "settings unchanged after the refused writes");

    if (!is_tcp) {
        /* wrong slave id: no answer at all */
        modbus_set_slave(ctx, slave == 7 ? 8 : 7);
        check(modbus_read_input_registers(ctx, 0, 2, r) < 0 && errno == ETIMEDOUT,
              "wrong slave id: ignored (timeout)");
        modbus_set_slave(ctx, slave);
        check(status_ok(NULL), "good request answered after the wrong slave id");
        /* broadcast (slave 0): never answered; an out-of-range value changes nothing */
        uint8_t bc[8] = {0x00, 0x06, 0x00, RW_HR_THRESHOLD, 0x03, 0xE9}; /* 1001 */
        uint16_t bcc = crc16(bc, 6);
        bc[6] = (uint8_t)(bcc & 0xFF);
        bc[7] = (uint8_t)(bcc >> 8);
        check(raw_silence(bc, 8), "broadcast write: not answered");
        check(modbus_read_registers(ctx, 0, RW_HR_COUNT, hr2) == RW_HR_COUNT &&
                  memcmp(hr, hr2, sizeof hr) == 0,
              "broadcast out-of-range write changed nothing");
        /* bad CRC */
        uint8_t fr[8] = {(uint8_t)slave, 0x04, 0x00, 0x00, 0x00, 0x02};
        uint16_t c = crc16(fr, 6);
        fr[6] = (uint8_t)(c & 0xFF);
        fr[7] = (uint8_t)((c >> 8) ^ 0x5A);
        check(raw_silence(fr, 8), "bad CRC: ignored (no answer)");
        check(status_ok(NULL), "good request answered after a bad CRC");
        /* truncated frame */
        fr[7] = (uint8_t)(c >> 8);
        check(raw_silence(fr, 5), "truncated frame: ignored (no answer)");
        check(status_ok(NULL), "good request answered after a truncated frame");
        /* random bytes */
        uint8_t junk[3000];
        srand(42);
        for (size_t i = 0; i < sizeof junk; i++)
            junk[i] = (uint8_t)rand();
        int fd = modbus_get_socket(ctx);
        for (int k = 0; k < 3; k++) {
            check(write(fd, junk + k * 1000, 1000) == 1000, "1000 random bytes written");
            msleep(50);
        }
        msleep(1200);
        modbus_flush(ctx);
        check(status_ok(st), "good request answered after random bytes");
        printf("  bad frames counted by the server: %u -> %u\n", bad0, st[RW_IR_LINK_BAD]);
        check(st[RW_IR_LINK_BAD] > bad0, "the server's status counts the bad frames");
    } else {
        /* TCP: a truncated frame and garbage on their own connections; the
         * server drops them and keeps serving this one */
        modbus_t *c2 = open_ctx();
        int fd = c2 ? modbus_get_socket(c2) : -1;
        uint8_t half[] = {0x00, 0x01, 0x00, 0x00, 0x00, 0x06, 0x01, 0x04};
        check(fd >= 0 && write(fd, half, sizeof half) == (ssize_t)sizeof half,
              "truncated TCP frame sent");
        msleep(200);
        if (c2) {
            modbus_close(c2);
            modbus_free(c2);
        }
        modbus_t *c3 = open_ctx();
        fd = c3 ? modbus_get_socket(c3) : -1;
        uint8_t junk[2000];
        srand(43);
        for (size_t i = 0; i < sizeof junk; i++)
            junk[i] = (uint8_t)rand();
        check(fd >= 0 && write(fd, junk, sizeof junk) == (ssize_t)sizeof junk,
              "random bytes on a TCP connection");
        msleep(700);
        if (c3) {
            modbus_close(c3);
            modbus_free(c3);
        }
        check(status_ok(st), "good request answered after the broken connections");
    }
    check(status_ok(st), "status still readable at the end");
    printf("  frames processed when the traffic ends: %u\n", rw_regmap_u32(st + RW_IR_FRAMES));
}

static int write_one(const char *spec)
{
    int addr, val;
    if (sscanf(spec, "%d=%d", &addr, &val) != 2)
        return 2;
    uint16_t st[RW_IR_STATUS_LEN];
    check(status_ok(st), "status readable");
    uint16_t gen0 = st[RW_IR_SETTINGS_GEN];
    check(modbus_write_register(ctx, addr, (uint16_t)val) == 1, "write accepted");
    uint16_t back;
    check(modbus_read_registers(ctx, addr, 1, &back) == 1 && back == val, "value reads back");
    int applied = 0;
    for (int i = 0; i < 50 && !applied; i++) {
        if (status_ok(st) && st[RW_IR_SETTINGS_GEN] != gen0)
            applied = 1;
        else
            msleep(100);
    }
    check(applied, "status reports the setting applied");
    return 0;
}

static void print_status(void)
{
    uint16_t st[RW_IR_STATUS_LEN];
    if (!status_ok(st)) {
        check(0, "status readable");
        return;
    }
    rw_regmap_snapshot s;
    rw_regmap_link l;
    rw_regmap_decode_status(st, &s, &l);
    printf("state %u\nframes %u\nactive %u\nseq %u\nheat_seq %u\nsettings_gen %u\nlink_bad %u\n"
           "requests %u\npose %u\npose_age_ds %u\nglare_pm %u\n",
           s.state, s.frames, s.active, s.seq, s.heat_seq, s.settings_gen, l.bad, l.requests,
           s.pose, s.pose_age_ds, s.glare_pm);
    uint16_t r[RW_IR_GROUND_LEN];
    if (modbus_read_input_registers(ctx, RW_IR_GROUND, RW_IR_GROUND_LEN, r) != RW_IR_GROUND_LEN) {
        check(0, "ground block readable");
        return;
    }
    rw_regmap_ground g;
    rw_regmap_decode_ground(r, &g);
    printf("ground_flags %u\nground_lat %.7f\nground_lon %.7f\n", g.flags, g.lat_deg, g.lon_deg);
}

static volatile sig_atomic_t poll_stop;

static void on_poll_stop(int sig)
{
    (void)sig;
    poll_stop = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int poll_loop(const char *log_path)
{
    FILE *log = fopen(log_path, "w");
    if (!log) {
        fprintf(stderr, "mbprobe: %s: %s\n", log_path, strerror(errno));
        return 1;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_poll_stop;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    long polls = 0, answered = 0, unanswered = 0;
    double t0 = now_s(), last_ok = t0, gap = 0;
    unsigned last_frames = 0, last_active = 99999, last_state = 99999;
    while (!poll_stop) {
        uint16_t st[RW_IR_STATUS_LEN];
        polls++;
        if (modbus_read_input_registers(ctx, 0, RW_IR_STATUS_LEN, st) == RW_IR_STATUS_LEN &&
            st[RW_IR_VERSION] == RW_REGMAP_VERSION) {
            answered++;
            double t = now_s();
            if (t - last_ok > gap)
                gap = t - last_ok;
            last_ok = t;
            unsigned fr = rw_regmap_u32(st + RW_IR_FRAMES), ac = st[RW_IR_ACTIVE],
                     sta = st[RW_IR_STATE];
            if (fr / 1000 != last_frames / 1000 || ac != last_active || sta != last_state) {
                fprintf(log, "%.3f %u %u %u\n", t - t0, fr, ac, sta);
                fflush(log);
            }
            last_frames = fr;
            last_active = ac;
            last_state = sta;
        } else if (!poll_stop) {
            unanswered++;
            fprintf(log, "%.3f unanswered: %s\n", now_s() - t0, modbus_strerror(errno));
            fflush(log);
        }
        msleep(20);
    }
    double t = now_s();
    if (t - last_ok > gap)
        gap = t - last_ok;
    fclose(log);
    printf("polls %ld\nanswered %ld\nunanswered %ld\nlongest_gap_s %.3f\nseconds %.1f\n", polls,
           answered, unanswered, gap, t - t0);
    return unanswered ? 1 : 0;
}

/* Registers first .. first + n - 1 into out, in reads of at most
 * RW_MB_MAX_READ. */
static int read_span(int first, int n, uint16_t *out)
{
    for (int k = 0; k < n; k += RW_MB_MAX_READ) {
        int m = n - k < RW_MB_MAX_READ ? n - k : RW_MB_MAX_READ;
        if (modbus_read_input_registers(ctx, first + k, m, out + k) != m)
            return 0;
    }
    return 1;
}

/* Wait (up to 120 s) for the replay's final state into st. */
static int wait_finished(uint16_t *st)
{
    for (int i = 0; i < 1200; i++) {
        if (status_ok(st) && st[RW_IR_STATE] == RW_STATE_FINISHED)
            break;
        msleep(100);
    }
    check(st[RW_IR_STATE] == RW_STATE_FINISHED, "the replay finished");
    return !fails;
}

static void ground(void)
{
    uint16_t st[RW_IR_STATUS_LEN], r[RW_IR_GROUND_LEN + 2];
    if (!wait_finished(st))
        return;
    check(st[RW_IR_GROUND_BASE_REG] == RW_IR_GROUND, "status says where the ground block is");
    check(modbus_read_input_registers(ctx, RW_IR_GROUND - 1, 2, r) < 0 && errno == EMBXILADD,
          "read from the gap into the ground block -> ILLEGAL ADDRESS");
    check(modbus_read_input_registers(ctx, RW_IR_GROUND, RW_IR_GROUND_LEN + 1, r) < 0 &&
              errno == EMBXILADD,
          "read past the ground block -> ILLEGAL ADDRESS");
    check(modbus_read_input_registers(ctx, RW_IR_GROUND + RW_GR_POINTS, 1, r) == 1,
          "one register inside the ground block");
    if (!(modbus_read_input_registers(ctx, RW_IR_GROUND, RW_IR_GROUND_LEN, r) ==
          RW_IR_GROUND_LEN)) {
        check(0, "ground block read in one request");
        return;
    }
    rw_regmap_ground g;
    rw_regmap_decode_ground(r, &g);
    printf(
        "grid %u %u\nground_seq %u\nflags %u\nlat %.7f\nlon %.7f\nheight_m %.1f\nheading_deg %.1f\n"
        "pitch_deg %.1f\n",
        st[RW_IR_HEAT_W_MIRROR], st[RW_IR_HEAT_H_MIRROR], g.seq, g.flags, g.lat_deg, g.lon_deg,
        g.height_m, g.heading_deg, g.pitch_deg);
    for (int k = 0; k < 4; k++)
        printf("point %d %.2f %.2f %.7f %.7f\n", k, g.pt[k].u, g.pt[k].v, g.pt[k].lat_deg,
               g.pt[k].lon_deg);
    int n = st[RW_IR_LISTED];
    for (int i = 0; i < n; i++) {
        uint16_t a[RW_ALERT_STRIDE];
        rw_regmap_alert al;
        if (modbus_read_input_registers(ctx, st[RW_IR_ALERT_BASE_REG] + i * RW_ALERT_STRIDE,
                                        RW_ALERT_STRIDE, a) != RW_ALERT_STRIDE) {
            check(0, "alert slot read");
            return;
        }
        rw_regmap_decode_alert(a, &al);
        if (al.flags & RW_AL_FLAG_GEO)
            printf("alert %u %.7f %.7f\n", al.id, al.lat_e7 / 1e7, al.lon_e7 / 1e7);
    }
}

static void dump(void)
{
    uint16_t st[RW_IR_STATUS_LEN];
    if (!wait_finished(st))
        return;
    for (int a = 0; a < RW_IR_STATUS_LEN; a++) {
        int clock = a == RW_IR_UPTIME || a == RW_IR_UPTIME + 1 || a == RW_IR_FPS ||
                    a == RW_IR_START_UNIX || a == RW_IR_START_UNIX + 1 ||
                    (a >= RW_IR_LINK_STATE && a <= RW_IR_REQUESTS);
        if (!clock)
            printf("%d %u\n", a, st[a]);
    }
    static uint16_t r[RW_REGMAP_MAX_ALERTS * RW_ALERT_STRIDE + RW_HT_HEADER + RW_REGMAP_MAX_CELLS];
    check(read_span(RW_IR_GROUND, RW_IR_GROUND_LEN, r), "ground block read");
    for (int k = 0; k < RW_IR_GROUND_LEN && !fails; k++)
        printf("%d %u\n", RW_IR_GROUND + k, r[k]);
    int na = st[RW_IR_ALERT_SLOTS] * st[RW_IR_ALERT_STRIDE_REG];
    check(na <= RW_REGMAP_MAX_ALERTS * RW_ALERT_STRIDE &&
              read_span(st[RW_IR_ALERT_BASE_REG], na, r),
          "alert slots read");
    for (int k = 0; k < na && !fails; k++)
        printf("%d %u\n", st[RW_IR_ALERT_BASE_REG] + k, r[k]);
    int nh = RW_HT_HEADER +
             (st[RW_IR_HEAT_W_MIRROR] * st[RW_IR_HEAT_H_MIRROR] + 1) / 2; /* 2 cells a register */
    check(nh <= RW_HT_HEADER + RW_REGMAP_MAX_CELLS && read_span(st[RW_IR_HEAT_BASE_REG], nh, r),
          "heatmap read");
    for (int k = 0; k < nh && !fails; k++)
        printf("%d %u\n", st[RW_IR_HEAT_BASE_REG] + k, r[k]);
}

int main(int argc, char **argv)
{
    const char *poll_log = NULL;
    const char *mode = NULL, *wr = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--port") && i + 1 < argc)
            port = argv[++i];
        else if (!strcmp(argv[i], "--slave") && i + 1 < argc)
            slave = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--write") && i + 1 < argc)
            mode = "write", wr = argv[++i];
        else if (!strcmp(argv[i], "--poll") && i + 1 < argc)
            mode = "poll", poll_log = argv[++i];
        else if (!strcmp(argv[i], "--bad-traffic") || !strcmp(argv[i], "--status") ||
                 !strcmp(argv[i], "--dump") || !strcmp(argv[i], "--ground"))
            mode = argv[i] + 2;
        else {
            fprintf(stderr, "mbprobe: bad argument '%s'\n", argv[i]);
            return 2;
        }
    }
    char err[256];
    if (!port || !mode) {
        fprintf(stderr, "usage: mbprobe --port SPEC --bad-traffic | --write A=V | --status | "
                        "--dump | --ground | --poll LOG\n");
        return 2;
    }
    int t = rw_modbus_parse_spec(port, host, sizeof host, &tcp_port, err, sizeof err);
    if (t < 0) {
        fprintf(stderr, "mbprobe: %s\n", err);
        return 2;
    }
    is_tcp = t;
    ctx = open_ctx();
    if (!ctx) {
        fprintf(stderr, "mbprobe: %s: cannot connect: %s\n", port, modbus_strerror(errno));
        return 1;
    }
    if (!strcmp(mode, "poll")) {
        int prc = poll_loop(poll_log);
        modbus_close(ctx);
        modbus_free(ctx);
        return prc;
    }
    if (!strcmp(mode, "bad-traffic"))
        bad_traffic();
    else if (!strcmp(mode, "write"))
        write_one(wr);
    else if (!strcmp(mode, "dump"))
        dump();
    else if (!strcmp(mode, "ground"))
        ground();
    else
        print_status();
    modbus_close(ctx);
    modbus_free(ctx);
    return fails ? 1 : 0;
}
