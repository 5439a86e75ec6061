"""An emulator configuration (plant plus `can:`) is a valid sixpole-sim plant file, so an
emulator run can be reproduced offline from the very file the emulator read."""

from __future__ import annotations

import subprocess
from pathlib import Path

from conftest import REPO


def run(sim: Path, plant: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(sim), *args[:1], str(plant), *args[1:]], capture_output=True, text=True
    )


def test_emulator_config_runs_as_its_plant(sixpole_sim: Path) -> None:
    config = REPO / "emulator" / "default.yaml"
    plant = REPO / "examples" / "two-mass.yaml"
    for args in (("run", "--steps", "200"), ("transient", "--mass", "2"), ("freq", "--mass", "2")):
        with_can = run(sixpole_sim, config, *args)
        assert with_can.returncode == 0, with_can.stderr
        assert with_can.stdout == run(sixpole_sim, plant, *args).stdout


def test_other_unknown_sections_are_still_errors(sixpole_sim: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((REPO / "examples" / "two-mass.yaml").read_text() + "cann:\n  fd: true\n")
    proc = run(sixpole_sim, bad, "run", "--steps", "1")
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert "bad.yaml:13: cann: unknown top-level key (expected one of: step, masses, can)" in (
        proc.stderr
    )
