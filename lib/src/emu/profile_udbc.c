/* The user-DBC profile: the emulator speaks the layout of an sp_udbc_table_t (the user's
 * DBC and mapping, turned into a table by the host): the table's checks, receiving with
 * hold, checksum and counter checks and the watchdog, and the cyclic frames of the sent
 * messages (lib/src/emu/PROTOCOL.md, "User DBC"). */
#include <float.h>
#include <math.h>

#include "emu_internal.h"

enum {
    BYTE_BITS = 8,
    BYTE_TOP = BYTE_BITS - 1,
    BYTE_SHIFT = 3,
    MAX_FIELD_BITS = 64,
    F32_BITS = 32,
    F64_BITS = 64,
    MAX_FRAME_BITS = SP_CAN_MAX_LEN * BYTE_BITS,
    COUNTER_MIN_BITS = 2,
    COUNTER_MAX_BITS = 8,
    /* mux_value is an int16_t: the switch's values 0..2^15 - 1 are the ones it can name */
    MUX_MAX_BITS = 15,
    NO_MUX = -1
};

static const uint32_t id_max_standard = 0x7FFu;
static const uint32_t id_max_extended = 0x1FFFFFFFu;
static const uint8_t message_flags = SP_CAN_EXTENDED | SP_CAN_FD;

/* An input's physical value beyond [min, max] by less than this share of one raw step,
 * plus a few rounding errors of the limit, is taken as inside: a controller encoding
 * exactly max may decode a hair above it. */
static const double range_tolerance = 1e-6;
static const double range_roundings = 8.0;
static const double real_max = SP_REAL_IS_FLOAT ? (double)FLT_MAX : DBL_MAX;

/* ---- bit positions -------------------------------------------------------------- */

/* The index, in the order the field runs (Intel: from the least significant bit, message
 * bit start + k; Motorola: from the most significant, byte by byte from bit 7 down), of
 * the signal's first bit; the field occupies first .. first + bits - 1 in that order. */
static unsigned field_first(const sp_udbc_signal_t *s)
{
    if (s->order == (uint8_t)sp_udbc_little_endian) {
        return s->start_bit;
    }
    return (unsigned)(s->start_bit & ~(unsigned)BYTE_TOP) +
           ((unsigned)BYTE_TOP - (s->start_bit & (unsigned)BYTE_TOP));
}

/* Message bit (byte * 8 + bit, bit 0 the least significant of the byte) of the j-th bit
 * of the field in its running order. */
static unsigned field_bit(const sp_udbc_signal_t *s, unsigned j)
{
    unsigned at = field_first(s) + j;

    if (s->order == (uint8_t)sp_udbc_little_endian) {
        return at;
    }
    return (at & ~(unsigned)BYTE_TOP) + ((unsigned)BYTE_TOP - (at & (unsigned)BYTE_TOP));
}

static int field_inside(const sp_udbc_signal_t *s, unsigned len)
{
    return s->bits >= 1u && s->bits <= (unsigned)MAX_FIELD_BITS &&
           (unsigned)s->start_bit < len * (unsigned)BYTE_BITS &&
           field_first(s) + s->bits <= len * (unsigned)BYTE_BITS;
}

/* ---- the table check ------------------------------------------------------------ */

static sp_status_t found(sp_udbc_fault_t *fault, sp_udbc_fault_kind_t kind, int message,
                         int signal)
{
    if (fault != NULL) {
        fault->kind = kind;
        fault->message = message;
        fault->signal = signal;
    }
    return SP_ERR_ARGUMENT;
}

static int finite_nonzero(double v)
{
    return isfinite(v) && (v > 0.0 || v < 0.0);
}

static int has_range(const sp_udbc_signal_t *s)
{
    return s->min <= s->max;
}

