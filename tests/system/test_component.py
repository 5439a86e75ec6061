"""`sixpole-sim transient` and `sixpole-sim freq` against independent references.

Transient functions are checked against the matrix exponential of the component's own
physical state-space realisation (states: speed w_i and shaft twist theta_i; inputs
w_{i-1}, M_{i,i+1}, M_i), by scipy.linalg.expm, or by mpmath at 40 digits where the
component is so stiff that double-precision squaring would lose the slow mode. Nothing
there knows about roots or damping regimes. The frequency response is checked against
eq. (19) evaluated with numpy polynomials. Plants are random, in every regime, with the
component placed anywhere in a chain.
"""

from __future__ import annotations

import math
import subprocess
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mpmath
import numpy as np
import pytest
import scipy.linalg

PlantWriter = Callable[..., Path]
SimRunner = Callable[..., "subprocess.CompletedProcess[str]"]

TRANSIENT_HEADER = "t," + ",".join(f"f_{i}{j}" for i in range(1, 4) for j in range(1, 4))
DIRECT_HEADER = ",".join(f"d_{i}{j}" for i in range(1, 4) for j in range(1, 4))
FREQ_HEADER = "f," + ",".join(f"mag_{i}{j},phase_{i}{j}" for i in range(1, 4) for j in range(1, 4))
# Beyond this |A| t, expm in double loses digits of the slow mode: use mpmath.
STIFF_NORM = 1e4
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Component:
    inertia: float
    stiffness: float
    damping: float
    friction: float

    def as_mass(self, name: str) -> dict[str, object]:
        return {
            "name": name,
            "inertia": self.inertia,
            "stiffness": self.stiffness,
            "damping": self.damping,
            "friction": self.friction,
        }


# ---- references ------------------------------------------------------------------


