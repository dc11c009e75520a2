/* rw_flow_pyr.c - the pyramid, warping, flow resampling and median kernels
 * of rw_flow.h. Plain C; the loops are written once and compiled for the
 * baseline and, on x86-64, also for AVX2 (same source, same bits). */
#include <string.h>

#include "rw_flow.h"
#include "rw_fixed.h"

#include "rw_simd.h" /* RW_SIMD_X86, RW_AVX2_FN */

void rw_flow_decimate(const uint16_t *s, int w, int h, uint8_t *dst)
{
    int dw = (w + 1) / 2, dh = (h + 1) / 2;
    for (int y = 0; y < dh; y++) {
        const uint16_t *r = s + (size_t)(2 * y) * w;
        uint8_t *o = dst + (size_t)y * dw;
        for (int x = 0; x < dw; x++)
            o[x] = (uint8_t)((r[2 * x] + 128) >> 8);
    }
}

/* Cubic-convolution weights (Keys, a = -1/2) of taps -1, 0, 1, 2 for the
 * fraction f (Q10), in Q14, summing to exactly 2^14:
 *   w-1 = (-f^3 + 2f^2 - f)/2, w0 = (3f^3 - 5f^2 + 2)/2,
 *   w1 = (-3f^3 + 4f^2 + f)/2,  w2 = (f^3 - f^2)/2. */
static inline void cubic_w(int32_t f, int32_t *w)
{
    int64_t f1 = f, f2 = f1 * f1, f3 = f2 * f1; /* Q10, Q20, Q30 */
    /* to Q14: Q30 >> 16, Q20 >> 6, Q10 << 4 ; /2 folded in */
    int32_t a = (int32_t)((-f3 + ((2 * f2) << 10) - (f1 << 20) + (1 << 16)) >> 17);
    int32_t d = (int32_t)((f3 - (f2 << 10) + (1 << 16)) >> 17);
    int32_t c = (int32_t)((-3 * f3 + ((4 * f2) << 10) + (f1 << 20) + (1 << 16)) >> 17);
    w[0] = a;
    w[2] = c;
    w[3] = d;
    w[1] = 16384 - a - c - d;
}

/* Bicubic sample (cubic convolution, clamped taps), Q8 in and out: rows
 * first (Q8 x Q14 -> rounded to Q8), then the column; saturated to uint16. */
static RW_ALWAYS_INLINE void warp_body(const uint16_t *s0, const uint16_t *s1, const int16_t *u0,
                                    const int16_t *v0, int w, int h, uint16_t *s1w, uint8_t *oob)
{
    const int32_t xmax = (int32_t)(w - 1) << 10, ymax = (int32_t)(h - 1) << 10;
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            int32_t sx = ((int32_t)x << 10) + u0[i], sy = ((int32_t)y << 10) + v0[i];
            if (sx < 0 || sy < 0 || sx > xmax || sy > ymax) {
                s1w[i] = s0[i];
                oob[i] = 1;
                continue;
            }
            int xi = sx >> 10, yi = sy >> 10;
            int32_t wx[4], wy[4];
            cubic_w(sx & 1023, wx);
            cubic_w(sy & 1023, wy);
            int xs[4];
            for (int k = 0; k < 4; k++)
                xs[k] = rw_clampi(xi - 1 + k, 0, w - 1);
            int32_t acc = 0;
            for (int j = 0; j < 4; j++) {
                const uint16_t *r = s1 + (size_t)rw_clampi(yi - 1 + j, 0, h - 1) * w;
                int32_t row = (r[xs[0]] * wx[0] + r[xs[1]] * wx[1] + r[xs[2]] * wx[2] +
                               r[xs[3]] * wx[3] + 8192) >> 14;
                acc += row * wy[j];
            }
            int32_t v = (acc + 8192) >> 14;
            s1w[i] = (uint16_t)(v < 0 ? 0 : (v > 65535 ? 65535 : v));
            oob[i] = 0;
        }
    }
}

/* |frame 1 at (x + u, y + v) - frame 0| for the confidence, Q8: bilinear
 * (warped paths), or linearised at the unwarped frame 1 (the classic
 * streaming path: It + Ix u + Iy v with the derivatives of rw_hs.h, no
 * resampling). oob = 1 where x + u leaves the frame. */
static RW_ALWAYS_INLINE uint16_t abs_res(int32_t r)
{
    r = r < 0 ? -r : r;
    return (uint16_t)(r > 65535 ? 65535 : r);
}

