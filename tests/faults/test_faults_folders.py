"""Fault tests: a folder is owned by the kind of
command that wrote it, the installed package's files are never outputs, and a folder symfall did
not write (an empty one included) is never replaced.

Each test runs the command line as a user would (``symfall.cli.main`` in this process, or
``python -m symfall``), then checks the exit status, the one ``symfall: error:`` line, and that
every file that existed before is byte-identical afterwards.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from symfall.cli import main
from symfall.ownership import MANIFEST
from symfall.io import PACKAGE_DIR

REPORT_FAST = ["--replicates", "99", "--stats-steps", "1000", "--stats-runs", "2", "--quiet",
               "--figures", "1"]


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every entry under ``root``: file → bytes, folder → None, link → its target (bytes)."""
    out: dict[str, bytes | None] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = b"-> " + os.fsencode(os.readlink(p))
        elif p.is_dir():
            out[rel] = None
        elif p.is_file():
            out[rel] = p.read_bytes()
    return out


def _one_error(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: error:"), err
    assert "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _refused(tmp_path: Path, capsys, argv, *words: str) -> str:
    """``symfall ARGV`` exits 2 with one line holding ``words`` and changes nothing under
    ``tmp_path``."""
    before = _tree(tmp_path)
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2
    line = _one_error(capsys.readouterr().err, *words)
    assert _tree(tmp_path) == before
    return line


@pytest.fixture(scope="module")
def built_report(tmp_path_factory) -> Path:
    """One report (Figure 1 only, the fast settings, its C exports), built once for the module."""
    root = tmp_path_factory.mktemp("built")
    cwd = os.getcwd()
    os.chdir(root)
    try:
        assert main(["report", "-o", "rep", "--codegen", *REPORT_FAST]) == 0
    finally:
        os.chdir(cwd)
    return root / "rep"


@pytest.fixture
def report(tmp_path, built_report, monkeypatch) -> Path:
    """A copy of the module's report in ``tmp_path/rep`` (cwd ``tmp_path``)."""
    monkeypatch.chdir(tmp_path)
    rep = tmp_path / "rep"
    shutil.copytree(built_report, rep, symlinks=True)
    return rep


# --------------------------------------------------------------------------------------------
# 1. One command's folder never qualifies for another's output
# --------------------------------------------------------------------------------------------
def test_manifest_records_the_kind_the_command_and_every_folder(report, model_file, tmp_path):
    listed = json.loads((report / MANIFEST).read_text())
    assert listed["kind"] == "report" and listed["command"] == "symfall report"
    assert {"figures", "models", "models/c", "models/c/mm-uniform"} <= set(listed["dirs"])
    assert main(["codegen", str(model_file), "-o", str(tmp_path / "c")]) == 0
    export = json.loads((tmp_path / "c" / MANIFEST).read_text())
    assert export["kind"] == "c-export" and export["command"] == "symfall codegen"
    assert export["dirs"] == []


def test_codegen_of_a_report_model_onto_the_report_is_refused(report, tmp_path, capsys):
    """The issue's reproduction: the whole report (and the input) was replaced by 6 C files."""
    _refused(tmp_path, capsys, ["codegen", "rep/models/mm-uniform.json", "-o", "rep"],
             "-o rep", "this command's input")


def test_codegen_of_another_model_onto_a_report_is_refused_by_kind(report, model_file, tmp_path,
                                                                   capsys):
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", "rep"],
             "a report folder", "not a standalone C export", "same kind")


def test_report_onto_a_codegen_folder_is_refused_by_kind(model_file, tmp_path, monkeypatch,
                                                         capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["codegen", str(model_file), "-o", "c"]) == 0
    _refused(tmp_path, capsys, ["report", "-o", "c", *REPORT_FAST],
             "-o c", "a standalone C export", "not a report folder")
    _refused(tmp_path, capsys, ["report", "-o", "rep2", "--models", "c", *REPORT_FAST],
             "--models c", "a standalone C export", "not a models folder")
    assert not (tmp_path / "rep2").exists()


def test_codegen_onto_a_c_export_inside_a_report_is_refused(report, model_file, tmp_path,
                                                            capsys):
    """rep/models/c/mm-uniform has a C export's own manifest, but it is the report's."""
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", "rep/models/c/mm-uniform"],
             "part of", "a report folder")


def test_codegen_into_a_report_that_holds_its_input_is_refused(report, tmp_path, capsys):
    _refused(tmp_path, capsys, ["codegen", "rep/models/mm-uniform.json", "-o", "rep/newc"],
             "inside", "holds this command's input")
    assert not (tmp_path / "rep" / "newc").exists()


def test_a_folder_holding_the_commands_input_is_refused_even_if_its_own(model_file, tmp_path,
                                                                        capsys):
    """An export the model file was copied into: the manifest does not list it (foreign), and
    the input rule names it first."""
    out = tmp_path / "c"
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0
    shutil.copy(model_file, out / "m.json")
    _refused(tmp_path, capsys, ["codegen", out / "m.json", "-o", out], "this command's input")


def test_a_manifest_from_before_kinds_has_its_kind_read_off_its_files(model_file, tmp_path,
                                                                      capsys, monkeypatch):
    out = tmp_path / "c"
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0
    old = json.loads((out / MANIFEST).read_text())
    for key in ("kind", "command", "dirs"):
        del old[key]
    (out / MANIFEST).write_text(json.dumps(old))
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, capsys, ["report", "-o", "c", *REPORT_FAST], "a standalone C export")
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0  # its own kind: replaced
    assert json.loads((out / MANIFEST).read_text())["kind"] == "c-export"


