r"""A campaign's spec: the TOML file (``docs/campaigns.md``), or a table of files and conditions,
validated whole and turned into runs.

A run is one data file read with its reading options (the names ``symfall fit`` uses:
``position_col``, ``fps``, ``scale``, ``group``, …; :data:`READ_KEYS`), the measured tracking
noise when it was measured (``tracking_noise``), the campaign's settings (:data:`SETTINGS`: the
mixture family, the simulations' steps and seed, the burst checks' runs) and the conditions of
the experiment, free keys (``fluid = "CPyCl"``, ``concentration_mM = 60``).  ``[defaults]``
gives what every run shares.  A bad spec is one :class:`~symfall.errors.SymfallError` naming the
run, and nothing is run or written.

Each :class:`Run` is keyed by the SHA-256 of what its numbers depend on (:meth:`Run.inputs`: the
data file's SHA-256, not its path, the reading options, the noise level and the settings, every
default resolved); the conditions are not in the key (they label a run, they do not change it),
so correcting a condition's spelling redoes nothing.

Units: steps in samples (one step = one sample); ``fps`` in frames per second; ``scale`` a
length with its unit.
"""

from __future__ import annotations

import datetime
import difflib
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..checks import is_finite_number
from ..errors import SymfallError
from ..vocabulary import DEFAULT_REPLICATES, DEFAULT_SEED, FAMILIES
from .limits import (SETTING_RANGES, checked_integer, checked_name, checked_positive,
                     checked_text, shown)

__all__ = ["SCHEMA", "READ_KEYS", "SETTINGS", "Run", "CampaignSpec", "parse_runs",
           "load_spec", "campaign_from_table"]

#: Schema tag of a campaign's run keys, rows and folder.
SCHEMA = "symfall.campaign/1"

#: The reading options a run may give, as ``symfall fit`` names them (read_series's keywords).
READ_KEYS: tuple[str, ...] = (
    "time_col", "velocity_col", "position_col", "group_col", "group", "fps", "scale", "mpp",
    "trim", "delimiter", "drop_nonfinite", "resample", "sign", "max_gap", "split_gaps")
_BOOL_KEYS = ("drop_nonfinite", "resample", "split_gaps")
_TEXT_KEYS = ("time_col", "velocity_col", "position_col", "group_col", "group", "delimiter")

#: The campaign's settings with their defaults: the moment-matched superposition's family, the
#: simulations' steps and seed (the fit's bootstrap seed too), the burst checks' runs and steps,
#: the fit's bootstrap replicates.
SETTINGS: dict[str, Any] = {"family": "uniform", "steps": 100_000, "seed": DEFAULT_SEED,
                            "burst_steps": 100_000, "burst_runs": 8,
                            "replicates": DEFAULT_REPLICATES}
#: Keys that are neither reading options, settings nor conditions.
_OWN = ("data", "name", "tracking_noise")
_KNOWN = (*_OWN, *READ_KEYS, *SETTINGS)
#: Most runs a campaign may hold.
MAX_RUNS = 100_000


