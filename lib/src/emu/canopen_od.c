/* The object dictionary of the CiA 402 drive: one static table of rows with data type,
 * access, PDO mapping and range, and the reads and writes every service (SDO, PDO, the
 * EDS writer) goes through, so access rights and ranges are checked in one place. */
#include <math.h>

#include "canopen.h"

/* Which value a row stands for. */
enum {
    V_COUNT,          /* sub 0 of a fixed array or record: row low */
    V_MASS_COUNT,     /* sub 0 of a per-mass array */
    V_DEVICE_TYPE,
    V_ERROR_REGISTER,
    V_SYNC_COB,
    V_CYCLE,
    V_DEVICE_NAME,
    V_HB_CONSUMER,
    V_HB_TIME,
    V_VENDOR,
    V_PRODUCT,
    V_REVISION,
    V_SERIAL,
    V_PDO_COB,
    V_PDO_TYPE,
    V_PDO_INHIBIT,
    V_PDO_EVENT,
    V_MAP_COUNT,
    V_MAP_ENTRY,
    V_SPEED,
    V_POSITION_OF,
    V_TURNS,
    V_SHAFT,
    V_ELASTIC,
    V_STEP,
    V_RX_COUNT,
    V_LAST_ABORT,
    V_LOAD,
    V_LABEL,
    V_ERROR_CODE,
    V_ABORT_OPTION,
    V_CONTROLWORD,
    V_STATUSWORD,
    V_QS_OPTION,
    V_MODE,
    V_MODE_DISPLAY,
    V_POSITION,
    V_VELOCITY,
    V_TARGET,
    V_MAX_TORQUE,
    V_DEMAND,
    V_RATED,
    V_ACTUAL,
    V_SLOPE,
    V_ENC_INC,
    V_ENC_REV,
    V_OFFSET,
    V_SUPPORTED
};

#define U8 SP_CO_UNSIGNED8
#define U16 SP_CO_UNSIGNED16
#define U32 SP_CO_UNSIGNED32
#define I8 SP_CO_INTEGER8
#define I16 SP_CO_INTEGER16
#define I32 SP_CO_INTEGER32
#define R32 SP_CO_REAL32
#define STR SP_CO_VISIBLE_STRING
#define CONST sp_co_access_const
#define RO sp_co_access_ro
#define RW sp_co_access_rw
#define TX SP_CO_MAP_TPDO
#define RX SP_CO_MAP_RPDO
#define VAR SP_CO_OBJ_VAR
#define ARR SP_CO_OBJ_ARRAY
#define REC SP_CO_OBJ_RECORD
#define U8MAX 255
#define U16MAX 65535
#define U32MAX 4294967295LL
#define I8R -128, 127
#define I16R -32768, 32767
#define I32R -2147483647LL - 1, 2147483647LL

static const char highest[] = "Highest sub-index supported";

/* Identity and capabilities: a CiA 402 drive (0x1000: profile 402, servo drive type 2),
 * its product code, and the modes of 0x6502 (profile torque, bit 3; cyclic synchronous
 * torque, bit 9). */
#define DEVICE_TYPE 0x00020192u
#define PRODUCT_CODE 0x402u
#define SUPPORTED_MODES 0x208u

/* Indices of the PDO parameters: RPDO communication from 0x1400, TPDO communication
 * from 0x1800, the mappings 0x200 above each, ending below 0x1C00; the low byte is the
 * PDO's number. */
#define IDX_RPDO_FIRST 0x1400u
#define IDX_TPDO_FIRST 0x1800u
#define IDX_PDO_END 0x1C00u
#define IDX_PDO_NUMBER_MASK 0xFFu

/* COB-ID bits 11..29 (less the no-RTR bit): a 29-bit identifier, which the slave does
 * not take. */
#define COB_ID_EXTENDED_BITS 0x3FFFF800u

/* The heartbeat consumer entry (0x1016): node-ID in bits 16..23, time in ms below. */
#define HB_NODE_MASK 0xFFu
#define HB_TIME_MASK 0xFFFFu

/* A SYNC is missing after one and a half communication cycles (0x1006 is in us). */
#define SYNC_WINDOW_S_PER_US 1.5e-6

/* Quick stop option codes that stop on a current or a voltage limit (0x605A). */
#define QS_CURRENT_LIMIT 3
#define QS_VOLTAGE_LIMIT 4

/* The rated torque (0x6076) is in mN m; rounded to it, it must fit an UNSIGNED32. */
#define MNM_PER_NM 1000.0
#define U32_MAX_REAL 4294967295.0
/* A time within this many steps below a whole number of steps is that number. */
#define STEPS_ROUNDING 1e-9
#define CO_PI 3.14159265358979323846

