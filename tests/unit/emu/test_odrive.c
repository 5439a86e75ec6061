/* Tests of the ODrive CANSimple profile core with frames only: identifiers of both id
 * tables, the axis state machine, errors and their bits, the watchdog, ODrive's torque
 * path and cascade against hand-computed values, polls, short and bad frames, the cyclic
 * schedule, and closed loops around a real one-mass plant (the velocity integrator
 * removes the steady-state error, the position loop settles at its setpoint). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../check.h"
#include "odrive_core.h"
#include "sixpole/emu.h"

#define NODE 3u
#define STEP_S 1.0e-3

typedef struct {
    sp_odrive_config_t cfg;
    sp_odrive_t s;
    odrive_meas_t m;
    sp_can_frame_t reply;
    sp_odrive_bad_t cause;
} rig_t;

/* Exact equality without -Wfloat-equal: the values compared are exactly representable. */
static int same(double a, double b)
{
    return !(a < b) && !(a > b);
}

static void meas_set(odrive_meas_t *m, double pos_turns, double vel_turns_s)
{
    double whole = floor(pos_turns);
    m->turns[0] = (long)whole;
    m->fraction[0] = pos_turns - whole;
    m->vel_turns_s[0] = vel_turns_s;
    m->turns[1] = 0;
    m->fraction[1] = 0.0;
    m->vel_turns_s[1] = 0.0;
}

static void rig_init(rig_t *r, sp_odrive_version_t version)
{
    odrive_key_t key;
    sp_odrive_config_default(&r->cfg);
    r->cfg.version = version;
    meas_set(&r->m, 0.0, 0.0);
    CHECK(odrive_check(&r->cfg, NODE, 1, STEP_S, &key) == 0);
    odrive_init(&r->s, &r->cfg, STEP_S, &r->m);
}

static void f32_to(uint8_t *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    p[0] = (uint8_t)u;
    p[1] = (uint8_t)(u >> 8);
    p[2] = (uint8_t)(u >> 16);
    p[3] = (uint8_t)(u >> 24);
}

/* The float32 at p, widened (every float is a double exactly). */
static double f32_at(const uint8_t *p)
{
    uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
                 ((uint32_t)p[3] << 24);
    float v;
    memcpy(&v, &u, sizeof v);
    return (double)v;
}

static uint32_t u32_at(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static odrive_rx_t send(rig_t *r, unsigned cmd, uint8_t len, const uint8_t *data)
{
    sp_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE, cmd);
    f.len = len;
    if (data != NULL) {
        memcpy(f.data, data, len);
    }
    return odrive_receive(&r->s, &r->cfg, NODE, &f, &r->m, &r->reply, &r->cause);
}

static odrive_rx_t send_f32(rig_t *r, unsigned cmd, float a, float b)
{
    uint8_t d[8];
    f32_to(d, a);
    f32_to(d + 4, b);
    return send(r, cmd, 8, d);
}

static odrive_rx_t send_u32(rig_t *r, unsigned cmd, uint32_t a, uint32_t b, uint8_t len)
{
    uint8_t d[8];
    int i;
    for (i = 0; i < 4; ++i) {
        d[i] = (uint8_t)(a >> (8 * i));
        d[4 + i] = (uint8_t)(b >> (8 * i));
    }
    return send(r, cmd, len, d);
}

static odrive_rx_t poll(rig_t *r, unsigned cmd, uint8_t dlc)
{
    sp_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE, cmd);
    f.flags = SP_CAN_REMOTE;
    f.len = dlc;
    return odrive_receive(&r->s, &r->cfg, NODE, &f, &r->m, &r->reply, &r->cause);
}

static double control(rig_t *r)
{
    return odrive_control(&r->s, &r->cfg, STEP_S, &r->m);
}

static void arm_torque_mode(rig_t *r)
{
    CHECK(send_u32(r, SP_ODRIVE_SET_CONTROLLER_MODE, SP_ODRIVE_CONTROL_TORQUE,
                   SP_ODRIVE_INPUT_PASSTHROUGH, 8) == odrive_rx_accepted);
    /* odrive-can and ODrive's own tools send Set_Axis_State with DLC 4. */
    CHECK(send_u32(r, SP_ODRIVE_SET_AXIS_STATE, SP_ODRIVE_STATE_CLOSED_LOOP, 0, 4) ==
          odrive_rx_accepted);
    CHECK(r->s.axis_state == SP_ODRIVE_STATE_CLOSED_LOOP);
}

