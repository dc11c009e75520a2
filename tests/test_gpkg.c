/* test_gpkg.c - the GeoPackage history (platform/rw_gpkg.c), read back with
 * libsqlite3 itself: the GeoPackage ids (application_id 'GPKG', user_version
 * 10300), the three required spatial reference systems, the layer's row in
 * gpkg_contents and gpkg_geometry_columns with its bounds, the geometry
 * blob of a known point byte by byte, NULL geometry without a position,
 * reopening and appending, a file locked by another writer (retried, then
 * one line naming it, then written once free), refusing a SQLite file that is not a GeoPackage,
 * a GeoPackage of another schema and a text file with one line naming the
 * file, and the GeoJSON export and daily report of known events, text for
 * text. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <sqlite3.h>

#include "rw_error.h"
#include "rw_file.h"
#include "rw_gpkg.h"

static char g_dir[256];

static const char *tmp(const char *name)
{
    static char path[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(path[k], sizeof path[k], "%s/%s", g_dir, name);
    return path[k];
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/rw_gpkg_XXXXXX");
    return mkdtemp(g_dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* The known events: alert 1 raised, changed and cleared, alert 2 raised
 * without a position, alert 3 raised the next day. */
static const rw_gpkg_event EV[] = {
    {"2026-12-24T10:00:00Z", "raised", "tower3", 1, 1, 26.7934512, -80.0312345, 706, 0.45, 0.05,
     92.5, 0.9, 0.6, 0.8, 2.5, 10, 20, "R1", NULL},
    {"2026-12-24T10:05:00Z", "changed", "tower3", 1, 1, 26.7935, -80.0311, 812, 0.6, 0.04, 95, 0.95,
     0.65, 0.85, 3, 10, 320, "R1", NULL},
    {"2026-12-24T10:07:30Z", "raised", "tower3", 2, 0, 0, 0, 0, 0.3, 0, 180, 0.7, 0.5, 0.6, 1.25,
     400, 410, "R2", NULL},
    {"2026-12-24T10:20:00Z", "cleared", "tower3", 1, 1, 26.7935, -80.0311, 812, 0.6, 0.04, 95, 0.95,
     0.65, 0.85, 3, 10, 1190, "R1", NULL},
    {"2026-12-25T08:00:00Z", "raised", "tower3", 3, 1, 26.79, -80.03, 500, 0.5, 0.1, 90, 0.8, 0.55,
     0.7, 2, 5, 15, "R3", NULL},
};

static void write_events(const char *path, int from, int to)
{
    rw_gpkg *g;
    char err[512] = "";
    assert_int_equal(rw_gpkg_open(path, &g, err, sizeof err), RW_OK);
    for (int i = from; i < to; i++)
        assert_int_equal(rw_gpkg_append(g, &EV[i], err, sizeof err), RW_OK);
    rw_gpkg_close(g);
}

static sqlite3 *ro(const char *path)
{
    sqlite3 *db;
    assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    return db;
}

static long long q_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *st;
    assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW);
    long long v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return v;
}

