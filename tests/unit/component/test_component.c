/* The six-pole component against an independent reference (reference.h): the matrix
 * exponential of its physical state-space realisation, in double-double precision.
 * Every regime, the boundaries between them, c = 0, extreme scales, the limits at
 * t = 0 and t -> infinity, d/dt h = g, W(s) against eq. (19), and validation.
 *
 * Built once per real-number variant; the analysis functions are double in both. */

#include "reference.h"
#include "sixpole/sixpole.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* I of <complex.h> is float complex; the strict flags want double throughout. */
#define J ((double complex)I)
/* Samples per horizon. The cross build runs the suite on an emulated Cortex-M4, where
 * doubles are software, with a coarser grid given on the command line. */
#define GRID_MAX 61
static int grid = GRID_MAX;

static int failures;
/* Largest error over scale seen against the reference, reported at the end. */
static double worst_seen;
static int checks;

static void check(int ok, const char *what, const char *label, double got, double want)
{
    ++checks;
    if (!ok) {
        ++failures;
        printf("FAIL %s [%s]: got %.17g want %.17g\n", what, label, got, want);
    }
}

static sp_component_t make(double inertia, double stiffness, double damping,
                           double friction)
{
    sp_component_t c = {0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0};
    c.inertia_kg_m2 = inertia;
    c.stiffness_nm_rad = stiffness;
    c.damping_nms_rad = damping;
    c.friction_nms_rad = friction;
    return c;
}

/* ---- time scales ------------------------------------------------------------------ */

/* The fastest rate of the component, 1/s (0 for a pure inertia). */
static double fast_rate(const sp_component_t *c)
{
    double sigma = (c->damping_nms_rad + c->friction_nms_rad) / (2.0 * c->inertia_kg_m2);
    double w0sq = c->stiffness_nm_rad / c->inertia_kg_m2;
    return sigma + sqrt(fabs(w0sq - sigma * sigma));
}

/* A horizon long enough to show the slow part of every response (long = 1), or the same
 * bounded to a few thousand of the fastest time constants so a grid still resolves the
 * fast part (long = 0). */
static double horizon(const sp_component_t *c, int whole)
{
    double sigma = (c->damping_nms_rad + c->friction_nms_rad) / (2.0 * c->inertia_kg_m2);
    double w0sq = c->stiffness_nm_rad / c->inertia_kg_m2;
    double fast = fast_rate(c);
    double slow;
    double end;
    if (!(fast > 0.0)) {
        return 10.0;
    }
    if (w0sq > sigma * sigma) {
        slow = sigma;
    } else if (w0sq > 0.0) {
        slow = w0sq / fast;
    } else {
        slow = 2.0 * sigma;
    }
    end = slow > 0.0 ? 8.0 / slow : 40.0 / fast;
    return (whole || end < 3000.0 / fast) ? end : 3000.0 / fast;
}

/* ---- closed forms against the reference -------------------------------------------- */

typedef struct {
    const char *label;
    sp_component_t c;
} case_t;

static double grid_time(double end, int k)
{
    /* Irregular spacing, so no sample sits on a symmetric point of an oscillation. */
    double u = (double)k / (double)(grid - 1);
    return end * u * (1.0 + 0.1 * sin(7.0 * u) * (1.0 - u));
}

