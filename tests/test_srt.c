/* test_srt.c - the DJI flight-log reader (platform/rw_srt.c) on the real
 * sidecars in tests/data/dji-srt (or $RW_DATA/dji-srt) and on hand-made
 * texts.
 *
 * Every sample must parse, and its first and last block (and one quirky
 * block in the middle) must give the numbers read off the file by eye,
 * written here as literals. The broken samples and hand-made broken texts
 * (cut blocks, bad numbers, out-of-range positions, empty, white space,
 * binary garbage, ...) must be refused with "NAME:LINE: ..." naming the right
 * line. rw_srt_pose_at must pick the block by time at 30 fps and apply
 * takeoff_height_m, water_level_m and the defaults as documented. */
#include <ctype.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include "rw_camera.h"
#include "rw_error.h"
#include "test_assert.h"
#include "rw_srt.h"
#include "test_data.h"

/* ---- helpers ------------------------------------------------------------ */

static const char *sample_path(const char *name)
{
    static char buf[4][1024];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/dji-srt/%s", rw_test_data(), name);
    return buf[k];
}

static void load_sample(const char *name, rw_srt *s)
{
    char err[512];
    int rc = rw_srt_load(sample_path(name), s, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("%s: rc %d: %s", name, rc, err);
}


#define EPS 1e-9

/* err must be "<prefix>:<line>: ..." with that line; returns nothing. */
static void assert_file_line(const char *err, const char *prefix, int line)
{
    size_t n = strlen(prefix);
    if (strncmp(err, prefix, n) != 0 || err[n] != ':')
        fail_msg("message '%s' does not start with '%s:'", err, prefix);
    const char *p = err + n + 1;
    if (!isdigit((unsigned char)*p))
        fail_msg("message '%s' has no line number after the name", err);
    int got = atoi(p);
    while (isdigit((unsigned char)*p))
        p++;
    if (p[0] != ':' || p[1] != ' ')
        fail_msg("message '%s' is not NAME:LINE: text", err);
    if (got != line)
        fail_msg("message '%s' names line %d, want %d", err, got, line);
}

static void assert_contains(const char *s, const char *want)
{
    if (!strstr(s, want))
        fail_msg("message '%s' lacks '%s'", s, want);
}

/* Parse a hand-made text that must be refused with code, at line, with a
 * message containing want; the output must be left empty. */
static void refused(const char *text, size_t len, int code, int line, const char *want)
{
    rw_srt s;
    char err[512];
    memset(&s, 0x5A, sizeof s);
    int rc = rw_srt_parse(text, len, "hand.srt", &s, err, sizeof err);
    if (rc != code)
        fail_msg("rc %d, want %d (message '%s') for text '%.60s'", rc, code, err, text ? text : "");
    assert_file_line(err, "hand.srt", line);
    assert_contains(err, want);
    assert_null(s.v);
    assert_int_equal(s.n, 0);
}

static void parse_ok(const char *text, rw_srt *s)
{
    char err[512];
    int rc = rw_srt_parse(text, strlen(text), "hand.srt", s, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("rc %d: %s", rc, err);
}

/* ---- the real samples ---------------------------------------------------- */

/* Air 2S: bracket style with spaces before colons, <font>, "[altitude: Z]"
 * (datum not stated), SrtCnt (not a frame number), one block per frame. */
static void test_air2s(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("air2s.srt", &s);
    assert_int_equal(s.n, 17);
    assert_true(s.timed);
    assert_false(s.has_frames);
    const rw_srt_sample *a = &s.v[0], *z = &s.v[16];
    assert_int_equal(a->index, 1);
    assert_int_equal(a->line, 1);
    assert_near(a->t_start_s, 0.000, EPS);
    assert_near(a->t_end_s, 0.033, EPS);
    assert_int_equal(a->frame, -1);
    assert_true(a->has_pos);
    assert_near(a->lat_deg, 41.424724, EPS);
    assert_near(a->lon_deg, 2.234156, EPS);
    assert_true(a->has_alt);
    assert_near(a->alt_m, 117.0, EPS);
    assert_false(a->has_rel_alt);
    assert_false(a->has_abs_alt);
    assert_false(a->has_gimbal);
    assert_false(a->has_aircraft);
    assert_true(a->has_iso && a->has_fnum && a->has_focal_len);
    assert_near(a->iso, 100, EPS);
    assert_near(a->fnum, 2.8, EPS); /* "[fnum : 280]" */
    assert_near(a->focal_len, 240, EPS);
    assert_true(a->has_clock); /* 2022-08-07 13:40:40,774,808 */
    assert_near(a->clock_s, 1659879640.774808, 1e-6);
    assert_int_equal(z->index, 17);
    assert_int_equal(z->line, 97);
    assert_near(z->t_start_s, 0.533, EPS);
    assert_near(z->t_end_s, 0.567, EPS);
    assert_near(z->lat_deg, 41.424730, EPS);
    assert_near(z->lon_deg, 2.234102, EPS);
    assert_near(z->alt_m, 117.1, EPS);
    assert_near(z->clock_s - a->clock_s, 0.533831, 1e-6); /* 13:40:41,308,639 */
    rw_srt_free(&s);
    assert_null(s.v);
    rw_srt_free(&s); /* twice is fine */
}

/* Avata 360: bracket style without spaces before colons, FrameCnt, rel_alt
 * and abs_alt in one bracket, gb_yaw/gb_pitch/gb_roll, 24 fps. */
static void test_avata360(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("avata360_clip.SRT", &s);
    assert_int_equal(s.n, 5);
    assert_true(s.timed);
    assert_true(s.has_frames);
    assert_true(s.frames_increasing);
    for (int k = 0; k < 2; k++) {
        const rw_srt_sample *b = &s.v[k ? 4 : 0];
        assert_int_equal(b->index, k ? 5 : 1);
        assert_int_equal(b->frame, k ? 5 : 1);
        assert_near(b->t_start_s, k ? 0.166 : 0.000, EPS);
        assert_near(b->t_end_s, k ? 0.207 : 0.041, EPS);
        assert_near(b->lat_deg, 53.365080, EPS);
        assert_near(b->lon_deg, 6.460739, EPS);
        assert_true(b->has_rel_alt && b->has_abs_alt);
        assert_near(b->rel_alt_m, 5.400, EPS);
        assert_near(b->abs_alt_m, -124.744, EPS);
        assert_false(b->has_alt);
        assert_true(b->has_gimbal);
        assert_near(b->gimbal_yaw_deg, -162.8, EPS);
        assert_near(b->gimbal_pitch_deg, 0.0, EPS);
        assert_near(b->gimbal_roll_deg, 0.0, EPS);
        assert_false(b->has_aircraft);
        assert_near(b->iso, 200, EPS);
        assert_near(b->fnum, 1.9, EPS);
        assert_near(b->focal_len, 28.0, EPS);
    }
    assert_near(s.v[0].clock_s, 1779887400.015, 1e-6); /* 2026-05-27 13:10:00.015 */
    assert_near(s.v[4].clock_s - s.v[0].clock_s, 0.166, 1e-6);
    rw_srt_free(&s);
}

/* "Mavic 2 style": no time lines at all, "longtitude", a date per block. */
static void test_mavic2_style_untimed(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("mavic_2_style.SRT", &s);
    assert_int_equal(s.n, 468);
    assert_false(s.timed);
    assert_false(s.has_frames);
    const rw_srt_sample *a = &s.v[0], *z = &s.v[467];
    assert_int_equal(a->index, 1);
    assert_false(a->has_time);
    assert_true(isnan(a->t_start_s) && isnan(a->t_end_s));
    assert_near(a->lat_deg, -20.2533, EPS);
    assert_near(a->lon_deg, 149.0251, EPS);
    assert_false(a->has_rel_alt || a->has_abs_alt || a->has_alt || a->has_gimbal);
    assert_near(a->clock_s, 1501942311.393525, 1e-6); /* 2017.08.05 14:11:51,393,525(,393,525) */
    assert_near(a->fnum, 2.2, EPS);                   /* "[fnum : 220]" */
    assert_int_equal(z->index, 468);
    assert_int_equal(z->line, 1869);
    assert_near(z->lat_deg, -20.2532, EPS);
    assert_near(z->lon_deg, 149.0251, EPS);
    assert_near(z->clock_s, 1501942779.393525, 1e-6); /* 14:19:39,393,525 */
    /* no time lines and no frame numbers: no frame can be placed */
    size_t i;
    assert_int_equal(rw_srt_find(&s, 0, 30.0, &i), RW_EUNSUP);
    rw_srt_free(&s);
}

/* Mavic Pro: legacy HOME(lon,lat) / GPS(lon,lat,sats) BAROMETER:h, 1 Hz,
 * first block at 1 s. Same flight as mavic_2_style (same place and clock). */
static void test_mavic_pro_legacy(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("mavic_pro.SRT", &s);
    assert_int_equal(s.n, 468);
    assert_true(s.timed);
    const rw_srt_sample *a = &s.v[0], *z = &s.v[467];
    assert_int_equal(a->index, 1);
    assert_near(a->t_start_s, 1.0, EPS);
    assert_near(a->t_end_s, 2.0, EPS);
    /* GPS(149.0251,-20.2533,16): 149 can only be a longitude */
    assert_near(a->lat_deg, -20.2533, EPS);
    assert_near(a->lon_deg, 149.0251, EPS);
    assert_true(a->has_rel_alt); /* BAROMETER:1.9, zeroed at take-off */
    assert_near(a->rel_alt_m, 1.9, EPS);
    assert_false(a->has_abs_alt || a->has_alt || a->has_gimbal || a->has_aircraft);
    assert_true(a->has_home);
    assert_near(a->home_lat_deg, -20.2532, EPS);
    assert_near(a->home_lon_deg, 149.0251, EPS);
    assert_near(a->iso, 100, EPS);
    assert_near(a->fnum, 2.2, EPS); /* "EV: Fnum:2.2": the empty EV does not eat it */
    assert_near(a->clock_s, 1501942311.0, 1e-6);
    assert_int_equal(z->index, 468);
    assert_near(z->t_start_s, 468.0, EPS); /* 00:07:48,000 */
    assert_near(z->t_end_s, 469.0, EPS);
    assert_near(z->lat_deg, -20.2532, EPS);
    assert_near(z->lon_deg, 149.0251, EPS);
    assert_near(z->rel_alt_m, 0.0, EPS);
    rw_srt_free(&s);
}

/* Mavic Mini: comma style, GPS (lon, lat, sats), H = height above home. */
static void test_mavic_mini_comma(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("mavic_mini.SRT", &s);
    assert_int_equal(s.n, 117);
    const rw_srt_sample *a = &s.v[0], *z = &s.v[116];
    assert_int_equal(a->index, 1);
    assert_near(a->t_start_s, 0.0, EPS);
    assert_near(a->t_end_s, 1.0, EPS);
    assert_near(a->lat_deg, 48.0771, EPS);
    assert_near(a->lon_deg, -121.7458, EPS);
    assert_true(a->has_rel_alt);
    assert_near(a->rel_alt_m, 200.70, EPS); /* "H 200.70m" (not "H.S n/a") */
    assert_false(a->has_abs_alt || a->has_alt || a->has_gimbal || a->has_home);
    assert_near(a->iso, 260, EPS);
    assert_near(a->fnum, 2.8, EPS); /* "F/2.8" */
    assert_int_equal(z->index, 117);
    assert_near(z->t_start_s, 116.0, EPS);
    assert_near(z->t_end_s, 117.0, EPS);
    assert_near(z->lat_deg, 48.0775, EPS);
    assert_near(z->lon_deg, -121.7476, EPS);
    assert_near(z->rel_alt_m, 200.80, EPS);
    rw_srt_free(&s);
}

/* Phantom 4 RTK: comma style with F.PRY / G.PRY (pitch, roll, yaw) in
 * degrees with a UTF-8 degree sign, HOME (lon, lat, alt m). */
static void test_p4_rtk(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("p4_rtk.SRT", &s);
    assert_int_equal(s.n, 55);
    const rw_srt_sample *a = &s.v[0], *z = &s.v[54];
    assert_int_equal(a->index, 1);
    assert_near(a->t_start_s, 0.0, EPS);
    assert_near(a->t_end_s, 1.0, EPS);
    assert_near(a->lat_deg, -34.237922, EPS);
    assert_near(a->lon_deg, -58.851745, EPS);
    assert_near(a->rel_alt_m, 85.80, EPS);
    assert_true(a->has_home);
    assert_near(a->home_lat_deg, -34.232707, EPS);
    assert_near(a->home_lon_deg, -58.847509, EPS);
    assert_true(a->has_aircraft); /* F.PRY (2.7°, -7.0°, 110.1°) */
    assert_near(a->aircraft_pitch_deg, 2.7, EPS);
    assert_near(a->aircraft_roll_deg, -7.0, EPS);
    assert_near(a->aircraft_yaw_deg, 110.1, EPS);
    assert_true(a->has_gimbal); /* G.PRY (-24.4°, 0.0°, 110.4°) */
    assert_near(a->gimbal_pitch_deg, -24.4, EPS);
    assert_near(a->gimbal_roll_deg, 0.0, EPS);
    assert_near(a->gimbal_yaw_deg, 110.4, EPS);
    assert_near(a->fnum, 5.6, EPS);
    assert_near(a->iso, 100, EPS);
    assert_int_equal(z->index, 55);
    assert_near(z->t_start_s, 54.0, EPS);
    assert_near(z->t_end_s, 55.0, EPS);
    assert_near(z->lat_deg, -34.232349, EPS);
    assert_near(z->lon_deg, -58.849196, EPS);
    assert_near(z->rel_alt_m, 85.80, EPS);
    assert_near(z->aircraft_pitch_deg, 8.4, EPS);
    assert_near(z->aircraft_roll_deg, -20.1, EPS);
    assert_near(z->aircraft_yaw_deg, 109.2, EPS);
    assert_near(z->gimbal_pitch_deg, -24.4, EPS);
    assert_near(z->gimbal_roll_deg, 0.0, EPS);
    assert_near(z->gimbal_yaw_deg, 111.9, EPS);
    rw_srt_free(&s);
}

/* Matrice 300: CRLF, GPS(lat,lon,0.0M) - latitude FIRST (the unit marks the
 * dialect) - BAROMETER:h M, and end times such as 00:00:60,000. */
static void test_matrice_300(void **state)
{
    (void)state;
    rw_srt s;
    load_sample("matrice_300.srt", &s);
    assert_int_equal(s.n, 381);
    const rw_srt_sample *a = &s.v[0], *m = &s.v[58], *q = &s.v[59], *z = &s.v[380];
    assert_int_equal(a->index, 1);
    assert_near(a->t_start_s, 0.0, EPS);
    assert_near(a->t_end_s, 1.0, EPS);
    assert_near(a->lat_deg, 36.6146, EPS);
    assert_near(a->lon_deg, -6.1120, EPS);
    assert_true(a->has_rel_alt);
    assert_near(a->rel_alt_m, 0.3, EPS); /* BAROMETER:0.3M on the ground */
    assert_false(a->has_abs_alt || a->has_alt || a->has_gimbal);
    assert_near(a->clock_s, 1655827577.0, 1e-6); /* 2022.06.21 16:06:17 */
    assert_int_equal(m->index, 59); /* line 294: GPS(36.6153,-6.1130,0.0M) BAROMETER:83.3M */
    assert_near(m->lat_deg, 36.6153, EPS);
    assert_near(m->lon_deg, -6.1130, EPS);
    assert_near(m->rel_alt_m, 83.3, EPS);
    assert_int_equal(q->index, 60); /* 00:00:59,000 --> 00:00:60,000 */
    assert_near(q->t_start_s, 59.0, EPS);
    assert_near(q->t_end_s, 60.0, EPS);
    assert_int_equal(z->index, 381);
    assert_int_equal(z->line, 1901);
    assert_near(z->t_start_s, 380.0, EPS);
    assert_near(z->t_end_s, 381.0, EPS);
    assert_near(z->lat_deg, 36.6146, EPS);
    assert_near(z->lon_deg, -6.1120, EPS);
    assert_near(z->rel_alt_m, 0.0, EPS);
    rw_srt_free(&s);
}

static int ends_with_srt(const char *n)
{
    size_t k = strlen(n);
    if (k < 4)
        return 0;
    const char *e = n + k - 4;
    return e[0] == '.' && tolower((unsigned char)e[1]) == 's' &&
           tolower((unsigned char)e[2]) == 'r' && tolower((unsigned char)e[3]) == 't';
}

/* Every sample in the directory: the good ones parse with a position in
 * every block, the broken_* ones are refused with PATH:LINE: text. */
static void test_every_sample(void **state)
{
    (void)state;
    const char *dir = sample_path("");
    DIR *d = opendir(dir);
    if (!d)
        fail_msg("cannot open %s (set RW_DATA)", dir);
    int good = 0, broken = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!ends_with_srt(e->d_name))
            continue;
        const char *path = sample_path(e->d_name);
        rw_srt s;
        char err[512];
        int rc = rw_srt_load(path, &s, err, sizeof err);
        if (strncmp(e->d_name, "broken_", 7) == 0) {
            if (rc == RW_OK)
                fail_msg("%s was accepted", path);
            assert_true(rc == RW_EFORMAT || rc == RW_ETRUNC);
            size_t n = strlen(path);
            if (strncmp(err, path, n) != 0 || err[n] != ':' || !isdigit((unsigned char)err[n + 1]))
                fail_msg("%s: message '%s' is not PATH:LINE: text", e->d_name, err);
            assert_null(s.v);
            broken++;
        } else {
            if (rc != RW_OK)
                fail_msg("%s: %s", e->d_name, err);
            assert_true(s.n > 0);
            assert_int_equal(s.n_fix, s.n);
            assert_int_equal(s.n_gaps, 0);
            assert_string_equal(s.notes, ""); /* nothing to say about the real samples */
            for (size_t i = 0; i < s.n; i++) {
                assert_true(s.v[i].has_pos);
                assert_true(s.v[i].lat_deg >= -90 && s.v[i].lat_deg <= 90);
                assert_true(s.v[i].lon_deg >= -180 && s.v[i].lon_deg <= 180);
                if (i > 0 && s.timed)
                    assert_true(s.v[i].t_start_s >= s.v[i - 1].t_start_s);
            }
            rw_srt_free(&s);
            good++;
        }
    }
    closedir(d);
    assert_int_equal(good, 7);
    assert_int_equal(broken, 3);
}

