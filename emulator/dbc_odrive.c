/* DBC writer of the ODrive CANSimple profile: the messages the virtual axis speaks, for
 * its configured node (and the load encoder's), with the message, signal and value names
 * of the DBC that ODrive publishes for that firmware version, so frames decode the same
 * with either (tests/system/test_odrive_dbc.py checks it against odrive-can's copies). */
#include <stdio.h>
#include <string.h>

#include "dbc.h"
#include "sixpole/odrive.h"

typedef enum { sig_u, sig_s, sig_f } sig_kind_t;

typedef enum {
    val_none = 0,
    val_axis_error,
    val_axis_state,
    val_procedure_result,
    val_control_mode,
    val_input_mode,
    val_action,
    val_none_only,
    val_controller_error
} val_table_t;

typedef struct {
    const char *name;
    int start;
    int bits;
    sig_kind_t kind;
    double factor;
    const char *unit;
    val_table_t values;
} sig_t_;

#define MAX_SIGNALS 8

typedef struct {
    unsigned cmd;
    const char *name;
    int len;
    int from_host;
    int load_node;   /* also spoken by the load encoder's node */
    sig_t_ sig[MAX_SIGNALS];
} msg_t;

#define U(name, start, bits) {name, start, bits, sig_u, 1.0, "", val_none}
#define UV(name, start, bits, v) {name, start, bits, sig_u, 1.0, "", v}
#define F(name, start, unit) {name, start, 32, sig_f, 1.0, unit, val_none}
#define END {NULL, 0, 0, sig_u, 0.0, NULL, val_none}

/* Messages that 0.5 and 0.6 lay out alike, in identifier order. */
#define MSG_ESTOP {0x02, "Estop", 0, 1, 0, {END}}
#define MSG_SET_AXIS_STATE \
    {0x07, "Set_Axis_State", 8, 1, 0, {UV("Axis_Requested_State", 0, 32, val_axis_state), END}}
#define MSG_ENCODER_ESTIMATES \
    {0x09, "Get_Encoder_Estimates", 8, 0, 1, \
     {F("Pos_Estimate", 0, "rev"), F("Vel_Estimate", 32, "rev/s"), END}}
/* 0x0B..0x14: controller mode, inputs, limits, trajectory and Get_Iq. */
#define MSGS_CONTROL \
    {0x0B, "Set_Controller_Mode", 8, 1, 0, \
     {UV("Control_Mode", 0, 32, val_control_mode), UV("Input_Mode", 32, 32, val_input_mode), \
      END}}, \
    {0x0C, "Set_Input_Pos", 8, 1, 0, \
     {F("Input_Pos", 0, "rev"), {"Vel_FF", 32, 16, sig_s, 0.001, "rev/s", val_none}, \
      {"Torque_FF", 48, 16, sig_s, 0.001, "Nm", val_none}, END}}, \
    {0x0D, "Set_Input_Vel", 8, 1, 0, \
     {F("Input_Vel", 0, "rev/s"), F("Input_Torque_FF", 32, "Nm"), END}}, \
    {0x0E, "Set_Input_Torque", 8, 1, 0, {F("Input_Torque", 0, "Nm"), END}}, \
    {0x0F, "Set_Limits", 8, 1, 0, \
     {F("Velocity_Limit", 0, "rev/s"), F("Current_Limit", 32, "A"), END}}, \
    {0x11, "Set_Traj_Vel_Limit", 8, 1, 0, {F("Traj_Vel_Limit", 0, "rev/s"), END}}, \
    {0x12, "Set_Traj_Accel_Limits", 8, 1, 0, \
     {F("Traj_Accel_Limit", 0, "rev/s^2"), F("Traj_Decel_Limit", 32, "rev/s^2"), END}}, \
    {0x13, "Set_Traj_Inertia", 8, 1, 0, {F("Traj_Inertia", 0, "Nm/(rev/s^2)"), END}}, \
    {0x14, "Get_Iq", 8, 0, 0, {F("Iq_Setpoint", 0, "A"), F("Iq_Measured", 32, "A"), END}}
#define MSG_BUS_VOLTAGE_CURRENT \
    {0x17, "Get_Bus_Voltage_Current", 8, 0, 0, \
     {F("Bus_Voltage", 0, "V"), F("Bus_Current", 32, "A"), END}}
