"""`sixpole-sim run --format npy`: the same numbers as the CSV output, read by numpy."""

from __future__ import annotations

import io
import subprocess
from pathlib import Path

import numpy as np
import pytest

import reference as ref
from conftest import InputWriter, PlantWriter, chain_masses, parse_run_output


def run_both(
    sixpole_sim: Path, plant: Path, inputs: Path, real: str, *extra: str
) -> tuple[np.ndarray, str]:
    base = [str(sixpole_sim), "run", str(plant), "--input", str(inputs), "--real", real, *extra]
    npy = subprocess.run([*base, "--format", "npy"], capture_output=True, check=True).stdout
    csv = subprocess.run(base, capture_output=True, check=True, text=True).stdout
    return np.load(io.BytesIO(npy), allow_pickle=False), csv


@pytest.mark.parametrize("real", ("double", "float"))
@pytest.mark.parametrize("angles", (False, True))
def test_npy_holds_the_csv_values(
    sixpole_sim: Path,
    write_plant: PlantWriter,
    write_input: InputWriter,
    real: str,
    angles: bool,
) -> None:
    rng = np.random.default_rng([7, angles, real == "float"])
    chain = ref.random_chain(rng, 5, "mixed")
    steps = 300
    plant = write_plant(chain.step, chain_masses(chain))
    inputs = write_input(ref.random_inputs(rng, chain, steps))
    got, csv = run_both(sixpole_sim, plant, inputs, real, *(["--angles"] if angles else []))
    lines = csv.splitlines()
    want = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert got.dtype == np.dtype("<f8")
    assert got.shape == want.shape == (steps + 1, 1 + (4 if angles else 3) * chain.n)
    if not angles:
        np.testing.assert_array_equal(want, parse_run_output(csv, chain.n))
    if real == "double":
        # %.17g round-trips a double: the CSV text and the binary file hold one value.
        np.testing.assert_array_equal(got, want)
    else:
        # The float kernel's values are floats; CSV prints 9 digits, which round-trip a
        # float (not the double the .npy file stores exactly).
        np.testing.assert_array_equal(got[:, 0], want[:, 0])
        np.testing.assert_array_equal(got[:, 1:], got[:, 1:].astype(np.float32))
        np.testing.assert_array_equal(got[:, 1:].astype(np.float32), want[:, 1:].astype(np.float32))
    assert np.any(got[:, 1:] != 0.0), "the run has inputs, so the outputs must move"


def test_npy_header_is_aligned(sixpole_sim: Path, write_plant: PlantWriter) -> None:
    """numpy.lib.format version 1.0: magic, version, header length, a header padded to a
    multiple of 64 bytes ending in a newline, then rows x columns float64 values."""
    plant = write_plant(1e-3, [{"inertia": 0.1}, {"inertia": 0.2, "stiffness": 100.0}])
    raw = subprocess.run(
        [str(sixpole_sim), "run", str(plant), "--steps", "9", "--format", "npy"],
        capture_output=True,
        check=True,
    ).stdout
    assert raw[:8] == b"\x93NUMPY\x01\x00"
    header_len = int.from_bytes(raw[8:10], "little")
    assert (10 + header_len) % 64 == 0
    assert raw[10 + header_len - 1 : 10 + header_len] == b"\n"
    with io.BytesIO(raw) as f:
        version = np.lib.format.read_magic(f)
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
    assert version == (1, 0) and shape == (10, 7) and not fortran and dtype == np.dtype("<f8")
    assert len(raw) == 10 + header_len + 10 * 7 * 8


def test_bad_format_is_refused(sixpole_sim: Path, write_plant: PlantWriter) -> None:
    plant = write_plant(1e-3, [{"inertia": 0.1}])
    proc = subprocess.run(
        [str(sixpole_sim), "run", str(plant), "--steps", "3", "--format", "hdf5"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "--format hdf5: expected csv or npy" in proc.stderr
    assert proc.stdout == ""
