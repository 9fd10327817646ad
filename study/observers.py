"""Observers of a run, after pymoo's ``Callback`` and OpenMDAO's recorders: each gets the same fixed lifecycle.

``start(run)`` once before the first step; ``step(run)`` after every step (the driver has been told, the
step is ``run.last_step``, its history entry ``run.history[-1]``, its evaluations ``run.step_evaluations``,
columns by name (:meth:`~study.engine.Run.step_columns`); the workers may already be computing the next step);
then either ``finish(run)`` once after the last step, or ``stop(run, error)`` once if the run ends early
(Ctrl-C, a lost scheduler, a programming error). Observers are called in order, so the checkpoint, which
verifies a replay, comes first and nothing is written for a step it refuses.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import write_csv, write_text
from .results import export_csv

__all__ = [
    "CheckpointObserver",
    "HistoryObserver",
    "LogObserver",
    "ManifestObserver",
    "Observer",
    "ProgressObserver",
    "ReplayMismatch",
    "ResultsObserver",
    "default_observers",
    "now",
    "population_hash",
]


class ReplayMismatch(ValueError):
    """Replaying a run gave another population than its checkpoint recorded."""


def now() -> str:
    """The UTC time, ISO 8601, to the second."""
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def population_hash(x: np.ndarray) -> str:
    """16 hex digits of the SHA-256 of a population's designs (little-endian float64)."""
    return hashlib.sha256(np.ascontiguousarray(x, dtype="<f8").tobytes()).hexdigest()[:16]


class Observer:
    """Base class: every hook does nothing."""

    def start(self, run) -> None:
        """Before the first step."""

    def step(self, run) -> None:
        """After each step."""

    def finish(self, run) -> None:
        """After the last step."""

    def stop(self, run, error: BaseException) -> None:
        """When the run ends early with ``error``."""


class CheckpointObserver(Observer):
    """``checkpoint.json``: the hash of the population after every finished step. A continued run is replayed,
    and every replayed step must give the recorded population; the file is only extended, never rewritten
    with a replay's values, so a failed check fails again however often the run is resumed."""

    def __init__(self) -> None:
        self.expected: list[str] = []

    def _path(self, run) -> Path:
        return run.directory / "checkpoint.json"

    def start(self, run) -> None:
        """Before the first step."""
        path = self._path(run)
        self.expected = []
        if run.plan.state == "continue" and path.exists():
            try:
                self.expected = list(json.loads(path.read_text(encoding="utf-8"))["populations"])
            except (json.JSONDecodeError, KeyError, TypeError):
                raise ReplayMismatch(f"{path}: unreadable checkpoint; pass --restart to start the run over") from None

    def _write(self, run, hashes: list[str], finished: bool) -> None:
        record = {
            "generation": len(hashes),
            "populations": hashes,
            "evaluations": run.n_evaluations,
            "finished": finished,
            "time": now(),
        }
        write_text(self._path(run), json.dumps(record))

    def step(self, run) -> None:
        """After each step."""
        h = population_hash(run.last_step.population)
        g = run.last_step.generation
        if g <= len(self.expected):
            if self.expected[g - 1] != h:
                raise ReplayMismatch(
                    f"{run.directory}: replaying generation {g} gave another population than the checkpoint "
                    "(a change the run key does not cover?); pass --restart to start the run over"
                )
            return
        self.expected.append(h)
        self._write(run, self.expected, finished=False)

    def finish(self, run) -> None:
        """After the last step."""
        self._write(run, self.expected, finished=True)


def _csv_field(value) -> str:
    """A history value as pandas writes it: integers as such, floats in their shortest round-trip form, NaN as
    an empty field."""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return "" if np.isnan(value) else repr(float(value))
    text = str(value)
    return f'"{text}"' if any(c in text for c in ',"\n') else text


class HistoryObserver(Observer):
    """``history.csv``, rewritten (atomically) after every step; its text is built a row at a time."""

    def __init__(self) -> None:
        self._text = ""

    def start(self, run) -> None:
        """Before the first step."""
        self._text = ""

    def step(self, run) -> None:
        """After each step."""
        entry = run.history[-1]
        if not self._text:
            self._text = ",".join(entry) + "\n"
        self._text += ",".join(_csv_field(v) for v in entry.values()) + "\n"
        write_text(run.directory / "history.csv", self._text, durable=False)

    def finish(self, run) -> None:
        """After the last step."""
        write_text(run.directory / "history.csv", self._text)


class ManifestObserver(Observer):
    """``manifest.json``: written at the start ("running"), updated after every step (counts, generation)
    and at the end ("finished", or "interrupted" / "stopped" with the reason)."""

    def _write(self, run, status: str, reason: str | None = None) -> None:
        text = json.dumps(run.manifest(status, reason), indent=2)
        write_text(run.directory / "manifest.json", text, durable=status != "running")

    def start(self, run) -> None:
        """Before the first step."""
        self._write(run, "running")

    def step(self, run) -> None:
        """After each step."""
        self._write(run, "running")

    def finish(self, run) -> None:
        """After the last step."""
        self._write(run, "finished")

    def stop(self, run, error: BaseException) -> None:
        """When the run ends early."""
        if isinstance(error, KeyboardInterrupt):
            self._write(run, "interrupted", "interrupted (Ctrl-C)")
        else:
            self._write(run, "stopped", f"{type(error).__name__}: {error}")


