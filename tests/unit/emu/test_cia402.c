/* Tests of the CANopen slave and CiA 402 drive with frames only: a small SDO client
 * written here from CiA 301 (expedited and segmented, both directions) reads and writes
 * the dictionary, NMT commands drive the state, a master's remapping sequence changes the
 * PDOs, and SYNC-driven steps of a real two-mass plant check the lockstep contract,
 * torque scaling, the power state machine and the fault reactions of a silent master. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "canopen.h"
#include "emu_internal.h"

static int failures;
static int checks;

#define CHECK(cond, ...)                                                              \
    do {                                                                              \
        ++checks;                                                                     \
        if (!(cond)) {                                                                \
            ++failures;                                                               \
            fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);  \
            fprintf(stderr, __VA_ARGS__);                                             \
            fputc('\n', stderr);                                                      \
        }                                                                             \
    } while (0)

#define NODE 5u

static int same(double a, double b)
{
    return !(a < b) && !(a > b);
}
#define STEP_S 1e-3
#define PI 3.14159265358979323846

/* ------------------------------------------------------------ the test bench ----- */

static sp_component_t comp[2];
static sp_plant_t plant;
static sp_real_t coeff[SP_COEFF_LEN(2)];
static sp_real_t x[SP_STATE_LEN(2)];
static sp_real_t u[SP_NU(2)];
static sp_real_t y[SP_NY(2)];
static double work[SP_WORK_LEN(2)];
static sp_cia402_t d;
static sp_cia402_config_t cfg;
static co_io_t io;
static uint32_t k_next;
static sp_can_frame_t out[16];
static size_t n_out;

/* The angles the plant view reports (tests set them): mass i at i x turns turns plus the
 * same fraction. */
static long turns_of[2];
static double fraction_of[2];

static void set_angles(long turns, double fraction)
{
    turns_of[0] = turns;
    turns_of[1] = 2 * turns;
    fraction_of[0] = fraction;
    fraction_of[1] = fraction;
}

static void make_plant(void)
{
    sp_chain_t chain;
    sp_diag_t diag;
    int i;

    for (i = 0; i < 2; ++i) {
        comp[i].inertia_kg_m2 = (i == 0) ? 0.012 : 0.030;
        comp[i].stiffness_nm_rad = (i == 0) ? 0.0 : 850.0;
        comp[i].damping_nms_rad = (i == 0) ? 0.0 : 0.35;
        comp[i].friction_nms_rad = (i == 0) ? 0.002 : 0.01;
        comp[i].gear_ratio = 0.0;
        comp[i].parent = 0;
        comp[i].backlash_rad = 0.0;
        comp[i].coulomb_nm = 0.0;
        comp[i].stiction_nm = 0.0;
    }
    chain.components = comp;
    chain.n_masses = 2;
    chain.angles = 1;
    if (sp_plant_init(&plant, &chain, STEP_S, sp_method_zoh, coeff, sizeof coeff / sizeof coeff[0],
                      work, sizeof work / sizeof work[0], &diag) < 0) {
        fprintf(stderr, "sp_plant_init failed\n");
        exit(2);
    }
}

static void power_on(void)
{
    sp_cia402_param_t param;

    sp_cia402_config_default(&cfg);
    cfg.rated_torque_nm = 2.5;
    if (co_check(&cfg, NODE, &plant, &param) != 0) {
        fprintf(stderr, "co_check: %s\n", sp_cia402_param_name(param));
        exit(2);
    }
    sp_state_zero(&plant, x);
    memset(u, 0, sizeof u);
    memset(y, 0, sizeof y);
    co_power_on(&d, &cfg, NODE, &plant);
    io.plant = &plant;
    io.y = y;
    io.step = 0u;
    io.turns = turns_of;
    io.fraction = fraction_of;
    k_next = 0u;
    set_angles(0, 0.0);
}

static sp_co_rx_t send(uint32_t id, const uint8_t *data, uint8_t len, uint8_t flags)
{
    sp_can_frame_t f;

    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    f.flags = flags;
    if (data != NULL) {
        memcpy(f.data, data, len);
    }
    return co_receive(&d, &io, &f, out, sizeof out / sizeof out[0], &n_out);
}

/* One step as the emulator runs it; returns the motor torque applied (N m). */
static double step(void)
{
    double torque = co_before_step(&d);
    u[SP_U_TORQUE(1)] = (sp_real_t)torque;
    sp_step(&plant, x, u, y);
    io.step = k_next;
    n_out = co_after_step(&d, &io, k_next, out, sizeof out / sizeof out[0]);
    k_next += 1u;
    return torque;
}

static const sp_can_frame_t *find(uint32_t id)
{
    size_t i;
    for (i = 0; i < n_out; ++i) {
        if (out[i].id == id) {
            return &out[i];
        }
    }
    return NULL;
}

static void nmt(uint8_t cs, uint8_t node)
{
    uint8_t data[2];
    data[0] = cs;
    data[1] = node;
    (void)send(0u, data, 2u, 0u);
}

static sp_co_rx_t sync_frame(void)
{
    return send(0x80u, NULL, 0u, 0u);
}

/* ------------------------------------------------------------ an SDO client ------ */

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Sends one request; returns the answer's data or NULL when none came. */
static const uint8_t *sdo(const uint8_t *req)
{
    const sp_can_frame_t *a;
    (void)send(0x600u + NODE, req, 8u, 0u);
    a = find(0x580u + NODE);
    return a != NULL ? a->data : NULL;
}

static void header(uint8_t *req, uint8_t cmd, uint16_t index, uint8_t sub)
{
    memset(req, 0, 8);
    req[0] = cmd;
    req[1] = (uint8_t)index;
    req[2] = (uint8_t)(index >> 8);
    req[3] = sub;
}

