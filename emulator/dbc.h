/* The DBC file of a configuration (`sixpole-emu dbc`). */
#ifndef SIXPOLE_EMU_DBC_H
#define SIXPOLE_EMU_DBC_H

#include <stdio.h>

#include "config.h"
#include "sixpole/odrive.h"

/* Writes the DBC of cfg's profile for its plant to out, generated from the same layout
 * rules as the core (lib/src/emu/PROTOCOL.md). Returns 0, or -1 when writing failed. */
int emu_dbc_write(FILE *out, const emu_config_t *cfg);

/* Writes the DBC of the ODrive CANSimple profile for node_id (and the load encoder's node)
 * in the names of ODrive's own DBC for that firmware version; path goes into the comment.
 * Returns 0, or -1 when writing failed. */
int emu_dbc_write_odrive(FILE *out, const sp_odrive_config_t *od, unsigned node_id,
                         const char *path);

#endif
