/* ref_hs.c - double-precision Horn-Schunck reference (see ref_hs.h). */
#include "ref_hs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cl(int x, int lo, int hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static double cld(double x, double m)
{
    return x < -m ? -m : (x > m ? m : x);
}

void ref_smooth(const uint8_t *src, double *dst, int w, int h, int presmooth)
{
    static const double k[5] = {1, 4, 6, 4, 1};
    double *t = malloc(sizeof(double) * w * h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double s = 0;
            for (int j = -2; j <= 2; j++)
                s += k[j + 2] * src[y * w + cl(x + j, 0, w - 1)];
            t[y * w + x] = presmooth ? s / 16 : src[y * w + x];
        }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double s = 0;
            for (int j = -2; j <= 2; j++)
                s += k[j + 2] * t[cl(y + j, 0, h - 1) * w + x];
            dst[y * w + x] = presmooth ? s / 16 : t[y * w + x];
        }
    free(t);
}

#define SUM_MAX (32767.0 / 1024) /* the 4-neighbour sums saturate (px) */
#define K_MAX 6.0
#define L_MAX (32767.0 / 4096)
#define P_MAX (65535.0 / 256)

/* The neighbour mean of the fixed point: (sat(sat(l + r) + sat(u + d))) / 4. */
static double sat_mean(const double *f, int w, int h, int x, int y)
{
    double a = cld(f[y * w + cl(x - 1, 0, w - 1)] + f[y * w + cl(x + 1, 0, w - 1)], SUM_MAX);
    double b = cld(f[cl(y - 1, 0, h - 1) * w + x] + f[cl(y + 1, 0, h - 1) * w + x], SUM_MAX);
    return cld(a + b, SUM_MAX) / 4;
}

static double s4(const double *f, int w, int h, int x, int y)
{
    return f[y * w + cl(x - 1, 0, w - 1)] + f[y * w + cl(x + 1, 0, w - 1)] +
           f[cl(y - 1, 0, h - 1) * w + x] + f[cl(y + 1, 0, h - 1) * w + x];
}

/* HOR target weights (see rw_hs.c): a1 m - a2 S4(m) + a0 u, m = S4(u). */
static void hor_weights(double alpha, double beta, double *a1, double *a2, double *a0)
{
    double b2 = beta * beta, c = alpha * alpha + 1.25 * b2;
    *a1 = (alpha * alpha + 2 * b2) / (4 * c);
    *a2 = b2 / (16 * c);
    *a0 = 1 - 4 * *a1 + 16 * *a2;
}

/* The HOR target of f at every pixel (M applied twice, replicated borders). */
static void hor_target(const double *f, int w, int h, double alpha, double beta, double *t)
{
    double a1, a2, a0;
    hor_weights(alpha, beta, &a1, &a2, &a0);
    double *m = malloc(sizeof *m * w * h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            m[y * w + x] = s4(f, w, h, x, y);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            t[y * w + x] = a1 * m[y * w + x] - a2 * s4(m, w, h, x, y) + a0 * f[y * w + x];
    free(m);
}

void ref_pull(const double *u0, int w, int h, double alpha, double beta, double *lu)
{
    if (beta > 0) {
        hor_target(u0, w, h, alpha, beta, lu);
        for (int i = 0; i < w * h; i++)
            lu[i] = cld(lu[i] - u0[i], L_MAX);
    } else {
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                lu[y * w + x] = cld(s4(u0, w, h, x, y) / 4 - u0[y * w + x], L_MAX);
    }
}

void ref_iterate(const double *gxx, const double *gxy, const double *gyy, const double *ku,
                 const double *kv, int w, int h, double alpha, double beta, int iterations,
                 double *du, double *dv)
{
    size_t n = (size_t)w * h;
    double *u2 = malloc(n * sizeof *u2), *v2 = malloc(n * sizeof *v2);
    double *tu = malloc(n * sizeof *tu), *tv = malloc(n * sizeof *tv);
    for (int k = 0; k < iterations; k++) {
        if (beta > 0) {
            hor_target(du, w, h, alpha, beta, tu);
            hor_target(dv, w, h, alpha, beta, tv);
        }
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                size_t i = (size_t)y * w + x;
                if (beta > 0) {
                    double uj = (1 - gxx[i]) * tu[i] - gxy[i] * tv[i] + ku[i];
                    double vj = -gxy[i] * tu[i] + (1 - gyy[i]) * tv[i] + kv[i];
                    u2[i] = cld((du[i] + uj) / 2, 16033.0 / 1024);
                    v2[i] = cld((dv[i] + vj) / 2, 16033.0 / 1024);
                } else {
                    double ub = sat_mean(du, w, h, x, y), vb = sat_mean(dv, w, h, x, y);
                    u2[i] = (1 - gxx[i]) * ub - gxy[i] * vb + ku[i];
                    v2[i] = -gxy[i] * ub + (1 - gyy[i]) * vb + kv[i];
                }
            }
        memcpy(du, u2, n * sizeof *du);
        memcpy(dv, v2, n * sizeof *dv);
    }
    free(u2);
    free(v2);
    free(tu);
    free(tv);
}

