"""The closed loop without CAN: the library's exact zero-order-hold kernel (the package
sixpole, the code sixpole-emu steps) with the same timing and the same number formats as a
lockstep emulator, so a controller's offline run predicts its run over CAN.

Timing (lib/src/emu/PROTOCOL.md, lockstep): command j holds its torques over step j; the reply
to it is y[j] = C x[j] + D u[j], the outputs at the start of that step. A controller that
answers reply j with command j+1 therefore acts one step late, as a digital drive does.

Which outputs exist, and their factors, come from the emulator's DBC for the same plant
file (sixpole_hil.dbc.Layout); the values come from the C kernel (sixpole.Discrete).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from cantools.database.can import Database
from sixpole import Plant

from sixpole_hil.client import Sample, Status
from sixpole_hil.dbc import Layout, load_dbc
from sixpole_hil.errors import DbcError
from sixpole_hil.plant import QUANTITIES, can_settings


class OfflinePlant:
    """A plant with the EmulatorClient's step() and reset(). The outputs are those of the
    DBC `dbc` (default: what `sixpole-emu dbc` prints for the plant's file), each kind
    from the library's kernel. With `quantize` the torques travel as float32 and every output
    is rounded, saturated and NaN-marked as its DBC signal is on the bus. With
    `all_outputs` every quantity of the model is given, sent or not (those the DBC does not
    carry unrounded; the DBC is not needed unless `quantize`; angles only when the DBC
    has them). Every step() is a command, so the watchdog never trips."""

    def __init__(
        self,
        plant: Plant,
        dbc: Database | None = None,
        *,
        quantize: bool = True,
        all_outputs: bool = False,
    ) -> None:
        self.plant = plant
        self.quantize = quantize
        self.n = plant.n
        # Decimal or 0x hex, as sixpole-emu reads its integers (and checks them).
        every = can_settings(plant.path).get("output_every", "1")
        self.every = int(every, 16) if every.lower().startswith("0x") else int(every)
        self.layout: Layout | None = None
        if dbc is None and (quantize or not all_outputs):
            if plant.path is None:
                raise DbcError(
                    "OfflinePlant needs the emulator's DBC: pass dbc=, or read the plant "
                    "from a file so that `sixpole-emu dbc FILE` can export it"
                )
            dbc = load_dbc(plant.path)
        if dbc is not None:
            self.layout = Layout.from_dbc(dbc)
            if self.layout.n_masses != self.n:
                raise DbcError(
                    f"the DBC has {self.layout.n_masses} masses, the plant {self.n}: "
                    "export it from the same plant file"
                )
            unknown = [k for k in self.layout.kinds if k not in QUANTITIES]
            if unknown:
                raise DbcError(
                    f"the DBC has output kind {unknown[0]}, which the plant model "
                    f"(sixpole_hil.plant.QUANTITIES: {', '.join(QUANTITIES)}) does not have"
                )
        sent = list(self.layout.kinds) if self.layout is not None else []
        # The angle states cost n more states: only when the DBC carries angles.
        self.angles = "ANGLE" in sent
        self.kinds = [k for k in QUANTITIES if k != "ANGLE" or self.angles] if all_outputs else sent
        self.model = plant.with_angles(self.angles).discretise("zoh", "double")
        self.reset()

    def reset(self) -> None:
        self.model.reset()
        self.u = np.zeros(self.n + 1)
        self.k = 0

    def _input(self, value: float) -> float:
        return float(np.float32(value)) if self.quantize else float(value)

    def _output(self, kind: str, y: np.ndarray) -> np.ndarray:
        n = self.n
        block = np.array(y[QUANTITIES[kind] * n : (QUANTITIES[kind] + 1) * n], dtype=float)
        signals = self.layout.signals(kind) if self.layout is not None else []
        if not self.quantize or not signals:
            return block
        out = np.full(n, math.nan)
        for sig in signals:
            out[sig.mass - 1] = sig.quantize(float(block[sig.mass - 1]))
        return out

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
        # The reply carries the outputs at the start of the command's first step.
        first = self.model.step(self.u[: self.n], float(self.u[self.n]))
        for _ in range(self.every - 1):
            self.model.step(self.u[: self.n], float(self.u[self.n]))
        parts = [first.w, first.M, first.Mc] + ([first.theta] if first.theta is not None else [])
        y = np.concatenate(parts)
        status = Status(step=self.k, signals={"STEP": self.k, "ST_OUTPUT": 1, "ST_LOCKSTEP": 1})
        sample = Sample(
            step=self.k,
            outputs={kind: self._output(kind, y) for kind in self.kinds},
            status=status,
            n_masses=self.n,
        )
        self.k += self.every
        return sample
