"""The sweep's summary table: one line per configuration, mean ± sd over its seeds of the
share above, the robust burst rate and duration (the report's statistic), W1, the wall time."""

from __future__ import annotations

import json

import numpy as np

from _sim_models import make_model

import symfall.sweep as sw
from symfall.sweep.results_table import summary_table


def test_the_table_gives_each_configurations_robust_bursts_over_its_seeds(tmp_path):
    (tmp_path / "m.json").write_text(json.dumps(make_model("uniform")))
    doc = {"grid": [{"model": "m.json", "family": "uniform", "seed": [1, 2, 3],
                     "steps": [1000, 2000]}]}
    tasks = sw.parse_spec(doc, tmp_path).tasks
    rows = {}
    for i, t in enumerate(tasks):
        rows[t.key] = {"status": "ok" if i != 5 else "failed", "share_above": 0.1,
                       "burst_rate_per_1000_steps": float(t.seed),
                       "burst_mean_duration_steps": 10.0 * t.steps / 1000,
                       "excursion_rate_per_1000_steps": 99.0, "w1": 0.5, "wall_s": 0.25}
    text = summary_table(tasks, rows)
    lines = text.splitlines()
    assert lines[0].split()[4:] == ["share", "above", "bursts/1000", "steps", "burst", "steps",
                                    "W1", "wall/task"]
    by_steps = {t.steps: [] for t in tasks}
    for t in tasks:
        by_steps[t.steps].append(t)
    body = [ln for ln in lines[2:] if ln.startswith("steps=")]
    assert len(body) == 2, text
    first = next(ln for ln in body if ln.startswith("steps=1000"))
    sd = np.std([1.0, 2.0, 3.0], ddof=1)
    assert f"2 ± {sd:.2g}" in first and " 10 " in f" {first} " and "99" not in first
    second = next(ln for ln in body if ln.startswith("steps=2000"))
    assert "1.5 ± 0.71" in second and " 20 " in f" {second} "  # (the failed task left out)
    assert lines[-1].split()[:4] == ["total", "6", "5", "1"] and lines[-1].endswith("0.25 s")
