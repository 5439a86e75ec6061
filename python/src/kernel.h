/* The fixed-step kernel as the Python extension drives it, compiled once per real-number
 * variant (kernel.c with SP_REAL_FLOAT 0 and 1, its functions suffixed _double and
 * _float): a discretised plant owning its coefficients, stepped on states the caller
 * owns (SP_STATE_LEN(n) elements of the variant's sp_real_t). Inputs and outputs are
 * doubles; the float variant converts at the boundary and steps with flush-to-zero, as
 * sixpole-sim's loop does, so both give the same bits for the same plant and input. */
#ifndef SIXPOLE_PYTHON_KERNEL_H
#define SIXPOLE_PYTHON_KERNEL_H

#include "sixpole/sixpole.h"

typedef struct pyk_double pyk_double_t;
typedef struct pyk_float pyk_float_t;

/* Discretises n components (angles 0 or 1) for step_s with method, the step's
 * instruction-set level limited to isa (sp_plant_options_t.isa_limit: an sp_isa_t or
 * SP_ISA_AUTO). Returns the plant, or NULL with the reason in *status and *diag
 * (SP_ERR_STORAGE when memory ran out); on success *status is SP_OK or the warning of
 * sp_plant_init. */
pyk_double_t *pyk_new_double(const sp_component_t *components, int n, int angles,
                             double step_s, int method, int isa, int *status, sp_diag_t *diag);
pyk_float_t *pyk_new_float(const sp_component_t *components, int n, int angles, double step_s,
                           int method, int isa, int *status, sp_diag_t *diag);
/* The instruction set the plant's step runs with (sp_plant_isa_str) and its kernel
 * (sp_plant_kernel_str), static text. */
const char *pyk_isa_double(const pyk_double_t *k);
const char *pyk_isa_float(const pyk_float_t *k);
const char *pyk_kernel_double(const pyk_double_t *k);
const char *pyk_kernel_float(const pyk_float_t *k);
void pyk_free_double(pyk_double_t *k);
void pyk_free_float(pyk_float_t *k);
int pyk_states_double(const pyk_double_t *k);
int pyk_states_float(const pyk_float_t *k);

/* Writes the zero state to x. */
void pyk_zero_double(const pyk_double_t *k, void *x);
void pyk_zero_float(const pyk_float_t *k, void *x);

/* One step: the outputs y[count] (count 3n, or 4n with the angles) at the current instant
 * with input u[SP_NU(n)], then x advanced by one step with u held. */
void pyk_step_double(const pyk_double_t *k, void *x, const double *u, double *y, int count);
void pyk_step_float(const pyk_float_t *k, void *x, const double *u, double *y, int count);

/* sixpole-sim run's timing from state x: `rows` rows of n torques in tau and w0_rows
 * values of w_0 in w0 (row j held over step j, the last row over any later step; 0 rows:
 * zero), steps + 1 output rows of count values in out, row j at t = j T with the direct
 * terms of its input row, and its time t[j] = (double)(k0 + j) * T (numpy's
 * (k0 + arange(steps + 1)) * T, bit for bit: an exact conversion, one rounded product).
 * x advances by `steps` steps (the last row is read from a copy), so a run continued from
 * x carries on where this one stopped. */
void pyk_run_double(const pyk_double_t *k, void *x, const double *tau, long rows,
                    const double *w0, long w0_rows, long steps, double *out, int count,
                    double *t, long long k0);
void pyk_run_float(const pyk_float_t *k, void *x, const double *tau, long rows,
                   const double *w0, long w0_rows, long steps, double *out, int count,
                   double *t, long long k0);

/* Ad[nx*nx] and Bd[nx*SP_NU(n)] from the stored coefficients (sp_plant_discrete). */
int pyk_discrete_double(const pyk_double_t *k, double *ad, double *bd);
int pyk_discrete_float(const pyk_float_t *k, double *ad, double *bd);

/* The output map y = C x + D u of the first 3n outputs over the n_states states, c[3n*nx]
 * and d[3n*SP_NU(n)] row-major, read from the kernel by stepping unit vectors. */
void pyk_output_map_double(const pyk_double_t *k, double *c, double *d);
void pyk_output_map_float(const pyk_float_t *k, double *c, double *d);

/* sp_plant_angle on state x. */
int pyk_angle_double(const pyk_double_t *k, const void *x, int mass, long *turns,
                     double *fraction);
int pyk_angle_float(const pyk_float_t *k, const void *x, int mass, long *turns,
                    double *fraction);

#endif
