#include "sixpole/rng.h"

#include <math.h>

/* 2^64 / golden ratio, odd: the Weyl increment, whose sequence visits every 64-bit value
   once per period. */
#define WEYL_INCREMENT UINT64_C(0x9E3779B97F4A7C15)
/* The mixing function's multipliers and shifts: David Stafford's variant 13 of the
   MurmurHash3 64-bit finaliser, chosen for its avalanche, as SplitMix64 uses it. */
#define MIX_MUL_1 UINT64_C(0xBF58476D1CE4E5B9)
#define MIX_MUL_2 UINT64_C(0x94D049BB133111EB)
#define MIX_SHIFT_1 30
#define MIX_SHIFT_2 27
#define MIX_SHIFT_3 31
/* A double has 53 significant bits: the top 53 of a draw, scaled by 2^-53. */
#define UNIFORM_SHIFT 11
#define UNIFORM_SCALE (1.0 / 9007199254740992.0)
#define TWO_PI 6.283185307179586

static uint64_t mix(uint64_t z)
{
    z = (z ^ (z >> MIX_SHIFT_1)) * MIX_MUL_1;
    z = (z ^ (z >> MIX_SHIFT_2)) * MIX_MUL_2;
    return z ^ (z >> MIX_SHIFT_3);
}

void sp_rng_seed(sp_rng_t *rng, uint64_t seed, uint32_t stream)
{
    /* Mixing the stream number before adding it makes neighbouring streams start far
       apart on the Weyl circle rather than one increment from each other. */
    rng->weyl = mix(seed) + mix((uint64_t)stream * WEYL_INCREMENT + WEYL_INCREMENT);
    rng->spare = 0.0;
    rng->has_spare = 0;
}

uint64_t sp_rng_u64(sp_rng_t *rng)
{
    rng->weyl += WEYL_INCREMENT;
    return mix(rng->weyl);
}

double sp_rng_uniform(sp_rng_t *rng)
{
    return (double)(sp_rng_u64(rng) >> UNIFORM_SHIFT) * UNIFORM_SCALE;
}

double sp_rng_normal(sp_rng_t *rng)
{
    if (rng->has_spare) {
        rng->has_spare = 0;
        return rng->spare;
    }
    /* 1 - u lies in (0, 1], so the logarithm is finite. */
    double radius = sqrt(-2.0 * log(1.0 - sp_rng_uniform(rng)));
    double angle = TWO_PI * sp_rng_uniform(rng);
    rng->spare = radius * sin(angle);
    rng->has_spare = 1;
    return radius * cos(angle);
}
