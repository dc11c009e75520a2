/* rw_flow_lk.c - windowed structure tensor, dense Lucas-Kanade, the base
 * flow's smoothness pull, the robust smoothness weights and the confidence
 * of rw_flow.h. Plain C, loops compiled for the baseline and (x86-64) for
 * AVX2 from the same source; the robust edge and normalised weights and the
 * weighted pull also have hand-written AVX2 rows, and on AArch64 those and
 * the plain pull have NEON rows (rw_flow_lk_neon.c), giving the same bits
 * (tests/test_flow.c and tests/test_flow_simd.c compare them); the
 * confidence's ratios take their reciprocals from rw_recip_q30_row's AVX2
 * or NEON kernel.
 *
 * Formats: S Q8 (uint16); Ix, Iy, It as the coefficient kernel forms them
 * (rw_hs.h), Q8 grey/px and Q8 grey; products (x + 2) >> 2 in Q14
 * ((grey/px)^2 2^14, |.| < 2^30); box sums over (2r+1)^2 pixels in int64;
 * means = (sum R + 2^23) >> 24 with R = round(2^24 / N) (relative error
 * < 7e-6, the same for the five planes). */
#include <string.h>

#include "rw_error.h"
#include "rw_fixed.h"
#include "rw_flow.h"

#include <math.h>

#include "rw_flow_neon.h" /* the NEON rows (AArch64) */
#include "rw_simd.h"      /* RW_SIMD_X86, RW_AVX2_FN, RW_SIMD_NEON */
#if RW_SIMD_X86
#include <immintrin.h>
#endif

/* The five products of row y (clamped) into p[5][w]. */
static RW_ALWAYS_INLINE void products_row(const uint16_t *s0, const uint16_t *s1, int w, int h,
                                          int y, int32_t *p)
{
    y = rw_clampi(y, 0, h - 1);
    int yu = y > 0 ? y - 1 : 0, yd = y < h - 1 ? y + 1 : h - 1;
    const uint16_t *a = s0 + (size_t)y * w, *b = s1 + (size_t)y * w;
    const uint16_t *au = s0 + (size_t)yu * w, *ad = s0 + (size_t)yd * w;
    const uint16_t *bu = s1 + (size_t)yu * w, *bd = s1 + (size_t)yd * w;
    for (int x = 0; x < w; x++) {
        int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
        int32_t ix = (a[xr] - a[xl] + b[xr] - b[xl] + 2) >> 2;
        int32_t iy = (ad[x] - au[x] + bd[x] - bu[x] + 2) >> 2;
        int32_t it = b[x] - a[x];
        p[x] = (ix * ix + 2) >> 2;
        p[w + x] = (ix * iy + 2) >> 2;
        p[2 * w + x] = (iy * iy + 2) >> 2;
        p[3 * w + x] = (ix * it + 2) >> 2;
        p[4 * w + x] = (iy * it + 2) >> 2;
    }
}

/* Windowed means of the tensor over (2r+1)^2 pixels, replicated borders.
 * np planes (3: Jxx, Jxy, Jyy only; 5: also Jxt, Jyt). Scratch: col
 * (5 w int64) and rows (2 x 5 w int32). */
static RW_ALWAYS_INLINE void tensor_body(const uint16_t *s0, const uint16_t *s1, int w, int h,
                                         int r, int np, int32_t *const *out, int64_t *col,
                                         int32_t *rows)
{
    int64_t n = (int64_t)(2 * r + 1) * (2 * r + 1);
    int64_t R = ((int64_t)1 << 24) / n + (((int64_t)1 << 24) % n * 2 >= n ? 1 : 0);
    int32_t *pin = rows, *pout = rows + 5 * w;
    memset(col, 0, sizeof *col * 5 * (size_t)w);
    for (int yy = -r; yy <= r; yy++) {
        products_row(s0, s1, w, h, yy, pin);
        for (int k = 0; k < np; k++)
            for (int x = 0; x < w; x++)
                col[k * w + x] += pin[k * w + x];
    }
    for (int y = 0; y < h; y++) {
        if (y > 0) {
            products_row(s0, s1, w, h, y + r, pin);
            products_row(s0, s1, w, h, y - r - 1, pout);
            for (int k = 0; k < np; k++)
                for (int x = 0; x < w; x++)
                    col[k * w + x] += pin[k * w + x] - pout[k * w + x];
        }
        for (int k = 0; k < np; k++) {
            const int64_t *c = col + (size_t)k * w;
            int32_t *o = out[k] + (size_t)y * w;
            int64_t acc = 0;
            for (int xx = -r; xx <= r; xx++)
                acc += c[rw_clampi(xx, 0, w - 1)];
            for (int x = 0; x < w; x++) {
                if (x > 0)
                    acc += c[rw_clampi(x + r, 0, w - 1)] - c[rw_clampi(x - r - 1, 0, w - 1)];
                o[x] = (int32_t)((acc * R + ((int64_t)1 << 23)) >> 24);
            }
        }
    }
}

static void tensor_c(const uint16_t *s0, const uint16_t *s1, int w, int h, int r, int np,
                     int32_t *const *out, int64_t *col, int32_t *rows)
{
    tensor_body(s0, s1, w, h, r, np, out, col, rows);
}

#if RW_SIMD_X86
RW_AVX2_FN static void tensor_avx2(const uint16_t *s0, const uint16_t *s1, int w, int h, int r,
                                   int np, int32_t *const *out, int64_t *col, int32_t *rows)
{
    tensor_body(s0, s1, w, h, r, np, out, col, rows);
}
#endif

