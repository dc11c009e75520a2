/* rw_timex.c - time-averaged foam and the gaps in its band (see rw_timex.h). */
#include "rw_timex.h"
#include "rw_plane.h"

#include <string.h>

void rw_timex_layout(rw_timex *t, rw_arena *a, int w, int h, int window)
{
    memset(t, 0, sizeof *t);
    size_t n = (size_t)w * h;
    t->w = w;
    t->h = h;
    t->decay_shift = rw_window_shift(window);
    t->nf = rw_arena_array(a, n, sizeof *t->nf);
    t->ns = rw_arena_array(a, n, sizeof *t->ns);
    t->frac = rw_arena_array(a, n, sizeof *t->frac);
}

void rw_timex_reset(rw_timex *t)
{
    size_t n = (size_t)t->w * t->h;
    memset(t->nf, 0, n * sizeof *t->nf);
    memset(t->ns, 0, n * sizeof *t->ns);
    memset(t->frac, 0xFF, n * sizeof *t->frac);
    t->frames = 0;
}

void rw_timex_add(rw_timex *t, const uint8_t *restrict foam, const uint8_t *restrict seen)
{
    size_t n = (size_t)t->w * t->h;
    int ds = t->decay_shift;
    uint32_t *restrict nf = t->nf, *restrict ns = t->ns;
    if (ds)
        for (size_t i = 0; i < n; i++) {
            nf[i] = rw_decayed_u32(nf[i], ds) + (uint32_t)((foam[i] != 0) & (seen[i] != 0)) * 256u;
            ns[i] = rw_decayed_u32(ns[i], ds) + (uint32_t)(seen[i] != 0) * 256u;
        }
    else
        for (size_t i = 0; i < n; i++) {
            /* clip mode: saturate (after 2^24 frames) rather than wrap */
            uint32_t s = (uint32_t)(seen[i] != 0) * 256u, f = s * (foam[i] != 0);
            ns[i] = ns[i] > UINT32_MAX - s ? UINT32_MAX : ns[i] + s;
            nf[i] = nf[i] > UINT32_MAX - f ? UINT32_MAX : nf[i] + f;
        }
    t->frames++;
}

void rw_timex_shift(rw_timex *t, int sx, int sy)
{
    if (!sx && !sy)
        return;
    rw_plane_shift32(t->nf, t->w, t->h, sx, sy);
    rw_plane_shift32(t->ns, t->w, t->h, sx, sy);
}

void rw_timex_fraction(rw_timex *t, int min_frames)
{
    rw_timex_fraction_rows(t, min_frames, 0, t->h);
}

void rw_timex_fraction_rows(rw_timex *t, int min_frames, int y0, int y1)
{
    size_t i0 = (size_t)y0 * t->w, i1 = (size_t)y1 * t->w;
    uint32_t need = min_frames < 1 ? 256u : (uint32_t)min_frames * 256u;
    for (size_t i = i0; i < i1; i++) {
        uint32_t s = t->ns[i];
        if (s < need || s == 0) {
            t->frac[i] = 0xFFFF;
            continue;
        }
        /* nf / ns in Q8 with the division-free reciprocal: 1/s = m 2^-sh */
        int sh;
        uint32_t m = rw_recip_u32(s, &sh);
        uint64_t q = ((uint64_t)t->nf[i] * m) >> (sh > 8 ? sh - 8 : 0);
        if (sh < 8)
            q <<= 8 - sh;
        t->frac[i] = (uint16_t)(q > 256 ? 256 : q);
    }
}

void rw_timex_gap(const rw_timex *t, const rw_q14_t *shx, const rw_q14_t *shy, int reach,
                  uint16_t *gap)
{
    rw_timex_gap_rows(t, shx, shy, reach, gap, 0, t->h);
}

void rw_timex_gap_rows(const rw_timex *t, const rw_q14_t *shx, const rw_q14_t *shy, int reach,
                       uint16_t *gap, int y0, int y1)
{
    int w = t->w, h = t->h;
    for (int y = y0; y < y1; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            uint16_t f0 = t->frac[i];
            gap[i] = 0;
            if (f0 == 0xFFFF || (shx[i] == 0 && shy[i] == 0))
                continue;
            /* along the shore, Q14 -> steps of one pixel in Q16 */
            int32_t tx = (int32_t)shx[i] * 4, ty = (int32_t)shy[i] * 4;
            int side[2] = {0, 0};
            for (int s = 0; s < 2; s++) {
                int32_t px = (x << 16) + 32768, py = (y << 16) + 32768;
                int32_t dx = s ? -tx : tx, dy = s ? -ty : ty;
                uint32_t sum = 0, cnt = 0;
                for (int k = 0; k < reach; k++) {
                    px += dx;
                    py += dy;
                    int qx = px >> 16, qy = py >> 16;
                    if (qx < 0 || qy < 0 || qx >= w || qy >= h)
                        break;
                    uint16_t f = t->frac[(size_t)qy * w + qx];
                    if (f == 0xFFFF)
                        continue;
                    sum += f;
                    cnt++;
                }
                /* the side's mean (a side that leaves the frame at once
                 * has none: no gap can be told there) */
                if (cnt * 2 < (uint32_t)reach) {
                    side[0] = side[1] = 0;
                    break;
                }
                int sh;
                uint32_t m = rw_recip_u32(cnt, &sh);
                side[s] = (int)(((uint64_t)sum * m) >> sh);
            }
            int c = side[0] < side[1] ? side[0] : side[1];
            gap[i] = (uint16_t)(c > f0 ? c - f0 : 0);
        }
}
