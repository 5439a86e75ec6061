/* The native profile: command hold, counters, watchdog and the frames of an output step
 * (lib/src/emu/PROTOCOL.md, native profile). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "emu_internal.h"

/* Mass numbers that fit the identifier block: CMD_TORQUE_<i> uses offsets 0x00..0x3F and
 * every output kind has 32 two-mass slots. */
#define EMU_BLOCK_MASSES 64
/* Counter slot of CMD_W0, after those of the torques. */
#define W0_SLOT SP_MAX_MASSES
/* Fields of the native frames (PROTOCOL.md, "Messages"): a command's COUNTER follows its
 * float32 value. */
#define CMD_COUNTER_AT 4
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

/* STATUS_COUNTS's bytes: one saturating byte per count, in the order of PROTOCOL.md's
 * table. They change only with an event that also sets a bit of pending (a rejection, a
 * dropped frame, a saturation), so the encoder refreshes them then, not every step. */
static void counts_refresh(sp_emu_t *emu)
{
    const sp_emu_counts_t *c = &emu->counts;
    const uint32_t counts[SP_EMU_FRAME_LEN] = {
        c->rx[sp_rx_unknown_id],     c->rx[sp_rx_wrong_length],   c->rx[sp_rx_not_finite],
        c->rx[sp_rx_out_of_range],   c->rx[sp_rx_counter_repeat], c->rx[sp_rx_counter_stale],
        c->tx_dropped,               c->saturations};
    int k;

    for (k = 0; k < SP_EMU_FRAME_LEN; ++k) {
        emu->counts_data[k] = clamp_u8(counts[k]);
    }
}

void emu_native_prepare(sp_emu_t *emu)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    int n = emu->plant->n_masses;
    int k;
    int i;

    emu->n_out = 0u;
    emu->n_out_frames = 0u;
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        sp_can_scale_init(&emu->out_scale[k], sp_emu_out_factor(cfg, (sp_emu_out_t)k));
        if (sp_emu_out_selected(cfg, (sp_emu_out_t)k)) {
            const sp_emu_out_kind_t *row = sp_emu_out_kind((sp_emu_out_t)k);
            emu->out_order[emu->n_out++] = (uint8_t)k;
            for (i = 0; i < n; i += 2) {
                sp_emu_out_frame_t *fr = &emu->out_frames[emu->n_out_frames++];
                fr->y_at = (uint16_t)(row->y_block * n + i);
                fr->kind = (uint8_t)k;
                fr->offset = (uint8_t)(row->offset + (unsigned)i / 2u);
                fr->values = (uint8_t)(i + 1 < n ? 2 : 1);
            }
        }
    }
    emu->frame_flags = (uint8_t)((cfg->extended ? SP_CAN_EXTENDED : 0u) |
                                 (cfg->fd ? (SP_CAN_FD | SP_CAN_BRS) : 0u));
    emu->status_fixed = (uint8_t)(cfg->lockstep ? SP_EMU_ST_LOCKSTEP : 0u);
    emu->torque_limit_bits = sp_can_f32_limit(cfg->torque_limit_nm);
    emu->w0_limit_bits = sp_can_f32_limit(cfg->w0_limit_rad_s);
    emu->watchdog_torque = (sp_real_t)cfg->watchdog_torque_nm;
    emu->overspeed_limit = (sp_real_t)cfg->overspeed_limit_rad_s;
    emu->overspeed_on = cfg->overspeed_limit_rad_s > 0.0 ? 1u : 0u;
    /* A timeout is valid for whole steps: a command is honoured for at least the
     * configured time, never less (the check keeps this below 2^32). */
    emu->watchdog_limit = (uint32_t)ceil(cfg->watchdog_timeout_s / emu->plant->step_s);
    counts_refresh(emu);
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


/* A classic frame of the profile with its two 32-bit fields; written whole, as
 * emu_frame_start would, since this is the per-step path. */
#if EMU_LITTLE_ENDIAN
/* flags and len are adjacent bytes of sp_can_frame_t, so one halfword stores both. */
typedef char emu_flags_len_adjacent[offsetof(sp_can_frame_t, len) ==
                                            offsetof(sp_can_frame_t, flags) + 1u
                                        ? 1
                                        : -1];
#endif

