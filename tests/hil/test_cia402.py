"""The cia402 profile on a real vcan interface, driven by the PyPI `canopen` package's
BaseNode402 master with the EDS that `sixpole-emu eds` exports: it remaps the PDOs by
SDO, brings the drive to OPERATION ENABLED, runs cyclic synchronous torque on SYNC, and
the velocity and position actual values it reads match `sixpole-sim run --angles`
replaying the inputs the emulator logged (`--input-log`), which in turn hold the torques
the drive reported applying, to the integer quantisation. Error paths: SDO aborts for missing,
read-only and wrong-length objects, torque ignored outside OPERATION ENABLED, the fault
when SYNC stops (realtime mode), and bad frames counted by cause.

Timeouts are generous: the sandbox is not real-time, and nothing here depends on timing
except that a silent master is eventually noticed."""

from __future__ import annotations

import struct
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import can
import canopen
import numpy as np
import pytest
from canopen.profiles.p402 import BaseNode402
from canopen.sdo.exceptions import SdoAbortedError

from sixpole_hil.canopen_drive import Cia402Drive
from sixpole_hil.controllers import PiSpeedController
from sixpole_hil.emulator import RunningEmulator
from sixpole_hil.loop import Profile, run_closed_loop
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import read_plant

Start = Callable[..., RunningEmulator]

NODE = 12
RATED_NM = 2.0
INCREMENTS = 65536
DEFAULT_PLANT = Path(__file__).resolve().parents[2] / "examples" / "two-mass.yaml"
TWO_MASS = DEFAULT_PLANT.read_text().split("\ncan:\n", 1)[0] + "\n"


def drive_config(tmp_path: Path, channel: str) -> Path:
    path = tmp_path / "drive.yaml"
    path.write_text(
        TWO_MASS + f"can:\n  interface: {channel}\n  profile: cia402\n  node_id: {NODE}\n"
        f"  rated_torque: {RATED_NM}\n  increments_per_rev: {INCREMENTS}\n  heartbeat_ms: 0\n"
    )
    return path


def export_eds(build: Path, config: Path) -> Path:
    eds = config.with_suffix(".eds")
    out = subprocess.run(
        [str(build / "bin" / "sixpole-emu"), "eds", str(config)],
        capture_output=True,
        text=True,
        check=True,
    )
    eds.write_text(out.stdout)
    return eds


class Recorder(can.Listener):
    """Every frame the master's bus receives, in order."""

    def __init__(self) -> None:
        self.frames: list[tuple[int, bytes]] = []
        self.lock = threading.Lock()

    def on_message_received(self, msg: can.Message) -> None:
        with self.lock:
            self.frames.append((msg.arbitration_id, bytes(msg.data)))

    def of(self, cob_id: int) -> list[bytes]:
        with self.lock:
            return [d for i, d in self.frames if i == cob_id]


class Cycle:
    """The master's cycle: RPDO1 (unless `rpdo` is False), then SYNC, every `period_s`,
    from a thread of its own (the guest kernel has no CAN_BCM, so canopen's periodic tasks
    cannot be used)."""

    def __init__(
        self, network: canopen.Network, node: BaseNode402, period_s: float, rpdo: bool = True
    ) -> None:
        self.network = network
        self.node = node
        self.period_s = period_s
        self.rpdo = rpdo
        self.running = threading.Event()
        self.thread: threading.Thread | None = None

    def _run(self) -> None:
        while self.running.is_set():
            if self.rpdo:
                self.node.rpdo[1].transmit()
            self.network.sync.transmit()
            time.sleep(self.period_s)

    def start(self) -> None:
        self.running.set()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.running.clear()
        if self.thread is not None:
            self.thread.join(timeout=5)


@contextmanager
def master(channel: str, eds: Path) -> Iterator[tuple[canopen.Network, BaseNode402, Recorder]]:
    network = canopen.Network()
    network.connect(interface="socketcan", channel=channel)
    recorder = Recorder()
    network.notifier.add_listener(recorder)
    node = BaseNode402(NODE, str(eds))
    network.add_node(node)
    node.sdo.RESPONSE_TIMEOUT = 5.0
    for name in ("TIMEOUT_SWITCH_OP_MODE", "TIMEOUT_SWITCH_STATE_FINAL", "TIMEOUT_CHECK_TPDO"):
        setattr(node, name, 10.0)
    node.TIMEOUT_SWITCH_STATE_SINGLE = 5.0
    try:
        yield network, node, recorder
    finally:
        network.disconnect()


