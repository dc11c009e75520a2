/* test_basehub.c - the base station's hub (tools/base/hub.c): alerts of two
 * units on one rip merge into one (their circles within merge_m), and so
 * does a second region of one unit over it; rips 45 m apart stay two; a rip lives while any unit still sees it and then
 * moves to the cleared list; acknowledge (once, unknown keys refused) goes
 * into the state and the history with who; the history's rows of both units
 * share the rip's key; the page's lists stay bounded after thousands of
 * events (memory flat); the state JSON says the link, the stale reason and
 * the alarm. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <sqlite3.h>

#include "base.h"
#include "rw_error.h"
#include "rw_gpkg.h"

static bs_hub g_h;
static char g_dir[256];

static rw_regmap_alert alert(uint16_t id, double lat, double lon, uint32_t area, uint16_t ev)
{
    rw_regmap_alert a;
    memset(&a, 0, sizeof a);
    a.id = id;
    a.flags = RW_AL_FLAG_SEEN | RW_AL_FLAG_GEO;
    a.lat_e7 = (int32_t)lrint(lat * 1e7);
    a.lon_e7 = (int32_t)lrint(lon * 1e7);
    a.area = area;
    a.speed_cms = 55;
    a.heading_dd = 900;
    a.peak_pm = 800;
    a.mean_pm = 600;
    a.conf_pct = 90;
    a.evidence_c = ev;
    a.first_ds = 100;
    a.last_ds = 400;
    a.rev = 1;
    return a;
}

/* metres north of (26.8, -80.0) in degrees */
static double north(double m)
{
    return 26.8 + m / 111195.0;
}

static void start(bs_hub *h, const char *history)
{
    memset(h, 0, sizeof *h);
    bs_hub_add_unit(h, "north", "tcp:127.0.0.1:1");
    bs_hub_add_unit(h, "south", "tcp:127.0.0.1:2");
    bs_hub_opts o = {.history = history, .merge_m = 5, .poll_s = 0.5, .stale_s = 3, .quiet = 1};
    char err[256];
    assert_int_equal(bs_hub_init(h, &o, err, sizeof err), RW_OK);
}

static int setup(void **st)
{
    (void)st;
    snprintf(g_dir, sizeof g_dir, "/tmp/rw-basehub-XXXXXX");
    assert_non_null(mkdtemp(g_dir));
    return 0;
}

