#include "kernel.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fast_float.h"

#if SP_REAL_IS_FLOAT
#define PYK(name) pyk_##name##_float
typedef pyk_float_t pyk_t;
#else
#define PYK(name) pyk_##name##_double
typedef pyk_double_t pyk_t;
#endif

/* The plant and its coefficients, these on a cache line's boundary as a static array of
 * sixpole-sim's is: the kernel's column loops then load them as it does. */
#define PYK_ALIGN 64u
#if SP_REAL_IS_FLOAT
struct pyk_float {
#else
struct pyk_double {
#endif
    sp_plant_t plant;
    void *block;
    sp_real_t *coeff;
};

/* sixpole-sim's SIM_DENSE_MAX: beyond, the dense kernel's SP_COEFF_LEN and SP_WORK_LEN
 * grow to gigabytes, and sixpole-sim gives a plant room for the banded kernel only. */
#define PYK_DENSE_MAX 128

/* The plant with room for the banded kernel and, when dense_room is set, for the dense
 * one too; NULL with *status SP_ERR_STORAGE when memory ran out or the plant needs room
 * it was not given. */
static pyk_t *init_with(const sp_chain_t *chain, double step_s, int method, int isa,
                        int dense_room, int *status, sp_diag_t *diag)
{
    const int n = chain->n_masses;
    size_t len = (size_t)SP_BAND_COEFF_LEN(n);
    size_t work_len = (size_t)SP_BAND_WORK_LEN(n);
    if (dense_room) {
        len = len > (size_t)SP_COEFF_LEN(n) ? len : (size_t)SP_COEFF_LEN(n);
        work_len = work_len > (size_t)SP_WORK_LEN(n) ? work_len : (size_t)SP_WORK_LEN(n);
    }
    pyk_t *k = malloc(sizeof *k);
    void *block = malloc(len * sizeof(sp_real_t) + PYK_ALIGN);
    double *work = malloc(work_len * sizeof *work);
    if (k == NULL || block == NULL || work == NULL) {
        free(k);
        free(block);
        free(work);
        *status = SP_ERR_STORAGE;
        return NULL;
    }
    const uintptr_t at = (uintptr_t)block;
    k->block = block;
    k->coeff = (sp_real_t *)(void *)(at + (PYK_ALIGN - at % PYK_ALIGN) % PYK_ALIGN);
    sp_plant_options_t options = SP_PLANT_OPTIONS_DEFAULT;
    options.isa_limit = (sp_isa_t)isa;
    *status = sp_plant_init_options(&k->plant, chain, step_s, (sp_method_t)method, &options,
                                    k->coeff, len, work, work_len, diag);
    free(work);
    if (*status < 0) {
        free(block);
        free(k);
        return NULL;
    }
    return k;
}

pyk_t *PYK(new)(const sp_component_t *components, int n, int angles, double step_s,
                int method, int isa, int *status, sp_diag_t *diag)
{
    diag->mass = 0;
    diag->param = sp_param_none;
    if (n < 1 || n > SP_MAX_MASSES) {
        *status = SP_ERR_COUNT;
        diag->param = sp_param_count;
        return NULL;
    }
    /* The room sixpole-sim gives (so that sp_plant_init chooses the kernel it does and the
     * run is its run, bit for bit): the banded kernel's, and up to PYK_DENSE_MAX masses
     * the dense one's as well. With the dense room alone, chains from SP_BAND_MIN_MASSES
     * up to about 40 masses (where SP_WORK_LEN overtakes SP_BAND_WORK_LEN) stepped dense:
     * ten times the banded step at 32 masses. A longer plant that the banded kernel
     * refuses (a tree no order makes banded, a dense-only method) gets the dense room. */
    const sp_chain_t chain = {components, n, angles};
    pyk_t *k = init_with(&chain, step_s, method, isa, n <= PYK_DENSE_MAX, status, diag);
    if (k == NULL && *status == SP_ERR_STORAGE && n > PYK_DENSE_MAX) {
        diag->mass = 0;
        diag->param = sp_param_none;
        k = init_with(&chain, step_s, method, isa, 1, status, diag);
    }
    return k;
}

void PYK(free)(pyk_t *k)
{
    free(k->block);
    free(k);
}

const char *PYK(isa)(const pyk_t *k)
{
    return sp_plant_isa_str(&k->plant);
}

const char *PYK(kernel)(const pyk_t *k)
{
    return sp_plant_kernel_str(&k->plant);
}

int PYK(states)(const pyk_t *k)
{
    return k->plant.n_states;
}

void PYK(zero)(const pyk_t *k, void *x)
{
    sp_state_zero(&k->plant, (sp_real_t *)x);
}

void PYK(step)(const pyk_t *k, void *x, const double *u, double *y, int count)
{
    const int nu = SP_NU(k->plant.n_masses);
    sp_real_t ur[SP_NU(SP_MAX_MASSES)];
    sp_real_t yr[SP_NY(SP_MAX_MASSES)];
    /* The conversions too, as in a run: flush-to-zero also rounds a subnormal input. */
    const unsigned csr = fast_float_begin();
    for (int j = 0; j < nu; ++j) {
        ur[j] = (sp_real_t)u[j];
    }
    sp_step(&k->plant, (sp_real_t *)x, ur, yr);
    for (int j = 0; j < count; ++j) {
        y[j] = (double)yr[j];
    }
    fast_float_end(csr);
}

/* Input row `row` into u: the torques of row `row` of tau (the last row beyond them) and
 * w_0 likewise; without rows, u keeps its zeros. */
static void read_inputs(sp_real_t *u, int n, const double *tau, long rows, const double *w0,
                        long w0_rows, long row)
{
    if (rows > 0) {
        const double *in = tau + (row < rows ? row : rows - 1) * n;
        for (int j = 0; j < n; ++j) {
            u[j] = (sp_real_t)in[j];
        }
    }
    if (w0_rows > 0) {
        u[n] = (sp_real_t)w0[row < w0_rows ? row : w0_rows - 1];
    }
}

void PYK(run)(const pyk_t *k, void *x, const double *tau, long rows, const double *w0,
              long w0_rows, long steps, double *out, int count, double *t, long long k0)
{
    const sp_plant_t *p = &k->plant;
    const double step_s = p->step_s;
    const int n = p->n_masses;
    const int nu = SP_NU(n);
    sp_real_t *state = x;
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    sp_real_t last[SP_STATE_LEN(SP_MAX_MASSES)];
    for (int j = 0; j < nu; ++j) {
        u[j] = (sp_real_t)0;
    }
    const unsigned csr = fast_float_begin();
    for (long row = 0; row < steps; ++row) {
        read_inputs(u, n, tau, rows, w0, w0_rows, row);
        double *o = out + row * count;
#if SP_REAL_IS_FLOAT
        sp_step(p, state, u, y);
        for (int j = 0; j < count; ++j) {
            o[j] = (double)y[j];
        }
#else
        /* Double steps straight into the output row, the copy saved (0.88 of the time at
         * two masses): the SP_NY(n) values of a row without angles reach n values into
         * the next row, which the next step overwrites (the last row's too, below). */
        sp_step(p, state, u, o);
#endif
    }
    /* The last row is the outputs at t = steps T, from a copy: the state stays there. */
    read_inputs(u, n, tau, rows, w0, w0_rows, steps);
    memcpy(last, state, (size_t)SP_STATE_LEN(n) * sizeof last[0]);
    sp_step(p, last, u, y);
    double *o = out + steps * count;
    for (int j = 0; j < count; ++j) {
        o[j] = (double)y[j];
    }
    fast_float_end(csr);
    /* The times in one pass that vectorises, rather than numpy's two over fresh arrays
     * (about a nanosecond a step at one mass). The count in double is exact below 2^53
     * steps, so each value is (double)(k0 + row), as numpy converts it. */
    double count_d = (double)k0;
    for (long row = 0; row <= steps; ++row) {
        t[row] = count_d * step_s;
        count_d += 1.0;
    }
}

int PYK(discrete)(const pyk_t *k, double *ad, double *bd)
{
    return sp_plant_discrete(&k->plant, ad, bd);
}

void PYK(output_map)(const pyk_t *k, double *c, double *d)
{
    const sp_plant_t *p = &k->plant;
    const int n = p->n_masses;
    const int nx = p->n_states;
    const int nu = SP_NU(n);
    const int ny = 3 * n;
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    /* Column j of [C D] is the output for the j-th unit vector of [x; u]. */
    for (int j = 0; j < nx + nu; ++j) {
        sp_state_zero(p, x);
        for (int i = 0; i < nu; ++i) {
            u[i] = (sp_real_t)0;
        }
        if (j < nx) {
            x[j] = (sp_real_t)1;
        } else {
            u[j - nx] = (sp_real_t)1;
        }
        sp_step(p, x, u, y);
        for (int r = 0; r < ny; ++r) {
            if (j < nx) {
                c[r * nx + j] = (double)y[r];
            } else {
                d[r * nu + (j - nx)] = (double)y[r];
            }
        }
    }
}

int PYK(angle)(const pyk_t *k, const void *x, int mass, long *turns, double *fraction)
{
    return sp_plant_angle(&k->plant, (const sp_real_t *)x, mass, turns, fraction);
}
