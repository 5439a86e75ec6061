"""sixpole_hil: drive controllers against the sixpole emulator over SocketCAN.

The pieces:
- `EmulatorClient` talks to a running `sixpole-emu` through the DBC it exports, and
  `sixpole_hil.dbc.Layout` reads that DBC (outputs, factors, units) for every other part;
- `sixpole_hil.controllers` holds example drive controllers (`pi`, `damped`), each a
  class usable over CAN and in the offline closed loop of `sixpole_hil.offline`;
- `sixpole_hil.plot` draws `sixpole-sim` output and `candump -L` logs;
- the pytest plugin (`sixpole_hil.pytest_plugin`) provides the fixtures `vcan_channel`,
  `sixpole_build` and `emulator`;
- errors derive from `SixpoleError` (`sixpole_hil.errors` shows the tree).
"""

from __future__ import annotations

from sixpole_hil.client import EmulatorClient, Sample, Status
from sixpole_hil.dbc import Layout, OutputSignal, dbc_from_string, find_emulator, load_dbc
from sixpole_hil.errors import (
    BusError,
    ClientStateError,
    DataFileError,
    DbcError,
    DriveSetupError,
    EmulatorNotFoundError,
    EmulatorStartError,
    EmulatorTimeout,
    NoOscillationError,
    OdriveError,
    PlantFileError,
    SixpoleError,
)
from sixpole_hil.plant import Plant, read_plant

__all__ = [
    "BusError",
    "ClientStateError",
    "DataFileError",
    "DbcError",
    "DriveSetupError",
    "EmulatorClient",
    "EmulatorNotFoundError",
    "EmulatorStartError",
    "EmulatorTimeout",
    "Layout",
    "NoOscillationError",
    "OdriveError",
    "OutputSignal",
    "Plant",
    "PlantFileError",
    "Sample",
    "SixpoleError",
    "Status",
    "dbc_from_string",
    "find_emulator",
    "load_dbc",
    "read_plant",
]
__version__ = "0.1.0"
