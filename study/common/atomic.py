"""Atomic file output: write to a temporary file in the same directory, then rename over the target.

The rename replaces whatever is at the target, a symbolic link included (the link, not its target, is
replaced), and the new file gets the permissions the user's umask gives (:func:`study.common.safety.creation_mode`;
``mkstemp`` alone would give 0600)."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from .safety import creation_mode

__all__ = ["csv_text", "write_csv", "write_text"]


def write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically (readers see the old file or the new one, never a part); with
    ``durable`` the new file is fsynced first, so it survives an operating-system crash too (a file rewritten
    after every step of a run skips that: its next version, or the final one, follows within moments)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, creation_mode())
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            if durable:
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_csv(path: str | os.PathLike[str], frame: pd.DataFrame) -> Path:
    """Write ``frame`` as CSV (no index, ``\n`` line ends) atomically (:func:`csv_text`)."""
    return write_text(path, csv_text(frame))


def csv_text(frame: pd.DataFrame) -> str:
    r"""``frame`` as CSV text, no index, ``\n`` line ends, as pandas' ``to_csv`` writes it or, for a frame it
    can be trusted with, pyarrow's CSV writer (as ``evaluations.csv`` is written), several times faster on a
    front of thousands of designs. pyarrow writes floats in their shortest round-trip form (``1e-8``,
    ``1.2e+15``; pandas: ``1e-08``, ``1200000000000000.0``) and NaN as an empty field; pandas reads back the
    same values and the same column types. So pyarrow gets only frames of two or more uniquely named columns
    (a single column's NaN would be a blank line, which readers skip), every column integer or float, and
    every float column with a finite non-integral value (pyarrow writes ``1.0`` as ``1``, which would read back
    as an integer) and no negative zero (``-0``); every other frame is pandas'."""
    if _arrow_safe(frame):
        import pyarrow as pa
        import pyarrow.csv as pcsv

        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow(list(frame.columns))
        body = io.BytesIO()
        table = pa.Table.from_pandas(frame, preserve_index=False)
        pcsv.write_csv(table, body, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
        return header.getvalue() + body.getvalue().decode("utf-8")
    return frame.to_csv(index=False, lineterminator="\n")


def _arrow_safe(frame: pd.DataFrame) -> bool:
    """Whether :func:`csv_text` may give ``frame`` to pyarrow (its docstring)."""
    columns = list(frame.columns)
    if len(frame) == 0 or len(columns) < 2 or len(set(columns)) < len(columns):
        return False
    if not all(isinstance(c, str) for c in columns):
        return False
    for name in columns:
        column = frame[name]
        if not isinstance(column.dtype, np.dtype):  # pandas' extension types (nullable integers...) stay pandas'
            return False
        if column.dtype.kind in "iu":
            continue
        if column.dtype.kind != "f":
            return False
        values = column.to_numpy()
        finite = values[np.isfinite(values)]
        if not np.any(finite != np.round(finite)) or np.any((values == 0.0) & np.signbit(values)):
            return False
    return True
