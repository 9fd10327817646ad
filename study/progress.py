"""Progress display: one updating line per run on a terminal, plain log lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Reports generation, evaluations, cache hits, feasible share, hypervolume and ETA."""

    def __init__(self, stream: TextIO | None = None, *, tty: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.t0 = time.perf_counter()

    def _line(self, info, record) -> str:
        h = record.history
        done, total = record.generation, info.total_steps
        elapsed = time.perf_counter() - info.started
        eta = elapsed / done * (total - done) if done else float("nan")
        failed = h.get("failed_share", 0.0)
        flag = f"  FAILED {failed:.0%}" + (" (most designs fail)" if failed > 0.5 else "") if failed else ""
        cached = h.get("cached", record.cached)
        return (
            f"{info.campaign.name}: generation {done}/{total}  evaluations {h['evaluations']} "
            f"(cache hits {cached})  feasible {h['feasible_share']:.0%}  hypervolume {h['hypervolume']:.4g}"
            f"{flag}  ETA {eta:.0f} s"
        )

    def update(self, info, record) -> None:
        """Show the state after a run's latest generation (:class:`study.observers.RunInfo`,
        :class:`study.observers.StepRecord`)."""
        if self.tty:
            width = 40
            filled = int(width * record.generation / max(info.total_steps, 1))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self._line(info, record)}\x1b[K")
        else:
            self.stream.write(self._line(info, record) + "\n")
        self.stream.flush()

    def finish(self, info, end) -> None:
        """Report a run's totals (:class:`study.observers.RunEnd`)."""
        if self.tty:
            self.stream.write("\n")
        self.stream.write(
            f"{info.campaign.name}: done in {time.perf_counter() - info.started:.1f} s; "
            f"{end.computed} evaluations computed, {end.cached} from cache -> {info.directory}\n"
        )
        self.stream.flush()