static void test_broken_samples(void **state)
{
    (void)state;
    struct {
        const char *name;
        int code, line;
        const char *want;
    } cases[] = {
        {"broken_empty.SRT", RW_EFORMAT, 1, "no SRT blocks (empty file)"},
        /* "1\n": a block number and nothing else */
        {"broken_empty2.SRT", RW_ETRUNC, 1,
         "file ends inside block 1 (line 1), before its GPS position"},
        /* 19 whole blocks, then block 20 (line 115) stops after its HOME line */
        {"broken_incomplete.SRT", RW_ETRUNC, 117,
         "file ends inside block 20 (line 115), before its GPS position"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        rw_srt s;
        char err[512];
        const char *path = sample_path(cases[k].name);
        int rc = rw_srt_load(path, &s, err, sizeof err);
        if (rc != cases[k].code)
            fail_msg("%s: rc %d, want %d: %s", cases[k].name, rc, cases[k].code, err);
        assert_file_line(err, path, cases[k].line);
        assert_contains(err, cases[k].want);
        assert_null(s.v);
    }
}

static void test_load_missing_file(void **state)
{
    (void)state;
    rw_srt s;
    char err[512];
    const char *path = sample_path("no_such_flight.SRT");
    int rc = rw_srt_load(path, &s, err, sizeof err);
    assert_true(rc <= -RW_ERRNO_BASE);
    assert_true(strncmp(err, path, strlen(path)) == 0);
    assert_contains(err, ": cannot read: ");
    assert_null(s.v);
}

/* ---- hand-made texts: accepted ------------------------------------------ */

/* UTF-8 BOM, CRLF, no spaces before colons, HTML around and inside, fields
 * in another order, several values in one bracket. */
static void test_bom_crlf_html(void **state)
{
    (void)state;
    static const char text[] =
        "\xEF\xBB\xBF"
        "1\r\n"
        "00:00:00,000 --> 00:00:00,033\r\n"
        "<font size=\"28\">FrameCnt:7, DiffTime:33ms</font>\r\n"
        "<b>[rel_alt:12.5 abs_alt:30.25]</b> [longitude:-80.0316] [latitude:26.7934]\r\n"
        "[gb_yaw:190.0 gb_pitch:-35.5 gb_roll:-0.5]</font>\r\n"
        "\r\n"
        "2\r\n"
        "00:00:00,033 --> 00:00:00,066\r\n"
        "<font size=\"28\">FrameCnt : 8</font>\r\n"
        "[latitude : 26.7935] [longitude : -80.0317] [rel_alt : 12.6 abs_alt : 30.35]\r\n"
        "[gb_yaw : -10 gb_pitch : -36 gb_roll : 0]\r\n";
    rw_srt s;
    parse_ok(text, &s);
    assert_int_equal(s.n, 2);
    assert_true(s.timed && s.has_frames && s.frames_increasing);
    const rw_srt_sample *a = &s.v[0], *b = &s.v[1];
    assert_int_equal(a->frame, 7);
    assert_near(a->lat_deg, 26.7934, EPS);
    assert_near(a->lon_deg, -80.0316, EPS);
    assert_near(a->rel_alt_m, 12.5, EPS);
    assert_near(a->abs_alt_m, 30.25, EPS);
    assert_near(a->gimbal_yaw_deg, 190.0, EPS);
    assert_near(a->gimbal_pitch_deg, -35.5, EPS);
    assert_near(a->gimbal_roll_deg, -0.5, EPS);
    assert_int_equal(b->index, 2);
    assert_int_equal(b->line, 7);
    assert_int_equal(b->frame, 8);
    assert_near(b->t_start_s, 0.033, EPS);
    assert_near(b->lat_deg, 26.7935, EPS);
    assert_near(b->abs_alt_m, 30.35, EPS);
    assert_near(b->gimbal_yaw_deg, -10.0, EPS);
    rw_srt_free(&s);
}

/* Old Mac CR line ends, a missing blank line between blocks, the older
 * "Hb:" barometer height and "IR:F2.8". */
static void test_cr_and_missing_blank(void **state)
{
    (void)state;
    static const char text[] =
        "1\r00:00:01,000 --> 00:00:02,000\rHOME(149.0251,-20.2532) 2017.8.5 14:11:51\r"
        "GPS(149.0251,-20.2533,16) Hb:1.9 Hs:1.9\rISO:100 TV:60 EV: 0 IR:F2.8\r"
        "2\r00:00:02,000 --> 00:00:03,000\rGPS(149.0252,-20.2534,16) Hb:2.4 Hs:2.0\r";
    rw_srt s;
    parse_ok(text, &s);
    assert_int_equal(s.n, 2);
    assert_near(s.v[0].lat_deg, -20.2533, EPS);
    assert_near(s.v[0].lon_deg, 149.0251, EPS);
    assert_near(s.v[0].rel_alt_m, 1.9, EPS);
    assert_near(s.v[0].clock_s, 1501942311.0, 1e-6); /* 2017.8.5: one-digit month and day */
    assert_int_equal(s.v[1].index, 2);
    assert_int_equal(s.v[1].line, 6);
    assert_near(s.v[1].t_start_s, 2.0, EPS);
    assert_near(s.v[1].lat_deg, -20.2534, EPS);
    assert_near(s.v[1].rel_alt_m, 2.4, EPS);
    rw_srt_free(&s);
}

/* The lat-first dialect: GPS(lat,lon,alt) (decimal third value), HOME in the
 * same order, BAROMETER(h). */
static void test_lat_first_dialect(void **state)
{
    (void)state;
    static const char text[] =
        "1\n00:00:00,000 --> 00:00:00,033\n"
        "GPS(39.906217,116.391305,69.800) BAROMETER(91.2) HOME(39.906206,116.391400)\n";
    rw_srt s;
    parse_ok(text, &s);
    assert_near(s.v[0].lat_deg, 39.906217, EPS);
    assert_near(s.v[0].lon_deg, 116.391305, EPS);
    assert_near(s.v[0].rel_alt_m, 91.2, EPS);
    assert_true(s.v[0].has_home);
    assert_near(s.v[0].home_lat_deg, 39.906206, EPS);
    assert_near(s.v[0].home_lon_deg, 116.391400, EPS);
    rw_srt_free(&s);
}

/* "No fix" (0, 0) blocks are kept without a position while others have one. */
static void test_no_fix_block(void **state)
{
    (void)state;
    static const char text[] =
        "1\n00:00:00,000 --> 00:00:01,000\n[latitude: 0.000000] [longitude: 0.000000] "
        "[altitude: 0.000000]\n\n"
        "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 41.5] [longitude: 2.25] "
        "[altitude: 20.0]\n";
    rw_srt s;
    parse_ok(text, &s);
    assert_int_equal(s.n, 2);
    assert_int_equal(s.n_fix, 1);
    assert_false(s.v[0].has_pos);
    assert_true(s.v[1].has_pos);
    rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5}, p;
    assert_int_equal(rw_srt_pose_at(&s, 0, 30.0, 0.0, NAN, &def, &p),
                     RW_OK); /* t = 0.017 s: block 1 */
    assert_true(isnan(p.lat_deg) &&
                isnan(p.lon_deg));      /* before the first fix: no position, not the config's */
    assert_near(p.height_m, 33.0, EPS); /* "[altitude]" is never a height */
    assert_int_equal(rw_srt_pose_at(&s, 30, 30.0, 0.0, NAN, &def, &p),
                     RW_OK); /* t = 1.017 s: block 2 */
    assert_near(p.lat_deg, 41.5, EPS);
    assert_near(p.lon_deg, 2.25, EPS);
    rw_srt_free(&s);
}

