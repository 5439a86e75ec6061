/* The drive's sections of a plant file: `actuator:`, `sensors:`, `seed:`, `load_profile:`.
 * Each value is checked where it is read, so the message names its line and key; the
 * library's own check (sp_drive_check) runs after, on the whole configuration. */
#include "pf_drive.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CONTEXT_LEN 64
#define CSV_LINE_LEN 4096
#define TORQUE_PREFIX "torque_"

#if defined(__GNUC__)
__attribute__((format(printf, 6, 7)))
#endif
static void fail_at(pf_error_t *err, const pf_doc_t *doc, int line, const char *context,
                    const char *key, const char *fmt, ...)
{
    char problem[PF_ERROR_LEN / 2];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(problem, sizeof problem, fmt, ap);
    va_end(ap);
    snprintf(err->text, sizeof err->text, "%.255s:%d: %.80s%s%.80s: %.500s", doc->path, line,
             context, key[0] != '\0' ? "." : "", key, problem);
}

static int node_line(const yaml_node_t *node)
{
    return node != NULL ? (int)node->start_mark.line + 1 : 0;
}

/* A `mass:` value: a mass number 1..n or a mass's name. Returns the number or 0 (err set). */
static int resolve_mass(const pf_doc_t *doc, const pf_plant_t *plant, const char *text, int line,
                        const char *context, pf_error_t *err)
{
    char *end = NULL;
    errno = 0;
    const long v = strtol(text, &end, 10);
    if (end != text && *end == '\0' && errno == 0) {
        if (v >= 1 && v <= plant->n_masses) {
            return (int)v;
        }
        fail_at(err, doc, line, context, "mass", "unknown mass %ld (the plant has masses 1..%d)",
                v, plant->n_masses);
        return 0;
    }
    int found = 0;
    for (int i = 0; i < plant->n_masses; ++i) {
        if (strcmp(plant->names[i], text) == 0) {
            if (found != 0) {
                fail_at(err, doc, line, context, "mass",
                        "the name '%s' is shared by masses %d and %d: use the mass number",
                        text, found, i + 1);
                return 0;
            }
            found = i + 1;
        }
    }
    if (found == 0) {
        fail_at(err, doc, line, context, "mass",
                "unknown mass '%s' (give a mass number 1..%d or a mass's name)", text,
                plant->n_masses);
    }
    return found;
}

static int check_nonnegative(const pf_doc_t *doc, const pf_field_t *f, double v,
                             const char *context, pf_error_t *err)
{
    if (f->seen && !(v >= 0.0)) {
        fail_at(err, doc, f->line, context, f->key, "must not be negative (got %.17g)", v);
        return -1;
    }
    return 0;
}

static int check_delay(const pf_doc_t *doc, const pf_field_t *f, long v, const char *context,
                       pf_error_t *err)
{
    if (f->seen && (v < 0 || v > SP_DRIVE_MAX_DELAY)) {
        fail_at(err, doc, f->line, context, f->key, "must be a whole number of steps 0..%d (got %ld)",
                SP_DRIVE_MAX_DELAY, v);
        return -1;
    }
    return 0;
}

/* A mass that appears twice in one section. */
static int check_unique(const pf_doc_t *doc, int *line_of_mass, int mass, int line,
                        const char *context, const char *section, pf_error_t *err)
{
    if (line_of_mass[mass - 1] != 0) {
        fail_at(err, doc, line, context, "mass", "mass %d is already in %s (line %d)", mass,
                section, line_of_mass[mass - 1]);
        return -1;
    }
    line_of_mass[mass - 1] = line;
    return 0;
}

