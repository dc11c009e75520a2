/* rw_shore.c - shoreline seeds and the local offshore direction from a
 * sea/land mask (see rw_shore.h for the pipeline).
 *
 * Everything here is integer arithmetic without division: the blur divides
 * by 256 with a rounding shift, the distance transform compares fractions by
 * cross-multiplication, and the unit vectors use rw_isqrt64/rw_recip_u32.
 *
 * Border conventions:
 *   - blur and Sobel read outside the image as the nearest image pixel
 *     (clamp-to-edge), so a mask that is uniform along a frame edge gives no
 *     gradient across that edge;
 *   - non-maximum suppression treats magnitudes outside the image as 0;
 *   - the offshore gradient uses one-sided differences (doubled, so they are
 *     on the same scale as the central ones) at the frame edge and next to
 *     land pixels: the distance on land grows away from the shore too, so a
 *     land neighbour would cancel the gradient on the sea pixels that touch
 *     the shoreline (so the distance is only ever evaluated on sea pixels).
 *
 * Size limits: 1 <= w, h <= RW_SHORE_MAX_DIM (checked by the layout), so
 * (w-1)^2 + (h-1)^2 < RW_EDT_INF and a hysteresis stack entry (y << 15) | x
 * fits int32.
 *
 * Cost: one rw_isqrt64 per sea pixel for the distance and one isqrt plus one
 * rw_recip_u32 per sea pixel for the unit vector (both memoised against the
 * previous pixel).
 */
#include "rw_shore.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "rw_error.h"

/* tan(22.5 deg) in Q16: 0.41421356 * 65536 = 27145.95 -> 27146. */
#define SHORE_TAN22_Q16 27146
/* NMS classes kept in the (no longer needed) blur buffer. */
enum { SHORE_NONE = 0, SHORE_WEAK = 1, SHORE_STRONG = 2 };

