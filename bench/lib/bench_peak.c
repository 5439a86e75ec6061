/* The machine's multiply-add rate, measured: independent chains acc = acc * m + a (a
 * multiply and an add, as the kernel's sums do: no contraction into FMA under -std=c99)
 * over 16 to 128 accumulators, in double and float, for the build's vector unit (the
 * CMake file builds it portably and with -march=native, as bench_long.c). Prints
 *   peak <build> <real> acc=<k> gmac_s=<median>
 * per width and then
 *   peak <build> <real> best gmac_s=<the widest rate>
 * bench.py sets the kernels' multiply-adds per step against it. A build whose compiler has
 * FMA instructions (the -march=native one here) also measures acc = fma(acc, m, a), the
 * rate of the kernels that contract their sums (the dispatched levels), as
 *   peak <build> <real> fma best gmac_s=<the widest rate>
 * Not a test. */
#define _POSIX_C_SOURCE 199309L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bench_clock.h"

#define REPS 41
/* Multiply-adds per repetition (about 0.2 ms): short repetitions are seldom preempted. */
#define REP_MACS 2.0e6

/* Read at run time, so the compiler cannot fold the chains. */
static volatile double vm = 0.9999;
static volatile double va = 1e-4;
static volatile double sink;

/* One function per type and width: the chains converge to a / (1 - m) = 1, so no
 * subnormal or overflow slows them. */
#define PEAK_FN(name, real, k)                                                          \
    static double name(long iters)                                                    \
    {                                                                                 \
        real acc[k];                                                                  \
        const real m = (real)vm;                                                      \
        const real a = (real)va;                                                      \
        for (int j = 0; j < (k); ++j) {                                               \
            acc[j] = (real)(1.0 + 1e-3 * j);                                          \
        }                                                                             \
        for (long i = 0; i < iters; ++i) {                                            \
            for (int j = 0; j < (k); ++j) {                                           \
                acc[j] = acc[j] * m + a;                                              \
            }                                                                         \
        }                                                                             \
        double s = 0.0;                                                               \
        for (int j = 0; j < (k); ++j) {                                               \
            s += (double)acc[j];                                                      \
        }                                                                             \
        return s;                                                                     \
    }

#if defined(__FMA__)
/* The same chains, each step one fused multiply-add (fma and fmaf are single instructions
 * with FMA enabled). */
#define PEAK_FMA_FN(name, real, fn, k)                                                  \
    static double name(long iters)                                                    \
    {                                                                                 \
        real acc[k];                                                                  \
        const real m = (real)vm;                                                      \
        const real a = (real)va;                                                      \
        for (int j = 0; j < (k); ++j) {                                               \
            acc[j] = (real)(1.0 + 1e-3 * j);                                          \
        }                                                                             \
        for (long i = 0; i < iters; ++i) {                                            \
            for (int j = 0; j < (k); ++j) {                                           \
                acc[j] = fn(acc[j], m, a);                                            \
            }                                                                         \
        }                                                                             \
        double s = 0.0;                                                               \
        for (int j = 0; j < (k); ++j) {                                               \
            s += (double)acc[j];                                                      \
        }                                                                             \
        return s;                                                                     \
    }

PEAK_FMA_FN(peak_fma_d32, double, fma, 32)
PEAK_FMA_FN(peak_fma_d64, double, fma, 64)
PEAK_FMA_FN(peak_fma_d128, double, fma, 128)
PEAK_FMA_FN(peak_fma_f32, float, fmaf, 32)
PEAK_FMA_FN(peak_fma_f64, float, fmaf, 64)
PEAK_FMA_FN(peak_fma_f128, float, fmaf, 128)
#endif

PEAK_FN(peak_d16, double, 16)
PEAK_FN(peak_d32, double, 32)
PEAK_FN(peak_d64, double, 64)
PEAK_FN(peak_d128, double, 128)
PEAK_FN(peak_f16, float, 16)
PEAK_FN(peak_f32, float, 32)
PEAK_FN(peak_f64, float, 64)
PEAK_FN(peak_f128, float, 128)

/* Multiply-adds per second of fn with k accumulators, in its fastest repetition: the
 * machine's capacity, which other work on a shared machine (or on the core's other
 * hardware thread) only lowers; a bound on the kernels' time must not be lowered with
 * it. */
static double rate(double (*fn)(long), int k)
{
    const long iters = (long)(REP_MACS / k);
    double t[REPS];
    sink = fn(iters);
    for (int r = 0; r < REPS; ++r) {
        const double t0 = bench_now_s(CLOCK_MONOTONIC);
        sink = fn(iters);
        t[r] = bench_now_s(CLOCK_MONOTONIC) - t0;
    }
    qsort(t, REPS, sizeof t[0], bench_cmp_double);
    return (double)iters * k / t[0];
}

int main(void)
{
    static const struct {
        const char *real;
        int k;
        double (*fn)(long);
    } runs[] = {{"double", 16, peak_d16}, {"double", 32, peak_d32}, {"double", 64, peak_d64},
                {"double", 128, peak_d128}, {"float", 16, peak_f16}, {"float", 32, peak_f32},
                {"float", 64, peak_f64},   {"float", 128, peak_f128}};
    const size_t count = sizeof runs / sizeof runs[0];
    double best[2] = {0.0, 0.0};
    for (size_t i = 0; i < count; ++i) {
        const double g = rate(runs[i].fn, runs[i].k) * 1e-9;
        const int f = runs[i].real[0] == 'f';
        best[f] = g > best[f] ? g : best[f];
        printf("peak %s %s acc=%d gmac_s=%.2f\n", BENCH_BUILD, runs[i].real, runs[i].k, g);
    }
    printf("peak %s double best gmac_s=%.2f\n", BENCH_BUILD, best[0]);
    printf("peak %s float best gmac_s=%.2f\n", BENCH_BUILD, best[1]);
#if defined(__FMA__)
    static const struct {
        const char *real;
        int k;
        double (*fn)(long);
    } fused[] = {{"double", 32, peak_fma_d32}, {"double", 64, peak_fma_d64},
                 {"double", 128, peak_fma_d128}, {"float", 32, peak_fma_f32},
                 {"float", 64, peak_fma_f64},   {"float", 128, peak_fma_f128}};
    double best_fma[2] = {0.0, 0.0};
    for (size_t i = 0; i < sizeof fused / sizeof fused[0]; ++i) {
        const double g = rate(fused[i].fn, fused[i].k) * 1e-9;
        const int f = fused[i].real[0] == 'f';
        best_fma[f] = g > best_fma[f] ? g : best_fma[f];
    }
    printf("peak %s double fma best gmac_s=%.2f\n", BENCH_BUILD, best_fma[0]);
    printf("peak %s float fma best gmac_s=%.2f\n", BENCH_BUILD, best_fma[1]);
#endif
    return 0;
}
