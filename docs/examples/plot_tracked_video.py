"""
From a tracked video to a report
================================

A sphere falls through a wormlike micellar solution, twice, filmed at 50 frames/s; trackpy
finds the ball in each frame and links the positions into trajectories, one ``particle`` a
drop.  This example renders such a video (a Gaussian spot falling with a known bursty
velocity, on a noisy background), tracks it with trackpy as a user does, and then takes
symfall's way: ``inspect`` what would be read, ``fit`` the model, ``simulate`` it and make the
``report``.  Positions are in pixels of 0.0125 cm, y pointing down, as trackpy's images.
"""

# %%
# The video and trackpy
# ---------------------
# Two drops of 400 frames, 30 empty frames between them; the frame number counts on across
# the video, so only trackpy's ``particle`` column tells the drops apart.
import atexit
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import trackpy as tp

from symfall.series.synthetic import BenchmarkParameters, generate_benchmark

FPS, SCALE_CM, FRAMES, GAP = 50, 0.0125, 400, 30
rng = np.random.default_rng(0)


def fall_px(seed):
    """The fallen distance [px] of one drop at each frame, from a known velocity [cm/s]."""
    v = 0.2 * generate_benchmark(samples=FRAMES, seed=seed,
                                 params=BenchmarkParameters(sigma_m=0.0)).v
    v *= 1.0 - np.exp(-np.arange(FRAMES) / FPS / 0.4)           # released from rest
    return np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / FPS)]) / SCALE_CM


falls = [fall_px(seed) for seed in (21, 22)]
height = int(12 + max(f[-1] for f in falls) + 36)
yy, xx = np.mgrid[0:height, 0:40]
video = []
for k, fall in enumerate(falls):
    for n in range(FRAMES + (GAP if k == 0 else 0)):
        img = rng.normal(10.0, 12.0, (height, 40))
        if n < FRAMES:
            img += 120.0 * np.exp(-((yy - 12 - fall[n]) ** 2 + (xx - 20) ** 2) / 8.0)
        video.append(np.clip(img, 0, 255).astype(np.uint8))

tp.quiet()
with warnings.catch_warnings():          # "No maxima survived" on the empty frames
    warnings.simplefilter("ignore")
    tracks = tp.link(tp.batch(video, diameter=9, minmass=300, processes=1),
                     search_range=4, memory=3)
work = Path(tempfile.mkdtemp(prefix="symfall-gallery-"))
atexit.register(shutil.rmtree, work, ignore_errors=True)  # the example leaves nothing
csv = work / "tracks.csv"
tracks.to_csv(csv)                        # as a trackpy user saves it
print(tracks.groupby("particle").size())

# %%
# What would be read: ``inspect``
# -------------------------------
# The same reading options as the fit: the position column, the frame rate and one pixel's
# length.  The command line is ``symfall inspect tracks.csv --position-col y --fps 50
# --scale 0.0125cm --plot tracks.png``.
import symfall

reading = dict(position_col="y", fps=FPS, scale=f"{SCALE_CM}cm", trim="auto")
with warnings.catch_warnings():
    warnings.simplefilter("ignore")       # the index column and the sign, said on stderr
    seen = symfall.inspect_series(str(csv), **reading)
print(seen.as_text())
seen.figure()

# %%
# The fit: the recursion fitted by its likelihood
# -----------------------------------------------
# ``symfall.SoftLasso`` takes the same options by the same names (``symfall fit tracks.csv
# --position-col y --fps 50 --scale 0.0125cm --trim auto -o model.json``).  Its summary starts
# with the headline: what the data determine, with 95 % intervals.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    est = symfall.SoftLasso(replicates=50).fit(str(csv), **reading)
print(est.summary())

# %%
# Simulate it
# -----------
# The recursion (newmain) driven by the moment-matched uniform superposition of the two
# parts, in the data's unit, one value a step.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    sim = est.simulate(5000, seed=1, family="uniform")
print(f"simulated mean {sim.mean():.4g} {est.velocity_unit_}, the data's "
      f"{est.params_['vbar']:.4g}")
est.plot()

# %%
# The report
# ----------
# ``symfall report --data tracks.csv --position-col y --fps 50 --scale 0.0125cm --trim auto``
# does all of the above and more; small settings here (two figures, short statistics).
from symfall.cli import main

status = main(["--quiet", "report", "--data", str(csv), "--position-col", "y",
               "--fps", str(FPS), "--scale", f"{SCALE_CM}cm", "--trim", "auto",
               "--replicates", "50", "--stats-steps", "2000", "--stats-runs", "2",
               "--figures", "1,12", "-o", str(work / "report")])
head = (work / "report" / "report.md").read_text().split("## 1.")[0]
print(status)
print(head)