/* Upload: returns 0 with the value in buf, the abort code, or 1 for a protocol error. */
static uint32_t upload(uint16_t index, uint8_t sub, uint8_t *buf, size_t *len)
{
    uint8_t req[8];
    const uint8_t *a;
    uint32_t size;
    uint8_t toggle = 0u;

    header(req, 0x40u, index, sub);
    a = sdo(req);
    if (a == NULL) {
        return 1u;
    }
    if (a[0] == 0x80u) {
        return le32(a + 4);
    }
    if ((a[0] & 0xE3u) == 0x43u) {
        *len = 4u - ((a[0] >> 2) & 3u);
        memcpy(buf, a + 4, *len);
        return 0u;
    }
    if (a[0] != 0x41u) {
        return 1u;
    }
    size = le32(a + 4);
    *len = 0u;
    for (;;) {
        size_t n;
        memset(req, 0, 8);
        req[0] = (uint8_t)(0x60u | ((unsigned)toggle << 4));
        a = sdo(req);
        if (a == NULL || (a[0] & 0xE0u) != 0u || ((a[0] >> 4) & 1u) != toggle) {
            return a != NULL && a[0] == 0x80u ? le32(a + 4) : 1u;
        }
        n = 7u - ((a[0] >> 1) & 7u);
        memcpy(buf + *len, a + 1, n);
        *len += n;
        toggle ^= 1u;
        if ((a[0] & 1u) != 0u) {
            break;
        }
    }
    return *len == size ? 0u : 1u;
}

static uint32_t download(uint16_t index, uint8_t sub, const uint8_t *buf, size_t len,
                         int segmented)
{
    uint8_t req[8];
    const uint8_t *a;
    size_t done = 0u;
    uint8_t toggle = 0u;

    if (!segmented && len <= 4u) {
        header(req, (uint8_t)(0x23u | ((4u - len) << 2)), index, sub);
        memcpy(req + 4, buf, len);
        a = sdo(req);
        if (a == NULL) {
            return 1u;
        }
        return a[0] == 0x80u ? le32(a + 4) : (a[0] == 0x60u ? 0u : 1u);
    }
    header(req, 0x21u, index, sub);
    req[4] = (uint8_t)len;
    a = sdo(req);
    if (a == NULL || a[0] != 0x60u) {
        return a != NULL && a[0] == 0x80u ? le32(a + 4) : 1u;
    }
    do {
        size_t n = len - done < 7u ? len - done : 7u;
        memset(req, 0, 8);
        req[0] = (uint8_t)(((unsigned)toggle << 4) | ((7u - n) << 1) |
                           (done + n == len ? 1u : 0u));
        memcpy(req + 1, buf + done, n);
        a = sdo(req);
        if (a == NULL) {
            return 1u;
        }
        if (a[0] == 0x80u) {
            return le32(a + 4);
        }
        if (a[0] != (uint8_t)(0x20u | ((unsigned)toggle << 4))) {
            return 1u;
        }
        done += n;
        toggle ^= 1u;
    } while (done < len);
    return 0u;
}

static uint32_t read_u(uint16_t index, uint8_t sub, uint32_t *v)
{
    uint8_t buf[SP_CO_VALUE_MAX];
    size_t len = 0u;
    size_t i;
    uint32_t abort = upload(index, sub, buf, &len);

    *v = 0u;
    for (i = 0; abort == 0u && i < len && i < 4u; ++i) {
        *v |= (uint32_t)buf[i] << (8u * i);
    }
    return abort;
}

static uint32_t get(uint16_t index, uint8_t sub)
{
    uint32_t v;
    uint32_t abort = read_u(index, sub, &v);
    CHECK(abort == 0u, "read 0x%04X:%u aborted 0x%08lX", index, sub, (unsigned long)abort);
    return v;
}

static uint32_t write_n(uint16_t index, uint8_t sub, uint32_t v, size_t len)
{
    uint8_t buf[4];
    size_t i;
    for (i = 0; i < 4u; ++i) {
        buf[i] = (uint8_t)(v >> (8u * i));
    }
    return download(index, sub, buf, len, 0);
}

static void put(uint16_t index, uint8_t sub, uint32_t v, size_t len)
{
    uint32_t abort = write_n(index, sub, v, len);
    CHECK(abort == 0u, "write 0x%04X:%u = 0x%lX aborted 0x%08lX", index, sub, (unsigned long)v,
          (unsigned long)abort);
}

/* ------------------------------------------------------------ tests -------------- */

static void test_boot_and_heartbeat(void)
{
    const sp_can_frame_t *f;
    int beats = 0;
    int i;

    power_on();
    (void)step();
    f = find(0x700u + NODE);
    CHECK(n_out >= 2u && out[0].id == 0x700u + NODE && out[0].len == 1u && out[0].data[0] == 0u,
          "boot-up first (%u frames)", (unsigned)n_out);
    CHECK(n_out >= 2u && out[1].id == 0x700u + NODE && out[1].data[0] == 0x7Fu,
          "heartbeat of step 0 in PRE-OPERATIONAL");
    (void)f;
    for (i = 1; i < 350; ++i) {
        (void)step();
        f = find(0x700u + NODE);
        if (f != NULL) {
            CHECK(k_next - 1u == 100u * (uint32_t)(beats + 1), "heartbeat at step %lu",
                  (unsigned long)(k_next - 1u));
            ++beats;
        }
    }
    CHECK(beats == 3, "100 ms heartbeats in 350 steps: %d", beats);
    put(0x1017, 0, 20u, 2u);
    nmt(0x01u, NODE);
    beats = 0;
    for (i = 0; i < 100; ++i) {
        (void)step();
        f = find(0x700u + NODE);
        if (f != NULL) {
            CHECK(f->data[0] == 0x05u && (k_next - 1u) % 20u == 0u, "operational beat");
            ++beats;
        }
    }
    CHECK(beats == 5, "20 ms heartbeats over 100 steps: %d", beats);
}

