/* image.c - ripwatch-synth's image operations: the bilinear shift (jitter)
 * and crop (drift) of a rendered RGB image, and its conversion to BT.601
 * studio-range YUV 4:2:0 and to 8-bit BGR. */
#include <math.h>

#include "synth.h"

/* Shift the image by (-dx, -dy): out(u, v) = in(u + dx, v + dy), bilinear,
 * edges clamped. */
void shift_image(const float *in, float *out, int w, int h, double dx, double dy)
{
    for (int v = 0; v < h; v++) {
        double sv = v + dy;
        if (sv < 0)
            sv = 0;
        if (sv > h - 1)
            sv = h - 1;
        int v0 = (int)sv;
        int v1 = v0 + 1 < h ? v0 + 1 : v0;
        float fy = (float)(sv - v0);
        for (int u = 0; u < w; u++) {
            double su = u + dx;
            if (su < 0)
                su = 0;
            if (su > w - 1)
                su = w - 1;
            int u0 = (int)su;
            int u1 = u0 + 1 < w ? u0 + 1 : u0;
            float fx = (float)(su - u0);
            const float *p00 = in + 3 * (v0 * w + u0), *p01 = in + 3 * (v0 * w + u1);
            const float *p10 = in + 3 * (v1 * w + u0), *p11 = in + 3 * (v1 * w + u1);
            float *o = out + 3 * (v * w + u);
            for (int k = 0; k < 3; k++) {
                float a = p00[k] + fx * (p01[k] - p00[k]);
                float b = p10[k] + fx * (p11[k] - p10[k]);
                o[k] = a + fy * (b - a);
            }
        }
    }
}

/* The window of a larger rendered image: out(u, v) = in(u + m + dx, v + m + dy),
 * bilinear; the caller makes the margin m > |dx| + 1, |dy| + 1, so every
 * sample is inside (no clamped border: the camera really moved). */
void crop_image(const float *in, int bw, int bh, int m, float *out, int w, int h, double dx,
                double dy)
{
    (void)bh;
    double sv0 = m + dy, su0 = m + dx;
    int v0b = (int)floor(sv0), u0b = (int)floor(su0);
    float fy = (float)(sv0 - v0b), fx = (float)(su0 - u0b);
    for (int v = 0; v < h; v++) {
        const float *r0 = in + 3 * ((size_t)(v + v0b) * bw + u0b), *r1 = r0 + 3 * (size_t)bw;
        float *o = out + 3 * (size_t)v * w;
        for (int u = 0; u < w; u++)
            for (int k = 0; k < 3; k++) {
                float a = r0[3 * u + k] + fx * (r0[3 * u + 3 + k] - r0[3 * u + k]);
                float b = r1[3 * u + k] + fx * (r1[3 * u + 3 + k] - r1[3 * u + k]);
                o[3 * u + k] = a + fy * (b - a);
            }
    }
}

static inline uint8_t clamp_u8(float v, int lo, int hi)
{
    long r = lrintf(v);
    return (uint8_t)(r < lo ? lo : (r > hi ? hi : r));
}

/* RGB (0..1) -> BT.601 studio-range Y'CbCr 4:2:0; chroma from the RGB mean of
 * each 2x2 block (clamped at odd edges). */
void rgb_to_yuv420(const float *rgb, int w, int h, uint8_t *y, uint8_t *cb, uint8_t *cr)
{
    for (int i = 0; i < w * h; i++) {
        const float *p = rgb + 3 * i;
        y[i] = clamp_u8(16.0f + 65.481f * p[0] + 128.553f * p[1] + 24.966f * p[2], 16, 235);
    }
    int cw = (w + 1) / 2, ch = (h + 1) / 2;
    for (int j = 0; j < ch; j++) {
        int v0 = 2 * j, v1 = 2 * j + 1 < h ? 2 * j + 1 : 2 * j;
        for (int i = 0; i < cw; i++) {
            int u0 = 2 * i, u1 = 2 * i + 1 < w ? 2 * i + 1 : 2 * i;
            float m[3];
            for (int k = 0; k < 3; k++)
                m[k] = 0.25f * (rgb[3 * (v0 * w + u0) + k] + rgb[3 * (v0 * w + u1) + k] +
                                rgb[3 * (v1 * w + u0) + k] + rgb[3 * (v1 * w + u1) + k]);
            cb[j * cw + i] =
                clamp_u8(128.0f - 37.797f * m[0] - 74.203f * m[1] + 112.0f * m[2], 16, 240);
            cr[j * cw + i] =
                clamp_u8(128.0f + 112.0f * m[0] - 93.786f * m[1] - 18.214f * m[2], 16, 240);
        }
    }
}

/* RGB (0..1) -> 8-bit BGR, n pixels. */
void rgb_to_bgr8(const float *rgb, size_t n, uint8_t *bgr)
{
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            bgr[3 * i + k] = clamp_u8(255.0f * rgb[3 * i + 2 - k], 0, 255);
}
