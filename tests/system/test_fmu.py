"""sixpole-fmu: FMI 2.0 and 3.0 co-simulation FMUs, checked by third-party importers.

Every FMU here is built by the real tool from a plant file and run by FMPy (its own
loader binds every FMI function of the binary). The reference is `sixpole-sim run` on the
same plant file with the same input: the FMU holds its inputs over a DoStep, as the
simulator holds input row k over step k, so the two agree bit for bit (the tolerance is
zero: np.array_equal). The plants are random (seeded) chains and trees written here, not
the repository's examples.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, free, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import sixpole
from conftest import REPO, plant_yaml

Masses = list[dict[str, object]]


@pytest.fixture(scope="session")
def sixpole_fmu(sixpole_build: Path) -> Path:
    """Path of the sixpole-fmu executable in the build."""
    tool = sixpole_build / "bin" / "sixpole-fmu"
    if not tool.is_file():
        raise FileNotFoundError(
            f"{tool} is missing: build the sixpole-fmu target (it needs libzip-dev and the "
            "FMI headers from fmpy: scripts/setup installs both)"
        )
    return tool


FmuBuilder = Callable[..., Path]


@pytest.fixture
def build_fmu(sixpole_fmu: Path, tmp_path: Path) -> FmuBuilder:
    """build_fmu(plant, fmi, *extra) runs sixpole-fmu and returns the FMU's path."""
    counter = [0]

    def build(plant: Path, fmi: int, *extra: str) -> Path:
        counter[0] += 1
        out = tmp_path / f"{plant.stem}-{counter[0]}-fmi{fmi}.fmu"
        proc = subprocess.run(
            [str(sixpole_fmu), str(plant), "-o", str(out), "--fmi", str(fmi), *extra],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert proc.returncode == 0, f"sixpole-fmu failed: {proc.stderr}"
        return out

    return build


def random_chain(rng: np.random.Generator, n: int) -> Masses:
    """A straight chain: mass 1 free, every further mass on an elastic, damped shaft."""
    masses: Masses = []
    for i in range(n):
        mass: dict[str, object] = {
            "name": f"m{i + 1}",
            "inertia": float(rng.uniform(0.005, 0.1)),
            "friction": float(rng.uniform(0.0, 0.02)),
        }
        if i > 0:
            mass["stiffness"] = float(rng.uniform(200.0, 3000.0))
            mass["damping"] = float(rng.uniform(0.05, 0.8))
        masses.append(mass)
    return masses


def random_tree(rng: np.random.Generator) -> Masses:
    """A motor, a gearbox behind a reduction, and two geared branches off the gearbox."""
    masses = random_chain(rng, 4)
    masses[1]["gear"] = float(rng.uniform(2.0, 6.0))
    masses[2]["gear"] = -float(rng.uniform(1.2, 3.0))
    masses[2]["parent"] = "m2"
    masses[3]["gear"] = float(rng.uniform(0.5, 2.0))
    masses[3]["parent"] = "m2"
    return masses


def write_plant_file(path: Path, step: float, masses: Masses) -> Path:
    path.write_text(plant_yaml(step, masses))
    return path


def sim_reference(
    sixpole_sim: Path,
    plant: Path,
    tmp_path: Path,
    columns: Mapping[str, Sequence[float]],
    angles: bool = False,
    options: Sequence[str] = (),
) -> np.ndarray:
    """`sixpole-sim run --format npy OPTIONS` on plant with per-plant-step input columns."""
    names = list(columns)
    steps = len(columns[names[0]])
    csv = tmp_path / f"{plant.stem}-input.csv"
    rows = zip(*(columns[c] for c in names), strict=True)
    csv.write_text(
        ",".join(names) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows)
    )
    args = [str(sixpole_sim), "run", str(plant), "--input", str(csv), "--format", "npy"]
    if angles:
        args.append("--angles")
    args += options
    out = tmp_path / f"{plant.stem}-sim.npy"
    with out.open("wb") as f:
        subprocess.run(args, stdout=f, check=True, timeout=120)
    data = np.load(out)
    assert data.shape[0] == steps + 1
    return data


def output_names(n: int, angles: bool = False) -> list[str]:
    kinds = ["w", "M", "Mc"] + (["theta"] if angles else [])
    return [f"{k}_{i}" for k in kinds for i in range(1, n + 1)]


