/* rw_calib.c - the start-up calibration's candidates and choice rule (see
 * rw_calib.h). */
#include "rw_calib.h"

int rw_calib_candidates(int in_w, int in_h, int largest, int *out, int nmax)
{
    if (in_w < 1 || in_h < 1 || largest < 1 || nmax < 1)
        return 0;
    if (nmax > RW_CALIB_MAX)
        nmax = RW_CALIB_MAX;
    static const int sizes[] = RW_CALIB_SIZES;
    int longer = in_w > in_h ? in_w : in_h, n = 0;
    int next = largest; /* largest first, then the standard sizes below it */
    for (int i = -1; i < (int)(sizeof sizes / sizeof sizes[0]) && n < nmax; i++) {
        if (i >= 0) {
            if (sizes[i] >= largest)
                continue;
            next = sizes[i];
        }
        int c = next < longer ? next : longer;
        if (n == 0 || c < out[n - 1]) /* descending: a clipped repeat is the same size */
            out[n++] = c;
    }
    return n;
}

double rw_calib_budget_ms(double fps, double load)
{
    if (!(fps > 0) || !(load > 0))
        return 0;
    return load * 1000.0 / fps;
}

int rw_calib_choose(const rw_calib_try *t, int n, double budget_ms, int *fits)
{
    if (n < 1)
        return -1;
    int best = -1, smallest = 0;
    for (int i = 0; i < n; i++) {
        if (t[i].max_side < t[smallest].max_side)
            smallest = i;
        if (t[i].ms <= budget_ms && (best < 0 || t[i].max_side > t[best].max_side))
            best = i;
    }
    if (fits)
        *fits = best >= 0;
    return best >= 0 ? best : smallest;
}
