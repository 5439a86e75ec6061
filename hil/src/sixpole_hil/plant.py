"""The plant, read by the C reader and modelled by the C library (the package sixpole).

An emulator configuration is a plant file with a `can:` section: `read_plant` reads the
plant part exactly as sixpole-sim and sixpole-emu do (sixpole.load), and `can_settings`
gives the raw text of the section's keys for the few this package needs (the interface,
output_every); sixpole-emu checks them. There is no second model here: the offline plant
(sixpole_hil.offline) steps the library's kernel, and `Plant` is sixpole.Plant with the
emulator's settings (`can`) of the file it came from. Every function here that takes a
plant takes any sixpole.Plant.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import sixpole
from sixpole import Mass, Mode

from sixpole_hil.errors import PlantFileError

__all__ = [
    "QUANTITIES",
    "Mass",
    "Mode",
    "Plant",
    "can_settings",
    "read_plant",
    "two_mass_resonance_rad_s",
]

QUANTITIES = {"SPEED": 0, "SHAFT": 1, "ELASTIC": 2, "ANGLE": 3}
"""The model's outputs by the name the emulator's DBC gives their signals (`<KIND>_<i>`,
PROTOCOL.md): block b of y holds y[b n : (b + 1) n], i.e. w_i (rad/s), M_i and Mc_i (N m),
and theta_i (rad, only with angles). Which of them go over CAN, with which factor and unit,
is the DBC's business, not this model's."""


_INTEGER = re.compile(r"[-+]?(0x[0-9a-fA-F]+|[0-9]+)")


def _scalar(text: str) -> Any:
    """A can: value as the emulator reads it: true/false, a decimal or 0x integer, a
    number, or the text."""
    if text in ("true", "false"):
        return text == "true"
    if _INTEGER.fullmatch(text):
        return int(text, 0) if "x" in text.lower() else int(text)
    try:
        return float(text)
    except ValueError:
        return text


class Plant(sixpole.Plant):
    """sixpole.Plant, with the emulator's `can:` settings of the file it was read from."""

    @property
    def can(self) -> dict[str, Any]:
        """The scalar keys of the file's can: section, as booleans, integers, numbers or
        text (empty for a plant without a file or without the section)."""
        return {k: _scalar(v) for k, v in can_settings(self.path).items()}

    def two_mass_resonance_rad_s(self) -> float:
        """sqrt(c_2 (1/I_1 + 1/I_2)) (see the function of that name)."""
        return two_mass_resonance_rad_s(self)


def read_plant(path: str | Path) -> Plant:
    """Reads a plant file or an emulator configuration with the C reader. Errors are the
    reader's, naming the file, line, key and mass, e.g.
    `plant.yaml:7: masses[2].inertia: mass 2 ('load'): inertia must be positive (got -0.5)`."""
    try:
        plant = sixpole.load(path)
    except sixpole.PlantFileError as exc:
        raise PlantFileError(str(exc), exc.path) from None
    return Plant(plant.masses, plant.step_s, path=plant.path)


def can_settings(path: str | Path | None) -> dict[str, str]:
    """The scalar keys of the file's `can:` section as written (empty without a file or
    a section)."""
    if path is None:
        return {}
    try:
        return sixpole.read_section(path, "can")
    except sixpole.PlantFileError as exc:
        raise PlantFileError(str(exc), exc.path) from None


def two_mass_resonance_rad_s(plant: sixpole.Plant) -> float:
    """sqrt(c_2 (1/I_1 + 1/I_2)): the undamped torsional resonance of a two-mass chain
    with a free motor."""
    if plant.n != 2:
        raise ValueError("two_mass_resonance_rad_s needs a two-mass plant")
    m1, m2 = plant.masses
    return math.sqrt(m2.stiffness * (1 / m1.inertia + 1 / m2.inertia))
