r"""The Wasserstein-1 distance of :func:`symfall.patterns.statistics.pattern_statistics`.

W1 = ∫ |F_traj(v) − F_target(v)| dv on a grid of ``bins`` equal bins covering both laws: the
trajectory's histogram on the grid (integer counts, exact at the edges), the target's cdf (or its
sample's histogram) at the edges, and the trapezoid rule; its error is at most 2·(bin width).
The grid: for a mixture or a distribution of the paper's families (a bounded support [a, b],
its cdf 0 below and 1 above), fixed on that support before the trajectory is seen, the
trajectory's samples outside it counted with their distances to its ends, which is their part of
the integral exactly (Σ (a − v)/N below, Σ (v − b)/N above: :func:`fixed_edges`, ``tails`` of
:func:`w1_from_counts`), so that one pass over the trajectory gives W1; for another target with
a ``cdf``, the trajectory's range [lo, hi] extended until the cdf is ≈0 below and ≈1 above; for a
target sample, the range of both.  Velocities in the trajectory's unit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SymfallError

__all__ = ["wasserstein1_samples", "target_cdf_range", "w1_grid", "w1_edges", "fixed_edges",
           "grid_tails", "w1_from_counts"]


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


def fixed_edges(target, bins: int) -> np.ndarray | None:
    """The ``bins + 1`` edges of the W1 grid on a bounded target's support [a, b] (a
    superposition of two parts, or one part, of the paper's families), or None for any other
    target (whose grid needs the trajectory's range)."""
    parts = getattr(target, "components", None)
    parts = parts if parts is not None else (target,)
    try:
        lo = min(float(p.a) for p in parts)
        hi = max(float(p.b) for p in parts)
    except (AttributeError, TypeError, ValueError):
        return None
    if not (hasattr(target, "cdf") and np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        return None
    return np.linspace(lo, hi, bins + 1)


def grid_tails(blocks, edges: np.ndarray) -> tuple[int, float, int, float]:
    """(samples below ``edges[0]``, Σ of their distances to it, samples above ``edges[-1]``,
    Σ of theirs) of the samples in ``blocks`` (arrays): the W1 integral beyond the grid."""
    e0, eb = float(edges[0]), float(edges[-1])
    nl, sl, nh, sh = 0, 0.0, 0, 0.0
    for x in blocks:
        low, high = x[x < e0], x[x > eb]
        nl, sl = nl + low.size, sl + float(np.sum(e0 - low))
        nh, sh = nh + high.size, sh + float(np.sum(high - eb))
    return nl, sl, nh, sh


def w1_from_counts(counts: np.ndarray, edges: np.ndarray, target, sample,
                    total: int, tails=None) -> tuple[float, float]:
    """(W1 = ∫|F_traj − F_target| dv, the grid's bin width), velocity units; the trapezoid rule
    on the exact F_traj at the edges (``counts``: the trajectory's histogram on ``edges``), and
    with ``tails`` = (samples below the grid, Σ of their distances to it, samples above, Σ …)
    the integral beyond the grid exactly (the grid on a bounded target's support,
    :func:`fixed_edges`)."""
    below = 0 if tails is None else tails[0]
    F = np.concatenate([[0.0], np.cumsum(counts)]) / total + below / total if tails else \
        np.concatenate([[0.0], np.cumsum(counts) / total])
    if sample is None:
        G = np.clip(np.asarray(target.cdf(edges), dtype=float).ravel(), 0.0, 1.0)
        if G.shape != edges.shape or not np.all(np.isfinite(G)):
            raise SymfallError("the W1 target's cdf must return finite values")
    else:
        G = np.concatenate([[0.0], np.cumsum(np.histogram(sample, bins=edges)[0]) / sample.size])
    h = np.abs(F - G)
    width = float(edges[1] - edges[0])
    w1 = float(np.sum(0.5 * (h[1:] + h[:-1])) * width)
    if tails:
        w1 += (tails[1] + tails[3]) / total
    return w1, width
