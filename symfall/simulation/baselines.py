r"""The paper's other models of the falling ball, as baselines for the soft-Lasso recursion.

Time is measured in samples (one step = one sample), velocities in the data's unit.  Each
baseline is an iteration v_{n+1} = F(v_n, v_{n−1}, …); ``simulate_baseline`` returns the N values
after v_0, v_1 (and after ``burn_in`` dropped steps), like :func:`symfall.simulate`.

===============  ============================================================================
name             iteration
===============  ============================================================================
``newton``       free fall v' = g: v_{n+1} = v_n + g (Introduction); g in velocity per step,
                 default λv̄ (the g whose Stokes terminal velocity g/λ is v̄).
``stokes``       (discrete-newton-stokes) v_{n+1} − v_{n−1} + 2λ(v_n − v̄) = 0, solved for
                 v_{n+1} from :func:`symfall.symbolic.stokes_term`.  This leapfrog scheme has a
                 parasitic root −(λ + sqrt(1 + λ²)) of modulus > 1: started off v̄ it grows
                 until it overflows, and the run stops with an error saying so.
``lee``          Lee's periodic model v = v_T(1 + d cos ωt) − (v_T − v_0)e^{−λt}: its deviation
                 from the periodic part decays by e^{−λ} a step, so
                 v_{n+1} = p_{n+1} + e^{−λ}(v_n − p_n), p_n = v_T(1 + d cos ωn).  Defaults
                 v_T = v̄, ω = sqrt(ω²), d = sqrt(2σ²)/v̄ (the periodic part then has the
                 data's variance σ²).
``hard-lasso``   the Wu–Zhang time-lagged iteration (hysteresis; Z. Wu and R. Zhang, Commun.
                 Math. Sci. 16(2), 2018, doi:10.4310/cms.2018.v16.n2.a6)
                 v_{n+1} = −(β9 v''_{n−1} − β3)/(β6 v''_{n−1} − β1) v''_{n−1} with
                 v''_{n−1} = v_n − 2v_{n−1} + v_{n−2}; (model-equation1) is solved from
                 :func:`symfall.symbolic.model_equation`.  It needs three past values: v_{−1} = v_0.
``quadric``      root switching: (model-equation) is a quadric in v'',
                 β9 v''² + (β6 v_n − β3) v'' − β1 v_n = 0, with two roots each step; one is picked
                 at random (probability 1/2 each, one double of the trajectory's stream a step)
                 and v_{n+1} = 2v_n − v_{n−1} + v''_n.
===============  ============================================================================

Aliases: ``free-fall`` (newton), ``discrete-newton-stokes`` (stokes), ``hysteresis`` and
``wu-zhang`` (hard-lasso), ``root-switching`` (quadric).  The β's come from the model's fit
(:func:`symfall.symbolic.paper_betas`); any parameter can be overridden (``--param NAME=VALUE``).

Initial values: newton, stokes and lee start from rest (v_0 = 0); v_1 is one step of the model
from v_0 (for stokes the forward-Euler step of v' = λ(v̄ − v)); hard-lasso and quadric start at
v_0 = v_1 = v̄.  Where a step divides by zero or leaves the reals (a negative discriminant), or a
value overflows, the run stops with a :class:`~symfall.errors.SymfallError` naming the step; no
NaN trajectory is returned.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

import casadi as ca
import numpy as np

from .. import symbolic as sym
from ..symbolic.algebra import solve_affine
from ..checks import finite_number, integer
from ..errors import SymfallError

__all__ = ["BASELINES", "ALIASES", "Baseline", "baseline_parameters", "simulate_baseline",
           "canonical_name"]


@dataclass(frozen=True)
class Baseline:
    """A baseline model: ``name``, a one-line ``description``, its ``parameters`` (names, with
    units in the description) and whether it is ``stochastic``."""

    name: str
    description: str
    parameters: tuple[str, ...]
    stochastic: bool = False


BASELINES: dict[str, Baseline] = {b.name: b for b in (
    Baseline("newton", "Newton's free fall v_{n+1} = v_n + g (g: velocity per step)", ("g",)),
    Baseline("stokes", "discrete Newton–Stokes v_{n+1} = v_{n−1} − 2λ(v_n − v̄) "
             "(λ per step, v̄ velocity)", ("lam", "vbar")),
    Baseline("lee", "Lee's periodic model, deviation from v_T(1 + d cos ωn) decaying as e^{−λn} "
             "(v_T velocity, d dimensionless, ω and λ per step)", ("vT", "d", "omega", "lam")),
    Baseline("hard-lasso", "Wu–Zhang hard-Lasso time-lagged iteration (hysteresis)",
             ("beta9", "beta6", "beta3", "beta1")),
    Baseline("quadric", "quadric root switching: one of the two roots v'' at random each step",
             ("beta9", "beta6", "beta3", "beta1"), stochastic=True),
)}

ALIASES: dict[str, str] = {"free-fall": "newton", "discrete-newton-stokes": "stokes",
                           "hysteresis": "hard-lasso", "wu-zhang": "hard-lasso",
                           "root-switching": "quadric"}


def canonical_name(name: str) -> str:
    """The baseline's name, aliases resolved; SymfallError for an unknown one."""
    key = ALIASES.get(name, name)
    if key not in BASELINES:
        names = ", ".join([*BASELINES, *ALIASES])
        raise SymfallError(f"unknown model {name!r}; choose soft-lasso or one of {names}")
    return key


