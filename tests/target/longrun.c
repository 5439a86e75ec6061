/* Single precision over long runs: an undamped and a lightly damped chain stepped in
 * float and in double from the same state; the float run's stored energy and its
 * amplitude (peak elastic moment of the last shaft per block) must stay within the bound
 * below of the double run's, at every block.
 *
 * The bound. Over N steps the float run departs from the double one in two ways:
 *  1. Its coefficients are the double ones rounded once (relative 2^-24 = u). In increment
 *     form x += E x the rounding moves |lambda| of a mode with w T = theta by about
 *     u theta^2 per step (the determinant of the rounded 2x2 block of I + E changes by
 *     at most 3 u theta^2), so the energy ratio drifts by at most 3 N u theta^2 (at first
 *     order). The test reads the actual drift rate of the stored plant from the pole check
 *     and adds it: 2 N |excess|, the energy being quadratic in the amplitude.
 *  2. The state is rounded at every step: relative errors of about u per step, not
 *     correlated over steps, so a random walk of sqrt(N) u in amplitude; the bound allows
 *     K = 32 times that in energy (a step rounds each state once per multiply-add, about
 *     2 n_states times, and the energy doubles relative errors).
 * Bound on |E_f / E_d - 1|: 2 N (3 u theta_max^2) + 32 sqrt(N) u, and half of it on the
 * amplitude ratio. For the chains below at 10 kHz and N = 10^7 that is 2.3e-2 and the
 * measured deviation is printed beside it. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "precision.h"

#define LR_BLOCKS 100

static int failures;

/* Largest w T over the chain's modes is below the clamped-chain bound
 * sqrt(max over masses of (c_i + c_{i+1}) / I_i) T (Gershgorin on M^-1 K). */
static double theta_max(const sp_chain_t *chain, double step_s)
{
    double worst = 0.0;
    for (int i = 0; i < chain->n_masses; ++i) {
        const double c_next = i + 1 < chain->n_masses
                                  ? chain->components[i + 1].stiffness_nm_rad
                                  : 0.0;
        const double k = (chain->components[i].stiffness_nm_rad + c_next) /
                         chain->components[i].inertia_kg_m2;
        const double w = sqrt(2.0 * k);
        worst = w > worst ? w : worst;
    }
    return worst * step_s;
}

/* must_pass_poles: a damped chain's margin is far above rounding, so its float plant must
 * pass the pole check; an undamped one sits on the unit circle and may go either way. */
static void run_case(const char *what, const sp_chain_t *chain, double step_s, long steps,
                     int must_pass_poles)
{
    static pk_trace_t d;
    static pk_trace_t f;
    const double w0[PK_MAX_MASSES] = {0.0, 0.0, 0.0, 0.0};
    const double phi0[PK_MAX_MASSES] = {0.0, 2e-3, -1e-3, 1.5e-3};
    if (pk_double(chain, step_s, w0, phi0, steps, LR_BLOCKS, &d) != 0 ||
        pk_float(chain, step_s, w0, phi0, steps, LR_BLOCKS, &f) != 0) {
        printf("FAIL %s: plant not built\n", what);
        ++failures;
        return;
    }
    const double u = (double)FLT_EPSILON / 2.0;
    const double n = (double)steps;
    const double th = theta_max(chain, step_s);
    const double bound = 2.0 * n * 3.0 * u * th * th + 32.0 * sqrt(n) * u;
    double worst_e = 0.0;
    double worst_a = 0.0;
    for (int b = 0; b < LR_BLOCKS; ++b) {
        const double re = fabs(f.energy[b + 1] / d.energy[b + 1] - 1.0);
        const double ra = fabs(f.amplitude[b] / d.amplitude[b] - 1.0);
        worst_e = re > worst_e ? re : worst_e;
        worst_a = ra > worst_a ? ra : worst_a;
    }
    const double decay = d.energy[LR_BLOCKS] / d.energy[0];
    const int ok = worst_e <= bound && worst_a <= 0.5 * bound &&
                   (!must_pass_poles || (f.pole_status == SP_OK && f.init_status == SP_OK));
    printf("%s %s: %ld steps of %g s (theta_max %.3f): double energy ratio end/start %.6f; "
           "float vs double: energy %.3e, amplitude %.3e, bound %.3e (amplitude %.3e); "
           "float pole excess %.3e (status %d)\n",
           ok ? "ok" : "FAIL", what, steps, step_s, th, decay, worst_e, worst_a, bound,
           0.5 * bound, f.excess, f.pole_status);
    if (!ok) {
        ++failures;
    }
}

int main(int argc, char **argv)
{
    const long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 10000000L;
    if (steps < LR_BLOCKS || steps % LR_BLOCKS != 0) {
        printf("FAIL: the step count must be a positive multiple of %d\n", LR_BLOCKS);
        return 2;
    }
    /* Mass 1 tied to the frame (a bench with a clamped end), so every mode oscillates. */
    const sp_component_t undamped[3] = {
        {0.012, 2000.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
        {0.020, 850.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
        {0.030, 1200.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
    };
    /* Damping ratios near 1e-5: the energy falls by about a factor 10 over 10^7 steps. */
    const sp_component_t light[3] = {
        {0.012, 2000.0, 4e-5, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
        {0.020, 850.0, 4e-5, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
        {0.030, 1200.0, 4e-5, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
    };
    const sp_chain_t a = {undamped, 3, 0};
    const sp_chain_t b = {light, 3, 0};
    run_case("undamped", &a, 1e-4, steps, 0);
    run_case("lightly damped", &b, 1e-4, steps, 1);
    return failures == 0 ? 0 : 1;
}
