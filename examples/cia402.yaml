# The default two-mass plant (examples/two-mass.yaml) as a CiA 402 servo drive on
# CANopen: `sixpole-emu run examples/cia402.yaml` is node 1 on vcan0, and
# `sixpole-emu eds examples/cia402.yaml` prints the EDS a CANopen master loads for it.
# lib/src/emu/PROTOCOL.md ("CiA 402 profile") lists the keys and the dictionary.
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
can:
  interface: vcan0
  profile: cia402
  node_id: 1
  rated_torque: 2.0          # N m = 1000 per mille of 0x6071 / 0x6077
  increments_per_rev: 65536  # 0x608F
  heartbeat_ms: 100          # 0x1017 at power-on
  output_every: 1            # steps per SYNC in lockstep mode
