r"""The default estimator: the paper's recursion (newmain) fitted by its likelihood, the tracking
noise in it.

**The model** (docs/paper.md §8).  x = v − v̄ follows the recursion, an AR(2)

    x_{n+1} = φ1 x_n + φ2 x_{n−1} + u_n,   u_n = ψ η_n white, var u = σ_u²,

with (φ1, φ2, ψ) = :func:`~symfall.symbolic.expressions.ar2_coefficients_function`
(ε, ω², λ, v̄, k): the soft-Lasso term plus ε times the Stokes term, solved for v_{n+1}.  What is
observed is y = x + v̄ + e, e the tracking noise, whose spectrum is σ² N(ω)/(2π) by the way the
motion was read (:data:`~symfall.learning.spectral.MEASUREMENTS`):

* ``"velocity"``: a measured velocity with white noise, N(ω) = 1 (σ a velocity);
* ``"position"``: positions with white noise, differentiated by the central difference
  (z_{n+1} − z_{n−1})/(2 dt), whether symfall differentiates them (``--position-col``) or the
  tracker did (a velocity column made so, ``velocity_from="positions"``): N(ω) = sin²ω/dt²
  (σ a length; the noise on the velocity is uncorrelated at lag 1, correlated −½ at lag 2).
  The signal is read through the same difference: the central difference of positions is the
  motion's velocity averaged over two frames, the recursion filtered by
  F(ω) = (sin ω/ω)² (exact for a velocity that varies within a frame, as a ball's does; at the
  frequencies the recursion is fitted on, ω ≤ π/4, it is 1 − ω²/3 to 1 %).  For velocities F = 1.
  So the same motion read either way estimates the same recursion (tests/learning/
  test_likelihood.py measures it on three generators: ε and s agree to a few per cent).

**Two bands, one likelihood.**  The recursion is a model of the motion's dynamics, not of its
roughness at the frame scale: a ball's velocity has fine structure that no AR(2) follows, and
over the whole band a white-noise level absorbs it (and ε with it).  So Whittle's negative
log-likelihood

    ℓ = Σ_k W_k [log f(ω_k) + I(ω_k)/f(ω_k)],

over every trajectory's Fourier frequencies 0 < ω_k < π (I the periodogram of the demeaned
trajectory, averaged over the W_k blocks that share ω_k), has two parts:

* the recursion's band, ω ≤ :data:`BAND`·π: f(ω) = [σ_u² F(ω)/A(ω) + σ² N(ω)]/(2π),
  A(ω) = |1 − φ1 e^{−iω} − φ2 e^{−2iω}|²;
* the noise band above it: f(ω) = [c₁/u² + c₂/u³ + c₃/u⁴ + σ² N(ω)]/(2π), u = 2 − 2 cos ω, the
  motion there any velocity at most as rough as a random walk (c ≥ 0, three nuisance
  parameters; the band estimator's signal model, :mod:`symfall.series.noise`), the noise
  white where it enters.  The fitted c are kept in the fit's record (``noise_band``,
  :func:`~symfall.learning.likelihood_fit.noise_band`): the forecast's filter carries their level
  at ω = π (:mod:`symfall.learning.kalman`).

The noise level σ² is one parameter of both: the noise band pins it, the recursion's band reads
the dynamics under it.  ℓ is a CasADi expression minimised by ipopt with exact derivatives over
(ε, s, σ_u², σ², c) (σ² held where the level is given, 0 with none: then the noise band carries
no information on the recursion and drops out).  Whittle's estimator is consistent and
asymptotically normal for linear processes, observation noise included, on any band that
identifies its parameters.

**λ is the recursion's own**, λ² = (1 − ρ(2))/2, the paper's λ² = E v'²/E(v − v̄)² of the
recursion's output: a function of (ε, s).  The paper's λ read off the data (its moments less the
noise's, ``lam_data``) is reported beside it; the two agree when the recursion describes the
data, and only the recursion's own makes a model whose simulation, refitted, gives its ω² back
(docs/paper.md §9).

**What the recursion identifies.**  Its law depends on (ε, ω², λ) only through φ2 (ε) and φ1
(s = 1 − a, a = (1 + ε)φ1/2: s = ω² + ελ in the paper's discretisation, ω²/2 + ελ in the
consistent one), and on k and σ_η only through σ_u².  So ω² follows from s, ε and λ;
k² from the variance identity that the ε equation (epsilonequation) is, γ(0) = σ_η² with
σ_η² = γ(0): k² = 1/(ψ₁² G), ψ₁ the gain at k = 1 and G = γ(0)/σ_u² (a function of φ); c and d
separately not at all.  The ε equation then holds on the fitted parameters by construction; the
check that can fail is γ(0) of the fit against the data's own signal variance.

**The recursion's own region.**  Every fit keeps the recursion slower than the frame rate: no
characteristic root on the negative real axis (ε ≤ 1, i.e. φ2 ≤ 0, and a ≥ 0, i.e. φ1 ≥ 0), a
root there being an oscillation at the Nyquist frequency that the recursion's band (ω ≤ π/4)
cannot see and would otherwise trade for a constant; and a drive with memory is the slow part
(κ beyond the recursion's roots when they are real), else the two exchange their poles; a
complex pair cannot exchange with a real κ, and under one the drive's memory may be faster.

**The admissible region and its boundary.**  The paper's simulator needs ε > 0, |a| < 1
(stationarity) and ω² > 0 (the reformulation's ω² = β6/(2β9), and the sign of the drive,
ψ ∝ ω²k).  The fit is made twice: without the last condition (any stationary recursion) and
with ω² ≥ ω²_min = :data:`OMEGA2_FLOOR`·λ² (λ the observed one), so small that a model there is the model at ω² = 0
for any data (its log-likelihood differs by (ω²_min/se)², below 10⁻⁴ unless ω² is known to
1 % of ω²_min) yet can be simulated.  Where the two optima differ, the constrained one lies on
the boundary and the likelihood-ratio statistic LR = 2(ℓ_c − ℓ_u) tests "the paper's family
contains these dynamics": p = ½ P(χ²₁ > LR) (one inequality; Self & Liang 1987).  The model
symfall simulates is the constrained optimum; the unconstrained one is reported beside it.

Standard errors and intervals: :mod:`symfall.learning.likelihood_fit`.
"""

