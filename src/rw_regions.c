/* rw_regions.c - connected rip regions and their statistics. */
#include "rw_regions.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "rw_error.h"

void rw_regions_layout(rw_regions *r, rw_arena *a, int w, int h, int max_regions)
{
    size_t n = (size_t)w * h;
    r->w = w;
    r->h = h;
    r->max_regions = max_regions;
    r->label = rw_arena_array(a, n, sizeof *r->label);
    r->queue = rw_arena_array(a, n, sizeof *r->queue);
    r->reg = rw_arena_array(a, (size_t)max_regions, sizeof *r->reg);
    r->n = 0;
}

/* Insert c into the list kept sorted by area (largest first), dropping
 * the smallest when full. */
static void keep(rw_regions *r, const rw_region *c)
{
    int pos = r->n;
    if (pos == r->max_regions) {
        if (r->reg[pos - 1].area_px >= c->area_px)
            return;
        pos--;
    } else {
        r->n++;
    }
    while (pos > 0 && r->reg[pos - 1].area_px < c->area_px) {
        r->reg[pos] = r->reg[pos - 1];
        pos--;
    }
    r->reg[pos] = *c;
}

/* The queue holds pixels as x | y << 16, so that no pixel's position costs
 * a division (the working frame is at most 4096 on a side: input.max_side). */
#define PACK(x, y) ((int32_t)((uint32_t)(y) << 16 | (uint32_t)(x)))
#define PX(q) ((int)((uint32_t)(q)&0xffffu))
#define PY(q) ((int)((uint32_t)(q) >> 16))

/* The 8 neighbours in the order they are visited (rows above, the same
 * row, below; left to right), which fixes the labels' order. */
static const int8_t NB[8][2] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0},
                                {1, 0},   {-1, 1}, {0, 1},  {1, 1}};

/* The 8 neighbours of the queued pixel q inside the frame: calls body
 * with j, its index, and qj, its queue entry (x and y add to a queue entry
 * without carries inside the frame), in NB's order; off[] holds NB's index
 * offsets for this width. Only a pixel on the frame's edge tests its
 * neighbours' bounds. */
#define FOR_NEIGHBOURS(q, j, qj, body)                                                             \
    do {                                                                                           \
        int x_ = PX(q), y_ = PY(q);                                                                \
        size_t i_ = (size_t)y_ * w + x_;                                                           \
        if (x_ > 0 && y_ > 0 && x_ < w - 1 && y_ < h - 1) {                                        \
            for (int k_ = 0; k_ < 8; k_++) {                                                       \
                size_t j = (size_t)((ptrdiff_t)i_ + off[k_]);                                      \
                int32_t qj = (int32_t)((uint32_t)(q) + qoff[k_]);                                  \
                body;                                                                              \
            }                                                                                      \
        } else {                                                                                   \
            for (int k_ = 0; k_ < 8; k_++) {                                                       \
                int xx_ = x_ + NB[k_][0], yy_ = y_ + NB[k_][1];                                    \
                if (xx_ < 0 || xx_ >= w || yy_ < 0 || yy_ >= h)                                    \
                    continue;                                                                      \
                size_t j = (size_t)((ptrdiff_t)i_ + off[k_]);                                      \
                int32_t qj = PACK(xx_, yy_);                                                       \
                body;                                                                              \
            }                                                                                      \
        }                                                                                          \
    } while (0)

/* NB's offsets in the frame's index and in a queue entry */
static void neighbour_offsets(int w, ptrdiff_t off[8], uint32_t qoff[8])
{
    for (int k = 0; k < 8; k++) {
        off[k] = (ptrdiff_t)NB[k][1] * w + NB[k][0];
        qoff[k] = (uint32_t)((int32_t)NB[k][1] * 65536 + NB[k][0]);
    }
}

/* Breadth-first growth from the queued pixels head .. tail - 1: every
 * unlabelled neighbour at or above thr takes the label lab (0: the label of
 * the pixel it is reached from) and is queued. Returns the new tail. */
static size_t grow(rw_regions *r, const uint8_t *lik, int thr, int32_t lab, size_t head,
                   size_t tail, const ptrdiff_t off[8], const uint32_t qoff[8])
{
    int w = r->w, h = r->h;
    while (head < tail) {
        int32_t q = r->queue[head++];
        int32_t l = lab ? lab : r->label[(size_t)PY(q) * w + PX(q)];
        FOR_NEIGHBOURS(
            q, j, qj, if (!r->label[j] && lik[j] >= thr) {
                r->label[j] = l;
                r->queue[tail++] = qj;
            });
    }
    return tail;
}

/* Labels, as negative numbers, of every pixel at or above threshold8.
 * Without cores: its 8-connected component. With core8: first the cores,
 * components at or above core8 of at least min_core pixels, then every
 * pixel takes the label of the core that reaches it first growing through
 * the pixels at or above threshold8 (all cores at once, breadth first), and
 * what no core reaches forms its own components. Returns the labels used. */