# --------------------------------------------------------------------------------------------
# The iterations, derived from symfall.symbolic
# --------------------------------------------------------------------------------------------
def _numerator_and_slope(residual, unknown):
    """(−R|_{x=0}, ∂R/∂x) of a residual affine in x: its root is first/second.  The iterations
    need the two apart (their Taylor coefficients, the hard-Lasso division check), so this is
    :func:`symfall.symbolic.algebra.solve_affine` in its undivided ``fraction`` form."""
    root = solve_affine(residual, unknown, form="fraction")
    return root.num, root.den


def _taylor(expr, x, degree: int) -> list:
    """Coefficients c_0 … c_degree of a polynomial expression in x (derivatives at x = 0 / k!).

    The iterations below are polynomials of known low degree in their state, so these
    coefficients (functions of the parameters only) are the whole step; they are computed once
    per parameter set and the loop runs on plain floats.  A test checks them against the
    expression itself.
    """
    out, d, fact = [], expr, 1.0
    for k in range(degree + 1):
        out.append(ca.substitute(d, x, ca.SX(0)) / fact)
        d = ca.jacobian(d, x)
        fact *= k + 1
    return out


@functools.lru_cache(maxsize=None)
def _stokes_function() -> ca.Function:
    """(λ, v̄) → (c_0, c_prev, c_n, slope): v_{n+1} = (c_0 + c_prev v_{n−1} + c_n v_n) / slope."""
    s = sym.recursion_symbols()
    num, slope = _numerator_and_slope(sym.stokes_term(s), s.v_next)  # (discrete-newton-stokes)
    c0 = ca.substitute(num, ca.vertcat(s.v_prev, s.v_n), ca.SX.zeros(2))
    return ca.Function("stokes_coefficients", [s.lam, s.vbar],
                       [c0, ca.jacobian(num, s.v_prev), ca.jacobian(num, s.v_n), slope])


@functools.lru_cache(maxsize=None)
def _hysteresis_function() -> ca.Function:
    """β's → (n_0, n_1, n_2, s_0, s_1): v_{n+1} = (n_0 + n_1 x + n_2 x²) / (s_0 + s_1 x),
    x = v''_{n−1}, from (model-equation) solved for v (model-equation1)."""
    v, ddv = ca.SX.sym("v"), ca.SX.sym("ddv")
    b = [ca.SX.sym(n) for n in ("beta9", "beta6", "beta3", "beta1")]
    num, slope = _numerator_and_slope(sym.model_equation(v, ddv, *b), v)
    return ca.Function("hysteresis_coefficients", b, [*_taylor(num, ddv, 2), *_taylor(slope, ddv, 1)])


@functools.lru_cache(maxsize=None)
def _quadric_function() -> ca.Function:
    """β's → (A_0, A_1, B_0, B_1, C_0, C_1) of the quadric A v''² + B v'' + C = 0 of
    (model-equation), with A = A_0 + A_1 v, B = B_0 + B_1 v, C = C_0 + C_1 v."""
    v, ddv = ca.SX.sym("v"), ca.SX.sym("ddv")
    b = [ca.SX.sym(n) for n in ("beta9", "beta6", "beta3", "beta1")]
    c, bb, a = _taylor(sym.model_equation(v, ddv, *b), ddv, 2)
    return ca.Function("quadric_coefficients", b,
                       [*_taylor(a, v, 1), *_taylor(bb, v, 1), *_taylor(c, v, 1)])


