"""The plant file (`step`, `masses`, `can:`) and an independent Python model of the chain.

The model follows the conventions of lib/include/sixpole/sixpole.h:

    I_i w_i' = M_i - M_{i+1} + tau_i - d_i w_i
    M_i  = c_i phi_i + b_i (w_{i-1} - w_i),   Mc_i = c_i phi_i,   phi_i' = w_{i-1} - w_i

generalised to gears and trees (`gear: r`, `parent: NAME`): shaft i joins mass i to its
parent p (mass i-1 unless `parent` names an earlier mass; the speed source w_0 for mass 1)
through an ideal gear, so with g_i = 1 / r_i (1 without a gear)

    phi_i' = g_i w_p - w_i,   M_i = c_i phi_i + b_i (g_i w_p - w_i),
    I_i w_i' = M_i - sum over the children j of i of g_j M_j + tau_i - d_i w_i

inputs u = [tau_1..tau_n, w_0], outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n], states the
speeds and the twist of every shaft with c_i > 0; with `angles` also the angle theta_i of
every mass (theta_i' = w_i, rad), as outputs after the others and states after the twists.
It is written from those equations alone (numpy and scipy's matrix exponential), so
comparing it with the emulator or sixpole-sim checks them rather than repeats them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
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
    gear: float = 1.0
    """Ratio r of the parent's speed to the speed of the shaft's driving end (r < 0
    reverses); 1 without a gear."""
    parent: int | None = None
    """0-based index of the mass that drives this mass's shaft; None: the previous one."""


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

    def parent_of(self, i: int) -> int | None:
        """0-based index of the mass driving shaft i (0-based), None for the speed source."""
        given = self.masses[i].parent
        if given is not None:
            return given
        return i - 1 if i > 0 else None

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
        # Rows over [x, u]: the speed at shaft i's driving end, g_i w_p (w_0 is the last
        # input), and the shaft moments M_i = c_i phi_i + b_i (g_i w_p - w_i).
        drive = np.zeros((n, nx + nu))
        shaft = np.zeros((n, nx + nu))
        elastic = np.zeros((n, nx + nu))
        for i, m in enumerate(self.masses):
            parent = self.parent_of(i)
            drive[i, nx + n if parent is None else parent] = 1.0 / m.gear
            slot = slots[i]
            if slot is not None:
                shaft[i, slot] += m.stiffness
                elastic[i, slot] += m.stiffness
            shaft[i] += m.damping * drive[i]
            shaft[i, i] -= m.damping
        a = np.zeros((nx, nx))
        b = np.zeros((nx, nu))
        for i, m in enumerate(self.masses):
            row = shaft[i].copy()
            for j, child in enumerate(self.masses):
                if j > i and self.parent_of(j) == i:
                    row -= shaft[j] / child.gear
            row[i] -= m.friction
            row[nx + i] += 1.0  # tau_i
            a[i] = row[:nx] / m.inertia
            b[i] = row[nx:] / m.inertia
            slot = slots[i]
            if slot is not None:
                twist = drive[i].copy()
                twist[i] -= 1.0
                a[slot] = twist[:nx]
                b[slot] = twist[nx:]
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


_MASS_KEYS = {"name", "inertia", "stiffness", "damping", "friction", "gear", "parent"}


def _number(where: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlantFileError(f"{where}: must be a number (got {value!r})")
    x = float(value)
    if not math.isfinite(x) or (x <= 0 if positive else x < 0):
        raise PlantFileError(
            f"{where}: must be {'positive' if positive else 'non-negative'} (got {value!r})"
        )
    return x


def _gear(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlantFileError(f"{where}: gear must be a number (got {value!r})")
    r = float(value)
    if not math.isfinite(r):
        raise PlantFileError(f"{where}: gear must be a finite number (got {value!r})")
    if r == 0.0:
        raise PlantFileError(
            f"{where}: gear must not be zero (got {value!r}): it is the ratio r of the "
            "parent's speed to the speed of this mass's shaft at its driving end; leave the "
            "key out for no gear"
        )
    return r


def _resolve_parent(where: str, masses: list[Mass], i: int, wanted: Any) -> int:
    """The 0-based index of the mass a `parent:` names, which must come before mass i."""
    where = f"{where} ('{masses[i].name}')"
    if i == 0:
        raise PlantFileError(
            f"{where}: mass 1 is the root of the tree and has no parent (got {wanted!r}); "
            "shaft 1 joins it to the speed source w_0"
        )
    if not isinstance(wanted, str):
        raise PlantFileError(f"{where}: expected the name of a mass, got {wanted!r}")
    found = [j for j, m in enumerate(masses) if m.name == wanted]
    if not found:
        names = ", ".join(m.name for m in masses)
        raise PlantFileError(f"{where}: no mass is named '{wanted}' (the masses are: {names})")
    if len(found) > 1:
        raise PlantFileError(
            f"{where}: the name '{wanted}' is given to masses {found[0] + 1} and "
            f"{found[1] + 1}; a parent must name one mass (give them distinct names)"
        )
    j = found[0]
    if j == i:
        raise PlantFileError(
            f"{where}: the parent is the mass itself, a cycle (the masses must form a tree "
            "rooted at mass 1)"
        )
    if j > i:
        raise PlantFileError(
            f"{where}: the parent '{wanted}' is mass {j + 1}, listed after this one (a cycle "
            "or a forward reference): list every parent before the masses it drives, so the "
            "masses form a tree rooted at mass 1"
        )
    return j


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
    masses: list[Mass] = []
    parents: list[tuple[int, str]] = []
    for i, entry in enumerate(raw, start=1):
        where = f"{p}: masses[{i}]"
        if not isinstance(entry, dict):
            raise PlantFileError(f"{where}: must be a mapping")
        unknown = set(entry) - _MASS_KEYS
        if unknown:
            raise PlantFileError(f"{where}.{sorted(unknown)[0]}: unknown key")
        if "inertia" not in entry:
            raise PlantFileError(f"{where}.inertia: missing")
        name = str(entry.get("name", f"mass{i}"))
        gear = 1.0
        if "gear" in entry:
            gear = _gear(f"{where}.gear: mass {i} ('{name}')", entry["gear"])
        if "parent" in entry:
            parents.append((i - 1, entry["parent"]))
        masses.append(
            Mass(
                name=name,
                inertia=_number(f"{where}.inertia", entry["inertia"], positive=True),
                stiffness=_number(f"{where}.stiffness", entry.get("stiffness", 0.0)),
                damping=_number(f"{where}.damping", entry.get("damping", 0.0)),
                friction=_number(f"{where}.friction", entry.get("friction", 0.0)),
                gear=gear,
            )
        )
    for i, wanted in parents:
        parent = _resolve_parent(f"{p}: masses[{i + 1}].parent: mass {i + 1}", masses, i, wanted)
        masses[i] = replace(masses[i], parent=parent)
    can = doc.get("can") or {}
    if not isinstance(can, dict):
        raise PlantFileError(f"{p}: can: must be a mapping")
    return Plant(step_s=step, masses=tuple(masses), can=dict(can), path=p)
