/* rw_gpkg.c - the alert history in an OGC GeoPackage 1.3 (rw_gpkg.h).
 *
 * Durability: journal_mode=DELETE with synchronous=FULL. Each event is one
 * BEGIN IMMEDIATE ... COMMIT; the rollback journal is synced before the
 * database is written and the database is synced before the journal is
 * deleted, so a power cut leaves either the file with the event or the file
 * without it (the next opener rolls back the hot journal), never a torn one.
 * DELETE rather than WAL because the history is a file people copy off the
 * base station: in WAL mode committed events can sit in FILE-wal beside it
 * until a checkpoint, and a copy of the .gpkg alone would miss them (the
 * GeoPackage standard asks for non-WAL files when they are exchanged). */
#include "rw_gpkg.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <sqlite3.h>

#include "rw_error.h"
#include "rw_file.h"

#define GPKG_APP_ID 0x47504B47
#define GPKG_USER_VERSION 10300
#define BUSY_MS 500 /* sqlite3_busy_timeout per attempt: at most 1.5 s in all */
#define BUSY_TRIES 3

struct rw_gpkg {
    sqlite3 *db;
    sqlite3_stmt *ins, *bounds;
    char path[4096];
};

static const char *const COLUMNS[] = {"fid",
                                      "geom",
                                      "time_utc",
                                      "event",
                                      "unit",
                                      "alert_id",
                                      "lat",
                                      "lon",
                                      "area_m2",
                                      "speed_m_s",
                                      "speed_sigma_m_s",
                                      "heading_deg",
                                      "likelihood_peak",
                                      "likelihood_mean",
                                      "confidence",
                                      "evidence",
                                      "first_seen_s",
                                      "last_seen_s",
                                      "rip",
                                      "acknowledged_by"};
#define NCOL (int)(sizeof COLUMNS / sizeof COLUMNS[0])

static const char WGS84_WKT[] =
    "GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,"
    "AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,"
    "AUTHORITY[\"EPSG\",\"8901\"]],UNIT[\"degree\",0.0174532925199433,"
    "AUTHORITY[\"EPSG\",\"9122\"]],AUTHORITY[\"EPSG\",\"4326\"]]";

static const char SCHEMA[] =
    "CREATE TABLE gpkg_spatial_ref_sys (srs_name TEXT NOT NULL, srs_id INTEGER PRIMARY KEY,"
    " organization TEXT NOT NULL, organization_coordsys_id INTEGER NOT NULL,"
    " definition TEXT NOT NULL, description TEXT);"
    "CREATE TABLE gpkg_contents (table_name TEXT NOT NULL PRIMARY KEY, data_type TEXT NOT NULL,"
    " identifier TEXT UNIQUE, description TEXT DEFAULT '', last_change DATETIME NOT NULL"
    " DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')), min_x DOUBLE, min_y DOUBLE,"
    " max_x DOUBLE, max_y DOUBLE, srs_id INTEGER,"
    " CONSTRAINT fk_gc_r_srs_id FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys(srs_id));"
    "CREATE TABLE gpkg_geometry_columns (table_name TEXT NOT NULL, column_name TEXT NOT NULL,"
    " geometry_type_name TEXT NOT NULL, srs_id INTEGER NOT NULL, z TINYINT NOT NULL,"
    " m TINYINT NOT NULL, CONSTRAINT pk_geom_cols PRIMARY KEY (table_name, column_name),"
    " CONSTRAINT uk_gc_table_name UNIQUE (table_name),"
    " CONSTRAINT fk_gc_tn FOREIGN KEY (table_name) REFERENCES gpkg_contents(table_name),"
    " CONSTRAINT fk_gc_srs FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys (srs_id));"
    "CREATE TABLE rip_events (fid INTEGER PRIMARY KEY AUTOINCREMENT, geom POINT,"
    " time_utc TEXT NOT NULL, event TEXT NOT NULL, unit TEXT, alert_id INTEGER, lat REAL,"
    " lon REAL, area_m2 REAL, speed_m_s REAL, speed_sigma_m_s REAL, heading_deg REAL,"
    " likelihood_peak REAL, likelihood_mean REAL, confidence REAL, evidence REAL,"
    " first_seen_s REAL, last_seen_s REAL, rip TEXT, acknowledged_by TEXT);"
    "INSERT INTO gpkg_spatial_ref_sys VALUES ('Undefined cartesian SRS', -1, 'NONE', -1,"
    " 'undefined', 'undefined cartesian coordinate reference system');"
    "INSERT INTO gpkg_spatial_ref_sys VALUES ('Undefined geographic SRS', 0, 'NONE', 0,"
    " 'undefined', 'undefined geographic coordinate reference system');"
    "INSERT INTO gpkg_contents (table_name, data_type, identifier, description, srs_id)"
    " VALUES ('rip_events', 'features', 'rip_events', 'ripwatch rip-current alert events',"
    " 4326);"
    "INSERT INTO gpkg_geometry_columns VALUES ('rip_events', 'geom', 'POINT', 4326, 0, 0);";

