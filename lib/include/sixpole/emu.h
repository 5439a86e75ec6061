/// sixpole emulator core: the CAN side of a plant emulator, with no operating system.
///
/// One emulator speaks one profile (sp_emu_config_t.profile): sixpole's native protocol,
/// a virtual ODrive (odrive.h), a CiA 402 servo drive over CANopen (cia402.h) or the
/// layout of a user's own DBC (userdbc.h). The
/// protocols are specified in lib/src/emu/PROTOCOL.md. For the native profile this header
/// implements
/// a frame type that does not depend on any CAN driver, the codec (explicit little-endian
/// serialisation, float32 commands, saturating 32-bit outputs), the command hold (the
/// zero-order hold the discretisation assumes), the command watchdog, the status frames and
/// counters of every rejected frame. The Linux program sixpole-emu and a firmware port
/// both wrap it: they move frames between the bus and sp_emu_receive / sp_emu_step, and
/// pace the steps.
///
/// Pointer arguments must be valid unless a function's comment says what NULL does: the
/// functions of the per-frame and per-step path do not check them. Stack figures are
/// measured with gcc -O2 -fstack-usage on x86-64, callees included (smaller on a
/// Cortex-M4); "cost" counts the work in the plant size n.
///
/// Like the rest of the library it never allocates and never touches the OS, stdio, errno
/// or time. An sp_emu_t holds everything per instance (the held inputs, counters and
/// watchdog); the plant coefficients and the state buffer belong to the caller. Functions
/// are reentrant for distinct instances; one instance must not be used from two threads
/// at once.
#ifndef SIXPOLE_EMU_H
#define SIXPOLE_EMU_H

#include <stddef.h>
#include <stdint.h>

#include "sixpole/cia402.h"
#include "sixpole/drive.h"
#include "sixpole/odrive.h"
#include "sixpole/sixpole.h"
#include "sixpole/userdbc.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The float variant's symbols carry an _f suffix, as in sixpole.h.
#if SP_REAL_IS_FLOAT
#define sp_can_put_u32 sp_can_put_u32_f
#define sp_can_get_u32 sp_can_get_u32_f
#define sp_can_f32_bits sp_can_f32_bits_f
#define sp_can_f32_value sp_can_f32_value_f
#define sp_can_quantize sp_can_quantize_f
#define sp_can_f32_limit sp_can_f32_limit_f
#define sp_can_scale_init sp_can_scale_init_f
#define sp_can_quantize_real sp_can_quantize_real_f
#define sp_can_f32_real sp_can_f32_real_f
#define sp_can_fd_length sp_can_fd_length_f
#define sp_emu_config_default sp_emu_config_default_f
#define sp_emu_key_name sp_emu_key_name_f
#define sp_emu_rx_name sp_emu_rx_name_f
#define sp_emu_profile_name sp_emu_profile_name_f
#define sp_emu_rx_rejected sp_emu_rx_rejected_f
#define sp_emu_rx_triggers sp_emu_rx_triggers_f
#define sp_emu_take_replies sp_emu_take_replies_f
#define sp_emu_out_kind sp_emu_out_kind_f
#define sp_emu_out_selected sp_emu_out_selected_f
#define sp_emu_out_factor sp_emu_out_factor_f
#define sp_emu_message sp_emu_message_f
#define sp_emu_id_clash sp_emu_id_clash_f
#define sp_emu_id sp_emu_id_f
#define sp_emu_frames_per_output sp_emu_frames_per_output_f
#define sp_emu_all_values sp_emu_all_values_f
#define sp_emu_init sp_emu_init_f
#define sp_emu_reset sp_emu_reset_f
#define sp_emu_attach_drive sp_emu_attach_drive_f
#define sp_emu_receive sp_emu_receive_f
#define sp_emu_step sp_emu_step_f
#define sp_emu_encode sp_emu_encode_f
#define sp_emu_overrun sp_emu_overrun_f
#define sp_emu_tx_dropped sp_emu_tx_dropped_f
#define sp_emu_encode_torque sp_emu_encode_torque_f
#define sp_emu_encode_w0 sp_emu_encode_w0_f
#define sp_emu_encode_control sp_emu_encode_control_f
#define sp_emu_decode_status sp_emu_decode_status_f
#define sp_emu_use_nonlinear sp_emu_use_nonlinear_f
#endif

/// Largest data field of a frame (CAN FD), in bytes.
#define SP_CAN_MAX_LEN 64
/// Largest classic CAN data field, in bytes.
#define SP_CAN_CLASSIC_LEN 8

/// Frame flags.
#define SP_CAN_EXTENDED 0x01u  ///< 29-bit identifier
#define SP_CAN_FD 0x02u        ///< CAN FD frame
#define SP_CAN_BRS 0x04u       ///< CAN FD bit rate switch
#define SP_CAN_REMOTE 0x08u    ///< remote transmission request (classic only)

/// A CAN or CAN FD frame, independent of any driver. Only the first len bytes of data
/// are meaningful.
typedef struct {
    uint32_t id;                   ///< 11-bit or 29-bit identifier (no flag bits)
    uint8_t flags;                 ///< SP_CAN_* bits
    uint8_t len;                   ///< data length in bytes: 0..8, or a CAN FD length
    uint8_t data[SP_CAN_MAX_LEN];
} sp_can_frame_t;

