# Eight masses on a test bench: mass 1 tied to the frame's speed source w_0 through a
# stiff shaft, a clutch (damping, no stiffness) between masses 4 and 5, 10 kHz step.
step: 0.0001
masses:
  - {name: rotor, inertia: 0.012, stiffness: 2.0e4, damping: 0.5, friction: 0.002}
  - {name: coupling_a, inertia: 0.004, stiffness: 3000.0, damping: 0.2}
  - {name: gear_in, inertia: 0.006, stiffness: 5200.0, damping: 0.3, friction: 0.001}
  - {name: gear_out, inertia: 0.009, stiffness: 4100.0, damping: 0.25}
  - {name: clutch, inertia: 0.005, damping: 0.8}
  - {name: shaft, inertia: 0.003, stiffness: 1500.0, damping: 0.1}
  - {name: coupling_b, inertia: 0.007, stiffness: 2600.0, damping: 0.15, friction: 0.003}
  - {name: load, inertia: 0.030, stiffness: 900.0, damping: 0.4, friction: 0.01}
