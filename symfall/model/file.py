"""The model file ``symfall.model/1`` (docs/model-file.md): one JSON object, one frozen object.

:class:`Model` is the fitted model exactly as the JSON stores it: :meth:`Model.to_dict` is the
file's content, :meth:`Model.from_dict` validates a parsed file back into a model.  Keys other
commands add (``mixture`` by ``symfall match``, or any future key) are kept intact in
:attr:`Model.extra`, so reading and re-saving a model never loses them.

:func:`load_model` refuses a missing, corrupt, wrong-schema or incomplete file, and a number
that breaks its rule (:mod:`symfall.model.rules`: none anywhere is NaN or infinite; the weight
in (0, 1), the parts' variances positive, …), with a one-line
:class:`~symfall.errors.SymfallError`; :func:`save_model` writes atomically
(:func:`symfall.io.atomic_write_json`).  :meth:`Model.summary` is the model readable at a glance
(what ``symfall show`` prints).
"""

from __future__ import annotations

import copy
import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from ..checks import is_finite_number
from ..errors import SymfallError
from ..io import atomic_write_json
from ..inputs import read_input
from ..symbolic.expressions import TERM_NAMES
from ..vocabulary import DISCRETISATIONS
from .chain_keys import check_chain_keys
from .rules import check_finite_everywhere, check_numbers, check_parts
from .summary import html_table, repr_text, summary_text

__all__ = ["SCHEMA", "CONSTRAINTS", "Model", "load_model", "save_model"]

#: The schema tag of every model file.
SCHEMA = "symfall.model/1"
#: ``fit.constraint``: none, or the soft Lasso's E ζ = 0 as m·b = 0 (docs/paper.md §2); a file
#: without the key was fitted without a constraint.
CONSTRAINTS = ("none", "soft-lasso")

_TOP_KEYS = ("schema", "symfall_version", "data", "fit", "params", "parts", "diagnostics",
             "admissible", "reason", "discretisation")
_DATA_KEYS = ("path", "sha256", "n", "dt", "units", "resampled", "sign", "groups", "smooth")
_FIT_KEYS = ("alpha", "alpha_rule", "normalization", "terms", "support", "coefficients",
             "residual", "standardize", "debias", "path")
_PARAM_KEYS = ("vbar", "sigma2", "lam", "omega2", "c", "d", "k2")
_PARTS_KEYS = ("threshold", "weight", "m1", "var1", "m2", "var2", "range1", "range2")


def _version() -> str:
    from .. import __version__
    return __version__


