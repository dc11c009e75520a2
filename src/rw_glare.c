/* rw_glare.c - where sun glitter blinds the camera (see rw_glare.h). */
#include "rw_glare.h"

#include <string.h>

void rw_glare_rows(const uint8_t *restrict val, const uint8_t *restrict prev,
                   uint8_t *restrict flick, int w, int h, int y0, int y1, int sx, int sy, int level)
{
    int lo = level - 30;
    for (int y = y0; y < y1; y++) {
        const uint8_t *v = val + (size_t)y * w;
        uint8_t *f = flick + (size_t)y * w;
        int py = y - sy;
        if (py < 0 || py >= h) {
            memset(f, 0, (size_t)w);
            continue;
        }
        const uint8_t *pr = prev + (size_t)py * w;
        for (int x = 0; x < w; x++) {
            int px = x - sx;
            f[x] = (uint8_t)(v[x] >= level && px >= 0 && px < w && pr[px] < lo);
        }
    }
}

void rw_glare_keep(uint8_t *prev, const uint8_t *val, size_t n)
{
    memcpy(prev, val, n);
}

long rw_glare_cover(const rw_timex *t, const uint8_t *sea, int block, uint32_t rate_q16,
                    uint8_t *mask, long *n_sea)
{
    int w = t->w, h = t->h;
    long cover = 0, total = 0;
    block = block < 1 ? 1 : block > 128 ? 128 : block;
    for (int by = 0; by < h; by += block) {
        int y1 = by + block < h ? by + block : h;
        for (int bx = 0; bx < w; bx += block) {
            int x1 = bx + block < w ? bx + block : w;
            uint64_t sf = 0, ss = 0;
            long ns = 0;
            for (int y = by; y < y1; y++)
                for (int x = bx; x < x1; x++) {
                    size_t i = (size_t)y * w + x;
                    if (sea[i]) {
                        sf += t->nf[i];
                        ss += t->ns[i];
                        ns++;
                    }
                }
            /* sf / ss >= rate: each count < 2^32 per pixel and at most 2^14
             * pixels, so both products fit in 64 bits */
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
