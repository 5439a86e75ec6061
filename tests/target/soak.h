/* The soak run's two kernels: the default plant (examples/two-mass.yaml) from its
 * sixpole-gen header, once in double (sk_double_*) and once in float (sk_float_*), each
 * compiled from soak_kernel.c against its variant. Plain doubles here, so soak.c needs
 * neither variant's sp_real_t. */
#ifndef SIXPOLE_TESTS_TARGET_SOAK_H
#define SIXPOLE_TESTS_TARGET_SOAK_H

/* Inputs [tau_1, tau_2, w_0] and outputs [w_1, w_2, M_1, M_2, Mc_1, Mc_2, theta_1, theta_2]
 * of the plant (SP_NY(2); the angles stay 0, the soak's plant is built without them). */
#define SK_NU 3
#define SK_NY 8

/* Zero state. Returns the margin of the stored plant's poles, 1 - largest |lambda| (the
 * pole check's), or a negative value when the check fails. */
double sk_double_reset(void);
double sk_float_reset(void);
/* Inertia (kg m^2) and stiffness (N m/rad) of masses 1 and 2 (the header's chain). */
void sk_double_chain(double *inertia, double *stiffness);
void sk_float_chain(double *inertia, double *stiffness);
/* One step with inputs u[SK_NU]; outputs in y[SK_NY]. */
void sk_double_step(const double *u, double *y);
void sk_float_step(const double *u, double *y);

#endif
