/* The cia402 profile's frame decoding (CANopen slave: NMT, SDO server, SYNC, PDOs) under
 * arbitrary frame sequences, through the emulator core as the Linux shell uses it.
 *
 * Input layout (missing bytes read as zero):
 *   byte 0         node id: 1 + byte % 127
 *   byte 1         plant: 1 + byte % 4 masses
 *   byte 2         output_every: 1 + byte % 4
 *   then ops       op % 6 == 0: a raw frame (id 2 bytes & 0x7FF, flags, len % 9, 8 data
 *                  bytes); 1: an SDO request to the node (8 bytes: the command byte, an
 *                  index from a table of the dictionary's or 2 raw bytes, a sub, 4 data);
 *                  2: one step; 3: NMT [cs, node or 0]; 4: SYNC; 5: an RPDO to RPDO1's
 *                  identifier (len % 9, 8 data bytes)
 * Properties: every outcome is a valid sp_rx_t counted once; an SDO request (8 bytes, not
 * a client abort, node not stopped) is answered by exactly one 8-byte frame at 0x580+N
 * whose command byte is a server command specifier, an abort carrying a CiA 301 code
 * the server uses; no call produces more frames than its buffer macro; every frame is a
 * classic 11-bit one; torque reaches mass 1 only in OPERATION ENABLED and never beyond
 * 0x6072 of the rated torque (plus the load of 0x2010 sub 1); the drive is always in
 * a power state. */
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

#define MAX_N 4
static sp_plant_t plants[MAX_N];
static sp_real_t coeff[MAX_N][SP_COEFF_LEN(MAX_N)];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    static double work[SP_WORK_LEN(MAX_N)];
    sp_component_t comp[MAX_N];
    (void)argc;
    (void)argv;
    for (int n = 1; n <= MAX_N; ++n) {
        for (int i = 0; i < n; ++i) {
            comp[i].inertia_kg_m2 = i == 0 ? 0.012 : 0.03;
            comp[i].stiffness_nm_rad = i == 0 ? 0.0 : 850.0;
            comp[i].damping_nms_rad = i == 0 ? 0.0 : 0.35;
            comp[i].friction_nms_rad = 0.01;
            comp[i].gear_ratio = 0.0;
            comp[i].parent = 0;
            comp[i].backlash_rad = 0.0;
            comp[i].coulomb_nm = 0.0;
            comp[i].stiction_nm = 0.0;
        }
        sp_chain_t chain = {comp, n, 1}; /* as sixpole-emu builds a cia402 plant */
        FUZZ_REQUIRE(sp_plant_init(&plants[n - 1], &chain, 1e-3, sp_method_zoh, coeff[n - 1],
                                   SP_COEFF_LEN(MAX_N), work, SP_WORK_LEN(MAX_N), NULL) >= 0,
                     "test plant");
    }
    return 0;
}

/* Indices worth hitting: every object of the dictionary and its neighbours. */
static const uint16_t indices[] = {0x1000, 0x1001, 0x1005, 0x1006, 0x1008, 0x1016, 0x1017,
                                   0x1018, 0x1400, 0x1401, 0x1403, 0x1404, 0x1600, 0x1603,
                                   0x1800, 0x1802, 0x1A00, 0x1A03, 0x2000, 0x2001, 0x2002,
                                   0x2003, 0x2004, 0x2005, 0x2006, 0x2007, 0x2010, 0x2100,
                                   0x603F, 0x6007, 0x6040, 0x6041, 0x605A, 0x6060, 0x6061,
                                   0x6064, 0x606C, 0x6071, 0x6072, 0x6074, 0x6076, 0x6077,
                                   0x6087, 0x608F, 0x60B2, 0x6502, 0x0000, 0xFFFF};
#define N_INDICES (sizeof indices / sizeof indices[0])

static const uint32_t abort_codes[] = {0x05030000u, 0x05040001u, 0x06010002u, 0x06020000u,
                                       0x06040041u, 0x06040042u, 0x06070010u, 0x06090011u,
                                       0x06090030u, 0x08000022u};

static int known_abort(uint32_t code)
{
    for (size_t i = 0; i < sizeof abort_codes / sizeof abort_codes[0]; ++i) {
        if (abort_codes[i] == code) {
            return 1;
        }
    }
    return 0;
}

static uint32_t total(const sp_emu_t *emu)
{
    uint32_t t = 0u;
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        t += emu->counts.rx[i];
    }
    return t;
}

static void check_frames(const sp_can_frame_t *f, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        FUZZ_REQUIRE(f[i].id <= 0x7FFu && f[i].flags == 0u && f[i].len <= 8u,
                     "classic 11-bit frames only");
    }
}

/* After a step: the torque that step applied, in the state the step ran in (a frame
 * received since may have changed the state, not the torque already applied). */