def held_inputs(
    rng: np.random.Generator, n: int, intervals: int, k: int, w0: float | None
) -> dict[str, np.ndarray]:
    """Inputs constant over each communication interval of k plant steps, one value per
    plant step (the simulator's rows); w0 a constant when given, else random."""
    cols: dict[str, np.ndarray] = {}
    for i in range(1, n + 1):
        cols[f"tau_{i}"] = np.repeat(rng.uniform(-2.0, 2.0, intervals), k)
    cols["w0"] = (
        np.full(intervals * k, w0)
        if w0 is not None
        else np.repeat(rng.uniform(-5.0, 5.0, intervals), k)
    )
    return cols


def fmpy_signal(cols: Mapping[str, np.ndarray], k: int, h: float) -> np.ndarray:
    """The same inputs as an FMPy input signal: a step at every communication point
    (two rows with the same time), so that FMPy applies exactly the held value there."""
    names = list(cols)
    intervals = len(cols[names[0]]) // k
    times: list[float] = []
    values: list[list[float]] = []
    for j in range(intervals):
        t = j * h
        row = [float(cols[c][j * k]) for c in names]
        if j > 0:
            times.append(t)
            values.append(values[-1])
        times.append(t)
        values.append(row)
    times.append(intervals * h)
    values.append(values[-1])
    dtype = [("time", np.float64)] + [(c, np.float64) for c in names]
    return np.array([(t, *v) for t, v in zip(times, values, strict=True)], dtype=dtype)


PLANT_STEP = 1e-3


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("shape", ["chain", "tree"])
def test_simulate_fmu_reproduces_sixpole_sim(
    fmi: int,
    shape: str,
    build_fmu: FmuBuilder,
    sixpole_sim: Path,
    tmp_path: Path,
) -> None:
    """FMPy's simulate_fmu with inputs, three plant steps per DoStep, against sixpole-sim
    at every communication point, every output (angles included), bit for bit. w0 is a
    constant here: FMPy samples the outputs after a DoStep before it sets the next
    inputs, so M_1's direct term b_1 w0 would carry the previous w0 (the hand-driven test
    below sets w0 freely)."""
    rng = np.random.default_rng(11 if shape == "chain" else 12)
    masses = random_chain(rng, 3) if shape == "chain" else random_tree(rng)
    plant = write_plant_file(tmp_path / f"{shape}.yaml", PLANT_STEP, masses)
    fmu = build_fmu(plant, fmi, "--angles")
    assert validate_fmu(str(fmu)) == []
    n, k, intervals = len(masses), 3, 40
    h = k * PLANT_STEP
    cols = held_inputs(rng, n, intervals, k, w0=0.0 if shape == "tree" else 7.5)
    result = simulate_fmu(
        str(fmu),
        stop_time=intervals * h,
        output_interval=h,
        input=fmpy_signal(cols, k, h),
        output=output_names(n, angles=True),
    )
    ref = sim_reference(sixpole_sim, plant, tmp_path, cols, angles=True)
    assert len(result) == intervals + 1
    np.testing.assert_array_equal(result["time"], np.arange(intervals + 1) * h)
    sampled = ref[::k]
    for column, name in enumerate(output_names(n, angles=True), start=1):
        assert np.array_equal(result[name], sampled[:, column]), name
    assert np.max(np.abs(sampled[:, 1 : n + 1])) > 0.1, "the run should move the masses"


class Slave:
    """An FMU instance driven by hand through FMPy's bindings, with a logger that records
    (status, message). Its own callbacks, kept alive as long as the instance: FMPy's
    simulate_fmu(logger=...) routes FMI 2.0 messages through a process-wide proxy that
    outlives the Python callback."""

    def __init__(self, fmu: Path, fmi: int, unzipdir: Path) -> None:
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmi = fmi
        self.messages: list[tuple[int, str]] = []
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unzipdir)
        cls = FMU2Slave if fmi == 2 else FMU3Slave
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
        )
        if fmi == 2:
            # The runtime sends each message as a format without arguments ('%' doubled).
            def log2(env: object, name: bytes, status: int, cat: bytes, msg: bytes) -> None:
                self.messages.append((status, msg.decode().replace("%%", "%")))

            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(log2)
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(callbacks=self.callbacks)
        else:

            def log3(env: object, status: int, cat: bytes, msg: bytes) -> None:
                self.messages.append((status, msg.decode()))

            self.fmu.instantiate(logMessage=log3)

    def initialise(self, start: Mapping[str, float] | None = None) -> None:
        if self.fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        if start:
            self.set(start)
        self.fmu.exitInitializationMode()

    def set(self, values: Mapping[str, float]) -> None:
        refs = [self.vr[name] for name in values]
        if self.fmi == 2:
            self.fmu.setReal(refs, list(values.values()))
        else:
            self.fmu.setFloat64(refs, list(values.values()))

    def get(self, names: Sequence[str]) -> list[float]:
        refs = [self.vr[name] for name in names]
        values = self.fmu.getReal(refs) if self.fmi == 2 else self.fmu.getFloat64(refs)
        return list(values)

    def free(self) -> None:
        self.fmu.freeInstance()


