/// sixpole CiA 402 servo drive: a CANopen slave (CiA 301) with the CiA 402 drive profile
/// in its torque modes, as an emulator profile (lib/src/emu/PROTOCOL.md, "CiA 402").
///
/// This header holds what the emulator's configuration and instance need to embed the
/// profile (sp_emu_config_t.cia402, the profile state in sp_emu_t) and the description
/// of the object dictionary that an EDS writer walks. The frame-level entry points are
/// internal to the emulator core (lib/src/emu/canopen.h).
///
/// Units: torques in per mille of the rated torque (0x6071, 0x6077), the rated torque in
/// mN m (0x6076); positions in encoder increments (0x608F per revolution), speeds in
/// increments/s. Every time in the dictionary (heartbeat, event timers, cycle period) is
/// converted to whole steps of the plant at init or when written, so timing follows the
/// emulator's step clock.
///
/// Like the rest of the library it never allocates and never touches the OS.
#ifndef SIXPOLE_CIA402_H
#define SIXPOLE_CIA402_H

#include <stddef.h>
#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

#if SP_REAL_IS_FLOAT
#define sp_cia402_config_default sp_cia402_config_default_f
#define sp_cia402_param_name sp_cia402_param_name_f
#define sp_cia402_object_count sp_cia402_object_count_f
#define sp_cia402_object sp_cia402_object_f
#define sp_co_rx_name sp_co_rx_name_f
#define sp_cia402_default sp_cia402_default_f
#endif

/// Number of receive and of transmit PDOs.
#define SP_CO_PDO_COUNT 4
/// Mapping entries per PDO (8 bytes of at least 8-bit objects).
#define SP_CO_MAP_MAX 8
/// Longest value of a string object (0x1008, 0x2100) and of one SDO transfer, in bytes.
#define SP_CO_VALUE_MAX 32
/// Frames the slave holds for the caller between calls (boot-up, EMCY).
#define SP_CO_TX_QUEUE 3
/// Data bytes of a CANopen frame (classic CAN): PDO, SDO, EMCY.
#define SP_CO_FRAME_LEN 8
/// Largest number of frames one step produces: the queue, a heartbeat, every TPDO.
#define SP_CIA402_STEP_FRAMES (SP_CO_TX_QUEUE + 1 + SP_CO_PDO_COUNT)
/// Largest number of frames one received frame produces (an SDO answer plus the queue).
#define SP_CIA402_REPLY_FRAMES (1 + SP_CO_TX_QUEUE)

/// The profile's part of the `can:` section.
typedef struct {
    double rated_torque_nm;        ///< > 0, `rated_torque`; 0x6076 = 1000 x this (mN m)
    uint32_t increments_per_rev;   ///< >= 1, `increments_per_rev` (0x608F sub 1)
    uint16_t heartbeat_ms;         ///< `heartbeat_ms`: 0x1017 at power-on, 0 off
} sp_cia402_config_t;

/// The configuration value sp_cia402 checks found at fault.
typedef enum {
    sp_cia402_param_none = 0,
    sp_cia402_param_node_id,             ///< outside 1..127
    sp_cia402_param_rated_torque,        ///< not positive, or 1000 x it beyond 32 bits
    sp_cia402_param_increments_per_rev,  ///< zero
    sp_cia402_param_plant,               ///< more masses than a sub-index counts (254)
    sp_cia402_param_count
} sp_cia402_param_t;

/// NMT states, valued as the heartbeat's state byte.
typedef enum {
    sp_co_nmt_initialising = 0x00,
    sp_co_nmt_stopped = 0x04,
    sp_co_nmt_operational = 0x05,
    sp_co_nmt_pre_operational = 0x7F
} sp_co_nmt_t;

/// CiA 402 power states.
typedef enum {
    sp_cia402_not_ready = 0,
    sp_cia402_switch_on_disabled,
    sp_cia402_ready_to_switch_on,
    sp_cia402_switched_on,
    sp_cia402_operation_enabled,
    sp_cia402_quick_stop_active,
    sp_cia402_fault_reaction_active,
    sp_cia402_fault
} sp_cia402_state_t;

/// The outcome of one received frame: accepted kinds first, then rejections. Object
/// 0x2006 sub-index r + 1 counts outcome r.
typedef enum {
    sp_co_rx_nmt = 0,       ///< NMT command to this node or to all
    sp_co_rx_sync,          ///< SYNC (runs output_every steps in lockstep)
    sp_co_rx_sdo,           ///< SDO request, answered (possibly with an abort)
    sp_co_rx_rpdo,          ///< RPDO applied or latched for the next SYNC
    sp_co_rx_heartbeat,     ///< heartbeat of the node 0x1016 watches
    sp_co_rx_unknown_id,    ///< no object of this node listens to the identifier
    sp_co_rx_wrong_length,  ///< a length the service does not allow (RPDO: not the mapped one)
    sp_co_rx_frame_kind,    ///< remote frame, extended identifier or CAN FD frame
    sp_co_rx_bad_state,     ///< not allowed in the NMT state (PDO outside OPERATIONAL, ...)
    sp_co_rx_bad_command,   ///< unknown NMT command
    sp_co_rx_count
} sp_co_rx_t;

