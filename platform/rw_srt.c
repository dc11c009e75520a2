/* rw_srt.c - DJI .SRT flight-log reader (formats and meanings: rw_srt.h).
 *
 * The reader goes line by line with one open block. A block is its number
 * line, an optional time line ("start --> end") right after it, and text
 * lines until a blank line (or a number line directly followed by a time
 * line: a missing blank line is tolerated). Text lines lose their HTML tags
 * and are then scanned for three shapes of field:
 *     key: value          "[latitude: 41.4]", "BAROMETER:0.3M", "FrameCnt: 1"
 *     KEY (a, b, c)       "GPS(149.0251,-20.2533,16)", "G.PRY (-24.4°, 0.0°, 110.4°)"
 *     KEY value           "H 200.70m", "ISO 260", "F/2.8" (comma style)
 * A key is a word of letters, digits, '_' and '.' that does not follow a
 * letter or digit; after "key:" scanning resumes right behind the colon, so
 * an empty value ("EV: Fnum:2.2") never swallows the next field. Numbers are
 * plain decimals (no exponent) converted here, independent of the C locale.
 * When a block ends it is checked (position present, angle sets complete,
 * field groups as in the blocks of its style before it, times in order) and
 * appended. A block's style is how it writes its position: "[latitude: ...]"
 * (bracket), "GPS(...)" among comma-separated "KEY value" fields (comma) or
 * "GPS(...)" otherwise (legacy). After the last block every block learns
 * the nearest fixed blocks around it (gaps in the fix), and the notes are
 * written. */
#include "rw_srt.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_file.h"

/* Field groups. A block that lacks a group all blocks before it had is cut
 * short or damaged. */
enum {
    G_TIME = 1 << 0,
    G_FRAME = 1 << 1,
    G_REL = 1 << 2,
    G_ABS = 1 << 3,
    G_ALT = 1 << 4,
    G_GIMBAL = 1 << 5,
    G_AIRCRAFT = 1 << 6,
};
#define G_ALL 0x7f

static const char *group_name(unsigned g)
{
    if (g & G_TIME)
        return "time line (HH:MM:SS,mmm --> HH:MM:SS,mmm)";
    if (g & G_FRAME)
        return "frame number (FrameCnt)";
    if (g & G_REL)
        return "altitude relative to take-off";
    if (g & G_ABS)
        return "absolute altitude (abs_alt)";
    if (g & G_ALT)
        return "altitude";
    if (g & G_GIMBAL)
        return "gimbal angles";
    return "aircraft angles (F.PRY)";
}

#define MAX_ALT_M 100000.0
#define MAX_ANGLE_DEG 360.0
#define INTERP_SLACK_S 0.002 /* DJI rounds block times to milliseconds */

/* Block styles (how the position is written). */
enum { ST_NONE, ST_BRACKET, ST_COMMA, ST_LEGACY, ST_N };

static const char *style_name(int st)
{
    switch (st) {
    case ST_BRACKET:
        return "bracket style ([latitude: ...])";
    case ST_COMMA:
        return "comma style (F/2.8, SS ..., GPS (...))";
    case ST_LEGACY:
        return "legacy style (GPS(...) BAROMETER:...)";
    default:
        return "no style";
    }
}

typedef struct {
    const char *name;
    char *err;
    size_t errlen;
} srt_ctx;

