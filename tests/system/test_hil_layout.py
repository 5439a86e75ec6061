"""sixpole_hil takes the protocol layout from the DBC alone: what `sixpole-emu dbc` prints
for a configuration is what the package sees (kinds, factors, units); an output kind the
emulator does not have yet (ANGLE_<i> in OUT_ANGLE_<i>, added to a real DBC here) goes
through the client, the offline plant, traces and plots with no change to the package;
a missing emulator is reported as such; and every error the package raises is a
SixpoleError."""

from __future__ import annotations

import ast
import math
import re
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

import sixpole_hil
from sixpole_hil import errors
from sixpole_hil.client import EmulatorClient
from sixpole_hil.dbc import Layout, check_emulator, dbc_from_string, load_dbc
from sixpole_hil.emulator import start_emulator
from sixpole_hil.errors import (
    BusError,
    DbcError,
    EmulatorNotFoundError,
    SixpoleError,
)
from sixpole_hil.loop import Profile, Trace, run_closed_loop
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import read_plant
from sixpole_hil.plot import plot_candump

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "hil" / "src" / "sixpole_hil"
TWO_MASS = REPO / "examples" / "two-mass.yaml"

# Two masses without friction: the total angular momentum grows as tau t and the inertia-
# weighted angle as tau t^2 / 2, whatever the shaft does (its moments cancel in the sum).
FREE_TWO_MASS = """\
step: 0.001
masses:
  - {name: motor, inertia: 0.012}
  - {name: load, inertia: 0.030, stiffness: 850.0, damping: 0.35}
"""


def _dbc_text(emu: Path, config: Path) -> str:
    return subprocess.run(
        [str(emu), "dbc", str(config)], capture_output=True, text=True, check=True, timeout=60
    ).stdout


@pytest.mark.parametrize(
    ("keys", "kinds"),
    [
        ({}, ("SPEED", "ELASTIC")),
        ({"send_shaft": "true", "send_elastic": "false"}, ("SPEED", "SHAFT")),
        ({"fd": "true", "send_shaft": "true"}, ("SPEED", "ELASTIC", "SHAFT")),
        ({"send_speed": "false", "moment_factor": "2.5e-3"}, ("ELASTIC",)),
    ],
    ids=["defaults", "shaft-not-elastic", "fd", "moments-only"],
)
def test_the_layout_is_what_the_configuration_asks_for(
    sixpole_build: Path, tmp_path: Path, keys: dict[str, str], kinds: tuple[str, ...]
) -> None:
    """The can: keys of PROTOCOL.md against what Layout reads from the exported DBC."""
    config = tmp_path / "plant.yaml"
    lines = [f"  {k}: {v}" for k, v in keys.items()]
    config.write_text(FREE_TWO_MASS + "can:\n" + "\n".join(lines or ["  output_every: 1"]) + "\n")
    layout = Layout.from_dbc(load_dbc(config, sixpole_build / "bin" / "sixpole-emu"))
    assert layout.n_masses == 2
    assert layout.kinds == kinds
    factors = {"SPEED": 1e-4, "ELASTIC": float(keys.get("moment_factor", 1e-4))}
    factors["SHAFT"] = factors["ELASTIC"]
    units = {"SPEED": "rad/s", "ELASTIC": "N m", "SHAFT": "N m"}
    for kind in kinds:
        assert [s.mass for s in layout.signals(kind)] == [1, 2]
        assert all(s.scale == factors[kind] for s in layout.signals(kind)), kind
        assert layout.unit(kind) == units[kind]


def _with_angles(text: str) -> str:
    """A real DBC plus an OUT_ANGLE_1 frame (ANGLE_1, ANGLE_2 in rad, factor 1e-5) at
    offset 0xE8, as the emulator will send it once it integrates angles."""
    found = re.search(r"\nBO_ \d+ STATUS_COUNTS:", text)
    assert found is not None, "no STATUS_COUNTS in the DBC"
    cut = found.start() + 1
    angle = (
        "BO_ 488 OUT_ANGLE_1: 8 SIXPOLE_EMU\n"
        ' SG_ ANGLE_1 : 0|32@1- (1e-05,0) [-21474.83647|21474.83647] "rad" CONTROLLER\n'
        ' SG_ ANGLE_2 : 32|32@1- (1e-05,0) [-21474.83647|21474.83647] "rad" CONTROLLER\n\n'
    )
    return text[:cut] + angle + text[cut:]


