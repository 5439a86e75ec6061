#include "loop.h"

#include <stdlib.h>

#include "fast_float.h"
#include "output.h"
#include "sixpole/drive.h"
#include "sixpole/scenario.h"
#include "sixpole/sixpole.h"

#if SP_REAL_IS_FLOAT
#define SIM_LOOP sim_loop_float
#define SIM_DIGITS 9 /* enough to round-trip a float */
#else
#define SIM_LOOP sim_loop_double
#define SIM_DIGITS 17
#endif


static sp_drive_t drive_state;
/* Longest chain given the dense kernel's storage (beyond, SP_COEFF_LEN and SP_WORK_LEN
 * grow to gigabytes and the dense discretisation to minutes): longer chains and gear
 * trains step with the banded kernel only. */
#define SIM_DENSE_MAX 128

static int sim_run(const pf_plant_t *plant, const pf_drive_t *pdrive,
                   const pf_scenario_t *scenario, const char *plant_path, int method,
                   sp_isa_t isa, int angles, const double *inputs, long rows, long steps,
                   int format, FILE *out, sp_real_t *coeff, size_t coeff_len, double *work,
                   size_t work_len);
static sp_scenario_t scenario_state;

/* 1 when a freeze or offset of the scenario names the signal of mass. */
static int scenario_names(const pf_scenario_t *sc, int mass, int angle_only)
{
    for (size_t i = 0; sc != NULL && i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        if ((f->kind == sp_fault_freeze || f->kind == sp_fault_offset) && f->mass == mass &&
            (!angle_only || f->signal == sp_fault_angle)) {
            return 1;
        }
    }
    return 0;
}

/* Checks the scenario for the plant (angles: 1 when it integrates them) and says which
 * entries cannot act offline. queue receives the delay queue (malloc'd, may be NULL). */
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

/* The piecewise-linear plant of a chain with backlash or Coulomb friction, in malloc'd
 * storage (*storage, which the caller frees). Returns 0, or 1 with a message. */
static int nl_setup(const pf_plant_t *plant, const char *plant_path, const sp_chain_t *chain,
                    int method, sp_nl_t *nl, sp_real_t **storage)
{
    const int n = plant->n_masses;
    if (method != sp_method_zoh) {
        fprintf(stderr,
                "%s: this plant has backlash or Coulomb friction, which only the exact "
                "method steps (its events located inside the step): use --method zoh\n",
                plant_path);
        return 1;
    }
    const size_t work_len = (size_t)SP_NL_WORK_LEN(n);
    double *scratch = malloc(work_len * sizeof *scratch);
    sp_diag_t diag = {0, sp_param_none};
    const size_t len = scratch != NULL ? sp_nl_coeff_len(chain, plant->step_s, scratch, work_len) : 0;
    *storage = len > 0 ? malloc(len * sizeof **storage) : NULL;
    /* Without storage the call still names the chain's problem (storage is checked last). */
    sp_real_t none = (sp_real_t)0;
    const int status = scratch != NULL ? sp_nl_init(nl, chain, plant->step_s,
                                                    *storage != NULL ? *storage : &none, len,
                                                    scratch, work_len, &diag)
                                       : SP_ERR_STORAGE;
    free(scratch);
    if (status == SP_OK) {
        return 0;
    }
    if (status == SP_ERR_PARAMETER && diag.mass > 0 && sp_nl_elements(chain) > SP_NL_MAX_ELEMENTS) {
        fprintf(stderr,
                "%s: masses[%d].%s: mass %d ('%s'): more than %d backlash and Coulomb friction "
                "elements (each shaft with 'backlash' and each mass with 'coulomb' or "
                "'stiction' is one; this plant has %d)\n",
                plant_path, diag.mass, sp_param_name(diag.param), diag.mass,
                plant->names[diag.mass - 1], SP_NL_MAX_ELEMENTS, sp_nl_elements(chain));
    } else if (status == SP_ERR_STEP) {
        fprintf(stderr,
                "%s: step: %.17g s is too long for the backlash and friction event search on "
                "this plant (more than %d sub-step levels): use a shorter step\n",
                plant_path, plant->step_s, SP_NL_MAX_LEVELS);
    } else if (diag.mass > 0) {
        fprintf(stderr, "%s: mass %d ('%s'), %s: %s\n", plant_path, diag.mass,
                plant->names[diag.mass - 1], sp_param_name(diag.param), sp_status_str(status));
    } else {
        fprintf(stderr, "%s: %s\n", plant_path, sp_status_str(status));
    }
    free(*storage);
    *storage = NULL;
    return 1;
}

