/* test_subpixel.c - what the streaming flow measures of a sub-pixel motion
 * (docs/evidence.md, "Sub-pixel currents"): a band-limited texture (the
 * water texture's scales: wavelengths of 3 to 24 working pixels, random
 * directions and phases), translated exactly by d pixels per frame, with
 * sensor noise of 1 grey level and 8-bit rounding, through the pipeline's
 * own steps (texture frame, presmoothing, Horn-Schunck with 10 SOR
 * iterations warm-started, the configuration's defaults, flow over
 * `step` frames). Per d it prints the gain (mean measured / true) and the
 * scatter of a 4x4-pixel cell's mean per frame, and asserts
 *  - the gain is constant from 0.01 px per frame up to 0.5: the flow is
 *    linear at the rip's sub-pixel speeds, so a mean over time converges
 *    to the current times that gain, not to a fraction that shrinks with
 *    the speed. The gain is above 1: the solver's spatial derivative is a
 *    central difference, whose response sin(k)/k falls short of the
 *    temporal difference's at the finer scales, so the finer the texture
 *    the more the flow overshoots: 1.17-1.24 on this texture (wavelengths
 *    down to 3 px), 1.09-1.11 on real water (the second test), which is
 *    the gain fusion.flow_gain divides out (the test fails if it moves by
 *    more than 0.04). Both at the two radii the automatic flow.texture_px
 *    chooses: at 4 (the relative evidence's) the wider box keeps coarser
 *    texture, and the gain is 1.11-1.14 here and 1.05-1.08 on real water
 *    (fusion.flow_gain's automatic 1.06 there);
 *  - the cell scatter stays under 0.05 px per step: below the waves' (the
 *    estimator is not what limits a mean current over water);
 *  - zero motion gives a mean below 0.002 px per frame. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_flow.h"
#include "rw_texture.h"
#include "test_data.h"

#define W 160
#define H 96
#define NWAVE 48

static uint64_t rng = 12345;
static double urand(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return ((rng >> 11) + 0.5) / 9007199254740992.0;
}
static double nrand(void)
{
    double a = urand(), b = urand();
    return sqrt(-2 * log(a)) * cos(6.283185307179586 * b);
}

typedef struct {
    double kx[NWAVE], ky[NWAVE], ph[NWAVE], amp[NWAVE];
    double cx[NWAVE][W], sx[NWAVE][W]; /* cos and sin of kx x, per column */
    const float *img; /* a real texture instead (iw x ih, grey), shifted by Lanczos-4 */
    int iw, ih;
} texture;

static void texture_init(texture *t)
{
    for (int i = 0; i < NWAVE; i++) {
        double lam = 3.0 * pow(8.0, urand()), th = 6.283185307179586 * urand();
        t->kx[i] = 6.283185307179586 / lam * cos(th);
        t->ky[i] = 6.283185307179586 / lam * sin(th);
        t->ph[i] = 6.283185307179586 * urand();
        t->amp[i] = 9.0 * sqrt(lam / 24.0); /* more contrast at the larger scales */
        for (int x = 0; x < W; x++) {
            t->cx[i][x] = cos(t->kx[i] * x);
            t->sx[i][x] = sin(t->kx[i] * x);
        }
    }
    t->img = NULL;
}

static double lanczos4(double x)
{
    if (x == 0)
        return 1;
    if (fabs(x) >= 4)
        return 0;
    double px = 3.14159265358979323846 * x;
    return 4 * sin(px) * sin(px / 4) / (px * px);
}

/* The real texture at (x - ox, y - oy), separable Lanczos-4 (8 taps). The
 * shift is the same for every pixel of a frame, so are its taps' weights:
 * per frame, the 8 weights along x and along y, normalised to sum 1 (the
 * same as dividing the 64 products by their sum, which is separable). */
typedef struct {
    int dx0, dy0;        /* floor of the shifted position's offset */
    double wx[8], wy[8]; /* the taps' weights, normalised */
} lanczos_taps;

static void taps_1d(double frac, double *w)
{
    double ws = 0;
    for (int i = -3; i <= 4; i++)
        ws += w[i + 3] = lanczos4(frac - i);
    for (int i = 0; i < 8; i++)
        w[i] /= ws;
}

static void real_taps(const texture *t, double ox, double oy, lanczos_taps *lt)
{
    double fx = -ox + (t->iw - W) / 2.0, fy = -oy + (t->ih - H) / 2.0;
    lt->dx0 = (int)floor(fx);
    lt->dy0 = (int)floor(fy);
    taps_1d(fx - lt->dx0, lt->wx);
    taps_1d(fy - lt->dy0, lt->wy);
    /* the crop's margins hold the whole motion and the kernel's reach */
    assert_true(lt->dx0 - 3 >= 0 && lt->dy0 - 3 >= 0 && W - 1 + lt->dx0 + 4 < t->iw &&
                H - 1 + lt->dy0 + 4 < t->ih);
}