static void test_identifiers_and_boot(void)
{
    rig_t r;
    sp_can_frame_t f;
    sp_can_frame_t out[ODRIVE_CYCLIC_MAX];
    size_t n;

    rig_init(&r, sp_odrive_v06);
    CHECK(SP_ODRIVE_ID(NODE, SP_ODRIVE_SET_AXIS_STATE) == 0x67u);
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_IDLE);
    CHECK(r.s.control_mode == SP_ODRIVE_CONTROL_POSITION);

    /* Another node, and a 29-bit frame carrying our id, are not ours and not counted. */
    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE + 1u, SP_ODRIVE_ESTOP);
    CHECK(odrive_receive(&r.s, &r.cfg, NODE, &f, &r.m, &r.reply, &r.cause) ==
          odrive_rx_foreign);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_ESTOP);
    f.flags = SP_CAN_EXTENDED;
    CHECK(odrive_receive(&r.s, &r.cfg, NODE, &f, &r.m, &r.reply, &r.cause) ==
          odrive_rx_foreign);
    CHECK(r.s.axis_error == 0u);

    /* 100 ms heartbeat and 10 ms encoder estimates at a 1 ms step, from step 0. */
    n = odrive_cyclic(&r.s, &r.cfg, NODE, 0u, &r.m, out, ODRIVE_CYCLIC_MAX);
    CHECK(n == 2u);
    CHECK(out[0].id == 0x61u && out[0].len == 8u);
    CHECK(u32_at(out[0].data) == 0u && out[0].data[4] == 1u && out[0].data[5] == 0u &&
          out[0].data[6] == 1u && out[0].data[7] == 0u);
    CHECK(out[1].id == 0x69u);
    CHECK(odrive_cyclic(&r.s, &r.cfg, NODE, 5u, &r.m, out, ODRIVE_CYCLIC_MAX) == 0u);
    n = odrive_cyclic(&r.s, &r.cfg, NODE, 10u, &r.m, out, ODRIVE_CYCLIC_MAX);
    CHECK(n == 1u && out[0].id == 0x69u);
    CHECK(odrive_cyclic(&r.s, &r.cfg, NODE, 200u, &r.m, out, ODRIVE_CYCLIC_MAX) == 2u);

    /* 0 turns a cyclic message off; it can still be polled. */
    r.cfg.heartbeat_period_s = 0.0;
    odrive_init(&r.s, &r.cfg, STEP_S, &r.m);
    n = odrive_cyclic(&r.s, &r.cfg, NODE, 0u, &r.m, out, ODRIVE_CYCLIC_MAX);
    CHECK(n == 1u && out[0].id == 0x69u);
    CHECK(poll(&r, SP_ODRIVE_HEARTBEAT, 0) == odrive_rx_request);
    CHECK(r.reply.id == 0x61u && r.reply.data[4] == 1u);
}

static void test_torque_path(void)
{
    rig_t r;
    double t;

    rig_init(&r, sp_odrive_v06);
    /* A torque sent while IDLE is stored, not applied. */
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, 0.25f, 0.0f) == odrive_rx_trigger);
    CHECK(same(control(&r), 0.0));
    CHECK(poll(&r, SP_ODRIVE_GET_IQ, 8) == odrive_rx_request);
    CHECK(same(f32_at(r.reply.data), 0.0) && same(f32_at(r.reply.data + 4), 0.0));
    CHECK(poll(&r, SP_ODRIVE_GET_TORQUES, 0) == odrive_rx_request);
    CHECK(same(f32_at(r.reply.data), 0.0));

    arm_torque_mode(&r);
    /* 0.25 N m is inside the velocity clamp (2 - 0) / 6 and the 10 A x 0.04 N m/A. */
    CHECK_CLOSE(control(&r), 0.25, 1e-7);
    CHECK(poll(&r, SP_ODRIVE_GET_IQ, 0) == odrive_rx_request);
    CHECK_CLOSE(f32_at(r.reply.data), 0.25 / 0.04, 1e-5);
    CHECK_CLOSE(f32_at(r.reply.data + 4), 0.25 / 0.04, 1e-5);

    /* Velocity-limit clamp: at 1.5 turn/s at most (2 - 1.5) / 6 N m, at -1.5 turn/s the
     * other bound is (-2 + 1.5) / 6. */
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, 1.0f, 0.0f) == odrive_rx_trigger);
    meas_set(&r.m, 0.0, 1.5);
    CHECK_CLOSE(control(&r), 0.5 / 6.0, 1e-7);
    meas_set(&r.m, 0.0, 0.0);
    CHECK_CLOSE(control(&r), 2.0 / 6.0, 1e-7);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, -1.0f, 0.0f) == odrive_rx_trigger);
    meas_set(&r.m, 0.0, -1.5);
    CHECK_CLOSE(control(&r), -0.5 / 6.0, 1e-7);

    /* Without the clamp, the current limit times the torque constant: 0.4 N m. */
    r.cfg.enable_torque_mode_vel_limit = 0;
    meas_set(&r.m, 0.0, 0.0);
    t = control(&r);
    CHECK_CLOSE(t, -0.4, 1e-12);
    /* Set_Limits: 5 A halves the torque limit; a larger velocity limit widens the clamp. */
    CHECK(send_f32(&r, SP_ODRIVE_SET_LIMITS, 10.0f, 5.0f) == odrive_rx_accepted);
    CHECK_CLOSE(control(&r), -0.2, 1e-7);
    r.cfg.enable_torque_mode_vel_limit = 1;
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, 0.1f, 0.0f) == odrive_rx_trigger);
    meas_set(&r.m, 0.0, 9.5);
    CHECK_CLOSE(control(&r), 0.5 / 6.0, 1e-7);
    CHECK(poll(&r, SP_ODRIVE_GET_POWERS, 0) == odrive_rx_request);
    CHECK_CLOSE(f32_at(r.reply.data + 4), 0.5 / 6.0 * 9.5 * 2.0 * 3.14159265358979, 1e-4);
    CHECK(send_f32(&r, SP_ODRIVE_SET_LIMITS, 0.0f, 5.0f) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_value);

    /* Back to IDLE: no torque. */
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, SP_ODRIVE_STATE_IDLE, 0, 4) ==
          odrive_rx_accepted);
    CHECK(same(control(&r), 0.0));
}

