r"""The likelihood fit of the recursion with its standard errors, intervals and boundary test.

:func:`fit_likelihood` fits the recursion observed through the tracking noise by Whittle's
likelihood (:mod:`symfall.learning.likelihood`) twice, without and with the admissible region's
ω² ≥ ω²_min, and returns a :class:`LikelihoodFit`: the constrained optimum (the model symfall
simulates), the unconstrained one beside it, the likelihood-ratio test between them, and 95 %
intervals of ε, ω², λ, s = ω² + ελ, φ1, φ2, σ_u², the noise level and k².

**Standard errors.**  The observed information: the exact Hessian of ℓ in the working
variables (on the boundary, reduced to the constraint's tangent space, Z(ZᵀHZ)⁻¹Zᵀ; a noise
level held or at its bound 0 drops out), carried to each quantity by the delta method with the
exact Jacobian.  Where the series is long enough (a single trajectory of at least
:data:`BATCHES`·:data:`BATCH_SAMPLES` samples, or at least :data:`BATCHES` trajectories) the same
fit is repeated on :data:`BATCHES` contiguous stretches (or groups of trajectories) and the
spread of their estimates over √B (batch means) is the alternative: each quantity's standard
error is the larger.  The information is right for a linear process with iid innovations (the
paper's drive); a drive with memory or regimes is not one, and its fourth-order cumulants add
variance to σ_u² that the batches see.  Intervals are estimate ± 1.96 se (for the positive,
skewed k², σ_u² and γ(0) on the log scale), except ω² (and k²) on the boundary, whose interval is
the profile likelihood's: the ω² ≥ ω²_min at which ℓ exceeds the constrained optimum by at most
½χ²₁(0.95) = 1.92, [ω²_min, ω²_hi], and k² ≥ k²(ω²_hi).

**The drive.**  The paper's η is iid; a drive with memory (the regime chain's, §7: ρ_η(h) = rκ^h,
spectrum (1 − r) + r(1 − κ²)/|1 − κe^{−iω}|²) is fitted beside it, and taken when the data ask
for it (the likelihood ratio above :data:`MEMORY_LR`); k² and γ(0) are then the drive's
(``drive`` in the record says which, and why).

**Determined.**  As for the paper's estimator (:mod:`symfall.learning.intervals`): a quantity
whose interval is wider than its own value is not determined; ω² and k² on the boundary are not
either (only ω²k, the drive's gain, is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import SymfallError
from .likelihood import (DERIVED, NX, Optimum, derived_function, floor_of, solve,
                         value_gradient_hessian)
from .spectral import NYQUIST, SpectralData, spectral_data

__all__ = ["BATCHES", "BATCH_SAMPLES", "LikelihoodFit", "fit_likelihood", "fit_spectral",
           "batch_bounds", "REPORTED"]

#: Stretches of the batch-means standard errors, and the samples each needs at least.
BATCHES, BATCH_SAMPLES = 8, 2000
#: The quantities with intervals, in the order tables show them.
REPORTED: tuple[str, ...] = ("epsilon", "s", "omega2", "k2", "lam", "lam_data", "phi1", "phi2",
                             "sigma_u2", "noise_variance", "noise_sigma", "gamma0", "kappa", "r")
_CHI2_95 = 3.841458820694124  # χ²₁'s 95 % quantile
#: Positive quantities whose intervals are taken on the log scale.
_POSITIVE = ("k2", "sigma_u2", "gamma0")
_Z95 = 1.959963984540054


@dataclass(frozen=True)
class LikelihoodFit:
    """The recursion's likelihood fit (module docstring).

    ``values``: the model's quantities (the constrained optimum; :data:`REPORTED`), ``se`` their
    standard errors, ``intervals`` their 95 % intervals, ``undetermined`` the names the data do
    not determine; ``unconstrained``: the quantities at the unconstrained optimum;
    ``at_boundary``: the constrained optimum lies on ω² = ω²_min; ``lr``, ``p``: the
    likelihood-ratio statistic and its p-value; ``nll``: ℓ at the two optima; ``measurement``,
    ``noise_mode`` (``"free"`` or ``"fixed"``), ``discretisation``, ``n`` samples, ``se_method``;
    ``noise_band``: the noise band's signal c₁/u² + c₂/u³ + c₃/u⁴ (:func:`noise_band`), what the
    forecast's filter carries above the recursion's band."""

    values: dict
    se: dict
    intervals: dict
    undetermined: list
    unconstrained: dict
    at_boundary: bool
    lr: float
    p: float
    nll: dict
    measurement: str
    noise_mode: str
    discretisation: str
    n: int
    omega2_floor: float
    se_method: str
    status: dict = field(default_factory=dict)
    drive: dict = field(default_factory=dict)
    variance: dict = field(default_factory=dict)
    noise_band: dict = field(default_factory=dict)

    @property
    def contains(self) -> bool:
        """The paper's admissible region contains the data's dynamics at the 5 % level."""
        return self.p >= 0.05

    def finding(self) -> str:
        """One sentence: whether the paper's family holds these dynamics, with the test."""
        u = self.unconstrained
        if not self.at_boundary:
            return ("the paper's family holds these dynamics: the likelihood's optimum lies inside "
                    f"its admissible region (omega2 = {self.values['omega2']:.4g} > 0)")
        p = "p < 1e-16" if self.p < 1e-16 else f"p = {self.p:.2g}"
        return ("the paper's family does not contain these dynamics" if self.p < 0.05 else
                "the data's dynamics lie at the edge of the paper's family") + (
            f" ({p}, likelihood ratio {self.lr:.4g}): their unconstrained optimum has omega2 = "
            f"{u['omega2']:.4g} < 0 (epsilon {u['epsilon']:.4g}, s = omega2 + epsilon*lambda "
            f"{u['s']:.4g} below epsilon*lambda {u['epsilon'] * u['lam']:.4g}); the model is the "
            "constrained optimum, on the boundary omega2 = omega2_min")

    def to_dict(self) -> dict:
        return {"estimator": "Whittle likelihood of the recursion (newmain) observed through "
                             "the tracking noise", "measurement": self.measurement,
                "noise": self.noise_mode, "discretisation": self.discretisation, "n": self.n,
                "values": dict(self.values),
                "se": {k: v for k, v in self.se.items() if math.isfinite(v)},
                "intervals": {k: [x if math.isfinite(x) else None for x in v]
                              for k, v in self.intervals.items()},
                "undetermined": list(self.undetermined), "se_method": self.se_method,
                "unconstrained": dict(self.unconstrained), "at_boundary": self.at_boundary,
                "omega2_floor": self.omega2_floor, "likelihood_ratio": self.lr,
                "p_contained": self.p, "contains": self.contains, "finding": self.finding(),
                "nll": dict(self.nll), "status": dict(self.status), "drive": dict(self.drive),
                "variance_identity": dict(self.variance), "noise_band": dict(self.noise_band)}


