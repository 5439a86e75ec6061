/* The dense step's instruction-set levels (SIXPOLE_DISPATCH, dense_kernel.h): every level
 * the build has and this CPU runs, forced one by one with the library's internal
 * sp_plant_init_isa, on straight chains of 1 to 16 masses (a free first mass, the
 * fixed-size path; a grounded first mass and a missing shaft, the other sizes; one with
 * angles), and the shapes that keep the baseline (gears, a tree, lags, tustin, two masses).
 * - sp_plant_init's choice: the CPU's level (/proc/cpuinfo) for a zoh straight chain of
 *   3 to 16 masses, the baseline for every other dense plant; sp_plant_isa_str names it.
 * - Bit for bit where the levels must agree: the coefficients and the step matrix (the
 *   same layout at every level), the outputs of the first step (no fused multiply-adds in
 *   them at any level), and x86-64-v3 against x86-64-v4 over the whole run, states and
 *   outputs (the same partial sums per row, only the passes and the masks differ).
 * - To rounding over 10^5 steps: each level against the baseline level, and both against
 *   a reference that steps the stored coefficients in long double (column order, as the
 *   header documents the product), the largest difference over the run relative to the
 *   largest state.
 * - Nothing read past the plant's coefficients (copied to the very end of an allocation of
 *   exactly sp_plant_coeff_used elements, which the sanitizer build checks) and nothing
 *   written past the states (the slots after n_states keep a marker).
 * Both real-number variants. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sixpole/sixpole.h"
/* sp_plant_init_isa: a level below the CPU's, forced. */
#include "internal.h"

#include "../check.h"
#include "cpu_level.h"

#ifndef SP_TEST_DISPATCH
#error "tests/unit/band/CMakeLists.txt defines SP_TEST_DISPATCH"
#endif

#define STEPS 100000
#define NMAX 16
#define MARK ((sp_real_t)7.25)

/* Measured on x86-64-v4 (double / float): a level against the baseline up to 1.1e-15 /
 * 6.6e-7 relative over the run, each level against the long double reference as close as
 * the baseline is (1e-15 / 6e-7); the bounds leave about a decade. */
#if SP_REAL_IS_FLOAT
#define TOL 5e-6
#else
#define TOL 1e-14
#endif

typedef enum {
    shape_free,     /* first mass free, every other shaft elastic: dense_chain = n */
    shape_grounded, /* every shaft elastic, the first to w_0: nx = 2 n */
    shape_gap,      /* first mass free and the middle shaft a damper only */
    shape_angles,   /* shape_free with angles */
    shape_tree,     /* gears and branches: the baseline */
    shape_tustin,   /* shape_free by the trapezoidal rule: the baseline */
    shape_lags      /* shape_free with lagged masses: the baseline */
} shape_t;

static const char *const shape_name[] = {"free", "grounded", "gap", "angles",
                                         "tree", "tustin", "lags"};

/* Unequal masses and shafts (a fixed pseudo-random pattern), so that no two rows of
 * [E F] are alike. */
static void make_chain(shape_t shape, int n, sp_component_t *k, double *lag_s)
{
    memset(k, 0, (size_t)n * sizeof *k);
    uint64_t g = 977u + (uint64_t)n;
    for (int i = 0; i < n; ++i) {
        g = g * UINT64_C(6364136223846793005) + UINT64_C(1442695040888963407);
        const double r = (double)(g >> 40) / (double)(UINT64_C(1) << 24);
        const int free_first = i == 0 && shape != shape_grounded;
        const int gap = shape == shape_gap && i == n / 2;
        k[i].inertia_kg_m2 = 0.01 + 0.04 * r;
        k[i].stiffness_nm_rad = free_first || gap ? 0.0 : 300.0 + 1500.0 * r;
        k[i].damping_nms_rad = free_first ? 0.0 : 0.1 + 0.4 * r;
        k[i].friction_nms_rad = 0.002 + 0.01 * r;
        if (shape == shape_tree && i > 0) {
            k[i].parent = (i + 1) / 2;
            k[i].gear_ratio = 1.5 + r;
        }
        lag_s[i] = i % 2 == 0 ? 1e-3 * (1.0 + r) : 0.0;
    }
}

typedef struct {
    sp_plant_t p;
    sp_real_t *coeff; /* exactly sp_plant_coeff_used elements, the plant's coefficients */
    sp_real_t *x;
    sp_real_t *y;
    int nu;
} plant_run_t;

