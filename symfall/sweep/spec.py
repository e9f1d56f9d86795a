r"""A sweep's spec: the TOML file (``docs/sweeps.md``), validated whole and expanded into tasks.

:func:`load_spec` reads the file and :func:`parse_spec` checks and expands it: ``[defaults]``
fill in what a table does not set, each ``[[grid]]`` expands to the cartesian product of its
axes (:func:`symfall.sweep.values.axis_values`) and each ``[[task]]`` is one task.  A bad spec
is one :class:`~symfall.errors.SymfallError` and nothing is run or written.  Each
:class:`Task` is keyed by the SHA-256 of its canonical inputs (:meth:`Task.inputs`: the model
file's SHA-256, not its path, and every input with its default resolved), so equivalent
spellings share a key and duplicates are merged.

The ``noise`` key (beyond the paper, docs/paper.md §7): ``"iid"``, the paper's noise, or
``"markov"``, the regime-switching noise whose part follows a two-state chain of persistence κ
(``kappa``; default the model mixture's chain for superposition "model", else the fit's
``parts.chain.kappa``); the task's mixture then carries ``noise`` and ``chain`` as a model
file's does (docs/model-file.md), and its key ``noise`` and ``kappa`` (an iid task's key is
what it was before the key existed).

Units: ω² per step², λ per step; ε, c, d, κ dimensionless; velocities (v_0, v_1, thresholds,
supports, modes, midpoints) in the model's velocity unit; steps and burn-in in steps.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..errors import SymfallError
from ..vocabulary import EXAMPLE1_SUPPORTS
from .models import ModelInfo, build_mixture, load_model_info
from .values import DEFAULTS, MAX_TASKS, OVERRIDES, axis_values, single_value

__all__ = ["SCHEMA", "Task", "Sweep", "task_inputs", "task_key", "parse_spec", "read_toml", "load_spec"]

#: Schema tag of a sweep's task keys and results.
SCHEMA = "symfall.sweep/2"


def _fmt_pair(p) -> str | None:
    """A pair (x1, x2) as the results' text "x1,x2" (None stays None)."""
    return None if p is None else ",".join(repr(float(x)) for x in p)


def _fmt_supports(s) -> str | None:
    """Two supports ((a1, b1), (a2, b2)) as the results' text "a1,b1:a2,b2"."""
    return None if s is None else ":".join(_fmt_pair(pair) for pair in s)


