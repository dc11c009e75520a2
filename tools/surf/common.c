/* common.c - random numbers and small helpers (common.h). */
#include "common.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

double sf_gauss(sf_rng *r)
{
    double u = sf_unif(r), v = sf_unif(r);
    if (u < 1e-300)
        u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(2.0 * SF_PI * v);
}

uint64_t sf_hash64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xBF58476D1CE4E5B9ull;
    x ^= x >> 27;
    x *= 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

sf_rng sf_rng_for(uint64_t seed, uint64_t scene_hash, uint64_t purpose)
{
    sf_rng r;
    r.s = sf_hash64(seed ^ sf_hash64(scene_hash + 0x632BE59BD9B4E019ull * (purpose + 1)));
    return r;
}

uint64_t sf_hash_str(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (; *s; s++) {
        h ^= (unsigned char)*s;
        h *= 0x100000001b3ull;
    }
    return h;
}

void *sf_alloc(size_t n)
{
    void *p = calloc(1, n ? n : 1);
    if (!p)
        sf_die(1, "out of memory (%zu bytes)", n);
    return p;
}

void sf_die(int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("ripwatch-surf: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(status);
}
