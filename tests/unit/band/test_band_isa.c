/* The banded step's instruction-set levels (SIXPOLE_DISPATCH): every level the build has
 * and this CPU runs, forced one by one with the library's internal sp_plant_init_isa, so
 * that the baseline's path stays tested on a CPU with AVX-512.
 * - sp_plant_init chooses the CPU's level, read here independently from /proc/cpuinfo's
 *   flags (x86-64-v4: AVX-512 F, BW, CD, DQ, VL on top of v3's AVX2, FMA, BMI1, BMI2),
 *   or the baseline in a build without the levels; sp_plant_isa_str names it.
 * - Bit for bit where the levels must agree: the step matrix (sp_plant_discrete, formed in
 *   double from the stored coefficients, which each level lays out in its own tiles), the
 *   outputs at the first step (formed without fused multiply-adds at every level), and
 *   x86-64-v3 against x86-64-v4 over the whole run (the same fused products per mass,
 *   only the vectors' width differs).
 * - To rounding where the fused multiply-adds of x86-64-v3 and v4 differ: 10^5 steps of a
 *   chain and of a geared tree against the baseline level and against the dense exact
 *   kernel (an O(n^3) exponential of the whole chain: an independent method), the largest
 *   difference over the run relative to the largest state.
 * Both real-number variants (the float layout has sixteen lanes at every level). */
#include <math.h>
#include <stdio.h>
#include <stdint.h>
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

/* Measured on x86-64-v4: a level against the baseline 6e-16 (double) and 2.3e-7 (float),
 * each against the dense kernel 2.6e-15 and 6.6e-7; the bounds leave a decade or more. */
#if SP_REAL_IS_FLOAT
#define TOL_LEVEL 5e-6
#define TOL_DENSE 1e-5
#else
#define TOL_LEVEL 1e-14
/* The dense kernel rounds differently throughout (band_test.cpp's bound, stiffer chains). */
#define TOL_DENSE 5e-12
#endif

/* The benchmark's chain (bench/lib/bench_long.c): n masses, band 6 at 1 ms. */
static void make_chain(int n, sp_component_t *k)
{
    /* The members not named here (later additions) are zero, their default. */
    memset(k, 0, (size_t)n * sizeof *k);
    for (int i = 0; i < n; ++i) {
        k[i].inertia_kg_m2 = i == 0 ? 0.012 : 0.030;
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 850.0;
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.35;
        k[i].friction_nms_rad = i == 0 ? 0.002 : 0.01;
        k[i].gear_ratio = 0.0;
        k[i].parent = 0;
    }
}

/* A gear train: every third mass a pinion (ratio 2.5) off the main line's latest mass. */
static void make_tree(int n, sp_component_t *k)
{
    make_chain(n, k);
    int tip = 1;
    for (int i = 1; i < n; ++i) {
        k[i].parent = tip;
        if (i % 3 == 2) {
            k[i].inertia_kg_m2 = 0.01;
            k[i].gear_ratio = 2.5;
        } else {
            tip = i + 1;
        }
    }
}

typedef struct {
    sp_plant_t p;
    sp_real_t *coeff;
    sp_real_t *x;
    sp_real_t *y;
} plant_run_t;

