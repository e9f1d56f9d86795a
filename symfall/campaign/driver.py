r"""A campaign on Dask's distributed scheduler: the runs as tasks, each row written as it comes.

:func:`run_campaign` opens the campaign's folder (:class:`~symfall.campaign.folder.CampaignFolder`:
checked, locked), leaves out the runs that already have a row (``ok`` or ``inadmissible``; a
``failed`` one is run again), submits the others as Dask tasks
(:func:`symfall.campaign.task.run_one`, a window of them in flight) on a local cluster
(:func:`symfall.sweep.driver.local_cluster`: one single-threaded worker process per core, or
``workers``) or an existing scheduler, and writes
each run's record the moment it comes back: once, atomically.  Only this process writes; a
second result for a run is ignored.  A worker that dies has its run redone elsewhere by the
scheduler (after ``distributed.scheduler.allowed-failures`` deaths the run is a ``failed`` row,
``KilledWorker``).  Ctrl-C stops it: the rows written stay, the run in flight is redone by the
next command.  When every run has a row the table and the report are rebuilt
(:mod:`symfall.campaign.products`).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from ..errors import SymfallError
from .folder import CampaignFolder
from .rows import COLUMNS_DIGEST
from .spec import CampaignSpec, Run, load_spec

__all__ = ["CampaignResult", "run_campaign", "pending_runs", "stale_runs"]


@dataclass(frozen=True)
class CampaignResult:
    """What a campaign did: ``total`` runs, ``skipped`` (a row already there), ``ran`` now,
    ``failed`` and ``inadmissible`` (rows of the spec's runs now), ``wall_s`` of this command,
    ``workers`` (threads at the start), ``rows`` (the spec's rows, in its order)."""

    total: int
    skipped: int
    ran: int
    failed: int
    inadmissible: int
    wall_s: float
    workers: int
    rows: list = field(repr=False)


def _plugin():
    """A worker plugin that imports the fit and loads the C kernel once per worker process."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class SymfallCampaignPlugin(WorkerPlugin):
        name = "symfall-campaign"

        def setup(self, worker):  # noqa: D401 - dask API
            from symfall.campaign.task import warm_up

            warm_up()

    return SymfallCampaignPlugin()


def pending_runs(campaign: CampaignSpec, records: dict) -> list[Run]:
    """The runs without a row, or whose row is ``failed``, or whose record was written by a
    symfall of other columns (:func:`stale_runs`)."""
    return [r for r in campaign.runs
            if records.get(r.key) is None or records[r.key]["row"].get("status") == "failed"
            or _stale(records[r.key])]


def stale_runs(campaign: CampaignSpec, records: dict) -> list[Run]:
    """The runs whose record a symfall of other columns wrote (no digest, or another one):
    they are run again, their records replaced, so that the table's rows have one meaning."""
    return [r for r in campaign.runs if records.get(r.key) is not None and _stale(records[r.key])]


def _stale(record: dict) -> bool:
    """A record written by a symfall of other columns (no digest of them, or another one)."""
    return record.get("columns") != COLUMNS_DIGEST


def _check_options(client, scheduler, workers):
    from ..checks import integer

    if client is not None and (scheduler is not None or workers is not None):
        raise SymfallError("give a client, or a scheduler address, or a number of workers")
    if scheduler is not None and workers is not None:
        raise SymfallError("--workers sets up a local cluster; with --scheduler the cluster's "
                           "own workers run the runs")
    return None if workers is None else integer(workers, "the number of workers", 1)


def run_campaign(spec, output: str | os.PathLike, *, client=None, scheduler: str | None = None,
                 workers: int | None = None, progress: bool | Any = True,
                 on_row: Callable[[dict], None] | None = None) -> CampaignResult:
    """Run a campaign (module docstring) into the folder ``output``; a :class:`CampaignResult`.

    ``spec``: a spec path or a :class:`~symfall.campaign.spec.CampaignSpec`; ``client`` an
    existing ``distributed.Client`` (not closed), ``scheduler`` an address, ``workers`` local worker
    processes; ``progress`` True (stderr), False, or a stream; ``on_row(row)`` after each row is
    written.
    """
    from ..sweep.driver import close_all, connect, require_dask
    from .products import write_products

    t0 = time.perf_counter()
    campaign = spec if isinstance(spec, CampaignSpec) else load_spec(spec)
    workers = _check_options(client, scheduler, workers)
    stream = sys.stderr if progress is True else (progress or None)
    with CampaignFolder(output, keys=[r.key for r in campaign.runs]) as folder:
        records = folder.records()
        pending = pending_runs(campaign, records)
        stale = stale_runs(campaign, records)
        if stream is not None and stale:
            stream.write(f"symfall campaign: {len(stale)} run{'s' if len(stale) != 1 else ''} "
                         f"recorded by a symfall of other columns, run again\n")
        if stream is not None and len(pending) < len(campaign.runs):
            stream.write(f"symfall campaign: {len(campaign.runs) - len(pending)} of "
                         f"{len(campaign.runs)} runs already in {output}, skipped\n")
        nthreads, ran, rows = 0, 0, None
        if pending:
            require_dask()
            owned: list = []
            try:
                client_ = connect(client, scheduler, workers, owned)
                nthreads = _register(client_)
                ran = _drive(client_, pending, folder, records, nthreads, stream, on_row)
                rows = write_products(folder, campaign, records, client_)
            finally:
                close_all(owned)
        if rows is None:  # (nothing ran: no cluster)
            rows = write_products(folder, campaign, records)
    failed = sum(r["status"] == "failed" for r in rows)
    inadmissible = sum(r["status"] == "inadmissible" for r in rows)
    return CampaignResult(len(campaign.runs), len(campaign.runs) - len(pending), ran, failed,
                          inadmissible, time.perf_counter() - t0, nthreads, rows)


def _register(client) -> int:
    """Register the worker plugin; the worker threads of the cluster."""
    register = getattr(client, "register_plugin", None) or client.register_worker_plugin
    register(_plugin(), name="symfall-campaign")
    return sum(client.nthreads().values()) or 1


def _drive(client, pending: list[Run], folder: CampaignFolder, records: dict, nthreads: int,
           stream, on_row) -> int:
    """Submit the runs, a window of them in flight; write each record as it comes back."""
    from distributed import as_completed

    from ..sweep.progress import Progress
    from ..sweep.rows import one_line
    from .task import run_one

    if stream is not None:
        stream.write(f"symfall campaign: {len(pending)} runs on {nthreads} worker "
                     f"thread{'s' if nthreads != 1 else ''}\n")
    queue, by_key = iter(pending), {}
    completed = as_completed([], with_results=True, raise_errors=False)

    def submit() -> None:
        run = next(queue, None)
        if run is not None:
            fut = client.submit(run_one, run, key=f"symfall-campaign-{run.key}", pure=False)
            by_key[fut.key] = run
            completed.add(fut)

    for _ in range(2 * nthreads + 2):
        submit()
    bar = Progress(len(pending), stream, noun="runs") if stream is not None else None
    done = failed = 0
    try:
        for fut, result in completed:
            run = by_key.pop(fut.key, None)
            if run is None:  # a second report of a run already written
                continue
            fut.release()
            submit()
            record = result if isinstance(result, dict) and "row" in result else \
                _lost(run, result, one_line)
            record = _write(folder, run, record, one_line)
            records[run.key] = record
            done += 1
            failed += record["row"]["status"] == "failed"
            if on_row is not None:
                on_row(record["row"])
            if bar is not None:
                bar.update(done, min(len(by_key), nthreads), failed)
    finally:
        if bar is not None:
            bar.finish(done, 0, failed)
    return done


def _write(folder: CampaignFolder, run: Run, record: dict, one_line) -> dict:
    """Write the run's record; one that cannot be written as it is (a model JSON cannot hold) is
    written as a ``failed`` record saying why, so that every run that ends has a record."""
    from .folder import plain_row
    from .task import failed_record

    try:
        folder.write_record(run.key, record["row"], record.get("model"))
    except (ValueError, TypeError, RecursionError) as exc:
        record = failed_record(run, f"its record cannot be written: {one_line(exc)}")
        folder.write_record(run.key, record["row"], None)
    return {"row": plain_row(record["row"]), "model": record.get("model"),
            "columns": COLUMNS_DIGEST}


def _lost(run: Run, result, one_line) -> dict:
    """The record of a run whose task did not come back (KilledWorker, a lost future, …)."""
    from ..sweep.rows import task_error
    from .task import failed_record

    return failed_record(run, one_line(task_error(result)))
