"""The Python package sixpole against sixpole-sim: the same plant file and the same input
give the same numbers, bit for bit, for every method, both real types, with and without
angles, on chains, geared chains and trees (the shipped examples and random ones); runs
continue across calls and step() equals simulate(); the GIL is released in a run."""

from __future__ import annotations

import re
import subprocess
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import reference as ref
import sixpole
from conftest import REPO

EXAMPLES = ["two-mass.yaml", "gearbox-tree.yaml", "eight-mass.yaml", "inverter.yaml"]
TREES = {"gearbox-tree.yaml"}


def random_plant_text(rng: np.random.Generator, n: int, tree: bool) -> str:
    """A random plant file: one of reference.py's kinds of chain, and for `tree` random
    gears and parents (each parent an earlier mass)."""
    kind = ref.KINDS[int(rng.integers(len(ref.KINDS)))]
    chain = ref.random_chain(rng, n, kind)
    lines = [f"step: {chain.step!r}", "masses:"]
    for i, m in enumerate(chain.masses, start=1):
        lines += [f"  - name: m{i}", f"    inertia: {m.inertia!r}"]
        lines += [f"    stiffness: {m.stiffness!r}", f"    damping: {m.damping!r}"]
        lines += [f"    friction: {m.friction!r}"]
        if tree and i > 1:
            if rng.random() < 0.6:
                gear = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-0.7, 0.7))
                lines.append(f"    gear: {gear!r}")
            if rng.random() < 0.5:
                lines.append(f"    parent: m{int(rng.integers(1, i))}")
    return "\n".join(lines) + "\n"


