step: 0.001
masses:
  - name: motor
    inertia: 0.012
    friction: 0.002
    coulomb: 0.02
  - name: load
    inertia: 0.030
    stiffness: 850.0
    damping: 0.35
    backlash: 0.02
    coulomb: 0.05
    stiction: 0.08