from __future__ import annotations

import functools
import math
import weakref
from dataclasses import dataclass, replace

import numpy as np

from .memo import Memo, digest
from .spectral import BAND, SpectralData

__all__ = ["OMEGA2_FLOOR", "Optimum", "solve", "derived_function", "DERIVED"]

#: ω²_min = OMEGA2_FLOOR·λ² [per step²]: the admissible boundary the constrained fit may reach.
OMEGA2_FLOOR = 1e-4
#: The derived quantities, in the order of :func:`derived_function`'s output.
DERIVED: tuple[str, ...] = ("epsilon", "omega2", "lam", "s", "phi1", "phi2", "sigma_u2",
                            "noise_variance", "gamma0", "k2", "a", "lam_data", "kappa", "r")
_STAT_BOUND = 1e-9  # |a| ≤ 1 − this: strictly stationary
_KAPPA_BOUND = 5.0  # |atanh κ| ≤ this: |κ| ≤ 0.9999
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


# --------------------------------------------------------------------------------------------
# The problem, as CasADi expressions
# --------------------------------------------------------------------------------------------
#: The problem's parameter vector: eight frequency vectors (I, W, cos ω, cos 2ω, N, F, the
#: recursion's band as 1/0, u = 2 − 2 cos ω), then these scalars.
_SCALARS = ("dv2", "var", "s00", "s11", "V", "Lam", "Sig", "C", "held")
_VECTORS = 8
#: The working variables: log ε, s/Λ, log σ_u²/V, σ²/Σ, the noise band's signal c₁, c₂, c₃
#: (over C), and the drive's memory: atanh κ and r.
_NX = 9