static void test_sdo_expedited_and_aborts(void)
{
    uint8_t req[8];
    const uint8_t *a;
    uint32_t v;

    power_on();
    CHECK(get(0x1000, 0) == 0x00020192u, "device type");
    CHECK(get(0x6502, 0) == 0x208u, "supported modes");
    CHECK(get(0x6076, 0) == 2500u, "rated torque in mN m");
    CHECK(get(0x608F, 1) == 65536u && get(0x608F, 2) == 1u, "encoder resolution");
    CHECK(get(0x1018, 0) == 4u, "identity count");
    CHECK(get(0x6041, 0) == 0x0240u, "statusword switch on disabled: 0x%lX",
          (unsigned long)get(0x6041, 0));

    /* The expedited answer's command byte names the size. */
    header(req, 0x40u, 0x6060, 0);
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x4Fu, "1-byte upload answers 0x4F");
    header(req, 0x40u, 0x6041, 0);
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x4Bu, "2-byte upload answers 0x4B");
    header(req, 0x40u, 0x1000, 0);
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x43u && a[1] == 0x00u && a[2] == 0x10u, "4-byte upload 0x43");

    CHECK(read_u(0x5FFF, 0, &v) == 0x06020000u, "missing object");
    CHECK(read_u(0x1018, 9, &v) == 0x06090011u, "missing sub-index");
    CHECK(read_u(0x2000, 3, &v) == 0x06090011u, "mass 3 of a two-mass plant");
    CHECK(write_n(0x6041, 0, 6u, 2u) == 0x06010002u, "statusword is read-only");
    CHECK(write_n(0x1000, 0, 6u, 4u) == 0x06010002u, "device type is constant");
    CHECK(write_n(0x6040, 0, 6u, 4u) == 0x06070010u, "controlword with 4 bytes");
    CHECK(write_n(0x6040, 0, 6u, 1u) == 0x06070010u, "controlword with 1 byte");
    CHECK(write_n(0x6060, 0, 7u, 1u) == 0x06090030u, "mode 7 is not supported");
    CHECK(write_n(0x6060, 0, 0xFFu, 1u) == 0x06090030u, "mode -1 is not supported");
    CHECK(write_n(0x6007, 0, 4u, 2u) == 0x06090030u, "abort option 4");
    CHECK(write_n(0x605A, 0, 3u, 2u) == 0x06090030u, "quick stop option 3");
    CHECK(get(0x2007, 0) == 0x06090030u, "last abort code kept");
    put(0x6060, 0, 10u, 1u);
    CHECK(get(0x6061, 0) == 10u, "mode display follows");
    put(0x6071, 0, (uint32_t)(uint16_t)-250, 2u);
    CHECK(get(0x6071, 0) == 0xFF06u, "negative target torque round trip");

    /* A download without a size indication takes the object's own length. */
    header(req, 0x22u, 0x6072, 0);
    req[4] = 0x2Cu;
    req[5] = 0x01u;
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x60u && get(0x6072, 0) == 300u, "unsized expedited download");

    header(req, 0xA0u, 0x1000, 0); /* block upload */
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x80u && le32(a + 4) == 0x05040001u, "block transfer refused");
    header(req, 0x60u, 0, 0); /* upload segment without a transfer */
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x80u && le32(a + 4) == 0x05040001u, "stray segment");
    header(req, 0x80u, 0x1000, 0); /* the client's abort takes no answer */
    a = sdo(req);
    CHECK(a == NULL, "abort not answered");
    CHECK(send(0x600u + NODE, req, 7u, 0u) == sp_co_rx_wrong_length && n_out == 0u,
          "short SDO request ignored");
    CHECK(d.counts.sdo_aborts == 13u, "aborts counted: %lu", (unsigned long)d.counts.sdo_aborts);
}

static void test_sdo_segmented(void)
{
    static const char name[] = "sixpole CiA 402 drive";
    static const char label[] = "test bench, axis 3 (load)";
    uint8_t buf[SP_CO_VALUE_MAX + 8];
    uint8_t req[8];
    const uint8_t *a;
    size_t len = 0u;

    power_on();
    CHECK(upload(0x1008, 0, buf, &len) == 0u && len == strlen(name) &&
              memcmp(buf, name, len) == 0,
          "segmented upload of the device name");
    CHECK(download(0x2100, 0, (const uint8_t *)label, strlen(label), 1) == 0u,
          "segmented download");
    CHECK(upload(0x2100, 0, buf, &len) == 0u && len == strlen(label) &&
              memcmp(buf, label, len) == 0,
          "label read back");
    CHECK(download(0x2100, 0, (const uint8_t *)"ax", 2u, 1) == 0u &&
              upload(0x2100, 0, buf, &len) == 0u && len == 2u && memcmp(buf, "ax", 2) == 0,
          "a short string answers expedited");
    memset(buf, 'x', sizeof buf);
    CHECK(download(0x2100, 0, buf, SP_CO_VALUE_MAX + 1u, 1) == 0x06070010u, "too long");
    CHECK(download(0x1008, 0, buf, 8u, 1) == 0x06010002u, "device name is constant");

    /* A toggle bit out of order aborts the transfer. */
    header(req, 0x40u, 0x1008, 0);
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x41u, "segmented upload starts");
    memset(req, 0, 8);
    req[0] = 0x70u; /* toggle 1 first */
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x80u && le32(a + 4) == 0x05030000u, "toggle error");
    memset(req, 0, 8);
    req[0] = 0x60u;
    a = sdo(req);
    CHECK(a != NULL && a[0] == 0x80u && le32(a + 4) == 0x05040001u, "transfer was ended");

    /* A segmented download of a numeric object works like an expedited one. */
    buf[0] = 0x34u;
    buf[1] = 0x12u;
    CHECK(download(0x6087, 0, (const uint8_t[]){0x10, 0x27, 0, 0}, 4u, 1) == 0u &&
              get(0x6087, 0) == 10000u,
          "segmented download of a number");
    CHECK(download(0x6087, 0, buf, 2u, 1) == 0x06070010u, "segmented, wrong length");
}

