"""An independent scipy implementation of the six-pole chain, for checking sixpole-sim.

Built from the model as written in shared/notes/model.md, not from the C sources:

    I_i w_i' = M_i - M_{i+1} + tau_i - d_i w_i      (M_{n+1} = 0)
    M_i      = c_i phi_i + b_i (w_{i-1} - w_i)      (w_0 is an input; mass 1 free if c_1 = b_1 = 0)
    Mc_i     = c_i phi_i
    phi_i'   = w_{i-1} - w_i                        (a state only where c_i > 0)

States x = [w_1..w_n, phi_i for each shaft with c_i > 0, in order of i], inputs
u = [tau_1..tau_n, w_0], outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal


@dataclass(frozen=True)
class Mass:
    """One component: mass i and the shaft joining it to mass i-1 (SI units)."""

    inertia: float
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class Chain:
    """A chain of masses and the sample step of its discretisation."""

    step: float
    masses: tuple[Mass, ...]

    @property
    def n(self) -> int:
        return len(self.masses)

    @property
    def grounded(self) -> bool:
        first = self.masses[0]
        return first.stiffness > 0.0 or first.damping > 0.0


@dataclass(frozen=True)
class Model:
    """Continuous state space x' = A x + B u, y = C x + D u."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    # shaft i (1-based) -> index of its twist phi_i in the state
    twist_state: dict[int, int] = field(default_factory=dict)


def continuous_model(chain: Chain) -> Model:
    """Assembles A, B, C, D of the chain from the component equations."""
    n = chain.n
    twist_state: dict[int, int] = {}
    for i, m in enumerate(chain.masses, start=1):
        if m.stiffness > 0.0:
            twist_state[i] = n + len(twist_state)
    nx = n + len(twist_state)
    nu = n + 1

    # Each signal is a row over the stacked vector [x; u].
    def speed(i: int) -> np.ndarray:
        row = np.zeros(nx + nu)
        if i == 0:
            row[nx + n] = 1.0
        else:
            row[i - 1] = 1.0
        return row

    def elastic(i: int) -> np.ndarray:
        row = np.zeros(nx + nu)
        if i in twist_state:
            row[twist_state[i]] = chain.masses[i - 1].stiffness
        return row

    def shaft(i: int) -> np.ndarray:
        if i > n:
            return np.zeros(nx + nu)
        b_i = chain.masses[i - 1].damping
        return elastic(i) + b_i * (speed(i - 1) - speed(i))

    deriv = np.zeros((nx, nx + nu))
    for i, m in enumerate(chain.masses, start=1):
        torque = np.zeros(nx + nu)
        torque[nx + i - 1] = 1.0
        deriv[i - 1] = (shaft(i) - shaft(i + 1) + torque - m.friction * speed(i)) / m.inertia
    for i, k in twist_state.items():
        deriv[k] = speed(i - 1) - speed(i)

    out = np.array(
        [speed(i) for i in range(1, n + 1)]
        + [shaft(i) for i in range(1, n + 1)]
        + [elastic(i) for i in range(1, n + 1)]
    )
    return Model(
        a=deriv[:, :nx],
        b=deriv[:, nx:],
        c=out[:, :nx],
        d=out[:, nx:],
        twist_state=twist_state,
    )


