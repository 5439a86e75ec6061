/* The angles of the masses through the public API: closed forms, the plant without
 * angles unchanged bit for bit, resolution after 10^6 turns, turn counting in both
 * directions, and the argument checks of sp_plant_angle. Built and run for the double
 * and the float variant (on the host and on the emulated Cortex-M4). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../check.h"
#include "sixpole/sixpole.h"

#define NMAX 4
#define TWO_PI 6.283185307179586477
static sp_real_t coeff[SP_COEFF_LEN(NMAX)];
static sp_real_t coeff_off[SP_COEFF_LEN(NMAX)];
static double work[SP_WORK_LEN(NMAX)];

/* Zero without comparing floats for equality (-Wfloat-equal). */
static int is_zero(double v)
{
    return !(v < 0.0) && !(v > 0.0);
}

static const sp_method_t methods[3] = {sp_method_zoh, sp_method_tustin, sp_method_component};

/* Relative error of the kernel's arithmetic for results of order one. */
static const double tol = SP_REAL_IS_FLOAT ? 2e-6 : 1e-13;

static int init(sp_plant_t *p, sp_real_t *storage, const sp_component_t *k, int n,
                int angles, double step, sp_method_t m)
{
    const sp_chain_t chain = {k, n, angles};
    return sp_plant_init(p, &chain, step, m, storage, SP_COEFF_LEN(NMAX), work,
                         SP_WORK_LEN(NMAX), NULL);
}

/* The angle of mass i in turns, from the state, in double. */
static double turns_of(const sp_plant_t *p, const sp_real_t *x, int mass)
{
    long turns = 0;
    double fraction = 0.0;
    const int status = sp_plant_angle(p, x, mass, &turns, &fraction);
    CHECK(status == SP_OK);
    CHECK(fabs(fraction) < 1.0);
    return (double)turns + fraction;
}

/* A free rigid mass under a constant torque from rest: theta = tau t^2 / (2 I). Every
 * method is exact here (w is linear in t, so the trapezoid integrates it exactly, and
 * the component-wise scheme has no neighbour). With friction d the zoh angle is
 * tau/d (t - I/d (1 - e^{-d t / I})). */
static void test_rigid_mass_closed_form(void)
{
    const double inertia = 0.05;
    const double tau = 0.8;
    const double step = 1e-3;
    const int steps = 3000;
    for (int m = 0; m < 3; ++m) {
        const sp_component_t k = {inertia, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0};
        sp_plant_t p;
        CHECK(init(&p, coeff, &k, 1, 1, step, methods[m]) == SP_OK);
        CHECK(p.angles == 1);
        sp_real_t x[SP_STATE_LEN(1)], u[SP_NU(1)] = {(sp_real_t)tau, 0}, y[SP_NY(1)];
        sp_state_zero(&p, x);
        double worst = 0.0;
        double worst_y = 0.0;
        for (int s = 0; s <= steps; ++s) {
            sp_step(&p, x, u, y);
            /* y is the angle at the start of the step, x after it. */
            const double t0 = s * step;
            const double t1 = (s + 1) * step;
            const double y_want = tau * t0 * t0 / (2.0 * inertia);
            const double want = tau * t1 * t1 / (2.0 * inertia) / TWO_PI;
            const double got = turns_of(&p, x, 1);
            worst = fmax(worst, fabs(got - want) / (1.0 + fabs(want)));
            worst_y = fmax(worst_y, fabs((double)y[SP_Y_ANGLE(1, 1)] - y_want) /
                                        (1.0 + fabs(y_want)));
        }
        /* Float: the fraction's rounding (2^-24 turn) adds up over the steps, at most
         * half an ulp of 1 per step. */
        const double bound =
            SP_REAL_IS_FLOAT ? (steps + 1) * 0.5 * (double)FLT_EPSILON + 1e-6 : 1e-12;
        CHECK_CLOSE(worst, 0.0, bound);
        CHECK_CLOSE(worst_y, 0.0, bound * TWO_PI);
    }
    const double friction = 0.02;
    const sp_component_t k = {inertia, 0.0, 0.0, friction, 0.0, 0, 0.0, 0.0, 0.0};
    sp_plant_t p;
    CHECK(init(&p, coeff, &k, 1, 1, step, sp_method_zoh) == SP_OK);
    sp_real_t x[SP_STATE_LEN(1)], u[SP_NU(1)] = {(sp_real_t)tau, 0}, y[SP_NY(1)];
    sp_state_zero(&p, x);
    double worst = 0.0;
    for (int s = 1; s <= steps; ++s) {
        sp_step(&p, x, u, y);
        const double t = s * step;
        const double a = friction / inertia;
        const double want = tau / friction * (t + expm1(-a * t) / a) / TWO_PI;
        worst = fmax(worst, fabs(turns_of(&p, x, 1) - want) / (1.0 + fabs(want)));
    }
    CHECK_CLOSE(worst, 0.0, SP_REAL_IS_FLOAT ? steps * 0.5 * (double)FLT_EPSILON + 1e-6 : 1e-12);
}

