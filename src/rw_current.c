/* rw_current.c - the time-mean current per cell and its evidence (see
 * rw_current.h and docs/evidence.md). */
#include "rw_current.h"

#include <math.h>
#include <string.h>

static double parzen(double x)
{
    double y = 1 - x;
    return x <= 0.5 ? 1 - 6 * x * x * y : 2 * y * y * y;
}

void rw_current_layout(rw_current *c, rw_arena *a, int w, int h, int cell, int window, int corr_max)
{
    memset(c, 0, sizeof *c);
    c->w = w;
    c->h = h;
    c->cell = cell < 1 ? 1 : (cell > RW_CUR_MAX_CELL ? RW_CUR_MAX_CELL : cell);
    c->cw = (w + 2 * c->cell - 2) / c->cell;
    c->ch = (h + 2 * c->cell - 2) / c->cell;
    c->decay_shift = rw_window_shift(window);
    if (corr_max < 1)
        corr_max = 1;
    /* log-spaced below the spacing d, then every d frames: the short
     * correlation of overlapping flow steps decays within a few frames, the
     * waves' lasts a period and swings negative, which the kernel must see */
    int d = (corr_max + RW_CUR_EVEN_LAGS - 1) / RW_CUR_EVEN_LAGS;
    for (int L = 1; L < d && c->nlag < RW_CUR_MAX_LAGS; L *= 2)
        c->lag[c->nlag++] = L;
    for (int L = d; L <= corr_max && c->nlag < RW_CUR_MAX_LAGS; L += d)
        c->lag[c->nlag++] = L;
    c->ring_len = c->lag[c->nlag - 1] + 1;
    /* the kernel's points as rw_current_stats takes them, K the longest lag */
    double K = c->lag[c->nlag - 1];
    for (int l = 0; l < c->nlag; l++) {
        double La = l ? c->lag[l - 1] : 0, hseg = (c->lag[l] - La) / RW_CUR_TRAP;
        for (int q = 0; q <= RW_CUR_TRAP; q++)
            c->kw[l][q] = parzen((La + q * hseg) / K);
    }
    size_t nc = (size_t)c->cw * c->ch;
    c->n = rw_arena_array(a, nc, sizeof *c->n);
    c->n2 = rw_arena_array(a, nc, sizeof *c->n2);
    c->sw = rw_arena_array(a, nc, sizeof *c->sw);
    c->sx = rw_arena_array(a, nc, sizeof *c->sx);
    c->sy = rw_arena_array(a, nc, sizeof *c->sy);
    c->sww = rw_arena_array(a, nc, sizeof *c->sww);
    c->sl = rw_arena_array(a, nc * (size_t)c->nlag, sizeof *c->sl);
    c->nl = rw_arena_array(a, nc * (size_t)c->nlag, sizeof *c->nl);
    c->ring = rw_arena_array(a, nc * (size_t)c->ring_len, sizeof *c->ring);
    c->acc_w = rw_arena_array(a, nc, sizeof *c->acc_w);
    c->acc_x = rw_arena_array(a, nc, sizeof *c->acc_x);
    c->acc_y = rw_arena_array(a, nc, sizeof *c->acc_y);
    c->acc_n = rw_arena_array(a, nc, sizeof *c->acc_n);
    c->nv = rw_arena_array(a, nc, sizeof *c->nv);
    c->raw = rw_arena_array(a, nc, sizeof *c->raw);
    c->tan_x = rw_arena_array(a, nc, sizeof *c->tan_x);
    c->tan_y = rw_arena_array(a, nc, sizeof *c->tan_y);
    c->rel_ex = rw_arena_alloc(a, nc);
    c->rel_reach = rw_arena_alloc(a, nc);

    c->cell_of_x = rw_arena_array(a, (size_t)w, sizeof *c->cell_of_x);
    c->cell_of_y = rw_arena_array(a, (size_t)h, sizeof *c->cell_of_y);
}

void rw_current_set_window(rw_current *c, int window)
{
    c->decay_shift = rw_window_shift(window < 1 ? 1 : window);
}

