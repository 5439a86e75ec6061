step: 0.001
masses:
  - {name: motor, inertia: 0.012, parent: motor}
  - {name: box, inertia: 0.04, stiffness: 600.0, gear: 0}
  - {name: box, inertia: 0.25, stiffness: 15000.0, parent: later}
  - {name: later, inertia: 0.15, stiffness: 20000.0, parent: box, gear: .nan}
