step: 0.001
masses:
  - {inertia: 1}
sensors:
  - {mass: 1, counts_per_rev: 0, speed: filter}
  - {mass: 1}
actuator: [{mass: 2, time_constant: -1}]
seed: -1
