/* The pole check catching a plant that rounding to float makes unstable, and the growth
 * it predicts really appearing when the plant is stepped.
 *
 * A clamped mass on an extremely lightly damped shaft (damping ratio 4e-9) at w T = 2.5
 * (a stiff shaft in a 1 kHz loop): the exact plant's poles sit at |lambda| - 1 =
 * -zeta w T = -1e-8. Rounding E = Ad - I to float moves them by up to about
 * u (w T)^2 = 4e-7 (u = 2^-24) either way, so among 64 stiffnesses some float plants have
 * a pole outside the unit circle. (At small w T the increment form keeps that shift,
 * u (w T)^2, too small to ever show.) For the flagged plant with the largest excess the
 * test requires: sp_plant_init in float returns
 * SP_WARN_POLES while the double plant passes the check; stepped in float its energy
 * grows as exp(2 k excess) over k steps (within 10% of the exponent); stepped in double
 * it decays as the double excess says. */
#include <math.h>
#include <stdio.h>

#include "precision.h"

#define PL_CANDIDATES 64
#define PL_BLOCKS 4

static int matches(double ratio, double excess, long steps)
{
    const double predicted = 2.0 * (double)steps * excess;
    return fabs(log(ratio) - predicted) <= 0.1 * fabs(predicted);
}

int main(void)
{
    static pk_trace_t f;
    static pk_trace_t d;
    const double step_s = 1e-3;
    const double inertia = 0.01;
    const double theta = 2.5;
    const double zeta = 4e-9;
    const double c0 = inertia * (theta / step_s) * (theta / step_s);
    const double w0[1] = {0.0};
    const double phi0[1] = {1e-3};
    /* The flagged candidate with the largest float excess shows its growth soonest. */
    int best = -1;
    double best_excess = 0.0;
    for (int k = 0; k < PL_CANDIDATES; ++k) {
        const double c = c0 * (1.0 + (double)k / 97.0);
        const sp_component_t mass = {inertia, c, 2.0 * zeta * sqrt(c * inertia), 0.0, 0.0, 0, 0.0, 0.0, 0.0};
        const sp_chain_t chain = {&mass, 1, 0};
        if (pk_float(&chain, step_s, w0, phi0, PL_BLOCKS, PL_BLOCKS, &f) != 0 ||
            pk_double(&chain, step_s, w0, phi0, PL_BLOCKS, PL_BLOCKS, &d) != 0) {
            printf("FAIL: candidate %d (c = %g N m/rad) not built\n", k, c);
            return 1;
        }
        if (d.pole_status != SP_OK || !(d.excess < 0.0)) {
            printf("FAIL: candidate %d (c = %g N m/rad): the double plant fails the pole check "
                   "(excess %.3e, status %d) though it is damped\n",
                   k, c, d.excess, d.pole_status);
            return 1;
        }
        if ((f.init_status == SP_WARN_POLES) != (f.pole_status == SP_WARN_POLES)) {
            printf("FAIL: candidate %d: sp_plant_init said %d, sp_plant_check_poles %d\n", k,
                   f.init_status, f.pole_status);
            return 1;
        }
        if (f.init_status == SP_WARN_POLES && f.excess > best_excess) {
            best = k;
            best_excess = f.excess;
        }
    }
    if (best < 0) {
        printf("FAIL: none of %d candidates was flagged by the float pole check\n",
               PL_CANDIDATES);
        return 1;
    }
    const double c = c0 * (1.0 + (double)best / 97.0);
    const sp_component_t mass = {inertia, c, 2.0 * zeta * sqrt(c * inertia), 0.0, 0.0, 0, 0.0, 0.0, 0.0};
    const sp_chain_t chain = {&mass, 1, 0};
    /* Steps for the float energy to double, and a sixteenth of that in double. */
    const long nf = PL_BLOCKS * (long)ceil(log(2.0) / (2.0 * best_excess) / PL_BLOCKS);
    const long nd = nf / 16;
    if (pk_float(&chain, step_s, w0, phi0, nf, PL_BLOCKS, &f) != 0 ||
        pk_double(&chain, step_s, w0, phi0, nd, PL_BLOCKS, &d) != 0) {
        printf("FAIL: candidate %d not built for stepping\n", best);
        return 1;
    }
    const double gf = f.energy[PL_BLOCKS] / f.energy[0];
    const double gd = d.energy[PL_BLOCKS] / d.energy[0];
    const int ok = gf > 1.0 && matches(gf, f.excess, nf) && gd < 1.0 &&
                   matches(gd, d.excess, nd);
    printf("%s candidate %d (c = %.6g N m/rad, w T = %.4f): float excess %.3e flagged "
           "(SP_WARN_POLES), energy x%.4f over %ld steps (predicted x%.4f); double excess "
           "%.3e passes, energy x%.6f over %ld steps (predicted x%.6f)\n",
           ok ? "ok" : "FAIL", best, c, sqrt(c / inertia) * step_s, f.excess, gf, nf,
           exp(2.0 * (double)nf * f.excess), d.excess, gd, nd,
           exp(2.0 * (double)nd * d.excess));
    return ok ? 0 : 1;
}
