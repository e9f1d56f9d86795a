r"""The explicit-duration (semi-Markov) chain over the superposition's parts (beyond the paper).

Beyond the paper (docs/paper.md §7).  The parts alternate, low (the first part, index 0: the
*gaps*) and high (index 1: the *bursts*), and each sojourn's length D_s [steps, draws] follows its
own discrete law instead of the two-state chain's geometric one.  A law (a ``mixture.chain`` entry
``gaps`` or ``bursts``, :func:`dwell_law`) is

* ``pmf``: P(D = d) for d = 1 … L − 1 (L = len(pmf) + 1), and
* ``tail_ratio`` ρ ∈ [0, 1): beyond, a geometric tail, P(D = L + j | D ≥ L) = (1 − ρ) ρ^j, j ≥ 0,
  carrying the rest of the mass P(D ≥ L) = 1 − Σ pmf (0 allowed: a law capped below L).

The chain is the Markov chain on (part s, age a) with a = min(draws so far in the sojourn, L) (the
age L stands for every age ≥ L, where the tail's hazard is constant).  Its hazard table is the
*continuation threshold* of each state, cont_s(a) = S_s(a + 1)/S_s(a) with S_s(a) = P(D_s ≥ a)
(cont_s(L) = ρ_s; 0 for an unreachable age, S_s(a) = 0).  State index z = s·L + (a − 1).

The draw (the stream contract of :mod:`symfall.mixtures.sampling`, unchanged: three doubles
u0, u1, u2 per draw, no extra uniform; the chain reuses u0, as the two-state chain does):

* the first draw of a trajectory (the stationary start): z is the first index k with
  ``u0 < start[k]`` (the last state when u0 is at or above every entry), ``start`` the cumulative
  stationary law of (s, a), P(s, a) ∝ S_s(a) for a < L and ∝ S_s(L)/(1 − ρ_s) for a = L
  (the part by its stationary share E D_s / (E D_0 + E D_1), the age by the forward-recurrence
  law), summed in index order by ``numpy.cumsum``;
* every later draw, from the previous draw's z = s·L + a − 1: if ``u0 < cont[z]`` the sojourn
  goes on, z ← z + 1 unless a = L (then z stays); else the other part's first age, z ← (1 − s)·L;

then V from part s = z ≥ L with (u1, u2) exactly as the iid draw.  Only comparisons of u0 with the
tables' doubles: the tables are computed once here (:func:`chain_tables`) and handed to every
backend (the C loop, the exported C) as doubles, so the parts agree bit for bit.

A geometric law (pmf = (1 − ρ)ρ^{d−1}, any L) is the two-state chain in distribution: every
cont_s(a) is ρ_s (up to rounding); so κ = ρ_0 + ρ_1 − 1 (the tests check it).

:func:`chain_states` is the reference (numpy) implementation, one Python step per sojourn (the
sojourn's end found by a vectorised comparison over a window of draws).
:func:`indicator_autocovariance` is the stationary autocovariance of the high part's indicator,
Cov(1{s_n = 1}, 1{s_{n+h} = 1}), h = 0 … H, by propagating the chain (exact for the chain: no
truncation but H).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import SymfallError

__all__ = ["DwellLaw", "dwell_law", "ChainTables", "chain_tables", "chain_states",
           "indicator_autocovariance", "stationary_share", "drive_autocorrelation",
           "solve_semi_markov_epsilon", "semi_markov_mixture"]

#: The longest table a law may have (entries of ``pmf``): the chain then has 2L ≤ 2^17 states,
#: L = len(pmf) + 1, the C loop's bound.
MAX_TABLE = (1 << 16) - 1


@dataclass(frozen=True)
class DwellLaw:
    """One part's sojourn law [steps]: P(D = d) = pmf[d − 1] for d < L, a geometric tail of
    ratio ρ (``tail_ratio``) from L = len(pmf) + 1 on, with mass 1 − Σ pmf."""

    pmf: tuple[float, ...]
    tail_ratio: float

    @property
    def tail_start(self) -> int:
        """L: the first duration of the tail."""
        return len(self.pmf) + 1

    @property
    def tail_mass(self) -> float:
        """P(D ≥ L)."""
        return max(0.0, 1.0 - math.fsum(self.pmf))

    def survival(self, ages: int) -> np.ndarray:
        """S(a) = P(D ≥ a) for a = 1 … ``ages`` (≥ L − 1: the tail's S(L)ρ^{a−L} beyond L)."""
        pmf = np.asarray(self.pmf, dtype=float)
        head = self.tail_mass + np.concatenate([np.cumsum(pmf[::-1])[::-1], [0.0]])
        out = np.empty(ages)
        k = min(ages, head.size)
        out[:k] = head[:k]
        if ages > head.size:
            out[head.size:] = head[-1] * self.tail_ratio ** np.arange(1, ages - head.size + 1)
        return out

    def mean(self) -> float:
        """E D [steps] = Σ_{a ≥ 1} S(a)."""
        L = self.tail_start
        s = self.survival(L)
        return float(math.fsum(s[:-1]) + s[-1] / (1.0 - self.tail_ratio))

    def pmf_at(self, d: np.ndarray) -> np.ndarray:
        """P(D = d) for durations d ≥ 1."""
        d = np.asarray(d, dtype=int)
        L = self.tail_start
        pmf = np.asarray(self.pmf, dtype=float)
        out = (1 - self.tail_ratio) * self.tail_mass * self.tail_ratio ** np.maximum(d - L, 0)
        head = d < L
        out[head] = pmf[d[head] - 1]
        return out

    def to_dict(self) -> dict:
        return {"pmf": list(self.pmf), "tail_ratio": self.tail_ratio}


def dwell_law(obj, where: str = "law") -> DwellLaw:
    """A :class:`DwellLaw` from its JSON form (``{"pmf": [...], "tail_ratio": ρ}``); SymfallError
    (one line) for a pmf that is not a list of probabilities with sum ≤ 1, or ρ outside [0, 1)."""
    if isinstance(obj, DwellLaw):
        return obj
    if not isinstance(obj, Mapping):
        raise SymfallError(f"{where} is not an object with pmf and tail_ratio")
    pmf, rho = obj.get("pmf"), obj.get("tail_ratio")
    if not isinstance(pmf, (list, tuple)) or not 1 <= len(pmf) <= MAX_TABLE or not all(
            isinstance(p, (int, float)) and not isinstance(p, bool) and 0 <= p <= 1
            for p in pmf):
        raise SymfallError(f"{where}.pmf must be a list of 1 to {MAX_TABLE} probabilities "
                           "(P(D = 1), P(D = 2), …)")
    if math.fsum(pmf) > 1 + 1e-9:
        raise SymfallError(f"{where}.pmf sums to {math.fsum(pmf):.12g} > 1")
    if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not 0 <= rho < 1:
        raise SymfallError(f"{where}.tail_ratio must be a number in [0, 1), got {rho!r}")
    law = DwellLaw(tuple(float(p) for p in pmf), float(rho))
    if law.tail_mass == 0 and pmf[-1] == 0:
        raise SymfallError(f"{where}.pmf's last entry must be > 0 when the pmf sums to 1 "
                           "(no tail)")
    return law


@dataclass(frozen=True)
class ChainTables:
    """The chain's tables (module docstring): L ages per part, ``cont`` (2L continuation
    thresholds, state z = s·L + a − 1), ``start`` (2L cumulative stationary probabilities),
    ``pi`` (the stationary law of z) and the stationary share of the low part."""

    ages: int
    cont: np.ndarray
    start: np.ndarray
    pi: np.ndarray
    low_share: float

    def vector(self) -> tuple[float, ...]:
        """(2L, cont…, start…): the C loop's tail of the mixture vector."""
        return (float(self.cont.size), *self.cont.tolist(), *self.start.tolist())


def chain_tables(gaps, bursts) -> ChainTables:
    """The tables of the chain whose low sojourns follow ``gaps`` and high ones ``bursts``
    (:class:`DwellLaw` or their JSON forms)."""
    laws = (dwell_law(gaps, "gaps"), dwell_law(bursts, "bursts"))
    L = max(law.tail_start for law in laws)
    cont, weight = [], []
    for law in laws:
        s = law.survival(L + 1)  # S(1) … S(L + 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(s[:-1] > 0, s[1:] / np.where(s[:-1] > 0, s[:-1], 1.0), 0.0)
        c[L - 1] = law.tail_ratio
        cont.append(c)
        w = s[:L].copy()
        w[L - 1] = s[L - 1] / (1.0 - law.tail_ratio)
        weight.append(w)
    pi = np.concatenate(weight)
    pi = pi / math.fsum(pi)
    return ChainTables(L, np.concatenate(cont), np.cumsum(pi), pi,
                       float(math.fsum(pi[:L])))


def stationary_share(gaps, bursts) -> float:
    """The chain's stationary share of the low part, E D_low / (E D_low + E D_high)."""
    a, b = dwell_law(gaps, "gaps").mean(), dwell_law(bursts, "bursts").mean()
    return a / (a + b)


def _start_state(u0: float, start: np.ndarray) -> int:
    """The first index k with u0 < start[k], else the last."""
    return int(min(np.searchsorted(start, u0, side="right"), start.size - 1))


def chain_states(u0, tables: ChainTables, previous: int | None = None) -> np.ndarray:
    """The state z of each draw of one trajectory from its u0's (module docstring); the part is
    ``z >= tables.ages`` (True: high).  ``previous`` is the state of the draw before ``u0[0]``
    (a later chunk of the trajectory's stream); None starts the trajectory (stationary)."""
    u0 = np.asarray(u0, dtype=float).ravel()
    n, L, cont = u0.size, tables.ages, tables.cont
    z = np.empty(n, dtype=np.int64)
    if n == 0:
        return z
    i = 0
    if previous is None:
        z[0], i = _start_state(float(u0[0]), tables.start), 1
        prev = int(z[0])
    else:
        prev = int(previous)
    while i < n:
        base = L if prev >= L else 0
        a = prev - base  # 0-based age of the previous draw
        j, window = i, 64
        while True:  # the sojourn goes on at draw k iff u0[k] < cont[base + min(a + k - i, L-1)]
            stop = min(n, j + window)
            ages = np.minimum(a + np.arange(j - i, stop - i), L - 1)
            ends = np.flatnonzero(u0[j:stop] >= cont[base + ages])
            if ends.size or stop == n:
                end = j + int(ends[0]) if ends.size else n
                break
            j, window = stop, window * 2
        z[i:end] = base + np.minimum(a + 1 + np.arange(end - i), L - 1)
        if end == n:
            break
        z[end] = L - base  # the other part's first age
        prev, i = int(z[end]), end + 1
    return z


def indicator_autocovariance(tables: ChainTables, lags: int) -> np.ndarray:
    """Cov(1{s_n = high}, 1{s_{n+h} = high}) of the stationary chain, h = 0 … ``lags``."""
    L, cont = tables.ages, tables.cont
    nxt = np.arange(2 * L)
    nxt = np.where(nxt % L == L - 1, nxt, nxt + 1)
    other = np.where(np.arange(2 * L) >= L, 0, L)
    high = (np.arange(2 * L) >= L).astype(float)
    share = 1.0 - tables.low_share
    f = high.copy()  # f_h(z) = P(high at n + h | z at n)
    out = np.empty(lags + 1)
    for h in range(lags + 1):
        out[h] = float(np.dot(tables.pi, high * f)) - share * share
        f = cont * f[nxt] + (1.0 - cont) * f[other]
    return out


def drive_autocorrelation(tables: ChainTables, mix):
    """H → ρ_η(1 … H) = (m_high − m_low)² Cov(1{high}_n, 1{high}_{n+h}) / σ_η², the drive's
    autocorrelation for the superposition ``mix`` (its parts' means and variance σ_η²)."""
    scale = (float(mix.second.mean) - float(mix.first.mean)) ** 2 / float(mix.variance)
    return lambda lags: scale * indicator_autocovariance(tables, lags)[1:]


def solve_semi_markov_epsilon(omega2: float, lam: float, k2: float, disc: str,
                              tables: ChainTables, mix) -> tuple:
    """The ε of the semi-Markov drive (:func:`symfall.symbolic.semi_markov_epsilon.
    solve_drive_epsilon`): (solution, its record); the bound r is the persistent share of var η
    (:func:`symfall.mixtures.chain.persistent_share`)."""
    from .chain import persistent_share
    from ..symbolic.semi_markov_epsilon import solve_drive_epsilon

    return solve_drive_epsilon(omega2, lam, k2, disc, drive_autocorrelation(tables, mix),
                               persistent_share(mix))


def semi_markov_mixture(mix, omega2: float, lam: float, k2: float, discretisation: str,
                        chain: Mapping) -> tuple:
    """(ε's solution, its record, the mixture's ``noise`` and ``chain`` keys) of the semi-Markov
    chain ``chain`` (its ``gaps`` and ``bursts`` laws) for the superposition ``mix``, whose
    weight must be the chain's stationary share of the low part."""
    from .chain import persistent_share

    tables = chain_tables(chain.get("gaps"), chain.get("bursts"))
    if not math.isclose(tables.low_share, mix.weight, rel_tol=1e-9, abs_tol=1e-12):
        raise SymfallError(f"the semi-Markov chain's stationary share of the low part, "
                           f"{tables.low_share:.12g}, is not the superposition's weight "
                           f"{mix.weight:.12g}")
    solution, record = solve_semi_markov_epsilon(omega2, lam, k2, discretisation, tables, mix)
    body = {k: v for k, v in chain.items() if k not in ("kappa", "p", "q")}
    return solution, record, {"noise": "semi-markov",
                              "chain": {**body, "r": persistent_share(mix),
                                        "low_share": tables.low_share}}
