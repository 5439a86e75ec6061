"""sixpole: multi-mass elastic drive trains as chains of six-pole components (Lutskiv and
Stasenko, 1993), the C library from Python.

    import sixpole
    plant = sixpole.load("examples/two-mass.yaml")       # the C reader: file:line: key
    run = plant.simulate(u)                               # u: (steps, n) torques, N m
    run.t, run.w, run.M, run.Mc                           # (steps + 1, n) each

The same library as sixpole-sim, sixpole-emu and the firmware: the exact zero-order-hold
discretisation, the fixed-step kernel in double or float, the closed-form transient
functions; simulate() is `sixpole-sim run` bit for bit. Errors derive from sixpole.Error
(see sixpole.errors).
"""

from __future__ import annotations

from sixpole._core import MAX_MASSES
from sixpole.discrete import Discrete, Run, Sample
from sixpole.errors import (
    DiscretisationError,
    Error,
    ParameterError,
    PlantFileError,
    StabilityWarning,
)
from sixpole.plant import DEFAULT_SECTIONS, Mass, Mode, Plant, load, read_section

__all__ = [
    "DEFAULT_SECTIONS",
    "MAX_MASSES",
    "Discrete",
    "DiscretisationError",
    "Error",
    "Mass",
    "Mode",
    "ParameterError",
    "Plant",
    "PlantFileError",
    "Run",
    "Sample",
    "StabilityWarning",
    "load",
    "read_section",
]
__version__ = "0.1.0"