static sp_udbc_fault_kind_t check_encoding(const sp_udbc_signal_t *s)
{
    switch ((sp_udbc_encoding_t)s->encoding) {
    case sp_udbc_unsigned: return sp_udbc_ok;
    case sp_udbc_signed: return s->bits >= 2u ? sp_udbc_ok : sp_udbc_fault_encoding;
    case sp_udbc_float32: return s->bits == F32_BITS ? sp_udbc_ok : sp_udbc_fault_encoding;
    case sp_udbc_float64: return s->bits == F64_BITS ? sp_udbc_ok : sp_udbc_fault_encoding;
    default: break;
    }
    return sp_udbc_fault_encoding;
}

static sp_udbc_fault_kind_t check_numbers(const sp_udbc_signal_t *s)
{
    if (!finite_nonzero(s->scale) || !isfinite(s->offset) || !isfinite(s->min) ||
        !isfinite(s->max) || !isfinite(s->initial)) {
        return sp_udbc_fault_scale;
    }
    if ((s->role == (uint8_t)sp_udbc_input || s->role == (uint8_t)sp_udbc_output) &&
        !finite_nonzero(s->to_plant)) {
        return sp_udbc_fault_scale;
    }
    if (has_range(s) && s->encoding != (uint8_t)sp_udbc_float32 &&
        s->encoding != (uint8_t)sp_udbc_float64) {
        /* the range must hold a raw value, or every value would be refused or clamped
         * outside it */
        double bottom;
        double top;
        int at_encoding;
        emu_udbc_raw_bounds(s, &bottom, &top, &at_encoding);
        if (!(bottom < top)) {
            return sp_udbc_fault_scale;
        }
    }
    return sp_udbc_ok;
}

/* Role allowed in this direction, slot inside the plant. */
static sp_udbc_fault_kind_t check_role(const sp_udbc_message_t *m, const sp_udbc_signal_t *s,
                                       const sp_plant_t *plant)
{
    int n = plant->n_masses;

    switch ((sp_udbc_role_t)s->role) {
    case sp_udbc_constant:
    case sp_udbc_counter:
    case sp_udbc_checksum:
    case sp_udbc_mux:
        return sp_udbc_ok;
    case sp_udbc_input:
        if (!m->to_emulator) {
            return sp_udbc_fault_role;
        }
        return s->slot >= 0 && s->slot < SP_NU(n) ? sp_udbc_ok : sp_udbc_fault_slot;
    case sp_udbc_output:
        if (m->to_emulator) {
            return sp_udbc_fault_role;
        }
        if (s->slot < 0 || s->slot >= SP_NY(n)) {
            return sp_udbc_fault_slot;
        }
        return s->slot < SP_Y_ANGLE(n, 1) || plant->angles ? sp_udbc_ok : sp_udbc_fault_slot;
    default: break;
    }
    return sp_udbc_fault_role;
}

static sp_udbc_fault_kind_t check_message(const sp_udbc_message_t *m)
{
    uint32_t id_max = (m->flags & SP_CAN_EXTENDED) != 0u ? id_max_extended : id_max_standard;
    int fd = (m->flags & SP_CAN_FD) != 0u;

    if (m->id > id_max || (m->flags & (uint8_t)~message_flags) != 0u || m->to_emulator > 1u ||
        m->trigger > 1u || (m->trigger && !m->to_emulator) ||
        m->checksum >= (uint8_t)sp_udbc_checksum_count) {
        return sp_udbc_fault_message;
    }
    if (fd ? (m->len > SP_CAN_MAX_LEN || sp_can_fd_length(m->len) != m->len)
           : m->len > SP_CAN_CLASSIC_LEN) {
        return sp_udbc_fault_message;
    }
    if (!m->to_emulator && !(isfinite(m->period_s) && m->period_s > 0.0)) {
        return sp_udbc_fault_message;
    }
    return sp_udbc_ok;
}

/* The protocol roles of one message: at most one counter (2..8-bit unsigned), exactly one
 * byte-aligned 8-bit checksum when the message has a checksum kind (none otherwise), one
 * switch (unsigned, at most 15 bits) exactly when some signal is multiplexed, every
 * multiplexer value one the switch can carry. Returns the fault and its signal. */
