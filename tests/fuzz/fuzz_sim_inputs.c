/* The input-CSV reader of sixpole-sim run (tools/sim/inputs.c) on arbitrary bytes, for a
 * two-mass plant and for the largest one.
 * Properties: a failure leaves a message naming the file and no rows; an accepted table
 * has at least one row, every value finite; a table valid for two masses (columns tau_1,
 * tau_2, w0, t) is valid for SP_MAX_MASSES masses too, with the same values in the same
 * places (w0 moves to the larger plant's slot). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "inputs.h"
#include "sixpole/sixpole.h"

#define NAME "fuzz.csv"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int parse(const uint8_t *data, size_t size, int n, sim_inputs_t *in)
{
    char err[512];
    memset(err, 0, sizeof err);
    const int st = sim_inputs_parse(NAME, (const char *)data, size, n, in, err, sizeof err);
    if (st != 0) {
        FUZZ_REQUIRE(st == -1, "status");
        FUZZ_REQUIRE(strncmp(err, NAME, strlen(NAME)) == 0, "message names the file");
        FUZZ_REQUIRE(in->rows == NULL && in->n_rows == 0, "no rows after a failure");
        return st;
    }
    FUZZ_REQUIRE(in->n_rows >= 1 && in->rows != NULL, "at least one row");
    const long values = in->n_rows * SP_NU(n);
    for (long i = 0; i < values; ++i) {
        FUZZ_REQUIRE(isfinite(in->rows[i]), "values finite");
    }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sim_inputs_t small;
    sim_inputs_t large;
    const int st_small = parse(data, size, 2, &small);
    const int st_large = parse(data, size, SP_MAX_MASSES, &large);
    if (st_small == 0) {
        FUZZ_REQUIRE(st_large == 0, "two-mass table accepted for the largest plant");
        FUZZ_REQUIRE(small.n_rows == large.n_rows, "same row count");
        const int nus = SP_NU(2);
        const int nul = SP_NU(SP_MAX_MASSES);
        for (long k = 0; k < small.n_rows; ++k) {
            const double *s = small.rows + k * nus;
            const double *l = large.rows + k * nul;
            FUZZ_REQUIRE(memcmp(&s[0], &l[0], 2 * sizeof *s) == 0, "same torques");
            FUZZ_REQUIRE(memcmp(&s[SP_U_W0(2)], &l[SP_U_W0(SP_MAX_MASSES)], sizeof *s) == 0,
                         "same w0");
        }
    }
    sim_inputs_free(&small);
    sim_inputs_free(&large);
    return 0;
}
