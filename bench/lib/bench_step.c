/* Benchmark of the fixed-step kernel and of discretisation, for one real-number variant
 * (the CMake file builds it once per variant). Prints one line per measurement:
 *   <variant> <method> n=<n> states=<nx> step_ns=<median> init_us=<median> macs=<m> kernel=<k>
 * (macs: the multiply-adds of one step's increment, outputs aside; k: dense or banded). Methods: zoh (the
 * kernel sp_plant_init chooses), zoh_dense and zoh_banded (sp_plant_init_kernel's),
 * component, tree, dense_<level> (bench_dense_levels) and the nonlinear step. Medians over many short repetitions (about
 * 0.2 ms of steps each): on a shared machine a short repetition is seldom preempted, so
 * the median is the kernel's own time. */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sixpole/sixpole.h"
/* sp_plant_init_isa: the dense step at each instruction-set level, forced. */
#include "internal.h"

#include "bench_clock.h"

#if SP_REAL_IS_FLOAT && defined(__SSE__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#define BENCH_FTZ 1
#else
#define BENCH_FTZ 0
#endif

#define REPS 9
/* Repetitions of the step timings, and the multiply-adds in each. */
#define STEP_REPS 41
#define STEP_REP_MACS 1.5e6

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, bench_cmp_double);
    return v[n / 2];
}

/* The default example extended to n masses: a free motor and loads joined by equal
 * shafts, so every n has the same kind of dynamics. */
static void make_chain(int n, sp_component_t *k)
{
    for (int i = 0; i < n; ++i) {
        k[i].inertia_kg_m2 = i == 0 ? 0.012 : 0.030;
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 850.0;
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.35;
        k[i].friction_nms_rad = i == 0 ? 0.002 : 0.01;
        k[i].gear_ratio = 0.0;
        k[i].parent = 0;
        k[i].backlash_rad = 0.0;
        k[i].coulomb_nm = 0.0;
        k[i].stiction_nm = 0.0;
    }
}

/* Room for the dense and the banded plant alike. */
#define MAX2(a, b) ((a) > (b) ? (a) : (b))
#define BENCH_HAS_BAND (SP_MAX_MASSES >= SP_BAND_MIN_MASSES)
#if BENCH_HAS_BAND
#define BENCH_COEFF_LEN MAX2(SP_COEFF_LEN(SP_MAX_MASSES), SP_BAND_COEFF_LEN(SP_MAX_MASSES))
#define BENCH_WORK_LEN MAX2(SP_WORK_LEN(SP_MAX_MASSES), SP_BAND_WORK_LEN(SP_MAX_MASSES))
#else
#define BENCH_COEFF_LEN SP_COEFF_LEN(SP_MAX_MASSES)
#define BENCH_WORK_LEN SP_WORK_LEN(SP_MAX_MASSES)
#endif
static sp_real_t coeff[BENCH_COEFF_LEN];
static double work[BENCH_WORK_LEN];
/* Written by every step so the compiler cannot drop the calls. */
static volatile sp_real_t sink;

static int init(sp_plant_t *p, const sp_chain_t *chain, sp_method_t method, sp_kernel_t kernel)
{
    sp_diag_t diag;
    const int st =
        method == sp_method_zoh
            ? sp_plant_init_kernel(p, chain, 1e-3, method, kernel, coeff,
                                   sizeof coeff / sizeof coeff[0], work,
                                   sizeof work / sizeof work[0], &diag)
            : sp_plant_init(p, chain, 1e-3, method, coeff, sizeof coeff / sizeof coeff[0],
                            work, sizeof work / sizeof work[0], &diag);
    if (st < 0) {
        fprintf(stderr, "bench: sp_plant_init failed: %s (mass %d, %s)\n", sp_status_str(st),
                diag.mass, sp_param_name(diag.param));
    }
    return st;
}

static double time_init(const sp_chain_t *chain, sp_method_t method, sp_kernel_t kernel)
{
    double t[REPS];
    sp_plant_t p;
    for (int r = 0; r < REPS; ++r) {
        int calls = 0;
        const double t0 = bench_now_s(CLOCK_MONOTONIC);
        double t1;
        do {
            if (init(&p, chain, method, kernel) < 0) {
                return -1.0;
            }
            ++calls;
            t1 = bench_now_s(CLOCK_MONOTONIC);
        } while (t1 - t0 < 2e-3);
        t[r] = (t1 - t0) / calls;
    }
    return median(t, REPS);
}

/* Multiply-adds of one step's increment (outputs aside): the dense product, or the
 * banded kernel's 4 (2 band + 1) + 10 per mass and sub-step (sixpole.h, sp_step). */
static double step_macs(const sp_plant_t *p)
{
    const double n = p->n_masses;
    const double nx = p->n_states;
    if (p->method == sp_method_component) {
        return 10.0 * n;
    }
    if (p->kernel == sp_kernel_banded) {
        const double sub = p->substeps > 1 ? p->substeps : 1;
        return (4.0 * (2 * p->band + 1) + 10.0) * n * sub;
    }
    return nx * (nx + n + 1);
}

