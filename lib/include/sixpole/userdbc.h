/// sixpole emulator, user-DBC profile: the emulator speaks a message layout the user
/// brings (the DBC their controller already uses), described as an explicit table.
///
/// The library never reads DBC text. A host tool (sixpole-emu, through cantools) turns a
/// DBC file and the mapping of the `can:` section into an sp_udbc_table_t; a firmware
/// build gets the same table as C initialisers from sixpole-gen. The table says, for every
/// message, its identifier, length and period, and for every signal its bit field (both
/// DBC byte orders), its encoding (unsigned, signed, IEEE float), scale, offset and range,
/// the plant quantity it carries (an input slot of u or an output slot of y) with the
/// factor from the DBC's unit to the plant's SI unit, or its protocol role (alive counter,
/// checksum, multiplexer switch, or a constant). lib/src/emu/PROTOCOL.md ("User DBC") is
/// the specification.
///
/// The table is caller-owned, const, and must outlive the emulator (it may sit in flash);
/// sp_emu_config_t.udbc points at it. Like the rest of the library nothing here allocates
/// or touches the OS.
#ifndef SIXPOLE_USERDBC_H
#define SIXPOLE_USERDBC_H

#include <stddef.h>
#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

#if SP_REAL_IS_FLOAT
#define sp_udbc_check sp_udbc_check_f
#define sp_udbc_fault_name sp_udbc_fault_name_f
#define sp_udbc_get_raw sp_udbc_get_raw_f
#define sp_udbc_put_raw sp_udbc_put_raw_f
#define sp_udbc_crc8_sae_j1850 sp_udbc_crc8_sae_j1850_f
#define sp_udbc_decode sp_udbc_decode_f
#define sp_udbc_encode sp_udbc_encode_f
#define sp_udbc_range sp_udbc_range_f
#endif

/// Most messages and signals one table holds (the per-message state in sp_emu_t is sized
/// by SP_UDBC_MAX_MESSAGES).
#define SP_UDBC_MAX_MESSAGES 32
#define SP_UDBC_MAX_SIGNALS 256
/// Most frames the sent messages of one table make in one step, when all their periods
/// meet (a multiplexed message makes one frame per multiplexer value); sp_udbc_check
/// refuses a table with more. SP_EMU_MAX_FRAMES(n) is at least this.
#define SP_UDBC_MAX_FRAMES 16

/// Byte order of a signal, as the DBC's @0 / @1.
typedef enum {
    sp_udbc_big_endian = 0,     ///< @0, Motorola: start bit is the most significant bit
    sp_udbc_little_endian = 1   ///< @1, Intel: start bit is the least significant bit
} sp_udbc_order_t;

/// Encoding of a signal's raw value.
typedef enum {
    sp_udbc_unsigned = 0,  ///< unsigned integer, 1..64 bits
    sp_udbc_signed,        ///< two's complement, 2..64 bits
    sp_udbc_float32,       ///< IEEE 754 binary32 (SIG_VALTYPE_ 1), 32 bits
    sp_udbc_float64        ///< IEEE 754 binary64 (SIG_VALTYPE_ 2), 64 bits
} sp_udbc_encoding_t;

/// What a signal carries.
typedef enum {
    sp_udbc_constant = 0,  ///< unmapped: sent as `initial`, ignored when received
    sp_udbc_input,         ///< received: u[slot] = physical value * to_plant
    sp_udbc_output,        ///< sent: physical value = y[slot] / to_plant
    sp_udbc_counter,       ///< alive counter (PROTOCOL.md, rolling counter rule, mod 2^bits)
    sp_udbc_checksum,      ///< checksum of the message (the message's checksum kind)
    sp_udbc_mux            ///< the multiplexer switch of the message
} sp_udbc_role_t;

/// Checksum algorithms, computed over the message's bytes except the checksum signal's
/// (PROTOCOL.md, "User DBC").
typedef enum {
    sp_udbc_no_checksum = 0,
    sp_udbc_crc8_sae_j1850_kind,  ///< CRC-8 SAE J1850: poly 0x1D, init 0xFF, xorout 0xFF
    sp_udbc_checksum_count
} sp_udbc_checksum_t;

