"""One closed-loop runner for every plant: an EmulatorClient over CAN or an OfflinePlant.

    trace = run_closed_loop(plant_or_client, controller, profile)

Both give the same Trace, so a test can put the run over CAN beside the offline prediction.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from sixpole_hil.client import Sample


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


@dataclass
class Trace:
    """A closed-loop run, one row per step: time (s), setpoint (rad/s), the motor torque
    command and the load torque (N m), and the outputs (rad/s, N m; NaN where not sent)."""

    t: np.ndarray
    setpoint: np.ndarray
    torque: np.ndarray
    load: np.ndarray
    speeds: np.ndarray
    elastic: np.ndarray
    shaft: np.ndarray
    watchdog: np.ndarray
    meta: dict[str, float] = field(default_factory=dict)

    def write_csv(self, path: str | Path) -> None:
        n = self.speeds.shape[1]
        header = ["t", "setpoint", "torque", "load"]
        header += [f"w_{i}" for i in range(1, n + 1)]
        header += [f"M_{i}" for i in range(1, n + 1)]
        header += [f"Mc_{i}" for i in range(1, n + 1)]
        header += ["watchdog"]
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for k in range(len(self.t)):
                w.writerow(
                    [
                        f"{self.t[k]:.6f}",
                        repr(self.setpoint[k]),
                        repr(self.torque[k]),
                        repr(self.load[k]),
                    ]
                    + [repr(float(v)) for v in self.speeds[k]]
                    + [repr(float(v)) for v in self.shaft[k]]
                    + [repr(float(v)) for v in self.elastic[k]]
                    + [int(self.watchdog[k])]
                )

    @classmethod
    def read_csv(cls, path: str | Path) -> Trace:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
        col = {name: i for i, name in enumerate(header)}
        n = sum(1 for h in header if h.startswith("w_"))

        def block(prefix: str) -> np.ndarray:
            return data[:, [col[f"{prefix}_{i}"] for i in range(1, n + 1)]]

        return cls(
            t=data[:, col["t"]],
            setpoint=data[:, col["setpoint"]],
            torque=data[:, col["torque"]],
            load=data[:, col["load"]],
            speeds=block("w"),
            shaft=block("M"),
            elastic=block("Mc"),
            watchdog=data[:, col["watchdog"]].astype(bool),
        )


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
    return Trace(
        t=np.array([s.step * step_s for s in samples]),
        setpoint=np.array([r[0] for r in rows]),
        torque=np.array([r[1] for r in rows]),
        load=np.array([r[2] for r in rows]),
        speeds=np.array([s.speeds for s in samples]),
        elastic=np.array([s.elastic for s in samples]),
        shaft=np.array([s.shaft for s in samples]),
        watchdog=np.array([s.status.watchdog for s in samples]),
    )