@dataclass(frozen=True)
class Run:
    """One run of a campaign: a data file, how to read it, the settings and the conditions.

    Attributes
    ----------
    name : the run's label (``name``, else the data file's path relative to the spec, without
        its suffix); data : the path as the spec writes it; path : the file; data_sha256 : its
        SHA-256; read : the reading options given ((name, value), …, sorted); tracking_noise :
        ``"auto"`` or the level given; settings : :data:`SETTINGS` resolved ((name, value), …);
        conditions : the free keys ((name, value), …, in the spec's order); key : SHA-256 (hex)
        of :meth:`inputs`.
    """

    name: str
    data: str
    path: str
    data_sha256: str
    read: tuple
    tracking_noise: str
    settings: tuple
    conditions: tuple
    key: str = field(default="")

    def inputs(self) -> dict:
        """What the run's numbers depend on, canonical (the key's content)."""
        return {"schema": SCHEMA, "data_sha256": self.data_sha256, "read": dict(self.read),
                "tracking_noise": self.tracking_noise, "settings": dict(self.settings)}

    def setting(self, name: str):
        """The value of setting ``name`` (:data:`SETTINGS`)."""
        return dict(self.settings)[name]

    def read_options(self) -> dict:
        """The keywords of :func:`symfall.series.reading.read_series` for this run."""
        return dict(self.read)


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign: its runs in order, where it came from, its title."""

    source: str
    runs: tuple
    title: str


def _key(inputs: Mapping) -> str:
    def canonical(value):  # (max_gap = inf is the one infinite number a spec may give)
        return "inf" if isinstance(value, float) and value == math.inf else value

    inputs = {**inputs, "read": {k: canonical(v) for k, v in inputs["read"].items()}}
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------------------------
# The values (their bounds: symfall.campaign.limits)
# --------------------------------------------------------------------------------------------
def _read_value(name: str, value, where: str):
    """A reading option's value, checked as ``symfall fit`` would check it."""
    from ..series.columns import table_delimiter
    from ..series.trimming import parse_trim
    from ..series.units import parse_scale

    what = f"{where}: {name}"
    if name in _BOOL_KEYS:
        if not isinstance(value, bool):
            raise SymfallError(f"{what} must be true or false, got {shown(value)}")
        return value
    if name in _TEXT_KEYS:
        if isinstance(value, int) and not isinstance(value, bool):
            value = str(checked_integer(value, what, 1, 10**6))  # a 1-based column number
        if not isinstance(value, str) or not value:
            raise SymfallError(f"{what} must be a column name, got {shown(value)}")
        checked_text(value, what)
        if name == "delimiter":
            table_delimiter((), (), value)  # (refuses an unknown one)
        return value
    if name == "sign":
        if value not in ("auto", "keep", "flip"):
            raise SymfallError(f"{what} must be auto, keep or flip, got {shown(value)}")
        return value
    if name in ("fps", "max_gap"):
        return checked_positive(value, what, infinite=name == "max_gap")
    if name == "mpp":  # trackpy's microns per pixel, read_series's mpp=
        return checked_positive(value, what)
    if isinstance(value, str):
        checked_text(value, what)
    elif not is_finite_number(value):
        kind = "a length with its unit" if name == "scale" else "auto or a number of seconds"
        raise SymfallError(f"{what} must be {kind}, got {shown(value)}")
    try:
        parse_scale(value) if name == "scale" else parse_trim(value)
    except SymfallError as exc:
        raise SymfallError(f"{where}: {exc}") from None
    return value if isinstance(value, str) else float(value)


def _setting(name: str, value, where: str):
    if name == "family":
        if not isinstance(value, str) or value not in FAMILIES:
            raise SymfallError(f"{where}: family must be one of {', '.join(FAMILIES)}, "
                               f"got {shown(value)}")
        return value
    n = checked_integer(value, f"{where}: {name}", *SETTING_RANGES[name])
    if name == "replicates" and 0 < n < 20:
        raise SymfallError(f"{where}: replicates must be 0 or at least 20, got {n}")
    return n


def _one_edit(a: str, b: str) -> bool:
    """Whether ``a`` is ``b`` with one letter changed, added, dropped or two neighbours swapped
    (``fsp`` for ``fps``: a misspelling too short for difflib's ratio to catch)."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1
                                  and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = sorted((a, b), key=len)
    return any(long_[:i] + long_[i + 1:] == short for i in range(len(long_)))


def _condition(name: str, value, where: str):
    """A condition's value: a string, number or boolean (a TOML date as its ISO text)."""
    checked_name(name, f"{where}: the condition name {shown(name)}")
    close = difflib.get_close_matches(name, _KNOWN, n=1, cutoff=0.8) or [
        k for k in _KNOWN if len(name) > 2 and _one_edit(name.lower(), k)]
    if close and name not in _KNOWN:
        raise SymfallError(f"{where}: unknown key {shown(name)}: did you mean {close[0]!r}? (a "
                           "condition may not be named so like an option)")
    what = f"{where}: condition {name}"
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, str):
        return checked_text(value, what)
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return checked_integer(value, what)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise SymfallError(f"{what} must be finite, got {value!r}")
        return value
    raise SymfallError(f"{what} must be a string, a number or a boolean, "
                       f"got {type(value).__name__}")