static void put_frame(sp_can_frame_t *f, uint32_t id, uint8_t flags, uint32_t lo, uint32_t hi)
{
    f->id = id;
#if EMU_LITTLE_ENDIAN
    {
        const uint16_t head = (uint16_t)(flags | ((unsigned)SP_EMU_FRAME_LEN << EMU_BYTE_BITS));
        memcpy((unsigned char *)f + offsetof(sp_can_frame_t, flags), &head, sizeof head);
    }
#else
    f->flags = flags;
    f->len = SP_EMU_FRAME_LEN;
#endif
    emu_put_u32(f->data, lo);
    emu_put_u32(f->data + EMU_U32_BYTES, hi);
}

#if defined(__GNUC__)
#define EMU_NOINLINE __attribute__((noinline))
#else
#define EMU_NOINLINE
#endif

static void note_saturated(sp_emu_t *emu, uint32_t saturated)
{
    if (saturated > 0u) {
        emu_add_saturating(&emu->counts.saturations, saturated);
        emu->pending |= SP_EMU_ST_SATURATED;
    }
}

/* The output frames of classic CAN are written from the prepared list (out_frames) by
 * two passes: the float pass, and when it leaves a value undecided the exact pass over
 * all. Both compute a frame's two values before storing its bytes: a byte store may
 * alias anything, and the scale's members would be read again after each. */

#if SP_REAL_IS_FLOAT
/* The float pass over the first count frames; 1 when it decided every value. Kept out of
 * the encoder so that it is a leaf: with no call in its loop, its pointers and the
 * scale's members (read once for both values) stay in registers. */
EMU_NOINLINE static int put_frames_float(const sp_emu_t *emu, const sp_real_t *y,
                                         sp_can_frame_t *out, size_t count)
{
    const uint32_t base = emu->cfg.base_id;
    const uint8_t flags = emu->frame_flags;
    unsigned undecided = 0u;
    size_t i;

    for (i = 0; i < count; ++i) {
        const sp_emu_out_frame_t *fr = &emu->out_frames[i];
        const sp_real_t *v = y + fr->y_at;
        const sp_can_scale_t *scale = &emu->out_scale[fr->kind];
        const uint32_t below = scale->float_below;
        const float r_hi = scale->recip_hi;
        const float r_lo = scale->recip_lo;
        int32_t a;
        int32_t b = 0;
        if (!emu_quantize_float(v[0], below, r_hi, r_lo, &a)) {
            undecided = 1u;
        }
        if (fr->values > 1u && !emu_quantize_float(v[1], below, r_hi, r_lo, &b)) {
            undecided = 1u;
        }
        put_frame(&out[i], base + fr->offset, flags, (uint32_t)a, (uint32_t)b);
    }
    return undecided == 0u;
}
#endif

/* The exact pass (the float variant's rare one, the double variant's only one). Out of
 * line, so that the encoder's common path saves no registers for it, and calling the
 * codec's quantiser rather than an inline copy (flash). */
EMU_NOINLINE static void put_frames_exact(sp_emu_t *emu, const sp_real_t *y,
                                          sp_can_frame_t *out, size_t count)
{
    const uint32_t base = emu->cfg.base_id;
    const uint8_t flags = emu->frame_flags;
    uint32_t saturated = 0u;
    size_t i;

    for (i = 0; i < count; ++i) {
        const sp_emu_out_frame_t *fr = &emu->out_frames[i];
        const sp_real_t *v = y + fr->y_at;
        const sp_can_scale_t *scale = &emu->out_scale[fr->kind];
        int32_t a = sp_can_quantize_real(v[0], scale, &saturated);
        int32_t b = fr->values > 1u ? sp_can_quantize_real(v[1], scale, &saturated) : 0;
        put_frame(&out[i], base + fr->offset, flags, (uint32_t)a, (uint32_t)b);
    }
    note_saturated(emu, saturated);
}

/* The output frames of classic CAN: the float pass, and when it left a value undecided
 * (saturation, NaN, a value too close to a rounding threshold) the exact pass over all. */
static size_t put_outputs(sp_emu_t *emu, const sp_real_t *y, sp_can_frame_t *out,
                          size_t out_len)
{
    size_t count = emu->n_out_frames < out_len ? emu->n_out_frames : out_len;

#if SP_REAL_IS_FLOAT
    if (put_frames_float(emu, y, out, count)) {
        return count;
    }
#endif
    put_frames_exact(emu, y, out, count);
    return count;
}

