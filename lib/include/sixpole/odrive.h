/// sixpole emulator, ODrive CANSimple profile: the emulator impersonates one ODrive axis
/// (firmware 0.6 by default, 0.5 on request) whose motor is mass 1 of the plant.
///
/// lib/src/emu/PROTOCOL.md ("ODrive CANSimple") is the specification; the facts come from
/// the DBC files ODrive publishes (odrive-cansimple-0.6.10.dbc and -0.5.6.dbc) and ODrive's
/// public firmware. What a virtual drive cannot have (calibration, a current loop, an
/// inverter) is ideal: the axis is pre-calibrated, the measured current equals its
/// setpoint, electrical power equals mechanical power.
///
/// The controller runs once per plant step (a real ODrive runs it at 8 kHz), in double.
/// Like the rest of the library nothing here allocates or touches the OS.
#ifndef SIXPOLE_ODRIVE_H
#define SIXPOLE_ODRIVE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(SP_REAL_FLOAT) && SP_REAL_FLOAT
#define sp_odrive_config_default sp_odrive_config_default_f
#endif

/// Command ids (low 5 bits of the 11-bit identifier node_id << 5 | cmd). Ids shared by
/// both firmware versions have no suffix.
#define SP_ODRIVE_GET_VERSION 0x00u          ///< 0.6 only (0.5: CANopen NMT, ignored)
#define SP_ODRIVE_HEARTBEAT 0x01u
#define SP_ODRIVE_ESTOP 0x02u
#define SP_ODRIVE_GET_ERROR 0x03u            ///< 0.6: Active_Errors, Disarm_Reason
#define SP_ODRIVE_GET_MOTOR_ERROR 0x03u      ///< 0.5
#define SP_ODRIVE_GET_ENCODER_ERROR 0x04u    ///< 0.5 (0.6: RxSdo, not supported)
#define SP_ODRIVE_GET_SENSORLESS_ERROR 0x05u ///< 0.5 (0.6: TxSdo)
#define SP_ODRIVE_SET_AXIS_STATE 0x07u
#define SP_ODRIVE_GET_ENCODER_ESTIMATES 0x09u
#define SP_ODRIVE_GET_ENCODER_COUNT 0x0Au    ///< 0.5
#define SP_ODRIVE_SET_CONTROLLER_MODE 0x0Bu
#define SP_ODRIVE_SET_INPUT_POS 0x0Cu
#define SP_ODRIVE_SET_INPUT_VEL 0x0Du
#define SP_ODRIVE_SET_INPUT_TORQUE 0x0Eu
#define SP_ODRIVE_SET_LIMITS 0x0Fu
#define SP_ODRIVE_SET_TRAJ_VEL_LIMIT 0x11u
#define SP_ODRIVE_SET_TRAJ_ACCEL_LIMITS 0x12u
#define SP_ODRIVE_SET_TRAJ_INERTIA 0x13u
#define SP_ODRIVE_GET_IQ 0x14u
#define SP_ODRIVE_GET_TEMPERATURE 0x15u      ///< 0.6
#define SP_ODRIVE_GET_SENSORLESS_ESTIMATES 0x15u ///< 0.5
#define SP_ODRIVE_REBOOT 0x16u
#define SP_ODRIVE_GET_BUS_VOLTAGE_CURRENT 0x17u
#define SP_ODRIVE_CLEAR_ERRORS 0x18u
#define SP_ODRIVE_SET_ABSOLUTE_POSITION 0x19u ///< 0.6: f32 turns
#define SP_ODRIVE_SET_LINEAR_COUNT 0x19u     ///< 0.5: i32 encoder counts
#define SP_ODRIVE_SET_POS_GAIN 0x1Au
#define SP_ODRIVE_SET_VEL_GAINS 0x1Bu
#define SP_ODRIVE_GET_TORQUES 0x1Cu          ///< 0.6
#define SP_ODRIVE_GET_ADC_VOLTAGE 0x1Cu      ///< 0.5
#define SP_ODRIVE_GET_POWERS 0x1Du           ///< 0.6
#define SP_ODRIVE_GET_CONTROLLER_ERROR 0x1Du ///< 0.5
/// Number of command ids per node, and the largest node id (0x3F is broadcast in 0.6).
#define SP_ODRIVE_CMDS 0x20u
#define SP_ODRIVE_NODE_MAX 0x3Eu
/// The 11-bit identifier of a command to or from a node.
#define SP_ODRIVE_ID(node, cmd) (((uint32_t)(node) << 5) | (uint32_t)(cmd))

