/* The user-DBC profile (lib/src/emu/PROTOCOL.md, "User DBC") with frames only: the bit
 * codec against a reference that walks an explicit list of bit positions, the CRC against
 * published check values, the table check's faults, and the profile through sp_emu_*:
 * hold, every rejection, counters, checksums, multiplexing, the watchdog and the periods
 * of the sent messages. tests/system/test_udbc_cantools.py checks the codec against
 * cantools. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../check.h"
#include "sixpole/emu.h"

#define STEP_S 0.001
/* exact equality of doubles (-Wfloat-equal wants it spelled out) */
#define EQ(a, b) (!((a) < (b)) && !((a) > (b)))
#define N_MASSES 3

/* ---- reference codec: an explicit list of message bit positions ------------------- */

/* positions[j] is the message bit (byte * 8 + bit) of value bit j, j = 0 the least
 * significant. Intel: start, start + 1, ... Motorola: walk from the start bit (the most
 * significant) down the DBC's sawtooth: bit b of a byte is followed by b - 1, bit 0 by
 * bit 7 of the next byte; the list is then reversed. */
/* Returns the field's length (at most 64); pos[0..63] is filled whatever it is. */
static unsigned positions(const sp_udbc_signal_t *s, unsigned *pos)
{
    unsigned at = s->start_bit;
    unsigned walk[64];
    unsigned n = s->bits <= 64u ? s->bits : 64u;
    unsigned j;

    /* the sawtooth walk from the start bit, as far as any field could go */
    for (j = 0; j < 64u; ++j) {
        walk[j] = at;
        at = (at % 8u == 0u) ? at + 15u : at - 1u;
    }
    for (j = 0; j < 64u; ++j) {
        if (s->order == sp_udbc_little_endian) {
            pos[j] = s->start_bit + j;
        } else {
            pos[j] = walk[(n + 63u - j) % 64u];
        }
    }
    return n;
}

static uint64_t ref_get(const sp_udbc_signal_t *s, const uint8_t *data)
{
    unsigned pos[64];
    uint64_t v = 0u;
    unsigned j;

    unsigned n = positions(s, pos);
    for (j = 0; j < n; ++j) {
        v |= (uint64_t)(((unsigned)data[pos[j] / 8u] >> (pos[j] % 8u)) & 1u) << j;
    }
    return v;
}

/* The signal's bit map: 1 where the field is. */
static void ref_mask(const sp_udbc_signal_t *s, uint8_t *mask)
{
    unsigned pos[64];
    unsigned j;

    memset(mask, 0, SP_CAN_MAX_LEN);
    unsigned n = positions(s, pos);
    for (j = 0; j < n; ++j) {
        mask[pos[j] / 8u] = (uint8_t)(mask[pos[j] / 8u] | (1u << (pos[j] % 8u)));
    }
}

static uint64_t rng_state = 0x9E3779B97F4A7C15u;

static uint64_t rnd(void)
{
    /* xorshift64* */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 0x2545F4914F6CDD1Du;
}

static unsigned rnd_below(unsigned n)
{
    return (unsigned)(rnd() % n);
}

static uint64_t mask_bits(unsigned bits)
{
    return bits >= 64u ? UINT64_MAX : (((uint64_t)1 << bits) - 1u);
}

/* A random field that fits len bytes. */
static void random_field(sp_udbc_signal_t *s, unsigned len)
{
    unsigned first;
    memset(s, 0, sizeof *s);
    s->order = (uint8_t)rnd_below(2u);
    s->bits = (uint8_t)(1u + rnd_below(len * 8u < 64u ? len * 8u : 64u));
    first = rnd_below(len * 8u - s->bits + 1u);
    if (s->order == sp_udbc_little_endian) {
        s->start_bit = (uint16_t)first;
    } else {
        /* first is the field's MSB in Motorola linear order: back to the sawtooth */
        s->start_bit = (uint16_t)((first / 8u) * 8u + 7u - first % 8u);
    }
    s->scale = 1.0;
    s->min = 1.0;
    s->max = 0.0;
    s->mux_value = -1;
}

static void test_codec_round_trips(void)
{
    static const uint8_t lengths[] = {1, 2, 3, 8, 12, 20, 48, 64};
    int t;

    for (t = 0; t < 20000; ++t) {
        unsigned len = lengths[rnd_below(sizeof lengths)];
        sp_udbc_signal_t s;
        uint8_t data[SP_CAN_MAX_LEN];
        uint8_t before[SP_CAN_MAX_LEN];
        uint8_t mask[SP_CAN_MAX_LEN];
        uint64_t raw = rnd();
        unsigned i;
        int others_kept = 1;

        random_field(&s, len);
        for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
            data[i] = (uint8_t)rnd();
        }
        memcpy(before, data, sizeof data);
        /* get agrees with the reference on any data */
        CHECK(sp_udbc_get_raw(&s, data, len) == ref_get(&s, data));
        sp_udbc_put_raw(&s, raw, data, len);
        CHECK(sp_udbc_get_raw(&s, data, len) == (raw & mask_bits(s.bits)));
        CHECK(ref_get(&s, data) == (raw & mask_bits(s.bits)));
        ref_mask(&s, mask);
        for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
            others_kept &= ((data[i] ^ before[i]) & ~mask[i]) == 0;
        }
        CHECK(others_kept);
    }
}

/* The worked example of PROTOCOL.md: a 12-bit field at start bit 7 in both orders. */
static void test_codec_example(void)
{
    sp_udbc_signal_t s;
    uint8_t data[8] = {0};

    memset(&s, 0, sizeof s);
    s.bits = 12u;
    s.start_bit = 7u;
    s.order = sp_udbc_big_endian;
    sp_udbc_put_raw(&s, 0xABCu, data, 8u);
    CHECK(data[0] == 0xABu && data[1] == 0xC0u);
    memset(data, 0, sizeof data);
    s.start_bit = 4u;
    s.order = sp_udbc_little_endian;
    sp_udbc_put_raw(&s, 0xABCu, data, 8u);
    CHECK(data[0] == 0xC0u && data[1] == 0xABu);
    /* Motorola crossing into the next byte from the middle of one: start 3 (bits 3..0 of
     * byte 0, then 7..0 of byte 1) */
    memset(data, 0, sizeof data);
    s.start_bit = 3u;
    s.order = sp_udbc_big_endian;
    sp_udbc_put_raw(&s, 0xABCu, data, 8u);
    CHECK(data[0] == 0x0Au && data[1] == 0xBCu);
}

