/* test_regmap.c - the Modbus register map: downsampling against a double
 * reference, the image and its decoding, sequence numbers, and the request
 * rules (functions, blocks, quantities, setting ranges) on valid and broken
 * PDUs. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_regmap.h"

static uint32_t rng = 12345;
static uint32_t rnd(void)
{
    rng = rng * 1664525u + 1013904223u;
    return rng >> 8;
}

/* Exact area average in doubles: integrate over each cell's rectangle. */
static void ref_downsample(const uint8_t *src, int w, int h, uint8_t *grid, int gw, int gh)
{
    for (int cy = 0; cy < gh; cy++)
        for (int cx = 0; cx < gw; cx++) {
            double x0 = (double)cx * w / gw, x1 = (double)(cx + 1) * w / gw;
            double y0 = (double)cy * h / gh, y1 = (double)(cy + 1) * h / gh;
            double s = 0;
            for (int y = (int)floor(y0); y < h && y < y1; y++)
                for (int x = (int)floor(x0); x < w && x < x1; x++) {
                    double ox = fmin(x + 1, x1) - fmax(x, x0), oy = fmin(y + 1, y1) - fmax(y, y0);
                    if (ox > 0 && oy > 0)
                        s += src[y * w + x] * ox * oy;
                }
            double mean = s / ((x1 - x0) * (y1 - y0));
            grid[cy * gw + cx] = (uint8_t)floor(mean + 0.5 + 1e-9);
        }
}

static void test_downsample(void **state)
{
    (void)state;
    int sizes[][4] = {{480, 270, 64, 36},   {7, 5, 3, 2},         {3, 2, 7, 5},
                      {100, 100, 100, 100}, {1920, 1080, 64, 36}, {31, 17, 1, 1},
                      {640, 360, 256, 256}};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        int w = sizes[k][0], h = sizes[k][1], gw = sizes[k][2], gh = sizes[k][3];
        uint8_t *src = malloc((size_t)w * h), *a = malloc((size_t)gw * gh),
                *b = malloc((size_t)gw * gh);
        for (int i = 0; i < w * h; i++)
            src[i] = (uint8_t)(k == 3 ? (uint32_t)i % 256 : rnd() % 256);
        rw_regmap_downsample(src, w, h, a, gw, gh);
        ref_downsample(src, w, h, b, gw, gh);
        int worst = 0;
        for (int i = 0; i < gw * gh; i++)
            worst = abs(a[i] - b[i]) > worst ? abs(a[i] - b[i]) : worst;
        assert_int_equal(worst, 0);
        if (w == gw && h == gh) /* same size: identity */
            assert_memory_equal(a, src, (size_t)w * h);
        free(src);
        free(a);
        free(b);
    }
    /* a constant plane stays constant */
    uint8_t c[480 * 270], g[64 * 36];
    memset(c, 200, sizeof c);
    rw_regmap_downsample(c, 480, 270, g, 64, 36);
    for (int i = 0; i < 64 * 36; i++)
        assert_int_equal(g[i], 200);
}

static rw_alert sample_alert(int id, double lat, double lon)
{
    rw_alert a;
    memset(&a, 0, sizeof a);
    a.id = (uint16_t)id;
    a.raised = 1;
    a.seen = 1;
    a.obs.has_geo = 1;
    a.obs.lat_deg = lat;
    a.obs.lon_deg = lon;
    a.obs.area = 706.4;
    a.obs.peak_l = 0.9876;
    a.obs.mean_l = 0.6714;
    a.obs.speed_m_s = 0.8349;
    a.obs.heading_deg = 359.97;
    a.first_seen_s = 4.0;
    a.last_seen_s = 123.45;
    a.confidence = 0.516;
    a.rev = 7;
    return a;
}

static void test_alert_quantisation(void **state)
{
    (void)state;
    rw_alert a = sample_alert(3, 26.7934512, -80.0316381);
    rw_regmap_alert q;
    rw_regmap_alert_from(&a, &q);
    assert_int_equal(q.id, 3);
    assert_int_equal(q.flags, RW_AL_FLAG_SEEN | RW_AL_FLAG_GEO);
    assert_int_equal(q.lat_e7, 267934512);
    assert_int_equal(q.lon_e7, -800316381);
    assert_int_equal(q.area, 706);
    assert_int_equal(q.peak_pm, 988);
    assert_int_equal(q.mean_pm, 671);
    assert_int_equal(q.speed_cms, 83);
    assert_int_equal(q.heading_dd, 0); /* 359.97 rounds to 360.0 = 0 */
    assert_int_equal(q.first_ds, 40);
    assert_int_equal(q.last_ds, 1235);
    assert_int_equal(q.conf_pct, 52);
    assert_int_equal(q.rev, 7);
    /* saturation and no position */
    a.obs.has_geo = 0;
    a.obs.area = 1e12;
    a.obs.speed_m_s = -1;
    a.seen = 0;
    rw_regmap_alert_from(&a, &q);
    assert_int_equal(q.flags, 0);
    assert_int_equal(q.lat_e7, 0);
    assert_int_equal(q.area, 4294967295u);
    assert_int_equal(q.speed_cms, 0);
}

