/* fields.c - the ground grids and their semi-Lagrangian advection (fields.h). */
#include "fields.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"

#define KD_ATTEN 0.35  /* diffuse attenuation of the water, 1/m */
#define ROLLER_LEN 0.6 /* roller decay behind the front, rad */
#define ROLLER_RISE 0.05
#define FOAM_RATE 0.9  /* 1/s at whitewater 1 */
#define SED_GAIN 2.5   /* steady turbidity in a fully breaking cell */
#define TEX_PERIOD 3.0 /* s */

static void footprint(const sf_cam *cam, double margin, double R, double bb[4])
{
    /* nadir */
    double nx = cam->pos[0], ny = cam->pos[1];
    bb[0] = bb[2] = 1e30;
    bb[1] = bb[3] = -1e30;
    int W = cam->w, H = cam->h;
    for (int k = 0; k <= 64; k++)
        for (int e = 0; e <= 64; e++) {
            double u = -margin + (W - 1 + 2 * margin) * k / 64.0;
            double v = -margin + (H - 1 + 2 * margin) * e / 64.0;
            double x, y, d[3];
            if (!sf_cam_ground(cam, u, v, &x, &y, NULL)) {
                sf_cam_ray(cam, u, v, d);
                double hn = sqrt(d[0] * d[0] + d[1] * d[1]);
                if (hn < 1e-9)
                    continue;
                x = nx + R * d[0] / hn;
                y = ny + R * d[1] / hn;
            } else {
                double r = hypot(x - nx, y - ny);
                if (r > R) {
                    x = nx + (x - nx) * R / r;
                    y = ny + (y - ny) * R / r;
                }
            }
            if (x < bb[0])
                bb[0] = x;
            if (x > bb[1])
                bb[1] = x;
            if (y < bb[2])
                bb[2] = y;
            if (y > bb[3])
                bb[3] = y;
        }
}

/* smooth anisotropic noise: sum of sinusoids, alongshore wavelengths
 * [lx0, lx1], cross-shore [ly0, ly1], unit RMS */
static void ragged(void *out, size_t stride, int nx, int ny, double x0, double y0, double d,
                   sf_rng *g, double lx0, double lx1, double ly0, double ly1, int off)
{
    enum { NC = 16 };
    double *cx = sf_alloc(sizeof(double) * nx * 2), *cy = sf_alloc(sizeof(double) * ny * 2);
    double amp = sqrt(2.0 / NC);
    for (int c = 0; c < NC; c++) {
        double kx = 2.0 * SF_PI / (lx0 * pow(lx1 / lx0, sf_unif(g))) * (sf_unif(g) < 0.5 ? -1 : 1);
        double ky = 2.0 * SF_PI / (ly0 * pow(ly1 / ly0, sf_unif(g)));
        double p = 2.0 * SF_PI * sf_unif(g);
        for (int i = 0; i < nx; i++) {
            cx[2 * i] = sin(kx * (x0 + i * d));
            cx[2 * i + 1] = cos(kx * (x0 + i * d));
        }
        for (int j = 0; j < ny; j++) {
            cy[2 * j] = amp * cos(ky * (y0 + j * d) + p);
            cy[2 * j + 1] = amp * sin(ky * (y0 + j * d) + p);
        }
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++) {
                float *o = (float *)((char *)out + ((size_t)j * nx + i) * stride) + off;
                *o += (float)(cx[2 * i] * cy[2 * j] + cx[2 * i + 1] * cy[2 * j + 1]);
            }
    }
    free(cx);
    free(cy);
}

/* the render's wave fields of a cell for the crest of height H and
 * whitewater W now passing, with the ragged-front term rho */
static inline void set_wave(sf_cellA *a, const sf_statA *s, float rho, float dummy, float H,
                            float W)
{
    (void)dummy;
    a->pp = s->phi - rho;
    a->ex = H * s->qx;
    a->ey = H * s->qy;
    a->sa = H * s->qa;
    float hr = H * s->ih;
    a->st = sf_clampf((hr - 0.2f) * (7.0f / 0.5f), 0.0f, 7.0f);
    a->w = W;
}

