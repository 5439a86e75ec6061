"""Benchmark of the sixpole kernel against openTorsion, printed as one table.

In this one run: the machine's multiply-add rate (bench_peak.c, portable and -march=native
builds), the C kernel benchmark for n = 1..64 (bench_step.c, both real-number variants,
each zoh chain with the kernel sp_plant_init chooses and with the dense and the banded
kernel forced), the long chains n = 16..1024 (bench_long.c, a library built with
SP_MAX_MASSES 1024: the default build, whose banded step runs at the instruction-set level
sp_plant_init chose from the CPU (SIXPOLE_DISPATCH) and again at the lower levels, forced,
and the -march=native build), and openTorsion's Assembly.dsim (its zero-order-hold state-space
simulation, a Python loop over `Ad @ x + Bd @ u`) on the same chains for the same number of
steps. Prints the table, the ratios, and per target whether it is met; where one is out of
reach, the multiply-adds a step needs against the measured peak say why.
Usage: bench.py BUILD_DIR [--quick]
"""

from __future__ import annotations

import os

# openTorsion's matrix-vector products on one thread, as the C kernel runs: on a shared
# two-core machine BLAS threads only wait for each other (set before numpy loads).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import opentorsion as ot  # noqa: E402

# The sizes bench_step.c runs (the default build, SP_MAX_MASSES 64) and those only the
# long-chain build has.
SIZES = (1, 2, 3, 4, 6, 8, 10, 12, 14, 16, 20, 24, 32, 48, 64)
LONG_SIZES = (128, 256, 512, 1024)
# openTorsion beyond 64 masses: fewer steps (its dsim discretises with a dense O(n^3)
# exponential and steps with O(n^2) products in Python); none beyond 256 (minutes a run).
OT_LONG_STEPS = {128: 1000, 256: 200}
STEP_S = 1e-3
RATIO_TARGET = 100.0
TARGET_N64_NS = 300.0
TARGET_N1024_NS = 10000.0
TARGET_INIT_1024_S = 2.0
TWO_MASS_TARGET_NS = 30.0
FIELD = re.compile(r"(\w+)=(\S+)")
LINE = re.compile(r"(?P<variant>\w+) (?P<method>\w+) n=(?P<n>\d+) states=\d+ .*")


@dataclass(frozen=True)
class KernelFigure:
    step_ns: float
    init_us: float
    macs: float = 0.0
    kernel: str = "dense"


@dataclass(frozen=True)
class LongFigure:
    """One line of bench_long.c: a kernel at n in one build and real type."""

    step_ns: float
    init_ms: float
    band: int
    substeps: int
    bound: float
    isa: str = "baseline"


def chain_parameters(n: int) -> list[tuple[float, float, float, float]]:
    """(I, c, b, d) per mass: the same chain bench_step.c builds."""
    return [(0.012, 0.0, 0.0, 0.002) if i == 0 else (0.030, 850.0, 0.35, 0.01) for i in range(n)]


def fields(line: str) -> dict[str, str]:
    return dict(FIELD.findall(line))


def executable(build: Path, target: str) -> Path:
    exe = build / "bench" / target
    if not exe.is_file():
        raise SystemExit(f"{exe} is missing: build the target {target} (scripts/bench does)")
    return exe


def run_kernel_bench(build: Path, scale: float) -> dict[tuple[str, str, int], KernelFigure]:
    """bench_step.c's figures, keyed (variant, method, n); variant double, float or
    float_ftz (the float kernel with flush-to-zero)."""
    figures: dict[tuple[str, str, int], KernelFigure] = {}
    for target in ("sixpole-bench-lib-sixpole", "sixpole-bench-lib-sixpole_float"):
        exe = executable(build, target)
        out = subprocess.run([str(exe), str(scale)], capture_output=True, text=True, check=True)
        for line in out.stdout.splitlines():
            m = LINE.fullmatch(line.strip())
            if m is None:
                raise SystemExit(f"{exe}: unexpected output line {line!r}")
            f = fields(line)
            key = (m["variant"], m["method"], int(m["n"]))
            figures[key] = KernelFigure(
                float(f["step_ns"]),
                float(f["init_us"]),
                float(f.get("macs", "0")),
                f.get("kernel", "dense"),
            )
    return figures


