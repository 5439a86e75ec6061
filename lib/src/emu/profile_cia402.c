/* The CiA 402 drive on the CANopen slave: the power state machine (CiA 402, 6.1), the
 * torque modes profile torque (4, ramped by 0x6087) and cyclic synchronous torque (10,
 * plus the offset 0x60B2), the monitors that notice a silent master, and the slave's
 * entry points for the emulator. Torque reaches the plant only in OPERATION ENABLED. */
#include <math.h>

#include "canopen.h"
#include "emu_internal.h"

/* Controlword bits (CiA 402, 6.2.1); quick stop is active low. */
#define CW_SWITCH_ON 0x01u
#define CW_ENABLE_VOLTAGE 0x02u
#define CW_QUICK_STOP 0x04u
#define CW_ENABLE_OPERATION 0x08u
#define CW_FAULT_RESET 0x80u
#define CW_COMMAND (CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP | CW_ENABLE_OPERATION)

/* Statusword bits (CiA 402, 6.2.2). FOLLOWING is bit 12 in cyclic synchronous torque:
 * the drive follows the target. */
#define SW_READY 0x0001u
#define SW_SWITCHED_ON 0x0002u
#define SW_OPERATION_ENABLED 0x0004u
#define SW_FAULT 0x0008u
#define SW_VOLTAGE_ENABLED 0x0010u
#define SW_QUICK_STOP 0x0020u
#define SW_SWITCH_ON_DISABLED 0x0040u
#define SW_WARNING 0x0080u
#define SW_REMOTE 0x0200u
#define SW_TARGET_REACHED 0x0400u
#define SW_INTERNAL_LIMIT 0x0800u
#define SW_FOLLOWING 0x1000u

/* Quick stop option codes (0x605A) from 5 on stay in QUICK STOP ACTIVE when done. */
#define QS_OPTION_STAY 5
/* Torques in permille of the rated torque: the default maximum (0x6072) is all of it. */
#define PERMILLE_FULL 1000u
#define RATED_PER_PERMILLE 1e-3
/* The step of the plant that sp_cia402_default powers on with; it reads no time. */
#define DEFAULT_READ_STEP_S 1e-3

void co_drive_reset(sp_cia402_t *d)
{
    int i;

    /* NOT READY TO SWITCH ON passes at once: a virtual drive needs no self-test. */
    d->state = (uint8_t)sp_cia402_switch_on_disabled;
    d->controlword = 0u;
    d->reset_bit = 0u;
    d->mode = 0;
    d->target_permille = 0;
    d->offset_permille = 0;
    d->max_permille = PERMILLE_FULL;
    d->slope_permille_s = 0u;
    d->abort_option = 1;
    d->quick_stop_option = 2;
    d->error_code = 0u;
    d->demand_permille = 0.0;
    d->limited = 0u;
    for (i = 0; i < SP_MAX_MASSES; ++i) {
        d->load_nm[i] = 0.0f;
    }
}

