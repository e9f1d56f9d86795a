r"""Moment matching of the velocity distributions (Section 3, Examples 1 and 2).

Example 2 of the paper finds, for each of the two parts of the velocity series, the distribution of
one family whose mean and variance are the part's sample mean m and variance σ² [velocity,
velocity²]:

* uniform and Wigner: (m, σ²) → (a, b) from  E V(a, b) = m,  var V(a, b) = σ²;
* triangular: (m, σ², h) → (a, c, b) from  E V = m,  var V = σ²  and the paper's "keeping the
  geometrical center" condition, read as (a + b)/2 = h (docs/paper.md §5).  The default h of a part is
  the midpoint of that part's observed range.

The equations are built from the CasADi mean and variance expressions of
:mod:`symfall.mixtures.family_expressions` and solved with CasADi's Newton ``rootfinder`` in standard units
(location-scale equivariance: parameters m + σξ, with ξ solving the equations for mean 0 and
variance 1), from the neutral start a = m − σ, b = m + σ (and c = m).

Feasibility.  With a = h − r, b = h + r and δ = c − h, the triangular equations read c = 3m − 2h
and 18σ² = 3r² + δ², so the mode lies in [a, b] (|δ| ≤ r) exactly when |m − h| ≤ σ/√2; a request
outside that band is refused before solving, naming the condition.

:func:`rule_of_thumb` builds Example 1's superpositions (fixed supports [1, 4] and [7, 9], modes 2.5
and 8), and :func:`superposition_for_parts` the moment-matched one from a model file's ``parts``.
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from .family_expressions import check_family, family_expressions
from .families import FAMILY_CLASSES, Triangular
from .superposition import Superposition
from ..checks import is_finite_number
from ..errors import InadmissibleError, SymfallError
from ..vocabulary import EXAMPLE1_SUPPORTS, MATCH_DRIVES, PAPER_WEIGHT

__all__ = [
    "match_moments",
    "rule_of_thumb",
    "superposition_for_parts",
    "build_superposition",
    "mixture_for_model",
]


def _finite(name: str, value) -> float:
    """``value`` as a finite float; this stage's messages ("must be a finite number", also for a
    bool), which :func:`symfall.checks.finite_number` words differently."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SymfallError(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x):
        raise SymfallError(f"{name} must be a finite number, got {value!r}")
    return x


@functools.lru_cache(maxsize=None)
def _rootfinder(family: str) -> ca.Function:
    """CasADi Newton rootfinder (ξ0, p) -> ξ of the standardised matching equations of ``family``.

    Every family here is a location-scale family, so the request (m, σ²[, h]) is solved in
    standard units: parameters θ = m + σ ξ, where ξ solves E V(ξ) = 0, var V(ξ) = 1 [and
    (ξ_a + ξ_b)/2 = p with p = (h − m)/σ].  The residuals are the family's CasADi mean and
    variance expressions evaluated at ξ; solving at m = 0, σ = 1 avoids the cancellation that
    E V(m + σξ) − m suffers when abs(m) ≫ σ.  p is empty for the uniform and Wigner families.
    """
    e = family_expressions(family)
    k = len(e.params)
    xi = ca.SX.sym("xi", k)
    p = ca.SX.sym("p", 1 if family == "triangular" else 0)
    subst = lambda expr: ca.substitute(expr, ca.vertcat(*e.params), xi)  # noqa: E731
    residual = [subst(e.mean), subst(e.variance) - 1]
    if family == "triangular":
        residual.append((xi[0] + xi[2]) / 2 - p[0])
    g = ca.Function(f"match_{family}_equations", [xi, p], [ca.vertcat(*residual)])
    return ca.rootfinder(
        f"match_{family}", "newton", g,
        {"abstol": 1e-14, "abstolStep": 1e-14, "max_iter": 100, "error_on_fail": False,
         "show_eval_warnings": False},
    )


