#include <float.h>
#include <math.h>
#include <stddef.h>

#include "internal.h"

#define SP_TURNS_PER_RAD 0.15915494309189533577

static void set_diag(sp_diag_t *diag, int mass, sp_param_t param)
{
    if (diag != NULL) {
        diag->mass = mass;
        diag->param = param;
    }
}

static size_t out_offset(const sp_plant_t *p)
{
    const size_t nx = (size_t)p->n_states;
    const size_t n = (size_t)p->n_masses;
    if (p->method == sp_method_component) {
        return SP_COMPONENT_COEFFS * n;
    }
#if SP_HAS_BAND
    if (p->kernel == sp_kernel_banded) {
        return sp_band_coeffs(p);
    }
#endif
    return nx * (nx + n + 1 + 2 * (size_t)p->n_lags);
}

/* The output map holds c and b, and the gear factors of a geared plant. */
static size_t out_coeffs(const sp_plant_t *p)
{
    return (p->geared ? SP_OUT_GEARED : SP_OUT_CHAIN) * (size_t)p->n_masses;
}

/* The angle block follows the output map. */
static size_t angle_offset(const sp_plant_t *p)
{
    return out_offset(p) + out_coeffs(p);
}

static size_t angle_coeffs(const sp_plant_t *p)
{
    const size_t n = (size_t)p->n_masses;
#if SP_HAS_BAND
    if (p->kernel == sp_kernel_banded) {
        /* No angles; the banded kernel's own values of the chain take their place. */
        return SP_BAND_EXTRAS(n);
    }
#endif
    if (!p->angles) {
        return 0;
    }
    if (p->method == sp_method_component) {
        return SP_COMPONENT_ANGLE_COEFFS * n;
    }
    return n * ((size_t)p->n_states + n + 1 + 2 * (size_t)p->n_lags);
}

size_t sp_plant_coeff_used(const sp_plant_t *plant)
{
    return angle_offset(plant) + angle_coeffs(plant);
}

/* 1 / r of component i, exactly 1.0 without a gear (and beyond the last mass, where
 * M_{n+1} = 0), so an ungeared chain's products are the same bits as without it. */
static double speed_factor(const sp_chain_t *chain, int i)
{
    if (i >= chain->n_masses) {
        return 1.0;
    }
    const double r = chain->components[i].gear_ratio;
    return fabs(r) > 0.0 ? 1.0 / r : 1.0;
}

/* The paper's component-wise scheme: each component sees its neighbours' w_{i-1} and
 * M_{i+1} as inputs held over the step, so only its own two states are discretised. With
 * gears the inputs stay the neighbours' own signals (the kernel needs no change): the
 * factors g_i on w_{i-1} and g_{i+1} on M_{i+1} are folded into the local input columns. */
static int discretise_components(const sp_chain_t *chain, double step_s, double *coeff,
                                 double *work)
{
    enum { nl = 5 };
    double *z = work;
    double *f = work + nl * nl;
    double *w = work + 2 * nl * nl;
    for (int i = 0; i < chain->n_masses; ++i) {
        const sp_component_t *k = &chain->components[i];
        const double inv = 1.0 / k->inertia_kg_m2;
        /* Local states (w_i, phi_i), inputs (w_{i-1}, M_{i+1}, tau_i). */
        const double a[2][2] = {{-(k->damping_nms_rad + k->friction_nms_rad) * inv,
                                 k->stiffness_nm_rad * inv},
                                {-1.0, 0.0}};
        const double b[2][3] = {{k->damping_nms_rad * inv, -inv, inv}, {1.0, 0.0, 0.0}};
        const double gear[SP_KC_INPUTS] = {speed_factor(chain, i), speed_factor(chain, i + 1),
                                           1.0};
        for (int r = 0; r < nl * nl; ++r) {
            z[r] = 0.0;
        }
        for (int r = 0; r < 2; ++r) {
            for (int c = 0; c < 2; ++c) {
                z[r * nl + c] = a[r][c] * step_s;
            }
            for (int c = 0; c < SP_KC_INPUTS; ++c) {
                z[r * nl + SP_KC_W_PREV + c] = b[r][c] * gear[c] * step_s;
            }
        }
        const int status = sp_expm_minus_identity(nl, z, f, w, (size_t)SP_EXPM_WORK_LEN(nl));
        if (status != SP_OK) {
            return status;
        }
        double *dst = coeff + SP_COMPONENT_COEFFS * i;
        for (int c = 0; c < SP_KC_ROW; ++c) {
            dst[c] = f[c];
            dst[SP_KC_ROW + c] = f[nl + c];
        }
        if (!(k->stiffness_nm_rad > 0.0)) {
            /* No twist state: its row and its column stay out of the scheme. */
            dst[SP_KC_PHI] = 0.0;
            for (int c = SP_KC_ROW; c < SP_COMPONENT_COEFFS; ++c) {
                dst[c] = 0.0;
            }
        }
    }
    return SP_OK;
}

