"""The dbc profile's host side without CAN: `sixpole-dbc-table` (the DBC as JSON, through
cantools) on DBCs written here, and `sixpole-emu check CONFIG`, which lists every problem
of a mapping with file, line and key, or summarises a clean one. The DBCs, mappings and
plants are the tests' own, not the repository's example: Intel and Motorola, signed and
unsigned, float32 and float64, 29-bit identifiers, CAN FD lengths, multiplexing."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cantools
import pytest

from sixpole_hil.dbc_table import describe
from sixpole_hil.emulator import dbc_tool, emulator_environment

FD_FORMAT = (
    'BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG",'
    '"reserved","reserved","reserved","reserved","reserved","reserved","reserved",'
    '"reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";\n'
    'BA_DEF_DEF_ "VFrameFormat" "StandardCAN";\n'
)

DBC = (
    """\
VERSION ""

NS_ :

BS_:

BU_: PLC AXIS

BO_ 290 AxisCmd: 8 PLC
 SG_ SetTorque : 7|16@0- (0.05,0) [-100|100] "Nm" AXIS
 SG_ LoadSet : 16|12@1+ (0.1,-200) [-200|209.5] "N.m" AXIS
 SG_ Life : 28|4@1+ (1,0) [0|15] "" AXIS
 SG_ Tick : 32|16@1+ (1,0) [0|65535] "" AXIS
 SG_ Check : 56|8@1+ (1,0) [0|255] "" AXIS

BO_ 2348810241 AxisFb: 64 AXIS
 SG_ SpeedRpm : 0|32@1- (1,0) [0|0] "rpm" PLC
 SG_ SpeedRaw : 39|16@0+ (0.5,0) [0|100] "rad/s" PLC
 SG_ Position : 64|64@1- (1,0) [0|0] "deg" PLC
 SG_ Torque : 135|8@0- (1,0) [-100|100] "Nm" PLC
 SG_ Temp : 136|8@1+ (1,-40) [-40|215] "degC" PLC
 SG_ Velocity : 144|16@1- (0.1,0) [0|0] "km/h" PLC

BO_ 512 Paged: 8 AXIS
 SG_ Sel M : 0|2@1+ (1,0) [0|3] "" PLC
 SG_ PageA m0 : 8|16@1- (0.01,0) [0|0] "rad/s" PLC
 SG_ PageB m1 : 8|16@1- (0.01,0) [0|0] "Nm" PLC
 SG_ Both m2 : 24|8@1+ (1,0) [0|0] "" PLC

BO_ 768 Unused: 2 PLC
 SG_ Flag : 0|1@1+ (1,0) [0|1] "" AXIS
 SG_ Overlap : 0|8@1+ (1,0) [0|255] "" AXIS

BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ SG_ "GenSigStartValue" INT 0 65535;
"""
    + FD_FORMAT
    + """\
BA_ "GenMsgCycleTime" BO_ 2348810241 4;
BA_ "GenMsgCycleTime" BO_ 512 10;
BA_ "VFrameFormat" BO_ 2348810241 15;
BA_ "GenSigStartValue" SG_ 2348810241 Temp 65;
SIG_VALTYPE_ 2348810241 SpeedRpm : 1;
SIG_VALTYPE_ 2348810241 Position : 2;
SG_MUL_VAL_ 512 Both Sel 2-3;
"""
)

PLANT = """\
step: 0.001
masses:
  - inertia: 0.01
    friction: 0.001
  - inertia: 0.03
    stiffness: 500.0
    damping: 0.2