ERROR = 3  # fmi2Error and fmi3Error


def drive_by_hand(
    fmu: Path,
    fmi: int,
    n: int,
    cols: Mapping[str, np.ndarray],
    k: int,
    h: float,
    start: Mapping[str, float] | None = None,
) -> np.ndarray:
    """The co-simulation call sequence, driven directly: at every communication point set
    the inputs, read every output, then DoStep(h). Rows as sixpole-sim's columns."""
    unzipdir = fmu.parent / (fmu.stem + "-unzipped")
    slave = Slave(fmu, fmi, unzipdir)
    slave.initialise(start)
    inputs = [f"tau_{i}" for i in range(1, n + 1)] + ["w0"]
    rows = []
    intervals = len(cols["w0"]) // k
    for j in range(intervals + 1):
        at = min(j, intervals - 1) * k
        slave.set({name: float(cols[name][at]) for name in inputs})
        rows.append(slave.get(output_names(n)))
        if j < intervals:
            slave.fmu.doStep(currentCommunicationPoint=j * h, communicationStepSize=h)
    slave.fmu.terminate()
    slave.free()
    shutil.rmtree(unzipdir)
    assert not [m for m in slave.messages if m[0] == ERROR], slave.messages
    return np.array(rows)


@pytest.mark.parametrize("fmi", [2, 3])
def test_direct_feedthrough_and_steps_per_dostep(
    fmi: int, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """Inputs (w0 too) change at every communication point; the outputs read after
    setting them carry their direct terms as sixpole-sim's row does. Several plant
    steps per DoStep: 1, 4 and 10."""
    rng = np.random.default_rng(21 + fmi)
    masses = random_chain(rng, 4)
    masses[0]["stiffness"] = 900.0  # shaft 1 tied to w0: M_1 = c phi + b (w0 - w_1)
    masses[0]["damping"] = 0.4
    plant = write_plant_file(tmp_path / "tied.yaml", PLANT_STEP, masses)
    fmu = build_fmu(plant, fmi)
    for k in (1, 4, 10):
        cols = held_inputs(rng, 4, 25, k, w0=None)
        got = drive_by_hand(fmu, fmi, 4, cols, k, k * PLANT_STEP)
        ref = sim_reference(sixpole_sim, plant, tmp_path, cols)[::k, 1:]
        assert got.shape == ref.shape
        assert np.array_equal(got, ref), f"k = {k}: max diff {np.max(np.abs(got - ref))}"


@pytest.mark.parametrize("fmi", [2, 3])
def test_non_multiple_communication_step_is_refused(
    fmi: int, build_fmu: FmuBuilder, tmp_path: Path
) -> None:
    """A communication step of 1.5 plant steps: DoStep returns the error status and the
    logger callback receives the message the README documents; simulate_fmu stops there.
    A whole multiple computed in floating point (0.005 / 0.001 = 5.000000000000001) is
    accepted, and the step may vary between DoSteps."""
    rng = np.random.default_rng(31)
    plant = write_plant_file(tmp_path / "p.yaml", PLANT_STEP, random_chain(rng, 2))
    fmu = build_fmu(plant, fmi)
    slave = Slave(fmu, fmi, tmp_path / "by-hand")
    slave.initialise()
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.005)
    slave.fmu.doStep(currentCommunicationPoint=0.005, communicationStepSize=0.002)
    with pytest.raises(Exception, match="DoStep failed with status 3"):
        slave.fmu.doStep(currentCommunicationPoint=0.007, communicationStepSize=0.0015)
    slave.free()
    expected = "communication step 0.0015 s is not a whole multiple of the plant step 0.001 s"
    assert [m for m in slave.messages if m[0] == ERROR and expected in m[1]], slave.messages

    # A master that sums its steps (t += h) drifts by rounding: still accepted after
    # 20000 steps; a point a tenth of a plant step off is not.
    slave = Slave(fmu, fmi, tmp_path / "summing")
    slave.initialise()
    t = 0.0
    for _ in range(20000):
        slave.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=PLANT_STEP)
        t += PLANT_STEP
    assert t != 20000 * PLANT_STEP, "the sum should have drifted for this check to mean much"
    with pytest.raises(Exception, match="DoStep failed with status 3"):
        slave.fmu.doStep(
            currentCommunicationPoint=t + 0.1 * PLANT_STEP, communicationStepSize=PLANT_STEP
        )
    slave.free()
    assert [m for m in slave.messages if m[0] == ERROR and "is not the FMU's time" in m[1]]

    with pytest.raises(Exception, match="DoStep failed with status 3"):
        simulate_fmu(str(fmu), stop_time=0.03, output_interval=1.5 * PLANT_STEP)
    assert len(simulate_fmu(str(fmu), stop_time=0.03, output_interval=0.005)) == 7


