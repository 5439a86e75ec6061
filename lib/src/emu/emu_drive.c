/* The drive stage of sp_emu_step (sixpole/drive.h): attaching a drive sets the table the
 * core calls its stages through, so only a program that attaches one links them. */
#include "emu_internal.h"

static const struct sp_emu_drive_ops drive_ops = {
    sp_drive_before_step,
    sp_drive_after_step,
    sp_drive_reset,
};

sp_status_t sp_emu_attach_drive(sp_emu_t *emu, sp_drive_t *drive)
{
    if (emu == NULL || (drive != NULL && drive->plant != emu->plant)) {
        return SP_ERR_ARGUMENT;
    }
    emu->drive_stage = drive;
    emu->drive_ops = &drive_ops;
    emu->staged = drive != NULL || emu->scenario != NULL || emu->nl != NULL;
    if (drive != NULL) {
        sp_drive_reset(drive);
    }
    return SP_OK;
}
