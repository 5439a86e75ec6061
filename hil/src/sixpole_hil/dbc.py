"""The protocol as this package knows it: only what the DBC that `sixpole-emu dbc CONFIG`
prints says, read through the naming rules of lib/src/emu/PROTOCOL.md ("Naming rules").

Nothing here lists output kinds, factors, units or identifiers. The output signals are the
signals of the emulator's `OUT_*` messages, each named `<KIND>_<i>` for mass i; a kind the
emulator gains later (say `ANGLE_<i>` in `OUT_ANGLE_<i>`) shows up in `Layout.kinds` with
its factor and unit from the DBC, and every part of the package that iterates over the
layout (client, plots, offline plant, traces) carries it without a change.

    layout = Layout.from_dbc(load_dbc("examples/two-mass.yaml"))
    layout.kinds                        # ('SPEED', 'ELASTIC', 'SHAFT')
    layout.signals("SPEED")[0].scale    # 0.0001 (rad/s per bit)
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Union

import cantools
from cantools.database.can import Database, Message

from sixpole_hil.errors import DbcError, EmulatorNotFoundError

PathLike = Union[str, "os.PathLike[str]"]

EMULATOR_NODE = "SIXPOLE_EMU"
"""The DBC node that sends the emulator's frames (the other node is CONTROLLER)."""

_PER_MASS = re.compile(r"^(?P<kind>[A-Z][A-Z0-9]*(?:_[A-Z][A-Z0-9]*)*)_(?P<mass>[1-9][0-9]*)$")
_TORQUE_MESSAGE = re.compile(r"^CMD_TORQUE_(?P<mass>[1-9][0-9]*)$")

BUILD_HINT = (
    "build it (cmake -S . -B build -G Ninja && cmake --build build --target sixpole-emu) "
    "or set SIXPOLE_BUILD_DIR to the build directory that holds bin/sixpole-emu"
)


def _executable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def find_emulator(build_dir: PathLike | None = None) -> Path:
    """The sixpole-emu executable: <build_dir>/bin, else $SIXPOLE_BUILD_DIR/bin, else PATH,
    else <repo>/build/bin of the checkout this package lives in. Raises
    EmulatorNotFoundError naming every place it looked."""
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
        if _executable(path):
            return path
    raise EmulatorNotFoundError(
        "the sixpole-emu executable is missing (looked for "
        + ", ".join(str(p) for p in candidates)
        + f"): {BUILD_HINT}"
    )


def check_emulator(path: PathLike) -> Path:
    """`path` if it is an executable file, else EmulatorNotFoundError saying how to build it."""
    p = Path(path)
    if not _executable(p):
        what = "is not executable" if p.is_file() else "does not exist"
        raise EmulatorNotFoundError(f"the sixpole-emu executable {p} {what}: {BUILD_HINT}")
    return p


def load_dbc(config: PathLike, emulator: PathLike | None = None) -> Database:
    """The DBC for a plant file, as `sixpole-emu dbc CONFIG` prints it, parsed by cantools.
    Raises EmulatorNotFoundError when there is no emulator to ask, and DbcError with the
    emulator's message when it rejects the file."""
    emu = check_emulator(emulator) if emulator is not None else find_emulator()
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
    if not isinstance(db, Database):
        raise DbcError(f"{origin}: not a CAN database")
    return db


@dataclass(frozen=True)
class OutputSignal:
    """One output signal `<KIND>_<mass>` of an `OUT_*` message, as the DBC defines it."""

    name: str
    kind: str
    mass: int
    message: str
    unit: str
    scale: float
    offset: float
    length: int
    is_signed: bool

    @property
    def raw_limit(self) -> int:
        """The largest raw magnitude a value saturates to (2^31 - 1 for 32 bits)."""
        return (1 << (self.length - 1)) - 1 if self.is_signed else (1 << self.length) - 1

    @property
    def invalid_raw(self) -> int | None:
        """The raw value that stands for NaN: the most negative one of a signed 32-bit
        output signal (-2^31, outside the saturation range); None for other signals."""
        return -(1 << 31) if self.is_signed and self.length == 32 else None

    def physical(self, raw: int) -> float:
        """The value a raw field stands for: NaN for the invalid marker, else
        raw * scale + offset."""
        if raw == self.invalid_raw:
            return math.nan
        return raw * self.scale + self.offset

    def raw(self, value: float) -> int:
        """What the emulator puts on the bus for `value`: round((value - offset) / scale)
        half away from zero in double, saturated at +-raw_limit; NaN as the invalid
        marker (PROTOCOL.md, Saturation)."""
        low = -self.raw_limit if self.is_signed else 0
        if math.isnan(value):
            return self.invalid_raw if self.invalid_raw is not None else low
        q = (value - self.offset) / self.scale
        if math.isinf(q):
            return self.raw_limit if q > 0 else low
        r = math.copysign(math.floor(abs(q) + 0.5), q)
        return int(min(max(r, low), self.raw_limit))

    def quantize(self, value: float) -> float:
        """`value` as a client reads it back after it crossed the bus."""
        return self.physical(self.raw(value))


