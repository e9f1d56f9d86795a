r"""The time grid of a velocity series: increasing time, the median step, jitter, gaps, resampling.

Time is in seconds.  Within each trajectory time must strictly increase; the time step dt [s] is
the median of the raw steps, and the jitter the largest relative deviation of a step from dt.
Sampling whose jitter exceeds :data:`JITTER_TOLERANCE` (1 %) is resampled linearly onto the median
step, unless a gap is longer than ``max_gap`` median steps (default :data:`symfall.vocabulary.MAX_GAP_STEPS`) or the
resampled series would not fit in memory; both are refused before anything is allocated.  With
``split_gaps`` a gap longer than ``max_gap`` steps splits its trajectory in two instead
(:func:`split_long_gaps`): resampling never fills it, and never bridges two trajectories.
"""

from __future__ import annotations

import math
import sys
import warnings
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..inputs import check_memory
from ..vocabulary import MAX_GAP_STEPS
from .columns import group_advice

__all__ = [
    "JITTER_TOLERANCE",
    "check_max_gap",
    "trajectory_slices",
    "time_steps",
    "median_step",
    "check_gaps",
    "split_long_gaps",
    "trajectory_records",
    "resample_jittered",
]

#: Largest relative deviation of a time step from the median step still taken as uniform (1 %).
JITTER_TOLERANCE: float = 0.01


#: Bytes the resampler holds per resampled sample (t, v, group index; the parts and the whole).
_RESAMPLE_BYTES_PER_SAMPLE = 48


def check_max_gap(max_gap) -> float:
    """``max_gap`` as a float > 0 (inf allowed), default :data:`MAX_GAP_STEPS`."""
    if max_gap is None:
        return float(MAX_GAP_STEPS)
    try:
        value = float(max_gap)
    except (TypeError, ValueError, OverflowError):  # (an integer beyond the doubles)
        value = math.nan
    if isinstance(max_gap, bool) or not value > 0:
        raise SymfallError(f"max_gap (--max-gap) must be a number of time steps > 0, got {max_gap!r}")
    return value


def trajectory_slices(gidx: np.ndarray) -> list[slice]:
    """One slice per run of equal trajectory indices (the trajectories, contiguous)."""
    edges = np.flatnonzero(np.diff(gidx)) + 1
    bounds = [0, *edges.tolist(), gidx.size]
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def time_steps(t: np.ndarray, rows: np.ndarray, segs: Sequence[slice], groups: Sequence[str],
               where: str, tname: str, advice: dict) -> list[np.ndarray]:
    """The time steps [s] of each trajectory; refuses time that does not strictly increase, and
    a step too large for a float (two times of opposite sign near ±1.8e308)."""
    steps = []
    for k, s in enumerate(segs):
        with np.errstate(over="ignore"):
            d = np.diff(t[s])
        if d.size and not np.isfinite(d).all():
            i = int(np.flatnonzero(~np.isfinite(d))[0])
            raise SymfallError(
                f"{where}: the time step from {t[s][i]:g} s to {t[s][i + 1]:g} s in column "
                f"{tname!r} at data row {int(rows[s][i + 1]) + 1} is too large for a float; "
                "give the time in a unit that keeps it below 1e154 s")
        if d.size and (d <= 0).any():
            i = int(np.flatnonzero(d <= 0)[0])
            g = f" in group {groups[k]!r}" if groups else ""
            row = int(rows[s][i + 1]) + 1
            chosen = (" (taken as the time by default; pick another with --time-col)"
                      if advice.get("time_default") else "")
            hint = "" if groups else group_advice(advice.get("other_columns", ()))
            raise SymfallError(
                f"{where}: time is not increasing{g}: column {tname!r}{chosen} goes from "
                f"{t[s][i]:g} s to {t[s][i + 1]:g} s at data row {row}{hint}"
            )
        steps.append(d)
    return steps


def median_step(steps: Sequence[np.ndarray], v: np.ndarray, where: str) -> tuple[float, float]:
    """(dt [s], jitter): the median step and the largest relative deviation from it.

    Refuses a series with no time step, or whose velocity is constant.
    """
    all_steps = steps[0] if len(steps) == 1 else np.concatenate(steps)
    if all_steps.size == 0:
        raise SymfallError(f"{where}: every trajectory has a single sample; no time step")
    if np.ptp(v) == 0:
        raise SymfallError(f"{where}: the velocity is constant (v = {v[0]:g}); there is nothing to fit")
    dt = float(np.median(all_steps))
    check_time_step(dt, where)
    # max |d − dt| from the extreme steps: rounded subtraction is monotone, so this is the
    # same number as the maximum over every step
    jitter = max(float(all_steps.max()) - dt, dt - float(all_steps.min())) / dt
    return dt, jitter


