/* The native profile: command hold, counters, watchdog and the frames of an output step
 * (lib/src/emu/PROTOCOL.md, native profile). */
#include <math.h>

#include "emu_internal.h"

/* Mass numbers that fit the identifier block: CMD_TORQUE_<i> uses offsets 0x00..0x3F and
 * every output kind has 32 two-mass slots. */
#define EMU_BLOCK_MASSES 64
/* Counter slot of CMD_W0, after those of the torques. */
#define W0_SLOT SP_MAX_MASSES
/* Fields of the native frames (PROTOCOL.md, "Messages"): a command's COUNTER follows its
 * float32 value; STATUS holds STEP, then the flags and the 16-bit OVERRUNS. */
#define CMD_COUNTER_AT 4
#define STATUS_FLAGS_AT 4
#define STATUS_OVERRUNS_AT 5
#define STATUS_FAULTS_AT 7
/* A counter difference of half the 8-bit counter's range or more is an older frame. */
#define COUNTER_STALE 128u

static uint8_t clamp_u8(uint32_t v)
{
    return (uint8_t)(v > UINT8_MAX ? UINT8_MAX : v);
}

uint32_t sp_emu_id(const sp_emu_config_t *cfg, unsigned offset)
{
    return cfg->base_id + (uint32_t)offset;
}

static int kinds_selected(const sp_emu_config_t *cfg)
{
    int kinds = 0;
    int k;

    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        kinds += sp_emu_out_selected(cfg, (sp_emu_out_t)k);
    }
    return kinds;
}

int sp_emu_all_values(const sp_emu_config_t *cfg, int n_masses)
{
    return n_masses * kinds_selected(cfg);
}

size_t sp_emu_frames_per_output(const sp_emu_config_t *cfg, int n_masses)
{
    size_t slots = ((size_t)n_masses + 1u) / 2u;
    size_t kinds = (size_t)kinds_selected(cfg);

    if (cfg->fd) {
        return (kinds > 0u ? 1u : 0u) + 2u;
    }
    return kinds * slots + 2u;
}

static int positive_finite(double v)
{
    return isfinite(v) && v > 0.0;
}

static int fail(sp_emu_key_t *key, sp_emu_key_t which, int status)
{
    *key = which;
    return status;
}

int emu_native_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    int n = plant->n_masses;
    uint32_t id_max = cfg->extended ? EMU_ID_EXT_MAX : EMU_ID_STD_MAX;
    double limit_steps;
    int k;

    if (n > EMU_BLOCK_MASSES) {
        return fail(key, sp_emu_key_plant, SP_ERR_COUNT);
    }
    if (cfg->base_id > id_max - (SP_EMU_ID_SPAN - 1u)) {
        return fail(key, sp_emu_key_base_id, SP_ERR_ARGUMENT);
    }
    if (cfg->fd && sp_emu_all_values(cfg, n) > SP_EMU_ALL_MAX_VALUES) {
        return fail(key, sp_emu_key_outputs, SP_ERR_ARGUMENT);
    }
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        if (sp_emu_out_selected(cfg, (sp_emu_out_t)k) &&
            sp_emu_out_kind((sp_emu_out_t)k)->needs_angles && !plant->angles) {
            return fail(key, sp_emu_key_outputs, SP_ERR_ARGUMENT);
        }
    }
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        if (!positive_finite(sp_emu_out_factor(cfg, (sp_emu_out_t)k))) {
            return fail(key, sp_emu_out_kind((sp_emu_out_t)k)->factor_key_id, SP_ERR_ARGUMENT);
        }
    }
    if (!positive_finite(cfg->torque_limit_nm)) {
        return fail(key, sp_emu_key_torque_limit, SP_ERR_ARGUMENT);
    }
    if (!positive_finite(cfg->w0_limit_rad_s)) {
        return fail(key, sp_emu_key_w0_limit, SP_ERR_ARGUMENT);
    }
    if (!isfinite(cfg->watchdog_timeout_s) || cfg->watchdog_timeout_s < 0.0) {
        return fail(key, sp_emu_key_watchdog_timeout, SP_ERR_ARGUMENT);
    }
    limit_steps = ceil(cfg->watchdog_timeout_s / plant->step_s);
    if (!(limit_steps < (double)UINT32_MAX)) {
        return fail(key, sp_emu_key_watchdog_timeout, SP_ERR_ARGUMENT);
    }
    if (!isfinite(cfg->watchdog_torque_nm) ||
        fabs(cfg->watchdog_torque_nm) > cfg->torque_limit_nm) {
        return fail(key, sp_emu_key_watchdog_torque, SP_ERR_ARGUMENT);
    }
    if (!isfinite(cfg->overspeed_limit_rad_s) || cfg->overspeed_limit_rad_s < 0.0) {
        return fail(key, sp_emu_key_overspeed_limit, SP_ERR_ARGUMENT);
    }
    return SP_OK;
}

