/* render.c - shading, glint, sensor and encoder quantisation (render.h). */
#include "render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"

#define TEXEL_M 0.08      /* surface texture: 8 cm texels */
#define CHOP_SLOPE 0.08   /* RMS slope of the resolved wind chop at chop_gain 1 */
#define EVOLVE_PERIOD 1.7 /* s: the evolving noise turns through a full cycle */
#define SPARKLE_E 2.5     /* mean sparkle energy, radiance x pixels */
#define NOISE_N (1 << 20)

typedef struct {
    float deep[3], shallow[3], sed[3];
    float sky_zen[3], sky_hor[3], haze[3];
    float roll[3], res[3];
    float sand_dry[3], sand_wet[3], dune[3], veg[3];
    float sun[3];
} palette;

static void set3(float *d, double a, double b, double c)
{
    d[0] = (float)a;
    d[1] = (float)b;
    d[2] = (float)c;
}

/* display-referred sRGB-like value 0..255 -> linear */
static double lin(double v)
{
    return pow(v / 255.0, 2.2);
}

static void make_palette(const sf_scene *s, palette *p)
{
    if (!s->overcast) {
        set3(p->deep, lin(22), lin(92), lin(100));
        set3(p->shallow, lin(72), lin(128), lin(114));
        set3(p->sed, lin(66), lin(70), lin(48));
        set3(p->sky_zen, lin(110), lin(150), lin(200));
        set3(p->sky_hor, lin(200), lin(212), lin(222));
        set3(p->haze, lin(190), lin(200), lin(208));
        set3(p->roll, lin(242), lin(246), lin(246));
        set3(p->res, lin(208), lin(216), lin(216));
        set3(p->sand_dry, lin(206), lin(188), lin(158));
        set3(p->sand_wet, lin(160), lin(145), lin(120));
        set3(p->dune, lin(196), lin(178), lin(148));
        set3(p->veg, lin(74), lin(90), lin(52));
        set3(p->sun, 1.0, 0.97, 0.90);
    } else {
        /* grey-green water of HSV saturation ~0.09, grey-beige sand, dim foam */
        set3(p->deep, lin(74), lin(92), lin(82));
        set3(p->shallow, lin(90), lin(108), lin(96));
        set3(p->sed, lin(96), lin(98), lin(86));
        set3(p->sky_zen, lin(190), lin(192), lin(194));
        set3(p->sky_hor, lin(165), lin(168), lin(170));
        set3(p->haze, lin(160), lin(164), lin(164));
        set3(p->roll, lin(200), lin(204), lin(204));
        set3(p->res, lin(168), lin(172), lin(172));
        set3(p->sand_dry, lin(156), lin(148), lin(132));
        set3(p->sand_wet, lin(118), lin(112), lin(100));
        set3(p->dune, lin(150), lin(142), lin(126));
        set3(p->veg, lin(82), lin(90), lin(70));
        set3(p->sun, 0.0, 0.0, 0.0);
    }
}

/* sky radiance seen at elevation e (radians, >= 0) */
static void sky_rgb(const sf_scene *s, const palette *p, double e, float out[3])
{
    double se = sin(e < 0.0 ? 0.0 : e);
    double a = s->overcast ? se : sqrt(se);
    for (int c = 0; c < 3; c++)
        out[c] = (float)(p->sky_hor[c] + (p->sky_zen[c] - p->sky_hor[c]) * a);
}

static double sky_lum(const sf_scene *s, const palette *p, double e)
{
    float c[3];
    sky_rgb(s, p, e, c);
    return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
}

/* Schlick's Fresnel reflectance of water (n = 1.33, R0 = 0.02) */
static double fresnel(double cosi)
{
    cosi = sf_clamp(cosi, 0.0, 1.0);
    double m = 1.0 - cosi;
    return 0.02 + 0.98 * m * m * m * m * m;
}

/* reflected sky luminance for view ray d (unit, downward) off a facet of
 * slope s along the horizontal direction (ax, ay) */
static double refl_lum(const sf_scene *s, const palette *p, const double d[3], double sl, double ax,
                       double ay)
{
    double n[3] = {-sl * ax, -sl * ay, 1.0};
    double nn = sqrt(n[0] * n[0] + n[1] * n[1] + 1.0);
    for (int i = 0; i < 3; i++)
        n[i] /= nn;
    double dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
    double rz = d[2] - 2.0 * dn * n[2];
    return fresnel(-dn) * sky_lum(s, p, asin(sf_clamp(rz, -1.0, 1.0)));
}

static palette PAL; /* set in sf_render_init; read by the frame loop */

void sf_render_offsets(const sf_scene *s, int frames, double *jx, double *jy)
{
    sf_rng g = sf_rng_for(s->seed, sf_hash_str(s->name), 5);
    double fps = (double)s->fps_num / s->fps_den, dt = 1.0 / fps;
    double tau = 1.2, a = exp(-dt / tau), bs = sqrt(1.0 - a * a);
    double sou = 0.85 * s->jitter_px, shf = 0.5 * s->jitter_px;
    double ox = sou * sf_gauss(&g), oy = sou * sf_gauss(&g);
    double x0 = 0.0, y0 = 0.0;
    for (int k = 0; k < frames; k++) {
        if (k > 0) {
            ox = ox * a + sou * bs * sf_gauss(&g);
            oy = oy * a + sou * bs * sf_gauss(&g);
        }
        double t = k * dt;
        double x = ox + shf * sf_gauss(&g) + s->drift_px_s[0] * t;
        double y = oy + shf * sf_gauss(&g) + s->drift_px_s[1] * t;
        if (k == 0) {
            x0 = x;
            y0 = y;
        }
        jx[k] = x - x0;
        jy[k] = y - y0;
    }
}

static const int JPEG_LUMA[64] = {16,  11,  10,  16,  24, 40, 51,  61,  12,  12,  14,  19,  26,
                                  58,  60,  55,  14,  13, 16, 24,  40,  57,  69,  56,  14,  17,
                                  22,  29,  51,  87,  80, 62, 18,  22,  37,  56,  68,  109, 103,
                                  77,  24,  35,  55,  64, 81, 104, 113, 92,  49,  64,  78,  87,
                                  103, 121, 120, 101, 72, 92, 95,  98,  112, 100, 103, 99};
static const int JPEG_CHROMA[64] = {17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99,
                                    24, 26, 56, 99, 99, 99, 99, 99, 47, 66, 99, 99, 99, 99, 99, 99,
                                    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
                                    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99};

