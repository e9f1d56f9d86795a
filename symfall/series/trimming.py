r"""Dropping the release transient at the start of each trajectory (``--trim auto|SECONDS``).

A ball released from rest accelerates to its terminal regime; those first samples are not the
stationary regime the soft-Lasso model assumes.  ``trim=SECONDS`` drops the first SECONDS of
every trajectory (t < t₀ + SECONDS); a trim not shorter than a trajectory is refused.

``trim="auto"`` finds, in each trajectory of m samples, the first sample of the steady regime:

1. the steady level and spread from the second half of the trajectory, robustly: its median
   v̂ and s = 1.4826 · MAD (the standard deviation for Gaussian fluctuations, insensitive to the
   few samples of a burst);
2. the running median of the velocity over a centred window of W = clip(⌊m/50⌋, 5, 51)
   samples (W odd; shorter at the very start);
3. the transient ends at the first sample n ≤ m/2 whose running median lies within
   :data:`TRIM_BAND` · s of v̂ (the band of the steady fluctuations); samples before n are
   dropped.  A trajectory whose running median does not reach the band in its first half is
   kept whole, with a warning (trim it by hand).

The running median makes the rule robust to the noise (one wild sample cannot end or prolong
the transient) and, being centred, has no lag on a monotone approach.  The record (per
trajectory: label, samples and seconds dropped, whether the band was reached) becomes
``Series.input["trim"]`` and the model file's ``data.input.trim``; the stationarity diagnostic
of the fit runs on what is left.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from ..errors import SymfallError

__all__ = ["TRIM_BAND", "parse_trim", "steady_start", "trim_series", "trim_line"]

#: Half-width of the steady band, in robust standard deviations s of the second half.
TRIM_BAND: float = 1.0
_WINDOW = (5, 51)


def parse_trim(trim) -> str | float | None:
    """``--trim``: None (or ``"none"``, 0), ``"auto"``, or a number of seconds ≥ 0 (float)."""
    if trim is None or (isinstance(trim, str) and trim.strip().lower() in ("", "none", "off")):
        return None
    if isinstance(trim, str) and trim.strip().lower() == "auto":
        return "auto"
    text = trim.strip().rstrip("s").strip() if isinstance(trim, str) else trim
    try:
        value = float(text)
    except (TypeError, ValueError, OverflowError):  # (an integer beyond the doubles)
        value = math.nan
    if isinstance(trim, bool) or not (math.isfinite(value) and value >= 0):
        raise SymfallError(f"--trim takes auto or a number of seconds >= 0, got {trim!r}")
    return value if value > 0 else None


def _running_median(v: np.ndarray, width: int, last: int) -> np.ndarray:
    """Median of v over the window centred on each sample 0 … last (clipped at the start)."""
    h = width // 2
    stop = min(v.size, last + h + 1)
    out = np.empty(min(last + 1, v.size))
    for c in range(min(h, out.size)):
        out[c] = np.median(v[: c + h + 1])
    if out.size > h:
        windows = np.lib.stride_tricks.sliding_window_view(v[:stop], width)
        body = np.median(windows, axis=1)[: out.size - h]
        out[h:h + body.size] = body
        for c in range(h + body.size, out.size):  # (near the end of a short trajectory)
            out[c] = np.median(v[c - h:c + h + 1])
    return out


def steady_start(v) -> int | None:
    """The first sample of the steady regime of one trajectory (rule ``auto``, module
    docstring), or None when the running median does not reach the band in the first half."""
    v = np.asarray(v, dtype=float)
    m = v.size
    if m < 10:
        return 0
    tail = v[m // 2:]
    ref = float(np.median(tail))
    s = 1.4826 * float(np.median(np.abs(tail - ref))) or float(np.std(tail))
    if s == 0:
        return 0
    width = int(np.clip(m // 50, *_WINDOW)) | 1
    med = _running_median(v, width, m // 2)
    inside = np.flatnonzero(np.abs(med - ref) <= TRIM_BAND * s)
    return int(inside[0]) if inside.size else None


def _label(series, k: int):
    return series.groups[k] if series.groups else None


def _dropped(series, trim) -> list[dict]:
    """Per trajectory: how many samples the trim drops (refusing a trim as long as one)."""
    out = []
    for k, s in enumerate(series.segments()):
        t, v = series.t[s], series.v[s]
        settled = True
        if trim == "auto":
            n = steady_start(v)
            if n is None:
                settled, n = False, 0
                g = f" {series.groups[k]!r}" if series.groups else ""
                warnings.warn(f"trim auto: the velocity of trajectory{g} does not settle in its "
                              "first half; nothing dropped (pass --trim SECONDS)", stacklevel=4)
        else:
            span = float(t[-1] - t[0])
            if trim >= span:
                g = f"group {series.groups[k]!r}" if series.groups else "the series"
                raise SymfallError(f"--trim {trim:g} s is not shorter than {g} ({span:g} s long)")
            n = int(np.searchsorted(t, t[0] + trim, side="left"))
        out.append({"group": _label(series, k), "dropped_samples": n,
                    "dropped_s": n * series.dt, "settled": settled})
    return out


def trim_series(series, trim):
    """``series`` without the start of each trajectory (``trim``: ``"auto"`` or seconds, or
    None for the series as it is); its ``input["trim"]`` records what was dropped."""
    trim = parse_trim(trim)
    if trim is None:
        return series
    groups = _dropped(series, trim)
    keep = np.ones(series.n, dtype=bool)
    for seg, g in zip(series.segments(), groups):
        keep[seg.start:seg.start + g["dropped_samples"]] = False
    position = getattr(series, "position", None)
    arrays = [np.array(a[keep]) for a in (series.t, series.v, series.group_index)
              + (() if position is None else (position,))]
    for a in arrays:
        a.setflags(write=False)
    record = {"rule": "auto" if trim == "auto" else "seconds",
              "seconds": None if trim == "auto" else trim,
              "band": TRIM_BAND if trim == "auto" else None, "groups": groups}
    return dataclasses.replace(series, t=arrays[0], v=arrays[1], group_index=arrays[2],
                               position=arrays[3] if position is not None else None,
                               input={**series.input, "trim": record})


def trim_line(record: dict) -> str:
    """``trim auto: dropped 0.62 s of '1', …`` (the commands' info line)."""
    parts = []
    for g in record["groups"]:
        who = f" of {g['group']!r}" if g["group"] is not None else ""
        note = "" if g["settled"] else " (not settled)"
        parts.append(f"{g['dropped_s']:.3g} s ({g['dropped_samples']} samples){who}{note}")
    rule = "auto" if record["rule"] == "auto" else f"{record['seconds']:g} s"
    return f"trim {rule}: dropped " + ", ".join(parts)
