/* rw_hs_neon.c - the hand-written AArch64 NEON kernels of rw_hs.c (the
 * same bits as state_get_c and smooth_c, the definitions; rw_hs_kernels_of
 * chooses them): the state read out of either layout, and the 5x5
 * binomial smoothing. */
#include "rw_hs_internal.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

/* 16 pixels at a time: the (u, v) pairs split by ld2 (the SOR layout's
 * even and odd planes zipped back into pixel order), added to the base
 * flow with a saturating add (= rw_sat16 of the sum). */
void rw_hs_state_get_neon(const int16_t *st, int stride, int ob, int w, int h, const rw_qf_t *u0,
                          const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v)
{
    for (int y = 0; y < h; y++) {
        const int16_t *r = st + (size_t)y * stride + 2 * RW_HS_PAD;
        size_t o = (size_t)y * w;
        int x = 0;
        for (; x + 16 <= w; x += 16) {
            int16x8_t du0, du1, dv0, dv1;
            if (ob) {
                /* the SOR layout: pixels x, x + 2, .. at r + x, x + 1, .. at r + ob + x */
                int16x8x2_t e = vld2q_s16(r + x), d = vld2q_s16(r + ob + x);
                du0 = vzip1q_s16(e.val[0], d.val[0]);
                du1 = vzip2q_s16(e.val[0], d.val[0]);
                dv0 = vzip1q_s16(e.val[1], d.val[1]);
                dv1 = vzip2q_s16(e.val[1], d.val[1]);
            } else {
                int16x8x2_t a = vld2q_s16(r + 2 * x), b = vld2q_s16(r + 2 * x + 16);
                du0 = a.val[0];
                du1 = b.val[0];
                dv0 = a.val[1];
                dv1 = b.val[1];
            }
            if (u0) {
                du0 = vqaddq_s16(du0, vld1q_s16(u0 + o + x));
                du1 = vqaddq_s16(du1, vld1q_s16(u0 + o + x + 8));
            }
            if (v0) {
                dv0 = vqaddq_s16(dv0, vld1q_s16(v0 + o + x));
                dv1 = vqaddq_s16(dv1, vld1q_s16(v0 + o + x + 8));
            }
            vst1q_s16(u + o + x, du0);
            vst1q_s16(u + o + x + 8, du1);
            vst1q_s16(v + o + x, dv0);
            vst1q_s16(v + o + x + 8, dv1);
        }
        for (; x < w; x++) {
            int p = ob ? pos_of(x, ob) : 2 * x;
            u[o + x] = u0 ? rw_sat16(u0[o + x] + r[p]) : r[p];
            v[o + x] = v0 ? rw_sat16(v0[o + x] + r[p + 1]) : r[p + 1];
        }
    }
}

/* smooth_c's horizontal pass at pixel x (the border pixels, replicated). */
static inline uint16_t hpx(const uint8_t *r, int x, int w)
{
    return (uint16_t)(r[rw_clampi(x - 2, 0, w - 1)] + 4 * r[rw_clampi(x - 1, 0, w - 1)] + 6 * r[x] +
                      4 * r[rw_clampi(x + 1, 0, w - 1)] + r[rw_clampi(x + 2, 0, w - 1)]);
}

/* smooth_c in NEON: the horizontal taps 16 pixels at a time in uint16
 * (umull / umlal of the bytes, <= 4080), the vertical ones 8 at a time
 * (<= 65280: the uint16 sums never wrap); the border pixels of each row in
 * plain C. */
void rw_hs_smooth_neon(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h,
                       int presmooth)
{
    size_t n = (size_t)w * h;
    if (!presmooth) {
        size_t i = 0;
        for (; i + 16 <= n; i += 16) {
            uint8x16_t b = vld1q_u8(src + i);
            vst1q_u16(dst + i, vshll_n_u8(vget_low_u8(b), 8));
            vst1q_u16(dst + i + 8, vshll_high_n_u8(b, 8));
        }
        for (; i < n; i++)
            dst[i] = (uint16_t)(src[i] << 8);
        return;
    }
    const uint8x8_t k4 = vdup_n_u8(4), k6 = vdup_n_u8(6);
    for (int y = 0; y < h; y++) {
        const uint8_t *r = src + (size_t)y * w;
        uint16_t *t = tmp + (size_t)y * w;
        int x = 0;
        for (; x < w && x < 2; x++)
            t[x] = hpx(r, x, w);
        for (; x + 16 <= w - 2; x += 16) {
            uint8x16_t a = vld1q_u8(r + x - 2), b = vld1q_u8(r + x - 1), c = vld1q_u8(r + x);
            uint8x16_t d = vld1q_u8(r + x + 1), e = vld1q_u8(r + x + 2);
            uint16x8_t lo = vaddl_u8(vget_low_u8(a), vget_low_u8(e));
            lo = vmlal_u8(lo, vget_low_u8(b), k4);
            lo = vmlal_u8(lo, vget_low_u8(c), k6);
            lo = vmlal_u8(lo, vget_low_u8(d), k4);
            uint16x8_t hi = vaddl_high_u8(a, e);
            hi = vmlal_high_u8(hi, b, vdupq_n_u8(4));
            hi = vmlal_high_u8(hi, c, vdupq_n_u8(6));
            hi = vmlal_high_u8(hi, d, vdupq_n_u8(4));
            vst1q_u16(t + x, lo);
            vst1q_u16(t + x + 8, hi);
        }
        for (; x < w - 2; x++)
            t[x] = (uint16_t)(r[x - 2] + 4 * r[x - 1] + 6 * r[x] + 4 * r[x + 1] + r[x + 2]);
        for (; x < w; x++)
            t[x] = hpx(r, x, w);
    }
    for (int y = 0; y < h; y++) {
        const uint16_t *ra = tmp + (size_t)rw_clampi(y - 2, 0, h - 1) * w;
        const uint16_t *rb = tmp + (size_t)rw_clampi(y - 1, 0, h - 1) * w;
        const uint16_t *rc = tmp + (size_t)y * w;
        const uint16_t *rd = tmp + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        const uint16_t *re = tmp + (size_t)rw_clampi(y + 2, 0, h - 1) * w;
        uint16_t *o = dst + (size_t)y * w;
        int x = 0;
        for (; x + 8 <= w; x += 8) {
            uint16x8_t s = vaddq_u16(vld1q_u16(ra + x), vld1q_u16(re + x));
            s = vmlaq_n_u16(s, vaddq_u16(vld1q_u16(rb + x), vld1q_u16(rd + x)), 4);
            s = vmlaq_n_u16(s, vld1q_u16(rc + x), 6);
            vst1q_u16(o + x, s);
        }
        for (; x < w; x++)
            o[x] = (uint16_t)(ra[x] + 4 * rb[x] + 6 * rc[x] + 4 * rd[x] + re[x]);
    }
}
#endif