/* ---- hand-made texts: refused --------------------------------------------- */

#define B1                                                                                         \
    "1\n00:00:00,000 --> 00:00:00,033\n[latitude: 26.79] [longitude: -80.03] [rel_alt: 40.0 "      \
    "abs_alt: 45.0]\n\n"
#define T(s) s, sizeof(s) - 1

static void test_refused_truncated(void **state)
{
    (void)state;
    /* cut after block 2's time line (line 6) */
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n"), RW_ETRUNC, 6,
            "file ends inside block 2 (line 5), before its GPS position");
    /* cut in the middle of a bracket, no final newline */
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03] [rel_al"),
            RW_ETRUNC, 7, "file ends inside block 2, in the middle of a '[...]' field");
    /* cut after the position, before the altitudes block 1 had */
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03]\n"),
            RW_ETRUNC, 7,
            "file ends inside block 2 (line 5), before its altitude relative to take-off");
    /* cut inside GPS(...) */
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(149.0251,-20.25"), RW_ETRUNC, 3,
            "file ends inside block 1, in the middle of GPS(...)");
    /* the block number only */
    refused(T(B1 "2"), RW_ETRUNC, 5, "file ends inside block 2 (line 5), before its GPS position");
}

static void test_refused_values(void **state)
{
    (void)state;
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 4x.5] [longitude: 2.0]\n"), RW_EFORMAT,
            3, "block 1: latitude '4x.5' is not a number");
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 95.0] [longitude: 2.0] [rel_alt: 1 "
                 "abs_alt: 2]\n"),
            RW_ERANGE, 7, "block 2: latitude 95 is outside -90..90");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: -90.5] [longitude: 2.0]\n"), RW_ERANGE,
            3, "latitude -90.5 is outside -90..90");
    /* legacy order: GPS(lon, lat, sats) with lon 200 */
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(200.0,10.0,12) BAROMETER:1.0\n"), RW_ERANGE, 3,
            "longitude 200 is outside -180..180");
    /* lat-first dialect: GPS(91, 10, 0.0M) is a latitude of 91, never swapped */
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(91.0,10.0,0.0M)\n"), RW_ERANGE, 3,
            "latitude 91 is outside -90..90");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: nan] [longitude: 2.0]\n"), RW_EFORMAT,
            3, "latitude 'nan' is not a number");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1e5] [longitude: 2.0]\n"), RW_EFORMAT,
            3, "latitude '1e5' is not a number");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: ] [longitude: 2.0]\n"), RW_EFORMAT, 3,
            "latitude has no value");
    refused(
        T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0] [longitude: 2.0] [rel_alt: 12.0x]\n"),
        RW_EFORMAT, 3, "relative altitude '12.0x' is not a number");
    refused(
        T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0] [longitude: 2.0] [rel_alt: 200000]\n"),
        RW_ERANGE, 3, "relative altitude 200000 m is beyond");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0] [longitude: 2.0] [gb_yaw: 400 "
              "gb_pitch: 0 "
              "gb_roll: 0]\n"),
            RW_ERANGE, 3, "gb_yaw 400 deg is beyond +-360");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0] [longitude: 2.0]\n[gb_yaw: 10 "
              "gb_pitch: -20]\n"),
            RW_ETRUNC, 4, "gimbal angles incomplete");
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(149.0251)\n"), RW_EFORMAT, 3,
            "GPS(...) has 1 values");
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(149.0251,abc,16)\n"), RW_EFORMAT, 3,
            "GPS(...) value 'abc' is not a number");
    refused(T("1\n00:00:00,000 --> 00:00:01,000\nF/5.6, GPS (-58.85, -34.23, 15), F.PRY (2.7°, "
              "-7.0°)\n"),
            RW_EFORMAT, 3, "F.PRY(...) has 2 values");
    refused(
        T("1\n00:00:00,000 --> 00:00:00,033\n[FrameCnt: 1.5] [latitude: 1.0] [longitude: 2.0]\n"),
        RW_EFORMAT, 3, "FrameCnt '1.5' is not a number");
    refused(
        T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0]\n\n2\n00:00:00,033 --> 00:00:00,066\n"
          "[latitude: 1.0] [longitude: 2.0]\n"),
        RW_EFORMAT, 3, "block 1 has a latitude but no longitude");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0]\n"), RW_ETRUNC, 3,
            "file ends inside block 1 (line 1), before its longitude");
    refused(T("1\n00:00:00,000 --> 00:00:00,033\n[latitude: 1.0] [longitude: 2.0\n\n"), RW_EFORMAT,
            3, "block 1: '[' is not closed on its line");
}

