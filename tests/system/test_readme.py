"""The README's examples are the real thing: its plant file is the shipped example, its
firmware snippet is the file the M4 test builds, its C program builds and runs against the
library, and its sixpole-sim and sixpole-emu dbc commands run as written."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import library_includes

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def section(title: str) -> str:
    start = README.index(f"## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start : end if end > 0 else len(README)]


def blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_plant_file_is_the_shipped_example() -> None:
    (shown,) = blocks(section("The plant file"), "yaml")
    shipped = yaml.safe_load((ROOT / "examples" / "two-mass.yaml").read_text())
    # The README shows the plant; the emulator's can: section is described further on.
    assert set(shipped) == {"step", "masses", "can"}
    assert yaml.safe_load(shown) == {"step": shipped["step"], "masses": shipped["masses"]}


def test_firmware_snippet_is_the_file_the_m4_test_builds() -> None:
    shown = blocks(section("Embedding in firmware"), "c")[-1]
    assert shown == (ROOT / "tests" / "target" / "readme" / "plant_task.c").read_text()


def test_library_example_builds_and_matches_the_simulator(
    tmp_path: Path, sixpole_build: Path
) -> None:
    (program,) = blocks(section("Using the library"), "c")
    src = tmp_path / "example.c"
    src.write_text(program)
    exe = tmp_path / "example"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            *library_includes(sixpole_build),
            "-DSP_REAL_FLOAT=0",
            str(src),
            str(sixpole_build / "lib" / "libsixpole.a"),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    w1, mc2 = (float(v) for v in re.findall(r"= (-?[\d.]+)", out)[:2])
    inputs = tmp_path / "u.csv"
    inputs.write_text("tau_1\n" + "1\n" * 1001)
    sim = subprocess.run(
        [
            str(sixpole_build / "bin" / "sixpole-sim"),
            "run",
            str(ROOT / "examples" / "two-mass.yaml"),
            "--input",
            str(inputs),
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    last = np.array([float(v) for v in sim[-2].split(",")])  # row 1000, t = 1 s
    assert last[0] == pytest.approx(1.0)
    assert w1 == pytest.approx(last[1], abs=1e-6)
    assert mc2 == pytest.approx(last[6], abs=1e-6)


SHELL_COMMANDS = [
    *blocks(section("sixpole-sim"), "sh")[0].splitlines(),
    blocks(section("sixpole-emu"), "sh")[0].splitlines()[0],
    blocks(section("A CANopen servo drive (CiA 402)"), "sh")[0].splitlines()[0],
    blocks(section("The drive and its sensors"), "sh")[0].splitlines()[0],
]


@pytest.mark.parametrize("command", SHELL_COMMANDS)
def test_shell_commands_run_as_written(command: str, sixpole_build: Path) -> None:
    (ROOT / "out").mkdir(exist_ok=True)
    proc = subprocess.run(
        ["bash", "-c", command.replace("build/", f"{sixpole_build}/", 1)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", "a README example should run without warnings"
    target = ROOT / command.split("> ")[1]
    header = target.read_text().splitlines()[0]
    assert header.startswith(("t,", "f,", "VERSION", "[FileInfo]")), header


def test_drive_section_shows_the_shipped_example() -> None:
    (shown,) = blocks(section("The drive and its sensors"), "yaml")
    shipped = yaml.safe_load((ROOT / "examples" / "drive.yaml").read_text())
    assert yaml.safe_load(shown) == {
        k: v for k, v in shipped.items() if k not in ("step", "masses")
    }


def test_user_dbc_section_shows_the_shipped_mapping() -> None:
    """Each key of the README's mapping is in examples/inverter.yaml with the same value."""
    (shown,) = blocks(section("Bring your own DBC"), "yaml")
    shipped = yaml.safe_load((ROOT / "examples" / "inverter.yaml").read_text())["can"]
    for key, value in yaml.safe_load(shown)["can"].items():
        if isinstance(value, dict):
            for name, entry in value.items():
                assert shipped[key][name] == entry, (key, name)
        else:
            assert shipped[key] == value, key


def test_python_package_example_runs_and_is_sixpole_sim(
    sixpole_build: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (program,) = blocks(section("The Python package sixpole"), "python")
    monkeypatch.chdir(ROOT)
    scope: dict[str, object] = {}
    exec(compile(program, "README.md", "exec"), scope)
    run = scope["run"]
    inputs = tmp_path / "u.csv"
    inputs.write_text("tau_1\n" + "2.0\n" * 1000)
    out = tmp_path / "run.npy"
    with out.open("wb") as f:
        subprocess.run(
            [
                str(sixpole_build / "bin" / "sixpole-sim"),
                "run",
                "examples/two-mass.yaml",
                "--input",
                str(inputs),
                "--format",
                "npy",
            ],
            stdout=f,
            check=True,
        )
    assert run.columns().tobytes() == np.load(out).tobytes()  # type: ignore[attr-defined]
    modes = scope["plant"].modes()  # type: ignore[attr-defined]
    assert round(modes[0].natural_hz, 1) == 50.1
