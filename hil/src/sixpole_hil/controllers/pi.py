"""A PI speed controller with back-calculation anti-windup.

    e = r - w_m
    v = kp e + I + extra            (unlimited command)
    u = clamp(v, -limit, +limit)    (the torque sent)
    I <- I + T (ki e + kaw (u - v))

While the torque is at its limit the back-calculation term bleeds the integrator, so the
speed does not overshoot by the area it would otherwise have stored. `extra` lets a
derived controller add a term (active damping) inside the same limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sixpole_hil.client import Sample


@dataclass
class PiSpeedController:
    """kp in N m s/rad, ki in N m/rad, step_s the sample time (s), torque_limit_nm the
    symmetric torque limit, mass the 1-based mass whose speed is fed back. kaw (1/s) is
    the back-calculation gain: ki / kp when None."""

    kp: float
    ki: float
    step_s: float
    torque_limit_nm: float
    mass: int = 1
    kaw: float | None = None
    integrator: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "step_s", "torque_limit_nm"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0 or (name != "ki" and value == 0):
                raise ValueError(f"PiSpeedController: {name} must be positive (got {value})")

    @classmethod
    def tuned(
        cls,
        total_inertia_kg_m2: float,
        bandwidth_rad_s: float,
        step_s: float,
        torque_limit_nm: float,
        mass: int = 1,
    ) -> PiSpeedController:
        """Gains for a rigid drive of the given total inertia: kp = J wc puts the open-loop
        crossover at wc, ki = kp wc / 4 puts the PI corner two octaves below it."""
        kp = total_inertia_kg_m2 * bandwidth_rad_s
        return cls(
            kp=kp,
            ki=kp * bandwidth_rad_s / 4,
            step_s=step_s,
            torque_limit_nm=torque_limit_nm,
            mass=mass,
        )

    def reset(self) -> None:
        self.integrator = 0.0

    def command(self, error: float, extra: float = 0.0) -> float:
        """One sample: the torque for speed error `error` (rad/s) plus an extra term."""
        unlimited = self.kp * error + self.integrator + extra
        torque = min(max(unlimited, -self.torque_limit_nm), self.torque_limit_nm)
        kaw = self.ki / self.kp if self.kaw is None else self.kaw
        self.integrator += self.step_s * (self.ki * error + kaw * (torque - unlimited))
        return torque

    def update(self, setpoint_rad_s: float, sample: Sample) -> float:
        return self.command(setpoint_rad_s - float(sample.speeds[self.mass - 1]))


def main(argv: list[str] | None = None) -> int:
    from sixpole_hil.controllers.cli import run_cli

    return run_cli("pi", argv)


if __name__ == "__main__":
    raise SystemExit(main())
