"""The dbc profile (bring your own DBC) on a real vcan interface, driven by a controller
that knows only the user's DBC: cantools encodes its commands and decodes the emulator's
messages, python-can moves the frames, crccheck computes the CRC-8 SAE J1850 of each
command. Nothing here uses the emulator's own protocol.

- The repository's inverter (examples/inverter.dbc: Motorola scaled signals in rpm, an
  alive counter and a CRC in both directions, a multiplexed diagnostic message) drives the
  three-mass plant of examples/inverter.yaml in lockstep under a speed controller; every
  decoded output, the multiplexed pages included, equals `sixpole-sim run --angles`
  replaying the emulator's --input-log within one scaled unit of its signal.
- Bad counters, bad checksums, out-of-range commands and wrong lengths are refused,
  change nothing, and are counted by cause and by message.
- A DBC, mapping and plant written here (29-bit identifiers, CAN FD, float32 and float64
  signals, Intel and Motorola, an unsigned signal with an offset, a received multiplexed
  command) equals the replay too.
- In lockstep with many steps per command the watchdog trips on schedule and the motor
  torque drops to watchdog_torque, as the native profile's does.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import can
import cantools
import numpy as np
from cantools.database.can import Database, Message
from crccheck.crc import Crc8SaeJ1850

from sixpole_hil.emulator import RunningEmulator

Start = Callable[..., RunningEmulator]
REPO = Path(__file__).resolve().parents[2]
RPM = 60.0 / (2.0 * math.pi)  # rpm per rad/s
DEG = 180.0 / math.pi


@contextmanager
def open_bus(channel: str, fd: bool = False) -> Iterator[can.BusABC]:
    bus = can.Bus(interface="socketcan", channel=channel, fd=fd)
    try:
        yield bus
    finally:
        bus.shutdown()


def read_dbc(path: Path) -> Database:
    db = cantools.database.load_file(path)
    assert isinstance(db, Database), f"{path} is not a CAN database"
    return db


def crc_byte(msg: Message, signal: str) -> int:
    """The byte a byte-aligned 8-bit signal fills (DBC start bit // 8, either order)."""
    return int(msg.get_signal_by_name(signal).start) // 8


class Controller:
    """A controller that knows only the DBC: encodes commands (alive counter counting up,
    CRC-8 SAE J1850 over the other bytes) and decodes what comes back."""

    def __init__(self, bus: can.BusABC, db: Database) -> None:
        self.bus = bus
        self.db = db
        self.counters: dict[str, int] = {}

    def frame(
        self,
        name: str,
        values: Mapping[str, float],
        *,
        counter: str | None = None,
        count: int | None = None,
        crc: str | None = None,
        crc_xor: int = 0,
    ) -> can.Message:
        msg = self.db.get_message_by_name(name)
        data: dict[str, float] = {s.name: 0 for s in msg.signals}
        data.update(values)
        if counter is not None:
            c = self.counters.get(name, -1) + 1 if count is None else count
            self.counters[name] = c
            bits = msg.get_signal_by_name(counter).length
            data[counter] = c % (1 << bits)
        raw = bytearray(msg.encode(data, strict=False))
        if crc is not None:
            at = crc_byte(msg, crc)
            raw[at] = Crc8SaeJ1850.calc(bytes(raw[:at] + raw[at + 1 :])) ^ crc_xor
        return can.Message(
            arbitration_id=msg.frame_id,
            is_extended_id=msg.is_extended_frame,
            is_fd=msg.is_fd,
            bitrate_switch=msg.is_fd,
            data=bytes(raw),
        )

    def send(self, frame: can.Message) -> None:
        self.bus.send(frame)

    def collect(
        self, expected: set[tuple[str, int | None]], timeout_s: float = 10.0
    ) -> dict[tuple[str, int | None], tuple[dict[str, Any], bytes]]:
        """Frames until every (message, multiplexer value) in expected arrived; each
        decoded (choices as numbers) with its raw data."""
        got: dict[tuple[str, int | None], tuple[dict[str, Any], bytes]] = {}
        deadline = time.monotonic() + timeout_s
        while not expected <= set(got):
            left = deadline - time.monotonic()
            assert left > 0, f"frames {sorted(expected - set(got), key=str)} did not come"
            m = self.bus.recv(timeout=left)
            if m is None:
                continue
            try:
                msg = self.db.get_message_by_frame_id(m.arbitration_id)
            except KeyError:
                continue
            if msg.is_extended_frame != m.is_extended_id:
                continue
            values = dict(msg.decode(m.data, decode_choices=False))
            switch = next((s.name for s in msg.signals if s.is_multiplexer), None)
            page = int(values[switch]) if switch is not None else None
            key = (msg.name, page)
            assert key not in got, f"{key} twice in one step"
            got[key] = (values, bytes(m.data))
        assert set(got) == expected, f"unexpected frames {set(got) - expected}"
        return got


def replay(build: Path, config: Path, inputs: Path) -> dict[str, np.ndarray]:
    """Columns of `sixpole-sim run CONFIG --input INPUTS --angles` by name (row k: the
    outputs at step k)."""
    sim = build / "bin" / "sixpole-sim"
    proc = subprocess.run(
        [str(sim), "run", str(config), "--input", str(inputs), "--angles"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, f"sixpole-sim run: {proc.stderr}"
    header, *rows = proc.stdout.splitlines()
    data = np.array([[float(v) for v in r.split(",")] for r in rows])
    return {name: data[:, i] for i, name in enumerate(header.split(","))}


def logged_inputs(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def example(tmp_path: Path) -> Path:
    """examples/inverter.yaml and its DBC, copied (the DBC is found beside the config)."""
    shutil.copy(REPO / "examples" / "inverter.dbc", tmp_path / "inverter.dbc")
    config = tmp_path / "inverter.yaml"
    shutil.copy(REPO / "examples" / "inverter.yaml", config)
    return config


def expected_frames(k: int) -> set[tuple[str, int | None]]:
    """What examples/inverter.yaml sends at step k (step 1 ms): INV_Status every step,
    INV_Status2 every 2, INV_Diag's pages 1 and 2 every 5 (GenMsgCycleTime 1, 2, 5 ms);
    page 3 carries nothing mapped and is not sent."""
    frames: set[tuple[str, int | None]] = {("INV_Status", None)}
    if k % 2 == 0:
        frames.add(("INV_Status2", None))
    if k % 5 == 0:
        frames |= {("INV_Diag", 1), ("INV_Diag", 2)}
    return frames


def within_one_unit(db: Database, message: str, signal: str, got: Any, want: Any) -> None:
    scale = float(db.get_message_by_name(message).get_signal_by_name(signal).scale)
    got_a = np.asarray(got, dtype=float)
    want_a = np.asarray(want, dtype=float)
    worst = float(np.max(np.abs(got_a - want_a)))
    assert worst <= scale * (1.0 + 1e-9), (
        f"{message}.{signal} differs from the replay by {worst:g} (one unit is {scale:g}); "
        f"first values {got_a[:4]} vs {want_a[:4]}"
    )


def test_inverter_speed_loop_equals_replay(
    emulator: Start, sixpole_build: Path, tmp_path: Path
) -> None:
    config = example(tmp_path)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs))
    db = read_dbc(tmp_path / "inverter.dbc")
    steps = 600
    w_ref = 80.0  # rad/s
    kp, ki = 3.0, 40.0  # N m per rad/s, N m per rad
    integral = 0.0
    speed = 0.0
    sent: list[tuple[float, float]] = []
    replies: list[dict[tuple[str, int | None], tuple[dict[str, Any], bytes]]] = []
    with open_bus(emu.channel) as bus:
        vcu = Controller(bus, db)
        for k in range(steps):
            error = w_ref - speed
            integral += error * 0.001
            torque = max(-150.0, min(150.0, kp * error + ki * integral))
            load = 0.0 if k < 300 else 8.0
            frame = vcu.frame(
                "VCU_InvCmd",
                {"TorqueRequest": torque, "LoadTorque": load, "EnableRequest": 1},
                counter="AliveCounter",
                crc="Crc",
            )
            decoded = db.decode_message("VCU_InvCmd", frame.data)
            sent.append((float(decoded["TorqueRequest"]), float(decoded["LoadTorque"])))
            vcu.send(frame)
            got = vcu.collect(expected_frames(k))
            replies.append(got)
            speed = float(got[("INV_Status", None)][0]["MotorSpeed"]) / RPM
    stats = emu.stop()
    assert stats["steps"] == steps and sum(stats["rejected"].values()) == 0
    assert stats["messages"]["VCU_InvCmd"] == {"accepted": steps, "rejected": 0}

    # The emulator held exactly what the DBC says the frames carry (LoadTorque counts
    # braking: scale -1).
    log = logged_inputs(inputs)
    np.testing.assert_allclose(log["tau_1"], [t for t, _ in sent], rtol=0, atol=1e-12)
    np.testing.assert_allclose(log["tau_3"], [-x for _, x in sent], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["tau_2"], 0.0)

    sim = replay(sixpole_build, config, inputs)
    rows = np.arange(steps)

    def series(message: str, signal: str, page: int | None = None) -> tuple[np.ndarray, Any]:
        ks = [k for k in rows if (message, page) in replies[k]]
        return np.array(ks), [replies[k][(message, page)][0][signal] for k in ks]

    checks = [
        ("INV_Status", "MotorSpeed", None, "w_1", RPM),
        ("INV_Status", "ShaftTorque", None, "M_2", 1.0),
        ("INV_Status", "RotorAngle", None, "theta_1", DEG),
        ("INV_Status2", "LoadSpeed", None, "w_3", RPM),
        ("INV_Status2", "CouplingTorque", None, "Mc_3", 1.0),
        ("INV_Diag", "CouplingSpeed", 1, "w_2", RPM),
        ("INV_Diag", "ElasticTorque2", 1, "Mc_2", 1.0),
        ("INV_Diag", "ElasticTorque3", 2, "M_3", 1.0),
    ]
    for message, signal, page, quantity, factor in checks:
        ks, got = series(message, signal, page)
        within_one_unit(db, message, signal, got, sim[quantity][ks] * factor)
    # The loop did its work: the motor reached the reference, the load step moved it.
    w1 = sim["w_1"][:steps]
    assert abs(w1[290] - w_ref) < 2.0 and abs(w1[-1] - w_ref) < 1.0, w1[::50]
    assert float(np.min(w1[300:400])) < w_ref - 1.0, "the load step did not show"

    # The emulator's own counter and CRC on INV_Status2, and its constant.
    ks, _ = series("INV_Status2", "StatusCounter")
    counters = [replies[k][("INV_Status2", None)][0]["StatusCounter"] for k in ks]
    assert counters == [i % 16 for i in range(len(ks))]
    msg2 = db.get_message_by_name("INV_Status2")
    at = crc_byte(msg2, "StatusCrc")
    for k in ks:
        values, data = replies[k][("INV_Status2", None)]
        assert values["StatusCrc"] == Crc8SaeJ1850.calc(data[:at] + data[at + 1 :])
        assert values["InverterState"] == 3  # the DBC's GenSigStartValue: Run


def test_bad_frames_refused_and_counted(emulator: Start, tmp_path: Path) -> None:
    config = example(tmp_path)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs))
    db = read_dbc(tmp_path / "inverter.dbc")
    cmd = "VCU_InvCmd"
    with open_bus(emu.channel) as bus:
        vcu = Controller(bus, db)
        good = {"TorqueRequest": 0.5, "LoadTorque": 0.0}
        vcu.send(vcu.frame(cmd, good, counter="AliveCounter", count=1, crc="Crc"))
        vcu.collect(expected_frames(0))
        bad = {"TorqueRequest": 7.0, "LoadTorque": 3.0}
        refused = [
            vcu.frame(cmd, bad, counter="AliveCounter", count=1, crc="Crc"),  # repeat
            vcu.frame(cmd, bad, counter="AliveCounter", count=0, crc="Crc"),  # backwards
            vcu.frame(cmd, bad, counter="AliveCounter", count=2, crc="Crc", crc_xor=0x5A),
            vcu.frame(
                cmd, {"TorqueRequest": 250.0}, counter="AliveCounter", count=2, crc="Crc"
            ),  # beyond the DBC's [-200|200]
            vcu.frame(cmd, {"LoadTorque": -200.5}, counter="AliveCounter", count=2, crc="Crc"),
        ]
        short = vcu.frame(cmd, bad, counter="AliveCounter", count=2, crc="Crc")
        short.data = short.data[:7]
        short.dlc = 7
        for frame in [*refused, short]:
            vcu.send(frame)
        vcu.send(
            vcu.frame(
                cmd,
                {"TorqueRequest": 1.25, "LoadTorque": 0.0},
                counter="AliveCounter",
                count=2,
                crc="Crc",
            )
        )
        vcu.collect(expected_frames(1))
    stats = emu.stop()
    assert stats["steps"] == 2, "a refused frame ran a step"
    rejected = {k: v for k, v in stats["rejected"].items() if v}
    assert rejected == {
        "counter_repeat": 1,
        "counter_stale": 1,
        "bad_checksum": 1,
        "out_of_range": 2,
        "wrong_length": 1,
    }
    assert stats["messages"][cmd] == {"accepted": 2, "rejected": 6}
    log = logged_inputs(inputs)
    # Nothing of the refused frames was held: step 1 has the last good command's values.
    np.testing.assert_allclose(log["tau_1"], [0.5, 1.25], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["tau_3"], [0.0, 0.0])