static void cell_tables(rw_current *c)
{
    for (int x = 0; x < c->w; x++)
        c->cell_of_x[x] = (int16_t)((x + c->off_x) / c->cell);
    for (int y = 0; y < c->h; y++)
        c->cell_of_y[y] = (int16_t)((y + c->off_y) / c->cell);
}

void rw_current_reset(rw_current *c, int32_t clip_q10)
{
    size_t nc = (size_t)c->cw * c->ch;
    memset(c->n, 0, nc * sizeof *c->n);
    memset(c->n2, 0, nc * sizeof *c->n2);
    memset(c->nv, 0, nc * sizeof *c->nv);
    memset(c->tan_x, 0, nc * sizeof *c->tan_x);
    memset(c->tan_y, 0, nc * sizeof *c->tan_y);
    memset(c->rel_ex, 0, nc);
    memset(c->rel_reach, 0, nc);
    c->relative = 0;

    memset(c->sw, 0, nc * sizeof *c->sw);
    memset(c->sx, 0, nc * sizeof *c->sx);
    memset(c->sy, 0, nc * sizeof *c->sy);
    memset(c->sww, 0, nc * sizeof *c->sww);
    memset(c->sl, 0, nc * (size_t)c->nlag * sizeof *c->sl);
    memset(c->nl, 0, nc * (size_t)c->nlag * sizeof *c->nl);
    for (size_t i = 0; i < nc * (size_t)c->ring_len; i++)
        c->ring[i] = RW_CUR_NONE;
    c->off_x = c->off_y = 0;
    c->ring_pos = 0;
    c->frames = 0;
    c->clip_q10 = clip_q10 <= 0 || clip_q10 > INT16_MAX ? INT16_MAX : clip_q10;
    c->recip_q16[0] = 0;
    for (int k = 1; k <= RW_CUR_MAX_CELL * RW_CUR_MAX_CELL; k++)
        c->recip_q16[k] = (uint32_t)((65536u + (unsigned)k / 2) / (unsigned)k);
    cell_tables(c);
}

static inline int32_t sat_add32(int32_t a, int32_t b)
{
    int64_t s = (int64_t)a + b;
    return s > INT32_MAX ? INT32_MAX : (s < INT32_MIN ? INT32_MIN : (int32_t)s);
}

/* v 2^-s rounded half up (s >= 1): the decay, unbiased for either sign. */
static inline int32_t decay32(int32_t v, int s)
{
    return (int32_t)(((int64_t)v + ((int64_t)1 << (s - 1))) >> s);
}

/* sum * (1/n in Q16), rounded half up; |sum| < 2^27, recip <= 2^16. */
static inline int32_t cell_mean(int32_t sum, uint32_t recip)
{
    return (int32_t)(((int64_t)sum * recip + 32768) >> 16);
}

/* The reference of cell k (rw_current.h): per side along the shore, the
 * mean of the cells' time-mean offshore parts from ex + 1 to reach cells
 * away (nearest cell) and the mean of their standard errors. */
int rw_current_reference(const rw_current *c, const rw_current_cell *st, const uint8_t *glare,
                         int k, double *ref, double *ref_se)
{
    int cx = k % c->cw, cy = k / c->cw;
    int32_t tx = c->tan_x[k], ty = c->tan_y[k];
    int ex = c->rel_ex[k], reach = c->rel_reach[k];
    if (!c->relative || (tx == 0 && ty == 0) || reach <= ex)
        return 0;
    double mean[2], se[2];
    for (int s = 0; s < 2; s++) {
        double sum = 0, sse = 0;
        int n = 0, ng = 0;
        int32_t sx = s ? -tx : tx, sy = s ? -ty : ty;
        for (int d = ex + 1; d <= reach; d++) {
            int qx = (int)(((cx << 14) + d * sx + 8192) >> 14);
            int qy = (int)(((cy << 14) + d * sy + 8192) >> 14);
            if (qx < 0 || qy < 0 || qx >= c->cw || qy >= c->ch)
                break;
            size_t kq = (size_t)qy * c->cw + qx;
            const rw_current_cell *q = &st[kq];
            if (!(q->weight > 0))
                continue;
            if (glare && glare[kq]) {
                ng++;
                continue;
            }
            sum += q->mean_w;
            sse += q->se;
            n++;
        }
        if (4 * n < reach - ex || ng > n)
            return 0;
        mean[s] = sum / n;
        se[s] = sse / n;
    }
    int s = mean[1] > mean[0];
    *ref = mean[s];
    *ref_se = se[s];
    return 1;
}

