"""Loading a finished (or interrupted) run back as pandas DataFrames."""

from __future__ import annotations

import functools
import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .safety import creation_mode

__all__ = [
    "RunFileError",
    "RunResults",
    "effective_status",
    "evaluations_path",
    "export_csv",
    "load_evaluations",
    "load_run",
    "model_mismatch",
]


class RunFileError(ValueError):
    """A file of a run directory is unreadable or malformed (named in the message)."""


def unreadable_file_errors() -> tuple[type[BaseException], ...]:
    """What reading an unreadable or damaged run file raises (OS, decoding, JSON, CSV and Arrow errors)."""
    import pyarrow as pa

    return (
        OSError,
        UnicodeDecodeError,
        json.JSONDecodeError,
        pd.errors.EmptyDataError,
        pd.errors.ParserError,
        pa.ArrowException,
    )


def _read(path: Path, reader):
    """``reader(path)``, or :class:`RunFileError` naming ``path`` if the file cannot be read or parsed."""
    try:
        return reader(path)
    except FileNotFoundError:
        raise
    except unreadable_file_errors() as error:
        text = " ".join(str(error).split())
        raise RunFileError(f"{path}: unreadable or damaged ({type(error).__name__}: {text})") from None


def effective_status(directory: str | os.PathLike[str], manifest: dict) -> tuple[str, str | None]:
    """The run's status and reason as they stand: a manifest's "running" with no live process holding the
    directory's lock (:func:`study.common.safety.lock_is_held`) is stale, "interrupted" (the process was killed)."""
    from .safety import lock_is_held

    status, reason = manifest.get("status"), manifest.get("reason")
    if status == "running" and not lock_is_held(directory):
        return "interrupted", "stale status 'running': no process holds the run (killed?); continue it with --resume"
    return status, reason


def model_mismatch(manifest: dict) -> str | None:
    """A one-line warning if the run was made by another model or other numerical libraries than the ones
    installed now (its manifest's ``key`` against :func:`study.common.provenance.model_source_hash`,
    :func:`study.common.provenance.evaluation_source_hash` and :func:`study.common.provenance.library_versions`); None
    if they match."""
    from .provenance import evaluation_source_hash, library_versions, model_source_hash

    key = manifest.get("key")
    if not isinstance(key, dict):
        return "made before runs recorded their model key: it may come from another model than the installed one"
    now = {"model_source": model_source_hash(), "study_source": evaluation_source_hash(), **library_versions()}
    changed = [f"{k} {str(key.get(k))[:12]} (now {v[:12]})" for k, v in now.items() if key.get(k) != v]
    if not changed:
        return None
    return "run made by another model or libraries than the installed ones: " + ", ".join(changed)


def evaluations_path(directory: str | os.PathLike[str]) -> Path | None:
    """The run's evaluations file: ``evaluations.parquet``, or ``evaluations.csv`` of a run made before runs
    wrote Parquet; None if the run has not finished."""
    d = Path(directory)
    for name in ("evaluations.parquet", "evaluations.csv"):
        if (d / name).exists():
            return d / name
    return None


def load_evaluations(directory: str | os.PathLike[str], columns: Sequence[str] | None = None) -> pd.DataFrame:
    """The run's evaluations (:attr:`RunResults.evaluations`), only ``columns`` if given (a million-row run
    loads in a fraction of the memory); ``error`` is "" where there was none.

    Raises
    ------
    FileNotFoundError
        If the run has not finished.
    KeyError
        If a column is not in the evaluations.
    """
    path = evaluations_path(directory)
    if path is None:
        raise FileNotFoundError(f"{directory}: the run has not finished (no evaluations); resume it with --resume")
    columns = None if columns is None else list(dict.fromkeys(columns))
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        # a few distinct messages, a million rows
        parquet = _read(path, lambda p: pq.ParquetFile(p, read_dictionary=["error"]))
        names = parquet.schema_arrow.names
        missing = [c for c in columns or () if c not in names]
        if missing:
            raise KeyError(f"{path}: no column(s) {missing}")
        # a column at a time, decoding buffers handed back as it goes: the peak is the frame and one column
        data = {}
        for name in columns or names:
            data[name] = parquet.read(columns=[name], use_pandas_metadata=False).column(0).to_pandas()
            pa.default_memory_pool().release_unused()
        if "error" in data:
            data["error"] = data["error"].astype(object)
        frame = pd.DataFrame(data, copy=False)
    else:
        frame = _read(path, lambda p: pd.read_csv(p, usecols=columns, dtype={"error": object}))
    if "error" in frame.columns:
        frame["error"] = frame["error"].fillna("").astype(object)
    return frame


