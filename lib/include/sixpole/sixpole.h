/// sixpole: multi-mass rotating machines with elastic shafts as chains of six-pole
/// components (Lutskiv and Stasenko, 1993).
///
/// Portable C99. The library never allocates, never touches the OS, stdio, errno or time:
/// the caller owns every buffer and sizes come from the macros below. All parameters are SI.
///
/// Conventions used throughout (component i is mass i with the shaft joining it to mass
/// i-1; masses are numbered 1..n in names and messages, 0..n-1 in array indices):
///   I_i dw_i/dt = M_i - M_{i+1} + tau_i - d_i w_i
///   M_i   = c_i phi_i + b_i (w_{i-1} - w_i)      (moment in shaft i)
///   Mc_i  = c_i phi_i                             (its elastic part)
///   phi_i' = w_{i-1} - w_i
/// Mass 1 is free when c_1 = b_1 = 0, otherwise tied through shaft 1 to the speed source
/// w_0. The last end is free (M_{n+1} = 0). A drive torque tau_i accelerates mass i; the
/// paper's load torque is M_i = -tau_i.
///
/// Gears and trees (sp_component_t.gear_ratio and .parent) generalise this: shaft i joins
/// mass i to its parent p(i) (mass i-1 unless parent says otherwise; p(1) is the speed
/// source) through an ideal gear of ratio r_i (1 without one), so with g_i = 1 / r_i
///   phi_i' = g_i w_p(i) - w_i,   M_i = c_i phi_i + b_i (g_i w_p(i) - w_i)
///   I_i dw_i/dt = M_i - sum over the children j of i of g_j M_j + tau_i - d_i w_i
/// (the shaft's driving end turns at w_p / r, the parent feels the moment divided by r;
/// r < 0 reverses). Every output stays in its own mass's or shaft's coordinates: w_i is
/// the speed of mass i, M_i and Mc_i are the moments in shaft i. Without gears and
/// parents both forms are the same, bit for bit.
///
/// Inputs   u = [tau_1 .. tau_n, w_0]                          (SP_NU(n) values)
/// Outputs  y = [w_1 .. w_n, M_1 .. M_n, Mc_1 .. Mc_n, theta_1 .. theta_n]
///                                                              (SP_NY(n) values)
/// States   x = [w_1 .. w_n, phi_i for every shaft with c_i > 0, a slot that stays 0,
///               ..., angle fractions, angle turn counts]       (SP_STATE_LEN(n) slots)
/// The angles theta_i' = w_i are integrated only by plants made with sp_chain_t.angles
/// set; otherwise their outputs and state slots stay 0.
#ifndef SIXPOLE_SIXPOLE_H
#define SIXPOLE_SIXPOLE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/// The real number type of the fixed-step kernel, chosen at build time: double unless
/// SP_REAL_FLOAT is defined to 1 (the float variant, for microcontrollers with a
/// single-precision FPU). Discretisation and analysis always compute in double.
///
/// Subnormal numbers: in a long chain the response of a mass far from every input decays
/// through float's subnormal range (below FLT_MIN, 1.2e-38), where x86 arithmetic, and
/// that of FPUs which take subnormals slowly or in software, is many times slower
/// (measured on x86 without flushing: float behind double from 16 masses on). The
/// library does not touch the FPU's control word (it is the program's); a program that
/// steps the float kernel should flush subnormals to zero, after sp_plant_init (the
/// coefficients are computed in double, the same either way):
/// - x86 (SSE): set MXCSR's flush-to-zero and denormals-are-zero around the stepping loop
///   and restore it after, as sixpole-sim and the Python package do
///   (tools/common/fast_float.h):
///       _mm_setcsr(_mm_getcsr() | _MM_FLUSH_ZERO_ON | _MM_DENORMALS_ZERO_ON);
///   (xmmintrin.h, pmmintrin.h);
/// - Cortex-M4F: set FPSCR.FZ (bit 24) at start-up, and FPDSCR.FZ if a step runs in an
///   interrupt handler, as the firmware example does (firmware/main.c). The M4 computes
///   subnormals in hardware; with FZ its float results are those of the host tools.
/// Then an operation's result differs from IEEE 754's gradual underflow only where it (or
/// an operand) is below FLT_MIN in magnitude, and becomes a zero of the same sign: an
/// absolute change under 1.2e-38, far below the rounding of outputs of any physical size.
/// scripts/bench times the float kernel with and without it.
#if defined(SP_REAL_FLOAT) && SP_REAL_FLOAT
typedef float sp_real_t;
#define SP_REAL_IS_FLOAT 1
#else
typedef double sp_real_t;
#define SP_REAL_IS_FLOAT 0
#endif

/// The float variant's symbols carry an _f suffix, so one program can link both
/// variants (sixpole-sim does, for --real float).
#if SP_REAL_IS_FLOAT
#define sp_status_str sp_status_str_f
#define sp_param_name sp_param_name_f
#define sp_component_validate sp_component_validate_f
#define sp_component_tf sp_component_tf_f
#define sp_component_transient sp_component_transient_f
#define sp_component_direct sp_component_direct_f
#define sp_chain_validate sp_chain_validate_f
#define sp_chain_states sp_chain_states_f
#define sp_chain_model sp_chain_model_f
#define sp_plant_init sp_plant_init_f
#define sp_plant_init_lags sp_plant_init_lags_f
#define sp_plant_init_kernel sp_plant_init_kernel_f
#define sp_plant_init_options sp_plant_init_options_f
#define sp_plant_kernel_str sp_plant_kernel_str_f
#define sp_plant_isa_str sp_plant_isa_str_f
#define sp_plant_discrete sp_plant_discrete_f
#define sp_plant_coeff_used sp_plant_coeff_used_f
#define sp_plant_check_poles sp_plant_check_poles_f
#define sp_plant_angle sp_plant_angle_f
#define sp_state_zero sp_state_zero_f
#define sp_step sp_step_f
#define sp_expm sp_expm_f
#define sp_expm_minus_identity sp_expm_minus_identity_f
#define sp_nl_elements sp_nl_elements_f
#define sp_nl_coeff_len sp_nl_coeff_len_f
#define sp_nl_init sp_nl_init_f
#define sp_step_nl sp_step_nl_f
#endif

/// SP_MAX_MASSES, the largest chain this build accepts, comes from the build's
/// configuration (CMake option SIXPOLE_MAX_MASSES, 1 to 1024, default 64): it sizes
/// sp_plant_t, sp_emu_t and the kernel's stack frame, so firmware lowers it (8) for the
/// library and itself alike by configuring the library, never with -DSP_MAX_MASSES. Host
/// programs for long chains (finite-element shaft lines) raise it: a 1024-mass plant is
/// stepped by the banded kernel, whose storage (SP_BAND_COEFF_LEN, SP_BAND_WORK_LEN) is
/// linear in n where the dense kernel's is quadratic.
#include "sixpole/config.h"

