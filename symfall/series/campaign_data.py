r"""An example campaign: the shipped benchmark and eleven SYNTHETIC series of other conditions.

``symfall data campaign -o DIR`` writes what a campaign needs to be tried end to end
(``symfall campaign DIR/campaign.toml -o RESULTS``): the shipped benchmark (3 mm ball, 60 mM) and
one series of the benchmark's generator (:mod:`symfall.series.synthetic`) for each other pair of
ball diameter (2.5, 3, 3.5 mm) and surfactant concentration (40, 60, 80, 100 mM), with a spec
naming each file's conditions.  How the conditions enter the generator (a caricature, as the
generator is): the two terminal velocities scale as the diameter squared (Stokes' law,
U_slow = 2.0 cm/s and U_fast = 7.3 cm/s at 3 mm), the wake structure builds up over a length
inversely proportional to the concentration (ℓ = 70 cm at 60 mM) and relaxes over a time
proportional to it (τ_v = 0.04 s at 60 mM); the tracking noise is the same camera's
(σ_m = 0.08 cm/s).  Each series has its own seed (:data:`FIRST_SEED` onwards).

Units: velocities in cm/s, time in s (50 frames/s), diameters in mm, concentrations in mM.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from .synthetic import (DEFAULT_SAMPLES, BenchmarkParameters, benchmark_csv_text,
                        benchmark_path, generate_benchmark)

__all__ = ["BALLS_MM", "CONCENTRATIONS_MM", "FIRST_SEED", "campaign_conditions",
           "condition_parameters", "campaign_spec", "write_campaign_example"]

#: The ball diameters [mm] and surfactant concentrations [mM] of the example.
BALLS_MM: tuple[float, ...] = (2.5, 3.0, 3.5)
CONCENTRATIONS_MM: tuple[int, ...] = (40, 60, 80, 100)
#: The benchmark's own conditions (its file stands for them).
BENCHMARK_CONDITIONS = (3.0, 60)
#: The seed of the first generated series (the next ones count on).
FIRST_SEED = 101


def campaign_conditions() -> list[tuple[float, int]]:
    """The (diameter [mm], concentration [mM]) of the generated series: every pair but the
    benchmark's."""
    return [(b, c) for b in BALLS_MM for c in CONCENTRATIONS_MM if (b, c) != BENCHMARK_CONDITIONS]


def condition_parameters(ball_mm: float, concentration_mM: float) -> BenchmarkParameters:
    """The generator's parameters at a diameter and concentration (module docstring)."""
    base = BenchmarkParameters()
    size = (ball_mm / BENCHMARK_CONDITIONS[0]) ** 2
    conc = concentration_mM / BENCHMARK_CONDITIONS[1]
    return dataclasses.replace(base, U_slow=base.U_slow * size, U_fast=base.U_fast * size,
                               build_length=base.build_length / conc, tau_v=base.tau_v * conc)


def _file_name(ball_mm: float, concentration_mM: int) -> str:
    return f"ball{ball_mm:g}mm-{concentration_mM}mM.csv"


def campaign_spec(samples: int = DEFAULT_SAMPLES) -> str:
    """The example's spec (TOML): the benchmark, then the generated series."""
    lines = ['title = "Example campaign: ball diameter and surfactant concentration"', "",
             "[defaults]", 'fluid = "CPyCl/NaSal (synthetic)"', "", "[[run]]",
             'data = "benchmark.csv"', f"ball_mm = {BENCHMARK_CONDITIONS[0]:g}",
             f"concentration_mM = {BENCHMARK_CONDITIONS[1]}", 'source = "shipped benchmark"']
    for i, (ball, conc) in enumerate(campaign_conditions()):
        lines += ["", "[[run]]", f'data = "{_file_name(ball, conc)}"', f"ball_mm = {ball:g}",
                  f"concentration_mM = {conc}",
                  f'source = "generated, seed {FIRST_SEED + i}, {samples} samples"']
    return "\n".join(lines) + "\n"


def write_campaign_example(folder: str | os.PathLike, samples: int = DEFAULT_SAMPLES) -> Path:
    """Write the example (``campaign.toml``, ``benchmark.csv`` and the generated series) as a
    symfall folder (:class:`symfall.folders.OutputFolder`: new, empty or an earlier example
    unchanged); returns the spec's path."""
    from ..folders import OutputFolder

    out = OutputFolder(folder)
    with out as staging:
        (staging / "benchmark.csv").write_bytes(benchmark_path().read_bytes())
        for i, (ball, conc) in enumerate(campaign_conditions()):
            series = generate_benchmark(samples, seed=FIRST_SEED + i,
                                        params=condition_parameters(ball, conc))
            (staging / _file_name(ball, conc)).write_text(benchmark_csv_text(series))
        (staging / "campaign.toml").write_text(campaign_spec(samples))
    return out.target / "campaign.toml"