/* The image decodes back to what went in; every block where the map says. */
static void test_image_roundtrip(void **state)
{
    (void)state;
    static rw_regmap_snapshot s, d;
    assert_int_equal(rw_regmap_init(&s, 4, 5, 3), RW_OK); /* odd cell count */
    assert_int_equal(rw_regmap_init(&s, 0, 5, 3), RW_EINVAL);
    assert_int_equal(rw_regmap_init(&s, 4, 257, 256), RW_EINVAL);
    assert_int_equal(rw_regmap_init(&s, 4, 5, 3), RW_OK);
    s.state = RW_STATE_RUNNING;
    s.uptime_s = 70000;
    s.frames = 123456;
    s.dropped = 2;
    s.fps_x100 = 2997;
    s.stream_ds = 99999;
    s.start_unix = 1780000000u;
    s.coords = 1;
    s.pose = RW_POSE_STALE;
    s.pose_age_ds = 123;
    s.glare_pm = 351;
    s.settings_gen = 4;
    rw_alert a[2] = {sample_alert(1, -33.8567844, 151.2152967), sample_alert(2, 26.79, -80.03)};
    const rw_alert *l[2] = {&a[0], &a[1]};
    rw_regmap_set_alerts(&s, l, 2, 3);
    uint8_t grid[15];
    for (int i = 0; i < 15; i++)
        grid[i] = (uint8_t)(17 * i);
    rw_regmap_set_heatmap(&s, grid, 555, 100000);
    int n = rw_regmap_ir_count(4, 5, 3);
    assert_int_equal(n, RW_IR_HEAT_DATA + 8);
    uint16_t *ir = calloc((size_t)n, 2);
    rw_regmap_link link = {RW_LINK_NOISY, 9, 2, 77};
    rw_regmap_build(&s, &link, ir, n);
    rw_regmap_link lk;
    rw_regmap_decode_status(ir, &d, &lk);
    assert_int_equal(ir[RW_IR_VERSION], RW_REGMAP_VERSION);
    assert_int_equal(d.state, RW_STATE_RUNNING);
    assert_int_equal(d.uptime_s, 70000);
    assert_int_equal(ir[RW_IR_UPTIME], 1); /* high word first */
    assert_int_equal(ir[RW_IR_UPTIME + 1], 70000 - 65536);
    assert_int_equal(d.frames, 123456);
    assert_int_equal(d.dropped, 2);
    assert_int_equal(d.fps_x100, 2997);
    assert_int_equal(d.active, 3);
    assert_int_equal(d.n_alerts, 2);
    assert_int_equal(d.max_alerts, 4);
    assert_int_equal(d.seq, s.seq);
    assert_int_equal(d.heat_seq, s.heat_seq);
    assert_int_equal(d.stream_ds, 99999);
    assert_int_equal(d.start_unix, 1780000000u);
    assert_int_equal(d.coords, 1);
    assert_int_equal(d.pose, RW_POSE_STALE);
    assert_int_equal(d.pose_age_ds, 123);
    assert_int_equal(d.glare_pm, 351);
    assert_int_equal(d.settings_gen, 4);
    assert_int_equal(d.heat_w, 5);
    assert_int_equal(d.heat_h, 3);
    assert_int_equal(lk.state, RW_LINK_NOISY);
    assert_int_equal(lk.bad, 9);
    assert_int_equal(lk.reopens, 2);
    assert_int_equal(lk.requests, 77);
    assert_int_equal(ir[RW_IR_ALERT_STRIDE_REG], RW_ALERT_STRIDE);
    assert_int_equal(ir[RW_IR_ALERT_BASE_REG], RW_IR_ALERTS);
    assert_int_equal(ir[RW_IR_HEAT_BASE_REG], RW_IR_HEAT);
    for (int i = 0; i < 2; i++) {
        rw_regmap_alert q, e;
        rw_regmap_decode_alert(ir + RW_IR_ALERTS + i * RW_ALERT_STRIDE, &q);
        rw_regmap_alert_from(&a[i], &e);
        assert_memory_equal(&q, &e, sizeof q);
    }
    rw_regmap_alert q;
    rw_regmap_decode_alert(ir + RW_IR_ALERTS + 2 * RW_ALERT_STRIDE, &q);
    assert_int_equal(q.id, 0); /* empty slot */
    /* negative latitude: two's complement, high word first */
    assert_int_equal(ir[RW_IR_ALERTS + RW_AL_LAT], (uint16_t)((uint32_t)-338567844 >> 16));
    /* heatmap header and cells: even cell in the high byte, odd count padded */
    assert_int_equal(ir[RW_IR_HEAT + RW_HT_W], 5);
    assert_int_equal(ir[RW_IR_HEAT + RW_HT_H], 3);
    assert_int_equal(rw_regmap_u32(ir + RW_IR_HEAT + RW_HT_TIME), 555);
    assert_int_equal(ir[RW_IR_HEAT + RW_HT_FRAMES], 65535);
    assert_int_equal(ir[RW_IR_HEAT_DATA], (0 << 8) | 17);
    assert_int_equal(ir[RW_IR_HEAT_DATA + 7], (238 << 8) | 0);
    uint8_t back[15];
    rw_regmap_unpack_heat(ir + RW_IR_HEAT_DATA, 15, back);
    assert_memory_equal(back, grid, 15);
    /* copy keeps everything the image needs */
    rw_regmap_copy(&d, &s);
    uint16_t *ir2 = calloc((size_t)n, 2);
    rw_regmap_build(&d, &link, ir2, n);
    assert_memory_equal(ir, ir2, (size_t)n * 2);
    /* too small an image: untouched */
    memset(ir2, 0x5A, (size_t)n * 2);
    rw_regmap_build(&d, &link, ir2, n - 1);
    assert_int_equal(ir2[0], 0x5A5A);
    free(ir);
    free(ir2);
}