static sp_udbc_fault_kind_t check_roles(const sp_udbc_message_t *m, const sp_udbc_signal_t *sig,
                                        int *at)
{
    int counters = 0;
    int checksums = 0;
    int switches = 0;
    int muxed = 0;
    int sw = -1;
    int i;

    for (i = 0; i < (int)m->n_signals; ++i) {
        const sp_udbc_signal_t *s = &sig[i];
        *at = i;
        if (s->mux_value < NO_MUX) {
            return sp_udbc_fault_mux;
        }
        switch ((sp_udbc_role_t)s->role) {
        case sp_udbc_counter:
            if (++counters > 1 || s->mux_value != NO_MUX) {
                return sp_udbc_fault_role;
            }
            if (s->encoding != (uint8_t)sp_udbc_unsigned) {
                return sp_udbc_fault_encoding;
            }
            if (s->bits < (unsigned)COUNTER_MIN_BITS || s->bits > (unsigned)COUNTER_MAX_BITS) {
                return sp_udbc_fault_bits;
            }
            break;
        case sp_udbc_checksum:
            if (++checksums > 1 || m->checksum == (uint8_t)sp_udbc_no_checksum ||
                s->mux_value != NO_MUX || s->bits != (unsigned)BYTE_BITS ||
                s->encoding != (uint8_t)sp_udbc_unsigned ||
                (field_first(s) & (unsigned)BYTE_TOP) != 0u) {
                return sp_udbc_fault_checksum;
            }
            break;
        case sp_udbc_mux:
            if (++switches > 1 || s->mux_value != NO_MUX ||
                s->encoding != (uint8_t)sp_udbc_unsigned || s->bits > (unsigned)MUX_MAX_BITS) {
                return sp_udbc_fault_mux;
            }
            sw = i;
            break;
        case sp_udbc_constant:
        case sp_udbc_input:
        case sp_udbc_output:
        default:
            muxed |= s->mux_value != NO_MUX;
            break;
        }
    }
    *at = -1;
    if (m->checksum != (uint8_t)sp_udbc_no_checksum && checksums != 1) {
        return sp_udbc_fault_checksum;
    }
    if (muxed != (switches == 1)) {
        *at = sw;
        return sp_udbc_fault_mux;
    }
    for (i = 0; i < (int)m->n_signals && sw >= 0; ++i) {
        if (sig[i].mux_value >= 0 && (uint32_t)sig[i].mux_value >> sig[sw].bits != 0u) {
            *at = i;
            return sp_udbc_fault_mux;
        }
    }
    return sp_udbc_ok;
}

/* No two signals present in one frame share a bit: for each multiplexer value in use
 * (and for the unmultiplexed signals alone) the fields present are laid on one bit map. */
static int check_overlap(const sp_udbc_message_t *m, const sp_udbc_signal_t *sig)
{
    uint8_t used[MAX_FRAME_BITS / BYTE_BITS];
    int g;
    int i;
    unsigned j;

    for (g = -1; g < (int)m->n_signals; ++g) {
        int value = g < 0 ? NO_MUX : sig[g].mux_value;
        if (g >= 0 && (value == NO_MUX || sig[g].role == (uint8_t)sp_udbc_mux)) {
            continue;
        }
        for (j = 0; j < sizeof used; ++j) {
            used[j] = 0u;
        }
        for (i = 0; i < (int)m->n_signals; ++i) {
            if (sig[i].mux_value != NO_MUX && sig[i].mux_value != value) {
                continue;
            }
            for (j = 0; j < sig[i].bits; ++j) {
                unsigned b = field_bit(&sig[i], j);
                unsigned bit = 1u << (b & (unsigned)BYTE_TOP);
                if ((used[b >> BYTE_SHIFT] & bit) != 0u) {
                    return i;
                }
                used[b >> BYTE_SHIFT] = (uint8_t)(used[b >> BYTE_SHIFT] | bit);
            }
        }
    }
    return -1;
}

