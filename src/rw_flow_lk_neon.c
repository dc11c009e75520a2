/* rw_flow_lk_neon.c - the hand-written AArch64 NEON row kernels of
 * rw_flow_lk.c's robust smoothness weights and base-flow pulls
 * (rw_flow_neon.h; the plain C is the definition: the same bits), 8 pixels
 * a block:
 *   edge weights: the flow differences by saturating int16 subtracts,
 *     clamped to +-16 eps (beyond it the table's floor either way, as the
 *     AVX2 kernel clamps), d^2 by widening multiply-adds (smull / smlal),
 *     the table index by the high word of a 32 x 32-bit product (umull,
 *     uzp2); the table read per lane (NEON has no gather);
 *   the normalised sums W: the (right, lower) weight pairs split by ld2,
 *     the exponent from clz (wexp = max(31 - clz W, 13) for W < 2^18);
 *   the weights: 64-bit products (umull) and a rounding shift by a per-lane
 *     count (urshl), narrowed to int16 (the plain C's truncation), the
 *     fourth as the rest modulo 2^16, stored interleaved by st4;
 *   the pulls: the weights split by ld4, sum k n - (sum k) c by widening
 *     multiply-adds (the plain C's sum k (n - c) modulo 2^32), the rounding
 *     shift and saturation by sqrshrn, then the floor of -32767. */
#include "rw_flow_neon.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

#include "rw_fixed_neon.h"
#include "rw_flow.h"

/* The table indices of 8 edges (int16 flow differences, saturated):
 * RW_FLOW_RLUT where d^2 >= lim, (d^2 inv) >> 32 elsewhere. */
static inline void edge_idx8(int16x8_t du, int16x8_t dv, int16x8_t L, uint32x4_t lim1,
                             uint32x4_t inv, uint32_t *idx)
{
    const int16x8_t nL = vnegq_s16(L);
    const uint32x4_t top = vdupq_n_u32(RW_FLOW_RLUT);
    du = vminq_s16(vmaxq_s16(du, nL), L);
    dv = vminq_s16(vmaxq_s16(dv, nL), L);
    uint32x4_t lo = vreinterpretq_u32_s32(vmlal_s16(vmull_s16(vget_low_s16(du), vget_low_s16(du)),
                                                    vget_low_s16(dv), vget_low_s16(dv)));
    uint32x4_t hi = vreinterpretq_u32_s32(vmlal_high_s16(vmull_high_s16(du, du), dv, dv));
    vst1q_u32(idx, vbslq_u32(vcgtq_u32(lo, lim1), top, rw_mulhi_u32_neon(lo, inv)));
    vst1q_u32(idx + 4, vbslq_u32(vcgtq_u32(hi, lim1), top, rw_mulhi_u32_neon(hi, inv)));
}

int rw_flow_edge_run_neon(const int16_t *u0, const int16_t *v0, int w, int last, int32_t e,
                          uint32_t lim, uint32_t inv, const uint16_t *lut, uint16_t *raw)
{
    const int16x8_t L = vdupq_n_s16((int16_t)(16 * e));
    const uint32x4_t lim1 = vdupq_n_u32(lim - 1), vinv = vdupq_n_u32(inv);
    int x = 0;
    for (; x + 8 < w; x += 8) {
        int16x8_t a = vld1q_s16(u0 + x), b = vld1q_s16(v0 + x);
        uint32_t ih[8], iv[8];
        edge_idx8(vqsubq_s16(vld1q_s16(u0 + x + 1), a), vqsubq_s16(vld1q_s16(v0 + x + 1), b), L,
                  lim1, vinv, ih);
        if (last) {
#pragma GCC unroll 8
            for (int k = 0; k < 8; k++) {
                raw[2 * (x + k)] = lut[ih[k]];
                raw[2 * (x + k) + 1] = 32768;
            }
            continue;
        }
        edge_idx8(vqsubq_s16(vld1q_s16(u0 + x + w), a), vqsubq_s16(vld1q_s16(v0 + x + w), b), L,
                  lim1, vinv, iv);
#pragma GCC unroll 8
        for (int k = 0; k < 8; k++) {
            raw[2 * (x + k)] = lut[ih[k]];
            raw[2 * (x + k) + 1] = lut[iv[k]];
        }
    }
    return x;
}

