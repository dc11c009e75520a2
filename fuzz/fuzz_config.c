/* fuzz_config.c - the configuration: INI text (rw_config_parse) and the
 * file-plus-command-line loader every program uses (rw_config_load).
 *
 * Input: INI text, optionally followed by a line "%%" and then one
 * command-line argument per line ("--set", "flow.alpha=3", "--step", "4",
 * ...), as a program's argv would carry them.
 *
 * Properties checked:
 *   - rw_config_parse and rw_config_load (the same text from a file, no
 *     arguments) agree; an error is one non-empty line naming the file;
 *   - an accepted configuration passes rw_config_validate;
 *   - its JSON form (rw_config_json, written into rips.json) is an object
 *     whose section and key names are each unique, and it round-trips:
 *     every value read back from the JSON into fresh defaults with
 *     rw_config_set is accepted (so each key is of its type and inside its
 *     range) and gives the same JSON again;
 *   - with a complete camera and pose, rw_config_camera gives finite
 *     intrinsics with positive focal lengths;
 *   - with arguments, rw_config_load either fails with one line or gives a
 *     configuration with the same properties. */
#include <math.h>

#include "fuzz_common.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_error.h"

#define NAME "fuzz.conf"
#define MAX_ARGS 32

/* ---- a reader for exactly the JSON rw_config_json writes ---------------- */

typedef struct {
    const char *s;
    size_t n, i;
} jin;

/* A JSON string at j->s[i] ('"' expected) into out (decoded); 0 or -1. */
static int jstring(jin *j, char *out, size_t cap)
{
    size_t o = 0;
    if (j->i >= j->n || j->s[j->i] != '"')
        return -1;
    j->i++;
    while (j->i < j->n && j->s[j->i] != '"') {
        unsigned char c = (unsigned char)j->s[j->i++];
        if (c < 0x20)
            return -1; /* must have been escaped */
        if (c == '\\') {
            if (j->i >= j->n)
                return -1;
            char e = j->s[j->i++];
            if (e == '"' || e == '\\') {
                c = (unsigned char)e;
            } else if (e == 'u' && j->i + 4 <= j->n) {
                unsigned v = 0;
                for (int k = 0; k < 4; k++) {
                    char h = j->s[j->i++];
                    v = v * 16 + (unsigned)(h >= '0' && h <= '9'   ? h - '0'
                                            : h >= 'a' && h <= 'f' ? h - 'a' + 10
                                                                   : 99);
                }
                if (v >= 0x20)
                    return -1; /* only control characters are escaped */
                c = (unsigned char)v;
            } else {
                return -1;
            }
        }
        if (o + 1 >= cap)
            return -1;
        out[o++] = (char)c;
    }
    if (j->i >= j->n)
        return -1;
    j->i++;
    out[o] = '\0';
    return 0;
}

static int jchar(jin *j, char c)
{
    if (j->i < j->n && j->s[j->i] == c) {
        j->i++;
        return 1;
    }
    return 0;
}

/* Check the JSON of c and replay it into fresh defaults; returns that JSON. */
static void check_json(const rw_config *c)
{
    size_t need = rw_config_json(c, NULL, 0);
    char *js = malloc(need + 1);
    FUZZ_CHECK(js != NULL, "out of memory");
    FUZZ_CHECK(rw_config_json(c, js, need + 1) == need && strlen(js) == need,
               "rw_config_json size mismatch");
    rw_config c2;
    rw_config_defaults(&c2);
    jin j = {js, need, 0};
    char sections[64][64];
    int nsec = 0;
    FUZZ_CHECK(jchar(&j, '{'), "JSON does not start with '{': %.60s", js);
    do {
        char sec[64];
        FUZZ_CHECK(jstring(&j, sec, sizeof sec) == 0 && jchar(&j, ':') && jchar(&j, '{'),
                   "bad section at offset %zu of %s", j.i, js);
        for (int k = 0; k < nsec; k++)
            FUZZ_CHECK(strcmp(sections[k], sec) != 0,
                       "section \"%s\" appears twice in the JSON object (a JSON reader keeps only "
                       "one of them): %s",
                       sec, js);
        FUZZ_CHECK(nsec < 64, "too many sections");
        snprintf(sections[nsec++], sizeof sections[0], "%s", sec);
        char keys[128][64];
        int nkey = 0;
        do {
            char key[64], val[600];
            FUZZ_CHECK(jstring(&j, key, sizeof key) == 0 && jchar(&j, ':'),
                       "bad key at offset %zu of %s", j.i, js);
            for (int k = 0; k < nkey; k++)
                FUZZ_CHECK(strcmp(keys[k], key) != 0, "key %s.%s twice in the JSON", sec, key);
            FUZZ_CHECK(nkey < 128, "too many keys");
            snprintf(keys[nkey++], sizeof keys[0], "%s", key);
            int is_str = j.i < j.n && js[j.i] == '"';
            if (is_str) {
                FUZZ_CHECK(jstring(&j, val, sizeof val) == 0, "bad string value of %s.%s", sec,
                           key);
            } else {
                size_t a = j.i;
                while (j.i < j.n && js[j.i] != ',' && js[j.i] != '}')
                    j.i++;
                FUZZ_CHECK(j.i - a > 0 && j.i - a < sizeof val, "bad value of %s.%s", sec, key);
                memcpy(val, js + a, j.i - a);
                val[j.i - a] = '\0';
            }
            if (!is_str && strcmp(val, "null") == 0)
                continue; /* unset: the default of c2 is unset too, the JSON compare checks it */
            if (is_str && val[0] == '\0')
                continue; /* the only empty text is a default (values are never empty) */
            char msg[256] = "";
            int rc = rw_config_set(&c2, sec, key, val, msg, sizeof msg);
            FUZZ_CHECK(rc == RW_OK, "%s.%s = '%s' from the JSON is refused: %s", sec, key, val,
                       msg);
        } while (jchar(&j, ','));
        FUZZ_CHECK(jchar(&j, '}'), "section %s not closed at offset %zu", sec, j.i);
    } while (jchar(&j, ','));
    FUZZ_CHECK(jchar(&j, '}') && j.i == j.n, "JSON has trailing text at %zu: %s", j.i, js);

    char *js2 = malloc(need + 1);
    FUZZ_CHECK(js2 != NULL, "out of memory");
    size_t n2 = rw_config_json(&c2, js2, need + 1);
    FUZZ_CHECK(n2 == need && memcmp(js, js2, need) == 0, "JSON does not round-trip:\n  %s\n  %s",
               js, js2);
    free(js2);
    free(js);
}

