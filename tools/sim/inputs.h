/* The input table of sixpole-sim run (U.csv): a header naming columns tau_1..tau_n, w0
 * and t in any order, then rows of finite numbers. Parsed from memory, so that the file
 * reader and the fuzz harness (tests/fuzz/) share one parser. */
#ifndef SIXPOLE_SIM_INPUTS_H
#define SIXPOLE_SIM_INPUTS_H

#include <stddef.h>

/* Rows of SP_NU(n) values each (inputs u[k], missing columns 0), heap-allocated. */
typedef struct {
    double *rows;
    long n_rows;
} sim_inputs_t;

/* Longest line accepted, in bytes without the line end. */
#define SIM_INPUTS_LINE_MAX 65535

/* Parses len bytes of CSV text (need not be NUL-terminated) for an n-mass plant
 * (1 <= n <= SP_MAX_MASSES). Lines end in LF or CRLF; blank lines are skipped. Returns 0
 * with *out filled (at least one row; release with sim_inputs_free), or -1 with err set to
 * "NAME:LINE: problem" (the column, the cell, or what is missing). */
int sim_inputs_parse(const char *name, const char *data, size_t len, int n, sim_inputs_t *out,
                     char *err, size_t err_len);

/* Reads the file at path and parses it as above. Returns 0, or -1 with err set (including
 * "PATH: cannot open: reason"). */
int sim_inputs_read(const char *path, int n, sim_inputs_t *out, char *err, size_t err_len);

void sim_inputs_free(sim_inputs_t *in);

#endif