void co_drive_control(sp_cia402_t *d)
{
    unsigned cw = d->controlword;
    uint8_t reset = (uint8_t)((cw & CW_FAULT_RESET) != 0u);
    int rising = reset && !d->reset_bit;
    int disable_voltage = (cw & CW_ENABLE_VOLTAGE) == 0u;
    int quick_stop = (cw & (CW_ENABLE_VOLTAGE | CW_QUICK_STOP)) == CW_ENABLE_VOLTAGE;
    int shutdown = (cw & (CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP)) ==
                   (CW_ENABLE_VOLTAGE | CW_QUICK_STOP);
    int switch_on = (cw & CW_COMMAND) == (CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP);
    int enable = (cw & CW_COMMAND) == CW_COMMAND;
    sp_cia402_state_t s = (sp_cia402_state_t)d->state;
    sp_cia402_state_t next = s;

    d->reset_bit = reset;
    switch (s) {
    case sp_cia402_fault:
        if (rising) {
            next = sp_cia402_switch_on_disabled;
            d->error_code = 0u;
            d->error_register = 0u;
            co_emcy(d, CO_EMCY_RESET);
        }
        break;
    case sp_cia402_switch_on_disabled:
        if (shutdown) {
            next = sp_cia402_ready_to_switch_on;
        }
        break;
    case sp_cia402_ready_to_switch_on:
        if (disable_voltage || quick_stop) {
            next = sp_cia402_switch_on_disabled;
        } else if (switch_on) {
            next = sp_cia402_switched_on;
        } else if (enable) {
            next = sp_cia402_operation_enabled;
        }
        break;
    case sp_cia402_switched_on:
        if (disable_voltage || quick_stop) {
            next = sp_cia402_switch_on_disabled;
        } else if (shutdown) {
            next = sp_cia402_ready_to_switch_on;
        } else if (enable) {
            next = sp_cia402_operation_enabled;
        }
        break;
    case sp_cia402_operation_enabled:
        if (disable_voltage) {
            next = sp_cia402_switch_on_disabled;
        } else if (quick_stop) {
            next = sp_cia402_quick_stop_active;
        } else if (shutdown) {
            next = sp_cia402_ready_to_switch_on;
        } else if (switch_on) {
            next = sp_cia402_switched_on;
        }
        break;
    case sp_cia402_quick_stop_active:
        if (disable_voltage) {
            next = sp_cia402_switch_on_disabled;
        } else if (enable && d->quick_stop_option >= QS_OPTION_STAY) {
            next = sp_cia402_operation_enabled;
        }
        break;
    case sp_cia402_not_ready:
    case sp_cia402_fault_reaction_active: break;
    }
    if (next == sp_cia402_operation_enabled && s != sp_cia402_operation_enabled) {
        d->demand_permille = 0.0;
    }
    d->state = (uint8_t)next;
}

uint16_t co_statusword(const sp_cia402_t *d)
{
    const unsigned on = SW_READY | SW_SWITCHED_ON | SW_VOLTAGE_ENABLED;
    unsigned sw = SW_REMOTE;

    switch ((sp_cia402_state_t)d->state) {
    case sp_cia402_not_ready: sw = 0x0000u; break;
    case sp_cia402_switch_on_disabled: sw |= SW_SWITCH_ON_DISABLED; break;
    case sp_cia402_ready_to_switch_on: sw |= SW_READY | SW_VOLTAGE_ENABLED | SW_QUICK_STOP; break;
    case sp_cia402_switched_on: sw |= on | SW_QUICK_STOP; break;
    case sp_cia402_operation_enabled: sw |= on | SW_OPERATION_ENABLED | SW_QUICK_STOP; break;
    case sp_cia402_quick_stop_active: sw |= on | SW_OPERATION_ENABLED; break;
    case sp_cia402_fault_reaction_active: sw |= on | SW_OPERATION_ENABLED | SW_FAULT; break;
    case sp_cia402_fault: sw |= SW_FAULT; break;
    }
    if (d->error_register != 0u && d->state != (uint8_t)sp_cia402_fault) {
        sw |= SW_WARNING;
    }
    if (d->state == (uint8_t)sp_cia402_operation_enabled) {
        if (d->mode == CO_MODE_CYCLIC_TORQUE) {
            sw |= SW_FOLLOWING;
        } else if (d->mode == CO_MODE_PROFILE_TORQUE &&
                   fabs(d->demand_permille - (double)d->target_permille) < 0.5) {
            sw |= SW_TARGET_REACHED;
        }
    }
    if (d->limited) {
        sw |= SW_INTERNAL_LIMIT;
    }
    return (uint16_t)sw;
}

void co_power_on(sp_cia402_t *d, const sp_cia402_config_t *cfg, unsigned node_id,
                 const sp_plant_t *plant)
{
    int i;

    d->cfg = *cfg;
    d->node_id = (uint8_t)node_id;
    d->n_masses = plant->n_masses;
    d->step_s = plant->step_s;
    d->tx_len = 0u;
    for (i = 0; i < SP_MAX_MASSES; ++i) {
        d->turns[i] = 0;
        d->fraction[i] = 0.0;
    }
    for (i = 0; i < (int)sp_co_rx_count; ++i) {
        d->counts.rx[i] = 0u;
    }
    d->counts.sdo_aborts = 0u;
    d->counts.rpdo_rejected = 0u;
    d->counts.emcy = 0u;
    d->counts.tx_dropped = 0u;
    co_reset_app(d);
}

