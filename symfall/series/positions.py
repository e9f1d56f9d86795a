r"""The velocity of a tracked position: the central difference, trajectory by trajectory.

A position series y(t) (``--position-col``, or :func:`series_from_positions` on arrays) is first
validated and put on a uniform time grid like a velocity series (finite values, increasing time
within each trajectory, missing frames and jitter resampled linearly onto the median step dt),
then differentiated with the scheme the fit uses for v' (:mod:`symfall.series.differences`):

    v_n = (y_{n+1} − y_{n−1}) / (2 dt) · scale        [length unit / s]

at the interior samples of each trajectory (a trajectory of m positions gives m − 2 velocities,
at the same times t_n; no difference spans two trajectories).  ``scale`` is the length of one
position unit (``--scale 0.0125cm``: a pixel is 0.0125 cm).  Smoothing (``--smooth``) is applied
once, by the fit, to this velocity: the Savitzky–Golay filter is linear and shift-invariant, so
in the interior smoothing the positions before the difference gives the same velocities.  The
sign rule then applies as for a velocity column: image y pointing up makes a falling ball's
velocity negative, and the speed −v is fitted, with the usual warning.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings

import numpy as np

from ..errors import SymfallError
from .arrays import series_from_arrays
from .units import parse_scale, position_velocity_unit

__all__ = ["POSITION_LIKE_SAMPLES", "POSITION_LIKE_SHARE", "POSITION_LIKE_TREND",
           "moves_like_a_position", "position_velocity", "series_from_positions",
           "warn_if_position_like"]


def position_velocity(t, y, *, factor: float = 1.0, group=None, drop_nonfinite: bool = False,
                      resample: bool = True, max_gap: float | None = None,
                      where: str = "series", tname: str = "t", advice: dict | None = None,
                      split_gaps: bool = False):
    """(t [s], v [length unit/s], group labels or None, the uniform position series, the
    positions at the velocity's samples [length unit]).

    ``factor`` multiplies the positions' differences (the scale, length per position unit);
    ``advice``: the ``_advice`` of :func:`symfall.series.series_from_arrays` (messages only).
    """
    y = np.asarray(y, dtype=float)
    finite = y[np.isfinite(y)]
    if finite.size and np.ptp(finite) == 0:
        raise SymfallError(f"{where}: the positions are constant (y = {finite[0]:g}); the ball "
                           "does not move")
    pos = series_from_arrays(t, y, group=group, drop_nonfinite=drop_nonfinite, resample=resample,
                             sign="keep", path=where, max_gap=max_gap, split_gaps=split_gaps,
                             columns={"time": tname, "velocity": "position", "group": None},
                             _advice=advice)
    ts, vs, ys, labels = [], [], [], []
    for k, s in enumerate(pos.segments()):
        yk = np.asarray(pos.v[s])
        if yk.size < 3:
            continue
        ts.append(pos.t[s][1:-1])
        vs.append((yk[2:] - yk[:-2]) * (factor / (2.0 * pos.dt)))
        ys.append(yk[1:-1] * factor)
        if pos.groups:
            labels.extend([pos.groups[k]] * (yk.size - 2))
    if not vs:
        raise SymfallError(f"{where}: no trajectory has the 3 positions a central difference "
                           "needs")
    return (np.concatenate(ts), np.concatenate(vs),
            np.array(labels, dtype=object) if pos.groups else None, pos, np.concatenate(ys))


def series_from_positions(t, y, *, group=None, scale=None, unit: str | None = None,
                          sign: str = "auto", drop_nonfinite: bool = False, resample: bool = True,
                          max_gap: float | None = None, path: str | None = None,
                          split_gaps: bool = False, _table: dict | None = None):
    """A :class:`~symfall.series.Series` of the velocity of positions ``y`` at times ``t`` [s].

    ``scale``: the length of one position unit (``"0.0125cm"`` or ``(0.0125, "cm")``); else
    ``unit`` (``"cm"``, ``"mm"``, ``"m"``, ``"px"``) says the positions' unit.  Without either
    the positions are refused (a velocity in pixels per frame is never taken for cm/s).  The
    velocity is in ``scale``'s unit per second (px/s, with a warning, for unscaled pixels).
    ``split_gaps``: a gap longer than ``max_gap`` cuts a trajectory in two (as for a velocity);
    :attr:`Series.input` describes the positions as read (``trajectories``, ``gap_splits``).
    ``_table`` (from :func:`symfall.series.read_series`): the file's other arguments of
    :func:`symfall.series.series_from_arrays` and the position factor.
    """
    where = path or "series"
    table = dict(_table or {})
    factor = table.pop("_factor", None)
    if factor is None:
        factor, vunit = position_velocity_unit("y", unit, parse_scale(scale), where)
        table.setdefault("velocity_unit", vunit)
    cols = table.get("columns") or {"time": "t", "velocity": "d(y)/dt", "group": None}
    tm, v, labels, pos, y = position_velocity(
        t, y, factor=factor, group=group, drop_nonfinite=drop_nonfinite, resample=resample,
        max_gap=max_gap, where=where, tname=cols.get("time") or "t",
        advice=table.pop("_advice", None), split_gaps=split_gaps)
    table.setdefault("n_raw", pos.n_raw)
    series = series_from_arrays(tm, v, group=labels, sign=sign, path=path, max_gap=max_gap,
                                **{"columns": cols, **table})
    y = -y if series.sign == "flipped" else y
    y.setflags(write=False)
    return dataclasses.replace(series, resampled=pos.resampled, jitter=pos.jitter,
                               n_dropped=pos.n_dropped, input=pos.input, position=y)


#: Fewest samples of a trajectory whose trend is weighed (a shorter one is not judged).
POSITION_LIKE_SAMPLES = 20
#: Share of the steps of one sign above which a trajectory moves like a position (95 %).
POSITION_LIKE_SHARE = 0.95
#: Trend z = |v_end − v_start| / (sd of the steps · √steps) above which a trajectory moves like
#: a position: its mean step is this many standard errors from zero.  A stationary velocity
#: gives z ≲ range / (sd of the steps · √steps), well below it; a random walk |N(0, 1)|.
POSITION_LIKE_TREND = 8.0
_VELOCITY_NAME = re.compile(r"^\s*(v|u|vel|velocity|speed)([^A-Za-z]|$)", re.IGNORECASE)


def moves_like_a_position(v) -> bool:
    """Whether a trajectory's values drift the way a falling ball's positions do, trend against
    noise (not strict monotonicity, which tracking noise breaks at release): at least
    :data:`POSITION_LIKE_SHARE` of its steps of one sign, or a trend z of at least
    :data:`POSITION_LIKE_TREND` (the net change over the steps' spread times √steps)."""
    d = np.diff(np.asarray(v, dtype=float))
    if d.size < 2:
        return False
    share = max(np.mean(d > 0), np.mean(d < 0))
    if share >= POSITION_LIKE_SHARE:
        return True
    spread = float(np.std(d))
    return spread > 0 and abs(float(np.sum(d))) >= POSITION_LIKE_TREND * spread * math.sqrt(d.size)


def warn_if_position_like(series, column: str, chosen_by_default: bool, *,
                          stated_unit: str | None = None, scaled: bool = False,
                          options: dict | None = None) -> bool:
    """When the velocity of every trajectory (of at least :data:`POSITION_LIKE_SAMPLES`
    samples) drifts one way as positions of a falling ball do (:func:`moves_like_a_position`:
    trend against noise), and neither the column's name (``v``, ``vel…``, ``speed…``) nor its
    unit as read (``stated_unit``, before ``--scale`` or ``--fps``; default the series' unit)
    says it is a velocity: refuse it if it
    was chosen by default or ``scaled`` (``--scale`` given: pixels per second are taken for
    cm/s), else warn (True).  ``options``: how the message names the ``position``, ``velocity``
    and ``scale`` options and how to ``state`` a unit (default the command line's words)."""
    unit = series.velocity_unit if stated_unit is None else stated_unit
    if _VELOCITY_NAME.match(column) or unit != "unknown":
        return False
    segs = [s for s in series.segments() if s.stop - s.start >= POSITION_LIKE_SAMPLES]
    if not segs:
        return False
    if not all(moves_like_a_position(series.v[s]) for s in segs):
        return False
    where = series.path or "series"
    say = {"position": f"--position-col {column} (with --scale)",
           "velocity": f"--velocity-col {column}", "scale": "--scale",
           "state": f"a '# units: {column} in px/s' line or the name {column}_px_s",
           **(options or {})}
    text = (f"the velocity column {column!r} drifts one way in every trajectory (its trend is "
            f"far above its step-to-step noise), as a position does; if it holds positions, pass "
            f"{say['position']}")
    if scaled:
        raise SymfallError(f"{where}: {text}; {say['scale']} without a position column converts "
                           f"a velocity stated in px/s (say so: {say['state']}), never "
                           "positions")
    if chosen_by_default:
        raise SymfallError(f"{where}: {text}; if it is a velocity, pass {say['velocity']}")
    warnings.warn(f"{where}: {text}", stacklevel=4)
    return True
