/* One six-pole component: validation, the transfer matrix of eq. (19) and its transient
 * functions in closed form.
 *
 * Every strictly proper element of W(s) has the form (p1 s + p0) / B(s) with
 * B(s) = I (s^2 + 2 sigma s + w0^2), sigma = (d + b) / (2 I), w0^2 = c / I. Writing
 * P(s) = s^2 + 2 sigma s + w0^2, all nine transient functions are combinations of three
 * basis functions of t:
 *   phi0 = L^-1[1 / P],  phi1 = L^-1[s / P] = phi0',  psi = L^-1[1 / (s P)] = int phi0,
 * so the impulse response of (p1 s + p0) / B is (p1 phi1 + p0 phi0) / I and the step
 * response is (p1 phi0 + p0 psi) / I. Only the basis functions depend on the damping
 * regime, and each is evaluated by the formula that is accurate where it is used. */

#include "sixpole/sixpole.h"

#include <math.h>

/* Below this value of (sigma + sqrt|disc|) t the Taylor series of the basis functions
 * is used: its terms are bounded by (k + 1) x^k / k!, so SERIES_TERMS terms reach full
 * double precision, and it keeps relative accuracy at small t where the closed forms
 * subtract nearly equal numbers (1 - cos, for instance). */
#define SERIES_REACH 0.5
#define SERIES_TERMS 20
/* psi's weight 1 / ((k + 1)(k + 2)) of the series' term p_1. */
#define SERIES_PSI_WEIGHT_1 6.0

/* W(s) row-major: rows the outputs (w_i, M_{i-1,i}, M_ic), columns the inputs
 * (w_{i-1}, M_{i,i+1}, M_i). */
#define W_SIDE 3
#define W_AT(row, col) (W_SIDE * (row) + (col))
enum { w_out = 0, m_out = 1, mc_out = 2 };
enum { w_in = 0, m_in = 1, load_in = 2 };

/* The damping regime of P(s), derived once per call. */
typedef struct {
    double sigma;   /* half the damping rate, (d + b) / (2 I), 1/s */
    double w0sq;    /* c / I, 1/s^2 */
    double disc;    /* w0^2 - sigma^2: > 0 underdamped, 0 critical, < 0 overdamped */
} poly_t;

typedef struct {
    double phi0;
    double phi1;
    double psi;
} basis_t;

static int is_nonnegative_finite(double x)
{
    return x >= 0.0 && isfinite(x);
}

sp_status_t sp_component_validate(const sp_component_t *c, sp_diag_t *diag)
{
    sp_param_t bad = sp_param_none;
    if (c == NULL) {
        return SP_ERR_ARGUMENT;
    }
    /* Negated comparisons so that NaN fails every test. */
    if (!(c->inertia_kg_m2 > 0.0) || !isfinite(c->inertia_kg_m2)) {
        bad = sp_param_inertia;
    } else if (!is_nonnegative_finite(c->stiffness_nm_rad)) {
        bad = sp_param_stiffness;
    } else if (!is_nonnegative_finite(c->damping_nms_rad)) {
        bad = sp_param_damping;
    } else if (!is_nonnegative_finite(c->friction_nms_rad)) {
        bad = sp_param_friction;
    } else if (!isfinite(c->gear_ratio)) {
        bad = sp_param_gear;
    } else if (!is_nonnegative_finite(c->backlash_rad) ||
               (c->backlash_rad > 0.0 && !(c->stiffness_nm_rad > 0.0))) {
        /* A gap needs a spring to close on: without stiffness there is no contact. */
        bad = sp_param_backlash;
    } else if (!is_nonnegative_finite(c->coulomb_nm)) {
        bad = sp_param_coulomb;
    } else if (!is_nonnegative_finite(c->stiction_nm) ||
               (c->stiction_nm > 0.0 && c->stiction_nm < c->coulomb_nm)) {
        bad = sp_param_stiction;
    }
    if (diag != NULL) {
        diag->param = bad;
    }
    return bad == sp_param_none ? SP_OK : SP_ERR_PARAMETER;
}

static poly_t poly_of(const sp_component_t *c)
{
    poly_t p;
    double inertia = c->inertia_kg_m2;
    p.sigma = (c->damping_nms_rad + c->friction_nms_rad) / (2.0 * inertia);
    p.w0sq = c->stiffness_nm_rad / inertia;
    p.disc = p.w0sq - p.sigma * p.sigma;
    return p;
}

