"""Atomic file output: write to a temporary file in the same directory, then rename over the target."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["csv_text", "write_csv", "write_text"]


def write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically (readers see the old file or the new one, never a part); with
    ``durable`` the new file is fsynced first, so it survives an operating-system crash too (a file rewritten
    after every step of a run skips that: its next version, or the final one, follows within moments)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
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
    """``frame`` as CSV text, no index, ``\n`` line ends. A frame of integers and floats only (say a front of
    thousands of designs) is formatted by pyarrow's CSV writer, as ``evaluations.csv`` is, several times
    faster than pandas: floats in their shortest round-trip form (``1e-8``, ``1.2e+15``; pandas writes ``1e-08``,
    ``1200000000000000.0``), NaN as an empty field; pandas reads back the same values. Other frames, and one
    with a negative zero (pyarrow writes ``-0``), are pandas' ``to_csv``."""
    numeric = all(pd.api.types.is_integer_dtype(t) or pd.api.types.is_float_dtype(t) for t in frame.dtypes)
    if not numeric or not len(frame) or any(isinstance(c, tuple) for c in frame.columns):
        return frame.to_csv(index=False, lineterminator="\n")
    values = frame.select_dtypes("number").to_numpy(dtype=float, na_value=np.nan)
    if np.any((values == 0.0) & np.signbit(values)):
        return frame.to_csv(index=False, lineterminator="\n")
    import pyarrow as pa
    import pyarrow.csv as pcsv

    header = io.StringIO()
    csv.writer(header, lineterminator="\n").writerow([str(c) for c in frame.columns])
    body = io.BytesIO()
    table = pa.Table.from_pandas(frame, preserve_index=False)
    pcsv.write_csv(table, body, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
    return header.getvalue() + body.getvalue().decode("utf-8")