static void test_velocity_and_position_cascade(void)
{
    rig_t r;
    uint8_t d[8];

    rig_init(&r, sp_odrive_v06);
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, SP_ODRIVE_CONTROL_VELOCITY,
                   SP_ODRIVE_INPUT_PASSTHROUGH, 8) == odrive_rx_accepted);
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, SP_ODRIVE_STATE_CLOSED_LOOP, 0, 4) ==
          odrive_rx_accepted);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_VEL, 1.0f, 0.1f) == odrive_rx_trigger);
    meas_set(&r.m, 0.0, 0.5);
    /* 0.1 + (1 - 0.5) / 6, then the integrator adds (1/3) * 1 ms * 0.5 per step. */
    CHECK_CLOSE(control(&r), 0.1 + 0.5 / 6.0, 1e-7);
    CHECK_CLOSE(control(&r), 0.1 + 0.5 / 6.0 + 0.5 / 3.0 * STEP_S, 1e-7);
    CHECK(send_f32(&r, SP_ODRIVE_SET_VEL_GAINS, 0.5f, 0.0f) == odrive_rx_accepted);
    CHECK_CLOSE(control(&r), 0.1 + 0.25 + 2.0 * 0.5 / 3.0 * STEP_S, 1e-7);
    /* A short Set_Input_Vel (DLC 4) leaves the feed-forward at zero. */
    f32_to(d, 0.5f);
    CHECK(send(&r, SP_ODRIVE_SET_INPUT_VEL, 4, d) == odrive_rx_trigger);
    CHECK_CLOSE(r.s.input_torque, 0.0, 0.0);

    /* Position: entering position mode holds the current position (2.25 turns). */
    meas_set(&r.m, 2.25, 0.0);
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, SP_ODRIVE_CONTROL_POSITION,
                   SP_ODRIVE_INPUT_PASSTHROUGH, 8) == odrive_rx_accepted);
    CHECK_CLOSE(r.s.input_pos, 2.25, 1e-12);
    CHECK(send_f32(&r, SP_ODRIVE_SET_VEL_GAINS, 0.2f, 0.0f) == odrive_rx_accepted);
    CHECK(send_f32(&r, SP_ODRIVE_SET_POS_GAIN, 0.5f, 0.0f) == odrive_rx_accepted);
    /* Set_Input_Pos: 2.75 turns, vel_ff 0.3 turn/s and torque_ff 0.05 N m as i16 x 0.001:
     * vel_des = 0.3 + 0.5 * 0.5 = 0.55, torque = 0.05 + 0.2 * 0.55. */
    f32_to(d, 2.75f);
    d[4] = (uint8_t)(300 & 0xFF);
    d[5] = (uint8_t)(300 >> 8);
    d[6] = 50u;
    d[7] = 0u;
    CHECK(send(&r, SP_ODRIVE_SET_INPUT_POS, 8, d) == odrive_rx_trigger);
    /* The integrator keeps what it gathered in velocity control. */
    CHECK_CLOSE(control(&r), 0.05 + 0.2 * 0.55 + 2.0 * 0.5 / 3.0 * STEP_S, 1e-7);
    /* A negative torque_ff: -50 as i16. */
    d[6] = (uint8_t)(0xCE);
    d[7] = 0xFFu;
    CHECK(send(&r, SP_ODRIVE_SET_INPUT_POS, 8, d) == odrive_rx_trigger);
    CHECK_CLOSE(r.s.input_torque, -0.05, 1e-12);
    /* The desired velocity is clamped to vel_limit (2): 20 turns away gives 0.2 * 2. */
    f32_to(d, 22.25f);
    CHECK(send(&r, SP_ODRIVE_SET_INPUT_POS, 4, d) == odrive_rx_trigger);
    CHECK_CLOSE(control(&r), 0.2 * 2.0, 1e-7);
}