def remap(node: BaseNode402) -> None:
    """The master's remapping: TPDO1 statusword, torque actual and the step index (64
    bits); TPDO2 position and velocity actual; RPDO1 controlword and target torque, all
    synchronous on every SYNC."""
    node.nmt.state = "PRE-OPERATIONAL"
    node.tpdo.read()
    node.rpdo.read()
    node.tpdo[1].clear()
    node.tpdo[1].add_variable(0x6041)
    node.tpdo[1].add_variable(0x6077)
    node.tpdo[1].add_variable(0x2005)
    node.tpdo[1].trans_type = 1
    node.tpdo[1].enabled = True
    node.tpdo[2].clear()
    node.tpdo[2].add_variable(0x6064)
    node.tpdo[2].add_variable(0x606C)
    node.tpdo[2].trans_type = 1
    node.tpdo[2].enabled = True
    node.tpdo[3].clear()
    node.tpdo[3].add_variable(0x6061)
    node.tpdo[3].trans_type = 1
    node.tpdo[3].enabled = True
    node.rpdo[1].clear()
    node.rpdo[1].add_variable(0x6040)
    node.rpdo[1].add_variable(0x6071)
    node.rpdo[1].trans_type = 1
    node.rpdo[1].enabled = True
    node.pdo.save()
    node.setup_402_state_machine(read_pdos=True)