static int plant_open(plant_run_t *r, shape_t shape, int n, sp_isa_t limit)
{
    sp_component_t k[NMAX];
    double lag_s[NMAX];
    make_chain(shape, n, k, lag_s);
    const sp_chain_t chain = {k, n, shape == shape_angles};
    const size_t cl = (size_t)SP_COEFF_LEN_LAGS(n);
    const size_t wl = (size_t)SP_WORK_LEN_LAGS(n);
    sp_real_t *storage = malloc(cl * sizeof *storage);
    double *work = malloc(wl * sizeof *work);
    memset(r, 0, sizeof *r);
    int st = SP_ERR_ARGUMENT;
    if (storage != NULL && work != NULL) {
        st = shape == shape_lags
                 ? sp_plant_init_lags(&r->p, &chain, lag_s, 1e-3, sp_method_zoh, storage, cl,
                                      work, wl, NULL)
                 : sp_plant_init_isa(&r->p, &chain, 1e-3,
                                     shape == shape_tustin ? sp_method_tustin : sp_method_zoh,
                                     sp_kernel_dense, limit, storage, cl, work, wl, NULL);
    }
    free(work);
    if (st < 0) {
        free(storage);
        return -1;
    }
    /* The coefficients at the very end of an allocation of their own size. */
    const size_t used = sp_plant_coeff_used(&r->p);
    r->coeff = malloc(used * sizeof *r->coeff);
    const size_t len = (size_t)SP_STATE_LEN(n);
    r->x = malloc(len * sizeof *r->x);
    r->y = calloc((size_t)SP_NY(n), sizeof *r->y);
    r->nu = SP_NU(n) + 2 * r->p.n_lags;
    if (r->coeff == NULL || r->x == NULL || r->y == NULL) {
        free(storage);
        return -1;
    }
    memcpy(r->coeff, storage, used * sizeof *r->coeff);
    free(storage);
    r->p.coeff = r->coeff;
    /* Every speed and twist of order one; the slots past the states marked, except the
     * angles', which the step owns. */
    sp_state_zero(&r->p, r->x);
    uint64_t g = 12345;
    for (int i = 0; i < r->p.n_states; ++i) {
        g = g * UINT64_C(6364136223846793005) + UINT64_C(1442695040888963407);
        r->x[i] = (sp_real_t)((double)(g >> 40) / (double)(UINT64_C(1) << 24) - 0.5);
    }
    if (!r->p.angles) {
        for (size_t i = (size_t)r->p.n_states; i < len; ++i) {
            r->x[i] = MARK;
        }
    }
    return 0;
}

static void plant_close(plant_run_t *r)
{
    free(r->coeff);
    free(r->x);
    free(r->y);
}

/* Ad and Bd of the plant, in double. */
static double *step_matrix(const sp_plant_t *p)
{
    const size_t nx = (size_t)p->n_states;
    const size_t nu = (size_t)SP_NU(p->n_masses);
    if (nx == 0) {
        return NULL;
    }
    double *m = calloc(nx * nx + nx * nu, sizeof *m);
    if (m != NULL && sp_plant_discrete(p, m, m + nx * nx) != SP_OK) {
        free(m);
        return NULL;
    }
    return m;
}

/* The input of step k: torque square waves on the first and the last mass, the drive
 * speed w_0 a slow wave, the lag inputs (if any) a third. */
static void input_at(long k, int n, int nu, sp_real_t *u)
{
    for (int i = 0; i < nu; ++i) {
        u[i] = (k & 256) != 0 ? (sp_real_t)0.1 : (sp_real_t)-0.05;
    }
    u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
    u[n - 1] = (k & 1024) != 0 ? (sp_real_t)0.3 : (sp_real_t)-0.2;
    u[n] = (k & 4096) != 0 ? (sp_real_t)2 : (sp_real_t)0;
}

/* The level sp_plant_init must give the shape (the CPU's is `top`). */
static int expected_level(shape_t shape, int n, int top)
{
    const int chain = shape == shape_free || shape == shape_grounded || shape == shape_gap ||
                      shape == shape_angles;
    return chain && n >= 3 && n <= NMAX ? top : 0;
}

/* One shape at every level up to `top`, in lockstep with the long double reference.
 * Returns the largest level-to-baseline difference (relative). */
