r"""Pattern statistics of a velocity trajectory (the paper's Section 3.4 patterns, quantified).

:func:`pattern_statistics` summarises one trajectory or an ensemble by the patterns the paper
describes: the level and spread (mean, variance), the memory (autocorrelation to lag 10), the
sudden accelerations (share of time above the split threshold, the rate and mean duration of those
excursions), the closeness of the velocity distribution to a target one (Wasserstein-1 distance),
and the stability of all this over long times (spread across windows) and over initial values
(spread across runs).

Everything is computed in one streaming pass per statistic group over chunks of the input, with
memory bounded by the chunk size (not the trajectory length), so a ``.npy`` file of 10⁹ samples
opened with ``np.load(mmap_mode="r")`` is summarised without being loaded:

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
rate is excursions per 1000 steps.  W1 = ∫ |F_traj(v) − F_target(v)| dv, evaluated on a grid of
``bins`` equal bins covering both distributions: F_traj is exact at the grid's edges and the
integral's error is at most 2·(bin width).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SymfallError

__all__ = [
    "MAX_LAG",
    "PatternStatistics",
    "pattern_statistics",
    "otsu_threshold",
    "wasserstein1_samples",
    "load_trajectory",
]

#: Largest autocorrelation lag reported (steps).
MAX_LAG = 10
_DEFAULT_CHUNK = 1 << 20


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
def otsu_threshold(v, bins: int | None = None) -> float:
    """Otsu's threshold of the sample ``v`` (maximises w₁w₂(m₁ − m₂)²; low part: v ≤ threshold).

    Exact on the sorted values (``bins=None``, the midpoint of the best gap between distinct
    values, as :func:`symfall.fit.otsu_threshold`), or on a histogram of ``bins`` equal bins
    (the upper edge of the best bin), for samples too large to sort.
    """
    x = np.asarray(v, dtype=float).ravel()
    if x.size < 2 or not np.all(np.isfinite(x)) or x.min() == x.max():
        raise SymfallError("Otsu's threshold needs at least two distinct finite velocities")
    if bins is None:
        from ..learning.estimator import otsu_threshold as exact_otsu

        return exact_otsu(x)
    counts, edges = np.histogram(x, bins=int(bins))
    return _otsu_from_histogram(counts, edges)


def _otsu_from_histogram(counts: np.ndarray, edges: np.ndarray) -> float:
    centres = 0.5 * (edges[1:] + edges[:-1])
    p = counts / counts.sum()
    w0 = np.cumsum(p)[:-1]
    cs = np.cumsum(p * (centres - centres[0]))
    mu0, mt = cs[:-1], cs[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - mu0) ** 2 / (w0 * (1 - w0))
    between[~np.isfinite(between)] = -np.inf
    return float(edges[int(np.argmax(between)) + 1])


def wasserstein1_samples(a, b) -> float:
    """Exact W1 = ∫|F_a − F_b| dv between the empirical laws of two samples (velocity units)."""
    a = np.sort(np.asarray(a, dtype=float).ravel())
    b = np.sort(np.asarray(b, dtype=float).ravel())
    if a.size == 0 or b.size == 0:
        raise SymfallError("W1 needs two non-empty samples")
    allv = np.concatenate([a, b])
    allv.sort()
    deltas = np.diff(allv)
    fa = np.searchsorted(a, allv[:-1], side="right") / a.size
    fb = np.searchsorted(b, allv[:-1], side="right") / b.size
    return float(np.sum(np.abs(fa - fb) * deltas))


def load_trajectory(path) -> np.ndarray:
    """A trajectory from a file: ``.npy`` (memory-mapped, shape (N,) or (M, N)) or ``.csv``.

    A CSV holds one trajectory per column (as ``symfall simulate`` writes them: ``step,v`` or
    ``step,traj_0,…``); lines starting with ``#`` are skipped; with a header line of names, a
    column named ``v`` is taken alone when there is one (e.g. the benchmark series' ``t,v``), and
    index columns (``step``, ``n``, ``t``, ``time``, ``t_s``) are dropped.  Returns shape (N,) or (M, N).
    """
    p = Path(path)
    if not p.exists():
        raise SymfallError(f"no such trajectory file: {p}")
    if not p.is_file():
        raise SymfallError(f"not a file: {p}")
    from ..io import note_input

    note_input(p)  # an output of this command may not replace it
    suffix = p.suffix.lower()
    if suffix == ".npy":
        return _read_npy(p)
    if suffix in (".csv", ".txt"):
        return _read_csv(p)
    raise SymfallError(f"{p}: unknown trajectory format {suffix or '(none)'} (use .npy or .csv)")


_NPY_MAGIC = b"\x93NUMPY"
_NEITHER = "is neither a .npy array nor a CSV of numbers"


def _read_npy(p: Path) -> np.ndarray:
    """A ``.npy`` file, memory-mapped; refused (one line saying what it is) when it is not one,
    holds Python objects, or holds no trajectory or no sample."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(_TEXT_PROBE)
    except OSError as exc:
        raise SymfallError(f"cannot read {p}: {exc.strerror or exc}") from None
    if not head.startswith(_NPY_MAGIC):
        from ..series.reading import wide_text_encoding

        if not head:
            raise SymfallError(f"{p} is empty, not a .npy array")
        wide = wide_text_encoding(head)
        if wide is not None:
            raise SymfallError(f"{p} {_NEITHER}: it looks like {wide} text; save it as UTF-8 "
                               "and name it .csv, or save the array with numpy.save")
        if b"\0" in head:
            raise SymfallError(f"{p} {_NEITHER} (binary data without the .npy header); save "
                               "the array with numpy.save (or symfall simulate -o OUT.npy)")
        try:
            _read_csv(p)
        except SymfallError:
            first = next((ln.strip() for ln in head.decode("utf-8", "replace").splitlines()
                          if ln.strip() and not ln.lstrip().startswith("#")), "")
            raise SymfallError(f"{p} {_NEITHER}: it is text (first line {first[:40]!r}); give "
                               "an array saved by numpy.save or a CSV of numbers") from None
        raise SymfallError(f"{p} is a CSV of numbers, not a .npy array (no .npy header); name "
                           f"it {p.stem}.csv to read it as a CSV")
    try:
        arr = np.load(p, mmap_mode="r", allow_pickle=False)
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "pickle" in str(exc).lower():
            raise SymfallError(f"{p} holds an array of Python objects (pickled), not numbers; "
                               "symfall reads numeric arrays only (numpy.save of a float "
                               "array)") from None
        raise SymfallError(f"{p} is not a readable .npy array ({exc})") from None
    except (OSError, EOFError) as exc:
        raise SymfallError(f"{p} is not a readable .npy array ({exc})") from None
    if arr.ndim == 2 and arr.shape[0] == 0:
        raise SymfallError(f"{p} holds 0 trajectories (shape {arr.shape}); a trajectory file "
                           "has shape (N,) or (M, N) with M >= 1 trajectories of N steps")
    if arr.ndim in (1, 2) and arr.size == 0:
        raise SymfallError(f"{p} holds 0 samples (shape {arr.shape}); a trajectory file has "
                           "shape (N,) or (M, N) with N >= 1 steps")
    return arr


_TEXT_PROBE = 8192

#: Column names of a CSV that index the samples rather than hold velocities.
_INDEX_COLUMNS = ("step", "n", "t", "time", "t_s")


def _read_csv(p: Path) -> np.ndarray:
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SymfallError(f"cannot read {p}: {exc.strerror or exc}") from None
    from ..series.reading import wide_text_encoding

    wide = wide_text_encoding(raw)
    if wide is not None:
        raise SymfallError(f"{p} looks like {wide} text; save it as UTF-8 (for example 'CSV "
                           "UTF-8' in a spreadsheet, or iconv -t UTF-8) and read that")
    if b"\0" in raw:
        raise SymfallError(f"{p} is binary, not a CSV trajectory")
    numbered = [(i + 1, ln.strip()) for i, ln in
                enumerate(raw.decode("utf-8-sig", errors="replace").splitlines())]
    numbered = [(i, ln) for i, ln in numbered if ln and not ln.startswith("#")]
    lines = [ln for _, ln in numbered]
    if not lines:
        raise SymfallError(f"{p} holds no data")
    delim = "," if "," in lines[0] else (";" if ";" in lines[0] else ("\t" if "\t" in lines[0] else None))
    first = [f.strip() for f in (lines[0].split(delim) if delim else lines[0].split())]
    names = None
    try:
        [float(f) for f in first]
    except ValueError:
        names = first
        lines = lines[1:]
        numbered = numbered[1:]
    try:
        rows = [[float(f) for f in (ln.split(delim) if delim else ln.split())] for ln in lines]
        arr = np.array(rows, dtype=float)
    except ValueError:
        raise SymfallError(_csv_problem(p, numbered, delim, len(first))) from None
    if arr.size == 0:
        raise SymfallError(f"{p} holds no data rows")
    if names is not None:
        if len(names) != arr.shape[1]:
            raise SymfallError(f"{p}: the header names {len(names)} columns, the rows hold {arr.shape[1]}")
        if "v" in names:
            return arr[:, names.index("v")].copy()
        keep = [i for i, name in enumerate(names) if name.lower() not in _INDEX_COLUMNS]
        if not keep:
            raise SymfallError(f"{p} has no velocity column (only {', '.join(names)})")
        arr = arr[:, keep]
    return arr[:, 0].copy() if arr.shape[1] == 1 else arr.T.copy()


def _csv_problem(p: Path, numbered, delim, width: int) -> str:
    """The message for a CSV whose rows are not all numbers of one width: the first bad line."""
    for lineno, line in numbered:
        fields = [f.strip() for f in (line.split(delim) if delim else line.split())]
        bad = next((f for f in fields if not _is_float(f)), None)
        if bad is not None:
            return (f"{p} {_NEITHER}: line {lineno} ({line[:40]!r}) holds {bad[:20]!r}, not a "
                    "number")
        if len(fields) != width:
            return (f"{p}: line {lineno} has {len(fields)} fields, the first line {width}; every "
                    "row of a CSV trajectory holds the same columns")
    return f"{p} {_NEITHER}"


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# --------------------------------------------------------------------------------------------
# Streaming accumulators
# --------------------------------------------------------------------------------------------
@dataclass
class _Moments:
    """(count, mean, M2) with Chan's merge."""

    n: int = 0
    mean: float = 0.0
    m2: float = 0.0

    def add(self, x: np.ndarray) -> None:
        nb = x.size
        if nb == 0:
            return
        mb = float(x.mean())
        m2b = float(np.sum((x - mb) ** 2))
        self.merge(_Moments(nb, mb, m2b))

    def merge(self, o: "_Moments") -> None:
        if o.n == 0:
            return
        if self.n == 0:
            self.n, self.mean, self.m2 = o.n, o.mean, o.m2
            return
        n = self.n + o.n
        delta = o.mean - self.mean
        self.mean += delta * o.n / n
        self.m2 += o.m2 + delta * delta * self.n * o.n / n
        self.n = n

    @property
    def var(self) -> float:
        return self.m2 / self.n if self.n else math.nan


class _RunAccumulator:
    """Everything one trajectory contributes, fed chunk by chunk (state carried across chunks)."""

    def __init__(self, n_total: int, threshold: float, ref: float, windows: int, max_lag: int):
        self.threshold = threshold
        self.ref = ref
        self.max_lag = max_lag
        self.moments = _Moments()
        L = max_lag + 1
        self.lag_sum = np.zeros(L)    # Σ y_n y_{n+k}, y = v − ref
        self.head_sum = np.zeros(L)   # Σ y_n over n with a partner n+k
        self.tail_sum = np.zeros(L)   # Σ y_{n+k}
        self.pairs = np.zeros(L, dtype=np.int64)
        self.carry = np.zeros(0)      # last ≤ max_lag shifted samples of the previous chunk
        self.above = 0
        self.excursions = 0
        self.prev_above = False
        self.pos = 0
        # window edges: window j holds samples [edges[j], edges[j+1])
        self.edges = np.linspace(0, n_total, windows + 1).round().astype(np.int64)
        self.win_moments = [_Moments() for _ in range(windows)]
        self.win_above = np.zeros(windows, dtype=np.int64)

    def feed(self, v: np.ndarray) -> None:
        n = v.size
        if n == 0:
            return
        self.moments.add(v)
        # lag products over [carry, chunk]: only pairs whose later element is in this chunk
        y = v - self.ref
        ext = np.concatenate([self.carry, y])
        c = self.carry.size
        for k in range(self.max_lag + 1):
            lo = max(c, k)  # index in ext of the later element
            if lo >= ext.size:
                continue
            later = ext[lo:]
            earlier = ext[lo - k: ext.size - k]
            self.lag_sum[k] += float(np.dot(earlier, later))
            self.head_sum[k] += float(earlier.sum())
            self.tail_sum[k] += float(later.sum())
            self.pairs[k] += later.size
        self.carry = ext[-self.max_lag:].copy() if self.max_lag else np.zeros(0)
        # excursions
        up = v > self.threshold
        na = int(np.count_nonzero(up))
        self.above += na
        if na:
            starts = np.count_nonzero(up[1:] & ~up[:-1]) + int(up[0] and not self.prev_above)
            self.excursions += int(starts)
        self.prev_above = bool(up[-1])
        # windows
        start, stop = self.pos, self.pos + n
        edges = self.edges
        j0 = int(np.searchsorted(edges, start, side="right")) - 1
        j = max(j0, 0)
        while j < len(self.win_moments) and edges[j] < stop:
            a, b = max(edges[j], start) - start, min(edges[j + 1], stop) - start
            if b > a:
                self.win_moments[j].add(v[a:b])
                self.win_above[j] += int(np.count_nonzero(up[a:b]))
            j += 1
        self.pos = stop

    def gamma(self, mean: float) -> np.ndarray:
        """Σ_pairs (v_n − mean)(v_{n+k} − mean) for each lag (not yet divided by pairs)."""
        mu = mean - self.ref
        return self.lag_sum - mu * (self.head_sum + self.tail_sum) + self.pairs * mu * mu


# --------------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------------
def _f(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _std(x) -> float:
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
    n = row.shape[0]
    for start in range(0, n, chunk):
        block = np.asarray(row[start:start + chunk], dtype=float)
        if not np.all(np.isfinite(block)):
            bad = start + int(np.argmin(np.isfinite(block)))
            raise SymfallError(f"the trajectory has a non-finite value at step {bad}")
        yield block


def _target_cdf_range(target, lo: float, hi: float):
    """Extend [lo, hi] until the target cdf is ≈0 below and ≈1 above (for a cdf target)."""
    width = max(hi - lo, 1e-12)
    for _ in range(60):
        if float(target.cdf(lo)) <= 1e-12:
            break
        lo -= width
        width *= 2
    width = max(hi - lo, 1e-12)
    for _ in range(60):
        if float(target.cdf(hi)) >= 1 - 1e-12:
            break
        hi += width
        width *= 2
    return lo, hi


def pattern_statistics(
    traj,
    threshold: float | None = None,
    target=None,
    windows: int = 9,
    chunk: int = _DEFAULT_CHUNK,
    bins: int = 4096,
    max_lag: int = MAX_LAG,
    threshold_rule: str | None = None,
) -> PatternStatistics:
    """Pattern statistics of a trajectory or an ensemble, in chunks with bounded memory.

    Parameters
    ----------
    traj : array (N,) or (M, N), or a path to a ``.npy`` (memory-mapped) or ``.csv`` file
        Velocities; rows are trajectories (e.g. from different initial values).
    threshold : float, optional
        Split threshold (velocity units); default Otsu's threshold of a ``bins``-bin histogram
        of all samples (pass a model's ``parts.threshold`` to use the data's split).
    target : array or object with ``.cdf``, optional
        The target distribution of W1: a sample, or a distribution such as a
        :class:`symfall.distributions.Superposition`.
    windows : int
        Consecutive windows per trajectory for the long-time spread (default 9, as Figure 11).
    chunk : int
        Samples read at a time (memory is O(chunk + bins), whatever N and M).
    bins : int
        Equal bins of the W1 grid (and of Otsu's histogram).
    max_lag : int
        Largest autocorrelation lag (steps).
    threshold_rule : str, optional
        Recorded label of where ``threshold`` came from (default ``"given"`` or ``"otsu"``).

    Returns
    -------
    PatternStatistics

    Raises
    ------
    SymfallError
        Bad shapes or types, non-finite values, too short a trajectory, bad options.
    """
    arr = _as_2d(traj)
    M, N = arr.shape
    for name, val, least in (("chunk", chunk, 1), ("windows", windows, 1), ("bins", bins, 2),
                             ("max_lag", max_lag, 0)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < least:
            raise SymfallError(f"{name} must be an integer >= {least}, got {val!r}")
    chunk, windows, bins, max_lag = int(chunk), int(windows), int(bins), int(max_lag)
    if M < 1 or N < max_lag + 2:
        raise SymfallError(f"the trajectory needs at least {max_lag + 2} steps, got {N}")
    if windows > N:
        raise SymfallError(f"windows ({windows}) cannot exceed the steps per trajectory ({N})")

    # pass 1: range and finiteness
    lo, hi = math.inf, -math.inf
    for r in range(M):
        for block in _chunks(arr[r], chunk):
            lo, hi = min(lo, float(block.min())), max(hi, float(block.max()))
    ref = float(arr[0, 0])
    span = hi - lo
    if not math.isfinite(span) or (span > 0 and 2 * math.log10(span)
                                   + math.log10(max(M * N, 1)) > 306):
        raise SymfallError(f"the trajectory's range [{lo:.3g}, {hi:.3g}] is too wide for "
                           "double-precision moments: rescale it (another velocity unit)")

    # threshold
    if threshold is None:
        if lo == hi:
            raise SymfallError("the trajectory is constant: there is no split threshold")
        edges = np.linspace(lo, hi, bins + 1)
        counts = np.zeros(bins, dtype=np.int64)
        for r in range(M):
            for block in _chunks(arr[r], chunk):
                counts += np.histogram(block, bins=edges)[0]
        threshold = _otsu_from_histogram(counts, edges)
        rule = threshold_rule or "otsu"
    else:
        try:
            threshold = float(threshold)
        except (TypeError, ValueError):
            raise SymfallError(f"threshold must be a number, got {threshold!r}") from None
        if not math.isfinite(threshold):
            raise SymfallError(f"threshold must be finite, got {threshold}")
        rule = threshold_rule or "given"

    # pass 2: moments, lags, excursions, windows
    pooled = _Moments()
    accs = []
    for r in range(M):
        acc = _RunAccumulator(N, threshold, ref, windows, max_lag)
        for block in _chunks(arr[r], chunk):
            acc.feed(block)
        pooled.merge(acc.moments)
        accs.append(acc)
    mean, var = pooled.mean, pooled.var
    gam = sum(a.gamma(mean) for a in accs) / sum(a.pairs for a in accs)
    acf = tuple(float(x) for x in (gam / gam[0] if gam[0] > 0 else np.full_like(gam, np.nan)))
    above = sum(a.above for a in accs)
    excursions = sum(a.excursions for a in accs)
    total = M * N

    run_means = np.array([a.moments.mean for a in accs])
    run_vars = np.array([a.moments.var for a in accs])
    run_shares = np.array([a.above / N for a in accs])
    run_lag1 = np.empty(M)
    for i, a in enumerate(accs):
        g = a.gamma(a.moments.mean) / a.pairs
        run_lag1[i] = g[1] / g[0] if max_lag >= 1 and g[0] > 0 else math.nan
    wm = np.array([[m.mean for m in a.win_moments] for a in accs])
    wv = np.array([[m.var for m in a.win_moments] for a in accs])
    ws = np.array([a.win_above / np.diff(a.edges) for a in accs])
    window_spread = {"mean": _std(wm), "variance": _std(wv), "share_above": _std(ws)}
    run_spread = None
    if M >= 2:
        run_spread = {"mean": _std(run_means), "variance": _std(run_vars),
                      "share_above": _std(run_shares), "lag1": _std(run_lag1)}

    # pass 3: W1 on a fixed grid
    w1 = width = None
    if target is not None:
        if hasattr(target, "cdf"):
            glo, ghi = _target_cdf_range(target, lo, hi)
            sample = None
        else:
            sample = np.asarray(target, dtype=float).ravel()
            if sample.size == 0 or not np.all(np.isfinite(sample)):
                raise SymfallError("the W1 target sample must be non-empty and finite")
            glo, ghi = min(lo, float(sample.min())), max(hi, float(sample.max()))
        if ghi <= glo:
            ghi = glo + 1.0
        edges = np.linspace(glo, ghi, bins + 1)
        counts = np.zeros(bins, dtype=np.int64)
        for r in range(M):
            for block in _chunks(arr[r], chunk):
                counts += np.histogram(block, bins=edges)[0]
        F = np.concatenate([[0.0], np.cumsum(counts) / total])
        if sample is None:
            G = np.clip(np.asarray(target.cdf(edges), dtype=float).ravel(), 0.0, 1.0)
            if G.shape != edges.shape or not np.all(np.isfinite(G)):
                raise SymfallError("the W1 target's cdf must return finite values")
        else:
            G = np.concatenate([[0.0], np.cumsum(np.histogram(sample, bins=edges)[0]) / sample.size])
        h = np.abs(F - G)
        width = float(edges[1] - edges[0])
        w1 = float(np.sum(0.5 * (h[1:] + h[:-1])) * width)

    return PatternStatistics(
        runs=M, steps=N, threshold=float(threshold), threshold_rule=rule,
        mean=float(mean), variance=float(var), acf=acf,
        share_above=above / total,
        excursion_rate=1000.0 * excursions / total,
        excursion_mean_duration=above / excursions if excursions else math.nan,
        excursions=int(excursions),
        w1=w1, w1_bin_width=width, windows=windows,
        window_means=wm, window_variances=wv, window_shares=ws, window_spread=window_spread,
        run_means=run_means, run_variances=run_vars, run_shares=run_shares, run_lag1=run_lag1,
        run_spread=run_spread,
    )
