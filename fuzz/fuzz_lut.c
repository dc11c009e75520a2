/* fuzz_lut.c - the lookup-table file as `ripwatch replay --lut FILE` reads
 * it: rw_lut_setup_file (read, rw_lut_peek, size checks, rw_lut_deserialize,
 * rw_pipeline_use_lut) into a real ground-mode pipeline, then frames through
 * that pipeline and the georeferenced regions, as the replay does.
 *
 * Input: one flags byte, then the file. A file is sealed by two CRC-32s
 * that random mutations almost never keep valid; so that the checks behind
 * them are reached, the flags ask the harness to recompute them:
 *   bit 0  recompute the header CRC (bytes 236..239)
 *   bit 1  recompute the payload CRC (bytes 232..235) over bytes 256..end
 *   bit 2  run with a ground raster capacity of exactly gw x gh cells
 *          ([ground] max_cells) instead of the default 2 w h
 *   bit 3  make the file as long as the header's sizes need (cut, or padded
 *          with zero bytes) and write that payload size into bytes 224..231,
 *          so that mutated sizes stay consistent (done first, up to 4 MB)
 * With the bits clear the file is used as it is (the CRC checks themselves).
 *
 * The pipeline is made for the table's input size (when that is at most
 * 128 x 128; else a 32 x 18 one, which must refuse the table) with
 * [input] max_side = the table's longer working side, so that a consistent
 * table fits.
 *
 * Properties checked:
 *   - a refusal is one non-empty line; nothing is used (p->lut stays NULL);
 *   - an accepted table has every pixel's cell in -1..gw gh - 1, every
 *     cell's pixel in -1..w h - 1, raster cells beyond gw gh marked -1, a
 *     raster inside the run's capacity, and serialises back to exactly the
 *     bytes of the file (the loader keeps everything it checked);
 *   - an accepted table can be used: three frames through rw_pipeline_push
 *     and rw_pipeline_finish succeed, and so does rw_georegions, whose
 *     numbers (what rips.json and rips.geojson print) are all finite, with
 *     areas >= 0 and latitudes inside -90..90. */
#include <math.h>

#include "fuzz_common.h"
#include "rw_config.h"
#include "rw_error.h"
#include "rw_georip.h"
#include "rw_lut.h"
#include "rw_lutsetup.h"
#include "rw_pipeline.h"

#define HDR 256
#define MAX_IN 128

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static int32_t get_i32(const uint8_t *p)
{
    return (int32_t)get_u32(p);
}

static void check_table(const rw_pipeline *p, const rw_lut *l, const uint8_t *file, size_t len)
{
    FUZZ_CHECK(p->lut == l, "the loaded table is not the one in use");
    FUZZ_CHECK(l->w == p->w && l->h == p->h, "table %dx%d in a %dx%d run", l->w, l->h, p->w, p->h);
    FUZZ_CHECK(l->gw >= 1 && l->gh >= 1 && (long)l->gw * l->gh <= l->cap_cells &&
                   l->cap_cells == p->cap_cells,
               "raster %dx%d, capacity %ld", l->gw, l->gh, l->cap_cells);
    long npix = (long)l->w * l->h, ncell = (long)l->gw * l->gh;
    for (long i = 0; i < npix; i++)
        FUZZ_CHECK(l->cell[i] >= -1 && l->cell[i] < ncell, "pixel %ld names cell %d of %ld", i,
                   (int)l->cell[i], ncell);
    for (long c = 0; c < l->cap_cells; c++) {
        if (c < ncell)
            FUZZ_CHECK(l->cell_pix[c] >= -1 && l->cell_pix[c] < npix, "cell %ld names pixel %d", c,
                       (int)l->cell_pix[c]);
        else
            FUZZ_CHECK(l->cell_pix[c] == -1, "unused cell %ld names pixel %d", c,
                       (int)l->cell_pix[c]);
    }
    FUZZ_CHECK(l->n_ground >= 0 && l->n_ground <= npix, "n_ground %ld", l->n_ground);
    size_t sz = rw_lut_serialized_size(l);
    FUZZ_CHECK(sz == len, "serialised size %zu, file %zu", sz, len);
    uint8_t *back = malloc(sz);
    FUZZ_CHECK(back != NULL, "out of memory");
    FUZZ_CHECK(rw_lut_serialize(l, back, sz) == RW_OK, "a loaded table cannot be written back");
    FUZZ_CHECK(memcmp(back, file, len) == 0, "the table written back differs from the file");
    free(back);
}