/* The Stokes drift of the crest now passing, (du, dv) m/s along its
 * propagation: what the tracers need besides the current for the surface
 * the render draws to have the current as its Eulerian mean. The render
 * shows the water at x displaced by xi = e sin(omega t - k x); a pattern
 * F(x - xi - D t) seen at a fixed x moves at (e omega cos + D) / (1 + e k
 * cos), whose mean over a period is (omega / k)(1 - 1/sqrt(1 - eps^2)) + D /
 * sqrt(1 - eps^2), eps = e k. That is zero (the mean flow is the current
 * alone) for D = (omega / k)(1 - sqrt(1 - eps^2)) = omega k e^2 / 2 (1 +
 * eps^2 / 4 + ...), the horizontal excursion's share of the Stokes drift
 * (docs/surf.md). Without it a fixed pixel would see a mean flow against
 * the waves of that size: up to 0.2 m/s where unbroken swell runs into
 * shallow water (a bar's gap, the trough behind it). */
static inline void stokes_drift(const sf_cellA *a, const sf_statA *s, float omega, float *du,
                                float *dv)
{
    float e2 = a->ex * a->ex + a->ey * a->ey;
    if (!(e2 > 0.0f) || !(s->k > 0.0f)) {
        *du = *dv = 0.0f;
        return;
    }
    float eps2 = e2 * s->k * s->k;
    if (eps2 > 0.99f)
        eps2 = 0.99f;
    float d = omega / s->k * eps2 / (1.0f + sqrtf(1.0f - eps2)); /* 1 - sqrt(1 - x), stably */
    float g = d / sqrtf(e2);
    *du = g * a->ex;
    *dv = g * a->ey;
}

