"""Validation of the regime-switching keys of a model file (beyond the paper; docs/model-file.md).

``parts.chain`` (written by ``symfall fit``) and ``mixture.noise`` / ``mixture.chain`` (written by
``symfall match --noise markov``): the chain's persistence κ, admissible for the weight w it goes
with (max(−w/(1−w), −(1−w)/w) ≤ κ < 1), p = (1 − w)(1 − κ) and q = w(1 − κ) probabilities
[per step], an estimator name.  A file without these keys is the paper's iid model.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..checks import is_finite_number
from ..errors import SymfallError

__all__ = ["NOISES", "check_chain_keys"]

#: ``mixture.noise``: the paper's iid draw, or the two-state chain over the parts.
NOISES = ("iid", "markov")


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


def check_chain_keys(obj: Mapping, source: str) -> None:
    """``parts.chain`` if present; ``mixture.noise`` in NOISES and, for markov, ``mixture.chain``."""
    parts = obj.get("parts")
    if isinstance(parts, Mapping) and "chain" in parts:
        _check_chain(parts["chain"], parts.get("weight"), f"{source}: parts.chain")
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
