/* The ODrive CANSimple profile (lib/src/emu/PROTOCOL.md, "ODrive CANSimple"): one virtual
 * ODrive axis driving mass 1, and optionally a load encoder on a second node. */
#include <math.h>

#include "odrive_core.h"

/* ODrive's integrator decays by this factor on every update that saturates the torque. */
#define INTEGRATOR_DECAY 0.99
/* Get_Version answer: CANSimple protocol 2, firmware 0.6.10, hardware not reported. */
#define VERSION_PROTOCOL 2u
#define VERSION_FW_MAJOR 0u
#define VERSION_FW_MINOR 6u
#define VERSION_FW_REVISION 10u
/* Get_Temperature: the thermal model is not part of the plant; report a constant. */
#define AMBIENT_C 25.0
#define TWO_PI 6.283185307179586
/* Positions a host may set: whole turns must fit a 32-bit long. */
#define POSITION_MAX_TURNS 2147483647.0
/* Step counts are longs, and a long has 32 bits on every target. */
#define LONG_STEPS_MAX 2147483647.0

/* ODrive's own defaults (firmware 0.6: axis, controller and motor config), so that a host
 * written against a real axis finds the numbers it knows. */
#define DEFAULT_HEARTBEAT_PERIOD_S 0.1
#define DEFAULT_ENCODER_PERIOD_S 0.01
#define DEFAULT_POS_GAIN 20.0
#define DEFAULT_VEL_GAIN (1.0 / 6.0)
#define DEFAULT_VEL_INTEGRATOR_GAIN (2.0 / 6.0)
#define DEFAULT_VEL_LIMIT 2.0
#define DEFAULT_VEL_LIMIT_TOLERANCE 1.2
#define DEFAULT_CURRENT_LIM 10.0
#define DEFAULT_TORQUE_CONSTANT 0.04
#define DEFAULT_BUS_VOLTAGE 24.0
#define DEFAULT_ENCODER_CPR 8192.0

/* CANSimple identifiers: node_id << CMD_BITS | cmd. */
#define CMD_BITS 5
#define CMD_MASK (SP_ODRIVE_CMDS - 1u)
/* Frames carry up to two 32-bit signals, at byte 0 and at SECOND_AT; Set_Input_Pos's
 * feed-forward terms are int16 in thousandths at bytes 4 and 6. */
#define SECOND_AT EMU_U32_BYTES
#define VEL_FF_AT 4u
#define TORQUE_FF_AT 6u
#define FF_PER_BIT 0.001
#define I16_SIGN 32768L
#define U16_RANGE 65536L
/* int32 signals saturate to the type's range; a raw value is negative from this bit. */
#define I32_MAX_REAL 2147483647.0
#define I32_MIN_REAL (-2147483648.0)
#define I32_SIGN_BIT 0x80000000u
/* Heartbeat: Axis_Error, then Axis_State at byte 4; 0.6 adds Procedure_Result and
 * Trajectory_Done (bit 0 of byte 6); 0.5 has its flags in bytes 5..7, Trajectory_Done
 * in bit 63. Get_Version: the protocol in byte 0, the firmware version from byte 4. */
#define HB_STATE_AT 4
#define HB_RESULT_AT 5
#define HB_TRAJECTORY_AT 6
#define HB05_CONTROLLER_AT 7
#define HB05_TRAJECTORY_DONE 0x80u
#define VERSION_FW_AT 4

static void add_saturating(uint32_t *count)
{
    if (*count < UINT32_MAX) {
        *count += 1u;
    }
}

void sp_odrive_config_default(sp_odrive_config_t *cfg)
{
    cfg->version = sp_odrive_v06;
    cfg->load_node_id = -1;
    cfg->load_mass = 0;
    cfg->heartbeat_period_s = DEFAULT_HEARTBEAT_PERIOD_S;
    cfg->encoder_period_s = DEFAULT_ENCODER_PERIOD_S;
    cfg->watchdog_timeout_s = 0.0;
    cfg->control_mode = SP_ODRIVE_CONTROL_POSITION;
    cfg->input_mode = SP_ODRIVE_INPUT_PASSTHROUGH;
    cfg->pos_gain = DEFAULT_POS_GAIN;
    cfg->vel_gain = DEFAULT_VEL_GAIN;
    cfg->vel_integrator_gain = DEFAULT_VEL_INTEGRATOR_GAIN;
    cfg->vel_integrator_limit = HUGE_VAL;
    cfg->vel_limit = DEFAULT_VEL_LIMIT;
    cfg->vel_limit_tolerance = DEFAULT_VEL_LIMIT_TOLERANCE;
    cfg->enable_vel_limit = 1;
    cfg->enable_torque_mode_vel_limit = 1;
    cfg->enable_overspeed_error = 1;
    cfg->current_lim = DEFAULT_CURRENT_LIM;
    cfg->torque_constant = DEFAULT_TORQUE_CONSTANT;
    cfg->torque_lim = HUGE_VAL;
    cfg->bus_voltage = DEFAULT_BUS_VOLTAGE;
    cfg->encoder_cpr = DEFAULT_ENCODER_CPR;
}

const char *odrive_key_name(odrive_key_t key)
{
    switch (key) {
    case odrive_key_none: return "none";
    case odrive_key_node_id: return "node_id";
    case odrive_key_version: return "odrive_version";
    case odrive_key_load_node_id: return "load_node_id";
    case odrive_key_load_mass: return "load_mass";
    case odrive_key_heartbeat_period: return "heartbeat_period";
    case odrive_key_encoder_period: return "encoder_period";
    case odrive_key_watchdog_timeout: return "watchdog_timeout";
    case odrive_key_control_mode: return "control_mode";
    case odrive_key_input_mode: return "input_mode";
    case odrive_key_pos_gain: return "pos_gain";
    case odrive_key_vel_gain: return "vel_gain";
    case odrive_key_vel_integrator_gain: return "vel_integrator_gain";
    case odrive_key_vel_integrator_limit: return "vel_integrator_limit";
    case odrive_key_vel_limit: return "vel_limit";
    case odrive_key_vel_limit_tolerance: return "vel_limit_tolerance";
    case odrive_key_current_lim: return "current_lim";
    case odrive_key_torque_constant: return "torque_constant";
    case odrive_key_torque_lim: return "torque_lim";
    case odrive_key_bus_voltage: return "bus_voltage";
    case odrive_key_encoder_cpr: return "encoder_cpr";
    }
    return "unknown key";
}

