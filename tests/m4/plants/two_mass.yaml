# The default example: a motor and a load on an elastic shaft (resonance 50 Hz).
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