class LogObserver(Observer):
    """``run.log``: time-stamped lines; a step where most designs failed is flagged; the traceback of an error
    that stopped the run."""

    def start(self, run) -> None:
        """Before the first step."""
        c = run.campaign
        run.log(
            f"start {c.name} ({run.plan.state}): {c.kind}"
            + (f" {c.algorithm}" if c.kind != "grid" else "")
            + f", seed {c.seed}, namespace {run.ctx.fingerprint()}"
        )
        if run.evaluator.damaged:
            run.log(f"WARNING: {run.evaluator.damaged} damaged store record(s) skipped; their designs are recomputed")

    def step(self, run) -> None:
        """After each step."""
        h = run.history[-1]
        run.log(
            f"generation {h['generation']}: {h['evaluations']} evaluations ({h['computed']} computed, "
            f"{h['cached']} from cache), feasible {h['feasible_share']:.0%}, hypervolume {h['hypervolume']:.4g}"
        )
        if h["failed_share"] > 0.5:
            run.log(
                f"WARNING: generation {h['generation']}: {h['failed_share']:.0%} of the designs failed; "
                f"commonest: {run.commonest_error(run.last_errors)}"
            )

    def finish(self, run) -> None:
        """After the last step."""
        run.log(
            f"finished: {run.n_evaluations} evaluations, {run.computed} computed, {run.cached} from cache; "
            f"{run.n_feasible} feasible, {run.n_failed} failed"
        )

    def stop(self, run, error: BaseException) -> None:
        """When the run ends early."""
        if isinstance(error, KeyboardInterrupt):
            run.log(f"interrupted at generation {run.generation}")
            return
        run.log(f"stopped at generation {run.generation}: {type(error).__name__}: {error}")
        run.log("".join(traceback.format_exception(error)).rstrip())


class ProgressObserver(Observer):
    """The progress line (:class:`study.progress.Progress`)."""

    def __init__(self, progress) -> None:
        self.progress = progress

    def step(self, run) -> None:
        """After each step."""
        self.progress.update(run)

    def finish(self, run) -> None:
        """After the last step."""
        self.progress.finish(run)


class ResultsObserver(Observer):
    """The run's results. ``evaluations.parquet`` (every evaluation) streams to disk as the steps finish: the
    rows are buffered up to ``row_group`` rows, then written as one Parquet row group to a hidden partial
    file, which is fsynced and renamed into place at the end, so the file is always a whole run's. Runs of at
    most ``csv_limit`` planned evaluations also get ``evaluations.csv``, converted from it at the end
    (:func:`study.results.export_csv`; larger ones: ``python -m study export RUN_DIR``). ``pareto.csv`` and
    ``references.csv`` are written at the end.

    Parameters
    ----------
    row_group : int; rows per Parquet row group
    csv_limit : int; the largest planned run that also writes ``evaluations.csv``
    """

    def __init__(self, row_group: int = 50_000, csv_limit: int = 200_000) -> None:
        self.row_group, self.csv_limit = row_group, csv_limit
        self._writer = None
        self._buffer: list[dict[str, np.ndarray]] = []  # steps' columns (Run.step_columns)
        self._buffered = 0

    @staticmethod
    def _partial(run, name: str) -> Path:
        return run.directory / f".{name}.partial"

    def start(self, run) -> None:
        """Before the first step: a fresh partial file (a continued run replays every step)."""
        self._close()
        self._buffer, self._buffered = [], 0
        self._partial(run, "evaluations.parquet").unlink(missing_ok=True)

    def _write_buffer(self, run) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not self._buffer:
            return
        columns = {name: np.concatenate([b[name] for b in self._buffer]) for name in self._buffer[0]}
        frame = pd.DataFrame(columns, copy=False)
        self._buffer, self._buffered = [], 0
        if self._writer is None:
            self._schema = pa.Schema.from_pandas(frame, preserve_index=False)
            self._writer = pq.ParquetWriter(self._partial(run, "evaluations.parquet"), self._schema)
        self._writer.write_table(pa.Table.from_pandas(frame, schema=self._schema, preserve_index=False))
        pa.default_memory_pool().release_unused()  # pyarrow's allocator keeps freed buffers otherwise

    def step(self, run) -> None:
        """After each step: the step's rows to the buffer, a row group to the partial file when it is full."""
        columns = run.step_evaluations
        self._buffer.append(columns)
        self._buffered += len(columns["generation"])
        if self._buffered >= self.row_group:
            self._write_buffer(run)

    def _close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def finish(self, run) -> None:
        """After the last step."""
        if self._writer is None and not self._buffer:  # no evaluation at all: an empty table with the columns
            self._buffer.append(run.step_columns(run.empty_step()))
        self._write_buffer(run)
        self._close()
        partial = self._partial(run, "evaluations.parquet")
        with open(partial, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(partial, run.directory / "evaluations.parquet")
        if run.planned_evaluations <= self.csv_limit:
            export_csv(run.directory)
        write_csv(run.directory / "pareto.csv", run.pareto)
        refs = pd.DataFrame([{"configuration": name} | values for name, values in run.references.items()])
        write_csv(run.directory / "references.csv", refs)

    def stop(self, run, error: BaseException) -> None:
        """When the run ends early: the partial file goes (resuming replays it)."""
        self._close()
        self._buffer, self._buffered = [], 0
        self._partial(run, "evaluations.parquet").unlink(missing_ok=True)


def default_observers(progress=None) -> list[Observer]:
    """Checkpoint, history, results, manifest, log and (if given) progress, in that order."""
    out = [CheckpointObserver(), HistoryObserver(), ResultsObserver(), ManifestObserver(), LogObserver()]
    if progress is not None:
        out.append(ProgressObserver(progress))
    return out