static double real_at(const texture *t, const lanczos_taps *lt, int x, int y)
{
    int x0 = x + lt->dx0, y0 = y + lt->dy0;
    double v = 0;
    for (int j = -3; j <= 4; j++) {
        const float *row = t->img + (size_t)(y0 + j) * t->iw + x0;
        double r = 0;
        for (int i = -3; i <= 4; i++)
            r += lt->wx[i + 3] * row[i];
        v += lt->wy[j + 3] * r;
    }
    return v;
}

/* Frame at offset (ox, oy): I(x, y) = T(x - ox, y - oy), noise 1 grey, 8 bit.
 * The synthetic texture's waves by the angle sum: cos(kx x + (ky y + ph'))
 * from the cosines and sines of both parts (ph' = ph - kx ox - ky oy). */
static void render(const texture *t, double ox, double oy, uint8_t *img)
{
    double cy[NWAVE], sy[NWAVE];
    lanczos_taps lt;
    if (t->img)
        real_taps(t, ox, oy, &lt);
    for (int y = 0; y < H; y++) {
        if (!t->img)
            for (int i = 0; i < NWAVE; i++) {
                double b = t->ky[i] * y + t->ph[i] - t->kx[i] * ox - t->ky[i] * oy;
                cy[i] = t->amp[i] * cos(b);
                sy[i] = t->amp[i] * sin(b);
            }
        for (int x = 0; x < W; x++) {
            double v = 128;
            if (t->img)
                v = real_at(t, &lt, x, y);
            else
                for (int i = 0; i < NWAVE; i++)
                    v += t->cx[i][x] * cy[i] - t->sx[i][x] * sy[i];
            v += nrand();
            int q = (int)floor(v + 0.5);
            img[y * W + x] = (uint8_t)(q < 0 ? 0 : (q > 255 ? 255 : q));
        }
    }
}

/* Mean flow (px per frame) over the inner pixels and the scatter over time
 * of a 4x4 cell's mean (px per step), for a motion of d px per frame along
 * (cos a, sin a), over `frames` frames. */
static void measure(const texture *real, int texture_px, double d, double a, int frames,
                    double *gain, double *mean, double *cell_sd)
{
    rw_config cfg;
    rw_config_defaults(&cfg);
    rw_flow_params fp;
    rw_flow_params_from_config(&cfg, &fp);
    int step = cfg.step;
    rw_arena ar;
    rw_arena_measure(&ar);
    rw_flow fl;
    rw_texture tx;
    rw_flow_layout(&fl, &ar, W, H, fp.levels, step + 1);
    rw_texture_layout(&tx, &ar, W, H);
    size_t need = ar.used;
    void *mem = malloc(need);
    rw_arena_init(&ar, mem, need);
    rw_flow_layout(&fl, &ar, W, H, fp.levels, step + 1);
    rw_texture_layout(&tx, &ar, W, H);
    rw_flow_reset(&fl);
    rw_texture_reset(&tx, texture_px, cfg.texture_contrast, 30.0);
    texture t;
    texture_init(&t);
    if (real)
        t = *real;
    uint8_t *img = malloc(W * H);
    double su = 0, n = 0, cs = 0, cs2 = 0, cn = 0;
    double ux = cos(a), uy = sin(a);
    for (int f = 0; f < frames; f++) {
        render(&t, d * f * ux, d * f * uy, img);
        rw_texture_frame(&tx, img);
        assert_int_equal(rw_flow_prepare(&fl, f % (step + 1), tx.out, fp.levels, fp.presmooth), 0);
        if (f < step)
            continue;
        assert_int_equal(rw_flow_compute(&fl, (f - step) % (step + 1), f % (step + 1), &fp), 0);
        if (f < step + 30) /* the warm start settles */
            continue;
        for (int y = 12; y < H - 12; y += 4)
            for (int x = 12; x < W - 12; x += 4) {
                double c = 0;
                for (int j = 0; j < 4; j++)
                    for (int i = 0; i < 4; i++) {
                        size_t k = (size_t)(y + j) * W + x + i;
                        double along = (fl.u[k] * ux + fl.v[k] * uy) / 1024.0;
                        c += along / 16;
                        su += along;
                        n++;
                    }
                cs += c;
                cs2 += c * c;
                cn++;
            }
    }
    *mean = su / n / step;
    *gain = d > 0 ? *mean / d : 0;
    double cm = cs / cn;
    *cell_sd = sqrt(cs2 / cn - cm * cm);
    free(img);
    free(mem);
}

