"""``symfall show MODEL.json``: a model file, readable at a glance.

Prints the fitted equation in the paper's form β9 v''² + β6 v''v − β3 v'' − β1 v = 0 (with the
numbers, and the other library terms when the fit kept some), the parameters, the two parts,
the diagnostics, and the mixture and ε when ``symfall match`` has added them: the text of
:meth:`symfall.model.Model.summary` (:mod:`symfall.model.summary`), with the checks
``symfall simulate`` makes of a mixture.
"""

from __future__ import annotations

import json

from ..errors import SymfallError


def register(subparsers) -> None:
    """Add the ``show`` sub-command."""
    p = subparsers.add_parser(
        "show", help="print a model file in a readable form",
        description="Print a model file (symfall.model/1): the fitted equation in the paper's "
        "form, the parameters, the two-part split, the diagnostics, and the mixture and epsilon "
        "when present.",
    )
    p.add_argument("model", metavar="MODEL.json", help="model file written by symfall fit")
    p.add_argument("--json", action="store_true", help="print the validated JSON instead")
    p.set_defaults(func=run)


def run(args) -> int:
    """Load (validate) the model and print it."""
    from ..model import load_model

    model = load_model(args.model)
    inadmissible = None
    if model.mixture is not None:  # the checks `symfall simulate` makes of a mixture
        from ..errors import InadmissibleError
        from ..simulation.setup import setup_from_model

        try:
            setup_from_model(model)
        except InadmissibleError as exc:  # shown, not refused (docs/model-file.md)
            inadmissible = str(exc)
        except SymfallError as exc:
            raise SymfallError(f"{args.model}: invalid mixture: {exc}") from None
    if args.json:
        try:
            print(json.dumps(model.to_dict(), indent=2, allow_nan=False))
        except ValueError:
            raise SymfallError(f"{args.model} holds NaN or infinite numbers: not valid JSON "
                               "output") from None
    else:
        print(model.summary(args.model, inadmissible))
    return 0


def format_model(model, path: str | None = None) -> str:
    """The human-readable summary of a :class:`~symfall.model.Model` (:meth:`Model.summary`)."""
    return model.summary(path)