def _standard_problem(family: str, m: float, s: float, midpoint) -> tuple[list[float], list[float]]:
    """(ξ0, p): the neutral start and the rootfinder's parameter p = ((h − m)/σ) in standard units.

    For the triangular family the midpoint h (velocity) is required and abs(m − h) ≤ σ/√2 (the mode
    in [a, b], docs/paper.md §5) is checked; for the others a midpoint is refused.
    """
    if family == "triangular":
        if midpoint is None:
            raise SymfallError("the triangular family needs a midpoint h = (a + b)/2 (--midpoint)")
        h = _finite("midpoint", midpoint)
        # slack: the rounding of m − h (a few ulps of |m| + |h|) and of σ/√2
        slack = 4 * np.finfo(float).eps * (abs(m) + abs(h) + s)
        if abs(m - h) > s / math.sqrt(2) + slack:
            raise SymfallError(
                f"the mode would fall outside [a, b]: a triangular distribution with midpoint "
                f"h = {h:g} and mean m = {m:g} needs |m - h| <= sigma/sqrt(2) = {s / math.sqrt(2):g}, "
                f"got {abs(m - h):g}"
            )
        return [-1.0, 0.0, 1.0], [(h - m) / s]
    if midpoint is not None:
        raise SymfallError(
            f"a midpoint applies to the triangular family only (the {family} support is "
            "centred on its mean)"
        )
    return [-1.0, 1.0], []


def _solve_parameters(family: str, x0: list[float], p: list[float], m: float, s: float,
                      s2: float) -> tuple[np.ndarray, np.ndarray]:
    """(θ, ξ): the parameters θ = m + σ ξ (velocity) and ξ in standard units, from the Newton
    rootfinder started at ξ0."""
    rf = _rootfinder(family)
    xi = np.asarray(rf(ca.DM(x0), ca.DM(p))).ravel()
    values = m + s * xi
    if not (rf.stats().get("success", False) and np.all(np.isfinite(values))):
        raise SymfallError(f"moment matching of the {family} family did not converge "
                           f"(mean {m:g}, variance {s2:g})")
    return values, xi


def _distribution(family: str, values: np.ndarray):
    """The distribution of ``family`` with the solved parameters (a, b) or (a, c, b)."""
    if family == "triangular":
        a, c, b = values
        c = min(max(c, a), b)  # the boundary case |m − h| = σ/√2: c = a or b up to rounding
        return Triangular(a=float(a), mode=float(c), b=float(b))
    return FAMILY_CLASSES[family](a=float(values[0]), b=float(values[1]))


def match_moments(family: str, mean: float, var: float, midpoint: float | None = None):
    """The distribution of ``family`` with mean ``mean`` and variance ``var`` (Example 2).

    Parameters
    ----------
    family : {"uniform", "wigner", "triangular"}
    mean : float
        m, the target mean (velocity).
    var : float
        σ² > 0, the target variance (velocity²).
    midpoint : float, optional
        h, the midpoint (a + b)/2 of the triangular support (velocity), the paper's "geometrical
        center"; required for (and only for) the triangular family.

    Returns
    -------
    Uniform | Wigner | Triangular

    Raises
    ------
    SymfallError
        Unknown family, non-finite input, σ² ≤ 0, a missing (or superfluous) midpoint, a mode that
        would fall outside [a, b] (abs(m − h) > σ/√2), or a failed solve; the message names it.
    InadmissibleError
        The request cannot be represented in double precision: rounding the parameters to doubles
        could move σ² by more than 1 % (σ/abs(m) below ~1e-14), or the result misses the moments by
        more than the attainable precision (see :func:`_check_moments`).  When σ/abs(m) is small
        enough that only a precision worse than a relative 1e-9 is attainable, the result comes
        with a warning naming it.
    """
    check_family(family)
    m = _finite("mean", mean)
    s2 = _finite("variance", var)
    if not s2 > 0:
        raise SymfallError(f"variance must be > 0, got {s2:g}")
    s = math.sqrt(s2)
    x0, p = _standard_problem(family, m, s, midpoint)
    values, xi = _solve_parameters(family, x0, p, m, s, s2)
    allowance = _rounding_allowance(family, values, xi, s)
    if not allowance[1] <= _REPRESENTABLE * s2:
        raise InadmissibleError(
            f"a {family} distribution with mean {m:g} and variance {s2:g} cannot be represented in "
            f"double precision: rounding its parameters {_params_text(values)} to doubles alone "
            f"moves the variance by up to {allowance[1]:.3g} ({allowance[1] / s2:.2g} of it; "
            f"sigma/|m| = {s / max(abs(m), s):.3g})")
    dist = _distribution(family, values)
    _check_moments(family, dist, m, s, s2, allowance)
    return dist


#: The largest rounding allowance on σ² (relative) for which a request is representable: the
#: double parameters then carry the variance to two significant digits (docs/paper.md §5).
_REPRESENTABLE = 1e-2


@functools.lru_cache(maxsize=None)
def _moment_gradients(family: str) -> ca.Function:
    """CasADi Function θ -> (|∂E V/∂θ|, |∂var V/∂θ|) of the family's mean and variance."""
    e = family_expressions(family)
    theta = ca.vertcat(*e.params)
    return ca.Function(f"match_{family}_gradients", [theta],
                       [ca.fabs(ca.gradient(e.mean, theta)), ca.fabs(ca.gradient(e.variance, theta))])


