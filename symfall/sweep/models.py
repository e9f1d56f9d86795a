r"""The model files and mixtures of a sweep, loaded and built once on the client.

:func:`load_model_info` reads a model file (its ω², λ, c, d, ``parts`` and ``mixture``, and
the SHA-256 of its bytes, which enters the task keys instead of its path);
:func:`build_mixture` builds the two-part superposition a task draws its noise from
(Section 3 of the paper, Examples 1 and 2), and :func:`markov_mixture` its regime-switching
form (beyond the paper, docs/paper.md §7: the part of each draw follows a two-state chain).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..checks import is_finite_number
from ..errors import InadmissibleError, SymfallError

__all__ = ["ModelInfo", "load_model_info", "build_mixture", "markov_mixture"]


@dataclass(frozen=True)
class ModelInfo:
    """A model file of the sweep, loaded and checked once on the client.

    Attributes
    ----------
    path : the path as the spec writes it; file : the resolved path.
    sha256 : SHA-256 of the file's bytes (enters the task key instead of the path).
    omega2 : ω² (per step²); lam : λ (per step); c, d : the fit's c and d (k², newmainresult;
        None for a model of the recursion's likelihood, which does not identify them).
    epsilon_held : the likelihood's ε, held by every superposition of its model (k² then
        from the variance identity, :mod:`symfall.mixtures.held_epsilon`); None for the paper's.
    threshold : ``parts.threshold`` (velocity), or None.
    parts : the model's ``parts`` (moment matching, Example 2).
    mixture : the model's ``mixture`` (``symfall match``), or None.
    discretisation : the model's discretisation.
    reading : how the model's data were read and how noisy
        (:func:`symfall.patterns.bursts.reading_noise`: observed, σ, σ_e, dt), for the bursts
        robust to tracking noise counted on a simulation read as the data were.
    """

    path: str
    file: str
    sha256: str
    omega2: float
    lam: float
    c: float | None
    d: float | None
    threshold: float | None
    parts: dict
    mixture: dict | None
    discretisation: str
    epsilon_held: float | None = None
    reading: dict | None = None


def load_model_info(path_text: str, base: Path) -> ModelInfo:
    """The :class:`ModelInfo` of the model file ``path_text`` (relative to ``base``), checked."""
    from ..model import load_model

    p = Path(path_text)
    file = p if p.is_absolute() else base / p
    model = load_model(file)
    if not model.admissible:
        raise InadmissibleError(f"model {path_text} is not admissible: "
                           f"{model.reason or 'no reason given'}")
    held = model.extra.get("estimator") == "likelihood"
    values = {"c": None, "d": None}
    for name in ("omega2", "lam", "epsilon") if held else ("omega2", "lam", "c", "d"):
        v = model.params.get(name)
        if not is_finite_number(v):
            raise SymfallError(f"model {path_text}: params.{name} must be a finite number")
        values[name] = float(v)
    thr = model.parts.get("threshold")
    thr = float(thr) if is_finite_number(thr) else None
    from ..patterns.bursts import reading_noise

    digest = hashlib.sha256(file.read_bytes()).hexdigest()
    dt = (model.data or {}).get("dt") if isinstance(model.data, dict) else None
    try:
        reading = reading_noise(model, float(dt) if is_finite_number(dt) and dt > 0 else None)
    except SymfallError as exc:
        raise SymfallError(f"model {path_text}: {exc}") from None
    return ModelInfo(path_text, str(file), digest, values["omega2"], values["lam"], values["c"],
                     values["d"], thr, dict(model.parts), model.mixture, model.discretisation,
                     values.get("epsilon") if held else None, reading)


def build_mixture(family: str, superposition: str, parts: Mapping[str, Any] | None = None,
                  supports=None, modes=None, midpoints=None, weight: float | None = None,
                  mixture: Mapping[str, Any] | None = None):
    """The two-part superposition a task draws its noise from (Section 3, Examples 1 and 2).

    Parameters
    ----------
    family : "uniform", "wigner" or "triangular".
    superposition : "moment-matched" (Example 2: each of the model's ``parts`` matched by
        :func:`symfall.mixtures.matching.superposition_for_parts`, triangular ``midpoints``
        (h1, h2) optional), "rule-of-thumb" (Example 1:
        :func:`symfall.mixtures.matching.rule_of_thumb` on ``supports``, default [1, 4] and
        [7, 9], triangular ``modes`` default their midpoints 2.5 and 8), or "model" (the model
        file's ``mixture`` as it is).
    parts : the model's ``parts`` (w = ``parts.weight`` unless ``weight`` is given).
    weight : w, the first part's weight, overriding the model's.
    mixture : the model's ``mixture`` object (superposition "model").

    Returns
    -------
    symfall.mixtures.superposition.Superposition

    The superposition step of :func:`symfall.mixtures.matching.mixture_for_model`
    (``symfall match``).
    """
    from ..mixtures.matching import build_superposition

    if superposition == "model":
        from ..mixtures.superposition import superposition_from_dict

        if mixture is None:
            raise SymfallError("superposition \"model\" needs a model file with a mixture "
                               "(run `symfall match` on it)")
        sp = superposition_from_dict(mixture)
        if sp.family != family:
            raise SymfallError(f"the model's mixture is {sp.family}, not {family}")
        return sp
    return build_superposition(family, superposition, parts, supports, modes, midpoints, weight)


def markov_mixture(sp, kappa: float) -> dict:
    """The mixture object of the regime-switching noise on the superposition ``sp``.

    :meth:`~symfall.mixtures.superposition.Superposition.to_dict` with ``noise = "markov"`` and
    ``chain`` = {κ, p = (1 − w)(1 − κ), q = w(1 − κ)} (per step;
    :func:`symfall.mixtures.chain.chain_parameters`, which refuses a κ outside
    [max(−w/(1−w), −(1−w)/w), 1) for the superposition's w) and r, the persistent share of
    σ_η² (:func:`symfall.mixtures.chain.persistent_share`, the generalised ε equation's), as
    ``symfall match --drive markov`` writes it into a model file (docs/model-file.md); the
    simulator reads noise, weight and chain.kappa.
    """
    from ..mixtures.chain import chain_parameters, persistent_share

    out = sp.to_dict()
    out.update(noise="markov", chain={**chain_parameters(out["weight"], kappa),
                                      "r": persistent_share(sp)})
    return out
