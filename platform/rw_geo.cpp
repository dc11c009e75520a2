// rw_geo.cpp - the GeographicLib shim (see rw_geo.h). Each extern "C"
// entry point validates its arguments, calls GeographicLib on WGS84 inside
// a try block that catches everything, and checks that the results are
// finite; no exception escapes into C.
#include <GeographicLib/AzimuthalEquidistant.hpp>
#include <GeographicLib/Constants.hpp>
#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>

#include <cmath>
#include <exception>
#include <initializer_list>
#include <new>

extern "C" {
#include "rw_error.h"
}
#include "rw_geo.h"

namespace
{

bool finite_all(std::initializer_list<double> v)
{
    for (double x : v)
        if (!std::isfinite(x))
            return false;
    return true;
}

bool lat_ok(double lat)
{
    return std::isfinite(lat) && std::fabs(lat) <= 90.0;
}

// Map whatever was thrown to a ripwatch code.
int from_exception() noexcept
{
    try {
        throw;
    } catch (const std::bad_alloc &) {
        return RW_ENOMEM;
    } catch (...) {
        return RW_EINVAL;
    }
}

const GeographicLib::AzimuthalEquidistant &aeqd()
{
    // Holds a reference to the WGS84 geodesic singleton; thread-safe
    // initialisation (C++11 magic statics).
    static const GeographicLib::AzimuthalEquidistant proj(GeographicLib::Geodesic::WGS84());
    return proj;
}

} // namespace

extern "C" int rw_geo_direct(double lat1, double lon1, double azi1_deg, double s12_m, double *lat2,
                             double *lon2, double *azi2_deg)
{
    if (!lat2 || !lon2 || !lat_ok(lat1) || !finite_all({lon1, azi1_deg, s12_m}))
        return RW_EINVAL;
    try {
        double la, lo, az;
        GeographicLib::Geodesic::WGS84().Direct(lat1, lon1, azi1_deg, s12_m, la, lo, az);
        if (!finite_all({la, lo, az}))
            return RW_ERANGE;
        *lat2 = la;
        *lon2 = lo;
        if (azi2_deg)
            *azi2_deg = az;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}

extern "C" int rw_geo_inverse(double lat1, double lon1, double lat2, double lon2, double *s12_m,
                              double *azi1_deg, double *azi2_deg)
{
    if (!s12_m || !lat_ok(lat1) || !lat_ok(lat2) || !finite_all({lon1, lon2}))
        return RW_EINVAL;
    try {
        double s, a1, a2;
        GeographicLib::Geodesic::WGS84().Inverse(lat1, lon1, lat2, lon2, s, a1, a2);
        if (!finite_all({s, a1, a2}))
            return RW_ERANGE;
        *s12_m = s;
        if (azi1_deg)
            *azi1_deg = a1;
        if (azi2_deg)
            *azi2_deg = a2;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}

extern "C" int rw_geo_aeqd_forward(double lat0, double lon0, double lat, double lon, double *x_east,
                                   double *y_north)
{
    if (!x_east || !y_north || !lat_ok(lat0) || !lat_ok(lat) || !finite_all({lon0, lon}))
        return RW_EINVAL;
    try {
        double x, y;
        aeqd().Forward(lat0, lon0, lat, lon, x, y);
        if (!finite_all({x, y}))
            return RW_ERANGE;
        *x_east = x;
        *y_north = y;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}

extern "C" int rw_geo_aeqd_reverse(double lat0, double lon0, double x, double y, double *lat,
                                   double *lon)
{
    if (!lat || !lon || !lat_ok(lat0) || !finite_all({lon0, x, y}))
        return RW_EINVAL;
    try {
        double la, lo;
        aeqd().Reverse(lat0, lon0, x, y, la, lo);
        if (!finite_all({la, lo}))
            return RW_ERANGE;
        *lat = la;
        *lon = lo;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}

extern "C" int rw_geo_enu_to_geodetic(double lat0, double lon0, double h0, double e, double n,
                                      double u, double *lat, double *lon, double *h)
{
    if (!lat || !lon || !h || !lat_ok(lat0) || !finite_all({lon0, h0, e, n, u}))
        return RW_EINVAL;
    try {
        GeographicLib::LocalCartesian lc(lat0, lon0, h0, GeographicLib::Geocentric::WGS84());
        double la, lo, hh;
        lc.Reverse(e, n, u, la, lo, hh);
        if (!finite_all({la, lo, hh}))
            return RW_ERANGE;
        *lat = la;
        *lon = lo;
        *h = hh;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}

extern "C" int rw_geo_geodetic_to_enu(double lat0, double lon0, double h0, double lat, double lon,
                                      double h, double *e, double *n, double *u)
{
    if (!e || !n || !u || !lat_ok(lat0) || !lat_ok(lat) || !finite_all({lon0, h0, lon, h}))
        return RW_EINVAL;
    try {
        GeographicLib::LocalCartesian lc(lat0, lon0, h0, GeographicLib::Geocentric::WGS84());
        double x, y, z;
        lc.Forward(lat, lon, h, x, y, z);
        if (!finite_all({x, y, z}))
            return RW_ERANGE;
        *e = x;
        *n = y;
        *u = z;
        return RW_OK;
    } catch (...) {
        return from_exception();
    }
}
