/* Reading the `can:` section and turning the core's verdict on it into messages that
 * name the file, the line and the key. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

/* Longest chain given the dense kernel's storage (emu_config_setup). */
#define EMU_DENSE_MAX 128

/* Where a key's value goes once read and checked. */
typedef enum {
    to_int = 0,      /* int member, range min..max */
    to_unsigned,     /* unsigned member, range min..max */
    to_uint32,       /* uint32_t member, range min..max */
    to_uint16,       /* uint16_t member, range min..max */
    to_double,       /* double member (sp_emu_init checks the value) */
    to_bool,         /* int member, 0 or 1 */
    to_interface,    /* the interface name */
    to_tx_full,      /* drop | retry */
    to_profile,      /* native | odrive | cia402 */
    to_odrive_version, /* "0.5" | "0.6" */
    to_udbc_text,    /* a dbc profile key with a text value, read by udbc.c */
    to_udbc_node     /* a dbc profile key with a mapping, read by udbc.c */
} target_t;

/* Any profile may carry the key. */
#define ANY_PROFILE (-1)

/* One key of the `can:` section: its name, how it is read and where it goes (an offset
 * into emu_config_t), the range the target type holds, the sp_emu_init key it reports as
 * (so its line is known) and the profile it belongs to. The output kinds' send_* and
 * factor keys are not here: they come from the protocol table (sp_emu_out_kind). */
typedef struct {
    const char *name;
    target_t target;
    size_t offset;
    long min;
    long max;
    sp_emu_key_t key;
    int profile;
} key_row_t;

#define CAN(member) offsetof(emu_config_t, can.member)

