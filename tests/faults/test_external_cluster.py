"""A campaign and a sweep on a Dask cluster symfall did not start, one of its workers killed.

``dask scheduler`` and two ``dask worker --no-nanny`` processes are started as separate processes
(:mod:`_dask_cluster`), ``symfall campaign … --scheduler tcp://127.0.0.1:PORT`` (and ``symfall
sweep``) runs in a subprocess as a user runs it, and while a task is on a worker that worker is
SIGKILLed (no nanny brings it back: a lost node).  The scheduler runs its task on the other
worker; the folder must then hold every run's row once, equal, but for where and when it was
made, to the rows of a run on a local cluster.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _campaigns import spec_text
from _dask_cluster import ExternalCluster
from _sim_models import make_model

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")]

ROOT = Path(__file__).resolve().parents[2]
#: Columns that say where and when a row was made (and how the file was read, a timestamp).
VOLATILE = ["wall_s", "worker", "finished_at"]
FILES = ["ball3.5mm-40mM.csv", "ball2.5mm-60mM.csv"]


def _symfall(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "symfall", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _kill_a_worker_mid_run(cluster: ExternalCluster, proc: subprocess.Popen,
                           timeout: float = 600.0) -> int:
    """Wait until a worker holds a task while the command runs, SIGKILL it; its pid."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended before a worker could be killed: {err}")
        pid = cluster.kill_busy_worker()
        if pid is not None:
            return pid
        time.sleep(0.05)
    pytest.fail("no worker ever held a task")


def _finish(proc: subprocess.Popen) -> str:
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err
    assert "Traceback" not in err, err
    return err


def _table(folder: Path, name: str):
    import pandas as pd

    return pd.read_parquet(folder / name).drop(columns=VOLATILE).sort_values("key") \
        .reset_index(drop=True)


def test_a_campaign_on_a_cluster_it_did_not_start_survives_a_killed_worker(tmp_path):
    from symfall.series.campaign_data import write_campaign_example

    example = write_campaign_example(tmp_path / "example", 6000).parent
    for f in FILES:
        shutil.copy(example / f, tmp_path / f)
    (tmp_path / "c.toml").write_text(spec_text(FILES))
    local = _symfall("campaign", str(tmp_path / "c.toml"), "-o", str(tmp_path / "local"),
                     "--workers", "1", "--no-progress")
    _finish(local)
    with ExternalCluster(tmp_path / "cluster", workers=2) as cluster:
        run = _symfall("campaign", str(tmp_path / "c.toml"), "-o", str(tmp_path / "out"),
                       "--scheduler", cluster.address, "--no-progress")
        killed = _kill_a_worker_mid_run(cluster, run)
        _finish(run)
        alive = set(cluster.worker_pids().values())
    assert killed not in alive and len(alive) == 1  # one worker lost, the other did the rest
    records = sorted((tmp_path / "out" / "runs").glob("*.json"))
    keys = [json.loads(p.read_text())["key"] for p in records]
    assert len(keys) == len(FILES) == len(set(keys))  # every run once
    there, here = _table(tmp_path / "out", "campaign.parquet"), _table(tmp_path / "local",
                                                                       "campaign.parquet")
    assert list(there["status"]) == ["ok"] * len(FILES)
    assert there.equals(here), there.compare(here)


SWEEP = """\
[defaults]
model = "{model}"
steps = 2000000
[[grid]]
family = "uniform"
seed = {{ start = 0, count = 8 }}
"""


def test_a_sweep_on_a_cluster_it_did_not_start_survives_a_killed_worker(tmp_path):
    import symfall.sweep as sw

    (tmp_path / "model.json").write_text(json.dumps(make_model("uniform")))
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP.format(model=tmp_path / "model.json"))
    _finish(_symfall("sweep", str(spec), "-o", str(tmp_path / "local.parquet"), "--workers", "1",
                     "--no-progress"))
    with ExternalCluster(tmp_path / "cluster", workers=2) as cluster:
        run = _symfall("sweep", str(spec), "-o", str(tmp_path / "out.parquet"),
                       "--scheduler", cluster.address, "--batch", "1", "--no-progress")
        killed = _kill_a_worker_mid_run(cluster, run)
        _finish(run)
        alive = set(cluster.worker_pids().values())
    assert killed not in alive and len(alive) == 1
    raw = sw.open_store(tmp_path / "out.parquet").read_raw()
    tasks = sw.load_spec(spec).tasks
    assert sorted(r["key"] for r in raw) == sorted(t.key for t in tasks)  # each once
    assert all(r["status"] == "ok" for r in raw)
    there, here = _table(tmp_path, "out.parquet"), _table(tmp_path, "local.parquet")
    assert there.equals(here), there.compare(here)
