/* The chain, its discretisation and the fixed-step kernel through the public API:
 * validation diagnostics, exact closed forms, conservation laws, state carried across
 * calls, and the pole check. Built and run for the double and the float variant. */
#include <float.h>
#include <math.h>
#include <string.h>

#include "../check.h"
#include "sixpole/sixpole.h"
/* sp_plant_init_isa: the baseline level forced where a test pins its bits. */
#include "internal.h"

#define NMAX 16
static sp_real_t coeff[SP_COEFF_LEN(NMAX)];
static double work[SP_WORK_LEN(NMAX)];

/* Relative tolerance of the kernel's arithmetic for results of order one. */
static const double tol = SP_REAL_IS_FLOAT ? 2e-5 : 1e-11;

static int init(sp_plant_t *p, const sp_component_t *k, int n, double step, sp_method_t m,
                sp_diag_t *diag)
{
    const sp_chain_t chain = {k, n, 0};
    return sp_plant_init(p, &chain, step, m, coeff, SP_COEFF_LEN(NMAX), work,
                         SP_WORK_LEN(NMAX), diag);
}

static void test_validation(void)
{
    sp_component_t k[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_plant_t p;
    sp_diag_t d;
    const double bad[] = {0.0, -1.0, (double)NAN, (double)INFINITY};
    for (int b = 0; b < 4; ++b) {
        sp_component_t kb[2];
        memcpy(kb, k, sizeof k);
        kb[1].inertia_kg_m2 = bad[b];
        CHECK(init(&p, kb, 2, 1e-3, sp_method_zoh, &d) == SP_ERR_PARAMETER);
        CHECK(d.mass == 2 && d.param == sp_param_inertia);
    }
    const double bad_nonneg[] = {-1e-9, (double)NAN, (double)INFINITY, -(double)INFINITY};
    for (int b = 0; b < 4; ++b) {
        for (int which = 0; which < 3; ++which) {
            sp_component_t kb[2];
            memcpy(kb, k, sizeof k);
            double *field = which == 0   ? &kb[0].stiffness_nm_rad
                            : which == 1 ? &kb[0].damping_nms_rad
                                         : &kb[0].friction_nms_rad;
            *field = bad_nonneg[b];
            const sp_param_t want = which == 0   ? sp_param_stiffness
                                    : which == 1 ? sp_param_damping
                                                 : sp_param_friction;
            CHECK(init(&p, kb, 2, 1e-3, sp_method_zoh, &d) == SP_ERR_PARAMETER);
            CHECK(d.mass == 1 && d.param == want);
        }
    }
    const double bad_step[] = {0.0, -1e-3, (double)NAN, (double)INFINITY};
    for (int b = 0; b < 4; ++b) {
        CHECK(init(&p, k, 2, bad_step[b], sp_method_zoh, &d) == SP_ERR_STEP);
        CHECK(d.mass == 0 && d.param == sp_param_step);
    }
    CHECK(init(&p, k, 0, 1e-3, sp_method_zoh, &d) == SP_ERR_COUNT);
    CHECK(d.param == sp_param_count);
    const sp_chain_t big = {k, SP_MAX_MASSES + 1, 0};
    CHECK(sp_chain_validate(&big, &d) == SP_ERR_COUNT);
    const sp_chain_t chain = {k, 2, 0};
    CHECK(sp_plant_init(&p, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(2) - 1, work,
                        SP_WORK_LEN(2), &d) == SP_ERR_STORAGE);
    CHECK(sp_plant_init(&p, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(2), work,
                        SP_WORK_LEN(2) - 1, &d) == SP_ERR_STORAGE);
    CHECK(sp_plant_init(&p, &chain, 1e-3, (sp_method_t)7, coeff, SP_COEFF_LEN(2), work,
                        SP_WORK_LEN(2), &d) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_init(NULL, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(2), work,
                        SP_WORK_LEN(2), &d) == SP_ERR_ARGUMENT);
    CHECK(init(&p, k, 2, 1e-3, sp_method_zoh, &d) == SP_OK);
}

/* One mass with friction under a held torque: w[k] = tau/d (1 - exp(-k d T / I)). */
static void test_single_mass_closed_form(void)
{
    const sp_component_t k[1] = {{0.05, 0.0, 0.0, 0.2, 0.0, 0, 0.0, 0.0, 0.0}};
    const double step = 2e-3;
    const sp_method_t methods[2] = {sp_method_zoh, sp_method_component};
    for (int m = 0; m < 2; ++m) {
        sp_plant_t p;
        CHECK(init(&p, k, 1, step, methods[m], NULL) == SP_OK);
        CHECK(p.n_states == 1);
        sp_real_t x[SP_STATE_LEN(1)];
        const sp_real_t u[2] = {(sp_real_t)3.0, (sp_real_t)0};
        sp_real_t y[SP_NY(1)];
        sp_state_zero(&p, x);
        for (int i = 0; i <= 500; ++i) {
            sp_step(&p, x, u, y);
            const double want = 3.0 / 0.2 * -expm1(-(double)i * step * 0.2 / 0.05);
            CHECK_CLOSE(y[0], want, 15.0 * tol);
            CHECK_CLOSE(y[1], 0.0, 0.0);
            CHECK_CLOSE(y[2], 0.0, 0.0);
        }
    }
}

/* A mass tied to a fixed frame (w_0 = 0) by an undamped shaft: the exact solution under a
 * held torque is phi = -tau/c (1 - cos w t), a static twist of tau / c on average. */
static void test_grounded_oscillator(void)
{
    const double inertia = 0.02, c = 500.0, tau = 2.0, step = 1e-3;
    const sp_component_t k[1] = {{inertia, c, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_plant_t p;
    /* On the unit circle, rounding to float may push the pole out: a warning, not a failure. */
    CHECK(init(&p, k, 1, step, sp_method_zoh, NULL) >= SP_OK);
    CHECK(p.n_states == 2);
    sp_real_t x[SP_STATE_LEN(1)];
    const sp_real_t u[2] = {(sp_real_t)tau, (sp_real_t)0};
    sp_real_t y[SP_NY(1)];
    sp_state_zero(&p, x);
    const double wn = sqrt(c / inertia);
    for (int i = 0; i <= 2000; ++i) {
        sp_step(&p, x, u, y);
        const double t = (double)i * step;
        /* Shaft moment on the mass is c phi; phi' = w0 - w, so Mc = -tau (1 - cos wn t). */
        CHECK_CLOSE(y[2], -tau * (1.0 - cos(wn * t)), 50.0 * tol * tau);
        CHECK_CLOSE(y[0], tau / (inertia * wn) * sin(wn * t), 50.0 * tol * tau / (inertia * wn));
    }
}

/* A frictionless free chain: only the applied torques change the angular momentum, so
 * sum I_i w_i = sum tau_i t exactly under a zero-order hold and the trapezoidal rule
 * (both keep linear invariants), whatever the stiffness. The component-wise scheme holds
 * each neighbour's shaft moment over the step, so it does not: its momentum error is
 * checked to be of order T instead (test_component_order). */
static void test_momentum(void)
{
    sp_component_t k[8] = {{0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    for (int i = 0; i < 8; ++i) {
        k[i].inertia_kg_m2 = 0.01 + 0.003 * i;
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 200.0 * (i + 1);
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.05 * i;
        k[i].friction_nms_rad = 0.0;
    }
    const sp_method_t methods[2] = {sp_method_zoh, sp_method_tustin};
    for (int m = 0; m < 2; ++m) {
        sp_plant_t p;
        /* The rigid-body pole sits at 1: float rounding may move it either way. */
        CHECK(init(&p, k, 8, 5e-4, methods[m], NULL) >= SP_OK);
        sp_real_t x[SP_STATE_LEN(8)];
        sp_real_t u[SP_NU(8)] = {0};
        sp_real_t y[SP_NY(8)];
        u[0] = (sp_real_t)1.5;
        u[7] = (sp_real_t)-0.5;
        sp_state_zero(&p, x);
        for (int i = 0; i <= 1000; ++i) {
            sp_step(&p, x, u, y);
        }
        double momentum = 0.0;
        for (int i = 0; i < 8; ++i) {
            momentum += k[i].inertia_kg_m2 * (double)y[i];
        }
        CHECK_CLOSE(momentum, 1.0 * 1000 * 5e-4, 20.0 * tol);
    }
}

/* The caller owns the state: a run split in two halves, and two states sharing one set
 * of coefficients, give exactly the same numbers as one run. */
static void test_state_carried(void)
{
    const sp_component_t k[3] = {
        {0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}, {0.02, 400.0, 0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_plant_t p;
    CHECK(init(&p, k, 3, 1e-3, sp_method_zoh, NULL) == SP_OK);
    sp_real_t a[SP_STATE_LEN(3)], b[SP_STATE_LEN(3)];
    sp_real_t ya[SP_NY(3)], yb[SP_NY(3)];
    sp_state_zero(&p, a);
    sp_state_zero(&p, b);
    int same = 1;
    for (int i = 0; i < 400; ++i) {
        const sp_real_t u[SP_NU(3)] = {(sp_real_t)(i % 7) * (sp_real_t)0.1, (sp_real_t)0,
                                       (sp_real_t)(i % 3 == 0 ? -0.2 : 0.0), (sp_real_t)0};
        sp_step(&p, a, u, ya);
        if (i >= 200) {
            sp_step(&p, b, u, yb);
            // Bit for bit is the claim, -0.0 and NaN payloads included.
            // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
            same &= memcmp(ya, yb, sizeof ya) == 0;
        } else if (i == 199) {
            memcpy(b, a, sizeof b);
        }
    }
    CHECK(same);
}

/* The component-wise scheme's coupling error is of order T: halving the step roughly
 * halves its distance from the exact chain. */
static void test_component_order(void)
{
    const sp_component_t k[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    double err[3];
    for (int r = 0; r < 3; ++r) {
        const double step = 1e-4 / (double)(1 << r);
        const int steps = (int)(0.05 / step + 0.5);
        sp_plant_t pz, pc;
        static sp_real_t coeff2[SP_COEFF_LEN(2)];
        const sp_chain_t chain = {k, 2, 0};
        CHECK(init(&pz, k, 2, step, sp_method_zoh, NULL) == SP_OK);
        CHECK(sp_plant_init(&pc, &chain, step, sp_method_component, coeff2, SP_COEFF_LEN(2),
                            work, SP_WORK_LEN(2), NULL) == SP_OK);
        sp_real_t xz[SP_STATE_LEN(2)], xc[SP_STATE_LEN(2)], yz[SP_NY(2)], yc[SP_NY(2)];
        const sp_real_t u[3] = {(sp_real_t)1, (sp_real_t)0, (sp_real_t)0};
        sp_state_zero(&pz, xz);
        sp_state_zero(&pc, xc);
        double e = 0.0;
        for (int i = 0; i <= steps; ++i) {
            sp_step(&pz, xz, u, yz);
            sp_step(&pc, xc, u, yc);
            const double d = fabs((double)yz[SP_Y_ELASTIC(2, 2)] - (double)yc[SP_Y_ELASTIC(2, 2)]);
            e = d > e ? d : e;
        }
        err[r] = e;
    }
    CHECK(err[0] > 0.0);
    CHECK(err[0] / err[1] > 1.7 && err[0] / err[1] < 2.3);
    CHECK(err[1] / err[2] > 1.7 && err[1] / err[2] < 2.3);
}

/* Holding the neighbour's shaft moment over a step feeds energy into the shaft mode: on
 * the default plant (50 Hz mode) Lutskiv and Stasenko's scheme is unstable at 1 ms, which init
 * reports, and the growth is real; at 0.1 ms it is stable like the exact chain. */
static void test_component_stability(void)
{
    const sp_component_t k[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_plant_t p;
    CHECK(init(&p, k, 2, 1e-3, sp_method_component, NULL) == SP_WARN_UNSTABLE);
    double excess = 0.0;
    CHECK(sp_plant_check_poles(&p, &excess, work, SP_WORK_LEN(NMAX)) == SP_WARN_POLES);
    CHECK(excess > 1e-3);
    sp_real_t x[SP_STATE_LEN(2)], y[SP_NY(2)];
    const sp_real_t kick[3] = {(sp_real_t)1, (sp_real_t)0, (sp_real_t)0};
    const sp_real_t none[3] = {(sp_real_t)0, (sp_real_t)0, (sp_real_t)0};
    sp_state_zero(&p, x);
    sp_step(&p, x, kick, y);
    double early = 0.0, late = 0.0;
    for (int i = 1; i <= 1000; ++i) {
        sp_step(&p, x, none, y);
        const double m = fabs((double)y[SP_Y_ELASTIC(2, 2)]);
        if (i <= 100) {
            early = m > early ? m : early;
        } else if (i > 900) {
            late = m > late ? m : late;
        }
    }
    /* 800 steps at |lambda| = 1 + excess multiply the mode by about (1 + excess)^800. */
    CHECK(late > 10.0 * early);
    CHECK(init(&p, k, 2, 1e-4, sp_method_component, NULL) == SP_OK);
    CHECK(init(&p, k, 2, 1e-3, sp_method_zoh, NULL) == SP_OK);
}

/* sp_plant_discrete gives I + E and F; Ad must equal exp(A T) computed directly. */
static void test_discrete_matches_expm(void)
{
    const sp_component_t k[3] = {
        {0.012, 100.0, 0.01, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}, {0.02, 0.0, 0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_chain_t chain = {k, 3, 0};
    sp_plant_t p;
    CHECK(init(&p, k, 3, 1e-3, sp_method_zoh, NULL) == SP_OK);
    const int nx = sp_chain_states(&chain);
    CHECK(nx == 5 && p.n_states == 5);
    static double a[25], b[25], at[25], ad[25], bd[25], ref[25], w[SP_EXPM_WORK_LEN(5)];
    CHECK(sp_chain_model(&chain, a, b, NULL) == nx);
    for (int i = 0; i < nx * nx; ++i) {
        at[i] = a[i] * 1e-3;
    }
    CHECK(sp_expm(nx, at, ref, w, SP_EXPM_WORK_LEN(5)) == SP_OK);
    CHECK(sp_plant_discrete(&p, ad, bd) == SP_OK);
    for (int i = 0; i < nx * nx; ++i) {
        CHECK_CLOSE(ad[i], ref[i], SP_REAL_IS_FLOAT ? 1e-6 * (1.0 + fabs(ref[i])) : 1e-13);
    }
}

static void test_expm_closed_forms(void)
{
    static double w[SP_EXPM_WORK_LEN(3)];
    for (int e = -3; e <= 3; ++e) {
        const double th = 0.7 * pow(10.0, e);
        const double rot[4] = {0.0, -th, th, 0.0};
        double out[4];
        CHECK(sp_expm(2, rot, out, w, SP_EXPM_WORK_LEN(2)) == SP_OK);
        const double s = 1e-14 * (1.0 + th);
        CHECK_CLOSE(out[0], cos(th), s);
        CHECK_CLOSE(out[1], -sin(th), s);
        CHECK_CLOSE(out[2], sin(th), s);
        CHECK_CLOSE(out[3], cos(th), s);
        CHECK(sp_expm_minus_identity(2, rot, out, w, SP_EXPM_WORK_LEN(2)) == SP_OK);
        /* cos - 1 keeps its relative precision however small th is. */
        CHECK_CLOSE(out[0], -2.0 * sin(th / 2) * sin(th / 2), 1e-14 * th * th + 1e-16 * th * th * th);
    }
    const double nil[9] = {0.0, 2.0, 3.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0};
    double out[9];
    CHECK(sp_expm(3, nil, out, w, SP_EXPM_WORK_LEN(3)) == SP_OK);
    const double want[9] = {1.0, 2.0, 3.0 + 5.0, 0.0, 1.0, 5.0, 0.0, 0.0, 1.0};
    for (int i = 0; i < 9; ++i) {
        CHECK_CLOSE(out[i], want[i], 1e-14);
    }
    const double bad[4] = {(double)NAN, 0.0, 0.0, 1.0};
    CHECK(sp_expm(2, bad, out, w, SP_EXPM_WORK_LEN(2)) == SP_ERR_NUMERIC);
    CHECK(sp_expm(2, nil, out, w, SP_EXPM_WORK_LEN(2) - 1) == SP_ERR_STORAGE);
}

/* The pole check on plants whose spectrum is known. A damped single mass has the one pole
 * exp(-d T / I). An undamped grounded oscillator has two states, so the eigenvalues of
 * its stored step matrix I + E are a conjugate pair (w T well below pi) with
 * |lambda|^2 = det(I + E) = 1 + tr E + det E: an independent closed form for the excess,
 * taken from the stored coefficients through sp_plant_discrete. Exactly, the pair is on the
 * unit circle; in double it stays within rounding of it and the check passes; rounding E
 * to float moves it by about 1e-8 inwards or outwards depending on the stiffness, and the
 * check must report exactly the outward ones. */
static void test_pole_check(void)
{
    sp_plant_t p;
    double excess = 0.0;
    const sp_component_t damped[1] = {{0.05, 0.0, 0.0, 0.2, 0.0, 0, 0.0, 0.0, 0.0}};
    CHECK(init(&p, damped, 1, 1e-3, sp_method_zoh, NULL) == SP_OK);
    CHECK(sp_plant_check_poles(&p, &excess, work, SP_WORK_LEN(NMAX)) == SP_OK);
    CHECK_CLOSE(excess, expm1(-1e-3 * 0.2 / 0.05), SP_REAL_IS_FLOAT ? 1e-9 : 1e-16);

    const double inertia = 0.02, step = 1e-3;
    int outward = 0, inward = 0;
    for (int k = 0; k < 24; ++k) {
        /* w T from 0.3 to about 1.0. */
        const double wt = 0.3 + 0.03 * (double)k;
        const double c = inertia * (wt / step) * (wt / step);
        const sp_component_t ring[1] = {{inertia, c, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
        const int status = init(&p, ring, 1, step, sp_method_zoh, NULL);
        CHECK(status == SP_OK || (SP_REAL_IS_FLOAT && status == SP_WARN_POLES));
        double ad[4], bd[2 * SP_NU(1)];
        CHECK(sp_plant_discrete(&p, ad, bd) == SP_OK);
        const double e00 = ad[0] - 1.0, e11 = ad[3] - 1.0;
        const double grow = e00 + e11 + e00 * e11 - ad[1] * ad[2];
        const double ref = grow / (sqrt(1.0 + grow) + 1.0);
        const int got = sp_plant_check_poles(&p, &excess, work, SP_WORK_LEN(NMAX));
        CHECK(got == status);
        /* Both sides are accurate to a few ulps of |lambda - 1| ~ w T. */
        CHECK_CLOSE(excess, ref, 1e-14);
        /* The header's resolution is 64 n_states ulps of the largest |lambda - 1|. */
        const double resolvable = 64.0 * 2.0 * DBL_EPSILON * 1.1 * wt;
        if (ref > 2.0 * resolvable) {
            CHECK(got == SP_WARN_POLES);
            ++outward;
        } else if (ref < 0.0) {
            CHECK(got == SP_OK);
            ++inward;
        }
        if (!SP_REAL_IS_FLOAT) {
            CHECK(got == SP_OK);
            CHECK(fabs(ref) < 1e-14);
        }
    }
    if (SP_REAL_IS_FLOAT) {
        /* Rounding to float must have moved some pairs each way, visibly. */
        CHECK(outward > 0 && inward > 0);
    }

    const sp_component_t free_ring[2] = {{0.012, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, {0.03, 850.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    CHECK(init(&p, free_ring, 2, 1e-3, sp_method_zoh, NULL) >= SP_OK);
    const int status = sp_plant_check_poles(&p, &excess, work, SP_WORK_LEN(NMAX));
    CHECK(status == SP_OK || (SP_REAL_IS_FLOAT && status == SP_WARN_POLES));
    if (!SP_REAL_IS_FLOAT) {
        CHECK(status == SP_OK);
    }
    /* The rigid-body pole of a free chain is 1 exactly (E maps the common speed to 0);
     * the shaft pair is on the unit circle up to rounding to sp_real_t. */
    CHECK(fabs(excess) < (SP_REAL_IS_FLOAT ? 1e-7 : 1e-12));
}

/* A gear of ratio exactly 1 and a parent naming the previous mass take the geared
 * output path; they must give the straight chain's outputs and states bit for bit, for
 * every method, with and without angles. */
static void test_geared_path_is_the_chain(void)
{
    const sp_component_t plain[3] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0},
                                     {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0},
                                     {0.02, 400.0, 0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_component_t marked[3] = {{0.012, 0.0, 0.0, 0.002, 1.0, 0, 0.0, 0.0, 0.0},
                                      {0.030, 850.0, 0.35, 0.01, 0.0, 1, 0.0, 0.0, 0.0},
                                      {0.02, 400.0, 0.1, 0.0, 1.0, 2, 0.0, 0.0, 0.0}};
    static sp_real_t coeff_b[SP_COEFF_LEN(3)];
    const sp_method_t methods[3] = {sp_method_zoh, sp_method_tustin, sp_method_component};
    for (int m = 0; m < 3; ++m) {
        for (int angles = 0; angles < 2; ++angles) {
            const sp_chain_t ca = {plain, 3, angles};
            const sp_chain_t cb = {marked, 3, angles};
            sp_plant_t pa;
            sp_plant_t pb;
            const double step = 1e-4;
            /* Both at the baseline level: the plain chain would step at the CPU's level,
             * where the geared one keeps the baseline's. */
            const int sa = sp_plant_init_isa(&pa, &ca, step, methods[m], sp_kernel_auto,
                                             sp_isa_baseline, coeff, SP_COEFF_LEN(NMAX), work,
                                             SP_WORK_LEN(NMAX), NULL);
            const int sb = sp_plant_init_isa(&pb, &cb, step, methods[m], sp_kernel_auto,
                                             sp_isa_baseline, coeff_b, SP_COEFF_LEN(3), work,
                                             SP_WORK_LEN(NMAX), NULL);
            CHECK(sa >= 0 && sb == sa);
            CHECK(!pa.geared && pb.geared);
            sp_real_t xa[SP_STATE_LEN(3)];
            sp_real_t xb[SP_STATE_LEN(3)];
            sp_real_t ya[SP_NY(3)];
            sp_real_t yb[SP_NY(3)];
            sp_state_zero(&pa, xa);
            sp_state_zero(&pb, xb);
            int same = 1;
            for (int k = 0; k < 300; ++k) {
                const sp_real_t u[SP_NU(3)] = {(sp_real_t)(k < 100 ? 1.0 : -0.5), 0,
                                               (sp_real_t)(k < 200 ? 0.0 : 0.3), 0};
                sp_step(&pa, xa, u, ya);
                sp_step(&pb, xb, u, yb);
                /* The same bits is the test (-0.0 against 0.0 would be a difference). */
                /* NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
                same &= memcmp(ya, yb, sizeof ya) == 0 && memcmp(xa, xb, sizeof xa) == 0;
            }
            CHECK(same);
        }
    }
}

/* An undamped, frictionless tree with gears of both signs and no input keeps its energy
 * sum I w^2 / 2 + Mc^2 / (2 c), read from the outputs alone: the zero-order hold is exact
 * at the samples, so only rounding may change it. */
static void test_tree_energy(void)
{
    const sp_component_t k[5] = {{0.012, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
                                 {0.05, 900.0, 0.0, 0.0, 4.0, 0, 0.0, 0.0, 0.0},
                                 {0.2, 3000.0, 0.0, 0.0, -2.0, 2, 0.0, 0.0, 0.0},
                                 {0.1, 1500.0, 0.0, 0.0, 0.0, 2, 0.0, 0.0, 0.0},
                                 {0.03, 700.0, 0.0, 0.0, -0.7, 1, 0.0, 0.0, 0.0}};
    const sp_chain_t chain = {k, 5, 0};
    sp_plant_t p;
    CHECK(sp_plant_init(&p, &chain, 5e-4, sp_method_zoh, coeff, SP_COEFF_LEN(NMAX), work,
                        SP_WORK_LEN(NMAX), NULL) >= 0);
    sp_real_t x[SP_STATE_LEN(5)];
    sp_real_t y[SP_NY(5)];
    const sp_real_t none[SP_NU(5)] = {0, 0, 0, 0, 0, 0};
    sp_state_zero(&p, x);
    x[0] = (sp_real_t)100.0;
    x[2] = (sp_real_t)-20.0;
    double first = 0.0;
    double worst = 0.0;
    for (int step = 0; step < 4000; ++step) {
        sp_step(&p, x, none, y);
        double e = 0.0;
        for (int i = 0; i < 5; ++i) {
            const double w = (double)y[i];
            const double mc = (double)y[SP_Y_ELASTIC(5, i + 1)];
            e += 0.5 * k[i].inertia_kg_m2 * w * w;
            e += k[i].stiffness_nm_rad > 0.0 ? 0.5 * mc * mc / k[i].stiffness_nm_rad : 0.0;
        }
        first = step == 0 ? e : first;
        worst = fmax(worst, fabs(e - first) / first);
    }
    CHECK(worst < (SP_REAL_IS_FLOAT ? 1e-4 : 1e-10));
}

/* The dense step's increment at the baseline level (forced: the levels above it sum
 * each row in parts, tests/unit/band/test_dense_isa.c) against the product formed column
 * by column in the kernel's documented order (x += E x + F u, each row summing its columns left to right,
 * sp_real_t arithmetic), bit for bit, for every state count of the blocked kernels: chains
 * of 1 to NMAX masses, free and grounded, with shafts missing, geared trees and lagged
 * masses. The plant's coefficients are copied to the very end of a buffer, exactly
 * sp_plant_coeff_used of them, so a read past them is a read past the array (which the
 * sanitizer build reports). */
#define LAG_NMAX 4
static sp_real_t lag_coeff[SP_COEFF_LEN_LAGS(LAG_NMAX)];
static double lag_work[SP_WORK_LEN_LAGS(LAG_NMAX)];
static sp_real_t tight[SP_COEFF_LEN(NMAX)];

static void test_dense_column_order(void)
{
    const int nmax = SP_MAX_MASSES < NMAX ? SP_MAX_MASSES : NMAX;
    unsigned seed = 12345u;
    int plants = 0;
    for (int shape = 0; shape < 5; ++shape) {
        for (int n = 1; n <= (shape == 4 ? LAG_NMAX : nmax); ++n) {
            sp_component_t k[NMAX];
            double lag_s[NMAX];
            for (int i = 0; i < n; ++i) {
                seed = seed * 1103515245u + 12345u;
                const double r = (double)(seed >> 8) / 16777216.0;
                const sp_component_t ki = {0.01 + 0.05 * r,
                                           (i == 0 && shape != 1) || (shape == 2 && i % 3 == 2)
                                               ? 0.0
                                               : 200.0 + 2000.0 * r,
                                           0.4 * r,
                                           0.01 * r,
                                           shape == 3 && i > 0 ? 1.5 + r : 0.0,
                                           shape == 3 && i > 0 ? (i + 1) / 2 : 0,
                                           0.0,
                                           0.0,
                                           0.0};
                k[i] = ki;
                lag_s[i] = i % 2 == 0 ? 1e-3 * (1.0 + r) : 0.0;
            }
            const sp_chain_t chain = {k, n, 0};
            sp_plant_t p;
            const int st = shape == 4 ? sp_plant_init_lags(&p, &chain, lag_s, 1e-3,
                                                           sp_method_zoh, lag_coeff,
                                                           SP_COEFF_LEN_LAGS(LAG_NMAX), lag_work,
                                                           SP_WORK_LEN_LAGS(LAG_NMAX), NULL)
                                      : sp_plant_init_isa(&p, &chain, 1e-3, sp_method_zoh,
                                                          sp_kernel_dense, sp_isa_baseline,
                                                          coeff, SP_COEFF_LEN(NMAX), work,
                                                          SP_WORK_LEN(NMAX), NULL);
            CHECK(st >= SP_OK && p.kernel == sp_kernel_dense && p.isa == sp_isa_baseline);
            if (st < SP_OK) {
                continue;
            }
            ++plants;
            const size_t used = sp_plant_coeff_used(&p);
            const size_t room = sizeof tight / sizeof tight[0];
            CHECK(used <= room);
            sp_real_t *g = tight + (room - used);
            memcpy(g, p.coeff, used * sizeof *g);
            p.coeff = g;
            const int nx = p.n_states;
            const int nu = SP_NU(n) + 2 * p.n_lags;
            sp_real_t x[SP_STATE_LEN(NMAX)];
            sp_real_t want[SP_STATE_LEN(NMAX)] = {0};
            sp_real_t u[SP_NU(NMAX) + 2 * LAG_NMAX] = {0};
            sp_real_t y[SP_NY(NMAX)];
            sp_state_zero(&p, x);
            int same = 1;
            for (int step = 0; step < 200; ++step) {
                for (int c = 0; c < nu; ++c) {
                    seed = seed * 1103515245u + 12345u;
                    u[c] = (sp_real_t)((double)(seed >> 8) / 8388608.0 - 1.0);
                }
                for (int r = 0; r < nx; ++r) {
                    /* One product and one sum a statement: nothing to fuse. */
                    sp_real_t s = g[r] * x[0];
                    for (int c = 1; c < nx + nu; ++c) {
                        const sp_real_t v = c < nx ? x[c] : u[c - nx];
                        const sp_real_t prod = g[c * nx + r] * v;
                        s += prod;
                    }
                    want[r] = x[r] + s;
                }
                /* The outputs from the state at the start of the step (sixpole.h, y):
                 * speeds, shaft moments c phi + d (w_prev - w), elastic moments. Geared
                 * plants scale w_prev; the plain chains are checked here. */
                sp_real_t want_y[3 * NMAX];
                const sp_real_t *kc = g + nx * (nx + nu);
                for (int i = 0; i < n; ++i) {
                    const sp_real_t mc = kc[i] * x[p.twist[i]];
                    const sp_real_t wp = i == 0 ? u[n] : x[i - 1];
                    want_y[i] = x[i];
                    want_y[n + i] = mc + kc[n + i] * (wp - x[i]);
                    want_y[2 * n + i] = mc;
                }
                sp_step(&p, x, u, y);
                /* NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
                same &= memcmp(x, want, (size_t)nx * sizeof x[0]) == 0;
                if (!p.geared) {
                    /* NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
                    same &= memcmp(y, want_y, (size_t)(3 * n) * sizeof y[0]) == 0;
                }
            }
            if (!same) {
                printf("dense step or outputs differ from the column order: shape %d, n %d, "
                       "nx %d\n",
                       shape, n, nx);
            }
            CHECK(same);
        }
    }
    CHECK(plants == 4 * nmax + LAG_NMAX);
}

int main(void)
{
    test_validation();
    test_single_mass_closed_form();
    test_grounded_oscillator();
    test_momentum();
    test_state_carried();
    test_component_order();
    test_component_stability();
    test_discrete_matches_expm();
    test_expm_closed_forms();
    test_pole_check();
    test_geared_path_is_the_chain();
    test_tree_energy();
    test_dense_column_order();
    return check_report(SP_REAL_IS_FLOAT ? "test_plant (float)" : "test_plant (double)");
}
