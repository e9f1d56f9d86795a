r"""White measurement (tracking) noise in a velocity series: its level σ_m, and the smoothing that
minimises the estimated error of the derivatives v', v'' (docs/paper.md §1, §3: v' and v'' are the
central differences of the recursion (newmain), in step units).

The measured velocity is read as x_n = s_n + e_n: a signal s (the ball's velocity) plus white
noise e of variance σ_m², independent of s.

σ_m: the spectrum of the second differences
--------------------------------------------
The second difference d_n = x_{n+1} − 2x_n + x_{n−1} of white noise has the spectrum
σ_m² (2 − 2cos ω)², which rises by a factor 16 from ω = π/2 to the Nyquist frequency ω = π.  The
upper half band ω ∈ [π/2, π] of the averaged periodogram of d (Hann-tapered, non-overlapping
segments of 64 samples within each trajectory, shorter for short trajectories: :data:`SEGMENTS`)
is fitted, by weighted least squares (weights 1/fit², the periodogram's variance), with

    E P(ω) = a + σ_m² (2 − 2cos ω)²_H,

where a is flat, the white part of the signal's second difference, and (2 − 2cos ω)²_H is the
noise's shape as the Hann taper sees it (6 − 8ρ₁cos ω + 2ρ₂cos 2ω, ρ_j the taper's lag-j
autocorrelation: exact, not approximate).  Why the spectrum and not the variogram
γ(k) = ½E(x_{n+k} − x_n)² ≈ σ_m² + c k²: a randomly forced velocity (a damped oscillator driven by
white forcing, like the continual oscillation of the shipped benchmark, symfall/series/synthetic.py)
has a second difference that is white at the scale of one step, and so have sudden changes (the
benchmark's breaks, relaxing within two frames); the variogram, which assumes a signal smooth at
that scale, reads them as noise (+15 % in σ_m on the benchmark with k = 1, 2, worse with more
lags, against +5 % here), while the flat term a takes up the white part: only white measurement
noise has the (2 − 2cos ω)² shape.  The estimator is linear in the averaged periodogram once the
weights are fixed, σ̂_m² = mean over segments of z_s = Σ_ω h_ω P_s(ω); its standard error is
std(z_s)/√M over the M segments (independent but for the one sample they share at a boundary).

Smoothing: the estimated mean-squared error
-------------------------------------------
A candidate is a Savitzky–Golay filter (W, O) applied to x within each trajectory, followed by the
central differences (:func:`symfall.series.differences.derivatives`), or none.  The whole chain
is linear, y = H x, and its target is the same difference D applied to the noise-free signal, D s
(so that no smoothing is the unbiased reference).  With x = s + e,

    E (Hx − Ds)² = E ((H − D)x)² − σ_m² ‖h − δ‖² + σ_m² ‖h‖²      (per row; h, δ its rows of H, D),

exact for any signal: the first term, the mean square of the candidate's departure from the raw
differences, is measured on the series itself (the bias², from the series' own high-frequency
content, plus the noise it carries, which the second term removes); the third is the noise the
filter lets through.  ‖h‖² and ‖h − δ‖² are computed from the filter's matrix, edge rows
(``mode="interp"``) included.  The candidate kept minimises the sum of the relative errors
MSE(v')/E s'² + MSE(v'')/E s''² (E s'² = E v'² − σ_m²/2, E s''² = E v''² − 6σ_m², raw differences),
ties going to the earlier candidate (none first, then smaller windows and lower orders).
Even orders only: the centred Savitzky–Golay smoother of order 2j+1 equals that of order 2j.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from ..errors import SymfallError
from .differences import Derivatives, derivatives

__all__ = [
    "SEGMENTS", "WINDOWS", "ORDERS", "METHOD", "NoiseLevel", "noise_level", "candidates",
    "smoothing_errors", "choose_smoothing", "noise_report", "auto_derivatives",
]

#: Segment lengths [samples] of the periodogram of the second differences, longest first: the
#: first whose segments cover :data:`MIN_COVER` of the differences, at least :data:`MIN_SEGMENTS`
#: of them, is used; otherwise the one that covers the most.
SEGMENTS = (64, 32, 16)
MIN_COVER = 0.75
MIN_SEGMENTS = 8

#: Savitzky–Golay windows and orders tried by ``derivatives(series, "auto")``.
WINDOWS = (5, 7, 9, 11, 13, 15, 17, 21, 25, 31, 41, 51)
ORDERS = (2, 4, 6)
#: Name of the σ_m estimator, as written into ``Derivatives.noise["method"]``.
METHOD = "second-difference spectrum, a + sigma_m^2 (2 - 2cos w)^2 on w in [pi/2, pi]"


@dataclass(frozen=True)
class NoiseLevel:
    """σ_m [velocity unit] of the white measurement noise, its standard error, how it was found."""

    sigma_m: float
    variance: float
    variance_se: float
    segments: int
    segment: int

    @property
    def sigma_m_se(self) -> float:
        """Standard error of σ̂_m (delta method, ½ se(σ̂²)/σ̂)."""
        return 0.5 * self.variance_se / self.sigma_m if self.sigma_m > 0 else float("nan")


def _pieces(series) -> list[np.ndarray]:
    return [np.asarray(series.v[s], dtype=float) for s in series.segments()]


def _segments(pieces, length: int) -> np.ndarray:
    """Non-overlapping segments of the second differences, centred in each trajectory."""
    rows = []
    for v in pieces:
        d = v[2:] - 2.0 * v[1:-1] + v[:-2] if v.size >= 3 else np.zeros(0)
        m = d.size // length
        start = (d.size - m * length) // 2
        rows.extend(d[start + i * length: start + (i + 1) * length] for i in range(m))
    return np.array(rows).reshape(-1, length)


def _band_design(length: int) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies ω ∈ [π/2, π] of the rfft of ``length`` and the design [1, (2−2cos ω)²_H]."""
    taper = np.hanning(length + 2)[1:-1]
    rho = [float(np.dot(taper[j:], taper[:length - j]) / np.dot(taper, taper)) for j in (1, 2)]
    k = np.arange(length // 4, length // 2 + 1)
    w = 2.0 * np.pi * k / length
    shape = 6.0 - 8.0 * rho[0] * np.cos(w) + 2.0 * rho[1] * np.cos(2.0 * w)
    return k, np.column_stack([np.ones_like(w), shape])


def noise_level(series) -> NoiseLevel:
    """σ_m of the white measurement noise from the spectrum of the second differences (module
    docstring), trajectory by trajectory (no difference spans two trajectories)."""
    pieces = _pieces(series)
    total = sum(max(v.size - 2, 0) for v in pieces)
    options = [(_segments(pieces, length), length) for length in SEGMENTS]
    good = [o for o in options if o[0].size >= MIN_COVER * total and len(o[0]) >= MIN_SEGMENTS]
    seg, length = good[0] if good else max(options, key=lambda o: o[0].size)
    if seg.shape[0] == 0:
        longest = max((v.size for v in pieces), default=0)
        raise SymfallError(f"the noise level needs a trajectory of at least {SEGMENTS[-1] + 2} "
                           f"samples, the longest has {longest}")
    taper = np.hanning(length + 2)[1:-1]
    k, design = _band_design(length)
    spec = np.abs(np.fft.rfft(seg * taper, axis=1)[:, k]) ** 2 / np.dot(taper, taper)
    mean = spec.mean(axis=0)
    coef = np.linalg.lstsq(design, mean, rcond=None)[0]
    for _ in range(4):  # weights 1/fit² (the periodogram's variance is its mean squared)
        fit = np.maximum(design @ coef, 1e-12 * max(float(mean.max()), 1e-300))
        weighted = design / fit[:, None]
        coef = np.linalg.lstsq(weighted, mean / fit, rcond=None)[0]
    h = np.linalg.pinv(weighted)[1] / fit  # σ̂² = h · mean periodogram
    z = spec @ h
    var = float(z.mean())
    se = float(z.std(ddof=1) / np.sqrt(z.size)) if z.size > 1 else float("inf")
    return NoiseLevel(sigma_m=float(np.sqrt(max(var, 0.0))), variance=var, variance_se=se,
                      segments=int(z.size), segment=length)


def candidates(shortest: int) -> list[tuple[int, int] | None]:
    """None, then every (W, O) of :data:`WINDOWS` × :data:`ORDERS` with O < W − 1 (O = W − 1 is
    the identity) and W ≤ ``shortest`` (the shortest trajectory's samples)."""
    out: list[tuple[int, int] | None] = [None]
    out += [(w, o) for w in WINDOWS for o in ORDERS if o < w - 1 and w <= shortest]
    return out


def _differences(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central first and second differences along axis 0 (rows 1 … m−2)."""
    return 0.5 * (a[2:] - a[:-2]), a[2:] - 2.0 * a[1:-1] + a[:-2]


@functools.lru_cache(maxsize=4096)
def _gains(m: int, smooth: tuple[int, int] | None) -> tuple[float, float, float, float]:
    """Σ over a trajectory's m − 2 rows of ‖h'‖², ‖h' − δ'‖², ‖h''‖², ‖h'' − δ''‖² (module
    docstring), from the chain's matrix on min(m, 4W + 8) samples; the rows a longer trajectory
    adds are interior rows, all alike."""
    if smooth is None:
        return (0.5 * (m - 2), 0.0, 6.0 * (m - 2), 0.0)
    from scipy.signal import savgol_filter

    window, order = smooth
    cap = min(m, 4 * window + 8)
    eye = np.eye(cap)
    h1, h2 = _differences(savgol_filter(eye, window, order, axis=0, mode="interp"))
    d1, d2 = _differences(eye)
    rows = np.column_stack([(h1**2).sum(1), ((h1 - d1) ** 2).sum(1),
                            (h2**2).sum(1), ((h2 - d2) ** 2).sum(1)])
    return tuple(float(g) for g in rows.sum(0) + (m - cap) * rows[rows.shape[0] // 2])


def smoothing_errors(series, sigma2: float, smooth, raw) -> tuple[float, float, np.ndarray]:
    """Estimated mean-squared errors MSE(v'), MSE(v'') per row of one candidate [velocity² per
    step², per step⁴] (module docstring), and the summed gains ‖h'‖², ‖h' − δ'‖², ‖h''‖²,
    ‖h'' − δ''‖² of its rows; ``raw`` are the unsmoothed derivatives."""
    d = raw if smooth is None else derivatives(series, smooth)
    gains = sum((np.array(_gains(s.stop - s.start, smooth)) for s in series.segments()
                 if s.stop - s.start >= 3), np.zeros(4))
    n = max(raw.n, 1)
    mse1 = float(np.mean((d.dv - raw.dv) ** 2)) + sigma2 * (gains[0] - gains[1]) / n
    mse2 = float(np.mean((d.ddv - raw.ddv) ** 2)) + sigma2 * (gains[2] - gains[3]) / n
    return mse1, mse2, gains


def _signal_power(raw, sigma2: float) -> tuple[float, float]:
    """E s'², E s''² estimated as the raw mean squares less the noise's σ_m²/2 and 6σ_m² (floored
    at 1 % of the raw mean squares, when the noise explains nearly all of them)."""
    p1, p2 = float(np.mean(raw.dv**2)), float(np.mean(raw.ddv**2))
    return max(p1 - 0.5 * sigma2, 0.01 * p1, 1e-300), max(p2 - 6.0 * sigma2, 0.01 * p2, 1e-300)


def choose_smoothing(series, level: NoiseLevel, raw) -> tuple[tuple[int, int] | None, list]:
    """The candidate with the least MSE(v')/E s'² + MSE(v'')/E s''², and the table of every
    candidate: ``[(smooth, mse1, mse2, objective, gains), …]`` (:func:`smoothing_errors`)."""
    sigma2 = max(level.variance, 0.0)
    shortest = min(s.stop - s.start for s in series.segments())
    p1, p2 = _signal_power(raw, sigma2)
    table = []
    for smooth in candidates(shortest):
        mse1, mse2, gains = smoothing_errors(series, sigma2, smooth, raw)
        table.append((smooth, mse1, mse2, mse1 / p1 + mse2 / p2, gains))
    best = min(range(len(table)), key=lambda i: (table[i][3], i))
    return table[best][0], table


def noise_report(level: NoiseLevel, raw: Derivatives, chosen: Derivatives, table) -> dict:
    """``Derivatives.noise``: σ_m [velocity unit] and its standard error, the method, the shares
    of the raw E v''², E v'² the white noise explains (σ_m²·6, σ_m²/2 over the raw mean squares)
    and of the chosen derivatives' (the noise through the filter over their mean squares), the
    chosen smoothing ``"W,O"`` or ``"none"``, and the estimated relative errors
    MSE/E s'², MSE/E s''² of the chosen and of the raw differences."""
    sigma2 = max(level.variance, 0.0)
    p1, p2 = _signal_power(raw, sigma2)
    row = next(r for r in table if r[0] == chosen.smooth)
    gains = row[4]
    n = max(chosen.n, 1)
    share = (lambda noise, d: float(noise / max(float(np.mean(d**2)), 1e-300)))
    return {
        "sigma_m": level.sigma_m,
        "sigma_m_se": level.sigma_m_se,
        "method": METHOD,
        "share_ddv2": share(6.0 * sigma2, raw.ddv),
        "share_dv2": share(0.5 * sigma2, raw.dv),
        "share_ddv2_after": share(sigma2 * gains[2] / n, chosen.ddv),
        "share_dv2_after": share(sigma2 * gains[0] / n, chosen.dv),
        "chosen": "none" if chosen.smooth is None else f"{chosen.smooth[0]},{chosen.smooth[1]}",
        "rel_mse_dv": row[1] / p1,
        "rel_mse_ddv": row[2] / p2,
        "rel_mse_dv_raw": 0.5 * sigma2 / p1,
        "rel_mse_ddv_raw": 6.0 * sigma2 / p2,
    }


def auto_derivatives(series) -> Derivatives:
    """``derivatives(series, "auto")``: σ_m from the series, the smoothing of least estimated error
    among :func:`candidates`, and the derivatives it gives, with :attr:`Derivatives.noise` set."""
    raw = derivatives(series, None)
    level = noise_level(series)
    smooth, table = choose_smoothing(series, level, raw)
    chosen = raw if smooth is None else derivatives(series, smooth)
    return dataclasses.replace(chosen, noise=noise_report(level, raw, chosen, table))