/// One signal. Physical value = raw * scale + offset, in the DBC's unit.
typedef struct {
    uint16_t start_bit;      ///< DBC start bit (as written in the DBC file)
    uint8_t bits;            ///< length in bits, 1..64
    uint8_t order;           ///< sp_udbc_order_t
    uint8_t encoding;        ///< sp_udbc_encoding_t
    uint8_t role;            ///< sp_udbc_role_t
    int16_t mux_value;       ///< -1: always present; else only when the switch has this value
    double scale;            ///< != 0
    double offset;
    double min;              ///< physical range; min > max: none (a DBC's 0|0)
    double max;
    double to_plant;         ///< plant SI unit per DBC unit (rpm: 2 pi / 60), != 0
    int slot;                ///< input: index into u (SP_U_*); output: index into y (SP_Y_*)
    double initial;          ///< constant: the physical value sent
} sp_udbc_signal_t;

/// One message: signals[first_signal .. first_signal + n_signals - 1] of the table.
typedef struct {
    uint32_t id;             ///< 11-bit or 29-bit identifier (no flag bits)
    uint8_t flags;           ///< SP_CAN_EXTENDED, SP_CAN_FD (emu.h)
    uint8_t len;             ///< data length in bytes (a CAN FD length when FD)
    uint8_t to_emulator;     ///< 1: the controller sends it, the emulator receives it
    uint8_t checksum;        ///< sp_udbc_checksum_t (needs one checksum signal)
    uint8_t trigger;         ///< received: 1 makes it a lockstep trigger and feeds the watchdog
    double period_s;         ///< sent: cycle time (GenMsgCycleTime), > 0
    uint16_t first_signal;
    uint16_t n_signals;
} sp_udbc_message_t;

/// A complete layout.
typedef struct {
    const sp_udbc_message_t *messages;
    int n_messages;                     ///< 1..SP_UDBC_MAX_MESSAGES
    const sp_udbc_signal_t *signals;
    int n_signals;                      ///< 0..SP_UDBC_MAX_SIGNALS
} sp_udbc_table_t;

/// What sp_udbc_check found wrong.
typedef enum {
    sp_udbc_ok = 0,
    sp_udbc_fault_table,        ///< null table, or counts out of range
    sp_udbc_fault_message,      ///< message: identifier, flags, length, period or signal slice
    sp_udbc_fault_bits,         ///< signal: bit field outside the message, or a bad length
    sp_udbc_fault_encoding,     ///< signal: encoding and length do not match
    sp_udbc_fault_scale,        ///< signal: scale or to_plant zero or not finite, or offset,
                                ///< min, max or initial not finite
    sp_udbc_fault_slot,         ///< signal: input or output slot outside the plant's u or y,
                                ///< or an input slot another input of its frame sets
    sp_udbc_fault_role,         ///< signal: role not allowed in this direction
    sp_udbc_fault_checksum,     ///< message: checksum kind without exactly one byte-aligned
                                ///< 8-bit checksum signal, or the converse
    sp_udbc_fault_mux,          ///< message: multiplexed signals without one switch
    sp_udbc_fault_overlap,      ///< two signals present together share a bit
    sp_udbc_fault_duplicate,    ///< two received messages with the same identifier
    sp_udbc_fault_frames,       ///< the sent messages make more than SP_UDBC_MAX_FRAMES frames
    sp_udbc_fault_count
} sp_udbc_fault_kind_t;

/// Where sp_udbc_check found it: message and signal index into the table (-1 when not
/// about one).
typedef struct {
    sp_udbc_fault_kind_t kind;
    int message;
    int signal;
} sp_udbc_fault_t;