def _numbers(f: ca.Function, *args) -> tuple[float, ...]:
    return tuple(float(o) for o in f.call([float(a) for a in args]))


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
def baseline_parameters(name: str, model: Any,
                        overrides: Mapping[str, float] | None = None) -> dict[str, float]:
    """The baseline's parameters: defaults from the model (module doc), then ``overrides``."""
    key = canonical_name(name)
    spec = BASELINES[key]
    overrides = dict(overrides or {})
    unknown = set(overrides) - set(spec.parameters)
    if unknown:
        raise SymfallError(f"model {key} has no parameter {', '.join(sorted(unknown))}; its "
                           f"parameters are {', '.join(spec.parameters)}")
    m = model.to_dict() if hasattr(model, "to_dict") else (model or {})
    if not isinstance(m, Mapping):
        raise SymfallError("a model must be a symfall Model or a dict")
    params = m.get("params") if isinstance(m.get("params"), Mapping) else {}
    fit = m.get("fit") if isinstance(m.get("fit"), Mapping) else {}

    def p(k):
        return finite_number(params.get(k), f"model: params.{k}")

    out: dict[str, float] = {}
    for k in spec.parameters:
        if k in overrides:
            out[k] = finite_number(overrides[k], f"parameter {k}")
            continue
        if k == "g":
            out[k] = p("lam") * p("vbar")
        elif k in ("lam", "vbar"):
            out[k] = p(k)
        elif k == "vT":
            out[k] = p("vbar")
        elif k == "omega":
            omega2 = p("omega2")
            if omega2 < 0:
                raise SymfallError(f"model: params.omega2 = {omega2:g} < 0 has no real ω")
            out[k] = math.sqrt(omega2)
        elif k == "d":
            vbar, sigma2 = p("vbar"), p("sigma2")
            if vbar == 0 or sigma2 < 0:
                raise SymfallError("model: Lee's default d = sqrt(2σ²)/v̄ needs v̄ ≠ 0, σ² >= 0")
            out[k] = math.sqrt(2 * sigma2) / vbar
        elif k.startswith("beta"):
            coefs = fit.get("coefficients")
            if not isinstance(coefs, Mapping):
                raise SymfallError("model has no fit.coefficients for the β's")
            betas = sym.paper_betas({t: finite_number(c, f"model: coefficient {t}")
                                     for t, c in coefs.items()})
            out[k] = betas[k]
    return out


# --------------------------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------------------------
def _stop(name: str, step: int, why: str):
    raise SymfallError(f"model {name} stops at step {step}: {why}")


def _finite(name: str, step: int, v: float) -> float:
    if not math.isfinite(v):
        _stop(name, step, "the velocity overflowed (the iteration diverges)"
              + (": the leapfrog scheme's parasitic root has modulus > 1"
                 if name == "stokes" else ""))
    return v


def _betas(prm: dict) -> tuple[float, float, float, float]:
    return prm["beta9"], prm["beta6"], prm["beta3"], prm["beta1"]


def _run(name: str, prm: dict, v0: float, v1: float, total: int,
         rng: np.random.Generator | None) -> list[float]:
    out: list[float] = []
    vp, vn = v0, v1
    if name == "newton":
        g = prm["g"]
        for n in range(2, total + 2):
            vp, vn = vn, _finite(name, n, vn + g)
            out.append(vn)
    elif name == "stokes":
        c0, cp, cn, slope = _numbers(_stokes_function(), prm["lam"], prm["vbar"])
        for n in range(2, total + 2):
            vp, vn = vn, _finite(name, n, (c0 + cp * vp + cn * vn) / slope)
            out.append(vn)
    elif name == "lee":
        decay = math.exp(-prm["lam"])

        def periodic(n):
            return prm["vT"] * (1 + prm["d"] * math.cos(prm["omega"] * n))

        for n in range(2, total + 2):
            vn = _finite(name, n, periodic(n) + decay * (vn - periodic(n - 1)))
            out.append(vn)
    elif name == "hard-lasso":
        n0, n1, n2, s0, s1 = _numbers(_hysteresis_function(), *_betas(prm))
        vpp = v0  # v_{−1} = v_0
        for n in range(2, total + 2):
            ddv = vn - 2 * vp + vpp
            num, slope = n0 + n1 * ddv + n2 * ddv * ddv, s0 + s1 * ddv
            if slope == 0:
                _stop(name, n, f"division by zero (β6 v'' − β1 = 0 at v'' = {ddv:.17g})")
            vpp, vp, vn = vp, vn, _finite(name, n, num / slope)
            out.append(vn)
    elif name == "quadric":
        a0, a1, b0, b1, k0, k1 = _numbers(_quadric_function(), *_betas(prm))
        assert rng is not None
        picks: list[bool] = []
        for n in range(2, total + 2):
            if not picks:  # one double of the stream a step, drawn in blocks (same order)
                picks = (rng.random(min(4096, total + 2 - n)) < 0.5).tolist()[::-1]
            pick = picks.pop()
            big_a, big_b, big_c = a0 + a1 * vn, b0 + b1 * vn, k0 + k1 * vn
            if big_a == 0:
                if big_b == 0:
                    _stop(name, n, "the quadric degenerates (β9 = 0 and β6 v − β3 = 0): "
                                   "division by zero")
                ddv = -big_c / big_b
            else:
                disc = big_b * big_b - 4 * big_a * big_c
                if not disc >= 0:
                    _stop(name, n, f"the quadric in v'' has no real root (discriminant "
                                   f"{disc:.6g} < 0 at v = {vn:.17g})")
                root = math.sqrt(disc)
                ddv = (-big_b + root) / (2 * big_a) if pick else (-big_b - root) / (2 * big_a)
            vp, vn = vn, _finite(name, n, 2 * vn - vp + ddv)
            out.append(vn)
    return out