/* Defaults of the configuration. */
#define DEFAULT_INCREMENTS_PER_REV 65536u
#define DEFAULT_HEARTBEAT_MS 100u

/* A REAL32 entry has no range of its own (any finite value). */
#define R32R 0, 0

/* A per-mass array: sub 0 holds the mass count, subs 1..n one value per mass. */
#define MASS_ARRAY(index, type, access, pdo, var, range, name, sub_name) \
    {index, 1, 0, 0, ARR, U8, RO, 0, V_MASS_COUNT, 0, U8MAX, name, highest}, \
    {index, 1, 1, CO_SUB_MASSES, ARR, type, access, pdo, var, range, name, sub_name}

/* The parameters of the four RPDOs or TPDOs (dir), CiA 301 7.5.2.35 and 36: the
 * communication record's count, COB-ID and transmission type, and its event timer (a
 * TPDO has its inhibit time between them); the mapping record's count and entries. */
#define PDO_COMM(dir) dir " communication parameter"
#define PDO_COMM_HEAD(index, dir) \
    {index, SP_CO_PDO_COUNT, 0, 0, REC, U8, RO, 0, V_COUNT, 5, 5, PDO_COMM(dir), highest}, \
    {index, SP_CO_PDO_COUNT, 1, 1, REC, U32, RW, 0, V_PDO_COB, 0, U32MAX, PDO_COMM(dir), \
     "COB-ID used by " dir}, \
    {index, SP_CO_PDO_COUNT, 2, 2, REC, U8, RW, 0, V_PDO_TYPE, 0, U8MAX, PDO_COMM(dir), \
     "Transmission type"}
#define PDO_EVENT_TIMER(index, dir) \
    {index, SP_CO_PDO_COUNT, 5, 5, REC, U16, RW, 0, V_PDO_EVENT, 0, U16MAX, PDO_COMM(dir), \
     "Event timer"}
#define PDO_MAPPING(index, dir) \
    {index, SP_CO_PDO_COUNT, 0, 0, REC, U8, RW, 0, V_MAP_COUNT, 0, SP_CO_MAP_MAX, \
     dir " mapping parameter", "Number of mapped application objects in PDO"}, \
    {index, SP_CO_PDO_COUNT, 1, SP_CO_MAP_MAX, REC, U32, RW, 0, V_MAP_ENTRY, 0, U32MAX, \
     dir " mapping parameter", "Application object"}

/* Sorted by index, then sub-index. Rows with index_count > 1 repeat for consecutive
 * indices (the four PDOs). */
