"""The DBC that `sixpole-emu dbc` prints, checked with cantools against the protocol's
shared test vectors (tests/unit/emu/vectors.csv, which the C core is checked against too):
every frame the emulator sends decodes to the intended values, every command encodes to
the bytes the emulator accepts, and the ranges reject what the emulator rejects."""

from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import cantools
import pytest

from sixpole_hil.dbc import Layout

REPO = Path(__file__).resolve().parents[2]
VECTORS = REPO / "tests" / "unit" / "emu" / "vectors.csv"


@dataclass
class Profile:
    name: str
    keys: dict[str, str]


@dataclass
class Vector:
    line: int
    kind: str
    profile: str
    cause: str
    message: str
    frame_id: int
    flags: str
    data: bytes
    signals: dict[str, float] = field(default_factory=dict)
    inputs: dict[str, float] = field(default_factory=dict)

    def __str__(self) -> str:
        return f"vectors.csv:{self.line} {self.kind} {self.message or self.cause}"


def _signals(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in filter(None, text.split(";")):
        name, value = item.split("=", 1)
        out[name] = float(value)
    return out


def read_vectors() -> tuple[dict[str, Profile], list[Vector]]:
    profiles: dict[str, Profile] = {}
    vectors: list[Vector] = []
    for number, raw in enumerate(VECTORS.read_text().splitlines(), start=1):
        if not raw or raw.startswith("#"):
            continue
        fields = raw.split(",")
        if fields[0] == "profile":
            keys = dict(item.split("=", 1) for item in fields[2:])
            profiles[fields[1]] = Profile(fields[1], keys)
            continue
        vectors.append(
            Vector(
                line=number,
                kind=fields[0],
                profile=fields[1],
                cause=fields[2],
                message=fields[3],
                frame_id=int(fields[4], 0),
                flags=fields[5],
                data=bytes.fromhex(fields[6]),
                signals=_signals(fields[7]) if len(fields) > 7 else {},
                inputs=_signals(fields[8]) if len(fields) > 8 else {},
            )
        )
    return profiles, vectors


PROFILES, VECTOR_LIST = read_vectors()


def config_text(profile: Profile) -> str:
    """A configuration file for a profile: n identical masses on elastic shafts."""
    keys = dict(profile.keys)
    n = int(keys.pop("masses"))
    lines = ["step: 0.001", "masses:"]
    for i in range(n):
        lines.append("  - inertia: 0.02")
        if i > 0:
            lines.append("    stiffness: 500.0")
    lines.append("can:")
    for key, value in keys.items():
        if key in ("extended", "fd", "send_speed", "send_elastic", "send_shaft"):
            value = "true" if value == "1" else "false"
        lines.append(f"  {key}: {value}")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def sixpole_emu(sixpole_build: Path) -> Path:
    emu = sixpole_build / "bin" / "sixpole-emu"
    if not emu.is_file():
        raise FileNotFoundError(f"{emu} is missing: build the sixpole-emu target")
    return emu


@pytest.fixture(scope="module")
def databases(
    sixpole_emu: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, cantools.database.can.Database]:
    out: dict[str, cantools.database.can.Database] = {}
    root = tmp_path_factory.mktemp("dbc")
    for name, profile in PROFILES.items():
        path = root / f"{name}.yaml"
        path.write_text(config_text(profile))
        proc = subprocess.run(
            [str(sixpole_emu), "dbc", str(path)],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert proc.returncode == 0, f"sixpole-emu dbc {path}: {proc.stderr}"
        db = cantools.database.load_string(proc.stdout, "dbc", strict=True)
        assert isinstance(db, cantools.database.can.Database)
        out[name] = db
    return out


def test_vectors_cover_every_message(
    databases: dict[str, cantools.database.can.Database],
) -> None:
    """Every message of each profile's DBC has a vector (so 'every frame the emulator
    sends' is really every kind), and every vector's message is in the DBC."""
    for name, db in databases.items():
        named = {v.message for v in VECTOR_LIST if v.profile == name and v.kind != "reject"}
        assert {m.name for m in db.messages} == named, name


def tolerance(signal: cantools.database.can.Signal, value: float) -> float:
    if signal.is_float:
        return abs(value) * 2.0**-24 + 1e-45
    return abs(float(signal.scale)) * 1e-6


def frame_format(db: cantools.database.can.Database, v: Vector) -> None:
    msg = db.get_message_by_frame_id(v.frame_id)
    assert msg.name == v.message, f"{v}: identifier 0x{v.frame_id:X} is {msg.name} in the DBC"
    assert msg.is_extended_frame == ("E" in v.flags), str(v)
    if v.kind == "tx" or "F" in v.flags:
        assert msg.is_fd == ("F" in v.flags), f"{v}: is_fd {msg.is_fd}"
    assert msg.length == len(v.data), f"{v}: DBC length {msg.length}, frame {len(v.data)}"


@pytest.mark.parametrize("vector", [v for v in VECTOR_LIST if v.kind == "tx"], ids=str)
def test_emulator_frames_decode(
    vector: Vector, databases: dict[str, cantools.database.can.Database]
) -> None:
    db = databases[vector.profile]
    frame_format(db, vector)
    msg = db.get_message_by_frame_id(vector.frame_id)
    decoded = msg.decode(vector.data, decode_choices=False)
    assert set(decoded) == set(vector.signals), str(vector)
    for name, want in vector.signals.items():
        got = float(decoded[name])  # type: ignore[arg-type]
        sig = msg.get_signal_by_name(name)
        assert math.isclose(got, want, rel_tol=0.0, abs_tol=tolerance(sig, want)), (
            f"{vector}: {name} decodes to {got!r}, expected {want!r}"
        )


@pytest.mark.parametrize("vector", [v for v in VECTOR_LIST if v.kind == "rx"], ids=str)
def test_commands_encode(
    vector: Vector, databases: dict[str, cantools.database.can.Database]
) -> None:
    db = databases[vector.profile]
    frame_format(db, vector)
    msg = db.get_message_by_frame_id(vector.frame_id)
    values: dict[str, float | int] = {
        name: (value if msg.get_signal_by_name(name).is_float else int(value))
        for name, value in vector.signals.items()
    }
    encoded = msg.encode(values, strict=True)
    assert encoded == vector.data, f"{vector}: cantools {encoded.hex()} != {vector.data.hex()}"
    decoded = msg.decode(vector.data, decode_choices=False)
    for name, want in vector.signals.items():
        got = float(decoded[name])  # type: ignore[arg-type]
        assert math.isclose(got, want, rel_tol=2.0**-24, abs_tol=1e-45), f"{vector}: {name}"


@pytest.mark.parametrize(
    "vector",
    [v for v in VECTOR_LIST if v.kind == "reject" and v.cause == "out_of_range"],
    ids=str,
)
def test_out_of_range_commands_fail_dbc_limits(
    vector: Vector, databases: dict[str, cantools.database.can.Database]
) -> None:
    """The DBC's signal ranges are the emulator's limits: a command it rejects as out of
    range cannot be encoded strictly from the DBC either."""
    db = databases[vector.profile]
    msg = db.get_message_by_frame_id(vector.frame_id)
    decoded = msg.decode(vector.data, decode_choices=False)
    with pytest.raises(cantools.database.EncodeError):
        msg.encode(decoded, strict=True)
    relaxed = msg.encode(decoded, strict=False)
    assert relaxed == vector.data, str(vector)


def test_no_dbc_message_for_rejected_identifiers(
    databases: dict[str, cantools.database.can.Database],
) -> None:
    """Identifiers the emulator rejects as unknown are not commands of the DBC."""
    for v in VECTOR_LIST:
        if v.kind == "reject" and v.cause == "unknown_id":
            db = databases[v.profile]
            ids = {
                (m.frame_id, m.is_extended_frame) for m in db.messages if "CONTROLLER" in m.senders
            }
            assert (v.frame_id, "E" in v.flags) not in ids, str(v)


@pytest.mark.parametrize(
    "vector",
    [v for v in VECTOR_LIST if v.kind == "tx" and v.message.startswith("OUT_")],
    ids=str,
)
def test_the_package_reads_output_frames_as_the_emulator_meant_them(
    vector: Vector, databases: dict[str, cantools.database.can.Database]
) -> None:
    """sixpole_hil's Layout, which knows only the DBC: every output frame decodes to the
    value the emulator was given, NaN included (raw -2^31, which cantools alone reads as
    -214748.3648), saturated values to the range limit; and OutputSignal.raw, which the
    offline plant rounds with, encodes the given values to the very bytes of the vector."""
    db = databases[vector.profile]
    layout = Layout.from_dbc(db)
    msg = db.get_message_by_frame_id(vector.frame_id)
    decoded = layout.decode(msg, vector.data)
    assert set(decoded) == set(vector.signals), str(vector)
    raw: dict[str, int] = {}
    for name, signal_value in vector.signals.items():
        given = vector.inputs.get(name, signal_value)
        want = given if math.isnan(given) else signal_value
        got = decoded[name]
        if math.isnan(want):
            assert math.isnan(got), f"{vector}: {name} reads {got!r}, the emulator sent NaN"
        else:
            sig = msg.get_signal_by_name(name)
            assert math.isclose(got, want, rel_tol=0.0, abs_tol=tolerance(sig, want)), (
                f"{vector}: {name} reads {got!r}, expected {want!r}"
            )
        raw[name] = layout.by_name[name].raw(given)
    encoded = msg.encode(raw, scaling=False, strict=False, padding=False)
    assert encoded == vector.data, f"{vector}: {encoded.hex()} != {vector.data.hex()}"


def test_every_32_bit_output_signal_has_the_nan_marker(
    databases: dict[str, cantools.database.can.Database],
) -> None:
    """For every profile and every output signal (wherever it sits in its frame, classic
    or OUT_ALL), a raw -2^31 in that signal alone reads as NaN and its neighbours as
    their values."""
    for name, db in databases.items():
        layout = Layout.from_dbc(db)
        assert layout.outputs, name
        for sig in layout.outputs:
            msg = db.get_message_by_name(sig.message)
            raw = {s.name: 1 for s in msg.signals}
            raw[sig.name] = -(2**31)
            data = msg.encode(raw, scaling=False, strict=False)
            decoded = layout.decode(msg, data)
            assert math.isnan(decoded[sig.name]), f"{name}: {sig.name} reads {decoded[sig.name]}"
            for other in msg.signals:
                if other.name != sig.name:
                    assert decoded[other.name] == pytest.approx(float(other.scale)), other.name