"""


def line_of(text: str, fragment: str) -> int:
    """1-based line of the first line of text holding fragment."""
    for number, line in enumerate(text.splitlines(), start=1):
        if fragment in line:
            return number
    raise AssertionError(f"{fragment!r} not in the text")


@pytest.fixture
def emu(sixpole_build: Path) -> Path:
    binary = sixpole_build / "bin" / "sixpole-emu"
    assert binary.is_file(), f"{binary} is missing: build the sixpole-emu target"
    return binary


def check(
    emu: Path, config: Path, env: Mapping[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(emu), "check", str(config)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        env=dict(env) if env is not None else emulator_environment(),
    )


def write(tmp_path: Path, can: str, dbc: str = DBC, plant: str = PLANT) -> tuple[Path, str]:
    (tmp_path / "axis.dbc").write_text(dbc)
    text = plant + "can:\n  profile: dbc\n  dbc: axis.dbc\n" + can
    config = tmp_path / "axis.yaml"
    config.write_text(text)
    return config, text


# --- sixpole-dbc-table ------------------------------------------------------------------


def test_tool_describes_every_message_and_signal_as_written(tmp_path: Path) -> None:
    path = tmp_path / "axis.dbc"
    path.write_text(DBC)
    tool = dbc_tool()
    assert tool is not None, "sixpole-dbc-table is not installed (scripts/setup)"
    proc = subprocess.run(
        [str(tool), str(path)], capture_output=True, text=True, check=False, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    table = json.loads(proc.stdout)
    assert table == describe(path)
    assert (table["format"], table["version"]) == ("sixpole-dbc-table", 1)
    msgs = {m["name"]: m for m in table["messages"]}
    assert list(msgs) == ["AxisCmd", "AxisFb", "Paged", "Unused"]

    cmd, fb, paged = msgs["AxisCmd"], msgs["AxisFb"], msgs["Paged"]
    assert (cmd["frame_id"], cmd["extended"], cmd["fd"], cmd["length"]) == (290, False, False, 8)
    assert cmd["cycle_time_ms"] is None and cmd["senders"] == ["PLC"]
    # 2348810241 = 0x80000000 | 0x0C000001: the DBC's flag for a 29-bit identifier.
    assert (fb["frame_id"], fb["extended"], fb["fd"], fb["length"]) == (0x0C000001, True, True, 64)
    assert fb["cycle_time_ms"] == 4.0 and paged["cycle_time_ms"] == 10.0
    assert cmd["line"] == line_of(DBC, "BO_ 290 AxisCmd") and fb["line"] == line_of(DBC, "AxisFb")

    sig = {(m["name"], s["name"]): s for m in table["messages"] for s in m["signals"]}
    # The start bit as written: Motorola's is its most significant bit.
    expect: dict[str, tuple[Any, ...]] = {
        "SetTorque": (7, 16, "big_endian", True, False, 0.05, 0.0, -100.0, 100.0, "Nm"),
        "LoadSet": (16, 12, "little_endian", False, False, 0.1, -200.0, -200.0, 209.5, "N.m"),
        "SpeedRpm": (0, 32, "little_endian", True, True, 1.0, 0.0, None, None, "rpm"),
        "SpeedRaw": (39, 16, "big_endian", False, False, 0.5, 0.0, 0.0, 100.0, "rad/s"),
        "Position": (64, 64, "little_endian", True, True, 1.0, 0.0, None, None, "deg"),
        "Torque": (135, 8, "big_endian", True, False, 1.0, 0.0, -100.0, 100.0, "Nm"),
    }
    msg_of = {"SetTorque": "AxisCmd", "LoadSet": "AxisCmd"}
    keys = ("start_bit", "length", "byte_order", "signed", "float", "scale", "offset")
    keys = (*keys, "minimum", "maximum", "unit")
    for name, want in expect.items():
        s = sig[(msg_of.get(name, "AxisFb"), name)]
        assert tuple(s[k] for k in keys) == want, name
        assert s["line"] == line_of(DBC, f"SG_ {name} ")
    temp = sig[("AxisFb", "Temp")]
    assert (temp["raw_initial"], temp["initial"]) == (65.0, 25.0)
    assert sig[("AxisCmd", "Life")]["initial"] is None
    assert sig[("Paged", "Sel")]["multiplexer"] is True
    assert sig[("Paged", "PageA")]["multiplexer_ids"] == [0]
    assert sig[("Paged", "PageB")]["multiplexer_signal"] == "Sel"
    assert sorted(sig[("Paged", "Both")]["multiplexer_ids"]) == [2, 3]
    assert sig[("AxisCmd", "Tick")]["multiplexer_ids"] is None


def test_tool_agrees_with_cantools_on_a_dbc_it_did_not_write(tmp_path: Path) -> None:
    """The repository's inverter DBC, read back: every number equals cantools' own
    reading of the file (the description adds nothing and loses nothing)."""
    path = Path(__file__).resolve().parents[2] / "examples" / "inverter.dbc"
    table = describe(path)
    db = cantools.database.load_file(path, strict=False)
    assert isinstance(db, cantools.database.can.Database)
    assert [m["name"] for m in table["messages"]] == [m.name for m in db.messages]
    for m in table["messages"]:
        msg = db.get_message_by_name(m["name"])
        assert m["frame_id"] == msg.frame_id and m["length"] == msg.length
        assert m["cycle_time_ms"] == msg.cycle_time
        for s in m["signals"]:
            ref = msg.get_signal_by_name(s["name"])
            assert (s["start_bit"], s["length"], s["scale"], s["offset"]) == (
                ref.start,
                ref.length,
                ref.scale,
                ref.offset,
            )
            assert s["byte_order"] == ref.byte_order and s["signed"] == ref.is_signed


@pytest.mark.parametrize(
    ("content", "why"),
    [(None, "No such file"), ("BO_ this is : not a DBC\n", "not a readable DBC")],
)
def test_tool_errors_name_the_file(tmp_path: Path, content: str | None, why: str) -> None:
    path = tmp_path / "broken.dbc"
    if content is not None:
        path.write_text(content)
    tool = dbc_tool()
    assert tool is not None
    proc = subprocess.run([str(tool), str(path)], capture_output=True, text=True, check=False)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.startswith(f"sixpole-dbc-table: {path}") and why in proc.stderr


# --- sixpole-emu check --------------------------------------------------------------------

CLEAN = """\
  inputs:
    SetTorque: {to: tau_1}
    LoadSet: {to: tau_2, scale: -1.0}
  outputs:
    SpeedRpm: {from: w_1}
    Position: {from: theta_2}
    Torque: {from: M_2, expect: 90.0}
    PageA: {from: w_2}
    PageB: {from: Mc_2}
  counters:
    AxisCmd: {signal: Life}
  checksums:
    AxisCmd: {signal: Check}
  expect: {w: 200.0}