def _noise_text(value, where: str) -> str:
    """``tracking_noise`` as ``symfall fit --tracking-noise`` takes it: auto, none, a level with
    its unit, or a bare level (text or number) in the data's own unit."""
    from ..series.noise import parse_tracking_noise

    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise SymfallError(f"{where}: tracking_noise takes auto, none, a level with its unit "
                           f"(\"0.3px\", \"0.004cm\", \"0.08cm/s\") or a bare level in the data's "
                           f"unit, got {shown(value)}")
    if isinstance(value, str):
        checked_text(value, f"{where}: tracking_noise")
    try:
        return parse_tracking_noise(value).text()
    except SymfallError as exc:
        raise SymfallError(f"{where}: {exc}") from None


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------
def _data_file(value, where: str, base: Path) -> tuple[str, Path, str]:
    """(the path as written, the file, its SHA-256); a missing or unreadable file is refused."""
    from ..inputs import file_sha256, input_file

    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise SymfallError(f"{where}: data must be a file name, got {shown(value)}")
    value = checked_text(os.fspath(value), f"{where}: data")
    if "\x00" in value:
        raise SymfallError(f"{where}: data must be a file name, got {shown(value)}")
    path = Path(os.path.abspath(Path(base) / value))  # (workers may run elsewhere)
    try:
        input_file(path, "data file", f"{where}: data {value}")
        return value, path, file_sha256(path)
    except OSError as exc:  # (a name too long, a loop of links, an unreadable file)
        raise SymfallError(f"{where}: cannot read data {value}: {exc.strerror or exc}") from None


def _default_name(data: str) -> str:
    p = Path(data)
    return str(p.with_suffix("")) if not p.is_absolute() else p.stem


def _run(point: Mapping[str, Any], where: str, base: Path) -> Run:
    """One run from its table (defaults merged in), checked."""
    if "data" not in point:
        raise SymfallError(f"{where}: no data file (data = \"FILE\", relative to the spec)")
    data, path, sha = _data_file(point["data"], where, base)
    read, conditions = {}, []
    settings = dict(SETTINGS)
    for name, value in point.items():
        if name in READ_KEYS:
            read[name] = _read_value(name, value, where)
        elif name in SETTINGS:
            settings[name] = _setting(name, value, where)
        elif name not in _OWN:
            conditions.append((name, _condition(name, value, where)))
    if "group" in read and "group_col" in read and read["group"] != read["group_col"]:
        raise SymfallError(f"{where}: group and group_col disagree; give one")
    if "position_col" in read and "velocity_col" in read:
        raise SymfallError(f"{where}: give velocity_col or position_col, not both")
    given = "name" in point
    name = checked_name(point["name"] if given else _default_name(data),
                        f"{where}: name" if given else f"{where}: its name (its data's path; "
                        "give it a name = \"…\")")
    run = Run(name=name, data=data, path=str(path), data_sha256=sha,
              read=tuple(sorted(read.items())),
              tracking_noise=_noise_text(point.get("tracking_noise", "auto"), where),
              settings=tuple(sorted(settings.items())), conditions=tuple(conditions))
    return Run(**{**run.__dict__, "key": _key(run.inputs())})


