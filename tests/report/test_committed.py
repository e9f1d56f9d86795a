"""The committed default report (reports/default) and model files (models/) are what the README's
command, ``symfall report -o reports/default --models models``, writes today on *this* machine:
the same files, the same numbers to what floating point promises across machines, the same
text with its numbers as printed, the same figures by what they plot (``tests/_same_output.py``
says how, and derives the tolerances).  Nothing is regenerated in CI: the committed files are
compared with a fresh run; and the comparison is shown to catch a real change of the code."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import _same_output as same
from symfall.cli import main

ROOT = Path(__file__).resolve().parents[2]
COMMITTED, COMMITTED_MODELS = ROOT / "reports" / "default", ROOT / "models"
REGENERATE = "regenerate: symfall report -o reports/default --models models\n"


def _report(where: Path) -> tuple[Path, Path]:
    out, models = where / "default", where / "models"
    assert main(["report", "-o", str(out), "--models", str(models), "--quiet"]) == 0
    return out, models


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> tuple[Path, Path]:
    """The default report written now, in this process."""
    return _report(tmp_path_factory.mktemp("fresh"))


@pytest.mark.slow
def test_the_committed_report_and_models_are_what_the_code_writes(fresh):
    out, models = fresh
    assert not (COMMITTED_MODELS / "c").exists()  # no generated C in models/
    bad = same.report_differences(COMMITTED, out, COMMITTED_MODELS, models)
    assert not bad, REGENERATE + "\n".join(bad[:20])


def _mutated_report(tmp_path, monkeypatch, patch) -> list[str]:
    patch(monkeypatch)
    out, models = _report(tmp_path)
    return same.report_differences(COMMITTED, out, COMMITTED_MODELS, models)


def _inflated_band_noise(mp):
    """The paper's estimator's noise level (the band estimate) 1e-4 higher (relative)."""
    import symfall.series.noise as noise

    real = noise.estimate_level

    def inflated(series):
        est = dict(real(series))
        est["variance"] *= 1.0 + 1e-4
        return est
    mp.setattr(noise, "estimate_level", inflated)


def _raised_floor(mp):
    """The likelihood model's boundary ω²_min 1e-4 higher (relative): the benchmark's model
    lies on it, so its ω² and k² move by about that."""
    import symfall.learning.likelihood as likelihood

    mp.setattr(likelihood, "OMEGA2_FLOOR", likelihood.OMEGA2_FLOOR * (1.0 + 1e-4))


@pytest.mark.slow
@pytest.mark.parametrize("patch, where", [
    (_inflated_band_noise, ("report.json.estimators.paper.params.",
                            "report.json.fit.tracking_noise")),
    (_raised_floor, ("report.json.params.omega2", "report.json.params.k2")),
])
def test_the_comparison_catches_a_change_of_one_part_in_ten_thousand(tmp_path, monkeypatch,
                                                                      patch, where):
    """Mutations of the code: the paper's noise level, or the likelihood's boundary, 1e-4 higher
    (relative).  The numbers downstream move by about that; the comparison must see it in the
    numbers (not only in a hash or a label)."""
    bad = _mutated_report(tmp_path, monkeypatch, patch)
    for prefix in where:
        assert any(d.startswith(prefix) for d in bad), (prefix, bad[:10])


@pytest.mark.slow
def test_the_comparison_catches_a_figure_that_plots_other_data(tmp_path, monkeypatch):
    """A mutation of one figure only: the histogram drawn with 119 bins instead of 120.  The
    PNG is not compared; what it plots is, and that is where it must be seen."""
    import symfall.report.figures as figures

    def patch(mp):
        mp.setattr(figures.figure_histogram, "__defaults__", (119,))

    bad = _mutated_report(tmp_path, monkeypatch, patch)
    assert bad and all(d.startswith("report.json.figure_data.3.") for d in bad), bad[:10]


@pytest.mark.slow
def test_another_blas_kernel_and_thread_count_stay_within_the_tolerances(fresh, tmp_path):
    """Another machine, as near as one machine gets: OpenBLAS's generic (Prescott) kernels and
    one thread, in a fresh process, against this process's run: no difference beyond the
    tolerances."""
    env = dict(os.environ, OPENBLAS_CORETYPE="Prescott", OPENBLAS_NUM_THREADS="1",
               SYMFALL_REPORT_WORKERS="1")
    out, models = tmp_path / "other", tmp_path / "other-models"
    subprocess.run([sys.executable, "-m", "symfall", "report", "-o", str(out), "--models",
                    str(models), "--quiet"], env=env, check=True, timeout=600)
    bad = same.report_differences(fresh[0], out, fresh[1], models)
    assert not bad, "\n".join(bad[:20])


# ---- the comparison itself (fast) ---------------------------------------------------------
def test_printed_decimals_may_differ_in_their_last_digit_integers_not_at_all():
    assert same.markdown_differences("ε = 0.1234, n = 27", "ε = 0.1235, n = 27") == []
    assert same.markdown_differences("ε = 0.1234", "ε = 0.1236")
    assert same.markdown_differences("n = 27", "n = 28")
    assert same.markdown_differences("ε = 1.5e-05", "ε = 1.6e-05") == []
    assert same.markdown_differences("ε = 1.5e-05", "ε = 1.7e-05")
    assert same.markdown_differences("the fit is admissible", "the fit is inadmissible")
    assert same.markdown_differences("a\nb", "a") == ["2 != 1 lines"]


def test_json_numbers_within_the_tolerance_are_the_same_and_beyond_it_are_not():
    a = {"x": 1.0, "n": 3, "ok": True, "why": "omega2 = 0.175 <= 0"}
    assert same.differences(a, {**a, "x": 1.0 + 0.5 * same.RTOL}) == []
    assert same.differences(a, {**a, "x": 1.0 + 2 * same.RTOL})
    assert same.differences(a, {**a, "n": 4})
    assert same.differences(a, {**a, "ok": False})
    assert same.differences(a, {**a, "why": "omega2 = 0.176 <= 0"}) == []
    assert same.differences(a, {**a, "why": "omega2 = 0.177 <= 0"})
    assert same.differences(a, {**a, "seconds": 9.0}) == []  # where and how long, not what
    assert same.differences({"v": 1e-17}, {"v": -1e-17}) == []  # zero but for rounding


def test_a_figure_digest_sees_values_their_order_and_their_count():
    from symfall.report.figure_data import array_digest

    x = [0.0, 1.0, 2.0, 3.0]
    base = {"d": array_digest(x)}
    assert same.differences(base, {"d": array_digest(x)}) == []
    assert same.differences(base, {"d": array_digest([0.0, 1.0, 2.0, 3.0 + 1e-3])})
    assert same.differences(base, {"d": array_digest([1.0, 0.0, 2.0, 3.0])})  # reordered
    assert same.differences(base, {"d": array_digest(x + [1.5])})
    # a mean that is zero but for rounding is compared on the array's scale, not its own
    sym = {"d": array_digest([-1.0, 1.0])}
    assert same.differences(sym, {"d": {**sym["d"], "mean": 1e-15}}) == []


def test_the_figure_digest_reads_what_matplotlib_drew():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from symfall.report.figure_data import figure_digest

    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1, 2], [3, 4, 5], label="data")
    a.set_xlabel("t [s]")
    b.hist([1, 2, 2, 3], bins=3)
    b.scatter([1, 2], [3, 4])
    fig.suptitle("two panels")
    d = json.loads(json.dumps(figure_digest(fig)))
    plt.close(fig)
    assert d["title"] == "two panels" and len(d["axes"]) == 2
    line = d["axes"][0]["artists"][0]
    assert line["label"] == "data" and line["y"]["mean"] == 4.0 and line["x"]["n"] == 3
    assert d["axes"][0]["xlabel"] == "t [s]"
    kinds = {art["kind"] for art in d["axes"][1]["artists"]}
    assert kinds == {"PathCollection", "Rectangle"}
    bars = next(art for art in d["axes"][1]["artists"] if art["kind"] == "Rectangle")
    assert bars["count"] == 3 and bars["y"]["max"] == 2.0  # the tallest bar holds two values


def test_an_array_is_compared_at_its_own_scale_a_short_list_number_by_number():
    """An autocorrelation's lag-45 value 4.2e-4 moved 1.4e-9 by another BLAS kernel (rounding
    relative to acf[0] = 1) is the same array; 1e-5 there is not; nor is ε moved 0.1 % in the
    ε equation's three roots, however large the largest."""
    acf = [1.0] + [0.5 ** k for k in range(1, 11)] + [4.2e-4]
    near, far = list(acf), list(acf)
    near[-1] += 1.4e-9
    far[-1] += 1e-5
    assert same.differences({"acf": acf}, {"acf": near}) == []
    assert [d.split(":")[0] for d in same.differences({"acf": acf}, {"acf": far})] == [".acf[11]"]
    roots = [-7.3e-4, 0.07, 1366.5]
    assert same.differences({"r": roots}, {"r": [-7.3e-4, 0.07007, 1366.5]})