static void compare_case(const case_t *tc, double tol)
{
    int pass;
    for (pass = 0; pass < 4; ++pass) {
        int kind = pass % 2;
        double got[GRID_MAX][9];
        double want[GRID_MAX][9];
        double end = horizon(&tc->c, pass / 2);
        int k;
        int i;
        for (k = 0; k < grid; ++k) {
            double t = grid_time(end, k);
            int st = sp_component_transient(&tc->c, kind == 0 ? sp_transient_step
                                                              : sp_transient_impulse,
                                            t, got[k]);
            check(st == SP_OK, "transient returns SP_OK", tc->label, st, SP_OK);
            reference_transient(&tc->c, kind, t, want[k]);
        }
        for (i = 0; i < 9; ++i) {
            double scale = 0.0;
            double worst = 0.0;
            int at = 0;
            char what[96];
            for (k = 0; k < grid; ++k) {
                scale = fabs(want[k][i]) > scale ? fabs(want[k][i]) : scale;
            }
            for (k = 0; k < grid; ++k) {
                double err = fabs(got[k][i] - want[k][i]);
                if (!(err <= worst)) {
                    worst = err;
                    at = k;
                }
            }
            if (!(scale > 0.0)) {
                scale = 1.0;
            }
            worst_seen = worst / scale > worst_seen ? worst / scale : worst_seen;
            snprintf(what, sizeof what, "%s f_%d%d vs expm up to t = %g (error/scale %.2g)",
                     kind == 0 ? "step" : "impulse", i / 3 + 1, i % 3 + 1, end,
                     worst / scale);
            check(worst <= tol * scale, what, tc->label, got[at][i], want[at][i]);
        }
    }
}

/* Values at t = 0 and t -> infinity against the realisation and W(0). */
static void check_limits(const case_t *tc)
{
    const sp_component_t *c = &tc->c;
    double inertia = c->inertia_kg_m2;
    double stiff = c->stiffness_nm_rad;
    double damp = c->damping_nms_rad;
    double fric = c->friction_nms_rad;
    double rate = damp + fric;
    double h[9];
    double g[9];
    double direct[9];
    /* g(0+) = C B of the realisation: row w gives B's w row, the moment rows -b times it. */
    double g0[9];
    int i;

    sp_component_transient(c, sp_transient_step, 0.0, h);
    sp_component_transient(c, sp_transient_impulse, 0.0, g);
    sp_component_direct(c, direct);
    g0[0] = damp / inertia;
    g0[1] = -1.0 / inertia;
    g0[2] = -1.0 / inertia;
    g0[3] = -damp * damp / inertia + stiff;
    g0[4] = damp / inertia;
    g0[5] = damp / inertia;
    g0[6] = stiff;
    g0[7] = 0.0;
    g0[8] = 0.0;
    for (i = 0; i < 9; ++i) {
        double want_d = i == 3 ? damp : 0.0;
        check(fabs(direct[i] - want_d) <= 0.0, "direct term", tc->label, direct[i], want_d);
        check(fabs(h[i] - want_d) <= 1e-15 * (1.0 + fabs(want_d)), "h(0) = direct term",
              tc->label, h[i], want_d);
        check(fabs(g[i] - g0[i]) <= 1e-13 * (fabs(g0[i]) + 1.0 / inertia + stiff + damp),
              "g(0+) = C B", tc->label, g[i], g0[i]);
    }

    if (rate > 0.0) {
        /* Stable: h(t) -> W(0), g(t) -> 0. With c = 0 the pole at s = 0 cancels. */
        double dc[9];
        double tail = 10.0 * horizon(c, 1);
        sp_complex_t w[9];
        sp_complex_t zero;
        zero.re = 0.0;
        zero.im = 0.0;
        if (stiff > 0.0) {
            double v[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0};
            v[3] = fric;
            v[6] = fric;
            memcpy(dc, v, sizeof v);
        } else {
            double v[9] = {0};
            v[0] = damp / rate;
            v[1] = -1.0 / rate;
            v[2] = -1.0 / rate;
            v[3] = damp * fric / rate;
            v[4] = damp / rate;
            v[5] = damp / rate;
            memcpy(dc, v, sizeof v);
        }
        sp_component_tf(c, zero, w);
        sp_component_transient(c, sp_transient_step, tail, h);
        sp_component_transient(c, sp_transient_impulse, tail, g);
        for (i = 0; i < 9; ++i) {
            double sc = 1.0 + fabs(dc[i]);
            check(fabs(w[i].re - dc[i]) <= 1e-14 * sc && fabs(w[i].im) <= 1e-14 * sc,
                  "W(0) = DC gain", tc->label, w[i].re, dc[i]);
            check(fabs(h[i] - dc[i]) <= 1e-12 * sc, "h(inf) = W(0)", tc->label, h[i],
                  dc[i]);
            check(isfinite(g[i]) && fabs(g[i]) <= 1e-12 * (fabs(g0[i]) + 1.0), "g(inf) = 0",
                  tc->label, g[i], 0.0);
        }
    }
}

