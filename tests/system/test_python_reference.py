"""The Python package sixpole against references that share no code with the library:
the independent scipy models (reference.py for chains, tree_reference.py for geared
chains and trees) on random plants, their eigenvalues for the modes and their
C (sI - A)^-1 B + D for the frequency responses; a component's transient functions and
transfer matrix against sixpole-sim transient and freq and against the closed forms of
eq. (19) of Lutskiv and Stasenko (1993), written out here."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import reference as ref
import sixpole
from conftest import REPO
from tree_reference import Tree, TreeMass


def random_tree(rng: np.random.Generator, n: int, step: float) -> sixpole.Plant:
    """A random tree with gears: each mass driven by an earlier one (or the previous),
    ratios of either sign from 0.2 to 5, shafts tuned to modes below the step's Nyquist."""
    masses = [sixpole.Mass(10 ** rng.uniform(-3, 0), friction=10 ** rng.uniform(-4, -1))]
    for i in range(2, n + 1):
        inertia = 10 ** rng.uniform(-3, 0)
        omega = 10 ** rng.uniform(0.5, 2.8)
        stiffness = omega**2 * inertia if rng.random() < 0.85 else 0.0
        masses.append(
            sixpole.Mass(
                inertia,
                stiffness=stiffness,
                damping=2 * 10 ** rng.uniform(-3, -0.5) * math.sqrt(max(stiffness, 1.0) * inertia),
                friction=10 ** rng.uniform(-4, -1) if rng.random() < 0.7 else 0.0,
                gear_ratio=float(rng.choice([-1, 1]) * 10 ** rng.uniform(-0.7, 0.7))
                if rng.random() < 0.7
                else None,
                parent=int(rng.integers(1, i)) if rng.random() < 0.6 else None,
            )
        )
    return sixpole.Plant(masses, step)


def chain_plant(chain: ref.Chain) -> sixpole.Plant:
    return sixpole.Plant(
        [sixpole.Mass(m.inertia, m.stiffness, m.damping, m.friction) for m in chain.masses],
        chain.step,
    )


def relative(got: np.ndarray, want: np.ndarray) -> float:
    """Largest difference relative to the largest value of each output signal."""
    scale = np.maximum(np.max(np.abs(want), axis=0), 1e-300)
    return float(np.max(np.abs(got - want) / scale))


@pytest.mark.parametrize("kind", ref.KINDS)
def test_random_chains_against_the_scipy_reference(kind: str) -> None:
    """Every kind of random chain, zoh and tustin, double (to 1e-9 of each signal's
    peak) and float (to 1e-3: the float kernel's increments over a few hundred steps)."""
    rng = np.random.default_rng(["stiff", *ref.KINDS].index(kind) + 41)
    for _ in range(4):
        chain = ref.random_chain(rng, int(rng.integers(1, 10)), kind)
        plant = chain_plant(chain)
        rows = 250
        columns = ref.random_inputs(rng, chain, rows)
        u = ref.input_matrix(chain.n, rows, columns)[:rows]
        for method in ("zoh", "tustin"):
            want = ref.simulate(chain, u, method)[:, 1:]
            got = plant.simulate(u[:, :-1], u[:, -1], method=method).columns()[:rows, 1:]  # type: ignore[arg-type]
            # Signals that never leave zero in the reference are judged on their group.
            assert ref.signal_error(got, want, chain.n).max() < 1e-9, (kind, method)
            single = plant.simulate(u[:, :-1], u[:, -1], method=method, real="float")  # type: ignore[arg-type]
            assert ref.signal_error(single.columns()[:rows, 1:], want, chain.n).max() < 2e-3


