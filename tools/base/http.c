/* http.c - the map page's server (libmicrohttpd, a thread per connection,
 * at most HTTP_CONNECTIONS of them). What it serves:
 *   GET  /  /app.js  /style.css        the page (tools/base/web), read at start-up
 *   GET  /leaflet/...                  Leaflet from Debian's libjs-leaflet, read at start-up
 *   GET  /api/state                    the station's state (docs/base-station.md)
 *   GET  /api/lists                    the cleared rips and the events of 24 hours
 *   GET  /api/events                   the same, pushed as Server-Sent Events
 *   GET  /api/grid?unit=NAME           a unit's latest likelihood grid
 *   GET  /api/config                   the tiles' extent, the settings' availability
 *   GET  /tiles/Z/X/Y                  a tile of the MBTiles file (--tiles)
 *   POST /api/ack                      key=R12&by=NAME: acknowledge a rip
 *   POST /api/settings                 unit=NAME&token=T&threshold=..: write a unit's
 *                                      settings (only with --settings-token-file)
 * Nothing else: every other path is 404, every other method 405; a Host
 * that is not an address or this machine's name is 421 (host_ok). A request
 * reaches no shell and no file path (the files are a fixed table read at
 * start-up); the tiles' numbers are parsed whole and bound as SQL
 * parameters. POST needs the header X-Ripwatch: 1, which a page of another
 * origin cannot send without the CORS approval it never gets, and a body of
 * at most 1 KiB. */
#define _DEFAULT_SOURCE
#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <netdb.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <microhttpd.h>
#include <mosquitto.h>
#include <sqlite3.h>

#include "base.h"
#include "rw_error.h"

#define HTTP_CONNECTIONS 64
#define HTTP_PER_IP 32
#define HTTP_BODY_MAX 1024
#define HTTP_FILE_MAX (4 << 20)
#define SSE_KEEPALIVE_S 15.0
#define SSE_MINOR_S 5.0
#define SSE_CHECK_S 1.0 /* how often a waiting stream looks for its client gone */

typedef struct {
    const char *url, *rel, *type;
    int leaflet; /* from the Leaflet directory, not the page's */
    char *data;
    size_t len;
} web_file;

static web_file FILES[] = {
    {"/", "index.html", "text/html; charset=utf-8", 0, NULL, 0},
    {"/app.js", "app.js", "text/javascript; charset=utf-8", 0, NULL, 0},
    {"/style.css", "style.css", "text/css; charset=utf-8", 0, NULL, 0},
    {"/leaflet/leaflet.js", "leaflet.js", "text/javascript; charset=utf-8", 1, NULL, 0},
    {"/leaflet/leaflet.css", "leaflet.css", "text/css; charset=utf-8", 1, NULL, 0},
    {"/leaflet/images/layers.png", "images/layers.png", "image/png", 1, NULL, 0},
    {"/leaflet/images/layers-2x.png", "images/layers-2x.png", "image/png", 1, NULL, 0},
    {"/leaflet/images/marker-icon.png", "images/marker-icon.png", "image/png", 1, NULL, 0},
    {"/leaflet/images/marker-icon-2x.png", "images/marker-icon-2x.png", "image/png", 1, NULL, 0},
    {"/leaflet/images/marker-shadow.png", "images/marker-shadow.png", "image/png", 1, NULL, 0},
};
#define NFILES (int)(sizeof FILES / sizeof FILES[0])

struct bs_http {
    bs_hub *hub;
    struct MHD_Daemon *d;
    sqlite3 *tiles;
    char tiles_type[32];
    char *config_json;
    size_t config_len;
    char token[128]; /* "" : the settings are read-only */
    int port;
    char hostname[256]; /* this machine's name, for host_ok */
};

/* One request's state between the handler's calls. */
typedef struct {
    int post;
    struct MHD_PostProcessor *pp;
    size_t body;
    int too_big;
    char key[32], by[BS_NAME_LEN], unit[BS_NAME_LEN], token[128];
    char val[RW_HR_COUNT][24];
    int have_key, have_by, bad_field;
} request;

/* The settings' form fields, in holding-register order, and their scale
 * to register units. */
static const struct {
    const char *name;
    double scale;
} SETTINGS[RW_HR_COUNT] = {{"threshold", 1000}, {"window_s", 10}, {"min_area_px", 1},
                           {"persist_s", 10},   {"clear_s", 10},  {"alert_min_area_m2", 1}};

