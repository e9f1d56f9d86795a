"""Fault tests: every way symfall writes keeps what a user had (symfall.io's one rule).

Each test runs the command line as a user would, then checks the exit status, that the first
stderr line is the one ``symfall: error:`` line (no traceback), and that every file that existed
before is byte-identical afterwards.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from symfall.cli import main
from symfall.folders import OutputFolder
from symfall.temporaries import remove_stale_temporaries
from symfall.ownership import MANIFEST, temp_name

#: A report that is quick to make: the folder rules do not need the figures and statistics.
REPORT_FAST = ["--replicates", "99", "--stats-steps", "1000", "--stats-runs", "2", "--figures",
               "1", "--quiet"]


def _snapshot(root: Path) -> dict[str, bytes]:
    """Every regular file under ``root`` (relative path → bytes)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def _one_error(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert lines and lines[0].startswith("symfall: error:"), err
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _cli(*argv, cwd=None, umask=None, env=None) -> subprocess.CompletedProcess:
    def pre():
        if umask is not None:
            os.umask(umask)
    return subprocess.run([sys.executable, "-m", "symfall", *map(str, argv)], cwd=cwd,
                          capture_output=True, text=True, preexec_fn=pre, timeout=300,
                          env=env)


@pytest.fixture
def data_file(tmp_path) -> Path:
    from symfall.series.synthetic import benchmark_path

    path = tmp_path / "mydata.csv"
    path.write_bytes(benchmark_path().read_bytes())
    return path


# --------------------------------------------------------------------------------------------
# 1. A report never deletes a folder it did not write
# --------------------------------------------------------------------------------------------
def test_report_keeps_a_project_folder_that_holds_a_fit_json(tmp_path, monkeypatch, capsys,
                                                             data_file):
    """A user's project folder: proj/ with data, a thesis and fit.json given as --models."""
    monkeypatch.chdir(tmp_path)
    proj = tmp_path / "proj"
    proj.mkdir()
    data = proj / "mydata.csv"
    data.write_bytes(data_file.read_bytes())
    (proj / "thesis.tex").write_text("x\n")
    assert main(["fit", str(data), "-o", str(proj / "fit.json"), "--terms", "paper",
                 "--alpha", "0", "-q"]) == 0
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["report", "--data", str(data), "-o", "rep", "--models", "proj",
                 *REPORT_FAST]) == 2
    _one_error(capsys.readouterr().err, "--models proj", "holds other files")
    assert _snapshot(tmp_path) == before
    assert not (tmp_path / "rep").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".symfall-tmp")]


def test_report_folder_with_a_report_json_and_other_files_is_refused(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.chdir(tmp_path)
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "report.json").write_text("{}\n")  # the old marker rule replaced this folder whole
    (rep / "notes.md").write_text("mine\n")
    before = _snapshot(tmp_path)
    assert main(["report", "-o", "rep", *REPORT_FAST]) == 2
    _one_error(capsys.readouterr().err, "-o rep", "holds other files")
    assert _snapshot(tmp_path) == before


@pytest.mark.slow
def test_report_replaces_its_own_previous_output_but_not_an_edited_one(tmp_path, monkeypatch,
                                                                      capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["report", "-o", "rep", *REPORT_FAST]) == 0
    manifest = json.loads((tmp_path / "rep" / MANIFEST).read_text())
    assert "report.json" in manifest["files"] and "models/fit.json" in manifest["files"]
    assert "models/mm-uniform.json" in manifest["files"]
    assert not [f for f in manifest["files"] if f.startswith("models/c/")]  # C only on demand
    assert main(["report", "-o", "rep", *REPORT_FAST, "--seed", "7"]) == 0  # its own: replaced
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["seed"] == 7
    (tmp_path / "rep" / "report.md").write_text("my edits\n")
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["report", "-o", "rep", *REPORT_FAST]) == 2
    _one_error(capsys.readouterr().err, "report.md", "changed since symfall wrote it")
    assert _snapshot(tmp_path) == before


# --------------------------------------------------------------------------------------------
# 2. A file output is a regular file, never an input, and a link stays a link
# --------------------------------------------------------------------------------------------
def _special(kind: str, path: Path) -> None:
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(str(path))
        s.close()
    elif kind == "device":
        try:
            os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # a /dev/null of our own
        except PermissionError:
            pytest.skip("creating a device node needs root")
    else:
        path.mkdir()


@pytest.mark.parametrize("kind, words", [("fifo", "a FIFO"), ("socket", "a socket"),
                                         ("device", "a character device"),
                                         ("dir", "it is a directory")])