static void test_nmt(void)
{
    uint8_t req[8];
    uint32_t v;

    power_on();
    put(0x6060, 0, 4u, 1u);
    put(0x1801, 2, 5u, 1u);
    nmt(0x02u, 0u); /* all nodes: stopped */
    CHECK(d.nmt == sp_co_nmt_stopped, "stopped");
    header(req, 0x40u, 0x1000, 0);
    CHECK(sdo(req) == NULL && d.counts.rx[sp_co_rx_bad_state] == 1u, "no SDO when stopped");
    CHECK(sync_frame() == sp_co_rx_bad_state, "no SYNC when stopped");
    nmt(0x80u, NODE);
    CHECK(d.nmt == sp_co_nmt_pre_operational && read_u(0x1000, 0, &v) == 0u, "pre-operational");
    nmt(0x01u, NODE + 1u);
    CHECK(d.nmt == sp_co_nmt_pre_operational && d.counts.rx[sp_co_rx_unknown_id] == 1u,
          "another node's command");
    nmt(0x07u, NODE);
    CHECK(d.counts.rx[sp_co_rx_bad_command] == 1u, "unknown command specifier");
    CHECK(send(0u, req, 3u, 0u) == sp_co_rx_wrong_length, "NMT with three bytes");

    nmt(0x82u, NODE); /* reset communication */
    CHECK(n_out == 1u && out[0].id == 0x700u + NODE && out[0].data[0] == 0u, "boot-up at once");
    CHECK(get(0x1801, 2) == 1u && get(0x6060, 0) == 4u, "communication objects only");
    put(0x1801, 2, 5u, 1u);
    nmt(0x81u, NODE); /* reset node */
    CHECK(n_out == 1u && out[0].id == 0x700u + NODE, "boot-up after reset node");
    CHECK(get(0x1801, 2) == 1u && get(0x6060, 0) == 0u, "everything back to power-on");
    CHECK(d.counts.rx[sp_co_rx_nmt] == 4u, "NMT frames counted: %lu",
          (unsigned long)d.counts.rx[sp_co_rx_nmt]);
}

/* The sequence a master such as canopen's PdoMap.save uses. */
static void remap_tpdo3(void)
{
    put(0x1802, 1, 0xC0000380u + NODE, 4u);
    put(0x1802, 2, 1u, 1u);
    put(0x1A02, 0, 0u, 1u);
    put(0x1A02, 1, 0x20000220u, 4u); /* speed of mass 2 (REAL32) */
    put(0x1A02, 2, 0x20050020u, 4u); /* step index */
    put(0x1A02, 0, 2u, 1u);
    put(0x1802, 1, 0x40000380u + NODE, 4u);
}

static void test_remap(void)
{
    power_on();
    CHECK(get(0x1A00, 0) == 3u && get(0x1A00, 1) == 0x60410010u, "default TPDO1");
    CHECK(get(0x1600, 1) == 0x60400010u && get(0x1600, 2) == 0x60710010u, "default RPDO1");
    CHECK(get(0x1400, 1) == 0x40000200u + NODE, "RPDO1 valid at 0x205");
    CHECK(get(0x1802, 1) == 0xC0000380u + NODE, "TPDO3 predefined, not valid");

    CHECK(write_n(0x1A00, 0, 0u, 1u) == 0x08000022u, "no remapping of a valid PDO");
    CHECK(write_n(0x1800, 1, 0x40000190u, 4u) == 0x06090030u, "no new id while valid");
    put(0x1802, 1, 0xC0000380u + NODE, 4u);
    put(0x1A02, 0, 0u, 1u);
    CHECK(write_n(0x1A02, 1, 0x60760020u, 4u) == 0x06040041u, "rated torque not mappable");
    CHECK(write_n(0x1A02, 1, 0x60400010u, 4u) == 0x06040041u, "controlword not in a TPDO");
    CHECK(write_n(0x1A02, 1, 0x60410008u, 4u) == 0x06040041u, "statusword as 8 bits");
    CHECK(write_n(0x1A02, 1, 0x70000020u, 4u) == 0x06020000u, "missing object");
    put(0x1A02, 1, 0x60640020u, 4u);
    put(0x1A02, 2, 0x606C0020u, 4u);
    put(0x1A02, 3, 0x60410010u, 4u);
    CHECK(write_n(0x1A02, 0, 3u, 1u) == 0x06040042u, "80 bits do not fit");
    CHECK(write_n(0x1A02, 0, 9u, 1u) == 0x06090030u, "nine entries");
    put(0x1A02, 0, 2u, 1u);
    CHECK(write_n(0x1A02, 3, 0u, 4u) == 0x08000022u, "entry while sub 0 is not zero");
    CHECK(write_n(0x1802, 2, 250u, 1u) == 0x06090030u, "reserved transmission type");
    CHECK(write_n(0x1802, 1, 0x00000605u, 4u) == 0x06090030u, "an SDO identifier");
    CHECK(write_n(0x1802, 1, 0x20000385u, 4u) == 0x06090030u, "29-bit identifier");
    remap_tpdo3();
    CHECK(get(0x1A02, 0) == 2u && get(0x1A02, 1) == 0x20000220u, "remapped");
}

/* Brings the drive to OPERATION ENABLED in mode `mode` through SDO writes of 0x6040,
 * checking the statusword at each state. */
static void enable(int mode)
{
    put(0x6060, 0, (uint32_t)mode, 1u);
    put(0x6040, 0, 0x06u, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x21u, "ready to switch on");
    put(0x6040, 0, 0x07u, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x23u, "switched on");
    put(0x6040, 0, 0x0Fu, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x27u, "operation enabled");
}

