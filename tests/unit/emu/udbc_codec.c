/* udbc_codec: the user-DBC signal codec (sp_udbc_decode / sp_udbc_encode) driven from
 * text, for tests/system/test_udbc_cantools.py, which checks it against cantools.
 *
 * Reads lines from stdin and answers each with one line on stdout:
 *   D LEN HEX N SIG...        decode: N physical values ("%.17g", or "err" when not finite)
 *   E LEN N SIG VALUE ...     encode each value into a zeroed frame of LEN bytes, in turn:
 *                             the frame as hex, then the number of saturations
 * SIG is eight numbers: start_bit bits order(0 Motorola, 1 Intel) encoding(0 unsigned,
 * 1 signed, 2 float32, 3 float64) scale offset, then min max. A malformed line is an
 * error on stderr and exit status 1. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sixpole/userdbc.h"

#define LINE_MAX_LEN 65536
#define FRAME_MAX 64

static char line[LINE_MAX_LEN];

static int next_number(char **at, double *v)
{
    char *end;
    *v = strtod(*at, &end);
    if (end == *at) {
        return 0;
    }
    *at = end;
    return 1;
}

static int next_signal(char **at, sp_udbc_signal_t *s)
{
    double v[8];
    int i;

    for (i = 0; i < 8; ++i) {
        if (!next_number(at, &v[i])) {
            return 0;
        }
    }
    memset(s, 0, sizeof *s);
    s->start_bit = (uint16_t)v[0];
    s->bits = (uint8_t)v[1];
    s->order = (uint8_t)v[2];
    s->encoding = (uint8_t)v[3];
    s->scale = v[4];
    s->offset = v[5];
    s->min = v[6];
    s->max = v[7];
    s->mux_value = -1;
    s->to_plant = 1.0;
    return 1;
}

static int hex_digit(int c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

static int run_line(char *at)
{
    uint8_t data[FRAME_MAX];
    sp_udbc_signal_t s;
    double len_v;
    double n_v;
    size_t len;
    int n;
    int i;

    if (*at != 'D' && *at != 'E') {
        return 0;
    }
    if (*at++ == 'D') {
        char *end;
        if (!next_number(&at, &len_v) || len_v < 0.0 || len_v > FRAME_MAX) {
            return 0;
        }
        len = (size_t)len_v;
        while (*at == ' ') {
            ++at;
        }
        for (i = 0; i < (int)len; ++i) {
            int hi = hex_digit(at[2 * i]);
            int lo = hi < 0 ? -1 : hex_digit(at[2 * i + 1]);
            if (lo < 0) {
                return 0;
            }
            data[i] = (uint8_t)(hi * 16 + lo);
        }
        at += 2 * len;
        n_v = strtod(at, &end);
        if (end == at) {
            return 0;
        }
        at = end;
        for (i = 0; i < (int)n_v; ++i) {
            double v;
            if (!next_signal(&at, &s)) {
                return 0;
            }
            if (sp_udbc_decode(&s, data, len, &v) == SP_OK) {
                printf("%s%.17g", i > 0 ? " " : "", v);
            } else {
                printf("%serr", i > 0 ? " " : "");
            }
        }
        printf("\n");
        return 1;
    }
    if (!next_number(&at, &len_v) || len_v < 0.0 || len_v > FRAME_MAX ||
        !next_number(&at, &n_v)) {
        return 0;
    }
    len = (size_t)len_v;
    memset(data, 0, sizeof data);
    n = (int)n_v;
    {
        uint32_t saturated = 0u;
        for (i = 0; i < n; ++i) {
            double v;
            if (!next_signal(&at, &s) || !next_number(&at, &v)) {
                return 0;
            }
            saturated += sp_udbc_encode(&s, v, data, len);
        }
        for (i = 0; i < (int)len; ++i) {
            printf("%02x", data[i]);
        }
        printf(" %u\n", (unsigned)saturated);
    }
    return 1;
}

int main(void)
{
    int lineno = 0;

    while (fgets(line, sizeof line, stdin) != NULL) {
        ++lineno;
        if (!run_line(line)) {
            fprintf(stderr, "udbc_codec: line %d: malformed command\n", lineno);
            return 1;
        }
        if (fflush(stdout) != 0) {
            return 1;
        }
    }
    return 0;
}