static const key_row_t key_table[] = {
    {"profile", to_profile, CAN(profile), 0, 0, sp_emu_key_profile, ANY_PROFILE},
    {"node_id", to_unsigned, CAN(node_id), 0, 127, sp_emu_key_node_id, ANY_PROFILE},
    {"interface", to_interface, offsetof(emu_config_t, interface), 0, 0, sp_emu_key_none,
     ANY_PROFILE},
    {"output_every", to_int, CAN(output_every), 1, 1000000, sp_emu_key_output_every,
     ANY_PROFILE},
    {"tx_full", to_tx_full, offsetof(emu_config_t, tx_full), 0, 0, sp_emu_key_none,
     ANY_PROFILE},
    {"base_id", to_uint32, CAN(base_id), 0, 0x1FFFFFFFL, sp_emu_key_base_id, ANY_PROFILE},
    {"extended", to_bool, CAN(extended), 0, 1, sp_emu_key_none, ANY_PROFILE},
    {"fd", to_bool, CAN(fd), 0, 1, sp_emu_key_outputs, ANY_PROFILE},
    {"torque_limit", to_double, CAN(torque_limit_nm), 0, 0, sp_emu_key_torque_limit,
     ANY_PROFILE},
    {"w0_limit", to_double, CAN(w0_limit_rad_s), 0, 0, sp_emu_key_w0_limit, ANY_PROFILE},
    {"watchdog_timeout", to_double, CAN(watchdog_timeout_s), 0, 0,
     sp_emu_key_watchdog_timeout, ANY_PROFILE},
    {"watchdog_torque", to_double, CAN(watchdog_torque_nm), 0, 0, sp_emu_key_watchdog_torque,
     ANY_PROFILE},
    {"overspeed_limit", to_double, CAN(overspeed_limit_rad_s), 0, 0,
     sp_emu_key_overspeed_limit, sp_profile_native},
    /* ODrive CANSimple (odrive.h); keep this block contiguous. */
    {"odrive_version", to_odrive_version, CAN(odrive.version), 0, 0,
     sp_emu_key_odrive_version, sp_profile_odrive},
    {"load_node_id", to_int, CAN(odrive.load_node_id), -1, 0x3E, sp_emu_key_load_node_id,
     sp_profile_odrive},
    {"load_mass", to_int, CAN(odrive.load_mass), 0, SP_MAX_MASSES, sp_emu_key_load_mass,
     sp_profile_odrive},
    {"heartbeat_period", to_double, CAN(odrive.heartbeat_period_s), 0, 0,
     sp_emu_key_heartbeat_period, sp_profile_odrive},
    {"encoder_period", to_double, CAN(odrive.encoder_period_s), 0, 0,
     sp_emu_key_encoder_period, sp_profile_odrive},
    {"control_mode", to_unsigned, CAN(odrive.control_mode), 1, 3, sp_emu_key_control_mode,
     sp_profile_odrive},
    {"input_mode", to_unsigned, CAN(odrive.input_mode), 0, 1, sp_emu_key_input_mode,
     sp_profile_odrive},
    {"pos_gain", to_double, CAN(odrive.pos_gain), 0, 0, sp_emu_key_pos_gain,
     sp_profile_odrive},
    {"vel_gain", to_double, CAN(odrive.vel_gain), 0, 0, sp_emu_key_vel_gain,
     sp_profile_odrive},
    {"vel_integrator_gain", to_double, CAN(odrive.vel_integrator_gain), 0, 0,
     sp_emu_key_vel_integrator_gain, sp_profile_odrive},
    {"vel_integrator_limit", to_double, CAN(odrive.vel_integrator_limit), 0, 0,
     sp_emu_key_vel_integrator_limit, sp_profile_odrive},
    {"vel_limit", to_double, CAN(odrive.vel_limit), 0, 0, sp_emu_key_vel_limit,
     sp_profile_odrive},
    {"vel_limit_tolerance", to_double, CAN(odrive.vel_limit_tolerance), 0, 0,
     sp_emu_key_vel_limit_tolerance, sp_profile_odrive},
    {"enable_vel_limit", to_bool, CAN(odrive.enable_vel_limit), 0, 1, sp_emu_key_none,
     sp_profile_odrive},
    {"enable_torque_mode_vel_limit", to_bool, CAN(odrive.enable_torque_mode_vel_limit), 0, 1,
     sp_emu_key_none, sp_profile_odrive},
    {"enable_overspeed_error", to_bool, CAN(odrive.enable_overspeed_error), 0, 1,
     sp_emu_key_none, sp_profile_odrive},
    {"current_lim", to_double, CAN(odrive.current_lim), 0, 0, sp_emu_key_current_lim,
     sp_profile_odrive},
    {"torque_constant", to_double, CAN(odrive.torque_constant), 0, 0,
     sp_emu_key_torque_constant, sp_profile_odrive},
    {"torque_lim", to_double, CAN(odrive.torque_lim), 0, 0, sp_emu_key_torque_lim,
     sp_profile_odrive},
    {"bus_voltage", to_double, CAN(odrive.bus_voltage), 0, 0, sp_emu_key_bus_voltage,
     sp_profile_odrive},
    {"encoder_cpr", to_double, CAN(odrive.encoder_cpr), 0, 0, sp_emu_key_encoder_cpr,
     sp_profile_odrive},
    {"rated_torque", to_double, CAN(cia402.rated_torque_nm), 0, 0, sp_emu_key_rated_torque,
     sp_profile_cia402},
    {"increments_per_rev", to_uint32, CAN(cia402.increments_per_rev), 1, 0x7FFFFFFFL,
     sp_emu_key_increments_per_rev, sp_profile_cia402},
    {"heartbeat_ms", to_uint16, CAN(cia402.heartbeat_ms), 0, 65535L, sp_emu_key_none,
     sp_profile_cia402},
    /* The user's DBC (udbc.h); the values are resolved against the DBC by udbc.c. */
    {"dbc", to_udbc_text, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"trigger", to_udbc_text, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"inputs", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"outputs", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"counters", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"checksums", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"periods", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
    {"expect", to_udbc_node, 0, 0, 0, sp_emu_key_none, sp_profile_udbc},
};

/* What an integer key's range means, where "min to max" alone would not say it. */
static const struct {
    const char *name;
    const char *what;
} range_words[] = {
    {"load_node_id", "a node id 0 to 62, or -1 for none"},
    {"load_mass", "a mass number (0: the last mass)"},
    {"control_mode", "1 (torque), 2 (velocity) or 3 (position)"},
    {"input_mode", "0 (inactive) or 1 (passthrough)"},
};

static const char *range_what(const char *name)
{
    for (size_t i = 0; i < sizeof range_words / sizeof range_words[0]; ++i) {
        if (strcmp(range_words[i].name, name) == 0) {
            return range_words[i].what;
        }
    }
    return NULL;
}

#define N_TABLE_KEYS (sizeof key_table / sizeof key_table[0])
/* The table's keys, then each output kind's send_* key, then each distinct factor key. */
#define MAX_KEYS (N_TABLE_KEYS + 2 * sp_emu_out_count)

/* The value of one key as pf_map_read leaves it. */
typedef struct {
    long i;
    int b;
    double d;
    char text[256];
    yaml_node_t *node;
} raw_t;

/* All the keys of the section, read in one pass of pf_map_read. */
typedef struct {
    key_row_t rows[MAX_KEYS];
    pf_field_t fields[MAX_KEYS];
    raw_t raw[MAX_KEYS];
    size_t n;
} key_set_t;

static pf_type_t read_type(target_t t)
{
    switch (t) {
    case to_int:
    case to_unsigned:
    case to_uint32:
    case to_uint16:
        return pf_int;
    case to_double:
        return pf_double;
    case to_bool:
        return pf_bool;
    case to_udbc_node:
        return pf_node;
    case to_interface:
    case to_tx_full:
    case to_profile:
    case to_odrive_version:
    case to_udbc_text:
        break;
    }
    return pf_string;
}

static void add_key(key_set_t *set, const key_row_t *row)
{
    for (size_t i = 0; i < set->n; ++i) {
        if (strcmp(set->rows[i].name, row->name) == 0) {
            return; /* a factor shared by output kinds */
        }
    }
    raw_t *raw = &set->raw[set->n];
    pf_field_t *f = &set->fields[set->n];
    set->rows[set->n] = *row;
    memset(f, 0, sizeof *f);
    f->key = row->name;
    f->type = read_type(row->target);
    switch (f->type) {
    case pf_int: f->dest = &raw->i; break;
    case pf_bool: f->dest = &raw->b; break;
    case pf_double: f->dest = &raw->d; break;
    case pf_string:
        f->dest = raw->text;
        f->dest_len = sizeof raw->text;
        break;
    case pf_node: f->dest = &raw->node; break;
    }
    set->n++;
}

static void build_key_set(key_set_t *set)
{
    set->n = 0;
    for (size_t i = 0; i < N_TABLE_KEYS; ++i) {
        add_key(set, &key_table[i]);
    }
    for (int k = 0; k < (int)sp_emu_out_count; ++k) {
        const sp_emu_out_kind_t *kind = sp_emu_out_kind((sp_emu_out_t)k);
        const key_row_t send = {kind->send_key, to_bool,
                                offsetof(emu_config_t, can) + kind->send_member, 0, 1,
                                sp_emu_key_outputs, ANY_PROFILE};
        const key_row_t factor = {kind->factor_key, to_double,
                                  offsetof(emu_config_t, can) + kind->factor_member, 0, 0,
                                  kind->factor_key_id, ANY_PROFILE};
        add_key(set, &send);
        add_key(set, &factor);
    }
}

/* One of a list of words, or -1. */
static int choice(const char *text, const char *const *words, int n)
{
    for (int i = 0; i < n; ++i) {
        if (strcmp(text, words[i]) == 0) {
            return i;
        }
    }
    return -1;
}

/* Stores one key's value in cfg, or returns -1 with the message. */
static int store(emu_config_t *cfg, const key_row_t *row, const pf_field_t *f,
                 const raw_t *raw, pf_error_t *err)
{
    char *dest = (char *)cfg + row->offset;
    const char *path = cfg->path;
    static const char *const tx_words[] = {"drop", "retry"};
    static const char *const version_words[] = {"0.6", "0.5"};
    int c;

    switch (row->target) {
    case to_int:
    case to_unsigned:
    case to_uint32:
    case to_uint16:
        if (raw->i < row->min || raw->i > row->max) {
            const char *what = range_what(row->name);
            if (what != NULL) {
                snprintf(err->text, sizeof err->text, "%s:%d: can.%s: must be %s (got %ld)",
                         path, f->line, row->name, what, raw->i);
                return -1;
            }
            snprintf(err->text, sizeof err->text, "%s:%d: can.%s: must be %ld to %ld (got %ld)",
                     path, f->line, row->name, row->min, row->max, raw->i);
            return -1;
        }
        if (row->target == to_int) {
            *(int *)(void *)dest = (int)raw->i;
        } else if (row->target == to_unsigned) {
            *(unsigned *)(void *)dest = (unsigned)raw->i;
        } else if (row->target == to_uint32) {
            *(uint32_t *)(void *)dest = (uint32_t)raw->i;
        } else {
            *(uint16_t *)(void *)dest = (uint16_t)raw->i;
        }
        return 0;
    case to_double:
        *(double *)(void *)dest = raw->d;
        return 0;
    case to_bool:
        *(int *)(void *)dest = raw->b;
        return 0;
    case to_interface:
        if (raw->text[0] == '\0' || strlen(raw->text) >= EMU_IFNAME_LEN) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.interface: '%s' is not an interface name (1 to %d characters)",
                     path, f->line, raw->text, EMU_IFNAME_LEN - 1);
            return -1;
        }
        memcpy(dest, raw->text, strlen(raw->text) + 1); /* length checked above */
        return 0;
    case to_tx_full:
        c = choice(raw->text, tx_words, 2);
        if (c < 0) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.tx_full: must be drop or retry (got '%s')", path, f->line,
                     raw->text);
            return -1;
        }
        *(emu_tx_full_t *)(void *)dest = c == 0 ? emu_tx_drop : emu_tx_retry;
        return 0;
    case to_profile:
        for (c = 0; c < (int)sp_profile_count; ++c) {
            if (strcmp(raw->text, sp_emu_profile_name((sp_emu_profile_t)c)) == 0) {
                *(sp_emu_profile_t *)(void *)dest = (sp_emu_profile_t)c;
                return 0;
            }
        }
        snprintf(err->text, sizeof err->text,
                 "%s:%d: can.profile: must be native, odrive, cia402 or dbc (got '%s')", path,
                 f->line, raw->text);
        return -1;
    case to_odrive_version:
        c = choice(raw->text, version_words, 2);
        if (c < 0) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.odrive_version: must be \"0.6\" or \"0.5\" (got '%s')", path,
                     f->line, raw->text);
            return -1;
        }
        *(sp_odrive_version_t *)(void *)dest = c == 0 ? sp_odrive_v06 : sp_odrive_v05;
        return 0;
    case to_udbc_text:
    case to_udbc_node:
        return 0; /* udbc.c resolves them against the DBC */
    }
    return 0;
}