static int db_fail(const char *path, sqlite3 *db, int rc, const char *what, char *err,
                   size_t errlen)
{
    rw_errf(err, errlen, "%s: %s: %s", path, what, db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
    int prim = rc & 0xff;
    return prim == SQLITE_NOTADB || prim == SQLITE_CORRUPT ? RW_EFORMAT : RW_EIO;
}

/* Run sql, retrying while the database is busy or locked. */
static int exec_retry(sqlite3 *db, const char *sql)
{
    int rc = SQLITE_OK;
    for (int i = 0; i < BUSY_TRIES; i++) {
        rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
        if ((rc & 0xff) != SQLITE_BUSY && (rc & 0xff) != SQLITE_LOCKED)
            break;
    }
    return rc;
}

static long long pragma_int(sqlite3 *db, const char *sql, int *rc)
{
    sqlite3_stmt *st;
    long long v = 0;
    *rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);
    if (*rc != SQLITE_OK)
        return 0;
    *rc = sqlite3_step(st);
    if (*rc == SQLITE_ROW) {
        v = sqlite3_column_int64(st, 0);
        *rc = SQLITE_OK;
    }
    sqlite3_finalize(st);
    return v;
}

/* The existing file's schema: the GeoPackage's ids, rip_events' columns in
 * order and its geometry column. */
static int check_schema(const char *path, sqlite3 *db, int writable, int *old, char *err,
                        size_t errlen)
{
    int rc;
    long long app = pragma_int(db, "PRAGMA application_id", &rc);
    if (rc != SQLITE_OK)
        return db_fail(path, db, rc, "not a GeoPackage", err, errlen);
    if (app != GPKG_APP_ID) {
        rw_errf(err, errlen, "%s: not a GeoPackage (application_id 0x%08llx, not 'GPKG')", path,
                (unsigned long long)app & 0xffffffffu);
        return RW_EFORMAT;
    }
    sqlite3_stmt *st;
    rc = sqlite3_prepare_v2(db, "PRAGMA table_info(rip_events)", -1, &st, NULL);
    if (rc != SQLITE_OK)
        return db_fail(path, db, rc, "cannot read the schema", err, errlen);
    int n = 0, same = 1;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *name = (const char *)sqlite3_column_text(st, 1);
        same &= n < NCOL && name && strcmp(name, COLUMNS[n]) == 0;
        n++;
    }
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE)
        return db_fail(path, db, rc, "cannot read the schema", err, errlen);
    long long geo = pragma_int(db,
                               "SELECT count(*) FROM gpkg_geometry_columns WHERE table_name ="
                               " 'rip_events' AND column_name = 'geom' AND geometry_type_name ="
                               " 'POINT' AND srs_id = 4326",
                               &rc);
    *old = 0;
    if (same && n == NCOL - 2 && rc == SQLITE_OK && geo == 1) {
        /* a history from before the merged rips and acknowledgements: a
         * writer adds the two columns (its rows keep NULL in them) in one
         * transaction; a reader sees them as NULL (open_history) */
        *old = 1;
        if (!writable)
            return RW_OK;
        rc = exec_retry(db, "BEGIN IMMEDIATE; ALTER TABLE rip_events ADD COLUMN rip TEXT;"
                            " ALTER TABLE rip_events ADD COLUMN acknowledged_by TEXT; COMMIT;");
        if (rc != SQLITE_OK) {
            int r = db_fail(path, db, rc, "cannot add the rip and acknowledged_by columns", err,
                            errlen);
            sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
            return r;
        }
        *old = 0;
        return RW_OK;
    }
    if (!same || n != NCOL || rc != SQLITE_OK || geo != 1) {
        rw_errf(err, errlen,
                "%s: a GeoPackage, but not a ripwatch history (no rip_events table of %d columns"
                " with a POINT geometry in srs 4326)",
                path, NCOL);
        return RW_EFORMAT;
    }
    return RW_OK;
}

