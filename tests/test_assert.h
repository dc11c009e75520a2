/* test_assert.h - assertions the cmocka tests share. */
#ifndef RW_TEST_ASSERT_H
#define RW_TEST_ASSERT_H

#include <math.h>

/* |a - b| <= tol in double precision (cmocka's assert_float_equal compares
 * floats), with both values in the message. */
#define assert_near(a, b, tol)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(fabs(a_ - b_) <= (tol)))                                                             \
            fail_msg("%s = %.12g, want %.12g (+-%g)", #a, a_, b_, (double)(tol));                  \
    } while (0)

#endif