static void test_lockstep_pdos(void)
{
    uint8_t rpdo[4];
    const sp_can_frame_t *t1;
    const sp_can_frame_t *t2;
    const sp_can_frame_t *t3;
    double torque;
    int j;

    power_on();
    remap_tpdo3();
    enable(10);
    nmt(0x01u, NODE);
    CHECK(sync_frame() == sp_co_rx_sync, "SYNC accepted");
    (void)step();

    /* Synchronous RPDO data received before SYNC j acts from the step SYNC j starts. */
    rpdo[0] = 0x0Fu;
    rpdo[1] = 0x00u;
    rpdo[2] = (uint8_t)(400 & 0xFF);
    rpdo[3] = (uint8_t)(400 >> 8);
    CHECK(send(0x200u + NODE, rpdo, 4u, 0u) == sp_co_rx_rpdo, "RPDO1 accepted");
    torque = step();
    CHECK(fabs(torque) < 1e-12, "latched, not applied before the SYNC: %g", torque);
    for (j = 0; j < 3; ++j) {
        CHECK(sync_frame() == sp_co_rx_sync, "SYNC %d", j);
        torque = step();
        CHECK(fabs(torque - 0.4 * 2.5) < 1e-12, "400 per mille of 2.5 N m: %g", torque);
        t1 = find(0x180u + NODE);
        t2 = find(0x280u + NODE);
        t3 = find(0x380u + NODE);
        CHECK(t1 != NULL && t1->len == 5u && t1->data[0] == 0x37u && t1->data[1] == 0x12u &&
                  t1->data[2] == 10u && t1->data[3] == 0x90u && t1->data[4] == 0x01u,
              "TPDO1: statusword 0x1237, mode 10, torque actual 400");
        if (t2 != NULL && t3 != NULL) {
            uint32_t sat = 0u;
            int32_t want = sp_can_quantize((double)y[SP_Y_SPEED(2, 1)] * 65536.0 / (2.0 * PI),
                                           1.0, &sat);
            CHECK(t2->len == 8u && (int32_t)le32(t2->data + 4) == want,
                  "velocity actual of the step the SYNC started");
            CHECK(le32(t3->data) == sp_can_f32_bits((double)y[SP_Y_SPEED(2, 2)]) &&
                      le32(t3->data + 4) == k_next - 1u,
                  "TPDO3: speed of mass 2 and the step index %lu",
                  (unsigned long)le32(t3->data + 4));
        } else {
            CHECK(0, "TPDO2 and TPDO3 answer the SYNC");
        }
        torque = step();
        CHECK(fabs(torque - 0.4 * 2.5) < 1e-12, "the torque holds between SYNCs: %g", torque);
        CHECK(find(0x180u + NODE) == NULL, "no TPDO without a SYNC");
    }

    /* Transmission type 2: every second SYNC. */
    put(0x1800, 2, 2u, 1u);
    for (j = 0; j < 4; ++j) {
        (void)sync_frame();
        (void)step();
        CHECK((find(0x180u + NODE) != NULL) == (j % 2 == 1), "type 2, SYNC %d", j);
    }

    CHECK(send(0x200u + NODE, rpdo, 3u, 0u) == sp_co_rx_wrong_length &&
              find(0x80u + NODE) != NULL && find(0x80u + NODE)->data[0] == 0x10u &&
              find(0x80u + NODE)->data[1] == 0x82u,
          "short RPDO: EMCY 0x8210");
    CHECK(send(0x200u + NODE, rpdo, 4u, SP_CAN_REMOTE) == sp_co_rx_frame_kind, "remote frame");
    CHECK(send(0x300u + NODE, rpdo, 4u, 0u) == sp_co_rx_unknown_id, "RPDO2 is not valid");
    nmt(0x80u, NODE);
    CHECK(send(0x200u + NODE, rpdo, 4u, 0u) == sp_co_rx_bad_state, "RPDO in PRE-OPERATIONAL");
    CHECK(get(0x2006, 1u + sp_co_rx_wrong_length) == 1u &&
              get(0x2006, 1u + sp_co_rx_frame_kind) == 1u &&
              get(0x2006, 1u + sp_co_rx_bad_state) == 1u &&
              get(0x2006, 1u + sp_co_rx_sync) == 8u,
          "0x2006 counts by outcome");

    /* Asynchronous RPDO applies on reception. */
    nmt(0x01u, NODE);
    put(0x1400, 2, 255u, 1u);
    rpdo[2] = 0x18u;
    rpdo[3] = 0xFCu; /* -1000 */
    (void)send(0x200u + NODE, rpdo, 4u, 0u);
    torque = step();
    CHECK(fabs(torque + 2.5) < 1e-12, "asynchronous RPDO acts at the next step: %g", torque);
}

static void test_event_tpdo(void)
{
    int j;
    int sent = 0;

    power_on();
    put(0x1801, 2, 255u, 1u);
    put(0x1801, 5, 10u, 2u);
    nmt(0x01u, NODE);
    for (j = 0; j < 50; ++j) {
        (void)step();
        if (find(0x280u + NODE) != NULL) {
            CHECK((k_next - 1u) % 10u == 0u, "event timer on a multiple of 10 steps");
            ++sent;
        }
    }
    CHECK(sent == 5, "5 event-driven TPDOs: %d", sent);

    /* Without an event timer: on change, at most once per inhibit time (5 ms). */
    put(0x6040, 0, 0x06u, 2u);
    put(0x6040, 0, 0x0Fu, 2u);
    put(0x6060, 0, 4u, 1u);
    put(0x6071, 0, 1000u, 2u);
    nmt(0x80u, NODE);
    put(0x1801, 1, 0xC0000280u + NODE, 4u);
    put(0x1801, 3, 50u, 2u);
    put(0x1801, 5, 0u, 2u);
    put(0x1801, 1, 0x40000280u + NODE, 4u);
    nmt(0x01u, NODE);
    sent = 0;
    for (j = 0; j < 20; ++j) {
        (void)step();
        if (find(0x280u + NODE) != NULL) {
            ++sent;
        }
    }
    CHECK(sent == 4, "changing speed, 5 ms inhibit: 4 TPDOs in 20 steps (%d)", sent);
}

