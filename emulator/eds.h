/* The EDS of a configured CiA 402 drive (`sixpole-emu eds`). */
#ifndef SIXPOLE_EMU_EDS_H
#define SIXPOLE_EMU_EDS_H

#include <stdio.h>

#include "sixpole/cia402.h"

/* Writes the EDS of a drive with configuration cfg at node_id on an n-mass plant to out
 * (file_name goes into [FileInfo]). Returns 0, or -1 when writing failed. */
int emu_eds_write(FILE *out, const sp_cia402_config_t *cfg, unsigned node_id, int n_masses,
                  const char *file_name);

#endif