/* sigma and z from mean_w and se: the mean's uncertainty takes the scale
 * error of the mean itself; the evidence tests the mean against m_min, so
 * its null distribution is the scale error of a current of m_min
 * (docs/evidence.md). */
static void cell_evidence(rw_current_cell *st, double m_min, double rel)
{
    double sys = rel * st->mean_w, sys0 = rel * m_min;
    st->sigma = sqrt(st->se * st->se + sys * sys);
    st->z = (st->mean_w - m_min) / sqrt(st->se * st->se + sys0 * sys0);
}

void rw_current_excess(rw_current_cell *st, double ref, double ref_se, double m_min, double rel)
{
    st->mean_w -= ref;
    st->se = sqrt(st->se * st->se + ref_se * ref_se);
    cell_evidence(st, m_min, rel);
}

void rw_current_set_shore(rw_current *c, const rw_q14_t *tx, const rw_q14_t *ty, const uint8_t *ex,
                          const uint8_t *reach)
{
    size_t nc = (size_t)c->cw * c->ch;
    memcpy(c->tan_x, tx, nc * sizeof *tx);
    memcpy(c->tan_y, ty, nc * sizeof *ty);
    memcpy(c->rel_ex, ex, nc);
    memcpy(c->rel_reach, reach, nc);
    c->relative = 1;
}

void rw_current_gather(rw_current *c, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                       const rw_q14_t *oy, const uint8_t *valid, int cy0, int cy1)
{
    size_t k0 = (size_t)cy0 * c->cw, nk = (size_t)(cy1 - cy0) * c->cw;
    memset(c->acc_w + k0, 0, nk * sizeof *c->acc_w);
    memset(c->acc_x + k0, 0, nk * sizeof *c->acc_x);
    memset(c->acc_y + k0, 0, nk * sizeof *c->acc_y);
    memset(c->acc_n + k0, 0, nk * sizeof *c->acc_n);
    /* the pixel rows of cell rows cy0 .. cy1 - 1 (cell_of_y = (y + off_y) / cell) */
    int ya = cy0 * c->cell - c->off_y, yb = cy1 * c->cell - c->off_y;
    ya = ya < 0 ? 0 : ya;
    yb = yb > c->h ? c->h : yb;
    /* Per pixel: w = f . o (Q10 x Q14 = Q24, to Q10 rounded half up); the
     * cell sums of w, fx, fy and the count. */
    for (int y = ya; y < yb; y++) {
        size_t row = (size_t)c->cell_of_y[y] * c->cw;
        const size_t o = (size_t)y * c->w;
        for (int x = 0; x < c->w; x++) {
            size_t i = o + x;
            if (!valid[i])
                continue;
            size_t k = row + c->cell_of_x[x];
            int32_t w = (int32_t)(((int32_t)u[i] * ox[i] + (int32_t)v[i] * oy[i] + 8192) >> 14);
            c->acc_w[k] += w;
            c->acc_x[k] += u[i];
            c->acc_y[k] += v[i];
            c->acc_n[k]++;
        }
    }
}

void rw_current_add(rw_current *c, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                    const rw_q14_t *oy, const uint8_t *valid)
{
    rw_current_gather(c, u, v, ox, oy, valid, 0, c->ch);
    rw_current_fold(c);
}