static int fail(srt_ctx *c, int line, int code, const char *fmt, ...)
{
    if (c->err && c->errlen) {
        /* "NAME:LINE: " then the message after it */
        rw_errf(c->err, c->errlen, "%s:%d: ", c->name, line);
        size_t n = strlen(c->err);
        va_list ap;
        va_start(ap, fmt);
        rw_verrf(c->err + n, c->errlen - n, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* The block being read. */
typedef struct {
    rw_srt_sample s;
    int open;
    int expect_time; /* the next line is the first after the number */
    int time_line;
    int last_line;
    int have_lat, have_lon, lat_line, lon_line;
    unsigned gb; /* gimbal yaw/pitch/roll seen: bits 1, 2, 4 */
    int gb_line;
    unsigned groups;
    int have_clock;
    int gps_lat_first; /* the block's GPS(...) was the (lat, lon, alt) dialect */
    int have_home, home_line;
    double home_a, home_b; /* HOME(a, b): order decided with the GPS at the end */
    int na_lat, na_lon;    /* the latitude / longitude was written N/A */
    int pos_colon;         /* the position came from "latitude:" / "longitude:" */
    int comma_fields;      /* comma-style "KEY value" fields were read */
} srt_block;

/* What the blocks so far have in common, and what the notes will say. */
typedef struct {
    unsigned all;         /* field groups of every block */
    unsigned style[ST_N]; /* ... of every block of each style */
    int seen[ST_N];
    int last_style;
    int have_frame; /* a block before had FrameCnt: last_frame */
    long last_frame;
    int restart_block, restart_line; /* first FrameCnt that does not increase */
    long restart_from, restart_to;
    int style_block, style_line, style_from, style_to; /* first change of style */
} srt_common;

/* ---- characters and numbers --------------------------------------------- */

static int is_space(char ch)
{
    return ch == ' ' || ch == '\t';
}

static int is_digit(char ch)
{
    return ch >= '0' && ch <= '9';
}

static int is_alpha(char ch)
{
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z');
}

static int is_word(char ch)
{
    return is_alpha(ch) || is_digit(ch) || ch == '_' || ch == '.';
}

/* Ends a value token. */
static int is_delim(char ch)
{
    return ch == '\0' || is_space(ch) || ch == ']' || ch == '[' || ch == ',' || ch == ')' ||
           ch == '(';
}

static int lower(int ch)
{
    return ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch;
}

/* key (n bytes) equals the NUL-terminated word w, ignoring ASCII case */
static int key_is(const char *key, size_t n, const char *w)
{
    size_t i = 0;
    for (; i < n && w[i]; i++)
        if (lower((unsigned char)key[i]) != lower((unsigned char)w[i]))
            return 0;
    return i == n && w[i] == '\0';
}

static const double pow10_tab[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                   1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                   1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* A plain decimal at s: [+-] digits [. digits] or [+-] . digits. Returns its
 * length (0: not a number, or more than 17 significant digits), the value
 * and whether it had a decimal point. The mantissa and the power of ten are
 * exact doubles, so the one division rounds correctly. */
static size_t parse_num(const char *s, double *v, int *point)
{
    size_t i = 0;
    int neg = 0;
    if (s[i] == '+' || s[i] == '-')
        neg = s[i++] == '-';
    uint64_t mant = 0;
    int digits = 0, sig = 0, frac = 0, pt = 0;
    for (;; i++) {
        if (is_digit(s[i])) {
            digits++;
            if (mant != 0 || s[i] != '0')
                sig++;
            if (sig > 17)
                return 0;
            mant = mant * 10u + (uint64_t)(s[i] - '0');
            if (pt)
                frac++;
        } else if (s[i] == '.' && !pt) {
            pt = 1;
        } else {
            break;
        }
    }
    if (digits == 0 || frac > 22)
        return 0;
    double x = (double)mant / pow10_tab[frac];
    *v = neg ? -x : x;
    if (point)
        *point = pt;
    return i;
}

/* "N/A" (any case) as a whole token: DJI's value for a missing fix. */
static int is_na(const char *s)
{
    return (s[0] == 'N' || s[0] == 'n') && s[1] == '/' && (s[2] == 'A' || s[2] == 'a') &&
           is_delim(s[3]);
}

/* A value token at s: a number followed by a unit up to the next delimiter.
 * Returns 0 and the number, or -1 (not a number). unit, ulen: the unit. */
static int parse_value(const char *s, double *v, int *point, const char **unit, size_t *ulen)
{
    size_t n = parse_num(s, v, point);
    if (n == 0)
        return -1;
    size_t u = n;
    while (!is_delim(s[u]))
        u++;
    *unit = s + n;
    *ulen = u - n;
    return 0;
}

enum { U_NONE, U_LEN, U_DEG };

static int unit_ok(const char *u, size_t n, int kind)
{
    if (n == 0)
        return 1;
    if (kind == U_LEN)
        return n == 1 && (u[0] == 'm' || u[0] == 'M');
    if (kind == U_DEG)
        return n == 2 && (unsigned char)u[0] == 0xC2 &&
               (unsigned char)u[1] == 0xB0; /* UTF-8 degree sign */
    return 0;
}

/* The token at s (up to a delimiter, at most 24 bytes) for messages. */
static const char *token(const char *s, char *buf, size_t cap)
{
    size_t n = 0;
    while (!is_delim(s[n]) && n + 1 < cap)
        n++;
    memcpy(buf, s, n);
    buf[n] = '\0';
    return buf;
}

/* ---- dates --------------------------------------------------------------- */

/* Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar. */
static long days_from_civil(long y, long m, long d)
{
    y -= m <= 2;
    long era = (y >= 0 ? y : y - 399) / 400;
    long yoe = y - era * 400;
    long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

/* n digits at s (exactly n when exact, else 1..n) -> value; returns the count */
static int read_digits(const char *s, int n, int exact, long *v)
{
    int k = 0;
    long x = 0;
    while (k < n && is_digit(s[k]))
        x = x * 10 + (s[k++] - '0');
    if (k == 0 || (exact && k != n))
        return 0;
    *v = x;
    return k;
}

/* "YYYY-MM-DD HH:MM:SS" (or '.' in the date) with optional ",mmm[,uuu]" or
 * ".mmm" at s -> seconds since 1970. Returns the length, 0 if none. */
static size_t parse_clock(const char *s, double *t)
{
    long y, mo, d, h, mi, se;
    const char *p = s;
    int k;
    if (!(k = read_digits(p, 4, 1, &y)) || (p[k] != '-' && p[k] != '.'))
        return 0;
    char sep = p[k];
    p += k + 1;
    if (!(k = read_digits(p, 2, 0, &mo)) || p[k] != sep)
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 0, &d)) || p[k] != ' ')
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 0, &h)) || p[k] != ':')
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 1, &mi)) || p[k] != ':')
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 1, &se)))
        return 0;
    p += k;
    if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || se > 60)
        return 0;
    double frac = 0.0;
    long ms, us;
    if ((*p == ',' || *p == '.') && (k = read_digits(p + 1, 3, 1, &ms)) != 0 &&
        !is_digit(p[1 + k])) {
        frac = ms / 1e3;
        p += 1 + k;
        if (*p == ',' && (k = read_digits(p + 1, 3, 1, &us)) != 0 && !is_digit(p[1 + k])) {
            frac += us / 1e6;
            p += 1 + k;
        }
    }
    *t = (double)days_from_civil(y, mo, d) * 86400.0 + (double)(h * 3600 + mi * 60 + se) + frac;
    return (size_t)(p - s);
}

/* ---- time lines ------------------------------------------------------------ */

/* "HH:MM:SS,mmm" (hours up to 6 digits, ',' or '.', 1-3 ms digits). Minutes
 * and seconds may be 60: the Matrice 300 ends the block that starts at
 * 00:00:59,000 at "00:00:60,000" (= 00:01:00,000), every minute. */
static size_t parse_timestamp(const char *s, double *t)
{
    long h, m, sec, ms;
    const char *p = s;
    int k;
    if (!(k = read_digits(p, 6, 0, &h)) || p[k] != ':')
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 1, &m)) || p[k] != ':' || m > 60)
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 2, 1, &sec)) || (p[k] != ',' && p[k] != '.') || sec > 60)
        return 0;
    p += k + 1;
    if (!(k = read_digits(p, 3, 0, &ms)) || is_digit(p[k]))
        return 0;
    for (int i = k; i < 3; i++)
        ms *= 10; /* "1,5" is 1.500 s */
    p += k;
    *t = (double)(h * 3600 + m * 60 + sec) + (double)ms / 1000.0;
    return (size_t)(p - s);
}

static int parse_time_line(srt_ctx *c, srt_block *b, const char *l, int line)
{
    const char *p = l;
    while (is_space(*p))
        p++;
    double t0, t1;
    size_t n = parse_timestamp(p, &t0);
    const char *q = n ? p + n : NULL;
    if (q) {
        while (is_space(*q))
            q++;
        if (strncmp(q, "-->", 3) != 0)
            q = NULL;
    }
    if (q) {
        q += 3;
        while (is_space(*q))
            q++;
        n = parse_timestamp(q, &t1);
        q = n ? q + n : NULL;
    }
    if (q) {
        while (is_space(*q))
            q++;
        if (*q)
            q = NULL;
    }
    if (!q)
        return fail(c, line, RW_EFORMAT,
                    "block %d: bad time line (want HH:MM:SS,mmm --> HH:MM:SS,mmm)", b->s.index);
    if (t1 < t0)
        return fail(c, line, RW_EFORMAT, "block %d ends (%.3f s) before it starts (%.3f s)",
                    b->s.index, t1, t0);
    b->s.has_time = 1;
    b->s.t_start_s = t0;
    b->s.t_end_s = t1;
    b->time_line = line;
    b->groups |= G_TIME;
    return RW_OK;
}

/* ---- fields ----------------------------------------------------------------- */

static int check_lat(srt_ctx *c, const srt_block *b, double v, int line)
{
    if (!(v >= -90.0 && v <= 90.0))
        return fail(c, line, RW_ERANGE, "block %d: latitude %.9g is outside -90..90", b->s.index,
                    v);
    return RW_OK;
}

static int check_lon(srt_ctx *c, const srt_block *b, double v, int line)
{
    if (!(v >= -180.0 && v <= 180.0))
        return fail(c, line, RW_ERANGE, "block %d: longitude %.9g is outside -180..180", b->s.index,
                    v);
    return RW_OK;
}