/* No two inputs present in one frame set the same slot of u (which would win?). */
static int check_slots(const sp_udbc_message_t *m, const sp_udbc_signal_t *sig)
{
    int i;
    int j;

    for (i = 0; i < (int)m->n_signals; ++i) {
        for (j = 0; j < i; ++j) {
            if (sig[i].role == (uint8_t)sp_udbc_input && sig[j].role == (uint8_t)sp_udbc_input &&
                sig[i].slot == sig[j].slot &&
                (sig[i].mux_value == NO_MUX || sig[j].mux_value == NO_MUX ||
                 sig[i].mux_value == sig[j].mux_value)) {
                return i;
            }
        }
    }
    return -1;
}

/* Frames one step sends of message m: one per multiplexer value in use, else one. */
static int message_frames(const sp_udbc_message_t *m, const sp_udbc_signal_t *sig)
{
    int frames = 0;
    int i;
    int j;

    for (i = 0; i < (int)m->n_signals; ++i) {
        int first = sig[i].mux_value >= 0 && sig[i].role != (uint8_t)sp_udbc_mux;
        for (j = 0; j < i && first; ++j) {
            first = sig[j].mux_value != sig[i].mux_value;
        }
        frames += first;
    }
    return frames > 0 ? frames : 1;
}

sp_status_t sp_udbc_check(const sp_udbc_table_t *table, const sp_plant_t *plant,
                          sp_udbc_fault_t *fault)
{
    int frames = 0;
    int mi;
    int si;

    if (table == NULL || plant == NULL || table->messages == NULL || table->n_messages < 1 ||
        table->n_messages > SP_UDBC_MAX_MESSAGES || table->n_signals < 0 ||
        table->n_signals > SP_UDBC_MAX_SIGNALS ||
        (table->signals == NULL && table->n_signals > 0)) {
        return found(fault, sp_udbc_fault_table, -1, -1);
    }
    for (mi = 0; mi < table->n_messages; ++mi) {
        const sp_udbc_message_t *m = &table->messages[mi];
        const sp_udbc_signal_t *sig;
        sp_udbc_fault_kind_t kind = check_message(m);
        int at;

        if (kind != sp_udbc_ok || (table->signals == NULL && m->n_signals > 0u) ||
            (int)m->first_signal + (int)m->n_signals > table->n_signals) {
            return found(fault, sp_udbc_fault_message, mi, -1);
        }
        sig = table->signals + m->first_signal;
        for (si = 0; si < (int)m->n_signals; ++si) {
            const sp_udbc_signal_t *s = &sig[si];
            if (s->order > (uint8_t)sp_udbc_little_endian || !field_inside(s, m->len)) {
                return found(fault, sp_udbc_fault_bits, mi, m->first_signal + si);
            }
            kind = check_encoding(s);
            if (kind == sp_udbc_ok) {
                kind = check_numbers(s);
            }
            if (kind == sp_udbc_ok) {
                kind = check_role(m, s, plant);
            }
            if (kind != sp_udbc_ok) {
                return found(fault, kind, mi, m->first_signal + si);
            }
        }
        kind = check_roles(m, sig, &at);
        if (kind != sp_udbc_ok) {
            return found(fault, kind, mi, at < 0 ? -1 : m->first_signal + at);
        }
        at = check_overlap(m, sig);
        if (at >= 0) {
            return found(fault, sp_udbc_fault_overlap, mi, m->first_signal + at);
        }
        at = check_slots(m, sig);
        if (at >= 0) {
            return found(fault, sp_udbc_fault_slot, mi, m->first_signal + at);
        }
        for (si = 0; si < mi; ++si) {
            const sp_udbc_message_t *o = &table->messages[si];
            if (o->id == m->id &&
                ((o->flags ^ m->flags) & SP_CAN_EXTENDED) == 0u) {
                return found(fault, sp_udbc_fault_duplicate, mi, -1);
            }
        }
        if (!m->to_emulator) {
            frames += message_frames(m, sig);
            if (frames > SP_UDBC_MAX_FRAMES) {
                return found(fault, sp_udbc_fault_frames, mi, -1);
            }
        }
    }
    return SP_OK;
}