/// The type of a state slot in sp_plant_t (unsigned char while the slots fit it).
#if SP_MAX_MASSES > 127
typedef unsigned short sp_slot_t;
#else
typedef unsigned char sp_slot_t;
#endif

/// Number of inputs, outputs and states of an n-mass chain.
#define SP_NU(n) ((n) + 1)
#define SP_NY(n) (4 * (n))
#define SP_NX_MAX(n) (2 * (n))
/// Length of a state buffer: the states, one slot that stays zero (it stands in for the
/// twist of a shaft without stiffness, so the kernel needs no branch for it), then the
/// angle slots SP_X_FRACTION and SP_X_TURNS.
#define SP_STATE_LEN(n) (4 * (n) + 1)

/// Index helpers (mass and shaft numbers i are 1-based, as in the paper).
#define SP_U_TORQUE(i) ((i) - 1)
#define SP_U_W0(n) (n)
#define SP_Y_SPEED(n, i) ((i) - 1)
#define SP_Y_SHAFT(n, i) ((n) + (i) - 1)
#define SP_Y_ELASTIC(n, i) (2 * (n) + (i) - 1)
/// theta_i in rad, 2 pi (turns + fraction) rounded to sp_real_t: in float it loses
/// resolution as the turns grow (at 10^6 turns a float resolves 0.5 rad); the state keeps
/// full resolution, read it with sp_plant_angle. 0 when the plant has no angles.
#define SP_Y_ANGLE(n, i) (3 * (n) + (i) - 1)

/// State slots of the angle of mass i (1-based), in turns: the fraction (|fraction| < 1
/// after every step) and the whole-turn count (a whole number held in sp_real_t),
/// theta_i = 2 pi (turns + fraction). The kernel renormalises them every step, so the fraction's
/// resolution (2^-24 turn in float, 2^-53 in double, near a whole turn) does not decay
/// with run time. The count is exact while |turns| <= 2^24 (16 777 216 revolutions) in
/// float and 2^53 in double; beyond that it loses whole turns. A caller may write any
/// start angle there (fraction in (-1, 1), a whole number of turns).
#define SP_X_FRACTION(n, i) (2 * (n) + (i))
#define SP_X_TURNS(n, i) (3 * (n) + (i))

/// Coefficient storage of an n-mass plant, in sp_real_t elements (enough for any method;
/// sp_plant_coeff_used tells how many a given plant uses).
/// The angle rows add n (SP_NX_MAX(n) + SP_NU(n)) (5 n for the component-wise scheme),
/// the gear factors of a geared plant n more.
#define SP_COEFF_LEN(n) (((n) + SP_NX_MAX(n)) * (SP_NX_MAX(n) + SP_NU(n)) + 6 * (n))
/// Coefficient storage of a plant with lags (sp_plant_init_lags): two input
/// columns more per lagged mass, in the step and the angle rows.
#define SP_COEFF_LEN_LAGS(n) (SP_COEFF_LEN(n) + 2 * ((n) + SP_NX_MAX(n)) * (n))
/// Workspace for sp_plant_init and sp_plant_check_poles, in doubles: the exponential of
/// the chain augmented with its angles and inputs (one more row and column, so that a
/// single component's augmented system, six by six, also fits).
#define SP_WORK_LEN(n) \
    (11 * (SP_NX_MAX(n) + SP_NU(n) + (n) + 1) * (SP_NX_MAX(n) + SP_NU(n) + (n) + 1))
/// Workspace for sp_plant_init of a plant with lags: one exponential of the chain
/// augmented with its angles, lag states, inputs and lag commands.
#define SP_WORK_LEN_LAGS(n) (11 * (6 * (n) + 2) * (6 * (n) + 2))
/// The banded exact kernel (sp_kernel_banded): the largest half-bandwidth in masses it
/// keeps (a coefficient of the step between masses i and j is kept when |i - j| <= band),
/// and the chain length from which sp_plant_init considers it (below, the dense product
/// is faster: measured by scripts/bench on x86-64, the default chain at 1 ms, the dense
/// step is 1.35 times as fast at 12 masses in double and 1.3 in float; at 14 the two
/// tie in double and the banded one is 1.35 times as fast in float, at 16 1.15 and 1.25
/// times). A build with SP_MAX_MASSES below SP_BAND_MIN_MASSES has no banded kernel (sp_step
/// has no branch for it).
#define SP_BAND_MAX 32
#define SP_BAND_MIN_MASSES 14
/// A tree (sp_component_t.parent) is banded when an order of its masses puts every
/// shaft's two masses at most this many positions apart (a main line with branches of a
/// mass or two); the order is chosen at init, the band then measured as for a chain.
#define SP_BAND_TREE_REACH 3
/// Coefficient storage of a banded n-mass plant, in sp_real_t elements: four values per
/// mass and per offset -band..band (Psi = int_0^T exp(sA) ds between the mass's speed and
/// twist and the other's speed and twist rates; n rounded up to a multiple of 16, the
/// kernel's tiles), the output map and 3 n + 1 values of the chain, after up to 15
/// elements skipped so the coefficients start on a 64-byte boundary (the kernel's vector
/// loads then never straddle two cache lines, whatever the buffer's own alignment). Far
/// below SP_COEFF_LEN(n) for long chains (n = 1024: 0.27 M elements against 9.4 M).
#define SP_BAND_COEFF_LEN(n) \
    (4 * (2 * SP_BAND_MAX + 1) * (((n) + 15) / 16 * 16) + 6 * (n) + 1 + 15)
/// Workspace of sp_plant_init for a banded plant, in doubles: the banded exponential's
/// matrices (4 n rows each) and the coefficients in double.
#define SP_BAND_ROWS(n) (4 * (n))
#define SP_BAND_WORK_LEN(n)                                                            \
    (SP_BAND_ROWS(n) * (2 * (2 * (8 * SP_BAND_MAX + 6) + 1) +                          \
                        3 * (2 * (4 * SP_BAND_MAX + 3) + 1) + 1) +                     \
     SP_BAND_COEFF_LEN(n))
/// Workspace for sp_expm on an n-by-n matrix, in doubles.
#define SP_EXPM_WORK_LEN(n) (7 * (n) * (n))

/// Status codes. Failing calls return a negative status; SP_WARN_* are positive and mean
/// the result is usable but deserves attention.
typedef enum {
    SP_OK = 0,
    SP_WARN_POLES = 1,        ///< a pole lies onto or outside the unit circle (from
                              ///< sp_plant_init: rounding to sp_real_t put it there)
    SP_WARN_UNSTABLE = 2,     ///< the component-wise scheme is unstable at this step (its coupling)
    SP_ERR_ARGUMENT = -1,     ///< a null pointer or an out-of-range enum or index
    SP_ERR_COUNT = -2,        ///< number of masses below 1 or above SP_MAX_MASSES
    SP_ERR_STORAGE = -3,      ///< a caller buffer is too short for this chain
    SP_ERR_PARAMETER = -4,    ///< a component parameter is invalid (see sp_diag_t)
    SP_ERR_STEP = -5,         ///< step not positive and finite
    SP_ERR_NUMERIC = -6       ///< discretisation failed (singular system or overflow)
} sp_status_t;

