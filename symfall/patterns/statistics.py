r"""Pattern statistics of a velocity trajectory (the paper's Section 3.4 patterns, quantified).

:func:`pattern_statistics` summarises one trajectory or an ensemble by the patterns the paper
describes: the level and spread (mean, variance), the memory (autocorrelation to lag 10), the
sudden accelerations (share of time above the split threshold, the rate and mean duration of those
excursions), the closeness of the velocity distribution to a target one (Wasserstein-1 distance),
and the stability of all this over long times (spread across windows) and over initial values
(spread across runs).

Two engines compute the same numbers (to 1e-12 relative; tests): the C pass of
:mod:`symfall.patterns.cstats` (``symfall_stats.h``, the default when a compiler works: the
moments, lags, excursions, windows and the range in one pass over cache-sized blocks, then the
W1 histogram on the grid that the range gives; Otsu's threshold takes a pass for the range and one
for its histogram first), and the Python reference accumulators of
:mod:`symfall.patterns.accumulators` (``engine="python"``), described here.
:mod:`symfall.patterns.fused` feeds the C pass as it simulates (``symfall.simulate(...,
stats=True)``, the sweep), keeping no trajectory.

Everything is computed in one streaming pass per statistic group over chunks of the input, with
memory bounded by the chunk size (not the trajectory length), so a ``.npy`` file of 10⁹ samples
opened with ``np.load(mmap_mode="r")`` (:mod:`symfall.patterns.trajectories`) is summarised
without being loaded (the accumulators are in :mod:`symfall.patterns.accumulators`):

* mean and variance by Welford/Chan merges of per-chunk (count, mean, M2);
* autocovariances from lag-product sums Σ x_n x_{n+k} with the last 10 samples of each chunk
  carried into the next (values shifted by a reference velocity to avoid cancellation);
* excursions with the "above the threshold" state carried across chunk boundaries;
* W1 from a fixed-bin histogram (integer counts, hence identical however the data is chunked).

Conventions and units
---------------------
Time is in steps (one sample); velocities in the trajectory's units.  ``acf[k] = γ(k)/γ(0)`` with
γ(k) = (1/P_k) Σ (v_n − v̄)(v_{n+k} − v̄) over the P_k pairs at lag k *within* a trajectory, and
v̄, γ(0) the pooled mean and (ddof 0) variance.  An *excursion* is a maximal run of consecutive
samples v > threshold within one trajectory (a run cut by the start or end of a trajectory counts);
its duration is its number of samples, so the mean duration is (samples above)/(excursions).  The
rate is excursions per 1000 steps: the plain statistic, which counts the tracking noise's crossings;
the *bursts* (``burst_*``) are robust to it (:func:`symfall.patterns.bursts.burst_runs`; the
statistics fused into a simulation leave them None).  W1 = ∫ |F_traj(v) − F_target(v)| dv, on
``bins`` equal bins covering both distributions: F_traj is exact at the grid's edges and the
integral's error is at most 2·(bin width).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..checks import finite_number
from ..errors import SymfallError
from .accumulators import Moments, RunAccumulator
from .bursts import BURST_KEYS, MIN_DWELL, burst_runs, check_burst_options
from .otsu import otsu_from_histogram
from .trajectories import load_trajectory
from .wasserstein import fixed_edges, grid_tails, w1_edges, w1_from_counts

__all__ = [
    "MAX_LAG",
    "PatternStatistics",
    "pattern_statistics",
    "statistics_from_accumulators",
    "check_options",
    "check_span",
    "check_threshold",
]

#: Largest autocorrelation lag reported (steps).
MAX_LAG = 10
_DEFAULT_CHUNK = 1 << 20


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------------
def _f(x) -> float | None:
    """``x`` as a float, None when it is not finite (JSON null)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _std(x) -> float:
    """The standard deviation (ddof 1) of ``x``; NaN for fewer than two values."""
    x = np.asarray(x, dtype=float)
    return float(np.std(x, ddof=1)) if x.size >= 2 else math.nan


