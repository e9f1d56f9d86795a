"""``report.json``: every number of the report, gathered from one run of the method.

:func:`report_result` gathers what the stages of :func:`symfall.report.run_report` made (their
records, :mod:`symfall.report.stages`) with the Example 2 comparison (:func:`matching_rows`) into
the ``report.json`` content, and :func:`jsonable` makes that content JSON (NaN and ∞ as null).
Velocities in the data's unit, time in steps.

The memory numbers (:mod:`symfall.report.memory_section`, :mod:`symfall.patterns.memory`), under
``patterns``:

* ``patterns.data.correlation_time.estimate`` and
  ``patterns.simulations.NAME.correlation_time.estimate``: the integrated autocorrelation time
  τ̂ = 1 + 2 Σ_{k=1}^{W} ρ̂_k with Sokal's automatic window, ``{"tau", "se", "window" (W, lags),
  "window_found", "tau_lag10" (the sum cut at lag 10), "samples"}``;
* ``patterns.simulations.NAME.correlation_time``: also ``exact`` (τ of the recursion (newmain)
  as an AR(2), in closed form from ``phi1``, ``phi2``) and ``spectral_radius`` ρ;
* ``patterns.simulations.NAME.initial_values``: the initial-value test (Figure 10):
  ``spectral_radius``, ``transient_steps`` L = ceil(5/(1 − ρ)), ``starts`` (v0 = v1, the
  mixture's quantiles 0, 1/8, …, 1), ``runs_per_start``, ``stationary_runs``,
  ``stationary_burn_in``, and for the windows ``first`` (steps 0 … L − 1) and ``after``
  (L … 2L − 1): ``steps``, ``mean_difference``, ``se_difference``, ``z_mean``, ``z_spread``,
  ``z_max``, ``critical_z``, ``depends``, ``exact_shift``, ``expected_z_mean``.

``parts_vs_paper`` (the parts beside the paper's, "within" its tolerance) is there for the shipped
benchmark only (None for any other series); ``rule_of_thumb`` says where Example 1's supports came
from (:mod:`symfall.report.superpositions`), ``fallbacks`` which superposition was built with a
fallback and why, ``long_run`` the superposition of Figures 10 and 11.

``bursts`` holds the section "Persistent bursts (beyond the paper)" (Figure 13; None without
it): ``superposition``, ``family``, ``chain`` (κ, p, q, its standard error and estimator),
``epsilon`` (``iid``, ``markov``), ``r``, ``backend``, ``mixture`` (v̄, σ_η²), ``statistics``
(``data``, ``iid``, ``markov``: mean, variance, acf to lag 50, share above, the burst rate
per 1000 steps and mean duration in steps robust to tracking noise (``burst_*``,
:mod:`symfall.patterns.bursts`, the simulations' in observation space) and the plain
single-threshold ones (``excursion_*``), W1), ``burst_band``, ``burst_min_dwell``,
``reading_noise``, ``mc_error`` (batch means: ``batch_steps``,
``batches``, ``se_mean``, ``se_variance``, ``chain_tau_steps``, ``enough``) and ``targets``
(the rows of :mod:`symfall.report.burst_targets`); :mod:`symfall.report.bursts` says how.

``findings`` holds the sentences of ``report.md``'s section 7 (:mod:`symfall.report.findings`),
each computed from these numbers.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..vocabulary import EXAMPLE2_MIDPOINTS, EXAMPLE2_PARTS, EXAMPLE2_TABLE
from .settings import SUPERPOSITIONS
from .stages import Drawn, FittedSeries, ReportSettings, Superpositions

__all__ = ["fit_summary", "part_rows", "matching_rows", "fill_data_matching",
           "jsonable", "report_result"]


def part_rows(parts: Mapping) -> list[dict]:
    """The two parts' moments beside the paper's, with the deviation and the tolerance."""
    from ..series.synthetic import calibration_targets

    rows = []
    for key, (paper, tol, kind) in calibration_targets().items():
        ours = float(parts[key])
        dev = abs(ours - paper) if kind == "abs" else abs(ours - paper) / abs(paper)
        rows.append({"quantity": key, "data": ours, "paper": paper, "deviation": dev,
                     "kind": kind, "tolerance": tol, "within": bool(dev <= tol)})
    return rows


def matching_rows() -> list[dict]:
    """Example 2's printed supports beside symfall's, matched from the paper's part moments."""
    from ..mixtures.matching import match_moments

    rows = []
    for family, printed in EXAMPLE2_TABLE.items():
        for i in (1, 2):
            mid = EXAMPLE2_MIDPOINTS[i - 1] if family == "triangular" else None
            ours = match_moments(family, EXAMPLE2_PARTS[f"m{i}"], EXAMPLE2_PARTS[f"var{i}"], mid)
            od = ours.to_dict()
            keys = ("a", "mode", "b") if family == "triangular" else ("a", "b")
            from_paper = tuple(float(od[k]) for k in keys)
            diff = max(abs(x - y) for x, y in zip(from_paper, printed[i - 1]))
            row = {"family": family, "part": i, "paper": list(printed[i - 1]),
                   "from_paper_moments": list(from_paper), "max_abs_difference": diff,
                   "within_1e-4": bool(diff <= 1e-4 + 1e-12)}
            row["from_data_parts"] = None
            rows.append(row)
    return rows


def fill_data_matching(rows: list[dict], models: Mapping) -> None:
    """Add the supports moment matched to this data's parts (the ``mm-`` models) to ``rows``."""
    for row in rows:
        m = models.get(f"mm-{row['family']}")
        if m is None:
            continue
        comp = m.mixture["components"][row["part"] - 1]
        keys = ("a", "mode", "b") if row["family"] == "triangular" else ("a", "b")
        row["from_data_parts"] = [float(comp[k]) for k in keys]