typedef struct {
    bs_http *s;
    int fd; /* the connection's socket, -1 if unknown */
    uint64_t rev, major;
    int minor; /* a unit's counters changed since the last state */
    double last_sent;
    char *pending;
    size_t len, off;
    int first;
} sse;

static int read_file(const char *path, char **data, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return RW_ERRNO(errno);
    char *buf = malloc(HTTP_FILE_MAX);
    if (!buf) {
        fclose(f);
        return RW_ENOMEM;
    }
    size_t n = fread(buf, 1, HTTP_FILE_MAX, f);
    int bad = ferror(f) || n == HTTP_FILE_MAX;
    fclose(f);
    if (bad) {
        free(buf);
        return RW_EIO;
    }
    char *fit = realloc(buf, n ? n : 1);
    *data = fit ? fit : buf;
    *len = n;
    return RW_OK;
}

static enum MHD_Result send_buf(struct MHD_Connection *c, unsigned code, const char *type,
                                const void *data, size_t len, enum MHD_ResponseMemoryMode mode,
                                int cache)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(len, (void *)data, mode);
    if (!r)
        return MHD_NO;
    MHD_add_response_header(r, "Content-Type", type);
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
    MHD_add_response_header(r, "Cache-Control", cache ? "max-age=3600" : "no-store");
    if (!strncmp(type, "text/html", 9)) {
        MHD_add_response_header(r, "Content-Security-Policy",
                                "default-src 'self'; img-src 'self' data: blob:; "
                                "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'");
        MHD_add_response_header(r, "X-Frame-Options", "DENY");
    }
    enum MHD_Result ret = MHD_queue_response(c, code, r);
    MHD_destroy_response(r);
    return ret;
}

static enum MHD_Result send_text(struct MHD_Connection *c, unsigned code, const char *msg)
{
    return send_buf(c, code, "text/plain; charset=utf-8", msg, strlen(msg), MHD_RESPMEM_MUST_COPY,
                    0);
}

static enum MHD_Result send_json(struct MHD_Connection *c, char *js, size_t len)
{
    if (!js)
        return send_text(c, MHD_HTTP_SERVICE_UNAVAILABLE, "out of memory\n");
    return send_buf(c, MHD_HTTP_OK, "application/json", js, len, MHD_RESPMEM_MUST_FREE, 0);
}

/* ---- Server-Sent Events ---------------------------------------------------- */

/* 1 when the client has closed its end or reset the connection. An event
 * stream's client only listens, so the stream's thread would otherwise learn
 * it at its next write, up to SSE_KEEPALIVE_S later, holding its thread and
 * its place in the connection limits until then. */
static int peer_gone(int fd)
{
    char b;
    if (fd < 0)
        return 0;
    ssize_t n = recv(fd, &b, 1, MSG_PEEK | MSG_DONTWAIT);
    return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

static ssize_t sse_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    sse *e = cls;
    bs_hub *h = e->s->hub;
    while (e->off >= e->len) {
        free(e->pending);
        e->pending = NULL;
        e->len = e->off = 0;
        /* a change the page shows goes out at once, but at most once a poll
         * period; a unit's counters alone at most every SSE_MINOR_S; a
         * comment line keeps the connection (and proxies) alive */
        int state = e->first, keepalive = 0;
        e->first = 0;
        while (!state && !keepalive) {
            double since = bs_mono() - e->last_sent;
            double limit = e->minor ? SSE_MINOR_S : SSE_KEEPALIVE_S;
            if (since >= limit) {
                state = e->minor;
                keepalive = !e->minor;
                break;
            }
            if (peer_gone(e->fd))
                return MHD_CONTENT_READER_END_WITH_ERROR;
            double left = limit - since;
            int rc = bs_hub_wait(h, &e->rev, &e->major, left < SSE_CHECK_S ? left : SSE_CHECK_S);
            if (rc < 0)
                return MHD_CONTENT_READER_END_OF_STREAM;
            if (rc == 2) {
                double gap = h->o.poll_s - (bs_mono() - e->last_sent);
                if (gap > 0 && bs_hub_sleep(h, gap) < 0)
                    return MHD_CONTENT_READER_END_OF_STREAM;
                state = 1;
            } else if (rc == 1) {
                e->minor = 1;
            }
        }
        e->last_sent = bs_mono();
        if (keepalive) {
            e->pending = strdup(": keep-alive\n\n");
            e->len = e->pending ? strlen(e->pending) : 0;
            continue;
        }
        bs_hub_wait(h, &e->rev, &e->major, 0); /* what this state shows */
        e->minor = 0;
        size_t jl;
        char *js = bs_hub_state_json(h, &jl);
        if (!js)
            return MHD_CONTENT_READER_END_WITH_ERROR;
        static const char head[] = "event: state\ndata: ";
        e->pending = malloc(sizeof head - 1 + jl + 2);
        if (!e->pending) {
            free(js);
            return MHD_CONTENT_READER_END_WITH_ERROR;
        }
        memcpy(e->pending, head, sizeof head - 1);
        memcpy(e->pending + sizeof head - 1, js, jl);
        memcpy(e->pending + sizeof head - 1 + jl, "\n\n", 2);
        e->len = sizeof head - 1 + jl + 2;
        free(js);
    }
    size_t n = e->len - e->off < max ? e->len - e->off : max;
    memcpy(buf, e->pending + e->off, n);
    e->off += n;
    return (ssize_t)n;
}