void sf_render_init(sf_render *r, const sf_scene *s, const sf_world *w, const sf_cam *cam,
                    sf_fields *f)
{
    memset(r, 0, sizeof *r);
    r->s = s;
    r->w = w;
    r->cam = cam;
    r->f = f;
    r->W = cam->w;
    r->H = cam->h;
    make_palette(s, &PAL);
    int W = r->W, H = r->H;
    /* the camera's horizontal viewing direction (its heading) */
    double hx = cam->f[0], hy = cam->f[1], hn = sqrt(hx * hx + hy * hy);
    if (hn < 1e-6) { /* straight down: the image's up direction */
        hx = cam->up[0];
        hy = cam->up[1];
        hn = sqrt(hx * hx + hy * hy);
    }
    r->view_x = hx / hn;
    r->view_y = hy / hn;
    double ca = s->chop_dir_deg * SF_DEG;
    r->chop_x = -sin(ca);
    r->chop_y = -cos(ca);
    sf_tex_make(&r->tex, s->texsize_log2, TEXEL_M, s->seed ^ sf_hash_str(s->name), r->chop_x,
                r->chop_y, r->view_x, r->view_y);
    sf_sand_make(&r->sand, s->texsize_log2, TEXEL_M, s->seed ^ sf_hash_str(s->name));
    /* the chop bands travel at their deep-water phase speed sqrt(g / k) */
    for (int b = 0; b < 2; b++) {
        double kb = r->tex.chop_k[b];
        r->chop_c[b] = sqrt(SF_G / kb);
        r->chop_w[b] = kb * r->chop_c[b];
    }
    /* swell profile: phase warped to psi = p + a sin p - b (1 - cos p)
     * (a peaks the crest, b steepens the front); the slope factor is
     * -d cos(psi)/dp, normalised to the sine's amplitude */
    for (int bi = 0; bi < 8; bi++) {
        double st = bi / 7.0, a = 0.55 * st, bb = 0.5 * st;
        for (int i = 0; i < 1024; i++) {
            double p = 2.0 * SF_PI * (i + 0.5) / 1024.0;
            double psi = p + a * sin(p) - bb * (1.0 - cos(p));
            double dpsi = 1.0 + a * cos(p) - bb * sin(p);
            r->wshape[bi][i] = (float)(sin(psi) * dpsi);
        }
    }
    r->body_slope = 0.6;
    for (int l = 0; l < r->tex.levels; l++) {
        r->inv_texel[l] = (float)(1.0 / (TEXEL_M * (double)(1 << l)));
        /* lambda: how much of the foam pattern's contrast this level has lost */
        double lam = 1.0 - r->tex.foam_sd[l] / r->tex.foam_sd[0];
        r->foam_w[l] = (float)sf_clamp(lam, 0.0, 1.0);
    }

    /* per-pixel optics of the flat sea (frame 0's rays) */
    r->px = sf_alloc(sizeof(sf_pix) * (size_t)W * H);
    r->cdf = sf_alloc(sizeof(double) * (size_t)W * H);
    double se = s->sun_elev_deg * SF_DEG, sa = (s->yaw_rel_deg + s->sun_az_rel_deg) * SF_DEG;
    double sun[3] = {sin(sa) * cos(se), cos(sa) * cos(se), sin(se)};
    double sig2 = 0.003 + 0.00512 * s->wind; /* Cox-Munk mean square slope */
    double esky = 0.2;                       /* sky / direct irradiance */
    double gsum = 0.0;
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            sf_pix *P = &r->px[(size_t)v * W + u];
            double d[3];
            sf_cam_ray(cam, u, v, d);
            double dn = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            for (int i = 0; i < 3; i++)
                d[i] /= dn;
            double gx, gy, dist;
            if (!sf_cam_ground(cam, u, v, &gx, &gy, &dist)) {
                sky_rgb(s, &PAL, asin(sf_clamp(d[2], 0.0, 1.0)), P->lr);
                P->th = 1.0f;
                P->mip = (float)(r->tex.levels - 1);
                P->l0 = (uint8_t)(r->tex.levels - 1);
                r->cdf[(size_t)v * W + u] = gsum;
                continue;
            }
            double cosi = -d[2];
            double rho = fresnel(cosi);
            float sk[3];
            sky_rgb(s, &PAL, asin(cosi), sk);
            for (int c = 0; c < 3; c++)
                P->lr[c] = (float)(rho * sk[c]);
            double L0 = refl_lum(s, &PAL, d, 0.0, r->view_x, r->view_y);
            double eps = 0.02;
            double Lp = refl_lum(s, &PAL, d, eps, r->view_x, r->view_y);
            double Lm = refl_lum(s, &PAL, d, -eps, r->view_x, r->view_y);
            P->gpar = (float)((Lp - Lm) / (2.0 * eps * (L0 > 1e-6 ? L0 : 1e-6)));
            P->tb = (float)(1.0 - rho);
            P->th = (float)exp(-dist / s->haze_m);
            /* Cox-Munk glint: the facet that mirrors the sun into this pixel */
            double nf[3] = {sun[0] - d[0], sun[1] - d[1], sun[2] - d[2]};
            double g = 0.0;
            if (!s->overcast && nf[2] > 1e-6) {
                double t2 = (nf[0] * nf[0] + nf[1] * nf[1]) / (nf[2] * nf[2]);
                double nn = sqrt(nf[0] * nf[0] + nf[1] * nf[1] + nf[2] * nf[2]);
                double cosb = nf[2] / nn,
                       cosw = (nf[0] * sun[0] + nf[1] * sun[1] + nf[2] * sun[2]) / nn;
                double pdf = exp(-t2 / sig2) / (SF_PI * sig2);
                double cb4 = cosb * cosb * cosb * cosb;
                g = SF_PI * fresnel(cosw) * pdf / (4.0 * cosi * cb4) / (sin(se) + esky);
                g *= s->glint_gain;
                if (g > 3.0)
                    g = 3.0;
            }
            P->glint = (float)g;
            if (gy >= 0.0)
                gsum += g;
            r->cdf[(size_t)v * W + u] = gsum;
            /* texture level from the pixel's ground footprint */
            double x1, y1, x2, y2, x3, y3, x4, y4;
            int ok = sf_cam_ground(cam, u - 0.5, v, &x1, &y1, NULL) &&
                     sf_cam_ground(cam, u + 0.5, v, &x2, &y2, NULL) &&
                     sf_cam_ground(cam, u, v - 0.5, &x3, &y3, NULL) &&
                     sf_cam_ground(cam, u, v + 0.5, &x4, &y4, NULL);
            double fp = 100.0;
            if (ok) {
                double a = hypot(x2 - x1, y2 - y1), b = hypot(x4 - x3, y4 - y3);
                fp = 0.5 * (sqrt(a * b) + (a > b ? a : b));
            }
            double lv = log2(fp / TEXEL_M) + 0.25;
            P->mip = (float)sf_clamp(lv, 0.0, r->tex.levels - 1.001);
            /* "brilinear": blend the two levels only in the middle 30 % of
             * the step, one level alone elsewhere (fewer second fetches) */
            int l0 = (int)P->mip;
            double fr = sf_clamp((P->mip - l0 - 0.35) / 0.3, 0.0, 1.0);
            P->l0 = (uint8_t)l0;
            P->lf = (uint8_t)(fr * 255.0);
            double lam0 = r->foam_w[l0], lam1 = r->foam_w[l0 + 1 < r->tex.levels ? l0 + 1 : l0];
            P->lam = (float)(lam0 + (lam1 - lam0) * fr);
        }
    r->glint_sum = gsum;
    size_t npx = (size_t)W * H;
    r->s_gpar = sf_alloc(sizeof(float) * npx);
    r->s_tb = sf_alloc(sizeof(float) * npx);
    r->s_glint = sf_alloc(sizeof(float) * npx);
    r->s_lam = sf_alloc(sizeof(float) * npx);
    r->s_th = sf_alloc(sizeof(float) * npx);
    for (int c = 0; c < 3; c++)
        r->s_lr[c] = sf_alloc(sizeof(float) * npx);
    for (size_t i = 0; i < npx; i++) {
        const sf_pix *P = &r->px[i];
        r->s_gpar[i] = P->gpar;
        r->s_tb[i] = P->tb;
        r->s_glint[i] = P->glint;
        r->s_lam[i] = P->lam;
        r->s_th[i] = P->th;
        for (int c = 0; c < 3; c++)
            r->s_lr[c][i] = P->lr[c];
    }
    for (int i = 0; i < 9; i++)
        r->rb[i] = sf_alloc(sizeof(float) * (size_t)W);
    r->rq = sf_alloc(sizeof(float) * 11 * (size_t)W);
    r->rfast = sf_alloc((size_t)W);
    r->maxsp = 40000;
    r->sp = sf_alloc(sizeof(sf_sparkle) * r->maxsp);
    r->gadd = sf_alloc(sizeof(float) * (size_t)W * H);
    r->rowx = sf_alloc(sizeof(float) * (size_t)W);
    r->nlx = (W - 1) / 4 + 2;
    r->nly = (H - 1) / 4 + 2;
    r->lat = sf_alloc(sizeof(float) * 11 * (size_t)r->nlx * r->nly);
    r->latok = sf_alloc((size_t)r->nlx * r->nly);
    r->latrow = sf_alloc(sizeof(float) * 11 * (size_t)r->nlx);
    r->latrowok = sf_alloc((size_t)r->nlx);
    r->rowy = sf_alloc(sizeof(float) * (size_t)W);
    r->Yp = sf_alloc(sizeof(float) * (size_t)W * H);
    r->Cbp = sf_alloc(sizeof(float) * (size_t)(W / 2) * (H / 2));
    r->Crp = sf_alloc(sizeof(float) * (size_t)(W / 2) * (H / 2));
    r->noise = sf_alloc(sizeof(float) * ((size_t)NOISE_N + (size_t)W + 8));
    sf_rng g = sf_rng_for(s->seed, sf_hash_str(s->name), 6);
    for (int i = 0; i < NOISE_N + W + 8; i++)
        r->noise[i] = (float)sf_gauss(&g);
    r->ae_ph[0] = sf_range(&g, 0.0, 2.0 * SF_PI);
    r->ae_ph[1] = sf_range(&g, 0.0, 2.0 * SF_PI);
    /* tone curve: linear up to 0.8, a soft shoulder to 1, then gamma 1/2.2 */
    for (int i = 0; i <= SF_TONE_N; i++) {
        double x = 4.0 * i / SF_TONE_N;
        double t = x <= 0.8 ? x : 0.8 + 0.2 * (1.0 - exp(-(x - 0.8) / 0.2));
        r->tone[i] = (float)pow(t, 1.0 / 2.2);
    }
    for (int i = 0; i < 4096; i++)
        r->sinlut[i] = (float)sin(2.0 * SF_PI * (i + 0.5) / 4096.0);
    /* JPEG quantisers (ITU-T T.81 Annex K tables, IJG quality scaling) */
    int q = s->jpeg_q;
    int scale = q < 50 ? 5000 / q : 200 - 2 * q;
    for (int i = 0; i < 64; i++) {
        int a = (JPEG_LUMA[i] * scale + 50) / 100, b = (JPEG_CHROMA[i] * scale + 50) / 100;
        r->qY[i] = (float)(a < 1 ? 1 : (a > 255 ? 255 : a));
        r->qC[i] = (float)(b < 1 ? 1 : (b > 255 ? 255 : b));
    }
    for (int k = 0; k < 8; k++)
        for (int n = 0; n < 8; n++)
            r->dct[k * 8 + n] =
                (float)((k == 0 ? sqrt(0.125) : 0.5) * cos((2 * n + 1) * k * SF_PI / 16.0));

    r->frame_seed = s->seed ^ sf_hash_str(s->name);
}