# A layout of our own, unlike the example: 29-bit identifiers, CAN FD, floats, Intel and
# Motorola side by side, an unsigned speed with an offset, a multiplexed command message.
OWN_DBC = """\
VERSION ""

NS_ :

BS_:

BU_: CTRL DRIVE

BO_ 2566914048 Command: 16 CTRL
 SG_ Page M : 0|8@1+ (1,0) [0|3] "" DRIVE
 SG_ MotorTorque m1 : 8|32@1- (1,0) [-40|40] "N m" DRIVE
 SG_ LoadTorque m2 : 15|32@0- (0.001,0) [-30|30] "Nm" DRIVE
 SG_ Spare m3 : 8|8@1+ (1,0) [0|255] "" DRIVE
 SG_ Seq : 120|4@1+ (1,0) [0|15] "" DRIVE

BO_ 2566914049 Feedback: 24 DRIVE
 SG_ Speed1 : 0|64@1- (1,0) [0|0] "rad/s" CTRL
 SG_ Speed2 : 64|16@1+ (0.001,-30) [-30|35.535] "Hz" CTRL
 SG_ Shaft2 : 87|24@0- (0.0001,0) [0|0] "N m" CTRL
 SG_ Angle2 : 112|32@1- (1,0) [0|0] "turn" CTRL
 SG_ Fixed : 151|8@0+ (0.5,0) [0|100] "" CTRL

BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ SG_ "GenSigStartValue" INT 0 65535;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG",\
"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",\
"reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "GenMsgCycleTime" BO_ 2566914049 2;
BA_ "VFrameFormat" BO_ 2566914048 15;
BA_ "VFrameFormat" BO_ 2566914049 15;
BA_ "GenSigStartValue" SG_ 2566914049 Fixed 42;
SIG_VALTYPE_ 2566914048 MotorTorque : 1;
SIG_VALTYPE_ 2566914049 Speed1 : 2;
SIG_VALTYPE_ 2566914049 Angle2 : 1;
"""