static int32_t label_pixels(rw_regions *r, const uint8_t *lik, int threshold8, int core8,
                            int min_core)
{
    int w = r->w, h = r->h;
    ptrdiff_t off[8];
    uint32_t qoff[8];
    neighbour_offsets(w, off, qoff);
    int32_t next = 0;
    size_t tail = 0;
    if (core8 > threshold8) {
        /* cores, kept or undone by their area; their pixels seed the queue */
        for (int sy = 0; sy < h; sy++)
            for (int sx = 0; sx < w; sx++) {
                size_t s = (size_t)sy * w + sx;
                if (r->label[s] || lik[s] < core8)
                    continue;
                int32_t lab = -(++next);
                size_t t0 = tail;
                r->queue[tail++] = PACK(sx, sy);
                r->label[s] = lab;
                tail = grow(r, lik, core8, lab, t0, tail, off, qoff);
                if ((int)(tail - t0) < min_core) {
                    for (size_t k = t0; k < tail; k++)
                        r->label[(size_t)PY(r->queue[k]) * w + PX(r->queue[k])] = 0;
                    tail = t0;
                    next--;
                }
            }
        /* growth from every core at once */
        grow(r, lik, threshold8, 0, 0, tail, off, qoff);
    }
    /* what no core reached: plain components */
    for (int sy = 0; sy < h; sy++)
        for (int sx = 0; sx < w; sx++) {
            size_t s = (size_t)sy * w + sx;
            if (r->label[s] || lik[s] < threshold8)
                continue;
            int32_t lab = -(++next);
            r->queue[0] = PACK(sx, sy);
            r->label[s] = lab;
            grow(r, lik, threshold8, lab, 0, 1, off, qoff);
        }
    return next;
}

int rw_regions_find_split(rw_regions *r, const uint8_t *lik, int threshold8, int core8,
                          int min_area, const int32_t *sum_x, const int32_t *sum_y,
                          const uint32_t *hits)
{
    int w = r->w, h = r->h;
    size_t n = (size_t)w * h;
    ptrdiff_t off[8];
    uint32_t qoff[8];
    neighbour_offsets(w, off, qoff);
    if (threshold8 < 1)
        threshold8 = 1; /* likelihood 0 is never a rip */
    memset(r->label, 0, n * sizeof *r->label);
    r->n = 0;
    int min_core = min_area > 1 ? min_area : 1;
    label_pixels(r, lik, threshold8, core8, min_core);
    /* each label's pixels (connected by construction), visited by turning
     * the label positive */
    for (int sy = 0; sy < h; sy++)
        for (int sx = 0; sx < w; sx++) {
            size_t s = (size_t)sy * w + sx;
            if (r->label[s] >= 0)
                continue;
            int32_t neg = r->label[s], lab = -neg;
            size_t head = 0, tail = 0;
            r->queue[tail++] = PACK(sx, sy);
            r->label[s] = lab;
            rw_region c;
            memset(&c, 0, sizeof c);
            c.x0 = w;
            c.y0 = h;
            c.x1 = c.y1 = -1;
            double sxs = 0, sys = 0, sl = 0, fx = 0, fy = 0, nh = 0;
            int peak = 0;
            while (head < tail) {
                int32_t q = r->queue[head++];
                int x = PX(q), y = PY(q);
                size_t i = (size_t)y * w + x;
                c.area_px++;
                sxs += x;
                sys += y;
                sl += lik[i];
                if (lik[i] > peak)
                    peak = lik[i];
                if (x < c.x0)
                    c.x0 = x;
                if (x > c.x1)
                    c.x1 = x;
                if (y < c.y0)
                    c.y0 = y;
                if (y > c.y1)
                    c.y1 = y;
                if (sum_x && sum_y) {
                    fx += sum_x[i];
                    fy += sum_y[i];
                }
                if (hits)
                    nh += hits[i];
                FOR_NEIGHBOURS(
                    q, j, qj, if (r->label[j] == neg) {
                        r->label[j] = lab;
                        r->queue[tail++] = qj;
                    });
            }
            if (c.area_px < min_area)
                continue;
            c.label = lab;
            c.cx = sxs / c.area_px;
            c.cy = sys / c.area_px;
            c.mean_l = sl / c.area_px / 255.0;
            c.peak_l = peak / 255.0;
            /* flow sums are Q8 px; image y grows downwards */
            c.dir_deg = atan2(fx, -fy) * 180.0 / 3.14159265358979323846;
            if (c.dir_deg < 0)
                c.dir_deg += 360.0;
            c.speed_px = nh > 0 ? sqrt(fx * fx + fy * fy) / 256.0 / nh : 0;
            keep(r, &c);
        }
    return RW_OK;
}

int rw_regions_find(rw_regions *r, const uint8_t *lik, int threshold8, int min_area,
                    const int32_t *sum_x, const int32_t *sum_y, const uint32_t *hits)
{
    return rw_regions_find_split(r, lik, threshold8, 0, min_area, sum_x, sum_y, hits);
}
