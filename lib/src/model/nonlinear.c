/* Piecewise-linear elements (backlash, Coulomb friction and stiction): every mode's exact
 * zero-order-hold exponential at init, and a step that locates the events inside it.
 *
 * The step works on one vector z = [x (nx) | angle increments (n, turns) | u (nu) | v (k)]:
 * v holds each element's constant of the present mode (-s h_i for a shaft in contact on
 * side s, -s Mf_i for a mass sliding in direction s), so a mode's dynamics are linear in
 * z, z' = A z with zero rows for u and v, and its exponential over any sub-step acts on z
 * by one matrix-vector product of its first R rows. */
#include <math.h>
#include <stddef.h>

#include "internal.h"

#define NL_TURNS_PER_RAD 0.15915494309189533577
/* rho h at the finest sub-step: the Taylor polynomial's truncation is about
 * (rho h)^(terms + 1) / (terms + 1)!, 1e-12 here. */
#define NL_RATE_LIMIT 0.0625
#define NL_SCAN_LIMIT 4.0
/* The output map's values per mass: c_i, b_i and the gear factor g_i. */
#define NL_OUT_MAP 3
/* Terms of a shaft moment: its twist, its gap's constant, and the two damped speeds. */
#define NL_MOMENT_TERMS 4
#define NL_TWO_PI 6.283185307179586477
#define NL_Z_LEN SP_NL_COLS(SP_MAX_MASSES, SP_NL_MAX_ELEMENTS)

static void set_diag(sp_diag_t *diag, int mass, sp_param_t param)
{
    if (diag != NULL) {
        diag->mass = mass;
        diag->param = param;
    }
}

static double gear_factor(const sp_component_t *c)
{
    return fabs(c->gear_ratio) > 0.0 ? 1.0 / c->gear_ratio : 1.0;
}

static int has_friction(const sp_component_t *c)
{
    return c->coulomb_nm > 0.0 || c->stiction_nm > 0.0;
}

int sp_nl_elements(const sp_chain_t *chain)
{
    if (chain == NULL || chain->components == NULL) {
        return 0;
    }
    int k = 0;
    for (int i = 0; i < chain->n_masses; ++i) {
        k += chain->components[i].backlash_rad > 0.0;
        k += has_friction(&chain->components[i]);
    }
    return k;
}

/* Sizes, slots and elements of a valid chain with 1..SP_NL_MAX_ELEMENTS elements; the
 * levels are set later. Elements in mass order, a shaft's gap before its mass's friction. */
static void layout(sp_nl_t *nl, const sp_chain_t *chain, double step_s)
{
    const int n = chain->n_masses;
    const int nx = sp_chain_states(chain);
    const int k = sp_nl_elements(chain);
    nl->n_masses = n;
    nl->n_states = nx;
    nl->angles = chain->angles;
    nl->n_elements = k;
    nl->levels = 0;
    nl->scan = 0;
    nl->rows = nx + (chain->angles ? n : 0);
    nl->cols = nl->rows + SP_NU(n) + k;
    nl->step_s = step_s;
    nl->coeff = NULL;
    int twist = n;
    int e = 0;
    for (int i = 0; i < n; ++i) {
        const sp_component_t *c = &chain->components[i];
        const int parent = c->parent > 0 ? c->parent - 1 : i - 1;
        nl->drive[i] = (unsigned char)(i == 0 ? nl->rows + n : parent);
        nl->twist[i] = (unsigned char)(c->stiffness_nm_rad > 0.0 ? twist++ : nx);
        nl->backlash_of[i] = -1;
        if (c->backlash_rad > 0.0) {
            sp_nl_element_t *el = &nl->element[e];
            el->kind = sp_nl_backlash;
            el->mass = i;
            el->slot = nl->twist[i];
            el->half_gap = (sp_real_t)(0.5 * c->backlash_rad);
            el->coulomb = (sp_real_t)0;
            el->stiction = (sp_real_t)0;
            nl->backlash_of[i] = e++;
        }
        if (has_friction(c)) {
            sp_nl_element_t *el = &nl->element[e++];
            el->kind = sp_nl_friction;
            el->mass = i;
            el->slot = i;
            el->half_gap = (sp_real_t)0;
            el->coulomb = (sp_real_t)c->coulomb_nm;
            el->stiction = (sp_real_t)(c->stiction_nm > 0.0 ? c->stiction_nm : c->coulomb_nm);
        }
    }
}

static int mode_on(unsigned mode, int e)
{
    return (int)((mode >> (unsigned)e) & 1u);
}

