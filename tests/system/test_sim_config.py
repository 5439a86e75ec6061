"""An emulator configuration (plant plus `can:`) is a valid sixpole-sim plant file, so an
emulator run can be reproduced offline from the very file the emulator read."""

from __future__ import annotations

import subprocess
from pathlib import Path

from conftest import DEFAULT_PLANT, plant_part


def run(sim: Path, plant: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(sim), *args[:1], str(plant), *args[1:]], capture_output=True, text=True
    )


def test_emulator_config_runs_as_its_plant(sixpole_sim: Path, tmp_path: Path) -> None:
    config = DEFAULT_PLANT
    assert "\ncan:\n" in config.read_text()
    plant = tmp_path / "plant-only.yaml"
    plant.write_text(plant_part(config))
    for args in (("run", "--steps", "200"), ("transient", "--mass", "2"), ("freq", "--mass", "2")):
        with_can = run(sixpole_sim, config, *args)
        assert with_can.returncode == 0, with_can.stderr
        assert with_can.stdout == run(sixpole_sim, plant, *args).stdout


def test_other_unknown_sections_are_still_errors(sixpole_sim: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    text = plant_part(DEFAULT_PLANT) + "cann:\n  fd: true\n"
    bad.write_text(text)
    line = text.count("\n") - 1  # the cann: line, second from the end
    proc = run(sixpole_sim, bad, "run", "--steps", "1")
    assert proc.returncode == 1
    assert proc.stdout == ""
    known = "step, masses, can, actuator, sensors, seed, load_profile, scenario"
    assert f"bad.yaml:{line}: cann: unknown top-level key (expected one of: {known})" in (
        proc.stderr
    )
