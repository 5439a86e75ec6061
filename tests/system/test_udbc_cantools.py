"""The user-DBC profile's signal codec (lib/src/emu/udbc_signal.c) agrees with cantools:
random DBC layouts (both byte orders, signed and unsigned integers of 1..64 bits, float32
and float64, scales and offsets, classic and CAN FD lengths) are built with cantools'
Signal and Message; cantools encodes random values, the C decoder must give the same
physical values, and the C encoder must give the same bytes. The C side runs through
the build's udbc_codec program (tests/unit/emu/udbc_codec.c)."""

from __future__ import annotations

import math
import random
import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path

import cantools
import pytest
from cantools.database.conversion import BaseConversion

SCALES = [1.0, 0.1, 0.01, 0.5, 0.25, 1.0 / 3.0, 0.0625, 2.5, 1e-3, -0.2, 3.75]
OFFSETS = [0.0, -100.0, 12.5, 0.3, 40.0]
ENCODINGS = {"unsigned": 0, "signed": 1, "float32": 2, "float64": 3}
FD_LENGTHS = [12, 16, 20, 24, 32, 48, 64]


@dataclass
class Field:
    signal: cantools.database.can.Signal
    encoding: str
    scale: float
    offset: float

    def spec(self, with_range: bool = False) -> str:
        s = self.signal
        order = 0 if s.byte_order == "big_endian" else 1
        lo, hi = (s.minimum, s.maximum) if with_range else (1.0, 0.0)
        return (
            f"{s.start} {s.length} {order} {ENCODINGS[self.encoding]} "
            f"{self.scale!r} {self.offset!r} {float(lo)!r} {float(hi)!r}"
        )


@pytest.fixture(scope="module")
def codec(sixpole_build: Path) -> Path:
    path = sixpole_build / "tests" / "unit" / "emu" / "udbc_codec"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: build the udbc_codec target")
    return path


