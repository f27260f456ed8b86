/*
 * python_random.h: CPython's random.Random in C, so that a native FMU draws the same
 * noise as the Python one: MT19937 seeded as random.Random(seed) seeds it for an int
 * seed (init_by_array of |seed| in 32-bit words), random.random() (53 bits) and
 * random.gauss() (Box-Muller pairs, the second value kept for the next call).
 * Transcribed from CPython's Modules/_randommodule.c and Lib/random.py (3.8 to 3.13).
 * Header-only: included by one .c file of the FMU.
 */
#ifndef SFTC_PYTHON_RANDOM_H
#define SFTC_PYTHON_RANDOM_H

#include <math.h>
#include <stdint.h>

#define MT_N 624
#define MT_M 397

typedef struct {
    uint32_t state[MT_N];
    int index;
    int has_gauss_next;     /* random.Random.gauss_next is not None */
    double gauss_next;
} Rng;

static void mt_init_genrand(Rng *g, uint32_t s) {
    int i;
    g->state[0] = s;
    for (i = 1; i < MT_N; ++i)
        g->state[i] = 1812433253U * (g->state[i - 1] ^ (g->state[i - 1] >> 30)) + (uint32_t)i;
    g->index = MT_N;
}

/* random.Random(seed) for an int seed: the key is |seed| in 32-bit words, [0] for seed 0. */
static void rng_seed(Rng *g, int32_t seed) {
    uint32_t key = (uint32_t)(seed < 0 ? -(int64_t)seed : (int64_t)seed);   /* |INT_MIN| fits in 32 bits */
    uint32_t *mt = g->state;
    int i = 1, k;
    mt_init_genrand(g, 19650218U);
    for (k = MT_N; k; --k) {     /* key_length 1: j is always 0 */
        mt[i] = (mt[i] ^ ((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1664525U)) + key;
        if (++i >= MT_N) { mt[0] = mt[MT_N - 1]; i = 1; }
    }
    for (k = MT_N - 1; k; --k) {
        mt[i] = (mt[i] ^ ((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1566083941U)) - (uint32_t)i;
        if (++i >= MT_N) { mt[0] = mt[MT_N - 1]; i = 1; }
    }
    mt[0] = 0x80000000U;
    g->has_gauss_next = 0;
}

static uint32_t mt_next(Rng *g) {
    static const uint32_t mag01[2] = {0x0U, 0x9908b0dfU};
    uint32_t y, *mt = g->state;
    int kk;
    if (g->index >= MT_N) {
        for (kk = 0; kk < MT_N - MT_M; ++kk) {
            y = (mt[kk] & 0x80000000U) | (mt[kk + 1] & 0x7fffffffU);
            mt[kk] = mt[kk + MT_M] ^ (y >> 1) ^ mag01[y & 0x1U];
        }
        for (; kk < MT_N - 1; ++kk) {
            y = (mt[kk] & 0x80000000U) | (mt[kk + 1] & 0x7fffffffU);
            mt[kk] = mt[kk + (MT_M - MT_N)] ^ (y >> 1) ^ mag01[y & 0x1U];
        }
        y = (mt[MT_N - 1] & 0x80000000U) | (mt[0] & 0x7fffffffU);
        mt[MT_N - 1] = mt[MT_M - 1] ^ (y >> 1) ^ mag01[y & 0x1U];
        g->index = 0;
    }
    y = mt[g->index++];
    y ^= (y >> 11);
    y ^= (y << 7) & 0x9d2c5680U;
    y ^= (y << 15) & 0xefc60000U;
    y ^= (y >> 18);
    return y;
}

static double rng_random(Rng *g) {   /* random.random(): 53 bits on [0, 1) */
    uint32_t a = mt_next(g) >> 5, b = mt_next(g) >> 6;
    return ((double)a * 67108864.0 + (double)b) * (1.0 / 9007199254740992.0);
}

static double rng_gauss(Rng *g, double sigma) {   /* random.gauss(0.0, sigma) */
    double z;
    if (g->has_gauss_next) {
        z = g->gauss_next;
        g->has_gauss_next = 0;
    } else {
        const double x2pi = rng_random(g) * (2.0 * 3.141592653589793)  /* random.TWOPI */;
        const double g2rad = sqrt(-2.0 * log(1.0 - rng_random(g)));
        z = cos(x2pi) * g2rad;
        g->gauss_next = sin(x2pi) * g2rad;
        g->has_gauss_next = 1;
    }
    return 0.0 + z * sigma;
}

#endif
