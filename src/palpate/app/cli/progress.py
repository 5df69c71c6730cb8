"""The one progress helper: rich bars on stderr, started only when wanted.

Library code takes plain callbacks (``progress(done, total)``); a command wraps them
with :class:`ProgressBar`.
"""

from __future__ import annotations

__all__ = ["ProgressBar"]


class ProgressBar:
    """Progress bars on stderr, or nothing.

    Parameters
    ----------
    mode : ``"always"``, ``"never"`` or ``"auto"`` (only on a terminal, and only when the
        first task's total exceeds ``threshold``)
    threshold : see ``mode``
    unit : word after the count (``"samples"``), or ``""``
    remaining : also show the estimated time remaining
    """

    def __init__(self, mode: str = "always", *, threshold: int = 0, unit: str = "",
                 remaining: bool = True, width: int | None = None):
        if mode not in ("auto", "always", "never"):
            raise ValueError(f"progress mode must be auto, always or never, got {mode!r}")
        self.mode, self.threshold, self.unit = mode, threshold, unit
        self.remaining, self.width = remaining, width
        self._bar = None
        self._decided = False
        self._task = None

    def _start(self, total: int) -> None:
        self._decided = True
        if self.mode == "never":
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = Console(stderr=True)
        if self.mode == "auto" and not (console.is_terminal and total > self.threshold):
            return
        desc = "{task.description}" if self.width is None else f"{{task.description:<{self.width}}}"
        cols = [TextColumn(desc), BarColumn(), MofNCompleteColumn()]
        if self.unit:
            cols.append(TextColumn(self.unit))
        cols.append(TimeElapsedColumn())
        if self.remaining:
            cols.append(TimeRemainingColumn())
        self._bar = Progress(*cols, console=console, transient=False)
        self._bar.start()

    @property
    def has_task(self) -> bool:
        """True once a task (a line) has been started."""
        return self._task is not None

    def task(self, label: str, total: int) -> None:
        """Start a new task (a new line) of ``total`` steps; later updates move it."""
        if not self._decided:
            self._start(total)
        if self._bar is not None:
            self._task = self._bar.add_task(label, total=total)

    def update(self, done: int | None = None, total: int | None = None, *,
               advance: int | None = None, description: str | None = None) -> None:
        """Move the current task (``done`` of ``total``, or by ``advance`` steps)."""
        if self._task is None and not self._decided:
            self.task(description or "", total or 0)
        if self._bar is None or self._task is None:
            return
        kw = {}
        if done is not None:
            kw["completed"] = done
        if total is not None:
            kw["total"] = total
        if advance is not None:
            kw["advance"] = advance
        if description is not None:
            kw["description"] = description
        self._bar.update(self._task, **kw)

    def callback(self, label: str):
        """A ``progress(done, total)`` callback that drives a task named ``label``."""
        def cb(done: int, total: int) -> None:
            if self._task is None and not self._decided:
                self.task(label, total)
            self.update(done, total)
        return cb

    def finish(self) -> None:
        """Mark the current task complete."""
        if self._bar is not None and self._task is not None:
            total = self._bar.tasks[-1].total
            self._bar.update(self._task, completed=total)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