/// Which parameter a diagnostic refers to.
typedef enum {
    sp_param_none = 0,
    sp_param_inertia,
    sp_param_stiffness,
    sp_param_damping,
    sp_param_friction,
    sp_param_step,
    sp_param_count,
    sp_param_gear,            ///< sp_component_t.gear_ratio
    sp_param_parent,          ///< sp_component_t.parent (or a tree given to a method
                              ///< that needs a straight chain)
    sp_param_lag,             ///< a lag time constant of sp_plant_init_lags: negative,
                              ///< not finite, or given to a method other than zoh
    sp_param_backlash,        ///< sp_component_t.backlash_rad
    sp_param_coulomb,         ///< sp_component_t.coulomb_nm (or more nonlinear elements
                              ///< than SP_NL_MAX_ELEMENTS)
    sp_param_stiction,        ///< sp_component_t.stiction_nm
    sp_param_isa              ///< sp_plant_options_t.isa_limit: neither a level of
                              ///< sp_isa_t nor SP_ISA_AUTO
} sp_param_t;

/// Where a failing call found the problem: the mass (1-based, 0 when no mass is at
/// fault) and the parameter.
typedef struct {
    int mass;
    sp_param_t param;
} sp_diag_t;

/// Static English text for a status and for a parameter; never NULL ("unknown status"
/// for a value that is not a status). Cost: O(1); stack: none beyond the call.
const char *sp_status_str(int status);
const char *sp_param_name(sp_param_t param);

/// One six-pole component: mass i and the shaft joining it to mass i-1 (or to its
/// parent). The last two members default to a straight, ungeared chain when left zero,
/// so a {I, c, b, d} initialiser means what it always did.
typedef struct {
    double inertia_kg_m2;      ///< I_i > 0
    double stiffness_nm_rad;   ///< c_i >= 0 of shaft i
    double damping_nms_rad;    ///< b_i >= 0 of shaft i (internal viscous damping)
    double friction_nms_rad;   ///< d_i >= 0 on mass i (external viscous friction)
    double gear_ratio;         ///< r_i of the ideal gear between the parent and shaft i:
                               ///< the shaft's driving end turns at w_p / r_i and the
                               ///< parent feels M_i / r_i; r_i < 0 reverses. 0 means no
                               ///< gear (r_i = 1); any other finite value is a ratio
    int parent;                ///< mass number (1-based) whose speed drives shaft i, below
                               ///< i; 0 means the previous mass (the speed source w_0 for
                               ///< mass 1), so the masses form a tree rooted at mass 1
    double backlash_rad;       ///< g_i >= 0, the total gap of shaft i at its driving end
                               ///< (needs c_i > 0); 0: no backlash. See sp_nl_init
    double coulomb_nm;         ///< Mf_i >= 0, Coulomb friction on mass i; 0: none
    double stiction_nm;        ///< Ms_i >= Mf_i, the largest torque that holds mass i at
                               ///< rest; 0 means Ms_i = Mf_i
} sp_component_t;

/// Checks one component. Returns SP_OK or SP_ERR_PARAMETER with diag->param set
/// (diag->mass is left as the caller set it). Zero, negative or non-finite inertia,
/// negative or non-finite stiffness, damping or friction, a non-finite gear ratio, a
/// negative or non-finite backlash or one on a shaft without stiffness, a negative or
/// non-finite Coulomb torque, and a stiction torque that is negative, non-finite or
/// (when not 0) below the Coulomb torque are invalid (the parent needs the component's place in the chain: sp_chain_validate checks
/// it). A null c gives SP_ERR_ARGUMENT; diag may be NULL; on success diag->param is
/// sp_param_none. Cost: O(1); stack: a few words.
sp_status_t sp_component_validate(const sp_component_t *c, sp_diag_t *diag);

/// A complex number, so the library needs no <complex.h> (absent in freestanding C).
typedef struct {
    double re;
    double im;
} sp_complex_t;

/// Elements of a component's 3-by-3 transfer matrix W(s) and of its transient and direct
/// terms (sp_component_tf, sp_component_transient, sp_component_direct), row-major.
#define SP_COMPONENT_TF_LEN 9

/// The component's transfer matrix W(s) of eq. (19), row-major in w[9]: rows are the
/// outputs (w_i, M_{i-1,i}, M_ic), columns the inputs (w_{i-1}, M_{i,i+1}, M_i), the
/// paper's sign convention (M_{i,i+1} and the load M_i resist the mass). With a gear the
/// first input is the parent's own speed (the first column carries the factor 1 / r_i),
/// and M_{i,i+1} is the moment every next shaft exerts on mass i, in mass i's
/// coordinates (their moments divided by their ratios); the parent does not enter. With c = 0 the
/// common factor s of B(s) and every numerator is cancelled, so W(0) is finite and the
/// only pole is s = -(d+b)/I. An element whose numerator vanishes identically is exactly
/// +0; at a pole an element is {HUGE_VAL, 0}. The component must be valid; with c or w
/// NULL nothing is written. Cost: O(1); stack: under 100 bytes.
void sp_component_tf(const sp_component_t *c, sp_complex_t s,
                     sp_complex_t w[SP_COMPONENT_TF_LEN]);

/// Kinds of transient function.
typedef enum {
    sp_transient_step = 0,    ///< h_ij(t) = L^-1[W_ij(s)/s]
    sp_transient_impulse = 1  ///< g_ij(t) = L^-1[W_ij(s)] without delta terms
} sp_transient_kind_t;

/// The nine transient functions of a valid component at time t >= 0, in closed form,
/// row-major in f[9]. For the impulse kind, element (2,1) excludes its direct term
/// b_i delta(t); sp_component_direct gives that coefficient. Accurate in every damping
/// regime and across their boundaries, including c = 0. Returns SP_OK; SP_ERR_ARGUMENT
/// for a null pointer, t < 0, non-finite t or an unknown kind; SP_ERR_PARAMETER for an
/// invalid component; f is written only on SP_OK. Cost: O(1), at most four libm calls
/// and a 20-term series; stack: about 400 bytes.
sp_status_t sp_component_transient(const sp_component_t *c, sp_transient_kind_t kind, double t,
                                   double f[SP_COMPONENT_TF_LEN]);

/// Direct (feedthrough) terms of W(s): d[9] row-major, all zero but d[3] = b_i / r_i (all zero
/// when c is NULL; nothing is written when d is NULL). Cost: O(1). Cannot fail.
void sp_component_direct(const sp_component_t *c, double d[SP_COMPONENT_TF_LEN]);

/// How the chain is discretised.
typedef enum {
    sp_method_zoh = 0,       ///< exact under a zero-order hold on the inputs (default)
    sp_method_tustin = 1,    ///< trapezoidal rule, for comparison
    sp_method_component = 2  ///< Lutskiv and Stasenko's component-wise scheme, O(n) per step;
                             ///< defined for a straight chain (gears allowed, no parents)
} sp_method_t;

