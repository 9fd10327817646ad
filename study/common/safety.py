"""Run directories and caches that cannot be turned against the user (``docs/safety.md``).

Nothing under a run directory or a cache namespace is followed if it is a symbolic link: the files a command
reads or writes there are checked with ``lstat`` first (:func:`refuse_symlinks`) and the files it appends to or
locks are opened with ``O_NOFOLLOW`` (:func:`open_nofollow`), so a link planted in a directory (``report``
pointing elsewhere, ``.lock`` or ``run.log`` pointing at a file of the user's) is refused with one line naming
it, never written through. Files are created with the user's umask (:func:`creation_mode`). Temporary files
left by a process killed while writing (``.NAME.XXXX.tmp``, ``.NAME.partial``) are removed by the next run
that holds the directory (:func:`clean_temporaries`), and are not counted as "something else in the
directory" before that (:func:`is_temporary`).
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import time
from collections.abc import Iterable
from pathlib import Path

from .errors import CampaignError

__all__ = [
    "UnsafePath",
    "append_line",
    "check_output_directory",
    "check_run_directory",
    "clean_temporaries",
    "creation_mode",
    "is_temporary",
    "lock_is_held",
    "open_nofollow",
    "refuse_symlinks",
    "sigint_ignored",
]

TEMPORARY_PATTERNS = (".*.tmp", ".*.partial", ".*.png", ".*.pdf")
"""Names of the files an atomic write or a streamed result uses before its rename (:mod:`study.common.atomic`,
:class:`study.execution.observers.ResultsObserver`, the report's PNGs)."""


RUN_ENTRIES = (
    ".lock",
    "manifest.json",
    "checkpoint.json",
    "campaign.toml",
    "evaluations.parquet",
    "evaluations.csv",
    "pareto.csv",
    "history.csv",
    "references.csv",
    "run.log",
    "store",
    "report",
)
"""What a run directory holds (each checked by :func:`check_run_directory`)."""


class UnsafePath(CampaignError):
    """A path under a run directory or a cache is a symbolic link, or an output would land in a run."""


def creation_mode(mode: int = 0o666) -> int:
    """``mode`` less the process's umask: the permissions ``open`` gives a new file (``mkstemp`` gives 0600
    whatever the umask; an atomic write then sets this). The umask is read from ``/proc/self/status`` where
    there is one (reading it with ``os.umask`` means setting it, which another thread could see)."""
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return mode & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    umask = os.umask(0o022)
    os.umask(umask)
    return mode & ~umask


def refuse_symlinks(directory: str | os.PathLike[str], names: Iterable[str] = (), *, recursive: bool = False) -> None:
    """Raise :class:`UnsafePath` if ``directory/name`` for any of ``names`` is a symbolic link (with
    ``recursive``: or anything below ``directory``, which is then listed without following links).

    Raises
    ------
    UnsafePath
        Naming the link and where it points.
    """
    directory = Path(directory)
    paths = [directory / name for name in names]
    if recursive and directory.is_dir() and not directory.is_symlink():
        for root, dirs, files in os.walk(directory, followlinks=False):
            paths.extend(Path(root) / name for name in (*dirs, *files))
    for path in paths:
        if path.is_symlink():
            raise UnsafePath(
                f"{path} is a symbolic link (to {os.readlink(path)}); refusing to follow it: links inside a run "
                "directory or a cache are never followed, remove it"
            )


def check_run_directory(directory: str | os.PathLike[str]) -> None:
    """Refuse (:class:`UnsafePath`) a run directory in which any of :data:`RUN_ENTRIES`, or anything in its
    ``store`` or ``report``, is a symbolic link."""
    directory = Path(directory)
    refuse_symlinks(directory, RUN_ENTRIES)
    for sub in ("store", "report"):
        refuse_symlinks(directory / sub, recursive=True)


def open_nofollow(path: str | os.PathLike[str], flags: int) -> int:
    """``os.open(path, flags | O_NOFOLLOW | O_CLOEXEC)`` with the mode :func:`creation_mode` gives; a symbolic
    link is :class:`UnsafePath` (not followed, not written through)."""
    try:
        return os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    except OSError as error:
        if Path(path).is_symlink():
            raise UnsafePath(
                f"{path} is a symbolic link (to {os.readlink(path)}); refusing to follow it: links inside a run "
                "directory or a cache are never followed, remove it"
            ) from None
        raise error


def append_line(path: str | os.PathLike[str], line: str) -> None:
    """Append ``line`` and a newline to ``path`` (created if missing), never through a symbolic link."""
    fd = open_nofollow(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    with os.fdopen(fd, "a", encoding="utf-8") as handle:
        handle.write(line + "\n")


def is_temporary(name: str) -> bool:
    """Whether ``name`` is a temporary file's (:data:`TEMPORARY_PATTERNS`)."""
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in TEMPORARY_PATTERNS)


def clean_temporaries(directory: str | os.PathLike[str], *, older_than: float = 0.0) -> list[Path]:
    """Remove the temporary files (:func:`is_temporary`) directly in ``directory`` and in its ``report`` and
    ``store`` subdirectories, only those not modified for ``older_than`` seconds (0 for a directory this
    process holds the lock of: no other process writes there); returns what was removed. Symbolic links are
    neither followed nor removed."""
    directory = Path(directory)
    removed = []
    limit = time.time() - older_than
    for where in (directory, directory / "report", directory / "store"):
        if where.is_symlink() or not where.is_dir():
            continue
        for entry in os.scandir(where):
            if not is_temporary(entry.name) or not entry.is_file(follow_symlinks=False):
                continue
            try:
                if older_than and entry.stat(follow_symlinks=False).st_mtime > limit:
                    continue
                os.unlink(entry.path)
                removed.append(Path(entry.path))
            except FileNotFoundError:
                continue
    return removed


@contextlib.contextmanager
def sigint_ignored():
    """Hold back SIGINT while the block runs (main thread only; elsewhere nothing is done).

    Processes started inside inherit an ignored SIGINT across ``exec``, and Python (and asyncio) then install
    no Ctrl-C handler of their own: the worker processes a loky pool or a dask ``LocalCluster`` spawns never
    see the terminal's Ctrl-C (which reaches every process of the foreground group), so they print no
    traceback and the run reports the Ctrl-C in one line.

    A Ctrl-C that arrives while the block runs is not lost: SIGINT is also blocked in this thread, and a
    blocked signal stays pending even while its action is "ignore" (Linux). When the block ends the action is
    restored first and the signal unblocked second, so the pending Ctrl-C then raises ``KeyboardInterrupt``
    here, as it would have a moment earlier. Threads started inside inherit the blocked signal, which only
    ever reaches the main thread in Python anyway. (Where the system discards an ignored signal although it is
    blocked, a Ctrl-C inside the block is lost, as without the mask.)"""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    masked = hasattr(signal, "pthread_sigmask")
    if masked:
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        if signal.SIGINT in signal.sigpending():  # already pressed: ignoring it now would discard it
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # delivered here: KeyboardInterrupt
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if masked:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a Ctrl-C held back meanwhile is delivered now


def lock_is_held(directory: str | os.PathLike[str]) -> bool:
    """Whether a live process holds the run lock of ``directory`` (``DIR/.lock``, :class:`study.campaign.plan.RunLock`);
    a status "running" without one is stale (the process that wrote it was killed)."""
    import fcntl

    path = Path(directory) / ".lock"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def check_output_directory(out: str | os.PathLike[str], where: str) -> Path:
    """Check a directory that a command writes into (``compare --out``, a batch's comparison): not a symbolic
    link and holding none, not a file or below one, not a run directory or inside one (a run's files are the
    run's alone); returns it.

    Raises
    ------
    UnsafePath
        Naming ``where`` and what was found.
    """
    out = Path(out)
    if out.is_symlink():
        raise UnsafePath(f"{where}: {out} is a symbolic link (to {os.readlink(out)}); pass the directory itself")
    refuse_symlinks(out, recursive=True)  # out/data linked elsewhere would be written through
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            what = "is a file" if p == out else f"is below {p}, which is a file"
            raise UnsafePath(f"{where}: {out} {what}; expected a directory")
    for p in (out, *out.resolve().parents):
        if (p / "manifest.json").exists() or (p / "checkpoint.json").exists():
            what = "is a run directory" if p == out else f"is inside the run directory {p}"
            raise UnsafePath(f"{where}: {out} {what}; a run's directory holds that run alone, choose another")
    return out