void rw_flow_tensor(const uint16_t *s0, const uint16_t *s1, int w, int h, int r, int np,
                    int32_t *const *out, int64_t *col, int32_t *rows, int simd)
{
#if RW_SIMD_X86
    if (simd && rw_simd_have_avx2()) {
        tensor_avx2(s0, s1, w, h, r, np, out, col, rows);
        return;
    }
#endif
    (void)simd;
    tensor_c(s0, s1, w, h, r, np, out, col, rows);
}

/* ---- Lucas-Kanade ------------------------------------------------------- *
 * Per pixel: du = -J^-1 b (J = window means of the tensor, b = (Jxt, Jyt)),
 * where the smaller eigenvalue of J is at least tau; elsewhere du = 0 and
 * ok = 0. The test without a square root: lambda_min >= tau iff
 * tr - 2 tau >= 0 and (tr - 2 tau)^2 >= (Jxx - Jyy)^2 + 4 Jxy^2. */
static RW_ALWAYS_INLINE void lk_body(int32_t *const *j, int n, int64_t tau, int16_t *du,
                                     int16_t *dv, uint8_t *ok)
{
    for (int i = 0; i < n; i++) {
        int64_t a = j[0][i], b = j[1][i], c = j[2][i], bx = j[3][i], by = j[4][i];
        int64_t t = a + c - 2 * tau, d = a - c;
        if (t < 0 || t * t < d * d + 4 * b * b) {
            du[i] = dv[i] = 0;
            ok[i] = 0;
            continue;
        }
        int64_t det = a * c - b * b; /* >= tau^2 > 0 */
        int64_t nu = -c * bx + b * by, nv = b * bx - a * by;
        int64_t qu =
            (int64_t)rw_ratio64((uint64_t)(nu < 0 ? -nu : nu), (uint64_t)det, 10, 16033, 2);
        int64_t qv =
            (int64_t)rw_ratio64((uint64_t)(nv < 0 ? -nv : nv), (uint64_t)det, 10, 16033, 2);
        du[i] = (int16_t)(nu < 0 ? -qu : qu);
        dv[i] = (int16_t)(nv < 0 ? -qv : qv);
        ok[i] = 1;
    }
}

static void lk_c(int32_t *const *j, int n, int64_t tau, int16_t *du, int16_t *dv, uint8_t *ok)
{
    lk_body(j, n, tau, du, dv, ok);
}

#if RW_SIMD_X86
RW_AVX2_FN static void lk_avx2(int32_t *const *j, int n, int64_t tau, int16_t *du, int16_t *dv,
                               uint8_t *ok)
{
    lk_body(j, n, tau, du, dv, ok);
}
#endif

void rw_flow_lk_solve(int32_t *const *j, int n, double min_eig, int16_t *du, int16_t *dv,
                      uint8_t *ok, int simd)
{
    int64_t tau = (int64_t)(min_eig * 16384.0 + 0.5);
#if RW_SIMD_X86
    if (simd && rw_simd_have_avx2()) {
        lk_avx2(j, n, tau, du, dv, ok);
        return;
    }
#endif
    (void)simd;
    lk_c(j, n, tau, du, dv, ok);
}

/* ---- the base flow's smoothness pull (Q12) ------------------------------ */

static inline int32_t s4_at(const int16_t *u, int w, int h, int x, int y)
{
    return u[(size_t)y * w + rw_clampi(x - 1, 0, w - 1)] +
           u[(size_t)y * w + rw_clampi(x + 1, 0, w - 1)] +
           u[(size_t)rw_clampi(y - 1, 0, h - 1) * w + x] +
           u[(size_t)rw_clampi(y + 1, 0, h - 1) * w + x];
}

static inline int16_t sat_q12(int64_t q)
{
    return (int16_t)(q > 32767 ? 32767 : (q < -32767 ? -32767 : q));
}

/* Row y of the plain pull: the interior from x0 (>= 1) and both ends. */
static RW_ALWAYS_INLINE void pull_hs_row(const int16_t *u0, int w, int h, int16_t *lu, int y,
                                         int x0)
{
    const int16_t *ru = u0 + (size_t)rw_clampi(y - 1, 0, h - 1) * w, *rc = u0 + (size_t)y * w;
    const int16_t *rd = u0 + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
    int16_t *o = lu + (size_t)y * w;
    if (w == 1) {
        o[0] = sat_q12(ru[0] + rd[0] - 2 * rc[0]);
        return;
    }
    o[0] = sat_q12(rc[1] + ru[0] + rd[0] - 3 * rc[0]);
    for (int x = x0; x < w - 1; x++)
        o[x] = sat_q12(rc[x - 1] + rc[x + 1] + ru[x] + rd[x] - 4 * rc[x]);
    o[w - 1] = sat_q12(rc[w - 2] + ru[w - 1] + rd[w - 1] - 3 * rc[w - 1]);
}

static RW_ALWAYS_INLINE void pull_hs_body(const int16_t *u0, int w, int h, int16_t *lu)
{
    for (int y = 0; y < h; y++)
        pull_hs_row(u0, w, h, lu, y, 1);
}

static void pull_hs_c(const int16_t *u0, int w, int h, int16_t *lu)
{
    pull_hs_body(u0, w, h, lu);
}

#if RW_SIMD_X86
RW_AVX2_FN static void pull_hs_avx2(const int16_t *u0, int w, int h, int16_t *lu)
{
    pull_hs_body(u0, w, h, lu);
}
#endif