def _quantities(x, p, M: int, disc: str) -> dict:
    """The model's quantities at the working variables ``x`` (:data:`_NX`) with the parameters
    ``p`` (the data's vectors and scalars): CasADi expressions.

    (ε, s) fix the AR coefficients (φ2 = −(1 − ε)/(1 + ε), φ1 = 2(1 − s)/(1 + ε)), hence the
    recursion's own λ² = (1 − ρ(2))/2 and ω² = (s − ελ)/c (c = 1 printed, ½ consistent); the
    derived step (:func:`~symfall.symbolic.expressions.ar2_coefficients_function`) gives back
    φ1, φ2 and the gain ψ₁ at k = 1 from (ε, ω², λ)."""
    import casadi as ca

    from ..symbolic.derivations import effective_omega2
    from ..symbolic.expressions import ar2_coefficients_function

    sc = dict(zip(_SCALARS, (p[_VECTORS * M + i] for i in range(len(_SCALARS)))))
    eps, s = ca.exp(x[0]), x[1] * sc["Lam"]
    sigma_u2, noise = sc["V"] * ca.exp(x[2]), sc["Sig"] * x[3]
    a1, a2 = 2 * (1 - s) / (1 + eps), -(1 - eps) / (1 + eps)
    # the recursion's own λ² = (1 − ρ(2))/2 = (1 − φ2 − φ1)(1 − φ2 + φ1)/(2(1 − φ2)), positive
    # on the stationary region (held above 0 off it, where an iterate may step)
    lam = ca.sqrt(ca.fmax((1 - a2 - a1) * (1 - a2 + a1) / (2 * (1 - a2)), 1e-300))
    omega2 = (s - eps * lam) / effective_omega2(1.0, disc)
    phi1, phi2, psi1, _ = ar2_coefficients_function(disc)(eps, omega2, lam, 0.0, 1.0)
    a = (1 + eps) * phi1 / 2
    g = (1 - phi2) / ((1 + phi2) * ((1 - phi2) ** 2 - phi1**2))  # γ(0)/σ_u² of the AR(2)
    lam_data = ca.sqrt(ca.fmax((sc["dv2"] - noise * sc["s11"])
                               / (sc["var"] - noise * sc["s00"]), 0.0))
    kappa, r = ca.tanh(x[7]), x[8]
    # the drive's memory ρ_η(h) = r κ^h adds 2 r Σ_h κ^h γ_AR(h) to γ(0)/σ_u² (the AR(2)'s γ
    # summed in closed form: S(1 − φ1κ − φ2κ²) = κγ(1) + φ2κ²γ(0))
    memory = 1 + 2 * r * (kappa * phi1 / (1 - phi2) + phi2 * kappa**2) / (
        1 - phi1 * kappa - phi2 * kappa**2)
    return {"epsilon": eps, "omega2": omega2, "lam": lam, "s": 1 - a, "phi1": phi1,
            "phi2": phi2, "sigma_u2": sigma_u2, "noise_variance": noise,
            "gamma0": sigma_u2 * g * memory, "k2": 1 / (psi1**2 * g * memory), "a": a,
            "lam_data": lam_data, "kappa": kappa, "r": r,
            "c": [sc["C"] * x[4 + j] for j in range(3)]}


def _objective(x, p, M: int, disc: str):
    """Whittle's ℓ (module docstring) at ``x``: a CasADi expression."""
    import casadi as ca

    q = _quantities(x, p, M, disc)
    I, W, c1, c2, N, F, low, u = (p[i * M:(i + 1) * M] for i in range(_VECTORS))
    phi1, phi2 = q["phi1"], q["phi2"]
    A = 1 + phi1**2 + phi2**2 - 2 * phi1 * (1 - phi2) * c1 - 2 * phi2 * c2
    rough = q["c"][0] / u**2 + q["c"][1] / u**3 + q["c"][2] / u**4  # the noise band's signal
    kappa, r = q["kappa"], q["r"]
    drive = (1 - r) + r * (1 - kappa**2) / (1 + kappa**2 - 2 * kappa * c1)  # η's shape
    signal = low * (q["sigma_u2"] * drive * F / A) + (1 - low) * rough
    held = p[_VECTORS * M + _SCALARS.index("held")]  # 1: the level held, the noise band out
    f = (signal + q["noise_variance"] * N + (1 - low) * held) / (2 * math.pi)
    return ca.dot(W, ca.log(f) + I / f), q


