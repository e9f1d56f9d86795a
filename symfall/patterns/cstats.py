r"""The pattern statistics' accumulators in C (``symfall/simulation/csrc/symfall_stats.h``).

The C pass computes, per trajectory and in one streaming pass over cache-sized blocks, what
:class:`symfall.patterns.accumulators.RunAccumulator` computes (the Python reference): the
moments (per block two-pass, merged by Chan's formulas), the lag-product sums to ``max_lag``
with the last ``max_lag`` samples carried, the samples above the threshold and the excursions
with the "above" state carried, the same per window, the range, and a histogram on given edges
(``numpy.histogram``'s bins exactly).  Memory O(max_lag + bins + windows).  The block sums are
added with Neumaier's compensation; the results equal the Python reference's to about 1e-14
relative (tests), the integer counts exactly.

:class:`CRunAccumulator` has the attributes :mod:`symfall.patterns.statistics` reads from a
:class:`RunAccumulator` (``moments``, ``pairs``, ``gamma``, ``above``, ``excursions``,
``win_moments``, ``win_above``, ``edges``), so the pooling is the same code for both.
:func:`c_range` and :func:`c_histogram` are the other passes.  Units: velocities in the
trajectory's unit, time in steps.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .accumulators import Moments

__all__ = ["STATS_BLOCK", "MOMENTS", "ABOVE", "HIST", "REF_FIRST", "TAILS", "BURSTS",
           "NOISE_KINDS", "BurstReading", "StatsState", "stats_library", "CRunAccumulator",
           "c_range", "c_histogram"]

#: Samples per inner block of the C pass (``SYMFALL_STATS_BLOCK``).
STATS_BLOCK = 4096
#: Copies of the histogram's counts (``SYMFALL_STATS_HIST_COPIES``), added at the end.
HIST_COPIES = 4
#: Feed flags (``symfall_stats.h``): moments and lags; threshold counts; histogram; the
#: reference velocity of the lag sums taken from the first sample fed; with the histogram, the
#: tails beyond its edges.
MOMENTS, ABOVE, HIST, REF_FIRST, TAILS = 1, 2, 4, 8, 16
#: Feed flag: the bursts robust to tracking noise (:mod:`symfall.patterns.bursts`), about the
#: threshold, each sample read as the data were first (:class:`BurstReading`).
BURSTS = 32
#: The reading noise's kinds in C (``SYMFALL_NOISE_*``).
NOISE_KINDS = {"none": 0, "velocity": 1, "position": 2}

_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int64)
_i64, _f64 = ctypes.c_int64, ctypes.c_double


class StatsState(ctypes.Structure):
    """The mirror of ``symfall_stats`` (every field 8 bytes, in the C order)."""

    _fields_ = [("flags", _i64), ("max_lag", _i64), ("windows", _i64), ("bins", _i64),
                ("threshold", _f64), ("ref", _f64), ("n", _i64), ("mean", _f64), ("m2", _f64),
                ("lo", _f64), ("hi", _f64), ("above", _i64), ("excursions", _i64),
                ("prev_above", _i64), ("carry_n", _i64), ("lag", _dp), ("head", _dp),
                ("tail", _dp), ("pairs", _ip), ("ext", _dp), ("win_edges", _ip),
                ("win_n", _ip), ("win_mean", _dp), ("win_m2", _dp), ("win_above", _ip),
                ("hist_edges", _dp), ("hist_counts", _ip), ("hist_inv_width", _f64),
                ("bad", _i64), ("hist_uniform", _i64), ("under_n", _i64), ("over_n", _i64),
                ("under", _f64 * 2), ("over", _f64 * 2),
                ("burst_band", _f64), ("burst_min_dwell", _i64), ("noise_kind", _i64),
                ("noise_sigma", _f64), ("noise_scale", _f64), ("noise_rng", ctypes.c_uint64 * 4),
                ("bursts", _i64), ("burst_steps", _i64), ("burst_raw", _i64),
                ("burst_raw_len", _i64), ("burst_acc", _i64), ("burst_acc_len", _i64),
                ("noise_z", _f64 * 2), ("noise_spare", _f64), ("noise_has_spare", _i64)]


@dataclass(frozen=True)
class BurstReading:
    """How :data:`BURSTS` reads a trajectory: the band h [velocity units] and minimum dwell d
    [steps] of :func:`symfall.patterns.bursts.burst_runs`, and the reading noise added first
    (``noise`` as :func:`symfall.patterns.bursts.reading_noise` gives it: ``observed``
    "velocity" or "position", ``sigma`` [velocity units or length], ``dt`` [s]; None or σ = 0:
    none), its normals from the PCG64 state ``noise_state`` (4 uint64, as
    :func:`symfall.simulation.kernel.states_of` gives; the polar method on pairs of doubles)."""

    band: float
    min_dwell: int
    noise: Mapping | None = None
    noise_state: tuple = (0, 0, 0, 1)

    def kind(self) -> tuple[int, float, float]:
        """(``SYMFALL_NOISE_*``, σ, scale) of the reading noise
        (:func:`symfall.patterns.bursts.reading_scale`)."""
        from .bursts import reading_scale

        observed, sigma, scale = reading_scale(self.noise)
        return NOISE_KINDS[observed or "none"], sigma, scale


@functools.lru_cache(maxsize=None)
def stats_library():
    """The kernel library (compiled and cached on first use) with the statistics' signatures.

    Raises :class:`symfall.compiling.CompilerUnavailable` without a working compiler.
    """
    from ..simulation.kernel import load_kernel

    lib = load_kernel().library
    lib.symfall_stats_feed.restype = ctypes.c_int
    lib.symfall_stats_feed.argtypes = [ctypes.POINTER(StatsState), _dp, _i64]
    lib.symfall_stats_range.restype = _i64
    lib.symfall_stats_range.argtypes = [_dp, _i64, _dp, _dp]
    lib.symfall_stats_histogram.restype = None
    lib.symfall_stats_histogram.argtypes = [_dp, _i64, _dp, _i64, _ip]
    lib.symfall_run_stats.restype = ctypes.c_int
    lib.symfall_run_stats.argtypes = [ctypes.c_int, _dp, ctypes.c_int, _dp, ctypes.c_int, _dp,
                                      _i64, _i64, ctypes.POINTER(ctypes.c_uint64), _dp, _dp,
                                      ctypes.POINTER(StatsState)]
    return lib


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


class CRunAccumulator:
    """One trajectory's accumulator in C; the interface of
    :class:`symfall.patterns.accumulators.RunAccumulator` (its docstring has the definitions).

    ``flags`` picks the parts computed (:data:`MOMENTS`, :data:`ABOVE`, :data:`HIST`);
    ``hist_edges`` (increasing, ``bins + 1``) are the histogram's edges when :data:`HIST` is on.
    """

    def __init__(self, n_total: int, threshold: float, ref: float, windows: int, max_lag: int,
                 flags: int = MOMENTS | ABOVE, hist_edges: np.ndarray | None = None,
                 bursts: BurstReading | None = None):
        L = max_lag + 1
        self.max_lag = max_lag
        self._lag, self._head, self._tail = np.zeros(2 * L), np.zeros(2 * L), np.zeros(2 * L)
        self.pairs = np.zeros(L, dtype=np.int64)
        self._ext = np.zeros(max_lag + STATS_BLOCK)
        self.edges = np.linspace(0, n_total, windows + 1).round().astype(np.int64)
        self._win_n = np.zeros(windows, dtype=np.int64)
        self._win_mean, self._win_m2 = np.zeros(windows), np.zeros(windows)
        self.win_above = np.zeros(windows, dtype=np.int64)
        self.state = StatsState(
            flags, max_lag, windows, 0, float(threshold), float(ref), 0, 0.0, 0.0,
            np.inf, -np.inf, 0, 0, 0, 0, _ptr(self._lag, _dp), _ptr(self._head, _dp),
            _ptr(self._tail, _dp), _ptr(self.pairs, _ip), _ptr(self._ext, _dp),
            _ptr(self.edges, _ip), _ptr(self._win_n, _ip), _ptr(self._win_mean, _dp),
            _ptr(self._win_m2, _dp), _ptr(self.win_above, _ip), None, None, 0.0, -1, -1)
        self._set_histogram(hist_edges)
        self.bursts = bursts
        self._set_bursts()
        self._lib = stats_library()

    def _set_bursts(self) -> None:
        """The robust bursts' settings and a fresh state (their noise from its first draw)."""
        s = self.state
        if self.bursts is None:
            s.flags &= ~BURSTS
            return
        kind, sigma, scale = self.bursts.kind()
        s.burst_band, s.burst_min_dwell = float(self.bursts.band), int(self.bursts.min_dwell)
        s.noise_kind, s.noise_sigma, s.noise_scale = kind, sigma, scale
        for i, word in enumerate(self.bursts.noise_state):
            s.noise_rng[i] = int(word)
        s.bursts = s.burst_steps = s.burst_raw = s.burst_raw_len = 0
        s.burst_acc = s.burst_acc_len = s.noise_has_spare = 0

    def _set_histogram(self, hist_edges) -> None:
        """Count on ``hist_edges`` from now on (None: no histogram)."""
        if hist_edges is None:
            self.state.flags &= ~HIST
            hist_edges = np.zeros(2)
        self.hist_edges = np.ascontiguousarray(hist_edges, dtype=np.float64)
        bins = self.hist_edges.size - 1
        self._hist = np.zeros(HIST_COPIES * (bins + 1), dtype=np.int64)  # the C copies, each
        # of bins + 1 slots (the last for samples outside the grid: symfall_stats_hist)
        span = float(self.hist_edges[-1] - self.hist_edges[0])
        self.state.bins = bins
        self.state.hist_edges = _ptr(self.hist_edges, _dp)
        self.state.hist_counts = _ptr(self._hist, _ip)
        self.state.hist_inv_width = bins / span if span > 0 else 0.0
        self.state.hist_uniform = -1  # symfall_stats_uniform, at the first block
        self.state.under_n = self.state.over_n = 0
        self.state.under[0] = self.state.under[1] = self.state.over[0] = self.state.over[1] = 0.0

    def another_pass(self, flags: int, threshold: float | None = None,
                     hist_edges: np.ndarray | None = None) -> None:
        """Feed the same trajectory again from its start for the parts ``flags`` (not
        :data:`MOMENTS`, which a pass has already taken), e.g. the threshold counts once the
        threshold is known, or a histogram once its grid is."""
        if flags & MOMENTS:
            raise ValueError("the moments are taken once, in the first pass")
        s = self.state
        s.flags, s.n, s.prev_above = flags, 0, 0
        if threshold is not None:
            s.threshold = float(threshold)
        self._set_histogram(hist_edges)
        if flags & BURSTS:
            self._set_bursts()

    @property
    def robust_bursts(self) -> tuple[int, int, int]:
        """(samples, bursts, samples in bursts) of the robust bursts (:data:`BURSTS`), the open
        run closed: censored bursts counted, as :func:`symfall.patterns.bursts.burst_runs`."""
        s = self.state
        if not s.n:
            return 0, 0, 0
        open_burst = int(s.burst_acc) == 1
        return (int(s.n), int(s.bursts) + open_burst,
                int(s.burst_steps) + (int(s.burst_acc_len + s.burst_raw_len) if open_burst
                                      else 0))

    @property
    def tails(self) -> tuple[int, float, int, float]:
        """(samples below the histogram's first edge, the sum of their distances to it, samples
        above its last edge, the sum of theirs), with :data:`TAILS`."""
        s = self.state
        return (int(s.under_n), float(s.under[0] + s.under[1]), int(s.over_n),
                float(s.over[0] + s.over[1]))

    @property
    def hist_counts(self) -> np.ndarray:
        """The histogram's counts on ``hist_edges`` (int64)."""
        return self._hist.reshape(HIST_COPIES, -1)[:, :-1].sum(axis=0)

    def feed(self, v: np.ndarray) -> None:
        """Add the next chunk ``v`` of the trajectory (converted to contiguous float64)."""
        v = np.ascontiguousarray(v, dtype=np.float64)
        if v.size and self._lib.symfall_stats_feed(ctypes.byref(self.state), _ptr(v, _dp),
                                                   v.size) != 0:
            raise ValueError("more samples fed than the trajectory's length")

    @property
    def moments(self) -> Moments:
        """(count, mean, M2) of the samples fed."""
        s = self.state
        return Moments(int(s.n), float(s.mean), float(s.m2))

    @property
    def win_moments(self) -> list[Moments]:
        """(count, mean, M2) of each window."""
        return [Moments(int(n), float(m), float(q))
                for n, m, q in zip(self._win_n, self._win_mean, self._win_m2)]

    @property
    def above(self) -> int:
        """Samples above the threshold."""
        return int(self.state.above)

    @property
    def excursions(self) -> int:
        """Maximal runs above the threshold."""
        return int(self.state.excursions)

    @property
    def value_range(self) -> tuple[float, float]:
        """(smallest, largest) sample fed (with :data:`MOMENTS`)."""
        return float(self.state.lo), float(self.state.hi)

    @staticmethod
    def _total(t: np.ndarray) -> np.ndarray:
        return t[0::2] + t[1::2]

    def gamma(self, mean: float) -> np.ndarray:
        """Σ_pairs (v_n − mean)(v_{n+k} − mean) for each lag (not yet divided by pairs)."""
        mu = mean - float(self.state.ref)
        head, tail = self._total(self._head), self._total(self._tail)
        return self._total(self._lag) - mu * (head + tail) + self.pairs * mu * mu