static int shore_clampi(int v, int lo, int hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static int shore_maxi(int a, int b)
{
    return a > b ? a : b;
}

/* Buffers for n cells of at most m per side. */
static void shore_layout_n(rw_shore *s, rw_arena *a, size_t n, size_t m)
{
    s->cap_n = (long)n;
    s->cap_m = (int)m;
    s->off_x = rw_arena_array(a, n, sizeof *s->off_x);
    s->off_y = rw_arena_array(a, n, sizeof *s->off_y);
    s->edge = rw_arena_array(a, n, sizeof *s->edge);
    s->dist2 = rw_arena_array(a, n, sizeof *s->dist2);
    s->n_canny = 0;
    s->n_seeds = 0;
    s->side_used = RW_SIDE_BOTTOM;
    s->used_fallback = 0;
    s->blur = rw_arena_array(a, n, sizeof *s->blur);
    s->gx = rw_arena_array(a, n, sizeof *s->gx);
    s->gy = rw_arena_array(a, n, sizeof *s->gy);
    s->mag = rw_arena_array(a, n, sizeof *s->mag);
    s->stack = rw_arena_array(a, n, sizeof *s->stack);
    s->env_v = rw_arena_array(a, m, sizeof *s->env_v);
    s->env_zn = rw_arena_array(a, m + 1, sizeof *s->env_zn);
    s->env_zd = rw_arena_array(a, m + 1, sizeof *s->env_zd);
    s->line_f = rw_arena_array(a, m, sizeof *s->line_f);
    s->line_d = rw_arena_array(a, m, sizeof *s->line_d);
    s->dq_rows = rw_arena_array(a, 3 * m, sizeof *s->dq_rows);
}

void rw_shore_layout(rw_shore *s, rw_arena *a, int w, int h)
{
    if (w < 1 || h < 1 || w > RW_SHORE_MAX_DIM || h > RW_SHORE_MAX_DIM) {
        w = 0;
        h = 0;
    }
    s->w = w;
    s->h = h;
    shore_layout_n(s, a, (size_t)w * (size_t)h, (size_t)shore_maxi(w, h));
}

void rw_shore_layout_cap(rw_shore *s, rw_arena *a, long cap_cells, int cap_side)
{
    if (cap_cells < 1 || cap_side < 1 || cap_side > RW_SHORE_MAX_DIM) {
        cap_cells = 0;
        cap_side = 0;
    }
    s->w = 0;
    s->h = 0;
    shore_layout_n(s, a, (size_t)cap_cells, (size_t)cap_side);
}

int rw_shore_resize(rw_shore *s, int w, int h)
{
    if (w < 1 || h < 1 || w > s->cap_m || h > s->cap_m || (long)w * h > s->cap_n)
        return RW_ERANGE;
    s->w = w;
    s->h = h;
    return RW_OK;
}

/* 5x5 binomial blur, weights (1 4 6 4 1)^T (1 4 6 4 1) / 256, clamp-to-edge.
 * Pass 1 (rows): tmp = sum of 5 taps, exact, <= 16 * 255 = 4080.
 * Pass 2 (columns): exact sum <= 256 * 255, then dst = (sum + 128) >> 8,
 * i.e. the exact weighted mean rounded half up (error <= 0.5 LSB). */
void rw_blur5_u8(const uint8_t *src, uint8_t *dst, uint16_t *tmp, int w, int h)
{
    for (int y = 0; y < h; y++) {
        const uint8_t *r = src + (size_t)y * (size_t)w;
        uint16_t *t = tmp + (size_t)y * (size_t)w;
        for (int x = 0; x < w; x++) {
            uint32_t sum;
            if (x >= 2 && x + 2 < w) {
                sum = (uint32_t)r[x - 2] + 4u * r[x - 1] + 6u * r[x] + 4u * r[x + 1] + r[x + 2];
            } else {
                sum = (uint32_t)r[shore_clampi(x - 2, 0, w - 1)] +
                      4u * r[shore_clampi(x - 1, 0, w - 1)] + 6u * r[x] +
                      4u * r[shore_clampi(x + 1, 0, w - 1)] + r[shore_clampi(x + 2, 0, w - 1)];
            }
            t[x] = (uint16_t)sum;
        }
    }
    for (int y = 0; y < h; y++) {
        const uint16_t *t0 = tmp + (size_t)shore_clampi(y - 2, 0, h - 1) * (size_t)w;
        const uint16_t *t1 = tmp + (size_t)shore_clampi(y - 1, 0, h - 1) * (size_t)w;
        const uint16_t *t2 = tmp + (size_t)y * (size_t)w;
        const uint16_t *t3 = tmp + (size_t)shore_clampi(y + 1, 0, h - 1) * (size_t)w;
        const uint16_t *t4 = tmp + (size_t)shore_clampi(y + 2, 0, h - 1) * (size_t)w;
        uint8_t *d = dst + (size_t)y * (size_t)w;
        for (int x = 0; x < w; x++) {
            uint32_t sum = (uint32_t)t0[x] + 4u * t1[x] + 6u * t2[x] + 4u * t3[x] + t4[x];
            d[x] = (uint8_t)((sum + 128u) >> 8);
        }
    }
}

/* 1-D squared distance transform (Felzenszwalb-Huttenlocher):
 * d[q] = min_p ((q - p)^2 + f[p]) over the p with f[p] < RW_EDT_INF; all
 * RW_EDT_INF when there is no such p. The boundary between envelope parabola
 * k-1 and k is the fraction zn[k] / zd[k] (zd > 0); zn is at most about
 * 2^30 + n^2 and zd at most 2n, so the cross products fit int64. */
static void shore_edt1d(const uint32_t *f, uint32_t *d, int n, int32_t *v, int64_t *zn, int64_t *zd)
{
    int k = -1;
    for (int q = 0; q < n; q++) {
        if (f[q] >= RW_EDT_INF)
            continue;
        if (k < 0) {
            k = 0;
            v[0] = q;
            continue;
        }
        int64_t fq = (int64_t)f[q] + (int64_t)q * q;
        int64_t sn, sd;
        for (;;) {
            int32_t vk = v[k];
            /* intersection of parabolas at vk and q: sn / sd */
            sn = fq - ((int64_t)f[vk] + (int64_t)vk * vk);
            sd = 2 * (int64_t)(q - vk);
            /* drop parabola k while the intersection is left of its own
             * left boundary (k = 0 has boundary -inf) */
            if (k > 0 && sn * zd[k] <= zn[k] * sd)
                k--;
            else
                break;
        }
        k++;
        v[k] = q;
        zn[k] = sn;
        zd[k] = sd;
    }
    if (k < 0) {
        for (int q = 0; q < n; q++)
            d[q] = RW_EDT_INF;
        return;
    }
    int j = 0;
    for (int q = 0; q < n; q++) {
        /* advance while the right boundary of parabola j lies left of q */
        while (j < k && zn[j + 1] < (int64_t)q * zd[j + 1])
            j++;
        int64_t dq = (int64_t)(q - v[j]);
        uint64_t val = (uint64_t)(dq * dq) + f[v[j]];
        d[q] = val < RW_EDT_INF ? (uint32_t)val : RW_EDT_INF - 1u;
    }
}

/* Exact squared EDT in place, columns then rows. Seeds are d == 0 on input
 * (any value < RW_EDT_INF acts as an additive offset); with no seed at all
 * every value stays RW_EDT_INF. Scratch: env_*, line_f, line_d of s, laid
 * out for at least max(w, h). */
static void edt_cols(uint32_t *d, int w, int h, rw_shore *s)
{
    for (int x = 0; x < w; x++) {
        for (int y = 0; y < h; y++)
            s->line_f[y] = d[(size_t)y * (size_t)w + (size_t)x];
        shore_edt1d(s->line_f, s->line_d, h, s->env_v, s->env_zn, s->env_zd);
        for (int y = 0; y < h; y++)
            d[(size_t)y * (size_t)w + (size_t)x] = s->line_d[y];
    }
}

static void edt_rows(uint32_t *d, int w, int h, rw_shore *s)
{
    for (int y = 0; y < h; y++) {
        uint32_t *row = d + (size_t)y * (size_t)w;
        for (int x = 0; x < w; x++)
            s->line_f[x] = row[x];
        shore_edt1d(s->line_f, row, w, s->env_v, s->env_zn, s->env_zd);
    }
}

void rw_edt2(uint32_t *d, int w, int h, rw_shore *s)
{
    edt_cols(d, w, h, s);
    edt_rows(d, w, h, s);
}

/* Sobel on the blurred mask, clamp-to-edge. gx, gy in [-1020, 1020];
 * mag = |gx| + |gy| in [0, 1530]. */
static void shore_sobel(rw_shore *s)
{
    int w = s->w, h = s->h;
    for (int y = 0; y < h; y++) {
        const uint8_t *ru = s->blur + (size_t)shore_clampi(y - 1, 0, h - 1) * (size_t)w;
        const uint8_t *rc = s->blur + (size_t)y * (size_t)w;
        const uint8_t *rd = s->blur + (size_t)shore_clampi(y + 1, 0, h - 1) * (size_t)w;
        size_t o = (size_t)y * (size_t)w;
        int16_t *gxo = s->gx + o, *gyo = s->gy + o;
        uint16_t *mo = s->mag + o;
        for (int x = 0; x < w; x++) {
            if (x == 1 && w > 2) /* the interior, no clamps: it vectorises */
                for (; x < w - 1; x++) {
                    int gx = (ru[x + 1] + 2 * rc[x + 1] + rd[x + 1]) -
                             (ru[x - 1] + 2 * rc[x - 1] + rd[x - 1]);
                    int gy =
                        (rd[x - 1] + 2 * rd[x] + rd[x + 1]) - (ru[x - 1] + 2 * ru[x] + ru[x + 1]);
                    gxo[x] = (int16_t)gx;
                    gyo[x] = (int16_t)gy;
                    mo[x] = (uint16_t)((gx < 0 ? -gx : gx) + (gy < 0 ? -gy : gy));
                }
            int xl = x > 0 ? x - 1 : 0;
            int xr = x + 1 < w ? x + 1 : w - 1;
            int gx = (ru[xr] + 2 * rc[xr] + rd[xr]) - (ru[xl] + 2 * rc[xl] + rd[xl]);
            int gy = (rd[xl] + 2 * rd[x] + rd[xr]) - (ru[xl] + 2 * ru[x] + ru[xr]);
            gxo[x] = (int16_t)gx;
            gyo[x] = (int16_t)gy;
            mo[x] = (uint16_t)((gx < 0 ? -gx : gx) + (gy < 0 ? -gy : gy));
        }
    }
}

static int shore_mag_at(const rw_shore *s, int x, int y)
{
    if (x < 0 || y < 0 || x >= s->w || y >= s->h)
        return 0;
    return s->mag[(size_t)y * (size_t)s->w + (size_t)x];
}

/* Non-maximum suppression and double threshold; writes SHORE_* classes into
 * s->blur. The gradient direction is quantised to 0/45/90/135 degrees:
 * horizontal when |gy| <= tan(22.5) |gx|, vertical when |gx| <= tan(22.5) |gy|
 * (both as Q16 integer products), diagonal otherwise. The step (dx, dy) has
 * the signs of (gx, gy), i.e. it points up the blurred mask, towards the sea.
 * A pixel survives when its magnitude is > the neighbour on the sea side and
 * >= the one on the land side: a symmetric blurred step has a two-pixel
 * plateau of equal magnitude and this keeps its sea-side pixel, whatever the
 * orientation of the shore, so the seeds form one consistent digital curve
 * (with an image-axis tie break the seeds hop between the sea and the land
 * side, and every hop fans out a wedge of wrong directions in the distance
 * gradient). */
static void shore_nms(rw_shore *s, int lo, int hi)
{
    int w = s->w, h = s->h;
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * (size_t)w + (size_t)x;
            int m = s->mag[i];
            uint8_t cls = SHORE_NONE;
            if (m > 0 && m >= lo) {
                int gx = s->gx[i], gy = s->gy[i];
                int64_t ax = gx < 0 ? -gx : gx, ay = gy < 0 ? -gy : gy;
                int sx = gx < 0 ? -1 : 1, sy = gy < 0 ? -1 : 1;
                int dx, dy;
                if (ay * 65536 <= ax * SHORE_TAN22_Q16) {
                    dx = sx;
                    dy = 0;
                } else if (ax * 65536 <= ay * SHORE_TAN22_Q16) {
                    dx = 0;
                    dy = sy;
                } else {
                    dx = sx;
                    dy = sy;
                }
                int m_sea = shore_mag_at(s, x + dx, y + dy);
                int m_land = shore_mag_at(s, x - dx, y - dy);
                if (m > m_sea && m >= m_land)
                    cls = m >= hi ? SHORE_STRONG : SHORE_WEAK;
            }
            s->blur[i] = cls;
        }
    }
}