def realisation(c: Component) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the component with a balanced twist state theta = alpha x2."""
    rate = (c.damping + c.friction) / c.inertia
    if c.stiffness > 0.0:
        alpha = math.sqrt(c.inertia / c.stiffness)
    elif rate > 0.0:
        alpha = 1.0 / rate
    else:
        alpha = 1.0
    i, k, b = c.inertia, c.stiffness, c.damping
    a_mat = np.array([[-rate, k * alpha / i], [-1.0 / alpha, 0.0]])
    b_mat = np.array([[b / i, -1.0 / i, -1.0 / i], [1.0 / alpha, 0.0, 0.0]])
    c_mat = np.array([[1.0, 0.0], [-b, k * alpha], [0.0, k * alpha]])
    d_mat = np.zeros((3, 3))
    d_mat[1, 0] = b
    return a_mat, b_mat, c_mat, d_mat


def augmented_exp(a_mat: np.ndarray, b_mat: np.ndarray, t: float, precise: bool) -> np.ndarray:
    """e^(M t) for M = [[A, B], [0, 0]]: its top rows are [e^(A t), int_0^t e^(A s) ds B]."""
    m = np.zeros((5, 5))
    m[:2, :2] = a_mat * t
    m[:2, 2:] = b_mat * t
    if not precise:
        return scipy.linalg.expm(m)
    with mpmath.workdps(40):
        e = mpmath.expm(mpmath.matrix(m.tolist()))
        return np.array([[float(e[r, col]) for col in range(5)] for r in range(5)])


def reference_transient(c: Component, kind: str, times: np.ndarray) -> np.ndarray:
    """Rows of the nine step (with the direct term) or impulse (without) responses."""
    a_mat, b_mat, c_mat, d_mat = realisation(c)
    precise = float(np.abs(a_mat).sum(axis=1).max()) * float(times.max()) > STIFF_NORM
    rows = []
    for t in times:
        e = augmented_exp(a_mat, b_mat, float(t), precise)
        if kind == "step":
            resp = c_mat @ e[:2, 2:] + d_mat
        else:
            resp = c_mat @ e[:2, :2] @ b_mat
        rows.append(resp.reshape(9))
    return np.array(rows)


def eq19(c: Component, s: np.ndarray) -> np.ndarray:
    """W(s) of eq. (19), elements along the last axis (row-major). An element whose
    numerator vanishes identically is +0, not the signed zero of 0 / B(s)."""
    i, k, b, d = c.inertia, c.stiffness, c.damping, c.friction
    shaft = [b, k]
    numerators = [
        shaft,
        [-1.0, 0.0],
        [-1.0, 0.0],
        list(np.polymul(shaft, [i, d])),
        shaft,
        shaft,
        [k * i, k * d],
        [k],
        [k],
    ]
    den = np.polyval([i, d + b, k], s)
    w = np.zeros((*np.shape(s), 9), dtype=complex)
    for col, num in enumerate(numerators):
        if any(x != 0.0 for x in num):
            w[..., col] = np.polyval(num, s) / den
    return w


# ---- random components -----------------------------------------------------------

REGIMES = [
    "underdamped",
    "lightly damped",
    "overdamped",
    "strongly overdamped",
    "critical",
    "critical-1e-12",
    "critical+1e-12",
    "critical-1e-8",
    "critical+1e-8",
    "critical-1e-4",
    "critical+1e-4",
    "c = 0",
    "c = 0, d = 0",
    "c = 0, b = 0",
    "undamped",
    "pure inertia",
]


def make_component(rng: np.random.Generator, regime: str) -> Component:
    """A random component in the given regime. For the critical ones, the relative
    discriminant (w0^2 - sigma^2) / w0^2 is the number in the name."""
    inertia = 10.0 ** rng.uniform(-3.0, 1.0)
    w0 = 10.0 ** rng.uniform(0.0, 3.0)
    share = rng.uniform(0.05, 0.95)
    if regime.startswith("critical"):
        rel = float(regime[len("critical") :] or 0.0)
        zeta = math.sqrt(1.0 - rel)
    else:
        zeta = {
            "underdamped": rng.uniform(0.05, 0.9),
            "lightly damped": 10.0 ** rng.uniform(-3.0, -1.5),
            "overdamped": rng.uniform(1.2, 20.0),
            "strongly overdamped": 10.0 ** rng.uniform(2.5, 3.5),
        }.get(regime, 1.0)
    stiffness = inertia * w0 * w0
    rate = 2.0 * zeta * w0 * inertia
    damping, friction = share * rate, (1.0 - share) * rate
    if regime.startswith("c = 0"):
        stiffness = 0.0
        rate = 10.0 ** rng.uniform(-2.0, 1.0) * inertia * 10.0
        damping, friction = share * rate, (1.0 - share) * rate
        if regime == "c = 0, d = 0":
            damping, friction = rate, 0.0
        elif regime == "c = 0, b = 0":
            damping, friction = 0.0, rate
    elif regime == "undamped":
        damping = friction = 0.0
    elif regime == "pure inertia":
        stiffness = damping = friction = 0.0
    return Component(inertia, stiffness, damping, friction)


def chain_with(
    rng: np.random.Generator, comp: Component, position: int, n: int
) -> list[dict[str, object]]:
    """n masses, component `comp` at 1-based `position`, the others random."""
    masses = []
    for m in range(1, n + 1):
        if m == position:
            masses.append(comp.as_mass(f"m{m}"))
        else:
            other = Component(
                10.0 ** rng.uniform(-2, 0),
                0.0 if m == 1 else 10.0 ** rng.uniform(1, 3),
                0.0 if m == 1 else rng.uniform(0.0, 0.5),
                rng.uniform(0.0, 0.1),
            )
            masses.append(other.as_mass(f"m{m}"))
    return masses


def parse_csv(stdout: str, header: str) -> np.ndarray:
    lines = stdout.splitlines()
    assert lines, "no output"
    assert lines[0] == header, f"unexpected header {lines[0]!r}"
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data.ndim == 2 and data.shape[1] == header.count(",") + 1
    return data


def assert_close_to_scale(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Column-wise |got - want| <= TOLERANCE * max |want| (an identically zero column
    must come out as zero to the precision of the others)."""
    overall = float(np.abs(want).max())
    for col in range(want.shape[1]):
        scale = float(np.abs(want[:, col]).max())
        if scale <= 1e-14 * overall:
            scale = overall
        err = float(np.abs(got[:, col] - want[:, col]).max())
        assert err <= TOLERANCE * scale, (
            f"{what}, column {col + 1}: error {err:.3g} = {err / scale:.3g} of the scale "
            f"{scale:.3g}"
        )