#if RW_SIMD_NEON
static void pull_hs_neon(const int16_t *u0, int w, int h, int16_t *lu)
{
    for (int y = 0; y < h; y++) {
        const int16_t *ru = u0 + (size_t)rw_clampi(y - 1, 0, h - 1) * w, *rc = u0 + (size_t)y * w;
        const int16_t *rd = u0 + (size_t)rw_clampi(y + 1, 0, h - 1) * w;
        int x = rw_flow_pull_hs_run_neon(rc, ru, rd, w, lu + (size_t)y * w);
        pull_hs_row(u0, w, h, lu, y, x);
    }
}
#endif

void rw_flow_pull(const int16_t *u0, int w, int h, const rw_hs_solver *s, int16_t *lu)
{
    if (s->radius == 2) {
        /* (a1 m - a2 S4(m) + a0 u) - u, Q20 of Q10 -> Q12: >> 18, rounded */
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int xl = rw_clampi(x - 1, 0, w - 1), xr = rw_clampi(x + 1, 0, w - 1);
                int yu = rw_clampi(y - 1, 0, h - 1), yd = rw_clampi(y + 1, 0, h - 1);
                int64_t m = s4_at(u0, w, h, x, y);
                int64_t sm = (int64_t)s4_at(u0, w, h, xl, y) + s4_at(u0, w, h, xr, y) +
                             s4_at(u0, w, h, x, yu) + s4_at(u0, w, h, x, yd);
                int64_t uu = u0[(size_t)y * w + x];
                int64_t t = s->hor_a1 * m - s->hor_a2 * sm + (int64_t)s->hor_a0 * uu - uu * 1048576;
                lu[(size_t)y * w + x] = sat_q12((t + ((int64_t)1 << 17)) >> 18);
            }
        return;
    }
#if RW_SIMD_X86
    if (s->simd) {
        pull_hs_avx2(u0, w, h, lu);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (s->simd) {
        pull_hs_neon(u0, w, h, lu);
        return;
    }
#endif
    pull_hs_c(u0, w, h, lu);
}

/* ---- robust smoothness weights (rw_hs.h, rw_hs_level.wts) -------------- */

void rw_flow_robust_table(uint16_t *lut, int32_t wmin)
{
    for (int i = 0; i <= RW_FLOW_RLUT; i++) {
        double v = floor(32768.0 / sqrt(1.0 + i / 16.0) + 0.5);
        lut[i] = (uint16_t)(v < wmin ? wmin : v);
    }
}

/* The weight of the edge between two pixels of the base flow (Q10): 1 /
 * sqrt(1 + t), t = d^2 / eps^2 (d the flow difference across it) from the
 * table in steps of 1/16 (rounded down), t >= 256 at its end (the floor). */
static inline uint16_t edge_weight(int32_t du, int32_t dv, uint64_t lim, uint64_t inv,
                                   const uint16_t *lut)
{
    uint64_t d2 = (uint64_t)((int64_t)du * du + (int64_t)dv * dv);
    if (d2 >= lim)
        return lut[RW_FLOW_RLUT];
    return lut[(d2 * inv) >> 32]; /* d2 < 256 eps^2, inv = 2^36 / eps^2: < 2^44 */
}

/* Pass 1, one row: the weights of the right (raw[2i]) and lower (raw[2i+1])
 * edges of pixels [x0, w). */
static void edge_row_c(const int16_t *u0, const int16_t *v0, int w, int last, int x0, uint64_t lim,
                       uint64_t inv, const uint16_t *lut, uint16_t *raw)
{
    for (int x = x0; x < w; x++) {
        raw[2 * x] =
            x + 1 < w ? edge_weight(u0[x + 1] - u0[x], v0[x + 1] - v0[x], lim, inv, lut) : 32768;
        raw[2 * x + 1] =
            !last ? edge_weight(u0[x + w] - u0[x], v0[x + w] - v0[x], lim, inv, lut) : 32768;
    }
}

#if RW_SIMD_X86
/* edge_weight of 8 lanes (int32 differences): |du|, |dv| clamped to
 * L = 16 eps first (beyond it d^2 >= 256 eps^2, the floor, either way), so
 * d^2 < 2^25 is one pmaddwd of (du, dv) int16 pairs and the index
 * (d^2 inv) >> 32 one 32 x 32 -> 64-bit product per lane (inv < 2^32 for
 * eps >= 5): the same index and weight as edge_weight. */
RW_AVX2_FN static inline __m256i edge_w8(__m256i du, __m256i dv, __m256i L, __m256i nL,
                                         __m256i lim1, __m256i inv, __m256i wfloor,
                                         const uint16_t *lut)
{
    const __m256i m16 = _mm256_set1_epi32(0xFFFF);
    du = _mm256_min_epi32(_mm256_max_epi32(du, nL), L);
    dv = _mm256_min_epi32(_mm256_max_epi32(dv, nL), L);
    __m256i pr = _mm256_or_si256(_mm256_and_si256(du, m16), _mm256_slli_epi32(dv, 16));
    __m256i d2 = _mm256_madd_epi16(pr, pr);
    __m256i fl = _mm256_cmpgt_epi32(d2, lim1);
    __m256i pe = _mm256_srli_epi64(_mm256_mul_epu32(d2, inv), 32);
    __m256i po = _mm256_mul_epu32(_mm256_srli_epi64(d2, 32), inv);
    __m256i idx = _mm256_andnot_si256(fl, _mm256_blend_epi32(pe, po, 0xAA));
    __m256i g =
        _mm256_and_si256(_mm256_i32gather_epi32((const int *)(const void *)lut, idx, 2), m16);
    return _mm256_blendv_epi8(g, wfloor, fl);
}