@functools.lru_cache(maxsize=16)
def _functions(M: int, disc: str):
    """(the solver, ℓ's value-gradient-Hessian function, the derived quantities' function) of
    the problem with M frequencies: built once per size and discretisation."""
    import casadi as ca

    x, p = ca.MX.sym("x", _NX), ca.MX.sym("p", _VECTORS * M + len(_SCALARS))
    L, q = _objective(x, p, M, disc)
    # the drive's memory is the slow part: κ beyond the recursion's roots where they are real
    # (κ² − φ1κ − φ2 ≥ 0 and κ ≥ φ1/2 when φ1² + 4φ2 ≥ 0), else a real root and κ trade places
    # and both spectra are the same; a complex pair cannot trade with a real κ, and a drive
    # faster than an oscillating recursion (κ = 0.6 under roots of modulus 0.93) is allowed
    kappa, r, phi1, phi2 = q["kappa"], q["r"], q["phi1"], q["phi2"]
    real_roots = ca.fmax(phi1**2 + 4 * phi2, 0)
    g = ca.vertcat(q["a"], q["omega2"], r * (kappa**2 - phi1 * kappa - phi2),
                   r * (kappa - phi1 / 2) * real_roots)
    solver = ca.nlpsol(f"whittle_{M}_{disc}", "ipopt", {"x": x, "p": p, "f": L, "g": g},
                       {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                        "show_eval_warnings": False,
                        "ipopt.tol": 1e-11, "ipopt.acceptable_tol": 1e-8,
                        "ipopt.bound_relax_factor": 0.0,
                        "ipopt.max_iter": 500})
    hess, grad = ca.hessian(L, x)
    vgh = ca.Function("vgh", [x, p], [L, grad, hess])
    derived = ca.vertcat(*(q[k] for k in DERIVED))
    dfun = ca.Function("derived", [x, p], [derived, ca.jacobian(derived, x)])
    return solver, vgh, dfun


def derived_function(data: SpectralData, disc: str):
    """``x ↦ (derived values, their Jacobian in x)`` (:data:`DERIVED`) for ``data``."""
    _, _, dfun = _functions(data.w.size, disc)
    p, _ = _parameters(data)

    def evaluate(x):
        values, jac = dfun(x, p)
        return np.array(values, dtype=float).ravel(), np.array(jac, dtype=float)
    return evaluate


def _high_band_fit(data: SpectralData) -> tuple[np.ndarray, float]:
    """(c₁, c₂, c₃, σ²) ≥ 0 by non-negative least squares of 2πI on the noise band's columns
    (1/u², 1/u³, 1/u⁴, N): the starting point of the noise band, and its scales (computed once
    per data object: every solve on it reads them)."""
    known = _HIGH_BAND.get(data)
    if known is None:
        known = _HIGH_BAND[data] = _high_band_nnls(data)
    return known[0].copy(), known[1]


_HIGH_BAND: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _high_band_nnls(data: SpectralData) -> tuple[np.ndarray, float]:
    from scipy.optimize import nnls

    high = ~data.low
    if not np.any(high):
        return np.zeros(4), 1.0
    u = data.u[high]
    cols = np.column_stack([1 / u**2, 1 / u**3, 1 / u**4, data.N[high]])
    norms = np.linalg.norm(cols, axis=0)
    sol, _ = nnls(cols / norms, 2 * math.pi * data.I[high])
    return sol / norms, float(np.mean(2 * math.pi * data.I[high]))


def _scales(data: SpectralData) -> dict:
    """The problem's scales of ``data`` (V, Λ, Σ, C: the working variables' units)."""
    sol, power = _high_band_fit(data)
    sig = sol[3] if sol[3] > 0 else power / float(np.mean(data.N[~data.low])) \
        if np.any(~data.low) else data.var
    return {"V": data.var, "Lam": data.dv2 / data.var, "Sig": max(sig, 1e-300),
            "C": max(power * float(np.mean(data.u[~data.low])) if np.any(~data.low) else 1.0,
                     1e-300)}


