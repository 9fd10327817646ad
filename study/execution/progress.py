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
        self.rows: dict[str, int] = {}  # a run's directory -> its line on the terminal, from the top (tty only)

    def _rewrite(self, info, text: str) -> None:
        """On the terminal, replace the line of the run ``info`` describes with ``text`` and leave the cursor at
        the end of the last line (ANSI cursor movement: a batch's runs do not overwrite each other)."""
        key = str(info.directory)
        if key not in self.rows:
            if self.rows:
                self.stream.write("\n")
            self.rows[key] = len(self.rows)
        up = len(self.rows) - 1 - self.rows[key]
        self.stream.write((f"\x1b[{up}A" if up else "") + f"\r{text}\x1b[K" + (f"\x1b[{up}B" if up else ""))

    def _line(self, info, record) -> str:
        h = record.history
        done, total = record.generation, info.total_steps
        elapsed = time.perf_counter() - info.started
        eta = elapsed / done * (total - done) if done else float("nan")
        failed = h.get("failed_share", 0.0)
        flag = f"  FAILED {failed:.0%}" + (" (most designs fail)" if failed > 0.5 else "") if failed else ""
        cached = h.get("cached", record.cached)
        if info.campaign.kind == "sensitivity":  # a sample in batches: no front, no hypervolume
            return (
                f"{info.campaign.name}: batch {done}/{total}  evaluations {h['evaluations']} "
                f"(cache hits {cached}){flag}  ETA {eta:.0f} s"
            )
        return (
            f"{info.campaign.name}: generation {done}/{total}  evaluations {h['evaluations']} "
            f"(cache hits {cached})  feasible {h['feasible_share']:.0%}  hypervolume {h['hypervolume']:.4g}"
            f"{flag}  ETA {eta:.0f} s"
        )

    def update(self, info, record) -> None:
        """Show the state after a run's latest generation (:class:`study.execution.observers.RunInfo`,
        :class:`study.execution.observers.StepRecord`)."""
        if self.tty:
            width = 40
            filled = int(width * record.generation / max(info.total_steps, 1))
            self._rewrite(info, f"[{'#' * filled}{'.' * (width - filled)}] {self._line(info, record)}")
        else:
            self.stream.write(self._line(info, record) + "\n")
        self.stream.flush()

    def finish(self, info, end) -> None:
        """Report a run's totals (:class:`study.execution.observers.RunInfo`,
        :class:`study.execution.observers.RunEnd`)."""
        failed = end.n_failed
        text = (
            f"{info.campaign.name}: done in {time.perf_counter() - info.started:.1f} s; {end.n_evaluations} "
            f"evaluations ({end.computed} computed, {end.cached} from cache{f', {failed} failed' if failed else ''}) "
            f"-> {info.directory}"
        )
        if self.tty:  # the run's own line becomes its totals; a new line once every run is done
            self._rewrite(info, text)
            self.finished = getattr(self, "finished", 0) + 1
            if self.finished >= len(self.rows):
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