#define MSGS_GAINS \
    {0x1A, "Set_Pos_Gain", 8, 1, 0, {F("Pos_Gain", 0, "(rev/s)/rev"), END}}, \
    {0x1B, "Set_Vel_Gains", 8, 1, 0, \
     {F("Vel_Gain", 0, "Nm/(rev/s)"), F("Vel_Integrator_Gain", 32, "Nm/rev"), END}}

static const msg_t msgs06[] = {
    {0x00, "Get_Version", 8, 0, 0,
     {U("Protocol_Version", 0, 8), U("Hw_Version_Major", 8, 8), U("Hw_Version_Minor", 16, 8),
      U("Hw_Version_Variant", 24, 8), U("Fw_Version_Major", 32, 8),
      U("Fw_Version_Minor", 40, 8), U("Fw_Version_Revision", 48, 8),
      U("Fw_Version_Unreleased", 56, 8)}},
    {0x01, "Heartbeat", 8, 0, 1,
     {UV("Axis_Error", 0, 32, val_axis_error), UV("Axis_State", 32, 8, val_axis_state),
      UV("Procedure_Result", 40, 8, val_procedure_result), U("Trajectory_Done_Flag", 48, 1),
      END}},
    MSG_ESTOP,
    {0x03, "Get_Error", 8, 0, 0,
     {UV("Active_Errors", 0, 32, val_axis_error), UV("Disarm_Reason", 32, 32, val_axis_error),
      END}},
    MSG_SET_AXIS_STATE,
    MSG_ENCODER_ESTIMATES,
    MSGS_CONTROL,
    {0x15, "Get_Temperature", 8, 0, 0,
     {F("FET_Temperature", 0, "deg C"), F("Motor_Temperature", 32, "deg C"), END}},
    {0x16, "Reboot", 1, 1, 0, {UV("Action", 0, 8, val_action), END}},
    MSG_BUS_VOLTAGE_CURRENT,
    {0x18, "Clear_Errors", 1, 1, 0, {U("Identify", 0, 8), END}},
    {0x19, "Set_Absolute_Position", 8, 1, 1, {F("Position", 0, "rev"), END}},
    MSGS_GAINS,
    {0x1C, "Get_Torques", 8, 0, 0,
     {F("Torque_Target", 0, "Nm"), F("Torque_Estimate", 32, "Nm"), END}},
    {0x1D, "Get_Powers", 8, 0, 0,
     {F("Electrical_Power", 0, "W"), F("Mechanical_Power", 32, "W"), END}},
};

static const msg_t msgs05[] = {
    {0x01, "Heartbeat", 8, 0, 1,
     {UV("Axis_Error", 0, 32, val_axis_error), UV("Axis_State", 32, 8, val_axis_state),
      U("Motor_Error_Flag", 40, 1), U("Encoder_Error_Flag", 48, 1),
      U("Controller_Error_Flag", 56, 1), U("Trajectory_Done_Flag", 63, 1), END}},
    MSG_ESTOP,
    {0x03, "Get_Motor_Error", 8, 0, 0, {UV("Motor_Error", 0, 32, val_none_only), END}},
    {0x04, "Get_Encoder_Error", 8, 0, 0, {UV("Encoder_Error", 0, 32, val_none_only), END}},
    {0x05, "Get_Sensorless_Error", 8, 0, 0, {UV("Sensorless_Error", 0, 32, val_none_only), END}},
    MSG_SET_AXIS_STATE,
    MSG_ENCODER_ESTIMATES,
    {0x0A, "Get_Encoder_Count", 8, 0, 0, {U("Shadow_Count", 0, 32), U("Count_in_CPR", 32, 32),
                                          END}},
    MSGS_CONTROL,
    {0x15, "Get_Sensorless_Estimates", 8, 0, 0,
     {F("Sensorless_Pos_Estimate", 0, "rev"), F("Sensorless_Vel_Estimate", 32, "rev/s"),
      END}},
    {0x16, "Reboot", 0, 1, 0, {END}},
    MSG_BUS_VOLTAGE_CURRENT,
    {0x18, "Clear_Errors", 0, 1, 0, {END}},
    {0x19, "Set_Linear_Count", 8, 1, 0,
     {{"Position", 0, 32, sig_s, 1.0, "counts", val_none}, END}},
    MSGS_GAINS,
    {0x1C, "Get_ADC_Voltage", 8, 0, 0, {F("ADC_Voltage", 0, "V"), END}},
    {0x1D, "Get_Controller_Error", 8, 0, 0,
     {UV("Controller_Error", 0, 32, val_controller_error), END}},
};