static void test_errors_and_watchdog(void)
{
    rig_t r;
    uint8_t zero = 0u;
    int i;

    rig_init(&r, sp_odrive_v06);
    arm_torque_mode(&r);
    /* Overspeed: beyond 1.2 x vel_limit. */
    meas_set(&r.m, 0.0, 2.5);
    CHECK(same(control(&r), 0.0));
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_IDLE);
    CHECK(r.s.axis_error == SP_ODRIVE06_ERR_VELOCITY_LIMIT);
    CHECK(r.s.procedure_result == SP_ODRIVE_RESULT_DISARMED);
    CHECK(poll(&r, SP_ODRIVE_GET_ERROR, 8) == odrive_rx_request);
    CHECK(u32_at(r.reply.data) == 0x8000u && u32_at(r.reply.data + 4) == 0x8000u);
    /* No re-arming with an active error; Clear_Errors (DLC 1) clears without arming. */
    meas_set(&r.m, 0.0, 0.0);
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, SP_ODRIVE_STATE_CLOSED_LOOP, 0, 4) ==
          odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_state && r.s.bad[sp_odrive_bad_state] == 1u);
    CHECK(send(&r, SP_ODRIVE_CLEAR_ERRORS, 1, &zero) == odrive_rx_accepted);
    CHECK(r.s.axis_error == 0u && r.s.axis_state == SP_ODRIVE_STATE_IDLE);
    arm_torque_mode(&r);

    /* Estop (DLC 0). */
    CHECK(send(&r, SP_ODRIVE_ESTOP, 0, NULL) == odrive_rx_accepted);
    CHECK(r.s.axis_error == SP_ODRIVE06_ERR_ESTOP && r.s.axis_state == SP_ODRIVE_STATE_IDLE);
    CHECK(send(&r, SP_ODRIVE_CLEAR_ERRORS, 0, NULL) == odrive_rx_accepted);

    /* Watchdog 10 ms = 10 steps, counted in closed loop only; any frame feeds it. */
    r.cfg.watchdog_timeout_s = 0.01;
    odrive_init(&r.s, &r.cfg, STEP_S, &r.m);
    for (i = 0; i < 50; ++i) {
        (void)control(&r);
    }
    CHECK(r.s.axis_error == 0u);
    arm_torque_mode(&r);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, 0.1f, 0.0f) == odrive_rx_trigger);
    for (i = 0; i < 10; ++i) {
        CHECK_CLOSE(control(&r), 0.1, 1e-7);
    }
    CHECK(poll(&r, SP_ODRIVE_GET_ENCODER_ESTIMATES, 0) == odrive_rx_request);
    for (i = 0; i < 10; ++i) {
        CHECK_CLOSE(control(&r), 0.1, 1e-7);
    }
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_CLOSED_LOOP);
    CHECK(same(control(&r), 0.0));
    CHECK(r.s.axis_error == SP_ODRIVE06_ERR_WATCHDOG && r.s.watchdog_trips == 1u);
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_IDLE);
}

