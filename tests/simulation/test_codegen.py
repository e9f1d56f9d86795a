"""Tests of the standalone C export (symfall.simulation.export, symfall codegen)."""

from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from _sim_models import make_model  # noqa: E402

from symfall.cli import main  # noqa: E402

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2"]
CC = shutil.which(os.environ.get("CC", "cc") or "cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")


def _export(tmp_path: Path, model: dict, name: str = "export") -> Path:
    mf = tmp_path / f"{name}.json"
    mf.write_text(json.dumps(model))
    out = tmp_path / name
    assert main(["codegen", str(mf), "-o", str(out)]) == 0
    return out


def _build(directory: Path) -> Path:
    """Build with exactly the documented command (all .c files), warnings as errors."""
    sources = sorted(str(p.name) for p in directory.glob("*.c"))
    proc = subprocess.run([CC, *STRICT, *sources, "-lm", "-o", "example"], cwd=directory,
                          capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return directory / "example"


def _cli_output(capsys, model_file: Path, n: int, seed: int) -> str:
    capsys.readouterr()
    assert main(["simulate", str(model_file), "--steps", str(n), "--seed", str(seed),
                 "--backend", "c"]) == 0
    return capsys.readouterr().out


@needs_cc
@pytest.mark.parametrize("family, disc", [("uniform", "paper"), ("wigner", "consistent"),
                                          ("triangular", "paper")])
def test_export_builds_warning_free_and_reproduces_the_cli(tmp_path, capsys, family, disc):
    out = _export(tmp_path, make_model(family, disc))
    assert {p.name for p in out.iterdir()} >= {"symfall_kernel.c", "symfall.h", "main.c",
                                               "Makefile", "symfall_pcg64.h",
                                               "symfall_mixture.h"}
    exe = _build(out)
    for n, seed in [(1, 0), (500, 12345), (64, 2**64 - 1), (300, 2**33 + 5)]:
        proc = subprocess.run([str(exe), str(n), str(seed)], capture_output=True, text=True)
        assert proc.returncode == 0
        assert proc.stdout == _cli_output(capsys, tmp_path / "export.json", n, seed)
        assert len(proc.stdout.splitlines()) == n


@needs_cc
def test_export_rejects_bad_arguments(tmp_path):
    exe = _build(_export(tmp_path, make_model()))
    for args in (["0", "1"], ["abc", "1"], ["10", "-1"], ["10"], ["5", "1x"]):
        proc = subprocess.run([str(exe), *args], capture_output=True, text=True)
        assert proc.returncode == 2 and proc.stdout == "" and proc.stderr.count("\n") == 1


@needs_cc
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_export_is_clean_under_valgrind(tmp_path):
    exe = _build(_export(tmp_path, make_model("triangular")))
    proc = subprocess.run(["valgrind", "--error-exitcode=1", "--leak-check=full", "-q",
                           str(exe), "200", "7"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.splitlines()) == 200


@needs_cc
@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
def test_export_makefile_builds_the_example(tmp_path):
    out = _export(tmp_path, make_model("wigner"))
    proc = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(out / "example"), "3", "1"], capture_output=True, text=True)
    assert run.returncode == 0 and len(run.stdout.splitlines()) == 3


def test_codegen_without_mixture_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    m = make_model()
    del m["mixture"]
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(m))
    assert main(["codegen", str(mf), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("symfall: error:") and err.count("\n") == 1 and "mixture" in err
    assert not (tmp_path / "out").exists()


def test_codegen_into_a_file_is_refused(tmp_path, capsys):
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(make_model()))
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["codegen", str(mf), "-o", str(target)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert target.read_text() == "x"


def test_exported_constants_round_trip(tmp_path):
    """main.c holds the model's parameters as literals that read back exactly."""
    from symfall.simulation.export import export_sources
    from symfall.simulation.setup import setup_from_model

    m = make_model("triangular")
    text = export_sources(copy.deepcopy(m))["main.c"]
    setup = setup_from_model(m)
    line = next(x for x in text.splitlines() if x.startswith("static const double params"))
    values = [float(v) for v in line.split("{")[1].split("}")[0].split(",")]
    assert values == list(setup.params)