/// The per-instance state of the profile (the member `udbc` of sp_emu_t's profile union).
/// Read-only for the caller. The watchdog uses sp_emu_t's own watchdog_limit,
/// watchdog_age and tripped, as the native profile does.
typedef struct {
    uint32_t period_steps[SP_UDBC_MAX_MESSAGES];  ///< sent messages: period in steps
    uint8_t last_counter[SP_UDBC_MAX_MESSAGES];   ///< received: counter last accepted
    uint8_t synced[SP_UDBC_MAX_MESSAGES];         ///< received: 1 once one was accepted
    uint8_t tx_counter[SP_UDBC_MAX_MESSAGES];     ///< sent: alive counter of the next frame
    uint32_t bad_checksum;                        ///< received frames with a wrong checksum
    uint32_t rx_by_message[SP_UDBC_MAX_MESSAGES]; ///< accepted frames per message
    uint32_t rejected_by_message[SP_UDBC_MAX_MESSAGES]; ///< rejected frames per message
    uint8_t tx_message[SP_UDBC_MAX_FRAMES];       ///< transmit schedule: message of each frame
    int16_t tx_mux[SP_UDBC_MAX_FRAMES];           ///< its multiplexer value (-1: none)
    uint32_t n_tx;                                ///< frames in the schedule
} sp_udbc_t;

/// Checks a table against a plant: every rule of PROTOCOL.md ("User DBC") on messages and
/// signals, slots within the plant's u and y (an output slot of an angle needs a plant
/// with angles). Returns SP_OK, or SP_ERR_ARGUMENT with *fault saying what and where
/// (fault may be NULL; a NULL table or plant is the fault `table`, message and signal
/// -1). sp_emu_init runs it for the udbc profile; a host calls it first to
/// report the fault by name. Cost: O(m s^2 bits) for m messages of s signals; stack
/// under 400 bytes.
sp_status_t sp_udbc_check(const sp_udbc_table_t *table, const sp_plant_t *plant,
                          sp_udbc_fault_t *fault);

/// Static snake_case name of a fault kind ("overlap"); never NULL.
const char *sp_udbc_fault_name(sp_udbc_fault_kind_t kind);

/// The raw bit field of a signal in data (len bytes; the field must lie inside it, which
/// sp_udbc_check guarantees for a checked table), zero-extended to 64 bits; and its
/// converse, which writes the low `bits` bits of raw and leaves every other bit of data
/// alone. O(bits); stack under 64 bytes.
uint64_t sp_udbc_get_raw(const sp_udbc_signal_t *sig, const uint8_t *data, size_t len);
void sp_udbc_put_raw(const sp_udbc_signal_t *sig, uint64_t raw, uint8_t *data, size_t len);

/// The physical value (raw * scale + offset, in the DBC's unit) of a signal in data
/// (len bytes; the field inside it): integers from their raw bits (signed: two's
/// complement), float32/float64 from their IEEE 754 bits (decoded arithmetically).
/// Returns SP_OK with *value set, or SP_ERR_NUMERIC with *value untouched when the value
/// is not finite (a float signal holding NaN or an infinity, or overflow by the scale).
/// O(bits); stack under 150 bytes.
sp_status_t sp_udbc_decode(const sp_udbc_signal_t *sig, const uint8_t *data, size_t len,
                           double *value);

/// Writes physical value `value` into the signal's field of data (every other bit kept):
/// clamped to [min, max] when the signal has a range, then raw = (value - offset) / scale
/// rounded half away from zero (integers) or to nearest (floats), clamped to the raw
/// range of the encoding (float32: +-FLT_MAX). A NaN is sent as the invalid raw value:
/// all ones for unsigned, the most negative value for signed, the quiet NaN for floats
/// (PROTOCOL.md, "User DBC"). Returns 1 when the value was clamped or NaN (a saturation),
/// else 0. Cannot fail. O(bits); stack under 300 bytes.
uint32_t sp_udbc_encode(const sp_udbc_signal_t *sig, double value, uint8_t *data, size_t len);

/// The physical values the signal can carry: the raw range of its encoding mapped by
/// scale and offset, intersected with [min, max] when it has one (a host checks an
/// output's expected values against it). lo <= hi. O(1); stack under 64 bytes.
void sp_udbc_range(const sp_udbc_signal_t *sig, double *lo, double *hi);

/// CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final xor 0xFF) of data[0..len-1] without the
/// byte at index skip (pass len or more to skip none). O(len); stack under 32 bytes.
uint8_t sp_udbc_crc8_sae_j1850(const uint8_t *data, size_t len, size_t skip);

#ifdef __cplusplus
}
#endif

#endif