@pytest.mark.parametrize("seed", range(6))
def test_random_geared_trees_against_the_scipy_tree_model(seed: int) -> None:
    rng = np.random.default_rng([seed, 99])
    plant = random_tree(rng, int(rng.integers(2, 12)), 10 ** rng.uniform(-4, -2.5))
    oracle = Tree.of(plant)
    rows = 300
    u = np.repeat(rng.normal(0.0, 1.0, size=(rows // 10, plant.n + 1)), 10, axis=0)
    want = oracle.simulate(u)
    got = plant.simulate(u[:, :-1], u[:, -1]).columns()[:rows, 1:]
    assert relative(got, want) < 1e-9
    # The state space and the discretisation themselves, not only their runs.
    a, b, c, d = plant.state_space()
    ra, rb, rc, rd = oracle.state_space()
    np.testing.assert_allclose(a, ra, rtol=1e-14, atol=1e-14 * np.max(np.abs(ra)))
    np.testing.assert_allclose(b, rb, rtol=1e-14, atol=1e-14 * np.max(np.abs(rb)))
    np.testing.assert_array_equal(c, rc)
    np.testing.assert_array_equal(d, rd)
    discrete = plant.discretise()
    rad, rbd = oracle.discretise()[:2]
    assert np.max(np.abs(discrete.ad - rad)) < 1e-11
    assert np.max(np.abs(discrete.bd - rbd)) < 1e-11 * max(1.0, np.max(np.abs(rbd)))
    # With angles: theta_i = the integral of w_i.
    angled = plant.with_angles().simulate(u[:, :-1], u[:, -1])
    want_theta = oracle.simulate(u, angles=True)[:, 3 * plant.n :]
    assert angled.theta is not None
    assert relative(angled.theta[:rows], want_theta) < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_modes_and_frequency_response_against_the_tree_model(seed: int) -> None:
    rng = np.random.default_rng([seed, 7])
    plant = random_tree(rng, int(rng.integers(2, 9)), 1e-3)
    oracle = Tree.of(plant)
    got = plant.modes()
    want = oracle.modes()
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g.natural_rad_s == pytest.approx(w.natural_rad_s, rel=1e-9)
        assert g.damping_ratio == pytest.approx(w.damping_ratio, rel=1e-7, abs=1e-12)
        assert g.damped_rad_s == pytest.approx(w.damped_rad_s, rel=1e-9)
        assert abs(g.shape).max() == pytest.approx(1.0)
    f = np.logspace(-1, 3, 37)
    h = plant.frequency_response(f)
    a, b, c, d = oracle.state_space()
    assert h.shape == (len(f), 3 * plant.n, plant.n + 1)
    for k, fk in enumerate(f):
        s = 2j * np.pi * fk
        want_h = c @ scipy.linalg.solve(s * np.eye(a.shape[0]) - a, b) + d
        scale = np.maximum(np.max(np.abs(want_h)), 1e-300)
        assert np.max(np.abs(h[k] - want_h)) < 1e-9 * scale


def sim_csv(sim: Path, *args: str) -> np.ndarray:
    out = subprocess.run([str(sim), *args], capture_output=True, text=True, check=True).stdout
    return np.array([[float(v) for v in line.split(",")] for line in out.splitlines()[1:]])


@pytest.mark.parametrize("mass", [1, 2, 3, 4])
def test_transients_and_component_responses_are_sixpole_sims(sixpole_sim: Path, mass: int) -> None:
    """The closed forms are the library's: every printed digit of sixpole-sim transient
    (both kinds, %.17g) and freq (magnitudes) on each component of the gearbox tree."""
    path = REPO / "examples" / "gearbox-tree.yaml"
    plant = sixpole.load(path)
    for kind in ("step", "impulse"):
        want = sim_csv(sixpole_sim, "transient", str(path), "--mass", str(mass), "--kind", kind)
        got = plant.transient(mass, want[:, 0], kind)  # type: ignore[arg-type]
        np.testing.assert_array_equal(got.reshape(len(want), 9), want[:, 1:])
    direct = sim_csv(sixpole_sim, "transient", str(path), "--mass", str(mass), "--direct")
    np.testing.assert_array_equal(plant.direct(mass).reshape(1, 9), direct)
    want = sim_csv(sixpole_sim, "freq", str(path), "--mass", str(mass))
    w = plant.component_response(mass, want[:, 0]).reshape(len(want), 9)
    np.testing.assert_array_equal(np.hypot(w.real, w.imag), want[:, 1::2])


def test_component_response_is_eq_19() -> None:
    """W(s) of one component, written out from eq. (19) here, and its step responses
    against scipy's step of the same rational functions."""
    inertia, c, b, d = 0.03, 850.0, 0.35, 0.01
    plant = sixpole.Plant([sixpole.Mass(0.012), sixpole.Mass(inertia, c, b, d)], 1e-3)
    f = np.array([0.5, 10.0, 50.0, 400.0])
    s = 2j * np.pi * f
    big_b = inertia * s**2 + (d + b) * s + c
    want = (
        np.stack(
            [
                np.stack([(b * s + c), -s, -s], axis=-1),
                np.stack([(b * s + c) * (inertia * s + d), b * s + c, b * s + c], axis=-1),
                np.stack([c * (inertia * s + d), c + 0 * s, c + 0 * s], axis=-1),
            ],
            axis=-2,
        )
        / big_b[:, None, None]
    )
    np.testing.assert_allclose(plant.component_response(2, f), want, rtol=1e-13)
    t = np.linspace(0.0, 0.2, 201)
    den = [inertia, d + b, c]
    h = plant.transient(2, t, "step")
    for (row, col), num in {(0, 0): [b, c], (0, 1): [-1.0, 0.0], (2, 2): [c]}.items():
        _, y = scipy.signal.step(scipy.signal.TransferFunction(num, den), T=t)
        assert np.max(np.abs(h[:, row, col] - y)) < 1e-9 * max(1.0, np.max(np.abs(y)))


def test_oracle_tree_mass_defaults() -> None:
    """The oracle's own conventions, so the comparisons above mean what they say."""
    plant = sixpole.Plant(
        [sixpole.Mass(1.0), sixpole.Mass(2.0, 3.0, gear_ratio=2.0, parent=1)], 1e-3
    )
    assert Tree.of(plant).masses[1] == TreeMass(2.0, 3.0, 0.0, 0.0, 2.0, 0)
