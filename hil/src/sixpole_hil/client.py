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
import os
import re
import shutil
import subprocess
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import can
import cantools
import numpy as np
from cantools.database.can import Database, Message

from sixpole_hil.errors import DbcError, EmulatorTimeout

log = logging.getLogger(__name__)

_OUTPUT_SIGNAL = re.compile(r"^(SPEED|ELASTIC|SHAFT)_(\d+)$")
_TORQUE_MESSAGE = re.compile(r"^CMD_TORQUE_(\d+)$")
_STATUS_FLAGS = {
    "ST_WATCHDOG": "watchdog",
    "ST_OVERRUN": "overrun",
    "ST_SATURATED": "saturated",
    "ST_REJECTED": "rejected",
    "ST_TX_DROPPED": "tx_dropped",
    "ST_OUTPUT": "output",
    "ST_LOCKSTEP": "lockstep",
}

PathLike = Union[str, "os.PathLike[str]"]


def find_emulator(build_dir: PathLike | None = None) -> Path:
    """The sixpole-emu executable: <build_dir>/bin, else $SIXPOLE_BUILD_DIR/bin, else PATH,
    else <repo>/build/bin of the checkout this package lives in."""
    candidates = []
    if build_dir is not None:
        candidates.append(Path(build_dir) / "bin" / "sixpole-emu")
    if os.environ.get("SIXPOLE_BUILD_DIR"):
        candidates.append(Path(os.environ["SIXPOLE_BUILD_DIR"]) / "bin" / "sixpole-emu")
    on_path = shutil.which("sixpole-emu")
    if on_path:
        candidates.append(Path(on_path))
    candidates.append(Path(__file__).resolve().parents[3] / "build" / "bin" / "sixpole-emu")
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise DbcError(
        "sixpole-emu not found (looked in "
        + ", ".join(str(p) for p in candidates)
        + "): build it (cmake --build build) or set SIXPOLE_BUILD_DIR"
    )


