"""On-disk result store: the evaluation cache shared by campaigns, and each run's own record.

A store is a directory for one *namespace* (one model configuration, one ordered list of design variables,
one model version: :meth:`study.design.DesignContext.fingerprint`). ``meta.json`` names its columns. Each
writing process appends to a segment file of its own (host, pid and a random suffix in the name), so
concurrent writers never interleave. A record is::

    b"EVR1" | uint32 payload length | uint32 CRC-32 of the payload | payload
    payload = design (n_var float64) | outputs (n_out float64) | uint16 error length | error (UTF-8)

Records are read back into a dictionary keyed by the design's bytes, so a hit costs a dictionary lookup.
A damaged record (bad CRC, truncated by a crash) is skipped and counted, and its design is recomputed; a
damaged entry is never returned. No pickle is involved.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import uuid
import zlib
from pathlib import Path

import numpy as np

from .atomic import write_text

__all__ = ["ResultStore", "StoreError"]

MAGIC = b"EVR1"
HEADER = struct.Struct("<4sII")


class StoreError(ValueError):
    """A store directory belongs to another namespace or is unusable."""


class ResultStore:
    """Evaluations of one namespace (module docstring).

    Parameters
    ----------
    directory : path; created if missing
    n_var : int; length of a design vector
    columns : sequence of str; output names, in order
    namespace : str, optional; the namespace the store must hold (:func:`study.provenance.namespace`)
    """

    def __init__(
        self, directory: str | os.PathLike[str], n_var: int, columns: tuple[str, ...], namespace: str | None = None
    ) -> None:
        self.directory = Path(directory)
        self.n_var = n_var
        self.columns = tuple(columns)
        self.directory.mkdir(parents=True, exist_ok=True)
        meta = {"format": 1, "n_var": n_var, "columns": list(self.columns)}
        if namespace is not None:
            meta["namespace"] = namespace
        meta_path = self.directory / "meta.json"
        if meta_path.exists():
            try:
                existing = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError) as error:
                raise StoreError(f"{meta_path}: unreadable store metadata: {error}") from None
            if namespace is None:
                meta.pop("namespace", None)
                existing.pop("namespace", None)
            elif existing.get("namespace") != namespace:
                raise StoreError(
                    f"{meta_path}: the store holds namespace {existing.get('namespace')}, not {meta.get('namespace')} "
                    "(made by another model, library versions or base)"
                )
            if existing != meta:
                raise StoreError(f"{meta_path}: the store holds other columns or another design length")
        else:
            write_text(meta_path, json.dumps(meta))
        self._entries: dict[bytes, tuple[np.ndarray, str]] = {}
        self.damaged = 0
        self._segment: Path | None = None
        self._handle = None
        for path in sorted(self.directory.glob("*.seg")):
            self._read_segment(path)

    def __len__(self) -> int:
        return len(self._entries)

    def _read_segment(self, path: Path) -> None:
        data = path.read_bytes()
        n_out = len(self.columns)
        fixed = 8 * (self.n_var + n_out)
        pos = 0
        while pos + HEADER.size <= len(data):
            magic, length, crc = HEADER.unpack_from(data, pos)
            start, end = pos + HEADER.size, pos + HEADER.size + length
            payload = data[start:end]
            if magic != MAGIC or len(payload) < length or zlib.crc32(payload) != crc or length < fixed + 2:
                self.damaged += 1  # skip to the next record marker
                pos = data.find(MAGIC, pos + 1)
                if pos < 0:
                    return
                continue
            x = payload[: 8 * self.n_var]
            values = np.frombuffer(payload, dtype="<f8", count=n_out, offset=8 * self.n_var).copy()
            (n_err,) = struct.unpack_from("<H", payload, fixed)
            error = payload[fixed + 2 : fixed + 2 + n_err].decode("utf-8", errors="replace")
            self._entries[x] = (values, error)
            pos = end
        if pos < len(data):
            self.damaged += 1  # a truncated tail (a crash while appending)

    @staticmethod
    def key(x: np.ndarray) -> bytes:
        """The dictionary key of a design vector: its little-endian float64 bytes."""
        return np.ascontiguousarray(x, dtype="<f8").tobytes()

    def get(self, x: np.ndarray) -> tuple[np.ndarray, str] | None:
        """The stored outputs and error message of design ``x``, or None."""
        return self._entries.get(self.key(x))

    def put_many(self, xs: np.ndarray, values: np.ndarray, errors: list[str]) -> None:
        """Append designs ``xs`` (n, n_var) with outputs ``values`` (n, n_out); durable on return."""
        if len(xs) == 0:
            return
        if self._handle is None:
            name = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}.seg"
            self._segment = self.directory / name
            self._handle = open(self._segment, "ab")
        chunks = []
        for x, v, e in zip(xs, values, errors, strict=True):
            key = self.key(x)
            err = e.encode("utf-8")[:65535]
            payload = key + np.ascontiguousarray(v, dtype="<f8").tobytes() + struct.pack("<H", len(err)) + err
            chunks.append(HEADER.pack(MAGIC, len(payload), zlib.crc32(payload)) + payload)
            self._entries[key] = (np.array(v, dtype=float), e)
        self._handle.write(b"".join(chunks))
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def close(self) -> None:
        """Close this process's segment file."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
