"""A kill at every point of a campaign folder's write sequence leaves a folder the next command
resumes, with nothing lost.

The race this closes: a kill between a run's first record and the folder's first manifest left
``runs/KEY.json`` in a folder without a manifest, and every later command refused its own folder
("holds other files: runs/….json").  Now the manifest comes first, and a folder holding only
valid records of the spec is adopted.  Each case forks a child that runs the folder's write
sequence (:mod:`_campaign_folders`: records, then products, as the driver writes them) armed to
SIGKILL itself at the k-th kill point (:func:`symfall.ownership.kill_point`), for every k the
sequence reaches; the parent then opens the folder as the next command would, checks every record
left is whole, resumes, and compares the result with an uninterrupted run, byte for byte.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import pytest

from _campaign_folders import KEYS, row, write_sequence
from symfall.campaign.folder import CampaignFolder, record_bytes
from symfall.errors import SymfallError
from symfall.ownership import arm_kill_points, temp_name

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork start method")


def _tree(root: Path) -> dict:
    if not root.exists():
        return {}
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes()
            for p in sorted(root.rglob("*"))}


def _in_child(work, kill_at: int | None = None, trace: Path | None = None) -> int:
    """Run ``work()`` in a forked child armed to die at kill point ``kill_at``; its wait status."""
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code = 0
        try:
            arm_kill_points(kill_at, trace)
            work()
        except BaseException:  # noqa: BLE001 - reported by the exit status
            code = 3
        finally:
            os._exit(code)
    return os.waitpid(pid, 0)[1]


#: The two commands of a campaign's life: the first (a new folder: records 0 and 1, then the
#: products with a figure), and a resume (records 1 and 2 again and the products without the
#: figure, so a stale file and a folder symfall made are removed).
SCENARIOS = {"new folder": (None, range(2), True), "resume": (range(1), range(1, 3), False)}


def _start(out: Path, before) -> None:
    if before is not None:
        write_sequence(out, before)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_a_kill_at_every_point_of_the_write_sequence_leaves_a_folder_that_resumes(tmp_path,
                                                                                  scenario):
    before, records, figures = SCENARIOS[scenario]
    (tmp_path / "thesis.tex").write_text("mine\n")  # the user's, beside the folder
    ref = tmp_path / "ref"
    _start(ref, before)
    status = _in_child(lambda: write_sequence(ref, records, figures),
                       trace=tmp_path / "trace")
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
    points = (tmp_path / "trace").read_text().splitlines()
    assert len(points) >= 20 and any("campaign folder made" in p for p in points) == \
        (before is None)
    want = _tree(ref)
    whole = {f"runs/{KEYS[i]}.json": record_bytes(KEYS[i], row(i), None) for i in range(3)}
    for k in range(1, len(points) + 1):
        out = tmp_path / f"out{k}"
        _start(out, before)
        status = _in_child(lambda: write_sequence(out, records, figures), kill_at=k)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, points[k - 1]
        try:
            with CampaignFolder(out, keys=KEYS) as folder:  # the next command takes it
                left = {rel: (out / rel).read_bytes() for rel in folder.files
                        if rel.startswith("runs/")}
        except SymfallError as exc:
            pytest.fail(f"killed after {points[k - 1]!r}: {exc}")
        assert all(whole[rel] == data for rel, data in left.items()), points[k - 1]
        write_sequence(out, records, figures)
        assert _tree(out) == want, points[k - 1]
        shutil.rmtree(out)
    assert (tmp_path / "thesis.tex").read_text() == "mine\n"


def test_the_manifest_is_written_before_the_first_record(tmp_path):
    out = tmp_path / "out"
    assert _in_child(lambda: write_sequence(out, range(2)), trace=tmp_path / "t") == 0
    names = [line.split("\t", 1)[1] for line in (tmp_path / "t").read_text().splitlines()]
    first_manifest = names.index("write .symfall-manifest.json: renamed")
    first_record = next(i for i, n in enumerate(names) if n.startswith(f"write {KEYS[0]}"))
    assert first_manifest < names.index("campaign runs/ made") < first_record


def _manifestless(out: Path, keys) -> None:
    """A folder as a symfall that wrote a record before the manifest left it at a kill."""
    (out / "runs").mkdir(parents=True)
    for i, key in enumerate(keys):
        (out / "runs" / f"{key}.json").write_bytes(record_bytes(key, row(i % 3), None))


def test_a_folder_holding_only_valid_records_of_the_spec_is_adopted(tmp_path):
    out = tmp_path / "out"
    _manifestless(out, KEYS[:2])
    (out / "runs" / temp_name(f"{KEYS[2]}.json")).write_bytes(b"{\"half")  # a killed write
    with CampaignFolder(out, keys=KEYS) as folder:
        assert sorted(folder.records()) == sorted(KEYS[:2])
    write_sequence(out, range(3))
    manifest = json.loads((out / ".symfall-manifest.json").read_text())
    assert sorted(k for k in manifest["files"] if k.startswith("runs/")) == \
        sorted(f"runs/{k}.json" for k in KEYS)


@pytest.mark.parametrize("extra", ["another spec's record", "an edited record", "a user's file",
                                   "an empty folder", "a look-alike temporary"])
def test_a_folder_without_a_manifest_is_adopted_only_when_all_of_it_is_the_specs(tmp_path,
                                                                                extra):
    out = tmp_path / "out"
    _manifestless(out, KEYS[:1])
    if extra == "another spec's record":
        _manifestless(tmp_path / "other", ["f" * 64])
        shutil.copy(tmp_path / "other" / "runs" / f"{'f' * 64}.json", out / "runs")
    elif extra == "an edited record":
        path = out / "runs" / f"{KEYS[0]}.json"
        path.write_text(path.read_text().replace("why 0", "why not"))
    elif extra == "a user's file":
        (out / "notes.txt").write_text("mine\n")
    elif extra == "an empty folder":
        (out / "runs" / "mine").mkdir()
    else:
        (out / "runs" / ".symfall-tmp-notes.txt.tmp").write_text("mine\n")
    before = _tree(out)
    with pytest.raises(SymfallError, match="holds other files"):
        CampaignFolder(out, keys=KEYS).open()
    assert _tree(out) == before


def test_a_dry_run_removes_nothing_not_even_a_killed_writers_temporary(tmp_path):
    out = tmp_path / "out"
    write_sequence(out, range(1))
    leftover = out / "runs" / temp_name("x.json")
    leftover.write_text("{")
    with CampaignFolder(out, keys=KEYS, write=False) as folder:
        assert len(folder.records()) == 1
    assert leftover.exists()
    with CampaignFolder(out, keys=KEYS):
        pass
    assert not leftover.exists()


def test_a_lock_held_for_an_instant_is_waited_for_and_a_held_one_refused(tmp_path):
    """A process another thread is starting holds a copy of the lock between its fork and its
    exec (the soak's 1 case in 10⁴: "being written by another symfall campaign" just after a
    campaign had ended): the next command waits for it; a campaign writing the folder holds it
    for good and the next one is refused."""
    import fcntl
    import time

    out = tmp_path / "out"
    write_sequence(out, range(1))
    ready_r, ready_w = os.pipe()
    pid = os.fork()
    if pid == 0:
        fd = os.open(out, os.O_RDONLY)
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(ready_w, b"x")
        time.sleep(0.4)
        os._exit(0)
    os.read(ready_r, 1)
    with CampaignFolder(out, keys=KEYS) as folder:  # (waits the 0.4 s out)
        assert len(folder.records()) == 1
        with pytest.raises(SymfallError, match="being written by another symfall campaign"):
            CampaignFolder(out, keys=KEYS).open()
    os.waitpid(pid, 0)
