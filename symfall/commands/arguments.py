"""The argument helpers every sub-command shares (one place, as dask's ``distributed/cli``).

:class:`Parser` turns argparse's usage errors into one line ``symfall: error: …`` with exit
status 2; the option helpers add the options that several commands take with one definition.
"""

from __future__ import annotations

import argparse

from ..errors import SymfallError

__all__ = ["Parser", "DeprecatedAlias", "add_drive_argument", "max_gap_type", "add_max_gap_argument", "add_cluster_arguments",
           "add_input_arguments",
           "read_options", "input_keywords", "print_input_line"]


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line ``symfall: error: …``, exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise SymfallError(message)


class DeprecatedAlias(argparse.Action):
    """An option with an old spelling kept for one release: the old one (``deprecated``, a
    tuple of option strings) works and warns ``… is deprecated; use …``."""

    def __init__(self, option_strings, dest, deprecated=(), **kwargs):
        self.deprecated = tuple(deprecated)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        if option_string in self.deprecated:
            import warnings

            new = next(o for o in self.option_strings if o not in self.deprecated)
            warnings.warn(f"{option_string} is deprecated and will be removed in the next "
                          f"release; use {new}", FutureWarning, stacklevel=2)
        setattr(namespace, self.dest, values)


def add_drive_argument(p, help: str, choices: tuple[str, ...] | None = None,
                       default=None) -> None:
    """``--drive {iid,markov,semi-markov}`` (:data:`symfall.vocabulary.DRIVES`, or ``choices``),
    the drive's time structure (``--noise``, its old name, is a deprecated alias: "noise" is the
    tracking noise everywhere else)."""
    from ..vocabulary import DRIVES

    choices = DRIVES if choices is None else choices
    p.add_argument("--drive", "--noise", dest="drive", choices=choices, default=default,
                   action=DeprecatedAlias, deprecated=("--noise",), help=help)


def max_gap_type(text: str) -> float:
    """``--max-gap STEPS``: a number of time steps > 0 (``inf`` allowed)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number of time steps > 0, got {text!r}")
    return value


def add_max_gap_argument(group) -> None:
    """The ``--max-gap STEPS`` option of the series reader (``fit``, ``report``)."""
    from ..vocabulary import MAX_GAP_STEPS

    group.add_argument("--max-gap", metavar="STEPS", type=max_gap_type, default=None,
                       help="longest gap between two samples, in median time steps, that "
                            f"resampling fills (default {MAX_GAP_STEPS:g}); a longer one is refused, "
                            "or with --split-gaps cuts its trajectory in two")


def add_cluster_arguments(parser) -> None:
    """``--scheduler ADDRESS`` and ``--workers N``: where a sweep's or a campaign's tasks run."""
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="address of an existing Dask scheduler (e.g. tcp://host:8786); "
                             "default: a local cluster")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local cluster: N worker processes of one thread (default: the "
                             "cores)")


def _fps_type(text: str) -> float:
    """``--fps F``: frames per second > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a number of frames per second > 0, got {text!r}")
    return value


#: ``read_series`` keyword of each option :func:`add_input_arguments` adds (argparse ``dest``).
_KEYWORDS = {"time_col": "time_col", "velocity_col": "velocity_col",
             "position_col": "position_col", "group": "group_col", "fps": "fps", "scale": "scale",
             "mpp": "mpp",
             "trim": "trim", "delimiter": "delimiter", "drop_nonfinite": "drop_nonfinite",
             "no_resample": "resample", "max_gap": "max_gap", "split_gaps": "split_gaps",
             "sign": "sign"}
#: The options every data-reading command had before positions and frames (``report`` passes
#: them to its pipeline by name); :func:`input_keywords` leaves them out.
BASE_OPTIONS = ("time_col", "velocity_col", "group_col", "max_gap")