/// Identifier offsets from the base identifier (PROTOCOL.md, "Messages").
#define SP_EMU_OFS_TORQUE 0x00u   ///< CMD_TORQUE_<i> at SP_EMU_OFS_TORQUE + (i-1)
#define SP_EMU_OFS_W0 0x40u       ///< CMD_W0
#define SP_EMU_OFS_CONTROL 0x41u  ///< CONTROL
#define SP_EMU_OFS_ANGLE 0x60u    ///< OUT_ANGLE_<i> at SP_EMU_OFS_ANGLE + (i-1)/2
#define SP_EMU_OFS_SPEED 0x80u    ///< OUT_SPEED_<i> at SP_EMU_OFS_SPEED + (i-1)/2
#define SP_EMU_OFS_ELASTIC 0xA0u  ///< OUT_ELASTIC_<i>
#define SP_EMU_OFS_SHAFT 0xC0u    ///< OUT_SHAFT_<i>
#define SP_EMU_OFS_ALL 0xE0u      ///< OUT_ALL (CAN FD)
#define SP_EMU_OFS_COUNTS 0xFEu   ///< STATUS_COUNTS
#define SP_EMU_OFS_STATUS 0xFFu   ///< STATUS
/// Span of the identifier block: base .. base + SP_EMU_ID_SPAN - 1.
#define SP_EMU_ID_SPAN 0x100u

/// Length of every frame except OUT_ALL, in bytes.
#define SP_EMU_FRAME_LEN 8
/// Largest number of values in OUT_ALL (64 bytes of 32-bit values).
#define SP_EMU_ALL_MAX_VALUES 16
/// The output kinds of the native profile, in the order their frames go out. Each is a
/// row of the protocol table (sp_emu_out_kind); the encoder, the DBC writer and the
/// configuration reader iterate over the rows.
typedef enum {
    sp_emu_out_speed = 0,  ///< OUT_SPEED_<i>: w_i
    sp_emu_out_elastic,    ///< OUT_ELASTIC_<i>: Mc_i
    sp_emu_out_shaft,      ///< OUT_SHAFT_<i>: M_i
    sp_emu_out_angle,      ///< OUT_ANGLE_<i>: theta_i (needs a plant with angles)
    sp_emu_out_count
} sp_emu_out_t;

/// Frames a drive profile (odrive, cia402) sends in one step at most.
#define SP_EMU_PROFILE_MAX_FRAMES 8
#if SP_EMU_PROFILE_MAX_FRAMES > SP_UDBC_MAX_FRAMES
#error "SP_EMU_MAX_FRAMES takes SP_UDBC_MAX_FRAMES as the larger profile bound"
#endif
/// Largest number of frames one step produces for an n-mass plant in any profile (the
/// native profile on classic CAN with every output selected, plus the two status frames;
/// at least SP_EMU_PROFILE_MAX_FRAMES and SP_UDBC_MAX_FRAMES, the user-DBC profile's).
/// Size sp_emu_step's buffer so.
#define SP_EMU_MAX_FRAMES(n)                                                            \
    ((sp_emu_out_count * (((n) + 1) / 2) + 2) > SP_UDBC_MAX_FRAMES                       \
         ? (sp_emu_out_count * (((n) + 1) / 2) + 2)                                      \
         : SP_UDBC_MAX_FRAMES)
/// Depth of the reply queue: frames a profile answers at once to one received frame
/// (a remote-frame poll, an SDO response, an NMT boot-up), taken with sp_emu_take_replies.
#define SP_EMU_REPLY_MAX 8

/// Bits of the STATUS flags byte (byte 4); signal ST_<name> is bit 32 + its position.
#define SP_EMU_ST_WATCHDOG 0x01u
#define SP_EMU_ST_OVERRUN 0x02u
#define SP_EMU_ST_SATURATED 0x04u
#define SP_EMU_ST_REJECTED 0x08u
#define SP_EMU_ST_TX_DROPPED 0x10u
#define SP_EMU_ST_OUTPUT 0x20u
#define SP_EMU_ST_LOCKSTEP 0x40u
#define SP_EMU_ST_FAULT 0x80u     ///< a scenario entry acted (scenario.h)

/// Bits of the CONTROL byte 0.
#define SP_EMU_CTRL_RESET 0x01u
#define SP_EMU_CTRL_OUTPUT 0x02u

/// Raw limits of the 32-bit output signals: the range is symmetric, and the raw value
/// SP_CAN_RAW_INVALID (outside it) marks a NaN output.
#define SP_CAN_RAW_MAX 2147483647L
#define SP_CAN_RAW_INVALID (-SP_CAN_RAW_MAX - 1L)

