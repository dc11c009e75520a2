/* texture.c - procedural periodic surface textures (texture.h).
 *
 * Every component uses wavevectors that are whole multiples of 2 pi / L
 * (L the tile's side), so the tile repeats without a seam. Sums of
 * sinusoids are evaluated separably: sin(a + b) = sin a cos b + cos a sin b
 * with per-column and per-row tables. */
#include "texture.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"

typedef struct {
    int i, j;          /* wavevector in cycles per tile */
    double amp, phase; /* amplitude; phase */
} wave;

/* out[y*n + x] += sum_m gain_m * sin(2 pi (i x + j y)/n + phase) for the given waves */
static void add_waves(float *out, int n, const wave *w, const double *gain, int m)
{
    float *cx = sf_alloc(sizeof(float) * (size_t)n * 2),
          *cy = sf_alloc(sizeof(float) * (size_t)n * 2);
    for (int k = 0; k < m; k++) {
        for (int x = 0; x < n; x++) {
            double a = 2.0 * SF_PI * (double)w[k].i * x / n;
            cx[2 * x] = (float)sin(a);
            cx[2 * x + 1] = (float)cos(a);
        }
        for (int y = 0; y < n; y++) {
            double b = 2.0 * SF_PI * (double)w[k].j * y / n + w[k].phase;
            cy[2 * y] = (float)(gain[k] * cos(b));
            cy[2 * y + 1] = (float)(gain[k] * sin(b));
        }
        for (int y = 0; y < n; y++) {
            float cb = cy[2 * y], sb = cy[2 * y + 1];
            float *row = out + (size_t)y * n;
            for (int x = 0; x < n; x++)
                row[x] += cx[2 * x] * cb + cx[2 * x + 1] * sb;
        }
    }
    free(cx);
    free(cy);
}

static void normalise(float *a, size_t n)
{
    double s = 0.0, s2 = 0.0;
    for (size_t i = 0; i < n; i++) {
        s += a[i];
        s2 += (double)a[i] * a[i];
    }
    double mean = s / n, sd = sqrt(s2 / n - mean * mean);
    if (sd <= 0.0)
        sd = 1.0;
    for (size_t i = 0; i < n; i++)
        a[i] = (float)((a[i] - mean) / sd);
}

static uint8_t to_byte(double v)
{
    double b = 128.0 + 40.0 * v;
    return (uint8_t)sf_clamp(floor(b + 0.5), 0.0, 255.0);
}

/* Random waves with wavelengths in [lmin, lmax] metres, directions around
 * (dx, dy) with a cos^2s spread (isotropic when spread == 0). */
static int make_waves(wave *w, int m, sf_rng *g, int n, double texel, double lmin, double lmax,
                      double dx, double dy, int spread)
{
    double L = n * texel;
    int got = 0, tries = 0;
    while (got < m && tries < 100 * m) {
        tries++;
        /* log-uniform wavelength */
        double lam = lmin * pow(lmax / lmin, sf_unif(g));
        double th = 2.0 * SF_PI * sf_unif(g);
        double kx = cos(th), ky = sin(th);
        if (spread > 0) {
            double c = kx * dx + ky * dy;
            if (c <= 0.0)
                continue;
            if (sf_unif(g) > pow(c, 2.0 * spread))
                continue;
        }
        int i = (int)lround(kx * L / lam), j = (int)lround(ky * L / lam);
        if (i == 0 && j == 0)
            continue;
        w[got].i = i;
        w[got].j = j;
        w[got].phase = 2.0 * SF_PI * sf_unif(g);
        double lam_q = L / sqrt((double)i * i + (double)j * j);
        w[got].amp = lam_q; /* height ~ wavelength: equal slope per component */
        got++;
    }
    return got;
}

/* periodic Worley noise: distances to the nearest and second nearest of
 * jittered points, one per cell of a c x c lattice over the tile */