def load_dbc(config: PathLike, emulator: PathLike | None = None) -> Database:
    """The DBC for a plant file, as `sixpole-emu dbc CONFIG` prints it, parsed by cantools.
    Raises DbcError with the emulator's message when the file is rejected."""
    emu = Path(emulator) if emulator is not None else find_emulator()
    proc = subprocess.run(
        [str(emu), "dbc", str(config)], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise DbcError(f"{emu} dbc {config} failed (exit {proc.returncode}): {proc.stderr.strip()}")
    return dbc_from_string(proc.stdout, f"{emu} dbc {config}")


def dbc_from_string(text: str, origin: str = "DBC") -> Database:
    """Parses DBC text; raises DbcError naming `origin` when it is not a valid DBC."""
    try:
        db = cantools.database.load_string(text, database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises several unrelated types for bad input
        raise DbcError(f"{origin}: not a valid DBC: {exc}") from exc
    assert isinstance(db, Database)
    return db


@dataclass(frozen=True)
class Status:
    """The emulator's STATUS frame, with the latest STATUS_COUNTS."""

    step: int
    watchdog: bool
    overrun: bool
    saturated: bool
    rejected: bool
    tx_dropped: bool
    output: bool
    lockstep: bool
    overruns: int
    counts: Mapping[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class Sample:
    """The outputs of one emulator step. Arrays are indexed by mass number - 1; values the
    emulator does not send (per its `can:` section) are NaN. Units: rad/s and N m."""

    step: int
    speeds: np.ndarray
    elastic: np.ndarray
    shaft: np.ndarray
    status: Status
    received_s: float = 0.0  # time.monotonic() when STATUS arrived


class EmulatorClient:
    """Talks to one sixpole-emu over a SocketCAN interface. Use as a context manager, or
    pass an open python-can bus (which the client then does not close)."""

    def __init__(
        self,
        dbc: Database,
        channel: str = "vcan0",
        *,
        timeout_s: float = 2.0,
        bus: can.BusABC | None = None,
    ) -> None:
        self.dbc = dbc
        self.channel = channel
        self.timeout_s = timeout_s
        self._bus = bus
        self._own_bus = bus is None
        self._counters: dict[str, int] = {}
        self._last_step: int | None = None
        self._counts: dict[str, int] = {}
        self.status: Status | None = None

        torque_masses = sorted(
            int(m.group(1)) for m in (_TORQUE_MESSAGE.match(x.name) for x in dbc.messages) if m
        )
        if not torque_masses or torque_masses != list(range(1, len(torque_masses) + 1)):
            raise DbcError(
                "the DBC has no CMD_TORQUE_1..CMD_TORQUE_<n> messages: is it a sixpole-emu DBC?"
            )
        self.n_masses = len(torque_masses)
        self._status_msg = self._message("STATUS")
        self._control_msg = self._message("CONTROL")
        self._inbound = {
            m.frame_id: m
            for m in dbc.messages
            if m.name.startswith("OUT_") or m.name.startswith("STATUS")
        }
        self.fd = any(m.is_fd for m in dbc.messages)

    # -- set-up -------------------------------------------------------------------------
    def _message(self, name: str) -> Message:
        try:
            return self.dbc.get_message_by_name(name)
        except KeyError:
            raise DbcError(f"the DBC has no message {name}: is it a sixpole-emu DBC?") from None

    def open(self) -> EmulatorClient:
        """Opens the bus (done by `with`). Raises can.CanError when the interface is absent."""
        if self._bus is None:
            filters = [
                {
                    "can_id": m.frame_id,
                    "can_mask": 0x1FFFFFFF if m.is_extended_frame else 0x7FF,
                    "extended": m.is_extended_frame,
                }
                for m in self._inbound.values()
            ]
            self._bus = can.Bus(
                interface="socketcan", channel=self.channel, fd=self.fd, can_filters=filters
            )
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
            raise RuntimeError("EmulatorClient is not open: use it in a with block")
        return self._bus

    # -- commands -----------------------------------------------------------------------
    def _send(self, msg: Message, values: Mapping[str, float]) -> None:
        data = msg.encode(dict(values), scaling=True, padding=False, strict=True)
        frame = can.Message(
            arbitration_id=msg.frame_id,
            is_extended_id=msg.is_extended_frame,
            is_fd=msg.is_fd,
            bitrate_switch=msg.is_fd,
            data=data,
        )
        self.bus.send(frame, timeout=self.timeout_s)

    def _next_count(self, name: str) -> int:
        count = (self._counters.get(name, -1) + 1) % 256
        self._counters[name] = count
        return count

    def send_torque(self, mass: int, torque_nm: float) -> None:
        """Sends the drive torque tau_i (N m, positive accelerates mass i) with the next
        rolling counter. In lockstep mode a CMD_TORQUE_1 makes the emulator step."""
        if not 1 <= mass <= self.n_masses:
            raise ValueError(f"mass {mass} is not in 1..{self.n_masses}")
        name = f"CMD_TORQUE_{mass}"
        self._send(
            self._message(name),
            {f"TORQUE_{mass}": float(torque_nm), f"TORQUE_{mass}_CNT": self._next_count(name)},
        )

    def send_w0(self, w0_rad_s: float) -> None:
        """Sends the speed source w_0 of shaft 1 (rad/s)."""
        self._send(
            self._message("CMD_W0"), {"W0": float(w0_rad_s), "W0_CNT": self._next_count("CMD_W0")}
        )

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
    def _decode_status(self, values: Mapping[str, float]) -> Status:
        flags = {attr: bool(values.get(sig, 0)) for sig, attr in _STATUS_FLAGS.items()}
        return Status(
            step=int(values["STEP"]),
            overruns=int(values.get("OVERRUNS", 0)),
            counts=dict(self._counts),
            **flags,
        )

    def read_sample(self, timeout_s: float | None = None) -> Sample:
        """Collects output frames up to the next STATUS and returns them as one Sample.
        In lockstep mode only replies newer than the last one are taken (older ones left
        in the queue are skipped). Raises EmulatorTimeout when no STATUS arrives."""
        timeout = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout
        n = self.n_masses
        values = {
            "SPEED": np.full(n, math.nan),
            "ELASTIC": np.full(n, math.nan),
            "SHAFT": np.full(n, math.nan),
        }
        while True:
            remaining = deadline - time.monotonic()
            frame = self.bus.recv(timeout=max(remaining, 0.0)) if remaining > 0 else None
            if frame is None:
                raise EmulatorTimeout(
                    f"no STATUS from sixpole-emu on {self.channel} within {timeout:g} s "
                    "(is it running on this interface, in the mode you expect?)"
                )
            msg = self._inbound.get(frame.arbitration_id)
            if msg is None or frame.is_extended_id != msg.is_extended_frame:
                continue
            try:
                decoded = msg.decode(
                    bytes(frame.data), decode_choices=False, scaling=True, allow_truncated=True
                )
            except Exception as exc:  # a frame that does not match the DBC is skipped
                log.warning("cannot decode %s (%s): %s", msg.name, frame, exc)
                continue
            if msg is self._status_msg:
                status = self._decode_status(decoded)  # type: ignore[arg-type]
                stale = self._last_step is not None and status.step <= self._last_step
                if stale and status.lockstep:
                    log.debug("skipping stale STATUS %d", status.step)
                    for arr in values.values():
                        arr.fill(math.nan)
                    continue
                self._last_step = status.step
                self.status = status
                return Sample(
                    step=status.step,
                    speeds=values["SPEED"],
                    elastic=values["ELASTIC"],
                    shaft=values["SHAFT"],
                    status=status,
                    received_s=time.monotonic(),
                )
            if msg.name == "STATUS_COUNTS":
                self._counts = {k: int(v) for k, v in decoded.items()}  # type: ignore[arg-type]
                continue
            for name, value in decoded.items():
                m = _OUTPUT_SIGNAL.match(name)
                if m and 1 <= int(m.group(2)) <= n:
                    values[m.group(1)][int(m.group(2)) - 1] = float(value)  # type: ignore[arg-type]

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
