r"""The soft-Lasso simulator: the recursion (newmain) driven by noise from the model's mixture.

With x_n = v_n − v̄ and unit time step (one sample), the recursion (newmain) reads
(paper discretisation) (1+ε) x_{n+1} = 2(1 − ω² − ελ) x_n − (1−ε) x_{n−1} + 2ω² k η_n, i.e.

    v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n,

with (φ1, φ2, ψ, μ) = :func:`symfall.symbolic.ar2_coefficients_function` (ε, ω², λ, v̄, k),
computed once.  The "consistent" discretisation (ω² in place of 2ω², NOTES.md §3) is selectable.

What comes from the model (``docs/model-file.md``): ω² = ``params.omega2`` (per step²),
λ = ``params.lam`` (per step), the discretisation (top-level ``discretisation``), and from
``mixture``: v̄ = ``mean`` (velocity units), k = sqrt(``k2``), ε = ``epsilon.selected``, and the
components; the noise is η_n = V_n − v̄ with V_n drawn from the mixture.

Random streams (the seed rule).  Trajectory j (0-based) reads its own stream
``numpy.random.Generator(numpy.random.PCG64(numpy.random.SeedSequence(seed, spawn_key=(j,))))``;
a single trajectory is trajectory 0.  So ``simulate(m, seed=s, trajectories=M)[j]`` equals
``simulate(m, seed=s, trajectories=j + 1)[j]`` for every M, and ``simulate(m, seed=s)`` equals
``simulate(m, seed=s, trajectories=M)[0]``.  Within a stream: with ``random_init`` first the two
initial values v_0, v_1 (two draws V of the mixture, in that order), then the noise η_n of each
step in step order, burn-in steps included.  Each draw V uses three doubles of the stream (the
contract of :meth:`symfall.distributions.Superposition.sample`).  The C backend reproduces the
stream bit for bit (``symfall/simulation/csrc/symfall_pcg64.h``).

Backends: ``python`` (numpy sampling, a plain Python loop: the reference), ``casadi`` (the
CasADi step in a ``mapaccum``, run by CasADi's virtual machine), ``c`` (generated C, see
:mod:`symfall.ckernel`; M ≥ 2 trajectories run on all cores).  All three give the same numbers
for the same seed (to rounding: they evaluate the step in the same order).

>>> import symfall  # doctest: +SKIP
>>> v = symfall.simulate(symfall.load_model("model.json"), steps=1000, seed=1)  # doctest: +SKIP
"""

from __future__ import annotations

import functools
import math
import numbers
import os
import warnings
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .. import symbolic as sym
from ..errors import InadmissibleError, SymfallError

__all__ = ["simulate", "SimulationSetup", "setup_from_model", "trajectory_generators",
           "BACKENDS", "FAMILIES"]

#: The simulator backends.
BACKENDS: tuple[str, ...] = ("python", "casadi", "c")
from ..vocabulary import FAMILIES  # noqa: E402 - re-exported

_CHUNK = 1 << 15  # draws per numpy sampling call (bounded memory for long runs)
_CASADI_CHUNK = 4096


