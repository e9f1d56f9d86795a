"""``symfall check``: every identity of the paper, derived symbolically and checked."""

from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check", help="check the paper's identities symbolically",
        description="Derive the paper's identities from the recursion with CasADi and check each "
        "exactly (cleared denominators, all Taylor coefficients) and at random points. One line "
        "per identity; exit 0 iff all hold. The rows named 'markov: …' are the regime-switching "
        "model's (beyond the paper): the chain-driven recursion's moments and the generalised ε "
        "equation, and their reduction to the paper's at κ = 0.",
    )
    p.add_argument("--json", action="store_true", help="print a JSON list of objects "
                   "{name, label, holds, method, ...}")
    p.add_argument("--discretisation", choices=("paper", "consistent", "both"), default="both",
                   help="which discretisation of the soft-Lasso term to derive from "
                   "(default: both)")
    p.add_argument("--negative", action="store_true", help="check the negative controls instead "
                   "(deliberately wrong variants; each must be reported as not holding)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..symbolic.identities import check_identities

    discs = ("paper", "consistent") if args.discretisation == "both" else (args.discretisation,)
    results = check_identities(discs, negative=args.negative)
    if args.json:
        print(json.dumps([r.to_dict() for r in results], indent=2))
    else:
        width = max(len(r.name) for r in results)
        lwidth = max(len(r.label) for r in results)
        for r in results:
            disc = r.discretisation or "-"
            verdict = "holds" if r.holds else "DOES NOT HOLD"
            print(f"{r.name:<{width}}  ({r.label:<{lwidth}})  {disc:<10}  {verdict:<13}  {r.method}")
        n_ok = sum(r.holds for r in results)
        print(f"{n_ok} of {len(results)} identities hold")
    all_hold = all(r.holds for r in results)
    if args.negative:
        return 0 if not any(r.holds for r in results) else 1
    return 0 if all_hold else 1