def test_an_output_that_is_not_a_regular_file_is_refused(tmp_path, capsys, model_file, kind,
                                                         words):
    out = tmp_path / "out.npy"
    _special(kind, out)
    mode = os.lstat(out).st_mode
    assert main(["simulate", str(model_file), "--steps", "10", "-o", str(out)]) == 2
    _one_error(capsys.readouterr().err, words)
    assert os.lstat(out).st_mode == mode  # still what it was, not a regular file


def test_fit_refuses_to_overwrite_its_own_data(tmp_path, capsys, data_file):
    before = _snapshot(tmp_path)
    assert main(["fit", str(data_file), "-o", str(data_file), "--terms", "paper"]) == 2
    _one_error(capsys.readouterr().err, "this command's input")
    assert _snapshot(tmp_path) == before


def test_fit_refuses_its_data_through_a_symlink(tmp_path, capsys, data_file):
    link = tmp_path / "link.json"
    link.symlink_to(data_file.name)
    before = _snapshot(tmp_path)
    assert main(["fit", str(data_file), "-o", str(link), "--terms", "paper"]) == 2
    _one_error(capsys.readouterr().err, "this command's input")
    assert _snapshot(tmp_path) == before and link.is_symlink()


def test_patterns_refuses_to_overwrite_its_trajectory(tmp_path, capsys, model_file):
    traj = tmp_path / "tr.npy"
    assert main(["simulate", str(model_file), "--steps", "200", "-o", str(traj)]) == 0
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["patterns", str(traj), "-o", str(traj)]) == 2
    _one_error(capsys.readouterr().err, "this command's input")
    assert _snapshot(tmp_path) == before


def test_simulate_stats_only_refuses_to_overwrite_its_model(tmp_path, capsys, model_file):
    """``simulate --stats-only -o`` (new with the fused statistics): its model file, directly or
    through a symlink, and a folder are refused; nothing changes."""
    link = tmp_path / "link.json"
    link.symlink_to(model_file)
    (tmp_path / "folder.json").mkdir()
    before = _snapshot(tmp_path)
    for out, words in ((model_file, "this command's input"), (link, "this command's input"),
                       (tmp_path / "folder.json", "")):
        capsys.readouterr()
        assert main(["simulate", str(model_file), "--steps", "200", "--stats-only",
                     "-o", str(out)]) == 2
        _one_error(capsys.readouterr().err, words)
        assert _snapshot(tmp_path) == before


def test_a_symlinked_output_replaces_its_target_and_stays_a_link(tmp_path, model_file):
    target = tmp_path / "real.npy"
    target.write_bytes(b"old")
    link = tmp_path / "link.npy"
    link.symlink_to(target.name)
    assert main(["simulate", str(model_file), "--steps", "10", "-o", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == target.name
    import numpy as np

    assert np.load(target).shape == (10,)


def test_match_still_updates_its_model_file_in_place(tmp_path, sim_model):
    del sim_model["mixture"]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(sim_model))
    assert main(["match", "--model", str(path), "--family", "uniform"]) == 0
    assert "mixture" in json.loads(path.read_text())


# --------------------------------------------------------------------------------------------
# 3. codegen follows the folder rule
# --------------------------------------------------------------------------------------------
def test_codegen_keeps_a_users_makefile(tmp_path, capsys, model_file):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "Makefile").write_text("all:\n\techo mine\n")
    before = _snapshot(tmp_path)
    assert main(["codegen", str(model_file), "-o", str(out)]) == 2
    _one_error(capsys.readouterr().err, "Makefile", "holds other files")
    assert _snapshot(tmp_path) == before


def test_codegen_replaces_its_own_export_and_refuses_an_edited_one(tmp_path, capsys, model_file):
    out = tmp_path / "export"
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert set(listed) == {"main.c", "Makefile", "symfall_kernel.c", "symfall.h",
                           "symfall_pcg64.h", "symfall_mixture.h", "symfall_model.h"}
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0  # its own: replaced
    (out / "main.c").write_text("/* my changes */\n")
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["codegen", str(model_file), "-o", str(out)]) == 2
    _one_error(capsys.readouterr().err, "main.c", "changed since symfall wrote it")
    assert _snapshot(tmp_path) == before


