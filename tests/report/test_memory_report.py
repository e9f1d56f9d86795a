"""The report's memory numbers: correlation times, the initial-value test, computed findings."""

from __future__ import annotations

import copy
import json

import pytest

import _sim_models
from symfall.model import load_model
from symfall.report.findings import findings
from symfall.report.memory_section import initial_value_comparison, mixture_starts
from symfall.report.pipeline import run_report


@pytest.fixture(scope="module")
def short_report(tmp_path_factory):
    """``symfall report --replicates 50 --stats-steps 2000 --stats-runs 2 --constraint none
    --tracking-noise none --figures 12`` (a few seconds; the memory numbers come with Figure 12's
    statistics): the unconstrained, uncorrected fit on raw differences, a recursion of short
    memory beside the data's long one."""
    out = tmp_path_factory.mktemp("memory") / "rep"
    run_report(out_dir=out, replicates=50, stats_steps=2000, stats_runs=2, progress=False,
               fit_options={"constraint": "none", "tracking_noise": "none",
                            "estimator": "paper"}, figures={12})
    return out, json.loads((out / "report.json").read_text())


def test_report_json_has_the_memory_numbers(short_report):
    _, r = short_report
    pat = r["patterns"]
    est = pat["data"]["correlation_time"]["estimate"]
    exact = pat["simulations"]["mm-triangular"]["correlation_time"]["exact"]
    assert est["window_found"] and est["tau"] - 4 * est["se"] > exact  # the data remembers longer
    for name, sim in pat["simulations"].items():
        ct = sim["correlation_time"]
        assert set(ct) == {"estimate", "exact", "spectral_radius", "phi1", "phi2"}
        assert abs(ct["estimate"]["tau"] - ct["exact"]) < 4 * ct["estimate"]["se"], name
        iv = sim["initial_values"]
        assert iv["transient_steps"] == pytest.approx(5 / (1 - iv["spectral_radius"]), abs=1)
        for window in ("first", "after"):
            assert {"z_mean", "z_spread", "z_max", "critical_z", "depends", "exact_shift",
                    "expected_z_mean"} <= set(iv[window])
    mm = pat["simulations"]["mm-triangular"]["correlation_time"]
    assert mm["exact"] == pytest.approx(5.90, abs=0.01)  # the shipped series' fit
    assert r["findings"] == findings(r)


def test_benchmark_models_show_no_dependence_after_the_transient(short_report):
    _, r = short_report
    for name, sim in r["patterns"]["simulations"].items():
        assert not sim["initial_values"]["after"]["depends"], name
        assert abs(sim["initial_values"]["after"]["exact_shift"]) < 0.01


def test_the_initial_value_check_can_fail(short_report):
    out, _ = short_report
    model = load_model(out / "models" / "mm-triangular.json")
    vbar = model.mixture["mean"]
    far = initial_value_comparison(model, 1, (99,), starts=[vbar - 40, vbar + 40])
    assert far["first"]["depends"]
    slow = _sim_models.make_model("uniform", omega2=0.001, lam=0.001)  # spectral radius 0.9994
    ends = mixture_starts(slow, (0.0, 1.0))
    comps = slow["mixture"]["components"]
    assert ends == [comps[0]["a"], comps[1]["b"]]
    short = initial_value_comparison(slow, 2, (99,), starts=ends, horizon=20, runs_per_start=64)
    assert short["spectral_radius"] > 0.999
    assert short["first"]["expected_z_mean"] > 4 and short["first"]["depends"]


def _line(lines, start):
    return next(x for x in lines if x.startswith(start))


def test_the_findings_are_computed_from_the_numbers(short_report):
    out, r = short_report
    md = (out / "report.md").read_text()
    lines = findings(r)
    for line in lines:
        assert f"- {line}" in md
    iv, bursts, tau = (_line(lines, s) for s in ("Initial values", "Sudden", "Integrated"))
    assert "no dependence on the start in any of the 6." in iv
    s = copy.deepcopy(r)
    sim = s["patterns"]["simulations"]["mm-triangular"]
    sim["initial_values"]["after"].update(z_max=7.5, depends=True)
    sim["correlation_time"]["exact"] = 9.25
    sim["burst_mean_duration_steps"] = 9.99           # the robust bursts the finding reads
    s["patterns"]["data"]["correlation_time"]["estimate"]["tau"] = 77.7
    new = findings(s)
    iv2, bursts2, tau2 = (_line(new, p) for p in ("Initial values", "Sudden", "Integrated"))
    assert "max |z| = 7.50, a dependence on the start in 1 of 6." in iv2
    assert iv2 != iv and bursts2 != bursts and tau2 != tau
    assert "9.99" in bursts2 and "77.7" in bursts2 and "9.25" in tau2 + bursts2
    assert "77.7" in tau2


def test_a_near_unit_root_is_reported_untested_not_run_for_ever():
    """A recursion with ρ within 5·10⁻⁵ of 1 needs L = ceil(5/(1 − ρ)) > 10⁵ steps: the
    test is not run (a CI run once asked for 32 runs of 9·10¹³ steps) and says why; the
    finding carries the reason (a memory below the cap is tested: the slow recursion above,
    ρ = 0.9994)."""
    from symfall.report.findings import _initial_values_finding
    from symfall.report.memory_section import MAX_TRANSIENT_STEPS

    slow = _sim_models.make_model("uniform", omega2=1e-8, lam=1e-8)
    iv = initial_value_comparison(slow, 2, (99,))
    assert iv["transient_steps"] > MAX_TRANSIENT_STEPS and iv["spectral_radius"] < 1
    assert set(iv) == {"spectral_radius", "transient_steps", "skipped"}
    assert "not run" in iv["skipped"] and f"{MAX_TRANSIENT_STEPS}" in iv["skipped"]
    line = _initial_values_finding({"m": {"initial_values": iv}}, {}, 2)
    assert line.startswith("Initial values (Figure 10): m: not run")
