"""A branched, geared drive train over CAN: sixpole-emu runs examples/gearbox-tree.yaml
(a motor driving two spindles through a gearbox) in lockstep, the HIL client drives the
motor and loads a spindle, and every speed and moment it receives, one slot per mass in
the emulator's own DBC, equals the independent model of the same plant file
(tests/system/tree_reference.py, scipy's matrix exponential) to the DBC's resolution."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from sixpole_hil.emulator import RunningEmulator
from sixpole_hil.plant import read_plant
from tree_reference import Tree

Start = Callable[..., RunningEmulator]

TREE = Path(__file__).resolve().parents[2] / "examples" / "gearbox-tree.yaml"
FACTOR = 1.0e-6


def test_gearbox_tree_over_can(emulator: Start, tmp_path: Path) -> None:
    config = tmp_path / "tree.yaml"
    config.write_text(
        TREE.read_text()
        + "can:\n  send_shaft: true\n  speed_factor: 1.0e-6\n  moment_factor: 1.0e-6\n"
        + "  torque_limit: 20.0\n"
    )
    plant = read_plant(config)
    assert [m.parent for m in plant.masses] == [None, None, 2, 2]
    ad, bd, c, d = Tree.of(plant).discretise()
    n = plant.n
    emu = emulator(config)
    steps = 300
    motor = [0.0] * 5 + [2.0] * 145 + [-1.0] * 150
    load = [0.0] * 120 + [-3.0] * 180  # on spindle_b (mass 4)
    x = np.zeros(ad.shape[0])
    worst = 0.0
    moved = 0.0
    with emu.client() as client:
        client.reset()
        for k in range(steps):
            sample = client.step(motor[k], loads={4: load[k]})
            assert sample.step == k
            u = np.zeros(n + 1)
            u[0], u[3] = motor[k], load[k]
            want = c @ x + d @ u
            x = ad @ x + bd @ u
            got = np.concatenate([sample.speeds, sample.shaft, sample.elastic])
            assert got.shape == want.shape and not np.any(np.isnan(got)), got
            worst = max(worst, float(np.max(np.abs(got - want))))
            moved = max(moved, float(np.max(np.abs(want[:n]))))
    stats = emu.stop()
    assert stats["steps"] == steps and sum(stats["rejected"].values()) == 0
    assert moved > 1.0, "the drive train never moved"
    # Half a bit of the wire format, and the two models' rounding.
    assert worst <= 0.5 * FACTOR + 1e-9, worst