RW_AVX2_FN static void edge_row_avx2(const int16_t *u0, const int16_t *v0, int w, int last,
                                     int32_t e, uint64_t lim, uint64_t inv, const uint16_t *lut,
                                     uint16_t *raw)
{
    const __m256i L = _mm256_set1_epi32(16 * e), nL = _mm256_set1_epi32(-16 * e);
    const __m256i lim1 = _mm256_set1_epi32((int32_t)lim - 1);
    const __m256i vinv = _mm256_set1_epi64x((long long)inv);
    const __m256i wfloor = _mm256_set1_epi32(lut[RW_FLOW_RLUT]), full = _mm256_set1_epi32(32768);
#define LD16(p) _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(const void *)(p)))
    int x = 0;
    for (; x + 8 < w; x += 8) {
        __m256i a = LD16(u0 + x), b = LD16(v0 + x);
        __m256i wh = edge_w8(_mm256_sub_epi32(LD16(u0 + x + 1), a),
                             _mm256_sub_epi32(LD16(v0 + x + 1), b), L, nL, lim1, vinv, wfloor, lut);
        __m256i wv =
            last ? full
                 : edge_w8(_mm256_sub_epi32(LD16(u0 + x + w), a),
                           _mm256_sub_epi32(LD16(v0 + x + w), b), L, nL, lim1, vinv, wfloor, lut);
        _mm256_storeu_si256((__m256i *)(void *)(raw + 2 * x),
                            _mm256_or_si256(wh, _mm256_slli_epi32(wv, 16)));
    }
#undef LD16
    edge_row_c(u0, v0, w, last, x, lim, inv, lut, raw);
}
#endif

/* Pass 2, one row (y: its row of raw; up: the row above, NULL at the top):
 * the normalised mantissa of W = wl + wr + wu + wd per pixel, then (after
 * the reciprocals) the weights. 1/W without division: W = m 2^(e - 31), m in
 * [2^31, 2^32), r = rw_recip_q30(m) ~ 2^62 / m, so 4 w / W in Q12 is
 * w r 2^14 / 2^(31 + e) = (w r) >> (17 + e). */
static RW_ALWAYS_INLINE uint32_t wsum(const uint16_t *raw, const uint16_t *up, int x, uint32_t *wl,
                                      uint32_t *wu)
{
    *wl = x > 0 ? raw[2 * x - 2] : 32768;
    *wu = up ? up[2 * x + 1] : 32768;
    return *wl + raw[2 * x] + *wu + raw[2 * x + 1]; /* Q15, 4 wmin = 2^13 .. 2^17 */
}

static RW_ALWAYS_INLINE int wexp(uint32_t W)
{
    return 13 + (W >= 1u << 14) + (W >= 1u << 15) + (W >= 1u << 16) + (W >= 1u << 17);
}

static RW_ALWAYS_INLINE void mant_row_body(const uint16_t *raw, const uint16_t *up, int x0, int x1,
                                           uint32_t *m)
{
    for (int x = x0; x < x1; x++) {
        uint32_t wl, wu, W = wsum(raw, up, x, &wl, &wu);
        m[x] = W << (31 - wexp(W));
    }
}

static RW_ALWAYS_INLINE void wts_row_body(const uint16_t *raw, const uint16_t *up, int x0, int x1,
                                          const uint32_t *r, int16_t *wts, uint16_t *fw)
{
    for (int x = x0; x < x1; x++) {
        uint32_t wl, wu, W = wsum(raw, up, x, &wl, &wu);
        int q = 17 + wexp(W);
        uint64_t half = (uint64_t)1 << (q - 1), rr = r[x];
        int32_t k0 = (int32_t)(((uint64_t)wl * rr + half) >> q);
        int32_t k1 = (int32_t)(((uint64_t)raw[2 * x] * rr + half) >> q);
        int32_t k2 = (int32_t)(((uint64_t)wu * rr + half) >> q);
        int16_t *k = wts + 4 * x;
        k[0] = (int16_t)k0;
        k[1] = (int16_t)k1;
        k[2] = (int16_t)k2;
        k[3] = (int16_t)(16384 - k0 - k1 - k2); /* the rest: they sum to 4.0 exactly */
        fw[x] = (uint16_t)((W + 2) >> 2);
    }
}

static void mant_row_c(const uint16_t *raw, const uint16_t *up, int w, uint32_t *m)
{
    mant_row_body(raw, up, 0, w, m);
}

static void wts_row_c(const uint16_t *raw, const uint16_t *up, int w, const uint32_t *r,
                      int16_t *wts, uint16_t *fw)
{
    wts_row_body(raw, up, 0, w, r, wts, fw);
}

#if RW_SIMD_X86
/* W of pixels x .. x + 7 (1 <= x, x + 8 <= w) from the row's (wr, wd)
 * pairs as uint32 lanes, and its exponent e (wexp). */
RW_AVX2_FN static inline __m256i wsum8(const uint16_t *raw, const uint16_t *up, int x, __m256i *wl,
                                       __m256i *wu, __m256i *cur)
{
    const __m256i m16 = _mm256_set1_epi32(0xFFFF);
    *cur = _mm256_loadu_si256((const __m256i *)(const void *)(raw + 2 * x));
    *wl =
        _mm256_and_si256(_mm256_loadu_si256((const __m256i *)(const void *)(raw + 2 * x - 2)), m16);
    *wu =
        up ? _mm256_srli_epi32(_mm256_loadu_si256((const __m256i *)(const void *)(up + 2 * x)), 16)
           : _mm256_set1_epi32(32768);
    return _mm256_add_epi32(_mm256_add_epi32(*wl, _mm256_and_si256(*cur, m16)),
                            _mm256_add_epi32(*wu, _mm256_srli_epi32(*cur, 16)));
}

