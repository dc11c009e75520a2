/* common.h - ripwatch-surf: constants, the random number generator and small
 * helpers shared by the renderer's modules.
 *
 * ripwatch-surf is the tests' independent oracle: nothing here includes or
 * copies anything from src/, include/, platform/ or tools/synth/.
 * C11 and libm only. */
#ifndef SURF_COMMON_H
#define SURF_COMMON_H

#include <stddef.h>
#include <stdint.h>

#define SF_PI 3.14159265358979323846
#define SF_G 9.81 /* gravity, m/s^2 */
#define SF_DEG (SF_PI / 180.0)

/* splitmix64: a 64-bit state, one multiply-xorshift chain per draw. Every
 * random choice of a clip comes from generators seeded from (scene, seed, a
 * purpose number), so that adding a draw in one place does not move the
 * others. */
typedef struct {
    uint64_t s;
} sf_rng;

static inline uint64_t sf_next(sf_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* uniform in [0, 1) with 53 bits */
static inline double sf_unif(sf_rng *r)
{
    return (double)(sf_next(r) >> 11) * (1.0 / 9007199254740992.0);
}
static inline double sf_range(sf_rng *r, double a, double b)
{
    return a + (b - a) * sf_unif(r);
}
double sf_gauss(sf_rng *r); /* standard normal (Box-Muller, no cached pair) */
sf_rng sf_rng_for(uint64_t seed, uint64_t scene_hash, uint64_t purpose);
uint64_t sf_hash_str(const char *s); /* FNV-1a 64 */
uint64_t sf_hash64(uint64_t x);      /* one splitmix64 finaliser */

static inline double sf_clamp(double x, double a, double b)
{
    return x < a ? a : (x > b ? b : x);
}
static inline float sf_clampf(float x, float a, float b)
{
    return x < a ? a : (x > b ? b : x);
}
static inline double sf_smooth(double e0, double e1, double x)
{
    double t = sf_clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}
static inline float sf_smoothf(float e0, float e1, float x)
{
    float t = sf_clampf((x - e0) / (e1 - e0), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

void *sf_alloc(size_t n); /* zeroed; exits with a one-line message when out of memory */
void sf_die(int status, const char *fmt, ...); /* "ripwatch-surf: ..." on stderr, exit(status) */

#endif
