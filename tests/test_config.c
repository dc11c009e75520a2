/* test_config.c - the INI parser, its messages, overrides and the docs. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#include "rw_config.h"
#include "rw_flow.h"
#include "rw_error.h"
#include "rw_shore.h"

static int parse(rw_config *c, const char *text, char *err)
{
    rw_config_defaults(c);
    return rw_config_parse(c, text, strlen(text), "t.conf", err, 256);
}

static void test_defaults_and_values(void **state)
{
    (void)state;
    rw_config c;
    char err[256];
    assert_int_equal(parse(&c,
                           "# comment\n\n[flow]\nalpha = 12.5 ; trailing\niterations=45\n"
                           "[shore]\n  land_side = left\n[fusion]\nwindow_s = 20\n",
                           err),
                     RW_OK);
    assert_true(c.alpha == 12.5);
    assert_int_equal(c.iterations, 45);
    assert_int_equal(c.land_side, RW_SIDE_LEFT);
    assert_true(c.window_s == 20);
    /* untouched keys keep their defaults */
    assert_int_equal(c.max_side, 480);
    assert_int_equal(c.step, 2);
    assert_true(c.flow_memory_s == -1); /* auto */
    assert_true(c.conf_min == -1);      /* auto: 0 in mode current, 0.05 in mode share */
    assert_true(c.threshold == 0.5);
    /* the automatic flow memory: only when 0.5 m/s moves less than
     * speed_min (0.08) px per frame, then the time to cross one pixel */
    assert_true(rw_config_auto_memory(&c, 0.2232, 15) == 0);                /* 0.149 px/frame */
    assert_true(fabs(rw_config_auto_memory(&c, 0.496, 30) - 0.992) < 1e-9); /* 0.034 px/frame */
    assert_true(rw_config_auto_memory(&c, 5.0, 30) == 2);                   /* capped */
    assert_true(rw_config_auto_memory(&c, 0, 30) == 0);                     /* no pose */
    c.step = 0;
    /* mode current: its own time base, fusion.step_s (0.2 s) rounded to
     * frames, at least one */
    assert_int_equal(c.fusion_mode, RW_FUSION_CURRENT);
    assert_int_equal(rw_config_auto_step(&c, 0.2232, 15), 3);
    assert_int_equal(rw_config_auto_step(&c, 0.2232, 30), 6);
    assert_int_equal(rw_config_auto_step(&c, 0.2232, 2), 1);
    c.fusion_mode = RW_FUSION_SHARE;
    /* mode share: the automatic step: ceil(target * gsd * fps / speed), 2 without a
     * ground sample distance, a configured step kept, step_max the cap */
    assert_int_equal(rw_config_auto_step(&c, 0.2232, 15), 4); /* 0.149 px/frame */
    assert_int_equal(rw_config_auto_step(&c, 0.37, 30), 12);  /* 100 m up */
    assert_int_equal(rw_config_auto_step(&c, 0.05, 15), 1);   /* low and slow: 0.67 px/frame */
    assert_int_equal(rw_config_auto_step(&c, 0, 15), 2);
    c.step_max = 8;
    assert_int_equal(rw_config_auto_step(&c, 0.37, 30), 8);
    c.step = 3;
    assert_int_equal(rw_config_auto_step(&c, 0.37, 30), 3);
}

