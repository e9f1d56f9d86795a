"""Every run that ends has a record: a NaN or infinite statistic is an empty cell (the record of
a short series, whose out-of-sample gap distances are NaN, used to end the campaign with
"Out of range float values are not JSON compliant" and no record, so every rerun crashed
again); a record that cannot be written as it is becomes a ``failed`` record saying why."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _campaigns import SMALL
from symfall.campaign.driver import _write
from symfall.campaign.folder import CampaignFolder, plain_row, record_bytes
from symfall.campaign.rows import COLUMNS
from symfall.campaign.spec import parse_runs
from symfall.campaign.task import run_one
from symfall.series.synthetic import benchmark_path
from symfall.sweep.rows import one_line

_FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(width=32, allow_nan=True).map(np.float32),
                   st.floats(allow_nan=True, allow_infinity=True).map(np.float64))
_VALUE = st.one_of(_FLOAT, st.none(), st.booleans(), st.integers(-2**63, 2**63 - 1),
                   st.integers(-2**63, 2**63 - 1).map(np.int64), st.text(max_size=20),
                   st.booleans().map(np.bool_))


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from([n for n, _ in COLUMNS]), _VALUE))
def test_every_value_a_row_can_hold_reaches_its_record_and_reads_back(row):
    data = record_bytes("a" * 64, row, None)
    back = json.loads(data)["row"]
    assert set(back) == set(row)
    for k, v in row.items():
        got = back[k]
        if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            assert got is None, k  # an empty cell, as the table shows it
        elif isinstance(v, (float, np.floating)):
            assert got == float(v), k
        elif v is not None and not isinstance(v, str):
            assert got == v.item() if hasattr(v, "item") else got == v, k


def test_a_short_series_whose_statistics_are_nan_gets_its_record(tmp_path):
    """The first 400 rows of the benchmark: its out-of-sample burst and gap distances are NaN
    (no burst in the held-out 30 %; with the paper's estimator the first 311 rows did it)."""
    lines = benchmark_path().read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line[:1].isdigit())
    (tmp_path / "short.csv").write_text("\n".join(lines[:first + 400]) + "\n")
    spec = parse_runs([{"data": "short.csv", **SMALL}], {}, tmp_path, "spec")
    record = run_one(spec.runs[0])
    nan = [k for k, v in record["row"].items() if isinstance(v, float) and not math.isfinite(v)]
    assert nan, "the case is gone: the short series has no NaN statistic any more"
    with CampaignFolder(tmp_path / "out", keys=[spec.runs[0].key]) as folder:
        folder.write_record(spec.runs[0].key, record["row"], record["model"])
        row = folder.records()[spec.runs[0].key]["row"]
    assert all(row[k] is None for k in nan) and row["status"] == record["row"]["status"]


def test_a_record_that_cannot_be_written_as_it_is_is_a_failed_record_saying_why(tmp_path):
    spec = parse_runs([{"data": str(benchmark_path()), **SMALL}], {}, tmp_path, "spec")
    run = spec.runs[0]
    record = {"row": {"status": "ok", "omega2": 0.1}, "model": {"params": {"x": math.nan}}}
    with CampaignFolder(tmp_path / "out", keys=[run.key]) as folder:
        kept = _write(folder, run, record, one_line)
        on_disk = folder.records()[run.key]
    assert kept["row"]["status"] == on_disk["row"]["status"] == "failed"
    assert on_disk["row"]["error"].startswith("its record cannot be written:")
    assert on_disk["model"] is None and on_disk["row"]["name"] == run.name


@pytest.mark.parametrize("row", [{"x": math.inf}, {"x": [math.nan, 1.0]},
                                 {"x": {"y": -math.inf}}, {"x": np.array([1.0, np.nan])}])
def test_plain_row_makes_every_value_json_own(row):
    json.dumps(plain_row(row), allow_nan=False)
