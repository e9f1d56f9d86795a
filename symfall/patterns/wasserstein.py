r"""The Wasserstein-1 distance of :func:`symfall.patterns.statistics.pattern_statistics`.

W1 = ∫ |F_traj(v) − F_target(v)| dv on a grid of ``bins`` equal bins covering both laws: the
trajectory's histogram on the grid (integer counts, exact at the edges), the target's cdf (or its
sample's histogram) at the edges, and the trapezoid rule; its error is at most 2·(bin width).
The grid: for a target with a ``cdf``, the trajectory's range [lo, hi] extended until the cdf is
≈0 below and ≈1 above; for a target sample, the range of both.  Velocities in the trajectory's
unit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SymfallError

__all__ = ["wasserstein1_samples", "target_cdf_range", "w1_grid", "w1_edges", "w1_from_counts"]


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


def target_cdf_range(target, lo: float, hi: float):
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


def w1_grid(target, lo: float, hi: float):
    """(grid low, grid high, target sample or None) covering the trajectory and the target."""
    if hasattr(target, "cdf"):
        glo, ghi = target_cdf_range(target, lo, hi)
        sample = None
    else:
        sample = np.asarray(target, dtype=float).ravel()
        if sample.size == 0 or not np.all(np.isfinite(sample)):
            raise SymfallError("the W1 target sample must be non-empty and finite")
        glo, ghi = min(lo, float(sample.min())), max(hi, float(sample.max()))
    if ghi <= glo:
        ghi = glo + 1.0
    return glo, ghi, sample


def w1_edges(target, bins: int, lo: float, hi: float) -> tuple[np.ndarray, Any]:
    """(the ``bins + 1`` edges of the W1 grid, the target sample or None)."""
    glo, ghi, sample = w1_grid(target, lo, hi)
    return np.linspace(glo, ghi, bins + 1), sample


def w1_from_counts(counts: np.ndarray, edges: np.ndarray, target, sample,
                    total: int) -> tuple[float, float]:
    """(W1 = ∫|F_traj − F_target| dv on the grid ``edges``, the grid's bin width), velocity
    units; the trapezoid rule on the exact F_traj at the edges (``counts``: the trajectory's
    histogram on ``edges``)."""
    F = np.concatenate([[0.0], np.cumsum(counts) / total])
    if sample is None:
        G = np.clip(np.asarray(target.cdf(edges), dtype=float).ravel(), 0.0, 1.0)
        if G.shape != edges.shape or not np.all(np.isfinite(G)):
            raise SymfallError("the W1 target's cdf must return finite values")
    else:
        G = np.concatenate([[0.0], np.cumsum(np.histogram(sample, bins=edges)[0]) / sample.size])
    h = np.abs(F - G)
    width = float(edges[1] - edges[0])
    return float(np.sum(0.5 * (h[1:] + h[:-1])) * width), width