static void run_frames(rw_pipeline *p, const uint8_t *seed, size_t seed_len)
{
    size_t n = (size_t)p->in_w * p->in_h;
    uint8_t *pix = malloc(n);
    FUZZ_CHECK(pix != NULL, "out of memory");
    for (int t = 0; t < 3; t++) {
        /* a texture moving right by one pixel a frame, from the file's bytes */
        for (int y = 0; y < p->in_h; y++)
            for (int x = 0; x < p->in_w; x++)
                pix[(size_t)y * p->in_w + x] =
                    (uint8_t)(seed[((size_t)(x - t + 1024) * 7 + (size_t)y * 13) % seed_len] ^
                              (y * 5));
        rw_frame f;
        memset(&f, 0, sizeof f);
        f.fmt = RW_PIX_GRAY8;
        f.width = p->in_w;
        f.height = p->in_h;
        f.plane[0] = pix;
        f.stride[0] = p->in_w;
        if (t == 0)
            FUZZ_CHECK(rw_pipeline_set_background(p, &f) == RW_OK, "background refused");
        int rc = rw_pipeline_push(p, &f);
        FUZZ_CHECK(rc == RW_OK, "frame %d with an accepted table: %s", t, rw_strerror(rc));
    }
    free(pix);
    FUZZ_CHECK(rw_pipeline_finish(p) == RW_OK, "rw_pipeline_finish fails");
    int nr = p->regions.n;
    rw_georegion *g = calloc((size_t)(nr > 0 ? nr : 1), sizeof *g);
    FUZZ_CHECK(g != NULL, "out of memory");
    int rc = rw_georegions(p, g);
    FUZZ_CHECK(rc == RW_OK, "rw_georegions: %s", rw_strerror(rc));
    for (int r = 0; r < nr; r++) {
        /* what rips.json and rips.geojson print: finite numbers only */
        const rw_georegion *q = &g[r];
        FUZZ_CHECK(isfinite(q->area_m2) && q->area_m2 >= 0, "region %d area %g", r, q->area_m2);
        FUZZ_CHECK(isfinite(q->lat) && fabs(q->lat) <= 90 && isfinite(q->lon), "region %d at %g %g",
                   r, q->lat, q->lon);
        FUZZ_CHECK(isfinite(q->east) && isfinite(q->north) && isfinite(q->speed_m_s) &&
                       isfinite(q->heading_deg) && isfinite(q->offshore_m_s),
                   "region %d: a value is not finite", r);
        FUZZ_CHECK(q->npoly >= 0 && q->npoly <= 4 * p->regions.reg[r].area_px + 1,
                   "region %d outline of %d points", r, q->npoly);
        for (int k = 0; k < q->npoly; k++)
            FUZZ_CHECK(isfinite(q->poly_lat[k]) && isfinite(q->poly_lon[k]) &&
                           fabs(q->poly_lat[k]) <= 90,
                       "region %d outline point %d at %g %g", r, k, q->poly_lat[k], q->poly_lon[k]);
    }
    rw_georegions_free(g, nr);
    free(g);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    unsigned flags = data[0];
    size_t len = size - 1;
    if ((flags & 8) && len >= HDR) {
        long long w = get_i32(data + 1 + 16), h = get_i32(data + 1 + 20);
        long long gw = get_i32(data + 1 + 32), gh = get_i32(data + 1 + 36);
        if (w > 0 && h > 0 && gw > 0 && gh > 0 && w <= (1 << 20) && h <= (1 << 20) &&
            gw <= (1 << 20) && gh <= (1 << 20) && w * h <= (1 << 17) && gw * gh <= (1 << 17))
            len = HDR + (size_t)(4 * (7 * w * h + gw * gh)); /* at most 4 MB */
    }
    uint8_t *file = calloc(len ? len : 1, 1);
    FUZZ_CHECK(file != NULL, "out of memory");
    memcpy(file, data + 1, len < size - 1 ? len : size - 1);
    if ((flags & 8) && len >= HDR) {
        uint64_t pb = len - HDR;
        for (int k = 0; k < 8; k++)
            file[224 + k] = (uint8_t)(pb >> (8 * k));
    }
    if (len >= HDR && (flags & 2))
        put_u32(file + 232, rw_crc32(0, file + HDR, len - HDR));
    if (len >= HDR && (flags & 1))
        put_u32(file + 236, rw_crc32(0, file, 236));

    /* the run: sized for the table's frames when it states sensible ones */
    int in_w = 32, in_h = 18, max_side = 32;
    long max_cells = 0;
    rw_lut_info info;
    char err[512];
    if (rw_lut_peek(file, len, &info, err, sizeof err) == RW_OK && info.in_w <= MAX_IN &&
        info.in_h <= MAX_IN && info.w >= 1 && info.h >= 1) {
        in_w = info.in_w;
        in_h = info.in_h;
        max_side = info.w > info.h ? info.w : info.h;
        if (max_side < 16)
            max_side = 16;
        if ((flags & 4) && (long)info.gw * info.gh <= 4L * MAX_IN * MAX_IN)
            max_cells = (long)info.gw * info.gh;
    }
    rw_config c;
    rw_config_defaults(&c);
    c.ground_mode = 1;
    c.max_side = max_side;
    c.max_cells = (int)max_cells;
    c.step = 1;
    c.iterations = 4;
    c.threshold = 0;
    c.min_area_px = 1;
    c.min_area_m2 = 0;
    c.shore_interval = 1;
    size_t need = rw_pipeline_need(&c, in_w, in_h, 15.0);
    FUZZ_CHECK(need > 0, "pipeline for %dx%d cannot be sized", in_w, in_h);
    void *mem = malloc(need);
    FUZZ_CHECK(mem != NULL, "out of memory");
    rw_pipeline *p;
    FUZZ_CHECK(rw_pipeline_init(&p, mem, need, &c, in_w, in_h, 15.0) == RW_OK, "pipeline init");

    const char *path = fuzz_memfile(file, len);
    memset(err, 0x55, sizeof err);
    int rc = rw_lut_setup_file(p, path, err, sizeof err);
    if (rc != RW_OK) {
        fuzz_check_message(err, sizeof err, NULL);
        FUZZ_CHECK(p->lut == NULL, "a refused table is in use");
    } else {
        FUZZ_CHECK(get_i32(file + 24) == in_w && get_i32(file + 28) == in_h,
                   "a table for other frames was accepted");
        check_table(p, rw_pipeline_lut_slot(p, 0), file, len);
        run_frames(p, file, len);
    }
    free(mem);
    free(file);
    return 0;
}
