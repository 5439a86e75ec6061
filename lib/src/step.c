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
static void outputs(const sp_plant_t *p, const sp_real_t *kc, const sp_real_t *x,
                    const sp_real_t *u, sp_real_t *y)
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

void sp_step(const sp_plant_t *plant, sp_real_t *x, const sp_real_t *u, sp_real_t *y)
{
    const int n = plant->n_masses;
    const int nx = plant->n_states;
    const int nu = n + 1;
    const sp_real_t *k = plant->coeff;
    if (plant->method == sp_method_component) {
        const sp_real_t *kc = k + 10 * n;
        outputs(plant, kc, x, u, y);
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
    /* Column-major [E F]. Long chains: each column scales one state or input into every
     * row, independent multiply-adds that vectorise. Short chains: one accumulator per
     * row, where vector set-up would cost more than the arithmetic. */
    const sp_real_t *g = k;
    const int nc = nx + nu;
    outputs(plant, g + nx * nc, x, u, y);
    sp_real_t dx[SP_NX_MAX(SP_MAX_MASSES)];
    if (nx < 8) {
        for (int r = 0; r < nx; ++r) {
            sp_real_t acc = (sp_real_t)0;
            for (int c = 0; c < nx; ++c) {
                acc += g[c * nx + r] * x[c];
            }
            for (int c = 0; c < nu; ++c) {
                acc += g[(nx + c) * nx + r] * u[c];
            }
            dx[r] = acc;
        }
    } else {
        for (int r = 0; r < nx; ++r) {
            dx[r] = (sp_real_t)0;
        }
        for (int c = 0; c < nx; ++c, g += nx) {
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
    }
    for (int r = 0; r < nx; ++r) {
        x[r] += dx[r];
    }
}