static void sse_free(void *cls)
{
    sse *e = cls;
    free(e->pending);
    free(e);
}

static enum MHD_Result send_sse(bs_http *s, struct MHD_Connection *c)
{
    sse *e = calloc(1, sizeof *e);
    if (!e)
        return send_text(c, MHD_HTTP_SERVICE_UNAVAILABLE, "out of memory\n");
    e->s = s;
    e->first = 1;
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    e->fd = ci ? ci->connect_fd : -1;
    struct MHD_Response *r =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16384, sse_read, e, sse_free);
    if (!r) {
        free(e);
        return MHD_NO;
    }
    MHD_add_response_header(r, "Content-Type", "text/event-stream");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    enum MHD_Result ret = MHD_queue_response(c, MHD_HTTP_OK, r);
    MHD_destroy_response(r);
    return ret;
}

/* ---- tiles ------------------------------------------------------------------ */

/* "/tiles/Z/X/Y" with an optional image suffix: whole decimal numbers in
 * range, nothing else. */
static int parse_tile(const char *p, int *z, long *x, long *y)
{
    long v[3];
    for (int i = 0; i < 3; i++) {
        if (*p < '0' || *p > '9')
            return -1;
        char *end;
        errno = 0;
        v[i] = strtol(p, &end, 10);
        if (errno || end - p > 7)
            return -1;
        p = end;
        if (i < 2 && *p++ != '/')
            return -1;
    }
    if (*p && strcmp(p, ".png") && strcmp(p, ".jpg") && strcmp(p, ".webp"))
        return -1;
    if (v[0] < 0 || v[0] > 22 || v[1] >= (1L << v[0]) || v[2] >= (1L << v[0]))
        return -1;
    *z = (int)v[0];
    *x = v[1];
    *y = v[2];
    return 0;
}

static enum MHD_Result send_tile(bs_http *s, struct MHD_Connection *c, const char *rest)
{
    int z;
    long x, y;
    if (!s->tiles || parse_tile(rest, &z, &x, &y) != 0)
        return send_text(c, MHD_HTTP_NOT_FOUND, "no such tile\n");
    sqlite3_stmt *st;
    if (sqlite3_prepare_v2(s->tiles,
                           "SELECT tile_data FROM tiles WHERE zoom_level = ?1 AND"
                           " tile_column = ?2 AND tile_row = ?3",
                           -1, &st, NULL) != SQLITE_OK)
        return send_text(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "tiles unreadable\n");
    sqlite3_bind_int(st, 1, z);
    sqlite3_bind_int64(st, 2, x);
    sqlite3_bind_int64(st, 3, (1L << z) - 1 - y); /* MBTiles rows count from the south (TMS) */
    enum MHD_Result ret;
    if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_bytes(st, 0) > 0)
        ret = send_buf(c, MHD_HTTP_OK, s->tiles_type, sqlite3_column_blob(st, 0),
                       (size_t)sqlite3_column_bytes(st, 0), MHD_RESPMEM_MUST_COPY, 1);
    else
        ret = send_text(c, MHD_HTTP_NOT_FOUND, "no such tile\n");
    sqlite3_finalize(st);
    return ret;
}