def run_long_bench(build: Path) -> dict[tuple[str, str, str, int], LongFigure]:
    """bench_long.c's figures, keyed (build, real, kernel, n), for every build of it
    that exists (the -march=native ones only where the compiler has the flag). The
    default build is "portable" (the one a package ships, dispatched or not), its lines
    at a forced lower level "forced-<isa>" (forced-baseline: the SSE2 step)."""
    figures: dict[tuple[str, str, str, int], LongFigure] = {}
    for target in (
        "sixpole-bench-long-portable-0",
        "sixpole-bench-long-portable-1",
        "sixpole-bench-long-native-0",
        "sixpole-bench-long-native-1",
    ):
        exe, lines = run_bench_program(build, target)
        for line in lines:
            words = line.split()
            f = fields(line)
            if len(words) < 4 or "n" not in f or "step_ns" not in f:
                raise SystemExit(f"{exe}: unexpected output line {line!r}")
            isa = f.get("isa", "baseline")
            build_name = {"default": "portable", "forced": f"forced-{isa}"}.get(words[0], words[0])
            figures[(build_name, words[1], words[2], int(f["n"]))] = LongFigure(
                float(f["step_ns"]),
                float(f.get("init_ms", "nan")),
                int(f.get("band", "0")),
                int(f.get("substeps", "1")),
                float(f.get("bound", "0")),
                isa,
            )
    return figures


def run_bench_program(build: Path, target: str) -> tuple[Path, list[str]]:
    """The output lines of benchmark program `target`; none for a -march=native one the
    compiler could not build, an error naming the target for a missing portable one."""
    exe = build / "bench" / target
    if not exe.is_file():
        if "portable" in target:
            raise SystemExit(f"{exe} is missing: build the target {target}")
        return exe, []
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True)
    return exe, out.stdout.splitlines()


def run_peak(build: Path) -> dict[tuple[str, str], float]:
    """The measured multiply-add rate in GMAC/s, keyed (build, real)."""
    peak: dict[tuple[str, str], float] = {}
    for target in ("sixpole-bench-peak-portable", "sixpole-bench-peak-native"):
        _, lines = run_bench_program(build, target)
        for line in lines:
            words = line.split()
            if len(words) == 5 and words[3] == "best":
                peak[(words[1], words[2])] = float(fields(line)["gmac_s"])
            elif len(words) == 6 and words[3:5] == ["fma", "best"]:
                peak[(words[1] + "-fma", words[2])] = float(fields(line)["gmac_s"])
    return peak


def opentorsion_time(n: int, steps: int, reps: int) -> float:
    """Median CPU seconds of one Assembly.dsim call of `steps` steps (its discretisation
    included, as it does it inside dsim). CPU time of the process, not wall time: a
    Python loop of tens of milliseconds is preempted on a shared machine, and the C
    kernel's short repetitions are not."""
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
        t0 = time.process_time()
        assembly.dsim(excitation)
        samples.append(time.process_time() - t0)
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


def cell(value: float | None, width: int, digits: int = 1) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:>{width}.{digits}f}"


@dataclass
class Row:
    """One n of the table: ns per step of each kernel (None: not run at this n)."""

    n: int
    kernel: str
    auto_d: float
    auto_f: float | None
    dense_d: float | None
    banded_d: float | None
    dense_f: float | None
    banded_f: float | None
    native_d: float | None
    init_us: float
    min_macs: float
    base_d: float | None = None
    isa: str = "-"