static void test_polls_and_bad_frames(void)
{
    rig_t r;
    uint8_t d[8] = {0};
    sp_can_frame_t f;

    rig_init(&r, sp_odrive_v06);
    meas_set(&r.m, 3.5, -1.25);
    /* Polls of any DLC. */
    CHECK(poll(&r, SP_ODRIVE_GET_ENCODER_ESTIMATES, 0) == odrive_rx_request);
    CHECK(r.reply.id == 0x69u && r.reply.len == 8u && r.reply.flags == 0u);
    CHECK(same(f32_at(r.reply.data), 3.5) && same(f32_at(r.reply.data + 4), -1.25));
    CHECK(poll(&r, SP_ODRIVE_GET_ENCODER_ESTIMATES, 8) == odrive_rx_request);
    CHECK(poll(&r, SP_ODRIVE_GET_VERSION, 3) == odrive_rx_request);
    CHECK(r.reply.data[0] == 2u && r.reply.data[4] == 0u && r.reply.data[5] == 6u &&
          r.reply.data[6] == 10u);
    CHECK(poll(&r, SP_ODRIVE_GET_BUS_VOLTAGE_CURRENT, 8) == odrive_rx_request);
    CHECK(same(f32_at(r.reply.data), 24.0));
    CHECK(poll(&r, SP_ODRIVE_GET_TEMPERATURE, 8) == odrive_rx_request);

    /* Bad frames by cause. */
    CHECK(send(&r, SP_ODRIVE_GET_ENCODER_ESTIMATES, 8, d) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_length);
    CHECK(send(&r, SP_ODRIVE_SET_INPUT_TORQUE, 2, d) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_length);
    CHECK(poll(&r, SP_ODRIVE_SET_INPUT_TORQUE, 8) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_length);
    CHECK(send(&r, 0x04u, 8, d) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_command);
    /* A data frame on a device-to-host id (the host's own heartbeat) is no poll. */
    CHECK(send(&r, SP_ODRIVE_HEARTBEAT, 8, d) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_length);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_TORQUE, (float)NAN, 0.0f) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_not_finite);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_VEL, 1.0f, (float)INFINITY) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_not_finite);
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, 0u, 1u, 8) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_value);
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, 1u, 5u, 8) == odrive_rx_rejected);
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, 99u, 0u, 4) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_value &&
          r.s.procedure_result == SP_ODRIVE_RESULT_INVALID_STATE);
    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_SET_INPUT_TORQUE);
    f.flags = SP_CAN_FD;
    f.len = 12;
    CHECK(odrive_receive(&r.s, &r.cfg, NODE, &f, &r.m, &r.reply, &r.cause) ==
          odrive_rx_rejected);
    CHECK(r.s.bad[sp_odrive_bad_length] == 5u);
    CHECK(r.s.bad[sp_odrive_bad_command] == 1u);
    CHECK(r.s.bad[sp_odrive_bad_not_finite] == 2u);
    CHECK(r.s.bad[sp_odrive_bad_value] == 3u);
    CHECK(same(r.s.input_torque, 0.0));
}

static void test_position_reboot(void)
{
    rig_t r;
    sp_can_frame_t out[ODRIVE_CYCLIC_MAX];
    uint8_t action;

    rig_init(&r, sp_odrive_v06);
    /* Far from the origin the estimate keeps the resolution of the fraction. */
    r.m.turns[0] = 1000000L;
    r.m.fraction[0] = 0.125;
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), 1000000.125, 0.0);
    CHECK(send_f32(&r, SP_ODRIVE_SET_ABSOLUTE_POSITION, -0.5f, 0.0f) == odrive_rx_accepted);
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), -0.5, 0.0);
    r.m.fraction[0] = 0.375;
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), -0.25, 0.0);
    /* A position whose whole turns do not fit a long is refused (found by fuzzing). */
    CHECK(send_f32(&r, SP_ODRIVE_SET_ABSOLUTE_POSITION, -1.2e37f, 0.0f) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_value);
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), -0.25, 0.0);
    CHECK(odrive_cyclic(&r.s, &r.cfg, NODE, 0u, &r.m, out, ODRIVE_CYCLIC_MAX) == 2u);
    CHECK(same(f32_at(out[1].data), -0.25));

    /* Reboot: back to IDLE, position 0 where the shaft is, parameters as saved. */
    arm_torque_mode(&r);
    CHECK(send_f32(&r, SP_ODRIVE_SET_POS_GAIN, 7.0f, 0.0f) == odrive_rx_accepted);
    action = 0u;
    CHECK(send(&r, SP_ODRIVE_REBOOT, 1, &action) == odrive_rx_accepted);
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_IDLE);
    CHECK(r.s.control_mode == SP_ODRIVE_CONTROL_POSITION);
    CHECK_CLOSE(r.s.params.pos_gain, 20.0, 0.0);
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), 0.0, 0.0);
    CHECK(send_f32(&r, SP_ODRIVE_SET_POS_GAIN, 7.0f, 0.0f) == odrive_rx_accepted);
    action = 1u;
    CHECK(send(&r, SP_ODRIVE_REBOOT, 1, &action) == odrive_rx_accepted);
    action = 0u;
    CHECK(send(&r, SP_ODRIVE_REBOOT, 1, &action) == odrive_rx_accepted);
    CHECK_CLOSE(r.s.params.pos_gain, 7.0, 0.0);
    action = 2u;
    CHECK(send(&r, SP_ODRIVE_REBOOT, 1, &action) == odrive_rx_accepted);
    CHECK_CLOSE(r.s.params.pos_gain, 20.0, 0.0);
    action = 3u;
    CHECK(send(&r, SP_ODRIVE_REBOOT, 1, &action) == odrive_rx_rejected);
}

