r"""The tracking-noise model of a series read in chunks (:mod:`symfall.series.streaming`).

The estimate of :mod:`symfall.series.noise`, accumulated over chunks: the same Hann segments of
the second differences (their length and their place in the trajectory follow from its length
alone), and from them the sum S₁ of the segments' band periodograms and the sum S₂ of their
outer products.  The mean periodogram is S₁/M, the band filter h follows from it as in the
one-shot estimate (:func:`~symfall.series.noise.band_filter`), and σ̂² = h·S₁/M with standard
error sqrt((hᵀS₂h − M σ̂⁴)/(M − 1))/√M: the one-shot mean and standard deviation of z_s = h·P_s,
by their sums (equal to rounding).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError
from .noise import (MIN_COVER, MIN_SEGMENTS, SEGMENTS, NoiseModel, band_design,
                    band_filter, model_of, parse_tracking_noise)

__all__ = ["segment_length", "stream_level", "stream_noise_model"]

#: Segments transformed at a time.
_SEGMENTS_PER_CHUNK = 1 << 14


def segment_length(sizes) -> int:
    """The segment length the one-shot estimate chooses for trajectories of ``sizes`` samples:
    the first of :data:`SEGMENTS` whose segments cover 75 % of the second differences with at
    least 8 segments, else the one covering the most."""
    total = sum(max(m - 2, 0) for m in sizes)
    options = []
    for length in SEGMENTS:
        count = sum(max(m - 2, 0) // length for m in sizes)
        options.append((count * length, count, length))
    good = [o for o in options if o[0] >= MIN_COVER * total and o[1] >= MIN_SEGMENTS]
    cover, count, length = good[0] if good else max(options, key=lambda o: o[0])
    if count < 2:
        raise SymfallError(
            f"the tracking noise cannot be estimated: it needs trajectories of at least "
            f"{2 * SEGMENTS[-1] + 2} samples, the longest has {max(sizes, default=0)}; give its "
            "level (--tracking-noise 0.3px, from a recording of a still ball) or none")
    return length


def stream_level(stream) -> dict:
    """σ̂², its standard error and the segments (:func:`symfall.series.noise.estimate_level`'s
    keys) of a :class:`~symfall.series.streaming.SeriesStream`, in chunks of segments."""
    m = stream.n
    length = segment_length([m])
    count = (m - 2) // length
    first = (m - 2 - count * length) // 2  # the segments centred in the trajectory
    taper = np.hanning(length + 2)[1:-1]
    k, design = band_design(length, "velocity")
    s1, s2 = np.zeros(k.size), np.zeros((k.size, k.size))
    for i0 in range(0, count, _SEGMENTS_PER_CHUNK):
        i1 = min(count, i0 + _SEGMENTS_PER_CHUNK)
        y = stream.read(first + i0 * length, first + i1 * length + 2)
        d = y[2:] - 2.0 * y[1:-1] + y[:-2]
        seg = d.reshape(i1 - i0, length)
        with np.errstate(over="ignore", invalid="ignore"):
            spec = np.abs(np.fft.rfft(seg * taper, axis=1)[:, k]) ** 2 / np.dot(taper, taper)
        s1 += spec.sum(axis=0)
        s2 += spec.T @ spec
    mean = s1 / count
    if not (np.all(np.isfinite(mean)) and float(mean.max()) > 0):
        raise SymfallError("the tracking-noise estimate overflows (the second differences' "
                           "spectrum is not finite: velocities too large for double precision, "
                           "or none vary): rescale the series (another unit)")
    h = band_filter(design, mean)
    zbar = float(h @ mean)
    var_z = max(float(h @ s2 @ h) - count * zbar * zbar, 0.0) / (count - 1)
    return {"observed": "velocity", "variance": zbar,
            "variance_se": math.sqrt(var_z) / math.sqrt(count), "segments": int(count),
            "segment": int(length)}


def stream_noise_model(stream, spec) -> NoiseModel:
    """The :class:`~symfall.series.noise.NoiseModel` of a stream under ``spec``, as
    :func:`symfall.series.noise.noise_model` makes it for the series in memory."""
    return model_of(stream, parse_tracking_noise(spec), "velocity", stream_level)