@dataclass(frozen=True)
class PatternStatistics:
    """Pattern statistics of a trajectory or an ensemble (module docstring has the definitions).

    Attributes
    ----------
    runs, steps : number of trajectories M and samples per trajectory N.
    threshold : split threshold (velocity units) above which a sample is a sudden acceleration.
    threshold_rule : ``"given"``, ``"model"`` or ``"otsu"``.
    mean, variance : pooled mean v̄ (velocity) and variance γ(0) (velocity², ddof 0).
    acf : autocorrelation at lags 0 … 10 (steps), pooled over the runs.
    share_above : share of samples above the threshold (the paper's 1 − w).
    excursion_rate : excursions above the threshold per 1000 steps.
    excursion_mean_duration : mean excursion length (steps); NaN when there is none.
    excursions : number of excursions.
    w1 : Wasserstein-1 distance to the target (velocity units), or None without a target.
    w1_bin_width : grid bin width of W1 (its error is at most twice this), or None.
    windows : number of consecutive windows per trajectory (long-time spread).
    window_means, window_variances, window_shares : per-window statistics, shape (M, windows).
    window_spread : std (ddof 1) over all windows of the mean, variance and share above.
    run_means, run_variances, run_shares, run_lag1 : per-run statistics (shape (M,)).
    run_spread : std (ddof 1) across runs of those, or None for a single run.
    robust_bursts : the bursts robust to tracking noise (:meth:`symfall.patterns.bursts.Bursts.
        to_dict`), or None where not computed (the statistics fused into a simulation).
    """

    runs: int
    steps: int
    threshold: float
    threshold_rule: str
    mean: float
    variance: float
    acf: tuple[float, ...]
    share_above: float
    excursion_rate: float
    excursion_mean_duration: float
    excursions: int
    w1: float | None
    w1_bin_width: float | None
    windows: int
    window_means: np.ndarray = field(repr=False)
    window_variances: np.ndarray = field(repr=False)
    window_shares: np.ndarray = field(repr=False)
    window_spread: dict = field(repr=False)
    run_means: np.ndarray = field(repr=False)
    run_variances: np.ndarray = field(repr=False)
    run_shares: np.ndarray = field(repr=False)
    run_lag1: np.ndarray = field(repr=False)
    run_spread: dict | None = field(repr=False)
    robust_bursts: dict | None = field(default=None, repr=False)

    @property
    def std(self) -> float:
        """sqrt(variance), velocity units."""
        return math.sqrt(self.variance)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN becomes null; arrays become nested lists)."""
        def lst(a):
            return [[_f(x) for x in row] for row in np.atleast_2d(a)] if np.ndim(a) == 2 \
                else [_f(x) for x in np.ravel(a)]

        return {
            "runs": self.runs,
            "steps": self.steps,
            "threshold": _f(self.threshold),
            "threshold_rule": self.threshold_rule,
            "mean": _f(self.mean),
            "variance": _f(self.variance),
            "acf": [_f(x) for x in self.acf],
            "share_above": _f(self.share_above),
            "excursion_rate_per_1000_steps": _f(self.excursion_rate),
            "excursion_mean_duration_steps": _f(self.excursion_mean_duration),
            "excursions": self.excursions,
            **(self.robust_bursts or dict.fromkeys(BURST_KEYS)),
            "w1": None if self.w1 is None else _f(self.w1),
            "w1_bin_width": None if self.w1_bin_width is None else _f(self.w1_bin_width),
            "windows": self.windows,
            "window_means": lst(self.window_means),
            "window_variances": lst(self.window_variances),
            "window_shares": lst(self.window_shares),
            "window_spread": {k: _f(v) for k, v in self.window_spread.items()},
            "run_means": lst(self.run_means),
            "run_variances": lst(self.run_variances),
            "run_shares": lst(self.run_shares),
            "run_lag1": lst(self.run_lag1),
            "run_spread": None if self.run_spread is None
            else {k: _f(v) for k, v in self.run_spread.items()},
        }


# --------------------------------------------------------------------------------------------
# The main function
# --------------------------------------------------------------------------------------------
def _as_2d(traj):
    """The trajectory (array, or a .npy/.csv path) as a numeric array of shape (M, N)."""
    if isinstance(traj, (str, os.PathLike)):
        traj = load_trajectory(traj)
    if isinstance(traj, np.ndarray):
        arr = traj
    else:
        try:
            arr = np.asarray(traj, dtype=float)
        except (TypeError, ValueError):
            raise SymfallError("the trajectory must be a numeric array or a .npy/.csv path") from None
    if arr.dtype.kind not in "fiu":
        raise SymfallError(f"the trajectory must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr[None, :]
    elif arr.ndim != 2:
        raise SymfallError(f"the trajectory must have shape (N,) or (M, N), got {arr.shape}")
    return arr


def _chunks(row, chunk: int):
    """The row in float blocks of at most ``chunk`` samples; SymfallError at a non-finite one."""
    n = row.shape[0]
    for start in range(0, n, chunk):
        block = np.asarray(row[start:start + chunk], dtype=float)
        if not np.all(np.isfinite(block)):
            bad = start + int(np.argmin(np.isfinite(block)))
            raise SymfallError(f"the trajectory has a non-finite value at step {bad}")
        yield block


def check_options(chunk, windows, bins, max_lag, M: int, N: int) -> tuple[int, int, int, int]:
    """(chunk, windows, bins, max_lag) as ints, checked against each other and the shape."""
    for name, val, least in (("chunk", chunk, 1), ("windows", windows, 1), ("bins", bins, 2),
                             ("max_lag", max_lag, 0)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < least:
            raise SymfallError(f"{name} must be an integer >= {least}, got {val!r}")
    chunk, windows, bins, max_lag = int(chunk), int(windows), int(bins), int(max_lag)
    if M < 1 or N < max_lag + 2:
        raise SymfallError(f"the trajectory needs at least {max_lag + 2} steps, got {N}")
    if windows > N:
        raise SymfallError(f"windows ({windows}) cannot exceed the steps per trajectory ({N})")
    return chunk, windows, bins, max_lag


def _value_range(arr, chunk: int) -> tuple[float, float]:
    """Pass 1: the range [lo, hi] of all samples (velocity units), every sample checked finite."""
    M = arr.shape[0]
    lo, hi = math.inf, -math.inf
    for r in range(M):
        for block in _chunks(arr[r], chunk):
            lo, hi = min(lo, float(block.min())), max(hi, float(block.max()))
    return lo, hi


def check_span(lo: float, hi: float, samples: int) -> None:
    """Refuse a range so wide that the sums of squares would overflow a double."""
    span = hi - lo
    if not math.isfinite(span) or (span > 0 and 2 * math.log10(span)
                                   + math.log10(max(samples, 1)) > 306):
        raise SymfallError(f"the trajectory's range [{lo:.3g}, {hi:.3g}] is too wide for "
                           "double-precision moments: rescale it (another velocity unit)")


def _histogram(arr, chunk: int, edges: np.ndarray) -> np.ndarray:
    """Integer counts of all samples in the bins ``edges`` (the same however it is chunked)."""
    counts = np.zeros(edges.size - 1, dtype=np.int64)
    for r in range(arr.shape[0]):
        for block in _chunks(arr[r], chunk):
            counts += np.histogram(block, bins=edges)[0]
    return counts


def _split_threshold(arr, chunk: int, bins: int, lo: float, hi: float, threshold,
                     threshold_rule: str | None, histogram=None) -> tuple[float, str]:
    """(threshold, rule): the given one, checked, or Otsu's of a ``bins``-bin histogram
    (``histogram(arr, chunk, edges)``: the counts; default the Python pass)."""
    if threshold is None:
        if lo == hi:
            raise SymfallError("the trajectory is constant: there is no split threshold")
        edges = np.linspace(lo, hi, bins + 1)
        counts = (histogram or _histogram)(arr, chunk, edges)
        return otsu_from_histogram(counts, edges), threshold_rule or "otsu"
    return check_threshold(threshold), threshold_rule or "given"


def check_threshold(threshold) -> float:
    """A given split threshold as a finite float (velocity units), else SymfallError."""
    return finite_number(threshold, "threshold")


def _accumulate(arr, chunk: int, threshold: float, ref: float, windows: int,
                max_lag: int) -> tuple[Moments, list[RunAccumulator]]:
    """Pass 2: the pooled moments and each run's accumulator (lags, excursions, windows)."""
    M, N = arr.shape
    pooled = Moments()
    accs = []
    for r in range(M):
        acc = RunAccumulator(N, threshold, ref, windows, max_lag)
        for block in _chunks(arr[r], chunk):
            acc.feed(block)
        pooled.merge(acc.moments)
        accs.append(acc)
    return pooled, accs


