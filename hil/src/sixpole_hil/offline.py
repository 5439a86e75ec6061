"""The closed loop without CAN: the exact zero-order-hold plant stepped in Python with the
same timing and the same number formats as a lockstep emulator, so a controller's offline
run predicts its run over CAN.

Timing (lib/src/emu/PROTOCOL.md, lockstep): command j holds its torques over step j; the reply
to it is y[j] = C x[j] + D u[j], the outputs at the start of that step. A controller that
answers reply j with command j+1 therefore acts one step late, as a digital drive does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from sixpole_hil.client import Sample, Status
from sixpole_hil.plant import Plant


def _round_half_away(x: np.ndarray, factor: float) -> np.ndarray:
    q = x / factor
    return np.where(np.isnan(q), np.nan, np.sign(q) * np.floor(np.abs(q) + 0.5) * factor)


class OfflinePlant:
    """A plant with the EmulatorClient's step() and reset(). With `quantize` the torques
    travel as float32 and the outputs are rounded to the CAN factors, as over CAN; outputs
    the emulator would not send (its can.send_* keys) are NaN unless `all_outputs`. Every
    step() is a command, so the watchdog never trips here."""

    def __init__(self, plant: Plant, *, quantize: bool = True, all_outputs: bool = False) -> None:
        self.plant = plant
        self.quantize = quantize
        self.ad, self.bd, self.c, self.d = plant.discretise()
        self.n = plant.n
        self.speed_factor = float(plant.can.get("speed_factor", 1e-4))
        self.moment_factor = float(plant.can.get("moment_factor", 1e-4))
        self.every = int(plant.can.get("output_every", 1))
        self.send = {
            "speed": all_outputs or bool(plant.can.get("send_speed", True)),
            "elastic": all_outputs or bool(plant.can.get("send_elastic", True)),
            "shaft": all_outputs or bool(plant.can.get("send_shaft", False)),
        }
        self.reset()

    def reset(self) -> None:
        self.x = np.zeros(self.ad.shape[0])
        self.u = np.zeros(self.n + 1)
        self.k = 0

    def _input(self, value: float) -> float:
        return float(np.float32(value)) if self.quantize else float(value)

    def step(
        self,
        torque_nm: float,
        loads: Mapping[int, float] | None = None,
        w0_rad_s: float | None = None,
    ) -> Sample:
        for mass, torque in (loads or {}).items():
            self.u[mass - 1] = self._input(torque)
        if w0_rad_s is not None:
            self.u[self.n] = self._input(w0_rad_s)
        self.u[0] = self._input(torque_nm)
        y = self.c @ self.x + self.d @ self.u
        for _ in range(self.every):
            self.x = self.ad @ self.x + self.bd @ self.u
        n = self.n
        speeds, shaft, elastic = y[:n], y[n : 2 * n], y[2 * n :]
        if self.quantize:
            speeds = _round_half_away(speeds, self.speed_factor)
            shaft = _round_half_away(shaft, self.moment_factor)
            elastic = _round_half_away(elastic, self.moment_factor)
        nan = np.full(n, math.nan)
        status = Status(
            step=self.k,
            watchdog=False,
            overrun=False,
            saturated=False,
            rejected=False,
            tx_dropped=False,
            output=True,
            lockstep=True,
            overruns=0,
        )
        sample = Sample(
            step=self.k,
            speeds=speeds if self.send["speed"] else nan,
            elastic=elastic if self.send["elastic"] else nan.copy(),
            shaft=shaft if self.send["shaft"] else nan.copy(),
            status=status,
        )
        self.k += self.every
        return sample
