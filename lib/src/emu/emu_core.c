/* The emulator core: what every profile shares (the plant and its held inputs, the step
 * index, the counts, the reply queue) and the dispatch to the profile of the
 * configuration (lib/src/emu/PROTOCOL.md is the specification of each). */
#include <math.h>

#include "emu_internal.h"

/* Defaults of the configuration (PROTOCOL.md, configuration keys). */
#define DEFAULT_BASE_ID 0x100u
#define DEFAULT_WATCHDOG_TIMEOUT_S 0.1

void emu_add_saturating(uint32_t *count, uint32_t n)
{
    *count = (UINT32_MAX - *count < n) ? UINT32_MAX : *count + n;
}

uint32_t emu_period_steps(const sp_plant_t *plant, double period_s)
{
    double steps;

    if (!(period_s > 0.0)) {
        return 0u;
    }
    steps = floor(period_s / plant->step_s + 0.5);
    if (steps < 1.0) {
        return 1u;
    }
    return steps < (double)UINT32_MAX ? (uint32_t)steps : UINT32_MAX;
}

void emu_queue_reply(sp_emu_t *emu, const sp_can_frame_t *f)
{
    if (emu->n_replies >= SP_EMU_REPLY_MAX) {
        sp_emu_tx_dropped(emu, 1u);
        return;
    }
    emu->replies[emu->n_replies++] = *f;
}

void sp_emu_config_default(sp_emu_config_t *cfg)
{
    cfg->profile = sp_profile_native;
    cfg->node_id = 1u;
    cfg->base_id = DEFAULT_BASE_ID;
    cfg->extended = 0;
    cfg->fd = 0;
    cfg->output_every = 1;
    cfg->lockstep = 0;
    emu_layout_defaults(cfg);
    cfg->torque_limit_nm = (double)SP_CAN_RAW_MAX * cfg->moment_factor;
    cfg->w0_limit_rad_s = (double)SP_CAN_RAW_MAX * cfg->speed_factor;
    cfg->watchdog_timeout_s = DEFAULT_WATCHDOG_TIMEOUT_S;
    cfg->watchdog_torque_nm = 0.0;
    cfg->overspeed_limit_rad_s = 0.0;
    emu_odrive_config_default(&cfg->odrive);
    emu_cia402_config_default(&cfg->cia402);
}

/* Keys by value; an output kind's factor key is named by its row of the protocol
 * table, so a new kind with a factor of its own needs no entry here. */
static const char *const key_names[sp_emu_key_count] = {
    [sp_emu_key_none] = "none",
    [sp_emu_key_base_id] = "base_id",
    [sp_emu_key_output_every] = "output_every",
    [sp_emu_key_outputs] = "send_*",
    [sp_emu_key_torque_limit] = "torque_limit",
    [sp_emu_key_w0_limit] = "w0_limit",
    [sp_emu_key_watchdog_timeout] = "watchdog_timeout",
    [sp_emu_key_watchdog_torque] = "watchdog_torque",
    [sp_emu_key_profile] = "profile",
    [sp_emu_key_node_id] = "node_id",
    [sp_emu_key_odrive_version] = "odrive_version",
    [sp_emu_key_load_node_id] = "load_node_id",
    [sp_emu_key_load_mass] = "load_mass",
    [sp_emu_key_heartbeat_period] = "heartbeat_period",
    [sp_emu_key_encoder_period] = "encoder_period",
    [sp_emu_key_control_mode] = "control_mode",
    [sp_emu_key_input_mode] = "input_mode",
    [sp_emu_key_pos_gain] = "pos_gain",
    [sp_emu_key_vel_gain] = "vel_gain",
    [sp_emu_key_vel_integrator_gain] = "vel_integrator_gain",
    [sp_emu_key_vel_integrator_limit] = "vel_integrator_limit",
    [sp_emu_key_vel_limit] = "vel_limit",
    [sp_emu_key_vel_limit_tolerance] = "vel_limit_tolerance",
    [sp_emu_key_current_lim] = "current_lim",
    [sp_emu_key_torque_constant] = "torque_constant",
    [sp_emu_key_torque_lim] = "torque_lim",
    [sp_emu_key_bus_voltage] = "bus_voltage",
    [sp_emu_key_encoder_cpr] = "encoder_cpr",
    [sp_emu_key_rated_torque] = "rated_torque",
    [sp_emu_key_increments_per_rev] = "increments_per_rev",
    [sp_emu_key_plant] = "masses",
    [sp_emu_key_dbc] = "dbc",
    [sp_emu_key_overspeed_limit] = "overspeed_limit",
};