static int check_alt(srt_ctx *c, const srt_block *b, const char *what, double v, int line)
{
    if (!(fabs(v) <= MAX_ALT_M))
        return fail(c, line, RW_ERANGE, "block %d: %s %.9g m is beyond +-%.0f m", b->s.index, what,
                    v, MAX_ALT_M);
    return RW_OK;
}

static int check_angle(srt_ctx *c, const srt_block *b, const char *what, double v, int line)
{
    if (!(fabs(v) <= MAX_ANGLE_DEG))
        return fail(c, line, RW_ERANGE, "block %d: %s %.9g deg is beyond +-360", b->s.index, what,
                    v);
    return RW_OK;
}

static int set_position(srt_ctx *c, srt_block *b, double lat, double lon, int line)
{
    int rc = check_lat(c, b, lat, line);
    if (rc == RW_OK)
        rc = check_lon(c, b, lon, line);
    if (rc)
        return rc;
    b->s.lat_deg = lat;
    b->s.lon_deg = lon;
    b->have_lat = b->have_lon = 1;
    b->lat_line = b->lon_line = line;
    return RW_OK;
}

/* Keys of the "key: value" shape that we use; A_* = what they set. */
enum {
    A_LAT,
    A_LON,
    A_REL,
    A_ABS,
    A_ALT,
    A_GB_YAW,
    A_GB_PITCH,
    A_GB_ROLL,
    A_FRAME,
    A_ISO,
    A_FNUM,
    A_FOCAL,
};

typedef struct {
    const char *key;
    int action;
    int units;
    int strict; /* 1: a bad value is an error; 0: ignored (informative only) */
} srt_key;

static const srt_key colon_keys[] = {
    {"latitude", A_LAT, U_DEG, 1},     {"longitude", A_LON, U_DEG, 1},
    {"longtitude", A_LON, U_DEG, 1},   {"rel_alt", A_REL, U_LEN, 1},
    {"abs_alt", A_ABS, U_LEN, 1},      {"altitude", A_ALT, U_LEN, 1},
    {"BAROMETER", A_REL, U_LEN, 1},    {"Hb", A_REL, U_LEN, 1},
    {"gb_yaw", A_GB_YAW, U_DEG, 1},    {"gb_pitch", A_GB_PITCH, U_DEG, 1},
    {"gb_roll", A_GB_ROLL, U_DEG, 1},  {"FrameCnt", A_FRAME, U_NONE, 1},
    {"iso", A_ISO, U_NONE, 0},         {"fnum", A_FNUM, U_NONE, 0},
    {"focal_len", A_FOCAL, U_NONE, 0},
};

static const char *action_name(int a)
{
    switch (a) {
    case A_LAT:
        return "latitude";
    case A_LON:
        return "longitude";
    case A_REL:
        return "relative altitude";
    case A_ABS:
        return "abs_alt";
    case A_ALT:
        return "altitude";
    case A_GB_YAW:
        return "gb_yaw";
    case A_GB_PITCH:
        return "gb_pitch";
    case A_GB_ROLL:
        return "gb_roll";
    case A_FRAME:
        return "FrameCnt";
    default:
        return "value";
    }
}

/* Apply one "key: value" / "KEY value" field; v points at the value. */
static int apply_value(srt_ctx *c, srt_block *b, const srt_key *k, const char *v, int line,
                       int last_unterminated)
{
    double x = 0;
    int point = 0;
    const char *unit = "";
    size_t ulen = 0;
    const char *vv = v;
    if ((k->action == A_LAT || k->action == A_LON) && is_na(v)) { /* "[latitude: N/A]": no fix */
        if (k->action == A_LAT) {
            b->s.lat_deg = 0.0;
            b->have_lat = b->na_lat = 1;
            b->lat_line = line;
        } else {
            b->s.lon_deg = 0.0;
            b->have_lon = b->na_lon = 1;
            b->lon_line = line;
        }
        b->pos_colon = 1;
        return RW_OK;
    }
    if (k->action == A_FNUM && (*vv == 'F' || *vv == 'f'))
        vv++; /* "Fnum:F2.8" */
    int bad = parse_value(vv, &x, &point, &unit, &ulen) != 0 || !unit_ok(unit, ulen, k->units);
    if (!bad && k->action == A_FRAME && (point || x < 0 || x > (double)(LONG_MAX / 2)))
        bad = 1;
    if (bad) {
        if (!k->strict)
            return RW_OK;
        char tb[32];
        const char *tok = token(v, tb, sizeof tb);
        if (!*tok)
            return fail(c, line, last_unterminated ? RW_ETRUNC : RW_EFORMAT,
                        "block %d: %s has no value%s", b->s.index, action_name(k->action),
                        last_unterminated ? " (file ends here)" : "");
        return fail(c, line, RW_EFORMAT, "block %d: %s '%s' is not a number", b->s.index,
                    action_name(k->action), tok);
    }
    int rc = RW_OK;
    rw_srt_sample *s = &b->s;
    switch (k->action) {
    case A_LAT:
        if ((rc = check_lat(c, b, x, line)) == RW_OK) {
            s->lat_deg = x;
            b->have_lat = 1;
            b->na_lat = 0;
            b->lat_line = line;
            b->pos_colon = 1;
        }
        break;
    case A_LON:
        if ((rc = check_lon(c, b, x, line)) == RW_OK) {
            s->lon_deg = x;
            b->have_lon = 1;
            b->na_lon = 0;
            b->lon_line = line;
            b->pos_colon = 1;
        }
        break;
    case A_REL:
        if ((rc = check_alt(c, b, "relative altitude", x, line)) == RW_OK) {
            s->rel_alt_m = x;
            s->has_rel_alt = 1;
            b->groups |= G_REL;
        }
        break;
    case A_ABS:
        if ((rc = check_alt(c, b, "abs_alt", x, line)) == RW_OK) {
            s->abs_alt_m = x;
            s->has_abs_alt = 1;
            b->groups |= G_ABS;
        }
        break;
    case A_ALT:
        if ((rc = check_alt(c, b, "altitude", x, line)) == RW_OK) {
            s->alt_m = x;
            s->has_alt = 1;
            b->groups |= G_ALT;
        }
        break;
    case A_GB_YAW:
    case A_GB_PITCH:
    case A_GB_ROLL:
        if ((rc = check_angle(c, b, action_name(k->action), x, line)) == RW_OK) {
            if (k->action == A_GB_YAW)
                s->gimbal_yaw_deg = x;
            else if (k->action == A_GB_PITCH)
                s->gimbal_pitch_deg = x;
            else
                s->gimbal_roll_deg = x;
            b->gb |= 1u << (k->action - A_GB_YAW);
            b->gb_line = line;
        }
        break;
    case A_FRAME:
        s->frame = (long)x;
        b->groups |= G_FRAME;
        break;
    case A_ISO:
        s->iso = x;
        s->has_iso = 1;
        break;
    case A_FNUM:
        s->fnum = x >= 50.0 ? x / 100.0 : x; /* Air 2S: "280" = f/2.8 */
        s->has_fnum = 1;
        break;
    case A_FOCAL:
        s->focal_len = x;
        s->has_focal_len = 1;
        break;
    default:
        break;
    }
    return rc;
}

