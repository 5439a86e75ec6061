/* The emulator core's frame decoding (sp_emu_receive, native profile) under arbitrary
 * configurations and frames, built once per real-number variant.
 *
 * Input layout (every field optional: missing bytes read as zero):
 *   byte 0         plant: index into sizes[] below (mod its length)
 *   byte 1         profile bits: extended, fd, send_speed, send_elastic, send_shaft, lockstep
 *   bytes 2-5      base_id, little-endian
 *   byte 6         output_every, as a signed byte
 *   then 6 fields  speed_factor, moment_factor, torque_limit_nm, w0_limit_rad_s,
 *                  watchdog_timeout_s, watchdog_torque_nm: a selector byte, then the 8
 *                  bytes of an IEEE double (little-endian) when the selector is >= 0xF0,
 *                  else a value from a table of plausible ones (0 and negative included)
 *   then ops       op % 4 == 0 or 1: a raw frame (id 4 bytes, flags, len, 8 data bytes);
 *                  2: one sp_emu_step; 3: a well-formed command from sp_emu_encode_torque
 *                  or _w0 (mass byte, float32 value 4 bytes, counter byte)
 * Properties: sp_emu_init rejects a bad configuration naming its key; every outcome is a
 * valid sp_rx_t and is counted once, and no reply is queued (the native profile answers
 * nothing at once); a rejected frame changes nothing but its counter and
 * the REJECTED event; an accepted command holds exactly the float32 it carried, within
 * its limit; sp_emu_step writes none, the two status frames (outputs off) or
 * sp_emu_frames_per_output frames, of this profile's identifiers and lengths. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "sixpole/emu.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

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

static double next_double(reader_t *r)
{
    static const double plausible[] = {1e-4, 1e-3, 0.5, 1.0, 10.0, 1e3, 0.0, -1.0,
                                       1e-9, 2e5,  0.1, 3.4e38, 1e300, 5e-324};
    const uint8_t sel = next_u8(r);
    if (sel < 0xF0u) {
        return plausible[sel % (sizeof plausible / sizeof plausible[0])];
    }
    uint64_t bits = 0u;
    for (unsigned i = 0; i < 8u; ++i) {
        bits |= (uint64_t)next_u8(r) << (8u * i);
    }
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* The plant sizes fuzzed: every small chain, and the edges of the identifier block and of
 * the two-values-per-frame packing up to SP_MAX_MASSES. */
static const int sizes[] = {1, 2, 3, 4, 5, 6, 7, 8, 31, 32, SP_MAX_MASSES - 1, SP_MAX_MASSES};
#define N_SIZES (sizeof sizes / sizeof sizes[0])

/* One plant per size, built before fuzzing starts (LLVMFuzzerInitialize): plant set-up is
 * O(n^3) and not what is being fuzzed, and done inside an input it would count against
 * that input's time limit. */
static sp_plant_t plants[N_SIZES];

static void build_plant(size_t slot)
{
    static sp_real_t coeff[N_SIZES][SP_COEFF_LEN(SP_MAX_MASSES)];
    static double work[SP_WORK_LEN(SP_MAX_MASSES)];
    const int n = sizes[slot];
    sp_component_t k[SP_MAX_MASSES];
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
    const sp_chain_t chain = {k, n, 0};
    const int st = sp_plant_init(&plants[slot], &chain, 1e-3, sp_method_zoh, coeff[slot],
                                 SP_COEFF_LEN(SP_MAX_MASSES), work, SP_WORK_LEN(SP_MAX_MASSES),
                                 NULL);
    FUZZ_REQUIRE(st >= SP_OK, "harness plant");
}

int LLVMFuzzerInitialize(int *argc, char ***argv);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    for (size_t slot = 0; slot < N_SIZES; ++slot) {
        build_plant(slot);
    }
    return 0;
}

static void read_config(reader_t *r, sp_emu_config_t *cfg)
{
    sp_emu_config_default(cfg);
    FUZZ_REQUIRE(cfg->profile == sp_profile_native, "the default profile is native");
    const uint8_t bits = next_u8(r);
    cfg->extended = (bits & 0x01u) != 0u;
    cfg->fd = (bits & 0x02u) != 0u;
    cfg->send_speed = (bits & 0x04u) != 0u;
    cfg->send_elastic = (bits & 0x08u) != 0u;
    cfg->send_shaft = (bits & 0x10u) != 0u;
    cfg->lockstep = (bits & 0x20u) != 0u;
    cfg->base_id = next_u32(r);
    cfg->output_every = (int)(int8_t)next_u8(r);
    cfg->speed_factor = next_double(r);
    cfg->moment_factor = next_double(r);
    cfg->torque_limit_nm = next_double(r);
    cfg->w0_limit_rad_s = next_double(r);
    cfg->watchdog_timeout_s = next_double(r);
    cfg->watchdog_torque_nm = next_double(r);
}

static uint32_t saturating_inc(uint32_t v)
{
    return v == UINT32_MAX ? v : v + 1u;
}

