r"""The three backends of the simulator, run by :func:`symfall.simulate`.

Each backend runs the recursion (newmain) in its affine form
v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n (velocity units, one step = one sample) over the
streams of :mod:`symfall.simulation.streams`, evaluating the step in the same order:

* ``python``: numpy sampling and a plain Python loop (the reference);
* ``casadi``: the CasADi step in a ``mapaccum`` of :data:`_CASADI_CHUNK` steps, run by CasADi's
  virtual machine;
* ``c``: the generated C kernel (:mod:`symfall.simulation.kernel`; M ≥ 2 trajectories run on all cores),
  which falls back to ``casadi`` with a warning when no C compiler works.
"""

from __future__ import annotations

import functools
import os
import warnings
from typing import Any

import numpy as np

from .. import symbolic as sym
from ..checks import integer
from ..errors import SymfallError
from .setup import SimulationSetup, initial_value, setup_from_model
from .streams import noise_chunks, sampler, trajectory_generators

__all__ = ["simulate_velocities", "BACKENDS"]

#: The simulator backends.
BACKENDS: tuple[str, ...] = ("python", "casadi", "c")

_CASADI_CHUNK = 4096


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------
def _initial(sample, rng, random_init: bool, v0: float, v1: float) -> tuple[float, float]:
    """(v_0, v_1): two draws V of the stream with ``random_init``, else the given values."""
    if random_init:
        v = sample(2, rng)
        return float(v[0]), float(v[1])
    return v0, v1


def _run_python(setup, gens, steps, burn_in, random_init, v0, v1) -> np.ndarray:
    """The reference backend: the step of (newmain) in a plain Python loop, (M, N) velocities."""
    phi1, phi2, psi, mu = setup.coefficients
    out = np.empty((len(gens), steps))
    for j, rng in enumerate(gens):
        sample = sampler(setup)  # one per trajectory (the chain's noise carries its part)
        vp, vn = _initial(sample, rng, random_init, v0, v1)
        values = []
        for eta in noise_chunks(sample, setup, rng, burn_in + steps):
            for e in eta.tolist():
                vp, vn = vn, mu + phi1 * vn + phi2 * vp + psi * e  # same order as symfall_step
                values.append(vn)
        out[j] = values[burn_in:]
    return out


@functools.lru_cache(maxsize=None)
def _casadi_chunk_function():
    """The CasADi state step (v_{n−1}, v_n) → (v_n, v_{n+1}) as a mapaccum of _CASADI_CHUNK."""
    import casadi as ca

    from .kernel import step_function_affine

    step = step_function_affine()
    x = ca.SX.sym("x", 2)            # (v_{n−1}, v_n)
    eta = ca.SX.sym("eta")
    c = ca.SX.sym("c", 4)            # (φ1, φ2, ψ, μ)
    v_next = step(x[0], x[1], eta, c[0], c[1], c[2], c[3])
    f = ca.Function("soft_lasso_state_step", [x, eta, c], [ca.vertcat(x[1], v_next)])
    return f.mapaccum("soft_lasso_chunk", _CASADI_CHUNK)


def _run_casadi(setup, gens, steps, burn_in, random_init, v0, v1) -> np.ndarray:
    """The CasADi backend: the step of (newmain) by CasADi's virtual machine, (M, N)."""
    import casadi as ca

    # the coefficients by CasADi's virtual machine, once
    coef = np.array([float(c) for c in
                     sym.ar2_coefficients_function(setup.discretisation)(*setup.params)])
    chunk = _casadi_chunk_function()
    coefs = np.tile(coef[:, None], (1, _CASADI_CHUNK))
    out = np.empty((len(gens), steps))
    total = burn_in + steps
    for j, rng in enumerate(gens):
        sample = sampler(setup)  # one per trajectory (the chain's noise carries its part)
        vp, vn = _initial(sample, rng, random_init, v0, v1)
        x = ca.DM([vp, vn])
        values = np.empty(total)
        done = 0
        for eta in noise_chunks(sample, setup, rng, total):
            for s in range(0, eta.size, _CASADI_CHUNK):
                part = eta[s:s + _CASADI_CHUNK]
                n = part.size
                padded = part if n == _CASADI_CHUNK else np.concatenate(
                    [part, np.zeros(_CASADI_CHUNK - n)])
                xs = np.asarray(chunk(x, padded[None, :], coefs))
                values[done:done + n] = xs[1, :n]
                x = ca.DM(xs[:, n - 1])
                done += n
        out[j] = values[burn_in:]
    return out