static void test_state_machine(void)
{
    double torque;

    power_on();
    put(0x6060, 0, 10u, 1u);
    put(0x6071, 0, 500u, 2u);
    CHECK(fabs(step()) < 1e-12 && get(0x6077, 0) == 0u, "no torque in switch on disabled");
    put(0x6040, 0, 0x0Fu, 2u);
    CHECK((get(0x6041, 0) & 0x4Fu) == 0x40u, "enable from switch on disabled is ignored");
    put(0x6040, 0, 0x06u, 2u);
    CHECK(fabs(step()) < 1e-12, "no torque in ready to switch on");
    put(0x6040, 0, 0x07u, 2u);
    CHECK(fabs(step()) < 1e-12, "no torque in switched on");
    put(0x6040, 0, 0x0Fu, 2u);
    CHECK(fabs(step() - 1.25) < 1e-12, "torque in operation enabled");
    CHECK(get(0x6077, 0) == 500u && get(0x6074, 0) == 500u, "torque actual and demand");
    put(0x6040, 0, 0x07u, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x23u && fabs(step()) < 1e-12, "disable operation");
    put(0x6040, 0, 0x0Fu, 2u);

    /* Quick stop with option 2: torque off, then switch on disabled. */
    put(0x6040, 0, 0x02u, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x07u, "quick stop active");
    CHECK(fabs(step()) < 1e-12, "no torque in quick stop");
    CHECK((get(0x6041, 0) & 0x4Fu) == 0x40u, "option 2 ends in switch on disabled");

    /* Option 6 stays in quick stop until enable operation. */
    put(0x605A, 0, 6u, 2u);
    enable(10);
    put(0x6040, 0, 0x02u, 2u);
    (void)step();
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x07u, "option 6 stays in quick stop");
    put(0x6040, 0, 0x0Fu, 2u);
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x27u && fabs(step() - 1.25) < 1e-12,
          "back to operation enabled");

    /* Max torque and offset in CST. */
    put(0x6072, 0, 300u, 2u);
    torque = step();
    CHECK(fabs(torque - 0.75) < 1e-12 && (get(0x6041, 0) & 0x0800u) != 0u,
          "clamped to 0x6072, internal limit bit");
    put(0x6072, 0, 1000u, 2u);
    put(0x60B2, 0, (uint32_t)(uint16_t)-100, 2u);
    CHECK(fabs(step() - 1.0) < 1e-12, "target plus offset");

    /* Profile torque with a slope of 1000 per mille/s: 1 per mille per 1 ms step. */
    put(0x6060, 0, 4u, 1u);
    put(0x6087, 0, 1000u, 4u);
    put(0x6071, 0, 405u, 2u);
    put(0x6040, 0, 0x07u, 2u);
    put(0x6040, 0, 0x0Fu, 2u);
    {
        int j;
        for (j = 1; j <= 404; ++j) {
            torque = step();
        }
        CHECK(fabs(torque - 404e-3 * 2.5) < 1e-9 && (get(0x6041, 0) & 0x0400u) == 0u,
              "ramp at 404 steps: %g", torque);
        torque = step();
        CHECK(fabs(torque - 405e-3 * 2.5) < 1e-9 && (get(0x6041, 0) & 0x0400u) != 0u,
              "target reached at 405 steps: %g", torque);
    }
    put(0x6040, 0, 0x00u, 2u);
    CHECK((get(0x6041, 0) & 0x4Fu) == 0x40u && fabs(step()) < 1e-12, "disable voltage");
}

static void expect_emcy(uint16_t code, const char *what)
{
    const sp_can_frame_t *e = find(0x80u + NODE);
    CHECK(e != NULL && e->len == 8u && e->data[0] == (uint8_t)code &&
              e->data[1] == (uint8_t)(code >> 8),
          "EMCY 0x%04X for %s", code, what);
}

static void test_silent_master(void)
{
    int j;
    uint8_t hb = 0x05u;

    /* SYNC timeout: 10 ms cycle, 1.5 cycles (15 steps) without SYNC. */
    power_on();
    put(0x1006, 0, 10000u, 4u);
    enable(10);
    put(0x6071, 0, 200u, 2u);
    nmt(0x01u, NODE);
    for (j = 0; j < 30; ++j) {
        if (j % 10 == 0) {
            (void)sync_frame();
        }
        CHECK(fabs(step() - 0.5) < 1e-12 && find(0x80u + NODE) == NULL, "SYNC on time, %d", j);
    }
    /* The last SYNC started step 20; ten steps have run since. */
    for (j = 0; j < 4; ++j) {
        CHECK(fabs(step() - 0.5) < 1e-12 && find(0x80u + NODE) == NULL, "within 1.5 cycles");
    }
    CHECK(fabs(step()) < 1e-12, "15th step without SYNC: torque off");
    expect_emcy(0x8100u, "SYNC timeout");
    CHECK(get(0x603F, 0) == 0x8100u && (get(0x6041, 0) & 0x4Fu) == 0x08u &&
              get(0x1001, 0) == 0x11u,
          "error code, fault state, error register");
    put(0x6040, 0, 0x00u, 2u);
    put(0x6040, 0, 0x80u, 2u);
    expect_emcy(0x0000u, "error reset (with the SDO answer)");
    CHECK((get(0x6041, 0) & 0x4Fu) == 0x40u && get(0x603F, 0) == 0u, "fault reset");

    /* RPDO deadline (event timer of RPDO1), answered by quick stop (0x6007 = 3). */
    power_on();
    put(0x1400, 5, 5u, 2u);
    put(0x6007, 0, 3u, 2u);
    put(0x605A, 0, 6u, 2u);
    enable(10);
    nmt(0x01u, NODE);
    (void)send(0x200u + NODE, (const uint8_t[]){0x0F, 0, 100, 0}, 4u, 0u);
    (void)sync_frame();
    for (j = 0; j < 4; ++j) {
        CHECK(fabs(step() - 0.25) < 1e-12, "RPDO in time");
    }
    (void)step();
    expect_emcy(0x8250u, "RPDO timeout");
    CHECK((get(0x6041, 0) & 0x6Fu) == 0x07u && get(0x603F, 0) == 0u, "quick stop, no fault");

    /* Heartbeat consumer: node 9 every 20 ms or less. */
    power_on();
    put(0x1016, 1, (9u << 16) | 20u, 4u);
    CHECK(write_n(0x1016, 1, (NODE << 16) | 20u, 4u) == 0x06090030u, "not our own heartbeat");
    enable(10);
    CHECK(send(0x709u, &hb, 1u, 0u) == sp_co_rx_heartbeat, "heartbeat consumed");
    for (j = 0; j < 19; ++j) {
        (void)step();
        CHECK(find(0x80u + NODE) == NULL, "heartbeat in time");
    }
    (void)step();
    expect_emcy(0x8130u, "heartbeat loss");
    CHECK(get(0x603F, 0) == 0x8130u, "heartbeat error code");
}