def _pooled_acf(accs: list[RunAccumulator], mean: float) -> tuple[float, ...]:
    """acf[k] = γ(k)/γ(0), γ pooled over the within-run pairs at lag k (NaN when γ(0) = 0)."""
    gam = sum(a.gamma(mean) for a in accs) / sum(a.pairs for a in accs)
    return tuple(float(x) for x in (gam / gam[0] if gam[0] > 0 else np.full_like(gam, np.nan)))


def _run_statistics(accs: list[RunAccumulator], N: int, max_lag: int):
    """Per run: (means, variances, shares above, lag-1 acf), and their spread (std, ddof 1;
    None for a single run)."""
    M = len(accs)
    run_means = np.array([a.moments.mean for a in accs])
    run_vars = np.array([a.moments.var for a in accs])
    run_shares = np.array([a.above / N for a in accs])
    run_lag1 = np.empty(M)
    for i, a in enumerate(accs):
        g = a.gamma(a.moments.mean) / a.pairs
        run_lag1[i] = g[1] / g[0] if max_lag >= 1 and g[0] > 0 else math.nan
    run_spread = None
    if M >= 2:
        run_spread = {"mean": _std(run_means), "variance": _std(run_vars),
                      "share_above": _std(run_shares), "lag1": _std(run_lag1)}
    return run_means, run_vars, run_shares, run_lag1, run_spread


