#include <limits.h>
#include <math.h>
#include <stddef.h>

#include "sixpole/sixpole.h"

void sp_state_zero(const sp_plant_t *plant, sp_real_t *x)
{
    const int len = SP_STATE_LEN(plant->n_masses);
    for (int i = 0; i < len; ++i) {
        x[i] = (sp_real_t)0;
    }
}

/* y = [w, M, Mc] from the state at the start of the step and the input's w_0. */
static void outputs(const sp_plant_t *restrict p, const sp_real_t *restrict kc,
                    const sp_real_t *restrict x, const sp_real_t *restrict u,
                    sp_real_t *restrict y)
{
    const int n = p->n_masses;
    sp_real_t wp = u[n];
    for (int i = 0; i < n; ++i) {
        const sp_real_t w = x[i];
        const sp_real_t mc = kc[i] * x[p->twist[i]];
        y[i] = w;
        y[2 * n + i] = mc;
        y[n + i] = mc + kc[n + i] * (wp - w);
        wp = w;
    }
}

/* Conversions saturate on the M4 and not everywhere else; this bound keeps them defined
 * (and a NaN angle from a diverged run goes to it) without a branch. */
#define SP_TURN_BOUND ((sp_real_t)1073741824.0)

/* theta_i = 2 pi (turns + fraction), or 0 for a plant without angles. */
static void angle_outputs(const sp_plant_t *restrict p, const sp_real_t *restrict x,
                          sp_real_t *restrict y)
{
    const int n = p->n_masses;
    sp_real_t *restrict theta = y + 3 * n;
    if (!p->angles) {
        for (int i = 0; i < n; ++i) {
            theta[i] = (sp_real_t)0;
        }
        return;
    }
    const sp_real_t *restrict frac = x + SP_X_FRACTION(n, 1);
    const sp_real_t *restrict turns = x + SP_X_TURNS(n, 1);
    for (int i = 0; i < n; ++i) {
        theta[i] = (sp_real_t)6.283185307179586477 * (turns[i] + frac[i]);
    }
}

/* Adds the increments d (turns) to the fractions and moves their whole turns to the
 * counts by a truncating conversion: no branch on data, and the fraction stays below one
 * turn, so its resolution is the same after 10^6 turns as at the start. f - whole is
 * exact (the fraction of a binary float is representable). */
static void add_turns(sp_real_t *restrict x, const sp_real_t *restrict d, const int n)
{
    sp_real_t *restrict frac = x + SP_X_FRACTION(n, 1);
    sp_real_t *restrict turns = x + SP_X_TURNS(n, 1);
    for (int i = 0; i < n; ++i) {
        const sp_real_t f = frac[i] + d[i];
        const sp_real_t below = f < SP_TURN_BOUND ? f : SP_TURN_BOUND;
        const sp_real_t bounded = below > -SP_TURN_BOUND ? below : -SP_TURN_BOUND;
        const sp_real_t whole = (sp_real_t)(long)bounded;
        turns[i] += whole;
        frac[i] = f - whole;
    }
}

/* Angle increments of a dense plant, [G H] column by column (n rows), from the state
 * and input at the start of the step; called before the state moves. */
static void dense_angles(const sp_real_t *restrict h, sp_real_t *restrict x,
                         const sp_real_t *restrict u, const int n, const int nx, const int nu)
{
    sp_real_t d[SP_MAX_MASSES];
    for (int r = 0; r < n; ++r) {
        d[r] = h[r] * x[0];
    }
    h += n;
    for (int c = 1; c < nx; ++c, h += n) {
        const sp_real_t xc = x[c];
        for (int r = 0; r < n; ++r) {
            d[r] += h[r] * xc;
        }
    }
    for (int c = 0; c < nu; ++c, h += n) {
        const sp_real_t uc = u[c];
        for (int r = 0; r < n; ++r) {
            d[r] += h[r] * uc;
        }
    }
    add_turns(x, d, n);
}

/* Angle increments of the component-wise scheme: each component's five values applied to
 * the same signals its speed sees (y holds this step's moments). */
