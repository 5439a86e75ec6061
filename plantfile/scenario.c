/* The `scenario:` section and the top-level `seed:` (scenario_file.h). */
#include "scenario_file.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* How far from a whole number of steps a time in seconds may be (rounding of the decimal
 * text), relative to the number of steps. */
#define WHOLE_STEP_TOLERANCE 1e-9

enum {
    f_fault = 0,
    f_at,
    f_at_step,
    f_duration,
    f_duration_steps,
    f_mass,
    f_signal,
    f_value,
    f_torque,
    f_fraction,
    f_steps,
    f_message,
    f_id,
    f_extended,
    f_count
};

typedef struct {
    char fault[16];
    double at;
    long at_step;
    double duration;
    long duration_steps;
    long mass;
    char signal[16];
    double value;
    double torque;
    double fraction;
    long steps;
    char message[16];
    long id;
    int extended;
} entry_text_t;

/* Which keys each kind takes beyond fault, at/at_step and duration/duration_steps. */
static int kind_takes(sp_fault_kind_t kind, int field)
{
    switch (kind) {
    case sp_fault_drop:
        return field == f_fraction || field == f_message || field == f_id || field == f_extended;
    case sp_fault_delay:
        return field == f_steps || field == f_message || field == f_id || field == f_extended;
    case sp_fault_silence: return 0;
    case sp_fault_freeze: return field == f_mass || field == f_signal;
    case sp_fault_offset: return field == f_mass || field == f_signal || field == f_value;
    case sp_fault_cut: return field == f_mass;
    case sp_fault_load_step: return field == f_mass || field == f_torque;
    case sp_fault_count: break;
    }
    return 0;
}

static int kind_requires(sp_fault_kind_t kind, int field)
{
    switch (kind) {
    case sp_fault_delay: return field == f_steps;
    case sp_fault_freeze:
    case sp_fault_cut: return field == f_mass;
    case sp_fault_offset: return field == f_mass || field == f_value;
    case sp_fault_load_step: return field == f_mass || field == f_torque;
    case sp_fault_drop:
    case sp_fault_silence:
    case sp_fault_count: break;
    }
    return 0;
}

static void note(pf_scenario_t *sc, size_t i, pf_scenario_key_t k, const pf_field_t *f)
{
    sc->line[i][k] = f->line;
    snprintf(sc->key[i][k], sizeof sc->key[i][k], "%s", f->key);
}

/* Seconds (or whole steps) to a step count: exact multiples of the step only. */
static int to_steps(pf_doc_t *doc, yaml_node_t *node, const char *name, double seconds,
                    double step_s, uint32_t *steps, pf_error_t *err)
{
    double n = seconds / step_s;
    double whole = floor(n + 0.5);
    if (fabs(n - whole) > WHOLE_STEP_TOLERANCE * (whole > 1.0 ? whole : 1.0)) {
        pf_error_at(err, doc, node, name,
                    "%g s is not a whole number of steps of %g s (%.6g steps)", seconds, step_s,
                    n);
        return -1;
    }
    if (!(whole <= (double)UINT32_MAX)) {
        pf_error_at(err, doc, node, name, "%g s is beyond 2^32 steps of %g s", seconds, step_s);
        return -1;
    }
    *steps = (uint32_t)whole;
    return 0;
}

/* An error at a line (the value of a key) rather than at a node. */
static void error_line(pf_error_t *err, const pf_doc_t *doc, int line, const char *name,
                       const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;
static void error_line(pf_error_t *err, const pf_doc_t *doc, int line, const char *name,
                       const char *fmt, ...)
{
    int used = snprintf(err->text, sizeof err->text, "%s:%d: %s: ", doc->path, line, name);
    if (used < 0 || (size_t)used >= sizeof err->text) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->text + used, sizeof err->text - (size_t)used, fmt, ap);
    va_end(ap);
}

static int choose(const char *text, const char *const *words, int n)
{
    for (int i = 0; i < n; ++i) {
        if (strcmp(text, words[i]) == 0) {
            return i;
        }
    }
    return -1;
}

