"""docs/report.md quotes the committed default report's numbers; each one is read back from
``reports/default/report.json`` (which tests/report/test_committed.py holds to what the code
writes), so a page that says a number the report no longer says fails here.

Each entry: a pattern of the page with one group a number, and the report's value it states;
the number must be the value rounded to the digits the page prints (half a unit of its last
digit).  A number the page states that is not the report's (the paper's, the tests' own
measurements) is not listed here.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGE = (ROOT / "docs" / "report.md").read_text(encoding="utf-8")
REPORT = json.loads((ROOT / "reports" / "default" / "report.json").read_text(encoding="utf-8"))


def _lik(key, i=None):
    def get(r):
        lik = r["estimators"]["likelihood"]
        return lik["values"][key] if i is None else lik["intervals"][key][i]
    return get


def _row(statistic, who, what="mean"):
    def get(r):
        row = next(x for x in r["bursts"]["validation"]["rows"] if x["statistic"] == statistic)
        return row["data"] if who == "data" else row[who][what]
    return get


def _rmse_ratio(who, steps):
    def get(r):
        rmse = r["bursts"]["validation"]["prediction"]["rmse"]
        return rmse[who][steps] / rmse["autoreg"][steps]
    return get


def _memory(key):
    return lambda r: r["bursts"]["validation"]["memory_chain"][key]


_RATE, _DURATION = "bursts per 1000 steps", "mean burst duration [steps]"
_W1, _ACF = "velocity distribution W1 / sd", "acf rms difference, lags 1–50"
_N = r"(−?\d+(?:\.\d+)?)"

def _with_interval(words: str, key: str, unit: str = "") -> list[tuple]:
    """The three claims of "WORDS = estimate [lo, hi]UNIT": the likelihood's value of ``key``
    and its 95 % interval."""
    return [(rf"{words} = {_N} \[", _lik(key)),
            (rf"{words} = [\d.]+ \[{_N},", _lik(key, 0)),
            (rf"{words} = [\d.]+ \[[\d.]+, {_N}\]{unit}", _lik(key, 1))]


#: (the page's words, with one number as a group; the report's value of that number).
CLAIMS = [
    *_with_interval("ε", "epsilon"),
    *_with_interval(r"ω² \+ ελ", "s"),
    *_with_interval("noise σ", "noise_sigma", " cm/s"),
    *_with_interval("memory κ", "kappa"),
    (rf"share r = {_N} of it", _lik("r")),
    (rf"unconstrained optimum has ω² = {_N} < 0",
     lambda r: r["estimators"]["likelihood"]["unconstrained"]["omega2"]),
    (rf"likelihood ratio {_N},", lambda r: r["estimators"]["likelihood"]["likelihood_ratio"]),
    (rf"\(ω² = {_N}, interval", lambda r: r["estimators"]["paper"]["params"]["omega2"]),
    (rf"interval \[{_N}, [\d.]+\]\)", lambda r: r["estimators"]["paper"]["intervals"]["omega2"][0]),
    (rf"interval \[[\d.]+, {_N}\]\)", lambda r: r["estimators"]["paper"]["intervals"]["omega2"][1]),
    (rf"tracking noise is {_N} % of the innovations'",
     lambda r: 100 * r["parts"]["chain"]["noise_share"]),
    (rf"simulated, last {_N} steps against the data's",
     lambda r: r["parts"]["chain"]["sojourns"]["model"]["burst_mean"]),
    (rf"held-out bursts: {_N} bursts per 1000 steps", _row(_RATE, "data")),
    (rf"per 1000 steps lasting {_N} steps against", _row(_DURATION, "data")),
    (rf"regime-switching model's {_N} ± [\d.]+ lasting", _row(_RATE, "markov")),
    (rf"regime-switching model's [\d.]+ ± [\d.]+ lasting {_N}", _row(_DURATION, "markov")),
    (rf"the iid model's {_N} ± [\d.]+ lasting", _row(_RATE, "iid")),
    (rf"the iid model's [\d.]+ ± [\d.]+ lasting {_N}\.", _row(_DURATION, "iid")),
    (rf"bursts' CV is {_N}",
     lambda r: r["bursts"]["validation"]["dwell_laws"]["bursts"]["cv"]),
    (rf"the gaps' {_N};", lambda r: r["bursts"]["validation"]["dwell_laws"]["gaps"]["cv"]),
    (rf"predicts {_N} ± [\d.]+ bursts per 1000", _row(_RATE, "semi-markov")),
    (rf"predicts [\d.]+ ± {_N} bursts per 1000", _row(_RATE, "semi-markov", "mc_error")),
    (rf"steps lasting {_N} ± [\d.]+, and is", _row(_DURATION, "semi-markov")),
    (rf"steps lasting [\d.]+ ± {_N}, and is", _row(_DURATION, "semi-markov", "mc_error")),
    (rf"lags 1–50 {_N} ± [\d.]+ against", _row(_ACF, "semi-markov")),
    (rf"regime-switching model's {_N} ± [\d.]+ and the iid", _row(_ACF, "markov")),
    (rf"and the iid model's {_N} ± [\d.]+\)", _row(_ACF, "iid")),
    (rf"data's, {_N} of their sd", _row(_W1, "semi-markov")),
    (rf"of their sd against {_N} and", _row(_W1, "markov")),
    (rf"of their sd against [\d.]+ and {_N};", _row(_W1, "iid")),
    (rf"likelihood's κ = {_N} ±", _memory("kappa")),
    (rf"likelihood's κ = [\d.]+ ± {_N},", _memory("se")),
    (rf"persistent share r = {_N} of σ_η²", _memory("r")),
    (rf"velocity distribution \({_N} ± [\d.]+ of the sd", _row(_W1, "memory")),
    (rf"velocity distribution \([\d.]+ ± {_N} of the sd", _row(_W1, "memory", "mc_error")),
    (rf"on the acf \(rms difference {_N} ±", _row(_ACF, "memory")),
    (rf"on the acf \(rms difference [\d.]+ ± {_N},", _row(_ACF, "memory", "mc_error")),
    (rf"durations: {_N} ± [\d.]+ bursts per 1000", _row(_RATE, "memory")),
    (rf"per 1000 steps lasting {_N} ± [\d.]+ \(\+", _row(_DURATION, "memory")),
    (rf"AIC: {_N} and [\d.]+ times AutoReg's", _rmse_ratio("model", "1")),
    (rf"AIC: [\d.]+ and {_N} times AutoReg's", _rmse_ratio("model", "10")),
    (rf"last value is {_N} and", _rmse_ratio("last", "1")),
    (rf"last value is [\d.]+ and {_N} times", _rmse_ratio("last", "10")),
]


def _page_number(pattern: str) -> str:
    """The one number ``pattern`` finds on the page, its line breaks read as spaces."""
    found = re.findall(pattern, re.sub(r"\s+", " ", PAGE))
    assert len(found) == 1, (pattern, found)
    return found[0]


def _label(pattern: str) -> str:
    """A claim's test id: its words, # for the number checked, … for the others."""
    text = pattern.replace(_N, "#").replace(r"[\d.]+", "…")
    return re.sub(r"\\(.)", r"\1", text)[:60]