static void check_accepted(const rw_config *c)
{
    char msg[512] = "";
    FUZZ_CHECK(rw_config_validate(c, msg, sizeof msg) == RW_OK,
               "an accepted configuration fails validation: %s", msg);
    check_json(c);
    rw_intrinsics in;
    rw_pose pose;
    int w = c->cam_width > 0 ? c->cam_width : 640;
    int h = c->cam_height > 0 ? c->cam_height : 480;
    if (rw_config_camera(c, w, h, &in, &pose, msg, sizeof msg) == RW_OK) {
        FUZZ_CHECK(in.width == w && in.height == h, "camera size %dx%d for %dx%d", in.width,
                   in.height, w, h);
        FUZZ_CHECK(isfinite(in.fx) && isfinite(in.fy) && in.fx > 0 && in.fy > 0,
                   "focal lengths %g %g", in.fx, in.fy);
        FUZZ_CHECK(isfinite(in.cx) && isfinite(in.cy), "principal point %g %g", in.cx, in.cy);
        FUZZ_CHECK(isfinite(pose.lat_deg) && fabs(pose.lat_deg) <= 90 && isfinite(pose.lon_deg) &&
                       isfinite(pose.height_m) && pose.height_m > 0 && isfinite(pose.yaw_deg) &&
                       isfinite(pose.pitch_deg) && isfinite(pose.roll_deg),
                   "pose out of range");
    } else {
        fuzz_check_message(msg, sizeof msg, NULL);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* split off the command line */
    size_t ini_len = size;
    const uint8_t *args = NULL;
    size_t args_len = 0;
    for (size_t i = 0; i + 3 <= size; i++) {
        if ((i == 0 || data[i - 1] == '\n') && data[i] == '%' && data[i + 1] == '%' &&
            (i + 2 == size || data[i + 2] == '\n')) {
            ini_len = i;
            args = data + i + 2 + (i + 2 < size);
            args_len = size - (size_t)(args - data);
            break;
        }
    }

    rw_config a, b;
    char err_a[512], err_b[512];
    memset(err_a, 0x55, sizeof err_a);
    rw_config_defaults(&a);
    int rc_a = rw_config_parse(&a, (const char *)data, ini_len, NAME, err_a, sizeof err_a);
    FUZZ_CHECK(rc_a == RW_OK || rc_a == RW_ESYNTAX || rc_a == RW_EKEY || rc_a == RW_ERANGE,
               "rw_config_parse returned %d", rc_a);
    if (rc_a == RW_OK)
        check_accepted(&a);
    else
        fuzz_check_message(err_a, sizeof err_a, NAME ":");

    /* the same text as a file, through the loader the programs use */
    const char *path = fuzz_memfile(data, ini_len);
    memset(err_b, 0x55, sizeof err_b);
    int rc_b = rw_config_load(&b, path, 0, NULL, err_b, sizeof err_b);
    FUZZ_CHECK(rc_b == rc_a, "rw_config_load gives %d, rw_config_parse %d", rc_b, rc_a);
    if (rc_b == RW_OK)
        FUZZ_CHECK(memcmp(&a, &b, sizeof a) == 0, "file and memory give different configurations");
    else
        fuzz_check_message(err_b, sizeof err_b, path);

    if (!args)
        return 0;
    /* the command line: one argument per line */
    char *copy = malloc(args_len + 1);
    FUZZ_CHECK(copy != NULL, "out of memory");
    memcpy(copy, args, args_len);
    copy[args_len] = '\0';
    char *argv[MAX_ARGS];
    int argc = 0;
    for (char *p = copy; argc < MAX_ARGS;) {
        argv[argc++] = p;
        char *nl = memchr(p, '\n', args_len - (size_t)(p - copy));
        if (!nl)
            break;
        *nl = '\0';
        p = nl + 1;
    }
    rw_config c;
    char err_c[512];
    memset(err_c, 0x55, sizeof err_c);
    int rc_c = rw_config_load(&c, rc_a == RW_OK ? path : NULL, argc, argv, err_c, sizeof err_c);
    if (rc_c == RW_OK)
        check_accepted(&c);
    else
        fuzz_check_message(err_c, sizeof err_c, NULL);
    free(copy);
    return 0;
}
