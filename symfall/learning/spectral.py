r"""What the recursion's likelihood reads of a series: its periodogram by blocks.

A trajectory of velocity samples one step apart is cut into blocks of at most :data:`BLOCK`
samples (:func:`blocks`); each block, demeaned, gives its periodogram I(ω_k) = |Σ x_n
e^{−iω_k n}|²/(2π m) at its Fourier frequencies 0 < ω_k < π, and the blocks of one length are
averaged (:class:`SpectralSums`, block by block, for a series held in memory or read in chunks
alike).  :class:`SpectralData` holds the averaged ordinates with their weights, the tracking
noise's spectral shape N(ω) and the signal's filter F(ω) of the way the motion was read
(:data:`MEASUREMENTS`; the model: :mod:`symfall.learning.likelihood`), and the moments of λ.
Frequencies in rad per step, velocities in the data's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SymfallError

__all__ = ["MEASUREMENTS", "MIN_SAMPLES", "BAND", "BLOCK", "NYQUIST", "SpectralData", "SpectralSums",
           "blocks", "position_filter", "spectral_data"]

#: The ways a motion is read, as the likelihood models their noise (module docstring).
MEASUREMENTS: tuple[str, ...] = ("velocity", "position")
#: A trajectory needs this many samples to enter the likelihood.
MIN_SAMPLES = 16
#: The recursion's band is ω ≤ BAND·π; above it, the noise band (module docstring): below the
#: band estimator's 0.3π, so that the noise band is the frequencies where its signal model was
#: calibrated (tests/series), and above the motion's dynamics at any frame rate that resolves them.
BAND = 0.25

#: The longest block a trajectory enters the likelihood as [samples]: a longer one is cut into
#: P = ⌈m/BLOCK⌉ contiguous blocks of one length ⌊m/P⌋ (the last m − P⌊m/P⌋ < P samples left
#: out), whose periodograms share their frequencies, so that the sum of their likelihoods is
#: the likelihood of their averaged periodogram (Bartlett's) with weight P: the cost and the
#: memory are those of one block, for a series held in memory or read in chunks alike.
BLOCK = 1 << 16

#: The data's level at the Nyquist frequency (:attr:`SpectralData.nyquist_level`) is read on
#: ω ≥ NYQUIST·π, from Hann-tapered periodograms: the untapered one leaks a smooth motion's
#: low-frequency power up to π (its side lobes fall as 1/ω² only), the taper's fall far faster,
#: so the level is the data's own (measured on the two-state motion of tests/_motions.py, read
#: without noise: its velocity column 1.8e-5 cm²/s² untapered on ω ≥ 0.9π, 1.5e-5 tapered on
#: ω ≥ 0.99π; its positions differenced, whose spectrum vanishes at π, 6e-7 and 4e-10).
NYQUIST = 0.99


def blocks(m: int) -> list[tuple[int, int]]:
    """The blocks (start, stop) of a trajectory of ``m`` samples (:data:`BLOCK`)."""
    if m <= BLOCK:
        return [(0, m)]
    count = -(-m // BLOCK)
    size = m // count
    return [(i * size, (i + 1) * size) for i in range(count)]


@dataclass(frozen=True, eq=False)
class SpectralData:
    """What the likelihood reads of a series: the periodogram ordinates ``I`` at the
    frequencies ``w`` [rad per step] (averaged over the blocks that share them, ``W`` of them),
    the noise shape ``N`` (per unit σ²), the signal's filter ``F`` (what reading the motion does
    to the recursion's spectrum), and the moments of λ: ``dv2`` = E v'², ``var`` =
    E (v − v̄)² over the blocks' interior rows [velocity², step units], with the noise shape's
    ``s00`` = S_vv, ``s11`` = S_v'v'; ``n`` samples in ``blocks`` blocks; ``nyquist_level``:
    the data's 2πf near ω = π (the mean of the blocks' Hann-tapered 2πI on ω ≥
    :data:`NYQUIST`·π) [velocity²], what the forecast's filter needs there
    (:mod:`symfall.learning.kalman`)."""

    w: np.ndarray
    I: np.ndarray
    W: np.ndarray
    N: np.ndarray
    F: np.ndarray
    dv2: float
    var: float
    s00: float
    s11: float
    measurement: str
    n: int
    blocks: int
    nyquist_level: float = math.nan

    @property
    def low(self) -> np.ndarray:
        """The recursion's band, ω ≤ BAND·π (the rest is the noise band)."""
        return self.w <= BAND * math.pi

    @property
    def u(self) -> np.ndarray:
        """u = 2 − 2 cos ω."""
        return 2.0 - 2.0 * np.cos(self.w)

    @property
    def lam_raw(self) -> float:
        """λ of the observed moments, noise included [per step]."""
        return math.sqrt(self.dv2 / self.var)

    def noise_cap(self) -> float:
        """The largest σ² the moments allow (λ² stays finite and positive)."""
        return 0.999 * min(self.dv2 / self.s11 if self.s11 > 0 else math.inf,
                           self.var / self.s00 if self.s00 > 0 else math.inf)