static void test_schema(void **state)
{
    (void)state;
    const char *p = tmp("schema.gpkg");
    write_events(p, 0, 4);
    sqlite3 *db = ro(p);
    assert_int_equal(q_int(db, "PRAGMA application_id"), 0x47504B47);
    assert_int_equal(q_int(db, "PRAGMA user_version"), 10300);
    assert_int_equal(q_int(db, "SELECT count(*) FROM gpkg_spatial_ref_sys"), 3);
    assert_int_equal(q_int(db, "SELECT count(*) FROM gpkg_spatial_ref_sys WHERE srs_id = -1 AND"
                               " organization = 'NONE' AND organization_coordsys_id = -1 AND"
                               " definition = 'undefined'"),
                     1);
    assert_int_equal(q_int(db, "SELECT count(*) FROM gpkg_spatial_ref_sys WHERE srs_id = 0 AND"
                               " organization = 'NONE' AND organization_coordsys_id = 0 AND"
                               " definition = 'undefined'"),
                     1);
    assert_int_equal(q_int(db,
                           "SELECT count(*) FROM gpkg_spatial_ref_sys WHERE srs_id = 4326 AND"
                           " organization = 'EPSG' AND organization_coordsys_id = 4326 AND"
                           " definition LIKE 'GEOGCS[\"WGS 84\"%AUTHORITY[\"EPSG\",\"4326\"]]'"),
                     1);
    assert_int_equal(q_int(db, "SELECT count(*) FROM gpkg_geometry_columns WHERE table_name ="
                               " 'rip_events' AND column_name = 'geom' AND geometry_type_name ="
                               " 'POINT' AND srs_id = 4326 AND z = 0 AND m = 0"),
                     1);
    sqlite3_stmt *st;
    assert_int_equal(sqlite3_prepare_v2(db,
                                        "SELECT data_type, srs_id, min_x, min_y, max_x, max_y,"
                                        " last_change FROM gpkg_contents WHERE table_name ="
                                        " 'rip_events'",
                                        -1, &st, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW);
    assert_string_equal((const char *)sqlite3_column_text(st, 0), "features");
    assert_int_equal(sqlite3_column_int(st, 1), 4326);
    assert_true(sqlite3_column_double(st, 2) == -80.0312345);
    assert_true(sqlite3_column_double(st, 3) == 26.7934512);
    assert_true(sqlite3_column_double(st, 4) == -80.0311);
    assert_true(sqlite3_column_double(st, 5) == 26.7935);
    assert_int_equal(strlen((const char *)sqlite3_column_text(st, 6)), 24); /* ...T..:..:..sssZ */
    sqlite3_finalize(st);
    /* the geometry column is declared with its geometry type (requirement 25) */
    assert_int_equal(q_int(db, "SELECT count(*) FROM pragma_table_info('rip_events') WHERE"
                               " name = 'geom' AND type = 'POINT'"),
                     1);
    assert_int_equal(q_int(db, "SELECT count(*) FROM pragma_integrity_check WHERE"
                               " integrity_check = 'ok'"),
                     1);
    sqlite3_close(db);
}

static void le_double(const uint8_t *p, double want)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--)
        v = v << 8 | p[i];
    double d;
    memcpy(&d, &v, sizeof d);
    assert_true(d == want);
}

