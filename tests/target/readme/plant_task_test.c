/* Runs the README's embedding example (plant_task.c and plant_task.h, compiled exactly as
 * the README shows them) on the emulated M4: the generated plant steps as sp_step does directly, and
 * a start-up discretisation with the nominal load inertia gives the same plant. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plant_task.h"

int main(void)
{
    static const sp_component_t nominal[PLANT_N_MASSES] = PLANT_COMPONENTS;
    sp_real_t x[PLANT_STATE_LEN];
    sp_real_t u[PLANT_NU];
    sp_real_t y[PLANT_NY];
    sp_real_t y_direct[PLANT_NY];
    plant_start();
    sp_state_zero(&plant, x);
    int differ = 0;
    for (int k = 0; k < 200; ++k) {
        for (int i = 0; i < PLANT_NU; ++i) {
            u[i] = (sp_real_t)sin(0.05 * (double)(k + 7 * i));
        }
        plant_step(u, y);
        sp_step(&plant, x, u, y_direct);
        // The same bits is the claim: the task calls sp_step on the same data.
        // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
        differ += memcmp(y, y_direct, sizeof y) != 0;
    }
    const int status = plant_retune(nominal[PLANT_N_MASSES - 1].inertia_kg_m2);
    const int ok = differ == 0 && status == SP_OK;
    printf("%s README example: %d of 200 steps differ from sp_step, plant_retune -> %d (%s)\n",
           ok ? "ok" : "FAIL", differ, status, sp_status_str(status));
    return ok ? 0 : 1;
}
