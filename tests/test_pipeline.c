/* test_pipeline.c - the one-block memory contract of the whole core loop,
 * and its behaviour on a small synthetic scene with a known offshore flow. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_pipeline.h"

#define GUARD 256

static double tex(double x, double y)
{
    return 22 * sin(x * 0.41 + 0.7 * sin(y * 0.13)) * cos(y * 0.37) + 14 * sin(x * 0.11 - y * 0.09);
}

/* YUV 4:2:0 frame k: sand in the bottom quarter, sea above; the sea
 * texture moves upwards (offshore) by `speed` px per frame in the middle
 * third of the width and downwards elsewhere. */
static void scene(uint8_t *Y, uint8_t *U, uint8_t *V, int w, int h, int k, double speed)
{
    int shore = h * 3 / 4;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            double v;
            if (j >= shore) {
                v = 180 + 0.3 * tex(i, j);
            } else {
                double s = (i > w / 3 && i < 2 * w / 3) ? speed : -speed;
                v = 100 + tex(i, j + s * k);
            }
            Y[j * w + i] = (uint8_t)lround(v);
        }
    int cw = w / 2;
    for (int j = 0; j < h / 2; j++)
        for (int i = 0; i < cw; i++) {
            int sand = 2 * j >= shore;
            U[j * cw + i] = sand ? 100 : 150; /* sand: warm; sea: blue-green */
            V[j * cw + i] = sand ? 145 : 100;
        }
}

/* The mean likelihood of the sea inside the offshore band and outside it
 * (8 px clear of the band's edges and 10 px of the frame's and the shore). */
static void band_means(const rw_pipeline *p, int W, int H, double *in, double *out)
{
    double si = 0, so = 0;
    int ni = 0, no = 0;
    for (int y = 10; y < H * 3 / 4 - 10; y++)
        for (int x = 10; x < W - 10; x++) {
            int l = p->lik[y * W + x];
            if (x > W / 3 + 8 && x < 2 * W / 3 - 8) {
                si += l;
                ni++;
            } else if (x < W / 3 - 8 || x > 2 * W / 3 + 8) {
                so += l;
                no++;
            }
        }
    *in = si / (ni * 255.0);
    *out = so / (no * 255.0);
}

static void test_block_is_exact_and_guarded(void **state)
{
    (void)state;
    int W = 160, H = 96;
    rw_config c;
    rw_config_defaults(&c);
    c.fusion_mode = RW_FUSION_SHARE; /* the share of frames keeps the bit planes */
    c.window_s = 2;
    size_t need = rw_pipeline_need(&c, W, H, 10);
    assert_true(need > 0);
    /* need includes one alignment unit for a block that does not start on an
     * aligned address. Too small by that unit: refused wherever the block
     * starts off one (1, 16 and 63 bytes past it), nothing written past the
     * size given; a byte less than the unit holds what the block's start
     * pads (an aligned start pads nothing and needs the unit less). */
    uint8_t *raw = malloc(need + RW_ALIGN + GUARD);
    uint8_t *aligned = raw + (RW_ALIGN - (uintptr_t)raw % RW_ALIGN) % RW_ALIGN;
    rw_pipeline *p;
    const size_t offs[4] = {0, 1, 16, RW_ALIGN - 1};
    for (int k = 0; k < 4; k++) {
        uint8_t *blk = aligned + offs[k];
        size_t pad = offs[k] ? RW_ALIGN - offs[k] : 0;
        size_t tight = need - RW_ALIGN + pad; /* the smallest block that fits from here */
        if (offs[k]) {
            memset(raw, 0xA5, need + RW_ALIGN + GUARD);
            assert_int_equal(rw_pipeline_init(&p, blk, need - RW_ALIGN, &c, W, H, 10), RW_ENOMEM);
            assert_null(p);
            for (size_t i = need - RW_ALIGN; i < need - RW_ALIGN + GUARD; i++)
                assert_int_equal(blk[i], 0xA5);
        }
        memset(raw, 0xA5, need + RW_ALIGN + GUARD);
        assert_int_equal(rw_pipeline_init(&p, blk, tight - 1, &c, W, H, 10), RW_ENOMEM);
        assert_null(p);
        for (size_t i = tight - 1; i < tight - 1 + GUARD; i++)
            assert_int_equal(blk[i], 0xA5);
        assert_int_equal(rw_pipeline_init(&p, blk, tight, &c, W, H, 10), RW_OK);
        for (size_t i = tight; i < tight + GUARD; i++)
            assert_int_equal(blk[i], 0xA5);
    }
    free(raw);
    uint8_t *mem = malloc(need + GUARD);
    /* Exact size works; the guard after it is never touched. */
    memset(mem, 0xA5, need + GUARD);
    assert_int_equal(rw_pipeline_init(&p, mem, need, &c, W, H, 10), RW_OK);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    for (int k = 0; k < 30; k++) {
        scene(Y, U, V, W, H, k, 0.4);
        if (k == 0)
            assert_int_equal(rw_pipeline_set_background(p, &f), RW_OK);
        assert_int_equal(rw_pipeline_push(p, &f), RW_OK);
    }
    assert_int_equal(rw_pipeline_finish(p), RW_OK);
    for (int i = 0; i < GUARD; i++)
        assert_int_equal(mem[need + i], 0xA5);
    /* A wrong frame size is refused, state intact. */
    rw_frame g = f;
    g.width = W - 2;
    assert_int_equal(rw_pipeline_push(p, &g), RW_ESIZE);
    assert_int_equal(p->st.frames, 30);
    /* The window costs exactly its bit planes: 20 frames of W*H/8 bytes. */
    c.window_s = 0;
    size_t need0 = rw_pipeline_need(&c, W, H, 10);
    size_t planes = 20 * (size_t)((W * H + 7) / 8);
    assert_true(need - need0 >= planes && need - need0 < planes + RW_ALIGN);
    free(Y);
    free(U);
    free(V);
    free(mem);
}