/* "KEY (a, b, ...)" at p (just after '('): the values and their units. */
typedef struct {
    int n;
    double v[4];
    int na[4]; /* the value was "N/A" (v = 0) */
    int point[4];
    const char *unit[4];
    size_t ulen[4];
} srt_tuple;

static int parse_tuple(srt_ctx *c, srt_block *b, const char *key, size_t klen, const char *p,
                       srt_tuple *t, const char **end, int line, int last_unterminated)
{
    t->n = 0;
    for (;;) {
        while (is_space(*p))
            p++;
        if (*p == '\0')
            break;
        if (t->n == 4)
            return fail(c, line, RW_EFORMAT, "block %d: %.*s(...) has more than 4 values",
                        b->s.index, (int)klen, key);
        t->na[t->n] = is_na(p);
        if (t->na[t->n]) { /* "GPS(N/A,N/A,3)": checked by key in apply_tuple */
            t->v[t->n] = 0.0;
            t->point[t->n] = 0;
            t->unit[t->n] = p + 3;
            t->ulen[t->n] = 0;
            p += 3;
        } else {
            if (parse_value(p, &t->v[t->n], &t->point[t->n], &t->unit[t->n], &t->ulen[t->n]) != 0) {
                char tb[32];
                const char *tok = token(p, tb, sizeof tb);
                return fail(c, line, RW_EFORMAT, "block %d: %.*s(...) value '%s' is not a number",
                            b->s.index, (int)klen, key, tok);
            }
            p += parse_num(p, &t->v[t->n], NULL) + t->ulen[t->n];
        }
        t->n++;
        while (is_space(*p))
            p++;
        if (*p == ',') {
            p++;
            continue;
        }
        if (*p == ')') {
            *end = p + 1;
            return RW_OK;
        }
        if (*p != '\0') {
            char tb[32];
            return fail(c, line, RW_EFORMAT, "block %d: %.*s(...): unexpected '%s'", b->s.index,
                        (int)klen, key, token(p, tb, sizeof tb));
        }
    }
    if (last_unterminated)
        return fail(c, line, RW_ETRUNC, "file ends inside block %d, in the middle of %.*s(...)",
                    b->s.index, (int)klen, key);
    return fail(c, line, RW_EFORMAT, "block %d: %.*s( is not closed on its line", b->s.index,
                (int)klen, key);
}

static int tuple_units(const srt_tuple *t, int from, int to, int kind)
{
    for (int i = from; i < to && i < t->n; i++)
        if (!unit_ok(t->unit[i], t->ulen[i], kind))
            return 0;
    return 1;
}

static int apply_tuple(srt_ctx *c, srt_block *b, const char *key, size_t klen, const srt_tuple *t,
                       int line)
{
    rw_srt_sample *s = &b->s;
    int rc;
    int gps = key_is(key, klen, "GPS"), home = key_is(key, klen, "HOME");
    if (!gps && !home) /* N/A only stands for a missing fix */
        for (int i = 0; i < t->n; i++)
            if (t->na[i])
                return fail(c, line, RW_EFORMAT, "block %d: %.*s(...) value 'N/A' is not a number",
                            b->s.index, (int)klen, key);
    if (gps) {
        if (t->n != 2 && t->n != 3)
            return fail(c, line, RW_EFORMAT, "block %d: GPS(...) has %d values, want 2 or 3",
                        b->s.index, t->n);
        if (!tuple_units(t, 0, 2, U_NONE) || (t->n == 3 && !unit_ok(t->unit[2], t->ulen[2], U_LEN)))
            return fail(c, line, RW_EFORMAT, "block %d: GPS(...) values have unexpected units",
                        b->s.index);
        if (t->na[0] != t->na[1])
            return fail(c, line, RW_EFORMAT, "block %d: GPS(...) is N/A for only one coordinate",
                        b->s.index);
        /* third value with a unit or a point = altitude: (lat, lon, alt);
         * a whole number = satellites: legacy (lon, lat, sats) */
        int lat_first = t->n == 3 && !t->na[2] && (t->ulen[2] > 0 || t->point[2]);
        double lat = lat_first ? t->v[0] : t->v[1];
        double lon = lat_first ? t->v[1] : t->v[0];
        b->gps_lat_first = lat_first;
        b->na_lat = b->na_lon = t->na[0]; /* GPS(N/A,N/A,3): no fix, kept as (0, 0) */
        b->pos_colon = 0;
        return set_position(c, b, lat, lon, line);
    }
    if (home) {
        if (t->n != 2 && t->n != 3)
            return fail(c, line, RW_EFORMAT, "block %d: HOME(...) has %d values, want 2 or 3",
                        b->s.index, t->n);
        if (t->na[0] != t->na[1])
            return fail(c, line, RW_EFORMAT, "block %d: HOME(...) is N/A for only one coordinate",
                        b->s.index);
        if (t->na[0]) /* HOME(N/A,N/A): no home point */
            return RW_OK;
        if (!tuple_units(t, 0, 2, U_NONE))
            return fail(c, line, RW_EFORMAT, "block %d: HOME(...) values have unexpected units",
                        b->s.index);
        b->home_a = t->v[0];
        b->home_b = t->v[1];
        b->have_home = 1;
        b->home_line = line;
        return RW_OK;
    }
    int gimbal = key_is(key, klen, "G.PRY");
    if (gimbal || key_is(key, klen, "F.PRY")) {
        if (t->n != 3)
            return fail(c, line, RW_EFORMAT,
                        "block %d: %.*s(...) has %d values, want pitch, roll, yaw", b->s.index,
                        (int)klen, key, t->n);
        if (!tuple_units(t, 0, 3, U_DEG))
            return fail(c, line, RW_EFORMAT, "block %d: %.*s(...) values have unexpected units",
                        b->s.index, (int)klen, key);
        for (int i = 0; i < 3; i++)
            if ((rc = check_angle(c, b, gimbal ? "G.PRY angle" : "F.PRY angle", t->v[i], line)))
                return rc;
        if (gimbal) {
            s->gimbal_pitch_deg = t->v[0];
            s->gimbal_roll_deg = t->v[1];
            s->gimbal_yaw_deg = t->v[2];
            b->gb = 7;
            b->gb_line = line;
        } else {
            s->aircraft_pitch_deg = t->v[0];
            s->aircraft_roll_deg = t->v[1];
            s->aircraft_yaw_deg = t->v[2];
            s->has_aircraft = 1;
            b->groups |= G_AIRCRAFT;
        }
        return RW_OK;
    }
    if (key_is(key, klen, "BAROMETER")) { /* Avata 2: BAROMETER(91.2) */
        if (t->n != 1 || !unit_ok(t->unit[0], t->ulen[0], U_LEN))
            return fail(c, line, RW_EFORMAT, "block %d: BAROMETER(...) wants one height",
                        b->s.index);
        if ((rc = check_alt(c, b, "relative altitude", t->v[0], line)))
            return rc;
        s->rel_alt_m = t->v[0];
        s->has_rel_alt = 1;
        b->groups |= G_REL;
        return RW_OK;
    }
    return RW_OK;
}