static int nonnegative_finite(double v)
{
    return isfinite(v) && v >= 0.0;
}

/* Positive, or +infinity where ODrive uses infinity to disable a limit. */
static int positive_or_inf(double v)
{
    return !isnan(v) && v > 0.0;
}

/* Steps in a period: the period rounded to whole steps (at least one), 0 for 0. Returns
 * -1 when the count does not fit. */
static long period_steps(double period_s, double step_s)
{
    double steps;

    if (!(period_s > 0.0)) {
        return 0;
    }
    steps = floor(period_s / step_s + 0.5);
    if (steps < 1.0) {
        steps = 1.0;
    }
    return steps < LONG_STEPS_MAX ? (long)steps : -1L;
}

static int fail(odrive_key_t *key, odrive_key_t which)
{
    *key = which;
    return -1;
}

int odrive_check(const sp_odrive_config_t *c, unsigned node_id, int n_masses, double step_s,
                 odrive_key_t *key)
{
    *key = odrive_key_none;
    if (node_id > SP_ODRIVE_NODE_MAX) {
        return fail(key, odrive_key_node_id);
    }
    if (c->version != sp_odrive_v06 && c->version != sp_odrive_v05) {
        return fail(key, odrive_key_version);
    }
    if (c->load_node_id >= 0) {
        if (c->load_node_id > (int)SP_ODRIVE_NODE_MAX || (unsigned)c->load_node_id == node_id) {
            return fail(key, odrive_key_load_node_id);
        }
        if (n_masses < 2) {
            return fail(key, odrive_key_load_mass);
        }
    } else if (c->load_node_id != -1) {
        return fail(key, odrive_key_load_node_id);
    }
    if (c->load_mass != 0 && (c->load_mass < 2 || c->load_mass > n_masses)) {
        return fail(key, odrive_key_load_mass);
    }
    if (!nonnegative_finite(c->heartbeat_period_s) ||
        period_steps(c->heartbeat_period_s, step_s) < 0) {
        return fail(key, odrive_key_heartbeat_period);
    }
    if (!nonnegative_finite(c->encoder_period_s) ||
        period_steps(c->encoder_period_s, step_s) < 0) {
        return fail(key, odrive_key_encoder_period);
    }
    if (!nonnegative_finite(c->watchdog_timeout_s) ||
        !(ceil(c->watchdog_timeout_s / step_s) < LONG_STEPS_MAX)) {
        return fail(key, odrive_key_watchdog_timeout);
    }
    if (c->control_mode < SP_ODRIVE_CONTROL_TORQUE ||
        c->control_mode > SP_ODRIVE_CONTROL_POSITION) {
        return fail(key, odrive_key_control_mode);
    }
    if (c->input_mode > SP_ODRIVE_INPUT_PASSTHROUGH) {
        return fail(key, odrive_key_input_mode);
    }
    if (!nonnegative_finite(c->pos_gain)) {
        return fail(key, odrive_key_pos_gain);
    }
    if (!nonnegative_finite(c->vel_gain)) {
        return fail(key, odrive_key_vel_gain);
    }
    if (!nonnegative_finite(c->vel_integrator_gain)) {
        return fail(key, odrive_key_vel_integrator_gain);
    }
    if (!positive_or_inf(c->vel_integrator_limit)) {
        return fail(key, odrive_key_vel_integrator_limit);
    }
    if (!positive_or_inf(c->vel_limit)) {
        return fail(key, odrive_key_vel_limit);
    }
    if (!positive_or_inf(c->vel_limit_tolerance) || c->vel_limit_tolerance < 1.0) {
        return fail(key, odrive_key_vel_limit_tolerance);
    }
    if (!(isfinite(c->current_lim) && c->current_lim > 0.0)) {
        return fail(key, odrive_key_current_lim);
    }
    if (!(isfinite(c->torque_constant) && c->torque_constant > 0.0)) {
        return fail(key, odrive_key_torque_constant);
    }
    if (!positive_or_inf(c->torque_lim)) {
        return fail(key, odrive_key_torque_lim);
    }
    if (!(isfinite(c->bus_voltage) && c->bus_voltage > 0.0)) {
        return fail(key, odrive_key_bus_voltage);
    }
    if (!(isfinite(c->encoder_cpr) && c->encoder_cpr >= 1.0)) {
        return fail(key, odrive_key_encoder_cpr);
    }
    return 0;
}

static uint32_t err_watchdog(const sp_odrive_config_t *c)
{
    return c->version == sp_odrive_v05 ? SP_ODRIVE05_ERR_WATCHDOG : SP_ODRIVE06_ERR_WATCHDOG;
}

static uint32_t err_estop(const sp_odrive_config_t *c)
{
    return c->version == sp_odrive_v05 ? SP_ODRIVE05_ERR_ESTOP : SP_ODRIVE06_ERR_ESTOP;
}

/* Sets the estimate of an endpoint to pos_turns at the current angle. */
static void set_position(sp_odrive_t *s, const odrive_meas_t *m, int e, double pos_turns)
{
    double whole = floor(pos_turns);
    double frac = pos_turns - whole;

    /* offset = angle - pos, kept as whole turns plus a fraction so the estimate keeps its
     * resolution however far the shaft has turned. */
    s->offset_turns[e] = m->turns[e] - (long)whole;
    s->offset_fraction[e] = m->fraction[e] - frac;
}

double odrive_pos_turns(const sp_odrive_t *s, const odrive_meas_t *m, int endpoint)
{
    return (double)(m->turns[endpoint] - s->offset_turns[endpoint]) +
           (m->fraction[endpoint] - s->offset_fraction[endpoint]);
}

static void params_from_config(sp_odrive_params_t *p, const sp_odrive_config_t *c)
{
    p->pos_gain = c->pos_gain;
    p->vel_gain = c->vel_gain;
    p->vel_integrator_gain = c->vel_integrator_gain;
    p->vel_limit = c->vel_limit;
    p->current_lim = c->current_lim;
    p->traj_vel_limit = 2.0;
    p->traj_accel_limit = 0.5;
    p->traj_decel_limit = 0.5;
    p->traj_inertia = 0.0;
}