/* The component's angle over the step under the scheme's own rule: theta_i is a third
 * local state (theta_i' = w_i) of the component's exponential, its neighbours held. Its
 * speed and twist rows are taken from the two-state exponential above, so turning angles
 * on leaves them bit for bit as they were. */
static int discretise_component_angles(const sp_chain_t *chain, double step_s, double *angle,
                                       double *work)
{
    /* theta_i is the third state, so the inputs start one column later. */
    enum { nl = 6, in = 3 };
    double *z = work;
    double *f = work + nl * nl;
    double *w = work + 2 * nl * nl;
    for (int i = 0; i < chain->n_masses; ++i) {
        const sp_component_t *k = &chain->components[i];
        const double inv = 1.0 / k->inertia_kg_m2;
        /* Local states (w_i, phi_i, theta_i), inputs (w_{i-1}, M_{i+1}, tau_i). */
        for (int r = 0; r < nl * nl; ++r) {
            z[r] = 0.0;
        }
        const double g = speed_factor(chain, i);
        const double g_next = speed_factor(chain, i + 1);
        z[0] = -(k->damping_nms_rad + k->friction_nms_rad) * inv * step_s;
        z[1] = k->stiffness_nm_rad * inv * step_s;
        z[in + 0] = k->damping_nms_rad * inv * g * step_s;
        z[in + 1] = -inv * g_next * step_s;
        z[in + 2] = inv * step_s;
        z[nl + 0] = -step_s;
        z[nl + in] = g * step_s;
        z[2 * nl + 0] = step_s;
        const int status = sp_expm_minus_identity(nl, z, f, w, (size_t)SP_EXPM_WORK_LEN(nl));
        if (status != SP_OK) {
            return status;
        }
        const double *row = f + 2 * nl;
        double *dst = angle + SP_COMPONENT_ANGLE_COEFFS * i;
        dst[SP_KC_W] = row[0] * SP_TURNS_PER_RAD;
        dst[SP_KC_PHI] = k->stiffness_nm_rad > 0.0 ? row[1] * SP_TURNS_PER_RAD : 0.0;
        dst[SP_KC_W_PREV] = row[in + 0] * SP_TURNS_PER_RAD;
        dst[SP_KC_M_NEXT] = row[in + 1] * SP_TURNS_PER_RAD;
        dst[SP_KC_TAU] = row[in + 2] * SP_TURNS_PER_RAD;
    }
    return SP_OK;
}

/* z = [A T, 0, B T] in the rows of the states, zero elsewhere: an ld x ld matrix whose
 * B columns start at column b_col, for the exponential of an augmented system. */
static void fill_augmented(double *z, size_t ld, const double *a, const double *b, size_t ux,
                           size_t uu, size_t b_col, double step_s)
{
    for (size_t i = 0; i < ld * ld; ++i) {
        z[i] = 0.0;
    }
    for (size_t r = 0; r < ux; ++r) {
        for (size_t c = 0; c < ux; ++c) {
            z[r * ld + c] = a[r * ux + c] * step_s;
        }
        for (size_t c = 0; c < uu; ++c) {
            z[r * ld + b_col + c] = b[r * uu + c] * step_s;
        }
    }
}

/* coeff = [E F] column by column, from its ux rows stored ld values apart. */
static void store_columns(double *coeff, const double *ef, size_t ld, size_t ux, size_t uu)
{
    for (size_t r = 0; r < ux; ++r) {
        for (size_t c = 0; c < ux; ++c) {
            coeff[c * ux + r] = ef[r * ld + c];
        }
        for (size_t c = 0; c < uu; ++c) {
            coeff[(ux + c) * ux + r] = ef[r * ld + ux + c];
        }
    }
}

/* Angle rows of the dense methods, [G H] column by column in turns. zoh: the exact
 * integral of w over the step, from the exponential of [[A 0 B] [S 0 0] [0 0 0]] T (S
 * picks the speeds out of the state; no inverse of A, so the rigid-body mode is fine).
 * tustin: the trapezoidal rule theta += T/2 (w[k] + w[k+1]) with w[k+1] from the
 * plant's own increment e (E then F, column by column, as stored). */
