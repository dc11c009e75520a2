/* rw_hs.c - fixed-point Horn-Schunck level solver and streaming HS
 * (formats, scaling and overflow bounds in rw_hs.h).
 *
 * Each kernel exists as plain C (the definition) and, on x86-64 with GCC or
 * Clang, as an AVX2 version chosen at run time that gives the same bits.
 * Simple loops are written once as an always-inline body and compiled twice
 * (baseline and target("avx2")), so the compiler vectorises the same source
 * for both; the coefficient and iteration kernels have hand-written AVX2. */
#include "rw_hs.h"
#include "rw_fixed.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"

#include "rw_simd.h" /* RW_SIMD_X86, RW_AVX2_FN */
#if RW_SIMD_X86
#include <immintrin.h>

#include "rw_fixed_avx2.h" /* rw_recip_q30_avx2 */
#endif

static int blocks_of(int w)
{
    return (w + 7) / 8;
}

/* Pixels per plane of the SOR layout (a multiple of 8, >= ceil(w / 2)). */
static int half_of(int w)
{
    return 8 * ((blocks_of(w) + 1) / 2);
}

/* int16 per state row: the Jacobi layout needs bw*8 + 2 RW_HS_PAD pixels,
 * SOR's two planes 2 half + 3 RW_HS_PAD (a pad before, between and after). */
static int stride_of(int w)
{
    return 2 * (2 * half_of(w) + 3 * RW_HS_PAD);
}

/* Coefficient blocks per row: even, for SOR's pairs of blocks. */
static int cpitch_of(int w)
{
    return (blocks_of(w) + 1) & ~1;
}

static inline int32_t clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

void rw_hs_solver_layout(rw_hs_solver *s, rw_arena *a, int w, int h)
{
    memset(s, 0, sizeof *s);
    s->cap_w = w;
    s->cap_h = h;
    s->cap_stride = stride_of(w);
    size_t cells = (size_t)h * (size_t)s->cap_stride;
    s->st = rw_arena_array(a, cells, sizeof(int16_t));
    s->st2 = rw_arena_array(a, cells, sizeof(int16_t));
    s->coef = rw_arena_array(a, (size_t)h * (size_t)cpitch_of(w), sizeof(rw_hs_blk));
    s->band = rw_arena_array(a, (size_t)(RW_HS_TMAX - 1) * 5 * (size_t)s->cap_stride,
                             sizeof(int16_t));
    /* padded copies of the middle rows of S0, S1 (uint16) and u0, v0 (int16) */
    s->rows = rw_arena_array(a, 2 * (size_t)(blocks_of(w) * 8 + 2 * RW_HS_PAD), sizeof(int32_t));
    /* per-row intermediates of the three-pass AVX2 coefficient kernel */
    s->t32 = rw_arena_array(a, 7 * (size_t)blocks_of(w) * 8, sizeof(int32_t));
    s->a2row = rw_arena_array(a, (size_t)blocks_of(w) * 8, sizeof(uint32_t));
    s->simd = rw_simd_have_avx2();
    /* SOR's pairs of blocks read the pad block of an odd-width row (their
     * lanes past w are discarded): defined, for the checkers */
    if (s->coef)
        memset(s->coef, 0, (size_t)h * (size_t)cpitch_of(w) * sizeof *s->coef);
    rw_hs_solver_resize(s, w, h);
}

void rw_hs_solver_resize(rw_hs_solver *s, int w, int h)
{
    s->w = w;
    s->h = h;
    s->bw = blocks_of(w);
    s->cpitch = cpitch_of(w);
    s->stride = stride_of(w);
    s->obase = 2 * (half_of(w) + RW_HS_PAD);
    s->crows = 0; /* the level's coefficients are for the old size */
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


void rw_hs_state_zero(rw_hs_solver *s)
{
    size_t cells = (size_t)s->h * (size_t)s->stride; /* the current level */
    memset(s->st, 0, cells * sizeof *s->st);
    s->phase = 0;
    if (s->sor)
        return; /* SOR works in place on st: neither st2 nor the band is read */
    memset(s->st2, 0, cells * sizeof *s->st2);
    /* The band too: its rows are written from pixel -1 to the end of the
     * last 8-pixel block, but the vector kernel's right-neighbour load of
     * that last block reads one pixel further, which nothing writes. The
     * value only reaches padding pixels (x >= w; the halo then overwrites
     * pixel w), so the flow never depended on it, but it was a read of
     * uninitialised memory (valgrind) until it was zeroed here. */
    memset(s->band, 0, (size_t)(RW_HS_TMAX - 1) * 5 * (size_t)s->stride * sizeof *s->band);
}

void rw_hs_state_set(rw_hs_solver *s, const rw_qf_t *u, const rw_qf_t *v)
{
    int w = s->w, ob = s->split ? s->obase : 0;
    for (int y = 0; y < s->h; y++) {
        int16_t *r = s->st + (size_t)y * s->stride + 2 * RW_HS_PAD;
        const rw_qf_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        for (int x = 0; x < w; x++) {
            int o = ob ? pos_of(x, ob) : 2 * x;
            r[o] = ur[x];
            r[o + 1] = vr[x];
        }
        if (ob)
            halo_split(r, w, ob);
        else
            halo(r, w);
    }
}

/* Re-lay the state for SOR (split = 1) or Jacobi (0): read out as planes
 * into st2 (h rows of stride >= 2 w int16, which neither iteration reads
 * before writing it) and written back in the other layout. */
static void state_relayout(rw_hs_solver *s, int split)
{
    rw_qf_t *u = s->st2, *v = s->st2 + (size_t)s->w * s->h;
    rw_hs_state_get(s, NULL, NULL, u, v);
    s->split = split;
    rw_hs_state_set(s, u, v);
}

/* ob: the SOR layout's odd-plane offset, 0 for the Jacobi layout. */
static RW_ALWAYS_INLINE void state_get_body(const int16_t *st, int stride, int ob, int w, int h,
                                         const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u,
                                         rw_qf_t *v)
{
    for (int y = 0; y < h; y++) {
        const int16_t *r = st + (size_t)y * stride + 2 * RW_HS_PAD;
        rw_qf_t *ur = u + (size_t)y * w, *vr = v + (size_t)y * w;
        for (int x = 0; x < w; x++) {
            int o = ob ? pos_of(x, ob) : 2 * x;
            ur[x] = u0 ? rw_sat16(u0[(size_t)y * w + x] + r[o]) : r[o];
            vr[x] = v0 ? rw_sat16(v0[(size_t)y * w + x] + r[o + 1]) : r[o + 1];
        }
    }
}

static void state_get_c(const int16_t *st, int stride, int ob, int w, int h, const rw_qf_t *u0,
                        const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v)
{
    state_get_body(st, stride, ob, w, h, u0, v0, u, v);
}

#if RW_SIMD_X86
/* 16 pixels at a time: the interleaved (u, v) int16 pairs split by shifts
 * of their 32-bit lanes and packed (the values are int16: packs does not
 * saturate), added to the base flow with a saturating add (= rw_sat16 of
 * the sum). */
RW_AVX2_FN static void state_get_avx2(const int16_t *st, int stride, int ob, int w, int h,
                                   const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u, rw_qf_t *v)
{
    for (int y = 0; y < h; y++) {
        const int16_t *r = st + (size_t)y * stride + 2 * RW_HS_PAD;
        size_t o = (size_t)y * w;
        int x = 0;
        for (; x + 16 <= w; x += 16) {
            __m256i a, b;
            if (ob) {
                /* the SOR layout: 8 even and 8 odd pixels, interleaved back */
                __m256i e = _mm256_loadu_si256((const __m256i *)(r + x));
                __m256i d = _mm256_loadu_si256((const __m256i *)(r + ob + x));
                __m256i lo = _mm256_unpacklo_epi32(e, d), hi = _mm256_unpackhi_epi32(e, d);
                a = _mm256_permute2x128_si256(lo, hi, 0x20);
                b = _mm256_permute2x128_si256(lo, hi, 0x31);
            } else {
                a = _mm256_loadu_si256((const __m256i *)(r + 2 * x));
                b = _mm256_loadu_si256((const __m256i *)(r + 2 * x + 16));
            }
            __m256i du = _mm256_permute4x64_epi64(
                _mm256_packs_epi32(_mm256_srai_epi32(_mm256_slli_epi32(a, 16), 16),
                                   _mm256_srai_epi32(_mm256_slli_epi32(b, 16), 16)), 0xD8);
            __m256i dv = _mm256_permute4x64_epi64(
                _mm256_packs_epi32(_mm256_srai_epi32(a, 16), _mm256_srai_epi32(b, 16)), 0xD8);
            if (u0) {
                du = _mm256_adds_epi16(du, _mm256_loadu_si256((const __m256i *)(u0 + o + x)));
                dv = _mm256_adds_epi16(dv, _mm256_loadu_si256((const __m256i *)(v0 + o + x)));
            }
            _mm256_storeu_si256((__m256i *)(u + o + x), du);
            _mm256_storeu_si256((__m256i *)(v + o + x), dv);
        }
        for (; x < w; x++) {
            int p = ob ? pos_of(x, ob) : 2 * x;
            u[o + x] = u0 ? rw_sat16(u0[o + x] + r[p]) : r[p];
            v[o + x] = v0 ? rw_sat16(v0[o + x] + r[p + 1]) : r[p + 1];
        }
    }
}
#endif

void rw_hs_state_get(const rw_hs_solver *s, const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u,
                     rw_qf_t *v)
{
    int ob = s->split ? s->obase : 0;
#if RW_SIMD_X86
    if (s->simd) {
        state_get_avx2(s->st, s->stride, ob, s->w, s->h, u0, v0, u, v);
        return;
    }
#endif
    state_get_c(s->st, s->stride, ob, s->w, s->h, u0, v0, u, v);
}

/* ---- smoothing ---------------------------------------------------------- */

static RW_ALWAYS_INLINE void smooth_body(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w,
                                      int h, int presmooth)
{
    size_t n = (size_t)w * h;
    if (!presmooth) {
        for (size_t i = 0; i < n; i++)
            dst[i] = (uint16_t)(src[i] << 8);
        return;
    }
    /* Horizontal: tmp = a + 4b + 6c + 4d + e <= 16 * 255 = 4080. */
    for (int y = 0; y < h; y++) {
        const uint8_t *r = src + (size_t)y * w;
        uint16_t *t = tmp + (size_t)y * w;
        int x = 0;
        for (; x < w && x < 2; x++)
            t[x] = (uint16_t)(r[rw_clampi(x - 2, 0, w - 1)] + 4 * r[rw_clampi(x - 1, 0, w - 1)] +
                              6 * r[x] + 4 * r[rw_clampi(x + 1, 0, w - 1)] +
                              r[rw_clampi(x + 2, 0, w - 1)]);
        for (; x < w - 2; x++)
            t[x] = (uint16_t)(r[x - 2] + 4 * r[x - 1] + 6 * r[x] + 4 * r[x + 1] + r[x + 2]);
        for (; x < w; x++)
            t[x] = (uint16_t)(r[rw_clampi(x - 2, 0, w - 1)] + 4 * r[rw_clampi(x - 1, 0, w - 1)] +
                              6 * r[x] + 4 * r[rw_clampi(x + 1, 0, w - 1)] +
                              r[rw_clampi(x + 2, 0, w - 1)]);
    }
    /* Vertical: dst = the 25-tap sum, Q8 of the grey level, <= 65280. */
    for (int y = 0; y < h; y++) {
        const uint16_t *ra = tmp + (size_t)rw_clampi(y - 2, 0, h - 1) * w;
        const uint16_t *rb = tmp + (size_t)rw_clampi(y - 1, 0, h - 1) * w;
        const uint16_t *rc = tmp + (size_t)y * w;
        const uint16_t *rd = tmp + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        const uint16_t *re = tmp + (size_t)rw_clampi(y + 2, 0, h - 1) * w;
        uint16_t *o = dst + (size_t)y * w;
        for (int x = 0; x < w; x++)
            o[x] = (uint16_t)(ra[x] + 4 * rb[x] + 6 * rc[x] + 4 * rd[x] + re[x]);
    }
}

static void smooth_c(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h,
                     int presmooth)
{
    smooth_body(src, dst, tmp, w, h, presmooth);
}

#if RW_SIMD_X86
RW_AVX2_FN static void smooth_avx2(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h,
                                int presmooth)
{
    smooth_body(src, dst, tmp, w, h, presmooth);
}
#endif

void rw_hs_smooth(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h, int presmooth,
                  int simd)
{
#if RW_SIMD_X86
    if (simd) {
        smooth_avx2(src, dst, tmp, w, h, presmooth);
        return;
    }
#endif
    (void)simd;
    smooth_c(src, dst, tmp, w, h, presmooth);
}

/* ---- coefficients ------------------------------------------------------- */

static inline int clz32(uint32_t x) /* x > 0 */
{
#if defined(__GNUC__) || defined(__clang__)
    return __builtin_clz(x);
#else
    int n = 0;
    while (!(x & 0x80000000u)) {
        x <<= 1;
        n++;
    }
    return n;
#endif
}

static inline uint32_t mulhi32(uint32_t a, uint32_t b)
{
    return (uint32_t)(((uint64_t)a * b) >> 32);
}

typedef struct {
    uint32_t a2; /* alpha^2 in Q16 (after the scaling shift) */
    int sh;      /* 0, 1, 2: Ix, Iy, P scaled by 2^-sh */
} coef_consts;

static int coef_setup(double alpha, coef_consts *c)
{
    if (!(alpha >= 0.1 && alpha <= 500))
        return RW_EINVAL;
    c->sh = alpha <= 128 ? 0 : (alpha <= 256 ? 1 : 2);
    double a = alpha / (double)(1 << c->sh);
    c->a2 = (uint32_t)(a * a * 65536.0 + 0.5);
    return RW_OK;
}

static inline int32_t rshr_sh(int32_t x, int sh)
{
    return sh ? (x + (1 << (sh - 1))) >> sh : x;
}

/* One pixel: derivatives already formed. Writes lane j of block b. */
static inline void coef_pixel(int32_t ix, int32_t iy, int32_t it, int32_t lu, int32_t lv,
                              const coef_consts *c, uint32_t a2, rw_hs_blk *b, int j)
{
    int32_t p = it;
    if (lu | lv)
        p = clamp32(it + ((ix * lu + iy * lv + 2048) >> 12), -65535, 65535);
    ix = rshr_sh(ix, c->sh);
    iy = rshr_sh(iy, c->sh);
    p = rshr_sh(p, c->sh);
    uint32_t ixx = (uint32_t)(ix * ix), iyy = (uint32_t)(iy * iy);
    int32_t ixy = ix * iy;
    uint32_t d = a2 + ixx + iyy; /* a2 <= c->a2: the bounds above hold */
    int n = clz32(d);
    uint64_t y = rw_recip_q30(d << n);
    /* Gxx, Gyy rounded up and |Gxy| down: the rank-1 matrix G = g g^T / D
     * stays positive semidefinite after rounding (Gxx Gyy >= Gxy^2), so the
     * iteration never expands along the edge direction, where G has its
     * zero eigenvalue (rounding to nearest can make it slightly negative,
     * and a flat-gradient region then drifts without bound): the products
     * are exact, Pxx Pyy = Pxy^2, so ceil(Pxx) ceil(Pyy) >= floor(Pxy)^2. */
    const uint64_t up47 = ((uint64_t)1 << 47) - 1;
    uint32_t gxx = (uint32_t)(((uint64_t)(ixx << n) * y + up47) >> 47);
    uint32_t gyy = (uint32_t)(((uint64_t)(iyy << n) * y + up47) >> 47);
    uint32_t axy = (uint32_t)(ixy < 0 ? -ixy : ixy);
    int32_t gxy = (int32_t)(((uint64_t)(axy << n) * y) >> 47);
    if (ixy < 0)
        gxy = -gxy;
    if (gxx > 32767)
        gxx = 32767;
    if (gyy > 32767)
        gyy = 32767;
    /* Cx = round(|Ix P| / D 2^27) saturated to K_MAX, without 64-bit
     * intermediates: |Ix| << (n/2) < 2^16 (Ix^2 <= D), |P| < 2^16, so
     * q = (|Ix| << (n >> 1)) |P| < 2^32, and Cx = (q y >> 32) 2^(ceil(n/2) - 3)
     * (the truncated low word weighs < 2^8 of 2^27 per px). */
    int e = ((n + 1) >> 1) - 3; /* -3 .. 8 */
    int epos = e > 0 ? e : 0, eneg = e < 0 ? -e : 0;
    uint32_t lim = (uint32_t)RW_HS_K_MAX >> epos, rnd = eneg ? 1u << (eneg - 1) : 0;
    uint32_t ap = (uint32_t)(p < 0 ? -p : p);
    uint32_t qx = ((uint32_t)(ix < 0 ? -ix : ix) << (n >> 1)) * ap;
    uint32_t qy = ((uint32_t)(iy < 0 ? -iy : iy) << (n >> 1)) * ap;
    uint32_t hx = (mulhi32(qx, (uint32_t)y) + rnd) >> eneg;
    uint32_t hy = (mulhi32(qy, (uint32_t)y) + rnd) >> eneg;
    int32_t cx = (int32_t)((hx < lim ? hx : lim) << epos);
    int32_t cy = (int32_t)((hy < lim ? hy : lim) << epos);
    int32_t scx = (ix < 0) != (p < 0) ? -cx : cx;
    int32_t scy = (iy < 0) != (p < 0) ? -cy : cy;
    int32_t ku = clamp32(lu * 32768 - scx, -RW_HS_K_MAX, RW_HS_K_MAX);
    int32_t kv = clamp32(lv * 32768 - scy, -RW_HS_K_MAX, RW_HS_K_MAX);
    b->cu[2 * j] = (int16_t)((int32_t)gxx - 32768);
    b->cu[2 * j + 1] = (int16_t)gxy;
    b->cv[2 * j] = (int16_t)gxy;
    b->cv[2 * j + 1] = (int16_t)((int32_t)gyy - 32768);
    b->ku[j] = ku;
    b->kv[j] = kv;
}

static void blk_neutral(rw_hs_blk *b, int j)
{
    b->cu[2 * j] = b->cu[2 * j + 1] = b->cv[2 * j] = b->cv[2 * j + 1] = 0;
    b->ku[j] = b->kv[j] = 0;
}

/* The rows one output row reads, with the middle rows copied into padded
 * buffers (one replicated pixel each side) so no kernel needs a clamp. */
typedef struct {
    const uint16_t *s0u, *s0d, *s1u, *s1d; /* rows y-1, y+1 (clamped) */
    const uint16_t *s0m, *s1m;             /* padded: index -1 .. w */
    const int16_t *lu, *lv;                /* pull of the base flow, Q12; NULL = 0 */
    const uint32_t *a2;                    /* per-pixel alpha^2; NULL = constant */
} coef_rows;

/* Pixels [x0, w) of a row, plain C; lanes of the last block past w neutral. */
static void coef_row_c(const coef_rows *r, int x0, int w, int bw, const coef_consts *c,
                       rw_hs_blk *blk)
{
    for (int x = x0; x < w; x++) {
        int32_t ix = r->s0m[x + 1] - r->s0m[x - 1] + r->s1m[x + 1] - r->s1m[x - 1];
        int32_t iy = r->s0d[x] - r->s0u[x] + r->s1d[x] - r->s1u[x];
        ix = (ix + 2) >> 2;
        iy = (iy + 2) >> 2;
        int32_t it = r->s1m[x] - r->s0m[x];
        int32_t lu = 0, lv = 0;
        if (r->lu) {
            lu = r->lu[x];
            lv = r->lv[x];
        }
        coef_pixel(ix, iy, it, lu, lv, c, r->a2 ? r->a2[x] : c->a2, &blk[x >> 3], x & 7);
    }
    for (int x = w; x < bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

#if RW_SIMD_X86
/* (a * b + r) >> 47 per uint32 lane (64-bit products, result < 2^32);
 * bodd = b >> 32 per 64-bit lane, r a 64-bit constant. */
RW_AVX2_FN static inline __m256i gain_q15(__m256i a, __m256i b, __m256i bodd, __m256i r)
{
    __m256i e = _mm256_add_epi64(_mm256_mul_epu32(a, b), r);
    __m256i o = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), bodd), r);
    return _mm256_blend_epi32(_mm256_srli_epi64(e, 47), _mm256_srli_epi64(o, 15), 0xAA);
}