static void test_refused_structure(void **state)
{
    (void)state;
    refused(T(""), RW_EFORMAT, 1, "no SRT blocks (empty file)");
    refused(T("\xEF\xBB\xBF"), RW_EFORMAT, 1, "no SRT blocks (empty file)");
    refused(T(" \n\t\n\n   \r\n"), RW_EFORMAT, 4, "no SRT blocks (only white space)");
    refused(T("hello drone\n"), RW_EFORMAT, 1, "expected a block number, found 'hello drone'");
    refused(T(B1 "[latitude: 1.0] [longitude: 2.0]\n"), RW_EFORMAT, 5, "expected a block number");
    /* a block in the middle without a position */
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[rel_alt: 40.0 abs_alt: 45.0]\n\n"
                 "3\n00:00:00,066 --> 00:00:00,100\n[latitude: 26.79] [longitude: -80.03] "
                 "[rel_alt: 4 abs_alt: 5]\n"),
            RW_EFORMAT, 5, "block 2 (lines 5-7) has no GPS position");
    /* a block in the middle without the altitudes the others have */
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03]\n\n"
                 "3\n00:00:00,066 --> 00:00:00,100\n[latitude: 26.79] [longitude: -80.03] "
                 "[rel_alt: 4 abs_alt: 5]\n"),
            RW_EFORMAT, 5,
            "block 2 has no altitude relative to take-off (the blocks before it have)");
    refused(T(B1 "2\n00:00:00,033 -> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03] [rel_alt: "
                 "1 abs_alt: 2]\n"),
            RW_EFORMAT, 5,
            "block 2 has no time line"); /* "->" is not a time line: the block lacks one */
    refused(T(B1 "2\n00:00:0x,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03]\n"),
            RW_EFORMAT, 6, "block 2: bad time line");
    refused(T("1\n00:00:02,000 --> 00:00:01,000\n[latitude: 1.0] [longitude: 2.0]\n"), RW_EFORMAT,
            2, "block 1 ends (1.000 s) before it starts (2.000 s)");
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03] "
                 "[rel_alt: 1 abs_alt: 2]\n"
                 "\n3\n00:00:00,010 --> 00:00:00,020\n[latitude: 26.79] [longitude: -80.03] "
                 "[rel_alt: 1 abs_alt: 2]\n"),
            RW_EFORMAT, 10, "block 3 starts at 0.010 s, before block 2 (0.033 s)");
    refused(T("1\n[latitude: 1.0] [longitude: 2.0]\n\n2\n00:00:01,000 --> 00:00:02,000\n[latitude: "
              "1.0] "
              "[longitude: 2.0]\n"),
            RW_EFORMAT, 5, "block 2 has a time line but block 1 has none");
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79] [longitude: -80.03] "
                 "[rel_alt: 1 abs_alt: 2]\n"
                 "00:00:00,050 --> 00:00:00,060\n"),
            RW_EFORMAT, 8, "block 2: time line in the middle of the block");
    refused(T("1\n00:00:00,000 --> 00:00:01,000\n[latitude: 0.0] [longitude: "
              "0.0]\n\n2\n00:00:01,000 --> "
              "00:00:02,000\n[latitude: 0.0] [longitude: 0.0]\n"),
            RW_EUNSUP, 1, "no block has a GPS fix (every position is 0, 0 or N/A)");
}

/* Binary garbage: a deterministic byte soup, and a real text with one NUL. */
static void test_refused_binary(void **state)
{
    (void)state;
    unsigned char junk[4096];
    uint32_t x = 12345u;
    for (size_t i = 0; i < sizeof junk; i++) {
        x = x * 1664525u + 1013904223u;
        junk[i] = (unsigned char)(x >> 24);
    }
    rw_srt s;
    char err[512];
    assert_int_equal(rw_srt_parse((const char *)junk, sizeof junk, "junk.bin", &s, err, sizeof err),
                     RW_EFORMAT);
    assert_true(strncmp(err, "junk.bin:", 9) == 0 && isdigit((unsigned char)err[9]));
    assert_null(s.v);
    static const char nul[] =
        B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79]\0[longitude: -80.03]\n";
    refused(nul, sizeof nul - 1, RW_EFORMAT, 7, "not a text file (byte 0x00 in column 18)");
    /* a PNG header: its first line is not a block number (bytes shown as '?') */
    refused(T("\x89PNG\r\n\x1a\n\0\0\0\rIHDR"), RW_EFORMAT, 1,
            "expected a block number, found '?PNG'");
    refused(T("1\n\x1a\n"), RW_EFORMAT, 2, "not a text file (byte 0x1A in column 1)");
}

/* ---- poses ------------------------------------------------------------------ */

/* Four blocks at 30 fps (DJI's millisecond boundaries), distinct values. */
static const char text30[] =
    "1\n00:00:00,000 --> 00:00:00,033\n<font size=\"28\">FrameCnt: 1, DiffTime: 33ms\n"
    "[latitude: 26.793400] [longitude: -80.031600] [rel_alt: 40.000 abs_alt: 12.500] "
    "[gb_yaw: -90.0 gb_pitch: -45.0 gb_roll: 1.5]</font>\n\n"
    "2\n00:00:00,033 --> 00:00:00,066\n<font size=\"28\">FrameCnt: 2, DiffTime: 33ms\n"
    "[latitude: 26.793401] [longitude: -80.031601] [rel_alt: 41.000 abs_alt: 13.500] "
    "[gb_yaw: -180.0 gb_pitch: -46.0 gb_roll: 0.0]</font>\n\n"
    "3\n00:00:00,066 --> 00:00:00,100\n<font size=\"28\">FrameCnt: 3, DiffTime: 34ms\n"
    "[latitude: 26.793402] [longitude: -80.031602] [rel_alt: 42.000 abs_alt: 14.500] "
    "[gb_yaw: 0.0 gb_pitch: -47.0 gb_roll: -1.0]</font>\n\n"
    "4\n00:00:00,100 --> 00:00:00,133\n<font size=\"28\">FrameCnt: 4, DiffTime: 33ms\n"
    "[latitude: 26.793403] [longitude: -80.031603] [rel_alt: 43.000 abs_alt: 15.500] "
    "[gb_yaw: 359.9 gb_pitch: -90.0 gb_roll: 0.0]</font>\n";