static const co_row_t rows[] = {
    {0x1000, 1, 0, 0, VAR, U32, CONST, 0, V_DEVICE_TYPE, 0, U32MAX, "Device type", "Device type"},
    {0x1001, 1, 0, 0, VAR, U8, RO, TX, V_ERROR_REGISTER, 0, U8MAX, "Error register",
     "Error register"},
    {0x1005, 1, 0, 0, VAR, U32, RW, 0, V_SYNC_COB, 1, 0x7FF, "COB-ID SYNC message",
     "COB-ID SYNC message"},
    {0x1006, 1, 0, 0, VAR, U32, RW, 0, V_CYCLE, 0, U32MAX, "Communication cycle period",
     "Communication cycle period"},
    {0x1008, 1, 0, 0, VAR, STR, CONST, 0, V_DEVICE_NAME, 0, SP_CO_VALUE_MAX,
     "Manufacturer device name", "Manufacturer device name"},
    {0x1016, 1, 0, 0, ARR, U8, RO, 0, V_COUNT, 1, 1, "Consumer heartbeat time", highest},
    {0x1016, 1, 1, 1, ARR, U32, RW, 0, V_HB_CONSUMER, 0, 0x7FFFFF, "Consumer heartbeat time",
     "Consumer heartbeat time 1"},
    {0x1017, 1, 0, 0, VAR, U16, RW, 0, V_HB_TIME, 0, U16MAX, "Producer heartbeat time",
     "Producer heartbeat time"},
    {0x1018, 1, 0, 0, REC, U8, RO, 0, V_COUNT, 4, 4, "Identity object", highest},
    {0x1018, 1, 1, 1, REC, U32, RO, 0, V_VENDOR, 0, U32MAX, "Identity object", "Vendor-ID"},
    {0x1018, 1, 2, 2, REC, U32, RO, 0, V_PRODUCT, 0, U32MAX, "Identity object", "Product code"},
    {0x1018, 1, 3, 3, REC, U32, RO, 0, V_REVISION, 0, U32MAX, "Identity object",
     "Revision number"},
    {0x1018, 1, 4, 4, REC, U32, RO, 0, V_SERIAL, 0, U32MAX, "Identity object", "Serial number"},
    PDO_COMM_HEAD(0x1400, "RPDO"),
    PDO_EVENT_TIMER(0x1400, "RPDO"),
    PDO_MAPPING(0x1600, "RPDO"),
    PDO_COMM_HEAD(0x1800, "TPDO"),
    {0x1800, SP_CO_PDO_COUNT, 3, 3, REC, U16, RW, 0, V_PDO_INHIBIT, 0, U16MAX,
     "TPDO communication parameter", "Inhibit time"},
    PDO_EVENT_TIMER(0x1800, "TPDO"),
    PDO_MAPPING(0x1A00, "TPDO"),
    MASS_ARRAY(0x2000, R32, RO, TX, V_SPEED, R32R, "Speed", "Speed of mass"),
    MASS_ARRAY(0x2001, I32, RO, TX, V_POSITION_OF, I32R, "Position", "Position of mass"),
    MASS_ARRAY(0x2002, I32, RO, TX, V_TURNS, I32R, "Turns", "Turns of mass"),
    MASS_ARRAY(0x2003, R32, RO, TX, V_SHAFT, R32R, "Shaft moment", "Shaft moment of mass"),
    MASS_ARRAY(0x2004, R32, RO, TX, V_ELASTIC, R32R, "Elastic moment",
               "Elastic moment of shaft"),
    {0x2005, 1, 0, 0, VAR, U32, RO, TX, V_STEP, 0, U32MAX, "Step index", "Step index"},
    {0x2006, 1, 0, 0, ARR, U8, RO, 0, V_COUNT, sp_co_rx_count, sp_co_rx_count,
     "Received frames by outcome", highest},
    {0x2006, 1, 1, sp_co_rx_count, ARR, U32, RO, TX, V_RX_COUNT, 0, U32MAX,
     "Received frames by outcome", "Frames of outcome"},
    {0x2007, 1, 0, 0, VAR, U32, RO, 0, V_LAST_ABORT, 0, U32MAX, "Last SDO abort code",
     "Last SDO abort code"},
    MASS_ARRAY(0x2010, R32, RW, RX, V_LOAD, R32R, "Load torque", "Load torque on mass"),
    {0x2100, 1, 0, 0, VAR, STR, RW, 0, V_LABEL, 0, SP_CO_VALUE_MAX, "Drive label",
     "Drive label"},
    {0x6007, 1, 0, 0, VAR, I16, RW, 0, V_ABORT_OPTION, 0, 3, "Abort connection option code",
     "Abort connection option code"},
    {0x603F, 1, 0, 0, VAR, U16, RO, TX, V_ERROR_CODE, 0, U16MAX, "Error code", "Error code"},
    {0x6040, 1, 0, 0, VAR, U16, RW, RX, V_CONTROLWORD, 0, U16MAX, "Controlword", "Controlword"},
    {0x6041, 1, 0, 0, VAR, U16, RO, TX, V_STATUSWORD, 0, U16MAX, "Statusword", "Statusword"},
    {0x605A, 1, 0, 0, VAR, I16, RW, 0, V_QS_OPTION, 0, 6, "Quick stop option code",
     "Quick stop option code"},
    {0x6060, 1, 0, 0, VAR, I8, RW, RX, V_MODE, 0, 10, "Modes of operation",
     "Modes of operation"},
    {0x6061, 1, 0, 0, VAR, I8, RO, TX, V_MODE_DISPLAY, I8R, "Modes of operation display",
     "Modes of operation display"},
    {0x6064, 1, 0, 0, VAR, I32, RO, TX, V_POSITION, I32R, "Position actual value",
     "Position actual value"},
    {0x606C, 1, 0, 0, VAR, I32, RO, TX, V_VELOCITY, I32R, "Velocity actual value",
     "Velocity actual value"},
    {0x6071, 1, 0, 0, VAR, I16, RW, RX, V_TARGET, I16R, "Target torque", "Target torque"},
    {0x6072, 1, 0, 0, VAR, U16, RW, RX, V_MAX_TORQUE, 0, U16MAX, "Max torque", "Max torque"},
    {0x6074, 1, 0, 0, VAR, I16, RO, TX, V_DEMAND, I16R, "Torque demand", "Torque demand"},
    {0x6076, 1, 0, 0, VAR, U32, RO, 0, V_RATED, 0, U32MAX, "Motor rated torque",
     "Motor rated torque"},
    {0x6077, 1, 0, 0, VAR, I16, RO, TX, V_ACTUAL, I16R, "Torque actual value",
     "Torque actual value"},
    {0x6087, 1, 0, 0, VAR, U32, RW, RX, V_SLOPE, 0, U32MAX, "Torque slope", "Torque slope"},
    {0x608F, 1, 0, 0, REC, U8, RO, 0, V_COUNT, 2, 2, "Position encoder resolution", highest},
    {0x608F, 1, 1, 1, REC, U32, RO, 0, V_ENC_INC, 0, U32MAX, "Position encoder resolution",
     "Encoder increments"},
    {0x608F, 1, 2, 2, REC, U32, RO, 0, V_ENC_REV, 0, U32MAX, "Position encoder resolution",
     "Motor revolutions"},
    {0x60B2, 1, 0, 0, VAR, I16, RW, RX, V_OFFSET, I16R, "Torque offset", "Torque offset"},
    {0x6502, 1, 0, 0, VAR, U32, RO, 0, V_SUPPORTED, 0, U32MAX, "Supported drive modes",
     "Supported drive modes"},
};