/* The continuous matrix of a mode (bit e set: shaft e in contact, or mass e sliding) in
 * a[R x C], and each friction element's holding-torque row in hold[k x C]: I_m times mass
 * m's row with its own friction left out, taken before a stuck mass's row is cleared. */
static void build_mode(const sp_nl_t *nl, const sp_chain_t *chain, unsigned mode, double *a,
                       double *hold)
{
    const int n = nl->n_masses;
    const int nx = nl->n_states;
    const size_t R = (size_t)nl->rows;
    const size_t C = (size_t)nl->cols;
    const size_t v0 = R + (size_t)SP_NU(n);
    for (size_t i = 0; i < R * C; ++i) {
        a[i] = 0.0;
    }
    for (int i = 0; i < n; ++i) {
        const sp_component_t *c = &chain->components[i];
        const size_t row = (size_t)i;
        const size_t drive = nl->drive[i];
        const size_t tw = nl->twist[i];
        const double g = gear_factor(c);
        const double inv = 1.0 / c->inertia_kg_m2;
        const int e = nl->backlash_of[i];
        if ((int)tw < nx) {
            a[tw * C + drive] += g;
            a[tw * C + row] -= 1.0;
        }
        if (e < 0 || mode_on(mode, e)) {
            /* M_i = c_i (phi_i + v_e) + b_i (g w_p - w_i), on mass i and, divided by r_i,
             * against its parent. */
            /* Its terms: twist (when the shaft has one), gap constant (when it has a gap),
             * then the damped speeds of its driving end and of the mass. */
            const size_t col[NL_MOMENT_TERMS] = {tw, v0 + (size_t)(e >= 0 ? e : 0), drive, row};
            const double val[NL_MOMENT_TERMS] = {
                (int)tw < nx ? c->stiffness_nm_rad : 0.0, e >= 0 ? c->stiffness_nm_rad : 0.0,
                c->damping_nms_rad * g, -c->damping_nms_rad};
            const double inv_p = i > 0 ? 1.0 / chain->components[drive].inertia_kg_m2 : 0.0;
            for (int t = 0; t < NL_MOMENT_TERMS; ++t) {
                if (val[t] > 0.0 || val[t] < 0.0) {
                    a[row * C + col[t]] += val[t] * inv;
                    if (i > 0) {
                        a[drive * C + col[t]] -= g * val[t] * inv_p;
                    }
                }
            }
        }
        a[row * C + row] -= c->friction_nms_rad * inv;
        a[row * C + R + row] += inv;
        if (nl->angles) {
            a[((size_t)nx + row) * C + row] = NL_TURNS_PER_RAD;
        }
    }
    for (int e = 0; e < nl->n_elements; ++e) {
        const sp_nl_element_t *el = &nl->element[e];
        for (size_t c = 0; c < C; ++c) {
            hold[(size_t)e * C + c] = 0.0;
        }
        if (el->kind != sp_nl_friction) {
            continue;
        }
        const size_t m = (size_t)el->mass;
        const double inertia = chain->components[m].inertia_kg_m2;
        for (size_t c = 0; c < C; ++c) {
            hold[(size_t)e * C + c] = inertia * a[m * C + c];
        }
        if (mode_on(mode, e)) {
            a[m * C + v0 + (size_t)e] = 1.0 / inertia;
        } else {
            for (size_t c = 0; c < C; ++c) {
                a[m * C + c] = 0.0;
            }
        }
    }
}

/* rho = ||(|A|)^2||_1^(1/2) of the all-on mode over its state block: the column sums of
 * |A| |A| are sum_q colsum_q |A_qj|. */
static double mode_rate(const sp_nl_t *nl, const double *a)
{
    const size_t R = (size_t)nl->rows;
    const size_t C = (size_t)nl->cols;
    double colsum[SP_NL_ROWS(SP_MAX_MASSES)];
    for (size_t j = 0; j < R; ++j) {
        colsum[j] = 0.0;
        for (size_t r = 0; r < R; ++r) {
            colsum[j] += fabs(a[r * C + j]);
        }
    }
    double worst = 0.0;
    for (size_t j = 0; j < R; ++j) {
        double s = 0.0;
        for (size_t q = 0; q < R; ++q) {
            s += colsum[q] * fabs(a[q * C + j]);
        }
        worst = s > worst ? s : worst;
    }
    return sqrt(worst);
}

static size_t mode_len(const sp_nl_t *nl)
{
    const size_t R = (size_t)nl->rows;
    const size_t C = (size_t)nl->cols;
    return ((size_t)nl->levels + 2) * R * C + (size_t)nl->n_elements * C;
}