void sf_fields_init(sf_fields *f, const sf_world *w, const sf_cam *cam, double margin_px,
                    double view_x, double view_y)
{
    const sf_scene *s = w->s;
    memset(f, 0, sizeof *f);
    f->w = w;
    double bb[4];
    footprint(cam, margin_px, s->max_range, bb);
    /* margins: 12 m around (orbital excursion, interpolation), land only to -8 m */
    bb[0] -= 12.0;
    bb[1] += 12.0;
    bb[2] -= 12.0;
    bb[3] += 12.0;
    if (bb[2] < -8.0)
        bb[2] = -8.0;
    if (bb[3] < 20.0)
        bb[3] = 20.0;
    if (bb[2] > bb[3] - 20.0)
        bb[2] = bb[3] - 20.0;
    f->da = 0.5;
    while (((bb[1] - bb[0]) / f->da + 2) * ((bb[3] - bb[2]) / f->da + 2) > 4.0e6)
        f->da *= 1.25;
    f->ax0 = bb[0];
    f->ay0 = bb[2];
    f->anx = (int)ceil((bb[1] - bb[0]) / f->da) + 2;
    f->any = (int)ceil((bb[3] - bb[2]) / f->da) + 2;
    double ydyn = w->y_peak + 1.6 * w->head_len + 15.0;
    f->any_dyn = (int)ceil((ydyn - f->ay0) / f->da) + 1;
    if (f->any_dyn > f->any)
        f->any_dyn = f->any;
    if (f->any_dyn < 2)
        f->any_dyn = 2;
    int nx = f->anx, ny = f->any, nd = f->any_dyn;
    size_t na = (size_t)nx * ny, nda = (size_t)nx * nd;
    f->a = sf_alloc(sizeof(sf_cellA) * na);
    f->sa = sf_alloc(sizeof(sf_statA) * na);
    f->F = sf_alloc(sizeof(float) * nda);
    f->Fn = sf_alloc(sizeof(float) * nda);
    for (int c = 0; c < SF_NCLASS; c++) {
        f->Hk[c] = sf_alloc(sizeof(float) * nda);
        f->Wk[c] = sf_alloc(sizeof(float) * nda);
    }
    for (int r = 0; r < s->nrips; r++)
        f->Ua[r] = sf_alloc(sizeof(float) * 2 * nda);
    f->ulsA = sf_alloc(sizeof(float) * ny);
    /* the columns each dynamic row updates after the spin-up: the view
     * (with the margin) and 40 m on either side, so what flows in during a
     * clip comes from cells that were updated all along */
    f->ai0 = sf_alloc(sizeof(int) * nd);
    f->ai1 = sf_alloc(sizeof(int) * nd);
    for (int j = 0; j < nd; j++) {
        f->ai0[j] = nx;
        f->ai1[j] = 0;
    }
    {
        int W = cam->w, H = cam->h;
        for (int k = 0; k <= 96; k++)
            for (int e = 0; e <= 96; e++) {
                double u = -margin_px + (W - 1 + 2 * margin_px) * k / 96.0;
                double v = -margin_px + (H - 1 + 2 * margin_px) * e / 96.0;
                double x, y;
                if (!sf_cam_ground(cam, u, v, &x, &y, NULL))
                    continue;
                int j = (int)floor((y - f->ay0) / f->da);
                for (int jj = j - 80; jj <= j + 80; jj++) { /* +-40 m in y too */
                    if (jj < 0 || jj >= nd)
                        continue;
                    int i0 = (int)floor((x - 40.0 - f->ax0) / f->da),
                        i1 = (int)ceil((x + 40.0 - f->ax0) / f->da);
                    if (i0 < f->ai0[jj])
                        f->ai0[jj] = i0;
                    if (i1 > f->ai1[jj])
                        f->ai1[jj] = i1;
                }
            }
        for (int j = 0; j < nd; j++) {
            if (f->ai0[j] < 0)
                f->ai0[j] = 0;
            if (f->ai1[j] > nx)
                f->ai1[j] = nx;
        }
    }

    /* static wave fields per cell */
    double *ky = sf_alloc(sizeof(double) * ny);
    for (int i = 0; i < nx; i++) {
        double x = f->ax0 + i * f->da;
        double phi = w->kx * x, yprev = 0.0, kyprev = 0.0;
        int started = 0;
        for (int j = 0; j < ny; j++) {
            double y = f->ay0 + j * f->da;
            sf_statA *c = &f->sa[(size_t)j * nx + i];
            sf_cellA *ca = &f->a[(size_t)j * nx + i];
            double h = sf_depth(w, x, y);
            c->h = (float)(y <= 0.0 ? (h < 0.0 ? h : -0.01) : h);
            c->ih = c->h > 0.05f ? 1.0f / c->h : 0.0f;
            double hh = h < 0.02 ? 0.02 : h;
            double k = sf_world_k(w, hh);
            c->k = (float)k;
            double sn = sf_snell_sin(w, k), cs = sqrt(1.0 - sn * sn);
            ky[j] = k * cs;
            if (y > 0.0) {
                if (!started) { /* from the shoreline y = 0 */
                    double k0 = sf_world_k(w, 0.02);
                    double s0 = sf_snell_sin(w, k0);
                    kyprev = k0 * sqrt(1.0 - s0 * s0);
                    yprev = 0.0;
                    started = 1;
                }
                phi -= 0.5 * (kyprev + ky[j]) * (y - yprev);
                yprev = y;
                kyprev = ky[j];
            }
            c->phi = (float)phi;
            double kh = k * hh;
            double coth = 1.0 / tanh(kh);
            /* propagation direction: shoreward, alongshore as kx */
            double ex = sn, ey = -cs;
            c->qx = (float)(0.5 * coth * ex);
            c->qy = (float)(0.5 * coth * ey);
            c->qa = (float)(0.5 * k * (ex * view_x + ey * view_y));
            ca->bd = y > 0.0 ? (float)exp(-2.0 * KD_ATTEN * hh) : 0.0f;
            if (y <= 0.0) {
                c->qx = c->qy = c->qa = 0.0f;
            }
            /* nominal height (shoaled from y_off, no breaking) for rows
             * outside the dynamic band */
            double cg = sf_group_ratio(kh) * w->omega / k;
            double Hn = s->wave_H * sqrt(w->cg_off * w->cos_off / (cg * cs));
            if (Hn > s->gamma_b * hh)
                Hn = s->gamma_b * hh;
            c->hn = y > 0.0 ? (float)Hn : 0.0f;
        }
    }
    free(ky);
    sf_rng g = sf_rng_for(s->seed, sf_hash_str(s->name), 3);
    /* ragged fronts: each front displaced alongshore-varying by delta(x, t)
     * (RMS 1 m in the surf zone, alongshore wavelengths 4-18 m, no
     * cross-shore variation so the fronts still travel at c), as a phase
     * k delta; they belong to the bores, so offshore of the breakers delta
     * fades to a tenth */
    ragged(f->sa, sizeof(sf_statA), nx, ny, f->ax0, f->ay0, f->da, &g, 4.0, 18.0, 1e12, 1e12, 1);
    ragged(f->sa, sizeof(sf_statA), nx, ny, f->ax0, f->ay0, f->da, &g, 4.0, 18.0, 1e12, 1e12, 2);
    for (int j = 0; j < ny; j++) {
        double y = f->ay0 + j * f->da;
        float a =
            (float)(1.0 * (1.0 - 0.9 * sf_smooth(s->bar_y + 1.5 * s->bar_sigma, s->y_off, y)));
        for (int i = 0; i < nx; i++) {
            sf_statA *st = &f->sa[(size_t)j * nx + i];
            double hh = st->h < 0.02 ? 0.02 : st->h;
            float k = (float)sf_world_k(w, hh);
            st->ra *= a * k;
            st->rb *= a * k;
        }
    }
    /* foam patchiness: 4-20 m alongshore, 6-25 m cross-shore */
    f->smod = sf_alloc(sizeof(float) * nda);
    ragged(f->smod, sizeof(float), nx, nd, f->ax0, f->ay0, f->da, &g, 4.0, 20.0, 6.0, 25.0, 0);
    for (size_t k = 0; k < nda; k++)
        f->smod[k] = sf_clampf(0.85f + 0.45f * f->smod[k], 0.15f, 1.6f);

    /* wave classes in the dynamic rows, column by column */
    float *colH[SF_NCLASS], *colW[SF_NCLASS];
    for (int c = 0; c < SF_NCLASS; c++) {
        colH[c] = sf_alloc(sizeof(float) * nd);
        colW[c] = sf_alloc(sizeof(float) * nd);
    }
    for (int i = 0; i < nx; i++) {
        double x = f->ax0 + i * f->da;
        sf_wave_column(w, x, f->ay0, f->da, nd, colH, colW);
        for (int c = 0; c < SF_NCLASS; c++)
            for (int j = 0; j < nd; j++) {
                f->Hk[c][(size_t)j * nx + i] = colH[c][j];
                f->Wk[c][(size_t)j * nx + i] = colW[c][j];
            }
    }
    for (int c = 0; c < SF_NCLASS; c++) {
        free(colH[c]);
        free(colW[c]);
    }
    for (int j = 0; j < nd; j++)
        for (int i = 0; i < nx; i++) {
            size_t k = (size_t)j * nx + i;
            f->sa[k].hn = f->Hk[2][k];
        }
    /* the render's cells: outside the dynamic rows they keep the nominal wave */
    for (size_t k = 0; k < na; k++)
        set_wave(&f->a[k], &f->sa[k], 0.0f, 0.0f, f->sa[k].hn, 0.0f);

    /* currents on grid A (dynamic rows) */
    for (int j = 0; j < ny; j++)
        f->ulsA[j] = (float)sf_longshore(w, f->ay0 + j * f->da);
    for (int r = 0; r < s->nrips; r++)
        for (int j = 0; j < nd; j++)
            for (int i = 0; i < nx; i++) {
                double u, v;
                sf_rip_current(w, r, f->ax0 + i * f->da, f->ay0 + j * f->da, &u, &v);
                size_t k = (size_t)j * nx + i;
                f->Ua[r][2 * k] = (float)u;
                f->Ua[r][2 * k + 1] = (float)v;
            }

    /* grid B: 2 m over the same area */
    f->db = 2.0;
    f->bx0 = f->ax0 - 4.0;
    f->by0 = f->ay0 - 4.0;
    f->bnx = (int)ceil((f->anx * f->da + 8.0) / f->db) + 2;
    f->bny = (int)ceil((f->any * f->da + 8.0) / f->db) + 2;
    size_t nb = (size_t)f->bnx * f->bny;
    f->b = sf_alloc(sizeof(sf_cellB) * nb);
    f->bn = sf_alloc(sizeof(sf_cellB) * nb);
    f->src = sf_alloc(sizeof(float) * nb);
    f->ulsB = sf_alloc(sizeof(float) * f->bny);
    f->bA = sf_alloc(sizeof(int) * nb);
    for (int r = 0; r < s->nrips; r++)
        f->Ub[r] = sf_alloc(sizeof(float) * 2 * nb);
    for (int j = 0; j < f->bny; j++) {
        double y = f->by0 + j * f->db;
        f->ulsB[j] = (float)sf_longshore(w, y);
        for (int i = 0; i < f->bnx; i++) {
            double x = f->bx0 + i * f->db;
            size_t k = (size_t)j * f->bnx + i;
            for (int r = 0; r < s->nrips; r++) {
                double u, v;
                sf_rip_current(w, r, x, y, &u, &v);
                f->Ub[r][2 * k] = (float)u;
                f->Ub[r][2 * k + 1] = (float)v;
            }
            /* sediment source: the time-mean whitewater of the nominal
             * class near this point (grid A's dynamic rows), over the
             * turbidity's lifetime */
            int ia = (int)lround((x - f->ax0) / f->da), ja = (int)lround((y - f->ay0) / f->da);
            f->bA[k] = ia >= 0 && ia < nx && ja >= 0 && ja < ny ? ja * nx + ia : -1;
            double wm = 0.0;
            if (ia >= 0 && ia < nx && ja >= 0 && ja < nd)
                wm = f->Wk[2][(size_t)ja * nx + ia];
            f->src[k] = (float)(SED_GAIN * wm / s->sed_tau);
        }
    }

    /* roller profile: a sharp front at phase 0, decaying behind it */
    double tot = 0.0;
    f->rcum[0] = 0.0f;
    for (int i = 0; i <= SF_ROLLER_N; i++) {
        double p = 2.0 * SF_PI * i / SF_ROLLER_N;
        double r = (1.0 - exp(-p / ROLLER_RISE)) * exp(-p / ROLLER_LEN);
        /* fades out before the next crest */
        r *= 1.0 - sf_smooth(4.0, 2.0 * SF_PI, p);
        f->roller[i] = (float)r;
        if (i > 0) {
            tot += 0.5 * (f->roller[i - 1] + r) * (2.0 * SF_PI / SF_ROLLER_N);
            f->rcum[i] = (float)tot;
        }
    }
    f->roller_total = tot;
    f->foam_rate = FOAM_RATE;
    f->nu = w->omega / 2.7;
    f->mtab = sf_alloc(sizeof(float) * SF_MTAB_N);
    for (int n = 0; n < SF_MTAB_N; n++)
        f->mtab[n] = (float)sf_crest_mult(w, n - SF_MTAB_OFF);
    f->tex_period = TEX_PERIOD;
    f->cycle[0] = f->cycle[1] = -(1l << 40);
}

