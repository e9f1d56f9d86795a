"""The test motions (tests/_motions.py): seeded, positions and velocities one motion, the tracking
noise at its stated level and correlation, readings symfall reads as they are, and each
generator's signature (bursts at their share and duration; the sphere oscillating only above its
critical shear rate).

Monte Carlo tolerances are 3 standard errors, each derived from the law of what is measured
(Bartlett's formula for sample variances and autocorrelations, the renewal laws of the bursts);
float tolerances from the rounding of the sums involved.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

import _motions as M
from symfall.series.frames import series_for_fit
from symfall.series.reading import read_series

EPS = np.finfo(float).eps
Z = 3.0  # standard errors of every Monte Carlo tolerance


@pytest.fixture(scope="module")
def motions() -> dict:
    """One default-size motion (20 000 frames at 50 fps) of each generator."""
    return {name: gen(seed=11) for name, gen in M.GENERATORS.items()}


# ---------------------------------------------------------------------------------------------
# Statistics helpers
# ---------------------------------------------------------------------------------------------
def _acf(x: np.ndarray, k: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-k], x[k:]) / np.dot(x, x))


def _bartlett_var(rho: dict, k: int, n: int) -> float:
    """Bartlett's variance of the lag-k sample autocorrelation of a Gaussian process whose
    autocorrelations are ``rho`` (lag → ρ, lag 0 and the positive lags; zero elsewhere):
    (1/n) Σ_j [ρ(j+k)² + ρ(j−k)ρ(j+k) + 2ρ(k)²ρ(j)² − 4ρ(k)ρ(j)ρ(j+k)]."""
    def r(j: int) -> float:
        return rho.get(abs(j), 0.0)

    span = max(rho) + k
    return sum(r(j + k) ** 2 + r(j - k) * r(j + k) + 2 * r(k) ** 2 * r(j) ** 2
               - 4 * r(k) * r(j) * r(j + k) for j in range(-span, span + 1)) / n


def _variance_se(acov: np.ndarray, n: int) -> float:
    """Standard error of mean(x²) of a zero-mean Gaussian series of autocovariances ``acov``
    (lags 0, 1, …): √((2/n) Σ_k γ(k)²)."""
    return math.sqrt(2.0 / n * (acov[0] ** 2 + 2.0 * np.sum(acov[1:] ** 2)))


def _difference_acov(acov_fine, substeps: int, lags: int) -> np.ndarray:
    """Autocovariances (frame lags 0 … ``lags``) of d_n = (z_{n+1} − z_{n−1})/(2Δt) − v(t_n), a
    linear filter of the sub-grid velocity (trapezoid weights over 2M + 1 sub-grid samples
    minus the centre), from the velocity's autocovariance at sub-grid lags ``acov_fine(j)``."""
    m = substeps
    c = np.full(2 * m + 1, 1.0 / (2 * m))
    c[0] = c[-1] = 1.0 / (4 * m)
    c[m] -= 1.0
    C = np.correlate(c, c, mode="full")  # sub-grid lags −2M … 2M
    offsets = np.arange(-2 * m, 2 * m + 1)
    return np.array([np.dot(C, acov_fine(np.abs(k * m + offsets))) for k in range(lags + 1)])


def _check_difference_variance(d: np.ndarray, acov: np.ndarray) -> tuple[float, float, float]:
    got, want, se = float(np.mean(d * d)), float(acov[0]), _variance_se(acov, d.size)
    assert abs(got - want) <= Z * se, (got, want, se)
    return got, want, se


# ---------------------------------------------------------------------------------------------
# Seeds
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(M.GENERATORS))
def test_the_same_seed_gives_the_same_motion_and_another_seed_another(name):
    gen = M.GENERATORS[name]
    a, b, c = gen(seed=5, frames=3000), gen(seed=5, frames=3000), gen(seed=6, frames=3000)
    assert a.frames == 3000 and a.v_fine.size == 2999 * M.SUBSTEPS + 1 and a.fps == M.FPS
    assert np.array_equal(a.v_fine, b.v_fine) and np.array_equal(a.z, b.z)
    for key in ("state", "events"):
        if getattr(a, key) is not None:
            assert np.array_equal(getattr(a, key), getattr(b, key))
    assert not np.allclose(a.v, c.v)