/// A chain: n_masses components, component 0 being mass 1. angles = 1 makes the plant
/// also integrate the absolute angle of every mass (theta_i' = w_i); 0 (the default of a
/// {components, n} initialiser) leaves the plant as it was, bit for bit, at the cost of
/// one predictable branch and n zero outputs more per step.
typedef struct {
    const sp_component_t *components;
    int n_masses;
    int angles;
} sp_chain_t;

/// Checks a chain. Returns SP_OK, SP_ERR_COUNT, SP_ERR_PARAMETER (diag naming the mass
/// and parameter at fault; diag may be NULL) or SP_ERR_ARGUMENT (chain or its components
/// NULL, or angles neither 0 nor 1). A parent outside 0..i-1 for mass i (1-based; 0 only
/// for mass 1) is sp_param_parent: naming an earlier mass keeps the graph a tree rooted
/// at mass 1. Cost: O(n); stack: under 100 bytes.
sp_status_t sp_chain_validate(const sp_chain_t *chain, sp_diag_t *diag);

/// Number of states of a valid chain: n plus one per shaft with c_i > 0 (a count, not a
/// status: the chain must be valid and non-NULL). Cost: O(n).
int sp_chain_states(const sp_chain_t *chain);

/// The continuous state-space model x' = A x + B u of a valid chain, row-major, with
/// a[nx*nx] and b[nx*SP_NU(n)], nx = sp_chain_states(chain). Returns nx, or a negative
/// sp_status_t: that of sp_chain_validate, or SP_ERR_ARGUMENT for a or b NULL (diag may be
/// NULL). Cost: O(nx^2) stores; stack: about 100 bytes.
int sp_chain_model(const sp_chain_t *chain, double *a, double *b, sp_diag_t *diag);

/// The kernel a zoh plant steps with (sp_plant_t.kernel). dense: the product of the full
/// step matrix, nx (nx + n + 1) multiply-adds. banded: x += Psi (A x + B u) with
/// Psi = int_0^T exp(sA) ds (exactly the zoh step: Ad - I = Psi A, Bd = Psi B) kept only
/// between masses at most sp_plant_t.band apart (the exponential of a chain decays away
/// from its diagonal), applied sp_plant_t.substeps times with the input held, about
/// (4 n (2 band + 1) + 10 n) substeps multiply-adds; what it drops is bounded by
/// sp_plant_t.trunc_bound. auto (a request only): sp_plant_init chooses.
typedef enum {
    sp_kernel_dense = 0,
    sp_kernel_banded = 1,
    sp_kernel_auto = 2
} sp_kernel_t;

/// The instruction-set level of a banded plant's step (sp_plant_t.isa). A host build for
/// x86-64 with gcc or clang compiles the banded step three times (CMake option
/// SIXPOLE_DISPATCH, on by default there; see README.md): for the baseline (SSE2), for
/// x86-64-v3 (AVX2, FMA) and for x86-64-v4 (AVX-512), and sp_plant_init takes the highest
/// level the CPU has (the compiler's cpuid check), once, writing the coefficients in that
/// level's layout; sp_plant_init_options takes no higher than a given limit (the baseline
/// for the same bits on every machine). Every other build (firmware, cross builds,
/// SIXPOLE_NATIVE, which compiles everything for the build machine) has the baseline only,
/// its target's own.
/// The levels round differently in the last bits (v3 and v4 fuse multiply-adds): results
/// are the same bit for bit on one machine and build, and agree to rounding (about 1e-15
/// relative a step) between machines of different levels. The dense step is compiled for
/// the levels too, for zoh straight chains of 3 to 16 masses without gears or lags (each
/// row summed in four partial sums of fused multiply-adds; v3 and v4 the same bits); its
/// coefficients are the same at every level, and every other dense plant (and any plant
/// a caller fills in without `isa`, such as sixpole-gen's) steps at the baseline.
typedef enum {
    sp_isa_baseline = 0,
    sp_isa_x86_64_v3 = 1,
    sp_isa_x86_64_v4 = 2
} sp_isa_t;
/// The limit that means none, for sp_plant_options_t.isa_limit: the level sp_plant_init
/// chooses (the highest the CPU has). Not a level a plant holds, so outside sp_isa_t's
/// named values (a switch over sp_isa_t needs no case for it).
#define SP_ISA_AUTO ((sp_isa_t)3)

/// A discretised plant. Holds sizes and a pointer to coefficients, which may be shared
/// by any number of states (and may be constant data generated by sixpole-gen).
///
/// Coefficient layout (nx = n_states, nu = SP_NU(n)):
///  - zoh, tustin: [E F] column by column (E = Ad - I, F = Bd; element (r, c) at
///    c * nx + r, the F columns following the E columns), then the output map;
///  - component: for each component i, ten values [E_ww E_wp F_w(w_{i-1}) F_w(M_{i+1})
///    F_w(tau_i) E_pw E_pp F_p(w_{i-1}) F_p(M_{i+1}) F_p(tau_i)] of its own increment form
///    (w = w_i, p = phi_i), then the output map;
///  - output map: c_1..c_n, then b_1..b_n, then for a geared plant g_1..g_n (g_i = 1/r_i;
///    the component scheme's coefficients already carry them);
///  - with angles, the angle block: the increment of every angle over the step in turns,
///    a linear map of the state and the input at the start of the step. zoh and tustin:
///    [G H] column by column (n rows; G's nx columns, then H's nu), from the exact
///    integral of w over the step under the zero-order hold (the exponential of the chain
///    augmented with the angles, in double) or from the trapezoidal rule; component: five
///    values per component [w_i phi_i w_{i-1} M_{i+1} tau_i], the same rule as the
///    scheme's speeds (the component's own exponential with its angle as a third state,
///    its neighbours' w_{i-1} and M_{i+1} held over the step).
typedef struct {
    int n_masses;
    int n_states;
    sp_method_t method;
    int angles;                           ///< 1: the plant integrates the angles
    double step_s;
    const sp_real_t *coeff;               ///< SP_COEFF_LEN(n_masses) elements
    sp_slot_t twist[SP_MAX_MASSES];       ///< state slot of phi_i, or n_states if c_i = 0
    int geared;                           ///< 1: some shaft has a gear or a parent other
                                          ///< than the previous mass (0 when left out of
                                          ///< an initialiser: a straight ungeared chain)
    sp_slot_t parent[SP_MAX_MASSES];      ///< geared plants: state slot of the speed that
                                          ///< drives shaft i (0-based parent; unused for
                                          ///< shaft 1, which w_0 drives)
    int n_lags;                           ///< L, the masses with a lag (sp_plant_init_lags);
                                          ///< the plant takes SP_NU(n) + 2 L inputs. 0
                                          ///< (sp_plant_init): none
    sp_kernel_t kernel;                   ///< dense (0: any plant left out of an
                                          ///< initialiser) or banded
    int band;                             ///< banded: half-bandwidth in masses
    int substeps;                         ///< banded: sub-steps of h / substeps per step
                                          ///< (0 or 1: one)
    int band_skip;                        ///< banded: leading elements of coeff left
                                          ///< unused (at most 15) so that the kernel's
                                          ///< coefficient rows start on 64-byte lines
    double trunc_bound;                   ///< banded: bound on what the band drops, per
                                          ///< (sub-)step: with the diagonal scalings D,
                                          ///< D_v the init chose (powers of two),
                                          ///< |D (x' - x'_exact)| <= trunc_bound
                                          ///< |D_v (A x + B u)| (max norms, rounding
                                          ///< aside; the bound holds for the whole
                                          ///< exp([[A I] [0 0]] T) in D-scaled form);
                                          ///< 0 for dense
    int band_tree;                        ///< banded: 1 when the kernel steps a tree's
                                          ///< masses in `order` (0: mass order)
    sp_slot_t order[SP_MAX_MASSES];       ///< banded trees: the mass (0-based) at each
                                          ///< position of the kernel's order, chosen at
                                          ///< init so that a shaft's two masses are at
                                          ///< most SP_BAND_TREE_REACH positions apart;
                                          ///< state, inputs and outputs keep mass order
    sp_slot_t order_parent[SP_MAX_MASSES]; ///< banded trees: 1 + the position of the
                                          ///< parent of the mass at position q (0: w_0)
    sp_isa_t isa;                         ///< the instruction-set level of the step,
                                          ///< chosen at init (sp_isa_t): banded plants
                                          ///< (their coefficients are in its layout) and
                                          ///< dense zoh chains without gears or lags of 3
                                          ///< to 16 masses (the layout is the same at
                                          ///< every level); baseline for the other dense
                                          ///< plants and when left out of an initialiser
    int dense_chain;                      ///< dense: n for a straight chain without gears
                                          ///< or lags whose first mass is free and whose
                                          ///< other shafts are all elastic (n_states =
                                          ///< 2 n - 1), which steps through code compiled
                                          ///< for its size where the build has it; 0 for
                                          ///< every other plant and when left out of an
                                          ///< initialiser (the general path, same bits)
} sp_plant_t;

