"""Running and checking the soak's cases (test helper; see :mod:`_soak`)."""

from __future__ import annotations

import concurrent.futures
import contextlib
import io
import json
import os
import queue
import random
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from _soak import (HANG_S, ROOT, Case, build_world, changes, draw_case, fault_of, hang_s,
                   relocate, snapshot)
from _soak_faults import damage_cache, fresh_cache

from symfall.io import PACKAGE_DIR

STATUSES = (0, 2, 3, 130)
#: A campaign also exits 1: some run failed or is not admissible (its row says why).
CAMPAIGN_STATUSES = (0, 1, 2, 130)


@dataclass
class Outcome:
    status: int | None
    stdout: str = ""
    stderr: str = ""
    crash: str | None = None  # a traceback (an exception out of main) or "hang"
    seconds: float = 0.0


class _Hang(BaseException):
    """Raised by the alarm in a case that runs too long."""


def _alarm(signum, frame):
    raise _Hang


def run_here(argv: list[str], limit_s: float = HANG_S) -> Outcome:
    """``symfall.cli.main(argv)`` in this process, output captured, with a hang alarm."""
    from symfall.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    t0 = time.perf_counter()
    status, crash = None, None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(argv)
    except _Hang:
        crash = "hang"
    except BaseException:  # noqa: BLE001 - a traceback is what the soak looks for
        crash = traceback.format_exc()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return Outcome(status, out.getvalue(), err.getvalue(), crash, time.perf_counter() - t0)


def _env(cache_home: Path, tmp: Path) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home), TMPDIR=str(tmp))
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _cpu_ticks(pid: int) -> int | None:
    """utime + stime of ``pid`` in clock ticks (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except (OSError, IndexError, ValueError):
        return None


def startup_ticks() -> int:
    """Clock ticks of CPU an interpreter needs before symfall's Ctrl-C handler is in place (the
    moments before it are Python's own, not symfall's: no signal is sent then)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", "import symfall.__main__, symfall.cli"],
                   env=_env(Path("/nonexistent"), Path(os.environ.get("TMPDIR", "/tmp"))),
                   check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return int(cpu * os.sysconf("SC_CLK_TCK") * 1.5) + 3


