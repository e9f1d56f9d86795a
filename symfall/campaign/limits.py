r"""The bounds of a campaign spec's values, checked before anything runs.

Every value a spec gives ends up in a record (JSON), the table (Parquet's 64-bit integers and
doubles, UTF-8 text), a file name or the report, so each is checked against what those hold and
what a run can do, and refused with one line naming the run and the key:

* text (a condition's value, the title, a column name, the data path, a reading option): UTF-8
  (no lone surrogate), at most :data:`MAX_TEXT` characters;
* a run's or a condition's name: also one line of text (no control character), not blank, at
  most :data:`MAX_NAME` characters;
* integers (a condition, the settings): within 64 bits, and the settings within
  :data:`SETTING_RANGES`;
* numbers: finite (``max_gap`` may be ``inf``, as ``symfall fit --max-gap inf``), a frame rate,
  scale or gap > 0.

A value shown in a message is cut to 60 characters (:func:`shown`).
"""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

from ..errors import SymfallError
from ..sweep.values import MAX_STEPS

__all__ = ["MAX_NAME", "MAX_TEXT", "INT64_MAX", "SETTING_RANGES", "shown", "checked_text",
           "checked_name", "checked_integer", "checked_positive"]

#: The longest name of a run or a condition (characters).
MAX_NAME = 200
#: The longest text value: a condition's, the title, a column name, the data path (characters).
MAX_TEXT = 1000
#: The largest integer the table holds (Parquet's int64).
INT64_MAX = 2**63 - 1
#: Each integer setting's least and greatest value: the simulations' steps (the sweep's cap),
#: the burst checks' steps (each run's series is held in memory) and runs, the bootstrap's
#: replicates, the seed (the table's int64).
SETTING_RANGES: dict[str, tuple[int, int]] = {
    "steps": (1000, MAX_STEPS), "burst_steps": (1000, 10**8), "burst_runs": (2, 10_000),
    "replicates": (0, 100_000), "seed": (0, INT64_MAX)}
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def shown(value: Any) -> str:
    """``repr(value)``, cut to 60 characters (a message is one short line)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else \
        f"an integer of {len(str(abs(value)))} digits"
    return text if len(text) <= 60 else text[:57] + "..."


def checked_text(value: str, what: str, limit: int = MAX_TEXT) -> str:
    """A string as UTF-8 text of at most ``limit`` characters, else refused."""
    if len(value) > limit:
        raise SymfallError(f"{what} is {len(value)} characters long; at most {limit} are "
                           f"allowed ({shown(value)})")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise SymfallError(f"{what} is not UTF-8 text ({shown(value)})") from None
    return value


def checked_name(value: Any, what: str) -> str:
    """A name: a string, one line of text (no control character), not blank, at most
    :data:`MAX_NAME` characters; returned stripped."""
    if not isinstance(value, str) or not value.strip():
        raise SymfallError(f"{what} must be a non-empty string, got {shown(value)}")
    checked_text(value, what, MAX_NAME)
    if _CONTROL.search(value):
        raise SymfallError(f"{what} holds a control character (a newline, a tab, …): "
                           f"{shown(value)}; a name is one line of text")
    return value.strip()


def checked_integer(value: Any, what: str, least: int = -INT64_MAX - 1,
                    greatest: int = INT64_MAX) -> int:
    """An int (not a bool, not a float) in [least, greatest], else refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SymfallError(f"{what} must be an integer, got {shown(value)}")
    if not least <= int(value) <= greatest:
        raise SymfallError(f"{what} must be an integer from {least} to {greatest}, got "
                           f"{shown(int(value))}")
    return int(value)


def checked_positive(value: Any, what: str, infinite: bool = False) -> float:
    """A number > 0, finite (or ``inf`` where ``infinite``), else refused."""
    try:
        x = float(value) if isinstance(value, numbers.Real) and not isinstance(value, bool) \
            else math.nan
    except OverflowError:  # an integer beyond the doubles
        x = math.inf
    if not x > 0 or not (math.isfinite(x) or (infinite and x == math.inf and
                                              not isinstance(value, numbers.Integral))):
        raise SymfallError(f"{what} must be a number > 0{' (or inf)' if infinite else ''}"
                           f"{'' if infinite else ', finite'}, got {shown(value)}")
    return x
