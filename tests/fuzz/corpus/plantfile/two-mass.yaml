# The default plant: a motor driving a load through an elastic shaft.
# Torsional resonance sqrt(c (1/I1 + 1/I2)) = 315 rad/s = 50 Hz.
step: 0.001            # s
masses:
  - name: motor
    inertia: 0.012     # kg m^2
    friction: 0.002    # d, N m s/rad
  - name: load
    inertia: 0.030
    stiffness: 850.0   # c of the shaft joining this mass to the previous one, N m/rad
    damping: 0.35      # b of that shaft, N m s/rad
    friction: 0.01
