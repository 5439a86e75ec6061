"""The ODrive CANSimple profile on a real vcan interface, driven by the third-party client
odrive-can (`ODriveCAN`, always with a socketcan bus on the test's interface): it brings the
virtual axis from IDLE to closed loop, commands torque and reads encoder estimates whose
speeds and positions equal `sixpole-sim run --angles` to float32 resolution, and an
exact zero-order-hold reference of the angle built here with scipy to one float32 unit.
Error paths: torque is ignored in IDLE, Estop and Clear_Errors, the axis watchdog, bad
frames counted by cause.

Lockstep makes the runs deterministic: every Set_Input_* runs one step, and with both
cyclic messages at one step each step answers with a Heartbeat and encoder estimates."""

from __future__ import annotations

import asyncio
import math
import re
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can
import numpy as np
import scipy.linalg
from odrive_can.odrive import ODriveCAN
from test_emulator import TWO_MASS, write_config

from sixpole_hil.emulator import RunningEmulator
from sixpole_hil.plant import Plant

Start = Callable[..., RunningEmulator]
NODE = 3
ESTOP = 0x02000000


def lockstep_config(tmp_path: Path, **extra: object) -> Path:
    keys: dict[str, object] = {
        "profile": "odrive",
        "node_id": NODE,
        "heartbeat_period": 0.001,
        "encoder_period": 0.001,
        # Limits that leave the test's torques alone: 50 A x 0.04 N m/A = 2 N m, and a
        # velocity clamp far away.
        "vel_limit": 100.0,
        "current_lim": 50.0,
    }
    keys.update(extra)
    return write_config(tmp_path, TWO_MASS, keys, "odrive.yaml")


