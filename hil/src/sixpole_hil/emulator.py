"""Running sixpole-emu as a child process: start it, wait for `sixpole-emu: ready`, stop it
with SIGINT and read its --stats-json."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cantools.database.can import Database

from sixpole_hil.client import EmulatorClient
from sixpole_hil.dbc import check_emulator, load_dbc
from sixpole_hil.errors import EmulatorStartError

READY_PREFIX = "sixpole-emu: ready"


class RunningEmulator:
    """A sixpole-emu process started by the `emulator` fixture."""

    def __init__(
        self,
        process: subprocess.Popen[str],
        config: Path,
        binary: Path,
        channel: str,
        stats_path: Path,
        command: list[str],
    ) -> None:
        self.process = process
        self.config = config
        self.binary = binary
        self._dbc: Database | None = None
        self.channel = channel
        self.stats_path = stats_path
        self.command = command
        self._stderr: list[str] = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._reader.start()
        self.stats: dict[str, Any] | None = None
        self.stopped = False
        self.reported = False  # stderr already added to a report of this test

    def _read_stderr(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self._stderr.append(line)
            if line.startswith(READY_PREFIX):
                self._ready.set()
        self._ready.set()  # EOF: wake the waiter so it can see the exit

    @property
    def dbc(self) -> Database:
        """The DBC of the native profile this emulator speaks, read from `sixpole-emu dbc`
        on first use (a cia402 drive has none: DbcError naming `sixpole-emu eds`)."""
        if self._dbc is None:
            self._dbc = load_dbc(self.config, self.binary)
        return self._dbc

    @property
    def stderr(self) -> str:
        """Everything the emulator wrote to stderr so far."""
        return "".join(self._stderr)

    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(x.startswith(READY_PREFIX) for x in self._stderr):
            if self.process.poll() is not None and not self._reader.is_alive():
                raise EmulatorStartError(
                    f"sixpole-emu exited with status {self.process.returncode} before it was "
                    f"ready ({' '.join(self.command)}); its stderr:\n{self.stderr}"
                )
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.kill()
                raise EmulatorStartError(
                    f"sixpole-emu did not print '{READY_PREFIX}' within {timeout_s:g} s "
                    f"({' '.join(self.command)}); its stderr:\n{self.stderr}"
                )
            self._ready.wait(min(remaining, 0.05))

    def client(self, **kwargs: Any) -> EmulatorClient:
        """An EmulatorClient for this emulator (not yet open: use it in a with block)."""
        return EmulatorClient(self.dbc, self.channel, **kwargs)

    @property
    def died(self) -> bool:
        return not self.stopped and self.process.poll() is not None

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self._reader.join(timeout=2)

    def stop(self, timeout_s: float = 10.0) -> dict[str, Any]:
        """Stops the emulator with SIGINT and returns its --stats-json as a dict. Raises
        EmulatorStartError (with its stderr) when it had died or wrote no statistics."""
        if self.stats is not None:
            return self.stats
        was_running = self.process.poll() is None
        if was_running:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
                raise EmulatorStartError(
                    f"sixpole-emu did not stop within {timeout_s:g} s of SIGINT; "
                    f"its stderr:\n{self.stderr}"
                ) from None
        self._reader.join(timeout=2)
        self.stopped = True
        if not was_running:
            raise EmulatorStartError(
                f"sixpole-emu had already exited with status {self.process.returncode}; "
                f"its stderr:\n{self.stderr}"
            )
        try:
            self.stats = json.loads(self.stats_path.read_text())
        except (OSError, ValueError) as exc:
            raise EmulatorStartError(
                f"sixpole-emu wrote no readable --stats-json ({exc}); exit status "
                f"{self.process.returncode}; its stderr:\n{self.stderr}"
            ) from exc
        return self.stats


DBC_TOOL_ENV = "SIXPOLE_DBC_TOOL"
DBC_TOOL = "sixpole-dbc-table"


def dbc_tool() -> Path | None:
    """The DBC reader sixpole-emu runs for profile dbc: $SIXPOLE_DBC_TOOL, else
    sixpole-dbc-table on PATH, else the one installed beside this Python (a virtual
    environment's bin/, which need not be on PATH); None when there is none."""
    env = os.environ.get(DBC_TOOL_ENV)
    if env:
        return Path(env)
    on_path = shutil.which(DBC_TOOL)
    if on_path:
        return Path(on_path)
    beside = Path(sys.executable).parent / DBC_TOOL
    return beside if beside.is_file() and os.access(beside, os.X_OK) else None


def emulator_environment() -> dict[str, str]:
    """The environment for a sixpole-emu child: this one, with SIXPOLE_DBC_TOOL pointing at
    the DBC reader when it is found only beside this Python."""
    env = dict(os.environ)
    tool = dbc_tool()
    if DBC_TOOL_ENV not in env and tool is not None and shutil.which(DBC_TOOL) is None:
        env[DBC_TOOL_ENV] = str(tool)
    return env


def start_emulator(
    binary: str | os.PathLike[str],
    config: str | os.PathLike[str],
    *extra_args: str,
    mode: str = "lockstep",
    channel: str = "vcan0",
    stats_path: str | os.PathLike[str],
    ready_timeout_s: float = 20.0,
    on_start: Callable[[RunningEmulator], object] | None = None,
) -> RunningEmulator:
    """Starts `sixpole-emu run CONFIG --mode MODE --stats-json FILE --interface CHANNEL
    EXTRA...` (no --interface when EXTRA has one) and returns once it is ready. Raises
    EmulatorNotFoundError when `binary` is missing and EmulatorStartError with its stderr
    when it exits first (an invalid CONFIG names the file, line and key) or takes too
    long. `on_start` sees the process before the wait, so a caller can still clean up
    after a failure."""
    binary = check_emulator(binary)
    config = Path(config)
    command = [str(binary), "run", str(config), "--mode", mode, "--stats-json", str(stats_path)]
    if "--interface" not in extra_args:
        command += ["--interface", channel]
    command += [str(a) for a in extra_args]
    process = subprocess.Popen(
        command,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=emulator_environment(),
    )
    emu = RunningEmulator(process, config, binary, channel, Path(stats_path), command)
    if on_start is not None:
        on_start(emu)
    emu.wait_ready(ready_timeout_s)
    return emu
