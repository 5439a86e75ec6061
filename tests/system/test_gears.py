"""Gear stages and branched trees (plant-file keys `gear` and `parent`) through
`sixpole-sim run`, against three references that share no code with the library:

- openTorsion, which builds the same drive train from `Disk`, `Shaft` and `Gear` elements
  and eliminates each rigid mesh from its mass, damping and stiffness matrices (T^T X T);
  its reduced second-order model is stepped here exactly under the zero-order hold (scipy's
  matrix exponential), because its own `dsim` loses digits to a pseudo-inverse;
- the closed-form reflection of a geared chain onto an ungeared one (J / R^2, c / R^2,
  b / R^2, d / R^2, torques / R, with R the product of the ratios up to the mass);
- the independent scipy model of trees (tree_reference.py) of the plant as the package
  sixpole reads it (and sixpole_hil, through it).
Bad values are refused with the file, line, key and mass, by sixpole-sim and by the
packages with the same message.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import opentorsion as ot
import pytest
import scipy.linalg

from conftest import build_c_flags, library_includes
from sixpole_hil.errors import PlantFileError
from sixpole_hil.plant import read_plant
from tree_reference import Tree

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

PlantWriter = Callable[..., Path]
InputWriter = Callable[..., Path]
SimRunner = Callable[..., Any]
RunParser = Callable[[str, int], np.ndarray]

Spec = list[dict[str, Any]]


def log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(10 ** rng.uniform(np.log10(lo), np.log10(hi)))


def random_tree(rng: np.random.Generator, n: int, branch: bool, step: float) -> Spec:
    """A free drive train of n masses: mass 1 a motor, every other mass on an elastic,
    damped shaft driven through a gear (ratio of either sign, or none) by an earlier mass
    (any earlier one when `branch`, else the previous one). Modes stay below w T = 1."""
    spec: Spec = [{"name": "m1", "inertia": log_uniform(rng, 1e-3, 0.1)}]
    if rng.uniform() < 0.5:
        spec[0]["friction"] = log_uniform(rng, 1e-4, 1e-2)
    for i in range(1, n):
        inertia = log_uniform(rng, 1e-3, 0.1)
        omega = log_uniform(rng, 0.05, 1.0) / step
        mass: dict[str, Any] = {
            "name": f"m{i + 1}",
            "inertia": inertia,
            "stiffness": omega**2 * inertia,
            "damping": 2 * log_uniform(rng, 1e-3, 0.2) * omega * inertia,
        }
        if rng.uniform() < 0.5:
            mass["friction"] = log_uniform(rng, 1e-4, 1e-2)
        if rng.uniform() < 0.8:
            mass["gear"] = log_uniform(rng, 0.2, 8.0) * (1 if rng.uniform() < 0.5 else -1)
        parent = int(rng.integers(0, i)) if branch else i - 1
        if (branch and parent != i - 1) or rng.uniform() < 0.2:
            mass["parent"] = f"m{parent + 1}"
        spec.append(mass)
    return spec


def parent_index(spec: Spec, i: int) -> int:
    """0-based index of the mass driving shaft i (i >= 1)."""
    name = spec[i].get("parent")
    return i - 1 if name is None else [m["name"] for m in spec].index(name)


def plant_text(step: float, spec: Spec) -> str:
    lines = [f"step: {step!r}", "masses:"]
    for mass in spec:
        for k, (key, value) in enumerate(mass.items()):
            text = value if isinstance(value, str) else repr(float(value))
            lines.append(f"{'  - ' if k == 0 else '    '}{key}: {text}")
    return "\n".join(lines) + "\n"


@pytest.fixture
def simulate(
    write_plant: PlantWriter, write_input: InputWriter, run_sim: SimRunner, parse_run: RunParser
) -> Callable[..., np.ndarray]:
    """sixpole-sim run on a spec with input columns; rows [t, w, M, Mc]."""

    def run(
        step: float, spec: Spec, columns: Mapping[str, Sequence[float]], method: str = "zoh"
    ) -> np.ndarray:
        plant = write_plant(text=plant_text(step, spec))
        steps = len(next(iter(columns.values()))) - 1
        proc = run_sim(
            "run", plant, "--steps", steps, "--method", method, "--input", write_input(columns)
        )
        return parse_run(proc.stdout, len(spec))

    return run


def opentorsion_reference(
    step: float, spec: Spec, torques: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speeds, shaft moments and their elastic parts (rows: samples) of the drive train
    built in openTorsion, under a zero-order hold on the torques (one row per step)."""
    n = len(spec)
    # Node numbers: a geared shaft's driving end just before its mass, so every shaft
    # runs from a lower node to a higher one (openTorsion's torque matrices expect it).
    mass_node = [0] * n
    drive_node = [-1] * n
    node = 0
    for i, m in enumerate(spec):
        if i > 0 and "gear" in m:
            drive_node[i] = node
            node += 1
        mass_node[i] = node
        node += 1
    disks = [
        ot.Disk(mass_node[i], m["inertia"], c=m.get("friction", 0.0)) for i, m in enumerate(spec)
    ]
    shafts = []
    gears = []
    for i in range(1, n):
        m = spec[i]
        p = mass_node[parent_index(spec, i)]
        if "gear" in m:
            # R_p theta_p + R_c theta_c = 0 with R_p = 1, R_c = -r: theta_c = theta_p / r.
            wheel = ot.Gear(p, 0.0, 1.0)
            pinion = ot.Gear(drive_node[i], 0.0, -m["gear"], parent=wheel)
            gears += [wheel, pinion]
        else:
            drive_node[i] = p
        shafts.append(
            ot.Shaft(
                drive_node[i], mass_node[i], None, None, k=m["stiffness"], I=0.0, c=m["damping"]
            )
        )
    assembly = ot.Assembly(shafts, disk_elements=disks, gear_elements=gears or None)
    mm, cc, kk = assembly.M, assembly.C, assembly.K
    t_map = assembly.T(assembly.E()) if gears else np.eye(node)
    dofs = mm.shape[0]
    m_inv = np.linalg.inv(mm)
    a = np.block([[np.zeros((dofs, dofs)), np.eye(dofs)], [-m_inv @ kk, -m_inv @ cc]])
    # Torques act on the mass nodes of the full coordinates.
    select = np.zeros((node, n))
    select[mass_node, range(n)] = 1.0
    b = np.vstack([np.zeros((dofs, n)), m_inv @ t_map.T @ select])
    aug = np.zeros((2 * dofs + n, 2 * dofs + n))
    aug[: 2 * dofs, : 2 * dofs] = a * step
    aug[: 2 * dofs, 2 * dofs :] = b * step
    ex = scipy.linalg.expm(aug)
    ad, bd = ex[: 2 * dofs, : 2 * dofs], ex[: 2 * dofs, 2 * dofs :]
    z = np.zeros(2 * dofs)
    rows = torques.shape[0]
    speeds = np.zeros((rows, n))
    moments = np.zeros((rows, n))
    elastic = np.zeros((rows, n))
    for k in range(rows):
        theta, omega = t_map @ z[:dofs], t_map @ z[dofs:]
        speeds[k] = omega[mass_node]
        for i in range(1, n):
            d, e = drive_node[i], mass_node[i]
            elastic[k, i] = spec[i]["stiffness"] * (theta[d] - theta[e])
            moments[k, i] = elastic[k, i] + spec[i]["damping"] * (omega[d] - omega[e])
        z = ad @ z + bd @ torques[k]
    return speeds, moments, elastic


