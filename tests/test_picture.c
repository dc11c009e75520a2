/* test_picture.c - the drawing under the pictures (rw_heatmap.h): a line is
 * drawn where it should be, clipped to the image, and end points that are
 * huge or not finite (a velocity from the edge of the ground table) draw
 * nothing outside and return at once. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "rw_heatmap.h"

#define W 40
#define H 30

static int lit(const uint8_t *img, int x, int y)
{
    return img[(y * W + x) * 3] == 255;
}

static void test_line_and_clipping(void **state)
{
    (void)state;
    static uint8_t img[W * H * 3];
    const uint8_t white[3] = {255, 255, 255};
    memset(img, 0, sizeof img);
    rw_draw_line(img, W, H, 2, 5, 30, 5, 1, white);
    for (int x = 2; x <= 30; x++)
        assert_true(lit(img, x, 5));
    assert_false(lit(img, 31, 5));
    assert_false(lit(img, 1, 5));
    assert_false(lit(img, 10, 6));
    /* a line from far outside through the image: only its part inside */
    memset(img, 0, sizeof img);
    rw_draw_line(img, W, H, -1e12, 10, 1e12, 10, 1, white);
    for (int x = 0; x < W; x++)
        assert_true(lit(img, x, 10));
    /* huge, infinite and NaN end points: nothing, and no endless loop */
    memset(img, 0, sizeof img);
    rw_draw_line(img, W, H, -INFINITY, INFINITY, 3, 3, 2, white);
    rw_draw_line(img, W, H, NAN, 1, 3, 3, 2, white);
    rw_draw_line(img, W, H, 1e300, 1e300, 2e300, 2e300, 2, white);
    int any = 0;
    for (size_t i = 0; i < sizeof img; i++)
        any |= img[i];
    assert_int_equal(any, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_line_and_clipping),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