"""


def test_check_summarises_a_clean_mapping(emu: Path, tmp_path: Path) -> None:
    config, _ = write(tmp_path, CLEAN)
    proc = check(emu, config)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert f"3 of the 4 messages of {tmp_path / 'axis.dbc'} mapped" in out
    assert "AxisCmd 0x122, 8 bytes, received, lockstep trigger and watchdog feed" in out
    assert "AxisFb 0xC000001 (29-bit) CAN FD, 64 bytes, sent every 0.004 s" in out
    assert "Paged 0x200, 8 bytes, sent every 0.01 s" in out
    # Units by name: Nm and N.m are N m; rpm is 2 pi / 60 rad/s; deg is pi / 180 rad.
    assert re.search(r"SetTorque +input -> tau_1: value \[Nm\] x 1\n", out)
    assert re.search(r"LoadSet +input -> tau_2: value \[N\.m\] x -1\n", out)
    rpm = float(re.search(r"SpeedRpm .* w_1 / ([0-9.e+-]+)", out).group(1))  # type: ignore[union-attr]
    deg = float(re.search(r"Position .* theta_2 / ([0-9.e+-]+)", out).group(1))  # type: ignore[union-attr]
    assert math.isclose(rpm, 2 * math.pi / 60, rel_tol=1e-9)
    assert math.isclose(deg, math.pi / 180, rel_tol=1e-9)
    # Sent messages carry every signal: unmapped ones at their start value; received
    # ones only what is mapped. The multiplexed pages each under their value.
    assert re.search(r"Temp +constant 25 ", out) and re.search(r"Velocity +constant 0 ", out)
    assert "Tick" not in out
    assert re.search(r"PageA +output \(multiplexer value 0\)", out)
    assert re.search(r"PageB +output \(multiplexer value 1\)", out)
    assert re.search(r"Sel +multiplexer switch", out) and "Both" not in out
    assert "Life                     alive counter" in out and "checksum" in out
    assert "note: can.outputs.Position (theta_2): range not checked" in out


def test_check_lists_every_problem_with_file_line_and_key(emu: Path, tmp_path: Path) -> None:
    can = """\
  inputs:
    SetTorqe: {to: tau_1}
    LoadSet: {to: tau_3}
    Tick: {to: w_0, unit: furlong/s}
    AxisCmd.Life: {to: tau_2}
    Unused.Overlap: {to: w_0}
  outputs:
    SpeedRpm: {from: w_1}
    SpeedRaw: {from: w_2}
    Velocity: {from: w_1}
    Torque: {from: M_2, expect: [-50, 150]}
    Both: {from: Mc_2}
    Flag: {from: Mc_1}
    Sel: {from: M_1}
    PageA: {from: w_2, scal: 2}
  counters:
    AxisCmnd: {signal: Life}
    AxisFb: {signal: Velocity}
    AxisCmd: {signal: Life}
  checksums:
    AxisCmd: {signal: Tick}
  expect: {w: 120.0}