#: The range of time steps [s] the fit computes with: per-second rates divide by dt², which must
#: be a normal float (neither underflow to 0 nor overflow to infinity).
MIN_TIME_STEP = math.sqrt(sys.float_info.min)
MAX_TIME_STEP = math.sqrt(sys.float_info.max)


def check_time_step(dt: float, where: str) -> float:
    """Refuse (one line) a time step whose square underflows or overflows (see
    :data:`MIN_TIME_STEP`, :data:`MAX_TIME_STEP`): the fit's rates per second and per second²
    (λ/dt, ω²/dt²) would be infinite or a division by zero."""
    if not MIN_TIME_STEP <= dt <= MAX_TIME_STEP:
        which, verb = ("small", "underflows") if dt < MIN_TIME_STEP else ("large", "overflows")
        raise SymfallError(
            f"{where}: the time step {dt:g} s is too {which} to compute with: its square {verb} "
            f"a float (time steps must lie between {MIN_TIME_STEP:.2g} s and "
            f"{MAX_TIME_STEP:.2g} s); give the time in another unit")
    return dt


def per_second(value: float | None, dt: float, power: int, what: str) -> float | None:
    """``value`` [per step^power] in per second^power (``value / dt**power``; None stays None).

    Refuses (one line) a result that is not a finite number, naming ``what``: the model file
    and the report hold only finite numbers.
    """
    if value is None:
        return None
    with np.errstate(all="ignore"):
        out = float(value) / float(dt) ** power if dt > 0 else math.inf
    if not math.isfinite(out):
        unit = "s" if power == 1 else f"s^{power}"
        raise SymfallError(f"{what} = {value:g} per step is not a finite number per {unit} with "
                           f"the time step {dt:g} s; give the time in another unit")
    return out


def check_gaps(where, steps, rows, segs, groups, dt, max_gap, tname) -> None:
    """Refuse the first time step longer than ``max_gap`` median steps ``dt`` (``steps``: the
    time steps of each trajectory, already computed)."""
    for k, (s, d) in enumerate(zip(segs, steps)):
        long = np.flatnonzero(d > max_gap * dt)
        if not long.size:
            continue
        i = int(long[0])
        gap = float(d[i])
        n_steps = gap / dt
        more = f" (and {long.size - 1} more)" if long.size > 1 else ""
        g = f" in group {groups[k]!r}" if groups else ""
        row = int(rows[s][i + 1]) + 1
        least = math.ceil(n_steps) if math.isfinite(n_steps) else n_steps
        raise SymfallError(
            f"{where}: a gap of {gap:g} s ({n_steps:.3g} steps of {dt:g} s) in the time column "
            f"{tname!r}{g} before data row {row}{more}, longer than the {max_gap:g} steps the "
            f"resampler fills; pass --split-gaps to cut the trajectory in two there, or "
            f"--max-gap STEPS (at least {least}) to resample over it with interpolated samples"
        )


def split_long_gaps(t, gidx, segs, steps, groups, dt: float, max_gap: float):
    """(trajectory index, labels, splits): each trajectory cut at every time step longer than
    ``max_gap`` median steps ``dt`` [s].  The pieces of trajectory ``L`` are ``L#1``, ``L#2``, …
    (``1``, ``2``, … without a group column); ``splits`` has one entry per trajectory cut:
    ``{"group", "gaps_s", "gaps_steps", "into"}`` (empty when nothing was cut)."""
    new_g, labels, splits = [], [], []
    for k, (s, d) in enumerate(zip(segs, steps)):
        own = groups[k] if groups else ""
        long = np.flatnonzero(d > max_gap * dt)
        if not long.size:
            new_g.append(np.full(s.stop - s.start, len(labels), dtype=np.int64))
            labels.append(own)
            continue
        bounds = [0, *(long + 1).tolist(), s.stop - s.start]
        into = [f"{own}#{i + 1}" if own else str(i + 1) for i in range(len(bounds) - 1)]
        for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
            new_g.append(np.full(b - a, len(labels) + i, dtype=np.int64))
        labels.extend(into)
        splits.append({"group": own if groups else None, "gaps_s": [float(d[i]) for i in long],
                       "gaps_steps": [float(d[i] / dt) for i in long], "into": into})
    if not splits:
        return gidx, tuple(groups), []
    return np.concatenate(new_g), tuple(labels), splits