/* (1 - e^-x) / x for x >= 0, with its limit 1 at x = 0; expm1 keeps it exact for small x. */
static double decay_ratio(double x)
{
    return x > 0.0 ? -expm1(-x) / x : 1.0;
}

/* (e^(r t) - 1) / r, with its limit t at r t = 0. Dividing y = r t by itself rather
 * than by r keeps the limit when r t underflows. */
static double growth_integral(double r, double t)
{
    double y = r * t;
    return (y < 0.0 || y > 0.0) ? t * (expm1(y) / y) : t;
}

/* Taylor series at t = 0. psi solves psi''' + 2 sigma psi'' + w0^2 psi' = 0 with
 * psi(0) = psi'(0) = 0, psi''(0) = 1; p_k = psi^(k+2)(0) t^k / k! obeys a two-term
 * recurrence, and phi1, phi0, psi are sums of p_k with fixed weights. */
static basis_t basis_series(const poly_t *p, double t)
{
    basis_t out;
    double damp = -2.0 * p->sigma * t;
    double spring = -p->w0sq * t * t;
    double before = 1.0;
    double last = damp;
    double sum1 = 1.0 + last;
    double sum0 = 1.0 + last / 2.0;
    double sumi = 0.5 + last / SERIES_PSI_WEIGHT_1;
    int k;
    for (k = 2; k <= SERIES_TERMS; ++k) {
        double kd = (double)k;
        double next = (damp * last + spring * before / (kd - 1.0)) / kd;
        sum1 += next;
        sum0 += next / (kd + 1.0);
        sumi += next / ((kd + 1.0) * (kd + 2.0));
        before = last;
        last = next;
    }
    out.phi1 = sum1;
    out.phi0 = t * sum0;
    out.psi = t * t * sumi;
    return out;
}

static basis_t basis_of(const poly_t *p, double t)
{
    basis_t out;
    double root = sqrt(fabs(p->disc));

    if ((p->sigma + root) * t <= SERIES_REACH) {
        return basis_series(p, t);
    }
    if (!(p->disc < 0.0)) {
        /* Complex or double root. sin(x)/x and cos(x) are smooth in disc through 0, so
         * the critical case and its neighbourhood need no formula of their own. Here
         * w0^2 >= sigma^2 and w0 t >= SERIES_REACH / 2, so 1 - phi1 - 2 sigma phi0 loses
         * nothing against the scale 1 / w0^2 of psi. */
        double x = root * t;
        double sinc = x > 0.0 ? sin(x) / x : 1.0;
        double decay = exp(-p->sigma * t);
        out.phi0 = decay * t * sinc;
        out.phi1 = decay * (cos(x) - p->sigma * t * sinc);
        out.psi = (1.0 - out.phi1 - 2.0 * p->sigma * out.phi0) / p->w0sq;
        return out;
    }
    {
        /* Two real roots. The slow root comes from w0^2 / r_big rather than from
         * -sigma + kappa, which cancels when the component is strongly overdamped, and
         * every exponential is of a non-positive argument, so nothing overflows. */
        double kappa = root;
        double r_big = -(p->sigma + kappa);
        double r_small = p->w0sq / r_big;
        double slow = exp(r_small * t);
        double ratio = decay_ratio(2.0 * kappa * t);
        out.phi0 = slow * t * ratio;
        if (kappa < 0.5 * p->sigma) {
            /* Close to critical: the difference of the two exponentials would cancel,
             * while w0^2 > 0.75 sigma^2 keeps the psi formula well conditioned. */
            out.phi1 = slow * (1.0 + r_big * t * ratio);
            out.psi = (1.0 - out.phi1 - 2.0 * p->sigma * out.phi0) / p->w0sq;
        } else {
            /* Roots at least a factor 3 apart: the divided differences are well
             * conditioned, and they stay finite as w0^2 -> 0 (c = 0), where the psi
             * formula above divides by zero. */
            out.phi1 = (r_small * slow - r_big * exp(r_big * t)) / (2.0 * kappa);
            out.psi = (growth_integral(r_small, t) - growth_integral(r_big, t)) /
                      (2.0 * kappa);
        }
    }
    return out;
}