static void test_crc(void)
{
    /* check value of the CRC catalogue, and AUTOSAR's CRC library examples */
    static const uint8_t check[] = "123456789";
    static const uint8_t v1[] = {0x00, 0x00, 0x00, 0x00};
    static const uint8_t v2[] = {0xF2, 0x01, 0x83};
    static const uint8_t v3[] = {0x0F, 0xAA, 0x00, 0x55};
    static const uint8_t v4[] = {0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF};
    static const uint8_t v5[] = {0xFF, 0xFF, 0xFF, 0xFF};
    uint8_t with[10];

    CHECK(sp_udbc_crc8_sae_j1850(check, 9u, 9u) == 0x4Bu);
    CHECK(sp_udbc_crc8_sae_j1850(v1, sizeof v1, 99u) == 0x59u);
    CHECK(sp_udbc_crc8_sae_j1850(v2, sizeof v2, 99u) == 0x37u);
    CHECK(sp_udbc_crc8_sae_j1850(v3, sizeof v3, 99u) == 0x79u);
    CHECK(sp_udbc_crc8_sae_j1850(v4, sizeof v4, 99u) == 0xCBu);
    CHECK(sp_udbc_crc8_sae_j1850(v5, sizeof v5, 99u) == 0x74u);
    /* the skipped byte does not count, wherever it is */
    {
        static const uint8_t skipped[10] = {'1', '2', '3', '4', 'X', '5', '6', '7', '8', '9'};
        memcpy(with, skipped, sizeof skipped);
    }
    CHECK(sp_udbc_crc8_sae_j1850(with, 10u, 4u) == 0x4Bu);
}

static sp_udbc_signal_t integer(unsigned start, unsigned bits, int is_signed, double scale,
                                double offset)
{
    sp_udbc_signal_t s;
    memset(&s, 0, sizeof s);
    s.start_bit = (uint16_t)start;
    s.bits = (uint8_t)bits;
    s.order = sp_udbc_little_endian;
    s.encoding = (uint8_t)(is_signed ? sp_udbc_signed : sp_udbc_unsigned);
    s.role = sp_udbc_constant;
    s.mux_value = -1;
    s.scale = scale;
    s.offset = offset;
    s.min = 1.0;
    s.max = 0.0;
    s.to_plant = 1.0;
    return s;
}

static double decoded(const sp_udbc_signal_t *s, const uint8_t *data)
{
    double v = -12345.0;
    CHECK(sp_udbc_decode(s, data, SP_CAN_MAX_LEN, &v) == SP_OK);
    return v;
}

static void test_values(void)
{
    uint8_t d[SP_CAN_MAX_LEN] = {0};
    sp_udbc_signal_t s = integer(0, 8, 0, 1.0, 0.0);
    sp_udbc_signal_t g = integer(8, 16, 1, 0.5, 0.0);
    sp_udbc_signal_t w = integer(0, 64, 0, 1.0, 0.0);
    sp_udbc_signal_t v = integer(0, 64, 1, 1.0, 0.0);
    sp_udbc_signal_t f = integer(0, 32, 0, 2.0, 1.0);
    int t;

    /* rounding half away from zero, both signs */
    CHECK(sp_udbc_encode(&s, 2.5, d, 8u) == 0u && d[0] == 3u);
    CHECK(sp_udbc_encode(&g, -1.25, d, 8u) == 0u && sp_udbc_get_raw(&g, d, 8u) == 0xFFFDu);
    CHECK(EQ(decoded(&g, d), -1.5));
    CHECK(sp_udbc_encode(&g, 1.25, d, 8u) == 0u && EQ(decoded(&g, d), 1.5));
    CHECK(sp_udbc_encode(&s, 0.4999999999999999, d, 8u) == 0u && d[0] == 0u);
    /* the raw range saturates and counts */
    CHECK(sp_udbc_encode(&s, 300.0, d, 8u) == 1u && d[0] == 255u);
    CHECK(sp_udbc_encode(&s, -1.0, d, 8u) == 1u && d[0] == 0u);
    CHECK(sp_udbc_encode(&s, 255.4, d, 8u) == 0u && d[0] == 255u);
    CHECK(sp_udbc_encode(&g, 1e9, d, 8u) == 1u && EQ(decoded(&g, d), 32767.0 * 0.5));
    CHECK(sp_udbc_encode(&g, -1e9, d, 8u) == 1u && EQ(decoded(&g, d), -32768.0 * 0.5));
    CHECK(sp_udbc_encode(&g, (double)INFINITY, d, 8u) == 1u && EQ(decoded(&g, d), 32767.0 * 0.5));
    CHECK(sp_udbc_encode(&w, 1e30, d, 8u) == 1u && sp_udbc_get_raw(&w, d, 8u) == UINT64_MAX);
    CHECK(sp_udbc_encode(&w, 18446744073709549568.0, d, 8u) == 0u &&
          sp_udbc_get_raw(&w, d, 8u) == 18446744073709549568u);
    CHECK(sp_udbc_encode(&v, -1e30, d, 8u) == 1u &&
          sp_udbc_get_raw(&v, d, 8u) == (uint64_t)1 << 63);
    CHECK(EQ(decoded(&v, d), -9223372036854775808.0));
    CHECK(sp_udbc_encode(&v, 1e30, d, 8u) == 1u &&
          sp_udbc_get_raw(&v, d, 8u) == UINT64_MAX >> 1);
    /* a DBC range saturates on the raw grid inside it */
    s.scale = 0.1;
    s.min = 0.0;
    s.max = 20.05;
    CHECK(sp_udbc_encode(&s, 20.05, d, 8u) == 1u && d[0] == 200u);
    CHECK(sp_udbc_encode(&s, 20.0, d, 8u) == 0u && d[0] == 200u);
    CHECK(sp_udbc_encode(&s, -3.0, d, 8u) == 1u && d[0] == 0u);
    s.max = 20.0;
    CHECK(sp_udbc_encode(&s, 20.0, d, 8u) == 0u && d[0] == 200u);
    CHECK(sp_udbc_encode(&s, 20.04, d, 8u) == 1u && d[0] == 200u);
    /* NaN: the invalid raw value of each encoding */
    s = integer(0, 8, 0, 1.0, 0.0);
    CHECK(sp_udbc_encode(&s, (double)NAN, d, 8u) == 1u && d[0] == 0xFFu);
    CHECK(sp_udbc_encode(&g, (double)NAN, d, 8u) == 1u && sp_udbc_get_raw(&g, d, 8u) == 0x8000u);
    f.encoding = sp_udbc_float32;
    CHECK(sp_udbc_encode(&f, (double)NAN, d, 8u) == 1u && sp_udbc_get_raw(&f, d, 8u) == 0x7FC00000u);
    CHECK(sp_udbc_decode(&f, d, 8u, &f.initial) == SP_ERR_NUMERIC);
    /* float32: phys = raw * scale + offset, with the float's rounding */
    CHECK(sp_udbc_encode(&f, 8.0, d, 8u) == 0u && sp_udbc_get_raw(&f, d, 8u) == 0x40600000u);
    CHECK(EQ(decoded(&f, d), 8.0));
    CHECK(sp_udbc_encode(&f, 1e300, d, 8u) == 1u && sp_udbc_get_raw(&f, d, 8u) == 0x7F7FFFFFu);
    /* a float rounded beyond the range goes one float step back inside: 0.1 as float32
     * is 0.100000001490116..., above a max of 0.1 */
    f.scale = 1.0;
    f.offset = 0.0;
    f.min = 0.0;
    f.max = 0.1;
    CHECK(sp_udbc_encode(&f, 0.1, d, 8u) == 0u && sp_udbc_get_raw(&f, d, 8u) == 0x3DCCCCCCu);
    CHECK(decoded(&f, d) <= 0.1);
    f.min = -0.1;
    f.max = 0.0;
    CHECK(sp_udbc_encode(&f, -0.1, d, 8u) == 0u && sp_udbc_get_raw(&f, d, 8u) == 0xBDCCCCCCu);
    f.scale = -1.0;
    CHECK(sp_udbc_encode(&f, -0.1, d, 8u) == 0u && sp_udbc_get_raw(&f, d, 8u) == 0x3DCCCCCCu);
    CHECK(decoded(&f, d) >= -0.1);
    /* float64: bit-exact round trips of random values, and known patterns */
    v.encoding = sp_udbc_float64;
    CHECK(sp_udbc_encode(&v, 1.0, d, 8u) == 0u &&
          sp_udbc_get_raw(&v, d, 8u) == 0x3FF0000000000000u);
    CHECK(sp_udbc_encode(&v, -2.5, d, 8u) == 0u &&
          sp_udbc_get_raw(&v, d, 8u) == 0xC004000000000000u);
    CHECK(sp_udbc_encode(&v, 4.9406564584124654e-324, d, 8u) == 0u &&
          sp_udbc_get_raw(&v, d, 8u) == 1u);
    CHECK(sp_udbc_encode(&v, (double)NAN, d, 8u) == 1u &&
          sp_udbc_get_raw(&v, d, 8u) == 0x7FF8000000000000u);
    for (t = 0; t < 5000; ++t) {
        uint64_t bits = rnd();
        double x;
        sp_udbc_put_raw(&v, bits, d, 8u);
        if (((bits >> 52) & 0x7FFu) == 0x7FFu) {
            CHECK(sp_udbc_decode(&v, d, 8u, &x) == SP_ERR_NUMERIC);
            continue;
        }
        x = decoded(&v, d);
        memset(d, 0, 8u);
        CHECK(sp_udbc_encode(&v, x, d, 8u) == 0u);
        CHECK(sp_udbc_get_raw(&v, d, 8u) == bits || (EQ(x, 0.0) && (bits << 1) == 0u));
    }
}