static void test_position(void)
{
    static const long turns[] = {0, 1, -1, 123456789, -987654321, 2147483647L};
    static const double fractions[] = {0.0, 0.25, -0.25, 0.99999, -0.5000001, 1.0 / 65536.0};
    size_t i;
    size_t j;

    power_on();
    for (i = 0; i < sizeof turns / sizeof turns[0]; ++i) {
        for (j = 0; j < sizeof fractions / sizeof fractions[0]; ++j) {
            /* The reference: exact integer arithmetic modulo 2^32 in 64 bits. */
            long long inc = 65536;
            double f = fractions[j] * 65536.0;
            long long part = (long long)(f < 0 ? -floor(-f + 0.5) : floor(f + 0.5));
            unsigned long long want =
                ((unsigned long long)((long long)turns[i] * inc + part)) & 0xFFFFFFFFull;
            unsigned long long want2 =
                ((unsigned long long)((long long)turns[i] * 2 * inc + part)) & 0xFFFFFFFFull;
            set_angles(turns[i], fractions[j]);
            CHECK(get(0x6064, 0) == (uint32_t)want, "position of %ld + %g turns", turns[i],
                  fractions[j]);
            CHECK(get(0x2001, 2) == (uint32_t)want2, "position of mass 2");
            CHECK(get(0x2002, 2) == (uint32_t)(turns[i] * 2), "turns of mass 2");
        }
    }
    y[SP_Y_SPEED(2, 1)] = (sp_real_t)-3.0;
    CHECK((int32_t)get(0x606C, 0) == (int32_t)-floor(3.0 * 65536.0 / (2.0 * PI) + 0.5),
          "velocity actual of -3 rad/s");
}

static void test_dictionary_listing(void)
{
    sp_co_object_t obj;
    size_t count = sp_cia402_object_count(2);
    size_t i;
    uint32_t prev = 0u;
    int bad = 0;

    power_on();
    for (i = 0; i < count; ++i) {
        uint8_t buf[SP_CO_VALUE_MAX];
        size_t len = 0u;
        uint32_t key;
        if (sp_cia402_object(2, i, &obj) != 0) {
            ++bad;
            break;
        }
        key = (uint32_t)obj.index << 8 | obj.sub;
        if (i > 0 && key <= prev) {
            fprintf(stderr, "0x%04X:%u out of order\n", obj.index, obj.sub);
            ++bad;
        }
        prev = key;
        if (co_read(&d, &io, obj.index, obj.sub, buf, &len) != 0u) {
            fprintf(stderr, "0x%04X:%u not readable\n", obj.index, obj.sub);
            ++bad;
        }
    }
    CHECK(bad == 0, "every listed entry readable, in order (%d bad)", bad);
    CHECK(sp_cia402_object(2, count, &obj) == -1, "past the end");
    CHECK(sp_cia402_object_count(3) == count + 6u, "one more mass, six more entries");
}

static void test_check(void)
{
    sp_cia402_config_t c;
    sp_cia402_param_t p;

    sp_cia402_config_default(&c);
    CHECK(co_check(&c, 0u, &plant, &p) != 0 && p == sp_cia402_param_node_id, "node 0");
    CHECK(co_check(&c, 128u, &plant, &p) != 0 && p == sp_cia402_param_node_id, "node 128");
    c.rated_torque_nm = 0.0;
    CHECK(co_check(&c, 1u, &plant, &p) != 0 && p == sp_cia402_param_rated_torque, "rated 0");
    c.rated_torque_nm = 5e6;
    CHECK(co_check(&c, 1u, &plant, &p) != 0 && p == sp_cia402_param_rated_torque, "too big");
    sp_cia402_config_default(&c);
    c.increments_per_rev = 0u;
    CHECK(co_check(&c, 1u, &plant, &p) != 0 && p == sp_cia402_param_increments_per_rev, "inc 0");
    sp_cia402_config_default(&c);
    CHECK(co_check(&c, 127u, &plant, &p) == 0, "defaults");
}

/* The identifiers the drive puts on the bus are CiA 301's predefined connection set,
 * written out here from the standard's table: distinct for every valid node id, and a
 * node id whose EMCY would be SYNC (0, which co_check also refuses) is a clash. */
static void test_ids(void)
{
    sp_emu_config_t ecfg;
    emu_id_range_t r[EMU_MAX_ID_RANGES];
    sp_emu_clash_t clash;
    unsigned node;
    int all_match = 1;
    int none_clash = 1;

    sp_emu_config_default(&ecfg);
    ecfg.profile = sp_profile_cia402;
    for (node = 1u; node <= 127u; ++node) {
        const uint32_t expect[] = {0x000u,        0x080u,        0x080u + node, 0x180u + node,
                                   0x200u + node, 0x280u + node, 0x300u + node, 0x380u + node,
                                   0x400u + node, 0x480u + node, 0x500u + node, 0x580u + node,
                                   0x600u + node, 0x700u + node};
        const size_t n_expect = sizeof expect / sizeof expect[0];
        size_t i;
        size_t n;

        ecfg.node_id = node;
        n = emu_cia402_ids(&ecfg, 2, r, EMU_MAX_ID_RANGES);
        if (n != n_expect) {
            all_match = 0;
            continue;
        }
        for (i = 0u; i < n; ++i) {
            size_t j;
            int found = 0;
            for (j = 0u; j < n_expect; ++j) {
                found |= r[i].first == expect[j];
            }
            if (!found || r[i].count != 1u || r[i].extended) {
                all_match = 0;
            }
        }
        if (sp_emu_id_clash(&ecfg, &plant, &clash) != SP_OK) {
            none_clash = 0;
        }
    }
    CHECK(all_match, "the predefined connection set of nodes 1 to 127");
    CHECK(none_clash, "no clash for nodes 1 to 127");
    ecfg.node_id = 0u;
    CHECK(sp_emu_id_clash(&ecfg, &plant, &clash) == SP_ERR_ARGUMENT && clash.id == 0x080u &&
              clash.first == sp_emu_key_profile && clash.second == sp_emu_key_node_id,
          "EMCY of node 0 is SYNC");
    CHECK(emu_cia402_ids(&ecfg, 2, r, 3u) == 3u, "at most max ranges");
}