def test_output_folder_left_by_an_error_inside_is_unchanged(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as staging:
        (staging / "a.txt").write_text("one\n")
    before = _snapshot(tmp_path)
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(out) as staging:
            (staging / "a.txt").write_text("two\n")
            raise KeyboardInterrupt
    assert _snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# --------------------------------------------------------------------------------------------
# 7, 8. No traceback; the first stderr line is the error; --quiet silences warnings
# --------------------------------------------------------------------------------------------
def test_codegen_of_a_model_whose_units_are_a_string(tmp_path, capsys, sim_model):
    sim_model["data"]["units"] = "cm/s"
    path = tmp_path / "m.json"
    path.write_text(json.dumps(sim_model))
    before = _snapshot(tmp_path)
    assert main(["codegen", str(path), "-o", str(tmp_path / "c")]) == 2
    _one_error(capsys.readouterr().err, "data.units")
    assert _snapshot(tmp_path) == before


def test_sweep_spec_nested_500_deep(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text("x = " + "[" * 500 + "]" * 500 + "\n")
    before = _snapshot(tmp_path)
    assert main(["sweep", str(spec), "-o", str(tmp_path / "r.csv")]) == 2
    _one_error(capsys.readouterr().err, "nested too deeply")
    assert _snapshot(tmp_path) == before


def test_epsilon_error_comes_first_without_casadi_or_numpy_lines():
    proc = _cli("epsilon", "--omega2", "0.015", "--lam", "1e300", "--k2", "105")
    assert proc.returncode == 3
    _one_error(proc.stderr, "no admissible ε")


def _jittered_csv(path: Path) -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    t = np.arange(3000) * 0.02 + rng.uniform(0, 0.004, 3000)
    v = 3 + np.sin(t * 3) + 0.1 * rng.standard_normal(3000)
    path.write_text("t,v\n" + "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t, v)))


def test_warnings_are_printed_after_success_and_silenced_by_quiet(tmp_path):
    data = tmp_path / "j.csv"
    _jittered_csv(data)
    proc = _cli("data", "benchmark", "-o", tmp_path / "b.csv")
    assert proc.returncode == 0
    loud = _cli("fit", data, "-o", tmp_path / "m.json", "--terms", "paper", "--alpha", "0")
    assert "symfall: warning:" in loud.stderr and "resampled" in loud.stderr, loud.stderr
    quiet = _cli("--quiet", "fit", data, "-o", tmp_path / "m2.json", "--terms", "paper",
                 "--alpha", "0")
    assert "warning" not in quiet.stderr, quiet.stderr
    assert quiet.returncode == loud.returncode


def test_warnings_are_dropped_when_an_error_follows(tmp_path):
    data = tmp_path / "j.csv"
    _jittered_csv(data)
    proc = _cli("fit", data, "-o", tmp_path / "nodir" / "m.json", "--terms", "paper")
    assert proc.returncode == 2
    _one_error(proc.stderr, "does not exist")


# --------------------------------------------------------------------------------------------
# 9. Modes: the umask for new files, the old mode for replaced ones
# --------------------------------------------------------------------------------------------
def test_outputs_honour_the_umask_and_keep_a_replaced_files_mode(tmp_path, model_file):
    out = tmp_path / "t.npy"
    proc = _cli("simulate", model_file, "--steps", "10", "-o", out, umask=0o022)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o644
    os.chmod(out, 0o640)
    proc = _cli("simulate", model_file, "--steps", "10", "-o", out, umask=0o022)
    assert proc.returncode == 0 and stat.S_IMODE(out.stat().st_mode) == 0o640
    export = tmp_path / "c"
    proc = _cli("codegen", model_file, "-o", export, umask=0o027)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE(export.stat().st_mode) == 0o750
    assert stat.S_IMODE((export / "main.c").stat().st_mode) == 0o640


# --------------------------------------------------------------------------------------------
# 10. Stale temporaries of killed runs are removed; nothing else is
# --------------------------------------------------------------------------------------------
def _temp(parent: Path, name: str, marked: bool, age_s: float) -> Path:
    d = parent / name
    d.mkdir()
    (d / "half-written.png").write_bytes(b"x")
    if marked:
        (d / ".symfall-tmp").write_text("1\n")
        old = time.time() - age_s
        os.utime(d / ".symfall-tmp", (old, old))
    return d


def test_stale_staging_folders_are_removed_by_the_next_run(tmp_path, model_file):
    stale = _temp(tmp_path, temp_name("c", ""), True, 2 * 86400)
    young = _temp(tmp_path, temp_name("c", ""), True, 60)
    foreign = _temp(tmp_path, ".symfall-tmp-mine", False, 0)
    lookalike = _temp(tmp_path, ".symfall-tmp-c-abc123", True, 2 * 86400)  # not sealed
    os.utime(foreign, (0, 0))
    assert main(["codegen", str(model_file), "-o", str(tmp_path / "c")]) == 0
    assert not stale.exists() and young.exists() and foreign.exists() and lookalike.exists()


def test_remove_stale_temporaries_only_takes_marked_old_folders(tmp_path):
    old = _temp(tmp_path, temp_name("build", "", hidden=False), True, 90000)
    new = _temp(tmp_path, temp_name("build", "", hidden=False), True, 10)
    other = _temp(tmp_path, "symfall-report", True, 90000)  # a user's report, not ours
    lookalike = _temp(tmp_path, "symfall-tmp-build-1", True, 90000)  # named so, not sealed
    assert remove_stale_temporaries(tmp_path) == [old]
    assert new.exists() and other.exists() and lookalike.exists()


def test_a_users_files_named_like_temporaries_are_never_removed(tmp_path, model_file):
    """Old, prefixed, ``.tmp``: a user's ``.symfall-tmp-mythesis.tex.tmp`` beside an output
    (and every other look-alike of a temporary's name) stays; only sealed names go."""
    names = [".symfall-tmp-mythesis.tex.tmp", ".symfall-tmp-m.json-0123456789abcdef.tmp",
             ".symfall-tmp-m.json.abcdefgh.tmp", "symfall-tmp-x.tmp"]
    for name in names:
        (tmp_path / name).write_text("mine\n")
        os.utime(tmp_path / name, (0, 0))
    assert main(["simulate", str(model_file), "--steps", "100", "-o", str(tmp_path / "t.npy")]) \
        == 0
    assert remove_stale_temporaries(tmp_path, ".symfall-tmp-") == []
    assert all((tmp_path / name).read_text() == "mine\n" for name in names)


# --------------------------------------------------------------------------------------------
# 11. One admissibility rule
# --------------------------------------------------------------------------------------------
def test_a_model_marked_not_admissible_is_refused_by_simulate_and_codegen(tmp_path, capsys,
                                                                          sim_model):
    sim_model["admissible"] = False
    sim_model["reason"] = None
    path = tmp_path / "m.json"
    path.write_text(json.dumps(sim_model))
    before = _snapshot(tmp_path)
    for argv in (["simulate", str(path), "--steps", "10", "-o", str(tmp_path / "t.npy")],
                 ["codegen", str(path), "-o", str(tmp_path / "c")],
                 ["match", "--model", str(path), "--family", "uniform"]):
        assert main(argv) == 3, argv
        _one_error(capsys.readouterr().err, "not admissible")
        assert _snapshot(tmp_path) == before
    assert main(["show", str(path)]) == 0
    assert "admissible NO: no reason recorded" in capsys.readouterr().out


def test_sweep_refuses_a_parquet_folder_holding_other_files(tmp_path, capsys, model_file):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{model_file.name}"\nsteps = 1000\n'
                    '[[grid]]\nfamily = "uniform"\nseed = 0\n')
    out = tmp_path / "r.parquet"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    before = _snapshot(tmp_path)
    assert main(["sweep", str(spec), "-o", str(out)]) == 2
    _one_error(capsys.readouterr().err, "notes.txt", "did not write")
    assert _snapshot(tmp_path) == before


def test_a_temporary_is_known_to_the_ctrl_c_cleanup_before_it_exists(tmp_path, monkeypatch):
    """A Ctrl-C the moment after a temporary folder or file is made (before symfall had noted
    it: the soak's ``bench`` left ``symfall-tmp-build-…`` in $TMPDIR) leaves nothing once the
    Ctrl-C cleanup (:func:`symfall.temporaries.remove_live`) has run."""
    import symfall.io as sio
    import symfall.temporaries as temporaries

    real_mkdir, real_open = Path.mkdir, os.open

    def mkdir_then_ctrl_c(self, *args, **kwargs):
        real_mkdir(self, *args, **kwargs)
        raise KeyboardInterrupt

    def open_then_ctrl_c(path, flags, *args):
        real_open(path, flags, *args)
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "mkdir", mkdir_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        temporaries.make_temp_dir("build", tmp_path)
    monkeypatch.setattr(Path, "mkdir", real_mkdir)
    monkeypatch.setattr(os, "open", open_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        sio.atomic_write_text(tmp_path / "out.txt", "x\n")
    monkeypatch.setattr(os, "open", real_open)
    assert len(os.listdir(tmp_path)) == 2  # a folder and a file, both made
    temporaries.remove_live()
    assert os.listdir(tmp_path) == []
