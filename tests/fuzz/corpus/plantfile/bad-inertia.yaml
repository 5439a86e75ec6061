step: 0.001
masses:
  - name: motor
    inertia: -0.5