static int meta(sqlite3 *db, const char *name, char *out, size_t len)
{
    sqlite3_stmt *st;
    out[0] = 0;
    if (sqlite3_prepare_v2(db, "SELECT value FROM metadata WHERE name = ?1", -1, &st, NULL) !=
        SQLITE_OK)
        return -1;
    sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
    int ok = sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0);
    if (ok)
        snprintf(out, len, "%s", (const char *)sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return ok ? 0 : -1;
}

static int open_tiles(bs_http *s, const char *path, char *err, size_t errlen)
{
    if (sqlite3_open_v2(path, &s->tiles, SQLITE_OPEN_READONLY | SQLITE_OPEN_FULLMUTEX, NULL) !=
        SQLITE_OK) {
        rw_errf(err, errlen, "%s: cannot open the tiles: %s", path, sqlite3_errmsg(s->tiles));
        return RW_EIO;
    }
    char fmt[16], bounds[128], minz[16], maxz[16], name[128];
    sqlite3_stmt *st;
    int ok = sqlite3_prepare_v2(s->tiles, "SELECT count(*) FROM tiles", -1, &st, NULL) == SQLITE_OK;
    if (ok) {
        ok = sqlite3_step(st) == SQLITE_ROW;
        sqlite3_finalize(st);
    }
    if (!ok || meta(s->tiles, "format", fmt, sizeof fmt) != 0) {
        rw_errf(err, errlen, "%s: not an MBTiles file (no tiles table or no format in metadata)",
                path);
        return RW_EFORMAT;
    }
    if (!strcmp(fmt, "png") || !strcmp(fmt, "jpg") || !strcmp(fmt, "webp"))
        snprintf(s->tiles_type, sizeof s->tiles_type, "image/%s",
                 !strcmp(fmt, "jpg") ? "jpeg" : fmt);
    else {
        rw_errf(err, errlen, "%s: MBTiles of format '%s': the page shows png, jpg or webp", path,
                fmt);
        return RW_EUNSUP;
    }
    double b[4] = {-180, -85, 180, 85};
    if (meta(s->tiles, "bounds", bounds, sizeof bounds) == 0)
        sscanf(bounds, "%lf,%lf,%lf,%lf", &b[0], &b[1], &b[2], &b[3]);
    int z0 = 0, z1 = 18;
    if (meta(s->tiles, "minzoom", minz, sizeof minz) == 0)
        z0 = atoi(minz);
    if (meta(s->tiles, "maxzoom", maxz, sizeof maxz) == 0)
        z1 = atoi(maxz);
    if (meta(s->tiles, "name", name, sizeof name) != 0)
        snprintf(name, sizeof name, "tiles");
    for (char *p = name; *p; p++)
        if (*p == '"' || *p == '\\' || (unsigned char)*p < 0x20)
            *p = ' ';
    char buf[512];
    int n = snprintf(buf, sizeof buf,
                     "{\"tiles\": {\"name\": \"%s\", \"minzoom\": %d, \"maxzoom\": %d, "
                     "\"bounds\": [%.7f, %.7f, %.7f, %.7f]}}",
                     name, z0, z1, b[0], b[1], b[2], b[3]);
    s->config_json = strdup(buf);
    s->config_len = (size_t)n;
    return s->config_json ? RW_OK : RW_ENOMEM;
}

/* ---- requests ---------------------------------------------------------------- */

static enum MHD_Result post_field(void *cls, enum MHD_ValueKind kind, const char *key,
                                  const char *filename, const char *ctype, const char *tenc,
                                  const char *data, uint64_t off, size_t size)
{
    (void)kind, (void)filename, (void)ctype, (void)tenc;
    request *rq = cls;
    char *dst = NULL;
    size_t cap = 0;
    if (!key) { /* a multipart part without a name */
        rq->bad_field = 1;
        return MHD_YES;
    }
    if (!strcmp(key, "key")) {
        dst = rq->key, cap = sizeof rq->key;
        rq->have_key = 1;
    } else if (!strcmp(key, "by")) {
        dst = rq->by, cap = sizeof rq->by;
        rq->have_by = 1;
    } else if (!strcmp(key, "unit")) {
        dst = rq->unit, cap = sizeof rq->unit;
    } else if (!strcmp(key, "token")) {
        dst = rq->token, cap = sizeof rq->token;
    } else {
        for (int i = 0; i < RW_HR_COUNT; i++)
            if (!strcmp(key, SETTINGS[i].name))
                dst = rq->val[i], cap = sizeof rq->val[i];
        if (!dst)
            return MHD_YES; /* other fields are ignored */
    }
    if (off + size >= cap || memchr(data, 0, size)) { /* too long, or a NUL (%00) in it */
        rq->bad_field = 1;
        return MHD_YES;
    }
    memcpy(dst + off, data, size);
    dst[off + size] = 0;
    return MHD_YES;
}