def _parameters(data: SpectralData, noise_free: bool = True):
    """The problem's parameter vector as CasADi takes it (a ``DM``; ``noise_free``: the noise
    level is a parameter, else the noise band carries no information on the recursion and is
    left out: weight 0), and its digest (:func:`~symfall.learning.memo.digest`).

    Made once per data object and reading: CasADi converts a numpy vector element by element
    (about 0.1 µs each: 0.4 s for the 4·10⁶ entries of 10⁶ samples, more than the function
    evaluates in), so every solve and derivative on the same data reuses the one ``DM``."""
    known = _PARAMETERS.setdefault(data, {})
    if noise_free not in known:
        import casadi as ca

        sc = _scales(data)
        weight = data.W if noise_free else data.W * data.low
        vec = np.concatenate([data.I, weight, np.cos(data.w), np.cos(2 * data.w), data.N, data.F,
                              data.low.astype(float), data.u,
                              [data.dv2, data.var, data.s00, data.s11, sc["V"], sc["Lam"],
                               sc["Sig"], sc["C"], 0.0 if noise_free else 1.0]])
        known[noise_free] = (ca.DM(vec.tolist()), digest(vec))  # a list converts fastest
    return known[noise_free]


_PARAMETERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Optimum:
    """One optimum: the working variables ``x``, ℓ there (``nll``), whether ipopt converged
    (``status``), the derived quantities ``values`` (:data:`DERIVED`) and ``constrained``."""

    x: np.ndarray
    nll: float
    status: str
    values: dict
    constrained: bool
    noise_free: bool = True
    memory: bool = False

    @property
    def ok(self) -> bool:
        return self.status in _CONVERGED


def _starts(data: SpectralData, noise: tuple[str, float],
            memory: bool = False) -> list[np.ndarray]:
    """Starting points: the recursion's band's lag-1 and lag-2 autocorrelations read as an
    AR(2) (Yule–Walker), the noise band by non-negative least squares, at two noise levels
    when the level is free."""
    low = data.low
    acov = [float(np.sum((data.W * data.I * np.cos(h * data.w))[low])) for h in range(3)]
    r1, r2 = acov[1] / acov[0], acov[2] / acov[0]
    p2 = float(np.clip((r2 - r1 * r1) / max(1 - r1 * r1, 1e-12), -0.95, 0.95))
    p1 = float(np.clip(r1 * (1 - p2), -1.9, 1.9))
    eps = (1 + p2) / (1 - p2)
    s = 1 - (1 + eps) * p1 / 2
    sc = _scales(data)
    sol, _ = _high_band_fit(data)
    c = list(sol[:3] / sc["C"])
    levels = {"free": (1.0, 0.1), "fixed": (noise[1] / sc["Sig"],)}[noise[0]]
    base = [np.array([math.log(max(eps, 1e-6)), s / sc["Lam"], math.log(0.1), lv, *c, 0.0, 0.0])
            for lv in levels]
    if not memory:
        return base
    return [np.r_[base[0][:7], math.atanh(k), 0.3] for k in (0.3, 0.7, 0.95)]


