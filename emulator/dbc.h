/* The DBC file of a configuration (`sixpole-emu dbc`). */
#ifndef SIXPOLE_EMU_DBC_H
#define SIXPOLE_EMU_DBC_H

#include <stdio.h>

#include "config.h"

/* Writes the DBC of cfg's profile for its plant to out, generated from the same layout
 * rules as the core (lib/src/emu/PROTOCOL.md). Returns 0, or -1 when writing failed. */
int emu_dbc_write(FILE *out, const emu_config_t *cfg);

#endif
