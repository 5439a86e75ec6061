# The default two-mass plant (examples/two-mass.yaml) with a gear-mesh gap on the shaft and
# a little Coulomb friction on the load: the plant of the backlash demo
# (python -m sixpole_hil.backlash_demo, tests/hil/test_backlash_demo.py). The PI speed
# controller that closes the loop on the load's speed settles on two-mass.yaml and
# limit-cycles on this one: inside the gap the shaft carries no moment, the integrator winds
# up while the motor crosses it, and the load is kicked back and forth from flank to flank.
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
    backlash: 0.02     # total gap of the shaft, rad (+-0.01 rad of free play)
    coulomb: 0.05      # sliding friction of the load, N m
can:
  interface: vcan0
  base_id: 0x100       # commands at 0x100.., outputs at 0x180.., STATUS at 0x1FF
  extended: false
  fd: false
  output_every: 1
  send_speed: true
  send_elastic: true
  send_shaft: true
  send_angle: true         # the twist theta_1 - theta_2 shows when the shaft is in the gap
  speed_factor: 1.0e-4     # rad/s per bit
  moment_factor: 1.0e-4    # N m per bit
  angle_factor: 1.0e-6     # rad per bit (+-2147 rad: a 2 s run at 20 rad/s turns 40 rad)
  torque_limit: 20.0       # N m; larger commands are rejected
  watchdog_timeout: 0.1    # s
  watchdog_torque: 0.0     # N m
  tx_full: drop
