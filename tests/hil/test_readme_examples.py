"""The README's Python example runs as written against a lockstep emulator, and gives the
speeds `sixpole-sim run` computes for the same torque."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sixpole_hil.emulator import RunningEmulator

REPO = Path(__file__).resolve().parents[2]


def readme_python() -> str:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Python API\n") :]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]


def test_readme_python_example(
    emulator: Callable[..., RunningEmulator], sixpole_build: Path, tmp_path: Path
) -> None:
    emulator(REPO / "examples" / "two-mass.yaml", mode="lockstep")
    proc = subprocess.run(
        [sys.executable, "-c", readme_python()],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, SIXPOLE_BUILD_DIR=str(sixpole_build)),
    )
    assert proc.returncode == 0, proc.stderr
    step = int(proc.stdout.split()[0])
    assert step == 999
    speeds = [float(v) for v in re.findall(r"\[([^\]]*)\]", proc.stdout)[0].split()]
    inputs = tmp_path / "u.csv"
    inputs.write_text("tau_1\n" + "0.5\n" * 1000)
    sim = subprocess.run(
        [
            str(sixpole_build / "bin" / "sixpole-sim"),
            "run",
            str(REPO / "examples" / "two-mass.yaml"),
            "--input",
            str(inputs),
            "--steps",
            "999",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    want = np.array([float(v) for v in sim[-1].split(",")[1:3]])
    # The speeds arrive in 1e-4 rad/s steps; numpy prints them to 8 significant digits.
    assert np.allclose(speeds, want, atol=1e-4, rtol=1e-7)


def readme_canopen() -> str:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## A CANopen servo drive (CiA 402)\n") :]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]


def test_readme_canopen_example(
    emulator: Callable[..., RunningEmulator], sixpole_build: Path, tmp_path: Path
) -> None:
    config = REPO / "examples" / "cia402.yaml"
    (tmp_path / "out").mkdir()
    eds = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-emu"), "eds", str(config)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    (tmp_path / "out" / "cia402.eds").write_text(eds)
    emulator(config, mode="lockstep")
    proc = subprocess.run(
        [sys.executable, "-c", readme_canopen()],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    velocity = int(proc.stdout.split()[0])
    inputs = tmp_path / "u.csv"
    inputs.write_text("tau_1\n" + "0.5\n" * 1000)  # 250 per mille of 2 N m from step 0
    sim = subprocess.run(
        [
            str(sixpole_build / "bin" / "sixpole-sim"),
            "run",
            str(REPO / "examples" / "two-mass.yaml"),
            "--input",
            str(inputs),
            "--steps",
            "999",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    w1 = float(sim[-1].split(",")[1])  # step 999, the one the last SYNC ran
    assert abs(velocity - w1 * 65536 / (2 * np.pi)) <= 0.5 + 1e-6