RW_AVX2_FN static inline __m256i wexp8(__m256i W)
{
    __m256i c = _mm256_add_epi32(_mm256_cmpgt_epi32(W, _mm256_set1_epi32((1 << 14) - 1)),
                                 _mm256_cmpgt_epi32(W, _mm256_set1_epi32((1 << 15) - 1)));
    c = _mm256_add_epi32(c, _mm256_cmpgt_epi32(W, _mm256_set1_epi32((1 << 16) - 1)));
    c = _mm256_add_epi32(c, _mm256_cmpgt_epi32(W, _mm256_set1_epi32((1 << 17) - 1)));
    return _mm256_sub_epi32(_mm256_set1_epi32(13), c); /* the compares are -1 */
}

RW_AVX2_FN static void mant_row_avx2(const uint16_t *raw, const uint16_t *up, int w, uint32_t *m)
{
    int x = 1;
    for (; x + 8 <= w; x += 8) {
        __m256i wl, wu, cur, W = wsum8(raw, up, x, &wl, &wu, &cur);
        __m256i sh = _mm256_sub_epi32(_mm256_set1_epi32(31), wexp8(W));
        _mm256_storeu_si256((__m256i *)(void *)(m + x), _mm256_sllv_epi32(W, sh));
    }
    mant_row_body(raw, up, 0, 1, m);
    mant_row_body(raw, up, x, w, m);
}

/* (a b + 2^(q - 1)) >> q per uint32 lane: 64-bit products (a < 2^16,
 * b < 2^32), q per lane. */
RW_AVX2_FN static inline __m256i mul_shr8(__m256i a, __m256i b, __m256i qe, __m256i qo, __m256i he,
                                          __m256i ho)
{
    __m256i pe = _mm256_srlv_epi64(_mm256_add_epi64(_mm256_mul_epu32(a, b), he), qe);
    __m256i po = _mm256_srlv_epi64(
        _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), _mm256_srli_epi64(b, 32)), ho),
        qo);
    return _mm256_blend_epi32(pe, _mm256_slli_epi64(po, 32), 0xAA);
}

RW_AVX2_FN static void wts_row_avx2(const uint16_t *raw, const uint16_t *up, int w,
                                    const uint32_t *r, int16_t *wts, uint16_t *fw)
{
    const __m256i lo32 = _mm256_set1_epi64x(0xFFFFFFFFll), one = _mm256_set1_epi64x(1);
    const __m256i m16 = _mm256_set1_epi32(0xFFFF);
    int x = 1;
    for (; x + 8 <= w; x += 8) {
        __m256i wl, wu, cur, W = wsum8(raw, up, x, &wl, &wu, &cur);
        __m256i q = _mm256_add_epi32(wexp8(W), _mm256_set1_epi32(17));
        __m256i qe = _mm256_and_si256(q, lo32), qo = _mm256_srli_epi64(q, 32);
        __m256i he = _mm256_sllv_epi64(one, _mm256_sub_epi64(qe, one));
        __m256i ho = _mm256_sllv_epi64(one, _mm256_sub_epi64(qo, one));
        __m256i rr = _mm256_loadu_si256((const __m256i *)(const void *)(r + x));
        __m256i k0 = mul_shr8(wl, rr, qe, qo, he, ho);
        __m256i k1 = mul_shr8(_mm256_and_si256(cur, m16), rr, qe, qo, he, ho);
        __m256i k2 = mul_shr8(wu, rr, qe, qo, he, ho);
        __m256i k3 = _mm256_sub_epi32(_mm256_set1_epi32(16384),
                                      _mm256_add_epi32(_mm256_add_epi32(k0, k1), k2));
        __m256i a = _mm256_or_si256(k0, _mm256_slli_epi32(k1, 16));
        __m256i b = _mm256_or_si256(_mm256_and_si256(k2, m16), _mm256_slli_epi32(k3, 16));
        __m256i lo = _mm256_unpacklo_epi32(a, b), hi = _mm256_unpackhi_epi32(a, b);
        _mm256_storeu_si256((__m256i *)(void *)(wts + 4 * x),
                            _mm256_permute2x128_si256(lo, hi, 0x20));
        _mm256_storeu_si256((__m256i *)(void *)(wts + 4 * x + 16),
                            _mm256_permute2x128_si256(lo, hi, 0x31));
        __m256i f = _mm256_srli_epi32(_mm256_add_epi32(W, _mm256_set1_epi32(2)), 2);
        f = _mm256_permute4x64_epi64(_mm256_packus_epi32(f, f), 0x08);
        _mm_storeu_si128((__m128i *)(void *)(fw + x), _mm256_castsi256_si128(f));
    }
    wts_row_body(raw, up, 0, 1, r, wts, fw);
    wts_row_body(raw, up, x, w, r, wts, fw);
}
#endif

#if RW_SIMD_NEON
static void mant_row_neon(const uint16_t *raw, const uint16_t *up, int w, uint32_t *m)
{
    int x = rw_flow_mant_run_neon(raw, up, w, m);
    mant_row_body(raw, up, 0, 1, m);
    mant_row_body(raw, up, x, w, m);
}