/* d/dt h = g, by a central difference on the closed form itself. */
static void check_derivative(const case_t *tc)
{
    double end = horizon(&tc->c, 0);
    double fast = fast_rate(&tc->c);
    double delta = fast > 0.0 ? 1e-5 / fast : 1e-5 * end;
    double gscale[9] = {0};
    double hscale[9] = {0};
    double worst[9] = {0};
    int k;
    int i;
    for (k = 2; k < 40; ++k) {
        double t = end * (double)k / 40.0;
        double hp[9];
        double hm[9];
        double g[9];
        sp_component_transient(&tc->c, sp_transient_step, t + delta, hp);
        sp_component_transient(&tc->c, sp_transient_step, t - delta, hm);
        sp_component_transient(&tc->c, sp_transient_impulse, t, g);
        for (i = 0; i < 9; ++i) {
            double err = fabs((hp[i] - hm[i]) / (2.0 * delta) - g[i]);
            worst[i] = err > worst[i] ? err : worst[i];
            gscale[i] = fabs(g[i]) > gscale[i] ? fabs(g[i]) : gscale[i];
            hscale[i] = fabs(hp[i]) > hscale[i] ? fabs(hp[i]) : hscale[i];
        }
    }
    for (i = 0; i < 9; ++i) {
        /* The difference quotient carries a truncation error of (delta fast)^2 / 6 of g
         * and a rounding error of eps / (delta fast) of h fast. */
        double sc = gscale[i] + hscale[i] * (fast > 0.0 ? fast : 1.0 / end);
        check(worst[i] <= 1e-8 * (sc > 0.0 ? sc : 1.0), "d/dt h = g", tc->label, worst[i],
              0.0);
    }
}

/* sp_component_tf against eq. (19) evaluated with C99 complex arithmetic. */
static void check_tf(const case_t *tc)
{
    const sp_component_t *c = &tc->c;
    double inertia = c->inertia_kg_m2;
    double stiff = c->stiffness_nm_rad;
    double damp = c->damping_nms_rad;
    double fric = c->friction_nms_rad;
    double w0 = sqrt(stiff / inertia) + (damp + fric) / inertia;
    double scale = w0 > 0.0 ? w0 : 1.0;
    const double pts[6][2] = {{0.3, 1.1}, {-0.2, 0.7}, {0.0, 2.9}, {1.5, -0.4},
                              {-3.0, 0.01}, {0.05, 40.0}};
    int p;
    int i;
    for (p = 0; p < 6; ++p) {
        double complex s = scale * (pts[p][0] + pts[p][1] * J);
        double complex bs = inertia * s * s + (damp + fric) * s + stiff;
        double complex shaft = damp * s + stiff;
        double complex mass = inertia * s + fric;
        double complex want[9];
        sp_complex_t z;
        sp_complex_t w[9];
        want[0] = shaft / bs;
        want[1] = -s / bs;
        want[2] = -s / bs;
        want[3] = shaft * mass / bs;
        want[4] = shaft / bs;
        want[5] = shaft / bs;
        want[6] = stiff * mass / bs;
        want[7] = stiff / bs;
        want[8] = stiff / bs;
        z.re = creal(s);
        z.im = cimag(s);
        sp_component_tf(c, z, w);
        for (i = 0; i < 9; ++i) {
            double complex got = w[i].re + w[i].im * J;
            double err = cabs(got - want[i]);
            check(err <= 1e-13 * (cabs(want[i]) + 1e-300), "W(s) vs eq. (19)", tc->label,
                  creal(got), creal(want[i]));
        }
    }
    /* W(j w) -> W(0) as w -> 0, linearly in w: at a millionth of the slowest pole the
     * distance is a millionth of the element's size near that pole. */
    if (damp + fric > 0.0) {
        double sigma = (damp + fric) / (2.0 * inertia);
        double w0sq = stiff / inertia;
        double slow;
        sp_complex_t zero;
        sp_complex_t near;
        sp_complex_t pole;
        sp_complex_t w0v[9];
        sp_complex_t wn[9];
        sp_complex_t wp[9];
        if (!(stiff > 0.0)) {
            slow = 2.0 * sigma;
        } else if (w0sq > sigma * sigma) {
            slow = sqrt(w0sq);
        } else {
            slow = w0sq / (sigma + sqrt(sigma * sigma - w0sq));
        }
        zero.re = 0.0;
        zero.im = 0.0;
        near.re = 0.0;
        near.im = 1e-6 * slow;
        pole.re = 0.0;
        pole.im = slow;
        sp_component_tf(c, zero, w0v);
        sp_component_tf(c, near, wn);
        sp_component_tf(c, pole, wp);
        for (i = 0; i < 9; ++i) {
            double d = hypot(wn[i].re - w0v[i].re, wn[i].im - w0v[i].im);
            double sc = hypot(w0v[i].re, w0v[i].im) + hypot(wp[i].re, wp[i].im);
            check(d <= 1e-5 * sc, "W(j w) -> W(0)", tc->label, d, sc);
        }
    }
}

