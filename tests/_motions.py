r"""Motions whose truth is known, read in the three ways users read a falling ball (test helper).

A *motion* is a true velocity v(t) [cm/s] and the true position z(t) [cm] (downward positive,
z(0) = 0) of one falling sphere, sampled at a frame rate ``fps`` (default 50 frames/s) over
``frames`` frames (default 20 000, 400 s).  Each generator simulates its dynamics on a sub-grid
of ``substeps`` steps a frame (default 20, h = 1 ms at 50 fps); the continuous velocity is the
piecewise-linear interpolant of the sub-grid velocity u_j = v(j h), and the positions are its
exact integral (the trapezoid rule on the sub-grid)

    z(t_{j+1}) = z(t_j) + h (u_j + u_{j+1}) / 2,

so that positions and velocities are one motion: the central difference of the noise-free
positions, (z_{n+1} − z_{n−1}) / (2Δt), *is* the mean of v over [t_{n−1}, t_{n+1}] (the
frame-averaged velocity, :func:`frame_average`), to rounding.  It differs from the velocity at
the frame time, v(t_n), by the motion's own curvature within two frames (≈ Δt² v''/6).

Three generators (each takes a seed of a PCG64 ``numpy.random.Generator``):

* :func:`benchmark_motion`: the shipped benchmark's own model (micellar-wake-structure/1,
  :func:`symfall.series.synthetic.generate_benchmark`) run on the sub-grid;
* :func:`two_state_motion`: a stochastic damped oscillator plus a two-state Markov level (quiet
  baseline, bursts of fast motion), with smooth transitions;
* :func:`sphere_motion`: a physical sphere in a wormlike micellar fluid: force balance, a scalar
  Maxwell stress, and a slow micellar structure that ruptures above a critical shear rate.

:func:`observe` reads a motion as users read it, with white tracking noise of σ px on the
positions (pixel 0.0125 cm): the positions (trackpy's ``frame, y``, with ``t``), a velocity
column of the true velocity plus white noise of the same level propagated (σ_v = σ_p /
(√2 Δt)), and the central differences of the noisy positions (Tracker's ``v``, whose noise is
correlated at lag 2 with correlation −½).  The tracking-noise tests' signals (velocities only,
positions by the rectangle rule) are in ``_generators``; this module is the one with positions
and velocities of the same motion.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov
from scipy.signal import lfilter

import _generators
from symfall.series.synthetic import BENCHMARK_SEED, BenchmarkParameters, generate_benchmark

#: Frame rate [frames/s] (the tracking tests' 50 frames/s, time step ``_generators.DT``).
FPS = 1.0 / _generators.DT
#: Frames of a motion (400 s at 50 frames/s).
FRAMES = 20_000
#: Sub-grid steps a frame on which a motion is simulated and integrated (h = 1 ms at 50 fps).
SUBSTEPS = 20
#: Length of one pixel [cm] (the tracking fixtures' scale, _tracking_fixtures.SCALE_CM).
PIXEL_CM = 0.0125
#: The reading options' scale string for :data:`PIXEL_CM`.
SCALE = f"{PIXEL_CM}cm"
#: The three ways a motion is read (:func:`observe`).
READINGS = ("positions", "velocities", "differenced")


@dataclass(frozen=True)
class Motion:
    """One true motion: velocity and position at the frames, the sub-grid velocity, the truth.

    Attributes
    ----------
    name : str
        The generator (``"benchmark"``, ``"two-state"``, ``"sphere"``).
    seed : int
        The seed it was made with (the same seed, the same motion).
    fps : float
        Frame rate [frames/s]; frame n is at t_n = n / fps [s].
    substeps : int
        Sub-grid steps a frame; the sub-grid step is h = 1 / (fps · substeps) [s].
    v_fine : numpy.ndarray
        The velocity at the sub-grid instants j h, j = 0 … (frames − 1) · substeps [cm/s].
    params : dict
        The generator's parameters (units in its parameter class).
    state : numpy.ndarray or None
        The generator's own burst indicator at the frames (1 = fast regime), where it has one.
    events : numpy.ndarray or None
        The generator's switching times [s] (state changes, or the structure's ruptures).
    components : dict
        Named parts of the motion at the frames (``level``, ``oscillation``, ``structure``, …).
    """

    name: str
    seed: int
    fps: float
    substeps: int
    v_fine: np.ndarray
    params: dict
    state: np.ndarray | None = None
    events: np.ndarray | None = None
    components: dict = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """Frame interval Δt = 1 / fps [s]."""
        return 1.0 / self.fps

    @property
    def frames(self) -> int:
        """Number of frames."""
        return (self.v_fine.size - 1) // self.substeps + 1

    @property
    def t(self) -> np.ndarray:
        """Frame times t_n = n Δt [s]."""
        return np.arange(self.frames) * self.dt

    @property
    def v(self) -> np.ndarray:
        """True velocity at the frame times, v(t_n) [cm/s]."""
        return self.v_fine[:: self.substeps]

    @property
    def z(self) -> np.ndarray:
        """True position at the frame times [cm]: the exact integral of the piecewise-linear
        sub-grid velocity from z(0) = 0 (trapezoid rule on the sub-grid, summed frame by frame)."""
        u, m = self.v_fine, self.substeps
        # frame n's increment: h Σ_{j=nM}^{(n+1)M−1} (u_j + u_{j+1})/2
        #                    = h [Σ_{j=nM}^{(n+1)M−1} u_j + (u_{(n+1)M} − u_{nM})/2]
        left = np.add.reduceat(u[:-1], np.arange(0, u.size - 1, m))
        inc = (self.dt / m) * (left + 0.5 * (u[m::m] - u[:-1:m]))
        return np.concatenate([[0.0], np.cumsum(inc)])


def frame_average(motion: Motion) -> np.ndarray:
    """Mean of the piecewise-linear velocity over [t_{n−1}, t_{n+1}] for n = 1 … frames − 2
    [cm/s], from the sub-grid velocity directly (a window sum, not through the positions): what
    the central difference of the noise-free positions must equal."""
    u, m = motion.v_fine, motion.substeps
    window = np.convolve(u, np.ones(2 * m + 1), mode="valid")[:: m]  # Σ over j = (n−1)M … (n+1)M
    ends = u[: -2 * m: m] + u[2 * m:: m]
    return (window - 0.5 * ends) / (2 * m)


def central_difference(z: np.ndarray, dt: float) -> np.ndarray:
    """(z_{n+1} − z_{n−1}) / (2 dt) for n = 1 … len(z) − 2 (the fit's scheme for v')."""
    z = np.asarray(z, dtype=float)
    return (z[2:] - z[:-2]) / (2.0 * dt)


def _sub_grid(frames: int, fps: float, substeps: int) -> tuple[int, float]:
    if not (isinstance(frames, (int, np.integer)) and frames >= 3):
        raise ValueError(f"a motion needs at least 3 frames, got {frames!r}")
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps!r}")
    return (frames - 1) * substeps + 1, 1.0 / (fps * substeps)


# ---------------------------------------------------------------------------------------------
# (a) The benchmark's own model on the sub-grid
# ---------------------------------------------------------------------------------------------
def benchmark_motion(seed: int = BENCHMARK_SEED, frames: int = FRAMES, fps: float = FPS,
                     substeps: int = SUBSTEPS,
                     params: BenchmarkParameters | None = None) -> Motion:
    r"""The shipped benchmark's model (micellar-wake-structure/1) as a motion with positions.

    :func:`symfall.series.synthetic.generate_benchmark` steps a continuous-time model (every
    parameter is in s, cm or cm/s: the wake-structure strain ``s ← s + v h/ℓ``, its Gamma
    breaking threshold, the drag's relaxation ``b`` with τ_v, the damped random oscillation
    y'' + 2ζΩy' + Ω²y = qξ with q ∝ √h, its log-normal amplitude) one time step at a time.  Run
    here with the time step h = Δt / ``substeps`` (``fps · substeps`` frames/s, the burn-in
    kept at the same 10 s) and its tracking noise off, it gives the same model's velocity on
    the sub-grid; the frames are every ``substeps``-th sub-grid sample and the positions its
    integral (module docstring).  The series is a finer discretisation of the shipped
    benchmark's model, not its 50 frames/s numbers: with h = 1 ms the drag's relaxation
    (b += (h/τ_v)(φ − b)) and the oscillator are much closer to the continuous model than at
    h = 20 ms.  Bursts: the structure re-forms after the sphere has travelled s_h ℓ = 7 cm at
    about U_fast (≈ 1 s, 50 frames; 1.03 s measured over 60 000 frames), and breaks after ℓθ,
    θ ~ Gamma(κ, 1/κ), from the previous break: 70 cm a cycle on average (≈ 32 s), a share of
    ≈ 3 % of the time.  Its velocity is not differentiable (the oscillation's log-amplitude is
    an Ornstein–Uhlenbeck process), so the central difference of its positions and its
    velocity at the frame times differ by ≈ 0.023 cm/s rms: as much as 0.05 px of tracking
    noise (the two other generators: ≈ 0.005 cm/s).

    Parameters
    ----------
    seed : int
        Seed of the model's generator (``numpy.random.default_rng``, PCG64).
    frames, fps, substeps : int, float, int
        Frames returned, frame rate [frames/s], sub-grid steps a frame.
    params : BenchmarkParameters, optional
        The model's parameters at the frame rate (default: the shipped ones); ``fps``,
        ``burn_in`` and ``sigma_m`` are replaced (``fps · substeps``, ``burn_in · substeps``
        and 0: the tracking noise is :func:`observe`'s).

    Returns
    -------
    Motion
        ``name="benchmark"``; no ``state`` (the model's internals are not exposed).
    """
    n, _ = _sub_grid(frames, fps, substeps)
    base = BenchmarkParameters() if params is None else params
    fine = replace(base, fps=fps * substeps, burn_in=base.burn_in * substeps, sigma_m=0.0)
    series = generate_benchmark(samples=n, seed=seed, params=fine)
    return Motion("benchmark", int(seed), float(fps), int(substeps),
                  np.asarray(series.v, dtype=float), {**fine.to_dict(), "frame_fps": fps})


def benchmark_expected_bursts(params: BenchmarkParameters | None = None) -> dict:
    """The benchmark's bursts from its parameters: ``burst_cm`` = s_h ℓ [cm], the distance the
    structure takes to re-form; ``burst_s`` ≈ s_h ℓ / U_fast [s], that distance at the fast
    speed; ``cycle_cm`` = ℓ E θ = ℓ [cm], the distance between breaks, and ``cycle_cm_sd`` =
    ℓ / √κ its sd; ``quiet_s`` ≈ (1 − s_h) ℓ / U_slow [s]; ``share`` = burst / (burst + quiet);
    ``threshold`` [cm/s] midway between U_slow and U_fast; ``relaxation_s`` τ_v [s]."""
    P = BenchmarkParameters() if params is None else params
    burst = P.s_h * P.build_length / P.U_fast
    quiet = (1.0 - P.s_h) * P.build_length / P.U_slow
    return {"burst_s": burst, "quiet_s": quiet, "share": burst / (burst + quiet),
            "burst_cm": P.s_h * P.build_length,
            "cycle_cm": P.build_length, "cycle_cm_sd": P.build_length / math.sqrt(P.kappa),
            "threshold": 0.5 * (P.U_slow + P.U_fast), "relaxation_s": P.tau_v,
            "U_fast": P.U_fast}


# ---------------------------------------------------------------------------------------------
# (b) A damped random oscillation on a two-state Markov level
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TwoStateParameters:
    r"""Parameters of :func:`two_state_motion` (units in each line).

    Attributes
    ----------
    U_quiet : level of the quiet baseline [cm/s].
    U_burst : level during a burst of fast motion [cm/s].
    burst_share : stationary share of time in the burst state, π₁ = a / (a + b) [1].
    burst_mean : mean burst duration 1/b [s] (50 frames at 50 fps).
    tau_s : time constant of each of the two first-order stages that smooth a switch [s].
    f0 : natural frequency Ω / 2π of the random oscillation [Hz].
    zeta : its damping ratio ζ [1].
    sigma_x : its stationary standard deviation [cm/s].
    burn_in : time simulated and dropped before the first frame [s].
    """

    U_quiet: float = 2.0
    U_burst: float = 6.5
    burst_share: float = 0.03
    burst_mean: float = 1.0
    tau_s: float = 0.05
    f0: float = 1.5
    zeta: float = 0.12
    sigma_x: float = 0.45
    burn_in: float = 30.0

    @property
    def rates(self) -> tuple[float, float]:
        """(a, b): the rates [1/s] quiet → burst and burst → quiet of the Markov chain."""
        b = 1.0 / self.burst_mean
        return b * self.burst_share / (1.0 - self.burst_share), b

    @property
    def omega(self) -> float:
        """Ω = 2π f0 [rad/s]."""
        return 2.0 * math.pi * self.f0

    def oscillation_acf(self, lag_s) -> np.ndarray:
        """Autocorrelation of the oscillation x at lags [s]:
        e^{−ζΩ|t|} (cos ω_d t + ζΩ/ω_d sin ω_d |t|), ω_d = Ω√(1 − ζ²)."""
        t = np.abs(np.asarray(lag_s, dtype=float))
        a, wd = self.zeta * self.omega, self.omega * math.sqrt(1.0 - self.zeta**2)
        return np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))

    def to_dict(self) -> dict:
        return asdict(self)


def _oscillator(params: TwoStateParameters, n: int, h: float, rng) -> np.ndarray:
    """x on the sub-grid: the exact discretisation X_{j+1} = A X_j + w_j (w ~ N(0, Q), Van
    Loan) of x'' + 2ζΩx' + Ω²x = q ξ(t), q = σ_x √(4ζΩ³), as two rational filters."""
    w0, z = params.omega, params.zeta
    F = np.array([[0.0, 1.0], [-w0 * w0, -2.0 * z * w0]])
    q2 = params.sigma_x**2 * 4.0 * z * w0**3
    big = expm(np.block([[-F, np.diag([0.0, q2])], [np.zeros((2, 2)), F.T]]) * h)
    A = big[2:, 2:].T
    Q = A @ big[:2, 2:]
    L = np.linalg.cholesky(0.5 * (Q + Q.T))
    e = rng.standard_normal((2, n))
    w1, w2 = L @ e
    den = [1.0, -np.trace(A), np.linalg.det(A)]
    return (lfilter([0.0, 1.0, -A[1, 1]], den, w1) + lfilter([0.0, 0.0, A[0, 1]], den, w2))


def _markov_path(params: TwoStateParameters, total: float, rng) -> tuple[int, np.ndarray]:
    """(initial state, switching times in [0, total]) of the two-state chain, started from its
    stationary law."""
    a, b = params.rates
    state0 = int(rng.random() < params.burst_share)
    times, t, s = [], 0.0, state0
    while True:
        t += rng.exponential(1.0 / (b if s else a))
        if t >= total:
            return state0, np.asarray(times)
        times.append(t)
        s = 1 - s


def two_state_motion(seed: int = 0, frames: int = FRAMES, fps: float = FPS,
                     substeps: int = SUBSTEPS,
                     params: TwoStateParameters | None = None) -> Motion:
    r"""A damped random oscillation on a two-state Markov level (a motion symfall never saw).

    v(t) = U_quiet + (U_burst − U_quiet) g(t) + x(t)      [cm/s], where

    * S(t) ∈ {0, 1} is a continuous-time Markov chain, quiet → burst at rate a, burst → quiet at
      rate b = 1 / burst_mean (bursts last 1 s = 50 frames on average, exponentially
      distributed), a = b π₁ / (1 − π₁) so that the bursts hold the share π₁ = 3 % of the time
      (mean quiet stretch (1 − π₁)/(π₁ b) ≈ 32 s);
    * g smooths the switches through two first-order stages, τ_s g₁' = S − g₁, τ_s g' = g₁ − g
      (τ_s = 0.05 s: a critically damped, once-differentiable transition of ≈ 0.2 s);
    * x is an underdamped stochastic oscillator, x'' + 2ζΩ x' + Ω² x = q ξ(t), ξ white,
      Ω = 2π · 1.5 Hz, ζ = 0.12, q = σ_x √(4ζΩ³) so that sd(x) = σ_x = 0.45 cm/s: the
      continuous-time counterpart of an AR(2) with complex roots.

    Simulated on the sub-grid h = Δt / substeps: x exactly (its Gaussian transition over h),
    S at the sub-grid instants (switches rounded to h), g by the stages' exact step for an
    input held over h; ``burn_in`` seconds are dropped.  v is once differentiable, so the
    central difference of the positions and v(t_n) differ only by ≈ Δt² v''/6.

    Parameters
    ----------
    seed : int
        Seed of the PCG64 generator (the chain, then the oscillator's noise).
    frames, fps, substeps : int, float, int
        Frames returned, frame rate [frames/s], sub-grid steps a frame.
    params : TwoStateParameters, optional
        The parameters (default: the ones above).

    Returns
    -------
    Motion
        ``name="two-state"``; ``state`` S at the frames; ``events`` the switching times [s]
        (the state at t = 0 is ``params["state0"]``); ``components`` ``level`` and
        ``oscillation`` at the frames [cm/s].
    """
    P = TwoStateParameters() if params is None else params
    n, h = _sub_grid(frames, fps, substeps)
    burn = int(round(P.burn_in / h))
    rng = np.random.Generator(np.random.PCG64(seed))
    state0, switches = _markov_path(P, (n + burn - 1) * h, rng)
    x = _oscillator(P, n + burn, h, rng)[burn:]
    count = np.searchsorted(switches, np.arange(n + burn) * h, side="right")
    S = ((state0 + count) % 2).astype(float)
    alpha = math.exp(-h / P.tau_s)
    g1 = lfilter([0.0, 1.0 - alpha], [1.0, -alpha], S, zi=[alpha * S[0]])[0]
    g = lfilter([0.0, 1.0 - alpha], [1.0, -alpha], g1, zi=[alpha * S[0]])[0][burn:]
    level = P.U_quiet + (P.U_burst - P.U_quiet) * g
    t_switch = switches - burn * h
    first = int(S[burn])
    return Motion("two-state", int(seed), float(fps), int(substeps), level + x,
                  {**P.to_dict(), "state0": first}, state=S[burn::substeps].astype(np.int8),
                  events=t_switch[t_switch >= 0.0],
                  components={"level": level[::substeps], "oscillation": x[::substeps]})


# ---------------------------------------------------------------------------------------------
# (c) A sphere in a wormlike micellar fluid
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SphereParameters:
    r"""Parameters of :func:`sphere_motion` (CGS units: cm, g, s; P = g cm⁻¹ s⁻¹).

    Attributes
    ----------
    diameter : sphere diameter d = 2a [cm] (1.6 cm: a baseline shear rate v_b/d = 1.25 s⁻¹).
    rho_s, rho_f : densities of the sphere (steel) and the fluid [g/cm³].
    g : gravitational acceleration [cm/s²].
    eta_v : viscosity of the fast (solvent and short-micelle) modes, purely viscous [P].
    eta_e : viscosity of the micellar (Maxwell) mode with the structure formed [P].
    tau : relaxation time of the micellar stress [s].
    r_broken : share of the micellar viscosity left with the structure broken [1].
    T_b : build-up time of the structure [s].
    lam_h : structure at which the near-sphere network percolates (drag re-forms) [1].
    w_lam : width of that percolation step [1].
    gdot_c : critical shear rate of the formed structure [1/s].
    delta : width of the rupture's activation, in shear rate [1/s].
    nu0 : rupture rate of a structure loaded at exactly the critical shear rate [1/s].
    q_sigma : intensity of the micellar stress's Brownian fluctuation [dyn cm⁻² s^½].
    burn_in : time simulated and dropped before the first frame [s].
    """

    diameter: float = 1.6
    rho_s: float = 7.8
    rho_f: float = 1.0
    g: float = 981.0
    eta_v: float = 4.4
    eta_e: float = 470.0
    tau: float = 2.0
    r_broken: float = 0.28
    T_b: float = 19.0
    lam_h: float = 0.05
    w_lam: float = 0.003
    gdot_c: float = 1.0
    delta: float = 0.05
    nu0: float = 0.1
    q_sigma: float = 7.6
    burn_in: float = 60.0

    # --- derived quantities -------------------------------------------------------------------
    def forces(self) -> dict:
        """The force balance's constants: ``weight`` F_g = (ρ_s − ρ_f) V g [dyn], ``mass``
        m* = (ρ_s + ρ_f/2) V [g] (with the added mass), ``area`` A = 3π d² [cm²] (drag =
        A σ), ``c_v`` = 3π d η_v [g/s]."""
        d = self.diameter
        vol = math.pi / 6.0 * d**3
        return {"weight": (self.rho_s - self.rho_f) * vol * self.g,
                "mass": (self.rho_s + 0.5 * self.rho_f) * vol, "area": 3.0 * math.pi * d * d,
                "c_v": 3.0 * math.pi * d * self.eta_v}

    def viscosity(self, P: float) -> float:
        """η(λ) = η_e (r + (1 − r) P(λ)) [P], the micellar viscosity at percolation P."""
        return self.eta_e * (self.r_broken + (1.0 - self.r_broken) * P)

    def terminal(self, P: float = 1.0) -> dict:
        """Terminal fall at percolation P (1: formed, 0: broken): ``v`` [cm/s], ``shear_rate``
        v/d [1/s], ``stress`` σ = η(λ) v/d [dyn/cm²]; and the linearised dynamics of (v, σ):
        ``F`` (2×2 [1/s, …]), ``f0`` [Hz], ``zeta`` [1], ``v_sd`` [cm/s] (the stationary sd of v
        under the stress noise, by the Lyapunov equation F Σ + Σ Fᵀ + diag(0, q_σ²) = 0), and
        ``Sigma``, the stationary covariance of (v, σ)."""
        f = self.forces()
        eta = self.viscosity(P)
        v = f["weight"] / (f["c_v"] + 3.0 * math.pi * self.diameter * eta)
        F = np.array([[-f["c_v"] / f["mass"], -f["area"] / f["mass"]],
                      [eta / (self.tau * self.diameter), -1.0 / self.tau]])
        root = np.linalg.eigvals(F)[0]
        S = solve_continuous_lyapunov(F, -np.diag([0.0, self.q_sigma**2]))
        return {"v": v, "shear_rate": v / self.diameter, "stress": eta * v / self.diameter,
                "F": F, "f0": abs(root) / (2.0 * math.pi), "zeta": -root.real / abs(root),
                "v_sd": math.sqrt(S[0, 0]), "Sigma": S}

    def velocity_acf(self, lag_s, P: float = 1.0) -> np.ndarray:
        """Autocovariance of v [cm²/s²] of the linearised fall at percolation P, at lags [s]:
        (e^{F|t|} Σ)₀₀."""
        lin = self.terminal(P)
        lags = np.abs(np.atleast_1d(np.asarray(lag_s, dtype=float)))
        return np.array([(expm(lin["F"] * t) @ lin["Sigma"])[0, 0] for t in lags])

    def to_dict(self) -> dict:
        return asdict(self)


def _sphere_steps(P: SphereParameters, n: int, h: float, start: tuple, xi, rng):
    """Euler–Maruyama steps of (v, σ) and the exact build-up of λ over ``n`` sub-grid steps of
    ``h`` s from ``start`` = (v, σ, λ); ``xi`` the stress noise's standard normals (None: none),
    ``rng`` the rupture clock's source (None: no ruptures).  Returns v, σ, λ, Γ_s at the steps
    (lists) and the indices of the ruptures."""
    f = P.forces()
    Fg, m, A, cv = f["weight"], f["mass"], f["area"], f["c_v"]
    d, tau, eta_e, r = P.diameter, P.tau, P.eta_e, P.r_broken
    lam_h, w_lam, gc, dl, nu_h = P.lam_h, P.w_lam, P.gdot_c, P.delta, P.nu0 * h
    keep = math.exp(-h / P.T_b)
    dW = [0.0] * n if xi is None else (P.q_sigma * math.sqrt(h) * np.asarray(xi)).tolist()
    exp = math.exp
    v, sig, lam = start
    clock, E = 0.0, (rng.exponential() if rng is not None else math.inf)
    vs, ss, ls, gs, ruptures = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n, []
    for j in range(n):
        vs[j], ss[j], ls[j] = v, sig, lam
        gs[j] = load = lam * sig / eta_e
        clock += nu_h * exp((load - gc) / dl)
        if clock >= E:                       # the structure ruptures
            lam, clock, E = 0.0, 0.0, rng.exponential()
            ruptures.append(j)
        perc = 1.0 / (1.0 + exp(-(lam - lam_h) / w_lam))
        eta = eta_e * (r + (1.0 - r) * perc)
        v, sig = (v + h * (Fg - cv * v - A * sig) / m,
                  sig + h * (eta * v / d - sig) / tau + dW[j])
        lam = 1.0 - (1.0 - lam) * keep
    return vs, ss, ls, gs, ruptures


def sphere_motion(seed: int = 0, frames: int = FRAMES, fps: float = FPS,
                  substeps: int = SUBSTEPS, params: SphereParameters | None = None) -> Motion:
    r"""A steel sphere falling through a wormlike micellar fluid (after Kumar et al., Soft
    Matter 8, 4310 (2012), and Jayaraman & Belmonte, Phys. Rev. E 67, 065301 (2003)).

    Unknowns: the sphere's velocity v [cm/s] (downward), the micellar drag stress σ
    [dyn/cm²] (the shear component of an upper-convected Maxwell stress, reduced to one scalar),
    and the micellar structure λ ∈ [0, 1] near the sphere (1: formed):

        m* dv/dt = F_g − 3π d η_v v − 3π d² σ                              (force balance)
        dσ = (η(λ) v/d − σ)/τ dt + q_σ dW                     (Maxwell stress, Brownian part)
        dλ/dt = (1 − λ)/T_b;  λ → 0 at a rupture                             (structure)
        η(λ) = η_e [r + (1 − r) P(λ)],  P(λ) = 1 / (1 + e^{−(λ − λ_h)/w_λ})
        rupture rate ν = ν₀ exp((Γ_s − γ̇_c)/δ),  Γ_s = λ σ / η_e   [1/s]

    with F_g = (ρ_s − ρ_f)(π/6)d³ g the buoyant weight, m* = (ρ_s + ρ_f/2)(π/6)d³ the mass
    with the added mass, 3π d η_v v the drag of the fast viscous modes and 3π d² σ the micellar
    drag (3π d² η γ̇ = 3π d η v, Stokes' law, for a Newtonian σ = η v/d).  Γ_s is the shear rate
    the structure carries: v/d in a steady fall with the structure formed, ≈ 0 right after a
    rupture even at high speed.  The structure builds up whatever the flow, on T_b, while it
    carries a shear rate below the critical one; above γ̇_c its rupture (a Bell-type activated
    scission of the loaded micellar network) becomes likely within 1/ν₀ (within δ of γ̇_c the
    rate grows e-fold).  A rupture drops the micellar viscosity to r η_e: the sphere suddenly
    accelerates (with an overshoot: the Maxwell stress and the sphere's inertia ring); the
    structure then rebuilds, and when it percolates again (λ = λ_h, after T_b ln 1/(1 − λ_h) ≈
    0.97 s) the drag re-forms within ≈ 0.25 s: a sudden deceleration (with an undershoot), back
    to the quiet baseline, until the structure is mature enough to carry more than γ̇_c again.
    The stress's Brownian fluctuation (q_σ) drives a damped random oscillation of the fall
    (2.26 Hz, ζ = 0.15, sd 0.25 cm/s on the baseline, 0.256 cm/s in the simulation's scheme:
    the inertial-elastic ringing of a heavy sphere in a Maxwell fluid); the thermal force on
    the sphere itself, √(2 k_B T 3π d η_v) ≈ 2·10⁻⁶ dyn s^½, would move it by √(k_B T/m*) ≈
    5·10⁻⁸ cm/s and is left out.

    Defaults (:class:`SphereParameters`): d = 1.6 cm steel (7.8 g/cm³) in a fluid of 1.0
    g/cm³, η_v = 4.4 P, η_e = 470 P, τ = 2 s (G = η_e/τ = 23.5 Pa), r = 0.28, T_b = 19 s,
    λ_h = 0.05, w_λ = 0.003, γ̇_c = 1 s⁻¹, δ = 0.05 s⁻¹, ν₀ = 0.1 s⁻¹, q_σ = 7.6 dyn cm⁻² s^½.
    Then the baseline is v_b = 2.0 cm/s (v_b/d = 1.25 s⁻¹ > γ̇_c), the broken-structure fall
    7.0 cm/s; the structure broken for 0.97 s every ≈ 33 s (3.0 % of the time; the velocity
    above the midpoint 4.5 cm/s for ≈ 0.84 s of it, 2.6 %; :func:`sphere_expected_bursts`).
    The critical size: v_b/d ∝ d (Stokes: v_b/d = 0.78 s⁻¹ per cm of diameter here).  A mature
    structure ruptures at the rate ν₀ e^{(v_b/d − γ̇_c)/δ}: above γ̇_c within ≈ 1/ν₀ of
    maturing, every cycle; a few δ below it rarely (v_b/d = 0.86 s⁻¹, d = 1.1 cm: once in
    ≈ 170 s); below ≈ 0.8 s⁻¹ (d ≤ 1.0 cm) less than once in 400 s, and at d = 0.64 cm
    (v_b/d = 0.5 s⁻¹) once in ~2·10⁵ s: the sphere falls steadily with the random oscillation
    only.  The oscillations set in above v/d ≈ 1 s⁻¹, with
    an activated edge a few δ wide.

    Simulated on the sub-grid h = Δt / substeps by Euler–Maruyama for (v, σ) (the linearised
    dynamics' rates are ≲ 15 s⁻¹ at d = 1.6 cm, ≲ 35 s⁻¹ at 0.64 cm, so h = 1 ms resolves them;
    the scheme's stationary variance of v exceeds the SDE's by O(h): 5 % at 1.6 cm, 5.6 % at
    0.64 cm; the motion is the scheme's), λ's exact build-up
    between ruptures, and the ruptures by the integrated-rate clock (a rupture when ∫ν dt
    exceeds an Exp(1) draw); ``burn_in`` seconds from the formed steady fall are dropped.

    Parameters
    ----------
    seed : int
        Seed of the PCG64 generator (the stress noise, then the rupture clock).
    frames, fps, substeps : int, float, int
        Frames returned, frame rate [frames/s], sub-grid steps a frame.
    params : SphereParameters, optional
        The parameters (default: the ones above).

    Returns
    -------
    Motion
        ``name="sphere"``; ``state`` 1 where the structure is broken (P(λ) < ½) at the
        frames; ``events`` the rupture times [s]; ``components`` ``structure`` λ [1],
        ``stress`` σ [dyn/cm²] and ``load`` Γ_s [1/s] at the frames.
    """
    P = SphereParameters() if params is None else params
    n, h = _sub_grid(frames, fps, substeps)
    burn = int(round(P.burn_in / h))
    rng = np.random.Generator(np.random.PCG64(seed))
    formed = P.terminal(1.0)
    xi = rng.standard_normal(n + burn)
    vs, ss, ls, gs, ruptures = _sphere_steps(P, n + burn, h, (formed["v"], formed["stress"], 1.0),
                                             xi, rng)
    v, lam = np.asarray(vs[burn:]), np.asarray(ls[burn:])
    perc = 1.0 / (1.0 + np.exp(-(lam - P.lam_h) / P.w_lam))
    events = (np.asarray(ruptures, dtype=float) - burn) * h
    return Motion("sphere", int(seed), float(fps), int(substeps), v, P.to_dict(),
                  state=(perc[::substeps] < 0.5).astype(np.int8), events=events[events >= 0.0],
                  components={"structure": lam[::substeps],
                              "stress": np.asarray(ss[burn:])[::substeps],
                              "load": np.asarray(gs[burn:])[::substeps]})


def sphere_expected_bursts(params: SphereParameters | None = None, fps: float = FPS,
                           substeps: int = SUBSTEPS, horizon: float = 150.0) -> dict:
    """The sphere's bursts from its noise-free skeleton: the same equations without the stress
    noise, from a rupture (λ = 0) in the formed steady fall, over ``horizon`` s.

    Returns ``burst_s`` = T_b ln 1/(1 − λ_h) (broken until the structure percolates again) [s];
    ``fast_s``, the time the skeleton's velocity stays above ``threshold`` (midway between the
    formed and the broken terminal velocities) [s]; and the law of the time from one rupture
    to the next, with survival S(t) = exp(−∫₀ᵗ ν dt) on the skeleton's load Γ_s(t):
    ``cycle_s`` = ∫ S dt and ``cycle_sd`` [s]; ``share`` = burst_s / cycle_s.
    """
    P = SphereParameters() if params is None else params
    h = 1.0 / (fps * substeps)
    n = int(round(horizon / h))
    formed, broken = P.terminal(1.0), P.terminal(0.0)
    vs, _, _, gs, _ = _sphere_steps(P, n, h, (formed["v"], formed["stress"], 0.0), None, None)
    rate = P.nu0 * np.exp((np.asarray(gs) - P.gdot_c) / P.delta)
    survival = np.exp(-np.cumsum(rate) * h)
    t = np.arange(n) * h
    mean = float(np.sum(survival) * h)
    second = float(np.sum(2.0 * t * survival) * h)
    threshold = 0.5 * (formed["v"] + broken["v"])
    above = np.asarray(vs) > threshold
    burst = P.T_b * math.log(1.0 / (1.0 - P.lam_h))
    return {"burst_s": burst, "fast_s": float(np.sum(above[: int(5 * burst / h)]) * h),
            "cycle_s": mean, "cycle_sd": math.sqrt(max(second - mean * mean, 0.0)),
            "share": burst / mean, "threshold": threshold, "survival_end": float(survival[-1])}


#: The generators by name.
GENERATORS = {"benchmark": benchmark_motion, "two-state": two_state_motion,
              "sphere": sphere_motion}


# ---------------------------------------------------------------------------------------------
# Bursts as a user sees them: runs of the velocity above a threshold
# ---------------------------------------------------------------------------------------------
def runs_above(v, threshold: float) -> np.ndarray:
    """(start, length) [frames] of the runs of ``v > threshold`` that begin and end inside the
    series (a run cut by either end is left out), shape (k, 2)."""
    above = np.concatenate([[False], np.asarray(v) > threshold, [False]]).astype(np.int8)
    edges = np.diff(above)
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    inside = (starts > 0) & (stops < len(v))
    return np.column_stack([starts[inside], (stops - starts)[inside]])


# ---------------------------------------------------------------------------------------------
# Reading a motion as users read it
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Readings:
    r"""One motion read three ways with one tracking-noise draw (:func:`observe`).

    Attributes
    ----------
    motion : Motion
        What was read.
    noise_px : float
        Tracking noise σ on the positions [px]; σ_p = noise_px · pixel_cm [cm].
    pixel_cm : float
        Length of one pixel [cm].
    seed : int
        Seed of the noise (PCG64): the same seed, the same standard normal draws, whatever the
        level (readings at 0.05 and 0.1 px of one seed share their noise, scaled).
    positions : pandas.DataFrame
        ``frame`` (0 … frames − 1), ``t`` [s] and ``y`` [px], image y pointing down (trackpy's):
        the true position z / pixel_cm plus white noise of σ px.  Read by frame with ``fps``
        (:meth:`options`, trackpy's way) or by ``t`` without it (Tracker's).
    velocities : pandas.DataFrame
        ``t`` [s] and ``v_cm_s`` [cm/s]: the true velocity v(t_n) plus white noise of
        σ_v = σ_p / (√2 Δt) [cm/s] (the level the central difference gives the position noise).
    differenced : pandas.DataFrame
        ``t`` [s] at frames 1 … frames − 2 and ``v_cm_s`` [cm/s]: the central differences
        (y_{n+1} − y_{n−1}) · pixel_cm / (2Δt) of the noisy positions (Tracker's ``v``); its
        noise has sd σ_v, no correlation at lag 1 and −½ at lag 2.
    position_noise : numpy.ndarray
        The noise added to the positions [cm], per frame.
    velocity_noise : numpy.ndarray
        The noise added to the velocities [cm/s], per frame.
    """

    motion: Motion
    noise_px: float
    pixel_cm: float
    seed: int
    positions: object
    velocities: object
    differenced: object
    position_noise: np.ndarray
    velocity_noise: np.ndarray

    @property
    def sigma_position(self) -> float:
        """σ_p [cm], the positions' noise."""
        return self.noise_px * self.pixel_cm

    @property
    def sigma_velocity(self) -> float:
        """σ_v = σ_p / (√2 Δt) [cm/s], the white velocity noise and the differenced noise's sd."""
        return self.sigma_position / (math.sqrt(2.0) * self.motion.dt)

    @property
    def differenced_noise(self) -> np.ndarray:
        """The differenced reading's noise [cm/s] at frames 1 … frames − 2."""
        return central_difference(self.position_noise, self.motion.dt)

    def frame(self, reading: str):
        """The DataFrame of one reading (``"positions"``, ``"velocities"``, ``"differenced"``)."""
        if reading not in READINGS:
            raise ValueError(f"unknown reading {reading!r}; choose one of {', '.join(READINGS)}")
        return getattr(self, reading)

    def options(self, reading: str) -> dict:
        """The reading options of ``symfall.fit`` and ``symfall.read_series`` for a reading."""
        self.frame(reading)
        if reading == "positions":
            return {"time_col": "frame", "position_col": "y", "fps": self.motion.fps,
                    "scale": f"{self.pixel_cm!r}cm"}
        return {"time_col": "t", "velocity_col": "v_cm_s"}

    def true_noise(self, reading: str) -> tuple[float, str]:
        """(σ, unit) as symfall's tracking-noise model reports it for a reading: on the
        positions in cm; on a velocity column in cm/s (for the differenced reading the sd of
        its lag-2-correlated noise)."""
        self.frame(reading)
        return ((self.sigma_position, "cm") if reading == "positions"
                else (self.sigma_velocity, "cm/s"))

    def fit(self, reading: str, **fit_options):
        """``symfall.fit`` of one reading (a :class:`symfall.Model`); ``fit_options`` are the
        fit's (``replicates``, ``tracking_noise``, …)."""
        import symfall

        return symfall.fit(self.frame(reading), **self.options(reading), **fit_options)

    def write(self, folder) -> dict:
        """Write the three readings as CSV files in ``folder``; returns reading → path, each
        readable by ``symfall.read_series(path, **self.options(reading))``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = {}
        for reading in READINGS:
            path = folder / f"{self.motion.name}-{reading}-{self.noise_px:g}px.csv"
            self.frame(reading).to_csv(path, index=False)
            out[reading] = path
        return out


def observe(motion: Motion, noise_px: float, seed: int, *,
            pixel_cm: float = PIXEL_CM) -> Readings:
    """Read ``motion`` as users read it, with white tracking noise of ``noise_px`` px.

    Parameters
    ----------
    motion : Motion
        The true motion.
    noise_px : float
        σ of the white noise on the positions [px] (0.05 and 0.1 px are realistic at 0.0125
        cm/px; 0 reads the motion exactly).
    seed : int
        Seed of the PCG64 generator: the positions' standard normals are drawn first, the
        velocity column's second.
    pixel_cm : float
        Length of one pixel [cm].

    Returns
    -------
    Readings
        The positions, the velocity column with white noise, the differenced positions.
    """
    import pandas as pd

    if not (math.isfinite(noise_px) and noise_px >= 0):
        raise ValueError(f"noise_px must be finite and >= 0, got {noise_px!r}")
    rng = np.random.Generator(np.random.PCG64(seed))
    e_pos, e_vel = rng.standard_normal(motion.frames), rng.standard_normal(motion.frames)
    sp = noise_px * pixel_cm
    sv = sp / (math.sqrt(2.0) * motion.dt)
    y = motion.z / pixel_cm + noise_px * e_pos
    v = motion.v + sv * e_vel
    positions = pd.DataFrame({"frame": np.arange(motion.frames), "t": motion.t, "y": y})
    velocities = pd.DataFrame({"t": motion.t, "v_cm_s": v})
    differenced = pd.DataFrame({"t": motion.t[1:-1],
                                "v_cm_s": (y[2:] - y[:-2]) * (pixel_cm / (2.0 * motion.dt))})
    return Readings(motion, float(noise_px), float(pixel_cm), int(seed), positions, velocities,
                    differenced, sp * e_pos, sv * e_vel)
