"""The exceptions and warnings of sixpole, one small tree:

    Error                     catch this for every error of the package
    +-- PlantFileError        a plant file the C reader refused: .path, .line, .key, and
    |                         .mass, .param when the problem is a mass's parameter
    +-- ParameterError        a plant built in code that the library refuses: .mass
    |                         (1-based, 0 when no mass is at fault) and .param
    +-- DiscretisationError   the library could not discretise a valid plant (overflow)
    StabilityWarning          the discretised plant has a pole on or outside the unit
                              circle (float rounding, or the component-wise scheme)

Every message is the C library's or the C reader's diagnosis, ready to print. Arguments
that are wrong whatever the plant (an array of the wrong shape, an unknown method) raise
ValueError or TypeError.
"""

from __future__ import annotations

import re
from pathlib import Path


class Error(Exception):
    """Base class of every error this package raises."""


# The reader's messages are "file:line: key: [mass i ('name'): ]problem" (plantfile.h);
# a key is a dotted path such as masses[2].inertia or can.bitrate.
_LOCATED = re.compile(
    r"(?P<line>\d+): "
    r"(?:(?P<key>[A-Za-z_]\w*(?:\[\d+\])?(?:\.[A-Za-z_]\w*(?:\[\d+\])?)*): )?"
    r"(?:mass (?P<mass>\d+) \('(?P<name>[^']*)'\)[:,] )?"
    r"(?P<problem>.*)",
    re.DOTALL,
)
_MASS_KEY = re.compile(r"masses\[(?P<index>\d+)\](?:\.(?P<param>[A-Za-z_]\w*))?")


class PlantFileError(Error):
    """A plant file that the C reader refused. The message is the reader's, naming the
    file, the line and the key (`plant.yaml:7: masses[2].inertia: mass 2 ('load'):
    inertia must be positive (got -0.5)`); the parts are attributes too:

    - path: the file as given; line: 1-based, or None (a file that cannot be opened);
    - key: the key at fault (`step`, `masses[2].inertia`, `can`), or None;
    - mass: the mass the key belongs to (1-based), or None; param: the mass's key
      (`inertia`, `gear`, `parent`, or an unknown key as written), or None;
    - problem: what is wrong, the message after the location.
    """

    def __init__(self, message: str, path: str | Path) -> None:
        super().__init__(message)
        self.path = Path(path)
        self.line: int | None = None
        self.key: str | None = None
        self.mass: int | None = None
        self.param: str | None = None
        self.problem = message
        prefix = f"{path}:"
        if message.startswith(prefix):
            located = _LOCATED.fullmatch(message[len(prefix) :])
            if located is not None:
                self.line = int(located["line"])
                self.key = located["key"]
                self.problem = located["problem"]
                if located["mass"] is not None:
                    self.mass = int(located["mass"])
            elif message[len(prefix) :].startswith(" "):
                self.problem = message[len(prefix) + 1 :]
        if self.key is not None:
            in_mass = _MASS_KEY.fullmatch(self.key)
            if in_mass is not None:
                self.mass = int(in_mass["index"]) if self.mass is None else self.mass
                self.param = in_mass["param"]


class ParameterError(Error, ValueError):
    """The library refused a plant built in code: mass is the 1-based mass at fault (0
    when the problem is not one mass's, as for the step), param the parameter's name as
    the library spells it (`inertia`, `stiffness`, `damping`, `friction`, `gear`,
    `parent`, `step`, `count`)."""

    def __init__(self, message: str, mass: int, param: str) -> None:
        super().__init__(message)
        self.mass = mass
        self.param = param


class DiscretisationError(Error):
    """The library could not discretise a valid plant (the matrix exponential overflowed:
    a step far too long for the plant's fastest mode)."""


class StabilityWarning(UserWarning):
    """The discretised plant has a pole on or outside the unit circle: in float, rounding
    moved a lightly damped pole there, or the component-wise scheme is unstable at this
    step. The plant is usable; long runs may grow."""
