"""`sixpole-emu eds` read by the PyPI `canopen` package: the objects a BaseNode402 master
needs, types and access as CiA 402 defines them, the default PDO configuration as
canopen parses it, one manufacturer sub-index per mass, and errors naming the key."""

from __future__ import annotations

import subprocess
from pathlib import Path

import canopen
import pytest
from canopen.objectdictionary import (
    INTEGER8,
    INTEGER16,
    INTEGER32,
    REAL32,
    UNSIGNED8,
    UNSIGNED16,
    UNSIGNED32,
    VISIBLE_STRING,
)
from canopen.profiles.p402 import BaseNode402

from conftest import DEFAULT_PLANT, plant_part


@pytest.fixture(scope="session")
def sixpole_emu(sixpole_build: Path) -> Path:
    emu = sixpole_build / "bin" / "sixpole-emu"
    if not emu.is_file():
        raise FileNotFoundError(f"{emu} is missing: build the sixpole-emu target")
    return emu


def drive_config(tmp_path: Path, extra: str = "", masses: int = 2) -> Path:
    plant = plant_part(DEFAULT_PLANT)
    for i in range(3, masses + 1):
        plant += (
            f"  - name: load{i}\n    inertia: 0.02\n    stiffness: 500.0\n"
            "    damping: 0.2\n    friction: 0.01\n"
        )
    path = tmp_path / "drive.yaml"
    path.write_text(
        plant + "can:\n  profile: cia402\n  node_id: 12\n  rated_torque: 3.5\n"
        "  increments_per_rev: 4096\n  heartbeat_ms: 50\n" + extra
    )
    return path


def export(emu: Path, config: Path) -> Path:
    out = subprocess.run(
        [str(emu), "eds", str(config)], capture_output=True, text=True, check=True
    ).stdout
    eds = config.with_suffix(".eds")
    eds.write_text(out)
    return eds


def test_basenode402_loads_the_eds(sixpole_emu: Path, tmp_path: Path) -> None:
    eds = export(sixpole_emu, drive_config(tmp_path))
    network = canopen.Network()
    node = network.add_node(BaseNode402(12, str(eds)))
    od = node.object_dictionary
    expected = {
        0x6040: (UNSIGNED16, "rw", True),
        0x6041: (UNSIGNED16, "ro", True),
        0x6060: (INTEGER8, "rw", True),
        0x6061: (INTEGER8, "ro", True),
        0x6064: (INTEGER32, "ro", True),
        0x606C: (INTEGER32, "ro", True),
        0x6071: (INTEGER16, "rw", True),
        0x6072: (UNSIGNED16, "rw", True),
        0x6076: (UNSIGNED32, "ro", False),
        0x6077: (INTEGER16, "ro", True),
        0x6087: (UNSIGNED32, "rw", True),
        0x6502: (UNSIGNED32, "ro", False),
        0x603F: (UNSIGNED16, "ro", True),
        0x1017: (UNSIGNED16, "rw", False),
        0x1008: (VISIBLE_STRING, "const", False),
    }
    for index, (data_type, access, mappable) in expected.items():
        var = od[index]
        assert (var.data_type, var.access_type, var.pdo_mappable) == (
            data_type,
            access,
            mappable,
        ), f"0x{index:04X}"
    assert od[0x6502].default == 0x208
    assert od[0x6076].default == 3500  # mN m
    assert od[0x608F][1].default == 4096
    assert od[0x1017].default == 50
    assert od[0x1000].default == 0x00020192
    assert od[0x6060].min == 0 and od[0x6060].max == 10
    # The PDO records as canopen parses them from the file (no drive needed).
    node.tpdo.read(from_od=True)
    node.rpdo.read(from_od=True)
    assert node.tpdo[1].enabled and node.tpdo[1].cob_id == 0x180 + 12
    assert [v.index for v in node.tpdo[1].map] == [0x6041, 0x6061, 0x6077]
    assert [v.index for v in node.tpdo[2].map] == [0x6064, 0x606C]
    assert node.tpdo[1].trans_type == 1
    assert [v.index for v in node.rpdo[1].map] == [0x6040, 0x6071]
    assert not node.rpdo[2].enabled and node.rpdo[2].cob_id == 0x300 + 12
    for n in range(1, 5):
        assert len(node.tpdo[n].map_array) == 8 and len(node.rpdo[n].map_array) == 8
    node.setup_pdos(upload=False)
    assert 0x6041 in node.tpdo_values and 0x6040 in node.rpdo_pointers


def test_one_subindex_per_mass(sixpole_emu: Path, tmp_path: Path) -> None:
    eds = export(sixpole_emu, drive_config(tmp_path, masses=4))
    od = canopen.import_od(str(eds), 12)
    for index, data_type in [(0x2000, REAL32), (0x2001, INTEGER32), (0x2003, REAL32)]:
        array = od[index]
        assert array[0].default == 4 and array[0].data_type == UNSIGNED8
        assert [array[i].data_type for i in range(1, 5)] == [data_type] * 4
        assert all(array[i].pdo_mappable for i in range(1, 5))
        assert sorted(array.subindices) == [0, 1, 2, 3, 4]
    assert od[0x2005].data_type == UNSIGNED32 and od[0x2005].pdo_mappable


def test_errors_name_the_key(sixpole_emu: Path, tmp_path: Path) -> None:
    native = tmp_path / "native.yaml"
    native.write_text(DEFAULT_PLANT.read_text())
    r = subprocess.run([str(sixpole_emu), "eds", str(native)], capture_output=True, text=True)
    assert r.returncode == 1 and "can.profile is native" in r.stderr
    bad = drive_config(tmp_path).read_text().replace("rated_torque: 3.5", "rated_torque: -1")
    path = tmp_path / "bad.yaml"
    path.write_text(bad)
    r = subprocess.run([str(sixpole_emu), "eds", str(path)], capture_output=True, text=True)
    line = bad.splitlines().index("  rated_torque: -1") + 1
    assert r.returncode == 1 and f"bad.yaml:{line}: can.rated_torque" in r.stderr, r.stderr
    path.write_text(
        bad.replace("rated_torque: -1", "rated_torque: 1").replace("node_id: 12", "node_id: 0")
    )
    r = subprocess.run([str(sixpole_emu), "eds", str(path)], capture_output=True, text=True)
    assert r.returncode == 1 and "can.node_id" in r.stderr, r.stderr