static size_t add_range(emu_id_range_t *out, size_t count, size_t max,
                        const sp_emu_config_t *cfg, unsigned offset, uint32_t n_ids,
                        sp_emu_key_t key)
{
    if (count < max && n_ids > 0u) {
        out[count].first = cfg->base_id + (uint32_t)offset;
        out[count].count = n_ids;
        out[count].extended = cfg->extended != 0;
        out[count].key = key;
        ++count;
    }
    return count;
}

size_t emu_native_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    const sp_emu_message_t *m;
    size_t count = 0u;
    int i;

    for (i = 0; (m = sp_emu_message(i)) != NULL; ++i) {
        count = add_range(out, count, max, cfg, m->offset, m->per_mass ? (uint32_t)n : 1u,
                          m->per_mass ? sp_emu_key_plant : sp_emu_key_base_id);
    }
    if (cfg->fd) {
        return add_range(out, count, max, cfg, SP_EMU_OFS_ALL,
                         sp_emu_all_values(cfg, n) > 0 ? 1u : 0u, sp_emu_key_outputs);
    }
    for (i = 0; i < (int)sp_emu_out_count; ++i) {
        if (sp_emu_out_selected(cfg, (sp_emu_out_t)i)) {
            count = add_range(out, count, max, cfg, sp_emu_out_kind((sp_emu_out_t)i)->offset,
                              (uint32_t)(n + 1) / 2u, sp_emu_key_outputs);
        }
    }
    return count;
}

void emu_native_prepare(sp_emu_t *emu)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    int k;

    emu->n_out = 0u;
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        sp_can_scale_init(&emu->out_scale[k], sp_emu_out_factor(cfg, (sp_emu_out_t)k));
        if (sp_emu_out_selected(cfg, (sp_emu_out_t)k)) {
            emu->out_order[emu->n_out++] = (uint8_t)k;
        }
    }
    emu->frame_flags = (uint8_t)((cfg->extended ? SP_CAN_EXTENDED : 0u) |
                                 (cfg->fd ? (SP_CAN_FD | SP_CAN_BRS) : 0u));
    emu->torque_limit_bits = sp_can_f32_limit(cfg->torque_limit_nm);
    emu->w0_limit_bits = sp_can_f32_limit(cfg->w0_limit_rad_s);
    emu->watchdog_torque = (sp_real_t)cfg->watchdog_torque_nm;
    emu->overspeed_limit = (sp_real_t)cfg->overspeed_limit_rad_s;
    emu->overspeed_on = cfg->overspeed_limit_rad_s > 0.0 ? 1u : 0u;
    /* A timeout is valid for whole steps: a command is honoured for at least the
     * configured time, never less (the check keeps this below 2^32). */
    emu->watchdog_limit = (uint32_t)ceil(cfg->watchdog_timeout_s / emu->plant->step_s);
}

void emu_native_reset(sp_emu_t *emu)
{
    int i;

    for (i = 0; i <= SP_MAX_MASSES; ++i) {
        emu->synced[i] = 0u;
        emu->last_counter[i] = 0u;
    }
    emu->tripped = emu->watchdog_limit > 0u;
    if (emu->tripped) {
        emu->u[SP_U_TORQUE(1)] = emu->watchdog_torque;
    }
    emu->watchdog_age = 0u;
    emu->overspeed = 0;
}

