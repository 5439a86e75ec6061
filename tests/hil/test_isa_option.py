"""`sixpole-emu run --isa`: the limit on the plant step's instruction-set level over vcan.
A banded 24-mass chain in lockstep at `--isa baseline` names the baseline in its ready
line, and `sixpole-sim run --isa baseline` on its input log reproduces every value it sent,
raw value for raw value; without the option the ready line names the level that
`sixpole-sim run` (auto) takes on this CPU."""

from __future__ import annotations

import re
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sim_replay import Replayer, raw, sent_values
from sixpole_hil.emulator import RunningEmulator

Start = Callable[..., RunningEmulator]

N = 24
STEPS = 200
FACTOR = 1.0e-9


def chain_text() -> str:
    """A chain that sp_plant_init steps banded (band 6 at 1 ms)."""
    lines = ["step: 0.001", "masses:"]
    for i in range(1, N + 1):
        lines.append(f"  - name: m{i}")
        lines.append(f"    inertia: {0.012 if i == 1 else 0.03}")
        if i > 1:
            lines += ["    stiffness: 850.0", "    damping: 0.35"]
        lines.append(f"    friction: {0.002 if i == 1 else 0.01}")
    can = "can:\n  speed_factor: 1.0e-9\n  moment_factor: 1.0e-9\n  torque_limit: 20.0\n"
    return "\n".join(lines) + "\n" + can


def ready_level(emu: RunningEmulator) -> str:
    found = re.search(r"sixpole-emu: ready on .*banded kernel \(.*, (\S+) code\)", emu.stderr)
    assert found, emu.stderr
    return found.group(1)


def test_baseline_run_names_its_level_and_replays_bit_for_bit(
    emulator: Start, replay: Replayer, sixpole_build: Path, tmp_path: Path
) -> None:
    config = tmp_path / "chain.yaml"
    config.write_text(chain_text())
    log = tmp_path / "frames.log"
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--isa", "baseline", "--log", str(log), "--input-log", str(inputs))
    assert ready_level(emu) == "baseline"
    commands = 3.0 * np.sin(np.arange(STEPS) * 0.07)
    with emu.client() as client:
        for torque in commands:
            client.step(float(torque))
    stats = emu.stop()
    assert stats["steps"] == STEPS

    offline = replay(config, inputs, "--isa", "baseline")
    y, column = offline.y, offline.column
    sent = sent_values(emu.dbc, log)
    assert sorted(sent) == list(range(STEPS))
    quantity = {"SPEED": "w", "ELASTIC": "Mc", "SHAFT": "M"}
    mismatches = []
    for step, values in sent.items():
        for name, got in values.items():
            kind, mass = name.rsplit("_", 1)
            want = raw(y[step, column[f"{quantity[kind]}_{mass}"]], FACTOR)
            if got != want:
                mismatches.append((step, name, got, want))
    assert not mismatches, f"{len(mismatches)} values differ, first {mismatches[:5]}"
    assert np.max(np.abs(y[:, column["w_1"]])) > 0.05, "the run should move the chain"

    auto = emulator(config)
    note = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-sim"), "run", str(config), "--steps", "1"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stderr
    assert ready_level(auto) == re.findall(r", (\S+) code$", note.strip())[0], note
    auto.stop()