/* The power-on state with the given parameters (Reboot passes the saved ones). */
static void boot(sp_odrive_t *s, const sp_odrive_config_t *c, const sp_odrive_params_t *p,
                 const odrive_meas_t *m)
{
    s->axis_state = SP_ODRIVE_STATE_IDLE;
    s->procedure_result = SP_ODRIVE_RESULT_SUCCESS;
    s->axis_error = 0u;
    s->disarm_reason = 0u;
    s->controller_error = 0u;
    s->control_mode = c->control_mode;
    s->input_mode = c->input_mode;
    s->params = *p;
    s->input_pos = 0.0;
    s->input_vel = 0.0;
    s->input_torque = 0.0;
    s->vel_integrator = 0.0;
    s->torque_nm = 0.0;
    s->watchdog_age = 0u;
    set_position(s, m, ODRIVE_MOTOR, 0.0);
    set_position(s, m, ODRIVE_LOAD, 0.0);
}

void odrive_reset(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                  const odrive_meas_t *m)
{
    params_from_config(&s->saved, c);
    s->watchdog_limit = (uint32_t)ceil(c->watchdog_timeout_s / step_s);
    s->heartbeat_every = (uint32_t)period_steps(c->heartbeat_period_s, step_s);
    s->encoder_every = (uint32_t)period_steps(c->encoder_period_s, step_s);
    boot(s, c, &s->saved, m);
}

void odrive_init(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                 const odrive_meas_t *m)
{
    int i;

    for (i = 0; i < (int)sp_odrive_bad_count; ++i) {
        s->bad[i] = 0u;
    }
    s->watchdog_trips = 0u;
    odrive_reset(s, c, step_s, m);
}

/* Drops to IDLE because of errors (ODrive's disarm). */
static void disarm(sp_odrive_t *s, uint32_t errors)
{
    s->axis_error |= errors;
    s->disarm_reason = errors;
    if (s->axis_state == SP_ODRIVE_STATE_CLOSED_LOOP) {
        s->procedure_result = SP_ODRIVE_RESULT_DISARMED;
    }
    s->axis_state = SP_ODRIVE_STATE_IDLE;
    s->torque_nm = 0.0;
    s->vel_integrator = 0.0;
}

/* ODrive's control_mode_updated: a position controller starts at the current position. */
static void hold_position(sp_odrive_t *s, const odrive_meas_t *m)
{
    if (s->control_mode >= SP_ODRIVE_CONTROL_POSITION) {
        s->input_pos = odrive_pos_turns(s, m, ODRIVE_MOTOR);
    }
}

static void enter_closed_loop(sp_odrive_t *s, const odrive_meas_t *m)
{
    s->axis_state = SP_ODRIVE_STATE_CLOSED_LOOP;
    s->procedure_result = SP_ODRIVE_RESULT_SUCCESS;
    s->vel_integrator = 0.0;
    s->watchdog_age = 0u;
    hold_position(s, m);
}

static double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static double torque_limit(const sp_odrive_t *s, const sp_odrive_config_t *c)
{
    double t = s->params.current_lim * c->torque_constant;
    return t < c->torque_lim ? t : c->torque_lim;
}

double odrive_control(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                      const odrive_meas_t *m)
{
    const sp_odrive_params_t *p = &s->params;
    double vel = m->vel_turns_s[ODRIVE_MOTOR];
    double vel_lim = p->vel_limit;
    double t_lim;
    double vel_sp;
    double vel_des;
    double v_err = 0.0;
    double torque;
    int limited;

    if (s->axis_state != SP_ODRIVE_STATE_CLOSED_LOOP) {
        s->torque_nm = 0.0;
        return 0.0;
    }
    if (s->watchdog_limit > 0u) {
        if (s->watchdog_age >= s->watchdog_limit) {
            add_saturating(&s->watchdog_trips);
            disarm(s, err_watchdog(c));
            return 0.0;
        }
        s->watchdog_age += 1u;
    }
    if (c->enable_overspeed_error && fabs(vel) > c->vel_limit_tolerance * vel_lim) {
        if (c->version == sp_odrive_v05) {
            s->controller_error |= SP_ODRIVE05_CONTROLLER_OVERSPEED;
            disarm(s, SP_ODRIVE05_ERR_CONTROLLER_FAILED);
        } else {
            disarm(s, SP_ODRIVE06_ERR_VELOCITY_LIMIT);
        }
        return 0.0;
    }

    /* Passthrough takes the inputs as setpoints; INACTIVE keeps the last ones, which
     * the inputs still hold here because only passthrough changes them. */
    t_lim = torque_limit(s, c);
    vel_sp = s->input_vel;
    if (c->enable_vel_limit) {
        vel_sp = clamp(vel_sp, -vel_lim, vel_lim);
    }
    torque = clamp(s->input_torque, -t_lim, t_lim);

    vel_des = vel_sp;
    if (s->control_mode >= SP_ODRIVE_CONTROL_POSITION) {
        vel_des += p->pos_gain * (s->input_pos - odrive_pos_turns(s, m, ODRIVE_MOTOR));
    }
    if (c->enable_vel_limit) {
        vel_des = clamp(vel_des, -vel_lim, vel_lim);
    }
    if (s->control_mode >= SP_ODRIVE_CONTROL_VELOCITY) {
        v_err = vel_des - vel;
        torque += p->vel_gain * v_err + s->vel_integrator;
    } else if (c->enable_torque_mode_vel_limit && isfinite(vel_lim)) {
        /* The torque that would bring the speed to the limit through the velocity gain. */
        torque = clamp(torque, (-vel_lim - vel) * p->vel_gain, (vel_lim - vel) * p->vel_gain);
    }
    limited = torque > t_lim || torque < -t_lim;
    torque = clamp(torque, -t_lim, t_lim);

    if (s->control_mode < SP_ODRIVE_CONTROL_VELOCITY) {
        s->vel_integrator = 0.0;
    } else {
        if (limited) {
            s->vel_integrator *= INTEGRATOR_DECAY;
        } else {
            s->vel_integrator += p->vel_integrator_gain * step_s * v_err;
        }
        s->vel_integrator =
            clamp(s->vel_integrator, -c->vel_integrator_limit, c->vel_integrator_limit);
    }
    s->torque_nm = torque;
    return torque;
}

/* ---------------------------------------------------------------- frames ---------- */

static void frame_start(unsigned node, unsigned cmd, sp_can_frame_t *f)
{
    int i;

    f->id = SP_ODRIVE_ID(node, cmd);
    f->flags = 0u;
    f->len = SP_EMU_FRAME_LEN;
    for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
        f->data[i] = 0u;
    }
}