/* seq changes exactly when alert or heatmap registers change. */
static void test_sequence_numbers(void **state)
{
    (void)state;
    static rw_regmap_snapshot s;
    rw_regmap_init(&s, 2, 4, 2);
    uint16_t seq = s.seq, hs = s.heat_seq;
    rw_alert a = sample_alert(1, 1, 2);
    const rw_alert *l[3] = {&a, &a, &a};
    rw_regmap_set_alerts(&s, l, 1, 1);
    assert_int_equal(s.seq, (uint16_t)(seq + 1));
    rw_regmap_set_alerts(&s, l, 1, 1); /* same: no change */
    assert_int_equal(s.seq, (uint16_t)(seq + 1));
    a.last_seen_s += 1; /* a register changes */
    rw_regmap_set_alerts(&s, l, 1, 1);
    assert_int_equal(s.seq, (uint16_t)(seq + 2));
    rw_regmap_set_alerts(&s, l, 3, 3); /* more than the slots: 2 listed */
    assert_int_equal(s.n_alerts, 2);
    assert_int_equal(s.seq, (uint16_t)(seq + 3));
    rw_regmap_set_alerts(&s, l, 0, 0); /* cleared */
    assert_int_equal(s.seq, (uint16_t)(seq + 4));
    uint8_t g[8] = {0};
    rw_regmap_set_heatmap(&s, g, 10, 5); /* all zero, as at init: no change */
    assert_int_equal(s.heat_seq, hs);
    assert_int_equal(s.seq, (uint16_t)(seq + 4));
    g[7] = 1;
    rw_regmap_set_heatmap(&s, g, 20, 6);
    assert_int_equal(s.heat_seq, (uint16_t)(hs + 1));
    assert_int_equal(s.seq, (uint16_t)(seq + 5));
}

static rw_regmap_ground sample_ground(void)
{
    rw_regmap_ground g;
    memset(&g, 0, sizeof g);
    g.flags = RW_GR_FLAG_DRONE | RW_GR_FLAG_FOOTPRINT;
    g.lat_deg = -33.85678444;
    g.lon_deg = 151.21529666;
    g.height_m = 45.26;
    g.heading_deg = -90.04; /* 269.96 */
    g.pitch_deg = -50.06;
    double u[4] = {0, 64, 64, 0}, v[4] = {3, 3, 36, 36};
    for (int k = 0; k < 4; k++) {
        g.pt[k].u = u[k];
        g.pt[k].v = v[k];
        g.pt[k].lat_deg = -33.8567 - 0.0001 * k;
        g.pt[k].lon_deg = 151.2153 + 0.00012345678 * k;
    }
    return g;
}

/* The ground block: registers where the map says, the decoder's units,
 * rounding and saturation, flags that zero what they do not cover, and its
 * own sequence number. */