def test_the_same_noise_seed_gives_the_same_draws_at_every_level(motions):
    m = motions["two-state"]
    low, high, again = M.observe(m, 0.05, 3), M.observe(m, 0.1, 3), M.observe(m, 0.1, 3)
    assert np.array_equal(high.positions.y, again.positions.y)
    assert np.array_equal(high.velocities.v_cm_s, again.velocities.v_cm_s)
    np.testing.assert_allclose(2.0 * low.position_noise, high.position_noise, rtol=4 * EPS)
    np.testing.assert_allclose(2.0 * low.velocity_noise, high.velocity_noise, rtol=4 * EPS)
    assert not np.allclose(M.observe(m, 0.1, 4).position_noise, high.position_noise)


# ---------------------------------------------------------------------------------------------
# Positions and velocities are one motion
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(M.GENERATORS))
def test_the_central_difference_of_the_positions_is_the_frame_averaged_velocity(motions, name):
    """(z_{n+1} − z_{n−1})/(2Δt) equals the mean of the piecewise-linear sub-grid velocity over
    [t_{n−1}, t_{n+1}] (a window sum, computed without the positions) to rounding: each of the
    two positions is within half an ulp of max|z| of its running sum (≤ ε max|z| on their
    difference), the sums of 2M + 1 sub-grid velocities within 2M ε max|u| each."""
    m = motions[name]
    cd, avg = M.central_difference(m.z, m.dt), M.frame_average(m)
    tol = EPS * np.max(np.abs(m.z)) / (2 * m.dt) + 4 * m.substeps * EPS * np.max(np.abs(m.v_fine))
    assert m.z[0] == 0.0 and np.array_equal(m.v, m.v_fine[:: m.substeps])
    assert np.max(np.abs(cd - avg)) <= tol
    # The negative twin: the velocity at the frame time differs by the motion's curvature
    # within two frames, far more than the rounding: the check can tell them apart.
    assert np.max(np.abs(cd - m.v[1:-1])) > 1e6 * tol


def test_the_two_state_readings_differ_by_the_oscillators_own_curvature(motions):
    """Where the level is flat, CD(z) − v(t_n) is the oscillator's: its variance is the exact
    one of that linear filter of the sub-grid velocity (the oscillator is simulated exactly at
    the sub-grid), within 3 standard errors (Bartlett)."""
    m = motions["two-state"]
    P = M.TwoStateParameters()
    h = m.dt / m.substeps
    level = m.components["level"]
    flat = np.abs(level - P.U_quiet) <= 1e-9
    flat = flat[:-2] & flat[1:-1] & flat[2:]
    d = (M.central_difference(m.z, m.dt) - m.v[1:-1])[flat]
    acov = _difference_acov(lambda j: P.sigma_x**2 * P.oscillation_acf(j * h), m.substeps, 600)
    _check_difference_variance(d, acov)


@pytest.fixture(scope="module")
def steady_sphere():
    """The sphere below its critical size: d = 0.64 cm, v_b/d = 0.5 s⁻¹ (20 000 frames)."""
    params = replace(M.SphereParameters(), diameter=0.64)
    return params, M.sphere_motion(seed=2, params=params)


def _euler_acov(params, h: float):
    """Autocovariance of v at sub-grid lags for the Euler–Maruyama scheme of the linear fall
    with the structure formed: X_{j+1} = (I + hF) X_j + √h (0, q_σ ξ)."""
    lin = params.terminal(1.0)
    B = np.eye(2) + h * lin["F"]
    S = solve_discrete_lyapunov(B, np.diag([0.0, h * params.q_sigma**2]))
    cache = [S[:, 0]]

    def acov(j):
        j = np.asarray(j)
        while len(cache) <= j.max():
            cache.append(B @ cache[-1])
        return np.array([cache[k][0] for k in j.ravel()]).reshape(j.shape)

    return acov, lin