@pytest.mark.parametrize("fmi", [2, 3])
def test_parameters_changed_before_init_rediscretise(
    fmi: int, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """Start values for the step, an inertia, a stiffness, a damping, a friction and a
    gear ratio: the FMU matches sixpole-sim on the plant file with those values, bit for
    bit; a parameter set after initialisation is refused."""
    rng = np.random.default_rng(41)
    masses = random_tree(rng)
    plant = write_plant_file(tmp_path / "before.yaml", PLANT_STEP, masses)
    fmu = build_fmu(plant, fmi)
    changed = [dict(m) for m in masses]
    changed[1]["inertia"] = 0.07
    changed[2]["stiffness"] = 4321.0
    changed[2]["damping"] = 0.05
    changed[3]["friction"] = 0.0125
    changed[3]["gear"] = -2.5
    new_step = 2.5e-4
    changed_plant = write_plant_file(tmp_path / "after.yaml", new_step, changed)
    start = {
        "step": new_step,
        "inertia_2": 0.07,
        "stiffness_3": 4321.0,
        "damping_3": 0.05,
        "friction_4": 0.0125,
        "gear_ratio_4": -2.5,
    }
    k, intervals = 2, 30
    h = k * new_step
    cols = held_inputs(rng, 4, intervals, k, w0=0.0)
    result = simulate_fmu(
        str(fmu),
        stop_time=intervals * h,
        output_interval=h,
        start_values=start,
        input=fmpy_signal(cols, k, h),
        output=output_names(4),
    )
    ref = sim_reference(sixpole_sim, changed_plant, tmp_path, cols)[::k]
    old = sim_reference(sixpole_sim, plant, tmp_path, cols)[::k]
    for column, name in enumerate(output_names(4), start=1):
        assert np.array_equal(result[name], ref[:, column]), name
    assert not np.array_equal(result["w_4"], old[:, 4]), "the parameters should matter"

    slave = Slave(fmu, fmi, tmp_path / "late")
    slave.initialise()
    with pytest.raises(Exception, match="status 3"):
        slave.set({"inertia_2": 0.5})
    slave.free()
    expected = "inertia_2 is a parameter: it may be set only before initialisation ends"
    assert [m for m in slave.messages if m[0] == ERROR and expected in m[1]], slave.messages


@pytest.mark.parametrize("fmi", [2, 3])
def test_invalid_parameter_value_is_refused_naming_it(
    fmi: int, build_fmu: FmuBuilder, tmp_path: Path
) -> None:
    rng = np.random.default_rng(51)
    plant = write_plant_file(tmp_path / "p.yaml", PLANT_STEP, random_chain(rng, 2))
    fmu = build_fmu(plant, fmi)
    slave = Slave(fmu, fmi, tmp_path / "bad-value")
    with pytest.raises(Exception, match="status 3"):
        slave.set({"inertia_2": -1.0})
    slave.free()
    expected = "inertia_2 = -1: inertia must be positive"
    assert [m for m in slave.messages if m[0] == ERROR and expected in m[1]], slave.messages


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmutool_check_reports_nothing(fmi: int, build_fmu: FmuBuilder, tmp_path: Path) -> None:
    """fmu-manipulation-toolbox's checks (generic conformity, then semantics) on an FMU
    with angles and a tree."""
    rng = np.random.default_rng(61)
    plant = write_plant_file(tmp_path / "tree.yaml", PLANT_STEP, random_tree(rng))
    fmu = build_fmu(plant, fmi, "--angles")
    # The console script installed beside the interpreter running the tests (.venv/bin).
    fmutool = Path(sys.executable).parent / "fmutool"
    proc = subprocess.run(
        [str(fmutool), "-input", str(fmu), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert f"This FMU seems to be compliant with FMI-{fmi}.0." in text, text
    assert f"No semantic error against the FMI-{fmi} standard." in text, text
    findings = [line for line in text.splitlines() if not line.startswith("INFO")]
    assert findings == [], text


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_compiles_the_sources(
    fmi: int, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """The FMU's sources alone (its binary removed) build with FMPy's compile step, and
    the binary built from them gives the shipped binary's results, bit for bit."""
    rng = np.random.default_rng(71)
    masses = random_tree(rng)
    plant = write_plant_file(tmp_path / "src.yaml", PLANT_STEP, masses)
    fmu = build_fmu(plant, fmi)
    unzipdir = tmp_path / "source-fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipdir)
    shutil.rmtree(unzipdir / "binaries")
    build_platform_binary(str(unzipdir.resolve()), build_dir=None)
    platform = "linux64" if fmi == 2 else "x86_64-linux"
    identifier = read_model_description(str(fmu)).coSimulation.modelIdentifier
    assert (unzipdir / "binaries" / platform / f"{identifier}.so").is_file()
    k, intervals = 2, 20
    h = k * PLANT_STEP
    cols = held_inputs(rng, 4, intervals, k, w0=0.0)
    kwargs = {
        "stop_time": intervals * h,
        "output_interval": h,
        "input": fmpy_signal(cols, k, h),
        "output": output_names(4),
    }
    compiled = simulate_fmu(str(unzipdir), **kwargs)
    ref = sim_reference(sixpole_sim, plant, tmp_path, cols)[::k]
    for column, name in enumerate(output_names(4), start=1):
        assert np.array_equal(compiled[name], ref[:, column]), name


def test_model_description_variables(build_fmu: FmuBuilder, tmp_path: Path) -> None:
    """The variables the README lists, with the plant file's values as start values;
    FMI 3.0's time and fixedInternalStepSize."""
    masses: Masses = [
        {"name": "motor", "inertia": 0.012, "friction": 0.002},
        {"name": "load <&>", "inertia": 0.03, "stiffness": 850.0, "damping": 0.35, "gear": 3.0},
    ]
    plant = write_plant_file(tmp_path / "two.yaml", 0.002, masses)
    md2 = read_model_description(str(build_fmu(plant, 2)))
    md3 = read_model_description(str(build_fmu(plant, 3, "--angles", "--id", "plant_x")))
    by_name2 = {v.name: v for v in md2.modelVariables}
    assert [v.name for v in md2.modelVariables if v.causality == "input"] == [
        "w0",
        "tau_1",
        "tau_2",
    ]
    assert [v.name for v in md2.modelVariables if v.causality == "output"] == output_names(2)
    assert float(by_name2["stiffness_2"].start) == 850.0
    assert float(by_name2["gear_ratio_1"].start) == 1.0
    assert float(by_name2["gear_ratio_2"].start) == 3.0
    assert float(by_name2["step"].start) == 0.002
    assert all(by_name2[p].variability == "fixed" for p in ("step", "inertia_1", "damping_2"))
    assert "load <&>" in by_name2["tau_2"].description
    assert md2.coSimulation.modelIdentifier == "two"
    assert md3.coSimulation.modelIdentifier == "plant_x"
    assert float(md3.coSimulation.fixedInternalStepSize) == 0.002
    names3 = [v.name for v in md3.modelVariables]
    assert names3[0] == "time" and md3.modelVariables[0].causality == "independent"
    assert [v.name for v in md3.modelVariables if v.causality == "output"] == output_names(
        2, angles=True
    )
    assert md2.guid != md3.instantiationToken


def test_plant_file_errors_and_arguments(sixpole_fmu: Path, tmp_path: Path) -> None:
    """Errors from the C plant-file reader carry file, line and key; bad arguments exit
    2; --help prints the specification."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("step: 0.001\nmasses:\n  - name: a\n    inertia: -0.5\n")
    out = tmp_path / "x.fmu"
    proc = subprocess.run(
        [str(sixpole_fmu), str(bad), "-o", str(out)], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 1
    assert f"{bad}:4: masses[1].inertia: mass 1 ('a')" in proc.stderr, proc.stderr
    assert not out.exists()
    for args in (
        ["--fmi", "4", str(bad), "-o", str(out)],
        [str(bad)],
        ["--id", "9x", str(bad), "-o", str(out)],
    ):
        proc = subprocess.run(
            [str(sixpole_fmu), *args], capture_output=True, text=True, check=False
        )
        assert proc.returncode == 2, (args, proc.stderr)
        assert "sixpole-fmu" in proc.stderr
    helptext = subprocess.run(
        [str(sixpole_fmu), "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "whole multiple" in helptext and "tau_i" in helptext


def test_readme_commands_run_as_written(sixpole_build: Path, tmp_path: Path) -> None:
    """The README section's sixpole-fmu commands, run from a scratch folder with the
    repository's examples: each writes a valid FMU of the FMI version it says."""
    readme = (REPO / "README.md").read_text()
    start = readme.index("## FMI co-simulation FMUs (sixpole-fmu)\n")
    end = readme.index("\n## ", start + 1)
    (block,) = re.findall(r"```sh\n(.*?)```", readme[start:end], flags=re.S)
    (tmp_path / "out").mkdir()
    (tmp_path / "examples").symlink_to(REPO / "examples")
    commands = [line.split("#")[0].split() for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    for argv in commands:
        assert argv[0] == "build/bin/sixpole-fmu"
        subprocess.run(
            [str(sixpole_build / "bin" / "sixpole-fmu"), *argv[1:]],
            cwd=tmp_path,
            check=True,
            timeout=60,
        )
        fmu = tmp_path / argv[argv.index("-o") + 1]
        assert validate_fmu(str(fmu)) == []
        md = read_model_description(str(fmu))
        assert md.fmiVersion == ("3.0" if "--fmi" in argv else "2.0")
        outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        n = len([v for v in md.modelVariables if v.name.startswith("inertia_")])
        assert outputs == output_names(n, angles="--angles" in argv)


@pytest.mark.parametrize(("n", "fmi"), [(1, 3), (64, 2)], ids=["one-mass", "64-masses"])
def test_smallest_and_largest_plants(
    n: int, fmi: int, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """A single free mass, and a chain of the build's largest size (64 masses) with a free
    mass in the middle (a shaft without stiffness or damping): still sixpole-sim's numbers,
    bit for bit, with angles."""
    rng = np.random.default_rng(81 + n)
    masses = random_chain(rng, n)
    if n > 2:
        masses[n // 2].pop("stiffness")
        masses[n // 2].pop("damping")
    plant = write_plant_file(tmp_path / f"n{n}.yaml", PLANT_STEP, masses)
    fmu = build_fmu(plant, fmi, "--angles")
    assert validate_fmu(str(fmu)) == []
    k, intervals = 5, 12
    h = k * PLANT_STEP
    cols = held_inputs(rng, n, intervals, k, w0=0.0)
    names = output_names(n, angles=True)
    result = simulate_fmu(
        str(fmu),
        stop_time=intervals * h,
        output_interval=h,
        input=fmpy_signal(cols, k, h),
        output=names,
    )
    ref = sim_reference(sixpole_sim, plant, tmp_path, cols, angles=True)[::k]
    for column, name in enumerate(names, start=1):
        assert np.array_equal(result[name], ref[:, column]), name


def banded_masses(n: int, tree: bool) -> Masses:
    """A chain that sp_plant_init steps banded (the benchmark's: band 6 at 1 ms), or the
    same masses as a gear train (every third mass a pinion off the main line)."""
    masses: Masses = []
    tip = 1
    for i in range(1, n + 1):
        pinion = tree and i % 3 == 0
        mass: dict[str, object] = {
            "name": f"m{i}",
            "inertia": 0.012 if i == 1 else 0.01 if pinion else 0.03,
            "friction": 0.002 if i == 1 else 0.01,
        }
        if i > 1:
            mass["stiffness"] = 850.0
            mass["damping"] = 0.35
        if tree and i > 1:
            mass["parent"] = f"m{tip}"
            if pinion:
                mass["gear"] = 2.5
        if not pinion:
            tip = i
        masses.append(mass)
    return masses


@pytest.mark.parametrize(("n", "tree"), [(20, False), (40, True), (64, False), (64, True)], ids=str)
def test_banded_plant_is_sixpole_sims_bit_for_bit(
    n: int, tree: bool, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """Chains and gear trees without angles, which the runtime steps with the banded
    kernel at the instruction-set level its own build of the library chose from this CPU
    (sixpole-sim's note says banded): sixpole-sim's numbers, bit for bit. From 20 masses:
    the runtime gives sp_plant_init the banded kernel's room, as sixpole-sim does."""
    k, intervals = 4, 30
    plant = write_plant_file(tmp_path / "banded.yaml", PLANT_STEP, banded_masses(n, tree))
    fmu = build_fmu(plant, 2)
    h = k * PLANT_STEP
    rng = np.random.default_rng(n + tree)
    cols = held_inputs(rng, n, intervals, k, w0=0.0)
    names = output_names(n)
    result = simulate_fmu(
        str(fmu),
        stop_time=intervals * h,
        output_interval=h,
        input=fmpy_signal(cols, k, h),
        output=names,
    )
    ref = sim_reference(sixpole_sim, plant, tmp_path, cols)[::k]
    note = subprocess.run(
        [str(sixpole_sim), "run", str(plant), "--input", str(tmp_path / "banded-input.csv")],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stderr
    assert "note: banded kernel (" in note, note
    for column, name in enumerate(names, start=1):
        assert np.array_equal(result[name], ref[:, column]), name
    assert np.max(np.abs(ref[:, 1 : n + 1])) > 0.1, "the run should move the masses"


@pytest.mark.parametrize("fmi", [2, 3])
def test_isa_baseline_is_sixpole_sims_and_pythons_bits(
    fmi: int, build_fmu: FmuBuilder, sixpole_sim: Path, tmp_path: Path
) -> None:
    """sixpole-fmu --isa baseline: the banded 64-mass chain's outputs are those of
    `sixpole-sim run --isa baseline` and of the package's isa="baseline", bit for bit (three
    builds of the library's sources at one level). The default FMU (auto, the CPU's level)
    differs from it where the CPU is above the baseline, at rounding level only."""
    n, k, intervals = 64, 4, 60
    plant = write_plant_file(tmp_path / "isa.yaml", PLANT_STEP, banded_masses(n, False))
    h = k * PLANT_STEP
    cols = held_inputs(np.random.default_rng(5), n, intervals, k, w0=0.0)
    names = output_names(n)
    runs = {}
    for isa in ("baseline", "auto"):
        fmu = build_fmu(plant, fmi, "--isa", isa)
        result = simulate_fmu(
            str(fmu),
            stop_time=intervals * h,
            output_interval=h,
            input=fmpy_signal(cols, k, h),
            output=names,
        )
        got = np.column_stack([result[name] for name in names])
        ref = sim_reference(sixpole_sim, plant, tmp_path, cols, options=["--isa", isa])[::k, 1:]
        assert np.array_equal(got, ref), isa
        u = np.column_stack([cols[f"tau_{i}"] for i in range(1, n + 1)])
        py = sixpole.load(plant).simulate(u, cols["w0"], isa=isa).columns()[::k, 1:]
        assert np.array_equal(got, py), isa
        runs[isa] = got
    base, auto = runs["baseline"], runs["auto"]
    assert np.max(np.abs(base[:, :n])) > 0.1, "the run should move the masses"
    level = sixpole.load(plant).discretise().isa
    assert (not np.array_equal(base, auto)) == (level != "baseline"), level
    assert np.max(np.abs(auto - base)) <= 1e-14 * np.max(np.abs(base))


def test_isa_option_is_checked(sixpole_fmu: Path, tmp_path: Path) -> None:
    plant = write_plant_file(tmp_path / "p.yaml", PLANT_STEP, banded_masses(2, False))
    proc = subprocess.run(
        [str(sixpole_fmu), str(plant), "-o", str(tmp_path / "p.fmu"), "--isa", "sse4"],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr == (
        "sixpole-fmu: --isa sse4: expected auto, baseline, x86-64-v3 or x86-64-v4\n"
    )
    assert not (tmp_path / "p.fmu").exists()


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_state_rolls_back(fmi: int, build_fmu: FmuBuilder, tmp_path: Path) -> None:
    """An FMU state taken mid-run, restored (directly, and after serialising it), replays
    the same outputs bit for bit; a state from another FMU is refused."""
    rng = np.random.default_rng(91)
    plant = write_plant_file(tmp_path / "s.yaml", PLANT_STEP, random_tree(rng))
    fmu = build_fmu(plant, fmi, "--angles")
    handle = Slave(fmu, fmi, tmp_path / "state")
    handle.initialise()
    slave = handle.fmu
    outputs = output_names(4, angles=True)
    torques = [f"tau_{i}" for i in range(1, 5)]
    h = 2 * PLANT_STEP

    def run(t0: int, steps: int, seed: int) -> np.ndarray:
        inputs = np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 4))
        rows = []
        for j in range(steps):
            handle.set(dict(zip(torques, inputs[j], strict=True)))
            slave.doStep(currentCommunicationPoint=(t0 + j) * h, communicationStepSize=h)
            rows.append(handle.get(outputs))
        return np.array(rows)

    run(0, 15, seed=1)
    # FMPy's FMI 2.0 slave has the FMI 3.0 names as aliases.
    state = slave.getFMUState()
    first = run(15, 20, seed=2)
    serialised = slave.serializeFMUState(state)
    slave.setFMUState(state)
    again = run(15, 20, seed=2)
    assert np.array_equal(first, again)
    run(35, 5, seed=3)
    restored = (
        slave.deSerializeFMUstate(serialised)
        if fmi == 2
        else slave.deserializeFMUState(serialised, state)
    )
    slave.setFMUState(restored if fmi == 2 else state)
    assert np.array_equal(first, run(15, 20, seed=2))
    with pytest.raises(Exception, match="status 3"):
        bad = serialised[:8] + b"\x00" * (len(serialised) - 8)
        slave.deSerializeFMUstate(bad) if fmi == 2 else slave.deserializeFMUState(bad)
    slave.freeFMUState(state)
    handle.free()
    expected = "the serialised state belongs to another FMU"
    assert [m for m in handle.messages if m[0] == ERROR and expected in m[1]], handle.messages


@pytest.mark.parametrize("fmi", [2, 3])
def test_other_variable_types_are_refused_naming_them(
    fmi: int, build_fmu: FmuBuilder, tmp_path: Path
) -> None:
    """Every variable is Real (FMI 2.0) or Float64 (FMI 3.0): the getters and setters of
    the other types answer an empty call with OK and any reference with an error naming
    the type; FMI 2.0 has no time variable (value reference 0) in either direction."""
    rng = np.random.default_rng(97)
    plant = write_plant_file(tmp_path / "t.yaml", PLANT_STEP, random_chain(rng, 2))
    fmu = build_fmu(plant, fmi)
    handle = Slave(fmu, fmi, tmp_path / "types")
    slave = handle.fmu

    def refused(call: Callable[..., object], args: tuple[object, ...], message: str) -> None:
        handle.messages.clear()
        with pytest.raises(Exception, match="status 3"):
            call(*args)
        assert [m for m in handle.messages if m[0] == ERROR and message in m[1]], (
            message,
            handle.messages,
        )

    integers = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
    types: dict[str, object] = (
        {"Integer": 0, "Boolean": False, "String": ""}
        if fmi == 2
        else {**dict.fromkeys(integers, 0), "Float32": 0.0, "Boolean": False, "String": ""}
    )
    for name, value in types.items():
        message = (
            f"no {name} variable has value reference 1 (every variable is Real)"
            if fmi == 2
            else f"this FMU has no {name} variables (every variable is Float64)"
        )
        get, put = getattr(slave, f"get{name}"), getattr(slave, f"set{name}")
        assert list(get([])) == []
        put([], [])
        refused(get, ([1],), message)
        refused(put, ([1], [value]), message)
    if fmi == 2:
        refused(slave.getReal, ([0],), "no variable has value reference 0")
        refused(slave.setReal, ([0], [1.0]), "no variable has value reference 0")
    handle.free()