static int tuple_key(const char *key, size_t klen)
{
    return key_is(key, klen, "GPS") || key_is(key, klen, "HOME") || key_is(key, klen, "G.PRY") ||
           key_is(key, klen, "F.PRY") || key_is(key, klen, "BAROMETER");
}

/* One text line (HTML tags already removed) of block b. */
static int scan_text(srt_ctx *c, srt_block *b, const char *l, int line, int last_unterminated)
{
    int depth = 0, rc;
    for (const char *q = l; *q; q++) {
        if (*q == '[')
            depth++;
        else if (*q == ']' && depth > 0)
            depth--;
    }
    if (depth > 0) {
        if (last_unterminated)
            return fail(c, line, RW_ETRUNC,
                        "file ends inside block %d, in the middle of a '[...]' field", b->s.index);
        return fail(c, line, RW_EFORMAT, "block %d: '[' is not closed on its line", b->s.index);
    }
    if (!b->have_clock) {
        for (const char *q = l; *q; q++) {
            if (is_digit(*q) && (q == l || !is_digit(q[-1])) && parse_clock(q, &b->s.clock_s)) {
                b->s.has_clock = 1;
                b->have_clock = 1;
                break;
            }
        }
    }
    size_t i = 0;
    while (l[i]) {
        if (!is_alpha(l[i]) || (i > 0 && is_word(l[i - 1]))) {
            i++;
            continue;
        }
        size_t j = i;
        while (is_word(l[j]))
            j++;
        const char *key = l + i;
        size_t klen = j - i;
        size_t k = j;
        while (is_space(l[k]))
            k++;
        if (l[k] == '(' && tuple_key(key, klen)) {
            srt_tuple t;
            const char *end = NULL;
            if ((rc = parse_tuple(c, b, key, klen, l + k + 1, &t, &end, line, last_unterminated)))
                return rc;
            if ((rc = apply_tuple(c, b, key, klen, &t, line)))
                return rc;
            i = (size_t)(end - l);
            continue;
        }
        if (l[k] == ':') {
            size_t v = k + 1;
            while (is_space(l[v]))
                v++;
            for (size_t q = 0; q < sizeof colon_keys / sizeof colon_keys[0]; q++) {
                if (key_is(key, klen, colon_keys[q].key)) {
                    if ((rc = apply_value(c, b, &colon_keys[q], l + v, line, last_unterminated)))
                        return rc;
                    break;
                }
            }
            i = k + 1; /* resume behind the colon: "EV: Fnum:2.2" */
            continue;
        }
        /* comma style: "H 200.70m", "ISO 260" (case as DJI writes it), "F/2.8" */
        if (klen == 1 && key[0] == 'F' && l[j] == '/') {
            static const srt_key fk = {"F", A_FNUM, U_NONE, 0};
            b->comma_fields = 1;
            if ((rc = apply_value(c, b, &fk, l + j + 1, line, last_unterminated)))
                return rc;
        } else if (k > j && (is_digit(l[k]) || l[k] == '-' || l[k] == '+' || l[k] == '.')) {
            static const srt_key hk = {"H", A_REL, U_LEN, 1};
            static const srt_key ik = {"ISO", A_ISO, U_NONE, 0};
            if (klen == 1 && key[0] == 'H') {
                b->comma_fields = 1;
                rc = apply_value(c, b, &hk, l + k, line, last_unterminated);
            } else if (klen == 3 && memcmp(key, "ISO", 3) == 0) {
                b->comma_fields = 1;
                rc = apply_value(c, b, &ik, l + k, line, last_unterminated);
            } else {
                rc = RW_OK;
            }
            if (rc)
                return rc;
        }
        i = j;
    }
    return RW_OK;
}

/* ---- blocks ---------------------------------------------------------------- */

static int push_sample(rw_srt *out, const rw_srt_sample *s)
{
    if (out->n == out->cap) {
        size_t nc = out->cap ? out->cap * 2 : 256;
        if (nc < out->cap || nc > SIZE_MAX / sizeof *out->v)
            return RW_ENOMEM;
        rw_srt_sample *nv = realloc(out->v, nc * sizeof *nv);
        if (!nv)
            return RW_ENOMEM;
        out->v = nv;
        out->cap = nc;
    }
    out->v[out->n++] = *s;
    return RW_OK;
}

static void block_start(srt_block *b, int index, int line)
{
    memset(b, 0, sizeof *b);
    b->open = 1;
    b->expect_time = 1;
    b->s.index = index;
    b->s.line = line;
    b->last_line = line;
    b->s.t_start_s = b->s.t_end_s = NAN;
    b->s.frame = -1;
}

/* Check block b and append it. at_eof: the file ended inside or right after
 * it (it is the last block); eof_line: the last line of the file. */