# --------------------------------------------------------------------------------------------
# The parameters, checked at the door
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SimulationSetup:
    """Everything the recursion needs, validated.

    Attributes
    ----------
    discretisation : "paper" or "consistent".
    eps : ε (dimensionless), the selected admissible root of (epsilonequation).
    omega2 : ω² (per step²).
    lam : λ (per step).
    vbar : v̄ = E V (velocity units), the mixture's mean.
    k : k = sqrt(k²) (dimensionless).
    family : mixture family ("uniform", "triangular", "wigner").
    weight : w, probability of the first (low-velocity) part.
    components : ((a1, b1, mode1), (a2, b2, mode2)); modes are NaN unless triangular.
    coefficients : (φ1, φ2, ψ, μ) of v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n.
    spectral_radius : max |z| over the roots of z² − φ1 z − φ2 (< 1: stationary).
    """

    discretisation: str
    eps: float
    omega2: float
    lam: float
    vbar: float
    k: float
    family: str
    weight: float
    components: tuple[tuple[float, float, float], tuple[float, float, float]]
    coefficients: tuple[float, float, float, float]
    spectral_radius: float

    @property
    def params(self) -> tuple[float, float, float, float, float]:
        """(ε, ω², λ, v̄, k), the inputs of the coefficient function."""
        return (self.eps, self.omega2, self.lam, self.vbar, self.k)

    @property
    def mixture_vector(self) -> tuple[float, ...]:
        """(w, a1, b1, mode1, a2, b2, mode2, v̄) for the C kernel (mode 0 unless triangular)."""
        (a1, b1, c1), (a2, b2, c2) = self.components
        c1 = 0.0 if math.isnan(c1) else c1
        c2 = 0.0 if math.isnan(c2) else c2
        return (self.weight, a1, b1, c1, a2, b2, c2, self.vbar)

    def mixture_dict(self) -> dict:
        """The mixture as the model file's ``mixture`` object (family, weight, components)."""
        comps = []
        for a, b, c in self.components:
            d = {"a": a, "b": b}
            if self.family == "triangular":
                d["mode"] = c
            comps.append(d)
        return {"family": self.family, "weight": self.weight, "components": comps,
                "mean": self.vbar}

    def to_dict(self) -> dict:
        """JSON form."""
        phi1, phi2, psi, mu = self.coefficients
        return {"discretisation": self.discretisation, "eps": self.eps, "omega2": self.omega2,
                "lam": self.lam, "vbar": self.vbar, "k": self.k, "mixture": self.mixture_dict(),
                "coefficients": {"phi1": phi1, "phi2": phi2, "psi": psi, "mu": mu},
                "spectral_radius": self.spectral_radius}