@pytest.fixture
def angle_plant(sixpole_build: Path, tmp_path: Path) -> tuple[Path, str]:
    config = tmp_path / "free.yaml"
    config.write_text(FREE_TWO_MASS)
    text = _with_angles(_dbc_text(sixpole_build / "bin" / "sixpole-emu", config))
    return config, text


def test_a_new_output_kind_needs_no_change_in_the_package(
    angle_plant: tuple[Path, str], tmp_path: Path
) -> None:
    config, text = angle_plant
    dbc = dbc_from_string(text, "DBC with angles")
    layout = Layout.from_dbc(dbc)
    assert layout.kinds == ("SPEED", "ELASTIC", "ANGLE")
    assert layout.unit("ANGLE") == "rad"

    # The offline plant computes it (the model has the angles) and rounds it to 1e-5 rad.
    plant = read_plant(config)
    tau, steps = 0.6, 300
    model = OfflinePlant(plant, dbc)
    samples = [model.step(tau) for _ in range(steps)]
    inertia = np.array([m.inertia for m in plant.masses])
    for k, s in enumerate(samples):
        t = k * plant.step_s
        # I1 theta1 + I2 theta2 = tau t^2 / 2, each angle within half a bit of 1e-5 rad
        assert float(inertia @ s["ANGLE"]) == pytest.approx(
            tau * t * t / 2, abs=float(inertia.sum()) * 0.5e-5 + 1e-12
        )
        assert float(inertia @ s.speeds) == pytest.approx(tau * t, abs=1e-4)
        np.testing.assert_allclose(s["ANGLE"] / 1e-5, np.round(s["ANGLE"] / 1e-5), atol=1e-6)
    assert samples[-1]["ANGLE"][1] > 0.1

    # A trace carries it, and its CSV keeps it.
    profile = Profile(duration_s=0.05, step_s=plant.step_s, setpoint_rad_s=5.0)

    class Constant:
        def reset(self) -> None:
            pass

        def update(self, setpoint_rad_s: float, sample: sixpole_hil.Sample) -> float:
            return tau

    trace = run_closed_loop(OfflinePlant(plant, dbc), Constant(), profile, initial_torque_nm=tau)
    csv = tmp_path / "trace.csv"
    trace.write_csv(csv)
    back = Trace.read_csv(csv)
    assert set(back.outputs) == {"SPEED", "ELASTIC", "ANGLE"}
    np.testing.assert_allclose(back["ANGLE"], trace["ANGLE"], rtol=0, atol=1e-12)
    assert "ANGLE_2" in csv.read_text().splitlines()[0].split(",")

    # The client decodes it from frames on a bus (python-can's virtual interface, fed with
    # frames cantools encodes from the DBC).
    angle_msg = dbc.get_message_by_name("OUT_ANGLE_1")
    status_msg = dbc.get_message_by_name("STATUS")
    last = samples[-1]
    with (
        can.Bus(interface="virtual", channel="sixpole-angle") as emu_side,
        can.Bus(interface="virtual", channel="sixpole-angle") as client_bus,
    ):
        client = EmulatorClient(dbc, "sixpole-angle", bus=client_bus, timeout_s=5.0)
        angles = {"ANGLE_1": last["ANGLE"][0], "ANGLE_2": math.nan}
        raw = {n: layout.by_name[n].raw(v) for n, v in angles.items()}
        for msg, data in (
            (angle_msg, angle_msg.encode(raw, scaling=False, strict=False)),
            (status_msg, status_msg.encode({s.name: 0 for s in status_msg.signals} | {"STEP": 7})),
        ):
            emu_side.send(can.Message(arbitration_id=msg.frame_id, is_extended_id=False, data=data))
        got = client.read_sample()
    assert got.step == 7
    assert got["ANGLE"][0] == pytest.approx(last["ANGLE"][0], abs=1e-12)
    assert math.isnan(got["ANGLE"][1])
    assert np.all(np.isnan(got.speeds))  # not in this step's frames

    # The candump plot gives it a panel of its own, labelled with its DBC unit.
    log = tmp_path / "angles.log"
    with can.CanutilsLogWriter(str(log), channel="vcan0") as writer:
        for k, s in enumerate(samples[:100]):
            values = {n: layout.by_name[n].raw(s["ANGLE"][i]) for i, n in enumerate(angles)}
            writer.on_message_received(
                can.Message(
                    timestamp=1_700_000_000.0 + k * plant.step_s,
                    arbitration_id=angle_msg.frame_id,
                    is_extended_id=False,
                    data=angle_msg.encode(values, scaling=False),
                )
            )
    fig = plot_candump(log, dbc)
    assert [ax.get_ylabel() for ax in fig.axes] == ["angle (rad)"]
    drawn = [np.asarray(line.get_ydata()) for line in fig.axes[0].get_lines()]
    want = np.array([s["ANGLE"][1] for s in samples[:100]])
    assert any(np.allclose(d, want, atol=1e-9) for d in drawn)