void sf_fields_free(sf_fields *f)
{
    free(f->a);
    free(f->sa);
    free(f->F);
    free(f->Fn);
    free(f->smod);
    for (int c = 0; c < SF_NCLASS; c++) {
        free(f->Hk[c]);
        free(f->Wk[c]);
    }
    for (int r = 0; r < SF_MAX_RIPS; r++) {
        free(f->Ua[r]);
        free(f->Ub[r]);
    }
    free(f->ulsA);
    free(f->ai0);
    free(f->ai1);
    free(f->b);
    free(f->bn);
    free(f->src);
    free(f->ulsB);
    free(f->bA);
    free(f->mtab);
    memset(f, 0, sizeof *f);
}

/* cumulative roller integral up to phase p (continuous over periods) */
static double rcum(const sf_fields *f, double p)
{
    double per = floor(p / (2.0 * SF_PI));
    double fr = (p - per * 2.0 * SF_PI) * (SF_ROLLER_N / (2.0 * SF_PI));
    int i = (int)fr;
    if (i >= SF_ROLLER_N)
        i = SF_ROLLER_N - 1;
    double a = fr - i;
    return per * f->roller_total + f->rcum[i] + a * (f->rcum[i + 1] - f->rcum[i]);
}

double sf_tex_weight(const sf_fields *f, int p, double t)
{
    double u = t / f->tex_period + 0.5 * p;
    double fr = u - floor(u);
    return 1.0 - fabs(2.0 * fr - 1.0);
}

