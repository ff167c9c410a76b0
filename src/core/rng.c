/* src/core/rng.c — xoshiro256** (Blackman & Vigna) seeded by splitmix64. */
#include "core/rng.h"
#include "core/pn.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void pn_rng_init(pn_rng *r, uint64_t seed) {
    uint64_t x = seed;
    for (int i = 0; i < 4; i++) r->s[i] = splitmix64(&x);
}

uint64_t pn_rng_u64(pn_rng *r) {
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

uint32_t pn_rng_u32(pn_rng *r) { return (uint32_t)(pn_rng_u64(r) >> 32); }

double pn_rng_uniform(pn_rng *r) { return (double)(pn_rng_u64(r) >> 11) * 0x1.0p-53; }

double pn_rng_range(pn_rng *r, double lo, double hi) { return lo + (hi - lo) * pn_rng_uniform(r); }

uint64_t pn_rng_below(pn_rng *r, uint64_t n) {
    PN_ASSERT(n >= 1);
    uint64_t limit = UINT64_MAX - UINT64_MAX % n;   /* reject the incomplete last bucket */
    uint64_t x;
    do x = pn_rng_u64(r); while (x >= limit);
    return x % n;
}

double pn_rng_normal(pn_rng *r) {
    double u1 = 1.0 - pn_rng_uniform(r);   /* (0, 1]: log is finite */
    double u2 = pn_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586476925 * u2);
}

void pn_rng_shuffle_int(pn_rng *r, int *a, int n) {
    for (int i = n - 1; i > 0; i--) {
        int j = (int)pn_rng_below(r, (uint64_t)i + 1);
        int t = a[i]; a[i] = a[j]; a[j] = t;
    }
}
