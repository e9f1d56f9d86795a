r"""The soft-Lasso simulator: the recursion (newmain) driven by noise from the model's mixture.

With x_n = v_n − v̄ and unit time step (one sample), the recursion (newmain) reads
(paper discretisation) (1+ε) x_{n+1} = 2(1 − ω² − ελ) x_n − (1−ε) x_{n−1} + 2ω² k η_n, i.e.

    v_{n+1} = μ + φ1 v_n + φ2 v_{n−1} + ψ η_n,

with (φ1, φ2, ψ, μ) = :func:`symfall.symbolic.ar2_coefficients_function` (ε, ω², λ, v̄, k),
computed once.  The "consistent" discretisation (ω² in place of 2ω², docs/paper.md §3) is
selectable.

What comes from the model (``docs/model-file.md``): ω² = ``params.omega2`` (per step²),
λ = ``params.lam`` (per step), the discretisation (top-level ``discretisation``), and from
``mixture``: v̄ = ``mean`` (velocity units), k = sqrt(``k2``), ε = ``epsilon.selected``, and the
components; the noise is η_n = V_n − v̄ with V_n drawn from the mixture.

This module checks a model at the door (:func:`setup_from_model`, :class:`SimulationSetup`).
The random streams (the seed rule and the stream contract) are in
:mod:`symfall.simulation.streams`, the three backends in :mod:`symfall.simulation.backends`, the
entry point is :func:`symfall.simulate`.

>>> import symfall  # doctest: +SKIP
>>> v = symfall.simulate(symfall.load_model("model.json"), steps=1000, seed=1)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .. import symbolic as sym
from ..checks import finite_number
from ..errors import InadmissibleError, SymfallError
from ..symbolic.epsilon import ar2_spectral_radius
from ..vocabulary import DISCRETISATIONS, FAMILIES

__all__ = ["SimulationSetup", "setup_from_model", "initial_value", "mixture_noise", "dwell_tables"]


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
    noise : "iid" (the paper's: each η_n drawn independently), "markov" (beyond the paper,
        docs/paper.md §7: the part of each draw follows the two-state chain of
        :mod:`symfall.mixtures.chain`) or "semi-markov" (the explicit-duration chain of
        :mod:`symfall.mixtures.semi_markov`).
    kappa : the chain's persistence κ = 1 − p − q (dimensionless; 0 for "iid").
    r : the persistent share of var η, w(1 − w)(m_high − m_low)²/σ_η² (0 for "iid"), the
        generalised ε equation's parameter.
    dwell : the semi-Markov chain's :class:`~symfall.mixtures.semi_markov.ChainTables` (None
        unless ``noise == "semi-markov"``), and ``dwell_laws`` its ``mixture.chain`` object.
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
    noise: str = "iid"
    kappa: float = 0.0
    r: float = 0.0
    dwell: Any = field(default=None, compare=False, repr=False)
    dwell_laws: Any = field(default=None, compare=False, repr=False)

    @property
    def params(self) -> tuple[float, float, float, float, float]:
        """(ε, ω², λ, v̄, k), the inputs of the coefficient function."""
        return (self.eps, self.omega2, self.lam, self.vbar, self.k)

    @property
    def mixture_vector(self) -> tuple[float, ...]:
        """(w, a1, b1, mode1, a2, b2, mode2, v̄, κ, K, cont[K], start[K]) for the C kernel
        (mode 0 unless triangular; κ = 0 for the paper's iid noise; K = 0 and no tables but for
        the semi-Markov chain, whose K = 2L states' tables follow: symfall_mixture.h)."""
        (a1, b1, c1), (a2, b2, c2) = self.components
        c1 = 0.0 if math.isnan(c1) else c1
        c2 = 0.0 if math.isnan(c2) else c2
        tables = (0.0,) if self.dwell is None else self.dwell.vector()
        return (self.weight, a1, b1, c1, a2, b2, c2, self.vbar, self.kappa, *tables)

    @property
    def chain_thresholds(self) -> tuple[float, float]:
        """(P(low | previous low), P(low | previous high)) = (w + (1 − w)κ, w − wκ): a draw after
        a low (high) one is low iff its u0 is below the first (second); both are w at κ = 0."""
        w, k = self.weight, self.kappa
        return (w + (1 - w) * k, w - w * k)

    def mixture_dict(self) -> dict:
        """The mixture as the model file's ``mixture`` object (family, weight, components)."""
        comps = []
        for a, b, c in self.components:
            d = {"a": a, "b": b}
            if self.family == "triangular":
                d["mode"] = c
            comps.append(d)
        out = {"family": self.family, "weight": self.weight, "components": comps,
               "mean": self.vbar}
        if self.noise == "markov":
            from ..mixtures.chain import chain_parameters

            out["noise"] = self.noise
            out["chain"] = chain_parameters(self.weight, self.kappa)
        elif self.noise == "semi-markov":
            out["noise"] = self.noise
            out["chain"] = dict(self.dwell_laws)
        return out

    def to_dict(self) -> dict:
        """JSON form."""
        phi1, phi2, psi, mu = self.coefficients
        return {"discretisation": self.discretisation, "eps": self.eps, "omega2": self.omega2,
                "lam": self.lam, "vbar": self.vbar, "k": self.k, "mixture": self.mixture_dict(),
                "coefficients": {"phi1": phi1, "phi2": phi2, "psi": psi, "mu": mu},
                "spectral_radius": self.spectral_radius, "noise": self.noise,
                "kappa": self.kappa, "r": self.r}


def _as_dict(model: Any) -> Mapping:
    """The keys of a model (a :class:`symfall.model.Model` or its dict) that the setup reads."""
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
    """A finite model value: "model: {what} must be a number / must be finite, got …"."""
    return finite_number(value, f"model: {what}")


def _section(m: Mapping, key: str, what: str) -> Mapping:
    """The model's object ``key`` (SymfallError when it is missing)."""
    sec = m.get(key)
    if not isinstance(sec, Mapping):
        raise SymfallError(f"model has no {key!r} object{what}")
    return sec


def _solves_epsilon_equation(eps: float, omega2: float, lam: float, k2: float, disc: str,
                             rel_tol: float = 1e-8, kappa: float = 0.0, r: float = 0.0) -> bool:
    """Whether ε is a root of (epsilonequation) (with κ, r ≠ 0: of the generalised ε equation of
    the chain's noise, docs/paper.md §7): |P(ε)| ≤ rel_tol · Σ_i |c_i ε^i|.

    P's coefficients c_i come from the derived polynomial
    (:func:`symfall.symbolic.epsilon.polynomial_coefficients`); a root stored to double
    precision has a relative residual near 1e-16, one rounded to a few digits fails.
    """
    from ..symbolic.epsilon import polynomial_coefficients

    c = np.asarray(polynomial_coefficients(omega2, lam, k2, disc, kappa=kappa, r=r),
                   dtype=float).ravel()
    terms = c * eps ** np.arange(c.size)
    scale = float(np.sum(np.abs(terms)))
    return bool(scale > 0 and abs(float(np.sum(terms))) <= rel_tol * scale)


def _solves_drive_equation(eps: float, omega2: float, lam: float, k2: float, disc: str,
                           mixture: Mapping, tables, rel_tol: float = 1e-8) -> bool:
    """Whether ε solves the semi-Markov drive's ε equation, γ(0)/σ_η² = 1 within ``rel_tol``
    (:mod:`symfall.symbolic.semi_markov_epsilon`), over the lags its record names."""
    from ..mixtures.semi_markov import drive_autocorrelation
    from ..mixtures.superposition import superposition_from_dict
    from ..symbolic.semi_markov_epsilon import FIRST_LAGS, variance_ratio

    lags = mixture.get("epsilon", {}).get("lags", FIRST_LAGS)
    lags = lags if isinstance(lags, int) and 0 < lags <= 1 << 17 else FIRST_LAGS
    rho = drive_autocorrelation(tables, superposition_from_dict(mixture))(lags)
    ratio = float(variance_ratio(eps, omega2, lam, k2, disc, rho)[0])
    return bool(abs(ratio - 1.0) <= rel_tol)


def _check_admissible(m: Mapping) -> None:
    """The one rule of docs/model-file.md: a model marked not admissible is refused."""
    if m.get("admissible") is False:
        raise InadmissibleError(f"the model is not admissible: "
                                f"{m.get('reason') or 'no reason recorded'}")


def _mixture_section(m: Mapping) -> Mapping:
    """The model's ``mixture`` object (written by ``symfall match``)."""
    mixture = m.get("mixture")
    if not isinstance(mixture, Mapping):
        raise SymfallError("model has no mixture: run `symfall match` first")
    return mixture


def _epsilon_section(mixture: Mapping) -> Mapping:
    """The mixture's ``epsilon`` object (the roots of (epsilonequation) and the selected one)."""
    eps_info = mixture.get("epsilon")
    if not isinstance(eps_info, Mapping):
        raise SymfallError("model: mixture.epsilon is missing")
    return eps_info


def _discretisations(m: Mapping, eps_info: Mapping, override: str | None) -> tuple[str, str]:
    """(the discretisation to simulate, the one the mixture's ε was solved for)."""
    model_disc = m.get("discretisation") or eps_info.get("discretisation") or "paper"
    solved_disc = eps_info.get("discretisation") or model_disc
    disc = override or model_disc
    if disc not in DISCRETISATIONS:
        raise SymfallError(f"unknown discretisation {disc!r}; choose one of "
                           f"{', '.join(DISCRETISATIONS)}")
    return disc, solved_disc


def _component(comp: Any, i: int, family: str) -> tuple[float, float, float]:
    """(a, b, mode) of mixture component i (velocity units; mode NaN unless triangular)."""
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
    return a, b, mode


def _mixture_parts(mixture: Mapping) -> tuple[str, float, tuple]:
    """(family, weight w of the low part, the two components (a, b, mode)) of the mixture."""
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
    parts = [_component(comp, i, family) for i, comp in enumerate(comps, start=1)]
    return family, weight, (parts[0], parts[1])


def _k2(mixture: Mapping) -> float:
    """k² of the mixture (dimensionless, > 0)."""
    k2 = _number(mixture.get("k2"), "mixture.k2 (k²)")
    if k2 <= 0:
        raise SymfallError(f"model: mixture.k2 (k²) must be > 0, got {k2:g}")
    return k2


def mixture_noise(mixture: Mapping, weight: float) -> tuple[str, float, float]:
    """(noise, κ, r) of a ``mixture`` object of stationary share ``weight``: ("iid", 0, 0), or
    ("markov", the chain's κ, r = the persistent share of var η, the generalised ε equation's
    parameter); SymfallError for an unknown noise, a missing chain or an inadmissible κ."""
    noise = mixture.get("noise", "iid")
    if noise == "iid":
        return "iid", 0.0, 0.0
    from ..mixtures.chain import chain_parameters, persistent_share
    from ..mixtures.superposition import superposition_from_dict

    if noise == "semi-markov":
        return "semi-markov", 0.0, persistent_share(superposition_from_dict(mixture))
    if noise != "markov":
        raise SymfallError(f"model: unknown mixture.noise {noise!r}; choose iid, markov or "
                           "semi-markov")

    chain = mixture.get("chain")
    if not isinstance(chain, Mapping):
        raise SymfallError("model: mixture.noise is 'markov' but mixture.chain is missing")
    kappa = chain_parameters(weight, _number(chain.get("kappa"), "mixture.chain.kappa (κ)"))["kappa"]
    # r from the mixture itself (not the file's record), so that ε is checked against the
    # equation of the noise that is simulated
    return "markov", kappa, persistent_share(superposition_from_dict(mixture))


def dwell_tables(mixture: Mapping, weight: float):
    """The semi-Markov chain's tables of a ``mixture`` object whose noise is "semi-markov"
    (SymfallError for a missing or bad ``mixture.chain``, or a stationary share of the low part
    that is not the mixture's weight w)."""
    from ..mixtures.semi_markov import chain_tables

    chain = mixture.get("chain")
    if not isinstance(chain, Mapping):
        raise SymfallError("model: mixture.noise is 'semi-markov' but mixture.chain is missing")
    tables = chain_tables(chain.get("gaps"), chain.get("bursts"))
    if not math.isclose(tables.low_share, weight, rel_tol=1e-9, abs_tol=1e-12):
        raise SymfallError(f"model: the semi-Markov chain's stationary share of the low part, "
                           f"{tables.low_share:.12g}, is not mixture.weight = {weight:.12g}")
    return tables


def _epsilon(eps_info: Mapping, omega2: float, lam: float, k2: float, disc: str,
             solved_disc: str, kappa: float = 0.0, r: float = 0.0, drive=None) -> float:
    """ε: the mixture's selected root, or (another discretisation) solved again for ``disc``."""
    if disc == solved_disc:
        eps_raw = eps_info.get("selected")
        if eps_raw is None:
            raise InadmissibleError("model: the mixture has no admissible ε "
                                    "(mixture.epsilon.selected is null)")
        return _number(eps_raw, "mixture.epsilon.selected (ε)")
    from ..symbolic.epsilon import solve_epsilon

    sol = (solve_epsilon(omega2, lam, k2, disc, kappa=kappa, r=r) if drive is None else
           drive(disc))
    if sol.selected is None:
        raise InadmissibleError(f"no admissible ε for the {disc} discretisation: "
                                f"{sol.failure_reason()}")
    return float(sol.selected)


def _stationary_recursion(eps: float, omega2: float, lam: float, vbar: float, k2: float,
                          disc: str) -> tuple[tuple[float, float, float, float], float]:
    """((φ1, φ2, ψ, μ), spectral radius ρ) of (newmain); InadmissibleError unless ε > 0, ρ < 1."""
    coef = tuple(float(c) for c in sym.ar2_coefficients_function(disc)(
        eps, omega2, lam, vbar, math.sqrt(k2)))
    if not all(math.isfinite(c) for c in coef):
        raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion's coefficients are not "
                                "finite")
    rho = ar2_spectral_radius(coef[0], coef[1])
    if eps <= 0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: ε must be > 0")
    if not rho < 1.0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion is not stationary "
                                f"(spectral radius {rho:.6g} >= 1)")
    return coef, rho


