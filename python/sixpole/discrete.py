"""A discretised plant and its state: runs and single steps on the C kernel.

The timing is `sixpole-sim run`'s (and the lockstep emulator's): input row k is held over
[kT, (k+1)T); output row k is at t = kT, with the direct terms of input row k. A run of
`steps` input rows gives steps + 1 output rows, the last with the last input row.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from sixpole import _core
from sixpole.errors import StabilityWarning

if TYPE_CHECKING:
    from sixpole.plant import Plant

_WARNINGS = {
    _core.WARN_UNSTABLE: (
        "the component-wise scheme is unstable at this step (holding the neighbours' shaft "
        "moments over a step adds energy); the run will grow: use method 'zoh' or a "
        "smaller step"
    ),
    _core.WARN_POLES: (
        "in single precision a pole of this plant lies on or outside the unit circle; long "
        "runs may grow (use real 'double' or a smaller step)"
    ),
}

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Run:
    """The outputs of a run, one row per instant t = kT: t (steps + 1,), and w (rad/s),
    M and Mc (N m), theta (rad, only with angles) of shape (steps + 1, n)."""

    t: Array
    w: Array
    M: Array
    Mc: Array
    theta: Array | None

    def columns(self) -> Array:
        """The columns of `sixpole-sim run` (t, w_1..w_n, M_1..M_n, Mc_1..Mc_n and, with
        angles, theta_1..theta_n) as one (steps + 1, columns) array."""
        parts = [self.t[:, None], self.w, self.M, self.Mc]
        if self.theta is not None:
            parts.append(self.theta)
        return np.hstack(parts)


@dataclass(frozen=True)
class Sample:
    """The outputs of one step, at its start t: w (rad/s), M and Mc (N m), theta (rad,
    only with angles), each of n values."""

    t: float
    w: Array
    M: Array
    Mc: Array
    theta: Array | None


class Discrete:
    """A plant discretised by the library for one method and real type, with one state
    (zero when made). The coefficients are shared by every Discrete of the same plant,
    method and real type; the state is this object's.

    simulate() and step() advance the state; reset() returns it to zero."""

    def __init__(self, plant: Plant, kernel: _core.Kernel, method: str, real: str) -> None:
        self.plant = plant
        self.method = method
        self.real = real
        self._kernel = kernel
        self.warning: str | None = _WARNINGS.get(kernel.status)
        if self.warning is not None:
            warnings.warn(StabilityWarning(self.warning), stacklevel=3)
        self.n = kernel.n_masses
        self.n_states = kernel.n_states
        self.step_s = kernel.step_s
        self.angles = kernel.angles
        self.kernel: str = kernel.kernel
        """The step's kernel: 'dense' or 'banded' (sp_plant_kernel_str)."""
        self.isa: str = kernel.isa
        """The instruction set the step runs with (sp_plant_isa_str): 'x86-64-v4' or
        'x86-64-v3' for a banded plant at those levels, else 'baseline' (or 'native' in
        a SIXPOLE_NATIVE build)."""
        self._count = (4 if self.angles else 3) * self.n
        dtype = np.float32 if real == "float" else np.float64
        self.state = np.zeros(kernel.state_len, dtype=dtype)
        """The kernel's state (SP_STATE_LEN(n) values of the kernel's real type; layout
        in sixpole.h). Writable: a run may start from any state."""
        self.k = 0
        """Steps taken since the zero state."""
        self.reset()

    def reset(self) -> None:
        """Back to the zero state (angles 0) at step 0."""
        self._kernel.zero(self.state)
        self.k = 0

    @cached_property
    def ad(self) -> Array:
        """Ad of x[k+1] = Ad x[k] + Bd u[k] (n_states x n_states), from the stored
        coefficients (for the component scheme, the step matrix of the coupled scheme)."""
        return self._discrete()[0]

    @cached_property
    def bd(self) -> Array:
        """Bd (n_states x (n + 1))."""
        return self._discrete()[1]

    def _discrete(self) -> tuple[Array, Array]:
        ad = np.zeros((self.n_states, self.n_states))
        bd = np.zeros((self.n_states, self.n + 1))
        self._kernel.discrete(ad, bd)
        return ad, bd

    @cached_property
    def c(self) -> Array:
        """C of y = C x + D u for the first 3n outputs (w, M, Mc)."""
        return self._output_map()[0]

    @cached_property
    def d(self) -> Array:
        """D of y = C x + D u ((3n) x (n + 1))."""
        return self._output_map()[1]

    def _output_map(self) -> tuple[Array, Array]:
        c = np.zeros((3 * self.n, self.n_states))
        d = np.zeros((3 * self.n, self.n + 1))
        self._kernel.output_map(c, d)
        return c, d

    def _torques(self, u: npt.ArrayLike) -> Array:
        torques = np.ascontiguousarray(u, dtype=np.float64)
        if torques.ndim != 2 or torques.shape[1] != self.n:
            raise ValueError(
                f"u: expected the torques as an array of shape (steps, {self.n}), got shape "
                f"{torques.shape}"
            )
        return torques

    def _source(self, w0: npt.ArrayLike | None, steps: int) -> Array:
        if w0 is None:
            return np.zeros(0)
        source = np.ascontiguousarray(w0, dtype=np.float64)
        if source.ndim > 1 or (source.ndim == 1 and source.shape[0] != steps):
            raise ValueError(
                f"w0: expected a number or {steps} values (one per step), got shape {source.shape}"
            )
        return source.reshape(-1)

    def simulate(self, u: npt.ArrayLike, w0: npt.ArrayLike | None = None) -> Run:
        """Runs len(u) steps from the current state (see Plant.simulate for the timing):
        steps + 1 rows, the last read without stepping, so the state ends at t = steps T
        and a second call continues the run exactly. The loop is the C kernel's, without
        the GIL; u and w0 are read in place when they are float64 and C-contiguous."""
        torques = self._torques(u)
        steps = torques.shape[0]
        source = self._source(w0, steps)
        out = np.empty((steps + 1, self._count))
        # t = (k + arange(steps + 1)) * T, written by the run's loop.
        t = np.empty(steps + 1)
        self._kernel.run(self.state, torques, steps, source, source.shape[0], steps, out, t, self.k)
        n = self.n
        self.k += steps
        return Run(
            t=t,
            w=out[:, :n],
            M=out[:, n : 2 * n],
            Mc=out[:, 2 * n : 3 * n],
            theta=out[:, 3 * n :] if self.angles else None,
        )

    def step(self, tau: npt.ArrayLike | None = None, w0: float = 0.0) -> Sample:
        """One step: the outputs at the current instant with torques tau (n values; None:
        0) and speed source w0, then the state advanced by one step with them held."""
        u = np.zeros(self.n + 1)
        if tau is not None:
            torques = np.asarray(tau, dtype=np.float64)
            if torques.shape != (self.n,):
                raise ValueError(f"tau: expected {self.n} torques, got shape {torques.shape}")
            u[: self.n] = torques
        u[self.n] = w0
        y = np.empty(self._count)
        self._kernel.step(self.state, u, y)
        n = self.n
        sample = Sample(
            t=self.k * self.step_s,
            w=y[:n],
            M=y[n : 2 * n],
            Mc=y[2 * n : 3 * n],
            theta=y[3 * n :] if self.angles else None,
        )
        self.k += 1
        return sample

    def angle(self, mass: int) -> tuple[int, float]:
        """The angle of `mass` (1-based) in the state at full resolution: whole turns and
        the fraction of a turn, theta = 2 pi (turns + fraction) (plants with angles)."""
        if not self.angles:
            raise ValueError("angle: the plant has no angles (make it with angles=True)")
        if not 1 <= mass <= self.n:
            raise ValueError(f"mass {mass}: the plant has masses 1..{self.n}")
        return self._kernel.angle(self.state, mass)
