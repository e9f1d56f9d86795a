"""symfall report: the main job, its figures, tables, model files and its bootstrap."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.cli import main
from symfall.model import load_model
from symfall.learning.bootstrap import block_bootstrap
from symfall.report.pipeline import pattern_comparison, run_report
from symfall.report.settings import SUPERPOSITIONS

ROOT = Path(__file__).resolve().parents[2]


def test_report_has_every_figure_and_says_the_data_is_synthetic(small_report):
    out, result = small_report
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert len(figs) == 13 and set(result["figures"]) == {str(i) for i in range(1, 14)}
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
    assert rows["beta9"]["lo"] == rows["beta9"]["hi"] == 1.0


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


# --------------------------------------------------------------------------------------------
# The moving-block bootstrap
# --------------------------------------------------------------------------------------------
class _Tiling:
    """A stand-in generator whose 'random' starts tile the rows: 0, L, 2L, …"""

    def __init__(self, n, block):
        self.n, self.block = n, block

    def integers(self, low, high, size):
        reps, blocks = size
        return np.tile(np.arange(blocks) * self.block, (reps, 1))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), k=st.integers(2, 5), blocks=st.integers(2, 8),
       block=st.integers(3, 20))
def test_bootstrap_of_the_tiling_resample_is_the_least_squares_fit(seed, k, blocks, block):
    """Law: the resample made of the disjoint blocks that tile the series is the series itself,
    so its coefficients are the least-squares fit with the fixed coefficient = 1."""
    rng = np.random.default_rng(seed)
    n = blocks * block
    theta = rng.normal(size=(k, n))
    fixed = k - 1
    reps = block_bootstrap(theta, fixed, 2, block, _Tiling(n, block))
    free = list(range(k - 1))
    g = theta @ theta.T
    want = -np.linalg.solve(g[np.ix_(free, free)], g[free, fixed])
    np.testing.assert_allclose(reps[0, free], want, rtol=1e-8, atol=1e-10)
    assert reps[0, fixed] == 1.0


def test_bootstrap_standard_error_matches_least_squares_theory():
    """i.i.d. rows, blocks of one: the bootstrap s.e. of b_x in θ9 = −(2x + e) is the OLS s.e.
    σ_e/sqrt(Σx²).  The bootstrap estimate of a s.e. from B replicates has relative sd about
    1/sqrt(2(B − 1)); with B = 2000 that is 0.016, and 5 of those bound the tolerance (the
    pairs-bootstrap vs homoskedastic difference is O(n^-1/2) smaller still for normal data)."""
    rng = np.random.default_rng(11)
    n, sigma = 4000, 0.5
    x = rng.normal(size=n)
    e = sigma * rng.normal(size=n)
    theta = np.vstack([x, -(2 * x + e)])
    B = 2000
    reps = block_bootstrap(theta, 1, B, 1, np.random.default_rng(12))
    se_boot = reps[:, 0].std(ddof=1)
    se_ols = sigma / math.sqrt(np.sum(x * x))
    assert abs(se_boot / se_ols - 1) < 5 / math.sqrt(2 * (B - 1)) + 1 / math.sqrt(n)


DROPS = ROOT.parent / "shared" / "data" / "ball-drops-air"


@pytest.mark.skipif(not DROPS.is_dir(), reason="../shared/data/ball-drops-air absent")
@pytest.mark.slow
def test_report_on_real_drops_says_they_are_not_stationary(tmp_path):
    out = tmp_path / "rep"
    with pytest.warns(UserWarning):
        result = run_report(data=DROPS / "golf-ball.csv", out_dir=out, time_col="t_s",
                            velocity_col="velocity_m_per_s", group_col="drop", replicates=99,
                            stats_steps=2000, stats_runs=2, progress=False)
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


def test_progress_lines_on_a_pipe_and_a_failure_leaves_only_the_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"garbage\x00\x01")
    assert main(["report", "--data", str(bad), "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"symfall: error: {bad} is not a text table (binary data)"]


def test_the_reports_fit_keeps_the_soft_lasso_premise_and_shows_both_fits(small_report):
    """The default report fits with E ζ = 0 (docs/paper.md §2) on auto-smoothed derivatives and
    shows the unconstrained raw fit beside it, with the formula and the measured k²."""
    out, r = small_report
    ours, plain = r["fits_compared"]
    assert r["fit"]["constraint"] == ours["constraint"] == "soft-lasso"
    assert plain["constraint"] == "none" and plain["smooth"] is None
    assert ours["smooth"] is not None and r["fit"]["measurement_noise"]["sigma_m"] > 0
    assert abs(ours["E_zeta_over_sd_zeta"]) < 1e-9 < abs(plain["E_zeta_over_sd_zeta"])
    # with E ζ = 0 the formula k² and the measured E ξ²/E η² differ only by the E v'' term
    assert ours["k2_formula"] == pytest.approx(ours["xi2_over_eta2_measured"], rel=1e-2)
    assert abs(plain["k2_formula"] / plain["xi2_over_eta2_measured"] - 1) > 0.05
    assert r["params"]["k2"] == ours["k2"]
    md = (out / "report.md").read_text()
    assert "The two fits side by side" in md and "constrained to E ζ = 0" in md