static int discretise_dense_angles(const sp_chain_t *chain, double step_s, sp_method_t method,
                                   const double *e, double *angle, double *work)
{
    const int n = chain->n_masses;
    const int nx = sp_chain_states(chain);
    const int nu = SP_NU(n);
    const size_t un = (size_t)n;
    const size_t ux = (size_t)nx;
    const size_t uu = (size_t)nu;
    if (method == sp_method_tustin) {
        for (size_t c = 0; c < ux + uu; ++c) {
            for (size_t r = 0; r < un; ++r) {
                const double own = c == r ? step_s : 0.0;
                angle[c * un + r] = (own + 0.5 * step_s * e[c * ux + r]) * SP_TURNS_PER_RAD;
            }
        }
        return SP_OK;
    }
    double *a = work;
    double *b = a + ux * ux;
    const int got = sp_chain_model(chain, a, b, NULL);
    if (got < 0) {
        return got;
    }
    const int na = nx + n + nu;
    const size_t ua = (size_t)na;
    double *z = b + ux * uu;
    double *f = z + ua * ua;
    double *w = f + ua * ua;
    fill_augmented(z, ua, a, b, ux, uu, ux + un, step_s);
    for (size_t r = 0; r < un; ++r) {
        z[(ux + r) * ua + r] = step_s;
    }
    const int status = sp_expm_minus_identity(na, z, f, w, (size_t)SP_EXPM_WORK_LEN(ua));
    if (status != SP_OK) {
        return status;
    }
    for (size_t r = 0; r < un; ++r) {
        const double *row = f + (ux + r) * ua;
        for (size_t c = 0; c < ux; ++c) {
            angle[c * un + r] = row[c] * SP_TURNS_PER_RAD;
        }
        for (size_t c = 0; c < uu; ++c) {
            angle[(ux + c) * un + r] = row[ux + un + c] * SP_TURNS_PER_RAD;
        }
    }
    return SP_OK;
}

/* A plant with lags, zoh only: one exponential of the chain with its angles and lag
 * states appended, s = [x, theta, z], driven by [u, v] held over the step (z_j' = (v_j -
 * z_j) / tau_j, and z_j acts on its mass as tau does). The rows of x and theta give the
 * step and angle coefficients over the kernel's inputs [u, v, z]; the lag states' own row
 * is the caller's exact scalar update. The angles are in the exponential with or without
 * the plant's angles, so turning them on leaves the step coefficients bit for bit. */
static int discretise_lagged(const sp_chain_t *chain, const double *lag_s, double step_s,
                             int n_lags, int angles, double *coeff, double *angle, double *work)
{
    const int n = chain->n_masses;
    const size_t un = (size_t)n;
    const size_t ux = (size_t)sp_chain_states(chain);
    const size_t uu = (size_t)SP_NU(n);
    const size_t ul = (size_t)n_lags;
    const size_t ut = un;
    const size_t z0 = ux + ut;          /* first lag-state column */
    const size_t u0 = z0 + ul;          /* first input column */
    const size_t v0 = u0 + uu;          /* first lag-command column */
    const size_t na = v0 + ul;
    double *a = work;
    double *b = a + ux * ux;
    const int got = sp_chain_model(chain, a, b, NULL);
    if (got < 0) {
        return got;
    }
    double *z = b + ux * uu;
    double *f = z + na * na;
    double *w = f + na * na;
    fill_augmented(z, na, a, b, ux, uu, u0, step_s);
    size_t j = 0;
    for (size_t m = 0; m < un; ++m) {
        const double tau = lag_s[m];
        if (!(tau > 0.0)) {
            continue;
        }
        for (size_t r = 0; r < ux; ++r) {
            z[r * na + z0 + j] = b[r * uu + m] * step_s;
        }
        z[(z0 + j) * na + z0 + j] = -step_s / tau;
        z[(z0 + j) * na + v0 + j] = step_s / tau;
        ++j;
    }
    for (size_t r = 0; r < ut; ++r) {
        z[(ux + r) * na + r] = step_s;
    }
    const int status = sp_expm_minus_identity((int)na, z, f, w, (size_t)SP_EXPM_WORK_LEN(na));
    if (status != SP_OK) {
        return status;
    }
    /* Kernel column c of the inputs [u, v, z] is augmented column col(c). */
    const size_t nin = uu + 2 * ul;
    for (size_t c = 0; c < ux + nin; ++c) {
        const size_t k = c - ux;
        const size_t col = c < ux ? c : (k < uu ? u0 + k : (k < uu + ul ? v0 + k - uu : z0 + k - uu - ul));
        for (size_t r = 0; r < ux; ++r) {
            coeff[c * ux + r] = f[r * na + col];
        }
        for (size_t r = 0; angles && r < ut; ++r) {
            angle[c * un + r] = f[(ux + r) * na + col] * SP_TURNS_PER_RAD;
        }
    }
    return SP_OK;
}

/* Number of lagged masses of a chain, or a negative status (diag set) for a bad time
 * constant or a method that does not take lags. */