def test_the_steady_sphere_is_its_linear_fall_and_its_readings_differ_by_its_curvature(
        steady_sphere):
    """Below the critical size nothing ruptures and the fall is linear: the mean velocity is
    the terminal v_b, the variance of v and of CD(z) − v(t_n) are those of the scheme's
    stationary law (a discrete Lyapunov equation; Euler–Maruyama's variance exceeds the SDE's
    by O(h), 5.6 % here), each within 3 standard errors."""
    params, m = steady_sphere
    h = m.dt / m.substeps
    acov, lin = _euler_acov(params, h)
    assert m.events.size == 0 and not m.state.any()
    v_acov = acov(np.arange(0, 200 * m.substeps + 1, m.substeps))
    se_mean = math.sqrt((v_acov[0] + 2 * np.sum(v_acov[1:])) / m.frames)
    assert abs(m.v.mean() - lin["v"]) <= Z * se_mean
    x = m.v - lin["v"]
    assert abs(np.mean(x * x) - v_acov[0]) <= Z * _variance_se(v_acov, m.frames)
    d = M.central_difference(m.z, m.dt) - m.v[1:-1]
    _check_difference_variance(d, _difference_acov(acov, m.substeps, 100))


# ---------------------------------------------------------------------------------------------
# The tracking noise
# ---------------------------------------------------------------------------------------------
def test_the_tracking_noise_has_the_stated_level_and_correlation(motions):
    """0.1 px at 0.0125 cm/px: σ_p = 1.25·10⁻³ cm, σ_v = σ_p/(√2 Δt) = 0.0442 cm/s.  Sample sd
    within 3 s.e. (white: σ/√(2N); differenced, ρ(±2) = −½: σ √(0.75/N)); autocorrelations
    within 3 Bartlett s.e. of 0 (white) and of (0, −½) at lags 1, 2 (differenced)."""
    m = motions["sphere"]
    r = M.observe(m, 0.1, seed=7)
    sp, sv = r.sigma_position, r.sigma_velocity
    assert sp == pytest.approx(1.25e-3, rel=1e-12)
    assert sv == pytest.approx(1.25e-3 / (math.sqrt(2) * 0.02), rel=1e-12)
    atol = 4 * EPS * np.max(np.abs(m.z))
    np.testing.assert_allclose(r.positions.y * M.PIXEL_CM - m.z, r.position_noise, rtol=0,
                               atol=atol)
    np.testing.assert_allclose(r.velocities.v_cm_s - m.v, r.velocity_noise, rtol=0,
                               atol=4 * EPS * np.max(np.abs(m.v)))
    np.testing.assert_allclose(r.differenced.v_cm_s - M.central_difference(m.z, m.dt),
                               r.differenced_noise, rtol=0, atol=2 * atol / (2 * m.dt))
    n = m.frames
    for noise, sigma in ((r.position_noise, sp), (r.velocity_noise, sv)):
        assert abs(noise.std() - sigma) <= Z * sigma / math.sqrt(2 * n)
        for k in (1, 2):
            assert abs(_acf(noise, k)) <= Z * math.sqrt(_bartlett_var({0: 1.0}, k, n))
    e, rho = r.differenced_noise, {0: 1.0, 2: -0.5}
    assert abs(e.std() - sv) <= Z * sv * math.sqrt(0.75 / e.size)
    assert abs(_acf(e, 1)) <= Z * math.sqrt(_bartlett_var(rho, 1, e.size))
    assert abs(_acf(e, 2) + 0.5) <= Z * math.sqrt(_bartlett_var(rho, 2, e.size))
    assert _bartlett_var(rho, 2, 1) == pytest.approx(0.5)  # the formula, by hand