/* What the drive's check found, as a line of the file's keys. */
static void drive_problem(const char *plant_path, const pf_plant_t *plant,
                          const sp_drive_diag_t *diag, int status)
{
    const char *section = diag->section == sp_drive_section_sensor     ? "sensors"
                          : diag->section == sp_drive_section_load     ? "load_profile"
                                                                        : "actuator";
    if (diag->mass > 0 && diag->mass <= plant->n_masses) {
        fprintf(stderr, "%s: %s[%d].%s: mass %d ('%s'): %s\n", plant_path, section,
                diag->index + 1, sp_drive_param_name(diag->param), diag->mass,
                plant->names[diag->mass - 1], sp_status_str(status));
    } else {
        fprintf(stderr, "%s: %s: %s: %s\n", plant_path, section,
                sp_drive_param_name(diag->param), sp_status_str(status));
    }
}

int SIM_LOOP(const pf_plant_t *plant, const pf_drive_t *pdrive, const pf_scenario_t *scenario,
             const char *plant_path, int method, sp_isa_t isa, int angles,
             const double *inputs, long rows, long steps, int format, FILE *out)
{
    const int n = plant->n_masses;
    const int lagged = pdrive != NULL && pdrive->present && pdrive->cfg.n_actuators > 0;
    size_t coeff_len = (size_t)SP_BAND_COEFF_LEN(n);
    size_t work_len = (size_t)SP_BAND_WORK_LEN(n);
    if (n <= SIM_DENSE_MAX) {
        const size_t dense_coeff = (size_t)(lagged ? SP_COEFF_LEN_LAGS(n) : SP_COEFF_LEN(n));
        const size_t dense_work = (size_t)(lagged ? SP_WORK_LEN_LAGS(n) : SP_WORK_LEN(n));
        coeff_len = coeff_len > dense_coeff ? coeff_len : dense_coeff;
        work_len = work_len > dense_work ? work_len : dense_work;
    }
    sp_real_t *coeff = malloc(coeff_len * sizeof *coeff);
    double *work = malloc(work_len * sizeof *work);
    int result = 1;
    if (coeff == NULL || work == NULL) {
        fprintf(stderr, "%s: out of memory for a plant of %d masses\n", plant_path, n);
    } else {
        result = sim_run(plant, pdrive, scenario, plant_path, method, isa, angles, inputs, rows,
                         steps, format, out, coeff, coeff_len, work, work_len);
    }
    free(work);
    free(coeff);
    return result;
}

