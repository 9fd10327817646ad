"""Designs evaluated over a sample of uncertain operating parameters (:mod:`study.campaign.uncertainty`), and the
statistics of their indexes.

:func:`evaluate_over` evaluates design vectors (and the ACS) at every sample point: the point's vehicle
overrides and gas temperature make a base of their own (``gas_temperature``: the designs' accumulators, stated
as charged, at the point's temperature, :meth:`model.Accumulator.at_gas_temperature`), and the designs go
through ``evaluate``: the batched evaluator
(:func:`study.execution.vectorised.evaluate_designs`, which the API and the command line pass), or by default
:meth:`~study.campaign.design.DesignContext.evaluate` design by design (the same outputs, slower).
:func:`summarise` gives per index the mean and the 5-95 % band, per constraint bound the probability that it is
violated, and the probability that an accumulator reaches its gas law's limit (its gas compressed to nothing,
or its diaphragm bottomed out): a failed evaluation counts as a violation of every bound.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
import pandas as pd

from .design import FAILURES, BaseConfig, DesignContext
from .uncertainty import Uncertain, gas_temperature, operating_point

__all__ = ["GAS_LIMIT_ERRORS", "Evaluate", "evaluate_over", "per_design", "summarise"]

Evaluate = Callable[[DesignContext, np.ndarray], tuple[np.ndarray, list[str]]]


def per_design(ctx: DesignContext, xs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The outputs (n, n_out) and error messages of the designs ``xs`` (n, n_var), one
    :meth:`~study.campaign.design.DesignContext.evaluate` each."""
    out = [ctx.evaluate(x) for x in np.asarray(xs, dtype=float)]
    values = np.array([v for v, _ in out]).reshape(len(out), len(ctx.columns))
    return values, [e for _, e in out]


GAS_LIMIT_ERRORS = ("GasFullyCompressed", "AccumulatorBottomedOut")


def evaluate_over(
    base: BaseConfig,
    variables: tuple[str, ...],
    designs: np.ndarray,
    entries: Sequence[Uncertain],
    points: np.ndarray,
    reference: str | None = "acs",
    evaluate: Evaluate = per_design,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The outputs of ``designs`` (and of the ``reference`` configuration) at every sample point.

    Parameters
    ----------
    base : BaseConfig; the campaign's (without scenarios)
    variables : tuple of str; the design variables, in the designs' column order
    designs : numpy.ndarray, shape (n_designs, n_var); physical units
    entries : sequence of Uncertain
    points : numpy.ndarray, shape (n_points, len(entries)); :func:`study.campaign.uncertainty.sample`
    reference : str or None; a paper configuration evaluated as one more design (last), or None
    evaluate : callable ``(ctx, xs) -> (values, errors)``; :func:`per_design`, or the batched evaluator

    Returns
    -------
    values : numpy.ndarray, shape (n_points, n_designs (+ 1), n_out); NaN where an evaluation failed
    errors : numpy.ndarray of str, shape (n_points, n_designs (+ 1)); "" where none
    columns : tuple of str; the outputs, in ``values``' last axis order
    """
    designs = np.asarray(designs, dtype=float).reshape(len(designs), len(variables))
    vehicle = base.vehicle_parameters()
    n_rows = len(designs) + (reference is not None)
    values, errors, columns = None, np.full((len(points), n_rows), "", dtype=object), ()
    for j, point in enumerate(np.asarray(points, dtype=float)):
        at = replace(
            base,
            vehicle=dict(base.vehicle) | operating_point(vehicle, entries, point),
            gas_temperature=gas_temperature(entries, point, base.gas_temperature),
        )
        ctx = DesignContext(at, variables)
        if values is None:
            columns = ctx.columns
            values = np.full((len(points), n_rows, len(columns)), np.nan)
        got, errs = evaluate(ctx, designs)
        values[j, : len(designs)] = got
        errors[j, : len(designs)] = errs
        if reference is not None:
            try:
                out = ctx.reference(reference)
                values[j, -1] = [out[c] for c in columns]
            except FAILURES as error:
                errors[j, -1] = f"{type(error).__name__}: {error}"
    if values is None:
        values = np.empty((0, n_rows, 0))
    return values, errors, columns


def summarise(
    values: np.ndarray, errors: np.ndarray, columns: Sequence[str], indexes: Sequence[str], bounds: Sequence = ()
) -> pd.DataFrame:
    """Statistics over the sample of one design's outputs.

    Parameters
    ----------
    values : numpy.ndarray, shape (n_points, n_out); the design's outputs at each sample point
    errors : sequence of str, length n_points
    columns : sequence of str; the outputs' names
    indexes : sequence of str; the outputs summarised
    bounds : sequence of objects with ``index``, ``side`` ("upper" or "lower") and ``value``; the constraints

    Returns
    -------
    pandas.DataFrame
        One row per index: ``index``, ``samples``, ``failed`` (share of the points), ``mean``, ``p05``,
        ``p95`` (over the points that did not fail), ``p_violation`` (the probability that one of the index's
        bounds is violated, a failed point counting as violated; NaN without a bound), ``gas_limit`` (share
        of the points where an accumulator reached its gas law's limit).
    """
    values = np.asarray(values, dtype=float)
    failed = np.array([bool(e) for e in errors])
    gas = np.array([any(e.startswith(k) for k in GAS_LIMIT_ERRORS) for e in errors])
    rows = []
    for index in indexes:
        y = values[:, list(columns).index(index)]
        ok = np.isfinite(y) & ~failed
        row = {
            "index": index,
            "samples": len(y),
            "failed": float(np.mean(~ok)) if len(y) else np.nan,
            "mean": float(np.mean(y[ok])) if ok.any() else np.nan,
            "p05": float(np.quantile(y[ok], 0.05)) if ok.any() else np.nan,
            "p95": float(np.quantile(y[ok], 0.95)) if ok.any() else np.nan,
            "p_violation": np.nan,
            "gas_limit": float(np.mean(gas)) if len(y) else np.nan,
        }
        mine = [b for b in bounds if b.index == index]
        if mine:
            violated = ~ok
            for b in mine:
                with np.errstate(invalid="ignore"):
                    violated = violated | ((y > b.value) if b.side == "upper" else (y < b.value))
            row["p_violation"] = float(np.mean(violated))
        rows.append(row)
    return pd.DataFrame(rows)