def test_a_noise_free_reading_is_the_motion_itself(motions):
    m = motions["benchmark"]
    r = M.observe(m, 0.0, seed=1)
    assert np.array_equal(r.velocities.v_cm_s, m.v) and not r.position_noise.any()
    np.testing.assert_allclose(r.positions.y * M.PIXEL_CM, m.z, rtol=2 * EPS)
    np.testing.assert_allclose(r.differenced.v_cm_s, M.central_difference(m.z, m.dt),
                               rtol=0, atol=4 * EPS * np.max(np.abs(m.z)) / (2 * m.dt))


# ---------------------------------------------------------------------------------------------
# symfall reads the readings as they are
# ---------------------------------------------------------------------------------------------
def test_symfall_reads_the_positions_as_the_differenced_velocity_and_the_files_alike(tmp_path):
    m = M.two_state_motion(seed=4, frames=1500)
    r = M.observe(m, 0.1, seed=9)
    pos = series_for_fit(r.positions, **r.options("positions"))
    assert pos.velocity_unit == "cm/s" and pos.dt == pytest.approx(m.dt, rel=1e-12)
    assert pos.input["position_column"] == "y" and pos.n == m.frames - 2
    np.testing.assert_allclose(pos.v, r.differenced.v_cm_s, rtol=1e-12, atol=0)
    for reading in ("velocities", "differenced"):
        s = series_for_fit(r.frame(reading), **r.options(reading))
        assert s.velocity_unit == "cm/s"
        np.testing.assert_array_equal(s.v, r.frame(reading).v_cm_s)
    by_time = series_for_fit(r.positions, time_col="t", position_col="y", scale=M.SCALE)
    np.testing.assert_allclose(by_time.v, pos.v, rtol=1e-9, atol=0)  # Tracker's way: t, no fps
    for reading, path in r.write(tmp_path).items():
        from_file = read_series(path, **r.options(reading))
        from_frame = series_for_fit(r.frame(reading), **r.options(reading))
        np.testing.assert_array_equal(from_file.v, from_frame.v)
    assert r.true_noise("positions") == (r.sigma_position, "cm")
    assert r.true_noise("differenced") == (r.sigma_velocity, "cm/s")


# ---------------------------------------------------------------------------------------------
# Signatures
# ---------------------------------------------------------------------------------------------
def _share_se(durations: np.ndarray, cycles: np.ndarray) -> float:
    """Standard error of Σ B / Σ C over K renewal cycles (burst B, cycle C; delta method)."""
    share = durations.sum() / cycles.sum()
    resid = durations - share * cycles
    return float(resid.std(ddof=1) / (cycles.mean() * math.sqrt(cycles.size)))


def test_the_benchmark_motion_bursts_at_its_share_distance_and_cycle():
    """Its structure breaks after ℓθ, θ ~ Gamma(κ, 1/κ): the distance between burst onsets has
    mean ℓ = 70 cm and sd ℓ/√κ; it re-forms after s_h ℓ = 7 cm (allowance: the U_fast τ_v =
    0.29 cm the sphere covers within one relaxation of the drag, where the threshold is
    crossed); the share within 3 s.e. of s_h ℓ/U_fast over the cycle.  60 000 frames."""
    m = M.benchmark_motion(seed=8, frames=60_000)
    x = M.benchmark_expected_bursts()
    runs = M.runs_above(m.v, x["threshold"])
    starts, lengths = runs[:, 0], runs[:, 1]
    cycle_cm = np.diff(m.z[starts])
    k = cycle_cm.size
    assert k >= 20
    assert abs(cycle_cm.mean() - x["cycle_cm"]) <= Z * x["cycle_cm_sd"] / math.sqrt(k)
    burst_cm = m.z[starts + lengths] - m.z[starts]
    allowance = x["U_fast"] * x["relaxation_s"]
    assert abs(burst_cm.mean() - x["burst_cm"]) <= (Z * burst_cm.std(ddof=1) / math.sqrt(k)
                                                    + allowance)
    durations, cycles = lengths[:-1] * m.dt, np.diff(starts) * m.dt
    share = durations.sum() / cycles.sum()
    assert abs(share - x["share"]) <= Z * _share_se(durations, cycles)