def _as_dict(model: Any) -> Mapping:
    from ..model import Model

    if isinstance(model, Model):  # the keys the setup reads, without a deep copy
        return {"params": model.params, "mixture": model.mixture,
                "discretisation": model.discretisation, "admissible": model.admissible,
                "reason": model.reason}
    m = model.to_dict() if hasattr(model, "to_dict") else model
    if not isinstance(m, Mapping):
        raise SymfallError(f"a model must be a symfall Model or a dict, got {type(model).__name__}")
    return m


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or value is None:
        raise SymfallError(f"model: {what} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SymfallError(f"model: {what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise SymfallError(f"model: {what} must be finite, got {value!r}")
    return x


def _section(m: Mapping, key: str, what: str) -> Mapping:
    sec = m.get(key)
    if not isinstance(sec, Mapping):
        raise SymfallError(f"model has no {key!r} object{what}")
    return sec


def _spectral_radius(phi1: float, phi2: float) -> float:
    return float(max(abs(z) for z in np.roots([1.0, -phi1, -phi2])))


def _solves_epsilon_equation(eps: float, omega2: float, lam: float, k2: float, disc: str,
                             rel_tol: float = 1e-8) -> bool:
    """Whether ε is a root of (epsilonequation): |P(ε)| ≤ rel_tol · Σ_i |c_i ε^i|.

    P's coefficients c_i come from the derived polynomial
    (:func:`symfall.derivations.epsilon_polynomial_function`); a root stored to double
    precision has a relative residual near 1e-16, one rounded to a few digits fails.
    """
    from ..symbolic.derivations import epsilon_polynomial_function

    c = np.asarray(epsilon_polynomial_function(disc)(omega2, lam, k2), dtype=float).ravel()
    terms = c * eps ** np.arange(c.size)
    scale = float(np.sum(np.abs(terms)))
    return bool(scale > 0 and abs(float(np.sum(terms))) <= rel_tol * scale)


def setup_from_model(model: Any, discretisation: str | None = None) -> SimulationSetup:
    """Validate a model (``symfall.model.Model`` or its dict) and derive the recursion's setup.

    ``discretisation`` overrides the model's; when it differs from the one the mixture's ε was
    solved for, ε is solved again (:func:`symfall.epsilon.solve_epsilon`) for it.

    Raises
    ------
    SymfallError
        No mixture, a missing or non-finite parameter, an unknown family or discretisation,
        an invalid component, k² ≤ 0, or a stored ε that does not solve the ε equation.
    InadmissibleError
        (exit status 3; the one rule of docs/model-file.md) A model marked not admissible, or
        no admissible ε: none selected, ε ≤ 0, or a non-stationary recursion.
    """
    m = _as_dict(model)
    if m.get("admissible") is False:
        raise InadmissibleError(f"the model is not admissible: "
                                f"{m.get('reason') or 'no reason recorded'}")
    params = _section(m, "params", "")
    mixture = m.get("mixture")
    if not isinstance(mixture, Mapping):
        raise SymfallError("model has no mixture: run `symfall match` first")
    omega2 = _number(params.get("omega2"), "params.omega2 (ω²)")
    lam = _number(params.get("lam"), "params.lam (λ)")
    eps_info = mixture.get("epsilon")
    if not isinstance(eps_info, Mapping):
        raise SymfallError("model: mixture.epsilon is missing")
    model_disc = m.get("discretisation") or eps_info.get("discretisation") or "paper"
    solved_disc = eps_info.get("discretisation") or model_disc
    disc = discretisation or model_disc
    if disc not in sym.DISCRETISATIONS:
        raise SymfallError(f"unknown discretisation {disc!r}; choose one of "
                           f"{', '.join(sym.DISCRETISATIONS)}")
    family = mixture.get("family")
    if family not in FAMILIES:
        raise SymfallError(f"model: unknown mixture family {family!r}; choose one of "
                           f"{', '.join(FAMILIES)}")
    weight = _number(mixture.get("weight"), "mixture.weight (w)")
    if not 0.0 < weight < 1.0:
        raise SymfallError(f"model: mixture.weight (w) must be in (0, 1), got {weight:g}")
    comps = mixture.get("components")
    if not isinstance(comps, (list, tuple)) or len(comps) != 2:
        raise SymfallError("model: mixture.components must be a list of two objects")
    parts = []
    for i, comp in enumerate(comps, start=1):
        if not isinstance(comp, Mapping):
            raise SymfallError(f"model: mixture component {i} must be an object")
        a = _number(comp.get("a"), f"mixture component {i} a")
        b = _number(comp.get("b"), f"mixture component {i} b")
        if not a < b:
            raise SymfallError(f"model: mixture component {i} needs a < b, got a={a:g}, b={b:g}")
        mode = math.nan
        if family == "triangular":
            mode = _number(comp.get("mode"), f"mixture component {i} mode")
            if not a <= mode <= b:
                raise SymfallError(f"model: mixture component {i} mode {mode:g} is outside "
                                   f"[{a:g}, {b:g}]")
        parts.append((a, b, mode))
    vbar = _number(mixture.get("mean"), "mixture.mean (v̄)")
    k2 = _number(mixture.get("k2"), "mixture.k2 (k²)")
    if k2 <= 0:
        raise SymfallError(f"model: mixture.k2 (k²) must be > 0, got {k2:g}")
    if disc == solved_disc:
        eps_raw = eps_info.get("selected")
        if eps_raw is None:
            raise InadmissibleError("model: the mixture has no admissible ε "
                                    "(mixture.epsilon.selected is null)")
        eps = _number(eps_raw, "mixture.epsilon.selected (ε)")
    else:
        from ..symbolic.epsilon import solve_epsilon

        sol = solve_epsilon(omega2, lam, k2, disc)
        if sol.selected is None:
            raise InadmissibleError(f"no admissible ε for the {disc} discretisation: "
                                    f"{sol.failure_reason()}")
        eps = float(sol.selected)
    coef = tuple(float(c) for c in sym.ar2_coefficients_function(disc)(
        eps, omega2, lam, vbar, math.sqrt(k2)))
    if not all(math.isfinite(c) for c in coef):
        raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion's coefficients are not "
                                "finite")
    rho = _spectral_radius(coef[0], coef[1])
    if eps <= 0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: ε must be > 0")
    if not rho < 1.0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion is not stationary "
                                f"(spectral radius {rho:.6g} >= 1)")
    if disc == solved_disc and not _solves_epsilon_equation(eps, omega2, lam, k2, disc):
        raise SymfallError(f"inconsistent model: ε = {eps:g} does not solve the ε equation "
                           f"(epsilonequation) for this model's ω², λ and k² (re-run "
                           f"`symfall match`)")
    return SimulationSetup(disc, eps, omega2, lam, vbar, math.sqrt(k2), family, weight,
                           (parts[0], parts[1]), coef, rho)