sp_rx_t emu_native_receive(sp_emu_t *emu, const sp_can_frame_t *frame)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    int n = emu->plant->n_masses;
    int extended = (frame->flags & SP_CAN_EXTENDED) != 0u;
    uint32_t offset;
    uint32_t bits;
    uint32_t limit_bits;
    int slot;
    sp_real_t value;
    uint8_t counter;

    if (extended != (cfg->extended != 0) || frame->id < cfg->base_id ||
        frame->id - cfg->base_id >= SP_EMU_ID_SPAN) {
        return sp_rx_unknown_id;
    }
    offset = frame->id - cfg->base_id;
    if (offset < (uint32_t)n) {
        slot = (int)offset;
        limit_bits = emu->torque_limit_bits;
    } else if (offset == SP_EMU_OFS_W0) {
        slot = W0_SLOT;
        limit_bits = emu->w0_limit_bits;
    } else if (offset == SP_EMU_OFS_CONTROL) {
        slot = -1;
        limit_bits = 0u;
    } else {
        return sp_rx_unknown_id;
    }
    if ((frame->flags & SP_CAN_REMOTE) != 0u || ((frame->flags & SP_CAN_FD) != 0u && !cfg->fd) ||
        frame->len != SP_EMU_FRAME_LEN) {
        return sp_rx_wrong_length;
    }

    if (slot < 0) {
        emu->output_on = (frame->data[0] & SP_EMU_CTRL_OUTPUT) != 0u;
        if ((frame->data[0] & SP_EMU_CTRL_RESET) != 0u) {
            sp_emu_reset(emu);
        }
        return sp_rx_control;
    }

    /* The limits were turned into binary32 bounds at init: comparing the pattern is
     * exactly fabs(value) > limit, without double arithmetic. */
    bits = emu_get_u32(frame->data);
    if (emu_f32_real(bits, &value) != SP_OK) {
        return sp_rx_not_finite;
    }
    if (emu_f32_exceeds(bits, limit_bits)) {
        return sp_rx_out_of_range;
    }
    counter = frame->data[CMD_COUNTER_AT];
    if (emu->synced[slot]) {
        uint8_t d = (uint8_t)(counter - emu->last_counter[slot]);
        if (d == 0u) {
            return sp_rx_counter_repeat;
        }
        if (d >= COUNTER_STALE) {
            return sp_rx_counter_stale;
        }
    }
    emu->synced[slot] = 1u;
    emu->last_counter[slot] = counter;

    if (slot == W0_SLOT) {
        emu->u[SP_U_W0(n)] = value;
        return sp_rx_command;
    }
    emu->u[slot] = value;
    if (slot == 0) {
        emu->tripped = 0;
        emu->watchdog_age = 0u;
        return sp_rx_motor;
    }
    return sp_rx_command;
}

/* The fault reaction to overspeed: the drive's own speed measurement (the plant's true
 * w_1, not the sensor the controller sees) above the limit holds the motor torque at the
 * watchdog value for the step, as a trip does; the next CMD_TORQUE_1 rearms it, and it
 * trips again while the speed stays beyond the limit. */
static void native_overspeed(sp_emu_t *emu)
{
    sp_real_t w = emu->x[0];
    int over = w > emu->overspeed_limit || w < -emu->overspeed_limit;

    if (over) {
        if (!emu->overspeed) {
            emu_add_saturating(&emu->counts.overspeed_trips, 1u);
        }
        emu->tripped = 1;
        emu->u[SP_U_TORQUE(1)] = emu->watchdog_torque;
        emu->synced[0] = 0u;
    }
    emu->overspeed = over;
}

void emu_native_before_step(sp_emu_t *emu)
{
    if (emu->watchdog_limit > 0u && !emu->tripped) {
        if (emu->watchdog_age >= emu->watchdog_limit) {
            emu->tripped = 1;
            emu->u[SP_U_TORQUE(1)] = emu->watchdog_torque;
            emu->synced[0] = 0u;
            emu_add_saturating(&emu->counts.watchdog_trips, 1u);
        } else {
            emu->watchdog_age += 1u;
        }
    }
    if (emu->overspeed_on) {
        native_overspeed(emu);
    }
}

size_t emu_native_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    if (k % (uint32_t)emu->cfg.output_every != 0u) {
        return 0u;
    }
    return sp_emu_encode(emu, emu->y, k, out, n);
}

static void note_saturated(sp_emu_t *emu, uint32_t saturated)
{
    if (saturated > 0u) {
        emu_add_saturating(&emu->counts.saturations, saturated);
        emu->pending |= SP_EMU_ST_SATURATED;
    }
}

/* Writes the raw values of one output kind as two-mass frames. */
static size_t put_pairs(sp_emu_t *emu, const sp_real_t *y, sp_emu_out_t kind,
                        sp_can_frame_t *out, size_t count, size_t out_len)
{
    const sp_emu_out_kind_t *row = sp_emu_out_kind(kind);
    int n = emu->plant->n_masses;
    const sp_real_t *v = y + row->y_block * n;
    const sp_can_scale_t *scale = &emu->out_scale[kind];
    uint32_t id = emu->cfg.base_id + (uint32_t)row->offset;
    uint32_t saturated = 0u;
    int i;

    /* The frame is written whole here (as emu_frame_start would): this is the loop of the
     * per-step path. */
    for (i = 0; i < n && count < out_len; i += 2) {
        sp_can_frame_t *f = &out[count++];
        f->id = id++;
        f->flags = emu->frame_flags;
        f->len = SP_EMU_FRAME_LEN;
        emu_put_u32(f->data, (uint32_t)sp_can_quantize_real(v[i], scale, &saturated));
        emu_put_u32(f->data + EMU_U32_BYTES,
                    i + 1 < n ? (uint32_t)sp_can_quantize_real(v[i + 1], scale, &saturated)
                              : 0u);
    }
    note_saturated(emu, saturated);
    return count;
}

