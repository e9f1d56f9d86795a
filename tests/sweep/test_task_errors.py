"""What a row says when its task did not come back: the error Dask gives, not its wrapping.

Dask's ``as_completed(with_results=True, raise_errors=False)`` yields an erred task's result as
the triple (type, exception, traceback); a lost run's row once said "unexpected result tuple"
(seen once in a 1000-run campaign on two workers) instead of the error."""

from __future__ import annotations

import distributed
import pytest

from symfall.sweep.rows import one_line, task_error


def _boom(x):
    raise ValueError(f"boom {x}")


def test_an_erred_task_gives_its_own_error_through_as_completed():
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=None) as client:
        futures = [client.submit(_boom, 1, pure=False), client.submit(abs, -2, pure=False)]
        got = {}
        for fut, result in distributed.as_completed(futures, with_results=True,
                                                    raise_errors=False):
            got[fut.status] = result
    assert got["finished"] == 2
    assert one_line(task_error(got["error"])) == "ValueError: boom 1"


class _Worker:
    address = "tcp://127.0.0.1:1"


@pytest.mark.parametrize("result, text", [
    ((distributed.KilledWorker, distributed.KilledWorker("task", _Worker(), 3), None),
     "KilledWorker: Attempted to run task"),
    ((RuntimeError, RuntimeError("lost"), None), "RuntimeError: lost"),
    ("something else", "RuntimeError: unexpected result str"),
    ((1, 2, 3), "RuntimeError: unexpected result tuple"),
])
def test_every_other_result_is_named(result, text):
    assert one_line(task_error(result)).startswith(text)


def test_a_campaign_run_lost_this_way_says_why(tmp_path):
    from symfall.campaign.driver import _lost  # the campaign's record of a lost run
    from symfall.campaign.spec import campaign_from_table

    (tmp_path / "a.csv").write_text("t,v\n0,1\n0.01,1.1\n")
    run = campaign_from_table([{"data": "a.csv"}], base=tmp_path).runs[0]
    record = _lost(run, (ValueError, ValueError("boom"), None), one_line)
    assert record["row"]["status"] == "failed"
    assert record["row"]["error"] == "ValueError: boom"
