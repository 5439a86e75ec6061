/* Steps a frictionless two-mass plant under a constant motor torque and checks the
 * angular momentum, which only the torque changes: I1 w1 + I2 w2 = tau t. Then runs the
 * same plant behind the emulator core and reads its counters, which lie behind the
 * arrays SP_MAX_MASSES sizes in sp_emu_t: a program that disagreed with the library on
 * SP_MAX_MASSES would read them from the wrong place (sixpole/config.h makes that
 * impossible to build or link). */
#include <math.h>
#include <stdio.h>

#include "sixpole/emu.h"
#include "sixpole/sixpole.h"

#define STEPS 2000

int main(void)
{
    static const sp_component_t masses[2] = {
        {0.012, 0.0, 0.0, 0.0},
        {0.030, 850.0, 0.35, 0.0},
    };
    static sp_real_t coeff[SP_COEFF_LEN(2)];
    static double work[SP_WORK_LEN(2)];
    const sp_chain_t chain = {masses, 2, 0};
    sp_plant_t plant;
    sp_diag_t diag;
    const int status = sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(2),
                                     work, SP_WORK_LEN(2), &diag);
    if (status < 0) {
        fprintf(stderr, "sp_plant_init: %s\n", sp_status_str(status));
        return 1;
    }
    sp_real_t x[SP_STATE_LEN(2)];
    const sp_real_t u[SP_NU(2)] = {(sp_real_t)1, (sp_real_t)0, (sp_real_t)0};
    sp_real_t y[SP_NY(2)];
    sp_state_zero(&plant, x);
    for (int k = 0; k <= STEPS; ++k) {
        sp_step(&plant, x, u, y);
    }
    const double momentum = 0.012 * (double)y[SP_Y_SPEED(2, 1)] + 0.030 * (double)y[SP_Y_SPEED(2, 2)];
    const double expected = 2.0; /* 1 N m for 2 s */
    const double tolerance = SP_REAL_IS_FLOAT ? 1e-4 : 1e-9;
    if (fabs(momentum - expected) > tolerance * expected) {
        fprintf(stderr, "angular momentum %.17g, expected %.17g\n", momentum, expected);
        return 1;
    }

    static sp_emu_t emu;
    static sp_real_t state[SP_STATE_LEN(2)];
    static sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    sp_emu_config_t cfg;
    sp_emu_config_default(&cfg);
    if (sp_emu_init(&emu, &plant, &cfg, state, SP_STATE_LEN(2), NULL) != SP_OK) {
        fprintf(stderr, "sp_emu_init failed\n");
        return 1;
    }
    for (int k = 0; k < STEPS; ++k) {
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(2));
    }
    sp_emu_overrun(&emu, 3u);
    if (emu.counts.steps != STEPS || emu.counts.overruns != 3u) {
        fprintf(stderr, "emulator counters: %lu steps, %lu overruns (expected %d and 3)\n",
                (unsigned long)emu.counts.steps, (unsigned long)emu.counts.overruns, STEPS);
        return 1;
    }
    printf("consumer: SP_MAX_MASSES %d, %s, sizeof(sp_emu_t) %lu: ok\n", SP_MAX_MASSES,
           SP_REAL_IS_FLOAT ? "float" : "double", (unsigned long)sizeof(sp_emu_t));
    return 0;
}