/* OUT_ALL: the selected kinds' values in table order, mass 1 first within each. */
EMU_NOINLINE static size_t put_all(sp_emu_t *emu, const sp_real_t *y, sp_can_frame_t *out,
                                   size_t out_len)
{
    int n = emu->plant->n_masses;
    size_t values = (size_t)emu->n_out * (size_t)n;
    uint32_t saturated = 0u;
    sp_can_frame_t *f;
    unsigned k;
    int i;
    size_t at;

    if (values == 0u || out_len == 0u) {
        return 0u;
    }
    f = &out[0];
    emu_frame_start(&emu->cfg, SP_EMU_OFS_ALL, f);
    f->len = sp_can_fd_length(values * EMU_U32_BYTES);
    /* The padding up to the FD length goes out as zeros too. */
    for (at = SP_EMU_FRAME_LEN; at < f->len; ++at) {
        f->data[at] = 0u;
    }
    at = 0u;
    for (k = 0; k < emu->n_out; ++k) {
        const sp_emu_out_t kind = (sp_emu_out_t)emu->out_order[k];
        const sp_real_t *v = y + sp_emu_out_kind(kind)->y_block * n;
        const sp_can_scale_t *scale = &emu->out_scale[kind];
        for (i = 0; i < n; ++i) {
            emu_put_u32(f->data + at, (uint32_t)sp_can_quantize_real(v[i], scale, &saturated));
            at += EMU_U32_BYTES;
        }
    }
    note_saturated(emu, saturated);
    return 1u;
}

/* The pending events that change a count of STATUS_COUNTS. */
#define COUNT_EVENTS (SP_EMU_ST_REJECTED | SP_EMU_ST_TX_DROPPED | SP_EMU_ST_SATURATED)

/* sp_emu_encode; forced inline into emu_native_after_step as well, which saves the
 * per-step path a call with its arguments. The step refreshes STATUS_COUNTS's bytes on
 * the events that change them (every_time 0); sp_emu_encode, which tests and other
 * schedulers call with counts of their own making, every time. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline size_t encode(sp_emu_t *emu, const sp_real_t *y, uint32_t step,
                            sp_can_frame_t *out, size_t out_len, int every_time)
{
    size_t count = 0u;
    uint32_t base;
    uint8_t frame_flags;
    uint32_t overruns;
    unsigned flags;

    if (emu->output_on) {
        count = emu->cfg.fd ? put_all(emu, y, out, out_len) : put_outputs(emu, y, out, out_len);
    }
    if (every_time || (emu->pending & COUNT_EVENTS) != 0u) {
        counts_refresh(emu);
    }
    /* Read once: the frames' stores may alias anything. */
    base = emu->cfg.base_id;
    frame_flags = emu->frame_flags;
    if (count < out_len) {
        put_frame(&out[count++], base + SP_EMU_OFS_COUNTS, frame_flags,
                  emu_get_u32(emu->counts_data), emu_get_u32(emu->counts_data + EMU_U32_BYTES));
    }
    if (count < out_len) {
        /* tripped and output_on are 0 or 1, pending holds SP_EMU_ST_* bits only: the
         * flags fit their byte. */
        flags = emu->pending | (unsigned)emu->tripped * SP_EMU_ST_WATCHDOG |
                (unsigned)emu->output_on * SP_EMU_ST_OUTPUT | emu->status_fixed;
        overruns = emu->counts.overruns < UINT16_MAX ? emu->counts.overruns : UINT16_MAX;
        /* Bytes 4 to 7: the flags, OVERRUNS (16 bits) and the fault bits. */
        put_frame(&out[count++], base + SP_EMU_OFS_STATUS, frame_flags, step,
                  flags | (overruns << EMU_BYTE_BITS) |
                      ((uint32_t)emu->status_faults << (EMU_U32_TOP_BYTE * EMU_BYTE_BITS)));
        emu->pending = 0u;
    }
    return count;
}

size_t sp_emu_encode(sp_emu_t *emu, const sp_real_t *y, uint32_t step, sp_can_frame_t *out,
                     size_t out_len)
{
    return encode(emu, y, step, out, out_len, 1);
}

size_t emu_native_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    /* Every step outputs in the common configuration: no division then. */
    if (emu->cfg.output_every > 1 && k % (uint32_t)emu->cfg.output_every != 0u) {
        return 0u;
    }
    return encode(emu, emu->y, k, out, n, 0);
}