#define N_ROWS (sizeof rows / sizeof rows[0])

static const char device_name[] = "sixpole CiA 402 drive";

void co_add(uint32_t *count, uint32_t n)
{
    *count = (UINT32_MAX - *count < n) ? UINT32_MAX : *count + n;
}

static size_t type_size(uint8_t type)
{
    switch (type) {
    case SP_CO_BOOLEAN:
    case SP_CO_INTEGER8:
    case SP_CO_UNSIGNED8: return 1u;
    case SP_CO_INTEGER16:
    case SP_CO_UNSIGNED16: return 2u;
    default: return EMU_U32_BYTES;
    }
}

static int is_signed(uint8_t type)
{
    return type == SP_CO_INTEGER8 || type == SP_CO_INTEGER16 || type == SP_CO_INTEGER32;
}

static unsigned sub_last(const co_row_t *r, int n_masses)
{
    return r->sub_last == CO_SUB_MASSES ? (unsigned)n_masses : r->sub_last;
}

const co_row_t *co_find(const sp_cia402_t *d, uint16_t index, uint8_t sub, uint32_t *abort)
{
    size_t i;
    int index_found = 0;

    for (i = 0; i < N_ROWS; ++i) {
        const co_row_t *r = &rows[i];
        if (index < r->index || index >= r->index + r->index_count) {
            continue;
        }
        index_found = 1;
        if (sub >= r->sub && sub <= sub_last(r, d->n_masses)) {
            return r;
        }
    }
    *abort = index_found ? CO_ABORT_NO_SUB : CO_ABORT_NO_OBJECT;
    return NULL;
}

int co_check(const sp_cia402_config_t *cfg, unsigned node_id, const sp_plant_t *plant,
             sp_cia402_param_t *param)
{
    *param = sp_cia402_param_none;
    if (node_id < 1u || node_id > CO_NODE_ID_MAX) {
        *param = sp_cia402_param_node_id;
    } else if (!isfinite(cfg->rated_torque_nm) || !(cfg->rated_torque_nm > 0.0) ||
               !(floor(cfg->rated_torque_nm * MNM_PER_NM + 0.5) <= U32_MAX_REAL) ||
               !(floor(cfg->rated_torque_nm * MNM_PER_NM + 0.5) >= 1.0)) {
        *param = sp_cia402_param_rated_torque;
    } else if (cfg->increments_per_rev < 1u || cfg->increments_per_rev > (uint32_t)INT32_MAX) {
        *param = sp_cia402_param_increments_per_rev;
    } else if (plant == NULL || plant->n_masses < 1 || plant->n_masses > CO_SUB_MAX) {
        *param = sp_cia402_param_plant;
    }
    return *param == sp_cia402_param_none ? 0 : -1;
}

uint32_t co_steps(const sp_cia402_t *d, double seconds)
{
    double steps = ceil(seconds / d->step_s - STEPS_ROUNDING);

    if (!(seconds > 0.0)) {
        return 0u;
    }
    if (steps < 1.0) {
        return 1u;
    }
    return steps >= U32_MAX_REAL ? UINT32_MAX : (uint32_t)steps;
}

/* Increments of an angle given as turns plus a fraction, as a 32-bit counter: the
 * whole turns contribute exactly (modulo 2^32), the fraction rounded to the nearest
 * increment, so the resolution does not depend on how far the shaft has turned. */
static uint32_t increments(const sp_cia402_t *d, long turns, double fraction)
{
    uint32_t sat = 0u;
    uint32_t inc = d->cfg.increments_per_rev;
    int32_t part = sp_can_quantize(fraction * (double)inc, 1.0, &sat);

    return (uint32_t)turns * inc + (uint32_t)part;
}