static int count_lags(const sp_chain_t *chain, const double *lag_s, sp_method_t method,
                      sp_diag_t *diag)
{
    int lags = 0;
    if (lag_s == NULL) {
        return 0;
    }
    for (int i = 0; i < chain->n_masses; ++i) {
        const double tau = lag_s[i];
        if (!(tau >= 0.0) || !isfinite(tau) || (tau > 0.0 && method != sp_method_zoh)) {
            set_diag(diag, i + 1, sp_param_lag);
            return SP_ERR_PARAMETER;
        }
        lags += tau > 0.0;
    }
    return lags;
}

/* Dense methods: E and F into coeff (nx*nx then nx*nu), in double. */
static int discretise_dense(const sp_chain_t *chain, double step_s, sp_method_t method,
                            double *coeff, double *work)
{
    const int n = chain->n_masses;
    const int nx = sp_chain_states(chain);
    const int nu = SP_NU(n);
    const size_t ux = (size_t)nx;
    const size_t uu = (size_t)nu;
    double *a = work;
    double *b = a + ux * ux;
    double *rest = b + ux * uu;
    const int got = sp_chain_model(chain, a, b, NULL);
    if (got < 0) {
        return got;
    }
    if (method == sp_method_zoh) {
        const int na = nx + nu;
        const size_t un = (size_t)na;
        double *z = rest;
        double *f = z + un * un;
        double *w = f + un * un;
        fill_augmented(z, un, a, b, ux, uu, ux, step_s);
        const int status = sp_expm_minus_identity(na, z, f, w, (size_t)SP_EXPM_WORK_LEN(un));
        if (status != SP_OK) {
            return status;
        }
        store_columns(coeff, f, un, ux, uu);
        return SP_OK;
    }
    /* Trapezoidal rule: (I - AT/2) x[k+1] = (I + AT/2) x[k] + T B u[k], so the increment
     * is E = (I - AT/2)^-1 A T and F = (I - AT/2)^-1 B T. */
    const size_t ur = ux + uu;
    double *m = rest;
    double *rhs = m + ux * ux;
    for (size_t r = 0; r < ux; ++r) {
        for (size_t c = 0; c < ux; ++c) {
            m[r * ux + c] = (r == c ? 1.0 : 0.0) - 0.5 * step_s * a[r * ux + c];
            rhs[r * ur + c] = step_s * a[r * ux + c];
        }
        for (size_t c = 0; c < uu; ++c) {
            rhs[r * ur + ux + c] = step_s * b[r * uu + c];
        }
    }
    const int status = sp_mat_solve(nx, m, (int)ur, rhs);
    if (status != SP_OK) {
        return status;
    }
    store_columns(coeff, rhs, ur, ux, uu);
    return SP_OK;
}

#if SP_HAS_BAND
/* Multiply-adds per step of the two kernels (outputs aside). */
static double dense_cost(int n, int nx)
{
    return (double)nx * (double)(nx + n + 1);
}
#endif

static sp_status_t plant_init(sp_plant_t *plant, const sp_chain_t *chain,
                              const double *lag_time_constant_s, double step_s,
                              sp_method_t method, sp_kernel_t kernel, sp_isa_t isa_limit,
                              sp_real_t *storage, size_t storage_len, double *work,
                              size_t work_len, sp_diag_t *diag);

sp_status_t sp_plant_init(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                          sp_method_t method, sp_real_t *storage, size_t storage_len,
                          double *work, size_t work_len, sp_diag_t *diag)
{
    return plant_init(plant, chain, NULL, step_s, method, sp_kernel_auto, SP_BAND_ISA_DEFAULT,
                      storage, storage_len, work, work_len, diag);
}

sp_status_t sp_plant_init_lags(sp_plant_t *plant, const sp_chain_t *chain,
                               const double *lag_time_constant_s, double step_s,
                               sp_method_t method, sp_real_t *storage, size_t storage_len,
                               double *work, size_t work_len, sp_diag_t *diag)
{
    return plant_init(plant, chain, lag_time_constant_s, step_s, method, sp_kernel_auto,
                      SP_BAND_ISA_DEFAULT, storage, storage_len, work, work_len, diag);
}

sp_status_t sp_plant_init_kernel(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                                 sp_method_t method, sp_kernel_t kernel, sp_real_t *storage,
                                 size_t storage_len, double *work, size_t work_len,
                                 sp_diag_t *diag)
{
    return plant_init(plant, chain, NULL, step_s, method, kernel, SP_BAND_ISA_DEFAULT, storage,
                      storage_len, work, work_len, diag);
}

sp_status_t sp_plant_init_isa(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                              sp_method_t method, sp_kernel_t kernel, sp_isa_t isa_limit,
                              sp_real_t *storage, size_t storage_len, double *work,
                              size_t work_len, sp_diag_t *diag)
{
    return plant_init(plant, chain, NULL, step_s, method, kernel, isa_limit, storage,
                      storage_len, work, work_len, diag);
}