def setup_from_model(model: Any, discretisation: str | None = None) -> SimulationSetup:
    """Validate a model (``symfall.model.Model`` or its dict) and derive the recursion's setup.

    ``discretisation`` overrides the model's; when it differs from the one the mixture's ε was
    solved for, ε is solved again (:func:`symfall.symbolic.epsilon.solve_epsilon`) for it.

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
    _check_admissible(m)
    params = _section(m, "params", "")
    mixture = _mixture_section(m)
    omega2 = _number(params.get("omega2"), "params.omega2 (ω²)")
    lam = _number(params.get("lam"), "params.lam (λ)")
    eps_info = _epsilon_section(mixture)
    disc, solved_disc = _discretisations(m, eps_info, discretisation)
    family, weight, parts = _mixture_parts(mixture)
    vbar = _number(mixture.get("mean"), "mixture.mean (v̄)")
    k2 = _k2(mixture)
    noise, kappa, r = mixture_noise(mixture, weight)
    tables = dwell_tables(mixture, weight) if noise == "semi-markov" else None
    drive = None if tables is None else _drive_solver(omega2, lam, k2, mixture, tables)
    eps = _epsilon(eps_info, omega2, lam, k2, disc, solved_disc, kappa, r, drive)
    coef, rho = _stationary_recursion(eps, omega2, lam, vbar, k2, disc)
    solves = (_solves_epsilon_equation(eps, omega2, lam, k2, disc, kappa=kappa, r=r)
              if tables is None else
              _solves_drive_equation(eps, omega2, lam, k2, disc, mixture, tables))
    if disc == solved_disc and not solves:
        raise SymfallError(f"inconsistent model: ε = {eps:g} does not solve the ε equation "
                           f"(epsilonequation) for this model's ω², λ and k² (re-run "
                           f"`symfall match`)")
    return SimulationSetup(disc, eps, omega2, lam, vbar, math.sqrt(k2), family, weight,
                           parts, coef, rho, noise, kappa, r, tables,
                           None if tables is None else dict(mixture["chain"]))


def _drive_solver(omega2: float, lam: float, k2: float, mixture: Mapping, tables):
    """disc → the semi-Markov drive's ε solution for another discretisation."""
    from ..mixtures.semi_markov import solve_semi_markov_epsilon
    from ..mixtures.superposition import superposition_from_dict

    sp = superposition_from_dict(mixture)
    return lambda disc: solve_semi_markov_epsilon(omega2, lam, k2, disc, tables, sp)[0]


def initial_value(value: Any, default: float, what: str) -> float:
    """An initial velocity v_0 or v_1 (velocity units): ``default`` for None, else a finite
    number ("{what} must be a number / must be finite, got …"; a bool counts as 0 or 1)."""
    if value is None:
        return default
    if isinstance(value, bool):
        return float(value)
    return finite_number(value, what)