static int have_plant(const co_io_t *io)
{
    return io != NULL && io->y != NULL && io->plant != NULL;
}

static void angle_of(const co_io_t *io, int mass, long *turns, double *fraction)
{
    *turns = 0;
    *fraction = 0.0;
    if (have_plant(io) && io->turns != NULL && io->fraction != NULL) {
        *turns = io->turns[mass - 1];
        *fraction = io->fraction[mass - 1];
    }
}

static double y_of(const co_io_t *io, int index)
{
    return have_plant(io) ? (double)io->y[index] : 0.0;
}

/* The value of a numeric entry as raw bits of its size (signed values two's complement). */
static uint32_t get_value(const sp_cia402_t *d, const co_io_t *io, const co_row_t *r,
                          uint16_t index, uint8_t sub)
{
    int n = d->n_masses;
    uint32_t sat = 0u;
    long turns;
    double fraction;
    const unsigned k = (unsigned)(index & IDX_PDO_NUMBER_MASK);

    if (index >= IDX_RPDO_FIRST && index < IDX_PDO_END && k < (unsigned)SP_CO_PDO_COUNT) {
        const sp_co_pdo_t *p = (index < IDX_TPDO_FIRST) ? &d->rpdo[k] : &d->tpdo[k];
        switch (r->var) {
        case V_PDO_COB: return p->cob_id;
        case V_PDO_TYPE: return p->type;
        case V_PDO_INHIBIT: return p->inhibit_100us;
        case V_PDO_EVENT: return p->event_ms;
        case V_MAP_COUNT: return p->n_map;
        case V_MAP_ENTRY: return p->map[sub - 1u];
        default: break;
        }
    }
    switch (r->var) {
    case V_COUNT: return (uint32_t)r->low;
    case V_MASS_COUNT: return (uint32_t)n;
    case V_DEVICE_TYPE: return DEVICE_TYPE;
    case V_ERROR_REGISTER: return d->error_register;
    case V_SYNC_COB: return d->sync_cob;
    case V_CYCLE: return d->cycle_us;
    case V_HB_CONSUMER: return d->hb_consumer;
    case V_HB_TIME: return d->heartbeat_ms;
    case V_VENDOR: return 0u;
    case V_PRODUCT: return PRODUCT_CODE;
    case V_REVISION: return 1u;
    case V_SERIAL: return d->node_id;
    case V_SPEED: return sp_can_f32_bits(y_of(io, SP_Y_SPEED(n, sub)));
    case V_POSITION_OF:
        angle_of(io, sub, &turns, &fraction);
        return increments(d, turns, fraction);
    case V_TURNS:
        angle_of(io, sub, &turns, &fraction);
        return (uint32_t)turns;
    case V_SHAFT: return sp_can_f32_bits(y_of(io, SP_Y_SHAFT(n, sub)));
    case V_ELASTIC: return sp_can_f32_bits(y_of(io, SP_Y_ELASTIC(n, sub)));
    case V_STEP: return io != NULL ? io->step : 0u;
    case V_RX_COUNT: return d->counts.rx[sub - 1u];
    case V_LAST_ABORT: return d->last_abort;
    case V_LOAD: return sp_can_f32_bits((double)d->load_nm[sub - 1u]);
    case V_ERROR_CODE: return d->error_code;
    case V_ABORT_OPTION: return (uint32_t)(int32_t)d->abort_option;
    case V_CONTROLWORD: return d->controlword;
    case V_STATUSWORD: return co_statusword(d);
    case V_QS_OPTION: return (uint32_t)(int32_t)d->quick_stop_option;
    case V_MODE:
    case V_MODE_DISPLAY: return (uint32_t)(int32_t)d->mode;
    case V_POSITION:
        angle_of(io, 1, &turns, &fraction);
        return increments(d, turns, fraction);
    case V_VELOCITY:
        return (uint32_t)sp_can_quantize(y_of(io, SP_Y_SPEED(n, 1)) *
                                             (double)d->cfg.increments_per_rev /
                                             (2.0 * CO_PI),
                                         1.0, &sat);
    case V_TARGET: return (uint32_t)(int32_t)d->target_permille;
    case V_MAX_TORQUE: return d->max_permille;
    case V_DEMAND:
    case V_ACTUAL: return (uint32_t)sp_can_quantize(d->demand_permille, 1.0, &sat);
    case V_RATED: return (uint32_t)floor(d->cfg.rated_torque_nm * MNM_PER_NM + 0.5);
    case V_SLOPE: return d->slope_permille_s;
    case V_ENC_INC: return d->cfg.increments_per_rev;
    case V_ENC_REV: return 1u;
    case V_OFFSET: return (uint32_t)(int32_t)d->offset_permille;
    case V_SUPPORTED: return SUPPORTED_MODES;
    default: return 0u;
    }
}

