/* rw_hs_iter_neon.c - the hand-written AArch64 NEON row kernels of the
 * iterations (rw_hs_iter.c, whose plain C is the definition: the same
 * bits): a Jacobi row 8 pixels to a vector pair, an SOR half row 8 pixels
 * of its colour at a time, and the re-ordering of a coefficient row that
 * the SOR kernel reads (the AVX2 kernel's order). The (u, v) pairs of the
 * state and the (c0, c1) pairs of the coefficients are split by the
 * de-interleaving loads (ld2) and joined again by st2; the products are
 * widening multiply-subtracts (smlsl) into int32 (the plain C's int32
 * arithmetic: any order gives the same bits modulo 2^32), and the shift by
 * 17 with truncation to int16 is a narrowing shift by 16 (shrn: bits 16 ..
 * 31) and an arithmetic shift by 1. The NEON instance of the Jacobi pass
 * (rw_hs_iter.c) calls the row kernel; the SOR pass is here. */
#include "rw_hs_internal.h"

#if RW_SIMD_NEON
#include <arm_neon.h>

/* dither_at (rw_hs_iter.c) of pixels x0, x0 + step, ... (8 lanes), row y:
 * every block of 8 (Jacobi) or 16 (SOR) pixels has the same. */
static inline void dither8(int y, int x0, int step, int32_t q, int32x4_t *d0, int32x4_t *d1)
{
    int32_t d[8];
    for (int j = 0; j < 8; j++)
        d[j] = ((int32_t)rw_hs_bayer8[y & 7][(x0 + step * j) & 7] * 2048 + 1024) ^ q;
    *d0 = vld1q_s32(d);
    *d1 = vld1q_s32(d + 4);
}

/* (k + d - c0 s0 - c1 s1) >> 17 per pixel, truncated to int16: the Jacobi
 * value of 8 pixels from their neighbour sums (s0, s1) = (su, sv), the
 * coefficient pairs split into c.val[0], c.val[1], k their int32 constants. */
static inline int16x8_t jacobi8(int16x8_t su, int16x8_t sv, int16x8x2_t c, const int32_t *k,
                                int32x4_t d0, int32x4_t d1)
{
    int32x4_t lo = vaddq_s32(vld1q_s32(k), d0), hi = vaddq_s32(vld1q_s32(k + 4), d1);
    lo = vmlsl_s16(lo, vget_low_s16(su), vget_low_s16(c.val[0]));
    lo = vmlsl_s16(lo, vget_low_s16(sv), vget_low_s16(c.val[1]));
    hi = vmlsl_high_s16(hi, su, c.val[0]);
    hi = vmlsl_high_s16(hi, sv, c.val[1]);
    return vshrq_n_s16(vshrn_high_n_s32(vshrn_n_s32(lo, 16), hi, 16), 1);
}

RW_NOINLINE void rw_hs_iter_row_neon(const int16_t *up, const int16_t *mid, const int16_t *dn,
                                     const rw_hs_blk *cb, int16_t *out, int bw, int y, int32_t q)
{
    int32x4_t d0, d1;
    dither8(y, 0, 1, q, &d0, &d1);
    /* one pointer per stream, stepped by a block (post-indexed loads) */
    const int16_t *pl = mid - 2, *pr = mid + 2;
    for (int b = 0; b < bw; b++, pl += 16, pr += 16, up += 16, dn += 16, out += 16) {
        int16x8x2_t l = vld2q_s16(pl), r = vld2q_s16(pr);
        int16x8x2_t u = vld2q_s16(up), d = vld2q_s16(dn);
        int16x8_t su = vqaddq_s16(vqaddq_s16(l.val[0], r.val[0]), vqaddq_s16(u.val[0], d.val[0]));
        int16x8_t sv = vqaddq_s16(vqaddq_s16(l.val[1], r.val[1]), vqaddq_s16(u.val[1], d.val[1]));
        const rw_hs_blk *B = &cb[b];
        int16x8x2_t res;
        res.val[0] = jacobi8(su, sv, vld2q_s16(B->cu), B->ku, d0, d1);
        res.val[1] = jacobi8(su, sv, vld2q_s16(B->cv), B->kv, d0, d1);
        vst2q_s16(out, res);
    }
}

/* The weighted neighbour sum of one component of 8 pixels:
 * sat16((k0 l + k1 r + k2 u + k3 d + 2^11) >> 12) (a rounding saturating
 * narrow, sqrshrn). */