void sf_render_free(sf_render *r)
{
    sf_tex_free(&r->tex);
    sf_tex_free(&r->sand);
    free(r->rowx);
    free(r->s_gpar);
    free(r->s_tb);
    free(r->s_glint);
    free(r->s_lam);
    free(r->s_th);
    for (int c = 0; c < 3; c++)
        free(r->s_lr[c]);
    for (int i = 0; i < 9; i++)
        free(r->rb[i]);
    free(r->rq);
    free(r->rfast);
    free(r->lat);
    free(r->latok);
    free(r->latrow);
    free(r->latrowok);
    free(r->rowy);
    free(r->px);
    free(r->cdf);
    free(r->sp);
    free(r->gadd);
    free(r->Yp);
    free(r->Cbp);
    free(r->Crp);
    free(r->noise);
}

/* ---- sparkles ---- */

static void splat(sf_render *r, const sf_sparkle *q, float sign)
{
    int W = r->W, H = r->H;
    int cx = (int)floorf(q->x), cy = (int)floorf(q->y);
    float fx = q->x - cx, fy = q->y - cy;
    /* a small Gaussian (sigma 0.6 px) at the sub-pixel position */
    float wx[3], wy[3], sx = 0, sy = 0;
    for (int i = 0; i < 3; i++) {
        float dx = (float)(i - 1) - fx + 0.5f, dy = (float)(i - 1) - fy + 0.5f;
        wx[i] = expf(-dx * dx / 0.72f);
        wy[i] = expf(-dy * dy / 0.72f);
        sx += wx[i];
        sy += wy[i];
    }
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            int x = cx + i - 1, y = cy + j - 1;
            if (x < 0 || y < 0 || x >= W || y >= H)
                continue;
            float *g = &r->gadd[(size_t)y * W + x];
            if (sign > 0)
                *g += q->e * wx[i] * wy[j] / (sx * sy);
            else
                *g = 0.0f;
        }
}