@pytest.mark.parametrize("pattern, value", CLAIMS, ids=[_label(c[0]) for c in CLAIMS])
def test_each_number_the_page_quotes_is_the_reports(pattern, value):
    shown = _page_number(pattern)
    decimals = len(shown.split(".")[1]) if "." in shown else 0
    actual = float(value(REPORT))
    assert abs(float(shown.replace("−", "-")) - actual) <= 0.5 * 10 ** -decimals + 1e-12, \
        f"docs/report.md says {shown} where the report says {actual:.6g} ({pattern!r})"


def test_the_rows_the_semi_markov_model_is_closest_on_are_the_reports():
    rows = REPORT["bursts"]["validation"]["rows"]
    wins = sum(r["closer"] == "semi-markov" for r in rows)
    assert f"closest of the four on {wins} of the {len(rows)} rows" in re.sub(r"\s+", " ", PAGE)
    best = [r["statistic"] for r in rows if r["closer"] == "memory"]
    # "the closest on the velocity distribution ... and on the acf ... ties ... on the bursts"
    assert {"velocity distribution W1 / sd", "acf rms difference, lags 1–50"} <= set(best)
    for statistic in ("bursts per 1000 steps", "share of time above the split"):
        row = next(r for r in rows if r["statistic"] == statistic)
        assert row["closer"] == "tie" and set(row["tied"]) == {"memory", "semi-markov"}
    row = next(r for r in rows if r["statistic"] == "mean burst duration [steps]")
    assert row["closer"] == "semi-markov"  # "and loses to it on the durations"