static void check_drive(const sp_emu_t *emu)
{
    const sp_cia402_t *d = &emu->drive.cia402;
    double motor = (double)emu->u[SP_U_TORQUE(1)] - (double)d->load_nm[0];
    double limit = (double)d->max_permille * 1e-3 * emu->cfg.cia402.rated_torque_nm;

    if (d->state != (uint8_t)sp_cia402_operation_enabled) {
        FUZZ_REQUIRE(fabs(motor) <= 1e-6 * (1.0 + fabs((double)d->load_nm[0])),
                     "no torque outside operation enabled");
    }
    FUZZ_REQUIRE(fabs(motor) <= limit * (1.0 + 1e-6) + 1e-6 * (1.0 + fabs((double)d->load_nm[0])),
                 "torque within 0x6072");
}

static int sdo_answer_ok(const uint8_t *a)
{
    uint8_t cmd = a[0];
    switch (cmd >> 5) {
    case 0: return 1;                                  /* upload segment */
    case 1: return (cmd & 0xEFu) == 0x20u;             /* download segment response */
    case 2: return cmd == 0x41u || (cmd & 0xF3u) == 0x43u; /* initiate upload response */
    case 3: return cmd == 0x60u;                       /* initiate download response */
    case 4: return cmd == 0x80u && known_abort(sp_can_get_u32(a + 4));
    default: return 0;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t r = {data, size, 0u};
    sp_emu_config_t cfg;
    static sp_emu_t emu;
    static sp_real_t x[SP_STATE_LEN(MAX_N)];
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(MAX_N)];
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];
    unsigned node = 1u + next_u8(&r) % 127u;
    int n = 1 + next_u8(&r) % MAX_N;

    sp_emu_config_default(&cfg);
    cfg.profile = sp_profile_cia402;
    cfg.node_id = node;
    cfg.output_every = 1 + next_u8(&r) % 4;
    cfg.lockstep = 1;
    cfg.cia402.rated_torque_nm = 2.0;
    FUZZ_REQUIRE(sp_emu_init(&emu, &plants[n - 1], &cfg, x, SP_STATE_LEN(MAX_N), NULL) == SP_OK,
                 "a valid configuration");

    for (int ops = 0; ops < 512 && r.pos < r.size; ++ops) {
        uint8_t op = next_u8(&r) % 6u;
        sp_can_frame_t f;
        int sdo_request = 0;
        memset(&f, 0, sizeof f);
        switch (op) {
        case 0:
            f.id = (uint32_t)(next_u8(&r) | (next_u8(&r) << 8)) & 0x7FFu;
            f.flags = next_u8(&r) & 0x0Fu;
            f.len = next_u8(&r) % 9u;
            for (int i = 0; i < 8; ++i) {
                f.data[i] = next_u8(&r);
            }
            break;
        case 1: {
            uint8_t sel = next_u8(&r);
            uint16_t index = indices[sel % N_INDICES];
            f.id = 0x600u + node;
            f.len = 8u;
            f.data[0] = next_u8(&r);
            if (sel >= 0xF0u) {
                index = (uint16_t)(next_u8(&r) | (next_u8(&r) << 8));
            }
            f.data[1] = (uint8_t)index;
            f.data[2] = (uint8_t)(index >> 8);
            for (int i = 3; i < 8; ++i) {
                f.data[i] = next_u8(&r);
            }
            sdo_request = (f.data[0] >> 5) != 4u &&
                          emu.drive.cia402.nmt != (uint8_t)sp_co_nmt_stopped;
            break;
        }
        case 2: {
            size_t k = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(MAX_N));
            FUZZ_REQUIRE(k <= SP_EMU_MAX_FRAMES(MAX_N), "step frames within the buffer");
            check_frames(out, k);
            check_drive(&emu);
            continue;
        }
        case 3:
            f.id = 0u;
            f.len = 2u;
            f.data[0] = next_u8(&r);
            f.data[1] = (next_u8(&r) & 1u) ? (uint8_t)node : 0u;
            break;
        case 4:
            f.id = 0x80u;
            f.len = 0u;
            break;
        default:
            f.id = emu.drive.cia402.rpdo[0].cob_id & 0x7FFu;
            f.len = next_u8(&r) % 9u;
            for (int i = 0; i < 8; ++i) {
                f.data[i] = next_u8(&r);
            }
            break;
        }
        uint32_t before = total(&emu);
        sp_rx_t rx = sp_emu_receive(&emu, &f);
        FUZZ_REQUIRE((int)rx >= 0 && rx < sp_rx_count, "a valid outcome");
        FUZZ_REQUIRE(total(&emu) == before + 1u, "counted once");
        size_t got = sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
        check_frames(replies, got);
        if (sdo_request) {
            size_t answers = 0u;
            for (size_t i = 0; i < got; ++i) {
                if (replies[i].id == 0x580u + node) {
                    ++answers;
                    FUZZ_REQUIRE(replies[i].len == 8u && sdo_answer_ok(replies[i].data),
                                 "a server command specifier");
                }
            }
            FUZZ_REQUIRE(answers == 1u, "one answer per SDO request");
        }
        FUZZ_REQUIRE(emu.drive.cia402.state <= (uint8_t)sp_cia402_fault, "a power state");
    }
    return 0;
}