static void test_subpixel_gain(void **state)
{
    (void)state;
    rw_config cfg;
    rw_config_defaults(&cfg);
    const double ds[] = {0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5};
    /* both radii the automatic flow.texture_px chooses */
    for (int rel = 0; rel <= 1; rel++) {
        int r = rw_config_texture_px(&cfg, rel);
        printf("  texture_px %d: d (px/frame)  gain   cell scatter (px/step)\n", r);
        for (size_t i = 0; i < sizeof ds / sizeof ds[0]; i++) {
            double g, m, sd;
            rng = 1000 + i;
            measure(NULL, r, ds[i], 0.6, 150, &g, &m, &sd);
            printf("  %10.3f   %5.3f  %.4f\n", ds[i], g, sd);
            if (ds[i] >= 0.01 && !(g > 1.05 && g < 1.3))
                fail_msg("texture_px %d, d %.3f: gain %.3f outside 1.05..1.3", r, ds[i], g);
            if (!(sd < 0.05))
                fail_msg("texture_px %d, d %.3f: cell scatter %.4f px per step", r, ds[i], sd);
        }
        double g, m, sd;
        rng = 99;
        measure(NULL, r, 0.0, 0.6, 150, &g, &m, &sd);
        printf("  zero motion: mean %.5f px/frame, cell scatter %.4f\n", m, sd);
        assert_true(fabs(m) < 0.002);
    }
}

/* The same on real water: a crop of the real nadir drone frame (foam,
 * water and the plume over the rip channel, tests/data/real), area-reduced 4
 * times to the working scale and moved by Lanczos-4 resampling. */
static void test_subpixel_gain_real(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/real/cinderpe1t-nadir/gimbal0_2005.jpg", rw_test_data());
    uint8_t *pix;
    int iw, ih;
    assert_int_equal(rw_cv_read_image(path, 1, &pix, &iw, &ih), 0);
    /* 4x area reduction of a 4 (W + 72) x 4 (H + 44) crop centred on
     * (1252, 784): margins of 36 and 22 working pixels hold the largest
     * motion (0.2 px/frame for 150 frames along (cos 0.6, sin 0.6): 25 and
     * 17 px) and the kernel's 4 */
    int cw = W + 72, chh = H + 44, x0 = 1252 - 2 * cw, y0 = 784 - 2 * chh;
    assert_true(x0 + 4 * cw <= iw && y0 + 4 * chh <= ih);
    float *crop = malloc(sizeof(float) * cw * chh);
    for (int y = 0; y < chh; y++)
        for (int x = 0; x < cw; x++) {
            int s = 0;
            for (int j = 0; j < 4; j++)
                for (int i = 0; i < 4; i++)
                    s += pix[(size_t)(y0 + 4 * y + j) * iw + x0 + 4 * x + i];
            crop[y * cw + x] = s / 16.0f;
        }
    free(pix);
    rw_config cfg;
    rw_config_defaults(&cfg);
    texture t;
    texture_init(&t);
    t.img = crop;
    t.iw = cw;
    t.ih = chh;
    const double ds[] = {0.01, 0.02, 0.05, 0.1, 0.2};
    for (int rel = 0; rel <= 1; rel++) {
        int r = rw_config_texture_px(&cfg, rel);
        printf("  real texture, texture_px %d: d (px/frame)  gain   cell scatter (px/step)\n", r);
        for (size_t i = 0; i < sizeof ds / sizeof ds[0]; i++) {
            double g, m, sd;
            rng = 2000 + i;
            measure(&t, r, ds[i], 0.6, 150, &g, &m, &sd);
            printf("  %10.3f   %5.3f  %.4f\n", ds[i], g, sd);
            /* the gain the mean current is divided by (fusion.flow_gain) */
            double want = rw_config_flow_gain(&cfg, r);
            if (ds[i] <= 0.1 && fabs(g - want) > 0.04)
                fail_msg("real texture, texture_px %d, d %.3f: gain %.3f, fusion.flow_gain is %.3f",
                         r, ds[i], g, want);
            if (ds[i] <= 0.1 && !(sd < 0.05))
                fail_msg("real texture, texture_px %d, d %.3f: cell scatter %.4f px per step", r,
                         ds[i], sd);
        }
    }
    free(crop);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_subpixel_gain_real),
        cmocka_unit_test(test_subpixel_gain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