static void worley(float *f1, float *f2, int n, int cells, sf_rng *g, const float *wx,
                   const float *wy, double warp)
{
    double *px = sf_alloc(sizeof(double) * (size_t)cells * cells),
           *py = sf_alloc(sizeof(double) * (size_t)cells * cells);
    for (int k = 0; k < cells * cells; k++) {
        px[k] = sf_unif(g);
        py[k] = sf_unif(g);
    }
    double cs = (double)n / cells;
    for (int y = 0; y < n; y++)
        for (int x = 0; x < n; x++) {
            double u = (x + 0.5 + warp * wx[y * n + x]) / cs,
                   v = (y + 0.5 + warp * wy[y * n + x]) / cs;
            int cu = (int)floor(u), cv = (int)floor(v);
            double d1 = 1e9, d2 = 1e9;
            for (int dj = -2; dj <= 2; dj++)
                for (int di = -2; di <= 2; di++) {
                    int i = cu + di, j = cv + dj;
                    int ii = ((i % cells) + cells) % cells, jj = ((j % cells) + cells) % cells;
                    /* the lattice repeats every 'cells' cells: wrap too */
                    double qx = i + px[jj * cells + ii], qy = j + py[jj * cells + ii];
                    double d = (qx - u) * (qx - u) + (qy - v) * (qy - v);
                    if (d < d1) {
                        d2 = d1;
                        d1 = d;
                    } else if (d < d2)
                        d2 = d;
                }
            f1[y * n + x] = (float)sqrt(d1);
            f2[y * n + x] = (float)sqrt(d2);
        }
    free(px);
    free(py);
}

/* values -> their rank in 0..255 (histogram equalisation over 65536 bins) */
static void equalise(const float *a, size_t n, uint8_t *out)
{
    float lo = a[0], hi = a[0];
    for (size_t i = 1; i < n; i++) {
        if (a[i] < lo)
            lo = a[i];
        if (a[i] > hi)
            hi = a[i];
    }
    enum { NB = 65536 };
    uint32_t *h = sf_alloc(sizeof(uint32_t) * NB);
    double sc = (NB - 1) / (hi - lo > 0 ? hi - lo : 1.0f);
    for (size_t i = 0; i < n; i++)
        h[(int)((a[i] - lo) * sc)]++;
    uint64_t c = 0;
    for (int b = 0; b < NB; b++) {
        uint64_t hb = h[b];
        h[b] = (uint32_t)((c + hb / 2) * 256 / n); /* mid-rank of the bin */
        if (h[b] > 255)
            h[b] = 255;
        c += hb;
    }
    for (size_t i = 0; i < n; i++)
        out[i] = (uint8_t)h[(int)((a[i] - lo) * sc)];
    free(h);
}

/* the mip chain of a tile whose level 0 is set, and the padded copies */
static void mips(sf_tex *t)
{
    int n = 1 << t->log2n;
    for (int l = 1; l < t->levels; l++) {
        int np = n >> (l - 1), nl = n >> l;
        t->lev[l] = sf_alloc(sizeof(uint64_t) * (size_t)nl * nl);
        const uint64_t *p = t->lev[l - 1];
        for (int y = 0; y < nl; y++)
            for (int x = 0; x < nl; x++) {
                uint64_t q[4] = {p[(2 * y) * np + 2 * x], p[(2 * y) * np + 2 * x + 1],
                                 p[(2 * y + 1) * np + 2 * x], p[(2 * y + 1) * np + 2 * x + 1]};
                uint64_t o = 0;
                for (int c = 0; c < 8; c++) {
                    uint64_t s = 2;
                    for (int k = 0; k < 4; k++)
                        s += (q[k] >> (8 * c)) & 255u;
                    o |= (s / 4) << (8 * c);
                }
                t->lev[l][y * nl + x] = o;
            }
    }
    for (int l = 0; l < t->levels; l++) {
        int nl = n >> l;
        t->lvp[l] = sf_alloc(sizeof(uint64_t) * (size_t)(nl + 1) * nl);
        for (int y = 0; y < nl; y++) {
            for (int x = 0; x < nl; x++)
                t->lvp[l][(size_t)y * (nl + 1) + x] = t->lev[l][(size_t)y * nl + x];
            t->lvp[l][(size_t)y * (nl + 1) + nl] = t->lev[l][(size_t)y * nl];
        }
        t->rowoff[l] = sf_alloc(sizeof(uint32_t) * (size_t)nl);
        for (int y = 0; y < nl; y++)
            t->rowoff[l][y] = (uint32_t)(y * (nl + 1));
        t->mask[l] = (uint32_t)(nl - 1);
    }
}

/* a band of chop: waves of wavelengths [l0, l1] travelling within +-70 deg
 * of (dx, dy); the slope along (vx, vy) of sum A cos(k.x + p) into a and of
 * sum A sin(k.x + p) into b, both normalised by a's RMS; returns the
 * amplitude-weighted mean wavenumber */
