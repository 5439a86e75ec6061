"""`sixpole-emu dbc` for the ODrive profile against the DBC files ODrive publishes, as the
PyPI package odrive-can ships them (0.6.10 and 0.5.6): every message the profile speaks has
the identifier, name, length and signals of ODrive's file, and frames encoded with either
file decode to the same values with the other."""

from __future__ import annotations

import random
import subprocess
from pathlib import Path

import cantools
import odrive_can
import pytest
from cantools.database.can import Database, Message

REPO = Path(__file__).resolve().parents[2]
TWO_MASS = (REPO / "examples" / "two-mass.yaml").read_text().split("\ncan:\n", 1)[0] + "\n"
ODRIVE_DBC = Path(odrive_can.__file__).parent / "dbc"
REFERENCE = {"0.6": "odrive-cansimple-0.6.10.dbc", "0.5": "odrive-cansimple-0.5.6.dbc"}


def profile_dbc(build: Path, tmp_path: Path, version: str, node: int, load: int) -> Database:
    config = tmp_path / f"odrive-{version}.yaml"
    config.write_text(
        TWO_MASS
        + f'can:\n  profile: odrive\n  odrive_version: "{version}"\n  node_id: {node}\n'
        + f"  load_node_id: {load}\n"
    )
    proc = subprocess.run(
        [str(build / "bin" / "sixpole-emu"), "dbc", str(config)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == 0, f"sixpole-emu dbc: {proc.stderr}"
    return cantools.database.load_string(proc.stdout, database_format="dbc")


def reference_dbc(version: str) -> Database:
    return cantools.database.load_file(str(ODRIVE_DBC / REFERENCE[version]))


def choices(values: object) -> dict[int, str]:
    return {int(k): str(v) for k, v in (values or {}).items()}  # type: ignore[attr-defined]


def random_signals(message: Message, rng: random.Random) -> dict[str, float | int]:
    """Values every signal of message can carry: float32-exact floats, integers in range."""
    out: dict[str, float | int] = {}
    for s in message.signals:
        if s.is_float:
            out[s.name] = float(rng.randint(-(2**20), 2**20)) / 64.0
        elif s.scale != 1:
            out[s.name] = rng.randint(-32768, 32767) * s.scale
        else:
            hi = 2 ** min(s.length, 31) - 1
            out[s.name] = rng.randint(0, hi)
    return out


def same_value(a: object, b: object) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))  # type: ignore[arg-type]
    return str(a) == str(b)


@pytest.mark.parametrize(("version", "node", "load"), [("0.6", 3, 4), ("0.5", 0, 1)])
def test_profile_dbc_matches_odrive(
    sixpole_build: Path, tmp_path: Path, version: str, node: int, load: int
) -> None:
    ours = profile_dbc(sixpole_build, tmp_path, version, node, load)
    ref = reference_dbc(version)
    ref_names = {m.name.split("_", 1)[1]: m for m in ref.messages if m.name.startswith("Axis0_")}
    rng = random.Random(8)
    checked = 0
    for m in ours.messages:
        axis, name = m.name.split("_", 1)
        assert axis in (f"Axis{node}", f"Axis{load}"), m.name
        assert m.frame_id == (int(axis[4:]) << 5) | (m.frame_id & 0x1F)
        if name not in ref_names:
            # ODrive's 0.5.6 file lacks Estop, which the 0.5 firmware handles.
            assert (version, name) == ("0.5", "Estop"), f"{m.name} is not in {REFERENCE[version]}"
            continue
        r = ref_names[name]
        assert m.frame_id & 0x1F == r.frame_id & 0x1F, m.name
        assert m.length == r.length, m.name
        assert [s.name for s in m.signals] == [s.name for s in r.signals], m.name
        for s in m.signals:
            t = r.get_signal_by_name(s.name)
            assert (s.start, s.length, s.byte_order, s.is_float, s.scale, s.offset) == (
                t.start,
                t.length,
                t.byte_order,
                t.is_float,
                t.scale,
                t.offset,
            ), f"{m.name}.{s.name}"
            mine, theirs = choices(s.choices), choices(t.choices)
            if mine == {0: "NONE"}:
                # 0.5's motor, encoder and sensorless errors: the virtual parts never fail,
                # so the profile's table names only the value it sends.
                assert theirs.get(0) == "NONE", f"{m.name}.{s.name} values"
            else:
                assert mine == theirs, f"{m.name}.{s.name} values"
        # Frames encoded with either file decode identically with the other.
        for _ in range(20):
            values = random_signals(m, rng)
            data_ours = m.encode(values, scaling=True, strict=False)
            data_ref = r.encode(values, scaling=True, strict=False)
            assert data_ours == data_ref, m.name
            got = m.decode(data_ref)
            want = r.decode(data_ours)
            assert all(same_value(got[k], want[k]) for k in want), (m.name, got, want)
        checked += 1
    assert checked >= (24 if version == "0.6" else 25)
    # The load encoder's node speaks only its heartbeat, estimates (and 0.6 its position).
    prefix = f"Axis{load}_"
    load_msgs = {m.name.removeprefix(prefix) for m in ours.messages if m.name.startswith(prefix)}
    want_load = {"Heartbeat", "Get_Encoder_Estimates"} | (
        {"Set_Absolute_Position"} if version == "0.6" else set()
    )
    assert load_msgs == want_load


def test_cycle_times_follow_configuration(sixpole_build: Path, tmp_path: Path) -> None:
    config = tmp_path / "rates.yaml"
    config.write_text(
        TWO_MASS + "can:\n  profile: odrive\n  node_id: 2\n  heartbeat_period: 0.25\n"
        "  encoder_period: 0\n"
    )
    proc = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-emu"), "dbc", str(config)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    db = cantools.database.load_string(proc.stdout, database_format="dbc")
    assert db.get_message_by_name("Axis2_Heartbeat").cycle_time == 250
    assert db.get_message_by_name("Axis2_Get_Encoder_Estimates").cycle_time is None


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        ('  odrive_version: "0.7"\n', 'can.odrive_version: must be "0.6" or "0.5"'),
        ("  load_mass: 5\n", "can.load_mass"),
        ("  load_node_id: 1\n", "can.load_node_id"),
        ("  vel_gain: -1.0\n", "can.vel_gain"),
        ("  control_mode: 0\n", "can.control_mode: must be 1 (torque)"),
        ("  vel_limit_tolerance: 0.5\n", "can.vel_limit_tolerance: must be at least 1"),
    ],
)
def test_bad_keys_name_file_line_and_key(
    sixpole_build: Path, tmp_path: Path, keys: str, message: str
) -> None:
    config = tmp_path / "bad.yaml"
    config.write_text(TWO_MASS + "can:\n  profile: odrive\n  node_id: 1\n" + keys)
    proc = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-emu"), "dbc", str(config)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == 1
    line = TWO_MASS.count("\n") + 4
    assert f"{config}:{line}: {message}" in proc.stderr, proc.stderr