/// An output factor prepared once (sp_can_scale_init) for sp_can_quantize_real: the
/// factor, and the integers with which the float variant computes the double
/// quantisation without double arithmetic (a single-precision FPU has none).
typedef struct {
    double factor;          ///< unit per bit, > 0
    uint64_t significand;   ///< factor = significand 2^exponent, 2^52 <= significand < 2^53
    uint64_t reciprocal;    ///< floor(2^K / significand) in [2^63, 2^64) (K = 116, 115 for 2^52)
    int exponent;           ///< see significand
    int point;              ///< K + exponent + 124: fraction bits of the scaled product less
                            ///< the value's biased exponent
    uint32_t zero_below;    ///< binary32 magnitudes below this pattern quantise to 0
    uint32_t float_below;   ///< magnitudes below this pattern take the float path
    uint32_t saturate_from; ///< magnitudes from this pattern on saturate (inf included)
    float recip_hi;         ///< 1 / factor as float, and the float nearest the rest
    float recip_lo;
} sp_can_scale_t;

/// One output frame of the native profile on classic CAN, prepared at sp_emu_init so that
/// the per-step encoder reads it instead of the protocol table and the configuration.
typedef struct {
    uint16_t y_at;   ///< index in y of the frame's first value
    uint8_t kind;    ///< its sp_emu_out_t, which out_scale applies
    uint8_t offset;  ///< identifier offset from base_id
    uint8_t values;  ///< 2, or 1 for the last frame of a kind when n is odd (then 0 follows)
} sp_emu_out_frame_t;

/// Most output frames of one native step on classic CAN (every kind selected).
#define SP_EMU_OUT_FRAMES_MAX (sp_emu_out_count * ((SP_MAX_MASSES + 1) / 2))

/// The protocol an emulator speaks (`can.profile`).
typedef enum {
    sp_profile_native = 0,  ///< sixpole's own protocol (PROTOCOL.md, native profile)
    sp_profile_odrive,      ///< ODrive CANSimple (odrive.h)
    sp_profile_cia402,      ///< CANopen CiA 301 slave with the CiA 402 drive profile (cia402.h)
    sp_profile_udbc,        ///< the user's own DBC layout (userdbc.h); `can.profile: dbc`
    sp_profile_count
} sp_emu_profile_t;

/// The configuration of one emulator: the `can:` section of the configuration file
/// without the parts that only a host program has (interface name, transmit policy).
/// Members marked native apply to the native profile only; output_every and lockstep
/// apply to every profile.
typedef struct {
    sp_emu_profile_t profile;   ///< which protocol
    unsigned node_id;           ///< node of the drive profiles (odrive 0..62, cia402 1..127)
    uint32_t base_id;           ///< native: identifier of offset 0
    int extended;               ///< 1: 29-bit identifiers
    int fd;                     ///< 1: CAN FD, outputs in OUT_ALL
    int output_every;           ///< K >= 1: native frames every K-th step; steps per trigger
    int send_speed;             ///< 1: send SPEED_<i>
    int send_elastic;           ///< 1: send ELASTIC_<i>
    int send_shaft;             ///< 1: send SHAFT_<i>
    int send_angle;             ///< 1: send ANGLE_<i>
    int lockstep;               ///< 1: report ST_LOCKSTEP (the caller drives the steps)
    double speed_factor;        ///< rad/s per bit, > 0
    double moment_factor;       ///< N m per bit, > 0
    double angle_factor;        ///< rad per bit, > 0
    double torque_limit_nm;     ///< > 0; larger commands are rejected
    double w0_limit_rad_s;      ///< > 0; larger CMD_W0 is rejected
    double watchdog_timeout_s;  ///< >= 0; 0 turns the watchdog off
    double watchdog_torque_nm;  ///< motor torque while tripped, abs <= torque_limit_nm
    sp_odrive_config_t odrive;  ///< odrive profile
    sp_cia402_config_t cia402;  ///< cia402 profile
    const sp_udbc_table_t *udbc; ///< udbc profile: the layout (caller's, outlives the emulator)
    double overspeed_limit_rad_s; ///< native: >= 0; |w_1| above it trips (0 = off)
} sp_emu_config_t;

/// Which configuration key sp_emu_init found at fault.
typedef enum {
    sp_emu_key_none = 0,
    sp_emu_key_base_id,
    sp_emu_key_output_every,
    sp_emu_key_outputs,          ///< the send_* selection: more values than OUT_ALL holds
    sp_emu_key_speed_factor,
    sp_emu_key_moment_factor,
    sp_emu_key_angle_factor,
    sp_emu_key_torque_limit,
    sp_emu_key_w0_limit,
    sp_emu_key_watchdog_timeout,
    sp_emu_key_watchdog_torque,
    sp_emu_key_profile,          ///< an unknown profile, or one not built into the library
    sp_emu_key_node_id,
    /* ODrive profile keys (odrive.h; watchdog_timeout is shared with native) */
    sp_emu_key_odrive_version,
    sp_emu_key_load_node_id,
    sp_emu_key_load_mass,
    sp_emu_key_heartbeat_period,
    sp_emu_key_encoder_period,
    sp_emu_key_control_mode,
    sp_emu_key_input_mode,
    sp_emu_key_pos_gain,
    sp_emu_key_vel_gain,
    sp_emu_key_vel_integrator_gain,
    sp_emu_key_vel_integrator_limit,
    sp_emu_key_vel_limit,
    sp_emu_key_vel_limit_tolerance,
    sp_emu_key_current_lim,
    sp_emu_key_torque_constant,
    sp_emu_key_torque_lim,
    sp_emu_key_bus_voltage,
    sp_emu_key_encoder_cpr,
    /* CiA 402 profile keys */
    sp_emu_key_rated_torque,
    sp_emu_key_increments_per_rev,
    sp_emu_key_plant,            ///< the plant (null, or more masses than fit the block)
    sp_emu_key_dbc,              ///< udbc profile: the layout table (sp_udbc_check says why)
    sp_emu_key_overspeed_limit,  ///< native: negative or not finite
    sp_emu_key_count
} sp_emu_key_t;