def normwise(got: np.ndarray, want: np.ndarray) -> float:
    """Largest column error relative to that column's peak (columns all zero: absolute)."""
    worst = 0.0
    for j in range(want.shape[1]):
        scale = max(float(np.max(np.abs(want[:, j]))), 1e-300)
        worst = max(worst, float(np.max(np.abs(got[:, j] - want[:, j]))) / scale)
    return worst


def random_torques(rng: np.random.Generator, spec: Spec, rows: int) -> np.ndarray:
    """Piecewise-constant torques on every mass, scaled to its inertia."""
    tau = np.zeros((rows, len(spec)))
    for k in range(0, rows, 40):
        tau[k : k + 40] = rng.normal(0.0, 1.0, len(spec)) * [10 * m["inertia"] for m in spec]
    return tau


@pytest.mark.parametrize(("seed", "branch"), [(s, b) for s in range(5) for b in (False, True)])
def test_agrees_with_opentorsion(
    simulate: Callable[..., np.ndarray], seed: int, branch: bool
) -> None:
    """Geared chains and trees built from openTorsion's Gear elements: the same speeds,
    shaft moments and elastic moments to 1e-9 of each signal's peak."""
    rng = np.random.default_rng([seed, 91, int(branch)])
    step = 1e-3
    spec = random_tree(rng, int(rng.integers(3, 9)), branch, step)
    rows = 400
    tau = random_torques(rng, spec, rows)
    columns = {f"tau_{i + 1}": tau[:, i] for i in range(len(spec))}
    y = simulate(step, spec, columns)
    n = len(spec)
    speeds, moments, elastic = opentorsion_reference(step, spec, tau)
    assert normwise(y[:, 1 : 1 + n], speeds) < 1e-9
    # Shaft 1 of a free motor carries nothing in either model.
    assert np.all(y[:, 1 + n] == 0.0)
    assert normwise(y[:, 2 + n : 1 + 2 * n], moments[:, 1:]) < 1e-9
    assert normwise(y[:, 2 + 2 * n : 1 + 3 * n], elastic[:, 1:]) < 1e-9


