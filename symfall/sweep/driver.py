r"""Sweeps and ensembles of the soft-Lasso simulator on Dask's distributed scheduler.

A *sweep* is a TOML file (``docs/sweeps.md``) whose ``[[grid]]`` tables expand to the cartesian
product of their listed values and whose ``[[task]]`` tables are single tasks, over model files,
mixture families, superpositions (moment matched, Example 2; rule of thumb, Example 1; or the
model's own mixture), parameter overrides (ω², λ, c, d, ε), initial values v_0, v_1, seeds,
steps, burn-in and discretisation.  Each task simulates the recursion (newmain) with the C
kernel, in chunks, and summarises the trajectory with
:func:`symfall.patterns.statistics.pattern_statistics` into one flat row.

The stages, one module each:

* :func:`load_spec` (:mod:`symfall.sweep.spec`) reads and validates the whole spec up front (a
  bad spec is one :class:`~symfall.errors.SymfallError` and nothing is run or written) and
  returns the :class:`Task` list, each keyed by the SHA-256 of its canonical inputs.
* :func:`run_task` (:mod:`symfall.sweep.task`) runs one task (on a worker, or in-process) and
  returns its row; it never raises: a task that fails is a row with ``status = "failed"``.
* :func:`open_store` (:mod:`symfall.sweep.store`) opens the results (Parquet directory of part
  files, or one CSV file), which are appended to as tasks complete and read back deduplicated
  by key (:func:`read_results`).
* :func:`run_sweep` (here) is the Dask driver: a local cluster (one single-threaded worker
  process per core) or an existing scheduler, a worker plugin that loads the C kernel once per
  worker, tasks submitted in a bounded window and collected with ``as_completed``, a progress
  line on stderr and a summary table (:mod:`symfall.sweep.results_table`).

Dask and pyarrow are optional (``pip install 'symfall[distributed]'``); these modules import
them only inside the functions that need them.

Units: time in steps (one sample); ω² per step², λ per step; ε, c, d, k² dimensionless;
velocities (v_0, v_1, thresholds, v̄, W1) in the model's velocity unit; ``wall_s`` in seconds.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import shlex
import sys
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ..checks import integer
from ..errors import SymfallError
from .rows import failed_row, one_line, task_error
from .spec import Sweep, Task, load_spec
from .store import CsvStore, INSTALL_HINT, Store, open_store
from ..temporaries import make_temp_dir, remove_temp_dir
from .progress import Progress
from .results_table import summary_table
from .task import DEFAULT_CHUNK, bundle_size, kernel_error, run_tasks, warm_kernel

__all__ = ["SweepResult", "require_dask", "local_cluster", "connect", "close_all", "run_sweep"]


def require_dask() -> None:
    """Raise :class:`SymfallError` with :data:`INSTALL_HINT` unless dask.distributed imports."""
    try:
        import dask  # noqa: F401
        import distributed  # noqa: F401
    except ImportError:
        raise SymfallError(INSTALL_HINT) from None


def _kernel_plugin():
    """A :class:`distributed.WorkerPlugin` that loads the C kernel when a worker starts.

    Registered once per sweep; the scheduler runs it on every worker that joins, restarted ones
    included, so each worker process compiles (or loads from the cache) the kernel once.
    """
    from distributed.diagnostics.plugin import WorkerPlugin

    class SymfallKernelPlugin(WorkerPlugin):
        name = "symfall-kernel"

        def setup(self, worker):  # noqa: D401 - dask API
            from symfall.sweep.task import warm_kernel as load

            load()

    return SymfallKernelPlugin()


def _register(client) -> None:
    """Register the kernel plugin (:func:`_kernel_plugin`) with the client's cluster."""
    plugin = _kernel_plugin()
    register = getattr(client, "register_plugin", None) or client.register_worker_plugin
    register(plugin, name="symfall-kernel")


