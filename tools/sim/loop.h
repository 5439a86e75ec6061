/* The fixed-step loop of `sixpole-sim run`, compiled once per real-number variant. */
#ifndef SIXPOLE_SIM_LOOP_H
#define SIXPOLE_SIM_LOOP_H

#include <stdio.h>

#include "pf_drive.h"
#include "plantfile.h"
#include "scenario_file.h"
#include "sixpole/sixpole.h"

/* With drive->present, the commands go through the drive's actuators and the rows get
 * tau_act_<i>, w_meas_<i> and theta_meas_<i> appended (output.h). Inputs are `rows` rows of SP_NU(n) doubles; row k is held over step k, the last row
 * over any later step. Prints steps + 1 output rows; angles (0 or 1) adds theta_1..theta_n
 * (rad) after the other columns; format is a sim_format_t (output.h). The scenario's
 * plant-side faults act (cut and load_step on the inputs of step k = row k, through the
 * drive's hooks when it has one: a cut by sp_drive_cut, a load step on the mass itself by
 * sp_drive_add_external, past its actuator; freeze and offset on the measured columns, which
 * every mass they name gets, while the plant's own columns stay the true values); its
 * frame faults need a bus and are reported as not acting. Returns 0, or 1 with a message
 * on stderr when the plant cannot be discretised, the scenario is refused or the output
 * not written. isa is the limit on the step's instruction-set level
 * (sp_plant_options_t.isa_limit). */
int sim_loop_double(const pf_plant_t *plant, const pf_drive_t *drive,
                    const pf_scenario_t *scenario, const char *plant_path, int method,
                    sp_isa_t isa, int angles, const double *inputs, long rows, long steps, int format,
                    FILE *out);
int sim_loop_float(const pf_plant_t *plant, const pf_drive_t *drive,
                   const pf_scenario_t *scenario, const char *plant_path, int method,
                   sp_isa_t isa, int angles, const double *inputs, long rows, long steps, int format,
                   FILE *out);

#endif