static void test_ground_block(void **state)
{
    (void)state;
    static rw_regmap_snapshot s, d;
    assert_int_equal(rw_regmap_init(&s, 4, 64, 36), RW_OK);
    int n = rw_regmap_ir_count(4, 64, 36);
    uint16_t *ir = calloc((size_t)n, 2);
    rw_regmap_build(&s, NULL, ir, n);
    assert_int_equal(ir[RW_IR_GROUND_BASE_REG], RW_IR_GROUND);
    for (int k = 0; k < RW_IR_GROUND_LEN; k++) /* no pose: all 0 */
        assert_int_equal(ir[RW_IR_GROUND + k], 0);
    rw_regmap_ground g = sample_ground(), b;
    uint16_t seq = s.ground.seq;
    rw_regmap_set_ground(&s, &g);
    assert_int_equal(s.ground.seq, (uint16_t)(seq + 1));
    rw_regmap_build(&s, NULL, ir, n);
    const uint16_t *r = ir + RW_IR_GROUND;
    assert_int_equal(r[RW_GR_SEQ], s.ground.seq);
    assert_int_equal(r[RW_GR_FLAGS], 3);
    assert_int_equal((int32_t)rw_regmap_u32(r + RW_GR_LAT), -338567844);
    assert_int_equal(r[RW_GR_LAT], (uint16_t)((uint32_t)-338567844 >> 16)); /* high word first */
    assert_int_equal((int32_t)rw_regmap_u32(r + RW_GR_LON), 1512152967);
    assert_int_equal(r[RW_GR_HEIGHT], 453);
    assert_int_equal(r[RW_GR_HEADING], 2700);
    assert_int_equal(r[RW_GR_PITCH], (uint16_t)-501); /* i16, two's complement */
    assert_int_equal(r[RW_GR_POINTS + RW_GR_PT_STRIDE + RW_GR_PT_U], 6400);
    assert_int_equal(r[RW_GR_POINTS + RW_GR_PT_STRIDE + RW_GR_PT_V], 300);
    assert_int_equal((int32_t)rw_regmap_u32(r + RW_GR_POINTS + 3 * RW_GR_PT_STRIDE + RW_GR_PT_LON),
                     1512156704);
    rw_regmap_decode_ground(r, &b);
    assert_int_equal(b.seq, s.ground.seq);
    assert_int_equal(b.flags, g.flags);
    assert_true(fabs(b.lat_deg - g.lat_deg) <= 0.5e-7 && fabs(b.lon_deg - g.lon_deg) <= 0.5e-7);
    assert_true(fabs(b.height_m - 45.3) < 1e-9);
    assert_true(fabs(b.heading_deg - 270.0) < 1e-9);
    assert_true(fabs(b.pitch_deg - -50.1) < 1e-9);
    for (int k = 0; k < 4; k++) {
        assert_true(fabs(b.pt[k].u - g.pt[k].u) < 1e-9 && fabs(b.pt[k].v - g.pt[k].v) < 1e-9);
        assert_true(fabs(b.pt[k].lat_deg - g.pt[k].lat_deg) <= 0.5e-7);
        assert_true(fabs(b.pt[k].lon_deg - g.pt[k].lon_deg) <= 0.5e-7);
    }
    /* the snapshot holds what the registers say; copying keeps it */
    assert_memory_equal(&s.ground, &b, sizeof b);
    rw_regmap_copy(&d, &s);
    uint16_t *ir2 = calloc((size_t)n, 2);
    rw_regmap_build(&d, NULL, ir2, n);
    assert_memory_equal(ir + RW_IR_GROUND, ir2 + RW_IR_GROUND, RW_IR_GROUND_LEN * 2);
    /* the same again, or a change below the registers' resolution: no change */
    seq = s.ground.seq;
    rw_regmap_set_ground(&s, &g);
    g.lat_deg += 1e-9;
    g.pt[2].u += 0.001;
    rw_regmap_set_ground(&s, &b);
    rw_regmap_set_ground(&s, &g);
    assert_int_equal(s.ground.seq, seq);
    g.pt[2].lon_deg += 1e-7; /* one register */
    rw_regmap_set_ground(&s, &g);
    assert_int_equal(s.ground.seq, (uint16_t)(seq + 1));
    /* no footprint: the points are 0; nothing valid: everything is 0 */
    g.flags = RW_GR_FLAG_DRONE;
    rw_regmap_set_ground(&s, &g);
    assert_int_equal(s.ground.seq, (uint16_t)(seq + 2));
    rw_regmap_build(&s, NULL, ir, n);
    for (int k = RW_GR_POINTS; k < RW_IR_GROUND_LEN; k++)
        assert_int_equal(r[k], 0);
    assert_int_equal(r[RW_GR_HEIGHT], 453);
    g.flags = 0;
    rw_regmap_set_ground(&s, &g);
    rw_regmap_build(&s, NULL, ir, n);
    assert_int_equal(r[RW_GR_SEQ], (uint16_t)(seq + 3));
    for (int k = 1; k < RW_IR_GROUND_LEN; k++)
        assert_int_equal(r[k], 0);
    /* saturation: heights, pitches and grid positions out of range */
    g = sample_ground();
    g.height_m = 1e6;
    g.pitch_deg = -4000;
    g.pt[1].u = 1000;
    g.pt[0].v = -3;
    g.heading_deg = 359.97; /* rounds to 360.0 = 0 */
    rw_regmap_set_ground(&s, &g);
    rw_regmap_build(&s, NULL, ir, n);
    assert_int_equal(r[RW_GR_HEIGHT], 65535);
    assert_int_equal(r[RW_GR_PITCH], (uint16_t)INT16_MIN);
    assert_int_equal(r[RW_GR_POINTS + RW_GR_PT_STRIDE + RW_GR_PT_U], 65535);
    assert_int_equal(r[RW_GR_POINTS + RW_GR_PT_V], 0);
    assert_int_equal(r[RW_GR_HEADING], 0);
    free(ir);
    free(ir2);
}