@dataclass(frozen=True)
class Task:
    """One task of a sweep: every input, resolved, and the mixture built from them.

    The inputs (:meth:`inputs`) define :attr:`key`; ``mixture`` (family, w, the two components:
    :meth:`symfall.mixtures.superposition.Superposition.to_dict`) and the model's ω², λ, c, d,
    threshold are derived from them on the client, so a worker needs no model file.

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
    seed : the seed (trajectory 0 of :func:`symfall.simulation.streams.trajectory_generators`).
    steps : N velocities summarised; burn_in : steps dropped before them.
    discretisation : "paper" or "consistent" (resolved from the model's when not given).
    threshold : "model" (``parts.threshold``), "otsu", or a velocity.
    windows : windows of the long-time spread.
    noise : "iid" (the paper's) or "markov" (the regime-switching noise, beyond the paper).
    kappa : the chain's persistence κ for "markov" (dimensionless), None for "iid".
    reading : the model's reading noise (:attr:`symfall.sweep.models.ModelInfo.reading`;
        derived from the model file, so not an input of the key): the simulation is read as
        the data were before its robust bursts are counted.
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
    noise: str = "iid"
    kappa: float | None = None
    reading: dict | None = field(default=None, repr=False)

    def inputs(self) -> dict:
        """The canonical inputs that define the key (defaults resolved; JSON-ready)."""
        return task_inputs(self.model_sha256, self.family, self.superposition, self.supports,
                           self.modes, self.midpoints, self.weight, dict(self.overrides),
                           self.v0, self.v1, self.random_init, self.seed, self.steps,
                           self.burn_in, self.discretisation, self.threshold, self.windows,
                           self.noise, self.kappa)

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
            "windows": self.windows, "noise": self.noise, "kappa": self.kappa,
        }


def task_inputs(model_sha256, family, superposition, supports, modes, midpoints, weight,
                overrides: Mapping[str, float], v0, v1, random_init, seed, steps, burn_in,
                discretisation, threshold, windows, noise: str = "iid",
                kappa: float | None = None) -> dict:
    """The canonical input dict of a task (see :class:`Task`); its JSON's SHA-256 is the key.

    ``noise`` and ``kappa`` enter it for the regime-switching noise only, so an iid task keeps
    the key it had before the ``noise`` key existed."""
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
        **{name: fl(overrides.get(name)) for name in OVERRIDES},
        "v0": fl(v0), "v1": fl(v1), "random_init": bool(random_init),
        "seed": int(seed), "steps": int(steps), "burn_in": int(burn_in),
        "discretisation": discretisation,
        "threshold": threshold if isinstance(threshold, str) else float(threshold),
        "windows": int(windows),
        **({"noise": noise, "kappa": float(kappa)} if noise != "iid" else {}),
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
# One task from a merged point (defaults + grid point or task table)
# --------------------------------------------------------------------------------------------
def _require(point: Mapping[str, Any], where: str) -> None:
    """Refuse a point without a model, a seed or steps."""
    for required in ("model", "seed", "steps"):
        if required not in point:
            raise SymfallError(f"{where}: no {required!r} (set it in the task, its grid or "
                               "[defaults])")


def _model(path: str, where: str, base: Path, models: dict[str, ModelInfo]) -> ModelInfo:
    """The model file of a task, loaded once per path (``models`` caches it)."""
    if path not in models:
        try:
            models[path] = load_model_info(path, base)
        except SymfallError as exc:
            raise SymfallError(f"{where}: {exc}") from None
    return models[path]


def _family(p: Mapping[str, Any], kind: str, info: ModelInfo, where: str) -> str:
    """The task's family: given, or the model's mixture's for superposition "model"."""
    family = p.get("family")
    if family is None:
        if kind == "model" and info.mixture is not None:
            family = info.mixture.get("family")
        else:
            raise SymfallError(f"{where}: no 'family' (uniform, wigner or triangular)")
    return family


def _shape(p: Mapping[str, Any], kind: str, family: str) -> tuple:
    """(supports, modes, midpoints, weight) where they apply to the superposition ``kind``.

    Supports and modes apply to the rule of thumb, midpoints to moment matching, modes and
    midpoints to the triangular family; elsewhere they are left out (so one grid can cross
    them), and do not enter the key.
    """
    tri = family == "triangular"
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
    return supports, modes, midpoints, weight


def _check_run(p: Mapping[str, Any], info: ModelInfo, where: str) -> None:
    """Refuse a threshold, initial values or windows the task cannot run with."""
    if p["threshold"] == "model" and info.threshold is None:
        raise SymfallError(f"{where}: threshold \"model\" but model {p['model']} has no "
                           "parts.threshold")
    if p["random_init"] and (p.get("v0") is not None or p.get("v1") is not None):
        raise SymfallError(f"{where}: give either v0/v1 or random_init = true, not both")
    if p["windows"] > p["steps"]:
        raise SymfallError(f"{where}: windows ({p['windows']}) cannot exceed steps "
                           f"({p['steps']})")


