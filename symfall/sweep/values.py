r"""The keys a sweep's tasks set, and the values each may take (``docs/sweeps.md``).

Every key of a ``[defaults]``, ``[[grid]]`` or ``[[task]]`` table has a kind
(:data:`TASK_KEYS`); :func:`parse_value` checks one value of it, :func:`axis_values` the values
of a grid axis (a list, a range table or one scalar) and :func:`single_value` the one value of a
default or a task.  Errors are one-line :class:`~symfall.errors.SymfallError` messages that
start with the table (``grid 2: seed must be >= 0, got -1``).

Units: ω² per step², λ per step; ε, c, d dimensionless; v_0, v_1 and thresholds in the model's
velocity unit; steps and burn-in in steps.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..checks import integer, is_finite_number, is_number, number_list
from ..errors import SymfallError
from ..vocabulary import DISCRETISATIONS, FAMILIES

__all__ = ["MAX_TASKS", "MAX_STEPS", "MAX_LAG", "SUPERPOSITIONS", "SWEEP_DISCRETISATIONS",
           "NOISES", "OVERRIDES", "TASK_KEYS", "DEFAULTS", "FLOAT_RULES", "finite_float",
           "parse_value", "axis_values", "single_value"]

#: The most tasks one sweep may hold (its spec is expanded and checked in memory first).
MAX_TASKS: int = 1_000_000

#: The most steps one task may simulate (its trajectory may spill to disk, 8 bytes a step).
MAX_STEPS: int = 10**10

#: Highest autocorrelation lag in a row (``acf_1`` … ``acf_10``).
MAX_LAG = 10

#: Where a task's mixture comes from: Example 2, Example 1, or the model file's own.
SUPERPOSITIONS = ("moment-matched", "rule-of-thumb", "model")
#: A task's discretisation: one of the two, or the model file's.
SWEEP_DISCRETISATIONS = (*DISCRETISATIONS, "model")
#: A task's noise: the paper's iid draws, or the regime-switching chain (beyond the paper).
NOISES = ("iid", "markov")
#: The model parameters a task may override (ω², λ, c, d, ε).
OVERRIDES = ("omega2", "lam", "c", "d", "epsilon")

#: Values a float key can never take (checked with the spec): (test, what it must be).
FLOAT_RULES = {
    "weight": (lambda x: 0.0 < x < 1.0, "in (0, 1)"),
    "omega2": (lambda x: x > 0.0, "> 0 (ω², per step²)"),
    "lam": (lambda x: x >= 0.0, ">= 0 (λ, per step)"),
    "epsilon": (lambda x: x > 0.0, "> 0 (ε)"),
    "kappa": (lambda x: -1.0 < x < 1.0, "in (-1, 1) (κ; its range also depends on w)"),
    "v0": (lambda x: abs(x) <= 1e12, "a velocity of at most 1e12 in size"),
    "v1": (lambda x: abs(x) <= 1e12, "a velocity of at most 1e12 in size"),
}

#: Every key a task may set (in [defaults], a [[grid]] or a [[task]]) and its kind.
TASK_KEYS: dict[str, str] = {
    "model": "path",
    "family": "family",
    "superposition": "superposition",
    "supports": "supports",
    "modes": "pair",
    "midpoints": "pair",
    "weight": "float",
    "omega2": "float",
    "lam": "float",
    "c": "float",
    "d": "float",
    "epsilon": "float",
    "v0": "float",
    "v1": "float",
    "random_init": "bool",
    "seed": "int",
    "steps": "int",
    "burn_in": "int",
    "discretisation": "discretisation",
    "threshold": "threshold",
    "windows": "int",
    "noise": "noise",
    "kappa": "float",
}

#: The value of a key a task does not set (and no [defaults] either).
DEFAULTS: dict[str, Any] = {
    "superposition": "moment-matched", "burn_in": 0, "random_init": False,
    "discretisation": "model", "threshold": "model", "windows": 9,
}

#: The least value of each integer key (steps: enough for the autocorrelations to lag 10).
_LEAST = {"seed": 0, "steps": MAX_LAG + 2, "burn_in": 0, "windows": 1}


def finite_float(value: Any, what: str) -> float:
    """``value`` (a real number, not a bool or a string) as a finite float, else one error line."""
    if not is_finite_number(value):
        raise SymfallError(f"{what} must be a finite number, got {value!r}")
    return float(value)


# --------------------------------------------------------------------------------------------
# One parser per kind of key: (name, value, what) -> the checked value
# --------------------------------------------------------------------------------------------
def _path(name: str, value: Any, what: str) -> str:
    """A model file path as the spec writes it (a non-blank string)."""
    if not isinstance(value, str) or not value.strip():
        raise SymfallError(f"{what} must be a model file path, got {value!r}")
    return value


def _one_of(choices: tuple[str, ...]) -> Callable[[str, Any, str], str]:
    """The parser of a key whose value is one of ``choices``."""
    def parse(name: str, value: Any, what: str) -> str:
        if value not in choices:
            raise SymfallError(f"{what} must be one of {', '.join(choices)}, got {value!r}")
        return value

    return parse


def _supports(name: str, value: Any, what: str) -> tuple:
    """Example 1's two supports ``"a1,b1:a2,b2"`` as ((a1, b1), (a2, b2)), each a < b (velocity)."""
    halves = value.split(":") if isinstance(value, str) else None
    if halves is None or len(halves) != 2:
        raise SymfallError(f'{what} needs two supports "a1,b1:a2,b2", got {value!r}')
    pair = tuple(number_list(h, 2, what) for h in halves)
    for a, b in pair:
        if not a < b:
            raise SymfallError(f"{what}: a support needs a < b, got {a:g},{b:g}")
    return pair