/* clz of 8 uint32 lanes >= 2: the exponent of an exact int -> float
 * conversion (no floating-point arithmetic). x' = (d >> 1) & ~(d >> 25) keeps
 * the leading bit of d >> 1 and, when its 24 leading bits are all ones,
 * clears every bit below them, so the conversion never rounds up to the
 * next power of two: exponent = floor(log2(d >> 1)) = 30 - clz(d). */
RW_AVX2_FN static inline __m256i clz_avx2(__m256i d)
{
    __m256i x = _mm256_srli_epi32(d, 1);
    x = _mm256_andnot_si256(_mm256_srli_epi32(x, 24), x);
    __m256i e = _mm256_srli_epi32(_mm256_castps_si256(_mm256_cvtepi32_ps(x)), 23);
    return _mm256_sub_epi32(_mm256_set1_epi32(157), e);
}

RW_AVX2_FN static inline __m256i ld_u16(const uint16_t *p)
{
    return _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)p));
}

RW_AVX2_FN static inline __m256i ld_i16(const int16_t *p)
{
    return _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)p));
}

RW_AVX2_FN static inline __m256i clampv(__m256i x, int lo, int hi)
{
    return _mm256_min_epi32(_mm256_max_epi32(x, _mm256_set1_epi32(lo)), _mm256_set1_epi32(hi));
}

RW_AVX2_FN static inline __m256i rshr_sh_v(__m256i x, int sh)
{
    if (!sh)
        return x;
    return _mm256_srai_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(1 << (sh - 1))), sh);
}

#define LD(p) _mm256_load_si256((const __m256i *)(p))
#define ST(p, v) _mm256_store_si256((__m256i *)(p), v)

/* Pass 1 over a row: Ix, Iy, P (after the alpha scaling) as int32 into t. */
RW_AVX2_FN static void coef_pass1_avx2(const coef_rows *r, int nb, const coef_consts *c, int32_t *t)
{
    const __m256i two = _mm256_set1_epi32(2);
    int n8 = nb * 8;
    int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8;
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0m + x + 1), ld_u16(r->s0m + x - 1)),
                                      _mm256_sub_epi32(ld_u16(r->s1m + x + 1), ld_u16(r->s1m + x - 1)));
        __m256i iy = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0d + x), ld_u16(r->s0u + x)),
                                      _mm256_sub_epi32(ld_u16(r->s1d + x), ld_u16(r->s1u + x)));
        ix = _mm256_srai_epi32(_mm256_add_epi32(ix, two), 2);
        iy = _mm256_srai_epi32(_mm256_add_epi32(iy, two), 2);
        __m256i p = _mm256_sub_epi32(ld_u16(r->s1m + x), ld_u16(r->s0m + x));
        ST(tix + x, rshr_sh_v(ix, c->sh));
        ST(tiy + x, rshr_sh_v(iy, c->sh));
        ST(tp + x, rshr_sh_v(p, c->sh));
    }
}

/* Pass 1 with a base flow: also its pull Lu, Lv into t (rows 3, 4), P
 * linearised. */
RW_AVX2_FN static void coef_pass1_base_avx2(const coef_rows *r, int nb, const coef_consts *c,
                                         int32_t *t)
{
    const __m256i two = _mm256_set1_epi32(2), r12 = _mm256_set1_epi32(2048);
    const __m256i z = _mm256_setzero_si256();
    int n8 = nb * 8;
    int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8, *tlu = t + 3 * n8, *tlv = t + 4 * n8;
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0m + x + 1), ld_u16(r->s0m + x - 1)),
                                      _mm256_sub_epi32(ld_u16(r->s1m + x + 1), ld_u16(r->s1m + x - 1)));
        __m256i iy = _mm256_add_epi32(_mm256_sub_epi32(ld_u16(r->s0d + x), ld_u16(r->s0u + x)),
                                      _mm256_sub_epi32(ld_u16(r->s1d + x), ld_u16(r->s1u + x)));
        ix = _mm256_srai_epi32(_mm256_add_epi32(ix, two), 2);
        iy = _mm256_srai_epi32(_mm256_add_epi32(iy, two), 2);
        __m256i p = _mm256_sub_epi32(ld_u16(r->s1m + x), ld_u16(r->s0m + x));
        __m256i lu = ld_i16(r->lu + x), lv = ld_i16(r->lv + x);
        /* P = It + (Ix Lu + Iy Lv + 2048) >> 12, saturated, where Lu or Lv != 0 */
        __m256i q = _mm256_add_epi32(_mm256_mullo_epi32(ix, lu), _mm256_mullo_epi32(iy, lv));
        q = _mm256_srai_epi32(_mm256_add_epi32(q, r12), 12);
        __m256i none = _mm256_cmpeq_epi32(_mm256_or_si256(lu, lv), z);
        p = _mm256_blendv_epi8(clampv(_mm256_add_epi32(p, q), -65535, 65535), p, none);
        ST(tix + x, rshr_sh_v(ix, c->sh));
        ST(tiy + x, rshr_sh_v(iy, c->sh));
        ST(tp + x, rshr_sh_v(p, c->sh));
        ST(tlu + x, lu);
        ST(tlv + x, lv);
    }
}