def test_a_kind_the_model_lacks_is_named(sixpole_build: Path, tmp_path: Path) -> None:
    config = tmp_path / "free.yaml"
    config.write_text(FREE_TWO_MASS)
    text = _with_angles(_dbc_text(sixpole_build / "bin" / "sixpole-emu", config))
    dbc = dbc_from_string(text.replace("ANGLE", "TORSION_RATE"))
    assert "TORSION_RATE" in Layout.from_dbc(dbc).kinds
    with pytest.raises(DbcError, match="output kind TORSION_RATE"):
        OfflinePlant(read_plant(config), dbc)


def test_a_missing_emulator_is_named_with_how_to_build_it(tmp_path: Path) -> None:
    two_mass_path = TWO_MASS
    missing = tmp_path / "build" / "bin" / "sixpole-emu"
    for call in (
        lambda: load_dbc(two_mass_path, missing),
        lambda: check_emulator(missing),
        lambda: start_emulator(missing, two_mass_path, stats_path=tmp_path / "s.json"),
    ):
        with pytest.raises(EmulatorNotFoundError) as info:
            call()
        assert not isinstance(info.value, DbcError)
        assert str(missing) in str(info.value) and "cmake --build" in str(info.value)
    missing.parent.mkdir(parents=True)
    missing.write_text("#!/bin/sh\n")  # there, but not executable
    with pytest.raises(EmulatorNotFoundError, match="is not executable"):
        load_dbc(two_mass_path, missing)
    # The command line says the same and exits 1.
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sixpole_hil.plot",
            "candump",
            str(tmp_path / "none.log"),
            "--config",
            str(two_mass_path),
            "--emu",
            str(tmp_path / "nowhere"),
            "-o",
            str(tmp_path / "x.png"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 1
    assert "sixpole-emu executable" in proc.stderr and "does not exist" in proc.stderr


def test_a_bus_that_cannot_open_is_a_bus_error(sixpole_build: Path) -> None:
    dbc = load_dbc(TWO_MASS, sixpole_build / "bin" / "sixpole-emu")
    with pytest.raises(BusError, match="sixpole-none0"):
        EmulatorClient(dbc, "sixpole-none0").open()


def test_every_exception_of_the_package_is_a_sixpole_error() -> None:
    """The tree in sixpole_hil.errors, and every raise in the package's source: a child of
    SixpoleError, or ValueError for a wrong argument (plus the exceptions Python's protocols
    expect: KeyError from a lookup, AttributeError, SystemExit); never RuntimeError or a
    bare Exception."""
    tree = {
        name: obj
        for name, obj in vars(errors).items()
        if isinstance(obj, type) and issubclass(obj, BaseException)
    }
    assert all(issubclass(cls, SixpoleError) for cls in tree.values()), tree
    assert set(tree) <= set(sixpole_hil.__all__)
    allowed = set(tree) | {"ValueError", "KeyError", "AttributeError", "SystemExit"}
    seen = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if isinstance(exc, ast.Name) and exc.id[0].isupper():
                    seen.add(exc.id)
                    assert exc.id in allowed, f"{path.name}:{node.lineno}: raise {exc.id}"
    assert {"EmulatorNotFoundError", "DbcError", "BusError", "ClientStateError"} <= seen