/* The middle band moves offshore: high likelihood there, low elsewhere,
 * and one region whose centroid is in the band and whose flow points up. */
static void test_offshore_band_is_found(void **state)
{
    (void)state;
    int W = 192, H = 128;
    rw_config c;
    rw_config_defaults(&c);
    c.fusion_mode = RW_FUSION_SHARE;
    c.min_area_px = 50;
    size_t need = rw_pipeline_need(&c, W, H, 10);
    void *mem = malloc(need);
    rw_pipeline *p;
    assert_int_equal(rw_pipeline_init(&p, mem, need, &c, W, H, 10), RW_OK);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    for (int k = 0; k < 40; k++) {
        scene(Y, U, V, W, H, k, 0.35);
        assert_int_equal(rw_pipeline_push(p, &f), RW_OK);
    }
    assert_int_equal(p->cfg.step, 2); /* step 0 (auto) without a pose */
    assert_int_equal(p->st.flow_frames, 40 - p->cfg.step);
    assert_int_equal(p->st.used_fallback, 0);
    assert_int_equal(p->st.side_used, RW_SIDE_BOTTOM);
    assert_int_equal(rw_pipeline_finish(p), RW_OK);
    double in, out;
    band_means(p, W, H, &in, &out);
    printf("likelihood in the offshore band %.2f, outside %.2f\n", in, out);
    assert_true(in > 0.7);
    assert_true(out < 0.1);
    assert_true(p->regions.n >= 1);
    const rw_region *r = &p->regions.reg[0];
    assert_true(r->cx > W / 3 && r->cx < 2 * W / 3);
    assert_true(r->dir_deg < 20 || r->dir_deg > 340);
    free(Y);
    free(U);
    free(V);
    free(mem);
}

/* The same scene in mode current (the default): after fusion.min_watch_s
 * the middle band's mean current points offshore with evidence, the sides'
 * points onshore and has none; one region in the band. Its current: the
 * band's own with fusion.relative = 0 (the default's choice in the image
 * plane); with 1 its excess over the water along the shore (the sides,
 * which run onshore), so more than the band's own and less than the two
 * speeds together. */
/* The offshore band scene, 150 frames at 10 frames/s, with configuration
 * c: the pipeline after its finish (mem to free). check_k >= 0: after that
 * frame the regions are updated and there must be none, nor any
 * likelihood. */
static rw_pipeline *band_run(const rw_config *c, int W, int H, void **mem, int check_k)
{
    size_t need = rw_pipeline_need(c, W, H, 10);
    *mem = malloc(need);
    rw_pipeline *p;
    assert_int_equal(rw_pipeline_init(&p, *mem, need, c, W, H, 10), RW_OK);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    for (int k = 0; k < 150; k++) {
        scene(Y, U, V, W, H, k, 0.35);
        assert_int_equal(rw_pipeline_push(p, &f), RW_OK);
        if (k == check_k) {
            assert_int_equal(rw_pipeline_update_regions(p), RW_OK);
            assert_int_equal(p->regions.n, 0);
            for (int i = 0; i < W * H; i++)
                assert_int_equal(p->lik[i], 0);
        }
    }
    assert_int_equal(rw_pipeline_finish(p), RW_OK);
    free(Y);
    free(U);
    free(V);
    return p;
}

