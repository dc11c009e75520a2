/* world.c - bathymetry, wave transformation and currents (world.h). */
#include "world.h"

#include <math.h>

#include "common.h"

#define FWHM_TO_SIGMA (1.0 / 2.3548200450309493)

void sf_world_init(sf_world *w, const sf_scene *s)
{
    w->s = s;
    w->omega = 2.0 * SF_PI / s->wave_T;
    for (int i = 0; i <= SF_KTAB_N; i++)
        w->ktab[i] = sf_wavenumber(w->omega, i * SF_KTAB_DH);
    w->h_off = sf_depth0(w, s->y_off);
    w->k_off = sf_wavenumber(w->omega, w->h_off);
    w->kx = w->k_off * sin(s->wave_dir_deg * SF_DEG);
    w->cos_off = cos(s->wave_dir_deg * SF_DEG);
    w->cg_off = sf_group_ratio(w->k_off * w->h_off) * w->omega / w->k_off;
    for (int r = 0; r < s->nrips; r++) {
        w->sigma_c[r] = s->rip[r].gap * FWHM_TO_SIGMA;
        /* the neck's offshore speed is V (g(xi) - g(xi/m)/m)/(1 - 1/m); its
         * FWHM is found numerically for the Gaussian sigma that gives the
         * requested width (the return flow narrows it a little) */
        double lo = 0.2 * s->rip[r].width, hi = s->rip[r].width;
        for (int it = 0; it < 60; it++) {
            double sg = 0.5 * (lo + hi), m = SF_RETURN_RATIO;
            double half = 0.5 * (1.0 - 1.0 / m), a = 0.0, b = 10.0 * sg;
            for (int j = 0; j < 60; j++) { /* where the profile falls to half */
                double xx = 0.5 * (a + b), xi = xx / sg;
                double q = exp(-0.5 * xi * xi) - exp(-0.5 * xi * xi / (m * m)) / m;
                if (q > half)
                    a = xx;
                else
                    b = xx;
            }
            if (2.0 * a > s->rip[r].width)
                hi = sg;
            else
                lo = sg;
        }
        w->sigma0[r] = 0.5 * (lo + hi);
    }
    w->y_peak = s->bar_y + 0.6 * s->bar_sigma; /* just past the crest: the feeders span the bar */
    w->surf_w = s->bar_y + s->bar_sigma;
    w->head_len = 1.2 * w->surf_w;
    w->spread_len = w->surf_w;
}

double sf_depth0(const sf_world *w, double y)
{
    const sf_scene *s = w->s;
    double d = (y - s->bar_y) / s->bar_sigma;
    return s->slope * y - s->bar_h * exp(-0.5 * d * d);
}

/* how much of the bar is removed at (x, y): 1 - prod over rips (1 - g_r) */
static double channel(const sf_world *w, double x, double y)
{
    const sf_scene *s = w->s;
    double keep = 1.0;
    for (int r = 0; r < s->nrips; r++) {
        double xa = s->rip[r].x0 + y * tan(s->rip[r].skew_deg * SF_DEG);
        double d = (x - xa) / w->sigma_c[r];
        keep *= 1.0 - exp(-0.5 * d * d);
    }
    return 1.0 - keep;
}

double sf_depth(const sf_world *w, double x, double y)
{
    const sf_scene *s = w->s;
    double d = (y - s->bar_y) / s->bar_sigma;
    double c = s->nrips ? channel(w, x, y) : 0.0;
    double h = s->slope * y - s->bar_h * exp(-0.5 * d * d) * (1.0 - c);
    if (c > 0.0 && y > 0.0) {
        /* the channel is scoured below the plane: deepest at the bar,
         * fading shoreward to nothing at the shoreline and offshore */
        double e = (y - s->bar_y) / (0.7 * s->bar_y);
        h += s->chan_depth * c * exp(-e * e) * sf_smooth(0.0, 0.4 * s->bar_y, y);
    }
    return h;
}