static void step_A(sf_fields *f, double t, double dt)
{
    const sf_scene *s = f->w->s;
    int nx = f->anx, nd = f->any_dyn;
    double wt = f->w->omega * t;
    float inv2pi = (float)(1.0 / (2.0 * SF_PI));
    float wtf = (float)wt;
    float cv = (float)cos(f->nu * t), sv = (float)sin(f->nu * t);
    float decay = (float)exp(-dt / s->foam_tau), omega = (float)f->w->omega;
    float rate = (float)(f->foam_rate / f->w->omega), wdt = (float)(f->w->omega * dt);
    float xmax = (float)(nx - 1) - 1e-3f, ymax = (float)(nd - 1) - 1e-3f;
    float amp[SF_MAX_RIPS];
    for (int r = 0; r < s->nrips; r++)
        amp[r] = (float)f->amp[r];
    float sc = (float)(dt / f->da);
    const float *F = f->F;
    /* the cells not updated keep their values: copy them to the next field */
    if (!f->spinning)
        memcpy(f->Fn, f->F, sizeof(float) * (size_t)nx * nd);
    for (int j = 0; j < nd; j++) {
        float uls = f->ulsA[j];
        int i0 = f->spinning ? 0 : f->ai0[j], i1 = f->spinning ? nx : f->ai1[j];
        for (int i = i0; i < i1; i++) {
            size_t k = (size_t)j * nx + i;
            const sf_statA *c = &f->sa[k];
            /* the crest now passing: its height class, whitewater and height */
            float rho = c->ra * cv + c->rb * sv;
            float phf = wtf - c->phi + rho;
            long n = (long)floorf(phf * inv2pi);
            long ni = n + SF_MTAB_OFF;
            if (ni < 0)
                ni = 0;
            if (ni >= SF_MTAB_N)
                ni = SF_MTAB_N - 1;
            float m = f->mtab[ni];
            float kf = (m - 0.6f) * 5.0f;
            int k0 = (int)kf;
            if (k0 > SF_NCLASS - 2)
                k0 = SF_NCLASS - 2;
            if (k0 < 0)
                k0 = 0;
            float fr = kf - k0;
            float ww = f->Wk[k0][k] + fr * (f->Wk[k0 + 1][k] - f->Wk[k0][k]);
            float hh = f->Hk[k0][k] + fr * (f->Hk[k0 + 1][k] - f->Hk[k0][k]);
            set_wave(&f->a[k], c, rho, 0.0f, hh, ww);
            /* foam: semi-Lagrangian backtrace (the departure point clamped
             * into the grid: what flows in is the edge's foam), decay, source */
            float u, v;
            stokes_drift(&f->a[k], c, omega, &u, &v);
            u += uls;
            for (int r = 0; r < s->nrips; r++) {
                u += amp[r] * f->Ua[r][2 * k];
                v += amp[r] * f->Ua[r][2 * k + 1];
            }
            float xd = sf_clampf((float)i - u * sc, 0.0f, xmax),
                  yd = sf_clampf((float)j - v * sc, 0.0f, ymax);
            int ix = (int)xd, iy = (int)yd;
            float ax = xd - (float)ix, ay = yd - (float)iy;
            const float *p = F + (size_t)iy * nx + ix;
            float top = p[0] + ax * (p[1] - p[0]);
            float bot = p[nx] + ax * (p[nx + 1] - p[nx]);
            float val = (top + ay * (bot - top)) * decay;
            if (ww > 0.0f) {
                /* the roller's passage over the step: the exact integral of
                 * r over the phase interval for long steps (spin-up), the
                 * midpoint rule for a frame's 0.02-0.03 rad */
                float pass = wdt > 0.1f ? (float)(rcum(f, phf) - rcum(f, phf - wdt))
                                        : sf_roller(f, phf - 0.5f * wdt) * wdt;
                float x = rate * ww * f->smod[k] * pass;
                float gain =
                    x < 0.1f ? x * (1.0f - x * (0.5f - x * (1.0f / 6.0f))) : 1.0f - expf(-x);
                val += (1.0f - val) * gain;
            }
            f->Fn[k] = val;
        }
    }
    float *tmp = f->F;
    f->F = f->Fn;
    f->Fn = tmp;
}

