/* The CANopen slave and CiA 402 drive behind the cia402 profile: object dictionary
 * (canopen_od.c), SDO server (canopen_sdo.c), NMT, heartbeat and EMCY (canopen_nmt.c),
 * PDOs and SYNC (canopen_pdo.c) and the drive (profile_cia402.c). The functions work on an
 * sp_cia402_t and a view of the plant, so they do not depend on how the emulator holds
 * them; profile_cia402.c adapts them to sp_emu_t. Nothing here can fail once
 * co_check has accepted the configuration. */
#ifndef SIXPOLE_CANOPEN_H
#define SIXPOLE_CANOPEN_H

#include "sixpole/cia402.h"
#include "sixpole/emu.h"

#include "emu_frame.h"

#if SP_REAL_IS_FLOAT
#define co_check co_check_f
#define co_power_on co_power_on_f
#define co_receive co_receive_f
#define co_before_step co_before_step_f
#define co_after_step co_after_step_f
#define co_read co_read_f
#define co_write co_write_f
#define co_find co_find_f
#define co_sdo_receive co_sdo_receive_f
#define co_reset_comm co_reset_comm_f
#define co_reset_app co_reset_app_f
#define co_nmt_receive co_nmt_receive_f
#define co_heartbeat_receive co_heartbeat_receive_f
#define co_emcy co_emcy_f
#define co_flush co_flush_f
#define co_enqueue co_enqueue_f
#define co_comm_loss co_comm_loss_f
#define co_steps co_steps_f
#define co_pdo_receive co_pdo_receive_f
#define co_sync_receive co_sync_receive_f
#define co_pdo_step co_pdo_step_f
#define co_pdo_recompute co_pdo_recompute_f
#define co_rpdo_apply co_rpdo_apply_f
#define co_drive_reset co_drive_reset_f
#define co_drive_control co_drive_control_f
#define co_statusword co_statusword_f
#define co_add co_add_f
#endif

/* The plant as the drive sees it: the outputs of the last step (SP_NY(n) values), the
 * index of that step, and the angle of every mass at the start of that step as whole
 * turns and a fraction of a turn (element i - 1 for mass i; NULL: all angles 0). */
typedef struct {
    const sp_plant_t *plant;
    const sp_real_t *y;
    uint32_t step;
    const long *turns;
    const double *fraction;
} co_io_t;

/* Abort codes (CiA 301, 7.2.4.3.17). */
#define CO_ABORT_TOGGLE 0x05030000u
#define CO_ABORT_COMMAND 0x05040001u
#define CO_ABORT_WRITE_ONLY 0x06010001u
#define CO_ABORT_READ_ONLY 0x06010002u
#define CO_ABORT_NO_OBJECT 0x06020000u
#define CO_ABORT_NOT_MAPPABLE 0x06040041u
#define CO_ABORT_MAP_LENGTH 0x06040042u
#define CO_ABORT_LENGTH 0x06070010u
#define CO_ABORT_NO_SUB 0x06090011u
#define CO_ABORT_RANGE 0x06090030u
#define CO_ABORT_STATE 0x08000022u

/* Emergency error codes (CiA 301 table 21, CiA 402). */
#define CO_EMCY_RESET 0x0000u
#define CO_EMCY_SYNC 0x8100u
#define CO_EMCY_HEARTBEAT 0x8130u
#define CO_EMCY_PDO_SHORT 0x8210u
#define CO_EMCY_PDO_LONG 0x8220u
#define CO_EMCY_RPDO_TIMEOUT 0x8250u

/* Function codes of the predefined connection set. */
#define CO_FC_EMCY 0x080u
#define CO_FC_SDO_TX 0x580u
#define CO_FC_SDO_RX 0x600u
#define CO_FC_HEARTBEAT 0x700u
#define CO_FC_TPDO1 0x180u
#define CO_FC_RPDO1 0x200u
#define CO_FC_PDO_STEP 0x100u   /* from one PDO's function code to the next one's */
#define CO_COB_SYNC 0x080u      /* the SYNC message's default COB-ID */
#define CO_COB_INVALID 0x80000000u
#define CO_COB_NO_RTR 0x40000000u

/* A row of the dictionary; rows cover a range of indices (the PDO parameters) and of
 * sub-indices. CO_SUB_MASSES as the last sub-index means "one per mass". */
#define CO_SUB_MASSES 0xFFu

/* A PDO mapping entry (CiA 301, 7.5.2.36): index << 16 | sub << 8 | length in bits. */
#define CO_MAP_INDEX_SHIFT 16
#define CO_MAP_SUB_SHIFT 8
#define CO_MAP_BITS_MASK 0xFFu
#define CO_MAP_ENTRY(index, sub, bits) \
    (((uint32_t)(index) << CO_MAP_INDEX_SHIFT) | ((uint32_t)(sub) << CO_MAP_SUB_SHIFT) | (bits))

/* Node-ID range (CiA 301, 7.3.1) and the largest sub-index of a per-mass array (255
 * is reserved). */