def noise_band(data: SpectralData, opt: Optimum) -> dict:
    """The noise band's signal of the fit ``opt`` on ``data`` (:mod:`~symfall.learning.likelihood`:
    2πf = c₁/u² + c₂/u³ + c₃/u⁴ + σ²N(ω) above the recursion's band, u = 2 − 2 cos ω):
    ``c`` [velocity², step units], ``nyquist`` = c₁/16 + c₂/64 + c₃/256 its value at ω = π, the
    least the band's signal is [velocity²], and ``source``: ``"likelihood"`` (the optimum's c)
    or, where the level was held and the band left out of the likelihood, ``"least squares"``
    (the band's non-negative least-squares fit to the periodogram, the likelihood's start);
    ``nyquist_level``: the data's own 2πf near π (on ω ≥ ``nyquist_from``·π, Hann-tapered:
    :attr:`~symfall.learning.spectral.SpectralData.nyquist_level`) [velocity²], the level the
    forecast's filter keeps its observed spectrum at there (:mod:`symfall.learning.kalman`;
    the c extrapolated to π read the untapered periodogram's leakage as power, 10⁴ times the
    data's on differenced positions)."""
    from .likelihood import noise_band_signal

    if not np.any(~data.low):
        return {"c": [0.0, 0.0, 0.0], "nyquist": 0.0, "source": "none",
                "nyquist_level": _finite(data.nyquist_level), "nyquist_from": NYQUIST}
    c, source = noise_band_signal(data, opt)
    c = [max(v, 0.0) for v in c]
    return {"c": c, "nyquist": c[0] / 16 + c[1] / 64 + c[2] / 256, "source": source,
            "nyquist_level": _finite(data.nyquist_level), "nyquist_from": NYQUIST}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _named(values: dict) -> dict:
    out = {k: float(values[k]) for k in DERIVED if k != "a"}
    out["noise_variance"] = max(out["noise_variance"], 0.0)  # (ipopt relaxes a bound by 1e-8)
    out["noise_sigma"] = math.sqrt(max(out["noise_variance"], 0.0))
    return out