def component_plant(
    write_plant: PlantWriter, seed: int, regime: str
) -> tuple[Path, Component, int]:
    rng = np.random.default_rng(seed)
    comp = make_component(rng, regime)
    n = int(rng.integers(1, 5))
    position = int(rng.integers(1, n + 1))
    path = write_plant(step=1e-3, masses=chain_with(rng, comp, position, n))
    return path, comp, position


# ---- transient ---------------------------------------------------------------------


@pytest.mark.parametrize("seed", [11, 12, 13])
@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("kind", ["step", "impulse"])
def test_transient_matches_expm(
    write_plant: PlantWriter, run_sim: SimRunner, regime: str, seed: int, kind: str
) -> None:
    path, comp, mass = component_plant(write_plant, seed * 100 + REGIMES.index(regime), regime)
    points = 41
    proc = run_sim("transient", path, "--mass", mass, "--kind", kind, "--points", points)
    data = parse_csv(proc.stdout, TRANSIENT_HEADER)
    assert data.shape[0] == points
    times = data[:, 0]
    assert times[0] == 0.0 and times[-1] > 0.0
    np.testing.assert_allclose(times, np.linspace(0.0, times[-1], points), rtol=1e-15, atol=0)
    want = reference_transient(comp, kind, times)
    assert_close_to_scale(data[:, 1:], want, f"{kind} of {comp} ({regime})")


@pytest.mark.parametrize("regime", ["underdamped", "critical+1e-8", "strongly overdamped"])
def test_transient_explicit_span_and_limits(
    write_plant: PlantWriter, run_sim: SimRunner, regime: str
) -> None:
    """With --t-end the last row is at T exactly; at t = 0 the step responses equal the
    direct terms; far out they reach W(0) of eq. (19)."""
    path, comp, mass = component_plant(write_plant, 7, regime)
    sigma = (comp.damping + comp.friction) / (2.0 * comp.inertia)
    w0sq = comp.stiffness / comp.inertia
    slow = sigma if w0sq > sigma * sigma else w0sq / (sigma + math.sqrt(sigma * sigma - w0sq))
    t_end = 60.0 / slow
    proc = run_sim("transient", path, "--mass", mass, "--t-end", repr(t_end), "--points", 7)
    data = parse_csv(proc.stdout, TRANSIENT_HEADER)
    assert data[-1, 0] == t_end
    direct = np.zeros(9)
    direct[3] = comp.damping
    np.testing.assert_array_equal(data[0, 1:], direct)
    dc = eq19(comp, np.array([0.0 + 0.0j]))[0].real
    np.testing.assert_allclose(data[-1, 1:], dc, rtol=1e-12, atol=1e-12 * np.abs(dc).max())


@pytest.mark.parametrize("regime", ["underdamped", "c = 0", "pure inertia"])
def test_direct_terms(write_plant: PlantWriter, run_sim: SimRunner, regime: str) -> None:
    """--direct gives lim_{s -> inf} W(s): all zero but d_21 = b."""
    path, comp, mass = component_plant(write_plant, 5, regime)
    data = parse_csv(run_sim("transient", path, "--mass", mass, "--direct").stdout, DIRECT_HEADER)
    assert data.shape == (1, 9)
    scale = (
        1.0
        + (comp.damping + comp.friction) / comp.inertia
        + math.sqrt(comp.stiffness / comp.inertia)
    )
    near = np.abs(eq19(comp, np.array([1j * scale]))[0])
    far = eq19(comp, np.array([1e8j * scale]))[0]
    assert np.all(np.abs(far - data[0]) <= 1e-6 * (near + np.abs(data[0])))
    assert data[0, 3] == comp.damping
    assert np.count_nonzero(np.delete(data[0], 3)) == 0


