"""Progress display: one updating line per run on a terminal (a batch's runs each keep their own line), plain
log lines otherwise."""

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
        self.rows: dict[int, int] = {}  # id(run) -> its line on the terminal, from the top (tty only)

    def _rewrite(self, run, text: str) -> None:
        """On the terminal, replace ``run``'s own line with ``text`` and leave the cursor at the end of the last
        line (ANSI cursor movement: a batch's runs do not overwrite each other)."""
        key = id(run)
        if key not in self.rows:
            if self.rows:
                self.stream.write("\n")
            self.rows[key] = len(self.rows)
        up = len(self.rows) - 1 - self.rows[key]
        self.stream.write((f"\x1b[{up}A" if up else "") + f"\r{text}\x1b[K" + (f"\x1b[{up}B" if up else ""))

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
            self._rewrite(run, f"[{'#' * filled}{'.' * (width - filled)}] {self._line(run)}")
        else:
            self.stream.write(self._line(run) + "\n")
        self.stream.flush()

    def finish(self, run) -> None:
        """Report the run's totals."""
        failed = getattr(run, "n_failed", 0)
        total = getattr(run, "n_evaluations", run.computed + run.cached)
        text = (
            f"{run.campaign.name}: done in {time.perf_counter() - run.t0:.1f} s; {total} evaluations "
            f"({run.computed} computed, {run.cached} from cache{f', {failed} failed' if failed else ''}) "
            f"-> {run.directory}"
        )
        if self.tty:  # the run's own line becomes its totals; a new line once every run is done
            self._rewrite(run, text)
            self.finished = getattr(self, "finished", 0) + 1
            if self.finished >= len(self.rows):
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