sp_status_t sp_plant_init_options(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                                  sp_method_t method, const sp_plant_options_t *options,
                                  sp_real_t *storage, size_t storage_len, double *work,
                                  size_t work_len, sp_diag_t *diag)
{
    const sp_plant_options_t defaults = SP_PLANT_OPTIONS_DEFAULT;
    const sp_plant_options_t *o = options != NULL ? options : &defaults;
    /* Read as an int: a value outside the enumeration is what is being checked for. */
    const int limit = (int)o->isa_limit;
    if (limit < (int)sp_isa_baseline || limit > (int)SP_ISA_AUTO) {
        set_diag(diag, 0, sp_param_isa);
        return SP_ERR_ARGUMENT;
    }
    return plant_init(plant, chain, o->lag_time_constant_s, step_s, method, o->kernel,
                      limit == (int)SP_ISA_AUTO ? SP_BAND_ISA_DEFAULT : o->isa_limit, storage,
                      storage_len, work, work_len, diag);
}

const char *sp_plant_kernel_str(const sp_plant_t *plant)
{
    return plant != NULL && plant->kernel == sp_kernel_banded ? "banded" : "dense";
}

/* SP_BUILD_NATIVE: lib/CMakeLists.txt's mark of a library compiled with -march=native. */
#ifndef SP_BUILD_NATIVE
#define SP_BUILD_NATIVE 0
#endif

const char *sp_plant_isa_str(const sp_plant_t *plant)
{
    const char *own = SP_BUILD_NATIVE ? "native" : "baseline";
    if (plant == NULL) {
        return own;
    }
    switch (plant->isa) {
    case sp_isa_x86_64_v4:
        return "x86-64-v4";
    case sp_isa_x86_64_v3:
        return "x86-64-v3";
    case sp_isa_baseline:
        break;
    }
    return own;
}