/* Relative accuracy at small t, where the responses are small and a closed form such as
 * 1 - cos(w t) would keep only the digits that survive the subtraction. */
static void check_small_t(const case_t *tc)
{
    const double fractions[3] = {1e-7, 1e-4, 0.2};
    double fast = fast_rate(&tc->c);
    int k;
    int kind;
    int i;
    for (k = 0; k < 3; ++k) {
        double t = fractions[k] / (fast > 0.0 ? fast : 1.0);
        for (kind = 0; kind < 2; ++kind) {
            double f[9];
            double want[9];
            sp_component_transient(&tc->c, kind == 0 ? sp_transient_step
                                                     : sp_transient_impulse, t, f);
            reference_transient(&tc->c, kind, t, want);
            for (i = 0; i < 9; ++i) {
                check(fabs(f[i] - want[i]) <= 1e-13 * fabs(want[i]) + 1e-300,
                      "relative accuracy at small t", tc->label, f[i], want[i]);
            }
        }
    }
}

/* The functions must not jump where the regime changes: on either side of a critical
 * point the change must match what the reference says it is. */
static void check_boundary(double inertia, double stiff, double damp, double fric)
{
    const double rel[3] = {1e-12, 1e-8, 1e-4};
    int r;
    for (r = 0; r < 3; ++r) {
        sp_component_t lo = make(inertia, stiff * (1.0 - rel[r]), damp, fric);
        sp_component_t hi = make(inertia, stiff * (1.0 + rel[r]), damp, fric);
        sp_component_t mid = make(inertia, stiff, damp, fric);
        double end = horizon(&mid, 0);
        int kind;
        for (kind = 0; kind < 2; ++kind) {
            sp_transient_kind_t kk = kind == 0 ? sp_transient_step : sp_transient_impulse;
            double scale[9] = {0};
            double worst[9] = {0};
            int k;
            int i;
            for (k = 0; k < grid; ++k) {
                double t = grid_time(end, k);
                double fl[9];
                double fh[9];
                double rl[9];
                double rh[9];
                sp_component_transient(&lo, kk, t, fl);
                sp_component_transient(&hi, kk, t, fh);
                reference_transient(&lo, kind, t, rl);
                reference_transient(&hi, kind, t, rh);
                for (i = 0; i < 9; ++i) {
                    double err = fabs((fh[i] - fl[i]) - (rh[i] - rl[i]));
                    worst[i] = err > worst[i] ? err : worst[i];
                    scale[i] = fabs(rl[i]) > scale[i] ? fabs(rl[i]) : scale[i];
                }
            }
            for (i = 0; i < 9; ++i) {
                char label[64];
                double sc = scale[i] > 0.0 ? scale[i] : 1.0;
                snprintf(label, sizeof label, "critical +-%g %s f_%d%d", rel[r],
                         kind == 0 ? "step" : "impulse", i / 3 + 1, i % 3 + 1);
                check(worst[i] <= 1e-11 * sc, "jump across the boundary", label, worst[i],
                      0.0);
            }
        }
    }
}

