/* test_calib.c - the start-up calibration's candidates and its choice rule
 * (rw_calib.h): timings in, a working size out. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include "rw_calib.h"

static void test_candidates(void **state)
{
    (void)state;
    int c[RW_CALIB_MAX];
    /* a 1080p camera: the standard sizes from 960 down */
    assert_int_equal(rw_calib_candidates(1920, 1080, 960, c, RW_CALIB_MAX), 5);
    assert_int_equal(c[0], 960);
    assert_int_equal(c[1], 720);
    assert_int_equal(c[2], 480);
    assert_int_equal(c[3], 360);
    assert_int_equal(c[4], 240);
    /* a bound that is not a standard size comes first, then those below it */
    assert_int_equal(rw_calib_candidates(1920, 1080, 800, c, RW_CALIB_MAX), 5);
    assert_int_equal(c[0], 800);
    assert_int_equal(c[1], 720);
    assert_int_equal(c[4], 240);
    /* a 640x360 input: never upscaled, 640 itself first, no repeats */
    assert_int_equal(rw_calib_candidates(640, 360, 960, c, RW_CALIB_MAX), 4);
    assert_int_equal(c[0], 640);
    assert_int_equal(c[1], 480);
    assert_int_equal(c[2], 360);
    assert_int_equal(c[3], 240);
    /* portrait: the longer side is the height */
    assert_int_equal(rw_calib_candidates(270, 480, 960, c, RW_CALIB_MAX), 3);
    assert_int_equal(c[0], 480);
    /* a tiny input: one candidate, its own size */
    assert_int_equal(rw_calib_candidates(100, 50, 960, c, RW_CALIB_MAX), 1);
    assert_int_equal(c[0], 100);
    /* a bound below every standard size: that bound only */
    assert_int_equal(rw_calib_candidates(1920, 1080, 200, c, RW_CALIB_MAX), 1);
    assert_int_equal(c[0], 200);
    /* room for two */
    assert_int_equal(rw_calib_candidates(1920, 1080, 960, c, 2), 2);
    assert_int_equal(c[1], 720);
    assert_int_equal(rw_calib_candidates(0, 1080, 960, c, 2), 0);
    assert_int_equal(rw_calib_candidates(1920, 1080, 960, c, 0), 0);
}

static void test_budget(void **state)
{
    (void)state;
    assert_true(rw_calib_budget_ms(30, 0.7) > 23.333 && rw_calib_budget_ms(30, 0.7) < 23.334);
    assert_true(rw_calib_budget_ms(15, 1.0) > 66.666 && rw_calib_budget_ms(15, 1.0) < 66.667);
    assert_true(rw_calib_budget_ms(0, 0.7) == 0);
    assert_true(rw_calib_budget_ms(30, 0) == 0);
}

static void test_choose(void **state)
{
    (void)state;
    int fits = -1;
    /* largest first, as run tries them: 960 too slow, 720 fits */
    rw_calib_try t[] = {{.max_side = 960, .w = 960, .h = 540, .ms = 30.0},
                        {.max_side = 720, .w = 720, .h = 405, .ms = 18.0},
                        {.max_side = 480, .w = 480, .h = 270, .ms = 8.0}};
    assert_int_equal(rw_calib_choose(t, 3, 23.3, &fits), 1);
    assert_int_equal(fits, 1);
    /* exactly the budget fits */
    assert_int_equal(rw_calib_choose(t, 3, 30.0, &fits), 0);
    assert_int_equal(fits, 1);
    /* nothing fits: the smallest, and it is said */
    assert_int_equal(rw_calib_choose(t, 3, 5.0, &fits), 2);
    assert_int_equal(fits, 0);
    /* any order; a larger size that happens to be faster still wins */
    rw_calib_try u[] = {{.max_side = 480, .w = 480, .h = 270, .ms = 4.0},
                        {.max_side = 960, .w = 960, .h = 540, .ms = 9.0},
                        {.max_side = 720, .w = 720, .h = 405, .ms = 11.0}};
    assert_int_equal(rw_calib_choose(u, 3, 10.0, &fits), 1);
    assert_int_equal(rw_calib_choose(u, 3, 5.0, &fits), 0);
    assert_int_equal(rw_calib_choose(u, 3, 3.0, &fits), 0);
    assert_int_equal(fits, 0);
    /* one try; none at all */
    assert_int_equal(rw_calib_choose(t, 1, 100.0, NULL), 0);
    assert_int_equal(rw_calib_choose(t, 0, 100.0, &fits), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candidates),
        cmocka_unit_test(test_budget),
        cmocka_unit_test(test_choose),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
