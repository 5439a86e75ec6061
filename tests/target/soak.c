/* The soak run: the default plant (examples/two-mass.yaml, from its sixpole-gen headers)
 * stepped in float against double for many steps under a deterministic torque pattern.
 *
 *   test_m4_soak compare N         float and double side by side for N steps; prints, per
 *                                  signal, the double run's peak |value| and the float
 *                                  run's largest and final absolute error, and both
 *                                  relative to that peak
 *   test_m4_soak check N           the same, failing (status 1) when the error of the
 *                                  speeds or the elastic moment exceeds the bound below
 *   test_m4_soak trace REAL N K    one variant (float or double) only: every K-th step's
 *                                  outputs and the last one's, for comparing runs on two
 *                                  machines (the emulated M4 has no hardware double:
 *                                  scripts/soak steps the float plant there and the
 *                                  double one on the host)
 *
 * The bound, to first order. Each step rounds every state of the float run about
 * 2 n_states times (one multiply-add per stored coefficient), relative u = 2^-24 each:
 * an error of at most 2 n_states u |x|_E in the energy norm |x|_E = sqrt(sum I_i w_i^2 +
 * c_i phi_i^2). The plant is damped, so an error decays at the rate of its slowest pole,
 * |lambda| = 1 - margin (taking the step's growth in that norm to be its spectral
 * radius, as for a lightly damped chain), and the errors of all steps add up to at most
 * B = 2 n_states u peak|x|_E / margin; the rounded coefficients move the poles by far less
 * than the margin (the float header's pole check says by how much). In the outputs:
 * |error of w_i| <= B / sqrt(I_i), |error of Mc_i| = c_i |error of phi_i| <= B sqrt(c_i).
 * The shaft moment Mc + b (w_2 - w_1) is reported only. Relative errors below are
 * against each signal's own peak in the double run. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "soak.h"

#define N_STATES 3

typedef struct {
    const char *name;
    int index; /* into y */
    int bounded;
    double scale; /* error bound per unit of B (the energy-norm bound) */
    double peak;
    double max_abs;
    double final_abs;
} signal_t;

/* Motor torque 0.75 N m for 2500 steps and -0.5 for 1500, load torque -0.25 N m in 3000
 * of every 9973 steps: incommensurate periods, values exact in float, a mean drive that
 * keeps the chain turning. */
static void soak_input(unsigned long long k, double *u)
{
    u[0] = k % 4000u < 2500u ? 0.75 : -0.5;
    u[1] = k % 9973u < 3000u ? -0.25 : 0.0;
    u[2] = 0.0;
}

