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
    assert {p.name for p in out.iterdir()} == {"symfall_kernel.c", "symfall.h", "main.c",
                                               "Makefile", "symfall_pcg64.h", "symfall_model.h",
                                               "symfall_mixture.h", ".symfall-manifest.json"}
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
    """symfall_model.h holds the model's parameters as literals that read back exactly."""
    from symfall.simulation.export import export_sources
    from symfall.simulation.setup import setup_from_model

    m = make_model("triangular")
    text = export_sources(copy.deepcopy(m))["symfall_model.h"]
    setup = setup_from_model(m)
    for name, want in (("params", setup.params), ("mixture", setup.mixture_vector)):
        line = next(x for x in text.splitlines() if x.startswith(f"static const double {name}"))
        values = [float(v) for v in line.split("{")[1].split("}")[0].split(",")]
        assert values == list(want), name


def _files(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file()}


@needs_cc
def test_two_exports_are_byte_identical_and_build_under_werror(tmp_path):
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(make_model("wigner", "consistent")))
    first, second = tmp_path / "first", tmp_path / "second"
    for out in (first, second):
        assert main(["codegen", str(mf), "-o", str(out)]) == 0
    assert _files(first) == _files(second)
    other = _export(tmp_path, make_model("uniform"))
    assert _files(other)["main.c"] == _files(first)["main.c"]  # the model is in symfall_model.h
    assert _files(other)["symfall_model.h"] != _files(first)["symfall_model.h"]
    _build(first)


def test_the_export_carries_the_statistics_only_when_asked(tmp_path):
    from symfall.simulation.export import export_sources

    plain = export_sources(make_model())
    stats = export_sources(make_model(), with_stats=True)
    assert "symfall_stats.h" not in plain
    for word in ("int symfall_run_stats(", "symfall_stats_feed"):
        assert word not in plain["symfall_kernel.c"], word
    assert "symfall_stats_feed" in stats["symfall_kernel.c"] and "symfall_stats.h" in stats
    assert len(plain["symfall_kernel.c"]) < 0.6 * len(stats["symfall_kernel.c"])
    assert {k: v for k, v in stats.items() if k != "symfall_kernel.c" and k != "symfall_stats.h"
            and k != "Makefile"} == {k: v for k, v in plain.items()
                                     if k != "symfall_kernel.c" and k != "Makefile"}


@needs_cc
def test_with_stats_the_statistics_are_callable_from_c(tmp_path):
    out = tmp_path / "export"
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(make_model()))
    assert main(["codegen", str(mf), "-o", str(out), "--with-stats"]) == 0
    (out / "range.c").write_text(
        '#include <stdio.h>\n#include "symfall_stats.h"\n'
        "int main(void) { const double x[4] = {3.5, -1.25, 2.0, 8.0}; double lo, hi;\n"
        '  long long bad = (long long)symfall_stats_range(x, 4, &lo, &hi);\n'
        '  printf("%lld %g %g\\n", bad, lo, hi); return 0; }\n')
    proc = subprocess.run([CC, *STRICT, "range.c", "symfall_kernel.c", "-lm", "-o", "range"],
                          cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    run = subprocess.run([str(out / "range")], capture_output=True, text=True)
    assert run.stdout.split()[1:] == ["-1.25", "8"]


@needs_cc
@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
def test_several_models_share_one_kernel_and_each_reproduces_the_cli(tmp_path, capsys):
    from symfall.simulation.export import export_models, write_files

    models = {"uni": make_model("uniform"), "tri": make_model("triangular", "consistent")}
    out = tmp_path / "c"
    write_files(out, export_models(models, source=str(tmp_path)))
    assert sorted(p.name for p in out.glob("*.c")) == ["main.c", "symfall_kernel.c"]
    assert sorted(str(p.relative_to(out)) for p in out.glob("*/*")) == ["tri/symfall_model.h",
                                                                        "uni/symfall_model.h"]
    proc = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    for name, model in models.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(model))
        run = subprocess.run([str(out / f"example-{name}"), "50", "3"], capture_output=True,
                             text=True)
        assert run.stdout == _cli_output(capsys, tmp_path / f"{name}.json", 50, 3), name