static double chop_band(float *a, float *b, int n, double texel, sf_rng *g, double l0, double l1,
                        double dx, double dy, double vx, double vy)
{
    enum { NW = 90 };
    wave w[NW];
    double ga[NW] = {0}, gb[NW] = {0};
    int m = make_waves(w, NW, g, n, texel, l0, l1, dx, dy, 2);
    double L = n * texel, ks = 0.0, kw = 0.0;
    for (int k = 0; k < m; k++) {
        double kx = 2.0 * SF_PI * w[k].i / L, ky = 2.0 * SF_PI * w[k].j / L;
        double kn = sqrt(kx * kx + ky * ky);
        /* equal slope per component: height ~ 1/k; slope along v of
         * cos(k.x + p) is -(k.v) sin(k.x + p), of sin(k.x + p) is (k.v) cos */
        double sv = (kx * vx + ky * vy) / kn;
        ga[k] = -sv;
        gb[k] = sv;
        ks += kn;
        kw += 1.0;
    }
    size_t nn = (size_t)n * n;
    memset(a, 0, sizeof(float) * nn);
    memset(b, 0, sizeof(float) * nn);
    add_waves(a, n, w, ga, m); /* -(k.v) sin(k.x + p) */
    for (int k = 0; k < m; k++)
        w[k].phase += 0.5 * SF_PI; /* sin(z + pi/2) = cos z */
    add_waves(b, n, w, gb, m);     /* (k.v) cos(k.x + p) */
    double s2 = 0.0;
    for (size_t i = 0; i < nn; i++)
        s2 += (double)a[i] * a[i];
    double sd = sqrt(s2 / nn);
    if (sd <= 0.0)
        sd = 1.0;
    for (size_t i = 0; i < nn; i++) {
        a[i] = (float)(a[i] / sd);
        b[i] = (float)(b[i] / sd);
    }
    return kw > 0 ? ks / kw : 2.0 * SF_PI / l0;
}

void sf_tex_make(sf_tex *t, int log2n, double texel_m, uint64_t seed, double chop_dx,
                 double chop_dy, double view_x, double view_y)
{
    memset(t, 0, sizeof *t);
    int n = 1 << log2n;
    size_t nn = (size_t)n * n;
    t->log2n = log2n;
    t->texel_m = texel_m;
    t->levels = log2n + 1;
    sf_rng g = sf_rng_for(seed, 0x7e47u, 2);
    float *a = sf_alloc(sizeof(float) * nn), *b = sf_alloc(sizeof(float) * nn);
    uint8_t *ch[8];
    for (int c = 0; c < 8; c++)
        ch[c] = sf_alloc(nn);

    /* 0-3: the chop's two bands, each a quadrature pair */
    t->chop_k[0] =
        (float)chop_band(a, b, n, texel_m, &g, 0.35, 0.9, chop_dx, chop_dy, view_x, view_y);
    for (size_t i = 0; i < nn; i++) {
        ch[0][i] = to_byte(a[i]);
        ch[1][i] = to_byte(b[i]);
    }
    t->chop_k[1] =
        (float)chop_band(a, b, n, texel_m, &g, 0.9, 2.5, chop_dx, chop_dy, view_x, view_y);
    for (size_t i = 0; i < nn; i++) {
        ch[2][i] = to_byte(a[i]);
        ch[3][i] = to_byte(b[i]);
    }

    /* 4: reticulated foam: F2 - F1 of three cell sizes (1.6, 0.6 and
     * 0.25 m) on coordinates warped by a smooth noise (so the cells are not
     * polygons), small at the cells' borders, so the borders foam first */
    float *f1 = sf_alloc(sizeof(float) * nn), *f2 = sf_alloc(sizeof(float) * nn);
    float *wx = sf_alloc(sizeof(float) * nn), *wy = sf_alloc(sizeof(float) * nn);
    {
        wave wn[40];
        double gn[40] = {0};
        int mn = make_waves(wn, 40, &g, n, texel_m, 1.5, 6.0, 1.0, 0.0, 0);
        for (int k = 0; k < mn; k++)
            gn[k] = 1.0;
        add_waves(wx, n, wn, gn, mn);
        normalise(wx, nn);
        mn = make_waves(wn, 40, &g, n, texel_m, 1.5, 6.0, 1.0, 0.0, 0);
        add_waves(wy, n, wn, gn, mn);
        normalise(wy, nn);
    }
    double L = n * texel_m;
    double sizes[3] = {1.6, 0.6, 0.25}, wts[3] = {1.0, 0.55, 0.3};
    memset(b, 0, sizeof(float) * nn);
    for (int s = 0; s < 3; s++) {
        int cells = (int)lround(L / sizes[s]);
        double warp = 0.35 * sizes[s] / texel_m; /* texels */
        worley(f1, f2, n, cells, &g, wx, wy, warp);
        for (size_t i = 0; i < nn; i++)
            b[i] += (float)(wts[s] * (f2[i] - f1[i]) * (sizes[0] / sizes[s]) * 0.5);
    }
    {
        wave wn[40];
        double gn[40] = {0};
        int mn = make_waves(wn, 40, &g, n, texel_m, 2.0, 8.0, 1.0, 0.0, 0);
        for (int k = 0; k < mn; k++)
            gn[k] = 1.0;
        memset(a, 0, sizeof(float) * nn);
        add_waves(a, n, wn, gn, mn);
        normalise(a, nn);
        for (size_t i = 0; i < nn; i++)
            b[i] = -(b[i] + 0.10f * a[i]);
    }
    equalise(b, nn, ch[4]);

    /* 5, 6: two independent isotropic noises, 0.3-1.2 m */
    for (int c = 5; c < 7; c++) {
        wave wn[60];
        double gn[60] = {0};
        int mn = make_waves(wn, 60, &g, n, texel_m, 0.3, 1.2, 1.0, 0.0, 0);
        for (int k = 0; k < mn; k++)
            gn[k] = 1.0;
        memset(a, 0, sizeof(float) * nn);
        add_waves(a, n, wn, gn, mn);
        normalise(a, nn);
        for (size_t i = 0; i < nn; i++)
            ch[c][i] = to_byte(a[i]);
    }
    /* 7: whitewater turbulence: fine Worley (0.3 m) on warped coordinates plus noise */
    worley(f1, f2, n, (int)lround(L / 0.3), &g, wx, wy, 0.4 * 0.3 / texel_m);
    {
        wave wn[60];
        double gn[60] = {0};
        int mn = make_waves(wn, 60, &g, n, texel_m, 0.12, 0.6, 1.0, 0.0, 0);
        for (int k = 0; k < mn; k++)
            gn[k] = 1.0;
        memset(a, 0, sizeof(float) * nn);
        add_waves(a, n, wn, gn, mn);
        normalise(a, nn);
        for (size_t i = 0; i < nn; i++)
            b[i] = -(f2[i] - f1[i]) * 3.0f + 0.5f * a[i];
    }
    equalise(b, nn, ch[7]);
    free(f1);
    free(f2);
    free(wx);
    free(wy);

    t->lev[0] = sf_alloc(sizeof(uint64_t) * nn);
    for (size_t i = 0; i < nn; i++) {
        uint64_t v = 0;
        for (int c = 0; c < 8; c++)
            v |= (uint64_t)ch[c][i] << (8 * c);
        t->lev[0][i] = v;
    }
    mips(t);
    for (int l = 0; l < t->levels; l++) {
        int nl = n >> l;
        double s = 0.0, s2 = 0.0;
        for (int i = 0; i < nl * nl; i++) {
            double v = ((t->lev[l][i] >> 32) & 255u) / 255.0;
            s += v;
            s2 += v * v;
        }
        double mean = s / (nl * nl);
        t->foam_sd[l] = (float)sqrt(fmax(0.0, s2 / (nl * nl) - mean * mean));
    }
    for (int c = 0; c < 8; c++)
        free(ch[c]);
    free(a);
    free(b);
}

