/* The native profile's protocol layout, once: the output kinds and the command and status
 * messages with their signals (lib/src/emu/PROTOCOL.md describes the same rows; a unit
 * test reads that file and checks it against this table). The encoder, the DBC writer
 * and the configuration reader iterate over these rows, so a new output kind is one row
 * here. */
#include <stddef.h>

#include "emu_internal.h"

static const sp_emu_out_kind_t out_kinds[sp_emu_out_count] = {
    {"SPEED", "SPEED", "w_i", SP_EMU_OFS_SPEED, 0, "rad/s", "send_speed", 1,
     offsetof(sp_emu_config_t, send_speed), "speed_factor", sp_emu_key_speed_factor, 1.0e-4,
     offsetof(sp_emu_config_t, speed_factor), 0},
    {"ELASTIC", "ELASTIC", "Mc_i", SP_EMU_OFS_ELASTIC, 2, "N m", "send_elastic", 1,
     offsetof(sp_emu_config_t, send_elastic), "moment_factor", sp_emu_key_moment_factor,
     1.0e-4, offsetof(sp_emu_config_t, moment_factor), 0},
    {"SHAFT", "SHAFT", "M_i", SP_EMU_OFS_SHAFT, 1, "N m", "send_shaft", 0,
     offsetof(sp_emu_config_t, send_shaft), "moment_factor", sp_emu_key_moment_factor,
     1.0e-4, offsetof(sp_emu_config_t, moment_factor), 0},
    {"ANGLE", "ANGLE", "theta_i", SP_EMU_OFS_ANGLE, 3, "rad", "send_angle", 0,
     offsetof(sp_emu_config_t, send_angle), "angle_factor", sp_emu_key_angle_factor, 1.0e-4,
     offsetof(sp_emu_config_t, angle_factor), 1},
};

static const sp_emu_signal_t torque_signals[] = {
    {"TORQUE_", "", 0, 32, sp_emu_sig_float32, 0.0, 0.0, sp_emu_key_torque_limit, "N m"},
    {"TORQUE_", "_CNT", 32, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
};
static const sp_emu_signal_t w0_signals[] = {
    {"W0", "", 0, 32, sp_emu_sig_float32, 0.0, 0.0, sp_emu_key_w0_limit, "rad/s"},
    {"W0_CNT", "", 32, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
};
static const sp_emu_signal_t control_signals[] = {
    {"CTRL_RESET", "", 0, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"CTRL_OUTPUT", "", 1, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
};
/* Byte b of STATUS_COUNTS; counts_refresh (profile_native.c) fills it in the same order. */
static const sp_emu_signal_t counts_signals[] = {
    {"REJ_UNKNOWN_ID", "", 0, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"REJ_WRONG_LENGTH", "", 8, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"REJ_NOT_FINITE", "", 16, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"REJ_OUT_OF_RANGE", "", 24, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"REJ_COUNTER_REPEAT", "", 32, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"REJ_COUNTER_STALE", "", 40, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"TX_DROPPED", "", 48, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
    {"SATURATIONS", "", 56, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
};
/* ST_<name> is bit 32 + the position of SP_EMU_ST_<name>. */
static const sp_emu_signal_t status_signals[] = {
    {"STEP", "", 0, 32, sp_emu_sig_unsigned, 0.0, 4294967295.0, sp_emu_key_none, ""},
    {"ST_WATCHDOG", "", 32, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_OVERRUN", "", 33, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_SATURATED", "", 34, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_REJECTED", "", 35, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_TX_DROPPED", "", 36, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_OUTPUT", "", 37, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_LOCKSTEP", "", 38, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"ST_FAULT", "", 39, 1, sp_emu_sig_unsigned, 0.0, 1.0, sp_emu_key_none, ""},
    {"OVERRUNS", "", 40, 16, sp_emu_sig_unsigned, 0.0, 65535.0, sp_emu_key_none, ""},
    {"FAULTS", "", 56, 8, sp_emu_sig_unsigned, 0.0, 255.0, sp_emu_key_none, ""},
};

#define SIGNALS(a) (a), (int)(sizeof(a) / sizeof((a)[0]))

static const sp_emu_message_t messages[] = {
    {"CMD_TORQUE_", SP_EMU_OFS_TORQUE, 1, 1,
     "Drive torque on mass 1 (motor); feeds the watchdog; a lockstep step trigger.",
     SIGNALS(torque_signals)},
    {"CMD_W0", SP_EMU_OFS_W0, 0, 1, NULL, SIGNALS(w0_signals)},
    {"CONTROL", SP_EMU_OFS_CONTROL, 0, 1, NULL, SIGNALS(control_signals)},
    {"STATUS_COUNTS", SP_EMU_OFS_COUNTS, 0, 0, NULL, SIGNALS(counts_signals)},
    {"STATUS", SP_EMU_OFS_STATUS, 0, 0, "Closes the frames of one step; STEP names it.",
     SIGNALS(status_signals)},
};

const sp_emu_out_kind_t *sp_emu_out_kind(sp_emu_out_t kind)
{
    return (unsigned)kind < (unsigned)sp_emu_out_count ? &out_kinds[kind] : NULL;
}

int sp_emu_out_selected(const sp_emu_config_t *cfg, sp_emu_out_t kind)
{
    const sp_emu_out_kind_t *k = sp_emu_out_kind(kind);
    if (k == NULL) {
        return 0;
    }
    return *(const int *)(const void *)((const char *)cfg + k->send_member) != 0;
}

double sp_emu_out_factor(const sp_emu_config_t *cfg, sp_emu_out_t kind)
{
    const sp_emu_out_kind_t *k = sp_emu_out_kind(kind);
    if (k == NULL) {
        return 0.0;
    }
    return *(const double *)(const void *)((const char *)cfg + k->factor_member);
}

const sp_emu_message_t *sp_emu_message(int i)
{
    return (i >= 0 && (size_t)i < sizeof messages / sizeof messages[0]) ? &messages[i] : NULL;
}

void emu_layout_defaults(sp_emu_config_t *cfg)
{
    int k;

    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        const sp_emu_out_kind_t *row = &out_kinds[k];
        *(int *)(void *)((char *)cfg + row->send_member) = row->send_default;
        *(double *)(void *)((char *)cfg + row->factor_member) = row->factor_default;
    }
}