/// Discretises a chain for step step_s with the given method into caller storage
/// (storage_len >= SP_COEFF_LEN(n) sp_real_t elements; work_len >= SP_WORK_LEN(n)
/// doubles, used only during the call; or the banded sizes SP_BAND_COEFF_LEN(n) and
/// SP_BAND_WORK_LEN(n), see sp_plant_init_kernel, which chooses the kernel: this is
/// sp_plant_init_kernel with sp_kernel_auto, so a zoh plant of a chain or a tree of
/// SP_BAND_MIN_MASSES masses or more, without angles, may come out banded). Coefficients
/// are computed in double and stored
/// in increment form x[k+1] = x[k] + E x[k] + F u[k] (E = Ad - I formed without
/// cancellation). In the float variant the rounded plant is checked for poles that left
/// the unit disc: SP_WARN_POLES says so and the plant is still initialised. The
/// component-wise scheme is checked in both variants: holding the neighbours' moments
/// over a step can make it unstable where the exact chain is not (the default two-mass
/// plant at 1 ms is), which SP_WARN_UNSTABLE reports.
/// Returns SP_OK, a positive warning or a negative status with diag (may be NULL) naming
/// the mass and parameter at fault: SP_ERR_ARGUMENT (plant, chain, storage or work NULL,
/// or an unknown method), SP_ERR_COUNT, SP_ERR_PARAMETER, SP_ERR_STEP, SP_ERR_STORAGE or
/// SP_ERR_NUMERIC; on failure *plant is not usable. Cost: O(n^3) for zoh and tustin, O(n)
/// for component (plus an O(n^3) eigenvalue computation for the checks above); stack:
/// under 1 KB (x86-64, measured with -fstack-usage), the matrices live in work.
sp_status_t sp_plant_init(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                          sp_method_t method, sp_real_t *storage, size_t storage_len,
                          double *work, size_t work_len, sp_diag_t *diag);

/// sp_plant_init for a chain whose masses have a first-order lag between their torque
/// command and the torque on the mass (a drive's current loop, sixpole/drive.h):
/// lag_time_constant_s holds n values in s, 0 for a mass without one (NULL: none, which is
/// sp_plant_init). The plant is discretised with the lag states appended, so command ->
/// lag -> chain is exact under the zero-order hold. It then takes SP_NU(n) + 2 L inputs for
/// the L = n_lags lagged masses: the n torques acting on the masses directly, w_0, the
/// command into each lag, then each lag's state at the start of the step (lags in
/// ascending mass order); the lag states' own update is the caller's (sp_drive_t keeps
/// them). Storage: SP_COEFF_LEN_LAGS(n) and work SP_WORK_LEN_LAGS(n) when L > 0. Only
/// sp_method_zoh takes lags: another method, or a time constant negative or not finite,
/// is SP_ERR_PARAMETER with sp_param_lag and the mass. Otherwise as sp_plant_init; with no
/// lag the plant is the same, bit for bit. Cost: one exponential of size nx + n + 3 L +
/// n + 1 (O((n + L)^3)); the kernel is dense (the banded one has no lag states).
sp_status_t sp_plant_init_lags(sp_plant_t *plant, const sp_chain_t *chain,
                               const double *lag_time_constant_s, double step_s,
                               sp_method_t method, sp_real_t *storage, size_t storage_len,
                               double *work, size_t work_len, sp_diag_t *diag);
/// sp_plant_init with a choice of kernel for a zoh plant of a chain or a tree (gears
/// allowed): sp_kernel_dense (exactly sp_plant_init's dense plant), sp_kernel_banded or
/// sp_kernel_auto (what sp_plant_init does). A banded plant needs storage_len >=
/// SP_BAND_COEFF_LEN(n) and work_len >= SP_BAND_WORK_LEN(n) (a dense one SP_COEFF_LEN(n)
/// and SP_WORK_LEN(n)). auto chooses banded for a zoh plant without angles, n >=
/// SP_BAND_MIN_MASSES, when its step costs less than the dense one's and the band met the
/// tolerance (truncation at rounding level, 4 DBL_EPSILON); otherwise dense (when the
/// storage for dense is too short, banded whatever its cost). A straight ungeared chain
/// of up to 16 masses whose dense step runs above the baseline level (sp_isa_t) stays
/// dense under auto: measured faster there than the band. A tree is stepped in an
/// order of its masses (sp_plant_t.order: the given one, depth-first with the smallest
/// branch first, or breadth-first, whichever puts a shaft's masses closest), its band in
/// positions of that order; a tree no order brings within SP_BAND_TREE_REACH (a star, say)
/// is dense only, a banded request SP_ERR_ARGUMENT with sp_param_parent. Angles, the
/// tustin and component methods are dense only (a banded request gives SP_ERR_ARGUMENT).
/// The banded discretisation is a scaling-and-squaring exponential on banded matrices in
/// per-mass state order, each truncation measured exactly (a-posteriori) and summed into
/// trunc_bound with the growth of the squarings: O(n band^2 squarings), no O(n^3) step;
/// the pole check of the float variant runs for banded plants of at most 128 masses.
/// Returns as sp_plant_init.
sp_status_t sp_plant_init_kernel(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                                 sp_method_t method, sp_kernel_t kernel, sp_real_t *storage,
                                 size_t storage_len, double *work, size_t work_len,
                                 sp_diag_t *diag);

