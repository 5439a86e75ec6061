"""Shared host fixtures: where the build is, the sixpole-sim binary, plant and input files."""

from __future__ import annotations

import math
import os
import subprocess
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from reference import Chain

REPO = Path(__file__).resolve().parents[2]
DEFAULT_PLANT = REPO / "examples" / "two-mass.yaml"


def library_includes(build: Path) -> list[str]:
    """Compiler flags for the library's headers: the tree's, and the build's generated
    sixpole/config.h."""
    return [f"-I{REPO / 'lib' / 'include'}", f"-I{build / 'lib' / 'include'}"]


def build_c_flags(build: Path) -> list[str]:
    """The C flags the build was configured with (CMAKE_C_FLAGS), so that a program linked
    with its archives is compiled alike: the sanitizer build's archives need the
    sanitizers' runtime."""
    for line in (build / "CMakeCache.txt").read_text().splitlines():
        if line.startswith("CMAKE_C_FLAGS:"):
            return line.split("=", 1)[1].split()
    return []


def plant_part(path: Path) -> str:
    """The text of plant file `path` without its emulator `can:` section."""
    return path.read_text().split("\ncan:\n", 1)[0] + "\n"


@pytest.fixture(scope="session")
def sixpole_build() -> Path:
    """The CMake build directory: $SIXPOLE_BUILD_DIR, or <repo>/build."""
    build = Path(os.environ.get("SIXPOLE_BUILD_DIR", REPO / "build")).resolve()
    if not build.is_dir():
        raise FileNotFoundError(
            f"build directory {build} does not exist: build the project first "
            "(./scripts/test does) or set SIXPOLE_BUILD_DIR"
        )
    return build


@pytest.fixture(scope="session")
def sixpole_sim(sixpole_build: Path) -> Path:
    """Path of the sixpole-sim executable in the build."""
    sim = sixpole_build / "bin" / "sixpole-sim"
    if not sim.is_file():
        raise FileNotFoundError(f"{sim} is missing: build the sixpole-sim target")
    return sim


def yaml_number(value: float | str) -> str:
    """A YAML scalar that reads back as exactly `value` (strings are written as given)."""
    if isinstance(value, str):
        return value
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    return repr(float(value))


def plant_yaml(step: float | str | None, masses: Sequence[Mapping[str, object]]) -> str:
    """Text of a plant file. Values are written as given when they are strings (so a test
    can put any YAML there), as exact numbers otherwise; a `step` of None is left out."""
    lines: list[str] = []
    if step is not None:
        lines.append(f"step: {yaml_number(step)}")
    lines.append("masses:")
    for mass in masses:
        first = True
        for key, value in mass.items():
            lead = "  - " if first else "    "
            text = value if isinstance(value, str) else yaml_number(float(value))  # type: ignore[arg-type]
            lines.append(f"{lead}{key}: {text}")
            first = False
    return "\n".join(lines) + "\n"


PlantWriter = Callable[..., Path]


@pytest.fixture
def write_plant(tmp_path: Path) -> PlantWriter:
    """Writes a plant file and returns its path.

    write_plant(step, masses, name="plant.yaml") with masses a list of mappings
    (inertia, stiffness, damping, friction, name), or write_plant(text=...) for raw YAML.
    """
    counter = [0]

    def write(
        step: float | str | None = None,
        masses: Sequence[Mapping[str, object]] = (),
        name: str | None = None,
        text: str | None = None,
    ) -> Path:
        counter[0] += 1
        path = tmp_path / (name or f"plant{counter[0]}.yaml")
        path.write_text(text if text is not None else plant_yaml(step, masses))
        return path

    return write


InputWriter = Callable[..., Path]


@pytest.fixture
def write_input(tmp_path: Path) -> InputWriter:
    """Writes an input CSV from named columns (tau_i, w0) and returns its path."""
    counter = [0]

    def write(columns: Mapping[str, Sequence[float]], name: str | None = None) -> Path:
        counter[0] += 1
        path = tmp_path / (name or f"input{counter[0]}.csv")
        names = list(columns)
        rows = zip(*(columns[c] for c in names), strict=True)
        body = "\n".join(",".join(repr(float(v)) for v in row) for row in rows)
        path.write_text(",".join(names) + "\n" + body + "\n")
        return path

    return write


