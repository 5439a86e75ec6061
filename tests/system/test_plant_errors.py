"""Every bad plant file, input file or argument gives one clear message on stderr naming
the file, line, key, mass and parameter, a non-zero exit status and nothing on stdout."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest

PlantWriter = Callable[..., Path]
SimRunner = Callable[..., object]

# The default two-mass example, one key per line, so each case knows its line number.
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
LINE = {"inertia": 7, "stiffness": 8, "damping": 9, "friction": 10}


def with_line(line: int, text: str | None) -> str:
    """GOOD with line `line` (1-based) replaced by `text` (removed for None)."""
    lines = list(GOOD)
    if text is None:
        del lines[line - 1]
    else:
        lines[line - 1] = text
    return "\n".join(lines) + "\n"


def fails(run_sim: SimRunner, *args: object, status: int | None = None) -> str:
    proc = run_sim("run", *args, check=False)
    assert proc.returncode != 0, f"exit 0 for {args}: stdout {proc.stdout[:200]!r}"
    if status is not None:
        assert proc.returncode == status, f"exit {proc.returncode}, expected {status}"
    assert proc.stdout == "", f"stdout not empty on error: {proc.stdout[:200]!r}"
    message = proc.stderr.strip()
    assert message, "no message on stderr"
    assert "Traceback" not in message and "Segmentation" not in message
    return message


def assert_names(message: str, *parts: str) -> None:
    for part in parts:
        assert part in message, f"{part!r} missing from: {message}"


def test_good_file_runs(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    """The baseline the error cases are derived from is itself valid."""
    plant = write_plant(text="\n".join(GOOD) + "\n")
    proc = run_sim("run", plant, "--steps", 3)
    assert proc.stdout.startswith("t,w_1,w_2,M_1,M_2,Mc_1,Mc_2\n")


BAD_VALUES = [
    ("inertia", "0", "must be positive"),
    ("inertia", "0.0", "must be positive"),
    ("inertia", "-0.5", "must be positive"),
    ("inertia", "-1e-300", "must be positive"),
    ("stiffness", "-1", "must not be negative"),
    ("stiffness", "-1e-9", "must not be negative"),
    ("damping", "-0.35", "must not be negative"),
    ("friction", "-0.01", "must not be negative"),
]


@pytest.mark.parametrize(("key", "value", "problem"), BAD_VALUES)
def test_bad_value_names_mass_and_parameter(
    write_plant: PlantWriter, run_sim: SimRunner, key: str, value: str, problem: str
) -> None:
    plant = write_plant(text=with_line(LINE[key], f"    {key}: {value}"))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:{LINE[key]}:", f"masses[2].{key}", "mass 2", "'load'")
    assert_names(message, problem)


NON_FINITE = [
    (key, value)
    for key in ("inertia", "stiffness", "damping", "friction")
    for value in (".nan", ".NaN", ".inf", "-.inf", ".Inf")
]


@pytest.mark.parametrize(("key", "value"), NON_FINITE)
def test_non_finite_value(
    write_plant: PlantWriter, run_sim: SimRunner, key: str, value: str
) -> None:
    plant = write_plant(text=with_line(LINE[key], f"    {key}: {value}"))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:{LINE[key]}:", f"masses[2].{key}")
    assert re.search(r"finite|positive|negative", message), message


@pytest.mark.parametrize(
    ("value", "hint"),
    [
        ("heavy", "number"),
        ("'0.03'", "quotes"),
        ('"0.03"', "quotes"),
        ("[0.03, 0.04]", "number"),
        ("{a: 1}", "number"),
        ("0x1p-3kg", "number"),
        ("", "number"),
    ],
)
def test_wrong_type_for_inertia(
    write_plant: PlantWriter, run_sim: SimRunner, value: str, hint: str
) -> None:
    plant = write_plant(text=with_line(7, f"    inertia: {value}"))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:7:", "masses[2].inertia", hint)


def test_missing_inertia(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    plant = write_plant(text=with_line(7, None))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:", "masses[2].inertia", "missing")
    assert re.search(rf"{re.escape(str(plant))}:\d+:", message), message


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        ("step: 0", "positive"),
        ("step: 0.0", "positive"),
        ("step: -0.001", "positive"),
        ("step: .nan", "finite"),
        ("step: .inf", "finite"),
        ("step: -.inf", "finite"),
        ("step: [0.001]", "expected"),
        ("step: fast", "number"),
        ("step: '0.001'", "quotes"),
        ("step:", "number"),
    ],
)
def test_bad_step(write_plant: PlantWriter, run_sim: SimRunner, text: str, hint: str) -> None:
    plant = write_plant(text=with_line(1, text))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:1:", "step", hint)


def test_missing_step(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    plant = write_plant(text=with_line(1, None))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, str(plant), "step", "missing")
    assert re.search(rf"{re.escape(str(plant))}:\d+:", message), message


def test_unknown_top_level_key(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    plant = write_plant(text="\n".join([*GOOD, "gearing: 3.5"]) + "\n")
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:11:", "gearing", "unknown")


@pytest.mark.parametrize("key", ["inertai", "Inertia", "stifness", "mass"])
def test_unknown_key_in_mass(write_plant: PlantWriter, run_sim: SimRunner, key: str) -> None:
    plant = write_plant(text=with_line(9, f"    {key}: 0.35"))
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:9:", f"masses[2].{key}", "unknown")
    # The message lists what is allowed, so the typo can be fixed from it.
    assert_names(message, "inertia", "stiffness", "damping", "friction")


def test_duplicate_key(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    text = "\n".join([*GOOD[:7], "    inertia: 0.04", *GOOD[7:]]) + "\n"
    plant = write_plant(text=text)
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:8:", "masses[2].inertia", "twice")


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        ("step: 0.001\nmasses: 3\n", "list"),
        ("step: 0.001\nmasses: []\n", "empty"),
        ("step: 0.001\nmasses:\n  - 0.012\n", "mapping"),
        ("step: 0.001\n", "masses"),
    ],
)
def test_bad_masses(write_plant: PlantWriter, run_sim: SimRunner, text: str, hint: str) -> None:
    plant = write_plant(text=text)
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:", "masses", hint)
    assert re.search(rf"{re.escape(str(plant))}:\d+:", message), message


def test_too_many_masses(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    masses = [{"inertia": 0.01, "stiffness": 100.0} for _ in range(65)]
    plant = write_plant(0.001, masses)
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, f"{plant}:", "masses", "65", "64")


def test_sixty_four_masses_are_accepted(write_plant: PlantWriter, run_sim: SimRunner) -> None:
    masses = [{"inertia": 0.01, "stiffness": 100.0} for _ in range(64)]
    proc = run_sim("run", write_plant(0.001, masses), "--steps", 2)
    assert len(proc.stdout.splitlines()) == 4


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("step: 0.001\nmasses: [\n  {inertia: 1\n", None),
        ("step: 0.001\nmasses:\n  - inertia: 0.01\n   bad indent: 2\n", 4),
        ("step: 0.001\nmasses:\n\t- inertia: 0.01\n", 3),
        ("step: 0.001\n  masses:\n", 2),
        ('step: "0.001\n', None),
    ],
)
def test_malformed_yaml(
    write_plant: PlantWriter, run_sim: SimRunner, text: str, line: int | None
) -> None:
    plant = write_plant(text=text)
    message = fails(run_sim, plant, "--steps", 3, status=1)
    match = re.search(rf"{re.escape(str(plant))}:(\d+):", message)
    assert match, message
    if line is not None:
        assert int(match.group(1)) == line, message
    assert "YAML" in message or "syntax" in message, message


@pytest.mark.parametrize("text", ["", "\n", "# only a comment\n", "just text\n", "- 1\n- 2\n"])
def test_not_a_plant(write_plant: PlantWriter, run_sim: SimRunner, text: str) -> None:
    plant = write_plant(text=text)
    message = fails(run_sim, plant, "--steps", 3, status=1)
    assert_names(message, str(plant), "step")


def test_missing_file(tmp_path: Path, run_sim: SimRunner) -> None:
    plant = tmp_path / "no-such-plant.yaml"
    message = fails(run_sim, plant, "--steps", 3)
    assert_names(message, str(plant), "cannot open")


def test_directory_as_plant(tmp_path: Path, run_sim: SimRunner) -> None:
    message = fails(run_sim, tmp_path, "--steps", 3)
    assert_names(message, str(tmp_path))


# Command-line errors.


@pytest.fixture
def good_plant(write_plant: PlantWriter) -> Path:
    return write_plant(text="\n".join(GOOD) + "\n")


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["--steps", "-1"], "--steps"),
        (["--steps", "abc"], "--steps"),
        (["--steps", "1.5"], "--steps"),
        (["--steps", ""], "--steps"),
        (["--steps", "99999999999999999999999"], "--steps"),
        (["--steps", "3", "--method", "foo"], "--method"),
        (["--steps", "3", "--method", "ZOH"], "--method"),
        (["--steps", "3", "--real", "quad"], "--real"),
        (["--steps", "3", "--real", "long double"], "--real"),
        (["--steps", "3", "--bogus"], "bogus"),
        ([], "--steps"),
        (["--steps"], "steps"),
    ],
)
def test_bad_arguments(good_plant: Path, run_sim: SimRunner, args: list[str], hint: str) -> None:
    message = fails(run_sim, good_plant, *args, status=2)
    assert_names(message, hint)


def test_no_plant_file(run_sim: SimRunner) -> None:
    message = fails(run_sim, "--steps", 3, status=2)
    assert_names(message, "plant")


def test_two_plant_files(good_plant: Path, run_sim: SimRunner) -> None:
    message = fails(run_sim, good_plant, good_plant, "--steps", 3, status=2)
    assert_names(message, "plant")


def write_csv(tmp_path: Path, text: str, name: str = "u.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "line", "hint"),
    [
        ("tau_9\n1.0\n", 1, "tau_9"),
        ("tau_1,tau_0\n1,2\n", 1, "tau_0"),
        ("tau_1,torque\n1,2\n", 1, "torque"),
        ("tau_1,tau_1\n1,2\n", 1, "twice"),
        ("tau_1,w0\n1.0,0\n2.0,abc\n", 3, "abc"),
        ("tau_1\n1.0\nnan\n", 3, "finite"),
        ("tau_1\n1.0\ninf\n", 3, "finite"),
        ("tau_1\n1.0\n1e999\n", 3, "finite"),
        ("tau_1\n1.0\n\n2,3\n", 4, "cells"),
        ("tau_1,tau_2\n1.0\n", 2, "cells"),
        ("tau_1,tau_2\n1.0,\n", 2, "number"),
    ],
)
def test_bad_input_csv(
    tmp_path: Path,
    good_plant: Path,
    run_sim: SimRunner,
    text: str,
    line: int,
    hint: str,
) -> None:
    csv = write_csv(tmp_path, text)
    message = fails(run_sim, good_plant, "--input", csv, status=1)
    assert_names(message, f"{csv}:{line}:", hint)


@pytest.mark.parametrize("text", ["", "tau_1\n", "\n\n"])
def test_input_without_rows(
    tmp_path: Path, good_plant: Path, run_sim: SimRunner, text: str
) -> None:
    csv = write_csv(tmp_path, text)
    message = fails(run_sim, good_plant, "--input", csv, status=1)
    assert_names(message, str(csv))


def test_more_steps_than_input_rows(tmp_path: Path, good_plant: Path, run_sim: SimRunner) -> None:
    csv = write_csv(tmp_path, "tau_1\n1\n2\n3\n4\n5\n")
    message = fails(run_sim, good_plant, "--input", csv, "--steps", 10)
    assert_names(message, str(csv), "10", "5")


def test_missing_input_file(tmp_path: Path, good_plant: Path, run_sim: SimRunner) -> None:
    csv = tmp_path / "missing.csv"
    message = fails(run_sim, good_plant, "--input", csv)
    assert_names(message, str(csv), "cannot open")


def test_plant_error_wins_over_input(
    tmp_path: Path, write_plant: PlantWriter, run_sim: SimRunner
) -> None:
    """With both files bad, the plant (read first) is the one reported, once."""
    plant = write_plant(text=with_line(7, "    inertia: -1"))
    csv = write_csv(tmp_path, "tau_9\n1\n")
    message = fails(run_sim, plant, "--input", csv, status=1)
    assert_names(message, f"{plant}:7:", "masses[2].inertia")
    assert len(message.splitlines()) == 1, message


def test_help_is_success(run_sim: SimRunner) -> None:
    proc = run_sim("run", "--help")
    assert "--steps" in proc.stdout and "--method" in proc.stdout and "--real" in proc.stdout
