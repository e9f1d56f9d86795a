"""Streaming accumulators of the pattern statistics (:mod:`symfall.patterns.statistics`).

Fed chunk by chunk with memory bounded by the chunk size: moments by Welford/Chan merges of
per-chunk (count, mean, M2); lag-product sums Σ x_n x_{n+k} with the last ``max_lag`` samples of
each chunk carried into the next (values shifted by a reference velocity to avoid cancellation);
excursions above the threshold with the "above" state carried across chunk boundaries; and the
same per window of the trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Moments", "RunAccumulator"]


@dataclass
class Moments:
    """(count, mean, M2) of a stream of velocities, merged by Chan's rule (Welford/Chan)."""

    n: int = 0
    mean: float = 0.0
    m2: float = 0.0

    def add(self, x: np.ndarray) -> None:
        """Merge the (count, mean, M2) of the chunk ``x``."""
        nb = x.size
        if nb == 0:
            return
        mb = float(x.mean())
        m2b = float(np.sum((x - mb) ** 2))
        self.merge(Moments(nb, mb, m2b))

    def merge(self, o: "Moments") -> None:
        """Merge another accumulator's (count, mean, M2) into this one (Chan's formulas)."""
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
        """The variance, ddof 0 (velocity²); NaN when empty."""
        return self.m2 / self.n if self.n else math.nan


class RunAccumulator:
    """Everything one trajectory contributes, fed chunk by chunk (state carried across chunks)."""

    def __init__(self, n_total: int, threshold: float, ref: float, windows: int, max_lag: int):
        self.threshold = threshold
        self.ref = ref
        self.max_lag = max_lag
        self.moments = Moments()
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
        self.win_moments = [Moments() for _ in range(windows)]
        self.win_above = np.zeros(windows, dtype=np.int64)

    def feed(self, v: np.ndarray) -> None:
        """Add the next chunk ``v`` of the trajectory: moments, lag products, excursions and
        windows."""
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
