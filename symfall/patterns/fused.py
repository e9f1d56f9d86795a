r"""Pattern statistics fused into the simulation: simulate in cache-sized blocks, keep nothing.

:func:`simulate_statistics` runs the C kernel's ``symfall_run_stats``: the recursion (newmain)
is simulated in blocks of :data:`symfall.patterns.cstats.STATS_BLOCK` steps into a scratch
buffer, each block fed to the C accumulators of :mod:`symfall.patterns.cstats` as it comes, so
memory is O(max_lag + bins + windows) whatever N.  The velocities are those of
:func:`symfall.simulate` with the same seed, bit for bit, and the statistics those of
:func:`symfall.patterns.statistics.pattern_statistics` on them (to rounding, 1e-12 relative).

Some statistics need a range first: Otsu's threshold (a histogram on [lo, hi]) and the W1 grid
of a target sample (the trajectory's range extended to the sample's).  The W1 grid of a mixture
(the sweeps', ``simulate --stats-only``'s) is fixed on its support before the simulation, the
samples beyond it counted exactly (:func:`symfall.patterns.wasserstein.fixed_edges`), so it is
taken in the first pass.  The first pass simulates and takes the range, moments and lags (and
the threshold counts when the threshold is given, and the mixture's W1 histogram); each later
pass (Otsu's histogram; then the threshold counts and a sample's W1 histogram) reads the
trajectory from memory when it is at most ``keep`` samples in all (kept by the first pass, 8
bytes a sample), else simulates it again from the saved generator states (the same numbers, bit
for bit).  With a given threshold and no target or a mixture, it is one pass and nothing is
kept.

Units: time in steps (one sample); velocities in the model's velocity unit.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
from typing import Mapping

import numpy as np

from ..errors import SymfallError
from .accumulators import Moments
from .bursts import MIN_DWELL, burst_summary, reading_noise, robust_band
from .cstats import (ABOVE, BURSTS, HIST, MOMENTS, REF_FIRST, STATS_BLOCK, TAILS, BurstReading,
                     CRunAccumulator, stats_library, sum_tails)
from .otsu import otsu_from_histogram
from .statistics import (MAX_LAG, PatternStatistics, check_options, check_span,
                         check_threshold, pattern_statistics, statistics_from_accumulators)
from .wasserstein import fixed_edges, w1_edges, w1_from_counts

__all__ = ["KEEP_STEPS", "SLICE_STEPS", "simulate_statistics", "burst_readings"]

#: Trajectories of at most this many samples in all are simulated into memory (8 bytes each)
#: when a statistic needs their range first; longer ones are simulated again instead.
KEEP_STEPS = 1 << 21
#: Steps per call of the C loop (so that Ctrl-C is seen between calls, a few times a second).
SLICE_STEPS = 1 << 22


class _Run:
    """One trajectory of the fused simulation: its generator state and initial values, and
    its velocities when they are kept for the later passes (``keep``)."""

    def __init__(self, setup, state: np.ndarray, random_init: bool, v0: float, v1: float,
                 burn_in: int, steps: int, keep: bool = False):
        self.setup, self.state0 = setup, np.array(state, dtype=np.uint64)
        self.random_init, self.v0, self.v1 = random_init, v0, v1
        self.burn_in, self.steps = burn_in, steps
        self.kept = np.empty(steps) if keep else None
        self.simulated = False

    def feed(self, acc: CRunAccumulator) -> None:
        """Feed the whole trajectory to ``acc``: simulated (from its saved state, in slices),
        or from memory when it was kept by an earlier pass."""
        if self.kept is not None and self.simulated:
            acc.feed(self.kept)
            return
        from ..simulation.kernel import DISCRETISATION_CODES, FAMILY_CODES

        lib = stats_library()
        s = self.setup
        params = np.ascontiguousarray(s.params, dtype=np.float64)
        mix = np.ascontiguousarray(s.mixture_vector, dtype=np.float64)
        state = self.state0.copy()
        pair = np.array([self.v0, self.v1, -1.0], dtype=np.float64)  # -1: the chain's start
        scratch = np.empty(STATS_BLOCK)
        dp = ctypes.POINTER(ctypes.c_double)
        init, burn, left, pos = self.random_init, self.burn_in, self.steps, 0
        while burn > 0 or left > 0:  # the burn-in's slices, then the kept steps' (aligned)
            b = min(burn, SLICE_STEPS)
            n = 0 if b else min(left, SLICE_STEPS)
            keep = None if self.kept is None else self.kept[pos:].ctypes.data_as(dp)
            status = lib.symfall_run_stats(
                DISCRETISATION_CODES[s.discretisation], params.ctypes.data_as(dp),
                FAMILY_CODES[s.family], mix.ctypes.data_as(dp), int(init),
                pair.ctypes.data_as(dp), b, n,
                state.ctypes.data_as(ctypes.POINTER(ctypes.c_uint64)),
                scratch.ctypes.data_as(dp), keep, ctypes.byref(acc.state))
            if status != 0:
                raise RuntimeError(f"symfall_run_stats failed (status {status})")
            init, burn, left, pos = False, burn - b, left - n, pos + n
        self.simulated = True


def _check(accs, N: int) -> tuple[float, float]:
    """(lo, hi) of all runs; SymfallError for a non-finite trajectory or too wide a range."""
    for acc in accs:
        if acc.state.bad >= 0:
            raise SymfallError("the simulated trajectory is not finite")
    lo = min(a.value_range[0] for a in accs)
    hi = max(a.value_range[1] for a in accs)
    check_span(lo, hi, len(accs) * N)
    return lo, hi


def _passes(runs: list[_Run], N: int, threshold, rule, target, windows: int, bins: int,
            max_lag: int, bursts: list[BurstReading] | None = None):
    """The passes over the simulated runs (module doc); (threshold, rule, accs, w1, width).
    ``bursts`` (one per run): the robust bursts are counted with the threshold counts."""
    fixed = None if target is None else fixed_edges(target, bins)  # W1 in the first pass
    robust = BURSTS if bursts is not None else 0
    flags = MOMENTS | REF_FIRST | (ABOVE | robust if threshold is not None else 0) | \
        (HIST | TAILS if fixed is not None else 0)
    accs = []
    for j, run in enumerate(runs):
        ref = accs[0].state.ref if accs else 0.0
        acc = CRunAccumulator(N, math.nan if threshold is None else threshold, ref, windows,
                              max_lag, flags if not accs else flags & ~REF_FIRST, fixed,
                              None if bursts is None else bursts[j])
        run.feed(acc)
        accs.append(acc)
    lo, hi = _check(accs, N)
    if fixed is not None:
        w1 = w1_from_counts(sum(a.hist_counts for a in accs), fixed, target, None, len(runs) * N,
                            sum_tails(a.tails for a in accs))
        target = None  # (done)
    else:
        w1 = (None, None)
    if threshold is None:
        if lo == hi:
            raise SymfallError("the trajectory is constant: there is no split threshold")
        edges = np.linspace(lo, hi, bins + 1)
        counts = np.zeros(bins, dtype=np.int64)
        for run, acc in zip(runs, accs):
            acc.another_pass(HIST, hist_edges=edges)
            run.feed(acc)
            counts += acc.hist_counts
        threshold, rule = otsu_from_histogram(counts, edges), rule or "otsu"
    (w1, width), edges, sample = w1, None, None
    if target is not None:
        edges, sample = w1_edges(target, bins, lo, hi)
    if edges is not None or not flags & ABOVE:
        counts = np.zeros(bins, dtype=np.int64)
        for run, acc in zip(runs, accs):
            acc.another_pass((0 if flags & ABOVE else ABOVE | robust)
                             | (HIST if edges is not None else 0),
                             threshold=threshold, hist_edges=edges)
            run.feed(acc)
            if edges is not None:
                counts += acc.hist_counts
        if edges is not None:
            w1, width = w1_from_counts(counts, edges, target, sample, len(runs) * N)
    return threshold, rule or "given", accs, w1, width


def _pooled(accs) -> Moments:
    pooled = Moments()
    for a in accs:
        pooled.merge(a.moments)
    return pooled


def simulate_statistics(setup, steps: int, states: np.ndarray, v0: float, v1: float,
                        burn_in: int = 0, random_init: bool = False, threshold=None,
                        target=None, windows: int = 9, bins: int = 4096,
                        max_lag: int = MAX_LAG, threshold_rule: str | None = None,
                        keep: int = KEEP_STEPS,
                        bursts: list[BurstReading] | None = None) -> PatternStatistics:
    r"""The :class:`PatternStatistics` of the trajectories of ``setup`` without keeping them.

    ``setup`` a :class:`symfall.simulation.setup.SimulationSetup`; ``steps`` N per
    trajectory; ``states`` (M, 4) PCG64 states (:func:`symfall.simulation.kernel.states_of`
    of the trajectories' generators, which are not advanced); ``v0``, ``v1`` initial values
    (velocity; ignored with ``random_init``); ``burn_in`` dropped steps; the options of
    :func:`symfall.patterns.statistics.pattern_statistics` (threshold in velocity units,
    default Otsu's; ``target`` the W1 target); ``keep``: samples in all up to which a
    trajectory whose statistics need its range is simulated into memory (module doc);
    ``bursts``: one :class:`symfall.patterns.cstats.BurstReading` per trajectory (band,
    minimum dwell, reading noise and its stream) for the bursts robust to tracking noise
    (``robust_bursts``), counted in C on the same pass as the threshold counts; None: not
    counted.  Raises :class:`~symfall.compiling.CompilerUnavailable` without a compiler.
    """
    states = np.ascontiguousarray(states, dtype=np.uint64).reshape(-1, 4)
    M = states.shape[0]
    _, windows, bins, max_lag = check_options(1, windows, bins, max_lag, M, steps)
    if threshold is not None:
        threshold = check_threshold(threshold)
    ranged = target is not None and fixed_edges(target, bins) is None  # W1 needs the range
    kept = (threshold is None or ranged) and M * steps <= keep
    runs = [_Run(setup, st, random_init, v0, v1, burn_in, steps, kept) for st in states]
    if bursts is not None and len(bursts) != M:
        raise ValueError(f"one burst reading per trajectory: {len(bursts)} for {M}")
    thr, rule, accs, w1, width = _passes(runs, steps, threshold, threshold_rule, target,
                                         windows, bins, max_lag, bursts)
    stats = statistics_from_accumulators(_pooled(accs), accs, steps, thr, rule, windows,
                                         max_lag, w1, width)
    if bursts is None:
        return stats
    counts = np.sum([a.robust_bursts for a in accs], axis=0)
    return dataclasses.replace(stats, robust_bursts=burst_summary(
        bursts[0].band, bursts[0].min_dwell, *map(int, counts)))


# --------------------------------------------------------------------------------------------
# symfall.simulate(..., stats=True)
# --------------------------------------------------------------------------------------------
def _model_threshold(model, threshold):
    """(threshold, rule): the given one ("given"), else the model's ``parts.threshold``
    ("model"), else None (Otsu's)."""
    if threshold is not None:
        return threshold, None
    parts = getattr(model, "parts", None)
    if parts is None and isinstance(model, dict):
        parts = model.get("parts")
    thr = parts.get("threshold") if isinstance(parts, dict) else None
    return (thr, "model") if thr is not None else (None, None)


def _model_dt(model) -> float | None:
    """The model's data time step dt [s], or None."""
    data = model.get("data") if isinstance(model, dict) else getattr(model, "data", None)
    dt = data.get("dt") if isinstance(data, dict) else None
    return float(dt) if isinstance(dt, (int, float)) and dt > 0 else None


def burst_readings(noise: Mapping | None, readers, observe: bool = True) -> list[BurstReading]:
    """One :class:`~symfall.patterns.cstats.BurstReading` per trajectory for the robust bursts
    of a simulation: the band h = 2 σ_e of the reading noise ``noise``
    (:func:`symfall.patterns.bursts.reading_noise`'s dict; None or σ = 0: h = 0), the minimum
    dwell :data:`symfall.patterns.bursts.MIN_DWELL`, and with ``observe`` that noise added as
    the data were read, from trajectory j's generator ``readers[j]`` (its reading stream
    ``SeedSequence(seed, spawn_key=(j, 1))``,
    :func:`symfall.simulation.streams.observation_generators`), which leaves the velocities as
    they are: the report's numbers for the data and a simulation then mean the same."""
    from ..simulation.kernel import states_of

    band = robust_band(float((noise or {}).get("velocity_sd") or 0.0))
    kept = (noise or None) if observe else None
    return [BurstReading(band, MIN_DWELL, kept, tuple(int(w) for w in st))
            for st in states_of(readers)]


def _statistics_of_run(model, steps, seed, backend, v0, v1, burn_in, trajectories,
                       random_init, discretisation, options: dict) -> PatternStatistics:
    """The statistics of ``symfall.simulate(..., stats=True)`` (see :func:`simulate`)."""
    import warnings

    from ..checks import integer
    from ..mixtures.superposition import superposition_from_dict
    from ..simulation import backends
    from ..compiling import CompilerUnavailable
    from ..simulation.kernel import states_of
    from ..simulation.setup import initial_value, setup_from_model
    from ..simulation.streams import (observation_generators, seed_sequence,
                                      trajectory_generators)
    from .bursts import observe_stream

    steps = integer(steps, "the number of steps N", 1)
    burn_in = integer(burn_in, "the burn-in", 0)
    m = 1 if trajectories is None else integer(trajectories, "the number of trajectories M", 1)
    if m * (steps + burn_in) >= 2**53:  # the C loop's counts and the statistics' float sums
        raise SymfallError(f"{m} x ({steps} steps + a burn-in of {burn_in}) is more steps than "
                           "one run can count (2^53); ask for fewer")
    if backend not in backends.BACKENDS:
        raise SymfallError(f"unknown backend {backend!r}; choose one of "
                           f"{', '.join(backends.BACKENDS)}")
    if random_init and (v0 is not None or v1 is not None):
        raise SymfallError("give either initial values (v0, v1) or random_init, not both")
    setup = setup_from_model(model, discretisation)
    thr, rule = _model_threshold(model, options.pop("threshold"))
    target = options.pop("target")
    if isinstance(target, str) and target == "mixture":
        target = superposition_from_dict(setup.mixture_dict())
    a, b = initial_value(v0, setup.vbar, "v0"), initial_value(v1, setup.vbar, "v1")
    seed = seed_sequence(seed)  # (read once for both streams)
    gens = trajectory_generators(seed, m)
    readers = observation_generators(seed, m)
    readings = burst_readings(reading_noise(model, _model_dt(model)), readers,
                              options.pop("observe"))
    if backend == "c":
        try:
            return simulate_statistics(setup, steps, states_of(gens), a, b, burn_in,
                                       random_init, thr, target, threshold_rule=rule,
                                       bursts=readings, **options)
        except CompilerUnavailable as exc:
            warnings.warn(f"{exc.summary}; using the casadi backend")
            backend = "casadi"
    x = backends.simulate_velocities(model, steps, seed, backend, v0, v1, burn_in,
                                     trajectories, random_init, discretisation)
    read = np.array([observe_stream(row, readings[0].noise, g)
                     for row, g in zip(np.atleast_2d(x), readers)])
    return pattern_statistics(x, threshold=thr, target=target, threshold_rule=rule,
                              burst_band=readings[0].band, burst_min_dwell=readings[0].min_dwell,
                              observed=read, **options)


def simulate(model, steps: int, seed=None, backend: str = "c", v0: float | None = None,
             v1: float | None = None, burn_in: int = 0, trajectories: int | None = None,
             random_init: bool = False, discretisation: str | None = None, stats: bool = False,
             threshold: float | None = None, target="mixture", windows: int = 9,
             bins: int = 4096, max_lag: int = MAX_LAG, observe: bool = True):
    r"""Simulate the soft-Lasso recursion (newmain) of a model with a mixture: the velocities,
    or with ``stats=True`` their :class:`PatternStatistics` without keeping the trajectory.

    Parameters
    ----------
    model : symfall.model.Model or dict
        A model file's content (``docs/model-file.md``) with a ``mixture`` (``symfall match``).
    steps : int
        N ≥ 1: number of velocities per trajectory (one per step = one sample).
    seed : int, numpy.random.SeedSequence, numpy.random.Generator or None
        The random source; trajectory j uses PCG64(SeedSequence(seed, spawn_key=(j,)))
        (:mod:`symfall.simulation.streams`).  None: fresh entropy from the OS.
    backend : {"c", "python", "casadi"}
        "c" falls back to "casadi" with a warning when no C compiler works; all three give the
        same numbers for the same seed (to rounding).
    v0, v1 : float, optional
        Initial values v_0, v_1 (velocity units); default v̄ each.
    burn_in, trajectories : int
        Steps after v_1 simulated and dropped before the N returned ones; M ≥ 1 independent
        trajectories (optional; the velocities then have shape (M, N)).
    random_init : bool
        Draw v_0 and v_1 from the mixture (from each trajectory's stream, before the noise).
    discretisation : {"paper", "consistent"}, optional
        Overrides the model's; ε is solved again when it differs from the mixture's.
    stats : bool
        Return the trajectories' pattern statistics instead: the c backend feeds the C
        statistics block by block (:func:`simulate_statistics`), the others summarise after.
    threshold, target, windows, bins, max_lag, observe
        With ``stats``, the options of :func:`symfall.patterns.statistics.pattern_statistics`:
        ``threshold`` (velocity units; default the model's ``parts.threshold``, else Otsu's),
        ``target`` (the W1 target; default ``"mixture"``, the model's mixture; None for no
        W1), ``windows``, ``bins``, ``max_lag`` (steps); ``observe``: the robust bursts
        (``burst_*``, :func:`burst_readings`) counted on the trajectories read as the model's
        data were (True) or as simulated (False).

    Returns
    -------
    numpy.ndarray or PatternStatistics
        The velocities v_2 … (after burn-in), shape (N,) or (M, N); or their statistics.

    Raises
    ------
    SymfallError
        Bad input: no mixture, an inadmissible ε, non-finite parameters, N < 1, an unknown
        backend, ``random_init`` with v0/v1, a non-finite trajectory.
    """
    if not stats:
        from ..simulation.backends import simulate_velocities

        return simulate_velocities(model, steps, seed, backend, v0, v1, burn_in, trajectories,
                                   random_init, discretisation)
    return _statistics_of_run(model, steps, seed, backend, v0, v1, burn_in, trajectories,
                              random_init, discretisation, {
                                  "threshold": threshold, "target": target, "windows": windows,
                                  "bins": bins, "max_lag": max_lag, "observe": bool(observe)})


__all__ += ["simulate"]
