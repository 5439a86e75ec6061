step: 0.001
masses:
  - {name: motor, inertia: 0.012, friction: 0.002}
  - {name: box, inertia: 0.04, stiffness: 600.0, damping: 0.2, gear: 5.0}
  - {name: left, inertia: 0.25, stiffness: 15000.0, damping: 2.0, parent: box, gear: -2.0}
  - {name: right, inertia: 0.15, stiffness: 20000.0, parent: box, gear: -1.5}
  - {name: tip, inertia: 0.01, stiffness: 300.0, parent: left}
