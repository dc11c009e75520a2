/* fuzz_modbus.c - Modbus requests as the server receives them: raw RTU or
 * TCP bytes through libmodbus' own framing (modbus_receive on one end of a
 * socket pair), the request rules of the register map (rw_regmap_check),
 * the write into the holding registers and the answer libmodbus sends
 * (modbus_reply / modbus_reply_exception), read back from the other end.
 *
 * What happens between modbus_receive and the answer is the server's own
 * rw_mbserve_one (platform/rw_mbserve.c: framing, rules, write, answer),
 * linked here; only the protocol-id check of tcp_loop() in rw_modbus.c
 * (rw_regmap_tcp_frame_ok, one call) is repeated.
 *
 * Input: one flags byte, then the bytes on the line (several requests may
 * follow one another; at most 8 are served).
 *   bit 0     0 = RTU (slave 1), 1 = TCP
 *   bit 1     RTU: replace the last two bytes by their CRC-16, so that the
 *             request is not dropped by the CRC check before it is served
 *   bits 2-3  geometry: alerts x heatmap grid = 8 x 64x36, 1 x 1x1,
 *             32 x 256x256, 3 x 5x3
 *   bit 4     the likelihood window setting is fixed at 0 (whole clip)
 *
 * Properties checked, per request served:
 *   - the answer is one well-formed ADU: RTU with the slave address and a
 *     valid CRC-16, TCP with the request's transaction id, protocol 0, the
 *     unit id and a length field that counts what follows;
 *   - a refused request gets function + 0x80 and an exception code 1, 2
 *     or 3, and changes no holding register; a broadcast, and a frame with
 *     a function code of 0x80..0xFF (an answer's, not a request's), gets
 *     no answer;
 *   - an accepted read (03, 04) answers 2 nb bytes that are exactly the
 *     register image (holding registers, or rw_regmap_build's input image)
 *     at addr..addr + nb - 1, inside one block of the map;
 *   - an accepted write (06, 16) changes exactly the registers it names, to
 *     its values, each inside the setting's limits, and is echoed as the
 *     protocol says; 0x11 answers a byte count that matches its length;
 *   - a read of the whole status block decodes (rw_regmap_decode_status)
 *     to the snapshot served. */
#define _DEFAULT_SOURCE /* MSG_DONTWAIT */
#include <errno.h>
#include <sys/socket.h>
#include <unistd.h>

#include <modbus/modbus.h>

#include "fuzz_common.h"
#include "rw_mbserve.h"
#include "rw_regmap.h"

#define SLAVE 1
#define MAX_REQUESTS 8

/* CRC-16/MODBUS: reflected polynomial 0xA001, initial value 0xFFFF; sent
 * low byte first. */
static uint16_t crc16(const uint8_t *p, size_t n)
{
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int b = 0; b < 8; b++)
            crc = (uint16_t)(crc & 1 ? (crc >> 1) ^ 0xA001 : crc >> 1);
    }
    return crc;
}

static int get16(const uint8_t *p)
{
    return p[0] << 8 | p[1];
}

typedef struct {
    int tcp;
    modbus_t *ctx;
    modbus_mapping_t *map;
    int max_alerts, gw, gh, ir_count;
    rw_regmap_limits lim;
    rw_regmap_snapshot *snap;
    rw_regmap_link link;
    uint16_t *ir; /* the image rw_regmap_build makes */
    int peer;     /* our end of the socket pair: answers arrive here */
} server;

/* Read whatever answer is waiting (nothing waits: the server has sent it). */
static int take_answer(server *s, uint8_t *buf, int cap)
{
    int n = 0;
    for (;;) {
        ssize_t k = recv(s->peer, buf + n, (size_t)(cap - n), MSG_DONTWAIT);
        if (k > 0) {
            n += (int)k;
            FUZZ_CHECK(n < cap, "answer longer than %d bytes", cap);
            continue;
        }
        if (k < 0 && errno == EINTR)
            continue;
        FUZZ_CHECK(k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK), "answer read: %s",
                   k == 0 ? "closed" : strerror(errno));
        return n;
    }
}