static void put_f32(uint8_t *p, double v)
{
    sp_can_put_u32(p, sp_can_f32_bits(v));
}

static void put_i32(uint8_t *p, double v)
{
    double r = floor(v);

    if (r > I32_MAX_REAL) {
        r = I32_MAX_REAL;
    } else if (r < I32_MIN_REAL) {
        r = I32_MIN_REAL;
    }
    sp_can_put_u32(p, r < 0.0 ? (uint32_t)(-(r + 1.0)) ^ UINT32_MAX : (uint32_t)r);
}

static void heartbeat(const sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node,
                      int motor, sp_can_frame_t *f)
{
    frame_start(node, SP_ODRIVE_HEARTBEAT, f);
    if (!motor) {
        /* The load encoder's node is an axis that is never armed. */
        f->data[HB_STATE_AT] = (uint8_t)SP_ODRIVE_STATE_IDLE;
        f->data[c->version == sp_odrive_v05 ? HB05_CONTROLLER_AT : HB_TRAJECTORY_AT] =
            c->version == sp_odrive_v05 ? HB05_TRAJECTORY_DONE : 1u;
        return;
    }
    sp_can_put_u32(f->data, s->axis_error);
    f->data[HB_STATE_AT] = (uint8_t)s->axis_state;
    if (c->version == sp_odrive_v05) {
        f->data[HB05_CONTROLLER_AT] =
            (uint8_t)(HB05_TRAJECTORY_DONE | (s->controller_error != 0u ? 1u : 0u));
    } else {
        f->data[HB_RESULT_AT] = (uint8_t)s->procedure_result;
        f->data[HB_TRAJECTORY_AT] = 1u; /* trajectory done: no trajectory runs */
    }
}

static void encoder_estimates(const sp_odrive_t *s, unsigned node, int e,
                              const odrive_meas_t *m, sp_can_frame_t *f)
{
    frame_start(node, SP_ODRIVE_GET_ENCODER_ESTIMATES, f);
    put_f32(f->data, odrive_pos_turns(s, m, e));
    put_f32(f->data + SECOND_AT, m->vel_turns_s[e]);
}

size_t odrive_cyclic(sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node_id,
                     uint32_t k, const odrive_meas_t *m, sp_can_frame_t *out, size_t out_len)
{
    size_t n = 0u;
    int load = c->load_node_id >= 0;
    unsigned load_node = load ? (unsigned)c->load_node_id : 0u;

    if (s->heartbeat_every > 0u && k % s->heartbeat_every == 0u) {
        if (n < out_len) {
            heartbeat(s, c, node_id, 1, &out[n++]);
        }
        if (load && n < out_len) {
            heartbeat(s, c, load_node, 0, &out[n++]);
        }
    }
    if (s->encoder_every > 0u && k % s->encoder_every == 0u) {
        if (n < out_len) {
            encoder_estimates(s, node_id, ODRIVE_MOTOR, m, &out[n++]);
        }
        if (load && n < out_len) {
            encoder_estimates(s, load_node, ODRIVE_LOAD, m, &out[n++]);
        }
    }
    return n;
}

/* ---------------------------------------------------------------- receive --------- */

static odrive_rx_t reject(sp_odrive_t *s, sp_odrive_bad_t why, sp_odrive_bad_t *cause)
{
    add_saturating(&s->bad[why]);
    *cause = why;
    return odrive_rx_rejected;
}

/* Reads float32 signals at byte offsets; returns -1 when one is not finite. Bytes beyond
 * the frame's length read as zero (short host frames). */
static uint32_t get_u32(const sp_can_frame_t *f, unsigned at)
{
    uint8_t b[EMU_U32_BYTES];
    unsigned i;

    for (i = 0u; i < EMU_U32_BYTES; ++i) {
        b[i] = (at + i < f->len) ? f->data[at + i] : 0u;
    }
    return sp_can_get_u32(b);
}

static int get_f32(const sp_can_frame_t *f, unsigned at, double *v)
{
    return sp_can_f32_value(get_u32(f, at), v);
}

static double get_i16_milli(const sp_can_frame_t *f, unsigned at)
{
    unsigned lo = at < f->len ? f->data[at] : 0u;
    unsigned hi = at + 1u < f->len ? f->data[at + 1u] : 0u;
    long raw = (long)(lo | (hi << EMU_BYTE_BITS));

    if (raw >= I16_SIGN) {
        raw -= U16_RANGE;
    }
    return (double)raw * FF_PER_BIT;
}

static int32_t get_i32(const sp_can_frame_t *f, unsigned at)
{
    uint32_t u = get_u32(f, at);

    return u >= I32_SIGN_BIT ? -(int32_t)(~u) - 1 : (int32_t)u;
}

/* Is cmd a Get_* of this version that a remote frame (or an empty data frame) polls? */
static int is_poll(const sp_odrive_config_t *c, unsigned cmd)
{
    if (c->version == sp_odrive_v05) {
        switch (cmd) {
        case SP_ODRIVE_HEARTBEAT:
        case SP_ODRIVE_GET_MOTOR_ERROR:
        case SP_ODRIVE_GET_ENCODER_ERROR:
        case SP_ODRIVE_GET_SENSORLESS_ERROR:
        case SP_ODRIVE_GET_ENCODER_ESTIMATES:
        case SP_ODRIVE_GET_ENCODER_COUNT:
        case SP_ODRIVE_GET_IQ:
        case SP_ODRIVE_GET_SENSORLESS_ESTIMATES:
        case SP_ODRIVE_GET_BUS_VOLTAGE_CURRENT:
        case SP_ODRIVE_GET_ADC_VOLTAGE:
        case SP_ODRIVE_GET_CONTROLLER_ERROR:
            return 1;
        default:
            return 0;
        }
    }
    switch (cmd) {
    case SP_ODRIVE_GET_VERSION:
    case SP_ODRIVE_HEARTBEAT:
    case SP_ODRIVE_GET_ERROR:
    case SP_ODRIVE_GET_ENCODER_ESTIMATES:
    case SP_ODRIVE_GET_IQ:
    case SP_ODRIVE_GET_TEMPERATURE:
    case SP_ODRIVE_GET_BUS_VOLTAGE_CURRENT:
    case SP_ODRIVE_GET_TORQUES:
    case SP_ODRIVE_GET_POWERS:
        return 1;
    default:
        return 0;
    }
}

