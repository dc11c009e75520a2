/* rw_lut.c - the sphere-embedding lookup table (rw_lut.h): its layout in
 * the arena and its file form.
 *
 * File form, version 1: a 256-byte header then the payload, every number
 * little-endian whatever the host (bytes are assembled explicitly; doubles
 * travel as the IEEE-754 binary64 bit pattern, so they round-trip
 * exactly, NaN payloads and -0 included):
 *
 *   off  type      field
 *     0  char[8]   magic "RWLUT1\r\n" (the CR LF catches text-mode mangling)
 *     8  uint32    version (RW_LUT_VERSION)
 *    12  uint32    header size (256)
 *    16  int32     w, h, in_w, in_h, gw, gh            (16..39)
 *    40  double    cell_m, gx0, gy0                     (40..63)
 *    64  int32     in.width, in.height                  (64..71)
 *    72  double    in.fx fy cx cy k1 k2 p1 p2 k3        (72..143)
 *   144  double    pose lat lon height yaw pitch roll   (144..191)
 *   192  double    R, q0_lat, q0_lon                    (192..215)
 *   216  int64     n_ground
 *   224  uint64    payload bytes = 4 (7 w h + gw gh)
 *   232  uint32    CRC-32 of the payload
 *   236  uint32    CRC-32 of header bytes 0..235
 *   240  zero      reserved (must be zero in version 1)
 *
 *   payload: int32 pos_x[w h], pos_y[w h], jac[4 w h], cell[w h],
 *            cell_pix[gw gh]
 *
 * Reading checks, in this order, and names what failed: header length,
 * magic, version, header CRC, header size and reserved bytes, the sizes
 * (positive, no overflow, the working size and the raster capacity of the
 * table being loaded into), the payload length (short: truncated; long:
 * trailing data, since a table is exactly one file), the payload CRC, and
 * then the contents: every cell index is -1 or a raster cell and every
 * cell_pix is -1 or a working pixel, so that a file that is damaged yet
 * CRC-valid (or written by a buggy tool) cannot send the frame loop out of
 * bounds. The table is modified only once everything has passed.
 * rw_lut_serialize applies the same rules to what it writes, so anything
 * written can be read back.
 *
 * rw_lut_layout on real memory also initialises the arrays to "sees
 * nothing" (positions and Jacobians 0, cell and cell_pix -1, gw = gh = 0),
 * so a table that was never built is harmless.
 */
#include "rw_lut.h"

#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rw_error.h"

_Static_assert(sizeof(double) == sizeof(uint64_t), "doubles must be IEEE-754 binary64");

#define HDR_SIZE 256u

enum {
    OFF_MAGIC = 0,
    OFF_VERSION = 8,
    OFF_HDR_SIZE = 12,
    OFF_W = 16,
    OFF_H = 20,
    OFF_IN_W = 24,
    OFF_IN_H = 28,
    OFF_GW = 32,
    OFF_GH = 36,
    OFF_CELL_M = 40,
    OFF_GX0 = 48,
    OFF_GY0 = 56,
    OFF_IN_WIDTH = 64,
    OFF_IN_HEIGHT = 68,
    OFF_IN_DOUBLES = 72, /* fx fy cx cy k1 k2 p1 p2 k3 */
    OFF_POSE = 144,      /* lat lon height yaw pitch roll */
    OFF_R = 192,
    OFF_Q0_LAT = 200,
    OFF_Q0_LON = 208,
    OFF_N_GROUND = 216,
    OFF_PAYLOAD_BYTES = 224,
    OFF_PAYLOAD_CRC = 232,
    OFF_HDR_CRC = 236,
    OFF_RESERVED = 240
};

static const char lut_magic[8] = {'R', 'W', 'L', 'U', 'T', '1', '\r', '\n'};

/* CRC-32, reflected polynomial 0xEDB88320 (IEEE 802.3, zlib), table
 * generated once offline from that polynomial. */
