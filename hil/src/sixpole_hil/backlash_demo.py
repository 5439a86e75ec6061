"""The backlash demo: the example PI speed controller closes the loop on the load's speed
over CAN, once against the plant of `--config` (examples/backlash.yaml: a gap in the shaft
and Coulomb friction on the load) and once against the same plant with the gap taken out.
Without the gap the loop settles; with it the load speed limit-cycles: inside the gap the
shaft carries no moment, so the integrator winds up while the motor crosses the free play,
and the load is kicked from flank to flank. Writes the picture of both runs (speeds of
both masses, the elastic moment and the twist) and prints what it measured.

    python -m sixpole_hil.backlash_demo --build build --config examples/backlash.yaml \\
        --out docs/backlash-limit-cycle.png

It needs a vcan interface (run it under scripts/vcan-run).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import yaml
from matplotlib.figure import Figure

from sixpole_hil.controllers import PiSpeedController
from sixpole_hil.emulator import start_emulator
from sixpole_hil.errors import DataFileError, SixpoleError
from sixpole_hil.loop import Profile, Trace, run_closed_loop
from sixpole_hil.plot import save

_BACKLASH_KEY = re.compile(r"^\s*backlash:\s*([^\s#]+)")


def backlash_gaps(config: Path) -> list[float]:
    """The `backlash:` values of a plant file written one key per line (as
    examples/backlash.yaml is), in file order."""
    gaps = []
    for line in config.read_text().splitlines():
        m = _BACKLASH_KEY.match(line)
        if m:
            try:
                gaps.append(float(m.group(1)))
            except ValueError:
                raise DataFileError(f"{config}: backlash: not a number: {line.strip()}") from None
    return gaps


def without_backlash(config: Path, out: Path) -> Path:
    """Writes `config` without its `backlash:` lines to `out`: the same plant, gap closed.
    Raises DataFileError when the file has no such line (flow-style masses `{...}` are not
    rewritten: write the key on a line of its own)."""
    lines = config.read_text().splitlines(keepends=True)
    kept = [line for line in lines if not _BACKLASH_KEY.match(line)]
    if len(kept) == len(lines):
        raise DataFileError(
            f"{config}: no 'backlash:' line to take out (write it as a key on a line of its own)"
        )
    out.write_text("".join(kept))
    return out


@dataclass(frozen=True)
class Drive:
    """What the controller is tuned from: the step (s) and the inertias (kg m^2) of the
    plant file. The emulator reads and checks the file itself; the Python package's reader
    takes linear plants only, so these come straight from the YAML."""

    step_s: float
    inertias: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.inertias)

    @classmethod
    def read(cls, config: Path) -> Drive:
        try:
            doc = yaml.safe_load(config.read_text())
            step = float(doc["step"])
            inertias = tuple(float(m["inertia"]) for m in doc["masses"])
        except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
            raise DataFileError(
                f"{config}: not a plant file with a step and masses with inertias ({exc})"
            ) from None
        return cls(step, inertias)


def profile_for(drive: Drive, setpoint_rad_s: float, duration_s: float) -> Profile:
    return Profile(
        duration_s=duration_s,
        step_s=drive.step_s,
        setpoint_rad_s=setpoint_rad_s,
        setpoint_at_s=0.02,
        load_nm=0.0,
        load_mass=drive.n,
    )


def load_speed_controller(
    drive: Drive, bandwidth_rad_s: float, torque_limit_nm: float
) -> PiSpeedController:
    """The example PI controller (PiSpeedController.tuned for the total inertia) with the
    speed of the last mass, the load, fed back."""
    return PiSpeedController.tuned(
        sum(drive.inertias), bandwidth_rad_s, drive.step_s, torque_limit_nm, mass=drive.n
    )


def run_over_can(
    build: Path,
    config: Path,
    controller: PiSpeedController,
    profile: Profile,
    *,
    channel: str = "vcan0",
    workdir: Path,
    extra_args: tuple[str, ...] = (),
) -> tuple[Trace, dict[str, Any]]:
    """One lockstep run of `profile` against `sixpole-emu run CONFIG`: the trace and the
    emulator's --stats-json summary."""
    emu = start_emulator(
        build / "bin" / "sixpole-emu",
        config,
        *extra_args,
        mode="lockstep",
        channel=channel,
        stats_path=workdir / f"{config.stem}-stats.json",
    )
    try:
        with emu.client() as client:
            client.reset()
            trace = run_closed_loop(client, controller, profile)
    finally:
        stats = emu.stop()
    return trace, stats


@dataclass(frozen=True)
class Tail:
    """The last `seconds` of a run's load speed: peak-to-peak over each half and the
    largest error from the setpoint."""

    seconds: float
    p2p_first_rad_s: float
    p2p_second_rad_s: float
    max_error_rad_s: float


def tail_of(trace: Trace, seconds: float, mass: int) -> Tail:
    n = round(seconds / (trace.t[1] - trace.t[0]))
    w = trace.speeds[-n:, mass - 1]
    half = n // 2
    return Tail(
        seconds=seconds,
        p2p_first_rad_s=float(np.ptp(w[:half])),
        p2p_second_rad_s=float(np.ptp(w[half:])),
        max_error_rad_s=float(np.max(np.abs(trace.setpoint[-n:] - w))),
    )


def twist(trace: Trace) -> np.ndarray:
    """theta_1 - theta_2 from the ANGLE outputs (rad): the twist of shaft 2."""
    angles = trace["ANGLE"]
    phi: np.ndarray = angles[:, 0] - angles[:, 1]
    return phi