const char *sp_emu_key_name(sp_emu_key_t key)
{
    int k;

    if ((unsigned)key >= (unsigned)sp_emu_key_count) {
        return "unknown key";
    }
    if (key_names[key] != NULL) {
        return key_names[key];
    }
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        if (sp_emu_out_kind((sp_emu_out_t)k)->factor_key_id == key) {
            return sp_emu_out_kind((sp_emu_out_t)k)->factor_key;
        }
    }
    return "unknown key";
}

const char *sp_emu_rx_name(sp_rx_t r)
{
    switch (r) {
    case sp_rx_motor: return "motor";
    case sp_rx_command: return "command";
    case sp_rx_control: return "control";
    case sp_rx_unknown_id: return "unknown_id";
    case sp_rx_wrong_length: return "wrong_length";
    case sp_rx_not_finite: return "not_finite";
    case sp_rx_out_of_range: return "out_of_range";
    case sp_rx_counter_repeat: return "counter_repeat";
    case sp_rx_counter_stale: return "counter_stale";
    case sp_rx_trigger: return "trigger";
    case sp_rx_request: return "request";
    case sp_rx_bad_state: return "bad_state";
    case sp_rx_bad_command: return "bad_command";
    case sp_rx_bad_checksum: return "bad_checksum";
    case sp_rx_count: break;
    }
    return "unknown outcome";
}

const char *sp_emu_profile_name(sp_emu_profile_t profile)
{
    switch (profile) {
    case sp_profile_native: return "native";
    case sp_profile_odrive: return "odrive";
    case sp_profile_cia402: return "cia402";
    case sp_profile_udbc: return "dbc";
    case sp_profile_count: break;
    }
    return "unknown profile";
}

int sp_emu_rx_rejected(sp_rx_t r)
{
    switch (r) {
    case sp_rx_motor:
    case sp_rx_command:
    case sp_rx_control:
    case sp_rx_trigger:
    case sp_rx_request:
        return 0;
    case sp_rx_unknown_id:
    case sp_rx_wrong_length:
    case sp_rx_not_finite:
    case sp_rx_out_of_range:
    case sp_rx_counter_repeat:
    case sp_rx_counter_stale:
    case sp_rx_bad_state:
    case sp_rx_bad_command:
    case sp_rx_bad_checksum:
    case sp_rx_count:
        break;
    }
    return 1;
}

int sp_emu_rx_triggers(const sp_emu_t *emu, sp_rx_t r)
{
    (void)emu;
    return r == sp_rx_motor || r == sp_rx_trigger;
}

static sp_status_t fail(sp_emu_key_t *key, sp_emu_key_t which, sp_status_t status)
{
    *key = which;
    return status;
}

static int check_profile(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    switch (cfg->profile) {
    case sp_profile_native: return emu_native_check(cfg, plant, key);
    case sp_profile_odrive: return emu_odrive_check(cfg, plant, key);
    case sp_profile_cia402: return emu_cia402_check(cfg, plant, key);
    case sp_profile_udbc: return emu_udbc_check(cfg, plant, key);
    case sp_profile_count: break;
    }
    return fail(key, sp_emu_key_profile, SP_ERR_ARGUMENT);
}

sp_status_t sp_emu_id_clash(const sp_emu_config_t *cfg, const sp_plant_t *plant,
                            sp_emu_clash_t *clash)
{
    emu_id_range_t r[EMU_MAX_ID_RANGES];
    size_t count = 0u;
    size_t a;
    size_t b;

    if (cfg == NULL || plant == NULL) {
        return SP_ERR_ARGUMENT;
    }
    switch (cfg->profile) {
    case sp_profile_native: count = emu_native_ids(cfg, plant->n_masses, r, EMU_MAX_ID_RANGES); break;
    case sp_profile_odrive: count = emu_odrive_ids(cfg, plant->n_masses, r, EMU_MAX_ID_RANGES); break;
    case sp_profile_cia402: count = emu_cia402_ids(cfg, plant->n_masses, r, EMU_MAX_ID_RANGES); break;
    case sp_profile_udbc: count = emu_udbc_ids(cfg, plant->n_masses, r, EMU_MAX_ID_RANGES); break;
    case sp_profile_count: break;
    }
    for (b = 1u; b < count; ++b) {
        for (a = 0u; a < b; ++a) {
            /* Ranges [first, first + count) overlap when each starts before the other
             * ends; the counts are small, so the sums cannot wrap. */
            if (r[a].extended == r[b].extended && r[a].first < r[b].first + r[b].count &&
                r[b].first < r[a].first + r[a].count) {
                if (clash != NULL) {
                    clash->id = r[a].first > r[b].first ? r[a].first : r[b].first;
                    clash->first = r[a].key;
                    clash->second = r[b].key;
                }
                return SP_ERR_ARGUMENT;
            }
        }
    }
    return SP_OK;
}

