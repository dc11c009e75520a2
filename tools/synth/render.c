/* render.c - ripwatch-synth's frames: the water texture advected by the
 * current (two crossfaded copies, periodically reset), the swell, the
 * breaking foam and the sensor noise on top of the field's colours. */
#include <math.h>

#include "synth.h"

typedef struct {
    float w[2];         /* crossfade weights */
    float tau[2];       /* advection time of each copy, s */
    float ox[2], oy[2]; /* noise offsets of each copy's current period, m */
    float norm;         /* 1 / sqrt(w0^2 + w1^2) */
} sy_adv;

static void advection_phase(sy_adv *a, double t, uint64_t seed)
{
    for (int k = 0; k < 2; k++) {
        double ph = t / TEX_PERIOD_S + 0.5 * k;
        double cyc = floor(ph);
        double fr = ph - cyc;
        a->w[k] = (float)(1.0 - fabs(2.0 * fr - 1.0));
        a->tau[k] = (float)((fr - 0.5) * TEX_PERIOD_S);
        uint64_t h = hash3(seed, (uint64_t)(int64_t)cyc, (uint64_t)k + 1);
        a->ox[k] = (float)((h >> 40) % 1500u) + (float)((h >> 8) & 0xff) / 256.0f;
        a->oy[k] = (float)((h >> 20) % 1500u) + (float)(h & 0xff) / 256.0f;
    }
    a->norm = 1.0f / sqrtf(a->w[0] * a->w[0] + a->w[1] * a->w[1]);
}

/* Texture T (std ~1) and coarse foam patchiness C (std ~1) at pixel i. */
static inline void water_texture(const sy_field *F, int i, const sy_adv *a, const sy_noise *nz,
                                 float *T, float *C)
{
    float t = 0.0f, cc = 0.0f;
    float w0 = F->ofade[0][i], w1 = F->ofade[1][i], w2 = F->ofade[2][i], w3 = F->ofade[3][i];
    for (int k = 0; k < 2; k++) {
        if (a->w[k] <= 1e-5f)
            continue;
        float px = F->gx[i] - F->cu[i] * a->tau[k] + a->ox[k] + NOISE_BIAS;
        float py = F->gy[i] - F->cv[i] * a->tau[k] + a->oy[k] + NOISE_BIAS;
        float n0 = w0 * noise2(nz, px * (1.0f / 6.0f), py * (1.0f / 6.0f));
        float n1 = w1 * noise2(nz, px * (1.0f / 3.0f) + 101.3f, py * (1.0f / 3.0f) + 47.9f);
        float tk = 0.35f * n0 + 0.60f * n1;
        if (w2 > 0.0f)
            tk += 0.55f * w2 * noise2(nz, px * (1.0f / 1.5f) + 13.7f, py * (1.0f / 1.5f) + 211.1f);
        if (w3 > 0.0f)
            tk += 0.30f * w3 * noise2(nz, px * (1.0f / 0.75f) + 177.2f, py * (1.0f / 0.75f) + 9.4f);
        t += a->w[k] * tk;
        cc += a->w[k] * (n0 + 0.5f * n1);
    }
    /* std of 0.35 n0 + 0.6 n1 + 0.55 n2 + 0.3 n3 = NOISE_STD * 0.9354 */
    *T = t * a->norm * (1.0f / (NOISE_STD * 0.9354f));
    *C = cc * a->norm * (1.0f / (NOISE_STD * 1.1180f));
}

void render_frame(const sy_field *F, const sy_scene *s, const sy_noise *nz, int frame, float *rgb)
{
    double t = (double)frame * s->fps_den / s->fps_num;
    double tw = s->wave_len / s->wave_c; /* swell period */
    float sw = (float)fmod(t / tw, 1024.0);
    float twf = (float)tw;
    sy_adv a;
    advection_phase(&a, t, s->seed);
    const sy_palette *P = scene_palette(s);
    const float *foam_rgb = P->foam;
    const float tg = P->tex_gain;
    const float amp = (float)s->swell_amp;
    uint64_t ns = hash3(s->seed, (uint64_t)frame, 0x6E6F6973ull);
    for (int i = 0; i < F->n; i++) {
        const float *b = F->base + 3 * i;
        float *o = rgb + 3 * i;
        /* sensor noise: sum of three uniforms, same on R, G, B (luma-like) */
        /* one stream over the pixels; a field with a margin (drift) keys the
         * noise by camera pixel instead, so a frame does not depend on the
         * margin (which grows with the clip's length) */
        uint64_t r = (F->ox | F->oy) ? hash3(ns, (uint64_t)(int64_t)(i % F->w + F->ox),
                                             (uint64_t)(int64_t)(i / F->w + F->oy))
                                     : splitmix64(&ns);
        float e =
            ((float)(r & 0xffff) + (float)((r >> 16) & 0xffff) + (float)((r >> 32) & 0xffff)) *
                (1.0f / 65536.0f) -
            1.5f;
        e *= SENSOR_NOISE * 2.0f; /* std of the sum is 0.5 */
        if (F->kind[i] != PX_WATER) {
            o[0] = b[0] + e;
            o[1] = b[1] + e;
            o[2] = b[2] + e;
            continue;
        }
        float T, C;
        water_texture(F, i, &a, nz, &T, &C);
        float ph = F->wphase[i] + sw;
        float fr = ph - floorf(ph);
        float cb = 0.5f + 0.5f * cosf(2.0f * (float)SY_PI * fr);
        float swell = 1.0f + amp * (cb * cb * cb - 0.3125f);
        float m = (1.0f + tg * T) * swell;
        float alpha = 0.0f;
        float patch = smooth01(-0.5f, 0.7f, C);
        if (F->foam_a[i] > 0.0f) {
            float sec = fr * twf; /* time since the last crest passed, s */
            float front = smooth01(0.0f, F->front_w[i], sec) * (1.0f - smooth01(0.6f, 2.0f, sec));
            float resid = 0.80f * expf(-sec * (1.0f / 2.2f)) * patch;
            alpha = F->foam_a[i] * (front * (0.7f + 0.3f * patch) + resid);
        }
        if (F->streak[i] > 0.0f)
            alpha += F->streak[i] * smooth01(0.2f, 1.4f, C);
        if (F->swash[i] > 0.0f)
            alpha += F->swash[i] * (0.4f + 0.6f * patch);
        alpha = alpha > 1.0f ? 1.0f : alpha;
        float fm = 1.0f + 0.03f * T;
        for (int k = 0; k < 3; k++)
            o[k] = (b[k] * m) * (1.0f - alpha) + foam_rgb[k] * fm * alpha + e;
    }
}
