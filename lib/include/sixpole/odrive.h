/// sixpole ODrive profile: the emulator impersonates an ODrive axis speaking CANSimple.
///
/// The protocol (identifiers node_id << 5 | cmd_id, float32 payloads in turns, turns/s and
/// N m) is specified in lib/src/emu/PROTOCOL.md, section "ODrive". The profile runs inside
/// sp_emu_t (emu.h) when sp_emu_config_t.profile is sp_profile_odrive; this header only
/// holds its configuration and per-instance state, both plain data with no pointers.
#ifndef SIXPOLE_ODRIVE_H
#define SIXPOLE_ODRIVE_H

#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The CANSimple identifier table in use (they differ at some command ids).
typedef enum {
    sp_odrive_v0_6 = 0,  ///< firmware 0.6 (default)
    sp_odrive_v0_5       ///< firmware 0.5
} sp_odrive_version_t;

/// Configuration of the virtual ODrive: the `can:` keys of the odrive profile.
typedef struct {
    sp_odrive_version_t version;   ///< can.odrive_version
    double heartbeat_period_s;     ///< Heartbeat period, >= 0; 0 turns it off (0.1)
    double encoder_period_s;       ///< Get_Encoder_Estimates period, >= 0; 0 off (0.01)
    double vel_limit_turn_s;       ///< controller velocity limit, > 0 (2 turn/s)
    double current_limit_a;        ///< motor current limit, > 0 (10 A)
    double torque_constant_nm_a;   ///< torque constant, > 0 (0.04 N m/A)
} sp_odrive_config_t;

/// Per-instance state of the virtual ODrive (read-only for the caller).
typedef struct {
    uint32_t axis_state;           ///< ODrive AxisState (1 IDLE, 8 CLOSED_LOOP_CONTROL)
    uint32_t axis_error;           ///< active error bits
    uint32_t heartbeat_every;      ///< Heartbeat period in steps; 0 = off
    uint32_t encoder_every;        ///< Get_Encoder_Estimates period in steps; 0 = off
    sp_real_t input_torque_nm;     ///< last Set_Input_Torque
} sp_odrive_t;

#ifdef __cplusplus
}
#endif

#endif