def reflected(spec: Spec) -> tuple[Spec, np.ndarray]:
    """The ungeared chain equal to a geared one, seen from the speed source's side, and
    each mass's cumulative ratio R_i (w_i = w_i' / R_i, M_i = R_i M_i', tau_i' = tau_i /
    R_i)."""
    out: Spec = []
    ratio = np.ones(len(spec))
    total = 1.0
    for i, m in enumerate(spec):
        total *= m.get("gear", 1.0)
        ratio[i] = total
        r2 = total**2
        mass = {"name": m["name"], "inertia": m["inertia"] / r2}
        for key in ("stiffness", "damping", "friction"):
            if key in m:
                mass[key] = m[key] / r2
        out.append(mass)
    return out, ratio


@pytest.mark.parametrize("method", ["zoh", "tustin", "component"])
def test_geared_chain_equals_reflected(simulate: Callable[..., np.ndarray], method: str) -> None:
    """A bench chain tied to the speed source w_0 through a gear on mass 1 and more gears
    along it is the ungeared chain with every mass, shaft and torque reflected onto the
    source's side, for every method (the component scheme included: its held signals
    reflect with it)."""
    step = 1e-3
    spec: Spec = [
        {"name": "bench", "inertia": 0.012, "stiffness": 3000.0, "damping": 0.5, "gear": 2.5},
        {"name": "motor", "inertia": 0.02, "stiffness": 900.0, "damping": 0.2, "gear": -4.0},
        {"name": "stage", "inertia": 0.3, "stiffness": 5000.0, "damping": 1.5, "friction": 0.1},
        {"name": "drum", "inertia": 2.0, "stiffness": 9.0e4, "damping": 8.0, "gear": 0.5},
    ]
    rng = np.random.default_rng(5)
    rows = 600
    tau = random_torques(rng, spec, rows)
    w0 = np.where(np.arange(rows) < 300, 20.0, -5.0)
    y = simulate(step, spec, {"w0": w0, **{f"tau_{i + 1}": tau[:, i] for i in range(4)}}, method)
    flat, ratio = reflected(spec)
    flat_tau = tau / ratio
    want = simulate(
        step, flat, {"w0": w0, **{f"tau_{i + 1}": flat_tau[:, i] for i in range(4)}}, method
    )
    n = 4
    assert normwise(y[:, 1 : 1 + n], want[:, 1 : 1 + n] / ratio) < 1e-12
    assert normwise(y[:, 1 + n : 1 + 2 * n], want[:, 1 + n : 1 + 2 * n] * ratio) < 1e-12
    assert normwise(y[:, 1 + 2 * n :], want[:, 1 + 2 * n :] * ratio) < 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_hil_plant_matches_sim(
    simulate: Callable[..., np.ndarray], write_plant: PlantWriter, seed: int
) -> None:
    """The plant as sixpole_hil reads it (the C reader) and the independent scipy model of
    its tree (with w_0 driving mass 1 through a gear) give sixpole-sim's outputs."""
    rng = np.random.default_rng([seed, 17])
    step = 5e-4
    spec = random_tree(rng, 6, True, step)
    spec[0].update({"stiffness": 400.0, "damping": 0.1, "gear": -3.0})
    path = write_plant(text=plant_text(step, spec))
    plant = read_plant(path)
    ad, bd, c, d = Tree.of(plant).discretise()
    rows = 300
    tau = random_torques(rng, spec, rows)
    u = np.hstack([tau, np.full((rows, 1), 7.0)])
    x = np.zeros(ad.shape[0])
    want = np.zeros((rows, c.shape[0]))
    for k in range(rows):
        want[k] = c @ x + d @ u[k]
        x = ad @ x + bd @ u[k]
    columns = {f"tau_{i + 1}": tau[:, i] for i in range(len(spec))}
    columns["w0"] = u[:, -1]
    y = simulate(step, spec, columns)
    assert normwise(y[:, 1:], want) < 1e-10


