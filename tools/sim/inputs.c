#include "inputs.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "sixpole/sixpole.h"

#define MAX_COLUMNS (SP_NU(SP_MAX_MASSES) + 64)
/* Column target for "t", read and ignored. */
#define COLUMN_IGNORED (-1)

typedef struct {
    const char *name;
    int n;
    int map[MAX_COLUMNS];
    int ncols;
    long lineno;
    long cap;
    sim_inputs_t *out;
    char *err;
    size_t err_len;
} parser_t;

#if defined(__GNUC__)
__attribute__((format(printf, 2, 3)))
#endif
static int fail(parser_t *ps, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ps->err, ps->err_len, fmt, ap);
    va_end(ap);
    return -1;
}

/* The slot of u a header cell names, COLUMN_IGNORED for t, or -2 for an unknown name. */
static int column_target(const char *cell, int n)
{
    long idx = 0;
    if (strcmp(cell, "w0") == 0) {
        return SP_U_W0(n);
    }
    if (strcmp(cell, "t") == 0) {
        return COLUMN_IGNORED;
    }
    if (strncmp(cell, "tau_", 4) == 0 && cli_parse_long(cell + 4, &idx) == 0 && idx >= 1 &&
        idx <= n) {
        return (int)idx - 1;
    }
    return -2;
}

static int read_header(parser_t *ps, char *line)
{
    char *cell = line;
    for (;;) {
        char *comma = strchr(cell, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        while (*cell == ' ') {
            ++cell;
        }
        const int target = column_target(cell, ps->n);
        if (target == -2) {
            return fail(ps,
                        "%s:%ld: unknown column '%s' (the plant has %d mass%s: expected "
                        "tau_1..tau_%d, w0 or t)",
                        ps->name, ps->lineno, cell, ps->n, ps->n == 1 ? "" : "es", ps->n);
        }
        for (int c = 0; c < ps->ncols; ++c) {
            if (target >= 0 && ps->map[c] == target) {
                return fail(ps, "%s:%ld: column '%s' given twice", ps->name, ps->lineno, cell);
            }
        }
        if (ps->ncols >= MAX_COLUMNS) {
            return fail(ps, "%s:%ld: too many columns (at most %d)", ps->name, ps->lineno,
                        MAX_COLUMNS);
        }
        ps->map[ps->ncols++] = target;
        if (comma == NULL) {
            return 0;
        }
        cell = comma + 1;
    }
}

static int read_row(parser_t *ps, char *line)
{
    const int nu = SP_NU(ps->n);
    sim_inputs_t *in = ps->out;
    if (in->n_rows == ps->cap) {
        const long cap = ps->cap > 0 ? 2 * ps->cap : 1024;
        double *grown = realloc(in->rows, (size_t)cap * (size_t)nu * sizeof *grown);
        if (grown == NULL) {
            return fail(ps, "%s:%ld: out of memory", ps->name, ps->lineno);
        }
        in->rows = grown;
        ps->cap = cap;
    }
    double *row = in->rows + in->n_rows * nu;
    for (int j = 0; j < nu; ++j) {
        row[j] = 0.0;
    }
    int c = 0;
    char *cell = line;
    for (;;) {
        char *comma = strchr(cell, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (c >= ps->ncols) {
            return fail(ps, "%s:%ld: more cells than the %d columns of the header", ps->name,
                        ps->lineno, ps->ncols);
        }
        char *end = NULL;
        errno = 0;
        const double v = strtod(cell, &end);
        while (*end == ' ') {
            ++end;
        }
        if (end == cell || *end != '\0' || errno == ERANGE || !isfinite(v)) {
            return fail(ps, "%s:%ld: cell %d: not a finite number: '%s'", ps->name, ps->lineno,
                        c + 1, cell);
        }
        if (ps->map[c] >= 0) {
            row[ps->map[c]] = v;
        }
        ++c;
        if (comma == NULL) {
            break;
        }
        cell = comma + 1;
    }
    if (c != ps->ncols) {
        return fail(ps, "%s:%ld: %d cells, the header has %d columns", ps->name, ps->lineno, c,
                    ps->ncols);
    }
    ++in->n_rows;
    return 0;
}

int sim_inputs_parse(const char *name, const char *data, size_t len, int n, sim_inputs_t *out,
                     char *err, size_t err_len)
{
    parser_t ps;
    memset(&ps, 0, sizeof ps);
    ps.name = name;
    ps.n = n;
    ps.out = out;
    ps.err = err;
    ps.err_len = err_len;
    out->rows = NULL;
    out->n_rows = 0;
    /* One writable copy, cut into NUL-terminated lines in place. */
    char *text = malloc(len + 1);
    if (text == NULL) {
        return fail(&ps, "%s: out of memory", name);
    }
    if (len > 0) {
        memcpy(text, data, len);
    }
    text[len] = '\0';
    int status = 0;
    size_t pos = 0;
    while (status == 0 && pos < len) {
        char *line = text + pos;
        char *nl = memchr(line, '\n', len - pos);
        size_t line_len = nl != NULL ? (size_t)(nl - line) : len - pos;
        pos += line_len + (nl != NULL ? 1u : 0u);
        ++ps.lineno;
        if (line_len > 0 && line[line_len - 1] == '\r') {
            --line_len;
        }
        if (line_len > SIM_INPUTS_LINE_MAX) {
            status = fail(&ps, "%s:%ld: line too long (more than %d bytes)", name, ps.lineno,
                          SIM_INPUTS_LINE_MAX);
        } else if (memchr(line, '\0', line_len) != NULL) {
            status = fail(&ps, "%s:%ld: a NUL byte (not a text file?)", name, ps.lineno);
        } else if (line_len > 0) {
            line[line_len] = '\0';
            status = ps.ncols == 0 ? read_header(&ps, line) : read_row(&ps, line);
        }
    }
    free(text);
    if (status == 0 && ps.ncols == 0) {
        status = fail(&ps, "%s: empty file (expected a header such as 'tau_1,w0')", name);
    }
    /* read_row counts the rows through ps.out. */
    // cppcheck-suppress knownConditionTrueFalse
    if (status == 0 && out->n_rows == 0) {
        status = fail(&ps, "%s: no input rows after the header", name);
    }
    if (status != 0) {
        sim_inputs_free(out);
    }
    return status;
}

int sim_inputs_read(const char *path, int n, sim_inputs_t *out, char *err, size_t err_len)
{
    out->rows = NULL;
    out->n_rows = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    char *text = NULL;
    size_t len = 0;
    size_t cap = 0;
    int status = 0;
    for (;;) {
        if (len == cap) {
            cap = cap > 0 ? 2 * cap : 65536;
            char *grown = realloc(text, cap);
            if (grown == NULL) {
                snprintf(err, err_len, "%s: out of memory", path);
                status = -1;
                break;
            }
            text = grown;
        }
        const size_t got = fread(text + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f)) {
                snprintf(err, err_len, "%s: read error", path);
                status = -1;
            }
            break;
        }
    }
    (void)fclose(f);
    if (status == 0) {
        status = sim_inputs_parse(path, text, len, n, out, err, err_len);
    }
    free(text);
    return status;
}

void sim_inputs_free(sim_inputs_t *in)
{
    free(in->rows);
    in->rows = NULL;
    in->n_rows = 0;
}