def short_row(kernel: dict[tuple[str, str, int], KernelFigure], n: int) -> Row:
    def get(variant: str, method: str) -> KernelFigure | None:
        return kernel.get((variant, method, n))

    auto = kernel[("double", "zoh", n)]
    dense, banded = get("double", "zoh_dense"), get("double", "zoh_banded")
    macs = [f.macs for f in (dense, banded) if f is not None and f.macs > 0]
    flt = get("float_ftz", "zoh") or get("float", "zoh")
    fd = get("float_ftz", "zoh_dense") or get("float", "zoh_dense")
    fb = get("float_ftz", "zoh_banded") or get("float", "zoh_banded")
    return Row(
        n,
        auto.kernel,
        auto.step_ns,
        None if flt is None else flt.step_ns,
        None if dense is None else dense.step_ns,
        None if banded is None else banded.step_ns,
        None if fd is None else fd.step_ns,
        None if fb is None else fb.step_ns,
        None,
        auto.init_us,
        min(macs) if macs else auto.macs,
    )


def long_row(long: dict[tuple[str, str, str, int], LongFigure], n: int) -> Row | None:
    def step(build: str, real: str, kern: str) -> float | None:
        f = long.get((build, real, kern, n))
        return None if f is None else f.step_ns

    banded = long.get(("portable", "double", "banded", n))
    if banded is None:
        return None
    dense_d = step("portable", "double", "dense")
    sub = max(banded.substeps, 1)
    band_macs = (4.0 * (2 * banded.band + 1) + 10.0) * n * sub
    nx = 2 * n - 1
    macs = min(band_macs, nx * (nx + n + 1.0))
    fastest = min(x for x in (dense_d, banded.step_ns) if x is not None)
    return Row(
        n,
        "banded" if fastest == banded.step_ns else "dense",
        fastest,
        step("portable", "float", "banded"),
        dense_d,
        banded.step_ns,
        step("portable", "float", "dense"),
        step("portable", "float", "banded"),
        step("native", "double", "banded"),
        banded.init_ms * 1e3,
        macs,
        base_banded(long, n),
        banded.isa,
    )


def base_banded(long: dict[tuple[str, str, str, int], LongFigure], n: int) -> float | None:
    """The default build's banded double step at the baseline level: forced where the
    build chose a higher one, its own where it did not (no dispatch, or an SSE2 CPU)."""
    own = long.get(("portable", "double", "banded", n))
    forced = long.get(("forced-baseline", "double", "banded", n))
    if forced is not None:
        return forced.step_ns
    return None if own is None or own.isa != "baseline" else own.step_ns


def print_isa_table(long: dict[tuple[str, str, str, int], LongFigure]) -> None:
    """The banded step of the default build at its chosen level, at the baseline (forced),
    and the -march=native build's, per n and real type (bench_long.c)."""
    print("banded kernel by instruction set, ns per step (bench_long.c, SP_MAX_MASSES 1024):")
    print(
        f"{'n':>5} {'dbl level':>10} {'dbl':>9} {'dbl base':>9} {'dbl nat':>9} {'x base':>7} "
        f"{'flt level':>10} {'flt':>9} {'flt base':>9} {'flt nat':>9} {'x base':>7}"
    )
    for n in (16, 32, 64, 128, 256, 512, 1024):
        cells = []
        for real in ("double", "float"):
            own = long.get(("portable", real, "banded", n))
            forced = long.get(("forced-baseline", real, "banded", n))
            nat = long.get(("native", real, "banded", n))
            base = forced if forced is not None else own
            ratio = None if own is None or base is None else base.step_ns / own.step_ns
            cells += [
                f"{'-' if own is None else own.isa:>10}",
                cell(None if own is None else own.step_ns, 9),
                cell(None if base is None else base.step_ns, 9),
                cell(None if nat is None else nat.step_ns, 9),
                cell(ratio, 7, 2),
            ]
        if long.get(("portable", "double", "banded", n)) is not None:
            print(f"{n:>5} " + " ".join(cells))
    print("(level: the step sp_plant_init chose in the default build; base: the same build's")
    print(" baseline (SSE2) step, forced; nat: the -march=native build; x base: base / level)")