OWN_CONFIG = """\
step: 0.0005
masses:
  - inertia: 0.02
    friction: 0.003
  - inertia: 0.05
    stiffness: 900.0
    damping: 0.4
    friction: 0.01
can:
  profile: dbc
  dbc: drive.dbc
  inputs:
    MotorTorque: {to: tau_1}
    Command.LoadTorque: {to: tau_2}
  outputs:
    Speed1: {from: w_1}
    Speed2: {from: w_2}
    Shaft2: {from: M_2}
    Angle2: {from: theta_2}
  counters:
    Command: {signal: Seq}
  expect: {w: 150.0, M: 80.0}
"""


def test_own_layout_fd_extended_floats_mux_equals_replay(
    emulator: Start, sixpole_build: Path, tmp_path: Path
) -> None:
    (tmp_path / "drive.dbc").write_text(OWN_DBC)
    config = tmp_path / "drive.yaml"
    config.write_text(OWN_CONFIG)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs))
    db = read_dbc(tmp_path / "drive.dbc")
    assert db.get_message_by_name("Command").is_fd
    steps = 400
    motor = [0.0] * 4 + [12.5] * 150 + [-6.0] * 246
    load = {0: 0.0, 100: 4.0, 250: -2.5}
    replies: list[dict[str, Any] | None] = []
    sent: list[tuple[int, float]] = []
    with open_bus(emu.channel, fd=True) as bus:
        ctrl = Controller(bus, db)
        for k in range(steps):
            # Each accepted frame of Command runs one step: page 2 (the load) on the steps
            # it changes, page 1 (the motor) on the others.
            if k in load:
                values = {"Page": 2, "LoadTorque": load[k]}
            else:
                values = {"Page": 1, "MotorTorque": motor[k]}
            sent.append((int(values["Page"]), float(values.get("LoadTorque", motor[k]))))
            ctrl.send(ctrl.frame("Command", values, counter="Seq"))
            # Feedback every 2 ms = 4 steps.
            if k % 4 == 0:
                replies.append(ctrl.collect({("Feedback", None)})[("Feedback", None)][0])
            else:
                replies.append(None)
        # A page with no mapped signal (only Spare) is refused.
        ctrl.send(ctrl.frame("Command", {"Page": 3}, counter="Seq"))
        ctrl.send(ctrl.frame("Command", {"Page": 1, "MotorTorque": 0.0}, counter="Seq"))
        ctrl.collect({("Feedback", None)})
    stats = emu.stop()
    assert stats["steps"] == steps + 1
    assert {k: v for k, v in stats["rejected"].items() if v} == {"bad_command": 1}

    # Page 1 set tau_1 only, page 2 tau_2 only, each held until its page came again.
    log = logged_inputs(inputs)
    tau1 = tau2 = 0.0
    for k, (page, value) in enumerate(sent):
        if page == 1:
            tau1 = float(np.float32(value))
        else:
            tau2 = round(value / 0.001) * 0.001
        assert log["tau_1"][k] == tau1 and abs(log["tau_2"][k] - tau2) < 1e-12, k

    sim = replay(sixpole_build, config, inputs)
    ks = np.array([k for k in range(steps) if replies[k] is not None])
    got = {name: np.array([replies[k][name] for k in ks]) for name in replies[0] or {}}
    # float64 on the bus: the replay's printed digits; float32: its rounding.
    np.testing.assert_allclose(got["Speed1"], sim["w_1"][ks], rtol=1e-15, atol=1e-15)
    angle = sim["theta_2"][ks] / (2.0 * math.pi)
    # float32 on the bus: the nearest float32, within one unit of its last place.
    ulp = np.spacing(np.abs(angle).astype(np.float32)).astype(float)
    assert np.all(np.abs(got["Angle2"] - angle) <= ulp), "Angle2 off by more than a float32 ulp"
    within_one_unit(db, "Feedback", "Speed2", got["Speed2"], sim["w_2"][ks] / (2.0 * math.pi))
    within_one_unit(db, "Feedback", "Shaft2", got["Shaft2"], sim["M_2"][ks])
    assert np.all(got["Fixed"] == 21.0)  # start value 42 raw = 21 physical
    assert float(np.max(np.abs(sim["w_2"][ks]))) > 5.0, "the load never moved"


