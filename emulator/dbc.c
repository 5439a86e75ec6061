/* DBC writer. Message and signal names, positions, factors and ranges follow
 * lib/src/emu/PROTOCOL.md; tests/system/test_dbc_vectors.py decodes the shared test vectors
 * through this output, so a drift between it and the core shows up there. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dbc.h"

/* Shortest decimal text that reads back as the same double (DBC tools parse these with
 * strtod; 1e-4 should read 0.0001, not 0.00010000000000000000479). */
static void number(char *buf, size_t len, double v)
{
    const double a = fabs(v);
    const int plain = a >= 1e-4 && a < 1e15;
    for (int digits = 1; digits <= 17; ++digits) {
        snprintf(buf, len, "%.*g", digits, v);
        const double back = strtod(buf, NULL);
        /* In the everyday range an exponent ("2e+01") is only taken as a last resort. */
        if (!(back < v) && !(back > v) && (!plain || strchr(buf, 'e') == NULL || digits == 17)) {
            return;
        }
    }
}

/* The DBC frame identifier: bit 31 marks a 29-bit identifier. */
static unsigned long dbc_id(const sp_emu_config_t *c, unsigned offset)
{
    unsigned long id = (unsigned long)sp_emu_id(c, offset);
    return c->extended ? (id | 0x80000000ul) : id;
}

/* Messages written so far (for the VFrameFormat attributes) and float signals (listed
 * again in SIG_VALTYPE_ at the end). */
typedef struct {
    FILE *out;
    const sp_emu_config_t *can;
    int n;
    unsigned long ids[SP_MAX_MASSES + sp_emu_out_count * 32 + 8];
    int n_ids;
    struct {
        unsigned long id;
        char name[40];
    } floats[SP_MAX_MASSES + 2];
    int n_floats;
} writer_t;

static void message(writer_t *w, unsigned offset, const char *name, int len, const char *sender)
{
    const unsigned long id = dbc_id(w->can, offset);
    fprintf(w->out, "\nBO_ %lu %s: %d %s\n", id, name, len, sender);
    w->ids[w->n_ids++] = id;
}

static void signal_int(writer_t *w, const char *name, int start, int bits, int is_signed,
                       double factor, double min, double max, const char *unit,
                       const char *receiver)
{
    char f[32], lo[32], hi[32];
    number(f, sizeof f, factor);
    number(lo, sizeof lo, min);
    number(hi, sizeof hi, max);
    fprintf(w->out, " SG_ %s : %d|%d@1%c (%s,0) [%s|%s] \"%s\" %s\n", name, start, bits,
            is_signed ? '-' : '+', f, lo, hi, unit, receiver);
}

static void signal_float(writer_t *w, unsigned long id, const char *name, double limit,
                         const char *unit, const char *receiver)
{
    char lo[32], hi[32];
    number(lo, sizeof lo, -limit);
    number(hi, sizeof hi, limit);
    fprintf(w->out, " SG_ %s : 0|32@1- (1,0) [%s|%s] \"%s\" %s\n", name, lo, hi, unit,
            receiver);
    w->floats[w->n_floats].id = id;
    snprintf(w->floats[w->n_floats].name, sizeof w->floats[0].name, "%s", name);
    w->n_floats++;
}

static double float_limit(const sp_emu_config_t *c, sp_emu_key_t key)
{
    return key == sp_emu_key_w0_limit ? c->w0_limit_rad_s : c->torque_limit_nm;
}

/* One command or status message of the table; mass is 0 unless it is one per mass. */
static void table_message(writer_t *w, const sp_emu_message_t *m, int mass)
{
    const char *sender = m->to_emulator ? "CONTROLLER" : "SIXPOLE_EMU";
    const char *receiver = m->to_emulator ? "SIXPOLE_EMU" : "CONTROLLER";
    const unsigned offset = m->offset + (unsigned)(mass > 0 ? mass - 1 : 0);
    char name[40];

    if (mass > 0) {
        snprintf(name, sizeof name, "%s%d", m->name, mass);
    } else {
        snprintf(name, sizeof name, "%s", m->name);
    }
    message(w, offset, name, SP_EMU_FRAME_LEN, sender);
    for (int s = 0; s < m->n_signals; ++s) {
        const sp_emu_signal_t *g = &m->signals[s];
        if (mass > 0) {
            snprintf(name, sizeof name, "%s%d%s", g->name, mass, g->suffix);
        } else {
            snprintf(name, sizeof name, "%s%s", g->name, g->suffix);
        }
        if (g->type == sp_emu_sig_float32) {
            signal_float(w, dbc_id(w->can, offset), name, float_limit(w->can, g->limit_key),
                         g->unit, receiver);
        } else {
            signal_int(w, name, g->start_bit, g->bits, 0, 1.0, g->min, g->max, g->unit,
                       receiver);
        }
    }
}

