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

    def _line(self, run) -> str:
        h = run.history[-1]
        done, total = run.generation, run.total_steps
        elapsed = time.perf_counter() - run.t0
        eta = elapsed / done * (total - done) if done else float("nan")
        failed = h.get("failed_share", 0.0)
        flag = f"  FAILED {failed:.0%}" + (" (most designs fail)" if failed > 0.5 else "") if failed else ""
        cached = h.get("cached", run.cached)
        return (
            f"{run.campaign.name}: generation {done}/{total}  evaluations {h['evaluations']} "
            f"(cache hits {cached})  feasible {h['feasible_share']:.0%}  hypervolume {h['hypervolume']:.4g}"
            f"{flag}  ETA {eta:.0f} s"
        )

    def update(self, run) -> None:
        """Show the state after the run's latest generation."""
        if self.tty:
            width = 40
            filled = int(width * run.generation / max(run.total_steps, 1))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self._line(run)}\x1b[K")
        else:
            self.stream.write(self._line(run) + "\n")
        self.stream.flush()

    def finish(self, run) -> None:
        """Report the run's totals."""
        if self.tty:
            self.stream.write("\n")
        self.stream.write(
            f"{run.campaign.name}: done in {time.perf_counter() - run.t0:.1f} s; "
            f"{run.computed} evaluations computed, {run.cached} from cache -> {run.directory}\n"
        )
        self.stream.flush()
