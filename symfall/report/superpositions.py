r"""The report's six superpositions: where their supports come from, and what replaces a failed one.

Example 1 (rule of thumb) needs two supports.  For the shipped benchmark they are the paper's
[1, 4] and [7, 9] with triangular modes 2.5 and 8 (docs/paper.md §5); for any other series they
come from that series' own two parts (:func:`data_supports`), unless given (``--supports``, in the
data's velocity unit), the triangular modes then being the supports' midpoints.

Example 2 (moment matching) of the triangular family also needs each part's support midpoint h;
the default is the midpoint of the part's observed range.  A triangular distribution with mean m,
standard deviation σ and midpoint h has its mode inside its support only when |m − h| ≤ σ/√2
(docs/paper.md §5).  When a part's default midpoint is outside that band (a skewed part), the
report says so and uses the fallback it names: the midpoint moved to the nearest point of the
band (:func:`feasible_midpoints`), so that the mode sits at the support's end.

Figures 10 and 11 (initial values, long run) are drawn for the moment-matched triangular
superposition; when it could not be built, for the first of :data:`LONG_RUN_ORDER` that was
(:func:`long_run_name`).  Velocities in the data's unit.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import InadmissibleError, SymfallError
from ..vocabulary import EXAMPLE1_MODES, EXAMPLE1_SUPPORTS
from .settings import SUPERPOSITIONS

__all__ = ["LONG_RUN_ORDER", "SUPPORT_QUANTILES", "data_supports", "parse_supports",
           "rule_of_thumb_choice", "feasible_midpoints", "build_superpositions", "long_run_name"]

#: The superpositions Figures 10 and 11 are drawn for, in order of preference.
LONG_RUN_ORDER: tuple[str, ...] = ("mm-triangular", "mm-uniform", "mm-wigner", "rot-triangular",
                                   "rot-uniform", "rot-wigner")

#: The quantiles of each part that bound its rule-of-thumb support (the central 95 %).
SUPPORT_QUANTILES: tuple[float, float] = (0.025, 0.975)

#: How far inside the feasible band a moved triangular midpoint is put (relative to σ/√2).
_INSIDE = 1e-9


def _round_step(span: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above a tenth of ``span`` (velocity)."""
    if not (math.isfinite(span) and span > 0):
        return 0.0
    target = span / 10
    k = math.floor(math.log10(target))
    return max(m * 10.0 ** k for m in (1, 2, 5) if m * 10.0 ** k <= target * (1 + 1e-12))