/* Every entry point's work: the lags (NULL: none) and the kernel choice together. */
static sp_status_t plant_init(sp_plant_t *plant, const sp_chain_t *chain,
                              const double *lag_time_constant_s, double step_s,
                              sp_method_t method, sp_kernel_t kernel, sp_isa_t isa_limit,
                              sp_real_t *storage, size_t storage_len, double *work,
                              size_t work_len, sp_diag_t *diag)
{
#if !SP_HAS_BAND
    (void)isa_limit;
#endif
    set_diag(diag, 0, sp_param_none);
    if (plant == NULL || storage == NULL || work == NULL) {
        return SP_ERR_ARGUMENT;
    }
    if (kernel != sp_kernel_dense && kernel != sp_kernel_banded && kernel != sp_kernel_auto) {
        return SP_ERR_ARGUMENT;
    }
    int status = sp_chain_validate(chain, diag);
    if (status != SP_OK) {
        return status;
    }
    if (!(step_s > 0.0) || !isfinite(step_s)) {
        set_diag(diag, 0, sp_param_step);
        return SP_ERR_STEP;
    }
    if (method != sp_method_zoh && method != sp_method_tustin &&
        method != sp_method_component) {
        return SP_ERR_ARGUMENT;
    }
    const int n = chain->n_masses;
    const int lags = count_lags(chain, lag_time_constant_s, method, diag);
    if (lags < 0) {
        return (sp_status_t)lags;
    }
    /* A tree's masses have more than two neighbours, which the paper's scheme has no
     * place for; gears it takes. */
    int geared = 0;
    int branched_any = 0;
    for (int i = 0; i < n; ++i) {
        const sp_component_t *k = &chain->components[i];
        const int branched = k->parent > 0 && k->parent != i;
        if (branched && method == sp_method_component) {
            set_diag(diag, i + 1, sp_param_parent);
            return SP_ERR_PARAMETER;
        }
        branched_any |= branched;
        geared |= branched || fabs(k->gear_ratio) > 0.0;
    }
    const int dense_fits =
        storage_len >= (size_t)(lags > 0 ? SP_COEFF_LEN_LAGS(n) : SP_COEFF_LEN(n)) &&
        work_len >= (size_t)(lags > 0 ? SP_WORK_LEN_LAGS(n) : SP_WORK_LEN(n));
    /* The kernel's order of the masses: a tree's is chosen so that a shaft's two masses
     * are close (its band then measured as a chain's); a straight chain keeps its own. */
    size_t reach = 1;
    sp_slot_t order[SP_MAX_MASSES];
    sp_slot_t order_parent[SP_MAX_MASSES];
    for (int i = 0; i < n; ++i) {
        order[i] = (sp_slot_t)i;
        order_parent[i] = (sp_slot_t)i;
    }
#if SP_HAS_BAND
    if (branched_any) {
        reach = sp_band_order(chain, order, order_parent);
    }
#endif
    /* The lag states are not in the banded kernel's per-mass blocks; a tree's order must
     * keep the banded exponential's Taylor polynomial within its workspace. */
    const int band_allowed = SP_HAS_BAND && method == sp_method_zoh && !chain->angles &&
                             reach <= SP_BAND_TREE_REACH && lags == 0;
    if (kernel == sp_kernel_banded && !band_allowed) {
        if (reach > SP_BAND_TREE_REACH) {
            set_diag(diag, 0, sp_param_parent);
        }
        return SP_ERR_ARGUMENT;
    }
#if SP_DENSE_DISPATCH
    /* A straight chain whose dense step runs above the baseline is faster dense up to
     * SP_DENSE_ISA_MAX_MASSES (scripts/bench, AVX-512: at 14 and 16 masses dense 80 and
     * 101 ns a step in double against banded 103 and 108, in float 49 and 53 against 79
     * and 84), so auto does not try the band for it. */
    const int dense_isa = method == sp_method_zoh && !geared && lags == 0 &&
                          n <= SP_DENSE_ISA_MAX_MASSES && dense_fits &&
                          sp_band_isa_select(isa_limit) != sp_isa_baseline;
#else
    const int dense_isa = 0;
#endif
    int banded = band_allowed &&
                 (kernel == sp_kernel_banded ||
                  (kernel == sp_kernel_auto && n >= SP_BAND_MIN_MASSES && !dense_isa));
    if (banded && (storage_len < (size_t)SP_BAND_COEFF_LEN(n) ||
                   work_len < (size_t)SP_BAND_WORK_LEN(n))) {
        if (kernel == sp_kernel_banded || !dense_fits) {
            set_diag(diag, 0, sp_param_count);
            return SP_ERR_STORAGE;
        }
        banded = 0;
    }
    if (!banded && !dense_fits) {
        set_diag(diag, 0, sp_param_count);
        return SP_ERR_STORAGE;
    }
    const int nx = sp_chain_states(chain);
    plant->n_masses = n;
    plant->n_states = nx;
    plant->method = method;
    plant->angles = chain->angles;
    plant->step_s = step_s;
    plant->coeff = storage;
    plant->geared = geared;
    plant->n_lags = lags;
    plant->kernel = sp_kernel_dense;
    plant->band = 0;
    plant->substeps = 0;
    plant->band_skip = 0;
    plant->trunc_bound = 0.0;
    plant->band_tree = 0;
    plant->isa = sp_isa_baseline;
    plant->dense_chain = 0;
    for (int i = 0; i < n; ++i) {
        plant->order[i] = order[i];
        plant->order_parent[i] = order_parent[i];
    }

    double *coeff = work;
    double *scratch = NULL;
#if SP_HAS_BAND
    if (banded) {
        /* The banded exponential's matrices first, the coefficients in double after. */
        coeff = work + (work_len - (size_t)SP_BAND_COEFF_LEN(n));
        const int skip = sp_band_skip(storage);
        for (int i = 0; i < skip; ++i) {
            coeff[i] = 0.0;
        }
        /* The level is chosen before the coefficients are written in its layout. */
        const sp_isa_t isa = sp_band_isa_select(isa_limit);
        sp_band_result_t res;
        status = sp_band_discretise(chain, plant->order, plant->order_parent, reach, step_s,
                                    isa, coeff + skip, work, &res);
        if (status != SP_OK) {
            return status;
        }
        const double cost = ((double)SP_BAND_BLOCK * (2.0 * res.band + 1.0) + SP_BAND_PER_MASS) *
                            (double)n * (double)res.substeps;
        if (kernel == sp_kernel_banded || !dense_fits ||
            (cost < dense_cost(n, nx) && res.bound <= SP_BAND_TOL)) {
            plant->kernel = sp_kernel_banded;
            plant->band = res.band;
            plant->substeps = res.substeps;
            plant->band_skip = skip;
            plant->trunc_bound = res.bound;
            plant->band_tree = branched_any;
            plant->isa = isa;
        } else {
            banded = 0;
            coeff = work;
        }
    }
#endif
    /* Coefficients are computed in double at the front of work, then rounded once. */
    const size_t used = sp_plant_coeff_used(plant);
    if (!banded) {
        scratch = work + used;
        if (lags > 0) {
            status = discretise_lagged(chain, lag_time_constant_s, step_s, lags, plant->angles,
                                       coeff, coeff + angle_offset(plant), scratch);
        } else {
            status = method == sp_method_component
                         ? discretise_components(chain, step_s, coeff, scratch)
                         : discretise_dense(chain, step_s, method, coeff, scratch);
            if (status == SP_OK && plant->angles) {
                double *angle = coeff + angle_offset(plant);
                status = method == sp_method_component
                             ? discretise_component_angles(chain, step_s, angle, scratch)
                             : discretise_dense_angles(chain, step_s, method, coeff, angle,
                                                       scratch);
            }
        }
        if (status != SP_OK) {
            return status;
        }
    }
    const size_t off = out_offset(plant);
    int twist = n;
    for (int i = 0; i < n; ++i) {
        const sp_component_t *k = &chain->components[i];
        coeff[off + (size_t)i] = k->stiffness_nm_rad;
        coeff[off + (size_t)n + (size_t)i] = k->damping_nms_rad;
        if (geared) {
            coeff[off + 2 * (size_t)n + (size_t)i] = speed_factor(chain, i);
        }
        plant->twist[i] = (sp_slot_t)(k->stiffness_nm_rad > 0.0 ? twist++ : nx);
        plant->parent[i] = (sp_slot_t)(k->parent > 0 ? k->parent - 1 : (i > 0 ? i - 1 : 0));
    }
    /* n - 1 elastic shafts and the first mass free: every shaft but the first elastic. */
    const int straight = !banded && method != sp_method_component && !geared && lags == 0;
    plant->dense_chain = straight && nx == 2 * n - 1 && plant->twist[0] == nx ? n : 0;
#if SP_DENSE_DISPATCH
    /* Short straight zoh chains step at the CPU's level (the same coefficients); two
     * masses keep their own step (sp_step), which no level measured faster. */
    if (straight && method == sp_method_zoh && n >= SP_DENSE_ISA_MIN_MASSES &&
        n <= SP_DENSE_ISA_MAX_MASSES) {
        plant->isa = sp_band_isa_select(isa_limit);
    }
#endif
#if SP_HAS_BAND
    if (banded) {
        sp_band_extras(chain, coeff + angle_offset(plant));
    }
#endif
    for (size_t i = 0; i < used; ++i) {
        if (!isfinite(coeff[i])) {
            return SP_ERR_NUMERIC;
        }
#if SP_REAL_IS_FLOAT
        /* A coefficient below the smallest normal float is flushed to zero: it changes the
         * step by less than 1e-38, and subnormal operands slow every step many times over
         * on cores without hardware support for them. */
        storage[i] = fabs(coeff[i]) < (double)FLT_MIN ? 0.0f : (sp_real_t)coeff[i];
#else
        storage[i] = coeff[i];
#endif
    }
    /* The pole check is O(nx^3): banded plants beyond SP_BAND_CHECK_MASSES skip it. */
    const int check = method == sp_method_component || SP_REAL_IS_FLOAT;
    if (check && (!banded || n <= SP_BAND_CHECK_MASSES)) {
        double excess = 0.0;
        status = sp_plant_check_poles(plant, &excess, work, work_len);
        if (status == SP_WARN_POLES && method == sp_method_component) {
            return SP_WARN_UNSTABLE;
        }
        return status;
    }
    return SP_OK;
}

