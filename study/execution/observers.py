"""Observers of a run, after pymoo's ``Callback`` and OpenMDAO's recorders: each gets the same fixed lifecycle and
frozen records, never the run itself.

``start(info)`` once before the first step (:class:`RunInfo`: what the run is); ``step(record)`` after every step
(:class:`StepRecord`: the step's generation, population, evaluations by column, history entry, counts and
manifest; the workers may already be computing the next step); then either ``finish(end)`` once after the last
step, or ``stop(end, error)`` once if the run ends early (Ctrl-C, a lost scheduler, a programming error), with
:class:`RunEnd` (the counts, the front, the manifest). Observers are called in order, so the checkpoint, which
verifies a replay, comes first and nothing is written for a step it refuses.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..common.atomic import write_csv, write_text
from ..common.results import export_csv

__all__ = [
    "CheckpointObserver",
    "HistoryObserver",
    "LogObserver",
    "ManifestObserver",
    "Observer",
    "ProgressObserver",
    "ReplayMismatch",
    "ResultsObserver",
    "RunEnd",
    "RunInfo",
    "StepRecord",
    "append_log",
    "default_observers",
    "now",
    "population_hash",
]


@dataclass(frozen=True)
class RunInfo:
    """What a run is, as its observers see it at the start.

    Attributes
    ----------
    directory : pathlib.Path; the run directory
    campaign : study.campaign.parse.Campaign
    state : str; "new", "continue" or "restart"
    namespace : str; the design namespace's fingerprint
    damaged : int; damaged store records skipped
    repaired : tuple of str; what was repaired in the stores' metadata, one message each
    total_steps : int; the driver's planned steps
    planned_evaluations : int; a grid's points, or population x generations
    references : mapping; the reference configurations' outputs, by name
    empty_evaluations : mapping of str to numpy.ndarray; the evaluations' columns, no rows
    manifest : mapping; the manifest at the start (status "running")
    started : float; :func:`time.perf_counter` at the run's start, s
    """

    directory: Path
    campaign: Any
    state: str
    namespace: str
    damaged: int
    repaired: tuple[str, ...]
    total_steps: int
    planned_evaluations: int
    references: Mapping[str, Mapping[str, float]]
    empty_evaluations: Mapping[str, np.ndarray]
    manifest: Mapping[str, Any]
    started: float


@dataclass(frozen=True)
class StepRecord:
    """One finished step (its arrays read-only).

    Attributes
    ----------
    generation : int; the step's number, from 1
    population : numpy.ndarray, shape (m, n_var); the driver's population after the step
    evaluations : mapping of str to numpy.ndarray, each (n,); the step's evaluations by column (the rows of
        ``evaluations.parquet``)
    errors : tuple of str; the step's error messages ("" if none)
    history : mapping; the step's history entry (the row of ``history.csv``)
    n_evaluations, n_failed, n_feasible : int; the run's so far
    computed, cached : int; designs computed by workers and taken from the stores so far, this invocation
    manifest : mapping; the manifest after the step (status "running")
    """

    generation: int
    population: np.ndarray
    evaluations: Mapping[str, np.ndarray]
    errors: tuple[str, ...]
    history: Mapping[str, float]
    n_evaluations: int
    n_failed: int
    n_feasible: int
    computed: int
    cached: int
    manifest: Mapping[str, Any]

    @property
    def commonest_error(self) -> str:
        """The step's most frequent error message and its count, or "-"."""
        from collections import Counter

        counts = Counter(e for e in self.errors if e)
        if not counts:
            return "-"
        message, n = counts.most_common(1)[0]
        return f"{message} ({n} times)"


@dataclass(frozen=True)
class RunEnd:
    """A run at its end (finished or stopped).

    Attributes
    ----------
    generation : int; finished steps
    n_evaluations, n_failed, n_feasible, computed, cached : int; as in :class:`StepRecord`
    pareto : pandas.DataFrame or None; the front (None when the run stopped early)
    manifest : mapping; the manifest with status "finished" (or "running" when the run stopped early: a
        stopping observer sets the status)
    """

    generation: int
    n_evaluations: int
    n_failed: int
    n_feasible: int
    computed: int
    cached: int
    pareto: pd.DataFrame | None
    manifest: Mapping[str, Any]