static int read_ripple(pf_doc_t *doc, yaml_node_t *list, const char *context,
                       sp_actuator_config_t *a, pf_error_t *err)
{
    char sub[CONTEXT_LEN + 32]; /* the context, ".ripple[", a long and "]" */
    if (list->type != YAML_SEQUENCE_NODE) {
        fail_at(err, doc, node_line(list), context, "ripple",
                "expected a list of harmonics ({order, amplitude, phase})");
        return -1;
    }
    const long count = list->data.sequence.items.top - list->data.sequence.items.start;
    if (count > SP_DRIVE_MAX_HARMONICS) {
        fail_at(err, doc, node_line(list), context, "ripple",
                "%ld harmonics, at most %d are taken", count, SP_DRIVE_MAX_HARMONICS);
        return -1;
    }
    for (long h = 0; h < count; ++h) {
        yaml_node_t *item = yaml_document_get_node(&doc->doc, list->data.sequence.items.start[h]);
        long order = 0;
        double amplitude = 0.0;
        double phase = 0.0;
        pf_field_t fields[] = {
            {"order", pf_int, &order, 0, 1, 0, 0},
            {"amplitude", pf_double, &amplitude, 0, 1, 0, 0},
            {"phase", pf_double, &phase, 0, 0, 0, 0},
        };
        snprintf(sub, sizeof sub, "%s.ripple[%ld]", context, h + 1);
        if (pf_map_read(doc, item, sub, fields, sizeof fields / sizeof fields[0], err) != 0) {
            return -1;
        }
        if (order < 1 || order > INT32_MAX) {
            fail_at(err, doc, fields[0].line, sub, "order",
                    "must be a harmonic number of at least 1 per revolution (got %ld)", order);
            return -1;
        }
        a->ripple[h] = (sp_ripple_t){(int)order, amplitude, phase};
    }
    a->n_ripple = (int)count;
    return 0;
}

static int read_actuator(pf_doc_t *doc, yaml_node_t *node, int index, int list,
                         const pf_plant_t *plant, int *line_of_mass, pf_drive_t *drive,
                         pf_error_t *err)
{
    char context[CONTEXT_LEN];
    if (list) {
        snprintf(context, sizeof context, "actuator[%d]", index + 1);
    } else {
        snprintf(context, sizeof context, "actuator");
    }
    sp_actuator_config_t *a = &drive->cfg.actuators[index];
    char mass[PF_NAME_LEN] = "";
    long delay = 0;
    yaml_node_t *ripple = NULL;
    pf_field_t fields[] = {
        {"mass", pf_string, mass, sizeof mass, 1, 0, 0},
        {"time_constant", pf_double, &a->time_constant_s, 0, 0, 0, 0},
        {"delay_steps", pf_int, &delay, 0, 0, 0, 0},
        {"slew_rate", pf_double, &a->slew_rate_nm_s, 0, 0, 0, 0},
        {"torque_limit", pf_double, &a->torque_limit_nm, 0, 0, 0, 0},
        {"ripple", pf_node, &ripple, 0, 0, 0, 0},
    };
    if (pf_map_read(doc, node, context, fields, sizeof fields / sizeof fields[0], err) != 0) {
        return -1;
    }
    a->mass = resolve_mass(doc, plant, mass, fields[0].line, context, err);
    if (a->mass == 0 ||
        check_unique(doc, line_of_mass, a->mass, fields[0].line, context, "actuator", err) != 0 ||
        check_nonnegative(doc, &fields[1], a->time_constant_s, context, err) != 0 ||
        check_delay(doc, &fields[2], delay, context, err) != 0 ||
        check_nonnegative(doc, &fields[3], a->slew_rate_nm_s, context, err) != 0 ||
        check_nonnegative(doc, &fields[4], a->torque_limit_nm, context, err) != 0) {
        return -1;
    }
    if (fields[3].seen && !(a->slew_rate_nm_s > 0.0)) {
        fail_at(err, doc, fields[3].line, context, "slew_rate",
                "must be positive (N m/s; leave the key out for no limit)");
        return -1;
    }
    if (fields[4].seen && !(a->torque_limit_nm > 0.0)) {
        fail_at(err, doc, fields[4].line, context, "torque_limit",
                "must be positive (N m; leave the key out for no limit)");
        return -1;
    }
    a->delay_steps = (int)delay;
    if (ripple != NULL) {
        if (read_ripple(doc, ripple, context, a, err) != 0) {
            return -1;
        }
        drive->needs_angles |= a->n_ripple > 0;
    }
    return 0;
}

