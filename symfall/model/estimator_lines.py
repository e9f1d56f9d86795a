"""The summary's lines of the two estimators (docs/paper.md §8): the likelihood's parameters
with their intervals, whether the paper's family holds the data's dynamics, and the paper's
estimate beside them.  Works on the model file's JSON object."""

from __future__ import annotations

import math
from typing import Mapping

from ..checks import is_finite_number
from .headline import TITLE, headline_rows, text_table

__all__ = ["estimator_lines", "interval_text"]

_READ = {"velocity": "velocities", "position": "positions"}


def _num(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    return f"{x + 0.0:.{digits}g}" if math.isfinite(x) else str(x)


def interval_text(iv) -> str:
    """``[lo, hi]`` (``∞`` for an open end), or ``-``."""
    if not isinstance(iv, (list, tuple)) or len(iv) != 2:
        return "-"
    return f"[{_num(iv[0])}, {'∞' if iv[1] is None else _num(iv[1])}]"


def _likelihood_lines(d: Mapping, rec: Mapping, chosen: bool) -> list[str]:
    """The headline's table (:mod:`symfall.model.headline`), then φ1, φ2, how the motion was
    read, the drive, the variance identity and the finding."""
    values, iv = rec.get("values") or {}, rec.get("intervals") or {}
    how = f"read as {_READ.get(rec.get('measurement'), '?')}"
    head = (f"headline   {TITLE}: the recursion fitted by its likelihood (Whittle, the tracking "
            f"noise in it; {how})" if chosen else
            f"beside     the recursion's likelihood (not the model: --estimator likelihood; {how})")
    lines = [head, *text_table(headline_rows(d), indent=" " * 11)]
    phis = [f"{name} = {_num(values[key])} {interval_text(iv.get(key))}"
            for key, name in (("phi1", "φ1"), ("phi2", "φ2")) if key in values]
    if phis:
        lines.append(f"           the AR(2) coefficients: {', '.join(phis)}")
    lines.append(f"           {rec.get('measurement_why')}")
    drive = rec.get("drive") or {}
    if drive.get("why"):
        lines.append(f"           drive: {drive['why']}"
                     + (f" (κ = {_num(values.get('kappa'))}, r = {_num(values.get('r'))})"
                        if drive.get("memory") else ""))
    check = rec.get("variance_identity") or {}
    if is_finite_number(check.get("ratio")):
        lines.append(f"           variance identity: γ(0) = {_num(check.get('gamma0'))} "
                     f"against the data's {_num(check.get('data'))} (ratio "
                     f"{_num(check.get('ratio'))})")
    if rec.get("finding"):
        lines.append(f"finding    {rec['finding']}")
    return lines


def _paper_lines(rec: Mapping, chosen: bool) -> list[str]:
    p, iv = rec.get("params") or {}, rec.get("intervals") or {}
    und = set(iv.get("undetermined") or [])
    cells = [f"{name} = {_num(p.get(k))} {interval_text(iv.get(k))}"
             + (" (not determined)" if k in und else "")
             for k, name in (("omega2", "ω²"), ("c", "c"), ("d", "d"), ("k2", "k²"),
                             ("epsilon", "ε"))]
    adm = "admissible" if rec.get("admissible") else f"NOT admissible: {rec.get('reason')}"
    head = ("model      the paper's estimator (ADE, E ζ = 0, the completed square, the "
            "ε equation)" if chosen else
            "beside     the paper's estimator (ADE, E ζ = 0, the completed square, the "
            "ε equation; --estimator paper makes it the model)")
    return [head, f"           {', '.join(cells[:3])}", f"           {', '.join(cells[3:])}; {adm}"]


def estimator_lines(d: Mapping) -> list[str]:
    """The estimators' lines of the model ``d`` (none for a file without ``estimators``)."""
    est = d.get("estimators")
    if not isinstance(est, Mapping):
        return []
    chosen = d.get("estimator")
    lik, paper = est.get("likelihood"), est.get("paper")
    lines: list[str] = []
    if isinstance(lik, Mapping) and lik.get("error"):
        lines.append(f"beside     the recursion's likelihood could not be fitted: {lik['error']}")
    elif isinstance(lik, Mapping):
        lines += _likelihood_lines(d, lik, chosen == "likelihood")
    if isinstance(paper, Mapping):
        lines += _paper_lines(paper, chosen == "paper")
    return lines


def noise_agreement(tn: Mapping) -> str | None:
    """The likelihood's noise level against the model-free band estimate, in one clause."""
    lik = tn.get("likelihood")
    if not isinstance(lik, Mapping) or not is_finite_number(lik.get("sigma")):
        return None
    return (f"the likelihood's σ = {_num(lik['sigma'])} ± {_num(lik.get('sigma_se'), 2)} "
            f"{lik.get('unit', '')} on the {_READ.get(lik.get('observed'), '?')}")


__all__ += ["noise_agreement"]