static void check_validation(void)
{
    const double nan_v = nan("");
    const double inf_v = HUGE_VAL;
    const double bad_inertia[5] = {0.0, -1.0, -0.0, 0.0, 0.0};
    sp_component_t ok = make(0.03, 850.0, 0.35, 0.01);
    sp_diag_t diag;
    double f[9];
    int i;
    int p;

    diag.mass = 7;
    diag.param = sp_param_step;
    check(sp_component_validate(&ok, &diag) == SP_OK, "valid component", "ok", 0, 0);
    check(diag.mass == 7, "validate leaves diag.mass", "ok", diag.mass, 7);
    ok = make(1.0, 0.0, 0.0, 0.0);
    check(sp_component_validate(&ok, NULL) == SP_OK, "zero c, b, d are valid", "inertia",
          0, 0);
    check(sp_component_validate(NULL, &diag) == SP_ERR_ARGUMENT, "null component", "null",
          0, 0);

    for (i = 0; i < 5; ++i) {
        double v = i < 3 ? bad_inertia[i] : (i == 3 ? nan_v : inf_v);
        sp_component_t c = make(v, 1.0, 1.0, 1.0);
        int st;
        diag.param = sp_param_none;
        st = sp_component_validate(&c, &diag);
        check(st == SP_ERR_PARAMETER && diag.param == sp_param_inertia, "bad inertia",
              "inertia", v, 0);
        check(sp_component_transient(&c, sp_transient_step, 1.0, f) == SP_ERR_PARAMETER,
              "transient refuses an invalid component", "inertia", v, 0);
    }
    for (p = 0; p < 3; ++p) {
        const sp_param_t which[3] = {sp_param_stiffness, sp_param_damping,
                                     sp_param_friction};
        const double values[5] = {-1e-300, -1.0, nan_v, inf_v, -inf_v};
        for (i = 0; i < 5; ++i) {
            sp_component_t c = make(1.0, 1.0, 1.0, 1.0);
            int st;
            if (p == 0) {
                c.stiffness_nm_rad = values[i];
            } else if (p == 1) {
                c.damping_nms_rad = values[i];
            } else {
                c.friction_nms_rad = values[i];
            }
            diag.param = sp_param_none;
            st = sp_component_validate(&c, &diag);
            check(st == SP_ERR_PARAMETER && diag.param == which[p], "bad parameter",
                  sp_param_name(which[p]), values[i], 0);
        }
    }
    ok = make(0.03, 850.0, 0.35, 0.01);
    check(sp_component_transient(&ok, sp_transient_step, -1e-9, f) == SP_ERR_ARGUMENT,
          "negative t", "t", -1e-9, 0);
    check(sp_component_transient(&ok, sp_transient_step, nan_v, f) == SP_ERR_ARGUMENT,
          "NaN t", "t", nan_v, 0);
    check(sp_component_transient(&ok, sp_transient_impulse, inf_v, f) == SP_ERR_ARGUMENT,
          "infinite t", "t", inf_v, 0);
    check(sp_component_transient(&ok, (sp_transient_kind_t)2, 1.0, f) == SP_ERR_ARGUMENT,
          "unknown kind", "kind", 2, 0);
    check(sp_component_transient(&ok, sp_transient_step, 1.0, NULL) == SP_ERR_ARGUMENT,
          "null output", "f", 0, 0);
}

