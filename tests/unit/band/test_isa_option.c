/* sp_plant_init_options, the public way to limit the step's instruction-set level:
 * - options NULL is sp_plant_init, bit for bit (coefficients' step matrix and a run);
 * - every limit (each level and SP_ISA_AUTO) gives the level min(CPU, limit), the CPU's
 *   level read independently from /proc/cpuinfo (auto: sp_plant_init's own choice), and
 *   the same bits over 10^5 steps as the library's internal forcing of that level
 *   (sp_plant_init_isa, which test_band_isa checks against the dense exact kernel);
 * - at the baseline against the CPU's level the run differs, and only at rounding level,
 *   so on a CPU above the baseline the limit demonstrably changes the step (without
 *   dispatch, or on a baseline CPU, every limit gives the same bits);
 * - lags through the options are sp_plant_init_lags bit for bit, with any limit;
 * - a limit that is neither a level nor SP_ISA_AUTO is SP_ERR_ARGUMENT with sp_param_isa,
 *   and sp_param_name names it.
 * Both real-number variants. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sixpole/sixpole.h"
/* sp_plant_init_isa and SP_BAND_ISA_DEFAULT, the references. */
#include "internal.h"

#include "../check.h"
#include "cpu_level.h"

#ifndef SP_TEST_DISPATCH
#error "tests/unit/band/CMakeLists.txt defines SP_TEST_DISPATCH"
#endif

#define STEPS 100000
#define N_BAND 37
#define N_LAGS 6

#if SP_REAL_IS_FLOAT
#define TOL_LEVEL 5e-6
#else
#define TOL_LEVEL 1e-14
#endif

static void make_chain(int n, sp_component_t *k)
{
    memset(k, 0, (size_t)n * sizeof *k);
    for (int i = 0; i < n; ++i) {
        k[i].inertia_kg_m2 = i == 0 ? 0.012 : 0.030;
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 850.0;
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.35;
        k[i].friction_nms_rad = i == 0 ? 0.002 : 0.01;
    }
}

typedef struct {
    sp_plant_t p;
    sp_real_t *coeff;
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    int status;
} run_t;

enum { by_options, by_init, by_isa, by_lags };

static double lag_s[N_LAGS] = {2e-3, 0.0, 0.0, 0.0, 0.0, 5e-4};

/* A plant made one of four ways; status in r->status (coeff NULL when memory ran out). */
static void open_run(run_t *r, const sp_chain_t *chain, int how, const sp_plant_options_t *o,
                     sp_isa_t limit)
{
    const int n = chain->n_masses;
    const size_t cl = (size_t)SP_COEFF_LEN_LAGS(n) + (size_t)SP_BAND_COEFF_LEN(n);
    const size_t wl = (size_t)SP_WORK_LEN_LAGS(n) + (size_t)SP_BAND_WORK_LEN(n);
    double *work = malloc(wl * sizeof *work);
    memset(r, 0, sizeof *r);
    r->coeff = malloc(cl * sizeof *r->coeff);
    r->status = SP_ERR_STORAGE;
    if (work != NULL && r->coeff != NULL) {
        sp_diag_t diag = {0, sp_param_none};
        switch (how) {
        case by_options:
            r->status = sp_plant_init_options(&r->p, chain, 1e-3, sp_method_zoh, o, r->coeff,
                                              cl, work, wl, &diag);
            break;
        case by_init:
            r->status = sp_plant_init(&r->p, chain, 1e-3, sp_method_zoh, r->coeff, cl, work, wl,
                                      &diag);
            break;
        case by_isa:
            r->status = sp_plant_init_isa(&r->p, chain, 1e-3, sp_method_zoh, sp_kernel_auto,
                                          limit, r->coeff, cl, work, wl, &diag);
            break;
        default:
            r->status = sp_plant_init_lags(&r->p, chain, lag_s, 1e-3, sp_method_zoh, r->coeff,
                                           cl, work, wl, &diag);
            break;
        }
    }
    free(work);
    if (r->status >= 0) {
        sp_state_zero(&r->p, r->x);
    }
}