# --------------------------------------------------------------------------------------------
# Random streams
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


# --------------------------------------------------------------------------------------------
# Sampling V from the mixture (the stream contract)
# --------------------------------------------------------------------------------------------
def _contract_sample(setup: SimulationSetup, n: int, rng: np.random.Generator) -> np.ndarray:
    """n draws V of the mixture by the stream contract (see :mod:`symfall.csrc` / module doc)."""
    u = rng.random((n, 3))
    first = u[:, 0] < setup.weight
    out = np.empty(n)
    for idx, (a, b, mode) in ((first, setup.components[0]), (~first, setup.components[1])):
        u1, u2 = u[idx, 1], u[idx, 2]
        if setup.family == "uniform":
            out[idx] = a + (b - a) * u1
        elif setup.family == "triangular":
            lo = u1 < (mode - a) / (b - a)
            out[idx] = np.where(lo, a + np.sqrt(u1 * (b - a) * (mode - a)),
                                b - np.sqrt((1 - u1) * (b - a) * (b - mode)))
        else:
            out[idx] = 0.5 * (a + b) + 0.5 * (b - a) * np.sqrt(u1) * np.cos(2 * np.pi * u2)
    return out


@functools.lru_cache(maxsize=64)
def _superposition(key: tuple):
    from ..mixtures.distributions import superposition_from_dict  # type: ignore[import-not-found]

    family, weight, comps = key
    d = {"family": family, "weight": weight,
         "components": [dict(c) for c in comps]}
    return superposition_from_dict(d)


def _sampler(setup: SimulationSetup):
    """n, rng → n draws V: :class:`symfall.mixtures.distributions.Superposition` when available."""
    try:
        import symfall.mixtures.distributions  # noqa: F401
    except ImportError:
        return functools.partial(_contract_sample, setup)
    md = setup.mixture_dict()
    key = (md["family"], md["weight"],
           tuple(tuple(sorted(c.items())) for c in md["components"]))
    sp = _superposition(key)
    return lambda n, rng: np.asarray(sp.sample(n, rng), dtype=float)


def _noise_chunks(sample, setup: SimulationSetup, rng, total: int):
    """η = V − v̄ in chunks of at most _CHUNK, in stream order, ``total`` in all."""
    done = 0
    while done < total:
        n = min(_CHUNK, total - done)
        yield sample(n, rng) - setup.vbar
        done += n


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------
def _initial(sample, rng, random_init: bool, v0: float, v1: float) -> tuple[float, float]:
    if random_init:
        v = sample(2, rng)
        return float(v[0]), float(v[1])
    return v0, v1


def _run_python(setup, gens, steps, burn_in, random_init, v0, v1) -> np.ndarray:
    sample = _sampler(setup)
    phi1, phi2, psi, mu = setup.coefficients
    out = np.empty((len(gens), steps))
    for j, rng in enumerate(gens):
        vp, vn = _initial(sample, rng, random_init, v0, v1)
        values = []
        for eta in _noise_chunks(sample, setup, rng, burn_in + steps):
            for e in eta.tolist():
                vp, vn = vn, mu + phi1 * vn + phi2 * vp + psi * e  # same order as symfall_step
                values.append(vn)
        out[j] = values[burn_in:]
    return out


@functools.lru_cache(maxsize=None)
def _casadi_chunk_function():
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
    import casadi as ca

    sample = _sampler(setup)
    # the coefficients by CasADi's virtual machine, once
    coef = np.array([float(c) for c in
                     sym.ar2_coefficients_function(setup.discretisation)(*setup.params)])
    chunk = _casadi_chunk_function()
    coefs = np.tile(coef[:, None], (1, _CASADI_CHUNK))
    out = np.empty((len(gens), steps))
    total = burn_in + steps
    for j, rng in enumerate(gens):
        vp, vn = _initial(sample, rng, random_init, v0, v1)
        x = ca.DM([vp, vn])
        values = np.empty(total)
        done = 0
        for eta in _noise_chunks(sample, setup, rng, total):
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
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _run_c(setup, gens, steps, burn_in, random_init, v0, v1) -> np.ndarray:
    from .kernel import load_kernel, states_of

    kernel = load_kernel()
    return kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                      random_init=random_init, v0=v0, v1=v1, burn_in=burn_in, steps=steps,
                      states=states_of(gens), trajectories=len(gens), nthreads=_threads())