@dataclass(frozen=True)
class Layout:
    """What a sixpole-emu DBC describes: the number of masses (from `CMD_TORQUE_1..n`),
    the emulator's messages, and every output signal. Build it with `from_dbc`."""

    dbc: Database
    n_masses: int
    outputs: tuple[OutputSignal, ...]

    @classmethod
    def from_dbc(cls, dbc: Database) -> Layout:
        """Reads the layout; raises DbcError naming the message or signal that breaks a
        naming rule of PROTOCOL.md."""
        masses = sorted(
            int(m.group("mass"))
            for m in (_TORQUE_MESSAGE.match(x.name) for x in dbc.messages)
            if m is not None
        )
        if not masses or masses != list(range(1, len(masses) + 1)):
            raise DbcError(
                "the DBC has no CMD_TORQUE_1..CMD_TORQUE_<n> messages: is it a sixpole-emu DBC?"
            )
        n = len(masses)
        outputs = []
        for msg in dbc.messages:
            if not is_output_message(msg):
                continue
            for sig in msg.signals:
                m = _PER_MASS.match(sig.name)
                if m is None or not 1 <= int(m.group("mass")) <= n:
                    raise DbcError(
                        f"DBC message {msg.name}: signal {sig.name} is not <KIND>_<i> with i a "
                        f"mass 1..{n} (PROTOCOL.md, Naming rules)"
                    )
                outputs.append(
                    OutputSignal(
                        name=sig.name,
                        kind=m.group("kind"),
                        mass=int(m.group("mass")),
                        message=msg.name,
                        unit=sig.unit or "",
                        scale=float(sig.scale),
                        offset=float(sig.offset),
                        length=int(sig.length),
                        is_signed=bool(sig.is_signed),
                    )
                )
        for name in ("STATUS", "CONTROL"):
            message(dbc, name)
        return cls(dbc=dbc, n_masses=n, outputs=tuple(outputs))

    @property
    def kinds(self) -> tuple[str, ...]:
        """The output kinds in the order of the DBC (the order the emulator sends them)."""
        return tuple(dict.fromkeys(s.kind for s in self.outputs))

    def signals(self, kind: str) -> list[OutputSignal]:
        """The signals of one kind, by mass."""
        return sorted((s for s in self.outputs if s.kind == kind), key=lambda s: s.mass)

    def unit(self, kind: str) -> str:
        """The DBC unit of a kind ("" when it has none). Raises KeyError for a kind the DBC
        does not have."""
        for s in self.outputs:
            if s.kind == kind:
                return s.unit
        raise KeyError(kind)

    @cached_property
    def by_name(self) -> dict[str, OutputSignal]:
        """The output signals by DBC name."""
        return {s.name: s for s in self.outputs}

    def emulator_messages(self) -> list[Message]:
        """Every message the emulator sends (sender SIXPOLE_EMU)."""
        return [m for m in self.dbc.messages if EMULATOR_NODE in (m.senders or [])]

    def decode(self, msg: Message, data: bytes) -> dict[str, float]:
        """The signals of one frame of `msg`: output signals through `OutputSignal.physical`
        (the invalid marker becomes NaN), the others scaled as the DBC says. Raises the
        cantools error when the frame does not match the message."""
        raw = msg.decode(data, decode_choices=False, scaling=False, allow_truncated=True)
        if not isinstance(raw, Mapping):
            raise DbcError(f"DBC message {msg.name} is multiplexed: not a sixpole-emu message")
        outputs = self.by_name
        values: dict[str, float] = {}
        for sig in msg.signals:
            if sig.name not in raw:
                continue
            value = raw[sig.name]
            if not isinstance(value, (int, float)):
                raise DbcError(f"DBC signal {sig.name} decodes to {value!r}, not a number")
            out = outputs.get(sig.name)
            if out is not None:
                values[sig.name] = out.physical(int(value))
            elif sig.scale == 1 and sig.offset == 0:
                values[sig.name] = value
            else:
                values[sig.name] = value * sig.scale + sig.offset
        return values


def is_output_message(msg: Message) -> bool:
    """An output frame: a message of the emulator whose name starts with OUT_."""
    return msg.name.startswith("OUT_") and EMULATOR_NODE in (msg.senders or [])


def message(dbc: Database, name: str) -> Message:
    """The message `name`; DbcError when the DBC lacks it."""
    try:
        return dbc.get_message_by_name(name)
    except KeyError:
        raise DbcError(f"the DBC has no message {name}: is it a sixpole-emu DBC?") from None
