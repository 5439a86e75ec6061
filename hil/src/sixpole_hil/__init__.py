"""sixpole_hil: drive controllers against the sixpole emulator over SocketCAN.

The pieces:
- `EmulatorClient` talks to a running `sixpole-emu` through the DBC it exports;
- `sixpole_hil.controllers` holds example drive controllers (`pi`, `damped`), each a
  class usable over CAN and in the offline closed loop of `sixpole_hil.offline`;
- `sixpole_hil.plot` draws `sixpole-sim` output and `candump -L` logs;
- the pytest plugin (`sixpole_hil.pytest_plugin`) provides the fixtures `vcan_channel`,
  `sixpole_build` and `emulator`.
"""

from __future__ import annotations

from sixpole_hil.client import EmulatorClient, Sample, Status, load_dbc
from sixpole_hil.errors import (
    DbcError,
    EmulatorStartError,
    EmulatorTimeout,
    PlantFileError,
    SixpoleHilError,
)
from sixpole_hil.plant import Plant, read_plant

__all__ = [
    "DbcError",
    "EmulatorClient",
    "EmulatorStartError",
    "EmulatorTimeout",
    "Plant",
    "PlantFileError",
    "Sample",
    "SixpoleHilError",
    "Status",
    "load_dbc",
    "read_plant",
]
__version__ = "0.1.0"
