"""Inside scripts/vcan-run: the interface the HIL tests get is a real, CAN FD capable vcan
that other programs (can-utils) see too."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import can


def test_interface_is_an_up_vcan_with_fd_mtu(vcan_channel: str) -> None:
    net = Path("/sys/class/net", vcan_channel)
    assert (net / "mtu").read_text().strip() == "72"
    assert int((net / "flags").read_text(), 16) & 0x1  # IFF_UP
    assert (net / "type").read_text().strip() == "280"  # ARPHRD_CAN


def test_candump_sees_frames_sent_with_python_can(vcan_channel: str, tmp_path: Path) -> None:
    log = tmp_path / "dump.log"
    with open(log, "w") as out:
        dump = subprocess.Popen(["candump", "-L", vcan_channel], stdout=out)
    try:
        time.sleep(0.5)
        with can.Bus(interface="socketcan", channel=vcan_channel, fd=True) as bus:
            bus.send(can.Message(arbitration_id=0x1AB, data=b"\x01\x02\x03", is_extended_id=False))
            bus.send(
                can.Message(
                    arbitration_id=0x1AC,
                    data=bytes(range(20)),
                    is_fd=True,
                    bitrate_switch=True,
                    is_extended_id=False,
                )
            )
        deadline = time.monotonic() + 5
        while log.read_text().count("\n") < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        dump.terminate()
        dump.wait(timeout=5)
    frames = list(can.LogReader(str(log)))
    assert [f.arbitration_id for f in frames] == [0x1AB, 0x1AC]
    assert bytes(frames[0].data) == b"\x01\x02\x03"
    assert frames[1].is_fd and bytes(frames[1].data) == bytes(range(20))