static void component_angles(const sp_plant_t *restrict p, const sp_real_t *restrict ka,
                             sp_real_t *restrict x, const sp_real_t *restrict u,
                             const sp_real_t *restrict y)
{
    const int n = p->n_masses;
    sp_real_t d[SP_MAX_MASSES];
    sp_real_t wp = u[n];
    for (int i = 0; i < n; ++i, ka += 5) {
        const sp_real_t mn = i + 1 < n ? y[n + i + 1] : (sp_real_t)0;
        const sp_real_t w = x[i];
        d[i] = ka[0] * w + ka[1] * x[p->twist[i]] + ka[2] * wp + ka[3] * mn + ka[4] * u[i];
        wp = w;
    }
    add_turns(x, d, n);
}

/* x += E x + F u with [E F] stored column by column: each column scales one state or
 * input into every row, independent multiply-adds that vectorise on long chains. */
static inline void increment(const sp_real_t *restrict g, sp_real_t *restrict x,
                             const sp_real_t *restrict u, const int nx, const int nu)
{
    sp_real_t dx[SP_NX_MAX(SP_MAX_MASSES)];
    for (int r = 0; r < nx; ++r) {
        dx[r] = g[r] * x[0];
    }
    g += nx;
    for (int c = 1; c < nx; ++c, g += nx) {
        const sp_real_t xc = x[c];
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * xc;
        }
    }
    for (int c = 0; c < nu; ++c, g += nx) {
        const sp_real_t uc = u[c];
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * uc;
        }
    }
    for (int r = 0; r < nx; ++r) {
        x[r] += dx[r];
    }
}

/* restrict here only (C++ callers include the header): x, u, y and the coefficients
 * never overlap, which lets the compiler keep values in registers across stores. */
void sp_step(const sp_plant_t *restrict plant, sp_real_t *restrict x,
             const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int n = plant->n_masses;
    const int nx = plant->n_states;
    const int nu = n + 1;
    const sp_real_t *restrict k = plant->coeff;
    if (plant->method == sp_method_component) {
        const sp_real_t *kc = k + 10 * n;
        outputs(plant, kc, x, u, y);
        angle_outputs(plant, x, y);
        if (plant->angles) {
            component_angles(plant, kc + 2 * n, x, u, y);
        }
        /* Every component sees its neighbours' outputs at the start of the step. */
        sp_real_t wp = u[n];
        for (int i = 0; i < n; ++i) {
            const sp_real_t *c = k + 10 * i;
            const sp_real_t mn = i + 1 < n ? y[n + i + 1] : (sp_real_t)0;
            const int t = plant->twist[i];
            const sp_real_t w = x[i];
            const sp_real_t ph = x[t];
            x[i] = w + (c[0] * w + c[1] * ph + c[2] * wp + c[3] * mn + c[4] * u[i]);
            x[t] = ph + (c[5] * w + c[6] * ph + c[7] * wp + c[8] * mn + c[9] * u[i]);
            wp = w;
        }
        return;
    }
    const sp_real_t *restrict g = k;
    outputs(plant, g + nx * (nx + nu), x, u, y);
    angle_outputs(plant, x, y);
    if (plant->angles) {
        dense_angles(g + nx * (nx + nu) + 2 * n, x, u, n, nx, nu);
    }
    /* The common short chains get the same arithmetic with nx known at compile time, so
     * the increment stays in registers; the summation order is the same everywhere. */
    switch (nx) {
    case 1: increment(g, x, u, 1, nu); break;
    case 2: increment(g, x, u, 2, nu); break;
    case 3: increment(g, x, u, 3, nu); break;
    case 4: increment(g, x, u, 4, nu); break;
    default: increment(g, x, u, nx, nu); break;
    }
}

int sp_plant_angle(const sp_plant_t *plant, const sp_real_t *x, int mass, long *turns,
                   double *fraction)
{
    if (plant == NULL || x == NULL || turns == NULL || fraction == NULL || !plant->angles ||
        mass < 1 || mass > plant->n_masses) {
        return SP_ERR_ARGUMENT;
    }
    const int n = plant->n_masses;
    const double count = (double)x[SP_X_TURNS(n, mass)];
    const double frac = (double)x[SP_X_FRACTION(n, mass)];
    /* LONG_MAX + 1 is a power of two, exact in double, unlike LONG_MAX itself. */
    const double limit = -(double)LONG_MIN;
    if (!(fabs(frac) < 1.0) || !(count >= -limit && count < limit)) {
        return SP_ERR_NUMERIC;
    }
    *turns = (long)count;
    *fraction = frac;
    return SP_OK;
}
