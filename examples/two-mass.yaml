# The default plant, and the one file the tools, the emulator, the firmware example, the
# benchmarks and the tests take it from: a motor driving a load through an elastic shaft
# (torsional resonance sqrt(c (1/I1 + 1/I2)) = 315 rad/s = 50 Hz), stepped at 1 kHz.
# The `can:` section is the emulator's (every output sent every step); the other readers
# leave it alone. lib/src/emu/PROTOCOL.md lists its keys; all are optional.
step: 0.001            # s
masses:
  - name: motor
    inertia: 0.012     # kg m^2
    friction: 0.002    # d, N m s/rad
  - name: load
    inertia: 0.030
    stiffness: 850.0   # c of the shaft joining this mass to the previous one, N m/rad
    damping: 0.35      # b of that shaft, N m s/rad
    friction: 0.01
can:
  interface: vcan0
  base_id: 0x100       # commands at 0x100.., outputs at 0x180.., STATUS at 0x1FF
  extended: false
  fd: false
  output_every: 1
  send_speed: true
  send_elastic: true
  send_shaft: true
  speed_factor: 1.0e-4     # rad/s per bit
  moment_factor: 1.0e-4    # N m per bit
  torque_limit: 20.0       # N m; larger commands are rejected
  watchdog_timeout: 0.1    # s
  watchdog_torque: 0.0     # N m
  tx_full: drop
