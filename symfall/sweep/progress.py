r"""One progress line for work done as many tasks (a sweep's tasks, a campaign's runs).

:class:`Progress` shows done, running, failed, remaining, the rate and the ETA as one line:

```
[############............] 100/200 done, 2 running, 0 failed, 100 remaining, 9.84 tasks/s, eta 0:10
```

Where it goes: on a terminal the line is redrawn in place (``\r``) at most 10 times a second;
in a Jupyter notebook (an IPython kernel, the stream its stderr or stdout) it is one output line
of the cell, updated in place (``IPython.display`` with a display id) at most 5 times a second;
elsewhere (a pipe, a log file) a whole line is written at most every 10 s, and at the end.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Callable

__all__ = ["Progress", "notebook_display"]


def notebook_display(stream) -> Callable | None:
    """IPython's ``display`` when ``stream`` is the standard stream of a notebook's kernel,
    else None."""
    if stream not in (sys.stderr, sys.stdout, sys.__stderr__, sys.__stdout__):
        return None
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return None
    try:
        shell = ipython.get_ipython()
        from IPython.display import display
    except Exception:  # noqa: BLE001 - no usable IPython
        return None
    return display if shell is not None and getattr(shell, "kernel", None) is not None else None


def _duration(seconds: float) -> str:
    """Seconds as "m:ss" or "h:mm:ss"."""
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """The progress line of ``total`` tasks (module docstring) on ``stream`` (default stderr).

    ``noun`` names them in the rate (``tasks/s``, ``runs/s``); ``display``: a notebook's
    ``IPython.display.display`` to draw with (default: found when the stream is a kernel's,
    :func:`notebook_display`).
    """

    def __init__(self, total: int, stream=None, width: int = 24, noun: str = "tasks",
                 display: Callable | None = None):
        self.total, self.width, self.noun = total, width, noun
        self.stream = stream if stream is not None else sys.stderr
        self.display = display if display is not None else notebook_display(self.stream)
        self.tty = self.display is None and bool(getattr(self.stream, "isatty",
                                                         lambda: False)())
        self.t0 = time.perf_counter()
        self._last = -math.inf
        self._handle = None

    def line(self, done: int, running: int, failed: int) -> str:
        """The progress line: a bar, the counts, the rate and the ETA."""
        elapsed = time.perf_counter() - self.t0
        rate = done / elapsed if elapsed > 0 else 0.0
        frac = done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        left = max(self.total - done, 0)
        eta = left / rate if rate > 0 else math.nan
        eta_s = "--" if not math.isfinite(eta) else _duration(eta)
        return (f"[{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} done, "
                f"{running} running, {failed} failed, {left} remaining, "
                f"{rate:.2f} {self.noun}/s, eta {eta_s}")

    def _interval(self) -> float:
        return 0.2 if self.display is not None else (0.1 if self.tty else 10.0)

    def update(self, done: int, running: int, failed: int, force: bool = False) -> None:
        """Draw the line, unless it was drawn too recently (``force``: draw it anyway)."""
        now = time.perf_counter()
        if not force and now - self._last < self._interval():
            return
        self._last = now
        text = self.line(done, running, failed)
        if self.display is not None:
            self._draw_notebook(text)
            return
        self.stream.write(("\r" + text + "\x1b[K") if self.tty else (text + "\n"))
        self.stream.flush()

    def _draw_notebook(self, text: str) -> None:
        content = {"text/plain": text}
        if self._handle is None:
            self._handle = self.display(content, raw=True, display_id=True)
        else:
            self._handle.update(content, raw=True)

    def finish(self, done: int, running: int, failed: int) -> None:
        """Draw the final line (and end it, on a terminal)."""
        self.update(done, running, failed, force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