def c_range(block: np.ndarray, lo: float, hi: float) -> tuple[float, float, int]:
    """(lo, hi, first non-finite index or −1) of a contiguous float64 block merged with
    [lo, hi]."""
    a, b = ctypes.c_double(lo), ctypes.c_double(hi)
    bad = stats_library().symfall_stats_range(_ptr(block, _dp), block.size, ctypes.byref(a),
                                              ctypes.byref(b))
    return a.value, b.value, int(bad)


def c_histogram(block: np.ndarray, edges: np.ndarray, counts: np.ndarray) -> None:
    """Add ``numpy.histogram(block, bins=edges)[0]`` to ``counts`` (int64), in C."""
    bins = edges.size - 1
    copies = np.zeros(HIST_COPIES * (bins + 1), dtype=np.int64)
    stats_library().symfall_stats_histogram(_ptr(block, _dp), block.size, _ptr(edges, _dp),
                                            bins, _ptr(copies, _ip))
    counts += copies.reshape(HIST_COPIES, -1)[:, :-1].sum(axis=0)


# --------------------------------------------------------------------------------------------
# The passes of pattern_statistics over an array (M, N), in C
# --------------------------------------------------------------------------------------------
def _blocks(row, chunk: int):
    """(start, contiguous float64 block): the whole row when it already is one (no copy; C
    cuts it into cache-sized blocks), else converted chunks of ``chunk`` samples."""
    if row.dtype == np.float64 and row.flags.c_contiguous:
        yield 0, row
        return
    for start in range(0, row.shape[0], chunk):
        yield start, np.ascontiguousarray(row[start:start + chunk], dtype=np.float64)


