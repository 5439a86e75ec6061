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

typedef struct {
    FILE *out;
    const sp_emu_config_t *can;
    /* Float signals, listed again in SIG_VALTYPE_ at the end. */
    struct {
        unsigned long id;
        char name[40];
    } floats[SP_MAX_MASSES + 2];
    int n_floats;
} writer_t;

static void message(writer_t *w, unsigned offset, const char *name, int len, const char *sender)
{
    fprintf(w->out, "\nBO_ %lu %s: %d %s\n", dbc_id(w->can, offset), name, len, sender);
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

static void signal_float(writer_t *w, unsigned offset, const char *name, double limit,
                         const char *unit)
{
    char lo[32], hi[32];
    number(lo, sizeof lo, -limit);
    number(hi, sizeof hi, limit);
    fprintf(w->out, " SG_ %s : 0|32@1- (1,0) [%s|%s] \"%s\" SIXPOLE_EMU\n", name, lo, hi, unit);
    w->floats[w->n_floats].id = dbc_id(w->can, offset);
    snprintf(w->floats[w->n_floats].name, sizeof w->floats[0].name, "%s", name);
    w->n_floats++;
}

static void output_pairs(writer_t *w, unsigned offset, const char *kind, const char *signal,
                         double factor, const char *unit, int n)
{
    const double range = (double)SP_CAN_RAW_MAX * factor;
    for (int i = 1; i <= n; i += 2) {
        char name[40];
        snprintf(name, sizeof name, "OUT_%s_%d", kind, i);
        message(w, offset + (unsigned)((i - 1) / 2), name, SP_EMU_FRAME_LEN, "SIXPOLE_EMU");
        for (int j = i; j <= i + 1 && j <= n; ++j) {
            snprintf(name, sizeof name, "%s_%d", signal, j);
            signal_int(w, name, 32 * (j - i), 32, 1, factor, -range, range, unit, "CONTROLLER");
        }
    }
}

int emu_dbc_write(FILE *out, const emu_config_t *cfg)
{
    const sp_emu_config_t *c = &cfg->can;
    const int n = cfg->plant_file.n_masses;
    writer_t w;
    char name[40];

    memset(&w, 0, sizeof w);
    w.out = out;
    w.can = c;

    fprintf(out,
            "VERSION \"sixpole-emu native profile\"\n\n"
            "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\tSIG_VALTYPE_\n\n"
            "BS_:\n\n"
            "BU_: CONTROLLER SIXPOLE_EMU\n");

    for (int i = 1; i <= n; ++i) {
        unsigned offset = SP_EMU_OFS_TORQUE + (unsigned)(i - 1);
        snprintf(name, sizeof name, "CMD_TORQUE_%d", i);
        message(&w, offset, name, SP_EMU_FRAME_LEN, "CONTROLLER");
        snprintf(name, sizeof name, "TORQUE_%d", i);
        signal_float(&w, offset, name, c->torque_limit_nm, "N m");
        snprintf(name, sizeof name, "TORQUE_%d_CNT", i);
        signal_int(&w, name, 32, 8, 0, 1.0, 0.0, 255.0, "", "SIXPOLE_EMU");
    }
    message(&w, SP_EMU_OFS_W0, "CMD_W0", SP_EMU_FRAME_LEN, "CONTROLLER");
    signal_float(&w, SP_EMU_OFS_W0, "W0", c->w0_limit_rad_s, "rad/s");
    signal_int(&w, "W0_CNT", 32, 8, 0, 1.0, 0.0, 255.0, "", "SIXPOLE_EMU");
    message(&w, SP_EMU_OFS_CONTROL, "CONTROL", SP_EMU_FRAME_LEN, "CONTROLLER");
    signal_int(&w, "CTRL_RESET", 0, 1, 0, 1.0, 0.0, 1.0, "", "SIXPOLE_EMU");
    signal_int(&w, "CTRL_OUTPUT", 1, 1, 0, 1.0, 0.0, 1.0, "", "SIXPOLE_EMU");

    if (c->fd) {
        const int values = sp_emu_all_values(c, n);
        if (values > 0) {
            int at = 0;
            message(&w, SP_EMU_OFS_ALL, "OUT_ALL", sp_can_fd_length((size_t)values * 4u),
                    "SIXPOLE_EMU");
            static const char *const kinds[3] = {"SPEED", "ELASTIC", "SHAFT"};
            const int selected[3] = {c->send_speed, c->send_elastic, c->send_shaft};
            for (int k = 0; k < 3; ++k) {
                if (!selected[k]) {
                    continue;
                }
                const double factor = k == 0 ? c->speed_factor : c->moment_factor;
                const double range = (double)SP_CAN_RAW_MAX * factor;
                for (int i = 1; i <= n; ++i) {
                    snprintf(name, sizeof name, "%s_%d", kinds[k], i);
                    signal_int(&w, name, 32 * at++, 32, 1, factor, -range, range,
                               k == 0 ? "rad/s" : "N m", "CONTROLLER");
                }
            }
        }
    } else {
        if (c->send_speed) {
            output_pairs(&w, SP_EMU_OFS_SPEED, "SPEED", "SPEED", c->speed_factor, "rad/s", n);
        }
        if (c->send_elastic) {
            output_pairs(&w, SP_EMU_OFS_ELASTIC, "ELASTIC", "ELASTIC", c->moment_factor, "N m",
                         n);
        }
        if (c->send_shaft) {
            output_pairs(&w, SP_EMU_OFS_SHAFT, "SHAFT", "SHAFT", c->moment_factor, "N m", n);
        }
    }

    static const char *const counts[8] = {
        "REJ_UNKNOWN_ID", "REJ_WRONG_LENGTH", "REJ_NOT_FINITE", "REJ_OUT_OF_RANGE",
        "REJ_COUNTER_REPEAT", "REJ_COUNTER_STALE", "TX_DROPPED", "SATURATIONS"};
    message(&w, SP_EMU_OFS_COUNTS, "STATUS_COUNTS", SP_EMU_FRAME_LEN, "SIXPOLE_EMU");
    for (int i = 0; i < 8; ++i) {
        signal_int(&w, counts[i], 8 * i, 8, 0, 1.0, 0.0, 255.0, "", "CONTROLLER");
    }
    static const char *const flags[7] = {"ST_WATCHDOG", "ST_OVERRUN", "ST_SATURATED",
                                         "ST_REJECTED", "ST_TX_DROPPED", "ST_OUTPUT",
                                         "ST_LOCKSTEP"};
    message(&w, SP_EMU_OFS_STATUS, "STATUS", SP_EMU_FRAME_LEN, "SIXPOLE_EMU");
    signal_int(&w, "STEP", 0, 32, 0, 1.0, 0.0, 4294967295.0, "", "CONTROLLER");
    for (int i = 0; i < 7; ++i) {
        signal_int(&w, flags[i], 32 + i, 1, 0, 1.0, 0.0, 1.0, "", "CONTROLLER");
    }
    signal_int(&w, "OVERRUNS", 40, 16, 0, 1.0, 0.0, 65535.0, "", "CONTROLLER");

    fprintf(out, "\n");
    fprintf(out, "CM_ \"sixpole-emu native profile for %s: %d masses, step %.17g s, base 0x%lX "
                 "(%s), %s, frames every %d steps. See lib/src/emu/PROTOCOL.md.\";\n",
            cfg->path, n, cfg->plant_file.step_s, (unsigned long)c->base_id,
            c->extended ? "29-bit" : "11-bit", c->fd ? "CAN FD" : "classic CAN", c->output_every);
    fprintf(out, "CM_ BO_ %lu \"Drive torque on mass 1 (motor); feeds the watchdog; a lockstep "
                 "step trigger.\";\n",
            dbc_id(c, SP_EMU_OFS_TORQUE));
    fprintf(out, "CM_ BO_ %lu \"Closes the frames of one step; STEP names it.\";\n",
            dbc_id(c, SP_EMU_OFS_STATUS));

    fprintf(out,
            "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\","
            "\"J1939PG\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
            "\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
            "\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
            "BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\n");
    if (c->fd || c->extended) {
        const int format = c->fd ? (c->extended ? 15 : 14) : 1;
        unsigned offsets[SP_MAX_MASSES + 3 * 32 + 8];
        int count = 0;
        for (int i = 0; i < n; ++i) {
            offsets[count++] = SP_EMU_OFS_TORQUE + (unsigned)i;
        }
        offsets[count++] = SP_EMU_OFS_W0;
        offsets[count++] = SP_EMU_OFS_CONTROL;
        if (c->fd) {
            if (sp_emu_all_values(c, n) > 0) {
                offsets[count++] = SP_EMU_OFS_ALL;
            }
        } else {
            const unsigned kinds[3] = {SP_EMU_OFS_SPEED, SP_EMU_OFS_ELASTIC, SP_EMU_OFS_SHAFT};
            const int selected[3] = {c->send_speed, c->send_elastic, c->send_shaft};
            for (int k = 0; k < 3; ++k) {
                for (int j = 0; selected[k] && j < (n + 1) / 2; ++j) {
                    offsets[count++] = kinds[k] + (unsigned)j;
                }
            }
        }
        offsets[count++] = SP_EMU_OFS_COUNTS;
        offsets[count++] = SP_EMU_OFS_STATUS;
        for (int i = 0; i < count; ++i) {
            fprintf(out, "BA_ \"VFrameFormat\" BO_ %lu %d;\n", dbc_id(c, offsets[i]), format);
        }
    }
    for (int i = 0; i < w.n_floats; ++i) {
        fprintf(out, "SIG_VALTYPE_ %lu %s : 1;\n", w.floats[i].id, w.floats[i].name);
    }
    return ferror(out) ? -1 : 0;
}