def append_log(directory: Path, line: str) -> None:
    """Append a time-stamped line to ``directory/run.log`` (never through a symbolic link)."""
    from ..common.safety import append_line

    append_line(Path(directory) / "run.log", f"{now()} {line}")


class ReplayMismatch(ValueError):
    """Replaying a run gave another population than its checkpoint recorded."""


def now() -> str:
    """The UTC time, ISO 8601, to the second."""
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def population_hash(x: np.ndarray) -> str:
    """16 hex digits of the SHA-256 of a population's designs (little-endian float64)."""
    return hashlib.sha256(np.ascontiguousarray(x, dtype="<f8").tobytes()).hexdigest()[:16]


class Observer:
    """Base class: every hook does nothing but :meth:`start`, which keeps the run's :class:`RunInfo` as
    ``self.info``."""

    info: RunInfo

    def start(self, info: RunInfo) -> None:
        """Before the first step."""
        self.info = info

    def step(self, record: StepRecord) -> None:
        """After each step."""

    def finish(self, end: RunEnd) -> None:
        """After the last step."""

    def stop(self, end: RunEnd, error: BaseException) -> None:
        """When the run ends early with ``error``."""


class CheckpointObserver(Observer):
    """``checkpoint.json``: the hash of the population after every finished step. A continued run is replayed,
    and every replayed step must give the recorded population; the file is only extended, never rewritten
    with a replay's values, so a failed check fails again however often the run is resumed."""

    def __init__(self) -> None:
        self.expected: list[str] = []

    def _path(self) -> Path:
        return self.info.directory / "checkpoint.json"

    def start(self, info: RunInfo) -> None:
        """Before the first step."""
        self.info = info
        path = self._path()
        self.expected = []
        if info.state == "continue" and path.exists():
            try:
                self.expected = list(json.loads(path.read_text(encoding="utf-8"))["populations"])
            except (OSError, ValueError, KeyError, TypeError):  # ValueError: JSONDecodeError, UnicodeDecodeError
                raise ReplayMismatch(f"{path}: unreadable checkpoint; pass --restart to start the run over") from None

    def _write(self, n_evaluations: int, finished: bool) -> None:
        record = {
            "generation": len(self.expected),
            "populations": self.expected,
            "evaluations": n_evaluations,
            "finished": finished,
            "time": now(),
        }
        write_text(self._path(), json.dumps(record))

    def step(self, record: StepRecord) -> None:
        """After each step."""
        h = population_hash(record.population)
        g = record.generation
        if g <= len(self.expected):
            if self.expected[g - 1] != h:
                raise ReplayMismatch(
                    f"{self.info.directory}: replaying generation {g} gave another population than the checkpoint "
                    "(a change the run key does not cover?); pass --restart to start the run over"
                )
            return
        self.expected.append(h)
        self._write(record.n_evaluations, finished=False)

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        self._write(end.n_evaluations, finished=True)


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

    def start(self, info: RunInfo) -> None:
        """Before the first step."""
        self.info = info
        self._text = ""

    def step(self, record: StepRecord) -> None:
        """After each step."""
        entry = record.history
        if not self._text:
            self._text = ",".join(entry) + "\n"
        self._text += ",".join(_csv_field(v) for v in entry.values()) + "\n"
        write_text(self.info.directory / "history.csv", self._text, durable=False)

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        write_text(self.info.directory / "history.csv", self._text)


