/* Benchmark of long chains (the library built with SIXPOLE_MAX_MASSES 1024): ns per step
 * of the dense and the banded kernel and their discretisation time, for one real-number
 * variant, compiled portably or with -march=native (BENCH_BUILD). One line per
 * measurement:
 *   <build> <variant> <kernel> n=<n> band=<w> substeps=<p> bound=<b> step_ns=<median>
 *   rest_ns=<median> steps=<k> init_ms=<t> gmac_s=<g>
 * step_ns starts every repetition from a state with every mass moving (the kernel's
 * steady cost); rest_ns from rest, as a simulation starts, where the far masses' responses
 * pass through subnormal numbers (costly in double, which the tools leave without
 * flush-to-zero). Times are the thread's CPU time, medians of REPS repetitions, so that
 * a shared machine's other load shows less. The dense kernel is measured up to 128
 * masses (its O(n^3) discretisation and O(n^2) storage beyond are what the banded one is
 * for); the argument "banded" skips it, a second argument picks one of the lengths.
 * The argument "tree" measures a branched gear train instead (make_tree; lines end in
 * shape=tree), dense and banded, and the chain of the same length banded as the run's
 * baseline (shape=chain): before the banded kernel took trees, a tree was dense only.
 * A banded line ends in isa=<level>, the instruction set of the step (sp_plant_isa_str).
 * In a build with SIXPOLE_DISPATCH (BENCH_BUILD "default") each banded plant is measured
 * at the level sp_plant_init chose, and again at every other level this CPU has, forced
 * (the library's internal sp_plant_init_isa); those lines start with "forced" instead of
 * the build's name.
 * Not a test. */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sixpole/sixpole.h"
/* sp_plant_init_isa: the banded step at a level below the CPU's. */
#include "internal.h"

#include "bench_clock.h"

#if SP_REAL_IS_FLOAT && defined(__SSE__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#endif

#define REPS 15
#define DENSE_MAX 128

static volatile sp_real_t sink;

/* The chain of bench_step.c (the default example extended to n masses). */
static void make_chain(int n, sp_component_t *k)
{
    for (int i = 0; i < n; ++i) {
        k[i].inertia_kg_m2 = i == 0 ? 0.012 : 0.030;
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 850.0;
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.35;
        k[i].friction_nms_rad = i == 0 ? 0.002 : 0.01;
        k[i].gear_ratio = 0.0;
        k[i].parent = 0;
    }
}

/* The same masses and shafts as a gear train: every third mass from the third on is a
 * pinion (inertia 0.01, ratio 2.5) off the main line's latest mass, the next main-line
 * mass on that mass too, so the main line's shafts skip the pinions' numbers. */
static void make_tree(int n, sp_component_t *k)
{
    make_chain(n, k);
    int main_tip = 1;
    for (int i = 1; i < n; ++i) {
        k[i].parent = main_tip;
        if (i % 3 == 2) {
            k[i].inertia_kg_m2 = 0.01;
            k[i].gear_ratio = 2.5;
        } else {
            main_tip = i + 1;
        }
    }
}

/* A state with every speed and twist of order one (a fixed pseudo-random pattern). */
static void moving_state(const sp_plant_t *p, sp_real_t *x)
{
    unsigned long r = 12345;
    sp_state_zero(p, x);
    for (int i = 0; i < p->n_states; ++i) {
        r = r * 6364136223846793005UL + 1442695040888963407UL;
        x[i] = (sp_real_t)((double)(r >> 40) / (double)(1UL << 24) - 0.5);
    }
}

static double time_steps(const sp_plant_t *p, long steps, int moving)
{
    const int n = p->n_masses;
    sp_real_t *x = calloc((size_t)SP_STATE_LEN(n), sizeof *x);
    sp_real_t *u = calloc((size_t)SP_NU(n), sizeof *u);
    sp_real_t *y = calloc((size_t)SP_NY(n), sizeof *y);
    double t[REPS];
    for (int r = 0; r < REPS; ++r) {
        if (moving) {
            moving_state(p, x);
        } else {
            sp_state_zero(p, x);
        }
        const double t0 = bench_now_s(CLOCK_THREAD_CPUTIME_ID);
        for (long k = 0; k < steps; ++k) {
            u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
            sp_step(p, x, u, y);
            sink = y[n];
        }
        t[r] = (bench_now_s(CLOCK_THREAD_CPUTIME_ID) - t0) / (double)steps;
    }
    free(x);
    free(u);
    free(y);
    qsort(t, REPS, sizeof t[0], bench_cmp_double);
    return t[REPS / 2];
}