/* Hysteresis: strong pixels and the weak ones 8-connected to them become
 * edge points. Explicit stack of w*h entries (each pixel is pushed at most
 * once, when it is marked); an entry is (y << 15) | x, which fits int32 for
 * w, h <= RW_SHORE_MAX_DIM < 2^15 and needs no division to unpack. Returns
 * the number of points. */
static int shore_hysteresis(rw_shore *s)
{
    int w = s->w, h = s->h;
    int32_t top = 0;
    int count = 0;
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * (size_t)w + (size_t)x;
            s->edge[i] = 0;
            if (s->blur[i] == SHORE_STRONG) {
                s->edge[i] = 1;
                s->stack[top++] = (int32_t)(((uint32_t)y << 15) | (uint32_t)x);
                count++;
            }
        }
    }
    while (top > 0) {
        uint32_t e = (uint32_t)s->stack[--top];
        int y = (int)(e >> 15), x = (int)(e & 0x7fffu);
        for (int yy = y > 0 ? y - 1 : 0; yy <= y + 1 && yy < h; yy++) {
            for (int xx = x > 0 ? x - 1 : 0; xx <= x + 1 && xx < w; xx++) {
                size_t j = (size_t)yy * (size_t)w + (size_t)xx;
                if (s->blur[j] == SHORE_WEAK && !s->edge[j]) {
                    s->edge[j] = 1;
                    s->stack[top++] = (int32_t)(((uint32_t)yy << 15) | (uint32_t)xx);
                    count++;
                }
            }
        }
    }
    return count;
}

