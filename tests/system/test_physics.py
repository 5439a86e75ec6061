"""Physical checks of `sixpole-sim run` that need no reference implementation: energy
balance, steady speed under friction, rigid-body acceleration, static twist, and a
comparison with openTorsion's own state-space simulation."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import opentorsion as ot
import pytest

import reference as ref

RunChain = Callable[..., np.ndarray]


def with_step(chain: ref.Chain, step: float) -> ref.Chain:
    return ref.Chain(step, chain.masses)


def modal_rates(chain: ref.Chain) -> tuple[float, float]:
    """(largest |lambda|, slowest decay rate among the modes that are not rigid-body)."""
    lam = np.linalg.eigvals(ref.continuous_model(chain).a)
    top = float(np.max(np.abs(lam)))
    moving = lam[np.abs(lam) > 1e-9 * top]
    return top, float(np.min(-moving.real)) if moving.size else float("inf")


def constant_torques(rng: np.random.Generator, chain: ref.Chain) -> np.ndarray:
    return rng.normal(0.0, 1.0, chain.n) * np.array([m.inertia for m in chain.masses]) * 10


def columns_of(tau: np.ndarray, rows: int) -> dict[str, np.ndarray]:
    return {f"tau_{i + 1}": np.full(rows, t) for i, t in enumerate(tau)}


@pytest.mark.parametrize("seed", range(8))
def test_energy_balance(run_chain: RunChain, seed: int) -> None:
    """E(t1) - E(t0) = integral of (input power - dissipation), per constant-input segment.

    E is kinetic plus elastic energy, the input power sum tau_i w_i + w_0 M_1, the
    dissipation sum d_i w_i^2 + b_i (w_{i-1} - w_i)^2. The integral is Simpson's rule over
    the output samples of each segment; the step is fine enough (w_max T = 0.02) that its
    error is far below the tolerance.
    """
    rng = np.random.default_rng([seed, 19])
    kind = ("grounded", "free", "mixed", "dampers", "light", "frictionless")[seed % 6]
    chain = ref.random_chain(rng, int(rng.integers(1, 12)), kind)
    top, _ = modal_rates(chain)
    chain = with_step(chain, 0.02 / top)
    hold, segments = 200, 15
    rows = hold * segments + 1
    n = chain.n
    u = np.zeros((rows, n + 1))
    for s in range(segments):
        u[s * hold : (s + 1) * hold, :n] = constant_torques(rng, chain)
    u[-1, :n] = u[-2, :n]
    # w0 stays constant: it enters M_1 directly, and a jump would make the sampled power
    # ambiguous at the segment boundary.
    if chain.grounded:
        u[:, n] = rng.normal(0.0, 5.0)
    columns = {f"tau_{i + 1}": u[:, i] for i in range(n)}
    if chain.grounded:
        columns["w0"] = u[:, n]
    y = run_chain(chain, rows - 1, columns)
    energy = ref.energy(chain, y)
    gained = 0.0
    flux = 0.0
    for s in range(segments):
        k0, k1 = s * hold, (s + 1) * hold
        seg_u = np.repeat(u[k0 : k0 + 1], k1 - k0 + 1, axis=0)
        p = ref.power_balance(chain, y[k0 : k1 + 1], seg_u)
        weights = np.ones(k1 - k0 + 1)
        weights[1:-1:2] = 4.0
        weights[2:-1:2] = 2.0
        gained += float(weights @ p) * chain.step / 3.0
        flux += float(weights @ np.abs(p)) * chain.step / 3.0
    change = energy[segments * hold] - energy[0]
    assert flux > 0.0
    assert abs(change - gained) <= 1e-7 * flux, (
        f"energy change {change:.12g} vs net work {gained:.12g} (flux {flux:.3g})"
    )


@pytest.mark.parametrize("seed", range(6))
def test_steady_speed_under_friction(run_chain: RunChain, seed: int) -> None:
    """A free chain with friction on every mass and stiff shafts settles at
    w = sum tau / sum d, each shaft carrying what the masses before it do not dissipate."""
    rng = np.random.default_rng([seed, 23])
    chain = ref.random_chain(rng, int(rng.integers(1, 20)), "free")
    _, slow = modal_rates(chain)
    steps = 2000
    chain = with_step(chain, 40.0 / slow / steps)
    tau = constant_torques(rng, chain)
    y = run_chain(chain, steps, columns_of(tau, steps + 1))
    n = chain.n
    friction = np.array([m.friction for m in chain.masses])
    speed = tau.sum() / friction.sum()
    last = y[-1]
    np.testing.assert_allclose(last[1 : 1 + n], speed, rtol=1e-9, atol=0.0)
    shaft = np.concatenate([[0.0], np.cumsum(tau - friction * speed)[:-1]])
    scale = np.max(np.abs(tau))
    np.testing.assert_allclose(last[1 + n : 1 + 2 * n], shaft, rtol=0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(last[1 + 2 * n :], shaft, rtol=0.0, atol=1e-9 * scale)


def stepped_torques(
    rng: np.random.Generator, chain: ref.Chain, steps: int, hold: int
) -> tuple[np.ndarray, np.ndarray]:
    """Torque rows (steps + 1) changing every `hold` steps over the first half of the run
    and constant over the second half; returns (rows, last level)."""
    levels = [constant_torques(rng, chain) for _ in range(steps // hold)]
    for k in range(len(levels) // 2, len(levels)):
        levels[k] = levels[-1]
    u = np.repeat(np.array(levels), hold, axis=0)
    return np.vstack([u, u[-1:]]), levels[-1]


@pytest.mark.parametrize("seed", range(6))
def test_rigid_body_momentum(run_chain: RunChain, seed: int) -> None:
    """Without friction or ground the momentum sum I_i w_i grows exactly by the impulse
    of the torques (exactly at the samples under a zero-order hold)."""
    rng = np.random.default_rng([seed, 29])
    chain = ref.random_chain(rng, int(rng.integers(1, 20)), "frictionless")
    top, _ = modal_rates(chain)
    # A step of w_max T = 2: beyond that the exponential's conditioning (~ ||A T||), not
    # the physics, limits how well any double implementation keeps the momentum.
    chain = with_step(chain, 2.0 / top)
    n = chain.n
    steps = 3000
    u, _ = stepped_torques(rng, chain, steps, 300)
    y = run_chain(chain, steps, {f"tau_{i + 1}": u[:, i] for i in range(n)})
    inertia = np.array([m.inertia for m in chain.masses])
    momentum = y[:, 1 : 1 + n] @ inertia
    impulse = np.concatenate([[0.0], np.cumsum(u[:-1].sum(axis=1)) * chain.step])
    assert ref.normwise_error(momentum[:, None], impulse[:, None])[0] < 1e-11


@pytest.mark.parametrize("seed", range(6))
def test_rigid_body_acceleration(run_chain: RunChain, seed: int) -> None:
    """Once the internal modes have died out every mass of a frictionless free chain
    accelerates at sum tau / sum I."""
    rng = np.random.default_rng([seed, 41])
    chain = ref.random_chain(rng, int(rng.integers(1, 20)), "frictionless")
    _, slow = modal_rates(chain)
    steps = 3000
    # The last level holds over the second half, 40 time constants of the slowest
    # internal mode; zoh is exact at any step, however coarse against the fast modes.
    chain = with_step(chain, 80.0 / slow / steps if np.isfinite(slow) else 1e-3)
    n = chain.n
    u, last = stepped_torques(rng, chain, steps, 300)
    y = run_chain(chain, steps, {f"tau_{i + 1}": u[:, i] for i in range(n)})
    inertia = np.array([m.inertia for m in chain.masses])
    accel = np.diff(y[-2:, 1 : 1 + n], axis=0)[0] / chain.step
    np.testing.assert_allclose(accel, last.sum() / inertia.sum(), rtol=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_grounded_static_twist(run_chain: RunChain, seed: int) -> None:
    """A chain clamped to the frame (w_0 = 0, c_1 > 0) under constant torques comes to
    rest with shaft i holding back every torque beyond it: M_i = Mc_i = -sum_{j>=i} tau_j,
    a twist of that over c_i."""
    rng = np.random.default_rng([seed, 31])
    base = ref.random_chain(rng, int(rng.integers(1, 20)), "free")
    first = base.masses[0]
    clamp = first.inertia * (0.3 / base.step) ** 2
    clamp_damping = 0.2 * np.sqrt(clamp * first.inertia)
    masses = (
        ref.Mass(first.inertia, clamp, clamp_damping, first.friction),
        *base.masses[1:],
    )
    chain = ref.Chain(base.step, masses)
    _, slow = modal_rates(chain)
    steps = 2000
    chain = with_step(chain, 40.0 / slow / steps)
    tau = constant_torques(rng, chain)
    columns = columns_of(tau, steps + 1)
    columns["w0"] = np.zeros(steps + 1)
    y = run_chain(chain, steps, columns)
    n = chain.n
    moment = -np.cumsum(tau[::-1])[::-1]
    scale = np.max(np.abs(moment))
    last = y[-1]
    np.testing.assert_allclose(last[1 + n : 1 + 2 * n], moment, rtol=0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(last[1 + 2 * n :], moment, rtol=0.0, atol=1e-9 * scale)
    peak = np.max(np.abs(y[:, 1 : 1 + n]))
    assert peak > 0.0
    assert np.max(np.abs(last[1 : 1 + n])) <= 1e-9 * peak


def opentorsion_run(chain: ref.Chain, torques: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shaft torques (n-1 rows) and speeds (n rows) from openTorsion's dsim, which
    discretises its own M, C, K model of the same free chain under a zero-order hold."""
    n = chain.n
    shafts = [
        ot.Shaft(i - 1, i, None, None, k=m.stiffness, I=0.0, c=m.damping)
        for i, m in enumerate(chain.masses[1:], start=1)
    ]
    disks = [ot.Disk(i, m.inertia, c=m.friction) for i, m in enumerate(chain.masses)]
    assembly = ot.Assembly(shafts, disk_elements=disks)
    times = np.arange(torques.shape[0]) * chain.step
    excitation = ot.TransientExcitation(n, times)
    for i in range(n):
        excitation.add_transient(i, torques[:, i])
    moments, speeds, _ = assembly.dsim(excitation)
    return moments, speeds


@pytest.mark.parametrize("seed", range(6))
def test_agrees_with_opentorsion(run_chain: RunChain, seed: int) -> None:
    """openTorsion builds a free chain from mass, damping and stiffness matrices, a
    second independent model; speeds and shaft moments must agree with sixpole-sim."""
    rng = np.random.default_rng([seed, 37])
    chain = ref.random_chain(rng, int(rng.integers(2, 16)), "free")
    steps = 300
    columns = ref.random_inputs(rng, chain, steps + 1, with_w0=False)
    u = ref.input_matrix(chain.n, steps, columns)
    y = run_chain(chain, steps, columns)
    moments, speeds = opentorsion_run(chain, u[:, : chain.n])
    n = chain.n
    # openTorsion reaches its minimal realisation through a pseudo-inverse, which costs it
    # some digits on some chains (about 3e-8 here, where sixpole-sim and the scipy
    # reference agree to 1e-13): the comparison is at 1e-6.
    assert np.max(ref.normwise_error(y[:, 1 : 1 + n], speeds.T)) < 1e-6
    assert np.max(ref.normwise_error(y[:, 2 + n : 1 + 2 * n], moments.T)) < 1e-6
