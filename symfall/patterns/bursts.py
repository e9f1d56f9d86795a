r"""Bursts robust to tracking noise: hysteresis about the split and a minimum dwell.

The paper's sudden accelerations are level shifts: the ball leaves the slow level for the fast
one for tens of steps.  Counted as maximal runs of samples above one threshold (the *plain*
statistic, :func:`symfall.patterns.dwell.runs`), every time the tracking noise carries a sample
across the threshold while the velocity is near it starts a new "burst": on a motion whose
switches take a fraction of a second, 0.1 px of white position noise (σ_e ≈ 0.044 cm/s at
0.0125 cm/px and 50 frames/s) raises the plain rate by 40–70 % and cuts the mean duration by
as much (docs/paper.md §7 has the measurements).  The statistic defined here is the one the
report, ``symfall patterns`` and the campaigns report as *the* burst rate and duration.

Definition (:func:`burst_runs`), on one trajectory v_0 … v_{N−1} [velocity units] with the
split threshold u, the band h ≥ 0 [velocity units] and the minimum dwell d ≥ 1 [steps]:

1. **Hysteresis.**  The raw state s_n ∈ {quiet, burst} starts on the side of u where v_0 lies
   (s_0 = [v_0 > u]); it enters a burst at a sample with v_n > u + h and leaves it at a sample
   with v_n ≤ u − h; in between (|v_n − u| within the band) it keeps its state.
2. **Minimum dwell.**  A run of the raw state shorter than d steps (after the first run) does
   not change the state: it is merged into the run before it.  Equivalently, a change of state
   is accepted once the new raw state has held for d steps, and dated back to its first step.
3. A *burst* is a maximal run of the accepted burst state, its duration its number of samples;
   a *gap* a maximal quiet run between two bursts.

With h = 0 and d = 1 this is the plain statistic exactly (the state is [v_n > u]).  The band is
tied to the noise sd of the velocity reading, h = :data:`BAND_SIGMAS` σ_e (σ_e from the fit's
tracking-noise record, :func:`velocity_noise_sd`: σ on a velocity reading; σ_pos/(√2 dt) on
differenced positions), so that noise alone crosses the band with probability ≈ 2 % a step,
and d = :data:`MIN_DWELL` steps asks three such crossings in a row.  The data and a simulation
are compared in observation space: the simulation is first read as the data were
(:func:`observe`: the fitted tracking noise added with its seed), then given the same
statistic, band and dwell.

Units and conventions: durations in steps (samples); the rate in bursts per 1000 steps,
censored bursts (cut by either end of a trajectory) counted, as the plain excursion rate
counts them; the mean duration is (samples in bursts)/(bursts), censored bursts included, as
the pattern statistics' excursion mean duration; the ``durations`` and ``gaps`` samples leave
the censored first and last runs out, as :func:`symfall.patterns.dwell.dwell_times`.  Several
trajectories (rows of an array, or a list) are pooled: their bursts together over their steps
together; no run spans two trajectories.  A trajectory is read in chunks: the hysteresis state
and the open run are carried across chunks, so memory is O(chunk + runs), not O(steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..checks import finite_number
from ..errors import SymfallError

__all__ = ["BAND_SIGMAS", "MIN_DWELL", "BURST_KEYS", "Bursts", "burst_runs", "burst_summary",
           "check_burst_options",
           "robust_band", "velocity_noise_sd", "reading_noise", "reading_scale", "observe",
           "observe_stream"]

#: The hysteresis band in units of the velocity reading's noise sd σ_e.
BAND_SIGMAS: float = 2.0
#: The minimum dwell [steps]: a change of state shorter than this is not a change.
MIN_DWELL: int = 3
#: The keys of :meth:`Bursts.to_dict`, as the pattern statistics report them.
BURST_KEYS: tuple[str, ...] = ("burst_rate_per_1000_steps", "burst_mean_duration_steps", "bursts",
                               "burst_share", "burst_band", "burst_min_dwell")
_CHUNK = 1 << 20


@dataclass(frozen=True)
class Bursts:
    """The bursts of one trajectory or several (module docstring for the definition).

    Attributes
    ----------
    threshold, band : the split u and the band h [velocity units].
    min_dwell : d [steps].
    steps : samples, all trajectories together.
    count : bursts, censored ones included.
    burst_steps : samples in the burst state.
    durations, gaps : the uncensored bursts' and gaps' lengths [steps].
    """

    threshold: float
    band: float
    min_dwell: int
    steps: int
    count: int
    burst_steps: int
    durations: np.ndarray = field(repr=False)
    gaps: np.ndarray = field(repr=False)

    @property
    def rate(self) -> float:
        """Bursts per 1000 steps (NaN for no steps)."""
        return 1000.0 * self.count / self.steps if self.steps else math.nan

    @property
    def mean_duration(self) -> float:
        """(samples in bursts)/(bursts) [steps]; NaN without a burst."""
        return self.burst_steps / self.count if self.count else math.nan

    @property
    def share(self) -> float:
        """The share of samples in the burst state."""
        return self.burst_steps / self.steps if self.steps else math.nan

    def to_dict(self) -> dict[str, Any]:
        """The keys the pattern statistics report (NaN as None)."""
        return burst_summary(self.band, self.min_dwell, self.steps, self.count,
                             self.burst_steps)


def burst_summary(band: float, min_dwell: int, steps: int, count: int,
                  burst_steps: int) -> dict[str, Any]:
    """:data:`BURST_KEYS` of ``count`` bursts holding ``burst_steps`` of ``steps`` samples
    (rate per 1000 steps, mean duration [steps], share; None where undefined); the C pass's
    counts (:mod:`symfall.patterns.cstats`) and :class:`Bursts` are summarised by this one
    function."""
    return {"burst_rate_per_1000_steps": 1000.0 * count / steps if steps else None,
            "burst_mean_duration_steps": burst_steps / count if count else None,
            "bursts": int(count), "burst_share": burst_steps / steps if steps else None,
            "burst_band": float(band), "burst_min_dwell": int(min_dwell)}


def _rows(v):
    """The trajectories of ``v``: a 1-d array, the rows of a 2-d one, or the items of a list."""
    if isinstance(v, np.ndarray) or not isinstance(v, (list, tuple)):
        a = v if isinstance(v, np.ndarray) else np.asarray(v, dtype=float)
        if a.ndim == 1:
            return [a]
        if a.ndim == 2:
            return list(a)
        raise SymfallError(f"the trajectory must have shape (N,) or (M, N), got {a.shape}")
    return [np.asarray(x, dtype=float).ravel() for x in v]


def _raw_runs(row, threshold: float, band: float, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """(lengths, states) of the hysteresis state's maximal runs over one trajectory, read in
    chunks with the state and the open run carried."""
    lengths: list[np.ndarray] = []
    states: list[np.ndarray] = []
    state = None          # the raw state after the last sample read
    open_len = 0          # the open run's length so far (its state is ``state``)
    up, down = threshold + band, threshold - band
    for start in range(0, row.shape[0], chunk):
        x = np.asarray(row[start:start + chunk], dtype=float)
        if not np.all(np.isfinite(x)):
            bad = start + int(np.argmin(np.isfinite(x)))
            raise SymfallError(f"the trajectory has a non-finite value at step {bad}")
        if state is None:
            state = bool(x[0] > threshold)
        decided = np.where(x > up, 1, np.where(x <= down, 0, -1)).astype(np.int8)
        last = np.maximum.accumulate(np.where(decided >= 0, np.arange(x.size), -1))
        s = np.where(last >= 0, decided[np.maximum(last, 0)], int(state)).astype(bool)
        edges = np.flatnonzero(s[1:] != s[:-1]) + 1
        starts = np.r_[0, edges]
        runs = np.diff(np.r_[starts, x.size])
        if bool(s[0]) == state:      # the first run continues the open one
            runs[0] += open_len
        else:                        # the open run ended with the last chunk
            lengths.append(np.array([open_len]))
            states.append(np.array([state]))
        lengths.append(runs[:-1])
        states.append(s[starts[:-1]])
        open_len, state = int(runs[-1]), bool(s[-1])
    if state is not None:
        lengths.append(np.array([open_len]))
        states.append(np.array([state]))
    if not lengths:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    L = np.concatenate(lengths).astype(np.int64)
    U = np.concatenate(states).astype(bool)
    keep = L > 0
    return L[keep], U[keep]


def _accepted(L: np.ndarray, U: np.ndarray, min_dwell: int) -> tuple[np.ndarray, np.ndarray]:
    """The runs after the minimum dwell: a raw run shorter than ``min_dwell`` (not the first)
    takes the state before it; consecutive runs of one state merged."""
    if L.size == 0:
        return L, U
    long = L >= min_dwell
    long[0] = True
    last_long = np.maximum.accumulate(np.where(long, np.arange(L.size), 0))
    A = U[last_long]
    starts = np.r_[0, np.flatnonzero(A[1:] != A[:-1]) + 1]
    return np.add.reduceat(L, starts), A[starts]


def check_burst_options(threshold, band, min_dwell) -> tuple[float, float, int]:
    """(u, h, d) checked: a finite threshold, a finite band ≥ 0, a dwell that is an integer
    ≥ 1; SymfallError (one line) otherwise."""
    threshold = finite_number(threshold, "threshold")
    band = finite_number(band, "the burst band")
    if band < 0:
        raise SymfallError(f"the burst band must be >= 0, got {band!r}")
    if isinstance(min_dwell, bool) or not isinstance(min_dwell, (int, np.integer)) \
            or min_dwell < 1:
        raise SymfallError(f"the minimum dwell must be an integer >= 1 step, got {min_dwell!r}")
    return float(threshold), float(band), int(min_dwell)


def burst_runs(v, threshold: float, band: float = 0.0, min_dwell: int = 1,
               chunk: int = _CHUNK) -> Bursts:
    """The bursts of ``v`` (one trajectory (N,), rows of (M, N), or a list of arrays) about the
    split ``threshold`` with the hysteresis ``band`` h [velocity units] and the minimum dwell
    ``min_dwell`` d [steps] (module docstring): ``band=0, min_dwell=1`` is the plain statistic;
    the robust one is ``band=robust_band(σ_e), min_dwell=MIN_DWELL``.

    Returns :class:`Bursts` (``rate`` per 1000 steps, ``mean_duration`` [steps], the
    uncensored ``durations`` and ``gaps``); SymfallError for a non-finite threshold or value,
    a negative band or a dwell that is not an integer ≥ 1.
    """
    threshold, band, min_dwell = check_burst_options(threshold, band, min_dwell)
    chunk = max(int(chunk), 1)
    steps = count = in_burst = 0
    durations, gaps = [], []
    for row in _rows(v):
        L, U = _accepted(*_raw_runs(row, threshold, band, chunk), int(min_dwell))
        steps += int(L.sum())
        count += int(U.sum())
        in_burst += int(L[U].sum())
        inner = slice(1, max(L.size - 1, 1))
        durations.append(L[inner][U[inner]])
        gaps.append(L[inner][~U[inner]])
    cat = (lambda xs: np.concatenate(xs).astype(np.int64) if xs else np.zeros(0, np.int64))
    return Bursts(float(threshold), float(band), int(min_dwell), steps, count, in_burst,
                  cat(durations), cat(gaps))


def robust_band(noise_sd: float) -> float:
    """The hysteresis band h = :data:`BAND_SIGMAS` σ_e [velocity units] of a reading whose
    velocity noise has the sd ``noise_sd`` (:func:`velocity_noise_sd`)."""
    sd = finite_number(noise_sd, "the velocity noise sd")
    if sd < 0:
        raise SymfallError(f"the velocity noise sd must be >= 0, got {noise_sd!r}")
    return BAND_SIGMAS * sd


def _record(model) -> Mapping | None:
    """The model's ``tracking_noise`` record (a :class:`symfall.Model` or its dict)."""
    if isinstance(model, Mapping):
        rec = model.get("tracking_noise")
    else:
        rec = getattr(model, "tracking_noise", None)
        if rec is None:
            rec = (getattr(model, "extra", None) or {}).get("tracking_noise")
    return rec if isinstance(rec, Mapping) else None


