r"""The random streams of the simulator and the draws V of the mixture they feed.

The seed rule.  Trajectory j (0-based) reads its own stream
``numpy.random.Generator(numpy.random.PCG64(numpy.random.SeedSequence(seed, spawn_key=(j,))))``;
a single trajectory is trajectory 0.  So ``simulate(m, seed=s, trajectories=M)[j]`` equals
``simulate(m, seed=s, trajectories=j + 1)[j]`` for every M, and ``simulate(m, seed=s)`` equals
``simulate(m, seed=s, trajectories=M)[0]``.

The stream contract.  Within a stream: with ``random_init`` first the two initial values v_0, v_1
(two draws V of the mixture, in that order), then the noise η_n = V_n − v̄ of each step in step
order, burn-in steps included.  Each draw V uses three doubles of the stream (the contract of
:meth:`symfall.mixtures.superposition.Superposition.sample`).  The C backend reproduces the stream bit
for bit (``symfall/simulation/csrc/symfall_pcg64.h``).

The chain's noise (``noise = "markov"``, beyond the paper, docs/paper.md §7) reads the same stream,
three doubles per draw and no more: the part of each draw is chosen by its first double u0 against
the chain's thresholds given the previous draw's part (:mod:`symfall.mixtures.chain`), the first
draw of a trajectory (an initial value with ``random_init``, else the first noise) from the
stationary law.  So a sampler of the chain carries that part from one call to the next, and a
backend takes a fresh :func:`sampler` for each trajectory.  The explicit-duration chain
(``noise = "semi-markov"``, :mod:`symfall.mixtures.semi_markov`) reads the stream the same way,
u0 against its tables given the previous draw's (part, age) state, which its sampler carries.

The reading noise.  Where a simulation is read as the data were (the tracking noise of the
model's fit added before the robust bursts are counted, :mod:`symfall.patterns.bursts`), the
noise of trajectory j reads a stream of its own,
``PCG64(SeedSequence(seed, spawn_key=(j, OBSERVATION)))`` (:func:`observation_generators`), so
that reading a simulation never changes its velocities.
"""

from __future__ import annotations

import functools
import numbers
from typing import TYPE_CHECKING, Any, Callable, Iterator

import numpy as np

from ..errors import SymfallError

if TYPE_CHECKING:
    from .setup import SimulationSetup

__all__ = ["trajectory_generators", "observation_generators", "OBSERVATION", "seed_sequence",
           "sampler",
           "noise_chunks", "CHUNK"]

#: The last spawn-key word of a trajectory's reading-noise stream (after its index j).
OBSERVATION = 1

#: Draws per numpy sampling call (bounded memory for long runs).
CHUNK = 1 << 15


# --------------------------------------------------------------------------------------------
# The streams (the seed rule)
# --------------------------------------------------------------------------------------------
def _entropy(seed: Any):
    """(entropy, spawn_key prefix) of a seed: int >= 0, None, SeedSequence or Generator."""
    if seed is None:
        return np.random.SeedSequence().entropy, ()
    if isinstance(seed, np.random.SeedSequence):
        return seed.entropy, tuple(seed.spawn_key)
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63)), ()
    if isinstance(seed, numbers.Integral) and not isinstance(seed, bool):
        if int(seed) < 0:
            raise SymfallError(f"the seed must be >= 0, got {seed}")
        return int(seed), ()
    raise SymfallError(f"the seed must be a non-negative integer, a SeedSequence or a "
                       f"numpy Generator, got {seed!r}")


def trajectory_generators(seed: Any, trajectories: int) -> list[np.random.Generator]:
    """The streams of trajectories 0 … M−1: PCG64(SeedSequence(seed, spawn_key=(j,))).

    A ``numpy.random.Generator`` as seed is turned into one integer drawn from it (so the same
    Generator state gives the same trajectories); a SeedSequence keeps its entropy and spawn key,
    j is appended.
    """
    entropy, prefix = _entropy(seed)
    return [np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(entropy, spawn_key=(*prefix, j)))) for j in range(trajectories)]


def seed_sequence(seed: Any) -> np.random.SeedSequence:
    """The seed as one SeedSequence (its entropy and spawn key), read once: a Generator is drawn
    from once, None takes fresh entropy once, so that the trajectories' and the reading noise's
    streams of one call come from the same root."""
    entropy, prefix = _entropy(seed)
    return np.random.SeedSequence(entropy, spawn_key=prefix)