const char *sp_udbc_fault_name(sp_udbc_fault_kind_t kind)
{
    switch (kind) {
    case sp_udbc_ok: return "ok";
    case sp_udbc_fault_table: return "table";
    case sp_udbc_fault_message: return "message";
    case sp_udbc_fault_bits: return "bits";
    case sp_udbc_fault_encoding: return "encoding";
    case sp_udbc_fault_scale: return "scale";
    case sp_udbc_fault_slot: return "slot";
    case sp_udbc_fault_role: return "role";
    case sp_udbc_fault_checksum: return "checksum";
    case sp_udbc_fault_mux: return "mux";
    case sp_udbc_fault_overlap: return "overlap";
    case sp_udbc_fault_duplicate: return "duplicate";
    case sp_udbc_fault_frames: return "frames";
    case sp_udbc_fault_count: break;
    }
    return "unknown fault";
}

/* ---- the profile ---------------------------------------------------------------- */

static int fail(sp_emu_key_t *key, sp_emu_key_t which)
{
    *key = which;
    return SP_ERR_ARGUMENT;
}

int emu_udbc_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    if (sp_udbc_check(cfg->udbc, plant, NULL) != SP_OK) {
        return fail(key, sp_emu_key_dbc);
    }
    if (!isfinite(cfg->watchdog_timeout_s) || cfg->watchdog_timeout_s < 0.0 ||
        !(ceil(cfg->watchdog_timeout_s / plant->step_s) < (double)UINT32_MAX)) {
        return fail(key, sp_emu_key_watchdog_timeout);
    }
    if (!isfinite(cfg->watchdog_torque_nm)) {
        return fail(key, sp_emu_key_watchdog_torque);
    }
    return SP_OK;
}

size_t emu_udbc_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    /* sp_udbc_check refuses two messages with one identifier already; the list serves
     * the core's generic clash check (as many messages as fit). */
    size_t count = 0u;
    int i;

    (void)n;
    for (i = 0; i < cfg->udbc->n_messages && count < max; ++i) {
        out[count].first = cfg->udbc->messages[i].id;
        out[count].count = 1u;
        out[count].extended = (cfg->udbc->messages[i].flags & SP_CAN_EXTENDED) != 0u;
        out[count].key = sp_emu_key_dbc;
        ++count;
    }
    return count;
}

void emu_udbc_clear_counts(sp_emu_t *emu)
{
    sp_udbc_t *d = &emu->drive.udbc;
    int i;

    d->bad_checksum = 0u;
    for (i = 0; i < SP_UDBC_MAX_MESSAGES; ++i) {
        d->rx_by_message[i] = 0u;
        d->rejected_by_message[i] = 0u;
    }
}

static const sp_udbc_signal_t *signals_of(const sp_udbc_table_t *t, const sp_udbc_message_t *m)
{
    return t->signals + m->first_signal;
}

/* The transmit schedule: the sent messages in table order, a multiplexed one once per
 * multiplexer value in use, in increasing order. */
