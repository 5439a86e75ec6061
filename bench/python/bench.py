"""Benchmark of the Python package sixpole: simulate() per step beside the C kernel it
wraps, scipy's dlsim and openTorsion's dsim on the same chains, all in this one run.

The chains are bench/lib's (a free motor I = 0.012 and loads I = 0.030 joined by
c = 850, b = 0.35; n masses, step 1 ms, a square-wave motor torque). The C kernel's figure
is the median that bench/lib/bench_step.c prints for the same chain (sp_step in a C loop);
sixpole.simulate runs the same kernel from Python on a (steps, n) input array, its
discretisation done before the clock starts. scipy.signal.dlsim is given the same Ad,
Bd, C, D (from sixpole); openTorsion's dsim discretises inside its call, as bench/lib
times it. Medians of the repetitions. Usage: bench.py BUILD_DIR [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.signal

import sixpole

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))
from bench import SIZES, STEP_S, chain_parameters, opentorsion_time, run_kernel_bench


def plant_of(n: int) -> sixpole.Plant:
    return sixpole.Plant(
        [sixpole.Mass(i, c, b, d) for i, c, b, d in chain_parameters(n)], step_s=STEP_S
    )


def square_wave(n: int, steps: int) -> np.ndarray:
    u = np.zeros((steps, n))
    u[:, 0] = np.where((np.arange(steps) & 64) != 0, 1.0, -1.0)
    return u


def median_s(reps: int, run: Callable[..., object], *args: object, **kwargs: object) -> float:
    """Median seconds of run(*args, **kwargs) over `reps` calls."""
    samples = []
    for _ in range(reps):
        t0 = time.perf_counter()
        run(*args, **kwargs)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build", type=Path, help="CMake build directory (bench/lib's programs)")
    parser.add_argument("--quick", action="store_true", help="fewer steps and repetitions")
    args = parser.parse_args()
    # Many repetitions: the median shrugs off other work on a shared machine.
    reps = 3 if args.quick else 15
    kernel = run_kernel_bench(args.build, 0.1 if args.quick else 1.0)
    print("sixpole.simulate against the C kernel, scipy dlsim and openTorsion dsim; medians of")
    print(f"{reps} repetitions, step {STEP_S} s, bench/lib's chains of n masses (ns per step)")
    print()
    print(
        f"{'n':>3} {'C kernel':>9} {'simulate':>9} {'ratio':>6} {'float C':>8} {'float py':>9} "
        f"{'ratio':>6} {'dlsim':>9} {'x':>6} {'openTorsion':>12} {'x':>6}"
    )
    worst = 0.0
    for n in SIZES:
        plant = plant_of(n)
        # Long enough that the call's fixed cost (array checks) is noise, short enough that
        # the output arrays stay in the cache: a run of 10^6 steps spends more on the
        # page faults of its fresh output array than in the kernel (printed below).
        steps = 5000 if args.quick else 20000
        u = square_wave(n, steps)
        per_step = {}
        for real in ("double", "float"):
            plant.simulate(u[:10], real=real)  # type: ignore[arg-type]
            per_step[real] = median_s(reps, plant.simulate, u, real=real) / steps
        c_double = kernel[("double", "zoh", n)].step_ns * 1e-9
        c_float = kernel[("float_ftz", "zoh", n)].step_ns * 1e-9
        d = plant.discretise()
        system = (d.ad, d.bd, d.c, d.d, STEP_S)
        inputs = np.column_stack([u, np.zeros(steps)])
        dlsim = median_s(reps, scipy.signal.dlsim, system, inputs) / steps
        ot_steps = min(steps, 2000 if args.quick else 10000)
        ot = opentorsion_time(n, ot_steps, reps) / ot_steps
        ratio = per_step["double"] / c_double
        ratio_f = per_step["float"] / c_float
        worst = max(worst, ratio, ratio_f)
        print(
            f"{n:>3} {c_double * 1e9:>9.1f} {per_step['double'] * 1e9:>9.1f} {ratio:>6.2f} "
            f"{c_float * 1e9:>8.1f} {per_step['float'] * 1e9:>9.1f} {ratio_f:>6.2f} "
            f"{dlsim * 1e9:>9.0f} {dlsim / per_step['double']:>6.0f} {ot * 1e9:>12.0f} "
            f"{ot / per_step['double']:>6.0f}"
        )
    print()
    print("(ratio: simulate / C kernel; float C is the kernel with flush-to-zero, as simulate")
    print(" runs it; x: how many times simulate is faster than dlsim and openTorsion)")
    long_steps = 200_000 if args.quick else 1_000_000
    plant = plant_of(2)
    u = square_wave(2, long_steps)
    long_run = median_s(reps, plant.simulate, u) / long_steps
    alloc = median_s(reps, np.ones, (long_steps + 1, 6)) / long_steps
    print(
        f"two masses, one run of {long_steps} steps: {long_run * 1e9:.1f} ns/step, of which "
        f"{alloc * 1e9:.1f} ns are numpy's own cost of a fresh array of the output's size (np.ones)"
    )
    print(
        f"target: simulate within 2x of the C kernel per step: worst {worst:.2f}x -> "
        f"{'met' if worst <= 2.0 else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
