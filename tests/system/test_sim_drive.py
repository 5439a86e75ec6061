"""The drive's sections through sixpole-sim run, against independent expectations: ripple
at its harmonics of the motor angle (numpy's FFT of the applied torque resampled over
the angle), a load profile against the same torques given as inputs, the encoder and the
speed estimates against their definitions from the true angle, and every bad value
refused with file:line: key."""

from __future__ import annotations

import io
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

TWO_MASS = """step: 0.001
masses:
  - name: motor
    inertia: 0.012
    friction: 0.002
  - name: load
    inertia: 0.030
    stiffness: 850.0
    damping: 0.35
    friction: 0.01
"""


def sim(binary: Path, plant: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(binary), "run", str(plant), *args], capture_output=True, text=True, timeout=60
    )


def table(proc: subprocess.CompletedProcess[str]) -> dict[str, np.ndarray]:
    assert proc.returncode == 0, proc.stderr
    data = np.genfromtxt(io.StringIO(proc.stdout), delimiter=",", names=True)
    return {name: np.asarray(data[name]) for name in data.dtype.names or ()}


def test_ripple_is_at_its_harmonics_of_the_motor_angle(sixpole_sim: Path, tmp_path: Path) -> None:
    # A heavy motor driven towards 100 rad/s by the source through a stiff, damped shaft:
    # the ripple hardly moves it, and its angle sweeps many revolutions, 0.01 rad a step.
    plant = tmp_path / "ripple.yaml"
    plant.write_text(
        "step: 0.0001\nmasses:\n  - {inertia: 1.0, stiffness: 2000.0, damping: 200.0}\n"
        "actuator:\n  mass: 1\n  ripple:\n"
        "    - {order: 6, amplitude: 0.05, phase: 0.4}\n"
        "    - {order: 11, amplitude: 0.02, phase: -1.1}\n"
    )
    inputs = tmp_path / "w0.csv"
    inputs.write_text("w0\n" + "100.0\n" * 20000)
    out = table(sim(sixpole_sim, plant, "--input", str(inputs), "--angles"))
    settled = out["t"] > 0.2
    theta = out["theta_1"][settled]
    tau = out["tau_act_1"][settled]
    # Resample over whole revolutions of the angle, then one FFT bin per harmonic order.
    revs = math.floor((theta[-1] - theta[0]) / (2 * math.pi))
    assert revs >= 20
    grid = theta[0] + np.arange(revs * 256) * (2 * math.pi / 256)
    spectrum = np.fft.rfft(np.interp(grid, theta, tau)) / (revs * 256 / 2)
    orders = np.arange(len(spectrum)) / revs
    amp = np.abs(spectrum)
    for order, amplitude, phase in ((6, 0.05, 0.4), (11, 0.02, -1.1)):
        k = int(order * revs)
        assert orders[k] == order
        # Linear resampling loses (order d)^2 / 12 of the amplitude, d = 0.01 rad.
        assert amp[k] == pytest.approx(amplitude, rel=2e-3)
        # cos(order theta + phase) relative to the grid's start angle.
        want = phase + order * theta[0]
        assert math.remainder(np.angle(spectrum[k]) - want, 2 * math.pi) == pytest.approx(
            0.0, abs=3e-3
        )
    others = np.delete(amp, [0, 6 * revs, 11 * revs])
    assert others.max() < 2e-4


def test_load_profile_is_the_same_as_the_torques_given_as_inputs(
    sixpole_sim: Path, tmp_path: Path
) -> None:
    times = [0.0, 0.0125, 0.05, 0.0731, 0.12]
    loads = [(-1.0, 0.5), (2.5, 0.0), (-0.75, 1.25), (0.0, -2.0), (1.0, 1.0)]
    csv = tmp_path / "cut.csv"
    csv.write_text(
        "time,load,torque_1\n"
        + "".join(f"{t!r},{a!r},{b!r}\n" for t, (a, b) in zip(times, loads, strict=True))
    )
    steps = 200
    step = 0.001
    for interpolation in ("hold", "linear"):
        plant = tmp_path / f"load-{interpolation}.yaml"
        plant.write_text(
            TWO_MASS + f"load_profile:\n  file: cut.csv\n  interpolation: {interpolation}\n"
        )
        with_profile = table(sim(sixpole_sim, plant, "--steps", str(steps)))
        # The same torques as input columns, from the definition of each interpolation.
        t = np.arange(steps + 1) * step
        tau = np.zeros((steps + 1, 2))
        for column, mass in ((0, 1), (1, 0)):
            values = np.array([pair[column] for pair in loads])
            if interpolation == "hold":
                index = np.searchsorted(times, t + 1e-9, side="right") - 1
                tau[:, mass] = values[index]
            else:
                tau[:, mass] = np.interp(t, times, values)
        inputs = tmp_path / f"tau-{interpolation}.csv"
        inputs.write_text(
            "tau_1,tau_2\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in tau[:-1])
        )
        given = table(sim(sixpole_sim, two_mass_file(tmp_path), "--input", str(inputs)))
        for name in ("w_1", "w_2", "M_2", "Mc_2"):
            got = with_profile[name][:steps]
            if interpolation == "hold":
                # The same torques on the same steps: the same run, bit for bit.
                np.testing.assert_array_equal(got, given[name][:steps])
            else:
                np.testing.assert_allclose(got, given[name][:steps], rtol=1e-9, atol=1e-12)


