step: 0.001
masses:
  - name: motor
    inertia: 0.012
    backlash: 0.01
    stiction: -1
  - name: load
    inertia: 0.030
    stiffness: 850.0
    backlash: -0.02
    coulomb: 0.5
    stiction: 0.4
  - inertia: 0.01
    stiffness: 10
    backlash: .inf
    coulomb: .nan