static void table_messages(writer_t *w, int to_emulator)
{
    const sp_emu_message_t *m;
    for (int i = 0; (m = sp_emu_message(i)) != NULL; ++i) {
        if (m->to_emulator != to_emulator) {
            continue;
        }
        if (!m->per_mass) {
            table_message(w, m, 0);
        }
        for (int mass = 1; m->per_mass && mass <= w->n; ++mass) {
            table_message(w, m, mass);
        }
    }
}

static void output_pairs(writer_t *w, const sp_emu_out_kind_t *k, double factor)
{
    const double range = (double)SP_CAN_RAW_MAX * factor;
    for (int i = 1; i <= w->n; i += 2) {
        char name[40];
        snprintf(name, sizeof name, "OUT_%s_%d", k->kind, i);
        message(w, k->offset + (unsigned)((i - 1) / 2), name, SP_EMU_FRAME_LEN, "SIXPOLE_EMU");
        for (int j = i; j <= i + 1 && j <= w->n; ++j) {
            snprintf(name, sizeof name, "%s_%d", k->signal, j);
            signal_int(w, name, 32 * (j - i), 32, 1, factor, -range, range, k->unit,
                       "CONTROLLER");
        }
    }
}

static void output_all(writer_t *w)
{
    const int values = sp_emu_all_values(w->can, w->n);
    int at = 0;
    if (values == 0) {
        return;
    }
    message(w, SP_EMU_OFS_ALL, "OUT_ALL", sp_can_fd_length((size_t)values * 4u), "SIXPOLE_EMU");
    for (int k = 0; k < (int)sp_emu_out_count; ++k) {
        const sp_emu_out_kind_t *row = sp_emu_out_kind((sp_emu_out_t)k);
        const double factor = sp_emu_out_factor(w->can, (sp_emu_out_t)k);
        const double range = (double)SP_CAN_RAW_MAX * factor;
        if (!sp_emu_out_selected(w->can, (sp_emu_out_t)k)) {
            continue;
        }
        for (int i = 1; i <= w->n; ++i) {
            char name[40];
            snprintf(name, sizeof name, "%s_%d", row->signal, i);
            signal_int(w, name, 32 * at++, 32, 1, factor, -range, range, row->unit,
                       "CONTROLLER");
        }
    }
}

static void outputs(writer_t *w)
{
    if (w->can->fd) {
        output_all(w);
        return;
    }
    for (int k = 0; k < (int)sp_emu_out_count; ++k) {
        if (sp_emu_out_selected(w->can, (sp_emu_out_t)k)) {
            output_pairs(w, sp_emu_out_kind((sp_emu_out_t)k),
                         sp_emu_out_factor(w->can, (sp_emu_out_t)k));
        }
    }
}

static void comments(writer_t *w, const emu_config_t *cfg)
{
    const sp_emu_config_t *c = w->can;
    const sp_emu_message_t *m;
    fprintf(w->out, "CM_ \"sixpole-emu native profile for %s: %d masses, step %.17g s, base "
                    "0x%lX (%s), %s, frames every %d steps. See lib/src/emu/PROTOCOL.md.\";\n",
            cfg->path, w->n, cfg->plant_file.step_s, (unsigned long)c->base_id,
            c->extended ? "29-bit" : "11-bit", c->fd ? "CAN FD" : "classic CAN",
            c->output_every);
    for (int i = 0; (m = sp_emu_message(i)) != NULL; ++i) {
        if (m->comment != NULL) {
            fprintf(w->out, "CM_ BO_ %lu \"%s\";\n", dbc_id(c, m->offset), m->comment);
        }
    }
}

/* The frame format of every message, when it is not the default classic 11-bit. */
static void frame_formats(writer_t *w)
{
    const sp_emu_config_t *c = w->can;
    fprintf(w->out,
            "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\","
            "\"J1939PG\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
            "\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
            "\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
            "BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\n");
    if (!c->fd && !c->extended) {
        return;
    }
    const int format = c->fd ? (c->extended ? 15 : 14) : 1;
    for (int i = 0; i < w->n_ids; ++i) {
        fprintf(w->out, "BA_ \"VFrameFormat\" BO_ %lu %d;\n", w->ids[i], format);
    }
}

int emu_dbc_write(FILE *out, const emu_config_t *cfg)
{
    writer_t *w = calloc(1, sizeof *w);
    if (w == NULL) {
        return -1;
    }
    w->out = out;
    w->can = &cfg->can;
    w->n = cfg->plant_file.n_masses;

    fprintf(out,
            "VERSION \"sixpole-emu native profile\"\n\n"
            "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\tSIG_VALTYPE_\n\n"
            "BS_:\n\n"
            "BU_: CONTROLLER SIXPOLE_EMU\n");
    table_messages(w, 1);
    outputs(w);
    table_messages(w, 0);
    fprintf(out, "\n");
    comments(w, cfg);
    frame_formats(w);
    for (int i = 0; i < w->n_floats; ++i) {
        fprintf(out, "SIG_VALTYPE_ %lu %s : 1;\n", w->floats[i].id, w->floats[i].name);
    }
    free(w);
    return ferror(out) ? -1 : 0;
}