static void test_pose_30fps(void **state)
{
    (void)state;
    rw_srt s;
    parse_ok(text30, &s);
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p;
    /* frame k at 30 fps -> block k + 1; height = rel_alt + take-off height */
    const double lat[4] = {26.793400, 26.793401, 26.793402, 26.793403};
    const double yaw[4] = {270.0, 180.0, 0.0, 359.9}, pitch[4] = {-45.0, -46.0, -47.0, -90.0};
    const double roll[4] = {1.5, 0.0, -1.0, 0.0};
    for (long k = 0; k < 4; k++) {
        size_t i;
        assert_int_equal(rw_srt_find(&s, k, 30.0, &i), RW_OK);
        assert_int_equal(i, k);
        assert_int_equal(rw_srt_pose_at(&s, k, 30.0, 2.5, -1.0, &def, &p), RW_OK);
        assert_near(p.lat_deg, lat[k], EPS);
        assert_near(p.lon_deg, -80.031600 - 1e-6 * (double)k, EPS);
        assert_near(p.height_m, 40.0 + (double)k + 2.5, EPS);
        assert_near(p.yaw_deg, yaw[k], 1e-9);
        assert_true(p.yaw_deg >= 0.0 && p.yaw_deg < 360.0);
        assert_near(p.pitch_deg, pitch[k], EPS);
        assert_near(p.roll_deg, roll[k], EPS);
    }
    assert_false(signbit(p.yaw_deg) && p.yaw_deg == 0.0);
    /* no take-off height: abs_alt - water level (abs 13.5 - (-1.0) = 14.5) */
    assert_int_equal(rw_srt_pose_at(&s, 1, 30.0, NAN, -1.0, &def, &p), RW_OK);
    assert_near(p.height_m, 14.5, EPS);
    /* neither: the configured height */
    assert_int_equal(rw_srt_pose_at(&s, 1, 30.0, NAN, NAN, &def, &p), RW_OK);
    assert_near(p.height_m, 33.0, EPS);
    /* at 15 fps frame 1 (t = 0.1 s) is block 4 */
    assert_int_equal(rw_srt_pose_at(&s, 1, 15.0, 0.0, NAN, &def, &p), RW_OK);
    assert_near(p.lat_deg, 26.793403, EPS);
    /* frame 4 (t = 0.15 s) is after the log's end (0.133 s) */
    assert_int_equal(rw_srt_pose_at(&s, 4, 30.0, 0.0, NAN, &def, &p), RW_ERANGE);
    assert_int_equal(rw_srt_pose_at(&s, -1, 30.0, 0.0, NAN, &def, &p), RW_EINVAL);
    assert_int_equal(rw_srt_pose_at(&s, 0, 0.0, 0.0, NAN, &def, &p), RW_EINVAL);
    assert_int_equal(rw_srt_pose_at(&s, 0, NAN, 0.0, NAN, &def, &p), RW_EINVAL);
    assert_int_equal(rw_srt_pose_at(&s, 0, 30.0, 0.0, NAN, NULL, &p), RW_EINVAL);
    rw_srt_free(&s);
}

/* Real logs: 1 Hz legacy (starts at 1 s), Avata at its 24 fps, Air 2S
 * without gimbal angles or a usable altitude, P4 RTK gimbal. */
static void test_pose_real_logs(void **state)
{
    (void)state;
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p;
    rw_srt s;

    load_sample("mavic_pro.SRT", &s);
    size_t i;
    assert_int_equal(rw_srt_find(&s, 0, 30.0, &i), RW_OK); /* before the first block: the first */
    assert_int_equal(i, 0);
    assert_int_equal(rw_srt_find(&s, 59, 30.0, &i), RW_OK); /* 1.983 s: block 1 [1, 2) */
    assert_int_equal(i, 0);
    assert_int_equal(rw_srt_find(&s, 60, 30.0, &i), RW_OK); /* 2.017 s: block 2 */
    assert_int_equal(i, 1);
    assert_int_equal(rw_srt_find(&s, 14040, 30.0, &i), RW_OK); /* 468.017 s: block 468 */
    assert_int_equal(i, 467);
    assert_int_equal(rw_srt_find(&s, 14070, 30.0, &i), RW_ERANGE); /* 469.017 s */
    assert_int_equal(rw_srt_pose_at(&s, 0, 30.0, 3.0, NAN, &def, &p), RW_OK);
    assert_near(p.lat_deg, -20.2533, EPS);
    assert_near(p.lon_deg, 149.0251, EPS);
    assert_near(p.height_m, 1.9 + 3.0, EPS);
    assert_near(p.yaw_deg, 10.0, EPS); /* no gimbal angles in this format: the configured ones */
    assert_near(p.pitch_deg, -30.0, EPS);
    assert_near(p.roll_deg, 0.5, EPS);
    rw_srt_free(&s);

    load_sample("avata360_clip.SRT", &s);
    assert_int_equal(rw_srt_find(&s, 2, 24.0, &i), RW_OK); /* 0.104 s: block 3 [0.082, 0.124) */
    assert_int_equal(i, 2);
    assert_int_equal(rw_srt_pose_at(&s, 4, 24.0, 1.5, NAN, &def, &p), RW_OK);
    assert_near(p.height_m, 5.4 + 1.5, EPS);
    assert_near(p.yaw_deg, 197.2, 1e-9); /* gb_yaw -162.8 */
    assert_near(p.pitch_deg, 0.0, EPS);
    assert_near(p.roll_deg, 0.0, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 5, 24.0, 1.5, NAN, &def, &p),
                     RW_ERANGE); /* 0.229 s > 0.207 */
    rw_srt_free(&s);

    load_sample("air2s.srt", &s);
    assert_int_equal(rw_srt_pose_at(&s, 16, 30.0, 0.0, 0.0, &def, &p),
                     RW_OK); /* 0.55 s: block 17 */
    assert_near(p.lat_deg, 41.424730, EPS);
    assert_near(p.lon_deg, 2.234102, EPS);
    assert_near(p.height_m, 33.0, EPS); /* "[altitude: 117.1]" has no stated datum */
    assert_near(p.yaw_deg, 10.0, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 17, 30.0, 0.0, 0.0, &def, &p), RW_ERANGE);
    rw_srt_free(&s);

    load_sample("p4_rtk.SRT", &s);
    assert_int_equal(rw_srt_pose_at(&s, 30 * 54 + 10, 30.0, 4.0, NAN, &def, &p),
                     RW_OK); /* block 55 */
    assert_near(p.lat_deg, -34.232349, EPS);
    assert_near(p.height_m, 85.80 + 4.0, EPS);
    assert_near(p.yaw_deg, 111.9, EPS);
    assert_near(p.pitch_deg, -24.4, EPS); /* gimbal, not the aircraft's 8.4 */
    assert_near(p.roll_deg, 0.0, EPS);
    rw_srt_free(&s);
}

/* Without time lines the frame number places the frame. */
static void test_pose_by_frame_number(void **state)
{
    (void)state;
    static const char text[] = "1\n[FrameCnt: 1] [latitude: 10.0] [longitude: 20.0]\n\n"
                               "2\n[FrameCnt: 2] [latitude: 10.5] [longitude: 20.5]\n\n"
                               "3\n[FrameCnt: 4] [latitude: 11.0] [longitude: 21.0]\n";
    rw_srt s;
    parse_ok(text, &s);
    assert_false(s.timed);
    assert_true(s.has_frames && s.frames_increasing);
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p;
    assert_int_equal(rw_srt_pose_at(&s, 1, 0.0, 0.0, NAN, &def, &p), RW_OK); /* FrameCnt 2 */
    assert_near(p.lat_deg, 10.5, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 3, 0.0, 0.0, NAN, &def, &p), RW_OK); /* FrameCnt 4 */
    assert_near(p.lat_deg, 11.0, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 2, 0.0, 0.0, NAN, &def, &p), RW_ERANGE); /* no FrameCnt 3 */
    rw_srt_free(&s);
}

/* No fixed limit: 100000 blocks (a 55-minute 30 fps flight). */
static void test_many_blocks(void **state)
{
    (void)state;
    const int n = 100000;
    size_t cap = (size_t)n * 120 + 1;
    char *t = malloc(cap);
    assert_non_null(t);
    size_t len = 0;
    for (int k = 0; k < n; k++) {
        long ms0 = (long)k * 1000 / 30, ms1 = (long)(k + 1) * 1000 / 30;
        len += (size_t)snprintf(
            t + len, cap - len,
            "%d\n%02ld:%02ld:%02ld,%03ld --> %02ld:%02ld:%02ld,%03ld\n[latitude: %.6f] "
            "[longitude: 2.5] [rel_alt: %.1f abs_alt: 1.0]\n\n",
            k + 1, ms0 / 3600000, ms0 / 60000 % 60, ms0 / 1000 % 60, ms0 % 1000, ms1 / 3600000,
            ms1 / 60000 % 60, ms1 / 1000 % 60, ms1 % 1000, 40.0 + 1e-6 * (k % 1000),
            (double)(k % 100));
    }
    rw_srt s;
    char err[256];
    assert_int_equal(rw_srt_parse(t, len, "big.srt", &s, err, sizeof err), RW_OK);
    assert_int_equal(s.n, (size_t)n);
    size_t i;
    assert_int_equal(rw_srt_find(&s, n - 1, 30.0, &i), RW_OK);
    assert_int_equal(i, (size_t)n - 1);
    assert_int_equal(rw_srt_find(&s, 54321, 30.0, &i), RW_OK);
    assert_int_equal(i, 54321);
    assert_near(s.v[54321].rel_alt_m, 21.0, EPS);
    free(t);
    rw_srt_free(&s);
}

/* ---- real-world variants (tests/data/dji-srt/variants) --------------------- */

static const char *variant_path(const char *name)
{
    static char buf[2][1024];
    static int k;
    k = (k + 1) % 2;
    snprintf(buf[k], sizeof buf[k], "%s/dji-srt/variants/%s", rw_test_data(), name);
    return buf[k];
}

static void load_variant(const char *name, rw_srt *s)
{
    char err[512];
    int rc = rw_srt_load(variant_path(name), s, err, sizeof err);
    if (rc != RW_OK)
        fail_msg("%s: rc %d: %s", name, rc, err);
}

/* Every line of the notes is "NAME: ...\n"; returns the number of lines. */
static int check_notes(const rw_srt *s, const char *name)
{
    int lines = 0;
    size_t n = strlen(name);
    for (const char *p = s->notes; *p; lines++) {
        if (strncmp(p, name, n) != 0 || p[n] != ':' || p[n + 1] != ' ')
            fail_msg("note '%s' does not start with '%s: '", p, name);
        const char *e = strchr(p, '\n');
        if (!e)
            fail_msg("note '%s' does not end with a newline", p);
        p = e + 1;
    }
    return lines;
}