static void test_geometry(void **state)
{
    (void)state;
    const char *p = tmp("geom.gpkg");
    write_events(p, 0, 3);
    sqlite3 *db = ro(p);
    sqlite3_stmt *st;
    assert_int_equal(sqlite3_prepare_v2(db,
                                        "SELECT geom, lat, lon, area_m2, time_utc, event, unit,"
                                        " alert_id, speed_m_s, confidence FROM rip_events"
                                        " ORDER BY fid",
                                        -1, &st, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW);
    assert_int_equal(sqlite3_column_bytes(st, 0), RW_GPKG_POINT_BLOB);
    const uint8_t *b = sqlite3_column_blob(st, 0);
    const uint8_t head[] = {'G', 'P', 0, 0x03, 0xe6, 0x10, 0, 0}; /* srs 4326 = 0x10e6 */
    assert_memory_equal(b, head, sizeof head);
    le_double(b + 8, -80.0312345); /* minx */
    le_double(b + 16, -80.0312345);
    le_double(b + 24, 26.7934512); /* miny */
    le_double(b + 32, 26.7934512);
    const uint8_t wkb[] = {1, 1, 0, 0, 0};
    assert_memory_equal(b + 40, wkb, sizeof wkb);
    le_double(b + 45, -80.0312345); /* x = lon */
    le_double(b + 53, 26.7934512);  /* y = lat */
    uint8_t mine[RW_GPKG_POINT_BLOB];
    rw_gpkg_point_blob(26.7934512, -80.0312345, mine);
    assert_memory_equal(b, mine, sizeof mine);
    assert_true(sqlite3_column_double(st, 1) == 26.7934512);
    assert_true(sqlite3_column_double(st, 2) == -80.0312345);
    assert_true(sqlite3_column_double(st, 3) == 706);
    assert_string_equal((const char *)sqlite3_column_text(st, 4), "2026-12-24T10:00:00Z");
    assert_string_equal((const char *)sqlite3_column_text(st, 5), "raised");
    assert_string_equal((const char *)sqlite3_column_text(st, 6), "tower3");
    assert_int_equal(sqlite3_column_int(st, 7), 1);
    assert_true(sqlite3_column_double(st, 8) == 0.45);
    assert_true(sqlite3_column_double(st, 9) == 0.8);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW); /* alert 2: no position */
    for (int i = 0; i < 4; i++)
        assert_int_equal(sqlite3_column_type(st, i), SQLITE_NULL);
    assert_int_equal(sqlite3_column_int(st, 7), 2);
    assert_int_equal(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    sqlite3_close(db);
}

static void test_reopen_append(void **state)
{
    (void)state;
    const char *p = tmp("append.gpkg");
    write_events(p, 0, 2);
    write_events(p, 2, 5);
    sqlite3 *db = ro(p);
    assert_int_equal(q_int(db, "SELECT count(*) FROM rip_events"), 5);
    assert_int_equal(q_int(db, "SELECT count(*) FROM gpkg_spatial_ref_sys"), 3);
    assert_int_equal(q_int(db, "SELECT max(fid) FROM rip_events"), 5);
    assert_int_equal(q_int(db, "SELECT alert_id FROM rip_events WHERE fid = 5"), 3);
    sqlite3_close(db);
}

static void test_locked(void **state)
{
    (void)state;
    const char *p = tmp("locked.gpkg");
    rw_gpkg *g;
    char err[512] = "";
    assert_int_equal(rw_gpkg_open(p, &g, err, sizeof err), RW_OK);
    sqlite3 *other;
    assert_int_equal(sqlite3_open(p, &other), SQLITE_OK);
    assert_int_equal(sqlite3_exec(other, "BEGIN EXCLUSIVE", NULL, NULL, NULL), SQLITE_OK);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    assert_int_equal(rw_gpkg_append(g, &EV[0], err, sizeof err), RW_EIO);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double waited = (double)(t1.tv_sec - t0.tv_sec) + (t1.tv_nsec - t0.tv_nsec) * 1e-9;
    assert_true(waited >= 1.0 && waited < 5.0); /* retried, bounded */
    assert_non_null(strstr(err, p));
    assert_non_null(strstr(err, "locked"));
    assert_null(strchr(err, '\n'));
    assert_int_equal(sqlite3_exec(other, "COMMIT", NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(other);
    assert_int_equal(rw_gpkg_append(g, &EV[0], err, sizeof err), RW_OK);
    rw_gpkg_close(g);
    sqlite3 *db = ro(p);
    assert_int_equal(q_int(db, "SELECT count(*) FROM rip_events"), 1);
    sqlite3_close(db);
}

/* rw_gpkg_open must refuse path with RW_EFORMAT and one line that names it
 * and contains want. */
static void refused(const char *path, const char *want)
{
    rw_gpkg *g = (rw_gpkg *)1;
    char err[512] = "";
    assert_int_equal(rw_gpkg_open(path, &g, err, sizeof err), RW_EFORMAT);
    assert_null(g);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, want));
    assert_null(strchr(err, '\n'));
    /* the readers refuse it too */
    assert_int_equal(rw_gpkg_daily_report(path, "2026-12-24", tmp("r.csv"), err, sizeof err),
                     RW_EFORMAT);
    assert_non_null(strstr(err, path));
}

static void test_refuse(void **state)
{
    (void)state;
    const char *plain = tmp("plain.sqlite");
    sqlite3 *db;
    assert_int_equal(sqlite3_open(plain, &db), SQLITE_OK);
    assert_int_equal(
        sqlite3_exec(db, "CREATE TABLE t (x); INSERT INTO t VALUES (1);", NULL, NULL, NULL),
        SQLITE_OK);
    sqlite3_close(db);
    refused(plain, "not a GeoPackage (application_id 0x00000000");

    const char *other = tmp("other.gpkg");
    assert_int_equal(sqlite3_open(other, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db,
                                  "PRAGMA application_id = 0x47504B47; CREATE TABLE rip_events"
                                  " (fid INTEGER PRIMARY KEY, geom BLOB);",
                                  NULL, NULL, NULL),
                     SQLITE_OK);
    sqlite3_close(db);
    refused(other, "not a ripwatch history");

    const char *text = tmp("notes.gpkg");
    const char words[] = "these are a lifeguard's notes, not a database\n"
                         "second line of them, long enough to be more than a header\n";
    assert_int_equal(rw_file_write_atomic(text, words, sizeof words - 1), RW_OK);
    refused(text, "not a GeoPackage: file is not a database");

    /* and nothing was written to them */
    char *back;
    size_t len;
    assert_int_equal(rw_file_read_all(text, 1 << 16, &back, &len), RW_OK);
    assert_string_equal(back, words);
    free(back);
}

static char *slurp(const char *path)
{
    char *s;
    size_t len;
    assert_int_equal(rw_file_read_all(path, 1 << 20, &s, &len), RW_OK);
    return s;
}

static void test_export(void **state)
{
    (void)state;
    const char *p = tmp("export.gpkg");
    write_events(p, 0, 5);
    char err[512] = "";
    const char *out = tmp("day.geojson");
    assert_int_equal(rw_gpkg_export_geojson(p, "2026-12-24T00:00:00Z", "2026-12-25T00:00:00Z", out,
                                            err, sizeof err),
                     RW_OK);
    char *s = slurp(out);
    const char *want =
        "{\"type\": \"FeatureCollection\",\n"
        " \"features\": [\n"
        "  {\"type\": \"Feature\", \"id\": 1, \"geometry\": {\"type\": \"Point\", \"coordinates\":"
        " [-80.0312345, 26.7934512]}, \"properties\": {\"time_utc\": \"2026-12-24T10:00:00Z\","
        " \"event\": \"raised\", \"unit\": \"tower3\", \"alert_id\": 1, \"area_m2\": 706,"
        " \"speed_m_s\": 0.45, \"speed_sigma_m_s\": 0.05, \"heading_deg\": 92.5,"
        " \"likelihood_peak\": 0.9, \"likelihood_mean\": 0.6, \"confidence\": 0.8,"
        " \"evidence\": 2.5, \"first_seen_s\": 10, \"last_seen_s\": 20,"
        " \"rip\": \"R1\", \"acknowledged_by\": null}},\n"
        "  {\"type\": \"Feature\", \"id\": 2, \"geometry\": {\"type\": \"Point\", \"coordinates\":"
        " [-80.0311000, 26.7935000]}, \"properties\": {\"time_utc\": \"2026-12-24T10:05:00Z\","
        " \"event\": \"changed\", \"unit\": \"tower3\", \"alert_id\": 1, \"area_m2\": 812,"
        " \"speed_m_s\": 0.6, \"speed_sigma_m_s\": 0.04, \"heading_deg\": 95,"
        " \"likelihood_peak\": 0.95, \"likelihood_mean\": 0.65, \"confidence\": 0.85,"
        " \"evidence\": 3, \"first_seen_s\": 10, \"last_seen_s\": 320,"
        " \"rip\": \"R1\", \"acknowledged_by\": null}},\n"
        "  {\"type\": \"Feature\", \"id\": 3, \"geometry\": null, \"properties\": {\"time_utc\":"
        " \"2026-12-24T10:07:30Z\", \"event\": \"raised\", \"unit\": \"tower3\", \"alert_id\": 2,"
        " \"area_m2\": null, \"speed_m_s\": 0.3, \"speed_sigma_m_s\": 0, \"heading_deg\": 180,"
        " \"likelihood_peak\": 0.7, \"likelihood_mean\": 0.5, \"confidence\": 0.6,"
        " \"evidence\": 1.25, \"first_seen_s\": 400, \"last_seen_s\": 410,"
        " \"rip\": \"R2\", \"acknowledged_by\": null}},\n"
        "  {\"type\": \"Feature\", \"id\": 4, \"geometry\": {\"type\": \"Point\", \"coordinates\":"
        " [-80.0311000, 26.7935000]}, \"properties\": {\"time_utc\": \"2026-12-24T10:20:00Z\","
        " \"event\": \"cleared\", \"unit\": \"tower3\", \"alert_id\": 1, \"area_m2\": 812,"
        " \"speed_m_s\": 0.6, \"speed_sigma_m_s\": 0.04, \"heading_deg\": 95,"
        " \"likelihood_peak\": 0.95, \"likelihood_mean\": 0.65, \"confidence\": 0.85,"
        " \"evidence\": 3, \"first_seen_s\": 10, \"last_seen_s\": 1190,"
        " \"rip\": \"R1\", \"acknowledged_by\": null}}\n"
        " ]}\n";
    assert_string_equal(s, want);
    free(s);
    /* an empty range is an empty collection */
    assert_int_equal(rw_gpkg_export_geojson(p, "2027-01-01T00:00:00Z", "2027-01-02T00:00:00Z", out,
                                            err, sizeof err),
                     RW_OK);
    s = slurp(out);
    assert_string_equal(s, "{\"type\": \"FeatureCollection\",\n \"features\": []}\n");
    free(s);
    assert_int_equal(
        rw_gpkg_export_geojson(p, "2026-12-24", "2026-12-25T00:00:00Z", out, err, sizeof err),
        RW_EINVAL);
    assert_non_null(strstr(err, "'2026-12-24'"));
    assert_int_equal(rw_gpkg_export_geojson(tmp("missing.gpkg"), "2026-12-24T00:00:00Z",
                                            "2026-12-25T00:00:00Z", out, err, sizeof err) < 0,
                     1);
    assert_non_null(strstr(err, "missing.gpkg"));
}

static void test_daily_report(void **state)
{
    (void)state;
    const char *p = tmp("report.gpkg");
    write_events(p, 0, 5);
    char err[512] = "";
    const char *out = tmp("day.csv");
    const char *head = "date,unit,rips_seen,max_speed_m_s,first_raised_utc,last_cleared_utc,"
                       "total_minutes_active,rescues,surf_height,water_attendance,comments,"
                       "reported_by\n";
    char want[1024];
    assert_int_equal(rw_gpkg_daily_report(p, "2026-12-24", out, err, sizeof err), RW_OK);
    char *s = slurp(out);
    snprintf(want, sizeof want,
             "%s2026-12-24,tower3,2,0.60,2026-12-24T10:00:00Z,2026-12-24T10:20:00Z,20.0,,,,,\n",
             head);
    assert_string_equal(s, want);
    free(s);
    assert_int_equal(rw_gpkg_daily_report(p, "2026-12-25", out, err, sizeof err), RW_OK);
    s = slurp(out);
    snprintf(want, sizeof want, "%s2026-12-25,tower3,1,0.50,2026-12-25T08:00:00Z,,0.0,,,,,\n",
             head);
    assert_string_equal(s, want);
    free(s);
    assert_int_equal(rw_gpkg_daily_report(p, "2026-12-26", out, err, sizeof err), RW_OK);
    s = slurp(out);
    snprintf(want, sizeof want, "%s2026-12-26,,0,,,,0.0,,,,,\n", head);
    assert_string_equal(s, want);
    free(s);
    assert_int_equal(rw_gpkg_daily_report(p, "24/12/2026", out, err, sizeof err), RW_EINVAL);
    assert_non_null(strstr(err, "'24/12/2026'"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_schema),        cmocka_unit_test(test_geometry),
        cmocka_unit_test(test_reopen_append), cmocka_unit_test(test_locked),
        cmocka_unit_test(test_refuse),        cmocka_unit_test(test_export),
        cmocka_unit_test(test_daily_report),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
