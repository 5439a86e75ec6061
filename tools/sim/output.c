#include "output.h"

#include <stdint.h>
#include <string.h>

/* .npy format version 1.0: magic, version, 16-bit header length, then a Python dict
 * literal padded with spaces to a multiple of 64 bytes and ended by a newline
 * (numpy.lib.format). */
static const char npy_magic[] = "\x93NUMPY\x01\x00";
#define NPY_PREAMBLE 10
#define NPY_ALIGN 64
#define NPY_HEADER_MAX 256

static int npy_begin(FILE *out, long rows, int columns)
{
    char dict[NPY_HEADER_MAX];
    const int used = snprintf(dict, sizeof dict,
                              "{'descr': '<f8', 'fortran_order': False, 'shape': (%ld, %d), }",
                              rows, columns);
    if (used < 0 || (size_t)used + NPY_ALIGN + 1 > sizeof dict) {
        return -1;
    }
    size_t len = (size_t)used;
    while ((NPY_PREAMBLE + len + 1) % NPY_ALIGN != 0) {
        dict[len++] = ' ';
    }
    dict[len++] = '\n';
    const unsigned char size[2] = {(unsigned char)(len & 0xFFu), (unsigned char)(len >> 8)};
    if (fwrite(npy_magic, 1, sizeof npy_magic - 1, out) != sizeof npy_magic - 1 ||
        fwrite(size, 1, sizeof size, out) != sizeof size || fwrite(dict, 1, len, out) != len) {
        return -1;
    }
    return 0;
}

int sim_output_begin(FILE *out, sim_format_t format, int n, int angles, const sim_extra_t *extra,
                     long rows)
{
    const int columns = 1 + (angles ? 4 : 3) * n + extra->n_act + 2 * extra->n_sens;
    if (format == sim_npy) {
        return npy_begin(out, rows, columns);
    }
    static const char *const blocks[] = {"w", "M", "Mc", "theta"};
    fputs("t", out);
    for (int b = 0; b < (angles ? 4 : 3); ++b) {
        for (int j = 1; j <= n; ++j) {
            fprintf(out, ",%s_%d", blocks[b], j);
        }
    }
    for (int a = 0; a < extra->n_act; ++a) {
        fprintf(out, ",tau_act_%d", extra->act[a]);
    }
    for (int s = 0; s < extra->n_sens; ++s) {
        fprintf(out, ",w_meas_%d,theta_meas_%d", extra->sens[s], extra->sens[s]);
    }
    return fputc('\n', out) == EOF ? -1 : 0;
}

int sim_output_row(FILE *out, sim_format_t format, const double *values, int count,
                   int digits)
{
    if (format == sim_npy) {
        /* Byte by byte, so the file is little-endian whatever the host's order. */
        static unsigned char bytes[SIM_MAX_COLUMNS * sizeof(double)];
        for (int j = 0; j < count; ++j) {
            uint64_t bits;
            memcpy(&bits, &values[j], sizeof bits);
            for (size_t b = 0; b < sizeof bits; ++b) {
                bytes[(size_t)j * sizeof bits + b] = (unsigned char)(bits >> (8u * b));
            }
        }
        return fwrite(bytes, sizeof(double), (size_t)count, out) == (size_t)count ? 0 : -1;
    }
    fprintf(out, "%.17g", values[0]);
    for (int j = 1; j < count; ++j) {
        fprintf(out, ",%.*g", digits, values[j]);
    }
    return fputc('\n', out) == EOF ? -1 : 0;
}