def _pair(name: str, value: Any, what: str) -> tuple[float, ...]:
    """Two numbers ``"x1,x2"`` (triangular modes or midpoints, velocity)."""
    return number_list(value, 2, what)


def _float(name: str, value: Any, what: str) -> float:
    """A finite float within its key's :data:`FLOAT_RULES`."""
    number = finite_float(value, what)
    rule = FLOAT_RULES.get(name)
    if rule is not None and not rule[0](number):
        raise SymfallError(f"{what} must be {rule[1]}, got {number:g}")
    return number


def _bool(name: str, value: Any, what: str) -> bool:
    """true or false."""
    if not isinstance(value, bool):
        raise SymfallError(f"{what} must be true or false, got {value!r}")
    return value


def _int(name: str, value: Any, what: str) -> int:
    """An integer at least its key's least value; steps and burn-in at most :data:`MAX_STEPS`."""
    number = integer(value, what, _LEAST[name])
    if name in ("steps", "burn_in") and number > MAX_STEPS:
        raise SymfallError(f"{what} = {number} is more than a task may simulate "
                           f"({MAX_STEPS:.0e} steps)")
    return number


def _threshold(name: str, value: Any, what: str):
    """"model" (``parts.threshold``), "otsu", or a finite velocity."""
    if value in ("model", "otsu"):
        return value
    if isinstance(value, str) or not is_number(value):
        raise SymfallError(f'{what} must be "model", "otsu" or a number, got {value!r}')
    return finite_float(value, what)


_PARSERS: dict[str, Callable[[str, Any, str], Any]] = {
    "path": _path,
    "family": _one_of(FAMILIES),
    "superposition": _one_of(SUPERPOSITIONS),
    "discretisation": _one_of(SWEEP_DISCRETISATIONS),
    "supports": _supports,
    "pair": _pair,
    "float": _float,
    "bool": _bool,
    "int": _int,
    "threshold": _threshold,
    "noise": _one_of(NOISES),
}


def parse_value(name: str, value: Any, where: str):
    """One value of key ``name`` (kind :data:`TASK_KEYS`), checked; errors start with ``where``."""
    return _PARSERS[TASK_KEYS[name]](name, value, f"{where}: {name}")


# --------------------------------------------------------------------------------------------
# Grid axes and single values
# --------------------------------------------------------------------------------------------
def _known(name: str, where: str) -> None:
    """Refuse a key that is not in :data:`TASK_KEYS`."""
    if name not in TASK_KEYS:
        raise SymfallError(f"{where}: unknown key {name!r} (known: {', '.join(TASK_KEYS)})")


def _int_range(name: str, value: dict, where: str) -> list:
    """The integers of a ``{start, count}`` table: start, start + 1, …, start + count − 1."""
    start = integer(value["start"], f"{where}: {name}.start", 0)
    count = integer(value["count"], f"{where}: {name}.count", 1)
    if count > MAX_TASKS:
        raise SymfallError(f"{where}: {name}.count = {count} is more than a sweep may hold "
                           f"({MAX_TASKS} tasks); split it into several sweeps")
    return [parse_value(name, start + i, where) for i in range(count)]


def _float_range(name: str, value: dict, where: str) -> list:
    """The floats of a ``{start, stop, num}`` table: numpy.linspace(start, stop, num)."""
    lo = finite_float(value["start"], f"{where}: {name}.start")
    hi = finite_float(value["stop"], f"{where}: {name}.stop")
    num = integer(value["num"], f"{where}: {name}.num", 1)
    if num > MAX_TASKS:
        raise SymfallError(f"{where}: {name}.num = {num} is more than a sweep may hold "
                           f"({MAX_TASKS} tasks)")
    return [float(x) for x in np.linspace(lo, hi, num)]


def _range(name: str, value: dict, where: str) -> list:
    """The values of a range table: ``{start, count}`` (integers), ``{start, stop, num}`` (floats)."""
    kind = TASK_KEYS[name]
    if kind == "int" and set(value) == {"start", "count"}:
        return _int_range(name, value, where)
    if kind == "float" and set(value) == {"start", "stop", "num"}:
        return _float_range(name, value, where)
    form = ("{start, count}" if kind == "int" else
            "{start, stop, num}" if kind == "float" else "a list")
    raise SymfallError(f"{where}: {name} must be a value, a list or {form}, got {value!r}")


def axis_values(name: str, value: Any, where: str) -> list:
    """The values of a grid axis: a list, a range table, or one scalar."""
    _known(name, where)
    if isinstance(value, list):
        if not value:
            raise SymfallError(f"{where}: {name} is an empty list")
        return [parse_value(name, v, f"{where}") for v in value]
    if isinstance(value, dict):
        return _range(name, value, where)
    return [parse_value(name, value, where)]


def single_value(name: str, value: Any, where: str):
    """The one value of a key in [defaults] or a [[task]] (no lists, no range tables)."""
    _known(name, where)
    if isinstance(value, (list, dict)):
        raise SymfallError(f"{where}: {name} must be a single value (use a [[grid]] for lists)")
    return parse_value(name, value, where)
