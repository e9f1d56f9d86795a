r"""Out-of-sample validation of the iid, the regime-switching and the semi-Markov models (§8).

Each trajectory of the series is cut in two: the first :data:`TRAIN_SHARE` of its samples is
the *training* part, the rest the *held-out* part.  The whole method runs on the training parts
alone: the fit (:func:`symfall.learning.estimator.estimate`, the report's fit options, no
intervals; ``chain="semi-markov"``, so that it records the parts' dwell laws too), its split
(the threshold of every statistic below), its regimes' chain, its dwell laws, the section's
superposition (:data:`symfall.report.settings.BURST_FAMILIES`, moment matched), its ε for the iid
noise, for the regime-switching noise, for the semi-Markov noise (the explicit-duration chain
of the training part's dwell laws, :mod:`symfall.mixtures.semi_markov`; its weight the chain's
stationary share; left out, with the reason, when a part has too few sojourns) and for the
drive's regimes (the training part's velocity parts read back through its recursion, the chain's
persistence the likelihood's κ, :mod:`symfall.mixtures.memory_drive`; left out, with the
reason, when the likelihood's drive has no memory).  Each model then
predicts the held-out part: ``runs`` simulated series, each with the held-out trajectories'
lengths (random initial values, 1000 burn-in steps dropped; the report's stream ``validation``
(k, i) (:data:`symfall.report.settings.STREAMS`) for model k = 0 (iid), 1 (regime-switching),
2 (semi-Markov), 3 (the drive's regimes) and series i).

The statistics, of the held-out data and of each simulated series read as the data were (the
training fit's tracking noise added, :func:`symfall.patterns.bursts.observe`, the report's stream
``observation``): the burst rate (per 1000 steps) and the mean burst duration of the bursts
robust to tracking noise (:func:`symfall.patterns.bursts.burst_runs`, band 2 σ_e of the training
fit's noise, minimum dwell 3 steps), the share of time above the
split, the burst-duration and gap distributions, the velocity distribution (its
Wasserstein-1 distance from the held-out data's, in units of their sd), the acf at every lag to
:data:`MAX_LAG`.  A
model's prediction of a number is the mean over its series, with its Monte Carlo error
sd/√runs and its predictive spread sd (how much one held-out series of that length varies under
the model).  A distribution's prediction is the model's durations (gaps) pooled over its series;
its distance to the held-out one is the Wasserstein-1 [steps] and the Kolmogorov–Smirnov
distance, with a jackknife Monte Carlo error over the series.  The acf is scored by the rms
difference from the data's over lags 1–50 and over lags 20–50, the same way.

The held-out data's own bands (:func:`data_bands`, Figure 14): each statistic ± Student's t
(7 degrees of freedom) times its delete-one-batch jackknife standard error over :data:`BAND_BATCHES` contiguous batches of the
held-out part.  Figure 14's stretch: the first :data:`STRETCH_STEPS` held-out samples and each
model's first simulated series, read as the data were (left out of report.json).

A row's verdict (``closer``) names the model closest to the data when it is closer than each
other model by more than twice their Monte Carlo errors combined, else ``"tie"`` (``tied``: the
models within that margin of the closest, the closest first); a number is also *within*
a model's prediction when the data lie within 1.96 predictive sd of its mean.  These rows are the
section's targets: computed, never asserted.  Beside them, the training fit's own prediction of
the held-out part against statsmodels' AutoReg (:mod:`symfall.report.forecast_check`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np

from .forecast_check import forecast_numbers
from .settings import BURST_FAMILIES, stream

from ..errors import SymfallError

__all__ = ["TRAIN_SHARE", "MAX_LAG", "split_series", "series_statistics", "data_bands",
           "validation_numbers"]

#: The share of each trajectory the models are fitted on (its first part): 70 %, judged on the
#: last 30 % (the split the out-of-sample targets are stated for, docs/paper.md §10).
TRAIN_SHARE = 0.7
#: The acf's largest lag (steps).
MAX_LAG = 50
_BURN_IN = 1000
#: The contiguous batches of the held-out part whose jackknife makes the data's bands.
BAND_BATCHES = 8
#: Figure 14's stretch of the held-out part (steps, at most).
STRETCH_STEPS = 3000
_Z = 1.959963984540054
_MODELS = ("iid", "markov", "semi-markov", "memory")


def split_series(series, share: float = TRAIN_SHARE):
    """(the training series: the first ``share`` of each trajectory, a :class:`Series`; the
    held-out velocities, one array per trajectory)."""
    keep = np.zeros(series.n, dtype=bool)
    held = []
    for seg in series.segments():
        m = seg.stop - seg.start
        cut = seg.start + int(round(share * m))
        keep[seg.start:cut] = True
        held.append(np.array(series.v[cut:seg.stop], dtype=float))
    position = getattr(series, "position", None)
    arrays = [np.array(a[keep]) for a in (series.t, series.v, series.group_index)
              + (() if position is None else (position,))]
    train = dataclasses.replace(series, t=arrays[0], v=arrays[1], group_index=arrays[2],
                                position=arrays[3] if position is not None else None)
    return train, held


def series_statistics(v, threshold: float, band: float = 0.0,
                      min_dwell: int | None = None) -> dict:
    """The validation's statistics of one series (a list of trajectories): the bursts robust
    to tracking noise (:func:`symfall.patterns.bursts.burst_runs` with the hysteresis ``band``
    and the minimum dwell ``min_dwell``, default :data:`~symfall.patterns.bursts.MIN_DWELL`):
    rate, mean duration of the uncensored bursts, their durations and gaps; the share of time
    above the split; the acf."""
    from ..patterns.bursts import MIN_DWELL, burst_runs
    from ..patterns.dwell import pooled_acf

    xs = [np.asarray(x, dtype=float) for x in v]
    b = burst_runs(xs, threshold, band, MIN_DWELL if min_dwell is None else min_dwell)
    total = sum(x.size for x in xs)
    return {"rate": b.rate,
            "duration": float(b.durations.mean()) if b.durations.size else math.nan,
            "share": float(sum(int((x > threshold).sum()) for x in xs) / total),
            "durations": b.durations, "gaps": b.gaps, "acf": pooled_acf(xs, MAX_LAG),
            "values": np.concatenate(xs) if xs else np.zeros(0)}


def _batches(held: list[np.ndarray], count: int) -> list[list[np.ndarray]]:
    """The held-out trajectories cut into ``count`` contiguous batches of equal length (over
    their concatenation; a trajectory's pieces stay separate trajectories)."""
    total = sum(h.size for h in held)
    edges = np.linspace(0, total, count + 1).round().astype(int)
    out: list[list[np.ndarray]] = [[] for _ in range(count)]
    start = 0
    for h in held:
        for b in range(count):
            lo, hi = max(edges[b], start), min(edges[b + 1], start + h.size)
            if hi > lo:
                out[b].append(h[lo - start:hi - start])
        start += h.size
    return out


def data_bands(held: list[np.ndarray], threshold: float, band: float,
               batches: int = BAND_BATCHES, full: Mapping | None = None) -> dict:
    """The held-out statistics' 95 % bands: each statistic ± t of its delete-one-batch
    jackknife standard error over ``batches`` contiguous batches of the held-out part (a
    statistic of a series with memory: the batches keep it, as a block bootstrap's blocks do),
    t the 97.5 % quantile of Student's t with ``batches`` − 1 degrees of freedom (2.36 for 8;
    with 1.96 the bands covered an AR(1)'s acf 0.88–0.90 of the time, with t 0.93–0.94);
    ``full``: the held-out part's :func:`series_statistics`, when already computed.  Keys
    ``rate`` and ``duration`` ([lo, hi], per 1000 steps and steps), ``acf_lo`` and ``acf_hi``
    (lags 0 … :data:`MAX_LAG`), ``batches``."""
    pieces = _batches(held, batches)
    full = series_statistics(held, threshold, band) if full is None else full
    loo = [series_statistics([x for j, p in enumerate(pieces) if j != i for x in p],
                             threshold, band) for i in range(batches)]
    from scipy.stats import t as student

    q = float(student.ppf(0.975, batches - 1))
    out: dict = {"batches": batches, "quantile": q}
    for key in ("rate", "duration"):
        x = np.asarray([d[key] for d in loo], dtype=float)
        se = float(_jackknife_se(x)) if np.all(np.isfinite(x)) else math.nan
        out[key] = [full[key] - q * se, full[key] + q * se] if math.isfinite(se) else None
    se = _jackknife_se(np.array([d["acf"] for d in loo]))
    out["acf_lo"], out["acf_hi"] = ((full["acf"] - q * se).tolist(),
                                    (full["acf"] + q * se).tolist())
    return out


def _stretch(held: list[np.ndarray], runs: Mapping[str, list], dt: float) -> dict:
    """Figure 14's stretch: the first :data:`STRETCH_STEPS` (or fewer) held-out samples of the
    first trajectory and of each model's first simulated series, read as the data were."""
    m = min(STRETCH_STEPS, held[0].size)
    return {"dt": dt, "steps": m, "data": held[0][:m].tolist(),
            **{k: np.asarray(r[0][0][:m], dtype=float).tolist() for k, r in runs.items()}}


def _train_fit(train, full_model):
    """(the training fit's model, where its recursion's ω², λ, c, d come from): the training
    fit's own, or, when that fit is not admissible, the full series' (the split, the parts and
    the regimes' chain stay the training part's)."""
    from ..learning.estimator import estimate
    from ..learning.options import FitOptions

    options = (full_model.fit or {}).get("options") or {}
    opts = {k: v for k, v in dict(options).items() if k in FitOptions.names()}
    opts["replicates"], opts["chain"] = 0, "semi-markov"
    fit = estimate(train, FitOptions(**opts)).model
    if fit.admissible:
        return fit, "training part"
    keep = {k: full_model.params[k] for k in ("omega2", "lam", "c", "d", "k2")
            if k in (full_model.params or {})}
    return (dataclasses.replace(fit, params={**fit.params, **keep}, admissible=True, reason=None),
            f"the whole series (the training fit is not admissible: {fit.reason})")


def _train_models(train, full_model):
    """(the training fit, its models with the section's superposition (iid, regime-switching
    and, unless they cannot be built, semi-Markov and the drive's regimes), the
    superposition's name, where the recursion comes from, why each missing model is missing:
    {drive: reason})."""
    from ..mixtures.matching import mixture_for_model
    from ..mixtures.superposition import triangular_midpoints

    fit, source = _train_fit(train, full_model)
    last = None
    for family in BURST_FAMILIES:
        try:
            iid = mixture_for_model(fit, family, where="the training fit")
            kw = {"midpoints": triangular_midpoints(iid)} if family == "triangular" else {}
            markov = mixture_for_model(fit, family, noise="markov", where="the training fit",
                                       **kw)
        except SymfallError as exc:
            last = exc
            continue
        models, why = {"iid": iid, "markov": markov}, {}
        for drive in ("semi-markov", "memory"):
            try:
                models[drive] = mixture_for_model(fit, family, noise=drive,
                                                  where="the training fit",
                                                  **(kw if drive == "semi-markov" else {}))
            except SymfallError as exc:
                why[drive] = str(exc)
        return fit, models, f"mm-{family}", source, why
    raise SymfallError(f"no model could be built on the training part: {last}")


def _predict(model, lengths, key: int, seed: int, runs: int, backend: str,
             noise: Mapping | None = None) -> list[list]:
    """``runs`` simulated series of the model, each with trajectories of ``lengths``, read as
    the data were (``noise``: :func:`symfall.patterns.bursts.reading_noise`; the report's
    stream ``observation`` (2, key, i))."""
    from ..patterns.bursts import observe
    from ..patterns.fused import simulate

    out = []
    longest = max(lengths)
    for i in range(runs):
        traj = simulate(model, steps=longest, trajectories=len(lengths), backend=backend,
                        seed=stream(seed, "validation", key, i),
                        random_init=True, burn_in=_BURN_IN)
        if noise is not None:
            traj = observe(traj, noise, stream(seed, "observation", 2, key, i))
        out.append([traj[j, :m] for j, m in enumerate(lengths)])
    return out


def _number_row(name: str, data: float, preds: Mapping[str, list]) -> dict:
    """A number's row: the data's value, each model's mean, MC error and predictive sd."""
    row = {"statistic": name, "data": float(data)}
    for key, values in preds.items():
        x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
        if x.size < 2:
            row[key] = {"mean": None, "mc_error": None, "sd": None, "within": None}
            continue
        mean, sd = float(x.mean()), float(x.std(ddof=1))
        row[key] = {"mean": mean, "mc_error": sd / math.sqrt(x.size), "sd": sd,
                    "within": bool(abs(data - mean) <= _Z * sd) if math.isfinite(data) else None,
                    "error": abs(mean - data) if math.isfinite(data) else None}
    return _verdict(row, "error")


def _jackknife_se(loo: np.ndarray):
    """The jackknife standard error √((r − 1)/r Σ (θ_(i) − θ̄)²) of the r leave-one-out values
    ``loo`` (along the first axis: a number, or one per column)."""
    r = loo.shape[0]
    return np.sqrt((r - 1) / r * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))


