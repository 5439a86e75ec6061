"""The emulator's `can:` section read from its key table (emulator/config.c): every bad
value is refused by `sixpole-emu dbc` with one line naming the file, the line and the key,
and a good one changes the DBC as the key says."""

from __future__ import annotations

import subprocess
from pathlib import Path

import cantools
import pytest

from conftest import DEFAULT_PLANT, plant_part


@pytest.fixture(scope="session")
def sixpole_emu(sixpole_build: Path) -> Path:
    return sixpole_build / "bin" / "sixpole-emu"


def run_dbc(emu: Path, tmp_path: Path, can_lines: list[str]) -> subprocess.CompletedProcess[str]:
    config = tmp_path / "plant.yaml"
    config.write_text(plant_part(DEFAULT_PLANT) + "can:\n" + "".join(f"  {x}\n" for x in can_lines))
    return subprocess.run(
        [str(emu), "dbc", str(config)], capture_output=True, text=True, check=False
    )


def key_line(tmp_path: Path, key: str) -> int:
    lines = (tmp_path / "plant.yaml").read_text().splitlines()
    return next(i for i, text in enumerate(lines, start=1) if text.strip().startswith(key + ":"))


@pytest.mark.parametrize(
    ("can_lines", "key", "says"),
    [
        (["profile: servo"], "profile", "must be native, odrive, cia402 or dbc (got 'servo')"),
        (["node_id: 128"], "node_id", "must be 0 to 127 (got 128)"),
        (["node_id: -1"], "node_id", "must be 0 to 127 (got -1)"),
        (["output_every: 0"], "output_every", "must be 1 to 1000000 (got 0)"),
        (["base_id: 0x20000000"], "base_id", "must be 0 to 536870911"),
        (["base_id: 0x701"], "base_id", "exceeds the 11-bit identifier range"),
        (["tx_full: block"], "tx_full", "must be drop or retry (got 'block')"),
        (["interface: ''"], "interface", "is not an interface name"),
        (["speed_factor: 0.0"], "speed_factor", "must be a positive number (got 0)"),
        (["moment_factor: -1.0"], "moment_factor", "must be a positive number (got -1)"),
        (["send_shaft: true", "fd: true", "speed_factor: 1e-3"], "send_shaft", None),
        (["rated_torque: 2.0"], "rated_torque", "a key of profile cia402"),
        (["odrive_version: '0.5'"], "odrive_version", "a key of profile odrive"),
        (["profile: odrive", "odrive_version: '0.7'"], "odrive_version", 'must be "0.6" or "0.5"'),
        (["profile: cia402", "increments_per_rev: 0"], "increments_per_rev", "must be 1 to"),
        (["profile: cia402", "heartbeat_ms: 65536"], "heartbeat_ms", "must be 0 to 65535"),
        (["profile: cia402", "heartbeat_ms: -1"], "heartbeat_ms", "must be 0 to 65535 (got -1)"),
        (["heartbeat_ms: 100"], "heartbeat_ms", "a key of profile cia402"),
        (["profile: cia402", "node_id: 5"], "profile", "use `sixpole-emu eds"),
    ],
)
def test_bad_key_named_with_file_and_line(
    sixpole_emu: Path, tmp_path: Path, can_lines: list[str], key: str, says: str | None
) -> None:
    done = run_dbc(sixpole_emu, tmp_path, can_lines)
    if says is None:
        # Two masses with all three kinds fit OUT_ALL: a valid configuration.
        assert done.returncode == 0, done.stderr
        return
    assert done.returncode == 1, done.stdout
    where = f"{tmp_path / 'plant.yaml'}:{key_line(tmp_path, key)}: can.{key}: "
    message = done.stderr.strip()
    assert message.startswith("sixpole-emu: " + where), message
    assert says in message, message
    assert message.count("\n") == 0


def test_drive_profile_selected_or_refused_by_name(sixpole_emu: Path, tmp_path: Path) -> None:
    """A drive profile either loads or is refused naming can.profile (not built yet) or
    another key of the file; never a crash or an unnamed error."""
    for profile in ("odrive",):
        done = run_dbc(sixpole_emu, tmp_path, [f"profile: {profile}", "node_id: 5"])
        if done.returncode == 0:
            assert "BO_ " in done.stdout
            continue
        assert done.returncode == 1
        assert done.stderr.startswith(f"sixpole-emu: {tmp_path / 'plant.yaml'}:"), done.stderr
        assert "can." in done.stderr, done.stderr


def test_send_and_factor_keys_from_the_table(sixpole_emu: Path, tmp_path: Path) -> None:
    done = run_dbc(
        sixpole_emu,
        tmp_path,
        ["send_speed: false", "send_shaft: true", "moment_factor: 0.002", "speed_factor: 0.5"],
    )
    assert done.returncode == 0, done.stderr
    db = cantools.database.load_string(done.stdout, database_format="dbc")
    names = {m.name for m in db.messages}
    assert "OUT_SPEED_1" not in names and {"OUT_ELASTIC_1", "OUT_SHAFT_1"} <= names
    assert db.get_message_by_name("OUT_SHAFT_1").get_signal_by_name("SHAFT_2").scale == 0.002
    # speed_factor sets the W0 limit's default (the speed encoding range).
    w0 = db.get_message_by_name("CMD_W0").get_signal_by_name("W0")
    assert w0.maximum == pytest.approx(2147483647 * 0.5)
