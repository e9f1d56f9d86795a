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


def _command(argv, cwd, env):
    """``python -m symfall campaign ARGV`` in a session of its own, waited for; then every
    process left in its group (the local cluster's workers of a killed command) killed."""
    proc = subprocess.Popen([sys.executable, "-m", "symfall", "campaign", *map(str, argv),
                             "--workers", "1", "--no-progress"], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _, err = proc.communicate(timeout=300)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return proc.returncode, err


def test_the_command_killed_at_each_step_of_its_writes_resumes_with_each_row_once(example,
                                                                                  tmp_path):
    """The resume race, deterministically: ``SYMFALL_KILL_AT=k`` kills ``symfall campaign``
    (SIGKILL) at its k-th write step: the folder made, the first manifest, ``runs/``, the first
    record's temporary and its rename (where the folder used to be left with a record and no
    manifest, refused ever after), the products' pending manifest, a product, the last step.
    Each time the next command resumes: every run has its row once, the records written before
    the kill are kept byte for byte.  Two runs: the second's record is written after the
    first's, so every step has a record before it or after it, as with more runs."""
    files = sorted(p.name for p in example.glob("ball*.csv"))[:2]
    for f in files:
        shutil.copy(example / f, tmp_path / f)
    (tmp_path / "c.toml").write_text(spec_text(files))
    env = dict(os.environ, TMPDIR=str(tmp_path))
    rc, err = _command(["c.toml", "-o", "ref"], tmp_path,
                       {**env, "SYMFALL_KILL_TRACE": str(tmp_path / "trace")})
    assert rc in (0, 1), err
    names = [line.split("\t", 1)[1] for line in (tmp_path / "trace").read_text().splitlines()]
    first_record = next(i for i, n in enumerate(names) if n.startswith("write ") and
                        n.endswith(".json: renamed") and "manifest" not in n)
    first_product = next(i for i, n in enumerate(names) if "campaign.parquet" in n)
    steps = sorted({names.index("campaign folder made"),
                    names.index("write .symfall-manifest.json: renamed"),
                    names.index("campaign runs/ made"), first_record - 2, first_record,
                    first_product - 1, first_product + 2, len(names) - 1})
    for i in steps:
        out = f"out{i + 1}"
        rc, err = _command(["c.toml", "-o", out], tmp_path,
                           {**env, "SYMFALL_KILL_AT": str(i + 1)})
        assert rc == -signal.SIGKILL, (names[i], rc, err)
        runs = tmp_path / out / "runs"
        before = {p.name: p.read_bytes() for p in runs.glob("*.json")} if runs.is_dir() else {}
        rc, err = _command(["c.toml", "-o", out], tmp_path, env)
        assert rc in (0, 1) and "Traceback" not in err, (names[i], err)
        table = read_table(tmp_path / out)
        assert sorted(table["name"]) == sorted(f.removesuffix(".csv") for f in files), names[i]
        assert table["key"].is_unique and len(list(runs.glob("*.json"))) == len(files)
        assert all((runs / name).read_bytes() == data for name, data in before.items())