static void sparkles(sf_render *r, int k)
{
    const sf_scene *s = r->s;
    int n = 0;
    for (int i = 0; i < r->nsp; i++)
        if (--r->sp[i].life > 0)
            r->sp[n++] = r->sp[i];
    r->nsp = n;
    if (s->sparkle_rate <= 0.0 || r->glint_sum <= 0.0)
        return;
    sf_rng g = sf_rng_for(r->frame_seed, (uint64_t)k, 7);
    /* mean number alive: half the glint's energy in sparkles of mean energy
     * SPARKLE_E; they live 1-3 frames (mean 2), so spawn half that a frame */
    double alive = 0.5 * s->sparkle_rate * r->glint_sum / SPARKLE_E;
    double spawn = alive / 2.0;
    int ns = (int)floor(spawn + sf_unif(&g));
    size_t npx = (size_t)r->W * r->H;
    for (int i = 0; i < ns && r->nsp < r->maxsp; i++) {
        double c = sf_unif(&g) * r->glint_sum;
        size_t lo = 0, hi = npx - 1;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (r->cdf[mid] < c)
                lo = mid + 1;
            else
                hi = mid;
        }
        sf_sparkle *q = &r->sp[r->nsp++];
        q->x = (float)((double)(lo % r->W) + sf_unif(&g) - 0.5);
        q->y = (float)((double)(lo / r->W) + sf_unif(&g) - 0.5);
        q->e = (float)(-SPARKLE_E * log(1.0 - sf_unif(&g) * 0.999));
        q->life = 1 + (int)(sf_unif(&g) * 3.0);
    }
}

/* ---- encoder ---- */

/* The 8-point orthonormal DCT-II of the eight columns of X at once (the
 * inner loops run across columns, so they vectorise), by its even/odd
 * split: s_i = x_i + x_(7-i) gives the even outputs, d_i = x_i - x_(7-i)
 * the odd ones. C is the basis C[k][n]. */
static inline void dct_cols(const float *restrict C, const float *restrict X, float *restrict O)
{
    float s[4][8], d[4][8];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 8; j++) {
            s[i][j] = X[i * 8 + j] + X[(7 - i) * 8 + j];
            d[i][j] = X[i * 8 + j] - X[(7 - i) * 8 + j];
        }
    for (int k = 0; k < 4; k++) {
        const float *ce = C + (2 * k) * 8, *co = C + (2 * k + 1) * 8;
        for (int j = 0; j < 8; j++) {
            O[(2 * k) * 8 + j] =
                ce[0] * s[0][j] + ce[1] * s[1][j] + ce[2] * s[2][j] + ce[3] * s[3][j];
            O[(2 * k + 1) * 8 + j] =
                co[0] * d[0][j] + co[1] * d[1][j] + co[2] * d[2][j] + co[3] * d[3][j];
        }
    }
}

/* its inverse, x_n = sum_k C[k][n] X_k, from the even and odd sums */
static inline void idct_cols(const float *restrict C, const float *restrict X, float *restrict O)
{
    for (int i = 0; i < 4; i++) {
        float e[8], o[8];
        for (int j = 0; j < 8; j++) {
            e[j] = C[0 * 8 + i] * X[0 * 8 + j] + C[2 * 8 + i] * X[2 * 8 + j] +
                   C[4 * 8 + i] * X[4 * 8 + j] + C[6 * 8 + i] * X[6 * 8 + j];
            o[j] = C[1 * 8 + i] * X[1 * 8 + j] + C[3 * 8 + i] * X[3 * 8 + j] +
                   C[5 * 8 + i] * X[5 * 8 + j] + C[7 * 8 + i] * X[7 * 8 + j];
        }
        for (int j = 0; j < 8; j++) {
            O[i * 8 + j] = e[j] + o[j];
            O[(7 - i) * 8 + j] = e[j] - o[j];
        }
    }
}

static inline void transpose8(const float *restrict X, float *restrict O)
{
    for (int i = 0; i < 8; i++)
        for (int j = 0; j < 8; j++)
            O[j * 8 + i] = X[i * 8 + j];
}

/* each 8x8 block (edge blocks padded by repeating the last row/column):
 * F = C X C^T quantised with steps q (rounded to nearest), X' = C^T F C.
 * Computed as columns, transpose, columns (F^T, so q is transposed too). */
static void dct_quant(const sf_render *r, float *p, int w, int h, const float *q, uint8_t *out,
                      float lo, float hi)
{
    const float *C = r->dct;
    float X[64], T[64], F[64];
    float qt[64], iqt[64];
    for (int i = 0; i < 8; i++)
        for (int j = 0; j < 8; j++) {
            qt[j * 8 + i] = q[i * 8 + j];
            iqt[j * 8 + i] = 1.0f / q[i * 8 + j];
        }
    for (int by = 0; by < h; by += 8)
        for (int bx = 0; bx < w; bx += 8) {
            for (int m = 0; m < 8; m++) {
                int y = by + m < h ? by + m : h - 1;
                const float *row = p + (size_t)y * w;
                if (bx + 8 <= w)
                    for (int n = 0; n < 8; n++)
                        X[m * 8 + n] = row[bx + n] - 128.0f;
                else
                    for (int n = 0; n < 8; n++)
                        X[m * 8 + n] = row[bx + n < w ? bx + n : w - 1] - 128.0f;
            }
            dct_cols(C, X, T); /* C X */
            transpose8(T, X);  /* X^T C^T */
            dct_cols(C, X, F); /* C X^T C^T = F^T */
            for (int i = 0; i < 64; i++) {
                float v = F[i] * iqt[i];
                /* round half away from zero, without a branch */
                float rq = (float)(int)(v + (v >= 0.0f ? 0.5f : -0.5f));
                F[i] = rq * qt[i];
            }
            idct_cols(C, F, T); /* C^T F^T */
            transpose8(T, X);   /* F C */
            idct_cols(C, X, T); /* C^T F C */
            for (int m = 0; m < 8 && by + m < h; m++) {
                uint8_t *o = out + (size_t)(by + m) * w + bx;
                int nn = bx + 8 <= w ? 8 : w - bx;
                for (int n = 0; n < nn; n++) {
                    float sv = T[m * 8 + n] + 128.5f;
                    sv = sv > lo ? sv : lo;
                    sv = sv < hi + 0.99f ? sv : hi + 0.99f;
                    o[n] = (uint8_t)(int)sv;
                }
            }
        }
}

/* ---- the frame ---- */

static inline float tone(const sf_render *r, float x)
{
    x = x * (float)(SF_TONE_N / 4.0) + 0.5f;
    x = x < 0.0f ? 0.0f : (x > (float)SF_TONE_N ? (float)SF_TONE_N : x);
    return r->tone[(int)x];
}


/* per-frame constants of the shading */
typedef struct {
    float wt, cv, sv, nrm;
    uint64_t wb; /* phase 1's share of the blend, 1/256 */
    float o0x, o0y, o1x, o1y;
    float c1a, s1a, c2a, s2a; /* chop bands' rotations cos/sin(w_b t) */
    float ce, se;             /* evolving noise rotation */
    float chopk;
    float ax0, ay0, ida, anxm, anym, andm;
    float bx0, by0, idb, bnxm, bnym;
} frame_k;

/* the smooth, water-borne quantities of a point of the sea, which the
 * lattice carries and the pixels interpolate */
enum { Q_PH, Q_SA, Q_ST, Q_W, Q_BD, Q_F, Q_C, Q_X0, Q_Y0, Q_X1, Q_Y1, Q_N };