void rw_current_fold_rows(rw_current *c, int pass, int cy0, int cy1)
{
    size_t nc = (size_t)c->cw * c->ch;
    /* Pixels of each cell inside the frame: a cell needs half of them. The
     * count of a cell is the product of its columns and rows in the frame.
     * First pass: decay, and the cell's own mean flow and offshore part. */
    int pos = c->ring_pos + 1 == c->ring_len ? 0 : c->ring_pos + 1;
    int16_t *cur = c->ring + (size_t)pos * nc;
    int ds = c->decay_shift, ds2 = ds > 1 ? ds - 1 : ds;
    /* the lagged products (and their decay, RW_CUR_LAG_EVERY times as
     * fast) on every RW_CUR_LAG_EVERY-th frame only */
    int lagged = c->frames % RW_CUR_LAG_EVERY == 0;
    int dsl = ds > RW_CUR_LAG_SHIFT ? ds - RW_CUR_LAG_SHIFT : (ds ? 1 : 0);
    int32_t clip = c->clip_q10;
    for (int cy = cy0; cy < cy1 && pass == 0; cy++) {
        int y0 = cy * c->cell - c->off_y, y1 = y0 + c->cell;
        int rows = (y1 > c->h ? c->h : y1) - (y0 < 0 ? 0 : y0);
        for (int cx = 0; cx < c->cw; cx++) {
            size_t k = (size_t)cy * c->cw + cx;
            int x0 = cx * c->cell - c->off_x, x1 = x0 + c->cell;
            int cols = (x1 > c->w ? c->w : x1) - (x0 < 0 ? 0 : x0);
            int inside = rows > 0 && cols > 0 ? rows * cols : 0;
            if (ds) {
                c->n[k] -= decay32(c->n[k], ds);
                c->n2[k] -= decay32(c->n2[k], ds2);
                c->nv[k] -= decay32(c->nv[k], ds);
                c->sw[k] -= decay32(c->sw[k], ds);
                c->sx[k] -= decay32(c->sx[k], ds);
                c->sy[k] -= decay32(c->sy[k], ds);
                c->sww[k] -= rw_rshr64(c->sww[k], ds);
                for (int l = 0; lagged && l < c->nlag; l++) {
                    size_t j = k * (size_t)c->nlag + l;
                    c->sl[j] -= rw_rshr64(c->sl[j], dsl);
                    c->nl[j] -= decay32(c->nl[j], dsl);
                }
            }
            int cnt = c->acc_n[k];
            if (inside == 0 || 2 * cnt < inside) {
                c->raw[k] = RW_CUR_NONE;
                continue;
            }
            uint32_t r = c->recip_q16[cnt];
            int32_t w = cell_mean(c->acc_w[k], r);
            int32_t fx = cell_mean(c->acc_x[k], r), fy = cell_mean(c->acc_y[k], r);
            /* clip <= 32767, so a sample is never RW_CUR_NONE (-32768) */
            w = w > clip ? clip : (w < -clip ? -clip : w);
            fx = fx > clip ? clip : (fx < -clip ? -clip : fx);
            fy = fy > clip ? clip : (fy < -clip ? -clip : fy);
            c->raw[k] = (int16_t)w;
            c->nv[k] = sat_add32(c->nv[k], 256);
            c->sx[k] = sat_add32(c->sx[k], fx);
            c->sy[k] = sat_add32(c->sy[k], fy);
        }
    }
    /* Second pass: the sample's sums and lagged products. */
    for (int cy = cy0; cy < cy1 && pass == 1; cy++)
        for (int cx = 0; cx < c->cw; cx++) {
            size_t k = (size_t)cy * c->cw + cx;
            int32_t w = c->raw[k];
            cur[k] = (int16_t)w;
            if (w == RW_CUR_NONE)
                continue;
            c->n[k] = sat_add32(c->n[k], 256);
            c->n2[k] = sat_add32(c->n2[k], 256);
            c->sw[k] = sat_add32(c->sw[k], w);
            c->sww[k] += (int64_t)w * w;
            for (int l = 0; lagged && l < c->nlag; l++) {
                int pl = pos - c->lag[l];
                if (pl < 0)
                    pl += c->ring_len;
                int16_t prev = c->ring[(size_t)pl * nc + k];
                if (prev == RW_CUR_NONE)
                    continue;
                size_t j = k * (size_t)c->nlag + l;
                c->sl[j] += (int64_t)w * prev;
                c->nl[j] = sat_add32(c->nl[j], 256);
            }
        }
}