def c_value_range(arr, chunk: int) -> tuple[float, float]:
    """Pass 1: the range [lo, hi] of all samples; SymfallError at the first non-finite one."""
    from ..errors import SymfallError

    lo, hi = np.inf, -np.inf
    for r in range(arr.shape[0]):
        for start, block in _blocks(arr[r], chunk):
            lo, hi, bad = c_range(block, lo, hi)
            if bad >= 0:
                raise SymfallError(f"the trajectory has a non-finite value at step {start + bad}")
    return float(lo), float(hi)


def c_histogram_all(arr, chunk: int, edges: np.ndarray) -> np.ndarray:
    """Integer counts of all samples in the bins ``edges`` (numpy.histogram's bins)."""
    edges = np.ascontiguousarray(edges, dtype=np.float64)
    counts = np.zeros(edges.size - 1, dtype=np.int64)
    for r in range(arr.shape[0]):
        for _, block in _blocks(arr[r], chunk):
            c_histogram(block, edges, counts)
    return counts


def c_accumulate(arr, chunk: int, threshold: float, ref: float, windows: int, max_lag: int,
                 hist_edges: np.ndarray | None = None, tails: bool = False):
    """Pass 2 in C: (pooled moments, each run's :class:`CRunAccumulator`, histogram counts on
    ``hist_edges`` or None); with ``tails`` the counts are (counts, the runs' tails summed,
    :attr:`CRunAccumulator.tails`)."""
    M, N = arr.shape
    pooled = Moments()
    accs = []
    counts = None if hist_edges is None else np.zeros(len(hist_edges) - 1, dtype=np.int64)
    flags = MOMENTS | ABOVE | HIST | (TAILS if tails else 0)
    for r in range(M):
        acc = CRunAccumulator(N, threshold, ref, windows, max_lag, flags, hist_edges)
        for _, block in _blocks(arr[r], chunk):
            acc.feed(block)
        pooled.merge(acc.moments)
        accs.append(acc)
        if counts is not None:
            counts += acc.hist_counts
    if tails and counts is not None:
        return pooled, accs, (counts, sum_tails(a.tails for a in accs))
    return pooled, accs, counts