/// What sp_plant_init_options takes beyond sp_plant_init's arguments. Initialise it with
/// SP_PLANT_OPTIONS_DEFAULT (sp_plant_init's choices) and change what differs, so a
/// member added later keeps its default in existing code:
///     sp_plant_options_t opt = SP_PLANT_OPTIONS_DEFAULT;
///     opt.isa_limit = sp_isa_baseline;
typedef struct {
    const double *lag_time_constant_s; ///< n values in s, 0 for a mass without a lag, as
                                       ///< for sp_plant_init_lags; NULL: no lags
    sp_kernel_t kernel;                ///< as for sp_plant_init_kernel (auto: its choice)
    sp_isa_t isa_limit;                ///< the highest instruction-set level the step may
                                       ///< use (SP_ISA_AUTO: no limit, see below)
} sp_plant_options_t;
#define SP_PLANT_OPTIONS_DEFAULT {NULL, sp_kernel_auto, SP_ISA_AUTO}

/// The whole family in one call: sp_plant_init with lags (as sp_plant_init_lags), a
/// choice of kernel (as sp_plant_init_kernel) and a limit on the instruction-set level of
/// the step (sp_isa_t). options NULL is SP_PLANT_OPTIONS_DEFAULT, which is sp_plant_init
/// bit for bit; with lags and auto it is sp_plant_init_lags, with no lags
/// sp_plant_init_kernel.
/// The step takes the highest level that both the CPU and isa_limit allow (recorded in
/// sp_plant_t.isa, named by sp_plant_isa_str): a limit above what the CPU has is not an
/// error, the CPU's best is taken. Levels round differently in the last bits (see
/// sp_isa_t), so the limit is how results are made identical across machines:
/// sp_isa_baseline gives, on every x86-64 machine, the bits of a build without
/// SIXPOLE_DISPATCH (whose only level is the baseline, so any valid limit is accepted
/// there and changes nothing) and of every other front end run at the baseline; the cost
/// is speed (the banded step at 64 masses about 2.3 times slower in double on an AVX-512
/// CPU: README.md, Benchmarks). The limit applies to the step's instruction-set level in
/// general: the banded step's and the short dense chains' (see sp_isa_t).
/// Returns as sp_plant_init_lags and sp_plant_init_kernel, and SP_ERR_ARGUMENT with
/// sp_param_isa in diag for an isa_limit that is neither a level nor SP_ISA_AUTO (an
/// unknown kernel is SP_ERR_ARGUMENT too). Cost: as theirs; the level is chosen once
/// (cpuid, cached by the compiler's runtime).
sp_status_t sp_plant_init_options(sp_plant_t *plant, const sp_chain_t *chain, double step_s,
                                  sp_method_t method, const sp_plant_options_t *options,
                                  sp_real_t *storage, size_t storage_len, double *work,
                                  size_t work_len, sp_diag_t *diag);

/// "dense" or "banded" for the plant's kernel (static text; "dense" for NULL).
const char *sp_plant_kernel_str(const sp_plant_t *plant);

/// The instruction set the plant's step runs with, for diagnostics (static text):
/// "x86-64-v4" or "x86-64-v3" for a plant at those levels (sp_plant_t.isa: banded plants
/// and short dense chains),
/// otherwise the build's own code: "native" in a SIXPOLE_NATIVE build, "baseline" in any
/// other (also for NULL).
const char *sp_plant_isa_str(const sp_plant_t *plant);

/// Number of coefficients the plant uses (at most SP_COEFF_LEN(n_masses)); the plant must
/// be initialised. Cost: O(1).
size_t sp_plant_coeff_used(const sp_plant_t *plant);

/// Ad and Bd of a zoh or tustin plant as doubles (ad[nx*nx], bd[nx*SP_NU(n)], row-major),
/// from the stored coefficients. For the component method, the step matrix of the whole
/// coupled scheme. Returns SP_OK or SP_ERR_ARGUMENT (a NULL pointer, or a plant without
/// coefficients). Cost: O(nx^2); stack: about 3.2 KB with SP_MAX_MASSES 64 (a row of the
/// step matrix per state), so firmware with a small stack calls it only off the step path.
sp_status_t sp_plant_discrete(const sp_plant_t *plant, double *ad, double *bd);

/// Largest |lambda| - 1 over the eigenvalues of the plant's stored (rounded) step
/// matrix, computed in double from the increment E so the margin is not lost to
/// rounding. Writes it to *excess; a positive value means a growing mode. work needs
/// SP_WORK_LEN(n) doubles. The eigenvalues come from balancing, reduction to Hessenberg
/// form and the Francis double-shift QR iteration, bounded at 40 sweeps between two
/// deflations (40 n_states in all). Returns SP_OK, SP_WARN_POLES (excess > 0 beyond what
/// the eigenvalue computation can resolve: 64 n_states ulps of the largest |lambda - 1|),
/// SP_ERR_ARGUMENT (a NULL pointer), SP_ERR_STORAGE (work_len too short) or SP_ERR_NUMERIC
/// (the iteration did not converge within its bound, or a non-finite coefficient; *excess
/// is then unchanged). Cost: about 10 n_states^3 flops; stack: under 0.5 KB, the matrices
/// live in work.
sp_status_t sp_plant_check_poles(const sp_plant_t *plant, double *excess, double *work,
                                 size_t work_len);

/// Sets a state buffer (SP_STATE_LEN(n) elements) to the zero state (all angles 0). Both
/// pointers must be valid. Cost: O(n). Cannot fail by contract.
void sp_state_zero(const sp_plant_t *plant, sp_real_t *x);

/// The angle of mass (1-based) in state x of a plant with angles: the whole-turn count in
/// *turns and the fraction of a turn in *fraction, so theta = 2 pi (*turns + *fraction)
/// rad with the full resolution of the state. |fraction| < 1 and it may have either sign
/// whatever the count's: the count moves only when the fraction reaches a whole turn
/// (truncation), so an angle swinging about a whole turn does not toggle it. Returns
/// SP_OK; SP_ERR_ARGUMENT for a null pointer, a plant without angles or a mass outside
/// 1..n; SP_ERR_NUMERIC when the count does not fit a
/// long (possible only in double, beyond 2^31 turns where long has 32 bits) or the state
/// is not a valid angle (not finite, or a fraction of a whole turn or more, which only a
/// diverged run leaves); the outputs are written only on SP_OK. Cost: O(1); stack: a few
/// words.
sp_status_t sp_plant_angle(const sp_plant_t *plant, const sp_real_t *x, int mass, long *turns,
                           double *fraction);