static void test_range(void)
{
    sp_udbc_signal_t s = integer(0, 12, 1, 0.5, 10.0);
    double lo;
    double hi;

    sp_udbc_range(&s, &lo, &hi);
    CHECK(EQ(lo, -2048.0 * 0.5 + 10.0) && EQ(hi, 2047.0 * 0.5 + 10.0));
    s.scale = -0.5;
    sp_udbc_range(&s, &lo, &hi);
    CHECK(EQ(lo, -2047.0 * 0.5 + 10.0) && EQ(hi, 2048.0 * 0.5 + 10.0));
    s.min = 0.0;
    s.max = 100.0;
    sp_udbc_range(&s, &lo, &hi);
    CHECK(EQ(lo, 0.0) && EQ(hi, 100.0));
}

/* ---- a layout for the profile --------------------------------------------------- */

enum {
    M_CMD = 0,  /* received, trigger: Motorola, tau_1, tau_2, w_0, counter, CRC */
    M_LOAD,     /* received, 29-bit, multiplexed: 0 -> tau_3, 1 -> none mapped but a constant */
    M_SPEED,    /* sent every 2 steps: w_1 in rpm (Motorola), counter, CRC */
    M_MUXED,    /* sent every step, CAN FD: mux 3 -> M_1, mux 5 -> Mc_2 and theta_3 */
    M_COUNT
};

static sp_udbc_signal_t sigs[24];
static sp_udbc_message_t msgs[M_COUNT];
static sp_udbc_table_t table;

static sp_udbc_signal_t field(unsigned order, unsigned start, unsigned bits, unsigned encoding,
                              unsigned role, int slot, double scale, double offset)
{
    sp_udbc_signal_t s;
    memset(&s, 0, sizeof s);
    s.start_bit = (uint16_t)start;
    s.bits = (uint8_t)bits;
    s.order = (uint8_t)order;
    s.encoding = (uint8_t)encoding;
    s.role = (uint8_t)role;
    s.mux_value = -1;
    s.scale = scale;
    s.offset = offset;
    s.min = 1.0;
    s.max = 0.0;
    s.to_plant = 1.0;
    s.slot = slot;
    return s;
}

#define RPM (2.0 * 3.14159265358979323846 / 60.0)