/* Stores every key given; the profile's keys first, so a key of another profile can be
 * named as such. */
static int store_all(emu_config_t *cfg, const key_set_t *set, pf_error_t *err)
{
    for (size_t i = 0; i < set->n; ++i) {
        if (set->fields[i].seen && set->rows[i].target == to_profile &&
            store(cfg, &set->rows[i], &set->fields[i], &set->raw[i], err) != 0) {
            return -1;
        }
    }
    for (size_t i = 0; i < set->n; ++i) {
        const key_row_t *row = &set->rows[i];
        const pf_field_t *f = &set->fields[i];
        if (!f->seen || row->target == to_profile) {
            continue;
        }
        if (row->profile != ANY_PROFILE && row->profile != (int)cfg->can.profile) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.%s: a key of profile %s (this configuration's profile is %s)",
                     cfg->path, f->line, row->name,
                     sp_emu_profile_name((sp_emu_profile_t)row->profile),
                     sp_emu_profile_name(cfg->can.profile));
            return -1;
        }
        if (store(cfg, row, f, &set->raw[i], err) != 0) {
            return -1;
        }
    }
    return 0;
}

static const pf_field_t *field_of(const key_set_t *set, const char *name)
{
    for (size_t i = 0; i < set->n; ++i) {
        if (strcmp(set->rows[i].name, name) == 0) {
            return &set->fields[i];
        }
    }
    return NULL;
}