/// Axis states (Axis_State and Axis_Requested_State).
#define SP_ODRIVE_STATE_IDLE 1u
#define SP_ODRIVE_STATE_CLOSED_LOOP 8u

/// Control modes and input modes (Set_Controller_Mode).
#define SP_ODRIVE_CONTROL_TORQUE 1u
#define SP_ODRIVE_CONTROL_VELOCITY 2u
#define SP_ODRIVE_CONTROL_POSITION 3u
#define SP_ODRIVE_INPUT_INACTIVE 0u
#define SP_ODRIVE_INPUT_PASSTHROUGH 1u

/// Axis_Error bits of firmware 0.6 (Heartbeat, Get_Error).
#define SP_ODRIVE06_ERR_VELOCITY_LIMIT 0x00008000u  ///< VELOCITY_LIMIT_VIOLATION (overspeed)
#define SP_ODRIVE06_ERR_WATCHDOG 0x01000000u        ///< WATCHDOG_TIMER_EXPIRED
#define SP_ODRIVE06_ERR_ESTOP 0x02000000u           ///< ESTOP_REQUESTED
/// Axis_Error bits of firmware 0.5, and its controller error OVERSPEED.
#define SP_ODRIVE05_ERR_INVALID_STATE 0x00000001u
#define SP_ODRIVE05_ERR_CONTROLLER_FAILED 0x00000200u
#define SP_ODRIVE05_ERR_WATCHDOG 0x00000800u
#define SP_ODRIVE05_ERR_ESTOP 0x00004000u
#define SP_ODRIVE05_CONTROLLER_OVERSPEED 0x00000001u

/// Procedure_Result values (0.6 Heartbeat byte 5).
#define SP_ODRIVE_RESULT_SUCCESS 0u
#define SP_ODRIVE_RESULT_DISARMED 3u
#define SP_ODRIVE_RESULT_INVALID_STATE 13u

/// The firmware version whose identifier table and payloads the profile speaks.
typedef enum {
    sp_odrive_v06 = 0,  ///< 0.6.x (0.6.10 DBC), the default
    sp_odrive_v05 = 1   ///< 0.5.x (0.5.6 DBC)
} sp_odrive_version_t;

/// The ODrive profile's part of the `can:` section. Every parameter has ODrive's
/// firmware default (sp_odrive_config_default); the ones ODrive lets a host set over CAN
/// (vel_limit, current_lim, pos_gain, vel_gain, vel_integrator_gain) start from these.
typedef struct {
    sp_odrive_version_t version;    ///< `odrive_version: "0.6"` or `"0.5"`
    int load_node_id;               ///< node of the load encoder, -1 = none
    int load_mass;                  ///< mass the load encoder reads (2..n; 0 = mass n)
    double heartbeat_period_s;      ///< >= 0, 0 = not cyclic (default 0.1)
    double encoder_period_s;        ///< >= 0, 0 = not cyclic (default 0.01)
    double watchdog_timeout_s;      ///< >= 0, 0 = off (ODrive's enable_watchdog false)
    unsigned control_mode;          ///< start control mode, 1..3 (default 3, position)
    unsigned input_mode;            ///< start input mode, 0 or 1 (default 1, passthrough)
    double pos_gain;                ///< (turn/s)/turn, >= 0 (20)
    double vel_gain;                ///< N m/(turn/s), >= 0 (1/6)
    double vel_integrator_gain;     ///< N m/turn, >= 0 (1/3)
    double vel_integrator_limit;    ///< N m, > 0, may be infinite (default infinite)
    double vel_limit;               ///< turn/s, > 0, may be infinite (2)
    double vel_limit_tolerance;     ///< ratio >= 1, may be infinite (1.2)
    int enable_vel_limit;           ///< clamp velocity setpoints to vel_limit (1)
    int enable_torque_mode_vel_limit; ///< velocity-limit clamp in torque mode (1)
    int enable_overspeed_error;     ///< |vel| > tolerance * vel_limit is an error (1)
    double current_lim;             ///< A, > 0 (10)
    double torque_constant;         ///< N m/A, > 0 (0.04; 8.27 / Kv)
    double torque_lim;              ///< N m, > 0, may be infinite (infinite)
    double bus_voltage;             ///< V reported by Get_Bus_Voltage_Current, > 0 (24)
    double encoder_cpr;             ///< counts per turn of Get_Encoder_Count (0.5), > 0 (8192)
} sp_odrive_config_t;

