/* Attaching a plant's backlash and friction to the emulator core. In a file of its own,
 * with the step reached through emu->nl_step, so that a firmware that never calls it does
 * not link the piecewise-linear stepper. */
#include "sixpole/emu.h"

sp_status_t sp_emu_use_nonlinear(sp_emu_t *emu, const sp_nl_t *nl)
{
    if (emu == NULL) {
        return SP_ERR_ARGUMENT;
    }
    if (nl != NULL) {
        const sp_plant_t *p = emu->plant;
        const double ds = nl->step_s - p->step_s;
        if (nl->n_masses != p->n_masses || nl->n_states != p->n_states ||
            nl->angles != p->angles || ds > 0.0 || ds < 0.0) {
            return SP_ERR_ARGUMENT;
        }
    }
    emu->nl = nl;
    emu->nl_step = sp_step_nl;
    emu->staged = nl != NULL || emu->drive_stage != NULL || emu->scenario != NULL;
    return SP_OK;
}
