"""Writes the seed corpus of the udbc harness (corpus/udbc/).

The input layout is described at the top of fuzz_udbc.c. Each seed is a short session:
an inverter-style layout (Motorola torque command with an alive counter and a CRC, a
speed message sent back) driven by well-formed frames, steps and each rejection; a
multiplexed message both ways on CAN FD with 29-bit identifiers; float signals; and
tables sp_udbc_check must refuse. Run it again after changing the layout:
python3 tests/fuzz/make_udbc_seeds.py
"""

from __future__ import annotations

import struct
from pathlib import Path

# Selector indices into the harness's tables.
SCALE_1, SCALE_0_1, SCALE_0_01, SCALE_0_5, SCALE_ZERO = 0, 1, 2, 3, 7
OFFSET_0, OFFSET_M100 = 0, 1
RANGE_NONE, RANGE_100, RANGE_10 = 0, 1, 2
PLANT_1, PLANT_1_RPM, PLANT_DEG = 0, 1, 2
PERIOD_1MS, PERIOD_2MS = 0, 1
WATCHDOG_OFF, WATCHDOG_5MS = 0, 1

MOTOROLA, INTEL = 0, 1
UNSIGNED, SIGNED, FLOAT32, FLOAT64 = 0, 1, 2, 3
CONSTANT, INPUT, OUTPUT, COUNTER, CHECKSUM, MUX = 0, 1, 2, 3, 4, 5
NO_MUX = 0xFF
EXTENDED, FD = 1, 2

# plants: 0..2 without angles (1, 2, 3 masses), 3..5 with
THREE_MASS, THREE_MASS_ANGLES = 2, 5


def signal(
    start: int,
    bits: int,
    order: int,
    encoding: int,
    role: int,
    slot: int = 0,
    mux: int = NO_MUX,
    scale: int = SCALE_1,
    offset: int = OFFSET_0,
    rng: int = RANGE_NONE,
    to_plant: int = PLANT_1,
) -> bytes:
    return struct.pack(
        "<HBBBBBbBBBB",
        start,
        bits,
        order,
        encoding,
        role,
        mux,
        slot,
        scale,
        offset,
        rng,
        to_plant,
    )


def message(
    can_id: int,
    length: int,
    to_emulator: int,
    signals: list[bytes],
    flags: int = 0,
    checksum: int = 0,
    trigger: int = 0,
    period: int = PERIOD_1MS,
) -> bytes:
    head = struct.pack(
        "<IBBBBBBB",
        can_id,
        flags,
        length,
        to_emulator,
        checksum,
        trigger,
        period,
        len(signals),
    )
    return head + b"".join(signals)


def table(plant: int, messages: list[bytes], watchdog: int = WATCHDOG_OFF) -> bytes:
    return bytes([plant, len(messages) - 1]) + b"".join(messages) + bytes([watchdog])


def raw_frame(selector: int, flags_xor: int, data: bytes) -> bytes:
    return bytes([0, selector, flags_xor, len(data)]) + data


def step() -> bytes:
    return bytes([1])


def well_formed(selector: int, mux_selector: int, values: list[int]) -> bytes:
    return bytes([2, selector, mux_selector]) + bytes(v & 0xFF for v in values)


def codec(selector: int, raw: int) -> bytes:
    return bytes([3, selector]) + struct.pack("<Q", raw)


INVERTER = [
    message(
        0x10,
        8,
        1,
        [
            signal(7, 16, MOTOROLA, SIGNED, INPUT, 0, scale=SCALE_0_01, rng=RANGE_100),
            signal(23, 16, MOTOROLA, SIGNED, INPUT, 1, scale=SCALE_0_01),
            signal(51, 4, MOTOROLA, UNSIGNED, COUNTER),
            signal(63, 8, MOTOROLA, UNSIGNED, CHECKSUM),
        ],
        checksum=1,
        trigger=1,
    ),
    message(
        0x20,
        8,
        0,
        [
            signal(7, 16, MOTOROLA, SIGNED, OUTPUT, 0, scale=SCALE_0_5, to_plant=PLANT_1_RPM),
            signal(52, 4, INTEL, UNSIGNED, COUNTER),
            signal(56, 8, INTEL, UNSIGNED, CHECKSUM),
        ],
        checksum=1,
        period=PERIOD_2MS,
    ),
]