/// First rejection: r is a rejection when r >= SP_CO_RX_FIRST_REJECT.
#define SP_CO_RX_FIRST_REJECT sp_co_rx_unknown_id

/// Counters since power-on; every one saturates at UINT32_MAX.
typedef struct {
    uint32_t rx[sp_co_rx_count];   ///< received frames by outcome
    uint32_t sdo_aborts;           ///< SDO requests answered with an abort
    uint32_t rpdo_rejected;        ///< RPDO values outside their object's range (not applied)
    uint32_t emcy;                 ///< EMCY frames produced
    uint32_t tx_dropped;           ///< frames lost because the caller's buffer was full
} sp_co_counts_t;

/// One PDO's communication and mapping parameters and run-time state.
typedef struct {
    uint32_t cob_id;                 ///< as in sub 1 (bit 31: not valid, bit 30: no RTR)
    uint8_t type;                    ///< transmission type
    uint16_t inhibit_100us;          ///< TPDO inhibit time
    uint16_t event_ms;               ///< TPDO event timer, RPDO deadline
    uint8_t n_map;                   ///< mapping sub 0
    uint32_t map[SP_CO_MAP_MAX];     ///< index << 16 | sub << 8 | bits
    uint8_t len;                     ///< bytes the mapping fills
    uint8_t syncs;                   ///< SYNCs since the last synchronous transmission
    uint32_t age;                    ///< steps since the last transmission / reception
    uint8_t seen;                    ///< RPDO: received since it became valid (deadline armed)
    uint8_t latched;                 ///< RPDO: synchronous data waits for the next SYNC
    uint8_t data[SP_CO_FRAME_LEN];   ///< RPDO latched data, TPDO last transmitted data
    uint8_t sent;                    ///< TPDO: data[] holds a transmitted frame
} sp_co_pdo_t;

/// An SDO transfer in progress (segmented) on the server.
typedef struct {
    uint8_t active;                  ///< 0 none, 1 download, 2 upload
    uint8_t toggle;                  ///< toggle bit expected next
    uint16_t index;
    uint8_t sub;
    uint8_t size_known;              ///< download: the client indicated the size
    uint32_t size;                   ///< bytes of the whole transfer
    uint32_t done;                   ///< bytes moved so far
    uint8_t buf[SP_CO_VALUE_MAX];
} sp_co_sdo_t;

/// One CiA 402 drive: the CANopen slave and the drive profile. The emulator owns it; all
/// fields are read-only for callers.
typedef struct {
    sp_cia402_config_t cfg;
    uint8_t node_id;
    int n_masses;
    double step_s;

    uint8_t nmt;                     ///< sp_co_nmt_t
    uint8_t error_register;          ///< 0x1001
    uint32_t sync_cob;               ///< 0x1005
    uint32_t cycle_us;               ///< 0x1006
    uint16_t heartbeat_ms;           ///< 0x1017
    uint32_t hb_consumer;            ///< 0x1016 sub 1: node << 16 | ms
    float load_nm[SP_MAX_MASSES];    ///< 0x2010: torque added to mass i (N m)
    long turns[SP_MAX_MASSES];       ///< angle of mass i at the start of the last step:
    double fraction[SP_MAX_MASSES];  ///< whole turns and fraction (sp_plant_angle)
    uint8_t label[SP_CO_VALUE_MAX];  ///< 0x2100
    uint8_t label_len;
    sp_co_pdo_t rpdo[SP_CO_PDO_COUNT];
    sp_co_pdo_t tpdo[SP_CO_PDO_COUNT];
    sp_co_sdo_t sdo;
    uint32_t last_abort;             ///< 0x2007: the last abort code sent

    uint32_t hb_period;              ///< heartbeat period in steps (0 off)
    uint32_t sync_limit;             ///< steps without SYNC before a SYNC timeout (0 off)
    uint32_t sync_age;
    uint8_t sync_seen;
    uint8_t sync_due;                ///< a SYNC arrived; the next step answers it
    uint32_t hb_limit;               ///< steps without the watched heartbeat (0 off)
    uint32_t hb_age;
    uint8_t hb_seen;

    uint8_t state;                   ///< sp_cia402_state_t
    uint16_t controlword;            ///< 0x6040
    uint8_t reset_bit;               ///< controlword bit 7 as last written (fault reset edge)
    int8_t mode;                     ///< 0x6060
    int16_t target_permille;         ///< 0x6071
    int16_t offset_permille;         ///< 0x60B2
    uint16_t max_permille;           ///< 0x6072
    uint32_t slope_permille_s;       ///< 0x6087
    int16_t abort_option;            ///< 0x6007
    int16_t quick_stop_option;       ///< 0x605A
    uint16_t error_code;             ///< 0x603F
    double demand_permille;          ///< torque demand (after slope and limit)
    uint8_t limited;                 ///< the demand was clamped to 0x6072 (statusword bit 11)

    uint8_t tx_len;
    uint16_t tx_id[SP_CO_TX_QUEUE];  ///< queued frames (boot-up, EMCY): identifier,
    uint8_t tx_dlc[SP_CO_TX_QUEUE];  ///< length
    uint8_t tx_data[SP_CO_TX_QUEUE][SP_CO_FRAME_LEN];  ///< and data
    sp_co_counts_t counts;
} sp_cia402_t;