static int block_finish(srt_ctx *c, rw_srt *out, srt_block *b, srt_common *cm, int at_eof,
                        int eof_line)
{
    rw_srt_sample *s = &b->s;
    b->open = 0;
    if (b->gb && b->gb != 7)
        return fail(c, b->gb_line, at_eof ? RW_ETRUNC : RW_EFORMAT,
                    "block %d: gimbal angles incomplete (gb_yaw, gb_pitch and gb_roll go together)",
                    s->index);
    if (b->gb == 7) {
        s->has_gimbal = 1;
        b->groups |= G_GIMBAL;
    }
    if (b->have_home) { /* HOME(...) in the order of the block's GPS(...): (lon, lat) unless lat-first */
        double hlat = b->gps_lat_first ? b->home_a : b->home_b;
        double hlon = b->gps_lat_first ? b->home_b : b->home_a;
        int rc = check_lat(c, b, hlat, b->home_line);
        if (rc == RW_OK)
            rc = check_lon(c, b, hlon, b->home_line);
        if (rc)
            return rc;
        s->home_lat_deg = hlat;
        s->home_lon_deg = hlon;
        s->has_home = 1;
    }
    if (b->have_lat && b->have_lon && b->na_lat != b->na_lon)
        return fail(c, b->na_lat ? b->lat_line : b->lon_line, RW_EFORMAT,
                    "block %d: %s is N/A but the %s is not", s->index,
                    b->na_lat ? "latitude" : "longitude", b->na_lat ? "longitude" : "latitude");
    if (b->have_lat != b->have_lon) {
        if (at_eof)
            return fail(c, eof_line, RW_ETRUNC,
                        "file ends inside block %d (line %d), before its %s", s->index, s->line,
                        b->have_lat ? "longitude" : "latitude");
        return fail(c, b->have_lat ? b->lat_line : b->lon_line, RW_EFORMAT,
                    "block %d has a %s but no %s", s->index, b->have_lat ? "latitude" : "longitude",
                    b->have_lat ? "longitude" : "latitude");
    }
    if (!b->have_lat) {
        if (at_eof)
            return fail(c, eof_line, RW_ETRUNC,
                        "file ends inside block %d (line %d), before its GPS position", s->index,
                        s->line);
        return fail(c, s->line, RW_EFORMAT, "block %d (lines %d-%d) has no GPS position", s->index,
                    s->line, b->last_line);
    }
    int st = b->pos_colon ? ST_BRACKET : (b->comma_fields ? ST_COMMA : ST_LEGACY);
    if (out->n > 0) {
        /* the time line is a matter of the file, the other groups of the style */
        unsigned missing =
            (cm->all & ~b->groups & G_TIME) | (cm->seen[st] ? cm->style[st] & ~b->groups : 0);
        if (missing & G_TIME) /* the time line comes right after the number: not a cut */
            return fail(c, s->line, RW_EFORMAT, "block %d has no %s (the blocks before it have)",
                        s->index, group_name(G_TIME));
        if (missing) {
            if (at_eof)
                return fail(c, eof_line, RW_ETRUNC,
                            "file ends inside block %d (line %d), before its %s", s->index, s->line,
                            group_name(missing));
            return fail(c, s->line, RW_EFORMAT, "block %d has no %s (the blocks before it have)",
                        s->index, group_name(missing));
        }
        if ((b->groups & G_TIME) && !(cm->all & G_TIME))
            return fail(c, b->time_line, RW_EFORMAT,
                        "block %d has a time line but block %d has none", s->index,
                        out->v[0].index);
        const rw_srt_sample *p = &out->v[out->n - 1];
        if (s->has_time && s->t_start_s < p->t_start_s)
            return fail(c, b->time_line, RW_EFORMAT,
                        "block %d starts at %.3f s, before block %d (%.3f s)", s->index,
                        s->t_start_s, p->index, p->t_start_s);
        if (out->has_frames && (b->groups & G_FRAME) && s->frame <= p->frame)
            out->frames_increasing = 0;
        if (st != cm->last_style && cm->style_line == 0) {
            cm->style_block = s->index;
            cm->style_line = s->line;
            cm->style_from = cm->last_style;
            cm->style_to = st;
        }
        cm->all &= b->groups;
    } else {
        cm->all = b->groups;
        out->frames_increasing = 1;
    }
    cm->style[st] = cm->seen[st] ? cm->style[st] & b->groups : b->groups;
    cm->seen[st] = 1;
    cm->last_style = st;
    if (b->groups & G_FRAME) {
        if (cm->have_frame && s->frame <= cm->last_frame && cm->restart_line == 0) {
            cm->restart_block = s->index;
            cm->restart_line = s->line;
            cm->restart_from = cm->last_frame;
            cm->restart_to = s->frame;
        }
        cm->have_frame = 1;
        cm->last_frame = s->frame;
    }
    out->has_frames = (cm->all & G_FRAME) != 0;
    s->has_pos =
        !(s->lat_deg == 0.0 && s->lon_deg == 0.0); /* DJI's "no fix" (N/A is kept as 0, 0) */
    s->fix_before = s->fix_after = RW_SRT_NONE;
    if (s->has_pos)
        out->n_fix++;
    if (push_sample(out, s))
        return fail(c, s->line, RW_ENOMEM, "out of memory at block %d", s->index);
    return RW_OK;
}

/* ---- gaps in the fix and notes --------------------------------------------- */

/* Every block learns the nearest fixed blocks at or before / after it. */
static void link_fixes(rw_srt *out)
{
    size_t last = RW_SRT_NONE;
    for (size_t i = 0; i < out->n; i++) {
        if (out->v[i].has_pos)
            last = i;
        out->v[i].fix_before = last;
    }
    last = RW_SRT_NONE;
    for (size_t i = out->n; i-- > 0;) {
        if (out->v[i].has_pos)
            last = i;
        out->v[i].fix_after = last;
    }
}

/* The gap that no-fix block i is in: from the end of the fixed block before
 * it to the start of the one after it, in seconds (timed files). Returns 1
 * when it is interpolated. */
static int gap_interpolated(const rw_srt *s, size_t i, double *len_s)
{
    const rw_srt_sample *b = &s->v[i];
    *len_s = NAN;
    if (!s->timed || b->fix_before == RW_SRT_NONE || b->fix_after == RW_SRT_NONE)
        return 0;
    *len_s = s->v[b->fix_after].t_start_s - s->v[b->fix_before].t_end_s;
    return *len_s <= RW_SRT_INTERP_MAX_S + INTERP_SLACK_S;
}

/* Append one line "NAME: text\n" to out->notes (cut to fit, always whole). */
static void note(const srt_ctx *c, rw_srt *out, const char *fmt, ...)
{
    size_t used = strlen(out->notes), cap = sizeof out->notes;
    if (used + 2 >= cap)
        return;
    char *p = out->notes + used;
    size_t room = cap - used - 1; /* keep one byte for the '\n' */
    int n = snprintf(p, room, "%s: ", c->name);
    if (n >= 0 && (size_t)n < room) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(p + n, room - (size_t)n, fmt, ap);
        va_end(ap);
    }
    for (char *q = p; *q; q++) /* one line: names may hold anything */
        if ((unsigned char)*q < 0x20)
            *q = '?';
    size_t k = strlen(p);
    p[k] = '\n';
    p[k + 1] = '\0';
}

/* One gap for the gap line: "blocks 20-24 (5.0 s, no position)". */
static int gap_text(const rw_srt *s, size_t a, size_t z, char *buf, size_t cap)
{
    const rw_srt_sample *va = &s->v[a], *vz = &s->v[z];
    char blocks[48], len[32] = "";
    if (a == z)
        snprintf(blocks, sizeof blocks, "block %d", va->index);
    else
        snprintf(blocks, sizeof blocks, "blocks %d-%d", va->index, vz->index);
    double gap_s;
    int interp = gap_interpolated(s, a, &gap_s);
    if (s->timed) {
        if (isnan(gap_s)) /* before the first fix or after the last: the blocks' own span */
            gap_s = vz->t_end_s - va->t_start_s;
        snprintf(len, sizeof len, "%.1f s, ", gap_s > 0 ? gap_s : 0.0);
    }
    const char *what = interp                          ? "interpolated"
                       : va->fix_before == RW_SRT_NONE ? "before the first fix, no position"
                       : vz->fix_after == RW_SRT_NONE  ? "after the last fix, no position"
                                                       : "no position";
    return snprintf(buf, cap, "%s (%s%s)", blocks, len, what);
}

