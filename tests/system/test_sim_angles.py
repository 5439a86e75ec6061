"""`sixpole-sim run --angles` against scipy: the chain augmented with theta_i' = w_i and
discretised by scipy (matrix exponential for zoh, bilinear for tustin), closed forms
for a free mass, the float variant, and the columns and timing of the CSV."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import reference as ref
from conftest import InputWriter, PlantWriter, SimRunner, chain_masses, sim_header

TWO_MASS = ref.Chain(
    step=0.001,
    masses=(ref.Mass(0.012, friction=0.002), ref.Mass(0.030, 850.0, 0.35, 0.01)),
)


def angle_model(chain: ref.Chain) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B of the chain augmented with the angles (states [x; theta]) and the output map
    C, D of the CLI's columns w, M, Mc followed by theta."""
    model = ref.continuous_model(chain)
    n = chain.n
    nx, nu = model.b.shape
    a = np.zeros((nx + n, nx + n))
    a[:nx, :nx] = model.a
    a[nx:, :n] = np.eye(n)  # theta_i' = w_i, w_i being state i
    b = np.zeros((nx + n, nu))
    b[:nx] = model.b
    c = np.zeros((4 * n, nx + n))
    c[: 3 * n, :nx] = model.c
    c[3 * n :, nx:] = np.eye(n)
    d = np.zeros((4 * n, nu))
    d[: 3 * n] = model.d
    return a, b, c, d


def simulate_angles(chain: ref.Chain, u: np.ndarray, method: str = "zoh") -> np.ndarray:
    """t, w, M, Mc, theta at every row of u, from rest at angle 0."""
    a, b, c, d = angle_model(chain)
    na, nu = b.shape
    if method == "zoh":
        aug = np.zeros((na + nu, na + nu))
        aug[:na, :na] = a
        aug[:na, na:] = b
        e = scipy.linalg.expm(aug * chain.step)
        ad, bd = e[:na, :na], e[:na, na:]
    else:
        ad, bd, _, _, _ = scipy.signal.cont2discrete(
            (a, b, np.zeros((1, na)), np.zeros((1, nu))), chain.step, method="bilinear"
        )
    x = np.zeros(na)
    y = np.zeros((u.shape[0], c.shape[0]))
    for k in range(u.shape[0]):
        y[k] = c @ x + d @ u[k]
        x = ad @ x + bd @ u[k]
    return np.column_stack([np.arange(u.shape[0]) * chain.step, y])


def run_angles(
    run_sim: SimRunner,
    write_plant: PlantWriter,
    write_input: InputWriter,
    chain: ref.Chain,
    steps: int,
    columns: Mapping[str, Sequence[float]] | None,
    *extra: object,
) -> tuple[str, np.ndarray]:
    plant = write_plant(chain.step, chain_masses(chain))
    args: list[object] = ["run", plant, "--steps", steps, *extra]
    if columns:
        args += ["--input", write_input(columns)]
    out = run_sim(*args).stdout
    lines = out.splitlines()
    return out, np.array([[float(v) for v in line.split(",")] for line in lines[1:]])


def angle_error(got: np.ndarray, want: np.ndarray, floor: float = 1e-3) -> np.ndarray:
    """Norm-wise relative error per angle, judged against the larger of its own norm and
    `floor` times the largest angle's (as reference.signal_error does per group)."""
    diff = np.linalg.norm(got - want, axis=0)
    norms = np.linalg.norm(want, axis=0)
    scale = np.maximum(norms, floor * np.max(norms))
    return np.where(scale > 0.0, diff / np.where(scale > 0.0, scale, 1.0), diff)


def angle_header(n: int) -> str:
    return sim_header(n) + "".join(f",theta_{i}" for i in range(1, n + 1))


@pytest.mark.parametrize("method", ["zoh", "tustin"])
@pytest.mark.parametrize("kind", ref.KINDS)
def test_angles_match_the_augmented_reference(
    run_sim: SimRunner,
    write_plant: PlantWriter,
    write_input: InputWriter,
    kind: str,
    method: str,
) -> None:
    rng = np.random.default_rng([ref.KINDS.index(kind), 81])
    n = int(rng.integers(1, 7))
    chain = ref.random_chain(rng, n, kind)
    steps = 300
    columns = ref.random_inputs(rng, chain, steps + 1)
    text, got = run_angles(
        run_sim, write_plant, write_input, chain, steps, columns, "--angles", "--method", method
    )
    assert text.splitlines()[0] == angle_header(n)
    assert got.shape == (steps + 1, 1 + 4 * n)
    want = simulate_angles(chain, ref.input_matrix(n, steps, columns), method)
    err = np.concatenate(
        [
            ref.signal_error(got[:, 1 : 1 + 3 * n], want[:, 1 : 1 + 3 * n], n),
            angle_error(got[:, 1 + 3 * n :], want[:, 1 + 3 * n :]),
        ]
    )
    worst = int(np.argmax(err))
    assert err[worst] <= 1e-9, f"{kind} chain of {n}: signal {worst} off by {err[worst]:.3g}"
    # Without --angles the other columns are the same text, bit for bit.
    plain, _ = run_angles(
        run_sim, write_plant, write_input, chain, steps, columns, "--method", method
    )
    with_angles = [",".join(line.split(",")[: 1 + 3 * n]) for line in text.splitlines()]
    assert plain.splitlines() == with_angles