/* The lines sp_emu_init's verdict can name: a key's own line, or for the output
 * selection the last send_* or fd key given. */
static void note_lines(emu_config_t *cfg, const key_set_t *set)
{
    for (size_t i = 0; i < set->n; ++i) {
        const sp_emu_key_t key = set->rows[i].key;
        if (key != sp_emu_key_none && set->fields[i].seen &&
            set->fields[i].line > cfg->lines.of_key[key]) {
            cfg->lines.of_key[key] = set->fields[i].line;
        }
    }
}

/* The dbc profile: the DBC and the mapping into the table cfg->udbc (kept, with every
 * problem found, for `sixpole-emu check`). */
static int read_udbc(emu_config_t *cfg, pf_doc_t *doc, const key_set_t *set, pf_error_t *err)
{
    cfg->udbc = malloc(sizeof *cfg->udbc);
    if (cfg->udbc == NULL) {
        snprintf(err->text, sizeof err->text, "%s: out of memory", cfg->path);
        return -1;
    }
    emu_dbcmap_keys_t keys;
    memset(&keys, 0, sizeof keys);
    keys.section_line = cfg->lines.section;
    for (size_t i = 0; i < set->n; ++i) {
        const pf_field_t *f = &set->fields[i];
        const char *name = set->rows[i].name;
        if (!f->seen || set->rows[i].profile != (int)sp_profile_udbc) {
            continue;
        }
        if (strcmp(name, "dbc") == 0) {
            keys.dbc = set->raw[i].text;
            keys.dbc_line = f->line;
        } else if (strcmp(name, "trigger") == 0) {
            keys.trigger = set->raw[i].text;
            keys.trigger_line = f->line;
        } else if (strcmp(name, "inputs") == 0) {
            keys.inputs = set->raw[i].node;
        } else if (strcmp(name, "outputs") == 0) {
            keys.outputs = set->raw[i].node;
        } else if (strcmp(name, "counters") == 0) {
            keys.counters = set->raw[i].node;
        } else if (strcmp(name, "checksums") == 0) {
            keys.checksums = set->raw[i].node;
        } else if (strcmp(name, "periods") == 0) {
            keys.periods = set->raw[i].node;
        } else if (strcmp(name, "expect") == 0) {
            keys.expect = set->raw[i].node;
        }
    }
    if (emu_dbcmap_read(cfg->udbc, doc, &keys, cfg->plant_file.n_masses) != 0) {
        emu_dbcmap_problem_text(cfg->udbc, "\nsixpole-emu: ", err->text, sizeof err->text);
        return -1;
    }
    cfg->can.udbc = &cfg->udbc->table;
    /* The socket must take CAN FD frames when a message of the layout is one. */
    cfg->can.fd = cfg->udbc->any_fd;
    return 0;
}

int emu_config_load(const char *path, emu_config_t *cfg, pf_error_t *err)
{
    static const char *const sections[] = {"can", PF_DRIVE_SECTIONS, "scenario", NULL};
    pf_doc_t doc;
    memset(cfg, 0, sizeof *cfg);
    snprintf(cfg->path, sizeof cfg->path, "%s", path);
    sp_emu_config_default(&cfg->can);
    snprintf(cfg->interface, sizeof cfg->interface, "vcan0");
    cfg->tx_full = emu_tx_drop;
    cfg->isa_limit = SP_ISA_AUTO;

    if (pf_open(&doc, path, err) != 0) {
        return -1;
    }
    if (pf_read_plant(&doc, sections, &cfg->plant_file, err) != 0 ||
        pf_read_drive(&doc, &cfg->plant_file, &cfg->drive_file, err) != 0 ||
        pf_read_scenario(&doc, cfg->plant_file.step_s, &cfg->scenario_file, err) != 0) {
        pf_close(&doc);
        return -1;
    }
    yaml_node_t *can = pf_section(&doc, "can");
    if (can == NULL) {
        pf_close(&doc);
        return 0;
    }
    key_set_t *set = calloc(1, sizeof *set);
    if (set == NULL) {
        pf_close(&doc);
        snprintf(err->text, sizeof err->text, "%s: out of memory", path);
        return -1;
    }
    build_key_set(set);
    int rc = pf_map_read(&doc, can, "can", set->fields, set->n, err);
    if (rc == 0) {
        rc = store_all(cfg, set, err);
    }
    if (rc == 0) {
        /* Unless given, the command limits are the encoding range of the moments and
         * speeds (PROTOCOL.md). */
        const pf_field_t *tl = field_of(set, "torque_limit");
        const pf_field_t *wl = field_of(set, "w0_limit");
        if (tl == NULL || !tl->seen) {
            cfg->can.torque_limit_nm = (double)SP_CAN_RAW_MAX * cfg->can.moment_factor;
        }
        if (wl == NULL || !wl->seen) {
            cfg->can.w0_limit_rad_s = (double)SP_CAN_RAW_MAX * cfg->can.speed_factor;
        }
        /* ODrive's axis watchdog is off unless configured (the native default is 0.1 s). */
        const pf_field_t *wt = field_of(set, "watchdog_timeout");
        cfg->can.odrive.watchdog_timeout_s =
            wt != NULL && wt->seen ? cfg->can.watchdog_timeout_s : 0.0;
        cfg->lines.section = (int)can->start_mark.line + 1;
        note_lines(cfg, set);
    }
    if (rc == 0 && cfg->can.profile == sp_profile_udbc) {
        rc = read_udbc(cfg, &doc, set, err);
    }
    free(set);
    pf_close(&doc);
    return rc;
}