static inline int16x8_t wsum8(const int16x8_t *k, int16x8_t l, int16x8_t r, int16x8_t u,
                              int16x8_t d)
{
    int32x4_t lo = vmull_s16(vget_low_s16(k[0]), vget_low_s16(l));
    lo = vmlal_s16(lo, vget_low_s16(k[1]), vget_low_s16(r));
    lo = vmlal_s16(lo, vget_low_s16(k[2]), vget_low_s16(u));
    lo = vmlal_s16(lo, vget_low_s16(k[3]), vget_low_s16(d));
    int32x4_t hi = vmull_high_s16(k[0], l);
    hi = vmlal_high_s16(hi, k[1], r);
    hi = vmlal_high_s16(hi, k[2], u);
    hi = vmlal_high_s16(hi, k[3], d);
    return vqrshrn_high_n_s32(vqrshrn_n_s32(lo, 12), hi, 12);
}

/* g + ((sat16(g - old) w1 + 2^14) >> 15), clamped to +-RW_HS_STATE_MAX:
 * sqrdmulh is (2 a w1 + 2^15) >> 16, the same (w1 >= 0: no saturation),
 * and a saturating add before the clamp gives the clamp of the sum. */
static inline int16x8_t relax8(int16x8_t g, int16x8_t old, int16x8_t wv)
{
    int16x8_t r = vqaddq_s16(g, vqrdmulhq_s16(vqsubq_s16(g, old), wv));
    return vmaxq_s16(vminq_s16(r, vdupq_n_s16(RW_HS_STATE_MAX)), vdupq_n_s16(-RW_HS_STATE_MAX));
}

/* The 8 pixels at op (their old values) relaxed from their neighbour sums
 * (su, sv) with the coefficients of block P, in place. */
static inline void sor8(int16_t *op, int16x8_t su, int16x8_t sv, const rw_hs_blk *P, int32x4_t d0,
                        int32x4_t d1, int16x8_t wv)
{
    int16x8x2_t old = vld2q_s16(op), res;
    res.val[0] = relax8(jacobi8(su, sv, vld2q_s16(P->cu), P->ku, d0, d1), old.val[0], wv);
    res.val[1] = relax8(jacobi8(su, sv, vld2q_s16(P->cv), P->kv, d0, d1), old.val[1], wv);
    vst2q_s16(op, res);
}

/* sor_row_c's pixels, 8 of the colour at a time, as sor_row_avx2 takes
 * them (rw_hs_iter_avx2.c): the colour's pixels of a row are one plane
 * (x = 2 i + p, p = (y + colour) & 1), left and right neighbours in the
 * other plane (one at an offset of one pixel), up and down in the same
 * plane of the rows above and below; the coefficients packed by
 * rw_hs_sor_pack_row_neon. The lanes past w compute values nobody reads
 * (the halo is written after the row). */
