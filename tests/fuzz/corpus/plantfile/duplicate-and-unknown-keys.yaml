step: 0.001
step: 0.002
masses: []
extra: 1
