/* ref_flow.c - double-precision reference of rw_flow (see ref_flow.h). */
#include "ref_flow.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ref_hs.h"

#define K_MAX 6.0
#define STATE_MAX (16033.0 / 1024)
#define FLOW_MAX (32767.0 / 1024)

static int cl(int x, int lo, int hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static double cld(double x, double m)
{
    return x < -m ? -m : (x > m ? m : x);
}

static void cubic_w(double f, double *w)
{
    double f2 = f * f, f3 = f2 * f;
    w[0] = (-f3 + 2 * f2 - f) / 2;
    w[1] = (3 * f3 - 5 * f2 + 2) / 2;
    w[2] = (-3 * f3 + 4 * f2 + f) / 2;
    w[3] = (f3 - f2) / 2;
}

static void warp(const double *s0, const double *s1, const double *u, const double *v, int w, int h,
                 double *s1w)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            double sx = x + u[i], sy = y + v[i];
            if (sx < 0 || sy < 0 || sx > w - 1 || sy > h - 1) {
                s1w[i] = s0[i];
                continue;
            }
            int xi = (int)floor(sx), yi = (int)floor(sy);
            double wx[4], wy[4];
            cubic_w(sx - xi, wx);
            cubic_w(sy - yi, wy);
            double acc = 0;
            for (int j = 0; j < 4; j++) {
                const double *r = s1 + (size_t)cl(yi - 1 + j, 0, h - 1) * w;
                double row = 0;
                for (int k = 0; k < 4; k++)
                    row += wx[k] * r[cl(xi - 1 + k, 0, w - 1)];
                acc += wy[j] * row;
            }
            s1w[i] = acc < 0 ? 0 : (acc > 65535.0 / 256 ? 65535.0 / 256 : acc);
        }
}

static int cmpd(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void median3(double *f, int w, int h)
{
    double *o = malloc(sizeof *o * w * h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double p[9];
            int n = 0;
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++)
                    p[n++] = f[cl(y + dy, 0, h - 1) * w + cl(x + dx, 0, w - 1)];
            qsort(p, 9, sizeof *p, cmpd);
            o[y * w + x] = p[4];
        }
    memcpy(f, o, sizeof *o * w * h);
    free(o);
}

static void upsample(const double *u, int w, int h, double *fu, int fw, int fh)
{
    for (int y = 0; y < fh; y++)
        for (int x = 0; x < fw; x++) {
            int ya = cl(y / 2, 0, h - 1), yb = cl((y + 1) / 2, 0, h - 1);
            int xa = cl(x / 2, 0, w - 1), xb = cl((x + 1) / 2, 0, w - 1);
            double a = u[ya * w + xa], b = u[ya * w + xb], c = u[yb * w + xa], d = u[yb * w + xb];
            double r;
            if (!(y & 1) && !(x & 1))
                r = 2 * a;
            else if (!(y & 1))
                r = a + b;
            else if (!(x & 1))
                r = a + c;
            else
                r = (a + b + c + d) / 2;
            fu[y * fw + x] = cld(r, FLOW_MAX);
        }
}

/* Window means of the tensor (exact derivatives as rw_hs.h defines them). */
static void tensor(const double *a, const double *b, int w, int h, int r, double **j)
{
    size_t n = (size_t)w * h;
    double *p[5];
    for (int k = 0; k < 5; k++)
        p[k] = malloc(sizeof(double) * n);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int xl = cl(x - 1, 0, w - 1), xr = cl(x + 1, 0, w - 1);
            int yu = cl(y - 1, 0, h - 1), yd = cl(y + 1, 0, h - 1);
            size_t i = (size_t)y * w + x;
            double ix = (a[y * w + xr] - a[y * w + xl] + b[y * w + xr] - b[y * w + xl]) / 4;
            double iy = (a[yd * w + x] - a[yu * w + x] + b[yd * w + x] - b[yu * w + x]) / 4;
            double it = b[i] - a[i];
            p[0][i] = ix * ix;
            p[1][i] = ix * iy;
            p[2][i] = iy * iy;
            p[3][i] = ix * it;
            p[4][i] = iy * it;
        }
    double nw = (2.0 * r + 1) * (2 * r + 1);
    for (int k = 0; k < 5; k++)
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                double s = 0;
                for (int dy = -r; dy <= r; dy++)
                    for (int dx = -r; dx <= r; dx++)
                        s += p[k][cl(y + dy, 0, h - 1) * w + cl(x + dx, 0, w - 1)];
                j[k][(size_t)y * w + x] = s / nw;
            }
    for (int k = 0; k < 5; k++)
        free(p[k]);
}