def _input_options() -> list[tuple[str, dict]]:
    """(option string, argparse keywords) of every input option, in the order of ``--help``."""
    return [
        ("--time-col", dict(metavar="NAME", help=(
            "time column (default: 't', else a name like time_ms or 't (s)', else 'frame', else "
            "the first numeric column); unit from its name or a '# units:' line, else seconds"))),
        ("--velocity-col", dict(metavar="NAME", help=(
            "velocity column (default: 'v', else the next numeric column); unit from its name "
            "(v_cm_s, 'v [mm/s]') or a '# units:' line"))),
        ("--position-col", dict(metavar="NAME", help=(
            "read positions from this column instead; the velocity is their central "
            "difference, per group (needs a length: --scale, or a name such as y_mm or y_px)"))),
        ("--group", dict(metavar="NAME", aliases=("--group-col",), help=(
            "column labelling trajectories (default: a 'particle'/'drop'/'track'-like column "
            "with more than one value); --group-col, Python's name (group_col=), is the same "
            "option"))),
        ("--fps", dict(metavar="F", type=_fps_type, default=None, help=(
            "frames per second: the time column counts frames (such as 'frame')"))),
        ("--scale", dict(metavar="LENGTH", help=(
            "length of one position unit with its unit, e.g. 0.0125cm (one pixel is 0.0125 "
            "cm), 1mm, 2.5e-4m; the velocity is then in cm/s, mm/s, m/s"))),
        ("--mpp", dict(metavar="MICRONS", help=(
            "trackpy's microns per pixel (its mpp=): --scale in um, e.g. --mpp 125 is --scale "
            "125um; positions from column 'y' unless --position-col names one"))),
        ("--trim", dict(metavar="auto|SECONDS", help=(
            "drop the start of each group: SECONDS, or auto (until the running median of the "
            "velocity enters its steady band; see docs/input-format.md)"))),
        ("--delimiter", dict(metavar="D", help="comma, semicolon, tab or whitespace (default: detected)")),
        ("--drop-nonfinite", dict(action="store_true", help="drop rows with NaN or inf instead of refusing")),
        ("--no-resample", dict(action="store_true", help=(
            "refuse jittered sampling or missing frames (> 1%%) instead of resampling"))),
        ("--sign", dict(choices=("auto", "keep", "flip"), default="auto", help=(
            "auto (default): fit the speed -v of a mostly negative series (image y up); keep; "
            "flip"))),
    ]


def add_input_arguments(parser, *, title: str = "reading the data") -> None:
    """The series reader's options, for every command that reads a data file (``fit``,
    ``report --data``): columns, groups, frames, positions, units, trimming, resampling.

    Options the parser already has (a command that defined ``--time-col`` itself) are left
    as they are.  :func:`read_options` turns the parsed arguments into the keywords of
    :func:`symfall.series.read_series`.  ``--smooth`` is not among them (the fit's option).
    """
    have = {s for a in parser._actions for s in a.option_strings}
    g = parser.add_argument_group(title)
    for option, keywords in _input_options():
        if option not in have:
            g.add_argument(option, *keywords.pop("aliases", ()), **keywords)
    if "--max-gap" not in have:
        add_max_gap_argument(g)
    if "--split-gaps" not in have:
        g.add_argument("--split-gaps", action="store_true", help=(
            "cut a trajectory in two at a gap longer than --max-gap (the pieces of group L are "
            "L#1, L#2, ...) instead of refusing it"))


def read_options(args) -> dict:
    """The keywords of :func:`symfall.series.read_series` from :func:`add_input_arguments`'
    parsed arguments (checked here, before any file is read: a bad value is one
    ``symfall: error:`` line)."""
    from ..series.trimming import parse_trim
    from ..series.units import mpp_scale, parse_scale

    out = {}
    for dest, keyword in _KEYWORDS.items():
        if hasattr(args, dest):
            value = getattr(args, dest)
            out[keyword] = (not value) if dest == "no_resample" else value
    mpp = out.pop("mpp", None)
    if mpp is not None:  # trackpy's microns per pixel: the scale in um, positions from y
        out["scale"] = mpp_scale(mpp, out.get("scale"))
        if out.get("position_col") is None and out.get("velocity_col") is None:
            out["position_col"] = "y"
    parse_scale(out.get("scale"))
    parse_trim(out.get("trim"))
    return out


def input_keywords(args) -> dict:
    """:func:`read_options` without :data:`BASE_OPTIONS` (which ``report`` passes by name)."""
    return {k: v for k, v in read_options(args).items() if k not in BASE_OPTIONS}


def print_input_line(series, quiet: bool = False) -> None:
    """``symfall: read FILE: time …; velocity …`` on stderr (the columns and units chosen).

    Printed once the command has succeeded (after its output is written), so that a failing
    command's ``symfall: error:`` line stays the only line it prints."""
    import sys

    if not quiet:
        print(f"symfall: read {series.describe()}", file=sys.stderr)