def _jackknife(values: list, stat) -> tuple[float, float]:
    """(stat of all values pooled, its jackknife standard error over the values)."""
    full = stat(values)
    r = len(values)
    loo = np.asarray([stat(values[:i] + values[i + 1:]) for i in range(r)], dtype=float)
    if full is None or not np.all(np.isfinite(loo)):
        return (math.nan if full is None else full), math.nan
    return float(full), float(_jackknife_se(loo))


def _distribution_rows(name: str, data: np.ndarray, preds: Mapping[str, list]) -> list[dict]:
    """The W1 and KS rows of one dwell-time distribution (durations or gaps)."""
    from ..patterns.dwell import distances

    rows = []
    for metric in ("w1", "ks"):
        row = {"statistic": f"{name} {'W1 [steps]' if metric == 'w1' else 'KS'}",
               "data": 0.0, "distance": True}
        for key, samples in preds.items():
            d, err = _jackknife(samples, lambda s: distances(np.concatenate(s), data)[metric]
                                if sum(x.size for x in s) else None)
            row[key] = {"mean": d, "mc_error": err, "error": d}
        rows.append(_verdict(row, "error"))
    return rows


def _acf_rows(data: np.ndarray, preds: Mapping[str, list]) -> list[dict]:
    """The acf's rms differences from the data's, over lags 1–50 and 20–50."""
    rows = []
    for lo in (1, 20):
        row = {"statistic": f"acf rms difference, lags {lo}–{MAX_LAG}", "data": 0.0,
               "distance": True}
        for key, acfs in preds.items():
            d, err = _jackknife(acfs, lambda a: float(np.sqrt(np.mean(
                (np.mean(a, axis=0)[lo:] - data[lo:]) ** 2))))
            row[key] = {"mean": d, "mc_error": err, "error": d}
        rows.append(_verdict(row, "error"))
    return rows