def _threads() -> int:
    """The cores this process may run on (the C loop's threads)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _run_c(setup, gens, steps, burn_in, random_init, v0, v1) -> np.ndarray:
    """The C backend: the generated kernel, trajectories in threads, (M, N) velocities."""
    from .kernel import load_kernel, states_of

    kernel = load_kernel()
    return kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                      random_init=random_init, v0=v0, v1=v1, burn_in=burn_in, steps=steps,
                      states=states_of(gens), trajectories=len(gens), nthreads=_threads())


_RUNNERS = {"python": _run_python, "casadi": _run_casadi, "c": _run_c}


# --------------------------------------------------------------------------------------------
# The velocities of symfall.simulate
# --------------------------------------------------------------------------------------------
def _run_sizes(backend: str, steps: Any, burn_in: Any, trajectories: Any) -> tuple[int, int, int]:
    """(N steps, burn-in steps, M trajectories), checked, and the result's memory checked."""
    if backend not in BACKENDS:
        raise SymfallError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    steps = integer(steps, "the number of steps N", 1)
    burn_in = integer(burn_in, "the burn-in", 0)
    m = 1 if trajectories is None else integer(trajectories, "the number of trajectories M", 1)
    from ..inputs import check_memory

    check_memory(8 * m * steps, f"{m} trajector{'y' if m == 1 else 'ies'} of {steps} steps")
    return steps, burn_in, m


def _run_backend(backend: str, setup: SimulationSetup, gens, steps: int, burn_in: int,
                 random_init: bool, v0: float, v1: float) -> np.ndarray:
    """(M, N) velocities by ``backend``; ``c`` falls back to ``casadi`` without a compiler."""
    if backend == "c":
        from ..compiling import CompilerUnavailable

        try:
            return _run_c(setup, gens, steps, burn_in, random_init, v0, v1)
        except CompilerUnavailable as exc:
            warnings.warn(f"{exc.summary}; using the casadi backend")
            return _run_casadi(setup, gens, steps, burn_in, random_init, v0, v1)
    return _RUNNERS[backend](setup, gens, steps, burn_in, random_init, v0, v1)


def _check_finite(out: np.ndarray) -> None:
    """A guard (a stationary recursion stays finite): the step is linear with finite noise, so
    a non-finite value would stay non-finite to the end; the last column tells."""
    if not np.isfinite(out[:, -1]).all():
        raise SymfallError("the simulated trajectory is not finite")


def simulate_velocities(model: Any, steps: int, seed: Any = None, backend: str = "c",
                        v0: float | None = None, v1: float | None = None, burn_in: int = 0,
                        trajectories: int | None = None, random_init: bool = False,
                        discretisation: str | None = None) -> np.ndarray:
    """The velocities of :func:`symfall.simulate` (its ``stats=False`` case, with its
    parameters and errors): the model checked, the streams made, the backend run.  Call
    :func:`symfall.simulate`; this is its step below the pattern statistics, for this stage's
    own benchmarks."""
    steps, burn_in, m = _run_sizes(backend, steps, burn_in, trajectories)
    if random_init and (v0 is not None or v1 is not None):
        raise SymfallError("give either initial values (v0, v1) or random_init, not both")
    setup = setup_from_model(model, discretisation)
    a = initial_value(v0, setup.vbar, "v0")
    b = initial_value(v1, setup.vbar, "v1")
    gens = trajectory_generators(seed, m)
    out = _run_backend(backend, setup, gens, steps, burn_in, random_init, a, b)
    _check_finite(out)
    return out[0] if trajectories is None else out
