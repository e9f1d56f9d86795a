"""Stage 7, pattern statistics of trajectories (mean, variance, autocorrelation, sudden
accelerations, W1, long-time spread): :func:`pattern_statistics` (:mod:`.statistics`, its
accumulators :mod:`.accumulators`, W1 :mod:`.wasserstein`), the trajectory files
(:mod:`.trajectories`), the same statistics in C (:mod:`.cstats`) and fused into the simulation
(:mod:`.fused`, :func:`symfall.simulate`), the correlation time (:mod:`.memory`), Otsu's split
(:mod:`.otsu`) and the bursts robust to tracking noise (:func:`burst_runs`, :mod:`.bursts`).
"""

from __future__ import annotations

from .bursts import burst_runs
from .otsu import otsu_threshold
from .statistics import MAX_LAG, PatternStatistics, pattern_statistics, statistics_from_accumulators
from .trajectories import load_trajectory
from .wasserstein import wasserstein1_samples

__all__ = ["MAX_LAG", "PatternStatistics", "pattern_statistics", "otsu_threshold",
           "statistics_from_accumulators", "load_trajectory", "wasserstein1_samples", "burst_runs"]