/* dx = E x + F u in double from the stored coefficients, for any method. */
static void increment(const sp_plant_t *p, const double *x, const double *u, double *dx)
{
    const int n = p->n_masses;
    const size_t nx = (size_t)p->n_states;
    const size_t nu = (size_t)SP_NU(n);
    const sp_real_t *k = p->coeff;
#if SP_HAS_BAND
    if (p->kernel == sp_kernel_banded) {
        sp_band_increment_double(p, x, u, dx);
        return;
    }
#endif
    if (p->method != sp_method_component) {
        for (size_t r = 0; r < nx; ++r) {
            double acc = 0.0;
            for (size_t c = 0; c < nx; ++c) {
                acc += (double)k[c * nx + r] * x[c];
            }
            for (size_t c = 0; c < nu; ++c) {
                acc += (double)k[(nx + c) * nx + r] * u[c];
            }
            dx[r] = acc;
        }
        return;
    }
    const sp_real_t *kc = k + out_offset(p);
    const sp_real_t *kb = kc + n;
    const sp_real_t *kg = kb + n;
    for (size_t r = 0; r < nx; ++r) {
        dx[r] = 0.0;
    }
    for (int i = 0; i < n; ++i) {
        const size_t ti = p->twist[i];
        const double wp = i == 0 ? u[n] : x[i - 1];
        double mn = 0.0;
        if (i + 1 < n) {
            const size_t tn = p->twist[i + 1];
            const double g = p->geared ? (double)kg[i + 1] : 1.0;
            /* x starts with the n speeds: n_states >= n_masses (sp_plant_init). */
            mn = (double)kc[i + 1] * (tn < nx ? x[tn] : 0.0) +
                 /* NOLINTNEXTLINE(clang-analyzer-core.UndefinedBinaryOperatorResult) */
                 (double)kb[i + 1] * (g * x[i] - x[i + 1]);
        }
        const double w = x[i];
        const double ph = ti < nx ? x[ti] : 0.0;
        const sp_real_t *c = k + SP_COMPONENT_COEFFS * i;
        const sp_real_t *ct = c + SP_KC_ROW;
        dx[i] = (double)c[SP_KC_W] * w + (double)c[SP_KC_PHI] * ph + (double)c[SP_KC_W_PREV] * wp +
                (double)c[SP_KC_M_NEXT] * mn + (double)c[SP_KC_TAU] * u[i];
        if (ti < nx) {
            dx[ti] = (double)ct[SP_KC_W] * w + (double)ct[SP_KC_PHI] * ph +
                     (double)ct[SP_KC_W_PREV] * wp + (double)ct[SP_KC_M_NEXT] * mn +
                     (double)ct[SP_KC_TAU] * u[i];
        }
    }
}