/// Why the profile rejected a frame addressed to one of its nodes (counts.bad[cause]).
typedef enum {
    sp_odrive_bad_command = 0,  ///< command id this version does not have, or a
                                ///< device-to-host id (Heartbeat) from the host
    sp_odrive_bad_length,       ///< too short for its signals, longer than 8, CAN FD,
                                ///< 29-bit, a remote frame to a command, a data frame
                                ///< with data to a Get_*
    sp_odrive_bad_not_finite,   ///< NaN or infinite float
    sp_odrive_bad_value,        ///< unknown state, control or input mode, negative gain
                                ///< or limit, Reboot action
    sp_odrive_bad_state,        ///< closed loop requested while an error is active
    sp_odrive_bad_count
} sp_odrive_bad_t;

/// Controller parameters a host can change over CAN (and Reboot restores).
typedef struct {
    double pos_gain;
    double vel_gain;
    double vel_integrator_gain;
    double vel_limit;
    double current_lim;
    double traj_vel_limit;          ///< stored only (no trajectory input mode)
    double traj_accel_limit;
    double traj_decel_limit;
    double traj_inertia;
} sp_odrive_params_t;

/// State of the virtual axis. Read-only for the caller.
typedef struct {
    unsigned axis_state;            ///< SP_ODRIVE_STATE_*
    unsigned procedure_result;      ///< SP_ODRIVE_RESULT_*
    uint32_t axis_error;            ///< active Axis_Error bits (version's numbering)
    uint32_t disarm_reason;         ///< 0.6: the errors that last disarmed the axis
    uint32_t controller_error;      ///< 0.5: controller error bits
    unsigned control_mode;
    unsigned input_mode;
    sp_odrive_params_t params;      ///< in effect
    sp_odrive_params_t saved;       ///< what Reboot restores (Reboot action 1 saves)
    double input_pos;               ///< turn
    double input_vel;               ///< turn/s
    double input_torque;            ///< N m
    double vel_integrator;          ///< N m
    double torque_nm;               ///< torque applied over the current step
    long offset_turns[2];           ///< position estimate = angle - offset (motor, load)
    double offset_fraction[2];
    uint32_t watchdog_limit;        ///< steps; 0 = off
    uint32_t watchdog_age;          ///< steps since the node was last fed (closed loop)
    uint32_t heartbeat_every;       ///< steps between heartbeats, 0 = off
    uint32_t encoder_every;         ///< steps between encoder estimates, 0 = off
    uint32_t bad[sp_odrive_bad_count]; ///< rejected frames by cause (saturating)
    uint32_t watchdog_trips;        ///< times the watchdog disarmed the axis
    /* What the axis measured at the start of the running step (motor, load), which the
     * cyclic frames of that step carry. */
    long meas_turns[2];
    double meas_fraction[2];
    double meas_vel_turns_s[2];
    /* For a plant made without angles (sp_chain_t.angles = 0): the angle of the motor and
     * load mass at the current instant, whole turns apart from the fraction, integrated
     * from their speeds by the trapezoidal rule. A plant with angles gives them exactly. */
    long angle_turns[2];
    double angle_fraction[2];
} sp_odrive_t;

/// Fills cfg with ODrive's firmware defaults (version 0.6, no load encoder, heartbeat
/// 100 ms, encoder estimates 10 ms, watchdog off, position control, passthrough,
/// pos_gain 20, vel_gain 1/6, vel_integrator_gain 1/3, vel_limit 2, tolerance 1.2,
/// current_lim 10 A, torque_constant 0.04, 24 V, 8192 counts per turn).
void sp_odrive_config_default(sp_odrive_config_t *cfg);

#ifdef __cplusplus
}
#endif

#endif
