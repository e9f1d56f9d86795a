r"""The file names of a campaign's runs and conditions: one name, one file, checked before anything
runs.

A run's model file is ``models/LABEL.json`` and a condition's figure
``figures/condition-LABEL.png``, where LABEL is :func:`file_label` of the name:

* a *plain* name (ASCII letters, digits, ``.``, ``_``, ``-``; not starting with ``.`` or ``-``;
  at most :data:`PLAIN_MAX` characters) is its own label: ``ball3mm-40mM`` → ``ball3mm-40mM``;
* any other name is its plain part (every other character ``_``, cut to 60 characters) followed by
  ``~`` and the first 10 hex digits of the SHA-256 of the name (UTF-8): ``2027-01/ball3`` →
  ``2027-01_ball3~3f9c…``.  ``~`` is never part of a plain name, so no other name's label is it.

The label depends on the name alone (adding or renaming another run changes no file name), and two
names have one label only where the SHA-256's first 40 bits agree.  :func:`check_labels` refuses a
campaign in which two names have labels that are equal or differ only in case (one file on a
case-insensitive disk), naming both, before anything runs.  A label is at most
:data:`LABEL_MAX` characters, all ASCII, so every file name fits a file system's 255 bytes.
"""

from __future__ import annotations

import hashlib
import re
from typing import Iterable

from ..errors import SymfallError
from .limits import shown

__all__ = ["PLAIN_MAX", "LABEL_MAX", "file_label", "figure_name", "check_labels"]

#: The longest plain name kept as it is.
PLAIN_MAX = 100
#: The longest label (60 plain characters, ``~`` and 10 hex digits, or a plain name).
LABEL_MAX = PLAIN_MAX
_PLAIN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*", re.ASCII)


def file_label(name: str) -> str:
    """The file name (without a suffix) of a run or condition named ``name`` (module)."""
    if len(name) <= PLAIN_MAX and _PLAIN.fullmatch(name):
        return name
    plain = re.sub(r"[^A-Za-z0-9._-]", "_", name, flags=re.ASCII).lstrip(".-")[:60]
    digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:10]
    return f"{plain}~{digest}"


def figure_name(condition: str) -> str:
    """The figure file of a condition: ``condition-LABEL.png``."""
    return f"condition-{file_label(condition)}.png"


def check_labels(names: Iterable[tuple[str, str]], what: str) -> None:
    """Refuse (one line) two of ``names`` ((where, name), …: runs or conditions) whose file
    labels are equal or differ only in case."""
    seen: dict[str, tuple[str, str]] = {}
    for where, name in names:
        key = file_label(name).casefold()
        if key in seen and seen[key][1] != name:
            first, other = seen[key]
            raise SymfallError(f"{where}: the {what} {shown(name)} would have the file of "
                               f"{first}'s {shown(other)} ({shown(file_label(name))}, or the "
                               "same name on a case-insensitive disk); give them names that "
                               "differ by more")
        seen.setdefault(key, (where, name))