static void write_notes(const srt_ctx *c, rw_srt *out, const srt_common *cm)
{
    size_t nofix = out->n - out->n_fix, shown = 0;
    char list[400] = "";
    size_t used = 0;
    out->n_gaps = 0;
    for (size_t i = 0; i < out->n; i++) {
        if (out->v[i].has_pos || (i > 0 && !out->v[i - 1].has_pos))
            continue;
        size_t z = i;
        while (z + 1 < out->n && !out->v[z + 1].has_pos)
            z++;
        out->n_gaps++;
        if (shown < 3) {
            char g[128];
            gap_text(out, i, z, g, sizeof g);
            int n = snprintf(list + used, sizeof list - used, "%s%s", shown ? ", " : "", g);
            if (n > 0 && (size_t)n < sizeof list - used)
                used += (size_t)n;
            shown++;
        }
    }
    if (out->n_gaps > 0) {
        char more[48] = "";
        if (out->n_gaps > shown)
            snprintf(more, sizeof more, " and %zu more", out->n_gaps - shown);
        if (out->timed)
            note(c, out,
                 "no GPS fix in %zu of %zu blocks, %zu gap%s: %s%s; gaps up to %g s are "
                 "interpolated, "
                 "frames in longer ones have no position",
                 nofix, out->n, out->n_gaps, out->n_gaps == 1 ? "" : "s", list, more,
                 RW_SRT_INTERP_MAX_S);
        else
            note(c, out,
                 "no GPS fix in %zu of %zu blocks, %zu gap%s: %s%s; without time lines nothing is "
                 "interpolated, so those frames have no position",
                 nofix, out->n, out->n_gaps, out->n_gaps == 1 ? "" : "s", list, more);
    }
    if (cm->restart_line)
        note(c, out, "FrameCnt %ld follows FrameCnt %ld at block %d (line %d)%s", cm->restart_to,
             cm->restart_from, cm->restart_block, cm->restart_line,
             out->timed ? ", as in recordings joined into one file: frames are matched to blocks "
                          "by the subtitle "
                          "times, not by FrameCnt"
                        : "; without time lines a frame takes the first block with its FrameCnt");
    if (cm->style_line)
        note(c, out,
             "block %d (line %d) is in the %s, the blocks before it in the %s: each block is read "
             "in its "
             "own style",
             cm->style_block, cm->style_line, style_name(cm->style_to), style_name(cm->style_from));
}

/* ---- lines ------------------------------------------------------------------ */

/* The line starting at text[p]: its length, and the start of the next line.
 * Line ends: LF, CRLF or a lone CR. */
static size_t line_at(const char *text, size_t len, size_t p, size_t *next, int *terminated)
{
    size_t q = p;
    while (q < len && text[q] != '\n' && text[q] != '\r')
        q++;
    *terminated = q < len;
    if (q < len && text[q] == '\r' && q + 1 < len && text[q + 1] == '\n')
        *next = q + 2;
    else
        *next = q < len ? q + 1 : q;
    return q - p;
}

/* Only digits after trimming blanks (a block number). */
static int number_line(const char *l, size_t n, long *v)
{
    size_t a = 0, e = n;
    while (a < e && is_space(l[a]))
        a++;
    while (e > a && is_space(l[e - 1]))
        e--;
    if (a == e)
        return 0;
    long x = 0;
    for (size_t i = a; i < e; i++) {
        if (!is_digit(l[i]))
            return 0;
        if (x > 200000000L)
            return -1; /* absurd block number */
        x = x * 10 + (l[i] - '0');
    }
    *v = x;
    return 1;
}

static int contains_arrow(const char *l, size_t n)
{
    for (size_t i = 0; i + 3 <= n; i++)
        if (l[i] == '-' && l[i + 1] == '-' && l[i + 2] == '>')
            return 1;
    return 0;
}

/* Copy the line without HTML tags (<...>; an unclosed '<' drops the rest). */
static void strip_tags(const char *l, size_t n, char *out)
{
    size_t o = 0;
    for (size_t i = 0; i < n; i++) {
        if (l[i] == '<') {
            while (i < n && l[i] != '>')
                i++;
            continue;
        }
        out[o++] = l[i];
    }
    out[o] = '\0';
}

int rw_srt_parse(const char *text, size_t len, const char *name, rw_srt *out, char *err,
                 size_t errlen)
{
    srt_ctx c = {name ? name : "(srt)", err, errlen};
    if (err && errlen)
        err[0] = '\0';
    if (!out)
        return RW_EINVAL;
    memset(out, 0, sizeof *out);
    if (!text && len)
        return fail(&c, 0, RW_EINVAL, "no text");
    size_t p = 0;
    if (len >= 3 && (unsigned char)text[0] == 0xEF && (unsigned char)text[1] == 0xBB &&
        (unsigned char)text[2] == 0xBF)
        p = 3; /* UTF-8 byte-order mark */
    char *buf = malloc(len + 1);
    if (!buf)
        return fail(&c, 0, RW_ENOMEM, "out of memory for %zu bytes", len);

    srt_block b;
    memset(&b, 0, sizeof b);
    srt_common cm;
    memset(&cm, 0, sizeof cm);
    cm.all = G_ALL;
    int line = 0, rc = RW_OK, blank_only = 1;
    while (p < len && rc == RW_OK) {
        size_t next;
        int terminated;
        size_t n = line_at(text, len, p, &next, &terminated);
        const char *l = text + p;
        line++;
        p = next;
        for (size_t i = 0; i < n; i++) {
            unsigned char ch = (unsigned char)l[i];
            if ((ch < 0x20 && ch != '\t') || ch == 0x7F) {
                rc = fail(&c, line, RW_EFORMAT, "not a text file (byte 0x%02X in column %zu)", ch,
                          i + 1);
                break;
            }
        }
        if (rc)
            break;
        int blank = 1;
        for (size_t i = 0; i < n; i++)
            if (!is_space(l[i]))
                blank = 0;
        if (!blank)
            blank_only = 0;
        long num;
        if (!b.open) {
            if (blank)
                continue;
            int k = number_line(l, n, &num);
            if (k <= 0) {
                char tb[40];
                size_t m = n < sizeof tb - 1 ? n : sizeof tb - 1;
                for (size_t i = 0; i < m; i++) /* printable ASCII only in messages */
                    tb[i] = (unsigned char)l[i] >= 0x20 && (unsigned char)l[i] < 0x7F ? l[i] : '?';
                tb[m] = '\0';
                rc = fail(&c, line, RW_EFORMAT, "expected a block number, found '%s%s'", tb,
                          n > m ? "..." : "");
                break;
            }
            block_start(&b, (int)num, line);
            continue;
        }
        if (blank) {
            rc = block_finish(&c, out, &b, &cm, 0, line);
            continue;
        }
        b.last_line = line;
        if (b.expect_time) {
            b.expect_time = 0;
            if (contains_arrow(l, n)) {
                strip_tags(l, n, buf); /* not needed by DJI, harmless */
                rc = parse_time_line(&c, &b, buf, line);
                continue;
            }
        } else if (contains_arrow(l, n)) {
            rc = fail(&c, line, RW_EFORMAT, "block %d: time line in the middle of the block",
                      b.s.index);
            break;
        }
        /* a block number directly followed by a time line: the blank line
         * between the blocks is missing */
        if (number_line(l, n, &num) == 1) {
            size_t n2, nn;
            int t2;
            n2 = line_at(text, len, p, &nn, &t2);
            if (p < len && contains_arrow(text + p, n2)) {
                b.last_line = line - 1;
                if ((rc = block_finish(&c, out, &b, &cm, 0, line)) == RW_OK)
                    block_start(&b, (int)num, line);
                continue;
            }
        }
        strip_tags(l, n, buf);
        rc = scan_text(&c, &b, buf, line, !terminated);
    }
    if (rc == RW_OK && b.open)
        rc = block_finish(&c, out, &b, &cm, 1, line);
    if (rc == RW_OK && out->n == 0) /* (a non-blank line outside a block fails above) */
        rc = fail(&c, line > 0 ? line : 1, RW_EFORMAT, "no SRT blocks (%s)",
                  line == 0 ? "empty file" : (blank_only ? "only white space" : "no block"));
    if (rc == RW_OK && out->n_fix == 0)
        rc = fail(&c, out->v[0].line, RW_EUNSUP,
                  "no block has a GPS fix (every position is 0, 0 or N/A)");
    if (rc == RW_OK) {
        out->timed = (cm.all & G_TIME) != 0;
        out->has_frames = (cm.all & G_FRAME) != 0;
        if (!out->has_frames)
            out->frames_increasing = 0;
        link_fixes(out);
        write_notes(&c, out, &cm);
    }
    free(buf);
    if (rc != RW_OK)
        rw_srt_free(out);
    return rc;
}

