/* libFuzzer harness: the ODrive CANSimple command decoder and controller (odrive_core.h).
 *
 * The input is a script of records: byte 0 picks the operation (low two bits: 0 a frame
 * to the axis node, 1 a frame to any identifier, 2 a step of the controller, 3 a new
 * measurement), the following bytes are its operands (frame: 2 identifier bytes, a flags
 * byte, a length byte and 8 data bytes; measurement: 4 bytes of turns, 8 of fraction and
 * velocity as float32). After every operation the harness checks what must hold for any
 * input: the axis is IDLE or in closed loop, the torque is finite and within
 * current_lim x torque_constant, a rejection changed no setpoint, a poll's answer is a
 * DLC-8 data frame on the polled identifier, and IDLE means zero torque.
 *
 * Seed corpus: tests/fuzz/corpus/odrive_decoder/. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "odrive_core.h"

#define NODE 5u
#define STEP_S 1.0e-3

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static float f32(const uint8_t *p)
{
    float v;
    memcpy(&v, p, sizeof v);
    return v;
}

static int in_limit(double t, double lim)
{
    return isfinite(t) && fabs(t) <= lim * (1.0 + 1e-12);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sp_odrive_config_t cfg;
    sp_odrive_t s;
    odrive_meas_t m;
    odrive_key_t key;
    size_t at = 0;
    uint32_t k = 0;

    sp_odrive_config_default(&cfg);
    memset(&m, 0, sizeof m);
    if (size > 0 && (data[0] & 0x80u) != 0u) {
        cfg.version = sp_odrive_v05;
    }
    cfg.watchdog_timeout_s = 0.005;
    cfg.load_node_id = 9;
    FUZZ_REQUIRE(odrive_check(&cfg, NODE, 2, STEP_S, &key) == 0, "the harness's configuration");
    odrive_init(&s, &cfg, STEP_S, &m);

    while (at < size) {
        unsigned op = data[at++] & 3u;
        if (op <= 1u) {
            sp_can_frame_t f;
            sp_can_frame_t reply;
            sp_odrive_bad_t cause;
            sp_odrive_t before = s;
            odrive_rx_t r;
            if (size - at < 12u) {
                break;
            }
            memset(&f, 0, sizeof f);
            f.id = (uint32_t)data[at] | ((uint32_t)data[at + 1] << 8);
            f.id = op == 0u ? SP_ODRIVE_ID(NODE, f.id & 0x1Fu) : (f.id & 0x7FFu);
            f.flags = (uint8_t)(data[at + 2] & (SP_CAN_REMOTE | SP_CAN_FD | SP_CAN_EXTENDED));
            f.len = (uint8_t)(data[at + 3] % 13u);
            memcpy(f.data, data + at + 4, 8);
            at += 12u;
            r = odrive_receive(&s, &cfg, NODE, &f, &m, &reply, &cause);
            FUZZ_REQUIRE(r != odrive_rx_request ||
                             (reply.id == f.id && reply.len == 8u && reply.flags == 0u),
                         "a poll is answered by a DLC-8 data frame on its identifier");
            FUZZ_REQUIRE(r != odrive_rx_rejected ||
                             (memcmp(&before.params, &s.params, sizeof s.params) == 0 &&
                              memcmp(&before.input_pos, &s.input_pos, sizeof s.input_pos) == 0 &&
                              memcmp(&before.input_torque, &s.input_torque,
                                     sizeof s.input_torque) == 0),
                         "a rejected frame changes no parameter or setpoint");
            FUZZ_REQUIRE(r != odrive_rx_foreign || memcmp(&before, &s, sizeof s) == 0,
                         "another node's frame changes nothing");
        } else if (op == 2u) {
            sp_can_frame_t out[ODRIVE_CYCLIC_MAX];
            double t = odrive_control(&s, &cfg, STEP_S, &m);
            double lim = s.params.current_lim * cfg.torque_constant;
            FUZZ_REQUIRE(in_limit(t, lim), "the torque is finite and within the current limit");
            FUZZ_REQUIRE(odrive_cyclic(&s, &cfg, NODE, k++, &m, out, ODRIVE_CYCLIC_MAX) <=
                             ODRIVE_CYCLIC_MAX,
                         "at most ODRIVE_CYCLIC_MAX cyclic frames");
        } else {
            int32_t turns;
            if (size - at < 12u) {
                break;
            }
            memcpy(&turns, data + at, sizeof turns);
            m.turns[0] = (long)(turns / 4);
            m.fraction[0] = (double)(f32(data + at + 4));
            m.vel_turns_s[0] = (double)(f32(data + at + 8));
            if (!isfinite(m.fraction[0]) || fabs(m.fraction[0]) >= 1.0) {
                m.fraction[0] = 0.0;
            }
            if (!isfinite(m.vel_turns_s[0])) {
                m.vel_turns_s[0] = 0.0;
            }
            at += 12u;
        }
        FUZZ_REQUIRE(s.axis_state == SP_ODRIVE_STATE_IDLE ||
                         s.axis_state == SP_ODRIVE_STATE_CLOSED_LOOP,
                     "the axis is IDLE or in closed loop");
        FUZZ_REQUIRE(s.axis_state != SP_ODRIVE_STATE_IDLE ||
                         (!(s.torque_nm > 0.0) && !(s.torque_nm < 0.0)),
                     "no torque in IDLE");
    }
    return 0;
}
