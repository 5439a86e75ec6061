/* The user-DBC profile under arbitrary layout tables and frames: sp_udbc_check on the
 * table, then for a table it accepts the bit codec on every signal and the profile
 * through sp_emu_receive / sp_emu_step.
 *
 * Input layout (every field optional: missing bytes read as zero):
 *   byte 0         plant: index into the harness's plants (1, 2 and 3 masses, with and
 *                  without angles)
 *   byte 1         messages: 1 + byte % 4
 *   per message    id (4 bytes LE), flags, len, to_emulator, checksum, trigger, period
 *                  selector, signal count (byte % 7)
 *   per signal     start bit (2 bytes LE, % 520), bits, order (% 3), encoding (% 5),
 *                  role (% 7), multiplexer value (0xFF: none, else % 8), slot (signed),
 *                  then selectors of scale, offset, range and to_plant
 *   byte           watchdog: timeout selector
 *   then ops       op % 4 == 0: a raw frame (message selector, or any identifier when
 *                  it is 0xFF; flags, len, then len data bytes); 1: one sp_emu_step;
 *                  2: a well-formed frame of a received message (selector, mux selector,
 *                  then a value byte per signal); 3: the codec on a signal (selector, then
 *                  8 raw bytes)
 * Properties: sp_udbc_check answers SP_OK or SP_ERR_ARGUMENT with a fault kind and
 * indices inside the table; sp_emu_init accepts exactly the tables sp_udbc_check accepts;
 * put_raw then get_raw gives the low bits back and leaves every other bit alone; every
 * outcome is counted once; a rejected frame changes nothing but its counts and the
 * REJECTED event; an accepted frame holds each input present at its decoded value times
 * to_plant, inside the signal's range; a well-formed frame is accepted unless a value
 * overflows; sp_emu_step writes at most SP_EMU_MAX_FRAMES(n) frames, each of a sent
 * message with its identifier, flags and length, its checksum matching its bytes. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "sixpole/emu.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

typedef struct {
    const uint8_t *data;
    size_t size;
    size_t pos;
} reader_t;

static uint8_t next_u8(reader_t *r)
{
    return r->pos < r->size ? r->data[r->pos++] : 0u;
}

static uint32_t next_u32(reader_t *r)
{
    uint32_t v = 0u;
    for (unsigned i = 0; i < 4u; ++i) {
        v |= (uint32_t)next_u8(r) << (8u * i);
    }
    return v;
}

static double pick(reader_t *r, const double *table, size_t n)
{
    return table[next_u8(r) % n];
}

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

static const double scales[] = {1.0, 0.1, 0.01, 0.5, -0.25, 2.5, 1e-3, 0.0, (double)NAN, 1e300};
static const double offsets[] = {0.0, -100.0, 12.5, 1e6, (double)INFINITY};
static const double to_plants[] = {1.0, 0.10471975511965977, 0.017453292519943295, 0.0, -1.0};
static const double periods[] = {1e-3, 2e-3, 1e-2, 0.0, -1.0, 5e-4};
static const double timeouts[] = {0.0, 0.005, 0.1, -1.0, (double)NAN};
/* [min, max] pairs; the first is none (min > max) */
static const double ranges[][2] = {{1.0, 0.0}, {-100.0, 100.0}, {0.0, 10.0}, {-1e9, 1e9},
                                   {5.0, 5.0}, {-(double)NAN, 1.0}};

#define MAX_MSG 4
#define MAX_SIG_PER_MSG 6

static sp_plant_t plants[6];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    static sp_real_t coeff[6][SP_COEFF_LEN(3)];
    static double work[SP_WORK_LEN(3)];
    (void)argc;
    (void)argv;
    for (int p = 0; p < 6; ++p) {
        sp_component_t k[3];
        const int n = 1 + p % 3;
        for (int i = 0; i < n; ++i) {
            k[i].inertia_kg_m2 = 0.01 * (1.0 + 0.5 * (double)i);
            k[i].stiffness_nm_rad = i == 0 ? 0.0 : 500.0;
            k[i].damping_nms_rad = i == 0 ? 0.0 : 0.2;
            k[i].friction_nms_rad = 0.01;
            k[i].gear_ratio = 0.0;
            k[i].parent = 0;
            k[i].backlash_rad = 0.0;
            k[i].coulomb_nm = 0.0;
            k[i].stiction_nm = 0.0;
        }
        const sp_chain_t chain = {k, n, p / 3};
        FUZZ_REQUIRE(sp_plant_init(&plants[p], &chain, 1e-3, sp_method_zoh, coeff[p],
                                   SP_COEFF_LEN(3), work, SP_WORK_LEN(3), NULL) >= SP_OK,
                     "harness plant");
    }
    return 0;
}

