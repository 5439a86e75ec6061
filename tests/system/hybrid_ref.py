"""An independent model of a straight chain with backlash, Coulomb friction and stiction:
the hybrid ODE integrated by scipy's solve_ivp (DOP853 at tight tolerances) with its
events located by solve_ivp's own root finding, the mode kept across steps (not read
back from the state as the library does). Inputs are held over each step (zero-order
hold), so every step is integrated on its own, from event to event.

Physics (sixpole.h states the same): shaft i with twist phi_i, half gap h_i, in contact on
side s when s phi_i > h_i, moment M_i = c_i (phi_i - s h_i) + b_i (g_i w_{i-1} - w_i), 0 in
the gap; mass i sliding in direction s feels -s Mf_i; a mass at rest stays at rest while
|H_i| <= Ms_i, H_i = M_i - g_{i+1} M_{i+1} + tau_i (its speed held at 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class Mass:
    inertia: float
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    gear: float = 1.0
    backlash: float = 0.0
    coulomb: float = 0.0
    stiction: float = 0.0

    @property
    def holding(self) -> float:
        return self.stiction if self.stiction > 0.0 else self.coulomb

    @property
    def rubs(self) -> bool:
        return self.coulomb > 0.0 or self.stiction > 0.0


@dataclass
class Mode:
    contact: list[int] = field(default_factory=list)  # per shaft: 0 gap, +1/-1 side
    slide: list[int] = field(default_factory=list)  # per mass: 0 stuck, +1/-1 direction


class HybridChain:
    """State [w_1..w_n, phi_1..phi_n] (every shaft gets a twist; one without stiffness
    carries only damping)."""

    def __init__(self, masses: list[Mass], step: float) -> None:
        self.m = masses
        self.n = len(masses)
        self.step = step
        self.mode = Mode([0] * self.n, [0] * self.n)
        self.x = np.zeros(2 * self.n)
        for i, k in enumerate(masses):
            self.mode.slide[i] = 0 if k.rubs else 1
            self.mode.contact[i] = 0 if k.backlash > 0.0 else 1
        self.dissipated = 0.0

    # ---- the model of one mode ----
    def moments(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        w = x[:n]
        phi = x[n:]
        m = np.zeros(n)
        mc = np.zeros(n)
        for i, k in enumerate(self.m):
            wp = u[n] if i == 0 else w[i - 1]
            g = 1.0 / k.gear
            if k.backlash > 0.0:
                s = self.mode.contact[i]
                if s == 0:
                    continue
                mc[i] = k.stiffness * (phi[i] - s * 0.5 * k.backlash)
            else:
                mc[i] = k.stiffness * phi[i]
            m[i] = mc[i] + k.damping * (g * wp - w[i])
        return m, mc

    def hold(self, i: int, x: np.ndarray, u: np.ndarray) -> float:
        m, _ = self.moments(x, u)
        nxt = m[i + 1] / self.m[i + 1].gear if i + 1 < self.n else 0.0
        return float(m[i] - nxt + u[i] - self.m[i].friction * x[i])

    def rhs(self, _t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        n = self.n
        w = x[:n]
        m, _ = self.moments(x, u)
        dx = np.zeros(2 * n + 1)
        for i, k in enumerate(self.m):
            wp = u[n] if i == 0 else w[i - 1]
            dx[n + i] = wp / k.gear - w[i]
            s = self.mode.slide[i]
            if s == 0:
                continue
            nxt = m[i + 1] / self.m[i + 1].gear if i + 1 < n else 0.0
            dx[i] = (m[i] - nxt + u[i] - k.friction * w[i] - s * k.coulomb) / k.inertia
            dx[2 * n] += k.friction * w[i] ** 2 + k.coulomb * abs(w[i])
        for i, k in enumerate(self.m):
            if self.mode.contact[i] != 0:
                wp = u[n] if i == 0 else w[i - 1]
                dx[2 * n] += k.damping * (wp / k.gear - w[i]) ** 2
        return dx

    # ---- events of the present mode, as (function, direction, element) ----
    def events(self, u: np.ndarray) -> list[Any]:
        n = self.n
        out: list[Any] = []
        for i, k in enumerate(self.m):
            h = 0.5 * k.backlash
            if k.backlash > 0.0:
                s = self.mode.contact[i]
                if s != 0:
                    out.append((lambda t, x, i=i, s=s, h=h: s * x[n + i] - h, -1, ("leave", i)))
                else:
                    out.append((lambda t, x, i=i, h=h: x[n + i] - h, 1, ("enter", i)))
                    out.append((lambda t, x, i=i, h=h: x[n + i] + h, -1, ("enter", i)))
            if k.rubs:
                s = self.mode.slide[i]
                if s != 0:
                    out.append((lambda t, x, i=i: x[i], -s, ("rest", i)))
                else:
                    ms = k.holding
                    out.append((lambda t, x, i=i, ms=ms: self.hold(i, x, u) - ms, 1, ("break", i)))
                    out.append((lambda t, x, i=i, ms=ms: self.hold(i, x, u) + ms, -1, ("break", i)))
        return out

    def settle(self, x: np.ndarray, u: np.ndarray) -> None:
        """Break-away of every stuck mass whose holding torque exceeds Ms."""
        for i, k in enumerate(self.m):
            if k.rubs and self.mode.slide[i] == 0:
                h = self.hold(i, x, u)
                if abs(h) > k.holding:
                    self.mode.slide[i] = 1 if h > 0 else -1

    def switch(self, kind: str, i: int, x: np.ndarray, u: np.ndarray) -> None:
        n = self.n
        k = self.m[i]
        if kind == "leave":
            x[n + i] = self.mode.contact[i] * 0.5 * k.backlash
            self.mode.contact[i] = 0
        elif kind == "enter":
            s = 1 if x[n + i] > 0 else -1
            x[n + i] = s * 0.5 * k.backlash
            self.mode.contact[i] = s
        elif kind == "rest":
            x[i] = 0.0
            self.mode.slide[i] = 0
            self.settle(x, u)
        else:
            self.mode.slide[i] = 1 if self.hold(i, x, u) > 0 else -1
        # A switch can make a stuck mass's holding torque jump past Ms (contact adds its
        # damping moment): it breaks away at that instant.
        self.settle(x, u)

    def outputs(self, u: np.ndarray) -> np.ndarray:
        m, mc = self.moments(self.x, u)
        return np.concatenate([self.x[: self.n], m, mc])

    def advance(self, u: np.ndarray) -> int:
        """One step with u held; returns the number of events."""
        t = 0.0
        x = np.concatenate([self.x, [0.0]])
        count = 0
        self.settle(x, u)
        while t < self.step * (1.0 - 1e-15):
            evs = self.events(u)
            funcs = []
            for f, d, _ in evs:

                def g(t: float, y: np.ndarray, *_a: object, f: Any = f) -> float:
                    return float(f(t, y))

                g.terminal = True  # type: ignore[attr-defined]
                g.direction = d  # type: ignore[attr-defined]
                funcs.append(g)
            sol = solve_ivp(
                self.rhs,
                (t, self.step),
                x,
                method="DOP853",
                args=(u,),
                rtol=1e-12,
                atol=1e-15,
                events=funcs,
            )
            x = sol.y[:, -1].copy()
            if sol.status == 1:
                hit = [j for j, te in enumerate(sol.t_events) if len(te) > 0]
                j = min(hit, key=lambda j: sol.t_events[j][0])
                t = float(sol.t_events[j][0])
                x = sol.y_events[j][0].copy()
                kind, i = evs[j][2]
                self.switch(kind, i, x, u)
                count += 1
                if count > 50:
                    raise RuntimeError("the reference chatters: more than 50 events in a step")
            else:
                t = self.step
        self.dissipated += x[-1]
        self.x = x[:-1]
        return count

    def run(self, inputs: np.ndarray) -> np.ndarray:
        """Rows of [w, M, Mc] at t = kT for k = 0..len(inputs)-1, row k with input k."""
        rows = []
        for u in inputs:
            rows.append(self.outputs(u))
            self.advance(u)
        return np.array(rows)