/* Strongly overdamped over a long horizon: a naive e^(-sigma t) sinh(kappa t) overflows. */
static void check_no_overflow(void)
{
    sp_component_t c = make(1e-3, 1.0, 600.0, 400.0);   /* sigma = 5e5, slow root -1e-3 */
    double f[9];
    double want[9];
    const double times[3] = {1.0, 2000.0, 5000.0};
    int k;
    int i;
    for (k = 0; k < 3; ++k) {
        sp_component_transient(&c, sp_transient_step, times[k], f);
        reference_transient(&c, 0, times[k], want);
        for (i = 0; i < 9; ++i) {
            check(isfinite(f[i]) && fabs(f[i] - want[i]) <= 1e-10 * (1.0 + fabs(want[i])),
                  "strongly overdamped, long t", "overflow", f[i], want[i]);
        }
    }
}

/* A gear of ratio r: the first column of W(s), of the transient functions and of the
 * direct terms is the ungeared one divided by r (the shaft's driving end turns at w_{i-1}
 * / r), the other columns are unchanged; a non-finite ratio is refused. */
static void check_gear(const case_t *tc)
{
    const double ratios[] = {4.0, -2.5, 0.3};
    for (size_t r = 0; r < sizeof ratios / sizeof ratios[0]; ++r) {
        sp_component_t g = tc->c;
        g.gear_ratio = ratios[r];
        const double f = 1.0 / ratios[r];
        double d0[9];
        double d1[9];
        sp_component_direct(&tc->c, d0);
        sp_component_direct(&g, d1);
        for (int kind = 0; kind < 2; ++kind) {
            const sp_transient_kind_t kk = kind == 0 ? sp_transient_step : sp_transient_impulse;
            const double t = 0.37 * horizon(&tc->c, 0);
            double h0[9];
            double h1[9];
            sp_component_transient(&tc->c, kk, t, h0);
            sp_component_transient(&g, kk, t, h1);
            /* An element is a sum of terms that may cancel: judged against the largest. */
            double top = 1e-300;
            for (int j = 0; j < 9; ++j) {
                top = fmax(top, fabs(h0[j]) * fmax(1.0, fabs(f)));
            }
            for (int j = 0; j < 9; ++j) {
                const double want = j % 3 == 0 ? h0[j] * f : h0[j];
                const double scale = top;
                check(fabs(h1[j] - want) <= 1e-14 * scale, "gear transient", tc->label, h1[j],
                      want);
            }
        }
        const sp_complex_t s = {0.3, 1.0 + fast_rate(&tc->c)};
        sp_complex_t w0[9];
        sp_complex_t w1[9];
        sp_component_tf(&tc->c, s, w0);
        sp_component_tf(&g, s, w1);
        for (int j = 0; j < 9; ++j) {
            const double want_re = j % 3 == 0 ? w0[j].re * f : w0[j].re;
            const double want_im = j % 3 == 0 ? w0[j].im * f : w0[j].im;
            const double scale = hypot(want_re, want_im) + 1e-300;
            check(hypot(w1[j].re - want_re, w1[j].im - want_im) <= 1e-14 * scale, "gear tf",
                  tc->label, w1[j].re, want_re);
            check(fabs(d1[j] - (j == 3 ? d0[j] * f : d0[j])) <= 1e-15 * fabs(d0[j]),
                  "gear direct term", tc->label, d1[j], d0[j]);
        }
    }
    sp_component_t bad = tc->c;
    sp_diag_t diag = {1, sp_param_none};
    bad.gear_ratio = (double)NAN;
    check(sp_component_validate(&bad, &diag) == SP_ERR_PARAMETER && diag.param == sp_param_gear,
          "NaN gear refused", tc->label, 0.0, 0.0);
}