static sp_udbc_message_t msgs[MAX_MSG];
static sp_udbc_signal_t sigs[MAX_MSG * MAX_SIG_PER_MSG];
static sp_udbc_table_t table;

static void read_table(reader_t *r)
{
    int n_sig = 0;
    table.n_messages = 1 + next_u8(r) % MAX_MSG;
    for (int m = 0; m < table.n_messages; ++m) {
        sp_udbc_message_t *msg = &msgs[m];
        msg->id = next_u32(r);
        msg->flags = next_u8(r);
        msg->len = next_u8(r);
        msg->to_emulator = next_u8(r);
        msg->checksum = next_u8(r);
        msg->trigger = next_u8(r);
        msg->period_s = pick(r, periods, COUNT(periods));
        msg->first_signal = (uint16_t)n_sig;
        msg->n_signals = (uint16_t)(next_u8(r) % (MAX_SIG_PER_MSG + 1));
        for (int i = 0; i < msg->n_signals; ++i) {
            sp_udbc_signal_t *s = &sigs[n_sig++];
            uint8_t mux;
            const double *range;
            s->start_bit = (uint16_t)((next_u8(r) | (unsigned)next_u8(r) << 8) % 520u);
            s->bits = next_u8(r);
            s->order = (uint8_t)(next_u8(r) % 3u);
            s->encoding = (uint8_t)(next_u8(r) % 5u);
            s->role = (uint8_t)(next_u8(r) % 7u);
            mux = next_u8(r);
            s->mux_value = (int16_t)(mux == 0xFFu ? -1 : (int)(mux % 8u));
            s->slot = (int)(int8_t)next_u8(r);
            s->scale = pick(r, scales, COUNT(scales));
            s->offset = pick(r, offsets, COUNT(offsets));
            range = ranges[next_u8(r) % COUNT(ranges)];
            s->min = range[0];
            s->max = range[1];
            s->to_plant = pick(r, to_plants, COUNT(to_plants));
            s->initial = s->min <= s->max ? s->max : 3.0;
        }
    }
    table.messages = msgs;
    table.signals = sigs;
    table.n_signals = n_sig;
}

static uint64_t low_mask(unsigned bits)
{
    return bits >= 64u ? UINT64_MAX : (((uint64_t)1 << bits) - 1u);
}

