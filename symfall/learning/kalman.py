r"""The fitted recursion's forecast: its Kalman filter, the state hidden under the tracking noise.

**The model** is the likelihood's (:mod:`symfall.learning.likelihood`): x = v − v̄ follows the
recursion x_{n+1} = φ1 x_n + φ2 x_{n−1} + u_n (φ1, φ2 the paper's ε, ω², λ through
:func:`~symfall.symbolic.expressions.ar2_coefficients_function`) with var u = σ_u², the drive u
white (the paper's η) or with memory ρ_u(h) = r κ^h, and what is observed is y = (the motion as
read) + v̄ + tracking noise of level σ.  As a linear state space a_{n+1} = T a_n + w_n, y_n = v̄ + H a_n + e_n:

* the drive's memory is a state: u_n = w_n + m_n, w white of variance (1 − r)σ_u², m an AR(1)
  m_{n+1} = κ m_n + ξ_n of variance rσ_u² (var ξ = rσ_u²(1 − κ²)), so that var u = σ_u² and
  ρ_u(h) = rκ^h, the spectrum (1 − r) + r(1 − κ²)/|1 − κe^{−iω}|² of the likelihood;
* ``"velocity"`` (white noise on the velocity, σ a velocity): a_n = (x_n, x_{n−1}, m_n),
  y_n = v̄ + x_n + e_n, var e = σ²;
* ``"position"`` (white noise of σ, a length, on positions, then the central difference
  (z_{n+1} − z_{n−1})/(2 dt) as symfall takes it): a_n = (x_{n+1}, x_n, m_{n+1}, e_{n+1}, e_n,
  e_{n−1}), y_n = v̄ + (x_n + x_{n+1})/2 + (e_{n+1} − e_{n−1})/(2 dt): the noise on the velocity
  is uncorrelated at lag 1 and correlated −½ at lag 2, exactly, and the signal is the two-frame
  average of the recursion's samples, what positions summed from them (z_n = Σ x dt) give.
  (The likelihood reads that average as a velocity varying within a frame, F(ω) = (sin ω/ω)²,
  which no finite state holds; the two-frame average is F = cos²(ω/2): 1 − ω²/4 against
  1 − ω²/3, 5 % apart at the band's edge ω = π/4, and the same at ω → 0.)

**The filter** starts each trajectory at the stationary law (mean 0, covariance P₀ with
P₀ = T P₀ Tᵀ + Q) and runs the Kalman recursion: innovation ν_n = y_n − v̄ − H â_n, its variance
F_n = H P_n Hᵀ + R, gain K_n = T P_n Hᵀ/F_n, â_{n+1} = T â_n + K_n ν_n, P_{n+1} = T P_n Tᵀ + Q −
F_n K_n K_nᵀ, computed in Joseph's form (T − K_n H) P_n (T − K_n H)ᵀ + Q + R K_n K_nᵀ (R the
tracking noise's variance on y with the floor below).  The covariances do not depend on the data: they are run once, until they settle
(P_{n+1} = P_n to :data:`SETTLED`, some hundred steps for the benchmark's velocities) or for
:data:`GAIN_STEPS` steps, and shared by a series' trajectories; the means follow them step by
step until then, and after that are a fixed linear recursion computed by ``scipy.signal.lfilter``
along the triangular (Schur) coordinates of T − KH: O(n) per trajectory, each trajectory (drop)
filtered from its own start.

**The floor at the Nyquist frequency.**  The likelihood fits the recursion on ω ≤ π/4 only;
above it, its noise band reads the data's power as c₁/u² + c₂/u³ + c₃/u⁴ + σ²N(ω) (u = 2 − 2 cos ω),
a nuisance signal the recursion does not contain.  The filter inverts the model's observed
spectrum, and where that spectrum is far below the data's, the data's power there passes into
the forecast errors amplified by their ratio.  Under ``"position"`` the model's observed spectrum
vanishes at ω = π (the two-frame average cos²(ω/2) and the differenced noise sin²ω both do): its
moving average has a unit root, which a noise level σ² ≈ 0 leaves uncovered.  On a noise-free
smooth motion (the two-state motion of tests/_motions.py, its velocity column read exactly, 20 000
frames) the fit takes that reading with σ² = 5e-9; T − KH then has an eigenvalue 0.99994, the
1-step innovation filter's gain at ω = π is 5.6e4, and the data's power there (2πI ≈ 1.8e-5
cm²/s² near π) made the 1-step errors out of sample 1.03 cm/s against the filter's own sd 0.02
and AutoReg's 0.025 (42 times; 10-step 11 times; the sphere's motion 29 and 10 times).  The
covariance recursion was not the cause: P stayed symmetric and positive definite throughout
(its least eigenvalue 1e-9 of its largest, the same in Joseph's form, which it now uses).

So the filter carries the data's power at π that its model lacks: a white observation noise
R_floor added to R, the data's own level near π (the mean Hann-tapered 2πI on ω ≥ 0.99π,
:data:`~symfall.learning.spectral.NYQUIST`; ``estimators.likelihood.noise_band.nyquist_level``
in the model file) less the mean of the model's observed 2πf there, never below 0
(:func:`nyquist_floor`): the filter's observed spectrum near π is then at least the data's.
Far below the recursion's power in its band, it changes nothing there; at π it bounds the
filter's gain (6.7 on that motion, T − KH's largest eigenvalue 0.86, the covariances settled in
90 steps, the filter's 1-step sd 0.026 against its errors' 0.024) and the forecast is
AutoReg's (1-step 1.004 times out of sample, 10-step 1.006; the sphere's motion 1.02, 1.06).
Why the data's tapered level and not the noise band's fit extrapolated to π (c₁/16 + c₂/64 +
c₃/256, kept beside it as ``noise_band.nyquist``): the untapered periodogram the likelihood
reads leaks a smooth motion's low-frequency power up to π, so where the data do vanish at π
(positions read without noise and differenced: their tapered level is 4e-10 cm²/s², the
extrapolated fit's 4e-6) that floor was 10⁴ times too high and cost 20 % of the 1-step RMSE
(1.18 → 1.43 times AutoReg's); the tapered level puts no floor there, and these forecasts are
what they were.  A model built from parameters (:func:`state_space`) has no floor unless given
one: the exact filter of the recursion and its tracking noise, which the tests compare with
Durbin–Levinson; and a model file written before the level was stored reads as before, with
none (refit it to have one).

**The forecast** from origin t, h steps ahead, is ŷ_{t+h|t} = v̄ + H T^{h−1} â_{t+1}: the
conditional mean E[y_{t+h} | y_0 … y_t] of the model for a Gaussian drive, its best linear
predictor for any drive with these second moments (the regimes' drive is not Gaussian).  F_n is
the 1-step prediction error's variance given the n observations before, and its limit the
innovation variance of the observed series (Kolmogorov–Szegő: exp ∫ log 2πf dω/2π).

Units: velocities in the data's unit (cm/s …), time in steps of dt seconds.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import SymfallError
from .spectral import MEASUREMENTS

__all__ = ["StateSpace", "state_space", "model_state_space", "filter_series", "forecast",
           "predict", "forecast_scores", "nyquist_floor", "SETTLED", "GAIN_STEPS"]

#: The covariances count as settled when ‖P_{n+1} − P_n‖ ≤ SETTLED·‖P_n‖.
SETTLED = 1e-13
#: The most steps the covariances are run before the gain is held.  A "position" model without
#: a floor (module docstring) never settles: both its signal (x_n + x_{n+1})/2 and its noise
#: (e_{n+1} − e_{n−1})/(2 dt) vanish at ω = π, so y has a unit root in its moving average and the
#: covariances reach their limit as slowly; after 2¹⁴ steps F is within 10⁻⁴ (relative) of its
#: value after 2¹⁷, and the held gain's forecasts differ from the exact ones by 10⁻⁵ of the
#: innovation variance in mean square (the benchmark's recursion, measured).  With a floor the
#: unit root is gone and the covariances settle in some hundred steps.
GAIN_STEPS = 1 << 14


@dataclass(frozen=True, eq=False)
class StateSpace:
    """The recursion observed through the tracking noise as a linear state space (module
    docstring): a_{n+1} = T a_n + w (cov Q), y_n = v̄ + H a_n + e (var R); ``dt`` [s], ``unit``
    the velocity's, ``measurement`` one of :data:`~symfall.learning.spectral.MEASUREMENTS`;
    ``positions``: the model was fitted on positions (True), on a velocity column (False), or
    is not a fitted model's (None): a series read the other way is refused; ``floor``: the
    white observation noise [velocity²] added to R so that the observed spectrum does not fall
    below the likelihood's at ω = π (module docstring, *The floor*; 0: the exact filter of the
    recursion and the tracking noise)."""

    T: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    R: float
    vbar: float
    measurement: str
    dt: float
    unit: str | None = None
    positions: bool | None = None
    floor: float = 0.0

    @property
    def P0(self) -> np.ndarray:
        """The stationary covariance of the state, P₀ = T P₀ Tᵀ + Q."""
        from scipy.linalg import solve_discrete_lyapunov

        P = solve_discrete_lyapunov(self.T, self.Q)
        return 0.5 * (P + P.T)

    def gains(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, F, P) of the first min(n, settled) steps: the gains (m, k), the innovation
        variances (m,) and the predicted covariances (m, k, k); after them every step is the
        last one's."""
        T, Q, H, R = self.T, self.Q, self.H, self.R
        P = self.P0
        Ks, Fs, Ps = [], [], []
        for _ in range(min(max(int(n), 1), GAIN_STEPS)):
            F = float(H @ P @ H) + R
            if not F > 0:
                raise SymfallError("the forecast's innovation variance is not positive: the "
                                   "model has neither drive nor tracking noise")
            K = T @ P @ H / F
            # Joseph's form, (T − KH) P (T − KH)ᵀ + Q + R KKᵀ: a sum of positive semi-definite
            # terms, equal to T P Tᵀ + Q − F KKᵀ but without its cancellation
            M = T - np.outer(K, H)
            nxt = M @ P @ M.T + Q + R * np.outer(K, K)
            nxt = 0.5 * (nxt + nxt.T)
            Ks.append(K), Fs.append(F), Ps.append(P)
            if np.max(np.abs(nxt - P)) <= SETTLED * np.max(np.abs(P)):
                break
            P = nxt
        return np.array(Ks), np.array(Fs), np.array(Ps)

    def error_variance(self, steps: int) -> np.ndarray:
        """The settled h-step prediction error variance of y for h = 1 … ``steps``
        [velocity²]: H (T^{h−1} P T^{h−1}ᵀ + Σ_{j<h−1} T^j Q T^jᵀ) Hᵀ + R, P the settled
        predicted covariance."""
        _, _, Ps = self.gains(GAIN_STEPS)
        P, out = Ps[-1], []
        for _ in range(int(steps)):
            out.append(float(self.H @ P @ self.H) + self.R)
            P = self.T @ P @ self.T.T + self.Q
        return np.array(out)

    def horizons(self, steps: int) -> np.ndarray:
        """(steps, k): row h−1 is H T^{h−1}, the h-step forecast's weights on â_{t+1}."""
        rows, g = [], self.H.copy()
        for _ in range(int(steps)):
            rows.append(g)
            g = g @ self.T
        return np.array(rows)