void rw_current_fold_done(rw_current *c)
{
    c->ring_pos = c->ring_pos + 1 == c->ring_len ? 0 : c->ring_pos + 1;
    c->frames++;
}

void rw_current_fold(rw_current *c)
{
    rw_current_fold_rows(c, 0, 0, c->ch);
    rw_current_fold_rows(c, 1, 0, c->ch);
    rw_current_fold_done(c);
}

/* The Parzen kernel's weight at x = L / K in [0, 1]. */
void rw_current_stats(const rw_current *c, int k, double m_min, double rel, double min_weight,
                      rw_current_cell *out)
{
    memset(out, 0, sizeof *out);
    double n = c->n[k] / 256.0, n2 = c->n2[k] / 256.0;
    if (n <= 0 || n < min_weight || n2 <= 0)
        return;
    out->weight = n;
    double m = (double)c->sw[k] / c->n[k] * 256.0; /* Q10 */
    double mx = c->nv[k] > 0 ? (double)c->sx[k] / c->nv[k] * 256.0 : 0;
    double my = c->nv[k] > 0 ? (double)c->sy[k] / c->nv[k] * 256.0 : 0;
    double var = (double)c->sww[k] / c->n[k] * 256.0 - m * m;
    /* the samples are rounded to 1 (Q10): at least their rounding noise */
    if (var < 1.0 / 12)
        var = 1.0 / 12;
    double nw = n * n / n2; /* effective samples of the weights */
    /* The long-run variance's time scale with the Parzen kernel (Gallant;
     * Andrews): tau = integral over 0..K of k(L / K) r(L) dL, k(x) = 1 -
     * 6x^2 + 6x^3 up to 1/2, 2 (1 - x)^3 beyond (its spectral window falls
     * as the fourth power of frequency, so a swell's oscillation leaks far
     * less into the estimate at frequency zero than with Bartlett's
     * 1 - x, whose window falls as the square), K the
     * longest lag, at most a quarter of the record. r runs from r(0) = 1
     * through the measured lags, exponentially between two that decay
     * (exact for an AR(1) process), linearly otherwise, and is not cut
     * where it looks small: a small correlation that lasts (wave groups
     * under the flow's white noise) is most of the variance of a mean. */
    double K = c->lag[c->nlag - 1], rec = 0.25 * nw;
    int full = K <= rec; /* K the longest lag: the kernel's points from c->kw */
    if (K > rec)
        K = rec;
    double tau = 0, La = 0, ra = 1;
    for (int l = 0; l < c->nlag && La < K; l++) {
        size_t j = (size_t)k * c->nlag + l;
        if (c->nl[j] <= 0)
            break;
        double rb = ((double)c->sl[j] / c->nl[j] * 256.0 - m * m) / var;
        double Lb = c->lag[l];
        rb = rb > 1 ? 1 : (rb < -1 ? -1 : rb);
        int ex = ra > 0 && rb > 0 && rb < ra;
        double lr = ex ? log(rb / ra) / (Lb - La) : 0;
        /* RW_CUR_TRAP trapezoids of the segment (up to K); the exponential's
         * points by their constant ratio (one exp a segment) */
        double top = Lb < K ? Lb : K, hseg = (top - La) / RW_CUR_TRAP, prev = 0;
        double g = ex ? exp(lr * hseg) : 1, re = ra;
        for (int q = 0; q <= RW_CUR_TRAP; q++, re *= g) {
            double L = La + q * hseg;
            double r = ex ? re : ra + (rb - ra) * (L - La) / (Lb - La);
            double v = (full ? c->kw[l][q] : parzen(L / K)) * r;
            if (q > 0)
                tau += 0.5 * (prev + v) * hseg;
            prev = v;
        }
        La = Lb;
        ra = rb;
    }
    if (tau < 0.5)
        tau = 0.5;
    double neff = nw / (2 * tau);
    if (neff > nw)
        neff = nw;
    if (neff < 1)
        neff = 1;
    out->n_eff = neff;
    out->tau = tau;
    out->mean_w = m / RW_QF_ONE;
    out->mean_x = mx / RW_QF_ONE;
    out->mean_y = my / RW_QF_ONE;
    out->sd = sqrt(var) / RW_QF_ONE;
    out->se = out->sd / sqrt(neff);
    cell_evidence(out, m_min, rel);
}