static void make_table(void)
{
    int n = 0;
    memset(msgs, 0, sizeof msgs);
    /* CMD 0x10, 8 bytes */
    msgs[M_CMD].id = 0x10u;
    msgs[M_CMD].len = 8u;
    msgs[M_CMD].to_emulator = 1u;
    msgs[M_CMD].trigger = 1u;
    msgs[M_CMD].checksum = sp_udbc_crc8_sae_j1850_kind;
    msgs[M_CMD].first_signal = (uint16_t)n;
    sigs[n] = field(sp_udbc_big_endian, 7, 16, sp_udbc_signed, sp_udbc_input, SP_U_TORQUE(1),
                    0.01, 0.0);
    sigs[n].min = -100.0;
    sigs[n++].max = 100.0;
    sigs[n++] = field(sp_udbc_big_endian, 23, 16, sp_udbc_signed, sp_udbc_input,
                      SP_U_TORQUE(2), 0.01, 0.0);
    sigs[n++] = field(sp_udbc_big_endian, 39, 12, sp_udbc_unsigned, sp_udbc_input,
                      SP_U_W0(N_MASSES), 0.1, -200.0);
    sigs[n++] = field(sp_udbc_big_endian, 51, 4, sp_udbc_unsigned, sp_udbc_counter, 0, 1.0, 0.0);
    sigs[n++] = field(sp_udbc_big_endian, 63, 8, sp_udbc_unsigned, sp_udbc_checksum, 0, 1.0,
                      0.0);
    msgs[M_CMD].n_signals = (uint16_t)(n - msgs[M_CMD].first_signal);
    /* LOAD 0x1ABCDE0 (29-bit), 4 bytes, Intel, mux switch byte 0 */
    msgs[M_LOAD].id = 0x1ABCDE0u;
    msgs[M_LOAD].flags = SP_CAN_EXTENDED;
    msgs[M_LOAD].len = 4u;
    msgs[M_LOAD].to_emulator = 1u;
    msgs[M_LOAD].first_signal = (uint16_t)n;
    sigs[n++] = field(sp_udbc_little_endian, 0, 8, sp_udbc_unsigned, sp_udbc_mux, 0, 1.0, 0.0);
    sigs[n] = field(sp_udbc_little_endian, 8, 32 - 8, sp_udbc_signed, sp_udbc_input,
                    SP_U_TORQUE(3), 0.001, 0.0);
    sigs[n++].mux_value = 0;
    sigs[n] = field(sp_udbc_little_endian, 8, 8, sp_udbc_unsigned, sp_udbc_constant, 0, 1.0,
                    0.0);
    sigs[n++].mux_value = 1;
    msgs[M_LOAD].n_signals = (uint16_t)(n - msgs[M_LOAD].first_signal);
    /* SPEED 0x20, 8 bytes, every 2 steps */
    msgs[M_SPEED].id = 0x20u;
    msgs[M_SPEED].len = 8u;
    msgs[M_SPEED].period_s = 2.0 * STEP_S;
    msgs[M_SPEED].checksum = sp_udbc_crc8_sae_j1850_kind;
    msgs[M_SPEED].first_signal = (uint16_t)n;
    sigs[n] = field(sp_udbc_big_endian, 7, 16, sp_udbc_signed, sp_udbc_output,
                    SP_Y_SPEED(N_MASSES, 1), 0.5, 0.0);
    sigs[n++].to_plant = RPM;
    sigs[n] = field(sp_udbc_big_endian, 23, 8, sp_udbc_unsigned, sp_udbc_constant, 0, 1.0, 0.0);
    sigs[n++].initial = 0x5A;
    sigs[n++] = field(sp_udbc_little_endian, 52, 4, sp_udbc_unsigned, sp_udbc_counter, 0, 1.0,
                      0.0);
    sigs[n++] = field(sp_udbc_little_endian, 56, 8, sp_udbc_unsigned, sp_udbc_checksum, 0, 1.0,
                      0.0);
    msgs[M_SPEED].n_signals = (uint16_t)(n - msgs[M_SPEED].first_signal);
    /* MUXED 0x21, CAN FD 12 bytes, every step */
    msgs[M_MUXED].id = 0x21u;
    msgs[M_MUXED].flags = SP_CAN_FD;
    msgs[M_MUXED].len = 12u;
    msgs[M_MUXED].period_s = STEP_S;
    msgs[M_MUXED].first_signal = (uint16_t)n;
    sigs[n] = field(sp_udbc_little_endian, 0, 64, sp_udbc_float64, sp_udbc_output,
                    SP_Y_ELASTIC(N_MASSES, 2), 1.0, 0.0);
    sigs[n++].mux_value = 5;
    sigs[n] = field(sp_udbc_little_endian, 32, 32, sp_udbc_float32, sp_udbc_output,
                    SP_Y_SHAFT(N_MASSES, 1), 1.0, 0.0);
    sigs[n++].mux_value = 3;
    sigs[n] = field(sp_udbc_little_endian, 0, 32, sp_udbc_signed, sp_udbc_output,
                    SP_Y_ANGLE(N_MASSES, 3), 1e-4, 0.0);
    sigs[n++].mux_value = 3;
    sigs[n++] = field(sp_udbc_little_endian, 64, 8, sp_udbc_unsigned, sp_udbc_mux, 0, 1.0, 0.0);
    sigs[n++] = field(sp_udbc_little_endian, 72, 3, sp_udbc_unsigned, sp_udbc_counter, 0, 1.0,
                      0.0);
    msgs[M_MUXED].n_signals = (uint16_t)(n - msgs[M_MUXED].first_signal);
    table.messages = msgs;
    table.n_messages = M_COUNT;
    table.signals = sigs;
    table.n_signals = n;
}

typedef struct {
    sp_component_t comp[N_MASSES];
    sp_chain_t chain;
    sp_plant_t plant;
    sp_real_t coeff[SP_COEFF_LEN(N_MASSES)];
    sp_real_t x[SP_STATE_LEN(N_MASSES)];
    double work[SP_WORK_LEN(N_MASSES)];
} rig_t;

static rig_t rig;

static void make_plant(int angles)
{
    static const sp_component_t comp[N_MASSES] = {
        {0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0},
        {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0},
        {0.050, 400.0, 0.2, 0.02, 0.0, 0, 0.0, 0.0, 0.0}};
    memcpy(rig.comp, comp, sizeof comp);
    rig.chain.components = rig.comp;
    rig.chain.n_masses = N_MASSES;
    rig.chain.angles = angles;
    CHECK(sp_plant_init(&rig.plant, &rig.chain, STEP_S, sp_method_zoh, rig.coeff,
                        SP_COEFF_LEN(N_MASSES), rig.work, SP_WORK_LEN(N_MASSES), NULL) >= 0);
}

static sp_udbc_fault_t fault_of(void)
{
    sp_udbc_fault_t f = {sp_udbc_ok, -2, -2};
    (void)sp_udbc_check(&table, &rig.plant, &f);
    return f;
}

#define EXPECT_FAULT(kind_, msg_, sig_)                                                  \
    do {                                                                                 \
        sp_udbc_fault_t f_ = fault_of();                                                 \
        CHECK(f_.kind == (kind_) && f_.message == (msg_) && f_.signal == (sig_));        \
        if (f_.kind != (kind_)) {                                                        \
            printf("  got %s %d %d\n", sp_udbc_fault_name(f_.kind), f_.message, f_.signal); \
        }                                                                                \
        make_table();                                                                    \
    } while (0)