static void test_version_05(void)
{
    rig_t r;
    sp_can_frame_t out[ODRIVE_CYCLIC_MAX];

    rig_init(&r, sp_odrive_v05);
    CHECK(poll(&r, SP_ODRIVE_GET_VERSION, 0) == odrive_rx_rejected);
    CHECK(r.cause == sp_odrive_bad_command);
    arm_torque_mode(&r);
    meas_set(&r.m, 0.0, 3.0);
    CHECK(same(control(&r), 0.0));
    CHECK(r.s.axis_error == SP_ODRIVE05_ERR_CONTROLLER_FAILED);
    CHECK(poll(&r, SP_ODRIVE_GET_CONTROLLER_ERROR, 0) == odrive_rx_request);
    CHECK(u32_at(r.reply.data) == SP_ODRIVE05_CONTROLLER_OVERSPEED);
    CHECK(odrive_cyclic(&r.s, &r.cfg, NODE, 0u, &r.m, out, ODRIVE_CYCLIC_MAX) == 2u);
    /* 0.5 heartbeat: Controller_Error_Flag bit 56, Trajectory_Done_Flag bit 63. */
    CHECK(u32_at(out[0].data) == 0x200u && out[0].data[4] == 1u);
    CHECK(out[0].data[5] == 0u && out[0].data[6] == 0u && out[0].data[7] == 0x81u);
    CHECK(send(&r, SP_ODRIVE_CLEAR_ERRORS, 0, NULL) == odrive_rx_accepted);
    CHECK(r.s.axis_error == 0u && r.s.controller_error == 0u);
    CHECK(send(&r, SP_ODRIVE_ESTOP, 0, NULL) == odrive_rx_accepted);
    CHECK(r.s.axis_error == SP_ODRIVE05_ERR_ESTOP);
    /* Set_Linear_Count: -4096 counts of 8192 = -0.5 turn. */
    CHECK(send_u32(&r, SP_ODRIVE_SET_LINEAR_COUNT, (uint32_t)0xFFFFF000u, 0u, 4) ==
          odrive_rx_accepted);
    CHECK_CLOSE(odrive_pos_turns(&r.s, &r.m, 0), -0.5, 0.0);
    CHECK(poll(&r, SP_ODRIVE_GET_ENCODER_COUNT, 0) == odrive_rx_request);
    CHECK(u32_at(r.reply.data) == 0xFFFFF000u && u32_at(r.reply.data + 4) == 4096u);
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, 99u, 0u, 4) == odrive_rx_rejected);
    CHECK((r.s.axis_error & SP_ODRIVE05_ERR_INVALID_STATE) != 0u);
}

static void test_load_node_and_check(void)
{
    rig_t r;
    odrive_key_t key;
    sp_can_frame_t out[ODRIVE_CYCLIC_MAX];
    sp_can_frame_t f;

    rig_init(&r, sp_odrive_v06);
    r.cfg.load_node_id = 4;
    CHECK(odrive_check(&r.cfg, NODE, 1, STEP_S, &key) == -1 && key == odrive_key_load_mass);
    CHECK(odrive_check(&r.cfg, NODE, 2, STEP_S, &key) == 0);
    odrive_init(&r.s, &r.cfg, STEP_S, &r.m);
    r.m.turns[1] = 2;
    r.m.fraction[1] = 0.5;
    r.m.vel_turns_s[1] = 0.75;
    CHECK(odrive_cyclic(&r.s, &r.cfg, NODE, 0u, &r.m, out, ODRIVE_CYCLIC_MAX) == 4u);
    CHECK(out[1].id == 0x81u && out[1].data[4] == 1u);
    CHECK(out[3].id == 0x89u && same(f32_at(out[3].data), 2.5) &&
          same(f32_at(out[3].data + 4), 0.75));
    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(4u, SP_ODRIVE_GET_ENCODER_ESTIMATES);
    f.flags = SP_CAN_REMOTE;
    CHECK(odrive_receive(&r.s, &r.cfg, NODE, &f, &r.m, &r.reply, &r.cause) ==
          odrive_rx_request);
    CHECK(r.reply.id == 0x89u && same(f32_at(r.reply.data), 2.5));
    f.id = SP_ODRIVE_ID(4u, SP_ODRIVE_SET_INPUT_TORQUE);
    f.flags = 0u;
    f.len = 4u;
    CHECK(odrive_receive(&r.s, &r.cfg, NODE, &f, &r.m, &r.reply, &r.cause) ==
          odrive_rx_rejected);

    r.cfg.load_node_id = (int)NODE;
    CHECK(odrive_check(&r.cfg, NODE, 2, STEP_S, &key) == -1 &&
          key == odrive_key_load_node_id);
    r.cfg.load_node_id = -1;
    CHECK(odrive_check(&r.cfg, 0x3Fu, 2, STEP_S, &key) == -1 && key == odrive_key_node_id);
    r.cfg.vel_gain = -1.0;
    CHECK(odrive_check(&r.cfg, NODE, 2, STEP_S, &key) == -1 && key == odrive_key_vel_gain);
    r.cfg.vel_gain = 0.1;
    r.cfg.vel_limit_tolerance = 0.5;
    CHECK(odrive_check(&r.cfg, NODE, 2, STEP_S, &key) == -1 &&
          key == odrive_key_vel_limit_tolerance);
}

