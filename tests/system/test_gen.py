"""sixpole-gen: the generated header against an independent scipy discretisation, the
float header against the double one rounded once, the C compiler's view of the header,
the pole-check warning, and bad input."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from conftest import PlantWriter, build_c_flags, chain_masses, library_includes
from reference import Chain, Mass, continuous_model, zoh

TWO_MASS = Chain(
    step=0.001,
    masses=(Mass(0.012, friction=0.002), Mass(0.030, 850.0, 0.35, 0.01)),
)
# Grounded, a clutch without stiffness, 10 kHz: every kind of shaft.
GROUNDED = Chain(
    step=1e-4,
    masses=(
        Mass(0.012, 2.0e4, 0.5, 0.002),
        Mass(0.004, 3000.0, 0.2),
        Mass(0.005, 0.0, 0.8),
        Mass(0.030, 900.0, 0.4, 0.01),
    ),
)


@pytest.fixture(scope="session")
def sixpole_gen(sixpole_build: Path) -> Path:
    gen = sixpole_build / "bin" / "sixpole-gen"
    if not gen.is_file():
        raise FileNotFoundError(f"{gen} is missing: build the sixpole-gen target")
    return gen


def run_gen(gen: Path, *args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(gen), *map(str, args)],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )


def parse_header(text: str) -> tuple[np.ndarray, list[int], int]:
    """Coefficients (exact, from the hexadecimal constants), twist slots, state count."""
    body = text.split("_coeff[", 1)[1].split("};", 1)[0]
    coeff = [
        float.fromhex(m.group(1))
        for m in re.finditer(r"^\s+(-?0x[0-9a-f.]+p[-+]\d+)f?, /\*", body, re.MULTILINE)
    ]
    twist = [int(v) for v in re.search(r"\.twist = \{([^}]*)\}", text).group(1).split(",")]
    n_states = int(re.search(r"\.n_states = (\d+)", text).group(1))
    return np.array(coeff), twist, n_states


@pytest.mark.parametrize("chain", [TWO_MASS, GROUNDED], ids=["two_mass", "grounded"])
def test_double_header_is_the_zoh_plant(
    chain: Chain, sixpole_gen: Path, write_plant: PlantWriter
) -> None:
    plant = write_plant(chain.step, chain_masses(chain))
    proc = run_gen(sixpole_gen, plant, "--real", "double")
    assert proc.returncode == 0, proc.stderr
    coeff, twist, nx = parse_header(proc.stdout)
    model = continuous_model(chain)
    ad, bd = zoh(model, chain.step)
    n, nu = chain.n, chain.n + 1
    assert nx == ad.shape[0]
    # The header's state order: speeds, then the twist slots it names per shaft.
    order = list(range(n)) + [0] * (nx - n)
    for i, slot in enumerate(twist, start=1):
        if i in model.twist_state:
            order[slot] = model.twist_state[i]
        else:
            assert slot == nx, f"shaft {i} without stiffness must use the zero slot"
    e_ref = (ad - np.eye(nx))[np.ix_(order, order)]
    f_ref = bd[order]
    # [E F] is stored column by column.
    e = coeff[: nx * nx].reshape(nx, nx).T
    f = coeff[nx * nx : nx * nx + nx * nu].reshape(nu, nx).T
    assert np.max(np.abs(e - e_ref)) <= 1e-12 * np.max(np.abs(e_ref))
    assert np.max(np.abs(f - f_ref)) <= 1e-12 * np.max(np.abs(f_ref))
    stiff = [m.stiffness for m in chain.masses]
    damp = [m.damping for m in chain.masses]
    assert list(coeff[nx * (nx + nu) :]) == stiff + damp


@pytest.mark.parametrize("method", ["zoh", "tustin", "component"])
def test_float_header_is_the_double_one_rounded_once(
    method: str, sixpole_gen: Path, write_plant: PlantWriter
) -> None:
    plant = write_plant(GROUNDED.step, chain_masses(GROUNDED))
    double = run_gen(sixpole_gen, plant, "--real", "double", "--method", method)
    single = run_gen(sixpole_gen, plant, "--real", "float", "--method", method)
    assert double.returncode == 0 and single.returncode == 0, double.stderr + single.stderr
    cd, td, _ = parse_header(double.stdout)
    cf, tf, _ = parse_header(single.stdout)
    assert td == tf
    assert cf.shape == cd.shape
    np.testing.assert_array_equal(cf, cd.astype(np.float32).astype(np.float64))
    assert f"sp_method_{method}" in single.stdout


def compile_header(
    tmp_path: Path, build: Path, header: str, real_float: int
) -> subprocess.CompletedProcess[str]:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "no C compiler (cc) on PATH"
    (tmp_path / "plant_gen.h").write_text(header)
    src = tmp_path / "use.c"
    src.write_text(
        '#include "plant_gen.h"\n'
        "sp_real_t first_speed(void);\n"
        "sp_real_t first_speed(void)\n{\n"
        "    sp_real_t x[PLANT_STATE_LEN];\n    sp_real_t u[PLANT_NU] = {0};\n"
        "    sp_real_t y[PLANT_NY];\n    static const sp_component_t c[] = PLANT_COMPONENTS;\n"
        "    (void)c;\n    sp_state_zero(&plant, x);\n    sp_step(&plant, x, u, y);\n"
        "    return y[0];\n}\n"
    )
    flags = [
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-pedantic",
        "-Wconversion",
        "-Wdouble-promotion",
        "-Wfloat-equal",
        "-Wundef",
        "-Wshadow",
        "-Werror",
    ]
    return subprocess.run(
        [
            cc,
            *flags,
            f"-DSP_REAL_FLOAT={real_float}",
            *library_includes(build),
            f"-I{tmp_path}",
            "-fsyntax-only",
            str(src),
        ],
        check=False,
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize(("real", "flag"), [("float", 1), ("double", 0)])
def test_header_builds_only_with_its_variant(
    real: str,
    flag: int,
    sixpole_gen: Path,
    sixpole_build: Path,
    write_plant: PlantWriter,
    tmp_path: Path,
) -> None:
    plant = write_plant(TWO_MASS.step, chain_masses(TWO_MASS))
    header = run_gen(sixpole_gen, plant, "--real", real).stdout
    assert compile_header(tmp_path, sixpole_build, header, flag).returncode == 0
    wrong = compile_header(tmp_path, sixpole_build, header, 1 - flag)
    assert wrong.returncode != 0
    assert f"holds {real} coefficients" in wrong.stderr


def test_pole_check_warns_for_a_plant_rounding_makes_unstable(
    sixpole_gen: Path, write_plant: PlantWriter
) -> None:
    # tests/target/poles.c's construction: a clamped mass at w T = 2.8, damping ratio 4e-9,
    # whose poles rounding to float pushes outside the unit circle.
    c = 62500.0 * (1.0 + 24.0 / 97.0)
    b = 2.0 * 4e-9 * math.sqrt(c * 0.01)
    plant = write_plant(1e-3, [{"name": "m", "inertia": 0.01, "stiffness": c, "damping": b}])
    single = run_gen(sixpole_gen, plant, "--real", "float")
    assert single.returncode == 0
    assert "warning: rounding to float moved a pole" in single.stderr
    assert "WARNING: the pole check of the stored coefficients failed" in single.stdout
    excess = float(re.search(r"\|lambda\| - 1 =\s+\*?\s*([-0-9.e+]+)", single.stdout).group(1))
    assert excess > 0.0
    double = run_gen(sixpole_gen, plant, "--real", "double")
    assert double.returncode == 0 and double.stderr == ""
    assert "Pole check of the stored coefficients (sp_plant_check_poles): passed" in double.stdout


def test_bad_input_is_reported(sixpole_gen: Path, write_plant: PlantWriter) -> None:
    bad = write_plant(text="step: 0.001\nmasses:\n  - name: m\n    inertia: -1.0\n")
    proc = run_gen(sixpole_gen, bad)
    assert proc.returncode == 1 and proc.stdout == ""
    assert f"{bad}:4:" in proc.stderr and "inertia" in proc.stderr
    good = write_plant(TWO_MASS.step, chain_masses(TWO_MASS))
    for args, text in (
        (["--real", "half"], "--real: expected float or double"),
        (["--method", "rk4"], "--method: expected zoh, tustin or component"),
        (["--name", "9lives"], "is not a C identifier"),
        (["--frobnicate"], "unknown option"),
    ):
        proc = run_gen(sixpole_gen, good, *args)
        assert proc.returncode == 2 and text in proc.stderr and proc.stdout == ""
    missing = run_gen(sixpole_gen, good.parent / "absent.yaml")
    assert missing.returncode == 1 and "absent.yaml" in missing.stderr


@pytest.mark.parametrize("chain", [TWO_MASS, GROUNDED], ids=["two_mass", "grounded"])
def test_angles_header_adds_the_exact_angle_rows(
    chain: Chain, sixpole_gen: Path, write_plant: PlantWriter
) -> None:
    """--angles keeps every coefficient of the plain header and appends [G H] (turns):
    the angle rows of scipy's exp([[A 0 B] [S 0 0] [0 0 0]] T), S picking the speeds."""
    plant = write_plant(chain.step, chain_masses(chain))
    plain = run_gen(sixpole_gen, plant, "--real", "double")
    angles = run_gen(sixpole_gen, plant, "--real", "double", "--angles")
    assert plain.returncode == 0 and angles.returncode == 0, plain.stderr + angles.stderr
    cp, twist, nx = parse_header(plain.stdout)
    ca, twist_a, nx_a = parse_header(angles.stdout)
    assert (twist_a, nx_a) == (twist, nx)
    np.testing.assert_array_equal(ca[: cp.size], cp)
    assert ".angles = 1," in angles.stdout and "#define PLANT_ANGLES 1" in angles.stdout
    assert ".angles = 0," in plain.stdout
    model = continuous_model(chain)
    n, nu = chain.n, chain.n + 1
    order = list(range(n)) + [0] * (nx - n)
    for i, slot in enumerate(twist, start=1):
        if i in model.twist_state:
            order[slot] = model.twist_state[i]
    z = np.zeros((nx + n + nu, nx + n + nu))
    z[:nx, :nx] = model.a
    z[:nx, nx + n :] = model.b
    z[nx : nx + n, :n] = np.eye(n)
    rows = scipy.linalg.expm(z * chain.step)[nx : nx + n] / (2 * math.pi)
    g_ref = rows[:, :nx][:, order]
    h_ref = rows[:, nx + n :]
    block = ca[cp.size :]
    assert block.size == n * (nx + nu)
    g = block[: n * nx].reshape(nx, n).T
    h = block[n * nx :].reshape(nu, n).T
    assert np.max(np.abs(g - g_ref)) <= 1e-12 * np.max(np.abs(g_ref))
    assert np.max(np.abs(h - h_ref)) <= 1e-12 * np.max(np.abs(h_ref))


