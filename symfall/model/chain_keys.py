"""Validation of the regime-switching keys of a model file (beyond the paper; docs/model-file.md).

``parts.chain`` (written by ``symfall fit``) and ``mixture.noise`` / ``mixture.chain`` (written by
``symfall match --drive markov``): the chain's persistence κ, admissible for the weight w it goes
with (max(−w/(1−w), −(1−w)/w) ≤ κ < 1), p = (1 − w)(1 − κ) and q = w(1 − κ) probabilities
[per step], an estimator name.  A file without these keys is the paper's iid model.

The explicit-duration chain (``mixture.noise`` "semi-markov", ``symfall match --drive
semi-markov``; the fit's laws in ``parts.dwell``, ``symfall fit --chain semi-markov``):
``gaps`` and ``bursts``, each a dwell law, ``pmf`` (P(D = d) for d = 1 … L − 1 [steps]: 1 to
65535 probabilities summing to at most 1, the last > 0 when they sum to 1) and ``tail_ratio``
(the geometric tail's ratio, in [0, 1)); its stationary share of the low part is the mixture's
weight (checked where the simulator reads it, :func:`symfall.simulation.setup.dwell_tables`).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..checks import is_finite_number
from ..errors import SymfallError
from ..vocabulary import DRIVES

__all__ = ["NOISES", "check_chain_keys"]

#: ``mixture.noise``: the paper's iid draw, the two-state chain over the parts, or the
#: explicit-duration chain (:data:`symfall.vocabulary.DRIVES`).
NOISES = DRIVES
#: The longest pmf of a dwell law (entries; the chain's 2(len + 1) states at most 2^17).
MAX_PMF = (1 << 16) - 1


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and is_finite_number(x)


def _check_chain(chain: Any, weight: Any, where: str) -> None:
    """One ``chain`` object: κ admissible for ``weight``, p, q consistent probabilities."""
    if not isinstance(chain, Mapping):
        raise SymfallError(f"{where} is not an object")
    for key in ("kappa", "p", "q"):
        if not _number(chain.get(key)):
            raise SymfallError(f"{where}.{key} is missing or not a finite number")
    if not isinstance(chain.get("estimator", ""), str):
        raise SymfallError(f"{where}.estimator is not a string")
    if not (_number(weight) and 0 < weight < 1):
        return  # the weight's own check names it
    kappa, w = float(chain["kappa"]), float(weight)
    lo = max(-w / (1 - w), -(1 - w) / w)
    if not lo <= kappa < 1:
        raise SymfallError(f"{where}.kappa = {kappa:g} is not in [{lo:.6g}, 1) for w = {w:.6g}")
    for key, value in (("p", (1 - w) * (1 - kappa)), ("q", w * (1 - kappa))):
        if not math.isclose(float(chain[key]), value, rel_tol=1e-9, abs_tol=1e-12):
            raise SymfallError(f"{where}.{key} = {chain[key]:g} does not match κ and w "
                               f"(expected {value:.6g})")


def _check_law(law: Any, where: str) -> None:
    """One dwell law: ``pmf`` a list of probabilities (sum ≤ 1), ``tail_ratio`` in [0, 1)."""
    if not isinstance(law, Mapping):
        raise SymfallError(f"{where} is not an object with pmf and tail_ratio")
    pmf = law.get("pmf")
    if not isinstance(pmf, list) or not 1 <= len(pmf) <= MAX_PMF:
        raise SymfallError(f"{where}.pmf must be a list of 1 to {MAX_PMF} probabilities")
    for d, x in enumerate(pmf, start=1):
        if not (_number(x) and 0 <= x <= 1):
            raise SymfallError(f"{where}.pmf[{d - 1}] (P(D = {d})) is {x!r}, not a number in "
                               "[0, 1]")
    total = math.fsum(pmf)
    if total > 1 + 1e-9:
        raise SymfallError(f"{where}.pmf sums to {total:.12g}, more than 1")
    if total >= 1 and pmf[-1] == 0:
        raise SymfallError(f"{where}.pmf sums to 1 but its last entry is 0 (drop the trailing "
                           "zeros)")
    rho = law.get("tail_ratio")
    if not (_number(rho) and 0 <= rho < 1):
        raise SymfallError(f"{where}.tail_ratio is {rho!r}, not a number in [0, 1)")


def _check_dwell(dwell: Any, where: str) -> None:
    """A semi-Markov chain's object: its ``gaps`` and ``bursts`` laws."""
    if not isinstance(dwell, Mapping):
        raise SymfallError(f"{where} is not an object")
    for key in ("gaps", "bursts"):
        if key not in dwell:
            raise SymfallError(f"{where}.{key} (the dwell law of the "
                               f"{'low' if key == 'gaps' else 'high'} part) is missing")
        _check_law(dwell[key], f"{where}.{key}")


def check_chain_keys(obj: Mapping, source: str) -> None:
    """``parts.chain`` and ``parts.dwell`` if present; ``mixture.noise`` in NOISES and, for
    markov and semi-markov, ``mixture.chain``."""
    parts = obj.get("parts")
    if isinstance(parts, Mapping) and "chain" in parts:
        _check_chain(parts["chain"], parts.get("weight"), f"{source}: parts.chain")
    if isinstance(parts, Mapping) and "dwell" in parts:
        _check_dwell(parts["dwell"], f"{source}: parts.dwell")
    mixture = obj.get("mixture")
    if not isinstance(mixture, Mapping):
        return
    noise = mixture.get("noise", "iid")
    if noise not in NOISES:
        raise SymfallError(f"{source}: mixture.noise {noise!r} is not one of {', '.join(NOISES)}")
    if noise == "markov":
        if "chain" not in mixture:
            raise SymfallError(f"{source}: mixture.noise is 'markov' but mixture.chain is missing")
        _check_chain(mixture["chain"], mixture.get("weight"), f"{source}: mixture.chain")
    if noise == "semi-markov":
        if "chain" not in mixture:
            raise SymfallError(f"{source}: mixture.noise is 'semi-markov' but mixture.chain is "
                               "missing")
        _check_dwell(mixture["chain"], f"{source}: mixture.chain")