class ManifestObserver(Observer):
    """``manifest.json``: written at the start ("running"), updated after every step (counts, generation)
    and at the end ("finished", or "interrupted" / "stopped" with the reason).

    A continued run whose manifest said "running" was killed (this process holds the directory's lock now):
    that is reported. A finished run whose replay is interrupted by Ctrl-C keeps its finished manifest: the
    results beside it are still that run's, whole (a replay changes none of them)."""

    def __init__(self) -> None:
        self._finished_text: str | None = None  # the manifest of the finished run being replayed

    def _write(self, manifest: Mapping[str, Any], **changes) -> None:
        manifest = dict(manifest, **changes)
        text = json.dumps(manifest, indent=2, default=dict)  # its nested mappings are read-only proxies
        write_text(self.info.directory / "manifest.json", text, durable=manifest["status"] != "running")

    def start(self, info: RunInfo) -> None:
        """Before the first step."""
        self.info = info
        self._finished_text = None
        path = info.directory / "manifest.json"
        if info.state == "continue" and path.exists():
            try:
                text = path.read_text(encoding="utf-8")
                status = json.loads(text).get("status")
            except (OSError, ValueError, AttributeError):
                text, status = None, None
            if status == "running":
                _warn(
                    info,
                    f"{info.directory}: the last run here was killed (status 'running', no live process); "
                    "continuing it",
                )
            elif status == "finished" and (info.directory / "evaluations.parquet").exists():
                self._finished_text = text
        self._write(info.manifest)

    def step(self, record: StepRecord) -> None:
        """After each step."""
        self._write(record.manifest)

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        self._write(end.manifest)

    def stop(self, end: RunEnd, error: BaseException) -> None:
        """When the run ends early."""
        if self._finished_text is not None and isinstance(error, KeyboardInterrupt):
            # a Ctrl-C in the replay of a finished run: its results stand (a failed replay check does not)
            write_text(self.info.directory / "manifest.json", self._finished_text)
            append_log(
                self.info.directory,
                f"the replay stopped ({type(error).__name__}); the finished run's manifest and results stand",
            )
            return
        if isinstance(error, KeyboardInterrupt):
            status, reason = "interrupted", "interrupted (Ctrl-C)"
        else:
            status, reason = "stopped", f"{type(error).__name__}: {error}"
        self._write(end.manifest, status=status, reason=reason, ended=now())


class LogObserver(Observer):
    """``run.log``: time-stamped lines; a step where most designs failed is flagged; the traceback of an error
    that stopped the run."""

    def _log(self, line: str) -> None:
        append_log(self.info.directory, line)

    def start(self, info: RunInfo) -> None:
        """Before the first step."""
        self.info = info
        c = info.campaign
        self._log(
            f"start {c.name} ({info.state}): {c.kind}"
            + (f" {c.algorithm}" if c.kind == "optimisation" else "")
            + f", seed {c.seed}, namespace {info.namespace}"
        )
        for message in info.repaired:
            _warn(info, message)
        if info.damaged:
            _warn(info, f"{info.damaged} damaged store record(s) skipped; their designs are recomputed")

    def step(self, record: StepRecord) -> None:
        """After each step."""
        h = record.history
        if self.info.campaign.kind == "sensitivity":  # a sample in batches: no front, no hypervolume
            self._log(
                f"batch {h['generation']}: {h['evaluations']} evaluations ({h['computed']} computed, "
                f"{h['cached']} from cache), failed {h['failed_share']:.0%}"
            )
        else:
            self._log(
                f"generation {h['generation']}: {h['evaluations']} evaluations ({h['computed']} computed, "
                f"{h['cached']} from cache), feasible {h['feasible_share']:.0%}, hypervolume {h['hypervolume']:.4g}"
            )
        if h["failed_share"] > 0.5:
            self._log(
                f"WARNING: generation {h['generation']}: {h['failed_share']:.0%} of the designs failed; "
                f"commonest: {record.commonest_error}"
            )

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        self._log(
            f"finished: {end.n_evaluations} evaluations, {end.computed} computed, {end.cached} from cache; "
            f"{end.n_feasible} feasible, {end.n_failed} failed"
        )

    def stop(self, end: RunEnd, error: BaseException) -> None:
        """When the run ends early."""
        if isinstance(error, KeyboardInterrupt):
            self._log(f"interrupted at generation {end.generation}")
            return
        self._log(f"stopped at generation {end.generation}: {type(error).__name__}: {error}")
        self._log("".join(traceback.format_exception(error)).rstrip())


