#include "loop.h"

#include <stdlib.h>

#include "output.h"
#include "sixpole/scenario.h"
#include "sixpole/sixpole.h"

#if SP_REAL_IS_FLOAT && defined(__SSE__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#endif

#if SP_REAL_IS_FLOAT
#define SIM_LOOP sim_loop_float
#define SIM_DIGITS 9 /* enough to round-trip a float */
#else
#define SIM_LOOP sim_loop_double
#define SIM_DIGITS 17
#endif

static sp_real_t coeff[SP_COEFF_LEN(SP_MAX_MASSES)];

/* In float, the responses of masses far from an input decay through the subnormal range,
 * where x86 arithmetic is many times slower; flushing them to zero changes values below
 * 1.2e-38 only. The coefficients are computed in double before this, exactly as without
 * it. Returns the previous control word for sim_fast_float_end. */
static unsigned sim_fast_float_begin(void)
{
#if SP_REAL_IS_FLOAT && defined(__SSE__)
    const unsigned saved = _mm_getcsr();
    _mm_setcsr(saved | (unsigned)_MM_FLUSH_ZERO_ON | (unsigned)_MM_DENORMALS_ZERO_ON);
    return saved;
#else
    return 0u;
#endif
}

static void sim_fast_float_end(unsigned saved)
{
#if SP_REAL_IS_FLOAT && defined(__SSE__)
    _mm_setcsr(saved);
#else
    (void)saved;
#endif
}
static double work[SP_WORK_LEN(SP_MAX_MASSES)];
static sp_scenario_t scenario_state;

/* The measured columns a scenario adds: for each mass and signal that a freeze or offset
 * names, its y index, in mass order, speeds before angles. Returns their number. */
static int measured_columns(const pf_scenario_t *sc, int n, int at[2 * SP_MAX_MASSES],
                            char names[2 * SP_MAX_MASSES][24])
{
    int count = 0;
    for (int signal = 0; signal < 2; ++signal) {
        for (int mass = 1; mass <= n; ++mass) {
            int named = 0;
            for (size_t i = 0; i < sc->n_faults; ++i) {
                const sp_fault_t *f = &sc->faults[i];
                named |= (f->kind == sp_fault_freeze || f->kind == sp_fault_offset) &&
                         f->mass == mass && (int)f->signal == signal;
            }
            if (named) {
                at[count] = signal == (int)sp_fault_angle ? SP_Y_ANGLE(n, mass) : SP_Y_SPEED(n, mass);
                snprintf(names[count], sizeof names[count], "%s_meas_%d",
                         signal == (int)sp_fault_angle ? "theta" : "w", mass);
                ++count;
            }
        }
    }
    return count;
}

/* Checks the scenario for the plant and says which entries cannot act offline. */
static int scenario_begin(const pf_scenario_t *file, const char *plant_path, int n, int angles,
                          sp_can_frame_t **queue)
{
    const size_t queue_len = SP_SCENARIO_QUEUE_LEN(n, file->longest_delay);
    *queue = NULL;
    if (queue_len > 0) {
        *queue = calloc(queue_len, sizeof **queue);
        if (*queue == NULL) {
            fprintf(stderr, "%s: out of memory for the scenario\n", plant_path);
            return -1;
        }
    }
    sp_scenario_diag_t diag;
    if (sp_scenario_init(&scenario_state, file->faults, file->n_faults, n, angles, file->seed,
                         *queue, queue_len, &diag) != SP_OK) {
        pf_error_t err;
        pf_scenario_error(file, &diag, n, &err);
        fprintf(stderr, "%s\n", err.text);
        return -1;
    }
    for (size_t i = 0; i < file->n_faults; ++i) {
        const sp_fault_kind_t kind = file->faults[i].kind;
        if (kind == sp_fault_drop || kind == sp_fault_delay || kind == sp_fault_silence) {
            fprintf(stderr,
                    "%s:%d: scenario[%zu]: note: fault %s acts on CAN frames; sixpole-sim runs "
                    "offline, so it has no effect here (sixpole-emu applies it)\n",
                    plant_path, file->line[i][pf_sk_entry], i, sp_fault_kind_name(kind));
        }
    }
    return 0;
}