def _noise(p: Mapping[str, Any], kind: str, info: ModelInfo, where: str) -> tuple:
    """(noise, κ) of a task: ``noise`` given, else the model mixture's (superposition "model"),
    else "iid"; κ for "markov" only (left out of an iid task, like ``supports`` elsewhere):
    ``kappa`` given, else the model mixture's ``chain.kappa`` (superposition "model"), else the
    fit's ``parts.chain.kappa``."""
    own = (info.mixture or {}) if kind == "model" else {}
    noise = p.get("noise") or own.get("noise", "iid")
    if noise == "iid":
        return "iid", None
    kappa = p.get("kappa")
    if kappa is None and own.get("noise") == "markov":
        kappa = (own.get("chain") or {}).get("kappa")
    if kappa is None:
        kappa = (info.parts.get("chain") or {}).get("kappa")
    if kappa is None:
        raise SymfallError(f"{where}: noise \"markov\" needs kappa: model {info.path} has no "
                           "parts.chain (fit it again with `symfall fit`, or set kappa)")
    return "markov", float(kappa)


def _mixture(info: ModelInfo, family: str, kind: str, shape: tuple, where: str,
             mixtures: dict, noise: str = "iid", kappa: float | None = None) -> dict:
    """The task's mixture (:meth:`Superposition.to_dict`, with ``noise`` and ``chain`` for the
    regime-switching noise), built once per distinct input; κ checked against its w."""
    from .models import markov_mixture

    mkey = (info.sha256, family, kind, *shape, noise, kappa)
    if mkey not in mixtures:
        try:
            sp = build_mixture(family, kind, info.parts, *shape, info.mixture)
            mixture = sp.to_dict() if noise == "iid" else markov_mixture(sp, kappa)
        except SymfallError as exc:
            raise SymfallError(f"{where}: {family} {kind} mixture of {info.path}: {exc}") \
                from None
        mixtures[mkey] = mixture
    return mixtures[mkey]


def _resolve(point: Mapping[str, Any], where: str, base: Path,
             models: dict[str, ModelInfo], mixtures: dict) -> Task:
    """One task from a merged point (defaults + grid point or task table)."""
    _require(point, where)
    p = {**DEFAULTS, **point}
    path = p["model"]
    info = _model(path, where, base, models)
    kind = p["superposition"]
    family = _family(p, kind, info, where)
    shape = _shape(p, kind, family)
    disc = info.discretisation if p["discretisation"] == "model" else p["discretisation"]
    _check_run(p, info, where)
    overrides = tuple(sorted((n, p[n]) for n in OVERRIDES if n in p))
    noise, kappa = _noise(p, kind, info, where)
    mixture = _mixture(info, family, kind, shape, where, mixtures, noise, kappa)
    v0, v1 = p.get("v0"), p.get("v1")
    inputs = task_inputs(info.sha256, family, kind, *shape, dict(overrides), v0, v1,
                         p["random_init"], p["seed"], p["steps"], p["burn_in"], disc,
                         p["threshold"], p["windows"], noise, kappa)
    supports, modes, midpoints, weight = shape
    return Task(
        key=task_key(inputs), model=path, model_sha256=info.sha256, family=family,
        superposition=kind, supports=supports, modes=modes, midpoints=midpoints, weight=weight,
        overrides=overrides, v0=v0, v1=v1, random_init=p["random_init"], seed=p["seed"],
        steps=p["steps"], burn_in=p["burn_in"], discretisation=disc, threshold=p["threshold"],
        windows=p["windows"], mixture=mixture,
        model_params={"omega2": info.omega2, "lam": info.lam, "c": info.c, "d": info.d,
                      "threshold": info.threshold, "epsilon_held": info.epsilon_held},
        noise=noise, kappa=kappa, reading=info.reading,
    )


# --------------------------------------------------------------------------------------------
# The whole spec
# --------------------------------------------------------------------------------------------
def _tables(doc: Mapping, name: str) -> list[Mapping]:
    """The ``[name]`` table or ``[[name]]`` tables of the spec, as a list."""
    value = doc.get(name, [])
    if isinstance(value, dict):
        return [value]
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise SymfallError(f"{name} must be a table ([{name}]) or an array of tables "
                           f"([[{name}]])")
    return value