/// One fixed step: writes the outputs at the current instant (with the direct terms of
/// input u) to y[SP_NY(n)], then advances x by one step with u held over it.
/// u has SP_NU(n) elements (SP_NU(n) + 2 n_lags for a plant with lags: sp_plant_init_lags). No allocation, no branch on data; cannot fail by contract.
/// Cost: (n_states) * (n_states + n + 1) multiply-adds for zoh and tustin, O(n) for
/// component, the same for a tree or a geared chain as for a straight chain of as many
/// masses and states (their outputs cost one multiply and one indexed load per mass more); with angles, n (n_states + n + 1) more for zoh and tustin (5 n for
/// component) and a truncating conversion per mass that moves whole turns from the
/// fraction to the count. Reentrant for distinct states. No pointer may be NULL (the
/// contract is checked once, at sp_plant_init). Stack: the increment of the state, about
/// 1 KB with SP_MAX_MASSES 64 (x86-64; SP_MAX_MASSES 8 cuts it to about 130 bytes).
/// A banded plant (sp_plant_t.kernel) costs 4 n (2 band + 1) + 10 n multiply-adds per
/// sub-step and its outputs, no branch on data either (vectorised by gcc and clang, at the
/// instruction-set level init chose, sp_plant_t.isa: with gcc on x86-64 with AVX-512, the
/// x86-64-v4 step of a default host build is 2.25 times the baseline's speed at 64 masses
/// in double and 1.55 at 1024, as fast as a SIXPOLE_NATIVE build, bench/lib/bench_long.c;
/// one switch on that field per step); stack: five vectors of about
/// SP_MAX_MASSES + 2 SP_BAND_MAX values, about 3 KB with SP_MAX_MASSES 64 and 42 KB with
/// 1024 (double).
/// A build with SP_MAX_MASSES below SP_BAND_MIN_MASSES has no banded path at all.
void sp_step(const sp_plant_t *plant, sp_real_t *x, const sp_real_t *u, sp_real_t *y);

/// Piecewise-linear elements: backlash in shafts, Coulomb friction and stiction on masses.
///
/// Physics and signs (phi_i the twist of shaft i, s = +1 or -1 the side in contact):
///  - backlash g_i on shaft i (total gap at its driving end, half gap h_i = g_i / 2): in
///    contact when |phi_i| > h_i, where M_i = c_i (phi_i - s h_i) + b_i (g w_p - w_i) and
///    Mc_i = c_i (phi_i - s h_i), s = sign(phi_i); in the gap, |phi_i| <= h_i, M_i = Mc_i
///    = 0 (damping acts only in contact). Contact is geometric: it is made and lost where
///    |phi_i| = h_i, so the elastic moment is continuous and an impact removes energy only
///    through b_i.
///  - Coulomb friction Mf_i and stiction Ms_i on mass i: while w_i != 0 the mass feels
///    -Mf_i sign(w_i). H_i, the torque needed to hold the mass at rest (every other torque
///    on it with w_i = 0: M_i - sum of g_j M_j over its children + tau_i), decides the rest:
///    a mass whose speed reaches 0 sticks (w_i = 0 exactly, held by -H_i) when
///    |H_i| <= Ms_i, and otherwise slides on in the direction of H_i; a stuck mass breaks
///    away, in the direction of H_i, when |H_i| exceeds Ms_i. Since |H_i| > Ms_i >= Mf_i
///    at every break-away, the mass accelerates away from rest and cannot chatter.
/// Between events the plant is linear: each combination of (shaft in contact or in the
/// gap) and (mass sliding or stuck), a mode, has its exact zero-order-hold exponential
/// computed at init, with the signs s and the constants -s h_i, -s Mf_i as extra inputs.
/// A state buffer keeps its layout (SP_STATE_LEN); the mode is read from it at the start
/// of each step (w_i = 0 exactly: stuck, unless |H_i| > Ms_i; |phi_i| > h_i: contact).
///
/// At most SP_NL_MAX_ELEMENTS elements (each shaft with backlash, each mass with Coulomb
/// friction or stiction, is one), so at most 2^4 = 16 modes.
#define SP_NL_MAX_ELEMENTS 4
#define SP_NL_MAX_MODES (1 << SP_NL_MAX_ELEMENTS)
/// Events (contact made or lost, a mass sticking, breaking away or reversing) handled in
/// one step; sp_step_nl reports SP_NL_CAPPED when more fall in a step.
#define SP_NL_MAX_EVENTS 4
/// Sub-step ladder: levels L (SP_NL_MIN_LEVELS <= L <= SP_NL_MAX_LEVELS), the least with
/// rho h <= 1/16 at the finest sub-step h = T / 2^L, where rho = ||(|A|)^2||_1^(1/2) bounds
/// the rate of every mode (|A| the elementwise magnitude of the all-contact, all-sliding
/// matrix, which bounds every mode's). Events are bracketed to one sub-step by bisection on
/// the ladder (exponentials at T / 2^j, j = 0..L) and then located inside it by regula
/// falsi (Illinois, SP_NL_REFINE iterations) on the event function, the state at a
/// fraction of h from a Taylor polynomial of SP_NL_TAYLOR_TERMS terms of the mode's
/// exp(A theta h) (truncation about (1/16)^7 / 7! relative).
#define SP_NL_MIN_LEVELS 4
#define SP_NL_MAX_LEVELS 20
#define SP_NL_REFINE 4
#define SP_NL_TAYLOR_TERMS 6
/// The return value of sp_step_nl when more than SP_NL_MAX_EVENTS events fell in the
/// step: the first SP_NL_MAX_EVENTS were located, the rest of the step ran in the mode
/// they left (its state is still consistent: stuck speeds stay 0), the next step reads
/// the mode afresh.
#define SP_NL_CAPPED (SP_NL_MAX_EVENTS + 1)

/// Rows R = nx + n (the states and the angle increments) and columns C = R + nu + k of
/// one mode's coefficient block, for n masses and k elements (nx <= 2 n).
#define SP_NL_ROWS(n) (3 * (n))
#define SP_NL_COLS(n, k) (SP_NL_ROWS(n) + SP_NU(n) + (k))
/// Coefficients of a plant with n masses, k elements and L levels, in sp_real_t elements
/// (an upper bound; sp_nl_coeff_len gives the exact count): the output map (3 n), then
/// per mode the continuous matrix times h, the L + 1 exponentials minus I, and k rows of
/// holding torques.
#define SP_NL_COEFF_LEN(n, k, levels) \
    (3 * (n) + (1 << (k)) * (((levels) + 2) * SP_NL_ROWS(n) + (k)) * SP_NL_COLS(n, k))