/* LK increment: -J^-1 b where lambda_min(J) >= tau, else 0. */
static void lk(double **j, size_t n, double tau, double *du, double *dv)
{
    for (size_t i = 0; i < n; i++) {
        double a = j[0][i], b = j[1][i], c = j[2][i], bx = j[3][i], by = j[4][i];
        double lmin = (a + c) / 2 - sqrt((a - c) * (a - c) / 4 + b * b);
        if (lmin < tau) {
            du[i] = dv[i] = 0;
            continue;
        }
        double det = a * c - b * b;
        du[i] = cld((-c * bx + b * by) / det, STATE_MAX);
        dv[i] = cld((b * bx - a * by) / det, STATE_MAX);
    }
}

/* HOR-LK level: coefficients from the tensor, then the HOR iterations. */
static void tensor_level(double **j, const double *lu, const double *lv, int w, int h,
                         const rw_flow_params *p, double *du, double *dv)
{
    size_t n = (size_t)w * h;
    double *m11 = malloc(n * 8), *m12 = malloc(n * 8), *m22 = malloc(n * 8);
    double *ku = malloc(n * 8), *kv = malloc(n * 8);
    double c = p->alpha * p->alpha + 1.25 * p->beta * p->beta;
    for (size_t i = 0; i < n; i++) {
        double a = j[0][i], b = j[1][i], d = j[2][i], bx = j[3][i], by = j[4][i];
        double det = (a + c) * (d + c) - b * b;
        m11[i] = (a * (d + c) - b * b) / det;
        m22[i] = (d * (a + c) - b * b) / det;
        m12[i] = c * b / det;
        double a11 = c * (d + c) / det, a22 = c * (a + c) / det, a12 = -c * b / det;
        double klu = a11 * lu[i] + a12 * lv[i], klv = a12 * lu[i] + a22 * lv[i];
        double bu = ((d + c) * bx - b * by) / det, bv = ((a + c) * by - b * bx) / det;
        ku[i] = cld(klu - cld(bu, K_MAX), K_MAX);
        kv[i] = cld(klv - cld(bv, K_MAX), K_MAX);
    }
    ref_iterate(m11, m12, m22, ku, kv, w, h, p->alpha, p->beta, p->iterations, du, dv);
    free(m11);
    free(m12);
    free(m22);
    free(ku);
    free(kv);
}