def _distinct(runs: list[Run], wheres: list[str]) -> None:
    """Refuse two runs with one key (the same file read the same way), one name or one file
    name (:func:`symfall.campaign.labels.check_labels`), and two conditions with one column
    or one figure."""
    from .labels import check_labels

    keys: dict[str, str] = {}
    names: dict[str, str] = {}
    for run, where in zip(runs, wheres):
        if run.key in keys:
            raise SymfallError(f"{where} is {keys[run.key]} again (the same data read with the "
                               "same options and settings); list it once")
        if run.name in names:
            raise SymfallError(f"{where} has the name {shown(run.name)} of {names[run.name]}; give "
                               "each run its own name")
        keys[run.key], names[run.name] = where, where
    check_labels(((w, r.name) for r, w in zip(runs, wheres)), "run name")
    firsts: dict[str, str] = {}
    for run, where in zip(runs, wheres):
        for name, _ in run.conditions:
            firsts.setdefault(name, where)
    check_labels(((w, n) for n, w in firsts.items()), "condition")
    both = next((n for n in firsts if n.startswith("condition_") and
                 n.removeprefix("condition_") in firsts), None)
    if both is not None:
        raise SymfallError(f"{firsts[both]}: the conditions {both.removeprefix('condition_')!r} "
                           f"and {both!r} could be one column (a condition named like a column "
                           "of the table is condition_NAME); rename one")


def parse_runs(points: Iterable[Mapping[str, Any]], defaults: Mapping[str, Any], base: Path,
               source: str, title: str | None = None) -> CampaignSpec:
    """A :class:`CampaignSpec` from its runs' tables and the defaults (checked whole)."""
    if not isinstance(defaults, Mapping):
        raise SymfallError(f"{source}: [defaults] must be a table")
    if "data" in defaults or "name" in defaults:
        raise SymfallError(f"{source}: [defaults] may not give data or name (each run's own)")
    runs, wheres = [], []
    for i, point in enumerate(points, start=1):
        where = f"run {i}"
        if not isinstance(point, Mapping):
            raise SymfallError(f"{source}: {where} must be a table")
        if i > MAX_RUNS:
            raise SymfallError(f"{source}: more than {MAX_RUNS} runs")
        runs.append(_run({**defaults, **point}, where, base))
        wheres.append(where)
    if not runs:
        raise SymfallError(f"{source}: no runs ([[run]] tables, each with data = \"FILE\")")
    _distinct(runs, wheres)
    if title is not None and not isinstance(title, str):
        raise SymfallError(f"{source}: title must be a string, got {shown(title)}")
    return CampaignSpec(source=source, runs=tuple(runs),
                        title=checked_text(title or Path(source).stem, f"{source}: title"))


def load_spec(path: str | os.PathLike) -> CampaignSpec:
    """Read a campaign spec (TOML) and validate it whole."""
    from ..sweep.spec import read_toml

    p = Path(path)
    doc = read_toml(p, "campaign spec")
    unknown = sorted(set(doc) - {"defaults", "run", "title"})
    if unknown:
        raise SymfallError(f"{p}: unknown top-level key {shown(unknown[0])} (a spec holds "
                           "[defaults], [[run]] tables and a title)")
    runs = doc.get("run", [])
    if not isinstance(runs, list):
        raise SymfallError(f"{p}: run must be an array of tables ([[run]])")
    title = doc.get("title")
    if title is not None and not isinstance(title, str):
        raise SymfallError(f"{p}: title must be a string")
    if title is not None:
        checked_text(title, f"{p}: title")
    return parse_runs(runs, doc.get("defaults", {}), p.parent, str(p), title)


def campaign_from_table(table, base: str | os.PathLike = ".",
                        defaults: Mapping[str, Any] | None = None,
                        title: str = "campaign") -> CampaignSpec:
    """A :class:`CampaignSpec` from a table of runs: a pandas DataFrame (or a list of mappings)
    with a ``data`` column (file paths, relative to ``base``), optional reading options and settings
    by their names, and the conditions as further columns; an empty cell (None, NaN) is not
    given."""
    records = table.to_dict("records") if hasattr(table, "to_dict") else list(table)
    points = []
    for rec in records:
        if not isinstance(rec, Mapping):
            raise SymfallError("a campaign table's rows must be mappings of column to value")
        points.append({str(k): _plain(v) for k, v in rec.items() if not _empty(v)})
    return parse_runs(points, dict(defaults or {}), Path(base), "the campaign table", title)


def _empty(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _plain(value):
    """A numpy or pandas scalar as the Python value it holds."""
    item = getattr(value, "item", None)
    return item() if callable(item) and not isinstance(value, (str, bytes)) else value