def _window_statistics(accs: list[RunAccumulator]):
    """Per window, shape (M, windows): (means, variances, shares above), and the spread (std,
    ddof 1) over all windows."""
    wm = np.array([[m.mean for m in a.win_moments] for a in accs])
    wv = np.array([[m.var for m in a.win_moments] for a in accs])
    ws = np.array([a.win_above / np.diff(a.edges) for a in accs])
    return wm, wv, ws, {"mean": _std(wm), "variance": _std(wv), "share_above": _std(ws)}


def _engine(engine: str | None) -> str:
    """``"c"`` (the C pass of :mod:`symfall.patterns.cstats`) or ``"python"`` (the reference).

    None: C when a compiler works, else Python.  ``"c"`` without a compiler is a SymfallError.
    """
    if engine not in (None, "c", "python"):
        raise SymfallError(f"engine must be 'c' or 'python', got {engine!r}")
    if engine == "python":
        return engine
    from ..compiling import CompilerUnavailable
    from .cstats import stats_library

    try:
        stats_library()
    except CompilerUnavailable as exc:
        if engine == "c":
            raise SymfallError(f"the C statistics need a working C compiler: {exc}") from None
        return "python"
    return "c"


def _one_c_pass(arr, chunk: int, bins: int, threshold, threshold_rule, target, ref: float,
                windows: int, max_lag: int):
    """A given threshold: one C pass (the range taken in it), and with a W1 target one for its
    histogram on the range's grid (with a target, the data's errors before the threshold's)."""
    from . import cstats

    try:
        checked, problem = check_threshold(threshold), None
    except SymfallError as exc:
        if target is None:
            raise
        checked, problem = math.nan, exc
    fixed = None if target is None else fixed_edges(target, bins)  # W1 in the same pass
    pooled, accs, counts = cstats.c_accumulate(arr, chunk, checked, ref, windows, max_lag, fixed,
                                               tails=fixed is not None)
    for acc in accs:
        if acc.state.bad >= 0:
            raise SymfallError(f"the trajectory has a non-finite value at step {acc.state.bad}")
    lo, hi = min(a.value_range[0] for a in accs), max(a.value_range[1] for a in accs)
    check_span(lo, hi, arr.shape[0] * arr.shape[1])
    if problem is not None:
        raise problem
    w1 = width = None
    if fixed is not None:
        w1, width = w1_from_counts(counts[0], fixed, target, None, arr.size, counts[1])
    elif target is not None:
        edges, sample = w1_edges(target, bins, lo, hi)
        counts = cstats.c_histogram_all(arr, chunk, edges)
        w1, width = w1_from_counts(counts, edges, target, sample, arr.shape[0] * arr.shape[1])
    return checked, threshold_rule or "given", pooled, accs, w1, width


