"""Exceptions raised by sixpole_hil. Catch SixpoleHilError for all of them."""

from __future__ import annotations


class SixpoleHilError(Exception):
    """Base class of every error this package raises."""


class DbcError(SixpoleHilError):
    """The DBC lacks a message or signal the client needs, or could not be produced."""


class EmulatorTimeout(SixpoleHilError):
    """The emulator did not answer in time (wrong interface, wrong mode, or it stopped)."""


class EmulatorStartError(SixpoleHilError):
    """sixpole-emu exited or never reported that it was ready."""


class PlantFileError(SixpoleHilError):
    """A plant file could not be read; the message names the file and the key."""