/* The first input is the parent's speed; the shaft's driving end turns at 1 / r of it. */
static double speed_factor(const sp_component_t *c)
{
    return fabs(c->gear_ratio) > 0.0 ? 1.0 / c->gear_ratio : 1.0;
}

/* Numerator coefficients (p1, p0) of the strictly proper part of each element, row-major. */
static void numerators(const sp_component_t *c, double p1[SP_COMPONENT_TF_LEN],
                       double p0[SP_COMPONENT_TF_LEN])
{
    double inertia = c->inertia_kg_m2;
    double stiff = c->stiffness_nm_rad;
    double damp = c->damping_nms_rad;
    double fric = c->friction_nms_rad;

    p1[W_AT(w_out, w_in)] = damp;                  p0[W_AT(w_out, w_in)] = stiff;
    p1[W_AT(w_out, m_in)] = -1.0;                  p0[W_AT(w_out, m_in)] = 0.0;
    p1[W_AT(w_out, load_in)] = -1.0;               p0[W_AT(w_out, load_in)] = 0.0;
    /* (b s + c)(I s + d) = b B(s) + (c I - b^2) s + c (d - b): direct term b. */
    p1[W_AT(m_out, w_in)] = stiff * inertia - damp * damp;
    p0[W_AT(m_out, w_in)] = stiff * (fric - damp);
    p1[W_AT(m_out, m_in)] = damp;                  p0[W_AT(m_out, m_in)] = stiff;
    p1[W_AT(m_out, load_in)] = damp;               p0[W_AT(m_out, load_in)] = stiff;
    p1[W_AT(mc_out, w_in)] = stiff * inertia;      p0[W_AT(mc_out, w_in)] = stiff * fric;
    p1[W_AT(mc_out, m_in)] = 0.0;                  p0[W_AT(mc_out, m_in)] = stiff;
    p1[W_AT(mc_out, load_in)] = 0.0;               p0[W_AT(mc_out, load_in)] = stiff;
    const double g = speed_factor(c);
    for (int row = 0; row < W_SIDE; ++row) {
        p1[W_AT(row, w_in)] *= g;
        p0[W_AT(row, w_in)] *= g;
    }
}

sp_status_t sp_component_transient(const sp_component_t *c, sp_transient_kind_t kind, double t,
                                   double f[SP_COMPONENT_TF_LEN])
{
    double p1[SP_COMPONENT_TF_LEN];
    double p0[SP_COMPONENT_TF_LEN];
    double direct[SP_COMPONENT_TF_LEN];
    poly_t p;
    basis_t q;
    double inertia;
    int i;

    if (c == NULL || f == NULL || !(t >= 0.0) || !isfinite(t)) {
        return SP_ERR_ARGUMENT;
    }
    if (kind != sp_transient_step && kind != sp_transient_impulse) {
        return SP_ERR_ARGUMENT;
    }
    if (sp_component_validate(c, NULL) != SP_OK) {
        return SP_ERR_PARAMETER;
    }

    numerators(c, p1, p0);
    p = poly_of(c);
    q = basis_of(&p, t);
    inertia = c->inertia_kg_m2;

    if (kind == sp_transient_step) {
        /* A unit step through the direct term b of element (2,1) is b itself. */
        sp_component_direct(c, direct);
        for (i = 0; i < SP_COMPONENT_TF_LEN; ++i) {
            f[i] = direct[i] + (p1[i] * q.phi0 + p0[i] * q.psi) / inertia;
        }
    } else {
        for (i = 0; i < SP_COMPONENT_TF_LEN; ++i) {
            f[i] = (p1[i] * q.phi1 + p0[i] * q.phi0) / inertia;
        }
    }
    return SP_OK;
}

void sp_component_direct(const sp_component_t *c, double d[SP_COMPONENT_TF_LEN])
{
    int i;
    if (d == NULL) {
        return;
    }
    for (i = 0; i < SP_COMPONENT_TF_LEN; ++i) {
        d[i] = 0.0;
    }
    if (c != NULL) {
        d[W_AT(m_out, w_in)] = c->damping_nms_rad * speed_factor(c);
    }
}

static sp_complex_t cx(double re, double im)
{
    sp_complex_t z;
    z.re = re;
    z.im = im;
    return z;
}