def _rounding_allowance(family: str, values: np.ndarray, xi: np.ndarray,
                        s: float) -> tuple[float, float]:
    """(B_mean, B_var): how far rounding the parameters θ = m + σξ to doubles (half an ulp each)
    can move the mean and the variance, Σ_i |∂/∂θ_i| · ulp(θ_i)/2, to first order.

    The derivatives are taken at the exact solution in standard units (∂E/∂θ = ∂E/∂ξ,
    ∂var/∂θ = σ ∂var/∂ξ), so a support that collapses in rounding (a = b) still has its allowance.
    """
    half_ulp = np.spacing(np.abs(values)) / 2
    g_mean, g_var = (np.asarray(g).ravel() for g in _moment_gradients(family)(xi))
    return float(g_mean @ half_ulp), float(s * (g_var @ half_ulp))


def _params_text(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.17g}" for v in values) + ")"


def _check_moments(family: str, dist, m: float, s: float, s2: float,
                   allowance: tuple[float, float]) -> None:
    """Guard: the solution reproduces the requested moments to the attainable precision.

    Tolerances: 64 ulps (64 eps) of max(abs(m), σ) for the mean, 64 eps σ² for the variance (the
    standardised Newton solve stops at 1e-14), each plus 4 times the rounding allowance of the
    parameters.  A miss is an :class:`InadmissibleError`; a result within tolerance but worse than a
    relative 1e-9 (abs(m) ≫ σ) is returned with a warning that names the precision reached.
    """
    eps = np.finfo(float).eps
    dm, dv = abs(dist.mean - m), abs(dist.variance - s2)
    if dm > 64 * eps * max(abs(m), s) + 4 * allowance[0] or dv > 64 * eps * s2 + 4 * allowance[1]:
        raise InadmissibleError(
            f"moment matching of the {family} family cannot reproduce mean {m:g} and variance "
            f"{s2:g} in double precision: got mean {dist.mean:.17g}, variance {dist.variance:.17g}")
    if dm > 1e-9 * s or dv > 1e-9 * s2:
        warnings.warn(
            f"moment matching of the {family} family: in double precision the parameters reproduce "
            f"the variance only to a relative {dv / s2:.2g} and the mean to {dm / s:.2g} sigma "
            f"(sigma/|m| = {s / max(abs(m), s):.3g})", stacklevel=3)


def _pair(name: str, value, n: int = 2) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise SymfallError(f"{name} must be a list of {n} numbers, got {value!r}")
    return tuple(_finite(name, x) for x in value)


def rule_of_thumb(family: str, supports=EXAMPLE1_SUPPORTS, modes=None,
                  weight: float = PAPER_WEIGHT) -> Superposition:
    """Example 1's superposition: fixed supports (default [1, 4] and [7, 9]), weight w.

    Parameters
    ----------
    family : {"uniform", "wigner", "triangular"}
    supports : two (a, b) pairs (velocity)
    modes : two modes (velocity), triangular only; default the supports' midpoints (for the
        default supports these are the paper's 2.5 and 8).
    weight : w on the first part (default the paper's 0.9683).

    Returns
    -------
    Superposition
        F_{u2}(v, w, (a1, b1), (a2, b2)), F_{W2}(…) or F_{t2}(v, w, (a1, c1, b1), (a2, c2, b2)).
    """
    check_family(family)
    if not isinstance(supports, Sequence) or len(supports) != 2:
        raise SymfallError(f"rule of thumb needs two supports (a, b), got {supports!r}")
    (a1, b1), (a2, b2) = (_pair("support", s) for s in supports)
    if family == "triangular":
        c1, c2 = ((a1 + b1) / 2, (a2 + b2) / 2) if modes is None else _pair("modes", modes)
        parts = (Triangular(a1, c1, b1), Triangular(a2, c2, b2))
    else:
        if modes is not None:
            raise SymfallError(f"modes apply to the triangular family only, not {family}")
        parts = (FAMILY_CLASSES[family](a1, b1), FAMILY_CLASSES[family](a2, b2))
    return Superposition(weight, *parts)