typedef struct {
    unsigned long value;
    const char *name;
} choice_t;

static const choice_t axis_error06[] = {
    {0x0, "NONE"}, {0x1, "INITIALIZING"}, {0x2, "SYSTEM_LEVEL"}, {0x4, "TIMING_ERROR"},
    {0x8, "MISSING_ESTIMATE"}, {0x10, "BAD_CONFIG"}, {0x20, "DRV_FAULT"},
    {0x40, "MISSING_INPUT"}, {0x100, "DC_BUS_OVER_VOLTAGE"}, {0x200, "DC_BUS_UNDER_VOLTAGE"},
    {0x400, "DC_BUS_OVER_CURRENT"}, {0x800, "DC_BUS_OVER_REGEN_CURRENT"},
    {0x1000, "CURRENT_LIMIT_VIOLATION"}, {0x2000, "MOTOR_OVER_TEMP"},
    {0x4000, "INVERTER_OVER_TEMP"}, {0x8000, "VELOCITY_LIMIT_VIOLATION"},
    {0x10000, "POSITION_LIMIT_VIOLATION"}, {0x1000000, "WATCHDOG_TIMER_EXPIRED"},
    {0x2000000, "ESTOP_REQUESTED"}, {0x4000000, "SPINOUT_DETECTED"},
    {0x8000000, "BRAKE_RESISTOR_DISARMED"}, {0x10000000, "THERMISTOR_DISCONNECTED"},
    {0x40000000, "CALIBRATION_ERROR"}, {0, NULL}};

static const choice_t axis_error05[] = {
    {0x0, "NONE"}, {0x1, "INVALID_STATE"}, {0x40, "MOTOR_FAILED"},
    {0x80, "SENSORLESS_ESTIMATOR_FAILED"}, {0x100, "ENCODER_FAILED"},
    {0x200, "CONTROLLER_FAILED"}, {0x800, "WATCHDOG_TIMER_EXPIRED"},
    {0x1000, "MIN_ENDSTOP_PRESSED"}, {0x2000, "MAX_ENDSTOP_PRESSED"},
    {0x4000, "ESTOP_REQUESTED"}, {0x20000, "HOMING_WITHOUT_ENDSTOP"}, {0x40000, "OVER_TEMP"},
    {0x80000, "UNKNOWN_POSITION"}, {0, NULL}};

/* 0.6 adds ANTICOGGING_CALIBRATION (14) and names 5; 0.5 has neither. */
static const choice_t axis_state[] = {
    {0, "UNDEFINED"}, {1, "IDLE"}, {2, "STARTUP_SEQUENCE"}, {3, "FULL_CALIBRATION_SEQUENCE"},
    {4, "MOTOR_CALIBRATION"}, {6, "ENCODER_INDEX_SEARCH"}, {7, "ENCODER_OFFSET_CALIBRATION"},
    {8, "CLOSED_LOOP_CONTROL"}, {9, "LOCKIN_SPIN"}, {10, "ENCODER_DIR_FIND"}, {11, "HOMING"},
    {12, "ENCODER_HALL_POLARITY_CALIBRATION"}, {13, "ENCODER_HALL_PHASE_CALIBRATION"},
    {14, "ANTICOGGING_CALIBRATION"}, {5, "SENSORLESS_CONTROL"}, {0, NULL}};
static const choice_t axis_state05[] = {
    {0, "UNDEFINED"}, {1, "IDLE"}, {2, "STARTUP_SEQUENCE"}, {3, "FULL_CALIBRATION_SEQUENCE"},
    {4, "MOTOR_CALIBRATION"}, {6, "ENCODER_INDEX_SEARCH"}, {7, "ENCODER_OFFSET_CALIBRATION"},
    {8, "CLOSED_LOOP_CONTROL"}, {9, "LOCKIN_SPIN"}, {10, "ENCODER_DIR_FIND"}, {11, "HOMING"},
    {12, "ENCODER_HALL_POLARITY_CALIBRATION"}, {13, "ENCODER_HALL_PHASE_CALIBRATION"},
    {0, NULL}};

