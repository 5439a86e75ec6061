/* Reading the `can:` section and turning the core's verdict on it into messages that
 * name the file, the line and the key. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

int emu_config_load(const char *path, emu_config_t *cfg, pf_error_t *err)
{
    pf_doc_t doc;
    static const char *const sections[] = {"can", NULL};
    memset(cfg, 0, sizeof *cfg);
    snprintf(cfg->path, sizeof cfg->path, "%s", path);
    sp_emu_config_default(&cfg->can);
    snprintf(cfg->interface, sizeof cfg->interface, "vcan0");
    cfg->tx_full = emu_tx_drop;

    if (pf_open(&doc, path, err) != 0) {
        return -1;
    }
    if (pf_read_plant(&doc, sections, &cfg->plant_file, err) != 0) {
        pf_close(&doc);
        return -1;
    }
    yaml_node_t *can = pf_section(&doc, "can");
    if (can == NULL) {
        pf_close(&doc);
        return 0;
    }

    char interface[64] = "";
    char tx_full[16] = "";
    char profile[16] = "";
    long node_id = (long)cfg->can.node_id;
    long base_id = (long)cfg->can.base_id;
    long output_every = cfg->can.output_every;
    int extended = 0, fd = 0, send_speed = 1, send_elastic = 1, send_shaft = 0;
    double speed_factor = cfg->can.speed_factor, moment_factor = cfg->can.moment_factor;
    double torque_limit = 0.0, w0_limit = 0.0;
    double watchdog_timeout = cfg->can.watchdog_timeout_s;
    double watchdog_torque = cfg->can.watchdog_torque_nm;
    double rated_torque = cfg->can.cia402.rated_torque_nm;
    long increments_per_rev = (long)cfg->can.cia402.increments_per_rev;
    long heartbeat_ms = (long)cfg->can.cia402.heartbeat_ms;
    enum {
        f_interface, f_base_id, f_extended, f_fd, f_output_every, f_send_speed,
        f_send_elastic, f_send_shaft, f_speed_factor, f_moment_factor, f_torque_limit,
        f_w0_limit, f_watchdog_timeout, f_watchdog_torque, f_tx_full, f_profile, f_node_id,
        f_rated_torque, f_increments_per_rev, f_heartbeat_ms, f_count
    };
    pf_field_t fields[f_count] = {
        {"interface", pf_string, interface, sizeof interface, 0, 0, 0},
        {"base_id", pf_int, &base_id, 0, 0, 0, 0},
        {"extended", pf_bool, &extended, 0, 0, 0, 0},
        {"fd", pf_bool, &fd, 0, 0, 0, 0},
        {"output_every", pf_int, &output_every, 0, 0, 0, 0},
        {"send_speed", pf_bool, &send_speed, 0, 0, 0, 0},
        {"send_elastic", pf_bool, &send_elastic, 0, 0, 0, 0},
        {"send_shaft", pf_bool, &send_shaft, 0, 0, 0, 0},
        {"speed_factor", pf_double, &speed_factor, 0, 0, 0, 0},
        {"moment_factor", pf_double, &moment_factor, 0, 0, 0, 0},
        {"torque_limit", pf_double, &torque_limit, 0, 0, 0, 0},
        {"w0_limit", pf_double, &w0_limit, 0, 0, 0, 0},
        {"watchdog_timeout", pf_double, &watchdog_timeout, 0, 0, 0, 0},
        {"watchdog_torque", pf_double, &watchdog_torque, 0, 0, 0, 0},
        {"tx_full", pf_string, tx_full, sizeof tx_full, 0, 0, 0},
        {"profile", pf_string, profile, sizeof profile, 0, 0, 0},
        {"node_id", pf_int, &node_id, 0, 0, 0, 0},
        {"rated_torque", pf_double, &rated_torque, 0, 0, 0, 0},
        {"increments_per_rev", pf_int, &increments_per_rev, 0, 0, 0, 0},
        {"heartbeat_ms", pf_int, &heartbeat_ms, 0, 0, 0, 0},
    };
    int rc = pf_map_read(&doc, can, "can", fields, f_count, err);
    if (rc == 0 && fields[f_interface].seen) {
        if (interface[0] == '\0' || strlen(interface) >= EMU_IFNAME_LEN) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.interface: '%s' is not an interface name (1 to %d characters)",
                     path, fields[f_interface].line, interface, EMU_IFNAME_LEN - 1);
            rc = -1;
        } else {
            memcpy(cfg->interface, interface, strlen(interface) + 1); /* length checked above */
        }
    }
    if (rc == 0 && fields[f_tx_full].seen) {
        if (strcmp(tx_full, "drop") == 0) {
            cfg->tx_full = emu_tx_drop;
        } else if (strcmp(tx_full, "retry") == 0) {
            cfg->tx_full = emu_tx_retry;
        } else {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.tx_full: must be drop or retry (got '%s')", path,
                     fields[f_tx_full].line, tx_full);
            rc = -1;
        }
    }
    if (rc == 0 && fields[f_profile].seen) {
        int p = 0;
        while (p < (int)sp_profile_count &&
               strcmp(profile, sp_emu_profile_name((sp_emu_profile_t)p)) != 0) {
            ++p;
        }
        if (p == (int)sp_profile_count) {
            snprintf(err->text, sizeof err->text,
                     "%s:%d: can.profile: must be native, odrive or cia402 (got '%s')", path,
                     fields[f_profile].line, profile);
            rc = -1;
        } else {
            cfg->can.profile = (sp_emu_profile_t)p;
        }
    }
    if (rc == 0 && (node_id < 0 || node_id > 127L)) {
        snprintf(err->text, sizeof err->text, "%s:%d: can.node_id: must be 0 to 127 (got %ld)",
                 path, fields[f_node_id].line, node_id);
        rc = -1;
    }
    /* Ranges that do not fit the core's types are caught here; everything else is left
     * to sp_emu_init, the single authority on what a profile may be. */
    if (rc == 0 && (base_id < 0 || base_id > 0x1FFFFFFFL)) {
        snprintf(err->text, sizeof err->text, "%s:%d: can.base_id: %ld is not a CAN identifier",
                 path, fields[f_base_id].line, base_id);
        rc = -1;
    }
    if (rc == 0 && (output_every < 1 || output_every > 1000000L)) {
        snprintf(err->text, sizeof err->text,
                 "%s:%d: can.output_every: must be 1 to 1000000 (got %ld)", path,
                 fields[f_output_every].line, output_every);
        rc = -1;
    }
    if (rc == 0 && (increments_per_rev < 0 || increments_per_rev > 0x7FFFFFFFL)) {
        snprintf(err->text, sizeof err->text,
                 "%s:%d: can.increments_per_rev: must be 1 to 2147483647 (got %ld)", path,
                 fields[f_increments_per_rev].line, increments_per_rev);
        rc = -1;
    }
    if (rc == 0 && (heartbeat_ms < 0 || heartbeat_ms > 65535L)) {
        snprintf(err->text, sizeof err->text,
                 "%s:%d: can.heartbeat_ms: must be 0 to 65535 (got %ld)", path,
                 fields[f_heartbeat_ms].line, heartbeat_ms);
        rc = -1;
    }
    if (rc == 0) {
        cfg->can.cia402.rated_torque_nm = rated_torque;
        cfg->can.cia402.increments_per_rev = (uint32_t)increments_per_rev;
        cfg->can.cia402.heartbeat_ms = (uint16_t)heartbeat_ms;
        cfg->can.node_id = (unsigned)node_id;
        cfg->can.base_id = (uint32_t)base_id;
        cfg->can.extended = extended;
        cfg->can.fd = fd;
        cfg->can.output_every = (int)output_every;
        cfg->can.send_speed = send_speed;
        cfg->can.send_elastic = send_elastic;
        cfg->can.send_shaft = send_shaft;
        cfg->can.speed_factor = speed_factor;
        cfg->can.moment_factor = moment_factor;
        cfg->can.torque_limit_nm = fields[f_torque_limit].seen
                                       ? torque_limit
                                       : (double)SP_CAN_RAW_MAX * moment_factor;
        cfg->can.w0_limit_rad_s = fields[f_w0_limit].seen ? w0_limit
                                                          : (double)SP_CAN_RAW_MAX * speed_factor;
        cfg->can.watchdog_timeout_s = watchdog_timeout;
        cfg->can.watchdog_torque_nm = watchdog_torque;
        cfg->lines.section = (int)can->start_mark.line + 1;
        cfg->lines.of_key[sp_emu_key_base_id] = fields[f_base_id].line;
        cfg->lines.of_key[sp_emu_key_output_every] = fields[f_output_every].line;
        cfg->lines.of_key[sp_emu_key_outputs] =
            fields[f_send_shaft].seen ? fields[f_send_shaft].line
            : fields[f_fd].seen        ? fields[f_fd].line
                                       : 0;
        cfg->lines.of_key[sp_emu_key_speed_factor] = fields[f_speed_factor].line;
        cfg->lines.of_key[sp_emu_key_moment_factor] = fields[f_moment_factor].line;
        cfg->lines.of_key[sp_emu_key_torque_limit] = fields[f_torque_limit].line;
        cfg->lines.of_key[sp_emu_key_w0_limit] = fields[f_w0_limit].line;
        cfg->lines.of_key[sp_emu_key_watchdog_timeout] = fields[f_watchdog_timeout].line;
        cfg->lines.of_key[sp_emu_key_watchdog_torque] = fields[f_watchdog_torque].line;
        cfg->lines.of_key[sp_emu_key_profile] = fields[f_profile].line;
        cfg->lines.of_key[sp_emu_key_node_id] = fields[f_node_id].line;
        cfg->lines.of_key[sp_emu_key_rated_torque] = fields[f_rated_torque].line;
        cfg->lines.of_key[sp_emu_key_increments_per_rev] = fields[f_increments_per_rev].line;
    }
    pf_close(&doc);
    return rc;
}

