"""Example drive controllers. Each is a class with reset() and update(setpoint, sample)
(the sixpole_hil.loop.Controller protocol), so the same object runs over CAN and in the
offline closed loop, and each module runs as a script against the emulator:

    python -m sixpole_hil.controllers.pi --help
    python -m sixpole_hil.controllers.damped --help
"""

from __future__ import annotations

from typing import Any

__all__ = ["ActiveDampingController", "PiSpeedController"]


def __getattr__(name: str) -> Any:
    # Imported on first use, so `python -m sixpole_hil.controllers.pi` does not find its
    # own module already loaded by the package.
    if name == "PiSpeedController":
        from sixpole_hil.controllers.pi import PiSpeedController

        return PiSpeedController
    if name == "ActiveDampingController":
        from sixpole_hil.controllers.damped import ActiveDampingController

        return ActiveDampingController
    raise AttributeError(name)
