/* Compiled once per real-number variant: GEN_DISCRETISE is the function's name. Going
 * through the variant's own sp_plant_init (rather than rounding double coefficients here)
 * makes the header hold exactly what a firmware discretising at start-up would store. */
#include <stdlib.h>

#include "discretise.h"

int GEN_DISCRETISE(const sp_chain_t *chain, double step_s, sp_method_t method,
                   gen_plant_t *out, sp_diag_t *diag)
{
    const int n = chain->n_masses;
    if (n < 1 || n > SP_MAX_MASSES) {
        return SP_ERR_COUNT;
    }
    const size_t coeff_len = (size_t)SP_COEFF_LEN(n);
    const size_t work_len = (size_t)SP_WORK_LEN(n);
    sp_real_t *storage = calloc(coeff_len, sizeof *storage);
    double *work = calloc(work_len, sizeof *work);
    int status = SP_ERR_STORAGE;
    if (storage != NULL && work != NULL) {
        sp_plant_t plant;
        /* Generated tables are dense: the firmware kernels (SP_MAX_MASSES 8) have no
         * banded path, and the header's layout is the dense one. */
        status = sp_plant_init_kernel(&plant, chain, step_s, method, sp_kernel_dense, storage,
                                      coeff_len, work, work_len, diag);
        if (status >= 0) {
            out->init_status = status;
            out->n_masses = plant.n_masses;
            out->n_states = plant.n_states;
            out->method = plant.method;
            out->angles = plant.angles;
            out->step_s = plant.step_s;
            out->geared = plant.geared;
            for (int i = 0; i < SP_MAX_MASSES; ++i) {
                out->twist[i] = i < n ? plant.twist[i] : 0;
                out->parent[i] = i < n ? plant.parent[i] : 0;
            }
            out->n_coeff = sp_plant_coeff_used(&plant);
            for (size_t i = 0; i < out->n_coeff; ++i) {
                out->coeff[i] = (double)storage[i];
            }
            out->pole_status = sp_plant_check_poles(&plant, &out->pole_excess, work, work_len);
            status = out->pole_status != SP_OK ? out->pole_status : out->init_status;
        }
    }
    free(work);
    free(storage);
    return status;
}
