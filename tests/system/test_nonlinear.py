"""Backlash, Coulomb friction and stiction (plant-file keys `backlash`, `coulomb`,
`stiction`) through `sixpole-sim run`, against the event-located hybrid ODE of
hybrid_ref.py (scipy solve_ivp, DOP853 at rtol 1e-12, its own event root finding, the
mode carried across steps rather than read back from the state).

sixpole.h states the accuracy: every event located inside its step, signals within 1e-6
of their scale on the default plant at 1 ms; here at several steps and plants. The energy
balance uses the reference's dissipation integral and the library's own angles (the input
work of a held torque over a step is tau (theta[k+1] - theta[k]), exactly).
"""

from __future__ import annotations

import io
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hybrid_ref import HybridChain, Mass

PlantWriter = Callable[..., Path]
InputWriter = Callable[..., Path]
SimRunner = Callable[..., Any]

# The accuracy sixpole.h promises, relative to each signal's largest magnitude in the run.
ACCURACY = 1e-6

# The default plant (examples/two-mass.yaml) with a gap in its shaft and friction on its
# load, the values of a small servo gearbox.
MOTOR = {"inertia": 0.012, "friction": 0.002}
LOAD = {"inertia": 0.030, "stiffness": 850.0, "damping": 0.35, "friction": 0.01}


def as_mass(spec: dict[str, float]) -> Mass:
    return Mass(**spec)


def run_both(
    write_plant: PlantWriter,
    write_input: InputWriter,
    run_sim: SimRunner,
    masses: Sequence[dict[str, float]],
    tau: Sequence[np.ndarray],
    step: float,
    angles: bool = False,
) -> tuple[np.ndarray, np.ndarray, HybridChain, str]:
    """The library's rows (t, w, M, Mc[, theta]) and the reference's (w, M, Mc), and the
    reference model (its dissipation) and sixpole-sim's stderr."""
    n = len(masses)
    plant = write_plant(step, [{"name": f"m{i + 1}", **m} for i, m in enumerate(masses)])
    columns = {f"tau_{i + 1}": list(tau[i]) for i in range(len(tau))}
    inputs = write_input(columns)
    args = ["run", plant, "--input", inputs] + (["--angles"] if angles else [])
    proc = run_sim(*args)
    lib = np.loadtxt(io.StringIO(proc.stdout), delimiter=",", skiprows=1)
    u = np.zeros((len(tau[0]), n + 1))
    for i, col in enumerate(tau):
        u[:, i] = col
    model = HybridChain([as_mass(m) for m in masses], step)
    ref = model.run(u)
    return lib, ref, model, proc.stderr


def assert_close(lib: np.ndarray, ref: np.ndarray, n: int) -> float:
    got = lib[: len(ref), 1 : 1 + 3 * n]
    worst = 0.0
    for j in range(3 * n):
        scale = float(np.max(np.abs(ref[:, j])))
        if scale == 0.0:
            assert np.all(got[:, j] == 0.0), f"column {j}: expected zero throughout"
            continue
        err = float(np.max(np.abs(got[:, j] - ref[:, j]))) / scale
        k = int(np.argmax(np.abs(got[:, j] - ref[:, j])))
        assert err <= ACCURACY, (
            f"column {j}: error {err:.3g} of its scale {scale:.4g} at row {k}: "
            f"{got[k, j]!r} against {ref[k, j]!r}"
        )
        worst = max(worst, err)
    return worst


def reversing(steps: int, level: float, step: float) -> np.ndarray:
    """A torque that steps up, reverses and drops to zero, each a third of the run; the
    switching times are fixed in seconds, so every step size sees the same physics."""
    t = np.arange(steps) * step
    end = steps * step
    return np.where(t < end / 3, level, np.where(t < 2 * end / 3, -level, 0.0))


@pytest.mark.parametrize("step", [0.5e-3, 1e-3, 2e-3])
def test_backlash_oscillation(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner, step: float
) -> None:
    """The shaft rattles through its gap under a reversing motor torque: contact made and
    lost many times, both sides."""
    masses = [MOTOR, {**LOAD, "backlash": 0.02}]
    steps = round(0.9 / step)
    lib, ref, _, err = run_both(
        write_plant, write_input, run_sim, masses, [reversing(steps, 0.5, step)], step
    )
    assert err == ""
    assert_close(lib, ref, 2)
    contact = lib[: len(ref), 1 + 2 * 2 + 1] != 0.0
    assert np.count_nonzero(np.diff(contact.astype(int))) >= 6, "too few contact changes"