def superposition_for_parts(family: str, parts: Mapping[str, Any],
                            midpoints: Sequence[float] | None = None) -> Superposition:
    """The moment-matched superposition of a model file's ``parts`` (Example 2).

    Parameters
    ----------
    family : {"uniform", "wigner", "triangular"}
    parts : mapping
        A model file's ``parts`` object: ``weight`` (w), ``m1``, ``var1``, ``m2``, ``var2`` and,
        for the default triangular midpoints, ``range1`` and ``range2`` (``[min, max]``).
    midpoints : (h1, h2), optional
        The triangular supports' midpoints; default the midpoints of ``range1`` and ``range2``.

    Returns
    -------
    Superposition
        Weight w, part i matched to (m_i, var_i) (and h_i).
    """
    if not isinstance(parts, Mapping):
        raise SymfallError("model parts must be an object")
    for key in ("weight", "m1", "var1", "m2", "var2"):
        if key not in parts:
            raise SymfallError(f"model parts is missing {key!r}")
    hs: tuple[float | None, float | None] = (None, None)
    if family == "triangular":
        if midpoints is not None:
            hs = _pair("midpoints", midpoints)
        else:
            ranges = []
            for key in ("range1", "range2"):
                if key not in parts:
                    raise SymfallError(f"model parts is missing {key!r} (needed for the default "
                                       "triangular midpoint; or give the midpoints)")
                lo, hi = _pair(f"parts.{key}", parts[key])
                ranges.append((lo + hi) / 2)
            hs = tuple(ranges)
    elif midpoints is not None:
        raise SymfallError(f"midpoints apply to the triangular family only, not {family}")
    comps = []
    for i in (1, 2):
        try:
            comps.append(match_moments(family, parts[f"m{i}"], parts[f"var{i}"], hs[i - 1]))
        except SymfallError as exc:  # keep the class: exit status 2 or 3
            raise type(exc)(f"part {i}: {exc}") from None
    return Superposition(_finite("parts.weight", parts["weight"]), *comps)


# --------------------------------------------------------------------------------------------
# A model's mixture: the superposition, its moments, k² and ε (what `symfall match --model` writes)
# --------------------------------------------------------------------------------------------
def _model_param(model, key: str, where: str) -> float:
    """The model's ``params[key]`` as a float; "{where}: params.{key} must be a finite number"."""
    value = model.params.get(key)
    if not is_finite_number(value):
        raise SymfallError(f"{where}: params.{key} must be a finite number, got {value!r}")
    return float(value)


def build_superposition(family: str, source: str, parts: Mapping[str, Any] | None = None,
                        supports=None, modes=None, midpoints=None,
                        weight: float | None = None) -> Superposition:
    """The two-part superposition of ``family`` by ``source``.

    ``"moment-matched"`` (Example 2): each of ``parts`` (``weight``, ``m1``, ``var1``, ``m2``,
    ``var2`` and, for triangular's default midpoints, ``range1``/``range2``) matched by
    :func:`superposition_for_parts`.  ``"rule-of-thumb"`` (Example 1): :func:`rule_of_thumb` on
    ``supports`` (default [1, 4] and [7, 9]), triangular ``modes`` defaulting to the supports'
    midpoints.  ``weight`` overrides ``parts.weight``.
    """
    parts = dict(parts or {})
    if source == "rule-of-thumb":
        if midpoints is not None:
            raise SymfallError("midpoints apply to moment matching, not to a rule of thumb")
        w = weight if weight is not None else parts.get("weight")
        if w is None:
            raise SymfallError("a rule of thumb needs the weight w (the model's parts.weight)")
        return rule_of_thumb(family, supports if supports is not None else EXAMPLE1_SUPPORTS,
                             modes, w)
    if source == "moment-matched":
        if modes is not None:
            raise SymfallError("modes apply to a rule of thumb only")
        if supports is not None:
            raise SymfallError("supports apply to a rule of thumb only")
        if weight is not None:
            parts["weight"] = weight
        return superposition_for_parts(family, parts, midpoints)
    raise SymfallError(f"unknown superposition source {source!r} "
                       "(moment-matched or rule-of-thumb)")


