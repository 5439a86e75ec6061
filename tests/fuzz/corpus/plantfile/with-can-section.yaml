step: 0.0005
masses:
  - {name: motor, inertia: 0.012, friction: 0.002}
  - {name: gear, inertia: 0.004, stiffness: 2.0e3, damping: 0.1}
  - {name: load, inertia: 0.030, stiffness: 850.0, damping: 0.35, friction: 0.01}
can:
  interface: vcan0
  moment_factor: 1e-4
  node_id: 0x10
  fd: true