@dataclass(frozen=True)
class Model:
    """A fitted soft-Lasso model, as stored in a ``symfall.model/1`` file.

    Attributes
    ----------
    data, fit, params, parts, diagnostics : dict
        The file's objects of those names (see docs/model-file.md for every key and unit).
    admissible : bool
        False when the fit cannot drive the recursion (β9 = 0, ω² ≤ 0, β3 or β6 zero, k² ≤ 0).
    reason : str or None
        Why the model is not admissible.
    discretisation : str
        ``"paper"`` or ``"consistent"`` (the soft-Lasso discretisation, docs/paper.md §3).
    symfall_version : str
        Version that wrote the model.
    extra : dict
        Every other top-level key (``mixture`` …), kept as read.
    """

    data: dict
    fit: dict
    params: dict
    parts: dict
    diagnostics: dict
    admissible: bool
    reason: str | None = None
    discretisation: str = "paper"
    symfall_version: str = field(default_factory=_version)
    extra: dict = field(default_factory=dict)

    schema = SCHEMA  # class attribute, not a field

    # ---- convenience views --------------------------------------------------------------
    @property
    def coefficients(self) -> dict[str, float]:
        """Coefficient b_j of each library term in Σ b_j θ_j = 0 (all nine names)."""
        return dict(self.fit["coefficients"])

    @property
    def stationary(self) -> bool:
        """``diagnostics.stationary``."""
        return bool(self.diagnostics["stationary"])

    @property
    def mixture(self) -> dict | None:
        """The ``mixture`` object written by ``symfall match``, or None."""
        return self.extra.get("mixture")

    def __getitem__(self, key: str):
        """Dictionary-style access to the top-level keys of the JSON (``model["params"]``)."""
        d = self.to_dict()
        if key not in d:
            raise KeyError(key)
        return d[key]

    def with_extra(self, **keys: Any) -> "Model":
        """A copy with top-level keys added or replaced in :attr:`extra` (e.g. ``mixture=...``)."""
        extra = copy.deepcopy(self.extra)
        extra.update(copy.deepcopy(keys))
        return replace(self, extra=extra)

    def __repr__(self) -> str:
        """One line (at most 200 characters): the terms kept, v̄, ω² [1/step²], λ [1/step],
        admissible, simulable (a mixture with its ε) and the data's source."""
        return repr_text(self.to_dict())

    def _repr_html_(self) -> str:
        """The summary as an HTML table (what a notebook shows), every text escaped."""
        return html_table(self.to_dict())

    def summary(self, path: str | None = None, unsimulable: str | None = None) -> str:
        """The model readable at a glance, several lines (what ``symfall show`` prints).

        The fitted equation in the paper's form β9 v''² + β6 v''v − β3 v'' − β1 v = 0 (the other
        library terms too when the fit kept some), the parameters, the two parts, the
        diagnostics, and the mixture and ε when ``symfall match`` has added them; ``path`` is
        the file named on the first line; ``unsimulable`` why the mixture cannot drive the
        simulation (a last ``simulable  NO`` line).
        """
        try:
            return summary_text(self.to_dict(), path, unsimulable)
        except (TypeError, KeyError, AttributeError, IndexError, ValueError) as exc:
            # a key the loader leaves to its readers (a diagnostics figure, a mixture's part)
            # is not what symfall writes: one line, not a traceback
            raise SymfallError(f"{path or 'the model'} cannot be shown: a key is not as symfall "
                               f"writes it ({type(exc).__name__}: {exc}); see "
                               "docs/model-file.md") from None

    # ---- JSON ---------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The model file's JSON object (a deep copy; keys in docs/model-file.md order)."""
        d = {
            "schema": SCHEMA,
            "symfall_version": self.symfall_version,
            "data": self.data,
            "fit": self.fit,
            "params": self.params,
            "parts": self.parts,
            "diagnostics": self.diagnostics,
            "admissible": bool(self.admissible),
            "reason": self.reason,
            "discretisation": self.discretisation,
        }
        for k, v in self.extra.items():
            if k not in d:
                d[k] = v
        return copy.deepcopy(d)

    @classmethod
    def from_dict(cls, obj: Mapping, source: str = "model") -> "Model":
        """Validate a parsed model file; raise a one-line SymfallError naming what is wrong."""
        _check_schema(obj, source)
        _check_keys(obj, source)
        _check_flags(obj, source)
        _check_optional(obj, source)
        _check_coefficients(obj["fit"]["coefficients"], source)
        check_finite_everywhere(obj, source)  # NaN, Infinity, 1e999: nowhere (symfall.model.rules)
        check_numbers(obj, source)  # each number the loader reads meets its rule
        check_parts(obj["parts"], source)
        _check_params(obj, source)
        if "mixture" in obj and not isinstance(obj["mixture"], Mapping):
            raise SymfallError(f"{source}: 'mixture' is not an object")
        check_chain_keys(obj, source)  # parts.chain, mixture.noise/chain (the regime chain)
        extra = {k: copy.deepcopy(v) for k, v in obj.items() if k not in _TOP_KEYS}
        return cls(
            data=copy.deepcopy(dict(obj["data"])), fit=copy.deepcopy(dict(obj["fit"])),
            params=copy.deepcopy(dict(obj["params"])), parts=copy.deepcopy(dict(obj["parts"])),
            diagnostics=copy.deepcopy(dict(obj["diagnostics"])), admissible=obj["admissible"],
            reason=obj["reason"], discretisation=obj["discretisation"],
            symfall_version=str(obj["symfall_version"]), extra=extra,
        )


# --------------------------------------------------------------------------------------------
# The checks of Model.from_dict, in the order it makes them
# --------------------------------------------------------------------------------------------
def _is_finite_number(x) -> bool:
    """A finite JSON number (int or float, not a bool): what a model file may hold."""
    return isinstance(x, (int, float)) and is_finite_number(x)


def _check_schema(obj, source: str) -> None:
    """The file is a JSON object tagged ``symfall.model/1``."""
    if not isinstance(obj, Mapping):
        raise SymfallError(f"{source} is not a symfall model file (not a JSON object)")
    schema = obj.get("schema")
    if schema != SCHEMA:
        if schema is None:
            raise SymfallError(f"{source} is not a symfall model file (no 'schema' key)")
        raise SymfallError(f"{source}: schema is {schema!r}, expected {SCHEMA!r}")


def _check_keys(obj: Mapping, source: str) -> None:
    """Every top-level key, and every key of data, fit, params, parts and diagnostics."""
    for key in _TOP_KEYS:
        if key not in obj:
            raise SymfallError(f"{source} is incomplete: missing key {key!r}")
    for key, keys in (("data", _DATA_KEYS), ("fit", _FIT_KEYS), ("params", _PARAM_KEYS),
                      ("parts", _PARTS_KEYS), ("diagnostics", ("stationary",))):
        sub = obj[key]
        if not isinstance(sub, Mapping):
            raise SymfallError(f"{source}: {key!r} is not an object")
        for k in keys:
            if k not in sub:
                raise SymfallError(f"{source} is incomplete: missing key '{key}.{k}'")


