"""Closing a loop through the emulator's ODrive profile with the third-party client
odrive-can, as a controller written for a real ODrive would.

    with OdriveStepper(channel, node_id) as axis:   # IDLE -> closed loop, torque control
        sample = axis.step(0.1)                      # Set_Input_Torque, one lockstep step

The emulator must run the odrive profile in lockstep with Heartbeat and
Get_Encoder_Estimates every step (`odrive_config` writes such a configuration), so every
Set_Input_Torque answers with that step's encoder estimates.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType

import can
import numpy as np

from sixpole_hil.client import Sample, Status
from sixpole_hil.errors import OdriveError


def odrive_config(
    plant_path: Path,
    out: Path,
    *,
    node_id: int = 0,
    torque_limit_nm: float = 10.0,
    torque_constant: float = 0.04,
    vel_limit_turn_s: float = 1000.0,
    channel: str = "vcan0",
) -> Path:
    """Writes a configuration with the plant of plant_path and a `can:` section for the
    odrive profile: both cyclic messages every step, current_lim set so that current_lim x
    torque_constant is torque_limit_nm, the velocity limit out of the way."""
    text = plant_path.read_text()
    plant = text.split("\ncan:\n", 1)[0].rstrip("\n")
    step = None
    for line in plant.splitlines():
        if line.startswith("step:"):
            step = float(line.split(":", 1)[1].split("#", 1)[0])
    if step is None:
        raise OdriveError(f"{plant_path}: no step: key")
    out.write_text(
        f"{plant}\ncan:\n  interface: {channel}\n  profile: odrive\n  node_id: {node_id}\n"
        f"  heartbeat_period: {step!r}\n  encoder_period: {step!r}\n"
        f"  torque_constant: {torque_constant!r}\n"
        f"  current_lim: {torque_limit_nm / torque_constant!r}\n"
        f"  vel_limit: {vel_limit_turn_s!r}\n"
    )
    return out


class OdriveStepper:
    """An odrive-can ODriveCAN on a socketcan bus, run from synchronous code: a
    run_closed_loop Stepper whose step() sends Set_Input_Torque and returns the encoder
    estimates of that step as a Sample (speed of mass 1 in rad/s; the other speeds and
    the moments NaN: CANSimple reports the motor only)."""

    def __init__(
        self,
        channel: str,
        node_id: int = 0,
        *,
        n_masses: int = 2,
        timeout_s: float = 10.0,
    ) -> None:
        from odrive_can.odrive import ODriveCAN  # imported here: only this path needs it

        self.n_masses = n_masses
        self.timeout_s = timeout_s
        self.loop = asyncio.new_event_loop()
        self.bus = can.Bus(interface="socketcan", channel=channel)
        self.drv = ODriveCAN(node_id, can_bus=self.bus)
        self.estimates: list[tuple[float, float]] = []
        self.drv.feedback_callback = lambda m, _d: self.estimates.append(
            (float(m.data["Pos_Estimate"]), float(m.data["Vel_Estimate"]))
        )
        self.k = 0

    def __enter__(self) -> OdriveStepper:
        self.loop.run_until_complete(self._arm())
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self.drv.stop()
        # Let the cancelled message handler finish inside the loop before it closes.
        pending = [t for t in asyncio.all_tasks(self.loop) if not t.done()]
        if pending:
            self.loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
        self.loop.close()
        self.bus.shutdown()

    async def _one_step(self, torque_nm: float) -> tuple[float, float]:
        want = len(self.estimates) + 1
        self.drv.set_input_torque(torque_nm)
        deadline = time.monotonic() + self.timeout_s
        while len(self.estimates) < want:
            if time.monotonic() > deadline:
                raise OdriveError(
                    f"no Get_Encoder_Estimates within {self.timeout_s:g} s after "
                    "Set_Input_Torque: is the emulator running the odrive profile in lockstep "
                    "with encoder_period equal to its step?"
                )
            await asyncio.sleep(0.001)
        return self.estimates[want - 1]

    async def _arm(self) -> None:
        # odrive-can's start() waits for a heartbeat, which a lockstep emulator sends on
        # a step: step with zero torque (the axis is IDLE, the plant stays at rest).
        started = asyncio.ensure_future(self.drv.start())
        deadline = time.monotonic() + self.timeout_s
        while not started.done():
            if time.monotonic() > deadline:
                started.cancel()
                raise OdriveError(f"no ODrive heartbeat within {self.timeout_s:g} s")
            await self._one_step(0.0)
            await asyncio.sleep(0.02)
        await started
        self.drv.set_controller_mode("TORQUE_CONTROL", "PASSTHROUGH")
        self.drv.set_axis_state_no_wait("CLOSED_LOOP_CONTROL")
        self.estimates.clear()

    def step(self, torque_nm: float, loads: Mapping[int, float] | None = None) -> Sample:
        if loads and any(v != 0.0 for v in loads.values()):
            raise OdriveError("CANSimple carries no load torques: run the odrive profile without")
        _pos, vel = self.loop.run_until_complete(self._one_step(torque_nm))
        speeds = np.full(self.n_masses, math.nan)
        speeds[0] = vel * 2.0 * math.pi
        status = Status(step=self.k, signals={"ST_OUTPUT": 1, "ST_LOCKSTEP": 1})
        sample = Sample(
            step=self.k, outputs={"SPEED": speeds}, status=status, n_masses=self.n_masses
        )
        self.k += 1
        if self.k == 1 and str(self.drv.axis_state) != "CLOSED_LOOP_CONTROL":
            # The heartbeat of the first closed-loop step arrives with its estimates.
            self.loop.run_until_complete(asyncio.sleep(0.01))
            if str(self.drv.axis_state) != "CLOSED_LOOP_CONTROL":
                raise OdriveError(f"the axis is {self.drv.axis_state}, not CLOSED_LOOP_CONTROL")
        return sample