uint32_t sp_cia402_default(const sp_cia402_config_t *cfg, unsigned node_id, int n_masses,
                           uint16_t index, uint8_t sub, uint8_t *buf, size_t *len)
{
    sp_cia402_t d;
    sp_plant_t plant = {0};

    /* Only the mass count and a step are read at power-on; the step only turns times
     * into step counts, which no entry shows. */
    plant.n_masses = n_masses;
    plant.step_s = DEFAULT_READ_STEP_S;
    co_power_on(&d, cfg, node_id, &plant);
    return co_read(&d, NULL, index, sub, buf, len);
}

static sp_co_rx_t classify(sp_cia402_t *d, const co_io_t *io, const sp_can_frame_t *f,
                           uint8_t *answer, int *answered)
{
    uint32_t id = f->id;
    int k;

    *answered = 0;
    if ((f->flags & (SP_CAN_REMOTE | SP_CAN_EXTENDED | SP_CAN_FD)) != 0u) {
        return sp_co_rx_frame_kind;
    }
    if (id == 0u) {
        return co_nmt_receive(d, f);
    }
    if (d->nmt == (uint8_t)sp_co_nmt_initialising) {
        return sp_co_rx_bad_state;
    }
    if (id == (d->sync_cob & EMU_ID_STD_MAX)) {
        return co_sync_receive(d, f);
    }
    if (id == CO_FC_SDO_RX + d->node_id) {
        if (f->len != SP_CO_FRAME_LEN) {
            return sp_co_rx_wrong_length;
        }
        if (d->nmt == (uint8_t)sp_co_nmt_stopped) {
            return sp_co_rx_bad_state;
        }
        *answered = co_sdo_receive(d, io, f->data, answer);
        return sp_co_rx_sdo;
    }
    for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
        const sp_co_pdo_t *p = &d->rpdo[k];
        if ((p->cob_id & CO_COB_INVALID) == 0u && id == (p->cob_id & EMU_ID_STD_MAX)) {
            return co_pdo_receive(d, k, f);
        }
    }
    if (d->hb_limit > 0u &&
        id == CO_FC_HEARTBEAT + ((d->hb_consumer >> CO_HB_NODE_SHIFT) & CO_NODE_ID_MASK)) {
        return co_heartbeat_receive(d, f);
    }
    return sp_co_rx_unknown_id;
}

sp_co_rx_t co_receive(sp_cia402_t *d, const co_io_t *io, const sp_can_frame_t *f,
                      sp_can_frame_t *out, size_t out_len, size_t *n_out)
{
    uint8_t answer[SP_CO_FRAME_LEN];
    int answered = 0;
    size_t at = 0u;
    sp_co_rx_t r = classify(d, io, f, answer, &answered);
    size_t i;

    co_add(&d->counts.rx[r], 1u);
    if (answered) {
        if (at < out_len) {
            out[at].id = CO_FC_SDO_TX + d->node_id;
            out[at].flags = 0u;
            out[at].len = SP_CO_FRAME_LEN;
            for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
                out[at].data[i] = i < SP_CO_FRAME_LEN ? answer[i] : 0u;
            }
            ++at;
        } else {
            co_add(&d->counts.tx_dropped, 1u);
        }
    }
    *n_out = co_flush(d, out, at, out_len);
    return r;
}

static int expired(uint32_t *age, uint32_t limit)
{
    if (*age < UINT32_MAX) {
        *age += 1u;
    }
    return *age >= limit;
}

static void monitor(sp_cia402_t *d)
{
    int operational = d->nmt == (uint8_t)sp_co_nmt_operational;
    int k;

    if (operational && d->sync_limit > 0u && d->sync_seen && expired(&d->sync_age, d->sync_limit)) {
        d->sync_seen = 0u;
        co_comm_loss(d, CO_EMCY_SYNC);
    }
    for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
        sp_co_pdo_t *p = &d->rpdo[k];
        if (operational && p->event_ms > 0u && p->seen &&
            expired(&p->age, co_steps(d, CO_S_PER_MS * (double)p->event_ms))) {
            p->seen = 0u;
            co_comm_loss(d, CO_EMCY_RPDO_TIMEOUT);
        }
    }
    if (d->hb_limit > 0u && d->hb_seen && expired(&d->hb_age, d->hb_limit)) {
        d->hb_seen = 0u;
        co_comm_loss(d, CO_EMCY_HEARTBEAT);
    }
}