static double time_steps(const sp_plant_t *p, double scale)
{
    long steps = (long)(scale * STEP_REP_MACS / (step_macs(p) + 8.0));
    steps = steps < 200 ? 200 : steps;
    const int n = p->n_masses;
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    double t[STEP_REPS];
    memset(u, 0, sizeof u);
    sp_state_zero(p, x);
    /* A first repetition (t[0], overwritten) warms the caches and the clock. */
    for (int r = 0; r <= STEP_REPS; ++r) {
        const double t0 = bench_now_s(CLOCK_MONOTONIC);
        for (long k = 0; k < steps; ++k) {
            /* A square-wave torque on the motor keeps the state moving and bounded. */
            u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
            sp_step(p, x, u, y);
            sink = y[n];
        }
        t[r > 0 ? r - 1 : 0] = (bench_now_s(CLOCK_MONOTONIC) - t0) / (double)steps;
    }
    return median(t, STEP_REPS);
}

/* One line of the table (bench.py reads them). */
static void report(const char *variant, const char *method, const sp_plant_t *p, double step_s,
                   double init_s)
{
    printf("%s %s n=%d states=%d step_ns=%.2f init_us=%.2f macs=%.0f kernel=%s isa=%s\n",
           variant, method, p->n_masses, p->n_states, step_s * 1e9, init_s * 1e6,
           step_macs(p), sp_plant_kernel_str(p), sp_plant_isa_str(p));
    (void)fflush(stdout);
}

/* The dense step of every chain of 1 to 16 masses at each instruction-set level this
 * build and CPU have, forced one after the other for each n (so the levels meet the same
 * load): methods dense_baseline, dense_v3, dense_v4 (float also with flush-to-zero). */
static int bench_dense_levels(const char *variant, double scale)
{
    static const char *const names[] = {"dense_baseline", "dense_v3", "dense_v4"};
    sp_component_t k[SP_MAX_MASSES];
    for (int n = 1; n <= 16 && n <= SP_MAX_MASSES; ++n) {
        make_chain(n, k);
        const sp_chain_t chain = {k, n, 0};
        for (int level = 0; level <= (int)sp_isa_x86_64_v4; ++level) {
            if ((int)sp_band_isa_select((sp_isa_t)level) != level) {
                continue;
            }
            sp_plant_t p;
            if (sp_plant_init_isa(&p, &chain, 1e-3, sp_method_zoh, sp_kernel_dense,
                                  (sp_isa_t)level, coeff, sizeof coeff / sizeof coeff[0], work,
                                  sizeof work / sizeof work[0], NULL) < 0) {
                fprintf(stderr, "bench: sp_plant_init_isa failed at n = %d\n", n);
                return -1;
            }
            report(variant, names[level], &p, time_steps(&p, scale), 0.0);
#if BENCH_FTZ
            const unsigned csr = _mm_getcsr();
            _mm_setcsr(csr | (unsigned)_MM_FLUSH_ZERO_ON | (unsigned)_MM_DENORMALS_ZERO_ON);
            const double ftz_s = time_steps(&p, scale);
            _mm_setcsr(csr);
            report("float_ftz", names[level], &p, ftz_s, 0.0);
#endif
        }
    }
    return 0;
}

/* The piecewise-linear step on the default two-mass plant with backlash and/or
 * friction, under the same square wave (its events: contact made and lost, sticking and
 * breaking away, a few per period of 128 steps). Prints the median step and init time and
 * the events per step. */