def _cores() -> int:
    """The cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def local_cluster(workers: int | None = None, scratch: str | os.PathLike | None = None):
    """The local cluster of a sweep: ``workers`` (default: the cores) single-threaded processes.

    Dask's ``temporary-directory`` (where workers keep their ``dask-scratch-space``) is a
    symfall temporary folder (:func:`symfall.temporaries.make_temp_dir`): ``scratch``, which the caller
    removes after closing the cluster, or else one of the cluster's own, removed when the
    cluster object goes (at the latest when the process exits), so that no sweep leaves
    ``dask-scratch-space`` behind in ``$TMPDIR``.

    No dashboard (its HTTP server on a free port, so that two sweeps on one machine do not
    clash), logs below ERROR silenced.  Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in
    its workers by default, which turns off glibc's dynamic mmap threshold: every trajectory-
    sized array is then a fresh mmap and its pages are faulted in again, and a task of 10⁶ steps
    takes about 1.4 times as long; the sweep's workers run without it (their memory is bounded
    by the chunk, see :func:`run_task`).  Dask's statistical profiler (a stack sample every
    10 ms, for the dashboard the local cluster does not serve) is off as well: a few per cent per
    task on this machine's two cores.
    """
    import dask
    from distributed import LocalCluster

    own = scratch is None
    scratch = make_temp_dir("dask") if own else Path(scratch)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                              "distributed.worker.profile.enabled": False,
                              "temporary-directory": str(scratch)}), _deaf_to_ctrl_c(scratch):
            cluster = LocalCluster(n_workers=workers or _cores(), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL, local_directory=str(scratch),
                                   scheduler_kwargs={"dashboard_address": ":0"})
    except BaseException:
        if own:
            remove_temp_dir(scratch)
        raise
    if own:
        weakref.finalize(cluster, remove_temp_dir, scratch)
    return cluster


@contextlib.contextmanager
def _deaf_to_ctrl_c(folder: Path):
    """Worker processes started in this block ignore SIGINT from their first instruction.

    A Ctrl-C at a terminal goes to the whole process group: a worker still starting would print
    its own KeyboardInterrupt traceback under the sweep's one error line.  The sweep stops its
    workers itself (they also end when this process does), so they are started through a
    two-line ``/bin/sh`` wrapper in ``folder`` that ignores SIGINT before it runs Python (an
    interpreter started with SIGINT ignored keeps it so).  POSIX only; elsewhere a no-op.
    """
    import multiprocessing.spawn as mp_spawn

    python = os.fsdecode(mp_spawn.get_executable())
    if os.name != "posix" or not os.path.exists("/bin/sh"):
        yield
        return
    wrapper = folder / "python-ignoring-sigint"
    wrapper.write_text(f"#!/bin/sh\ntrap '' INT\nexec {shlex.quote(python)} \"$@\"\n")
    wrapper.chmod(0o700)
    mp_spawn.set_executable(str(wrapper))
    try:
        yield
    finally:
        mp_spawn.set_executable(python)


class _Scratch:
    """A sweep's Dask scratch folder, closed (removed) like the cluster it serves.

    Closed after the cluster, it first ends the worker processes started since it was made that
    are still alive: a Ctrl-C in the cluster's start-up leaves workers starting (they ignore
    SIGINT, :func:`_deaf_to_ctrl_c`) that would create their ``dask-scratch-space`` in the
    folder again after it was removed, and leave it in ``$TMPDIR``.
    """

    def __init__(self):
        import multiprocessing

        self._before = set(multiprocessing.active_children())
        self.path = make_temp_dir("dask")

    def close(self) -> None:
        _end_children(self._before)
        remove_temp_dir(self.path)


def _end_children(keep: set, grace_s: float = 10.0) -> None:
    """SIGTERM this process's multiprocessing children not in ``keep``, wait up to ``grace_s``
    for them, SIGKILL the ones left and reap them."""
    import multiprocessing

    left = [p for p in multiprocessing.active_children() if p not in keep]
    for proc in left:
        proc.terminate()
    deadline = time.monotonic() + grace_s
    for proc in left:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in left:
        if proc.is_alive():
            proc.kill()
            proc.join(5.0)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    total : tasks in the spec (duplicates merged); skipped : already done before this run;
    ran : tasks run now; failed : tasks whose row is ``failed`` in the results now (this run's
    and earlier ones'); duplicates : duplicate tasks merged; wall_s : seconds of this run;
    workers : worker threads in the cluster at the start; rows : key → row of the spec's tasks.
    """

    total: int
    skipped: int
    ran: int
    failed: int
    duplicates: int
    wall_s: float
    workers: int
    rows: dict = field(repr=False)


# --------------------------------------------------------------------------------------------
# The steps of a sweep
# --------------------------------------------------------------------------------------------
def _check_options(chunk, batch, client, scheduler, workers) -> tuple[int, Any, Any]:
    """(chunk, batch, workers), checked: positive integers, and one way to reach a cluster."""
    chunk = integer(chunk, "chunk", 1)
    if batch is not None:
        batch = integer(batch, "the batch size", 1)
    if client is not None and (scheduler is not None or workers is not None):
        raise SymfallError("give a client, or a scheduler address, or a number of workers")
    if scheduler is not None and workers is not None:
        raise SymfallError("--workers sets up a local cluster; with --scheduler the cluster's "
                           "own workers run the tasks")
    if workers is not None:
        workers = integer(workers, "the number of workers", 1)
    return chunk, batch, workers