def state_space(phi1: float, phi2: float, sigma_u2: float, noise_variance: float,
                vbar: float = 0.0, *, measurement: str = "velocity", dt: float = 1.0,
                kappa: float = 0.0, r: float = 0.0, unit: str | None = None,
                floor: float = 0.0) -> StateSpace:
    """The :class:`StateSpace` of the recursion x_{n+1} = φ1 x_n + φ2 x_{n−1} + u_n
    (``phi1``, ``phi2``; var u = ``sigma_u2`` [velocity²], drive memory ``kappa``, ``r``) seen
    as ``measurement`` with the tracking noise's ``noise_variance`` σ² [velocity² for
    "velocity", length² for "position"], around the mean ``vbar`` v̄ [velocity], the step
    ``dt`` [s]; ``floor``: white observation noise [velocity²] on top of the tracking noise
    (module docstring, *The floor*; 0, the default: the exact filter of the recursion)."""
    values = dict(phi1=phi1, phi2=phi2, sigma_u2=sigma_u2, noise_variance=noise_variance,
                  vbar=vbar, dt=dt, kappa=kappa, r=r, floor=floor)
    bad = [k for k, x in values.items() if not (isinstance(x, (int, float, np.floating))
                                                  and math.isfinite(x))]
    if bad:
        raise SymfallError(f"the forecast's model needs a finite {bad[0]}, got {values[bad[0]]!r}")
    if measurement not in MEASUREMENTS:
        raise SymfallError(f"unknown measurement {measurement!r}; choose one of "
                           f"{', '.join(MEASUREMENTS)}")
    roots = np.roots([1.0, -phi1, -phi2])
    if not np.all(np.abs(roots) < 1):
        raise SymfallError(f"the recursion (phi1 {phi1:.6g}, phi2 {phi2:.6g}) is not stationary: "
                           "its forecast has no stationary start")
    if not (sigma_u2 >= 0 and noise_variance >= 0 and dt > 0 and 0 <= r < 1 and abs(kappa) < 1
            and floor >= 0):
        raise SymfallError("the forecast's model needs sigma_u2 >= 0, a tracking-noise variance "
                           ">= 0, dt > 0, 0 <= r < 1, |kappa| < 1 and a floor >= 0")
    white, slow = sigma_u2 * (1.0 - r), sigma_u2 * r * (1.0 - kappa**2)
    if measurement == "velocity":
        T = np.array([[phi1, phi2, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, kappa]])
        Q = np.diag([white, 0.0, slow])
        H, R = np.array([1.0, 0.0, 0.0]), float(noise_variance)
    else:
        T = np.zeros((6, 6))
        T[0, :3] = phi1, phi2, 1.0
        T[1, 0] = T[4, 3] = T[5, 4] = 1.0
        T[2, 2] = kappa
        Q = np.diag([white, 0.0, slow, noise_variance, 0.0, 0.0])
        H, R = np.array([0.5, 0.5, 0.0, 0.5 / dt, 0.0, -0.5 / dt]), 0.0
    return StateSpace(T=T, Q=Q, H=H, R=R + float(floor), vbar=float(vbar),
                      measurement=measurement, dt=float(dt), unit=unit, floor=float(floor))