def print_dense_levels(kernel: dict[tuple[str, str, int], KernelFigure]) -> None:
    """The dense step of chains of 1 to 16 masses at each instruction-set level, forced one
    after the other for each n (bench_step.c's dense_<level> lines; float with
    flush-to-zero where measured)."""
    levels = [lv for lv in ("baseline", "v3", "v4") if ("double", f"dense_{lv}", 1) in kernel]
    if not levels:
        return
    print("dense kernel by instruction set, ns per step (bench_step.c, each level forced):")
    print(
        f"{'n':>5} "
        + " ".join(f"{'dbl ' + lv:>12}" for lv in levels)
        + " "
        + " ".join(f"{'flt ' + lv:>12}" for lv in levels)
    )
    for n in range(1, 17):
        cells = []
        for real in ("double", "float"):
            for lv in levels:
                f = kernel.get(("float_ftz", f"dense_{lv}", n)) if real == "float" else None
                f = f or kernel.get((real, f"dense_{lv}", n))
                cells.append(cell(None if f is None else f.step_ns, 12))
        if ("double", f"dense_{levels[0]}", n) in kernel:
            print(f"{n:>5} " + " ".join(cells))
    print("(the level sp_plant_init takes for a zoh chain of 3 to 16 masses is the CPU's;")
    print(" one and two masses keep the baseline's step)")


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build", type=Path, help="CMake build directory")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    args = parser.parse_args()
    scale = 0.1 if args.quick else 1.0
    steps = 2000 if args.quick else 10000
    reps = 3 if args.quick else 7

    print(f"load average at the start: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} CPUs")
    peak = run_peak(args.build)
    kernel = run_kernel_bench(args.build, scale)
    long = run_long_bench(args.build)
    rows = [short_row(kernel, n) for n in SIZES]
    for r in rows:
        # bench_long's -march=native banded line where it measured this n (from 16 on).
        nat = long.get(("native", "double", "banded", r.n))
        r.native_d = None if nat is None else nat.step_ns
        own = long.get(("portable", "double", "banded", r.n))
        r.isa = "-" if own is None else own.isa
        r.base_d = base_banded(long, r.n)
    rows += [r for r in (long_row(long, n) for n in LONG_SIZES) if r is not None]
    ot_ns: dict[int, float] = {}
    ot_steps: dict[int, int] = {}
    for r in rows:
        count = steps if r.n <= SIZES[-1] else OT_LONG_STEPS.get(r.n, 0) // (5 if args.quick else 1)
        if count > 0:
            ot_ns[r.n] = opentorsion_time(r.n, count, reps if r.n <= SIZES[-1] else 3) / count * 1e9
            ot_steps[r.n] = count

    pd, pf = peak[("portable", "double")], peak[("portable", "float")]
    nd = peak.get(("native", "double"))
    nf = peak.get(("native-fma", "double"))
    print(
        "measured multiply-add rate (independent mul + add chains, and fma chains where the"
        " build has FMA; bench_peak.c, fastest of 41):"
    )
    print(
        f"  portable build: double {pd:.2f} GMAC/s, float {pf:.2f} GMAC/s"
        + (
            f"; -march=native: double {nd:.2f}, float {peak[('native', 'float')]:.2f}"
            if nd is not None
            else ""
        )
        + (
            f"; fused multiply-add (-march=native): double {nf:.2f}, float "
            f"{peak[('native-fma', 'float')]:.2f}"
            if nf is not None
            else ""
        )
    )
    print()
    print(f"sixpole kernel, ns per step (medians), step T = {STEP_S} s; chain: free motor I=0.012")
    print("then loads I=0.030 joined by c=850, b=0.35 (the default example, n masses);")
    print("n <= 64: the default build (bench_step.c); n >= 128: SP_MAX_MASSES 1024 (bench_long.c)")
    print()
    print(
        f"{'n':>5} {'auto':>6} {'dbl':>9} {'flt':>9} {'dense d':>9} {'band d':>9} "
        f"{'dense f':>9} {'band f':>9} {'band nat':>9} {'band base':>9} {'level':>9} "
        f"{'init us':>10} {'GMAC/s':>7} "
        f"{'ot ns':>10} {'x step':>7} {'x total':>8}"
    )
    ratio_step: dict[int, float] = {}
    ratio_total: dict[int, float] = {}
    for r in rows:
        rate = r.min_macs / r.auto_d
        o = ot_ns.get(r.n)
        xs = xt = None
        if o is not None:
            xs = o / r.auto_d
            count = ot_steps[r.n]
            xt = o * count / (r.init_us * 1e3 + count * r.auto_d)
            ratio_step[r.n], ratio_total[r.n] = xs, xt
        print(
            f"{r.n:>5} {r.kernel:>6} {r.auto_d:>9.1f} {cell(r.auto_f, 9)} {cell(r.dense_d, 9)} "
            f"{cell(r.banded_d, 9)} {cell(r.dense_f, 9)} {cell(r.banded_f, 9)} "
            f"{cell(r.native_d, 9)} {cell(r.base_d, 9)} {r.isa:>9} {r.init_us:>10.1f} "
            f"{rate:>7.2f} {cell(o, 10, 0)} "
            f"{cell(xs, 7, 0)} {cell(xt, 8, 0)}"
        )
    print("(auto: the kernel sp_plant_init chooses, whose double time is 'dbl'; flt: float with")
    print(" flush-to-zero; dense/band d/f: each kernel forced, double/float; band nat: banded")
    print(" double with -march=native; band base: the default build's banded double at the")
    print(" baseline level (SSE2), forced; level: the instruction set sp_plant_init chose for")
    print(" the default build's banded step (bench_long.c); init: sp_plant_init of the auto")
    print(" kernel; GMAC/s: the cheaper kernel's multiply-adds per step over the 'dbl' time;")
    print(" ot ns: openTorsion dsim per step, CPU time, one BLAS thread; x step: ot ns / dbl;")
    print(" x total: the dsim")
    print(f" call against sp_plant_init plus as many sp_step calls: {steps} steps up to n = 64,")
    print(
        " "
        + ", ".join(f"{c} at n = {n}" for n, c in ot_steps.items() if n > SIZES[-1])
        + "; openTorsion is not run beyond)"
    )
    print()
    init = long.get(("portable", "double", "banded", 1024))
    print_isa_table(long)
    print()
    print_dense_levels(kernel)
    print()
    print_extras(args, kernel, steps, reps)
    print()
    print("targets (this run):")
    two = kernel[("double", "zoh", 2)].step_ns
    print(
        f"  two-mass step < {TWO_MASS_TARGET_NS:.0f} ns: {two:.1f} ns -> "
        f"{verdict(two < TWO_MASS_TARGET_NS)}"
    )
    short = [n for n in ratio_step if n <= SIZES[-1]]
    for label, ratios in (("per step", ratio_step), ("whole run, init included", ratio_total)):
        missed = [n for n in short if ratios[n] < RATIO_TARGET]
        worst = min(short, key=lambda k: ratios[k])
        print(
            f"  >= {RATIO_TARGET:.0f}x openTorsion at every n = 1..64 ({label}): worst "
            f"{ratios[worst]:.0f}x at n = {worst} -> {verdict(not missed)}"
            + (f" (missed at n = {', '.join(map(str, missed))})" if missed else "")
        )
    for n in short:
        if ratio_step[n] >= RATIO_TARGET:
            continue
        r = next(x for x in rows if x.n == n)
        need_ns = ot_ns[n] / RATIO_TARGET
        bound_ns = r.min_macs / pd
        why = (
            f"n = {n}: 100x needs {need_ns:.1f} ns a step; the cheaper exact kernel needs "
            f"{r.min_macs:.0f} multiply-adds, at least {bound_ns:.1f} ns at the measured "
            f"{pd:.2f} GMAC/s of the portable build"
        )
        if bound_ns > need_ns:
            why += " -> out of reach for the portable build"
            if nd is not None:
                nb = r.min_macs / nd
                why += f"; with -march=native ({nd:.2f} GMAC/s) at least {nb:.1f} ns, " + (
                    "also out of reach" if nb > need_ns else "reachable in principle"
                )
            if nf is not None:
                fb = r.min_macs / nf
                why += f"; fused ({nf:.2f} GMAC/s) at least {fb:.1f} ns, " + (
                    "also out of reach" if fb > need_ns else "reachable in principle"
                )
        else:
            rate = r.min_macs / r.auto_d
            why += f" -> reachable in principle (the kernel runs at {rate:.2f} GMAC/s)"
        print("    " + why)
    # The targets are the default build's (what a package ships), the others beside.
    r64 = next(x for x in rows if x.n == 64)
    n64 = r64.auto_d
    print(
        f"  n = 64 under {TARGET_N64_NS:.0f} ns a step (double): default build {r64.auto_d:.1f} ns"
        + f" ({r64.kernel}, {r64.isa})"
        + ("" if r64.base_d is None else f"; baseline step {r64.base_d:.1f} ns")
        + ("" if r64.native_d is None else f", -march=native {r64.native_d:.1f} ns")
        + f" -> {verdict(n64 < TARGET_N64_NS)}"
    )
    if n64 >= TARGET_N64_NS:
        r = next(x for x in rows if x.n == 64)
        print(
            f"    the banded kernel's {r.min_macs:.0f} multiply-adds take at least "
            f"{r.min_macs / pd:.0f} ns at {pd:.2f} GMAC/s (portable)"
            + (f", {r.min_macs / nd:.0f} ns at {nd:.2f} (native)" if nd is not None else "")
            + f"; it runs at {r.min_macs / r.auto_d:.2f} GMAC/s"
        )
    r1024 = next((x for x in rows if x.n == 1024), None)
    if r1024 is not None:
        best = r1024.auto_d
        print(
            f"  n = 1024 under {TARGET_N1024_NS / 1e3:.0f} us a step: default build "
            f"{r1024.auto_d / 1e3:.1f} us ({r1024.isa})"
            + ("" if r1024.base_d is None else f"; baseline step {r1024.base_d / 1e3:.1f} us")
            + ("" if r1024.native_d is None else f", -march=native {r1024.native_d / 1e3:.1f} us")
            + " (double), float "
            f"{cell(None if r1024.auto_f is None else r1024.auto_f / 1e3, 0)} us -> "
            f"{verdict(best < TARGET_N1024_NS)} (double)"
        )
        print(
            f"    the banded kernel's {r1024.min_macs:.0f} multiply-adds take at least "
            f"{r1024.min_macs / pd / 1e3:.1f} us at {pd:.2f} GMAC/s (portable)"
            + (f", {r1024.min_macs / nd / 1e3:.1f} us at {nd:.2f} (native)" if nd else "")
        )
    if init is not None:
        print(
            f"  discretisation at n = 1024 under {TARGET_INIT_1024_S:.0f} s: "
            f"{init.init_ms / 1e3:.2f} s -> {verdict(init.init_ms / 1e3 < TARGET_INIT_1024_S)}"
        )
    slower = [r.n for r in rows if r.auto_f is not None and r.auto_f > r.auto_d]
    print(
        "  float (flush-to-zero) no slower than double at any n: "
        + verdict(not slower)
        + (f" (slower at n = {', '.join(map(str, slower))})" if slower else "")
    )
    return 0


def print_extras(
    args: argparse.Namespace,
    kernel: dict[tuple[str, str, int], KernelFigure],
    steps: int,
    reps: int,
) -> None:
    """The component scheme, trees, the nonlinear step and the command-line tool."""
    print("component scheme (O(n)) and the zoh kernel on trees (3:1 gear stages), double ns:")
    print(
        "  "
        + ", ".join(
            f"n={n} comp {kernel[('double', 'component', n)].step_ns:.0f} "
            f"tree {kernel[('double', 'tree', n)].step_ns:.0f}"
            for n in (2, 4, 8, 16, 32, 64)
        )
    )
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


if __name__ == "__main__":
    sys.exit(main())