int main(int argc, char **argv)
{
    /* (I, c, b, d): every regime, its boundaries, c = 0, and extreme scales. */
    const case_t cases[] = {
        {"default load", {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}},
        {"default motor (c = b = 0)", {0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}},
        {"light damping", {1.0, 100.0, 0.2, 0.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"moderate damping", {2.0, 50.0, 3.0, 1.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical exactly", {1.0, 1.0, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical - 1e-12", {1.0, 1.0 - 1e-12, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical + 1e-12", {1.0, 1.0 + 1e-12, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical - 1e-8", {1.0, 1.0 - 1e-8, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical + 1e-8", {1.0, 1.0 + 1e-8, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical - 1e-4", {1.0, 1.0 - 1e-4, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"critical + 1e-4", {1.0, 1.0 + 1e-4, 1.5, 0.5, 0.0, 0, 0.0, 0.0, 0.0}},
        {"overdamped", {0.5, 2.0, 4.0, 1.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"strongly overdamped", {0.01, 1e-3, 20.0, 5.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"c = 0", {0.2, 0.0, 0.7, 0.1, 0.0, 0, 0.0, 0.0, 0.0}},
        {"c = 0, d = 0", {0.2, 0.0, 0.7, 0.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"c tiny", {0.2, 1e-14, 0.7, 0.1, 0.0, 0, 0.0, 0.0, 0.0}},
        {"undamped", {0.05, 2000.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"friction only", {0.05, 2000.0, 0.0, 0.3, 0.0, 0, 0.0, 0.0, 0.0}},
        {"pure inertia", {0.7, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"small and stiff", {1e-6, 1e6, 1e-3, 0.0, 0.0, 0, 0.0, 0.0, 0.0}},
        {"large and soft", {1e3, 1e-3, 1e-2, 1e-1, 0.0, 0, 0.0, 0.0, 0.0}},
        {"large damping", {1e-4, 1e4, 1e3, 1e2, 0.0, 0, 0.0, 0.0, 0.0}},
    };
    size_t n = sizeof cases / sizeof cases[0];
    size_t i;

    /* A grid that is not understood is an error rather than the full grid: on the M4 a
     * silently ignored argument would cost three times the run time and hide the fact. */
    if (argc > 1) {
        char *end = NULL;
        long asked = strtol(argv[1], &end, 10);
        if (end == argv[1] || *end != '\0' || asked < 3 || asked > GRID_MAX) {
            printf("usage: %s [SAMPLES]  (3 to %d samples per horizon, default %d)\n",
                   argv[0], GRID_MAX, GRID_MAX);
            return 2;
        }
        grid = (int)asked;
    }
    printf("variant: %s, %d samples per horizon\n", SP_REAL_IS_FLOAT ? "float" : "double",
           grid);
    /* 1e-10 of scale. The closed forms inherit the rounding of t: an error of eps in
     * w t, which reaches 1.6e4 on "small and stiff" (3.6e-12 of scale). Newlib's exp,
     * expm1, sin and cos (the M4) are, like glibc's, within an ulp or so, and the
     * reference uses only +, -, *, / and sqrt, so it is bit-identical on both. Measured
     * against mpmath at the long horizons (t up to 6.4e14): closed forms within 5e-16 of
     * scale on both platforms; largest error against the reference, printed below,
     * 1.6e-13 with 21 samples and 8.5e-14 with 61, the same on both. */
    for (i = 0; i < n; ++i) {
        compare_case(&cases[i], 1e-10);
        check_limits(&cases[i]);
        check_derivative(&cases[i]);
        check_tf(&cases[i]);
        check_small_t(&cases[i]);
        check_gear(&cases[i]);
    }
    /* Critical points at different scales: sigma^2 = w0^2. */
    check_boundary(1.0, 1.0, 1.5, 0.5);
    check_boundary(0.03, 850.0, 0.3, 2.0 * sqrt(0.03 * 850.0) - 0.3);
    check_boundary(1e-5, 1e5, 0.0, 2.0);
    check_validation();
    check_no_overflow();

    printf("largest error of the closed forms against the reference: %.2g of scale\n",
           worst_seen);
    printf("%d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