static const choice_t procedure_result[] = {
    {0, "SUCCESS"}, {1, "BUSY"}, {2, "CANCELLED"}, {3, "DISARMED"}, {4, "NO_RESPONSE"},
    {5, "POLE_PAIR_CPR_MISMATCH"}, {6, "PHASE_RESISTANCE_OUT_OF_RANGE"},
    {7, "PHASE_INDUCTANCE_OUT_OF_RANGE"}, {8, "UNBALANCED_PHASES"}, {9, "INVALID_MOTOR_TYPE"},
    {10, "ILLEGAL_HALL_STATE"}, {11, "TIMEOUT"}, {12, "HOMING_WITHOUT_ENDSTOP"},
    {13, "INVALID_STATE"}, {14, "NOT_CALIBRATED"}, {15, "NOT_CONVERGING"}, {0, NULL}};

static const choice_t control_mode[] = {{0, "VOLTAGE_CONTROL"}, {1, "TORQUE_CONTROL"},
                                        {2, "VELOCITY_CONTROL"}, {3, "POSITION_CONTROL"},
                                        {0, NULL}};

static const choice_t input_mode[] = {
    {0, "INACTIVE"}, {1, "PASSTHROUGH"}, {2, "VEL_RAMP"}, {3, "POS_FILTER"},
    {4, "MIX_CHANNELS"}, {5, "TRAP_TRAJ"}, {6, "TORQUE_RAMP"}, {7, "MIRROR"}, {8, "TUNING"},
    {0, NULL}};

static const choice_t action[] = {{0, "reboot"}, {1, "save_configuration"},
                                  {2, "erase_configuration"}, {3, "enter_dfu_mode"},
                                  {0, NULL}};

/* Motor, encoder and sensorless estimator of a virtual axis never fail. */
static const choice_t none_only[] = {{0, "NONE"}, {0, NULL}};

static const choice_t controller_error05[] = {
    {0x0, "NONE"}, {0x1, "OVERSPEED"}, {0x2, "INVALID_INPUT_MODE"}, {0x4, "UNSTABLE_GAIN"},
    {0x8, "INVALID_MIRROR_AXIS"}, {0x10, "INVALID_LOAD_ENCODER"}, {0x20, "INVALID_ESTIMATE"},
    {0x40, "INVALID_CIRCULAR_RANGE"}, {0x80, "SPINOUT_DETECTED"}, {0, NULL}};

static const choice_t *choices(val_table_t t, sp_odrive_version_t version)
{
    switch (t) {
    case val_none: return NULL;
    case val_axis_error: return version == sp_odrive_v05 ? axis_error05 : axis_error06;
    case val_axis_state: return version == sp_odrive_v05 ? axis_state05 : axis_state;
    case val_procedure_result: return procedure_result;
    case val_control_mode: return control_mode;
    case val_input_mode: return input_mode;
    case val_action: return action;
    case val_none_only: return none_only;
    case val_controller_error: return controller_error05;
    }
    return NULL;
}

/* Does the node speak message m? The load encoder's node speaks only its own few. */
static int spoken(const msg_t *m, int load)
{
    return !load || m->load_node;
}

static void write_node(FILE *out, const msg_t *table, size_t count, unsigned node, int load)
{
    for (size_t i = 0; i < count; ++i) {
        const msg_t *m = &table[i];
        if (!spoken(m, load)) {
            continue;
        }
        fprintf(out, "\nBO_ %lu Axis%u_%s: %d %s\n",
                (unsigned long)SP_ODRIVE_ID(node, m->cmd), node, m->name, m->len,
                m->from_host ? "Master" : "ODrive");
        for (int j = 0; j < MAX_SIGNALS && m->sig[j].name != NULL; ++j) {
            const sig_t_ *s = &m->sig[j];
            if (s->kind == sig_f) {
                fprintf(out, " SG_ %s : %d|32@1+ (1,0) [0|0] \"%s\" %s\n", s->name, s->start,
                        s->unit, m->from_host ? "ODrive" : "Master");
            } else {
                fprintf(out, " SG_ %s : %d|%d@1%c (%g,0) [0|0] \"%s\" %s\n", s->name, s->start,
                        s->bits, s->kind == sig_s ? '-' : '+', s->factor, s->unit,
                        m->from_host ? "ODrive" : "Master");
            }
        }
    }
}

