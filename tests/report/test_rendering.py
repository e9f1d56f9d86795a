"""The report's jobs in worker processes: the same bytes as the serial run, the jobs' order and
needs kept, errors passed on with no worker left behind; the figures stage's progress note."""

from __future__ import annotations

import io
import json
import multiprocessing
import os

import pytest

from symfall.errors import SymfallError
from symfall.report.progress import Progress
from symfall.report.rendering import WORKERS_VARIABLE, Job, report_workers, run_jobs

forking = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                             reason="no fork start method")


def _square(x):
    return x * x


def _pid_and(x):
    return os.getpid(), x


def _fail(x):
    raise SymfallError(f"job {x} failed")


@pytest.mark.parametrize("workers", [1, 2])
def test_run_jobs_keeps_order_and_needs(workers):
    jobs = [Job(str(i), _square, (i,)) for i in range(6)]
    jobs.append(Job("sum", sum, lambda r: ([r[str(i)] for i in range(6)],),
                    needs=tuple(str(i) for i in range(6))))
    seen = []
    results = run_jobs(jobs, workers, seen.append)
    assert list(results) == [str(i) for i in range(6)] + ["sum"]
    assert results["sum"] == sum(i * i for i in range(6))
    assert sorted(seen) == sorted(results) and seen[-1] == "sum"


@forking
def test_run_jobs_uses_other_processes_and_leaves_none():
    before = set(multiprocessing.active_children())
    results = run_jobs([Job(str(i), _pid_and, (i,)) for i in range(4)], 2)
    assert {pid for pid, _ in results.values()} - {os.getpid()}
    assert os.getpid() not in {pid for pid, _ in results.values()}
    assert set(multiprocessing.active_children()) <= before


@forking
def test_a_failing_job_ends_the_pool():
    before = set(multiprocessing.active_children())
    jobs = [Job("a", _square, (2,)), Job("b", _fail, (3,)), Job("c", _square, (4,))]
    with pytest.raises(SymfallError, match="job 3 failed"):
        run_jobs(jobs, 2)
    assert set(multiprocessing.active_children()) <= before


def test_workers_from_the_environment(monkeypatch):
    monkeypatch.setenv(WORKERS_VARIABLE, "1")
    assert report_workers() == 1
    monkeypatch.delenv(WORKERS_VARIABLE)
    assert report_workers() >= 1
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv(WORKERS_VARIABLE, bad)
        with pytest.raises(SymfallError, match=WORKERS_VARIABLE):
            report_workers()


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_note_shows_on_a_terminal_only():
    for stream, live in ((io.StringIO(), False), (_Terminal(), True)):
        step = Progress(total=2, stream=stream)
        with step("figures") as stage:
            stage.note("figure 1 of 2")
            stage.note("figure 2 of 2")
        text = stream.getvalue()
        if live:
            assert "figure 2 of 2" in text
            assert text.endswith("\r\033[K[ 1/2] figures … done (0.0 s)\n")
        else:
            assert text == "[ 1/2] figures … done (0.0 s)\n"


@forking
def test_parallel_report_is_byte_identical_to_the_serial_one(tmp_path, monkeypatch, small_report,
                                                             small_settings):
    """Two workers (the shared report) and one: the same PNG bytes, the same report.json but
    for its seconds."""
    from symfall.report.pipeline import run_report

    monkeypatch.setenv(WORKERS_VARIABLE, "1")
    outs = {"1": tmp_path / "w1", "2": small_report[0]}
    run_report(out_dir=outs["1"], progress=False, **small_settings)
    figs = sorted(p.name for p in (outs["1"] / "figures").iterdir())
    assert len(figs) == 14
    assert figs == sorted(p.name for p in (outs["2"] / "figures").iterdir())
    for name in figs:
        assert ((outs["1"] / "figures" / name).read_bytes()
                == (outs["2"] / "figures" / name).read_bytes()), name
    serial, parallel = (json.loads((outs[w] / "report.json").read_text()) for w in ("1", "2"))
    serial.pop("seconds"), parallel.pop("seconds")
    assert serial == parallel
