"""Every kind of plant-file error reaches Python with the C reader's diagnostics: the
package sixpole raises PlantFileError whose message is sixpole-sim's, word for word, and
whose attributes (line, key, mass, param) name the same place; sixpole_hil raises it as
its own PlantFileError. Plants built in code are refused by the library with the mass and
the parameter (ParameterError), and a discretisation that overflows is an error, not a
plant of infinities."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import sixpole
from conftest import REPO, SimRunner
from sixpole_hil import SixpoleError
from sixpole_hil.plant import read_plant

GOOD = [
    "step: 0.001",  # 1
    "masses:",  # 2
    "  - name: motor",  # 3
    "    inertia: 0.012",  # 4
    "    friction: 0.002",  # 5
    "  - name: load",  # 6
    "    inertia: 0.030",  # 7
    "    stiffness: 850.0",  # 8
    "    damping: 0.35",  # 9
    "    friction: 0.01",  # 10
]
TREE = [
    "step: 0.001",  # 1
    "masses:",  # 2
    "  - {name: motor, inertia: 0.012}",  # 3
    "  - {name: box, inertia: 0.05, stiffness: 900.0, gear: 5.0}",  # 4
    "  - {name: left, inertia: 0.2, stiffness: 3000.0, parent: box}",  # 5
]


def good(line: int, text: str | None) -> str:
    lines = list(GOOD)
    if text is None:
        del lines[line - 1]
    else:
        lines[line - 1] = text
    return "\n".join(lines) + "\n"


def tree(line: int, text: str) -> str:
    lines = list(TREE)
    lines[line - 1] = text
    return "\n".join(lines) + "\n"


# id -> (file text, expected line, key, mass, param); None where the message has none.
CASES: dict[str, tuple[str, int | None, str | None, int | None, str | None]] = {
    "inertia zero": (good(7, "    inertia: 0"), 7, "masses[2].inertia", 2, "inertia"),
    "inertia negative": (good(7, "    inertia: -0.5"), 7, "masses[2].inertia", 2, "inertia"),
    "stiffness negative": (good(8, "    stiffness: -1"), 8, "masses[2].stiffness", 2, "stiffness"),
    "damping negative": (good(9, "    damping: -0.35"), 9, "masses[2].damping", 2, "damping"),
    "friction negative": (good(10, "    friction: -1e-9"), 10, "masses[2].friction", 2, "friction"),
    "inertia nan": (good(7, "    inertia: .nan"), 7, "masses[2].inertia", 2, "inertia"),
    "stiffness inf": (good(8, "    stiffness: .inf"), 8, "masses[2].stiffness", 2, "stiffness"),
    "inertia a word": (good(7, "    inertia: heavy"), 7, "masses[2].inertia", 2, "inertia"),
    "inertia quoted": (good(7, "    inertia: '0.03'"), 7, "masses[2].inertia", 2, "inertia"),
    "inertia a list": (good(7, "    inertia: [1, 2]"), 7, "masses[2].inertia", 2, "inertia"),
    "inertia empty": (good(7, "    inertia:"), 7, "masses[2].inertia", 2, "inertia"),
    "inertia missing": (good(7, None), 6, "masses[2].inertia", 2, "inertia"),
    "unknown mass key": (good(9, "    dampning: 0.35"), 9, "masses[2].dampning", 2, "dampning"),
    "duplicate key": (
        "\n".join([*GOOD[:7], "    inertia: 0.04", *GOOD[7:]]) + "\n",
        8,
        "masses[2].inertia",
        2,
        "inertia",
    ),
    "name too long": (good(6, "  - name: " + "x" * 40), 6, "masses[2].name", 2, "name"),
    "step zero": (good(1, "step: 0"), 1, "step", None, None),
    "step negative": (good(1, "step: -0.001"), 1, "step", None, None),
    "step nan": (good(1, "step: .nan"), 1, "step", None, None),
    "step quoted": (good(1, "step: '0.001'"), 1, "step", None, None),
    "step a list": (good(1, "step: [0.001]"), 1, "step", None, None),
    "step missing": (good(1, None), 1, "step", None, None),
    "step twice": ("\n".join([*GOOD, "step: 0.002"]) + "\n", 11, "step", None, None),
    "unknown top-level key": ("\n".join([*GOOD, "gearing: 3.5"]) + "\n", 11, "gearing", None, None),
    "masses not a list": ("step: 0.001\nmasses: 3\n", 2, "masses", None, None),
    "masses empty": ("step: 0.001\nmasses: []\n", 2, "masses", None, None),
    "mass not a mapping": ("step: 0.001\nmasses:\n  - 0.012\n", 3, "masses[1]", 1, None),
    "masses missing": ("step: 0.001\n", 1, "masses", None, None),
    "too many masses": (
        "step: 0.001\nmasses:\n" + "  - {inertia: 0.01, stiffness: 100.0}\n" * 65,
        3,
        "masses",
        None,
        None,
    ),
    "top level a list": ("- 1\n- 2\n", 1, None, None, None),
    "yaml syntax": ("step: 0.001\nmasses: [\n", 3, None, None, None),
    "empty file": ("", None, None, None, None),
    "gear zero": (
        tree(4, "  - {name: box, inertia: 0.05, gear: 0}"),
        4,
        "masses[2].gear",
        2,
        "gear",
    ),
    "gear a word": (
        tree(4, "  - {name: box, inertia: 0.05, gear: x}"),
        4,
        "masses[2].gear",
        2,
        "gear",
    ),
    "gear infinite": (
        tree(4, "  - {name: box, inertia: 0.05, gear: .inf}"),
        4,
        "masses[2].gear",
        2,
        "gear",
    ),
    "parent unknown": (
        tree(5, "  - {name: left, inertia: 0.2, parent: gearbox}"),
        5,
        "masses[3].parent",
        3,
        "parent",
    ),
    "parent itself": (
        tree(5, "  - {name: left, inertia: 0.2, parent: left}"),
        5,
        "masses[3].parent",
        3,
        "parent",
    ),
    "parent later": (
        "\n".join(
            [
                *TREE[:4],
                "  - {name: left, inertia: 0.2, parent: right}",
                "  - {name: right, inertia: 0.1}",
            ]
        )
        + "\n",
        5,
        "masses[3].parent",
        3,
        "parent",
    ),
    "parent of the root": (
        tree(3, "  - {name: motor, inertia: 0.012, parent: box}"),
        3,
        "masses[1].parent",
        1,
        "parent",
    ),
    "parent ambiguous": (
        tree(3, "  - {name: box, inertia: 0.012}"),
        5,
        "masses[3].parent",
        3,
        "parent",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_plant_file_errors_reach_python_with_the_c_diagnostics(
    tmp_path: Path, run_sim: SimRunner, case: str
) -> None:
    text, line, key, mass, param = CASES[case]
    path = tmp_path / "plant.yaml"
    path.write_text(text)
    proc = run_sim("run", path, "--steps", 1, check=False)
    assert proc.returncode == 1 and proc.stdout == ""  # type: ignore[attr-defined]
    message = proc.stderr.strip()  # type: ignore[attr-defined]
    assert message.startswith("sixpole-sim run: ")
    with pytest.raises(sixpole.PlantFileError) as caught:
        sixpole.load(path)
    err = caught.value
    assert f"sixpole-sim run: {err}" == message
    assert isinstance(err, sixpole.Error)
    assert (err.path, err.line, err.key, err.mass, err.param) == (path, line, key, mass, param)
    if line is not None:
        assert str(err).startswith(f"{path}:{line}: ")
    assert err.problem and str(err).endswith(err.problem)
    # sixpole_hil reads plants with the same reader, and keeps its own error tree.
    with pytest.raises(SixpoleError) as hil:
        read_plant(path)
    assert isinstance(hil.value, sixpole.PlantFileError) and str(hil.value) == str(err)


def test_a_missing_file(tmp_path: Path, run_sim: SimRunner) -> None:
    path = tmp_path / "absent.yaml"
    message = run_sim("run", path, "--steps", 1, check=False).stderr.strip()  # type: ignore[attr-defined]
    with pytest.raises(sixpole.PlantFileError) as caught:
        sixpole.load(path)
    assert f"sixpole-sim run: {caught.value}" == message
    assert "No such file" in caught.value.problem and caught.value.line is None


def test_the_can_section_is_the_emulators_and_other_sections_are_named(tmp_path: Path) -> None:
    """An emulator configuration loads (its can: keys are not the plant's to check); a
    section the caller names is accepted too, and an unnamed one is refused."""
    path = tmp_path / "plant.yaml"
    path.write_text("\n".join([*GOOD, "can:", "  bitrate: whatever", "extra:", "  a: 1"]) + "\n")
    with pytest.raises(sixpole.PlantFileError) as caught:
        sixpole.load(path)
    assert caught.value.key == "extra" and "expected one of: step, masses, can" in str(caught.value)
    plant = sixpole.load(path, sections=("can", "extra"))
    assert plant.n == 2
    assert sixpole.read_section(path, "can") == {"bitrate": "whatever"}
    assert sixpole.read_section(path, "absent") == {}


M = sixpole.Mass

CODE: dict[str, tuple[list[sixpole.Mass], float, int, str]] = {
    "inertia zero": ([M(0.012), M(0.0)], 1e-3, 2, "inertia"),
    "inertia nan": ([M(math.nan)], 1e-3, 1, "inertia"),
    "stiffness negative": ([M(0.012), M(0.03, stiffness=-1.0)], 1e-3, 2, "stiffness"),
    "damping infinite": ([M(0.012), M(0.03, damping=math.inf)], 1e-3, 2, "damping"),
    "friction negative": ([M(0.012, friction=-0.1)], 1e-3, 1, "friction"),
    "gear zero": ([M(0.012), M(0.03, stiffness=1.0, gear_ratio=0.0)], 1e-3, 2, "gear"),
    "gear infinite": ([M(0.012), M(0.03, stiffness=1.0, gear_ratio=math.inf)], 1e-3, 2, "gear"),
    "parent forward": ([M(0.012), M(0.03, parent=3), M(0.01)], 1e-3, 2, "parent"),
    "parent of the root": ([M(0.012, parent=1)], 1e-3, 1, "parent"),
    "parent zero": ([M(0.012), M(0.03, parent=0)], 1e-3, 2, "parent"),
    "parent unknown name": ([M(0.012, name="a"), M(0.03, parent="b")], 1e-3, 2, "parent"),
    "step zero": ([M(0.012)], 0.0, 0, "step"),
    "step infinite": ([M(0.012)], math.inf, 0, "step"),
    "no masses": ([], 1e-3, 0, "count"),
    "too many masses": ([M(0.01)] * 65, 1e-3, 0, "count"),
}


@pytest.mark.parametrize("case", sorted(CODE))
def test_plants_in_code_are_checked_by_the_library(case: str) -> None:
    masses, step, mass, param = CODE[case]
    with pytest.raises(sixpole.ParameterError) as caught:
        sixpole.Plant(masses, step)
    assert (caught.value.mass, caught.value.param) == (mass, param)
    assert isinstance(caught.value, ValueError)
    if mass:
        assert str(caught.value).startswith(f"mass {mass} ('")
        assert f", {param}: " in str(caught.value)


def test_a_tree_is_refused_by_the_component_scheme_and_an_overflow_is_an_error() -> None:
    plant = sixpole.Plant(
        [M(0.012, name="motor"), M(0.03, stiffness=900.0), M(0.02, stiffness=500.0, parent=1)],
        1e-3,
    )
    with pytest.raises(sixpole.ParameterError) as caught:
        plant.simulate([[1.0, 0.0, 0.0]], method="component")
    assert (caught.value.mass, caught.value.param) == (3, "parent")
    assert "straight chain" in str(caught.value)
    stiff = sixpole.Plant([M(1e-300), M(1e-300, stiffness=1e300, damping=1e300)], 1e3)
    with pytest.raises(sixpole.DiscretisationError):
        stiff.discretise()


def test_bad_arguments_are_value_errors() -> None:
    plant = sixpole.Plant([M(0.012), M(0.03, stiffness=850.0)], 1e-3)
    with pytest.raises(ValueError, match=r"shape \(steps, 2\)"):
        plant.simulate([1.0, 2.0])
    with pytest.raises(ValueError, match="w0"):
        plant.simulate([[1.0, 2.0]] * 3, w0=[1.0, 2.0])
    with pytest.raises(ValueError, match="method"):
        plant.simulate([[1.0, 2.0]], method="euler")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="real"):
        plant.discretise(real="half")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="mass 3"):
        plant.transient(3, [0.0])
    with pytest.raises(ValueError, match="t:"):
        plant.transient(2, [-1.0])
    with pytest.raises(ValueError, match="no angles"):
        plant.discretise().angle(1)


def test_a_plant_with_the_drives_sections_is_refused_not_simulated_without_them() -> None:
    """sixpole-sim runs examples/drive.yaml's actuator and sensors; the package does not
    carry them yet, so it says so at the section rather than simulate another plant."""
    path = REPO / "examples" / "drive.yaml"
    with pytest.raises(sixpole.PlantFileError) as caught:
        sixpole.load(path)
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if text.strip())
    assert caught.value.key in ("actuator", "sensors", "seed", "load_profile")
    assert caught.value.line is not None and caught.value.line >= line
    assert "does not carry them yet" in str(caught.value)
