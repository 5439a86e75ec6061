/* Argument and plant-file handling shared by the sixpole-sim subcommands. */
#ifndef SIXPOLE_SIM_CLI_H
#define SIXPOLE_SIM_CLI_H

#include "pf_drive.h"
#include "plantfile.h"
#include "scenario_file.h"

/* A whole decimal number; 0 or -1. */
int cli_parse_long(const char *s, long *out);

/* A finite number above zero; 0 or -1. */
int cli_parse_positive(const char *s, double *out);

/* Reads the plant part of `path` (a `can:` section is allowed and left to sixpole-emu).
 * Returns 0, or 1 after printing
 * "sixpole-sim CMD: file:line: key: problem" on stderr. */
int cli_read_plant(const char *cmd, const char *path, pf_plant_t *plant);
/* Reads the file's scenario: and seed: (scenario_file.h) for a plant of step step_s;
 * returns 0, or 1 after printing the error. */
int cli_read_scenario(const char *cmd, const char *path, double step_s, pf_scenario_t *sc);

/* cli_read_plant and the drive's sections (actuator, sensors, seed, load_profile) into
 * drive (free it with pf_drive_free, also after a failure). */
int cli_read_plant_drive(const char *cmd, const char *path, pf_plant_t *plant,
                         pf_drive_t *drive);

/* The component that --mass `mass_arg` (parsed as `mass`, >= 1) names. Returns 0, or 2
 * after printing which masses the plant has. */
int cli_component(const char *cmd, const char *mass_arg, long mass, const pf_plant_t *plant,
                  const sp_component_t **component);

#endif