#define TEX_OFF 2621.44f /* 64 tiles of 40.96 m: keeps texture coordinates positive */

/* the water quantities at ground point (gx, gy), inside grid A: the
 * lattice's nodes, and the pixels the lattice does not cover */
SF_INLINE void water_q(const sf_render *r, const frame_k *K, float gx, float gy, float *q)
{
    const sf_fields *f = r->f;
    int anx = f->anx;
    float fx = (gx - K->ax0) * K->ida, fy = (gy - K->ay0) * K->ida;
    int ix = (int)fx, iy = (int)fy;
    float ax = fx - (float)ix, ay = fy - (float)iy;
    const sf_cellA *c00 = &f->a[(size_t)iy * anx + ix], *c10 = c00 + 1, *c01 = c00 + anx,
                   *c11 = c01 + 1;
    float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
#define IA(fld) (w00 * c00->fld + w10 * c10->fld + w01 * c01->fld + w11 * c11->fld)
    float pp = IA(pp), eax = IA(ex), eay = IA(ey);
    q[Q_SA] = IA(sa);
    q[Q_ST] = IA(st);
    q[Q_BD] = IA(bd);
    q[Q_W] = IA(w);
#undef IA
    float ph = K->wt - pp;
    int pi_ = (int)floorf(ph * (float)(4096.0 / (2.0 * SF_PI))) & 4095;
    float sp = r->sinlut[pi_];
    q[Q_PH] = ph;
    /* the water is seen displaced by its orbital excursion */
    float wx = gx - eax * sp, wy = gy - eay * sp;
    float F = 0.0f;
    {
        float gfx = (wx - K->ax0) * K->ida, gfy = (wy - K->ay0) * K->ida;
        if (gfx >= 0.0f && gfy >= 0.0f && gfx < K->anxm && gfy < K->andm) {
            int jx0 = (int)gfx, jy0 = (int)gfy;
            float bx = gfx - (float)jx0, by = gfy - (float)jy0;
            const float *p = f->F + (size_t)jy0 * anx + jx0;
            float top = p[0] + bx * (p[1] - p[0]), bot = p[anx] + bx * (p[anx + 1] - p[anx]);
            F = top + by * (bot - top);
        }
    }
    q[Q_F] = F;
    {
        int bnx = f->bnx;
        float gfx = sf_clampf((wx - K->bx0) * K->idb, 0.0f, K->bnxm);
        float gfy = sf_clampf((wy - K->by0) * K->idb, 0.0f, K->bnym);
        int jx0 = (int)gfx, jy0 = (int)gfy;
        float bx = gfx - (float)jx0, by = gfy - (float)jy0;
        const sf_cellB *p00 = &f->b[(size_t)jy0 * bnx + jx0], *p10 = p00 + 1, *p01 = p00 + bnx,
                       *p11 = p01 + 1;
        float v00 = (1 - bx) * (1 - by), v10 = bx * (1 - by), v01 = (1 - bx) * by, v11 = bx * by;
#define IB(fld) (v00 * p00->fld + v10 * p10->fld + v01 * p01->fld + v11 * p11->fld)
        q[Q_C] = IB(c);
        q[Q_X0] = wx + IB(d0x) + K->o0x;
        q[Q_Y0] = wy + IB(d0y) + K->o0y;
        q[Q_X1] = wx + IB(d1x) + K->o1x;
        q[Q_Y1] = wy + IB(d1y) + K->o1y;
#undef IB
    }
}

static inline void far_shade(const sf_render *r, const frame_k *K, const sf_pix *px, float gl_add,
                             float gx, float gy, float *L)
{
    const palette *P = &PAL;
    uint64_t t0 = sf_tex_tri(&r->tex, gx + K->o0x, gy + K->o0y, px->l0, px->lf, r->inv_texel);
    float chop = (SF_CH(t0, 0) - 128.0f) * K->c1a + (SF_CH(t0, 1) - 128.0f) * K->s1a +
                 (SF_CH(t0, 2) - 128.0f) * K->c2a + (SF_CH(t0, 3) - 128.0f) * K->s2a;
    float refl = 1.0f + px->gpar * K->chopk * chop * 0.7071f;
    refl = refl < 0.0f ? 0.0f : refl;
    float gl = px->glint + gl_add;
    for (int c = 0; c < 3; c++)
        L[c] = px->tb * P->deep[c] + px->lr[c] * refl + gl * P->sun[c];
}

/* the shading of a run [a0, a1) of lattice-covered water pixels of a row:
 * plain arithmetic over arrays (it vectorises) */
static void shade_run(const sf_render *r, const palette *P, const frame_k *K, size_t row0, int a0,
                      int a1, float *const *Q, const float *restrict chop,
                      const float *restrict pfa, const float *restrict eva,
                      const float *restrict t7a, const float *restrict ssw,
                      const float *restrict rra, float *restrict Lr, float *restrict Lg,
                      float *restrict Lb)
{
    const float *restrict sgp = r->s_gpar + row0, *restrict stb = r->s_tb + row0,
                          *restrict slr0 = r->s_lr[0] + row0, *restrict slr1 = r->s_lr[1] + row0,
                          *restrict slr2 = r->s_lr[2] + row0, *restrict sgl = r->s_glint + row0,
                          *restrict slam = r->s_lam + row0, *restrict sth = r->s_th + row0,
                          *restrict gad = r->gadd + row0;
    const float *restrict QW = Q[Q_W], *restrict QF = Q[Q_F], *restrict QC = Q[Q_C],
                          *restrict QBD = Q[Q_BD];
    const float nrm = K->nrm, chopk = K->chopk * 0.7071f * nrm, body_slope = r->body_slope;
    const float kpf = nrm / 255.0f, kev = nrm / 40.0f, kgl = 0.03f * nrm * 0.7071f;
    const float d0 = P->deep[0], d1 = P->deep[1], d2 = P->deep[2];
    const float e0 = P->shallow[0] - d0, e1 = P->shallow[1] - d1, e2 = P->shallow[2] - d2;
    const float s0 = P->sed[0], s1 = P->sed[1], s2 = P->sed[2];
    const float u0 = P->sun[0], u1 = P->sun[1], u2 = P->sun[2];
    const float o0 = P->roll[0], o1 = P->roll[1], o2 = P->roll[2];
    const float q0 = P->res[0], q1 = P->res[1], q2 = P->res[2];
    const float h0 = P->haze[0], h1 = P->haze[1], h2 = P->haze[2];
    for (int u = a0; u < a1; u++) {
        float pf = 0.5f + pfa[u] * kpf;
        float tb7 = t7a[u] * kpf;
        float ev = eva[u] * kev;
        float fr = QW[u] * rra[u] * (1.25f + 0.9f * tb7);
        fr = fr > 0.0f ? fr : 0.0f;
        fr = fr < 1.0f ? fr : 1.0f;
        float F = QF[u];
        float hard = (pf - 1.0f + F * 1.12f) * (1.0f / 0.12f);
        hard = hard > 0.0f ? hard : 0.0f;
        hard = hard < 1.0f ? hard : 1.0f;
        float fres = hard + (F - hard) * slam[u];
        float C = QC[u];
        C = C > 0.0f ? C : 0.0f;
        float turb = C / (0.7f + C);
        float sw = ssw[u];
        float refl = 1.0f + sgp[u] * (sw + chopk * chop[u]);
        refl = refl > 0.0f ? refl : 0.0f;
        float gm = 1.0f + kgl * chop[u];
        gm = gm > 0.0f ? gm : 0.0f;
        gm = gm < 3.0f ? gm : 3.0f;
        float gl = sgl[u] * gm + gad[u];
        float keep = (1.0f - fr) * (1.0f - fres);
        float bm = (1.0f + 0.06f * ev) * (1.0f + body_slope * sw);
        float resb = (0.88f + 0.24f * pf) * fres * (1.0f - fr);
        float bd = QBD[u], tb = stb[u] * bm, th = sth[u], hz = 1.0f - th;
        float b0 = d0 + e0 * bd, b1 = d1 + e1 * bd, b2 = d2 + e2 * bd;
        b0 += (s0 - b0) * turb;
        b1 += (s1 - b1) * turb;
        b2 += (s2 - b2) * turb;
        float l0 = (tb * b0 + slr0[u] * refl + gl * u0) * keep + o0 * fr + q0 * resb;
        float l1 = (tb * b1 + slr1[u] * refl + gl * u1) * keep + o1 * fr + q1 * resb;
        float l2 = (tb * b2 + slr2[u] * refl + gl * u2) * keep + o2 * fr + q2 * resb;
        Lr[u] = th * l0 + hz * h0;
        Lg[u] = th * l1 + hz * h1;
        Lb[u] = th * l2 + hz * h2;
    }
}