/* Pass 2: D, its normalisation n and reciprocal y, into t (rows 5, 6). */
RW_AVX2_FN static void coef_pass2_avx2(int32_t *t, int nb, const coef_consts *c,
                                    const uint32_t *a2px)
{
    int n8 = nb * 8;
    const int32_t *tix = t, *tiy = t + n8;
    int32_t *tn = t + 5 * n8, *ty = t + 6 * n8;
    __m256i a2 = _mm256_set1_epi32((int)c->a2);
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        if (a2px)
            a2 = _mm256_loadu_si256((const __m256i *)(a2px + x));
        __m256i ix = LD(tix + x), iy = LD(tiy + x);
        __m256i d = _mm256_add_epi32(a2, _mm256_add_epi32(_mm256_mullo_epi32(ix, ix),
                                                          _mm256_mullo_epi32(iy, iy)));
        __m256i n = clz_avx2(d);
        ST(tn + x, n);
        ST(ty + x, rw_recip_q30_avx2(_mm256_sllv_epi32(d, n)));
    }
}

/* Pass 3: the gains and the constant terms, into the blocks. */
RW_AVX2_FN static void coef_pass3_avx2(const int32_t *t, int nb, int base, rw_hs_blk *blk)
{
    int n8 = nb * 8;
    const int32_t *tix = t, *tiy = t + n8, *tp = t + 2 * n8, *tlu = t + 3 * n8, *tlv = t + 4 * n8;
    const int32_t *tn = t + 5 * n8, *ty = t + 6 * n8;
    const __m256i c32768 = _mm256_set1_epi32(32768), m16 = _mm256_set1_epi32(0xFFFF);
    const __m256i g32767 = _mm256_set1_epi32(32767), one = _mm256_set1_epi32(1);
    const __m256i three = _mm256_set1_epi32(3);
    const __m256i kmax = _mm256_set1_epi32(RW_HS_K_MAX), kmin = _mm256_set1_epi32(-RW_HS_K_MAX);
    const __m256i z = _mm256_setzero_si256();
    for (int b = 0; b < nb; b++) {
        int x = 8 * b;
        __m256i ix = LD(tix + x), iy = LD(tiy + x), p = LD(tp + x);
        __m256i n = LD(tn + x), y = LD(ty + x);
        __m256i ixx = _mm256_mullo_epi32(ix, ix), iyy = _mm256_mullo_epi32(iy, iy);
        __m256i ixy = _mm256_mullo_epi32(ix, iy);
        __m256i yodd = _mm256_srli_epi64(y, 32);
        const __m256i up47 = _mm256_set1_epi64x(((long long)1 << 47) - 1);
        __m256i gxx = _mm256_min_epu32(gain_q15(_mm256_sllv_epi32(ixx, n), y, yodd, up47), g32767);
        __m256i gyy = _mm256_min_epu32(gain_q15(_mm256_sllv_epi32(iyy, n), y, yodd, up47), g32767);
        __m256i gxy = _mm256_sign_epi32(
            gain_q15(_mm256_sllv_epi32(_mm256_abs_epi32(ixy), n), y, yodd, z), ixy);
        /* Cx, Cy (see coef_pixel) */
        __m256i e = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_add_epi32(n, one), 1), three);
        __m256i epos = _mm256_max_epi32(e, z), eneg = _mm256_max_epi32(_mm256_sub_epi32(z, e), z);
        __m256i lim = _mm256_srlv_epi32(kmax, epos);
        __m256i rnd = _mm256_sllv_epi32(one, _mm256_sub_epi32(eneg, one));
        __m256i nh = _mm256_srli_epi32(n, 1), ap = _mm256_abs_epi32(p);
        __m256i qx = _mm256_mullo_epi32(_mm256_sllv_epi32(_mm256_abs_epi32(ix), nh), ap);
        __m256i qy = _mm256_mullo_epi32(_mm256_sllv_epi32(_mm256_abs_epi32(iy), nh), ap);
        __m256i hx = _mm256_srlv_epi32(_mm256_add_epi32(rw_mulhi_u32_avx2(qx, y), rnd), eneg);
        __m256i hy = _mm256_srlv_epi32(_mm256_add_epi32(rw_mulhi_u32_avx2(qy, y), rnd), eneg);
        __m256i cx = _mm256_sllv_epi32(_mm256_min_epu32(hx, lim), epos);
        __m256i cy = _mm256_sllv_epi32(_mm256_min_epu32(hy, lim), epos);
        cx = _mm256_sign_epi32(_mm256_sign_epi32(cx, ix), p);
        cy = _mm256_sign_epi32(_mm256_sign_epi32(cy, iy), p);
        __m256i ku, kv;
        if (base) {
            ku = _mm256_sub_epi32(_mm256_slli_epi32(LD(tlu + x), 15), cx);
            kv = _mm256_sub_epi32(_mm256_slli_epi32(LD(tlv + x), 15), cy);
            ku = _mm256_min_epi32(_mm256_max_epi32(ku, kmin), kmax);
            kv = _mm256_min_epi32(_mm256_max_epi32(kv, kmin), kmax);
        } else {
            ku = _mm256_sub_epi32(z, cx);
            kv = _mm256_sub_epi32(z, cy);
        }
        __m256i cu = _mm256_or_si256(_mm256_slli_epi32(gxy, 16),
                                     _mm256_and_si256(_mm256_sub_epi32(gxx, c32768), m16));
        __m256i cv = _mm256_or_si256(_mm256_slli_epi32(_mm256_sub_epi32(gyy, c32768), 16),
                                     _mm256_and_si256(gxy, m16));
        rw_hs_blk *o = &blk[b];
        ST(o->cu, cu);
        ST(o->cv, cv);
        ST(o->ku, ku);
        ST(o->kv, kv);
    }
}

/* Full blocks of a row (the caller finishes the tail in C). Returns the
 * first pixel not done. */
RW_AVX2_FN static int coef_row_avx2(const coef_rows *r, int w, const coef_consts *c, rw_hs_blk *blk,
                                 int32_t *t)
{
    int nb = w / 8;
    if (r->lu)
        coef_pass1_base_avx2(r, nb, c, t);
    else
        coef_pass1_avx2(r, nb, c, t);
    coef_pass2_avx2(t, nb, c, r->a2);
    coef_pass3_avx2(t, nb, r->lu != NULL, blk);
    return nb * 8;
}
#undef LD
#undef ST
#endif

/* ---- tensor coefficients (HOR-LK's window, gradient constancy) ---------
 *
 * With a data tensor J (HOR-LK: means over the window; gradient constancy:
 * the pixel's, below) and c = alpha_eff^2, the point solve is
 * (J + cI) du = c (ut + L) - J L - b, so
 *   du' = (I - M) ut + K,  M = (J + cI)^-1 J,  K = A L - (J + cI)^-1 b,
 *   A = I - M = c (J + cI)^-1:  A11 = c (Jyy + c) / det, A22 = c (Jxx + c) / det,
 *   A12 = -c Jxy / det, det = (Jxx + c)(Jyy + c) - Jxy^2.
 * A is rounded down in Q30 and M = I - A stored as the rank-1 case stores G
 * (M11, M22 rounded up, |M12| down, so that M stays positive semidefinite).
 * All per pixel in int64 after a shift that brings every entry below 2^29;
 * the ratios are division-free and share one reciprocal of det (normalised
 * mantissas and rw_recip_q30 with a third Newton step). */

/* One pixel's coefficients from its tensor (J in Q14, b = (Jxt, Jyt) in
 * Q14 grey^2/px), c = alpha_eff^2 in Q14 and the pull (lu, lv) Q12: lane j
 * of block b. */
static RW_ALWAYS_INLINE void tensor_px(int64_t jxx, int64_t jxy, int64_t jyy, int64_t bx,
                                       int64_t by, int64_t c, int64_t lu, int64_t lvv, rw_hs_blk *b,
                                       int j)
{
    /* bring every entry below 2^29 (so that, with the 2 added below, the
     * sums Jxx + c and Jyy + c stay below 2^31: int32 factors) */
    int64_t big = jxx | jyy | (jxy < 0 ? -jxy : jxy) | c | (bx < 0 ? -bx : bx) |
                  (by < 0 ? -by : by);
    int sh = big >> 29 ? 64 - rw_clz64((uint64_t)big) - 29 : 0;
    /* the signed entries by their size, so that none grows (a floor of a
     * negative jxy would, and could make det <= 0 with a small c) */
    jxx >>= sh, jyy >>= sh, c >>= sh;
    jxy = jxy < 0 ? -((-jxy) >> sh) : jxy >> sh;
    bx = bx < 0 ? -((-bx) >> sh) : bx >> sh;
    by = by < 0 ? -((-by) >> sh) : by >> sh;
    /* each entry of J lost less than one unit to the shift: 2 more on the
     * diagonal keep J >= 0 (so 0 <= M <= I, which the iteration's bounds
     * need) */
    if (sh > 0)
        jxx += 2, jyy += 2;
    if (c < 1)
        c = 1;
    int64_t det = (jxx + c) * (jyy + c) - jxy * jxy; /* > 0: J >= 0, c > 0 */
    if (det < 1)
        det = 1; /* never, with J >= 0 (the callers' margins); a guard */
    /* A = c (J + cI)^-1 in Q30 (rounded down; A <= I as J >= 0) and
     * M = I - A from it: M11, M22 rounded up, |M12| down, as stored */
    rw_ratio_den rd;
    rw_ratio_prep((uint64_t)det, &rd);
    int64_t axy = jxy < 0 ? -jxy : jxy;
    int64_t a11 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * (jyy + c)), 30, (uint64_t)1 << 30, 0);
    int64_t a22 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * (jxx + c)), 30, (uint64_t)1 << 30, 0);
    int64_t a12 = (int64_t)rw_ratio_of(&rd, (uint64_t)(c * axy), 30, (uint64_t)1 << 30, 0);
    int64_t m11 = 32768 - (a11 >> 15), m22 = 32768 - (a22 >> 15), m12 = a12 >> 15;
    m11 = m11 > 32767 ? 32767 : m11;
    m22 = m22 > 32767 ? 32767 : m22;
    m12 = m12 > 16384 ? 16384 : m12;
    if (jxy < 0)
        m12 = -m12;
    if (jxy > 0)
        a12 = -a12;
    int64_t klu = (a11 * lu + a12 * lvv) >> 15, klv = (a12 * lu + a22 * lvv) >> 15;
    /* (J + cI)^-1 b in Q27 (b is in the units of J: px after the ratio) */
    int64_t nu = (jyy + c) * bx - jxy * by, nv = (jxx + c) * by - jxy * bx;
    int64_t ku = (int64_t)rw_ratio_of(&rd, (uint64_t)(nu < 0 ? -nu : nu), 27, (uint64_t)RW_HS_K_MAX, 0);
    int64_t kv = (int64_t)rw_ratio_of(&rd, (uint64_t)(nv < 0 ? -nv : nv), 27, (uint64_t)RW_HS_K_MAX, 0);
    if (nu < 0)
        ku = -ku;
    if (nv < 0)
        kv = -kv;
    ku = klu - ku;
    kv = klv - kv;
    b->cu[2 * j] = (int16_t)((int32_t)m11 - 32768);
    b->cu[2 * j + 1] = (int16_t)m12;
    b->cv[2 * j] = (int16_t)m12;
    b->cv[2 * j + 1] = (int16_t)((int32_t)m22 - 32768);
    b->ku[j] = (int32_t)(ku > RW_HS_K_MAX ? RW_HS_K_MAX : (ku < -RW_HS_K_MAX ? -RW_HS_K_MAX : ku));
    b->kv[j] = (int32_t)(kv > RW_HS_K_MAX ? RW_HS_K_MAX : (kv < -RW_HS_K_MAX ? -RW_HS_K_MAX : kv));
}

