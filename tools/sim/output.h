/* The two output formats of `sixpole-sim run`: CSV text, and NumPy's .npy (a binary
 * float64 matrix a long offline run can write and read back without formatting numbers). */
#ifndef SIXPOLE_SIM_OUTPUT_H
#define SIXPOLE_SIM_OUTPUT_H

#include <stdio.h>

#include "sixpole/sixpole.h"

typedef enum { sim_csv = 0, sim_npy } sim_format_t;

/* Most values one row holds: t, then w, M, Mc and theta of up to SP_MAX_MASSES masses,
 * then appended columns (a measured speed and angle per mass at most). */
#define SIM_MAX_COLUMNS (1 + SP_NY(SP_MAX_MASSES) + 2 * SP_MAX_MASSES)

/* Writes what precedes the rows: the CSV header line, or the .npy header of a
 * (rows x 1 + 3n [+ n] + n_extra) little-endian float64 matrix; extra names the
 * n_extra columns appended after the plant's (w_meas_1, ...). Returns 0, or -1 when the
 * write failed. */
int sim_output_begin(FILE *out, sim_format_t format, int n, int angles, long rows,
                     const char *const *extra, int n_extra);

/* Writes one row of `count` values (count <= SIM_MAX_COLUMNS). CSV prints t with 17
 * significant digits and the others with `digits` (enough to round-trip the kernel's
 * number type); .npy stores every value exactly. Returns 0, or -1 when a write failed
 * (a full disk, a closed pipe). */
int sim_output_row(FILE *out, sim_format_t format, const double *values, int count,
                   int digits);

#endif
