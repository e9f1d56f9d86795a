"""Drops tracked by real trackpy: a rendered video of drops one after another, ``tp.batch`` and
``tp.link``, saved with ``DataFrame.to_csv`` as a trackpy user saves it.

The video: ``drops`` balls released one after another down the same tube, each visible for
``frames`` frames, with ``gap`` empty frames between two drops; the frame number counts on
across the video (trackpy's way), so the time never goes back and only the ``particle`` column
tells the drops apart.  Each ball is a Gaussian spot (σ = 2 px) on a noisy background; its
fall is the trapezoidal integral of a known velocity: the synthetic benchmark's bursty
velocity (its generator's own white noise off: the only noise is the tracking's) times :data:`SPEED` (mean about 0.43 cm/s, the trial's), started from rest with the
release transient 1 − exp(−t/τ), in pixels of :data:`SCALE_CM` cm (y down, as trackpy's
images).  At release the ball hardly moves, so tracking noise makes its first steps go back
and forth.

Run ``python tests/series/_trackpy_video.py`` to (re)write ``data/trackpy-video.csv`` (needs
trackpy); :func:`truth` gives the known velocities without trackpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symfall.series.synthetic import BenchmarkParameters, generate_benchmark

DATA = Path(__file__).resolve().parent / "data"
FILE = DATA / "trackpy-video.csv"
FPS = 50
DT = 1.0 / FPS
SCALE_CM = 0.0125          # one pixel [cm] (the README's trackpy example)
SPEED = 0.2                # the benchmark's velocity scaled to the trial's drops
TAU_S = 0.4                # release transient [s]
SEEDS = (21, 22, 23)       # one benchmark realisation per drop
#: The committed video: three drops of 300 frames, 30 empty frames between two.
DROPS, FRAMES, GAP = 3, 300, 30
_WIDTH, _TOP, _X = 40, 12.0, 20.0  # image width [px], the ball's start (y, x) [px]
_SIGMA_PX, _PEAK, _NOISE = 2.0, 120.0, 12.0


def velocity(seed: int, frames: int) -> np.ndarray:
    """The known velocity [cm/s] of one drop at its ``frames`` frames."""
    v = SPEED * generate_benchmark(samples=max(frames, 100), seed=seed,
                                   params=BenchmarkParameters(sigma_m=0.0)).v[:frames]
    return v * (1.0 - np.exp(-np.arange(frames) * DT / TAU_S))


def fall_px(v: np.ndarray) -> np.ndarray:
    """The fallen distance [px] at each frame: the trapezoidal integral of ``v``."""
    return np.concatenate([[0.0], np.cumsum(0.5 * DT * (v[1:] + v[:-1]))]) / SCALE_CM


def truth(drops: int = DROPS, frames: int = FRAMES) -> list[np.ndarray]:
    """The central difference of each drop's true positions [cm/s], at its interior frames:
    what the velocity read from the tracked positions must come close to."""
    out = []
    for seed in SEEDS[:drops]:
        v = velocity(seed, frames)
        out.append(0.25 * (v[:-2] + 2.0 * v[1:-1] + v[2:]))
    return out


def first_frames(drops: int = DROPS, frames: int = FRAMES, gap: int = GAP) -> list[int]:
    """The video frame at which each drop appears."""
    return [k * (frames + gap) for k in range(drops)]


def render(drops: int = DROPS, frames: int = FRAMES, gap: int = GAP, seed: int = 0):
    """The video, a list of uint8 images (rows: y down, columns: x)."""
    rng = np.random.default_rng(seed)
    falls = [fall_px(velocity(s, frames)) for s in SEEDS[:drops]]
    height = int(_TOP + max(f[-1] for f in falls) + 3 * _TOP)
    yy, xx = np.mgrid[0:height, 0:_WIDTH]
    video = []
    for k, fall in enumerate(falls):
        for n in range(frames + (gap if k < drops - 1 else 0)):
            img = rng.normal(10.0, _NOISE, (height, _WIDTH))
            if n < frames:
                r2 = (yy - _TOP - fall[n]) ** 2 + (xx - _X) ** 2
                img += _PEAK * np.exp(-r2 / (2 * _SIGMA_PX ** 2))
            video.append(np.clip(img, 0, 255).astype(np.uint8))
    return video


def track(video):
    """trackpy's linked features of ``video`` (``tp.batch``, ``tp.link``), as a user gets them."""
    import warnings

    import trackpy as tp

    tp.quiet()
    with warnings.catch_warnings():  # "No maxima survived" on the empty frames between two
        warnings.simplefilter("ignore")  # drops, and trackpy's own pandas deprecations
        features = tp.batch(video, diameter=9, minmass=300, processes=1)
        return tp.link(features, search_range=4, memory=3)


def tracked_csv(drops: int = DROPS, frames: int = FRAMES, gap: int = GAP) -> str:
    """``tp.link(tp.batch(video))`` of the rendered video, as ``DataFrame.to_csv`` writes it."""
    return track(render(drops, frames, gap)).to_csv()


if __name__ == "__main__":
    DATA.mkdir(exist_ok=True)
    FILE.write_text(tracked_csv())
    print(FILE, FILE.stat().st_size, "bytes")