def _defaults(doc: Mapping[str, Any], source: str) -> dict:
    """The spec's ``[defaults]``, checked (after refusing tables a sweep does not have)."""
    unknown = set(doc) - {"defaults", "grid", "task"}
    if unknown:
        raise SymfallError(f"{source}: unknown table or key {', '.join(sorted(unknown))} "
                           "(a sweep has [defaults], [[grid]] and [[task]])")
    defaults_doc = doc.get("defaults", {})
    if not isinstance(defaults_doc, dict):
        raise SymfallError(f"{source}: defaults must be a table")
    return {k: single_value(k, v, "defaults") for k, v in defaults_doc.items()}


def _grid_points(grid: Mapping[str, Any], where: str, before: int) -> Any:
    """The points (key → value dicts) of a grid: the cartesian product of its axes."""
    axes = {k: axis_values(k, v, where) for k, v in grid.items()}
    names = list(axes)
    size = math.prod(len(a) for a in axes.values())
    if before + size > MAX_TASKS:
        raise SymfallError(f"{where}: {size} tasks make the sweep larger than it may be "
                           f"({MAX_TASKS} tasks); split it into several sweeps")
    return (dict(zip(names, combo)) for combo in itertools.product(*(axes[n] for n in names)))


def parse_spec(doc: Mapping[str, Any], base: str | os.PathLike = ".",
               source: str = "sweep") -> Sweep:
    """Validate a parsed spec (the TOML as a dict) and expand it into tasks.

    ``base`` is the directory model paths are relative to (the spec file's).  Raises
    :class:`SymfallError` (one line, naming the table and key) on any problem; builds every
    distinct mixture (moment matching or rule of thumb) on the way, so a mixture that cannot be
    built is a spec error, while what depends on the numbers of a task (k², ε, stationarity) is
    that task's failure at run time.
    """
    defaults = _defaults(doc, source)
    grids, singles = _tables(doc, "grid"), _tables(doc, "task")
    if not grids and not singles:
        raise SymfallError(f"{source} has no [[grid]] and no [[task]]: nothing to run")
    base = Path(base)
    models: dict[str, ModelInfo] = {}
    mixtures: dict = {}
    tasks: list[Task] = []
    for i, grid in enumerate(grids, start=1):
        where = f"grid {i}"
        for point in _grid_points(grid, where, len(tasks)):
            tasks.append(_resolve({**defaults, **point}, where, base, models, mixtures))
    for i, table in enumerate(singles, start=1):
        where = f"task {i}"
        point = {k: single_value(k, v, where) for k, v in table.items()}
        tasks.append(_resolve({**defaults, **point}, where, base, models, mixtures))
    seen: dict[str, Task] = {}
    for t in tasks:
        seen.setdefault(t.key, t)
    return Sweep(source, tuple(seen.values()), len(tasks) - len(seen))


def read_toml(path: str | os.PathLike, what: str) -> dict:
    """The TOML document of the spec at ``path`` (``what``: "sweep spec", "campaign spec"),
    read as an input (an output may not replace it, :mod:`symfall.io`); one line for a file that
    is not TOML or is nested too deeply for :mod:`tomllib`."""
    from ..inputs import read_input

    p = Path(path)
    raw = read_input(p, what)
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise SymfallError(f"{p} is not a TOML {what} (binary data)") from None
    except tomllib.TOMLDecodeError as exc:
        raise SymfallError(f"{p} is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nested array or table
        raise SymfallError(f"{p} is not a usable {what}: its arrays or tables are nested too "
                           "deeply") from None


def load_spec(path: str | os.PathLike) -> Sweep:
    """Read a sweep spec (TOML, with :mod:`tomllib`) and validate it whole (:func:`parse_spec`)."""
    p = Path(path)
    doc = read_toml(p, "sweep spec")
    return parse_spec(doc, p.parent, str(p))