static int read_sensor(pf_doc_t *doc, yaml_node_t *node, int index, const pf_plant_t *plant,
                       int *line_of_mass, pf_drive_t *drive, pf_error_t *err)
{
    char context[CONTEXT_LEN];
    snprintf(context, sizeof context, "sensors[%d]", index + 1);
    sp_sensor_config_t *s = &drive->cfg.sensors[index];
    char mass[PF_NAME_LEN] = "";
    char speed[16] = "";
    long counts = 0;
    long delay = 0;
    long span = 1;
    double gain = 1.0;
    pf_field_t fields[] = {
        {"mass", pf_string, mass, sizeof mass, 1, 0, 0},
        {"counts_per_rev", pf_int, &counts, 0, 0, 0, 0},
        {"speed", pf_string, speed, sizeof speed, 0, 0, 0},
        {"filter_time_constant", pf_double, &s->filter_time_constant_s, 0, 0, 0, 0},
        {"noise_std", pf_double, &s->noise_std_rad_s, 0, 0, 0, 0},
        {"offset", pf_double, &s->offset_rad_s, 0, 0, 0, 0},
        {"gain", pf_double, &gain, 0, 0, 0, 0},
        {"delay_steps", pf_int, &delay, 0, 0, 0, 0},
        {"sample_steps", pf_int, &span, 0, 0, 0, 0},
    };
    if (pf_map_read(doc, node, context, fields, sizeof fields / sizeof fields[0], err) != 0) {
        return -1;
    }
    if (fields[8].seen && (span < 1 || span > UINT16_MAX)) {
        fail_at(err, doc, fields[8].line, context, "sample_steps",
                "must be 1..65535 steps (the difference estimate's span; got %ld)", span);
        return -1;
    }
    s->sample_steps = (int)span;
    s->mass = resolve_mass(doc, plant, mass, fields[0].line, context, err);
    if (s->mass == 0 ||
        check_unique(doc, line_of_mass, s->mass, fields[0].line, context, "sensors", err) != 0 ||
        check_nonnegative(doc, &fields[3], s->filter_time_constant_s, context, err) != 0 ||
        check_nonnegative(doc, &fields[4], s->noise_std_rad_s, context, err) != 0 ||
        check_delay(doc, &fields[7], delay, context, err) != 0) {
        return -1;
    }
    if (fields[1].seen && (counts < 1 || counts > INT32_MAX)) {
        fail_at(err, doc, fields[1].line, context, "counts_per_rev",
                "must be at least 1 (got %ld; leave the key out for an unquantised angle)",
                counts);
        return -1;
    }
    s->counts_per_rev = counts;
    if (!fields[2].seen || strcmp(speed, "true") == 0) {
        s->speed = sp_speed_true;
    } else if (strcmp(speed, "difference") == 0) {
        s->speed = sp_speed_difference;
    } else if (strcmp(speed, "filter") == 0) {
        s->speed = sp_speed_filter;
    } else {
        fail_at(err, doc, fields[2].line, context, "speed",
                "unknown estimate '%s' (expected difference, filter or true)", speed);
        return -1;
    }
    if (s->speed == sp_speed_filter && !(s->filter_time_constant_s > 0.0)) {
        fail_at(err, doc, fields[3].seen ? fields[3].line : fields[2].line, context,
                "filter_time_constant", "speed: filter needs a positive filter_time_constant (s)%s",
                fields[3].seen ? "" : ", which is missing");
        return -1;
    }
    if (fields[3].seen && s->speed != sp_speed_filter) {
        fail_at(err, doc, fields[3].line, context, "filter_time_constant",
                "only speed: filter has a filter (this sensor's speed is %s)",
                fields[2].seen ? speed : "true");
        return -1;
    }
    if (fields[6].seen && !(gain > 0.0)) {
        fail_at(err, doc, fields[6].line, context, "gain", "must be positive (got %.17g)", gain);
        return -1;
    }
    s->gain_error = gain - 1.0;
    s->delay_steps = (int)delay;
    drive->needs_angles |= counts > 0 || s->speed != sp_speed_true;
    return 0;
}