def test_watchdog_trips_on_schedule_in_lockstep(
    emulator: Start, sixpole_build: Path, tmp_path: Path
) -> None:
    """200 steps per command and a watchdog of 0.05 s at a step of 1 ms: the motor torque
    of each command acts for the first ceil(0.05 / 0.001) steps of its run (the watchdog
    counts the steps after the frame) and watchdog_torque after, the load torque of the
    trigger message drops to 0, once per command."""
    config = example(tmp_path)
    text = config.read_text().replace("watchdog_timeout: 0.1", "watchdog_timeout: 0.05")
    text = text.replace("watchdog_torque: 0.0", "watchdog_torque: -1.5")
    # The status messages every 50 steps (can.periods overrides GenMsgCycleTime), so a
    # run of 200 steps sends a few frames, not a burst of hundreds.
    periods = "  periods: {INV_Status: 0.05, INV_Status2: 0.1, INV_Diag: 0.2}\n"
    config.write_text(text + "  output_every: 200\n" + periods)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs))
    db = read_dbc(tmp_path / "inverter.dbc")
    with open_bus(emu.channel) as bus:
        vcu = Controller(bus, db)
        for j in range(3):
            vcu.send(
                vcu.frame(
                    "VCU_InvCmd",
                    {"TorqueRequest": 4.0 + j, "LoadTorque": 1.0},
                    counter="AliveCounter",
                    crc="Crc",
                )
            )
            # INV_Status at steps 0, 50, 100 and 150 of the run: the last one ends it.
            deadline = time.monotonic() + 20.0
            seen = 0
            while seen < 4:
                assert time.monotonic() < deadline, f"run {j}: {seen} INV_Status frames"
                m = bus.recv(timeout=1.0)
                if m is not None and m.arbitration_id == 0x180:
                    seen += 1
    stats = emu.stop()
    assert stats["steps"] == 600 and stats["watchdog_trips"] == 3
    log = logged_inputs(inputs)
    held = math.ceil(0.05 / 0.001)
    for j in range(3):
        run = log["tau_1"][200 * j : 200 * (j + 1)]
        np.testing.assert_array_equal(run[:held], 4.0 + j)
        np.testing.assert_array_equal(run[held:], -1.5)
        np.testing.assert_array_equal(log["tau_3"][200 * j : 200 * j + held], -1.0)
        np.testing.assert_array_equal(log["tau_3"][200 * j + held : 200 * (j + 1)], 0.0)
