"""`sixpole-sim run --method tustin` against the reference trapezoidal rule."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import reference as ref

RunChain = Callable[..., np.ndarray]

TOL_DOUBLE = 1e-9


@pytest.mark.parametrize("n", (1, 2, 4, 9, 24, 64))
@pytest.mark.parametrize("kind", ref.KINDS)
def test_tustin_matches_reference(run_chain: RunChain, kind: str, n: int) -> None:
    rng = np.random.default_rng([n, ref.KINDS.index(kind), 3])
    chain = ref.random_chain(rng, n, kind)
    steps = 200 if n <= 16 else 80
    columns = ref.random_inputs(rng, chain, steps + 1)
    got = run_chain(chain, steps, columns, method="tustin")
    want = ref.simulate(chain, ref.input_matrix(n, steps, columns), method="tustin")
    err = ref.signal_error(got[:, 1:], want[:, 1:], n)
    worst = int(np.argmax(err))
    assert err[worst] <= TOL_DOUBLE, f"{kind}/{n}: signal {worst} off by {err[worst]:.3g}"


def test_tustin_warps_an_undamped_mode() -> None:
    """model.md: at w_n T = 1 the trapezoidal rule lowers a mode by 7.3%; check the
    reference reproduces that figure (2 atan(w_n T / 2) / T), so the comparison above
    is against a genuine trapezoidal rule and not against zoh."""
    inertia, stiffness = 0.01, 100.0
    omega = np.sqrt(stiffness / inertia)
    chain = ref.Chain(1.0 / omega, (ref.Mass(inertia, stiffness=stiffness),))
    _, ad, _ = ref.discrete(chain, "tustin")
    lam = np.linalg.eigvals(ad)
    omega_d = np.max(np.abs(np.angle(lam))) / chain.step
    assert abs(np.abs(lam) - 1.0).max() < 1e-14
    assert abs(omega_d / omega - 1.0 + 0.073) < 5e-4


def test_tustin_differs_from_zoh(run_chain: RunChain) -> None:
    """On a mode near w_n T = 1 the two methods must disagree by the frequency warp."""
    inertia, stiffness = 0.01, 100.0
    chain = ref.Chain(0.01, (ref.Mass(inertia, stiffness=stiffness, damping=0.01),))
    steps = 60
    columns = {"tau_1": [1.0] * (steps + 1)}
    zoh = run_chain(chain, steps, columns)
    tus = run_chain(chain, steps, columns, method="tustin")
    assert ref.normwise_error(tus[:, 1:2], zoh[:, 1:2])[0] > 0.05