def two_mass_file(folder: Path) -> Path:
    path = folder / "two-mass.yaml"
    path.write_text(TWO_MASS)
    return path


def test_encoder_and_speed_estimates_follow_their_definitions(
    sixpole_sim: Path, tmp_path: Path
) -> None:
    cpr = 2048
    span = 5
    tf = 0.004
    plant = tmp_path / "sensors.yaml"
    plant.write_text(
        TWO_MASS
        + "sensors:\n"
        + f"  - {{mass: motor, counts_per_rev: {cpr}, speed: difference, sample_steps: {span}}}\n"
        + f"  - {{mass: 2, counts_per_rev: {cpr}, speed: filter, filter_time_constant: {tf}}}\n"
    )
    inputs = tmp_path / "tau.csv"
    rng = np.random.default_rng(3)
    inputs.write_text("tau_1\n" + "".join(f"{float(v)!r}\n" for v in rng.uniform(-1, 3, 600)))
    out = table(sim(sixpole_sim, plant, "--input", str(inputs), "--angles"))
    h = 0.001
    for mass in (1, 2):
        theta = out[f"theta_{mass}"]
        counts = np.floor(theta * cpr / (2 * math.pi))
        measured = out[f"theta_meas_{mass}"]
        # Within one count below the true angle; equal to the count's angle except where
        # the printed angle sits on a count boundary.
        err = theta - measured
        assert np.all(err > -1e-9) and np.all(err < 2 * math.pi / cpr + 1e-9)
        assert np.mean(np.isclose(measured, counts * 2 * math.pi / cpr, rtol=0, atol=1e-9)) > 0.99
    counts = np.round(out["theta_meas_1"] * cpr / (2 * math.pi))
    want = np.zeros(len(counts))
    for k in range(len(counts)):
        base = k - k % span
        want[k] = (
            0.0
            if base == 0
            else (counts[base] - counts[base - span]) * 2 * math.pi / (cpr * span * h)
        )
    np.testing.assert_allclose(out["w_meas_1"], want, rtol=1e-12, atol=1e-9)
    counts = np.round(out["theta_meas_2"] * cpr / (2 * math.pi))
    alpha = -math.expm1(-h / tf)
    filt = 0.0
    want = np.zeros(len(counts))
    for k in range(len(counts)):
        step = (counts[k] - counts[k - 1]) if k > 0 else 0.0
        filt += alpha * (step * 2 * math.pi / (cpr * h) - filt)
        want[k] = filt
    np.testing.assert_allclose(out["w_meas_2"], want, rtol=1e-9, atol=1e-9)
    # The true columns are those of the plant without sensors.
    plain = table(sim(sixpole_sim, two_mass_file(tmp_path), "--input", str(inputs), "--angles"))
    np.testing.assert_array_equal(out["w_1"], plain["w_1"])


def test_noise_is_seeded(sixpole_sim: Path, tmp_path: Path) -> None:
    runs = []
    for seed in (5, 5, 6):
        plant = tmp_path / f"noise-{seed}.yaml"
        plant.write_text(
            TWO_MASS + f"seed: {seed}\nsensors:\n  - {{mass: 2, noise_std: 0.5, offset: 0.1}}\n"
        )
        runs.append(table(sim(sixpole_sim, plant, "--steps", "20000"))["w_meas_2"])
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    noise = runs[0] - 0.1  # the plant is at rest: w_2 = 0
    n = len(noise)
    assert abs(noise.mean()) < 5 * 0.5 / math.sqrt(n)
    assert noise.var() == pytest.approx(0.25, rel=5 * math.sqrt(2 / n))