/// The outcome of one received frame. sp_rx_motor .. sp_rx_counter_stale are the native
/// profile's, with its rejections in the order they are checked (PROTOCOL.md,
/// STATUS_COUNTS); the generic outcomes after them serve every profile. Profile-specific
/// detail (SDO abort codes, ODrive error bits) lives in the profile's state.
/// sp_emu_rx_rejected tells rejections from accepted frames.
typedef enum {
    sp_rx_motor = 0,         ///< accepted CMD_TORQUE_1 (feeds the watchdog; a lockstep trigger)
    sp_rx_command,           ///< accepted frame that changes held values or settings
    sp_rx_control,           ///< accepted CONTROL
    sp_rx_unknown_id,        ///< identifier (or its 11/29-bit kind) not for this emulator
    sp_rx_wrong_length,      ///< wrong length, a remote frame, or FD in a classic profile
    sp_rx_not_finite,        ///< NaN or infinite value
    sp_rx_out_of_range,      ///< beyond a configured limit
    sp_rx_counter_repeat,    ///< counter equal to the last accepted one
    sp_rx_counter_stale,     ///< counter went backwards
    sp_rx_trigger,           ///< accepted frame that in lockstep runs output_every steps
    sp_rx_request,           ///< accepted frame answered by a reply (sp_emu_take_replies)
    sp_rx_bad_state,         ///< not allowed in the current state
    sp_rx_bad_command,       ///< unknown command or specifier
    sp_rx_bad_checksum,      ///< checksum of the frame does not match its bytes (udbc)
    sp_rx_count
} sp_rx_t;

/// Counters since sp_emu_init; every one saturates at UINT32_MAX instead of wrapping.
typedef struct {
    uint32_t rx[sp_rx_count];   ///< received frames by outcome
    uint32_t tx_dropped;        ///< frames the caller reported as dropped
    uint32_t overruns;          ///< missed deadlines the caller reported
    uint32_t saturations;       ///< output values that saturated
    uint32_t watchdog_trips;    ///< trips after a valid command (not the start state)
    uint32_t steps;             ///< steps run (unlike the step index, not reset)
    uint32_t faults_started;    ///< scenario entries begun (scenario.h; STATUS byte 7)
    uint32_t overspeed_trips;   ///< times the overspeed limit tripped (native profile)
} sp_emu_counts_t;

/// One emulator instance. The caller owns it; every field is read-only for the caller
/// (sp_emu_* functions keep them consistent). The native profile's state is at the top
/// level; a drive profile's is in drive.
typedef struct {
    const sp_plant_t *plant;
    sp_real_t *x;                               ///< caller's state, SP_STATE_LEN(n)
    sp_emu_config_t cfg;
    sp_real_t u[SP_NU(SP_MAX_MASSES) + 2 * SP_MAX_MASSES]; ///< held inputs u[k]; the lag
                                                ///< inputs of a plant with lags stay 0
                                                ///< (a drive_stage supplies them)
    sp_real_t y[SP_NY(SP_MAX_MASSES)];          ///< outputs of the last step
    uint8_t last_counter[SP_MAX_MASSES + 1];    ///< per command message (w0 last)
    uint8_t synced[SP_MAX_MASSES + 1];          ///< 1 once a frame of that message was accepted
    uint32_t step;                              ///< step index k of the next step (wraps)
    uint32_t watchdog_limit;                    ///< steps a command is valid; 0 = off
    uint32_t watchdog_age;                      ///< steps since the last valid CMD_TORQUE_1
    int tripped;                                ///< 1: watchdog tripped (0 or 1)
    int output_on;                              ///< 1: CTRL_OUTPUT set (0 or 1)
    unsigned pending;                           ///< SP_EMU_ST_* events since the last STATUS
    sp_emu_counts_t counts;
    /* Derived from cfg at sp_emu_init, so that the per-frame and per-step path needs no
     * double arithmetic (software on a single-precision FPU). */
    sp_can_scale_t out_scale[sp_emu_out_count]; ///< each output kind's factor, prepared
    uint8_t out_order[sp_emu_out_count];        ///< the selected kinds, in table order
    uint8_t n_out;                              ///< number of selected kinds
    uint8_t frame_flags;                        ///< SP_CAN_* flags of the profile's frames
    uint8_t status_fixed;                       ///< STATUS flags cfg fixes (ST_LOCKSTEP)
    uint8_t staged;                             ///< 1 when a drive_stage, a scenario or a
                                                ///< nonlinear plant (nl) is attached (one
                                                ///< test on the step path)
    uint8_t counts_data[SP_EMU_FRAME_LEN];      ///< STATUS_COUNTS bytes as of the last event
    uint16_t n_out_frames;                      ///< output frames of a classic CAN step
    sp_emu_out_frame_t out_frames[SP_EMU_OUT_FRAMES_MAX]; ///< those frames, in sending order
    uint32_t torque_limit_bits;                 ///< torque_limit_nm as sp_can_f32_limit
    uint32_t w0_limit_bits;                     ///< w0_limit_rad_s as sp_can_f32_limit
    sp_real_t watchdog_torque;                  ///< watchdog_torque_nm in the real type
    /* After the per-step members, so that those stay within a short load offset. */
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];   ///< queued answers, oldest first
    size_t n_replies;                           ///< frames in replies
    union {
        sp_odrive_t odrive;                     ///< profile odrive
        sp_cia402_t cia402;                     ///< profile cia402
        sp_udbc_t udbc;                         ///< profile udbc
    } drive;
    sp_drive_t *drive_stage;                    ///< actuators and sensors (sp_emu_attach_
                                                ///< drive), NULL (the default) for none
    const struct sp_emu_drive_ops *drive_ops;   ///< the drive's stages, called through
                                                ///< these so that a program that never
                                                ///< attaches a drive does not link them
    sp_real_t y_true[SP_NY(SP_MAX_MASSES)];     ///< with a drive_stage: the true outputs of
                                                ///< the last step (y holds the measured
                                                ///< ones); without one not written
    struct sp_scenario *scenario;               ///< attached scenario (scenario.h); NULL: none
    int overspeed;                              ///< native: the overspeed limit holds the torque
    sp_real_t overspeed_limit;                  ///< overspeed_limit_rad_s in the real type
    uint8_t overspeed_on;                       ///< 1 when overspeed_limit_rad_s > 0
    uint8_t status_faults;                      ///< FAULTS of STATUS: faults_started, saturated
    const sp_nl_t *nl;                          ///< the plant's backlash and friction
                                                ///< (sp_emu_use_nonlinear), NULL: none
    uint32_t nl_capped;                         ///< steps in which sp_step_nl reported
                                                ///< SP_NL_CAPPED (saturates)
    int (*nl_step)(const sp_nl_t *, sp_real_t *, const sp_real_t *, sp_real_t *);
                                                ///< sp_step_nl, set with nl, so that a
                                                ///< program that never attaches one does
                                                ///< not link it (its set-up is double)
} sp_emu_t;

