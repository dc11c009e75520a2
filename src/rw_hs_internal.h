/* rw_hs_internal.h - private to the Horn-Schunck level solver's files:
 *   rw_hs.c        the state and its layouts, smoothing, the level set-up,
 *                  the streaming entry, and the kernel table (the choice
 *                  between the plain C and the AVX2 kernels, in one place)
 *   rw_hs_coef.c   the coefficient rows: the Horn-Schunck data term, the
 *                  structure tensor, gradient constancy
 *   rw_hs_iter.c   the iterations (Jacobi, red-black SOR, HOR) and their
 *                  wavefront over row bands
 *   rw_hs_avx2.c, rw_hs_coef_avx2.c, rw_hs_iter_avx2.c
 *                  the hand-written AVX2 kernels of each (x86-64, GCC or clang)
 *   rw_hs_neon.c, rw_hs_coef_neon.c, rw_hs_iter_neon.c
 *                  the hand-written NEON kernels of each (AArch64)
 * What they share: the small helpers the kernels inline, the coefficient
 * kernel's inputs, the SOR pass body (instantiated in rw_hs_iter.c and, with
 * its AVX2 or NEON row kernel inlined, in rw_hs_iter_avx2.c and
 * rw_hs_iter_neon.c), and each file's entry
 * points for the others. Formats and bounds are in rw_hs.h. */
#ifndef RW_HS_INTERNAL_H
#define RW_HS_INTERNAL_H

#include <stdint.h>
#include <string.h>

#include "rw_fixed.h"
#include "rw_hs.h"
#include "rw_simd.h"

/* The instruction set an always-inline body (written once, in plain C) is
 * instantiated for: a constant per instance, so each instance calls its own
 * row kernels. */
enum { RW_HS_ISA_C = 0, RW_HS_ISA_AVX2 = 1, RW_HS_ISA_NEON = 2 };

static inline int32_t clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static inline int16_t sat16(int32_t x)
{
    return (int16_t)(x > 32767 ? 32767 : (x < -32768 ? -32768 : x));
}

/* Replicate pixels 0 and w-1 (both components) into the halo. */
static inline void halo(int16_t *row, int w)
{
    row[-2] = row[0];
    row[-1] = row[1];
    row[2 * w] = row[2 * w - 2];
    row[2 * w + 1] = row[2 * w - 1];
}

/* The SOR layout (rw_hs.h): pixel x of a row at row + pos_of(x, obase),
 * the even pixels in one plane, the odd ones obase int16 further; x = -1
 * and x = w are the halo (pos_of(-1) = obase - 2: the odd plane's pad). */
static inline int pos_of(int x, int obase)
{
    if (x < 0)
        return obase - 2; /* pixel -1: the odd plane's pad */
    return (x & 1 ? obase : 0) + 2 * (x >> 1);
}

static inline void halo_split(int16_t *row, int w, int obase)
{
    memcpy(row + pos_of(-1, obase), row, 2 * sizeof *row);
    memcpy(row + pos_of(w, obase), row + pos_of(w - 1, obase), 2 * sizeof *row);
}

/* Lane j of a block: no change (the pixels past w of a row's last block). */
static inline void blk_neutral(rw_hs_blk *b, int j)
{
    b->cu[2 * j] = b->cu[2 * j + 1] = b->cv[2 * j] = b->cv[2 * j + 1] = 0;
    b->ku[j] = b->kv[j] = 0;
}

/* The rounding offset of iteration k (rw_hs_iter.c). */
static inline int32_t dither_of(uint32_t k)
{
    return (int32_t)((k * 81007u) & 0x1FFFFu); /* 81007 = round(2^17 / phi) */
}

static inline int clampr(int r, int h)
{
    return r < 0 ? 0 : (r >= h ? h - 1 : r);
}

/* ---- the coefficient kernel's inputs (rw_hs_coef.c) ---- */

typedef struct {
    uint32_t a2; /* alpha^2 in Q16 (after the scaling shift) */
    int sh;      /* 0, 1, 2: Ix, Iy, P scaled by 2^-sh */
} coef_consts;

/* The rows one output row reads, with the middle rows copied into padded
 * buffers (one replicated pixel each side) so no kernel needs a clamp. */
typedef struct {
    const uint16_t *s0u, *s0d, *s1u, *s1d; /* rows y-1, y+1 (clamped) */
    const uint16_t *s0m, *s1m;             /* padded: index -1 .. w */
    const int16_t *lu, *lv;                /* pull of the base flow, Q12; NULL = 0 */
    const uint32_t *a2;                    /* per-pixel alpha^2; NULL = constant */
} coef_rows;

/* ---- the kernel table (rw_hs.c) ----
 * One set of kernels per instruction set; rw_hs_kernels_of picks the set
 * for the solver's simd flag (rw_hs_solver.simd: 1 only where
 * rw_simd_have(): the AVX2 set on x86-64, the NEON set on AArch64). Every
 * set gives the same bits as the plain C. */