static void check_codec(reader_t *r)
{
    const sp_udbc_signal_t *s = &sigs[next_u8(r) % (unsigned)table.n_signals];
    const sp_udbc_message_t *m = NULL;
    uint8_t data[SP_CAN_MAX_LEN];
    uint8_t before[SP_CAN_MAX_LEN];
    uint8_t zero[SP_CAN_MAX_LEN];
    uint8_t ones[SP_CAN_MAX_LEN];
    uint64_t raw = 0u;
    for (int i = 0; i < table.n_messages; ++i) {
        if (s >= &sigs[msgs[i].first_signal] &&
            s < &sigs[msgs[i].first_signal + msgs[i].n_signals]) {
            m = &msgs[i];
        }
    }
    FUZZ_REQUIRE(m != NULL, "every signal belongs to a message");
    for (unsigned i = 0; i < 8u; ++i) {
        raw |= (uint64_t)next_u8(r) << (8u * i);
    }
    for (unsigned i = 0; i < SP_CAN_MAX_LEN; ++i) {
        data[i] = (uint8_t)(raw >> (8u * (i % 8u))) ^ (uint8_t)i;
    }
    memcpy(before, data, sizeof data);
    sp_udbc_put_raw(s, raw, data, m->len);
    FUZZ_REQUIRE(sp_udbc_get_raw(s, data, m->len) == (raw & low_mask(s->bits)), "round trip");
    /* the field's own bits: where all-zero and all-one writes differ */
    memset(zero, 0, sizeof zero);
    memset(ones, 0, sizeof ones);
    sp_udbc_put_raw(s, UINT64_MAX, ones, m->len);
    unsigned field_bits = 0u;
    for (unsigned i = 0; i < SP_CAN_MAX_LEN; ++i) {
        FUZZ_REQUIRE(((data[i] ^ before[i]) & ~(ones[i] ^ zero[i])) == 0, "other bits kept");
        FUZZ_REQUIRE(i < m->len || ones[i] == 0u, "inside the message");
        for (unsigned b = 0; b < 8u; ++b) {
            field_bits += (ones[i] >> b) & 1u;
        }
    }
    FUZZ_REQUIRE(field_bits == s->bits, "the field has its length");
    double v;
    if (sp_udbc_decode(s, data, m->len, &v) == SP_OK) {
        FUZZ_REQUIRE(isfinite(v), "decoded values are finite");
        uint8_t again[SP_CAN_MAX_LEN];
        memset(again, 0, sizeof again);
        const uint32_t sat = sp_udbc_encode(s, v, again, m->len);
        double w;
        if (sat == 0u && !(s->min <= s->max)) {
            FUZZ_REQUIRE(sp_udbc_decode(s, again, m->len, &w) == SP_OK, "re-decodes");
            FUZZ_REQUIRE(fabs(w - v) <= fabs(v) * 1e-15 + fabs(s->scale) * 0.5 + fabs(s->offset) * 1e-15,
                         "encode inverts decode");
        }
    }
}

static uint32_t total_rx(const sp_emu_t *emu)
{
    uint32_t total = 0u;
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        total += emu->counts.rx[i];
    }
    return total;
}

static uint32_t sat_inc(uint32_t v)
{
    return v == UINT32_MAX ? v : v + 1u;
}

static int present(const sp_udbc_signal_t *s, int mux)
{
    return s->mux_value < 0 || s->mux_value == mux;
}

static sp_rx_t check_receive(sp_emu_t *emu, const sp_can_frame_t *f, uint32_t *received)
{
    static sp_emu_t before;
    memcpy(&before, emu, sizeof before);
    const sp_rx_t r = sp_emu_receive(emu, f);
    FUZZ_REQUIRE((unsigned)r < (unsigned)sp_rx_count, "outcome in range");
    *received += 1u;
    FUZZ_REQUIRE(total_rx(emu) == *received, "every frame counted once");
    int mi = -1;
    for (int i = 0; i < table.n_messages; ++i) {
        if (msgs[i].to_emulator && msgs[i].id == f->id &&
            ((msgs[i].flags ^ f->flags) & SP_CAN_EXTENDED) == 0u) {
            mi = i;
        }
    }
    FUZZ_REQUIRE((mi < 0) == (r == sp_rx_unknown_id), "unknown exactly when no message");
    if (sp_emu_rx_rejected(r)) {
        before.counts.rx[r] = sat_inc(before.counts.rx[r]);
        before.pending |= SP_EMU_ST_REJECTED;
        if (mi >= 0) {
            before.drive.udbc.rejected_by_message[mi] =
                sat_inc(before.drive.udbc.rejected_by_message[mi]);
        }
        if (r == sp_rx_bad_checksum) {
            before.drive.udbc.bad_checksum = sat_inc(before.drive.udbc.bad_checksum);
        }
        FUZZ_REQUIRE(memcmp(&before, emu, sizeof before) == 0,
                     "a rejected frame changes only its counts");
        return r;
    }
    FUZZ_REQUIRE(r == sp_rx_trigger || r == sp_rx_command, "udbc outcomes");
    FUZZ_REQUIRE((r == sp_rx_trigger) == (msgs[mi].trigger != 0u), "triggers");
    const sp_udbc_signal_t *sig = &sigs[msgs[mi].first_signal];
    int mux = -1;
    for (int i = 0; i < msgs[mi].n_signals; ++i) {
        if (sig[i].role == sp_udbc_mux) {
            mux = (int)sp_udbc_get_raw(&sig[i], f->data, f->len);
        }
    }
    for (int i = 0; i < msgs[mi].n_signals; ++i) {
        double v;
        if (sig[i].role != sp_udbc_input || !present(&sig[i], mux)) {
            continue;
        }
        FUZZ_REQUIRE(sp_udbc_decode(&sig[i], f->data, f->len, &v) == SP_OK, "finite input");
        const sp_real_t held = (sp_real_t)(v * sig[i].to_plant);
        FUZZ_REQUIRE(isfinite((double)held), "finite plant value");
        FUZZ_REQUIRE(memcmp(&emu->u[sig[i].slot], &held, sizeof held) == 0,
                     "held value is the decoded one");
        if (sig[i].min <= sig[i].max) {
            const double tol = 1e-6 * fabs(sig[i].scale) + 1e-12 * fabs(sig[i].max) +
                               1e-12 * fabs(sig[i].min);
            FUZZ_REQUIRE(v >= sig[i].min - tol && v <= sig[i].max + tol, "inside the range");
        }
    }
    return r;
}