static int teardown(void **st)
{
    (void)st;
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

static void test_merge_rule(void **st)
{
    (void)st;
    /* 400 m^2: radius 11.3 m each; centres 40 m apart: 40 - 22.6 = 17.4 <= 20 */
    rw_regmap_alert a = alert(1, north(0), -80.0, 400, 300),
                    b = alert(1, north(40), -80.0, 400, 300);
    assert_true(bs_units_merge(&a, &b, 20));
    b = alert(1, north(45), -80.0, 400, 300); /* 22.4 > 20 */
    assert_false(bs_units_merge(&a, &b, 20));
    /* two rips 45 m apart, 700 m^2 each (radius 14.9 m): 15 m between their circles */
    a = alert(1, north(0), -80.0, 700, 300);
    b = alert(2, north(45), -80.0, 700, 300);
    assert_false(bs_units_merge(&a, &b, 5));
    b.flags &= ~RW_AL_FLAG_GEO; /* no position: never merged */
    b.lat_e7 = a.lat_e7;
    assert_false(bs_units_merge(&a, &b, 20));
    assert_true(fabs(bs_distance_m(26.8, -80.0, north(1000), -80.0) - 1000) < 0.5);
}

static void test_merge_and_clear(void **st)
{
    (void)st;
    char hist[300];
    snprintf(hist, sizeof hist, "%s/h.gpkg", g_dir);
    bs_hub *h = &g_h;
    start(h, hist);
    rw_regmap_alert n1 = alert(3, north(0), -80.0, 400, 300);
    rw_regmap_alert s1 = alert(1, north(10), -80.0, 300, 500);
    rw_regmap_alert s2 = alert(2, north(500), -80.0, 300, 200);
    bs_hub_alerts(h, 0, &n1, 1);
    rw_regmap_alert sb[2] = {s1, s2};
    bs_hub_alerts(h, 1, sb, 2);
    assert_int_equal(h->n_rips, 2); /* s1 joined north's rip, s2 is its own */
    const bs_rip *r = &h->rip[0];
    assert_int_equal(r->nmem, 2);
    assert_string_equal(r->units, "north,south");
    /* the merged view: mean position, largest area, the current of the member with most evidence */
    assert_true(fabs(r->sum.lat_e7 * 1e-7 - north(5)) < 2e-7);
    assert_int_equal(r->sum.area, 400);
    assert_int_equal(r->sum.evidence_c, 500);
    assert_int_equal(h->rip[1].nmem, 1);
    long key = r->key;
    /* a second region of south's overlapping the rip joins it too */
    rw_regmap_alert s3 = alert(4, north(-12), -80.0, 100, 100);
    rw_regmap_alert sc[3] = {s1, s2, s3};
    bs_hub_alerts(h, 1, sc, 3);
    assert_int_equal(h->n_rips, 2);
    assert_int_equal(h->rip[0].nmem, 3);
    assert_string_equal(h->rip[0].units, "north,south");
    bs_hub_alerts(h, 1, sb, 2); /* and leaves it */
    assert_int_equal(h->rip[0].nmem, 2);
    /* north clears: the rip lives on with south */
    bs_hub_alerts(h, 0, NULL, 0);
    assert_int_equal(h->n_rips, 2);
    assert_int_equal(h->n_cleared, 0);
    /* south clears s1: the rip is cleared */
    bs_hub_alerts(h, 1, &s2, 1);
    assert_int_equal(h->n_rips, 1);
    assert_int_equal(h->n_cleared, 1);
    assert_int_equal(h->cleared[0].key, key);
    assert_true(h->cleared[0].cleared > 0);
    bs_hub_close(h);
    /* the history: both units' rows of that rip share its key */
    sqlite3 *db;
    assert_int_equal(sqlite3_open(hist, &db), SQLITE_OK);
    sqlite3_stmt *q;
    assert_int_equal(sqlite3_prepare_v2(db,
                                        "SELECT count(*), count(DISTINCT unit) FROM rip_events"
                                        " WHERE rip = 'R1'",
                                        -1, &q, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(q), SQLITE_ROW);
    assert_int_equal(sqlite3_column_int(q, 0), 6); /* raised x3, cleared x3 */
    assert_int_equal(sqlite3_column_int(q, 1), 2);
    sqlite3_finalize(q);
    sqlite3_close(db);
}

static void test_ack(void **st)
{
    (void)st;
    char hist[300];
    snprintf(hist, sizeof hist, "%s/ack.gpkg", g_dir);
    bs_hub *h = &g_h;
    start(h, hist);
    rw_regmap_alert a = alert(7, north(0), -80.0, 400, 300);
    bs_hub_alerts(h, 0, &a, 1);
    size_t len;
    char *js = bs_hub_state_json(h, &len);
    assert_non_null(strstr(js, "\"alarm\": true"));
    assert_non_null(strstr(js, "\"acknowledged\": null"));
    free(js);
    long key = h->rip[0].key;
    assert_int_equal(bs_hub_ack(h, key + 1, "someone"), RW_EINVAL);
    assert_int_equal(bs_hub_ack(h, key, "J. \"Rivera\""), 0);
    assert_int_equal(bs_hub_ack(h, key, "other"), 1); /* once */
    js = bs_hub_state_json(h, &len);
    assert_non_null(strstr(js, "\"alarm\": false"));
    assert_non_null(strstr(js, "\"acknowledged\": {\"by\": \"J. \\\"Rivera\\\"\""));
    free(js);
    js = bs_hub_lists_json(h, &len);
    assert_non_null(strstr(js, "\"event\": \"acknowledged\""));
    assert_non_null(strstr(js, "\"event\": \"raised\""));
    free(js);
    bs_hub_close(h);
    sqlite3 *db;
    assert_int_equal(sqlite3_open(hist, &db), SQLITE_OK);
    sqlite3_stmt *q;
    assert_int_equal(sqlite3_prepare_v2(db,
                                        "SELECT unit, alert_id, acknowledged_by FROM rip_events"
                                        " WHERE event = 'acknowledged'",
                                        -1, &q, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(q), SQLITE_ROW);
    assert_string_equal((const char *)sqlite3_column_text(q, 0), "north");
    assert_int_equal(sqlite3_column_int(q, 1), 7);
    assert_string_equal((const char *)sqlite3_column_text(q, 2), "J. \"Rivera\"");
    assert_int_equal(sqlite3_step(q), SQLITE_DONE);
    sqlite3_finalize(q);
    sqlite3_close(db);
}

static void test_bounded(void **st)
{
    (void)st;
    bs_hub *h = &g_h;
    start(h, NULL);
    size_t len, first = 0;
    for (int i = 0; i < 3000; i++) {
        rw_regmap_alert a = alert((uint16_t)(1 + i % 60000), north(i % 7 * 300), -80.0, 400, 300);
        bs_hub_alerts(h, i % 2, &a, 1);
        bs_hub_alerts(h, i % 2, NULL, 0);
        if (i == 600) {
            char *js = bs_hub_lists_json(h, &first);
            free(js);
        }
    }
    assert_int_equal(h->n_ev, BS_MAX_EVENTS); /* raised and cleared: changes are not listed */
    assert_int_equal(h->n_cleared, BS_MAX_CLEARED);
    assert_int_equal(h->n_rips, 0);
    char *js = bs_hub_lists_json(h, &len);
    free(js);
    /* the lists are as long after 6000 events as after 800 (within digits) */
    assert_true(len < first + first / 20 && len > first - first / 20);
    /* every slot of both units, far apart: as many rips, none lost */
    rw_regmap_alert full[RW_REGMAP_MAX_ALERTS];
    for (int u = 0; u < 2; u++) {
        for (int i = 0; i < RW_REGMAP_MAX_ALERTS; i++)
            full[i] = alert((uint16_t)(i + 1), north((u * 40 + i) * 1000.0), -80.0, 400, 300);
        bs_hub_alerts(h, u, full, RW_REGMAP_MAX_ALERTS);
    }
    assert_int_equal(h->n_rips, 2 * RW_REGMAP_MAX_ALERTS);
    assert_true(BS_MAX_RIPS >= BS_MAX_UNITS * RW_REGMAP_MAX_ALERTS);
    bs_hub_close(h);
}

static void test_state_json(void **st)
{
    (void)st;
    bs_hub *h = &g_h;
    start(h, NULL);
    size_t len;
    char *js = bs_hub_state_json(h, &len);
    assert_non_null(strstr(js, "\"link\": \"connecting\""));
    assert_non_null(strstr(js, "\"stale_reason\": \"no answer from the unit yet\""));
    free(js);
    rw_regmap_snapshot s;
    memset(&s, 0, sizeof s);
    s.state = RW_STATE_RUNNING;
    s.frames = 10;
    rw_regmap_link lk = {0};
    bs_hub_status(h, 0, &s, &lk);
    bs_hub_link(h, 1, BS_LINK_DOWN, "link lost (Connection refused); reconnecting");
    js = bs_hub_state_json(h, &len);
    assert_non_null(
        strstr(js, "\"name\": \"north\", \"port\": \"tcp:127.0.0.1:1\", \"link\": \"ok\""));
    assert_non_null(strstr(js, "\"link\": \"down\""));
    assert_non_null(strstr(js, "\"frames\": 10"));
    assert_non_null(strstr(js, "\"stale\": false"));
    free(js);
    s.state = RW_STATE_FINISHED;
    bs_hub_status(h, 0, &s, &lk);
    js = bs_hub_state_json(h, &len);
    assert_non_null(strstr(js, "\"stale_reason\": \"ripwatch is finished (final state held)\""));
    free(js);
    /* the server counts bad frames from us: noisy */
    lk.bad = 3;
    s.state = RW_STATE_RUNNING;
    bs_hub_status(h, 0, &s, &lk);
    assert_int_equal(h->unit[0].link, BS_LINK_NOISY);
    bs_hub_close(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_merge_rule), cmocka_unit_test(test_merge_and_clear),
        cmocka_unit_test(test_ack),        cmocka_unit_test(test_bounded),
        cmocka_unit_test(test_state_json),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