def run(codec: Path, lines: list[str]) -> list[str]:
    done = subprocess.run(
        [str(codec)],
        input="".join(line + "\n" for line in lines),
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout.splitlines()
    assert len(out) == len(lines)
    return out


def random_field(rng: random.Random, name: str, length: int) -> Field:
    kind = rng.choice(["unsigned", "signed", "unsigned", "signed", "float32", "float64"])
    if kind.startswith("float") and int(kind[5:]) > length * 8:
        kind = "signed"
    if kind == "float32":
        bits = 32
    elif kind == "float64":
        bits = 64
    else:
        bits = rng.choice([rng.randint(1 if kind == "unsigned" else 2, 64), rng.randint(2, 16)])
    bits = min(bits, length * 8)
    if kind == "signed" and bits < 2:
        kind = "unsigned"
    order = rng.choice(["little_endian", "big_endian"])
    scale = rng.choice(SCALES)
    offset = rng.choice(OFFSETS)
    # the first bit of the field in the order it runs, then the DBC start bit of that
    first = rng.randint(0, length * 8 - bits)
    start = first if order == "little_endian" else (first // 8) * 8 + 7 - first % 8
    conversion = BaseConversion.factory(
        scale=scale, offset=offset, is_float=kind.startswith("float")
    )
    signal = cantools.database.can.Signal(
        name=name,
        start=start,
        length=bits,
        byte_order=order,
        is_signed=kind == "signed",
        conversion=conversion,
    )
    return Field(signal, kind, scale, offset)


def random_message(
    rng: random.Random, index: int
) -> tuple[cantools.database.can.Message, list[Field]]:
    fd = rng.random() < 0.4
    length = rng.choice(FD_LENGTHS) if fd else rng.randint(1, 8)
    fields: list[Field] = []
    for attempt in range(rng.randint(1, 8) * 4):
        candidate = random_field(rng, f"S{attempt}", length)
        try:
            cantools.database.can.Message(
                frame_id=0x100 + index,
                name=f"M{index}",
                length=length,
                signals=[f.signal for f in fields] + [candidate.signal],
                is_fd=fd,
                strict=True,
            )
        except cantools.database.errors.Error:  # overlapping, or outside the message
            continue
        fields.append(candidate)
    message = cantools.database.can.Message(
        frame_id=0x100 + index,
        name=f"M{index}",
        length=length,
        signals=[f.signal for f in fields],
        is_fd=fd,
        strict=True,
    )
    return message, fields


def raw_range(f: Field) -> tuple[int, int]:
    bits = f.signal.length
    if f.encoding == "signed":
        lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    else:
        lo, hi = 0, (1 << bits) - 1
    if bits > 52:
        # keep the raw value where a double's rounding cannot carry it past the range
        lo, hi = lo // 4, hi // 4
    return lo, hi


def random_value(rng: random.Random, f: Field) -> float:
    """A physical value that both sides encode alike: for integers a raw value plus up to
    0.3 of a step (so that no tie of the rounding rules arises), for floats a value a
    float of that width holds."""
    if f.encoding == "float32":
        while True:
            raw = struct.unpack("<f", struct.pack("<I", rng.getrandbits(32)))[0]
            if raw == raw and abs(raw) < 1e30:  # finite, and finite after the scale
                return raw * f.scale + f.offset
    if f.encoding == "float64":
        raw = rng.uniform(-1e6, 1e6) * 10.0 ** rng.randint(-20, 20)
        return raw * f.scale + f.offset
    lo, hi = raw_range(f)
    while True:
        raw = rng.randint(lo, hi)
        delta = rng.uniform(-0.3, 0.3) if f.signal.length <= 52 else 0.0
        value = (raw + delta) * f.scale + f.offset
        # beyond 2^51 the quotient may land on a tie, where the rules differ by design
        # (half away from zero here, half to even in Python)
        q = (value - f.offset) / f.scale
        if q - math.floor(q) != 0.5:
            return value


def as_float(text: str) -> float:
    return float(text)


@pytest.mark.parametrize("seed", range(6))
def test_decoder_and_encoder_match_cantools(codec: Path, seed: int) -> None:
    rng = random.Random(seed)
    decode_lines: list[str] = []
    encode_lines: list[str] = []
    expected: list[tuple[bytes, list[float], list[Field]]] = []
    for index in range(120):
        message, fields = random_message(rng, index)
        values = {f.signal.name: random_value(rng, f) for f in fields}
        data = message.encode(values, scaling=True, padding=False, strict=False)
        physical = message.decode(data, decode_choices=False, scaling=True)
        want = [float(physical[f.signal.name]) for f in fields]
        decode_lines.append(
            f"D {len(data)} {data.hex()} {len(fields)} " + " ".join(f.spec() for f in fields)
        )
        encode_lines.append(
            f"E {len(data)} {len(fields)} "
            + " ".join(f"{f.spec()} {values[f.signal.name]!r}" for f in fields)
        )
        expected.append((bytes(data), want, fields))
    decoded = run(codec, decode_lines)
    encoded = run(codec, encode_lines)
    for (data, want, fields), got_d, got_e in zip(expected, decoded, encoded, strict=True):
        got = [as_float(v) for v in got_d.split()]
        layout = ", ".join(
            f"{f.signal.name} {f.encoding} {f.signal.byte_order} @{f.signal.start}"
            f"|{f.signal.length} ({f.scale}, {f.offset})"
            for f in fields
        )
        assert got == want, f"decode {data.hex()} [{layout}]"
        frame, saturations = got_e.split()
        assert frame == data.hex(), f"encode [{layout}]"
        assert saturations == "0", f"encode [{layout}]"


def test_ranges_and_saturation_against_cantools(codec: Path) -> None:
    """A signal with a DBC range: values inside encode as cantools does; a value beyond it
    is sent as the nearest limit, which cantools then decodes to inside the range."""
    rng = random.Random(99)
    lines: list[str] = []
    cases: list[tuple[Field, float, float, float]] = []
    while len(cases) < 300:
        f = random_field(rng, "S", 8)
        if f.encoding.startswith("float"):
            continue
        lo, hi = raw_range(f)
        if f.signal.length > 52:
            continue
        a, b = sorted(rng.randint(lo, hi) for _ in range(2))
        pa, pb = sorted((a * f.scale + f.offset, b * f.scale + f.offset))
        f.signal.minimum, f.signal.maximum = pa, pb
        outside = pb + (pb - pa + 1.0) * rng.uniform(0.01, 10.0) * rng.choice([1, -1])
        if pa <= outside <= pb:
            continue
        lines.append(f"E 8 1 {f.spec(with_range=True)} {outside!r}")
        cases.append((f, pa, pb, outside))
    out = run(codec, lines)
    for (f, pa, pb, outside), line in zip(cases, out, strict=True):
        frame, saturations = line.split()
        assert saturations == "1"
        message = cantools.database.can.Message(
            frame_id=1, name="M", length=8, signals=[f.signal], strict=True
        )
        value = float(message.decode(bytes.fromhex(frame), scaling=True)["S"])
        limit = pb if outside > pb else pa
        assert value == pytest.approx(limit, rel=1e-12, abs=1e-9), (outside, pa, pb)