/* rw_regmap_grid_to_work is the mapping of rw_regmap_downsample: a single
 * bright pixel lights exactly the cells whose mapped rectangle overlaps it. */
static void test_grid_to_work(void **state)
{
    (void)state;
    int sizes[][4] = {{480, 270, 64, 36}, {7, 5, 3, 2}, {3, 2, 7, 5}, {1920, 1080, 64, 36}};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        int w = sizes[k][0], h = sizes[k][1], gw = sizes[k][2], gh = sizes[k][3];
        uint8_t *src = calloc((size_t)w * h, 1), *g = malloc((size_t)gw * gh);
        for (int t = 0; t < 20; t++) {
            int px = (int)(rnd() % (uint32_t)w), py = (int)(rnd() % (uint32_t)h);
            src[(size_t)py * w + px] = 255;
            rw_regmap_downsample(src, w, h, g, gw, gh);
            src[(size_t)py * w + px] = 0;
            for (int j = 0; j < gh; j++)
                for (int i = 0; i < gw; i++) {
                    double x0, y0, x1, y1;
                    rw_regmap_grid_to_work(w, h, gw, gh, i, j, &x0, &y0);
                    rw_regmap_grid_to_work(w, h, gw, gh, i + 1, j + 1, &x1, &y1);
                    double ox = fmin(x1, px + 1) - fmax(x0, px),
                           oy = fmin(y1, py + 1) - fmax(y0, py);
                    /* the cell's share of the pixel, as a mean of 255 over its area */
                    double want = ox > 0 && oy > 0 ? 255 * ox * oy / ((x1 - x0) * (y1 - y0)) : 0;
                    assert_true(fabs(g[j * gw + i] - want) <= 0.5 + 1e-9);
                }
        }
        double x, y;
        rw_regmap_grid_to_work(w, h, gw, gh, gw, gh, &x, &y);
        assert_true(x == w && y == h);
        free(src);
        free(g);
    }
}

/* A ground for the footprint tests: working plane w x h with the ground
 * where lo <= y - slope x <= hi; lat = y, lon = x. */
typedef struct {
    double lo, hi, slope;
    int calls;
} fake_ground;

static int fake_at(void *ctx, double x, double y, double *lat, double *lon)
{
    fake_ground *f = ctx;
    f->calls++;
    double t = y - f->slope * x;
    if (t < f->lo || t > f->hi)
        return 0;
    *lat = y;
    *lon = x;
    return 1;
}

