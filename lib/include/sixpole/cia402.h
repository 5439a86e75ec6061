/// sixpole CiA 402 profile: the emulator impersonates a CANopen (CiA 301) servo drive with
/// the CiA 402 drive profile in its torque modes.
///
/// The object dictionary, PDO defaults and state machine are specified in
/// lib/src/emu/PROTOCOL.md, section "CiA 402". The profile runs inside sp_emu_t (emu.h)
/// when sp_emu_config_t.profile is sp_profile_cia402; this header only holds its
/// configuration and per-instance state, both plain data with no pointers.
#ifndef SIXPOLE_CIA402_H
#define SIXPOLE_CIA402_H

#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Configuration of the virtual CiA 402 drive: the `can:` keys of the cia402 profile.
typedef struct {
    double rated_torque_nm;          ///< can.rated_torque: 1000 per mille of torque, > 0
    uint32_t increments_per_rev;     ///< can.increments_per_rev (0x608F), >= 1 (65536)
    uint16_t heartbeat_ms;           ///< heartbeat producer time 0x1017 at start; 0 off
} sp_cia402_config_t;

/// Per-instance state of the virtual drive (read-only for the caller).
typedef struct {
    uint8_t nmt_state;               ///< heartbeat state byte (0x7F pre-operational, ...)
    uint16_t controlword;            ///< 0x6040
    uint16_t statusword;             ///< 0x6041
    int8_t mode;                     ///< 0x6061 modes of operation display
} sp_cia402_t;

#ifdef __cplusplus
}
#endif

#endif