/* Why sp_emu_init refused a key, in the user's terms. */
static void describe(const emu_config_t *cfg, sp_emu_key_t key, char *text, size_t len)
{
    const sp_emu_config_t *c = &cfg->can;
    for (int k = 0; k < (int)sp_emu_out_count; ++k) {
        if (sp_emu_out_kind((sp_emu_out_t)k)->factor_key_id == key) {
            snprintf(text, len, "must be a positive number (got %g)",
                     sp_emu_out_factor(c, (sp_emu_out_t)k));
            return;
        }
    }
    /* On the key's value: the output kinds' factor keys are handled above, from the
     * protocol table, so a new kind needs no case here. */
    switch ((int)key) {
    case sp_emu_key_base_id:
        snprintf(text, len, "0x%lX + 0xFF exceeds the %s identifier range (at most 0x%lX)",
                 (unsigned long)c->base_id, c->extended ? "29-bit" : "11-bit",
                 c->extended ? 0x1FFFFF00ul : 0x700ul);
        break;
    case sp_emu_key_output_every:
        snprintf(text, len, "must be at least 1 (got %d)", c->output_every);
        break;
    case sp_emu_key_outputs:
        if (!c->fd) {
            snprintf(text, len, "a selected output kind needs a plant with angles");
            break;
        }
        snprintf(text, len,
                 "CAN FD sends all outputs in one frame of at most %d values; %d masses "
                 "with this selection need %d (send fewer kinds)",
                 SP_EMU_ALL_MAX_VALUES, cfg->plant_file.n_masses,
                 sp_emu_all_values(c, cfg->plant_file.n_masses));
        break;
    case sp_emu_key_torque_limit:
        snprintf(text, len, "must be a positive number (got %g)", c->torque_limit_nm);
        break;
    case sp_emu_key_w0_limit:
        snprintf(text, len, "must be a positive number (got %g)", c->w0_limit_rad_s);
        break;
    case sp_emu_key_watchdog_timeout:
        snprintf(text, len, "must be 0 (off) or a positive time in s below 2^32 steps (got %g)",
                 c->watchdog_timeout_s);
        break;
    case sp_emu_key_watchdog_torque:
        snprintf(text, len, "must be finite and within torque_limit %g N m (got %g)",
                 c->torque_limit_nm, c->watchdog_torque_nm);
        break;
    case sp_emu_key_overspeed_limit:
        snprintf(text, len, "must be 0 (off) or a positive speed in rad/s (got %g)",
                 c->overspeed_limit_rad_s);
        break;
    case sp_emu_key_plant:
        if (c->profile == sp_profile_cia402) {
            snprintf(text, len,
                     "%d masses: a CiA 402 drive's dictionary holds at most 254 (one "
                     "sub-index per mass in 0x2000..0x2004)",
                     cfg->plant_file.n_masses);
        } else {
            snprintf(text, len,
                     "%d masses: profile %s carries at most 64 (its identifier block has "
                     "CMD_TORQUE_1..64 and 32 two-mass frames per output kind); profile dbc "
                     "carries longer chains",
                     cfg->plant_file.n_masses, sp_emu_profile_name(c->profile));
        }
        break;
    case sp_emu_key_profile:
        snprintf(text, len, "profile %s is not built into this library yet",
                 sp_emu_profile_name(c->profile));
        break;
    case sp_emu_key_node_id:
        snprintf(text, len, "%u is not a node id of profile %s", c->node_id,
                 sp_emu_profile_name(c->profile));
        break;
    case sp_emu_key_load_node_id:
        snprintf(text, len, "%d must differ from node_id %u and needs a second mass",
                 c->odrive.load_node_id, c->node_id);
        break;
    case sp_emu_key_load_mass:
        snprintf(text, len, "the load encoder needs a mass 2 to %d (got %d)",
                 cfg->plant_file.n_masses, c->odrive.load_mass);
        break;
    case sp_emu_key_heartbeat_period:
    case sp_emu_key_encoder_period:
        snprintf(text, len, "must be 0 (off) or a positive period in s");
        break;
    case sp_emu_key_vel_limit_tolerance:
        snprintf(text, len, "must be at least 1 (got %g)", c->odrive.vel_limit_tolerance);
        break;
    case sp_emu_key_pos_gain:
    case sp_emu_key_vel_gain:
    case sp_emu_key_vel_integrator_gain:
        snprintf(text, len, "must be a gain >= 0");
        break;
    case sp_emu_key_vel_integrator_limit:
    case sp_emu_key_vel_limit:
    case sp_emu_key_current_lim:
    case sp_emu_key_torque_constant:
    case sp_emu_key_torque_lim:
    case sp_emu_key_bus_voltage:
    case sp_emu_key_encoder_cpr:
        snprintf(text, len, "must be a positive number");
        break;
    case sp_emu_key_rated_torque:
        snprintf(text, len,
                 "must be a positive torque in N m of at least 1 mN m and at most 4294967 N m "
                 "(0x6076 holds it in mN m; got %g)",
                 c->cia402.rated_torque_nm);
        break;
    case sp_emu_key_increments_per_rev:
        snprintf(text, len, "must be at least 1 (got %lu)",
                 (unsigned long)c->cia402.increments_per_rev);
        break;
    case sp_emu_key_control_mode:
    case sp_emu_key_input_mode:
    case sp_emu_key_odrive_version:
        snprintf(text, len, "invalid for profile %s", sp_emu_profile_name(c->profile));
        break;
    default:
        snprintf(text, len, "invalid");
        break;
    }
}