#define CO_NODE_ID_MAX 127u
#define CO_SUB_MAX 254
#define CO_NODE_ID_MASK 0x7Fu
/* A heartbeat consumer entry (0x1016) holds the node-ID it watches from bit 16. */
#define CO_HB_NODE_SHIFT 16

/* Modes of operation (0x6060) the drive offers: its torque modes (CiA 402, 6.2.12). */
#define CO_MODE_NONE 0
#define CO_MODE_PROFILE_TORQUE 4
#define CO_MODE_CYCLIC_TORQUE 10

/* Error register bits (object 0x1001). */
#define CO_ERR_GENERIC 0x01u
#define CO_ERR_COMMUNICATION 0x10u

/* PDO transmission types (CiA 301, 7.5.2.35): 0..240 synchronous (every type-th SYNC,
 * 0 acyclic), 254 and 255 event-driven. */
#define CO_TYPE_SYNC_MAX 240u
#define CO_TYPE_EVENT 254u

/* The dictionary's time units: ms (event timers, heartbeats) and 100 us (inhibit). */
#define CO_S_PER_MS 1e-3
#define CO_S_PER_100US 1e-4
typedef struct {
    uint16_t index;
    uint8_t index_count;
    uint8_t sub;
    uint8_t sub_last;
    uint8_t object_code;
    uint8_t type;
    uint8_t access;
    uint8_t pdo;
    uint8_t var;
    int64_t low;
    int64_t high;
    const char *object_name;
    const char *name;
} co_row_t;

/* canopen_od.c */
int co_check(const sp_cia402_config_t *cfg, unsigned node_id, const sp_plant_t *plant,
             sp_cia402_param_t *param);
const co_row_t *co_find(const sp_cia402_t *d, uint16_t index, uint8_t sub, uint32_t *abort);
/* Reads an entry's value as its little-endian bytes (*len of them, at most
 * SP_CO_VALUE_MAX); returns 0 or an abort code. */
uint32_t co_read(const sp_cia402_t *d, const co_io_t *io, uint16_t index, uint8_t sub,
                 uint8_t *buf, size_t *len);
/* Writes len bytes to an entry, checking access (unless from_pdo, which may write the
 * RPDO-mappable objects only), length and range; returns 0 or an abort code. */
uint32_t co_write(sp_cia402_t *d, uint16_t index, uint8_t sub, const uint8_t *buf, size_t len,
                  int from_pdo);
uint32_t co_steps(const sp_cia402_t *d, double seconds);
void co_add(uint32_t *count, uint32_t n);

/* canopen_nmt.c */
void co_reset_comm(sp_cia402_t *d);
void co_reset_app(sp_cia402_t *d);
sp_co_rx_t co_nmt_receive(sp_cia402_t *d, const sp_can_frame_t *f);
sp_co_rx_t co_heartbeat_receive(sp_cia402_t *d, const sp_can_frame_t *f);
void co_enqueue(sp_cia402_t *d, uint32_t id, const uint8_t *data, uint8_t len);
void co_emcy(sp_cia402_t *d, uint16_t code);
size_t co_flush(sp_cia402_t *d, sp_can_frame_t *out, size_t at, size_t out_len);
void co_comm_loss(sp_cia402_t *d, uint16_t code);

/* canopen_sdo.c: answers one request (DLC 8) into answer[8]; returns 1, or 0 when the
 * request (a client's abort) takes no answer. */
int co_sdo_receive(sp_cia402_t *d, const co_io_t *io, const uint8_t *req, uint8_t *answer);

/* canopen_pdo.c */
sp_co_rx_t co_pdo_receive(sp_cia402_t *d, int n, const sp_can_frame_t *f);
sp_co_rx_t co_sync_receive(sp_cia402_t *d, const sp_can_frame_t *f);
void co_rpdo_apply(sp_cia402_t *d, int n);
void co_pdo_recompute(sp_co_pdo_t *p);
size_t co_pdo_step(sp_cia402_t *d, const co_io_t *io, uint32_t k, sp_can_frame_t *out,
                   size_t at, size_t out_len);

/* profile_cia402.c: the drive. */
void co_drive_reset(sp_cia402_t *d);
void co_drive_control(sp_cia402_t *d);
uint16_t co_statusword(const sp_cia402_t *d);

/* The whole slave. co_power_on needs a configuration co_check accepted. co_receive and
 * co_after_step write at most SP_CIA402_REPLY_FRAMES / SP_CIA402_STEP_FRAMES frames and
 * return their number; co_before_step advances the monitors and returns the motor torque
 * for the coming step in N m. */
void co_power_on(sp_cia402_t *d, const sp_cia402_config_t *cfg, unsigned node_id,
                 const sp_plant_t *plant);
sp_co_rx_t co_receive(sp_cia402_t *d, const co_io_t *io, const sp_can_frame_t *f,
                      sp_can_frame_t *out, size_t out_len, size_t *n_out);
double co_before_step(sp_cia402_t *d);
size_t co_after_step(sp_cia402_t *d, const co_io_t *io, uint32_t k, sp_can_frame_t *out,
                     size_t out_len);

#endif