def _default_initial(name: str, prm: dict, model_vbar: float | None,
                     v0: float | None, v1: float | None) -> tuple[float, float]:
    if name in ("hard-lasso", "quadric"):
        if model_vbar is None and (v0 is None or v1 is None):
            raise SymfallError("model has no params.vbar for the default initial values; give "
                               "v0 and v1")
        a = model_vbar if v0 is None else v0
        return a, (a if v1 is None else v1)
    a = 0.0 if v0 is None else v0
    if v1 is not None:
        return a, v1
    if name == "newton":
        return a, a + prm["g"]
    if name == "stokes":
        return a, a + prm["lam"] * (prm["vbar"] - a)
    p0 = prm["vT"] * (1 + prm["d"])
    p1 = prm["vT"] * (1 + prm["d"] * math.cos(prm["omega"]))
    return a, p1 + math.exp(-prm["lam"]) * (a - p0)


def simulate_baseline(name: str, model: Any, steps: int, seed: Any = None,
                      v0: float | None = None, v1: float | None = None, burn_in: int = 0,
                      trajectories: int | None = None, random_init: bool = False,
                      params: Mapping[str, float] | None = None) -> np.ndarray:
    """Simulate a baseline model (see the module doc for each iteration and its defaults).

    Parameters are as for :func:`symfall.simulate`, plus ``params`` (overrides of the
    baseline's parameters).  ``random_init`` draws v_0, v_1 from the model's mixture (from each
    trajectory's stream, first); the quadric model's root choices follow in the same stream.

    Returns
    -------
    numpy.ndarray
        Shape (N,), or (M, N) with ``trajectories``.

    Raises
    ------
    SymfallError
        Bad input, or a step that divides by zero, leaves the reals or overflows.
    """
    from .setup import initial_value
    from .streams import trajectory_generators

    key = canonical_name(name)
    steps = integer(steps, "the number of steps N", 1)
    burn_in = integer(burn_in, "the burn-in", 0)
    m = 1 if trajectories is None else integer(trajectories, "the number of trajectories M", 1)
    if random_init and (v0 is not None or v1 is not None):
        raise SymfallError("give either initial values (v0, v1) or random_init, not both")
    prm = baseline_parameters(key, model, params)
    md = model.to_dict() if hasattr(model, "to_dict") else (model or {})
    vbar_raw = (md.get("params") or {}).get("vbar") if isinstance(md, Mapping) else None
    model_vbar = None if vbar_raw is None else finite_number(vbar_raw, "model: params.vbar")
    a = None if v0 is None else initial_value(v0, 0.0, "v0")
    b = None if v1 is None else initial_value(v1, 0.0, "v1")
    gens = trajectory_generators(seed, m)
    setup = None
    if random_init:
        from .setup import setup_from_model
        from .streams import sampler

        setup = setup_from_model(model)
    out = np.empty((m, steps))
    for j, rng in enumerate(gens):
        if setup is not None:
            init = sampler(setup)(2, rng)  # one sampler per trajectory (the chain's noise)
            start = (float(init[0]), float(init[1]))
        else:
            start = _default_initial(key, prm, model_vbar, a, b)
        values = _run(key, prm, start[0], start[1], burn_in + steps,
                      rng if BASELINES[key].stochastic else None)
        out[j] = values[burn_in:]
    return out[0] if trajectories is None else out
