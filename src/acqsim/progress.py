"""The progress bar of long commands (``acqsim run``, ``optimize --simulate``) on standard error.

One rich bar: a label, the bar, done / total, a status text (the rate, the
stage), the time elapsed and the estimated time left. It shows only on a
terminal and unless asked to be quiet; otherwise every method does nothing,
so callers need not test for it. The bar is removed when it stops.
"""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

__all__ = ["ProgressBar"]


class ProgressBar:
    """A rich progress bar of trials on standard error (only on a terminal, unless ``quiet``).

    Parameters
    ----------
    label : str
        What is counted, shown in bold before the bar (e.g. ``trials``).
    total : int
        The count the bar goes to.
    quiet : bool
        No bar.
    completed : int
        Already done when the bar starts (e.g. reused shards' trials): shown,
        but not counted in the rate of :meth:`advance`.
    """

    def __init__(self, label: str, total: int, *, quiet: bool, completed: int = 0) -> None:
        self.done = completed
        self.ran = 0
        self.t0 = time.perf_counter()
        self.bar: Progress | None = None
        if quiet or not sys.stderr.isatty():
            return
        self.bar = Progress(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self.task = self.bar.add_task(label, total=total, completed=completed, status="")
        self.bar.start()

    @property
    def active(self) -> bool:
        """Whether the bar shows."""
        return self.bar is not None

    def update(self, completed: int, status: str) -> None:
        """Show ``completed`` done, with the status text ``status``."""
        self.done = completed
        if self.bar is not None:
            self.bar.update(self.task, completed=completed, status=status)

    def advance(self, count: int) -> None:
        """``count`` more done now; the status shows the rate of those done since the start (/s)."""
        self.ran += count
        rate = self.ran / max(time.perf_counter() - self.t0, 1e-9)
        self.update(self.done + count, f"{rate:.1f}/s")

    def stop(self) -> None:
        """Remove the bar."""
        if self.bar is not None:
            self.bar.stop()
