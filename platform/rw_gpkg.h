/* rw_gpkg.h - the base station's alert history as an OGC GeoPackage 1.3
 * (SQLite through libsqlite3): one feature table `rip_events` of POINT
 * geometries in WGS 84 (srs 4326), one row per alert event, that GDAL and
 * QGIS open as a layer as it is. Each event is one transaction; a power cut
 * loses at most the event being written and never corrupts the file.
 * Errors are ripwatch codes with one line in err naming the file. */
#ifndef RW_GPKG_H
#define RW_GPKG_H

#include <stddef.h>
#include <stdint.h>

/* The size of one point's GeoPackage binary geometry: 8-byte header, xy
 * envelope (4 doubles), WKB Point (21 bytes). */
#define RW_GPKG_POINT_BLOB 61

typedef struct rw_gpkg rw_gpkg;

/* One alert event. time_utc is ISO 8601 ("2026-12-24T05:40:00Z"); event is
 * "raised", "changed", "cleared" (or "acknowledged"). Without a position
 * (has_pos 0) geom, lat, lon and area_m2 are NULL. confidence is 0..1. */
typedef struct {
    const char *time_utc, *event, *unit;
    long alert_id;
    int has_pos;
    double lat, lon; /* degrees, WGS 84 */
    double area_m2, speed_m_s, speed_sigma_m_s, heading_deg;
    double likelihood_peak, likelihood_mean, confidence, evidence;
    double first_seen_s, last_seen_s;
    const char *rip; /* the station's rip ("R12"; units' alerts of one rip share it), or NULL */
    const char *acknowledged_by; /* who acknowledged it ("acknowledged" events), or NULL */
} rw_gpkg_event;

/* Open path for appending, creating the GeoPackage when the file is missing
 * or empty. A history without the last two columns (rip, acknowledged_by)
 * gets them added. A file that is not a GeoPackage (application_id), or one whose
 * rip_events table has other columns, is refused (RW_EFORMAT). */
int rw_gpkg_open(const char *path, rw_gpkg **out, char *err, size_t errlen);

/* Append one event (one transaction) and widen gpkg_contents' bounds. */
int rw_gpkg_append(rw_gpkg *g, const rw_gpkg_event *e, char *err, size_t errlen);

/* The largest rip number in the history ("R12" -> 12), 0 without one: a
 * station that restarts numbers its rips on from it. */
long rw_gpkg_max_rip(rw_gpkg *g);

void rw_gpkg_close(rw_gpkg *g);

/* The GeoPackage binary geometry of the point (lon, lat) in srs 4326:
 * "GP", version 0, flags 0x03 (little-endian, xy envelope), srs_id,
 * envelope minx maxx miny maxy, WKB Point little-endian. */
void rw_gpkg_point_blob(double lat, double lon, uint8_t out[RW_GPKG_POINT_BLOB]);

/* A GeoJSON FeatureCollection of the events with from_utc <= time_utc <
 * to_utc (ISO 8601 UTC, "YYYY-MM-DDTHH:MM:SSZ"), written atomically. */
int rw_gpkg_export_geojson(const char *path_gpkg, const char *from_utc, const char *to_utc,
                           const char *out_path, char *err, size_t errlen);

/* The day's summary (date "YYYY-MM-DD", UTC), one CSV row per unit (one
 * row with rips_seen 0 for a day without events), written atomically to
 * out_csv, or to standard output when out_csv is NULL. The USLA's rip
 * current reports (lifeguards to their National Weather Service office)
 * ask for the presence and strength of rip currents, surf height, rescues,
 * water attendance, comments and the reporter; its exact form was not
 * found, so the columns follow its presence and strength fields as far as
 * ripwatch knows them (strength as speed): date, unit, rips_seen (distinct
 * alerts raised that day), max_speed_m_s, first_raised_utc,
 * last_cleared_utc, total_minutes_active (each alert from its raise, or its
 * first event of the day, to its clear, or its last event of the day); then
 * rescues, surf_height, water_attendance, comments, reported_by, which
 * ripwatch does not know, empty for the lifeguard to fill. */
int rw_gpkg_daily_report(const char *path_gpkg, const char *date, const char *out_csv, char *err,
                         size_t errlen);

#endif
