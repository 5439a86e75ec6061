"""The limit on the step's instruction-set level through the front ends
(sp_plant_init_options' isa_limit): `sixpole-sim run --isa`, the Python package's isa=,
`sixpole-emu check --isa` (and run's refusal of a bad value).

- At the baseline, sixpole-sim and the package (two builds of the library's sources) give
  the same bits, on a banded 64-mass chain and gear tree, double and float; at auto too.
- Baseline against the CPU's level (the one auto takes, named in the kernel note): on a
  CPU above the baseline the outputs differ, and only at rounding level over a long run;
  where auto is the baseline itself (a CPU without AVX2, a build without dispatch) they
  are the same bits.
- Every front end names the level it took, and a limit above the CPU's is capped at it.
- A bad value is refused with the option, the value and the allowed values named."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_python_sim import banded_plant_text, random_input, same_bits, sim_npy

import sixpole

LEVELS = ["baseline", "x86-64-v3", "x86-64-v4"]
ALLOWED = "auto, baseline, x86-64-v3 or x86-64-v4"


def cpu_level() -> str:
    """The CPU's level from the kernel's flags (the psABI's x86-64-v3 and v4 sets)."""
    flags: set[str] = set()
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    v3 = {"avx2", "fma", "bmi1", "bmi2"} <= flags
    v4 = v3 and {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"} <= flags
    return "x86-64-v4" if v4 else "x86-64-v3" if v3 else "baseline"


def note_level(stderr: str) -> str:
    found = re.search(
        r"note: banded kernel \(.*, (baseline|native|x86-64-v3|x86-64-v4) code$", stderr.strip()
    )
    assert found, stderr
    return found.group(1)


@pytest.fixture(scope="module")
def sixpole_emu(sixpole_build: Path) -> Path:
    return sixpole_build / "bin" / "sixpole-emu"


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("tree", [False, True], ids=["chain", "tree"])
def test_baseline_is_the_same_bits_in_sim_and_python(
    sixpole_sim: Path, tmp_path: Path, tree: bool, real: str
) -> None:
    path = tmp_path / "banded.yaml"
    path.write_text(banded_plant_text(64, tree))
    plant = sixpole.load(path)
    u, w0 = random_input(np.random.default_rng(7 + tree), plant.n, 3000)
    runs = {}
    for isa in ("baseline", "auto"):
        want, stderr = sim_npy(sixpole_sim, tmp_path, path, u, w0, "--real", real, "--isa", isa)
        discrete = plant.discretise("zoh", real, isa=isa)  # type: ignore[arg-type]
        assert discrete.kernel == "banded"
        assert discrete.isa == note_level(stderr)
        same_bits(discrete.simulate(u, w0).columns(), want)
        runs[isa] = (want, note_level(stderr))
    base, base_level = runs["baseline"]
    auto, auto_level = runs["auto"]
    assert base_level == "baseline"
    assert auto_level in (cpu_level(), "baseline"), (auto_level, cpu_level())
    values = base[:, 1:]
    assert np.max(np.abs(values)) > 0.1, "the run should move the masses"
    differ = int(np.count_nonzero(auto[:, 1:] != values))
    if auto_level == "baseline":
        assert differ == 0
    else:
        # The fused multiply-adds of x86-64-v3 and v4 round differently.
        assert differ > 0
    rel = np.max(np.abs(auto[:, 1:] - values)) / np.max(np.abs(values))
    assert rel <= (1e-14 if real == "double" else 5e-6), rel


def test_a_long_run_at_baseline_stays_at_rounding_from_the_cpus_level(
    sixpole_sim: Path, tmp_path: Path
) -> None:
    """10^5 steps of the 64-mass chain in double: the largest difference of any output
    relative to the largest, where the two levels' roundings accumulate the longest."""
    path = tmp_path / "long.yaml"
    path.write_text(banded_plant_text(64, False))
    steps = 100000
    # Square waves of torque on the first and the last mass (exact in decimal).
    k = np.arange(steps)
    rows = np.column_stack([np.where(k & 64, 1.0, -1.0), np.where(k & 1024, 0.25, -0.5)])
    inp = tmp_path / "u.csv"
    body = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in rows)
    inp.write_text("tau_1,tau_64\n" + body + "\n")
    out = {}
    for isa in ("baseline", "auto"):
        with (tmp_path / f"{isa}.npy").open("wb") as f:
            proc = subprocess.run(
                [
                    str(sixpole_sim),
                    "run",
                    str(path),
                    "--input",
                    str(inp),
                    "--format",
                    "npy",
                    "--isa",
                    isa,
                ],
                stdout=f,
                stderr=subprocess.PIPE,
                text=True,
                check=True,
                timeout=300,
            )
        out[isa] = (np.load(tmp_path / f"{isa}.npy"), note_level(proc.stderr))
    base = out["baseline"][0][:, 1:]
    auto = out["auto"][0][:, 1:]
    assert base.shape == (steps + 1, 3 * 64)
    assert np.max(np.abs(base)) > 0.1, "the run should move the masses"
    rel = np.max(np.abs(auto - base)) / np.max(np.abs(base))
    assert rel <= 1e-14, rel
    assert (np.count_nonzero(auto != base) > 0) == (out["auto"][1] != "baseline")


def test_a_limit_above_the_cpu_is_capped(sixpole_sim: Path, tmp_path: Path) -> None:
    path = tmp_path / "banded.yaml"
    path.write_text(banded_plant_text(32, False))
    _, auto = sim_npy(sixpole_sim, tmp_path, path, np.zeros((5, 32)), np.ones(5))
    top = note_level(auto)
    for isa in LEVELS:
        _, stderr = sim_npy(
            sixpole_sim, tmp_path, path, np.zeros((5, 32)), np.ones(5), "--isa", isa
        )
        # A SIXPOLE_NATIVE build has its own code only, whatever the limit.
        want = top if top == "native" or LEVELS.index(isa) > LEVELS.index(top) else isa
        assert note_level(stderr) == want, (isa, stderr)
        discrete = sixpole.load(path).discretise(isa=isa)  # type: ignore[arg-type]
        assert discrete.isa == want


@pytest.mark.parametrize(("n", "kernel"), [(64, "banded"), (8, "dense")])
def test_sixpole_emu_check_names_the_level(
    sixpole_emu: Path, tmp_path: Path, n: int, kernel: str
) -> None:
    """The level in check's kernel text, for a banded plant and for a short straight chain,
    whose dense step has the levels too."""
    config = tmp_path / "emu.yaml"
    config.write_text(banded_plant_text(n, False))
    top = None
    for isa in ("auto", *LEVELS):
        proc = subprocess.run(
            [str(sixpole_emu), "check", str(config), "--isa", isa],
            capture_output=True,
            text=True,
            check=True,
        )
        found = re.search(kernel + r" kernel \((?:.*, )?(\S+) code\)", proc.stdout)
        assert found, proc.stdout
        if isa == "auto":
            top = found.group(1)
            assert top in (cpu_level(), "baseline")
        else:
            assert top is not None
            want = isa if LEVELS.index(isa) <= LEVELS.index(top) else top
            assert found.group(1) == want, (isa, proc.stdout)


@pytest.mark.parametrize("command", ["sim run", "emu run", "emu check"])
def test_a_bad_level_is_refused_naming_the_option_and_the_values(
    sixpole_sim: Path, sixpole_emu: Path, tmp_path: Path, command: str
) -> None:
    config = tmp_path / "emu.yaml"
    config.write_text(banded_plant_text(16, False))
    tool, sub = command.split()
    exe = sixpole_sim if tool == "sim" else sixpole_emu
    args = [str(exe), sub, str(config), "--isa", "avx512"]
    if tool == "sim":
        args += ["--steps", "3"]
    proc = subprocess.run(args, capture_output=True, text=True, check=False, timeout=60)
    assert proc.returncode == 2, proc
    assert proc.stdout == ""
    assert "--isa" in proc.stderr and "avx512" in proc.stderr and ALLOWED in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.parametrize("bad", ["avx2", "Baseline", "", 0, None])
def test_python_refuses_a_bad_level(tmp_path: Path, bad: object) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(banded_plant_text(16, False))
    plant = sixpole.load(path)
    with pytest.raises(
        ValueError,
        match=r"isa .*: expected one of 'auto', 'baseline', "
        r"'x86-64-v3', 'x86-64-v4'",
    ):
        plant.simulate(np.zeros((2, 16)), isa=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="isa"):
        plant.discretise(isa=bad)  # type: ignore[arg-type]
