/* Library-internal dense linear algebra, in double, row-major. Not part of the API. */
#ifndef SIXPOLE_INTERNAL_H
#define SIXPOLE_INTERNAL_H

#include <float.h>

#include "sixpole/sixpole.h"

/* Output-map values per mass after the step coefficients: c and b, and for a plant with
 * gears or parents (sp_plant_t.geared) the speed factor g = 1 / r. */
#define SP_OUT_CHAIN 2
#define SP_OUT_GEARED 3

#if SP_REAL_IS_FLOAT
#define sp_mat_mul sp_mat_mul_f
#define sp_mat_solve sp_mat_solve_f
#define sp_mat_norm1 sp_mat_norm1_f
#define sp_eig_hessenberg sp_eig_hessenberg_f
#define sp_angle_dense sp_angle_dense_f
#define sp_angle_component sp_angle_component_f
#define sp_angle_advance sp_angle_advance_f
#define sp_band_discretise sp_band_discretise_f
#define sp_band_coeffs sp_band_coeffs_f
#define sp_band_skip sp_band_skip_f
#define sp_band_step sp_band_step_f
#define sp_band_increment_double sp_band_increment_double_f
#define sp_band_extras sp_band_extras_f
#define sp_band_extras_offset sp_band_extras_offset_f
#define sp_band_order sp_band_order_f
#define sp_band_isa_select sp_band_isa_select_f
#define sp_band_lanes sp_band_lanes_f
#define sp_band_step_base sp_band_step_base_f
#define sp_band_step_v3 sp_band_step_v3_f
#define sp_band_step_v4 sp_band_step_v4_f
#define sp_band_lanes_base sp_band_lanes_base_f
#define sp_band_lanes_v3 sp_band_lanes_v3_f
#define sp_band_lanes_v4 sp_band_lanes_v4_f
#define sp_plant_init_isa sp_plant_init_isa_f
#define sp_dense_step_v3 sp_dense_step_v3_f
#define sp_dense_step_v4 sp_dense_step_v4_f
#endif

/* The banded kernel exists in builds that can hold a chain long enough to want it. */
#define SP_HAS_BAND (SP_MAX_MASSES >= SP_BAND_MIN_MASSES)
/* 1 where SIXPOLE_DISPATCH builds the banded step for several instruction-set levels
 * (lib/CMakeLists.txt defines it for the library's own units); 0: the target's own only. */
#ifndef SP_BAND_DISPATCH
#define SP_BAND_DISPATCH 0
#endif
/* The dense step of short straight chains at the levels above the baseline
 * (dense_kernel.h, in dense_v3.c and dense_v4.c), where the banded step has its levels:
 * sp_plant_init gives a dense zoh chain without gears or lags of SP_DENSE_ISA_MIN_MASSES
 * to SP_DENSE_ISA_MAX_MASSES masses the level sp_band_isa_select chooses, and sp_step
 * calls the level's step, which returns 0 (nothing done) for a plant of any other shape. */