def test_report_still_replaces_its_own_report_and_codegen_its_own_export(report, model_file,
                                                                         tmp_path):
    assert main(["report", "-o", "rep", *REPORT_FAST, "--seed", "3"]) == 0
    assert json.loads((report / "report.json").read_text())["seed"] == 3
    assert main(["codegen", str(model_file), "-o", "c"]) == 0
    assert main(["codegen", str(model_file), "-o", "c"]) == 0


# --------------------------------------------------------------------------------------------
# 2. The installed package's own files are never outputs
# --------------------------------------------------------------------------------------------
def _package_snapshot() -> dict[str, bytes | None]:
    return {k: v for k, v in _tree(PACKAGE_DIR).items() if "__pycache__" not in k}


def test_data_benchmark_onto_the_shipped_series_is_refused():
    """The issue's reproduction: every later default run used the 100 samples written there."""
    before = _package_snapshot()
    shipped = subprocess.run([sys.executable, "-m", "symfall", "data", "path"],
                             capture_output=True, text=True).stdout.strip()
    proc = subprocess.run([sys.executable, "-m", "symfall", "data", "benchmark", "-o", shipped,
                           "--seed", "5", "--samples", "100"], capture_output=True, text=True)
    assert proc.returncode == 2
    _one_error(proc.stderr, "installed symfall package", "never outputs")
    assert _package_snapshot() == before


@pytest.mark.parametrize("argv", [
    ["data", "benchmark", "-o", "{link}", "--samples", "100"],
    ["simulate", "{model}", "--steps", "10", "-o", "{pkg}/data/new.npy"],
    ["codegen", "{model}", "-o", "{pkg}/simulation/csrc"],
    ["codegen", "{model}", "-o", "{pkg}/data/export"],
    ["codegen", "{model}", "-o", "{pkgparent}"],
    ["patterns", "{pkg}/data/benchmark.csv", "-o", "{pkg}/data/p.json"],
])
def test_outputs_inside_the_package_are_refused_whatever_the_way(tmp_path, capsys, model_file,
                                                                 argv):
    link = tmp_path / "link.csv"
    link.symlink_to(PACKAGE_DIR / "data" / "benchmark.csv")
    names = {"link": link, "model": model_file, "pkg": PACKAGE_DIR,
             "pkgparent": PACKAGE_DIR.parent}
    before, mine = _package_snapshot(), _tree(tmp_path)
    capsys.readouterr()
    assert main([a.format(**names) for a in argv]) == 2
    _one_error(capsys.readouterr().err, "symfall package")
    assert _package_snapshot() == before and _tree(tmp_path) == mine


# --------------------------------------------------------------------------------------------
# 3. Empty subfolders and folders symfall did not write make a folder foreign
# --------------------------------------------------------------------------------------------
def test_empty_subfolders_are_not_deleted(tmp_path, capsys, model_file):
    """The issue's reproduction: ``mkdir -p out/a/b && symfall codegen m.json -o out``."""
    (tmp_path / "out" / "a" / "b").mkdir(parents=True)
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", tmp_path / "out"],
             "a/", "no valid symfall manifest")
    assert (tmp_path / "out" / "a" / "b").is_dir()


def test_an_empty_folder_added_to_an_export_makes_it_foreign(tmp_path, capsys, model_file):
    out = tmp_path / "c"
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0
    (out / "notes").mkdir()
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", out], "notes/", "did not write")


def test_a_manifest_that_is_a_directory_makes_the_folder_foreign(tmp_path, capsys, model_file):
    (tmp_path / "out" / MANIFEST).mkdir(parents=True)
    (tmp_path / "out" / MANIFEST / "thesis.tex").write_text("mine\n")
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", tmp_path / "out"],
             MANIFEST, "not symfall's manifest")
    (tmp_path / "out2" / MANIFEST).mkdir(parents=True)  # even an empty one
    _refused(tmp_path, capsys, ["codegen", model_file, "-o", tmp_path / "out2"], MANIFEST)


@pytest.mark.skipif(os.geteuid() == 0, reason="needs a user other than root")
def test_a_folder_that_cannot_be_listed_is_refused(tmp_path, capsys, model_file):
    out = tmp_path / "c"
    assert main(["codegen", str(model_file), "-o", str(out)]) == 0
    (out / "locked").mkdir()
    os.chmod(out / "locked", 0)
    try:
        capsys.readouterr()
        assert main(["codegen", str(model_file), "-o", str(out)]) == 2
        _one_error(capsys.readouterr().err)
    finally:
        os.chmod(out / "locked", 0o755)


# --------------------------------------------------------------------------------------------
# 9. codegen -o onto a symbolic-link loop names the user's path
# --------------------------------------------------------------------------------------------
def test_codegen_onto_a_symlink_loop_names_the_users_path(tmp_path, capsys, model_file):
    loop = tmp_path / "LOOP"
    loop.symlink_to("LOOP")
    line = _refused(tmp_path, capsys, ["codegen", model_file, "-o", loop],
                    str(loop), "symbolic links")
    assert ".symfall-tmp" not in line
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".symfall")] == []