MUXED = [
    message(
        0x1ABCDE0,
        12,
        1,
        [
            signal(0, 8, INTEL, UNSIGNED, MUX),
            signal(8, 24, INTEL, SIGNED, INPUT, 2, mux=0, scale=SCALE_0_01),
            signal(8, 32, INTEL, FLOAT32, INPUT, 3, mux=1, rng=RANGE_10),
        ],
        flags=EXTENDED | FD,
    ),
    message(
        0x1ABCDE1,
        16,
        0,
        [
            signal(0, 64, INTEL, FLOAT64, OUTPUT, 4, mux=5),
            signal(32, 32, INTEL, FLOAT32, OUTPUT, 3, mux=3),
            signal(0, 32, INTEL, SIGNED, OUTPUT, 9, mux=3, scale=SCALE_0_01, to_plant=PLANT_DEG),
            signal(64, 8, INTEL, UNSIGNED, MUX),
            signal(72, 3, INTEL, UNSIGNED, COUNTER),
        ],
        flags=EXTENDED | FD,
    ),
]

SESSION = [well_formed(0, 0, [100, -20, 0, 0])] + [step()] * 3
SEEDS: dict[str, bytes] = {
    "inverter-session": table(THREE_MASS, INVERTER, WATCHDOG_5MS)
    + b"".join(SESSION)
    + well_formed(0, 0, [-100, 50, 0, 0])
    + b"".join([step()] * 8)
    + well_formed(0, 0, [1, 1, 0, 0]),
    "inverter-rejections": table(THREE_MASS, INVERTER)
    + well_formed(0, 0, [10, 10, 0, 0])
    + raw_frame(0, 0, bytes(8))  # bad checksum
    + raw_frame(0, 0, bytes(7))  # wrong length
    + raw_frame(0, FD, bytes(8))  # FD for a classic message
    + raw_frame(0, EXTENDED, bytes(8))  # the other identifier kind
    + raw_frame(0xFF, 0, struct.pack("<I", 0x123) + bytes(8)),  # unknown identifier
    "inverter-codec": table(THREE_MASS, INVERTER)
    + codec(0, 0x0123456789ABCDEF)
    + codec(4, 0xFFFFFFFFFFFFFFFF)
    + codec(6, 0x8000),
    "muxed-fd-extended": table(THREE_MASS_ANGLES, MUXED)
    + well_formed(0, 1, [0, 77, 5])
    + well_formed(0, 2, [0, 77, 5])
    + raw_frame(0, 0, bytes([7]) + bytes(11))  # a multiplexer value nothing uses
    + b"".join([step()] * 3)
    + codec(3, 0x3FF0000000000000),
    "bad-overlap": table(
        THREE_MASS,
        [
            message(
                0x10,
                8,
                1,
                [signal(0, 16, INTEL, UNSIGNED, INPUT), signal(8, 8, INTEL, UNSIGNED, INPUT, 1)],
            )
        ],
    ),
    "bad-checksum-signal": table(
        THREE_MASS, [message(0x10, 8, 1, [signal(3, 8, INTEL, UNSIGNED, CHECKSUM)], checksum=1)]
    ),
    "bad-angle-slot": table(
        THREE_MASS, [message(0x20, 8, 0, [signal(0, 32, INTEL, SIGNED, OUTPUT, 9)])]
    ),
    "bad-zero-scale": table(
        THREE_MASS, [message(0x10, 8, 1, [signal(0, 8, INTEL, UNSIGNED, INPUT, scale=SCALE_ZERO)])]
    ),
}


def main() -> None:
    out = Path(__file__).resolve().parent / "corpus" / "udbc"
    out.mkdir(parents=True, exist_ok=True)
    for name, data in SEEDS.items():
        (out / name).write_bytes(data)


if __name__ == "__main__":
    main()