static int read_list(pf_doc_t *doc, yaml_node_t *node, const char *key, int map_allowed,
                     const pf_plant_t *plant, pf_drive_t *drive, pf_error_t *err)
{
    int line_of_mass[SP_MAX_MASSES] = {0};
    const int actuators = strcmp(key, "actuator") == 0;
    if (map_allowed && node->type == YAML_MAPPING_NODE) {
        drive->cfg.n_actuators = 1;
        return read_actuator(doc, node, 0, 0, plant, line_of_mass, drive, err);
    }
    if (node->type != YAML_SEQUENCE_NODE) {
        fail_at(err, doc, node_line(node), key, "",
                map_allowed ? "expected a mapping (one driven mass) or a list of them"
                            : "expected a list of mappings, one per sensed mass");
        return -1;
    }
    const long count = node->data.sequence.items.top - node->data.sequence.items.start;
    if (count > plant->n_masses) {
        fail_at(err, doc, node_line(node), key, "", "%ld entries for a plant of %d masses", count,
                plant->n_masses);
        return -1;
    }
    for (long i = 0; i < count; ++i) {
        yaml_node_t *item = yaml_document_get_node(&doc->doc, node->data.sequence.items.start[i]);
        const int status =
            actuators ? read_actuator(doc, item, (int)i, 1, plant, line_of_mass, drive, err)
                      : read_sensor(doc, item, (int)i, plant, line_of_mass, drive, err);
        if (status != 0) {
            return -1;
        }
    }
    if (actuators) {
        drive->cfg.n_actuators = (int)count;
    } else {
        drive->cfg.n_sensors = (int)count;
    }
    return 0;
}

/* The CSV's path: as written when absolute, else beside the YAML file. */
static void csv_path(const pf_doc_t *doc, const char *file, char *out, size_t len)
{
    const char *slash = strrchr(doc->path, '/');
    if (file[0] == '/' || slash == NULL) {
        snprintf(out, len, "%s", file);
        return;
    }
    snprintf(out, len, "%.*s/%s", (int)(slash - doc->path), doc->path, file);
}

/* Splits a CSV line in place at commas (no quoting: the file holds numbers and names);
 * trims spaces and the line end. Returns the number of fields. */
static int split(char *line, char **fields, int max)
{
    int n = 0;
    char *p = line;
    for (;;) {
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (n == max) {
            return max + 1;
        }
        fields[n++] = p;
        char *comma = strchr(p, ',');
        char *end = comma != NULL ? comma : p + strlen(p);
        char *q = end;
        while (q > p && (q[-1] == ' ' || q[-1] == '\t' || q[-1] == '\r' || q[-1] == '\n')) {
            --q;
        }
        *q = '\0';
        if (comma == NULL) {
            return n;
        }
        p = comma + 1;
    }
}