static void schedule(const sp_udbc_table_t *t, sp_udbc_t *d)
{
    int mi;
    int i;

    d->n_tx = 0u;
    for (mi = 0; mi < t->n_messages; ++mi) {
        const sp_udbc_message_t *m = &t->messages[mi];
        const sp_udbc_signal_t *sig = signals_of(t, m);
        int last = NO_MUX;
        if (m->to_emulator) {
            continue;
        }
        for (;;) {
            int next = INT16_MAX + 1;
            for (i = 0; i < (int)m->n_signals; ++i) {
                if (sig[i].role != (uint8_t)sp_udbc_mux && sig[i].mux_value > last &&
                    sig[i].mux_value < next) {
                    next = sig[i].mux_value;
                }
            }
            if (next > INT16_MAX) {
                break;
            }
            d->tx_message[d->n_tx] = (uint8_t)mi;
            d->tx_mux[d->n_tx] = (int16_t)next;
            d->n_tx += 1u;
            last = next;
        }
        if (last == NO_MUX) {
            d->tx_message[d->n_tx] = (uint8_t)mi;
            d->tx_mux[d->n_tx] = NO_MUX;
            d->n_tx += 1u;
        }
    }
}

/* The watchdog's safe inputs: the inputs of trigger messages that are torques go to the
 * watchdog torque (the motor, mass 1) or to zero (the others); w_0 and the inputs of the
 * other messages keep their held values (PROTOCOL.md, "User DBC", watchdog). */
static void safe_inputs(sp_emu_t *emu)
{
    const sp_udbc_table_t *t = emu->cfg.udbc;
    int w0 = SP_U_W0(emu->plant->n_masses);
    int mi;
    int i;

    for (mi = 0; mi < t->n_messages; ++mi) {
        const sp_udbc_message_t *m = &t->messages[mi];
        const sp_udbc_signal_t *sig = signals_of(t, m);
        if (!m->trigger) {
            continue;
        }
        for (i = 0; i < (int)m->n_signals; ++i) {
            if (sig[i].role == (uint8_t)sp_udbc_input && sig[i].slot != w0) {
                emu->u[sig[i].slot] = sig[i].slot == SP_U_TORQUE(1)
                                          ? (sp_real_t)emu->cfg.watchdog_torque_nm
                                          : (sp_real_t)0;
            }
        }
        emu->drive.udbc.synced[mi] = 0u;
    }
}

void emu_udbc_reset(sp_emu_t *emu)
{
    const sp_udbc_table_t *t = emu->cfg.udbc;
    sp_udbc_t *d = &emu->drive.udbc;
    int triggers = 0;
    int mi;

    for (mi = 0; mi < SP_UDBC_MAX_MESSAGES; ++mi) {
        d->period_steps[mi] = 0u;
        d->last_counter[mi] = 0u;
        d->synced[mi] = 0u;
        d->tx_counter[mi] = 0u;
    }
    for (mi = 0; mi < t->n_messages; ++mi) {
        const sp_udbc_message_t *m = &t->messages[mi];
        if (!m->to_emulator) {
            d->period_steps[mi] = emu_period_steps(emu->plant, m->period_s);
        }
        triggers += m->trigger;
    }
    schedule(t, d);
    /* Nothing feeds a watchdog without trigger messages: it is off then. */
    emu->watchdog_limit =
        triggers > 0 ? (uint32_t)ceil(emu->cfg.watchdog_timeout_s / emu->plant->step_s) : 0u;
    emu->tripped = emu->watchdog_limit > 0u;
    emu->watchdog_age = 0u;
    if (emu->tripped) {
        safe_inputs(emu);
    }
}

static int present(const sp_udbc_signal_t *s, int mux)
{
    return s->mux_value == NO_MUX || s->mux_value == mux;
}

/* The checks of an input signal in a received frame; *u is its plant value. */
static sp_rx_t check_input(const sp_udbc_signal_t *s, const sp_can_frame_t *f, double *u)
{
    double v;
    double tol = range_tolerance * fabs(s->scale) +
                 range_roundings * DBL_EPSILON * (fabs(s->min) > fabs(s->max) ? fabs(s->min)
                                                                               : fabs(s->max));

    if (sp_udbc_decode(s, f->data, f->len, &v) != SP_OK) {
        return sp_rx_not_finite;
    }
    if (has_range(s) && (v < s->min - tol || v > s->max + tol)) {
        return sp_rx_out_of_range;
    }
    *u = v * s->to_plant;
    /* finite, and finite as the plant's real type */
    return fabs(*u) <= real_max ? sp_rx_command : sp_rx_not_finite;
}