static void test_errors_name_file_and_line(void **state)
{
    (void)state;
    rw_config c;
    char err[256];
    assert_int_equal(parse(&c, "[flow]\nalpha = 5\nbogus = 1\n", err), RW_EKEY);
    assert_string_equal(err, "t.conf:3: unknown key 'bogus' in [flow]");
    assert_int_equal(parse(&c, "[nope]\n", err), RW_EKEY);
    assert_string_equal(err, "t.conf:1: unknown section [nope]");
    assert_int_equal(parse(&c, "[flow]\niterations = 0\n", err), RW_ERANGE);
    assert_string_equal(err,
                        "t.conf:2: [flow] iterations must be an integer from 1 to 2000, got '0'");
    assert_int_equal(parse(&c, "[flow]\niterations = 2.5\n", err), RW_ERANGE);
    assert_int_equal(parse(&c, "[flow]\nalpha = 1e999\n", err), RW_ERANGE);
    assert_int_equal(parse(&c, "[flow]\nalpha = 7x\n", err), RW_ERANGE);
    assert_int_equal(parse(&c, "[flow]\nalpha\n", err), RW_ESYNTAX);
    assert_string_equal(err, "t.conf:2: expected 'key = value', got 'alpha'");
    assert_int_equal(parse(&c, "alpha = 3\n", err), RW_ESYNTAX);
    assert_int_equal(parse(&c, "[flow\n", err), RW_ESYNTAX);
    assert_int_equal(parse(&c, "[flow]\nalpha =\n", err), RW_ESYNTAX);
    assert_int_equal(parse(&c, "[shore]\nland_side = up\n", err), RW_ERANGE);
    assert_string_equal(
        err, "t.conf:2: [shore] land_side must be one of auto,bottom,top,left,right, got 'up'");
    /* cross-key check */
    assert_int_equal(parse(&c, "[shore]\ncanny_low = 500\ncanny_high = 100\n", err), RW_ERANGE);
    assert_non_null(strstr(err, "canny_low"));
    /* ... names the file, as every other message does (found by fuzz/fuzz_config.c) */
    assert_string_equal(err, "t.conf: [shore] canny_low (500) must not exceed canny_high (100)");
    /* omega: 0 (Jacobi) or 1 .. 1.99 (SOR); ignored by the methods that are not hs */
    assert_int_equal(parse(&c, "[flow]\nomega = 0.5\n", err), RW_ERANGE);
    assert_string_equal(err, "t.conf: [flow] omega 0.5: 0 for Jacobi, or 1 .. 1.99 for SOR");
    assert_int_equal(parse(&c, "[flow]\nomega = 2\n", err), RW_ERANGE);
    /* fusion.flow_gain: -1 (auto) or 0.5 .. 2 */
    assert_int_equal(parse(&c, "[fusion]\nflow_gain = 0.2\n", err), RW_ERANGE);
    assert_string_equal(err, "t.conf: [fusion] flow_gain 0.2: -1 for auto, or 0.5 .. 2");
    assert_int_equal(parse(&c, "[fusion]\nflow_gain = 0\n", err), RW_ERANGE);
    assert_int_equal(parse(&c, "[fusion]\nflow_gain = 1.2\n", err), RW_OK);
    assert_int_equal(parse(&c, "[fusion]\nflow_gain = -1\n", err), RW_OK);
    /* [input] fps: 0 (the input's own rate) or 0.1 .. 1000 */
    assert_int_equal(parse(&c, "[input]\nfps = 0.01\n", err), RW_ERANGE);
    assert_string_equal(err,
                        "t.conf: [input] fps 0.01: 0 takes the input's own rate, else 0.1 .. 1000");
    assert_int_equal(parse(&c, "[input]\nfps = 0.1\n", err), RW_OK);
    assert_int_equal(parse(&c, "[input]\nfps = 0\n", err), RW_OK);
    assert_int_equal(parse(&c, "[flow]\nmethod = lk\n", err), RW_OK);
    assert_true(c.omega == 1.9);
    rw_flow_params fp;
    rw_flow_params_from_config(&c, &fp);
    assert_true(fp.omega == 0);
    assert_int_equal(rw_flow_params_check(&fp, err, sizeof err), RW_OK);
    /* gradient constancy: hs only, 0 .. 100; from_config drops it for the
     * other methods as it drops omega, rw_flow_params_check refuses it */
    assert_int_equal(parse(&c, "[flow]\ngradient = 200\n", err), RW_ERANGE);
    assert_int_equal(parse(&c, "[flow]\ngradient = 5\nbrightness = 0.2\ngradient_zeta = 3\n", err),
                     RW_OK);
    rw_flow_params_from_config(&c, &fp);
    assert_true(fp.gradient == 5 && fp.brightness == 0.2 && fp.gradient_zeta == 3);
    assert_int_equal(rw_flow_params_check(&fp, err, sizeof err), RW_OK);
    assert_int_equal(parse(&c, "[flow]\nmethod = lk\ngradient = 5\n", err), RW_OK);
    rw_flow_params_from_config(&c, &fp);
    assert_true(fp.gradient == 0);
    fp.gradient = 5;
    assert_int_equal(rw_flow_params_check(&fp, err, sizeof err), RW_EINVAL);
    assert_string_equal(err, "flow: gradient (gradient constancy) applies to method hs only");
    /* a NUL byte in the text */
    rw_config_defaults(&c);
    assert_int_equal(rw_config_parse(&c, "[flow]\nal\0pha = 1\n", 17, "t.conf", err, 256),
                     RW_ESYNTAX);
}

/* Control bytes quoted from the file never break the one-line message (a
 * lone CR did; found by fuzz/fuzz_config.c). */
static void test_errors_stay_one_line(void **state)
{
    (void)state;
    rw_config c;
    char err[256];
    assert_int_equal(parse(&c, "[came\ra= -80.03\n", err), RW_ESYNTAX);
    assert_string_equal(err, "t.conf:1: malformed section header '[came?a= -80.03'");
    assert_int_equal(parse(&c, "[flow]\nalpha = 1\r2\x1b[2J\n", err), RW_ERANGE);
    assert_string_equal(err,
                        "t.conf:2: [flow] alpha must be a number from 0.1 to 500, got '1?2?[2J'");
    rw_config_defaults(&c);
    assert_int_equal(rw_config_set_arg(&c, "flow.method=h\rs", err, sizeof err), RW_ERANGE);
    assert_null(strchr(err, '\r'));
}

static void test_set_arg(void **state)
{
    (void)state;
    rw_config c;
    char err[256];
    rw_config_defaults(&c);
    assert_int_equal(rw_config_set_arg(&c, "flow.step=4", err, sizeof err), RW_OK);
    assert_int_equal(c.step, 4);
    assert_int_equal(rw_config_set_arg(&c, "flow.step", err, sizeof err), RW_ESYNTAX);
    assert_int_equal(rw_config_set_arg(&c, "flow.stepp=4", err, sizeof err), RW_EKEY);
    assert_int_equal(rw_config_set_arg(&c, "regions.threshold=1.5", err, sizeof err), RW_ERANGE);
    assert_true(c.threshold == 0.5);
}