void ref_flow_pair(const uint8_t *f0, const uint8_t *f1, int w, int h, const rw_flow_params *p,
                   double *u, double *v)
{
    int lw[RW_FLOW_MAX_LEVELS], lh[RW_FLOW_MAX_LEVELS], nlev = 0;
    double *S[2][RW_FLOW_MAX_LEVELS];
    for (int k = 0; k < 2; k++) {
        const uint8_t *src = k ? f1 : f0;
        uint8_t *g = malloc((size_t)w * h), *g2 = malloc((size_t)w * h);
        memcpy(g, src, (size_t)w * h);
        int cw = w, ch = h, l = 0;
        for (;;) {
            lw[l] = cw;
            lh[l] = ch;
            S[k][l] = malloc(sizeof(double) * cw * ch);
            ref_smooth(g, S[k][l], cw, ch, p->presmooth);
            l++;
            if (l >= p->levels || cw < 4 || ch < 4)
                break;
            double *blur = malloc(sizeof(double) * cw * ch);
            ref_smooth(g, blur, cw, ch, 1);
            int dw = (cw + 1) / 2, dh = (ch + 1) / 2;
            for (int y = 0; y < dh; y++)
                for (int x = 0; x < dw; x++)
                    g2[y * dw + x] = (uint8_t)floor((256 * blur[2 * y * cw + 2 * x] + 128) / 256);
            free(blur);
            memcpy(g, g2, (size_t)dw * dh);
            cw = dw;
            ch = dh;
        }
        nlev = l;
        free(g);
        free(g2);
    }
    size_t n = (size_t)w * h;
    double *u0 = calloc(n, 8), *v0 = calloc(n, 8), *u1 = malloc(n * 8), *v1 = malloc(n * 8);
    double *s1w = malloc(n * 8), *lu = malloc(n * 8), *lv = malloc(n * 8);
    double *du = malloc(n * 8), *dv = malloc(n * 8);
    double *j[5];
    for (int k = 0; k < 5; k++)
        j[k] = malloc(n * 8);
    double beta = (p->method == RW_FM_HOR_HS || p->method == RW_FM_HOR_LK) ? p->beta : 0;
    for (int l = nlev - 1; l >= 0; l--) {
        int cw = lw[l], ch = lh[l];
        size_t cn = (size_t)cw * ch;
        if (l < nlev - 1) {
            upsample(u0, lw[l + 1], lh[l + 1], u1, cw, ch);
            upsample(v0, lw[l + 1], lh[l + 1], v1, cw, ch);
            memcpy(u0, u1, cn * 8);
            memcpy(v0, v1, cn * 8);
        }
        for (int k = 0; k < p->warps; k++) {
            warp(S[0][l], S[1][l], u0, v0, cw, ch, s1w);
            memset(du, 0, cn * 8);
            memset(dv, 0, cn * 8);
            if (p->method == RW_FM_LK) {
                tensor(S[0][l], s1w, cw, ch, p->lk_radius, j);
                lk(j, cn, p->lk_min_eig, du, dv);
            } else {
                ref_pull(u0, cw, ch, p->alpha, beta, lu);
                ref_pull(v0, cw, ch, p->alpha, beta, lv);
                if (p->method == RW_FM_HOR_LK) {
                    tensor(S[0][l], s1w, cw, ch, p->lk_radius, j);
                    tensor_level(j, lu, lv, cw, ch, p, du, dv);
                } else if (p->gradient > 0 || p->omega > 0) {
                    double *kw = NULL, *fw = NULL;
                    if (p->robust > 0) {
                        kw = malloc(4 * cn * sizeof *kw);
                        fw = malloc(cn * sizeof *fw);
                        ref_robust_weights(u0, v0, cw, ch, p->robust, kw, fw);
                        ref_pull_weighted(u0, cw, ch, kw, lu);
                        ref_pull_weighted(v0, cw, ch, kw, lv);
                    }
                    if (p->gradient > 0)
                        ref_hs_level_gc(S[0][l], s1w, lu, lv, cw, ch, p->alpha, p->omega, kw, fw,
                                        p->brightness, p->gradient, p->gradient_zeta, p->iterations,
                                        du, dv);
                    else
                        ref_hs_level_sor_w(S[0][l], s1w, lu, lv, cw, ch, p->alpha, p->omega, kw, fw,
                                           p->iterations, du, dv);
                    free(kw);
                    free(fw);
                } else {
                    ref_hs_level(S[0][l], s1w, lu, lv, cw, ch, p->alpha, beta, p->iterations, du,
                                 dv);
                }
            }
            for (size_t i = 0; i < cn; i++) {
                u0[i] = cld(u0[i] + du[i], FLOW_MAX);
                v0[i] = cld(v0[i] + dv[i], FLOW_MAX);
            }
            if (p->median) {
                median3(u0, cw, ch);
                median3(v0, cw, ch);
            }
        }
    }
    memcpy(u, u0, n * 8);
    memcpy(v, v0, n * 8);
    for (int k = 0; k < 2; k++)
        for (int l = 0; l < nlev; l++)
            free(S[k][l]);
    for (int k = 0; k < 5; k++)
        free(j[k]);
    free(u0);
    free(v0);
    free(u1);
    free(v1);
    free(s1w);
    free(lu);
    free(lv);
    free(du);
    free(dv);
}

double ref_flow_diff(const int16_t *u, const int16_t *v, const double *ru, const double *rv, int n,
                     double *maxd)
{
    double s = 0, mx = 0;
    for (int i = 0; i < n; i++) {
        double du = u[i] / 1024.0 - ru[i], dv = v[i] / 1024.0 - rv[i];
        double d = sqrt(du * du + dv * dv);
        s += d;
        if (d > mx)
            mx = d;
    }
    if (maxd)
        *maxd = mx;
    return s / n;
}
