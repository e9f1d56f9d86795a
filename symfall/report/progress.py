"""The report's progress lines: one line per stage on stderr, ``[ 3/6] stage … done (1.2 s)``;
on a terminal a running stage may show how far it is (:meth:`Stage.note`)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "Stage"]


class Progress:
    """One line per stage on stderr: ``[ 3/6] stage … done (1.2 s)``.

    On a terminal the line starts when the stage does and is finished when it ends; a stage that
    fails clears its line, so the error is the only line left.  Elsewhere (a pipe, a log) the
    line is written once the stage is done.  Calling it with a stage's text numbers the next
    stage and returns its :class:`Stage` (a context manager).
    """

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.k, self.stream, self.enabled = total, 0, stream or sys.stderr, enabled
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty())

    def __call__(self, text: str) -> "Stage":
        self.k += 1
        return Stage(self, text)


class Stage:
    """One stage of a :class:`Progress`: its line is written (or finished) when it ends."""

    def __init__(self, progress: Progress, text: str):
        self.p, self.text = progress, text

    @property
    def head(self) -> str:
        """The line's start, ``[k/total] text …``."""
        return f"[{self.p.k:2d}/{self.p.total}] {self.text} …"

    def note(self, text: str) -> None:
        """On a terminal, show ``text`` after the running stage's line (e.g. ``figure 3 of
        12``), replacing the previous note; elsewhere nothing (the line stays as it was)."""
        if self.p.enabled and self.p.live:
            print(f"\r\033[K{self.head} {text}", end="", file=self.p.stream, flush=True)
            self.noted = True

    def __enter__(self):
        self.start, self.noted = time.perf_counter(), False
        if self.p.enabled and self.p.live:
            print(self.head, end="", file=self.p.stream, flush=True)
        return self

    def __exit__(self, exc_type, exc, tb):
        if not self.p.enabled:
            return False
        took = time.perf_counter() - self.start
        if exc_type is not None:
            if self.p.live:
                print("\r\033[K", end="", file=self.p.stream, flush=True)
            return False
        done = f" done ({took:.1f} s)"
        if self.p.live and getattr(self, "noted", False):  # the note gives way to "done"
            done = f"\r\033[K{self.head}{done}"
        print(done if self.p.live else self.head + done, file=self.p.stream, flush=True)
        return False
