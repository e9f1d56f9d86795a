"""The tracker-style fixture files of tests/series/data/, generated from the synthetic benchmark.

Run ``python tests/series/_tracking_fixtures.py`` to (re)write them; the tests check that the
files on disk are exactly what :func:`fixtures` generates, and use the known velocities.

* ``tracker-t-y.csv``: Tracker export, a ``mass A`` line, ``t,y`` header, t [s], y [px] up.
* ``tracker-frame-y.csv``: the same layout with ``frame,y`` (50 frames/s).
* ``tracker-cm.txt``: Tracker's export once calibrated (a calibration stick in cm): a
  ``mass A`` line, tab-separated ``t x y``, t [s], x and y in cm with y up, and no unit anywhere.
* ``trackpy.csv``: ``DataFrame.to_csv`` of trackpy's linked features: unnamed index column,
  ``y,x,mass,size,ecc,signal,raw_mass,ep,frame,particle``, two particles interleaved by frame,
  y [px] pointing down, frames 100 and 101 of particle 0 missing.
* ``drops-ms.csv``: ``time_ms,v_cm_s,drop``: three drops one after another, each with a release
  transient v − A·exp(−t/τ) (A = 2 cm/s, τ = 0.3 s).

Positions are the trapezoidal integral of the benchmark's velocity v [cm/s], in pixels of
:data:`SCALE_CM` cm, so the central difference of the positions is exactly
(v_{n−1} + 2v_n + v_{n+1})/4 (up to the printed digits, :data:`Y_DECIMALS`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symfall.series.synthetic import BenchmarkParameters, generate_benchmark

#: The benchmark's motion without its generator's white noise: a tracker's files carry their
#: own noise (here only the printed digits'), never a velocity that is white at the frame rate.
MOTION = BenchmarkParameters(sigma_m=0.0)

DATA = Path(__file__).resolve().parent / "data"
FPS = 50
DT = 1.0 / FPS
SCALE_CM = 0.0125          # one pixel [cm]
Y_DECIMALS = 4             # positions printed to 1e-4 px
V_DECIMALS = 5             # velocities printed to 1e-5 cm/s
CM_DECIMALS = 6            # calibrated positions printed to 1e-6 cm
TRANSIENT_A = 2.0          # cm/s
TRANSIENT_TAU = 0.3        # s


def _fall(samples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(v [cm/s], fallen distance x [cm], trapezoidal) of a benchmark realisation."""
    v = generate_benchmark(samples=samples, seed=seed, params=MOTION).v
    x = np.concatenate([[0.0], np.cumsum(0.5 * DT * (v[1:] + v[:-1]))])
    return v, x


def central_truth(v: np.ndarray) -> np.ndarray:
    """The central difference of the trapezoidal positions [cm/s] at the interior samples."""
    return 0.25 * (v[:-2] + 2.0 * v[1:-1] + v[2:])


def _tracker(samples: int, seed: int, frames: bool) -> tuple[str, dict]:
    v, x = _fall(samples, seed)
    y = 4000.0 - x / SCALE_CM  # y up, px
    head = "frame,y" if frames else "t,y"
    rows = [f"{n},{yy:.{Y_DECIMALS}f}" if frames else f"{n * DT:.3f},{yy:.{Y_DECIMALS}f}"
            for n, yy in enumerate(y)]
    return "mass A\n" + head + "\n" + "\n".join(rows) + "\n", {"v": v}


def _tracker_cm(samples: int, seed: int) -> tuple[str, dict]:
    v, x = _fall(samples, seed)
    rng = np.random.default_rng(seed)
    y = 30.0 - x  # y up, cm
    rows = [f"{n * DT:.3f}\t{1.25 + 0.01 * rng.standard_normal():.{CM_DECIMALS}f}"
            f"\t{yy:.{CM_DECIMALS}f}" for n, yy in enumerate(y)]
    return "mass A\nt\tx\ty\n" + "\n".join(rows) + "\n", {"v": v}


def _trackpy(samples: int, seeds=(3, 4), missing=(100, 101)) -> tuple[str, dict]:
    rng = np.random.default_rng(11)
    falls = [_fall(samples, s) for s in seeds]
    lines = [",y,x,mass,size,ecc,signal,raw_mass,ep,frame,particle"]
    index = 0
    for frame in range(samples):
        for p, (v, x) in enumerate(falls):
            if p == 0 and frame in missing:
                continue
            y = 100.0 + 60.0 * p + x[frame] / SCALE_CM  # y down, px
            lines.append(f"{index},{y:.{Y_DECIMALS}f},{200 + 150 * p + rng.normal(0, 0.3):.4f},"
                         f"{rng.uniform(900, 1100):.1f},{rng.uniform(2.9, 3.1):.3f},"
                         f"{rng.uniform(0, 0.05):.3f},{rng.uniform(40, 60):.1f},"
                         f"{rng.uniform(9000, 11000):.0f},{rng.uniform(0.01, 0.02):.4f},{frame},{p}")
            index += 1
    return "\n".join(lines) + "\n", {"v": [v for v, _ in falls], "missing": missing}


def _drops_ms(samples: int, seeds=(5, 6, 7)) -> tuple[str, dict]:
    lines = ["time_ms,v_cm_s,drop"]
    truth = []
    for k, seed in enumerate(seeds):
        v = generate_benchmark(samples=samples, seed=seed, params=MOTION).v
        t = np.arange(samples) * DT
        vt = v - TRANSIENT_A * np.exp(-t / TRANSIENT_TAU)
        lines += [f"{20 * n},{vv:.{V_DECIMALS}f},{k + 1}" for n, vv in enumerate(vt)]
        truth.append(v)
    return "\n".join(lines) + "\n", {"v": truth}


def fixtures() -> dict[str, tuple[str, dict]]:
    """{file name: (text, truth)} of every fixture."""
    return {
        "tracker-t-y.csv": _tracker(600, 1, frames=False),
        "tracker-frame-y.csv": _tracker(600, 2, frames=True),
        "tracker-cm.txt": _tracker_cm(600, 8),
        "trackpy.csv": _trackpy(500),
        "drops-ms.csv": _drops_ms(750),
    }


if __name__ == "__main__":
    DATA.mkdir(exist_ok=True)
    for name, (text, _) in fixtures().items():
        (DATA / name).write_text(text)
        print(DATA / name, len(text), "bytes")
