"""`sixpole-sim run --real float` against the double-precision reference."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import reference as ref

RunChain = Callable[..., np.ndarray]

# Norm-wise relative error per signal of the float kernel against the exact (double)
# chain. The kernel keeps coefficients computed in double and rounds them once to float,
# then accumulates float rounding over the run; for these runs (a few hundred steps, no
# mode slower than the run) that stays below 1e-4.
TOL_FLOAT = 1e-4


@pytest.mark.parametrize("n", (1, 2, 4, 8, 16, 64))
@pytest.mark.parametrize("kind", ("stiff", "grounded", "free", "dampers", "mixed"))
def test_float_close_to_double(run_chain: RunChain, kind: str, n: int) -> None:
    rng = np.random.default_rng([n, ref.KINDS.index(kind), 5])
    chain = ref.random_chain(rng, n, kind)
    steps = 200 if n <= 16 else 80
    columns = ref.random_inputs(rng, chain, steps + 1)
    got = run_chain(chain, steps, columns, real="float")
    want = ref.simulate(chain, ref.input_matrix(n, steps, columns))
    err = ref.signal_error(got[:, 1:], want[:, 1:], n)
    worst = int(np.argmax(err))
    assert err[worst] <= TOL_FLOAT, f"{kind}/{n}: signal {worst} off by {err[worst]:.3g}"


def test_float_is_not_double(run_chain: RunChain) -> None:
    """--real float must really run the float kernel: its error is well above double's."""
    rng = np.random.default_rng(11)
    chain = ref.random_chain(rng, 6, "mixed")
    steps = 200
    columns = ref.random_inputs(rng, chain, steps + 1)
    got = run_chain(chain, steps, columns, real="float")
    want = ref.simulate(chain, ref.input_matrix(chain.n, steps, columns))
    assert np.max(ref.signal_error(got[:, 1:], want[:, 1:], chain.n)) > 1e-9


def test_float_small_step_keeps_the_increment(run_chain: RunChain) -> None:
    """At a tiny step Ad is within 1e-7 of I; without the increment form a float kernel
    would lose the slow motion entirely. A single mass under constant torque must still
    accelerate as tau t / I."""
    inertia, tau, step = 0.5, 1.0, 1e-7
    chain = ref.Chain(step, (ref.Mass(inertia),))
    steps = 1000
    got = run_chain(chain, steps, {"tau_1": [tau] * (steps + 1)}, real="float")
    t = np.arange(steps + 1) * step
    want = tau * t / inertia
    assert ref.normwise_error(got[:, 1:2], want[:, None])[0] < 1e-4
