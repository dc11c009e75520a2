/* rw_convert.c - area downscaling and colour conversion (see rw_convert.h;
 * the HSV pass 2 has an AArch64 NEON kernel, rw_convert_neon.c). */
#include "rw_convert.h"

#include <string.h>

#include "rw_convert_neon.h" /* the NEON pass 2 (AArch64) */
#include "rw_error.h"
#include "rw_fixed.h"
#include "rw_simd.h"

void rw_work_size(int in_w, int in_h, int max_side, int *w, int *h)
{
    int longer = in_w > in_h ? in_w : in_h;
    if (longer <= max_side) {
        *w = in_w;
        *h = in_h;
        return;
    }
    /* Round to nearest, at least 1. Integer arithmetic keeps it exact. */
    *w = (int)(((long long)in_w * max_side * 2 + longer) / (2LL * longer));
    *h = (int)(((long long)in_h * max_side * 2 + longer) / (2LL * longer));
    if (*w < 1)
        *w = 1;
    if (*h < 1)
        *h = 1;
}

/* Taps of an area resampler from n_in samples to n_out (n_out <= n_in),
 * where the input covers [0, span) in output-relative units. */
static int max_taps(int n_in, int n_out)
{
    return n_in / n_out + 2;
}

void rw_convert_layout(rw_convert *c, rw_arena *a, int in_w, int in_h, int w, int h)
{
    rw_convert_layout_bands(c, a, in_w, in_h, w, h, 1);
}

void rw_convert_layout_bands(rw_convert *c, rw_arena *a, int in_w, int in_h, int w, int h,
                             int nbands)
{
    if (nbands < 1)
        nbands = 1;
    c->nbands = nbands;
    c->in_w = in_w;
    c->in_h = in_h;
    c->w = w;
    c->h = h;
    int cw = (in_w + 1) / 2, ch = (in_h + 1) / 2;
    c->max_taps_x = max_taps(in_w, w);
    c->max_taps_y = max_taps(in_h, h);
    c->tx = rw_arena_array(a, (size_t)w, sizeof *c->tx);
    c->ty = rw_arena_array(a, (size_t)h, sizeof *c->ty);
    c->tcx = rw_arena_array(a, (size_t)w, sizeof *c->tcx);
    c->tcy = rw_arena_array(a, (size_t)h, sizeof *c->tcy);
    c->wx = rw_arena_array(a, (size_t)w * c->max_taps_x, sizeof *c->wx);
    c->wy = rw_arena_array(a, (size_t)h * c->max_taps_y, sizeof *c->wy);
    c->wcx = rw_arena_array(a, (size_t)w * max_taps(cw, w < cw ? w : cw), sizeof *c->wcx);
    c->wcy = rw_arena_array(a, (size_t)h * max_taps(ch, h < ch ? h : ch), sizeof *c->wcy);
    /* the row scratch, one set per band */
    size_t nw = (size_t)w * nbands;
    c->row = rw_arena_array(a, nw, sizeof *c->row);
    c->acc = rw_arena_array(a, nw, sizeof *c->acc);
    c->rr = rw_arena_alloc(a, nw);
    c->gg = rw_arena_alloc(a, nw);
    c->bb = rw_arena_alloc(a, nw);
    c->num = rw_arena_array(a, nw, sizeof *c->num);
    size_t n = (size_t)w * h;
    c->p0 = rw_arena_alloc(a, n);
    c->p1 = rw_arena_alloc(a, n);
    c->p2 = rw_arena_alloc(a, n);
    c->gray = rw_arena_alloc(a, n);
    c->hue2 = rw_arena_alloc(a, n);
    c->sat = rw_arena_alloc(a, n);
    c->val = rw_arena_alloc(a, n);
}

/* Output i covers input [i*s, (i+1)*s) with s = n_in_luma / n_out, mapped to
 * a plane of n_plane samples by factor div (1 luma, 2 chroma). Weights are
 * cumulative-rounded so they sum to exactly 65536. (Start-up only: the
 * division and floating point here are not in the frame loop.) */
