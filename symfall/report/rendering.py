r"""The report's figures and pattern statistics as jobs, run serially or in worker processes.

Stage 5 of ``symfall report`` (docs/paper.md §3's simulations, Figures 1–12) is a set of
independent jobs: one per figure (drawn *and* saved by the same process) and one per
superposition's pattern statistics; Figure 12 waits for the latter.  Every job takes its seed
explicitly (:data:`symfall.report.settings.STREAMS`), so the order the
jobs run in, and the process that runs them, change nothing: the PNG files and the numbers are
byte for byte those of the serial run.

:func:`run_jobs` runs them in order in this process (one worker), or in a pool of worker
processes forked from this one (``fork`` start method, Linux; elsewhere serial), one per CPU
core this process may use, or ``SYMFALL_REPORT_WORKERS`` (an integer ≥ 1; 1 forces the serial
run).  The workers ignore SIGINT: a Ctrl-C reaches this process, which terminates the workers
and waits for them before the exception goes on, so no worker outlives the report or writes
into its staging folder after it is removed; a worker whose parent dies is sent SIGTERM.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple

from ..errors import SymfallError

__all__ = ["WORKERS_VARIABLE", "Job", "report_workers", "run_jobs", "save_figure"]

#: The environment variable that sets the number of worker processes (1: serial).
WORKERS_VARIABLE = "SYMFALL_REPORT_WORKERS"


class Job(NamedTuple):
    """One job: ``fn(*args)`` under ``key``; with ``needs``, ``args`` is a callable that builds
    the arguments from the results (a mapping key → result) of the jobs it needs."""

    key: str
    fn: Callable
    args: Any
    needs: tuple[str, ...] = ()


def report_workers() -> int:
    """How many worker processes: ``SYMFALL_REPORT_WORKERS``, else the usable CPU cores; 1 where
    the ``fork`` start method is missing."""
    text = os.environ.get(WORKERS_VARIABLE, "").strip()
    if text:
        try:
            n = int(text)
        except ValueError:
            n = 0
        if n < 1:
            raise SymfallError(f"{WORKERS_VARIABLE} must be an integer >= 1, got {text!r}")
    else:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, int(n or 1))


def save_figure(figdir: str, fname: str, draw: Callable, args: tuple, kwargs: Mapping) -> dict:
    """Draw one figure (``draw(*args, **kwargs)``, a :mod:`symfall.report.figures` function)
    and save it as ``figdir/fname`` (PNG); returns ``{"file": fname, "data": digest}``, the
    digest of what it plots (:func:`symfall.report.figure_data.figure_digest`)."""
    from .figure_data import figure_digest

    fig = draw(*args, **kwargs)
    fig.savefig(Path(figdir) / fname)
    return {"file": fname, "data": figure_digest(fig)}


def run_jobs(jobs: Iterable[Job], workers: int = 1,
             on_done: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run ``jobs`` and return their results by key; ``on_done(key)`` after each one.

    One worker: in the given order, here (a job's ``needs`` must come before it).  More: in a
    pool of ``workers`` forked processes, a job with ``needs`` submitted once they are done.
    An exception (a job's, or KeyboardInterrupt) ends the pool's processes before it goes on.
    """
    jobs = list(jobs)
    results: dict[str, Any] = {}
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            args = job.args(results) if job.needs else job.args
            results[job.key] = job.fn(*args)
            if on_done is not None:
                on_done(job.key)
        return results
    _run_in_pool(jobs, min(workers, len(jobs)), results, on_done)
    return {job.key: results[job.key] for job in jobs}  # in the jobs' order


def _run_in_pool(jobs: list[Job], workers: int, results: dict,
                 on_done: Callable[[str], None] | None) -> None:
    """:func:`run_jobs` in a pool of forked worker processes (results filled in place)."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    _warm_up()
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                               initializer=_worker_start)
    try:
        waiting = [job for job in jobs if job.needs]
        ready = [job for job in jobs if not job.needs]
        running: dict = {}
        while ready or running:
            while ready and len(running) < workers:  # a short queue: a job ready later (one
                job = ready.pop(0)                     # with needs) goes ahead of the rest
                args = job.args(results) if job.needs else job.args
                running[pool.submit(job.fn, *args)] = job.key
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                key = running.pop(future)
                results[key] = future.result()
                if on_done is not None:
                    on_done(key)
            for job in [j for j in waiting if all(k in results for k in j.needs)]:
                waiting.remove(job)
                ready.insert(0, job)
        if waiting:
            raise SymfallError(f"report jobs wait for jobs that do not exist: "
                               f"{', '.join(j.key for j in waiting)}")
    except BaseException:
        _stop(pool, before)
        raise
    pool.shutdown(wait=True)


def _warm_up() -> None:
    """Load what every worker would otherwise load for itself (the Agg backend, the default
    font) here, once, before the workers are forked; caches only, the bytes drawn are the same."""
    from matplotlib.backends import backend_agg
    from matplotlib.font_manager import FontProperties, findfont, get_font

    get_font(findfont(FontProperties()))
    backend_agg.FigureCanvasAgg  # noqa: B018 (imported for the workers)


def _stop(pool, before: set) -> None:
    """Cancel what has not started, terminate the pool's processes and wait until they are gone
    (the processes this module started: children that were not there before the pool)."""
    import time

    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 2.0
    quiet = 0
    while quiet < 3 and time.monotonic() < deadline:  # one the pool replaces is ended too
        mine = [p for p in multiprocessing.active_children() if p not in before]
        quiet = 0 if mine else quiet + 1
        for process in mine:
            process.terminate()
        for process in mine:
            process.join(timeout=max(0.05, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
        time.sleep(0.01)


def _worker_start() -> None:
    """A worker: Ctrl-C is the parent's to handle; SIGTERM when the parent dies (Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the pool's pipes still end the worker
        pass