static void test_offshore_band_current(void **state)
{
    (void)state;
    int W = 192, H = 128;
    rw_config c;
    rw_config_defaults(&c);
    assert_int_equal(c.fusion_mode, RW_FUSION_CURRENT);
    c.min_area_px = 50;
    c.step = 5;                               /* flow.step: mode current keeps its own time base */
    assert_int_equal(c.current_relative, -1); /* auto: relative with a pose */
    c.current_relative = 1;
    void *mem;
    /* at 8 s: not yet watched long enough, no evidence */
    rw_pipeline *p = band_run(&c, W, H, &mem, 80);
    assert_int_equal(p->cfg.step, 2); /* fusion.step_s 0.2 s at 10 frames/s, not flow.step */
    /* the automatic choices that go with the relative evidence: the wider
     * texture box, its flow gain, no core rule */
    assert_int_equal(p->cfg.texture_px, 4);
    assert_true(p->cfg.flow_gain == 1.06);
    assert_int_equal(p->cfg.need_core, 0);
    double in, out;
    band_means(p, W, H, &in, &out);
    printf("mode current: likelihood in the offshore band %.2f, outside %.2f, regions %d\n", in,
           out, p->regions.n);
    assert_true(in > 0.7);
    assert_true(out < 0.05);
    assert_true(p->regions.n >= 1);
    const rw_region *r = &p->regions.reg[0];
    assert_true(r->cx > W / 3 && r->cx < 2 * W / 3);
    printf("region: centroid %.1f,%.1f direction %.1f deg z %.1f cur %.3f (%.3f,%.3f)\n", r->cx,
           r->cy, r->dir_deg, r->z_peak, r->cur_w, r->cur_x, r->cur_y);
    assert_true(r->dir_deg < 20 || r->dir_deg > 340);
    assert_true(r->z_peak > 3 * c.evidence_z);
    double rel_w = r->cur_w;
    free(mem);
    c.current_relative = -1; /* auto in the image plane: absolute */
    p = band_run(&c, W, H, &mem, 80);
    assert_int_equal(p->cfg.current_relative, 0);
    assert_int_equal(p->cfg.texture_px, 2);
    assert_true(p->cfg.flow_gain == 1.10);
    assert_int_equal(p->cfg.need_core, 1);
    band_means(p, W, H, &in, &out);
    assert_true(in > 0.7);
    assert_true(out < 0.05);
    assert_true(p->regions.n >= 1);
    r = &p->regions.reg[0];
    printf("absolute: centroid %.1f,%.1f z %.1f cur %.3f; relative cur %.3f\n", r->cx, r->cy,
           r->z_peak, r->cur_w, rel_w);
    assert_true(r->cx > W / 3 && r->cx < 2 * W / 3);
    /* 0.35 px a frame, 0.70 a step of 2 frames; measured 0.59 (the flow's
     * smoothing across the band's edges, under fusion.flow_gain) */
    assert_true(r->cur_w > 0.55 && r->cur_w < 0.75);
    assert_true(r->z_peak > 3 * c.evidence_z);
    /* relative: the band's 0.59 and part of the sides' -0.59 (their water
     * near the band is slowed by the flow's smoothing); measured 0.88 */
    assert_true(rel_w > r->cur_w + 0.15 && rel_w < 2 * 0.70);
    free(mem);
}

static double cell_weight(const rw_pipeline *p, int x, int y)
{
    return p->cur_st[rw_current_cell_index(&p->cur, x, y)].weight;
}

/* fusion.margin_px: the cells within it of the frame's edge have no
 * samples, those just inside do; regions.need_core: a region whose best
 * cell stays under twice fusion.evidence_z is dropped, and kept without the
 * rule. */