def test_step_derivative_is_impulse(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    """d/dt h = g, by fourth-order differences of the printed step responses."""
    path, _, mass = component_plant(write_plant, 3, "underdamped")
    args = ("transient", path, "--mass", mass, "--points", 4001)
    h = parse_csv(run_sim(*args).stdout, TRANSIENT_HEADER)
    g = parse_csv(run_sim(*args, "--kind", "impulse").stdout, TRANSIENT_HEADER)
    dt = h[1, 0] - h[0, 0]
    dh = (h[:-4, 1:] - 8 * h[1:-3, 1:] + 8 * h[3:-1, 1:] - h[4:, 1:]) / (12.0 * dt)
    scale = np.abs(g[:, 1:]).max(axis=0)
    assert np.all(np.abs(dh - g[2:-2, 1:]).max(axis=0) <= 1e-7 * scale)


# ---- freq ----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [21, 22])
@pytest.mark.parametrize("regime", REGIMES)
def test_freq_matches_eq19(
    write_plant: PlantWriter, run_sim: SimRunner, regime: str, seed: int
) -> None:
    path, comp, mass = component_plant(write_plant, seed * 100 + REGIMES.index(regime), regime)
    # An even count keeps the undamped resonance, at the centre of the default span,
    # between two samples.
    points = 200
    data = parse_csv(run_sim("freq", path, "--mass", mass, "--points", points).stdout, FREQ_HEADER)
    f = data[:, 0]
    assert data.shape[0] == points
    if comp.stiffness > 0.0:
        f0 = math.sqrt(comp.stiffness / comp.inertia) / (2.0 * math.pi)
    elif comp.damping + comp.friction > 0.0:
        f0 = (comp.damping + comp.friction) / (2.0 * math.pi * comp.inertia)
    else:
        f0 = 1.0
    np.testing.assert_allclose([f[0], f[-1]], [f0 / 100.0, f0 * 100.0], rtol=1e-14)
    np.testing.assert_allclose(np.diff(np.log(f)), math.log(1e4) / (points - 1), rtol=1e-9)
    w = eq19(comp, 2j * np.pi * f)
    mag = data[:, 1::2]
    phase = data[:, 2::2]
    np.testing.assert_allclose(mag, np.abs(w), rtol=1e-11, atol=0)
    want_phase = np.unwrap(np.angle(w, deg=True), period=360.0, axis=0)
    np.testing.assert_allclose(phase, want_phase, rtol=0, atol=1e-8)
    assert np.all(np.abs(np.diff(phase, axis=0)) <= 180.0)


def test_freq_explicit_range_and_dc(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    """W(j w) approaches W(0) at low frequency; one given end puts the other 4 decades
    away; both given are used as they are."""
    path, comp, mass = component_plant(write_plant, 9, "overdamped")
    data = parse_csv(
        run_sim(
            "freq", path, "--mass", mass, "--f-min", "1e-9", "--f-max", "1e-7", "--points", 3
        ).stdout,
        FREQ_HEADER,
    )
    np.testing.assert_array_equal(data[[0, -1], 0], [1e-9, 1e-7])
    np.testing.assert_allclose(data[1, 0], 1e-8, rtol=1e-14)
    dc = np.abs(eq19(comp, np.array([0j]))[0])
    f0 = math.sqrt(comp.stiffness / comp.inertia) / (2.0 * math.pi)
    size = np.abs(eq19(comp, np.array([2j * math.pi * f0]))[0])
    assert np.all(np.abs(data[0, 1::2] - dc) <= 1e-6 * np.maximum(dc, size))
    one_end = parse_csv(run_sim("freq", path, "--mass", mass, "--f-min", "3").stdout, FREQ_HEADER)
    np.testing.assert_allclose(one_end[[0, -1], 0], [3.0, 3e4], rtol=1e-14)
    other_end = parse_csv(
        run_sim("freq", path, "--mass", mass, "--f-max", "50").stdout, FREQ_HEADER
    )
    np.testing.assert_allclose(other_end[[0, -1], 0], [5e-3, 50.0], rtol=1e-14)


# ---- command line ----------------------------------------------------------------------

TWO_MASSES = [
    {"name": "motor", "inertia": 0.012, "friction": 0.002},
    {"name": "load", "inertia": 0.030, "stiffness": 850.0, "damping": 0.35, "friction": 0.01},
]


@pytest.mark.parametrize("command", ["transient", "freq"])
def test_help(run_sim: SimRunner, command: str) -> None:
    proc = run_sim(command, "--help")
    assert proc.stdout.startswith(f"Usage: sixpole-sim {command} PLANT.yaml --mass i")
    assert "--points" in proc.stdout and "Exit status" in proc.stdout


BAD_ARGUMENTS: Sequence[tuple[str, Sequence[str], str]] = [
    ("transient", ["--mass", "3"], "sixpole-sim transient: --mass 3: the plant has 2 masses"),
    ("transient", ["--mass", "0"], "--mass 0: expected a mass number"),
    ("transient", ["--mass", "two"], "--mass two: expected a mass number"),
    ("transient", [], "--mass i is required"),
    ("transient", ["--mass", "1", "--kind", "ramp"], "--kind ramp: expected step or impulse"),
    ("transient", ["--mass", "1", "--t-end", "0"], "--t-end 0: expected a positive"),
    ("transient", ["--mass", "1", "--t-end", "-1"], "--t-end -1: expected a positive"),
    ("transient", ["--mass", "1", "--t-end", "nan"], "--t-end nan: expected a positive"),
    ("transient", ["--mass", "1", "--t-end", "inf"], "--t-end inf: expected a positive"),
    ("transient", ["--mass", "1", "--points", "1"], "--points 1: expected a whole number 2.."),
    ("transient", ["--mass", "1", "--points", "5x"], "--points 5x: expected a whole number"),
    ("transient", ["--mass", "1", "--bogus"], "--bogus: unknown option"),
    ("transient", ["--mass"], "--mass: missing value"),
    ("freq", ["--mass", "5"], "sixpole-sim freq: --mass 5: the plant has 2 masses"),
    ("freq", [], "--mass i is required"),
    ("freq", ["--mass", "2", "--f-min", "0"], "--f-min 0: expected a positive"),
    ("freq", ["--mass", "2", "--f-max", "-3"], "--f-max -3: expected a positive"),
    (
        "freq",
        ["--mass", "2", "--f-min", "10", "--f-max", "1"],
        "--f-min 10: must be below --f-max 1",
    ),
    ("freq", ["--mass", "2", "--points", "0"], "--points 0: expected a whole number 2.."),
]


@pytest.mark.parametrize(("command", "args", "message"), BAD_ARGUMENTS)
def test_bad_arguments_exit_2(
    write_plant: PlantWriter, run_sim: SimRunner, command: str, args: Sequence[str], message: str
) -> None:
    path = write_plant(step=1e-3, masses=TWO_MASSES)
    proc = run_sim(command, path, *args, check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


@pytest.mark.parametrize("command", ["transient", "freq"])
def test_plant_file_count(write_plant: PlantWriter, run_sim: SimRunner, command: str) -> None:
    path = write_plant(step=1e-3, masses=TWO_MASSES)
    for files in ([], [path, path]):
        proc = run_sim(command, *files, "--mass", "1", check=False)
        assert proc.returncode == 2
        assert f"sixpole-sim {command}: expected one plant file" in proc.stderr


@pytest.mark.parametrize("command", ["transient", "freq"])
def test_bad_plant_exit_1(
    tmp_path: Path, write_plant: PlantWriter, run_sim: SimRunner, command: str
) -> None:
    missing = tmp_path / "absent.yaml"
    proc = run_sim(command, missing, "--mass", "1", check=False)
    assert proc.returncode == 1 and str(missing) in proc.stderr
    bad = [dict(TWO_MASSES[0]), {**TWO_MASSES[1], "inertia": -0.5}]
    path = write_plant(step=1e-3, masses=bad)
    proc = run_sim(command, path, "--mass", "1", check=False)
    assert proc.returncode == 1
    assert str(path) in proc.stderr and "inertia" in proc.stderr
    assert proc.stdout == ""