static int read_entry(pf_doc_t *doc, yaml_node_t *node, size_t i, double step_s,
                      pf_scenario_t *sc, pf_error_t *err)
{
    static const char *const kinds[] = {"drop", "delay", "silence", "freeze",
                                        "offset", "cut", "load_step"};
    static const char *const messages[] = {"all", "feedback", "status", "speed",
                                           "elastic", "shaft", "angle"};
    entry_text_t t;
    char ctx[32];
    char name[64];
    memset(&t, 0, sizeof t);
    t.fraction = 1.0;
    pf_field_t fields[f_count] = {
        [f_fault] = {"fault", pf_string, t.fault, sizeof t.fault, 1, 0, 0},
        [f_at] = {"at", pf_double, &t.at, 0, 0, 0, 0},
        [f_at_step] = {"at_step", pf_int, &t.at_step, 0, 0, 0, 0},
        [f_duration] = {"duration", pf_double, &t.duration, 0, 0, 0, 0},
        [f_duration_steps] = {"duration_steps", pf_int, &t.duration_steps, 0, 0, 0, 0},
        [f_mass] = {"mass", pf_int, &t.mass, 0, 0, 0, 0},
        [f_signal] = {"signal", pf_string, t.signal, sizeof t.signal, 0, 0, 0},
        [f_value] = {"value", pf_double, &t.value, 0, 0, 0, 0},
        [f_torque] = {"torque", pf_double, &t.torque, 0, 0, 0, 0},
        [f_fraction] = {"fraction", pf_double, &t.fraction, 0, 0, 0, 0},
        [f_steps] = {"steps", pf_int, &t.steps, 0, 0, 0, 0},
        [f_message] = {"message", pf_string, t.message, sizeof t.message, 0, 0, 0},
        [f_id] = {"id", pf_int, &t.id, 0, 0, 0, 0},
        [f_extended] = {"extended", pf_bool, &t.extended, 0, 0, 0, 0},
    };
    sp_fault_t *f = &sc->faults[i];

    snprintf(ctx, sizeof ctx, "scenario[%zu]", i);
    if (pf_map_read(doc, node, ctx, fields, f_count, err) != 0) {
        return -1;
    }
    sc->line[i][pf_sk_entry] = (int)node->start_mark.line + 1;
    note(sc, i, pf_sk_fault, &fields[f_fault]);
    int kind = choose(t.fault, kinds, (int)(sizeof kinds / sizeof kinds[0]));
    if (kind < 0) {
        snprintf(name, sizeof name, "%s.fault", ctx);
        pf_error_at(err, doc, node, name,
                    "unknown fault '%s' (expected one of: drop, delay, silence, freeze, "
                    "offset, cut, load_step)",
                    t.fault);
        return -1;
    }
    f->kind = (sp_fault_kind_t)kind;
    for (int k = f_mass; k < f_count; ++k) {
        snprintf(name, sizeof name, "%s.%s", ctx, fields[k].key);
        if (fields[k].seen && !kind_takes(f->kind, k)) {
            error_line(err, doc, fields[k].line, name, "not a key of fault %s", t.fault);
            return -1;
        }
        if (!fields[k].seen && kind_requires(f->kind, k)) {
            pf_error_at(err, doc, node, name, "missing (fault %s needs it)", t.fault);
            return -1;
        }
    }

    /* When and for how long: exactly one key of each pair. */
    if (fields[f_at].seen == fields[f_at_step].seen) {
        snprintf(name, sizeof name, "%s.at", ctx);
        pf_error_at(err, doc, node, name,
                    fields[f_at].seen ? "give at (s) or at_step, not both"
                                      : "missing: give at (s) or at_step");
        return -1;
    }
    if (fields[f_duration].seen == fields[f_duration_steps].seen) {
        snprintf(name, sizeof name, "%s.duration", ctx);
        pf_error_at(err, doc, node, name,
                    fields[f_duration].seen ? "give duration (s) or duration_steps, not both"
                                            : "missing: give duration (s) or duration_steps");
        return -1;
    }
    const int at_key = fields[f_at].seen ? f_at : f_at_step;
    const int dur_key = fields[f_duration].seen ? f_duration : f_duration_steps;
    note(sc, i, pf_sk_start, &fields[at_key]);
    note(sc, i, pf_sk_duration, &fields[dur_key]);
    snprintf(name, sizeof name, "%s.%s", ctx, fields[at_key].key);
    if (fields[f_at].seen) {
        if (t.at < 0.0) {
            pf_error_at(err, doc, node, name, "must be 0 or later (got %g s)", t.at);
            return -1;
        }
        if (to_steps(doc, node, name, t.at, step_s, &f->start_step, err) != 0) {
            return -1;
        }
    } else {
        if (t.at_step < 0 || (unsigned long)t.at_step > UINT32_MAX) {
            pf_error_at(err, doc, node, name, "must be a step from 0 to 4294967295 (got %ld)",
                        t.at_step);
            return -1;
        }
        f->start_step = (uint32_t)t.at_step;
    }
    snprintf(name, sizeof name, "%s.%s", ctx, fields[dur_key].key);
    if (fields[f_duration].seen) {
        if (!(t.duration > 0.0)) {
            pf_error_at(err, doc, node, name,
                        "must be positive: the fault would end before it starts (got %g s)",
                        t.duration);
            return -1;
        }
        if (to_steps(doc, node, name, t.duration, step_s, &f->steps, err) != 0) {
            return -1;
        }
    } else {
        if (t.duration_steps < 1 || (unsigned long)t.duration_steps > UINT32_MAX) {
            pf_error_at(err, doc, node, name,
                        "must be at least 1 step: the fault would end before it starts "
                        "(got %ld)",
                        t.duration_steps);
            return -1;
        }
        f->steps = (uint32_t)t.duration_steps;
    }

    note(sc, i, pf_sk_mass, &fields[f_mass]);
    note(sc, i, pf_sk_signal, &fields[f_signal]);
    note(sc, i, pf_sk_fraction, &fields[f_fraction]);
    note(sc, i, pf_sk_steps, &fields[f_steps]);
    note(sc, i, pf_sk_value, &fields[f->kind == sp_fault_load_step ? f_torque : f_value]);
    note(sc, i, pf_sk_message, &fields[fields[f_id].seen ? f_id : f_message]);
    if (fields[f_fraction].seen && !(t.fraction >= 0.0 && t.fraction <= 1.0)) {
        snprintf(name, sizeof name, "%s.fraction", ctx);
        error_line(err, doc, fields[f_fraction].line, name, "must be within [0, 1] (got %g)",
                   t.fraction);
        return -1;
    }
    f->mass = t.mass < 0 || t.mass > SP_MAX_MASSES ? -1 : (int)t.mass;
    f->value = f->kind == sp_fault_load_step ? t.torque : t.value;
    f->fraction = t.fraction;
    f->delay_steps = t.steps < 0 || t.steps > SP_SCENARIO_MAX_DELAY ? 0u : (uint32_t)t.steps;
    if (fields[f_steps].seen && f->delay_steps == 0u) {
        snprintf(name, sizeof name, "%s.steps", ctx);
        error_line(err, doc, fields[f_steps].line, name,
                   "must be a delay of 1 to %d steps (got %ld)", SP_SCENARIO_MAX_DELAY, t.steps);
        return -1;
    }
    if (fields[f_signal].seen) {
        if (strcmp(t.signal, "speed") == 0) {
            f->signal = sp_fault_speed;
        } else if (strcmp(t.signal, "angle") == 0) {
            f->signal = sp_fault_angle;
        } else {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: %s.signal: unknown signal '%s' (expected speed or angle)",
                     doc->path, fields[f_signal].line, ctx, t.signal);
            return -1;
        }
    }
    if (fields[f_id].seen && fields[f_message].seen) {
        snprintf(err->text, sizeof err->text,
                 "%s:%d: %s.id: give message or id, not both", doc->path, fields[f_id].line,
                 ctx);
        return -1;
    }
    if (fields[f_extended].seen && !fields[f_id].seen) {
        snprintf(err->text, sizeof err->text,
                 "%s:%d: %s.extended: only with id", doc->path, fields[f_extended].line, ctx);
        return -1;
    }
    if (fields[f_id].seen) {
        const long top = t.extended ? 0x1FFFFFFFL : 0x7FFL;
        if (t.id < 0 || t.id > top) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: %s.id: 0x%lX is not a %s identifier (0 to 0x%lX)", doc->path,
                     fields[f_id].line, ctx, (unsigned long)t.id,
                     t.extended ? "29-bit" : "11-bit", (unsigned long)top);
            return -1;
        }
        f->message = sp_fault_msg_id;
        f->can_id = (uint32_t)t.id;
        f->can_extended = t.extended;
    } else if (fields[f_message].seen) {
        int m = choose(t.message, messages, (int)(sizeof messages / sizeof messages[0]));
        if (m < 0) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: %s.message: unknown message '%s' (expected all, feedback, status, "
                     "speed, elastic, shaft or angle, or give id)",
                     doc->path, fields[f_message].line, ctx, t.message);
            return -1;
        }
        static const sp_emu_out_t kinds_of[] = {sp_emu_out_speed, sp_emu_out_elastic,
                                                sp_emu_out_shaft, sp_emu_out_angle};
        if (m == 0) {
            f->message = sp_fault_msg_all;
        } else if (m == 1) {
            f->message = sp_fault_msg_feedback;
        } else if (m == 2) {
            f->message = sp_fault_msg_status;
        } else {
            f->message = sp_fault_msg_output;
            f->out_kind = kinds_of[m - 3];
        }
    }
    if (f->kind == sp_fault_delay && f->delay_steps > sc->longest_delay) {
        sc->longest_delay = f->delay_steps;
    }
    return 0;
}

