/* rw_georip.h - rip regions on the Earth: with a lookup table, each region
 * of the pipeline gets its area in m^2, its centroid in latitude and
 * longitude, the speed and heading of its mean ground flow, and a polygon
 * (the convex hull of its pixels' ground positions) in latitude and
 * longitude. Output time only; uses GeographicLib (rw_geo). */
#ifndef RW_GEORIP_H
#define RW_GEORIP_H

#include "rw_pipeline.h"

typedef struct {
    double lat, lon;    /* centroid (area-weighted) */
    double east, north; /* centroid in the AEQD plane about q0, m */
    double area_m2;
    double speed_m_s;          /* the mean current: speed of the time-mean ground flow
                              over the region's valid frames */
    double heading_deg;        /* its direction, clockwise from north */
    double offshore_m_s;       /* the mean current's component along the offshore
                              direction, area-weighted over the region */
    double offshore_sigma_m_s; /* its uncertainty, 1 sigma ([fusion] mode current;
                              0 in mode share) */
    int npoly;                 /* polygon vertices (closed: first != last) */
    double *poly_lat, *poly_lon;
} rw_georegion;

/* For p->regions.n regions; out has room for that many. Free with
 * rw_georegions_free. Requires p->lut. */
int rw_georegions(const rw_pipeline *p, rw_georegion *out);
void rw_georegions_free(rw_georegion *g, int n);
/* The same without the outline (npoly = 0): allocates nothing, for the
 * periodic updates inside the frame loop (alerts). */
int rw_georegions_stats(const rw_pipeline *p, rw_georegion *out);

#endif
