/* test_alerts.c - alert tracking: persistence, hysteresis, stable ids,
 * matching, revisions, confidence, the slot list, local metres. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_alerts.h"
#include "rw_error.h"

typedef struct {
    rw_alerts a;
    void *mem;
    size_t size;
} fixture;

#define GUARD 64

static void make(fixture *f, int cap, int max_obs, double persist, double clear, double match)
{
    rw_arena ar;
    rw_arena_measure(&ar);
    rw_alerts_layout(&f->a, &ar, cap, max_obs);
    f->size = ar.used;
    f->mem = malloc(f->size + GUARD);
    memset((uint8_t *)f->mem + f->size, 0xAA, GUARD);
    rw_arena_init(&ar, f->mem, f->size);
    rw_alerts_layout(&f->a, &ar, cap, max_obs);
    assert_false(ar.failed);
    rw_alert_params p = {persist, clear, match, 1.0 / 3};
    rw_alerts_reset(&f->a, &p);
}

static void done(fixture *f)
{
    for (int i = 0; i < GUARD; i++) /* nothing written past the measured block */
        assert_int_equal(((uint8_t *)f->mem)[f->size + i], 0xAA);
    free(f->mem);
}

static rw_alert_obs ob(double x, double y, double mean)
{
    rw_alert_obs o;
    memset(&o, 0, sizeof o);
    o.x = x;
    o.y = y;
    o.has_geo = 1;
    o.lat_deg = 26.79 + y * 1e-5;
    o.lon_deg = -80.03 + x * 1e-5;
    o.area = 500;
    o.peak_l = 0.95;
    o.mean_l = mean;
    o.speed_m_s = 0.8;
    o.heading_deg = 90;
    return o;
}

static const rw_alert *find_id(const rw_alerts *a, int id)
{
    for (int k = 0; k < a->n; k++)
        if (a->trk[k].raised && a->trk[k].id == id)
            return &a->trk[k];
    return NULL;
}

/* Raised only after persist_s of updates that all saw it; one id. */
static void test_persistence(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 3.0, 3.0, 25);
    rw_alert_obs o = ob(0, 0, 0.7);
    for (int t = 0; t <= 2; t++) {
        assert_int_equal(rw_alerts_update(&f.a, &o, 1, t), RW_OK);
        assert_int_equal(rw_alerts_active(&f.a), 0);
    }
    assert_int_equal(rw_alerts_update(&f.a, &o, 1, 3.0), RW_OK);
    assert_int_equal(rw_alerts_active(&f.a), 1);
    const rw_alert *al = find_id(&f.a, 1);
    assert_non_null(al);
    assert_true(al->first_seen_s == 0 && al->last_seen_s == 3.0);
    assert_int_equal(f.a.raised_total, 1);
    done(&f);
}

/* A region seen in one update only (or in a broken sequence shorter than
 * the persistence) never raises. */
static void test_noise_never_raises(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 2.0, 3.0, 25);
    rw_alert_obs o = ob(10, 10, 0.9);
    for (int t = 0; t < 20; t++) {
        /* seen at t = 0, 1, then missed, seen at 3, 4, missed ...: never 2 s */
        int seen = t % 3 != 2;
        assert_int_equal(rw_alerts_update(&f.a, &o, seen, t), RW_OK);
        assert_int_equal(rw_alerts_active(&f.a), 0);
    }
    assert_int_equal(f.a.raised_total, 0);
    done(&f);
}

/* Hysteresis: one missed update keeps the alert (flag off, same id); it is
 * cleared only after clear_s unseen. */