def _passes(arr, engine: str, chunk: int, bins: int, threshold, threshold_rule, target,
            windows: int, max_lag: int):
    """The passes over the data: the range, the threshold, the accumulators (in C with the W1
    histogram; a given threshold: :func:`_one_c_pass`).  (threshold, rule, pooled, accs, w1,
    width)."""
    from . import cstats

    M, N = arr.shape
    ref = float(arr[0, 0])
    if engine == "c" and threshold is not None:
        return _one_c_pass(arr, chunk, bins, threshold, threshold_rule, target, ref, windows,
                           max_lag)
    value_range = cstats.c_value_range if engine == "c" else _value_range
    histogram = cstats.c_histogram_all if engine == "c" else _histogram
    lo, hi = value_range(arr, chunk)
    check_span(lo, hi, M * N)
    threshold, rule = _split_threshold(arr, chunk, bins, lo, hi, threshold, threshold_rule,
                                       histogram)
    edges = sample = tails = None
    fixed = None if target is None else fixed_edges(target, bins)
    if target is not None:
        edges, sample = (fixed, None) if fixed is not None else w1_edges(target, bins, lo, hi)
    if engine == "c":
        pooled, accs, counts = cstats.c_accumulate(arr, chunk, threshold, ref, windows, max_lag,
                                                   edges, tails=fixed is not None)
        counts, tails = counts if fixed is not None else (counts, None)
    else:
        pooled, accs = _accumulate(arr, chunk, threshold, ref, windows, max_lag)
        counts = None if edges is None else _histogram(arr, chunk, edges)
        tails = None if fixed is None else grid_tails(_chunks(arr.ravel(), chunk), fixed)
    w1 = width = None
    if target is not None:
        w1, width = w1_from_counts(counts, edges, target, sample, M * N, tails)
    return threshold, rule, pooled, accs, w1, width