static void test_footprint(void **state)
{
    (void)state;
    rw_regmap_gpoint pt[4];
    /* all of it on the ground: the grid's corners */
    fake_ground all = {-1e9, 1e9, 0, 0};
    assert_int_equal(rw_regmap_footprint(100, 50, 10, 5, fake_at, &all, pt), 1);
    double cu[4] = {0, 10, 10, 0}, cv[4] = {0, 0, 5, 5}, cx[4] = {0, 100, 100, 0},
           cy[4] = {0, 0, 50, 50};
    for (int k = 0; k < 4; k++) {
        assert_true(pt[k].u == cu[k] && pt[k].v == cv[k]);
        assert_true(pt[k].lon_deg == cx[k] && pt[k].lat_deg == cy[k]);
    }
    /* a tilted horizon (roll): ground from y = 12 at the left edge, y = 22
     * at the right; grid lines at y = 0, 10, ..., 50: line 2 (y = 20) has
     * its right end in the sky, line 3 is the first with both ends down */
    fake_ground tilt = {12, 1e9, 0.1, 0};
    assert_int_equal(rw_regmap_footprint(100, 50, 10, 5, fake_at, &tilt, pt), 1);
    assert_true(pt[0].u == 0 && pt[0].v == 3 && pt[1].u == 10 && pt[1].v == 3);
    assert_true(pt[2].u == 10 && pt[2].v == 5 && pt[3].u == 0 && pt[3].v == 5);
    assert_true(pt[0].lat_deg == 30 && pt[1].lon_deg == 100 && pt[2].lat_deg == 50);
    /* ground in a band (the bottom rows beyond it too): lines 1 and 3 */
    fake_ground band = {5, 35, 0, 0};
    assert_int_equal(rw_regmap_footprint(100, 50, 10, 5, fake_at, &band, pt), 1);
    assert_true(pt[0].v == 1 && pt[1].v == 1 && pt[2].v == 3 && pt[3].v == 3);
    /* a single line on the ground, or none: no footprint */
    fake_ground one = {45, 1e9, 0, 0}, none = {1e9, 1e9, 0, 0};
    assert_int_equal(rw_regmap_footprint(100, 50, 10, 5, fake_at, &one, pt), 0);
    assert_int_equal(rw_regmap_footprint(100, 50, 10, 5, fake_at, &none, pt), 0);
    assert_true(none.calls <= 2 * 6);
}

static rw_regmap_limits limits(void)
{
    rw_regmap_limits l;
    uint16_t mn[RW_HR_COUNT] = {0, 0, 1, 0, 0, 0},
             mx[RW_HR_COUNT] = {1000, 0, 65535, 6000, 6000, 65535};
    memcpy(l.min, mn, sizeof mn);
    memcpy(l.max, mx, sizeof mx);
    return l;
}

static int chk(const uint8_t *pdu, int len, rw_regmap_req *r)
{
    rw_regmap_limits l = limits();
    return rw_regmap_check(pdu, len, 8, 64, 36, &l, r);
}

static int rd(int fc, int addr, int nb)
{
    uint8_t p[5] = {(uint8_t)fc, (uint8_t)(addr >> 8), (uint8_t)addr, (uint8_t)(nb >> 8),
                    (uint8_t)nb};
    rw_regmap_req r;
    return chk(p, 5, &r);
}