static int read_csv(const pf_doc_t *doc, int yaml_line, const pf_plant_t *plant,
                    pf_drive_t *drive, pf_error_t *err)
{
    FILE *f = fopen(drive->load_path, "r");
    if (f == NULL) {
        fail_at(err, doc, yaml_line, "load_profile", "file", "cannot open %s: %s", drive->load_path,
                strerror(errno));
        return -1;
    }
    char line[CSV_LINE_LEN];
    char *cols[SP_MAX_MASSES + 2];
    const char *path = drive->load_path;
    int status = -1;
    int lineno = 0;
    size_t cap = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        ++lineno;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            snprintf(err->text, sizeof err->text, "%s:%d: line longer than %d characters", path,
                     lineno, CSV_LINE_LEN - 1);
            goto done;
        }
        char *p = line;
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (*p == '\0' || *p == '\n' || *p == '\r' || *p == '#') {
            continue;
        }
        const int n = split(p, cols, SP_MAX_MASSES + 1);
        if (drive->load_columns == 0) {
            /* The header: time, then a torque column per mass (torque_<i> or a name). */
            if (n > SP_MAX_MASSES + 1 || n < 2 || strcmp(cols[0], "time") != 0) {
                snprintf(err->text, sizeof err->text,
                         "%s:%d: header: expected 'time' and then one column per loaded mass "
                         "(torque_<i> or the mass's name), got '%s'",
                         path, lineno, cols[0]);
                goto done;
            }
            int seen[SP_MAX_MASSES] = {0};
            for (int c = 1; c < n; ++c) {
                int m = 0;
                const size_t plen = strlen(TORQUE_PREFIX);
                if (strncmp(cols[c], TORQUE_PREFIX, plen) == 0) {
                    char *end = NULL;
                    const long v = strtol(cols[c] + plen, &end, 10);
                    m = end != cols[c] + plen && *end == '\0' && v >= 1 && v <= plant->n_masses
                            ? (int)v
                            : 0;
                }
                for (int i = 0; m == 0 && i < plant->n_masses; ++i) {
                    if (strcmp(plant->names[i], cols[c]) == 0) {
                        m = i + 1;
                    }
                }
                if (m == 0) {
                    snprintf(err->text, sizeof err->text,
                             "%s:%d: column %d '%s': unknown mass (expected torque_1..torque_%d "
                             "or a mass's name)",
                             path, lineno, c + 1, cols[c], plant->n_masses);
                    goto done;
                }
                if (seen[m - 1]) {
                    snprintf(err->text, sizeof err->text,
                             "%s:%d: column %d '%s': mass %d has a column already", path, lineno,
                             c + 1, cols[c], m);
                    goto done;
                }
                seen[m - 1] = 1;
                drive->load_mass[c - 1] = m;
            }
            drive->load_columns = n - 1;
            continue;
        }
        const int stride = drive->load_columns + 1;
        if (n != stride) {
            snprintf(err->text, sizeof err->text, "%s:%d: %d values, the header has %d", path,
                     lineno, n, stride);
            goto done;
        }
        if ((size_t)drive->load_rows + 1 > cap) {
            cap = cap == 0 ? 64 : 2 * cap;
            double *grown = realloc(drive->load_table, cap * (size_t)stride * sizeof(double));
            if (grown == NULL) {
                snprintf(err->text, sizeof err->text, "%s: out of memory", path);
                goto done;
            }
            drive->load_table = grown;
        }
        double *row = drive->load_table + (size_t)drive->load_rows * (size_t)stride;
        for (int c = 0; c < stride; ++c) {
            char *end = NULL;
            errno = 0;
            const double v = strtod(cols[c], &end);
            if (end == cols[c] || *end != '\0' || errno == ERANGE || !isfinite(v)) {
                snprintf(err->text, sizeof err->text, "%s:%d: %s: expected a finite number, got '%s'",
                         path, lineno, c == 0 ? "time" : "torque", cols[c]);
                goto done;
            }
            row[c] = v;
        }
        if (drive->load_rows > 0 && !(row[0] > row[-stride])) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: time: must increase from row to row (%.17g after %.17g)", path,
                     lineno, row[0], row[-stride]);
            goto done;
        }
        if (!(row[0] >= 0.0)) {
            snprintf(err->text, sizeof err->text, "%s:%d: time: must not be negative (got %.17g)",
                     path, lineno, row[0]);
            goto done;
        }
        ++drive->load_rows;
    }
    if (ferror(f)) {
        snprintf(err->text, sizeof err->text, "%s: read error", path);
        goto done;
    }
    if (drive->load_rows == 0) {
        snprintf(err->text, sizeof err->text, "%s:%d: no data rows (expected the header 'time,...' "
                 "and at least one row)", path, lineno);
        goto done;
    }
    status = 0;