static RW_ALWAYS_INLINE void tensor_row_body(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w;
    size_t o = (size_t)y * w;
    /* c in Q14: alpha_eff^2 2^14 (s->a2 is Q16 after the shift sh) */
    const int64_t c0 = ((int64_t)s->a2 << (2 * s->sh)) >> 2;
    for (int x = 0; x < w; x++) {
        int64_t lu = lv->lu ? lv->lu[o + x] : 0, lvv = lv->lu ? lv->lv[o + x] : 0;
        tensor_px(lv->jxx[o + x], lv->jxy[o + x], lv->jyy[o + x], lv->jxt[o + x], lv->jyt[o + x],
                  c0, lu, lvv, &blk[x >> 3], x & 7);
    }
    for (int x = w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

/* ---- gradient constancy (rw_hs_level.grad) ------------------------------
 *
 * The data term of pixel (x, y), both frames' derivatives averaged as the
 * Horn-Schunck one averages them (the Hessian H and the gradient's temporal
 * difference (Ixt, Iyt) from central differences, frames clamped):
 *   bright (g . d + It)^2 + grad n |H d + (Ixt, Iyt)|^2,
 *   n = zeta^2 / (Ixx^2 + 2 Ixy^2 + Iyy^2 + zeta^2)
 * (d the increment, g = (Ix, Iy)), i.e. the tensor
 *   J = bright g g^T + grad n H^T H,  b = bright It g + grad n H^T (Ixt, Iyt),
 * solved per pixel as the windowed tensor is (tensor_px). Formats: Ix, Iy,
 * It as the Horn-Schunck kernel forms them (Q8: grey/px, grey); the Hessian
 * and (Ixt, Iyt) exact in Q11 (2^11 per grey/px^2, |.| < 2^21), their
 * products exact in int64 (< 2^43) and rounded to Q14; n in Q16 (ratio64);
 * bright, grad in Q12 (s->gc_wb, s->gc_wg). Rounding each entry of J to
 * nearest leaves it off by at most e = wn / 2^17 + 1 units of Q14 (the
 * product's rounding to Q14 times wn = n grad in Q16, the two roundings
 * after it), so it can be indefinite by up to 2e: 2 + ceil(wn / 2^16) is
 * added to both diagonal entries (at most 102 units, 0.006 (grey/px)^2,
 * far below any real texture). (It was 2, which small alpha and strong
 * gradient weights showed to be too little: det <= 0.)
 * M = (J + cI)^-1 J then has 0 <= M <= I, for which |1 - M11| + |M12| is at
 * most 1.21: within the 1.25 the first-order kernels' bounds assume (the
 * rank-1 G's maximum), so Jacobi and SOR run on it unchanged. */
static RW_ALWAYS_INLINE int64_t rnd_shr(int64_t x, int sh)
{
    return (x + ((int64_t)1 << (sh - 1))) >> sh;
}

/* Pixels [x0, x1) of row y (the callers fill the lanes past w). */
static RW_ALWAYS_INLINE void gc_px_range(const rw_hs_solver *s, int y, rw_hs_blk *blk, int x0, int x1)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w, h = s->h;
    size_t o = (size_t)y * w;
    const int64_t c0 = ((int64_t)s->a2 << (2 * s->sh)) >> 2;
    const int64_t wb = s->gc_wb, wg = s->gc_wg, z2 = s->gc_z2;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *a0 = lv->s0 + (size_t)yu * w, *a1 = lv->s0 + o, *a2 = lv->s0 + (size_t)yd * w;
    const uint16_t *b0 = lv->s1 + (size_t)yu * w, *b1 = lv->s1 + o, *b2 = lv->s1 + (size_t)yd * w;
    for (int x = x0; x < x1; x++) {
        int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
        int32_t dxa = a1[xr] - a1[xl], dxb = b1[xr] - b1[xl];
        int32_t dya = a2[x] - a0[x], dyb = b2[x] - b0[x];
        int64_t ix = (dxa + dxb + 2) >> 2, iy = (dya + dyb + 2) >> 2, it = b1[x] - a1[x];
        int64_t hxx = 4 * ((int64_t)a1[xr] - 2 * a1[x] + a1[xl] + b1[xr] - 2 * b1[x] + b1[xl]);
        int64_t hyy = 4 * ((int64_t)a2[x] - 2 * a1[x] + a0[x] + b2[x] - 2 * b1[x] + b0[x]);
        int64_t hxy = (int64_t)a2[xr] - a2[xl] - a0[xr] + a0[xl] + b2[xr] - b2[xl] - b0[xr] + b0[xl];
        int64_t xt = 4 * (int64_t)(dxb - dxa), yt = 4 * (int64_t)(dyb - dya);
        /* n grad in Q16 (n <= 1, grad <= 100: < 2^23) */
        uint64_t nz = rw_ratio64((uint64_t)z2, (uint64_t)(hxx * hxx + 2 * hxy * hxy + hyy * hyy + z2),
                                    16, 65536, 0);
        int64_t wn = (int64_t)(nz * (uint64_t)wg) >> 12;
        /* Q22 products -> Q14 (< 2^35), times wn (Q16) -> Q14 */
        /* each entry off by at most e = wn / 2^17 + 1 units (its two
         * roundings and the brightness one): J + 2e I >= 0 */
        int64_t marg = 2 + ((wn + 65535) >> 16);
        int64_t jxx = rnd_shr(rnd_shr(hxx * hxx + hxy * hxy, 8) * wn, 16) + rnd_shr(ix * ix * wb, 14) + marg;
        int64_t jxy = rnd_shr(rnd_shr(hxx * hxy + hxy * hyy, 8) * wn, 16) + rnd_shr(ix * iy * wb, 14);
        int64_t jyy = rnd_shr(rnd_shr(hxy * hxy + hyy * hyy, 8) * wn, 16) + rnd_shr(iy * iy * wb, 14) + marg;
        int64_t bx = rnd_shr(rnd_shr(hxx * xt + hxy * yt, 8) * wn, 16) + rnd_shr(ix * it * wb, 14);
        int64_t by = rnd_shr(rnd_shr(hxy * xt + hyy * yt, 8) * wn, 16) + rnd_shr(iy * it * wb, 14);
        int64_t c = lv->fw ? (c0 * lv->fw[o + x] + 16384) >> 15 : c0;
        int64_t lu = lv->lu ? lv->lu[o + x] : 0, lvv = lv->lu ? lv->lv[o + x] : 0;
        tensor_px(jxx, jxy, jyy, bx, by, c, lu, lvv, &blk[x >> 3], x & 7);
    }
}

static void gc_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    gc_px_range(s, y, blk, 0, s->w);
    for (int x = s->w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}

#if RW_SIMD_X86
/* ---- gradient constancy in AVX2: the same bits, 4 pixels in int64 lanes -
 * Every step of gc_px_range and tensor_px, in the same order and formats:
 * products by pmuldq/pmuludq where both factors fit 32 bits (the bounds in
 * the comments above), a 35 x 24-bit one from two of them; arithmetic
 * shifts of int64 lanes by constants as logical shifts of x + 2^63 less
 * 2^63 >> n, by per-lane counts on the sizes (as the C does them); the
 * leading bit of an int64 (> 0) from the exponent of an exact double
 * conversion (v | 2^52 as a double, less 2^52; values >= 2^52 shifted right
 * by 12 first); both branches of ratio_of computed and selected. */
#define V64 __m256i
RW_AVX2_FN static inline V64 srai64(V64 x, int n) /* n constant, 1..63 */
{
    const V64 b = _mm256_set1_epi64x((long long)0x8000000000000000ull);
    return _mm256_sub_epi64(_mm256_srli_epi64(_mm256_xor_si256(x, b), n),
                            _mm256_set1_epi64x((long long)(0x8000000000000000ull >> n)));
}

RW_AVX2_FN static inline V64 rnd_shr_v(V64 x, int sh) /* rnd_shr */
{
    return srai64(_mm256_add_epi64(x, _mm256_set1_epi64x((long long)1 << (sh - 1))), sh);
}

RW_AVX2_FN static inline V64 abs64(V64 x)
{
    V64 neg = _mm256_cmpgt_epi64(_mm256_setzero_si256(), x);
    return _mm256_sub_epi64(_mm256_xor_si256(x, neg), neg);
}

RW_AVX2_FN static inline V64 neg_if(V64 x, V64 mask) /* mask ? -x : x */
{
    return _mm256_sub_epi64(_mm256_xor_si256(x, mask), mask);
}

RW_AVX2_FN static inline V64 min64(V64 a, V64 b)
{
    return _mm256_blendv_epi8(a, b, _mm256_cmpgt_epi64(a, b));
}

RW_AVX2_FN static inline V64 max64(V64 a, V64 b)
{
    return _mm256_blendv_epi8(a, b, _mm256_cmpgt_epi64(b, a));
}

/* floor(log2 x) of 0 < x < 2^63 */
RW_AVX2_FN static inline V64 lg64(V64 x)
{
    const V64 magic = _mm256_set1_epi64x(0x4330000000000000ll);
    V64 big = _mm256_cmpgt_epi64(x, _mm256_set1_epi64x(((long long)1 << 52) - 1));
    V64 v = _mm256_blendv_epi8(x, _mm256_srli_epi64(x, 12), big);
    __m256d d = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(v, magic)),
                              _mm256_castsi256_pd(magic));
    V64 e = _mm256_sub_epi64(_mm256_srli_epi64(_mm256_castpd_si256(d), 52), _mm256_set1_epi64x(1023));
    return _mm256_add_epi64(e, _mm256_and_si256(big, _mm256_set1_epi64x(12)));
}

/* (a * b) for a signed int64 |a| < 2^62 / b and 0 <= b < 2^31 */
RW_AVX2_FN static inline V64 mul64x32(V64 a, V64 b)
{
    V64 lo = _mm256_mul_epu32(a, b);
    V64 hi = _mm256_mul_epi32(_mm256_srli_epi64(a, 32), b);
    return _mm256_add_epi64(lo, _mm256_slli_epi64(hi, 32));
}

/* mant32: the 32-bit mantissa of x > 0 and its exponent e (x ~ m 2^(e - 31)) */
RW_AVX2_FN static inline V64 mant32_v(V64 x, V64 *e)
{
    *e = lg64(x);
    return _mm256_srli_epi64(_mm256_sllv_epi64(x, _mm256_sub_epi64(_mm256_set1_epi64x(63), *e)), 32);
}

/* ratio_prep: y (~ 2^62 / mantissa) and the exponent ed */
RW_AVX2_FN static inline void ratio_prep_v(V64 d, V64 *y, V64 *ed)
{
    const V64 lo32 = _mm256_set1_epi64x(0xFFFFFFFFll);
    V64 e;
    V64 md = mant32_v(d, &e);
    V64 r = _mm256_and_si256(rw_recip_q30_avx2(md), lo32);
    V64 e1 = _mm256_sub_epi64(_mm256_set1_epi64x((long long)1 << 31),
                              _mm256_srli_epi64(_mm256_mul_epu32(md, r), 32));
    *y = _mm256_srli_epi64(_mm256_mul_epu32(r, e1), 30);
    *ed = e;
}

/* ratio_of, mode 0 (rounded down): n 2^q / d, n >= 0, saturated to lim */
RW_AVX2_FN static inline V64 ratio_of_v(V64 y, V64 ed, V64 n, int q, long long lim)
{
    const V64 z = _mm256_setzero_si256(), vl = _mm256_set1_epi64x(lim);
    V64 zero = _mm256_cmpeq_epi64(n, z);
    V64 nn = _mm256_or_si256(n, _mm256_and_si256(zero, _mm256_set1_epi64x(1))); /* lg of 1, unused */
    V64 en;
    V64 mn = mant32_v(nn, &en);
    V64 p = _mm256_mul_epu32(mn, y);
    V64 sh = _mm256_sub_epi64(_mm256_add_epi64(en, _mm256_set1_epi64x(q - 62)), ed);
    V64 pos = _mm256_cmpgt_epi64(sh, _mm256_set1_epi64x(-1));
    V64 shp = _mm256_and_si256(sh, pos), shn = _mm256_andnot_si256(pos, _mm256_sub_epi64(z, sh));
    V64 over = _mm256_or_si256(_mm256_cmpgt_epi64(sh, _mm256_set1_epi64x(61)),
                               _mm256_cmpgt_epi64(p, _mm256_srlv_epi64(vl, shp)));
    V64 up = _mm256_blendv_epi8(_mm256_sllv_epi64(p, shp), vl, over);
    V64 dn = min64(_mm256_srlv_epi64(p, shn), vl);
    return _mm256_andnot_si256(zero, _mm256_blendv_epi8(dn, up, pos));
}

