"""Plots (matplotlib, Agg backend): closed-loop traces, `sixpole-sim run` output,
`candump -L` logs decoded through the emulator's DBC, and a component's transient
functions and frequency response as 3x3 grids.

    python -m sixpole_hil.plot sim run.csv -o run.png
    python -m sixpole_hil.plot candump emu.log --config examples/two-mass.yaml -o log.png
    python -m sixpole_hil.plot transient h.csv -o h.png
    python -m sixpole_hil.plot freq w.csv -o bode.png
    python -m sixpole_hil.plot trace demo.csv -o demo.png
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from cantools.database.can import Database
from matplotlib.figure import Figure

from sixpole_hil.dbc import Layout, dbc_from_string, is_output_message, load_dbc
from sixpole_hil.errors import DataFileError, SixpoleError
from sixpole_hil.loop import Trace

# Axis words for units a reader knows; any other unit of the DBC is drawn as "value (unit)".
_QUANTITY = {"rad/s": "speed", "N m": "moment", "rad": "angle"}

INPUTS = ("w_{i-1}", "M_{i,i+1}", "M_i")
OUTPUTS = ("w_i", "M_{i-1,i}", "M_{ic}")


def read_columns(path: str | Path) -> dict[str, np.ndarray]:
    """A CSV with a header row, as {column name: values}. Raises DataFileError naming
    the file and line of the first row that is not numeric."""
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    if len(rows) < 2:
        raise DataFileError(f"{path}: no data rows")
    header = [h.strip() for h in rows[0]]
    data = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            data.append([float(x) for x in row])
        except ValueError:
            raise DataFileError(f"{path}:{line}: not a number in {row!r}") from None
        if len(row) != len(header):
            raise DataFileError(f"{path}:{line}: {len(row)} columns, header has {len(header)}")
    arr = np.array(data)
    return {name: arr[:, i] for i, name in enumerate(header)}


def _numbered(cols: dict[str, np.ndarray], prefix: str) -> list[tuple[int, np.ndarray]]:
    pat = re.compile(rf"^{re.escape(prefix)}_(\d+)$")
    found = [(int(m.group(1)), v) for k, v in cols.items() if (m := pat.match(k))]
    return sorted(found, key=lambda x: x[0])


def _speeds_and_moments(
    t: np.ndarray,
    speeds: list[tuple[int, np.ndarray]],
    moments: list[tuple[str, np.ndarray]],
    title: str,
) -> Figure:
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6), constrained_layout=True)
    for i, w in speeds:
        ax1.plot(t, w, label=f"$\\omega_{i}$")
    ax1.set_ylabel("speed (rad/s)")
    ax1.legend(loc="best")
    ax1.grid(True, alpha=0.3)
    for label, m in moments:
        ax2.plot(t, m, label=label, lw=1.0)
    ax2.set_ylabel("moment (N m)")
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="best")
    ax2.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def plot_sim(path: str | Path) -> Figure:
    """`sixpole-sim run` output: t, w_1..w_n, M_1..M_n, Mc_1..Mc_n."""
    cols = read_columns(path)
    moments = [(f"$M_{i}$ (shaft {i})", v) for i, v in _numbered(cols, "M") if np.any(v)]
    moments += [(f"$M_{{c{i}}}$ (elastic)", v) for i, v in _numbered(cols, "Mc") if np.any(v)]
    return _speeds_and_moments(cols["t"], _numbered(cols, "w"), moments, f"sixpole-sim: {path}")


def plot_candump(log_path: str | Path, dbc: Database) -> Figure:
    """A `candump -L` log (e.g. sixpole-emu --log) decoded through the emulator's DBC:
    every output signal of the DBC against the log's time stamps, one panel per unit
    (in the order the DBC first names them), NaN outputs as gaps."""
    import can

    layout = Layout.from_dbc(dbc)
    by_id = {m.frame_id: m for m in dbc.messages if is_output_message(m)}
    series: dict[str, list[tuple[float, float]]] = {}
    t0 = None
    try:
        frames = list(can.LogReader(str(log_path)))
    except (ValueError, IndexError) as exc:
        raise DataFileError(f"{log_path}: not a candump -L log: {exc}") from exc
    for frame in frames:
        msg = by_id.get(frame.arbitration_id)
        if msg is None or frame.is_extended_id != msg.is_extended_frame:
            continue
        t0 = frame.timestamp if t0 is None else t0
        for name, value in layout.decode(msg, bytes(frame.data)).items():
            series.setdefault(name, []).append((frame.timestamp - t0, float(value)))
    if not series:
        raise DataFileError(f"{log_path}: no output (OUT_*) frames of this DBC in the log")

    units = list(dict.fromkeys(layout.unit(k) for k in layout.kinds))
    panels: dict[str, list[tuple[str, np.ndarray, np.ndarray]]] = {u: [] for u in units}
    for kind in layout.kinds:
        for sig in layout.signals(kind):
            if sig.name in series:
                arr = np.array(series[sig.name])
                panels[sig.unit].append((sig.name, arr[:, 0], arr[:, 1]))
    panels = {u: lines for u, lines in panels.items() if lines}
    fig, axes = plt.subplots(
        len(panels),
        1,
        sharex=True,
        figsize=(9, 3 * len(panels)),
        constrained_layout=True,
        squeeze=False,
    )
    for ax, (unit, lines) in zip(axes[:, 0], panels.items(), strict=True):
        # A free first mass sends ELASTIC_1 = 0 throughout: leave such lines out, unless
        # the whole panel is at rest.
        moving = [line for line in lines if np.any(np.nan_to_num(line[2]))] or lines
        for name, t, v in moving:
            ax.plot(t, v, label=name, lw=1.0)
        ax.set_ylabel(f"{_QUANTITY.get(unit, 'value')} ({unit})" if unit else "value")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1, 0].set_xlabel("time since the first output frame (s)")
    fig.suptitle(f"CAN log {log_path}")
    return fig


def plot_transient(path: str | Path) -> Figure:
    """`sixpole-sim transient` output (t, f_11..f_33) as a 3x3 grid: rows are the outputs
    (w_i, M_{i-1,i}, M_ic), columns the inputs (w_{i-1}, M_{i,i+1}, M_i)."""
    cols = read_columns(path)
    t = cols["t"]
    fig, axes = plt.subplots(3, 3, sharex=True, figsize=(11, 8), constrained_layout=True)
    for r in range(3):
        for c in range(3):
            ax = axes[r, c]
            ax.plot(t, cols[f"f_{r + 1}{c + 1}"], lw=1.0)
            ax.set_title(f"${OUTPUTS[r]}$ from ${INPUTS[c]}$", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
        axes[r, 0].set_ylabel(f"$f_{{{r + 1}j}}$")
    for c in range(3):
        axes[2, c].set_xlabel("time (s)")
    fig.suptitle(f"transient functions: {path}")
    return fig


def plot_freq(path: str | Path) -> Figure:
    """`sixpole-sim freq` output (f, mag_11, phase_11, ...): for each of the nine
    elements the magnitude (dB, log frequency) with the phase on a second axis."""
    cols = read_columns(path)
    f = cols["f"]
    fig, axes = plt.subplots(3, 3, sharex=True, figsize=(12, 8), constrained_layout=True)
    for r in range(3):
        for c in range(3):
            ax = axes[r, c]
            mag = np.abs(cols[f"mag_{r + 1}{c + 1}"])
            with np.errstate(divide="ignore"):
                db = 20 * np.log10(mag)
            ax.semilogx(f, db, lw=1.2, color="C0")
            ax.set_title(f"${OUTPUTS[r]}$ / ${INPUTS[c]}$", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ph = cols.get(f"phase_{r + 1}{c + 1}")
            if ph is not None:
                ax2 = ax.twinx()
                ax2.semilogx(f, ph, lw=0.8, color="C1", ls="--")
                ax2.tick_params(axis="y", colors="C1", labelsize=7)
            ax.tick_params(axis="y", colors="C0", labelsize=7)
        axes[r, 0].set_ylabel("magnitude (dB)")
    for c in range(3):
        axes[2, c].set_xlabel("frequency (Hz)")
    fig.suptitle(f"frequency response (solid: magnitude in dB, dashed: phase in degrees): {path}")
    return fig


def plot_trace(
    trace: Trace,
    title: str = "closed loop over CAN",
    offline: Trace | None = None,
    resonance_hz: float | None = None,
) -> Figure:
    """A closed-loop run: speeds with the setpoint, torques, and the shaft moment."""
    fig, axes = plt.subplots(
        3,
        1,
        sharex=True,
        figsize=(10, 8),
        constrained_layout=True,
        gridspec_kw={"height_ratios": [3, 2, 2]},
    )
    t = trace.t
    ax = axes[0]
    ax.plot(t, trace.setpoint, "k--", lw=1.0, label="setpoint")
    for i in range(trace.speeds.shape[1]):
        ax.plot(t, trace.speeds[:, i], lw=1.3, label=f"$\\omega_{i + 1}$ over CAN")
    if offline is not None:
        ax.plot(
            offline.t,
            offline.speeds[:, 0],
            ":",
            color="C3",
            lw=1.5,
            label="$\\omega_1$ offline prediction",
        )
    ax.set_ylabel("speed (rad/s)")
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[1]
    ax.plot(t, trace.torque, lw=1.0, label="motor torque command $\\tau_1$")
    ax.plot(t, trace.load, lw=1.0, label="load torque $\\tau_2$ (negative: braking)")
    ax.set_ylabel("torque (N m)")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    n = trace.elastic.shape[1]
    plotted = 0
    for i in range(n):
        if np.any(np.nan_to_num(trace.elastic[:, i])):
            ax.plot(t, trace.elastic[:, i], lw=0.9, label=f"elastic moment $M_{{c{i + 1}}}$")
            plotted += 1
    ax.set_ylabel("shaft moment (N m)")
    ax.set_xlabel("time (s)")
    note = None if resonance_hz is None else f"rings at {resonance_hz:.1f} Hz at the torque limit"
    if plotted:
        ax.legend(loc="upper right", fontsize=8, title=note, title_fontsize=8)
    else:
        # A drive profile (ODrive) reports no shaft moments: say so instead of a blank axis.
        ax.text(
            0.5,
            0.5,
            "no shaft moments in this trace",
            ha="center",
            va="center",
            transform=ax.transAxes,
            fontsize=9,
        )
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def save(fig: Figure, out: str | Path, dpi: int = 110) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sixpole_hil.plot",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="what", required=True)
    for name, helptext in (
        ("sim", "sixpole-sim run CSV"),
        ("transient", "sixpole-sim transient CSV"),
        ("freq", "sixpole-sim freq CSV"),
        ("trace", "closed-loop trace CSV"),
    ):
        s = sub.add_parser(name, help=helptext)
        s.add_argument("csv", type=Path)
        s.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    s = sub.add_parser("candump", help="candump -L log decoded through the emulator's DBC")
    s.add_argument("log", type=Path)
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--dbc", type=Path, help="DBC file")
    g.add_argument("--config", type=Path, help="plant file (runs sixpole-emu dbc CONFIG)")
    s.add_argument("--emu", type=Path, help="sixpole-emu executable for --config")
    s.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    args = p.parse_args(argv)
    try:
        if args.what == "sim":
            fig = plot_sim(args.csv)
        elif args.what == "transient":
            fig = plot_transient(args.csv)
        elif args.what == "freq":
            fig = plot_freq(args.csv)
        elif args.what == "trace":
            fig = plot_trace(Trace.read_csv(args.csv), title=f"closed loop: {args.csv}")
        else:
            dbc = (
                dbc_from_string(args.dbc.read_text(), str(args.dbc))
                if args.dbc
                else load_dbc(args.config, args.emu)
            )
            fig = plot_candump(args.log, dbc)
        print(save(fig, args.out))
    except (SixpoleError, OSError, KeyError) as exc:
        what = f"missing column {exc}" if isinstance(exc, KeyError) else str(exc)
        print(f"sixpole_hil.plot: {what}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