/* "R" and 1-9 digits. */
static int parse_key(const char *s, long *key)
{
    if (s[0] != 'R' || !s[1] || strlen(s) > 10)
        return -1;
    for (const char *p = s + 1; *p; p++)
        if (*p < '0' || *p > '9')
            return -1;
    *key = atol(s + 1);
    return 0;
}

/* A name: 1..63 bytes of valid UTF-8 (libmosquitto's check, as the name goes
 * into MQTT payloads), no control characters, trimmed of spaces. */
static int clean_name(char *s)
{
    if (mosquitto_validate_utf8(s, (int)strlen(s)) != MOSQ_ERR_SUCCESS)
        return -1;
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        if (*p < 0x20 || *p == 0x7f)
            return -1;
    char *b = s;
    while (*b == ' ')
        b++;
    memmove(s, b, strlen(b) + 1);
    size_t n = strlen(s);
    while (n && s[n - 1] == ' ')
        s[--n] = 0;
    return n ? 0 : -1;
}

static enum MHD_Result do_ack(bs_http *s, struct MHD_Connection *c, request *rq)
{
    long key;
    if (rq->too_big)
        return send_text(c, MHD_HTTP_CONTENT_TOO_LARGE, "request body too large\n");
    if (!rq->have_key || !rq->have_by || rq->bad_field || parse_key(rq->key, &key) != 0 ||
        clean_name(rq->by) != 0)
        return send_text(c, MHD_HTTP_BAD_REQUEST,
                         "acknowledge needs key=R<number> and by=<name, 1-63 characters>\n");
    int rc = bs_hub_ack(s->hub, key, rq->by);
    if (rc == RW_EINVAL)
        return send_text(c, MHD_HTTP_NOT_FOUND, "no such active rip\n");
    const char *msg = rc == 1 ? "{\"ok\": true, \"already\": true}" : "{\"ok\": true}";
    return send_buf(c, MHD_HTTP_OK, "application/json", msg, strlen(msg), MHD_RESPMEM_MUST_COPY, 0);
}

/* Equal strings, in a time that does not depend on where they differ. */
static int same_secret(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    unsigned char d = la != lb;
    for (size_t i = 0; i < la; i++)
        d |= (unsigned char)(a[i] ^ b[i < lb ? i : 0]);
    return lb > 0 && d == 0;
}

static enum MHD_Result do_settings(bs_http *s, struct MHD_Connection *c, request *rq)
{
    if (!s->token[0])
        return send_text(c, MHD_HTTP_NOT_FOUND,
                         "the settings are read-only here (ripwatch-base --settings-token-file)\n");
    if (rq->too_big)
        return send_text(c, MHD_HTTP_CONTENT_TOO_LARGE, "request body too large\n");
    if (!same_secret(rq->token, s->token))
        return send_text(c, MHD_HTTP_FORBIDDEN, "wrong token\n");
    int u;
    uint16_t reg[RW_HR_COUNT];
    int rc = rq->bad_field ? RW_EINVAL : bs_hub_settings_get(s->hub, rq->unit, &u, reg);
    if (rc == RW_EINVAL)
        return send_text(c, MHD_HTTP_BAD_REQUEST, "settings need unit=<a unit's name>\n");
    if (rc != RW_OK)
        return send_text(c, MHD_HTTP_SERVICE_UNAVAILABLE,
                         "the unit's settings are not known yet (link down?)\n");
    int any = 0;
    for (int i = 0; i < RW_HR_COUNT; i++) {
        if (!rq->val[i][0])
            continue;
        char *end;
        double v = strtod(rq->val[i], &end) * SETTINGS[i].scale;
        if (*end || end == rq->val[i] || !(v >= 0 && v <= 65535)) {
            char msg[128];
            snprintf(msg, sizeof msg, "%s: not a number in range\n", SETTINGS[i].name);
            return send_text(c, MHD_HTTP_BAD_REQUEST, msg);
        }
        reg[i] = (uint16_t)(v + 0.5);
        any = 1;
    }
    if (!any)
        return send_text(c, MHD_HTTP_BAD_REQUEST, "no setting given\n");
    char msg[256];
    rc = bs_hub_settings_write(s->hub, u, reg, 5.0, msg, sizeof msg);
    if (rc == RW_OK)
        return send_buf(c, MHD_HTTP_OK, "application/json", "{\"ok\": true}", 12,
                        MHD_RESPMEM_PERSISTENT, 0);
    char line[300];
    snprintf(line, sizeof line, "%s\n", msg);
    return send_text(c, rc == RW_ERANGE ? MHD_HTTP_BAD_REQUEST : MHD_HTTP_BAD_GATEWAY, line);
}

