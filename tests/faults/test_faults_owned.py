"""Fault tests: no command writes into another command's folder.

A folder holding a symfall manifest (a report, a models folder, a C export, a campaign) is its
command's; every other output of every command (a file, a folder, a sweep's results, a model
updated in place, a campaign) that lies inside it is refused with one line, exit status 2,
nothing changed, so the folder's own command still accepts it afterwards.  The folders are made
without fitting anything (``tests/_campaign_folders.py``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from _campaign_folders import KEYS, campaign_folder, report_folder
from symfall.campaign.folder import CampaignFolder
from symfall.cli import main
from symfall.folders import check_output_folder
from symfall.io import PACKAGE_DIR


def _tree(root: Path) -> dict:
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = (os.readlink(p) if p.is_symlink() else
                                         None if p.is_dir() else p.read_bytes())
    return out


@pytest.fixture
def hosts(tmp_path, model_file, monkeypatch):
    """A campaign folder ``camp`` and a report folder ``rep`` (with a model file in each), a
    model, a trajectory, a sweep spec and a campaign spec beside them; cwd ``tmp_path``."""
    monkeypatch.chdir(tmp_path)
    campaign_folder(tmp_path / "camp", model_file.read_bytes())
    report_folder(tmp_path / "rep", model_file.read_bytes())
    assert model_file == tmp_path / "model.json"
    assert main(["simulate", "model.json", "--steps", "500", "-o", "traj.npy"]) == 0
    assert main(["data", "benchmark", "-o", "data.csv", "--samples", "2000"]) == 0
    (tmp_path / "spec.toml").write_text('[defaults]\nmodel = "model.json"\nsteps = 1000\n'
                                        '[[grid]]\nfamily = "uniform"\nseed = [0]\n')
    (tmp_path / "c.toml").write_text('[[run]]\ndata = "data.csv"\n')
    return tmp_path


#: Every kind of output a command writes, with OUT where it goes (and IN a model file inside).
OUTPUTS = {
    "fit": ["fit", "data.csv", "-o", "OUT/m.json", "--terms", "paper", "--alpha", "0", "-q"],
    "simulate": ["simulate", "model.json", "--steps", "100", "-o", "OUT/t.npy"],
    "simulate-csv": ["simulate", "model.json", "--steps", "100", "-o", "OUT/t.csv"],
    "stats-only": ["simulate", "model.json", "--steps", "1000", "--stats-only", "-o",
                   "OUT/s.json"],
    "patterns": ["patterns", "traj.npy", "--model", "model.json", "-o", "OUT/p.json"],
    "data": ["data", "benchmark", "-o", "OUT/b.csv", "--samples", "100"],
    "sweep-csv": ["sweep", "spec.toml", "-o", "OUT/res.csv", "--no-progress"],
    "sweep-parquet": ["sweep", "spec.toml", "-o", "OUT/res.parquet", "--no-progress"],
    "match-in-place": ["match", "--model", "IN", "--family", "uniform"],
    "codegen": ["codegen", "model.json", "-o", "OUT/c"],
    "campaign": ["campaign", "c.toml", "-o", "OUT/camp2", "--no-progress"],
    "replace-a-listed-file": ["data", "benchmark", "-o", "OUT/LISTED", "--samples", "100"],
}
_IN = {"camp": "camp/models/run0.json", "rep": "rep/models/m.json"}
_LISTED = {"camp": "campaign.csv", "rep": "report.md"}


@pytest.mark.parametrize("host", ["camp", "rep"])
@pytest.mark.parametrize("what", sorted(OUTPUTS))
def test_no_output_of_any_command_goes_into_another_commands_folder(hosts, capsys, host,
                                                                    what):
    argv = [a.replace("OUT", host).replace("IN", _IN[host]).replace("LISTED", _LISTED[host])
            for a in OUTPUTS[what]]
    before = _tree(hosts)
    capsys.readouterr()
    assert main(argv) == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and "inside" in err[0], err
    assert _tree(hosts) == before
    with CampaignFolder(hosts / "camp", keys=KEYS):  # each folder's own command still takes it
        pass
    check_output_folder(hosts / "rep", kind="report")


def test_report_and_models_folders_inside_a_campaign_are_refused_before_any_work(hosts,
                                                                                 capsys):
    before = _tree(hosts)
    for argv in (["report", "-o", "camp/rep", "--quiet"],
                 ["report", "-o", "rep2", "--models", "camp/models2", "--quiet"]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "inside" in err[0] and "campaign" in err[0], err
        assert _tree(hosts) == before


def test_a_campaign_inside_the_package_is_refused_before_anything_runs(hosts, capsys,
                                                                       monkeypatch):
    """``-o <package>/data/newcamp``: one line, no run started (no cluster), no folder made."""
    import symfall.sweep.driver as driver

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started for a campaign that is refused")

    monkeypatch.setattr(driver, "connect", no_cluster)
    before = sorted(os.listdir(PACKAGE_DIR / "data"))
    for out in (PACKAGE_DIR / "data" / "newcamp", PACKAGE_DIR / "newcamp", PACKAGE_DIR.parent):
        capsys.readouterr()
        assert main(["campaign", "c.toml", "-o", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "package" in err[0], err
        assert not (PACKAGE_DIR / "data" / "newcamp").exists()
    assert sorted(os.listdir(PACKAGE_DIR / "data")) == before


def test_an_unwritable_parent_is_refused_before_anything_runs(hosts, capsys, monkeypatch):
    (hosts / "ro").mkdir(mode=0o555)
    if os.geteuid() == 0:  # (root may write anywhere: the check is asked as it would be)
        monkeypatch.setattr(os, "access", lambda path, mode: False)
    import symfall.sweep.driver as driver

    monkeypatch.setattr(driver, "connect", lambda *a, **k: pytest.fail("a cluster started"))
    assert main(["campaign", "c.toml", "-o", "ro/camp", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "permission denied" in err[0], err


def test_a_campaign_manifest_is_known_to_the_folder_rule(hosts, capsys):
    """A report onto a campaign's folder: refused by kind (its manifest is a symfall one)."""
    capsys.readouterr()
    assert main(["codegen", "model.json", "-o", "camp"]) == 2
    err = capsys.readouterr().err
    assert "a campaign's folder" in err, err
    manifest = json.loads((hosts / "camp" / ".symfall-manifest.json").read_text())
    assert manifest["kind"] == "symfall.campaign/1"
