step: 0.001
seed: 7
masses:
  - {inertia: 0.012, friction: 0.002}
  - {inertia: 0.030, stiffness: 850, damping: 0.35, friction: 0.01}
scenario:
  - {at: 0.005, duration: 0.005, fault: drop, fraction: 0.5, message: speed}
  - {at_step: 8, duration_steps: 4, fault: freeze, mass: 1}
  - {at: 0.02, duration: 0.01, fault: delay, steps: 3, message: feedback}
  - {at: 0.04, duration: 0.003, fault: silence}
  - {at: 0.05, duration: 0.01, fault: cut, mass: 1}
  - {at: 0.05, duration: 0.01, fault: load_step, mass: 2, torque: 5.0}
can:
  overspeed_limit: 100
