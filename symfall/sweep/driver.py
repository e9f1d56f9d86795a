r"""Sweeps and ensembles of the soft-Lasso simulator on Dask's distributed scheduler (issue 7).

A *sweep* is a TOML file (``docs/sweeps.md``) whose ``[[grid]]`` tables expand to the cartesian
product of their listed values and whose ``[[task]]`` tables are single tasks, over model files,
mixture families, superpositions (moment matched, Example 2; rule of thumb, Example 1; or the
model's own mixture), parameter overrides (ω², λ, c, d, ε), initial values v_0, v_1, seeds,
steps, burn-in and discretisation.  Each task simulates the recursion (newmain) with the C
kernel, in chunks, and summarises the trajectory with :func:`symfall.patterns.pattern_statistics`
into one flat row.

The stages, one function each:

* :func:`load_spec` reads and validates the whole spec up front (a bad spec is one
  :class:`~symfall.errors.SymfallError` and nothing is run or written) and returns the
  :class:`Task` list.  Each task is keyed by the SHA-256 of its canonical inputs
  (:meth:`Task.inputs`: the model file's SHA-256, not its path, and every input with its default
  resolved), so equivalent spellings share a key and duplicates are merged.
* :func:`run_task` runs one task (on a worker, or in-process) and returns its row; it never
  raises: a task that fails is a row with ``status = "failed"`` and its ``error``.
* :func:`open_store` opens the results (Parquet directory of part files, or one CSV file), which
  are appended to as tasks complete and read back deduplicated by key (:func:`read_results`).
* :func:`run_sweep` is the Dask driver: a local cluster (one single-threaded worker process per
  core) or an existing scheduler, a worker plugin that loads the C kernel once per worker, tasks
  submitted in a bounded window and collected with ``as_completed``, a progress line on stderr
  and a summary table.

Dask and pyarrow are optional (``pip install 'symfall[distributed]'``); this module imports them
only inside the functions that need them.

Units: time in steps (one sample); ω² per step², λ per step; ε, c, d, k² dimensionless;
velocities (v_0, v_1, thresholds, v̄, W1) in the model's velocity unit; ``wall_s`` in seconds.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import itertools
import json
import logging
import math
import numbers
import os
import socket
import sys
import re
import time
import tomllib
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ..errors import InadmissibleError, SymfallError

__all__ = [
    "SCHEMA",
    "INSTALL_HINT",
    "COLUMNS",
    "Task",
    "Sweep",
    "SweepResult",
    "build_mixture",
    "load_spec",
    "parse_spec",
    "simulate_chunks",
    "run_task",
    "run_tasks",
    "bundle_size",
    "MAX_TASKS",
    "MAX_STEPS",
    "open_store",
    "read_results",
    "require_dask",
    "local_cluster",
    "run_sweep",
    "summary_table",
]

#: Schema tag of a sweep's task keys and results.
SCHEMA = "symfall.sweep/1"

#: The one line that says how to get the optional dependencies.
INSTALL_HINT = ("symfall sweep needs Dask and pyarrow: pip install 'symfall[distributed]' "
                "(from a checkout: pip install '.[distributed]')")

#: Steps simulated at a time (bounds the memory of a task).
DEFAULT_CHUNK = 1 << 20
#: Samples the statistics read at a time, at most (a cache-sized block: the statistics make
#: about thirty passes over each block, 20 % faster than with 2²⁰ samples).
STATS_CHUNK = 1 << 16

#: The most tasks one sweep may hold (its spec is expanded and checked in memory first).
MAX_TASKS: int = 1_000_000

#: The most steps one task may simulate (its trajectory may spill to disk, 8 bytes a step).
MAX_STEPS: int = 10**10

#: Steps of work a Dask task (a bundle of sweep tasks) aims at (:func:`bundle_size`).
BUNDLE_STEPS = 4_000_000

#: Highest autocorrelation lag in a row (``acf_1`` … ``acf_10``).
MAX_LAG = 10

_SUPERPOSITIONS = ("moment-matched", "rule-of-thumb", "model")
from ..vocabulary import FAMILIES as _FAMILIES  # noqa: E402
_DISCRETISATIONS = ("paper", "consistent", "model")
_OVERRIDES = ("omega2", "lam", "c", "d", "epsilon")


# ============================================================================================
# The spec
# ============================================================================================
#: Every key a task may set (in [defaults], a [[grid]] or a [[task]]) and its kind.
#: Values a task key can never take (checked with the spec): (test, what it must be).
_FLOAT_RULES = {
    "weight": (lambda x: 0.0 < x < 1.0, "in (0, 1)"),
    "omega2": (lambda x: x > 0.0, "> 0 (ω², per step²)"),
    "lam": (lambda x: x >= 0.0, ">= 0 (λ, per step)"),
    "epsilon": (lambda x: x > 0.0, "> 0 (ε)"),
    "v0": (lambda x: abs(x) <= 1e12, "a velocity of at most 1e12 in size"),
    "v1": (lambda x: abs(x) <= 1e12, "a velocity of at most 1e12 in size"),
}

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
}

_DEFAULTS: dict[str, Any] = {
    "superposition": "moment-matched", "burn_in": 0, "random_init": False,
    "discretisation": "model", "threshold": "model", "windows": 9,
}


@dataclass(frozen=True)
class ModelInfo:
    """A model file of the sweep, loaded and checked once on the client.

    Attributes
    ----------
    path : the path as the spec writes it; file : the resolved path.
    sha256 : SHA-256 of the file's bytes (enters the task key instead of the path).
    omega2 : ω² (per step²); lam : λ (per step); c, d : the fit's c and d (k², newmainresult).
    threshold : ``parts.threshold`` (velocity), or None.
    parts : the model's ``parts`` (moment matching, Example 2).
    mixture : the model's ``mixture`` (``symfall match``), or None.
    discretisation : the model's discretisation.
    """

    path: str
    file: str
    sha256: str
    omega2: float
    lam: float
    c: float
    d: float
    threshold: float | None
    parts: dict
    mixture: dict | None
    discretisation: str


@dataclass(frozen=True)
class Task:
    """One task of a sweep: every input, resolved, and the mixture built from them.

    The inputs (:meth:`inputs`) define :attr:`key`; ``mixture`` (family, w, the two components:
    :meth:`symfall.distributions.Superposition.to_dict`) and the model's ω², λ, c, d, threshold
    are derived from them on the client, so a worker needs no model file.

    Attributes
    ----------
    key : SHA-256 (hex) of the canonical JSON of :meth:`inputs`.
    model, model_sha256 : the model path as the spec writes it, and the file's SHA-256.
    family : mixture family; superposition : "moment-matched", "rule-of-thumb" or "model".
    supports, modes, midpoints : Example 1's supports ((a1, b1), (a2, b2)) and triangular modes
        (c1, c2), or the triangular moment-matched midpoints (h1, h2), where they apply (velocity).
    weight : w of the first part, when given (default the model's ``parts.weight``).
    overrides : ((name, value), …) for the given ω², λ, c, d, ε (sorted by name).
    v0, v1 : initial values (velocity), None for v̄; random_init : draw them from the mixture.
    seed : the seed (trajectory 0 of :func:`symfall.simulate.trajectory_generators`).
    steps : N velocities summarised; burn_in : steps dropped before them.
    discretisation : "paper" or "consistent" (resolved from the model's when not given).
    threshold : "model" (``parts.threshold``), "otsu", or a velocity.
    windows : windows of the long-time spread.
    """

    key: str
    model: str
    model_sha256: str
    family: str
    superposition: str
    supports: tuple | None
    modes: tuple | None
    midpoints: tuple | None
    weight: float | None
    overrides: tuple
    v0: float | None
    v1: float | None
    random_init: bool
    seed: int
    steps: int
    burn_in: int
    discretisation: str
    threshold: Any
    windows: int
    mixture: dict = field(repr=False)
    model_params: dict = field(repr=False)

    def inputs(self) -> dict:
        """The canonical inputs that define the key (defaults resolved; JSON-ready)."""
        return task_inputs(self.model_sha256, self.family, self.superposition, self.supports,
                           self.modes, self.midpoints, self.weight, dict(self.overrides),
                           self.v0, self.v1, self.random_init, self.seed, self.steps,
                           self.burn_in, self.discretisation, self.threshold, self.windows)

    def input_row(self) -> dict:
        """The row's input columns, as far as the client knows them (before the task runs)."""
        ov = dict(self.overrides)
        mp = self.model_params
        return {
            "key": self.key, "model": self.model, "model_sha256": self.model_sha256,
            "family": self.family, "superposition": self.superposition,
            "supports": _fmt_supports(self.supports), "modes": _fmt_pair(self.modes),
            "midpoints": _fmt_pair(self.midpoints), "weight": float(self.mixture["weight"]),
            "discretisation": self.discretisation,
            "omega2": ov.get("omega2", mp["omega2"]), "lam": ov.get("lam", mp["lam"]),
            "c": ov.get("c", mp["c"]), "d": ov.get("d", mp["d"]),
            "overrides": ",".join(name for name, _ in self.overrides) or None,
            "v0": self.v0, "v1": self.v1, "random_init": self.random_init, "seed": self.seed,
            "steps": self.steps, "burn_in": self.burn_in,
            "threshold_rule": (self.threshold if isinstance(self.threshold, str) else "given"),
            "windows": self.windows,
        }


def task_inputs(model_sha256, family, superposition, supports, modes, midpoints, weight,
                overrides: Mapping[str, float], v0, v1, random_init, seed, steps, burn_in,
                discretisation, threshold, windows) -> dict:
    """The canonical input dict of a task (see :class:`Task`); its JSON's SHA-256 is the key."""
    def fl(x):
        return None if x is None else float(x)

    def pairs(p):
        return None if p is None else [[float(a), float(b)] for a, b in p]

    return {
        "schema": SCHEMA,
        "model_sha256": model_sha256,
        "family": family,
        "superposition": superposition,
        "supports": pairs(supports),
        "modes": None if modes is None else [float(x) for x in modes],
        "midpoints": None if midpoints is None else [float(x) for x in midpoints],
        "weight": fl(weight),
        **{name: fl(overrides.get(name)) for name in _OVERRIDES},
        "v0": fl(v0), "v1": fl(v1), "random_init": bool(random_init),
        "seed": int(seed), "steps": int(steps), "burn_in": int(burn_in),
        "discretisation": discretisation,
        "threshold": threshold if isinstance(threshold, str) else float(threshold),
        "windows": int(windows),
    }


def task_key(inputs: Mapping) -> str:
    """SHA-256 (hex) of the canonical JSON (sorted keys, no spaces) of a task's inputs."""
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: ``tasks`` in spec order (duplicates merged), ``duplicates`` merged."""

    path: str
    tasks: tuple[Task, ...]
    duplicates: int = 0


# --------------------------------------------------------------------------------------------
# Value parsers (one per kind of key)
# --------------------------------------------------------------------------------------------
def _fmt_pair(p) -> str | None:
    return None if p is None else ",".join(repr(float(x)) for x in p)


def _fmt_supports(s) -> str | None:
    return None if s is None else ":".join(_fmt_pair(pair) for pair in s)


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _float(value, what: str) -> float:
    if not _is_number(value) or not math.isfinite(float(value)):
        raise SymfallError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _int(value, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SymfallError(f"{what} must be an integer, got {value!r}")
    if int(value) < minimum:
        raise SymfallError(f"{what} must be >= {minimum}, got {value}")
    return int(value)


def _numbers(text, n: int, what: str) -> tuple[float, ...]:
    if not isinstance(text, str):
        raise SymfallError(f"{what} must be a string of {n} comma-separated numbers, got {text!r}")
    parts = text.split(",")
    if len(parts) != n:
        raise SymfallError(f"{what} needs {n} comma-separated numbers, got {text!r}")
    try:
        values = tuple(float(x) for x in parts)
    except ValueError:
        raise SymfallError(f"{what} needs numbers, got {text!r}") from None
    if not all(math.isfinite(x) for x in values):
        raise SymfallError(f"{what} needs finite numbers, got {text!r}")
    return values


def _parse_value(name: str, value, where: str):
    """One value of key ``name`` (kind :data:`TASK_KEYS`), checked; errors start with ``where``."""
    kind = TASK_KEYS[name]
    what = f"{where}: {name}"
    if kind == "path":
        if not isinstance(value, str) or not value.strip():
            raise SymfallError(f"{what} must be a model file path, got {value!r}")
        return value
    if kind == "family":
        if value not in _FAMILIES:
            raise SymfallError(f"{what} must be one of {', '.join(_FAMILIES)}, got {value!r}")
        return value
    if kind == "superposition":
        if value not in _SUPERPOSITIONS:
            raise SymfallError(f"{what} must be one of {', '.join(_SUPERPOSITIONS)}, got {value!r}")
        return value
    if kind == "discretisation":
        if value not in _DISCRETISATIONS:
            raise SymfallError(f"{what} must be one of {', '.join(_DISCRETISATIONS)}, "
                               f"got {value!r}")
        return value
    if kind == "supports":
        halves = value.split(":") if isinstance(value, str) else None
        if halves is None or len(halves) != 2:
            raise SymfallError(f'{what} needs two supports "a1,b1:a2,b2", got {value!r}')
        pair = tuple(_numbers(h, 2, what) for h in halves)
        for a, b in pair:
            if not a < b:
                raise SymfallError(f"{what}: a support needs a < b, got {a:g},{b:g}")
        return pair
    if kind == "pair":
        return _numbers(value, 2, what)
    if kind == "float":
        number = _float(value, what)
        rule = _FLOAT_RULES.get(name)
        if rule is not None and not rule[0](number):
            raise SymfallError(f"{what} must be {rule[1]}, got {number:g}")
        return number
    if kind == "bool":
        if not isinstance(value, bool):
            raise SymfallError(f"{what} must be true or false, got {value!r}")
        return value
    if kind == "int":
        least = {"seed": 0, "steps": MAX_LAG + 2, "burn_in": 0, "windows": 1}[name]
        number = _int(value, what, least)
        if name in ("steps", "burn_in") and number > MAX_STEPS:
            raise SymfallError(f"{what} = {number} is more than a task may simulate "
                               f"({MAX_STEPS:.0e} steps)")
        return number
    if kind == "threshold":
        if value in ("model", "otsu"):
            return value
        if isinstance(value, str) or not _is_number(value):
            raise SymfallError(f'{what} must be "model", "otsu" or a number, got {value!r}')
        return _float(value, what)
    raise AssertionError(kind)  # pragma: no cover


def _axis(name: str, value, where: str) -> list:
    """The values of a grid axis: a list, a range table, or one scalar."""
    if name not in TASK_KEYS:
        raise SymfallError(f"{where}: unknown key {name!r} (known: {', '.join(TASK_KEYS)})")
    if isinstance(value, list):
        if not value:
            raise SymfallError(f"{where}: {name} is an empty list")
        return [_parse_value(name, v, f"{where}") for v in value]
    if isinstance(value, dict):
        kind = TASK_KEYS[name]
        if kind == "int" and set(value) == {"start", "count"}:
            start = _int(value["start"], f"{where}: {name}.start", 0)
            count = _int(value["count"], f"{where}: {name}.count", 1)
            if count > MAX_TASKS:
                raise SymfallError(f"{where}: {name}.count = {count} is more than a sweep may hold "
                                   f"({MAX_TASKS} tasks); split it into several sweeps")
            return [_parse_value(name, start + i, where) for i in range(count)]
        if kind == "float" and set(value) == {"start", "stop", "num"}:
            lo = _float(value["start"], f"{where}: {name}.start")
            hi = _float(value["stop"], f"{where}: {name}.stop")
            num = _int(value["num"], f"{where}: {name}.num", 1)
            if num > MAX_TASKS:
                raise SymfallError(f"{where}: {name}.num = {num} is more than a sweep may hold "
                                   f"({MAX_TASKS} tasks)")
            return [float(x) for x in np.linspace(lo, hi, num)]
        form = ("{start, count}" if kind == "int" else
                "{start, stop, num}" if kind == "float" else "a list")
        raise SymfallError(f"{where}: {name} must be a value, a list or {form}, got {value!r}")
    return [_parse_value(name, value, where)]


def _single(name: str, value, where: str):
    if name not in TASK_KEYS:
        raise SymfallError(f"{where}: unknown key {name!r} (known: {', '.join(TASK_KEYS)})")
    if isinstance(value, (list, dict)):
        raise SymfallError(f"{where}: {name} must be a single value (use a [[grid]] for lists)")
    return _parse_value(name, value, where)


# --------------------------------------------------------------------------------------------
# Models and mixtures
# --------------------------------------------------------------------------------------------
def _load_model_info(path_text: str, base: Path) -> ModelInfo:
    from ..model import load_model

    p = Path(path_text)
    file = p if p.is_absolute() else base / p
    model = load_model(file)
    if not model.admissible:
        raise InadmissibleError(f"model {path_text} is not admissible: "
                           f"{model.reason or 'no reason given'}")
    values = {}
    for name in ("omega2", "lam", "c", "d"):
        v = model.params.get(name)
        if not _is_number(v) or not math.isfinite(v):
            raise SymfallError(f"model {path_text}: params.{name} must be a finite number")
        values[name] = float(v)
    thr = model.parts.get("threshold")
    thr = float(thr) if _is_number(thr) and math.isfinite(thr) else None
    digest = hashlib.sha256(file.read_bytes()).hexdigest()
    return ModelInfo(path_text, str(file), digest, values["omega2"], values["lam"], values["c"],
                     values["d"], thr, dict(model.parts), model.mixture, model.discretisation)


def build_mixture(family: str, superposition: str, parts: Mapping[str, Any] | None = None,
                  supports=None, modes=None, midpoints=None, weight: float | None = None,
                  mixture: Mapping[str, Any] | None = None):
    """The two-part superposition a task draws its noise from (Section 3, Examples 1 and 2).

    Parameters
    ----------
    family : "uniform", "wigner" or "triangular".
    superposition : "moment-matched" (Example 2: each of the model's ``parts`` matched by
        :func:`symfall.matching.superposition_for_parts`, triangular ``midpoints`` (h1, h2)
        optional), "rule-of-thumb" (Example 1: :func:`symfall.matching.rule_of_thumb` on
        ``supports``, default [1, 4] and [7, 9], triangular ``modes`` default their midpoints
        2.5 and 8), or "model" (the model file's ``mixture`` as it is).
    parts : the model's ``parts`` (w = ``parts.weight`` unless ``weight`` is given).
    weight : w, the first part's weight, overriding the model's.
    mixture : the model's ``mixture`` object (superposition "model").

    Returns
    -------
    symfall.distributions.Superposition

    The superposition step of :func:`symfall.matching.mixture_for_model` (``symfall match``).
    """
    from ..mixtures.matching import build_superposition

    if superposition == "model":
        from ..mixtures.distributions import superposition_from_dict

        if mixture is None:
            raise SymfallError("superposition \"model\" needs a model file with a mixture "
                               "(run `symfall match` on it)")
        sp = superposition_from_dict(mixture)
        if sp.family != family:
            raise SymfallError(f"the model's mixture is {sp.family}, not {family}")
        return sp
    return build_superposition(family, superposition, parts, supports, modes, midpoints, weight)


# --------------------------------------------------------------------------------------------
# Expanding the spec
# --------------------------------------------------------------------------------------------
def _resolve(point: Mapping[str, Any], where: str, base: Path,
             models: dict[str, ModelInfo], mixtures: dict) -> Task:
    """One task from a merged point (defaults + grid point or task table)."""
    from ..mixtures.matching import EXAMPLE1_SUPPORTS

    for required in ("model", "seed", "steps"):
        if required not in point:
            raise SymfallError(f"{where}: no {required!r} (set it in the task, its grid or "
                               "[defaults])")
    p = {**_DEFAULTS, **point}
    path = p["model"]
    if path not in models:
        try:
            models[path] = _load_model_info(path, base)
        except SymfallError as exc:
            raise SymfallError(f"{where}: {exc}") from None
    info = models[path]
    kind = p["superposition"]
    family = p.get("family")
    if family is None:
        if kind == "model" and info.mixture is not None:
            family = info.mixture.get("family")
        else:
            raise SymfallError(f"{where}: no 'family' (uniform, wigner or triangular)")
    tri = family == "triangular"
    # what applies where: supports and modes to the rule of thumb, midpoints to moment matching,
    # modes and midpoints to the triangular family; elsewhere they are left out (so one grid can
    # cross them), and do not enter the key
    supports = modes = midpoints = None
    weight = p.get("weight")
    if kind == "rule-of-thumb":
        supports = p.get("supports") or EXAMPLE1_SUPPORTS
        if tri:
            modes = p.get("modes") or tuple((a + b) / 2 for a, b in supports)
    elif kind == "moment-matched":
        if tri:
            midpoints = p.get("midpoints")
    else:  # "model": the mixture is the model file's, nothing to choose
        weight = None
    disc = p["discretisation"]
    if disc == "model":
        disc = info.discretisation
    threshold = p["threshold"]
    if threshold == "model" and info.threshold is None:
        raise SymfallError(f"{where}: threshold \"model\" but model {path} has no parts.threshold")
    random_init = p["random_init"]
    v0, v1 = p.get("v0"), p.get("v1")
    if random_init and (v0 is not None or v1 is not None):
        raise SymfallError(f"{where}: give either v0/v1 or random_init = true, not both")
    steps, windows = p["steps"], p["windows"]
    if windows > steps:
        raise SymfallError(f"{where}: windows ({windows}) cannot exceed steps ({steps})")
    overrides = tuple(sorted((n, p[n]) for n in _OVERRIDES if n in p))
    mkey = (info.sha256, family, kind, supports, modes, midpoints, weight)
    if mkey not in mixtures:
        try:
            sp = build_mixture(family, kind, info.parts, supports, modes, midpoints, weight,
                               info.mixture)
        except SymfallError as exc:
            raise SymfallError(f"{where}: {family} {kind} mixture of {path}: {exc}") from None
        mixtures[mkey] = sp.to_dict()
    inputs = task_inputs(info.sha256, family, kind, supports, modes, midpoints, weight,
                         dict(overrides), v0, v1, random_init, p["seed"], steps, p["burn_in"],
                         disc, threshold, windows)
    return Task(
        key=task_key(inputs), model=path, model_sha256=info.sha256, family=family,
        superposition=kind, supports=supports, modes=modes, midpoints=midpoints, weight=weight,
        overrides=overrides, v0=v0, v1=v1, random_init=random_init, seed=p["seed"],
        steps=steps, burn_in=p["burn_in"], discretisation=disc, threshold=threshold,
        windows=windows, mixture=mixtures[mkey],
        model_params={"omega2": info.omega2, "lam": info.lam, "c": info.c, "d": info.d,
                      "threshold": info.threshold},
    )


def _tables(doc: Mapping, name: str) -> list[Mapping]:
    value = doc.get(name, [])
    if isinstance(value, dict):
        return [value]
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise SymfallError(f"{name} must be a table ([{name}]) or an array of tables "
                           f"([[{name}]])")
    return value


def parse_spec(doc: Mapping[str, Any], base: str | os.PathLike = ".",
               source: str = "sweep") -> Sweep:
    """Validate a parsed spec (the TOML as a dict) and expand it into tasks.

    ``base`` is the directory model paths are relative to (the spec file's).  Raises
    :class:`SymfallError` (one line, naming the table and key) on any problem; builds every
    distinct mixture (moment matching or rule of thumb) on the way, so a mixture that cannot be
    built is a spec error, while what depends on the numbers of a task (k², ε, stationarity) is
    that task's failure at run time.
    """
    unknown = set(doc) - {"defaults", "grid", "task"}
    if unknown:
        raise SymfallError(f"{source}: unknown table or key {', '.join(sorted(unknown))} "
                           "(a sweep has [defaults], [[grid]] and [[task]])")
    defaults_doc = doc.get("defaults", {})
    if not isinstance(defaults_doc, dict):
        raise SymfallError(f"{source}: defaults must be a table")
    defaults = {k: _single(k, v, "defaults") for k, v in defaults_doc.items()}
    grids, singles = _tables(doc, "grid"), _tables(doc, "task")
    if not grids and not singles:
        raise SymfallError(f"{source} has no [[grid]] and no [[task]]: nothing to run")
    base = Path(base)
    models: dict[str, ModelInfo] = {}
    mixtures: dict = {}
    tasks: list[Task] = []
    for i, grid in enumerate(grids, start=1):
        where = f"grid {i}"
        axes = {k: _axis(k, v, where) for k, v in grid.items()}
        names = list(axes)
        size = math.prod(len(a) for a in axes.values())
        if len(tasks) + size > MAX_TASKS:
            raise SymfallError(f"{where}: {size} tasks make the sweep larger than it may be "
                               f"({MAX_TASKS} tasks); split it into several sweeps")
        for combo in itertools.product(*(axes[n] for n in names)):
            tasks.append(_resolve({**defaults, **dict(zip(names, combo))}, where, base, models,
                                  mixtures))
    for i, table in enumerate(singles, start=1):
        where = f"task {i}"
        point = {k: _single(k, v, where) for k, v in table.items()}
        tasks.append(_resolve({**defaults, **point}, where, base, models, mixtures))
    seen: dict[str, Task] = {}
    for t in tasks:
        seen.setdefault(t.key, t)
    return Sweep(source, tuple(seen.values()), len(tasks) - len(seen))


def load_spec(path: str | os.PathLike) -> Sweep:
    """Read a sweep spec (TOML, with :mod:`tomllib`) and validate it whole (:func:`parse_spec`)."""
    p = Path(path)
    if not p.exists():
        raise SymfallError(f"no such sweep spec: {p}")
    if not p.is_file():
        raise SymfallError(f"not a file: {p}")
    try:
        doc = tomllib.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise SymfallError(f"{p} is not a TOML sweep spec (binary data)") from None
    except tomllib.TOMLDecodeError as exc:
        raise SymfallError(f"{p} is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nested array or table
        raise SymfallError(f"{p} is not a usable sweep spec: its arrays or tables are nested too "
                           "deeply") from None
    except OSError as exc:
        raise SymfallError(f"cannot read {p}: {exc.strerror or exc}") from None
    from ..io import note_input

    note_input(p)
    return parse_spec(doc, p.parent, str(p))


# ============================================================================================
# Running one task
# ============================================================================================
_KERNEL: dict[str, Any] = {"kernel": None, "error": None, "loads": 0}


def warm_kernel():
    """Load (compile on first use, else from the on-disk cache) the C kernel for this process.

    Also imports the modules a task uses, so that a worker's first task does not pay for them.
    Called once per worker by the sweep's worker plugin, and by :func:`run_task` if it has not
    run; :func:`kernel_loads` counts the loads (1 per process).  A missing compiler is recorded,
    not raised, so that the worker starts and its tasks fail with the reason.
    """
    if _KERNEL["kernel"] is None and _KERNEL["error"] is None:
        from ..symbolic import epsilon
        from ..patterns import statistics as patterns
        from .. import simulate  # noqa: F401 - the modules every task uses
        from ..simulation.kernel import CompilerUnavailable, load_kernel

        _KERNEL["loads"] += 1
        try:
            _KERNEL["kernel"] = load_kernel()
        except CompilerUnavailable as exc:
            _KERNEL["error"] = str(exc)
    return _KERNEL["kernel"]


def kernel_loads() -> int:
    """How many times this process loaded the C kernel for sweeps (0 or 1)."""
    return int(_KERNEL["loads"])


def _kernel():
    kernel = warm_kernel()
    if kernel is None:
        raise SymfallError(f"no working C compiler on this worker ({_KERNEL['error']}); "
                           "sweeps need the C backend")
    return kernel


def simulate_chunks(setup, steps: int, seed: int, v0: float, v1: float, burn_in: int = 0,
                    random_init: bool = False, chunk: int = DEFAULT_CHUNK,
                    kernel=None) -> Iterator[np.ndarray]:
    r"""The velocities of ``symfall.simulate(model, steps, seed, backend="c", …)`` in chunks.

    Yields arrays of at most ``chunk`` velocities (the first: max(chunk, 2)) whose
    concatenation equals, bit for bit, the single-trajectory :func:`symfall.simulate` of the
    same setup and seed, so memory is O(chunk) whatever N.  Between chunks the last two
    velocities (v_{n−1}, v_n) are carried as the next chunk's initial values and the PCG64
    stream is advanced by the doubles the chunk used (three per draw V of the mixture: the
    stream contract of :meth:`symfall.distributions.Superposition.sample`; two extra draws for
    ``random_init``).

    Parameters
    ----------
    setup : :class:`symfall.simulate.SimulationSetup` (ε, ω², λ, v̄, k, mixture).
    steps : N ≥ 1; seed : int ≥ 0 (trajectory 0's stream PCG64(SeedSequence(seed, (0,)))).
    v0, v1 : initial values (velocity; ignored with ``random_init``); burn_in : dropped steps.
    """
    from ..simulation.kernel import states_of
    from ..simulation.setup import trajectory_generators

    steps = _int(steps, "steps", 1)
    chunk = _int(chunk, "chunk", 1)
    kernel = kernel if kernel is not None else _kernel()
    gen = trajectory_generators(seed, 1)[0]
    prev, last = float(v0), float(v1)
    first, done = True, 0
    while done < steps:
        # the first chunk has two velocities at least: they are the next chunk's (v_{n-1}, v_n)
        n = min(max(chunk, 2) if first else chunk, steps - done)
        init = random_init and first
        skip = burn_in if first else 0
        block = kernel.run(setup.discretisation, setup.params, setup.family,
                           setup.mixture_vector, random_init=init, v0=prev, v1=last,
                           burn_in=skip, steps=n, states=states_of([gen]), trajectories=1,
                           nthreads=1)[0]
        gen.bit_generator.advance(3 * (n + skip + (2 if init else 0)))
        prev, last = (float(block[-2]), float(block[-1])) if n >= 2 else (last, float(block[-1]))
        first = False
        done += n
        yield block


def _setup(task: Task):
    """(SimulationSetup, info) of a task: k², ε (solved, or the override) and the AR(2) step."""
    return _setup_cached(task.discretisation, task.family, json.dumps(task.mixture, sort_keys=True),
                         tuple(sorted(task.model_params.items())), task.overrides)


@functools.lru_cache(maxsize=256)
def _setup_cached(disc: str, family: str, mixture_json: str, model_params: tuple,
                  overrides: tuple):
    from .. import symbolic as sym
    from ..mixtures.distributions import superposition_from_dict
    from ..symbolic.epsilon import solve_epsilon, spectral_radius
    from ..errors import InadmissibleError
    from ..mixtures.matching import mixture_k2
    from ..simulation.setup import SimulationSetup, setup_from_model

    mixture = json.loads(mixture_json)
    sp = superposition_from_dict(mixture)
    params = {**dict(model_params), **dict(overrides)}
    omega2, lam, c, d = (float(params[n]) for n in ("omega2", "lam", "c", "d"))
    vbar, sigma2, k2 = mixture_k2(sp, c, d)
    info = {"vbar": vbar, "sigma2": sigma2, "k2": k2, "omega2": omega2, "lam": lam, "c": c,
            "d": d}
    if "epsilon" not in params:
        # the path of `symfall match` + `symfall simulate`: ε from (epsilonequation)
        sol = solve_epsilon(omega2, lam, k2, disc)
        sol.require_admissible()
        model = {"params": {"omega2": omega2, "lam": lam}, "discretisation": disc,
                 "mixture": {**mixture, "mean": vbar, "variance": sigma2, "k2": k2,
                             "epsilon": sol.to_dict()}}
        setup = setup_from_model(model)
        info["epsilon_source"] = "solved"
    else:
        # ε given: the recursion with that ε (its variance then need not be σ², NOTES.md §3)
        eps = float(params["epsilon"])
        if not eps > 0:
            raise InadmissibleError(f"inadmissible ε = {eps:g}: ε must be > 0")
        coef = tuple(float(x) for x in sym.ar2_coefficients_function(disc)(
            eps, omega2, lam, vbar, math.sqrt(k2)))
        rho = spectral_radius(eps, omega2, lam, disc)
        if not all(math.isfinite(x) for x in coef) or not rho < 1.0:
            raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion is not stationary "
                                    f"(spectral radius {rho:.6g} >= 1)")
        comps = []
        for comp in mixture["components"]:
            comps.append((float(comp["a"]), float(comp["b"]), float(comp.get("mode", math.nan))))
        setup = SimulationSetup(disc, eps, omega2, lam, vbar, math.sqrt(k2), family,
                                float(mixture["weight"]), (comps[0], comps[1]), coef, rho)
        info["epsilon_source"] = "override"
    info["epsilon"] = setup.eps
    info["spectral_radius"] = setup.spectral_radius
    return setup, info, sp


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError, AttributeError):
        return f"{socket.gethostname()}:{os.getpid()}"


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, SymfallError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _failed_row(task: Task, error: str, wall: float = 0.0, worker: str | None = None) -> dict:
    from .. import __version__

    row = {name: None for name, _ in COLUMNS}
    row.update(task.input_row())
    row.update(status="failed", error=error, wall_s=float(wall), worker=worker,
               finished_at=_now(), symfall_version=__version__)
    return row


def run_task(task: Task, chunk: int = DEFAULT_CHUNK) -> dict:
    """Run one task; returns its row (:data:`COLUMNS`).  Never raises for the task's own errors.

    Simulates the recursion (newmain) with the C kernel in chunks of ``chunk`` steps
    (:func:`simulate_chunks`) and summarises it with :func:`symfall.patterns.pattern_statistics`
    (threshold per the task; W1 target the task's mixture; read min(chunk, :data:`STATS_CHUNK`)
    samples at a time).  Memory is bounded: with N ≤ chunk
    the trajectory is kept in memory (8N bytes); a longer one is written chunk by chunk to a
    temporary ``.npy`` file (8N bytes of local disk, deleted after) that the statistics read
    memory-mapped, ``chunk`` samples at a time.  A failure of any stage gives a row with
    ``status = "failed"`` and ``error`` its one-line message.
    """
    from .. import __version__
    from ..patterns.statistics import pattern_statistics

    t0 = time.perf_counter()
    worker = _worker_name()
    tmpdir = None
    try:
        setup, info, sp = _setup(task)
        if task.random_init:
            v0 = v1 = math.nan
        else:
            v0 = setup.vbar if task.v0 is None else task.v0
            v1 = setup.vbar if task.v1 is None else task.v1
        blocks = simulate_chunks(setup, task.steps, task.seed, v0, v1, task.burn_in,
                                 task.random_init, chunk)
        if task.steps <= chunk:
            traj = next(blocks)
        else:
            from ..io import make_temp_dir

            tmpdir = str(make_temp_dir("sweep"))
            path = os.path.join(tmpdir, "trajectory.npy")
            mm = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64,
                                           shape=(task.steps,))
            pos = 0
            for block in blocks:
                mm[pos:pos + block.size] = block
                pos += block.size
            mm.flush()
            del mm
            traj = np.load(path, mmap_mode="r")
        if isinstance(task.threshold, str):
            thr = task.model_params["threshold"] if task.threshold == "model" else None
        else:
            thr = task.threshold
        stats = pattern_statistics(traj, threshold=thr, target=sp, windows=task.windows,
                                   chunk=min(chunk, STATS_CHUNK), max_lag=MAX_LAG,
                                   threshold_rule=task.threshold if isinstance(task.threshold, str)
                                   else "given")
        del traj
        row = {name: None for name, _ in COLUMNS}
        row.update(task.input_row())
        row.update({k: info[k] for k in ("omega2", "lam", "c", "d", "vbar", "sigma2", "k2",
                                         "epsilon", "epsilon_source", "spectral_radius")})
        row.update(v0=None if task.random_init else float(v0),
                   v1=None if task.random_init else float(v1))
        d = stats.to_dict()
        row.update(
            threshold=d["threshold"], mean=d["mean"], variance=d["variance"],
            share_above=d["share_above"], excursions=d["excursions"],
            excursion_rate_per_1000_steps=d["excursion_rate_per_1000_steps"],
            excursion_mean_duration_steps=d["excursion_mean_duration_steps"],
            w1=d["w1"], w1_bin_width=d["w1_bin_width"],
            window_spread_mean=d["window_spread"]["mean"],
            window_spread_variance=d["window_spread"]["variance"],
            window_spread_share_above=d["window_spread"]["share_above"],
            **{f"acf_{k}": d["acf"][k] for k in range(1, MAX_LAG + 1)},
        )
        row.update(status="ok", error=None, wall_s=time.perf_counter() - t0, worker=worker,
                   finished_at=_now(), symfall_version=__version__)
        return row
    except Exception as exc:  # noqa: BLE001 - a task's failure is its row, the sweep goes on
        return _failed_row(task, _one_line(exc), time.perf_counter() - t0, worker)
    finally:
        if tmpdir is not None:
            from ..io import remove_temp_dir

            remove_temp_dir(tmpdir)


# ============================================================================================
# The results
# ============================================================================================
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
    # derived parameters
    ("vbar", "float"), ("sigma2", "float"), ("k2", "float"), ("epsilon", "float"),
    ("epsilon_source", "str"), ("spectral_radius", "float"),
    # pattern statistics
    ("threshold", "float"), ("mean", "float"), ("variance", "float"),
    *((f"acf_{k}", "float") for k in range(1, MAX_LAG + 1)),
    ("share_above", "float"), ("excursions", "int"),
    ("excursion_rate_per_1000_steps", "float"), ("excursion_mean_duration_steps", "float"),
    ("w1", "float"), ("w1_bin_width", "float"),
    ("window_spread_mean", "float"), ("window_spread_variance", "float"),
    ("window_spread_share_above", "float"),
    # bookkeeping
    ("wall_s", "float"), ("worker", "str"), ("finished_at", "str"), ("symfall_version", "str"),
)
_COLUMN_NAMES = tuple(name for name, _ in COLUMNS)


def _clean(row: Mapping[str, Any]) -> dict:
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


class _Store:
    """Results on disk: read back (raw, possibly with duplicates), appended to, compacted."""

    path: Path

    def read_raw(self) -> list[dict]:
        raise NotImplementedError

    def append(self, rows: Sequence[Mapping]) -> None:
        raise NotImplementedError

    def compact(self, rows: Sequence[Mapping]) -> None:
        raise NotImplementedError

    def rows(self) -> list[dict]:
        """The stored rows, deduplicated by key (:func:`dedupe`)."""
        return dedupe(self.read_raw())


class ParquetStore(_Store):
    """A directory ``RESULTS.parquet/`` of Parquet part files.

    Each batch of completed rows is one part file, written to a hidden temporary name in the
    directory, fsynced, and renamed into place (atomic), so a crash loses at most the batch in
    memory and never leaves a partial part; readers take every ``part-*.parquet`` and
    deduplicate by key.  :meth:`compact` rewrites the deduplicated rows as one part and removes
    the older ones.  The directory reads as one table with ``pyarrow.parquet.read_table(path)``
    (or pandas/polars) once the sweep has ended.
    """

    def __init__(self, path: Path):
        self.path = path
        if path.exists() and not path.is_dir():
            raise SymfallError(f"{path} is a file: Parquet results are a directory of part files")
        if path.is_dir():  # symfall deletes parts when it compacts: nothing else may be there
            for entry in sorted(path.iterdir()):
                if not (entry.is_file() and not entry.is_symlink()
                        and _PART_NAME.fullmatch(entry.name)):
                    raise SymfallError(f"{path} holds {entry.name}, which symfall sweep did not "
                                       "write: Parquet results need a folder of their own")

    def _parts(self) -> list[Path]:
        if not self.path.is_dir():
            return []
        return sorted(p for p in self.path.iterdir()
                      if p.name.startswith("part-") and p.name.endswith(".parquet"))

    @staticmethod
    def _schema():
        import pyarrow as pa

        types = {"str": pa.string(), "float": pa.float64(), "int": pa.int64(), "bool": pa.bool_()}
        return pa.schema([(name, types[kind]) for name, kind in COLUMNS],
                         metadata={"symfall.sweep": SCHEMA})

    def read_raw(self) -> list[dict]:
        import pyarrow.parquet as pq

        rows: list[dict] = []
        for part in self._parts():
            try:
                table = pq.read_table(part)
            except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
                raise SymfallError(f"{part} is not a readable Parquet file ({_one_line(exc)})") \
                    from None
            meta = table.schema.metadata or {}
            if meta.get(b"symfall.sweep") != SCHEMA.encode() or \
                    tuple(table.column_names) != _COLUMN_NAMES:
                raise SymfallError(f"{part} was not written by symfall sweep ({SCHEMA})")
            rows.extend(table.to_pylist())
        return rows

    def _write(self, rows: Sequence[Mapping], tag: str) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.path.mkdir(exist_ok=True)
        table = pa.Table.from_pylist([_clean(r) for r in rows], schema=self._schema())
        name = f"part-{time.time_ns():020d}-{tag}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        try:
            with open(tmp, "wb") as fh:
                pq.write_table(table, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return self.path / name

    def append(self, rows: Sequence[Mapping]) -> None:
        if rows:
            self._write(rows, "batch")

    def compact(self, rows: Sequence[Mapping]) -> None:
        old = self._parts()
        if len(old) <= 1 and len(rows) == len(self.read_raw()):
            return
        new = self._write(rows, "compact")
        for part in old:
            if part != new:
                part.unlink(missing_ok=True)


#: The names of the files of a Parquet results folder: parts, and a part being written.
_PART_NAME = re.compile(r"\.?part-\d{20}-(batch|compact)-[0-9a-f]{8}\.parquet(\.tmp)?")


class CsvStore(_Store):
    """One CSV file: a header of :data:`COLUMNS`, then one row per completed task.

    Rows are appended as single writes, flushed and fsynced; a crash can leave only a partial
    last line, which a reader ignores and the next run cuts off before appending.  Floats are
    written as Python's shortest round-trip repr; an empty field is null.  :meth:`compact`
    rewrites the deduplicated rows atomically.
    """

    def __init__(self, path: Path):
        self.path = path
        if path.exists() and not path.is_file():
            raise SymfallError(f"{path} is not a file")

    @staticmethod
    def _format(row: Mapping) -> list[str]:
        out = []
        for name, kind in COLUMNS:
            v = row[name]
            if v is None:
                out.append("")
            elif kind == "float":
                out.append(repr(float(v)))
            elif kind == "bool":
                out.append("true" if v else "false")
            else:
                out.append(str(v))
        return out

    @staticmethod
    def _parse(fields: list[str]) -> dict:
        row = {}
        for (name, kind), text in zip(COLUMNS, fields):
            if text == "":
                row[name] = None
            elif kind == "float":
                row[name] = float(text)
            elif kind == "int":
                row[name] = int(text)
            elif kind == "bool":
                row[name] = text == "true"
            else:
                row[name] = text
        return row

    def _text(self, rows: Sequence[Mapping], header: bool) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        if header:
            w.writerow(_COLUMN_NAMES)
        for r in rows:
            w.writerow(self._format(_clean(r)))
        return buf.getvalue()

    def read_raw(self) -> list[dict]:
        if not self.path.exists():
            return []
        try:
            text = self.path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SymfallError(f"cannot read {self.path} as CSV results "
                               f"({_one_line(exc)})") from None
        if not text:
            return []
        if not text.endswith("\n"):  # a partial last line (a crash mid-write): not a row
            text = text[: text.rfind("\n") + 1]
        records = list(csv.reader(io.StringIO(text)))
        if not records or tuple(records[0]) != _COLUMN_NAMES:
            raise SymfallError(f"{self.path} is not a symfall sweep results file ({SCHEMA}): "
                               "its header differs")
        rows = []
        for i, fields in enumerate(records[1:], start=2):
            if len(fields) != len(COLUMNS):
                raise SymfallError(f"{self.path} line {i}: {len(fields)} fields, expected "
                                   f"{len(COLUMNS)}")
            try:
                rows.append(self._parse(fields))
            except ValueError:
                raise SymfallError(f"{self.path} line {i}: a malformed value") from None
        return rows

    def append(self, rows: Sequence[Mapping]) -> None:
        if not rows:
            return
        new = not self.path.exists() or self.path.stat().st_size == 0
        with open(self.path, "r+b" if not new else "wb") as fh:
            if not new:
                data = fh.read()
                cut = data.rfind(b"\n") + 1
                if cut != len(data):  # drop a partial last line before appending
                    fh.truncate(cut)
                fh.seek(0, os.SEEK_END)
            fh.write(self._text(rows, header=new).encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())

    def compact(self, rows: Sequence[Mapping]) -> None:
        from ..io import atomic_write_text

        atomic_write_text(self.path, self._text(rows, header=True))


def open_store(path: str | os.PathLike) -> _Store:
    """The results store of ``path``: ``*.parquet`` (a directory of parts) or ``*.csv``.

    Checks the location (the parent directory exists; the format is known; existing results
    are readable) without writing anything.
    """
    p = Path(path)
    lower = p.name.lower()
    if not p.parent.exists():
        raise SymfallError(f"cannot write {p}: directory {p.parent} does not exist")
    if lower.endswith(".parquet"):
        try:
            import pyarrow  # noqa: F401
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise SymfallError(f"Parquet results need pyarrow: {INSTALL_HINT}; or use a .csv "
                               "file") from None
        store: _Store = ParquetStore(p)
    elif lower.endswith(".csv"):
        store = CsvStore(p)
    else:
        raise SymfallError(f"cannot tell the results format of {p}: use a .parquet or .csv name")
    store.read_raw()  # refuse unreadable or foreign results before running anything
    return store


def read_results(path: str | os.PathLike) -> list[dict]:
    """The rows of a sweep's results (Parquet directory or CSV), one per key (:func:`dedupe`)."""
    p = Path(path)
    if not p.exists():
        raise SymfallError(f"no such results: {p}")
    return open_store(p).rows()


# ============================================================================================
# Progress and summary
# ============================================================================================
class Progress:
    """A one-line progress bar on a stream (stderr): done, running, failed, rate, ETA.

    On a terminal the line is redrawn in place (``\\r``) at most 10 times a second; otherwise a
    full line is printed at most every 10 s, and at the end.
    """

    def __init__(self, total: int, stream=None, width: int = 24):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self.t0 = time.perf_counter()
        self._last = -math.inf
        self._shown = False

    def line(self, done: int, running: int, failed: int) -> str:
        elapsed = time.perf_counter() - self.t0
        rate = done / elapsed if elapsed > 0 else 0.0
        frac = done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        eta = (self.total - done) / rate if rate > 0 else math.nan
        eta_s = "--" if not math.isfinite(eta) else _duration(eta)
        return (f"[{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} done, "
                f"{running} running, {failed} failed, {rate:.2f} tasks/s, eta {eta_s}")

    def update(self, done: int, running: int, failed: int, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self._last < (0.1 if self.tty else 10.0):
            return
        self._last = now
        text = self.line(done, running, failed)
        if self.tty:
            self.stream.write("\r" + text + "\x1b[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._shown = True

    def finish(self, done: int, running: int, failed: int) -> None:
        self.update(done, running, failed, force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


#: The inputs that make a configuration (every input but the seed), in label order.
_CONFIG_COLUMNS = ("model", "family", "superposition", "supports", "modes", "midpoints",
                   "weight", "discretisation", "omega2", "lam", "c", "d",
                   "epsilon_override", "v0", "v1", "random_init", "steps", "burn_in",
                   "threshold_rule", "windows")


def _config_label(task: Task, varying: Sequence[str], common: Mapping[str, str]) -> str:
    row = task.input_row()
    row["epsilon_override"] = dict(task.overrides).get("epsilon")
    parts = []
    for name in varying:
        v = row.get(name)
        if v is None or v == "":
            continue
        if name in ("model", "family", "superposition"):
            parts.append(str(v))
            continue
        if common.get(name) == json.dumps(v, default=str):  # the usual value: not shown
            continue
        if name == "epsilon_override":
            parts.append(f"epsilon={v:g}")
        else:
            parts.append(f"{name}={v:g}" if isinstance(v, float) else f"{name}={v}")
    return " ".join(parts) or "all tasks"


def _mean_sd(values: Sequence[float]) -> str:
    xs = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not xs:
        return "n/a"
    if len(xs) == 1:
        return f"{xs[0]:.4g}"
    return f"{np.mean(xs):.4g} ± {np.std(xs, ddof=1):.2g}"


def summary_table(tasks: Sequence[Task], rows: Mapping[str, Mapping], max_groups: int = 20) -> str:
    """A table of the sweep's results, one line per configuration (every input but the seed).

    Columns: tasks, ok, failed, and over the seeds of a configuration mean ± sd of the share of
    time above the threshold, of the excursion rate (per 1000 steps) and of W1 (velocity), and
    the mean wall time per task (s).  ``rows`` maps key → row (deduplicated results).
    """
    labels_of = {}
    varying = []
    probe = [dict(t.input_row(), epsilon_override=dict(t.overrides).get("epsilon")) for t in tasks]
    common: dict[str, str] = {}
    for name in _CONFIG_COLUMNS:
        values = [json.dumps(p.get(name), default=str) for p in probe]
        if len(set(values)) > 1:
            varying.append(name)
            common[name] = max(set(values), key=values.count)
    groups: dict[str, list[Task]] = {}
    for t in tasks:
        label = _config_label(t, varying, common)
        labels_of[t.key] = label
        groups.setdefault(label, []).append(t)
    header = ("configuration", "tasks", "ok", "failed", "share above", "exc/1000 steps", "W1",
              "wall/task")
    lines = []
    total_ok = total_failed = 0
    walls_all = []
    for label, ts in groups.items():
        rs = [rows[t.key] for t in ts if t.key in rows]
        ok = [r for r in rs if r["status"] == "ok"]
        failed = sum(1 for r in rs if r["status"] != "ok")
        total_ok += len(ok)
        total_failed += failed
        walls = [r["wall_s"] for r in rs if r.get("wall_s") is not None]
        walls_all.extend(walls)
        lines.append((label, str(len(ts)), str(len(ok)), str(failed),
                      _mean_sd([r["share_above"] for r in ok]),
                      _mean_sd([r["excursion_rate_per_1000_steps"] for r in ok]),
                      _mean_sd([r["w1"] for r in ok]),
                      f"{np.mean(walls):.3g} s" if walls else "n/a"))
    shown = lines[:max_groups]
    more = len(lines) - len(shown)
    total = ("total", str(len(tasks)), str(total_ok), str(total_failed), "", "", "",
             f"{np.mean(walls_all):.3g} s" if walls_all else "n/a")
    table = [header, *shown, total]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]

    def fmt(r):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(r, widths))).rstrip()

    out = [fmt(header), "  ".join("-" * w for w in widths)]
    out += [fmt(r) for r in shown]
    if more:
        out.append(f"… {more} more configurations")
    out.append(fmt(total))
    return "\n".join(out)


# ============================================================================================
# The Dask driver
# ============================================================================================
def require_dask() -> None:
    """Raise :class:`SymfallError` with :data:`INSTALL_HINT` unless dask.distributed imports."""
    try:
        import dask  # noqa: F401
        import distributed  # noqa: F401
    except ImportError:
        raise SymfallError(INSTALL_HINT) from None


def _kernel_plugin():
    """A :class:`distributed.WorkerPlugin` that loads the C kernel when a worker starts.

    Registered once per sweep; the scheduler runs it on every worker that joins, restarted ones
    included, so each worker process compiles (or loads from the cache) the kernel once.
    """
    from distributed.diagnostics.plugin import WorkerPlugin

    class SymfallKernelPlugin(WorkerPlugin):
        name = "symfall-kernel"

        def setup(self, worker):  # noqa: D401 - dask API
            import symfall.sweep.driver

            symfall.sweep.driver.warm_kernel()

    return SymfallKernelPlugin()


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def local_cluster(workers: int | None = None):
    """The local cluster of a sweep: ``workers`` (default: the cores) single-threaded processes.

    No dashboard (its HTTP server on a free port, so that two sweeps on one machine do not
    clash), logs below ERROR silenced.  Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in
    its workers by default, which turns off glibc's dynamic mmap threshold: every trajectory-
    sized array is then a fresh mmap and its pages are faulted in again, and a task of 10⁶ steps
    takes about 1.4 times as long; the sweep's workers run without it (their memory is bounded
    by the chunk, see :func:`run_task`).  Dask's statistical profiler (a stack sample every
    10 ms, for the dashboard the local cluster does not serve) is off as well: a few per cent per
    task on this machine's two cores.
    """
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                          "distributed.worker.profile.enabled": False}):
        return LocalCluster(n_workers=workers or _cores(), threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=logging.ERROR,
                            scheduler_kwargs={"dashboard_address": ":0"})


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    total : tasks in the spec (duplicates merged); skipped : already done before this run;
    ran : tasks run now; failed : tasks whose row is ``failed`` in the results now (this run's
    and earlier ones'); duplicates : duplicate tasks merged; wall_s : seconds of this run;
    workers : worker threads in the cluster at the start; rows : key → row of the spec's tasks.
    """

    total: int
    skipped: int
    ran: int
    failed: int
    duplicates: int
    wall_s: float
    workers: int
    rows: dict = field(repr=False)


def run_sweep(spec: str | os.PathLike | Sweep, output: str | os.PathLike, *,
              client=None, scheduler: str | None = None, workers: int | None = None,
              chunk: int = DEFAULT_CHUNK, batch: int | None = None,
              progress: bool | Any = True, flush_seconds: float = 1.0,
              on_row: Callable[[dict, Any], None] | None = None) -> SweepResult:
    """Run a sweep on Dask and write its results; returns a :class:`SweepResult`.

    Parameters
    ----------
    spec : a spec path (validated whole first, :func:`load_spec`) or a :class:`Sweep`.
    output : ``*.parquet`` (a directory of part files) or ``*.csv``; existing results are kept,
        the tasks with an ``ok`` row there are skipped (failed ones are run again).
    client : an existing ``distributed.Client`` to use (it is not closed).
    scheduler : the address of an existing scheduler (``tcp://host:8786``).
    workers : the number of local worker processes (default: one per core); local only.
    chunk : steps per simulated chunk and samples per statistics read (memory bound).
    batch : tasks per Dask task (default :func:`bundle_size`'s choice); a bundle's rows are
        written when the bundle completes.
    progress : True (stderr), False, or a stream to draw the progress bar on.
    flush_seconds : Parquet: completed rows are written as one part file at least this often.
    on_row : called as ``on_row(row, client)`` after each row is recorded (tests, monitoring).

    The tasks go to Dask in bundles (:func:`bundle_size`, ``batch``), a window of
    2·threads + 2 bundles in flight.  Every submitted task's row is recorded exactly once: a
    worker that dies has its bundles re-run elsewhere by the scheduler (after
    ``distributed.scheduler.allowed-failures`` deaths the bundle's tasks are recorded as failed:
    ``KilledWorker``); the driver writes rows, workers never do, and it ignores a second result
    for a key it has recorded.
    """
    t_start = time.perf_counter()
    require_dask()
    sweep = spec if isinstance(spec, Sweep) else load_spec(spec)
    store = open_store(output)
    chunk = _int(chunk, "chunk", 1)
    if batch is not None:
        batch = _int(batch, "the batch size", 1)
    if client is not None and (scheduler is not None or workers is not None):
        raise SymfallError("give a client, or a scheduler address, or a number of workers")
    if scheduler is not None and workers is not None:
        raise SymfallError("--workers sets up a local cluster; with --scheduler the cluster's "
                           "own workers run the tasks")
    if workers is not None:
        workers = _int(workers, "the number of workers", 1)
    stream = sys.stderr if progress is True else (progress or None)

    existing = store.rows()
    done_ok = {r["key"] for r in existing if r["status"] == "ok"}
    pending = [t for t in sweep.tasks if t.key not in done_ok]
    skipped = len(sweep.tasks) - len(pending)
    if stream is not None and skipped:
        stream.write(f"symfall sweep: {skipped} of {len(sweep.tasks)} tasks already in "
                     f"{output}, skipped\n")

    own_cluster = own_client = None
    nthreads = 0
    written: set[str] = set()
    try:
        if pending:
            from distributed import Client

            if client is None:
                if scheduler is not None:
                    try:
                        own_client = client = Client(scheduler, timeout="30s")
                    except (OSError, TimeoutError, ValueError) as exc:
                        raise SymfallError(f"cannot connect to the scheduler {scheduler}: "
                                           f"{_one_line(exc)}") from None
                else:
                    # load (compile) the kernel here first: the workers then find it cached
                    if warm_kernel() is None:
                        raise SymfallError(f"no working C compiler ({_KERNEL['error']}); "
                                           "sweeps need the C backend")
                    own_cluster = local_cluster(workers)
                    own_client = client = Client(own_cluster)
            _register(client)
            nthreads = sum(client.nthreads().values()) or 1
            if stream is not None:
                stream.write(f"symfall sweep: {len(pending)} tasks on {nthreads} worker "
                             f"thread{'s' if nthreads != 1 else ''}\n")
            _drive(client, pending, store, chunk, nthreads, stream, flush_seconds, on_row,
                   written, batch)
    finally:
        for obj in (own_client, own_cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # noqa: BLE001 - closing must not mask the real error
                    pass

    rows = store.rows()
    by_key = {r["key"]: r for r in rows}
    order = {t.key: i for i, t in enumerate(sweep.tasks)}
    rows.sort(key=lambda r: order.get(r["key"], len(order)))
    if written or len(store.read_raw()) != len(rows):
        store.compact(rows)
    spec_rows = {t.key: by_key[t.key] for t in sweep.tasks if t.key in by_key}
    failed = sum(1 for r in spec_rows.values() if r["status"] != "ok")
    if stream is not None:
        stream.write(summary_table(sweep.tasks, spec_rows) + "\n")
    return SweepResult(len(sweep.tasks), skipped, len(written), failed, sweep.duplicates,
                       time.perf_counter() - t_start, nthreads, spec_rows)


def _register(client) -> None:
    plugin = _kernel_plugin()
    register = getattr(client, "register_plugin", None) or client.register_worker_plugin
    register(plugin, name="symfall-kernel")


def bundle_size(pending: Sequence[Task], nthreads: int, batch: int | None = None) -> int:
    """Tasks per Dask task: ``batch``, or about :data:`BUNDLE_STEPS` steps of work each.

    Dask costs a few milliseconds of scheduler and client time per task; a task of 10⁶ steps
    takes some 50 ms, so single tasks would spend a tenth of a core on bookkeeping.  Bundles of
    about 4·10⁶ steps make it a few percent, while there stay at least 8 bundles per worker
    thread for the balance at the end (and a single task per bundle for small sweeps).
    """
    if batch is not None:
        return _int(batch, "the batch size", 1)
    if not pending:
        return 1
    mean_steps = sum(t.steps + t.burn_in for t in pending) / len(pending)
    by_work = max(1, int(round(BUNDLE_STEPS / mean_steps)))
    by_balance = max(1, len(pending) // (8 * max(1, nthreads)))
    return min(by_work, by_balance)


def run_tasks(tasks: Sequence[Task], chunk: int = DEFAULT_CHUNK) -> list[dict]:
    """:func:`run_task` for each of ``tasks``, in order: one Dask task of a sweep."""
    return [run_task(t, chunk) for t in tasks]


def _drive(client, pending: Sequence[Task], store: _Store, chunk: int, nthreads: int, stream,
           flush_seconds: float, on_row, written: set[str], batch: int | None) -> None:
    """Submit ``pending`` in bundles, a window of them in flight; record the rows as they come."""
    from distributed import as_completed

    size = bundle_size(pending, nthreads, batch)
    bundles = [list(pending[i:i + size]) for i in range(0, len(pending), size)]
    queue = iter(bundles)
    window = 2 * nthreads + 2
    by_dask_key: dict = {}
    ac = as_completed([], with_results=True, raise_errors=False)
    in_flight = 0

    def submit_next() -> bool:
        nonlocal in_flight
        bundle = next(queue, None)
        if bundle is None:
            return False
        digest = hashlib.sha256("".join(t.key for t in bundle).encode()).hexdigest()
        fut = client.submit(run_tasks, bundle, chunk, key=f"symfall-sweep-{digest}", pure=False)
        by_dask_key[fut.key] = bundle
        ac.add(fut)
        in_flight += 1
        return True

    for _ in range(window):
        if not submit_next():
            break
    bar = Progress(len(pending), stream) if stream is not None else None
    buffer: list[dict] = []
    last_flush = time.perf_counter()
    failed = 0
    csv_store = isinstance(store, CsvStore)
    try:
        for fut, result in ac:
            bundle = by_dask_key.pop(fut.key, None)
            if bundle is None:  # a second report of a future already recorded
                continue
            in_flight -= 1
            if isinstance(result, list) and [r.get("key") for r in result] == \
                    [t.key for t in bundle]:
                rows = result
            else:  # the bundle could not run: KilledWorker, a cancelled future, lost data …
                exc = result if isinstance(result, BaseException) else \
                    RuntimeError(f"unexpected result {type(result).__name__}")
                rows = [_failed_row(t, _one_line(exc)) for t in bundle]
            fut.release()
            submit_next()
            for row in rows:
                if row["key"] in written:
                    continue
                written.add(row["key"])
                failed += row["status"] != "ok"
                buffer.append(row)
            now = time.perf_counter()
            if csv_store or now - last_flush >= flush_seconds or in_flight == 0:
                store.append(buffer)
                buffer = []
                last_flush = now
            if on_row is not None:
                for row in rows:
                    on_row(row, client)
            if bar is not None:
                running = min(in_flight, nthreads)
                bar.update(len(written), min(running * size, len(pending) - len(written)),
                           failed)
    finally:
        store.append(buffer)  # also on Ctrl-C: what completed is kept
        if bar is not None:
            bar.finish(len(written), 0, failed)