def _warn(info: RunInfo, message: str) -> None:
    """Damage found: one line on the terminal (standard error) and a WARNING line in ``run.log``."""
    import sys

    print(f"warning: {info.campaign.name}: {message}", file=sys.stderr, flush=True)
    append_log(info.directory, f"WARNING: {message}")


class ProgressObserver(Observer):
    """The progress line (:class:`study.execution.progress.Progress`)."""

    def __init__(self, progress) -> None:
        self.progress = progress

    def step(self, record: StepRecord) -> None:
        """After each step."""
        self.progress.update(self.info, record)

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        self.progress.finish(self.info, end)


class ResultsObserver(Observer):
    """The run's results. ``evaluations.parquet`` (every evaluation) streams to disk as the steps finish: the
    rows are buffered up to ``row_group`` rows, then written as one Parquet row group to a hidden partial
    file, which is fsynced and renamed into place at the end, so the file is always a whole run's. Runs of at
    most ``csv_limit`` planned evaluations also get ``evaluations.csv``, converted from it at the end
    (:func:`study.common.results.export_csv`; larger ones: ``python -m study export RUN_DIR``). ``pareto.csv`` and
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

    def _partial(self, name: str) -> Path:
        return self.info.directory / f".{name}.partial"

    def start(self, info: RunInfo) -> None:
        """Before the first step: a fresh partial file (a continued run replays every step)."""
        self.info = info
        self._close()
        self._buffer, self._buffered = [], 0
        self._partial("evaluations.parquet").unlink(missing_ok=True)

    def _write_buffer(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not self._buffer:
            return
        columns = {name: np.concatenate([b[name] for b in self._buffer]) for name in self._buffer[0]}
        frame = pd.DataFrame(columns, copy=False)
        self._buffer, self._buffered = [], 0
        if self._writer is None:
            self._schema = pa.Schema.from_pandas(frame, preserve_index=False)
            self._writer = pq.ParquetWriter(self._partial("evaluations.parquet"), self._schema)
        self._writer.write_table(pa.Table.from_pandas(frame, schema=self._schema, preserve_index=False))
        pa.default_memory_pool().release_unused()  # pyarrow's allocator keeps freed buffers otherwise

    def step(self, record: StepRecord) -> None:
        """After each step: the step's rows to the buffer, a row group to the partial file when it is full."""
        columns = record.evaluations
        self._buffer.append(columns)
        self._buffered += len(columns["generation"])
        if self._buffered >= self.row_group:
            self._write_buffer()

    def _close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def finish(self, end: RunEnd) -> None:
        """After the last step."""
        info = self.info
        if self._writer is None and not self._buffer:  # no evaluation at all: an empty table with the columns
            self._buffer.append(info.empty_evaluations)
        self._write_buffer()
        self._close()
        partial = self._partial("evaluations.parquet")
        with open(partial, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(partial, info.directory / "evaluations.parquet")
        if info.planned_evaluations <= self.csv_limit:
            export_csv(info.directory)
        write_csv(info.directory / "pareto.csv", end.pareto)
        refs = pd.DataFrame([{"configuration": name} | dict(values) for name, values in info.references.items()])
        write_csv(info.directory / "references.csv", refs)

    def stop(self, end: RunEnd, error: BaseException) -> None:
        """When the run ends early: the partial file goes (resuming replays it)."""
        self._close()
        self._buffer, self._buffered = [], 0
        self._partial("evaluations.parquet").unlink(missing_ok=True)


def default_observers(progress=None) -> list[Observer]:
    """Checkpoint, history, results, manifest, log and (if given) progress, in that order."""
    out = [CheckpointObserver(), HistoryObserver(), ResultsObserver(), ManifestObserver(), LogObserver()]
    if progress is not None:
        out.append(ProgressObserver(progress))
    return out