double sf_wavenumber(double omega, double h)
{
    if (h < 1e-3)
        h = 1e-3;
    /* omega^2 = g k tanh(k h): start from Eckart's approximation, then Newton */
    double k0 = omega * omega / SF_G;
    double k = k0 / sqrt(tanh(k0 * h));
    for (int i = 0; i < 6; i++) {
        double t = tanh(k * h);
        double f = SF_G * k * t - omega * omega;
        double df = SF_G * (t + k * h * (1.0 - t * t));
        k -= f / df;
    }
    return k;
}

double sf_world_k(const sf_world *w, double h)
{
    if (h < 1e-3)
        h = 1e-3;
    double u = h / SF_KTAB_DH;
    if (u >= SF_KTAB_N)
        return sf_wavenumber(w->omega, h);
    int i = (int)u;
    if (i < 1) /* below 5 mm the wavenumber changes fast: solve */
        return sf_wavenumber(w->omega, h);
    double a = u - i;
    return w->ktab[i] + a * (w->ktab[i + 1] - w->ktab[i]);
}

double sf_group_ratio(double kh)
{
    if (kh > 20.0)
        return 0.5;
    if (kh < 1e-6)
        return 1.0;
    return 0.5 * (1.0 + 2.0 * kh / sinh(2.0 * kh));
}

double sf_snell_sin(const sf_world *w, double k)
{
    double s = w->kx / k;
    return sf_clamp(s, -0.95, 0.95);
}

double sf_crest_mult(const sf_world *w, long n)
{
    const sf_scene *s = w->s;
    sf_rng g = sf_rng_for(s->seed, sf_hash_str(s->name), 1000003u + (uint64_t)(n + (1l << 40)));
    double e = 2.0 * sf_unif(&g) - 1.0;
    sf_rng gp = sf_rng_for(s->seed, sf_hash_str(s->name), 17);
    double ph = 2.0 * SF_PI * sf_unif(&gp);
    double m =
        1.0 + s->group_amp * sin(2.0 * SF_PI * (double)n / s->group_waves + ph) + s->wave_rand * e;
    return sf_clamp(m, 0.6, 1.4);
}

/* One step of the wave-height model to the point yy (step metres shoreward):
 * flux conserved (shoaling, refraction), then Dally's decay while broken.
 * Stores the class heights and whitewater in H[.][j], W[.][j] when j >= 0. */
static void wave_step(const sf_world *w, double x, double yy, double step, double F[SF_NCLASS],
                      int broken[SF_NCLASS], float *H[SF_NCLASS], float *W[SF_NCLASS], int j)
{
    const sf_scene *s = w->s;
    double gb = s->gamma_b, gs = s->gamma_s, K = s->dally_k;
    double h = sf_depth(w, x, yy);
    int land = yy <= 0.0 || h <= 0.0;
    if (h < 0.02)
        h = 0.02;
    double k = sf_world_k(w, h);
    double cg = sf_group_ratio(k * h) * w->omega / k;
    double sn = sf_snell_sin(w, k), cs = sqrt(1.0 - sn * sn);
    double kfac = SF_G / 8.0 * cg * cs; /* F = kfac H^2 */
    for (int c = 0; c < SF_NCLASS; c++) {
        double Hc = sqrt(F[c] / kfac);
        if (!broken[c] && Hc > gb * h)
            broken[c] = 1;
        if (broken[c]) {
            /* Dally: dF/ds = -(K/h)(F - F_stable) over the step, solved exactly */
            double Fs = kfac * (gs * h) * (gs * h);
            if (F[c] > Fs)
                F[c] = Fs + (F[c] - Fs) * exp(-K * step / h);
            Hc = sqrt(F[c] / kfac);
            if (Hc > gb * h) { /* saturated: the excess is lost at once */
                Hc = gb * h;
                F[c] = kfac * Hc * Hc;
            }
            if (Hc <= gs * h * 1.001)
                broken[c] = 0; /* the wave reforms */
        }
        if (j >= 0) {
            double r = Hc / h, ww = 0.0;
            if (broken[c])
                ww = sf_clamp((r * r - gs * gs) / (gb * gb - gs * gs), 0.0, 1.0);
            H[c][j] = land ? 0.0f : (float)Hc;
            W[c][j] = land ? 0.0f : (float)ww;
        }
    }
}