static int bench_nonlinear(const char *variant, const char *name, double gap, double coulomb,
                           double scale)
{
    static sp_real_t nl_coeff[SP_NL_COEFF_LEN(2, 2, SP_NL_MAX_LEVELS)];
    static double nl_work[SP_NL_WORK_LEN(2)];
    sp_component_t k[2];
    make_chain(2, k);
    k[1].backlash_rad = gap;
    k[1].coulomb_nm = coulomb;
    k[1].stiction_nm = 1.5 * coulomb;
    const sp_chain_t chain = {k, 2, 0};
    sp_nl_t nl;
    double ti[REPS];
    for (int r = 0; r < REPS; ++r) {
        int calls = 0;
        const double t0 = bench_now_s(CLOCK_MONOTONIC);
        double t1;
        do {
            if (sp_nl_init(&nl, &chain, 1e-3, nl_coeff, sizeof nl_coeff / sizeof nl_coeff[0],
                           nl_work, sizeof nl_work / sizeof nl_work[0], NULL) != SP_OK) {
                fprintf(stderr, "bench: sp_nl_init failed\n");
                return -1;
            }
            ++calls;
            t1 = bench_now_s(CLOCK_MONOTONIC);
        } while (t1 - t0 < 5e-3);
        ti[r] = (t1 - t0) / calls;
    }
    long steps = (long)(200000.0 * scale);
    steps = steps < 1000 ? 1000 : steps;
    sp_real_t x[SP_STATE_LEN(2)];
    sp_real_t u[SP_NU(2)] = {0, 0, 0};
    sp_real_t y[SP_NY(2)];
    double t[REPS];
    long events = 0;
    for (int r = 0; r < REPS; ++r) {
        memset(x, 0, sizeof x);
        events = 0;
        const double t0 = bench_now_s(CLOCK_MONOTONIC);
        for (long s = 0; s < steps; ++s) {
            u[0] = (s & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
            events += sp_step_nl(&nl, x, u, y);
            sink = y[2];
        }
        t[r] = (bench_now_s(CLOCK_MONOTONIC) - t0) / (double)steps;
    }
    printf("%s %s n=2 states=%d step_ns=%.2f init_us=%.2f\n", variant, name, nl.n_states,
           median(t, REPS) * 1e9, median(ti, REPS) * 1e6);
    fprintf(stderr, "%s %s: %.3f events per step, levels %d\n", variant, name,
            (double)events / (double)steps, nl.levels);
    (void)fflush(stdout);
    return 0;
}

int main(int argc, char **argv)
{
    const char *variant = SP_REAL_IS_FLOAT ? "float" : "double";
    /* An optional argument scales the work, for a quick smoke run. */
    double scale = 1.0;
    if (argc > 1) {
        char *end = NULL;
        scale = strtod(argv[1], &end);
        if (end == argv[1] || *end != '\0' || !(scale > 0.0)) {
            fprintf(stderr, "usage: %s [SCALE]  (SCALE: a positive factor of the work)\n",
                    argv[0]);
            return 2;
        }
    }
    static const int sizes[] = {1, 2, 3, 4, 6, 8, 10, 12, 14, 16, 20, 24, 32, 48, 64};
    sp_component_t k[SP_MAX_MASSES];
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
        const int n = sizes[s];
        if (n > SP_MAX_MASSES) {
            break;
        }
        make_chain(n, k);
        const sp_chain_t chain = {k, n, 0};
        /* zoh with the kernel sp_plant_init chooses, then each kernel on its own (the
         * banded one from 6 masses, to place the crossover), then the component scheme. */
        static const struct {
            const char *name;
            sp_method_t method;
            sp_kernel_t kernel;
            int min_n;
        } runs[] = {{"zoh", sp_method_zoh, sp_kernel_auto, 1},
                    {"zoh_dense", sp_method_zoh, sp_kernel_dense, 1},
                    {"zoh_banded", sp_method_zoh, sp_kernel_banded, 6},
                    {"component", sp_method_component, sp_kernel_dense, 1}};
        for (size_t m = 0; m < sizeof runs / sizeof runs[0]; ++m) {
            if (n < runs[m].min_n || (runs[m].kernel == sp_kernel_banded && !BENCH_HAS_BAND)) {
                continue;
            }
            sp_plant_t p;
            if (init(&p, &chain, runs[m].method, runs[m].kernel) < 0) {
                return 1;
            }
            const double init_s = time_init(&chain, runs[m].method, runs[m].kernel);
            const double step_s = time_steps(&p, scale);
            report(variant, runs[m].name, &p, step_s, init_s);
#if BENCH_FTZ
            /* The same steps with flush-to-zero and denormals-are-zero, as sixpole-sim
             * runs the float kernel (sixpole.h, "Subnormal numbers"). */
            const unsigned csr = _mm_getcsr();
            _mm_setcsr(csr | (unsigned)_MM_FLUSH_ZERO_ON | (unsigned)_MM_DENORMALS_ZERO_ON);
            const double ftz_s = time_steps(&p, scale);
            _mm_setcsr(csr);
            report("float_ftz", runs[m].name, &p, ftz_s, init_s);
#endif
        }
        /* The same masses and shafts as a binary tree with gear stages (mass j driven by
         * mass j / 2 through a 3:1 gear): the zoh kernel's cost should be the chain's. */
        for (int i = 1; i < n; ++i) {
            k[i].parent = (i + 1) / 2;
            k[i].gear_ratio = 3.0;
        }
        sp_plant_t tree;
        if (init(&tree, &chain, sp_method_zoh, sp_kernel_auto) < 0) {
            return 1;
        }
        const double init_s = time_init(&chain, sp_method_zoh, sp_kernel_auto);
        report(variant, "tree", &tree, time_steps(&tree, scale), init_s);
    }
    if (bench_dense_levels(variant, scale) != 0) {
        return 1;
    }
    if (bench_nonlinear(variant, "nl_backlash", 0.02, 0.0, scale) != 0 ||
        bench_nonlinear(variant, "nl_friction", 0.0, 0.05, scale) != 0 ||
        bench_nonlinear(variant, "nl_both", 0.02, 0.05, scale) != 0) {
        return 1;
    }
    return 0;
}