/* The answer to a poll of the motor node. */
static void answer(const sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node,
                   unsigned cmd, const odrive_meas_t *m, sp_can_frame_t *f)
{
    double iq = s->torque_nm / c->torque_constant;
    double power_w = s->torque_nm * m->vel_turns_s[ODRIVE_MOTOR] * TWO_PI;

    if (cmd == SP_ODRIVE_HEARTBEAT) {
        heartbeat(s, c, node, 1, f);
        return;
    }
    if (cmd == SP_ODRIVE_GET_ENCODER_ESTIMATES) {
        encoder_estimates(s, node, ODRIVE_MOTOR, m, f);
        return;
    }
    frame_start(node, cmd, f);
    if (cmd == SP_ODRIVE_GET_IQ) {
        put_f32(f->data, iq);
        put_f32(f->data + SECOND_AT, iq);
    } else if (cmd == SP_ODRIVE_GET_BUS_VOLTAGE_CURRENT) {
        put_f32(f->data, c->bus_voltage);
        put_f32(f->data + SECOND_AT, power_w / c->bus_voltage);
    } else if (c->version == sp_odrive_v05) {
        if (cmd == SP_ODRIVE_GET_ENCODER_COUNT) {
            double counts = odrive_pos_turns(s, m, ODRIVE_MOTOR) * c->encoder_cpr;
            put_i32(f->data, counts);
            put_i32(f->data + SECOND_AT, counts - floor(counts / c->encoder_cpr) * c->encoder_cpr);
        } else if (cmd == SP_ODRIVE_GET_CONTROLLER_ERROR) {
            sp_can_put_u32(f->data, s->controller_error);
        } else if (cmd == SP_ODRIVE_GET_SENSORLESS_ESTIMATES ||
                   cmd == SP_ODRIVE_GET_ADC_VOLTAGE) {
            /* No sensorless estimator runs and no ADC input is wired: zeros. */
            put_f32(f->data, 0.0);
            if (cmd == SP_ODRIVE_GET_SENSORLESS_ESTIMATES) {
                put_f32(f->data + SECOND_AT, 0.0);
            }
        }
        /* Motor, encoder and sensorless errors: the virtual parts never fail (zeros). */
    } else if (cmd == SP_ODRIVE_GET_VERSION) {
        f->data[0] = (uint8_t)VERSION_PROTOCOL;
        f->data[VERSION_FW_AT] = (uint8_t)VERSION_FW_MAJOR;
        f->data[VERSION_FW_AT + 1] = (uint8_t)VERSION_FW_MINOR;
        f->data[VERSION_FW_AT + 2] = (uint8_t)VERSION_FW_REVISION;
    } else if (cmd == SP_ODRIVE_GET_ERROR) {
        sp_can_put_u32(f->data, s->axis_error);
        sp_can_put_u32(f->data + SECOND_AT, s->disarm_reason);
    } else if (cmd == SP_ODRIVE_GET_TEMPERATURE) {
        put_f32(f->data, AMBIENT_C);
        put_f32(f->data + SECOND_AT, AMBIENT_C);
    } else if (cmd == SP_ODRIVE_GET_TORQUES) {
        put_f32(f->data, s->torque_nm);
        put_f32(f->data + SECOND_AT, s->torque_nm);
    } else if (cmd == SP_ODRIVE_GET_POWERS) {
        put_f32(f->data, power_w);
        put_f32(f->data + SECOND_AT, power_w);
    }
}

/* Bytes a host frame must carry: its required signals (trailing optional signals, such
 * as feed-forward terms and Clear_Errors' Identify, read as zero when left off). */
static unsigned min_length(const sp_odrive_config_t *c, unsigned cmd)
{
    switch (cmd) {
    case SP_ODRIVE_SET_AXIS_STATE:
    case SP_ODRIVE_SET_INPUT_POS:
    case SP_ODRIVE_SET_INPUT_VEL:
    case SP_ODRIVE_SET_INPUT_TORQUE:
    case SP_ODRIVE_SET_TRAJ_VEL_LIMIT:
    case SP_ODRIVE_SET_TRAJ_INERTIA:
    case SP_ODRIVE_SET_ABSOLUTE_POSITION:
    case SP_ODRIVE_SET_POS_GAIN:
        return EMU_U32_BYTES;
    case SP_ODRIVE_SET_CONTROLLER_MODE:
    case SP_ODRIVE_SET_LIMITS:
    case SP_ODRIVE_SET_TRAJ_ACCEL_LIMITS:
    case SP_ODRIVE_SET_VEL_GAINS:
        return 2u * EMU_U32_BYTES;
    default:
        (void)c;
        return 0u;
    }
}

static int is_command(const sp_odrive_config_t *c, unsigned cmd)
{
    switch (cmd) {
    case SP_ODRIVE_ESTOP:
    case SP_ODRIVE_SET_AXIS_STATE:
    case SP_ODRIVE_SET_CONTROLLER_MODE:
    case SP_ODRIVE_SET_INPUT_POS:
    case SP_ODRIVE_SET_INPUT_VEL:
    case SP_ODRIVE_SET_INPUT_TORQUE:
    case SP_ODRIVE_SET_LIMITS:
    case SP_ODRIVE_SET_TRAJ_VEL_LIMIT:
    case SP_ODRIVE_SET_TRAJ_ACCEL_LIMITS:
    case SP_ODRIVE_SET_TRAJ_INERTIA:
    case SP_ODRIVE_REBOOT:
    case SP_ODRIVE_CLEAR_ERRORS:
    case SP_ODRIVE_SET_ABSOLUTE_POSITION:
    case SP_ODRIVE_SET_POS_GAIN:
    case SP_ODRIVE_SET_VEL_GAINS:
        return 1;
    default:
        (void)c;
        return 0;
    }
}

/* Known axis states a host may request: IDLE, CLOSED_LOOP_CONTROL, and the calibration
 * states, which a pre-calibrated virtual axis completes at once. */