def run_process(argv: list[str], env: dict, interrupt: tuple[int, bool] | None,
                limit_s: float = HANG_S) -> Outcome:
    """``python -m symfall ARGV`` in its own session; ``interrupt`` = (CPU ticks, to the whole
    group): SIGINT once the process has used that much CPU (or never, if it ends before)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "symfall", *argv], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    if interrupt is not None:
        ticks, group = interrupt
        while proc.poll() is None and time.perf_counter() - t0 < limit_s:
            used = _cpu_ticks(proc.pid)
            if used is not None and used >= ticks:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGINT) if group else proc.send_signal(
                        signal.SIGINT)
                break
            time.sleep(0.002)
    try:
        out, err = proc.communicate(timeout=max(1.0, limit_s - (time.perf_counter() - t0)))
        crash = None
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        crash = "hang"
    _reap_group(proc.pid)
    return Outcome(proc.returncode if crash is None else None, out, err, crash,
                   time.perf_counter() - t0)


def _reap_group(pgid: int, timeout_s: float = 10.0) -> None:
    """Wait until no process of the group ``pgid`` is left (a sweep's workers), then go on."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGKILL)


# --------------------------------------------------------------------------------------------
# Checking an outcome
# --------------------------------------------------------------------------------------------
#: The format each command writes (whatever the output's name): how a whole one reads.
_FORMATS = {"fit": "json", "match-model": "json", "stats-only": "json", "patterns": "json",
            "patterns-csv": "json", "simulate": "npy", "simulate-csv": "lines", "data": "lines",
            "sweep": "lines", "codegen": "folder", "report": "folder"}


def _whole(path: Path, command: str) -> bool:
    """An output of ``command`` as symfall writes it, whole: a folder with its manifest, a
    JSON or .npy file that loads, a text that ends its last line."""
    if not os.path.lexists(path):
        return True
    form = _FORMATS.get(command)
    try:
        if form == "folder":
            return (path / ".symfall-manifest.json").is_file()
        if form == "json":
            json.loads(path.read_text(encoding="utf-8"))
        elif form == "npy":
            import numpy as np

            np.load(path)
        elif form == "lines":
            return path.read_bytes().endswith(b"\n")
    except (OSError, ValueError):
        return False
    return True


def _owned_now(case: Case, status: int | None) -> list[str]:
    """What the command owned in this outcome: its output when it succeeded, when the fit
    wrote its inadmissible model (status 3, by design), when a Ctrl-C came after the output
    was in place (130: whole, checked apart), and a sweep's rows (whole rows, always)."""
    if status in (0, 130) or case.command.name == "sweep" or (
            status == 3 and case.command.name == "fit") or (
            status == 1 and case.command.name.startswith("campaign")):
        return case.owned
    return []


def _campaign_problems(case: Case, outcome: Outcome, sandbox: Path) -> list[str]:
    """A campaign that ran: one row a run of its spec, a model file for each fitted run (no two
    runs' names one file), a folder its next command accepts."""
    import csv

    from symfall.campaign.folder import CampaignFolder
    from symfall.campaign.spec import load_spec

    if case.command.name != "campaign" or outcome.status not in (0, 1):
        return []
    out = Path(case.argv[case.argv.index("-o") + 1])
    spec = load_spec(case.argv[1])
    with open(out / "campaign.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    bad = [] if len(rows) == len(spec.runs) else [f"{len(rows)} rows of {len(spec.runs)} runs"]
    fitted = sum(r["status"] != "failed" for r in rows)
    models = len(list((out / "models").glob("*.json"))) if (out / "models").is_dir() else 0
    if models != fitted:
        bad.append(f"{models} model files of {fitted} fitted runs")
    try:
        with CampaignFolder(out, keys=[r.key for r in spec.runs], write=False):
            pass
    except Exception as exc:  # noqa: BLE001 - what the next command would say
        bad.append(f"the next command refuses the folder: {exc}")
    return bad


def problems(case: Case, outcome: Outcome, before: dict, after: dict,
             sandbox: Path | None = None) -> list[str]:
    """What is wrong with a case's outcome (empty: nothing)."""
    bad = []
    if outcome.crash == "hang":
        bad.append(f"hang (over {hang_s(case.command.name):.0f} s)")
    elif outcome.crash is not None:
        bad.append("traceback: " + outcome.crash.strip().splitlines()[-1])
    allowed = CAMPAIGN_STATUSES if case.command.name.startswith("campaign") else STATUSES
    if outcome.status is not None and outcome.status not in allowed:
        bad.append(f"exit status {outcome.status}")
    if "Traceback" in outcome.stderr:
        bad.append("a traceback on stderr")
    lines = outcome.stderr.strip().splitlines()
    if outcome.status == 1 and case.command.name == "campaign":  # runs without a fitted model
        if any(line.startswith("symfall: error:") for line in lines) or not lines or \
                "have no fitted model" not in lines[-1]:
            bad.append(f"exit 1 without its last line: {lines[-3:]}")
    elif outcome.status not in (None, 0):
        errors = [line for line in lines if line.startswith("symfall: error:")]
        if len(errors) != 1 or not lines or lines[-1] != errors[0]:
            bad.append(f"not one error line: {lines[-3:]}")
        elif outcome.status == 130 and errors[0] != "symfall: error: interrupted":
            bad.append(f"130 without the interrupted line: {errors[0]}")
        if case.fault not in ("signal",) and len(lines) != 1:
            bad.append(f"more than the error line: {lines[:3]}")
    if case.must_refuse and outcome.status not in (2, None):
        bad.append(f"output fault {case.detail!r} not refused (status {outcome.status})")
    owned = _owned_now(case, outcome.status)
    bad += changes(before, after, owned)
    if sandbox is not None and not bad:
        bad += _campaign_problems(case, outcome, sandbox)
    if sandbox is not None and outcome.status == 130:  # a Ctrl-C after the output was in place
        bad += [f"not whole: {rel}" for rel in owned if before.get(rel) != after.get(rel)
                and not _whole(sandbox / rel, case.command.name)]
    return bad


# --------------------------------------------------------------------------------------------
# The campaign
# --------------------------------------------------------------------------------------------
@dataclass
class Summary:
    cases: int = 0
    seconds: float = 0.0
    statuses: Counter = field(default_factory=Counter)
    faults: Counter = field(default_factory=Counter)
    commands: Counter = field(default_factory=Counter)
    failures: list = field(default_factory=list)
    fault_seconds: Counter = field(default_factory=Counter)
    longest: float = 0.0

    def line(self) -> str:
        times = {k: round(v) for k, v in self.fault_seconds.items()}
        return (f"{self.cases} cases in {self.seconds:.0f} s: statuses {dict(self.statuses)}, "
                f"faults {dict(self.faults)} (seconds {times}), longest run "
                f"{self.longest:.1f} s, {len(self.failures)} failing")


class Campaign:
    """The world, the warm cache, and the cases run one after the other."""

    def __init__(self, workdir: Path, seed: int):
        self.workdir, self.seed = workdir, seed
        self.cache_home = workdir / "xdg"
        os.environ["XDG_CACHE_HOME"] = str(self.cache_home)  # (this process's kernel too)
        self.world = build_world(workdir)
        self.ticks = startup_ticks()
        self.package = snapshot(PACKAGE_DIR / "data"), snapshot(PACKAGE_DIR / "simulation" /
                                                                "csrc")
        self.trash: queue.Queue = queue.Queue()
        self.sweeper = threading.Thread(target=self._sweep, daemon=True)
        self.sweeper.start()

    def _sweep(self) -> None:
        while (path := self.trash.get()) is not None:
            shutil.rmtree(path, ignore_errors=True)

    def close(self) -> None:
        """Wait until every sandbox is removed."""
        self.trash.put(None)
        self.sweeper.join()

    def run(self, index: int) -> tuple[Case, Outcome, list[str]]:
        sandbox = self.workdir / f"case-{index}"
        relocate(self.world, sandbox)
        case = draw_case(self.seed, index, sandbox)
        before = snapshot(sandbox)
        tmp = self.workdir / f"tmp-{index}"
        tmp.mkdir()
        outcome = self._outcome(case, tmp)
        after = snapshot(sandbox)
        bad = problems(case, outcome, before, after, sandbox)
        if case.fault in ("signal", "cache"):
            left = [p.name for p in tmp.iterdir() if p.name != "xdg"]
            if left:
                bad.append(f"left in $TMPDIR: {left}")
        self.trash.put(sandbox)  # removed by a thread of its own (unlinking is slow here)
        self.trash.put(tmp)
        return case, outcome, bad

    def _outcome(self, case: Case, tmp: Path) -> Outcome:
        if case.fault == "signal":
            rng = random.Random(f"{self.seed}:{case.index}:signal")
            ticks = self.ticks + rng.randint(0, rng.choice([30, 150]))
            return run_process(case.argv, _env(self.cache_home, tmp), (ticks, rng.random() < 0.3),
                               hang_s(case.command.name))
        if case.fault == "cache":
            return self._cache_case(case, tmp)
        return run_here(case.argv, hang_s(case.command.name))

    def _cache_case(self, case: Case, tmp: Path) -> Outcome:
        """Damage a copy of the warm cache; the run must succeed with at most one warning, and
        the run after it must be silent with the same output."""
        home = tmp / "xdg"
        case.detail = damage_cache(case.detail, fresh_cache(self.cache_home, home))
        first = run_process(case.argv, _env(home, tmp), None)
        if first.status == 0:
            warnings = first.stderr.strip().splitlines()
            if len(warnings) != 1 or not warnings[0].startswith("symfall: warning: cached"):
                first.crash = first.crash or f"not the one cache warning: {warnings}"
            second = run_process(case.argv, _env(home, tmp), None)
            if second.status != 0 or second.stderr or second.stdout != first.stdout:
                first.crash = first.crash or f"the run after it: {second.status} {second.stderr}"
        return first

    def package_unchanged(self) -> bool:
        return self.package == (snapshot(PACKAGE_DIR / "data"),
                                snapshot(PACKAGE_DIR / "simulation" / "csrc"))


def campaign(workdir: Path, seed: int, n: int, only: int | None = None,
             log=None) -> Summary:
    """Run cases 0…n−1 (or only ``only``) of ``seed``; the summary.  The cases that run as
    processes of their own (``signal``, ``cache``) run in a second lane, beside those run in
    this process (each case has its own sandbox and ``$TMPDIR``)."""
    summary = Summary()
    t0 = time.perf_counter()
    c = Campaign(workdir, seed)
    indices = [only] if only is not None else list(range(n))
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as lane:
        apart = {i: lane.submit(c.run, i) for i in indices
                 if fault_of(seed, i) in ("signal", "cache")}
        for index in indices:
            if index not in apart:
                _count(summary, index, *c.run(index), log, n, t0)
            if index % 100 == 99 and not c.package_unchanged():
                summary.failures.append({"case": index,
                                         "problems": ["the package's files changed"]})
        for index, future in apart.items():
            _count(summary, index, *future.result(), log, n, t0)
    if not c.package_unchanged():
        summary.failures.append({"case": None, "problems": ["the package's files changed"]})
    c.close()
    summary.seconds = time.perf_counter() - t0
    return summary


def _count(summary: Summary, index: int, case: Case, outcome: Outcome, bad: list[str], log,
           n: int, t0: float) -> None:
    """Add one case's outcome to ``summary`` (and to the log, every 100 cases and each
    failure)."""
    summary.cases += 1
    summary.statuses[outcome.status if outcome.crash is None else outcome.crash[:4]] += 1
    summary.faults[case.fault] += 1
    summary.fault_seconds[case.fault] += outcome.seconds
    summary.longest = max(summary.longest, outcome.seconds)
    summary.commands[case.command.name] += 1
    if bad:
        summary.failures.append({"case": index, "command": case.command.name,
                                 "fault": case.fault, "detail": case.detail,
                                 "argv": case.argv, "status": outcome.status,
                                 "problems": bad, "stderr": outcome.stderr[-600:]})
    if log is not None and (summary.cases % 100 == 0 or bad):
        print(f"[{summary.cases}/{n}, case {index}] {time.perf_counter() - t0:.0f} s, "
              f"{len(summary.failures)} failing" + (f": {bad}" if bad else ""), file=log,
              flush=True)