/* The Host a request names: this server's port and a name that cannot be
 * someone else's (an IP address, localhost, this machine's name), so a page
 * whose own name was re-pointed at this address (DNS rebinding) is refused.
 * A request without Host (HTTP/1.0) is taken. */
static int host_ok(const bs_http *s, const char *host)
{
    if (!host)
        return 1;
    char name[256];
    const char *port = NULL;
    size_t n;
    if (host[0] == '[') {
        const char *end = strchr(host, ']');
        if (!end)
            return 0;
        n = (size_t)(end - host - 1);
        if (n >= sizeof name)
            return 0;
        memcpy(name, host + 1, n);
        port = end[1] == ':' ? end + 2 : (end[1] ? "" : NULL);
    } else {
        const char *colon = strrchr(host, ':');
        n = colon ? (size_t)(colon - host) : strlen(host);
        if (n >= sizeof name)
            return 0;
        memcpy(name, host, n);
        port = colon ? colon + 1 : NULL;
    }
    name[n] = 0;
    if (port ? atoi(port) != s->port || strspn(port, "0123456789") != strlen(port) : s->port != 80)
        return 0;
    unsigned char addr[16];
    if (inet_pton(AF_INET, name, addr) == 1 || inet_pton(AF_INET6, name, addr) == 1)
        return 1;
    if (!strcasecmp(name, "localhost") || (s->hostname[0] && !strcasecmp(name, s->hostname)))
        return 1;
    char local[300];
    snprintf(local, sizeof local, "%s.local", s->hostname);
    return s->hostname[0] && !strcasecmp(name, local);
}