static int calibration_state(unsigned state)
{
    static const uint8_t calibrations[] = {
        2u,  /* STARTUP_SEQUENCE */
        3u,  /* FULL_CALIBRATION_SEQUENCE */
        4u,  /* MOTOR_CALIBRATION */
        6u,  /* ENCODER_INDEX_SEARCH */
        7u,  /* ENCODER_OFFSET_CALIBRATION */
        10u, /* ENCODER_DIR_FIND */
        12u, /* ENCODER_HALL_POLARITY_CALIBRATION */
        13u, /* ENCODER_HALL_PHASE_CALIBRATION */
    };
    size_t i;

    for (i = 0; i < sizeof calibrations; ++i) {
        if (state == calibrations[i]) {
            return 1;
        }
    }
    return 0;
}

static odrive_rx_t set_axis_state(sp_odrive_t *s, const sp_odrive_config_t *c,
                                  uint32_t state, const odrive_meas_t *m,
                                  sp_odrive_bad_t *cause)
{
    if (state == SP_ODRIVE_STATE_IDLE) {
        if (s->axis_state == SP_ODRIVE_STATE_CLOSED_LOOP) {
            s->procedure_result = SP_ODRIVE_RESULT_SUCCESS;
        }
        s->axis_state = SP_ODRIVE_STATE_IDLE;
        s->torque_nm = 0.0;
        return odrive_rx_accepted;
    }
    if (state == SP_ODRIVE_STATE_CLOSED_LOOP) {
        if (s->axis_error != 0u) {
            /* An axis with active errors does not arm; Clear_Errors first. */
            s->procedure_result = SP_ODRIVE_RESULT_DISARMED;
            return reject(s, sp_odrive_bad_state, cause);
        }
        if (s->axis_state != SP_ODRIVE_STATE_CLOSED_LOOP) {
            enter_closed_loop(s, m);
        }
        return odrive_rx_accepted;
    }
    if (calibration_state(state) && s->axis_state == SP_ODRIVE_STATE_IDLE) {
        s->procedure_result = SP_ODRIVE_RESULT_SUCCESS;
        return odrive_rx_accepted;
    }
    if (c->version == sp_odrive_v05) {
        s->axis_error |= SP_ODRIVE05_ERR_INVALID_STATE;
    } else {
        s->procedure_result = SP_ODRIVE_RESULT_INVALID_STATE;
    }
    return reject(s, sp_odrive_bad_value, cause);
}