def nyquist_floor(phi1: float, phi2: float, sigma_u2: float, noise_variance: float,
                  measurement: str, dt: float, level, kappa: float = 0.0,
                  r: float = 0.0) -> float:
    """The floor [velocity²] that lifts the filter's observed spectrum near ω = π to the data's
    ``level`` there (2πf on ω ≥ :data:`~symfall.learning.spectral.NYQUIST`·π, Hann-tapered:
    ``estimators.likelihood.noise_band.nyquist_level``): ``level`` less the mean of the model's
    own 2πf on that band, σ_u² drive(ω) F(ω)/A(ω) + σ² N(ω) (F = cos²(ω/2), N = sin²ω/dt² for
    "position", both 1 for "velocity"), never below 0 (module docstring, *The floor*); 0 for a
    ``level`` that is not a positive number (a model file written before it was stored)."""
    from .spectral import NYQUIST

    if not (isinstance(level, (int, float)) and math.isfinite(level) and level > 0):
        return 0.0
    w = np.linspace(NYQUIST * math.pi, math.pi, 65)
    A = np.abs(1.0 - phi1 * np.exp(-1j * w) - phi2 * np.exp(-2j * w)) ** 2
    drive = (1.0 - r) + r * (1.0 - kappa**2) / np.abs(1.0 - kappa * np.exp(-1j * w)) ** 2
    if measurement == "position":
        own = sigma_u2 * drive * np.cos(w / 2) ** 2 / A + noise_variance * np.sin(w) ** 2 / dt**2
    else:
        own = sigma_u2 * drive / A + noise_variance
    return max(float(level) - float(np.mean(own)), 0.0)