int pf_read_scenario(pf_doc_t *doc, double step_s, pf_scenario_t *sc, pf_error_t *err)
{
    memset(sc, 0, sizeof *sc);
    snprintf(sc->path, sizeof sc->path, "%s", doc->path);
    yaml_node_t *seed = pf_section(doc, "seed");
    if (seed != NULL) {
        /* The full 64 bits, which pf_int's long does not hold. */
        if (seed->type != YAML_SCALAR_NODE) {
            pf_error_at(err, doc, seed, "seed", "expected an integer, got a collection");
            return -1;
        }
        char *end = NULL;
        const char *text = (const char *)seed->data.scalar.value;
        unsigned long long s = strtoull(text, &end, 0);
        if (end == text || *end != '\0' || text[0] == '-' ||
            seed->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
            seed->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE) {
            pf_error_at(err, doc, seed, "seed",
                        "expected a whole number from 0 to 2^64 - 1, got '%s'", text);
            return -1;
        }
        sc->seed = (uint64_t)s;
        sc->seed_line = (int)seed->start_mark.line + 1;
    }
    yaml_node_t *list = pf_section(doc, "scenario");
    if (list == NULL) {
        return 0;
    }
    sc->section_line = (int)list->start_mark.line + 1;
    if (list->type != YAML_SEQUENCE_NODE) {
        pf_error_at(err, doc, list, "scenario",
                    "expected a list of faults ({at: 0.5, duration: 0.2, fault: drop, ...})");
        return -1;
    }
    const long count = list->data.sequence.items.top - list->data.sequence.items.start;
    if (count > SP_SCENARIO_MAX_FAULTS) {
        pf_error_at(err, doc, list, "scenario", "%ld faults given, at most %d are supported",
                    count, SP_SCENARIO_MAX_FAULTS);
        return -1;
    }
    for (long i = 0; i < count; ++i) {
        yaml_node_t *e = yaml_document_get_node(&doc->doc, list->data.sequence.items.start[i]);
        if (read_entry(doc, e, (size_t)i, step_s, sc, err) != 0) {
            return -1;
        }
    }
    sc->n_faults = (size_t)count;
    return 0;
}