class SpectralSums:
    """The sums :class:`SpectralData` is made of, block by block (:meth:`add`): for each block
    length the summed periodogram and the count, and the λ moments' sums."""

    def __init__(self):
        self.by_length: dict[int, list] = {}
        self.dv2 = self.dev2 = 0.0
        self.rows = self.n = self.count = 0
        self.top_sum = self.top_count = 0.0

    def add(self, x) -> None:
        """Add one block (velocity samples one step apart; shorter than :data:`MIN_SAMPLES`:
        left out)."""
        x = np.asarray(x, dtype=float)
        if x.size < MIN_SAMPLES:
            return
        x = x - x.mean()
        m = x.size
        k = np.arange(1, (m - 1) // 2 + 1)
        with np.errstate(over="ignore", invalid="ignore"):
            per = np.abs(np.fft.rfft(x)[k]) ** 2 / (2.0 * np.pi * m)
            self.dv2 += float(np.sum((0.5 * (x[2:] - x[:-2])) ** 2))
            self.dev2 += float(np.sum(x[1:-1] ** 2))
            hann = np.hanning(m)
            tapered = np.abs(np.fft.rfft(x * hann)[k]) ** 2 / float(np.sum(hann**2))
        top = 2.0 * np.pi * k / m >= NYQUIST * np.pi
        if not np.any(top):
            top = k == k[-1]  # a short block: its highest frequency
        self.top_sum += float(np.sum(tapered[top]))
        self.top_count += float(np.count_nonzero(top))
        slot = self.by_length.setdefault(m, [np.zeros(k.size), 0])
        slot[0] += per
        slot[1] += 1
        self.rows += m - 2
        self.n += m
        self.count += 1

    def data(self, dt: float, measurement: str) -> SpectralData:
        """The :class:`SpectralData` of the blocks added."""
        from ..series.noise import noise_shape

        if measurement not in MEASUREMENTS:
            raise SymfallError(f"unknown measurement {measurement!r}; choose one of "
                               f"{', '.join(MEASUREMENTS)}")
        if not self.by_length:
            raise SymfallError(f"the recursion's likelihood needs a trajectory of at least "
                               f"{MIN_SAMPLES} samples")
        ws, Is, Ws = [], [], []
        for m, (total, count) in sorted(self.by_length.items()):
            ws.append(2.0 * np.pi * np.arange(1, total.size + 1) / m)
            Is.append(total / count)
            Ws.append(np.full(total.size, float(count)))
        w, periodogram = np.concatenate(ws), np.concatenate(Is)
        var, dv2 = self.dev2 / self.rows, self.dv2 / self.rows
        if not (math.isfinite(var) and math.isfinite(dv2) and np.all(np.isfinite(periodogram))):
            raise SymfallError("the velocity's moments overflow double precision: rescale the "
                               "series (another unit)")
        if not (var > 0 and dv2 > 0):
            raise SymfallError("the velocity does not vary: the recursion's likelihood needs "
                               "motion")
        shape = noise_shape(measurement, dt)
        N = np.ones_like(w) if measurement == "velocity" else np.sin(w) ** 2 / dt**2
        F = np.ones_like(w) if measurement == "velocity" else position_filter(w)
        return SpectralData(w=w, I=periodogram, W=np.concatenate(Ws), N=N, F=F, dv2=dv2, var=var,
                            s00=float(shape[0, 0]), s11=float(shape[1, 1]),
                            measurement=measurement, n=self.n, blocks=self.count,
                            nyquist_level=self.top_sum / self.top_count)


def position_filter(w: np.ndarray) -> np.ndarray:
    """F(ω) = (sin ω/ω)² of a velocity read as the central difference of positions (module
    docstring)."""
    return np.sinc(w / np.pi) ** 2


def spectral_data(pieces, dt: float, measurement: str) -> SpectralData:
    """:class:`SpectralData` of the trajectories ``pieces`` (arrays of velocity samples, one
    step apart; ``dt`` [s] the step), each cut into :func:`blocks`, read as ``measurement``
    (:data:`MEASUREMENTS`)."""
    sums = SpectralSums()
    for x in pieces:
        x = np.asarray(x, dtype=float)
        for lo, hi in blocks(x.size):
            sums.add(x[lo:hi])
    return sums.data(dt, measurement)
