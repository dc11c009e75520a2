/* test_data.h - where the unit tests find the real data they read: the
 * directory in $RW_DATA, else tests/data, the repository's own copies
 * (origin and licence of each file in tests/data/README.md). The tests run
 * from the top of the repository. RW_DATA may point at any folder with the
 * same layout (middlebury/, dji-srt/, cirn-duck/, real/). */
#ifndef RW_TEST_DATA_H
#define RW_TEST_DATA_H

#include <stdlib.h>

static inline const char *rw_test_data(void)
{
    const char *d = getenv("RW_DATA");
    return d && *d ? d : "tests/data";
}

#endif
