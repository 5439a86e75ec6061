"""The emulator's CiA 402 profile as a plant for the closed loop, driven through the PyPI
`canopen` package the way a CANopen master drives a servo drive:

    with Cia402Drive(eds_path, node_id=1, channel="vcan0") as drive:
        trace = run_closed_loop(drive, controller, profile)

On entry it remaps the PDOs by SDO (RPDO1 controlword + target torque, RPDO2 the load
torque of the last mass, TPDO1 statusword + torque actual + step index, TPDO2 velocity
actual of mass 1 + speed of the last mass, TPDO3 elastic and shaft moment of shaft 2),
starts the node, selects cyclic synchronous torque and walks the power state machine to
OPERATION ENABLED with controlword writes. Each step() then sends RPDO1, RPDO2 and SYNC
and returns the TPDOs that answer that SYNC (the emulator must run in lockstep mode).
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType

import can
import canopen
import numpy as np
from canopen.profiles.p402 import BaseNode402

from sixpole_hil.client import Sample, Status
from sixpole_hil.errors import BusError, DriveSetupError, EmulatorTimeout


class _Frames(can.Listener):
    def __init__(self, ids: set[int]) -> None:
        self.ids = ids
        self.frames: dict[int, list[bytes]] = {i: [] for i in ids}
        self.cond = threading.Condition()

    def on_message_received(self, msg: can.Message) -> None:
        if msg.arbitration_id in self.ids:
            with self.cond:
                self.frames[msg.arbitration_id].append(bytes(msg.data))
                self.cond.notify_all()


class Cia402Drive:
    """A Stepper (sixpole_hil.loop) over CANopen. `rated_torque_nm` must be the drive's
    can.rated_torque (0x6076 is checked against it); `n_masses` its plant's."""

    def __init__(
        self,
        eds: str | Path,
        *,
        node_id: int,
        channel: str,
        rated_torque_nm: float,
        n_masses: int,
        increments_per_rev: int = 65536,
        timeout_s: float = 5.0,
    ) -> None:
        self.eds = Path(eds)
        self.node_id = node_id
        self.channel = channel
        self.rated_torque_nm = rated_torque_nm
        self.n = n_masses
        self.increments = increments_per_rev
        self.timeout_s = timeout_s
        self.network = canopen.Network()
        # canopen's profile and PDO classes carry no annotations.
        self.node = BaseNode402(node_id, str(self.eds))  # type: ignore[no-untyped-call]
        self._frames = _Frames({0x180 + node_id, 0x280 + node_id, 0x380 + node_id})
        self._steps = 0

    def __enter__(self) -> Cia402Drive:
        self.network.connect(interface="socketcan", channel=self.channel)
        notifier = self.network.notifier
        if notifier is None:
            self.network.disconnect()
            raise BusError(f"canopen opened {self.channel} without a notifier")
        notifier.add_listener(self._frames)
        self.network.add_node(self.node)
        self.node.sdo.RESPONSE_TIMEOUT = self.timeout_s
        try:
            self._set_up()
        except canopen.SdoAbortedError as exc:
            self.network.disconnect()
            raise DriveSetupError(f"node {self.node_id} refused the set-up: {exc}") from exc
        except canopen.SdoCommunicationError as exc:
            self.network.disconnect()
            raise EmulatorTimeout(
                f"node {self.node_id} on {self.channel} does not answer SDO ({exc}): is "
                "sixpole-emu running with can.profile: cia402 and this node_id?"
            ) from exc
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.network.disconnect()

    def _set_up(self) -> None:
        node = self.node
        node.nmt.state = "PRE-OPERATIONAL"
        rated = node.sdo[0x6076].raw
        if rated != round(1000 * self.rated_torque_nm):
            raise DriveSetupError(
                f"node {self.node_id} has a rated torque of {rated} mN m, not "
                f"{1000 * self.rated_torque_nm:g}: pass its can.rated_torque"
            )
        node.tpdo.read()  # type: ignore[no-untyped-call]
        node.rpdo.read()  # type: ignore[no-untyped-call]
        last = self.n
        maps = {
            node.rpdo[1]: [(0x6040, 0), (0x6071, 0)],
            node.rpdo[2]: [(0x2010, last)],
            node.tpdo[1]: [(0x6041, 0), (0x6077, 0), (0x2005, 0)],
            node.tpdo[2]: [(0x606C, 0), (0x2000, last)],
            node.tpdo[3]: [(0x2004, min(2, last)), (0x2003, min(2, last))],
        }
        for pdo, entries in maps.items():
            pdo.clear()
            for index, sub in entries:
                pdo.add_variable(index, sub)
            pdo.trans_type = 1
            pdo.enabled = True
        node.pdo.save()  # type: ignore[no-untyped-call]
        node.setup_402_state_machine(read_pdos=False)  # type: ignore[no-untyped-call]
        node.rpdo[1]["Controlword"].raw = 0x0F
        node.rpdo[1]["Target torque"].raw = 0
        node.rpdo[2][0].raw = 0.0
        node.sdo[0x6060].raw = 10  # cyclic synchronous torque
        for controlword, state in ((0x06, 0x21), (0x07, 0x23), (0x0F, 0x27)):
            node.sdo[0x6040].raw = controlword
            status = node.sdo[0x6041].raw
            if status & 0x6F != state:
                raise DriveSetupError(
                    f"node {self.node_id}: controlword 0x{controlword:02X} left statusword "
                    f"0x{status:04X}"
                )
        node.nmt.state = "OPERATIONAL"

    def step(self, torque_nm: float, loads: Mapping[int, float] | None = None) -> Sample:
        """One SYNC: target torque (per mille of rated, rounded) and the load on the last
        mass, then the outputs of the step the SYNC runs."""
        permille = max(-32768, min(32767, round(1000 * torque_nm / self.rated_torque_nm)))
        self.node.rpdo[1]["Target torque"].raw = permille
        self.node.rpdo[2][0].raw = float((loads or {}).get(self.n, 0.0))
        self.node.rpdo[1].transmit()
        self.node.rpdo[2].transmit()
        self.network.sync.transmit()
        k = self._steps
        self._steps += 1
        t1, t2, t3 = self._wait(k + 1)
        status, _torque, step = struct.unpack("<HhI", t1)
        velocity, speed_last = struct.unpack("<if", t2)
        elastic, shaft = struct.unpack("<ff", t3)
        speeds = np.full(self.n, math.nan)
        speeds[0] = velocity * 2 * math.pi / self.increments
        speeds[-1] = speed_last if self.n > 1 else speeds[0]
        elastic_v = np.full(self.n, math.nan)
        shaft_v = np.full(self.n, math.nan)
        if self.n > 1:
            elastic_v[1] = elastic
            shaft_v[1] = shaft
        # The drive's fault stands where the native profile reports its watchdog: in both
        # the motor torque is off.
        signals = {
            "ST_WATCHDOG": int((status & 0x4F) == 0x08),
            "ST_SATURATED": int(bool(status & 0x0800)),
            "ST_LOCKSTEP": 1,
            "ST_OUTPUT": 1,
        }
        return Sample(
            step=step,
            outputs={"SPEED": speeds, "ELASTIC": elastic_v, "SHAFT": shaft_v},
            status=Status(step=step, signals=signals),
            n_masses=self.n,
            received_s=time.monotonic(),
        )

    def _wait(self, count: int) -> tuple[bytes, bytes, bytes]:
        ids = sorted(self._frames.ids)
        deadline = time.monotonic() + self.timeout_s
        with self._frames.cond:
            while any(len(self._frames.frames[i]) < count for i in ids):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise EmulatorTimeout(
                        f"no TPDOs from node {self.node_id} for SYNC {count - 1} within "
                        f"{self.timeout_s:g} s: is sixpole-emu in lockstep mode?"
                    )
                self._frames.cond.wait(remaining)
            return tuple(self._frames.frames[i][count - 1] for i in ids)  # type: ignore[return-value]