static void assert_position(const rw_srt *s, long frame, double fps, int kind, double lat,
                            double lon)
{
    double la = -1, lo = -1;
    int k = -1;
    int rc = rw_srt_position_at(s, frame, fps, &la, &lo, &k);
    if (rc != RW_OK)
        fail_msg("frame %ld at %g fps: rc %d", frame, fps, rc);
    if (k != kind)
        fail_msg("frame %ld at %g fps: kind %d, want %d (%.9f, %.9f)", frame, fps, k, kind, la, lo);
    if (kind == RW_SRT_NOPOS) {
        if (!isnan(la) || !isnan(lo))
            fail_msg("frame %ld: no position but (%.9f, %.9f)", frame, la, lo);
        return;
    }
    assert_near(la, lat, EPS);
    assert_near(lo, lon, EPS);
}

/* mavic_pro.SRT blocks 121-160 (renumbered 1-40, block k at k s) with
 * GPS(N/A,N/A,3) in block 10 (a 1 s gap) and blocks 20-24 (a 5 s gap). */
static void test_variant_gps_gaps(void **state)
{
    (void)state;
    rw_srt s;
    load_variant("mavic_pro_gps_gaps.SRT", &s);
    assert_int_equal(s.n, 40);
    assert_int_equal(s.n_fix, 34);
    assert_int_equal(s.n_gaps, 2);
    assert_true(s.timed);
    const rw_srt_sample *g = &s.v[9];
    assert_int_equal(g->index, 10);
    assert_int_equal(g->line, 55);
    assert_false(g->has_pos); /* GPS(N/A,N/A,3) */
    assert_near(g->lat_deg, 0.0, 0);
    assert_near(g->lon_deg, 0.0, 0);
    assert_true(g->has_rel_alt); /* the rest of the block is read as usual */
    assert_near(g->rel_alt_m, 118.6, EPS);
    assert_true(g->has_home);
    assert_near(g->home_lat_deg, -20.2532, EPS);
    assert_int_equal(g->fix_before, 8);
    assert_int_equal(g->fix_after, 10);
    assert_int_equal(s.v[8].fix_before, 8);
    assert_int_equal(s.v[8].fix_after, 8);
    for (int i = 19; i <= 23; i++) {
        assert_false(s.v[i].has_pos);
        assert_int_equal(s.v[i].fix_before, 18);
        assert_int_equal(s.v[i].fix_after, 24);
    }
    assert_int_equal(check_notes(&s, variant_path("mavic_pro_gps_gaps.SRT")), 1);
    assert_contains(
        s.notes,
        "no GPS fix in 6 of 40 blocks, 2 gaps: block 10 (1.0 s, interpolated), blocks 20-24 "
        "(5.0 s, no position); gaps up to 1 s are interpolated");

    /* The 1 s gap: block 9 (149.0237, -20.2529) ends at 10 s, block 11
     * (149.0236, -20.2531) starts at 11 s; the line between them at the
     * middle of the frame. 2 fps, frame 20: t = 10.25 s, a quarter of the way:
     * lat -20.2529 - 0.25 * 0.0002, lon 149.0237 - 0.25 * 0.0001. */
    assert_position(&s, 20, 2.0, RW_SRT_INTERP, -20.25295, 149.023675);
    assert_position(&s, 21, 2.0, RW_SRT_INTERP, -20.25305, 149.023625); /* t = 10.75 s: 3/4 */
    assert_position(&s, 300, 30.0, RW_SRT_INTERP, -20.2529 - 0.0002 / 60,
                    149.0237 - 0.0001 / 60);                      /* 10.0167 s */
    assert_position(&s, 19, 2.0, RW_SRT_FIX, -20.2529, 149.0237); /* 9.75 s: block 9 */
    assert_position(&s, 22, 2.0, RW_SRT_FIX, -20.2531, 149.0236); /* 11.25 s: block 11 */
    /* The 5 s gap (blocks 20-24, 20-25 s): no position, on either side the fixes */
    assert_position(&s, 39, 2.0, RW_SRT_FIX, -20.2543, 149.0230); /* 19.75 s: block 19 */
    assert_position(&s, 40, 2.0, RW_SRT_NOPOS, 0, 0);             /* 20.25 s */
    assert_position(&s, 45, 2.0, RW_SRT_NOPOS, 0, 0);             /* 22.75 s */
    assert_position(&s, 49, 2.0, RW_SRT_NOPOS, 0, 0);             /* 24.75 s */
    assert_position(&s, 50, 2.0, RW_SRT_FIX, -20.2546, 149.0228); /* 25.25 s: block 25 */
    /* the pose of a frame without a position: NAN, never the configured one;
     * its height and the configured angles as in any frame */
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p;
    assert_int_equal(rw_srt_pose_at(&s, 40, 2.0, 1.5, NAN, &def, &p), RW_OK);
    assert_true(isnan(p.lat_deg) && isnan(p.lon_deg));
    assert_near(p.height_m, 118.6 + 1.5, EPS); /* block 20: BAROMETER:118.6 */
    assert_near(p.yaw_deg, 10.0, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 20, 2.0, 1.5, NAN, &def, &p), RW_OK);
    assert_near(p.lat_deg, -20.25295, EPS);
    assert_near(p.lon_deg, 149.023675, EPS);
    assert_near(p.height_m, 118.6 + 1.5, EPS); /* block 10's own barometer */
    rw_srt_free(&s);
}

/* Gap lengths at the limit (1 s; 2 ms more for DJI's millisecond rounding),
 * made by hand: block 1 [0, 1 s) at (10, 20), block 2 without a fix, block 3
 * from T at (10.4, 19.0). */
static void gap_text(char *buf, size_t cap, const char *t3, const char *nofix)
{
    snprintf(buf, cap,
             "1\n00:00:00,000 --> 00:00:01,000\n[latitude: 10.0] [longitude: 20.0] [rel_alt: 30.0 "
             "abs_alt: 40.0]\n\n"
             "2\n00:00:01,000 --> %s\n%s [rel_alt: 31.0 abs_alt: 41.0]\n\n"
             "3\n%s --> 00:00:04,000\n[latitude: 10.4] [longitude: 19.0] [rel_alt: 32.0 abs_alt: "
             "42.0]\n",
             t3, nofix, t3);
}

static void test_gap_limit(void **state)
{
    (void)state;
    char text[1024];
    rw_srt s;
    /* a 1.000 s gap: interpolated. 10 fps, frame 12: t = 1.25 s, f = 0.25:
     * lat 10 + 0.25 * 0.4 = 10.1, lon 20 - 0.25 * 1 = 19.75 */
    gap_text(text, sizeof text, "00:00:02,000", "[latitude: 0.000000] [longitude: 0.000000]");
    parse_ok(text, &s);
    assert_int_equal(s.n_fix, 2);
    assert_position(&s, 12, 10.0, RW_SRT_INTERP, 10.1, 19.75);
    assert_position(&s, 17, 10.0, RW_SRT_INTERP, 10.3, 19.25); /* 1.75 s */
    assert_position(&s, 9, 10.0, RW_SRT_FIX, 10.0, 20.0);      /* 0.95 s: block 1 */
    assert_contains(s.notes,
                    "hand.srt: no GPS fix in 1 of 3 blocks, 1 gap: block 2 (1.0 s, interpolated)");
    rw_srt_free(&s);
    /* N/A in the bracket style is the same */
    gap_text(text, sizeof text, "00:00:02,000", "[latitude: N/A] [longitude: N/A]");
    parse_ok(text, &s);
    assert_false(s.v[1].has_pos);
    assert_position(&s, 12, 10.0, RW_SRT_INTERP, 10.1, 19.75);
    rw_srt_free(&s);
    /* 1.002 s (rounding): interpolated; the gap ends at 2.002 s, so 1.25 s is
     * 0.25 / 1.002 of the way */
    gap_text(text, sizeof text, "00:00:02,002", "[latitude: 0.0] [longitude: 0.0]");
    parse_ok(text, &s);
    assert_position(&s, 12, 10.0, RW_SRT_INTERP, 10.0 + 0.4 * 0.25 / 1.002, 20.0 - 0.25 / 1.002);
    rw_srt_free(&s);
    /* 1.003 s: too long, no position; the blocks around it keep theirs */
    gap_text(text, sizeof text, "00:00:02,003", "[latitude: 0.0] [longitude: 0.0]");
    parse_ok(text, &s);
    assert_position(&s, 12, 10.0, RW_SRT_NOPOS, 0, 0);
    assert_position(&s, 9, 10.0, RW_SRT_FIX, 10.0, 20.0);
    assert_position(&s, 21, 10.0, RW_SRT_FIX, 10.4, 19.0); /* 2.15 s: block 3 */
    assert_contains(s.notes, "block 2 (1.0 s, no position)");
    rw_srt_free(&s);
}

/* Interpolation takes the short way across the antimeridian; gaps at the
 * ends have no position; untimed files are never interpolated. */