/* The profile inside sp_emu_t: dispatch, outcomes, replies and the steps of a SYNC. */
static void test_emu_profile(void)
{
    sp_emu_config_t ecfg;
    sp_emu_t emu;
    sp_real_t state[SP_STATE_LEN(2)];
    sp_can_frame_t f;
    sp_can_frame_t frames[SP_EMU_MAX_FRAMES(2)];
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];
    sp_emu_key_t key;
    size_t n;
    size_t i;
    int tpdo = 0;

    sp_emu_config_default(&ecfg);
    ecfg.profile = sp_profile_cia402;
    ecfg.node_id = 0u;
    CHECK(sp_emu_init(&emu, &plant, &ecfg, state, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
              key == sp_emu_key_node_id,
          "node 0 rejected as node_id");
    ecfg.node_id = NODE;
    ecfg.cia402.rated_torque_nm = -1.0;
    CHECK(sp_emu_init(&emu, &plant, &ecfg, state, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
              key == sp_emu_key_rated_torque,
          "negative rated torque");
    ecfg.cia402.rated_torque_nm = 2.0;
    ecfg.output_every = 4;
    CHECK(sp_emu_init(&emu, &plant, &ecfg, state, SP_STATE_LEN(2), &key) == SP_OK, "init");

    memset(&f, 0, sizeof f);
    f.id = 0x600u + NODE;
    f.len = 8u;
    f.data[0] = 0x40u;
    f.data[1] = 0x02u;
    f.data[2] = 0x65u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_request, "SDO is a request");
    n = sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    CHECK(n == 2u && replies[0].id == 0x585u && le32(replies[0].data + 4) == 0x208u &&
              replies[1].id == 0x705u && replies[1].data[0] == 0u,
          "SDO answer, then the boot-up still queued (%u)", (unsigned)n);
    f.id = 0u;
    f.len = 2u;
    f.data[0] = 0x01u;
    f.data[1] = NODE;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command, "NMT start");
    f.id = 0x80u;
    f.len = 0u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger && sp_emu_rx_triggers(&emu, sp_rx_trigger),
          "SYNC triggers");
    for (i = 0; i < 4u; ++i) {
        size_t j;
        n = sp_emu_step(&emu, frames, sizeof frames / sizeof frames[0]);
        for (j = 0; j < n; ++j) {
            if (frames[j].id == 0x180u + NODE) {
                CHECK(i == 0u, "TPDO1 after the first step of the SYNC");
                ++tpdo;
            }
        }
    }
    CHECK(tpdo == 1, "one TPDO1 per SYNC");
    f.id = 0x205u;
    f.len = 3u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length &&
              emu.counts.rx[sp_rx_wrong_length] == 1u,
          "short RPDO counted by the core");
    f.id = 0x600u + NODE;
    f.len = 8u;
    f.data[0] = 0x80u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command, "client abort is no request");

    /* Load torques (0x2010) are plant inputs of every mass; a NaN is refused. */
    (void)sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    f.data[0] = 0x23u;
    f.data[1] = 0x10u;
    f.data[2] = 0x20u;
    f.data[3] = 2u;
    sp_can_put_u32(f.data + 4, sp_can_f32_bits(-1.5));
    (void)sp_emu_receive(&emu, &f);
    n = sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    (void)sp_emu_step(&emu, frames, sizeof frames / sizeof frames[0]);
    CHECK(n >= 1u && replies[0].data[0] == 0x60u && same((double)emu.u[SP_U_TORQUE(2)], -1.5),
          "load on mass 2");
    sp_can_put_u32(f.data + 4, 0x7FC00000u);
    (void)sp_emu_receive(&emu, &f);
    n = sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    CHECK(n >= 1u && replies[0].data[0] == 0x80u && le32(replies[0].data + 4) == 0x06090030u,
          "NaN load refused");

    /* Position actual is the angle of mass 1 at the instant of the last step's outputs
     * (y holds theta_1 in rad there), with 0.5 N m on the motor through 0x2010 sub 1 and
     * the load set above. */
    f.data[0] = 0x23u;
    f.data[3] = 1u;
    sp_can_put_u32(f.data + 4, sp_can_f32_bits(0.5));
    (void)sp_emu_receive(&emu, &f);
    (void)sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    for (i = 0; i < 400u; ++i) {
        (void)sp_emu_step(&emu, frames, sizeof frames / sizeof frames[0]);
    }
    f.data[0] = 0x40u;
    f.data[1] = 0x64u;
    f.data[2] = 0x60u;
    f.data[3] = 0u;
    (void)sp_emu_receive(&emu, &f);
    n = sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX);
    {
        double theta = (double)emu.y[SP_Y_ANGLE(2, 1)] * 65536.0 / (2.0 * PI);
        double pos = n >= 1u ? (double)(int32_t)le32(replies[0].data + 4) : 0.0;
        CHECK(fabs(theta) > 1000.0 && fabs(pos - theta) <= 1.0, "0x6064 %g for theta %g", pos,
              theta);
    }
}

int main(void)
{
    make_plant();
    test_boot_and_heartbeat();
    test_sdo_expedited_and_aborts();
    test_sdo_segmented();
    test_nmt();
    test_remap();
    test_lockstep_pdos();
    test_event_tpdo();
    test_state_machine();
    test_silent_master();
    test_position();
    test_dictionary_listing();
    test_check();
    test_emu_profile();
    test_ids();
    printf("test_cia402: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