static double clamp(double v, double limit, uint8_t *limited)
{
    if (v > limit) {
        *limited = 1u;
        return limit;
    }
    if (v < -limit) {
        *limited = 1u;
        return -limit;
    }
    return v;
}

double co_before_step(sp_cia402_t *d)
{
    double limit = (double)d->max_permille;
    double goal;

    monitor(d);
    d->limited = 0u;
    if (d->state != (uint8_t)sp_cia402_operation_enabled ||
        (d->mode != CO_MODE_PROFILE_TORQUE && d->mode != CO_MODE_CYCLIC_TORQUE)) {
        d->demand_permille = 0.0;
        /* Torque is already off, so the stop the quick stop option asks for is done. */
        if (d->state == (uint8_t)sp_cia402_quick_stop_active &&
            d->quick_stop_option < QS_OPTION_STAY) {
            d->state = (uint8_t)sp_cia402_switch_on_disabled;
        }
        return 0.0;
    }
    if (d->mode == CO_MODE_CYCLIC_TORQUE) {
        goal = (double)d->target_permille + (double)d->offset_permille;
        d->demand_permille = clamp(goal, limit, &d->limited);
    } else {
        double step = (double)d->slope_permille_s * d->step_s;
        goal = clamp((double)d->target_permille, limit, &d->limited);
        if (d->slope_permille_s == 0u || fabs(goal - d->demand_permille) <= step) {
            d->demand_permille = goal;
        } else {
            d->demand_permille += goal > d->demand_permille ? step : -step;
        }
    }
    return d->demand_permille * RATED_PER_PERMILLE * d->cfg.rated_torque_nm;
}

size_t co_after_step(sp_cia402_t *d, const co_io_t *io, uint32_t k, sp_can_frame_t *out,
                     size_t out_len)
{
    size_t at = co_flush(d, out, 0u, out_len);

    if (d->hb_period > 0u && k % d->hb_period == 0u) {
        if (at < out_len) {
            size_t i;
            out[at].id = CO_FC_HEARTBEAT + d->node_id;
            out[at].flags = 0u;
            out[at].len = 1u;
            for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
                out[at].data[i] = 0u;
            }
            out[at].data[0] = d->nmt;
            ++at;
        } else {
            co_add(&d->counts.tx_dropped, 1u);
        }
    }
    return co_pdo_step(d, io, k, out, at, out_len);
}

/* ------------------------------------------------ the profile inside sp_emu_t ---- */

static void view(const sp_emu_t *emu, co_io_t *io)
{
    io->plant = emu->plant;
    io->y = emu->y;
    io->step = emu->step - 1u;
    io->turns = emu->drive.cia402.turns;
    io->fraction = emu->drive.cia402.fraction;
}

void emu_cia402_config_default(sp_cia402_config_t *cfg)
{
    sp_cia402_config_default(cfg);
}

int emu_cia402_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    sp_cia402_param_t param;

    if (co_check(&cfg->cia402, cfg->node_id, plant, &param) == 0) {
        return SP_OK;
    }
    switch (param) {
    case sp_cia402_param_node_id: *key = sp_emu_key_node_id; break;
    case sp_cia402_param_rated_torque: *key = sp_emu_key_rated_torque; break;
    case sp_cia402_param_increments_per_rev: *key = sp_emu_key_increments_per_rev; break;
    case sp_cia402_param_none:
    case sp_cia402_param_plant:
    case sp_cia402_param_count: *key = sp_emu_key_plant; return SP_ERR_COUNT;
    }
    return SP_ERR_ARGUMENT;
}

void emu_cia402_reset(sp_emu_t *emu)
{
    co_power_on(&emu->drive.cia402, &emu->cfg.cia402, emu->cfg.node_id, emu->plant);
}

