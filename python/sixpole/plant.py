"""Plants: read from a plant file by the C reader, or built in code, and analysed by the
C library (state space, modes, frequency responses, the components' transient functions).

Conventions are the library's (lib/include/sixpole/sixpole.h): component i is mass i with
the shaft joining it to its parent (mass i-1 unless `parent` names another; the speed
source w_0 for mass 1), masses numbered from 1 in names and messages, arrays indexed from
0; inputs u = [tau_1..tau_n, w_0], outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from sixpole import _core
from sixpole.errors import DiscretisationError, ParameterError, PlantFileError

if TYPE_CHECKING:
    from sixpole.discrete import Discrete, Run

Method = Literal["zoh", "tustin", "component"]
Real = Literal["double", "float"]
Isa = Literal["auto", "baseline", "x86-64-v3", "x86-64-v4"]
TransientKind = Literal["step", "impulse"]

METHODS: dict[str, int] = {"zoh": 0, "tustin": 1, "component": 2}
ISAS: dict[str, int] = {
    "auto": _core.ISA_AUTO,
    "baseline": _core.ISA_BASELINE,
    "x86-64-v3": _core.ISA_X86_64_V3,
    "x86-64-v4": _core.ISA_X86_64_V4,
}
"""The limits on the step's instruction-set level (sp_plant_options_t.isa_limit): the
highest level the step may use. auto takes the CPU's highest; baseline (SSE2) gives the
same bits on every x86-64 machine, those of `sixpole-sim run --isa baseline` and of a
library built without SIXPOLE_DISPATCH; a level above the CPU's is capped at the CPU's
(Discrete.isa names the level taken)."""
DEFAULT_SECTIONS = ("can",)
"""Top-level sections besides `step` and `masses` that load() accepts by default: the
emulator's `can:` (its business; an emulator configuration is a plant file plus it)."""


@dataclass(frozen=True)
class Mass:
    """One component: mass i and the shaft joining it to its parent (SI units).

    gear_ratio None means no gear (the library's 0); any other finite non-zero r is an
    ideal gear whose shaft end turns at w_parent / r. parent None means the previous mass
    (the speed source for mass 1); an int is the parent's mass number (1-based, below
    this mass's), a str its name (resolved when the Plant is made)."""

    inertia: float
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    gear_ratio: float | None = None
    parent: int | str | None = None
    name: str = ""

    def _component(self) -> tuple[float, float, float, float, float, int]:
        parent = self.parent if isinstance(self.parent, int) else 0
        gear = 0.0 if self.gear_ratio is None else float(self.gear_ratio)
        return (
            float(self.inertia),
            float(self.stiffness),
            float(self.damping),
            float(self.friction),
            gear,
            parent,
        )


@dataclass(frozen=True)
class Mode:
    """An oscillatory mode of the continuous plant (one complex pole pair): natural and
    damped frequency (rad/s), damping ratio, and its shape, the complex speeds of the
    masses scaled so that the largest is 1."""

    natural_rad_s: float
    damping_ratio: float
    damped_rad_s: float
    shape: npt.NDArray[np.complex128]

    @property
    def natural_hz(self) -> float:
        return self.natural_rad_s / (2 * math.pi)

    @property
    def damped_hz(self) -> float:
        return self.damped_rad_s / (2 * math.pi)


_RULES = {
    "inertia": "must be positive and finite",
    "stiffness": "must be finite and not negative",
    "damping": "must be finite and not negative",
    "friction": "must be finite and not negative",
    "gear": "must be a finite ratio other than 0 (None for no gear)",
}