/* Backlash and friction: their modes discretised in malloc'd storage, and the emulator
 * stepping them. Returns 0, or -1 with a message. */
static int setup_nonlinear(emu_config_t *cfg, sp_emu_t *emu, const sp_chain_t *chain,
                           pf_error_t *err)
{
    cfg->nl_coeff = NULL;
    if (sp_nl_elements(chain) == 0) {
        return 0;
    }
    const size_t work_len = (size_t)SP_NL_WORK_LEN(chain->n_masses);
    double *work = malloc(work_len * sizeof *work);
    const size_t len = work != NULL ? sp_nl_coeff_len(chain, cfg->plant_file.step_s, work, work_len) : 0;
    cfg->nl_coeff = len > 0 ? malloc(len * sizeof *cfg->nl_coeff) : NULL;
    sp_real_t none = (sp_real_t)0;
    sp_diag_t diag = {0, sp_param_none};
    int status = work != NULL ? sp_nl_init(&cfg->nl, chain, cfg->plant_file.step_s,
                                           cfg->nl_coeff != NULL ? cfg->nl_coeff : &none, len,
                                           work, work_len, &diag)
                              : SP_ERR_STORAGE;
    free(work);
    if (status == SP_OK) {
        status = sp_emu_use_nonlinear(emu, &cfg->nl);
    }
    if (status != SP_OK) {
        if (status == SP_ERR_ARGUMENT && cfg->drive_file.present) {
            snprintf(err->text, sizeof err->text,
                     "%s: backlash or Coulomb friction together with an actuator "
                     "time_constant is not supported yet (the nonlinear step has no lag "
                     "states): leave out one or the other",
                     cfg->path);
        } else if (diag.mass > 0) {
            snprintf(err->text, sizeof err->text,
                     "%s: masses[%d].%s: mass %d ('%s'): %s (at most %d backlash and "
                     "friction elements)",
                     cfg->path, diag.mass, sp_param_name(diag.param), diag.mass,
                     cfg->plant_file.names[diag.mass - 1], sp_status_str(status),
                     SP_NL_MAX_ELEMENTS);
        } else {
            snprintf(err->text, sizeof err->text, "%s: backlash and friction: %s", cfg->path,
                     sp_status_str(status));
        }
        free(cfg->nl_coeff);
        cfg->nl_coeff = NULL;
        return -1;
    }
    return 0;
}

/* The drive of the drive's sections, on the emulator's plant, attached to emu: the
 * actuators act between the profile's held inputs and the plant, and the frames carry
 * what the sensors report. */
static int attach_drive(emu_config_t *cfg, sp_emu_t *emu, pf_error_t *err)
{
    const pf_drive_t *pd = &cfg->drive_file;
    sp_drive_config_t dcfg = pd->cfg;
    cfg->drive = malloc(sizeof *cfg->drive);
    if (cfg->drive == NULL) {
        snprintf(err->text, sizeof err->text, "%s: out of memory", cfg->path);
        return -1;
    }
    if (pd->has_load) {
        const size_t len = (size_t)pd->load_rows * (size_t)(pd->load_columns + 1);
        cfg->load_table = malloc(len * sizeof *cfg->load_table);
        if (cfg->load_table == NULL) {
            snprintf(err->text, sizeof err->text, "%s: out of memory", cfg->path);
            return -1;
        }
        for (size_t i = 0; i < len; ++i) {
            cfg->load_table[i] = (sp_real_t)pd->load_table[i];
        }
        cfg->load.table = cfg->load_table;
        cfg->load.n_rows = pd->load_rows;
        cfg->load.n_columns = pd->load_columns;
        for (int c = 0; c < pd->load_columns; ++c) {
            cfg->load.mass[c] = pd->load_mass[c];
        }
        cfg->load.interpolation = pd->load_interpolation;
        dcfg.load = &cfg->load;
    }
    sp_drive_diag_t diag;
    const sp_status_t status = sp_drive_init(cfg->drive, &dcfg, &cfg->plant, &diag);
    if (status != SP_OK) {
        snprintf(err->text, sizeof err->text, "%s: %s: entry %d: %s: %s", cfg->path,
                 diag.section == sp_drive_section_sensor ? "sensors" : "actuator",
                 diag.index + 1, sp_drive_param_name(diag.param), sp_status_str(status));
        return -1;
    }
    if (sp_emu_attach_drive(emu, cfg->drive) != SP_OK) {
        snprintf(err->text, sizeof err->text, "%s: the drive does not fit the plant", cfg->path);
        return -1;
    }
    return 0;
}

