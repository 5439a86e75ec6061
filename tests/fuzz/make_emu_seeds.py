"""Writes the seed corpus of the emu_receive harnesses (corpus/emu_receive/).

The input layout is described at the top of fuzz_emu_receive.c. Each seed is a short,
meaningful session: a well-formed command sequence, each rejection the protocol defines,
the watchdog, CONTROL, CAN FD with 29-bit identifiers, and a configuration sp_emu_init
must reject. Run it again after changing the layout: python3 tests/fuzz/make_emu_seeds.py
"""

from __future__ import annotations

import struct
from pathlib import Path

# Indices into the harness's table of plausible values.
V_1E_4, V_0_5, V_10, V_1E3, V_0_1, V_ZERO = 0, 2, 4, 5, 10, 6

EXTENDED, FD, SPEED, ELASTIC, SHAFT, LOCKSTEP = 1, 2, 4, 8, 16, 32

OFS_W0, OFS_CONTROL = 0x40, 0x41

# The harness's plant sizes (sizes[] in fuzz_emu_receive.c); byte 0 indexes them.
SIZES = [1, 2, 3, 4, 5, 6, 7, 8, 31, 32, 63, 64]


def header(
    masses: int,
    bits: int,
    base_id: int,
    output_every: int = 1,
    fields: tuple[int | float, ...] = (V_1E_4, V_1E_4, V_10, V_1E3, V_0_1, V_ZERO),
) -> bytes:
    """Plant size, profile bits, base identifier, K and the six numeric fields (a table
    index, or a float written as raw IEEE bits behind selector 0xF0)."""
    out = struct.pack("<BBIb", SIZES.index(masses), bits, base_id, output_every)
    for f in fields:
        out += bytes([f]) if isinstance(f, int) else b"\xf0" + struct.pack("<d", f)
    return out


def frame(can_id: int, data: bytes, flags: int = 0, length: int = 8) -> bytes:
    """A raw frame op: identifier, flags, length and 8 data bytes."""
    return struct.pack("<BIBB", 0, can_id, flags, length) + data.ljust(8, b"\0")[:8]


def command(value: float, counter: int, base_id: int, slot: int, flags: int = 0) -> bytes:
    """A raw command frame: float32 value and counter (slot 0.. for CMD_TORQUE_i)."""
    return frame(base_id + slot, struct.pack("<fB", value, counter), flags)


def encoded(which: int, value: float, counter: int) -> bytes:
    """An op that lets the library encode the command (which = mass - 1, or n for w0)."""
    return struct.pack("<BBfB", 3, which, value, counter)


STEP = b"\x02"


def seeds() -> dict[str, bytes]:
    base = 0x100
    control_on = frame(base + OFS_CONTROL, b"\x02")
    return {
        "commands-two-mass": header(2, SPEED | ELASTIC, base)
        + control_on
        + encoded(0, 1.5, 1)
        + STEP
        + encoded(1, -0.5, 1)
        + encoded(2, 3.0, 1)
        + encoded(0, 2.0, 2)
        + STEP * 3,
        "rejections": header(3, SPEED, base)
        + command(1.0, 5, base, 0)
        + command(1.0, 5, base, 0)  # counter repeated
        + command(1.0, 4, base, 0)  # counter stale
        + command(float("nan"), 6, base, 0)
        + command(1e6, 6, base, 0)  # beyond torque_limit_nm
        + frame(base, b"\0" * 8, length=7)  # wrong length
        + frame(base, b"\0" * 8, flags=8)  # remote
        + frame(base, b"\0" * 8, flags=2)  # FD in a classic profile
        + frame(base + 0x30, b"\0" * 8)  # unknown offset
        + frame(base, b"\0" * 8, flags=1)  # 29-bit in an 11-bit profile
        + STEP,
        "watchdog-lockstep": header(1, SPEED | SHAFT | LOCKSTEP, base, 2)
        + encoded(0, 4.0, 9)
        + STEP * 12
        + encoded(0, 4.0, 10)
        + STEP,
        "control-reset": header(2, SPEED, base)
        + encoded(0, 1.0, 1)
        + STEP * 2
        + frame(base + OFS_CONTROL, b"\x03")
        + encoded(0, 1.0, 1)
        + STEP,
        "fd-extended-eight-mass": header(8, EXTENDED | FD | SPEED | ELASTIC | SHAFT, 0x1800000)
        + encoded(0, 0.25, 1)
        + command(2.0, 1, 0x1800000, OFS_W0, flags=EXTENDED | FD)
        + frame(0x1800000 + OFS_CONTROL, b"\x02", flags=EXTENDED | FD)
        + STEP * 2,
        "sixty-four-masses": header(64, SPEED | ELASTIC | SHAFT, base)
        + encoded(63, 1.0, 1)
        + encoded(64, -2.0, 1)
        + encoded(0, 0.5, 1)
        + STEP
        + command(1.0, 2, base, 63),
        "bad-config-nan-factor": header(
            2, SPEED, base, 1, (V_1E_4, float("nan"), V_10, V_1E3, V_0_1, V_ZERO)
        ),
        "bad-config-output-every": header(2, SPEED, base, 0),
        "watchdog-torque-beyond-limit": header(
            2, SPEED, base, 1, (V_1E_4, V_1E_4, V_0_5, V_1E3, V_0_1, V_10)
        ),
    }


def main() -> None:
    out = Path(__file__).resolve().parent / "corpus" / "emu_receive"
    out.mkdir(parents=True, exist_ok=True)
    for name, data in seeds().items():
        (out / name).write_bytes(data)


if __name__ == "__main__":
    main()