static void test_gap_edges(void **state)
{
    (void)state;
    static const char anti[] =
        "1\n00:00:00,000 --> 00:00:01,000\n[latitude: -16.0] [longitude: 179.9]\n\n"
        "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 0] [longitude: 0]\n\n"
        "3\n00:00:02,000 --> 00:00:03,000\n[latitude: -16.4] [longitude: -179.9]\n";
    rw_srt s;
    parse_ok(anti, &s);
    /* t = 1.75 s, f = 0.75: 179.9 + 0.75 * 0.2 = 180.05 = -179.95 */
    assert_position(&s, 17, 10.0, RW_SRT_INTERP, -16.3, -179.95);
    assert_position(&s, 12, 10.0, RW_SRT_INTERP, -16.1, 179.95);
    rw_srt_free(&s);

    static const char ends[] =
        "1\n00:00:00,000 --> 00:00:00,500\nGPS(N/A,N/A,0) BAROMETER:1.0\n\n"
        "2\n00:00:00,500 --> 00:00:01,000\nGPS(149.0251,-20.2533,16) BAROMETER:1.2\n\n"
        "3\n00:00:01,000 --> 00:00:01,500\nGPS(N/A,N/A,2) BAROMETER:1.4\n";
    parse_ok(ends, &s);
    assert_int_equal(s.n_fix, 1);
    assert_int_equal(s.n_gaps, 2);
    assert_int_equal(s.v[0].fix_before, RW_SRT_NONE);
    assert_int_equal(s.v[0].fix_after, 1);
    assert_int_equal(s.v[2].fix_after, RW_SRT_NONE);
    assert_position(&s, 2, 10.0, RW_SRT_NOPOS, 0, 0); /* 0.25 s */
    assert_position(&s, 7, 10.0, RW_SRT_FIX, -20.2533, 149.0251);
    assert_position(&s, 12, 10.0, RW_SRT_NOPOS, 0, 0); /* 1.25 s */
    assert_contains(
        s.notes,
        "block 1 (0.5 s, before the first fix, no position), block 3 (0.5 s, after the last "
        "fix, no position)");
    rw_srt_free(&s);

    static const char untimed[] = "1\n[FrameCnt: 1] [latitude: 10.0] [longitude: 20.0]\n\n"
                                  "2\n[FrameCnt: 2] [latitude: N/A] [longitude: N/A]\n\n"
                                  "3\n[FrameCnt: 3] [latitude: 10.5] [longitude: 20.5]\n";
    parse_ok(untimed, &s);
    assert_false(s.timed);
    assert_position(&s, 0, 0.0, RW_SRT_FIX, 10.0, 20.0);
    assert_position(&s, 1, 0.0, RW_SRT_NOPOS, 0, 0);
    assert_position(&s, 2, 0.0, RW_SRT_FIX, 10.5, 20.5);
    assert_contains(
        s.notes,
        "hand.srt: no GPS fix in 1 of 3 blocks, 1 gap: block 2 (no position); without time "
        "lines nothing is interpolated");
    rw_srt_free(&s);
    /* more than three gaps: the first three and how many more */
    static const char many[] = "1\n00:00:00,000 --> 00:00:01,000\n[latitude: 1] [longitude: 1]\n\n"
                               "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 0] [longitude: 0]\n\n"
                               "3\n00:00:02,000 --> 00:00:03,000\n[latitude: 1] [longitude: 1]\n\n"
                               "4\n00:00:03,000 --> 00:00:04,000\n[latitude: 0] [longitude: 0]\n\n"
                               "5\n00:00:04,000 --> 00:00:05,000\n[latitude: 1] [longitude: 1]\n\n"
                               "6\n00:00:05,000 --> 00:00:06,000\n[latitude: 0] [longitude: 0]\n\n"
                               "7\n00:00:06,000 --> 00:00:07,000\n[latitude: 1] [longitude: 1]\n\n"
                               "8\n00:00:07,000 --> 00:00:08,000\n[latitude: 0] [longitude: 0]\n\n"
                               "9\n00:00:08,000 --> 00:00:09,000\n[latitude: 0] [longitude: 0]\n\n"
                               "10\n00:00:09,000 --> 00:00:10,000\n[latitude: 1] [longitude: 1]\n";
    parse_ok(many, &s);
    assert_int_equal(s.n_gaps, 4);
    assert_int_equal(check_notes(&s, "hand.srt"), 1);
    assert_contains(
        s.notes,
        "no GPS fix in 5 of 10 blocks, 4 gaps: block 2 (1.0 s, interpolated), block 4 (1.0 s, "
        "interpolated), block 6 (1.0 s, interpolated) and 1 more;");
    assert_position(&s, 75, 10.0, RW_SRT_NOPOS, 0, 0); /* 7.55 s: blocks 8-9, a 2 s gap */
    rw_srt_free(&s);
}

/* N/A in its forms: GPS(N/A,N/A,n) and HOME(N/A,N/A) accepted; N/A for one
 * coordinate or in an angle refused; a file of N/A only has no position. */
static void test_na_forms(void **state)
{
    (void)state;
    static const char legacy[] =
        "1\n00:00:01,000 --> 00:00:02,000\nHOME(N/A,N/A) 2017.08.05 14:11:51\n"
        "GPS(N/A,N/A,3) BAROMETER:20.3\nISO:100 Shutter:60 EV: Fnum:2.2\n\n"
        "2\n00:00:02,000 --> 00:00:03,000\nHOME(149.0251,-20.2532) 2017.08.05 14:11:52\n"
        "GPS(149.0251,-20.2533,7) BAROMETER:20.4\nISO:100 Shutter:60 EV: Fnum:2.2\n";
    rw_srt s;
    parse_ok(legacy, &s);
    assert_false(s.v[0].has_pos);
    assert_false(s.v[0].has_home);
    assert_near(s.v[0].rel_alt_m, 20.3, EPS);
    assert_true(s.v[1].has_pos && s.v[1].has_home);
    rw_srt_free(&s);
    /* the comma style and the lat-first dialect with N/A */
    parse_ok("1\n00:00:00,000 --> 00:00:01,000\nF/2.8, SS 30, ISO 100, EV 0, GPS (N/A, N/A, 0), D "
             "0.00m, H 2.00m\n\n"
             "2\n00:00:01,000 --> 00:00:02,000\nF/2.8, SS 30, ISO 100, EV 0, GPS (-121.7458, "
             "48.0771, 9), D 1.00m, "
             "H 2.10m\n\n"
             "3\n00:00:02,000 --> 00:00:03,000\nGPS(N/A,N/A,0.0M) BAROMETER:0.3M\n",
             &s);
    assert_false(s.v[0].has_pos);
    assert_near(s.v[0].rel_alt_m, 2.0, EPS);
    assert_true(s.v[1].has_pos);
    assert_false(s.v[2].has_pos);
    rw_srt_free(&s);

    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(N/A,-20.2533,16) BAROMETER:1.0\n"), RW_EFORMAT,
            3, "block 1: GPS(...) is N/A for only one coordinate");
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nHOME(149.0251,n/a) GPS(149.0251,-20.2533,16)\n"),
            RW_EFORMAT, 3, "block 1: HOME(...) is N/A for only one coordinate");
    refused(T("1\n00:00:00,000 --> 00:00:01,000\n[latitude: N/A] [longitude: 2.0]\n"), RW_EFORMAT,
            3, "block 1: latitude is N/A but the longitude is not");
    refused(T(B1 "2\n00:00:00,033 --> 00:00:00,066\n[latitude: 26.79]\n[longitude: N/A] [rel_alt: "
                 "1 abs_alt: 2]\n"),
            RW_EFORMAT, 8, "block 2: longitude is N/A but the latitude is not");
    refused(T("1\n00:00:00,000 --> 00:00:01,000\nF/5.6, GPS (-58.85, -34.23, 15), G.PRY (N/A, "
              "0.0°, 110.4°)\n"),
            RW_EFORMAT, 3, "block 1: G.PRY(...) value 'N/A' is not a number");
    refused(T("1\n00:00:00,000 --> 00:00:01,000\n[latitude: N/A/B] [longitude: 2.0]\n"), RW_EFORMAT,
            3, "latitude 'N/A/B' is not a number");
    /* nothing but N/A: the file has no position (RW_EUNSUP, naming file and line) */
    refused(T("1\n00:00:01,000 --> 00:00:02,000\nGPS(N/A,N/A,3) BAROMETER:1.0\n\n"
              "2\n00:00:02,000 --> 00:00:03,000\nGPS(N/A,N/A,3) BAROMETER:1.1\n"),
            RW_EUNSUP, 1, "no block has a GPS fix (every position is 0, 0 or N/A)");
}

/* avata360_clip.SRT twice: the second recording has FrameCnt 1-5 again, its
 * times run on from 0.208 s, 0.000710 degree (79 m) north. Frames are placed
 * by time: frame 5 (24 fps, t = 0.229 s) is the second recording's first
 * block, not FrameCnt 6 (which does not exist) nor block 1. */