static void well_formed(reader_t *r, sp_emu_t *emu, uint32_t *received)
{
    int mi = next_u8(r) % table.n_messages;
    const uint8_t mux_sel = next_u8(r);
    const sp_udbc_message_t *m = &msgs[mi];
    const sp_udbc_signal_t *sig = &sigs[m->first_signal];
    sp_can_frame_t f;
    int mux = -1;
    int has_mux = 0;
    if (!m->to_emulator) {
        return;
    }
    memset(&f, 0, sizeof f);
    f.id = m->id;
    f.flags = m->flags;
    f.len = m->len;
    for (int i = 0; i < m->n_signals; ++i) {
        has_mux |= sig[i].role == sp_udbc_mux;
    }
    if (has_mux) {
        /* the multiplexer value of one of its signals */
        for (int k = 0; k < m->n_signals; ++k) {
            const sp_udbc_signal_t *s = &sig[(mux_sel + k) % m->n_signals];
            if (s->role != sp_udbc_mux && s->mux_value >= 0) {
                mux = s->mux_value;
                break;
            }
        }
    }
    const sp_udbc_signal_t *checksum = NULL;
    for (int i = 0; i < m->n_signals; ++i) {
        const sp_udbc_signal_t *s = &sig[i];
        const double value = (double)(int8_t)next_u8(r) * 1.7;
        if (!present(s, mux)) {
            continue;
        }
        switch ((sp_udbc_role_t)s->role) {
        case sp_udbc_mux: sp_udbc_put_raw(s, (uint64_t)mux, f.data, f.len); break;
        case sp_udbc_counter:
            sp_udbc_put_raw(s, (uint64_t)emu->drive.udbc.last_counter[mi] + 1u, f.data, f.len);
            break;
        case sp_udbc_checksum: checksum = s; break;
        case sp_udbc_input:
        case sp_udbc_constant:
        case sp_udbc_output:
        default: (void)sp_udbc_encode(s, value, f.data, f.len); break;
        }
    }
    if (checksum != NULL) {
        sp_udbc_put_raw(checksum,
                        sp_udbc_crc8_sae_j1850(f.data, f.len, checksum->start_bit / 8u),
                        f.data, f.len);
    }
    const sp_rx_t got = check_receive(emu, &f, received);
    /* A float's own rounding may leave no value of its width inside a range finer than
     * it (a large offset): out_of_range is then the honest answer. */
    int fine_float = 0;
    for (int i = 0; i < m->n_signals; ++i) {
        fine_float |= sig[i].role == sp_udbc_input && present(&sig[i], mux) &&
                      (sig[i].encoding == sp_udbc_float32 || sig[i].encoding == sp_udbc_float64) &&
                      sig[i].min <= sig[i].max;
    }
    FUZZ_REQUIRE(got == sp_rx_trigger || got == sp_rx_command || got == sp_rx_not_finite ||
                     (fine_float && got == sp_rx_out_of_range),
                 "a well-formed frame is accepted");
}