int rw_srt_load(const char *path, rw_srt *out, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out || !path)
        return RW_EINVAL;
    memset(out, 0, sizeof *out);
    char *data = NULL;
    size_t len = 0;
    int rc = rw_file_read_all(path, RW_SRT_MAX_BYTES, &data, &len);
    if (rc) {
        rw_errf(err, errlen, "%s: cannot read: %s", path,
                rc == RW_ERANGE ? "larger than 1 GiB, not a flight log" : rw_strerror(rc));
        return rc;
    }
    rc = rw_srt_parse(data, len, path, out, err, errlen);
    free(data);
    return rc;
}

void rw_srt_free(rw_srt *s)
{
    if (!s)
        return;
    free(s->v);
    memset(s, 0, sizeof *s);
}

/* ---- poses ------------------------------------------------------------------ */

int rw_srt_find(const rw_srt *s, long frame, double fps, size_t *index)
{
    if (!s || !index || frame < 0 || s->n == 0)
        return RW_EINVAL;
    const rw_srt_sample *v = s->v;
    if (s->timed) {
        if (!(fps > 0.0) || !isfinite(fps))
            return RW_EINVAL;
        double t = ((double)frame + 0.5) / fps;
        if (!(t < v[s->n - 1].t_end_s))
            return RW_ERANGE;
        size_t lo = 0, hi = s->n; /* first block starting after t */
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (v[mid].t_start_s <= t)
                lo = mid + 1;
            else
                hi = mid;
        }
        *index = lo == 0 ? 0 : lo - 1;
        return RW_OK;
    }
    if (s->has_frames) {
        long want = frame + 1;
        if (s->frames_increasing) {
            size_t lo = 0, hi = s->n;
            while (lo < hi) {
                size_t mid = lo + (hi - lo) / 2;
                if (v[mid].frame < want)
                    lo = mid + 1;
                else
                    hi = mid;
            }
            if (lo < s->n && v[lo].frame == want) {
                *index = lo;
                return RW_OK;
            }
            return RW_ERANGE;
        }
        for (size_t i = 0; i < s->n; i++) {
            if (v[i].frame == want) {
                *index = i;
                return RW_OK;
            }
        }
        return RW_ERANGE;
    }
    return RW_EUNSUP;
}

/* Position of a frame in block i (found by rw_srt_find). */
static void position_in(const rw_srt *s, size_t i, long frame, double fps, double *lat, double *lon,
                        int *kind)
{
    const rw_srt_sample *b = &s->v[i];
    double gap_s;
    if (b->has_pos) {
        *lat = b->lat_deg;
        *lon = b->lon_deg;
        *kind = RW_SRT_FIX;
    } else if (gap_interpolated(s, i, &gap_s)) {
        const rw_srt_sample *a = &s->v[b->fix_before], *z = &s->v[b->fix_after];
        double t = ((double)frame + 0.5) / fps, f = 0.5;
        if (gap_s > 0) {
            f = (t - a->t_end_s) / gap_s;
            f = f < 0 ? 0 : (f > 1 ? 1 : f);
        }
        double dlon = remainder(z->lon_deg - a->lon_deg, 360.0); /* the short way round */
        double x = a->lon_deg + f * dlon;
        *lat = a->lat_deg + f * (z->lat_deg - a->lat_deg);
        *lon = x > 180.0 ? x - 360.0 : (x < -180.0 ? x + 360.0 : x);
        *kind = RW_SRT_INTERP;
    } else {
        *lat = *lon = NAN;
        *kind = RW_SRT_NOPOS;
    }
}

int rw_srt_position_at(const rw_srt *s, long frame, double fps, double *lat_deg, double *lon_deg,
                       int *kind)
{
    if (!lat_deg || !lon_deg || !kind)
        return RW_EINVAL;
    size_t i;
    int rc = rw_srt_find(s, frame, fps, &i);
    if (rc)
        return rc;
    position_in(s, i, frame, fps, lat_deg, lon_deg, kind);
    return RW_OK;
}

int rw_srt_pose_at(const rw_srt *s, long frame, double fps, double takeoff_height_m,
                   double water_level_m, const rw_pose *defaults, rw_pose *out)
{
    if (!defaults || !out)
        return RW_EINVAL;
    size_t i;
    int rc = rw_srt_find(s, frame, fps, &i);
    if (rc)
        return rc;
    const rw_srt_sample *b = &s->v[i];
    rw_pose p = *defaults;
    int kind;
    position_in(s, i, frame, fps, &p.lat_deg, &p.lon_deg, &kind);
    if (b->has_rel_alt && isfinite(takeoff_height_m))
        p.height_m = b->rel_alt_m + takeoff_height_m;
    else if (b->has_abs_alt && isfinite(water_level_m))
        p.height_m = b->abs_alt_m - water_level_m;
    if (b->has_gimbal) {
        double y = fmod(b->gimbal_yaw_deg, 360.0);
        if (y < 0.0)
            y += 360.0;
        if (y >= 360.0) /* -1e-17 + 360 rounds to 360 */
            y -= 360.0;
        p.yaw_deg = y + 0.0; /* no -0 */
        p.pitch_deg = b->gimbal_pitch_deg;
        p.roll_deg = b->gimbal_roll_deg;
    }
    *out = p;
    return RW_OK;
}
