r"""The sampling stream contract: uniforms → velocities.

The simulator draws its noise η_n = V_n − E V from an empirical distribution of the velocity v
(docs/paper.md §3).  Its C loop reimplements the sampling bit for bit, so the stream and the
floating-point expressions are part of the interface and must not change:

1. ``Superposition.sample(n, rng)`` draws ``u = rng.random((n, 3))``: three doubles per sample, in
   row-major order, so the stream order is u[0,0], u[0,1], u[0,2], u[1,0], ….
   ``Uniform/Wigner/Triangular.sample(n, rng)`` draws ``u = rng.random((n, 2))`` (two doubles per
   sample, same order) and uses (u1, u2) = (u[i,0], u[i,1]).
2. Sample i of a superposition takes the first part if ``u[i,0] < weight`` and the second part
   otherwise; within the chosen part it uses (u1, u2) = (u[i,1], u[i,2]).
3. Within a part, with its parameters a, b (and mode), exactly these expressions, evaluated in this
   order (IEEE double, left to right, ``sqrt``/``cos`` of the C library, π = ``np.pi`` =
   3.141592653589793 = ``M_PI``):

   * uniform:     ``a + (b - a) * u1``                               (u2 is drawn and unused)
   * triangular:  ``a + sqrt(u1 * (b - a) * (mode - a))``     if ``u1 < (mode - a) / (b - a)``,
                  ``b - sqrt((1 - u1) * (b - a) * (b - mode))`` otherwise (inverse cdf; u2 unused)
   * wigner:      ``0.5 * (a + b) + 0.5 * (b - a) * sqrt(u1) * cos(2 * pi * u2)``
                  (disc projection: the point (√u1 cos 2πu2, √u1 sin 2πu2) is uniform in the unit
                  disc, and its projection on a diameter is semicircle-distributed on (−1, 1)).

:func:`transform_uniforms` is that whole map (u → V) as one vectorised function; the C kernel copies
it.  ``rng.random`` is numpy's ``Generator.random`` (float64, for PCG64: ``(next_uint64 >> 11) *
2**-53``).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .family_expressions import PARAM_NAMES, check_family
from ..errors import SymfallError

__all__ = ["part_transform", "parts_transform", "transform_uniforms", "sample_count"]


def part_transform(family: str, params: Sequence[float], u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """One part's map (u1, u2) -> V [velocity], exactly the expressions of the module docstring."""
    if family == "uniform":
        a, b = params
        return a + (b - a) * u1
    if family == "wigner":
        a, b = params
        return 0.5 * (a + b) + 0.5 * (b - a) * np.sqrt(u1) * np.cos(2 * np.pi * u2)
    a, mode, b = params
    left = u1 < (mode - a) / (b - a)
    # Each branch is evaluated only where it applies (no sqrt of a negative number elsewhere).
    out = np.empty_like(u1)
    ul, ur = u1[left], u1[~left]
    out[left] = a + np.sqrt(ul * (b - a) * (mode - a))
    out[~left] = b - np.sqrt((1 - ur) * (b - a) * (b - mode))
    return out


def _params_of(component: Any, family: str) -> tuple[float, ...]:
    """The parameters of a component (a distribution, or a dict with a, b [, mode])."""
    if isinstance(component, Mapping):
        try:
            return tuple(float(component[n]) for n in PARAM_NAMES[family])
        except KeyError as exc:
            raise SymfallError(f"{family} component needs key {exc.args[0]!r}") from None
    if getattr(component, "family", None) != family:
        raise SymfallError(f"component {component!r} is not of family {family!r}")
    return component.params


def transform_uniforms(u, weight: float, family: str, components: Sequence[Any]) -> np.ndarray:
    """Map uniforms u (n × 3) to velocities of the two-part superposition (the stream contract).

    Parameters
    ----------
    u : array_like, shape (n, 3)
        Uniforms on [0, 1), as drawn by ``rng.random((n, 3))``.
    weight : float
        w, the probability of the first (low-velocity) part.
    family : {"uniform", "wigner", "triangular"}
    components : sequence of two distributions (or dicts with ``a``, ``b`` [, ``mode``])

    Returns
    -------
    numpy.ndarray, shape (n,)
        V_i: from the first part if ``u[i, 0] < weight``, else from the second, each part mapping
        (u1, u2) = (u[i, 1], u[i, 2]) by the expressions of the module docstring.
    """
    check_family(family)
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != 3:
        raise SymfallError(f"transform_uniforms needs u of shape (n, 3), got {u.shape}")
    if len(components) != 2:
        raise SymfallError(f"a superposition has two components, got {len(components)}")
    params = tuple(_params_of(c, family) for c in components)
    return parts_transform(u, u[:, 0] < weight, family, params)


def parts_transform(u: np.ndarray, first: np.ndarray, family: str, params) -> np.ndarray:
    """V_i from the part ``first[i]`` chooses (True: the first part, parameters ``params[0]``)
    with (u1, u2) = (u[i, 1], u[i, 2]) (``u`` n × 3; rule 3 of the module docstring)."""
    out = np.empty(u.shape[0])
    out[first] = part_transform(family, params[0], u[first, 1], u[first, 2])
    out[~first] = part_transform(family, params[1], u[~first, 1], u[~first, 2])
    return out


def sample_count(n) -> int:
    """``n`` as the number of samples to draw, an integer >= 0 (a bool is refused)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise SymfallError(f"the number of samples must be an integer >= 0, got {n!r}")
    return int(n)
