/* The fixed-step loop of `sixpole-sim run`, compiled once per real-number variant. */
#ifndef SIXPOLE_SIM_LOOP_H
#define SIXPOLE_SIM_LOOP_H

#include <stdio.h>

#include "plantfile.h"
#include "scenario_file.h"

/* Inputs are `rows` rows of SP_NU(n) doubles; row k is held over step k, the last row
 * over any later step. Prints steps + 1 output rows; angles (0 or 1) adds theta_1..theta_n
 * (rad) after the other columns; format is a sim_format_t (output.h). The scenario's
 * plant-side faults act (cut and load_step on the inputs of step k = row k; freeze and
 * offset on the measured w_meas_<i> / theta_meas_<i> columns appended for each mass they
 * name, while the plant's own columns stay the true values); its frame faults need a bus
 * and are reported as not acting. Returns 0, or 1 with a message on stderr when the
 * plant cannot be discretised, the scenario is refused or the output not written. */
int sim_loop_double(const pf_plant_t *plant, const char *plant_path, int method,
                    int angles, const double *inputs, long rows, long steps, int format,
                    const pf_scenario_t *scenario, FILE *out);
int sim_loop_float(const pf_plant_t *plant, const char *plant_path, int method,
                   int angles, const double *inputs, long rows, long steps, int format,
                   const pf_scenario_t *scenario, FILE *out);

#endif
