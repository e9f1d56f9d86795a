"""The one set of validators at the door: each returns the checked value or raises a one-line
:class:`~symfall.errors.SymfallError` naming ``what`` was wrong.

>>> finite_number(2, "ω²")
2.0
>>> integer(5, "steps", minimum=1)
5
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .errors import SymfallError

__all__ = ["is_number", "is_finite_number", "finite_number", "integer", "number_list",
           "generator"]


def is_number(x: Any) -> bool:
    """A real number (int, float, numpy scalar), not a bool."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def is_finite_number(x: Any) -> bool:
    """A real number, not a bool, neither NaN nor infinite (nor an integer beyond the floats)."""
    if not is_number(x):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:  # an int such as 10**400 (JSON and TOML read them)
        return False


def finite_number(value: Any, what: str) -> float:
    """``value`` as a finite float: "{what} must be a number / must be finite, got …"."""
    if isinstance(value, bool) or value is None:
        raise SymfallError(f"{what} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SymfallError(f"{what} must be a number, got {value!r}") from None
    except OverflowError:
        raise SymfallError(f"{what} must be finite, got an integer of {len(str(value))} "
                           "digits") from None
    if not math.isfinite(x):
        raise SymfallError(f"{what} must be finite, got {value!r}")
    return x


def integer(value: Any, what: str, minimum: int | None = None) -> int:
    """``value`` as an int (a bool or a float is refused), at least ``minimum`` when given."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SymfallError(f"{what} must be an integer, got {value!r}")
    if minimum is not None and int(value) < minimum:
        raise SymfallError(f"{what} must be >= {minimum}, got {value}")
    return int(value)


def number_list(text: Any, n: int, what: str) -> tuple[float, ...]:
    """``"a,b,…"`` (exactly ``n`` comma-separated finite numbers) as a tuple of floats."""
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


def generator(rng: Any) -> np.random.Generator:
    """A numpy Generator from a Generator (as is), an integer seed or None (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    raise SymfallError("rng must be a numpy.random.Generator or an integer seed")