static void build_taps(rw_taps *t, uint32_t *wts, int n_out, int n_in_luma, int n_plane, int div)
{
    double s = (double)n_in_luma / n_out / div;
    int woff = 0;
    for (int i = 0; i < n_out; i++) {
        double a = i * s, b = (i + 1) * s;
        if (b > n_plane)
            b = n_plane;
        if (a > b - 1e-9)
            a = b - 1e-9 > 0 ? b - 1e-9 : 0;
        int j0 = (int)a, j1 = (int)(b - 1e-12);
        if (j1 >= n_plane)
            j1 = n_plane - 1;
        if (j1 < j0)
            j1 = j0;
        t[i].start = j0;
        t[i].n = j1 - j0 + 1;
        t[i].woff = woff;
        double len = b - a, cum = 0;
        uint32_t prev = 0;
        for (int j = j0; j <= j1; j++) {
            double lo = j > a ? j : a, hi = j + 1 < b ? j + 1 : b;
            cum += (hi - lo) / len;
            uint32_t q = j == j1 ? 65536u : (uint32_t)(cum * 65536.0 + 0.5);
            if (q < prev)
                q = prev;
            wts[woff++] = q - prev;
            prev = q;
        }
    }
}

void rw_convert_init(rw_convert *c)
{
    int cw = (c->in_w + 1) / 2, ch = (c->in_h + 1) / 2;
    build_taps(c->tx, c->wx, c->w, c->in_w, c->in_w, 1);
    build_taps(c->ty, c->wy, c->h, c->in_h, c->in_h, 1);
    build_taps(c->tcx, c->wcx, c->w, c->in_w, cw, 2);
    build_taps(c->tcy, c->wcy, c->h, c->in_h, ch, 2);
    c->simd = rw_simd_have(); /* AVX2 on x86-64, NEON on AArch64 */
    c->recip[0] = 0;
    for (int i = 1; i < 256; i++)
        c->recip[i] = (65536u + (uint32_t)i / 2) / (uint32_t)i;
}

/* Resample one plane. src points at sample 0 of the plane; pixel (x, y) is
 * at src[y * stride + x * pitch]. */
/* 1 when every output sample takes exactly one input sample (identity or
 * pure upsampling, e.g. 4:2:0 chroma at the luma's size). */
static int single_taps(const rw_taps *t, const uint32_t *wts, int n)
{
    for (int i = 0; i < n; i++)
        if (t[i].n != 1 || wts[t[i].woff] != 65536u)
            return 0;
    return 1;
}

/* o[x] = r[x / 2]: each input sample twice. */
static void dup_run(int w, const uint8_t *restrict r, uint8_t *restrict o)
{
    int k = 0;
    for (; 2 * k + 1 < w; k++) {
        o[2 * k] = r[k];
        o[2 * k + 1] = r[k];
    }
    if (2 * k < w)
        o[2 * k] = r[k];
}

/* Output rows y0 .. y1 - 1, with band `band`'s scratch. */
static void resample(const rw_convert *c, const uint8_t *src, int stride, int pitch,
                     const rw_taps *tx, const uint32_t *wx, const rw_taps *ty, const uint32_t *wy,
                     uint8_t *out, int y0, int y1, int band)
{
    int w = c->w;
    uint32_t *row = c->row + (size_t)band * w;
    uint64_t *acc = c->acc + (size_t)band * w;
    if (single_taps(tx, wx, w) && single_taps(ty, wy, c->h)) {
        /* Same result as the weighted sums below (weights 65536), by copy:
         * a row that takes the same input row as the one above is that row
         * (4:2:0 chroma at the luma's size: every other row; the band's
         * first row is made, the row above is another band's), and the
         * common column patterns (identity, every input column twice) are
         * loops without the tap table. */
        int ident = pitch == 1, twice = pitch == 1;
        for (int x = 0; x < w; x++) {
            ident &= tx[x].start == x;
            twice &= tx[x].start == x / 2;
        }
        for (int y = y0; y < y1; y++) {
            const uint8_t *r = src + (size_t)ty[y].start * stride;
            uint8_t *o = out + (size_t)y * w;
            if (y > y0 && ty[y].start == ty[y - 1].start)
                memcpy(o, o - w, (size_t)w);
            else if (ident)
                memcpy(o, r, (size_t)w);
            else if (twice)
                dup_run(w, r, o);
            else
                for (int x = 0; x < w; x++)
                    o[x] = r[(size_t)tx[x].start * pitch];
        }
        return;
    }
    for (int y = y0; y < y1; y++) {
        memset(acc, 0, (size_t)w * sizeof *acc);
        const rw_taps *vt = &ty[y];
        for (int k = 0; k < vt->n; k++) {
            const uint8_t *r = src + (size_t)(vt->start + k) * stride;
            uint64_t wv = wy[vt->woff + k];
            for (int x = 0; x < w; x++) {
                const rw_taps *ht = &tx[x];
                const uint8_t *p = r + (size_t)ht->start * pitch;
                const uint32_t *ww = wx + ht->woff;
                uint32_t s = 0; /* Q16 * 8 bit: at most 255 * 65536 */
                for (int j = 0; j < ht->n; j++)
                    s += ww[j] * p[j * pitch];
                row[x] = (s + 128) >> 8; /* Q8 */
                acc[x] += wv * row[x];   /* Q24 */
            }
        }
        uint8_t *o = out + (size_t)y * w;
        for (int x = 0; x < w; x++)
            o[x] = (uint8_t)((acc[x] + (1u << 23)) >> 24);
    }
}