def jsonable(x):
    """``x`` with numpy arrays and scalars as Python lists and numbers, NaN and ∞ as None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _compact_stats(d: Mapping) -> dict:
    """The pattern statistics the report keeps (steps, velocity units)."""
    keep = ("runs", "steps", "threshold", "mean", "variance", "acf", "share_above",
            "excursion_rate_per_1000_steps", "excursion_mean_duration_steps", "excursions",
            "burst_rate_per_1000_steps", "burst_mean_duration_steps", "bursts", "burst_band",
            "burst_min_dwell", "w1",
            "w1_bin_width", "windows", "window_spread", "run_spread")
    out = {k: d.get(k) for k in keep}
    out.update({k: d[k] for k in ("correlation_time", "initial_values") if k in d})
    return out


def _superposition_entries(built: Superpositions) -> list[dict]:
    """One entry per superposition: its mixture, v̄, σ_η², k² and ε, or why it failed."""
    from .figures import mixture_label

    supers = []
    for name, family, source, fig in SUPERPOSITIONS:
        m = built.models.get(name)
        if m is None:
            supers.append({"name": name, "family": family, "source": source, "figure": fig,
                           "failed": built.failed[name]})
            continue
        mix = m.mixture
        supers.append({"name": name, "family": family, "source": source, "figure": fig,
                       "label": mixture_label(mix), "weight": mix["weight"],
                       "components": mix["components"], "mean": mix["mean"],
                       "variance": mix["variance"], "k2": mix["k2"], "epsilon": mix["epsilon"],
                       "model_file": f"{name}.json"})
    return supers


def fit_summary(model) -> dict:
    """One fit's row of ``fits_compared``: how it was made (constraint, smoothing), the paper's
    β's, ω² [1/step²], c, d, λ [1/step], k², and the soft-Lasso check E ζ/sd ζ with the formula
    k² against the measured E ξ²/E η² (docs/paper.md §2)."""
    from ..symbolic.expressions import paper_betas

    soft = model.diagnostics.get("soft_lasso") or {}
    tn = model.extra.get("tracking_noise") or {}
    return {"constraint": model.fit.get("constraint", "none"), "smooth": model.data.get("smooth"),
            "tracking_noise": tn.get("method", "none"), "noise_sigma": tn.get("sigma"),
            "epsilon": model.params.get("epsilon"),
            "paper_betas": paper_betas(model.fit["coefficients"]),
            **{k: model.params.get(k) for k in ("omega2", "c", "d", "lam", "k2")},
            "E_zeta_over_sd_zeta": soft.get("E_zeta_over_sd_zeta"),
            "k2_formula": soft.get("k2_formula"),
            "xi2_over_eta2_measured": soft.get("xi2_over_eta2_measured"),
            "residual": model.fit["residual"]}


def report_result(fitted: FittedSeries, built: Superpositions, drawn: Drawn,
                  settings: ReportSettings, matching: list[dict]) -> dict:
    """The ``report.json`` content (before :func:`jsonable`; ``seconds`` is added after) of the
    stages' records and Example 2's ``matching`` rows (:func:`matching_rows`)."""
    from .bursts import public_numbers

    from .. import __version__
    from ..symbolic.expressions import paper_betas

    from .findings import findings
    from .superpositions import long_run_name

    model = fitted.model
    result = {
        "symfall_version": __version__,
        "data": {"label": fitted.data_label, "synthetic": fitted.synthetic, **model.data,
                 "read_options": dict(fitted.read_options), "read": fitted.series.describe()},
        "seed": settings.seed,
        "fit": {"terms": model.fit["terms"], "alpha": model.fit["alpha"],
                "constraint": model.fit.get("constraint", "none"),
                "smooth": model.data.get("smooth"),
                "tracking_noise": model.extra.get("tracking_noise"),
                "coefficients": model.fit["coefficients"],
                "paper_betas": paper_betas(model.fit["coefficients"]),
                "residual": model.fit["residual"]},
        "fits_compared": [fit_summary(m) for m in (fitted.fit_result.paper_model or model,
                                                   fitted.comparison) if m is not None],
        "intervals": dict(fitted.intervals),
        "params": model.params,
        "estimator": model.extra.get("estimator"),
        "estimators": model.extra.get("estimators"),
        "estimator_note": fitted.note,
        "parts": model.parts,
        # the paper's parts are a yardstick for the shipped benchmark only, never for a user's data
        "parts_vs_paper": part_rows(model.parts) if fitted.synthetic else None,
        "rule_of_thumb": {k: built.rule_of_thumb.get(k) for k in ("source", "supports", "modes",
                                                                  "rule")},
        "fallbacks": dict(built.notes),
        "long_run": long_run_name(built.models),
        "stationary": model.diagnostics.get("stationary"),
        "superpositions": _superposition_entries(built),
        "matching": matching,
        "patterns": {"data": _compact_stats(drawn.data_stats),
                     "simulations": {k: _compact_stats(v) for k, v in drawn.sims.items()},
                     "stats_steps": settings.stats_steps, "stats_runs": settings.stats_runs},
        "bursts": public_numbers(drawn.bursts),
        "refit": drawn.refit,
        "figures": dict(drawn.files),
        "figure_data": dict(drawn.figure_data),
        "skipped_figures": dict(drawn.skipped),
        "models_dir": (str(settings.models_target) if settings.models_target is not None
                       else "models"),  # as given
    }
    result["findings"] = findings(result) if drawn.sims else []
    if settings.exported_c:  # the key only when there is C (the default report's json is unchanged)
        result["exported_c"] = "c/"
    return result