@pytest.mark.parametrize("step", [0.5e-3, 1e-3, 2e-3])
def test_coulomb_stick_slip(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner, step: float
) -> None:
    """Coulomb friction and stiction on the load: it breaks away, slides, reverses, and
    sticks for good once the torque is off (its speed exactly 0 from then on)."""
    masses = [MOTOR, {**LOAD, "coulomb": 0.15, "stiction": 0.2}]
    steps = round(1.5 / step)
    tau = np.where(np.arange(steps) * step < 0.6, reversing(steps, 0.6, step * 2.5), 0.0)
    lib, ref, _, err = run_both(write_plant, write_input, run_sim, masses, [tau], step)
    assert err == ""
    assert_close(lib, ref, 2)
    w2 = lib[:, 2]
    tail = w2[-int(0.1 / step) :]
    assert np.all(tail == 0.0), "the load should rest exactly at the end"
    assert np.all(ref[-int(0.1 / step) :, 1] == 0.0)


@pytest.mark.parametrize("step", [1e-3, 2e-3])
def test_backlash_and_friction(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner, step: float
) -> None:
    """Both at once on the load, friction on the motor too: contact adds its damping
    moment to a stuck load, which then breaks away at that instant."""
    masses = [
        {**MOTOR, "coulomb": 0.02},
        {**LOAD, "backlash": 0.02, "coulomb": 0.05, "stiction": 0.08},
    ]
    steps = round(1.0 / step)
    lib, ref, _, err = run_both(
        write_plant, write_input, run_sim, masses, [reversing(steps, 0.5, step)], step
    )
    assert err == ""
    assert_close(lib, ref, 2)


def test_three_masses_gear(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner
) -> None:
    """A three-mass chain with a gear behind the gap and torques on two masses."""
    step = 1e-3
    masses = [
        {"inertia": 0.01, "friction": 0.001, "coulomb": 0.03, "stiction": 0.05},
        {"inertia": 0.004, "stiffness": 400.0, "damping": 0.2, "gear": 2.5, "backlash": 0.01},
        {"inertia": 0.05, "stiffness": 1200.0, "damping": 0.5, "friction": 0.02},
    ]
    steps = 900
    t = np.arange(steps) * step
    tau1 = reversing(steps, 0.4, step)
    tau3 = 0.2 * np.sin(2 * np.pi * 3 * t)
    lib, ref, _, err = run_both(
        write_plant, write_input, run_sim, masses, [tau1, np.zeros(steps), tau3], step
    )
    assert err == ""
    assert_close(lib, ref, 3)


def test_energy_balance(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner
) -> None:
    """Kinetic + elastic + dissipated = input work at every sample: switches neither add
    nor lose energy beyond what damping and friction dissipate."""
    step = 1e-3
    masses = [
        {**MOTOR, "coulomb": 0.02, "stiction": 0.03},
        {**LOAD, "backlash": 0.02, "coulomb": 0.05, "stiction": 0.08},
    ]
    steps = 900
    tau = reversing(steps, 0.5, step)
    lib, _, model, err = run_both(
        write_plant, write_input, run_sim, masses, [tau], step, angles=True
    )
    assert err == ""
    n = 2
    inertia = np.array([m["inertia"] for m in masses])
    stiffness = np.array([m.get("stiffness", 0.0) for m in masses])
    w = lib[:, 1 : 1 + n]
    mc = lib[:, 1 + 2 * n : 1 + 3 * n]
    theta1 = lib[:, 1 + 3 * n]
    kinetic = 0.5 * (w**2) @ inertia
    elastic = np.zeros(len(lib))
    elastic += np.where(stiffness[1] > 0, mc[:, 1] ** 2 / (2 * stiffness[1]), 0.0)
    work = np.concatenate([[0.0], np.cumsum(tau[:-1] * np.diff(theta1[:steps]))])
    # The reference's dissipation, row by row.
    again = HybridChain([as_mass(m) for m in masses], step)
    dissipated = [0.0]
    u = np.zeros((steps, n + 1))
    u[:, 0] = tau
    for k in range(steps - 1):
        again.advance(u[k])
        dissipated.append(again.dissipated)
    balance = kinetic[:steps] + elastic[:steps] + np.array(dissipated) - work
    scale = float(np.max(np.abs(work)))
    assert scale > 0.05
    assert float(np.max(np.abs(balance))) <= ACCURACY * scale
    assert model.dissipated > 0.0


