/* rw_regions.c - connected rip regions and their statistics. */
#include "rw_regions.h"

#include <math.h>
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

/* The 8 neighbours of pixel i inside the frame: calls body with j. */
#define FOR_NEIGHBOURS(i, j, body)                                                                 \
    do {                                                                                           \
        int x_ = (int)((i) % w), y_ = (int)((i) / w);                                              \
        for (int dy_ = -1; dy_ <= 1; dy_++) {                                                      \
            int yy_ = y_ + dy_;                                                                    \
            if (yy_ < 0 || yy_ >= h)                                                               \
                continue;                                                                          \
            for (int dx_ = -1; dx_ <= 1; dx_++) {                                                  \
                int xx_ = x_ + dx_;                                                                \
                if (xx_ < 0 || xx_ >= w || (dx_ == 0 && dy_ == 0))                                 \
                    continue;                                                                      \
                size_t j = (size_t)yy_ * w + xx_;                                                  \
                body;                                                                              \
            }                                                                                      \
        }                                                                                          \
    } while (0)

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
    size_t n = (size_t)w * h;
    int32_t next = 0;
    size_t tail = 0;
    if (core8 > threshold8) {
        /* cores, kept or undone by their area; their pixels seed the queue */
        for (size_t s = 0; s < n; s++) {
            if (r->label[s] || lik[s] < core8)
                continue;
            int32_t lab = -(++next);
            size_t head = tail, t0 = tail;
            r->queue[tail++] = (int32_t)s;
            r->label[s] = lab;
            while (head < tail) {
                int32_t i = r->queue[head++];
                FOR_NEIGHBOURS(
                    i, j, if (!r->label[j] && lik[j] >= core8) {
                        r->label[j] = lab;
                        r->queue[tail++] = (int32_t)j;
                    });
            }
            if ((int)(tail - t0) < min_core) {
                for (size_t q = t0; q < tail; q++)
                    r->label[r->queue[q]] = 0;
                tail = t0;
                next--;
            }
        }
        /* growth from every core at once */
        size_t head = 0;
        while (head < tail) {
            int32_t i = r->queue[head++];
            int32_t lab = r->label[i];
            FOR_NEIGHBOURS(
                i, j, if (!r->label[j] && lik[j] >= threshold8) {
                    r->label[j] = lab;
                    r->queue[tail++] = (int32_t)j;
                });
        }
    }
    /* what no core reached: plain components */
    for (size_t s = 0; s < n; s++) {
        if (r->label[s] || lik[s] < threshold8)
            continue;
        int32_t lab = -(++next);
        size_t head = 0;
        tail = 0;
        r->queue[tail++] = (int32_t)s;
        r->label[s] = lab;
        while (head < tail) {
            int32_t i = r->queue[head++];
            FOR_NEIGHBOURS(
                i, j, if (!r->label[j] && lik[j] >= threshold8) {
                    r->label[j] = lab;
                    r->queue[tail++] = (int32_t)j;
                });
        }
    }
    return next;
}

int rw_regions_find_split(rw_regions *r, const uint8_t *lik, int threshold8, int core8,
                          int min_area, const int32_t *sum_x, const int32_t *sum_y,
                          const uint32_t *hits)
{
    int w = r->w, h = r->h;
    size_t n = (size_t)w * h;
    if (threshold8 < 1)
        threshold8 = 1; /* likelihood 0 is never a rip */
    memset(r->label, 0, n * sizeof *r->label);
    r->n = 0;
    int min_core = min_area > 1 ? min_area : 1;
    label_pixels(r, lik, threshold8, core8, min_core);
    /* each label's pixels (connected by construction), visited by turning
     * the label positive */
    for (size_t s = 0; s < n; s++) {
        if (r->label[s] >= 0)
            continue;
        int32_t neg = r->label[s], lab = -neg;
        size_t head = 0, tail = 0;
        r->queue[tail++] = (int32_t)s;
        r->label[s] = lab;
        rw_region c;
        memset(&c, 0, sizeof c);
        c.x0 = w;
        c.y0 = h;
        c.x1 = c.y1 = -1;
        double sx = 0, sy = 0, sl = 0, fx = 0, fy = 0, nh = 0;
        int peak = 0;
        while (head < tail) {
            int32_t i = r->queue[head++];
            int x = (int)(i % w), y = (int)(i / w);
            c.area_px++;
            sx += x;
            sy += y;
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
                i, j, if (r->label[j] == neg) {
                    r->label[j] = lab;
                    r->queue[tail++] = (int32_t)j;
                });
        }
        if (c.area_px < min_area)
            continue;
        c.label = lab;
        c.cx = sx / c.area_px;
        c.cy = sy / c.area_px;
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
