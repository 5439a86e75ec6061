"""An independent scipy model of geared chains and trees, for checking the C library.

Written from the model equations (README, "Gear stages and branched trees"), not from the
C sources: shaft i joins mass i to its parent p (mass i-1 unless `parent` names an earlier
mass; the speed source w_0 for mass 1) through an ideal gear, so with g_i = 1 / r_i

    phi_i' = g_i w_p - w_i,   M_i = c_i phi_i + b_i (g_i w_p - w_i),
    I_i w_i' = M_i - sum over the children j of i of g_j M_j + tau_i - d_i w_i

inputs u = [tau_1..tau_n, w_0], outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n], states the
speeds and the twist of every shaft with c_i > 0 (with `angles`, theta_i' = w_i after
them, and theta_i as outputs after the others). Discretised with scipy's matrix
exponential. It used to live in sixpole_hil as that package's own model; the package now
steps the C library (the Python package sixpole), and this stays here as the oracle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class TreeMass:
    """One component (SI units); parent is the 0-based index of the mass driving this
    mass's shaft, None for the previous one; gear 1 means no gear."""

    inertia: float
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    gear: float = 1.0
    parent: int | None = None


@dataclass(frozen=True)
class TreeMode:
    natural_rad_s: float
    damping_ratio: float
    damped_rad_s: float


@dataclass(frozen=True)
class Tree:
    step_s: float
    masses: tuple[TreeMass, ...]

    @classmethod
    def of(cls, plant: object) -> Tree:
        """The model of a sixpole.Plant or sixpole_hil plant (masses with inertia,
        stiffness, damping, friction, gear_ratio and a 1-based parent)."""
        masses = []
        for m in plant.masses:  # type: ignore[attr-defined]
            gear = m.gear_ratio
            masses.append(
                TreeMass(
                    m.inertia,
                    m.stiffness,
                    m.damping,
                    m.friction,
                    1.0 if gear is None else gear,
                    None if m.parent is None else m.parent - 1,
                )
            )
        return cls(plant.step_s, tuple(masses))  # type: ignore[attr-defined]

    @property
    def n(self) -> int:
        return len(self.masses)

    def parent_of(self, i: int) -> int | None:
        given = self.masses[i].parent
        if given is not None:
            return given
        return i - 1 if i > 0 else None

    def twist_slots(self) -> list[int | None]:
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
        self, angles: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact zero-order-hold Ad, Bd (and C, D) from one matrix exponential."""
        a, b, c, d = self.state_space(angles)
        nx, nu = b.shape
        aug = np.zeros((nx + nu, nx + nu))
        aug[:nx, :nx] = a
        aug[:nx, nx:] = b
        e = scipy.linalg.expm(aug * self.step_s)
        return e[:nx, :nx], e[:nx, nx:], c, d

    def simulate(self, u: np.ndarray, angles: bool = False) -> np.ndarray:
        """y[k] = C x[k] + D u[k] for every input row u[k] (k = 0..rows-1), from x = 0."""
        ad, bd, c, d = self.discretise(angles)
        x = np.zeros(ad.shape[0])
        y = np.zeros((u.shape[0], c.shape[0]))
        for k, row in enumerate(u):
            y[k] = c @ x + d @ row
            x = ad @ x + bd @ row
        return y

    def modes(self) -> list[TreeMode]:
        eig = np.linalg.eigvals(self.state_space()[0])
        out = [
            TreeMode(float(abs(lam)), float(-lam.real / abs(lam)), float(lam.imag))
            for lam in eig
            if lam.imag > 1e-9
        ]
        return sorted(out, key=lambda m: m.natural_rad_s)


def two_mass_resonance_rad_s(inertia_1: float, inertia_2: float, stiffness: float) -> float:
    """sqrt(c (1/I_1 + 1/I_2)): the undamped resonance of a free two-mass chain."""
    return math.sqrt(stiffness * (1 / inertia_1 + 1 / inertia_2))