/* Which keys the text or --set gave, as ripwatch run's calibration asks
 * (input.max_side set = no calibration), whatever value they were given. */
static void test_explicit(void **state)
{
    (void)state;
    rw_config c;
    char err[256];
    rw_config_defaults(&c);
    assert_int_equal(rw_config_explicit(&c, "input", "max_side"), 0);
    assert_int_equal(rw_config_explicit(&c, "flow", "step"), 0);
    const char *ini = "[input]\nmax_side = 480\n";
    assert_int_equal(rw_config_parse(&c, ini, strlen(ini), "t.ini", err, sizeof err), RW_OK);
    assert_int_equal(c.max_side, 480); /* the default's value, given */
    assert_int_equal(rw_config_explicit(&c, "input", "max_side"), 1);
    assert_int_equal(rw_config_explicit(&c, "flow", "step"), 0);
    /* a refused value marks nothing */
    assert_int_equal(rw_config_set_arg(&c, "flow.step=99", err, sizeof err), RW_ERANGE);
    assert_int_equal(rw_config_explicit(&c, "flow", "step"), 0);
    assert_int_equal(rw_config_set_arg(&c, "run.calibrate=0", err, sizeof err), RW_OK);
    assert_int_equal(rw_config_explicit(&c, "run", "calibrate"), 1);
    assert_int_equal(c.calibrate, 0);
    assert_int_equal(rw_config_explicit(&c, "run", "nope"), 0);
    rw_config_defaults(&c);
    assert_int_equal(rw_config_explicit(&c, "input", "max_side"), 0);
    assert_int_equal(c.calibrate, 1);
    assert_int_equal(c.calibrate_max_side, 480);
}

static void test_markdown_and_json(void **state)
{
    (void)state;
    size_t n = rw_config_markdown(NULL, 0);
    char *md = malloc(n + 1);
    assert_int_equal(rw_config_markdown(md, n + 1), n);
    assert_int_equal(strlen(md), n);
    assert_non_null(strstr(md, "| `alpha` | grey levels | 15 | a number from 0.1 to 500 |"));
    assert_non_null(strstr(md, "## [fusion]"));
    /* truncation is safe and still NUL-terminated */
    char small[32];
    assert_int_equal(rw_config_markdown(small, sizeof small), n);
    assert_int_equal(strlen(small), sizeof small - 1);
    free(md);
    rw_config c;
    rw_config_defaults(&c);
    char js[4096];
    size_t jn = rw_config_json(&c, js, sizeof js);
    assert_true(jn < sizeof js);
    assert_non_null(strstr(js, "\"flow\":{\"method\":\"hs\",\"alpha\":15,"));
    assert_non_null(strstr(js, "\"land_side\":\"auto\""));
}

/* Every section is one JSON object and one Markdown heading: a section split
 * in the key table made rips.json carry "fusion" twice, and JSON readers
 * keep only the last (found by fuzz/fuzz_config.c). */
static void test_sections_once(void **state)
{
    (void)state;
    rw_config c;
    rw_config_defaults(&c);
    char js[4096];
    assert_true(rw_config_json(&c, js, sizeof js) < sizeof js);
    size_t n = rw_config_markdown(NULL, 0);
    char *md = malloc(n + 1);
    rw_config_markdown(md, n + 1);
    static const char *const sections[] = {
        "input",  "flow",   "mask", "shore",  "fusion", "timex",   "glare",  "motion", "regions",
        "output", "camera", "pose", "ground", "modbus", "mavlink", "alerts", "live",   "v4l2"};
    int seen = 0;
    for (size_t k = 0; k < sizeof sections / sizeof sections[0]; k++) {
        char pat[64];
        snprintf(pat, sizeof pat, "\"%s\":{", sections[k]);
        const char *first = strstr(js, pat);
        assert_non_null(first);
        assert_null(strstr(first + 1, pat));
        snprintf(pat, sizeof pat, "\n## [%s]\n", sections[k]);
        first = strstr(md, pat);
        assert_non_null(first);
        assert_null(strstr(first + 1, pat));
        seen++;
    }
    /* and no section is missing from the list above */
    int objects = 0;
    for (const char *q = js; (q = strstr(q, ":{")) != NULL; q++)
        objects++;
    assert_int_equal(objects, seen);
    assert_non_null(strstr(js, "\"fusion\":{\"speed_min\":0.08,"));
    assert_non_null(strstr(js, "\"speed_min_ms\":0.08,"));
    assert_non_null(strstr(js, "\"clip_px\":0.5,\"margin_px\":16}"));
    free(md);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_and_values),
        cmocka_unit_test(test_errors_name_file_and_line),
        cmocka_unit_test(test_errors_stay_one_line),
        cmocka_unit_test(test_set_arg),
        cmocka_unit_test(test_explicit),
        cmocka_unit_test(test_markdown_and_json),
        cmocka_unit_test(test_sections_once),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