def reading_noise(model, dt: float | None = None) -> dict:
    """How the model's data were read and how noisy: {"observed": "velocity" or "position",
    "sigma": σ [the reading's unit: velocity, or length for positions], "velocity_sd": σ_e
    [velocity units], "dt": dt [s] or None}.

    σ_e is σ √S_vv, S the noise's shape the fit recorded (1 for a velocity reading; 1/(2dt²)
    for centrally differenced positions, i.e. σ_e = σ_pos/(√2 dt)); without a record, or a fit
    with ``--tracking-noise none``, σ = σ_e = 0.
    """
    rec = _record(model)
    if rec is None or rec.get("method") == "none" or rec.get("sigma") is None:
        return {"observed": (rec or {}).get("observed", "velocity"), "sigma": 0.0,
                "velocity_sd": 0.0, "dt": dt}
    sigma = finite_number(rec["sigma"], "the tracking noise's sigma")
    observed = rec.get("observed", "velocity")
    shape = rec.get("shape") if isinstance(rec.get("shape"), Mapping) else {}
    if observed == "position":
        svv = shape.get("v_v")
        if svv is None:
            if dt is None:
                raise SymfallError("the position noise's velocity sd needs the time step dt")
            svv = 1.0 / (2.0 * dt * dt)
        if dt is None:
            dt = 1.0 / math.sqrt(2.0 * float(svv))
        return {"observed": "position", "sigma": sigma,
                "velocity_sd": sigma * math.sqrt(float(svv)), "dt": float(dt)}
    return {"observed": "velocity", "sigma": sigma, "velocity_sd": sigma, "dt": dt}