/* Land side: the frame border with the most land pixels; ties go to the
 * first in the order bottom, top, left, right (so no land at all = bottom). */
int rw_shore_land_side(const uint8_t *sea, int w, int h)
{
    int cnt[5] = {0, 0, 0, 0, 0};
    const uint8_t *top = sea, *bot = sea + (size_t)(h - 1) * (size_t)w;
    for (int x = 0; x < w; x++) {
        cnt[RW_SIDE_TOP] += !top[x];
        cnt[RW_SIDE_BOTTOM] += !bot[x];
    }
    for (int y = 0; y < h; y++) {
        cnt[RW_SIDE_LEFT] += !sea[(size_t)y * (size_t)w];
        cnt[RW_SIDE_RIGHT] += !sea[(size_t)y * (size_t)w + (size_t)(w - 1)];
    }
    int best = RW_SIDE_BOTTOM;
    static const int order[3] = {RW_SIDE_TOP, RW_SIDE_LEFT, RW_SIDE_RIGHT};
    for (int k = 0; k < 3; k++)
        if (cnt[order[k]] > cnt[best])
            best = order[k];
    return best;
}

/* Row r of the distance in Q8 px: dq = floor(sqrt(dist2 * 2^16)) =
 * floor(256 * dist), only on sea pixels (land is never read). */
