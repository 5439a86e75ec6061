#include <stddef.h>

#include "sixpole/sixpole.h"

static void set_diag(sp_diag_t *diag, int mass, sp_param_t param)
{
    if (diag != NULL) {
        diag->mass = mass;
        diag->param = param;
    }
}

int sp_chain_validate(const sp_chain_t *chain, sp_diag_t *diag)
{
    set_diag(diag, 0, sp_param_none);
    if (chain == NULL) {
        return SP_ERR_ARGUMENT;
    }
    if (chain->n_masses < 1 || chain->n_masses > SP_MAX_MASSES) {
        set_diag(diag, 0, sp_param_count);
        return SP_ERR_COUNT;
    }
    if (chain->components == NULL || (chain->angles != 0 && chain->angles != 1)) {
        return SP_ERR_ARGUMENT;
    }
    for (int i = 0; i < chain->n_masses; ++i) {
        sp_diag_t d = {i + 1, sp_param_none};
        const int status = sp_component_validate(&chain->components[i], &d);
        if (status != SP_OK) {
            set_diag(diag, i + 1, d.param);
            return status;
        }
    }
    return SP_OK;
}

int sp_chain_states(const sp_chain_t *chain)
{
    int nx = chain->n_masses;
    for (int i = 0; i < chain->n_masses; ++i) {
        if (chain->components[i].stiffness_nm_rad > 0.0) {
            ++nx;
        }
    }
    return nx;
}

int sp_chain_model(const sp_chain_t *chain, double *a, double *b, sp_diag_t *diag)
{
    const int status = sp_chain_validate(chain, diag);
    if (status != SP_OK) {
        return status;
    }
    if (a == NULL || b == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const int n = chain->n_masses;
    const int nx = sp_chain_states(chain);
    const size_t ux = (size_t)nx;
    const size_t uu = (size_t)SP_NU(n);
    for (size_t i = 0; i < ux * ux; ++i) {
        a[i] = 0.0;
    }
    for (size_t i = 0; i < ux * uu; ++i) {
        b[i] = 0.0;
    }
    const sp_component_t *k = chain->components;
    const size_t w0 = (size_t)SP_U_W0(n);
    size_t twist = (size_t)n;
    for (int i = 0; i < n; ++i) {
        const size_t wi = (size_t)i;
        const double inv = 1.0 / k[i].inertia_kg_m2;
        /* Shaft i acts on mass i with +M_i; shaft i+1 with -M_{i+1}. */
        a[wi * ux + wi] -= (k[i].damping_nms_rad + k[i].friction_nms_rad) * inv;
        if (i == 0) {
            b[wi * uu + w0] += k[i].damping_nms_rad * inv;
        } else {
            a[wi * ux + wi - 1] += k[i].damping_nms_rad * inv;
        }
        if (i + 1 < n) {
            a[wi * ux + wi] -= k[i + 1].damping_nms_rad * inv;
            a[wi * ux + wi + 1] += k[i + 1].damping_nms_rad * inv;
        }
        b[wi * uu + wi] = inv;
        if (k[i].stiffness_nm_rad > 0.0) {
            a[wi * ux + twist] += k[i].stiffness_nm_rad * inv;
            if (i > 0) {
                /* The same twist resists the previous mass. */
                a[(wi - 1) * ux + twist] -= k[i].stiffness_nm_rad / k[i - 1].inertia_kg_m2;
                a[twist * ux + wi - 1] = 1.0;
            } else {
                b[twist * uu + w0] = 1.0;
            }
            a[twist * ux + wi] = -1.0;
            ++twist;
        }
    }
    return nx;
}
