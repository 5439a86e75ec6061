"""`sixpole-sim run` (zoh, double) against the independent scipy reference on random chains."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import reference as ref

RunChain = Callable[..., np.ndarray]

# Norm-wise relative error per output signal over the run.
TOL_DOUBLE = 1e-9

SIZES = (1, 2, 3, 5, 8, 13, 32, 64)


def steps_for(n: int) -> int:
    return 300 if n <= 16 else 120


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("kind", ref.KINDS)
def test_run_matches_reference(run_chain: RunChain, kind: str, n: int) -> None:
    rng = np.random.default_rng([n, ref.KINDS.index(kind), 2])
    chain = ref.random_chain(rng, n, kind)
    steps = steps_for(n)
    columns = ref.random_inputs(rng, chain, steps + 1)
    got = run_chain(chain, steps, columns)
    want = ref.simulate(chain, ref.input_matrix(n, steps, columns))
    np.testing.assert_allclose(got[:, 0], want[:, 0], rtol=1e-14, atol=0.0)
    err = ref.signal_error(got[:, 1:], want[:, 1:], n)
    worst = int(np.argmax(err))
    assert err[worst] <= TOL_DOUBLE, (
        f"{kind} chain of {n}: signal {worst} off by {err[worst]:.3g} (step {chain.step:.3g})"
    )


@pytest.mark.parametrize("seed", range(6))
def test_zero_input_stays_at_rest(run_chain: RunChain, seed: int) -> None:
    rng = np.random.default_rng([seed, 7])
    kind = ref.KINDS[seed % len(ref.KINDS)]
    chain = ref.random_chain(rng, int(rng.integers(1, 10)), kind)
    got = run_chain(chain, 50)
    assert np.all(got[:, 1:] == 0.0)


def test_single_mass_closed_form(run_chain: RunChain) -> None:
    """One free mass with friction under a constant torque: w(t) = tau/d (1 - e^{-d t/I})."""
    inertia, friction, tau, step = 0.04, 0.3, 2.5, 1e-3
    chain = ref.Chain(step, (ref.Mass(inertia, friction=friction),))
    steps = 2000
    got = run_chain(chain, steps, {"tau_1": [tau] * (steps + 1)})
    t = np.arange(steps + 1) * step
    want = tau / friction * -np.expm1(-friction * t / inertia)
    np.testing.assert_allclose(got[:, 1], want, rtol=1e-12, atol=1e-15)
    assert np.all(got[:, 2:] == 0.0)


def test_two_mass_default_example_resonance(run_chain: RunChain) -> None:
    """The default example rings at sqrt(c (1/I1 + 1/I2)) ~ 315 rad/s after a torque step."""
    chain = ref.Chain(
        1e-4,
        (
            ref.Mass(0.012, friction=0.002),
            ref.Mass(0.030, stiffness=850.0, damping=0.0, friction=0.0),
        ),
    )
    steps = 4000
    got = run_chain(chain, steps, {"tau_1": [1.0] * (steps + 1)})
    twist_moment = got[:, 1 + 2 * 2 + 1]
    # Zero crossings of the oscillating part of Mc_2 about its mean give the frequency.
    wobble = twist_moment - np.mean(twist_moment)
    crossings = np.nonzero(np.diff(np.signbit(wobble)))[0]
    half_periods = np.diff(crossings) * chain.step
    omega = np.pi / np.mean(half_periods)
    expected = np.sqrt(850.0 * (1 / 0.012 + 1 / 0.030))
    assert abs(omega - expected) / expected < 0.01