def _pending(sweep: Sweep, store: Store, output, stream) -> tuple[list[Task], int]:
    """(the tasks without an ``ok`` row in the results, how many were skipped)."""
    existing = store.rows()
    done_ok = {r["key"] for r in existing if r["status"] == "ok"}
    pending = [t for t in sweep.tasks if t.key not in done_ok]
    skipped = len(sweep.tasks) - len(pending)
    if stream is not None and skipped:
        stream.write(f"symfall sweep: {skipped} of {len(sweep.tasks)} tasks already in "
                     f"{output}, skipped\n")
    return pending, skipped


def connect(client, scheduler: str | None, workers: int | None, owned: list,
            before_local: Callable[[], None] | None = None):
    """The client to run on: given, on ``scheduler``, or on a new local cluster of ``workers``
    (``before_local()`` called first) whose Dask scratch space is a symfall temporary folder,
    removed after the cluster closes.  What it opens (the scratch folder, a cluster, a client)
    goes into ``owned`` as it is opened, to be closed after (:func:`close_all`).  Sweeps and
    campaigns connect through it."""
    from distributed import Client

    if client is not None:
        return client
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SymfallError(f"cannot connect to the scheduler {scheduler}: "
                               f"{one_line(exc)}") from None
        owned.append(client)
        return client
    if before_local is not None:
        before_local()
    scratch = _Scratch()
    owned.append(scratch)  # removed after the cluster is closed
    cluster = local_cluster(workers, scratch.path)
    owned.append(cluster)
    client = Client(cluster)
    owned.append(client)
    return client


def _warm_kernel() -> None:
    """Load (compile) the kernel here first: the workers then find it cached."""
    if warm_kernel() is None:
        raise SymfallError(f"no C kernel: {kernel_error()}; sweeps need the C backend")


def _connect(client, scheduler: str | None, workers: int | None, owned: list):
    """:func:`connect`, the C kernel compiled first for a local cluster."""
    return connect(client, scheduler, workers, owned, _warm_kernel)


def close_all(owned: list) -> None:
    """Close what :func:`connect` opened, the client before its cluster; never raises."""
    for obj in reversed(owned):
        try:
            obj.close()
        except Exception:  # noqa: BLE001 - closing must not mask the real error
            pass


def _finish(sweep: Sweep, store: Store, written: set[str], stream) -> tuple[dict, int]:
    """Compact the results in spec order; (key → row of the spec's tasks, failed), the table."""
    rows = store.rows()
    by_key = {r["key"]: r for r in rows}
    order = {t.key: i for i, t in enumerate(sweep.tasks)}
    rows.sort(key=lambda r: order.get(r["key"], len(order)))
    if written or len(store.read_raw()) != len(rows):
        store.compact(rows)
    spec_rows = {t.key: by_key[t.key] for t in sweep.tasks if t.key in by_key}
    failed = sum(1 for r in spec_rows.values() if r["status"] != "ok")
    if stream is not None:
        stream.write(summary_table(sweep.tasks, spec_rows) + "\n")
    return spec_rows, failed


def run_sweep(spec: str | os.PathLike | Sweep, output: str | os.PathLike, *,
              client=None, scheduler: str | None = None, workers: int | None = None,
              chunk: int = DEFAULT_CHUNK, batch: int | None = None,
              progress: bool | Any = True, flush_seconds: float = 1.0,
              on_row: Callable[[dict, Any], None] | None = None) -> SweepResult:
    """Run a sweep on Dask and write its results; returns a :class:`SweepResult`.

    Parameters
    ----------
    spec : a spec path (validated whole first, :func:`load_spec`) or a :class:`Sweep`.
    output : ``*.parquet`` (a directory of part files) or ``*.csv``; existing results are kept,
        the tasks with an ``ok`` row there are skipped (failed ones are run again).
    client : an existing ``distributed.Client`` to use (it is not closed).
    scheduler : the address of an existing scheduler (``tcp://host:8786``).
    workers : the number of local worker processes (default: one per core); local only.
    chunk : steps per simulated chunk and samples per statistics read (memory bound).
    batch : tasks per Dask task (default :func:`bundle_size`'s choice); a bundle's rows are
        written when the bundle completes.
    progress : True (stderr), False, or a stream to draw the progress bar on.
    flush_seconds : Parquet: completed rows are written as one part file at least this often.
    on_row : called as ``on_row(row, client)`` after each row is recorded (tests, monitoring).

    The tasks go to Dask in bundles (:func:`bundle_size`, ``batch``), a window of
    2·threads + 2 bundles in flight.  Every submitted task's row is recorded exactly once: a
    worker that dies has its bundles re-run elsewhere by the scheduler (after
    ``distributed.scheduler.allowed-failures`` deaths the bundle's tasks are recorded as failed:
    ``KilledWorker``); the driver writes rows, workers never do, and it ignores a second result
    for a key it has recorded.
    """
    t_start = time.perf_counter()
    require_dask()
    sweep = spec if isinstance(spec, Sweep) else load_spec(spec)
    store = open_store(output)
    chunk, batch, workers = _check_options(chunk, batch, client, scheduler, workers)
    stream = sys.stderr if progress is True else (progress or None)
    pending, skipped = _pending(sweep, store, output, stream)
    nthreads = 0
    written: set[str] = set()
    owned: list = []
    try:
        if pending:
            client = _connect(client, scheduler, workers, owned)
            _register(client)
            nthreads = sum(client.nthreads().values()) or 1
            if stream is not None:
                stream.write(f"symfall sweep: {len(pending)} tasks on {nthreads} worker "
                             f"thread{'s' if nthreads != 1 else ''}\n")
            _drive(client, pending, store, chunk, nthreads, stream, flush_seconds, on_row,
                   written, batch)
    finally:
        close_all(owned)
    spec_rows, failed = _finish(sweep, store, written, stream)
    return SweepResult(len(sweep.tasks), skipped, len(written), failed, sweep.duplicates,
                       time.perf_counter() - t_start, nthreads, spec_rows)