odrive_rx_t odrive_receive(sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node_id,
                           const sp_can_frame_t *f, const odrive_meas_t *m,
                           sp_can_frame_t *reply, sp_odrive_bad_t *cause)
{
    unsigned node = (unsigned)(f->id >> CMD_BITS);
    unsigned cmd = (unsigned)(f->id & CMD_MASK);
    int remote = (f->flags & SP_CAN_REMOTE) != 0u;
    double a;
    double b;

    if ((f->flags & SP_CAN_EXTENDED) != 0u || f->id > EMU_ID_STD_MAX) {
        return odrive_rx_foreign;
    }
    if (c->load_node_id >= 0 && node == (unsigned)c->load_node_id) {
        /* The load encoder answers its own polls and takes a position; nothing else. */
        if ((f->flags & SP_CAN_FD) != 0u || f->len > SP_CAN_CLASSIC_LEN) {
            return reject(s, sp_odrive_bad_length, cause);
        }
        if (cmd == SP_ODRIVE_GET_ENCODER_ESTIMATES || cmd == SP_ODRIVE_HEARTBEAT) {
            if (!remote && f->len > 0u) {
                return reject(s, sp_odrive_bad_length, cause);
            }
            if (cmd == SP_ODRIVE_HEARTBEAT) {
                heartbeat(s, c, node, 0, reply);
            } else {
                encoder_estimates(s, node, ODRIVE_LOAD, m, reply);
            }
            return odrive_rx_request;
        }
        if (cmd == SP_ODRIVE_SET_ABSOLUTE_POSITION && c->version == sp_odrive_v06) {
            if (remote || f->len < EMU_U32_BYTES) {
                return reject(s, sp_odrive_bad_length, cause);
            }
            if (get_f32(f, 0u, &a) != 0) {
                return reject(s, sp_odrive_bad_not_finite, cause);
            }
            if (!(fabs(a) < POSITION_MAX_TURNS)) {
                return reject(s, sp_odrive_bad_value, cause);
            }
            set_position(s, m, ODRIVE_LOAD, a);
            return odrive_rx_accepted;
        }
        return reject(s, sp_odrive_bad_command, cause);
    }
    if (node != node_id) {
        return odrive_rx_foreign;
    }

    /* ODrive feeds the watchdog with every frame to the node, whatever it holds. */
    s->watchdog_age = 0u;
    if ((f->flags & SP_CAN_FD) != 0u || f->len > SP_CAN_CLASSIC_LEN) {
        return reject(s, sp_odrive_bad_length, cause);
    }
    if (is_poll(c, cmd)) {
        /* 0.5's Get_ADC_Voltage is asked with a data frame naming the ADC channel. */
        int data_poll = c->version == sp_odrive_v05 && cmd == SP_ODRIVE_GET_ADC_VOLTAGE;
        if (!remote && f->len > 0u && !data_poll) {
            return reject(s, sp_odrive_bad_length, cause);
        }
        answer(s, c, node_id, cmd, m, reply);
        return odrive_rx_request;
    }
    if (!is_command(c, cmd)) {
        return reject(s, sp_odrive_bad_command, cause);
    }
    if (remote || f->len < min_length(c, cmd)) {
        return reject(s, sp_odrive_bad_length, cause);
    }

    switch (cmd) {
    case SP_ODRIVE_ESTOP:
        disarm(s, err_estop(c));
        return odrive_rx_accepted;
    case SP_ODRIVE_SET_AXIS_STATE:
        return set_axis_state(s, c, get_u32(f, 0u), m, cause);
    case SP_ODRIVE_SET_CONTROLLER_MODE: {
        uint32_t control = get_u32(f, 0u);
        uint32_t input = get_u32(f, SECOND_AT);
        if (control < SP_ODRIVE_CONTROL_TORQUE || control > SP_ODRIVE_CONTROL_POSITION ||
            input > SP_ODRIVE_INPUT_PASSTHROUGH) {
            return reject(s, sp_odrive_bad_value, cause);
        }
        s->control_mode = (unsigned)control;
        s->input_mode = (unsigned)input;
        if (s->axis_state == SP_ODRIVE_STATE_CLOSED_LOOP) {
            hold_position(s, m);
        }
        return odrive_rx_accepted;
    }
    case SP_ODRIVE_SET_INPUT_POS:
        if (get_f32(f, 0u, &a) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (s->input_mode == SP_ODRIVE_INPUT_PASSTHROUGH) {
            s->input_pos = a;
            s->input_vel = get_i16_milli(f, VEL_FF_AT);
            s->input_torque = get_i16_milli(f, TORQUE_FF_AT);
        }
        return odrive_rx_trigger;
    case SP_ODRIVE_SET_INPUT_VEL:
        if (get_f32(f, 0u, &a) != 0 || get_f32(f, SECOND_AT, &b) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (s->input_mode == SP_ODRIVE_INPUT_PASSTHROUGH) {
            s->input_vel = a;
            s->input_torque = b;
        }
        return odrive_rx_trigger;
    case SP_ODRIVE_SET_INPUT_TORQUE:
        if (get_f32(f, 0u, &a) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (s->input_mode == SP_ODRIVE_INPUT_PASSTHROUGH) {
            s->input_torque = a;
        }
        return odrive_rx_trigger;
    case SP_ODRIVE_SET_LIMITS:
        if (get_f32(f, 0u, &a) != 0 || get_f32(f, SECOND_AT, &b) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (!(a > 0.0) || !(b > 0.0)) {
            return reject(s, sp_odrive_bad_value, cause);
        }
        s->params.vel_limit = a;
        s->params.current_lim = b;
        return odrive_rx_accepted;
    case SP_ODRIVE_SET_TRAJ_VEL_LIMIT:
    case SP_ODRIVE_SET_TRAJ_INERTIA:
    case SP_ODRIVE_SET_POS_GAIN:
        if (get_f32(f, 0u, &a) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (a < 0.0) {
            return reject(s, sp_odrive_bad_value, cause);
        }
        if (cmd == SP_ODRIVE_SET_POS_GAIN) {
            s->params.pos_gain = a;
        } else if (cmd == SP_ODRIVE_SET_TRAJ_VEL_LIMIT) {
            s->params.traj_vel_limit = a;
        } else {
            s->params.traj_inertia = a;
        }
        return odrive_rx_accepted;
    case SP_ODRIVE_SET_TRAJ_ACCEL_LIMITS:
    case SP_ODRIVE_SET_VEL_GAINS:
        if (get_f32(f, 0u, &a) != 0 || get_f32(f, SECOND_AT, &b) != 0) {
            return reject(s, sp_odrive_bad_not_finite, cause);
        }
        if (a < 0.0 || b < 0.0) {
            return reject(s, sp_odrive_bad_value, cause);
        }
        if (cmd == SP_ODRIVE_SET_VEL_GAINS) {
            s->params.vel_gain = a;
            s->params.vel_integrator_gain = b;
        } else {
            s->params.traj_accel_limit = a;
            s->params.traj_decel_limit = b;
        }
        return odrive_rx_accepted;
    case SP_ODRIVE_REBOOT: {
        /* 0.6: Action 0 reboot, 1 save configuration, 2 erase configuration (back to the
         * configured values), 3 DFU (not available); 0.5's Reboot has no payload. */
        unsigned action = (c->version == sp_odrive_v06 && f->len > 0u) ? f->data[0] : 0u;
        if (action == 1u) {
            s->saved = s->params;
            return odrive_rx_accepted;
        }
        if (action == 2u) {
            params_from_config(&s->saved, c);
        } else if (action != 0u) {
            return reject(s, sp_odrive_bad_value, cause);
        }
        boot(s, c, &s->saved, m);
        return odrive_rx_accepted;
    }
    case SP_ODRIVE_CLEAR_ERRORS:
        s->axis_error = 0u;
        s->disarm_reason = 0u;
        s->controller_error = 0u;
        return odrive_rx_accepted;
    case SP_ODRIVE_SET_ABSOLUTE_POSITION:
        if (c->version == sp_odrive_v05) {
            /* Set_Linear_Count: a signed count of encoder_cpr per turn. */
            set_position(s, m, ODRIVE_MOTOR, (double)get_i32(f, 0u) / c->encoder_cpr);
        } else {
            if (get_f32(f, 0u, &a) != 0) {
                return reject(s, sp_odrive_bad_not_finite, cause);
            }
            if (!(fabs(a) < POSITION_MAX_TURNS)) {
                return reject(s, sp_odrive_bad_value, cause);
            }
            set_position(s, m, ODRIVE_MOTOR, a);
        }
        /* In position control the setpoint follows the new estimate, so the shaft does not
         * jump to the old setpoint. */
        hold_position(s, m);
        return odrive_rx_accepted;
    default:
        return reject(s, sp_odrive_bad_command, cause);
    }
}

/* ---------------------------------------------------------------- emulator -------- */

#include "emu_internal.h"

void emu_odrive_config_default(sp_odrive_config_t *cfg)
{
    sp_odrive_config_default(cfg);
}

static int load_mass(const sp_emu_t *emu)
{
    int m = emu->cfg.odrive.load_mass;
    return m > 0 ? m : emu->plant->n_masses;
}

/* The measurement at the current instant (emu->step): the plant's own exact angles when
 * it integrates them (sixpole-emu makes it so for this profile), else the profile's. */
static void measure(const sp_emu_t *emu, odrive_meas_t *m)
{
    const sp_odrive_t *s = &emu->drive.odrive;
    int e;

    for (e = 0; e < 2; ++e) {
        int mass = e == ODRIVE_MOTOR ? 1 : load_mass(emu);
        m->vel_turns_s[e] = (double)emu->x[mass - 1] / TWO_PI;
        if (emu->plant->angles) {
            if (sp_plant_angle(emu->plant, emu->x, mass, &m->turns[e], &m->fraction[e]) !=
                SP_OK) {
                /* Only a diverged plant has no valid angle: report NaN, as it is. */
                m->turns[e] = 0;
                m->fraction[e] = (double)NAN;
            }
        } else {
            m->turns[e] = s->angle_turns[e];
            m->fraction[e] = s->angle_fraction[e];
        }
    }
}

/* For a plant without angles: advances the profile's angles by one step from the speeds at
 * the step's start (emu->y) and end (the state), by the trapezoidal rule, with whole turns
 * carried out of the fraction. */
static void advance_angles(sp_emu_t *emu)
{
    sp_odrive_t *s = &emu->drive.odrive;
    double step_s = emu->plant->step_s;
    int e;

    if (emu->plant->angles) {
        return;
    }
    for (e = 0; e < 2; ++e) {
        int mass = e == ODRIVE_MOTOR ? 1 : load_mass(emu);
        double w0 = (double)emu->y[SP_Y_SPEED(emu->plant->n_masses, mass)];
        double w1 = (double)emu->x[mass - 1];
        double f = s->angle_fraction[e] + 0.5 * step_s * (w0 + w1) / TWO_PI;
        double whole = floor(f);
        s->angle_turns[e] += (long)whole;
        s->angle_fraction[e] = f - whole;
    }
}

static sp_emu_key_t emu_key(odrive_key_t k)
{
    switch (k) {
    case odrive_key_none: return sp_emu_key_none;
    case odrive_key_node_id: return sp_emu_key_node_id;
    case odrive_key_version: return sp_emu_key_odrive_version;
    case odrive_key_load_node_id: return sp_emu_key_load_node_id;
    case odrive_key_load_mass: return sp_emu_key_load_mass;
    case odrive_key_heartbeat_period: return sp_emu_key_heartbeat_period;
    case odrive_key_encoder_period: return sp_emu_key_encoder_period;
    case odrive_key_watchdog_timeout: return sp_emu_key_watchdog_timeout;
    case odrive_key_control_mode: return sp_emu_key_control_mode;
    case odrive_key_input_mode: return sp_emu_key_input_mode;
    case odrive_key_pos_gain: return sp_emu_key_pos_gain;
    case odrive_key_vel_gain: return sp_emu_key_vel_gain;
    case odrive_key_vel_integrator_gain: return sp_emu_key_vel_integrator_gain;
    case odrive_key_vel_integrator_limit: return sp_emu_key_vel_integrator_limit;
    case odrive_key_vel_limit: return sp_emu_key_vel_limit;
    case odrive_key_vel_limit_tolerance: return sp_emu_key_vel_limit_tolerance;
    case odrive_key_current_lim: return sp_emu_key_current_lim;
    case odrive_key_torque_constant: return sp_emu_key_torque_constant;
    case odrive_key_torque_lim: return sp_emu_key_torque_lim;
    case odrive_key_bus_voltage: return sp_emu_key_bus_voltage;
    case odrive_key_encoder_cpr: return sp_emu_key_encoder_cpr;
    }
    return sp_emu_key_profile;
}

int emu_odrive_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    odrive_key_t k;

    if (odrive_check(&cfg->odrive, cfg->node_id, plant->n_masses, plant->step_s, &k) != 0) {
        *key = emu_key(k);
        return SP_ERR_ARGUMENT;
    }
    return SP_OK;
}

void emu_odrive_reset(sp_emu_t *emu)
{
    sp_odrive_t *s = &emu->drive.odrive;
    odrive_meas_t m;
    int e;

    for (e = 0; e < 2; ++e) {
        s->angle_turns[e] = 0;
        s->angle_fraction[e] = 0.0;
    }
    measure(emu, &m);
    odrive_init(s, &emu->cfg.odrive, emu->plant->step_s, &m);
}

sp_rx_t emu_odrive_receive(sp_emu_t *emu, const sp_can_frame_t *f)
{
    odrive_meas_t m;
    sp_can_frame_t reply;
    sp_odrive_bad_t cause = sp_odrive_bad_command;

    measure(emu, &m);
    switch (odrive_receive(&emu->drive.odrive, &emu->cfg.odrive, emu->cfg.node_id, f, &m,
                           &reply, &cause)) {
    case odrive_rx_foreign: return sp_rx_unknown_id;
    case odrive_rx_accepted: return sp_rx_command;
    case odrive_rx_trigger: return sp_rx_trigger;
    case odrive_rx_request:
        emu_queue_reply(emu, &reply);
        return sp_rx_request;
    case odrive_rx_rejected:
        break;
    }
    switch (cause) {
    case sp_odrive_bad_length: return sp_rx_wrong_length;
    case sp_odrive_bad_not_finite: return sp_rx_not_finite;
    case sp_odrive_bad_value: return sp_rx_out_of_range;
    case sp_odrive_bad_state: return sp_rx_bad_state;
    case sp_odrive_bad_command:
    case sp_odrive_bad_count:
        break;
    }
    return sp_rx_bad_command;
}

void emu_odrive_before_step(sp_emu_t *emu)
{
    sp_odrive_t *s = &emu->drive.odrive;
    uint32_t trips = s->watchdog_trips;
    odrive_meas_t m;
    int e;

    measure(emu, &m);
    for (e = 0; e < 2; ++e) {
        s->meas_turns[e] = m.turns[e];
        s->meas_fraction[e] = m.fraction[e];
        s->meas_vel_turns_s[e] = m.vel_turns_s[e];
    }
    emu->u[SP_U_TORQUE(1)] =
        (sp_real_t)odrive_control(s, &emu->cfg.odrive, emu->plant->step_s, &m);
    if (s->watchdog_trips != trips) {
        emu_add_saturating(&emu->counts.watchdog_trips, 1u);
    }
}

size_t emu_odrive_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    sp_odrive_t *s = &emu->drive.odrive;
    odrive_meas_t m;
    size_t count;
    int e;

    for (e = 0; e < 2; ++e) {
        m.turns[e] = s->meas_turns[e];
        m.fraction[e] = s->meas_fraction[e];
        m.vel_turns_s[e] = s->meas_vel_turns_s[e];
    }
    count = odrive_cyclic(s, &emu->cfg.odrive, emu->cfg.node_id, k, &m, out, n);
    advance_angles(emu);
    return count;
}

/* CANSimple gives every node the 32 standard identifiers node_id << 5 | cmd; the load
 * encoder is a node of its own, so its block must not overlap the drive's. */
static size_t add_node(emu_id_range_t *out, size_t count, size_t max, unsigned node,
                       sp_emu_key_t key)
{
    if (count < max) {
        out[count].first = SP_ODRIVE_ID(node, 0u);
        out[count].count = SP_ODRIVE_CMDS;
        out[count].extended = 0;
        out[count].key = key;
        ++count;
    }
    return count;
}

size_t emu_odrive_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    size_t count;

    (void)n;
    count = add_node(out, 0u, max, cfg->node_id, sp_emu_key_node_id);
    if (cfg->odrive.load_node_id >= 0) {
        count = add_node(out, count, max, (unsigned)cfg->odrive.load_node_id,
                         sp_emu_key_load_node_id);
    }
    return count;
}
