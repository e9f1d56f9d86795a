"""The one small default report that the report tests share (a report run is the suite's
costliest step): drawn by two worker processes, with its C (``--codegen``)."""

from __future__ import annotations

import pytest

#: Its settings: few replicates, short statistics runs (the tests that redraw it use the same).
SMALL = dict(replicates=99, stats_steps=4000, stats_runs=3, seed=7, codegen=True)


@pytest.fixture(scope="session")
def small_settings() -> dict:
    """:data:`SMALL`, for the tests that draw the same report again."""
    return dict(SMALL)


@pytest.fixture(scope="session")
def small_report(tmp_path_factory):
    """(folder, report.json content) of :data:`SMALL`, the figures drawn by two workers."""
    from symfall.report.pipeline import run_report
    from symfall.report.rendering import WORKERS_VARIABLE

    out = tmp_path_factory.mktemp("report") / "rep"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(WORKERS_VARIABLE, "2")
        result = run_report(out_dir=out, progress=False, **SMALL)
    return out, result