/* The weighted neighbour mean: sum_e k_e f_e / 4, the sum saturated at
 * +-32767/1024 px like the fixed point's. */
static double wmean(const double *f, const double *k, int w, int h, int x, int y)
{
    const double *kk = k + 4 * ((size_t)y * w + x);
    double s = kk[0] * f[y * w + cl(x - 1, 0, w - 1)] + kk[1] * f[y * w + cl(x + 1, 0, w - 1)] +
               kk[2] * f[cl(y - 1, 0, h - 1) * w + x] + kk[3] * f[cl(y + 1, 0, h - 1) * w + x];
    return cld(s, SUM_MAX) / 4;
}

static void iterate_sor_w(const double *gxx, const double *gxy, const double *gyy, const double *ku,
                          const double *kv, const double *kw, int w, int h, double omega,
                          int iterations, double *du, double *dv)
{
    const double lim = 16033.0 / 1024;
    for (int k = 0; k < iterations; k++)
        for (int c = 0; c < 2; c++)
            for (int y = 0; y < h; y++)
                for (int x = (y + c) & 1; x < w; x += 2) {
                    size_t i = (size_t)y * w + x;
                    double ub = kw ? wmean(du, kw, w, h, x, y) : sat_mean(du, w, h, x, y);
                    double vb = kw ? wmean(dv, kw, w, h, x, y) : sat_mean(dv, w, h, x, y);
                    double gu = (1 - gxx[i]) * ub - gxy[i] * vb + ku[i];
                    double gv = -gxy[i] * ub + (1 - gyy[i]) * vb + kv[i];
                    du[i] = cld(du[i] + omega * (gu - du[i]), lim);
                    dv[i] = cld(dv[i] + omega * (gv - dv[i]), lim);
                }
}

void ref_robust_weights(const double *u0, const double *v0, int w, int h, double eps, double *k,
                        double *fw)
{
    size_t n = (size_t)w * h;
    double *wr = malloc(n * sizeof *wr), *wd = malloc(n * sizeof *wd);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            for (int e = 0; e < 2; e++) {
                double *o = e ? wd : wr;
                size_t j = e ? i + (size_t)w : i + 1;
                if (e ? y + 1 >= h : x + 1 >= w) {
                    o[i] = 1;
                    continue;
                }
                double a = u0[j] - u0[i], b = v0[j] - v0[i];
                double t = (a * a + b * b) / (eps * eps);
                double q = t >= 256 ? 256 : floor(16 * t) / 16;
                double v = 1 / sqrt(1 + q);
                o[i] = v < 1.0 / 16 ? 1.0 / 16 : v;
            }
        }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            double l = x > 0 ? wr[i - 1] : 1, r = wr[i], u = y > 0 ? wd[i - (size_t)w] : 1,
                   d = wd[i];
            double W = l + r + u + d;
            k[4 * i] = 4 * l / W;
            k[4 * i + 1] = 4 * r / W;
            k[4 * i + 2] = 4 * u / W;
            k[4 * i + 3] = 4 * d / W;
            fw[i] = W / 4;
        }
    free(wr);
    free(wd);
}

void ref_pull_weighted(const double *u0, int w, int h, const double *k, double *lu)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            const double *kk = k + 4 * i;
            double c = u0[i];
            double s = kk[0] * (u0[y * w + cl(x - 1, 0, w - 1)] - c) +
                       kk[1] * (u0[y * w + cl(x + 1, 0, w - 1)] - c) +
                       kk[2] * (u0[cl(y - 1, 0, h - 1) * w + x] - c) +
                       kk[3] * (u0[cl(y + 1, 0, h - 1) * w + x] - c);
            lu[i] = cld(s / 4, L_MAX);
        }
}

