"""Speed control that damps the two-mass torsional resonance.

A PI loop on the motor speed alone leaves the shaft mode of a two-mass drive nearly
undamped. Feeding back the twist rate w_1 - w_2 (the load speed against the motor speed)
acts on the relative motion only: with the rigid mass still controlled by the PI, the mode

    phi'' + (kd / I_1 + b (1/I_1 + 1/I_2)) phi' + c (1/I_1 + 1/I_2) phi = 0

gets the damping ratio zeta = (kd / I_1 + b (1/I_1 + 1/I_2)) / (2 w_n). `for_plant` picks
kd for a target zeta from the plant file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sixpole import Plant

from sixpole_hil.client import Sample
from sixpole_hil.controllers.pi import PiSpeedController


@dataclass
class ActiveDampingController:
    """`pi` controls the motor speed; kd (N m s/rad) multiplies w_motor - w_load, and the
    sum is limited (with anti-windup) by the PI's torque limit."""

    pi: PiSpeedController
    kd: float
    motor: int = 1
    load: int = 2

    @classmethod
    def for_plant(
        cls, plant: Plant, pi: PiSpeedController, zeta: float = 0.5
    ) -> ActiveDampingController:
        """kd for damping ratio `zeta` of the shaft mode of a two-mass plant."""
        m1, m2 = plant.masses[0], plant.masses[1]
        k = 1 / m1.inertia + 1 / m2.inertia
        wn = math.sqrt(m2.stiffness * k)
        kd = max(0.0, (2 * zeta * wn - m2.damping * k) * m1.inertia)
        return cls(pi=pi, kd=kd)

    def reset(self) -> None:
        self.pi.reset()

    def update(self, setpoint_rad_s: float, sample: Sample) -> float:
        w_motor = float(sample.speeds[self.motor - 1])
        w_load = float(sample.speeds[self.load - 1])
        return self.pi.command(setpoint_rad_s - w_motor, extra=-self.kd * (w_motor - w_load))


def main(argv: list[str] | None = None) -> int:
    from sixpole_hil.controllers.cli import run_cli

    return run_cli("damped", argv)


if __name__ == "__main__":
    raise SystemExit(main())