def _velocity_row(data: np.ndarray, preds: Mapping[str, list]) -> dict:
    """The velocity distribution's row: the Wasserstein-1 distance of each model's velocities
    (its series pooled, read as the data were) from the held-out data's, in units of the
    held-out data's sd (the section's target: at most 0.1), with a jackknife error over the
    series."""
    from scipy.stats import wasserstein_distance

    sd = float(np.std(data)) if data.size else math.nan
    row = {"statistic": "velocity distribution W1 / sd", "data": 0.0, "distance": True}
    for key, samples in preds.items():
        d, err = _jackknife(samples, lambda s: float(wasserstein_distance(np.concatenate(s),
                                                                          data)) / sd
                            if sd > 0 and sum(x.size for x in s) else None)
        row[key] = {"mean": d, "mc_error": err, "error": d}
    return _verdict(row, "error")


def _verdict(row: dict, key: str) -> dict:
    """``closer``: the model nearest the data, when it is nearer than every other by more than
    twice their combined Monte Carlo errors, else ``"tie"``, with ``tied`` the models within
    that margin of the nearest (None when fewer than two models are comparable)."""
    errors = {k: (row[k].get(key), row[k].get("mc_error") or 0.0) for k in _MODELS
              if isinstance(row.get(k), dict)}
    errors = {k: v for k, v in errors.items() if v[0] is not None and math.isfinite(v[0])}
    if len(errors) < 2:
        row["closer"], row["tied"] = None, []
        return row
    best = min(errors, key=lambda k: errors[k][0])
    eb, mb = errors[best]
    tied = [best] + [k for k, (e, m) in errors.items()
                     if k != best and abs(e - eb) <= 2 * math.sqrt(mb ** 2 + m ** 2)]
    row["closer"], row["tied"] = (best if len(tied) == 1 else "tie"), tied
    return row