void sf_sand_make(sf_tex *t, int log2n, double texel_m, uint64_t seed)
{
    memset(t, 0, sizeof *t);
    int n = 1 << log2n;
    size_t nn = (size_t)n * n;
    t->log2n = log2n;
    t->texel_m = texel_m;
    t->levels = log2n + 1;
    sf_rng g = sf_rng_for(seed, 0x5a4du, 9);
    float *a = sf_alloc(sizeof(float) * nn);
    t->lev[0] = sf_alloc(sizeof(uint64_t) * nn);
    double specs[4][3] = {{0.1, 0.5, 0}, {1.5, 5.0, 0}, {0.5, 1.5, 4}, {0.8, 3.0, 0}};
    for (int c = 0; c < 4; c++) {
        wave wn[80];
        double gn[80] = {0};
        int mn = make_waves(wn, 80, &g, n, texel_m, specs[c][0], specs[c][1], 0.6, 0.8,
                            (int)specs[c][2]);
        for (int k = 0; k < mn; k++)
            gn[k] = 1.0;
        memset(a, 0, sizeof(float) * nn);
        add_waves(a, n, wn, gn, mn);
        normalise(a, nn);
        for (size_t i = 0; i < nn; i++)
            t->lev[0][i] |= (uint64_t)to_byte(a[i]) << (8 * c);
    }
    for (size_t i = 0; i < nn; i++)
        t->lev[0][i] |= 0x8080808000000000ull;
    mips(t);
    free(a);
}

void sf_tex_free(sf_tex *t)
{
    for (int l = 0; l < t->levels; l++) {
        free(t->lev[l]);
        free(t->lvp[l]);
        free(t->rowoff[l]);
    }
    memset(t, 0, sizeof *t);
}