static void test_check(void)
{
    int cmd0;
    int load0;
    int speed0;
    int mux0;

    make_plant(1);
    make_table();
    cmd0 = msgs[M_CMD].first_signal;
    load0 = msgs[M_LOAD].first_signal;
    speed0 = msgs[M_SPEED].first_signal;
    mux0 = msgs[M_MUXED].first_signal;
    CHECK(sp_udbc_check(&table, &rig.plant, NULL) == SP_OK);
    CHECK(sp_udbc_check(NULL, &rig.plant, NULL) == SP_ERR_ARGUMENT);
    CHECK(strcmp(sp_udbc_fault_name(sp_udbc_fault_overlap), "overlap") == 0);
    CHECK(strcmp(sp_udbc_fault_name(sp_udbc_fault_count), "unknown fault") == 0);

    table.n_messages = 0;
    EXPECT_FAULT(sp_udbc_fault_table, -1, -1);
    table.n_messages = SP_UDBC_MAX_MESSAGES + 1;
    EXPECT_FAULT(sp_udbc_fault_table, -1, -1);
    msgs[M_CMD].id = 0x800u;
    EXPECT_FAULT(sp_udbc_fault_message, M_CMD, -1);
    msgs[M_LOAD].id = 0x20000000u;
    EXPECT_FAULT(sp_udbc_fault_message, M_LOAD, -1);
    msgs[M_CMD].len = 9u;
    EXPECT_FAULT(sp_udbc_fault_message, M_CMD, -1);
    msgs[M_MUXED].len = 13u;
    EXPECT_FAULT(sp_udbc_fault_message, M_MUXED, -1);
    msgs[M_SPEED].period_s = 0.0;
    EXPECT_FAULT(sp_udbc_fault_message, M_SPEED, -1);
    msgs[M_SPEED].trigger = 1u;
    EXPECT_FAULT(sp_udbc_fault_message, M_SPEED, -1);
    msgs[M_CMD].flags = SP_CAN_REMOTE;
    EXPECT_FAULT(sp_udbc_fault_message, M_CMD, -1);
    msgs[M_MUXED].n_signals = (uint16_t)(msgs[M_MUXED].n_signals + 1);
    EXPECT_FAULT(sp_udbc_fault_message, M_MUXED, -1);
    /* fields inside the message, both orders */
    sigs[cmd0 + 2].start_bit = 56u + 7u; /* Motorola 12 bits from byte 7 run past byte 7 */
    EXPECT_FAULT(sp_udbc_fault_bits, M_CMD, cmd0 + 2);
    sigs[speed0 + 3].start_bit = 57u;
    EXPECT_FAULT(sp_udbc_fault_bits, M_SPEED, speed0 + 3);
    sigs[load0 + 1].bits = 0u;
    EXPECT_FAULT(sp_udbc_fault_bits, M_LOAD, load0 + 1);
    sigs[cmd0].order = 2u;
    EXPECT_FAULT(sp_udbc_fault_bits, M_CMD, cmd0);
    sigs[mux0 + 1].bits = 31u;
    EXPECT_FAULT(sp_udbc_fault_encoding, M_MUXED, mux0 + 1);
    sigs[cmd0].bits = 1u;
    EXPECT_FAULT(sp_udbc_fault_encoding, M_CMD, cmd0);
    sigs[cmd0].encoding = 9u;
    EXPECT_FAULT(sp_udbc_fault_encoding, M_CMD, cmd0);
    sigs[cmd0 + 1].scale = 0.0;
    EXPECT_FAULT(sp_udbc_fault_scale, M_CMD, cmd0 + 1);
    sigs[speed0].to_plant = (double)INFINITY;
    EXPECT_FAULT(sp_udbc_fault_scale, M_SPEED, speed0);
    sigs[speed0 + 1].initial = (double)NAN;
    EXPECT_FAULT(sp_udbc_fault_scale, M_SPEED, speed0 + 1);
    sigs[cmd0 + 2].min = 0.05; /* w_0 at 0.1 per bit, offset -200: no raw value gives it */
    sigs[cmd0 + 2].max = 0.05;
    EXPECT_FAULT(sp_udbc_fault_scale, M_CMD, cmd0 + 2);
    sigs[cmd0 + 2].min = 0.1; /* one raw value does */
    sigs[cmd0 + 2].max = 0.1;
    CHECK(sp_udbc_check(&table, &rig.plant, NULL) == SP_OK);
    make_table();
    sigs[cmd0 + 2].slot = SP_NU(N_MASSES);
    EXPECT_FAULT(sp_udbc_fault_slot, M_CMD, cmd0 + 2);
    sigs[cmd0 + 1].slot = SP_U_TORQUE(1); /* two inputs of one frame on tau_1 */
    EXPECT_FAULT(sp_udbc_fault_slot, M_CMD, cmd0 + 1);
    sigs[speed0].slot = SP_NY(N_MASSES);
    EXPECT_FAULT(sp_udbc_fault_slot, M_SPEED, speed0);
    sigs[cmd0].role = sp_udbc_output;
    EXPECT_FAULT(sp_udbc_fault_role, M_CMD, cmd0);
    sigs[speed0].role = sp_udbc_input;
    EXPECT_FAULT(sp_udbc_fault_role, M_SPEED, speed0);
    sigs[cmd0 + 1].role = 17u;
    EXPECT_FAULT(sp_udbc_fault_role, M_CMD, cmd0 + 1);
    sigs[speed0 + 1].role = sp_udbc_counter; /* a second counter */
    sigs[speed0 + 1].bits = 4u;
    EXPECT_FAULT(sp_udbc_fault_role, M_SPEED, speed0 + 2);
    sigs[cmd0 + 3].bits = 1u;
    EXPECT_FAULT(sp_udbc_fault_bits, M_CMD, cmd0 + 3);
    sigs[cmd0 + 3].encoding = sp_udbc_signed;
    EXPECT_FAULT(sp_udbc_fault_encoding, M_CMD, cmd0 + 3);
    msgs[M_MUXED].checksum = sp_udbc_crc8_sae_j1850_kind;
    EXPECT_FAULT(sp_udbc_fault_checksum, M_MUXED, -1);
    msgs[M_CMD].checksum = sp_udbc_no_checksum;
    EXPECT_FAULT(sp_udbc_fault_checksum, M_CMD, cmd0 + 4);
    msgs[M_CMD].checksum = 2u;
    EXPECT_FAULT(sp_udbc_fault_message, M_CMD, -1);
    sigs[speed0 + 3].start_bit = 55u; /* Intel 8 bits from bit 55: not byte-aligned */
    EXPECT_FAULT(sp_udbc_fault_checksum, M_SPEED, speed0 + 3);
    sigs[cmd0 + 4].start_bit = 56u; /* Motorola 8 bits need the byte's bit 7 */
    EXPECT_FAULT(sp_udbc_fault_bits, M_CMD, cmd0 + 4);
    sigs[load0].role = sp_udbc_constant;
    EXPECT_FAULT(sp_udbc_fault_mux, M_LOAD, -1);
    sigs[load0].mux_value = 0;
    EXPECT_FAULT(sp_udbc_fault_mux, M_LOAD, load0);
    sigs[mux0].mux_value = 256;
    EXPECT_FAULT(sp_udbc_fault_mux, M_MUXED, mux0);
    sigs[mux0 + 3].bits = 2u;
    EXPECT_FAULT(sp_udbc_fault_mux, M_MUXED, mux0);
    sigs[mux0 + 3].bits = 16u;
    EXPECT_FAULT(sp_udbc_fault_mux, M_MUXED, mux0 + 3);
    sigs[mux0 + 2].mux_value = -2;
    EXPECT_FAULT(sp_udbc_fault_mux, M_MUXED, mux0 + 2);
    /* overlap: within one multiplexer value, and against an unmultiplexed signal; none
     * between two values */
    sigs[mux0].mux_value = 3; /* float64 at 0..63 and float32 at 32..63 under 3 */
    EXPECT_FAULT(sp_udbc_fault_overlap, M_MUXED, mux0 + 1);
    sigs[mux0 + 4].start_bit = 66u; /* counter over the switch */
    EXPECT_FAULT(sp_udbc_fault_overlap, M_MUXED, mux0 + 4);
    sigs[cmd0 + 3].start_bit = 44u; /* Motorola counter 44..41 under w_0's 47..44 */
    EXPECT_FAULT(sp_udbc_fault_overlap, M_CMD, cmd0 + 3);
    msgs[M_SPEED].id = 0x10u;
    EXPECT_FAULT(sp_udbc_fault_duplicate, M_SPEED, -1);
    msgs[M_LOAD].flags = 0u;
    msgs[M_LOAD].id = 0x10u;
    EXPECT_FAULT(sp_udbc_fault_duplicate, M_LOAD, -1);
    msgs[M_SPEED].id = 0x10u; /* the same number as CMD, the other kind: fine */
    msgs[M_SPEED].flags = SP_CAN_EXTENDED;
    CHECK(sp_udbc_check(&table, &rig.plant, NULL) == SP_OK);
    make_table();
    /* angles: an output slot of theta needs a plant with angles */
    make_plant(0);
    EXPECT_FAULT(sp_udbc_fault_slot, M_MUXED, mux0 + 2);
    make_plant(1);
    /* frames per step: 2 + 1 now; 15 mux values more go over 16 */
    {
        int i;
        sp_udbc_signal_t extra[16];
        sp_udbc_signal_t all[40];
        memcpy(all, sigs, (size_t)table.n_signals * sizeof sigs[0]);
        for (i = 0; i < 14; ++i) {
            extra[i] = field(sp_udbc_little_endian, 80, 8, sp_udbc_unsigned, sp_udbc_constant,
                             0, 1.0, 0.0);
            extra[i].mux_value = (int16_t)(10 + i);
            all[table.n_signals + i] = extra[i];
        }
        msgs[M_MUXED].n_signals = (uint16_t)(msgs[M_MUXED].n_signals + 13);
        table.signals = all;
        table.n_signals += 13;
        CHECK(sp_udbc_check(&table, &rig.plant, NULL) == SP_OK);
        msgs[M_MUXED].n_signals = (uint16_t)(msgs[M_MUXED].n_signals + 1);
        table.n_signals += 1;
        EXPECT_FAULT(sp_udbc_fault_frames, M_MUXED, -1);
    }
}