static const uint32_t crc_table[256] = {
    0x00000000u, 0x77073096u, 0xee0e612cu, 0x990951bau, 0x076dc419u, 0x706af48fu, 0xe963a535u,
    0x9e6495a3u, 0x0edb8832u, 0x79dcb8a4u, 0xe0d5e91eu, 0x97d2d988u, 0x09b64c2bu, 0x7eb17cbdu,
    0xe7b82d07u, 0x90bf1d91u, 0x1db71064u, 0x6ab020f2u, 0xf3b97148u, 0x84be41deu, 0x1adad47du,
    0x6ddde4ebu, 0xf4d4b551u, 0x83d385c7u, 0x136c9856u, 0x646ba8c0u, 0xfd62f97au, 0x8a65c9ecu,
    0x14015c4fu, 0x63066cd9u, 0xfa0f3d63u, 0x8d080df5u, 0x3b6e20c8u, 0x4c69105eu, 0xd56041e4u,
    0xa2677172u, 0x3c03e4d1u, 0x4b04d447u, 0xd20d85fdu, 0xa50ab56bu, 0x35b5a8fau, 0x42b2986cu,
    0xdbbbc9d6u, 0xacbcf940u, 0x32d86ce3u, 0x45df5c75u, 0xdcd60dcfu, 0xabd13d59u, 0x26d930acu,
    0x51de003au, 0xc8d75180u, 0xbfd06116u, 0x21b4f4b5u, 0x56b3c423u, 0xcfba9599u, 0xb8bda50fu,
    0x2802b89eu, 0x5f058808u, 0xc60cd9b2u, 0xb10be924u, 0x2f6f7c87u, 0x58684c11u, 0xc1611dabu,
    0xb6662d3du, 0x76dc4190u, 0x01db7106u, 0x98d220bcu, 0xefd5102au, 0x71b18589u, 0x06b6b51fu,
    0x9fbfe4a5u, 0xe8b8d433u, 0x7807c9a2u, 0x0f00f934u, 0x9609a88eu, 0xe10e9818u, 0x7f6a0dbbu,
    0x086d3d2du, 0x91646c97u, 0xe6635c01u, 0x6b6b51f4u, 0x1c6c6162u, 0x856530d8u, 0xf262004eu,
    0x6c0695edu, 0x1b01a57bu, 0x8208f4c1u, 0xf50fc457u, 0x65b0d9c6u, 0x12b7e950u, 0x8bbeb8eau,
    0xfcb9887cu, 0x62dd1ddfu, 0x15da2d49u, 0x8cd37cf3u, 0xfbd44c65u, 0x4db26158u, 0x3ab551ceu,
    0xa3bc0074u, 0xd4bb30e2u, 0x4adfa541u, 0x3dd895d7u, 0xa4d1c46du, 0xd3d6f4fbu, 0x4369e96au,
    0x346ed9fcu, 0xad678846u, 0xda60b8d0u, 0x44042d73u, 0x33031de5u, 0xaa0a4c5fu, 0xdd0d7cc9u,
    0x5005713cu, 0x270241aau, 0xbe0b1010u, 0xc90c2086u, 0x5768b525u, 0x206f85b3u, 0xb966d409u,
    0xce61e49fu, 0x5edef90eu, 0x29d9c998u, 0xb0d09822u, 0xc7d7a8b4u, 0x59b33d17u, 0x2eb40d81u,
    0xb7bd5c3bu, 0xc0ba6cadu, 0xedb88320u, 0x9abfb3b6u, 0x03b6e20cu, 0x74b1d29au, 0xead54739u,
    0x9dd277afu, 0x04db2615u, 0x73dc1683u, 0xe3630b12u, 0x94643b84u, 0x0d6d6a3eu, 0x7a6a5aa8u,
    0xe40ecf0bu, 0x9309ff9du, 0x0a00ae27u, 0x7d079eb1u, 0xf00f9344u, 0x8708a3d2u, 0x1e01f268u,
    0x6906c2feu, 0xf762575du, 0x806567cbu, 0x196c3671u, 0x6e6b06e7u, 0xfed41b76u, 0x89d32be0u,
    0x10da7a5au, 0x67dd4accu, 0xf9b9df6fu, 0x8ebeeff9u, 0x17b7be43u, 0x60b08ed5u, 0xd6d6a3e8u,
    0xa1d1937eu, 0x38d8c2c4u, 0x4fdff252u, 0xd1bb67f1u, 0xa6bc5767u, 0x3fb506ddu, 0x48b2364bu,
    0xd80d2bdau, 0xaf0a1b4cu, 0x36034af6u, 0x41047a60u, 0xdf60efc3u, 0xa867df55u, 0x316e8eefu,
    0x4669be79u, 0xcb61b38cu, 0xbc66831au, 0x256fd2a0u, 0x5268e236u, 0xcc0c7795u, 0xbb0b4703u,
    0x220216b9u, 0x5505262fu, 0xc5ba3bbeu, 0xb2bd0b28u, 0x2bb45a92u, 0x5cb36a04u, 0xc2d7ffa7u,
    0xb5d0cf31u, 0x2cd99e8bu, 0x5bdeae1du, 0x9b64c2b0u, 0xec63f226u, 0x756aa39cu, 0x026d930au,
    0x9c0906a9u, 0xeb0e363fu, 0x72076785u, 0x05005713u, 0x95bf4a82u, 0xe2b87a14u, 0x7bb12baeu,
    0x0cb61b38u, 0x92d28e9bu, 0xe5d5be0du, 0x7cdcefb7u, 0x0bdbdf21u, 0x86d3d2d4u, 0xf1d4e242u,
    0x68ddb3f8u, 0x1fda836eu, 0x81be16cdu, 0xf6b9265bu, 0x6fb077e1u, 0x18b74777u, 0x88085ae6u,
    0xff0f6a70u, 0x66063bcau, 0x11010b5cu, 0x8f659effu, 0xf862ae69u, 0x616bffd3u, 0x166ccf45u,
    0xa00ae278u, 0xd70dd2eeu, 0x4e048354u, 0x3903b3c2u, 0xa7672661u, 0xd06016f7u, 0x4969474du,
    0x3e6e77dbu, 0xaed16a4au, 0xd9d65adcu, 0x40df0b66u, 0x37d83bf0u, 0xa9bcae53u, 0xdebb9ec5u,
    0x47b2cf7fu, 0x30b5ffe9u, 0xbdbdf21cu, 0xcabac28au, 0x53b39330u, 0x24b4a3a6u, 0xbad03605u,
    0xcdd70693u, 0x54de5729u, 0x23d967bfu, 0xb3667a2eu, 0xc4614ab8u, 0x5d681b02u, 0x2a6f2b94u,
    0xb40bbe37u, 0xc30c8ea1u, 0x5a05df1bu, 0x2d02ef8du,
};