def trajectory_records(t, segs, steps, groups, dt: float) -> list[dict]:
    """Per trajectory, as read (before resampling): ``group``, ``rows``, ``start_s``,
    ``end_s``, ``gaps`` (steps more than 1 % longer than ``dt``), ``missing`` (the samples a
    uniform step would have there) and ``longest_gap_steps``."""
    out = []
    for k, (s, d) in enumerate(zip(segs, steps)):
        long = d[d > (1 + JITTER_TOLERANCE) * dt]
        out.append({"group": groups[k] if groups else None, "rows": int(s.stop - s.start),
                    "start_s": float(t[s.start]), "end_s": float(t[s.stop - 1]),
                    "gaps": int(long.size),
                    "missing": int(np.sum(np.maximum(np.round(long / dt) - 1, 0))),
                    "longest_gap_steps": float(d.max() / dt) if d.size else 0.0})
    return out


def _jitter_text(where: str, jitter: float, dt: float) -> str:
    """``{where}: sampling is not uniform (…)``, the start of the jitter messages."""
    return (f"{where}: sampling is not uniform (a step deviates {100 * jitter:.3g}% from the "
            f"median step {dt:g} s, more than {100 * JITTER_TOLERANCE:g}%)")


def _uneven_text(where: str, steps, dt: float, jitter: float) -> str:
    """What is uneven in the sampling: frames missing (every step a whole number of median
    steps, within 1 %) or a jitter (:func:`_jitter_text`)."""
    d = np.concatenate([np.asarray(x, dtype=float) for x in steps]) / dt if len(steps) else \
        np.zeros(0)
    whole = np.round(d)
    if d.size and np.all(whole >= 1) and np.all(np.abs(d - whole) <= JITTER_TOLERANCE):
        missing, gaps = int(np.sum(whole - 1)), int(np.sum(whole > 1))
        return (f"{where}: {missing} frame(s) missing in {gaps} gap(s) (the longest "
                f"{int(whole.max())} steps of the median step {dt:g} s)")
    return _jitter_text(where, jitter, dt)


def _resample_onto(t, v, segs, dt, where):
    """Each trajectory interpolated linearly onto t₀ + dt·i: (t, v, trajectory index)."""
    spans = [float(np.floor((t[s][-1] - t[s][0]) / dt * (1 + 1e-12))) + 1 for s in segs]
    total = sum(spans)
    check_memory(_RESAMPLE_BYTES_PER_SAMPLE * total,
                 f"{where}: resampling onto the median step {dt:g} s ({total:.4g} samples)")
    lengths = [int(m) for m in spans]
    new_t, new_v, new_g = [], [], []
    for k, s in enumerate(segs):
        ts, vs = t[s], v[s]
        m = lengths[k]
        grid = ts[0] + dt * np.arange(m)
        new_t.append(grid)
        new_v.append(np.interp(grid, ts, vs))
        new_g.append(np.full(m, k, dtype=np.int64))
    return np.concatenate(new_t), np.concatenate(new_v), np.concatenate(new_g)


def resample_jittered(t, v, gidx, *, steps, rows, segs, groups, dt: float, jitter: float,
                      resample: bool, max_gap: float, where: str, tname: str):
    """(t, v, trajectory index, resampled): the series as is when its jitter is within 1 %, else
    resampled onto the median step dt [s] with a warning (refused when ``resample`` is False or
    a gap is longer than ``max_gap`` steps).  The warning names the caller's caller."""
    if not jitter > JITTER_TOLERANCE:
        return t, v, gidx, False
    what = _uneven_text(where, steps, dt, jitter)
    if not resample:
        raise SymfallError(f"{what}; drop --no-resample to resample it")
    check_gaps(where, steps, rows, segs, groups, dt, max_gap, tname)
    before = t.size
    t, v, gidx = _resample_onto(t, v, segs, dt, where)
    warnings.warn(f"{what}: resampled linearly onto the median step ({t.size - before} "
                  "sample(s) filled in)", stacklevel=3)
    return t, v, gidx, True