static int create_schema(const char *path, sqlite3 *db, char *err, size_t errlen)
{
    char *sql = sqlite3_mprintf("BEGIN IMMEDIATE; PRAGMA application_id = %d;"
                                " PRAGMA user_version = %d; %s"
                                " INSERT INTO gpkg_spatial_ref_sys VALUES ('WGS 84 geodetic', 4326,"
                                " 'EPSG', 4326, %Q, 'longitude/latitude coordinates in decimal"
                                " degrees on the WGS 84 spheroid'); COMMIT;",
                                GPKG_APP_ID, GPKG_USER_VERSION, SCHEMA, WGS84_WKT);
    if (!sql) {
        rw_errf(err, errlen, "%s: out of memory", path);
        return RW_ENOMEM;
    }
    int rc = exec_retry(db, sql);
    sqlite3_free(sql);
    if (rc != SQLITE_OK) {
        int r = db_fail(path, db, rc, "cannot create the GeoPackage", err, errlen);
        sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
        return r;
    }
    return RW_OK;
}

static int open_db(const char *path, int flags, sqlite3 **db, char *err, size_t errlen)
{
    int rc = sqlite3_open_v2(path, db, flags, NULL);
    if (rc != SQLITE_OK) {
        int r = db_fail(path, *db, rc, "cannot open", err, errlen);
        sqlite3_close(*db);
        *db = NULL;
        return r;
    }
    sqlite3_busy_timeout(*db, BUSY_MS);
    return RW_OK;
}

long rw_gpkg_max_rip(rw_gpkg *g)
{
    int rc;
    long long v = pragma_int(g->db,
                             "SELECT coalesce(max(CAST(substr(rip, 2) AS INTEGER)), 0) FROM"
                             " rip_events WHERE rip GLOB 'R[0-9]*'",
                             &rc);
    return rc == SQLITE_OK && v > 0 ? (long)v : 0;
}

void rw_gpkg_close(rw_gpkg *g)
{
    if (!g)
        return;
    sqlite3_finalize(g->ins);
    sqlite3_finalize(g->bounds);
    sqlite3_close(g->db);
    free(g);
}