/* dst[y][x] = src[y + dy][x + dx] over a cw x ch grid, fill outside. */
static void shift_grid(void *arr, size_t esize, int cw, int ch, int dx, int dy, const void *fill)
{
    uint8_t *a = arr;
    int fwd = dy > 0 || (dy == 0 && dx > 0);
    for (int k = 0; k < ch; k++) {
        int y = fwd ? k : ch - 1 - k;
        for (int j = 0; j < cw; j++) {
            int x = fwd ? j : cw - 1 - j;
            int xs = x + dx, ys = y + dy;
            uint8_t *d = a + ((size_t)y * cw + x) * esize;
            if (xs < 0 || xs >= cw || ys < 0 || ys >= ch)
                memcpy(d, fill, esize);
            else
                memmove(d, a + ((size_t)ys * cw + xs) * esize, esize);
        }
    }
}

void rw_current_shift(rw_current *c, int sx, int sy)
{
    if (!sx && !sy)
        return;
    int tx = c->off_x + sx, ty = c->off_y + sy;
    /* floor division */
    int dx = tx >= 0 ? tx / c->cell : -((-tx + c->cell - 1) / c->cell);
    int dy = ty >= 0 ? ty / c->cell : -((-ty + c->cell - 1) / c->cell);
    c->off_x = tx - dx * c->cell;
    c->off_y = ty - dy * c->cell;
    cell_tables(c);
    if (!dx && !dy)
        return;
    int cw = c->cw, ch = c->ch;
    static const int64_t zero64 = 0;
    static const int32_t zero32 = 0;
    const int16_t none = RW_CUR_NONE;
    shift_grid(c->n, sizeof *c->n, cw, ch, dx, dy, &zero32);
    shift_grid(c->n2, sizeof *c->n2, cw, ch, dx, dy, &zero32);
    shift_grid(c->nv, sizeof *c->nv, cw, ch, dx, dy, &zero32);
    static const int16_t zero16 = 0;
    static const uint8_t zero8 = 0;
    shift_grid(c->tan_x, sizeof *c->tan_x, cw, ch, dx, dy, &zero16);
    shift_grid(c->tan_y, sizeof *c->tan_y, cw, ch, dx, dy, &zero16);
    shift_grid(c->rel_ex, 1, cw, ch, dx, dy, &zero8);
    shift_grid(c->rel_reach, 1, cw, ch, dx, dy, &zero8);

    shift_grid(c->sw, sizeof *c->sw, cw, ch, dx, dy, &zero32);
    shift_grid(c->sx, sizeof *c->sx, cw, ch, dx, dy, &zero32);
    shift_grid(c->sy, sizeof *c->sy, cw, ch, dx, dy, &zero32);
    shift_grid(c->sww, sizeof *c->sww, cw, ch, dx, dy, &zero64);
    size_t nc = (size_t)cw * ch;
    for (int r = 0; r < c->ring_len; r++)
        shift_grid(c->ring + (size_t)r * nc, sizeof *c->ring, cw, ch, dx, dy, &none);
    /* the per-lag sums are interleaved per cell: move them as one element */
    int64_t zl[RW_CUR_MAX_LAGS] = {0};
    int32_t zn[RW_CUR_MAX_LAGS] = {0};
    shift_grid(c->sl, sizeof *c->sl * (size_t)c->nlag, cw, ch, dx, dy, zl);
    shift_grid(c->nl, sizeof *c->nl * (size_t)c->nlag, cw, ch, dx, dy, zn);
}