/* Check the answer ans[0..n) to request req[0..len) and return its PDU. */
static const uint8_t *answer_pdu(const server *s, const uint8_t *req, const uint8_t *ans, int n,
                                 int *plen)
{
    if (s->tcp) {
        FUZZ_CHECK(n >= 8, "TCP answer of %d bytes", n);
        FUZZ_CHECK(ans[0] == req[0] && ans[1] == req[1], "transaction id not echoed");
        FUZZ_CHECK(ans[2] == 0 && ans[3] == 0, "protocol id %d", get16(ans + 2));
        FUZZ_CHECK(get16(ans + 4) == n - 6, "MBAP length %d for %d bytes", get16(ans + 4), n - 6);
        FUZZ_CHECK(ans[6] == req[6], "unit id %d for %d", ans[6], req[6]);
        *plen = n - 7;
        return ans + 7;
    }
    FUZZ_CHECK(n >= 4, "RTU answer of %d bytes", n);
    FUZZ_CHECK(ans[0] == SLAVE, "RTU answer from slave %d", ans[0]);
    uint16_t crc = crc16(ans, (size_t)n - 2);
    FUZZ_CHECK(ans[n - 2] == (crc & 0xFF) && ans[n - 1] == (crc >> 8), "RTU answer CRC is wrong");
    *plen = n - 3;
    return ans + 1;
}

/* The server's input image, just before it answers (rw_mbserve_ctx). */
static void refresh(void *arg)
{
    server *s = arg;
    rw_regmap_build(s->snap, &s->link, s->ir, s->ir_count);
    memcpy(s->map->tab_input_registers, s->ir, sizeof *s->ir * (size_t)s->ir_count);
}

/* One request as modbus_receive returned it: the server's own
 * rw_mbserve_one, then the checks on what it did and sent. */
static void serve(server *s, const uint8_t *req, int len)
{
    uint16_t before[RW_HR_COUNT];
    memcpy(before, s->map->tab_registers, sizeof before);
    rw_mbserve_ctx c = {s->max_alerts, s->gw, s->gh, &s->lim, refresh, s};
    rw_mbserve_result res;
    rw_mbserve_one(s->ctx, s->tcp, s->map, req, len, &c, &res);
    int hl = res.pdu_off, ex = res.ex, broadcast = res.broadcast;
    rw_regmap_req r = res.r;
    FUZZ_CHECK(res.pdu_len >= 1, "libmodbus delivered a request without a function code");
    FUZZ_CHECK(ex == RW_MB_NO_REPLY || ex == RW_MB_EX_NONE || ex == RW_MB_EX_ILLEGAL_FUNCTION ||
                   ex == RW_MB_EX_ILLEGAL_ADDRESS || ex == RW_MB_EX_ILLEGAL_VALUE,
               "exception code %d", ex);
    FUZZ_CHECK((ex == RW_MB_NO_REPLY) == ((req[hl] & 0x80) != 0), "function 0x%02x: %d", req[hl],
               ex);
    if (ex == RW_MB_EX_NONE && r.write)
        FUZZ_CHECK(r.nb >= 1 && r.addr >= 0 && r.addr + r.nb <= RW_HR_COUNT,
                   "write of %d registers at %d accepted", r.nb, r.addr);

    uint8_t ans[600];
    int n = take_answer(s, ans, sizeof ans);
    const uint8_t *pdu = req + hl;
    int fc = pdu[0];
    if (broadcast || ex == RW_MB_NO_REPLY) {
        FUZZ_CHECK(n == 0, "%s was answered (%d bytes)",
                   broadcast ? "a broadcast" : "a non-request", n);
    } else {
        int alen;
        const uint8_t *a = answer_pdu(s, req, ans, n, &alen);
        if (ex != RW_MB_EX_NONE) {
            FUZZ_CHECK(alen == 2 && a[0] == (fc | 0x80) && a[1] == ex,
                       "exception %d for function 0x%02x answered as %d bytes, 0x%02x %d", ex, fc,
                       alen, a[0], alen > 1 ? a[1] : -1);
        } else {
            FUZZ_CHECK(a[0] == fc, "function 0x%02x answered as 0x%02x (%d bytes)", fc, a[0], alen);
            if (fc == 0x03 || fc == 0x04) {
                FUZZ_CHECK(alen == 2 + 2 * r.nb && a[1] == 2 * r.nb, "read of %d answered %d bytes",
                           r.nb, alen);
                const uint16_t *img = fc == 0x03 ? s->map->tab_registers : s->ir;
                int top = fc == 0x03 ? RW_HR_COUNT : s->ir_count;
                FUZZ_CHECK(r.addr >= 0 && r.addr + r.nb <= top, "read outside the image");
                for (int i = 0; i < r.nb; i++)
                    FUZZ_CHECK(get16(a + 2 + 2 * i) == img[r.addr + i], "register %d: %d, image %d",
                               r.addr + i, get16(a + 2 + 2 * i), img[r.addr + i]);
                if (fc == 0x04 && r.addr == RW_IR_STATUS && r.nb >= RW_IR_STATUS_LEN) {
                    uint16_t st[RW_IR_STATUS_LEN];
                    for (int i = 0; i < RW_IR_STATUS_LEN; i++)
                        st[i] = (uint16_t)get16(a + 2 + 2 * i);
                    rw_regmap_snapshot *d = malloc(sizeof *d);
                    FUZZ_CHECK(d != NULL, "out of memory");
                    rw_regmap_decode_status(st, d, NULL);
                    FUZZ_CHECK(d->frames == s->snap->frames && d->max_alerts == s->max_alerts &&
                                   d->heat_w == s->gw && d->heat_h == s->gh &&
                                   d->n_alerts == s->snap->n_alerts && d->seq == s->snap->seq,
                               "status block does not decode to the snapshot");
                    free(d);
                }
            } else if (fc == 0x06) {
                FUZZ_CHECK(alen == 5 && memcmp(a, pdu, 5) == 0, "write single not echoed");
            } else if (fc == 0x10) {
                FUZZ_CHECK(alen == 5 && memcmp(a, pdu, 5) == 0, "write multiple answered wrongly");
            } else if (fc == 0x11) {
                FUZZ_CHECK(alen >= 2 && a[1] == alen - 2, "report server id: count %d of %d bytes",
                           a[1], alen - 2);
            } else {
                FUZZ_CHECK(0, "function 0x%02x accepted", fc);
            }
        }
    }
    /* the holding registers: only an accepted write changes them, only as
     * it says, only to values inside the limits */
    for (int i = 0; i < RW_HR_COUNT; i++) {
        uint16_t now = s->map->tab_registers[i];
        int named = ex == RW_MB_EX_NONE && r.write && i >= r.addr && i < r.addr + r.nb;
        if (named)
            FUZZ_CHECK(now == r.values[i - r.addr], "register %d is %d, written %d", i, now,
                       r.values[i - r.addr]);
        else
            FUZZ_CHECK(now == before[i], "register %d changed from %d to %d", i, before[i], now);
        FUZZ_CHECK(now >= s->lim.min[i] && now <= s->lim.max[i], "register %d = %d outside %d..%d",
                   i, now, s->lim.min[i], s->lim.max[i]);
    }
}

