"""symfall report on a user's own data: several drops, mm/s, a skewed part.

The file is made like a user's: three drops (the group column ``drop``, each drop's time starting
again at 0 s), velocities in mm/s, and in the second drop a tracking glitch (the tracker ran off
for 30 frames), which makes the high part skewed so that the triangular moment match with the
default midpoint is infeasible.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from symfall.report.markdown import cited_figures, report_markdown
from symfall.report.pipeline import run_report
from symfall.report import superpositions as S

pytestmark = pytest.mark.filterwarnings("ignore:.*does not look stationary")

#: The paper's LaTeX equation and figure labels: never in a generated caption or table.
LATEX_LABELS = ("fig:vt", "v-histogram", "twosc1", "twoun1", "twotr1", "twosc2", "twoun2",
                "twotr2", "initialtwotr2", "longtimetwotr2", "model-equation", "epsilonequation",
                "relation0and1", "newmainresult")


def user_file(path: Path, samples: int = 1000) -> Path:
    """Three drops of the synthetic model in mm/s, one with a 30-frame tracking glitch."""
    from symfall.series.synthetic import generate_benchmark

    lines = ["# units: time in s, v_mm_s in mm/s", "time,v_mm_s,drop"]
    for g, seed in enumerate((11, 12, 13)):
        s = generate_benchmark(samples=samples, seed=seed)
        v = 10.0 * s.v
        if g == 1:
            v[300:330] = np.linspace(v[300], 200.0, 30)
        lines += [f"{t:.4f},{x:.5f},{g + 1}" for t, x in zip(s.t, v)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def user_report(tmp_path_factory):
    """One small report on the user-like file: Figures 1, 10 and 12 (with the statistics)."""
    tmp = tmp_path_factory.mktemp("user")
    data = user_file(tmp / "drops.csv")
    out = tmp / "rep"
    result = run_report(data, out_dir=out, group_col="drop", replicates=99, stats_steps=1000,
                        stats_runs=2, progress=False, seed=5, figures={1, 10, 12})
    return data, out, result


def test_no_comparison_with_the_paper_for_a_users_data(user_report):
    _, out, result = user_report
    assert result["data"]["synthetic"] is False and result["parts_vs_paper"] is None
    md = (out / "report.md").read_text()
    section3 = md.split("## 3.")[1].split("## 4.")[0]
    assert "paper" not in section3 and "within" not in section3
    section5 = md.split("## 5.")[1].split("## 6.")[0]
    assert "paper" not in section5


def test_rule_of_thumb_supports_come_from_the_data(user_report):
    _, _, result = user_report
    rot = result["rule_of_thumb"]
    assert rot["source"] == "data"
    series_v = None
    from symfall.series.reading import read_series

    series_v = read_series(user_report[0], group_col="drop").v
    expected = S.data_supports(series_v, result["parts"]["threshold"])
    assert [list(p) for p in rot["supports"]] == [list(p) for p in expected]
    assert [list(p) for p in rot["supports"]] != [[1.0, 4.0], [7.0, 9.0]]
    for s in result["superpositions"]:
        if s["source"] == "rule-of-thumb" and "failed" not in s:
            got = [(c["a"], c["b"]) for c in s["components"]]
            assert got == [tuple(p) for p in expected]


def test_infeasible_triangular_match_says_why_and_uses_the_named_fallback(user_report):
    _, out, result = user_report
    note = result["fallbacks"]["mm-triangular"]
    assert "part 2" in note and "fallback" in note and "σ/√2" in note
    tri = next(s for s in result["superpositions"] if s["name"] == "mm-triangular")
    assert "failed" not in tri
    p = result["parts"]
    a, mode, b = (tri["components"][1][k] for k in ("a", "mode", "b"))
    assert a <= mode <= b
    assert abs(p["m2"] - (a + b) / 2) <= math.sqrt(p["var2"]) / math.sqrt(2)  # in the band
    assert "built with a fallback" in (out / "report.md").read_text()


def test_every_cited_figure_was_drawn(user_report):
    _, out, result = user_report
    md = (out / "report.md").read_text()
    cited = cited_figures(md)
    assert 10 in cited  # the initial-value finding cites the figure it drew
    for n in cited:
        assert str(n) in result["figures"] and (out / result["figures"][str(n)]).is_file()
    assert set(result["skipped_figures"]) == {str(k) for k in range(1, 15)} - {"1", "10", "12"}


def test_a_cited_figure_that_is_missing_is_caught(user_report):
    """The check itself can fail: drop Figure 10 from what was drawn and it is no longer cited."""
    _, _, result = user_report
    r = dict(result, figures={k: v for k, v in result["figures"].items() if k != "10"},
             skipped_figures={**result["skipped_figures"], "10": "left out"})
    assert 10 not in cited_figures(report_markdown(r))
    assert 10 in cited_figures("- Initial values (Figure 10): …")


def test_units_are_the_datas_and_squared_right(user_report):
    _, out, result = user_report
    md = (out / "report.md").read_text()
    assert result["data"]["units"]["velocity"] == "mm/s"
    assert "(mm/s)²" in md and "mm/s²" not in md and "cm/s" not in md
    for label in LATEX_LABELS:
        assert f"({label})" not in md, label


def test_figure_one_draws_each_group_on_its_own(user_report):
    from symfall.model import load_model
    from symfall.report.figures import figure_series
    from symfall.series.reading import read_series

    data, out, _ = user_report
    series = read_series(data, group_col="drop")
    fig = figure_series(series, load_model(out / "models" / "fit.json"))
    top, bottom = fig.axes[:2]
    drops = [line for line in top.lines if np.asarray(line.get_xdata()).size > 2]
    assert len(drops) == series.n_groups == 3  # each drop its own line (and colour)
    assert len({line.get_color() for line in drops}) == 3
    t = np.concatenate([np.asarray(line.get_xdata(), dtype=float) for line in drops])
    v = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in drops])
    assert np.isfinite(v).all() and v.size == series.n
    assert np.all(np.diff(t) > 0)  # seconds, laid end to end, never back to the start
    assert t[-1] == pytest.approx(series.n * series.dt - series.dt, rel=1e-9)
    per_group = [ln for ln in bottom.lines if len(ln.get_xdata()) > 2]
    assert len(per_group) == series.n_groups
    for ln in per_group:
        x = np.asarray(ln.get_xdata(), dtype=float)
        assert x[0] == 0.0 and np.all(np.diff(x) > 0)


def test_given_supports_are_used(tmp_path, monkeypatch):
    """--supports on the command line; and when even the fallback triangular match fails,
    Figures 10 and 11 simulate the superposition the report names, and Figure 9 is not cited."""
    from symfall.cli import main

    data = user_file(tmp_path / "drops.csv", samples=600)

    def unmoved(parts):  # the default midpoints, infeasible for this data's high part
        return tuple((lo + hi) / 2 for lo, hi in (parts["range1"], parts["range2"])), []

    monkeypatch.setattr(S, "feasible_midpoints", unmoved)
    status = main(["report", "--data", str(data), "--group", "drop", "-o", str(tmp_path / "r"),
                   "--replicates", "99", "--supports", "5,35,50,90", "--figures", "9,10",
                   "--quiet"])
    assert status == 0
    import json

    r = json.loads((tmp_path / "r" / "report.json").read_text())
    assert r["rule_of_thumb"]["source"] == "given"
    assert r["rule_of_thumb"]["supports"] == [[5.0, 35.0], [50.0, 90.0]]
    assert "mode would fall outside" in r["skipped_figures"]["9"]
    assert r["long_run"] == "mm-uniform" and "10" in r["figures"]
    md = (tmp_path / "r" / "report.md").read_text()
    assert 9 not in cited_figures(md)
    assert "Figures 10 and 11 (initial values, long run) simulate `mm-uniform`" in md
    assert "--supports 5,35,50,90" in md


@pytest.mark.parametrize("text", ["1,2,3", "1,4,x,9", "4,1,7,9", "1,4,7,nan"])
def test_bad_supports_are_one_line_errors(text):
    from symfall.errors import SymfallError

    with pytest.raises(SymfallError, match="--supports"):
        S.parse_supports(text)


def test_data_supports_round_to_a_round_step():
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.normal(20.0, 8.0, 5000), rng.normal(70.0, 8.0, 300)])
    (a1, b1), (a2, b2) = S.data_supports(v, 45.0)
    step = 10.0  # a tenth of the range (about 100) is 10: the step 10
    for x in (a1, b1, a2, b2):
        assert x / step == pytest.approx(round(x / step), abs=1e-9)
    assert a1 < 20 < b1 and a2 < 70 < b2


def test_no_reference_to_files_outside_the_repository():
    root = Path(__file__).resolve().parents[2]
    for folder in ("symfall", "reports"):
        for path in (root / folder).rglob("*"):
            if path.is_file() and path.suffix in (".py", ".md", ".json", ".txt", ".toml"):
                text = path.read_text(errors="replace")
                assert not re.search(r"NOTES\.md|\.\./shared|/work/shared", text), path