/* Why sp_emu_init refused a key, in the user's terms. */
static void describe(const emu_config_t *cfg, sp_emu_key_t key, char *text, size_t len)
{
    const sp_emu_config_t *c = &cfg->can;
    switch (key) {
    case sp_emu_key_base_id:
        snprintf(text, len, "0x%lX + 0xFF exceeds the %s identifier range (at most 0x%lX)",
                 (unsigned long)c->base_id, c->extended ? "29-bit" : "11-bit",
                 c->extended ? 0x1FFFFF00ul : 0x700ul);
        break;
    case sp_emu_key_output_every:
        snprintf(text, len, "must be at least 1 (got %d)", c->output_every);
        break;
    case sp_emu_key_outputs:
        snprintf(text, len,
                 "CAN FD sends all outputs in one frame of at most %d values; %d masses "
                 "with this selection need %d (send fewer kinds)",
                 SP_EMU_ALL_MAX_VALUES, cfg->plant_file.n_masses,
                 sp_emu_all_values(c, cfg->plant_file.n_masses));
        break;
    case sp_emu_key_speed_factor:
        snprintf(text, len, "must be a positive number (got %g)", c->speed_factor);
        break;
    case sp_emu_key_moment_factor:
        snprintf(text, len, "must be a positive number (got %g)", c->moment_factor);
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
    case sp_emu_key_plant:
        snprintf(text, len, "%d masses: the identifier block holds at most 64",
                 cfg->plant_file.n_masses);
        break;
    case sp_emu_key_profile:
        snprintf(text, len, "profile %s is not built into this library yet",
                 sp_emu_profile_name(c->profile));
        break;
    case sp_emu_key_node_id:
        snprintf(text, len, "%u is not a node id of profile %s", c->node_id,
                 sp_emu_profile_name(c->profile));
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
    case sp_emu_key_odrive_version:
        snprintf(text, len, "invalid for profile %s", sp_emu_profile_name(c->profile));
        break;
    case sp_emu_key_none:
    case sp_emu_key_count:
        snprintf(text, len, "invalid");
        break;
    }
}