void sf_wave_column(const sf_world *w, double x, double y0, double dy, int ny, float *H[SF_NCLASS],
                    float *W[SF_NCLASS])
{
    const sf_scene *s = w->s;
    double F[SF_NCLASS];
    int broken[SF_NCLASS];
    for (int k = 0; k < SF_NCLASS; k++) {
        double Hk = s->wave_H * (0.6 + 0.2 * k);
        F[k] = SF_G / 8.0 * Hk * Hk * w->cg_off * w->cos_off; /* energy flux / water density */
        broken[k] = 0;
    }
    /* from y_off (unbroken there) shoreward to the top of the column, not
     * stored; a column that starts further out than y_off is shoaled back
     * from y_off without loss (beyond y_off only the depth changes) */
    double ytop = y0 + dy * (ny - 1), p = s->y_off;
    while (p > ytop + 1e-9) {
        double nx = p - dy > ytop ? p - dy : ytop;
        wave_step(w, x, nx, p - nx, F, broken, H, W, -1);
        p = nx;
    }
    for (int j = ny - 1; j >= 0; j--) {
        double yy = y0 + dy * j;
        wave_step(w, x, yy, p > yy ? p - yy : 0.0, F, broken, H, W, j);
        if (p > yy)
            p = yy;
    }
}

/* P(y): rises as sin^2 from the shoreline to the peak, then a Gaussian decay (the head) */
static void profile(const sf_world *w, double y, double *P, double *dP)
{
    double yp = w->y_peak;
    if (y <= 0.0) {
        *P = 0.0;
        *dP = 0.0;
    } else if (y <= yp) {
        double a = 0.5 * SF_PI * y / yp;
        *P = sin(a) * sin(a);
        *dP = 2.0 * sin(a) * cos(a) * 0.5 * SF_PI / yp;
    } else {
        double d = (y - yp) / w->head_len;
        *P = exp(-d * d);
        *dP = -2.0 * d / w->head_len * *P;
    }
}

void sf_rip_current(const sf_world *w, int r, double x, double y, double *u, double *v)
{
    const sf_rip *rp = &w->s->rip[r];
    double m = SF_RETURN_RATIO;
    double P, dP;
    profile(w, y, &P, &dP);
    if (P == 0.0 && dP == 0.0) {
        *u = *v = 0.0;
        return;
    }
    double s0 = w->sigma0[r];
    double ext = y > w->y_peak ? (y - w->y_peak) / w->spread_len : 0.0;
    double sg = s0 * (1.0 + ext), dsg = y > w->y_peak ? s0 / w->spread_len : 0.0;
    double ts = tan(rp->skew_deg * SF_DEG);
    double xi = (x - rp->x0 - y * ts) / sg;
    /* cross-shore flux shape q(xi) = g(xi) - g(xi/m)/m, its integral e(xi) */
    double q = exp(-0.5 * xi * xi) - exp(-0.5 * xi * xi / (m * m)) / m;
    double e = sqrt(0.5 * SF_PI) * (erf(xi / sqrt(2.0)) - erf(xi / (m * sqrt(2.0))));
    double V = rp->vmax / (1.0 - 1.0 / m);
    /* psi = V s0 P(y) e(xi);  v = d psi/dx,  u = -d psi/dy */
    double dxi_dy = -(ts + xi * dsg) / sg;
    *v = V * P * (s0 / sg) * q;
    *u = -V * s0 * (dP * e + P * q * dxi_dy);
}

double sf_longshore(const sf_world *w, double y)
{
    const sf_scene *s = w->s;
    if (y <= 0.0 || s->ls_v == 0.0)
        return 0.0;
    double a = y / s->ls_ypeak;
    return s->ls_v * a * exp(1.0 - a);
}

double sf_rip_amp(const sf_world *w, int r, double t)
{
    const sf_rip *rp = &w->s->rip[r];
    double a = 1.0;
    if (rp->t_on > 0.0)
        a = t < rp->t_on ? 0.0 : sf_smooth(0.0, 1.0, (t - rp->t_on) / rp->ramp_s);
    return a * (1.0 + rp->puls_amp * sin(2.0 * SF_PI * t / rp->puls_period + rp->puls_phase));
}
