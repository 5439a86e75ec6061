/* The two output formats of `sixpole-sim run`: CSV text, and NumPy's .npy (a binary
 * float64 matrix a long offline run can write and read back without formatting numbers). */
#ifndef SIXPOLE_SIM_OUTPUT_H
#define SIXPOLE_SIM_OUTPUT_H

#include <stdio.h>

#include "sixpole/sixpole.h"

typedef enum { sim_csv = 0, sim_npy } sim_format_t;

/* Most values one row holds: t, then w, M, Mc and theta of up to SP_MAX_MASSES masses,
 * then a drive's tau_act, w_meas and theta_meas. */
#define SIM_MAX_COLUMNS (1 + SP_NY(SP_MAX_MASSES) + 3 * SP_MAX_MASSES)

/* The drive's columns after the plant's: tau_act_<i> for the masses act[0..n_act), then
 * w_meas_<i>, theta_meas_<i> for each of sens[0..n_sens) (1-based mass numbers). */
typedef struct {
    int n_act;
    int act[SP_MAX_MASSES];
    int n_sens;
    int sens[SP_MAX_MASSES];
} sim_extra_t;

/* Writes what precedes the rows: the CSV header line, or the .npy header of a
 * (rows x 1 + 3n [+ n]) little-endian float64 matrix. Returns 0, or -1 when the
 * write failed. */
int sim_output_begin(FILE *out, sim_format_t format, int n, int angles, const sim_extra_t *extra,
                     long rows);

/* Writes one row of `count` values (count <= SIM_MAX_COLUMNS). CSV prints t with 17
 * significant digits and the others with `digits` (enough to round-trip the kernel's
 * number type); .npy stores every value exactly. Returns 0, or -1 when a write failed
 * (a full disk, a closed pipe). */
int sim_output_row(FILE *out, sim_format_t format, const double *values, int count,
                   int digits);

#endif