def sum_tails(tails) -> tuple[int, float, int, float]:
    """The tails of several runs (:attr:`CRunAccumulator.tails`) added."""
    nl, sl, nh, sh = 0, 0.0, 0, 0.0
    for a, b, c, d in tails:
        nl, sl, nh, sh = nl + a, sl + b, nh + c, sh + d
    return nl, sl, nh, sh


def c_bursts(arr, chunk: int, threshold: float, band: float, min_dwell: int) -> dict:
    """The robust bursts (:func:`symfall.patterns.bursts.burst_runs`'s
    :meth:`~symfall.patterns.bursts.Bursts.to_dict`) of the rows of ``arr`` (M, N), as read
    (no noise added), in the C pass: one scalar pass a row, the same counts."""
    from .bursts import burst_summary

    steps = count = in_burst = 0
    reading = BurstReading(band, min_dwell)
    for r in range(arr.shape[0]):
        acc = CRunAccumulator(arr.shape[1], threshold, 0.0, 1, 0, BURSTS, None, reading)
        for _, block in _blocks(arr[r], chunk):
            acc.feed(block)
        a, b, c = acc.robust_bursts
        steps, count, in_burst = steps + a, count + b, in_burst + c
    return burst_summary(band, min_dwell, steps, count, in_burst)


__all__ += ["c_value_range", "c_histogram_all", "c_accumulate", "sum_tails", "c_bursts"]
