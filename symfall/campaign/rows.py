r"""A campaign's row: its columns (:data:`COLUMNS`, the conditions inserted after the data file's),
and the row of a run that was fitted, or was not admissible, or failed.

One row a run: the data file and its conditions, the read line, the tracking-noise estimate,
the parameters with their 95 % intervals (``omega2``, ``omega2_lo``, ``omega2_hi``, …), the two
parts and the regime chain's κ, admissibility, the moment-matched mixture's ε for the iid and the
regime-switching noise, the pattern statistics of both simulations (``iid_*``, ``markov_*``) and
the burst statistics (``burst_*``).

Units: velocities in the data's unit (``velocity_unit``); ω² per step², λ per step (and per s,
per s² in ``omega2_per_s2``, ``lam_per_s``); ε, k², κ, c, d dimensionless; durations in steps,
rates per 1000 steps; ``noise_sigma`` in ``noise_unit``; ``wall_s`` in seconds.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any, Mapping, Sequence

from .bursts import VALIDATION_STATISTICS

__all__ = ["PARAMETERS", "STATISTICS", "COLUMNS", "COLUMNS_DIGEST", "table_columns", "condition_column",
           "clean_value", "not_determined"]

#: The parameters with 95 % intervals, in the model file's order.
PARAMETERS: tuple[str, ...] = ("omega2", "c", "d", "k2", "lam", "epsilon")
#: The pattern statistics kept for each simulation (``iid_…``, ``markov_…``).
STATISTICS: tuple[str, ...] = ("mean", "variance", "acf_1", "share_above", "excursions",
                               "excursion_rate_per_1000_steps", "excursion_mean_duration_steps",
                               "burst_rate_per_1000_steps", "burst_mean_duration_steps", "w1")
_STAT_KIND = {"excursions": "int"}

#: The columns, in order, with their type (str, float, int, bool); every column may be empty.
COLUMNS: tuple[tuple[str, str], ...] = (
    ("name", "str"), ("key", "str"), ("status", "str"), ("error", "str"),
    ("data", "str"), ("data_sha256", "str"),
    # (the conditions go here)
    ("read", "str"), ("samples", "int"), ("trajectories", "int"), ("dt", "float"),
    ("velocity_unit", "str"), ("stationary", "bool"),
    ("noise_observed", "str"), ("noise_method", "str"), ("noise_sigma", "float"),
    ("noise_sigma_se", "float"), ("noise_unit", "str"), ("noise_share_ddv2", "float"),
    ("noise_sigma_band", "float"), ("measurement", "str"), ("estimator", "str"),
    ("vbar", "float"), ("sigma2", "float"),
    *((f"{p}{s}", "float") for p in PARAMETERS for s in ("", "_lo", "_hi")),
    ("s", "float"), ("s_lo", "float"), ("s_hi", "float"),
    ("omega2_per_s2", "float"), ("lam_per_s", "float"), ("undetermined", "str"),
    ("at_boundary", "bool"), ("p_contained", "float"),
    *((f"paper_{p}", "float") for p in ("omega2", "c", "d", "k2", "epsilon")),
    ("paper_admissible", "bool"), ("paper_reason", "str"),
    ("threshold", "float"), ("weight", "float"), ("m1", "float"), ("var1", "float"),
    ("m2", "float"), ("var2", "float"), ("kappa", "float"), ("kappa_se", "float"),
    ("kappa_lo", "float"), ("kappa_hi", "float"), ("kappa_determined", "bool"),
    ("kappa_why", "str"),
    ("admissible", "bool"), ("reason", "str"),
    ("family", "str"), ("mixture_k2", "float"), ("epsilon_iid", "float"),
    ("epsilon_markov", "float"), ("markov_r", "float"), ("markov_error", "str"),
    ("steps", "int"), ("seed", "int"),
    *((f"{noise}_{s}", _STAT_KIND.get(s, "float")) for noise in ("iid", "markov")
      for s in STATISTICS),
    ("burst_superposition", "str"), ("burst_runs", "int"), ("burst_steps", "int"),
    *((f"burst_{who}_{s}", "float") for who in ("data", "iid", "markov")
      for s in ("burst_rate_per_1000_steps", "burst_mean_duration_steps",
                "excursion_rate_per_1000_steps", "excursion_mean_duration_steps",
                "share_above")),
    ("burst_checks", "int"), ("burst_checks_met", "int"), ("burst_checks_missed", "str"),
    ("burst_error", "str"),
    *((f"oos_{stem}_{who}", "str" if who == "closer" else "float")
      for _, stem, distance in VALIDATION_STATISTICS
      for who in (("iid", "markov", "semi_markov", "memory", "closer") if distance
                  else ("data", "iid", "markov", "semi_markov", "memory", "closer"))),
    ("oos_error", "str"),
    ("warnings", "str"), ("wall_s", "float"), ("worker", "str"), ("finished_at", "str"),
    ("symfall_version", "str"),
)
_AFTER = COLUMNS.index(("data_sha256", "str")) + 1
#: The columns' names and types, digested (16 hex digits): each run record carries it, so that a
#: record written by a symfall of other columns is known as such and its run made again (a
#: table's rows then all have the same columns, each meaning the same).
COLUMNS_DIGEST: str = hashlib.sha256(
    ";".join(f"{n}:{k}" for n, k in COLUMNS).encode("utf-8")).hexdigest()[:16]


def _kind_of(values: Sequence[Any]) -> str:
    """The column type of a condition's values: bool, int, float (mixed numbers) or str."""
    given = [v for v in values if v is not None]
    if given and all(isinstance(v, bool) for v in given):
        return "bool"
    if given and all(isinstance(v, int) and not isinstance(v, bool) for v in given):
        return "int"
    if given and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in given):
        return "float"
    return "str"


def table_columns(conditions: Sequence[Mapping[str, Any]]) -> tuple[tuple[str, str], ...]:
    """:data:`COLUMNS` with the conditions (the union of the runs' names, first-seen order;
    typed by their values) after ``data_sha256``; a condition named like a column is
    ``condition_NAME``."""
    names: list[str] = []
    for conds in conditions:
        names += [k for k in conds if k not in names]
    own = {n for n, _ in COLUMNS}
    cols = [(f"condition_{n}" if n in own else n,
             _kind_of([c.get(n) for c in conditions])) for n in names]
    return COLUMNS[:_AFTER] + tuple(cols) + COLUMNS[_AFTER:]


def condition_column(name: str) -> str:
    """The column of condition ``name`` (:func:`table_columns`)."""
    return f"condition_{name}" if name in {n for n, _ in COLUMNS} else name


def not_determined(row: Mapping, name: str) -> bool:
    """Whether a run's parameter ``name`` is not determined by its data: κ by its flag
    (``kappa_determined``), the others by the fit's list (``undetermined``)."""
    if name == "kappa":
        return row.get("kappa_determined") is False
    return name in (row.get("undetermined") or "").split(",")


def clean_value(value: Any, kind: str):
    """``value`` as its column's type (None for missing, NaN or an infinite float)."""
    if value is None:
        return None
    if kind == "float":
        x = float(value)
        return x if math.isfinite(x) else None
    if kind == "int":
        return int(value)
    if kind == "bool":
        return bool(value)
    return value if isinstance(value, str) else _text(value)


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)