/* the beach along a run [a0, a1) of a row: the sand tile, then plain
 * arithmetic (wet and dry sand, dune, vegetation, the swash film and its
 * foamy edge) */
static void beach_run(const sf_render *r, const palette *P, const frame_k *K, size_t row0, int a0,
                      int a1, const float *restrict gxr, const float *restrict gyr,
                      float *restrict Lr, float *restrict Lg, float *restrict Lb)
{
    float *restrict gr = r->rb[3], *restrict pa = r->rb[4], *restrict ri = r->rb[5],
                    *restrict mo = r->rb[6], *restrict upa = r->rb[7];
    float runup = (float)r->s->runup, kxw = (float)r->w->kx;
    for (int u = a0; u < a1; u++) {
        const sf_pix *px = &r->px[row0 + u];
        float tc[8];
        sf_tex_one(&r->sand, gxr[u] + TEX_OFF, gyr[u] + TEX_OFF, px->l0, px->lf, r->inv_texel, tc);
        gr[u] = (tc[0] - 128.0f) * (0.035f / 40.0f);
        pa[u] = (tc[1] - 128.0f) * (0.025f / 40.0f);
        ri[u] = (tc[2] - 128.0f) * (0.03f / 40.0f);
        /* the mottling: the blotch channel at an eighth of the scale */
        float tm[8];
        int lm = px->l0 > 3 ? px->l0 - 3 : 0;
        sf_tex_one(&r->sand, gxr[u] * 0.125f + TEX_OFF, gyr[u] * 0.125f + TEX_OFF, lm, 0u,
                   r->inv_texel, tm);
        mo[u] = (tm[3] - 128.0f) * (1.0f / 40.0f);
        /* the swash: up the beach after each bore reaches the shoreline */
        float pp = (K->wt - kxw * gxr[u]) * (float)(1.0 / (2.0 * SF_PI));
        pp -= floorf(pp);
        upa[u] = pp < 0.75f ? r->sinlut[(int)(pp * (2048.0f / 0.75f)) & 4095] : 0.0f;
    }
    const float *restrict sth = r->s_th + row0, *restrict stb = r->s_tb + row0,
                          *restrict slr0 = r->s_lr[0] + row0, *restrict slr1 = r->s_lr[1] + row0,
                          *restrict slr2 = r->s_lr[2] + row0;
    const float iw_wet = 1.0f / (4.0f + 0.3f * runup), iw8 = 1.0f / 8.0f, iw15 = 1.0f / 15.0f;
    for (int u = a0; u < a1; u++) {
        float gy = gyr[u], mott = mo[u], up = upa[u];
        float t;
        /* wet sand between the swash's reach and a little above it */
        t = (gy + runup + 4.0f + 0.6f * mott) * iw_wet;
        t = t > 0.0f ? t : 0.0f;
        t = t < 1.0f ? t : 1.0f;
        float wet = t * t * (3.0f - 2.0f * t);
        float ydune = -48.0f + 5.0f * mott;
        t = (ydune + 2.0f - gy) * iw8;
        t = t > 0.0f ? t : 0.0f;
        t = t < 1.0f ? t : 1.0f;
        float vm = 0.6f + 0.4f * mott + 4.0f * pa[u];
        vm = vm > 0.0f ? vm : 0.0f;
        vm = vm < 1.0f ? vm : 1.0f;
        float veg = t * t * (3.0f - 2.0f * t) * vm;
        t = (ydune + 15.0f - gy) * iw15;
        t = t > 0.0f ? t : 0.0f;
        t = t < 1.0f ? t : 1.0f;
        float dun = t * t * (3.0f - 2.0f * t);
        float tex = 1.0f + gr[u] + pa[u] + ri[u] * wet;
        float ye = -runup * up * up;
        /* the swash film (0 above its reach) and a foamy edge ~0.4 m wide */
        float dd = gy - ye;
        t = dd * (1.0f / 0.6f);
        t = t > 0.0f ? t : 0.0f;
        t = t < 1.0f ? t : 1.0f;
        float film = t * t * (3.0f - 2.0f * t) * 0.65f;
        float e = 1.0f - dd * (1.0f / 1.6f);
        e = e > 0.0f ? e : 0.0f;
        e = dd > 0.0f ? e : 0.0f;
        e = e * e;
        e = e * e;
        float gm = 0.5f + gr[u] * 8.0f;
        gm = gm > 0.0f ? gm : 0.0f;
        gm = gm < 1.0f ? gm : 1.0f;
        float edge = e * (0.5f + 0.5f * up) * gm * 0.8f;
        float th = sth[u], hz = 1.0f - th, tb = stb[u];
        float lr[3] = {slr0[u], slr1[u], slr2[u]};
        float out[3];
        for (int c = 0; c < 3; c++) {
            float sand = P->sand_dry[c] + (P->sand_wet[c] - P->sand_dry[c]) * wet;
            sand = sand + (P->dune[c] - sand) * dun;
            float L = (sand + (P->veg[c] - sand) * veg) * tex;
            float wv = P->shallow[c] * tb + lr[c];
            L = L + (wv - L) * film;
            L = L + (P->res[c] - L) * edge;
            out[c] = th * L + hz * P->haze[c];
        }
        Lr[u] = out[0];
        Lg[u] = out[1];
        Lb[u] = out[2];
    }
}