static void shore_dist_row(const rw_shore *s, const uint8_t *sea, int r, uint32_t *dq)
{
    size_t o = (size_t)r * (size_t)s->w;
    uint32_t last_d2 = 0, last_dq = 0; /* memo: neighbours often share dist2 */
    for (int x = 0; x < s->w; x++) {
        uint32_t d2 = s->dist2[o + (size_t)x];
        if (!sea[o + (size_t)x]) {
            dq[x] = 0;
            continue;
        }
        if (d2 != last_d2) {
            last_d2 = d2;
            last_dq = rw_isqrt64((uint64_t)d2 << 16);
        }
        dq[x] = last_dq;
    }
}

/* Unit vector (Q14) along (gx, gy), both in Q8 px. The exact distance is
 * 1-Lipschitz, so each (doubled one-sided or central) difference is at most
 * 2 * 256 + 2 and |g|^2 << 30 stays below 2^51.
 * len = floor(|g| * 2^15) via isqrt(|g|^2 << 30); 1/len ~= m * 2^-sh from
 * rw_recip_u32; component = round(|g_c| * 2^14 * 2^15 / len) with the sign
 * applied afterwards (symmetric rounding), capped at 16384. */
static void shore_unit(int32_t gx, int32_t gy, rw_q14_t *ux, rw_q14_t *uy)
{
    uint64_t n2 = (uint64_t)((int64_t)gx * gx + (int64_t)gy * gy);
    if (n2 == 0) {
        *ux = 0;
        *uy = 0;
        return;
    }
    uint32_t len = rw_isqrt64(n2 << 30); /* >= 2^15 */
    int sh;
    uint32_t m = rw_recip_u32(len, &sh); /* sh >= 45 */
    int rs = sh - 29;                    /* >= 16 */
    uint64_t axv = (uint64_t)(gx < 0 ? -(int64_t)gx : gx);
    uint64_t ayv = (uint64_t)(gy < 0 ? -(int64_t)gy : gy);
    uint64_t half = (uint64_t)1 << (rs - 1);
    uint64_t cx = (axv * m + half) >> rs;
    uint64_t cy = (ayv * m + half) >> rs;
    if (cx > RW_Q14_ONE)
        cx = RW_Q14_ONE;
    if (cy > RW_Q14_ONE)
        cy = RW_Q14_ONE;
    *ux = (rw_q14_t)(gx < 0 ? -(int32_t)cx : (int32_t)cx);
    *uy = (rw_q14_t)(gy < 0 ? -(int32_t)cy : (int32_t)cy);
}