typedef struct {
    /* u = sat16(u0 + du), v likewise, from the state in either layout */
    void (*state_get)(const int16_t *st, int stride, int ob, int w, int h, const rw_qf_t *u0,
                      const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v);
    void (*smooth)(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h, int presmooth);
    /* a coefficient row: the Horn-Schunck data term (t: 7 scratch rows of
     * bw*8 int32), the windowed tensor, gradient constancy */
    void (*coef_row)(const coef_rows *r, int w, int bw, const coef_consts *c, rw_hs_blk *blk,
                     int32_t *t);
    void (*tensor_row)(const rw_hs_solver *s, int y, rw_hs_blk *blk);
    void (*gc_row)(const rw_hs_solver *s, int y, rw_hs_blk *blk);
    /* T fused iterations: Jacobi and HOR from in to out, SOR in place */
    void (*jacobi_pass)(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
    void (*hor_pass)(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
    void (*sor_pass)(rw_hs_solver *s, int T);
} rw_hs_kernels;

const rw_hs_kernels *rw_hs_kernels_of(int simd);

/* ---- rw_hs_coef.c ---- */

/* Pixels [x0, w) of a coefficient row in plain C, the lanes of the last
 * block past w neutral (the AVX2 row's tail). */
void rw_hs_coef_px(const coef_rows *r, int x0, int w, int bw, const coef_consts *c, rw_hs_blk *blk);
void rw_hs_coef_row_c(const coef_rows *r, int w, int bw, const coef_consts *c, rw_hs_blk *blk,
                      int32_t *t);
void rw_hs_tensor_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk);
/* Gradient constancy: pixels [x0, x1) of row y in plain C (the AVX2 row's
 * first block and tail), and the whole row. */
void rw_hs_gc_px(const rw_hs_solver *s, int y, rw_hs_blk *blk, int x0, int x1);
void rw_hs_gc_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk);

/* ---- rw_hs_iter.c ---- */

/* The 8x8 ordered dither of the iterations' rounding. */
extern const uint8_t rw_hs_bayer8[8][8];
void rw_hs_jacobi_pass_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
void rw_hs_hor_pass_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
void rw_hs_sor_pass_c(rw_hs_solver *s, int T);
/* rw_hs_sor_rows_body's plain C instance (a band's copy; rw_hs_iterate). */
void rw_hs_sor_rows_c(rw_hs_solver *s, int T, int16_t *base, int g0, int h);
/* Coefficient row y into blk with the given scratch (rows, t32, a2row as
 * s->rows, s->t32, s->a2row): bands make rows at the same time. */
void rw_hs_coef_row_with(const rw_hs_solver *s, int y, rw_hs_blk *blk, int32_t *rows, int32_t *t32,
                         uint32_t *a2row);
/* Coefficient row y of the level, made when first needed (sor_pack: then
 * re-ordered for the AVX2 SOR kernel). */
void rw_hs_coef_need(rw_hs_solver *s, int y, int sor_pack);

/* An SOR half row (rw_hs_iter.c's sor_row_c; the AVX2 one in
 * rw_hs_iter_avx2.c), and the SOR pass written once for both. */
typedef void rw_hs_sor_row_fn(const int16_t *up, int16_t *mid, const int16_t *dn,
                              const rw_hs_blk *cb, const int16_t *wt, int w, int bw, int ob, int y,
                              int colour, int32_t q, int32_t w1);

/* T <= RW_HS_TMAX - 1 fused red-black SOR iterations, in place on s->st:
 * at each step, iteration k (in order) updates the red pixels of row
 * r = step - 2 (k - 1), then the black pixels of row r - 1. Every value read
 * is the one Gauss-Seidel order gives: red of row r needs black of rows
 * r - 1 .. r + 1 from iteration k - 1 (row r + 1's was made by iteration
 * k - 1 earlier in this step, row r - 1's is overwritten only after), black
 * of row r - 1 needs red of rows r - 2 .. r from iteration k. The lowest row
 * in use is step - 2 T + 1 (the coefficient rows are the level's, rw_hs_coef_need;
 * pack: re-ordered for the AVX2 kernel). Written once: row is the
 * instruction set's row kernel, a constant per instance (inlined).
 * Here on h rows of state at base (pixel 0 of its first row),
 * which are the level's rows g0 .. g0 + h - 1 (the coefficients, weights,
 * colours and dither are those rows'); the rows above and below them are
 * taken as replicated. On the whole level (g0 = 0, the level's h) it is
 * the pass; on a band's copy its rows 2T + 1 and more from an end that is
 * not the level's are the pass's too (each half sweep reaches one row
 * further). Its coefficient rows must be made already unless g0 = 0. */
