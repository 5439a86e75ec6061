/* The ODrive CANSimple profile without the emulator around it: the axis state machine,
 * the command decoder, ODrive's controller cascade and the frames the axis sends. The
 * profile's emu_odrive_* functions hand it the plant's measurements; the unit tests
 * (tests/can/test_odrive.c) and the fuzz harness call it directly. */
#ifndef SIXPOLE_ODRIVE_CORE_H
#define SIXPOLE_ODRIVE_CORE_H

#include <stddef.h>

#include "sixpole/emu.h"
#include "sixpole/odrive.h"

#include "emu_frame.h"

/* Endpoints: 0 the motor (mass 1, node_id), 1 the load encoder (load_node_id). */
#define ODRIVE_MOTOR 0
#define ODRIVE_LOAD 1

/* What the axis measures at the current instant: the angle (whole turns plus a fraction,
 * as sp_plant_angle gives it) and the speed of each endpoint. */
typedef struct {
    long turns[2];
    double fraction[2];
    double vel_turns_s[2];
} odrive_meas_t;

/* Outcome of a frame for the profile. */
typedef enum {
    odrive_rx_foreign = 0,  /* not addressed to either node */
    odrive_rx_accepted,     /* a command that is not a setpoint */
    odrive_rx_trigger,      /* an accepted Set_Input_* (lockstep runs K steps) */
    odrive_rx_request,      /* a poll, answered in *reply */
    odrive_rx_rejected      /* counted in s->bad[*cause] */
} odrive_rx_t;

/* Which sp_odrive_config_t member odrive_check found at fault. */
typedef enum {
    odrive_key_none = 0,
    odrive_key_node_id,
    odrive_key_version,
    odrive_key_load_node_id,
    odrive_key_load_mass,
    odrive_key_heartbeat_period,
    odrive_key_encoder_period,
    odrive_key_watchdog_timeout,
    odrive_key_control_mode,
    odrive_key_input_mode,
    odrive_key_pos_gain,
    odrive_key_vel_gain,
    odrive_key_vel_integrator_gain,
    odrive_key_vel_integrator_limit,
    odrive_key_vel_limit,
    odrive_key_vel_limit_tolerance,
    odrive_key_current_lim,
    odrive_key_torque_constant,
    odrive_key_torque_lim,
    odrive_key_bus_voltage,
    odrive_key_encoder_cpr
} odrive_key_t;

/* The configuration key's name as written in the `can:` section. */
const char *odrive_key_name(odrive_key_t key);

/* Checks a configuration for an n-mass plant stepped at step_s. Returns 0 or -1 with
 * *key naming the member. */
int odrive_check(const sp_odrive_config_t *c, unsigned node_id, int n_masses, double step_s,
                 odrive_key_t *key);

/* Power-on: IDLE, no errors, parameters from c, position estimates 0 at the angles of m.
 * The rejection counters are kept (they count since init); odrive_init clears them. */
void odrive_reset(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                  const odrive_meas_t *m);
void odrive_init(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                 const odrive_meas_t *m);

/* Decodes one frame. A poll writes its answer to *reply and returns odrive_rx_request; a
 * rejection counts s->bad[*cause] and changes nothing else. Any frame to the motor node
 * feeds the watchdog, as ODrive's does. */
odrive_rx_t odrive_receive(sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node_id,
                           const sp_can_frame_t *f, const odrive_meas_t *m,
                           sp_can_frame_t *reply, sp_odrive_bad_t *cause);

/* One controller update at the start of a step: watchdog, overspeed check, ODrive's
 * cascade. Sets and returns s->torque_nm, the motor torque to hold over the step. */
double odrive_control(sp_odrive_t *s, const sp_odrive_config_t *c, double step_s,
                      const odrive_meas_t *m);

/* The cyclic frames of step k (Heartbeat, then the encoder estimates of the motor and of
 * the load node), on steps that are multiples of their periods. At most 4 frames. */
#define ODRIVE_CYCLIC_MAX 4
size_t odrive_cyclic(sp_odrive_t *s, const sp_odrive_config_t *c, unsigned node_id,
                     uint32_t k, const odrive_meas_t *m, sp_can_frame_t *out, size_t out_len);

/* The position estimate of an endpoint in turns. */
double odrive_pos_turns(const sp_odrive_t *s, const odrive_meas_t *m, int endpoint);

#endif