static int plant_open(plant_run_t *r, const sp_chain_t *chain, sp_kernel_t kernel,
                      sp_isa_t limit)
{
    const int n = chain->n_masses;
    const size_t cl = (size_t)SP_COEFF_LEN(n) + (size_t)SP_BAND_COEFF_LEN(n);
    const size_t wl = (size_t)SP_WORK_LEN(n) + (size_t)SP_BAND_WORK_LEN(n);
    double *work = malloc(wl * sizeof *work);
    r->coeff = malloc(cl * sizeof *r->coeff);
    r->x = calloc((size_t)SP_STATE_LEN(n), sizeof *r->x);
    r->y = calloc((size_t)SP_NY(n), sizeof *r->y);
    if (work == NULL || r->coeff == NULL || r->x == NULL || r->y == NULL) {
        free(work);
        return -1;
    }
    const int st = sp_plant_init_isa(&r->p, chain, 1e-3, sp_method_zoh, kernel, limit, r->coeff,
                                     cl, work, wl, NULL);
    free(work);
    if (st < 0) {
        return st;
    }
    /* Every speed and twist of order one (a fixed pseudo-random pattern). */
    uint64_t g = 12345;
    sp_state_zero(&r->p, r->x);
    for (int i = 0; i < r->p.n_states; ++i) {
        g = g * UINT64_C(6364136223846793005) + UINT64_C(1442695040888963407);
        r->x[i] = (sp_real_t)((double)(g >> 40) / (double)(UINT64_C(1) << 24) - 0.5);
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

/* The input of step k: a torque square wave on the first mass, a slower one on the last,
 * the drive speed w_0 at rest. */
static void input_at(long k, int n, sp_real_t *u)
{
    for (int i = 0; i <= n; ++i) {
        u[i] = (sp_real_t)0;
    }
    u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
    u[n - 1] = (k & 1024) != 0 ? (sp_real_t)0.3 : (sp_real_t)-0.2;
}

/* One shape at every level up to `top`, all in lockstep with the baseline level and the
 * dense kernel. */
static void check_shape(const char *shape, const sp_component_t *k, int n, int top)
{
    const sp_chain_t chain = {k, n, 0};
    plant_run_t dense;
    plant_run_t level[LEVELS];
    memset(&dense, 0, sizeof dense);
    memset(level, 0, sizeof level);
    int opened = plant_open(&dense, &chain, sp_kernel_dense, sp_isa_baseline) == 0;
    for (int l = 0; l <= top; ++l) {
        opened &= plant_open(&level[l], &chain, sp_kernel_banded, (sp_isa_t)l) == 0;
    }
    CHECK(opened);
    if (!opened) {
        plant_close(&dense);
        for (int l = 0; l <= top; ++l) {
            plant_close(&level[l]);
        }
        return;
    }
    CHECK(dense.p.kernel == sp_kernel_dense && dense.p.isa == sp_isa_baseline);
    CHECK(strcmp(sp_plant_isa_str(&dense.p), "baseline") == 0);
    for (int l = 0; l <= top; ++l) {
        CHECK(level[l].p.kernel == sp_kernel_banded);
        CHECK((int)level[l].p.isa == l);
        CHECK(strcmp(sp_plant_isa_str(&level[l].p), level_name[l]) == 0);
        CHECK(level[l].p.band == level[0].p.band && level[l].p.substeps == level[0].p.substeps);
    }
    /* The same coefficients in every level's layout: the same step matrix, bit for bit. */
    const size_t nx = (size_t)dense.p.n_states;
    const size_t len = nx * nx + nx * (size_t)SP_NU(n);
    double *base = step_matrix(&level[0].p);
    CHECK(base != NULL);
    for (int l = 1; l <= top && base != NULL; ++l) {
        double *m = step_matrix(&level[l].p);
        CHECK(m != NULL && memcmp(m, base, len * sizeof *m) == 0);
        free(m);
    }
    free(base);

    sp_real_t *u = calloc((size_t)SP_NU(n), sizeof *u);
    CHECK(u != NULL);
    if (u == NULL) {
        return;
    }
    const size_t ny = (size_t)SP_NY(n);
    double biggest = 0.0;
    double to_base[LEVELS] = {0.0};
    double to_dense[LEVELS] = {0.0};
    int first_same = 1;
    int v3_v4_same = 1;
    for (long s = 0; s < STEPS; ++s) {
        input_at(s, n, u);
        sp_step(&dense.p, dense.x, u, dense.y);
        for (int l = 0; l <= top; ++l) {
            sp_step(&level[l].p, level[l].x, u, level[l].y);
        }
        if (s == 0) {
            for (int l = 1; l <= top; ++l) {
                first_same &= memcmp(level[l].y, level[0].y, ny * sizeof *u) == 0;
            }
        }
        if (top == 2) {
            v3_v4_same &= memcmp(level[1].x, level[2].x, nx * sizeof *u) == 0;
        }
        for (size_t i = 0; i < nx; ++i) {
            const double ref = (double)dense.x[i];
            biggest = fmax(biggest, fabs(ref));
            for (int l = 0; l <= top; ++l) {
                const double v = (double)level[l].x[i];
                to_base[l] = fmax(to_base[l], fabs(v - (double)level[0].x[i]));
                to_dense[l] = fmax(to_dense[l], fabs(v - ref));
            }
        }
    }
    CHECK(first_same);
    CHECK(v3_v4_same);
    CHECK(biggest > 0.0);
    for (int l = 0; l <= top; ++l) {
        printf("%s %s n=%d band=%d: %s against baseline %.2e, against dense %.2e (relative, "
               "%d steps)\n",
               SP_REAL_IS_FLOAT ? "float" : "double", shape, n, level[l].p.band, level_name[l],
               to_base[l] / biggest, to_dense[l] / biggest, STEPS);
        CHECK(to_base[l] <= TOL_LEVEL * biggest);
        CHECK(to_dense[l] <= TOL_DENSE * biggest);
        plant_close(&level[l]);
    }
    plant_close(&dense);
    free(u);
}

int main(void)
{
    const int cpu = cpuinfo_level();
    CHECK(cpu >= 0);
    const int top = SP_TEST_DISPATCH && cpu > 0 ? cpu : 0;
    /* sp_plant_init's own choice: the CPU's level up to the library's limit. */
    const int want = top < (int)SP_BAND_ISA_DEFAULT ? top : (int)SP_BAND_ISA_DEFAULT;
    sp_component_t k[64];
    make_chain(40, k);
    const sp_chain_t chain = {k, 40, 0};
    {
        const size_t cl = (size_t)SP_COEFF_LEN(40) + (size_t)SP_BAND_COEFF_LEN(40);
        const size_t wl = (size_t)SP_WORK_LEN(40) + (size_t)SP_BAND_WORK_LEN(40);
        sp_real_t *coeff = malloc(cl * sizeof *coeff);
        double *work = malloc(wl * sizeof *work);
        sp_plant_t p;
        CHECK(coeff != NULL && work != NULL);
        CHECK(coeff != NULL && work != NULL &&
              sp_plant_init_kernel(&p, &chain, 1e-3, sp_method_zoh, sp_kernel_auto, coeff, cl,
                                   work, wl, NULL) == SP_OK);
        CHECK(coeff != NULL && work != NULL && p.kernel == sp_kernel_banded &&
              (int)p.isa == want && strcmp(sp_plant_isa_str(&p), level_name[want]) == 0);
        free(coeff);
        free(work);
    }
    printf("CPU level %s (/proc/cpuinfo), dispatch %s: sp_plant_init chooses %s; levels "
           "forced: baseline to %s\n",
           cpu >= 0 ? level_name[cpu] : "unknown", SP_TEST_DISPATCH ? "built" : "not built",
           level_name[want], level_name[top]);
    /* Forcing a level above the CPU's is capped at the CPU's. */
    CHECK((int)sp_band_isa_select(sp_isa_x86_64_v4) == top);
    CHECK(sp_band_isa_select(sp_isa_baseline) == sp_isa_baseline);

    /* Lengths off the tiles of 8 and 16 masses: both layouts pad differently. */
    make_chain(37, k);
    check_shape("chain", k, 37, top);
    make_tree(43, k);
    check_shape("tree", k, 43, top);
    return check_report(SP_REAL_IS_FLOAT ? "band_isa float" : "band_isa double");
}