def model_state_space(model, noise_variance: float | None = None,
                      floor: bool = True) -> StateSpace:
    """The :class:`StateSpace` of a fitted :class:`~symfall.model.Model` (or the estimator
    :class:`~symfall.notebook.SoftLasso`, or a model file's path): the likelihood's φ1, φ2,
    σ_u², κ, r and σ² (``estimators.likelihood.values``), its measurement, the model's v̄
    (``params.vbar``), dt and velocity unit (``data``), and the floor of the data's level near
    ω = π (``estimators.likelihood.noise_band.nyquist_level``, :func:`nyquist_floor`; 0 for a
    model file written without it); ``noise_variance``: σ² in place of the fitted one (a level measured on
    a still ball) [velocity² or length², as the measurement]; ``floor`` False: no floor (the
    data taken for the motion itself, ``--tracking-noise none``)."""
    from ..model import Model, load_model

    if hasattr(model, "model_"):
        model = model.model_
    if not isinstance(model, Model):
        model = load_model(model)
    lik = (model.extra.get("estimators") or {}).get("likelihood")
    values = lik.get("values") if isinstance(lik, dict) else None
    need = ("phi1", "phi2", "sigma_u2", "noise_variance")
    if not isinstance(values, dict) or any(values.get(k) is None for k in need):
        raise SymfallError("the model has no likelihood fit (estimators.likelihood.values with "
                           "phi1, phi2, sigma_u2, noise_variance): refit it with symfall fit")
    units = model.data.get("units") or {}
    if noise_variance is not None:
        values = {**values, "noise_variance": noise_variance}
    kappa, r = values.get("kappa") or 0.0, values.get("r") or 0.0
    band = lik.get("noise_band") or {}  # absent from model files written before the floor: 0
    floor = nyquist_floor(values["phi1"], values["phi2"], values["sigma_u2"],
                          values["noise_variance"], lik.get("measurement"),
                          model.data.get("dt") or 1.0, band.get("nyquist_level"), kappa,
                          r) if floor else 0.0
    ss = state_space(*(values[k] for k in need), model.params.get("vbar"),
                     measurement=lik.get("measurement"), dt=model.data.get("dt"),
                     kappa=kappa, r=r, unit=units.get("velocity"), floor=floor)
    reading = (model.data.get("input") or {}).get("position_column")
    return dataclasses.replace(ss, positions=reading is not None)