uint32_t co_read(const sp_cia402_t *d, const co_io_t *io, uint16_t index, uint8_t sub,
                 uint8_t *buf, size_t *len)
{
    uint32_t abort = 0u;
    const co_row_t *r = co_find(d, index, sub, &abort);
    size_t size;
    size_t i;
    uint32_t v;

    if (r == NULL) {
        return abort;
    }
    if (r->type == SP_CO_VISIBLE_STRING) {
        const uint8_t *s = d->label;
        size = d->label_len;
        if (r->var == V_DEVICE_NAME) {
            s = (const uint8_t *)device_name;
            size = sizeof device_name - 1u;
        }
        for (i = 0; i < size; ++i) {
            buf[i] = s[i];
        }
        *len = size;
        return 0u;
    }
    size = type_size(r->type);
    v = get_value(d, io, r, index, sub);
    for (i = 0; i < size; ++i) {
        buf[i] = (uint8_t)(v >> (EMU_BYTE_BITS * i));
    }
    *len = size;
    return 0u;
}

/* A mapping entry is valid when it names an existing object that may go into a PDO of
 * this direction, mapped whole (no bit slices). */
static uint32_t check_entry(const sp_cia402_t *d, uint32_t entry, uint8_t dir)
{
    uint32_t abort = 0u;
    const co_row_t *r = co_find(d, (uint16_t)(entry >> CO_MAP_INDEX_SHIFT),
                                (uint8_t)(entry >> CO_MAP_SUB_SHIFT), &abort);

    if (r == NULL) {
        return abort == CO_ABORT_NO_SUB ? CO_ABORT_NOT_MAPPABLE : abort;
    }
    if ((r->pdo & dir) == 0u || (entry & CO_MAP_BITS_MASK) != EMU_BYTE_BITS * type_size(r->type)) {
        return CO_ABORT_NOT_MAPPABLE;
    }
    return 0u;
}

/* Identifiers CiA 301 reserves for other services (NMT, SYNC/EMCY of node 0..127 range
 * edges, SDO, heartbeat, LSS): a PDO may not use them. */
static int restricted_id(uint32_t id)
{
    static const struct {
        uint32_t low;
        uint32_t high;
    } reserved[] = {{0x000u, 0x07Fu}, {0x101u, 0x180u}, {0x581u, 0x5FFu}, {0x601u, 0x67Fu},
                    {0x6E0u, 0x6FFu}, {0x701u, 0x77Fu}, {0x780u, UINT32_MAX}};
    size_t i;

    for (i = 0; i < sizeof reserved / sizeof reserved[0]; ++i) {
        if (id >= reserved[i].low && id <= reserved[i].high) {
            return 1;
        }
    }
    return 0;
}

static uint32_t set_pdo(sp_cia402_t *d, const co_row_t *r, uint16_t index, uint8_t sub,
                        uint32_t v)
{
    unsigned k = (unsigned)(index & IDX_PDO_NUMBER_MASK);
    int tx = (index >= IDX_TPDO_FIRST);
    sp_co_pdo_t *p = tx ? &d->tpdo[k] : &d->rpdo[k];
    int valid = (p->cob_id & CO_COB_INVALID) == 0u;
    uint32_t abort;
    unsigned i;
    unsigned bits = 0u;

    switch (r->var) {
    case V_PDO_COB:
        if ((v & COB_ID_EXTENDED_BITS & ~CO_COB_NO_RTR) != 0u) {
            return CO_ABORT_RANGE;
        }
        if ((v & CO_COB_INVALID) == 0u) {
            if (restricted_id(v & EMU_ID_STD_MAX)) {
                return CO_ABORT_RANGE;
            }
            if (valid && (v & EMU_ID_STD_MAX) != (p->cob_id & EMU_ID_STD_MAX)) {
                return CO_ABORT_RANGE;
            }
        }
        p->cob_id = v;
        p->seen = 0u;
        p->latched = 0u;
        p->sent = 0u;
        p->syncs = 0u;
        p->age = 0u;
        return 0u;
    case V_PDO_TYPE:
        if (v > CO_TYPE_SYNC_MAX && v < CO_TYPE_EVENT) {
            return CO_ABORT_RANGE;
        }
        p->type = (uint8_t)v;
        return 0u;
    case V_PDO_INHIBIT: p->inhibit_100us = (uint16_t)v; return 0u;
    case V_PDO_EVENT: p->event_ms = (uint16_t)v; return 0u;
    case V_MAP_COUNT:
        if (valid) {
            return CO_ABORT_STATE;
        }
        for (i = 0; i < v; ++i) {
            abort = check_entry(d, p->map[i], tx ? SP_CO_MAP_TPDO : SP_CO_MAP_RPDO);
            if (abort != 0u) {
                return abort;
            }
            bits += (unsigned)(p->map[i] & CO_MAP_BITS_MASK);
        }
        if (bits > SP_CO_FRAME_LEN * EMU_BYTE_BITS) {
            return CO_ABORT_MAP_LENGTH;
        }
        p->n_map = (uint8_t)v;
        co_pdo_recompute(p);
        return 0u;
    case V_MAP_ENTRY:
        if (valid || p->n_map != 0u) {
            return CO_ABORT_STATE;
        }
        if (v != 0u) {
            abort = check_entry(d, v, tx ? SP_CO_MAP_TPDO : SP_CO_MAP_RPDO);
            if (abort != 0u) {
                return abort;
            }
        }
        p->map[sub - 1u] = v;
        return 0u;
    default: return CO_ABORT_RANGE;
    }
}