def _dwell_tables(data: Mapping, sims: Mapping[str, list]) -> dict:
    """The dwell-time laws (:func:`symfall.patterns.dwell.dwell_summary`) of the held-out data
    and of each model's pooled prediction, durations and gaps."""
    from ..patterns.dwell import dwell_summary

    out = {}
    for what in ("durations", "gaps"):
        out[what] = {"data": dwell_summary(data[what]),
                     **{k: dwell_summary(np.concatenate([s[what] for s in runs]))
                        for k, runs in sims.items()}}
    return out


def _rows(data: Mapping, sims: Mapping[str, list]) -> list[dict]:
    rows = [_number_row(label, data[key], {k: [s[key] for s in runs] for k, runs in sims.items()})
            for key, label in (("rate", "bursts per 1000 steps"),
                               ("duration", "mean burst duration [steps]"),
                               ("share", "share of time above the split"))]
    for what, label in (("durations", "burst durations"), ("gaps", "gaps between bursts")):
        rows += _distribution_rows(label, data[what], {k: [s[what] for s in runs]
                                                       for k, runs in sims.items()})
    rows.append(_velocity_row(data["values"], {k: [s["values"] for s in runs]
                                               for k, runs in sims.items()}))
    return rows + _acf_rows(data["acf"], {k: [s["acf"] for s in runs] for k, runs in sims.items()})


