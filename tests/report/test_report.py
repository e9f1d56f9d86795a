"""symfall report: the main job, its figures, tables, model files and its bootstrap."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from symfall.cli import main
from symfall.model import load_model
from symfall.report.pipeline import pattern_comparison, run_report
from symfall.report.settings import SUPERPOSITIONS
from symfall.vocabulary import REPORT_FIGURES

ROOT = Path(__file__).resolve().parents[2]


def test_report_has_every_figure_and_says_the_data_is_synthetic(small_report):
    out, result = small_report
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert len(figs) == REPORT_FIGURES == 14
    assert set(result["figures"]) == {str(i) for i in range(1, REPORT_FIGURES + 1)}
    assert not result["skipped_figures"]
    md = (out / "report.md").read_text()
    assert "synthetic" in md.lower()
    for key, rel in result["figures"].items():
        assert f"]({rel})" in md and (out / rel).stat().st_size > 10_000
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk["seed"] == 7 and on_disk["data"]["synthetic"] is True


def test_report_models_carry_their_mixture_and_with_codegen_their_c(small_report):
    out, result = small_report
    models = out / "models"
    fit = load_model(models / "fit.json")
    assert fit.mixture is None and fit.admissible
    for name, family, source, _ in SUPERPOSITIONS:
        m = load_model(models / f"{name}.json")
        mix = m.mixture
        assert mix["family"] == family and mix["source"] == source
        eps = mix["epsilon"]
        assert eps["selected"] > 0 and eps["admissible"][eps["selected_index"]]
        assert [p.name for p in (models / "c" / name).iterdir()] == ["symfall_model.h"]
    shared = sorted(p.name for p in (models / "c").iterdir() if p.is_file())
    assert shared == ["Makefile", "main.c", "symfall.h", "symfall_kernel.c", "symfall_mixture.h",
                      "symfall_pcg64.h"]  # one kernel for the six, without the statistics
    assert f"`{result['models_dir']}/c/`" in (out / "report.md").read_text()


def test_report_tables_match_the_paper(small_report):
    _, result = small_report
    assert all(row["within"] for row in result["parts_vs_paper"])
    # Example 2 from the paper's printed (rounded) moments: each printed number is reproduced
    # to within one unit of the fourth decimal (the inputs are themselves rounded to 4 decimals).
    assert len(result["matching"]) == 6
    for row in result["matching"]:
        assert row["max_abs_difference"] <= 1.0e-4 + 1e-9
        assert row["from_data_parts"] is not None
    # every ε root listed, the selected one admissible with the smallest spectral radius
    for s in result["superpositions"]:
        eps = s["epsilon"]
        ok = [r for r, a in zip(eps["spectral_radius"], eps["admissible"]) if a]
        assert eps["spectral_radius"][eps["selected_index"]] == min(ok)


def test_report_intervals_cover_the_estimates(small_report):
    _, result = small_report
    rows = result["intervals"]["rows"]
    for name in ("beta6", "beta3", "beta1", "omega2", "c"):
        assert rows[name]["lo"] <= rows[name]["estimate"] <= rows[name]["hi"]
        assert rows[name]["se"] > 0
    assert "beta9" not in rows  # β9 = 1 is the normalisation, not estimated


def test_moment_matched_simulations_have_the_mixture_moments(small_report):
    """Mean within 5 standard errors (run-to-run spread / sqrt(runs)); the statistic is a mean of
    3 run means, so 5 SE is a loose but statistics-derived bound."""
    _, result = small_report
    sims = result["patterns"]["simulations"]
    by = {s["name"]: s for s in result["superpositions"]}
    for name in ("mm-wigner", "mm-uniform", "mm-triangular"):
        d = sims[name]
        se = d["run_spread"]["mean"] / math.sqrt(d["runs"])
        assert abs(d["mean"] - by[name]["mean"]) <= 5 * se + 1e-12


def test_pattern_comparison_is_reproducible(small_report):
    out, _ = small_report
    from symfall.report.figures import series_for_model

    fit = load_model(out / "models" / "fit.json")
    models = {"mm-uniform": load_model(out / "models" / "mm-uniform.json")}
    series = series_for_model(fit)
    a = pattern_comparison(series, fit, models, seed=3, stats_steps=2000, stats_runs=2)[1]
    b = pattern_comparison(series, fit, models, seed=3, stats_steps=2000, stats_runs=2)[1]
    c = pattern_comparison(series, fit, models, seed=4, stats_steps=2000, stats_runs=2)[1]
    assert a["mm-uniform"]["mean"] == b["mm-uniform"]["mean"]
    assert a["mm-uniform"]["mean"] != c["mm-uniform"]["mean"]


def test_make_figures_script_draws_from_the_model_files(small_report, tmp_path):
    out, _ = small_report
    proc = subprocess.run([sys.executable, str(ROOT / "reports" / "make_figures.py"),
                           "--models", str(out / "models"), "-o", str(tmp_path / "f"),
                           "--figure", "10", "--seed", "7"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    drawn = tmp_path / "f" / "fig10-initial-values.png"
    assert drawn.read_bytes() == (out / "figures" / "fig10-initial-values.png").read_bytes()
    bad = subprocess.run([sys.executable, str(ROOT / "reports" / "make_figures.py"),
                          "--models", str(tmp_path / "nowhere")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("symfall: error:")
    assert len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("argv, what", [
    (["--data", "MISSING.csv"], "missing.csv"),
    (["--stats-runs", "1"], "stats_runs"),
    (["--replicates", "5"], "replicates"),
])
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, what):
    out = tmp_path / "rep"
    argv = [a.replace("MISSING", str(tmp_path / "missing")) for a in argv]
    assert main(["report", "-o", str(out), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and what in err[0]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == []


def test_failed_report_leaves_an_existing_folder_as_it_was(tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    bad = tmp_path / "binary.csv"
    bad.write_bytes(b"\x00\x01\x02" * 100)
    assert main(["report", "--data", str(bad), "-o", str(out), "--quiet"]) == 2
    assert (out / "keep.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["binary.csv", "rep"]


DROPS = ROOT.parent / "shared" / "data" / "ball-drops-air"


@pytest.mark.skipif(not DROPS.is_dir(), reason="../shared/data/ball-drops-air absent")
@pytest.mark.slow
def test_report_on_real_drops_says_they_are_not_stationary(tmp_path):
    out = tmp_path / "rep"
    with pytest.warns(UserWarning):
        result = run_report(data=DROPS / "golf-ball.csv", out_dir=out, time_col="t_s",
                            velocity_col="velocity_m_per_s", group_col="drop", replicates=50,
                            stats_steps=2000, stats_runs=2, progress=False,
                            fit_options={"tracking_noise": "none"})  # (in air v'' is all noise)
    assert result["data"]["synthetic"] is False and result["stationary"] is False
    md = (out / "report.md").read_text()
    assert "NOT stationary" in md and "synthetic" not in md.split("\n", 3)[2].lower()


@pytest.mark.parametrize("setup, argv, words", [
    (lambda d: (d / "victim").mkdir() or (d / "victim" / "precious.txt").write_text("x"),
     ["--models", "victim"], "holds other files"),
    (lambda d: (d / "afile").write_text("x"), ["--models", "afile"], "not a directory"),
    (lambda d: None, ["--models", "nodir/x"], "does not exist"),
    (lambda d: None, ["--models", "."], "current directory"),
    (lambda d: None, ["--models", "rep/m"], "inside"),
    (lambda d: (d / "other").mkdir() or (d / "other" / "notes.txt").write_text("x"),
     ["-o", "other"], "holds other files"),
])
def test_report_never_replaces_what_it_did_not_write(tmp_path, monkeypatch, capsys, setup, argv,
                                                      words):
    monkeypatch.chdir(tmp_path)
    setup(tmp_path)
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    args = ["report", "-o", "rep", "--quiet", "--replicates", "99", "--stats-steps", "1000",
            "--stats-runs", "2"]
    assert main([*args, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and words in err[0]
    after = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert after == before  # nothing deleted, no staging folder left behind


@pytest.mark.parametrize("flag, where, words", [
    ("-o", "nodir/r", "nodir does not exist"),
    ("-o", "afile/r", "afile/r: Not a directory"),
    ("--models", "nodir/m", "nodir does not exist"),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_fit(tmp_path, monkeypatch,
                                                                     capsys, flag, where, words):
    """The output folders are checked first: an unwritable one costs no fit (it cost 11.6 s)."""
    import symfall.report.pipeline as pipeline

    def no_fit(*args, **kwargs):
        raise AssertionError("the data were read and fitted before the output was checked")

    monkeypatch.setattr(pipeline, "read_and_fit", no_fit)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    argv = ["report", "--quiet", flag, where] + (["-o", "rep"] if flag != "-o" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and words in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_progress_lines_on_a_pipe_and_a_failure_leaves_only_the_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"garbage\x00\x01")
    assert main(["report", "--data", str(bad), "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"symfall: error: {bad} is not a text table (binary data)"]


def test_the_reports_fit_is_the_default_fit_and_shows_the_uncorrected_one(small_report,
                                                                          small_settings):
    """The default report fits as ``symfall fit`` does (E ζ = 0, the tracking noise estimated and
    removed from the moments) and shows the same fit without the correction beside it."""
    from symfall.learning.estimator import estimate
    from symfall.series.reading import read_series
    from symfall.series.synthetic import benchmark_path

    out, r = small_report
    ours, plain = r["fits_compared"]
    assert r["fit"]["constraint"] == ours["constraint"] == plain["constraint"] == "soft-lasso"
    assert ours["tracking_noise"] == "estimated" and plain["tracking_noise"] == "none"
    assert r["fit"]["tracking_noise"]["sigma"] > 0
    assert abs(ours["E_zeta_over_sd_zeta"]) < 1e-9 and abs(plain["E_zeta_over_sd_zeta"]) < 1e-9
    assert ours["k2_formula"] == pytest.approx(ours["xi2_over_eta2_measured"], rel=1e-2)
    fit = estimate(read_series(benchmark_path()), replicates=small_settings["replicates"],
                   seed=r["seed"]).model
    for key in ("omega2", "c", "d", "k2", "lam", "epsilon", "s"):  # the model: the likelihood's
        assert r["params"][key] == fit.params[key], key
    assert r["estimator"] == "likelihood" and r["estimators"] == fit.extra["estimators"]
    paper = fit.extra["estimators"]["paper"]  # §1's table: the paper's estimator's intervals
    assert r["intervals"]["rows"]["omega2"]["lo"] == paper["intervals"]["omega2"][0]
    assert ours["omega2"] == paper["params"]["omega2"]
    md = (out / "report.md").read_text()
    assert "### The tracking noise" in md and "constrained to E ζ = 0" in md
    assert "no tracking-noise correction" in md and "σ̂² + 1 s.e." in md
