/* Both ways a firmware gets its plant, run on the emulated M4 and checked against the
 * host: the constant coefficients of a sixpole-gen header, and sp_plant_init at start-up
 * from the header's parameters. Outputs are compared at every step with the host's
 * `sixpole-sim run --real <this variant>` for the same inputs (generated at build time),
 * the angles included when the header was generated with --angles. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "expected.h"
#include "inputs.h"
#include "plant_gen.h"

/* The host prints round-trip precision (%.9g in float, %.17g in double), so its value
 * rounded to sp_real_t is exactly what it computed. With the header's coefficients the
 * target performs the same IEEE operations in the same order (-std=c99 keeps the compiler
 * from fusing multiply-adds), so the outputs must be bit-identical. The start-up path goes
 * through the target's libm (newlib, software double), which may round differently from
 * the host's: it is allowed a few units in the last place of sp_real_t, relative to the
 * channel's largest value over the run. */
#if SP_REAL_IS_FLOAT
#define PT_STARTUP_TOLERANCE 1e-6
#else
#define PT_STARTUP_TOLERANCE 1e-14
#endif

static const sp_component_t pt_components[PLANT_N_MASSES] = PLANT_COMPONENTS;
static sp_real_t pt_coeff[SP_COEFF_LEN(PLANT_N_MASSES)];
static double pt_work[SP_WORK_LEN(PLANT_N_MASSES)];
static double pt_scale[PLANT_NY];

/* sixpole-sim prints the angle columns only with --angles, as the header was made. */
#define PT_COMPARED (PLANT_ANGLES ? PLANT_NY : 3 * PLANT_N_MASSES)

static int run(const sp_plant_t *p, const char *what, double tolerance)
{
    sp_real_t x[PLANT_STATE_LEN];
    sp_real_t u[PLANT_NU];
    sp_real_t y[PLANT_NY];
    sp_state_zero(p, x);
    double worst = 0.0;
    int worst_row = 0;
    int worst_col = 0;
    for (int k = 0; k < EXPECTED_ROWS; ++k) {
        /* The last output row is evaluated with the last input row, as sixpole-sim does. */
        const int row = k < INPUTS_ROWS ? k : INPUTS_ROWS - 1;
        for (int i = 0; i < PLANT_NU; ++i) {
            u[i] = (sp_real_t)inputs[row][i];
        }
        sp_step(p, x, u, y);
        for (int i = 0; i < PT_COMPARED; ++i) {
            const double want = (double)(sp_real_t)expected[k][i + 1];
            const double err = fabs((double)y[i] - want) / pt_scale[i];
            if (!(err <= worst)) {
                worst = err;
                worst_row = k;
                worst_col = i;
            }
        }
    }
    const int ok = worst <= tolerance;
    printf("%s %s: %d steps, worst error %.3e of the channel's scale (output %d at step %d), "
           "tolerance %.1e\n",
           ok ? "ok" : "FAIL", what, EXPECTED_ROWS, worst, worst_col, worst_row, tolerance);
    return ok;
}

int main(void)
{
    if (INPUTS_COLS != PLANT_NU || EXPECTED_COLS != PT_COMPARED + 1 ||
        EXPECTED_ROWS != INPUTS_ROWS + 1) {
        printf("FAIL: inputs (%d x %d) and expected outputs (%d x %d) do not fit the plant\n",
               INPUTS_ROWS, INPUTS_COLS, EXPECTED_ROWS, EXPECTED_COLS);
        return 1;
    }
    for (int i = 0; i < PT_COMPARED; ++i) {
        double s = 0.0;
        for (int k = 0; k < EXPECTED_ROWS; ++k) {
            s = fabs(expected[k][i + 1]) > s ? fabs(expected[k][i + 1]) : s;
        }
        pt_scale[i] = s > 0.0 ? s : 1.0;
    }
    int ok = run(&plant, "generated header", 0.0);

    const sp_chain_t chain = {pt_components, PLANT_N_MASSES, PLANT_ANGLES};
    sp_plant_t startup;
    sp_diag_t diag;
    const int status = sp_plant_init(&startup, &chain, PLANT_STEP_S, plant.method, pt_coeff,
                                     SP_COEFF_LEN(PLANT_N_MASSES), pt_work,
                                     SP_WORK_LEN(PLANT_N_MASSES), &diag);
    if (status < 0) {
        printf("FAIL start-up: sp_plant_init: %s (mass %d, %s)\n", sp_status_str(status),
               diag.mass, sp_param_name(diag.param));
        return 1;
    }
    /* Reported, not required: the outputs decide. */
    const size_t used = sp_plant_coeff_used(&startup);
    int differ = 0;
    for (size_t i = 0; i < used; ++i) {
        // Bit for bit is what is counted.
        // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
        differ += memcmp(&pt_coeff[i], &plant_coeff[i], sizeof pt_coeff[i]) != 0;
    }
    printf("start-up discretisation on the target: %d of %u coefficients differ from the "
           "header's\n",
           differ, (unsigned)used);
    ok &= used == sizeof plant_coeff / sizeof plant_coeff[0];
    ok &= run(&startup, "start-up sp_plant_init", PT_STARTUP_TOLERANCE);
    return ok ? 0 : 1;
}
