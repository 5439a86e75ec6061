/* The angles of the masses: their increments over a step, the renormalisation that keeps
 * whole turns apart from the fraction, the angle outputs, and sp_plant_angle. Out of
 * step.c's translation unit so that a plant without angles steps through exactly the code
 * it had before (one predictable branch more), and the angle code is not inlined into it. */
#include <limits.h>
#include <stddef.h>

#include "internal.h"

/* Conversions saturate on the M4 and not everywhere else; this bound keeps them defined
 * (and a NaN angle from a diverged run goes to it) without a branch. */
#define SP_TURN_BOUND ((sp_real_t)1073741824.0)

#define SP_TWO_PI 6.283185307179586477  /* radians in a turn */

/* Writes theta_i = 2 pi (turns + fraction) at the start of the step to *theta, then adds
 * the increment d (turns) to the fraction and moves its whole turns to the count by a
 * truncating conversion: no branch on data, and the fraction stays below one turn, so its
 * resolution is the same after 10^6 turns as at the start. f - whole is exact (the
 * fraction part of a binary float is representable). */
static inline void advance(sp_real_t *restrict frac, sp_real_t *restrict turns, sp_real_t d,
                           sp_real_t *restrict theta)
{
    *theta = (sp_real_t)SP_TWO_PI * (*turns + *frac);
    const sp_real_t f = *frac + d;
    const sp_real_t below = f < SP_TURN_BOUND ? f : SP_TURN_BOUND;
    const sp_real_t bounded = below > -SP_TURN_BOUND ? below : -SP_TURN_BOUND;
    const sp_real_t whole = (sp_real_t)(long)bounded;
    *turns += whole;
    *frac = f - whole;
}

void sp_angle_advance(sp_real_t *frac, sp_real_t *turns, sp_real_t d, sp_real_t *theta)
{
    advance(frac, turns, d, theta);
}

/* One mass at a time, a dot product along its row of [G H] (stride n): short loops keep
 * the code small on a microcontroller, where the chains are short anyway. */
void sp_angle_dense(const sp_plant_t *restrict p, const sp_real_t *restrict h,
                    sp_real_t *restrict x, const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int n = p->n_masses;
    const int nx = p->n_states;
    const int nu = n + 1 + 2 * p->n_lags;
    for (int r = 0; r < n; ++r) {
        const sp_real_t *restrict g = h + r;
        sp_real_t d = g[0] * x[0];
        for (int c = 1; c < nx; ++c) {
            d += g[c * n] * x[c];
        }
        g += nx * n;
        for (int c = 0; c < nu; ++c) {
            d += g[c * n] * u[c];
        }
        advance(x + SP_X_FRACTION(n, r + 1), x + SP_X_TURNS(n, r + 1), d, y + SP_Y_ANGLE(n, r + 1));
    }
}

/* Mass i's row of angle coefficients applied to the signals its speed sees, all at the start of the
 * step: y holds this step's moments, and the angles sit after every speed and twist. */
void sp_angle_component(const sp_plant_t *restrict p, const sp_real_t *restrict ka,
                        sp_real_t *restrict x, const sp_real_t *restrict u,
                        sp_real_t *restrict y)
{
    const int n = p->n_masses;
    sp_real_t wp = u[n];
    for (int i = 0; i < n; ++i, ka += SP_COMPONENT_ANGLE_COEFFS) {
        const sp_real_t mn = i + 1 < n ? y[n + i + 1] : (sp_real_t)0;
        const sp_real_t w = x[i];
        const sp_real_t d = ka[SP_KC_W] * w + ka[SP_KC_PHI] * x[p->twist[i]] +
                            ka[SP_KC_W_PREV] * wp + ka[SP_KC_M_NEXT] * mn + ka[SP_KC_TAU] * u[i];
        advance(x + SP_X_FRACTION(n, i + 1), x + SP_X_TURNS(n, i + 1), d, y + SP_Y_ANGLE(n, i + 1));
        wp = w;
    }
}

sp_status_t sp_plant_angle(const sp_plant_t *plant, const sp_real_t *x, int mass, long *turns,
                           double *fraction)
{
    if (plant == NULL || x == NULL || turns == NULL || fraction == NULL || !plant->angles ||
        mass < 1 || mass > plant->n_masses) {
        return SP_ERR_ARGUMENT;
    }
    const int n = plant->n_masses;
    const sp_real_t count = x[SP_X_TURNS(n, mass)];
    const sp_real_t frac = x[SP_X_FRACTION(n, mass)];
    /* -LONG_MIN = LONG_MAX + 1 is a power of two, exact in sp_real_t, unlike LONG_MAX;
     * the checks stay in sp_real_t (no double arithmetic on a float-only FPU). */
    const sp_real_t limit = -(sp_real_t)LONG_MIN;
    if (!(frac < (sp_real_t)1 && frac > (sp_real_t)-1) || !(count >= -limit && count < limit)) {
        return SP_ERR_NUMERIC;
    }
    *turns = (long)count;
    *fraction = (double)frac;
    return SP_OK;
}