# --------------------------------------------------------------------------------------------
# The Dask loop
# --------------------------------------------------------------------------------------------
class _Window:
    """The bundles of a sweep on Dask: submitted a window at a time, collected as they complete."""

    def __init__(self, client, bundles: Sequence[list[Task]], chunk: int):
        from distributed import as_completed

        self.client, self.chunk = client, chunk
        self.queue = iter(bundles)
        self.by_dask_key: dict = {}
        self.completed = as_completed([], with_results=True, raise_errors=False)
        self.in_flight = 0

    def submit_next(self) -> bool:
        """Submit the next bundle (a Dask task of :func:`run_tasks`); False when none is left."""
        bundle = next(self.queue, None)
        if bundle is None:
            return False
        digest = hashlib.sha256("".join(t.key for t in bundle).encode()).hexdigest()
        fut = self.client.submit(run_tasks, bundle, self.chunk, key=f"symfall-sweep-{digest}",
                                 pure=False)
        self.by_dask_key[fut.key] = bundle
        self.completed.add(fut)
        self.in_flight += 1
        return True

    def fill(self, window: int) -> None:
        """Submit up to ``window`` bundles."""
        for _ in range(window):
            if not self.submit_next():
                break

    def take(self, fut) -> list[Task] | None:
        """The bundle of a completed future, None for a second report of one already taken."""
        bundle = self.by_dask_key.pop(fut.key, None)
        if bundle is not None:
            self.in_flight -= 1
        return bundle


def _bundle_rows(result, bundle: Sequence[Task]) -> list[dict]:
    """The rows of a completed bundle: its result, or a failed row per task if it did not run."""
    if isinstance(result, list) and [r.get("key") for r in result] == [t.key for t in bundle]:
        return result
    # the bundle could not run: KilledWorker, a cancelled future, lost data …
    return [failed_row(t, one_line(task_error(result))) for t in bundle]


def _drive(client, pending: Sequence[Task], store: Store, chunk: int, nthreads: int, stream,
           flush_seconds: float, on_row, written: set[str], batch: int | None) -> None:
    """Submit ``pending`` in bundles, a window of them in flight; record the rows as they come."""
    size = bundle_size(pending, nthreads, batch)
    window = _Window(client, [list(pending[i:i + size]) for i in range(0, len(pending), size)],
                     chunk)
    window.fill(2 * nthreads + 2)
    bar = Progress(len(pending), stream) if stream is not None else None
    buffer: list[dict] = []
    last_flush = time.perf_counter()
    failed = 0
    csv_store = isinstance(store, CsvStore)
    try:
        for fut, result in window.completed:
            bundle = window.take(fut)
            if bundle is None:  # a second report of a future already recorded
                continue
            rows = _bundle_rows(result, bundle)
            fut.release()
            window.submit_next()
            for row in rows:
                if row["key"] in written:
                    continue
                written.add(row["key"])
                failed += row["status"] != "ok"
                buffer.append(row)
            now = time.perf_counter()
            if csv_store or now - last_flush >= flush_seconds or window.in_flight == 0:
                store.append(buffer)
                buffer = []
                last_flush = now
            if on_row is not None:
                for row in rows:
                    on_row(row, client)
            if bar is not None:
                running = min(window.in_flight, nthreads)
                bar.update(len(written), min(running * size, len(pending) - len(written)),
                           failed)
    finally:
        store.append(buffer)  # also on Ctrl-C: what completed is kept
        if bar is not None:
            bar.finish(len(written), 0, failed)
