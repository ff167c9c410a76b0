/* src/core/rng.h — seeded random numbers, the same stream on every platform.
 *
 * xoshiro256** seeded through splitmix64.  Integer outputs are bit-exact everywhere; uniform
 * doubles use the top 53 bits (exact); pn_rng_normal uses Box-Muller and therefore libm's log/cos
 * (bit-exact on one libm, equal to round-off elsewhere).  A pn_rng is a plain value: copy it to
 * save the state (it is also what training checkpoints store).
 */
#ifndef PN_CORE_RNG_H
#define PN_CORE_RNG_H

#include <stdint.h>

typedef struct pn_rng { uint64_t s[4]; } pn_rng;

void     pn_rng_init(pn_rng *r, uint64_t seed);
uint64_t pn_rng_u64(pn_rng *r);
uint32_t pn_rng_u32(pn_rng *r);
double   pn_rng_uniform(pn_rng *r);                 /* [0, 1) */
double   pn_rng_range(pn_rng *r, double lo, double hi); /* [lo, hi) */
uint64_t pn_rng_below(pn_rng *r, uint64_t n);       /* uniform in [0, n), unbiased; n >= 1 */
double   pn_rng_normal(pn_rng *r);                  /* standard normal */
void     pn_rng_shuffle_int(pn_rng *r, int *a, int n); /* Fisher-Yates, in place */

#endif
