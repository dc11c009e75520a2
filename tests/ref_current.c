/* ref_current.c - double-precision reference of rw_current (see ref_current.h). */
#include "ref_current.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int ref_current_init(ref_current *r, int w, int h, int cell, int window, int corr_max,
                     double clip_q10)
{
    memset(r, 0, sizeof *r);
    r->w = w;
    r->h = h;
    r->cell = cell;
    r->cw = (w + 2 * cell - 2) / cell;
    r->ch = (h + 2 * cell - 2) / cell;
    int k = 0;
    while (window > 0 && (1L << (k + 1)) <= window && k < 24)
        k++;
    r->ds = window > 0 ? (k < 1 ? 1 : k) : 0;
    int cm = corr_max < 1 ? 1 : corr_max, d = (cm + 15) / 16; /* log, then every d */
    for (int L = 1; L < d && r->nlag < REF_CUR_MAX_LAGS; L *= 2)
        r->lag[r->nlag++] = L;
    for (int L = d; L <= cm && r->nlag < REF_CUR_MAX_LAGS; L += d)
        r->lag[r->nlag++] = L;
    r->ring_len = r->lag[r->nlag - 1] + 1;
    r->clip = clip_q10;
    size_t nc = (size_t)r->cw * r->ch;
    r->n = calloc(nc, sizeof(double));
    r->n2 = calloc(nc, sizeof(double));
    r->sw = calloc(nc, sizeof(double));
    r->sx = calloc(nc, sizeof(double));
    r->sy = calloc(nc, sizeof(double));
    r->sww = calloc(nc, sizeof(double));
    r->sl = calloc(nc * r->nlag, sizeof(double));
    r->nl = calloc(nc * r->nlag, sizeof(double));
    r->ring = malloc(nc * r->ring_len * sizeof(double));
    if (!r->n || !r->n2 || !r->sw || !r->sx || !r->sy || !r->sww || !r->sl || !r->nl || !r->ring)
        return -1;
    for (size_t i = 0; i < nc * r->ring_len; i++)
        r->ring[i] = NAN;
    return 0;
}

void ref_current_free(ref_current *r)
{
    free(r->n);
    free(r->n2);
    free(r->sw);
    free(r->sx);
    free(r->sy);
    free(r->sww);
    free(r->sl);
    free(r->nl);
    free(r->ring);
    memset(r, 0, sizeof *r);
}

static double clampd(double v, double c)
{
    return v > c ? c : (v < -c ? -c : v);
}

void ref_current_add(ref_current *r, const int16_t *u, const int16_t *v, const int16_t *ox,
                     const int16_t *oy, const uint8_t *valid)
{
    size_t nc = (size_t)r->cw * r->ch;
    double *aw = calloc(nc, sizeof(double)), *ax = calloc(nc, sizeof(double)),
           *ay = calloc(nc, sizeof(double)), *an = calloc(nc, sizeof(double));
    for (int y = 0; y < r->h; y++)
        for (int x = 0; x < r->w; x++) {
            size_t i = (size_t)y * r->w + x;
            if (!valid[i])
                continue;
            size_t k = (size_t)(y / r->cell) * r->cw + x / r->cell;
            aw[k] += ((double)u[i] * ox[i] + (double)v[i] * oy[i]) / 16384.0;
            ax[k] += u[i];
            ay[k] += v[i];
            an[k] += 1;
        }
    int pos = (r->pos + 1) % r->ring_len;
    double f = r->ds ? 1 - pow(2, -r->ds) : 1,
           f2 = r->ds ? 1 - pow(2, -(r->ds > 1 ? r->ds - 1 : 1)) : 1;
    /* lagged products on every 4th frame, decaying by 2^-(ds - 2) then */
    int lagged = r->frames % 4 == 0;
    double fl = r->ds ? 1 - pow(2, -(r->ds > 2 ? r->ds - 2 : 1)) : 1;
    for (int cy = 0; cy < r->ch; cy++)
        for (int cx = 0; cx < r->cw; cx++) {
            size_t k = (size_t)cy * r->cw + cx;
            int x1 = (cx + 1) * r->cell, y1 = (cy + 1) * r->cell;
            int cols = (x1 > r->w ? r->w : x1) - cx * r->cell;
            int rows = (y1 > r->h ? r->h : y1) - cy * r->cell;
            int inside = cols > 0 && rows > 0 ? cols * rows : 0;
            r->n[k] *= f;
            r->n2[k] *= f2;
            r->sw[k] *= f;
            r->sx[k] *= f;
            r->sy[k] *= f;
            r->sww[k] *= f;
            for (int l = 0; lagged && l < r->nlag; l++) {
                r->sl[k * r->nlag + l] *= fl;
                r->nl[k * r->nlag + l] *= fl;
            }
            double *cur = &r->ring[(size_t)pos * nc + k];
            if (inside == 0 || 2 * an[k] < inside) {
                *cur = NAN;
                continue;
            }
            double w = clampd(aw[k] / an[k], r->clip);
            r->n[k] += 1;
            r->n2[k] += 1;
            r->sw[k] += w;
            r->sx[k] += clampd(ax[k] / an[k], r->clip);
            r->sy[k] += clampd(ay[k] / an[k], r->clip);
            r->sww[k] += w * w;
            *cur = w;
            for (int l = 0; lagged && l < r->nlag; l++) {
                int pl = (pos - r->lag[l] + r->ring_len) % r->ring_len;
                double prev = r->ring[(size_t)pl * nc + k];
                if (isnan(prev))
                    continue;
                r->sl[k * r->nlag + l] += w * prev;
                r->nl[k * r->nlag + l] += 1;
            }
        }
    r->pos = pos;
    r->frames++;
    free(aw);
    free(ax);
    free(ay);
    free(an);
}

