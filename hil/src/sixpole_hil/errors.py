"""The exceptions of sixpole_hil, one small tree in the manner of python-can's CanError:

    SixpoleError                  catch this for every error of the package
    +-- EmulatorNotFoundError     no sixpole-emu executable where it was looked for
    +-- EmulatorStartError        sixpole-emu exited, or never said it was ready
    +-- EmulatorTimeout           no answer from a running sixpole-emu in time
    +-- DbcError                  the DBC is invalid or lacks what the protocol names
    +-- BusError                  the CAN interface cannot be opened or written
    +-- ClientStateError          an EmulatorClient used before open() / outside `with`
    +-- PlantFileError            a plant file that cannot be read (file and key named)
    +-- DataFileError             a CSV or CAN log that cannot be read (file and line named)
    +-- DriveSetupError           a CANopen drive refused its set-up (abort code named)
    +-- NoOscillationError        a signal with no oscillation to measure (also a ValueError)
    +-- OdriveError               the emulator's ODrive profile did not answer as CANSimple says

Arguments that are wrong whatever the outside world does (a mass number out of range, a
negative gain) raise ValueError, as python-can does.
"""

from __future__ import annotations

import sixpole


class SixpoleError(Exception):
    """Base class of every error this package raises."""


class EmulatorNotFoundError(SixpoleError):
    """The sixpole-emu executable is missing; the message says where it was looked for and
    how to build it."""


class EmulatorStartError(SixpoleError):
    """sixpole-emu exited or never reported that it was ready (its stderr is included)."""


class EmulatorTimeout(SixpoleError):
    """The emulator did not answer in time (wrong interface, wrong mode, or it stopped)."""


class DbcError(SixpoleError):
    """The DBC is not valid, lacks a message or signal the protocol names, or sixpole-emu
    rejected the configuration it was asked to export."""


class BusError(SixpoleError):
    """The CAN interface could not be opened, or a frame could not be sent."""


class ClientStateError(SixpoleError):
    """An EmulatorClient was used while it is not open."""


class PlantFileError(SixpoleError, sixpole.PlantFileError):
    """A plant file could not be read: the C reader's message, naming the file, the line,
    the key and the mass (the attributes of sixpole.PlantFileError)."""


class DataFileError(SixpoleError):
    """A CSV file or CAN log could not be read; the message names the file and line."""


class DriveSetupError(SixpoleError):
    """A CANopen drive (the cia402 profile) answered the set-up with an SDO abort, or did
    not reach the power state it was commanded to."""


class NoOscillationError(SixpoleError, ValueError):
    """A signal holds no oscillation that a frequency and damping could be measured from."""


class OdriveError(SixpoleError):
    """The virtual ODrive did not answer as the protocol says (no heartbeat, no encoder
    estimates after a command, the axis not in closed loop)."""