@pytest.mark.parametrize(("real", "flag"), [("float", 1), ("double", 0)])
def test_angles_header_runs(
    real: str,
    flag: int,
    sixpole_gen: Path,
    sixpole_build: Path,
    write_plant: PlantWriter,
    tmp_path: Path,
) -> None:
    """A program built on the --angles header, linked with the library, spins the motor
    of the two-mass plant with a constant torque: sp_plant_angle and SP_Y_ANGLE follow
    the rigid-body angle with friction, tau/D (t - J/D (1 - e^{-D t/J})) with J and D the
    sums of inertia and friction (the shaft's twist is small against it after 2 s)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "no C compiler (cc) on PATH"
    plant = write_plant(TWO_MASS.step, chain_masses(TWO_MASS))
    (tmp_path / "plant_gen.h").write_text(
        run_gen(sixpole_gen, plant, "--real", real, "--angles").stdout
    )
    (tmp_path / "spin.c").write_text(
        '#include <stdio.h>\n#include "plant_gen.h"\n'
        "int main(void)\n{\n"
        "    sp_real_t x[PLANT_STATE_LEN], u[PLANT_NU] = {1, 0, 0}, y[PLANT_NY];\n"
        "    sp_state_zero(&plant, x);\n"
        "    for (int k = 0; k < 2000; ++k) {\n        sp_step(&plant, x, u, y);\n    }\n"
        "    long turns = 0;\n    double fraction = 0.0;\n"
        "    if (!PLANT_ANGLES || sp_plant_angle(&plant, x, 1, &turns, &fraction) != SP_OK) {\n"
        "        return 1;\n    }\n"
        '    printf("%ld %.17g %.17g\\n", turns, fraction, (double)y[SP_Y_ANGLE(2, 1)]);\n'
        "    return 0;\n}\n"
    )
    lib = sixpole_build / "lib" / ("libsixpole_float.a" if flag else "libsixpole.a")
    exe = tmp_path / "spin"
    build = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-DSP_REAL_FLOAT={flag}",
         *build_c_flags(sixpole_build),
         *library_includes(sixpole_build), f"-I{tmp_path}", str(tmp_path / "spin.c"),
         str(lib), "-lm", "-o", str(exe)],
        check=False, capture_output=True, text=True,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    turns, fraction, theta_y = (float(v) for v in subprocess.check_output([str(exe)]).split())
    assert turns == int(turns) and abs(fraction) < 1.0
    inertia = sum(m.inertia for m in TWO_MASS.masses)
    friction = sum(m.friction for m in TWO_MASS.masses)
    rate, t = friction / inertia, 2.0  # 2000 steps
    want = 1.0 / friction * (t + math.expm1(-rate * t) / rate) / (2 * math.pi)  # turns
    assert abs((turns + fraction) - want) < 0.01 * want
    # The output is the angle at the start of the last step.
    assert abs(theta_y / (2 * math.pi) - want) < 0.01 * want
