r"""A run's burst statistics: the one place a campaign computes them.

Today they are the report's section "Persistent bursts (beyond the paper)"
(:func:`symfall.report.bursts.burst_numbers`): the data's bursts above the split beside those of
the iid and the regime-switching simulation of the run's moment-matched superposition
(``burst_runs`` runs of ``burst_steps`` steps from random initial values, 1000 burn-in steps
dropped, from the report's streams ``patterns`` and ``bursts`` of that superposition and the
run's seed, so that a campaign's numbers are ``symfall report --seed S``'s for the same file),
the bursts robust to tracking noise (:mod:`symfall.patterns.bursts`: the columns
``burst_<who>_burst_rate_per_1000_steps`` and ``…_burst_mean_duration_steps``, the band 2 σ_e of
the run's fitted tracking noise, the simulations read as the data were) beside the plain
single-threshold ones (``…_excursion_*``), and the checks of the regime-switching simulation
against its own mixture (its mean and
variance within Monte Carlo error, :mod:`symfall.report.burst_targets`).  These are in-sample (the chain's κ is read on the
same series the bursts are counted on).  Beside them, the report's out-of-sample checks
(section 8, :func:`symfall.report.validation.validation_numbers`): the models fitted on the
first 70 % of each trajectory predict the last 30 %, ``burst_runs`` simulated series each
(the columns ``oos_*``: the held-out data's value, each model's (iid, markov, semi_markov, memory) mean
prediction or distance from the data, and which model is the closest beyond twice the Monte
Carlo errors, ``tie`` otherwise).

Units: rates per 1000 steps, durations in steps, shares dimensionless.
"""

from __future__ import annotations

from typing import Any

from .spec import Run

__all__ = ["burst_columns", "validation_columns", "VALIDATION_STATISTICS"]

_STATS = ("burst_rate_per_1000_steps", "burst_mean_duration_steps",
          "excursion_rate_per_1000_steps", "excursion_mean_duration_steps", "share_above")

#: The out-of-sample statistics (their row in section 8 → the columns' stem ``oos_<stem>``);
#: for a distance (W1, KS, the acf's rms difference) the data's column is left out (it is 0).
VALIDATION_STATISTICS: tuple[tuple[str, str, bool], ...] = (
    ("bursts per 1000 steps", "rate", False),
    ("mean burst duration [steps]", "duration", False),
    ("share of time above the split", "share", False),
    ("burst durations W1 [steps]", "durations_w1", True),
    ("gaps between bursts W1 [steps]", "gaps_w1", True),
    ("velocity distribution W1 / sd", "velocity_w1", True),
    ("acf rms difference, lags 1–50", "acf_1_50", True),
    ("acf rms difference, lags 20–50", "acf_20_50", True),
)


def burst_columns(series, model, iid, markov, run: Run) -> dict[str, Any]:
    """The ``burst_*`` columns of a run (module docstring); ``markov`` None: the data's and the
    iid model's only, with ``burst_error`` saying why."""
    from ..patterns.bursts import reading_noise
    from ..report.bursts import burst_numbers
    from ..report.settings import SUPERPOSITIONS
    from ..sweep.rows import one_line

    name = f"mm-{run.setting('family')}"
    steps, runs = run.setting("burst_steps"), run.setting("burst_runs")
    row: dict[str, Any] = {"burst_superposition": name, "burst_runs": runs,
                           "burst_steps": steps}
    if markov is None:
        return {**row, "burst_error": "no regime-switching model"}
    index = [s[0] for s in SUPERPOSITIONS].index(name)
    try:
        numbers = burst_numbers(name, index, iid, markov, series, float(model.parts["threshold"]),
                                run.setting("seed"), steps, runs, "c", model.parts,
                                reading_noise(model, float(series.dt)))
    except Exception as exc:  # noqa: BLE001 - the row says why there are no bursts
        return {**row, "burst_error": one_line(exc)}
    stats = numbers["statistics"]
    for who in ("data", "iid", "markov"):
        row.update({f"burst_{who}_{k}": stats[who].get(k) for k in _STATS})
    checks = numbers["checks"]
    row.update(burst_checks=len(checks), burst_checks_met=sum(bool(t["met"]) for t in checks),
               burst_checks_missed="; ".join(t["target"] for t in checks if not t["met"])
               or None)
    return row


def validation_columns(series, model, run: Run) -> dict[str, Any]:
    """The ``oos_*`` columns of a run (module docstring), or ``oos_error`` saying why not."""
    from ..report.validation import validation_numbers
    from ..sweep.rows import one_line

    try:
        numbers = validation_numbers(series, model, run.setting("seed"),
                                     max(int(run.setting("burst_runs")), 2))
    except Exception as exc:  # noqa: BLE001 - the row says why there are no such checks
        return {"oos_error": one_line(exc)}
    rows = {r["statistic"]: r for r in numbers["rows"]}
    out: dict[str, Any] = {}
    for statistic, stem, distance in VALIDATION_STATISTICS:
        r = rows.get(statistic) or {}
        if not distance:
            out[f"oos_{stem}_data"] = r.get("data")
        for who in ("iid", "markov", "semi-markov", "memory"):  # the column semi_markov
            out[f"oos_{stem}_{who.replace('-', '_')}"] = (r.get(who) or {}).get("mean")
        out[f"oos_{stem}_closer"] = r.get("closer")
    return out