/// CANopen data types (CiA 301 object 0x0001..), as used in the dictionary and the EDS.
#define SP_CO_BOOLEAN 0x01u
#define SP_CO_INTEGER8 0x02u
#define SP_CO_INTEGER16 0x03u
#define SP_CO_INTEGER32 0x04u
#define SP_CO_UNSIGNED8 0x05u
#define SP_CO_UNSIGNED16 0x06u
#define SP_CO_UNSIGNED32 0x07u
#define SP_CO_REAL32 0x08u
#define SP_CO_VISIBLE_STRING 0x09u

/// Access of an entry.
typedef enum {
    sp_co_access_const = 0,
    sp_co_access_ro,
    sp_co_access_rw
} sp_co_access_t;

/// Object codes of the EDS.
#define SP_CO_OBJ_VAR 0x7u
#define SP_CO_OBJ_ARRAY 0x8u
#define SP_CO_OBJ_RECORD 0x9u

/// PDO-mapping flags of an entry.
#define SP_CO_MAP_TPDO 0x01u
#define SP_CO_MAP_RPDO 0x02u

/// One sub-index of the dictionary as sp_cia402_object describes it.
typedef struct {
    uint16_t index;
    uint8_t sub;
    uint8_t object_code;      ///< SP_CO_OBJ_* of the index
    uint8_t type;             ///< SP_CO_* data type
    uint8_t access;           ///< sp_co_access_t
    uint8_t pdo;              ///< SP_CO_MAP_* flags
    int64_t low;              ///< lowest value a write accepts (integers; strings: 0)
    int64_t high;             ///< highest value (strings: the longest length)
    const char *object_name;  ///< name of the index (static)
    const char *name;         ///< name of the sub-index (static; the index's for a VAR)
    uint8_t numbered;         ///< 1: several sub-indices share the name (append the number)
} sp_co_object_t;

/// Fills cfg with the profile's defaults: rated torque 1 N m, 65536 increments per
/// revolution, heartbeat 100 ms.
void sp_cia402_config_default(sp_cia402_config_t *cfg);

/// The configuration key of a parameter ("rated_torque"); never NULL.
const char *sp_cia402_param_name(sp_cia402_param_t param);

/// The snake_case name of an outcome ("wrong_length"); never NULL.
const char *sp_co_rx_name(sp_co_rx_t r);

/// Number of sub-indices in the dictionary of a drive for an n-mass plant.
size_t sp_cia402_object_count(int n_masses);

/// Describes sub-index number i (0 .. sp_cia402_object_count - 1, in ascending index and
/// sub-index order) of the dictionary for an n-mass plant. Returns 0, or -1 when i is
/// out of range (*obj untouched). Cost: O(number of table rows).
int sp_cia402_object(int n_masses, size_t i, sp_co_object_t *obj);

/// The power-on value of one entry for a drive with configuration cfg (accepted by the
/// emulator's checks) at node_id on an n-mass plant, as little-endian bytes (*len of them,
/// at most SP_CO_VALUE_MAX, into buf); plant quantities read 0. Returns 0, or the SDO
/// abort code of a missing entry (0x06020000, 0x06090011). Cost: a power-on of a drive
/// on the stack (about 1 KiB) plus a table search.
uint32_t sp_cia402_default(const sp_cia402_config_t *cfg, unsigned node_id, int n_masses,
                           uint16_t index, uint8_t sub, uint8_t *buf, size_t *len);

#ifdef __cplusplus
}
#endif

#endif
