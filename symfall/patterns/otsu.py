r"""Otsu's threshold of a velocity sample: the split of the pattern statistics' excursions.

Otsu's rule chooses the threshold that maximises the between-class variance w₁w₂(m₁ − m₂)² of
the two classes it makes (low part: v ≤ threshold), exactly on the sorted values or on a
histogram of equal bins for samples too large to sort (then the upper edge of the best bin).
"""

from __future__ import annotations

import numpy as np

from ..errors import SymfallError

__all__ = ["otsu_threshold", "otsu_from_histogram"]


def otsu_threshold(v, bins: int | None = None) -> float:
    """Otsu's threshold of the sample ``v`` (maximises w₁w₂(m₁ − m₂)²; low part: v ≤ threshold).

    Exact on the sorted values (``bins=None``, the midpoint of the best gap between distinct
    values, as :func:`symfall.series.parts.otsu_threshold`), or on a histogram of ``bins`` equal bins
    (the upper edge of the best bin), for samples too large to sort.
    """
    x = np.asarray(v, dtype=float).ravel()
    if x.size < 2 or not np.all(np.isfinite(x)) or x.min() == x.max():
        raise SymfallError("Otsu's threshold needs at least two distinct finite velocities")
    if bins is None:
        from ..series.parts import otsu_threshold as exact_otsu

        return exact_otsu(x)
    counts, edges = np.histogram(x, bins=int(bins))
    return otsu_from_histogram(counts, edges)


def otsu_from_histogram(counts: np.ndarray, edges: np.ndarray) -> float:
    """Otsu's threshold of a histogram: the upper edge of the bin that maximises w₁w₂(m₁ − m₂)²."""
    centres = 0.5 * (edges[1:] + edges[:-1])
    p = counts / counts.sum()
    w0 = np.cumsum(p)[:-1]
    cs = np.cumsum(p * (centres - centres[0]))
    mu0, mt = cs[:-1], cs[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - mu0) ** 2 / (w0 * (1 - w0))
    between[~np.isfinite(between)] = -np.inf
    return float(edges[int(np.argmax(between)) + 1])