static sp_rx_t receive(sp_emu_t *emu, int mi, const sp_can_frame_t *f)
{
    const sp_udbc_message_t *m = &emu->cfg.udbc->messages[mi];
    const sp_udbc_signal_t *sig = signals_of(emu->cfg.udbc, m);
    sp_udbc_t *d = &emu->drive.udbc;
    const sp_udbc_signal_t *counter = NULL;
    int mux = NO_MUX;
    int mapped = 1;
    uint64_t c = 0u;
    double u = 0.0;
    sp_rx_t r;
    int i;

    if ((f->flags & SP_CAN_REMOTE) != 0u || f->len != m->len ||
        ((f->flags & SP_CAN_FD) != 0u) != ((m->flags & SP_CAN_FD) != 0u)) {
        return sp_rx_wrong_length;
    }
    for (i = 0; i < (int)m->n_signals; ++i) {
        if (sig[i].role == (uint8_t)sp_udbc_mux) {
            mux = (int)sp_udbc_get_raw(&sig[i], f->data, f->len);
            mapped = 0;
        } else if (sig[i].role == (uint8_t)sp_udbc_counter) {
            counter = &sig[i];
        }
    }
    for (i = 0; i < (int)m->n_signals && !mapped; ++i) {
        mapped = sig[i].mux_value != NO_MUX && sig[i].mux_value == mux;
    }
    if (!mapped) {
        return sp_rx_bad_command;
    }
    for (i = 0; i < (int)m->n_signals; ++i) {
        if (sig[i].role == (uint8_t)sp_udbc_checksum &&
            sp_udbc_get_raw(&sig[i], f->data, f->len) !=
                sp_udbc_crc8_sae_j1850(f->data, f->len, sig[i].start_bit >> BYTE_SHIFT)) {
            emu_add_saturating(&d->bad_checksum, 1u);
            return sp_rx_bad_checksum;
        }
    }
    if (counter != NULL) {
        uint64_t mask = ((uint64_t)1 << counter->bits) - 1u;
        uint64_t diff;
        c = sp_udbc_get_raw(counter, f->data, f->len);
        diff = (c - d->last_counter[mi]) & mask;
        if (d->synced[mi] && diff == 0u) {
            return sp_rx_counter_repeat;
        }
        if (d->synced[mi] && diff > (mask >> 1)) {
            return sp_rx_counter_stale;
        }
    }
    for (i = 0; i < (int)m->n_signals; ++i) {
        if (sig[i].role == (uint8_t)sp_udbc_input && present(&sig[i], mux)) {
            r = check_input(&sig[i], f, &u);
            if (r != sp_rx_command) {
                return r;
            }
        }
    }
    /* Accepted: nothing above changed the state. */
    for (i = 0; i < (int)m->n_signals; ++i) {
        if (sig[i].role == (uint8_t)sp_udbc_input && present(&sig[i], mux)) {
            (void)check_input(&sig[i], f, &u);
            emu->u[sig[i].slot] = (sp_real_t)u;
        }
    }
    d->synced[mi] = 1u;
    d->last_counter[mi] = (uint8_t)c;
    if (m->trigger) {
        emu->tripped = 0;
        emu->watchdog_age = 0u;
        return sp_rx_trigger;
    }
    return sp_rx_command;
}