static int compare(unsigned long long steps, int check)
{
    signal_t sig[4] = {
        {"w_1", 0, 1, 0.0, 0.0, 0.0, 0.0},
        {"w_2", 1, 1, 0.0, 0.0, 0.0, 0.0},
        {"M_2", 3, 0, 0.0, 0.0, 0.0, 0.0},
        {"Mc_2", 5, 1, 0.0, 0.0, 0.0, 0.0},
    };
    double inertia[2];
    double stiffness[2];
    sk_double_chain(inertia, stiffness);
    if (stiffness[0] > 0.0 || !(stiffness[1] > 0.0)) {
        printf("FAIL: the soak expects a free motor and one elastic shaft\n");
        return 1;
    }
    sig[0].scale = 1.0 / sqrt(inertia[0]);
    sig[1].scale = 1.0 / sqrt(inertia[1]);
    sig[3].scale = sqrt(stiffness[1]);
    double peak_energy_norm = 0.0;
    const double margin = sk_double_reset();
    const double margin_f = sk_float_reset();
    if (margin <= 0.0 || margin_f <= 0.0) {
        printf("FAIL: the pole check of a stored plant failed (margins %g, %g)\n", margin,
               margin_f);
        return 1;
    }
    double u[SK_NU];
    double yd[SK_NY];
    double yf[SK_NY];
    for (unsigned long long k = 0; k < steps; ++k) {
        soak_input(k, u);
        sk_double_step(u, yd);
        sk_float_step(u, yf);
        const double norm = sqrt(inertia[0] * yd[0] * yd[0] + inertia[1] * yd[1] * yd[1] +
                                 yd[5] * yd[5] / stiffness[1]);
        peak_energy_norm = norm > peak_energy_norm ? norm : peak_energy_norm;
        for (int s = 0; s < 4; ++s) {
            const double ref = fabs(yd[sig[s].index]);
            const double err = fabs(yf[sig[s].index] - yd[sig[s].index]);
            sig[s].peak = ref > sig[s].peak ? ref : sig[s].peak;
            sig[s].max_abs = err > sig[s].max_abs ? err : sig[s].max_abs;
            sig[s].final_abs = err;
        }
    }
    const double u_f = (double)FLT_EPSILON / 2.0;
    const double bound = 2.0 * N_STATES * u_f * peak_energy_norm / margin;
    printf("soak: %llu steps, float against double; pole margin %.4e (float plant %.4e), "
           "peak energy norm %.4e, bound B %.3e\n",
           steps, margin, margin_f, peak_energy_norm, bound);
    int failed = 0;
    for (int s = 0; s < 4; ++s) {
        const signal_t *g = &sig[s];
        const double max_rel = g->peak > 0.0 ? g->max_abs / g->peak : 0.0;
        const double final_rel = g->peak > 0.0 ? g->final_abs / g->peak : 0.0;
        const int bad = check && g->bounded && !(g->max_abs <= bound * g->scale);
        failed |= bad;
        printf("%s signal %s peak %.6e max_abs %.4e max_rel %.4e final_abs %.4e final_rel "
               "%.4e bound_abs %.4e\n",
               bad ? "FAIL" : "ok", g->name, g->peak, g->max_abs, max_rel, g->final_abs,
               final_rel, g->bounded ? bound * g->scale : 0.0);
    }
    return failed;
}

static int trace(int is_float, unsigned long long steps, unsigned long long every)
{
    if (every == 0u) {
        printf("FAIL: trace needs a checkpoint interval of at least 1\n");
        return 2;
    }
    const double margin = is_float ? sk_float_reset() : sk_double_reset();
    if (margin <= 0.0) {
        printf("FAIL: the pole check of the stored plant failed\n");
        return 1;
    }
    double u[SK_NU];
    double y[SK_NY];
    for (unsigned long long k = 0; k < steps; ++k) {
        soak_input(k, u);
        if (is_float) {
            sk_float_step(u, y);
        } else {
            sk_double_step(u, y);
        }
        if ((k + 1u) % every == 0u || k + 1u == steps) {
            /* %.17g: a double, and so a float widened to one, reads back exactly. */
            printf("%llu %.17g %.17g %.17g %.17g %.17g %.17g\n", k + 1u, y[0], y[1], y[2],
                   y[3], y[4], y[5]);
        }
    }
    return 0;
}

static unsigned long long count(const char *text)
{
    char *end = NULL;
    const unsigned long long v = strtoull(text, &end, 10);
    return end != text && *end == '\0' ? v : 0u;
}

int main(int argc, char **argv)
{
    if (argc == 3 && (strcmp(argv[1], "compare") == 0 || strcmp(argv[1], "check") == 0) &&
        count(argv[2]) > 0u) {
        return compare(count(argv[2]), strcmp(argv[1], "check") == 0);
    }
    if (argc == 5 && strcmp(argv[1], "trace") == 0 &&
        (strcmp(argv[2], "float") == 0 || strcmp(argv[2], "double") == 0) &&
        count(argv[3]) > 0u && count(argv[4]) > 0u) {
        return trace(strcmp(argv[2], "float") == 0, count(argv[3]), count(argv[4]));
    }
    printf("usage: test_m4_soak compare|check N | trace float|double N K  (N, K > 0)\n");
    return 2;
}