def _check_flags(obj: Mapping, source: str) -> None:
    """The units are names, the flags true or false, the reason text, a known discretisation."""
    units = obj["data"]["units"]
    if units is not None and not (isinstance(units, Mapping)
                                  and all(isinstance(u, str) for u in units.values())):
        raise SymfallError(f"{source}: 'data.units' is not an object of unit names (such as "
                           "{\"time\": \"s\", \"velocity\": \"cm/s\"})")
    if not isinstance(obj["admissible"], bool):
        raise SymfallError(f"{source}: 'admissible' is not true or false")
    if not isinstance(obj["diagnostics"]["stationary"], bool):
        raise SymfallError(f"{source}: 'diagnostics.stationary' is not true or false")
    if obj["reason"] is not None and not isinstance(obj["reason"], str):
        raise SymfallError(f"{source}: 'reason' is not a string or null")
    if obj["discretisation"] not in DISCRETISATIONS:
        raise SymfallError(
            f"{source}: discretisation {obj['discretisation']!r} is not one of "
            f"{', '.join(DISCRETISATIONS)}"
        )


def _check_optional(obj: Mapping, source: str) -> None:
    """``fit.constraint`` (if any) is one of CONSTRAINTS, ``diagnostics.soft_lasso``/``paper_refit`` objects."""
    if (constraint := obj["fit"].get("constraint", "none")) not in CONSTRAINTS:
        raise SymfallError(f"{source}: fit.constraint {constraint!r} is not one of {', '.join(CONSTRAINTS)}")
    for key in ("soft_lasso", "paper_refit"):
        if key in obj["diagnostics"] and not isinstance(obj["diagnostics"][key], Mapping):
            raise SymfallError(f"{source}: 'diagnostics.{key}' is not an object")


def _check_coefficients(coefs, source: str) -> None:
    """A finite coefficient b_j for each of the nine library terms, and no other term."""
    if not isinstance(coefs, Mapping):
        raise SymfallError(f"{source}: 'fit.coefficients' is not an object")
    for name in TERM_NAMES:
        if name not in coefs:
            raise SymfallError(f"{source} is incomplete: missing coefficient '{name}'")
        if not _is_finite_number(coefs[name]):
            raise SymfallError(f"{source}: coefficient '{name}' is not a finite number")
    unknown = set(coefs) - set(TERM_NAMES)
    if unknown:
        raise SymfallError(f"{source}: unknown library term(s) {', '.join(sorted(unknown))}")


#: Parameters the recursion's likelihood does not identify (docs/paper.md §8): null in its model.
_NOT_IDENTIFIED = {"likelihood": ("c", "d")}


def _check_params(obj: Mapping, source: str) -> None:
    """Finite parameters (or null); an admissible model has them all, with ω² > 0 and k² > 0
    (a likelihood model all but c and d, which its estimator does not identify)."""
    free = _NOT_IDENTIFIED.get(obj.get("estimator"), ())
    for k in _PARAM_KEYS:
        val = obj["params"][k]
        if val is not None and not _is_finite_number(val):
            raise SymfallError(f"{source}: 'params.{k}' is not a finite number or null")
        if obj["admissible"] and val is None and k not in free:
            raise SymfallError(f"{source}: admissible model without 'params.{k}'")
    if obj["admissible"] and not (obj["params"]["omega2"] > 0 and obj["params"]["k2"] > 0):
        raise SymfallError(f"{source}: marked admissible but omega2 or k2 is not positive")


def load_model(path: str | os.PathLike) -> Model:
    """Read and validate a model file.

    Raises
    ------
    SymfallError
        One line, for a missing, unreadable, non-JSON, wrong-schema or incomplete file.
    """
    p = Path(path)
    raw = read_input(p, "model file")
    if not raw.strip():
        raise SymfallError(f"{p} is empty, not a symfall model file")
    try:
        obj = json.loads(raw.decode("utf-8-sig"))  # a BOM (Windows editors) is accepted
    except UnicodeDecodeError:
        raise SymfallError(f"{p} is not a symfall model file (binary data)") from None
    except json.JSONDecodeError as exc:
        raise SymfallError(
            f"{p} is not a symfall model file (invalid JSON at line {exc.lineno}, column {exc.colno})"
        ) from None
    except (ValueError, RecursionError) as exc:  # a 5000-digit number, nesting 10⁵ deep
        raise SymfallError(f"{p} is not a symfall model file ({exc})") from None
    return Model.from_dict(obj, source=str(p))


def save_model(model: Model | Mapping, path: str | os.PathLike, *,
               replace_input: bool = False) -> Path:
    """Write ``model`` to ``path`` atomically (validated first; nothing written on error).

    ``replace_input=True`` allows ``path`` to be a file the running command read (an update in
    place, as ``symfall match --model`` makes); otherwise :func:`symfall.io.atomic_write` refuses
    to overwrite one of the command's inputs.
    """
    if not isinstance(model, Model):
        model = Model.from_dict(model)
    else:
        Model.from_dict(model.to_dict())  # the same checks a reader will make
    try:
        return atomic_write_json(path, model.to_dict(), replace_input=replace_input)
    except SymfallError:
        raise
    except ValueError as exc:  # NaN or inf slipped into the JSON
        raise SymfallError(f"cannot write {path}: {exc}") from None