/* What keeps a chain of more than EMU_DENSE_MAX masses off the banded kernel, as the
 * end of a sentence. */
static void long_chain_limit(const emu_config_t *cfg, int angles, int n_lags, char *text,
                             size_t len)
{
    const sp_emu_profile_t profile = cfg->can.profile;
    if (n_lags > 0) {
        snprintf(text, len, "the drive's actuators have lags (at most %d masses then)",
                 EMU_DENSE_MAX);
    } else if (angles && (profile == sp_profile_odrive || profile == sp_profile_cia402)) {
        snprintf(text, len,
                 "profile %s reports positions, which need the angles (at most %d masses "
                 "with this profile)",
                 sp_emu_profile_name(profile), EMU_DENSE_MAX);
    } else if (angles) {
        snprintf(text, len,
                 "an output sent (theta_i, send_angle) or the drive's encoders need the "
                 "angles (at most %d masses with them)",
                 EMU_DENSE_MAX);
    } else {
        snprintf(text, len,
                 "it refused this plant (a tree no order of its masses keeps within %d "
                 "positions of each shaft, or a band wider than %d masses each side): at "
                 "most %d masses then",
                 SP_BAND_TREE_REACH, SP_BAND_MAX, EMU_DENSE_MAX);
    }
}

void emu_kernel_text(const sp_plant_t *plant, char *text, size_t len)
{
    if (plant->kernel == sp_kernel_banded) {
        const int substeps = plant->substeps > 1 ? plant->substeps : 1;
        snprintf(text, len,
                 "banded kernel (%d masses each side, %d sub-step%s, bound %.1e, %s code)",
                 plant->band, substeps, substeps == 1 ? "" : "s", plant->trunc_bound,
                 sp_plant_isa_str(plant));
    } else {
        snprintf(text, len, "dense kernel (%s code)", sp_plant_isa_str(plant));
    }
}

/* The scenario checked against the plant and attached to the emulator. */
static int setup_scenario(emu_config_t *cfg, sp_emu_t *emu, pf_error_t *err)
{
    const pf_scenario_t *file = &cfg->scenario_file;
    const int n = cfg->plant.n_masses;
    const size_t queue_len = SP_SCENARIO_QUEUE_LEN(n, file->longest_delay);
    if (file->n_faults == 0) {
        return 0;
    }
    if (queue_len > 0) {
        cfg->queue = calloc(queue_len, sizeof *cfg->queue);
        if (cfg->queue == NULL) {
            snprintf(err->text, sizeof err->text, "%s: out of memory for the delay queue",
                     cfg->path);
            return -1;
        }
    }
    if (pf_check_scenario(file, n, cfg->plant.angles, &cfg->scenario, cfg->queue, queue_len,
                          err) != 0) {
        return -1;
    }
    sp_scenario_diag_t diag;
    if (sp_scenario_attach(&cfg->scenario, emu, &diag) != SP_OK) {
        pf_scenario_error(file, &diag, n, err);
        return -1;
    }
    return 0;
}