uint32_t rw_crc32(uint32_t crc, const void *data, size_t len)
{
    const uint8_t *p = (const uint8_t *)data;
    crc = ~crc;
    for (size_t i = 0; i < len; i++)
        crc = crc_table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
    return ~crc;
}

/* ---- little-endian fields ---- */

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void put_u64(uint8_t *p, uint64_t v)
{
    put_u32(p, (uint32_t)v);
    put_u32(p + 4, (uint32_t)(v >> 32));
}

static uint64_t get_u64(const uint8_t *p)
{
    return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

static void put_i32(uint8_t *p, int32_t v)
{
    put_u32(p, (uint32_t)v);
}

/* Two's complement back to signed without implementation-defined casts. */
static int32_t get_i32(const uint8_t *p)
{
    uint32_t u = get_u32(p);
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : -(int32_t)(~u) - 1;
}

static int64_t get_i64(const uint8_t *p)
{
    uint64_t u = get_u64(p);
    return u <= (uint64_t)INT64_MAX ? (int64_t)u : -(int64_t)(~u) - 1;
}

static void put_f64(uint8_t *p, double v)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    put_u64(p, u);
}

static double get_f64(const uint8_t *p)
{
    uint64_t u = get_u64(p);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* ---- the header as numbers ---- */

typedef struct {
    uint32_t version, hdr_size;
    int32_t w, h, in_w, in_h, gw, gh;
    double cell_m, gx0, gy0;
    rw_intrinsics in;
    rw_pose pose;
    double R, q0_lat, q0_lon;
    int64_t n_ground;
    uint64_t payload_bytes;
    uint32_t payload_crc;
} lut_header;

static int fail(char *err, size_t errlen, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    rw_verrf(err, errlen, fmt, ap);
    va_end(ap);
    return code;
}

/* Element counts and payload bytes for sizes, or -1 if they are not
 * positive or too large (pixel and cell indices must fit int32, the
 * payload size_t). */
static int payload_sizes(long w, long h, long gw, long gh, size_t *npix, size_t *ncell,
                         size_t *bytes)
{
    if (w <= 0 || h <= 0 || gw <= 0 || gh <= 0 || w > INT32_MAX || h > INT32_MAX ||
        gw > INT32_MAX || gh > INT32_MAX)
        return -1;
    uint64_t n = (uint64_t)w * (uint64_t)h, m = (uint64_t)gw * (uint64_t)gh; /* < 2^62 */
    if (n > (uint64_t)INT32_MAX || m > (uint64_t)INT32_MAX)
        return -1;
    uint64_t b = 4 * (7 * n + m); /* < 2^36 */
    if (b > (uint64_t)(SIZE_MAX - HDR_SIZE))
        return -1;
    *npix = (size_t)n;
    *ncell = (size_t)m;
    *bytes = (size_t)b;
    return 0;
}

/* Everything about a header that does not depend on the table it is
 * loaded into: sizes, finite values, counts. */
static int check_fields(const lut_header *hd, char *err, size_t errlen)
{
    size_t npix = 0, ncell = 0, bytes = 0;
    if (payload_sizes(hd->w, hd->h, hd->gw, hd->gh, &npix, &ncell, &bytes) != 0)
        return fail(err, errlen, RW_EFORMAT,
                    "impossible sizes: working frame %" PRId32 "x%" PRId32 ", raster %" PRId32
                    "x%" PRId32,
                    hd->w, hd->h, hd->gw, hd->gh);
    if (hd->in_w <= 0 || hd->in_h <= 0 || hd->in.width <= 0 || hd->in.height <= 0)
        return fail(err, errlen, RW_EFORMAT,
                    "impossible input frame size %" PRId32 "x%" PRId32 " (camera %dx%d)", hd->in_w,
                    hd->in_h, hd->in.width, hd->in.height);
    if (hd->payload_bytes != (uint64_t)bytes)
        return fail(err, errlen, RW_EFORMAT,
                    "header gives %" PRIu64 " payload bytes, its sizes need %zu", hd->payload_bytes,
                    bytes);
    if (hd->n_ground < 0 || (uint64_t)hd->n_ground > (uint64_t)npix)
        return fail(err, errlen, RW_EFORMAT, "ground pixel count %" PRId64 " out of range 0..%zu",
                    hd->n_ground, npix);
    const struct {
        const char *name;
        double v;
        int positive;
    } d[] = {
        {"cell size", hd->cell_m, 1},
        {"raster origin x", hd->gx0, 0},
        {"raster origin y", hd->gy0, 0},
        {"fx", hd->in.fx, 1},
        {"fy", hd->in.fy, 1},
        {"cx", hd->in.cx, 0},
        {"cy", hd->in.cy, 0},
        {"k1", hd->in.k1, 0},
        {"k2", hd->in.k2, 0},
        {"p1", hd->in.p1, 0},
        {"p2", hd->in.p2, 0},
        {"k3", hd->in.k3, 0},
        {"camera latitude", hd->pose.lat_deg, 0},
        {"camera longitude", hd->pose.lon_deg, 0},
        {"camera height", hd->pose.height_m, 0},
        {"yaw", hd->pose.yaw_deg, 0},
        {"pitch", hd->pose.pitch_deg, 0},
        {"roll", hd->pose.roll_deg, 0},
        {"Earth radius", hd->R, 1},
        {"q0 latitude", hd->q0_lat, 0},
        {"q0 longitude", hd->q0_lon, 0},
    };
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        if (!isfinite(d[k].v) || (d[k].positive && !(d[k].v > 0)))
            return fail(err, errlen, RW_EFORMAT, "bad %s in header: %g", d[k].name, d[k].v);
    /* A ground raster cell between 0.1 mm and 100 km: anything else is not a
     * table the builder wrote (it picks the median ground sample distance,
     * 4 mm to 256 m, coarsened to fit) and would overflow the raster's sums. */
    if (hd->cell_m < 1e-4 || hd->cell_m > 1e5)
        return fail(err, errlen, RW_EFORMAT, "cell size %g m out of range 0.0001..100000",
                    hd->cell_m);
    if (fabs(hd->pose.lat_deg) > 90 || fabs(hd->q0_lat) > 90)
        return fail(err, errlen, RW_EFORMAT, "latitude out of range in header (camera %g, q0 %g)",
                    hd->pose.lat_deg, hd->q0_lat);
    return 0;
}

/* Decode and check the 256 header bytes (not the payload). */
static int parse_header(const uint8_t *buf, size_t len, lut_header *hd, char *err, size_t errlen)
{
    if (!buf && len)
        return fail(err, errlen, RW_EINVAL, "no buffer");
    if (len < HDR_SIZE)
        return fail(err, errlen, RW_ETRUNC, "truncated header: %zu of %u bytes", len, HDR_SIZE);
    if (memcmp(buf + OFF_MAGIC, lut_magic, sizeof lut_magic) != 0)
        return fail(err, errlen, RW_EFORMAT, "not a ripwatch lookup table (bad magic)");
    hd->version = get_u32(buf + OFF_VERSION);
    if (hd->version != RW_LUT_VERSION)
        return fail(err, errlen, RW_EUNSUP, "version %" PRIu32 ", this ripwatch reads %d",
                    hd->version, RW_LUT_VERSION);
    if (rw_crc32(0, buf, OFF_HDR_CRC) != get_u32(buf + OFF_HDR_CRC))
        return fail(err, errlen, RW_ECHECKSUM, "header checksum mismatch: the table is damaged");
    hd->hdr_size = get_u32(buf + OFF_HDR_SIZE);
    if (hd->hdr_size != HDR_SIZE)
        return fail(err, errlen, RW_EFORMAT, "header size %" PRIu32 ", version 1 has %u",
                    hd->hdr_size, HDR_SIZE);
    for (unsigned i = OFF_RESERVED; i < HDR_SIZE; i++)
        if (buf[i])
            return fail(err, errlen, RW_EFORMAT, "reserved header byte %u is not zero", i);
    hd->w = get_i32(buf + OFF_W);
    hd->h = get_i32(buf + OFF_H);
    hd->in_w = get_i32(buf + OFF_IN_W);
    hd->in_h = get_i32(buf + OFF_IN_H);
    hd->gw = get_i32(buf + OFF_GW);
    hd->gh = get_i32(buf + OFF_GH);
    hd->cell_m = get_f64(buf + OFF_CELL_M);
    hd->gx0 = get_f64(buf + OFF_GX0);
    hd->gy0 = get_f64(buf + OFF_GY0);
    hd->in.width = get_i32(buf + OFF_IN_WIDTH);
    hd->in.height = get_i32(buf + OFF_IN_HEIGHT);
    double *ind[] = {&hd->in.fx, &hd->in.fy, &hd->in.cx, &hd->in.cy, &hd->in.k1,
                     &hd->in.k2, &hd->in.p1, &hd->in.p2, &hd->in.k3};
    for (int k = 0; k < 9; k++)
        *ind[k] = get_f64(buf + OFF_IN_DOUBLES + 8 * k);
    double *pd[] = {&hd->pose.lat_deg, &hd->pose.lon_deg,   &hd->pose.height_m,
                    &hd->pose.yaw_deg, &hd->pose.pitch_deg, &hd->pose.roll_deg};
    for (int k = 0; k < 6; k++)
        *pd[k] = get_f64(buf + OFF_POSE + 8 * k);
    hd->R = get_f64(buf + OFF_R);
    hd->q0_lat = get_f64(buf + OFF_Q0_LAT);
    hd->q0_lon = get_f64(buf + OFF_Q0_LON);
    hd->n_ground = get_i64(buf + OFF_N_GROUND);
    hd->payload_bytes = get_u64(buf + OFF_PAYLOAD_BYTES);
    hd->payload_crc = get_u32(buf + OFF_PAYLOAD_CRC);
    return check_fields(hd, err, errlen);
}

static void header_from_lut(const rw_lut *l, lut_header *hd)
{
    size_t npix = 0, ncell = 0, bytes = 0;
    memset(hd, 0, sizeof *hd);
    hd->version = RW_LUT_VERSION;
    hd->hdr_size = HDR_SIZE;
    hd->w = l->w;
    hd->h = l->h;
    hd->in_w = l->in_w;
    hd->in_h = l->in_h;
    hd->gw = l->gw;
    hd->gh = l->gh;
    hd->cell_m = l->cell_m;
    hd->gx0 = l->gx0;
    hd->gy0 = l->gy0;
    hd->in = l->in;
    hd->pose = l->pose;
    hd->R = l->R;
    hd->q0_lat = l->q0_lat;
    hd->q0_lon = l->q0_lon;
    hd->n_ground = l->n_ground;
    if (payload_sizes(l->w, l->h, l->gw, l->gh, &npix, &ncell, &bytes) == 0)
        hd->payload_bytes = bytes;
}

/* ---- layout ---- */

void rw_lut_layout(rw_lut *l, rw_arena *a, int w, int h, long cap_cells)
{
    memset(l, 0, sizeof *l);
    l->w = w;
    l->h = h;
    l->cap_cells = cap_cells;
    if (w <= 0 || h <= 0 || cap_cells < 0 || (size_t)w > SIZE_MAX / (size_t)h) {
        a->failed = 1;
        return;
    }
    size_t n = (size_t)w * (size_t)h, cap = (size_t)cap_cells;
    l->pos_x = rw_arena_array(a, n, sizeof(int32_t));
    l->pos_y = rw_arena_array(a, n, sizeof(int32_t));
    l->jac = rw_arena_array(a, n, 4 * sizeof(int32_t));
    l->cell = rw_arena_array(a, n, sizeof(int32_t));
    l->cell_pix = rw_arena_array(a, cap, sizeof(int32_t));
    if (!l->pos_x || !l->pos_y || !l->jac || !l->cell || !l->cell_pix) {
        /* measuring, or the block is too small: nothing usable */
        l->pos_x = l->pos_y = l->jac = l->cell = l->cell_pix = NULL;
        return;
    }
    memset(l->pos_x, 0, n * sizeof(int32_t));
    memset(l->pos_y, 0, n * sizeof(int32_t));
    memset(l->jac, 0, 4 * n * sizeof(int32_t));
    for (size_t i = 0; i < n; i++)
        l->cell[i] = -1;
    for (size_t c = 0; c < cap; c++)
        l->cell_pix[c] = -1;
}

/* ---- writing ---- */

size_t rw_lut_serialized_size(const rw_lut *l)
{
    size_t npix = 0, ncell = 0, bytes = 0;
    if (!l || payload_sizes(l->w, l->h, l->gw, l->gh, &npix, &ncell, &bytes) != 0)
        return 0;
    return HDR_SIZE + bytes;
}

static uint8_t *put_array(uint8_t *p, const int32_t *v, size_t n)
{
    for (size_t i = 0; i < n; i++, p += 4)
        put_i32(p, v[i]);
    return p;
}

int rw_lut_serialize(const rw_lut *l, uint8_t *buf, size_t len)
{
    if (!l || !buf || !l->pos_x || !l->pos_y || !l->jac || !l->cell || !l->cell_pix)
        return RW_EINVAL;
    lut_header hd;
    header_from_lut(l, &hd);
    size_t npix = 0, ncell = 0, bytes = 0;
    if (check_fields(&hd, NULL, 0) != 0 || (long)hd.gw * hd.gh > l->cap_cells)
        return RW_EINVAL;
    (void)payload_sizes(l->w, l->h, l->gw, l->gh, &npix, &ncell, &bytes);
    for (size_t i = 0; i < npix; i++)
        if (l->cell[i] < -1 || l->cell[i] >= (int64_t)ncell)
            return RW_EINVAL;
    for (size_t c = 0; c < ncell; c++)
        if (l->cell_pix[c] < -1 || l->cell_pix[c] >= (int64_t)npix)
            return RW_EINVAL;
    if (len < HDR_SIZE + bytes)
        return RW_ENOMEM;

    uint8_t *p = buf + HDR_SIZE;
    p = put_array(p, l->pos_x, npix);
    p = put_array(p, l->pos_y, npix);
    p = put_array(p, l->jac, 4 * npix);
    p = put_array(p, l->cell, npix);
    (void)put_array(p, l->cell_pix, ncell);

    memset(buf, 0, HDR_SIZE);
    memcpy(buf + OFF_MAGIC, lut_magic, sizeof lut_magic);
    put_u32(buf + OFF_VERSION, hd.version);
    put_u32(buf + OFF_HDR_SIZE, hd.hdr_size);
    put_i32(buf + OFF_W, hd.w);
    put_i32(buf + OFF_H, hd.h);
    put_i32(buf + OFF_IN_W, hd.in_w);
    put_i32(buf + OFF_IN_H, hd.in_h);
    put_i32(buf + OFF_GW, hd.gw);
    put_i32(buf + OFF_GH, hd.gh);
    put_f64(buf + OFF_CELL_M, hd.cell_m);
    put_f64(buf + OFF_GX0, hd.gx0);
    put_f64(buf + OFF_GY0, hd.gy0);
    put_i32(buf + OFF_IN_WIDTH, hd.in.width);
    put_i32(buf + OFF_IN_HEIGHT, hd.in.height);
    const double ind[] = {hd.in.fx, hd.in.fy, hd.in.cx, hd.in.cy, hd.in.k1,
                          hd.in.k2, hd.in.p1, hd.in.p2, hd.in.k3};
    for (int k = 0; k < 9; k++)
        put_f64(buf + OFF_IN_DOUBLES + 8 * k, ind[k]);
    const double pd[] = {hd.pose.lat_deg, hd.pose.lon_deg,   hd.pose.height_m,
                         hd.pose.yaw_deg, hd.pose.pitch_deg, hd.pose.roll_deg};
    for (int k = 0; k < 6; k++)
        put_f64(buf + OFF_POSE + 8 * k, pd[k]);
    put_f64(buf + OFF_R, hd.R);
    put_f64(buf + OFF_Q0_LAT, hd.q0_lat);
    put_f64(buf + OFF_Q0_LON, hd.q0_lon);
    put_u64(buf + OFF_N_GROUND, (uint64_t)hd.n_ground);
    put_u64(buf + OFF_PAYLOAD_BYTES, hd.payload_bytes);
    put_u32(buf + OFF_PAYLOAD_CRC, rw_crc32(0, buf + HDR_SIZE, bytes));
    put_u32(buf + OFF_HDR_CRC, rw_crc32(0, buf, OFF_HDR_CRC));
    return 0;
}

/* ---- reading ---- */

int rw_lut_peek(const uint8_t *buf, size_t len, rw_lut_info *info, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!info)
        return fail(err, errlen, RW_EINVAL, "no info to fill");
    lut_header hd;
    int rc = parse_header(buf, len, &hd, err, errlen);
    if (rc)
        return rc;
    info->version = (int)hd.version;
    info->w = hd.w;
    info->h = hd.h;
    info->in_w = hd.in_w;
    info->in_h = hd.in_h;
    info->gw = hd.gw;
    info->gh = hd.gh;
    info->cell_m = hd.cell_m;
    info->in = hd.in;
    info->pose = hd.pose;
    info->q0_lat = hd.q0_lat;
    info->q0_lon = hd.q0_lon;
    return 0;
}