sp_rx_t emu_udbc_receive(sp_emu_t *emu, const sp_can_frame_t *f)
{
    const sp_udbc_table_t *t = emu->cfg.udbc;
    int extended = (f->flags & SP_CAN_EXTENDED) != 0u;
    sp_udbc_t *d = &emu->drive.udbc;
    sp_rx_t r;
    int mi;

    for (mi = 0; mi < t->n_messages; ++mi) {
        const sp_udbc_message_t *m = &t->messages[mi];
        if (m->to_emulator && m->id == f->id &&
            ((m->flags & SP_CAN_EXTENDED) != 0u) == extended) {
            r = receive(emu, mi, f);
            emu_add_saturating(sp_emu_rx_rejected(r) ? &d->rejected_by_message[mi]
                                                     : &d->rx_by_message[mi],
                               1u);
            return r;
        }
    }
    return sp_rx_unknown_id;
}

void emu_udbc_before_step(sp_emu_t *emu)
{
    if (emu->watchdog_limit > 0u && !emu->tripped) {
        if (emu->watchdog_age >= emu->watchdog_limit) {
            emu->tripped = 1;
            safe_inputs(emu);
            emu_add_saturating(&emu->counts.watchdog_trips, 1u);
        } else {
            emu->watchdog_age += 1u;
        }
    }
}

/* One frame of sent message mi with multiplexer value mux: every signal present at its
 * value, the alive counter, the checksum last. Returns the saturations. */
static uint32_t put_frame(sp_emu_t *emu, int mi, int mux, sp_can_frame_t *f)
{
    const sp_udbc_message_t *m = &emu->cfg.udbc->messages[mi];
    const sp_udbc_signal_t *sig = signals_of(emu->cfg.udbc, m);
    sp_udbc_t *d = &emu->drive.udbc;
    const sp_udbc_signal_t *checksum = NULL;
    uint32_t saturated = 0u;
    int i;

    f->id = m->id;
    f->flags = (uint8_t)(m->flags | (((m->flags & SP_CAN_FD) != 0u) ? SP_CAN_BRS : 0u));
    f->len = m->len;
    for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
        f->data[i] = 0u;
    }
    for (i = 0; i < (int)m->n_signals; ++i) {
        const sp_udbc_signal_t *s = &sig[i];
        if (!present(s, mux)) {
            continue;
        }
        switch ((sp_udbc_role_t)s->role) {
        case sp_udbc_output:
            saturated +=
                sp_udbc_encode(s, (double)emu->y[s->slot] / s->to_plant, f->data, f->len);
            break;
        case sp_udbc_constant:
            saturated += sp_udbc_encode(s, s->initial, f->data, f->len);
            break;
        case sp_udbc_mux:
            sp_udbc_put_raw(s, (uint64_t)mux, f->data, f->len);
            break;
        case sp_udbc_counter:
            sp_udbc_put_raw(s, d->tx_counter[mi], f->data, f->len);
            d->tx_counter[mi] =
                (uint8_t)((d->tx_counter[mi] + 1u) & (((unsigned)1 << s->bits) - 1u));
            break;
        case sp_udbc_checksum:
            checksum = s;
            break;
        case sp_udbc_input:
        default:
            break;
        }
    }
    if (checksum != NULL) {
        size_t at = checksum->start_bit >> BYTE_SHIFT;
        sp_udbc_put_raw(checksum, sp_udbc_crc8_sae_j1850(f->data, f->len, at), f->data,
                        f->len);
    }
    return saturated;
}

size_t emu_udbc_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    sp_udbc_t *d = &emu->drive.udbc;
    uint32_t saturated = 0u;
    uint32_t dropped = 0u;
    size_t count = 0u;
    uint32_t i;

    for (i = 0; i < d->n_tx; ++i) {
        int mi = d->tx_message[i];
        if (k % d->period_steps[mi] != 0u) {
            continue;
        }
        if (count >= n) {
            dropped += 1u;
            continue;
        }
        saturated += put_frame(emu, mi, d->tx_mux[i], &out[count++]);
    }
    if (saturated > 0u) {
        emu_add_saturating(&emu->counts.saturations, saturated);
        emu->pending |= SP_EMU_ST_SATURATED;
    }
    sp_emu_tx_dropped(emu, dropped);
    return count;
}