/* W = wl + wr + wu + wd of pixels x .. x + 7 (x >= 1) as two uint32x4 (W0:
 * pixels x .. x + 3), and the weights wl, wr (the pixel's own: raw[2x]),
 * wu. */
static inline void wsum8(const uint16_t *raw, const uint16_t *up, int x, uint32x4_t *W0,
                         uint32x4_t *W1, uint16x8_t *wl, uint16x8_t *wr, uint16x8_t *wu)
{
    uint16x8x2_t cur = vld2q_u16(raw + 2 * x);
    *wl = vld2q_u16(raw + 2 * x - 2).val[0];
    *wr = cur.val[0];
    *wu = up ? vld2q_u16(up + 2 * x).val[1] : vdupq_n_u16(32768);
    *W0 = vaddq_u32(vaddl_u16(vget_low_u16(*wl), vget_low_u16(*wr)),
                    vaddl_u16(vget_low_u16(*wu), vget_low_u16(cur.val[1])));
    *W1 = vaddq_u32(vaddl_high_u16(*wl, *wr), vaddl_high_u16(*wu, cur.val[1]));
}

/* W << (31 - wexp W) = W << min(clz W, 18) */
static inline uint32x4_t mant4(uint32x4_t W)
{
    return vshlq_u32(W, vreinterpretq_s32_u32(vminq_u32(vclzq_u32(W), vdupq_n_u32(18))));
}

int rw_flow_mant_run_neon(const uint16_t *raw, const uint16_t *up, int w, uint32_t *m)
{
    int x = 1;
    for (; x + 8 <= w; x += 8) {
        uint32x4_t W0, W1;
        uint16x8_t wl, wr, wu;
        wsum8(raw, up, x, &W0, &W1, &wl, &wr, &wu);
        vst1q_u32(m + x, mant4(W0));
        vst1q_u32(m + x + 4, mant4(W1));
    }
    return x;
}

/* -q of lanes 0-1 (n0) and 2-3 (n1) as int64, q = 17 + wexp W =
 * max(48 - clz W, 30). */
static inline void neg_q(uint32x4_t W, int64x2_t *n0, int64x2_t *n1)
{
    uint32x4_t q = vmaxq_u32(vsubq_u32(vdupq_n_u32(48), vclzq_u32(W)), vdupq_n_u32(30));
    *n0 = vnegq_s64(vreinterpretq_s64_u64(vmovl_u32(vget_low_u32(q))));
    *n1 = vnegq_s64(vreinterpretq_s64_u64(vmovl_high_u32(q)));
}

/* (a r + 2^(q - 1)) >> q of 4 lanes (a < 2^16, r < 2^32; n0, n1: -q of
 * lanes 0-1 and 2-3), the low 32 bits. */
static inline uint32x4_t mul_rshr4(uint32x4_t a, uint32x4_t r, int64x2_t n0, int64x2_t n1)
{
    return vmovn_high_u64(vmovn_u64(vrshlq_u64(vmull_u32(vget_low_u32(a), vget_low_u32(r)), n0)),
                          vrshlq_u64(vmull_high_u32(a, r), n1));
}

/* mul_rshr4 of 8 lanes (r0, n0, n1: lanes 0-3; r1, n2, n3: 4-7), the low
 * 16 bits. */
static inline uint16x8_t mul_rshr8(uint16x8_t a, uint32x4_t r0, uint32x4_t r1, int64x2_t n0,
                                   int64x2_t n1, int64x2_t n2, int64x2_t n3)
{
    return vmovn_high_u32(vmovn_u32(mul_rshr4(vmovl_u16(vget_low_u16(a)), r0, n0, n1)),
                          mul_rshr4(vmovl_high_u16(a), r1, n2, n3));
}

