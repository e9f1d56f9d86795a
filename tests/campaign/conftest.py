"""Fixtures of the campaign tests: a small example campaign (the generated series of
``symfall data campaign``, 6000 samples each) and a local Dask cluster of two workers."""

from __future__ import annotations

from pathlib import Path

import pytest

from symfall.series.campaign_data import write_campaign_example


@pytest.fixture(scope="session")
def example(tmp_path_factory) -> Path:
    """The example campaign's folder, its series of 6000 samples (read-only: copy to change)."""
    folder = tmp_path_factory.mktemp("example") / "data"
    write_campaign_example(folder, 6000)
    return folder


@pytest.fixture(scope="module")
def client():
    """A local cluster of two single-threaded worker processes."""
    import distributed

    from symfall.sweep.driver import local_cluster

    cluster = local_cluster(2)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()