def test_the_two_state_motion_bursts_at_its_share_and_duration():
    """The chain's share π₁ = 3 % within 3 s.e. √(2π₀π₁/((a + b)T)); its burst and quiet
    durations' means 1/b = 1 s, 1/a ≈ 32 s within 3 s.e. (exponential: mean/√K); the velocity
    shows it: the share of frames above the midpoint level within the same s.e.  100 000 frames
    (2000 s)."""
    P = M.TwoStateParameters()
    m = M.two_state_motion(seed=21, frames=100_000)
    a, b = P.rates
    T = (m.frames - 1) * m.dt
    times = np.concatenate([[0.0], m.events, [T]])
    spans = np.diff(times)
    in_burst = (np.arange(spans.size) + m.params["state0"]) % 2 == 1
    se_share = math.sqrt(2 * P.burst_share * (1 - P.burst_share) / ((a + b) * T))
    assert abs(spans[in_burst].sum() / T - P.burst_share) <= Z * se_share
    inner = np.zeros(spans.size, bool)
    inner[1:-1] = True  # complete dwells only
    for which, mean in ((in_burst, 1 / b), (~in_burst, 1 / a)):
        dwell = spans[which & inner]
        assert dwell.size >= 30
        assert abs(dwell.mean() - mean) <= Z * mean / math.sqrt(dwell.size)
    seen = np.mean(m.v > 0.5 * (P.U_quiet + P.U_burst))
    assert abs(seen - P.burst_share) <= Z * se_share
    assert np.array_equal(m.v, m.components["level"] + m.components["oscillation"])


def test_the_sphere_oscillates_only_above_its_critical_shear_rate(steady_sphere):
    """A sweep of the diameter: d = 0.64 cm (v_b/d = 0.5 s⁻¹ < γ̇_c = 1 s⁻¹) falls steadily, no
    rupture and no burst; d = 1.6 cm (1.25 s⁻¹) bursts.  Above: the rupture-to-rupture time's
    mean within 3 s.e. of the skeleton's law (sd/√K); broken for T_b ln 1/(1 − λ_h) each time
    (λ's build-up is deterministic: within one frame); fast (v above the midpoint) as long as
    the skeleton within 3 s.e. plus one frame; the share within 3 s.e.  60 000 frames."""
    params, below = steady_sphere
    assert below.params["diameter"] == 0.64
    assert round(params.terminal(1.0)["shear_rate"], 3) == 0.5  # as stated, to its digits
    x = M.sphere_expected_bursts()
    assert below.events.size == 0 and np.max(below.v) < x["threshold"]
    above = M.sphere_motion(seed=3, frames=60_000)
    assert round(M.SphereParameters().terminal(1.0)["shear_rate"], 3) == 1.25
    cycles = np.diff(above.events)
    k = cycles.size
    assert k >= 20 and x["survival_end"] < 1e-12
    assert abs(cycles.mean() - x["cycle_s"]) <= Z * x["cycle_sd"] / math.sqrt(k)
    broken = M.runs_above(above.state, 0.5)[:, 1] * above.dt
    assert np.all(np.abs(broken - x["burst_s"]) <= above.dt)
    fast = M.runs_above(above.v, x["threshold"])
    assert fast.shape[0] == broken.size  # one fast run a rupture, no other
    fast_s = fast[:, 1] * above.dt
    assert abs(fast_s.mean() - x["fast_s"]) <= Z * fast_s.std(ddof=1) / math.sqrt(k) + above.dt
    durations, spans = fast_s[:-1], np.diff(fast[:, 0]) * above.dt
    share = durations.sum() / spans.sum()
    assert abs(share - x["fast_s"] / x["cycle_s"]) <= Z * _share_se(durations, spans)