static RW_ALWAYS_INLINE void rw_hs_sor_rows_body(rw_hs_solver *s, int T, int pack,
                                                 rw_hs_sor_row_fn *row, int16_t *base, int g0,
                                                 int h)
{
    int w = s->w, bw = s->bw, cp = s->cpitch, ob = s->obase;
    size_t st = (size_t)s->stride;
    int32_t dith[RW_HS_TMAX];
    for (int k = 1; k <= T; k++)
        dith[k - 1] = dither_of(s->phase + (uint32_t)(k - 1));
    for (int step = 0; step < h + 2 * T - 1; step++) {
        if (step < h)
            rw_hs_coef_need(s, g0 + step, pack);
        for (int k = 1; k <= T; k++) {
            int r = step - 2 * (k - 1);
            if (r < 0)
                break;
            for (int c = 0; c < 2; c++) {
                int rr = r - c; /* red row r, then black row r - 1 */
                if (rr < 0 || rr >= h)
                    continue;
                int16_t *mid = base + (size_t)rr * st;
                const int16_t *up = base + (size_t)clampr(rr - 1, h) * st;
                const int16_t *dn = base + (size_t)clampr(rr + 1, h) * st;
                int gr = g0 + rr; /* the level's row */
                const rw_hs_blk *cb = s->coef + (size_t)gr * cp;
                const int16_t *wt = s->lv.wts ? s->lv.wts + (size_t)gr * w * 4 : NULL;
                row(up, mid, dn, cb, wt, w, bw, ob, gr, c, dith[k - 1], s->sor_w1);
                halo_split(mid, w, ob);
            }
        }
    }
}

/* The pass on the whole level. */
static RW_ALWAYS_INLINE void rw_hs_sor_pass_body(rw_hs_solver *s, int T, int pack,
                                                 rw_hs_sor_row_fn *row)
{
    /* in the SOR layout (s->split) */
    rw_hs_sor_rows_body(s, T, pack, row, s->st + 2 * RW_HS_PAD, 0, s->h);
}

#if RW_SIMD_X86
/* ---- the AVX2 kernels ---- */
/* rw_hs_avx2.c */
RW_AVX2_FN void rw_hs_state_get_avx2(const int16_t *st, int stride, int ob, int w, int h,
                                     const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v);
/* rw_hs_coef_avx2.c */
RW_AVX2_FN void rw_hs_coef_row_avx2(const coef_rows *r, int w, int bw, const coef_consts *c,
                                    rw_hs_blk *blk, int32_t *t);
RW_AVX2_FN void rw_hs_gc_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk);
/* rw_hs_coef.c (the plain C compiled for AVX2) */
RW_AVX2_FN void rw_hs_tensor_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk);
/* rw_hs_iter_avx2.c: the row kernels of the passes */
RW_AVX2_FN void rw_hs_iter_row_avx2(const int16_t *up, const int16_t *mid, const int16_t *dn,
                                    const rw_hs_blk *cb, int16_t *out, int bw, int y, int32_t q);
RW_AVX2_FN void rw_hs_sor_pack_row_avx2(rw_hs_blk *cb, int bw);
/* rw_hs_iter.c (the wavefronts compiled for AVX2, calling the row kernels) */
RW_AVX2_FN void rw_hs_jacobi_pass_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
RW_AVX2_FN void rw_hs_hor_pass_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
/* rw_hs_iter_avx2.c: SOR's pass, beside the row kernel it inlines */
RW_AVX2_FN void rw_hs_sor_pass_avx2(rw_hs_solver *s, int T);
RW_AVX2_FN void rw_hs_sor_rows_avx2(rw_hs_solver *s, int T, int16_t *base, int g0, int h);
#endif

#if RW_SIMD_NEON
/* ---- the NEON kernels (AArch64) ---- */
/* rw_hs_neon.c */
void rw_hs_state_get_neon(const int16_t *st, int stride, int ob, int w, int h, const rw_qf_t *u0,
                          const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v);
void rw_hs_smooth_neon(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h,
                       int presmooth);
/* rw_hs_coef_neon.c */
void rw_hs_coef_row_neon(const coef_rows *r, int w, int bw, const coef_consts *c, rw_hs_blk *blk,
                         int32_t *t);
void rw_hs_gc_row_neon(const rw_hs_solver *s, int y, rw_hs_blk *blk);
/* rw_hs_iter_neon.c: the row kernels, and SOR's pass beside the row kernel it inlines */
void rw_hs_iter_row_neon(const int16_t *up, const int16_t *mid, const int16_t *dn,
                         const rw_hs_blk *cb, int16_t *out, int bw, int y, int32_t q);
void rw_hs_sor_pack_row_neon(rw_hs_blk *cb, int bw);
void rw_hs_sor_pass_neon(rw_hs_solver *s, int T);
void rw_hs_sor_rows_neon(rw_hs_solver *s, int T, int16_t *base, int g0, int h);
/* rw_hs_iter.c (the Jacobi wavefront instantiated for the NEON row kernel) */
void rw_hs_jacobi_pass_neon(rw_hs_solver *s, const int16_t *in, int16_t *out, int T);
#endif

#endif