/// Writes v to p[0..3], least significant byte first. O(1); stack under 32 bytes.
void sp_can_put_u32(uint8_t *p, uint32_t v);
/// Reads a little-endian 32-bit value from p[0..3]. O(1); stack under 32 bytes.
uint32_t sp_can_get_u32(const uint8_t *p);

/// The IEEE 754 binary32 bit pattern nearest to v (round to nearest, ties to even;
/// overflow gives infinity, NaN gives the quiet NaN 0x7FC00000), computed arithmetically
/// so it does not depend on the host's float format. Cannot fail. O(1); stack under 100
/// bytes.
uint32_t sp_can_f32_bits(double v);
/// The value of a binary32 bit pattern. Returns SP_OK and sets *v for a finite pattern;
/// returns SP_ERR_NUMERIC and leaves *v alone for an infinity or a NaN. O(1); stack
/// under 64 bytes.
sp_status_t sp_can_f32_value(uint32_t bits, double *v);

/// The raw 32-bit signal value of a physical value: round(v / factor) half away from
/// zero, saturated to +-SP_CAN_RAW_MAX; a NaN gives SP_CAN_RAW_INVALID. Adds 1 to
/// *saturated (saturating at UINT32_MAX) when it saturated or v is NaN. factor must be
/// > 0 (not checked: sp_emu_init checks the configured factors). O(1); stack under 32
/// bytes.
int32_t sp_can_quantize(double v, double factor, uint32_t *saturated);

/// Prepares factor (> 0 and finite, not checked; sp_emu_init checks the configured
/// factors) for sp_can_quantize_real. Cannot fail. Cost: a 117-step integer long
/// division and three 32-step bisections with sp_can_quantize (double arithmetic, set-up
/// only); stack under 100 bytes.
void sp_can_scale_init(sp_can_scale_t *scale, double factor);

/// sp_can_quantize(v, scale->factor, saturated) for a value of the build's real type, with
/// the same result for every value: the double variant calls it; the float variant
/// computes it from the bits of v with 32x32-bit multiplies and 64-bit integer shifts (no
/// double arithmetic), exactly (lib/src/emu/emu_codec.c has the proof). Cannot fail. Cost
/// O(1): in the float variant about 45 instructions on a Cortex-M4 for raw values below
/// 2^21 (a float product with a fused correction), about 90 above (integer arithmetic),
/// a few hundred for the rare values within 2^-22 of a rounding threshold; stack under
/// 100 bytes.
int32_t sp_can_quantize_real(sp_real_t v, const sp_can_scale_t *scale, uint32_t *saturated);

/// The value of a binary32 pattern in the build's real type: sp_can_f32_value in the
/// double variant; in the float variant the float with these bits (no conversion).
/// Returns SP_OK, or SP_ERR_NUMERIC (v untouched) for an infinity or a NaN. O(1); stack
/// under 64 bytes.
sp_status_t sp_can_f32_real(uint32_t bits, sp_real_t *v);