def _settled_means(M: np.ndarray, K: np.ndarray, a0: np.ndarray, z: np.ndarray) -> np.ndarray:
    """a_{j+1} = M a_j + K z_j from a_0 = ``a0``: (z.size + 1, k), by lfilter along the Schur
    coordinates of M (upper triangular: the last coordinate first)."""
    from scipy.linalg import schur
    from scipy.signal import lfilter

    U, Z = schur(M.astype(complex), output="complex")
    g, c0 = Z.conj().T @ K, Z.conj().T @ a0
    k, n = M.shape[0], z.size
    c = np.empty((k, n + 1), dtype=complex)
    for i in range(k - 1, -1, -1):
        drive = g[i] * z + U[i, i + 1:] @ c[i + 1:, :n]
        lam = U[i, i]
        c[i, 0] = c0[i]
        c[i, 1:] = lfilter([1.0], [1.0, -lam], drive, zi=[lam * c0[i]])[0]
    return (Z @ c).real.T


def filter_series(ss: StateSpace, y, gains=None) -> tuple[np.ndarray, np.ndarray]:
    """The filter on one trajectory ``y`` (observed velocities one step apart): (â, F), â of
    shape (n + 1, k) the predicted states (â[t] given y_0 … y_{t−1}; â[0] = 0) and F (n,) the
    1-step prediction errors' variances [velocity²].  ``gains``: :meth:`StateSpace.gains` of at
    least n steps (or settled), shared by the trajectories of one series."""
    y = np.asarray(y, dtype=float) - ss.vbar
    n = y.size
    Ks, Fs, _ = ss.gains(n) if gains is None else gains
    m = min(len(Fs), n)
    a = np.zeros((n + 1, ss.H.size))
    for t in range(m):
        a[t + 1] = ss.T @ a[t] + Ks[t] * (y[t] - ss.H @ a[t])
    if m < n:
        K = Ks[-1]
        a[m:] = _settled_means(ss.T - np.outer(K, ss.H), K, a[m], y[m:])
    F = np.concatenate([Fs[:m], np.full(n - m, Fs[-1])])
    return a, F


def _trajectories(data, ss: StateSpace) -> list[np.ndarray]:
    """The trajectories of ``data``: a :class:`~symfall.series.Series` (checked against the
    model: its dt and unit), one array of velocities or a list of them (at the model's dt)."""
    segments = getattr(data, "segments", None)
    if segments is None:
        many = isinstance(data, (list, tuple)) and bool(data) and all(
            np.ndim(p) == 1 for p in data)
        try:
            out = [np.asarray(p, dtype=float) for p in (data if many else [data])]
        except (TypeError, ValueError):
            out = []
        if not out or any(p.ndim != 1 or p.size == 0 for p in out):
            raise SymfallError("forecast: the data are one array of velocities or a list of them "
                               "(one a trajectory), or a symfall Series")
        if not all(np.all(np.isfinite(p)) for p in out):
            raise SymfallError("forecast: the velocities must be finite")
        return out
    if abs(data.dt - ss.dt) > 1e-6 * ss.dt:
        raise SymfallError(f"the data's time step {data.dt:.6g} s is not the model's "
                           f"{ss.dt:.6g} s: the recursion is per step; resample the data")
    read = getattr(data, "position", None) is not None
    if ss.positions is not None and read != ss.positions:
        fitted, given = ("positions", "velocities") if ss.positions else ("velocities",
                                                                         "positions")
        raise SymfallError(f"the model was fitted on {fitted}, the data are {given}: its "
                           f"tracking noise is the {fitted}'; read the data as it was read "
                           f"({'--position-col' if ss.positions else '--velocity-col'})")
    if ss.unit and data.velocity_unit == "unknown":
        warnings.warn(f"the data's velocity unit is not stated: taken as the model's {ss.unit}",
                      stacklevel=3)
    elif ss.unit and data.velocity_unit != ss.unit:
        raise SymfallError(f"the data's velocity is in {data.velocity_unit}, the model's in "
                           f"{ss.unit}: read the data in the model's unit")
    return [np.asarray(data.v[s], dtype=float) for s in segments()]


