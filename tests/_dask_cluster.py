"""A Dask cluster symfall did not start (test helper): ``dask scheduler`` and ``dask worker``
as separate processes, the way a user deploys one by hand or a job queue does.

Each worker runs without a nanny (``--no-nanny``), so that killing its process is the end of it,
as when a node is lost: nobody restarts it, and the scheduler must run its tasks elsewhere.
Everything the processes write (the scheduler file, the workers' local directories, Dask's
scratch space) is below ``folder``; :meth:`ExternalCluster.close` ends every process it started, killed or not.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

#: How long the processes get to come up (a loaded 2-core machine: a few seconds each).
START_SECONDS = 120.0


def _dask(*args: str) -> list[str]:
    """The ``dask`` command line of this interpreter (``python -m dask ...``)."""
    return [sys.executable, "-m", "dask", *args]


class ExternalCluster:
    """A scheduler and ``workers`` single-threaded workers, each its own process group."""

    def __init__(self, folder: Path, workers: int = 2):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.scheduler_file = self.folder / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.log = self.folder / "dask.log"
        self._log = self.log.open("ab")
        try:
            self._start(workers)
        except BaseException:
            self.close()
            raise

    def _spawn(self, args: list[str]) -> subprocess.Popen:
        tmp = self.folder / "tmp"  # Dask's scratch space and lock files, not $TMPDIR's
        tmp.mkdir(exist_ok=True)
        env = dict(os.environ, TMPDIR=str(tmp), DASK_TEMPORARY_DIRECTORY=str(tmp))
        proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                cwd=self.folder, env=env)
        self.procs.append(proc)
        return proc

    def _start(self, workers: int) -> None:
        self._spawn(_dask("scheduler", "--host", "127.0.0.1", "--port", "0",
                          "--no-dashboard", "--scheduler-file", str(self.scheduler_file)))
        deadline = time.monotonic() + START_SECONDS
        while not self.scheduler_file.exists():
            self._check_alive(deadline)
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        for i in range(workers):
            local = self.folder / f"worker-{i}"
            self._spawn(_dask("worker", "--scheduler-file", str(self.scheduler_file),
                              "--nthreads", "1", "--nworkers", "1", "--no-nanny",
                              "--no-dashboard", "--name", f"external-{i}",
                              "--local-directory", str(local)))
        self.client = self._client(workers, deadline)

    def _check_alive(self, deadline: float) -> None:
        dead = [p.args for p in self.procs if p.poll() is not None]
        if dead or time.monotonic() > deadline:
            raise RuntimeError(f"the Dask cluster did not start ({'exited: ' + str(dead) if dead else 'timeout'}); "
                               f"its log:\n{self.log.read_text(errors='replace')[-3000:]}")
        time.sleep(0.1)

    def _client(self, workers: int, deadline: float):
        import distributed

        client = distributed.Client(self.address, timeout="60s")
        while len(client.scheduler_info()["workers"]) < workers:
            self._check_alive(deadline)
        return client

    def worker_pids(self) -> dict[str, int]:
        """Worker address → its process id."""
        return self.client.run(os.getpid)

    def kill_busy_worker(self) -> int | None:
        """SIGKILL a worker that is processing a task; its pid, or None when none is busy."""
        busy = sorted(w for w, keys in self.client.processing().items() if keys)
        if not busy:
            return None
        pid = self.worker_pids()[busy[0]]
        os.kill(pid, signal.SIGKILL)
        return pid

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            try:
                client.close()
            except Exception:  # noqa: BLE001 - the processes are ended below regardless
                pass
        for proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        for proc in self.procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        self._log.close()

    def __enter__(self) -> "ExternalCluster":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
