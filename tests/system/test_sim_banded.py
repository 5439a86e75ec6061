"""Long chains through `sixpole-sim run`: the banded kernel (chosen at init for a chain
of SP_BAND_MIN_MASSES masses or more) against the independent scipy reference
(cont2discrete zoh of the test's own state-space model), on a non-stiff and a stiff chain
(h w_max >> 1), on chains with random parameters over 10^5 steps (a mild and a stiff one),
on branched gear trains (plant-file `parent` and `gear`, tree_reference's scipy model),
and the diagnostic that names the kernel and its bound."""

from __future__ import annotations

import io
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import reference as ref
import tree_reference as tref
from conftest import InputWriter, PlantWriter, chain_masses, mass_mappings

NOTE = re.compile(
    r"note: banded kernel \((\d+) masses each side, (\d+) sub-steps?\), "
    r"truncation bound (\S+) per step"
)


def run_sim(
    sixpole_sim: Path,
    write_plant: PlantWriter,
    write_input: InputWriter,
    chain: ref.Chain,
    columns: dict[str, np.ndarray],
    steps: int,
) -> tuple[int, int, float, np.ndarray]:
    """sixpole-sim's npy run of the chain: band, sub-steps, bound and the outputs."""
    plant = write_plant(chain.step, chain_masses(chain))
    inputs = write_input(columns)
    proc = subprocess.run(
        [
            str(sixpole_sim),
            "run",
            str(plant),
            "--input",
            str(inputs),
            "--steps",
            str(steps),
            "--format",
            "npy",
        ],
        capture_output=True,
        check=True,
    )
    note = NOTE.search(proc.stderr.decode())
    assert note is not None, f"no banded-kernel note in {proc.stderr.decode()!r}"
    got = np.load(io.BytesIO(proc.stdout), allow_pickle=False)
    return int(note[1]), int(note[2]), float(note[3]), got


def uniform_chain(n: int, stiffness: float, step: float) -> ref.Chain:
    first = ref.Mass(inertia=0.012, friction=0.002)
    rest = ref.Mass(inertia=0.030, stiffness=stiffness, damping=0.35, friction=0.01)
    return ref.Chain(step=step, masses=(first,) + (rest,) * (n - 1))


@pytest.mark.parametrize(
    ("stiffness", "steps"),
    (
        (850.0, 20000),  # h w_max ~ 0.3
        (1.0e6, 5000),  # h sqrt(c / I) ~ 5.8: stiff
    ),
)
def test_banded_run_matches_scipy(
    sixpole_sim: Path,
    write_plant: PlantWriter,
    write_input: InputWriter,
    stiffness: float,
    steps: int,
) -> None:
    chain = uniform_chain(48, stiffness, 1e-3)
    rng = np.random.default_rng([12, int(stiffness)])
    columns = ref.random_inputs(rng, chain, steps + 1)
    band, substeps, bound, got = run_sim(
        sixpole_sim, write_plant, write_input, chain, columns, steps
    )
    assert 1 <= band <= 32 and substeps >= 1
    assert bound <= 4 * np.finfo(float).eps, "the band must truncate at rounding level"
    u = ref.input_matrix(chain.n, steps, columns)
    want = ref.simulate(chain, u)
    assert got.shape == want.shape
    err = ref.signal_error(got[:, 1:], want[:, 1:], chain.n)
    # scipy's expm and the dense product round too: about 1e-12 over the run.
    print(f"band {band}, {substeps} sub-steps, bound {bound:.2e}, worst error {np.max(err):.3e}")
    assert float(np.max(err)) < 5e-12, f"worst signal error {np.max(err):.3e}"


