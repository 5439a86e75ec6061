#include <math.h>
#include <stddef.h>

#include "sixpole/sixpole.h"

static void set_diag(sp_diag_t *diag, int mass, sp_param_t param)
{
    if (diag != NULL) {
        diag->mass = mass;
        diag->param = param;
    }
}

sp_status_t sp_chain_validate(const sp_chain_t *chain, sp_diag_t *diag)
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
        /* A parent listed before its child is what makes the graph a tree. */
        const int parent = chain->components[i].parent;
        if (parent < 0 || parent > i) {
            set_diag(diag, i + 1, sp_param_parent);
            return SP_ERR_PARAMETER;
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

/* Index of the mass driving shaft i (0-based; -1 for the speed source) and the factor
 * 1 / r_i its speed has at the shaft's driving end. A chain without gears gets exactly
 * 1.0, so every product below is the same bits as without the factor. */
static int parent_of(const sp_component_t *k, int i)
{
    return k[i].parent > 0 ? k[i].parent - 1 : i - 1;
}

static double speed_factor(const sp_component_t *k)
{
    return fabs(k->gear_ratio) > 0.0 ? 1.0 / k->gear_ratio : 1.0;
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
    /* Shaft by shaft: shaft i acts on mass i with +M_i and on its parent p with -g_i M_i,
     * where M_i = c_i phi_i + b_i (g_i w_p - w_i). A parent is listed before its
     * children, so its own terms are in place before theirs are added, in the order a
     * straight chain has always used. */
    for (int i = 0; i < n; ++i) {
        const size_t wi = (size_t)i;
        const double inv = 1.0 / k[i].inertia_kg_m2;
        const double g = speed_factor(&k[i]);
        const int parent = parent_of(k, i);
        a[wi * ux + wi] -= (k[i].damping_nms_rad + k[i].friction_nms_rad) * inv;
        if (parent < 0) {
            b[wi * uu + w0] += k[i].damping_nms_rad * g * inv;
        } else {
            const size_t wp = (size_t)parent;
            const double inv_p = 1.0 / k[parent].inertia_kg_m2;
            a[wi * ux + wp] += k[i].damping_nms_rad * g * inv;
            a[wp * ux + wp] -= k[i].damping_nms_rad * g * g * inv_p;
            a[wp * ux + wi] += k[i].damping_nms_rad * g * inv_p;
        }
        b[wi * uu + wi] = inv;
        if (k[i].stiffness_nm_rad > 0.0) {
            a[wi * ux + twist] += k[i].stiffness_nm_rad * inv;
            if (parent >= 0) {
                const size_t wp = (size_t)parent;
                /* The same twist resists the parent, through the gear. */
                a[wp * ux + twist] -= k[i].stiffness_nm_rad * g / k[parent].inertia_kg_m2;
                a[twist * ux + wp] = g;
            } else {
                b[twist * uu + w0] = g;
            }
            a[twist * ux + wi] = -1.0;
            ++twist;
        }
    }
    return nx;
}