static uint32_t set_value(sp_cia402_t *d, const co_row_t *r, uint16_t index, uint8_t sub,
                          uint32_t v, int64_t sv)
{
    switch (r->var) {
    case V_SYNC_COB: d->sync_cob = v; return 0u;
    case V_CYCLE:
        d->cycle_us = v;
        d->sync_limit = co_steps(d, SYNC_WINDOW_S_PER_US * (double)v);
        d->sync_seen = 0u;
        return 0u;
    case V_HB_CONSUMER:
        if ((v >> CO_HB_NODE_SHIFT) == d->node_id && (v & HB_TIME_MASK) != 0u) {
            return CO_ABORT_RANGE;
        }
        d->hb_consumer = v;
        d->hb_limit = ((v >> CO_HB_NODE_SHIFT) & HB_NODE_MASK) == 0u
                          ? 0u
                          : co_steps(d, CO_S_PER_MS * (double)(v & HB_TIME_MASK));
        d->hb_seen = 0u;
        return 0u;
    case V_HB_TIME:
        d->heartbeat_ms = (uint16_t)v;
        d->hb_period = co_steps(d, CO_S_PER_MS * (double)v);
        return 0u;
    case V_PDO_COB:
    case V_PDO_TYPE:
    case V_PDO_INHIBIT:
    case V_PDO_EVENT:
    case V_MAP_COUNT:
    case V_MAP_ENTRY: return set_pdo(d, r, index, sub, v);
    case V_ABORT_OPTION: d->abort_option = (int16_t)sv; return 0u;
    case V_QS_OPTION:
        /* In torque modes every stopping ramp is the same torque-off; the codes that stop
         * on a current or voltage limit have no meaning for a torque-fed plant. */
        if (sv == QS_CURRENT_LIMIT || sv == QS_VOLTAGE_LIMIT) {
            return CO_ABORT_RANGE;
        }
        d->quick_stop_option = (int16_t)sv;
        return 0u;
    case V_CONTROLWORD:
        d->controlword = (uint16_t)v;
        co_drive_control(d);
        return 0u;
    case V_MODE:
        if (sv != CO_MODE_NONE && sv != CO_MODE_PROFILE_TORQUE && sv != CO_MODE_CYCLIC_TORQUE) {
            return CO_ABORT_RANGE;
        }
        d->mode = (int8_t)sv;
        return 0u;
    case V_TARGET: d->target_permille = (int16_t)sv; return 0u;
    case V_MAX_TORQUE: d->max_permille = (uint16_t)v; return 0u;
    case V_SLOPE: d->slope_permille_s = v; return 0u;
    case V_OFFSET: d->offset_permille = (int16_t)sv; return 0u;
    default: return CO_ABORT_READ_ONLY;
    }
}