def sim_run(build: Path, tmp_path: Path, inputs: Path) -> np.ndarray:
    """Rows t, w_1..w_2, M_1..M_2, Mc_1..Mc_2, theta_1..theta_2 of `sixpole-sim run
    --angles` (row k at kT) on the two-mass plant, replaying the inputs CSV that
    `sixpole-emu run --input-log` wrote."""
    plant = tmp_path / "sim-plant.yaml"
    plant.write_text(TWO_MASS)
    proc = subprocess.run(
        [
            str(build / "bin" / "sixpole-sim"),
            "run",
            str(plant),
            "--input",
            str(inputs),
            "--angles",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [[float(v) for v in line.split(",")] for line in proc.stdout.splitlines()[1:]]
    return np.array(rows)


def wait_for(cond: Callable[[], bool], what: str, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def test_basenode402_cyclic_synchronous_torque(
    emulator: Start, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> None:
    config = drive_config(tmp_path, vcan_channel)
    eds = export_eds(sixpole_build, config)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs), mode="lockstep")
    with master(vcan_channel, eds) as (network, node, rec):
        remap(node)
        assert node.sdo[0x1A00][1].raw == 0x60410010
        assert node.sdo[0x1A00][3].raw == 0x20050020
        assert node.sdo[0x1600][0].raw == 2
        node.nmt.state = "OPERATIONAL"
        node.sdo[0x6071].raw = 0
        node.rpdo[1]["Target torque"].raw = 0
        node.rpdo[1]["Controlword"].raw = 0x06
        cycle = Cycle(network, node, 0.005)
        cycle.start()
        node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
        assert node.sdo[0x6061].raw == 10
        node.state = "OPERATION ENABLED"
        assert node.state == "OPERATION ENABLED"
        for permille in (350, -200, 600, 0):
            node.rpdo[1]["Target torque"].raw = permille
            t0 = len(rec.of(0x180 + NODE))
            wait_for(lambda t0=t0: len(rec.of(0x180 + NODE)) > t0 + 60, "60 SYNCs")
        cycle.stop()
        time.sleep(0.3)

    tpdo1 = [struct.unpack("<HhI", d) for d in rec.of(0x180 + NODE)]
    tpdo2 = [struct.unpack("<ii", d) for d in rec.of(0x280 + NODE)]
    assert len(tpdo1) == len(tpdo2) > 240
    steps = [s for _, _, s in tpdo1]
    assert steps == list(range(len(steps))), "one TPDO1 per SYNC, one step each, from step 0"
    torque_permille = np.array([t for _, t, _ in tpdo1], dtype=float)
    enabled = np.array([(sw & 0x6F) == 0x27 for sw, _, _ in tpdo1])
    assert set(torque_permille[~enabled]) <= {0.0}, "torque only in operation enabled"
    assert {350.0, -200.0, 600.0} <= set(torque_permille[enabled])
    stats = emu.stop()
    assert stats["steps"] == len(steps)
    # The input log holds the torque the drive applied at every step: the one TPDO1
    # reports (per mille of the rated torque).
    logged = np.loadtxt(inputs, delimiter=",", skiprows=1, ndmin=2)
    assert len(logged) == len(steps)
    np.testing.assert_allclose(logged[:, 1], torque_permille / 1000.0 * RATED_NM, rtol=1e-12)
    sim = sim_run(sixpole_build, tmp_path, inputs)
    velocity = np.array([v for _, v in tpdo2], dtype=float)
    expected = sim[: len(velocity), 1] * INCREMENTS / (2 * np.pi)
    assert np.max(np.abs(velocity - expected)) <= 0.5 + 1e-6
    assert np.max(np.abs(velocity)) > 1000, "the plant moved"
    # Position actual: theta_1 in increments, a 32-bit counter.
    position = np.array([p for p, _ in tpdo2], dtype=float)
    theta = sim[: len(position), 7] * INCREMENTS / (2 * np.pi)
    assert np.max(np.abs(position - theta)) <= 0.5 + 1e-6
    assert np.max(np.abs(position)) > 1000, "the shaft turned"


def test_error_paths(
    emulator: Start, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> None:
    config = drive_config(tmp_path, vcan_channel)
    eds = export_eds(sixpole_build, config)
    emulator(config, mode="lockstep")
    with master(vcan_channel, eds) as (network, node, rec):
        node.nmt.state = "PRE-OPERATIONAL"
        cases = [
            (lambda: node.sdo.upload(0x5FFF, 0), 0x06020000),
            (lambda: node.sdo.upload(0x1018, 7), 0x06090011),
            (lambda: node.sdo.download(0x6041, 0, b"\x06\x00"), 0x06010002),
            (lambda: node.sdo.download(0x6040, 0, b"\x06\x00\x00\x00"), 0x06070010),
            (lambda: node.sdo.download(0x6060, 0, b"\x07"), 0x06090030),
        ]
        for call, code in cases:
            with pytest.raises(SdoAbortedError) as err:
                call()
            assert err.value.code == code
        # Segmented both ways (the label is longer than four bytes).
        node.sdo.download(0x2100, 0, b"bench 3, load side")
        assert node.sdo.upload(0x2100, 0) == b"bench 3, load side"

        # Torque is ignored in SWITCHED ON: the drive reports none and the plant rests.
        node.sdo[0x6060].raw = 10
        node.sdo[0x6071].raw = 800
        node.sdo[0x6040].raw = 0x06
        node.sdo[0x6040].raw = 0x07
        assert node.sdo[0x6041].raw & 0x6F == 0x23
        node.nmt.state = "OPERATIONAL"
        for _ in range(20):
            network.sync.transmit()
        wait_for(lambda: len(rec.of(0x280 + NODE)) >= 20, "20 TPDO2")
        assert all(struct.unpack("<ii", d) == (0, 0) for d in rec.of(0x280 + NODE))
        assert node.sdo[0x6077].raw == 0

        # Bad frames, each counted by cause in 0x2006 (sub-index = outcome + 1).
        before = {sub: node.sdo[0x2006][sub].raw for sub in range(1, 11)}
        bus = network.bus
        bus.send(
            can.Message(arbitration_id=0x600 + NODE, data=b"\x40\x00\x10", is_extended_id=False)
        )
        bus.send(
            can.Message(
                arbitration_id=0x600 + NODE, is_remote_frame=True, dlc=8, is_extended_id=False
            )
        )
        bus.send(can.Message(arbitration_id=0x000, data=bytes([0x55, NODE]), is_extended_id=False))
        bus.send(
            can.Message(arbitration_id=0x200 + NODE, data=b"\x0f\x00\x00", is_extended_id=False)
        )
        node.nmt.state = "PRE-OPERATIONAL"
        time.sleep(0.2)
        bus.send(
            can.Message(arbitration_id=0x200 + NODE, data=b"\x0f\x00\x00\x00", is_extended_id=False)
        )
        time.sleep(0.2)
        after = {sub: node.sdo[0x2006][sub].raw for sub in range(1, 11)}
        names = [
            "nmt",
            "sync",
            "sdo",
            "rpdo",
            "heartbeat",
            "unknown_id",
            "wrong_length",
            "frame_kind",
            "bad_state",
            "bad_command",
        ]
        delta = {names[s - 1]: after[s] - before[s] for s in after}
        assert delta["wrong_length"] == 2  # a 3-byte SDO request and a 3-byte RPDO
        assert delta["frame_kind"] == 1
        assert delta["bad_command"] == 1
        assert delta["bad_state"] == 1
        emcy = [d for d in rec.of(0x80 + NODE) if d[:2] == b"\x10\x82"]
        assert emcy, "a short RPDO is reported with EMCY 0x8210"


def test_sync_loss_faults_the_drive(
    emulator: Start, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> None:
    config = drive_config(tmp_path, vcan_channel)
    eds = export_eds(sixpole_build, config)
    emulator(config, mode="realtime")
    with master(vcan_channel, eds) as (network, node, _rec):
        node.nmt.state = "PRE-OPERATIONAL"
        node.sdo[0x1006].raw = 50_000  # us: a SYNC at least every 75 ms
        node.sdo[0x6060].raw = 10
        node.sdo[0x6071].raw = 100
        for cw in (0x06, 0x07, 0x0F):
            node.sdo[0x6040].raw = cw
        assert node.sdo[0x6041].raw & 0x6F == 0x27
        node.nmt.state = "OPERATIONAL"
        cycle = Cycle(network, node, 0.01, rpdo=False)
        cycle.start()
        time.sleep(1.0)
        assert node.sdo[0x6041].raw & 0x4F != 0x08, "no fault while SYNC runs"
        cycle.stop()
        assert node.emcy.wait(0x8100, timeout=20) is not None, "EMCY 0x8100 (SYNC timeout)"
        assert node.sdo[0x603F].raw == 0x8100
        assert node.sdo[0x6041].raw & 0x4F == 0x08
        assert node.sdo[0x1001].raw & 0x10
        assert node.sdo[0x6077].raw == 0
        # Fault reset: a rising edge of controlword bit 7.
        node.sdo[0x6040].raw = 0x00
        node.sdo[0x6040].raw = 0x80
        assert node.sdo[0x6041].raw & 0x4F == 0x40
        assert node.sdo[0x603F].raw == 0


def test_pi_loop_through_canopen_follows_the_offline_plant(
    emulator: Start, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> None:
    """The demo's loop (hil/src/sixpole_hil/canopen_drive.py): a PI speed controller through
    the canopen master, with a load step on mass 2 through 0x2010, against the offline
    plant. The drive takes torque in per mille of the rated torque (10 N m here, so 5 mN m
    rounding at most per step) and reports speed in increments/s: the two runs agree to
    what that rounding can accumulate over the run, and the loop reaches its setpoint."""
    rated = 10.0
    config = tmp_path / "pi.yaml"
    config.write_text(
        TWO_MASS + f"can:\n  interface: {vcan_channel}\n  profile: cia402\n  node_id: 3\n"
        f"  rated_torque: {rated}\n  heartbeat_ms: 0\n"
    )
    eds = export_eds(sixpole_build, config)
    emulator(config, mode="lockstep")
    plant = read_plant(config)
    profile = Profile(
        duration_s=0.6,
        step_s=plant.step_s,
        setpoint_rad_s=30.0,
        setpoint_at_s=0.02,
        load_nm=-3.0,
        load_at_s=0.4,
        load_mass=2,
    )
    inertia = sum(m.inertia for m in plant.masses)

    def controller() -> PiSpeedController:
        return PiSpeedController.tuned(inertia, 40.0, plant.step_s, rated)

    with Cia402Drive(
        eds, node_id=3, channel=vcan_channel, rated_torque_nm=rated, n_masses=2
    ) as drive:
        trace = run_closed_loop(drive, controller(), profile)
    offline = run_closed_loop(
        OfflinePlant(plant, quantize=False, all_outputs=True), controller(), profile
    )
    assert list(trace.t) == list(offline.t), "one step per SYNC, from step 0"
    w = trace.speeds[:, 0]
    assert abs(w[round(0.39 / plant.step_s)] - 30.0) < 0.5, "tracks the setpoint"
    # 5 mN m per step on 0.042 kg m^2 over 600 steps bounds the drift at 0.07 rad/s.
    assert np.max(np.abs(w - offline.speeds[:, 0])) < 0.07
    assert np.max(np.abs(trace.speeds[:, 1] - offline.speeds[:, 1])) < 0.07