static RW_ALWAYS_INLINE void sor_row_neon(const int16_t *up, int16_t *mid, const int16_t *dn,
                                          const rw_hs_blk *cb, const int16_t *wt, int w, int bw,
                                          int ob, int y, int colour, int32_t q, int32_t w1)
{
    (void)w;
    int p = (y + colour) & 1;
    int32x4_t d0, d1;
    dither8(y, p, 2, q, &d0, &d1);
    const int16x8_t wv = vdupq_n_s16((int16_t)w1);
    int own = p ? ob : 0, oth = p ? 0 : ob;
    /* p = 0 (x = 2i): left = odd[i - 1], right = odd[i];
     * p = 1 (x = 2i + 1): left = even[i], right = even[i + 1] */
    const int16_t *lp = mid + oth - (p ? 0 : 2), *rp = mid + oth + (p ? 2 : 0);
    int16_t *op = mid + own;
    const int16_t *upp = up + own, *dnp = dn + own;
    const rw_hs_blk *P = cb + p; /* packed by rw_hs_sor_pack_row_neon: block 2 m + p */
    int nv = (bw + 1) / 2;
    /* two loops (with and without weights), each stream's pointer stepped
     * by a vector (post-indexed loads) */
    if (wt) {
        for (int m = 0; m < nv; m++, lp += 16, rp += 16, upp += 16, dnp += 16, op += 16, P += 2) {
            int16x8x2_t l = vld2q_s16(lp), r = vld2q_s16(rp);
            int16x8x2_t u = vld2q_s16(upp), d = vld2q_s16(dnp);
            /* pixels 16 m + p + 2 j: their 4 weights from the 16 pixels'
             * (two ld4, each weight's lanes of the colour by uzp) */
            int16x8x4_t a = vld4q_s16(wt + 64 * m), b = vld4q_s16(wt + 64 * m + 32);
            int16x8_t k[4];
            for (int e = 0; e < 4; e++)
                k[e] = p ? vuzp2q_s16(a.val[e], b.val[e]) : vuzp1q_s16(a.val[e], b.val[e]);
            int16x8_t su = wsum8(k, l.val[0], r.val[0], u.val[0], d.val[0]);
            int16x8_t sv = wsum8(k, l.val[1], r.val[1], u.val[1], d.val[1]);
            sor8(op, su, sv, P, d0, d1, wv);
        }
    } else {
        for (int m = 0; m < nv; m++, lp += 16, rp += 16, upp += 16, dnp += 16, op += 16, P += 2) {
            int16x8x2_t l = vld2q_s16(lp), r = vld2q_s16(rp);
            int16x8x2_t u = vld2q_s16(upp), d = vld2q_s16(dnp);
            int16x8_t su =
                vqaddq_s16(vqaddq_s16(l.val[0], r.val[0]), vqaddq_s16(u.val[0], d.val[0]));
            int16x8_t sv =
                vqaddq_s16(vqaddq_s16(l.val[1], r.val[1]), vqaddq_s16(u.val[1], d.val[1]));
            sor8(op, su, sv, P, d0, d1, wv);
        }
    }
}

/* A row of coefficients re-ordered for sor_row_neon (the order of
 * rw_hs_sor_pack_row_avx2): in each pair of blocks (2m, 2m + 1), block 2m
 * gets the even pixels of both in order, block 2m + 1 the odd ones (a row
 * of odd bw pairs its last block with the row's pad block). Each pixel's
 * entry of cu, cv, ku, kv is 32 bits: uzp1 / uzp2 of 32-bit lanes. */
static inline void pack16(int16_t *a, int16_t *b)
{
    uint32x4_t a0 = vreinterpretq_u32_s16(vld1q_s16(a)),
               a1 = vreinterpretq_u32_s16(vld1q_s16(a + 8));
    uint32x4_t b0 = vreinterpretq_u32_s16(vld1q_s16(b)),
               b1 = vreinterpretq_u32_s16(vld1q_s16(b + 8));
    vst1q_s16(a, vreinterpretq_s16_u32(vuzp1q_u32(a0, a1)));
    vst1q_s16(a + 8, vreinterpretq_s16_u32(vuzp1q_u32(b0, b1)));
    vst1q_s16(b, vreinterpretq_s16_u32(vuzp2q_u32(a0, a1)));
    vst1q_s16(b + 8, vreinterpretq_s16_u32(vuzp2q_u32(b0, b1)));
}

static inline void pack32(int32_t *a, int32_t *b)
{
    int32x4_t a0 = vld1q_s32(a), a1 = vld1q_s32(a + 4), b0 = vld1q_s32(b), b1 = vld1q_s32(b + 4);
    vst1q_s32(a, vuzp1q_s32(a0, a1));
    vst1q_s32(a + 4, vuzp1q_s32(b0, b1));
    vst1q_s32(b, vuzp2q_s32(a0, a1));
    vst1q_s32(b + 4, vuzp2q_s32(b0, b1));
}

void rw_hs_sor_pack_row_neon(rw_hs_blk *cb, int bw)
{
    for (int b = 0; b < bw; b += 2) {
        rw_hs_blk *A = &cb[b], *B = &cb[b + 1];
        pack16(A->cu, B->cu);
        pack16(A->cv, B->cv);
        pack32(A->ku, B->ku);
        pack32(A->kv, B->kv);
    }
}

/* SOR's NEON pass (rw_hs_sor_pass_body), with sor_row_neon inlined. */
void rw_hs_sor_pass_neon(rw_hs_solver *s, int T)
{
    rw_hs_sor_pass_body(s, T, 1, sor_row_neon);
}

/* The same on a band's copy (rw_hs_iterate's bands). */
void rw_hs_sor_rows_neon(rw_hs_solver *s, int T, int16_t *base, int g0, int h)
{
    rw_hs_sor_rows_body(s, T, 1, sor_row_neon, base, g0, h);
}
#endif