/// The largest binary32 magnitude pattern (sign bit clear) whose value is at most limit
/// (>= 0), 0x7F7FFFFF when limit is beyond every finite float, 0 for a negative or NaN
/// limit. A finite pattern b has |value| > limit exactly when (b & 0x7FFFFFFF) exceeds it,
/// since binary32 magnitudes order as their patterns. O(1); stack under 100 bytes.
uint32_t sp_can_f32_limit(double limit);

/// The smallest CAN FD data length (0..8, 12, 16, 20, 24, 32, 48, 64) holding len bytes;
/// 64 for len > 64. O(1); stack under 32 bytes.
uint8_t sp_can_fd_length(size_t len);

/// Fills cfg with the defaults of PROTOCOL.md (native profile, node 1, base 0x100,
/// 11-bit, classic, K = 1, speed and elastic moments, factors 1e-4, limits at the encoding
/// range, watchdog 0.1 s to 0 N m, realtime; each drive profile's defaults in its member;
/// the output kinds' defaults from the protocol table). Cannot fail. O(1); stack under
/// 64 bytes.
void sp_emu_config_default(sp_emu_config_t *cfg);

/// Static names: the configuration key as written in the `can:` section ("base_id"),
/// the snake_case name of an outcome ("counter_stale") and of a profile ("native", as
/// `can.profile` spells it). Never NULL: a value outside its enum gives "unknown ...".
/// O(1); stack under 32 bytes.
const char *sp_emu_key_name(sp_emu_key_t key);
const char *sp_emu_rx_name(sp_rx_t r);
const char *sp_emu_profile_name(sp_emu_profile_t profile);

/// 1 when the outcome is a rejection (the frame changed nothing), else 0 (1 for a value
/// outside the enum). O(1); stack under 32 bytes.
int sp_emu_rx_rejected(sp_rx_t r);

/// 1 when, in lockstep, the outcome of a received frame runs output_every steps
/// (sp_rx_motor, sp_rx_trigger), else 0. emu may be NULL (the answer does not depend on
/// it today; profiles may make it). O(1); stack under 32 bytes.
int sp_emu_rx_triggers(const sp_emu_t *emu, sp_rx_t r);

/// The identifier of an offset (SP_EMU_OFS_*) of the native profile: base_id + offset.
/// O(1); stack under 32 bytes.
uint32_t sp_emu_id(const sp_emu_config_t *cfg, unsigned offset);

/// Frames one output step produces for an n-mass plant with this profile (outputs plus
/// the two status frames), at most SP_EMU_MAX_FRAMES(n). O(1) in n (it iterates the
/// output kinds); stack under 100 bytes.
size_t sp_emu_frames_per_output(const sp_emu_config_t *cfg, int n_masses);

/// Number of 32-bit values in OUT_ALL for an n-mass plant (n times the selected kinds).
/// O(1) in n; stack under 100 bytes.
int sp_emu_all_values(const sp_emu_config_t *cfg, int n_masses);

/// Two identifier ranges of one configuration that overlap.
typedef struct {
    uint32_t id;            ///< the first identifier both use
    sp_emu_key_t first;     ///< key behind the range listed first
    sp_emu_key_t second;    ///< key behind the other (the one sp_emu_init reports)
} sp_emu_clash_t;

/// Checks that no two identifiers the configuration puts on the bus for this plant are
/// equal (11-bit and 29-bit identifiers never clash). Returns SP_OK, or SP_ERR_ARGUMENT
/// with *clash filled (clash may be NULL) when two overlap, or when a pointer is NULL.
/// sp_emu_init runs it after the profile's own checks. Cost: O(r^2) for the r < 16
/// identifier ranges of the profile; stack under 450 bytes.
sp_status_t sp_emu_id_clash(const sp_emu_config_t *cfg, const sp_plant_t *plant,
                            sp_emu_clash_t *clash);

/// Sets up an emulator for a plant and a profile, with the caller's state buffer
/// (state_len >= SP_STATE_LEN(n) elements). The plant and the state must outlive the
/// emulator; cfg is copied. Puts the emulator in its start state (as sp_emu_reset).
/// Returns SP_OK, or SP_ERR_ARGUMENT (a null pointer, or a bad value with *key naming the
/// configuration key), SP_ERR_STORAGE (state_len too short) or SP_ERR_COUNT (more masses
/// than the identifier block holds, *key = sp_emu_key_plant); an output kind selected
/// that needs angles (sp_emu_out_kind_t.needs_angles) from a plant without them is
/// SP_ERR_ARGUMENT with key outputs; a profile not built in and
/// an identifier clash are SP_ERR_ARGUMENT with the key behind it; a udbc table that
/// sp_udbc_check refuses (or a null cfg->udbc) is SP_ERR_ARGUMENT with key dbc. key may be NULL; emu,
/// cfg or state NULL give SP_ERR_ARGUMENT (key none), plant NULL SP_ERR_ARGUMENT with key
/// plant. Cost: O(n) plus the clash check; stack under 600 bytes.
sp_status_t sp_emu_init(sp_emu_t *emu, const sp_plant_t *plant, const sp_emu_config_t *cfg,
                        sp_real_t *state, size_t state_len, sp_emu_key_t *key);

