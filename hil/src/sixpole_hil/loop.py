"""One closed-loop runner for every plant: an EmulatorClient over CAN or an OfflinePlant.

    trace = run_closed_loop(plant_or_client, controller, profile)

Both give the same Trace, so a test can put the run over CAN beside the offline prediction.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from sixpole_hil.client import Sample
from sixpole_hil.errors import DataFileError


class Stepper(Protocol):
    def step(self, torque_nm: float, loads: Mapping[int, float] | None = None) -> Sample: ...


class Controller(Protocol):
    """A drive controller: update() gets the setpoint and the latest sample and returns
    the motor torque command (N m)."""

    def reset(self) -> None: ...

    def update(self, setpoint_rad_s: float, sample: Sample) -> float: ...


@dataclass(frozen=True)
class Profile:
    """What the loop is asked to do: a speed setpoint step and a load torque step.
    Times in seconds from the start, speeds in rad/s, torques in N m (a load that brakes
    the machine is a negative drive torque on that mass)."""

    duration_s: float
    step_s: float
    setpoint_rad_s: float = 100.0
    setpoint_at_s: float = 0.02
    load_nm: float = 0.0
    load_at_s: float = 0.0
    load_mass: int = 2

    @property
    def n_steps(self) -> int:
        return round(self.duration_s / self.step_s)

    def setpoint(self, k: int) -> float:
        return self.setpoint_rad_s if k * self.step_s >= self.setpoint_at_s - 1e-12 else 0.0

    def load(self, k: int) -> float:
        active = self.load_nm != 0.0 and k * self.step_s >= self.load_at_s - 1e-12
        return self.load_nm if active else 0.0


_PER_MASS_COLUMN = re.compile(r"^(?P<kind>[A-Z][A-Z0-9_]*)_(?P<mass>[1-9][0-9]*)$")


@dataclass
class Trace:
    """A closed-loop run, one row per step: time (s), setpoint (rad/s), the motor torque
    command and the load torque (N m), the watchdog flag, and `outputs`: every output kind
    the samples carried (the DBC's, e.g. "SPEED") as an array of steps x masses (NaN where
    not sent). `speeds`, `elastic` and `shaft` are the kinds SPEED, ELASTIC and SHAFT."""

    t: np.ndarray
    setpoint: np.ndarray
    torque: np.ndarray
    load: np.ndarray
    outputs: dict[str, np.ndarray]
    n_masses: int
    watchdog: np.ndarray
    meta: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, kind: str) -> np.ndarray:
        got = self.outputs.get(kind)
        return got if got is not None else np.full((len(self.t), self.n_masses), np.nan)

    @property
    def speeds(self) -> np.ndarray:
        return self["SPEED"]

    @property
    def elastic(self) -> np.ndarray:
        return self["ELASTIC"]

    @property
    def shaft(self) -> np.ndarray:
        return self["SHAFT"]

    def write_csv(self, path: str | Path) -> None:
        """Columns t, setpoint, torque, load, then <KIND>_<i> for every kind and mass (the
        DBC's signal names), then watchdog."""
        kinds = list(self.outputs)
        header = ["t", "setpoint", "torque", "load"]
        header += [f"{kind}_{i}" for kind in kinds for i in range(1, self.n_masses + 1)]
        header += ["watchdog"]
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for k in range(len(self.t)):
                row: list[str | int] = [
                    f"{self.t[k]:.6f}",
                    repr(float(self.setpoint[k])),
                    repr(float(self.torque[k])),
                    repr(float(self.load[k])),
                ]
                for kind in kinds:
                    row += [repr(float(v)) for v in self.outputs[kind][k]]
                row.append(int(self.watchdog[k]))
                w.writerow(row)

    @classmethod
    def read_csv(cls, path: str | Path) -> Trace:
        """Reads what write_csv wrote; DataFileError names the file and line of a bad row."""
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if len(rows) < 2:
            raise DataFileError(f"{path}: no data rows (is it a trace written by write_csv?)")
        header = rows[0]
        missing = [c for c in ("t", "setpoint", "torque", "load", "watchdog") if c not in header]
        if missing:
            raise DataFileError(f"{path}:1: no column {missing[0]} (not a closed-loop trace)")
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:]])
        except ValueError as exc:
            bad = next(i for i, r in enumerate(rows[1:], 2) if not _numeric(r))
            raise DataFileError(f"{path}:{bad}: not a number ({exc})") from None
        if data.ndim != 2 or data.shape[1] != len(header):
            raise DataFileError(f"{path}: rows do not all have the {len(header)} header columns")
        col = {name: i for i, name in enumerate(header)}
        per_kind: dict[str, dict[int, int]] = {}
        for name, i in col.items():
            m = _PER_MASS_COLUMN.match(name)
            if m:
                per_kind.setdefault(m.group("kind"), {})[int(m.group("mass"))] = i
        n = max((max(masses) for masses in per_kind.values()), default=0)
        outputs = {}
        for kind, masses in per_kind.items():
            block = np.full((len(data), n), np.nan)
            for mass, i in masses.items():
                block[:, mass - 1] = data[:, i]
            outputs[kind] = block
        return cls(
            t=data[:, col["t"]],
            setpoint=data[:, col["setpoint"]],
            torque=data[:, col["torque"]],
            load=data[:, col["load"]],
            outputs=outputs,
            n_masses=n,
            watchdog=data[:, col["watchdog"]].astype(bool),
        )


def _numeric(row: Sequence[str]) -> bool:
    try:
        [float(x) for x in row]
    except ValueError:
        return False
    return True


def run_closed_loop(
    plant: Stepper,
    controller: Controller,
    profile: Profile,
    *,
    initial_torque_nm: float = 0.0,
    silent_after_s: float | None = None,
) -> Trace:
    """Runs `profile` in lockstep: command 0 is `initial_torque_nm`, then command k+1 is
    the controller's answer to reply k. With `silent_after_s` the loop stops commanding
    at that time and returns what it has (used to show the watchdog)."""
    controller.reset()
    n_steps = profile.n_steps
    rows: list[tuple[float, float, float, Sample]] = []
    torque = initial_torque_nm
    for k in range(n_steps):
        if silent_after_s is not None and k * profile.step_s >= silent_after_s:
            break
        load = profile.load(k)
        sample = plant.step(torque, {profile.load_mass: load} if profile.load_nm else None)
        rows.append((profile.setpoint(k), torque, load, sample))
        torque = controller.update(profile.setpoint(k + 1), sample)
    return _trace(rows, profile.step_s)


def _trace(rows: Sequence[tuple[float, float, float, Sample]], step_s: float) -> Trace:
    samples = [r[3] for r in rows]
    kinds = list(dict.fromkeys(kind for s in samples for kind in s.outputs))
    n = samples[0].n_masses if samples else 0
    return Trace(
        t=np.array([s.step * step_s for s in samples]),
        setpoint=np.array([r[0] for r in rows]),
        torque=np.array([r[1] for r in rows]),
        load=np.array([r[2] for r in rows]),
        outputs={kind: np.array([s[kind] for s in samples]).reshape(-1, n) for kind in kinds},
        n_masses=n,
        watchdog=np.array([s.status.watchdog for s in samples]),
    )