/* tensor_px for 4 pixels: M11, M12, M22 (int16 values) and Ku, Kv */
RW_AVX2_FN static inline void tensor4_avx2(V64 jxx, V64 jxy, V64 jyy, V64 bx, V64 by, V64 c, V64 lu,
                                        V64 lvv, V64 out[5])
{
    const V64 z = _mm256_setzero_si256(), one = _mm256_set1_epi64x(1);
    V64 big = _mm256_or_si256(_mm256_or_si256(jxx, jyy), _mm256_or_si256(abs64(jxy), c));
    big = _mm256_or_si256(big, _mm256_or_si256(abs64(bx), abs64(by)));
    V64 sh = max64(_mm256_sub_epi64(lg64(big), _mm256_set1_epi64x(28)), z);
    V64 two2 = _mm256_andnot_si256(_mm256_cmpeq_epi64(sh, z), _mm256_set1_epi64x(2));
    jxx = _mm256_add_epi64(_mm256_srlv_epi64(jxx, sh), two2);
    jyy = _mm256_add_epi64(_mm256_srlv_epi64(jyy, sh), two2);
    c = _mm256_srlv_epi64(c, sh);
    jxy = neg_if(_mm256_srlv_epi64(abs64(jxy), sh), _mm256_cmpgt_epi64(z, jxy));
    bx = neg_if(_mm256_srlv_epi64(abs64(bx), sh), _mm256_cmpgt_epi64(z, bx));
    by = neg_if(_mm256_srlv_epi64(abs64(by), sh), _mm256_cmpgt_epi64(z, by));
    c = max64(c, one);
    V64 jxc = _mm256_add_epi64(jxx, c), jyc = _mm256_add_epi64(jyy, c);
    V64 det = max64(_mm256_sub_epi64(_mm256_mul_epu32(jxc, jyc), _mm256_mul_epi32(jxy, jxy)), one);
    V64 y, ed;
    ratio_prep_v(det, &y, &ed);
    V64 axy = abs64(jxy);
    const long long l30 = (long long)1 << 30;
    V64 a11 = ratio_of_v(y, ed, _mm256_mul_epu32(c, jyc), 30, l30);
    V64 a22 = ratio_of_v(y, ed, _mm256_mul_epu32(c, jxc), 30, l30);
    V64 a12 = ratio_of_v(y, ed, _mm256_mul_epu32(c, axy), 30, l30);
    const V64 k32768 = _mm256_set1_epi64x(32768);
    V64 m11 = min64(_mm256_sub_epi64(k32768, _mm256_srli_epi64(a11, 15)), _mm256_set1_epi64x(32767));
    V64 m22 = min64(_mm256_sub_epi64(k32768, _mm256_srli_epi64(a22, 15)), _mm256_set1_epi64x(32767));
    V64 m12 = min64(_mm256_srli_epi64(a12, 15), _mm256_set1_epi64x(16384));
    V64 jneg = _mm256_cmpgt_epi64(z, jxy), jpos = _mm256_cmpgt_epi64(jxy, z);
    m12 = neg_if(m12, jneg);
    a12 = neg_if(a12, jpos);
    V64 klu = srai64(_mm256_add_epi64(_mm256_mul_epi32(a11, lu), _mm256_mul_epi32(a12, lvv)), 15);
    V64 klv = srai64(_mm256_add_epi64(_mm256_mul_epi32(a12, lu), _mm256_mul_epi32(a22, lvv)), 15);
    V64 nu = _mm256_sub_epi64(_mm256_mul_epi32(jyc, bx), _mm256_mul_epi32(jxy, by));
    V64 nv = _mm256_sub_epi64(_mm256_mul_epi32(jxc, by), _mm256_mul_epi32(jxy, bx));
    V64 nuneg = _mm256_cmpgt_epi64(z, nu), nvneg = _mm256_cmpgt_epi64(z, nv);
    V64 ku = neg_if(ratio_of_v(y, ed, abs64(nu), 27, RW_HS_K_MAX), nuneg);
    V64 kv = neg_if(ratio_of_v(y, ed, abs64(nv), 27, RW_HS_K_MAX), nvneg);
    const V64 kmax = _mm256_set1_epi64x(RW_HS_K_MAX), kmin = _mm256_set1_epi64x(-RW_HS_K_MAX);
    out[0] = m11;
    out[1] = m12;
    out[2] = m22;
    out[3] = min64(max64(_mm256_sub_epi64(klu, ku), kmin), kmax);
    out[4] = min64(max64(_mm256_sub_epi64(klv, kv), kmin), kmax);
}

/* The low 32 bits of the int64 lanes of a and b: 8 int32, a's first. */
RW_AVX2_FN static inline __m256i pack64_avx2(V64 a, V64 b)
{
    const __m256i sel = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    return _mm256_permute2x128_si256(_mm256_permutevar8x32_epi32(a, sel),
                                     _mm256_permutevar8x32_epi32(b, sel), 0x20);
}

RW_AVX2_FN static inline V64 lo64(__m256i v) /* int32 lanes 0-3 -> int64 */
{
    return _mm256_cvtepi32_epi64(_mm256_castsi256_si128(v));
}

RW_AVX2_FN static inline V64 hi64(__m256i v) /* int32 lanes 4-7 -> int64 */
{
    return _mm256_cvtepi32_epi64(_mm256_extracti128_si256(v, 1));
}

#define HALF64(v) (half ? hi64(v) : lo64(v))

RW_AVX2_FN static inline __m256i ldu16_32(const uint16_t *p)
{
    return _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)p));
}

/* Block b (pixels 8b .. 8b + 7, all with both horizontal neighbours). */
RW_AVX2_FN static void gc_block_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk, int b,
                                  const uint16_t *const *rw, V64 c0, V64 wb, V64 wg, V64 z2)
{
    const rw_hs_level *lv = &s->lv;
    int x = 8 * b;
    size_t o = (size_t)y * s->w;
    const uint16_t *a0 = rw[0], *a1 = rw[1], *a2 = rw[2], *b0 = rw[3], *b1 = rw[4], *b2 = rw[5];
    __m256i a1l = ldu16_32(a1 + x - 1), a1c = ldu16_32(a1 + x), a1r = ldu16_32(a1 + x + 1);
    __m256i b1l = ldu16_32(b1 + x - 1), b1c = ldu16_32(b1 + x), b1r = ldu16_32(b1 + x + 1);
    __m256i a0l = ldu16_32(a0 + x - 1), a0c = ldu16_32(a0 + x), a0r = ldu16_32(a0 + x + 1);
    __m256i a2l = ldu16_32(a2 + x - 1), a2c = ldu16_32(a2 + x), a2r = ldu16_32(a2 + x + 1);
    __m256i b0l = ldu16_32(b0 + x - 1), b0c = ldu16_32(b0 + x), b0r = ldu16_32(b0 + x + 1);
    __m256i b2l = ldu16_32(b2 + x - 1), b2c = ldu16_32(b2 + x), b2r = ldu16_32(b2 + x + 1);
    const __m256i two = _mm256_set1_epi32(2);
    __m256i dxa = _mm256_sub_epi32(a1r, a1l), dxb = _mm256_sub_epi32(b1r, b1l);
    __m256i dya = _mm256_sub_epi32(a2c, a0c), dyb = _mm256_sub_epi32(b2c, b0c);
    __m256i ix = _mm256_srai_epi32(_mm256_add_epi32(_mm256_add_epi32(dxa, dxb), two), 2);
    __m256i iy = _mm256_srai_epi32(_mm256_add_epi32(_mm256_add_epi32(dya, dyb), two), 2);
    __m256i it = _mm256_sub_epi32(b1c, a1c);
    __m256i hxx = _mm256_slli_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_add_epi32(a1r, a1l), _mm256_slli_epi32(a1c, 1)),
                         _mm256_sub_epi32(_mm256_add_epi32(b1r, b1l), _mm256_slli_epi32(b1c, 1))),
        2);
    __m256i hyy = _mm256_slli_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_add_epi32(a2c, a0c), _mm256_slli_epi32(a1c, 1)),
                         _mm256_sub_epi32(_mm256_add_epi32(b2c, b0c), _mm256_slli_epi32(b1c, 1))),
        2);
    __m256i hxy = _mm256_add_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(a2r, a2l), _mm256_sub_epi32(a0l, a0r)),
        _mm256_add_epi32(_mm256_sub_epi32(b2r, b2l), _mm256_sub_epi32(b0l, b0r)));
    __m256i xt = _mm256_slli_epi32(_mm256_sub_epi32(dxb, dxa), 2);
    __m256i yt = _mm256_slli_epi32(_mm256_sub_epi32(dyb, dya), 2);
    /* |ix|, |iy| < 2^15, |it| < 2^16: the products fit int32 */
    __m256i pxx = _mm256_mullo_epi32(ix, ix), pxy = _mm256_mullo_epi32(ix, iy);
    __m256i pyy = _mm256_mullo_epi32(iy, iy), pxt = _mm256_mullo_epi32(ix, it);
    __m256i pyt = _mm256_mullo_epi32(iy, it);
    __m256i fw = lv->fw ? ldu16_32(lv->fw + o + x) : _mm256_setzero_si256();
    __m256i lu = lv->lu ? _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(lv->lu + o + x)))
                        : _mm256_setzero_si256();
    __m256i lvv = lv->lu ? _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(lv->lv + o + x)))
                         : _mm256_setzero_si256();
    V64 res[2][5];
    for (int half = 0; half < 2; half++) {
        V64 Hxx = HALF64(hxx), Hyy = HALF64(hyy), Hxy = HALF64(hxy), Xt = HALF64(xt), Yt = HALF64(yt);
        V64 den = _mm256_add_epi64(
            _mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxx), _mm256_slli_epi64(_mm256_mul_epi32(Hxy, Hxy), 1)),
            _mm256_add_epi64(_mm256_mul_epi32(Hyy, Hyy), z2));
        V64 ry, red;
        ratio_prep_v(den, &ry, &red);
        V64 nz = ratio_of_v(ry, red, z2, 16, 65536);
        V64 wn = _mm256_srli_epi64(_mm256_mul_epu32(nz, wg), 12);
        V64 t[5] = {
            _mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxx), _mm256_mul_epi32(Hxy, Hxy)),
            _mm256_add_epi64(_mm256_mul_epi32(Hxx, Hxy), _mm256_mul_epi32(Hxy, Hyy)),
            _mm256_add_epi64(_mm256_mul_epi32(Hxy, Hxy), _mm256_mul_epi32(Hyy, Hyy)),
            _mm256_add_epi64(_mm256_mul_epi32(Hxx, Xt), _mm256_mul_epi32(Hxy, Yt)),
            _mm256_add_epi64(_mm256_mul_epi32(Hxy, Xt), _mm256_mul_epi32(Hyy, Yt))};
        __m256i pv[5] = {pxx, pxy, pyy, pxt, pyt};
        V64 j[5];
        for (int k = 0; k < 5; k++)
            j[k] = _mm256_add_epi64(rnd_shr_v(mul64x32(rnd_shr_v(t[k], 8), wn), 16),
                                    rnd_shr_v(_mm256_mul_epi32(HALF64(pv[k]), wb), 14));
        V64 marg = _mm256_add_epi64(_mm256_set1_epi64x(2),
                                    _mm256_srli_epi64(_mm256_add_epi64(wn, _mm256_set1_epi64x(65535)), 16));
        j[0] = _mm256_add_epi64(j[0], marg);
        j[2] = _mm256_add_epi64(j[2], marg);
        V64 c = lv->fw ? _mm256_srli_epi64(_mm256_add_epi64(mul64x32(c0, HALF64(fw)), _mm256_set1_epi64x(16384)), 15)
                       : c0;
        tensor4_avx2(j[0], j[1], j[2], j[3], j[4], c, HALF64(lu), HALF64(lvv), res[half]);
    }
    __m256i m11 = pack64_avx2(res[0][0], res[1][0]), m12 = pack64_avx2(res[0][1], res[1][1]);
    __m256i m22 = pack64_avx2(res[0][2], res[1][2]);
    const __m256i c32768 = _mm256_set1_epi32(32768), m16 = _mm256_set1_epi32(0xFFFF);
    rw_hs_blk *ob = &blk[b];
    _mm256_store_si256((__m256i *)ob->cu, _mm256_or_si256(_mm256_and_si256(_mm256_sub_epi32(m11, c32768), m16),
                                                          _mm256_slli_epi32(m12, 16)));
    _mm256_store_si256((__m256i *)ob->cv, _mm256_or_si256(_mm256_and_si256(m12, m16),
                                                          _mm256_slli_epi32(_mm256_sub_epi32(m22, c32768), 16)));
    _mm256_store_si256((__m256i *)ob->ku, pack64_avx2(res[0][3], res[1][3]));
    _mm256_store_si256((__m256i *)ob->kv, pack64_avx2(res[0][4], res[1][4]));
}

RW_AVX2_FN static void gc_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    int w = s->w, h = s->h;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *rw[6] = {lv->s0 + (size_t)yu * w, lv->s0 + (size_t)y * w, lv->s0 + (size_t)yd * w,
                             lv->s1 + (size_t)yu * w, lv->s1 + (size_t)y * w, lv->s1 + (size_t)yd * w};
    const V64 c0 = _mm256_set1_epi64x(((int64_t)s->a2 << (2 * s->sh)) >> 2);
    const V64 wb = _mm256_set1_epi64x(s->gc_wb), wg = _mm256_set1_epi64x(s->gc_wg);
    const V64 z2 = _mm256_set1_epi64x(s->gc_z2);
    /* blocks 1 .. whose 8 pixels all have x + 1 < w: the vector kernel;
     * block 0 (x = 0 clamps) and the rest: gc_px_range */
    int b1 = (w - 1) / 8; /* blocks [1, b1): 8 b + 8 <= w - 1 */
    if (b1 < 1)
        b1 = 1;
    gc_px_range(s, y, blk, 0, 8 < w ? 8 : w);
    for (int b = 1; b < b1; b++)
        gc_block_avx2(s, y, blk, b, rw, c0, wb, wg, z2);
    if (8 * b1 < w)
        gc_px_range(s, y, blk, 8 * b1, w);
    for (int x = w; x < s->bw * 8; x++)
        blk_neutral(&blk[x >> 3], x & 7);
}
#undef HALF64
#undef V64
#endif