static void get_array(int32_t *v, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++, p += 4)
        v[i] = get_i32(p);
}

int rw_lut_deserialize(rw_lut *l, const uint8_t *buf, size_t len, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!l || !l->pos_x || !l->pos_y || !l->jac || !l->cell || !l->cell_pix)
        return fail(err, errlen, RW_EINVAL, "the table to load into is not laid out in memory");
    lut_header hd;
    int rc = parse_header(buf, len, &hd, err, errlen);
    if (rc)
        return rc;
    if (hd.w != l->w || hd.h != l->h)
        return fail(err, errlen, RW_ESIZE,
                    "table is for a %" PRId32 "x%" PRId32 " working frame, this run uses %dx%d",
                    hd.w, hd.h, l->w, l->h);
    size_t npix = 0, ncell = 0, bytes = 0;
    (void)payload_sizes(hd.w, hd.h, hd.gw, hd.gh, &npix, &ncell, &bytes);
    if (l->cap_cells < 0 || (uint64_t)ncell > (uint64_t)l->cap_cells)
        return fail(err, errlen, RW_ESIZE,
                    "table's ground raster is %" PRId32 "x%" PRId32
                    " = %zu cells, this run has room for %ld",
                    hd.gw, hd.gh, ncell, l->cap_cells);
    size_t have = len - HDR_SIZE;
    if (have < bytes)
        return fail(err, errlen, RW_ETRUNC, "truncated: %zu of %zu payload bytes", have, bytes);
    if (have > bytes)
        return fail(err, errlen, RW_EFORMAT, "%zu bytes of unexpected data after the table",
                    have - bytes);
    const uint8_t *pl = buf + HDR_SIZE;
    if (rw_crc32(0, pl, bytes) != hd.payload_crc)
        return fail(err, errlen, RW_ECHECKSUM, "checksum mismatch: the table is damaged");

    const uint8_t *pcell = pl + 4 * (6 * npix), *pcpix = pl + 4 * (7 * npix);
    for (size_t i = 0; i < npix; i++) {
        int32_t c = get_i32(pcell + 4 * i);
        if (c < -1 || (int64_t)c >= (int64_t)ncell)
            return fail(err, errlen, RW_EFORMAT,
                        "pixel %zu names raster cell %" PRId32 ", the raster has %zu", i, c, ncell);
    }
    for (size_t k = 0; k < ncell; k++) {
        int32_t p = get_i32(pcpix + 4 * k);
        if (p < -1 || (int64_t)p >= (int64_t)npix)
            return fail(err, errlen, RW_EFORMAT,
                        "raster cell %zu names pixel %" PRId32 ", the frame has %zu", k, p, npix);
    }

    /* Everything passed: load. */
    l->in_w = hd.in_w;
    l->in_h = hd.in_h;
    l->gw = hd.gw;
    l->gh = hd.gh;
    l->cell_m = hd.cell_m;
    l->gx0 = hd.gx0;
    l->gy0 = hd.gy0;
    l->in = hd.in;
    l->pose = hd.pose;
    l->R = hd.R;
    l->q0_lat = hd.q0_lat;
    l->q0_lon = hd.q0_lon;
    l->n_ground = (long)hd.n_ground;
    get_array(l->pos_x, pl, npix);
    get_array(l->pos_y, pl + 4 * npix, npix);
    get_array(l->jac, pl + 4 * (2 * npix), 4 * npix);
    get_array(l->cell, pcell, npix);
    get_array(l->cell_pix, pcpix, ncell);
    for (size_t k = ncell; k < (size_t)l->cap_cells; k++)
        l->cell_pix[k] = -1;
    return 0;
}
