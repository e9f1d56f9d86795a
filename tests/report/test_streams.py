"""The report's random streams: one table (symfall.report.settings.STREAMS), one key per draw."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from symfall.report import settings
from symfall.report.settings import STREAMS, SUPERPOSITIONS, stream, stream_key

REPORT = Path(settings.__file__).resolve().parent


def test_only_the_table_makes_the_reports_seed_sequences():
    """No report module builds a SeedSequence or a default_rng of its own (a hand-numbered
    stream): each reads :func:`stream` of a name in the table."""
    bad = []
    for path in sorted(REPORT.glob("*.py")):
        if path.name == "settings.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call):
                name = ast.unparse(node.func).rsplit(".", 1)[-1]
                if name in ("SeedSequence", "default_rng") or any(k.arg == "spawn_key"
                                                                  for k in node.keywords):
                    bad.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert not bad, "\n".join(bad)


def _report_keys(runs: int = 8, figure_runs: int = 4) -> list[tuple[int, ...]]:
    """Every spawn key a default report draws from (a simulation's run j appends j)."""
    keys = [stream_key("scatter"), stream_key("bootstrap")]
    for *_, figure in SUPERPOSITIONS:
        keys += [stream_key("figure", figure, j) for j in range(figure_runs)]
    keys += [stream_key("figure", 10)] + [stream_key("figure", 10, j) for j in range(9)]
    keys.append(stream_key("refit"))
    keys += [stream_key("validation", k, i, j) for k in range(2) for i in range(8) for j in range(4)]
    keys.append(stream_key("figure", 11, 0))
    for i in range(len(SUPERPOSITIONS)):
        keys += [stream_key("patterns", i, j) for j in range(runs)]
        keys += [stream_key("initial_values", i, j, r) for j in range(10) for r in range(32)]
        keys += [stream_key("bursts", i, j) for j in range(runs)]
        # the tracking noise read onto section 8's iid and regime-switching runs, section 6's
        keys += [stream_key("observation", w, i) for w in (0, 1, 3)]
    keys += [stream_key("observation", 2, k, i) for k in range(3) for i in range(8)]
    return keys


def test_every_draw_of_the_report_has_its_own_stream():
    keys = _report_keys()
    assert len(keys) == len(set(keys))
    assert {name for name in STREAMS} == {"scatter", "bootstrap", "figure", "patterns",
                                          "initial_values", "bursts", "refit", "validation",
                                          "observation"}


def test_the_stream_numbers_are_the_ones_the_reports_numbers_were_drawn_with():
    """Fixed: changing one changes the report (reports/default is drawn with these)."""
    assert [STREAMS[n][0] for n in ("scatter", "bootstrap", "figure", "patterns",
                                    "initial_values", "bursts")] == [(), (0,), (), (12,), (13,),
                                                                     (14,)]
    assert stream(2026, "patterns", 3).spawn_key == (12, 3)
    assert np.random.Generator(np.random.PCG64(stream(5, "scatter"))).random() == \
        np.random.default_rng(5).random()
