r"""A sweep's results row: its columns (:data:`COLUMNS`), the row of a task that ran or
failed, and the rules that keep one row per task key (:func:`dedupe`).

Units: velocities in the model's unit, ω² per step², λ per step, durations in steps, rates per
1000 steps, ``wall_s`` in seconds.
"""

from __future__ import annotations

import math
import time
from datetime import datetime, timezone
from typing import Any, Iterable, Mapping

from ..errors import SymfallError
from .values import MAX_LAG

__all__ = ["COLUMNS", "COLUMN_NAMES", "clean_row", "dedupe", "one_line", "task_error", "now",
           "failed_row", "ok_row"]

#: The columns of a results row, in order, with their type (str, float, int, bool); every
#: column may be empty (null).  Units: velocities in the model's unit, ω² per step², λ per
#: step, durations in steps, rates per 1000 steps, wall_s in seconds.
COLUMNS: tuple[tuple[str, str], ...] = (
    ("key", "str"), ("status", "str"), ("error", "str"),
    # inputs
    ("model", "str"), ("model_sha256", "str"), ("family", "str"), ("superposition", "str"),
    ("supports", "str"), ("modes", "str"), ("midpoints", "str"), ("weight", "float"),
    ("discretisation", "str"), ("overrides", "str"),
    ("omega2", "float"), ("lam", "float"), ("c", "float"), ("d", "float"),
    ("v0", "float"), ("v1", "float"), ("random_init", "bool"), ("seed", "int"),
    ("steps", "int"), ("burn_in", "int"), ("threshold_rule", "str"), ("windows", "int"),
    ("noise", "str"), ("kappa", "float"),
    # derived parameters
    ("vbar", "float"), ("sigma2", "float"), ("k2", "float"), ("epsilon", "float"),
    ("epsilon_source", "str"), ("spectral_radius", "float"),
    # pattern statistics
    ("threshold", "float"), ("mean", "float"), ("variance", "float"),
    *((f"acf_{k}", "float") for k in range(1, MAX_LAG + 1)),
    ("share_above", "float"), ("excursions", "int"),
    ("excursion_rate_per_1000_steps", "float"), ("excursion_mean_duration_steps", "float"),
    ("burst_rate_per_1000_steps", "float"), ("burst_mean_duration_steps", "float"),
    ("burst_share", "float"), ("burst_band", "float"), ("burst_min_dwell", "int"),
    ("w1", "float"), ("w1_bin_width", "float"),
    ("window_spread_mean", "float"), ("window_spread_variance", "float"),
    ("window_spread_share_above", "float"),
    # bookkeeping
    ("wall_s", "float"), ("worker", "str"), ("finished_at", "str"), ("symfall_version", "str"),
)
#: The column names, in order (the CSV header, the Parquet schema's names).
COLUMN_NAMES = tuple(name for name, _ in COLUMNS)

#: The derived parameters a row takes from the task's setup (:func:`ok_row`).
_DERIVED = ("omega2", "lam", "c", "d", "vbar", "sigma2", "k2", "epsilon", "epsilon_source",
            "spectral_radius")


def clean_row(row: Mapping[str, Any]) -> dict:
    """A row with exactly :data:`COLUMNS`, each value of its column's type (or None)."""
    out = {}
    for name, kind in COLUMNS:
        v = row.get(name)
        if v is None:
            out[name] = None
        elif kind == "float":
            x = float(v)
            out[name] = x if math.isfinite(x) else None
        elif kind == "int":
            out[name] = int(v)
        elif kind == "bool":
            out[name] = bool(v)
        else:
            out[name] = str(v)
    return out


def dedupe(rows: Iterable[Mapping[str, Any]]) -> list[dict]:
    """One row per key: an ``ok`` row if there is one, else the latest; first-seen key order."""
    best: dict[str, dict] = {}
    for row in rows:
        key = row["key"]
        old = best.get(key)
        if old is None:
            best[key] = dict(row)
        elif old["status"] != "ok" and (
                row["status"] == "ok" or (row["finished_at"] or "") >= (old["finished_at"] or "")):
            best[key] = dict(row)
    return list(best.values())


def one_line(exc: BaseException) -> str:
    """An exception as one line: a SymfallError's message, else "Type: message"."""
    text = " ".join(str(exc).split())
    if isinstance(exc, SymfallError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def task_error(result) -> BaseException:
    """Why a task's ``result`` (as Dask's ``as_completed(with_results=True,
    raise_errors=False)`` yields it) is not the task's return value: an erred task comes back as
    the triple (type, exception, traceback), a cancelled one as the CancelledError; the
    exception itself (KilledWorker when its workers died, the task's own error), or a
    RuntimeError naming what came back instead."""
    if isinstance(result, BaseException):
        return result
    if isinstance(result, tuple) and len(result) == 3 and isinstance(result[1], BaseException):
        return result[1]
    return RuntimeError(f"unexpected result {type(result).__name__}")


def now() -> str:
    """The current UTC time, ISO 8601 to the millisecond (a row's ``finished_at``)."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _input_row(task) -> dict:
    """Every column empty but the task's inputs (:meth:`Task.input_row`)."""
    row = {name: None for name, _ in COLUMNS}
    row.update(task.input_row())
    return row


def failed_row(task, error: str, wall: float = 0.0, worker: str | None = None) -> dict:
    """The row of a task that failed: its inputs, ``status = "failed"`` and the ``error``."""
    from .. import __version__

    row = _input_row(task)
    row.update(status="failed", error=error, wall_s=float(wall), worker=worker,
               finished_at=now(), symfall_version=__version__)
    return row


def ok_row(task, info: Mapping[str, Any], v0: float, v1: float, stats: Mapping[str, Any],
           t0: float, worker: str) -> dict:
    """The row of a task that ran: inputs, derived parameters (``info``), the statistics.

    ``stats`` is :meth:`symfall.patterns.statistics.PatternStatistics.to_dict`; ``t0`` the
    :func:`time.perf_counter` when the task started (``wall_s`` in seconds).
    """
    from .. import __version__

    row = _input_row(task)
    row.update({k: info[k] for k in _DERIVED})
    row.update(v0=None if task.random_init else float(v0),
               v1=None if task.random_init else float(v1))
    d = stats
    row.update(
        threshold=d["threshold"], mean=d["mean"], variance=d["variance"],
        share_above=d["share_above"], excursions=d["excursions"],
        excursion_rate_per_1000_steps=d["excursion_rate_per_1000_steps"],
        excursion_mean_duration_steps=d["excursion_mean_duration_steps"],
        **{k: d.get(k) for k in ("burst_rate_per_1000_steps", "burst_mean_duration_steps",
                                 "burst_share", "burst_band", "burst_min_dwell")},
        w1=d["w1"], w1_bin_width=d["w1_bin_width"],
        window_spread_mean=d["window_spread"]["mean"],
        window_spread_variance=d["window_spread"]["variance"],
        window_spread_share_above=d["window_spread"]["share_above"],
        **{f"acf_{k}": d["acf"][k] for k in range(1, MAX_LAG + 1)},
    )
    row.update(status="ok", error=None, wall_s=time.perf_counter() - t0, worker=worker,
               finished_at=now(), symfall_version=__version__)
    return row