static void check_step(sp_emu_t *emu)
{
    static sp_can_frame_t out[SP_EMU_MAX_FRAMES(SP_MAX_MASSES)];
    const size_t cap = (size_t)SP_EMU_MAX_FRAMES(emu->plant->n_masses);
    const size_t got = sp_emu_step(emu, out, cap);
    FUZZ_REQUIRE(got <= cap, "within SP_EMU_MAX_FRAMES");
    for (size_t i = 0; i < got; ++i) {
        const sp_can_frame_t *f = &out[i];
        int mi = -1;
        for (int m = 0; m < table.n_messages; ++m) {
            if (!msgs[m].to_emulator && msgs[m].id == f->id &&
                ((msgs[m].flags ^ f->flags) & SP_CAN_EXTENDED) == 0u) {
                mi = m;
            }
        }
        FUZZ_REQUIRE(mi >= 0, "a sent message");
        FUZZ_REQUIRE(f->len == msgs[mi].len, "its length");
        FUZZ_REQUIRE((f->flags & SP_CAN_FD) == (msgs[mi].flags & SP_CAN_FD), "its FD flag");
        const sp_udbc_signal_t *sig = &sigs[msgs[mi].first_signal];
        for (int k = 0; k < msgs[mi].n_signals; ++k) {
            if (sig[k].role == sp_udbc_checksum) {
                FUZZ_REQUIRE(sp_udbc_get_raw(&sig[k], f->data, f->len) ==
                                 sp_udbc_crc8_sae_j1850(f->data, f->len, sig[k].start_bit / 8u),
                             "checksum matches");
            }
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t r = {data, size, 0u};
    const sp_plant_t *plant = &plants[next_u8(&r) % COUNT(plants)];
    static sp_emu_t emu;
    static sp_real_t state[SP_STATE_LEN(3)];
    sp_udbc_fault_t fault = {sp_udbc_ok, -2, -2};
    sp_emu_config_t cfg;
    sp_emu_key_t key = sp_emu_key_none;

    read_table(&r);
    const sp_status_t checked = sp_udbc_check(&table, plant, &fault);
    sp_emu_config_default(&cfg);
    cfg.profile = sp_profile_udbc;
    cfg.udbc = &table;
    cfg.watchdog_timeout_s = pick(&r, timeouts, COUNT(timeouts));
    const int st = sp_emu_init(&emu, plant, &cfg, state, SP_STATE_LEN(3), &key);
    if (checked != SP_OK) {
        FUZZ_REQUIRE(checked == SP_ERR_ARGUMENT, "check status");
        FUZZ_REQUIRE((unsigned)fault.kind > 0u && fault.kind < sp_udbc_fault_count,
                     "a fault kind");
        FUZZ_REQUIRE(fault.message >= -1 && fault.message < table.n_messages, "message index");
        FUZZ_REQUIRE(fault.signal >= -1 && fault.signal < table.n_signals, "signal index");
        FUZZ_REQUIRE(st == SP_ERR_ARGUMENT && key == sp_emu_key_dbc, "init refuses it too");
        return 0;
    }
    if (st != SP_OK) {
        FUZZ_REQUIRE(key == sp_emu_key_watchdog_timeout, "only the watchdog key is left");
        return 0;
    }
    uint32_t received = 0u;
    while (r.pos < r.size) {
        const uint8_t op = next_u8(&r);
        switch (op % 4u) {
        case 0: {
            sp_can_frame_t f;
            const uint8_t sel = next_u8(&r);
            memset(&f, 0, sizeof f);
            if (sel == 0xFFu) {
                f.id = next_u32(&r);
            } else {
                f.id = msgs[sel % table.n_messages].id;
                f.flags = msgs[sel % table.n_messages].flags;
            }
            f.flags ^= next_u8(&r);
            f.len = (uint8_t)(next_u8(&r) % (SP_CAN_MAX_LEN + 1));
            for (unsigned i = 0; i < f.len; ++i) {
                f.data[i] = next_u8(&r);
            }
            (void)check_receive(&emu, &f, &received);
            break;
        }
        case 1: check_step(&emu); break;
        case 2: well_formed(&r, &emu, &received); break;
        default:
            if (table.n_signals > 0) {
                check_codec(&r);
            }
            break;
        }
    }
    return 0;
}