static void test_hysteresis(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 1.0, 3.0, 25);
    rw_alert_obs o = ob(0, 0, 0.7);
    rw_alerts_update(&f.a, &o, 1, 0);
    rw_alerts_update(&f.a, &o, 1, 1);
    assert_non_null(find_id(&f.a, 1));
    rw_alerts_update(&f.a, NULL, 0, 2); /* one noisy update misses it */
    const rw_alert *al = find_id(&f.a, 1);
    assert_non_null(al);
    assert_false(al->seen);
    rw_alerts_update(&f.a, &o, 1, 3);
    al = find_id(&f.a, 1);
    assert_non_null(al);
    assert_true(al->seen);
    assert_true(al->updates_seen == 3 && al->updates_total == 4);
    /* gone for good: still there 2 s after last seen, cleared at 3 s */
    rw_alerts_update(&f.a, NULL, 0, 4);
    rw_alerts_update(&f.a, NULL, 0, 5);
    assert_int_equal(rw_alerts_active(&f.a), 1);
    rw_alerts_update(&f.a, NULL, 0, 6);
    assert_int_equal(rw_alerts_active(&f.a), 0);
    assert_int_equal(f.a.cleared_total, 1);
    /* it comes back: a new alert with a new id after the persistence */
    rw_alerts_update(&f.a, &o, 1, 7);
    rw_alerts_update(&f.a, &o, 1, 8);
    assert_null(find_id(&f.a, 1));
    assert_non_null(find_id(&f.a, 2));
    done(&f);
}

/* Two rips keep their ids while they move a little and swap order in the
 * observation list; a jump beyond match_dist is another rip. */
static void test_ids_and_matching(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 0.0, 2.0, 25);
    rw_alert_obs o[2] = {ob(0, 0, 0.7), ob(100, 0, 0.8)};
    rw_alerts_update(&f.a, o, 2, 0);
    assert_int_equal(rw_alerts_active(&f.a), 2); /* persist 0: raised at once */
    const rw_alert *a1 = find_id(&f.a, 1), *a2 = find_id(&f.a, 2);
    assert_true(a1->obs.x == 0 && a2->obs.x == 100);
    for (int t = 1; t < 6; t++) {
        rw_alert_obs sw[2] = {ob(100 + 3 * t, 2, 0.8), ob(-2 * t, 1, 0.7)};
        rw_alerts_update(&f.a, sw, 2, t);
        assert_int_equal(rw_alerts_active(&f.a), 2);
        assert_true(find_id(&f.a, 1)->obs.x == -2 * t);
        assert_true(find_id(&f.a, 2)->obs.x == 100 + 3 * t);
    }
    /* rip 1 jumps 40 m (beyond 25): new id 3 at once, id 1 waits to clear */
    rw_alert_obs j[2] = {ob(30, 0, 0.7), ob(115, 2, 0.8)};
    rw_alerts_update(&f.a, j, 2, 6);
    assert_non_null(find_id(&f.a, 3));
    assert_false(find_id(&f.a, 1)->seen);
    assert_true(find_id(&f.a, 2)->seen);
    /* nearest pair first: an observation between two tracks goes to the
     * nearer, the other track misses */
    fixture g;
    make(&g, 8, 4, 0.0, 5.0, 25);
    rw_alert_obs two[2] = {ob(0, 0, 0.7), ob(30, 0, 0.7)};
    rw_alerts_update(&g.a, two, 2, 0);
    rw_alert_obs mid = ob(18, 0, 0.7);
    rw_alerts_update(&g.a, &mid, 1, 1);
    assert_false(find_id(&g.a, 1)->seen);
    assert_true(find_id(&g.a, 2)->seen);
    done(&g);
    done(&f);
}

/* Confidence = L * P * S (rw_alerts.h). */
static void test_confidence(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 2.0, 10.0, 25);
    rw_alert_obs o = ob(0, 0, 0.8);
    rw_alerts_update(&f.a, &o, 1, 0);
    rw_alerts_update(&f.a, &o, 1, 1);
    rw_alerts_update(&f.a, &o, 1, 2);
    const rw_alert *al = find_id(&f.a, 1);
    double L = (0.8 - 1.0 / 3) / (2.0 / 3);
    assert_true(fabs(al->confidence - L * 0.5 * 1.0) < 1e-12); /* age 2 = persist: P = 1/2 */
    rw_alerts_update(&f.a, NULL, 0, 3);
    rw_alerts_update(&f.a, &o, 1, 4);
    al = find_id(&f.a, 1);
    assert_true(fabs(al->confidence - L * 1.0 * 4.0 / 5.0) < 1e-12); /* P = 1, S = 4/5 */
    /* likelihood at chance (1/3) or below: confidence 0 */
    rw_alert_obs low = ob(0, 0, 0.3);
    rw_alerts_update(&f.a, &low, 1, 5);
    assert_true(find_id(&f.a, 1)->confidence == 0);
    done(&f);
}