def _free_coordinates(opt: Optimum, data: SpectralData, noise_mode: str) -> list[int]:
    """The working coordinates that move: the noise level and the noise band's signal drop out
    when the level is held, and each of them at its bound 0."""
    free = [0, 1, 2] if noise_mode == "fixed" else \
        [0, 1, 2] + [j for j in range(3, 7) if opt.x[j] > 1e-9]
    if opt.x[8] > 1e-6:  # the drive's memory: κ is a direction only where r > 0
        free += [7, 8]
    return free


def _covariance(data: SpectralData, disc: str, opt: Optimum, noise_mode: str,
                active: bool) -> np.ndarray:
    """The inverse observed information in the working variables (module docstring)."""
    _, _, hess = value_gradient_hessian(data, disc, opt.x, noise_mode == "free")
    free = _free_coordinates(opt, data, noise_mode)
    basis = np.eye(NX)[:, free]
    if active:  # the tangent space of ω²(x) = ω²_min
        _, jac = derived_function(data, disc)(opt.x)
        c = jac[DERIVED.index("omega2")] @ basis
        _, _, vt = np.linalg.svd(c.reshape(1, -1))
        basis = basis @ vt[1:].T
    reduced = basis.T @ hess @ basis
    try:
        inv = np.linalg.pinv(reduced, rcond=1e-12, hermitian=True)
    except np.linalg.LinAlgError:
        return np.full((NX, NX), np.nan)
    return basis @ inv @ basis.T


def _delta(data: SpectralData, disc: str, x: np.ndarray, cov: np.ndarray) -> dict:
    """Standard errors of the named quantities at ``x`` by the delta method."""
    values, jac = derived_function(data, disc)(x)
    se = {}
    for i, name in enumerate(DERIVED):
        if name == "a":
            continue
        var = float(jac[i] @ cov @ jac[i])
        se[name] = math.sqrt(var) if var >= 0 else math.nan
    nv = float(values[DERIVED.index("noise_variance")])
    se["noise_sigma"] = se["noise_variance"] / (2 * math.sqrt(nv)) if nv > 0 else math.nan
    return se


def _pieces_of(series) -> list[np.ndarray]:
    return [np.asarray(series.v[s], dtype=float) for s in series.segments()]


def batch_bounds(lengths: list[int]) -> list[list[tuple[int, int, int]]] | None:
    """The batches of the batch-means errors as (trajectory, start, stop) stretches, or None
    when the series is too short (module docstring)."""
    if len(lengths) >= BATCHES:
        order = np.array_split(np.arange(len(lengths)), BATCHES)
        return [[(int(i), 0, lengths[i]) for i in idx] for idx in order]
    if len(lengths) == 1 and lengths[0] >= BATCHES * BATCH_SAMPLES:
        edges = np.linspace(0, lengths[0], BATCHES + 1).astype(int)
        return [[(0, int(a), int(b))] for a, b in zip(edges[:-1], edges[1:])]
    return None


def _batch_se(batches: list[SpectralData], disc: str, noise, constrained: bool,
              start: np.ndarray, memory: bool) -> dict | None:
    est = []
    for data in batches:
        opt = solve(data, disc, noise, constrained, start=start, memory=memory)
        if not opt.ok:
            return None
        est.append(_named(opt.values))
    return {k: float(np.std([e[k] for e in est], ddof=1)) / math.sqrt(len(est)) for k in est[0]}


def _profile_upper(data: SpectralData, disc: str, noise, opt: Optimum, se_guess: float) -> float:
    """ω²_hi: the largest ω² whose profile ℓ is within ½χ²₁(0.95) of the constrained optimum."""
    from scipy.optimize import brentq

    target = opt.nll + 0.5 * _CHI2_95
    floor = floor_of(data)

    def excess(omega2: float) -> float:
        return solve(data, disc, noise, True, omega2_fixed=omega2, start=opt.x,
                     memory=opt.memory).nll - target

    hi = floor + max(se_guess, 10 * floor)
    for _ in range(40):
        if excess(hi) > 0:
            break
        hi = floor + 2 * (hi - floor)
    else:
        return math.inf
    return float(brentq(excess, floor, hi, xtol=1e-9 * hi, rtol=1e-10))