def _model_chain(model, noise: str, kappa: float | None, where: str) -> dict | None:
    """The chain for ``noise`` = "markov": κ from ``kappa`` or the fit's ``parts.chain``; for
    "semi-markov" the fit's dwell laws ``parts.dwell`` (``symfall fit --chain semi-markov``);
    for "memory" the likelihood's κ (:func:`symfall.mixtures.memory_drive.memory_chain`)."""
    if noise not in MATCH_DRIVES:
        raise SymfallError(f"unknown drive {noise!r} ({', '.join(MATCH_DRIVES)})")
    if noise != "markov" and kappa is not None:
        raise SymfallError("a chain persistence κ applies to --drive markov only")
    if noise == "iid":
        return None
    if noise == "memory":
        from .memory_drive import memory_chain

        return memory_chain(model, where)
    if noise == "semi-markov":
        dwell = model.parts.get("dwell")
        if not isinstance(dwell, Mapping) or "gaps" not in dwell or "bursts" not in dwell:
            why = model.parts.get("dwell_error")
            raise SymfallError(f"{where} has no parts.dwell" + (f" ({why})" if why else "")
                               + " (re-run symfall fit --chain semi-markov)")
        return {"kind": "semi-markov", "estimator": dwell.get("estimator", "given"),
                "gaps": dwell["gaps"], "bursts": dwell["bursts"]}
    if kappa is not None:
        return {"kappa": _finite("κ (--kappa)", kappa), "estimator": "given"}
    chain = model.parts.get("chain")
    if not isinstance(chain, Mapping) or "kappa" not in chain:
        why = model.parts.get("chain_error")
        raise SymfallError(f"{where} has no parts.chain" + (f" ({why})" if why else "")
                           + " (re-run symfall fit, or give --kappa)")
    if chain.get("determined") is False:
        warnings.warn(f"{where}'s regime chain is not determined by its data: {chain.get('why')}",
                      stacklevel=3)
    return {k: chain[k] for k in ("kappa", "estimator", "se", "determined") if k in chain}


def mixture_for_model(model, family: str, supports=None, modes=None, midpoints=None,
                      weight: float | None = None, discretisation: str | None = None,
                      where: str = "model", noise: str = "iid", kappa: float | None = None):
    """The model with its ``mixture`` object set: the two-part superposition of ``family`` and ε.

    Moment matched to the model's ``parts`` (Example 2; triangular midpoints default to the
    midpoints of the parts' observed ranges), or with ``supports=((a1, b1), (a2, b2))``
    Example 1's fixed supports (triangular ``modes`` default to the supports' midpoints).  The
    weight w defaults to ``parts.weight``.  Then
    :func:`symfall.mixtures.objects.mixture_object`: v̄, σ_η², k² and ε for
    the model's discretisation (or ``discretisation``).  ``noise="markov"``: the regime-switching
    noise with κ = ``kappa`` or the fit's ``parts.chain.kappa`` (the same function);
    ``noise="semi-markov"``: the explicit-duration chain of the fit's ``parts.dwell``, the
    weight (unless given) its stationary share of the low part.  ``noise="memory"``: the drive's
    regimes, the velocity's parts read back through the fitted recursion, their two-state
    chain's persistence the likelihood's κ (:mod:`symfall.mixtures.memory_drive`; written as a
    "markov" mixture).

    Returns a new :class:`~symfall.model.Model` (the input is not changed).  Raises
    :class:`~symfall.errors.InadmissibleError` (exit status 3) for an inadmissible model, k² ≤ 0
    or no admissible ε, :class:`~symfall.errors.SymfallError` for infeasible inputs.
    """
    from dataclasses import replace

    from ..errors import InadmissibleError
    from .objects import mixture_object

    if not model.admissible:
        raise InadmissibleError(f"{where} is not admissible: {model.reason or 'no reason given'}")
    chain = _model_chain(model, noise, kappa, where)
    omega2, lam = _model_param(model, "omega2", where), _model_param(model, "lam", where)
    held = model.extra.get("estimator") == "likelihood"
    c, d = (None, None) if held else (_model_param(model, "c", where),
                                      _model_param(model, "d", where))
    source = "rule-of-thumb" if supports is not None else "moment-matched"
    if chain is not None and chain.get("kind") == "semi-markov" and weight is None:
        from .semi_markov import stationary_share

        weight = stationary_share(chain["gaps"], chain["bursts"])
    parts = model.parts
    if noise == "memory":
        if source != "moment-matched":
            raise SymfallError("the drive's regimes are moment matched: no supports")
        if weight is not None:
            raise SymfallError("the drive's regimes keep the split's weight (their means are "
                               "placed for it): no weight")
        from .memory_drive import memory_parts

        parts = memory_parts(model, where)
    mix = build_superposition(family, source, parts, supports, modes, midpoints, weight)
    discretisation = discretisation or model.discretisation
    if held and discretisation != model.discretisation:
        raise SymfallError(f"{where}'s epsilon was fitted for the {model.discretisation} "
                           f"discretisation: refit with --discretisation {discretisation}")
    mixture = mixture_object(mix, source, omega2, lam, c, d, discretisation, chain,
                             _model_param(model, "epsilon", where) if held else None)
    return replace(model, discretisation=discretisation).with_extra(mixture=mixture)