/* A free mass (inertia J, friction d) under the cascade, stepped exactly under the
 * zero-order hold by the library's plant; its angle is integrated exactly too (the
 * closed form of theta over a step with constant torque). */
static void test_closed_loop_plant(void)
{
    const double inertia = 0.012;
    const double friction = 0.002;
    sp_component_t comp = {0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0};
    sp_chain_t chain;
    sp_plant_t plant;
    sp_real_t coeff[SP_COEFF_LEN(1)];
    sp_real_t x[SP_STATE_LEN(1)];
    sp_real_t u[SP_NU(1)] = {0};
    sp_real_t y[SP_NY(1)];
    double work[SP_WORK_LEN(1)];
    double theta_turns = 0.0;
    double a = exp(-friction / inertia * STEP_S);
    rig_t r;
    int k;

    chain.components = &comp;
    chain.n_masses = 1;
    chain.angles = 0;
    CHECK(sp_plant_init(&plant, &chain, STEP_S, sp_method_zoh, coeff, SP_COEFF_LEN(1), work,
                        SP_WORK_LEN(1), NULL) >= 0);
    sp_state_zero(&plant, x);
    rig_init(&r, sp_odrive_v06);
    r.cfg.vel_limit = 10.0;
    odrive_init(&r.s, &r.cfg, STEP_S, &r.m);
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, SP_ODRIVE_CONTROL_VELOCITY,
                   SP_ODRIVE_INPUT_PASSTHROUGH, 8) == odrive_rx_accepted);
    CHECK(send_u32(&r, SP_ODRIVE_SET_AXIS_STATE, SP_ODRIVE_STATE_CLOSED_LOOP, 0, 4) ==
          odrive_rx_accepted);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_VEL, 1.5f, 0.0f) == odrive_rx_trigger);
    for (k = 0; k < 20000; ++k) {
        double w0 = (double)x[0];
        double t;
        meas_set(&r.m, theta_turns, w0 / (2.0 * 3.14159265358979323846));
        t = control(&r);
        u[0] = (sp_real_t)t;
        sp_step(&plant, x, u, y);
        /* theta over the step: w_inf h + (w0 - w_inf) tau (1 - a), tau = J / d. */
        theta_turns += ((t / friction) * STEP_S + (w0 - t / friction) * (inertia / friction) *
                        (1.0 - a)) / (2.0 * 3.14159265358979323846);
    }
    /* The integrator carries the friction torque: no steady-state error. */
    CHECK_CLOSE(r.m.vel_turns_s[0], 1.5, 1e-4);
    CHECK_CLOSE(r.s.vel_integrator, friction * 1.5 * 2.0 * 3.14159265358979, 1e-4);

    /* Position control settles at its setpoint. */
    CHECK(send_u32(&r, SP_ODRIVE_SET_CONTROLLER_MODE, SP_ODRIVE_CONTROL_POSITION,
                   SP_ODRIVE_INPUT_PASSTHROUGH, 8) == odrive_rx_accepted);
    CHECK(send_f32(&r, SP_ODRIVE_SET_INPUT_POS, (float)(floor(theta_turns) + 3.0), 0.0f) ==
          odrive_rx_trigger);
    for (k = 0; k < 60000; ++k) {
        double w0 = (double)x[0];
        double t;
        meas_set(&r.m, theta_turns, w0 / (2.0 * 3.14159265358979323846));
        t = control(&r);
        u[0] = (sp_real_t)t;
        sp_step(&plant, x, u, y);
        theta_turns += ((t / friction) * STEP_S + (w0 - t / friction) * (inertia / friction) *
                        (1.0 - a)) / (2.0 * 3.14159265358979323846);
    }
    /* Slowly: the integrator first unwinds the friction torque it carried. */
    CHECK_CLOSE(theta_turns, r.s.input_pos, 1e-6);
    CHECK(r.s.axis_state == SP_ODRIVE_STATE_CLOSED_LOOP);
}


/* Through the emulator core (sp_emu_*): configuration errors name their key, a poll is
 * queued as a reply, Set_Input_* is a lockstep trigger, a step sends that step's cyclic
 * frames, rejections map to the generic outcomes. */