static size_t total_len(const sp_nl_t *nl)
{
    return NL_OUT_MAP * (size_t)nl->n_masses + ((size_t)1 << nl->n_elements) * mode_len(nl);
}

/* Checks the chain, the step and the element count, lays the plant out and finds its
 * levels; the all-on mode's matrix is left at the front of work. */
static sp_status_t prepare(sp_nl_t *nl, const sp_chain_t *chain, double step_s, double *work,
                           size_t work_len, sp_diag_t *diag)
{
    set_diag(diag, 0, sp_param_none);
    if (nl == NULL || chain == NULL || work == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const sp_status_t status = sp_chain_validate(chain, diag);
    if (status != SP_OK) {
        return status;
    }
    if (!(step_s > 0.0) || !isfinite(step_s)) {
        set_diag(diag, 0, sp_param_step);
        return SP_ERR_STEP;
    }
    int count = 0;
    for (int i = 0; i < chain->n_masses; ++i) {
        const sp_component_t *c = &chain->components[i];
        count += (c->backlash_rad > 0.0) + has_friction(c);
        if (count > SP_NL_MAX_ELEMENTS) {
            set_diag(diag, i + 1, c->backlash_rad > 0.0 ? sp_param_backlash : sp_param_coulomb);
            return SP_ERR_PARAMETER;
        }
    }
    if (count == 0) {
        set_diag(diag, 0, sp_param_coulomb);
        return SP_ERR_PARAMETER;
    }
    if (work_len < (size_t)SP_NL_WORK_LEN(chain->n_masses)) {
        set_diag(diag, 0, sp_param_count);
        return SP_ERR_STORAGE;
    }
    layout(nl, chain, step_s);
    double *a = work;
    double *hold = a + (size_t)nl->rows * (size_t)nl->cols;
    build_mode(nl, chain, (1u << (unsigned)nl->n_elements) - 1u, a, hold);
    const double rate = mode_rate(nl, a) * step_s;
    int levels = SP_NL_MIN_LEVELS;
    while (levels <= SP_NL_MAX_LEVELS && rate / (double)(1L << levels) > NL_RATE_LIMIT) {
        ++levels;
    }
    if (levels > SP_NL_MAX_LEVELS || !isfinite(rate)) {
        set_diag(diag, 0, sp_param_step);
        return SP_ERR_STEP;
    }
    nl->levels = levels;
    /* The event tests' cubic follows a signal over at most NL_SCAN_LIMIT of rho, which
     * overstates the fastest motion (the default plant's 315 rad/s by about ten times):
     * about half a radian of it for the default plant. */
    int scan = 0;
    while (scan < levels && rate / (double)(1L << scan) > NL_SCAN_LIMIT) {
        ++scan;
    }
    nl->scan = scan;
    return SP_OK;
}

size_t sp_nl_coeff_len(const sp_chain_t *chain, double step_s, double *work, size_t work_len)
{
    sp_nl_t nl;
    if (prepare(&nl, chain, step_s, work, work_len, NULL) != SP_OK) {
        return 0;
    }
    return total_len(&nl);
}

static int store(sp_real_t *dst, const double *src, size_t len)
{
    for (size_t i = 0; i < len; ++i) {
        if (!isfinite(src[i])) {
            return SP_ERR_NUMERIC;
        }
        dst[i] = (sp_real_t)src[i];
    }
    return SP_OK;
}

sp_status_t sp_nl_init(sp_nl_t *nl, const sp_chain_t *chain, double step_s,
                       sp_real_t *storage, size_t storage_len, double *work,
                       size_t work_len, sp_diag_t *diag)
{
    if (storage == NULL) {
        set_diag(diag, 0, sp_param_none);
        return SP_ERR_ARGUMENT;
    }
    sp_status_t status = prepare(nl, chain, step_s, work, work_len, diag);
    if (status != SP_OK) {
        return status;
    }
    if (storage_len < total_len(nl)) {
        set_diag(diag, 0, sp_param_count);
        return SP_ERR_STORAGE;
    }
    const int n = nl->n_masses;
    const size_t R = (size_t)nl->rows;
    const size_t C = (size_t)nl->cols;
    for (int i = 0; i < n; ++i) {
        const sp_component_t *c = &chain->components[i];
        storage[i] = (sp_real_t)c->stiffness_nm_rad;
        storage[n + i] = (sp_real_t)c->damping_nms_rad;
        storage[2 * n + i] = (sp_real_t)gear_factor(c);
    }
    double *a = work;
    double *hold = a + R * C;
    double *z = hold + (size_t)SP_NL_MAX_ELEMENTS * C;
    double *f = z + C * C;
    double *w = f + C * C;
    const size_t expm_len = work_len - (size_t)(w - work);
    const double tick = step_s / (double)(1L << nl->levels);
    const unsigned modes = 1u << (unsigned)nl->n_elements;
    for (unsigned m = 0; m < modes; ++m) {
        build_mode(nl, chain, m, a, hold);
        sp_real_t *dst = storage + NL_OUT_MAP * (size_t)n + m * mode_len(nl);
        for (size_t i = 0; i < R * C; ++i) {
            z[i] = a[i] * tick;
        }
        status = (sp_status_t)store(dst, z, R * C);
        for (int j = 0; status == SP_OK && j <= nl->levels; ++j) {
            const double h = step_s / (double)(1L << j);
            for (size_t i = 0; i < C * C; ++i) {
                z[i] = i < R * C ? a[i] * h : 0.0;
            }
            status = sp_expm_minus_identity((int)C, z, f, w, expm_len);
            if (status == SP_OK) {
                /* A stuck mass's row of the exponential is exactly that of I. */
                for (int e = 0; e < nl->n_elements; ++e) {
                    if (nl->element[e].kind == sp_nl_friction && !mode_on(m, e)) {
                        for (size_t c = 0; c < C; ++c) {
                            f[(size_t)nl->element[e].mass * C + c] = 0.0;
                        }
                    }
                }
                status = (sp_status_t)store(dst + ((size_t)j + 1) * R * C, f, R * C);
            }
        }
        if (status == SP_OK) {
            status = (sp_status_t)store(dst + ((size_t)nl->levels + 2) * R * C, hold,
                                        (size_t)nl->n_elements * C);
        }
        if (status != SP_OK) {
            return SP_ERR_NUMERIC;
        }
    }
    nl->coeff = storage;
    return SP_OK;
}

/* ---- the step ---- */

typedef struct {
    const sp_nl_t *nl;
    unsigned mode;
    int side[SP_NL_MAX_ELEMENTS];   /* +1 or -1: contact side or sliding direction */
} nl_mode_t;

static const sp_real_t *mode_block(const nl_mode_t *s)
{
    return s->nl->coeff + NL_OUT_MAP * (size_t)s->nl->n_masses + s->mode * mode_len(s->nl);
}

/* out = z + E z over the R state rows (E at rows x C); the inputs are copied. */
static void apply(const sp_nl_t *nl, const sp_real_t *e, const sp_real_t *z, sp_real_t *out)
{
    const int R = nl->rows;
    const int C = nl->cols;
    for (int r = 0; r < R; ++r, e += C) {
        sp_real_t acc = (sp_real_t)0;
        for (int c = 0; c < C; ++c) {
            acc += e[c] * z[c];
        }
        /* z has C >= R values, all set by the caller (the analyser cannot relate R and C). */
        /* NOLINTNEXTLINE(clang-analyzer-core.UndefinedBinaryOperatorResult) */
        out[r] = z[r] + acc;
    }
    for (int c = R; c < C; ++c) {
        out[c] = z[c];
    }
}

/* out = exp(A theta h) z by Horner's rule on the Taylor polynomial:
 * q = z + (theta / j) (A h) q for j = terms .. 1. */
static void taylor(const nl_mode_t *s, const sp_real_t *z, sp_real_t theta, sp_real_t *out)
{
    const sp_nl_t *nl = s->nl;
    const int R = nl->rows;
    const int C = nl->cols;
    const sp_real_t *ah = mode_block(s);
    sp_real_t t[SP_NL_ROWS(SP_MAX_MASSES)];
    for (int c = 0; c < C; ++c) {
        out[c] = z[c];
    }
    for (int j = SP_NL_TAYLOR_TERMS; j >= 1; --j) {
        const sp_real_t scale = theta / (sp_real_t)j;
        const sp_real_t *row = ah;
        for (int r = 0; r < R; ++r, row += C) {
            sp_real_t acc = (sp_real_t)0;
            for (int c = 0; c < C; ++c) {
                acc += row[c] * out[c];
            }
            t[r] = acc;
        }
        for (int r = 0; r < R; ++r) {
            /* t's R values were set just above; z has C >= R. */
            /* NOLINTNEXTLINE(clang-analyzer-core.UndefinedBinaryOperatorResult) */
            out[r] = z[r] + scale * t[r];
        }
    }
}

static sp_real_t hold_torque(const nl_mode_t *s, int e, const sp_real_t *z)
{
    const sp_nl_t *nl = s->nl;
    const int C = nl->cols;
    const sp_real_t *h = mode_block(s) + ((size_t)nl->levels + 2) * (size_t)nl->rows *
                                             (size_t)C + (size_t)e * (size_t)C;
    sp_real_t acc = (sp_real_t)0;
    for (int c = 0; c < C; ++c) {
        acc += h[c] * z[c];
    }
    return acc;
}

static int sign_of(sp_real_t v)
{
    return v < (sp_real_t)0 ? -1 : 1;
}

/* The side an element's event at z would take: its own while it is on, that of the twist
 * (contact made) or of the holding torque (break-away) while it is off. */
static int side_at(const nl_mode_t *s, int e, const sp_real_t *z)
{
    const sp_nl_element_t *el = &s->nl->element[e];
    if (mode_on(s->mode, e)) {
        return s->side[e];
    }
    return sign_of(el->kind == sp_nl_backlash ? z[el->slot] : hold_torque(s, e, z));
}

/* The event function of element e on side `side`, linear in z: non-negative while the
 * element stays in its mode (a sliding mass: positive). */
static sp_real_t margin(const nl_mode_t *s, int e, int side, const sp_real_t *z)
{
    const sp_nl_element_t *el = &s->nl->element[e];
    const sp_real_t sd = (sp_real_t)side;
    const int on = mode_on(s->mode, e);
    if (el->kind == sp_nl_backlash) {
        return on ? sd * z[el->slot] - el->half_gap : el->half_gap - sd * z[el->slot];
    }
    return on ? sd * z[el->slot] : el->stiction - sd * hold_torque(s, e, z);
}

static int crossed(const nl_mode_t *s, int e, sp_real_t f)
{
    const int sliding = s->nl->element[e].kind == sp_nl_friction && mode_on(s->mode, e);
    return sliding ? !(f > (sp_real_t)0) : f < (sp_real_t)0;
}

static int any_event(const nl_mode_t *s, const sp_real_t *z)
{
    for (int e = 0; e < s->nl->n_elements; ++e) {
        if (crossed(s, e, margin(s, e, side_at(s, e, z), z))) {
            return 1;
        }
    }
    return 0;
}

/* The rate of element e's event variable (its twist or speed) at z, times the sub-step h:
 * one row of A h. */
static sp_real_t slot_rate(const nl_mode_t *s, int e, const sp_real_t *z)
{
    const int C = s->nl->cols;
    const sp_real_t *row = mode_block(s) + (size_t)s->nl->element[e].slot * (size_t)C;
    sp_real_t acc = (sp_real_t)0;
    for (int c = 0; c < C; ++c) {
        /* NOLINTNEXTLINE(clang-analyzer-core.UndefinedBinaryOperatorResult): z holds C set values */
        acc += row[c] * z[c];
    }
    return acc;
}

/* Whether the cubic through f0, f1 with slopes d0, d1 (per unit of the interval) dips
 * below zero (to zero or below for a sliding mass) inside (0, 1); *at gets where. The
 * stationary points of the cubic a3 t^3 + a2 t^2 + d0 t + f0 are the roots of its
 * derivative. */
static int dips(sp_real_t f0, sp_real_t d0, sp_real_t f1, sp_real_t d1, int strict,
                sp_real_t *at)
{
    const sp_real_t two = (sp_real_t)2;
    const sp_real_t three = (sp_real_t)3;
    const sp_real_t a2 = three * (f1 - f0) - two * d0 - d1;
    const sp_real_t a3 = two * (f0 - f1) + d0 + d1;
    const sp_real_t qa = three * a3;
    const sp_real_t qb = two * a2;
    sp_real_t roots[2];
    int count = 0;
    const sp_real_t disc = qb * qb - (sp_real_t)4 * qa * d0;
    if (qa > (sp_real_t)0 || qa < (sp_real_t)0) {
        if (!(disc < (sp_real_t)0)) {
            const sp_real_t r = (sp_real_t)sqrt((double)disc);
            roots[count++] = (-qb - r) / (two * qa);
            roots[count++] = (-qb + r) / (two * qa);
        }
    } else if (qb > (sp_real_t)0 || qb < (sp_real_t)0) {
        roots[count++] = -d0 / qb;
    }
    for (int i = 0; i < count; ++i) {
        const sp_real_t t = roots[i];
        if (t > (sp_real_t)0 && t < (sp_real_t)1) {
            const sp_real_t p = ((a3 * t + a2) * t + d0) * t + f0;
            if (strict ? !(p > (sp_real_t)0) : p < (sp_real_t)0) {
                *at = t;
                return 1;
            }
        }
    }
    return 0;
}

/* An event inside the interval from z0 to z1 (span sub-steps long) that its ends do not
 * show: a contact made and lost, or a speed through zero and back, seen by the cubic
 * through the event variable's values and rates at both ends. Returns 1 with *at the
 * fraction of the interval where it dips. The holding torque of a stuck mass is not
 * checked inside (its rate needs the whole product A z). */
static int dips_inside(const nl_mode_t *s, const sp_real_t *z0, const sp_real_t *z1,
                       sp_real_t span, sp_real_t *at)
{
    for (int e = 0; e < s->nl->n_elements; ++e) {
        const sp_nl_element_t *el = &s->nl->element[e];
        const int on = mode_on(s->mode, e);
        if (el->kind == sp_nl_friction && !on) {
            continue;
        }
        const sp_real_t r0 = slot_rate(s, e, z0) * span;
        const sp_real_t r1 = slot_rate(s, e, z1) * span;
        /* A gap can be closed on either side; contact and sliding have one. */
        const int sides = (el->kind == sp_nl_backlash && !on) ? 2 : 1;
        for (int k = 0; k < sides; ++k) {
            const int side = sides == 2 ? (k == 0 ? 1 : -1) : s->side[e];
            const sp_real_t sd = (sp_real_t)side;
            /* margin() is +-(event variable) plus a constant, so its rate is +-rate. */
            const sp_real_t sign = (el->kind == sp_nl_backlash && !on) ? -sd : sd;
            if (dips(margin(s, e, side, z0), sign * r0, margin(s, e, side, z1), sign * r1,
                     el->kind == sp_nl_friction, at)) {
                return 1;
            }
        }
    }
    return 0;
}

/* The mode's constants in z's v slots. */
static void set_constants(const nl_mode_t *s, sp_real_t *z)
{
    const sp_nl_t *nl = s->nl;
    sp_real_t *v = z + nl->rows + SP_NU(nl->n_masses);
    for (int e = 0; e < nl->n_elements; ++e) {
        const sp_nl_element_t *el = &nl->element[e];
        const sp_real_t k = el->kind == sp_nl_backlash ? el->half_gap : el->coulomb;
        v[e] = mode_on(s->mode, e) ? -(sp_real_t)s->side[e] * k : (sp_real_t)0;
    }
}

static void set_on(nl_mode_t *s, int e, int on, int side)
{
    const unsigned bit = 1u << (unsigned)e;
    s->mode = on ? (s->mode | bit) : (s->mode & ~bit);
    s->side[e] = side;
}

/* A mass at rest (its speed exactly 0): held when the torque needed stays within Ms,
 * otherwise sliding off in that torque's direction. Returns 1 when it slides. */
static int rest_or_slide(nl_mode_t *s, int e, sp_real_t *z)
{
    const sp_nl_element_t *el = &s->nl->element[e];
    z[el->slot] = (sp_real_t)0;
    set_on(s, e, 0, 1);
    const sp_real_t h = hold_torque(s, e, z);
    if (h > el->stiction || h < -el->stiction) {
        set_on(s, e, 1, sign_of(h));
        return 1;
    }
    return 0;
}

/* Every stuck mass whose holding torque exceeds Ms at z (a switch elsewhere can make it
 * jump: contact adds its damping moment) breaks away at once. Returns how many did. */
static int break_away(nl_mode_t *s, sp_real_t *z)
{
    int events = 0;
    for (int e = 0; e < s->nl->n_elements; ++e) {
        const sp_nl_element_t *el = &s->nl->element[e];
        if (el->kind == sp_nl_friction && !mode_on(s->mode, e)) {
            const sp_real_t h = hold_torque(s, e, z);
            if (h > el->stiction || h < -el->stiction) {
                set_on(s, e, 1, sign_of(h));
                ++events;
            }
        }
    }
    set_constants(s, z);
    return events;
}

/* Element e's event at z: the mode switches and the state is carried over exactly. */
static void switch_mode(nl_mode_t *s, int e, sp_real_t *z)
{
    const sp_nl_element_t *el = &s->nl->element[e];
    const int side = side_at(s, e, z);
    if (el->kind == sp_nl_backlash) {
        z[el->slot] = (sp_real_t)side * el->half_gap;
        set_on(s, e, !mode_on(s->mode, e), side);
    } else if (mode_on(s->mode, e)) {
        (void)rest_or_slide(s, e, z);
    } else {
        set_on(s, e, 1, side);
    }
    set_constants(s, z);
}

/* The mode of every element at the start of a step, from the state; returns the number
 * of break-aways at this instant. */
static int classify(nl_mode_t *s, sp_real_t *z)
{
    const sp_nl_t *nl = s->nl;
    s->mode = 0u;
    for (int e = 0; e < nl->n_elements; ++e) {
        const sp_nl_element_t *el = &nl->element[e];
        s->side[e] = 1;
        if (el->kind != sp_nl_backlash) {
            continue;
        }
        const sp_real_t phi = z[el->slot];
        const int side = sign_of(phi);
        const sp_real_t gap = (sp_real_t)side * phi - el->half_gap;
        /* On the boundary (where an event leaves it), contact when the twist moves out. */
        const int i = el->mass;
        const sp_real_t g = nl->coeff[2 * nl->n_masses + i];
        const sp_real_t wp = z[nl->drive[i]];
        const sp_real_t rate = (sp_real_t)side * (g * wp - z[i]);
        if (gap > (sp_real_t)0 || (!(gap < (sp_real_t)0) && rate > (sp_real_t)0)) {
            set_on(s, e, 1, side);
        }
    }
    set_constants(s, z);
    int events = 0;
    for (int e = 0; e < nl->n_elements; ++e) {
        const sp_nl_element_t *el = &nl->element[e];
        if (el->kind != sp_nl_friction) {
            continue;
        }
        const sp_real_t w = z[el->slot];
        if (w > (sp_real_t)0 || w < (sp_real_t)0) {
            set_on(s, e, 1, sign_of(w));
        } else {
            events += rest_or_slide(s, e, z);
        }
    }
    set_constants(s, z);
    return events;
}

/* y at the start of the step; a shaft in its gap carries no moment. */
static void outputs(const nl_mode_t *s, const sp_real_t *z, const sp_real_t *x, sp_real_t *y)
{
    const sp_nl_t *nl = s->nl;
    const int n = nl->n_masses;
    const int nx = nl->n_states;
    const sp_real_t *kc = nl->coeff;
    const sp_real_t *v = z + nl->rows + SP_NU(n);
    for (int i = 0; i < n; ++i) {
        /* NOLINTNEXTLINE(clang-analyzer-core.uninitialized.Assign): z holds C set values, C > n */
        const sp_real_t w = z[i];
        const sp_real_t wp = z[nl->drive[i]];
        const int tw = nl->twist[i];
        const int e = nl->backlash_of[i];
        sp_real_t mc = (sp_real_t)0;
        sp_real_t m = (sp_real_t)0;
        if (e < 0 || mode_on(s->mode, e)) {
            mc = kc[i] * ((tw < nx ? z[tw] : (sp_real_t)0) + (e >= 0 ? v[e] : (sp_real_t)0));
            m = mc + kc[n + i] * (kc[2 * n + i] * wp - w);
        }
        y[i] = w;
        y[n + i] = m;
        y[2 * n + i] = mc;
        y[SP_Y_ANGLE(n, i + 1)] =
            nl->angles ? (sp_real_t)NL_TWO_PI *
                             (x[SP_X_TURNS(n, i + 1)] + x[SP_X_FRACTION(n, i + 1)])
                       : (sp_real_t)0;
    }
}

static void copy(sp_real_t *dst, const sp_real_t *src, int len)
{
    for (int i = 0; i < len; ++i) {
        /* NOLINTNEXTLINE(clang-analyzer-core.uninitialized.Assign): src holds len set values */
        dst[i] = src[i];
    }
}

/* The earliest event of the sub-step from fraction lo (state za) to its end (state zb,
 * some element crossed): the element whose linear interpolation crosses first, then
 * regula falsi (Illinois) on its event function. Writes the state at the event to out
 * and returns its fraction; *which is the element. */
static sp_real_t locate(const nl_mode_t *s, const sp_real_t *za, sp_real_t lo,
                        const sp_real_t *zb, sp_real_t hi, sp_real_t *out, int *which)
{
    sp_real_t best = hi;
    int side = 1;
    *which = 0;
    sp_real_t f_lo = (sp_real_t)0;
    sp_real_t f_hi = (sp_real_t)0;
    for (int e = 0; e < s->nl->n_elements; ++e) {
        const int sd = side_at(s, e, zb);
        const sp_real_t fb = margin(s, e, sd, zb);
        if (!crossed(s, e, fb)) {
            continue;
        }
        const sp_real_t fa = margin(s, e, sd, za);
        const sp_real_t span = fa - fb;
        const sp_real_t at =
            span > (sp_real_t)0 && fa > (sp_real_t)0 ? lo + (hi - lo) * (fa / span) : lo;
        if (at <= best) {
            best = at;
            *which = e;
            side = sd;
            f_lo = fa;
            f_hi = fb;
        }
    }
    sp_real_t a = lo;
    sp_real_t b = hi;
    sp_real_t t = best;
    int last = 0;
    taylor(s, za, t - lo, out);
    for (int it = 0; it < SP_NL_REFINE; ++it) {
        const sp_real_t f = margin(s, *which, side, out);
        if (crossed(s, *which, f)) {
            b = t;
            f_hi = f;
            f_lo = last < 0 ? f_lo / (sp_real_t)2 : f_lo;
            last = -1;
        } else {
            a = t;
            f_lo = f;
            f_hi = last > 0 ? f_hi / (sp_real_t)2 : f_hi;
            last = 1;
        }
        const sp_real_t span = f_lo - f_hi;
        if (!(span > (sp_real_t)0) || !(b > a)) {
            break;
        }
        t = a + (b - a) * (f_lo / span);
        taylor(s, za, t - lo, out);
    }
    return t;
}

int sp_step_nl(const sp_nl_t *nl, sp_real_t *x, const sp_real_t *u, sp_real_t *y)
{
    const int n = nl->n_masses;
    const int nx = nl->n_states;
    const int R = nl->rows;
    const int C = nl->cols;
    const int levels = nl->levels;
    const size_t block = (size_t)R * (size_t)C;
    sp_real_t z[NL_Z_LEN];
    sp_real_t z1[NL_Z_LEN];
    for (int r = 0; r < C; ++r) {
        z[r] = r < nx ? x[r] : (r >= R && r < R + SP_NU(n) ? u[r - R] : (sp_real_t)0);
    }
    nl_mode_t s = {nl, 0u, {1, 1, 1, 1}};
    int events = classify(&s, z);
    outputs(&s, z, x, y);
    int capped = 0;
    const long ticks = 1L << levels;
    long t = 0;
    int coarsest = nl->scan; /* the bisection's present level */
    long bracket = 0;     /* end of the sub-step the bisection works in */
    sp_real_t frac = (sp_real_t)0;
    while (t < ticks) {
        /* The next interval: the rest of a sub-step after an event, or the longest
         * sub-step of the ladder that starts at t (no shorter than the bisection's). */
        int j = levels;
        sp_real_t span = (sp_real_t)1 - frac;
        if (frac > (sp_real_t)0) {
            taylor(&s, z, span, z1);
        } else {
            j = coarsest;
            while (j < levels && (t & ((1L << (levels - j)) - 1)) != 0) {
                ++j;
            }
            span = (sp_real_t)(1L << (levels - j));
            apply(nl, mode_block(&s) + ((size_t)j + 1) * block, z, z1);
        }
        sp_real_t dip = (sp_real_t)1;
        int hit = 0;
        if (!capped) {
            hit = any_event(&s, z1) ? 1 : dips_inside(&s, z, z1, span, &dip) * 2;
        }
        if (hit && j < levels) {
            coarsest = j + 1;
            bracket = t + (1L << (levels - j));
            continue;
        }
        sp_real_t hi = (sp_real_t)1;
        if (hit == 2) {
            /* Inside one sub-step: the state where the cubic dips shows whether it does. */
            hi = frac + ((sp_real_t)1 - frac) * dip;
            taylor(&s, z, hi - frac, z1);
            if (!any_event(&s, z1)) {
                hit = 0;
                taylor(&s, z, (sp_real_t)1 - frac, z1);
            }
        }
        if (!hit) {
            copy(z, z1, C);
            if (frac > (sp_real_t)0 || j == levels) {
                ++t;
                frac = (sp_real_t)0;
            } else {
                t += 1L << (levels - j);
            }
            if (t >= bracket) {
                coarsest = nl->scan;
            }
            continue;
        }
        if (events >= SP_NL_MAX_EVENTS) {
            capped = 1;
            continue;
        }
        int which = 0;
        sp_real_t at[NL_Z_LEN];
        frac = locate(&s, z, frac, z1, hi, at, &which);
        copy(z, at, C);
        switch_mode(&s, which, z);
        events += 1 + break_away(&s, z);
        if (!(frac < (sp_real_t)1)) {
            ++t;
            frac = (sp_real_t)0;
        }
        coarsest = levels;
        bracket = t + 1;
    }
    copy(x, z, nx);
    if (nl->angles) {
        for (int i = 1; i <= n; ++i) {
            sp_real_t theta = (sp_real_t)0;
            sp_angle_advance(x + SP_X_FRACTION(n, i), x + SP_X_TURNS(n, i), z[nx + i - 1],
                             &theta);
        }
    }
    return capped ? SP_NL_CAPPED : events;
}