sp_rx_t emu_cia402_receive(sp_emu_t *emu, const sp_can_frame_t *f)
{
    sp_can_frame_t out[SP_CIA402_REPLY_FRAMES];
    size_t n = 0u;
    size_t i;
    co_io_t io;
    sp_co_rx_t r;

    view(emu, &io);
    r = co_receive(&emu->drive.cia402, &io, f, out, SP_CIA402_REPLY_FRAMES, &n);
    for (i = 0; i < n; ++i) {
        emu_queue_reply(emu, &out[i]);
    }
    switch (r) {
    case sp_co_rx_sync: return sp_rx_trigger;
    case sp_co_rx_sdo: return n > 0u ? sp_rx_request : sp_rx_command;
    case sp_co_rx_nmt:
    case sp_co_rx_rpdo:
    case sp_co_rx_heartbeat: return sp_rx_command;
    case sp_co_rx_unknown_id: return sp_rx_unknown_id;
    case sp_co_rx_wrong_length:
    case sp_co_rx_frame_kind: return sp_rx_wrong_length;
    case sp_co_rx_bad_state: return sp_rx_bad_state;
    case sp_co_rx_bad_command:
    case sp_co_rx_count: break;
    }
    return sp_rx_bad_command;
}

void emu_cia402_before_step(sp_emu_t *emu)
{
    sp_cia402_t *d = &emu->drive.cia402;
    int i;
    double drive_nm = co_before_step(&emu->drive.cia402);

    emu->u[SP_U_TORQUE(1)] = (sp_real_t)(drive_nm + (double)d->load_nm[0]);
    for (i = 2; i <= emu->plant->n_masses; ++i) {
        emu->u[SP_U_TORQUE(i)] = (sp_real_t)d->load_nm[i - 1];
    }
    /* Positions belong to the instant of the step's outputs y[k], which the state holds
     * only before the step. A plant without angles (or a diverged one) reads 0. */
    for (i = 1; i <= emu->plant->n_masses; ++i) {
        if (sp_plant_angle(emu->plant, emu->x, i, &d->turns[i - 1], &d->fraction[i - 1]) !=
            SP_OK) {
            d->turns[i - 1] = 0;
            d->fraction[i - 1] = 0.0;
        }
    }
}

size_t emu_cia402_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    co_io_t io;

    view(emu, &io);
    io.step = k;
    return co_after_step(&emu->drive.cia402, &io, k, out, n);
}

static size_t add_id(emu_id_range_t *out, size_t count, size_t max, uint32_t id,
                     sp_emu_key_t key)
{
    if (count < max) {
        out[count].first = id;
        out[count].count = 1u;
        out[count].extended = 0;
        out[count].key = key;
        ++count;
    }
    return count;
}

/* The predefined connection set of the node at power-on (CiA 301 7.3.5): NMT and SYNC,
 * which belong to the profile, then the node's EMCY, PDOs, SDO pair and heartbeat. A
 * master remapping a COB-ID by SDO later is its own business. */
size_t emu_cia402_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    const uint32_t node = (uint32_t)cfg->node_id;
    size_t count = 0u;
    uint32_t k;

    (void)n;
    count = add_id(out, count, max, 0x000u, sp_emu_key_profile);
    count = add_id(out, count, max, CO_COB_SYNC, sp_emu_key_profile);
    count = add_id(out, count, max, CO_FC_EMCY + node, sp_emu_key_node_id);
    for (k = 0u; k < (uint32_t)SP_CO_PDO_COUNT; ++k) {
        count = add_id(out, count, max, CO_FC_TPDO1 + CO_FC_PDO_STEP * k + node,
                       sp_emu_key_node_id);
        count = add_id(out, count, max, CO_FC_RPDO1 + CO_FC_PDO_STEP * k + node,
                       sp_emu_key_node_id);
    }
    count = add_id(out, count, max, CO_FC_SDO_TX + node, sp_emu_key_node_id);
    count = add_id(out, count, max, CO_FC_SDO_RX + node, sp_emu_key_node_id);
    return add_id(out, count, max, CO_FC_HEARTBEAT + node, sp_emu_key_node_id);
}