def zoh(model: Model, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Ad, Bd under a zero-order hold, from exp([[A, B], [0, 0]] T)."""
    nx, nu = model.b.shape
    aug = np.zeros((nx + nu, nx + nu))
    aug[:nx, :nx] = model.a
    aug[:nx, nx:] = model.b
    e = scipy.linalg.expm(aug * step)
    return e[:nx, :nx], e[:nx, nx:]


def tustin(model: Model, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Ad, Bd of the trapezoidal rule with the input held over the step.

    x[k+1] = x[k] + T/2 (A x[k] + A x[k+1]) + T B u[k], i.e. scipy's bilinear Ad, Bd; the
    outputs keep the physical C and D (the state is not shifted).
    """
    nx, nu = model.b.shape
    ad, bd, _, _, _ = scipy.signal.cont2discrete(
        (model.a, model.b, np.zeros((1, nx)), np.zeros((1, nu))),
        step,
        method="bilinear",
    )
    return np.asarray(ad), np.asarray(bd)


def discrete(chain: Chain, method: str = "zoh") -> tuple[Model, np.ndarray, np.ndarray]:
    model = continuous_model(chain)
    if method == "zoh":
        ad, bd = zoh(model, chain.step)
    elif method == "tustin":
        ad, bd = tustin(model, chain.step)
    else:
        raise ValueError(f"no reference for method {method!r}")
    return model, ad, bd


def input_matrix(n: int, steps: int, columns: dict[str, np.ndarray] | None) -> np.ndarray:
    """Inputs u[k] for k = 0..steps as rows: named columns tau_i / w0, the rest zero.

    Input row k is held over [kT, (k+1)T); output row `steps` uses the last given row.
    """
    u = np.zeros((steps + 1, n + 1))
    for name, values in (columns or {}).items():
        col = n if name == "w0" else int(name.removeprefix("tau_")) - 1
        values = np.asarray(values, dtype=float)
        u[: len(values), col] = values[: steps + 1]
        if len(values) < steps + 1:
            u[len(values) :, col] = values[-1]
    return u


def simulate(chain: Chain, u: np.ndarray, method: str = "zoh") -> np.ndarray:
    """Outputs y[k] = C x[k] + D u[k] for every row of u, from x[0] = 0.

    Returns an array with columns t, w_1..w_n, M_1..M_n, Mc_1..Mc_n (the CLI's layout).
    """
    model, ad, bd = discrete(chain, method)
    rows = u.shape[0]
    x = np.zeros(model.a.shape[0])
    y = np.zeros((rows, model.c.shape[0]))
    for k in range(rows):
        y[k] = model.c @ x + model.d @ u[k]
        x = ad @ x + bd @ u[k]
    t = np.arange(rows) * chain.step
    return np.column_stack([t, y])


def energy(chain: Chain, y: np.ndarray) -> np.ndarray:
    """Kinetic plus elastic energy at every output row (columns as from simulate)."""
    n = chain.n
    w = y[:, 1 : 1 + n]
    mc = y[:, 1 + 2 * n : 1 + 3 * n]
    inertia = np.array([m.inertia for m in chain.masses])
    kinetic = 0.5 * (w**2) @ inertia
    elastic = np.zeros(y.shape[0])
    for i, m in enumerate(chain.masses):
        if m.stiffness > 0.0:
            elastic += 0.5 * mc[:, i] ** 2 / m.stiffness
    return kinetic + elastic


def power_balance(chain: Chain, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Input power minus dissipation at every output row, with u[k] acting at row k.

    Input power: sum tau_i w_i plus w_0 M_1 (the speed source drives shaft 1).
    Dissipation: sum d_i w_i^2 plus sum b_i (w_{i-1} - w_i)^2.
    """
    n = chain.n
    w = y[:, 1 : 1 + n]
    shaft1 = y[:, 1 + n]
    w_prev = np.column_stack([u[:, n], w[:, :-1]])
    friction = np.array([m.friction for m in chain.masses])
    damping = np.array([m.damping for m in chain.masses])
    supplied = np.sum(u[:, :n] * w, axis=1) + u[:, n] * shaft1
    lost = (w**2) @ friction + ((w_prev - w) ** 2) @ damping
    return supplied - lost


def normwise_error(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Per column: ||got - want||_2 / ||want||_2 (or the absolute norm for a zero column)."""
    diff = np.linalg.norm(got - want, axis=0)
    scale = np.linalg.norm(want, axis=0)
    return np.where(scale > 0.0, diff / np.where(scale > 0.0, scale, 1.0), diff)


def signal_error(got: np.ndarray, want: np.ndarray, n: int, floor: float = 1e-3) -> np.ndarray:
    """Norm-wise relative error per output signal (columns w_1..w_n, M_1..M_n, Mc_1..Mc_n,
    no time column), each judged against the larger of its own norm and `floor` times the
    largest norm of its group (speeds, shaft moments, elastic moments).

    Far down a long chain a signal can be 1e-70 of its neighbours after a short run; its
    relative digits carry no physical meaning and are not reproducible by any
    implementation (float underflows it to zero), so it is judged on the group's scale.
    """
    diff = np.linalg.norm(got - want, axis=0)
    norms = np.linalg.norm(want, axis=0)
    scale = np.empty_like(norms)
    for g in range(3):
        part = slice(g * n, (g + 1) * n)
        scale[part] = np.maximum(norms[part], floor * np.max(norms[part]))
    return np.where(scale > 0.0, diff / np.where(scale > 0.0, scale, 1.0), diff)


def slowest_decay(chain: Chain) -> float:
    """Smallest -Re(lambda) over the eigenvalues of A (0 for a rigid-body mode)."""
    lam = np.linalg.eigvals(continuous_model(chain).a)
    return float(np.min(-lam.real))


# Random plants. Kinds span what the library must handle: stiff shafts (w_n T well above
# 1), lightly damped modes, mass 1 tied to the speed source or free, frictionless free
# chains (a rigid-body mode: A singular), shafts that are pure dampers (c = 0, b > 0) and
# missing shafts (c = b = 0, the chain splits in two).
KINDS = ("stiff", "light", "grounded", "free", "frictionless", "dampers", "mixed")


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(10.0 ** rng.uniform(np.log10(lo), np.log10(hi)))


def random_chain(rng: np.random.Generator, n: int, kind: str) -> Chain:
    """A random n-mass chain of the given kind (one of KINDS)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}")
    step = _log_uniform(rng, 1e-5, 5e-3)
    inertia = [_log_uniform(rng, 1e-3, 1.0) for _ in range(n)]
    masses: list[Mass] = []
    for i in range(n):
        # The shaft to the previous mass (or to the speed source for i = 0) sets a mode of
        # roughly sqrt(c / I_red); pick that frequency relative to the step.
        i_red = (
            inertia[i] if i == 0 else inertia[i] * inertia[i - 1] / (inertia[i] + inertia[i - 1])
        )
        if kind == "stiff":
            omega_t, zeta = _log_uniform(rng, 1.0, 30.0), _log_uniform(rng, 0.05, 0.5)
        elif kind == "light":
            omega_t, zeta = _log_uniform(rng, 0.01, 1.0), _log_uniform(rng, 1e-5, 1e-2)
        else:
            omega_t, zeta = _log_uniform(rng, 0.01, 3.0), _log_uniform(rng, 1e-3, 0.3)
        omega = omega_t / step
        c = omega**2 * i_red
        b = 2.0 * zeta * np.sqrt(c * i_red)
        # Friction as a decay rate of the mass alone, 1/s.
        d = inertia[i] * (
            _log_uniform(rng, 1e-3, 1e-1) if kind == "light" else _log_uniform(rng, 0.1, 100.0)
        )
        if kind == "dampers" and rng.random() < 0.5:
            c = 0.0
        if kind == "mixed":
            choice = rng.integers(4)
            if choice == 1:
                c = 0.0
            elif choice == 2:
                b = 0.0
            elif choice == 3 and i > 0:
                c = b = 0.0
            if rng.random() < 0.3:
                d = 0.0
        if i == 0:
            if kind in ("free", "frictionless", "stiff", "light", "dampers"):
                c = b = 0.0
            elif kind == "grounded" and rng.random() < 0.3:
                c = 0.0
        if kind == "frictionless":
            d = 0.0
        masses.append(
            Mass(
                inertia=inertia[i],
                stiffness=float(c),
                damping=float(b),
                friction=float(d),
            )
        )
    if kind == "grounded" and masses[0].stiffness == 0.0 and masses[0].damping == 0.0:
        masses[0] = Mass(masses[0].inertia, 0.0, 1e-3, masses[0].friction)
    return Chain(step=step, masses=tuple(masses))


def random_inputs(
    rng: np.random.Generator, chain: Chain, rows: int, with_w0: bool | None = None
) -> dict[str, np.ndarray]:
    """Random piecewise-constant torques on a random subset of masses (and w0 where the
    chain is tied to the speed source), `rows` rows."""
    n = chain.n
    columns: dict[str, np.ndarray] = {}
    driven = sorted(
        rng.choice(np.arange(1, n + 1), size=int(rng.integers(1, n + 1)), replace=False)
    )
    hold = int(rng.integers(1, 20))
    for i in driven:
        scale = 10.0 * chain.masses[i - 1].inertia
        levels = rng.normal(0.0, scale, size=rows // hold + 1)
        columns[f"tau_{i}"] = np.repeat(levels, hold)[:rows]
    if with_w0 is None:
        with_w0 = chain.grounded
    if with_w0:
        levels = rng.normal(0.0, 10.0, size=rows // hold + 1)
        columns["w0"] = np.repeat(levels, hold)[:rows]
    order = list(columns)
    rng.shuffle(order)
    return {k: columns[k] for k in order}