def test_stiction_hold_and_break_away(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner
) -> None:
    """A torque up to Ms never moves a stuck mass (speed and angle exactly 0); above Ms it
    breaks away in that very step and accelerates at (tau - Mf) / I."""
    step = 1e-3
    inertia, mf, ms = 0.012, 0.1, 0.2
    hold = np.linspace(-ms, ms, 301)
    push = 0.25
    tau = np.concatenate([hold, np.full(100, push)])
    plant = write_plant(step, [{"inertia": inertia, "coulomb": mf, "stiction": ms}])
    proc = run_sim("run", plant, "--input", write_input({"tau_1": list(tau)}), "--angles")
    data = np.loadtxt(io.StringIO(proc.stdout), delimiter=",", skiprows=1)
    w = data[:, 1]
    theta = data[:, 4]
    first = len(hold)
    assert np.all(w[: first + 1] == 0.0) and np.all(theta[: first + 1] == 0.0)
    t = (np.arange(len(w)) - first) * step
    want = (push - mf) / inertia * t
    assert np.allclose(w[first:], want[first:], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("extra", "key", "message"),
    [
        ({"backlash": "-0.01"}, "backlash", "must not be negative"),
        ({"backlash": ".nan"}, "backlash", "must be a finite number"),
        ({"coulomb": "-1"}, "coulomb", "must not be negative"),
        ({"stiction": "-1"}, "stiction", "must not be negative"),
        ({"coulomb": "0.5", "stiction": "0.4"}, "stiction", "must not be below the Coulomb"),
        ({"backlash": "oops"}, "backlash", "expected a number"),
    ],
)
def test_bad_values(
    write_plant: PlantWriter, run_sim: SimRunner, extra: dict[str, str], key: str, message: str
) -> None:
    masses = [MOTOR, {"name": "load", **LOAD, **extra}]
    plant = write_plant(1e-3, masses)
    proc = run_sim("run", plant, "--steps", "3", check=False)
    assert proc.returncode == 1
    line = next(i for i, text in enumerate(plant.read_text().splitlines(), 1) if f"{key}:" in text)
    assert f"{plant}:{line}: masses[2].{key}" in proc.stderr
    if message not in ("expected a number", "must be a finite number"):
        assert "mass 2 ('load')" in proc.stderr
    assert message in proc.stderr


def test_gap_without_spring(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    plant = write_plant(1e-3, [{"name": "motor", "inertia": 0.01, "backlash": 0.02}])
    proc = run_sim("run", plant, "--steps", "3", check=False)
    assert proc.returncode == 1
    line = next(i for i, text in enumerate(plant.read_text().splitlines(), 1) if "backlash" in text)
    assert (
        f"{plant}:{line}: masses[1].backlash: mass 1 ('motor'): backlash needs a shaft with "
        "stiffness" in proc.stderr
    )


def test_too_many_elements(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    masses = [{"inertia": 0.01, "coulomb": 0.1}] + [
        {"inertia": 0.01, "stiffness": 100.0, "backlash": 0.01, "coulomb": 0.1} for _ in range(2)
    ]
    plant = write_plant(1e-3, masses)
    proc = run_sim("run", plant, "--steps", "3", check=False)
    assert proc.returncode == 1
    assert "masses[3].backlash: mass 3 ('mass3'): more than 4 backlash" in proc.stderr


@pytest.mark.parametrize("method", ["tustin", "component"])
def test_other_methods_refused(write_plant: PlantWriter, run_sim: SimRunner, method: str) -> None:
    plant = write_plant(1e-3, [MOTOR, {**LOAD, "coulomb": 0.05}])
    proc = run_sim("run", plant, "--steps", "3", "--method", method, check=False)
    assert proc.returncode == 1
    assert "use --method zoh" in proc.stderr


def test_event_bound_warning(
    write_plant: PlantWriter, run_sim: SimRunner, write_input: InputWriter
) -> None:
    """A gap that rattles faster than a step can hold: sixpole-sim says how many steps hit
    the bound."""
    plant = write_plant(
        0.02, [{"inertia": 0.012}, {"inertia": 0.03, "stiffness": 85000.0, "backlash": 1e-4}]
    )
    proc = run_sim("run", plant, "--input", write_input({"tau_1": [5.0] + [0.0] * 49}))
    assert (
        "warning: in " in proc.stderr and "more than 4 backlash or friction events" in proc.stderr
    )


@pytest.fixture
def sixpole_emu(sixpole_build: Path) -> Path:
    emu = sixpole_build / "bin" / "sixpole-emu"
    if not emu.is_file():
        raise FileNotFoundError(f"{emu} is missing: build the sixpole-emu target")
    return emu


def test_emulator_sets_up_the_nonlinear_plant(sixpole_emu: Path, write_plant: PlantWriter) -> None:
    """`sixpole-emu check` runs the emulator's own set-up: the plant with a gap and
    friction is stepped by sp_step_nl (its modes reported), and too many elements are
    refused with the file, key and mass."""
    masses = [
        {"name": "motor", **MOTOR, "coulomb": 0.02},
        {"name": "load", **LOAD, "backlash": 0.02},
    ]
    plant = write_plant(1e-3, masses)
    plant.write_text(plant.read_text() + "can:\n  interface: vcan0\n")
    done = subprocess.run(
        [str(sixpole_emu), "check", str(plant)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert "2 backlash and friction elements (4 modes, " in done.stdout
    many = [{"name": "m1", "inertia": 0.01, "coulomb": 0.1}] + [
        {"name": f"m{i}", "inertia": 0.01, "stiffness": 100.0, "backlash": 0.01, "coulomb": 0.1}
        for i in (2, 3)
    ]
    bad = write_plant(1e-3, many)
    bad.write_text(bad.read_text() + "can:\n  interface: vcan0\n")
    done = subprocess.run(
        [str(sixpole_emu), "check", str(bad)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 1
    assert (
        f"{bad}: masses[3].backlash: mass 3 ('m3'): invalid component parameter (at most 4"
        in done.stderr
    )