/// Attaches the actuators and sensors of drive (initialised with sp_drive_init for the
/// emulator's plant) to the emulator, or detaches them (drive NULL): each step then runs
/// the drive's actuator stage between the profile's held inputs and the plant, and its
/// sensor stage between the plant and the frames, which carry the measured values
/// (emu->y); the true ones are in emu->y_true. Resets the drive; sp_emu_reset resets it
/// too. The drive must outlive the attachment. Returns SP_OK, or SP_ERR_ARGUMENT for emu
/// NULL or a drive made for another plant. Cost: as sp_drive_reset.
sp_status_t sp_emu_attach_drive(sp_emu_t *emu, sp_drive_t *drive);
/// Steps the plant through sp_step_nl with nl (the same chain, step and angles as the
/// plant given to sp_emu_init, with its backlash and friction) instead of sp_step; NULL
/// goes back to sp_step. Call after sp_emu_init. Returns SP_OK, or SP_ERR_ARGUMENT (emu
/// NULL, or nl's masses, states, angles or step not the plant's). Cost: O(1).
sp_status_t sp_emu_use_nonlinear(sp_emu_t *emu, const sp_nl_t *nl);

/// Back to the start state: zero plant state, zero held load torques and w_0, motor
/// torque at the watchdog value, counters unsynchronised, watchdog tripped (if on), step
/// index 0, reply queue empty; a drive profile back to its power-on state. Counts and
/// the output switch are kept. Cannot fail by contract. Cost: O(n); stack under 100
/// bytes.
void sp_emu_reset(sp_emu_t *emu);

/// Decodes, checks and applies one received frame (PROTOCOL.md: hold, counters,
/// watchdog, CONTROL). Returns the outcome and counts it in counts.rx; a rejected frame
/// changes nothing else. Frames the profile answers at once are queued: take them with
/// sp_emu_take_replies after every call. Cannot fail by contract. Cost: O(1) (a CONTROL
/// reset: O(n); udbc: O(messages + the message's signals x bits)); stack under 250 bytes
/// (udbc: under 400).
sp_rx_t sp_emu_receive(sp_emu_t *emu, const sp_can_frame_t *frame);

/// Moves the queued replies (oldest first, at most out_len) to out and returns their
/// number; replies that did not fit stay queued. A reply queued while the queue holds
/// SP_EMU_REPLY_MAX frames is dropped and counted in counts.tx_dropped. out may be NULL
/// only with out_len 0. Cannot fail. Cost: O(SP_EMU_REPLY_MAX); stack under 32 bytes.
size_t sp_emu_take_replies(sp_emu_t *emu, sp_can_frame_t *out, size_t out_len);

/// Runs step k = emu->step: the profile sets the held inputs (native: advances the
/// watchdog; a drive: its controller and state machine), the plant steps (outputs y[k] to
/// emu->y), and the profile writes step k's cyclic frames into out (native: when k is a
/// multiple of output_every, in the protocol's order, STATUS last; a drive: each cyclic
/// message on the steps that are multiples of its period in steps, counted from step 0;
/// udbc: each sent message so, frames beyond out_len dropped and counted in tx_dropped).
/// Returns the number of frames written, never more than out_len (pass
/// SP_EMU_MAX_FRAMES(n) to always get them all; native: 0 when k is not an output step,
/// else sp_emu_frames_per_output, or 2 (STATUS_COUNTS and STATUS only) while CTRL_OUTPUT
/// is off).
/// With a drive attached (sp_emu_attach_drive) its actuator stage runs before the plant
/// step and its sensor stage after it, so the frames carry the measured values.
/// With a scenario attached (scenario.h: sp_scenario_attach) its faults act on the inputs
/// before the drive's stage, on the measured outputs after it and on the step's frames
/// (size out with SP_SCENARIO_MAX_FRAMES(n) then).
/// Cost: one sp_step plus O(n) (udbc: plus O(bits) per sent signal; a drive: its stages); stack: sp_step's
/// plus under 250 bytes (udbc: under 450; about 1.1 KB in all with SP_MAX_MASSES 64).
/// Cannot fail by contract.
size_t sp_emu_step(sp_emu_t *emu, sp_can_frame_t *out, size_t out_len);

/// Encodes the frames of one output step from outputs y (SP_NY(n) values) and the
/// current status, tagged with step index step, and clears the events reported in
/// STATUS. sp_emu_step calls it; it is public so that tests and other schedulers can
/// encode chosen values. Returns the number of frames written (at most out_len). Cannot
/// fail. Cost: O(n); stack under 250 bytes.
size_t sp_emu_encode(sp_emu_t *emu, const sp_real_t *y, uint32_t step, sp_can_frame_t *out,
                     size_t out_len);

/// The caller reports missed deadlines (realtime pacing) and dropped transmit frames;
/// both appear in the next STATUS and in counts (saturating). Cannot fail. O(1); stack
/// under 32 bytes.
void sp_emu_overrun(sp_emu_t *emu, uint32_t missed);
void sp_emu_tx_dropped(sp_emu_t *emu, uint32_t dropped);