static enum MHD_Result count_host(void *cls, enum MHD_ValueKind kind, const char *key,
                                  const char *value)
{
    (void)kind, (void)value;
    if (!strcasecmp(key, "Host"))
        ++*(int *)cls;
    return MHD_YES;
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url,
                              const char *method, const char *version, const char *upload,
                              size_t *upload_size, void **con_cls)
{
    (void)version;
    bs_http *s = cls;
    int get = !strcmp(method, "GET") || !strcmp(method, "HEAD");
    int post = !strcmp(method, "POST");
    if (!*con_cls) {
        request *rq = calloc(1, sizeof *rq);
        if (!rq)
            return MHD_NO;
        rq->post = post;
        *con_cls = rq;
        int hosts = 0; /* host_ok sees the first; a second could name another */
        MHD_get_connection_values(c, MHD_HEADER_KIND, count_host, &hosts);
        if (hosts > 1)
            return send_text(c, MHD_HTTP_BAD_REQUEST, "more than one Host\n");
        if (!host_ok(s, MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Host")))
            return send_text(c, MHD_HTTP_MISDIRECTED_REQUEST,
                             "unknown Host: use this station's address or name\n");
        if (post && (!strcmp(url, "/api/ack") || !strcmp(url, "/api/settings"))) {
            const char *xr = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "X-Ripwatch");
            if (!xr || strcmp(xr, "1"))
                return send_text(c, MHD_HTTP_FORBIDDEN, "POST needs the header X-Ripwatch: 1\n");
            rq->pp = MHD_create_post_processor(c, 1024, post_field, rq);
            if (!rq->pp)
                return send_text(c, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
                                 "POST takes application/x-www-form-urlencoded\n");
        }
        return MHD_YES;
    }
    request *rq = *con_cls;
    if (*upload_size) {
        rq->body += *upload_size;
        if (rq->body > 64 * HTTP_BODY_MAX)
            return MHD_NO; /* far too large: the connection is closed */
        if (rq->body > HTTP_BODY_MAX)
            rq->too_big = 1;
        else if (rq->pp && MHD_post_process(rq->pp, upload, *upload_size) != MHD_YES)
            rq->bad_field = 1;
        *upload_size = 0;
        return MHD_YES;
    }
    if (post && !strcmp(url, "/api/ack"))
        return do_ack(s, c, rq);
    if (post && !strcmp(url, "/api/settings"))
        return do_settings(s, c, rq);
    if (!get && !post)
        return send_text(c, MHD_HTTP_METHOD_NOT_ALLOWED, "method not allowed\n");
    if (post)
        return send_text(c, MHD_HTTP_METHOD_NOT_ALLOWED,
                         "only /api/ack and /api/settings take POST\n");
    for (int i = 0; i < NFILES; i++)
        if (!strcmp(url, FILES[i].url) || (i == 0 && !strcmp(url, "/index.html")))
            return send_buf(c, MHD_HTTP_OK, FILES[i].type, FILES[i].data, FILES[i].len,
                            MHD_RESPMEM_PERSISTENT, FILES[i].leaflet);
    size_t len = 0;
    if (!strcmp(url, "/api/state")) {
        char *js = bs_hub_state_json(s->hub, &len);
        return send_json(c, js, len);
    }
    if (!strcmp(url, "/api/lists")) {
        char *js = bs_hub_lists_json(s->hub, &len);
        return send_json(c, js, len);
    }
    if (!strcmp(url, "/api/events"))
        return send_sse(s, c);
    if (!strcmp(url, "/api/config")) {
        static const char none[] = "{\"tiles\": null}";
        return send_buf(c, MHD_HTTP_OK, "application/json", s->config_json ? s->config_json : none,
                        s->config_json ? s->config_len : sizeof none - 1, MHD_RESPMEM_PERSISTENT,
                        0);
    }
    if (!strcmp(url, "/api/grid")) {
        const char *unit = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "unit");
        char *js = unit ? bs_hub_grid_json(s->hub, unit, &len) : NULL;
        if (!js)
            return send_text(c, MHD_HTTP_NOT_FOUND, "no grid for that unit\n");
        return send_json(c, js, len);
    }
    if (!strncmp(url, "/tiles/", 7))
        return send_tile(s, c, url + 7);
    return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    (void)cls, (void)c, (void)toe;
    request *rq = *con_cls;
    if (rq) {
        if (rq->pp)
            MHD_destroy_post_processor(rq->pp);
        free(rq);
    }
    *con_cls = NULL;
}

static void log_cb(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    char msg[512];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t n = strlen(msg);
    while (n && (msg[n - 1] == '\n' || msg[n - 1] == '\r'))
        msg[--n] = 0;
    char ts[32];
    bs_utc(bs_now(), ts, sizeof ts);
    fprintf(stderr, "%s ripwatch-base: http: %s\n", ts, msg);
}

static int hexval(char ch)
{
    return ch <= '9' ? ch - '0' : (ch | 0x20) - 'a' + 10;
}

/* The URL's and the arguments' %XX decoding (MHD's own, in place), except
 * that %00 stays as it is: a NUL would cut them short and
 * "/index.html%00.php" would be served as "/index.html". */
static size_t unescape(void *cls, struct MHD_Connection *c, char *val)
{
    (void)cls, (void)c;
    char *w = val;
    for (const char *r = val; *r;) {
        if (r[0] == '%' && isxdigit((unsigned char)r[1]) && isxdigit((unsigned char)r[2]) &&
            !(r[1] == '0' && r[2] == '0')) {
            *w++ = (char)(hexval(r[1]) << 4 | hexval(r[2]));
            r += 3;
        } else {
            *w++ = *r++;
        }
    }
    *w = 0;
    return (size_t)(w - val);
}