#define LAT 4 /* lattice spacing, pixels */

void sf_render_frame(sf_render *r, int k, uint8_t *yout, uint8_t *cbout, uint8_t *crout)
{
    const sf_scene *s = r->s;
    const sf_cam *cam = r->cam;
    const sf_fields *f = r->f;
    const palette *P = &PAL;
    int W = r->W, H = r->H, W2 = W / 2;
    double fps = (double)s->fps_num / s->fps_den, t = k / fps;
    float jx = (float)r->jx[k], jy = (float)r->jy[k];
    double gain =
        s->exposure * (1.0 + s->ae_amp * (0.6 * sin(2.0 * SF_PI * t / 7.3 + r->ae_ph[0]) +
                                          0.4 * sin(2.0 * SF_PI * t / 3.1 + r->ae_ph[1])));
    sparkles(r, k);
    for (int i = 0; i < r->nsp; i++)
        splat(r, &r->sp[i], 1.0f);

    /* per-frame constants */
    frame_k K;
    K.wt = (float)fmod(r->w->omega * t, 2.0 * SF_PI);
    K.cv = (float)cos(f->nu * t);
    K.sv = (float)sin(f->nu * t);
    double w0 = sf_tex_weight(f, 0, t), w1 = 1.0 - w0, nrm = 1.0 / sqrt(w0 * w0 + w1 * w1);
    K.nrm = (float)nrm;
    K.wb = (uint64_t)lround(w1 * 256.0);
    if (K.wb > 256u)
        K.wb = 256u;
    K.o0x = (float)fmod(f->off[0][0], 40.96) + TEX_OFF;
    K.o0y = (float)fmod(f->off[0][1], 40.96) + TEX_OFF;
    K.o1x = (float)fmod(f->off[1][0], 40.96) + TEX_OFF;
    K.o1y = (float)fmod(f->off[1][1], 40.96) + TEX_OFF;
    K.c1a = (float)cos(r->chop_w[0] * t);
    K.s1a = (float)sin(r->chop_w[0] * t);
    K.c2a = (float)cos(r->chop_w[1] * t);
    K.s2a = (float)sin(r->chop_w[1] * t);
    K.ce = (float)cos(2.0 * SF_PI * t / EVOLVE_PERIOD);
    K.se = (float)sin(2.0 * SF_PI * t / EVOLVE_PERIOD);
    K.chopk = (float)(CHOP_SLOPE * s->chop_gain / 40.0);
    K.ax0 = (float)f->ax0;
    K.ay0 = (float)f->ay0;
    K.ida = (float)(1.0 / f->da);
    K.anxm = (float)(f->anx - 1);
    K.anym = (float)(f->any - 1);
    K.andm = (float)(f->any_dyn - 1);
    K.bx0 = (float)f->bx0;
    K.by0 = (float)f->by0;
    K.idb = (float)(1.0 / f->db);
    K.bnxm = (float)(f->bnx - 1) - 1e-3f;
    K.bnym = (float)(f->bny - 1) - 1e-3f;
    float invF = (float)(1.0 / cam->F);
    float alt = (float)cam->pos[2], cpx = (float)cam->pos[0], cpy = (float)cam->pos[1];
    float vig = (float)s->vignette, ihd2 = (float)(4.0 / ((double)W * W + (double)H * H));
    float fg = (float)gain;
    float *gxr = r->rowx, *gyr = r->rowy;
    memset(r->Cbp, 0, sizeof(float) * (size_t)W2 * (H / 2));
    memset(r->Crp, 0, sizeof(float) * (size_t)W2 * (H / 2));

    /* the lattice: every LAT pixels, exact at its nodes */
    int nlx = r->nlx, nly = r->nly;
    for (int j = 0; j < nly; j++)
        for (int i = 0; i < nlx; i++) {
            float *q = r->lat + ((size_t)j * nlx + i) * Q_N;
            uint8_t *ok = &r->latok[(size_t)j * nlx + i];
            double gx, gy;
            *ok = 0;
            if (!sf_cam_ground(cam, i * LAT + jx, j * LAT + jy, &gx, &gy, NULL))
                continue;
            float fx = ((float)gx - K.ax0) * K.ida, fy = ((float)gy - K.ay0) * K.ida;
            if (!(fx >= 0.0f && fy >= 0.0f && fx < K.anxm && fy < K.anym))
                continue;
            water_q(r, &K, (float)gx, (float)gy, q);
            *ok = 1;
        }

    float q[Q_N];
    float *Lr = r->rb[0], *Lg = r->rb[1], *Lb = r->rb[2];
    float *chop = r->rb[3], *pfa = r->rb[4], *eva = r->rb[5], *t7a = r->rb[6], *ssw = r->rb[7],
          *rra = r->rb[8];
    float *Q[Q_N];
    for (int c = 0; c < Q_N; c++)
        Q[c] = r->rq + (size_t)c * W;
    uint8_t *fast = r->rfast;
    float ur = (float)r->s->runup;
    (void)ur;
    for (int v = 0; v < H; v++) {
        size_t row0 = (size_t)v * W;
        /* the row's ground points (frame 0's camera at the shifted pixel) */
        {
            float bb = ((float)v + jy - (float)cam->cy) * invF;
            float drx = (float)cam->f[0] - (float)cam->up[0] * bb;
            float dry = (float)cam->f[1] - (float)cam->up[1] * bb;
            float drz = (float)cam->f[2] - (float)cam->up[2] * bb;
            float rx = (float)cam->right[0] * invF, ry = (float)cam->right[1] * invF,
                  rz = (float)cam->right[2] * invF;
            for (int u = 0; u < W; u++) {
                float a = (float)u + jx - (float)cam->cx;
                float dz = drz + rz * a;
                float tt = dz < -1e-6f ? -alt / dz : -1.0f;
                gxr[u] = cpx + tt * (drx + rx * a);
                gyr[u] = tt > 0.0f ? cpy + tt * (dry + ry * a) : 1e30f;
            }
        }
        /* the two lattice rows around this row, blended to it */
        int lj = v / LAT;
        float ay = (float)(v - lj * LAT) * (1.0f / LAT);
        {
            const float *qa = r->lat + (size_t)lj * nlx * Q_N, *qb = qa + (size_t)nlx * Q_N;
            float *o = r->latrow;
            for (int i = 0; i < nlx * Q_N; i++)
                o[i] = qa[i] + ay * (qb[i] - qa[i]);
            const uint8_t *ka = r->latok + (size_t)lj * nlx, *kb = ka + nlx;
            for (int i = 0; i < nlx; i++)
                r->latrowok[i] = ka[i] & kb[i];
        }
        /* 1. sky, beach and the pixels the lattice does not cover; mark the rest */
        for (int u = 0; u < W; u++) {
            size_t idx = row0 + u;
            const sf_pix *px = &r->px[idx];
            float gx = gxr[u], gy = gyr[u];
            float L[3];
            fast[u] = 0;
            if (gy > 1e29f) { /* sky */
                L[0] = px->lr[0];
                L[1] = px->lr[1];
                L[2] = px->lr[2];
            } else {
                if (gy < 0.0f) {
                    fast[u] = 2;
                    continue;
                } else {
                    int li = u / LAT;
                    if (r->latrowok[li] & r->latrowok[li + 1]) {
                        fast[u] = 1;
                        continue;
                    }
                    float fx = (gx - K.ax0) * K.ida, fy = (gy - K.ay0) * K.ida;
                    if (fx >= 0.0f && fy >= 0.0f && fx < K.anxm && fy < K.anym) {
                        /* the lattice does not cover it: its quantities exactly */
                        water_q(r, &K, gx, gy, q);
                        for (int c = 0; c < Q_N; c++)
                            Q[c][u] = q[c];
                        fast[u] = 3;
                        continue;
                    }
                    far_shade(r, &K, px, r->gadd[idx], gx, gy, L);
                }
                float th = px->th;
                for (int c = 0; c < 3; c++)
                    L[c] = th * L[c] + (1.0f - th) * P->haze[c];
            }
            Lr[u] = L[0];
            Lg[u] = L[1];
            Lb[u] = L[2];
        }
        /* 2. the beach and the lattice-covered water, run by run, in stages */
        for (int a0 = 0; a0 < W;) {
            if (!fast[a0]) {
                a0++;
                continue;
            }
            int a1 = a0;
            uint8_t kind = fast[a0];
            while (a1 < W && fast[a1] == kind)
                a1++;
            if (kind == 2) {
                beach_run(r, P, &K, row0, a0, a1, gxr, gyr, Lr, Lg, Lb);
                a0 = a1;
                continue;
            }
            /* 2a. the water quantities, interpolated along the row (kind 1;
             * kind 3 has them exactly already) */
            for (int u = a0; u < a1 && kind == 1; u++) {
                int li = u / LAT;
                float ax = (float)(u - li * LAT) * (1.0f / LAT);
                const float *qa = r->latrow + (size_t)li * Q_N, *qb = qa + Q_N;
                for (int c = 0; c < Q_N; c++)
                    Q[c][u] = qa[c] + ax * (qb[c] - qa[c]);
            }
            /* 2b. the texture: both phases, blended in the packed bytes,
             * then unpacked with the contrast renormalisation */
            for (int u = a0; u < a1; u++) {
                const sf_pix *px = &r->px[row0 + u];
                float tc[8];
                sf_tex_pair(&r->tex, Q[Q_X0][u], Q[Q_Y0][u], Q[Q_X1][u], Q[Q_Y1][u], px->l0, px->lf,
                            (uint32_t)K.wb, r->inv_texel, tc);
                chop[u] = (tc[0] - 128.0f) * K.c1a + (tc[1] - 128.0f) * K.s1a +
                          (tc[2] - 128.0f) * K.c2a + (tc[3] - 128.0f) * K.s2a;
                pfa[u] = tc[4] - 127.5f;
                eva[u] = (tc[5] - 128.0f) * K.ce + (tc[6] - 128.0f) * K.se;
                t7a[u] = tc[7] - 127.5f;
            }
            /* 2c. the lookups: profile of the swell, roller */
            float nrm = K.nrm;
            for (int u = a0; u < a1; u++) {
                float ph = Q[Q_PH][u];
                int pi_ = (int)floorf(ph * (float)(4096.0 / (2.0 * SF_PI))) & 4095;
                ssw[u] = Q[Q_SA][u] * r->wshape[(int)Q[Q_ST][u]][pi_ >> 2];
                float pf = pfa[u] * (nrm / 255.0f), tb7 = t7a[u] * (nrm / 255.0f);
                rra[u] = sf_roller(f, ph + 0.8f * tb7 + 0.5f * pf);
            }
            /* 2d. the shading: plain arithmetic over arrays */
            shade_run(r, P, &K, row0, a0, a1, Q, chop, pfa, eva, t7a, ssw, rra, Lr, Lg, Lb);
            a0 = a1;
        }
        /* 3. vignetting, exposure, tone curve, BT.601 studio range */
        float vc = (float)v - (float)cam->cy;
        float *Yrow = r->Yp + row0;
        for (int u = 0; u < W; u++) {
            float du = (float)u - (float)cam->cx;
            float vg = fg * (1.0f - vig * (du * du + vc * vc) * ihd2);
            Lr[u] = tone(r, Lr[u] * vg);
            Lg[u] = tone(r, Lg[u] * vg);
            Lb[u] = tone(r, Lb[u] * vg);
        }
        for (int u = 0; u < W; u++)
            Yrow[u] = 16.0f + 65.481f * Lr[u] + 128.553f * Lg[u] + 24.966f * Lb[u];
        float *cbr = r->Cbp + (size_t)(v >> 1) * W2, *crr = r->Crp + (size_t)(v >> 1) * W2;
        for (int u = 0; u < W2; u++) {
            float R = Lr[2 * u] + Lr[2 * u + 1], G = Lg[2 * u] + Lg[2 * u + 1],
                  B = Lb[2 * u] + Lb[2 * u + 1];
            cbr[u] += 0.25f * (256.0f - 37.797f * R - 74.203f * G + 112.0f * B);
            crr[u] += 0.25f * (256.0f + 112.0f * R - 93.786f * G - 18.214f * B);
        }
    }
    for (int i = 0; i < r->nsp; i++)
        splat(r, &r->sp[i], -1.0f);

    /* sensor noise: a fresh random offset into the normal table per row */
    sf_rng g = sf_rng_for(r->frame_seed, (uint64_t)k, 8);
    float sy = (float)s->noise_sigma, sc = 0.6f * sy;
    for (int v = 0; v < H; v++) {
        const float *nz = r->noise + (sf_next(&g) & (NOISE_N - 1));
        float *row = r->Yp + (size_t)v * W;
        for (int u = 0; u < W; u++)
            row[u] += sy * nz[u];
    }
    for (int v = 0; v < H / 2; v++) {
        const float *nb = r->noise + (sf_next(&g) & (NOISE_N - 1));
        const float *nr = r->noise + (sf_next(&g) & (NOISE_N - 1));
        for (int u = 0; u < W2; u++) {
            r->Cbp[(size_t)v * W2 + u] += sc * nb[u];
            r->Crp[(size_t)v * W2 + u] += sc * nr[u];
        }
    }
    dct_quant(r, r->Yp, W, H, r->qY, yout, 16.0f, 235.0f);
    dct_quant(r, r->Cbp, W2, H / 2, r->qC, cbout, 16.0f, 240.0f);
    dct_quant(r, r->Crp, W2, H / 2, r->qC, crout, 16.0f, 240.0f);
}
