"""A short benchmark series and a SoftLasso fitted to it, shared by the notebook API's tests."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

#: Samples of the test series: 2000 samples (40 s at dt = 0.02 s) fit in a fraction of a second.
SAMPLES = 2000


@pytest.fixture(scope="session")
def bench():
    """(t [s], v [cm/s]) of the synthetic benchmark (seed 2, whose 2000 samples the default fit,
    tracking noise estimated, makes admissible; seed 1's are not: with the noise 75 % of
    E v''², 2000 samples are few)."""
    from symfall.series.synthetic import generate_benchmark

    b = generate_benchmark(samples=SAMPLES, seed=2)
    return np.asarray(b.t, dtype=float), np.asarray(b.v, dtype=float)


@pytest.fixture(scope="session")
def fitted(bench):
    """SoftLasso() (the default method) fitted to the benchmark arrays."""
    import symfall

    t, v = bench
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return symfall.SoftLasso().fit(t, v, unit="cm/s")


@pytest.fixture
def csv_file(tmp_path, bench):
    """The benchmark series as a CSV file ``t,v`` with a units comment."""
    t, v = bench
    path = tmp_path / "drop.csv"
    rows = [f"{float(a)!r},{float(b)!r}" for a, b in zip(t, v)]
    lines = ["# units: t in s, v in cm/s", "t,v", *rows]
    path.write_text("\n".join(lines) + "\n")
    return path
