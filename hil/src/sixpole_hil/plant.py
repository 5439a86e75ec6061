"""The plant file (`step`, `masses`, `can:`) and an independent Python model of the chain.

The model follows the conventions of lib/include/sixpole/sixpole.h:

    I_i w_i' = M_i - M_{i+1} + tau_i - d_i w_i
    M_i  = c_i phi_i + b_i (w_{i-1} - w_i),   Mc_i = c_i phi_i,   phi_i' = w_{i-1} - w_i

inputs u = [tau_1..tau_n, w_0], outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n], states the
speeds and the twist of every shaft with c_i > 0; with `angles` also the angle theta_i of
every mass (theta_i' = w_i, rad), as outputs after the others and states after the twists.
It is written from those equations alone (numpy and scipy's matrix exponential), so
comparing it with the emulator or sixpole-sim checks them rather than repeats them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sixpole_hil.errors import PlantFileError

QUANTITIES = {"SPEED": 0, "SHAFT": 1, "ELASTIC": 2, "ANGLE": 3}
"""The model's outputs by the name the emulator's DBC gives their signals (`<KIND>_<i>`,
PROTOCOL.md): block b of y holds y[b n : (b + 1) n], i.e. w_i (rad/s), M_i and Mc_i (N m),
and theta_i (rad, only with angles). Which of them go over CAN, with which factor and unit,
is the DBC's business, not this model's."""


@dataclass(frozen=True)
class Mass:
    """One component: mass i and the shaft joining it to mass i-1 (SI units)."""

    name: str
    inertia: float
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class Mode:
    """An oscillatory mode of the continuous chain."""

    natural_rad_s: float
    damping_ratio: float
    damped_rad_s: float

    @property
    def natural_hz(self) -> float:
        return self.natural_rad_s / (2 * math.pi)

    @property
    def damped_hz(self) -> float:
        return self.damped_rad_s / (2 * math.pi)


@dataclass(frozen=True)
class Plant:
    step_s: float
    masses: tuple[Mass, ...]
    can: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def n(self) -> int:
        return len(self.masses)

    def twist_slots(self) -> list[int | None]:
        """State index of phi_i for each shaft (None where c_i = 0)."""
        slots: list[int | None] = []
        k = self.n
        for m in self.masses:
            if m.stiffness > 0:
                slots.append(k)
                k += 1
            else:
                slots.append(None)
        return slots

    def state_space(
        self, angles: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous A, B, C, D (x' = A x + B u, y = C x + D u); with `angles` the angles
        of the masses are states and outputs too (see QUANTITIES)."""
        n = self.n
        slots = self.twist_slots()
        n_twist = n + sum(s is not None for s in slots)
        nx = n_twist + (n if angles else 0)
        nu, ny = n + 1, (4 if angles else 3) * n
        # Shaft moments as rows over [x, u]: M_i = c_i phi_i + b_i (w_{i-1} - w_i).
        shaft = np.zeros((n, nx + nu))
        elastic = np.zeros((n, nx + nu))
        for i, m in enumerate(self.masses):
            slot = slots[i]
            if slot is not None:
                shaft[i, slot] += m.stiffness
                elastic[i, slot] += m.stiffness
            prev = nx + n if i == 0 else i - 1  # w_0 is the last input
            shaft[i, prev] += m.damping
            shaft[i, i] -= m.damping
        a = np.zeros((nx, nx))
        b = np.zeros((nx, nu))
        for i, m in enumerate(self.masses):
            row = shaft[i].copy()
            if i + 1 < n:
                row -= shaft[i + 1]
            row[i] -= m.friction
            row[nx + i] += 1.0  # tau_i
            a[i] = row[:nx] / m.inertia
            b[i] = row[nx:] / m.inertia
            slot = slots[i]
            if slot is not None:
                if i == 0:
                    b[slot, n] = 1.0
                else:
                    a[slot, i - 1] = 1.0
                a[slot, i] = -1.0
        c = np.zeros((ny, nx))
        d = np.zeros((ny, nu))
        c[:n, :n] = np.eye(n)
        c[n : 2 * n] = shaft[:, :nx]
        d[n : 2 * n] = shaft[:, nx:]
        c[2 * n : 3 * n] = elastic[:, :nx]
        if angles:
            for i in range(n):
                a[n_twist + i, i] = 1.0
                c[3 * n + i, n_twist + i] = 1.0
        return a, b, c, d

    def discretise(
        self, step_s: float | None = None, angles: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact zero-order-hold Ad, Bd (and C, D) from one matrix exponential."""
        from scipy.linalg import expm  # type: ignore[import-untyped]

        t = self.step_s if step_s is None else step_s
        a, b, c, d = self.state_space(angles)
        nx, nu = b.shape
        aug = np.zeros((nx + nu, nx + nu))
        aug[:nx, :nx] = a
        aug[:nx, nx:] = b
        e = expm(aug * t)
        return e[:nx, :nx], e[:nx, nx:], c, d

    def modes(self) -> list[Mode]:
        """Oscillatory modes (one per complex pair), lowest frequency first."""
        a = self.state_space()[0]
        eig = np.linalg.eigvals(a)
        out = []
        for lam in eig:
            if lam.imag > 1e-9:
                wn = abs(lam)
                out.append(Mode(float(wn), float(-lam.real / wn), float(lam.imag)))
        return sorted(out, key=lambda m: m.natural_rad_s)

    def two_mass_resonance_rad_s(self) -> float:
        """sqrt(c_2 (1/I_1 + 1/I_2)): the undamped torsional resonance of a two-mass chain
        with a free motor."""
        if self.n != 2:
            raise ValueError("two_mass_resonance_rad_s needs a two-mass plant")
        m1, m2 = self.masses
        return math.sqrt(m2.stiffness * (1 / m1.inertia + 1 / m2.inertia))


_MASS_KEYS = {"name", "inertia", "stiffness", "damping", "friction"}


def _number(where: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlantFileError(f"{where}: must be a number (got {value!r})")
    x = float(value)
    if not math.isfinite(x) or (x <= 0 if positive else x < 0):
        raise PlantFileError(
            f"{where}: must be {'positive' if positive else 'non-negative'} (got {value!r})"
        )
    return x


def read_plant(path: str | Path) -> Plant:
    """Reads a plant file. Errors name the file and key, e.g.
    `plant.yaml: masses[2].inertia: must be positive (got -0.5)`."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise PlantFileError(f"{p}: cannot read: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise PlantFileError(f"{p}: not valid YAML: {exc}") from exc
    if not isinstance(doc, dict):
        raise PlantFileError(f"{p}: the top level must be a mapping with step and masses")
    if "step" not in doc:
        raise PlantFileError(f"{p}: step: missing (the plant step in seconds)")
    step = _number(f"{p}: step", doc["step"], positive=True)
    raw = doc.get("masses")
    if not isinstance(raw, list) or not raw:
        raise PlantFileError(f"{p}: masses: must be a non-empty list")
    masses = []
    for i, entry in enumerate(raw, start=1):
        where = f"{p}: masses[{i}]"
        if not isinstance(entry, dict):
            raise PlantFileError(f"{where}: must be a mapping")
        unknown = set(entry) - _MASS_KEYS
        if unknown:
            raise PlantFileError(f"{where}.{sorted(unknown)[0]}: unknown key")
        if "inertia" not in entry:
            raise PlantFileError(f"{where}.inertia: missing")
        masses.append(
            Mass(
                name=str(entry.get("name", f"mass{i}")),
                inertia=_number(f"{where}.inertia", entry["inertia"], positive=True),
                stiffness=_number(f"{where}.stiffness", entry.get("stiffness", 0.0)),
                damping=_number(f"{where}.damping", entry.get("damping", 0.0)),
                friction=_number(f"{where}.friction", entry.get("friction", 0.0)),
            )
        )
    can = doc.get("can") or {}
    if not isinstance(can, dict):
        raise PlantFileError(f"{p}: can: must be a mapping")
    return Plant(step_s=step, masses=tuple(masses), can=dict(can), path=p)