/* Columns of the step matrix [E F] by applying the increment to unit vectors. scratch
 * holds x, u and dx: SP_STEP_VECTORS vectors of at most SP_NX_MAX(n) + 1 values. */
#define SP_STEP_VECTORS 3
static void step_matrix(const sp_plant_t *p, double *e, double *f, double *scratch)
{
    const size_t nx = (size_t)p->n_states;
    const size_t nu = (size_t)SP_NU(p->n_masses);
    double *x = scratch;
    double *u = x + nx;
    double *dx = u + nu;
    for (size_t i = 0; i < nx; ++i) {
        x[i] = 0.0;
    }
    for (size_t i = 0; i < nu; ++i) {
        u[i] = 0.0;
    }
    for (size_t j = 0; j < nx + nu; ++j) {
        if (j < nx) {
            x[j] = 1.0;
        } else {
            u[j - nx] = 1.0;
        }
        increment(p, x, u, dx);
        for (size_t r = 0; r < nx; ++r) {
            if (j < nx) {
                e[r * nx + j] = dx[r];
            } else if (f != NULL) {
                f[r * nu + (j - nx)] = dx[r];
            }
        }
        if (j < nx) {
            x[j] = 0.0;
        } else {
            u[j - nx] = 0.0;
        }
    }
}

sp_status_t sp_plant_discrete(const sp_plant_t *plant, double *ad, double *bd)
{
    if (plant == NULL || plant->coeff == NULL || ad == NULL || bd == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const size_t nx = (size_t)plant->n_states;
    double scratch[SP_STEP_VECTORS * (SP_NX_MAX(SP_MAX_MASSES) + 1)];
    step_matrix(plant, ad, bd, scratch);
    for (size_t i = 0; i < nx; ++i) {
        ad[i * nx + i] += 1.0;
    }
    return SP_OK;
}

sp_status_t sp_plant_check_poles(const sp_plant_t *plant, double *excess, double *work,
                                 size_t work_len)
{
    if (plant == NULL || plant->coeff == NULL || excess == NULL || work == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const size_t nx = (size_t)plant->n_states;
    /* e, wr and wi, then step_matrix's x, u and dx. */
    if (work_len < nx * nx + 2 * nx + (2 * nx + (size_t)SP_NU(plant->n_masses))) {
        return SP_ERR_STORAGE;
    }
    double *e = work;
    double *wr = e + nx * nx;
    double *wi = wr + nx;
    step_matrix(plant, e, NULL, wi + nx);
    const int status = sp_eig_hessenberg((int)nx, e, wr, wi);
    if (status != SP_OK) {
        return status;
    }
    /* |1 + mu| - 1 = (2 Re mu + |mu|^2) / (|1 + mu| + 1): no cancellation near the
     * unit circle, which is where the answer matters. */
    double worst = -1.0;
    double scale = 0.0;
    for (size_t i = 0; i < nx; ++i) {
        const double re = wr[i];
        const double im = wi[i];
        const double size = sqrt(re * re + im * im);
        scale = size > scale ? size : scale;
        const double num = 2.0 * re + re * re + im * im;
        const double mag = sqrt((1.0 + re) * (1.0 + re) + im * im);
        const double ex = num / (mag + 1.0);
        if (ex > worst) {
            worst = ex;
        }
    }
    *excess = worst;
    /* The eigenvalues of the balanced matrix are accurate to a few ulps of the largest
     * one; the unbalanced norm would depend on units (twist columns carry c T / I). */
    const double resolvable = 64.0 * (double)nx * DBL_EPSILON * scale;
    return worst > resolvable ? SP_WARN_POLES : SP_OK;
}