/// Workspace for sp_nl_init, in doubles.
#define SP_NL_WORK_LEN(n) \
    (10 * SP_NL_COLS(n, SP_NL_MAX_ELEMENTS) * SP_NL_COLS(n, SP_NL_MAX_ELEMENTS))

/// Kinds of element.
typedef enum {
    sp_nl_backlash = 0,  ///< the gap of a shaft
    sp_nl_friction = 1   ///< Coulomb friction and stiction on a mass
} sp_nl_kind_t;

/// One element: its kind, its mass (0-based), its state slot (the shaft's twist or the
/// mass's speed) and its constants in sp_real_t.
typedef struct {
    sp_nl_kind_t kind;
    int mass;
    int slot;
    sp_real_t half_gap;   ///< h_i = g_i / 2, rad (backlash)
    sp_real_t coulomb;    ///< Mf_i, N m (friction)
    sp_real_t stiction;   ///< Ms_i (Mf_i when the component gives 0), N m (friction)
} sp_nl_element_t;

/// A plant with piecewise-linear elements, stepped by sp_step_nl. The coefficients are
/// caller storage (sp_nl_coeff_len elements), shareable by any number of states.
typedef struct {
    int n_masses;
    int n_states;                         ///< nx, as sp_chain_states
    int angles;
    int n_elements;                       ///< k, 1..SP_NL_MAX_ELEMENTS
    int levels;                           ///< L of the sub-step ladder
    int scan;                             ///< the longest sub-step the event tests span,
                                          ///< T / 2^scan with rho T / 2^scan <= 4 (0 for
                                          ///< the default plant at 1 ms: a step)
    int rows;                             ///< R = nx + n angles
    int cols;                             ///< C = R + nu + k
    double step_s;
    sp_nl_element_t element[SP_NL_MAX_ELEMENTS];
    int backlash_of[SP_MAX_MASSES];       ///< element of shaft i's gap, or -1
    unsigned char twist[SP_MAX_MASSES];   ///< state slot of phi_i, n_states without one
    unsigned char drive[SP_MAX_MASSES];   ///< slot of the speed driving shaft i in the
                                          ///< step's vector (w_0's for shaft 1)
    const sp_real_t *coeff;
} sp_nl_t;

/// Number of piecewise-linear elements of a chain (may exceed SP_NL_MAX_ELEMENTS; 0 for a
/// linear chain or NULL). Cost: O(n).
int sp_nl_elements(const sp_chain_t *chain);

/// Exact number of coefficients sp_nl_init needs for this chain and step, or 0 when it
/// would fail (invalid chain or step, no element or too many, a step so long that the
/// ladder would need more than SP_NL_MAX_LEVELS levels, a NULL pointer or work_len below
/// SP_NL_WORK_LEN(n) doubles, used only during the call). Cost: O(R^3); stack: under 2 KB.
size_t sp_nl_coeff_len(const sp_chain_t *chain, double step_s, double *work, size_t work_len);

/// Discretises every mode of a chain with 1..SP_NL_MAX_ELEMENTS elements at step step_s
/// (exact zero-order hold, computed in double, rounded once to sp_real_t) into storage
/// (storage_len >= sp_nl_coeff_len; work_len >= SP_NL_WORK_LEN(n) doubles, used only
/// during the call). Gears and parents are allowed. Returns SP_OK or a negative status
/// with diag (may be NULL): SP_ERR_ARGUMENT (a NULL pointer), SP_ERR_COUNT,
/// SP_ERR_PARAMETER (the chain's, or sp_param_coulomb with the mass of the first element
/// beyond SP_NL_MAX_ELEMENTS, or with mass 0 for a chain without elements), SP_ERR_STEP
/// (not positive and finite, or so long that rho T / 2^SP_NL_MAX_LEVELS > 1/16),
/// SP_ERR_STORAGE or SP_ERR_NUMERIC. Cost: 2^k (L + 2) exponentials of C x C matrices.
sp_status_t sp_nl_init(sp_nl_t *nl, const sp_chain_t *chain, double step_s,
                       sp_real_t *storage, size_t storage_len, double *work,
                       size_t work_len, sp_diag_t *diag);

/// One fixed step of a plant with piecewise-linear elements, the counterpart of sp_step
/// (same x, u and y; outputs at the start of the step, u held over it). Between events
/// the state moves with its mode's exponential: a step without events is 2^scan
/// products with an R x C exponential (one for the default plant at 1 ms) plus the event
/// tests (per element and interval: its event function at the end, and the cubic
/// through its values and rates at both ends, two dot products, which finds an event
/// inside the interval that the ends do not show; a stuck mass's holding torque is
/// tested at the ends only).
/// Accuracy: an event is located to the rounding of its event function; at an event the
/// state is carried over exactly (a stuck speed is set to 0, a twist that makes or loses
/// contact to +-h_i), so no switch adds energy. Measured against an event-located
/// reference (scipy, tests/system/test_nonlinear.py): about 1e-10 of each signal's scale
/// on the default plant with backlash and friction at T = 0.5, 1 and 2 ms (the promise is
/// 1e-6), 2e-6 at 24 to 94 times its stiffness, where contacts last less than a step.
/// Returns the number of events located, 0..SP_NL_MAX_EVENTS (a break-away at the start
/// of the step counts as one), or SP_NL_CAPPED. Worst-case cost per step:
/// 2^scan + SP_NL_MAX_EVENTS (2 L + SP_NL_TAYLOR_TERMS (SP_NL_REFINE + 3)) products of
/// R x C (each event: the bisection down and back up the ladder, the regula falsi's and
/// the sub-step rest's Taylor polynomials): for the default two-mass plant with backlash
/// and friction (L = 6, 3 x 8) about 220 products, some 5000 multiply-adds. Stack: five
/// vectors of C sp_real_t (about 10 KB with SP_MAX_MASSES 64 in double, 500 bytes with 8).
/// No allocation; cannot fail by contract (nl initialised, no NULL pointer).
int sp_step_nl(const sp_nl_t *nl, sp_real_t *x, const sp_real_t *u, sp_real_t *y);

/// exp(a) of an n-by-n row-major matrix by scaling and squaring with a Pade approximant
/// (Higham 2005). out may not alias a. work needs SP_EXPM_WORK_LEN(n) doubles.
/// Returns SP_OK, SP_ERR_ARGUMENT (n < 1 or a NULL pointer), SP_ERR_STORAGE (work too
/// short) or SP_ERR_NUMERIC (non-finite input or overflow). Cost: O(n^3) per squaring
/// plus the Pade solve; stack: about 250 bytes, the matrices live in work.
sp_status_t sp_expm(int n, const double *a, double *out, double *work, size_t work_len);

/// exp(a) - I, computed without forming exp(a) (so small entries keep full precision).
/// Same contract as sp_expm.
sp_status_t sp_expm_minus_identity(int n, const double *a, double *out, double *work,
                                   size_t work_len);

#ifdef __cplusplus
}
#endif

#endif
