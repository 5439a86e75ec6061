"""A client for a running sixpole-emu, built on the DBC the emulator exports.

Names come from the DBC (`CMD_TORQUE_<i>`, `OUT_SPEED_<i>`, `STATUS`, ...; see
lib/src/emu/PROTOCOL.md), never hard-coded identifiers, so a plant file with another
`can.base_id`, 29-bit identifiers or CAN FD needs no change here.

    with EmulatorClient(load_dbc("examples/two-mass.yaml"), "vcan0") as emu:
        emu.reset()
        sample = emu.step(0.5)          # lockstep: one motor torque command, one reply
        print(sample.speeds, sample.status.watchdog)
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import can
import numpy as np
from cantools.database.can import Database, Message

from sixpole_hil.dbc import (
    Layout,
    dbc_from_string,
    find_emulator,
    load_dbc,
    message,
)
from sixpole_hil.errors import BusError, ClientStateError, EmulatorTimeout

__all__ = [
    "EmulatorClient",
    "Sample",
    "Status",
    "dbc_from_string",
    "find_emulator",
    "load_dbc",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Status:
    """The emulator's STATUS frame (every signal by its DBC name in `signals`), with the
    latest STATUS_COUNTS in `counts`. The one-bit `ST_<FLAG>` signals are also in `flags`
    as {"<flag>": bool} (lower case, e.g. flags["saturated"])."""

    step: int
    signals: Mapping[str, int] = field(default_factory=dict)
    counts: Mapping[str, int] = field(default_factory=dict)

    @property
    def flags(self) -> dict[str, bool]:
        return {k[3:].lower(): bool(v) for k, v in self.signals.items() if k.startswith("ST_")}

    @property
    def watchdog(self) -> bool:
        """ST_WATCHDOG: the watchdog is tripped (the motor torque is the safe value)."""
        return bool(self.signals.get("ST_WATCHDOG", 0))

    @property
    def lockstep(self) -> bool:
        """ST_LOCKSTEP: the emulator runs in lockstep mode."""
        return bool(self.signals.get("ST_LOCKSTEP", 0))

    @property
    def overruns(self) -> int:
        """OVERRUNS: missed deadlines since the emulator started."""
        return int(self.signals.get("OVERRUNS", 0))


@dataclass(frozen=True)
class Sample:
    """The outputs of one emulator step: `outputs` maps each output kind of the DBC
    ("SPEED", "ELASTIC", ...) to an array indexed by mass number - 1, in the DBC's units.
    Values the emulator did not send, and NaN outputs (a diverged plant), are NaN; a kind
    the DBC does not have reads as all NaN. `speeds`, `elastic` and `shaft` are the kinds
    SPEED, ELASTIC and SHAFT."""

    step: int
    outputs: Mapping[str, np.ndarray]
    status: Status
    n_masses: int
    received_s: float = 0.0  # time.monotonic() when STATUS arrived

    def __getitem__(self, kind: str) -> np.ndarray:
        got = self.outputs.get(kind)
        return got if got is not None else np.full(self.n_masses, math.nan)

    @property
    def speeds(self) -> np.ndarray:
        return self["SPEED"]

    @property
    def elastic(self) -> np.ndarray:
        return self["ELASTIC"]

    @property
    def shaft(self) -> np.ndarray:
        return self["SHAFT"]


class EmulatorClient:
    """Talks to one sixpole-emu over a SocketCAN interface. Use as a context manager, or
    pass an open python-can bus (which the client then does not close). Everything it
    knows of the protocol comes from `dbc` (see sixpole_hil.dbc.Layout)."""

    def __init__(
        self,
        dbc: Database,
        channel: str = "vcan0",
        *,
        timeout_s: float = 2.0,
        bus: can.BusABC | None = None,
    ) -> None:
        self.dbc = dbc
        self.layout = Layout.from_dbc(dbc)
        self.channel = channel
        self.timeout_s = timeout_s
        self._bus = bus
        self._own_bus = bus is None
        self._counters: dict[str, int] = {}
        self._last_step: int | None = None
        self._counts: dict[str, int] = {}
        self.status: Status | None = None
        self.n_masses = self.layout.n_masses
        self._status_msg = message(dbc, "STATUS")
        self._control_msg = message(dbc, "CONTROL")
        self._inbound = {m.frame_id: m for m in self.layout.emulator_messages()}
        self.fd = any(m.is_fd for m in dbc.messages)

    # -- set-up -------------------------------------------------------------------------
    def open(self) -> EmulatorClient:
        """Opens the bus (done by `with`). Raises BusError when the interface is absent."""
        if self._bus is None:
            filters: list[can.typechecking.CanFilter] = [
                {
                    "can_id": m.frame_id,
                    "can_mask": 0x1FFFFFFF if m.is_extended_frame else 0x7FF,
                    "extended": m.is_extended_frame,
                }
                for m in self._inbound.values()
            ]
            try:
                self._bus = can.Bus(
                    interface="socketcan", channel=self.channel, fd=self.fd, can_filters=filters
                )
            except (can.CanError, OSError) as exc:
                raise BusError(
                    f"cannot open SocketCAN interface {self.channel}: {exc} (does it exist and "
                    "is it up? Without kernel CAN, run under scripts/vcan-run)"
                ) from exc
            self._own_bus = True
        return self

    def close(self) -> None:
        if self._bus is not None and self._own_bus:
            self._bus.shutdown()
        self._bus = None

    def __enter__(self) -> EmulatorClient:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def bus(self) -> can.BusABC:
        if self._bus is None:
            raise ClientStateError(
                "EmulatorClient is not open: use it in a with block or call open() first"
            )
        return self._bus

    # -- commands -----------------------------------------------------------------------
    def send(self, name: str, values: Mapping[str, float]) -> None:
        """Sends the command message `name` of the DBC with the given signal values; its
        rolling counter (the signal ending in _CNT), if any, is filled in with the next
        value unless given."""
        msg = message(self.dbc, name)
        data = dict(values)
        for sig in msg.signals:
            if sig.name.endswith("_CNT") and sig.name not in data:
                data[sig.name] = self._next_count(name)
        self._send(msg, data)

    def _send(self, msg: Message, values: Mapping[str, float]) -> None:
        data = msg.encode(dict(values), scaling=True, padding=False, strict=True)
        frame = can.Message(
            arbitration_id=msg.frame_id,
            is_extended_id=msg.is_extended_frame,
            is_fd=msg.is_fd,
            bitrate_switch=msg.is_fd,
            data=data,
        )
        try:
            self.bus.send(frame, timeout=self.timeout_s)
        except can.CanError as exc:
            raise BusError(f"sending {msg.name} on {self.channel} failed: {exc}") from exc

    def _next_count(self, name: str) -> int:
        count = (self._counters.get(name, -1) + 1) % 256
        self._counters[name] = count
        return count

    def send_torque(self, mass: int, torque_nm: float) -> None:
        """Sends the drive torque tau_i (N m, positive accelerates mass i) with the next
        rolling counter. In lockstep mode a CMD_TORQUE_1 makes the emulator step."""
        if not 1 <= mass <= self.n_masses:
            raise ValueError(f"mass {mass} is not in 1..{self.n_masses}")
        self.send(f"CMD_TORQUE_{mass}", {f"TORQUE_{mass}": float(torque_nm)})

    def send_w0(self, w0_rad_s: float) -> None:
        """Sends the speed source w_0 of shaft 1 (rad/s)."""
        self.send("CMD_W0", {"W0": float(w0_rad_s)})

    def control(self, *, reset: bool = False, output: bool = True) -> None:
        """Sends CONTROL: `reset` puts the plant back to its start state, `output` turns
        the OUT_* frames on or off."""
        self._send(self._control_msg, {"CTRL_RESET": int(reset), "CTRL_OUTPUT": int(output)})
        if reset:
            self._last_step = -1

    def drain(self) -> int:
        """Discards frames already received; returns how many."""
        n = 0
        while self.bus.recv(timeout=0.0) is not None:
            n += 1
        return n

    def reset(self) -> None:
        """Drops pending frames and resets the plant (step 0, zero state, watchdog as at
        start). In lockstep mode the next step() answers with STEP = 0."""
        self.drain()
        self.control(reset=True, output=True)

    # -- replies ------------------------------------------------------------------------
    def _empty_outputs(self) -> dict[str, np.ndarray]:
        return {kind: np.full(self.n_masses, math.nan) for kind in self.layout.kinds}

    def read_sample(self, timeout_s: float | None = None) -> Sample:
        """Collects output frames up to the next STATUS and returns them as one Sample.
        In lockstep mode only replies newer than the last one are taken (older ones left
        in the queue are skipped). Raises EmulatorTimeout when no STATUS arrives."""
        timeout = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout
        outputs = self._empty_outputs()
        signals = self.layout.by_name
        while True:
            remaining = deadline - time.monotonic()
            frame = self.bus.recv(timeout=remaining) if remaining > 0 else None
            if frame is None:
                raise EmulatorTimeout(
                    f"no STATUS from sixpole-emu on {self.channel} within {timeout:g} s "
                    "(is it running on this interface, in the mode you expect?)"
                )
            msg = self._inbound.get(frame.arbitration_id)
            if msg is None or frame.is_extended_id != msg.is_extended_frame:
                continue
            try:
                decoded = self.layout.decode(msg, bytes(frame.data))
            except Exception as exc:  # a frame that does not match the DBC is skipped
                log.warning("cannot decode %s (%s): %s", msg.name, frame, exc)
                continue
            if msg is self._status_msg:
                status = Status(
                    step=int(decoded["STEP"]),
                    signals={k: int(v) for k, v in decoded.items()},
                    counts=dict(self._counts),
                )
                stale = self._last_step is not None and status.step <= self._last_step
                if stale and status.lockstep:
                    log.debug("skipping stale STATUS %d", status.step)
                    outputs = self._empty_outputs()
                    continue
                self._last_step = status.step
                self.status = status
                return Sample(
                    step=status.step,
                    outputs=outputs,
                    status=status,
                    n_masses=self.n_masses,
                    received_s=time.monotonic(),
                )
            if msg.name == "STATUS_COUNTS":
                self._counts = {k: int(v) for k, v in decoded.items()}
                continue
            for name, value in decoded.items():
                out = signals.get(name)
                if out is not None:
                    outputs[out.kind][out.mass - 1] = value

    def step(
        self,
        torque_nm: float,
        loads: Mapping[int, float] | None = None,
        timeout_s: float | None = None,
    ) -> Sample:
        """One lockstep step: sends the load torques {mass: N m} (if any), then the motor
        torque, and returns the emulator's reply (the outputs at the start of the step)."""
        for mass, torque in (loads or {}).items():
            self.send_torque(mass, torque)
        self.send_torque(1, torque_nm)
        return self.read_sample(timeout_s)