/* OUT_ALL: the selected kinds' values in table order, mass 1 first within each. */
static size_t put_all(sp_emu_t *emu, const sp_real_t *y, sp_can_frame_t *out, size_t count,
                      size_t out_len)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    int n = emu->plant->n_masses;
    int values = sp_emu_all_values(cfg, n);
    uint32_t saturated = 0u;
    sp_can_frame_t *f;
    int k;
    int i;
    size_t at = 0u;

    if (values == 0 || count >= out_len) {
        return count;
    }
    f = &out[count++];
    emu_frame_start(cfg, SP_EMU_OFS_ALL, f);
    f->len = sp_can_fd_length((size_t)values * EMU_U32_BYTES);
    /* The padding up to the FD length goes out as zeros too. */
    for (at = SP_EMU_FRAME_LEN; at < f->len; ++at) {
        f->data[at] = 0u;
    }
    at = 0u;
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        const sp_real_t *v = y + sp_emu_out_kind((sp_emu_out_t)k)->y_block * n;
        const sp_can_scale_t *scale = &emu->out_scale[k];
        if (!sp_emu_out_selected(cfg, (sp_emu_out_t)k)) {
            continue;
        }
        for (i = 0; i < n; ++i) {
            sp_can_put_u32(f->data + at,
                           (uint32_t)sp_can_quantize_real(v[i], scale, &saturated));
            at += EMU_U32_BYTES;
        }
    }
    note_saturated(emu, saturated);
    return count;
}

size_t sp_emu_encode(sp_emu_t *emu, const sp_real_t *y, uint32_t step, sp_can_frame_t *out,
                     size_t out_len)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    const sp_emu_counts_t *c = &emu->counts;
    size_t count = 0u;
    unsigned flags;
    uint32_t overruns;
    sp_can_frame_t *f;
    unsigned k;

    if (emu->output_on) {
        if (cfg->fd) {
            count = put_all(emu, y, out, count, out_len);
        } else {
            for (k = 0; k < emu->n_out; ++k) {
                count = put_pairs(emu, y, (sp_emu_out_t)emu->out_order[k], out, count, out_len);
            }
        }
    }

    if (count < out_len) {
        f = &out[count++];
        emu_frame_start(cfg, SP_EMU_OFS_COUNTS, f);
        /* One saturating byte per count, in the order of PROTOCOL.md's table. */
        const uint32_t counts[SP_EMU_FRAME_LEN] = {
            c->rx[sp_rx_unknown_id],     c->rx[sp_rx_wrong_length],   c->rx[sp_rx_not_finite],
            c->rx[sp_rx_out_of_range],   c->rx[sp_rx_counter_repeat], c->rx[sp_rx_counter_stale],
            c->tx_dropped,               c->saturations};
        for (k = 0; k < SP_EMU_FRAME_LEN; ++k) {
            f->data[k] = clamp_u8(counts[k]);
        }
    }
    if (count < out_len) {
        f = &out[count++];
        emu_frame_start(cfg, SP_EMU_OFS_STATUS, f);
        flags = emu->pending | (emu->tripped ? SP_EMU_ST_WATCHDOG : 0u) |
                (emu->output_on ? SP_EMU_ST_OUTPUT : 0u) |
                (cfg->lockstep ? SP_EMU_ST_LOCKSTEP : 0u);
        overruns = c->overruns > UINT16_MAX ? UINT16_MAX : c->overruns;
        emu_put_u32(f->data, step);
        f->data[STATUS_FLAGS_AT] = (uint8_t)flags;
        f->data[STATUS_OVERRUNS_AT] = (uint8_t)(overruns & EMU_BYTE_MASK);
        f->data[STATUS_OVERRUNS_AT + 1] = (uint8_t)(overruns >> EMU_BYTE_BITS);
        f->data[STATUS_FAULTS_AT] = emu->status_faults;
        emu->pending = 0u;
    }
    return count;
}

