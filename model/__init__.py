"""Physics of the 7-DOF ambulance with conventional or pitch-roll-interconnected hydro-pneumatic suspension.

Pure functions of parameters (numpy and scipy only). Start from :func:`model.paper.configuration` or build
:class:`Vehicle` / :class:`PRIHPS` and call :func:`conventional_model` / :func:`interconnected_model`, then
:class:`Evaluator` for the random-road indexes, :func:`modal_decomposition` for the modes and
:mod:`model.statics` for the static handling.
"""

from .comfort import ComfortPoint
from .errors import (
    AccumulatorBottomedOut,
    GasFullyCompressed,
    IntegrationFailed,
    ModelError,
    NoEquilibrium,
    UnstableSystem,
)
from .hydraulics import PRIHPS, Accumulator, Cylinder, Fluid, Pipe, paper_cylinders
from .indexes import INDEX_UNITS, Evaluation, Evaluator, evaluate
from .modal import MODE_LABELS, modal_decomposition
from .parameters import ParameterError
from .response import FrequencyGrid
from .road import ISO8608_CLASSES, RoadInput
from .statics import steady_roll, suspension_roll_moment
from .system import LinearModel, conventional_model, interconnected_model
from .vehicle import Vehicle

MODEL_VERSION = "1.4.0"
"""A label for people, recorded in each run's manifest. It decides nothing: run keys and cache namespaces derive
from the model's source, the libraries' versions and the resolved parameters (:mod:`study.common.provenance`)."""

__all__ = [
    "INDEX_UNITS",
    "ISO8608_CLASSES",
    "MODEL_VERSION",
    "MODE_LABELS",
    "PRIHPS",
    "Accumulator",
    "AccumulatorBottomedOut",
    "ComfortPoint",
    "Cylinder",
    "Evaluation",
    "Evaluator",
    "Fluid",
    "FrequencyGrid",
    "GasFullyCompressed",
    "IntegrationFailed",
    "LinearModel",
    "ModelError",
    "NoEquilibrium",
    "ParameterError",
    "Pipe",
    "RoadInput",
    "UnstableSystem",
    "Vehicle",
    "conventional_model",
    "evaluate",
    "interconnected_model",
    "modal_decomposition",
    "paper_cylinders",
    "steady_roll",
    "suspension_roll_moment",
]