static void write_attrs(FILE *out, const msg_t *table, size_t count, unsigned node, int load,
                        const sp_odrive_config_t *od, sp_odrive_version_t version)
{
    for (size_t i = 0; i < count; ++i) {
        const msg_t *m = &table[i];
        const unsigned long id = (unsigned long)SP_ODRIVE_ID(node, m->cmd);
        if (!spoken(m, load)) {
            continue;
        }
        if (m->cmd == SP_ODRIVE_HEARTBEAT && od->heartbeat_period_s > 0.0) {
            fprintf(out, "BA_ \"GenMsgCycleTime\" BO_ %lu %.0f;\n", id,
                    od->heartbeat_period_s * 1000.0);
        }
        if (m->cmd == SP_ODRIVE_GET_ENCODER_ESTIMATES && od->encoder_period_s > 0.0) {
            fprintf(out, "BA_ \"GenMsgCycleTime\" BO_ %lu %.0f;\n", id,
                    od->encoder_period_s * 1000.0);
        }
    }
    for (size_t i = 0; i < count; ++i) {
        const msg_t *m = &table[i];
        if (!spoken(m, load)) {
            continue;
        }
        for (int j = 0; j < MAX_SIGNALS && m->sig[j].name != NULL; ++j) {
            const choice_t *c = choices(m->sig[j].values, version);
            if (c == NULL) {
                continue;
            }
            fprintf(out, "VAL_ %lu %s", (unsigned long)SP_ODRIVE_ID(node, m->cmd),
                    m->sig[j].name);
            for (; c->name != NULL; ++c) {
                fprintf(out, " %lu \"%s\"", c->value, c->name);
            }
            fprintf(out, " ;\n");
        }
    }
    for (size_t i = 0; i < count; ++i) {
        const msg_t *m = &table[i];
        if (!spoken(m, load)) {
            continue;
        }
        for (int j = 0; j < MAX_SIGNALS && m->sig[j].name != NULL; ++j) {
            if (m->sig[j].kind == sig_f) {
                fprintf(out, "SIG_VALTYPE_ %lu %s : 1;\n",
                        (unsigned long)SP_ODRIVE_ID(node, m->cmd), m->sig[j].name);
            }
        }
    }
}

int emu_dbc_write_odrive(FILE *out, const sp_odrive_config_t *od, unsigned node_id,
                         const char *path)
{
    const int v05 = od->version == sp_odrive_v05;
    const msg_t *table = v05 ? msgs05 : msgs06;
    const size_t count = v05 ? sizeof msgs05 / sizeof msgs05[0] : sizeof msgs06 / sizeof msgs06[0];
    const int load = od->load_node_id >= 0;
    const unsigned load_node = load ? (unsigned)od->load_node_id : 0u;

    fprintf(out,
            "VERSION \"sixpole-emu odrive profile\"\n\n"
            "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\tSIG_VALTYPE_\n\n"
            "BS_:\n\n"
            "BU_: Master ODrive\n");
    write_node(out, table, count, node_id, 0);
    if (load) {
        write_node(out, table, count, load_node, 1);
    }
    fprintf(out, "\nCM_ \"sixpole-emu ODrive CANSimple profile (firmware %s) for %s: axis node "
                 "%u",
            v05 ? "0.5" : "0.6", path, node_id);
    if (load) {
        fprintf(out, ", load encoder node %u", load_node);
    }
    fprintf(out, ". See lib/src/emu/PROTOCOL.md.\";\n");
    fprintf(out, "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
                 "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n");
    write_attrs(out, table, count, node_id, 0, od, od->version);
    if (load) {
        write_attrs(out, table, count, load_node, 1, od, od->version);
    }
    return ferror(out) ? -1 : 0;
}