/* ---- the profile through the emulator ---------------------------------------------- */

static sp_emu_t emu;
static uint8_t cmd_counter;

static void start(double watchdog_s)
{
    sp_emu_config_t cfg;
    sp_emu_key_t key = sp_emu_key_none;

    make_plant(1);
    make_table();
    sp_emu_config_default(&cfg);
    cfg.profile = sp_profile_udbc;
    cfg.udbc = &table;
    cfg.watchdog_timeout_s = watchdog_s;
    cfg.watchdog_torque_nm = 0.25;
    CHECK(sp_emu_init(&emu, &rig.plant, &cfg, rig.x, SP_STATE_LEN(N_MASSES), &key) == SP_OK);
    cmd_counter = 0u;
}

/* CMD with physical values, encoded with the reference bit positions (not the codec). */
static void ref_put(const sp_udbc_signal_t *s, uint64_t raw, uint8_t *data)
{
    unsigned pos[64];
    unsigned j;

    unsigned n = positions(s, pos);
    for (j = 0; j < n; ++j) {
        uint8_t bit = (uint8_t)(1u << (pos[j] % 8u));
        data[pos[j] / 8u] =
            (uint8_t)(((raw >> j) & 1u) ? (data[pos[j] / 8u] | bit) : (data[pos[j] / 8u] & ~bit));
    }
}

static void crc_byte(sp_can_frame_t *f, unsigned at)
{
    /* bitwise CRC-8, polynomial x^8 + x^4 + x^3 + x^2 + 1, MSB first, init and xorout 0xFF,
     * over the frame without byte `at` */
    unsigned crc = 0xFFu;
    unsigned i;
    unsigned b;
    for (i = 0; i < f->len; ++i) {
        if (i == at) {
            continue;
        }
        for (b = 0; b < 8u; ++b) {
            unsigned in = ((unsigned)f->data[i] >> (7u - b)) & 1u;
            unsigned top = (crc >> 7) & 1u;
            crc = (crc << 1) & 0xFFu;
            if (top ^ in) {
                crc ^= 0x1Du;
            }
        }
    }
    f->data[at] = (uint8_t)(crc ^ 0xFFu);
}

static sp_can_frame_t cmd_frame(int16_t t1_raw, int16_t t2_raw, uint16_t w0_raw, uint8_t cnt)
{
    sp_can_frame_t f;
    const sp_udbc_signal_t *s = &sigs[msgs[M_CMD].first_signal];
    memset(&f, 0, sizeof f);
    f.id = 0x10u;
    f.len = 8u;
    ref_put(&s[0], (uint16_t)t1_raw, f.data);
    ref_put(&s[1], (uint16_t)t2_raw, f.data);
    ref_put(&s[2], w0_raw, f.data);
    ref_put(&s[3], cnt, f.data);
    crc_byte(&f, 7u);
    return f;
}

