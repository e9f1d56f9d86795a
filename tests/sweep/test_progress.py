"""The one progress line of sweeps and campaigns: done, running, failed, remaining, rate, on a
terminal (redrawn in place), in a notebook (one output line updated) and in a log."""

from __future__ import annotations

import io
import re

from symfall.sweep.progress import Progress, notebook_display


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


class _Handle:
    def __init__(self, log):
        self.log = log

    def update(self, content, raw=False):
        self.log.append(("update", content["text/plain"], raw))


def test_the_line_says_done_running_failed_remaining_and_the_rate():
    line = Progress(10, io.StringIO(), noun="runs").line(4, 2, 1)
    assert re.fullmatch(r"\[#{10}\.{14}\] 4/10 done, 2 running, 1 failed, 6 remaining, "
                        r"[\d.]+ runs/s, eta [\d:]+", line), line


def test_on_a_terminal_the_line_is_redrawn_in_place():
    stream = _Terminal()
    bar = Progress(3, stream)
    bar.update(1, 1, 0, force=True)
    bar.update(2, 1, 0, force=True)
    bar.finish(3, 0, 0)
    text = stream.getvalue()
    assert text.count("\r") == 3 and text.endswith("\n") and text.count("\n") == 1
    assert "3/3 done, 0 running, 0 failed, 0 remaining" in text


def test_in_a_log_each_drawing_is_a_line_and_few_are_drawn():
    stream = io.StringIO()
    bar = Progress(3, stream)
    for k in range(3):
        bar.update(k, 1, 0)  # within 10 s of the first: not drawn again
    bar.finish(3, 0, 0)
    assert stream.getvalue().count("\n") == 2 and "\r" not in stream.getvalue()


def test_in_a_notebook_one_output_line_is_updated_in_place():
    log = []

    def display(content, raw=False, display_id=False):
        log.append(("display", content["text/plain"], raw and display_id))
        return _Handle(log)

    stream = io.StringIO()
    bar = Progress(2, stream, noun="runs", display=display)
    bar.update(1, 1, 0, force=True)
    bar.finish(2, 0, 0)
    assert [entry[0] for entry in log] == ["display", "update"]
    assert all(entry[2] for entry in log) and "2/2 done" in log[-1][1] and "runs/s" in log[-1][1]
    assert stream.getvalue() == ""  # nothing on the stream itself


def test_a_stream_that_is_not_a_kernels_is_not_a_notebook():
    assert notebook_display(io.StringIO()) is None