def plot_limit_cycle(
    linear: Trace, gapped: Trace, gap_rad: float, title: str, zoom_s: float = 0.2
) -> Figure:
    """Left: the plant without the gap, right: with it. Top: both speeds over the whole run;
    middle: the last `zoom_s` of them; bottom: the elastic moment over the same window with
    the twist on a second axis and the gap +-g/2 shaded."""
    fig, axes = plt.subplots(
        3, 2, sharey="row", figsize=(11, 7.5), constrained_layout=True, squeeze=False
    )
    for col, (trace, name, h) in enumerate(
        ((linear, "without backlash", 0.0), (gapped, f"backlash {gap_rad:g} rad", gap_rad / 2))
    ):
        t = trace.t
        zoom = t >= t[-1] - zoom_s
        ax = axes[0, col]
        ax.plot(t, trace.setpoint, "k--", lw=0.8, label="setpoint")
        ax.plot(t, trace.speeds[:, 0], lw=0.8, label="$\\omega_1$ motor")
        ax.plot(t, trace.speeds[:, 1], lw=0.8, label="$\\omega_2$ load (fed back)")
        ax.set_title(name)
        ax.legend(loc="lower right", fontsize=8)
        ax = axes[1, col]
        ax.plot(t[zoom], trace.speeds[zoom, 0], lw=1.0, label="$\\omega_1$")
        ax.plot(t[zoom], trace.speeds[zoom, 1], lw=1.0, label="$\\omega_2$")
        ax.legend(loc="lower right", fontsize=8)
        ax = axes[2, col]
        ax.plot(t[zoom], trace.elastic[zoom, 1], color="C2", lw=1.0, label="$M_{c2}$ elastic")
        ax.set_xlabel("time (s)")
        ax.legend(loc="upper left", fontsize=8)
        tw = ax.twinx()
        phi = twist(trace)
        tw.plot(t[zoom], 1e3 * phi[zoom], color="C4", lw=0.8, label="twist $\\varphi_2$")
        if h > 0:
            tw.axhspan(-1e3 * h, 1e3 * h, color="C4", alpha=0.12, label="gap $\\pm g/2$")
        tw.set_ylim(-1.3e3 * gap_rad, 1.3e3 * gap_rad)
        tw.legend(loc="upper right", fontsize=8)
        tw.set_ylabel("twist (mrad)")
    axes[0, 0].set_ylabel("speed (rad/s)")
    axes[1, 0].set_ylabel(f"speed, last {zoom_s:g} s (rad/s)")
    axes[2, 0].set_ylabel("elastic moment (N m)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sixpole_hil.backlash_demo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--build", type=Path, default=Path("build"), help="CMake build directory")
    p.add_argument("--config", type=Path, default=Path("examples/backlash.yaml"))
    p.add_argument("--channel", default="vcan0")
    p.add_argument("--out", type=Path, default=Path("out/backlash-limit-cycle.png"))
    p.add_argument("--setpoint", type=float, default=20.0, help="speed step, rad/s")
    p.add_argument("--duration", type=float, default=2.0, help="s")
    p.add_argument("--torque-limit", type=float, default=10.0, help="N m")
    p.add_argument("--bandwidth", type=float, default=20.0, help="speed loop crossover, rad/s")
    args = p.parse_args(argv)
    try:
        gaps = backlash_gaps(args.config)
        if not gaps:
            raise DataFileError(f"{args.config}: the plant has no 'backlash:' key")
        with tempfile.TemporaryDirectory(prefix="sixpole-backlash-") as tmp:
            linear_config = without_backlash(args.config, Path(tmp) / "no-backlash.yaml")
            runs = []
            for config in (linear_config, args.config):
                drive = Drive.read(config)
                profile = profile_for(drive, args.setpoint, args.duration)
                controller = load_speed_controller(drive, args.bandwidth, args.torque_limit)
                runs.append(
                    run_over_can(
                        args.build,
                        config,
                        controller,
                        profile,
                        channel=args.channel,
                        workdir=Path(tmp),
                    )
                )
    except SixpoleError as exc:
        print(f"backlash demo: {exc}", file=sys.stderr)
        return 1
    (linear, _), (gapped, stats) = runs
    print(
        f"sixpole backlash demo: {args.config}, PI on the load speed (crossover "
        f"{args.bandwidth:g} rad/s), speed step 0 -> {args.setpoint:g} rad/s, "
        f"{len(gapped.t)} steps over CAN ({args.channel}, lockstep)"
    )
    for name, trace in (("without backlash", linear), ("with backlash   ", gapped)):
        tail = tail_of(trace, 1.0, drive.n)
        print(
            f"{name}: last {tail.seconds:g} s load speed peak-to-peak "
            f"{tail.p2p_first_rad_s:.3f} then {tail.p2p_second_rad_s:.3f} rad/s, "
            f"largest error {tail.max_error_rad_s:.3f} rad/s"
        )
    free = np.abs(twist(gapped)) < gaps[0] / 2
    print(f"with backlash: shaft inside the gap on {100 * np.mean(free):.0f} % of the steps")
    capped = stats.get("nonlinear_capped_steps", 0)
    print(f"emulator: {stats.get('steps')} steps, {capped} with more events than a step handles")
    title = (
        f"{args.config.name}: PI speed control of the load over CAN, "
        f"step to {args.setpoint:g} rad/s"
    )
    print(f"plot: {save(plot_limit_cycle(linear, gapped, gaps[0], title), args.out, dpi=80)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