/* Difference along one axis at c between lo (previous) and hi (next) neighbours;
 * a neighbour is usable when it is inside the frame and sea. Central when both
 * are usable, doubled one-sided when one is, 0 when none. */
static int32_t shore_diff(uint32_t lo, int lo_ok, uint32_t c, uint32_t hi, int hi_ok)
{
    if (lo_ok && hi_ok)
        return (int32_t)hi - (int32_t)lo;
    if (hi_ok)
        return 2 * ((int32_t)hi - (int32_t)c);
    if (lo_ok)
        return 2 * ((int32_t)c - (int32_t)lo);
    return 0;
}

static void shore_offshore(rw_shore *s, const uint8_t *sea)
{
    int w = s->w, h = s->h;
    uint32_t *prev = s->dq_rows, *cur = s->dq_rows + w, *next = s->dq_rows + 2 * (size_t)w;
    shore_dist_row(s, sea, 0, cur);
    if (h > 1)
        shore_dist_row(s, sea, 1, next);
    for (int y = 0; y < h; y++) {
        if (y > 0) { /* rotate: prev <- cur <- next <- row y+1 */
            uint32_t *t = prev;
            prev = cur;
            cur = next;
            next = t;
            if (y + 1 < h)
                shore_dist_row(s, sea, y + 1, next);
        }
        size_t o = (size_t)y * (size_t)w;
        const uint8_t *su = y > 0 ? sea + o - (size_t)w : NULL;
        const uint8_t *sc = sea + o;
        const uint8_t *sd = y + 1 < h ? sea + o + (size_t)w : NULL;
        int32_t last_gx = 0, last_gy = 0;
        rw_q14_t last_ux = 0, last_uy = 0; /* shore_unit(0, 0) */
        for (int x = 0; x < w; x++) {
            if (!sc[x]) {
                s->off_x[o + (size_t)x] = 0;
                s->off_y[o + (size_t)x] = 0;
                continue;
            }
            int l_ok = x > 0 && sc[x - 1];
            int r_ok = x + 1 < w && sc[x + 1];
            int u_ok = su && su[x];
            int d_ok = sd && sd[x];
            int32_t gx =
                shore_diff(l_ok ? cur[x - 1] : 0, l_ok, cur[x], r_ok ? cur[x + 1] : 0, r_ok);
            int32_t gy = shore_diff(u_ok ? prev[x] : 0, u_ok, cur[x], d_ok ? next[x] : 0, d_ok);
            if (gx != last_gx || gy != last_gy) { /* memo: smooth fields repeat */
                last_gx = gx;
                last_gy = gy;
                shore_unit(gx, gy, &last_ux, &last_uy);
            }
            s->off_x[o + (size_t)x] = last_ux;
            s->off_y[o + (size_t)x] = last_uy;
        }
    }
}

/* 3: land on the frame border is a seed; with no Canny point at all the
 * whole land-side edge is seeded. Then the distance's input: 0 at seeds. */
static void shore_seeds(rw_shore *s, const uint8_t *sea, const rw_shore_params *p)
{
    int w = s->w, h = s->h;
    size_t n = (size_t)w * (size_t)h;
    for (int x = 0; x < w; x++) {
        if (!sea[x])
            s->edge[x] = 1;
        size_t b = (size_t)(h - 1) * (size_t)w + (size_t)x;
        if (!sea[b])
            s->edge[b] = 1;
    }
    for (int y = 0; y < h; y++) {
        size_t l = (size_t)y * (size_t)w, r = l + (size_t)(w - 1);
        if (!sea[l])
            s->edge[l] = 1;
        if (!sea[r])
            s->edge[r] = 1;
    }
    s->side_used = p->land_side != RW_SIDE_AUTO ? p->land_side : rw_shore_land_side(sea, w, h);
    s->used_fallback = 0;
    if (s->n_canny == 0) {
        s->used_fallback = 1;
        if (s->side_used == RW_SIDE_BOTTOM || s->side_used == RW_SIDE_TOP) {
            size_t o = s->side_used == RW_SIDE_TOP ? 0 : (size_t)(h - 1) * (size_t)w;
            for (int x = 0; x < w; x++)
                s->edge[o + (size_t)x] = 1;
        } else {
            size_t c = s->side_used == RW_SIDE_LEFT ? 0 : (size_t)(w - 1);
            for (int y = 0; y < h; y++)
                s->edge[(size_t)y * (size_t)w + c] = 1;
        }
    }

    int seeds = 0;
    for (size_t i = 0; i < n; i++) {
        seeds += s->edge[i];
        s->dist2[i] = s->edge[i] ? 0u : RW_EDT_INF;
    }
    s->n_seeds = seeds;
}