def forecast(model, data, steps: int = 1) -> np.ndarray:
    """The fitted model's forecast of the observed velocity [the data's unit] from each origin.

    ``model``: a :class:`~symfall.model.Model` (``symfall.fit``), a fitted
    :class:`~symfall.notebook.SoftLasso`, a model file's path, or a :class:`StateSpace`;
    ``data``: a :class:`~symfall.series.Series` (its trajectories filtered each from its own
    start), an array of velocities one step (dt) apart or a list of them.  Returns an array of
    shape (n, ``steps``), n the samples: row i, column h − 1 is ŷ_{i+h|i}, the velocity h steps
    after sample i given its trajectory up to and including sample i (module docstring: the
    Kalman filter of the recursion φ1, φ2, the drive σ_u² with its memory κ, r, the tracking
    noise σ, around v̄).  A row near a trajectory's end forecasts past it.
    """
    from ..checks import integer

    steps = integer(steps, "steps", 1)
    ss = model if isinstance(model, StateSpace) else model_state_space(model)
    G = ss.horizons(steps)
    trajectories = _trajectories(data, ss)
    gains = ss.gains(max(y.size for y in trajectories))
    rows = [filter_series(ss, y, gains)[0][1:] @ G.T for y in trajectories]
    return np.concatenate(rows) + ss.vbar


def predict(model, data, steps: int = 1) -> np.ndarray:
    """The ``steps``-ahead forecast aligned with the data: element i is ŷ_{i|i−steps}, the
    prediction of sample i made ``steps`` samples before it in its trajectory (NaN for a
    trajectory's first ``steps`` samples); shape (n,), the data's unit (:func:`forecast`)."""
    from ..checks import integer

    steps = integer(steps, "steps", 1)
    ss = model if isinstance(model, StateSpace) else model_state_space(model)
    trajectories = _trajectories(data, ss)
    f, out, start = forecast(ss, trajectories, steps)[:, -1], [], 0
    for y in trajectories:
        out.append(np.concatenate([np.full(min(steps, y.size), np.nan),
                                   f[start:start + max(y.size - steps, 0)]]))
        start += y.size
    return np.concatenate(out)


def forecast_scores(model, data, steps: int = 1) -> dict:
    """RMSE [the data's unit] of the forecast h = 1 … ``steps`` ahead on ``data``, over every
    origin whose target lies in the same trajectory, beside the naive predictors: the model's
    mean v̄ and the last value y_t; ``pairs`` the count per horizon and ``innovation_sd`` the
    model's settled h-step prediction error sd.  Also returns the forecasts (``forecast``)."""
    from ..checks import integer

    steps = integer(steps, "steps", 1)
    ss = model if isinstance(model, StateSpace) else model_state_space(model)
    trajectories = _trajectories(data, ss)
    pred = forecast(ss, trajectories, steps)
    sums = {"model": np.zeros(steps), "mean": np.zeros(steps), "last": np.zeros(steps)}
    pairs, start = np.zeros(steps, dtype=int), 0
    for y in trajectories:
        for h in range(1, min(steps, y.size - 1) + 1):
            target = y[h:]
            sums["model"][h - 1] += np.sum((target - pred[start:start + y.size - h, h - 1]) ** 2)
            sums["mean"][h - 1] += np.sum((target - ss.vbar) ** 2)
            sums["last"][h - 1] += np.sum((target - y[:-h]) ** 2)
            pairs[h - 1] += y.size - h
        start += y.size
    with np.errstate(invalid="ignore", divide="ignore"):
        rmse = {k: np.sqrt(v / pairs) for k, v in sums.items()}
    return {"steps": steps, "pairs": pairs, "rmse": rmse, "forecast": pred,
            "innovation_sd": np.sqrt(ss.error_variance(steps)), "unit": ss.unit,
            "measurement": ss.measurement}
