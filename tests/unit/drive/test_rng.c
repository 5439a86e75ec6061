/* The seeded generator: SplitMix64's published output sequence, reproducibility, stream
 * independence, and the moments of its uniform and normal deviates against their exact
 * values at a fixed seed (bounds of five standard errors, so the check is deterministic
 * and meaningful: a wrong scale or offset fails it by far). */
#include <math.h>
#include <stdint.h>

#include "../check.h"
#include "sixpole/rng.h"

/* Enough for the bounds below to be tight; small enough for the emulated M4. */
#define SAMPLES 200000

static void published_sequence(void)
{
    /* SplitMix64 started from state 0 (the reference implementation's seed 0). */
    sp_rng_t rng = {0, 0.0, 0};
    CHECK(sp_rng_u64(&rng) == UINT64_C(0xE220A8397B1DCDAF));
    CHECK(sp_rng_u64(&rng) == UINT64_C(0x6E789E6AA1B965F4));
    CHECK(sp_rng_u64(&rng) == UINT64_C(0x06C45D188009454F));
}

static void reproducible_and_streams_distinct(void)
{
    sp_rng_t a, b, c, d;
    sp_rng_seed(&a, 42, 0);
    sp_rng_seed(&b, 42, 0);
    sp_rng_seed(&c, 42, 1);
    sp_rng_seed(&d, 43, 0);
    int same_ab = 1, same_ac = 0, same_ad = 0;
    for (int k = 0; k < 1000; ++k) {
        uint64_t va = sp_rng_u64(&a), vb = sp_rng_u64(&b);
        uint64_t vc = sp_rng_u64(&c), vd = sp_rng_u64(&d);
        same_ab &= va == vb;
        same_ac += va == vc;
        same_ad += va == vd;
    }
    CHECK(same_ab);
    CHECK(same_ac == 0);
    CHECK(same_ad == 0);
}

static void uniform_moments(void)
{
    sp_rng_t rng;
    sp_rng_seed(&rng, 2026, 3);
    double sum = 0.0, sum2 = 0.0, lo = 1.0, hi = 0.0;
    long below_tenth = 0;
    for (long k = 0; k < SAMPLES; ++k) {
        double u = sp_rng_uniform(&rng);
        sum += u;
        sum2 += u * u;
        lo = u < lo ? u : lo;
        hi = u > hi ? u : hi;
        below_tenth += u < 0.1;
    }
    double mean = sum / SAMPLES, var = sum2 / SAMPLES - mean * mean;
    /* U(0,1): mean 1/2 (standard error sqrt(1/12 / N)), variance 1/12 (standard error
       sqrt(1/180 / N)), P(u < 0.1) = 0.1 (standard error sqrt(0.09 / N)). */
    CHECK_CLOSE(mean, 0.5, 5.0 * sqrt(1.0 / 12.0 / SAMPLES));
    CHECK_CLOSE(var, 1.0 / 12.0, 5.0 * sqrt(1.0 / 180.0 / SAMPLES));
    CHECK_CLOSE((double)below_tenth / SAMPLES, 0.1, 5.0 * sqrt(0.09 / SAMPLES));
    CHECK(lo >= 0.0 && hi < 1.0);
}

static void normal_moments(void)
{
    sp_rng_t rng;
    sp_rng_seed(&rng, 7, 11);
    double sum = 0.0, sum2 = 0.0, sum4 = 0.0, lag = 0.0, prev = 0.0;
    long beyond_two = 0;
    int bounded = 1;
    for (long k = 0; k < SAMPLES; ++k) {
        double z = sp_rng_normal(&rng);
        bounded &= isfinite(z) && fabs(z) < 8.6;
        sum += z;
        sum2 += z * z;
        sum4 += z * z * z * z;
        lag += z * prev;
        prev = z;
        beyond_two += fabs(z) > 2.0;
    }
    /* N(0,1): E z = 0, E z^2 = 1 (standard error sqrt(2/N)), E z^4 = 3 (sqrt(96/N)),
       P(|z| > 2) = erfc(sqrt 2) = 0.0455, and consecutive draws (a Box-Muller pair
       included) uncorrelated. */
    CHECK(bounded);
    double tail = erfc(sqrt(2.0));
    CHECK_CLOSE(sum / SAMPLES, 0.0, 5.0 / sqrt(SAMPLES));
    CHECK_CLOSE(sum2 / SAMPLES, 1.0, 5.0 * sqrt(2.0 / SAMPLES));
    CHECK_CLOSE(sum4 / SAMPLES, 3.0, 5.0 * sqrt(96.0 / SAMPLES));
    CHECK_CLOSE(lag / SAMPLES, 0.0, 5.0 / sqrt(SAMPLES));
    CHECK_CLOSE((double)beyond_two / SAMPLES, tail, 5.0 * sqrt(tail * (1 - tail) / SAMPLES));
}

int main(void)
{
    published_sequence();
    reproducible_and_streams_distinct();
    uniform_moments();
    normal_moments();
    return check_report("rng");
}
