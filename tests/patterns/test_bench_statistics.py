"""A smoke test of ``symfall bench statistics`` at tiny sizes (figures printed, never asserted)."""

from __future__ import annotations

import json

from symfall.cli import main


def test_bench_statistics_prints_each_figure_beside_its_baseline(capsys):
    assert main(["bench", "statistics", "--steps", "1000", "--repeat", "1", "--json"]) == 0
    (result,) = json.loads(capsys.readouterr().out)
    figures = result["figures"]
    for name in ("bare simulation (c kernel)", "sweep task statistics, fused",
                 "sweep task / bare simulation", "pattern_statistics, C pass",
                 "pattern_statistics, Python reference"):
        assert figures[name] > 0, name
    assert set(result["targets"]) == {"sweep task with full statistics",
                                      "pattern_statistics on an array"}
    assert any("load average" in note for note in result["notes"])


def test_an_unknown_benchmark_is_one_error_line(capsys):
    assert main(["bench", "nonesuch"]) == 2
    assert "unknown benchmark nonesuch" in capsys.readouterr().err