def data_supports(v, threshold: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """A rule of thumb read off the data, as the paper read [1, 4] and [7, 9] off its histogram.

    Part 1 is v ≤ ``threshold``, part 2 v > ``threshold`` (the data's split, docs/paper.md §4);
    each part's support is its central 95 % (the :data:`SUPPORT_QUANTILES`), each end rounded to
    the nearest multiple of a round step (1, 2 or 5 × 10^k, the largest at most a tenth of the
    data's range).  An end is left unrounded when rounding would leave the support empty.
    Returns ((a1, b1), (a2, b2)) in the data's velocity unit.
    """
    v = np.asarray(v, dtype=float)
    step = _round_step(float(v.max() - v.min()))
    out = []
    for part in (v[v <= threshold], v[v > threshold]):
        if part.size == 0:
            raise SymfallError(f"the split at v = {threshold:g} leaves one part empty")
        lo, hi = (float(x) for x in np.quantile(part, SUPPORT_QUANTILES))
        if step > 0:
            rlo, rhi = round(lo / step) * step, round(hi / step) * step
            if rlo < rhi:
                lo, hi = rlo, rhi
        if not lo < hi:
            raise SymfallError(f"a part of the data has no spread (all near {lo:g}): no "
                               "rule-of-thumb support; give --supports")
        out.append((lo, hi))
    return out[0], out[1]


def parse_supports(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``--supports A,B,C,D``: the rule of thumb's supports [A, B] and [C, D] (velocity)."""
    try:
        x = [float(s) for s in str(text).replace(":", ",").split(",")]
    except ValueError:
        x = []
    if len(x) != 4 or not all(math.isfinite(y) for y in x) or not (x[0] < x[1] and x[2] < x[3]):
        raise SymfallError(f"--supports must be four numbers A,B,C,D with A < B and C < D (the "
                           f"supports [A, B] and [C, D], in the data's velocity unit), got {text!r}")
    return (x[0], x[1]), (x[2], x[3])


def rule_of_thumb_choice(series, parts: Mapping, synthetic: bool, supports=None) -> dict:
    """Example 1's supports for this report: ``{"source", "supports", "modes", "rule"}``.

    ``source`` is ``"given"`` (``supports``), ``"paper"`` (the shipped benchmark: [1, 4], [7, 9],
    modes 2.5 and 8) or ``"data"`` (:func:`data_supports`); ``modes`` (triangular) are None for
    the supports' midpoints; ``rule`` says in words where they came from.
    """
    if supports is not None:
        s = tuple(tuple(float(x) for x in pair) for pair in supports)
        return {"source": "given", "supports": s, "modes": None,
                "rule": "given with --supports; triangular modes at the supports' midpoints"}
    if synthetic:
        return {"source": "paper", "supports": EXAMPLE1_SUPPORTS, "modes": EXAMPLE1_MODES,
                "rule": "the paper's Example 1 (supports [1, 4] and [7, 9], triangular modes "
                        "2.5 and 8)"}
    s = data_supports(series.v, float(parts["threshold"]))
    lo, hi = SUPPORT_QUANTILES
    return {"source": "data", "supports": s, "modes": None,
            "rule": f"read off this data: each part's {100 * lo:g} %–{100 * hi:g} % quantiles, "
                    "rounded to a round step; triangular modes at the supports' midpoints"}


def feasible_midpoints(parts: Mapping) -> tuple[tuple[float, float], list[str]]:
    """The triangular midpoints (h1, h2) of Example 2 and a note per part whose default moved.

    The default h_i is the midpoint of part i's observed range (``parts.range{i}``); it is kept
    when |m_i − h_i| ≤ σ_i/√2, else moved to the nearest point of that band (a hair inside), the
    fallback named in the note.
    """
    hs, notes = [], []
    for i in (1, 2):
        lo, hi = (float(x) for x in parts[f"range{i}"])
        h = (lo + hi) / 2
        m, s = float(parts[f"m{i}"]), math.sqrt(float(parts[f"var{i}"]))
        half = s / math.sqrt(2)
        if abs(m - h) > half:
            moved = m + math.copysign(half * (1 - _INSIDE), h - m)
            notes.append(
                f"part {i}: the midpoint {h:.4g} of its observed range [{lo:.4g}, {hi:.4g}] is "
                f"outside the band |m − h| ≤ σ/√2 = {half:.4g} around its mean m = {m:.4g}, "
                f"where a triangular distribution with these moments has its mode inside its "
                f"support; fallback: the midpoint moved into that band, to h = {moved:.4g} (the "
                f"mode at the support's end)")
            h = moved
        hs.append(h)
    return (hs[0], hs[1]), notes


def build_superpositions(model, rot: Mapping) -> tuple[dict, dict, dict]:
    """The six superpositions of :data:`SUPERPOSITIONS` for the fit ``model``.

    ``rot`` is :func:`rule_of_thumb_choice`'s answer.  Returns (models by name, the reason of
    each that failed, a note for each built with a fallback).  Raises
    :class:`~symfall.errors.InadmissibleError` when none could be built.
    """
    from ..mixtures.matching import mixture_for_model

    models: dict[str, Any] = {}
    failed: dict[str, str] = {}
    notes: dict[str, str] = {}
    for name, family, source, _fig in SUPERPOSITIONS:
        kwargs: dict[str, Any] = {}
        if source == "rule-of-thumb":
            kwargs["supports"] = rot["supports"]
            if family == "triangular" and rot["modes"] is not None:
                kwargs["modes"] = rot["modes"]
        elif family == "triangular":
            kwargs["midpoints"], moved = feasible_midpoints(model.parts)
            if moved:
                notes[name] = "; ".join(moved)
        try:
            models[name] = mixture_for_model(model, family, **kwargs)
        except SymfallError as exc:  # InadmissibleError included: recorded, the report goes on
            failed[name] = str(exc)
    if not models:
        raise InadmissibleError("no superposition has an admissible ε: "
                                + "; ".join(f"{k}: {v}" for k, v in failed.items()))
    return models, failed, notes


def long_run_name(models: Mapping | Sequence) -> str | None:
    """The superposition Figures 10 and 11 are drawn for: the first of :data:`LONG_RUN_ORDER`
    among ``models`` (None when there is none)."""
    return next((name for name in LONG_RUN_ORDER if name in models), None)
