"""Closed loops over a real vcan interface against sixpole-emu, judged by the offline run
(sixpole_hil.offline: the library's kernel through the package sixpole, so the same bits)
and by the independent scipy model (tests/system/tree_reference.py) and its eigenvalues."""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from sixpole_hil.controllers import ActiveDampingController, PiSpeedController
from sixpole_hil.dbc import Layout
from sixpole_hil.emulator import RunningEmulator
from sixpole_hil.loop import Profile, run_closed_loop
from sixpole_hil.metrics import oscillation, summarise
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import Plant, two_mass_resonance_rad_s
from tree_reference import Tree

Start = Callable[..., RunningEmulator]


def _profile(plant: Plant) -> Profile:
    return Profile(
        duration_s=0.8,
        step_s=plant.step_s,
        setpoint_rad_s=50.0,
        setpoint_at_s=0.02,
        load_nm=-5.0,
        load_at_s=0.45,
        load_mass=2,
    )


@pytest.mark.parametrize("kind", ["pi", "damped"])
def test_closed_loop_reaches_the_setpoint_as_the_offline_run_predicts(
    emulator: Start, two_mass_path: Path, two_mass: Plant, kind: str
) -> None:
    def controller() -> PiSpeedController | ActiveDampingController:
        pi = PiSpeedController.tuned(0.042, 40.0, two_mass.step_s, 10.0)
        return pi if kind == "pi" else ActiveDampingController.for_plant(two_mass, pi)

    profile = _profile(two_mass)
    emu = emulator(two_mass_path)
    with emu.client() as client:
        client.reset()
        over_can = run_closed_loop(client, controller(), profile)
    stats = emu.stop()
    offline = run_closed_loop(OfflinePlant(two_mass), controller(), profile)

    assert len(over_can.t) == profile.n_steps
    np.testing.assert_array_equal(over_can.t, offline.t)
    # Same float32 commands, same kernel, same output rounding: the same numbers.
    np.testing.assert_array_equal(over_can.speeds, offline.speeds)
    np.testing.assert_array_equal(over_can.elastic, offline.elastic)
    np.testing.assert_array_equal(over_can.torque, offline.torque)
    summary = summarise(over_can, two_mass, profile)
    assert abs(summary.final_error_rad_s) < 0.1
    assert not np.any(over_can.watchdog[1:])
    assert stats["steps"] == profile.n_steps
    assert sum(stats["rejected"].values()) == 0


def test_resonance_in_the_shaft_moment_over_can_matches_the_model(
    emulator: Start, two_mass_path: Path, two_mass: Plant
) -> None:
    emu = emulator(two_mass_path)
    with emu.client() as client:
        client.reset()
        elastic = np.array([client.step(2.0).elastic[1] for _ in range(400)])
    emu.stop()
    osc = oscillation(elastic[1:], two_mass.step_s)  # from the step on, the free response
    mode = Tree.of(two_mass).modes()[0]
    assert osc.frequency_rad_s == pytest.approx(mode.damped_rad_s, rel=5e-3)
    assert osc.damping_ratio == pytest.approx(mode.damping_ratio, rel=0.1)
    assert osc.frequency_rad_s == pytest.approx(two_mass_resonance_rad_s(two_mass), rel=1e-2)


def test_the_watchdog_cuts_the_motor_torque_a_timeout_after_each_command(
    emulator: Start, two_mass_path: Path, two_mass: Plant, tmp_path: Path
) -> None:
    """Lockstep, so judged by step index and never by the sandbox's clock: with ten plant
    steps per command and a watchdog of 4.5 ms (five steps at 1 ms), each command drives
    the motor for five steps and the watchdog then holds the safe torque (0 N m) for the
    other five (PROTOCOL.md, Watchdog: the timeout counts steps without a CMD_TORQUE_1).
    The replies equal the scipy model stepped with exactly that torque, to the DBC's
    resolution; the emulator counts one trip per command, and every reply, taken just
    after a command, shows the watchdog clear."""
    per, cut = 10, 5
    config = tmp_path / "watchdog.yaml"
    config.write_text(
        two_mass_path.read_text().split("\ncan:\n", 1)[0]
        + "\ncan:\n  output_every: 10\n  watchdog_timeout: 0.0045\n  send_shaft: true\n"
    )
    commands = [0.0] * 2 + [3.0] * 30 + [-1.5] * 28
    emu = emulator(config)
    with emu.client() as client:
        client.reset()
        samples = [client.step(tau) for tau in commands]
    stats = emu.stop()

    ad, bd, c, d = Tree.of(two_mass).discretise()
    layout = Layout.from_dbc(emu.dbc)
    x = np.zeros(ad.shape[0])
    u = np.zeros(two_mass.n + 1)
    n = two_mass.n
    for j, (tau, sample) in enumerate(zip(commands, samples, strict=True)):
        assert sample.step == j * per and not sample.status.watchdog
        for k in range(per):
            u[0] = tau if k < cut else 0.0
            y = c @ x + d @ u
            if k == 0:
                for kind, block in (("SPEED", 0), ("SHAFT", 1), ("ELASTIC", 2)):
                    for sig in layout.signals(kind):
                        want = y[block * n + sig.mass - 1]
                        got = sample[kind][sig.mass - 1]
                        assert abs(got - want) <= 0.5 * sig.scale * (1 + 1e-9) + 1e-9 * abs(want), (
                            f"reply {j}: {sig.name} {got} over CAN, {want} from the model"
                        )
            x = ad @ x + bd @ u
    assert max(abs(s.speeds[0]) for s in samples) > 1.0, "the motor never moved"
    assert stats["watchdog_trips"] == len(commands)
    assert stats["steps"] == per * len(commands)


def test_a_controller_with_only_python_can_and_the_dbc_drives_the_emulator(
    emulator: Start, sixpole_build: Path, two_mass_path: Path, vcan_channel: str
) -> None:
    """What a user outside this repository has: the DBC sixpole-emu prints, and python-can."""
    dbc_text = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-emu"), "dbc", str(two_mass_path)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    db = cantools.database.load_string(dbc_text, database_format="dbc")
    cmd = db.get_message_by_name("CMD_TORQUE_1")
    status = db.get_message_by_name("STATUS")
    speeds = db.get_message_by_name("OUT_SPEED_1")
    emulator(two_mass_path)

    setpoint, kp, limit = 20.0, 0.5, 5.0
    speed = 0.0
    with can.Bus(interface="socketcan", channel=vcan_channel) as bus:
        for k in range(600):
            torque = max(-limit, min(limit, kp * (setpoint - speed)))
            data = cmd.encode({"TORQUE_1": torque, "TORQUE_1_CNT": k % 256})
            bus.send(can.Message(arbitration_id=cmd.frame_id, data=data, is_extended_id=False))
            while True:
                frame = bus.recv(timeout=5.0)
                assert frame is not None, f"no reply to command {k}"
                if frame.arbitration_id == speeds.frame_id:
                    speed = speeds.decode(frame.data)["SPEED_1"]
                elif frame.arbitration_id == status.frame_id:
                    assert status.decode(frame.data)["STEP"] == k
                    break
    # A P controller on a plant with friction d settles where kp (r - w) balances the
    # friction of both masses: w = kp r / (kp + d1 + d2).
    assert speed == pytest.approx(kp * setpoint / (kp + 0.002 + 0.01), abs=0.05)
