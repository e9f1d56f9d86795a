r"""What a sweep shows: a progress line while it runs, a summary table when it ends.

:class:`symfall.sweep.progress.Progress` draws the progress line (done, running, failed,
remaining, the rate and the ETA); :func:`summary_table` groups the tasks by configuration
(every input but the seed) and gives, over the seeds of each, mean ± sd of the share of time
above the threshold, of the burst rate (per 1000 steps) and mean burst duration (steps), the
bursts robust to tracking noise that the report counts for the data
(:mod:`symfall.patterns.bursts`), and of W1 (velocity), and the mean wall time per task
(seconds).
"""

from __future__ import annotations

import json
import math
from typing import Mapping, Sequence

import numpy as np

from .spec import Task

__all__ = ["summary_table"]

#: The inputs that make a configuration (every input but the seed), in label order.
_CONFIG_COLUMNS = ("model", "family", "superposition", "supports", "modes", "midpoints",
                   "weight", "discretisation", "omega2", "lam", "c", "d",
                   "epsilon_override", "v0", "v1", "random_init", "steps", "burn_in",
                   "threshold_rule", "windows", "noise", "kappa")

_HEADER = ("configuration", "tasks", "ok", "failed", "share above", "bursts/1000 steps",
           "burst steps", "W1", "wall/task")


def _probe(task: Task) -> dict:
    """A task's input columns, with the ε override (if any) as ``epsilon_override``."""
    return dict(task.input_row(), epsilon_override=dict(task.overrides).get("epsilon"))


def _config_label(task: Task, varying: Sequence[str], common: Mapping[str, str]) -> str:
    """The configuration of a task: the inputs that vary in the sweep, less the usual values;
    the configuration of the usual values alone is labelled by them (never by nothing, which
    would read as "all tasks"); "all tasks" when nothing varies."""
    row = task.input_row()
    row["epsilon_override"] = dict(task.overrides).get("epsilon")
    parts, usual = [], []
    for name in varying:
        v = row.get(name)
        if v is None or v == "":
            continue
        if name in ("model", "family", "superposition"):
            parts.append(str(v))
            continue
        if name == "epsilon_override":
            text = f"epsilon={v:g}"
        else:
            text = f"{name}={v:g}" if isinstance(v, float) else f"{name}={v}"
        (usual if common.get(name) == json.dumps(v, default=str) else parts).append(text)
    return " ".join(parts) or " ".join(usual) or "all tasks"


def _mean_sd(values: Sequence[float]) -> str:
    """"mean ± sd" of the finite values (one value as it is; "n/a" when none)."""
    xs = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not xs:
        return "n/a"
    if len(xs) == 1:
        return f"{xs[0]:.4g}"
    return f"{np.mean(xs):.4g} ± {np.std(xs, ddof=1):.2g}"


def _varying(tasks: Sequence[Task]) -> tuple[list[str], dict[str, str]]:
    """The configuration inputs that differ between tasks, and each one's most common value."""
    probe = [_probe(t) for t in tasks]
    varying = []
    common: dict[str, str] = {}
    for name in _CONFIG_COLUMNS:
        values = [json.dumps(p.get(name), default=str) for p in probe]
        if len(set(values)) > 1:
            varying.append(name)
            common[name] = max(set(values), key=values.count)
    return varying, common


def _group_line(label: str, ts: Sequence[Task], rows: Mapping[str, Mapping]):
    """(the table line of one configuration, its ok rows, its failed count, its wall times)."""
    rs = [rows[t.key] for t in ts if t.key in rows]
    ok = [r for r in rs if r["status"] == "ok"]
    failed = sum(1 for r in rs if r["status"] != "ok")
    walls = [r["wall_s"] for r in rs if r.get("wall_s") is not None]
    line = (label, str(len(ts)), str(len(ok)), str(failed),
            _mean_sd([r["share_above"] for r in ok]),
            _mean_sd([r.get("burst_rate_per_1000_steps") for r in ok]),
            _mean_sd([r.get("burst_mean_duration_steps") for r in ok]),
            _mean_sd([r["w1"] for r in ok]),
            f"{np.mean(walls):.3g} s" if walls else "n/a")
    return line, ok, failed, walls


def _layout(shown: Sequence[tuple], more: int, total: tuple) -> str:
    """The table's text: the header, a rule, the lines, "… N more", the total."""
    table = [_HEADER, *shown, total]
    widths = [max(len(r[i]) for r in table) for i in range(len(_HEADER))]

    def fmt(r):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(r, widths))).rstrip()

    out = [fmt(_HEADER), "  ".join("-" * w for w in widths)]
    out += [fmt(r) for r in shown]
    if more:
        out.append(f"… {more} more configurations")
    out.append(fmt(total))
    return "\n".join(out)


def summary_table(tasks: Sequence[Task], rows: Mapping[str, Mapping], max_groups: int = 20) -> str:
    """A table of the sweep's results, one line per configuration (every input but the seed).

    Columns: tasks, ok, failed, and over the seeds of a configuration mean ± sd of the share of
    time above the threshold, of the robust burst rate (per 1000 steps) and mean duration
    (steps), and of W1 (velocity), and the mean wall time per task (s).  ``rows`` maps key → row (deduplicated results).
    """
    varying, common = _varying(tasks)
    groups: dict[str, list[Task]] = {}
    for t in tasks:
        groups.setdefault(_config_label(t, varying, common), []).append(t)
    lines = []
    total_ok = total_failed = 0
    walls_all = []
    for label, ts in groups.items():
        line, ok, failed, walls = _group_line(label, ts, rows)
        total_ok += len(ok)
        total_failed += failed
        walls_all.extend(walls)
        lines.append(line)
    shown = lines[:max_groups]
    total = ("total", str(len(tasks)), str(total_ok), str(total_failed), "", "", "", "",
             f"{np.mean(walls_all):.3g} s" if walls_all else "n/a")
    return _layout(shown, len(lines) - len(shown), total)
