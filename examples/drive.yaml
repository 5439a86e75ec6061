# The two-mass plant behind a real drive: a current loop with a 2 ms lag and one step of
# computation delay, a torque limit and cogging on the motor; an encoder on each mass
# (the motor's speed from the angle difference over the output period, the load's
# through a filter, with noise); and a cutting-force load profile on the load.
# README ("The drive and its sensors") describes the keys.
step: 0.001
masses:
  - name: motor
    inertia: 0.012
    friction: 0.002
  - name: load
    inertia: 0.030
    stiffness: 850.0
    damping: 0.35
    friction: 0.01
actuator:
  mass: motor
  time_constant: 0.002     # s, current loop
  delay_steps: 1
  slew_rate: 5000.0        # N m/s
  torque_limit: 8.0        # N m
  ripple:                  # cogging: amplitude cos(order theta + phase)
    - {order: 6, amplitude: 0.03, phase: 0.0}
sensors:
  - {mass: motor, counts_per_rev: 4096, speed: difference, sample_steps: 1}
  - {mass: load, counts_per_rev: 2048, speed: filter, filter_time_constant: 0.002,
     noise_std: 0.05, delay_steps: 1}
seed: 42
load_profile:
  file: drive-load.csv     # beside this file: time, then a torque column per mass
  interpolation: hold
