r"""The tracking-noise model: white noise where the tracker's readings enter, its level, its shape.

A tracker reads a position (or a velocity) at every frame with a small random error, its
localisation or *static* error.  symfall's measurement model (docs/paper.md §8):

* **position input** (``--position-col``): y_n = p_n + m_n, m white with variance σ² [length²],
  the velocity the central difference v_n = (y_{n+1} − y_{n−1})/(2 dt);
* **velocity input**: v_n = s_n + n_n, n white with variance σ² [velocity²].

The noise reaches the library's base quantities u = (v, v', v'') of a row (step units,
:mod:`symfall.series.differences`) as a Gaussian vector of covariance σ² S; S is computed here by
pushing unit impulses through the code's own maps (:func:`noise_shape`): for velocities
S = [[1, 0, −2], [0, ½, 0], [−2, 0, 6]], for positions S = [[2, 0, −4], [0, 3/2, 0], [−4, 0, 10]]/(2dt)².

The level σ is given (``--tracking-noise 0.3px``, a calibration recording of a still ball),
estimated (``auto``), or zero (``none``).  The estimate (:func:`estimate_level`) reads the
spectrum of the observations' second differences d_n = y_{n+1} − 2y_n + y_{n−1}, where white
noise has the exact shape σ² (2 − 2cos ω)² (Hann-tapered: 6 − 8ρ₁cos ω + 2ρ₂cos 2ω, ρ_j the taper's
lag-j autocorrelation).  Over the band ω ∈ [0.3π, π] the signal's part is modelled as
c₋₁/u + c₀ + c₁u in the velocity's terms (u = 2 − 2cos ω): a velocity at most as rough as a random
walk at the frame scale, with any smooth part; for positions, whose velocity is a difference of
them, that is c₋₂/u² + c₋₁/u + c₀.  Averaged Hann periodograms of segments of 64 samples within
each trajectory are fitted by weighted least squares (weights 1/fit², the periodogram's
variance); σ̂² is then linear in each segment's periodogram, σ̂² = mean over segments of z_s, and
its standard error is std(z_s)/√M over the M segments.

What the data cannot tell: a part of the ball's own velocity that is white at the frame rate is
indistinguishable from white velocity noise.  On positions the noise rises two powers of u faster
than the modelled signal and is well separated; on velocities only one power, so σ̂ is less
precise there (its standard error says by how much).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import SymfallError

__all__ = [
    "MODES", "BAND", "SEGMENTS", "SIGNAL_POWERS", "METHOD", "NoiseSpec", "NoiseModel",
    "parse_tracking_noise", "noise_shape", "observations", "band_design", "band_filter",
    "estimate_level", "given_sigma", "noise_model", "model_of",
]

#: The ``--tracking-noise`` words besides a level with its unit.
MODES: tuple[str, ...] = ("auto", "none")
#: The band of the spectral estimate, in units of π (ω from 0.3π to the Nyquist frequency π; the
#: band was chosen so that the standard error is calibrated on four kinds of signal, tests/series).
BAND: tuple[float, float] = (0.3, 1.0)
#: Segment lengths [samples] tried, longest first: the first whose segments cover 75 % of the
#: second differences with at least 8 segments, else the one covering the most.
SEGMENTS: tuple[int, ...] = (64, 32)
MIN_COVER, MIN_SEGMENTS = 0.75, 8
#: Powers of u = 2 − 2cos ω of the signal's part of the second differences' spectrum.
SIGNAL_POWERS: dict[str, tuple[int, ...]] = {"velocity": (-1, 0, 1), "position": (-2, -1, 0)}
#: The estimator's name, as the model file records it.
METHOD = ("second-difference spectrum on ω in [0.3π, π]: signal c₋₁/u + c₀ + c₁u in the "
          "velocity's terms, white noise σ²u² (u = 2 − 2 cos ω), Hann segments of 64")

_LENGTH_M = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
_LEVEL = re.compile(r"^\s*(?P<value>[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*(?P<unit>\S+)?\s*$")


@dataclass(frozen=True)
class NoiseSpec:
    """The ``--tracking-noise`` option: ``mode`` ``"auto"``, ``"none"`` or ``"given"``; a given
    level ``value`` in ``unit`` (a length or ``px`` for positions, a velocity for velocities;
    ``None`` for a bare number in the API: the observations' own unit)."""

    mode: str
    value: float | None = None
    unit: str | None = None

    def text(self) -> str:
        if self.mode != "given":
            return self.mode
        return f"{self.value:g}{self.unit or ''}"


def parse_tracking_noise(spec) -> NoiseSpec:
    """``--tracking-noise``: ``auto`` (also None), ``none``, a level with its unit (``0.3px``,
    ``0.004cm``, ``0.08cm/s``, ``(0.3, "px")``) or a bare number ≥ 0 (``0.08``, the text or
    the number) in the observations' unit, whatever that unit is.  A level of 0 is ``none``."""
    if spec is None or isinstance(spec, NoiseSpec):
        return spec or NoiseSpec("auto")
    if isinstance(spec, str) and spec.strip().lower() in MODES:
        return NoiseSpec(spec.strip().lower())
    if isinstance(spec, (tuple, list)) and len(spec) == 2:
        text = f"{spec[0]}{spec[1]}"
    elif isinstance(spec, (int, float)) and not isinstance(spec, bool):
        try:
            level = float(spec)
        except OverflowError:  # an integer beyond the doubles: refused as not finite
            level = math.inf
        return _given(level, None, repr(spec))
    elif isinstance(spec, str):
        text = spec
    else:
        raise SymfallError(f"--tracking-noise takes auto, none or a level with its unit (0.3px, "
                           f"0.004cm, 0.08cm/s), got {spec!r}")
    m = _LEVEL.match(text)
    if m is None:
        raise SymfallError(f"--tracking-noise takes auto, none, a level with its unit, such as "
                           f"0.3px, 0.004cm or 0.08cm/s, or a bare level in the data's own unit, "
                           f"got {text!r}")
    if m.group("unit") is None:  # a bare level: in the observations' unit, as in the API
        return _given(float(m.group("value")), None, text)
    return _given(float(m.group("value")), _unit(m.group("unit"), text), text)


def _given(value: float, unit: str | None, text: str) -> NoiseSpec:
    if not (math.isfinite(value) and value >= 0):
        shown = text if len(text) <= 40 else f"{text[:20]}… ({len(text)} characters)"
        raise SymfallError(f"--tracking-noise: the level must be a finite number >= 0, got {shown}")
    return NoiseSpec("none") if value == 0 else NoiseSpec("given", value, unit)


def _unit(unit: str, text: str) -> str:
    """A length (``m``, ``cm``, ``mm``, ``um``), ``px``, or a velocity ``L/s`` of those."""
    from .units import LENGTH_UNITS, PIXEL_UNITS

    num, slash, den = unit.partition("/")
    key = num if num in LENGTH_UNITS else num.lower()
    base = LENGTH_UNITS.get(key) or ("px" if key in PIXEL_UNITS else None)
    if base is None or (slash and den.strip().lower() not in ("s", "sec")):
        raise SymfallError(f"--tracking-noise {text}: unknown unit {unit!r}; use a length (px, "
                           "um, mm, cm, m) for positions or a velocity (px/s, mm/s, cm/s, m/s)")
    return f"{base}/s" if slash else base


def noise_shape(observed: str, dt: float) -> np.ndarray:
    """S, the covariance of the noise of (v, v', v'') of one interior row per unit variance of
    the observations' white noise: the code's own difference maps applied to unit impulses."""
    from .differences import central_differences

    width = 7
    rows = []
    for j in range(width):
        y = np.zeros(width)
        y[j] = 1.0
        v = y if observed == "velocity" else (y[2:] - y[:-2]) / (2.0 * dt)
        c = v.size // 2
        dv, ddv = central_differences(v[c - 1:c + 2])
        rows.append([v[c], dv[0], ddv[0]])
    r = np.array(rows)
    return r.T @ r


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """The tracking-noise model of a fit.

    Attributes
    ----------
    observed : {"velocity", "position"}
        Where the white noise enters.
    method : {"estimated", "given", "none"}
    sigma, sigma_se : float
        σ, the noise's standard deviation [``unit``], and its standard error (0 unless estimated).
    unit : str
        The observations' unit: the velocity unit, or the positions' length unit.
    shape : numpy.ndarray
        S (:func:`noise_shape`): the noise of (v, v', v'') has covariance σ² S (step units).
    details : dict
        The estimate's segments, band and signal model, the share of the raw E v''² that is noise.
    """

    observed: str
    method: str
    sigma: float
    sigma_se: float
    unit: str
    shape: np.ndarray
    details: dict = field(default_factory=dict)

    @property
    def variance(self) -> float:
        """σ² [unit²]."""
        return self.sigma**2

    @property
    def variance_se(self) -> float:
        """Standard error of σ̂² (2σ se(σ), the delta method inverted; 0 unless estimated)."""
        return float(self.details.get("variance_se", 2.0 * self.sigma * self.sigma_se))

    def to_dict(self) -> dict:
        """The model file's ``tracking_noise`` object."""
        s = self.shape
        return {"observed": self.observed, "method": self.method, "sigma": self.sigma,
                "sigma_se": self.sigma_se, "unit": self.unit,
                "variance": self.variance, "variance_se": self.variance_se,
                "shape": {"v_v": s[0, 0], "dv_dv": s[1, 1], "ddv_ddv": s[2, 2], "v_ddv": s[0, 2]},
                **self.details}


def observations(series) -> tuple[str, list[np.ndarray]]:
    """(``"position"`` or ``"velocity"``, the observations of each trajectory): the positions
    [length unit] where the velocity was differentiated from them, else the velocities."""
    pos = getattr(series, "position", None)
    values = series.v if pos is None else pos
    return ("velocity" if pos is None else "position",
            [np.asarray(values[s], dtype=float) for s in series.segments()])


def _segments(pieces, length: int) -> np.ndarray:
    """Non-overlapping segments of the second differences, centred in each trajectory."""
    rows = []
    for y in pieces:
        d = y[2:] - 2.0 * y[1:-1] + y[:-2] if y.size >= 3 else np.zeros(0)
        m = d.size // length
        start = (d.size - m * length) // 2
        rows.extend(d[start + i * length: start + (i + 1) * length] for i in range(m))
    return np.array(rows).reshape(-1, length)


def band_design(length: int, observed: str) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (rfft bins) of the band and the design [signal powers of u…, noise shape]."""
    taper = np.hanning(length + 2)[1:-1]
    rho = [float(np.dot(taper[j:], taper[:length - j]) / np.dot(taper, taper)) for j in (1, 2)]
    k = np.arange(int(math.ceil(BAND[0] * length / 2)), length // 2 + 1)
    w = 2.0 * np.pi * k / length
    u = 2.0 - 2.0 * np.cos(w)
    cols = [u**p for p in SIGNAL_POWERS[observed]]
    cols.append(6.0 - 8.0 * rho[0] * np.cos(w) + 2.0 * rho[1] * np.cos(2.0 * w))
    return k, np.column_stack(cols)


def _choose_segments(pieces) -> tuple[np.ndarray, int]:
    total = sum(max(y.size - 2, 0) for y in pieces)
    options = [(_segments(pieces, length), length) for length in SEGMENTS]
    good = [o for o in options if o[0].size >= MIN_COVER * total and len(o[0]) >= MIN_SEGMENTS]
    seg, length = good[0] if good else max(options, key=lambda o: o[0].size)
    if seg.shape[0] < 2:
        longest = max((y.size for y in pieces), default=0)
        raise SymfallError(
            f"the tracking noise cannot be estimated: it needs trajectories of at least "
            f"{2 * SEGMENTS[-1] + 2} samples, the longest has {longest}; give its level "
            "(--tracking-noise 0.3px, from a recording of a still ball) or none")
    return seg, length


def band_filter(design: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """h with σ̂² = h · (a segment's periodogram over the band): the weighted least squares of
    the mean periodogram ``mean`` on ``design`` (:func:`band_design`), weights 1/fit²."""
    coef = np.linalg.lstsq(design, mean, rcond=None)[0]
    floor = 1e-6 * max(float(mean.max()), 1e-300)
    for _ in range(6):  # weights 1/fit² (the periodogram's variance is its mean squared)
        fit = np.maximum(design @ coef, floor)
        weighted = design / fit[:, None]
        coef = np.linalg.lstsq(weighted, mean / fit, rcond=None)[0]
    return np.linalg.pinv(weighted)[-1] / fit  # σ̂² = h · (mean periodogram)


def estimate_level(series) -> dict:
    """σ̂² of the white noise on the observations and its standard error (module docstring):
    ``{"variance", "variance_se", "segments", "segment", "observed"}`` (variance in the
    observations' unit²; it may come out below 0, which :func:`noise_model` reads as 0)."""
    observed, pieces = observations(series)
    seg, length = _choose_segments(pieces)
    taper = np.hanning(length + 2)[1:-1]
    k, design = band_design(length, observed)
    with np.errstate(over="ignore", invalid="ignore"):
        spec = np.abs(np.fft.rfft(seg * taper, axis=1)[:, k]) ** 2 / np.dot(taper, taper)
        mean = spec.mean(axis=0)
    if not (np.all(np.isfinite(mean)) and float(mean.max()) > 0):
        raise SymfallError("the tracking-noise estimate overflows (the second differences' "
                           "spectrum is not finite: velocities too large for double precision, "
                           "or none vary): rescale the series (another unit)")
    h = band_filter(design, mean)
    z = spec @ h
    return {"observed": observed, "variance": float(z.mean()),
            "variance_se": float(z.std(ddof=1) / math.sqrt(z.size)),
            "segments": int(z.size), "segment": int(length)}


def _length_factor(unit: str, target: str, series, text: str) -> float:
    """How many ``target`` length units one ``unit`` is (``px`` through the series' scale)."""
    if unit == target:
        return 1.0
    if unit == "px":
        scale = (series.input or {}).get("scale")
        if not scale or (series.input or {}).get("position_unit") not in (None, "px"):
            raise SymfallError(f"--tracking-noise {text}: a level in pixels needs the pixel's "
                               "length (--scale), or give it in the positions' unit "
                               f"({target})")
        return float(scale["value"]) * _length_factor(scale["unit"], target, series, text)
    if unit in _LENGTH_M and target in _LENGTH_M:
        return _LENGTH_M[unit] / _LENGTH_M[target]
    raise SymfallError(f"--tracking-noise {text}: cannot convert {unit} to the data's unit "
                       f"{target}")


def given_sigma(spec: NoiseSpec, series, observed: str) -> tuple[float, str]:
    """(σ in the observations' unit, that unit) of a given level."""
    vunit = series.velocity_unit
    unit = vunit.split("/")[0] if observed == "position" and "/" in vunit else vunit
    if spec.unit is None:
        return spec.value, unit
    text = spec.text()
    if observed == "position":
        if "/" in spec.unit:
            raise SymfallError(f"--tracking-noise {text}: the data are positions, so the noise "
                               "is a length (such as 0.3px or 0.004cm), not a velocity")
        return spec.value * _length_factor(spec.unit, unit, series, text), unit
    if "/" not in spec.unit:
        raise SymfallError(f"--tracking-noise {text}: the data are velocities, so the noise is a "
                           "velocity (such as 0.08cm/s); a length applies to --position-col input")
    if vunit == "unknown":
        raise SymfallError(f"--tracking-noise {text}: the velocity's unit is not stated; state it "
                           "(a name such as v_cm_s, or a '# units:' line) or give a bare level "
                           f"in the data's own unit (--tracking-noise {spec.value:g})")
    num = spec.unit.split("/")[0]
    return spec.value * _length_factor(num, vunit.split("/")[0], series, text), vunit


def noise_model(series, spec) -> NoiseModel:
    """The :class:`NoiseModel` of ``series`` under ``spec`` (:func:`parse_tracking_noise`)."""
    observed, _ = observations(series)
    return model_of(series, parse_tracking_noise(spec), observed, estimate_level)


def model_of(data, spec: NoiseSpec, observed: str, level) -> NoiseModel:
    """The :class:`NoiseModel` of ``data`` (a series, or the chunked fit's stream: its ``dt``
    and ``velocity_unit``) with its ``observed`` quantity, under the parsed ``spec``;
    ``level(data)`` the estimate (:func:`estimate_level`'s record) when the spec says auto."""
    shape = noise_shape(observed, data.dt)
    vunit = data.velocity_unit
    unit = vunit.split("/")[0] if observed == "position" and "/" in vunit else vunit
    if spec.mode == "none":
        return NoiseModel(observed, "none", 0.0, 0.0, unit, shape, {"spec": "none"})
    if spec.mode == "given":
        sigma, unit = given_sigma(spec, data, observed)
        return NoiseModel(observed, "given", sigma, 0.0, unit, shape,
                          {"spec": spec.text(), "variance_se": 0.0})
    est = level(data)
    var, se = est["variance"], est["variance_se"]
    sigma = math.sqrt(max(var, 0.0))
    sigma_se = 0.5 * se / sigma if sigma > 0 else math.sqrt(max(se, 0.0))
    details = {"spec": "auto", "estimator": METHOD, "variance_raw": var, "variance_se": se,
               "segments": est["segments"], "segment": est["segment"]}
    return NoiseModel(observed, "estimated", sigma, sigma_se, unit, shape, details)