@pytest.mark.parametrize("method", ["zoh", "tustin", "component"])
@pytest.mark.parametrize("real", ["double", "float"])
def test_free_mass_under_constant_torque(
    run_sim: SimRunner,
    write_plant: PlantWriter,
    write_input: InputWriter,
    method: str,
    real: str,
) -> None:
    """theta = tau t^2 / (2 I) at row k, t = kT: every method is exact for a free rigid
    mass; negative torque turns it the other way through many turns."""
    inertia, step, steps = 0.02, 1e-3, 4000
    chain = ref.Chain(step, (ref.Mass(inertia),))
    for tau in (0.3, -0.45):
        _, got = run_angles(
            run_sim,
            write_plant,
            write_input,
            chain,
            steps,
            {"tau_1": [tau] * (steps + 1)},
            "--angles",
            "--method",
            method,
            "--real",
            real,
        )
        t = np.arange(steps + 1) * step
        want = tau * t**2 / (2 * inertia)
        assert abs(want[-1]) > 2 * math.pi * 10
        # float: the fraction carries at most 2^-24 turn of rounding per step.
        # The float speed itself drifts by its own rounding (a few 1e-5 relative here).
        tol = 2 * math.pi * steps * 2.0**-24 + 1e-4 * abs(want[-1]) if real == "float" else 1e-9
        np.testing.assert_allclose(got[:, 4], want, rtol=0.0, atol=tol)


def test_float_angles_follow_double(
    run_sim: SimRunner, write_plant: PlantWriter, write_input: InputWriter
) -> None:
    rng = np.random.default_rng(5)
    steps = 2000
    columns = {
        "tau_1": np.repeat(rng.normal(0.0, 2.0, steps // 50 + 1), 50)[: steps + 1],
        "tau_2": np.repeat(rng.normal(0.0, 1.0, steps // 80 + 1), 80)[: steps + 1],
    }
    _, f = run_angles(
        run_sim, write_plant, write_input, TWO_MASS, steps, columns, "--angles", "--real", "float"
    )
    want = simulate_angles(TWO_MASS, ref.input_matrix(2, steps, columns))
    for i in range(2):
        theta = f[:, 7 + i]
        scale = np.max(np.abs(want[:, 7 + i]))
        assert np.max(np.abs(theta - want[:, 7 + i])) <= 1e-5 * scale + 1e-4


def test_component_angles_converge_to_the_exact_ones(
    run_sim: SimRunner, write_plant: PlantWriter, write_input: InputWriter
) -> None:
    """The component-wise rule integrates each speed with the neighbours held: its angles
    approach the exact ones as the step shrinks, with the scheme's own O(T) error."""
    errors = []
    for step in (1e-4, 2.5e-5):
        chain = ref.Chain(step, TWO_MASS.masses)
        steps = round(0.2 / step)
        columns = {"tau_1": [1.0] * (steps + 1), "tau_2": [-0.4] * (steps + 1)}
        _, got = run_angles(
            run_sim,
            write_plant,
            write_input,
            chain,
            steps,
            columns,
            "--angles",
            "--method",
            "component",
        )
        want = simulate_angles(chain, ref.input_matrix(2, steps, columns))
        errors.append(np.max(np.abs(got[:, 7:9] - want[:, 7:9])) / np.max(np.abs(want[:, 7:9])))
    assert errors[0] < 1e-2
    assert errors[1] < errors[0] / 2.5, errors


def test_angles_help_and_plain_header(run_sim: SimRunner, tmp_path: Path) -> None:
    text = run_sim("run", "--help").stdout
    assert "--angles" in text and "theta_1" in text
    plant = Path(__file__).resolve().parents[2] / "examples" / "two-mass.yaml"
    plain = run_sim("run", plant, "--steps", "3").stdout.splitlines()
    assert plain[0] == sim_header(2)
    assert all(len(line.split(",")) == 7 for line in plain)