/// Command frames as a controller sends them (for tests and embedded controllers):
/// CMD_TORQUE_<mass> (mass 1..n) with torque_nm as float32, CMD_W0, and CONTROL.
/// FD is set on the frame when the profile is CAN FD. sp_emu_encode_torque returns
/// SP_OK, or SP_ERR_ARGUMENT (frame untouched) for a mass outside 1..64 (the identifier
/// block); the others cannot fail. O(1); stack under 100 bytes.
sp_status_t sp_emu_encode_torque(const sp_emu_config_t *cfg, int mass, double torque_nm,
                                 uint8_t counter, sp_can_frame_t *frame);
void sp_emu_encode_w0(const sp_emu_config_t *cfg, double w0_rad_s, uint8_t counter,
                      sp_can_frame_t *frame);
void sp_emu_encode_control(const sp_emu_config_t *cfg, int reset, int output,
                           sp_can_frame_t *frame);

/// One output kind of the native profile: on classic CAN, messages OUT_<kind>_<i>
/// (i = 1, 3, 5, ...) at identifier offset + (i-1)/2 carry signals <signal>_<i> and
/// <signal>_<i+1> (32-bit signed, factor from factor_key, unit); on CAN FD the selected
/// kinds' values follow each other in OUT_ALL in this table's order.
typedef struct {
    const char *kind;            ///< message name part, "SPEED"
    const char *signal;          ///< signal name part, "SPEED"
    const char *quantity;        ///< what it is, in the model's notation ("w_i")
    unsigned offset;             ///< identifier offset of the frame of masses 1 and 2
    int y_block;                 ///< slice of y: mass i is y[y_block * n + i - 1]
    const char *unit;            ///< DBC unit ("rad/s", "N m")
    const char *send_key;        ///< `can:` key that selects it ("send_speed")
    int send_default;            ///< 1: selected by default
    size_t send_member;          ///< offsetof(sp_emu_config_t, <int member of send_key>)
    const char *factor_key;      ///< `can:` key of its factor ("speed_factor")
    sp_emu_key_t factor_key_id;  ///< the same key as sp_emu_init reports it
    double factor_default;       ///< default factor, unit per bit
    size_t factor_member;        ///< offsetof(sp_emu_config_t, <double member of factor_key>)
    int needs_angles;            ///< 1: its slice is only set by a plant with angles
} sp_emu_out_kind_t;

/// The row of an output kind; NULL when kind is not below sp_emu_out_count. Static
/// storage; O(1).
const sp_emu_out_kind_t *sp_emu_out_kind(sp_emu_out_t kind);

/// 1 when cfg selects the output kind (its send_* member is nonzero), else 0; 0 for a
/// kind outside the table. cfg must not be NULL. O(1).
int sp_emu_out_selected(const sp_emu_config_t *cfg, sp_emu_out_t kind);

/// The factor (unit per bit) cfg gives the output kind; 0 for a kind outside the table.
/// cfg must not be NULL. O(1).
double sp_emu_out_factor(const sp_emu_config_t *cfg, sp_emu_out_t kind);

/// Types of the signals of the command and status messages.
typedef enum {
    sp_emu_sig_unsigned = 0,  ///< unsigned integer
    sp_emu_sig_float32        ///< IEEE 754 binary32, range +- the limit named by limit_key
} sp_emu_sig_type_t;

/// One signal of a command or status message. In a message with one instance per mass,
/// the signal's name is name, the mass number, then suffix (TORQUE_2_CNT).
typedef struct {
    const char *name;          ///< name, or its part before the mass number
    const char *suffix;        ///< after the mass number ("" when none or not per mass)
    int start_bit;             ///< DBC start bit (little-endian)
    int bits;                  ///< length in bits
    sp_emu_sig_type_t type;
    double min;                ///< physical range of an unsigned signal
    double max;
    sp_emu_key_t limit_key;    ///< float32: torque_limit or w0_limit gives the range
    const char *unit;          ///< DBC unit ("" when none)
} sp_emu_signal_t;

/// One command or status message of the native profile (the output messages are the
/// output kinds' rows and OUT_ALL).
typedef struct {
    const char *name;          ///< DBC name, or its part before the mass number
    unsigned offset;           ///< identifier offset (of mass 1 when per mass)
    int per_mass;              ///< 1: one message per mass i at offset + i - 1
    int to_emulator;           ///< 1: controller -> emulator (goes before the outputs)
    const char *comment;       ///< DBC comment (of mass 1's message), or NULL
    const sp_emu_signal_t *signals;
    int n_signals;
} sp_emu_message_t;

/// The i-th command or status message (i from 0), in the order of PROTOCOL.md's message
/// table: the commands, then the status messages; NULL for i past the last. Static
/// storage; O(1).
const sp_emu_message_t *sp_emu_message(int i);

/// A decoded STATUS frame.
typedef struct {
    uint32_t step;
    unsigned flags;      ///< SP_EMU_ST_* bits
    unsigned overruns;   ///< saturating 16-bit count
} sp_emu_status_t;

/// Decodes STATUS. Returns SP_OK, or SP_ERR_ARGUMENT (status untouched) when the frame
/// is not this profile's STATUS (identifier, 11/29-bit kind or length). O(1); stack under
/// 64 bytes.
sp_status_t sp_emu_decode_status(const sp_emu_config_t *cfg, const sp_can_frame_t *frame,
                                 sp_emu_status_t *status);

#ifdef __cplusplus
}
#endif

#endif
