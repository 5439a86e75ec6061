"""Figures of merit of a closed-loop trace, and the shaft oscillation's frequency."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sixpole import Plant

from sixpole_hil.errors import NoOscillationError
from sixpole_hil.loop import Profile, Trace
from sixpole_hil.plant import two_mass_resonance_rad_s


@dataclass(frozen=True)
class Oscillation:
    frequency_rad_s: float
    damping_ratio: float

    @property
    def frequency_hz(self) -> float:
        return self.frequency_rad_s / (2 * math.pi)


def oscillation(signal: np.ndarray, step_s: float) -> Oscillation:
    """The dominant damped oscillation of `signal` (sampled every step_s): a second-order
    linear predictor is fitted by least squares to its first difference (which removes the
    offset and most of a slow drift), and its poles give frequency and damping.
    Raises NoOscillationError (a ValueError) when the signal holds no oscillation."""
    x = np.diff(np.asarray(signal, dtype=float))
    if len(x) < 8 or not np.all(np.isfinite(x)) or np.ptp(x) == 0:
        raise NoOscillationError(
            "no oscillation to measure (signal too short, constant or not finite)"
        )
    a = np.column_stack([x[1:-1], x[:-2]])
    coef, *_ = np.linalg.lstsq(a, x[2:], rcond=None)
    poles = np.roots([1.0, -coef[0], -coef[1]])
    z = poles[np.argmax(poles.imag)]
    if z.imag <= 0:
        raise NoOscillationError("no oscillation to measure (the fitted poles are real)")
    s = np.log(z) / step_s
    wn = abs(s)
    return Oscillation(frequency_rad_s=float(s.imag), damping_ratio=float(-s.real / wn))


def shaft_moment(trace: Trace, plant: Plant, shaft: int) -> np.ndarray:
    """Total moment M_i of shaft i (N m): sent by the emulator when can.send_shaft is on,
    otherwise rebuilt from the elastic part and the speeds, Mc_i + b_i (w_{i-1} - w_i)."""
    sent = trace.shaft[:, shaft - 1]
    if np.all(np.isfinite(sent)):
        return sent
    b = plant.masses[shaft - 1].damping
    prev = trace.speeds[:, shaft - 2] if shaft > 1 else 0.0
    return trace.elastic[:, shaft - 1] + b * (prev - trace.speeds[:, shaft - 1])


@dataclass(frozen=True)
class Summary:
    rise_time_s: float
    overshoot_pct: float
    peak_shaft_nm: float
    load_dip_rad_s: float
    resonance: Oscillation | None
    model_rad_s: float
    final_error_rad_s: float

    def text(self) -> str:
        model_hz = self.model_rad_s / (2 * math.pi)
        if self.resonance is None:
            seen = "resonance seen:    none measurable in the shaft moment"
        else:
            r = self.resonance
            dev = 100 * (r.frequency_rad_s / self.model_rad_s - 1)
            seen = (
                f"resonance seen:    {r.frequency_rad_s:.1f} rad/s = {r.frequency_hz:.1f} Hz "
                f"(damping ratio {r.damping_ratio:.3f}); model sqrt(c2 (1/I1 + 1/I2)) = "
                f"{self.model_rad_s:.1f} rad/s = {model_hz:.1f} Hz ({dev:+.1f} %)"
            )
        return "\n".join(
            [
                f"rise time 10-90 %: {1e3 * self.rise_time_s:.1f} ms",
                f"overshoot:         {self.overshoot_pct:.2f} %",
                f"peak shaft moment: {self.peak_shaft_nm:.2f} N m",
                f"load step dip:     {self.load_dip_rad_s:.2f} rad/s",
                f"final speed error: {self.final_error_rad_s:+.4f} rad/s",
                seen,
            ]
        )


def summarise(trace: Trace, plant: Plant, profile: Profile) -> Summary:
    """Rise time and overshoot of the motor speed after the setpoint step (before the load
    step), peak moment of the shaft after mass 1, the speed dip after the load step, and
    the shaft oscillation measured while the torque sits at its limit after the speed step
    (the loop is open then, so this is the plant's own mode)."""
    t, w = trace.t, trace.speeds[:, 0]
    r = profile.setpoint_rad_s
    end_first = profile.load_at_s if profile.load_nm else t[-1] + 1
    first = (t >= profile.setpoint_at_s) & (t < end_first)
    rise = math.nan
    if r != 0 and np.any(first):
        wf, tf = w[first] / r, t[first]
        above10, above90 = np.nonzero(wf >= 0.1)[0], np.nonzero(wf >= 0.9)[0]
        if len(above10) and len(above90):
            rise = float(tf[above90[0]] - tf[above10[0]])
    overshoot = float(100 * (np.max(w[first]) - r) / abs(r)) if r and np.any(first) else math.nan
    shaft = 2 if plant.n >= 2 else 1
    moment = shaft_moment(trace, plant, shaft)
    dip = math.nan
    if profile.load_nm:
        after = t >= profile.load_at_s
        dip = float(r - np.min(w[after])) if profile.load_nm < 0 else float(np.max(w[after]) - r)
    resonance = None
    limit = np.max(np.abs(trace.torque))
    saturated = first & (np.abs(trace.torque) >= limit - 1e-9)
    idx = np.nonzero(saturated)[0]
    if len(idx) > 20:
        # the first contiguous run at the limit, skipping the step instant itself
        run_end = idx[0] + int(np.argmax(np.diff(np.append(idx, idx[-1] + 2)) > 1))
        window = moment[idx[0] + 1 : run_end + 1]
        try:
            resonance = oscillation(window, plant.step_s)
        except NoOscillationError:
            resonance = None
    model = two_mass_resonance_rad_s(plant) if plant.n == 2 else plant.modes()[0].natural_rad_s
    return Summary(
        rise_time_s=rise,
        overshoot_pct=overshoot,
        peak_shaft_nm=float(np.max(np.abs(moment))),
        load_dip_rad_s=dip,
        resonance=resonance,
        model_rad_s=model,
        final_error_rad_s=float(r - w[-1]),
    )