static void check_receive(sp_emu_t *emu, const sp_can_frame_t *f, uint32_t *received)
{
    static sp_emu_t before;
    memcpy(&before, emu, sizeof before);
    const sp_rx_t r = sp_emu_receive(emu, f);
    FUZZ_REQUIRE((unsigned)r < (unsigned)sp_rx_count, "outcome in range");
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];
    FUZZ_REQUIRE(sp_emu_take_replies(emu, replies, SP_EMU_REPLY_MAX) == 0u,
                 "the native profile answers nothing at once");
    *received += 1u;
    uint32_t total = 0u;
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        total += emu->counts.rx[i];
    }
    FUZZ_REQUIRE(total == *received, "every frame counted once");
    const int n = emu->plant->n_masses;
    if (sp_emu_rx_rejected(r)) {
        before.counts.rx[r] = saturating_inc(before.counts.rx[r]);
        before.pending |= SP_EMU_ST_REJECTED;
        FUZZ_REQUIRE(memcmp(&before, emu, sizeof before) == 0,
                     "a rejected frame changes only its counter and the REJECTED event");
        return;
    }
    if (r == sp_rx_control) {
        return;
    }
    double value = 0.0;
    FUZZ_REQUIRE(sp_can_f32_value(sp_can_get_u32(f->data), &value) == 0, "finite command");
    const uint32_t offset = f->id - emu->cfg.base_id;
    const int slot = offset == SP_EMU_OFS_W0 ? SP_U_W0(n) : (int)offset;
    const double limit = slot == SP_U_W0(n) ? emu->cfg.w0_limit_rad_s : emu->cfg.torque_limit_nm;
    FUZZ_REQUIRE(fabs(value) <= limit, "accepted command within its limit");
    const sp_real_t held = (sp_real_t)value;
    FUZZ_REQUIRE(memcmp(&emu->u[slot], &held, sizeof held) == 0,
                 "held value is the command's float32");
    FUZZ_REQUIRE((r == sp_rx_motor) == (slot == 0), "CMD_TORQUE_1 is the motor command");
    FUZZ_REQUIRE(r == sp_rx_motor || r == sp_rx_command, "native outcomes only");
}

static void check_step(sp_emu_t *emu)
{
    static sp_can_frame_t out[SP_EMU_MAX_FRAMES(SP_MAX_MASSES) + 4];
    const int n = emu->plant->n_masses;
    const size_t cap = (size_t)SP_EMU_MAX_FRAMES(n);
    const size_t got = sp_emu_step(emu, out, cap);
    const size_t per_output = emu->output_on ? sp_emu_frames_per_output(&emu->cfg, n) : 2u;
    FUZZ_REQUIRE(got == 0u || got == per_output, "frame count");
    FUZZ_REQUIRE(got <= cap, "within SP_EMU_MAX_FRAMES");
    for (size_t i = 0; i < got; ++i) {
        const sp_can_frame_t *f = &out[i];
        FUZZ_REQUIRE(f->len <= SP_CAN_MAX_LEN, "frame length");
        FUZZ_REQUIRE(emu->cfg.fd || f->len <= SP_CAN_CLASSIC_LEN, "classic length");
        FUZZ_REQUIRE(((f->flags & SP_CAN_EXTENDED) != 0u) == (emu->cfg.extended != 0),
                     "identifier kind");
        FUZZ_REQUIRE(f->id >= emu->cfg.base_id && f->id - emu->cfg.base_id < SP_EMU_ID_SPAN,
                     "identifier in the block");
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t r = {data, size, 0u};
    const sp_plant_t *plant = &plants[next_u8(&r) % N_SIZES];
    const int n = plant->n_masses;
    sp_emu_config_t cfg;
    read_config(&r, &cfg);
    static sp_emu_t emu;
    static sp_real_t state[SP_STATE_LEN(SP_MAX_MASSES)];
    sp_emu_key_t key = sp_emu_key_none;
    const int st = sp_emu_init(&emu, plant, &cfg, state, SP_STATE_LEN(SP_MAX_MASSES), &key);
    if (st != SP_OK) {
        FUZZ_REQUIRE(st == SP_ERR_ARGUMENT || st == SP_ERR_COUNT, "init status");
        FUZZ_REQUIRE(key != sp_emu_key_none && (unsigned)key < (unsigned)sp_emu_key_count,
                     "a rejected configuration names its key");
        return 0;
    }
    uint32_t received = 0u;
    while (r.pos < r.size) {
        const uint8_t op = next_u8(&r);
        sp_can_frame_t f;
        memset(&f, 0, sizeof f);
        switch (op % 4u) {
        case 0:
        case 1:
            f.id = next_u32(&r);
            f.flags = next_u8(&r);
            f.len = next_u8(&r);
            for (unsigned i = 0; i < SP_CAN_CLASSIC_LEN; ++i) {
                f.data[i] = next_u8(&r);
            }
            check_receive(&emu, &f, &received);
            break;
        case 2:
            check_step(&emu);
            break;
        default: {
            const uint8_t which = next_u8(&r);
            const uint32_t bits = next_u32(&r);
            const uint8_t counter = next_u8(&r);
            double value = 0.0;
            if (sp_can_f32_value(bits, &value) != 0) {
                value = 0.0;
            }
            if (which % (unsigned)(n + 1) == (unsigned)n) {
                sp_emu_encode_w0(&emu.cfg, value, counter, &f);
            } else {
                sp_emu_encode_torque(&emu.cfg, 1 + (int)(which % (unsigned)(n + 1)), value,
                                     counter, &f);
            }
            check_receive(&emu, &f, &received);
            break;
        }
        }
    }
    return 0;
}
