/* Benchmark of long chains (the library built with SIXPOLE_MAX_MASSES 1024): ns per step
 * of the dense and the banded kernel and their discretisation time, for one real-number
 * variant, compiled portably or with -march=native (BENCH_BUILD). One line per
 * measurement:
 *   <build> <variant> <kernel> n=<n> band=<w> substeps=<p> bound=<b> step_ns=<median> init_ms=<t>
 * The dense kernel is measured up to 128 masses (its O(n^3) discretisation and O(n^2)
 * storage beyond are what the banded one is for). Not a test. */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "sixpole/sixpole.h"

#if SP_REAL_IS_FLOAT && defined(__SSE__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#endif

#define REPS 7
#define DENSE_MAX 128

static volatile sp_real_t sink;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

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

static double time_steps(const sp_plant_t *p, long steps)
{
    const int n = p->n_masses;
    sp_real_t *x = calloc((size_t)SP_STATE_LEN(n), sizeof *x);
    sp_real_t *u = calloc((size_t)SP_NU(n), sizeof *u);
    sp_real_t *y = calloc((size_t)SP_NY(n), sizeof *y);
    double t[REPS];
    for (int r = 0; r < REPS; ++r) {
        sp_state_zero(p, x);
        const double t0 = now_s();
        for (long k = 0; k < steps; ++k) {
            u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
            sp_step(p, x, u, y);
            sink = y[n];
        }
        t[r] = (now_s() - t0) / (double)steps;
    }
    free(x);
    free(u);
    free(y);
    qsort(t, REPS, sizeof t[0], cmp_double);
    return t[REPS / 2];
}

int main(void)
{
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
        sp_component_t *k = calloc((size_t)n, sizeof *k);
        make_chain(n, k);
        const sp_chain_t chain = {k, n, 0};
        for (int kernel = 0; kernel < 2; ++kernel) {
            if (kernel == 0 && n > DENSE_MAX) {
                continue;
            }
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
            sp_plant_t p;
            const double t0 = now_s();
            const int st = sp_plant_init_kernel(&p, &chain, 1e-3, sp_method_zoh,
                                                kernel == 0 ? sp_kernel_dense : sp_kernel_banded,
                                                coeff, cl, work, wl, NULL);
            const double init_s = now_s() - t0;
            free(work);
            if (st < 0) {
                free(coeff);
                fprintf(stderr, "bench_long: init failed at n=%d: %s\n", n, sp_status_str(st));
                return 1;
            }
            const double macs = kernel == 0 ? (double)p.n_states * (p.n_states + n + 1)
                                            : (4.0 * (2 * p.band + 1) + 10.0) * n * p.substeps;
            long steps = (long)(2e7 / macs);
            steps = steps < 2000 ? 2000 : steps;
            const double step_s = time_steps(&p, steps);
            printf("%s %s %s n=%d band=%d substeps=%d bound=%.2e step_ns=%.1f init_ms=%.2f "
                   "gmac_s=%.2f\n",
                   BENCH_BUILD, variant, sp_plant_kernel_str(&p), n, p.band, p.substeps, p.trunc_bound,
                   step_s * 1e9, init_s * 1e3, macs / step_s * 1e-9);
            (void)fflush(stdout);
            free(coeff);
        }
        free(k);
    }
    return 0;
}