static void snapshot_fill(rw_regmap_snapshot *s)
{
    s->state = RW_STATE_RUNNING;
    s->uptime_s = 123456;
    s->frames = 0x12345678u;
    s->dropped = 3;
    s->fps_x100 = 2997;
    s->active = (uint16_t)s->max_alerts;
    s->seq = 77;
    s->heat_seq = 12;
    s->stream_ds = 99999;
    s->start_unix = 1700000000u;
    s->coords = 1;
    s->n_alerts = s->max_alerts;
    for (int i = 0; i < s->max_alerts; i++) {
        rw_regmap_alert *a = &s->alert[i];
        a->id = (uint16_t)(i + 1);
        a->flags = RW_AL_FLAG_SEEN | RW_AL_FLAG_GEO;
        a->lat_e7 = -338915000 + i;
        a->lon_e7 = 1512767000 - i;
        a->area = 1000u + (uint32_t)i;
        a->peak_pm = 900;
        a->mean_pm = 700;
        a->speed_cms = 85;
        a->heading_dd = 1234;
        a->first_ds = 10;
        a->last_ds = 500;
        a->conf_pct = 80;
        a->rev = 2;
    }
    for (int k = 0; k < s->heat_w * s->heat_h; k++)
        s->heat[k] = (uint8_t)(k * 37 + 11);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static modbus_t *rtu, *tcp;
    if (!rtu) {
        rtu = modbus_new_rtu("/dev/null", 115200, 'N', 8, 1);
        tcp = modbus_new_tcp("127.0.0.1", 1502);
        FUZZ_CHECK(rtu && tcp, "libmodbus contexts");
        modbus_set_slave(rtu, SLAVE);
        modbus_set_indication_timeout(rtu, 0, 100000);
        modbus_set_indication_timeout(tcp, 0, 100000);
        modbus_set_byte_timeout(rtu, 0, 100000);
        modbus_set_byte_timeout(tcp, 0, 100000);
    }
    if (size < 1)
        return 0;
    unsigned flags = data[0];
    static const int geo[4][3] = {{8, 64, 36}, {1, 1, 1}, {32, 256, 256}, {3, 5, 3}};
    server s;
    memset(&s, 0, sizeof s);
    s.tcp = flags & 1;
    s.ctx = s.tcp ? tcp : rtu;
    s.max_alerts = geo[(flags >> 2) & 3][0];
    s.gw = geo[(flags >> 2) & 3][1];
    s.gh = geo[(flags >> 2) & 3][2];
    /* the limits rw_modbus_feed_start sets for a 60 s (or whole-clip) window */
    uint16_t win = (flags & 16) ? 0 : 600;
    static const uint16_t lo[RW_HR_COUNT] = {0, 1, 1, 0, 0, 0};
    static const uint16_t hi[RW_HR_COUNT] = {1000, 600, 65535, 6000, 6000, 65535};
    memcpy(s.lim.min, lo, sizeof lo);
    memcpy(s.lim.max, hi, sizeof hi);
    s.lim.min[RW_HR_WINDOW] = win > 0 ? 1 : 0;
    s.lim.max[RW_HR_WINDOW] = win;
    s.snap = malloc(sizeof *s.snap);
    FUZZ_CHECK(s.snap && rw_regmap_init(s.snap, s.max_alerts, s.gw, s.gh) == 0, "snapshot");
    snapshot_fill(s.snap);
    s.link = (rw_regmap_link){RW_LINK_OK, 1, 2, 3};
    s.ir_count = rw_regmap_ir_count(s.max_alerts, s.gw, s.gh);
    s.ir = calloc((size_t)s.ir_count, sizeof *s.ir);
    s.map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, RW_HR_COUNT, 0, (unsigned)s.ir_count);
    FUZZ_CHECK(s.ir && s.map, "register mapping");
    static const uint16_t settings[RW_HR_COUNT] = {500, 600, 150, 30, 30, 100};
    memcpy(s.map->tab_registers, settings, sizeof settings);
    s.map->tab_registers[RW_HR_WINDOW] = win;

    /* the line: our bytes into one end, libmodbus reads the other */
    int sv[2];
    FUZZ_CHECK(socketpair(AF_UNIX, SOCK_STREAM, 0, sv) == 0, "socketpair: %s", strerror(errno));
    uint8_t *line = malloc(size);
    FUZZ_CHECK(line != NULL, "out of memory");
    size_t n = size - 1;
    memcpy(line, data + 1, n);
    if (!s.tcp && (flags & 2) && n >= 4) {
        uint16_t c = crc16(line, n - 2);
        line[n - 2] = (uint8_t)(c & 0xFF);
        line[n - 1] = (uint8_t)(c >> 8);
    }
    for (size_t off = 0; off < n;) {
        ssize_t k = send(sv[1], line + off, n - off, MSG_NOSIGNAL);
        FUZZ_CHECK(k > 0, "send: %s", strerror(errno));
        off += (size_t)k;
    }
    shutdown(sv[1], SHUT_WR); /* the end of the input is the end of the line */
    s.peer = sv[1];
    modbus_set_socket(s.ctx, sv[0]);
    uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH > MODBUS_RTU_MAX_ADU_LENGTH ? MODBUS_TCP_MAX_ADU_LENGTH
                                                                      : MODBUS_RTU_MAX_ADU_LENGTH];
    for (int k = 0; k < MAX_REQUESTS; k++) {
        int rc = modbus_receive(s.ctx, req);
        if (rc < 0)
            break; /* the line ended, or a broken frame */
        if (rc == 0)
            continue; /* RTU: for another slave, ignored */
        if (s.tcp && !rw_regmap_tcp_frame_ok(req, rc)) {
            /* tcp_loop() of rw_modbus.c: not answered, the connection goes */
            uint8_t ans[16];
            FUZZ_CHECK(take_answer(&s, ans, sizeof ans) == 0,
                       "a non-Modbus TCP frame was answered");
            FUZZ_CHECK(req[2] != 0 || req[3] != 0, "protocol id 0 refused");
            break;
        }
        serve(&s, req, rc);
    }
    modbus_set_socket(s.ctx, -1);
    close(sv[0]);
    close(sv[1]);
    free(line);
    modbus_mapping_free(s.map);
    free(s.ir);
    free(s.snap);
    return 0;
}