static void wts_row_neon(const uint16_t *raw, const uint16_t *up, int w, const uint32_t *r,
                         int16_t *wts, uint16_t *fw)
{
    int x = rw_flow_wts_run_neon(raw, up, w, r, wts, fw);
    wts_row_body(raw, up, 0, 1, r, wts, fw);
    wts_row_body(raw, up, x, w, r, wts, fw);
}
#endif

void rw_flow_robust_weights(const int16_t *u0, const int16_t *v0, int w, int h, int32_t eps,
                            const uint16_t *lut, uint16_t *raw, int16_t *wts, uint16_t *fw,
                            uint32_t *scratch, int simd)
{
    uint64_t e = (uint64_t)(eps < 1 ? 1 : eps);
    uint64_t lim = 256 * e * e;                   /* t = 256 */
    uint64_t inv = ((uint64_t)1 << 36) / (e * e); /* 16 / eps^2 in Q32: once per call */
#if RW_SIMD_NEON
    int neon = simd && rw_simd_have_neon();
#endif
    simd = simd && rw_simd_have_avx2();
    for (int y = 0; y < h; y++) {
        size_t o = (size_t)y * w;
        int x0 = 0;
#if RW_SIMD_X86
        if (simd && e >= 5 && e <= 255) {
            edge_row_avx2(u0 + o, v0 + o, w, y + 1 == h, (int32_t)e, lim, inv, lut, raw + 2 * o);
            continue;
        }
#endif
#if RW_SIMD_NEON
        if (neon && e >= 5 && e <= 255)
            x0 = rw_flow_edge_run_neon(u0 + o, v0 + o, w, y + 1 == h, (int32_t)e, (uint32_t)lim,
                                       (uint32_t)inv, lut, raw + 2 * o);
#endif
        edge_row_c(u0 + o, v0 + o, w, y + 1 == h, x0, lim, inv, lut, raw + 2 * o);
    }
    uint32_t *m = scratch, *r = scratch + w;
    for (int y = 0; y < h; y++) {
        size_t o = (size_t)y * w;
        const uint16_t *rw = raw + 2 * o, *up = y > 0 ? raw + 2 * (o - (size_t)w) : NULL;
#if RW_SIMD_NEON
        if (neon) {
            mant_row_neon(rw, up, w, m);
            rw_recip_q30_row(m, r, w, 1);
            wts_row_neon(rw, up, w, r, wts + 4 * o, fw + o);
            continue;
        }
#endif
        RW_SIMD_CALL(simd, mant_row, (rw, up, w, m));
        rw_recip_q30_row(m, r, w, simd);
        RW_SIMD_CALL(simd, wts_row, (rw, up, w, r, wts + 4 * o, fw + o));
    }
}

/* The weights are >= 0 and sum to 2^14, and |u0_q - u0| < 2^16, so the
 * weighted sum stays below 2^30: 32-bit arithmetic. Rows clamped at the
 * top and bottom, the row's ends handled apart, so the loop vectorises. */
static inline int16_t pull_w_px(int32_t c, int32_t l, int32_t r, int32_t u, int32_t d,
                                const int16_t *k)
{
    int32_t t = k[0] * (l - c) + k[1] * (r - c) + k[2] * (u - c) + k[3] * (d - c);
    t = (t + 2048) >> 12;
    return (int16_t)(t > 32767 ? 32767 : (t < -32767 ? -32767 : t));
}

/* Row y of the weighted pull: pixels [x0, w - 1) of the interior and both
 * ends (x0 >= 1). */
static RW_ALWAYS_INLINE void pull_w_row(const int16_t *u0, int w, int h, const int16_t *wts,
                                        int16_t *lu, int y, int x0)
{
    const int16_t *rc = u0 + (size_t)y * w;
    const int16_t *ru = u0 + (size_t)(y > 0 ? y - 1 : 0) * w;
    const int16_t *rd = u0 + (size_t)(y + 1 < h ? y + 1 : h - 1) * w;
    const int16_t *k = wts + (size_t)y * w * 4;
    int16_t *o = lu + (size_t)y * w;
    for (int x = x0; x + 1 < w; x++)
        o[x] = pull_w_px(rc[x], rc[x - 1], rc[x + 1], ru[x], rd[x], k + 4 * x);
    o[0] = pull_w_px(rc[0], rc[0], rc[w > 1 ? 1 : 0], ru[0], rd[0], k);
    if (w > 1)
        o[w - 1] =
            pull_w_px(rc[w - 1], rc[w - 2], rc[w - 1], ru[w - 1], rd[w - 1], k + 4 * (w - 1));
}

static RW_ALWAYS_INLINE void pull_w_body(const int16_t *u0, int w, int h, const int16_t *wts,
                                         int16_t *lu)
{
    for (int y = 0; y < h; y++)
        pull_w_row(u0, w, h, wts, lu, y, 1);
}

static void pull_w_c(const int16_t *u0, int w, int h, const int16_t *wts, int16_t *lu)
{
    pull_w_body(u0, w, h, wts, lu);
}

#if RW_SIMD_X86
/* 8 pixels of pull_w_px: as the weights sum to 2^14 exactly,
 * sum k (n - c) = sum k n - 2^14 c, and with the neighbours interleaved
 * (l, r, u, d) per pixel as the weights are, sum k n is one pmaddwd and a
 * horizontal add (|.| < 2^29, exact): the same value in int32. */
