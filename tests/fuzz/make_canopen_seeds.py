"""Writes the seed corpus of fuzz_canopen (tests/fuzz/corpus/canopen/): sequences a master
sends, in the harness's input layout (see the opening comment of fuzz_canopen.c).

    python3 tests/fuzz/make_canopen_seeds.py
"""

from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).resolve().parent / "corpus" / "canopen"
# Positions in fuzz_canopen.c's indices[] table.
INDEX = {0x1006: 3, 0x1017: 6, 0x1802: 15, 0x1A02: 17, 0x2100: 27, 0x6040: 30, 0x6060: 33}


def header(node: int = 1, masses: int = 2, every: int = 1) -> bytes:
    return bytes([node - 1, masses - 1, every - 1])


def sdo(index: int, cmd: int, sub: int = 0, value: bytes = b"") -> bytes:
    return bytes([1, INDEX[index], cmd, sub]) + value.ljust(4, b"\0")


def raw_sdo(cmd: int, payload: bytes) -> bytes:
    """A request whose bytes 1..7 are given (segments): selector >= 0xF0 takes them raw."""
    payload = payload.ljust(7, b"\0")
    return bytes([1, 0xF0, cmd]) + payload


def nmt(cs: int) -> bytes:
    return bytes([3, cs, 1])


SYNC = bytes([4])
STEP = bytes([2])


def enable_cst() -> bytes:
    return (
        nmt(0x01)
        + sdo(0x6060, 0x2F, value=b"\x0a")
        + b"".join(sdo(0x6040, 0x2B, value=bytes([cw, 0])) for cw in (0x06, 0x07, 0x0F))
    )


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    rpdo = bytes([5, 4, 0x0F, 0x00, 0xF4, 0x01, 0, 0, 0, 0])  # controlword 0x0F, 500 per mille
    seeds = {
        "cyclic-synchronous-torque": header() + enable_cst() + (rpdo + SYNC + STEP + STEP) * 4,
        "segmented-label": header()
        + sdo(0x2100, 0x21, value=b"\x0a")
        + raw_sdo(0x00, b"abcdefg")
        + raw_sdo(0x19, b"hij")
        + sdo(0x2100, 0x40)
        + raw_sdo(0x60, b"")
        + raw_sdo(0x70, b""),
        "remap-tpdo3": header(node=5, masses=3)
        + sdo(0x1802, 0x23, 1, (0xC0000385).to_bytes(4, "little"))
        + sdo(0x1A02, 0x2F, 0, b"\0")
        + sdo(0x1A02, 0x23, 1, (0x20000220).to_bytes(4, "little"))
        + sdo(0x1A02, 0x2F, 0, b"\x01")
        + sdo(0x1802, 0x23, 1, (0x40000385).to_bytes(4, "little"))
        + nmt(0x01)
        + (SYNC + STEP) * 3,
        "sync-timeout-and-reset": header()
        + sdo(0x1006, 0x23, value=(10000).to_bytes(4, "little"))
        + enable_cst()
        + SYNC
        + STEP * 20
        + sdo(0x6040, 0x2B, value=b"\0\0")
        + sdo(0x6040, 0x2B, value=b"\x80\0")
        + nmt(0x81)
        + nmt(0x82),
    }
    for name, data in seeds.items():
        (OUT / name).write_bytes(data)


if __name__ == "__main__":
    main()
