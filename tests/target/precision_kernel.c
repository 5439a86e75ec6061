/* One variant's side of the precision tests: PK_NAME is pk_double or pk_float. */
#include <math.h>

#include "precision.h"

static sp_real_t pk_coeff[SP_COEFF_LEN(PK_MAX_MASSES)];
static double pk_work[SP_WORK_LEN(PK_MAX_MASSES)];

/* Stored energy in double from the state: kinetic plus elastic. */
static double energy(const sp_plant_t *p, const sp_chain_t *chain, const sp_real_t *x)
{
    double e = 0.0;
    for (int i = 0; i < p->n_masses; ++i) {
        const sp_component_t *k = &chain->components[i];
        const double w = (double)x[i];
        const double phi = (double)x[p->twist[i]];
        e += 0.5 * k->inertia_kg_m2 * w * w + 0.5 * k->stiffness_nm_rad * phi * phi;
    }
    return e;
}

int PK_NAME(const sp_chain_t *chain, double step_s, const double *w0, const double *phi0,
            long steps, int n_blocks, pk_trace_t *trace)
{
    const int n = chain->n_masses;
    if (n < 1 || n > PK_MAX_MASSES || n_blocks < 1 || n_blocks > PK_MAX_BLOCKS) {
        return -1;
    }
    sp_plant_t plant;
    trace->init_status = sp_plant_init(&plant, chain, step_s, sp_method_zoh, pk_coeff,
                                       SP_COEFF_LEN(PK_MAX_MASSES), pk_work,
                                       SP_WORK_LEN(PK_MAX_MASSES), NULL);
    if (trace->init_status < 0) {
        return -1;
    }
    trace->pole_status = sp_plant_check_poles(&plant, &trace->excess, pk_work,
                                              SP_WORK_LEN(PK_MAX_MASSES));
    sp_real_t x[SP_STATE_LEN(PK_MAX_MASSES)];
    sp_real_t u[SP_NU(PK_MAX_MASSES)];
    sp_real_t y[SP_NY(PK_MAX_MASSES)];
    sp_state_zero(&plant, x);
    for (int i = 0; i < SP_NU(n); ++i) {
        u[i] = (sp_real_t)0;
    }
    for (int i = 0; i < n; ++i) {
        x[i] = (sp_real_t)w0[i];
        if (plant.twist[i] < plant.n_states) {
            x[plant.twist[i]] = (sp_real_t)phi0[i];
        }
    }
    trace->n_blocks = n_blocks;
    trace->energy[0] = energy(&plant, chain, x);
    const long per_block = steps / n_blocks;
    for (int b = 0; b < n_blocks; ++b) {
        double peak = 0.0;
        for (long k = 0; k < per_block; ++k) {
            sp_step(&plant, x, u, y);
            const double mc = fabs((double)y[SP_Y_ELASTIC(n, n)]);
            peak = mc > peak ? mc : peak;
        }
        trace->amplitude[b] = peak;
        trace->energy[b + 1] = energy(&plant, chain, x);
    }
    return 0;
}
