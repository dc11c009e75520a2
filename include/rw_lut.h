/* rw_lut.h - the sphere-embedding lookup table: for every working-resolution
 * pixel, its ground position in the azimuthal-equidistant plane about q0
 * (the paper's h = g_q0 o f), the 2x2 Jacobian of that map (the paper's dh)
 * and the ground-raster cell it falls in; for every cell of a metric ground
 * raster (where the shoreline and the distance transform are computed), the
 * pixel that sees it.
 *
 * Built by the platform (it needs GeographicLib) once per pose, applied by
 * the core with integer arithmetic only. Formats:
 *   pos_x, pos_y  int32 Q8 metres (east, north of q0; 1/256 m, +-8388 km)
 *   jac           int32 Q16 m per working pixel, 4 per pixel, row-major
 *                 [dE/du dE/dv; dN/du dN/dv]
 *   cell          int32 ground-raster index, -1 for sky or off the raster
 *   cell_pix      int32 working-pixel index per raster cell, -1 = unseen
 * The raster: gw x gh cells of cell_m metres, row 0 northmost; the centre
 * of cell (i, j) is (gx0 + i cell_m, gy0 - j cell_m) in the AEQD plane.
 *
 * Serialised form (rw_lut_serialize): a 256-byte little-endian header
 * (magic "RWLUT1\r\n", version, sizes, camera, pose, q0, raster, payload
 * CRC-32) followed by the arrays in the order above. See docs/embedding.md.
 */
#ifndef RW_LUT_H
#define RW_LUT_H

#include <stddef.h>
#include <stdint.h>

#include "rw_arena.h"
#include "rw_camera.h"

#define RW_LUT_VERSION 1

typedef struct {
    int w, h;       /* working resolution */
    int in_w, in_h; /* input frame size */
    int gw, gh;     /* raster in use (gw * gh <= cap_cells) */
    long cap_cells; /* raster capacity from layout */
    double cell_m, gx0, gy0;
    rw_intrinsics in;
    rw_pose pose;
    double R;
    double q0_lat, q0_lon;
    long n_ground; /* pixels that see the ground */
    int32_t *pos_x, *pos_y;
    int32_t *jac;
    int32_t *cell;
    int32_t *cell_pix;
} rw_lut;

void rw_lut_layout(rw_lut *l, rw_arena *a, int w, int h, long cap_cells);

/* CRC-32 (IEEE 802.3, reflected, as zlib), chainable: start with 0. */
uint32_t rw_crc32(uint32_t crc, const void *data, size_t len);

/* Bytes of the serialised table. */
size_t rw_lut_serialized_size(const rw_lut *l);
/* Write the table into buf (len >= rw_lut_serialized_size). */
int rw_lut_serialize(const rw_lut *l, uint8_t *buf, size_t len);

/* Read the header only (sizes), e.g. to check a table against a video
 * before loading it. err gets a reason on failure (bad magic, version,
 * sizes, truncated). */
typedef struct {
    int version, w, h, in_w, in_h, gw, gh;
    double cell_m;
    rw_intrinsics in;
    rw_pose pose;
    double q0_lat, q0_lon;
} rw_lut_info;
int rw_lut_peek(const uint8_t *buf, size_t len, rw_lut_info *info, char *err, size_t errlen);

/* Load into a laid-out table (its w, h and capacity must fit). Checks the
 * magic, version, sizes against l, the payload length and the CRC. */
int rw_lut_deserialize(rw_lut *l, const uint8_t *buf, size_t len, char *err, size_t errlen);

#endif