static void tensor_row_c(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    tensor_row_body(s, y, blk);
}

#if RW_SIMD_X86
RW_AVX2_FN static void tensor_row_avx2(const rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    tensor_row_body(s, y, blk);
}
#endif

int rw_hs_set_level(rw_hs_solver *s, const rw_hs_level *lv)
{
    /* the windowed tensor data term only with the HOR kernel (the pixel
     * tensor of gradient constancy runs with the first-order kernels: their
     * bounds hold for any 0 <= M <= I, see gc_px_range) */
    if (!(lv->beta >= 0 && lv->beta <= 400) || (lv->jxx && !(lv->beta > 0)))
        return RW_EINVAL;
    /* every check before the solver changes: a refused level leaves it as
     * it was (the iteration and the state's layout included) */
    if (lv->grad != 0 &&
        (!(lv->grad > 0 && lv->grad <= 100) || !(lv->bright >= 0 && lv->bright <= 100) ||
         !(lv->zeta >= 0.01 && lv->zeta <= 1000) || lv->beta > 0 || lv->jxx))
        return RW_EINVAL;
    if ((lv->wts != NULL) != (lv->fw != NULL) || (lv->wts && !(lv->omega != 0)))
        return RW_EINVAL; /* the robust weights: both, and with SOR */
    if (lv->omega != 0 && (!(lv->omega >= 1 && lv->omega < 2) || lv->beta > 0 || lv->jxx))
        return RW_EINVAL;
    /* The data term's point solve sees alpha_eff^2 = alpha^2 + 1.25 beta^2
     * (the centre weight of the smoothness terms, see the HOR kernel). */
    double a2 = lv->alpha * lv->alpha + 1.25 * lv->beta * lv->beta;
    coef_consts c;
    int rc = coef_setup(lv->beta > 0 ? sqrt(a2) : lv->alpha, &c);
    if (rc != RW_OK || !(lv->alpha >= 0.1 && lv->alpha <= 500))
        return RW_EINVAL;
    s->lv = *lv;
    s->crows = 0; /* the coefficient rows are the new level's, made as the first pass goes */
    s->a2 = c.a2;
    s->sh = c.sh;
    s->gc = 0;
    if (lv->grad != 0) {
        /* gradient constancy: the first-order smoothness, pixel data term */
        s->gc = 1;
        s->gc_wb = (int32_t)floor(lv->bright * 4096.0 + 0.5);
        s->gc_wg = (int32_t)floor(lv->grad * 4096.0 + 0.5);
        s->gc_z2 = (int64_t)floor(lv->zeta * lv->zeta * 4194304.0 + 0.5);
        if (s->gc_z2 < 1)
            s->gc_z2 = 1;
    }
    s->radius = lv->beta > 0 ? 2 : 1;
    /* SOR: first order with the rank-1 data term only (the HOR stencil
     * couples pixels of the same colour, and its bounds are the damped
     * Jacobi's) */
    s->sor = 0;
    s->sor_w1 = 0;
    if (lv->omega != 0) {
        double w1 = floor((lv->omega - 1) * 32768.0 + 0.5);
        s->sor = 1;
        s->sor_w1 = (int32_t)(w1 > 32767 ? 32767 : w1);
    }
    if (lv->beta > 0) {
        /* HOR target weights in Q20: a1 m - a2 S4(m) + a0 u, m = S4(u),
         * a1 = (alpha^2 + 2 beta^2) / 4c, a2 = beta^2 / 16c, a0 = 1 - 4 a1 + 16 a2. */
        double b2 = lv->beta * lv->beta;
        s->hor_a1 = (int32_t)((lv->alpha * lv->alpha + 2 * b2) / (4 * a2) * 1048576.0 + 0.5);
        s->hor_a2 = (int32_t)(b2 / (16 * a2) * 1048576.0 + 0.5);
        s->hor_a0 = 1048576 - 4 * s->hor_a1 + 16 * s->hor_a2;
    }
    if (s->split != s->sor)
        state_relayout(s, s->sor); /* the state carries over (warm start) */
    return RW_OK;
}

void rw_hs_coef_row(rw_hs_solver *s, int y, rw_hs_blk *blk)
{
    const rw_hs_level *lv = &s->lv;
    if (s->gc) {
        RW_SIMD_CALL(s->simd, gc_row, (s, y, blk));
        return;
    }
    if (lv->jxx) {
#if RW_SIMD_X86
        if (s->simd) {
            tensor_row_avx2(s, y, blk);
            return;
        }
#endif
        tensor_row_c(s, y, blk);
        return;
    }
    coef_consts c = {s->a2, s->sh};
    int w = s->w, h = s->h, bw = s->bw;
    int pw = bw * 8 + 2 * RW_HS_PAD; /* padded row length */
    uint16_t *p0 = (uint16_t *)s->rows + RW_HS_PAD;
    uint16_t *p1 = p0 + 2 * pw;
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    coef_rows r;
    r.s0u = lv->s0 + (size_t)yu * w;
    r.s0d = lv->s0 + (size_t)yd * w;
    r.s1u = lv->s1 + (size_t)yu * w;
    r.s1d = lv->s1 + (size_t)yd * w;
    memcpy(p0, lv->s0 + (size_t)y * w, (size_t)w * sizeof *p0);
    memcpy(p1, lv->s1 + (size_t)y * w, (size_t)w * sizeof *p1);
    p0[-1] = p0[0];
    p0[w] = p0[w - 1];
    p1[-1] = p1[0];
    p1[w] = p1[w - 1];
    r.s0m = p0;
    r.s1m = p1;
    r.lu = lv->lu ? lv->lu + (size_t)y * w : NULL;
    r.lv = lv->lu ? lv->lv + (size_t)y * w : NULL;
    r.a2 = NULL;
    if (lv->fw) {
        /* alpha^2 W/4 (Q16 after the shift, times Q15, rounded): <= a2 */
        const uint16_t *fw = lv->fw + (size_t)y * w;
        for (int x = 0; x < w; x++)
            s->a2row[x] = (uint32_t)(((uint64_t)s->a2 * fw[x] + 16384) >> 15);
        r.a2 = s->a2row;
    }
    int x0 = 0;
#if RW_SIMD_X86
    if (s->simd)
        x0 = coef_row_avx2(&r, w, &c, blk, s->t32);
#endif
    coef_row_c(&r, x0, w, bw, &c, blk);
}

/* ---- iterations --------------------------------------------------------- */

/* The rounding of iteration k (counted since the last state reset) at pixel
 * (x, y): floor((t + o) / 2^17) with o = s(x, y) XOR q_k, where q_k = frac(k /
 * phi) 2^17 (a golden-ratio sequence) and s an 8x8 ordered dither (Bayer
 * matrix B, s = 2048 B + 1024). Rounding half up (o = 2^16) leaves every
 * update smaller than half a unit stuck where the data term is weak, so the
 * iterate stops converging while the exact one goes on (on RubberWhale the
 * mean gap to the reference grows to 0.005 px after 430 iterations, 0.013
 * after 1000). With the offset equidistributed over the iterations at every
 * pixel the rounding is unbiased in time, and with it differing between
 * neighbours its errors also average out in space - which matters along an
 * edge, where the data term has no restoring force and errors that agree
 * between pixels would accumulate. */
static const uint8_t bayer8[8][8] = {
    {0, 32, 8, 40, 2, 34, 10, 42},  {48, 16, 56, 24, 50, 18, 58, 26},
    {12, 44, 4, 36, 14, 46, 6, 38}, {60, 28, 52, 20, 62, 30, 54, 22},
    {3, 35, 11, 43, 1, 33, 9, 41},  {51, 19, 59, 27, 49, 17, 57, 25},
    {15, 47, 7, 39, 13, 45, 5, 37}, {63, 31, 55, 23, 61, 29, 53, 21},
};

static inline int32_t dither_of(uint32_t k)
{
    return (int32_t)((k * 81007u) & 0x1FFFFu); /* 81007 = round(2^17 / phi) */
}

static inline int32_t dither_at(int x, int y, int32_t q)
{
    return ((int32_t)bayer8[y & 7][x & 7] * 2048 + 1024) ^ q;
}

static inline int16_t sat16(int32_t x)
{
    return (int16_t)(x > 32767 ? 32767 : (x < -32768 ? -32768 : x));
}

static RW_ALWAYS_INLINE void iter_row_c(const int16_t *up, const int16_t *mid, const int16_t *dn,
                       const rw_hs_blk *cb, int16_t *out, int w, int bw, int y, int32_t q)
{
    (void)bw;
    for (int x = 0; x < w; x++) {
        int32_t dither = dither_at(x, y, q);
        const rw_hs_blk *b = &cb[x >> 3];
        int j = x & 7;
        int32_t su = sat16(sat16(mid[2 * x - 2] + mid[2 * x + 2]) + sat16(up[2 * x] + dn[2 * x]));
        int32_t sv = sat16(sat16(mid[2 * x - 1] + mid[2 * x + 3]) +
                           sat16(up[2 * x + 1] + dn[2 * x + 1]));
        int32_t xu = b->cu[2 * j] * su + b->cu[2 * j + 1] * sv;
        int32_t xv = b->cv[2 * j] * su + b->cv[2 * j + 1] * sv;
        out[2 * x] = (int16_t)((b->ku[j] - xu + dither) >> 17);
        out[2 * x + 1] = (int16_t)((b->kv[j] - xv + dither) >> 17);
    }
}

#if RW_SIMD_X86
RW_AVX2_FN RW_NOINLINE static void iter_row_avx2(const int16_t *up, const int16_t *mid, const int16_t *dn,
                                  const rw_hs_blk *cb, int16_t *out, int w, int bw, int y, int32_t q)
{
    (void)w;
    /* dither_at for x = 0..7 (the same in every block: 8 divides x) */
    const __m256i d = _mm256_xor_si256(
        _mm256_add_epi32(_mm256_slli_epi32(_mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)bayer8[y & 7])), 11),
                         _mm256_set1_epi32(1024)),
        _mm256_set1_epi32(q));
    for (int b = 0; b < bw; b++) {
        int o = 16 * b;
        __m256i s = _mm256_adds_epi16(
            _mm256_adds_epi16(_mm256_loadu_si256((const __m256i *)(mid + o - 2)),
                              _mm256_loadu_si256((const __m256i *)(mid + o + 2))),
            _mm256_adds_epi16(_mm256_load_si256((const __m256i *)(up + o)),
                              _mm256_load_si256((const __m256i *)(dn + o))));
        __m256i xu = _mm256_madd_epi16(s, _mm256_load_si256((const __m256i *)cb[b].cu));
        __m256i xv = _mm256_madd_epi16(s, _mm256_load_si256((const __m256i *)cb[b].cv));
        __m256i tu = _mm256_add_epi32(_mm256_sub_epi32(_mm256_load_si256((const __m256i *)cb[b].ku), xu), d);
        __m256i tv = _mm256_add_epi32(_mm256_sub_epi32(_mm256_load_si256((const __m256i *)cb[b].kv), xv), d);
        /* tu >> 17 in the low half, tv >> 17 in the high half */
        __m256i r = _mm256_blend_epi16(_mm256_srai_epi32(tu, 17), _mm256_srai_epi32(tv, 1), 0xAA);
        _mm256_store_si256((__m256i *)(out + o), r);
    }
}
#endif

/* ---- red-black SOR (rw_hs.h) ------------------------------------------- */

/* One pixel's SOR step from its neighbour sums (su, sv): g = the Jacobi
 * value, then du + omega (g - du), clamped; in place (m: its (u, v)). */
static RW_ALWAYS_INLINE void sor_px(int16_t *m, const rw_hs_blk *cb, int x, int y, int32_t su,
                                    int32_t sv, int32_t q, int32_t w1)
{
    const rw_hs_blk *b = &cb[x >> 3];
    int j = x & 7;
    int32_t dither = dither_at(x, y, q);
    int32_t xu = b->cu[2 * j] * su + b->cu[2 * j + 1] * sv;
    int32_t xv = b->cv[2 * j] * su + b->cv[2 * j + 1] * sv;
    int32_t gu = (b->ku[j] - xu + dither) >> 17, gv = (b->kv[j] - xv + dither) >> 17;
    int32_t nu = gu + ((sat16(gu - m[0]) * w1 + 16384) >> 15);
    int32_t nv = gv + ((sat16(gv - m[1]) * w1 + 16384) >> 15);
    m[0] = (int16_t)clamp32(nu, -RW_HS_STATE_MAX, RW_HS_STATE_MAX);
    m[1] = (int16_t)clamp32(nv, -RW_HS_STATE_MAX, RW_HS_STATE_MAX);
}

