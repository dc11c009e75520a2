/* test_mask.c - the HSV water/foam masks and the persistent sea score
 * against a plain per-pixel reference written from the rules in rw_mask.h
 * (the vectorised row kernel, baseline and AVX2 builds, must give the same
 * bits), for a hue range that
 * wraps and one that does not, the first frame (no memory) and later ones,
 * sizes that are not a multiple of the vector width; and what the score is
 * for: passing foam does not flip persistent sea. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_mask.h"

typedef struct {
    rw_mask m;
    void *mem;
} mask_box;

static void make(mask_box *b, int w, int h)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_mask_layout(&b->m, &a, w, h);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_mask_layout(&b->m, &a, w, h);
    assert_false(a.failed);
    rw_mask_reset(&b->m);
}

/* the rules of rw_mask.h, one pixel at a time */
static void ref_update(uint16_t *score, uint8_t *sea, uint8_t *water, uint8_t *foam, uint8_t *valid,
                       long cnt[3], int first, const uint8_t *h2, const uint8_t *s,
                       const uint8_t *v, size_t n, const rw_mask_params *p)
{
    int32_t k = first ? 256 : p->gain_q8;
    cnt[0] = cnt[1] = cnt[2] = 0;
    for (size_t i = 0; i < n; i++) {
        int hue_ok;
        if (p->hue2_min > p->hue2_max)
            hue_ok = h2[i] >= p->hue2_min || h2[i] <= p->hue2_max;
        else
            hue_ok = h2[i] >= p->hue2_min && h2[i] <= p->hue2_max;
        water[i] = hue_ok && s[i] >= p->sat_min && v[i] >= p->val_min;
        foam[i] = s[i] <= p->foam_sat_max && v[i] >= p->foam_val_min;
        int32_t target = water[i] || foam[i] ? 65280 : 0;
        int32_t sc = score[i] + (((target - score[i]) * k + 128) >> 8);
        if (sc < 0)
            sc = 0;
        if (sc > 65280)
            sc = 65280;
        score[i] = (uint16_t)sc;
        sea[i] = score[i] >= 32640;
        valid[i] = sea[i] && water[i] && !foam[i];
        cnt[0] += sea[i];
        cnt[1] += foam[i];
        cnt[2] += valid[i];
    }
}

static uint32_t rng = 12345;
static uint8_t rnd8(void)
{
    rng = rng * 1103515245u + 12345u;
    return (uint8_t)(rng >> 16);
}

static void test_matches_reference(void **state)
{
    (void)state;
    const int sizes[][2] = {{1, 1}, {7, 3}, {17, 5}, {33, 9}, {480, 270}};
    rw_mask_params ps[3];
    rw_mask_params_from(&ps[0], 150, 250, 0.04, 0.15, 0.25, 0.7, 2, 15); /* blue-green */
    rw_mask_params_from(&ps[1], 330, 40, 0.3, 0.2, 0.1, 0.9, 0.5, 30);   /* wraps through 0 */
    rw_mask_params_from(&ps[2], 0, 358, 0, 0, 1, 0, 0, 15);              /* everything, no memory */
    for (int si = 0; si < 10; si++)
        for (int pi = 0; pi < 3; pi++) {
            int w = sizes[si % 5][0], h = sizes[si % 5][1];
            size_t n = (size_t)w * h;
            mask_box b;
            make(&b, w, h);
            b.m.simd = si < 5 ? 0 : b.m.simd; /* the baseline build, then the CPU's */
            uint8_t *h2 = malloc(n), *s = malloc(n), *v = malloc(n);
            uint16_t *score = calloc(n, 2);
            uint8_t *sea = malloc(n), *water = malloc(n), *foam = malloc(n), *valid = malloc(n);
            for (int f = 0; f < 6; f++) {
                for (size_t i = 0; i < n; i++) {
                    /* frames 0-2 random; 3-5 mostly the same pixels (the score settles) */
                    h2[i] = f < 3 || rnd8() < 40 ? (uint8_t)(rnd8() % 180) : h2[i];
                    s[i] = f < 3 || rnd8() < 40 ? rnd8() : s[i];
                    v[i] = f < 3 || rnd8() < 40 ? rnd8() : v[i];
                }
                long cnt[3];
                ref_update(score, sea, water, foam, valid, cnt, f == 0, h2, s, v, n, &ps[pi]);
                rw_mask_update(&b.m, h2, s, v, &ps[pi]);
                assert_memory_equal(b.m.score, score, n * 2);
                assert_memory_equal(b.m.sea, sea, n);
                assert_memory_equal(b.m.water, water, n);
                assert_memory_equal(b.m.foam, foam, n);
                assert_memory_equal(b.m.valid, valid, n);
                assert_int_equal(b.m.n_sea, cnt[0]);
                assert_int_equal(b.m.n_foam, cnt[1]);
                assert_int_equal(b.m.n_valid, cnt[2]);
            }
            free(h2);
            free(s);
            free(v);
            free(score);
            free(sea);
            free(water);
            free(foam);
            free(valid);
            free(b.mem);
        }
}

/* Sea that foam passes over for a few frames stays sea (the score's
 * memory); land stays land; a pixel that turns to water for good becomes sea
 * after about the memory's time. */
static void test_persistence(void **state)
{
    (void)state;
    mask_box b;
    make(&b, 3, 1);
    rw_mask_params p;
    rw_mask_params_from(&p, 150, 250, 0.04, 0.15, 0.25, 0.7, 2, 15); /* 30 frames of memory */
    /* pixel 0 water, 1 land (sand: hue 40 deg), 2 land that becomes water */
    uint8_t h2[3] = {100, 20, 20}, s[3] = {150, 120, 120}, v[3] = {150, 180, 180};
    rw_mask_update(&b.m, h2, s, v, &p);
    assert_true(b.m.sea[0] && !b.m.sea[1] && !b.m.sea[2]);
    /* foam over pixel 0 for 5 frames: not valid, still sea */
    uint8_t sf[3] = {10, 120, 120}, vf[3] = {250, 180, 180};
    for (int k = 0; k < 5; k++) {
        rw_mask_update(&b.m, h2, sf, vf, &p);
        assert_true(b.m.foam[0] && b.m.sea[0] && !b.m.valid[0]);
    }
    /* pixel 2 turns to water: sea after about 0.69 * 30 frames, not at once */
    h2[2] = 100;
    s[2] = 150;
    v[2] = 150;
    int became = -1;
    for (int k = 0; k < 60 && became < 0; k++) {
        rw_mask_update(&b.m, h2, s, v, &p);
        if (b.m.sea[2])
            became = k + 1;
    }
    assert_true(became >= 15 && became <= 25);
    assert_true(b.m.valid[0] && !b.m.sea[1]);
    free(b.mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matches_reference),
        cmocka_unit_test(test_persistence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
