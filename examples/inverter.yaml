# A three-mass drive train behind an inverter's own DBC (examples/inverter.dbc): the
# vehicle control unit sends torque requests in VCU_InvCmd (Motorola, 0.01 N m per bit,
# an alive counter and a CRC-8), the emulator answers in the inverter's messages with
# speeds in rpm, moments in N m and the rotor angle in degrees, at the DBC's
# GenMsgCycleTime. `sixpole-emu check examples/inverter.yaml` prints the mapping;
# README.md ("Bring your own DBC") explains the keys.
step: 0.001            # s
masses:
  - name: motor
    inertia: 0.012     # kg m^2
    friction: 0.002    # N m s/rad
  - name: coupling
    inertia: 0.004
    stiffness: 1200.0  # N m/rad
    damping: 0.2       # N m s/rad
  - name: load
    inertia: 0.05
    stiffness: 600.0
    damping: 0.1
    friction: 0.02
can:
  profile: dbc
  interface: vcan0
  dbc: inverter.dbc              # relative to this file
  inputs:                        # signals the emulator receives
    TorqueRequest: {to: tau_1}   # the DBC's unit (Nm) converts to N m
    LoadTorque: {to: tau_3, scale: -1.0}   # the DBC counts the load's torque as braking
  outputs:                       # signals the emulator sends, at the message's period
    MotorSpeed: {from: w_1}      # the DBC's rpm
    ShaftTorque: {from: M_2}
    RotorAngle: {from: theta_1, unit: deg}
    LoadSpeed: {from: w_3}
    CouplingTorque: {from: Mc_3}
    CouplingSpeed: {from: w_2}   # INV_Diag, multiplexer value 1
    ElasticTorque2: {from: Mc_2} # INV_Diag, multiplexer value 1
    ElasticTorque3: {from: M_3}  # INV_Diag, multiplexer value 2
  counters:
    VCU_InvCmd: {signal: AliveCounter}   # refused when repeated or going backwards
    INV_Status2: {signal: StatusCounter} # the emulator counts up
  checksums:
    VCU_InvCmd: {signal: Crc, kind: crc8_sae_j1850}  # over the message's other bytes
    INV_Status2: {signal: StatusCrc}
  trigger: VCU_InvCmd            # lockstep: each frame runs output_every steps
  expect:                        # what the plant reaches, checked against the signals
    w: 300.0                     # rad/s (2865 rpm)
    M: 150.0                     # N m
    Mc: 150.0
    theta: 10000.0               # rad
  watchdog_timeout: 0.1          # s without a VCU_InvCmd before the motor torque drops
  watchdog_torque: 0.0