static void level_solve(const double *a, const double *b, const double *lup, const double *lvp,
                        int w, int h, double alpha, double beta, double omega, const double *kw,
                        const double *fw, int iterations, double *du, double *dv);

void ref_hs_level(const double *a, const double *b, const double *lup, const double *lvp, int w,
                  int h, double alpha, double beta, int iterations, double *du, double *dv)
{
    level_solve(a, b, lup, lvp, w, h, alpha, beta, 0, NULL, NULL, iterations, du, dv);
}

void ref_hs_level_sor_w(const double *a, const double *b, const double *lup, const double *lvp,
                        int w, int h, double alpha, double omega, const double *k, const double *fw,
                        int iterations, double *du, double *dv)
{
    level_solve(a, b, lup, lvp, w, h, alpha, 0, omega, k, fw, iterations, du, dv);
}

static void level_solve(const double *a, const double *b, const double *lup, const double *lvp,
                        int w, int h, double alpha, double beta, double omega, const double *kw,
                        const double *fw, int iterations, double *du, double *dv)
{
    size_t n = (size_t)w * h;
    double *gxx = malloc(n * sizeof *gxx), *gxy = malloc(n * sizeof *gxy);
    double *gyy = malloc(n * sizeof *gyy), *ku = malloc(n * sizeof *ku),
           *kv = malloc(n * sizeof *kv);
    double a2 = alpha * alpha + 1.25 * beta * beta;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int xl = cl(x - 1, 0, w - 1), xr = cl(x + 1, 0, w - 1);
            int yu = cl(y - 1, 0, h - 1), yd = cl(y + 1, 0, h - 1);
            size_t i = (size_t)y * w + x;
            double ix = (a[y * w + xr] - a[y * w + xl] + b[y * w + xr] - b[y * w + xl]) / 4;
            double iy = (a[yd * w + x] - a[yu * w + x] + b[yd * w + x] - b[yu * w + x]) / 4;
            double it = b[i] - a[i];
            double lu = lup ? lup[i] : 0, lv = lup ? lvp[i] : 0, p = it;
            if (lu != 0 || lv != 0)
                p = cld(it + ix * lu + iy * lv, P_MAX);
            double d = (fw ? a2 * fw[i] : a2) + ix * ix + iy * iy;
            gxx[i] = ix * ix / d;
            gxy[i] = ix * iy / d;
            gyy[i] = iy * iy / d;
            ku[i] = cld(lu - cld(ix * p / d, K_MAX), K_MAX);
            kv[i] = cld(lv - cld(iy * p / d, K_MAX), K_MAX);
        }
    if (omega > 0)
        iterate_sor_w(gxx, gxy, gyy, ku, kv, kw, w, h, omega, iterations, du, dv);
    else
        ref_iterate(gxx, gxy, gyy, ku, kv, w, h, alpha, beta, iterations, du, dv);
    free(gxx);
    free(gxy);
    free(gyy);
    free(ku);
    free(kv);
}