def random_input(rng: np.random.Generator, n: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Piecewise-constant torques on every mass and a speed source, with a few values
    that are subnormal in float."""
    hold = int(rng.integers(1, 12))
    u = np.repeat(rng.normal(0.0, 0.5, size=(steps // hold + 1, n)), hold, axis=0)[:steps]
    w0 = np.repeat(rng.normal(0.0, 3.0, size=steps // hold + 1), hold)[:steps]
    # Torques below float's normal range, which the float kernel flushes to zero.
    u[::37, -1] = 1e-40
    return u, w0


def sim_npy(
    sim: Path, tmp: Path, plant: Path, u: np.ndarray, w0: np.ndarray, *options: str
) -> tuple[np.ndarray, str]:
    """`sixpole-sim run PLANT --input U --format npy OPTIONS...`: the output, loaded, and
    what it printed on stderr."""
    n = u.shape[1]
    inp = tmp / "u.csv"
    header = ",".join([f"tau_{i}" for i in range(1, n + 1)] + ["w0"])
    # repr() round-trips every double through sixpole-sim's strtod.
    body = "\n".join(",".join(repr(float(v)) for v in row) for row in np.column_stack([u, w0]))
    inp.write_text(header + "\n" + body + "\n")
    out = tmp / "out.npy"
    with out.open("wb") as f:
        proc = subprocess.run(
            [str(sim), "run", str(plant), "--input", str(inp), "--format", "npy", *options],
            stdout=f,
            stderr=subprocess.PIPE,
            text=True,
            check=True,
            timeout=300,
        )
    return np.load(out), proc.stderr


def simulate(
    plant: sixpole.Plant, u: np.ndarray, w0: np.ndarray, method: str, real: str, stderr: str
) -> sixpole.Run:
    """plant.simulate(u, w0, method, real), checking that it warns exactly when
    sixpole-sim did (an unstable component-wise scheme, a pole moved by float)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = plant.simulate(u, w0, method=method, real=real)  # type: ignore[arg-type]
    warned = [w for w in caught if issubclass(w.category, sixpole.StabilityWarning)]
    assert bool(warned) == ("warning:" in stderr), (stderr, [str(w.message) for w in caught])
    for w in warned:
        # The same diagnosis; the advice names the option as each front end spells it.
        assert str(w.message).split("; ")[0] in stderr
    return run


def same_bits(got: np.ndarray, want: np.ndarray) -> None:
    assert got.shape == want.shape, (got.shape, want.shape)
    assert got.dtype == want.dtype == np.float64
    if got.tobytes() != want.tobytes():
        bad = np.argwhere(got.view(np.int64) != want.view(np.int64))
        r, c = bad[0]
        raise AssertionError(
            f"{len(bad)} values differ; first at row {r} column {c}: {got[r, c]!r} in Python, "
            f"{want[r, c]!r} from sixpole-sim"
        )


def methods(tree: bool) -> list[str]:
    # The component-wise scheme is defined for straight chains only.
    return ["zoh", "tustin"] if tree else ["zoh", "tustin", "component"]


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("example", EXAMPLES)
def test_examples_bit_for_bit(sixpole_sim: Path, tmp_path: Path, example: str, real: str) -> None:
    """Every shipped plant (emulator configurations with their can: sections included),
    every method, with and without angles."""
    path = REPO / "examples" / example
    rng = np.random.default_rng(11)
    for angles in (False, True):
        plant = sixpole.load(path, angles=angles)
        u, w0 = random_input(rng, plant.n, 300)
        for method in methods(example in TREES):
            options = ["--method", method, "--real", real] + (["--angles"] if angles else [])
            want, stderr = sim_npy(sixpole_sim, tmp_path, path, u, w0, *options)
            got = simulate(plant, u, w0, method, real, stderr)
            same_bits(got.columns(), want)


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("tree", [False, True], ids=["chain", "tree"])
def test_random_plants_bit_for_bit(
    sixpole_sim: Path, tmp_path: Path, tree: bool, real: str
) -> None:
    """Random plants of every kind in reference.py (stiff, lightly damped, tied, free,
    frictionless, dampers, mixed), as chains and as geared trees, files written here."""
    rng = np.random.default_rng(2026 + tree)
    for case in range(6):
        n = int(rng.integers(1, 13))
        path = tmp_path / f"plant{case}.yaml"
        path.write_text(random_plant_text(rng, n, tree))
        plant = sixpole.load(path, angles=bool(case % 2))
        u, w0 = random_input(rng, n, 200)
        for method in methods(tree):
            options = ["--method", method, "--real", real]
            options += ["--angles"] if plant.angles else []
            want, stderr = sim_npy(sixpole_sim, tmp_path, path, u, w0, *options)
            got = simulate(plant, u, w0, method, real, stderr)
            same_bits(got.columns(), want)


def banded_plant_text(n: int, tree: bool) -> str:
    """A chain that sp_plant_init steps banded (the benchmark's: band 6 at 1 ms), or the
    same masses as a gear train (every third mass a pinion off the main line)."""
    lines = ["step: 0.001", "masses:"]
    tip = 1
    for i in range(1, n + 1):
        pinion = tree and i % 3 == 0
        inertia = 0.012 if i == 1 else 0.01 if pinion else 0.03
        lines += [f"  - name: m{i}", f"    inertia: {inertia}"]
        if i > 1:
            lines += ["    stiffness: 850.0", "    damping: 0.35"]
        lines.append(f"    friction: {0.002 if i == 1 else 0.01}")
        if tree and i > 1:
            lines.append(f"    parent: m{tip}")
            if pinion:
                lines.append("    gear: 2.5")
        if not pinion:
            tip = i
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("tree", [False, True], ids=["chain", "tree"])
def test_banded_plants_bit_for_bit(
    sixpole_sim: Path, tmp_path: Path, tree: bool, real: str
) -> None:
    """A 64-mass chain and gear tree, stepped by the banded kernel at the instruction-set
    level sp_plant_init chose from this CPU (sixpole-sim's note names it): the package,
    built separately from the same sources, chooses the same and gives the same bits."""
    path = tmp_path / "banded.yaml"
    path.write_text(banded_plant_text(64, tree))
    plant = sixpole.load(path)
    u, w0 = random_input(np.random.default_rng(64 + tree), plant.n, 500)
    want, stderr = sim_npy(sixpole_sim, tmp_path, path, u, w0, "--real", real)
    assert "note: banded kernel (" in stderr, stderr
    assert re.search(r", (baseline|native|x86-64-v3|x86-64-v4) code$", stderr.strip()), stderr
    got = simulate(plant, u, w0, "zoh", real, stderr)
    same_bits(got.columns(), want)
    assert np.max(np.abs(want[:, 1 : plant.n + 1])) > 0.1, "the run should move the masses"


@pytest.mark.parametrize("real", ["double", "float"])
def test_banded_lengths_bit_for_bit(sixpole_sim: Path, tmp_path: Path, real: str) -> None:
    """Chains of 14 to 40 masses and trees of 14 and 30, where sixpole-sim's room lets
    sp_plant_init choose the banded kernel (the zoh method's; a straight chain of up to 16
    masses stays dense where its dense step is dispatched): the package gives its plants
    the same room, so it steps them with the same kernel, to the same bits. (With the dense
    kernel's room alone, as before, it stepped them dense below about 40 masses.)"""
    rng = np.random.default_rng(1993)
    for case, (n, tree) in enumerate(
        [(14, False), (14, True), (24, False), (32, False), (40, False), (30, True)]
    ):
        path = tmp_path / f"long{case}.yaml"
        path.write_text(random_plant_text(rng, n, tree))
        plant = sixpole.load(path)
        u, w0 = random_input(rng, n, 200)
        want, stderr = sim_npy(
            sixpole_sim, tmp_path, path, u, w0, "--method", "zoh", "--real", real
        )
        got = simulate(plant, u, w0, "zoh", real, stderr)
        same_bits(got.columns(), want)


def test_zero_input_run_is_sixpole_sims_steps_run(sixpole_sim: Path, tmp_path: Path) -> None:
    """--steps N without an input file: N + 1 rows of zero input, as simulate(zeros)."""
    path = REPO / "examples" / "two-mass.yaml"
    out = tmp_path / "zero.npy"
    with out.open("wb") as f:
        subprocess.run(
            [str(sixpole_sim), "run", str(path), "--steps", "7", "--format", "npy"],
            stdout=f,
            check=True,
        )
    same_bits(sixpole.load(path).simulate(np.zeros((7, 2))).columns(), np.load(out))


@pytest.mark.parametrize("real", ["double", "float"])
def test_a_run_continues_across_calls_and_step_is_simulate(real: str) -> None:
    """Two halves of a run equal the whole run (the state carries over, the split row
    is not doubled), and stepping one input at a time gives the same rows, bit for bit."""
    plant = sixpole.load(REPO / "examples" / "gearbox-tree.yaml", angles=True)
    rng = np.random.default_rng(5)
    u, w0 = random_input(rng, plant.n, 400)
    whole = plant.simulate(u, w0, real=real)  # type: ignore[arg-type]
    d = plant.discretise(real=real)  # type: ignore[arg-type]
    first = d.simulate(u[:150], w0[:150])
    second = d.simulate(u[150:], w0[150:])
    assert d.k == 400
    joined = np.vstack([first.columns()[:150], second.columns()])
    same_bits(joined, whole.columns())
    d.reset()
    rows = []
    for k in range(400):
        s = d.step(u[k], w0[k])
        assert s.t == whole.t[k]
        assert s.theta is not None
        rows.append(np.concatenate([[s.t], s.w, s.M, s.Mc, s.theta]))
    same_bits(np.array(rows), whole.columns()[:400])
    turns, fraction = d.angle(1)
    assert 2 * np.pi * (turns + fraction) == pytest.approx(float(whole.theta[-1, 0]), rel=1e-6)  # type: ignore[index]


def test_the_gil_is_released_during_a_run() -> None:
    """Another Python thread runs while simulate() is in the C loop about as much as while
    this thread sleeps; holding the GIL, the loop would stop it for the whole call."""
    masses = [sixpole.Mass(0.012)] + [sixpole.Mass(0.03, 850.0, 0.35, 0.01)] * 63
    plant = sixpole.Plant(masses, 1e-3)
    u = np.zeros((15000, plant.n))  # about 0.1 s of the 64-mass kernel, 30 MB out
    u[:, 0] = 1.0
    plant.simulate(u[:10])
    ticks = [0]
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ticks[0] += 1

    def rate(call: Callable[[], object]) -> float:
        before, t0 = ticks[0], time.perf_counter()
        call()
        return (ticks[0] - before) / (time.perf_counter() - t0)

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        free = rate(lambda: time.sleep(0.1))
        during = rate(lambda: plant.simulate(u))
    finally:
        stop.set()
        thread.join()
    assert during > 0.2 * free, (during, free)


def test_an_emulator_configuration_and_a_step_in_exponent_form_are_plant_files(
    tmp_path: Path,
) -> None:
    """issue 11: `step: 1e-3` was refused by sixpole_hil's own reader and accepted by the
    C tools; both now read the file with the C reader. The can: section is accepted."""
    from sixpole_hil.plant import read_plant

    text = (REPO / "examples" / "two-mass.yaml").read_text().replace("step: 0.001", "step: 1e-3")
    assert "step: 1e-3" in text and "\ncan:\n" in text
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    for plant in (sixpole.load(path), read_plant(path)):
        assert plant.step_s == 1e-3 and plant.n == 2
    assert sixpole.read_section(path, "can")["output_every"] == "1"
    # The HIL package's plant carries the emulator's settings, typed as sixpole-emu reads them.
    can = read_plant(path).can
    assert can["interface"] == "vcan0" and can["output_every"] == 1 and can["base_id"] == 0x100
    assert can["send_shaft"] is True and can["speed_factor"] == 1.0e-4
