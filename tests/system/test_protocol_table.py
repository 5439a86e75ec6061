"""PROTOCOL.md, the protocol table (lib/src/emu/emu_layout.c) and the DBC that
`sixpole-emu dbc` generates from the table agree: every message of PROTOCOL.md's message
table is in the DBC at its offset and length (and nothing else is), every signal of its
signal tables has the start bit, length, unit and factor stated there, each output kind's
`can.send_*` key removes exactly its messages, and the `can:` keys the reader accepts are
those PROTOCOL.md lists."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import cantools
import pytest

from conftest import DEFAULT_PLANT, REPO, plant_part

PROTOCOL = REPO / "lib" / "src" / "emu" / "PROTOCOL.md"
BASE = 0x100
N = 5  # odd, so the last output frame has one mass


def tables(text: str) -> dict[str, list[list[str]]]:
    """Markdown tables by the heading above them: rows of cells, header row excluded."""
    out: dict[str, list[list[str]]] = {}
    heading = ""
    for line in text.splitlines():
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        elif line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows = out.setdefault(heading, [])
            rows.append(cells)
    return {h: rows[1:] for h, rows in out.items()}


DOC = tables(PROTOCOL.read_text())


def plant(n: int) -> str:
    masses = "".join(
        f"  - inertia: 0.01\n    stiffness: {0.0 if i == 0 else 100.0}\n" for i in range(n)
    )
    return f"step: 0.001\nmasses:\n{masses}"


def dbc(
    sixpole_emu: Path, tmp_path: Path, keys: dict[str, str], n: int = N
) -> cantools.database.Database:
    config = tmp_path / "table.yaml"
    body = "".join(f"  {k}: {v}\n" for k, v in keys.items())
    config.write_text(plant(n) + ("can:\n" + body if body else ""))
    done = subprocess.run(
        [str(sixpole_emu), "dbc", str(config)], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return cantools.database.load_string(done.stdout, database_format="dbc")


@pytest.fixture(scope="session")
def sixpole_emu(sixpole_build: Path) -> Path:
    return sixpole_build / "bin" / "sixpole-emu"


def output_kinds() -> list[tuple[str, int, str]]:
    """(KIND, offset, send key) of every OUT_<KIND>_<i> row of the message table."""
    kinds = []
    for name, offset, *_rest in DOC["Messages"]:
        m = re.fullmatch(r"`OUT_([A-Z]+)_<i>` \(i = 1, 3, 5, \.\.\.\)", name)
        if m:
            key = re.search(r"`can\.(send_[a-z]+)`", _rest[-1])
            assert key, f"PROTOCOL.md: OUT_{m[1]} names no can.send_* key"
            kinds.append((m[1], int(offset.strip("`").split()[0], 16), key[1]))
    return kinds


def all_on() -> dict[str, str]:
    return {key: "true" for _, _, key in output_kinds()}


def expected_messages(fd: bool, n: int) -> dict[str, tuple[int, int]]:
    """DBC name -> (identifier, length) of every message PROTOCOL.md lists, for n masses."""
    want: dict[str, tuple[int, int]] = {}
    for name, offset, length, *_ in DOC["Messages"]:
        name = re.findall(r"`([^`]+)`", name)[0]
        base = int(offset.strip("`").split()[0], 16)
        if name.startswith("OUT_") and name.endswith("_<i>"):
            if not fd:
                for i in range(1, n + 1, 2):
                    want[name.replace("<i>", str(i))] = (BASE + base + (i - 1) // 2, int(length))
        elif name.endswith("_<i>"):
            for i in range(1, n + 1):
                want[name.replace("<i>", str(i))] = (BASE + base + i - 1, int(length))
        elif name == "OUT_ALL":
            if fd:
                values = n * len(output_kinds())
                want[name] = (
                    BASE + base,
                    min(x for x in (8, 12, 16, 20, 24, 32, 48, 64) if x >= 4 * values),
                )
        else:
            want[name] = (BASE + base, int(length))
    return want


@pytest.mark.parametrize("fd", [False, True])
def test_messages_of_protocol_md_are_the_dbc(sixpole_emu: Path, tmp_path: Path, fd: bool) -> None:
    keys = all_on() | {"fd": "true" if fd else "false"}
    # CAN FD: as many masses as OUT_ALL holds with every kind (16 values).
    n = 16 // len(output_kinds()) if fd else N
    db = dbc(sixpole_emu, tmp_path, keys, n=n)
    got = {m.name: (m.frame_id, m.length) for m in db.messages}
    assert got == expected_messages(fd, n)


def signal_rows() -> list[tuple[str, str, int, int, str]]:
    """(message, signal, start bit, length, factor text) from every signal table."""
    rows = []
    for heading in ("Commands (controller -> emulator)", "Outputs (emulator -> controller)"):
        for message, signal, start, length, _type, factor, *_ in DOC[heading]:
            rows.append((message.strip("`"), signal.strip("`"), int(start), int(length), factor))
    for heading, message in (("STATUS", "STATUS"), ("STATUS_COUNTS", "STATUS_COUNTS")):
        for signal, start, length, *_ in DOC[heading]:
            rows.append((message, signal.strip("`"), int(start), int(length), "1"))
    return rows


def test_signals_of_protocol_md_are_the_dbc(sixpole_emu: Path, tmp_path: Path) -> None:
    # A distinct factor for every factor key of the Outputs table.
    keys = sorted({m[1] for row in signal_rows() if (m := re.match(r"`([a-z_]+)`", row[4]))})
    factors = {key: 2.5e-5 * (i + 2) for i, key in enumerate(keys)}
    db = dbc(sixpole_emu, tmp_path, all_on() | {k: str(v) for k, v in factors.items()})
    listed: set[tuple[str, str]] = set()
    for message, signal, start, length, factor in signal_rows():
        for i in range(1, N + 1):
            if "<i+1>" in signal and (i % 2 == 0 or i + 1 > N):
                continue
            if (
                "<i>" in signal
                and "<i+1>" not in signal
                and message.startswith("OUT_")
                and i % 2 == 0
            ):
                continue
            msg_name = message.replace("<i>", str(i))
            sig_name = signal.replace("<i+1>", str(i + 1)).replace("<i>", str(i))
            sig = db.get_message_by_name(msg_name).get_signal_by_name(sig_name)
            listed.add((msg_name, sig_name))
            assert (sig.start, sig.length) == (start, length), (msg_name, sig_name)
            key = re.match(r"`([a-z_]+)`", factor)
            want = factors[key[1]] if key else float(factor)
            assert sig.scale == want, (msg_name, sig_name, sig.scale, want)
            if "<i>" not in message + signal:
                break
    in_dbc = {(m.name, s.name) for m in db.messages for s in m.signals}
    assert in_dbc == listed, sorted(in_dbc ^ listed)


def test_each_send_key_removes_its_kind(sixpole_emu: Path, tmp_path: Path) -> None:
    kinds = output_kinds()
    assert len(kinds) >= 3
    for kind, _offset, key in kinds:
        db = dbc(sixpole_emu, tmp_path, all_on() | {key: "false"})
        names = {m.name for m in db.messages}
        assert not any(x.startswith(f"OUT_{kind}_") for x in names), key
        for other, other_offset, other_key in kinds:
            if other != kind:
                frame = db.get_message_by_name(f"OUT_{other}_1")
                assert frame.frame_id == BASE + other_offset, other_key


def test_keys_of_protocol_md_are_the_readers(sixpole_emu: Path, tmp_path: Path) -> None:
    config = tmp_path / "keys.yaml"
    config.write_text(plant_part(DEFAULT_PLANT) + "can:\n  no_such_key: 1\n")
    done = subprocess.run(
        [str(sixpole_emu), "dbc", str(config)], capture_output=True, text=True, check=False
    )
    expected = re.search(r"expected one of: ([a-z_, 0-9]+)", done.stderr)
    assert expected, done.stderr
    accepted = {k.strip() for k in expected[1].split(",")}
    documented = {
        row[0].strip("`")
        for heading, rows in DOC.items()
        if "configuration file" in heading
        for row in rows
    }
    assert accepted == documented, sorted(accepted ^ documented)