int rw_flow_wts_run_neon(const uint16_t *raw, const uint16_t *up, int w, const uint32_t *r,
                         int16_t *wts, uint16_t *fw)
{
    int x = 1;
    for (; x + 8 <= w; x += 8) {
        uint32x4_t W0, W1;
        uint16x8_t wl, wr, wu;
        wsum8(raw, up, x, &W0, &W1, &wl, &wr, &wu);
        int64x2_t n0, n1, n2, n3;
        neg_q(W0, &n0, &n1);
        neg_q(W1, &n2, &n3);
        uint32x4_t r0 = vld1q_u32(r + x), r1 = vld1q_u32(r + x + 4);
        uint16x8_t k0 = mul_rshr8(wl, r0, r1, n0, n1, n2, n3);
        uint16x8_t k1 = mul_rshr8(wr, r0, r1, n0, n1, n2, n3);
        uint16x8_t k2 = mul_rshr8(wu, r0, r1, n0, n1, n2, n3);
        uint16x8_t k3 = vsubq_u16(vsubq_u16(vsubq_u16(vdupq_n_u16(16384), k0), k1), k2);
        uint16x8x4_t k = {{k0, k1, k2, k3}};
        vst4q_u16((uint16_t *)(void *)(wts + 4 * x), k);
        vst1q_u16(fw + x, vcombine_u16(vrshrn_n_u32(W0, 2), vrshrn_n_u32(W1, 2)));
    }
    return x;
}

int rw_flow_pull_w_run_neon(const int16_t *rc, const int16_t *ru, const int16_t *rd,
                            const int16_t *k, int w, int16_t *o)
{
    const int16x8_t lo = vdupq_n_s16(-32767);
    int x = 1;
    for (; x + 9 <= w; x += 8) {
        int16x8x4_t kk = vld4q_s16(k + 4 * x);
        int16x8_t k0 = kk.val[0], k1 = kk.val[1], k2 = kk.val[2], k3 = kk.val[3];
        int16x8_t l = vld1q_s16(rc + x - 1), r = vld1q_s16(rc + x + 1), c = vld1q_s16(rc + x);
        int16x8_t u = vld1q_s16(ru + x), d = vld1q_s16(rd + x);
        int32x4_t tl = vmull_s16(vget_low_s16(k0), vget_low_s16(l));
        int32x4_t th = vmull_high_s16(k0, l);
        tl = vmlal_s16(tl, vget_low_s16(k1), vget_low_s16(r));
        th = vmlal_high_s16(th, k1, r);
        tl = vmlal_s16(tl, vget_low_s16(k2), vget_low_s16(u));
        th = vmlal_high_s16(th, k2, u);
        tl = vmlal_s16(tl, vget_low_s16(k3), vget_low_s16(d));
        th = vmlal_high_s16(th, k3, d);
        int32x4_t sl = vaddq_s32(vaddl_s16(vget_low_s16(k0), vget_low_s16(k1)),
                                 vaddl_s16(vget_low_s16(k2), vget_low_s16(k3)));
        int32x4_t sh = vaddq_s32(vaddl_high_s16(k0, k1), vaddl_high_s16(k2, k3));
        tl = vmlsq_s32(tl, sl, vmovl_s16(vget_low_s16(c)));
        th = vmlsq_s32(th, sh, vmovl_high_s16(c));
        int16x8_t t = vcombine_s16(vqrshrn_n_s32(tl, 12), vqrshrn_n_s32(th, 12));
        vst1q_s16(o + x, vmaxq_s16(t, lo));
    }
    return x;
}

int rw_flow_pull_hs_run_neon(const int16_t *rc, const int16_t *ru, const int16_t *rd, int w,
                             int16_t *o)
{
    const int16x8_t lo = vdupq_n_s16(-32767);
    int x = 1;
    for (; x + 9 <= w; x += 8) {
        int16x8_t l = vld1q_s16(rc + x - 1), r = vld1q_s16(rc + x + 1), c = vld1q_s16(rc + x);
        int16x8_t u = vld1q_s16(ru + x), d = vld1q_s16(rd + x);
        int32x4_t sl = vaddq_s32(vaddl_s16(vget_low_s16(l), vget_low_s16(r)),
                                 vaddl_s16(vget_low_s16(u), vget_low_s16(d)));
        int32x4_t sh = vaddq_s32(vaddl_high_s16(l, r), vaddl_high_s16(u, d));
        sl = vsubq_s32(sl, vshll_n_s16(vget_low_s16(c), 2));
        sh = vsubq_s32(sh, vshll_high_n_s16(c, 2));
        vst1q_s16(o + x, vmaxq_s16(vcombine_s16(vqmovn_s32(sl), vqmovn_s32(sh)), lo));
    }
    return x;
}
#endif
