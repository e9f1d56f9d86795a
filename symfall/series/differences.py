r"""Derivatives of a velocity series in step units, within each trajectory.

Time is measured in samples (the time step is one sample, as in the paper's recursions (newmain)):

    v'_n  = (v_{n+1} − v_{n−1}) / 2          [velocity per step]
    v''_n = v_{n+1} − 2 v_n + v_{n−1}         [velocity per step²]

at every interior sample n of a trajectory; the first and last sample of each trajectory have no
central difference and are left out, so a trajectory of m samples gives m − 2 rows, and no
difference ever spans two trajectories.  Per-second values are v'/dt [velocity/s] and v''/dt²
[velocity/s²], with dt the time step in seconds.

Noisy tracking data may be smoothed first with a Savitzky–Golay filter
(:func:`scipy.signal.savgol_filter`, window and polynomial order in samples), applied to v within
each trajectory; the differences are then taken of the smoothed velocity.  The fit's default is
no smoothing: it removes the tracking noise from the moments instead (:mod:`symfall.series.noise`,
docs/paper.md §8), since the ball's own v'' lives at the one-step scale that a filter removes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import integer
from ..errors import SymfallError
from .arrays import Series

__all__ = ["Derivatives", "central_differences", "derivatives", "parse_smooth"]


@dataclass(frozen=True, eq=False)
class Derivatives:
    """v, v', v'' at the interior samples of every trajectory (the library's rows).

    Attributes
    ----------
    v : numpy.ndarray
        Velocity v_n [data unit] (smoothed if :attr:`smooth` is set).
    dv : numpy.ndarray
        v'_n = (v_{n+1} − v_{n−1})/2 [velocity per step].
    ddv : numpy.ndarray
        v''_n = v_{n+1} − 2v_n + v_{n−1} [velocity per step²].
    group_index : numpy.ndarray
        Trajectory index of each row.
    dt : float
        Time step [s per sample].
    smooth : tuple of int or None
        ``(window, order)`` of the Savitzky–Golay filter, or None.
    """

    v: np.ndarray
    dv: np.ndarray
    ddv: np.ndarray
    group_index: np.ndarray
    dt: float
    smooth: tuple[int, int] | None = None

    @property
    def n(self) -> int:
        """Number of rows."""
        return int(self.v.size)

    @property
    def dv_per_s(self) -> np.ndarray:
        """v' in velocity per second: v'/dt."""
        return self.dv / self.dt

    @property
    def ddv_per_s2(self) -> np.ndarray:
        """v'' in velocity per second²: v''/dt²."""
        return self.ddv / self.dt**2


def central_differences(v) -> tuple[np.ndarray, np.ndarray]:
    """(v', v'') in step units at the interior samples of one trajectory (length m − 2 each)."""
    v = np.asarray(v, dtype=float)
    if v.size < 3:
        return np.zeros(0), np.zeros(0)
    dv = 0.5 * (v[2:] - v[:-2])
    ddv = v[2:] - 2.0 * v[1:-1] + v[:-2]
    return dv, ddv


def parse_smooth(text: str | None) -> tuple[int, int] | str | None:
    """Parse ``"WINDOW,ORDER"`` (``--smooth``) into a validated pair, None for None/``"none"``,
    ``"auto"`` for ``"auto"`` (which the fit's options refuse, naming what replaced it)."""
    if text is None or str(text).strip().lower() in ("", "none", "off"):
        return None
    if str(text).strip().lower() == "auto":
        return "auto"
    parts = str(text).replace(" ", "").split(",")
    try:
        window, order = (int(x) for x in parts)
    except ValueError:
        raise SymfallError(f"--smooth takes auto or WINDOW,ORDER (two integers), got {text!r}") from None
    return _check_smooth((window, order))


def _check_smooth(smooth) -> tuple[int, int]:
    try:
        window, order = smooth
    except (TypeError, ValueError):
        raise SymfallError(f"smooth takes (WINDOW, ORDER), two integers, got {smooth!r}") from None
    window = integer(window, "the Savitzky-Golay window")
    order = integer(order, "the Savitzky-Golay order")
    if window < 3 or window % 2 == 0:
        raise SymfallError(f"Savitzky-Golay window must be odd and at least 3, got {window}")
    if not 0 <= order < window:
        raise SymfallError(f"Savitzky-Golay order must be in 0..{window - 1}, got {order}")
    return window, order


def derivatives(series: Series, smooth: tuple[int, int] | str | None = None) -> Derivatives:
    """Step-unit derivatives of a :class:`~symfall.series.Series`, trajectory by trajectory.

    Parameters
    ----------
    series : Series
        The validated, uniformly sampled series.
    smooth : (window, order), optional
        Savitzky–Golay smoothing of v (window in samples, odd; polynomial order < window) within
        each trajectory before differencing.  Every trajectory must hold at least ``window``
        samples.

    Returns
    -------
    Derivatives
        One row per interior sample (m − 2 rows for a trajectory of m samples).
    """
    if isinstance(smooth, str):
        raise SymfallError(f"smooth takes (WINDOW, ORDER) or None, got {smooth!r} (the automatic "
                           "smoothing is gone: the fit removes the tracking noise instead)")
    if smooth is not None:
        smooth = _check_smooth(smooth)
        from scipy.signal import savgol_filter
    vs, dvs, ddvs, gs = [], [], [], []
    for k, s in enumerate(series.segments()):
        v = np.asarray(series.v[s], dtype=float)
        if smooth is not None:
            if v.size < smooth[0]:
                label = f" {series.groups[k]!r}" if series.groups else ""
                raise SymfallError(
                    f"trajectory{label} has {v.size} samples, fewer than the smoothing window "
                    f"{smooth[0]}"
                )
            v = savgol_filter(v, smooth[0], smooth[1], mode="interp")
        dv, ddv = central_differences(v)
        vs.append(v[1:-1] if v.size >= 3 else np.zeros(0))
        dvs.append(dv)
        ddvs.append(ddv)
        gs.append(np.full(dv.size, k, dtype=np.int64))
    cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0))
    return Derivatives(
        v=cat(vs), dv=cat(dvs), ddv=cat(ddvs),
        group_index=np.concatenate(gs) if gs else np.zeros(0, dtype=np.int64),
        dt=series.dt, smooth=smooth,
    )