def velocity_noise_sd(model, dt: float | None = None) -> float:
    """σ_e [velocity units], the sd of the velocity reading's tracking noise
    (:func:`reading_noise`)."""
    return float(reading_noise(model, dt)["velocity_sd"])


def observe(traj, noise: Mapping, seed) -> np.ndarray:
    """The simulated velocities ``traj`` ((N,) or (M, N)) read as the data were: white noise of
    sd σ added (a velocity reading), or white position noise of sd σ [length] differenced
    centrally, (m_{n+1} − m_{n−1})/(2 dt), added (positions); ``noise`` is
    :func:`reading_noise`'s dict.  ``seed`` seeds a PCG64 generator (an int or a
    ``numpy.random.SeedSequence``): the same seed, the same numbers.  σ = 0 returns a copy."""
    x = np.array(traj, dtype=float)
    sigma = float(noise.get("sigma") or 0.0)
    if sigma == 0.0:
        return x
    rng = np.random.Generator(np.random.PCG64(seed))
    flat = np.atleast_2d(x)
    if noise.get("observed") == "position":
        dt = noise.get("dt")
        if dt is None or not dt > 0:
            raise SymfallError("reading a simulation as differenced positions needs dt > 0")
        m = sigma * rng.standard_normal((flat.shape[0], flat.shape[1] + 2))
        flat = flat + (m[:, 2:] - m[:, :-2]) / (2.0 * float(dt))
    else:
        flat = flat + sigma * rng.standard_normal(flat.shape)
    return flat.reshape(x.shape)


