"""`sixpole-sim run --method component`: Lutskiv and Stasenko's component-wise scheme
converges to the exact chain with an error of order T (halving the step halves the
error)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import reference as ref

RunChain = Callable[..., np.ndarray]


def refined(chain: ref.Chain, factor: int) -> ref.Chain:
    return ref.Chain(chain.step / factor, chain.masses)


def component_error(
    run_chain: RunChain, chain: ref.Chain, steps: int, levels: np.ndarray, factor: int
) -> float:
    """Norm-wise error of the speeds and shaft moments of the component method at step
    T/factor against the exact chain, compared at the instants kT of the coarsest grid."""
    fine = refined(chain, factor)
    n = chain.n
    columns = {name: np.repeat(values, factor) for name, values in levels.items()}
    rows = steps * factor
    got = run_chain(fine, rows, columns, method="component")
    want = ref.simulate(fine, ref.input_matrix(n, rows, columns))
    pick = slice(0, rows + 1, factor)
    err = ref.signal_error(got[pick, 1:], want[pick, 1:], n)[: 2 * n]
    return float(np.max(err))


@pytest.mark.parametrize("seed", range(8))
def test_component_error_is_first_order(run_chain: RunChain, seed: int) -> None:
    rng = np.random.default_rng([seed, 13])
    kind = ("grounded", "free", "mixed", "dampers")[seed % 4]
    n = int(rng.integers(2, 12))
    chain = ref.random_chain(rng, n, kind)
    # Put the stiffest mode at w_n T ~ 0.1 so the coarse step is already in the
    # asymptotic range; the run lasts a few periods of that mode.
    omega_max = np.max(np.abs(np.linalg.eigvals(ref.continuous_model(chain).a)))
    chain = ref.Chain(0.1 / omega_max, chain.masses)
    steps = 150
    inputs = ref.random_inputs(rng, chain, steps + 1)
    # Hold each input level over whole coarse steps so every refinement sees the same
    # input signal.
    levels = {name: np.asarray(values)[: steps + 1] for name, values in inputs.items()}
    errors = [component_error(run_chain, chain, steps, levels, f) for f in (1, 2, 4)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert errors[0] < 0.5, f"component method far from exact: {errors}"
    for r in ratios:
        assert 1.6 < r < 2.6, f"errors {errors} (ratios {ratios}) are not O(T)"


def test_component_single_mass_is_exact(run_chain: RunChain) -> None:
    """With one mass there is no coupling to hold over a step: the component method is
    the exact discretisation."""
    chain = ref.Chain(2e-3, (ref.Mass(0.02, stiffness=300.0, damping=0.05, friction=0.01),))
    steps = 300
    rng = np.random.default_rng(17)
    columns = ref.random_inputs(rng, chain, steps + 1, with_w0=True)
    got = run_chain(chain, steps, columns, method="component")
    want = ref.simulate(chain, ref.input_matrix(1, steps, columns))
    assert np.max(ref.signal_error(got[:, 1:], want[:, 1:], 1)) < 1e-9
