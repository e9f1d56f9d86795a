"""The numbers of a model file and the rule each must meet (docs/model-file.md), in one table.

Two checks, both made by :meth:`symfall.model.Model.from_dict` (so by every loader and before
every write):

* :func:`check_finite_everywhere`: no number anywhere in the file is NaN, infinite or beyond a
  float (``json`` reads ``NaN``, ``Infinity`` and ``1e999``; symfall writes null for a number it
  does not have), so nothing non-finite ever reaches the writer;
* :func:`check_numbers`: each key of :data:`NUMBER_RULES` that the file holds meets its rule, and
  the two parts are consistent (:func:`check_parts`: the threshold between the part means).

Adding a key is one line of :data:`NUMBER_RULES`: ``"section.key": RULE`` (``*`` matches every
key of an object, e.g. ``"intervals.*": PAIR``).  A key that is required is listed in
:mod:`symfall.model.file` as well; here a rule applies when the key is there.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping

from ..errors import SymfallError

__all__ = ["Rule", "NUMBER_RULES", "FINITE", "FINITE_OR_NULL", "POSITIVE", "POSITIVE_OR_NULL",
           "NON_NEGATIVE", "NON_NEGATIVE_OR_NULL", "FRACTION", "RATIO", "COUNT", "PAIR",
           "PAIR_OR_NULL",
           "WINDOW_ORDER",
           "check_finite_everywhere", "check_numbers", "check_parts"]


def _real(x: Any) -> bool:
    """A JSON number (int or float, not a bool) that is a finite float."""
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:  # an integer beyond the floats
        return False


@dataclass(frozen=True)
class Rule:
    """What a value must be: ``test(value)`` true for a finite number (or null when ``null``);
    ``says`` the phrase of the message ("a number in (0, 1)")."""

    says: str
    test: Callable[[Any], bool]
    null: bool = False

    def holds(self, value: Any) -> bool:
        """True when ``value`` meets the rule."""
        if value is None:
            return self.null
        return self.test(value)


def _number(cond: Callable[[float], bool]) -> Callable[[Any], bool]:
    return lambda x: _real(x) and cond(float(x))


FINITE = Rule("a finite number", _number(lambda x: True))
FINITE_OR_NULL = Rule("a finite number or null", FINITE.test, null=True)
POSITIVE = Rule("a positive finite number", _number(lambda x: x > 0))
POSITIVE_OR_NULL = Rule("a positive finite number or null", POSITIVE.test, null=True)
NON_NEGATIVE = Rule("a finite number >= 0", _number(lambda x: x >= 0))
NON_NEGATIVE_OR_NULL = Rule("a finite number >= 0 or null", NON_NEGATIVE.test, null=True)
FRACTION = Rule("a number in (0, 1)", _number(lambda x: 0 < x < 1))
RATIO = Rule("a number in [0, 1)", _number(lambda x: 0 <= x < 1))
COUNT = Rule("an integer >= 0", lambda x: isinstance(x, int) and not isinstance(x, bool)
             and x >= 0)
PAIR = Rule("a pair [min, max] of finite numbers with min <= max",
            lambda x: isinstance(x, list) and len(x) == 2 and all(map(_real, x))
            and float(x[0]) <= float(x[1]))
PAIR_OR_NULL = Rule(PAIR.says + ", or null", PAIR.test, null=True)
WINDOW_ORDER = Rule("null or [window, order], two integers with window > order >= 0",
                    lambda x: isinstance(x, list) and len(x) == 2
                    and all(isinstance(k, int) and not isinstance(k, bool) for k in x)
                    and x[0] > x[1] >= 0, null=True)

#: Every number the loader reads, and its rule (one line a key; ``*``: every key of an object).
NUMBER_RULES: dict[str, Rule] = {
    "data.n": COUNT,
    "data.dt": POSITIVE,
    "data.smooth": WINDOW_ORDER,
    "fit.alpha": NON_NEGATIVE,
    "fit.alpha_max": NON_NEGATIVE_OR_NULL,
    "fit.residual": FINITE_OR_NULL,  # corrected for the tracking noise: may fall below 0
    "params.vbar": FINITE_OR_NULL,
    "params.sigma2": NON_NEGATIVE_OR_NULL,
    "params.lam": NON_NEGATIVE_OR_NULL,
    "params.omega2": FINITE_OR_NULL,
    "params.c": FINITE_OR_NULL,
    "params.d": FINITE_OR_NULL,
    "params.k2": FINITE_OR_NULL,
    "params.lam_per_s": NON_NEGATIVE_OR_NULL,
    "params.omega2_per_s2": FINITE_OR_NULL,
    "params.betas.*": FINITE_OR_NULL,
    "params.epsilon": POSITIVE_OR_NULL,
    "parts.threshold": FINITE,
    "parts.weight": FRACTION,
    "parts.m1": FINITE,
    "parts.var1": POSITIVE,
    "parts.m2": FINITE,
    "parts.var2": POSITIVE,
    "parts.range1": PAIR,
    "parts.range2": PAIR,
    "parts.n1": COUNT,
    "parts.n2": COUNT,
    "parts.var1_raw": POSITIVE,
    "parts.var2_raw": POSITIVE,
    "parts.noise_variance": NON_NEGATIVE,
    "parts.dwell.*.tail_ratio": RATIO,  # the semi-Markov chain's dwell laws (gaps, bursts)
    "parts.dwell.*.n": COUNT,
    "parts.dwell.*.tail_start": COUNT,
    "mixture.chain.*.tail_ratio": RATIO,
    "mixture.chain.low_share": FRACTION,
    "mixture.epsilon.lags": COUNT,
    "mixture.epsilon.truncation_bound": NON_NEGATIVE,
    "tracking_noise.sigma": NON_NEGATIVE,
    "tracking_noise.sigma_se": NON_NEGATIVE_OR_NULL,
    "tracking_noise.variance": NON_NEGATIVE,
    "tracking_noise.variance_se": NON_NEGATIVE_OR_NULL,
    "tracking_noise.share_ddv2": NON_NEGATIVE_OR_NULL,
    "intervals.level": FRACTION,
    "intervals.replicates": COUNT,
    "intervals.block_length": COUNT,
    "intervals.omega2": PAIR_OR_NULL,
    "intervals.c": PAIR_OR_NULL,
    "intervals.d": PAIR_OR_NULL,
    "intervals.k2": PAIR_OR_NULL,
    "intervals.lam": PAIR_OR_NULL,
    "intervals.epsilon": PAIR_OR_NULL,
}


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _where(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every leaf of a JSON value (list items as ``key[i]``)."""
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            yield from _where(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _where(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def check_finite_everywhere(obj: Mapping, source: str) -> None:
    """Refuse (one line, naming the key) a number that is NaN, infinite or beyond a float,
    anywhere in the file."""
    for key, value in _where(obj):
        if isinstance(value, numbers.Real) and not isinstance(value, bool) and not _real(value):
            raise SymfallError(f"{source}: {key!r} is {_shown(value)}, not a finite number (a "
                               "model file holds only finite numbers; symfall writes null for "
                               "one it does not have)")


def _lookup(obj: Any, parts: list[str], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every key matching ``parts`` (``*`` for any) present in ``obj``."""
    if not parts:
        yield prefix, obj
        return
    if not isinstance(obj, Mapping):
        return
    head, rest = parts[0], parts[1:]
    for k in (obj if head == "*" else [head] if head in obj else []):
        yield from _lookup(obj[k], rest, f"{prefix}.{k}" if prefix else str(k))


def check_numbers(obj: Mapping, source: str, rules: Mapping[str, Rule] = NUMBER_RULES) -> None:
    """Refuse (one line) the first key of ``rules`` present in ``obj`` that breaks its rule."""
    for pattern, rule in rules.items():
        for key, value in _lookup(obj, pattern.split(".")):
            if not rule.holds(value):
                raise SymfallError(f"{source}: {key!r} is {_shown(value)}, not {rule.says}")


def check_parts(parts: Mapping, source: str) -> None:
    """The two parts agree with each other (their rules checked first): the threshold between
    the part means (m1 <= threshold <= m2, the low part is v <= threshold), and each part's mean
    inside its range with a variance no larger than a sample in that range can have
    ((max − min)²/4, Popoviciu's bound; a part's variance is of its own values, ddof 0)."""
    m1, m2, thr = (float(parts[k]) for k in ("m1", "m2", "threshold"))
    if not m1 <= thr <= m2:
        raise SymfallError(f"{source}: 'parts.threshold' = {thr:g} is not between the part "
                           f"means m1 = {m1:g} and m2 = {m2:g} (the low part is v <= threshold)")
    for i in (1, 2):
        lo, hi = (float(x) for x in parts[f"range{i}"])
        mean, var = float(parts[f"m{i}"]), float(parts[f"var{i}"])
        slack = 1e-9 * max(abs(lo), abs(hi), hi - lo)  # the rounding of a mean or variance
        if not lo - slack <= mean <= hi + slack:
            raise SymfallError(f"{source}: 'parts.m{i}' = {mean:g} is outside its part's range "
                               f"range{i} = [{lo:g}, {hi:g}]")
        bound = (hi - lo) ** 2 / 4
        if var > bound * (1 + 1e-9) + slack ** 2:
            raise SymfallError(f"{source}: 'parts.var{i}' = {var:g} is more than a part in "
                               f"range{i} = [{lo:g}, {hi:g}] can have ((max - min)^2/4 = "
                               f"{bound:.6g})")