def _dwell_record(fit) -> dict | None:
    """The training part's dwell laws without their pmfs: each part's mean, CV, tail and test of
    the geometric law, and ``geometric`` (:mod:`symfall.learning.dwell_laws`)."""
    dwell = (fit.parts or {}).get("dwell")
    if not isinstance(dwell, Mapping):
        return None
    out = {"geometric": dwell.get("geometric"), "level": dwell.get("level")}
    for key in ("gaps", "bursts"):
        out[key] = {k: v for k, v in dwell[key].items() if k != "pmf"}
    return out


def _fit_record(fit) -> dict:
    """What the training fit found: its split and its regimes' chain."""
    parts = fit.parts or {}
    split = parts.get("split") or {}
    return {"threshold": parts.get("threshold"), "weight": parts.get("weight"),
            "split_method": split.get("method"), "separation": split.get("separation"),
            "chain": parts.get("chain"), "chain_error": parts.get("chain_error")}


def validation_numbers(series, fit_model, seed: int, runs: int, backend: str = "c",
                       share: float = TRAIN_SHARE) -> dict:
    """The out-of-sample numbers (module docstring): the training fit on the first ``share`` of
    each trajectory, the held-out data's statistics, each model's predictions and the rows with
    their verdicts."""
    if runs < 2:
        raise SymfallError("the out-of-sample validation needs at least 2 runs per model")
    if not 0 < share < 1:
        raise SymfallError(f"the training share must be in (0, 1), got {share!r}")
    train, held = split_series(series, share)
    fit, models, name, source, why = _train_models(train, fit_model)
    from ..patterns.bursts import MIN_DWELL, reading_noise, robust_band

    thr = float(fit.parts["threshold"])
    lengths = [h.size for h in held]
    noise = reading_noise(fit, float(series.dt))
    band = robust_band(noise["velocity_sd"])
    data = series_statistics(held, thr, band)
    predicted = {k: _predict(models[k], lengths, i, seed, runs, backend, noise)
                 for i, k in enumerate(_MODELS) if k in models}
    sims = {k: [series_statistics(run, thr, band) for run in r] for k, r in predicted.items()}
    try:  # the recursion's prediction of the held-out part, against AutoReg
        prediction = forecast_numbers(series, fit, share)
    except (SymfallError, ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        prediction = {"error": str(exc)}
    return {
        "train_share": share, "train_samples": int(train.n), "prediction": prediction,
        "held_out_samples": int(sum(lengths)), "runs": int(runs), "superposition": name,
        "threshold": thr, "burst_band": band, "burst_min_dwell": MIN_DWELL,
        "reading_noise": noise, "fit": _fit_record(fit), "recursion_from": source,
        "kappa": models["markov"].mixture["chain"]["kappa"],
        "semi_markov_error": why.get("semi-markov"), "memory_error": why.get("memory"),
        "memory_chain": ({k: models["memory"].mixture["chain"].get(k)
                          for k in ("kappa", "p", "q", "r", "r_likelihood", "se",
                                    "determined")}
                         if "memory" in models else None),
        "dwell_laws": _dwell_record(fit), "rows": _rows(data, sims),
        "dwell": _dwell_tables(data, sims), "max_lag": MAX_LAG,
        "acf": {"data": data["acf"].tolist(),
                **{k: np.mean([s["acf"] for s in r], axis=0).tolist() for k, r in sims.items()}},
        "data_bands": data_bands(held, thr, band, full=data),
        "stretch": _stretch(held, predicted, float(series.dt)),
    }