BAD = [
    (
        "actuator:\n  mass: 1\n  time_constant: -0.002\n",
        3,
        "actuator.time_constant",
        "must not be negative",
    ),
    (
        "actuator:\n  - {mass: 1}\n  - {mass: motor, delay_steps: 3}\n",
        3,
        "actuator[2].mass",
        "mass 1 is already in actuator",
    ),
    ("actuator:\n  mass: gearbox\n", 2, "actuator.mass", "unknown mass 'gearbox'"),
    (
        "actuator:\n  mass: 1\n  ripple:\n    - {order: 0, amplitude: 0.1}\n",
        4,
        "actuator.ripple[1].order",
        "harmonic number",
    ),
    ("actuator:\n  mass: 1\n  slew_rate: 0\n", 3, "actuator.slew_rate", "must be positive"),
    (
        "sensors:\n  - mass: 2\n    counts_per_rev: 0\n",
        3,
        "sensors[1].counts_per_rev",
        "must be at least 1",
    ),
    ("sensors:\n  - {mass: 3}\n", 2, "sensors[1].mass", "unknown mass 3"),
    (
        "sensors:\n  - {mass: 1}\n  - {mass: 1, noise_std: 0.1}\n",
        3,
        "sensors[2].mass",
        "already in sensors",
    ),
    ("sensors:\n  - {mass: 1, speed: fast}\n", 2, "sensors[1].speed", "unknown estimate 'fast'"),
    (
        "sensors:\n  - {mass: 1, speed: filter}\n",
        2,
        "sensors[1].filter_time_constant",
        "needs a positive filter_time_constant",
    ),
    ("sensors:\n  - {mass: 1, delay_steps: 9}\n", 2, "sensors[1].delay_steps", "0..8"),
    ("sensors:\n  - {mass: 1, noise_std: -1}\n", 2, "sensors[1].noise_std", "must not be negative"),
    ("sensors:\n  - {mass: 1, gain: 0}\n", 2, "sensors[1].gain", "must be positive"),
    ("seed: -3\n", 1, "seed", "expected a whole number"),
    (
        "load_profile: {file: load.csv, interpolation: cubic}\n",
        1,
        "load_profile.interpolation",
        "unknown 'cubic'",
    ),
]


@pytest.mark.parametrize(("section", "line", "key", "problem"), BAD)
def test_bad_values_name_file_line_and_key(
    sixpole_sim: Path, tmp_path: Path, section: str, line: int, key: str, problem: str
) -> None:
    plant = tmp_path / "bad.yaml"
    plant.write_text(TWO_MASS + section)
    (tmp_path / "load.csv").write_text("time,torque_1\n0,1\n")
    proc = sim(sixpole_sim, plant, "--steps", "1")
    assert proc.returncode == 1
    assert proc.stdout == ""
    first = TWO_MASS.count("\n")
    assert f"bad.yaml:{first + line}: {key}: " in proc.stderr, proc.stderr
    assert problem in proc.stderr.split(f"{key}: ", 1)[1], proc.stderr


CSV_BAD = [
    ("time,torque_1\n0,1\n0.2,2\n0.1,3\n", 4, "time: must increase"),
    ("time,torque_3\n0,1\n", 1, "column 2 'torque_3': unknown mass"),
    ("time,motor,torque_1\n0,1,2\n", 1, "mass 1 has a column already"),
    ("time,torque_1\n0,1\n0.1\n", 3, "1 values, the header has 2"),
    ("time,torque_1\n0,abc\n", 2, "torque: expected a finite number, got 'abc'"),
    ("tau,torque_1\n0,1\n", 1, "header: expected 'time'"),
    ("time,torque_1\n", 1, "no data rows"),
]


@pytest.mark.parametrize(("text", "line", "problem"), CSV_BAD)
def test_bad_load_profiles_name_the_csv_line(
    sixpole_sim: Path, tmp_path: Path, text: str, line: int, problem: str
) -> None:
    plant = tmp_path / "p.yaml"
    plant.write_text(TWO_MASS + "load_profile: cut.csv\n")
    (tmp_path / "cut.csv").write_text(text)
    proc = sim(sixpole_sim, plant, "--steps", "1")
    assert proc.returncode == 1
    assert f"cut.csv:{line}: " in proc.stderr, proc.stderr
    assert problem in proc.stderr.split(f"cut.csv:{line}: ", 1)[1], proc.stderr


def test_emulator_refuses_the_same_values(sixpole_build: Path, tmp_path: Path) -> None:
    emu = sixpole_build / "bin" / "sixpole-emu"
    config = tmp_path / "emu.yaml"
    config.write_text(TWO_MASS + "sensors:\n  - mass: 2\n    counts_per_rev: -4\n")
    proc = subprocess.run([str(emu), "check", str(config)], capture_output=True, text=True)
    assert proc.returncode == 1
    line = TWO_MASS.count("\n") + 3
    assert f"emu.yaml:{line}: sensors[1].counts_per_rev: must be at least 1" in proc.stderr