/* The default two-mass plant and a three-mass chain on a grounded shaft, every method:
 * with angles the speeds, moments and twists are bit for bit those of the plant without,
 * and the coefficients without angles are a prefix of those with them. Without angles
 * the angle outputs and slots stay 0. */
static void test_angles_leave_dynamics_alone(void)
{
    const sp_component_t two[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_component_t three[3] = {
        {0.02, 300.0, 0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, {0.01, 0.0, 0.2, 0.01, 0.0, 0, 0.0, 0.0, 0.0}, {0.03, 500.0, 0.05, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_component_t *chains[2] = {two, three};
    const int sizes[2] = {2, 3};
    for (int c = 0; c < 2; ++c) {
        const int n = sizes[c];
        for (int m = 0; m < 3; ++m) {
            const double step = methods[m] == sp_method_component ? 1e-4 : 1e-3;
            sp_plant_t on, off;
            CHECK(init(&on, coeff, chains[c], n, 1, step, methods[m]) >= 0);
            CHECK(init(&off, coeff_off, chains[c], n, 0, step, methods[m]) >= 0);
            CHECK(off.angles == 0);
            const size_t used = sp_plant_coeff_used(&off);
            CHECK(sp_plant_coeff_used(&on) > used);
            CHECK(memcmp(coeff, coeff_off, used * sizeof coeff[0]) == 0);
            sp_real_t xa[SP_STATE_LEN(NMAX)], xb[SP_STATE_LEN(NMAX)];
            sp_real_t ya[SP_NY(NMAX)], yb[SP_NY(NMAX)], u[SP_NU(NMAX)];
            sp_state_zero(&on, xa);
            sp_state_zero(&off, xb);
            int same = 1;
            int off_zero = 1;
            unsigned seed = 12345u;
            for (int s = 0; s < 2000; ++s) {
                for (int j = 0; j <= n; ++j) {
                    seed = seed * 1103515245u + 12345u;
                    u[j] = (sp_real_t)((double)(seed >> 8) / 16777216.0 - 0.5);
                }
                sp_step(&on, xa, u, ya);
                sp_step(&off, xb, u, yb);
                same &= memcmp(ya, yb, (size_t)(3 * n) * sizeof ya[0]) == 0;
                same &= memcmp(xa, xb, (size_t)(2 * n + 1) * sizeof xa[0]) == 0;
                for (int i = 3 * n; i < SP_NY(n); ++i) {
                    off_zero &= is_zero((double)yb[i]);
                }
                for (int i = 2 * n + 1; i < SP_STATE_LEN(n); ++i) {
                    off_zero &= is_zero((double)xb[i]);
                }
            }
            CHECK(same);
            CHECK(off_zero);
            long turns = 0;
            double fraction = 0.0;
            CHECK(sp_plant_angle(&off, xb, 1, &turns, &fraction) == SP_ERR_ARGUMENT);
        }
    }
}

/* Resolution does not decay: the same run started at 10^6 (and -10^6) whole turns moves
 * the fraction bit for bit as the run started at 0, and the count by exactly as much;
 * sp_plant_angle and the outputs see the offset exactly. */
static void test_resolution_after_a_million_turns(void)
{
    const sp_component_t two[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    const double offsets[2] = {1e6, -1e6};
    for (int m = 0; m < 3; ++m) {
        const double step = methods[m] == sp_method_component ? 1e-4 : 1e-3;
        sp_plant_t p;
        CHECK(init(&p, coeff, two, 2, 1, step, methods[m]) >= 0);
        for (int o = 0; o < 2; ++o) {
            sp_real_t xa[SP_STATE_LEN(2)], xb[SP_STATE_LEN(2)];
            sp_real_t ya[SP_NY(2)], yb[SP_NY(2)];
            sp_state_zero(&p, xa);
            sp_state_zero(&p, xb);
            for (int i = 1; i <= 2; ++i) {
                xb[SP_X_TURNS(2, i)] = (sp_real_t)offsets[o];
            }
            /* A torque that spins the chain up over some turns, then reverses it through
             * zero speed, over 3 s. */
            const int steps = (int)(3.0 / step + 0.5);
            int same = 1;
            for (int s = 0; s < steps; ++s) {
                const sp_real_t tau = (sp_real_t)(s < steps / 2 ? 0.5 : -0.7);
                const sp_real_t u[SP_NU(2)] = {tau, (sp_real_t)(-0.1) * tau, 0};
                sp_step(&p, xa, u, ya);
                sp_step(&p, xb, u, yb);
                for (int i = 1; i <= 2; ++i) {
                    // Bit for bit is the claim: only the whole turns differ.
                    // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
                    same &= memcmp(&xa[SP_X_FRACTION(2, i)], &xb[SP_X_FRACTION(2, i)],
                                   sizeof xa[0]) == 0;
                    same &= (long)xb[SP_X_TURNS(2, i)] - (long)xa[SP_X_TURNS(2, i)] ==
                            (long)offsets[o];
                }
            }
            CHECK(same);
            for (int i = 1; i <= 2; ++i) {
                long ta = 0, tb = 0;
                double fa = 0.0, fb = 0.0;
                CHECK(sp_plant_angle(&p, xa, i, &ta, &fa) == SP_OK);
                CHECK(sp_plant_angle(&p, xb, i, &tb, &fb) == SP_OK);
                CHECK(tb - ta == (long)offsets[o]);
                // The same bits, as above.
                // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
                CHECK(memcmp(&fa, &fb, sizeof fa) == 0);
                CHECK(ta != 0);
            }
        }
    }
}

/* A free mass at constant speed run for more than 10^6 revolutions: each step still
 * adds the same increment to within the fraction's resolution (a plain float angle would
 * resolve only 0.5 rad there), and the total is the sum of the increments. */
static void test_long_constant_speed(void)
{
    const double step = 1e-3;
    const sp_component_t k = {0.01, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0};
    sp_plant_t p;
    CHECK(init(&p, coeff, &k, 1, 1, step, sp_method_zoh) == SP_OK);
    const double speeds[2] = {0.8712 * TWO_PI / step, -0.8712 * TWO_PI / step};
    const int steps = 1200000;
    for (int v = 0; v < 2; ++v) {
        sp_real_t x[SP_STATE_LEN(1)], y[SP_NY(1)];
        const sp_real_t u[SP_NU(1)] = {0, 0};
        sp_state_zero(&p, x);
        x[0] = (sp_real_t)speeds[v];
        sp_step(&p, x, u, y);
        /* The increment the kernel adds each step: the first one, from zero. */
        const double inc = turns_of(&p, x, 1);
        CHECK_CLOSE(inc, speeds[v] * step / TWO_PI, fabs(inc) * tol);
        /* Differences taken count and fraction apart: a double sum of them would itself
         * lose the resolution under test. */
        long turns_before = 0;
        double frac_before = 0.0;
        double worst_inc = 0.0;
        int bounded = 1;
        for (int s = 1; s < steps; ++s) {
            sp_step(&p, x, u, y);
            bounded &= fabs((double)x[SP_X_FRACTION(1, 1)]) < 1.0 ? 1 : 0;
            if (s >= steps - 1001) {
                long turns_now = 0;
                double frac_now = 0.0;
                CHECK(sp_plant_angle(&p, x, 1, &turns_now, &frac_now) == SP_OK);
                const double moved = (double)(turns_now - turns_before) + (frac_now - frac_before);
                if (s > steps - 1001) {
                    worst_inc = fmax(worst_inc, fabs(moved - inc));
                }
                turns_before = turns_now;
                frac_before = frac_now;
            }
        }
        CHECK(bounded);
        const double total = turns_of(&p, x, 1);
        CHECK(fabs(total) > 1e6);
        /* One rounding of fraction + increment per step: half an ulp of 1 (2^-24 in
         * float) at most, as at the start of the run. */
        CHECK_CLOSE(worst_inc, 0.0, SP_REAL_IS_FLOAT ? (double)FLT_EPSILON : 4.0 * DBL_EPSILON);
        const double err_bound = SP_REAL_IS_FLOAT ? steps * 0.5 * (double)FLT_EPSILON
                                                  : steps * 2.0 * DBL_EPSILON;
        CHECK_CLOSE(total, (double)steps * inc, err_bound);
        long turns = 0;
        double fraction = 0.0;
        CHECK(sp_plant_angle(&p, x, 1, &turns, &fraction) == SP_OK);
        CHECK(v == 0 ? turns > 1000000L : turns < -1000000L);
        /* The count moves only when the fraction reaches a whole turn: it has the sign
         * of the motion. */
        CHECK(v == 0 ? fraction >= 0.0 : fraction <= 0.0);
    }
}

/* A grounded, lightly damped oscillator swinging through several turns each way: the
 * count follows the angle in both directions with |fraction| < 1, and turns + fraction
 * equals a fine reference (the same exact plant at a tenth of the step, every tenth
 * sample), whatever the count did in between. */
static void test_turns_both_directions(void)
{
    const sp_component_t k = {0.01, 4.0, 0.0, 0.001, 0.0, 0, 0.0, 0.0, 0.0};
    sp_plant_t coarse, fine;
    static sp_real_t coeff_fine[SP_COEFF_LEN(NMAX)];
    CHECK(init(&coarse, coeff, &k, 1, 1, 1e-3, sp_method_zoh) == SP_OK);
    CHECK(init(&fine, coeff_fine, &k, 1, 1, 1e-4, sp_method_zoh) == SP_OK);
    sp_real_t xc[SP_STATE_LEN(1)], xf[SP_STATE_LEN(1)], y[SP_NY(1)];
    const sp_real_t u[SP_NU(1)] = {0, 0};
    sp_state_zero(&coarse, xc);
    sp_state_zero(&fine, xf);
    /* phi = -theta for a mass tied to the frame: start 3.4 turns out, at rest. */
    const double start = 3.4;
    xc[1] = xf[1] = (sp_real_t)(-start * TWO_PI);
    xc[SP_X_TURNS(1, 1)] = xf[SP_X_TURNS(1, 1)] = (sp_real_t)3;
    xc[SP_X_FRACTION(1, 1)] = xf[SP_X_FRACTION(1, 1)] = (sp_real_t)0.4;
    long lowest = 0, highest = 0;
    double worst = 0.0;
    double worst_phi = 0.0;
    for (int s = 0; s < 2000; ++s) {
        sp_step(&coarse, xc, u, y);
        for (int f = 0; f < 10; ++f) {
            sp_step(&fine, xf, u, y);
        }
        long turns = 0;
        double fraction = 0.0;
        CHECK(sp_plant_angle(&coarse, xc, 1, &turns, &fraction) == SP_OK);
        lowest = turns < lowest ? turns : lowest;
        highest = turns > highest ? turns : highest;
        const double got = (double)turns + fraction;
        worst = fmax(worst, fabs(got - turns_of(&fine, xf, 1)));
        /* The twist integrates -w too: theta = -phi, an independent check in the state. */
        worst_phi = fmax(worst_phi, fabs(got + (double)xc[1] / TWO_PI));
    }
    CHECK(lowest <= -3 && highest >= 3);
    const double bound = SP_REAL_IS_FLOAT ? 3e-4 : 1e-10;
    CHECK_CLOSE(worst, 0.0, bound);
    CHECK_CLOSE(worst_phi, 0.0, SP_REAL_IS_FLOAT ? 3e-4 : 1e-10);
}

static void test_arguments(void)
{
    const sp_component_t k[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_plant_t p;
    const sp_chain_t bad = {k, 2, 2};
    sp_diag_t d;
    CHECK(sp_chain_validate(&bad, &d) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_init(&p, &bad, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(NMAX), work,
                        SP_WORK_LEN(NMAX), &d) == SP_ERR_ARGUMENT);
    CHECK(init(&p, coeff, k, 2, 1, 1e-3, sp_method_zoh) == SP_OK);
    sp_real_t x[SP_STATE_LEN(2)];
    sp_state_zero(&p, x);
    long turns = 0;
    double fraction = 0.0;
    CHECK(sp_plant_angle(&p, x, 1, &turns, &fraction) == SP_OK);
    CHECK(turns == 0 && is_zero(fraction));
    CHECK(sp_plant_angle(NULL, x, 1, &turns, &fraction) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_angle(&p, NULL, 1, &turns, &fraction) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_angle(&p, x, 0, &turns, &fraction) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_angle(&p, x, 3, &turns, &fraction) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_angle(&p, x, 1, NULL, &fraction) == SP_ERR_ARGUMENT);
    CHECK(sp_plant_angle(&p, x, 1, &turns, NULL) == SP_ERR_ARGUMENT);
    x[SP_X_FRACTION(2, 2)] = (sp_real_t)NAN;
    CHECK(sp_plant_angle(&p, x, 2, &turns, &fraction) == SP_ERR_NUMERIC);
    x[SP_X_FRACTION(2, 2)] = 0;
    x[SP_X_TURNS(2, 2)] = (sp_real_t)INFINITY;
    CHECK(sp_plant_angle(&p, x, 2, &turns, &fraction) == SP_ERR_NUMERIC);
    /* A diverged state keeps the kernel's conversion defined (the sanitizer build would
     * say otherwise), and sp_plant_angle reports the angle as unusable. */
    sp_real_t y[SP_NY(2)];
    const sp_real_t u[SP_NU(2)] = {0, 0, 0};
    sp_state_zero(&p, x);
    x[0] = (sp_real_t)NAN;
    sp_step(&p, x, u, y);
    CHECK(sp_plant_angle(&p, x, 1, &turns, &fraction) == SP_ERR_NUMERIC);
    sp_state_zero(&p, x);
    x[0] = (sp_real_t)1e30;
    sp_step(&p, x, u, y);
    CHECK(sp_plant_angle(&p, x, 1, &turns, &fraction) == SP_ERR_NUMERIC);
}

int main(void)
{
    test_rigid_mass_closed_form();
    test_angles_leave_dynamics_alone();
    test_resolution_after_a_million_turns();
    test_long_constant_speed();
    test_turns_both_directions();
    test_arguments();
    return check_report(SP_REAL_IS_FLOAT ? "test_angles (float)" : "test_angles (double)");
}
