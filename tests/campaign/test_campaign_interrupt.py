"""Ctrl-C in a campaign: exit status 130 soon after SIGINT with the one error line, only whole
records left, and the rerun finishes with each run's row exactly once (the records written
before the signal kept as they were); neither leaves anything in $TMPDIR (Dask's scratch space
included)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from _campaigns import spec_text
from _listing import settled_listing
from symfall.campaign.folder import CampaignFolder
from symfall.campaign.products import read_table

pytestmark = pytest.mark.slow

#: Seconds from SIGINT to the exit allowed (the house bound is one second; a loaded machine
#: may take longer to schedule the process, so the test leaves room: see bench_interrupt.py).
BOUND_S = 10.0


def _campaign(argv, cwd, env):
    return subprocess.Popen([sys.executable, "-m", "symfall", "campaign", *map(str, argv)],
                            cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env)


def test_an_interrupted_campaign_resumes_with_each_row_once(example, tmp_path):
    files = sorted(p.name for p in example.glob("ball*.csv"))[:8]
    for f in files:
        shutil.copy(example / f, tmp_path / f)
    (tmp_path / "c.toml").write_text(spec_text(files))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    proc = _campaign(["c.toml", "-o", "out", "--workers", "2"], tmp_path, env)
    deadline = time.monotonic() + 300
    while not list((tmp_path / "out" / "runs").glob("*.json")):  # the first row is written
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=3 * BOUND_S)
    finally:
        proc.kill()
    elapsed, err = time.perf_counter() - sent, proc.stderr.read()
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "symfall: error: interrupted"
    assert "Traceback" not in err and elapsed < BOUND_S, (elapsed, err)
    with CampaignFolder(tmp_path / "out") as folder:  # only whole records, all vouched for
        before = {p.name: p.read_bytes() for p in (tmp_path / "out" / "runs").iterdir()}
        assert 1 <= len(folder.records()) == len(before) < len(files)
    assert not (tmp_path / "out" / "campaign.parquet").exists()
    assert settled_listing(tmp) == []
    again = subprocess.run([sys.executable, "-m", "symfall", "campaign", "c.toml", "-o", "out",
                            "--workers", "2", "--no-progress"], cwd=tmp_path,
                           capture_output=True, text=True, env=env)
    assert again.returncode in (0, 1), again.stderr
    assert settled_listing(tmp) == []
    table = read_table(tmp_path / "out")
    assert sorted(table["name"]) == sorted(f.removesuffix(".csv") for f in files)
    assert table["key"].is_unique and len(list((tmp_path / "out" / "runs").iterdir())) == len(files)
    after = {p.name: p.read_bytes() for p in (tmp_path / "out" / "runs").iterdir()}
    assert all(after[name] == data for name, data in before.items())
