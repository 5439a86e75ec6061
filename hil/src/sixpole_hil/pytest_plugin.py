"""pytest fixtures for HIL tests (registered through the pytest11 entry point).

- `vcan_channel`: the vcan interface ($SIXPOLE_VCAN, default vcan0); fails, never skips,
  when it does not exist: run the tests under scripts/vcan-run.
- `sixpole_build`: the CMake build directory ($SIXPOLE_BUILD_DIR, default <repo>/build).
- `emulator`: a factory, emulator(config_path, *extra_args, mode="lockstep"), that starts
  `sixpole-emu run CONFIG --mode MODE --stats-json FILE --interface CHANNEL ...` and returns
  once it printed `sixpole-emu: ready`; it is stopped (SIGINT) after the test, and its
  stderr goes into the report when the test failed or the emulator died.
"""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Callable, Generator, Iterator
from pathlib import Path

import pytest

from sixpole_hil.emulator import RunningEmulator, start_emulator

_EMULATORS = pytest.StashKey[list["RunningEmulator"]]()


def _repo_root() -> Path:
    """The checkout: the first parent (of this file, then of the working directory) that
    holds lib/include/sixpole/sixpole.h."""
    for start in (Path(__file__).resolve(), Path.cwd().resolve()):
        for parent in [start, *start.parents]:
            if (parent / "lib" / "include" / "sixpole" / "sixpole.h").is_file():
                return parent
    return Path.cwd()


@pytest.fixture(scope="session")
def vcan_channel() -> str:
    """The vcan interface the HIL tests use: $SIXPOLE_VCAN, default vcan0."""
    name = os.environ.get("SIXPOLE_VCAN", "vcan0")
    if not Path("/sys/class/net", name).exists():
        pytest.fail(
            f"CAN interface {name} does not exist: run the HIL tests under scripts/vcan-run "
            "(e.g. scripts/vcan-run -- python -m pytest tests/hil), or set SIXPOLE_VCAN",
            pytrace=False,
        )
    return name


@pytest.fixture(scope="session")
def sixpole_build() -> Path:
    """The CMake build directory: $SIXPOLE_BUILD_DIR, or <repo>/build."""
    env = os.environ.get("SIXPOLE_BUILD_DIR")
    build = Path(env) if env else _repo_root() / "build"
    if not (build / "bin").is_dir():
        pytest.fail(
            f"no build in {build} (no bin/ folder): build the project "
            "(cmake -S . -B build && cmake --build build) or set SIXPOLE_BUILD_DIR",
            pytrace=False,
        )
    return build.resolve()


@pytest.fixture
def emulator(
    request: pytest.FixtureRequest, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> Iterator[Callable[..., RunningEmulator]]:
    """Factory: emulator(config_path, *extra_args, mode="lockstep", ready_timeout_s=20)."""
    binary = sixpole_build / "bin" / "sixpole-emu"
    started: list[RunningEmulator] = []
    request.node.stash[_EMULATORS] = started

    def start(
        config_path: str | os.PathLike[str],
        *extra_args: str,
        mode: str = "lockstep",
        ready_timeout_s: float = 20.0,
    ) -> RunningEmulator:
        emu = start_emulator(
            binary,
            config_path,
            *extra_args,
            mode=mode,
            channel=vcan_channel,
            stats_path=tmp_path / f"emu-stats-{len(started)}.json",
            ready_timeout_s=ready_timeout_s,
            on_start=started.append,
        )
        return emu

    yield start
    for emu in started:
        if emu.process.poll() is None:
            emu.process.send_signal(signal.SIGINT)
            try:
                emu.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                emu.kill()
        emu._reader.join(timeout=2)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Generator[None, pytest.TestReport, pytest.TestReport]:
    report = yield
    started: list[RunningEmulator] = item.stash.get(_EMULATORS, [])
    for i, emu in enumerate(started):
        if (report.failed or emu.died) and not emu.reported:
            emu.reported = True
            state = (
                f"exited with status {emu.process.returncode}"
                if emu.died
                else "running"
                if emu.process.poll() is None
                else "stopped"
            )
            report.sections.append(
                (
                    f"sixpole-emu #{i} stderr ({emu.config}, {state}, {report.when})",
                    emu.stderr or "(nothing)",
                )
            )
    return report