static void input_at(long k, int n, int n_in, sp_real_t *u)
{
    for (int i = 0; i < n_in; ++i) {
        u[i] = (sp_real_t)0;
    }
    u[0] = (k & 64) != 0 ? (sp_real_t)1 : (sp_real_t)-1;
    u[n - 1] = (k & 1024) != 0 ? (sp_real_t)0.3 : (sp_real_t)-0.2;
    u[n] = (sp_real_t)0.05;
    for (int i = SP_NU(n); i < n_in; ++i) {
        u[i] = (k & 256) != 0 ? (sp_real_t)0.5 : (sp_real_t)0;
    }
}

/* Steps a and b in lockstep: 1 when every output of every step is the same bit for bit;
 * the largest output difference relative to the largest output into *rel. */
static int same_run(run_t *a, run_t *b, long steps, double *rel)
{
    const int n = a->p.n_masses;
    const int n_in = SP_NU(n) + 2 * a->p.n_lags;
    const size_t ny = (size_t)SP_NY(n);
    sp_real_t u[SP_NU(SP_MAX_MASSES) + 2 * N_LAGS];
    int same = 1;
    double diff = 0.0;
    double big = 0.0;
    for (long k = 0; k < steps; ++k) {
        input_at(k, n, n_in, u);
        sp_step(&a->p, a->x, u, a->y);
        sp_step(&b->p, b->x, u, b->y);
        same &= memcmp(a->y, b->y, ny * sizeof a->y[0]) == 0;
        for (size_t i = 0; i < ny; ++i) {
            diff = fmax(diff, fabs((double)a->y[i] - (double)b->y[i]));
            big = fmax(big, fabs((double)b->y[i]));
        }
    }
    *rel = big > 0.0 ? diff / big : diff;
    return same && big > 0.0;
}

static void close_run(run_t *r)
{
    free(r->coeff);
}