def _param_error(masses: Sequence[Mass], status: int, mass: int, param: int) -> ParameterError:
    """The library's diagnosis (sp_diag_t) as a message naming the mass and the rule."""
    name = _core.param_name(param)
    if status == _core.ERR_COUNT:
        return ParameterError(
            f"masses: {len(masses)} given, a plant has 1 to {_core.MAX_MASSES}", 0, "count"
        )
    if not 1 <= mass <= len(masses):
        return ParameterError(f"{name}: {_core.status_str(status)}", mass, name)
    m = masses[mass - 1]
    where = f"mass {mass} ('{m.name}'), {name}"
    if name == "parent":
        return ParameterError(
            f"{where}: must name a mass listed before this one (1..{mass - 1}) or be None for "
            f"the previous mass; mass 1 has none (got {m.parent!r})",
            mass,
            name,
        )
    values = {
        "inertia": m.inertia,
        "stiffness": m.stiffness,
        "damping": m.damping,
        "friction": m.friction,
        "gear": m.gear_ratio,
    }
    rule = _RULES.get(name, _core.status_str(status))
    got = f" (got {values[name]!r})" if name in values else ""
    return ParameterError(f"{where}: {rule}{got}", mass, name)


class Plant:
    """A drive train: masses (components) and the fixed step, optionally with the angles.

    Plant([Mass(0.012, friction=0.002, name="motor"),
           Mass(0.030, stiffness=850.0, damping=0.35, friction=0.01, name="load")],
          step_s=1e-3)

    The library checks the plant when it is made (ParameterError names the mass and the
    parameter). Masses without a name are called mass1, mass2, ... as in a plant file;
    a parent given by name is resolved to its mass number.
    """

    def __init__(
        self,
        masses: Sequence[Mass],
        step_s: float,
        *,
        angles: bool = False,
        path: str | Path | None = None,
    ) -> None:
        named = [
            m if m.name else replace(m, name=f"mass{i}") for i, m in enumerate(masses, start=1)
        ]
        resolved = [
            replace(m, parent=self._resolve(named, i, m.parent))
            for i, m in enumerate(named, start=1)
        ]
        self.masses: tuple[Mass, ...] = tuple(resolved)
        self.step_s = float(step_s)
        self.angles = bool(angles)
        self.path = Path(path) if path is not None else None
        for i, m in enumerate(self.masses, start=1):
            # The library reads 0 as "no gear"; here None says that.
            if m.gear_ratio is not None and m.gear_ratio == 0.0:
                raise _param_error(self.masses, _core.ERR_PARAMETER, i, _core.PARAM_GEAR)
            # The library reads parent 0 as "the previous mass"; here None says that.
            if isinstance(m.parent, int) and m.parent < 1:
                raise _param_error(self.masses, _core.ERR_PARAMETER, i, _core.PARAM_PARENT)
        if not (math.isfinite(self.step_s) and self.step_s > 0.0):
            raise ParameterError(f"step: must be positive and finite (got {step_s!r} s)", 0, "step")
        try:
            _core.validate(self._components(), self.angles)
        except _core.InitError as exc:
            raise _param_error(self.masses, *exc.args) from None
        self._kernels: dict[tuple[str, str, str], _core.Kernel] = {}

    @staticmethod
    def _resolve(masses: Sequence[Mass], i: int, parent: int | str | None) -> int | None:
        if not isinstance(parent, str):
            return parent
        found = [j for j, m in enumerate(masses, start=1) if m.name == parent]
        if len(found) != 1:
            names = ", ".join(m.name for m in masses)
            how = "no mass is" if not found else f"masses {found[0]} and {found[1]} are"
            raise ParameterError(
                f"mass {i} ('{masses[i - 1].name}'), parent: {how} named '{parent}' "
                f"(the masses are: {names})",
                i,
                "parent",
            )
        return found[0]

    def _components(self) -> list[tuple[float, float, float, float, float, int]]:
        return [m._component() for m in self.masses]

    @property
    def n(self) -> int:
        """Number of masses."""
        return len(self.masses)

    def __repr__(self) -> str:
        where = f", path={str(self.path)!r}" if self.path is not None else ""
        return f"Plant({list(self.masses)!r}, step_s={self.step_s!r}, angles={self.angles}{where})"

    def with_angles(self, angles: bool = True) -> Plant:
        """The same plant with the angles on (or off)."""
        return Plant(self.masses, self.step_s, angles=angles, path=self.path)

    # ---- discretisation and simulation (sixpole.discrete) ----

    def _kernel(self, method: str, real: str, isa: str = "auto") -> _core.Kernel:
        if method not in METHODS:
            raise ValueError(f"method {method!r}: expected one of {', '.join(METHODS)}")
        if real not in ("double", "float"):
            raise ValueError(f"real {real!r}: expected 'double' or 'float'")
        if not isinstance(isa, str) or isa not in ISAS:
            raise ValueError(
                f"isa {isa!r}: expected one of {', '.join(repr(k) for k in ISAS)} (the highest "
                "instruction-set level the step may use)"
            )
        key = (method, real, isa)
        kernel = self._kernels.get(key)
        if kernel is None:
            try:
                kernel = _core.discretise(
                    self._components(),
                    self.step_s,
                    METHODS[method],
                    self.angles,
                    real == "float",
                    ISAS[isa],
                )
            except _core.InitError as exc:
                status, mass, param = exc.args
                if status == _core.ERR_NUMERIC:
                    raise DiscretisationError(
                        f"the {method} discretisation at step {self.step_s!r} s failed: "
                        f"{_core.status_str(status)} (a smaller step keeps the matrix "
                        "exponential finite)"
                    ) from None
                if status == _core.ERR_PARAMETER and _core.param_name(param) == "parent":
                    raise ParameterError(
                        f"mass {mass} ('{self.masses[mass - 1].name}'), parent: the "
                        "component-wise scheme needs a straight chain (each mass driven by "
                        "the one before it); this plant is a tree: use method 'zoh' or "
                        "'tustin'",
                        mass,
                        "parent",
                    ) from None
                raise _param_error(self.masses, status, mass, param) from None
            self._kernels[key] = kernel
        return kernel

    def discretise(
        self, method: Method = "zoh", real: Real = "double", *, isa: Isa = "auto"
    ) -> Discrete:
        """The plant discretised by the library (zoh: exact under a zero-order hold;
        tustin; component: Lutskiv and Stasenko's component-wise scheme) for the
        kernel's real type, with its own state from zero. isa limits the step's
        instruction-set level (see ISAS; 'baseline' for the same bits on every machine;
        Discrete.isa names the level taken). Warns StabilityWarning when a pole is on or
        outside the unit circle."""
        from sixpole.discrete import Discrete

        return Discrete(self, self._kernel(method, real, isa), method, real)

    def simulate(
        self,
        u: npt.ArrayLike,
        w0: npt.ArrayLike | None = None,
        method: Method = "zoh",
        real: Real = "double",
        *,
        isa: Isa = "auto",
    ) -> Run:
        """Simulates from the zero state: u (steps, n) drive torques (N m), row k held
        over [kT, (k+1)T); w0 the speed source (rad/s; None: 0, a number, or one value
        per step). The result has steps + 1 rows, row k at t = kT with the direct terms
        of input row k (the last row with the last input row): `sixpole-sim run`'s
        timing, bit for bit (with the same --isa as isa)."""
        return self.discretise(method, real, isa=isa).simulate(u, w0)

    # ---- analysis ----

    def state_space(
        self,
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
    ]:
        """The continuous model x' = A x + B u, y = C x + D u of the library
        (sp_chain_model; C and D read from its kernel): states the speeds and the twist
        of every shaft with stiffness, outputs the 3n of y (no angles)."""
        n = self.n
        nmax = 2 * n
        a = np.zeros(nmax * nmax)
        b = np.zeros(nmax * (n + 1))
        nx = _core.chain_model(self._components(), a, b)
        kernel = self._kernel("zoh", "double")
        c = np.zeros((3 * n, nx))
        d = np.zeros((3 * n, n + 1))
        kernel.output_map(c, d)
        return a[: nx * nx].reshape(nx, nx), b[: nx * (n + 1)].reshape(nx, n + 1), c, d

    def modes(self) -> list[Mode]:
        """The oscillatory modes of the continuous plant (one per complex pole pair of A),
        lowest natural frequency first."""
        a = self.state_space()[0]
        eig, vec = np.linalg.eig(a)
        out = []
        for k, lam in enumerate(eig):
            if lam.imag > 1e-9 * max(1.0, abs(lam)):
                wn = abs(lam)
                shape = vec[: self.n, k]
                shape = shape / shape[np.argmax(np.abs(shape))]
                out.append(Mode(float(wn), float(-lam.real / wn), float(lam.imag), shape))
        return sorted(out, key=lambda m: m.natural_rad_s)

    def frequency_response(self, f_hz: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """H(j 2 pi f) = C (sI - A)^-1 B + D of the continuous plant at the frequencies f
        (Hz): shape (len(f), 3n, n + 1), rows the outputs y, columns the inputs u."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        a, b, c, d = self.state_space()
        s = 2j * np.pi * f
        nx = a.shape[0]
        left = s[:, None, None] * np.eye(nx)[None] - a[None]
        solved = np.linalg.solve(left, np.broadcast_to(b, (len(f), *b.shape)))
        return np.asarray(c @ solved + d, dtype=np.complex128)

    def _mass(self, mass: int) -> Mass:
        if not 1 <= mass <= self.n:
            raise ValueError(f"mass {mass}: the plant has masses 1..{self.n}")
        return self.masses[mass - 1]

    def transient(
        self, mass: int, t: npt.ArrayLike, kind: TransientKind = "step"
    ) -> npt.NDArray[np.float64]:
        """The nine transient functions of component `mass` (1-based) at the times t
        (s, >= 0), in closed form (sp_component_transient): shape (len(t), 3, 3), rows the
        outputs (w_i, M_{i-1,i}, M_ic), columns the inputs (w_{i-1}, M_{i,i+1}, M_i).
        kind step: h(t), the response to unit steps; impulse: g(t), without the direct
        term b delta(t) of element (2, 1) (see direct())."""
        component = self._mass(mass)._component()
        times = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)))
        if times.ndim != 1 or not np.all(np.isfinite(times)) or np.any(times < 0):
            raise ValueError("t: expected finite times >= 0 in a one-dimensional array")
        if kind not in ("step", "impulse"):
            raise ValueError(f"kind {kind!r}: expected 'step' or 'impulse'")
        out = np.zeros((len(times), 3, 3))
        _core.transient(component, 0 if kind == "step" else 1, times, out)
        return out

    def direct(self, mass: int) -> npt.NDArray[np.float64]:
        """The direct (feedthrough) terms of component `mass`'s W(s): a 3x3 array, all
        zero but (1, 0) = b / r."""
        return np.array(_core.component_direct(self._mass(mass)._component())).reshape(3, 3)

    def component_response(self, mass: int, f_hz: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """W(j 2 pi f) of component `mass` (the transfer matrix of eq. (19) of Lutskiv and
        Stasenko, 1993, sp_component_tf): shape (len(f), 3, 3)."""
        component = self._mass(mass)._component()
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        s = np.zeros((len(f), 2))
        s[:, 1] = 2 * np.pi * f
        out = np.zeros((len(f), 9, 2))
        _core.component_tf(component, s, out)
        return (out[..., 0] + 1j * out[..., 1]).reshape(len(f), 3, 3)


def load(
    path: str | Path,
    *,
    angles: bool = False,
    sections: Sequence[str] = DEFAULT_SECTIONS,
) -> Plant:
    """Reads a plant file (or an emulator configuration) with the C reader, the one
    sixpole-sim and sixpole-emu use: `step`, `masses`, and the top-level `sections`
    left to their readers (default: can). Raises PlantFileError with the reader's
    message (file, line, key, mass, parameter)."""
    try:
        step_s, rows = _core.read_plant(str(path), tuple(sections))
    except _core.ReadError as exc:
        raise PlantFileError(str(exc), path) from None
    masses = [
        Mass(
            inertia=i,
            stiffness=c,
            damping=b,
            friction=d,
            gear_ratio=None if gear == 0.0 else gear,
            parent=None if parent == 0 else parent,
            name=name,
        )
        for name, i, c, b, d, gear, parent in rows
    ]
    return Plant(masses, step_s, angles=angles, path=path)


def read_section(path: str | Path, key: str) -> dict[str, str]:
    """The scalar keys of the top-level mapping `key` of a YAML file (such as an emulator
    configuration's `can:`), as the C reader's text, unchecked: the section's own reader
    (sixpole-emu for can:) checks them. Empty when the file has no such section."""
    try:
        return _core.read_section(str(path), key)
    except _core.ReadError as exc:
        raise PlantFileError(str(exc), path) from None