/* The pixels of row y of colour `colour` ((x + y) & 1 == colour) moved in
 * place to du + omega (g - du), g their Jacobi value from the neighbours
 * (which are all of the other colour, so the order within the row does not
 * matter). The rows are in the SOR layout (pos_of, odd plane at ob). wt:
 * the robust weights of the row (rw_hs.h), or NULL: then the neighbour sum
 * is the plain one, sat16(sat16(l + r) + sat16(u + d)); with them
 * sat16((wl l + wr r + wu u + wd d + 2^11) >> 12), Q12 weights summing to
 * 4.0 (uniform weights give the plain sum exactly). */
static RW_ALWAYS_INLINE void sor_row_c(const int16_t *up, int16_t *mid, const int16_t *dn,
                                       const rw_hs_blk *cb, const int16_t *wt, int w, int ob, int y,
                                       int colour, int32_t q, int32_t w1)
{
    for (int x = (y + colour) & 1; x < w; x += 2) {
        int c = pos_of(x, ob), l = pos_of(x - 1, ob), r = pos_of(x + 1, ob);
        int32_t su, sv;
        if (wt) {
            const int16_t *k = wt + 4 * x;
            su = sat16((k[0] * mid[l] + k[1] * mid[r] + k[2] * up[c] + k[3] * dn[c] + 2048) >> 12);
            sv = sat16((k[0] * mid[l + 1] + k[1] * mid[r + 1] + k[2] * up[c + 1] + k[3] * dn[c + 1] +
                        2048) >> 12);
        } else {
            su = sat16(sat16(mid[l] + mid[r]) + sat16(up[c] + dn[c]));
            sv = sat16(sat16(mid[l + 1] + mid[r + 1]) + sat16(up[c + 1] + dn[c + 1]));
        }
        sor_px(mid + c, cb, x, y, su, sv, q, w1);
    }
}

#if RW_SIMD_X86
/* The robust weights of plane p's 8 pixels x = 16 m + p + 2 j (j = 0..7)
 * as the neighbour sums take them: wlo those of j = 0, 1 | 4, 5, whi of
 * j = 2, 3 | 6, 7, per pixel (wl, wr), (wu, wd) in two 32-bit lanes. The
 * 16 pixels' weights are read by four loads and each pixel's 64 bits picked
 * by unpack and permute. */
RW_AVX2_FN static inline void sor_wts_avx2(const int16_t *wt, int m, int p, __m256i *wlo, __m256i *whi)
{
    const int16_t *k = wt + 64 * m;
    __m256i w0 = _mm256_loadu_si256((const __m256i *)k), w1 = _mm256_loadu_si256((const __m256i *)(k + 16));
    __m256i w2 = _mm256_loadu_si256((const __m256i *)(k + 32)), w3 = _mm256_loadu_si256((const __m256i *)(k + 48));
    if (p) {
        *wlo = _mm256_permute4x64_epi64(_mm256_unpackhi_epi64(w0, w2), 0xD8);
        *whi = _mm256_permute4x64_epi64(_mm256_unpackhi_epi64(w1, w3), 0xD8);
    } else {
        *wlo = _mm256_permute4x64_epi64(_mm256_unpacklo_epi64(w0, w2), 0xD8);
        *whi = _mm256_permute4x64_epi64(_mm256_unpacklo_epi64(w1, w3), 0xD8);
    }
}

/* The neighbour sums of 8 pixels (see sor_row_avx2). */
RW_AVX2_FN static inline __m256i sor_sum_avx2(__m256i left, __m256i right, __m256i upv, __m256i dnv,
                                              const int16_t *wt, int m, int p)
{
    if (!wt)
        return _mm256_adds_epi16(_mm256_adds_epi16(left, right), _mm256_adds_epi16(upv, dnv));
    const __m256i r12 = _mm256_set1_epi32(2048);
    __m256i wlo, whi;
    sor_wts_avx2(wt, m, p, &wlo, &whi);
    __m256i slo = _mm256_add_epi32(
        _mm256_madd_epi16(_mm256_unpacklo_epi16(left, right), _mm256_shuffle_epi32(wlo, 0xA0)),
        _mm256_madd_epi16(_mm256_unpacklo_epi16(upv, dnv), _mm256_shuffle_epi32(wlo, 0xF5)));
    __m256i shi = _mm256_add_epi32(
        _mm256_madd_epi16(_mm256_unpackhi_epi16(left, right), _mm256_shuffle_epi32(whi, 0xA0)),
        _mm256_madd_epi16(_mm256_unpackhi_epi16(upv, dnv), _mm256_shuffle_epi32(whi, 0xF5)));
    return _mm256_packs_epi32(_mm256_srai_epi32(_mm256_add_epi32(slo, r12), 12),
                              _mm256_srai_epi32(_mm256_add_epi32(shi, r12), 12));
}

/* The relaxed values of the pixels in s (neighbour sums), old (their
 * values), with the coefficients cu, cv, ku, kv and dither d in the same
 * 32-bit lanes. */
RW_AVX2_FN static inline __m256i sor_relax_avx2(__m256i s, __m256i old, __m256i cu, __m256i cv,
                                                __m256i ku, __m256i kv, __m256i d, __m256i wv)
{
    const __m256i lim = _mm256_set1_epi16(RW_HS_STATE_MAX), nlim = _mm256_set1_epi16(-RW_HS_STATE_MAX);
    __m256i tu = _mm256_add_epi32(_mm256_sub_epi32(ku, _mm256_madd_epi16(s, cu)), d);
    __m256i tv = _mm256_add_epi32(_mm256_sub_epi32(kv, _mm256_madd_epi16(s, cv)), d);
    __m256i g = _mm256_blend_epi16(_mm256_srai_epi32(tu, 17), _mm256_srai_epi32(tv, 1), 0xAA);
    __m256i r = _mm256_adds_epi16(g, _mm256_mulhrs_epi16(_mm256_subs_epi16(g, old), wv));
    return _mm256_max_epi16(_mm256_min_epi16(r, lim), nlim);
}

#define SOR_LD(p) _mm256_load_si256((const __m256i *)(p))

/* The same, 8 pixels of the colour at a time. In the SOR layout a colour's
 * pixels of a row are one plane (x = 2 i + p, p = (y + colour) & 1), and
 * all their neighbours are in the other colour's planes: the left and right
 * ones in this row's other plane, one of them at an offset of one pixel
 * (an unaligned load; that plane is not written during the half-sweep, so
 * the load never waits for a store), up and down in the same plane of the
 * rows above and below. So a vector holds 8 pixels of the colour and no
 * lane is spent on the other; the coefficients are in the same order
 * (sor_pack_row_avx2), the dither is the pixels' own. The lanes past w
 * compute values nobody reads (the halo is written after the row). */
RW_AVX2_FN static void sor_row_avx2(const int16_t *up, int16_t *mid, const int16_t *dn,
                                 const rw_hs_blk *cb, const int16_t *wt, int bw, int ob, int y,
                                 int colour, int32_t q, int32_t w1)
{
    int p = (y + colour) & 1;
    /* dither_at(x, y) of x = 2 j + p, j = 0..7 (16 divides the rest of x) */
    const __m128i pick = _mm_setr_epi8((char)p, (char)(p + 2), (char)(p + 4), (char)(p + 6), (char)p,
                                       (char)(p + 2), (char)(p + 4), (char)(p + 6), 0, 0, 0, 0, 0, 0, 0, 0);
    const __m256i d = _mm256_xor_si256(
        _mm256_add_epi32(_mm256_slli_epi32(_mm256_cvtepu8_epi32(_mm_shuffle_epi8(
                                               _mm_loadl_epi64((const __m128i *)bayer8[y & 7]), pick)),
                                           11),
                         _mm256_set1_epi32(1024)),
        _mm256_set1_epi32(q));
    const __m256i wv = _mm256_set1_epi16((int16_t)w1);
    int own = p ? ob : 0, oth = p ? 0 : ob;
    /* p = 0 (x = 2i): left = odd[i - 1], right = odd[i];
     * p = 1 (x = 2i + 1): left = even[i], right = even[i + 1] */
    const int16_t *lp = mid + oth - (p ? 0 : 2), *rp = mid + oth + (p ? 2 : 0);
    int16_t *op = mid + own;
    const int16_t *upp = up + own, *dnp = dn + own;
    int nv = (bw + 1) / 2;
    for (int m = 0; m < nv; m++) {
        int o = 16 * m;
        __m256i s = sor_sum_avx2(_mm256_loadu_si256((const __m256i *)(lp + o)),
                                 _mm256_loadu_si256((const __m256i *)(rp + o)), SOR_LD(upp + o),
                                 SOR_LD(dnp + o), wt, m, p);
        const rw_hs_blk *P = &cb[2 * m + p]; /* packed by sor_pack_row_avx2 */
        __m256i r = sor_relax_avx2(s, SOR_LD(op + o), SOR_LD(P->cu), SOR_LD(P->cv), SOR_LD(P->ku),
                                   SOR_LD(P->kv), d, wv);
        _mm256_store_si256((__m256i *)(op + o), r);
    }
}

/* A row of coefficients re-ordered for sor_row_avx2: in each pair of
 * blocks (2m, 2m + 1), block 2m gets the even pixels of both in order, block
 * 2m + 1 the odd ones (a row of odd bw pairs its last block with the
 * row's pad block). */
RW_AVX2_FN static void sor_pack_row_avx2(rw_hs_blk *cb, int bw)
{
    const __m256i sel = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    for (int b = 0; b < bw; b += 2) {
        rw_hs_blk *A = &cb[b], *B = &cb[b + 1];
        int16_t *pa[4] = {A->cu, A->cv, (int16_t *)A->ku, (int16_t *)A->kv};
        int16_t *pb[4] = {B->cu, B->cv, (int16_t *)B->ku, (int16_t *)B->kv};
        for (int k = 0; k < 4; k++) {
            __m256i a = _mm256_permutevar8x32_epi32(SOR_LD(pa[k]), sel);
            __m256i c = _mm256_permutevar8x32_epi32(SOR_LD(pb[k]), sel);
            _mm256_store_si256((__m256i *)pa[k], _mm256_permute2x128_si256(a, c, 0x20));
            _mm256_store_si256((__m256i *)pb[k], _mm256_permute2x128_si256(a, c, 0x31));
        }
    }
}
#undef SOR_LD
#endif

/* ---- HOR: second-order (Laplacian-squared) smoothness, radius 2 ---------
 *
 * Energy (see docs/flow.md): sum rho^2 + alpha^2 |grad|^2 + beta^2 |Lap|^2,
 * discretised so that the Euler-Lagrange equation at a pixel reads
 *   Ix rho - (alpha^2/4) L u + (beta^2/16) L^2 u = 0,   L u = S4(u) - 4u,
 * whose Jacobi point solve is the HS formula with alpha^2 replaced by
 * c = alpha^2 + 1.25 beta^2 and the 4-neighbour mean by the target
 *   ut = a1 m - a2 S4(m) + a0 u,  m = S4(u)  (weights summing to 1; M = S4/4,
 *   ut = [(alpha^2 + 2 beta^2) M u - beta^2 M(M u) + beta^2/4 u] / c),
 * with M applied twice, each time with replicated borders. Plain Jacobi
 * diverges on this stencil (the checkerboard mode has gain -2.2), so the
 * step is damped by 1/2: u' = (u + uJ) / 2 (gain in [-0.6, 1]).
 *
 * Fixed point, per pixel, int64 intermediates (no overflow: |m| < 2^17,
 * weights < 2^19): ut at 2^20 per Q10 unit; uJ = (1 - Gxx) ut - Gxy vt + Ku at
 * 2^35; u' = (u 2^35 + uJ + o 2^19) >> 36, saturated to +-RW_HS_STATE_MAX.
 * Written in plain C and compiled twice (baseline, target avx2): same bits. */

static inline int clampr(int r, int h)
{
    return r < 0 ? 0 : (r >= h ? h - 1 : r);
}