#define SP_DENSE_DISPATCH (SP_BAND_DISPATCH && SP_HAS_BAND)
#define SP_DENSE_ISA_MIN_MASSES 3
#define SP_DENSE_ISA_MAX_MASSES 16
int sp_dense_step_v3(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
int sp_dense_step_v4(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
/* Coefficients per mass and offset: Psi's (w_i, phi_i) rows over the derivatives of
 * (w_j, phi_j). After the output map, the kernel's own values: g_1..g_n and a 0, then
 * 1 / I_i and d_i (SP_BAND_EXTRAS(n) in all). */
#define SP_BAND_BLOCK 4
#define SP_BAND_EXTRAS(n) (3 * (n) + 1)
/* Multiply-adds per mass of the derivative A x + B u and the update, beside Psi's. */
#define SP_BAND_PER_MASS 10
/* auto's tolerance on the truncation (rounding level), and the longest banded plant the
 * float variant's O(nx^3) pole check runs for. */
#define SP_BAND_TOL (4.0 * DBL_EPSILON)
#define SP_BAND_CHECK_MASSES 128

typedef struct {
    int band;
    int substeps;
    double bound;
} sp_band_result_t;

/* An order of a valid chain's masses for the banded kernel (band.c): the mass at each
 * position into order, 1 + its parent's position (0: w_0) into order_parent. Of the given
 * order, a depth-first one (smallest subtree first) and a breadth-first one, the first with
 * the least reach; returns that reach (1 for a straight chain, which keeps its order). */
size_t sp_band_order(const sp_chain_t *chain, sp_slot_t *order, sp_slot_t *order_parent);
/* Banded discretisation of a valid chain or tree (band.c) in an order from sp_band_order
 * of reach at most SP_BAND_TREE_REACH: the kernel's coefficients in double into coeff
 * (sp_band_coeffs of the result's plant), work SP_BAND_WORK_LEN(n) doubles ahead of the
 * SP_BAND_COEFF_LEN(n) that coeff may take from its end. Returns SP_OK or
 * SP_ERR_NUMERIC. */
int sp_band_discretise(const sp_chain_t *chain, const sp_slot_t *order,
                       const sp_slot_t *order_parent, size_t reach, double step_s,
                       sp_isa_t isa, double *coeff, double *work, sp_band_result_t *out);
/* Elements a banded plant leaves unused at the front of storage so that its
 * coefficients start on a 64-byte boundary (0 .. 15). */
int sp_band_skip(const sp_real_t *storage);
/* Where a banded plant's output map starts: the skipped elements and the step
 * coefficients before it. */
size_t sp_band_coeffs(const sp_plant_t *p);
/* The kernel's own values after the output map (SP_BAND_EXTRAS), in double, and where
 * they start. */
void sp_band_extras(const sp_chain_t *chain, double *extra);
size_t sp_band_extras_offset(const sp_plant_t *p);
/* sp_step of a banded plant: the outputs at the start of the step into y, then x advanced
 * by substeps sub-steps. */
void sp_band_step(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
/* Run-time choice of the banded step's instruction-set level (SIXPOLE_DISPATCH, which
 * defines SP_BAND_DISPATCH 1 for the library's own units): the highest level both this
 * CPU and `limit` allow; without dispatch always sp_isa_baseline. sp_plant_init_isa is
 * sp_plant_init_kernel with that limit (sp_plant_init and its family give
 * SP_BAND_ISA_DEFAULT, sp_plant_init_options the caller's limit, SP_ISA_AUTO being this
 * default): the tests and the benchmark force each level with it. */
sp_isa_t sp_band_isa_select(sp_isa_t limit);
/* The limit of sp_plant_init's own choice: the highest level, which measured fastest in
 * both variants at every length (bench/lib/bench_long.c, gcc 12 on a Xeon with AVX-512:
 * in double 1.2 to 1.55 times v3's speed from 16 to 1024 masses, in float 1.15 to 1.35
 * from 32 to 128 masses and even with v3, within the noise, at 16, 256 and 512); a level
 * that loses somewhere would be capped here. */
#define SP_BAND_ISA_DEFAULT sp_isa_x86_64_v4
sp_status_t sp_plant_init_isa(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                              sp_method_t method, sp_kernel_t kernel, sp_isa_t isa_limit,
                              sp_real_t *storage, size_t storage_len, double *work,
                              size_t work_len, sp_diag_t *diag);
/* Masses per tile of the coefficient layout of a level's kernel (band_kernel.h's LANES). */
int sp_band_lanes(sp_isa_t isa);
/* The levels' steps and layouts (band.c, band_v3.c, band_v4.c: band_kernel.h each). */
void sp_band_step_base(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
void sp_band_step_v3(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
void sp_band_step_v4(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y);
int sp_band_lanes_base(void);
int sp_band_lanes_v3(void);
int sp_band_lanes_v4(void);
/* The same increment in double from the stored coefficients, x unchanged, into dx. */
void sp_band_increment_double(const sp_plant_t *p, const double *x, const double *u,
                              double *dx);

/* The component method's coefficients: per mass, SP_COMPONENT_COEFFS values, the speed
 * row of the component's step and then its twist row (at SP_KC_ROW), each over the
 * component's local states and inputs in the order (w_i, phi_i, w_{i-1}, M_{i+1}, tau_i)
 * that the SP_KC_* indices name. The angle coefficients are one such row per mass. */
#define SP_KC_W 0          /* the mass's own speed w_i */
#define SP_KC_PHI 1        /* its shaft's twist phi_i */
#define SP_KC_W_PREV 2     /* the speed before it, w_{i-1} (w_0 for the first mass) */
#define SP_KC_M_NEXT 3     /* the next shaft's moment M_{i+1} */
#define SP_KC_TAU 4        /* the torque on the mass, tau_i */
#define SP_KC_ROW 5        /* values in a row; where the twist row starts */
#define SP_KC_INPUTS 3     /* w_{i-1}, M_{i+1} and tau_i: the row's inputs */
#define SP_COMPONENT_COEFFS (2 * SP_KC_ROW)
#define SP_COMPONENT_ANGLE_COEFFS SP_KC_ROW

/* c = a * b for n x n matrices; c must not alias a or b. */
void sp_mat_mul(int n, const double *a, const double *b, double *c);

/* Solves a x = b for x (n x m right-hand sides, stored in b and overwritten with x) by
 * Gaussian elimination with partial pivoting; a is destroyed. Returns SP_OK or
 * SP_ERR_NUMERIC for a singular matrix. */
int sp_mat_solve(int n, double *a, int m, double *b);

double sp_mat_norm1(int n, const double *a);

/* Eigenvalues of a general n x n row-major matrix a (destroyed): balancing by powers of
 * two, Householder reduction to upper Hessenberg form and the Francis implicit
 * double-shift QR iteration with deflation. Writes wr[n], wi[n] (real and imaginary
 * parts, conjugate pairs adjacent, positive imaginary part first; no particular order
 * otherwise). Accuracy: backward stable, each eigenvalue exact for a matrix within a few
 * n ulps of the balanced a (relative to its norm).
 * Iteration bound: at most 40 double-shift sweeps between two deflations (a deflation
 * resolves one or two eigenvalues), so at most 40 n sweeps in all; every 10th sweep
 * without a deflation uses exceptional shifts to break a stalled iteration. Typical cost
 * about 10 n^3 flops; stack O(1), no workspace beyond a, wr and wi.
 * Returns SP_OK; SP_ERR_ARGUMENT for n < 1 or a NULL pointer; SP_ERR_NUMERIC when an entry
 * of a is not finite, the sweep bound is reached without convergence, or an eigenvalue
 * overflows (wr and wi are then unspecified). */
int sp_eig_hessenberg(int n, double *a, double *wr, double *wi);

/* Angle outputs y[3n..4n) at the start of the step and the angles' advance over it, for
 * a plant with angles; called by sp_step after the other outputs and before the state
 * moves. Dense: h is [G H] column by column (n rows). Component: ka holds a row of
 * SP_COMPONENT_ANGLE_COEFFS values per component, applied to the signals its speed sees (y holds this step's moments). */
void sp_angle_dense(const sp_plant_t *p, const sp_real_t *h, sp_real_t *x, const sp_real_t *u,
                    sp_real_t *y);
void sp_angle_component(const sp_plant_t *p, const sp_real_t *ka, sp_real_t *x,
                        const sp_real_t *u, sp_real_t *y);

/* One angle's advance by d turns, with the kernel's renormalisation; *theta gets the angle
 * (rad) before it. For the nonlinear step, which integrates the increments itself. */
void sp_angle_advance(sp_real_t *frac, sp_real_t *turns, sp_real_t d, sp_real_t *theta);

#endif