def fit_likelihood(series, noise, discretisation: str = "paper",
                   measurement: str | None = None) -> LikelihoodFit:
    """The likelihood fit of ``series`` (module docstring) with the tracking-noise model
    ``noise`` (:class:`~symfall.series.noise.NoiseModel`: its level fitted when estimated, held
    when given or none) read as ``measurement`` (default: the noise model's ``observed``)."""
    measurement = measurement or noise.observed
    pieces = _pieces_of(series)
    data = spectral_data(pieces, series.dt, measurement)
    bounds = batch_bounds([p.size for p in pieces])
    batches = None if bounds is None else [
        spectral_data([pieces[i][a:b] for i, a, b in group], series.dt, measurement)
        for group in bounds]
    return fit_spectral(data, batches, noise, discretisation)


def fit_spectral(data: SpectralData, batches: list[SpectralData] | None, noise,
                 discretisation: str = "paper") -> LikelihoodFit:
    """The likelihood fit of the spectral ``data`` (and of each of the ``batches``, for the
    batch-means errors; None: the information's alone) under the noise model ``noise``."""
    mode = ("free", 0.0) if noise.method == "estimated" else ("fixed", float(noise.variance))
    free, memory = _free_optimum(data, discretisation, mode)
    floor = floor_of(data)
    if free.ok and free.values["omega2"] >= floor:  # admissible: it is the constrained optimum
        con = replace(free, constrained=True)
    else:
        con = _constrained_optimum(data, discretisation, mode, free, memory["memory"])
    if not con.ok:
        raise SymfallError(f"the recursion's likelihood did not converge ({con.status})")
    active = con.values["omega2"] <= floor * (1 + 1e-6)
    lr = max(0.0, 2.0 * (con.nll - free.nll)) if active and free.ok else 0.0
    p = 0.5 * _chi2_sf(lr) if active and lr > 0 else 1.0
    se = _delta(data, discretisation, con.x, _covariance(data, discretisation, con, mode[0],
                                                         active))
    method = "observed information (exact Hessian)"
    if batches is not None:
        spread = _batch_se(batches, discretisation, mode, True, con.x, memory["memory"])
        if spread is not None:
            se = {k: max(v, spread.get(k, 0.0)) if math.isfinite(v) else spread.get(k, v)
                  for k, v in se.items()}
            method += f", or the spread over {len(batches)} batches where larger"
    values = _named(con.values)
    intervals, undetermined = _intervals(values, se, active, data, discretisation, mode, con)
    return LikelihoodFit(values=values, se=se, intervals=intervals, undetermined=undetermined,
                         unconstrained=_named(free.values), at_boundary=active, lr=lr, p=p,
                         nll={"constrained": con.nll, "unconstrained": free.nll},
                         measurement=data.measurement, noise_mode=mode[0],
                         discretisation=discretisation, n=data.n, omega2_floor=floor,
                         se_method=method, status={"constrained": con.status,
                                                   "unconstrained": free.status},
                         drive=memory, variance=_variance_check(data, values, se),
                         noise_band=noise_band(data, con))


#: The drive's memory is taken when Akaike's criterion prefers it: its two parameters must
#: raise the log-likelihood by more than 2 (a likelihood ratio above 4).  (Under the iid drive
#: κ is not identified, so no χ² law calibrates a test; and a hard test level makes a weak but
#: real memory, as the benchmark's, LR ≈ 9–10, flip in and out between readings of one motion.)
MEMORY_LR = 4.0


def _free_optimum(data: SpectralData, disc: str, mode) -> tuple[Optimum, dict]:
    """The unconstrained optimum with the paper's iid drive, or with the drive's memory when
    the data ask for it (:data:`MEMORY_LR`), and the record of that choice."""
    iid = solve(data, disc, mode, False)
    mem = _best([solve(data, disc, mode, False, memory=True)] + [
        solve(data, disc, mode, False, start=np.r_[iid.x[:7], math.atanh(k), r], memory=True)
        for k, r in _MEMORY_STARTS if iid.ok])
    lr = 2.0 * (iid.nll - mem.nll) if mem.ok and iid.ok else 0.0
    use = bool(lr > MEMORY_LR)
    record = {"memory": use, "likelihood_ratio": max(lr, 0.0),
              "p": math.exp(-max(lr, 0.0) / 2.0),  # P(χ²₂ > LR)
              "kappa": mem.values["kappa"] if use else 0.0, "r": mem.values["r"] if use else 0.0,
              "why": ("the drive has memory: its likelihood ratio to the paper's iid drive is "
                      f"{lr:.4g} (above {MEMORY_LR:.3g}: Akaike's criterion prefers it)") if use else
                     ("the paper's iid drive: a drive with memory raises the likelihood by "
                      f"{max(lr, 0.0):.3g} only (at most {MEMORY_LR:.3g})")}
    return (mem if use else iid), record