int emu_config_setup(emu_config_t *cfg, sp_emu_t *emu, sp_real_t *state, size_t state_len,
                     const char *const override[sp_emu_key_count], pf_error_t *err)
{
    const int n = cfg->plant_file.n_masses;
    /* The plant integrates the angles only when an output kind sent needs them or the
     * profile reports positions (ODrive: the motor's and the load encoder's angle; a
     * CiA 402 drive's position actual); the others stay bit for bit and at the speed they
     * have without. */
    int angles = cfg->can.profile == sp_profile_odrive || cfg->can.profile == sp_profile_cia402;
    if (cfg->can.profile == sp_profile_udbc && cfg->udbc != NULL) {
        angles = cfg->udbc->needs_angles;
    }
    for (int k = 0; k < (int)sp_emu_out_count; ++k) {
        angles |= sp_emu_out_selected(&cfg->can, (sp_emu_out_t)k) &&
                  sp_emu_out_kind((sp_emu_out_t)k)->needs_angles;
    }
    /* The drive's encoders, estimates and ripple read the angles too. */
    const pf_drive_t *pd = &cfg->drive_file;
    angles |= pd->present && pd->needs_angles;
    sp_chain_t chain = {cfg->plant_file.components, n, angles};
    double lags[SP_MAX_MASSES];
    sp_drive_diag_t ddiag;
    const int n_lags = pd->present ? sp_drive_lags(&pd->cfg, n, lags, &ddiag) : 0;
    if (n_lags < 0) {
        snprintf(err->text, sizeof err->text, "%s: %s: entry %d: %s: %s", cfg->path,
                 ddiag.section == sp_drive_section_sensor ? "sensors" : "actuator",
                 ddiag.index + 1, sp_drive_param_name(ddiag.param), sp_status_str(n_lags));
        return -1;
    }
    /* Room for the banded kernel, and for the dense one up to EMU_DENSE_MAX masses
     * (beyond, its storage grows to gigabytes; a long chain or gear tree steps banded). */
    size_t coeff_len = (size_t)SP_BAND_COEFF_LEN(n);
    size_t work_len = (size_t)SP_BAND_WORK_LEN(n);
    if (n <= EMU_DENSE_MAX) {
        const size_t dense_coeff = (size_t)(n_lags > 0 ? SP_COEFF_LEN_LAGS(n) : SP_COEFF_LEN(n));
        const size_t dense_work = (size_t)(n_lags > 0 ? SP_WORK_LEN_LAGS(n) : SP_WORK_LEN(n));
        coeff_len = coeff_len > dense_coeff ? coeff_len : dense_coeff;
        work_len = work_len > dense_work ? work_len : dense_work;
    }
    sp_diag_t diag = {0, sp_param_none};

    cfg->coeff = malloc(coeff_len * sizeof *cfg->coeff);
    double *work = malloc(work_len * sizeof *work);
    if (cfg->coeff == NULL || work == NULL) {
        free(work);
        snprintf(err->text, sizeof err->text, "%s: out of memory for %d masses", cfg->path, n);
        return -1;
    }
    sp_plant_options_t options = SP_PLANT_OPTIONS_DEFAULT;
    options.lag_time_constant_s = n_lags > 0 ? lags : NULL;
    options.isa_limit = cfg->isa_limit;
    int status = sp_plant_init_options(&cfg->plant, &chain, cfg->plant_file.step_s,
                                       sp_method_zoh, &options, cfg->coeff, coeff_len, work,
                                       work_len, &diag);
    free(work);
    if (status == SP_ERR_STORAGE && n > EMU_DENSE_MAX) {
        char why[160];
        long_chain_limit(cfg, angles, n_lags, why, sizeof why);
        snprintf(err->text, sizeof err->text,
                 "%s: masses: %d masses: beyond %d masses the emulator steps the banded "
                 "kernel, which takes a chain or a gear tree without angles or actuator lags; %s",
                 cfg->path, n, EMU_DENSE_MAX, why);
        return -1;
    }
    if (status < 0) {
        snprintf(err->text, sizeof err->text, "%s: masses[%d].%s: %s", cfg->path, diag.mass,
                 sp_param_name(diag.param), sp_status_str(status));
        return -1;
    }

    if (cfg->can.profile == sp_profile_udbc && cfg->udbc != NULL &&
        emu_dbcmap_check(cfg->udbc, &cfg->plant) != 0) {
        emu_dbcmap_problem_text(cfg->udbc, "\nsixpole-emu: ", err->text, sizeof err->text);
        return -1;
    }
    sp_emu_key_t key = sp_emu_key_none;
    status = sp_emu_init(emu, &cfg->plant, &cfg->can, state, state_len, &key);
    if (status != SP_OK) {
        char why[200];
        sp_emu_clash_t clash;
        if (sp_emu_id_clash(&cfg->can, &cfg->plant, &clash) != SP_OK && clash.second == key) {
            char where[32] = "";
            if (cfg->lines.of_key[clash.first] > 0) {
                snprintf(where, sizeof where, " on line %d", cfg->lines.of_key[clash.first]);
            }
            snprintf(why, sizeof why,
                     "identifier 0x%lX is also one of can.%s%s (every identifier on the bus "
                     "must be distinct)",
                     (unsigned long)clash.id, sp_emu_key_name(clash.first), where);
        } else {
            describe(cfg, key, why, sizeof why);
        }
        if (override != NULL && key < sp_emu_key_count && override[key] != NULL) {
            snprintf(err->text, sizeof err->text, "%s: %s", override[key], why);
        } else {
            int line = key < sp_emu_key_count ? cfg->lines.of_key[key] : 0;
            if (line == 0) {
                line = cfg->lines.section;
            }
            snprintf(err->text, sizeof err->text, "%.200s:%d: %s%.40s: %s", cfg->path,
                     line > 0 ? line : 1, key == sp_emu_key_plant ? "" : "can.",
                     sp_emu_key_name(key), why);
        }
        return -1;
    }
    if (pd->present && attach_drive(cfg, emu, err) != 0) {
        return -1;
    }
    if (setup_nonlinear(cfg, emu, &chain, err) != 0) {
        return -1;
    }
    /* After the drive: the scenario's cuts go through its actuators. */
    return setup_scenario(cfg, emu, err);
}

void emu_config_free(emu_config_t *cfg)
{
    free(cfg->queue);
    cfg->queue = NULL;
    free(cfg->coeff);
    cfg->coeff = NULL;
    free(cfg->nl_coeff);
    cfg->nl_coeff = NULL;
    free(cfg->drive);
    cfg->drive = NULL;
    free(cfg->load_table);
    cfg->load_table = NULL;
    pf_drive_free(&cfg->drive_file);
    free(cfg->udbc);
    cfg->udbc = NULL;
    cfg->can.udbc = NULL;
}
