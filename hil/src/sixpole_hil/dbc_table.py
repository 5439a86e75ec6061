"""`sixpole-dbc-table`: a user's DBC as a neutral description of every message and signal,
in JSON, for `sixpole-emu` (profile `dbc`), which reads it with libyaml and resolves the
`can:` mapping against it. cantools reads the DBC; nothing else here interprets DBC text.

    sixpole-dbc-table inverter.dbc            # JSON on stdout
    sixpole-dbc-table inverter.dbc -o t.json

The description (`"format": "sixpole-dbc-table"`, `"version": 1`) holds, per message: name,
frame_id, extended, fd, length (bytes), cycle_time_ms (GenMsgCycleTime, or null), senders,
line; per signal: name, start_bit (as written in the DBC: the least significant bit for
little_endian, the most significant bit for big_endian, as cantools keeps it), length,
byte_order (little_endian | big_endian), signed, float (SIG_VALTYPE_), scale, offset,
minimum and maximum (null when the DBC states none, its [0|0]), unit, initial (the physical
GenSigStartValue, or null) and raw_initial, multiplexer (the message's switch),
multiplexer_signal and multiplexer_ids (the switch values it is present under, or null:
always present), line. `line` is the 1-based line of the message's BO_ or the signal's SG_
in the file, found by name in the text (cantools keeps no line numbers); null when not
found.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cantools
from cantools.database.can import Database, Message, Signal

from sixpole_hil.errors import DbcError

FORMAT = "sixpole-dbc-table"
VERSION = 1

_BO = re.compile(r"^\s*BO_\s+(?P<id>\d+)\s+(?P<name>\w+)\s*:")
_SG = re.compile(r"^\s*SG_\s+(?P<name>\w+)\b")


def _number(value: float | None) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"not a finite number: {v}")
    return v


def _source_lines(text: str) -> dict[tuple[str, str | None], int]:
    """Lines of BO_ (key (message, None)) and SG_ (key (message, signal)), 1-based."""
    lines: dict[tuple[str, str | None], int] = {}
    current: str | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        bo = _BO.match(line)
        if bo is not None:
            current = bo.group("name")
            lines.setdefault((current, None), number)
            continue
        sg = _SG.match(line)
        if sg is not None and current is not None:
            lines.setdefault((current, sg.group("name")), number)
        elif line.strip() and not line[:1].isspace():
            current = None
    return lines


def _initial(sig: Signal) -> float | None:
    """The physical start value: cantools gives it decoded, possibly as a named value."""
    if sig.raw_initial is None:
        return None
    return _number(float(sig.raw_initial) * float(sig.scale) + float(sig.offset))


def _signal(sig: Signal, message: str, lines: dict[tuple[str, str | None], int]) -> dict[str, Any]:
    ids = sig.multiplexer_ids
    return {
        "name": sig.name,
        "start_bit": int(sig.start),
        "length": int(sig.length),
        "byte_order": sig.byte_order,
        "signed": bool(sig.is_signed),
        "float": bool(sig.is_float),
        "scale": _number(sig.scale),
        "offset": _number(sig.offset),
        "minimum": _number(sig.minimum),
        "maximum": _number(sig.maximum),
        "unit": sig.unit or "",
        "initial": _initial(sig),
        "raw_initial": None if sig.raw_initial is None else _number(float(sig.raw_initial)),
        "multiplexer": bool(sig.is_multiplexer),
        "multiplexer_signal": sig.multiplexer_signal,
        "multiplexer_ids": None if ids is None else [int(i) for i in ids],
        "line": lines.get((message, sig.name)),
    }


def _message(msg: Message, lines: dict[tuple[str, str | None], int]) -> dict[str, Any]:
    return {
        "name": msg.name,
        "frame_id": int(msg.frame_id),
        "extended": bool(msg.is_extended_frame),
        "fd": bool(msg.is_fd),
        "length": int(msg.length),
        "cycle_time_ms": _number(msg.cycle_time),
        "senders": list(msg.senders),
        "line": lines.get((msg.name, None)),
        "signals": [_signal(s, msg.name, lines) for s in msg.signals],
    }


def describe(path: str | Path, strict: bool = False) -> dict[str, Any]:
    """The description of the DBC at `path` (see the module text). Raises DbcError
    (sixpole_hil.errors) naming the file when it cannot be read, is not a DBC, or holds a
    non-finite number. `strict` makes cantools refuse overlapping signals and signals
    outside their message (sixpole-emu checks the messages it uses either way)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="cp1252")
    except OSError as exc:
        raise DbcError(f"{p}: {exc.strerror or exc}") from exc
    try:
        db = cantools.database.load_string(text, database_format="dbc", strict=strict)
    except Exception as exc:  # cantools raises several kinds; each names the problem
        raise DbcError(f"{p}: not a readable DBC: {exc}") from exc
    if not isinstance(db, Database):
        raise DbcError(f"{p}: not a CAN database")
    lines = _source_lines(text)
    try:
        messages = [_message(m, lines) for m in db.messages]
    except ValueError as exc:
        raise DbcError(f"{p}: {exc}") from exc
    return {"format": FORMAT, "version": VERSION, "dbc": str(p), "messages": messages}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="sixpole-dbc-table",
        description="Describe every message and signal of a DBC file as JSON (for "
        "sixpole-emu's dbc profile). Exit status 0, or 1 when the DBC cannot be read.",
    )
    parser.add_argument("dbc", help="the DBC file")
    parser.add_argument("-o", "--output", help="write the JSON here instead of stdout")
    parser.add_argument(
        "--strict",
        action="store_true",
        help="refuse overlapping signals and signals outside their message (cantools strict)",
    )
    args = parser.parse_args(argv)
    try:
        text = json.dumps(describe(args.dbc, strict=args.strict), indent=1, allow_nan=False)
    except DbcError as exc:
        print(f"sixpole-dbc-table: {exc}", file=sys.stderr)
        return 1
    if args.output is None:
        sys.stdout.write(text + "\n")
        return 0
    try:
        Path(args.output).write_text(text + "\n")
    except OSError as exc:
        print(f"sixpole-dbc-table: {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