static sp_can_frame_t load_frame(uint8_t mux, int32_t raw)
{
    sp_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = 0x1ABCDE0u;
    f.flags = SP_CAN_EXTENDED;
    f.len = 4u;
    f.data[0] = mux;
    f.data[1] = (uint8_t)((uint32_t)raw & 0xFFu);
    f.data[2] = (uint8_t)(((uint32_t)raw >> 8) & 0xFFu);
    f.data[3] = (uint8_t)(((uint32_t)raw >> 16) & 0xFFu);
    return f;
}

static int same_inputs(const sp_real_t *a, const sp_real_t *b)
{
    int i;
    for (i = 0; i < SP_NU(N_MASSES); ++i) {
        if (fabs((double)a[i] - (double)b[i]) > 0.0) {
            return 0;
        }
    }
    return 1;
}

static void test_receive(void)
{
    sp_real_t held[SP_NU(N_MASSES)];
    sp_can_frame_t f;
    uint32_t checks;

    start(0.0);
    CHECK(emu.tripped == 0);
    f = cmd_frame(1234, -500, 2500, 3);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK(sp_emu_rx_triggers(&emu, sp_rx_trigger) == 1);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 12.34, 1e-5);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(2)], -5.0, 1e-5);
    CHECK_CLOSE(emu.u[SP_U_W0(N_MASSES)], 50.0, 1e-4);
    memcpy(held, emu.u, sizeof held);

    /* each rejection changes nothing */
    f = cmd_frame(1234, -500, 2500, 3);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_counter_repeat);
    f = cmd_frame(1, 1, 1, 3u + 8u); /* 8 ahead in 4 bits: half the circle, stale */
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_counter_stale);
    f = cmd_frame(1, 1, 1, 2);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_counter_stale);
    f = cmd_frame(10001, 1, 1, 4); /* 100.01 N m, max 100 */
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_out_of_range);
    f = cmd_frame(1, 1, 1, 4);
    f.data[7] ^= 0x01u;
    checks = emu.drive.udbc.bad_checksum;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_bad_checksum);
    CHECK(emu.drive.udbc.bad_checksum == checks + 1u);
    CHECK(emu.counts.rx[sp_rx_bad_checksum] == 1u);
    f = cmd_frame(1, 1, 1, 4);
    f.data[2] ^= 0x40u; /* a flipped data bit */
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_bad_checksum);
    f = cmd_frame(1, 1, 1, 4);
    f.len = 7u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length);
    f = cmd_frame(1, 1, 1, 4);
    f.flags = SP_CAN_FD;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length);
    f = cmd_frame(1, 1, 1, 4);
    f.flags = SP_CAN_REMOTE;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length);
    f = cmd_frame(1, 1, 1, 4);
    f.flags = SP_CAN_EXTENDED;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_unknown_id);
    f.flags = 0u;
    f.id = 0x20u; /* a message the emulator sends */
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_unknown_id);
    CHECK(same_inputs(held, emu.u));
    CHECK(emu.drive.udbc.rejected_by_message[M_CMD] == 9u);
    CHECK(emu.drive.udbc.rx_by_message[M_CMD] == 1u);
    /* gaps are fine: 3 -> 10 is 7 ahead (of 16) */
    f = cmd_frame(-10000, 0, 0, 10);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], -100.0, 1e-5);
    CHECK_CLOSE(emu.u[SP_U_W0(N_MASSES)], -200.0, 1e-4);
    /* the counter wraps mod 16 */
    f = cmd_frame(0, 0, 0, 1);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);

    /* multiplexed: 0 carries tau_3, 1 nothing mapped but is a value in use, 2 unmapped */
    f = load_frame(0, -123456);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command);
    CHECK(sp_emu_rx_triggers(&emu, sp_rx_command) == 0);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(3)], -123.456, 1e-4);
    memcpy(held, emu.u, sizeof held);
    f = load_frame(1, 777);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command);
    CHECK(same_inputs(held, emu.u));
    f = load_frame(2, 777);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_bad_command);
    CHECK(same_inputs(held, emu.u));
    CHECK(sp_emu_rx_rejected(sp_rx_bad_checksum) == 1);
    CHECK(strcmp(sp_emu_rx_name(sp_rx_bad_checksum), "bad_checksum") == 0);
}

static void test_not_finite(void)
{
    /* a float input: NaN and infinity rejected, a finite value beyond a range too */
    sp_can_frame_t f;
    sp_udbc_signal_t *t3;

    start(0.0);
    t3 = &sigs[msgs[M_LOAD].first_signal + 1];
    t3->encoding = sp_udbc_float32;
    t3->start_bit = 0u;
    t3->bits = 32u;
    sigs[msgs[M_LOAD].first_signal].start_bit = 32u; /* switch after it */
    sigs[msgs[M_LOAD].first_signal + 2].start_bit = 0u;
    msgs[M_LOAD].len = 5u;
    t3->scale = 1.0;
    t3->min = -10.0;
    t3->max = 10.0;
    CHECK(sp_udbc_check(&table, &rig.plant, NULL) == SP_OK);
    memset(&f, 0, sizeof f);
    f.id = 0x1ABCDE0u;
    f.flags = SP_CAN_EXTENDED;
    f.len = 5u;
    sp_can_put_u32(f.data, 0x7FC00000u);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_not_finite);
    sp_can_put_u32(f.data, 0xFF800000u);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_not_finite);
    sp_can_put_u32(f.data, sp_can_f32_bits(10.5));
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_out_of_range);
    sp_can_put_u32(f.data, sp_can_f32_bits(-9.5));
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(3)], -9.5, 1e-6);
    CHECK(emu.counts.rx[sp_rx_not_finite] == 2u && emu.counts.rx[sp_rx_out_of_range] == 1u);
}

