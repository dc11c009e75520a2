/* rw_glare.c - where sun glitter blinds the camera (see rw_glare.h). */
#include "rw_glare.h"

#include <string.h>

void rw_glare_layout(rw_glare *g, rw_arena *a, int w, int h, int window)
{
    memset(g, 0, sizeof *g);
    g->w = w;
    g->h = h;
    g->decay_shift = rw_window_shift(window);
    g->nf = rw_arena_array(a, (size_t)w * h, sizeof *g->nf);
}

void rw_glare_reset(rw_glare *g)
{
    memset(g->nf, 0, (size_t)g->w * g->h * sizeof *g->nf);
    g->ns = 0;
}

void rw_glare_add(rw_glare *g, const uint8_t *restrict flick)
{
    size_t n = (size_t)g->w * g->h;
    int ds = g->decay_shift;
    uint32_t *restrict nf = g->nf;
    if (ds) {
        for (size_t i = 0; i < n; i++)
            nf[i] = rw_decayed_u32(nf[i], ds) + (uint32_t)flick[i] * 256u;
        g->ns = rw_decayed_u32(g->ns, ds) + 256u;
    } else { /* clip mode: saturate (after 2^24 frames) rather than wrap */
        for (size_t i = 0; i < n; i++) {
            uint32_t f = (uint32_t)flick[i] * 256u;
            nf[i] = nf[i] > UINT32_MAX - f ? UINT32_MAX : nf[i] + f;
        }
        g->ns = g->ns > UINT32_MAX - 256u ? UINT32_MAX : g->ns + 256u;
    }
}

void rw_glare_rows(const uint8_t *restrict val, const uint8_t *restrict prev,
                   uint8_t *restrict flick, int w, int h, int y0, int y1, int sx, int sy, int level)
{
    int lo = level - 30;
    /* the columns whose pixel was inside the frame: x - sx in 0 .. w - 1 */
    int x0 = sx > 0 ? (sx < w ? sx : w) : 0, x1 = sx < 0 ? (w + sx > 0 ? w + sx : 0) : w;
    for (int y = y0; y < y1; y++) {
        const uint8_t *v = val + (size_t)y * w;
        uint8_t *f = flick + (size_t)y * w;
        int py = y - sy;
        if (py < 0 || py >= h) {
            memset(f, 0, (size_t)w);
            continue;
        }
        const uint8_t *pr = prev + (size_t)py * w;
        memset(f, 0, (size_t)x0);
        for (int x = x0; x < x1; x++)
            f[x] = (uint8_t)((v[x] >= level) & (pr[x - sx] < lo));
        memset(f + x1, 0, (size_t)(w - x1));
    }
}

void rw_glare_keep(uint8_t *prev, const uint8_t *val, size_t n)
{
    memcpy(prev, val, n);
}

long rw_glare_cover(const rw_glare *g, const uint8_t *sea, int block, uint32_t rate_q16,
                    uint8_t *mask, long *n_sea)
{
    int w = g->w, h = g->h;
    long cover = 0, total = 0;
    block = block < 1 ? 1 : block > 128 ? 128 : block;
    for (int by = 0; by < h; by += block) {
        int y1 = by + block < h ? by + block : h;
        for (int bx = 0; bx < w; bx += block) {
            int x1 = bx + block < w ? bx + block : w;
            uint64_t sf = 0;
            long ns = 0;
            for (int y = by; y < y1; y++)
                for (int x = bx; x < x1; x++) {
                    size_t i = (size_t)y * w + x;
                    if (sea[i]) {
                        sf += g->nf[i];
                        ns++;
                    }
                }
            /* sf / (frames ns) >= rate: each count < 2^32 and at most 2^14
             * pixels, so both products fit in 64 bits */
            uint64_t ss = (uint64_t)g->ns * (uint64_t)ns;
            int on = ss > 0 && (sf << 16) >= (uint64_t)rate_q16 * ss;
            total += ns;
            if (on)
                cover += ns;
            if (mask)
                for (int y = by; y < y1; y++)
                    for (int x = bx; x < x1; x++) {
                        size_t i = (size_t)y * w + x;
                        mask[i] = on && sea[i] ? 255 : 0;
                    }
        }
    }
    if (n_sea)
        *n_sea = total;
    return cover;
}
