"""The HIL package's offline parts: its offline plant (the C kernel through the package
sixpole) against sixpole-sim, the oscillation estimator against synthetic signals, and the
example controllers' behaviour in the offline closed loop."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sixpole_hil.controllers import ActiveDampingController, PiSpeedController
from sixpole_hil.loop import Profile, run_closed_loop
from sixpole_hil.metrics import oscillation, summarise
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import read_plant, two_mass_resonance_rad_s
from tree_reference import Tree

REPO = Path(__file__).resolve().parents[2]
TWO_MASS = REPO / "examples" / "two-mass.yaml"

THREE_MASS_TIED = """\
step: 0.0005
masses:
  - {name: a, inertia: 0.02, stiffness: 300.0, damping: 0.2, friction: 0.001}
  - {name: b, inertia: 0.01, stiffness: 500.0, damping: 0.1, friction: 0.0}
  - {name: c, inertia: 0.05, stiffness: 0.0, damping: 0.05, friction: 0.02}
"""


def _sim_outputs(sim: Path, plant: Path, u: np.ndarray, tmp: Path) -> np.ndarray:
    n = u.shape[1] - 1
    inp = tmp / "u.csv"
    header = ",".join([f"tau_{i}" for i in range(1, n + 1)] + ["w0"])
    np.savetxt(inp, u, delimiter=",", header=header, comments="", fmt="%.17g")
    out = subprocess.run(
        [str(sim), "run", str(plant), "--input", str(inp)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    # Rows k = 0..N: row k is the output at t = kT with input row k (the last row reuses
    # the last input), so the first N rows are the replies to the N commands.
    return np.loadtxt(out.splitlines()[1:], delimiter=",")[: len(u)]


@pytest.mark.parametrize("text", [None, THREE_MASS_TIED], ids=["two-mass", "three-mass-tied"])
def test_offline_plant_is_sixpole_sim(sixpole_sim: Path, tmp_path: Path, text: str | None) -> None:
    path = TWO_MASS
    if text is not None:
        path = tmp_path / "plant.yaml"
        path.write_text(text)
    plant = read_plant(path)
    rng = np.random.default_rng(7)
    u = np.repeat(rng.normal(0.0, 2.0, size=(40, plant.n + 1)), 10, axis=0)
    got = _sim_outputs(sixpole_sim, path, u, tmp_path)
    model = OfflinePlant(plant, quantize=False, all_outputs=True)
    want = []
    for row in u:
        s = model.step(row[0], {i + 1: row[i] for i in range(1, plant.n)}, w0_rad_s=row[-1])
        want.append(np.concatenate([s.speeds, s.shaft, s.elastic]))
    want = np.array(want)
    t = np.arange(len(u)) * plant.step_s
    np.testing.assert_allclose(got[:, 0], t, atol=1e-12)
    # The same kernel on the same inputs: the same numbers, to the last digit printed.
    np.testing.assert_array_equal(got[:, 1:], want)


def test_oscillation_estimator_recovers_a_damped_sine_on_a_ramp() -> None:
    step, w, zeta = 1e-3, 2 * math.pi * 37.0, 0.08
    t = np.arange(300) * step
    wd = w * math.sqrt(1 - zeta**2)
    x = 3.0 * np.exp(-zeta * w * t) * np.cos(wd * t + 0.4) + 0.5 + 2.0 * t
    osc = oscillation(x, step)
    assert osc.frequency_rad_s == pytest.approx(wd, rel=2e-3)
    assert osc.damping_ratio == pytest.approx(zeta, rel=0.05)


def test_free_response_frequency_is_the_model_eigenvalue() -> None:
    plant = read_plant(TWO_MASS)
    model = OfflinePlant(plant)
    elastic = np.array([model.step(2.0).elastic[1] for _ in range(300)])
    osc = oscillation(elastic[1:], plant.step_s)
    mode = Tree.of(plant).modes()[0]
    assert osc.frequency_rad_s == pytest.approx(mode.damped_rad_s, rel=2e-3)
    assert osc.damping_ratio == pytest.approx(mode.damping_ratio, rel=0.05)
    assert mode.natural_rad_s == pytest.approx(two_mass_resonance_rad_s(plant), rel=1e-3)


def _profile(plant_step: float) -> Profile:
    return Profile(
        duration_s=1.0,
        step_s=plant_step,
        setpoint_rad_s=50.0,
        setpoint_at_s=0.02,
        load_nm=-5.0,
        load_at_s=0.5,
        load_mass=2,
    )


def test_pi_reaches_setpoint_within_its_limit_and_antiwindup_cuts_overshoot() -> None:
    plant = read_plant(TWO_MASS)
    profile = _profile(plant.step_s)
    aw = PiSpeedController.tuned(0.042, 40.0, plant.step_s, 10.0)
    wound = PiSpeedController.tuned(0.042, 40.0, plant.step_s, 10.0)
    wound.kaw = 0.0
    t_aw = run_closed_loop(OfflinePlant(plant), aw, profile)
    t_wound = run_closed_loop(OfflinePlant(plant), wound, profile)
    assert np.max(np.abs(t_aw.torque)) <= 10.0
    s_aw, s_wound = summarise(t_aw, plant, profile), summarise(t_wound, plant, profile)
    assert abs(s_aw.final_error_rad_s) < 0.05
    # a saturated acceleration at 10 N m: 50 rad/s in about 50 * 0.042 / 10 = 0.21 s
    assert 0.8 * 0.168 < s_aw.rise_time_s < 1.2 * 0.168
    assert s_aw.overshoot_pct < 0.5 * s_wound.overshoot_pct


def test_active_damping_damps_the_shaft_mode_after_a_load_step() -> None:
    plant = read_plant(TWO_MASS)
    profile = _profile(plant.step_s)
    k = round(profile.load_at_s / plant.step_s)

    def after_load(controller: object) -> np.ndarray:
        trace = run_closed_loop(OfflinePlant(plant), controller, profile)  # type: ignore[arg-type]
        return trace.elastic[k + 1 : k + 80, 1]

    pi = PiSpeedController.tuned(0.042, 40.0, plant.step_s, 10.0)
    damped = ActiveDampingController.for_plant(
        plant, PiSpeedController.tuned(0.042, 40.0, plant.step_s, 10.0), zeta=0.5
    )
    m_pi, m_damped = after_load(pi), after_load(damped)
    # With the twist-rate feedback the moment rises without ringing: either no complex
    # pole pair is left to fit, or it is well damped.
    try:
        assert oscillation(m_damped, plant.step_s).damping_ratio > 0.4
    except ValueError:
        pass

    def reversals(x: np.ndarray) -> int:
        d = np.diff(x)
        return int(np.sum(np.sign(d[1:]) != np.sign(d[:-1])))

    assert reversals(m_pi) >= 2
    assert reversals(m_damped) == 0