int rw_gpkg_open(const char *path, rw_gpkg **out, char *err, size_t errlen)
{
    *out = NULL;
    struct stat sb;
    int fresh = stat(path, &sb) != 0 || sb.st_size == 0;
    rw_gpkg *g = calloc(1, sizeof *g);
    if (!g) {
        rw_errf(err, errlen, "%s: out of memory", path);
        return RW_ENOMEM;
    }
    snprintf(g->path, sizeof g->path, "%s", path);
    int r = open_db(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, &g->db, err, errlen);
    if (r != RW_OK) {
        free(g);
        return r;
    }
    /* the journal mode first: it is also the first read of the file, so a
     * text file fails here as "file is not a database" */
    int rc = exec_retry(g->db, "PRAGMA journal_mode = DELETE; PRAGMA synchronous = FULL;");
    if (rc != SQLITE_OK) {
        r = db_fail(path, g->db, rc, "not a GeoPackage", err, errlen);
        rw_gpkg_close(g);
        return r;
    }
    if (!fresh) {
        /* a file of zero tables is fresh too (created but never written) */
        long long ntab = pragma_int(g->db, "SELECT count(*) FROM sqlite_master", &rc);
        fresh = rc == SQLITE_OK && ntab == 0;
    }
    int old = 0;
    r = fresh ? create_schema(path, g->db, err, errlen)
              : check_schema(path, g->db, 1, &old, err, errlen);
    if (r != RW_OK) {
        rw_gpkg_close(g);
        return r;
    }
    rc = sqlite3_prepare_v2(g->db,
                            "INSERT INTO rip_events (geom, time_utc, event, unit, alert_id, lat,"
                            " lon, area_m2, speed_m_s, speed_sigma_m_s, heading_deg,"
                            " likelihood_peak, likelihood_mean, confidence, evidence,"
                            " first_seen_s, last_seen_s, rip, acknowledged_by) VALUES"
                            " (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            -1, &g->ins, NULL);
    if (rc == SQLITE_OK)
        rc = sqlite3_prepare_v2(
            g->db,
            "UPDATE gpkg_contents SET"
            " min_x = CASE WHEN min_x IS NULL OR ?1 < min_x THEN ?1 ELSE min_x END,"
            " max_x = CASE WHEN max_x IS NULL OR ?1 > max_x THEN ?1 ELSE max_x END,"
            " min_y = CASE WHEN min_y IS NULL OR ?2 < min_y THEN ?2 ELSE min_y END,"
            " max_y = CASE WHEN max_y IS NULL OR ?2 > max_y THEN ?2 ELSE max_y END,"
            " last_change = strftime('%Y-%m-%dT%H:%M:%fZ','now')"
            " WHERE table_name = 'rip_events'",
            -1, &g->bounds, NULL);
    if (rc != SQLITE_OK) {
        r = db_fail(path, g->db, rc, "cannot prepare the statements", err, errlen);
        rw_gpkg_close(g);
        return r;
    }
    *out = g;
    return RW_OK;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void put_f64(uint8_t *p, double d)
{
    uint64_t v;
    memcpy(&v, &d, sizeof v);
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

void rw_gpkg_point_blob(double lat, double lon, uint8_t out[RW_GPKG_POINT_BLOB])
{
    out[0] = 'G';
    out[1] = 'P';
    out[2] = 0;            /* version 1 of the binary format */
    out[3] = 1u << 1 | 1u; /* envelope 1 (minx, maxx, miny, maxy), little-endian */
    put_u32(out + 4, 4326);
    put_f64(out + 8, lon);
    put_f64(out + 16, lon);
    put_f64(out + 24, lat);
    put_f64(out + 32, lat);
    out[40] = 1;          /* WKB little-endian */
    put_u32(out + 41, 1); /* Point */
    put_f64(out + 45, lon);
    put_f64(out + 53, lat);
}

static void bind_opt(sqlite3_stmt *st, int i, int have, double v)
{
    if (have && isfinite(v))
        sqlite3_bind_double(st, i, v);
    else
        sqlite3_bind_null(st, i);
}

int rw_gpkg_append(rw_gpkg *g, const rw_gpkg_event *e, char *err, size_t errlen)
{
    int rc = exec_retry(g->db, "BEGIN IMMEDIATE");
    if (rc != SQLITE_OK)
        return db_fail(g->path, g->db, rc, "cannot write", err, errlen);
    uint8_t blob[RW_GPKG_POINT_BLOB];
    int pos = e->has_pos && isfinite(e->lat) && isfinite(e->lon);
    sqlite3_stmt *st = g->ins;
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    if (pos) {
        rw_gpkg_point_blob(e->lat, e->lon, blob);
        sqlite3_bind_blob(st, 1, blob, sizeof blob, SQLITE_TRANSIENT);
    }
    sqlite3_bind_text(st, 2, e->time_utc, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 3, e->event, -1, SQLITE_TRANSIENT);
    if (e->unit)
        sqlite3_bind_text(st, 4, e->unit, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 5, e->alert_id);
    bind_opt(st, 6, pos, e->lat);
    bind_opt(st, 7, pos, e->lon);
    bind_opt(st, 8, pos, e->area_m2);
    const double v[] = {e->speed_m_s,       e->speed_sigma_m_s, e->heading_deg,
                        e->likelihood_peak, e->likelihood_mean, e->confidence,
                        e->evidence,        e->first_seen_s,    e->last_seen_s};
    for (int i = 0; i < (int)(sizeof v / sizeof v[0]); i++)
        bind_opt(st, 9 + i, 1, v[i]);
    if (e->rip)
        sqlite3_bind_text(st, 18, e->rip, -1, SQLITE_TRANSIENT);
    if (e->acknowledged_by)
        sqlite3_bind_text(st, 19, e->acknowledged_by, -1, SQLITE_TRANSIENT);
    rc = sqlite3_step(st);
    if (rc == SQLITE_DONE && pos) {
        sqlite3_reset(g->bounds);
        sqlite3_bind_double(g->bounds, 1, e->lon);
        sqlite3_bind_double(g->bounds, 2, e->lat);
        rc = sqlite3_step(g->bounds);
    }
    if (rc == SQLITE_DONE)
        rc = exec_retry(g->db, "COMMIT");
    if (rc != SQLITE_OK && rc != SQLITE_DONE) {
        int r = db_fail(g->path, g->db, rc, "cannot write", err, errlen);
        sqlite3_exec(g->db, "ROLLBACK", NULL, NULL, NULL);
        return r;
    }
    return RW_OK;
}

/* ---- reading: export and report ------------------------------------------ */

static int valid_time(const char *s)
{
    int y, mo, d, h, mi, se;
    char z;
    size_t n = strlen(s);
    return n == 20 && sscanf(s, "%4d-%2d-%2dT%2d:%2d:%2d%c", &y, &mo, &d, &h, &mi, &se, &z) == 7 &&
           z == 'Z' && s[4] == '-' && s[7] == '-' && s[10] == 'T' && s[13] == ':' && s[16] == ':' &&
           mo >= 1 && mo <= 12 && d >= 1 && d <= 31 && h <= 23 && mi <= 59 && se <= 60;
}

static int valid_date(const char *s)
{
    char t[32];
    if (strlen(s) != 10)
        return 0;
    snprintf(t, sizeof t, "%sT00:00:00Z", s);
    return valid_time(t);
}

/* Open an existing history read-only and check it. */
static int open_history(const char *path, sqlite3 **db, char *err, size_t errlen)
{
    struct stat sb;
    if (stat(path, &sb) != 0) {
        rw_errf(err, errlen, "%s: %s", path, strerror(errno));
        return RW_ERRNO(errno);
    }
    int r = open_db(path, SQLITE_OPEN_READONLY, db, err, errlen), old = 0;
    if (r == RW_OK)
        r = check_schema(path, *db, 0, &old, err, errlen);
    /* the readers' view: an older history's rows with NULL rip and
     * acknowledged_by (a TEMP view: the file itself is not written) */
    if (r == RW_OK) {
        int rc =
            sqlite3_exec(*db,
                         old ? "CREATE TEMP VIEW rip_events_v AS SELECT *, NULL AS rip,"
                               " NULL AS acknowledged_by FROM main.rip_events"
                             : "CREATE TEMP VIEW rip_events_v AS SELECT * FROM main.rip_events",
                         NULL, NULL, NULL);
        if (rc != SQLITE_OK)
            r = db_fail(path, *db, rc, "cannot read", err, errlen);
    }
    if (r != RW_OK) {
        sqlite3_close(*db);
        *db = NULL;
    }
    return r;
}

static void json_col(FILE *f, sqlite3_stmt *st, int i)
{
    switch (sqlite3_column_type(st, i)) {
    case SQLITE_NULL:
        fputs("null", f);
        break;
    case SQLITE_INTEGER:
        fprintf(f, "%lld", (long long)sqlite3_column_int64(st, i));
        break;
    case SQLITE_FLOAT:
        fprintf(f, "%.10g", sqlite3_column_double(st, i));
        break;
    default:
        rw_json_string(f, (const char *)sqlite3_column_text(st, i));
    }
}

/* Finish a memory stream and write it to out_path atomically. */
static int write_stream(FILE *f, char **buf, size_t *len, const char *out_path, char *err,
                        size_t errlen)
{
    if (fclose(f) != 0 || !*buf) {
        rw_errf(err, errlen, "%s: out of memory", out_path);
        free(*buf);
        return RW_ENOMEM;
    }
    int r = rw_file_write_atomic(out_path, *buf, *len);
    free(*buf);
    if (r != RW_OK)
        rw_errf(err, errlen, "%s: %s", out_path, rw_strerror(r));
    return r;
}

/* The history at path opened read-only, sql prepared on it, and a memory
 * stream for the output (named out_name in messages); on failure nothing is
 * left open. */
static int open_query(const char *path, const char *sql, const char *out_name, sqlite3 **db,
                      sqlite3_stmt **st, FILE **f, char **buf, size_t *len, char *err,
                      size_t errlen)
{
    int r = open_history(path, db, err, errlen);
    if (r != RW_OK)
        return r;
    int rc = sqlite3_prepare_v2(*db, sql, -1, st, NULL);
    if (rc != SQLITE_OK) {
        r = db_fail(path, *db, rc, "cannot read", err, errlen);
        sqlite3_close(*db);
        return r;
    }
    *buf = NULL;
    *len = 0;
    *f = open_memstream(buf, len);
    if (!*f) {
        sqlite3_finalize(*st);
        sqlite3_close(*db);
        rw_errf(err, errlen, "%s: out of memory", out_name);
        return RW_ENOMEM;
    }
    return RW_OK;
}

int rw_gpkg_export_geojson(const char *path_gpkg, const char *from_utc, const char *to_utc,
                           const char *out_path, char *err, size_t errlen)
{
    if (!valid_time(from_utc) || !valid_time(to_utc)) {
        rw_errf(err, errlen,
                "export: times are ISO 8601 UTC like 2026-12-24T00:00:00Z, got '%s'"
                " and '%s'",
                from_utc, to_utc);
        return RW_EINVAL;
    }
    sqlite3 *db;
    sqlite3_stmt *st;
    char *buf;
    size_t len;
    FILE *f;
    int r =
        open_query(path_gpkg,
                   "SELECT fid, lat, lon, time_utc, event, unit, alert_id, area_m2,"
                   " speed_m_s, speed_sigma_m_s, heading_deg, likelihood_peak,"
                   " likelihood_mean, confidence, evidence, first_seen_s,"
                   " last_seen_s, rip, acknowledged_by FROM rip_events_v WHERE time_utc >= ?1 AND"
                   " time_utc < ?2 ORDER BY time_utc, fid",
                   out_path, &db, &st, &f, &buf, &len, err, errlen);
    if (r != RW_OK)
        return r;
    sqlite3_bind_text(st, 1, from_utc, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, to_utc, -1, SQLITE_STATIC);
    int rc;
    fputs("{\"type\": \"FeatureCollection\",\n \"features\": [", f);
    int n = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        fprintf(f, "%s\n  {\"type\": \"Feature\", \"id\": %lld, \"geometry\": ", n ? "," : "",
                (long long)sqlite3_column_int64(st, 0));
        if (sqlite3_column_type(st, 1) == SQLITE_NULL || sqlite3_column_type(st, 2) == SQLITE_NULL)
            fputs("null", f);
        else
            fprintf(f, "{\"type\": \"Point\", \"coordinates\": [%.7f, %.7f]}",
                    sqlite3_column_double(st, 2), sqlite3_column_double(st, 1));
        fputs(", \"properties\": {", f);
        for (int i = 3; i < sqlite3_column_count(st); i++) {
            fprintf(f, "%s\"%s\": ", i > 3 ? ", " : "", sqlite3_column_name(st, i));
            json_col(f, st, i);
        }
        fputs("}}", f);
        n++;
    }
    fputs(n ? "\n ]}\n" : "]}\n", f);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) {
        r = db_fail(path_gpkg, db, rc, "cannot read", err, errlen);
        sqlite3_close(db);
        fclose(f);
        free(buf);
        return r;
    }
    sqlite3_close(db);
    return write_stream(f, &buf, &len, out_path, err, errlen);
}

static void csv_field(FILE *f, const char *s)
{
    if (s && strpbrk(s, ",\"\r\n")) {
        fputc('"', f);
        for (; *s; s++) {
            if (*s == '"')
                fputc('"', f);
            fputc(*s, f);
        }
        fputc('"', f);
    } else if (s) {
        fputs(s, f);
    }
}

int rw_gpkg_daily_report(const char *path_gpkg, const char *date, const char *out_csv, char *err,
                         size_t errlen)
{
    if (!valid_date(date)) {
        rw_errf(err, errlen, "daily report: the date is YYYY-MM-DD (UTC), got '%s'", date);
        return RW_EINVAL;
    }
    /* per alert: raised, cleared, first and last event of the day; an alert
     * still active at its last event counts until then */
    sqlite3 *db;
    sqlite3_stmt *st;
    char *buf;
    size_t len;
    FILE *f;
    int r = open_query(
        path_gpkg,
        "SELECT unit, sum(r IS NOT NULL), max(vmax), min(r), max(c),"
        " sum((julianday(coalesce(c, last)) - julianday(coalesce(r, first))) * 1440.0)"
        " FROM (SELECT unit, min(CASE WHEN event = 'raised' THEN time_utc END) AS r,"
        " max(CASE WHEN event = 'cleared' THEN time_utc END) AS c, min(time_utc) AS first,"
        " max(time_utc) AS last, max(speed_m_s) AS vmax FROM rip_events_v"
        " WHERE substr(time_utc, 1, 10) = ?1 GROUP BY unit, coalesce(rip, alert_id))"
        " GROUP BY unit ORDER BY unit",
        out_csv ? out_csv : "report", &db, &st, &f, &buf, &len, err, errlen);
    if (r != RW_OK)
        return r;
    sqlite3_bind_text(st, 1, date, -1, SQLITE_STATIC);
    int rc;
    fputs("date,unit,rips_seen,max_speed_m_s,first_raised_utc,last_cleared_utc,"
          "total_minutes_active,rescues,surf_height,water_attendance,comments,reported_by\n",
          f);
    int n = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        fprintf(f, "%s,", date);
        csv_field(f, (const char *)sqlite3_column_text(st, 0));
        fprintf(f, ",%d,", sqlite3_column_int(st, 1));
        if (sqlite3_column_type(st, 2) != SQLITE_NULL)
            fprintf(f, "%.2f", sqlite3_column_double(st, 2));
        fprintf(f, ",%s,%s,%.1f,,,,,\n",
                sqlite3_column_type(st, 3) != SQLITE_NULL ? (const char *)sqlite3_column_text(st, 3)
                                                          : "",
                sqlite3_column_type(st, 4) != SQLITE_NULL ? (const char *)sqlite3_column_text(st, 4)
                                                          : "",
                sqlite3_column_double(st, 5));
        n++;
    }
    if (rc == SQLITE_DONE && n == 0)
        fprintf(f, "%s,,0,,,,0.0,,,,,\n", date);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) {
        r = db_fail(path_gpkg, db, rc, "cannot read", err, errlen);
        sqlite3_close(db);
        fclose(f);
        free(buf);
        return r;
    }
    sqlite3_close(db);
    if (out_csv)
        return write_stream(f, &buf, &len, out_csv, err, errlen);
    fclose(f);
    int ok = buf && fwrite(buf, 1, len, stdout) == len && fflush(stdout) == 0;
    free(buf);
    if (!ok) {
        rw_errf(err, errlen, "standard output: cannot write the report");
        return RW_EIO;
    }
    return RW_OK;
}