int main(void)
{
    const int cpu = cpuinfo_level();
    CHECK(cpu >= 0);
    const int top = SP_TEST_DISPATCH && cpu > 0 ? cpu : 0;
    sp_component_t k[N_BAND];
    make_chain(N_BAND, k);
    const sp_chain_t chain = {k, N_BAND, 0};
    double rel = 0.0;
    run_t a;
    run_t b;

    /* NULL options: sp_plant_init. */
    open_run(&a, &chain, by_options, NULL, sp_isa_baseline);
    open_run(&b, &chain, by_init, NULL, sp_isa_baseline);
    CHECK(a.status == SP_OK && b.status == SP_OK);
    CHECK(a.p.kernel == sp_kernel_banded && a.p.isa == b.p.isa && a.p.band == b.p.band);
    CHECK(a.status == SP_OK && b.status == SP_OK && same_run(&a, &b, 2000, &rel));
    close_run(&a);
    close_run(&b);

    /* Every limit against the internal forcing; auto is sp_plant_init's own level. */
    const sp_isa_t limits[4] = {sp_isa_baseline, sp_isa_x86_64_v3, sp_isa_x86_64_v4,
                                SP_ISA_AUTO};
    for (int l = 0; l < 4; ++l) {
        sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
        o.isa_limit = limits[l];
        const sp_isa_t forced = l == 3 ? SP_BAND_ISA_DEFAULT : limits[l];
        const int want = top < (int)forced ? top : (int)forced;
        open_run(&a, &chain, by_options, &o, sp_isa_baseline);
        open_run(&b, &chain, by_isa, NULL, forced);
        CHECK(a.status == SP_OK && b.status == SP_OK);
        CHECK(a.p.kernel == sp_kernel_banded && (int)a.p.isa == want);
        CHECK(strcmp(sp_plant_isa_str(&a.p), level_name[want]) == 0);
        CHECK(a.status == SP_OK && b.status == SP_OK && same_run(&a, &b, STEPS, &rel));
        printf("%s limit %d: %s, as the internal forcing over %d steps\n",
               SP_REAL_IS_FLOAT ? "float" : "double", l, sp_plant_isa_str(&a.p), STEPS);
        close_run(&a);
        close_run(&b);
    }

    /* Baseline against the CPU's level: different bits above the baseline, to rounding. */
    {
        sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
        o.isa_limit = sp_isa_baseline;
        open_run(&a, &chain, by_options, &o, sp_isa_baseline);
        open_run(&b, &chain, by_options, NULL, sp_isa_baseline);
        CHECK(a.status == SP_OK && b.status == SP_OK);
        const int same = a.status == SP_OK && b.status == SP_OK && same_run(&a, &b, STEPS, &rel);
        printf("%s baseline against %s: %s, largest output difference %.2e relative over %d "
               "steps\n",
               SP_REAL_IS_FLOAT ? "float" : "double", sp_plant_isa_str(&b.p),
               same ? "identical" : "different", rel, STEPS);
        CHECK(same == (top == 0));
        CHECK(rel <= TOL_LEVEL);
        close_run(&a);
        close_run(&b);
    }

    /* Lags through the options (a dense plant): sp_plant_init_lags at every limit. */
    {
        sp_component_t kl[N_LAGS];
        make_chain(N_LAGS, kl);
        const sp_chain_t lagged = {kl, N_LAGS, 0};
        for (int l = 0; l < 4; ++l) {
            sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
            o.lag_time_constant_s = lag_s;
            o.isa_limit = limits[l];
            open_run(&a, &lagged, by_options, &o, sp_isa_baseline);
            open_run(&b, &lagged, by_lags, NULL, sp_isa_baseline);
            CHECK(a.status == SP_OK && b.status == SP_OK && a.p.n_lags == 2);
            CHECK(a.status == SP_OK && b.status == SP_OK && same_run(&a, &b, 5000, &rel));
            close_run(&a);
            close_run(&b);
        }
        /* A banded request with lags is refused as by sp_plant_init_kernel. */
        sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
        o.lag_time_constant_s = lag_s;
        o.kernel = sp_kernel_banded;
        open_run(&a, &lagged, by_options, &o, sp_isa_baseline);
        CHECK(a.status == SP_ERR_ARGUMENT);
        close_run(&a);
    }

    /* Limits that are not levels. */
    {
        const int bad[4] = {-1, 4, 5, 99};
        const size_t cl = (size_t)SP_BAND_COEFF_LEN(N_BAND) + (size_t)SP_COEFF_LEN(N_BAND);
        const size_t wl = (size_t)SP_BAND_WORK_LEN(N_BAND) + (size_t)SP_WORK_LEN(N_BAND);
        sp_real_t *coeff = malloc(cl * sizeof *coeff);
        double *work = malloc(wl * sizeof *work);
        CHECK(coeff != NULL && work != NULL);
        for (int i = 0; i < 4 && coeff != NULL && work != NULL; ++i) {
            sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
            o.isa_limit = (sp_isa_t)bad[i];
            sp_plant_t p;
            sp_diag_t diag = {7, sp_param_none};
            CHECK(sp_plant_init_options(&p, &chain, 1e-3, sp_method_zoh, &o, coeff, cl, work,
                                        wl, &diag) == SP_ERR_ARGUMENT);
            CHECK(diag.param == sp_param_isa && diag.mass == 0);
            /* diag may be NULL. */
            CHECK(sp_plant_init_options(&p, &chain, 1e-3, sp_method_zoh, &o, coeff, cl, work,
                                        wl, NULL) == SP_ERR_ARGUMENT);
        }
        /* An unknown kernel, as for sp_plant_init_kernel. */
        sp_plant_options_t o = SP_PLANT_OPTIONS_DEFAULT;
        o.kernel = (sp_kernel_t)7;
        sp_plant_t p;
        CHECK(coeff != NULL && work != NULL &&
              sp_plant_init_options(&p, &chain, 1e-3, sp_method_zoh, &o, coeff, cl, work, wl,
                                    NULL) == SP_ERR_ARGUMENT);
        free(coeff);
        free(work);
        CHECK(strcmp(sp_param_name(sp_param_isa), "instruction-set level") == 0);
    }
    return check_report(SP_REAL_IS_FLOAT ? "isa_option float" : "isa_option double");
}