def _polar_normals(gen: np.random.Generator, n: int) -> np.ndarray:
    """n standard normals by Marsaglia's polar method on ``gen``'s doubles, pair by pair
    (x = 2u − 1, y = 2u′ − 1, kept when 0 < q = x² + y² < 1; then x f, y f with
    f = √(−2 ln q / q)): the C pass's normals (``symfall_stats_normal``), bit for bit up to
    the last ulp of the logarithm."""
    out: list[np.ndarray] = []
    have = 0
    while have < n:
        k = max((n - have + 1) // 2 * 13 // 10 + 8, 16)  # pairs: 21.5 % are rejected
        u = gen.random(2 * k).reshape(k, 2)
        x, y = 2.0 * u[:, 0] - 1.0, 2.0 * u[:, 1] - 1.0
        q = x * x + y * y
        ok = (q < 1.0) & (q != 0.0)
        x, y, q = x[ok], y[ok], q[ok]
        f = np.sqrt(-2.0 * np.log(q) / q)
        pairs = np.column_stack([x * f, y * f]).ravel()
        out.append(pairs)
        have += pairs.size
    return np.concatenate(out)[:n]


def observe_stream(v, noise: Mapping | None, gen: np.random.Generator) -> np.ndarray:
    """One simulated trajectory ``v`` (N,) read as the data were, the way the C statistics read
    it (:data:`symfall.patterns.cstats.BURSTS`): the reading noise of :func:`reading_noise`'s
    dict ``noise`` (None or σ = 0: none) with its normals by the polar method from ``gen`` (the
    trajectory's reading-noise stream, :func:`symfall.simulation.streams.
    observation_generators`); white noise of sd σ, or white position noise of sd σ [length]
    differenced centrally, (z_{n+1} − z_{n−1}) σ/(2 dt).  :func:`observe` is the same reading
    with numpy's normals (the report's).  A call reads the stream from a trajectory's start, as
    the C pass does (it draws ahead of what it uses: the stream is the trajectory's own)."""
    x = np.array(v, dtype=float).ravel()
    observed, sigma, scale = reading_scale(noise)
    if observed == "position":
        z = _polar_normals(gen, x.size + 2)
        return x + sigma * (z[2:] - z[:-2]) * scale
    if observed == "velocity":
        return x + sigma * _polar_normals(gen, x.size)
    return x


def reading_scale(noise: Mapping | None) -> tuple[str | None, float, float]:
    """(how the noise enters: "velocity", "position" or None for no noise, σ, the scale of a
    position noise's central difference 1/(2 dt) [1/s], else 1) of :func:`reading_noise`'s dict
    ``noise``; SymfallError for differenced positions without dt > 0."""
    sigma = float((noise or {}).get("sigma") or 0.0)
    if sigma == 0.0:
        return None, 0.0, 0.0
    if noise.get("observed") == "position":
        dt = noise.get("dt")
        if dt is None or not dt > 0:
            raise SymfallError("reading a simulation as differenced positions needs dt > 0")
        return "position", sigma, 1.0 / (2.0 * float(dt))
    return "velocity", sigma, 1.0