int main(int argc, char **argv)
{
    /* "banded" as the first argument: the banded kernel only; a second, one chain length. */
    const int banded_only = argc > 1 && strcmp(argv[1], "banded") == 0;
    const int trees = argc > 1 && strcmp(argv[1], "tree") == 0;
    const int only_n = argc > 2 ? (int)strtol(argv[2], NULL, 10) : 0;
#if SP_REAL_IS_FLOAT && defined(__SSE__)
    _mm_setcsr(_mm_getcsr() | (unsigned)_MM_FLUSH_ZERO_ON | (unsigned)_MM_DENORMALS_ZERO_ON);
#endif
    const char *variant = SP_REAL_IS_FLOAT ? "float" : "double";
    static const int sizes[] = {16, 32, 64, 128, 256, 512, 1024};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
        const int n = sizes[s];
        if (n > SP_MAX_MASSES) {
            break;
        }
        if (only_n > 0 && n != only_n) {
            continue;
        }
        sp_component_t *k = calloc((size_t)n, sizeof *k);
        sp_component_t *t = calloc((size_t)n, sizeof *t);
        make_chain(n, k);
        make_tree(n, t);
        /* Kernel 2: the chain, banded, beside a tree's two. */
        for (int kernel = 0; kernel < (trees ? 3 : 2); ++kernel) {
            if (kernel == 0 && (n > DENSE_MAX || banded_only)) {
                continue;
            }
            const int tree = trees && kernel < 2;
            const sp_chain_t chain = {tree ? t : k, n, 0};
            const size_t cl = kernel == 0 ? (size_t)SP_COEFF_LEN(n) : (size_t)SP_BAND_COEFF_LEN(n);
            const size_t wl = kernel == 0 ? (size_t)SP_WORK_LEN(n) : (size_t)SP_BAND_WORK_LEN(n);
            sp_real_t *coeff = malloc(cl * sizeof *coeff);
            double *work = malloc(wl * sizeof *work);
            if (coeff == NULL || work == NULL) {
                free(coeff);
                free(work);
                fprintf(stderr, "bench_long: out of memory at n=%d\n", n);
                return 1;
            }
            /* The level init chooses (force < 0), then (banded) each other one, forced. */
            const sp_kernel_t kind = kernel == 0 ? sp_kernel_dense : sp_kernel_banded;
            sp_isa_t chosen = sp_isa_baseline;
            int force = -1;
            for (;;) {
                sp_plant_t p;
                const double t0 = bench_now_s(CLOCK_THREAD_CPUTIME_ID);
                const int st =
                    force < 0 ? sp_plant_init_kernel(&p, &chain, 1e-3, sp_method_zoh, kind,
                                                     coeff, cl, work, wl, NULL)
                              : sp_plant_init_isa(&p, &chain, 1e-3, sp_method_zoh, kind,
                                                  (sp_isa_t)force, coeff, cl, work, wl, NULL);
                const double init_s = bench_now_s(CLOCK_THREAD_CPUTIME_ID) - t0;
                if (st < 0) {
                    free(coeff);
                    free(work);
                    fprintf(stderr, "bench_long: init failed at n=%d: %s\n", n,
                            sp_status_str(st));
                    return 1;
                }
                const double macs = kernel == 0
                                        ? (double)p.n_states * (p.n_states + n + 1)
                                        : (4.0 * (2 * p.band + 1) + 10.0) * n * p.substeps;
                long steps = (long)(4e6 / macs);
                steps = steps < 200 ? 200 : steps;
                const double step_s = time_steps(&p, steps, 1);
                const double rest_s = time_steps(&p, steps, 0);
                printf("%s %s %s n=%d band=%d substeps=%d bound=%.2e step_ns=%.1f "
                       "rest_ns=%.1f steps=%ld init_ms=%.2f gmac_s=%.2f isa=%s%s\n",
                       force < 0 ? BENCH_BUILD : "forced", variant,
                       sp_plant_kernel_str(&p), n, p.band, p.substeps, p.trunc_bound,
                       step_s * 1e9, rest_s * 1e9, steps, init_s * 1e3, macs / step_s * 1e-9,
                       sp_plant_isa_str(&p),
                       !trees ? "" : (tree ? " shape=tree" : " shape=chain"));
                (void)fflush(stdout);
                if (kernel == 0) {
                    break;
                }
                if (force < 0) {
                    chosen = p.isa;
                    force = (int)sp_band_isa_select(sp_isa_x86_64_v4) + 1;
                }
                do {
                    --force;
                } while (force == (int)chosen);
                if (force < 0) {
                    break;
                }
            }
            free(work);
            free(coeff);
        }
        free(k);
        free(t);
    }
    return 0;
}