sp_status_t sp_emu_init(sp_emu_t *emu, const sp_plant_t *plant, const sp_emu_config_t *cfg,
                        sp_real_t *state, size_t state_len, sp_emu_key_t *key)
{
    sp_emu_key_t ignored = sp_emu_key_none;
    int n;
    int i;
    int status;

    if (key == NULL) {
        key = &ignored;
    }
    *key = sp_emu_key_none;
    if (emu == NULL || cfg == NULL || state == NULL) {
        return SP_ERR_ARGUMENT;
    }
    if (plant == NULL) {
        return fail(key, sp_emu_key_plant, SP_ERR_ARGUMENT);
    }
    n = plant->n_masses;
    if (n < 1 || n > SP_MAX_MASSES) {
        return fail(key, sp_emu_key_plant, SP_ERR_COUNT);
    }
    if (state_len < (size_t)SP_STATE_LEN(n)) {
        return SP_ERR_STORAGE;
    }
    if (cfg->output_every < 1) {
        return fail(key, sp_emu_key_output_every, SP_ERR_ARGUMENT);
    }
    status = check_profile(cfg, plant, key);
    if (status != SP_OK) {
        return (sp_status_t)status;
    }
    {
        sp_emu_clash_t clash;
        if (sp_emu_id_clash(cfg, plant, &clash) != SP_OK) {
            return fail(key, clash.second, SP_ERR_ARGUMENT);
        }
    }

    emu->plant = plant;
    emu->nl = NULL;
    emu->nl_step = NULL;
    emu->nl_capped = 0u;
    emu->x = state;
    emu->drive_stage = NULL;
    emu->drive_ops = NULL;
    emu->cfg = *cfg;
    emu->output_on = 1;
    emu->pending = 0u;
    emu->counts.tx_dropped = 0u;
    emu->counts.overruns = 0u;
    emu->counts.saturations = 0u;
    emu->counts.watchdog_trips = 0u;
    emu->counts.steps = 0u;
    emu->counts.faults_started = 0u;
    emu->counts.overspeed_trips = 0u;
    emu->scenario = NULL;
    emu->staged = 0;
    emu->status_faults = 0u;
    for (i = 0; i < (int)sp_rx_count; ++i) {
        emu->counts.rx[i] = 0u;
    }
    for (i = 0; i < SP_NY(SP_MAX_MASSES); ++i) {
        emu->y[i] = (sp_real_t)0;
        emu->y_true[i] = (sp_real_t)0;
    }
    emu_native_prepare(emu);
    if (cfg->profile == sp_profile_udbc) {
        emu_udbc_clear_counts(emu);
    }
    sp_emu_reset(emu);
    return SP_OK;
}

void sp_emu_reset(sp_emu_t *emu)
{
    int i;

    sp_state_zero(emu->plant, emu->x);
    for (i = 0; i < SP_NU(SP_MAX_MASSES) + 2 * SP_MAX_MASSES; ++i) {
        emu->u[i] = (sp_real_t)0;
    }
    emu->step = 0u;
    emu->n_replies = 0u;
    if (emu->drive_stage != NULL) {
        emu->drive_ops->reset(emu->drive_stage);
    }
    switch (emu->cfg.profile) {
    case sp_profile_native: emu_native_reset(emu); break;
    case sp_profile_odrive: emu_odrive_reset(emu); break;
    case sp_profile_cia402: emu_cia402_reset(emu); break;
    case sp_profile_udbc: emu_udbc_reset(emu); break;
    case sp_profile_count: break;
    }
}

sp_rx_t sp_emu_receive(sp_emu_t *emu, const sp_can_frame_t *frame)
{
    sp_rx_t r = sp_rx_unknown_id;

    /* The native profile first, as in sp_emu_step. */
    if (emu->cfg.profile == sp_profile_native) {
        r = emu_native_receive(emu, frame);
    } else {
        switch (emu->cfg.profile) {
        case sp_profile_native: r = emu_native_receive(emu, frame); break;
        case sp_profile_odrive: r = emu_odrive_receive(emu, frame); break;
        case sp_profile_cia402: r = emu_cia402_receive(emu, frame); break;
        case sp_profile_udbc: r = emu_udbc_receive(emu, frame); break;
        case sp_profile_count: break;
        }
    }
    emu_add_saturating(&emu->counts.rx[r], 1u);
    if (sp_emu_rx_rejected(r)) {
        emu->pending |= SP_EMU_ST_REJECTED;
    }
    return r;
}