def pattern_statistics(
    traj,
    threshold: float | None = None,
    target=None,
    windows: int = 9,
    chunk: int = _DEFAULT_CHUNK,
    bins: int = 4096,
    max_lag: int = MAX_LAG,
    threshold_rule: str | None = None,
    engine: str | None = None,
    burst_band: float = 0.0,
    burst_min_dwell: int = MIN_DWELL,
    observed=None,
) -> PatternStatistics:
    """Pattern statistics of a trajectory or an ensemble, in chunks with bounded memory.

    Parameters: ``traj`` (array (N,) or (M, N), or a ``.npy``/``.csv`` path; rows are
    trajectories), ``threshold`` (velocity units; default Otsu's of a ``bins``-bin histogram,
    pass a model's ``parts.threshold`` for the data's split), ``target`` (the W1 target: a
    sample, or a distribution with ``.cdf`` such as a
    :class:`symfall.mixtures.superposition.Superposition`), ``windows`` (per trajectory, for the
    long-time spread; 9 as Figure 11), ``chunk`` (samples read at a time: memory O(chunk +
    bins)), ``bins`` (of the W1 grid and Otsu's histogram), ``max_lag`` (steps),
    ``threshold_rule`` (the label recorded; default ``"given"`` or ``"otsu"``) and ``engine``
    (``"c"``: the streaming C pass of :mod:`symfall.patterns.cstats`; ``"python"``: the
    reference accumulators; default C when a compiler works; the two agree to 1e-12),
    ``burst_band``, ``burst_min_dwell`` (of :func:`symfall.patterns.bursts.burst_runs`) and
    ``observed`` (``traj`` read as the data were, :func:`symfall.patterns.bursts.observe`: the
    robust bursts are counted on it; default ``traj`` itself).

    Returns a :class:`PatternStatistics`; raises :class:`~symfall.errors.SymfallError` on bad
    shapes or types, non-finite values, too short a trajectory or bad options.
    """
    arr = _as_2d(traj)
    M, N = arr.shape
    chunk, windows, bins, max_lag = check_options(chunk, windows, bins, max_lag, M, N)
    threshold, rule, pooled, accs, w1, width = _passes(
        arr, _engine(engine), chunk, bins, threshold, threshold_rule, target, windows, max_lag)
    stats = statistics_from_accumulators(pooled, accs, N, threshold, rule, windows, max_lag,
                                         w1, width)
    read = arr if observed is None else _as_2d(observed)
    if _engine(engine) == "python":
        robust = burst_runs(read, threshold, burst_band, burst_min_dwell, chunk).to_dict()
    else:  # the same counts from the C pass (tests/patterns/test_cbursts.py)
        from .cstats import c_bursts, c_value_range

        u, h, d = check_burst_options(threshold, burst_band, burst_min_dwell)
        if observed is not None:
            c_value_range(read, chunk)  # (one line at the first non-finite value)
        robust = c_bursts(read, chunk, u, h, d)
    return replace(stats, robust_bursts=robust)


def statistics_from_accumulators(pooled: Moments, accs: list, N: int, threshold: float,
                                 rule: str, windows: int, max_lag: int, w1: float | None,
                                 width: float | None) -> PatternStatistics:
    """The :class:`PatternStatistics` of the runs' accumulators (:class:`RunAccumulator` or
    :class:`symfall.patterns.cstats.CRunAccumulator`, N samples each), pooled in ``pooled``."""
    M = len(accs)
    mean, var = pooled.mean, pooled.var
    above = sum(a.above for a in accs)
    excursions = sum(a.excursions for a in accs)
    total = M * N
    run_means, run_vars, run_shares, run_lag1, run_spread = _run_statistics(accs, N, max_lag)
    wm, wv, ws, window_spread = _window_statistics(accs)
    return PatternStatistics(
        runs=M, steps=N, threshold=float(threshold), threshold_rule=rule,
        mean=float(mean), variance=float(var), acf=_pooled_acf(accs, mean),
        share_above=above / total,
        excursion_rate=1000.0 * excursions / total,
        excursion_mean_duration=above / excursions if excursions else math.nan,
        excursions=int(excursions),
        w1=w1, w1_bin_width=width, windows=windows,
        window_means=wm, window_variances=wv, window_shares=ws, window_spread=window_spread,
        run_means=run_means, run_variances=run_vars, run_shares=run_shares, run_lag1=run_lag1,
        run_spread=run_spread,
    )
