"""Long chains through `sixpole-sim run`: the banded kernel (chosen at init for a straight
chain of SP_BAND_MIN_MASSES masses or more) against the independent scipy reference
(cont2discrete zoh of the test's own state-space model), on a non-stiff and a stiff chain
(h w_max >> 1), and the diagnostic that names the kernel and its bound."""

from __future__ import annotations

import io
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import reference as ref
from conftest import InputWriter, PlantWriter, chain_masses

NOTE = re.compile(
    r"note: banded kernel \((\d+) masses each side, (\d+) sub-steps?\), "
    r"truncation bound (\S+) per step"
)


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
    band, substeps, bound = int(note[1]), int(note[2]), float(note[3])
    assert 1 <= band <= 32 and substeps >= 1
    assert bound <= 4 * np.finfo(float).eps, "the band must truncate at rounding level"
    got = np.load(io.BytesIO(proc.stdout), allow_pickle=False)
    u = ref.input_matrix(chain.n, steps, columns)
    want = ref.simulate(chain, u)
    assert got.shape == want.shape
    err = ref.signal_error(got[:, 1:], want[:, 1:], chain.n)
    # scipy's expm and the dense product round too: about 1e-12 over the run.
    print(f"band {band}, {substeps} sub-steps, bound {bound:.2e}, worst error {np.max(err):.3e}")
    assert float(np.max(err)) < 5e-12, f"worst signal error {np.max(err):.3e}"
