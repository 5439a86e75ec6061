# A motor driving two spindles through a gearbox: a branched tree with gear stages.
# The gearbox's input stage reduces the motor speed 5:1 (gear: 5 on the gearbox's shaft:
# its driving end turns at w_motor / 5); two output meshes drive the spindles, one at
# 1/2 of the gearbox speed and reversed (an external mesh, gear: -2), the other at 2/3
# and reversed (gear: -1.5). `parent: gearbox` makes both spindles hang off the gearbox
# instead of off the mass listed before them. Every output stays in its own mass's
# coordinates: w_i is the speed of mass i, M_i the moment in its shaft. The torsional
# modes (about 12, 45 and 106 Hz) sit well inside the 1 kHz step.
step: 0.001            # s
masses:
  - name: motor
    inertia: 0.012     # kg m^2
    friction: 0.002    # N m s/rad
  - name: gearbox
    inertia: 0.04
    stiffness: 600.0   # motor shaft, N m/rad, at the gearbox's input (motor speed / 5)
    damping: 0.2
    gear: 5.0          # the motor turns 5 times faster than the gearbox
  - name: spindle_a
    inertia: 0.25
    stiffness: 15000.0
    damping: 2.0
    friction: 0.05
    parent: gearbox
    gear: -2.0         # reversed, half the gearbox speed
  - name: spindle_b
    inertia: 0.15
    stiffness: 20000.0
    damping: 1.5
    friction: 0.03
    parent: gearbox
    gear: -1.5