/* YCbCr -> RGB, Q8 BT.601 coefficients, saturated. */
static inline void ycc_to_rgb(int Y, int cb, int cr, int full, int *r, int *g, int *b)
{
    cb -= 128;
    cr -= 128;
    int yy;
    if (full) {
        yy = Y * 256;
        *r = (yy + 359 * cr + 128) >> 8;
        *g = (yy - 88 * cb - 183 * cr + 128) >> 8;
        *b = (yy + 454 * cb + 128) >> 8;
    } else {
        yy = (Y - 16) * 298;
        *r = (yy + 409 * cr + 128) >> 8;
        *g = (yy - 100 * cb - 208 * cr + 128) >> 8;
        *b = (yy + 516 * cb + 128) >> 8;
    }
    *r = rw_satu8_int(*r);
    *g = rw_satu8_int(*g);
    *b = rw_satu8_int(*b);
}


/* RGB -> HSV with the reciprocal table (hue in degrees/2, 0..179), one row
 * in two passes. Pass 1 (vectorised: selects only, restrict buffers): v =
 * max, d = max - min (kept in s), the hue's sector (0, 60, 120 half degrees,
 * kept in h2) and numerator (num); the sector is a select, not a jump: on
 * real video which channel is largest changes from pixel to pixel, and a
 * branch there was mispredicted about half the time. Pass 2 (two lookups in
 * the reciprocal table: lane inserts in the AVX2 build, lane loads in the
 * NEON kernel, scalar in the baseline):
 * s = 255 d / max and the hue = sector + 30 num / d, each in Q16 rounded half
 * up (arithmetic shift, as every compiler ripwatch supports implements it for
 * negative values), in place. With d = 0 the table gives 0, the sector is
 * red's and the numerator 0, so the hue is 0 without a test. The same bits as
 * the per-pixel branching form it replaced (test_convert: every RGB). */
static RW_ALWAYS_INLINE void hsv_pass1(int n, const uint8_t *restrict r, const uint8_t *restrict g,
                                       const uint8_t *restrict b, uint8_t *restrict h2,
                                       uint8_t *restrict dd, uint8_t *restrict v,
                                       int16_t *restrict num)
{
    /* 8- and 16-bit variables, so that the vectoriser works in byte and
     * 16-bit lanes (int would make it 32-bit: twice the instructions) */
    for (int i = 0; i < n; i++) {
        uint8_t R = r[i], G = g[i], B = b[i];
        uint8_t mx = R > G ? R : G;
        mx = mx > B ? mx : B;
        uint8_t mn = R < G ? R : G;
        mn = mn < B ? mn : B;
        int16_t nr = (int16_t)((int16_t)G - (int16_t)B), ng = (int16_t)((int16_t)B - (int16_t)R),
                nb = (int16_t)((int16_t)R - (int16_t)G);
        uint8_t is_r = mx == R, is_g = mx == G;
        num[i] = is_r ? nr : (is_g ? ng : nb);
        h2[i] = (uint8_t)(is_r ? 0 : (is_g ? 60 : 120));
        dd[i] = (uint8_t)(mx - mn);
        v[i] = mx;
    }
}

static RW_ALWAYS_INLINE void hsv_pass2(int n, const uint32_t *restrict recip,
                                       const int16_t *restrict num, const uint8_t *restrict v,
                                       uint8_t *restrict h2, uint8_t *restrict s)
{
    for (int i = 0; i < n; i++) {
        uint32_t d = s[i]; /* pass 1 left d here */
        s[i] = (uint8_t)((255u * d * recip[v[i]] + 32768u) >> 16);
        int32_t h = h2[i] + ((30 * num[i] * (int32_t)recip[d] + 32768) >> 16);
        h += h < 0 ? 180 : 0;
        h -= h >= 180 ? 180 : 0;
        h2[i] = (uint8_t)h;
    }
}