static const char *signal_name(sp_fault_signal_t s)
{
    return s == sp_fault_angle ? "angle" : "speed";
}

void pf_scenario_error(const pf_scenario_t *sc, const sp_scenario_diag_t *diag, int n_masses,
                       pf_error_t *err)
{
    if (diag->entry < 0 || (size_t)diag->entry >= sc->n_faults) {
        snprintf(err->text, sizeof err->text, "%s:%d: scenario: refused", sc->path,
                 sc->section_line > 0 ? sc->section_line : 1);
        return;
    }
    const size_t i = (size_t)diag->entry;
    const sp_fault_t *f = &sc->faults[i];
    pf_scenario_key_t k = pf_sk_entry;
    char why[200] = "invalid";
    switch (diag->field) {
    case sp_fault_field_start:
        k = pf_sk_start;
        snprintf(why, sizeof why,
                 "step %lu is before the start of scenario[%d] (step %lu): list the faults "
                 "in time order",
                 (unsigned long)f->start_step, diag->other,
                 (unsigned long)sc->faults[diag->other].start_step);
        break;
    case sp_fault_field_steps:
        k = pf_sk_duration;
        snprintf(why, sizeof why, "ends beyond step 2^32 - 1");
        break;
    case sp_fault_field_mass:
        k = pf_sk_mass;
        snprintf(why, sizeof why, "no mass %d: the plant has masses 1 to %d", f->mass,
                 n_masses);
        break;
    case sp_fault_field_signal:
        k = pf_sk_signal;
        snprintf(why, sizeof why,
                 "the plant does not integrate the angles (send_angle or a profile with "
                 "positions turns them on)");
        break;
    case sp_fault_field_value:
        k = pf_sk_value;
        snprintf(why, sizeof why, "must be a finite number");
        break;
    case sp_fault_field_fraction:
        k = pf_sk_fraction;
        snprintf(why, sizeof why, "must be within [0, 1] (got %g)", f->fraction);
        break;
    case sp_fault_field_delay:
        k = pf_sk_steps;
        snprintf(why, sizeof why, "must be a delay of 1 to %d steps", SP_SCENARIO_MAX_DELAY);
        break;
    case sp_fault_field_message:
        k = pf_sk_message;
        if (f->message == sp_fault_msg_id) {
            snprintf(why, sizeof why, "0x%lX is not an identifier this emulator uses",
                     (unsigned long)f->can_id);
        } else if (f->message == sp_fault_msg_output) {
            snprintf(why, sizeof why,
                     "the emulator does not send OUT_%s frames (can.%s is off; CAN FD "
                     "packs them into OUT_ALL: use feedback; or the profile is not native: "
                     "give id)",
                     sp_emu_out_kind(f->out_kind)->kind, sp_emu_out_kind(f->out_kind)->send_key);
        } else {
            snprintf(why, sizeof why,
                     "names the native profile's %s frames; with another profile give id",
                     sp_fault_message_name(f->message));
        }
        break;
    case sp_fault_field_overlap: {
        const sp_fault_t *g = &sc->faults[diag->other];
        char what[64];
        k = pf_sk_start;
        switch (f->kind) {
        case sp_fault_freeze:
        case sp_fault_offset:
            snprintf(what, sizeof what, "%ss the %s of mass %d", sp_fault_kind_name(f->kind),
                     signal_name(f->signal), f->mass);
            break;
        case sp_fault_cut:
            snprintf(what, sizeof what, "cuts mass %d", f->mass);
            break;
        case sp_fault_drop:
        case sp_fault_delay:
        case sp_fault_silence:
        case sp_fault_load_step:
        case sp_fault_count:
            snprintf(what, sizeof what, "is a %s of the same frames", sp_fault_kind_name(f->kind));
            break;
        }
        snprintf(why, sizeof why,
                 "overlaps scenario[%d] (line %d, steps %lu to %lu), which also %s: the two "
                 "contradict each other",
                 diag->other, sc->line[diag->other][pf_sk_entry], (unsigned long)g->start_step,
                 (unsigned long)g->start_step + (unsigned long)(g->steps - 1u), what);
        break;
    }
    case sp_fault_field_kind:
    case sp_fault_field_none:
    case sp_fault_field_count:
        k = pf_sk_fault;
        break;
    }
    int line = sc->line[i][k] > 0 ? sc->line[i][k] : sc->line[i][pf_sk_entry];
    const char *key = sc->key[i][k][0] != '\0' ? sc->key[i][k] : sp_fault_field_name(diag->field);
    snprintf(err->text, sizeof err->text, "%s:%d: scenario[%zu].%s: %s", sc->path, line, i, key,
             why);
}

int pf_check_scenario(const pf_scenario_t *sc, int n_masses, int angles, sp_scenario_t *sc_out,
                      sp_can_frame_t *queue, size_t queue_len, pf_error_t *err)
{
    sp_scenario_diag_t diag;
    sp_status_t s = sp_scenario_init(sc_out, sc->faults, sc->n_faults, n_masses, angles, sc->seed,
                                     queue, queue_len, &diag);
    if (s != SP_OK) {
        pf_scenario_error(sc, &diag, n_masses, err);
        return -1;
    }
    return 0;
}