int SIM_LOOP(const pf_plant_t *plant, const char *plant_path, int method, int angles,
             const double *inputs, long rows, long steps, int format,
             const pf_scenario_t *scenario, FILE *out)
{
    const sp_chain_t chain = {plant->components, plant->n_masses, angles};
    sp_plant_t p;
    sp_diag_t diag;
    const int status = sp_plant_init(&p, &chain, plant->step_s, (sp_method_t)method, coeff,
                                     sizeof coeff / sizeof coeff[0], work,
                                     sizeof work / sizeof work[0], &diag);
    if (status == SP_ERR_PARAMETER && diag.param == sp_param_parent &&
        method == sp_method_component) {
        fprintf(stderr,
                "%s: masses[%d].parent: mass %d ('%s'): the component-wise scheme needs a "
                "straight chain (each mass driven by the one before it); this plant is a "
                "tree: use --method zoh or tustin\n",
                plant_path, diag.mass, diag.mass, plant->names[diag.mass - 1]);
        return 1;
    }
    if (status < 0) {
        if (diag.mass > 0) {
            fprintf(stderr, "%s: mass %d ('%s'), %s: %s\n", plant_path, diag.mass,
                    plant->names[diag.mass - 1], sp_param_name(diag.param),
                    sp_status_str(status));
        } else {
            fprintf(stderr, "%s: %s\n", plant_path, sp_status_str(status));
        }
        return 1;
    }
    if (status == SP_WARN_UNSTABLE) {
        fprintf(stderr,
                "%s: warning: the component-wise scheme is unstable at this step (holding the "
                "neighbours' shaft moments over a step adds energy); the run will grow: use "
                "--method zoh or a smaller step\n",
                plant_path);
    } else if (status == SP_WARN_POLES) {
        fprintf(stderr,
                "%s: warning: in single precision a pole of this plant lies on or outside "
                "the unit circle; long runs may grow (use --real double or a smaller step)\n",
                plant_path);
    }
    const int n = plant->n_masses;
    const int nu = SP_NU(n);
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    sp_state_zero(&p, x);
    for (int j = 0; j < nu; ++j) {
        u[j] = (sp_real_t)0;
    }
    const int faults = scenario != NULL && scenario->n_faults > 0;
    sp_can_frame_t *queue = NULL;
    int measured_at[2 * SP_MAX_MASSES];
    char measured_names[2 * SP_MAX_MASSES][24];
    const char *measured[2 * SP_MAX_MASSES];
    int n_measured = 0;
    if (faults) {
        if (scenario_begin(scenario, plant_path, n, angles, &queue) != 0) {
            return 1;
        }
        n_measured = measured_columns(scenario, n, measured_at, measured_names);
        for (int j = 0; j < n_measured; ++j) {
            measured[j] = measured_names[j];
        }
    }
    if (sim_output_begin(out, (sim_format_t)format, n, angles, steps + 1, measured,
                         n_measured) != 0) {
        free(queue);
        fprintf(stderr, "%s: error writing the output\n", plant_path);
        return 1;
    }
    const int plant_count = 1 + SP_Y_ANGLE(n, 1) + (angles ? n : 0);
    const int count = plant_count + n_measured;
    double row[SIM_MAX_COLUMNS];
    const unsigned csr = sim_fast_float_begin();
    for (long k = 0; k <= steps; ++k) {
        if (rows > 0) {
            const double *in = inputs + (k < rows ? k : rows - 1) * nu;
            for (int j = 0; j < nu; ++j) {
                u[j] = (sp_real_t)in[j];
            }
        }
        if (faults) {
            /* Row k is step k of the scenario's clock, as the emulator's step index. */
            const uint32_t step = (uint32_t)k;
            sp_step(&p, x, sp_scenario_input(&scenario_state, step, u), y);
            for (int j = 1; j < plant_count; ++j) {
                row[j] = (double)y[j - 1];
            }
            sp_scenario_outputs(&scenario_state, step, y);
            for (int j = 0; j < n_measured; ++j) {
                row[plant_count + j] = (double)y[measured_at[j]];
            }
        } else {
            sp_step(&p, x, u, y);
            for (int j = 1; j < plant_count; ++j) {
                row[j] = (double)y[j - 1];
            }
        }
        row[0] = (double)k * plant->step_s;
        if (sim_output_row(out, (sim_format_t)format, row, count, SIM_DIGITS) != 0) {
            sim_fast_float_end(csr);
            free(queue);
            fprintf(stderr, "%s: error writing the output at step %ld\n", plant_path, k);
            return 1;
        }
    }
    sim_fast_float_end(csr);
    free(queue);
    return 0;
}