/* One pixel through the same two passes (for tests: every RGB triple). */
void rw_rgb_to_hsv(const uint32_t recip[256], int r, int g, int b, uint8_t *h2, uint8_t *s,
                   uint8_t *v)
{
    uint8_t R = (uint8_t)r, G = (uint8_t)g, B = (uint8_t)b;
    int16_t num;
    hsv_pass1(1, &R, &G, &B, h2, s, v, &num);
    hsv_pass2(1, recip, &num, v, h2, s);
}

/* YCbCr rows to RGB rows (vectorised; full is a constant per instance). */
static RW_ALWAYS_INLINE void ycc_rows(int n, const uint8_t *restrict Y, const uint8_t *restrict cb,
                                      const uint8_t *restrict cr, int full, uint8_t *restrict r,
                                      uint8_t *restrict g, uint8_t *restrict b)
{
    for (int i = 0; i < n; i++) {
        int R, G, B;
        ycc_to_rgb(Y[i], cb[i], cr[i], full, &R, &G, &B);
        r[i] = (uint8_t)R;
        g[i] = (uint8_t)G;
        b[i] = (uint8_t)B;
    }
}

/* The HSV of output row o (offset) from RGB rows r, g, b (num: the band's);
 * neon: pass 2 by its NEON kernel first (AArch64). */
static RW_ALWAYS_INLINE void hsv_row(rw_convert *c, size_t o, const uint8_t *r, const uint8_t *g,
                                     const uint8_t *b, int16_t *num, int neon)
{
    hsv_pass1(c->w, r, g, b, c->hue2 + o, c->sat + o, c->val + o, num);
    int i = 0;
#if RW_SIMD_NEON
    if (neon)
        i = rw_hsv_pass2_neon(c->w, c->recip, num, c->val + o, c->hue2 + o, c->sat + o);
#endif
    (void)neon;
    hsv_pass2(c->w - i, c->recip, num + i, c->val + o + i, c->hue2 + o + i, c->sat + o + i);
}

static RW_ALWAYS_INLINE void hsv_rows_body(rw_convert *c, int full, int y0, int y1, int band,
                                           int neon)
{
    int w = c->w;
    size_t bo = (size_t)band * w;
    uint8_t *rr = c->rr + bo, *gg = c->gg + bo, *bb = c->bb + bo;
    for (int y = y0; y < y1; y++) {
        size_t o = (size_t)y * w;
        if (full)
            ycc_rows(w, c->p0 + o, c->p1 + o, c->p2 + o, 1, rr, gg, bb);
        else
            ycc_rows(w, c->p0 + o, c->p1 + o, c->p2 + o, 0, rr, gg, bb);
        hsv_row(c, o, rr, gg, bb, c->num + bo, neon);
    }
}

static RW_ALWAYS_INLINE void bgr_rows_body(rw_convert *c, int y0, int y1, int band, int neon)
{
    for (int y = y0; y < y1; y++) {
        size_t o = (size_t)y * c->w;
        /* p0 = B, p1 = G, p2 = R */
        hsv_row(c, o, c->p2 + o, c->p1 + o, c->p0 + o, c->num + (size_t)band * c->w, neon);
    }
}

/* The HSV rows compiled twice (rw_simd.h): the AVX2 build vectorises pass
 * 2 around its table lookups too; on AArch64 a third instance takes pass
 * 2's NEON kernel (rw_convert_neon.c); c->simd picks (the same bits:
 * test_convert). */
RW_SIMD_PAIR(hsv_rows, (rw_convert * c, int full, int y0, int y1, int band),
             (c, full, y0, y1, band, 0))
RW_SIMD_PAIR(bgr_rows, (rw_convert * c, int y0, int y1, int band), (c, y0, y1, band, 0))
#if RW_SIMD_NEON
static void hsv_rows_neon(rw_convert *c, int full, int y0, int y1, int band)
{
    hsv_rows_body(c, full, y0, y1, band, 1);
}

static void bgr_rows_neon(rw_convert *c, int y0, int y1, int band)
{
    bgr_rows_body(c, y0, y1, band, 1);
}
#endif

int rw_convert_check(const rw_convert *c, const rw_frame *f)
{
    if (f->width != c->in_w || f->height != c->in_h)
        return RW_ESIZE;
    switch (f->fmt) {
    case RW_PIX_GRAY8:
    case RW_PIX_YUV420:
    case RW_PIX_YUV444:
    case RW_PIX_BGR24:
        return RW_OK;
    default:
        return RW_EINVAL;
    }
}