SimRunner = Callable[..., "subprocess.CompletedProcess[str]"]


@pytest.fixture
def run_sim(sixpole_sim: Path) -> SimRunner:
    """Runs sixpole-sim with the given arguments and returns the completed process;
    with check=True (the default) a non-zero exit fails the test with its stderr."""

    def run(*args: object, check: bool = True) -> subprocess.CompletedProcess[str]:
        proc = subprocess.run(
            [str(sixpole_sim), *map(str, args)],
            check=False,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if check and proc.returncode != 0:
            raise AssertionError(
                f"sixpole-sim {' '.join(map(str, args))} exited {proc.returncode}: {proc.stderr}"
            )
        return proc

    return run


def sim_header(n: int) -> str:
    return ",".join(
        ["t"]
        + [f"w_{i}" for i in range(1, n + 1)]
        + [f"M_{i}" for i in range(1, n + 1)]
        + [f"Mc_{i}" for i in range(1, n + 1)]
    )


RunParser = Callable[[str, int], np.ndarray]


@pytest.fixture
def parse_run() -> RunParser:
    """Parses `sixpole-sim run` output for an n-mass plant, checking the header; returns
    an array of rows x (1 + 3n): t, w_1..w_n, M_1..M_n, Mc_1..Mc_n."""
    return parse_run_output


def parse_run_output(stdout: str, n: int) -> np.ndarray:
    lines = stdout.splitlines()
    assert lines, "sixpole-sim run printed nothing"
    assert lines[0] == sim_header(n), f"unexpected header {lines[0]!r}"
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data.ndim == 2 and data.shape[1] == 1 + 3 * n, f"rows of wrong width: {data.shape}"
    return data


def mass_mappings(masses: Sequence[Any]) -> list[dict[str, object]]:
    """Reference masses (a chain's, or a tree's with gear and 0-based parent) as plant-file
    mappings: named m1, m2, ..., zeros, no gear and the previous mass as parent left out."""
    out: list[dict[str, object]] = []
    for i, m in enumerate(masses, start=1):
        mass: dict[str, object] = {"name": f"m{i}", "inertia": m.inertia}
        for key, value in (
            ("stiffness", m.stiffness),
            ("damping", m.damping),
            ("friction", m.friction),
        ):
            if value != 0.0:
                mass[key] = value
        gear = getattr(m, "gear", 1.0)
        if gear != 1.0:
            mass["gear"] = gear
        parent = getattr(m, "parent", None)
        if parent is not None:
            mass["parent"] = f"m{parent + 1}"
        out.append(mass)
    return out


def chain_masses(chain: Chain) -> list[dict[str, object]]:
    """The masses of a reference chain as plant-file mappings (zeros left out)."""
    return mass_mappings(chain.masses)


ChainRunner = Callable[..., np.ndarray]


@pytest.fixture
def run_chain(
    write_plant: PlantWriter,
    write_input: InputWriter,
    run_sim: SimRunner,
    parse_run: RunParser,
) -> ChainRunner:
    """Runs `sixpole-sim run` on a reference chain and returns the parsed output.

    run_chain(chain, steps, columns=None, method="zoh", real="double"): columns maps
    tau_i / w0 to input rows (row k held over [kT, (k+1)T)); without columns the run has
    zero input.
    """

    def run(
        chain: Chain,
        steps: int,
        columns: Mapping[str, Sequence[float]] | None = None,
        method: str = "zoh",
        real: str = "double",
    ) -> np.ndarray:
        plant = write_plant(chain.step, chain_masses(chain))
        args: list[object] = ["run", plant, "--steps", steps, "--method", method]
        args += ["--real", real]
        if columns:
            args += ["--input", write_input(columns)]
        proc = run_sim(*args)
        out = parse_run(proc.stdout, chain.n)
        assert out.shape[0] == steps + 1, f"{out.shape[0]} rows for {steps} steps"
        return out

    return run
