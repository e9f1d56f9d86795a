r"""A run's burst statistics: the one place a campaign computes them.

Today they are the report's section "Persistent bursts (beyond the paper)"
(:func:`symfall.report.bursts.burst_numbers`): the data's bursts above the split beside those of
the iid and the regime-switching simulation of the run's moment-matched superposition
(``burst_runs`` runs of ``burst_steps`` steps from random initial values, 1000 burn-in steps
dropped, from the report's streams ``patterns`` and ``bursts`` of that superposition and the
run's seed, so that a campaign's numbers are ``symfall report --seed S``'s for the same file),
and the targets the regime-switching model is scored against
(:mod:`symfall.report.burst_targets`).  These checks are in-sample (the chain's κ is read on the
same series the bursts are counted on); when out-of-sample checks replace them, this module is
what changes, and the columns it fills (``burst_*`` in :mod:`symfall.campaign.rows`).

Units: rates per 1000 steps, durations in steps, shares dimensionless.
"""

from __future__ import annotations

from typing import Any

from .spec import Run

__all__ = ["burst_columns"]

_STATS = ("excursion_rate_per_1000_steps", "excursion_mean_duration_steps", "share_above")


def burst_columns(series, model, iid, markov, run: Run) -> dict[str, Any]:
    """The ``burst_*`` columns of a run (module docstring); ``markov`` None: the data's and the
    iid model's only, with ``burst_error`` saying why."""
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
                                run.setting("seed"), steps, runs)
    except Exception as exc:  # noqa: BLE001 - the row says why there are no bursts
        return {**row, "burst_error": one_line(exc)}
    stats = numbers["statistics"]
    for who in ("data", "iid", "markov"):
        row.update({f"burst_{who}_{k}": stats[who].get(k) for k in _STATS})
    targets = numbers["targets"]
    row.update(burst_targets=len(targets), burst_targets_met=sum(bool(t["met"]) for t in targets),
               burst_targets_missed="; ".join(t["target"] for t in targets if not t["met"])
               or None)
    return row