def export_csv(directory: str | os.PathLike[str]) -> Path:
    """Write the run's ``evaluations.csv`` from its ``evaluations.parquet`` (one row group at a time, so memory
    stays bounded; written atomically) and return its path. pandas reads it back to the same values
    (``pandas.read_csv``; ``error`` is empty where there was none).

    Raises
    ------
    FileNotFoundError
        If the run has no ``evaluations.parquet``.
    """
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    d = Path(directory)
    source, target = d / "evaluations.parquet", d / "evaluations.csv"
    if not source.exists():
        raise FileNotFoundError(f"{d}: no evaluations.parquet (the run has not finished, or made no Parquet file)")
    fd, tmp = tempfile.mkstemp(prefix=".evaluations.csv.", suffix=".tmp", dir=d)
    try:
        os.fchmod(fd, creation_mode())
        with os.fdopen(fd, "wb") as handle:
            parquet = _read(source, pq.ParquetFile)
            with pcsv.CSVWriter(handle, parquet.schema_arrow) as writer:
                for i in range(parquet.num_row_groups):
                    writer.write_table(parquet.read_row_group(i))
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


@dataclass(frozen=True, eq=False)
class RunResults:
    """A run directory's contents.

    Attributes
    ----------
    directory : Path
    manifest : dict; ``manifest.json``, plus ``model_warning``: :func:`model_mismatch` (None if the run was
        made by the installed model)
    pareto : DataFrame; feasible non-dominated designs, columns ``name [unit]``
    history : DataFrame; per generation: evaluations, computed, cached, feasible_share, hypervolume, best_*
    references : DataFrame; outputs of the paper's configurations under the campaign's base
    evaluations : DataFrame; every evaluation (generation, design, outputs, ``g_*`` constraint values,
        feasible, error), read from the directory on first use (:func:`load_evaluations`; for a few columns
        of a large run use :meth:`columns`)
    """

    directory: Path
    manifest: dict
    pareto: pd.DataFrame
    history: pd.DataFrame
    references: pd.DataFrame

    @functools.cached_property
    def evaluations(self) -> pd.DataFrame:
        """Every evaluation (class docstring)."""
        return load_evaluations(self.directory)

    @property
    def evaluation_names(self) -> list[str]:
        """The evaluations' column names (read from the file's schema: no rows are loaded)."""
        if "evaluations" in self.__dict__:
            return list(self.evaluations.columns)
        path = evaluations_path(self.directory)
        if path is not None and path.suffix == ".parquet":
            import pyarrow.parquet as pq

            return list(pq.read_schema(path).names)
        return list(pd.read_csv(path, nrows=0).columns)

    def with_columns(self, names: Sequence[str]) -> RunResults:
        """The same run whose :attr:`evaluations` hold only the named columns that exist (a report of a
        million-point grid loads what it draws, not every output)."""
        out = RunResults(self.directory, self.manifest, self.pareto, self.history, self.references)
        existing = set(self.evaluation_names)
        out.__dict__["evaluations"] = self.columns([n for n in names if n in existing])
        return out

    def columns(self, names: Sequence[str]) -> pd.DataFrame:
        """Only the named columns of the evaluations (read from disk, not kept)."""
        if "evaluations" in self.__dict__:
            return self.evaluations[list(dict.fromkeys(names))]
        return load_evaluations(self.directory, names)


def load_run(directory: str | os.PathLike[str]) -> RunResults:
    """Load the run in ``directory`` (the evaluations are read when first used: :attr:`RunResults.evaluations`).

    Raises
    ------
    FileNotFoundError
        If the directory holds no finished run (``manifest.json`` and ``evaluations.parquet``, or
        ``evaluations.csv`` for a run made before Parquet).
    """
    d = Path(directory)
    manifest_path = d / "manifest.json"
    if not manifest_path.exists():
        raise FileNotFoundError(f"{d}: no manifest.json; not a run directory")
    manifest = _read(manifest_path, lambda p: json.loads(p.read_text(encoding="utf-8")))
    if not isinstance(manifest, dict):
        raise RunFileError(f"{manifest_path}: damaged (expected a JSON object, got {type(manifest).__name__})")
    manifest["status"], manifest["reason"] = effective_status(d, manifest)
    manifest["model_warning"] = model_mismatch(manifest)
    if evaluations_path(d) is None:
        raise FileNotFoundError(f"{d}: the run has not finished (no evaluations.parquet); resume it with --resume")
    return RunResults(
        d, manifest, *(_read(d / name, pd.read_csv) for name in ("pareto.csv", "history.csv", "references.csv"))
    )
