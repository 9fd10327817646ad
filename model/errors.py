"""Domain exceptions: the ways a physically valid request can have no answer.

A design study treats exactly these (and :class:`~model.parameters.ParameterError`, an invalid parameter) as a
*failed design*: the design is recorded with NaN outputs and the message, and counts as infeasible. Any other
exception is a programming error and must stop a study. Every class subclasses :class:`ModelError`, which
subclasses ``ValueError`` so that callers that predate it keep working.
"""

from __future__ import annotations

__all__ = [
    "AccumulatorBottomedOut",
    "GasFullyCompressed",
    "IntegrationFailed",
    "ModelError",
    "NoEquilibrium",
    "UnstableSystem",
]


class ModelError(ValueError):
    """A valid design whose requested response does not exist (base class of the model's domain failures)."""


class UnstableSystem(ModelError):
    """The linearised system has an eigenvalue with a non-negative real part."""


class AccumulatorBottomedOut(ModelError):
    """An accumulator's diaphragm bottomed out: more fluid was drawn than it holds at the mean pressure."""


class GasFullyCompressed(ModelError):
    """More fluid was pushed into an accumulator than it holds gas: the gas law has no volume left and the
    circuits lock."""


class NoEquilibrium(ModelError):
    """A static equilibrium (or a capacity meeting a static requirement) does not exist or was not found."""


class IntegrationFailed(ModelError):
    """A time integration did not reach the end of its window."""
