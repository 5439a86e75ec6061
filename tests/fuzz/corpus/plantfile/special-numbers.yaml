step: .inf
masses:
  - inertia: .nan
    stiffness: -.Inf
  - &m {inertia: 0x10, damping: 1e400}
  - *m