/* rows[j] = state row clamp(r - 2 + j), pointer at pixel 0. */
static RW_ALWAYS_INLINE void hor_row_body(const rw_hs_solver *s, const int16_t *const *rows,
                                       const rw_hs_blk *cb, int16_t *out, int r, int32_t q)
{
    int w = s->w, h = s->h;
    const int64_t a1 = s->hor_a1, a2 = s->hor_a2, a0 = s->hor_a0;
    /* m rows r-1, r, r+1 (clamped); each from u rows around it (clamped) */
    int mr[3];
    for (int d = 0; d < 3; d++)
        mr[d] = clampr(r + d - 1, h);
    for (int x = 0; x < w; x++) {
        int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
        int32_t mu[5], mv[5]; /* m at (r, xl), (r, x), (r, xr), (r-1, x), (r+1, x) */
        const int pos_row[5] = {mr[1], mr[1], mr[1], mr[0], mr[2]};
        const int pos_col[5] = {xl, x, xr, x, x};
        for (int k = 0; k < 5; k++) {
            int rr = pos_row[k], cc = pos_col[k];
            const int16_t *rc = rows[rr - r + 2];
            const int16_t *ru = rows[clampr(rr - 1, h) - r + 2];
            const int16_t *rd = rows[clampr(rr + 1, h) - r + 2];
            /* the halo replicates: pixel -1 = pixel 0, pixel w = pixel w-1 */
            mu[k] = rc[2 * cc - 2] + rc[2 * cc + 2] + ru[2 * cc] + rd[2 * cc];
            mv[k] = rc[2 * cc - 1] + rc[2 * cc + 3] + ru[2 * cc + 1] + rd[2 * cc + 1];
        }
        const int16_t *rc = rows[2];
        int64_t ut = a1 * mu[1] - a2 * (int64_t)(mu[0] + mu[2] + mu[3] + mu[4]) + a0 * rc[2 * x];
        int64_t vt = a1 * mv[1] - a2 * (int64_t)(mv[0] + mv[2] + mv[3] + mv[4]) + a0 * rc[2 * x + 1];
        const rw_hs_blk *b = &cb[x >> 3];
        int j = x & 7;
        int64_t uj = -(int64_t)b->cu[2 * j] * ut - (int64_t)b->cu[2 * j + 1] * vt +
                     (int64_t)b->ku[j] * 262144; /* 2^17 -> 2^35 per Q10 unit */
        int64_t vj = -(int64_t)b->cv[2 * j] * ut - (int64_t)b->cv[2 * j + 1] * vt +
                     (int64_t)b->kv[j] * 262144;
        int64_t dith = (int64_t)dither_at(x, r, q) << 19;
        int64_t nu = ((int64_t)rc[2 * x] * ((int64_t)1 << 35) + uj + dith) >> 36;
        int64_t nv = ((int64_t)rc[2 * x + 1] * ((int64_t)1 << 35) + vj + dith) >> 36;
        out[2 * x] = (int16_t)(nu > RW_HS_STATE_MAX ? RW_HS_STATE_MAX
                                                    : (nu < -RW_HS_STATE_MAX ? -RW_HS_STATE_MAX : nu));
        out[2 * x + 1] = (int16_t)(nv > RW_HS_STATE_MAX ? RW_HS_STATE_MAX
                                                        : (nv < -RW_HS_STATE_MAX ? -RW_HS_STATE_MAX : nv));
    }
}

/* ---- the wavefront ------------------------------------------------------ */

/* Coefficient row y of the level, computed the first time a pass reaches
 * it (rows in order: y <= s->crows) and kept until rw_hs_set_level: the
 * later passes and calls on the level read it. SOR's AVX2 kernel wants the
 * row packed (sor_pack); the kept rows are for s->csimd's kernels. */
static void coef_need(rw_hs_solver *s, int y, int sor_pack)
{
    if (y < s->crows)
        return;
    rw_hs_blk *row = s->coef + (size_t)y * s->cpitch;
    rw_hs_coef_row(s, y, row);
#if RW_SIMD_X86
    if (sor_pack)
        sor_pack_row_avx2(row, s->bw);
#else
    (void)sor_pack;
#endif
    s->crows = y + 1;
}

/* T fused iterations from `in` to `out` (full state arrays). At each step
 * level k of the wavefront computes the P rows from r = P step - R (k - 1)
 * (P = 2 for HS, 1 for HOR) from level k-1's rows within R of them (R = 1
 * for HS, 2 for HOR): level k-1 made the P rows below r + R - 1 in this step
 * and the rows above in the ones before, so every row is read while it is
 * still near, and with P = 2 a step reads half as many older rows per row
 * made. The intermediate levels keep P + 2R rows in the band (row q of
 * level k in slot q mod (P + 2R)). The coefficient rows of the P rows at
 * the front come first (coef_need: made by the level's first pass, read
 * by the later ones). Each level makes its lower row first, which is the
 * row the level before made last: its coefficient row is still in L1.
 * Written once, instantiated per kernel. */
static RW_ALWAYS_INLINE void iterate_pass_body(rw_hs_solver *s, const int16_t *in, int16_t *out,
                                            int T, int R, int avx)
{
    (void)avx; /* used only where the AVX2 kernels exist */
    int w = s->w, h = s->h, bw = s->bw;
    /* a constant modulus: nslot <= 5 band slots */
    const int P = R == 1 ? 2 : 1, nslot = P + 2 * R;
    size_t st = (size_t)s->stride;
    const int off = 2 * RW_HS_PAD;
    int32_t dith[RW_HS_TMAX];
    for (int k = 1; k <= T; k++)
        dith[k - 1] = dither_of(s->phase + (uint32_t)(k - 1));
    for (int step = 0; P * step - R * (T - 1) < h; step++) {
        for (int j = 0; j < P; j++)
            if (P * step + j < h)
                coef_need(s, P * step + j, 0);
        for (int k = 1; k <= T; k++) {
            int r0 = P * step - R * (k - 1);
            if (r0 + P - 1 < 0)
                break; /* so are the levels after it */
            for (int r = r0 + P - 1; r >= r0; r--) {
                if (r < 0 || r >= h)
                    continue;
                const int16_t *rows[5];
                for (int j = 0; j <= 2 * R; j++) {
                    int q = clampr(r - R + j, h);
                    /* unsigned moduli: a mask for Jacobi's 4 slots, a multiply else */
                    rows[j] = (k == 1 ? in + (size_t)q * st
                                      : s->band + ((size_t)(k - 2) * nslot + (unsigned)q % nslot) * st) +
                              off;
                }
                int16_t *dst = (k == T ? out + (size_t)r * st
                                       : s->band + ((size_t)(k - 1) * nslot + (unsigned)r % nslot) * st) +
                               off;
                const rw_hs_blk *cb = s->coef + (size_t)r * s->cpitch;
                if (R == 2)
                    hor_row_body(s, rows, cb, dst, r, dith[k - 1]);
#if RW_SIMD_X86
                else if (avx)
                    iter_row_avx2(rows[0], rows[1], rows[2], cb, dst, w, bw, r, dith[k - 1]);
#endif
                else
                    iter_row_c(rows[0], rows[1], rows[2], cb, dst, w, bw, r, dith[k - 1]);
                halo(dst, w);
            }
        }
    }
}

static void iterate_pass_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, T, 1, 0);
}

static void iterate_pass_hor_c(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, T, 2, 0);
}

#if RW_SIMD_X86
RW_AVX2_FN static void iterate_pass_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, T, 1, 1);
}

RW_AVX2_FN static void iterate_pass_hor_avx2(rw_hs_solver *s, const int16_t *in, int16_t *out, int T)
{
    iterate_pass_body(s, in, out, T, 2, 1);
}
#endif

/* T <= RW_HS_TMAX - 1 fused red-black SOR iterations, in place on s->st:
 * at each step, iteration k (in order) updates the red pixels of row
 * r = step - 2 (k - 1), then the black pixels of row r - 1. Every value read
 * is the one Gauss-Seidel order gives: red of row r needs black of rows
 * r - 1 .. r + 1 from iteration k - 1 (row r + 1's was made by iteration
 * k - 1 earlier in this step, row r - 1's is overwritten only after), black
 * of row r - 1 needs red of rows r - 2 .. r from iteration k. The lowest row
 * in use is step - 2 T + 1 (the coefficient rows are the level's, coef_need). */
static RW_ALWAYS_INLINE void sor_pass_body(rw_hs_solver *s, int T, int avx)
{
    (void)avx;
    int w = s->w, h = s->h, bw = s->bw, cp = s->cpitch, ob = s->obase;
    (void)bw; /* the AVX2 kernel's */
    size_t st = (size_t)s->stride;
    int16_t *base = s->st + 2 * RW_HS_PAD; /* in the SOR layout (s->split) */
    int32_t dith[RW_HS_TMAX];
    for (int k = 1; k <= T; k++)
        dith[k - 1] = dither_of(s->phase + (uint32_t)(k - 1));
    for (int step = 0; step < h + 2 * T - 1; step++) {
        if (step < h)
            coef_need(s, step, avx);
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
                const rw_hs_blk *cb = s->coef + (size_t)rr * cp;
                const int16_t *wt = s->lv.wts ? s->lv.wts + (size_t)rr * w * 4 : NULL;
#if RW_SIMD_X86
                if (avx)
                    sor_row_avx2(up, mid, dn, cb, wt, bw, ob, rr, c, dith[k - 1], s->sor_w1);
                else
#endif
                    sor_row_c(up, mid, dn, cb, wt, w, ob, rr, c, dith[k - 1], s->sor_w1);
                halo_split(mid, w, ob);
            }
        }
    }
}

static void sor_pass_c(rw_hs_solver *s, int T)
{
    sor_pass_body(s, T, 0);
}

#if RW_SIMD_X86
RW_AVX2_FN static void sor_pass_avx2(rw_hs_solver *s, int T)
{
    sor_pass_body(s, T, 1);
}
#endif

void rw_hs_iterate(rw_hs_solver *s, int iterations)
{
    if (s->csimd != s->simd) { /* kept rows were made for the other kernels */
        s->crows = 0;
        s->csimd = s->simd;
    }
    while (s->sor && iterations > 0) {
        int T = iterations < RW_HS_TMAX - 1 ? iterations : RW_HS_TMAX - 1;
#if RW_SIMD_X86
        if (s->simd)
            sor_pass_avx2(s, T);
        else
#endif
            sor_pass_c(s, T);
        s->phase += (uint32_t)T;
        iterations -= T;
    }
    while (iterations > 0) {
        /* Jacobi in passes of RW_HS_JPASS (its band and the coefficient rows
         * in use stay in L2), HOR of RW_HS_TMAX */
        int tmax = s->radius == 2 ? RW_HS_TMAX : RW_HS_JPASS;
        int T = iterations < tmax ? iterations : tmax;
        if (s->radius == 2) {
#if RW_SIMD_X86
            if (s->simd)
                iterate_pass_hor_avx2(s, s->st, s->st2, T);
            else
#endif
                iterate_pass_hor_c(s, s->st, s->st2, T);
        } else {
#if RW_SIMD_X86
            if (s->simd)
                iterate_pass_avx2(s, s->st, s->st2, T);
            else
#endif
                iterate_pass_c(s, s->st, s->st2, T);
        }
        s->phase += (uint32_t)T;
        int16_t *t = s->st;
        s->st = s->st2;
        s->st2 = t;
        iterations -= T;
    }
}

/* ---- streaming single-level Horn-Schunck -------------------------------- */

void rw_hs_layout(rw_hs *hs, rw_arena *a, int w, int h)
{
    size_t n = (size_t)w * h;
    hs->w = w;
    hs->h = h;
    hs->u = rw_arena_array(a, n, sizeof(rw_qf_t));
    hs->v = rw_arena_array(a, n, sizeof(rw_qf_t));
    hs->s0 = rw_arena_array(a, n, sizeof(uint16_t));
    hs->s1 = rw_arena_array(a, n, sizeof(uint16_t));
    hs->tmp = rw_arena_array(a, n, sizeof(uint16_t));
    rw_hs_solver_layout(&hs->sol, a, w, h);
}

void rw_hs_reset(rw_hs *hs)
{
    size_t n = (size_t)hs->w * hs->h;
    memset(hs->u, 0, n * sizeof *hs->u);
    memset(hs->v, 0, n * sizeof *hs->v);
    rw_hs_state_zero(&hs->sol);
}

int rw_hs_flow(rw_hs *hs, const uint8_t *f0, const uint8_t *f1, const rw_hs_params *p)
{
    if (!(p->alpha >= 0.1 && p->alpha <= 500) || p->iterations < 1)
        return RW_EINVAL;
    int simd = hs->sol.simd;
    rw_hs_smooth(f0, hs->s0, hs->tmp, hs->w, hs->h, p->presmooth, simd);
    rw_hs_smooth(f1, hs->s1, hs->tmp, hs->w, hs->h, p->presmooth, simd);
    rw_hs_level lv = {.s0 = hs->s0, .s1 = hs->s1, .alpha = p->alpha, .omega = p->omega};
    int rc = rw_hs_set_level(&hs->sol, &lv);
    if (rc != RW_OK)
        return rc;
    rw_hs_iterate(&hs->sol, p->iterations);
    rw_hs_state_get(&hs->sol, NULL, NULL, hs->u, hs->v);
    return RW_OK;
}