/* Revisions: bumped when raised and on a significant change only. */
static void test_revisions(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 4, 0.0, 10.0, 25);
    rw_alert_obs o = ob(0, 0, 0.7);
    rw_alerts_update(&f.a, &o, 1, 0);
    assert_int_equal(find_id(&f.a, 1)->rev, 1);
    o.x = 1.0; /* 1 m: below 10 % of 25 m */
    o.area = 530;
    o.mean_l = 0.72;
    o.heading_deg = 95;
    rw_alerts_update(&f.a, &o, 1, 1);
    assert_int_equal(find_id(&f.a, 1)->rev, 1);
    o.area = 600; /* 20 % more than at the last revision */
    rw_alerts_update(&f.a, &o, 1, 2);
    assert_int_equal(find_id(&f.a, 1)->rev, 2);
    o.heading_deg = 110; /* 15 deg from the 95 of the last revision */
    rw_alerts_update(&f.a, &o, 1, 3);
    assert_int_equal(find_id(&f.a, 1)->rev, 3);
    done(&f);
}

/* More alerts than slots: the most confident are listed, in id order. */
static void test_list_limit(void **state)
{
    (void)state;
    fixture f;
    make(&f, 8, 8, 0.0, 10.0, 25);
    rw_alert_obs o[5];
    double means[5] = {0.6, 0.9, 0.5, 0.95, 0.7};
    for (int i = 0; i < 5; i++)
        o[i] = ob(100.0 * i, 0, means[i]);
    rw_alerts_update(&f.a, o, 5, 0);
    const rw_alert *l[3];
    int n = rw_alerts_list(&f.a, l, 3);
    assert_int_equal(n, 3);
    assert_int_equal(l[0]->id, 2);
    assert_int_equal(l[1]->id, 4);
    assert_int_equal(l[2]->id, 5);
    assert_int_equal(rw_alerts_active(&f.a), 5);
    assert_int_equal(rw_alerts_list(&f.a, l, 0), 0);
    done(&f);
}

static void test_bad_input_and_capacity(void **state)
{
    (void)state;
    fixture f;
    make(&f, 2, 2, 0.0, 1.0, 25);
    rw_alert_obs o[4] = {ob(0, 0, 0.7), ob(100, 0, 0.7), ob(200, 0, 0.7), ob(300, 0, 0.7)};
    assert_int_equal(rw_alerts_update(&f.a, o, 1, 5), RW_OK);
    assert_int_equal(rw_alerts_update(&f.a, o, 1, 4), RW_EINVAL); /* time went back */
    assert_int_equal(rw_alerts_update(&f.a, NULL, 1, 6), RW_EINVAL);
    assert_int_equal(rw_alerts_update(&f.a, o, -1, 6), RW_EINVAL);
    assert_int_equal(rw_alerts_update(&f.a, o, 1, NAN), RW_EINVAL);
    /* 4 observations, room for 2 observations and 2 tracks: no overrun */
    assert_int_equal(rw_alerts_update(&f.a, o, 4, 7), RW_OK);
    assert_true(f.a.n <= 2);
    done(&f);
}

/* Local metres against GeographicLib's GeodSolve (1 km north / east of
 * the synthetic beach, printed by `GeodSolve -p 6`). */
static void test_local_xy(void **state)
{
    (void)state;
    double x, y;
    rw_alerts_local_xy(26.793436, -80.031638, 26.80246124226, -80.031638, &x, &y);
    assert_true(fabs(x) < 1e-9 && fabs(y - 1000) < 0.5);
    rw_alerts_local_xy(26.793436, -80.031638, 26.79343564295, -80.02158123984, &x, &y);
    assert_true(fabs(x - 1000) < 0.5 && fabs(y) < 0.5);
    /* across the antimeridian */
    rw_alerts_local_xy(0, 179.9999, 0, -179.9999, &x, &y);
    assert_true(fabs(x - 22.26) < 0.05);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_persistence), cmocka_unit_test(test_noise_never_raises),
        cmocka_unit_test(test_hysteresis),  cmocka_unit_test(test_ids_and_matching),
        cmocka_unit_test(test_confidence),  cmocka_unit_test(test_revisions),
        cmocka_unit_test(test_list_limit),  cmocka_unit_test(test_bad_input_and_capacity),
        cmocka_unit_test(test_local_xy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