uint32_t co_write(sp_cia402_t *d, uint16_t index, uint8_t sub, const uint8_t *buf, size_t len,
                  int from_pdo)
{
    uint32_t abort = 0u;
    const co_row_t *r = co_find(d, index, sub, &abort);
    size_t size;
    size_t i;
    uint32_t v = 0u;
    int64_t sv;

    if (r == NULL) {
        return abort;
    }
    if (r->access != sp_co_access_rw || (from_pdo && (r->pdo & SP_CO_MAP_RPDO) == 0u)) {
        return CO_ABORT_READ_ONLY;
    }
    if (r->type == SP_CO_VISIBLE_STRING) {
        if (len > (size_t)r->high) {
            return CO_ABORT_LENGTH;
        }
        for (i = 0; i < len; ++i) {
            d->label[i] = buf[i];
        }
        d->label_len = (uint8_t)len;
        return 0u;
    }
    size = type_size(r->type);
    if (len != size) {
        return CO_ABORT_LENGTH;
    }
    for (i = 0; i < size; ++i) {
        v |= (uint32_t)buf[i] << (EMU_BYTE_BITS * i);
    }
    sv = (int64_t)v;
    if (is_signed(r->type)) {
        uint32_t sign = 1u << (EMU_BYTE_BITS * size - 1u);
        sv = (v & sign) != 0u ? (int64_t)v - ((int64_t)sign << 1) : (int64_t)v;
    }
    if (r->type == SP_CO_REAL32) {
        double value;
        /* Loads are plant inputs: a non-finite one would poison the state for good. */
        if (sp_can_f32_value(v, &value) != 0) {
            return CO_ABORT_RANGE;
        }
        d->load_nm[sub - 1u] = (float)value;
        return 0u;
    }
    if (sv < r->low || sv > r->high) {
        return CO_ABORT_RANGE;
    }
    return set_value(d, r, index, sub, v, sv);
}

void sp_cia402_config_default(sp_cia402_config_t *cfg)
{
    cfg->rated_torque_nm = 1.0;
    cfg->increments_per_rev = DEFAULT_INCREMENTS_PER_REV;
    cfg->heartbeat_ms = DEFAULT_HEARTBEAT_MS;
}

const char *sp_cia402_param_name(sp_cia402_param_t param)
{
    switch (param) {
    case sp_cia402_param_none: return "none";
    case sp_cia402_param_node_id: return "node_id";
    case sp_cia402_param_rated_torque: return "rated_torque";
    case sp_cia402_param_increments_per_rev: return "increments_per_rev";
    case sp_cia402_param_plant: return "masses";
    case sp_cia402_param_count: break;
    }
    return "unknown parameter";
}

const char *sp_co_rx_name(sp_co_rx_t r)
{
    switch (r) {
    case sp_co_rx_nmt: return "nmt";
    case sp_co_rx_sync: return "sync";
    case sp_co_rx_sdo: return "sdo";
    case sp_co_rx_rpdo: return "rpdo";
    case sp_co_rx_heartbeat: return "heartbeat";
    case sp_co_rx_unknown_id: return "unknown_id";
    case sp_co_rx_wrong_length: return "wrong_length";
    case sp_co_rx_frame_kind: return "frame_kind";
    case sp_co_rx_bad_state: return "bad_state";
    case sp_co_rx_bad_command: return "bad_command";
    case sp_co_rx_count: break;
    }
    return "unknown outcome";
}

size_t sp_cia402_object_count(int n_masses)
{
    size_t count = 0u;
    size_t i;

    for (i = 0; i < N_ROWS; ++i) {
        unsigned last = rows[i].sub_last == CO_SUB_MASSES ? (unsigned)n_masses : rows[i].sub_last;
        count += (size_t)rows[i].index_count * (size_t)(last + 1u - rows[i].sub);
    }
    return count;
}

int sp_cia402_object(int n_masses, size_t i, sp_co_object_t *obj)
{
    size_t row;
    size_t start = 0u;
    size_t k;

    /* Rows are sorted by first index, but a PDO row covers four indices, so walk the
     * indices in order and take every row that covers each. */
    for (k = 0; k < N_ROWS; ++k) {
        const co_row_t *r = &rows[k];
        unsigned rep;
        if (k > 0 && rows[k - 1].index == r->index) {
            continue;
        }
        for (rep = 0; rep < r->index_count; ++rep) {
            for (row = k; row < N_ROWS && rows[row].index == r->index; ++row) {
                const co_row_t *s = &rows[row];
                unsigned last = s->sub_last == CO_SUB_MASSES ? (unsigned)n_masses : s->sub_last;
                size_t span = (size_t)(last + 1u - s->sub);
                if (i < start + span) {
                    obj->index = (uint16_t)(s->index + rep);
                    obj->sub = (uint8_t)(s->sub + (i - start));
                    obj->object_code = s->object_code;
                    obj->type = s->type;
                    obj->access = s->access;
                    obj->pdo = s->pdo;
                    obj->low = s->low;
                    obj->high = s->high;
                    obj->object_name = s->object_name;
                    obj->name = s->name;
                    obj->numbered = (uint8_t)(last != s->sub);
                    return 0;
                }
                start += span;
            }
        }
    }
    return -1;
}