static RW_ALWAYS_INLINE void residual_body(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                                        const int16_t *v, int w, int h, int linear, uint16_t *res,
                                        uint8_t *oob)
{
    const int32_t xmax = (int32_t)(w - 1) << 10, ymax = (int32_t)(h - 1) << 10;
    for (int y = 0; y < h; y++) {
        const uint16_t *a = s0 + (size_t)y * w, *b = s1 + (size_t)y * w;
        const uint16_t *au = s0 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const uint16_t *ad = s0 + (size_t)(y < h - 1 ? y + 1 : h - 1) * w;
        const uint16_t *bu = s1 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const uint16_t *bd = s1 + (size_t)(y < h - 1 ? y + 1 : h - 1) * w;
        const int16_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        uint16_t *o = res + (size_t)y * w;
        uint8_t *ob = oob + (size_t)y * w;
        int32_t sy0 = (int32_t)y << 10;
        for (int x = 0; x < w; x++) {
            int32_t sx = ((int32_t)x << 10) + ur[x], sy = sy0 + vr[x];
            ob[x] = (uint8_t)(sx < 0 || sy < 0 || sx > xmax || sy > ymax);
        }
        if (linear) {
            /* It + Ix u + Iy v, the derivatives of rw_hs.h (Q8); the
             * interior without clamps, so that it vectorises */
            for (int x = 0; x < w; x++) {
                if (x == 1 && w > 2) {
                    for (; x < w - 1; x++) {
                        int32_t ix = (a[x + 1] - a[x - 1] + b[x + 1] - b[x - 1] + 2) >> 2;
                        int32_t iy = (ad[x] - au[x] + bd[x] - bu[x] + 2) >> 2;
                        o[x] = abs_res(b[x] - a[x] + ((ix * ur[x] + iy * vr[x] + 512) >> 10));
                    }
                }
                int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
                int32_t ix = (a[xr] - a[xl] + b[xr] - b[xl] + 2) >> 2;
                int32_t iy = (ad[x] - au[x] + bd[x] - bu[x] + 2) >> 2;
                o[x] = abs_res(b[x] - a[x] + ((ix * ur[x] + iy * vr[x] + 512) >> 10));
            }
            continue;
        }
        for (int x = 0; x < w; x++) {
            if (ob[x]) {
                o[x] = 0;
                continue;
            }
            int32_t sx = ((int32_t)x << 10) + ur[x], sy = sy0 + vr[x];
            int xi = sx >> 10, yi = sy >> 10, fx = sx & 1023, fy = sy & 1023;
            int xj = xi < w - 1 ? xi + 1 : xi, yj = yi < h - 1 ? yi + 1 : yi;
            const uint16_t *ra = s1 + (size_t)yi * w, *rb = s1 + (size_t)yj * w;
            int32_t p = (ra[xi] * (1024 - fx) + ra[xj] * fx + 512) >> 10;
            int32_t q = (rb[xi] * (1024 - fx) + rb[xj] * fx + 512) >> 10;
            o[x] = abs_res(((p * (1024 - fy) + q * fy + 512) >> 10) - a[x]);
        }
    }
}

static void residual_c(const uint16_t *s0, const uint16_t *s1, const int16_t *u, const int16_t *v,
                       int w, int h, int linear, uint16_t *res, uint8_t *oob)
{
    residual_body(s0, s1, u, v, w, h, linear, res, oob);
}

#if RW_SIMD_X86
RW_AVX2_FN static void residual_avx2(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                                  const int16_t *v, int w, int h, int linear, uint16_t *res,
                                  uint8_t *oob)
{
    residual_body(s0, s1, u, v, w, h, linear, res, oob);
}
#endif

static void warp_c(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                   int w, int h, uint16_t *s1w, uint8_t *oob)
{
    warp_body(s0, s1, u0, v0, w, h, s1w, oob);
}

#if RW_SIMD_X86
RW_AVX2_FN static void warp_avx2(const uint16_t *s0, const uint16_t *s1, const int16_t *u0,
                              const int16_t *v0, int w, int h, uint16_t *s1w, uint8_t *oob)
{
    warp_body(s0, s1, u0, v0, w, h, s1w, oob);
}

static int have_avx2(void)
{
    return __builtin_cpu_supports("avx2") ? 1 : 0;
}
#endif

void rw_flow_warp(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                  int w, int h, uint16_t *s1w, uint8_t *oob, int simd)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        warp_avx2(s0, s1, u0, v0, w, h, s1w, oob);
        return;
    }
#endif
    (void)simd;
    warp_c(s0, s1, u0, v0, w, h, s1w, oob);
}

