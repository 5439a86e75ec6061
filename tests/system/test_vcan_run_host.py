"""scripts/vcan-run on the host: it must give a command vcan interfaces (natively or in the
user-mode Linux sandbox) and behave like running the command directly."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VCAN_RUN = REPO / "scripts" / "vcan-run"


def run(
    *args: str,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float = 120,
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(VCAN_RUN), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def test_status_cwd_environment_and_streams_are_the_commands(tmp_path: Path) -> None:
    env = dict(os.environ, SIXPOLE_PROBE="a b\tc 'q' $x")
    script = 'printf "%s|%s|%s\\n" "$PWD" "$SIXPOLE_PROBE" "$(id -u)"; echo to-err >&2; exit 7'
    proc = run("--", "bash", "-c", script, cwd=tmp_path, env=env)
    assert proc.returncode == 7, proc.stderr
    assert proc.stdout == f"{tmp_path}|a b\tc 'q' $x|{os.getuid()}\n"
    assert proc.stderr.strip().splitlines()[-1] == "to-err"


def test_python_can_binds_a_raw_socket_on_vcan0_and_frames_go_round(
    tmp_path: Path,
) -> None:
    code = (
        "import can\n"
        "with can.Bus(interface='socketcan', channel='vcan0', fd=True) as a, "
        "can.Bus(interface='socketcan', channel='vcan1') as c, "
        "can.Bus(interface='socketcan', channel='vcan0', fd=True) as b:\n"
        "    a.send(can.Message(arbitration_id=0x123, data=bytes(range(12)), is_fd=True,"
        " is_extended_id=False))\n"
        "    m = b.recv(2.0)\n"
        "    print(hex(m.arbitration_id), m.is_fd, m.data.hex(), c.recv(0.2) is None)\n"
        "print(open('/sys/class/net/vcan0/mtu').read().strip())\n"
    )
    proc = run("--interfaces", "2", "--", sys.executable, "-c", code, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [
        "0x123",
        "True",
        bytes(range(12)).hex(),
        "True",
        "72",
    ]


def test_time_limit_stops_the_command_with_124(tmp_path: Path) -> None:
    start = time.monotonic()
    # The limit covers the sandbox's boot (about 2 s, more on a loaded machine), so it is
    # long enough for the command to start but far shorter than the command.
    proc = run("--timeout", "12", "--", "bash", "-c", "echo started; sleep 600", cwd=tmp_path)
    elapsed = time.monotonic() - start
    assert proc.returncode == 124
    assert "started" in proc.stdout
    assert "time limit of 12 s" in proc.stderr
    assert elapsed < 60


def test_output_streams_while_the_command_runs(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [str(VCAN_RUN), "--", "bash", "-c", "echo first; sleep 3; echo second"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    first = proc.stdout.readline()
    t_first = time.monotonic()
    second = proc.stdout.readline()
    t_second = time.monotonic()
    proc.wait(timeout=60)
    assert (first, second) == ("first\n", "second\n")
    assert t_second - t_first > 2.0  # the first line arrived before the command ended


def test_bad_usage_is_one_line_and_125() -> None:
    proc = run("--interfaces", "0", "--", "true")
    assert proc.returncode == 125
    assert proc.stderr.count("\n") == 1 and "interfaces" in proc.stderr