static void test_current_margin_and_core(void **state)
{
    (void)state;
    int W = 192, H = 128;
    rw_config c;
    rw_config_defaults(&c);
    c.min_area_px = 50;
    /* the margin is the frame's: without the camera's compensation the
     * frame is the anchor's, in which the cells lie */
    c.motion_compensate = 0;
    /* the cells' own samples (relative, a cell near the margin has no
     * reference on its side: test_current.c test_reference) */
    c.current_relative = 0;
    assert_int_equal(c.margin_px, 16);
    assert_int_equal(c.need_core, -1); /* auto: the rule, on the absolute evidence */
    void *mem;
    rw_pipeline *p = band_run(&c, W, H, &mem, -1);
    assert_int_equal(p->cfg.need_core, 1);
    for (int x = 0; x < 12; x += 4) /* cells wholly in the margin: left, right, top */
        for (int y = 20; y < 80; y += 4) {
            assert_true(cell_weight(p, x, y) == 0);
            assert_true(cell_weight(p, W - 1 - x, y) == 0);
            assert_true(cell_weight(p, y + 20, x) == 0);
        }
    for (int y = 24; y < 80; y += 4) /* the water inside it */
        assert_true(cell_weight(p, 20, y) > 0 && cell_weight(p, W - 21, y) > 0);
    assert_true(p->regions.n >= 1);
    double zpeak = p->regions.reg[0].z_peak;
    free(mem);

    c.margin_px = 0; /* every pixel gives samples */
    p = band_run(&c, W, H, &mem, -1);
    assert_true(cell_weight(p, 0, 40) > 0 && cell_weight(p, W - 1, 40) > 0 &&
                cell_weight(p, 60, 0) > 0);
    free(mem);

    c.margin_px = 16;
    c.evidence_z = zpeak * 0.6; /* the region is above the threshold, no cell reaches 2x */
    p = band_run(&c, W, H, &mem, -1);
    printf("best cell %.1f, evidence_z %.1f: %d regions with the core rule\n", zpeak, c.evidence_z,
           p->regions.n);
    assert_int_equal(p->regions.n, 0);
    free(mem);
    c.need_core = 0;
    p = band_run(&c, W, H, &mem, -1);
    assert_true(p->regions.n >= 1);
    assert_true(p->regions.reg[0].z_peak < 2 * c.evidence_z);
    free(mem);
}

/* A lookup table whose ground raster is within the block's cells but longer
 * a side than the ground shoreline's buffers was used, and then every flow
 * frame failed with "value out of range" (found by fuzz/fuzz_lut.c): it is
 * refused when it is set. */
static void test_ground_raster_must_fit(void **state)
{
    (void)state;
    int W = 32, H = 18;
    rw_config c;
    rw_config_defaults(&c);
    c.ground_mode = 1;
    c.fusion_mode = RW_FUSION_SHARE;
    c.max_side = 32;
    c.step = 1;
    size_t need = rw_pipeline_need(&c, W, H, 15);
    void *mem = malloc(need);
    rw_pipeline *p;
    assert_int_equal(rw_pipeline_init(&p, mem, need, &c, W, H, 15), RW_OK);
    assert_int_equal(p->cap_cells, 2L * W * H);
    assert_int_equal(p->gshore.cap_m, 8 * W);
    rw_lut *l = rw_pipeline_lut_slot(p, 0);
    l->in_w = W;
    l->in_h = H;
    l->cell_m = 2;
    l->in = (rw_intrinsics){W, H, 30, 30, 15.5, 8.5, 0, 0, 0, 0, 0};
    l->pose = (rw_pose){26.79, -80.03, 45, 90, -50, 0};
    l->R = 6371000;
    l->q0_lat = 26.79;
    l->q0_lon = -80.03;
    for (int i = 0; i < W * H; i++)
        l->cell[i] = i % 3 == 0 ? -1 : i % 1152;
    /* 1152 x 1: the block's 1152 cells, but 1152 > 256 a side */
    l->gw = 1152;
    l->gh = 1;
    for (int k = 0; k < 1152; k++)
        l->cell_pix[k] = k % W;
    assert_int_equal(rw_pipeline_use_lut(p, 0), RW_EINVAL);
    assert_null(p->lut);
    /* (the message of rw_lut_setup_file: tests/test_lutbuild.c) */
    /* the same cells as 48 x 24 fit, and frames go through */
    l->gw = 48;
    l->gh = 24;
    assert_int_equal(rw_pipeline_use_lut(p, 0), RW_OK);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame fr = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    for (int k = 0; k < 4; k++) {
        scene(Y, U, V, W, H, k, 0.35);
        assert_int_equal(rw_pipeline_push(p, &fr), RW_OK);
    }
    assert_int_equal(p->st.flow_frames, 3);
    free(Y);
    free(U);
    free(V);
    free(mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_block_is_exact_and_guarded),
        cmocka_unit_test(test_offshore_band_is_found),
        cmocka_unit_test(test_offshore_band_current),
        cmocka_unit_test(test_current_margin_and_core),
        cmocka_unit_test(test_ground_raster_must_fit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