def solve(data: SpectralData, disc: str, noise: tuple[str, float], constrained: bool,
          omega2_fixed: float | None = None, start: np.ndarray | None = None,
          memory: bool = False) -> Optimum:
    """The optimum of ℓ: ``noise`` = ("free", 0) or ("fixed", σ²); ``constrained``: ω² ≥ ω²_min
    (:data:`OMEGA2_FLOOR`); ``omega2_fixed``: ω² held at that value (the profile likelihood);
    ``start``: the working variables to start from (else :func:`_starts`' best); ``memory``:
    the drive's memory (κ, r) free (else the paper's iid drive, r = 0).

    A problem solved before (the same data, bounds, start and options) is answered from the
    memo of optima (:data:`_MEMO`), bit for bit what solving it again gives."""
    solver, _, dfun = _functions(data.w.size, disc)
    free = noise[0] == "free"
    p, p_digest = _parameters(data, free)
    sc = _scales(data)
    floor = floor_of(data)
    lbg = [0.0, floor if constrained else -np.inf, 0.0, 0.0]  # a ≥ 0: no root below 0
    ubg = [1 - _STAT_BOUND, np.inf, np.inf, np.inf]
    if omega2_fixed is not None:
        lbg[1] = ubg[1] = omega2_fixed
    cap = data.noise_cap() / sc["Sig"]
    lbx = [-30.0, -np.inf, -60.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # regimes persist: κ ≥ 0
    ubx = [0.0, np.inf, 30.0, cap, np.inf, np.inf, np.inf, _KAPPA_BOUND, 1.0 - 1e-6]  # ε ≤ 1
    if not free:  # the level held: the noise band drops out, its signal with it
        lbx[3] = ubx[3] = min(noise[1] / sc["Sig"], cap)
        lbx[4:7] = ubx[4:7] = [0.0, 0.0, 0.0]
    if not memory:
        lbx[7:] = ubx[7:] = [0.0, 0.0]
    key = digest(p_digest, disc, OMEGA2_FLOOR, BAND, _STAT_BOUND, _KAPPA_BOUND, _CONVERGED, lbx, ubx,
                 lbg, ubg, start, noise, memory, constrained or omega2_fixed is not None)
    hit = _MEMO.get(key)
    if hit is not None:
        return replace(hit, values=dict(hit.values))
    best = None
    starts = ([start] if start is not None else []) + _starts(data, noise, memory)
    for i, x0 in enumerate(starts):
        if start is not None and i == 1 and best is not None and best[2] in _CONVERGED:
            break  # the start given converged: the default starts are the fallback only
        x0 = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
        r = solver(x0=x0, p=p, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
        nll = float(r["f"])
        status = solver.stats()["return_status"]
        rank = (status not in _CONVERGED, nll if math.isfinite(nll) else math.inf)
        if best is None or rank < best[3]:
            best = (np.array(r["x"], dtype=float).ravel(), nll, status, rank)
    x, nll, status, _ = best
    values = dict(zip(DERIVED, np.array(dfun(x, p)[0], dtype=float).ravel()))
    x.setflags(write=False)  # shared by the memo's hits
    opt = Optimum(x=x, nll=nll, status=status, values={k: float(v) for k, v in values.items()},
                  constrained=constrained or omega2_fixed is not None, noise_free=free,
                  memory=memory)
    _MEMO.put(key, opt)
    return replace(opt, values=dict(opt.values))


#: The optima :func:`solve` keeps (:class:`~symfall.learning.memo.Memo`): a fit solves the same
#: problem more than once (the choice of reading and the fit itself; a report's stages; a
#: notebook that fits again), and ipopt from the same start on the same data gives the same
#: optimum, so a problem seen before is answered from its record (an optimum is a few hundred
#: bytes; the least recently used go first).
_MEMO = Memo(1024)


def clear_memo() -> None:
    """Forget every optimum :func:`solve` kept."""
    _MEMO.clear()


def value_gradient_hessian(data: SpectralData, disc: str, x: np.ndarray,
                           noise_free: bool = True):
    """(ℓ, ∇ℓ, ∇²ℓ) at the working variables ``x`` (exact, CasADi's algorithmic derivatives)."""
    _, vgh, _ = _functions(data.w.size, disc)
    L, g, h = vgh(x, _parameters(data, noise_free)[0])
    return float(L), np.array(g, dtype=float).ravel(), np.array(h, dtype=float)


def floor_of(data: SpectralData) -> float:
    """ω²_min of ``data`` [per step²] (:data:`OMEGA2_FLOOR`·λ² with the observed λ)."""
    return OMEGA2_FLOOR * data.dv2 / data.var


def noise_band_signal(data: SpectralData, opt: Optimum) -> tuple[list[float], str]:
    """(c₁, c₂, c₃) of the noise band's signal c₁/u² + c₂/u³ + c₃/u⁴ at the optimum ``opt`` on
    ``data`` [velocity², step units], with their source: ``"likelihood"`` (the optimum's) or,
    where the level was held and the band left out of ℓ (c held at 0), ``"least squares"``
    (the band's non-negative least-squares fit, the likelihood's start)."""
    if opt.noise_free:
        scale = _scales(data)["C"]
        return [float(scale * opt.x[4 + j]) for j in range(3)], "likelihood"
    return [float(v) for v in _high_band_fit(data)[0][:3]], "least squares"


__all__ += ["value_gradient_hessian", "floor_of", "NX", "clear_memo", "noise_band_signal"]
#: The number of working variables (for the errors' Hessian).
NX = _NX
