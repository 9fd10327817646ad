"""Declared, validated physical parameters.

Every physical input of the model is a field of a frozen dataclass declared with :func:`quantity`, which
records its SI unit, its allowed interval and a one-line description. :class:`ParameterSet` checks every
field on construction and raises :class:`ParameterError` naming the owner, the field, the value, the unit and
the allowed interval.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

__all__ = ["ParameterError", "ParameterSet", "describe", "quantity"]


class ParameterError(ValueError):
    """A physical parameter is outside the interval its declaration allows.

    Attributes
    ----------
    field : str or None; the name of the offending field, where one field is to blame
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


def quantity(
    default: float,
    unit: str,
    description: str,
    *,
    low: float = 0.0,
    high: float = math.inf,
    low_inclusive: bool = False,
    high_inclusive: bool = True,
) -> Any:
    """Declare a scalar physical parameter of a :class:`ParameterSet`.

    Parameters
    ----------
    default : float
        Default value, in ``unit``.
    unit : str
        SI unit, e.g. ``"kg"``, ``"N m/rad"``, ``"m^3/Pa"``; ``"1"`` for dimensionless.
    description : str
        One line saying what the value is.
    low, high : float
        Allowed interval bounds.
    low_inclusive, high_inclusive : bool
        Whether the bounds themselves are allowed. By default a parameter must be strictly positive.
    """
    return dataclasses.field(
        default=default,
        metadata={
            "unit": unit,
            "description": description,
            "low": low,
            "high": high,
            "low_inclusive": low_inclusive,
            "high_inclusive": high_inclusive,
        },
    )


def _interval(meta: dict[str, Any]) -> str:
    left = "[" if meta["low_inclusive"] else "("
    right = "]" if meta["high_inclusive"] and math.isfinite(meta["high"]) else ")"
    return f"{left}{meta['low']:g}, {meta['high']:g}{right}"


class ParameterSet:
    """Base class for frozen dataclasses of declared quantities; validates on construction."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            meta = f.metadata
            if "unit" not in meta:
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(
                    f"{owner}.{f.name} must be a real number in {meta['unit']}; got {value!r} "
                    f"of type {type(value).__name__}",
                    f.name,
                )
            value = float(value)
            ok = math.isfinite(value)
            if ok:
                low, high = meta["low"], meta["high"]
                ok = (value >= low if meta["low_inclusive"] else value > low) and (
                    value <= high if meta["high_inclusive"] else value < high
                )
            if not ok:
                raise ParameterError(
                    f"{owner}.{f.name} = {value:g} {meta['unit']} is not allowed; expected a finite value "
                    f"in {_interval(meta)} {meta['unit']} ({meta['description']})",
                    f.name,
                )
            object.__setattr__(self, f.name, value)
        self._check()

    def _check(self) -> None:
        """Cross-field checks; subclasses override and raise :class:`ParameterError`."""

    def replace(self, **changes: Any) -> ParameterSet:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


def describe(params: ParameterSet) -> list[tuple[str, float, str, str]]:
    """List ``(name, value, unit, description)`` for every declared quantity of ``params``."""
    rows = []
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        if "unit" in f.metadata:
            rows.append((f.name, getattr(params, f.name), f.metadata["unit"], f.metadata["description"]))
    return rows