static void test_reads(void **state)
{
    (void)state;
    int heat_end = RW_IR_HEAT_DATA + 64 * 36 / 2; /* 2160 */
    assert_int_equal(rd(4, 0, RW_IR_STATUS_LEN), RW_MB_EX_NONE);
    assert_int_equal(rd(4, 0, RW_IR_STATUS_LEN + 1), RW_MB_EX_ILLEGAL_ADDRESS); /* past status */
    assert_int_equal(rd(4, 31, 2), RW_MB_EX_NONE);            /* 31 and 32, the glare */
    assert_int_equal(rd(4, 32, 2), RW_MB_EX_ILLEGAL_ADDRESS); /* overlaps the gap */
    assert_int_equal(rd(4, 35, 1), RW_MB_EX_ILLEGAL_ADDRESS); /* in the gap */
    assert_int_equal(rd(4, 80, 1), RW_MB_EX_ILLEGAL_ADDRESS); /* in the gap */
    assert_int_equal(rd(4, 99, 2), RW_MB_EX_ILLEGAL_ADDRESS); /* gap into alerts */
    /* the ground block, 40..73 */
    assert_int_equal(rd(4, RW_IR_GROUND, RW_IR_GROUND_LEN), RW_MB_EX_NONE);
    assert_int_equal(rd(4, 50, 1), RW_MB_EX_NONE);
    assert_int_equal(rd(4, 73, 1), RW_MB_EX_NONE);
    assert_int_equal(rd(4, RW_IR_GROUND, RW_IR_GROUND_LEN + 1), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(4, 74, 1), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(4, 39, 2), RW_MB_EX_ILLEGAL_ADDRESS);           /* gap into it */
    assert_int_equal(rd(4, 0, 74), RW_MB_EX_ILLEGAL_ADDRESS);           /* status + ground */
    assert_int_equal(rd(4, 72, 30), RW_MB_EX_ILLEGAL_ADDRESS);          /* into the alerts */
    assert_int_equal(rd(3, RW_IR_GROUND, 1), RW_MB_EX_ILLEGAL_ADDRESS); /* input only */
    assert_int_equal(rd(4, RW_IR_ALERTS, 120), RW_MB_EX_NONE);
    assert_int_equal(rd(4, RW_IR_ALERTS + 8 * RW_ALERT_STRIDE - 1, 1), RW_MB_EX_NONE);
    assert_int_equal(rd(4, RW_IR_ALERTS + 8 * RW_ALERT_STRIDE - 1, 2), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(4, RW_IR_HEAT, 125), RW_MB_EX_NONE);
    assert_int_equal(rd(4, heat_end - 125, 125), RW_MB_EX_NONE);
    assert_int_equal(rd(4, heat_end - 124, 125), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(4, 65535, 1), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(4, 65535, 125), RW_MB_EX_ILLEGAL_ADDRESS); /* wraps past 16 bits */
    assert_int_equal(rd(4, 0, 0), RW_MB_EX_ILLEGAL_VALUE);         /* quantity first */
    assert_int_equal(rd(4, 50, 126), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(rd(3, 0, RW_HR_COUNT), RW_MB_EX_NONE);
    assert_int_equal(rd(3, 1, RW_HR_COUNT), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(rd(3, 100, 1), RW_MB_EX_ILLEGAL_ADDRESS);
    /* truncated or overlong PDUs */
    uint8_t p[6] = {4, 0, 0, 0, 1, 0};
    rw_regmap_req r;
    assert_int_equal(chk(p, 3, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(chk(p, 6, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(chk(p, 0, &r), RW_MB_EX_ILLEGAL_FUNCTION);
    assert_int_equal(chk(p, 5, &r), RW_MB_EX_NONE);
    assert_false(r.write);
    assert_int_equal(r.fc, 4);
    assert_int_equal(r.nb, 1);
}

static void test_functions(void **state)
{
    (void)state;
    int illegal[] = {0x00, 0x01, 0x02, 0x05, 0x07, 0x0F, 0x16, 0x17, 0x2B, 0x41, 0x7F};
    for (size_t k = 0; k < sizeof illegal / sizeof illegal[0]; k++)
        assert_int_equal(rd(illegal[k], 0, 1), RW_MB_EX_ILLEGAL_FUNCTION);
    /* 0x80..0xFF are exception answers' codes: no answer (the exception
     * answer fc + 0x80 would wrap to fc - 0x80, another function's code;
     * found by fuzz/fuzz_modbus.c) */
    for (int fc = 0x80; fc <= 0xFF; fc++) {
        assert_int_equal(rd(fc, 0, 1), RW_MB_NO_REPLY);
        uint8_t one = (uint8_t)fc;
        rw_regmap_req r1;
        assert_int_equal(chk(&one, 1, &r1), RW_MB_NO_REPLY);
    }
    uint8_t id = 0x11;
    rw_regmap_req r;
    assert_int_equal(chk(&id, 1, &r), RW_MB_EX_NONE);
}

static int wr1(int addr, int val, rw_regmap_req *r)
{
    uint8_t p[5] = {6, (uint8_t)(addr >> 8), (uint8_t)addr, (uint8_t)(val >> 8), (uint8_t)val};
    return chk(p, 5, r);
}

static int wrn(int addr, int nb, const uint16_t *v, int bytes, int len, rw_regmap_req *r)
{
    uint8_t p[300];
    p[0] = 0x10;
    p[1] = (uint8_t)(addr >> 8);
    p[2] = (uint8_t)addr;
    p[3] = (uint8_t)(nb >> 8);
    p[4] = (uint8_t)nb;
    p[5] = (uint8_t)bytes;
    for (int i = 0; i < nb && 6 + 2 * i + 1 < (int)sizeof p; i++) {
        p[6 + 2 * i] = (uint8_t)(v[i] >> 8);
        p[7 + 2 * i] = (uint8_t)v[i];
    }
    return chk(p, len, r);
}

static void test_writes(void **state)
{
    (void)state;
    rw_regmap_req r;
    assert_int_equal(wr1(RW_HR_THRESHOLD, 600, &r), RW_MB_EX_NONE);
    assert_true(r.write && r.addr == 0 && r.nb == 1 && r.values[0] == 600);
    assert_int_equal(wr1(RW_HR_THRESHOLD, 1001, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_false(r.write);
    assert_int_equal(wr1(RW_HR_MIN_AREA, 0, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wr1(RW_HR_WINDOW, 0, &r), RW_MB_EX_NONE); /* the one length it has */
    assert_int_equal(wr1(RW_HR_WINDOW, 100, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wr1(RW_HR_PERSIST, 6001, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wr1(RW_HR_COUNT, 1, &r), RW_MB_EX_ILLEGAL_ADDRESS);
    assert_int_equal(wr1(1000, 1, &r), RW_MB_EX_ILLEGAL_ADDRESS);
    uint16_t v[6] = {500, 0, 200, 30, 40, 150};
    assert_int_equal(wrn(0, 6, v, 12, 18, &r), RW_MB_EX_NONE);
    assert_true(r.write && r.nb == 6 && r.values[5] == 150);
    assert_int_equal(wrn(3, 2, v + 3, 4, 10, &r), RW_MB_EX_NONE);
    assert_true(r.addr == 3 && r.values[1] == 40);
    /* one bad value refuses the whole write */
    uint16_t bad[6] = {500, 0, 200, 30, 40000, 150};
    assert_int_equal(wrn(0, 6, bad, 12, 18, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_false(r.write);
    /* past the last setting */
    assert_int_equal(wrn(4, 3, v, 6, 12, &r), RW_MB_EX_ILLEGAL_ADDRESS);
    /* byte count or length inconsistent, quantity out of range */
    assert_int_equal(wrn(0, 2, v, 3, 10, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wrn(0, 2, v, 4, 9, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wrn(0, 0, v, 0, 6, &r), RW_MB_EX_ILLEGAL_VALUE);
    uint16_t many[124] = {0};
    assert_int_equal(wrn(0, 124, many, 248, 6 + 248, &r), RW_MB_EX_ILLEGAL_VALUE);
    assert_int_equal(wrn(0, 1, v, 2, 5, &r), RW_MB_EX_ILLEGAL_VALUE); /* truncated */
}

/* Modbus TCP: protocol id 0, or the frame is not Modbus's (libmodbus
 * echoed protocol id 256 in the answer to a write; found by
 * fuzz/fuzz_modbus.c). */
static void test_tcp_frames(void **state)
{
    (void)state;
    uint8_t f[12] = {0x12, 0x34, 0, 0, 0, 6, 0xFF, 0x06, 0, 0, 0, 32};
    assert_true(rw_regmap_tcp_frame_ok(f, 12));
    f[2] = 1;
    assert_false(rw_regmap_tcp_frame_ok(f, 12));
    f[2] = 0;
    f[3] = 1;
    assert_false(rw_regmap_tcp_frame_ok(f, 12));
    f[3] = 0;
    f[5] = 9; /* libmodbus frames by the function code; the length is not checked */
    assert_true(rw_regmap_tcp_frame_ok(f, 12));
    assert_true(rw_regmap_tcp_frame_ok(f, 8)); /* unit id and a function code */
    assert_false(rw_regmap_tcp_frame_ok(f, 7));
}

/* Random PDUs never crash and never produce an accepted write outside the
 * settings or outside their ranges. */
static void test_random_pdus(void **state)
{
    (void)state;
    rw_regmap_limits l = limits();
    for (int it = 0; it < 200000; it++) {
        uint8_t p[256];
        int len = (int)(rnd() % 260);
        if (len > 256)
            len = 256;
        for (int i = 0; i < len; i++)
            p[i] = (uint8_t)rnd();
        if (len > 0 && rnd() % 2)
            p[0] = (uint8_t)(rnd() % 2 ? 0x10 : 0x06);
        rw_regmap_req r;
        int ex = rw_regmap_check(p, len, 8, 64, 36, &l, &r);
        assert_true(ex >= RW_MB_NO_REPLY && ex <= 3);
        assert_true((ex == RW_MB_NO_REPLY) == (len > 0 && p[0] >= 0x80));
        if (ex == RW_MB_EX_NONE && r.write) {
            assert_true(r.addr >= 0 && r.addr + r.nb <= RW_HR_COUNT && r.nb >= 1);
            for (int i = 0; i < r.nb; i++)
                assert_true(r.values[i] >= l.min[r.addr + i] && r.values[i] <= l.max[r.addr + i]);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_downsample),      cmocka_unit_test(test_alert_quantisation),
        cmocka_unit_test(test_image_roundtrip), cmocka_unit_test(test_sequence_numbers),
        cmocka_unit_test(test_reads),           cmocka_unit_test(test_functions),
        cmocka_unit_test(test_writes),          cmocka_unit_test(test_random_pdus),
        cmocka_unit_test(test_tcp_frames),      cmocka_unit_test(test_ground_block),
        cmocka_unit_test(test_grid_to_work),    cmocka_unit_test(test_footprint),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