void ref_hs_level_gc(const double *a, const double *b, const double *lup, const double *lvp, int w,
                     int h, double alpha, double omega, const double *kw, const double *fw,
                     double bright, double grad, double zeta, int iterations, double *du,
                     double *dv)
{
    size_t n = (size_t)w * h;
    double *m11 = malloc(n * 8), *m12 = malloc(n * 8), *m22 = malloc(n * 8);
    double *ku = malloc(n * 8), *kv = malloc(n * 8);
#define A(X, Y) a[(size_t)cl(Y, 0, h - 1) * w + cl(X, 0, w - 1)]
#define B(X, Y) b[(size_t)cl(Y, 0, h - 1) * w + cl(X, 0, w - 1)]
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            double dxa = A(x + 1, y) - A(x - 1, y), dxb = B(x + 1, y) - B(x - 1, y);
            double dya = A(x, y + 1) - A(x, y - 1), dyb = B(x, y + 1) - B(x, y - 1);
            double ix = (dxa + dxb) / 4, iy = (dya + dyb) / 4, it = B(x, y) - A(x, y);
            double hxx = (A(x + 1, y) - 2 * A(x, y) + A(x - 1, y) + B(x + 1, y) - 2 * B(x, y) +
                          B(x - 1, y)) /
                         2;
            double hyy = (A(x, y + 1) - 2 * A(x, y) + A(x, y - 1) + B(x, y + 1) - 2 * B(x, y) +
                          B(x, y - 1)) /
                         2;
            double hxy = (A(x + 1, y + 1) - A(x - 1, y + 1) - A(x + 1, y - 1) + A(x - 1, y - 1) +
                          B(x + 1, y + 1) - B(x - 1, y + 1) - B(x + 1, y - 1) + B(x - 1, y - 1)) /
                         8;
            double xt = (dxb - dxa) / 2, yt = (dyb - dya) / 2;
            double nz = grad * zeta * zeta / (hxx * hxx + 2 * hxy * hxy + hyy * hyy + zeta * zeta);
            double jxx = bright * ix * ix + nz * (hxx * hxx + hxy * hxy);
            double jxy = bright * ix * iy + nz * (hxx * hxy + hxy * hyy);
            double jyy = bright * iy * iy + nz * (hxy * hxy + hyy * hyy);
            double bx = bright * ix * it + nz * (hxx * xt + hxy * yt);
            double by = bright * iy * it + nz * (hxy * xt + hyy * yt);
            double c = alpha * alpha * (fw ? fw[i] : 1);
            double det = (jxx + c) * (jyy + c) - jxy * jxy;
            m11[i] = (jxx * (jyy + c) - jxy * jxy) / det;
            m22[i] = (jyy * (jxx + c) - jxy * jxy) / det;
            m12[i] = c * jxy / det;
            double lu = lup ? lup[i] : 0, lv = lup ? lvp[i] : 0;
            double a11 = c * (jyy + c) / det, a22 = c * (jxx + c) / det, a12 = -c * jxy / det;
            double bu = ((jyy + c) * bx - jxy * by) / det, bv = ((jxx + c) * by - jxy * bx) / det;
            ku[i] = cld(a11 * lu + a12 * lv - cld(bu, K_MAX), K_MAX);
            kv[i] = cld(a12 * lu + a22 * lv - cld(bv, K_MAX), K_MAX);
        }
#undef A
#undef B
    if (omega > 0)
        iterate_sor_w(m11, m12, m22, ku, kv, kw, w, h, omega, iterations, du, dv);
    else
        ref_iterate(m11, m12, m22, ku, kv, w, h, alpha, 0, iterations, du, dv);
    free(m11);
    free(m12);
    free(m22);
    free(ku);
    free(kv);
}

void ref_hs_flow(const uint8_t *f0, const uint8_t *f1, int w, int h, double alpha, int iterations,
                 int presmooth, double *u, double *v)
{
    size_t n = (size_t)w * h;
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
    ref_smooth(f0, a, w, h, presmooth);
    ref_smooth(f1, b, w, h, presmooth);
    ref_hs_level(a, b, NULL, NULL, w, h, alpha, 0, iterations, u, v);
    free(a);
    free(b);
}

int ref_read_flo(const char *path, float **uv, int *w, int *h)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    float magic;
    int32_t W, H;
    if (fread(&magic, 4, 1, f) != 1 || magic != 202021.25f || fread(&W, 4, 1, f) != 1 ||
        fread(&H, 4, 1, f) != 1 || W <= 0 || H <= 0 || W > 10000 || H > 10000) {
        fclose(f);
        return -1;
    }
    float *d = malloc(sizeof(float) * 2 * (size_t)W * H);
    if (fread(d, sizeof(float) * 2, (size_t)W * H, f) != (size_t)W * H) {
        free(d);
        fclose(f);
        return -1;
    }
    fclose(f);
    *uv = d;
    *w = W;
    *h = H;
    return 0;
}

double ref_epe_q10(const int16_t *u, const int16_t *v, const float *gt, int n)
{
    double s = 0;
    long c = 0;
    for (int i = 0; i < n; i++) {
        float gu = gt[2 * i], gv = gt[2 * i + 1];
        if (fabsf(gu) > 1e9f || fabsf(gv) > 1e9f)
            continue;
        double du = u[i] / 1024.0 - gu, dv = v[i] / 1024.0 - gv;
        s += sqrt(du * du + dv * dv);
        c++;
    }
    return c ? s / c : 0;
}

double ref_epe_d(const double *u, const double *v, const float *gt, int n)
{
    double s = 0;
    long c = 0;
    for (int i = 0; i < n; i++) {
        float gu = gt[2 * i], gv = gt[2 * i + 1];
        if (fabsf(gu) > 1e9f || fabsf(gv) > 1e9f)
            continue;
        double du = u[i] - gu, dv = v[i] - gv;
        s += sqrt(du * du + dv * dv);
        c++;
    }
    return c ? s / c : 0;
}