def sim_with_angles(build: Path, config: Path, inputs: Path) -> np.ndarray:
    """Rows t, w_1, w_2, M_1, M_2, Mc_1, Mc_2, theta_1, theta_2 of `sixpole-sim run
    --angles` replaying the emulator's `--input-log` (row k at kT)."""
    proc = subprocess.run(
        [
            str(build / "bin" / "sixpole-sim"),
            *("run", str(config), "--input", str(inputs), "--angles"),
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, f"sixpole-sim run: {proc.stderr}"
    header, *rows = proc.stdout.splitlines()
    assert header.split(",")[7] == "theta_1", header
    return np.array([[float(v) for v in r.split(",")] for r in rows])


def exact_motor_angle(plant: Plant, tau_1: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """w_1 and theta_1 (rad) at every step of the two-mass plant under a zero-order hold,
    from the model equations (shared/notes/model.md) with theta_1' = w_1 added."""
    m1, m2 = plant.masses
    c2, b2 = m2.stiffness, m2.damping
    # states w1, w2, phi2, theta1; input tau1
    a = np.array(
        [
            [-(b2 + m1.friction) / m1.inertia, b2 / m1.inertia, -c2 / m1.inertia, 0.0],
            [b2 / m2.inertia, -(b2 + m2.friction) / m2.inertia, c2 / m2.inertia, 0.0],
            [1.0, -1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
        ]
    )
    b = np.array([[1.0 / m1.inertia], [0.0], [0.0], [0.0]])
    big = np.zeros((5, 5))
    big[:4, :4] = a
    big[:4, 4:] = b
    e = scipy.linalg.expm(big * plant.step_s)
    ad, bd = e[:4, :4], e[:4, 4:]
    x = np.zeros(4)
    w, theta = [], []
    for t in tau_1:
        w.append(x[0])
        theta.append(x[3])
        x = ad @ x + bd[:, 0] * t
    return np.array(w), np.array(theta)


def raw_value(v: object) -> int:
    """The number behind a decoded signal (cantools names values that have a name)."""
    return int(getattr(v, "value", v))  # type: ignore[call-overload]


def f32_ulp(v: float) -> float:
    return float(np.spacing(np.float32(abs(v)))) if v != 0.0 else float(np.spacing(np.float32(0)))


class Axis:
    """An ODriveCAN on the emulator's interface that counts the steps it triggers."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="socketcan", channel=channel)
        self.drv = ODriveCAN(NODE, can_bus=self.bus)
        self.feedback: list[tuple[float, float]] = []
        self.drv.feedback_callback = lambda msg, _d: self.feedback.append(
            (float(msg.data["Pos_Estimate"]), float(msg.data["Vel_Estimate"]))
        )

    async def step(self, torque: float, timeout_s: float = 10.0) -> tuple[float, float]:
        """Set_Input_Torque (one lockstep step); returns that step's encoder estimates."""
        want = len(self.feedback) + 1
        self.drv.set_input_torque(torque)
        deadline = time.monotonic() + timeout_s
        while len(self.feedback) < want:
            assert time.monotonic() < deadline, f"no encoder estimates for step {want - 1}"
            await asyncio.sleep(0.002)
        return self.feedback[want - 1]

    def raw(self, cmd: int, data: bytes, remote: bool = False) -> None:
        self.bus.send(
            can.Message(
                arbitration_id=(NODE << 5) | cmd,
                data=data,
                is_extended_id=False,
                is_remote_frame=remote,
                dlc=len(data) if not remote else 0,
            )
        )

    def heartbeat(self) -> dict[str, Any]:
        hb = self.drv._last_heartbeat
        assert hb is not None, "no heartbeat yet"
        return hb.data

    def close(self) -> None:
        self.drv.stop()


def test_closed_loop_torque_matches_sixpole_sim(
    emulator: Start, sixpole_build: Path, tmp_path: Path, two_mass: Plant
) -> None:
    config = lockstep_config(tmp_path)
    inputs = tmp_path / "inputs.csv"
    emu = emulator(config, "--input-log", str(inputs))
    applied: list[float] = []
    tau = [0.0] * 3 + [1.2] * 150 + [-0.6] * 120 + [0.3] * 130

    async def run() -> None:
        axis = Axis(emu.channel)
        try:
            # start() waits for a heartbeat, which a lockstep step sends: torque in IDLE is
            # stored but not applied, so the plant stays at rest.
            started = asyncio.create_task(axis.drv.start())
            while not started.done():
                pos, vel = await axis.step(0.5)
                applied.append(0.0)
                assert pos == 0.0 and vel == 0.0, "torque acted in IDLE"
                await asyncio.sleep(0.05)
            await started
            assert axis.drv.axis_state == "IDLE"
            axis.drv.set_controller_mode("TORQUE_CONTROL", "PASSTHROUGH")
            axis.drv.set_axis_state_no_wait("CLOSED_LOOP_CONTROL")
            for t in tau:
                await axis.step(t)
                applied.append(float(np.float32(t)))  # CANSimple carries float32
            assert axis.drv.axis_state == "CLOSED_LOOP_CONTROL"
            iq = await axis.drv.get_iq()
            assert math.isclose(iq["Iq_Setpoint"], applied[-1] / 0.04, rel_tol=1e-6)
            assert axis.heartbeat()["Axis_Error"] == "NONE"
            got = list(axis.feedback)
        finally:
            axis.close()
        feedback.extend(got)

    feedback: list[tuple[float, float]] = []
    asyncio.run(run())
    stats = emu.stop()
    assert stats["steps"] == len(applied) == len(feedback)

    # The emulator's own record of the torque held at each step is what the sixpole-sim
    # replay uses; it is the float32 value the test sent, and 0 while IDLE.
    logged = np.loadtxt(inputs, delimiter=",", skiprows=1, ndmin=2)
    np.testing.assert_array_equal(logged[:, 1], np.array(applied))
    sim = sim_with_angles(sixpole_build, config, inputs)
    w_sim = sim[: len(applied), 1]
    theta_sim = sim[: len(applied), 7]
    vel = np.array([v for _, v in feedback])
    pos = np.array([p for p, _ in feedback])
    for k, (v, w) in enumerate(zip(vel, w_sim, strict=True)):
        want = w / (2.0 * math.pi)
        assert abs(v - want) <= 0.5 * f32_ulp(want), (k, v, want)
    for k, (p, theta) in enumerate(zip(pos, theta_sim, strict=True)):
        want = theta / (2.0 * math.pi)
        assert abs(p - want) <= 0.5 * f32_ulp(want) + 1e-15, (k, p, want)
    assert np.max(np.abs(vel)) > 0.3, "the motor never moved"

    w_ref, theta_ref = exact_motor_angle(two_mass, applied)
    # The independent reference differs from the library's coefficients by rounding only:
    # within one float32 unit of the reported speed.
    ref = w_ref / (2.0 * math.pi)
    ulps = np.spacing(np.abs(ref).astype(np.float32)).astype(float)
    assert np.all(np.abs(vel - ref) <= ulps), np.max(np.abs(vel - ref) / ulps)
    ulps = np.spacing(np.abs(theta_ref / (2.0 * math.pi)).astype(np.float32)).astype(float)
    err = np.abs(pos - theta_ref / (2.0 * math.pi))
    assert np.all(err <= ulps), np.max(err / ulps)


def test_estop_clear_errors_and_bad_frames(emulator: Start, tmp_path: Path) -> None:
    emu = emulator(lockstep_config(tmp_path))
    steps = 0

    async def run() -> None:
        nonlocal steps
        axis = Axis(emu.channel)
        try:
            started = asyncio.create_task(axis.drv.start())
            while not started.done():
                await axis.step(0.0)
                steps += 1
                await asyncio.sleep(0.05)
            axis.drv.set_controller_mode("TORQUE_CONTROL", "PASSTHROUGH")
            axis.drv.set_axis_state_no_wait("CLOSED_LOOP_CONTROL")
            for _ in range(50):
                await axis.step(1.0)
                steps += 1
            moving = axis.feedback[-1][1]
            assert moving > 0.1
            # Estop: IDLE with ESTOP_REQUESTED, no torque from then on.
            axis.raw(0x02, b"")
            await axis.step(1.0)
            steps += 1
            hb = axis.heartbeat()
            assert hb["Axis_State"] == "IDLE" and raw_value(hb["Axis_Error"]) == ESTOP
            assert (await axis.drv.get_iq())["Iq_Setpoint"] == 0.0
            before = axis.feedback[-1][1]
            for _ in range(20):
                await axis.step(1.0)
                steps += 1
            assert axis.feedback[-1][1] < before, "the motor kept its torque after Estop"
            # Bad frames, each rejected and none of them a step.
            axis.raw(0x0E, b"\x00\x00")  # short Set_Input_Torque: wrong_length
            axis.raw(0x0E, struct.pack("<f", math.nan))  # not_finite
            axis.raw(0x04, bytes(8))  # RxSdo, not spoken: bad_command
            axis.raw(0x07, struct.pack("<I", 99))  # no such state: out_of_range
            axis.raw(0x07, struct.pack("<I", 8))  # arming with an active error: bad_state
            axis.raw(0x09, bytes(8))  # a data frame on a Get_*: wrong_length
            await asyncio.sleep(0.3)
            await axis.step(0.0)
            steps += 1
            assert axis.heartbeat()["Axis_State"] == "IDLE"
            # Clear_Errors clears and does not arm; then arming works again.
            axis.drv.clear_errors()
            await axis.step(0.0)
            steps += 1
            hb = axis.heartbeat()
            assert hb["Axis_Error"] == "NONE" and hb["Axis_State"] == "IDLE"
            axis.drv.set_axis_state_no_wait("CLOSED_LOOP_CONTROL")
            await axis.step(0.0)
            steps += 1
            assert axis.heartbeat()["Axis_State"] == "CLOSED_LOOP_CONTROL"
        finally:
            axis.close()

    asyncio.run(run())
    stats = emu.stop()
    assert stats["steps"] == steps
    rejected = stats["rejected"]
    assert rejected["wrong_length"] == 2
    assert rejected["not_finite"] == 1
    assert rejected["bad_command"] == 1
    assert rejected["out_of_range"] == 1
    assert rejected["bad_state"] == 1


def test_watchdog_disarms_a_silent_host(emulator: Start, tmp_path: Path) -> None:
    """Realtime: after closed loop and one torque command the host goes silent; the axis
    watchdog (0.5 s) drops the axis to IDLE with WATCHDOG_TIMER_EXPIRED. Heartbeats every
    20 ms let odrive-can see closed loop well before the watchdog's time."""
    config = write_config(
        tmp_path,
        TWO_MASS,
        {
            "profile": "odrive",
            "node_id": NODE,
            "watchdog_timeout": 0.5,
            "heartbeat_period": 0.02,
            "vel_limit": 100.0,
        },
        "wd.yaml",
    )
    emu = emulator(config, mode="realtime")

    async def run() -> None:
        axis = Axis(emu.channel)
        try:
            await asyncio.wait_for(axis.drv.start(), 20.0)
            axis.drv.set_controller_mode("TORQUE_CONTROL", "PASSTHROUGH")
            await asyncio.wait_for(axis.drv.set_axis_state("CLOSED_LOOP_CONTROL"), 20.0)
            axis.drv.set_input_torque(0.2)
            deadline = time.monotonic() + 20.0
            while axis.heartbeat()["Axis_State"] != "IDLE":
                assert time.monotonic() < deadline, "the watchdog never tripped"
                await asyncio.sleep(0.05)
            assert raw_value(axis.heartbeat()["Axis_Error"]) == 0x01000000
        finally:
            axis.close()

    asyncio.run(run())
    stats = emu.stop()
    assert stats["watchdog_trips"] == 1


def test_pi_loop_through_odrive_can_matches_offline(
    emulator: Start, tmp_path: Path, two_mass_path: Path, two_mass: Plant
) -> None:
    """The demo's path: the PI speed controller through odrive-can (OdriveStepper) follows
    the offline prediction; only float32 torques and speeds separate them."""
    from sixpole_hil.controllers import PiSpeedController
    from sixpole_hil.loop import Profile, run_closed_loop
    from sixpole_hil.odrive import OdriveStepper, odrive_config
    from sixpole_hil.offline import OfflinePlant

    config = odrive_config(two_mass_path, tmp_path / "demo.yaml", node_id=NODE)
    emu = emulator(config)
    profile = Profile(duration_s=0.3, step_s=two_mass.step_s, setpoint_rad_s=30.0)
    inertia = sum(m.inertia for m in two_mass.masses)

    def controller() -> PiSpeedController:
        return PiSpeedController.tuned(inertia, 40.0, two_mass.step_s, 10.0)

    with OdriveStepper(emu.channel, NODE, n_masses=two_mass.n) as axis:
        trace = run_closed_loop(axis, controller(), profile)
    offline = run_closed_loop(OfflinePlant(two_mass), controller(), profile)
    emu.stop()
    assert trace.speeds[-1, 0] > 20.0
    np.testing.assert_allclose(trace.speeds[:, 0], offline.speeds[:, 0], rtol=0, atol=1e-3)


def test_readme_odrive_example(emulator: Start, tmp_path: Path) -> None:
    """The README's ODrive example runs as written against a realtime emulator configured
    with the README's can: section, and sees the motor turn."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme[readme.index("## Pointing an ODrive controller at the emulator\n") :]
    can_yaml = re.findall(r"```yaml\n(.*?)```", section, flags=re.S)[0]
    code = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    config = tmp_path / "odrive.yaml"
    config.write_text(TWO_MASS + can_yaml)
    emu = emulator(config, mode="realtime")
    channel_code = code.replace('channel="vcan0"', f'channel="{emu.channel}"')
    proc = subprocess.run(
        [sys.executable, "-c", channel_code],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    count, last = proc.stdout.split()
    assert int(count) >= 10 and float(last) > 0.0
    stats = emu.stop()
    assert sum(stats["rejected"].values()) == 0