_RUNNERS = {"python": _run_python, "casadi": _run_casadi, "c": _run_c}


# --------------------------------------------------------------------------------------------
# The public entry point
# --------------------------------------------------------------------------------------------
def _count(value: Any, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SymfallError(f"{what} must be an integer, got {value!r}")
    if int(value) < minimum:
        raise SymfallError(f"{what} must be >= {minimum}, got {value}")
    return int(value)


def _initial_value(value: Any, default: float, what: str) -> float:
    if value is None:
        return default
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SymfallError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise SymfallError(f"{what} must be finite, got {value!r}")
    return x


def simulate(model: Any, steps: int, seed: Any = None, backend: str = "c",
             v0: float | None = None, v1: float | None = None, burn_in: int = 0,
             trajectories: int | None = None, random_init: bool = False,
             discretisation: str | None = None) -> np.ndarray:
    r"""Simulate the soft-Lasso recursion (newmain) of a model with a mixture.

    Parameters
    ----------
    model : symfall.model.Model or dict
        A model file's content (``docs/model-file.md``) with a ``mixture`` (``symfall match``).
    steps : int
        N ≥ 1: number of velocities returned (one per step = one sample).
    seed : int, numpy.random.SeedSequence, numpy.random.Generator or None
        The random source; trajectory j uses PCG64(SeedSequence(seed, spawn_key=(j,))) (module
        doc).  None: fresh entropy from the OS.
    backend : {"c", "python", "casadi"}
        "c" falls back to "casadi" with a warning when no C compiler works.
    v0, v1 : float, optional
        Initial values v_0, v_1 (velocity units); default v̄ each.
    burn_in : int
        Steps after v_1 that are simulated and dropped before the N returned ones.
    trajectories : int, optional
        M ≥ 1 independent trajectories; the result then has shape (M, N).
    random_init : bool
        Draw v_0 and v_1 from the mixture (from each trajectory's stream, before the noise).
    discretisation : {"paper", "consistent"}, optional
        Overrides the model's; ε is solved again when it differs from the mixture's.

    Returns
    -------
    numpy.ndarray
        The velocities v_2 … (after burn-in), shape (N,), or (M, N) with ``trajectories``.

    Raises
    ------
    SymfallError
        Bad input: no mixture, an inadmissible ε, non-finite parameters, N < 1, an unknown
        backend, ``random_init`` together with v0/v1, a non-finite trajectory.
    """
    if backend not in BACKENDS:
        raise SymfallError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    steps = _count(steps, "the number of steps N", 1)
    burn_in = _count(burn_in, "the burn-in", 0)
    m = 1 if trajectories is None else _count(trajectories, "the number of trajectories M", 1)
    from ..io import check_memory

    check_memory(8 * m * steps, f"{m} trajector{'y' if m == 1 else 'ies'} of {steps} steps")
    if random_init and (v0 is not None or v1 is not None):
        raise SymfallError("give either initial values (v0, v1) or random_init, not both")
    setup = setup_from_model(model, discretisation)
    a = _initial_value(v0, setup.vbar, "v0")
    b = _initial_value(v1, setup.vbar, "v1")
    gens = trajectory_generators(seed, m)
    if backend == "c":
        from .kernel import CompilerUnavailable

        try:
            out = _run_c(setup, gens, steps, burn_in, random_init, a, b)
        except CompilerUnavailable as exc:
            warnings.warn(f"no working C compiler ({exc}); using the casadi backend")
            out = _run_casadi(setup, gens, steps, burn_in, random_init, a, b)
    else:
        out = _RUNNERS[backend](setup, gens, steps, burn_in, random_init, a, b)
    # A guard (a stationary recursion stays finite): the step is linear with finite noise, so a
    # non-finite value would stay non-finite to the end; the last column tells.
    if not np.isfinite(out[:, -1]).all():
        raise SymfallError("the simulated trajectory is not finite")
    return out[0] if trajectories is None else out