RW_AVX2_FN static inline __m128i pull_w8(const int16_t *rc, const int16_t *ru, const int16_t *rd,
                                         const int16_t *k)
{
#define L128(p) _mm_loadu_si128((const __m128i *)(const void *)(p))
    __m128i l = L128(rc - 1), r = L128(rc + 1), u = L128(ru), d = L128(rd);
    __m128i lr0 = _mm_unpacklo_epi16(l, r), lr1 = _mm_unpackhi_epi16(l, r);
    __m128i ud0 = _mm_unpacklo_epi16(u, d), ud1 = _mm_unpackhi_epi16(u, d);
    __m128i m0 = _mm_madd_epi16(_mm_unpacklo_epi32(lr0, ud0), L128(k));
    __m128i m1 = _mm_madd_epi16(_mm_unpackhi_epi32(lr0, ud0), L128(k + 8));
    __m128i m2 = _mm_madd_epi16(_mm_unpacklo_epi32(lr1, ud1), L128(k + 16));
    __m128i m3 = _mm_madd_epi16(_mm_unpackhi_epi32(lr1, ud1), L128(k + 24));
    __m256i sk = _mm256_set_m128i(_mm_hadd_epi32(m2, m3), _mm_hadd_epi32(m0, m1));
    __m256i t = _mm256_sub_epi32(sk, _mm256_slli_epi32(_mm256_cvtepi16_epi32(L128(rc)), 14));
    t = _mm256_srai_epi32(_mm256_add_epi32(t, _mm256_set1_epi32(2048)), 12);
    t = _mm256_min_epi32(_mm256_max_epi32(t, _mm256_set1_epi32(-32767)), _mm256_set1_epi32(32767));
    return _mm_packs_epi32(_mm256_castsi256_si128(t), _mm256_extracti128_si256(t, 1));
#undef L128
}

RW_AVX2_FN static void pull_w_avx2(const int16_t *u0, int w, int h, const int16_t *wts, int16_t *lu)
{
    for (int y = 0; y < h; y++) {
        const int16_t *rc = u0 + (size_t)y * w;
        const int16_t *ru = u0 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const int16_t *rd = u0 + (size_t)(y + 1 < h ? y + 1 : h - 1) * w;
        const int16_t *k = wts + (size_t)y * w * 4;
        int x = 1;
        for (; x + 9 <= w; x += 8)
            _mm_storeu_si128((__m128i *)(void *)(lu + (size_t)y * w + x),
                             pull_w8(rc + x, ru + x, rd + x, k + 4 * x));
        pull_w_row(u0, w, h, wts, lu, y, x);
    }
}
#endif

#if RW_SIMD_NEON
static void pull_w_neon(const int16_t *u0, int w, int h, const int16_t *wts, int16_t *lu)
{
    for (int y = 0; y < h; y++) {
        const int16_t *rc = u0 + (size_t)y * w;
        const int16_t *ru = u0 + (size_t)(y > 0 ? y - 1 : 0) * w;
        const int16_t *rd = u0 + (size_t)(y + 1 < h ? y + 1 : h - 1) * w;
        int x = rw_flow_pull_w_run_neon(rc, ru, rd, wts + (size_t)y * w * 4, w, lu + (size_t)y * w);
        pull_w_row(u0, w, h, wts, lu, y, x);
    }
}
#endif

