/// Seeded pseudo-random numbers for the plant's random elements (sensor noise, frame
/// drops): reproducible on every platform, so a lockstep run with the same seed and the
/// same commands is bit-identical on the host and on a microcontroller.
///
/// The generator is SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom
/// number generators", OOPSLA 2014): a 64-bit Weyl sequence passed through a bijective
/// mixing function. It needs only 64-bit integer arithmetic, its state is one word, and
/// distinct streams of one seed are decorrelated by mixing the stream number into the
/// start state. Normal deviates come from the Box-Muller transform, so every draw costs
/// the same (no rejection loop on the real-time path).
#ifndef SIXPOLE_RNG_H
#define SIXPOLE_RNG_H

#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

#if SP_REAL_IS_FLOAT
#define sp_rng_seed sp_rng_seed_f
#define sp_rng_u64 sp_rng_u64_f
#define sp_rng_uniform sp_rng_uniform_f
#define sp_rng_normal sp_rng_normal_f
#endif

/// Generator state. Fill it with sp_rng_seed; copying it forks an identical sequence.
typedef struct {
    uint64_t weyl;       ///< the Weyl sequence's current value
    double spare;        ///< the second deviate of the last Box-Muller pair
    int has_spare;       ///< 1 when spare is waiting to be returned
} sp_rng_t;

/// Starts stream `stream` of seed `seed`. Every (seed, stream) pair gives its own
/// sequence; users of one seed (each sensor's noise, the frame-drop decisions) take
/// distinct stream numbers so adding one does not shift the others. rng must be valid.
/// Cost: O(1).
void sp_rng_seed(sp_rng_t *rng, uint64_t seed, uint32_t stream);

/// Next 64 uniformly distributed bits. Cost: one add, two multiplies, three shifts.
uint64_t sp_rng_u64(sp_rng_t *rng);

/// A uniform deviate in [0, 1), a multiple of 2^-53. Cost: one sp_rng_u64.
double sp_rng_uniform(sp_rng_t *rng);

/// A standard normal deviate (mean 0, variance 1). Draws come in pairs from two uniforms
/// (Box-Muller); every second call returns the pair's spare, so the cost alternates
/// between one log, one sqrt, one cos and one sin and nothing. Finite for every draw
/// (|value| < 8.6: the smallest uniform used is 2^-53).
double sp_rng_normal(sp_rng_t *rng);

#ifdef __cplusplus
}
#endif

#endif