static sp_complex_t cx_mul(sp_complex_t a, sp_complex_t b)
{
    return cx(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}

static int cx_is_zero(sp_complex_t z)
{
    return !(fabs(z.re) > 0.0) && !(fabs(z.im) > 0.0);
}

/* Smith's division: no overflow or underflow from forming |b|^2 at large or small s.
 * A zero numerator gives +0 exactly (an element that vanishes identically, such as
 * b / (I s) with b = 0, then has no signed zeros for a phase to depend on); otherwise a
 * zero divisor is a pole, reported as an infinite element. */
static sp_complex_t cx_div(sp_complex_t a, sp_complex_t b)
{
    double ratio;
    double den;
    if (cx_is_zero(a)) {
        return cx(0.0, 0.0);
    }
    if (cx_is_zero(b)) {
        return cx(HUGE_VAL, 0.0);
    }
    if (fabs(b.re) >= fabs(b.im)) {
        ratio = b.im / b.re;
        den = b.re + b.im * ratio;
        return cx((a.re + a.im * ratio) / den, (a.im - a.re * ratio) / den);
    }
    ratio = b.re / b.im;
    den = b.re * ratio + b.im;
    return cx((a.re * ratio + a.im) / den, (a.im * ratio - a.re) / den);
}

/* a s + b for real a, b. */
static sp_complex_t cx_affine(double a, sp_complex_t s, double b)
{
    return cx(a * s.re + b, a * s.im);
}

void sp_component_tf(const sp_component_t *c, sp_complex_t s, sp_complex_t w[SP_COMPONENT_TF_LEN])
{
    double inertia;
    double stiff;
    double damp;
    double fric;
    sp_complex_t shaft;   /* b s + c */
    sp_complex_t mass;    /* I s + d */
    sp_complex_t den;
    sp_complex_t zero = cx(0.0, 0.0);

    if (c == NULL || w == NULL) {
        return;
    }
    inertia = c->inertia_kg_m2;
    stiff = c->stiffness_nm_rad;
    damp = c->damping_nms_rad;
    fric = c->friction_nms_rad;
    mass = cx_affine(inertia, s, fric);

    if (stiff > 0.0) {
        shaft = cx_affine(damp, s, stiff);
        /* B(s) = (I s + d + b) s + c, in Horner form. */
        den = cx_affine(1.0, cx_mul(cx_affine(inertia, s, fric + damp), s), stiff);
        w[W_AT(w_out, w_in)] = cx_div(shaft, den);
        w[W_AT(w_out, m_in)] = cx_div(cx(-s.re, -s.im), den);
        w[W_AT(m_out, w_in)] = cx_div(cx_mul(shaft, mass), den);
        w[W_AT(m_out, m_in)] = cx_div(shaft, den);
        w[W_AT(mc_out, w_in)] = cx_div(cx(stiff * mass.re, stiff * mass.im), den);
        w[W_AT(mc_out, m_in)] = cx_div(cx(stiff, 0.0), den);
    } else {
        /* With c = 0, B(s) = s (I s + d + b) and every element shares the factor s with
         * its numerator: dividing it out leaves the true value at s = 0. */
        den = cx_affine(inertia, s, fric + damp);
        w[W_AT(w_out, w_in)] = cx_div(cx(damp, 0.0), den);
        w[W_AT(w_out, m_in)] = cx_div(cx(-1.0, 0.0), den);
        w[W_AT(m_out, w_in)] = cx_div(cx(damp * mass.re, damp * mass.im), den);
        w[W_AT(m_out, m_in)] = w[W_AT(w_out, w_in)];
        w[W_AT(mc_out, w_in)] = zero;
        w[W_AT(mc_out, m_in)] = zero;
    }
    /* The load M_i enters each output as M_{i,i+1} does. */
    w[W_AT(w_out, load_in)] = w[W_AT(w_out, m_in)];
    w[W_AT(m_out, load_in)] = w[W_AT(m_out, m_in)];
    w[W_AT(mc_out, load_in)] = w[W_AT(mc_out, m_in)];
    /* A vanishing element stays +0 and a pole stays {HUGE_VAL, 0} under the gear. */
    const double g = speed_factor(c);
    for (int row = 0; row < W_SIDE; ++row) {
        sp_complex_t *e = &w[W_AT(row, w_in)];
        if (!cx_is_zero(*e) && isfinite(e->re)) {
            *e = cx(g * e->re, g * e->im);
        }
    }
}