void rw_flow_pull_weighted(const int16_t *u0, int w, int h, const int16_t *wts, int16_t *lu,
                           int simd)
{
#if RW_SIMD_X86
    if (simd) {
        pull_w_avx2(u0, w, h, wts, lu);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (simd) {
        pull_w_neon(u0, w, h, wts, lu);
        return;
    }
#endif
    (void)simd;
    pull_w_c(u0, w, h, wts, lu);
}

/* ---- confidence --------------------------------------------------------- *
 * Texture: the structure tensor of frame 0 (central differences of S, Q8)
 * summed over 4x4 blocks; t = det / trace per block (division-free ratio),
 * score 255 t / (t + tau), the same for the block's pixels. Residual: a
 * plane |S1(x + u) - S0(x)| (rw_flow_residual) against rmax, with a
 * precomputed reciprocal; glare: either frame >= 250. */

/* The block rows from row y0 to row y1 (y0 a multiple of 4; y1 too, or h):
 * each reads the frames' rows around it and its own rows of res and oob,
 * so row bands of whole block rows may run at the same time. */
static RW_ALWAYS_INLINE void conf_body(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                                       const uint8_t *oob, int w, int h, uint64_t tau,
                                       uint32_t rmax, uint32_t rrec, uint8_t *conf, int32_t *col,
                                       uint8_t *ts, int simd, int y0, int y1)
{
    const uint16_t glare = 250 * 256;
    int nb = (w + 3) / 4;
    uint8_t *tsx = ts + nb; /* the block scores expanded to pixels */
    for (int by = y0; by < y1; by += 4) {
        int ye = by + 4 < h ? by + 4 : h;
        /* column sums over the block row of gx^2, gx gy, gy^2, gradients in
         * Q7 (central differences / 4 of Q8): |g|^2 < 2^28, 4 rows < 2^30 */
        for (int x = 0; x < 3 * w; x++)
            col[x] = 0;
        for (int y = by; y < ye; y++) {
            const uint16_t *r = s0 + (size_t)y * w;
            const uint16_t *ru = s0 + (size_t)(y > 0 ? y - 1 : 0) * w;
            const uint16_t *rd = s0 + (size_t)(y < h - 1 ? y + 1 : h - 1) * w;
            for (int x = 0; x < w; x++) {
                if (x == 1 && w > 2) { /* the interior, no clamps: it vectorises */
                    for (; x < w - 1; x++) {
                        int32_t gx = (r[x + 1] - r[x - 1] + 2) >> 2, gy = (rd[x] - ru[x] + 2) >> 2;
                        col[x] += gx * gx;
                        col[w + x] += gx * gy;
                        col[2 * w + x] += gy * gy;
                    }
                }
                int xl = x > 0 ? x - 1 : 0, xr = x < w - 1 ? x + 1 : w - 1;
                int32_t gx = (r[xr] - r[xl] + 2) >> 2, gy = (rd[x] - ru[x] + 2) >> 2;
                col[x] += gx * gx;
                col[w + x] += gx * gy;
                col[2 * w + x] += gy * gy;
            }
        }
        /* per block: t / (t + tau) = det / (det + tau tr), one ratio; the
         * ratios of up to 64 blocks at a time (their reciprocals by AVX2 or
         * NEON) */
        for (int b0 = 0; b0 < nb; b0 += 64) {
            uint64_t num[64], den[64], q[64];
            int m = nb - b0 < 64 ? nb - b0 : 64;
            for (int i = 0; i < m; i++) {
                int b = b0 + i;
                int64_t a = 0, bb = 0, c = 0;
                int xe = 4 * b + 4 < w ? 4 * b + 4 : w;
                for (int x = 4 * b; x < xe; x++) {
                    a += col[x];
                    bb += col[w + x];
                    c += col[2 * w + x];
                }
                /* per-pixel mean of the 16, (grey/px)^2 2^14: Q14 sum >> 4 */
                int64_t det = (a >> 4) * (c >> 4) - (bb >> 4) * (bb >> 4), tr = (a + c) >> 4;
                int ok = det > 0 && tr > 0;
                num[i] = ok ? (uint64_t)det : 0; /* 0: the score is 0 */
                den[i] = ok ? (uint64_t)det + tau * (uint64_t)tr : 1;
            }
            rw_ratio64_batch(num, den, m, 8, 255, 2, q, simd);
            for (int i = 0; i < m; i++)
                ts[b0 + i] = (uint8_t)q[i];
        }
        for (int x = 0; x < w; x++)
            tsx[x] = ts[x >> 2];
        for (int y = by; y < ye; y++) {
            const uint16_t *a = s0 + (size_t)y * w, *b1 = s1 + (size_t)y * w;
            const uint16_t *rr = res + (size_t)y * w;
            const uint8_t *ob = oob + (size_t)y * w;
            uint8_t *o = conf + (size_t)y * w;
            for (int x = 0; x < w; x++) {
                uint32_t ares = rr[x] < rmax ? rr[x] : rmax;
                uint32_t rs = 256 - ((ares * rrec) >> 16); /* 0 at rmax */
                uint32_t v = (tsx[x] * rs + 128) >> 8;
                int bad = ob[x] | (a[x] >= glare) | (b1[x] >= glare);
                o[x] = (uint8_t)(bad ? 0 : (v > 255 ? 255 : v));
            }
        }
    }
}

static void conf_c(const uint16_t *s0, const uint16_t *s1, const uint16_t *res, const uint8_t *oob,
                   int w, int h, uint64_t tau, uint32_t rmax, uint32_t rrec, uint8_t *conf,
                   int32_t *col, uint8_t *ts, int y0, int y1)
{
    conf_body(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, 0, y0, y1);
}

#if RW_SIMD_X86
RW_AVX2_FN static void conf_avx2(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                                 const uint8_t *oob, int w, int h, uint64_t tau, uint32_t rmax,
                                 uint32_t rrec, uint8_t *conf, int32_t *col, uint8_t *ts, int y0,
                                 int y1)
{
    conf_body(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, 1, y0, y1);
}
#endif

#if RW_SIMD_NEON
/* the block ratios' reciprocals by rw_recip_q30_row's NEON kernel */
static void conf_neon(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                      const uint8_t *oob, int w, int h, uint64_t tau, uint32_t rmax, uint32_t rrec,
                      uint8_t *conf, int32_t *col, uint8_t *ts, int y0, int y1)
{
    conf_body(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, 1, y0, y1);
}
#endif

void rw_flow_confidence(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                        const uint8_t *oob, int w, int h, double texture, double residual,
                        uint8_t *conf, int32_t *col, uint8_t *ts, int simd)
{
    rw_flow_confidence_rows(s0, s1, res, oob, w, h, texture, residual, conf, col, ts, simd, 0, h);
}

void rw_flow_confidence_rows(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                             const uint8_t *oob, int w, int h, double texture, double residual,
                             uint8_t *conf, int32_t *col, uint8_t *ts, int simd, int y0, int y1)
{
    /* the block tensor is the per-pixel mean in (grey/px)^2 2^14: Q8
     * gradients squared (2^16) summed over 16 pixels (2^4), >> 6 */
    uint64_t tau = (uint64_t)(texture * 16384.0 + 0.5);
    uint32_t rmax = (uint32_t)(residual * 256.0 + 0.5);
    if (rmax < 1)
        rmax = 1;
    /* 256 / rmax in Q16, once (ares <= rmax, so ares rrec < 2^25) */
    uint32_t rrec = (uint32_t)((256.0 * 65536.0) / rmax + 0.5);
#if RW_SIMD_X86
    if (simd && rw_simd_have_avx2()) {
        conf_avx2(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, y0, y1);
        return;
    }
#endif
#if RW_SIMD_NEON
    if (simd && rw_simd_have_neon()) {
        conf_neon(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, y0, y1);
        return;
    }
#endif
    (void)simd;
    conf_c(s0, s1, res, oob, w, h, tau, rmax, rrec, conf, col, ts, y0, y1);
}