def random_chain(rng: np.random.Generator, n: int, step: float, omega_step: float) -> ref.Chain:
    """n masses with inertia, stiffness, damping and friction drawn at random (log-uniform
    over a decade or more each), the stiffnesses then scaled so that the fastest
    shaft's h sqrt(c (1/I_prev + 1/I)) is omega_step."""
    inertia = 10.0 ** rng.uniform(-2.0, -0.5, n)
    stiffness = 10.0 ** rng.uniform(2.0, 4.0, n)
    stiffness[0] = 0.0
    rate = np.array(
        [
            step * np.sqrt(stiffness[i] * (1 / inertia[i - 1] + 1 / inertia[i])) if i else 0.0
            for i in range(n)
        ]
    )
    stiffness *= (omega_step / rate.max()) ** 2
    masses = tuple(
        ref.Mass(
            inertia=float(inertia[i]),
            stiffness=float(stiffness[i]),
            damping=float(10.0 ** rng.uniform(-2.0, 0.0)) if i else 0.0,
            friction=float(10.0 ** rng.uniform(-3.0, -1.5)),
        )
        for i in range(n)
    )
    return ref.Chain(step=step, masses=masses)


def few_inputs(rng: np.random.Generator, chain: ref.Chain, rows: int) -> dict[str, np.ndarray]:
    """Piecewise-constant torques on three random masses, each level held for 50 to 500
    steps (a long run's input file stays small)."""
    columns: dict[str, np.ndarray] = {}
    for i in sorted(rng.choice(np.arange(1, chain.n + 1), size=3, replace=False)):
        holds = rng.integers(50, 500, size=rows // 50 + 1)
        levels = rng.normal(0.0, 10.0 * chain.masses[i - 1].inertia, size=holds.size)
        columns[f"tau_{i}"] = np.repeat(levels, holds)[:rows]
    return columns


@pytest.mark.parametrize(
    ("seed", "n", "omega_step", "tolerance"),
    (
        (3, 56, 0.5, 5e-12),  # h w_max 0.5
        # h w_max 4: stiff (at this length auto keeps the dense product for the chains
        # that need sub-steps; band_test.cpp runs those, forced banded). scipy's own
        # exponential, unbalanced, is the limit here: the dense kernel differs from it
        # by as much (2.9e-11 on this chain), the banded one from the dense by 1.6e-13.
        (4, 56, 4.0, 5e-11),
    ),
)
def test_banded_random_chain_1e5_steps(
    sixpole_sim: Path,
    write_plant: PlantWriter,
    write_input: InputWriter,
    seed: int,
    n: int,
    omega_step: float,
    tolerance: float,
) -> None:
    rng = np.random.default_rng([seed, n])
    chain = random_chain(rng, n, 1e-3, omega_step)
    steps = 100_000
    columns = few_inputs(rng, chain, steps + 1)
    band, substeps, bound, got = run_sim(
        sixpole_sim, write_plant, write_input, chain, columns, steps
    )
    assert 1 <= band <= 32 and substeps == 1
    assert bound <= 4 * np.finfo(float).eps, "the band must truncate at rounding level"
    want = ref.simulate(chain, ref.input_matrix(chain.n, steps, columns))
    assert got.shape == want.shape
    err = ref.signal_error(got[:, 1:], want[:, 1:], chain.n)
    print(f"band {band}, {substeps} sub-steps, bound {bound:.2e}, worst error {np.max(err):.3e}")
    assert float(np.max(err)) < tolerance, f"worst signal error {np.max(err):.3e}"


def random_train(rng: np.random.Generator, n: int, step: float, omega_step: float) -> tref.Tree:
    """A branched gear train: a main line, and off about a third of its masses a branch of
    one or two masses (one branch per main-line mass), numbered as built; half the shafts
    geared (either sign); parameters as random_chain, h w_max about omega_step."""
    parents: list[int | None] = [None]
    main_tip, branch_root, branch_tip, branch_left = 0, 0, 0, 0
    for i in range(1, n):
        if branch_left > 0:
            parents.append(branch_tip)
            branch_tip, branch_left = i, branch_left - 1
        elif main_tip != branch_root and rng.uniform() < 0.35:
            parents.append(main_tip)
            branch_root, branch_tip, branch_left = main_tip, i, int(rng.integers(0, 2))
        else:
            parents.append(main_tip)
            main_tip = i
    inertia = 10.0 ** rng.uniform(-2.0, -0.5, n)
    stiffness = 10.0 ** rng.uniform(2.0, 4.0, n)
    stiffness[0] = 0.0
    gear = np.where(
        rng.uniform(size=n) < 0.5, 10.0 ** rng.uniform(-0.5, 0.6, n) * rng.choice([-1, 1], n), 1.0
    )
    gear[0] = 1.0
    rate = max(
        step * np.sqrt(stiffness[i] * (1 / (gear[i] ** 2 * inertia[p]) + 1 / inertia[i]))
        for i, p in enumerate(parents)
        if p is not None
    )
    stiffness *= (omega_step / rate) ** 2
    masses = tuple(
        tref.TreeMass(
            inertia=float(inertia[i]),
            stiffness=float(stiffness[i]),
            damping=float(10.0 ** rng.uniform(-2.0, 0.0)) if i else 0.0,
            friction=float(10.0 ** rng.uniform(-3.0, -1.5)),
            gear=float(gear[i]),
            parent=parents[i],
        )
        for i in range(n)
    )
    return tref.Tree(step_s=step, masses=masses)


def train_masses(tree: tref.Tree) -> list[dict[str, object]]:
    """The masses of a reference tree as plant-file mappings (parents by name)."""
    return mass_mappings(tree.masses)


@pytest.mark.parametrize(
    ("seed", "real", "steps", "tolerance"),
    (
        (5, "double", 100_000, 5e-12),
        (6, "double", 100_000, 5e-12),
        # float: the coefficients rounded once, float rounding accumulated over the run
        # (as test_sim_float's TOL_FLOAT, over more steps: the modes decay within them).
        (7, "float", 5_000, 1e-4),
    ),
)
def test_banded_gear_train(
    sixpole_sim: Path,
    write_plant: PlantWriter,
    write_input: InputWriter,
    seed: int,
    real: str,
    steps: int,
    tolerance: float,
) -> None:
    """A 48-mass branched gear train is stepped banded (in the kernel's order of its
    masses) and agrees with scipy's exact step of the tree (10^5 steps in double)."""
    rng = np.random.default_rng([seed, 48])
    tree = random_train(rng, 48, 1e-3, 0.5)
    inertias = ref.Chain(
        step=tree.step_s, masses=tuple(ref.Mass(inertia=m.inertia) for m in tree.masses)
    )
    columns = few_inputs(rng, inertias, steps + 1)
    plant = write_plant(tree.step_s, train_masses(tree))
    proc = subprocess.run(
        [
            str(sixpole_sim),
            "run",
            str(plant),
            "--input",
            str(write_input(columns)),
            "--steps",
            str(steps),
            "--format",
            "npy",
            "--real",
            real,
        ],
        capture_output=True,
        check=True,
    )
    note = NOTE.search(proc.stderr.decode())
    assert note is not None, f"no banded-kernel note in {proc.stderr.decode()!r}"
    band, substeps, bound = int(note[1]), int(note[2]), float(note[3])
    assert 1 <= band <= 32 and substeps == 1
    assert bound <= 4 * np.finfo(float).eps, "the band must truncate at rounding level"
    got = np.load(io.BytesIO(proc.stdout), allow_pickle=False)
    want = tree.simulate(ref.input_matrix(tree.n, steps, columns))
    assert got.shape == (steps + 1, 1 + want.shape[1])
    err = ref.signal_error(got[:, 1:], want, tree.n)
    print(f"{real}: band {band}, bound {bound:.2e}, worst error {np.max(err):.3e}")
    assert float(np.max(err)) < tolerance, f"worst signal error {np.max(err):.3e}"