static void step_B(sf_fields *f, double t, double dt)
{
    const sf_scene *s = f->w->s;
    int nx = f->bnx, ny = f->bny;
    float decay = (float)exp(-dt / s->sed_tau), omega = (float)f->w->omega;
    float amp[SF_MAX_RIPS];
    for (int r = 0; r < s->nrips; r++)
        amp[r] = (float)f->amp[r];
    float sc = (float)(dt / f->db), fdt = (float)dt;
    int reset[2];
    for (int p = 0; p < 2; p++) {
        long cyc = (long)floor(t / f->tex_period + 0.5 * p);
        reset[p] = cyc != f->cycle[p];
        if (reset[p]) {
            f->cycle[p] = cyc;
            sf_rng g = sf_rng_for(s->seed, sf_hash_str(s->name),
                                  0x100000000ull + (uint64_t)(cyc * 2 + p + (1l << 40)));
            f->off[p][0] = sf_range(&g, 0.0, 1000.0);
            f->off[p][1] = sf_range(&g, 0.0, 1000.0);
        }
    }
    for (int j = 0; j < ny; j++) {
        float uls = f->ulsB[j];
        for (int i = 0; i < nx; i++) {
            size_t k = (size_t)j * nx + i;
            float u = 0.0f, v = 0.0f;
            if (f->bA[k] >= 0)
                stokes_drift(&f->a[f->bA[k]], &f->sa[f->bA[k]], omega, &u, &v);
            u += uls;
            for (int r = 0; r < s->nrips; r++) {
                u += amp[r] * f->Ub[r][2 * k];
                v += amp[r] * f->Ub[r][2 * k + 1];
            }
            float xd = (float)i - u * sc, yd = (float)j - v * sc;
            xd = sf_clampf(xd, 0.0f, (float)(nx - 1) - 1e-3f);
            yd = sf_clampf(yd, 0.0f, (float)(ny - 1) - 1e-3f);
            int ix = (int)xd, iy = (int)yd;
            float ax = xd - ix, ay = yd - iy;
            const sf_cellB *p00 = &f->b[(size_t)iy * nx + ix], *p10 = p00 + 1, *p01 = p00 + nx,
                           *p11 = p01 + 1;
            float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay,
                  w11 = ax * ay;
            sf_cellB *o = &f->bn[k];
            o->c = (w00 * p00->c + w10 * p10->c + w01 * p01->c + w11 * p11->c) * decay +
                   f->src[k] * fdt;
            o->d0x = w00 * p00->d0x + w10 * p10->d0x + w01 * p01->d0x + w11 * p11->d0x - u * fdt;
            o->d0y = w00 * p00->d0y + w10 * p10->d0y + w01 * p01->d0y + w11 * p11->d0y - v * fdt;
            o->d1x = w00 * p00->d1x + w10 * p10->d1x + w01 * p01->d1x + w11 * p11->d1x - u * fdt;
            o->d1y = w00 * p00->d1y + w10 * p10->d1y + w01 * p01->d1y + w11 * p11->d1y - v * fdt;
            if (reset[0])
                o->d0x = o->d0y = 0.0f;
            if (reset[1])
                o->d1x = o->d1y = 0.0f;
        }
    }
    sf_cellB *tmp = f->b;
    f->b = f->bn;
    f->bn = tmp;
}

void sf_fields_step(sf_fields *f, double t)
{
    double dt = t - f->t;
    for (int r = 0; r < f->w->s->nrips; r++)
        f->amp[r] = sf_rip_amp(f->w, r, t);
    step_A(f, t, dt);
    step_B(f, t, dt);
    f->t = t;
}

void sf_fields_spinup(sf_fields *f, double t0, double dt)
{
    f->t = t0;
    f->spinning = 1;
    int n = (int)ceil(-t0 / dt - 1e-9);
    for (int k = 1; k <= n; k++) {
        double t = k == n ? 0.0 : t0 + k * dt;
        sf_fields_step(f, t);
    }
    f->spinning = 0;
}