void rw_convert_rows(rw_convert *c, const rw_frame *f, int y0, int y1, int band)
{
    size_t o = (size_t)y0 * c->w, n = (size_t)(y1 - y0) * c->w;
    int full = f->full_range;
    switch (f->fmt) {
    case RW_PIX_GRAY8:
        resample(c, f->plane[0], f->stride[0], 1, c->tx, c->wx, c->ty, c->wy, c->gray, y0, y1,
                 band);
        memset(c->p1 + o, 128, n);
        memset(c->p2 + o, 128, n);
        memcpy(c->p0 + o, c->gray + o, n);
        break;
    case RW_PIX_YUV420:
        resample(c, f->plane[0], f->stride[0], 1, c->tx, c->wx, c->ty, c->wy, c->p0, y0, y1, band);
        resample(c, f->plane[1], f->stride[1], 1, c->tcx, c->wcx, c->tcy, c->wcy, c->p1, y0, y1,
                 band);
        resample(c, f->plane[2], f->stride[2], 1, c->tcx, c->wcx, c->tcy, c->wcy, c->p2, y0, y1,
                 band);
        memcpy(c->gray + o, c->p0 + o, n);
        break;
    case RW_PIX_YUV444:
        resample(c, f->plane[0], f->stride[0], 1, c->tx, c->wx, c->ty, c->wy, c->p0, y0, y1, band);
        resample(c, f->plane[1], f->stride[1], 1, c->tx, c->wx, c->ty, c->wy, c->p1, y0, y1, band);
        resample(c, f->plane[2], f->stride[2], 1, c->tx, c->wx, c->ty, c->wy, c->p2, y0, y1, band);
        memcpy(c->gray + o, c->p0 + o, n);
        break;
    case RW_PIX_BGR24:
        /* p0 = B, p1 = G, p2 = R */
        resample(c, f->plane[0], f->stride[0], 3, c->tx, c->wx, c->ty, c->wy, c->p0, y0, y1, band);
        resample(c, f->plane[0] + 1, f->stride[0], 3, c->tx, c->wx, c->ty, c->wy, c->p1, y0, y1,
                 band);
        resample(c, f->plane[0] + 2, f->stride[0], 3, c->tx, c->wx, c->ty, c->wy, c->p2, y0, y1,
                 band);
        for (size_t i = o; i < o + n; i++)
            c->gray[i] = (uint8_t)((77 * c->p2[i] + 150 * c->p1[i] + 29 * c->p0[i] + 128) >> 8);
#if RW_SIMD_NEON
        if (c->simd) {
            bgr_rows_neon(c, y0, y1, band);
            return;
        }
#endif
        RW_SIMD_CALL(c->simd, bgr_rows, (c, y0, y1, band));
        return;
    default:
        return;
    }
#if RW_SIMD_NEON
    if (c->simd) {
        hsv_rows_neon(c, full, y0, y1, band);
        return;
    }
#endif
    RW_SIMD_CALL(c->simd, hsv_rows, (c, full, y0, y1, band));
}

int rw_convert_frame(rw_convert *c, const rw_frame *f)
{
    int rc = rw_convert_check(c, f);
    if (rc == RW_OK)
        rw_convert_rows(c, f, 0, c->h, 0);
    return rc;
}

int rw_frame_to_rgb(const rw_frame *f, uint8_t *rgb)
{
    int W = f->width, H = f->height;
    for (int y = 0; y < H; y++) {
        uint8_t *o = rgb + (size_t)y * W * 3;
        for (int x = 0; x < W; x++) {
            int r, g, b;
            switch (f->fmt) {
            case RW_PIX_GRAY8:
                r = g = b = f->plane[0][(size_t)y * f->stride[0] + x];
                break;
            case RW_PIX_YUV420:
            case RW_PIX_YUV444: {
                int cx = f->fmt == RW_PIX_YUV420 ? x / 2 : x,
                    cy = f->fmt == RW_PIX_YUV420 ? y / 2 : y;
                ycc_to_rgb(f->plane[0][(size_t)y * f->stride[0] + x],
                           f->plane[1][(size_t)cy * f->stride[1] + cx],
                           f->plane[2][(size_t)cy * f->stride[2] + cx], f->full_range, &r, &g, &b);
                break;
            }
            case RW_PIX_BGR24: {
                const uint8_t *p = f->plane[0] + (size_t)y * f->stride[0] + (size_t)x * 3;
                b = p[0];
                g = p[1];
                r = p[2];
                break;
            }
            default:
                return RW_EINVAL;
            }
            o[3 * x] = (uint8_t)r;
            o[3 * x + 1] = (uint8_t)g;
            o[3 * x + 2] = (uint8_t)b;
        }
    }
    return RW_OK;
}