/* One output row from coarse rows ra, rb (the same row for even y). */
static RW_ALWAYS_INLINE void upsample_row(const int16_t *ra, const int16_t *rb, int odd_y, int w,
                                       int16_t *o, int fw)
{
    for (int x = 0; x < fw; x++) {
        int xa = x >> 1, xb = (x + 1) >> 1;
        if (xa > w - 1)
            xa = w - 1;
        if (xb > w - 1)
            xb = w - 1;
        int32_t v;
        if (!odd_y)
            v = (x & 1) ? ra[xa] + ra[xb] : 2 * ra[xa];
        else
            v = (x & 1) ? (ra[xa] + ra[xb] + rb[xa] + rb[xb] + 1) >> 1 : ra[xa] + rb[xa];
        o[x] = rw_sat16(v);
    }
}

void rw_flow_residual(const uint16_t *s0, const uint16_t *s1, const int16_t *u, const int16_t *v,
                      int w, int h, int linear, uint16_t *res, uint8_t *oob, int simd)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        residual_avx2(s0, s1, u, v, w, h, linear, res, oob);
        return;
    }
#endif
    (void)simd;
    residual_c(s0, s1, u, v, w, h, linear, res, oob);
}

void rw_flow_upsample(const int16_t *u, int w, int h, int16_t *fu, int fw, int fh)
{
    for (int y = 0; y < fh; y++) {
        int ya = rw_clampi(y >> 1, 0, h - 1), yb = rw_clampi((y + 1) >> 1, 0, h - 1);
        upsample_row(u + (size_t)ya * w, u + (size_t)yb * w, y & 1, w, fu + (size_t)y * fw, fw);
    }
}

#define SORT2(a, b)                                                                                \
    do {                                                                                           \
        int16_t lo_ = a < b ? a : b, hi_ = a < b ? b : a;                                          \
        a = lo_;                                                                                   \
        b = hi_;                                                                                   \
    } while (0)

/* Median of 9 by the classic 19-exchange network (Paeth), on scalars so the
 * row loop vectorises. */
static RW_ALWAYS_INLINE int16_t med9(int16_t p0, int16_t p1, int16_t p2, int16_t p3, int16_t p4,
                                  int16_t p5, int16_t p6, int16_t p7, int16_t p8)
{
    SORT2(p1, p2);
    SORT2(p4, p5);
    SORT2(p7, p8);
    SORT2(p0, p1);
    SORT2(p3, p4);
    SORT2(p6, p7);
    SORT2(p1, p2);
    SORT2(p4, p5);
    SORT2(p7, p8);
    SORT2(p0, p3);
    SORT2(p5, p8);
    SORT2(p4, p7);
    SORT2(p3, p6);
    SORT2(p1, p4);
    SORT2(p2, p5);
    SORT2(p4, p7);
    SORT2(p4, p2);
    SORT2(p6, p4);
    SORT2(p4, p2);
    return p4;
}

static RW_ALWAYS_INLINE void median_body(const int16_t *src, int16_t *dst, int w, int h)
{
    for (int y = 0; y < h; y++) {
        const int16_t *ru = src + (size_t)rw_clampi(y - 1, 0, h - 1) * w;
        const int16_t *rc = src + (size_t)y * w;
        const int16_t *rd = src + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        int16_t *o = dst + (size_t)y * w;
        if (w < 3) {
            for (int x = 0; x < w; x++) {
                int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
                o[x] = med9(ru[xl], ru[x], ru[xr], rc[xl], rc[x], rc[xr], rd[xl], rd[x], rd[xr]);
            }
            continue;
        }
        o[0] = med9(ru[0], ru[0], ru[1], rc[0], rc[0], rc[1], rd[0], rd[0], rd[1]);
        for (int x = 1; x < w - 1; x++)
            o[x] = med9(ru[x - 1], ru[x], ru[x + 1], rc[x - 1], rc[x], rc[x + 1], rd[x - 1], rd[x],
                        rd[x + 1]);
        int e = w - 1;
        o[e] = med9(ru[e - 1], ru[e], ru[e], rc[e - 1], rc[e], rc[e], rd[e - 1], rd[e], rd[e]);
    }
}

static void median_c(const int16_t *src, int16_t *dst, int w, int h)
{
    median_body(src, dst, w, h);
}

#if RW_SIMD_X86
RW_AVX2_FN static void median_avx2(const int16_t *src, int16_t *dst, int w, int h)
{
    median_body(src, dst, w, h);
}
#endif

void rw_flow_median3(const int16_t *src, int16_t *dst, int w, int h, int simd)
{
#if RW_SIMD_X86
    if (simd && have_avx2()) {
        median_avx2(src, dst, w, h);
        return;
    }
#endif
    (void)simd;
    median_c(src, dst, w, h);
}
