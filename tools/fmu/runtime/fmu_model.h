/// The model behind sixpole's co-simulation FMUs, shared by the FMI 2.0 and FMI 3.0
/// function sets (fmi2.c, fmi3.c). One runtime serves every plant: the plant's size,
/// parameters and instantiation token come from the FMU's resources (written by
/// sixpole-fmu), and the parameters are FMU parameters that may be changed until
/// initialisation ends; the plant is discretised (exact zero-order hold, sp_plant_init)
/// from their values then.
///
/// Host code (it reads a file and allocates); it compiles as C99 on any platform that
/// an FMI importer builds a source FMU on.
#ifndef SIXPOLE_FMU_MODEL_H
#define SIXPOLE_FMU_MODEL_H

#include <stddef.h>

#include "sixpole/sixpole.h"

/// Name of the plant description in the FMU's resources folder.
#define FMU_PLANT_RESOURCE "sixpole-plant.txt"
/// First line of that file (its format version).
#define FMU_PLANT_MAGIC "sixpole-fmu-plant 1"
/// Longest instantiation token (a GUID in braces).
#define FMU_TOKEN_LEN 64
/// Longest log message.
#define FMU_MESSAGE_LEN 512

/// Value references. Per-mass variables are a base plus the mass number (1..n).
#define FMU_VR_TIME 0u          ///< FMI 3.0 only: the independent variable, s
#define FMU_VR_STEP 1u          ///< plant step, s (parameter)
#define FMU_VR_W0 1000u         ///< input: speed of the source shaft 1 is tied to, rad/s
#define FMU_VR_TAU 1000u        ///< input tau_i: drive torque on mass i, N m
#define FMU_VR_SPEED 2000u      ///< output w_i, rad/s
#define FMU_VR_SHAFT 3000u      ///< output M_i: moment in shaft i, N m
#define FMU_VR_ELASTIC 4000u    ///< output Mc_i: its elastic part, N m
#define FMU_VR_ANGLE 5000u      ///< output theta_i, rad (plants exported with angles)
#define FMU_VR_INERTIA 6000u    ///< parameter, kg m^2
#define FMU_VR_STIFFNESS 7000u  ///< parameter, N m/rad
#define FMU_VR_DAMPING 8000u    ///< parameter, N m s/rad
#define FMU_VR_FRICTION 9000u   ///< parameter, N m s/rad
#define FMU_VR_GEAR 10000u      ///< parameter: gear ratio (1: no gear)
#define FMU_VR_BLOCK 1000u      ///< distance between two bases

/// Tolerance of "a whole multiple of the plant step" for a communication step, and of
/// "the FMU's own time" for a communication point, as a fraction of the plant step (plus
/// a few ulps of the time): masters compute both in floating point (0.005 / 0.001 is
/// 5.000000000000001, and a step taken as the difference of two times carries the
/// rounding of the times).
#define FMU_STEP_TOLERANCE 1e-6

/// Where an instance is in the FMI call sequence.
typedef enum {
    fmu_phase_instantiated = 0,  ///< parameters and inputs may be set
    fmu_phase_initialising,      ///< as instantiated; outputs may be read
    fmu_phase_stepping,          ///< inputs may be set; parameters are fixed
    fmu_phase_terminated,        ///< only reading and freeing remain
    fmu_phase_failed             ///< a call returned an error: only reset and freeing
} fmu_phase_t;

/// Receives every message the model emits; is_error 1 for errors (the FMI status
/// Error), 0 for information. env is the fmu_model_t's log_env.
typedef void fmu_log_fn(void *env, int is_error, const char *message);

/// One FMU instance. Large (the coefficients of SP_MAX_MASSES masses): allocate it.
typedef struct {
    int n_masses;
    int angles;                             ///< 1: the outputs theta_i exist
    sp_isa_t isa_limit;                     ///< limit on the step's instruction-set level
                                            ///< (sp_plant_options_t.isa_limit; sixpole-fmu
                                            ///< --isa, written into the resource)
    char token[FMU_TOKEN_LEN];
    double file_step_s;                     ///< the plant file's values (start values)
    sp_component_t file_components[SP_MAX_MASSES];
    double step_s;                          ///< the parameters' current values
    sp_component_t components[SP_MAX_MASSES];
    fmu_phase_t phase;
    double start_time_s;
    long long steps;                        ///< plant steps since the start time
    int plant_ready;                        ///< 1: plant matches the parameters
    int outputs_ready;                      ///< 1: y matches x and u
    int debug_logging;                      ///< 1: information messages are passed on
    fmu_log_fn *log;
    void *log_env;
    sp_plant_t plant;
    sp_real_t coeff[SP_COEFF_LEN(SP_MAX_MASSES)];
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
} fmu_model_t;