def observation_generators(seed: Any, trajectories: int) -> list[np.random.Generator]:
    """The reading-noise streams of trajectories 0 … M−1:
    PCG64(SeedSequence(seed, spawn_key=(j, :data:`OBSERVATION`))), the seed read as
    :func:`trajectory_generators` reads it."""
    entropy, prefix = _entropy(seed)
    return [np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(entropy, spawn_key=(*prefix, j, OBSERVATION))))
        for j in range(trajectories)]


# --------------------------------------------------------------------------------------------
# Sampling V from the mixture (the stream contract)
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=64)
def _superposition(key: tuple):
    """The :class:`~symfall.mixtures.superposition.Superposition` of a hashable mixture key."""
    from ..mixtures.superposition import superposition_from_dict

    family, weight, comps = key
    d = {"family": family, "weight": weight,
         "components": [dict(c) for c in comps]}
    return superposition_from_dict(d)


class _ChainSampler:
    """n, rng → the next n draws V of one trajectory of the chain's noise (velocity units),
    carrying the part of the last draw from call to call (:mod:`symfall.mixtures.chain`)."""

    def __init__(self, setup: SimulationSetup):
        (a1, b1, c1), (a2, b2, c2) = setup.components
        params = ((a1, c1, b1), (a2, c2, b2)) if setup.family == "triangular" else \
            ((a1, b1), (a2, b2))
        self._args = (setup.weight, setup.kappa, setup.family, params)
        self._previous: bool | None = None  # the part of the last draw (True: low); None: start

    def __call__(self, n: int, rng: np.random.Generator) -> np.ndarray:
        from ..mixtures.chain import chain_states
        from ..mixtures.sampling import parts_transform

        u = rng.random((n, 3))
        weight, kappa, family, params = self._args
        low = chain_states(u[:, 0], weight, kappa, self._previous)
        if n:
            self._previous = bool(low[-1])
        return parts_transform(u, low, family, params)


class _SemiMarkovSampler:
    """n, rng → the next n draws V of one trajectory of the semi-Markov chain's noise (velocity
    units), carrying the (part, age) state of the last draw from call to call."""

    def __init__(self, setup: SimulationSetup):
        (a1, b1, c1), (a2, b2, c2) = setup.components
        params = ((a1, c1, b1), (a2, c2, b2)) if setup.family == "triangular" else \
            ((a1, b1), (a2, b2))
        self._tables, self._family, self._params = setup.dwell, setup.family, params
        self._previous: int | None = None  # the state of the last draw; None: the start

    def __call__(self, n: int, rng: np.random.Generator) -> np.ndarray:
        from ..mixtures.sampling import parts_transform
        from ..mixtures.semi_markov import chain_states

        u = rng.random((n, 3))
        z = chain_states(u[:, 0], self._tables, self._previous)
        if n:
            self._previous = int(z[-1])
        return parts_transform(u, z < self._tables.ages, self._family, self._params)


def sampler(setup: SimulationSetup) -> Callable[[int, np.random.Generator], np.ndarray]:
    """n, rng → n draws V of the setup's mixture (velocity units), by the stream contract.

    :meth:`symfall.mixtures.superposition.Superposition.sample`.  For the chain's noise
    (``setup.noise`` "markov" or "semi-markov") a sampler of ONE trajectory, which remembers
    the part (the state) of its last draw: take one per trajectory.
    """
    if setup.noise == "markov":
        return _ChainSampler(setup)
    if setup.noise == "semi-markov":
        return _SemiMarkovSampler(setup)
    md = setup.mixture_dict()
    key = (md["family"], md["weight"],
           tuple(tuple(sorted(c.items())) for c in md["components"]))
    sp = _superposition(key)
    return lambda n, rng: np.asarray(sp.sample(n, rng), dtype=float)


def noise_chunks(sample, setup: SimulationSetup, rng: np.random.Generator,
                 total: int) -> Iterator[np.ndarray]:
    """The noise η = V − v̄ (velocity units) in chunks of at most :data:`CHUNK`, in stream
    order, ``total`` in all."""
    done = 0
    while done < total:
        n = min(CHUNK, total - done)
        yield sample(n, rng) - setup.vbar
        done += n