# --- bad values ------------------------------------------------------------------------

TREE = [
    "step: 0.001",  # 1
    "masses:",  # 2
    "  - name: motor",  # 3
    "    inertia: 0.012",  # 4
    "  - name: box",  # 5
    "    inertia: 0.05",  # 6
    "    stiffness: 900.0",  # 7
    "    gear: 5.0",  # 8
    "  - name: left",  # 9
    "    inertia: 0.2",  # 10
    "    stiffness: 3000.0",  # 11
    "    parent: box",  # 12
    "  - name: right",  # 13
    "    inertia: 0.3",  # 14
    "    stiffness: 2000.0",  # 15
    "    parent: box",  # 16
    "    gear: -1.5",  # 17
]


def tree_with(changes: Mapping[int, str | None], extra: Sequence[str] = ()) -> str:
    lines = list(TREE)
    for line, text in changes.items():
        lines[line - 1] = text if text is not None else "    friction: 0.0"
    return "\n".join(lines + list(extra)) + "\n"


BAD = {
    "zero gear": ({8: "    gear: 0"}, 8, "masses[2].gear", "mass 2 ('box')", "must not be zero"),
    "gear not a number": ({8: "    gear: fast"}, 8, "masses[2].gear", "expected a number"),
    "infinite gear": ({8: "    gear: .inf"}, 8, "masses[2].gear", "finite"),
    "missing parent": (
        {12: "    parent: gearbox"},
        12,
        "masses[3].parent",
        "mass 3 ('left')",
        "no mass is named 'gearbox'",
        "motor, box, left, right",
    ),
    "parent is itself": (
        {12: "    parent: left"},
        12,
        "masses[3].parent",
        "mass 3 ('left')",
        "a cycle",
    ),
    "parent listed later": (
        {12: "    parent: right"},
        12,
        "masses[3].parent",
        "mass 3 ('left')",
        "mass 4, listed after this one",
    ),
    "root with a parent": (
        {4: "    inertia: 0.012\n    parent: box"},
        5,
        "masses[1].parent",
        "mass 1 ('motor')",
        "root of the tree",
    ),
    "ambiguous parent": (
        {9: "  - name: box"},
        12,
        "masses[3].parent",
        "mass 3 ('box')",
        "given to masses 2 and 3",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_gear_and_tree_refused(write_plant: PlantWriter, run_sim: SimRunner, case: str) -> None:
    changes, line, key, *parts = BAD[case]
    plant = write_plant(text=tree_with(changes))
    proc = run_sim("run", plant, "--steps", 3, check=False)
    assert proc.returncode == 1 and proc.stdout == ""
    message = proc.stderr.strip()
    for part in [f"{plant}:{line}:", key, *parts]:
        assert part in message, f"{part!r} missing from: {message}"
    # The HIL package reads plants with the same reader: the same message.
    with pytest.raises(PlantFileError) as caught:
        read_plant(plant)
    assert f"sixpole-sim run: {caught.value}" == message


def test_component_scheme_refuses_trees(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    """The paper's scheme is defined for a straight chain: a tree is refused with the
    first mass that branches off and the methods that take it."""
    plant = write_plant(text=tree_with({}))
    for tool in (["run", plant, "--steps", 3, "--method", "component"],):
        proc = run_sim(*tool, check=False)
        assert proc.returncode == 1 and proc.stdout == ""
        for part in ["masses[4].parent", "mass 4 ('right')", "straight chain", "--method zoh"]:
            assert part in proc.stderr, f"{part!r} missing from: {proc.stderr}"
    ok = run_sim("run", plant, "--steps", 3, "--method", "tustin")
    assert ok.returncode == 0


def test_transient_with_gear(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    """A component's transient functions with a gear: the column of the input w_{i-1} is
    the ungeared one divided by the ratio (the shaft's driving end turns at w_{i-1} / r),
    the other columns are unchanged."""
    plain = write_plant(text=tree_with({8: "    damping: 0.3"}))
    geared = write_plant(text=tree_with({7: "    stiffness: 900.0\n    damping: 0.3"}))
    outs = []
    for plant in (plain, geared):
        proc = run_sim("transient", plant, "--mass", 2, "--points", 50)
        outs.append(np.loadtxt(proc.stdout.splitlines(), delimiter=",", skiprows=1))
    header = run_sim("transient", plain, "--mass", 2, "--points", 50).stdout.splitlines()[0]
    base, got = outs
    columns = header.split(",")
    for j, name in enumerate(columns[1:], start=1):
        want = base[:, j] / 5.0 if name.endswith("1") else base[:, j]
        scale = float(np.max(np.abs(want)))
        assert np.max(np.abs(got[:, j] - want)) <= 1e-14 * scale, name


@pytest.mark.parametrize("angles", [False, True])
def test_generated_header_steps_like_the_sim(
    sixpole_build: Path, run_sim: SimRunner, tmp_path: Path, angles: bool
) -> None:
    """sixpole-gen's header for the tree example (with its PLANT_COMPONENTS and the
    plant's .geared and .parent), built with -Wextra -Werror and linked with the library,
    steps exactly as sixpole-sim does: the same doubles, digit for digit."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "no C compiler (cc) on PATH"
    plant = EXAMPLES / "gearbox-tree.yaml"
    flag = ["--angles"] if angles else []
    gen = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-gen"), str(plant), "--real", "double", *flag],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    (tmp_path / "plant_gen.h").write_text(gen.stdout)
    (tmp_path / "run.c").write_text(
        '#include <stdio.h>\n#include "plant_gen.h"\n'
        "int main(void)\n{\n"
        "    static const sp_component_t parts[PLANT_N_MASSES] = PLANT_COMPONENTS;\n"
        "    sp_real_t x[PLANT_STATE_LEN], u[PLANT_NU] = {0}, y[PLANT_NY];\n"
        "    sp_state_zero(&plant, x);\n"
        "    for (int k = 0; k <= 300; ++k) {\n"
        "        u[0] = k < 150 ? 2.0 : -1.0;\n        u[2] = k < 80 ? 0.0 : -3.0;\n"
        "        sp_step(&plant, x, u, y);\n"
        "        for (int j = 0; j < (PLANT_ANGLES ? 4 : 3) * PLANT_N_MASSES; ++j) {\n"
        '            printf(j ? ",%.17g" : "%.17g", y[j]);\n        }\n'
        '        printf("\\n");\n    }\n'
        "    return parts[3].parent == 2 ? 0 : 1;\n}\n"
    )
    exe = tmp_path / "run"
    build = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-DSP_REAL_FLOAT=0",
         *build_c_flags(sixpole_build), *library_includes(sixpole_build), f"-I{tmp_path}",
         str(tmp_path / "run.c"), str(sixpole_build / "lib" / "libsixpole.a"), "-lm",
         "-o", str(exe)],
        check=False, capture_output=True, text=True,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    got = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    k = np.arange(301)
    inputs = tmp_path / "u.csv"
    inputs.write_text(
        "tau_1,tau_3\n"
        + "".join(f"{2.0 if i < 150 else -1.0},{0.0 if i < 80 else -3.0}\n" for i in k)
    )
    sim = run_sim("run", plant, "--input", inputs, *flag).stdout.splitlines()[1:]
    want = [line.split(",", 1)[1] for line in sim[: len(k)]]
    assert got.splitlines() == want


def test_readme_shows_the_example() -> None:
    """The README's gear and tree plant is examples/gearbox-tree.yaml."""
    import yaml

    readme = (EXAMPLES.parent / "README.md").read_text()
    start = readme.index("## Gear stages and branched trees\n")
    shown = readme[start:].split("```yaml\n", 1)[1].split("```", 1)[0]
    shipped = yaml.safe_load((EXAMPLES / "gearbox-tree.yaml").read_text())
    assert yaml.safe_load(shown) == shipped