#: (κ, r) the drive's memory is also started from, at the iid optimum's recursion: a slow,
#: weak memory (the benchmark's κ 0.98, r 0.02), which the default starts miss under heavy
#: tracking noise (the benchmark's motion read as positions at 0.1 px found LR = 0 from them).
_MEMORY_STARTS = ((0.95, 0.05), (0.98, 0.02))


def _best(tries: list[Optimum]) -> Optimum:
    """The converged optimum of lowest −ℓ (else the lowest)."""
    return min(tries, key=lambda o: (not o.ok, o.nll if math.isfinite(o.nll) else math.inf))


def _constrained_optimum(data: SpectralData, disc: str, mode, free: Optimum,
                         memory: bool) -> Optimum:
    """The constrained optimum, the better of the default starts' and the one started from
    the unconstrained optimum: the boundary's likelihood has a second, degenerate optimum at
    ε → 0 (a near unit root, λ → 0) that the default starts can fall into when the data
    drift (three tracked drops, their release trimmed: ℓ −5142 there against −5235 from the
    unconstrained optimum)."""
    tries = [solve(data, disc, mode, True, memory=memory)]
    if free.ok:
        tries.append(solve(data, disc, mode, True, start=free.x, memory=memory))
    return _best(tries)


def _variance_check(data: SpectralData, values: dict, se: dict) -> dict:
    """The variance identity the ε equation is, as a check: the recursion's γ(0) against the
    data's own signal variance (the observed less the fitted noise's, σ² S_vv)."""
    signal = data.var - values["noise_variance"] * data.s00
    ratio = values["gamma0"] / signal if signal > 0 else math.nan
    z = (values["gamma0"] - signal) / se["gamma0"] if se.get("gamma0") else math.nan
    return {"gamma0": values["gamma0"], "data": signal,
            "ratio": ratio if math.isfinite(ratio) else None,
            "z": z if math.isfinite(z) else None}


def _chi2_sf(x: float) -> float:
    return math.erfc(math.sqrt(x / 2.0))  # P(χ²₁ > x)


def _intervals(values, se, active, data, disc, mode, con) -> tuple[dict, list]:
    out = {k: (values[k] - _Z95 * se[k], values[k] + _Z95 * se[k]) for k in REPORTED
           if k in se and math.isfinite(se[k])}
    for k in _POSITIVE:  # positive and skewed: the interval on the log scale (delta method)
        if k in out and values[k] > 0:
            half = _Z95 * se[k] / values[k]
            out[k] = (values[k] * math.exp(-half), values[k] * math.exp(half)) if half < 700 \
                else (0.0, math.inf)  # an error beyond the doubles: the interval is all of it
    if "noise_variance" in out:
        out["noise_variance"] = (max(0.0, out["noise_variance"][0]), out["noise_variance"][1])
        out["noise_sigma"] = tuple(math.sqrt(v) for v in out["noise_variance"])
    for key, lo, hi in (("r", 0.0, 1.0), ("kappa", -1.0, 1.0)):  # the drive's memory's range
        if key in out:
            out[key] = (max(lo, out[key][0]), min(hi, out[key][1]))
    undetermined = []
    if active:
        hi = _profile_upper(data, disc, mode, con, max(se.get("s", 0.0), 1e-12))
        out["omega2"] = (values["omega2"], hi)
        k2_hi = _k2_at(data, disc, mode, con, hi)
        out["k2"] = (k2_hi, math.inf)
        undetermined += ["omega2", "k2"]
    for k in REPORTED:
        iv, est = out.get(k), values.get(k)
        if k in undetermined:
            continue
        if iv is None or not (iv[1] - iv[0] <= abs(est)):
            undetermined.append(k)
    return out, undetermined


def _k2_at(data, disc, mode, con, omega2: float) -> float:
    if not math.isfinite(omega2):
        return 0.0
    return solve(data, disc, mode, True, omega2_fixed=omega2, start=con.x,
                 memory=con.memory).values["k2"]
