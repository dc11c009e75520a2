/* rw_mask.c - HSV water and foam masks with a persistent sea score. */
#include "rw_mask.h"

#include <string.h>

#include "rw_simd.h"

void rw_mask_layout(rw_mask *m, rw_arena *a, int w, int h)
{
    size_t n = (size_t)w * h;
    m->w = w;
    m->h = h;
    m->score = rw_arena_array(a, n, sizeof *m->score);
    m->sea = rw_arena_alloc(a, n);
    m->valid = rw_arena_alloc(a, n);
    m->foam = rw_arena_alloc(a, n);
    m->water = rw_arena_alloc(a, n);
    m->simd = rw_simd_have_avx2();
}

void rw_mask_reset(rw_mask *m)
{
    size_t n = (size_t)m->w * m->h;
    m->started = 0;
    memset(m->score, 0, n * sizeof *m->score);
    memset(m->sea, 0, n);
    memset(m->valid, 0, n);
    memset(m->foam, 0, n);
    memset(m->water, 0, n);
    m->n_sea = m->n_foam = m->n_valid = 0;
}

static uint8_t unit8(double x)
{
    double v = x * 255.0 + 0.5;
    return (uint8_t)(v < 0 ? 0 : (v > 255 ? 255 : v));
}

void rw_mask_params_from(rw_mask_params *p, double hue_min_deg, double hue_max_deg, double sat_min,
                         double val_min, double foam_sat_max, double foam_val_min, double memory_s,
                         double fps)
{
    int hmin = (int)(hue_min_deg / 2 + 0.5), hmax = (int)(hue_max_deg / 2 + 0.5);
    p->hue2_min = (uint8_t)(hmin > 179 ? 179 : hmin);
    p->hue2_max = (uint8_t)(hmax > 179 ? 179 : hmax);
    p->sat_min = unit8(sat_min);
    p->val_min = unit8(val_min);
    p->foam_sat_max = unit8(foam_sat_max);
    p->foam_val_min = unit8(foam_val_min);
    double frames = memory_s * fps;
    int32_t g = frames <= 1.0 ? 256 : (int32_t)(256.0 / frames + 0.5);
    p->gain_q8 = g < 1 ? 1 : g;
}

/* One row. wrap (the hue range crosses 0) is a constant in each instance,
 * every test is arithmetic, not a branch, and the nine buffers are restrict
 * parameters, so the loop vectorises. The score moves towards 65280 (water
 * or foam) or 0 by gain/256 of the difference, rounded: |diff * gain| <=
 * 65280 * 256 < 2^31, and it stays in 0..65280 because gain <= 256. The
 * counts are 32-bit (a row has < 2^31 pixels; 64-bit ones per pixel would
 * keep the loop scalar). */
static RW_ALWAYS_INLINE void mask_row(int n, const uint8_t *restrict hr, const uint8_t *restrict sr,
                                      const uint8_t *restrict vr, uint16_t *restrict score,
                                      uint8_t *restrict sea_o, uint8_t *restrict water_o,
                                      uint8_t *restrict foam_o, uint8_t *restrict valid_o,
                                      const rw_mask_params *restrict p, int32_t gain, int wrap,
                                      uint32_t cnt[3])
{
    const uint8_t hmin = p->hue2_min, hmax = p->hue2_max, smin = p->sat_min, vmin = p->val_min;
    const uint8_t fsmax = p->foam_sat_max, fvmin = p->foam_val_min;
    uint32_t rs = 0, rf = 0, rv = 0;
    for (int i = 0; i < n; i++) {
        uint8_t hu = hr[i], s = sr[i], v = vr[i];
        int hue_ok = wrap ? ((hu >= hmin) | (hu <= hmax)) : ((hu >= hmin) & (hu <= hmax));
        int water = hue_ok & (s >= smin) & (v >= vmin);
        int foam = (s <= fsmax) & (v >= fvmin);
        int32_t target = -(int32_t)(water | foam) & 65280;
        int32_t sc = score[i];
        sc += ((target - sc) * gain + 128) >> 8;
        sc = sc < 0 ? 0 : (sc > 65280 ? 65280 : sc);
        score[i] = (uint16_t)sc;
        int sea = sc >= 32640;
        int valid = sea & water & !foam;
        sea_o[i] = (uint8_t)sea;
        water_o[i] = (uint8_t)water;
        foam_o[i] = (uint8_t)foam;
        valid_o[i] = (uint8_t)valid;
        rs += (uint32_t)sea;
        rf += (uint32_t)foam;
        rv += (uint32_t)valid;
    }
    cnt[0] = rs;
    cnt[1] = rf;
    cnt[2] = rv;
}

static RW_ALWAYS_INLINE void mask_rows_body(rw_mask *m, const uint8_t *hue2, const uint8_t *sat,
                                            const uint8_t *val, const rw_mask_params *p,
                                            int32_t gain, int wrap, int y0, int y1, long cnt[3])
{
    const int w = m->w;
    long ns = 0, nf = 0, nv = 0;
    for (int y = y0; y < y1; y++) {
        size_t o = (size_t)y * w;
        uint32_t c[3];
        if (wrap)
            mask_row(w, hue2 + o, sat + o, val + o, m->score + o, m->sea + o, m->water + o,
                     m->foam + o, m->valid + o, p, gain, 1, c);
        else
            mask_row(w, hue2 + o, sat + o, val + o, m->score + o, m->sea + o, m->water + o,
                     m->foam + o, m->valid + o, p, gain, 0, c);
        ns += c[0];
        nf += c[1];
        nv += c[2];
    }
    cnt[0] = ns;
    cnt[1] = nf;
    cnt[2] = nv;
}

/* baseline and AVX2 builds (rw_simd.h); m->simd picks, the same bits */
RW_SIMD_PAIR(mask_rows,
             (rw_mask * m, const uint8_t *hue2, const uint8_t *sat, const uint8_t *val,
              const rw_mask_params *p, int32_t gain, int wrap, int y0, int y1, long cnt[3]),
             (m, hue2, sat, val, p, gain, wrap, y0, y1, cnt))

void rw_mask_rows(rw_mask *m, const uint8_t *hue2, const uint8_t *sat, const uint8_t *val,
                  const rw_mask_params *p, int y0, int y1, long cnt[3])
{
    int32_t gain = m->started ? p->gain_q8 : 256;
    RW_SIMD_CALL(m->simd, mask_rows,
                 (m, hue2, sat, val, p, gain, p->hue2_min > p->hue2_max, y0, y1, cnt));
}

void rw_mask_done(rw_mask *m, long n_sea, long n_foam, long n_valid)
{
    m->n_sea = n_sea;
    m->n_foam = n_foam;
    m->n_valid = n_valid;
    m->started = 1;
}

void rw_mask_update(rw_mask *m, const uint8_t *hue2, const uint8_t *sat, const uint8_t *val,
                    const rw_mask_params *p)
{
    long c[3];
    rw_mask_rows(m, hue2, sat, val, p, 0, m->h, c);
    rw_mask_done(m, c[0], c[1], c[2]);
}