done:
    (void)fclose(f);
    return status;
}

static int read_load(pf_doc_t *doc, yaml_node_t *node, const pf_plant_t *plant,
                     pf_drive_t *drive, pf_error_t *err)
{
    char file[256] = "";
    char interp[16] = "hold";
    int line = node_line(node);
    if (node->type == YAML_SCALAR_NODE) {
        snprintf(file, sizeof file, "%s", (const char *)node->data.scalar.value);
    } else {
        pf_field_t fields[] = {
            {"file", pf_string, file, sizeof file, 1, 0, 0},
            {"interpolation", pf_string, interp, sizeof interp, 0, 0, 0},
        };
        if (pf_map_read(doc, node, "load_profile", fields, 2, err) != 0) {
            return -1;
        }
        line = fields[0].line;
        if (strcmp(interp, "hold") != 0 && strcmp(interp, "linear") != 0) {
            fail_at(err, doc, fields[1].line, "load_profile", "interpolation",
                    "unknown '%s' (expected hold or linear)", interp);
            return -1;
        }
    }
    if (file[0] == '\0') {
        fail_at(err, doc, line, "load_profile", "file", "empty file name");
        return -1;
    }
    drive->load_interpolation = strcmp(interp, "linear") == 0 ? sp_load_linear : sp_load_hold;
    csv_path(doc, file, drive->load_path, sizeof drive->load_path);
    drive->has_load = 1;
    return read_csv(doc, line, plant, drive, err);
}

int pf_read_drive(pf_doc_t *doc, const pf_plant_t *plant, pf_drive_t *drive, pf_error_t *err)
{
    memset(drive, 0, sizeof *drive);
    sp_drive_config_default(&drive->cfg);
    yaml_node_t *act = pf_section(doc, "actuator");
    yaml_node_t *sens = pf_section(doc, "sensors");
    yaml_node_t *seed = pf_section(doc, "seed");
    yaml_node_t *load = pf_section(doc, "load_profile");
    drive->present = act != NULL || sens != NULL || seed != NULL || load != NULL;
    if (act != NULL && read_list(doc, act, "actuator", 1, plant, drive, err) != 0) {
        return -1;
    }
    if (sens != NULL && read_list(doc, sens, "sensors", 0, plant, drive, err) != 0) {
        return -1;
    }
    if (seed != NULL) {
        const char *s = seed->type == YAML_SCALAR_NODE ? (const char *)seed->data.scalar.value : "";
        char *end = NULL;
        errno = 0;
        const unsigned long long v = strtoull(s, &end, 0);
        if (seed->type != YAML_SCALAR_NODE || end == s || *end != '\0' || errno == ERANGE ||
            s[0] == '-' || seed->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
            seed->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE) {
            fail_at(err, doc, node_line(seed), "seed", "",
                    "expected a whole number 0..18446744073709551615, got '%s'", s);
            return -1;
        }
        drive->cfg.seed = (uint64_t)v;
        drive->has_seed = 1;
    }
    if (load != NULL && read_load(doc, load, plant, drive, err) != 0) {
        return -1;
    }
    /* The library's own check, on everything at once (the reader has said why already
     * for every value it knows to be wrong; this is the backstop). */
    sp_drive_diag_t diag;
    if (sp_drive_check(&drive->cfg, plant->n_masses, 1, &diag) != SP_OK) {
        const char *section = diag.section == sp_drive_section_sensor ? "sensors" : "actuator";
        const yaml_node_t *at = diag.section == sp_drive_section_sensor ? sens : act;
        fail_at(err, doc, node_line(at), section, "", "entry %d, mass %d: %s is invalid",
                diag.index + 1, diag.mass, sp_drive_param_name(diag.param));
        return -1;
    }
    return 0;
}

void pf_drive_free(pf_drive_t *drive)
{
    free(drive->load_table);
    drive->load_table = NULL;
    drive->load_rows = 0;
}
