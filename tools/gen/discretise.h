/// sixpole-gen's view of a discretised plant: the coefficients exactly as one real-number
/// variant of the library stores them, widened to double (exact for both variants), so
/// one writer prints either.
#ifndef SIXPOLE_GEN_DISCRETISE_H
#define SIXPOLE_GEN_DISCRETISE_H

#include <stddef.h>

#include "sixpole/sixpole.h"

typedef struct {
    int n_masses;
    int n_states;
    sp_method_t method;
    int angles;            ///< the plant integrates the angles (sp_chain_t.angles)
    double step_s;
    unsigned char twist[SP_MAX_MASSES];
    int geared;            ///< sp_plant_t.geared: gears or parents (a tree)
    unsigned char parent[SP_MAX_MASSES];   ///< sp_plant_t.parent
    size_t n_coeff;        ///< sp_plant_coeff_used of the plant
    double *coeff;         ///< n_coeff values, owned by the caller (SP_COEFF_LEN(n) slots)
    int init_status;       ///< what sp_plant_init returned (SP_OK or SP_WARN_POLES)
    int pole_status;       ///< what sp_plant_check_poles returned on the stored plant
    double pole_excess;    ///< largest |lambda| - 1 of the stored step matrix
} gen_plant_t;

/// Discretises with the double variant (gen_discretise_double) or the float variant
/// (gen_discretise_float): sp_plant_init, then sp_plant_check_poles on what it stored.
/// out->coeff must hold SP_COEFF_LEN(chain->n_masses) doubles. Returns SP_OK,
/// SP_WARN_POLES when the pole check fails (in either variant, whatever sp_plant_init
/// said), the negative status of sp_plant_init or of the check (diag names the fault),
/// or SP_ERR_STORAGE when the working memory cannot be allocated.
int gen_discretise_double(const sp_chain_t *chain, double step_s, sp_method_t method,
                          gen_plant_t *out, sp_diag_t *diag);
int gen_discretise_float(const sp_chain_t *chain, double step_s, sp_method_t method,
                         gen_plant_t *out, sp_diag_t *diag);

#endif