void ref_current_stats(const ref_current *r, int k, double m_min, double rel, double min_weight,
                       double out[10])
{
    memset(out, 0, 10 * sizeof *out);
    double n = r->n[k], n2 = r->n2[k];
    if (n <= 0 || n < min_weight || n2 <= 0)
        return;
    double m = r->sw[k] / n, var = r->sww[k] / n - m * m;
    if (var < 1.0 / 12)
        var = 1.0 / 12;
    /* Parzen-kernel time scale: integral over 0..K of k(L/K) r(L), k(x) =
     * 1 - 6x^2 + 6x^3 up to 1/2, 2 (1 - x)^3 beyond, K = min(longest lag,
     * samples / 4), r through (0, 1) and
     * the measured lags, exponential between two positive decaying ones,
     * linear otherwise; here by 256 steps per segment. */
    double nw = n * n / n2, K = r->lag[r->nlag - 1], tau = 0, La = 0, ra = 1;
    if (K > 0.25 * nw)
        K = 0.25 * nw;
    for (int l = 0; l < r->nlag && La < K; l++) {
        double nl = r->nl[k * r->nlag + l];
        if (nl <= 0)
            break;
        double rb = (r->sl[k * r->nlag + l] / nl - m * m) / var, Lb = r->lag[l];
        rb = fmax(-1, fmin(1, rb));
        double top = fmin(Lb, K);
        for (int q = 0; q < 256; q++) {
            double L0 = La + (top - La) * q / 256, L1 = La + (top - La) * (q + 1) / 256;
            double f[2];
            for (int e = 0; e < 2; e++) {
                double L = e ? L1 : L0, t = (L - La) / (Lb - La);
                double rv =
                    (ra > 0 && rb > 0 && rb < ra) ? ra * pow(rb / ra, t) : ra + (rb - ra) * t;
                double x = L / K,
                       kx = x <= 0.5 ? 1 - 6 * x * x * (1 - x) : 2 * (1 - x) * (1 - x) * (1 - x);
                f[e] = kx * rv;
            }
            tau += 0.5 * (f[0] + f[1]) * (L1 - L0);
        }
        La = Lb;
        ra = rb;
    }
    if (tau < 0.5)
        tau = 0.5;
    double neff = nw / (2 * tau);
    if (neff > nw)
        neff = nw;
    if (neff < 1)
        neff = 1;
    double mw = m / 1024, sd = sqrt(var) / 1024, se = sd / sqrt(neff), sys = rel * mw;
    double sigma = sqrt(se * se + sys * sys);
    out[0] = n;
    out[1] = neff;
    out[2] = mw;
    out[3] = r->sx[k] / n / 1024;
    out[4] = r->sy[k] / n / 1024;
    out[5] = sd;
    out[6] = tau;
    out[7] = se;
    out[8] = sigma;
    out[9] = (mw - m_min) / sqrt(se * se + rel * m_min * rel * m_min);
}
