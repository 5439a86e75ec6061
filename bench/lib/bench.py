"""Benchmark of the sixpole kernel against openTorsion, printed as one table.

Runs the C benchmark (both real-number variants), then simulates the same chains with
openTorsion's Assembly.dsim (its zero-order-hold state-space simulation, a Python loop
over `Ad @ x + Bd @ u`) for the same number of steps, all in this one run, and prints
the medians and the ratios. Usage: bench.py BUILD_DIR [--quick]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import opentorsion as ot

SIZES = (1, 2, 4, 8, 16, 32, 64)
STEP_S = 1e-3
LINE = re.compile(
    r"(?P<variant>\w+) (?P<method>\w+) n=(?P<n>\d+) states=\d+ "
    r"step_ns=(?P<step>[\d.]+) init_us=(?P<init>[\d.]+)"
)


@dataclass(frozen=True)
class KernelFigure:
    step_ns: float
    init_us: float


def chain_parameters(n: int) -> list[tuple[float, float, float, float]]:
    """(I, c, b, d) per mass: the same chain bench_step.c builds."""
    return [(0.012, 0.0, 0.0, 0.002) if i == 0 else (0.030, 850.0, 0.35, 0.01) for i in range(n)]


def run_kernel_bench(build: Path, scale: float) -> dict[tuple[str, str, int], KernelFigure]:
    figures: dict[tuple[str, str, int], KernelFigure] = {}
    for target in ("sixpole-bench-lib-sixpole", "sixpole-bench-lib-sixpole_float"):
        exe = build / "bench" / target
        if not exe.is_file():
            raise SystemExit(f"{exe} is missing: build the target {target}")
        out = subprocess.run([str(exe), str(scale)], capture_output=True, text=True, check=True)
        for line in out.stdout.splitlines():
            m = LINE.fullmatch(line.strip())
            if m is None:
                raise SystemExit(f"{exe}: unexpected output line {line!r}")
            key = (m["variant"], m["method"], int(m["n"]))
            figures[key] = KernelFigure(float(m["step"]), float(m["init"]))
    return figures


def opentorsion_time(n: int, steps: int, reps: int) -> float:
    """Median seconds of one Assembly.dsim call of `steps` steps (its discretisation
    included, as it does it inside dsim)."""
    params = chain_parameters(n)
    # openTorsion needs at least one shaft: a single free mass is a disk on a massless,
    # stiffness-free shaft to a second node of (almost) no inertia.
    shafts = [
        ot.Shaft(i - 1, i, None, None, k=c, I=0.0, c=b)
        for i, (_, c, b, _) in enumerate(params)
        if i > 0
    ]
    disks = [ot.Disk(i, inertia, c=d) for i, (inertia, _, _, d) in enumerate(params)]
    if n == 1:
        shafts = [ot.Shaft(0, 1, None, None, k=1e-9, I=0.0, c=0.0)]
        disks.append(ot.Disk(1, 1e-12, c=0.0))
    assembly = ot.Assembly(shafts, disk_elements=disks)
    dofs = assembly.dofs
    times = np.arange(steps + 1) * STEP_S
    excitation = ot.TransientExcitation(dofs, times)
    excitation.add_transient(0, np.where((np.arange(steps + 1) & 64) != 0, 1.0, -1.0))
    samples = []
    for _ in range(reps):
        t0 = time.perf_counter()
        assembly.dsim(excitation)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def sim_cli_time(build: Path, steps: int, reps: int, fmt: str = "csv") -> float | None:
    """Median seconds of `sixpole-sim run` on the two-mass example for `steps` steps,
    process start, YAML, discretisation and output in `fmt` (csv or npy) included (None
    without the CLI)."""
    sim = build / "bin" / "sixpole-sim"
    if not sim.is_file():
        return None
    plant = (
        f"step: {STEP_S}\nmasses:\n  - inertia: 0.012\n    friction: 0.002\n"
        "  - inertia: 0.030\n    stiffness: 850.0\n    damping: 0.35\n    friction: 0.01\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plant.yaml"
        path.write_text(plant)
        samples = []
        for _ in range(reps):
            t0 = time.perf_counter()
            subprocess.run(
                [str(sim), "run", str(path), "--steps", str(steps), "--format", fmt],
                stdout=subprocess.DEVNULL,
                check=True,
            )
            samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build", type=Path, help="CMake build directory")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    args = parser.parse_args()
    scale = 0.1 if args.quick else 1.0
    steps = 2000 if args.quick else 10000
    reps = 3 if args.quick else 7

    kernel = run_kernel_bench(args.build, scale)
    print(f"sixpole kernel: medians of 9 repetitions; step T = {STEP_S} s; chain: free motor")
    print("I=0.012 then loads I=0.030 joined by c=850, b=0.35 (the default example, n masses)")
    print()
    header = (
        f"{'n':>3} {'zoh dbl ns':>11} {'zoh flt ns':>11} {'comp dbl ns':>12} "
        f"{'comp flt ns':>12} {'init zoh us':>12} {'init comp us':>13} {'tree dbl ns':>12}"
    )
    print(header)
    for n in SIZES:
        zd, zf = kernel[("double", "zoh", n)], kernel[("float", "zoh", n)]
        cd, cf = kernel[("double", "component", n)], kernel[("float", "component", n)]
        td = kernel[("double", "tree", n)]
        print(
            f"{n:>3} {zd.step_ns:>11.1f} {zf.step_ns:>11.1f} {cd.step_ns:>12.1f} "
            f"{cf.step_ns:>12.1f} {zd.init_us:>12.1f} {cd.init_us:>13.1f} {td.step_ns:>12.1f}"
        )
    print("(tree: zoh on the same masses as a binary tree with 3:1 gear stages)")
    print()
    print(f"openTorsion Assembly.dsim, {steps} steps, median of {reps} (baseline, same run)")
    print(
        f"{'n':>3} {'ot ns/step':>11} {'sp ns/step':>11} {'ratio step':>11} "
        f"{'ot total ms':>12} {'sp total ms':>12} {'ratio total':>12}"
    )
    ratios: dict[int, float] = {}
    for n in SIZES:
        ot_s = opentorsion_time(n, steps, reps)
        zd = kernel[("double", "zoh", n)]
        sp_total = zd.init_us * 1e-6 + steps * zd.step_ns * 1e-9
        ot_step_ns = ot_s / steps * 1e9
        ratios[n] = ot_s / sp_total
        print(
            f"{n:>3} {ot_step_ns:>11.1f} {zd.step_ns:>11.1f} {ot_step_ns / zd.step_ns:>11.0f} "
            f"{ot_s * 1e3:>12.2f} {sp_total * 1e3:>12.3f} {ratios[n]:>12.0f}"
        )
    print("(ratio step: per-step time; ratio total: dsim call against sp_plant_init plus the")
    print(" same number of sp_step calls, both including their discretisation)")
    print()
    cli = sim_cli_time(args.build, 10 * steps, reps)
    if cli is not None:
        ot2 = opentorsion_time(2, 10 * steps, reps)
        print(
            f"sixpole-sim run, two masses, {10 * steps} steps with CSV output: "
            f"{cli * 1e3:.1f} ms ({cli / (10 * steps) * 1e9:.0f} ns/step); openTorsion dsim "
            f"without output: {ot2 * 1e3:.1f} ms; ratio {ot2 / cli:.1f}"
        )
        npy = sim_cli_time(args.build, 10 * steps, reps, "npy")
        if npy is not None:
            print(
                f"the same run with --format npy: {npy * 1e3:.1f} ms "
                f"({npy / (10 * steps) * 1e9:.0f} ns/step); {cli / npy:.1f}x faster than CSV"
            )
    two = kernel[("double", "zoh", 2)].step_ns
    print()
    print(
        "backlash and friction (sp_step_nl) on the two-mass plant, gap 0.02 rad and/or "
        "Coulomb 0.05 N m on the load, square-wave torque; median ns per step:"
    )
    for variant in ("double", "float"):
        linear = kernel[(variant, "zoh", 2)].step_ns
        cells = []
        for name in ("nl_backlash", "nl_friction", "nl_both"):
            fig = kernel[(variant, name, 2)]
            cells.append(f"{name[3:]} {fig.step_ns:.0f} ({fig.step_ns / linear:.0f}x)")
        print(f"  {variant}: linear sp_step {linear:.1f}; " + ", ".join(cells))
    print()
    print(f"target: two-mass step < 30 ns: {two:.1f} ns -> {'met' if two < 30 else 'NOT met'}")
    worst = min(ratios.values())
    print(
        f"target: >= 100x openTorsion (total, same chain and step count): worst {worst:.0f}x "
        f"(n={min(ratios, key=lambda k: ratios[k])}) -> {'met' if worst >= 100 else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