/* HOST:PORT, [V6]:PORT or :PORT (loopback). */
static int parse_listen(const char *spec, struct sockaddr_storage *ss, char *err, size_t errlen)
{
    char host[256];
    const char *colon = strrchr(spec, ':');
    if (!colon || !colon[1]) {
        rw_errf(err, errlen, "--http '%s': expected HOST:PORT, e.g. 127.0.0.1:8080", spec);
        return RW_EINVAL;
    }
    size_t hl = (size_t)(colon - spec);
    if (hl >= sizeof host) {
        rw_errf(err, errlen, "--http '%s': host too long", spec);
        return RW_EINVAL;
    }
    memcpy(host, spec, hl);
    host[hl] = 0;
    if (hl >= 2 && host[0] == '[' && host[hl - 1] == ']') {
        memmove(host, host + 1, hl - 2);
        host[hl - 2] = 0;
    }
    char *end;
    long port = strtol(colon + 1, &end, 10);
    if (*end || port < 1 || port > 65535) {
        rw_errf(err, errlen, "--http '%s': port must be 1..65535", spec);
        return RW_EINVAL;
    }
    struct addrinfo hints = {0}, *ai;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICSERV;
    int rc = getaddrinfo(host[0] ? host : "127.0.0.1", colon + 1, &hints, &ai);
    if (rc != 0) {
        rw_errf(err, errlen, "--http '%s': %s", spec, gai_strerror(rc));
        return RW_EINVAL;
    }
    memcpy(ss, ai->ai_addr, ai->ai_addrlen);
    freeaddrinfo(ai);
    return RW_OK;
}

int bs_http_start(bs_hub *h, const bs_http_opts *o, bs_http **out, char *err, size_t errlen)
{
    *out = NULL;
    struct sockaddr_storage ss;
    memset(&ss, 0, sizeof ss);
    int rc = parse_listen(o->listen, &ss, err, errlen);
    if (rc != RW_OK)
        return rc;
    for (int i = 0; i < NFILES; i++) {
        char path[PATH_MAX];
        snprintf(path, sizeof path, "%s/%s", FILES[i].leaflet ? o->leaflet : o->web, FILES[i].rel);
        rc = read_file(path, &FILES[i].data, &FILES[i].len);
        if (rc != RW_OK) {
            for (int j = 0; j < i; j++) {
                free(FILES[j].data);
                FILES[j].data = NULL;
            }
            rw_errf(err, errlen, "%s: %s%s", path, rw_strerror(rc),
                    FILES[i].leaflet ? " (Leaflet: apt-get install libjs-leaflet, or --leaflet DIR)"
                                     : " (the page's files: --web DIR)");
            return rc;
        }
    }
    bs_http *s = calloc(1, sizeof *s);
    if (!s) {
        rw_errf(err, errlen, "out of memory");
        return RW_ENOMEM;
    }
    s->hub = h;
    s->port = ss.ss_family == AF_INET6 ? ntohs(((struct sockaddr_in6 *)&ss)->sin6_port)
                                       : ntohs(((struct sockaddr_in *)&ss)->sin_port);
    if (gethostname(s->hostname, sizeof s->hostname - 1) != 0)
        s->hostname[0] = 0;
    if (o->token)
        snprintf(s->token, sizeof s->token, "%s", o->token);
    if (o->tiles && (rc = open_tiles(s, o->tiles, err, errlen)) != RW_OK) {
        sqlite3_close(s->tiles);
        free(s->config_json);
        free(s);
        return rc;
    }
    unsigned flags = MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD |
                     MHD_USE_ERROR_LOG | (ss.ss_family == AF_INET6 ? MHD_USE_IPv6 : 0);
    s->d = MHD_start_daemon(
        flags, 0, NULL, NULL, handle, s, MHD_OPTION_EXTERNAL_LOGGER, log_cb, s,
        MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss, MHD_OPTION_CONNECTION_LIMIT,
        (unsigned)HTTP_CONNECTIONS, MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)HTTP_PER_IP,
        MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)65536, MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_UNESCAPE_CALLBACK,
        unescape, s, MHD_OPTION_END);
    if (!s->d) {
        rw_errf(err, errlen, "--http %s: cannot listen (address in use or not this machine's?)",
                o->listen);
        sqlite3_close(s->tiles);
        free(s->config_json);
        free(s);
        return RW_EIO;
    }
    *out = s;
    return RW_OK;
}

void bs_http_stop(bs_http *s)
{
    if (!s)
        return;
    MHD_stop_daemon(s->d);
    sqlite3_close(s->tiles);
    free(s->config_json);
    free(s);
    for (int i = 0; i < NFILES; i++) {
        free(FILES[i].data);
        FILES[i].data = NULL;
    }
}