int rw_shore_update_step(rw_shore *s, const uint8_t *sea, const rw_shore_params *p, int step)
{
    if (!s || !sea || !p || p->canny_low > p->canny_high || step < 0 || step >= RW_SHORE_STEPS)
        return RW_EINVAL;
    if (p->land_side < RW_SIDE_AUTO || p->land_side > RW_SIDE_RIGHT)
        return RW_EINVAL;
    /* not laid out, or laid out from an arena that was too small */
    if (s->w < 1 || s->h < 1 || !s->off_x || !s->off_y || !s->edge || !s->dist2 || !s->blur ||
        !s->gx || !s->gy || !s->mag || !s->stack || !s->env_v || !s->env_zn || !s->env_zd ||
        !s->line_f || !s->line_d || !s->dq_rows)
        return RW_EINVAL;
    int w = s->w, h = s->h;
    size_t n = (size_t)w * (size_t)h;

    switch (step) {
    case 0: /* 1-2: blur of the 0/255 mask (mag serves as the blur's row buffer), Sobel */
        for (size_t i = 0; i < n; i++)
            s->blur[i] = sea[i] ? 255 : 0;
        rw_blur5_u8(s->blur, s->blur, s->mag, w, h); /* dst may alias src: pass 1 reads all first */
        shore_sobel(s);
        break;
    case 1: /* Canny's suppression and hysteresis, 3: the seeds */
        shore_nms(s, p->canny_low, p->canny_high);
        s->n_canny = shore_hysteresis(s);
        shore_seeds(s, sea, p);
        break;
    case 2: /* 4: exact squared distance to the seeds, columns */
        edt_cols(s->dist2, w, h, s);
        break;
    case 3: /* rows */
        edt_rows(s->dist2, w, h, s);
        break;
    default: /* 5: offshore unit vectors on sea pixels */
        shore_offshore(s, sea);
        break;
    }
    return RW_OK;
}

int rw_shore_update(rw_shore *s, const uint8_t *sea, const rw_shore_params *p)
{
    for (int k = 0; k < RW_SHORE_STEPS; k++) {
        int rc = rw_shore_update_step(s, sea, p, k);
        if (rc != RW_OK)
            return rc;
    }
    return RW_OK;
}

/* Per cell, over its (2r+1)^2 window clipped to the raster: out = 1 when
 * all (want_all) or any of the window's cells are on. Exact counts: rows
 * of horizontal counts (uint16, <= 33) in `rows`, then a running column
 * sum (<= 33^2) compared with the clipped window's area. */
static void box_any_all(const uint8_t *on, int w, int h, int r, uint16_t *rows, uint8_t *out,
                        int want_all)
{
    /* rows: horizontal counts of the clipped window */
    for (int y = 0; y < h; y++) {
        const uint8_t *a = on + (size_t)y * w;
        uint16_t *o = rows + (size_t)y * w;
        int c = 0;
        for (int x = 0; x <= r && x < w; x++)
            c += a[x];
        for (int x = 0; x < w; x++) {
            o[x] = (uint16_t)c;
            if (x + r + 1 < w)
                c += a[x + r + 1];
            if (x - r >= 0)
                c -= a[x - r];
        }
    }
    for (int x = 0; x < w; x++) {
        int c = 0;
        for (int y = 0; y <= r && y < h; y++)
            c += rows[(size_t)y * w + x];
        int wx = (x + r < w ? x + r : w - 1) - (x - r > 0 ? x - r : 0) + 1;
        for (int y = 0; y < h; y++) {
            int wy = (y + r < h ? y + r : h - 1) - (y - r > 0 ? y - r : 0) + 1;
            out[(size_t)y * w + x] = (uint8_t)(want_all ? c == wx * wy : c > 0);
            if (y + r + 1 < h)
                c += rows[(size_t)(y + r + 1) * w + x];
            if (y - r >= 0)
                c -= rows[(size_t)(y - r) * w + x];
        }
    }
}

