r"""The library's moments, corrected for the tracking noise (errors in variables).

The fit sees the data only through the Gram matrix G = mean θθᵀ, the column means m = mean θ
(the soft-Lasso constraint m·b = 0) and the velocity's moments v̄, var v, E v'² (for σ², λ, k²).
With white Gaussian tracking noise of variance σ² and shape S (:mod:`symfall.series.noise`),
:mod:`symfall.symbolic.measurement` gives the unbiased estimates of their noise-free values:

    G(σ²) = G₀ − σ² ½ A·(1, μ) + σ⁴ G₂,   m(σ²) = m₀ − σ² m₁,
    var s = var v − σ² S_vv,              E s'² = E v'² − σ² S_{v'v'},

where μ are the means of the nine library terms and A the coefficients of D_S(θ_iθ_j) in them.
:class:`LibraryMoments` holds the data's part (sums over rows, so that a bootstrap replicate is
a sum over resampled blocks) and evaluates the corrected moments at any σ² (the sensitivity to
the noise level, the intervals that carry its uncertainty).  σ² = 0 is the plain estimator.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import SymfallError
from ..symbolic.expressions import TERM_NAMES
from ..symbolic.measurement import constant_terms, operator_coefficients

__all__ = ["LibraryMoments", "Corrected", "library_moments", "block_sums"]

_I = {name: i for i, name in enumerate(TERM_NAMES)}


@dataclass(frozen=True, eq=False)
class Corrected:
    """The moments at one noise level σ²: ``gram`` (k×k), ``means`` (k) over the fitted terms,
    ``vbar`` [velocity], ``var`` [velocity²] of the signal, ``dv2`` = E s'² [velocity²/step²]
    (arrays with a leading replicate axis when several levels or replicates are evaluated)."""

    gram: np.ndarray
    means: np.ndarray
    means9: np.ndarray
    vbar: np.ndarray | float
    var: np.ndarray | float
    dv2: np.ndarray | float


@dataclass(frozen=True, eq=False)
class LibraryMoments:
    """Sums over the n library rows: ``gg`` Σ θθᵀ over the fitted ``names`` (k×k), ``t9`` Σ of
    the nine library terms; with the noise's ``shape`` S and its constants (module docstring)."""

    names: tuple[str, ...]
    n: int
    gg: np.ndarray
    t9: np.ndarray
    shape: np.ndarray

    @functools.cached_property
    def _constants(self):
        a = operator_coefficients(self.names, self.shape)
        _, g2 = constant_terms(self.names, self.shape)
        m1_all, _ = constant_terms(TERM_NAMES, self.shape)
        return a, m1_all, g2

    def at(self, sigma2, gg=None, t9=None, n=None) -> Corrected:
        """The corrected moments at noise variance ``sigma2`` [observation unit²] (a number or
        an array of B levels); ``gg``, ``t9``, ``n`` (B replicates' sums) replace the data's."""
        a, m1, g2 = self._constants
        gg = self.gg if gg is None else gg
        t9 = self.t9 if t9 is None else t9
        n = self.n if n is None else n
        s2 = np.asarray(sigma2, dtype=float)
        nn = np.asarray(n, dtype=float)
        mu = t9 / nn[..., None] if nn.ndim else t9 / nn
        g0 = gg / (nn[..., None, None] if nn.ndim else nn)
        basis = np.concatenate([np.ones(mu.shape[:-1] + (1,)), mu], axis=-1)
        g1 = 0.5 * np.einsum("ijl,...l->...ij", a, basis)
        sx = s2[..., None, None] if s2.ndim else s2
        gram = g0 - sx * g1 + sx * sx * g2
        idx = [_I[t] for t in self.names]
        sv = s2[..., None] if s2.ndim else s2
        means9 = mu - sv * m1
        vbar = mu[..., _I["v"]]
        var = means9[..., _I["v^2"]] - vbar**2
        return Corrected(gram=0.5 * (gram + np.swapaxes(gram, -1, -2)), means=means9[..., idx],
                         means9=means9, vbar=vbar, var=var, dv2=means9[..., _I["dv^2"]])


def _theta9(d) -> np.ndarray:
    from .library import library_matrix

    return library_matrix(d, TERM_NAMES)


def library_moments(d, names: Sequence[str], shape: np.ndarray,
                    theta9: np.ndarray | None = None) -> LibraryMoments:
    """The sums of :class:`LibraryMoments` over the rows of ``d`` (Derivatives)."""
    theta9 = _theta9(d) if theta9 is None else theta9
    idx = [_I[t] for t in names]
    with np.errstate(over="ignore", invalid="ignore"):
        th = theta9[idx]
        gg = th @ th.T
        t9 = theta9.sum(axis=1)
    if not (np.all(np.isfinite(gg)) and np.all(np.isfinite(t9))):
        raise SymfallError("the library's products overflow (velocities or derivatives too large "
                           f"for double precision, |v| up to {np.max(np.abs(d.v)):.3g}): rescale "
                           "the series (another velocity unit)")
    return LibraryMoments(names=tuple(names), n=int(d.n), gg=0.5 * (gg + gg.T), t9=t9,
                          shape=np.asarray(shape, dtype=float))


def block_sums(theta9: np.ndarray, names: Sequence[str], length: int) -> tuple:
    """(Σ θθᵀ, Σ θ₉, rows) of each block of ``length`` consecutive rows (the last block may be
    shorter): what a block bootstrap replicate adds up."""
    k9, n = theta9.shape
    blocks = max(1, math.ceil(n / length))
    idx = [_I[t] for t in names]
    th = theta9[idx]
    edges = np.minimum(np.arange(blocks + 1) * length, n)
    gg = np.empty((blocks, len(idx), len(idx)))
    t9 = np.empty((blocks, k9))
    for b in range(blocks):
        part = th[:, edges[b]:edges[b + 1]]
        gg[b] = part @ part.T
        t9[b] = theta9[:, edges[b]:edges[b + 1]].sum(axis=1)
    return gg, t9, np.diff(edges).astype(float)