size_t sp_emu_take_replies(sp_emu_t *emu, sp_can_frame_t *out, size_t out_len)
{
    size_t taken = emu->n_replies < out_len ? emu->n_replies : out_len;
    size_t i;

    for (i = 0; i < taken; ++i) {
        out[i] = emu->replies[i];
    }
    for (i = taken; i < emu->n_replies; ++i) {
        emu->replies[i - taken] = emu->replies[i];
    }
    emu->n_replies -= taken;
    return taken;
}

/* The profile's hooks around the plant step. The native profile is tested first: its
 * per-step path then pays a compare and a call for each, not a jump table's dispatch. */
static void before_step(sp_emu_t *emu)
{
    if (emu->cfg.profile == sp_profile_native) {
        emu_native_before_step(emu);
        return;
    }
    switch (emu->cfg.profile) {
    case sp_profile_native: emu_native_before_step(emu); break;
    case sp_profile_odrive: emu_odrive_before_step(emu); break;
    case sp_profile_cia402: emu_cia402_before_step(emu); break;
    case sp_profile_udbc: emu_udbc_before_step(emu); break;
    case sp_profile_count: break;
    }
}

size_t emu_profile_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t out_len)
{
    if (emu->cfg.profile == sp_profile_native) {
        return emu_native_after_step(emu, k, out, out_len);
    }
    switch (emu->cfg.profile) {
    case sp_profile_native: return emu_native_after_step(emu, k, out, out_len);
    case sp_profile_odrive: return emu_odrive_after_step(emu, k, out, out_len);
    case sp_profile_cia402: return emu_cia402_after_step(emu, k, out, out_len);
    case sp_profile_udbc: return emu_udbc_after_step(emu, k, out, out_len);
    case sp_profile_count: break;
    }
    return 0u;
}

/* The step with a drive or a scenario attached: their stages around the plant step. */
static size_t step_staged(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t out_len)
{
    const sp_real_t *u = emu->u;
    sp_real_t *y = emu->y;
    if (emu->scenario != NULL) {
        u = emu_faults_input(emu);
    }
    if (emu->drive_stage != NULL) {
        u = emu->drive_ops->before_step(emu->drive_stage, emu->x, u);
        y = emu->y_true;
    }
    if (emu->nl == NULL) {
        sp_step(emu->plant, emu->x, u, y);
    } else {
        emu_add_saturating(&emu->nl_capped,
                           emu->nl_step(emu->nl, emu->x, u, y) == SP_NL_CAPPED ? 1u : 0u);
    }
    if (emu->drive_stage != NULL) {
        emu->drive_ops->after_step(emu->drive_stage, emu->y_true, emu->y);
    }
    emu->step = k + 1u;
    emu_add_saturating(&emu->counts.steps, 1u);
    if (emu->scenario != NULL) {
        return emu_faults_after_step(emu, k, out, out_len);
    }
    return emu_profile_after_step(emu, k, out, out_len);
}

size_t sp_emu_step(sp_emu_t *emu, sp_can_frame_t *out, size_t out_len)
{
    const uint32_t k = emu->step;
    before_step(emu);
    /* Without drive, scenario or nonlinear elements (a firmware's usual case) one test
     * leads to the plain step. */
    if (emu->staged) {
        return step_staged(emu, k, out, out_len);
    }
    sp_step(emu->plant, emu->x, emu->u, emu->y);
    emu->step = k + 1u;
    emu_add_saturating(&emu->counts.steps, 1u);
    return emu_profile_after_step(emu, k, out, out_len);
}

void sp_emu_overrun(sp_emu_t *emu, uint32_t missed)
{
    if (missed > 0u) {
        emu_add_saturating(&emu->counts.overruns, missed);
        emu->pending |= SP_EMU_ST_OVERRUN;
    }
}

void sp_emu_tx_dropped(sp_emu_t *emu, uint32_t dropped)
{
    if (dropped > 0u) {
        emu_add_saturating(&emu->counts.tx_dropped, dropped);
        emu->pending |= SP_EMU_ST_TX_DROPPED;
    }
}