static double check_shape(shape_t shape, int n, int top)
{
    plant_run_t run[LEVELS];
    memset(run, 0, sizeof run);
    int opened = 1;
    for (int l = 0; l <= top; ++l) {
        opened &= plant_open(&run[l], shape, n, (sp_isa_t)l) == 0;
    }
    CHECK(opened);
    if (!opened) {
        for (int l = 0; l <= top; ++l) {
            plant_close(&run[l]);
        }
        return 0.0;
    }
    const sp_plant_t *base = &run[0].p;
    const int nx = base->n_states;
    const int nu = run[0].nu;
    const size_t used = sp_plant_coeff_used(base);
    const size_t len = (size_t)SP_STATE_LEN(n);
    const size_t ny = (size_t)SP_NY(n);
    CHECK(base->isa == sp_isa_baseline);
    CHECK(base->dense_chain ==
          (shape == shape_free || shape == shape_angles || shape == shape_tustin ? n : 0));
    /* sp_plant_discrete takes the plants without lags. */
    double *m0 = shape == shape_lags ? NULL : step_matrix(base);
    CHECK(m0 != NULL || shape == shape_lags);
    for (int l = 1; l <= top; ++l) {
        const int want = l < expected_level(shape, n, top) ? l : expected_level(shape, n, top);
        CHECK((int)run[l].p.isa == want);
        CHECK(strcmp(sp_plant_isa_str(&run[l].p), level_name[want]) == 0);
        CHECK(sp_plant_coeff_used(&run[l].p) == used && run[l].p.n_states == nx);
        /* NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
        CHECK(memcmp(run[l].coeff, run[0].coeff, used * sizeof *run[0].coeff) == 0);
        if (m0 != NULL) {
            double *m = step_matrix(&run[l].p);
            const size_t ml = (size_t)nx * (size_t)(nx + SP_NU(n));
            CHECK(m != NULL && memcmp(m, m0, ml * sizeof *m) == 0);
            free(m);
        }
    }
    free(m0);

    sp_real_t u[SP_NU(NMAX) + 2 * NMAX];
    long double ref[2 * NMAX] = {0.0L};
    long double dref[2 * NMAX] = {0.0L};
    for (int i = 0; i < nx; ++i) {
        ref[i] = (long double)run[0].x[i];
    }
    const sp_real_t *g = run[0].coeff;
    double biggest = 0.0;
    double to_base[LEVELS] = {0.0};
    double to_ref[LEVELS] = {0.0};
    int first_same = 1;
    int v3_v4_same = 1;
    for (long s = 0; s < STEPS; ++s) {
        input_at(s, n, nu, u);
        for (int l = 0; l <= top; ++l) {
            sp_step(&run[l].p, run[l].x, u, run[l].y);
        }
        /* x += [E F] [x; u], column by column, in long double. */
        for (int r = 0; r < nx; ++r) {
            dref[r] = 0.0L;
        }
        for (int c = 0; c < nx + nu; ++c) {
            const long double v = c < nx ? ref[c] : (long double)u[c - nx];
            for (int r = 0; r < nx; ++r) {
                dref[r] += (long double)g[(size_t)c * (size_t)nx + (size_t)r] * v;
            }
        }
        for (int r = 0; r < nx; ++r) {
            ref[r] += dref[r];
        }
        /* NOLINTBEGIN(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
        if (s == 0) {
            for (int l = 1; l <= top; ++l) {
                first_same &= memcmp(run[l].y, run[0].y, ny * sizeof *u) == 0;
            }
        }
        if (top == 2) {
            v3_v4_same &= memcmp(run[1].x, run[2].x, len * sizeof *u) == 0 &&
                          memcmp(run[1].y, run[2].y, ny * sizeof *u) == 0;
        }
        /* NOLINTEND(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
        for (int i = 0; i < nx; ++i) {
            const double want = (double)ref[i];
            biggest = fmax(biggest, fabs(want));
            for (int l = 0; l <= top; ++l) {
                const double v = (double)run[l].x[i];
                to_base[l] = fmax(to_base[l], fabs(v - (double)run[0].x[i]));
                to_ref[l] = fmax(to_ref[l], fabs(v - want));
            }
        }
    }
    CHECK(first_same);
    CHECK(v3_v4_same);
    CHECK(biggest > 0.0);
    double worst = 0.0;
    for (int l = 0; l <= top; ++l) {
        int marks = 1;
        const sp_real_t mark = MARK;
        for (size_t i = (size_t)nx; i < len && !run[l].p.angles; ++i) {
            /* The same bits is the test. */
            /* NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
            marks &= memcmp(&run[l].x[i], &mark, sizeof mark) == 0;
        }
        CHECK(marks);
        if (l > 0 && (int)run[l].p.isa == l) {
            printf("%s %s n=%d nx=%d: %s against baseline %.2e, against long double %.2e "
                   "(baseline %.2e; relative, %d steps)\n",
                   SP_REAL_IS_FLOAT ? "float" : "double", shape_name[shape], n, nx,
                   level_name[l], to_base[l] / biggest, to_ref[l] / biggest,
                   to_ref[0] / biggest, STEPS);
        }
        CHECK(to_base[l] <= TOL * biggest);
        CHECK(to_ref[l] <= TOL * biggest);
        worst = fmax(worst, to_base[l] / biggest);
        plant_close(&run[l]);
    }
    return worst;
}

int main(void)
{
    const int cpu = cpuinfo_level();
    CHECK(cpu >= 0);
    const int top = SP_TEST_DISPATCH && cpu > 0 ? cpu : 0;
    {
        /* sp_plant_init's own choice for a six-mass chain: the CPU's level. */
        plant_run_t r;
        sp_component_t k[6];
        double lag_s[6];
        make_chain(shape_free, 6, k, lag_s);
        const sp_chain_t chain = {k, 6, 0};
        static sp_real_t coeff[SP_COEFF_LEN(6)];
        static double work[SP_WORK_LEN(6)];
        CHECK(sp_plant_init(&r.p, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(6), work,
                            SP_WORK_LEN(6), NULL) == SP_OK);
        CHECK((int)r.p.isa == top && r.p.dense_chain == 6);
        CHECK(strcmp(sp_plant_isa_str(&r.p), level_name[top]) == 0);
    }
    {
        /* auto with room for both kernels: a straight chain of 14 and 16 masses whose dense
         * step runs above the baseline stays dense (faster there than the band); limited
         * to the baseline, or at 17 masses, it is banded. */
        static const int sizes[] = {14, 16, 17};
        for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
            const int n = sizes[s];
            sp_component_t k[17];
            double lag_s[17];
            make_chain(shape_free, n, k, lag_s);
            const sp_chain_t chain = {k, n, 0};
            const size_t cl = (size_t)SP_COEFF_LEN(n) + (size_t)SP_BAND_COEFF_LEN(n);
            const size_t wl = (size_t)SP_WORK_LEN(n) + (size_t)SP_BAND_WORK_LEN(n);
            sp_real_t *coeff = malloc(cl * sizeof *coeff);
            double *work = malloc(wl * sizeof *work);
            CHECK(coeff != NULL && work != NULL);
            for (int limit = 0; limit < 2 && coeff != NULL && work != NULL; ++limit) {
                sp_plant_t p;
                CHECK(sp_plant_init_isa(&p, &chain, 1e-3, sp_method_zoh, sp_kernel_auto,
                                        limit == 0 ? SP_BAND_ISA_DEFAULT : sp_isa_baseline,
                                        coeff, cl, work, wl, NULL) == SP_OK);
                const int dense = limit == 0 && top > 0 && n <= 16;
                CHECK(p.kernel == (dense ? sp_kernel_dense : sp_kernel_banded));
                CHECK((int)p.isa == (limit == 0 ? top : 0));
                CHECK(p.dense_chain == (dense ? n : 0));
            }
            free(coeff);
            free(work);
        }
    }
    printf("CPU level %s (/proc/cpuinfo), dispatch %s: levels forced from baseline to %s\n",
           cpu >= 0 ? level_name[cpu] : "unknown", SP_TEST_DISPATCH ? "built" : "not built",
           level_name[top]);
    double worst = 0.0;
    for (int n = 1; n <= NMAX; ++n) {
        worst = fmax(worst, check_shape(shape_free, n, top));
        if (n >= 2) {
            worst = fmax(worst, check_shape(shape_grounded, n, top));
        }
    }
    worst = fmax(worst, check_shape(shape_gap, 7, top));
    worst = fmax(worst, check_shape(shape_gap, 12, top));
    worst = fmax(worst, check_shape(shape_angles, 6, top));
    worst = fmax(worst, check_shape(shape_tree, 6, top));
    worst = fmax(worst, check_shape(shape_tustin, 6, top));
    worst = fmax(worst, check_shape(shape_lags, 4, top));
    printf("largest level-to-baseline difference %.2e relative\n", worst);
    return check_report(SP_REAL_IS_FLOAT ? "dense_isa float" : "dense_isa double");
}
