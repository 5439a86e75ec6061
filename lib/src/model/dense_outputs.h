/* The dense step's outputs y = [w, M, Mc, angles] at the start of the step, shared by
 * step.c and the levels' dense kernels (dense_kernel.h), which compile them without
 * contraction (-ffp-contract=off), so every level forms them with the same roundings. */
#ifndef SP_DENSE_OUTPUTS_H
#define SP_DENSE_OUTPUTS_H

#include "internal.h"

/* y = [w, M, Mc] from the state at the start of the step and the input's w_0; the
 * angles 0 (a plant with angles overwrites them). Zeroed here rather than in a loop of
 * their own, which compilers turn into a call to memset on every step. n is the plant's
 * n_masses; forced inline, so that a caller that knows it gets the loop unrolled. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void outputs(const sp_plant_t *restrict p, const sp_real_t *restrict kc,
                           const sp_real_t *restrict x, const sp_real_t *restrict u,
                           sp_real_t *restrict y, const int n)
{
    sp_real_t wp = u[n];
    for (int i = 0; i < n; ++i) {
        const sp_real_t w = x[i];
        const sp_real_t mc = kc[i] * x[p->twist[i]];
        y[i] = w;
        y[2 * n + i] = mc;
        y[n + i] = mc + kc[n + i] * (wp - w);
        y[SP_Y_ANGLE(n, i + 1)] = (sp_real_t)0;
        wp = w;
    }
}

/* outputs for a chain whose first mass is free and whose other shafts are all elastic:
 * the twists of shafts 1 .. n - 1 are slots n .. 2 n - 2 in order (kc[0] = 0 multiplies
 * the zero slot nx = 2 n - 1, as in outputs). The same arithmetic, with each mass's
 * neighbour read from x rather than carried from the previous iteration, so that with n
 * known the masses vectorise. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void outputs_free(const sp_real_t *restrict kc, const sp_real_t *restrict x,
                                const sp_real_t *restrict u, sp_real_t *restrict y,
                                const int n)
{
    const sp_real_t mc0 = kc[0] * x[2 * n - 1];
    y[0] = x[0];
    y[2 * n] = mc0;
    y[n] = mc0 + kc[n] * (u[n] - x[0]);
    for (int i = 1; i < n; ++i) {
        const sp_real_t w = x[i];
        const sp_real_t mc = kc[i] * x[n + i - 1];
        y[i] = w;
        y[2 * n + i] = mc;
        y[n + i] = mc + kc[n + i] * (x[i - 1] - w);
    }
    for (int i = 0; i < n; ++i) {
        y[SP_Y_ANGLE(n, i + 1)] = (sp_real_t)0;
    }
}

#endif