static int sim_run(const pf_plant_t *plant, const pf_drive_t *pdrive,
                   const pf_scenario_t *scenario, const char *plant_path, int method,
                   sp_isa_t isa, int angles, const double *inputs, long rows, long steps,
                   int format, FILE *out, sp_real_t *coeff, size_t coeff_len, double *work,
                   size_t work_len)
{
    const int with_drive = pdrive != NULL && pdrive->present;
    const int faults = scenario != NULL && scenario->n_faults > 0;
    /* The drive's encoders, estimates and ripple read the angles, as does a scenario's
     * fault on an angle; they are printed only with --angles. */
    int integrate = angles || (with_drive && pdrive->needs_angles);
    for (int m = 1; m <= plant->n_masses; ++m) {
        integrate |= scenario_names(scenario, m, 1);
    }
    const sp_chain_t chain = {plant->components, plant->n_masses, integrate};
    double lags[SP_MAX_MASSES];
    sp_drive_diag_t ddiag;
    if (with_drive && method != sp_method_zoh) {
        for (int a = 0; a < pdrive->cfg.n_actuators; ++a) {
            if (pdrive->cfg.actuators[a].time_constant_s > 0.0) {
                fprintf(stderr,
                        "%s: actuator: mass %d: a time_constant (current-loop lag) is exact "
                        "under the zero-order hold only: use --method zoh\n",
                        plant_path, pdrive->cfg.actuators[a].mass);
                return 1;
            }
        }
    }
    if (with_drive && sp_drive_lags(&pdrive->cfg, plant->n_masses, lags, &ddiag) < 0) {
        drive_problem(plant_path, plant, &ddiag, SP_ERR_PARAMETER);
        return 1;
    }
    sp_plant_t p;
    sp_diag_t diag;
    sp_nl_t nl;
    sp_real_t *nl_coeff = NULL;
    sp_plant_options_t options = SP_PLANT_OPTIONS_DEFAULT;
    options.lag_time_constant_s = with_drive ? lags : NULL;
    options.isa_limit = isa;
    const int status = sp_plant_init_options(&p, &chain, plant->step_s, (sp_method_t)method,
                                             &options, coeff, coeff_len, work, work_len, &diag);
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
        } else if (status == SP_ERR_STORAGE) {
            fprintf(stderr,
                    "%s: %d masses: beyond %d masses only a chain, or a tree whose every "
                    "shaft joins masses at most %d apart in some order of its masses (a "
                    "main line with short branches), without angles and stepped by zoh "
                    "(the banded kernel) is supported\n",
                    plant_path, plant->n_masses, SIM_DENSE_MAX, SP_BAND_TREE_REACH);
        } else {
            fprintf(stderr, "%s: %s\n", plant_path, sp_status_str(status));
        }
        return 1;
    }
    if (p.kernel == sp_kernel_banded) {
        /* Which kernel and what it may drop: the run's accuracy is the user's to judge. */
        fprintf(stderr,
                "%s: note: banded kernel (%d masses each side, %d sub-step%s), truncation "
                "bound %.2e per step (scaled max norm, rounding aside), %s code\n",
                plant_path, p.band, p.substeps, p.substeps == 1 ? "" : "s", p.trunc_bound,
                sp_plant_isa_str(&p));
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
    /* The linear plant above also checks the chain and sizes the state for both. */
    const int nonlinear = sp_nl_elements(&chain) > 0;
    if (nonlinear && with_drive) {
        fprintf(stderr,
                "%s: backlash or Coulomb friction together with the actuator, sensors or "
                "load_profile sections is not supported yet (the nonlinear step has no "
                "actuator lag states): leave out one or the other\n",
                plant_path);
        return 1;
    }
    if (nonlinear && nl_setup(plant, plant_path, &chain, method, &nl, &nl_coeff) != 0) {
        return 1;
    }
    const int n = plant->n_masses;
    const int nu = SP_NU(n);
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_real_t u[SP_NU(SP_MAX_MASSES)];
    sp_real_t y[SP_NY(SP_MAX_MASSES)];
    sp_real_t ym[SP_NY(SP_MAX_MASSES)];
    sp_state_zero(&p, x);
    for (int j = 0; j < nu; ++j) {
        u[j] = (sp_real_t)0;
    }
    /* The drive's columns in mass order, and the slot of each. */
    sim_extra_t extra = {0, {0}, 0, {0}};
    int act_slot[SP_MAX_MASSES];
    int sens_mass[SP_MAX_MASSES];
    sp_load_profile_t load;
    sp_real_t *table = NULL;
    if (with_drive) {
        sp_drive_config_t cfg = pdrive->cfg;
        if (pdrive->has_load) {
            const size_t len = (size_t)pdrive->load_rows * (size_t)(pdrive->load_columns + 1);
            table = malloc(len * sizeof *table);
            if (table == NULL) {
                fprintf(stderr, "%s: out of memory for the load profile\n", plant_path);
                return 1;
            }
            for (size_t i = 0; i < len; ++i) {
                table[i] = (sp_real_t)pdrive->load_table[i];
            }
            load.table = table;
            load.n_rows = pdrive->load_rows;
            load.n_columns = pdrive->load_columns;
            for (int c = 0; c < pdrive->load_columns; ++c) {
                load.mass[c] = pdrive->load_mass[c];
            }
            load.interpolation = pdrive->load_interpolation;
            cfg.load = &load;
        }
        const sp_status_t ds = sp_drive_init(&drive_state, &cfg, &p, &ddiag);
        if (ds != SP_OK) {
            free(table);
            drive_problem(plant_path, plant, &ddiag, ds);
            return 1;
        }
        for (int m = 1; m <= n; ++m) {
            for (int a = 0; a < cfg.n_actuators; ++a) {
                if (cfg.actuators[a].mass == m) {
                    act_slot[extra.n_act] = a;
                    extra.act[extra.n_act++] = m;
                }
            }
            for (int s = 0; s < cfg.n_sensors; ++s) {
                if (cfg.sensors[s].mass == m) {
                    sens_mass[extra.n_sens] = m;
                    extra.sens[extra.n_sens++] = m;
                }
            }
        }
    }
    /* The masses a freeze or offset names are measured too (without a sensor of the
     * drive, the measured values are the true ones until the fault acts). */
    for (int m = 1; m <= n && faults; ++m) {
        int listed = 0;
        for (int s = 0; s < extra.n_sens; ++s) {
            listed |= extra.sens[s] == m;
        }
        if (!listed && scenario_names(scenario, m, 0)) {
            int at = extra.n_sens;
            while (at > 0 && extra.sens[at - 1] > m) {
                extra.sens[at] = extra.sens[at - 1];
                sens_mass[at] = sens_mass[at - 1];
                --at;
            }
            extra.sens[at] = m;
            sens_mass[at] = m;
            ++extra.n_sens;
        }
    }
    sp_can_frame_t *queue = NULL;
    if (faults) {
        if (scenario_begin(scenario, plant_path, n, integrate, &queue) != 0) {
            free(table);
            return 1;
        }
        if (with_drive) {
            sp_scenario_use_drive(&scenario_state, &drive_state);
        }
    }
    if (sim_output_begin(out, (sim_format_t)format, n, angles, &extra, steps + 1) != 0) {
        free(queue);
        free(table);
        free(nl_coeff);
        fprintf(stderr, "%s: error writing the output\n", plant_path);
        return 1;
    }
    const int plain = 1 + SP_Y_ANGLE(n, 1) + (angles ? n : 0);
    const int count = plain + extra.n_act + 2 * extra.n_sens;
    double row[SIM_MAX_COLUMNS];
    long capped = 0;
    const unsigned csr = fast_float_begin();
    for (long k = 0; k <= steps; ++k) {
        if (rows > 0) {
            const double *in = inputs + (k < rows ? k : rows - 1) * nu;
            for (int j = 0; j < nu; ++j) {
                u[j] = (sp_real_t)in[j];
            }
        }
        /* Row k is step k of the scenario's clock, as the emulator's step index. */
        const uint32_t step = (uint32_t)k;
        const sp_real_t *uc = faults ? sp_scenario_input(&scenario_state, step, u) : u;
        if (nonlinear) {
            capped += sp_step_nl(&nl, x, uc, y) == SP_NL_CAPPED;
        } else if (with_drive) {
            const sp_real_t *up = sp_drive_before_step(&drive_state, x, uc);
            sp_step(&p, x, up, y);
            sp_drive_after_step(&drive_state, y, ym);
        } else {
            sp_step(&p, x, uc, y);
            if (faults) {
                for (int j = 0; j < SP_NY(n); ++j) {
                    ym[j] = y[j];
                }
            }
        }
        if (faults) {
            sp_scenario_outputs(&scenario_state, step, ym);
        }
        row[0] = (double)k * plant->step_s;
        for (int j = 1; j < plain; ++j) {
            row[j] = (double)y[j - 1];
        }
        for (int a = 0; a < extra.n_act; ++a) {
            row[plain + a] = (double)drive_state.tau_act[act_slot[a]];
        }
        for (int s = 0; s < extra.n_sens; ++s) {
            row[plain + extra.n_act + 2 * s] = (double)ym[SP_Y_SPEED(n, sens_mass[s])];
            row[plain + extra.n_act + 2 * s + 1] = (double)ym[SP_Y_ANGLE(n, sens_mass[s])];
        }
        if (sim_output_row(out, (sim_format_t)format, row, count, SIM_DIGITS) != 0) {
            free(queue);
            free(table);
            fast_float_end(csr);
            free(nl_coeff);
            fprintf(stderr, "%s: error writing the output at step %ld\n", plant_path, k);
            return 1;
        }
    }
    fast_float_end(csr);
    free(queue);
    free(table);
    free(nl_coeff);
    if (capped > 0) {
        fprintf(stderr,
                "%s: warning: in %ld of %ld steps more than %d backlash or friction events "
                "fell in one step; the rest of each such step ran without locating them (use "
                "a shorter step)\n",
                plant_path, capped, steps + 1, SP_NL_MAX_EVENTS);
    }
    return 0;
}