static void test_through_emulator(void)
{
    sp_component_t comp[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0}, {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_chain_t chain;
    sp_plant_t plant;
    sp_real_t coeff[SP_COEFF_LEN(2)];
    sp_real_t x[SP_STATE_LEN(2)];
    double work[SP_WORK_LEN(2)];
    sp_emu_config_t cfg;
    sp_emu_t emu;
    sp_emu_key_t key;
    sp_can_frame_t f;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    size_t n;
    long turns;
    long turns2;
    double fraction;
    double fraction2;
    int k;

    chain.components = comp;
    chain.n_masses = 2;
    chain.angles = 1;
    CHECK(sp_plant_init(&plant, &chain, STEP_S, sp_method_zoh, coeff, SP_COEFF_LEN(2), work,
                        SP_WORK_LEN(2), NULL) >= 0);
    sp_emu_config_default(&cfg);
    cfg.profile = sp_profile_odrive;
    cfg.node_id = 63u;
    CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
          key == sp_emu_key_node_id);
    cfg.node_id = NODE;
    cfg.odrive.load_node_id = 4;
    cfg.odrive.vel_limit = -1.0;
    CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
          key == sp_emu_key_vel_limit);
    cfg.odrive.vel_limit = 50.0;
    /* Each node owns the 32 identifiers node << 5 | cmd: a load encoder on the drive's node
     * overlaps all of them, one on the next node none. */
    {
        sp_emu_clash_t clash;
        CHECK(sp_emu_id_clash(&cfg, &plant, &clash) == SP_OK);
        cfg.odrive.load_node_id = (int)NODE + 1;
        CHECK(sp_emu_id_clash(&cfg, &plant, &clash) == SP_OK);
        cfg.odrive.load_node_id = (int)NODE;
        CHECK(sp_emu_id_clash(&cfg, &plant, &clash) == SP_ERR_ARGUMENT);
        CHECK(clash.id == SP_ODRIVE_ID(NODE, 0u) && clash.first == sp_emu_key_node_id &&
              clash.second == sp_emu_key_load_node_id);
        CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
              key == sp_emu_key_load_node_id);
        cfg.odrive.load_node_id = 4;
    }
    CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_OK);

    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_GET_ENCODER_ESTIMATES);
    f.flags = SP_CAN_REMOTE;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_request);
    CHECK(sp_emu_take_replies(&emu, out, SP_EMU_MAX_FRAMES(2)) == 1u && out[0].id == 0x69u);

    n = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(2));
    CHECK(n == 4u && out[0].id == 0x61u && out[1].id == 0x81u && out[2].id == 0x69u &&
          out[3].id == 0x89u);

    memset(&f, 0, sizeof f);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_SET_CONTROLLER_MODE);
    f.len = 8;
    f.data[0] = (uint8_t)SP_ODRIVE_CONTROL_TORQUE;
    f.data[4] = (uint8_t)SP_ODRIVE_INPUT_PASSTHROUGH;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_SET_AXIS_STATE);
    f.len = 4;
    memset(f.data, 0, 8);
    f.data[0] = (uint8_t)SP_ODRIVE_STATE_CLOSED_LOOP;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command);
    f.id = SP_ODRIVE_ID(NODE, SP_ODRIVE_SET_INPUT_TORQUE);
    f32_to(f.data, 0.3f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_trigger);
    CHECK(sp_emu_rx_triggers(&emu, sp_rx_trigger));
    for (k = 1; k < 10; ++k) {
        n = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(2));
        CHECK(n == 0u);
    }
    CHECK_CLOSE(emu.u[SP_U_TORQUE(1)], 0.3, 1e-7);
    /* The estimates of step 10 are the plant's exact angles at that instant. */
    CHECK(sp_plant_angle(&plant, x, 1, &turns, &fraction) == SP_OK);
    CHECK(sp_plant_angle(&plant, x, 2, &turns2, &fraction2) == SP_OK);
    n = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(2));
    CHECK(n == 2u && out[0].id == 0x69u && out[1].id == 0x89u);
    CHECK(same(f32_at(out[0].data), (double)(float)((double)turns + fraction)));
    CHECK(same(f32_at(out[1].data), (double)(float)((double)turns2 + fraction2)));
    /* Nine steps of 0.3 N m on the motor: it turns forward. */
    CHECK(f32_at(out[0].data + 4) > 0.0 && f32_at(out[0].data) > 0.0);

    f.len = 2;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length);
    f.len = 4;
    f32_to(f.data, (float)NAN);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_not_finite);
    f.id = SP_ODRIVE_ID(NODE, 0x04u);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_bad_command);
    f.id = SP_ODRIVE_ID(NODE + 10u, SP_ODRIVE_SET_INPUT_TORQUE);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_unknown_id);
    CHECK(emu.counts.rx[sp_rx_wrong_length] == 1u && emu.counts.rx[sp_rx_bad_command] == 1u);
}

int main(void)
{
    test_identifiers_and_boot();
    test_torque_path();
    test_velocity_and_position_cascade();
    test_errors_and_watchdog();
    test_polls_and_bad_frames();
    test_position_reboot();
    test_version_05();
    test_load_node_and_check();
    test_closed_loop_plant();
    test_through_emulator();
    return check_report("test_odrive");
}