static void test_variant_joined(void **state)
{
    (void)state;
    rw_srt s;
    load_variant("avata360_joined.SRT", &s);
    assert_int_equal(s.n, 10);
    assert_true(s.timed && s.has_frames);
    assert_false(s.frames_increasing);
    assert_int_equal(s.v[5].index, 6);
    assert_int_equal(s.v[5].frame, 1);
    assert_near(s.v[5].t_start_s, 0.208, EPS);
    assert_near(s.v[9].t_end_s, 0.415, EPS);
    assert_int_equal(check_notes(&s, variant_path("avata360_joined.SRT")), 1);
    assert_contains(
        s.notes,
        "FrameCnt 1 follows FrameCnt 5 at block 6 (line 31), as in recordings joined into one "
        "file: frames are matched to blocks by the subtitle times, not by FrameCnt");
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p0, p;
    size_t i;
    assert_int_equal(rw_srt_pose_at(&s, 0, 24.0, 0.0, NAN, &def, &p0), RW_OK);
    assert_near(p0.lat_deg, 53.365080, EPS); /* frame 0: the first block, not a later FrameCnt 1 */
    assert_near(p0.lon_deg, 6.460739, EPS);
    for (long f = 0; f < 10; f++) {
        assert_int_equal(rw_srt_find(&s, f, 24.0, &i), RW_OK);
        assert_int_equal(i, (size_t)f); /* one block per frame at 24 fps, by time */
    }
    assert_int_equal(rw_srt_pose_at(&s, 5, 24.0, 0.0, NAN, &def, &p), RW_OK);
    assert_near(p.lat_deg, 53.365790, EPS);
    double d =
        (p.lat_deg - p0.lat_deg) * 3.14159265358979323846 / 180.0 * 6371000.0; /* metres north */
    assert_near(d, 79.0, 0.1);
    assert_int_equal(rw_srt_find(&s, 10, 24.0, &i), RW_ERANGE); /* 0.4375 s: after 0.415 */
    rw_srt_free(&s);

    /* without time lines FrameCnt is all there is: the first block with it */
    static const char untimed[] = "1\n[FrameCnt: 1] [latitude: 10.0] [longitude: 20.0]\n\n"
                                  "2\n[FrameCnt: 2] [latitude: 10.1] [longitude: 20.0]\n\n"
                                  "3\n[FrameCnt: 1] [latitude: 11.0] [longitude: 20.0]\n";
    parse_ok(untimed, &s);
    assert_false(s.frames_increasing);
    assert_contains(
        s.notes,
        "hand.srt: FrameCnt 1 follows FrameCnt 2 at block 3 (line 7); without time lines a "
        "frame takes the first block with its FrameCnt");
    assert_int_equal(rw_srt_find(&s, 0, 0.0, &i), RW_OK);
    assert_int_equal(i, 0);
    rw_srt_free(&s);
}

/* p4_rtk.SRT blocks 1-10 (comma style) then avata360_clip.SRT's 5 blocks
 * (bracket style) from 10 s: each block read in its own style. */
static void test_variant_mixed_styles(void **state)
{
    (void)state;
    rw_srt s;
    load_variant("p4_rtk_then_bracket.SRT", &s);
    assert_int_equal(s.n, 15);
    assert_int_equal(s.n_fix, 15);
    assert_true(s.timed);
    assert_false(s.has_frames); /* the comma blocks have no FrameCnt */
    const rw_srt_sample *a = &s.v[9], *b = &s.v[10];
    assert_int_equal(a->index, 10); /* p4_rtk block 10 */
    assert_near(a->lat_deg, -34.237280, EPS);
    assert_true(a->has_aircraft && a->has_gimbal && a->has_rel_alt && a->has_home);
    assert_near(a->gimbal_yaw_deg, 111.6, EPS);
    assert_int_equal(b->index, 11); /* avata360 block 1 */
    assert_int_equal(b->line, 41);
    assert_near(b->t_start_s, 10.0, EPS);
    assert_int_equal(b->frame, 1);
    assert_near(b->lat_deg, 53.365080, EPS);
    assert_true(b->has_gimbal && b->has_rel_alt && b->has_abs_alt);
    assert_false(b->has_aircraft);
    assert_near(b->gimbal_yaw_deg, -162.8, EPS);
    assert_int_equal(check_notes(&s, variant_path("p4_rtk_then_bracket.SRT")), 1);
    assert_contains(
        s.notes,
        "block 11 (line 41) is in the bracket style ([latitude: ...]), the blocks before it in "
        "the comma style (F/2.8, SS ..., GPS (...)): each block is read in its own style");
    const rw_pose def = {1.0, 2.0, 33.0, 10.0, -30.0, 0.5};
    rw_pose p;
    assert_int_equal(rw_srt_pose_at(&s, 299, 30.0, 0.0, NAN, &def, &p),
                     RW_OK); /* 9.983 s: block 10 */
    assert_near(p.lat_deg, -34.237280, EPS);
    assert_near(p.yaw_deg, 111.6, EPS);
    assert_near(p.pitch_deg, -24.4, EPS);
    assert_int_equal(rw_srt_pose_at(&s, 300, 30.0, 0.0, NAN, &def, &p),
                     RW_OK); /* 10.017 s: block 11 */
    assert_near(p.lat_deg, 53.365080, EPS);
    assert_near(p.yaw_deg, 197.2, 1e-9);
    assert_near(p.height_m, 5.4, EPS);
    rw_srt_free(&s);

    /* a damaged block is still found within its style */
#define COMMA(n, t0, t1)                                                                           \
#n "\n00:00:0" #t0 ",000 --> 00:00:0" #t1                                                      \
       ",000\nF/5.6, SS 400, ISO 100, EV 0, GPS (-58.851745, -34.237922, "                         \
       "15), D 698.70m, H 85.80m, F.PRY (2.7°, -7.0°, 110.1°), G.PRY (-24.4°, 0.0°, 110.4°)\n\n"
    refused(
        T(COMMA(1, 0, 1) "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 53.36] [longitude: 6.46] "
                         "[rel_alt: 5.4 abs_alt: 1.0] [gb_yaw: 1 gb_pitch: 2 gb_roll: 3]\n\n"
                         "3\n00:00:02,000 --> 00:00:03,000\n[latitude: 53.36] [longitude: 6.46] "
                         "[rel_alt: 5.4 abs_alt: 1.0]\n\n"),
        RW_EFORMAT, 9, "block 3 has no gimbal angles (the blocks before it have)");
    refused(
        T(COMMA(1, 0, 1) "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 53.36] [longitude: 6.46]\n\n"
                         "3\n00:00:02,000 --> 00:00:03,000\nF/5.6, SS 400, ISO 100, EV 0, GPS "
                         "(-58.85, -34.23, "
                         "15), H 85.80m, G.PRY (-24.4°, 0.0°, 110.4°)\n\n"),
        RW_EFORMAT, 9, "block 3 has no aircraft angles (F.PRY) (the blocks before it have)");
    /* comma, bracket, comma again: accepted, the first change noted */
    parse_ok(
        COMMA(
            1, 0,
            1) "2\n00:00:01,000 --> 00:00:02,000\n[latitude: 53.36] [longitude: 6.46]\n\n" COMMA(3,
                                                                                                 2,
                                                                                                 3),
        &s);
    assert_int_equal(s.n, 3);
    assert_int_equal(check_notes(&s, "hand.srt"), 1);
    assert_contains(s.notes, "block 2 (line 5) is in the bracket style");
    rw_srt_free(&s);
#undef COMMA
}

/* avata360_clip.SRT with every position 0.000000: no position at all,
 * refused with RW_EUNSUP and a line naming the file. */
static void test_variant_no_fix(void **state)
{
    (void)state;
    rw_srt s;
    char err[512];
    const char *path = variant_path("avata360_no_fix.SRT");
    memset(&s, 0x5A, sizeof s);
    assert_int_equal(rw_srt_load(path, &s, err, sizeof err), RW_EUNSUP);
    assert_file_line(err, path, 1);
    assert_contains(err, "no block has a GPS fix (every position is 0, 0 or N/A)");
    assert_null(s.v);
    assert_int_equal(s.n, 0);
}

/* Every variant: read as its README says (the no-fix one refused). */
static void test_every_variant(void **state)
{
    (void)state;
    const char *dir = variant_path("");
    DIR *d = opendir(dir);
    if (!d)
        fail_msg("cannot open %s (set RW_DATA)", dir);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!ends_with_srt(e->d_name))
            continue;
        rw_srt s;
        char err[512];
        int rc = rw_srt_load(variant_path(e->d_name), &s, err, sizeof err);
        if (strstr(e->d_name, "no_fix")) {
            assert_int_equal(rc, RW_EUNSUP);
        } else {
            if (rc != RW_OK)
                fail_msg("%s: %s", e->d_name, err);
            assert_true(s.n_fix > 0 && s.n >= 10 && s.n <= 60); /* small: tens of blocks */
            assert_int_equal(check_notes(&s, variant_path(e->d_name)), 1);
            rw_srt_free(&s);
        }
        n++;
    }
    closedir(d);
    assert_int_equal(n, 4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_air2s),
        cmocka_unit_test(test_avata360),
        cmocka_unit_test(test_mavic2_style_untimed),
        cmocka_unit_test(test_mavic_pro_legacy),
        cmocka_unit_test(test_mavic_mini_comma),
        cmocka_unit_test(test_p4_rtk),
        cmocka_unit_test(test_matrice_300),
        cmocka_unit_test(test_every_sample),
        cmocka_unit_test(test_broken_samples),
        cmocka_unit_test(test_load_missing_file),
        cmocka_unit_test(test_bom_crlf_html),
        cmocka_unit_test(test_cr_and_missing_blank),
        cmocka_unit_test(test_lat_first_dialect),
        cmocka_unit_test(test_no_fix_block),
        cmocka_unit_test(test_refused_truncated),
        cmocka_unit_test(test_refused_values),
        cmocka_unit_test(test_refused_structure),
        cmocka_unit_test(test_refused_binary),
        cmocka_unit_test(test_pose_30fps),
        cmocka_unit_test(test_pose_real_logs),
        cmocka_unit_test(test_pose_by_frame_number),
        cmocka_unit_test(test_many_blocks),
        cmocka_unit_test(test_variant_gps_gaps),
        cmocka_unit_test(test_gap_limit),
        cmocka_unit_test(test_gap_edges),
        cmocka_unit_test(test_na_forms),
        cmocka_unit_test(test_variant_joined),
        cmocka_unit_test(test_variant_mixed_styles),
        cmocka_unit_test(test_variant_no_fix),
        cmocka_unit_test(test_every_variant),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