/* sea3's land: 0, or 3 (land on the land side's edge, an anchor) */
static inline int land3(uint8_t v)
{
    return v == 0 || v == 3;
}

/* Breadth-first piece of `keep`-cells from i (mark 0 -> m), its size and
 * whether it touches the view's edge; cells stay in q[0..size). */
static long piece(const uint8_t *land, const uint8_t *sea3, uint8_t *mark, int32_t *q, int w, int h,
                  size_t i, uint8_t m, int *touch, int *anchored)
{
    long head = 0, tail = 0;
    q[tail++] = (int32_t)i;
    mark[i] = m;
    *touch = 0;
    *anchored = 0;
    while (head < tail) {
        int32_t c = q[head++];
        int x = c % w, y = c / w;
        if (x == 0 || y == 0 || x == w - 1 || y == h - 1)
            *touch = 1;
        if (sea3[c] == 3)
            *anchored = 1;
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; k++) {
            if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h)
                continue;
            size_t j = (size_t)ny[k] * w + nx[k];
            if (sea3[j] == 2)
                *touch = 1;
            if (!land[j] || mark[j])
                continue;
            mark[j] = m;
            q[tail++] = (int32_t)j;
        }
    }
    return tail;
}

int rw_shore_coast(rw_shore *s, const uint8_t *sea3, int r, uint8_t *coast, long *n_struct)
{
    if (!s || !sea3 || !coast || s->w < 1 || s->h < 1 || !s->mag || !s->stack || !s->blur ||
        !s->edge || r < 0 || r > 16)
        return RW_EINVAL;
    int w = s->w, h = s->h;
    size_t n = (size_t)w * h;
    long removed = 0;
    if (r == 0) {
        for (size_t i = 0; i < n; i++)
            coast[i] = !land3(sea3[i]);
        if (n_struct)
            *n_struct = 0;
        return RW_OK;
    }
    /* opening of land-or-unseen: erode (all in the window), dilate (any) */
    uint8_t *a = s->blur, *b = s->edge; /* scratch, rewritten by rw_shore_update */
    int anchors = 0;
    for (size_t i = 0; i < n; i++) {
        a[i] = sea3[i] != 1;
        anchors |= sea3[i] == 3;
    }
    box_any_all(a, w, h, r, s->mag, b, 1);
    box_any_all(b, w, h, r, s->mag, a, 0);
    /* the opened land proper (seen cells only) */
    for (size_t i = 0; i < n; i++)
        a[i] = (uint8_t)(a[i] && land3(sea3[i]));
    /* pieces: those touching the view's edge are coast; one wholly inside
     * the view, surrounded by water, is not (a detached breakwater, a boat,
     * or smooth water that neither cue took for sea); with anchors (3), a
     * piece must also hold one: land that reaches the view's edge only
     * beside the sea (a trough of smooth water inside the surf zone that
     * runs out of the frame) is not the coast either */
    uint8_t *mark = coast; /* 0 unvisited, 1 in the piece, 2 kept, 3 dropped */
    memset(mark, 0, n);
    int touch, anchored;
    for (size_t i = 0; i < n; i++)
        if (a[i] && !mark[i]) {
            long sz = piece(a, sea3, mark, s->stack, w, h, i, 1, &touch, &anchored);
            uint8_t m = touch && (anchored || !anchors) ? 2 : 3;
            for (long k = 0; k < sz; k++)
                mark[s->stack[k]] = m;
        }
    for (size_t i = 0; i < n; i++) {
        int land = land3(sea3[i]), kept = mark[i] == 2;
        removed += land && !kept;
        coast[i] = (uint8_t)!kept;
    }
    if (n_struct)
        *n_struct = removed;
    return RW_OK;
}