"""
    config, text = write(tmp_path, can)
    proc = check(emu, config)
    assert proc.returncode == 1
    lines = proc.stderr.splitlines()
    assert lines[-1] == f"sixpole-emu check: {config}: {len(lines) - 1} problems", lines[-1]
    where = f"{config}:"

    def problem(fragment: str, key: str, *words: str) -> None:
        at = line_of(text, fragment)
        found = [x for x in lines if x.startswith(f"{where}{at}: {key}: ")]
        assert found, f"no problem at line {at} for {key}; got:\n{proc.stderr}"
        assert any(all(w in x for w in words) for x in found), f"{words} not in {found}"

    problem("SetTorqe:", "can.inputs.SetTorqe", "no signal 'SetTorqe'", "did you mean SetTorque")
    problem("LoadSet: {to: tau_3}", "can.inputs.LoadSet", "'tau_3': the plant has masses 1 to 2")
    problem("furlong", "can.inputs.Tick", "unit 'furlong/s' does not convert to w_0", "rpm")
    problem(
        "AxisCmd: {signal: Life}",
        "can.counters.AxisCmd",
        "already mapped by can.inputs.AxisCmd.Life",
    )
    # A float32 in rpm holds any speed; 16 bits of 0.5 rad/s from 0 to 100 hold no
    # negative one, and not 120 either.
    problem("SpeedRaw:", "can.outputs.SpeedRaw", "w_2 from -120 to 120 rad/s", "0 to 100 rad/s")
    problem("Velocity:", "can.outputs.Velocity", "the DBC's unit 'km/h'", "give unit:")
    problem("Torque: {", "can.outputs.Torque", "M_2 from -50 to 150", "-100 to 100 Nm")
    problem("Both:", "can.outputs.Both", "under 2 multiplexer values of Sel", "exactly one")
    problem("Flag:", "can.outputs.Flag", "message Unused would be both received and sent")
    problem("Sel:", "can.outputs.Sel", "multiplexer switch")
    problem("scal: 2", "can.outputs.PageA.scal", "unknown key")
    problem("AxisCmnd:", "can.counters.AxisCmnd", "no message 'AxisCmnd'", "did you mean AxisCmd")
    problem("AxisFb: {signal: Vel", "can.counters.AxisFb.signal", "unsigned integer of 2 to 8")
    problem("{signal: Tick}", "can.checksums.AxisCmd.signal", "8-bit signal", "16 bits")
    assert not any("SpeedRpm" in x for x in lines), "a float32 rpm signal holds 120 rad/s"
    # sixpole-emu run refuses the same configuration before it touches CAN.
    run = subprocess.run(
        [str(emu), "run", str(config), "--interface", "nosuchcan0"],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
        env=emulator_environment(),
    )
    assert run.returncode == 1 and "SetTorqe" in run.stderr and "nosuchcan0" not in run.stderr


def test_check_ambiguous_name_and_missing_period(emu: Path, tmp_path: Path) -> None:
    dbc = DBC.replace("SG_ Torque : 135|8@0-", "SG_ SetTorque : 135|8@0-").replace(
        'BA_ "GenMsgCycleTime" BO_ 512 10;\n', ""
    )
    can = "  inputs:\n    SetTorque: {to: tau_1}\n  outputs:\n    PageA: {from: w_1}\n"
    config, text = write(tmp_path, can, dbc=dbc)
    proc = check(emu, config)
    assert proc.returncode == 1
    at = line_of(text, "SetTorque:")
    assert f"{config}:{at}: can.inputs.SetTorque: signal 'SetTorque' is in several messages" in (
        proc.stderr
    )
    assert "(AxisCmd, AxisFb): write it as Message.SetTorque" in proc.stderr
    at = line_of(text, "PageA:")
    want = f"{config}:{at}: can.outputs.PageA: message Paged, which the emulator sends, has no"
    assert want + " GenMsgCycleTime" in proc.stderr
    assert "can.periods.Paged" in proc.stderr
    # Both fixed: Message.Signal and a period of its own.
    fixed = can.replace("SetTorque:", "AxisCmd.SetTorque:") + "  periods: {Paged: 0.02}\n"
    config, _ = write(tmp_path, fixed, dbc=dbc)
    proc = check(emu, config)
    assert proc.returncode == 0, proc.stderr
    assert "Paged 0x200, 8 bytes, sent every 0.02 s" in proc.stdout


def test_check_reports_what_the_layout_check_refuses(emu: Path, tmp_path: Path) -> None:
    """Two signals of a sent message that share bits: the table check of the library
    refuses it, named at the mapping entry of the message."""
    can = "  inputs:\n    SetTorque: {to: tau_1}\n  outputs:\n    Overlap: {from: w_1}\n"
    can += "  periods: {Unused: 0.01}\n"
    config, text = write(tmp_path, can)
    proc = check(emu, config)
    assert proc.returncode == 1
    at = line_of(text, "Overlap:")
    want = f"{config}:{at}: can.outputs.Overlap: signal Overlap of message Unused: the layout"
    assert want + " check refuses it (overlap: bits shared with another signal" in proc.stderr


def test_check_without_the_tool_says_how_to_install_it(emu: Path, tmp_path: Path) -> None:
    config, text = write(tmp_path, CLEAN)
    env = {k: v for k, v in os.environ.items() if k != "SIXPOLE_DBC_TOOL"}
    env["PATH"] = "/nonexistent"
    proc = check(emu, config, env)
    at = line_of(text, "dbc: axis.dbc")
    assert proc.returncode == 1
    assert f"{config}:{at}: can.dbc: the DBC reader sixpole-dbc-table is not on PATH" in (
        proc.stderr
    )
    assert "scripts/setup" in proc.stderr and "pip install ./hil" in proc.stderr
    env["SIXPOLE_DBC_TOOL"] = str(tmp_path / "no-such-tool")
    proc = check(emu, config, env)
    assert proc.returncode == 1 and "no-such-tool" in proc.stderr, proc.stderr
    assert "SIXPOLE_DBC_TOOL" in proc.stderr


def test_check_missing_dbc_and_keys_of_another_profile(emu: Path, tmp_path: Path) -> None:
    config = tmp_path / "gone.yaml"
    text = PLANT + "can:\n  profile: dbc\n  dbc: gone.dbc\n"
    config.write_text(text)
    proc = check(emu, config)
    assert proc.returncode == 1
    assert (
        f"{config}:{line_of(text, 'gone.dbc')}: can.dbc: {tmp_path / 'gone.dbc'}: No such file"
        in (proc.stderr)
    )
    native = tmp_path / "native.yaml"
    native.write_text(PLANT + "can:\n  inputs:\n    X: {to: tau_1}\n")
    proc = check(emu, native)
    assert proc.returncode == 1
    assert "can.inputs: a key of profile dbc (this configuration's profile is native)" in (
        proc.stderr
    )
    # A native configuration that is fine passes check too.
    native.write_text(PLANT)
    proc = check(emu, native)
    assert proc.returncode == 0 and "valid, profile native, 2 masses" in proc.stdout


def test_tool_runs_as_module_of_this_python(tmp_path: Path) -> None:
    """`python -m sixpole_hil.dbc_table` is the same program (for environments without the
    console script on PATH)."""
    path = tmp_path / "axis.dbc"
    path.write_text(DBC)
    out = tmp_path / "axis.json"
    proc = subprocess.run(
        [sys.executable, "-m", "sixpole_hil.dbc_table", str(path), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text()) == describe(path)


def test_dbc_command_points_at_the_users_dbc(emu: Path, tmp_path: Path) -> None:
    """`sixpole-emu dbc` exports the native profile's DBC; for profile dbc the DBC is the
    user's own, and it says so instead of printing another."""
    config, _ = write(tmp_path, CLEAN)
    proc = subprocess.run(
        [str(emu), "dbc", str(config)],
        capture_output=True,
        text=True,
        check=False,
        env=emulator_environment(),
    )
    assert proc.returncode == 1 and proc.stdout == ""
    assert f"profile dbc speaks the user's own DBC ({tmp_path / 'axis.dbc'})" in proc.stderr
    assert f"sixpole-emu check {config}" in proc.stderr


def test_check_passes_on_what_the_tool_says_of_a_broken_dbc(emu: Path, tmp_path: Path) -> None:
    config, text = write(tmp_path, CLEAN, dbc="BO_ this is : not a DBC\n")
    proc = check(emu, config)
    at = line_of(text, "dbc: axis.dbc")
    assert proc.returncode == 1
    assert f"{config}:{at}: can.dbc: " in proc.stderr
    assert "failed (exit status 1): sixpole-dbc-table: " in proc.stderr
    assert f"{tmp_path / 'axis.dbc'}: not a readable DBC" in proc.stderr