/// Readies a zeroed model: reads the plant description in folder resource_dir (a path,
/// with or without a trailing separator) and checks that token is its instantiation
/// token. log (may be NULL) receives every message from here on. Returns 0, or -1
/// after logging why.
int fmu_model_load(fmu_model_t *m, const char *resource_dir, const char *token,
                   fmu_log_fn *log, void *log_env);

/// Logs a formatted message (error or information; information only with debug
/// logging on).
void fmu_model_log(fmu_model_t *m, int is_error, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/// Reads variable vr (FMU_VR_*) into *value. Outputs discretise the plant first when a
/// parameter changed. Returns 0, or -1 after logging (unknown reference, or a plant
/// that cannot be discretised).
int fmu_model_get(fmu_model_t *m, unsigned vr, double *value);

/// Sets variable vr. Inputs may be set in any phase before termination; parameters
/// only before initialisation ends, and a value the library rejects (an inertia that is
/// not positive, a negative stiffness, ...) is refused here, naming the variable. Returns
/// 0, or -1 after logging.
int fmu_model_set(fmu_model_t *m, unsigned vr, double value);

/// Enters initialisation at start_time_s (the state is zero there).
int fmu_model_enter_initialisation(fmu_model_t *m, double start_time_s);
/// Ends initialisation: discretises the plant from the parameters. Returns 0 or -1.
int fmu_model_exit_initialisation(fmu_model_t *m);

/// Advances from communication point t_s by h_s with the inputs held (a zero-order
/// hold): h_s must be k steps, k >= 1 a whole number (within FMU_STEP_TOLERANCE), and the
/// plant makes k steps. Anything else is refused with -1 and a log message naming both
/// steps; so is a t_s that is not the FMU's own time. Returns 0 or -1.
int fmu_model_do_step(fmu_model_t *m, double t_s, double h_s);

/// The FMU's time: start time plus the steps made.
double fmu_model_time(const fmu_model_t *m);

/// Back to the state after fmu_model_load: parameters at their start values, inputs 0.
void fmu_model_reset(fmu_model_t *m);

/// Copies the simulation state of src (the parameters, the plant, the phase, the time,
/// the state and the inputs) into dst, an instance of the same FMU; dst keeps its own
/// logger. Cost: a copy of the whole model (its coefficients included).
void fmu_model_copy_state(fmu_model_t *dst, const fmu_model_t *src);

/// An FMU state (FMI's get FMU state): a copy of m's state (fmu_model_copy_state) in
/// *state, which is made (calloc) when *state is NULL and reused otherwise; the importer
/// may hold any number of them and frees each with free(). Returns 0, or -1 after logging
/// when memory ran out (*state unchanged).
int fmu_model_state_get(fmu_model_t *m, void **state);

/// FMI's deserialise FMU state: reads in[len] (fmu_model_deserialise) into *state, made
/// when *state is NULL and reused otherwise. Returns 0, or -1 after logging (*state
/// unchanged; a state made here is freed again).
int fmu_model_state_read(fmu_model_t *m, const unsigned char *in, size_t len, void **state);

/// Bytes of a serialised state (fmu_model_serialise).
size_t fmu_model_serialised_size(void);
/// Writes m's state to out[len] (len >= fmu_model_serialised_size()). Returns 0 or -1
/// after logging.
int fmu_model_serialise(fmu_model_t *m, const fmu_model_t *state, unsigned char *out,
                        size_t len);
/// Reads a state written by fmu_model_serialise of the same FMU (the same binary and
/// instantiation token) into state, through m's logger. Returns 0 or -1 after logging.
int fmu_model_deserialise(fmu_model_t *m, const unsigned char *in, size_t len,
                          fmu_model_t *state);

/// Marks the instance as failed after an error (FMI: only reset or free may follow).
void fmu_model_fail(fmu_model_t *m);

#endif
