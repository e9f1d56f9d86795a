r"""A simulated motion read the way a tracker reads one: the measurement models of the fit.

The likelihood (docs/paper.md §9) models how the motion was read: white noise of σ on a measured
velocity, or white noise of σ on positions whose central difference is the velocity.
:func:`observe` does the same to a simulated velocity ``v`` (velocity units, one step ``dt``
[s] apart), so that a model is judged where its data were observed (``symfall check --refit``,
the report's self-consistency refit):

* ``"velocity"``: y_n = v_n + σ e_n;
* ``"position"``: the positions z integrated from v (piecewise linear between the steps,
  z_{n+1} = z_n + dt (v_n + v_{n+1})/2), z + σ e, differenced: y_n = (z_{n+1} − z_{n−1})/(2 dt)
  (two samples shorter).

e_n are standard normals of numpy's PCG64(SeedSequence(seed, spawn_key=(run,))).
"""

from __future__ import annotations

import numpy as np

from ..errors import SymfallError

__all__ = ["observe"]


def observe(v, measurement: str, sigma: float, dt: float, seed: int, run: int = 0) -> np.ndarray:
    """The observed velocity of the simulated ``v`` (module docstring)."""
    v = np.asarray(v, dtype=float).ravel()
    if not (sigma >= 0 and np.isfinite(sigma)):
        raise SymfallError(f"the tracking noise's level must be a finite number >= 0, got {sigma}")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed),
                                                                     spawn_key=(int(run),))))
    if measurement == "velocity":
        return v + sigma * rng.standard_normal(v.size)
    if measurement == "position":
        z = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
        z = z + sigma * rng.standard_normal(z.size)
        return (z[2:] - z[:-2]) / (2 * dt)
    raise SymfallError(f"unknown measurement {measurement!r} (velocity or position)")