int emu_config_setup(emu_config_t *cfg, sp_emu_t *emu, sp_real_t *state, size_t state_len,
                     const char *const override[sp_emu_key_count], pf_error_t *err)
{
    const int n = cfg->plant_file.n_masses;
    /* A CiA 402 drive reports positions: its plant integrates the angles. */
    sp_chain_t chain = {cfg->plant_file.components, n, cfg->can.profile == sp_profile_cia402};
    const size_t coeff_len = (size_t)SP_COEFF_LEN(n);
    const size_t work_len = (size_t)SP_WORK_LEN(n);
    sp_diag_t diag = {0, sp_param_none};

    cfg->coeff = malloc(coeff_len * sizeof *cfg->coeff);
    double *work = malloc(work_len * sizeof *work);
    if (cfg->coeff == NULL || work == NULL) {
        free(work);
        snprintf(err->text, sizeof err->text, "%s: out of memory for %d masses", cfg->path, n);
        return -1;
    }
    int status = sp_plant_init(&cfg->plant, &chain, cfg->plant_file.step_s, sp_method_zoh,
                               cfg->coeff, coeff_len, work, work_len, &diag);
    free(work);
    if (status < 0) {
        snprintf(err->text, sizeof err->text, "%s: masses[%d].%s: %s", cfg->path, diag.mass,
                 sp_param_name(diag.param), sp_status_str(status));
        return -1;
    }

    sp_emu_key_t key = sp_emu_key_none;
    status = sp_emu_init(emu, &cfg->plant, &cfg->can, state, state_len, &key);
    if (status != SP_OK) {
        char why[200];
        describe(cfg, key, why, sizeof why);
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
    return 0;
}

void emu_config_free(emu_config_t *cfg)
{
    free(cfg->coeff);
    cfg->coeff = NULL;
}