static void test_watchdog(void)
{
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(N_MASSES)];
    sp_can_frame_t f;
    sp_can_frame_t load;
    int k;

    start(0.0035); /* 4 steps */
    CHECK(emu.tripped == 1);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 0.25, 1e-6);
    load = load_frame(0, 5000);
    CHECK(sp_emu_receive(&emu, &load) == sp_rx_command); /* not a trigger: stays tripped */
    CHECK(emu.tripped == 1);
    f = cmd_frame(500, 600, 2100, 9);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK(emu.tripped == 0);
    for (k = 0; k < 4; ++k) {
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
        CHECK(emu.tripped == 0);
        CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 5.0, 1e-5);
    }
    (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
    CHECK(emu.tripped == 1 && emu.counts.watchdog_trips == 1u);
    /* the trigger message's torques: motor to the watchdog torque, tau_2 to zero; its w_0
     * and the other message's tau_3 are held */
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 0.25, 1e-6);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(2)], 0.0, 0.0);
    CHECK_CLOSE(emu.u[SP_U_W0(N_MASSES)], 10.0, 1e-4);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(3)], 5.0, 1e-5);
    /* unsynchronised: the same counter again is accepted */
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK(emu.tripped == 0);
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 5.0, 1e-5);
    /* reset: tripped again, unsynchronised, step 0 */
    sp_emu_reset(&emu);
    CHECK(emu.tripped == 1 && emu.step == 0u);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK(emu.drive.udbc.rx_by_message[M_CMD] == 3u);
}

/* Decodes a sent field with the reference positions. */
static int64_t ref_signed(const sp_udbc_signal_t *s, const uint8_t *data)
{
    uint64_t raw = ref_get(s, data);
    unsigned top = s->bits > 0u ? s->bits - 1u : 0u;
    if ((raw >> top) & 1u) {
        return -(int64_t)((~raw & mask_bits(s->bits)) + 1u);
    }
    return (int64_t)raw;
}

static void test_send(void)
{
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(N_MASSES)];
    sp_can_frame_t f;
    const sp_udbc_signal_t *sp = &sigs[msgs[M_SPEED].first_signal];
    const sp_udbc_signal_t *mx = &sigs[msgs[M_MUXED].first_signal];
    unsigned speed_count = 0u;
    unsigned mux_count = 0u;
    uint32_t k;

    start(0.0);
    f = cmd_frame(2000, -1500, 2000, 1);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    for (k = 0; k < 40u; ++k) {
        size_t n = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
        size_t i = 0u;
        if (k % 2u == 0u) {
            sp_can_frame_t check;
            double rpm = (double)emu.y[SP_Y_SPEED(N_MASSES, 1)] / RPM;
            CHECK(n == 3u);
            CHECK(out[0].id == 0x20u && out[0].len == 8u && out[0].flags == 0u);
            /* within half a scaled unit (0.5 rpm per bit) */
            CHECK_CLOSE((double)ref_signed(&sp[0], out[0].data) * 0.5, rpm, 0.25 + 1e-9);
            CHECK(ref_get(&sp[1], out[0].data) == 0x5Au);
            CHECK(ref_get(&sp[2], out[0].data) == (speed_count++ & 0xFu));
            check = out[0];
            crc_byte(&check, 7u);
            CHECK(check.data[7] == out[0].data[7]);
            i = 1u;
        } else {
            CHECK(n == 2u);
        }
        /* the multiplexed message: value 3 then 5, one counter across both */
        CHECK(out[i].id == 0x21u && out[i].len == 12u &&
              out[i].flags == (SP_CAN_FD | SP_CAN_BRS));
        CHECK(ref_get(&mx[3], out[i].data) == 3u);
        CHECK(ref_get(&mx[4], out[i].data) == (mux_count++ & 7u));
        {
            double v;
            CHECK(sp_can_f32_value((uint32_t)ref_get(&mx[1], out[i].data), &v) == SP_OK);
            CHECK_CLOSE(v, emu.y[SP_Y_SHAFT(N_MASSES, 1)],
                        fabs((double)emu.y[SP_Y_SHAFT(N_MASSES, 1)]) * 1e-7);
            CHECK_CLOSE((double)ref_signed(&mx[2], out[i].data) * 1e-4,
                        emu.y[SP_Y_ANGLE(N_MASSES, 3)], 0.5e-4 + 1e-12);
        }
        CHECK(out[i + 1u].id == 0x21u && ref_get(&mx[3], out[i + 1u].data) == 5u);
        CHECK(ref_get(&mx[4], out[i + 1u].data) == (mux_count++ & 7u));
        {
            uint64_t bits = ref_get(&mx[0], out[i + 1u].data);
            double want = (double)emu.y[SP_Y_ELASTIC(N_MASSES, 2)];
            int biased = (int)((bits >> 52) & 0x7FFu);
            double got = biased == 0 ? 0.0
                                     : ldexp((double)((bits & mask_bits(52)) |
                                                      ((uint64_t)1 << 52)),
                                             biased - 1075);
            if ((bits >> 63) != 0u) {
                got = -got;
            }
            CHECK_CLOSE(got, want, fabs(want) * 1e-15);
            /* nothing but the counter after the switch */
            CHECK((out[i + 1u].data[9] & 0xF8u) == 0u && out[i + 1u].data[10] == 0u &&
                  out[i + 1u].data[11] == 0u);
        }
    }
    CHECK(fabs((double)emu.y[SP_Y_SPEED(N_MASSES, 1)]) > 1.0); /* something moved */
    /* a short buffer: what does not fit is dropped and counted */
    while (emu.step % 2u != 0u) {
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
    }
    CHECK(sp_emu_step(&emu, out, 1u) == 1u && out[0].id == 0x20u);
    CHECK(emu.counts.tx_dropped == 2u);
}

static void test_saturation_and_nan(void)
{
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(N_MASSES)];
    sp_can_frame_t f;
    const sp_udbc_signal_t *sp = &sigs[msgs[M_SPEED].first_signal];

    start(0.0);
    /* a huge torque drives w_1 beyond 16 bits of 0.5 rpm (16383 rpm) */
    f = cmd_frame(10000, 0, 2000, 1);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    while (fabs((double)emu.y[SP_Y_SPEED(N_MASSES, 1)]) / RPM < 16384.0 && emu.step < 100000u) {
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
    }
    while (emu.step % 2u != 0u) {
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
    }
    {
        uint32_t before = emu.counts.saturations;
        (void)sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(N_MASSES));
        CHECK(ref_signed(&sp[0], out[0].data) == 32767);
        CHECK(emu.counts.saturations == before + 1u);
        CHECK((emu.pending & SP_EMU_ST_SATURATED) != 0u);
    }
}

int main(void)
{
    test_codec_example();
    test_codec_round_trips();
    test_crc();
    test_values();
    test_range();
    test_check();
    test_receive();
    test_not_finite();
    test_watchdog();
    test_send();
    test_saturation_and_nan();
    return check_report("test_udbc");
}
