"""On-disk result store: the evaluation cache shared by campaigns, and each run's own record.

A store is a directory for one *namespace* (one model configuration, one ordered list of design variables,
one model version: :meth:`study.campaign.design.DesignContext.fingerprint`). ``meta.json`` names its columns. Each
writing process appends to a segment file of its own (host, pid and a random suffix in the name), so
concurrent writers never interleave. A record is::

    b"EVR1" | uint32 payload length | uint32 CRC-32 of the payload | payload
    payload = design (n_var float64) | outputs (n_out float64) | uint16 error length | error (UTF-8)

Memory stays bounded at any size: opening a store streams its segments (in blocks of :data:`READ_BLOCK`
bytes) into an index that maps a design's bytes to where its record lies (about 130 bytes per record, so
1,000,000 records take about 130 MB); a hit reads that one record back with ``os.pread`` and checks its CRC
again (a few microseconds). A damaged record (bad CRC, truncated by a crash) is skipped and counted, and its
design is recomputed; a damaged entry is never returned. No pickle is involved.

Damaged metadata (an empty, garbage or partial ``meta.json``) of a store whose namespace the caller knows is
rebuilt from that namespace: a cache namespace's directory and a run's store are named by what determines their
records, and every record is checked on its own (CRC, and, after a rebuild, that its length is the layout's), so
the valid ones are kept and the rest recomputed. :attr:`ResultStore.repaired` then says what was done. Nothing
here follows a symbolic link: a link in place of ``meta.json`` or a segment is refused.

Appends are buffered: :meth:`ResultStore.put_many` makes the records visible to :meth:`ResultStore.get` at
once, and with ``durable=True`` (the default) writes and fsyncs them before it returns; with ``durable=False``
they reach the disk at the next :meth:`ResultStore.flush` (a run flushes after each step, while the workers
compute the next one) or :meth:`ResultStore.close`.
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

from ..common.atomic import write_text

__all__ = ["ResultStore", "StoreError"]

MAGIC = b"EVR1"
HEADER = struct.Struct("<4sII")
READ_BLOCK = 1 << 24  # bytes read at a time when a store is opened
_OFFSET_BITS = 40  # an index entry is segment number << 40 | offset of the record in its segment


class StoreError(ValueError):
    """A store directory belongs to another namespace or is unusable."""


class ResultStore:
    """Evaluations of one namespace (module docstring).

    Parameters
    ----------
    directory : path; created if missing
    n_var : int; length of a design vector
    columns : sequence of str; output names, in order
    namespace : str, optional; the namespace the store must hold (:func:`study.common.provenance.namespace`)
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
        self.repaired: str | None = None  # what was done about damaged metadata, if anything
        self._strict = False  # after a rebuild: each record's length must be this layout's too
        from ..common.safety import refuse_symlinks

        refuse_symlinks(self.directory, ["meta.json", *(p.name for p in self.directory.glob("*.seg"))])
        existing = None
        if meta_path.exists():
            try:
                existing = json.loads(meta_path.read_text(encoding="utf-8"))
                if not isinstance(existing, dict) or not {"format", "n_var", "columns"} <= set(existing):
                    raise ValueError(f"expected a JSON object with format, n_var and columns, got {existing!r:.60}")
            except (OSError, UnicodeDecodeError, ValueError) as error:
                if namespace is None:
                    raise StoreError(f"{meta_path}: unreadable store metadata: {error}") from None
                why = " ".join(f"{type(error).__name__}: {error}".split())[:160]
                self.repaired = (
                    f"{meta_path}: damaged store metadata ({why}); rebuilt for namespace {namespace}, keeping the "
                    "records that check"
                )
                self._strict = True
                existing = None
        if existing is not None:
            if namespace is None:
                meta.pop("namespace", None)
                existing.pop("namespace", None)
            elif existing.get("namespace") != namespace:
                raise StoreError(
                    f"{meta_path}: the store holds namespace {existing.get('namespace')}, not {meta.get('namespace')} "
                    "(made by another model, library versions or base); remove that directory, or choose another "
                    "with --out, --cache or --no-cache"
                )
            if existing != meta:
                raise StoreError(f"{meta_path}: the store holds other columns or another design length")
        else:
            write_text(meta_path, json.dumps(meta))
        self._index: dict[bytes, int] = {}  # design bytes -> segment number << 40 | record offset
        self._segments: list[Path] = []
        self._fds: list[int | None] = []
        self._unflushed: dict[bytes, tuple[np.ndarray, str]] = {}
        self._buffer: list[bytes] = []
        self.damaged = 0
        self._segment: Path | None = None
        self._segment_no = -1
        self._segment_size = 0
        self._handle = None
        self._fixed = 8 * (self.n_var + len(self.columns))
        for path in sorted(self.directory.glob("*.seg")):
            self._read_segment(path)

    def __len__(self) -> int:
        return len(self._index)

    def _add_segment(self, path: Path) -> int:
        self._segments.append(path)
        self._fds.append(None)
        return len(self._segments) - 1

    def _read_segment(self, path: Path) -> None:
        """Index the records of one segment, reading it a block at a time (memory stays bounded)."""
        base = self._add_segment(path) << _OFFSET_BITS
        fixed, n_key, index = self._fixed, 8 * self.n_var, self._index
        longest = HEADER.size + fixed + 2 + 65535
        with open(path, "rb") as handle:
            data, start, pos, eof, searching = b"", 0, 0, False, False  # start: file offset of data[0]
            while True:
                if searching:  # after a damaged record: skip to the next record marker
                    nxt = data.find(MAGIC, pos)
                    if nxt >= 0:
                        pos, searching = nxt, False
                        continue
                    if eof:
                        return
                    pos = max(pos, len(data) - len(MAGIC) + 1)  # a marker may straddle two blocks
                    need = len(data) - pos + 1
                else:
                    need = HEADER.size
                    if pos + HEADER.size <= len(data):
                        magic, length, _ = HEADER.unpack_from(data, pos)
                        if magic == MAGIC and HEADER.size + length <= longest:
                            need = HEADER.size + length
                    if pos + need <= len(data) or eof:
                        if pos + HEADER.size > len(data):
                            if pos < len(data):
                                self.damaged += 1  # a truncated tail (a crash while appending)
                            return
                        magic, length, crc = HEADER.unpack_from(data, pos)
                        end = pos + HEADER.size + length
                        payload = data[pos + HEADER.size : end]
                        if (
                            magic != MAGIC
                            or len(payload) < length
                            or zlib.crc32(payload) != crc
                            or length < fixed + 2
                            or (self._strict and struct.unpack_from("<H", payload, fixed)[0] != length - fixed - 2)
                        ):
                            self.damaged += 1
                            pos, searching = pos + 1, True
                            continue
                        index[payload[:n_key]] = base | (start + pos)
                        pos = end
                        continue
                block = handle.read(max(READ_BLOCK, need))
                eof = not block
                data, start, pos = data[pos:] + block, start + pos, 0

    @staticmethod
    def key(x: np.ndarray) -> bytes:
        """The dictionary key of a design vector: its little-endian float64 bytes."""
        return np.ascontiguousarray(x, dtype="<f8").tobytes()

    def _decode(self, payload: bytes) -> tuple[np.ndarray, str]:
        n_out = len(self.columns)
        values = np.frombuffer(payload, dtype="<f8", count=n_out, offset=8 * self.n_var).copy()
        (n_err,) = struct.unpack_from("<H", payload, self._fixed)
        error = payload[self._fixed + 2 : self._fixed + 2 + n_err].decode("utf-8", errors="replace")
        return values, error

    def _read_record(self, location: int) -> tuple[np.ndarray, str] | None:
        number, offset = location >> _OFFSET_BITS, location & ((1 << _OFFSET_BITS) - 1)
        fd = self._fds[number]
        if fd is None:
            fd = self._fds[number] = os.open(self._segments[number], os.O_RDONLY)
        size = HEADER.size + self._fixed + 2 + 256
        data = os.pread(fd, size, offset)
        magic, length, crc = HEADER.unpack_from(data, 0)
        if HEADER.size + length > len(data):
            data = os.pread(fd, HEADER.size + length, offset)
        payload = data[HEADER.size : HEADER.size + length]
        if magic != MAGIC or len(payload) < length or zlib.crc32(payload) != crc:
            return None  # damaged since the store was opened: recompute rather than trust it
        return self._decode(payload)

    def get(self, x: np.ndarray) -> tuple[np.ndarray, str] | None:
        """The stored outputs and error message of design ``x``, or None."""
        key = self.key(x)
        hit = self._unflushed.get(key)
        if hit is not None:
            return hit[0].copy(), hit[1]
        location = self._index.get(key)
        return None if location is None else self._read_record(location)

    def put_many(self, xs: np.ndarray, values: np.ndarray, errors: list[str], *, durable: bool = True) -> None:
        """Append designs ``xs`` (n, n_var) with outputs ``values`` (n, n_out) and their error messages.

        They are found by :meth:`get` at once; with ``durable`` they are on disk (fsynced) on return,
        otherwise after the next :meth:`flush` or :meth:`close`.
        """
        if len(xs) == 0:
            return
        if self._handle is None:
            name = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}.seg"
            self._segment = self.directory / name
            self._handle = open(self._segment, "ab")
            self._segment_no = self._add_segment(self._segment)
            self._segment_size = 0
        base = self._segment_no << _OFFSET_BITS
        keys = np.ascontiguousarray(xs, dtype="<f8").reshape(len(xs), self.n_var)
        rows = np.ascontiguousarray(values, dtype="<f8").reshape(len(xs), len(self.columns))
        for x, v, e in zip(keys, rows, errors, strict=True):
            key = x.tobytes()
            err = e.encode("utf-8")[:65535]
            payload = key + v.tobytes() + struct.pack("<H", len(err)) + err
            record = HEADER.pack(MAGIC, len(payload), zlib.crc32(payload)) + payload
            self._buffer.append(record)
            self._index[key] = base | self._segment_size
            self._segment_size += len(record)
            self._unflushed[key] = (v.astype(float), e)
        if durable:
            self.flush()

    def flush(self) -> None:
        """Write and fsync the buffered records."""
        if not self._buffer:
            return
        self._handle.write(b"".join(self._buffer))
        self._handle.flush()
        os.fsync(self._handle.fileno())
        self._buffer.clear()
        self._unflushed.clear()

    def close(self) -> None:
        """Write what is buffered and close this process's segment file; the index is let go (the memory of a
        large store is freed) and the store reads nothing afterwards."""
        if self._handle is not None:
            self.flush()
            self._handle.close()
            self._handle = None
        for i, fd in enumerate(self._fds):
            if fd is not None:
                os.close(fd)
                self._fds[i] = None
        self._index = {}

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
