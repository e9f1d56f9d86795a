"""``symfall check``: every identity of the paper, derived symbolically and checked."""

from __future__ import annotations

import json

from .arguments import add_drive_argument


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
    p.add_argument("--refit", metavar="MODEL", default=None,
                   help="instead: simulate the model --runs times, read each simulation as the "
                        "model's data were read (its tracking noise added), refit it with both "
                        "estimators, and print each parameter's coverage (the runs whose 95%% "
                        "interval holds the simulated value); exit 0 iff the default estimator "
                        "(the recursion's likelihood) covers each in at least 85%% of the runs, "
                        "to a binomial 1%% tolerance")
    add_drive_argument(p, help="with --refit: the drive of the simulation (default iid; "
                       "--noise is its deprecated old name)", choices=("iid", "markov"),
                       default="iid")
    p.add_argument("--steps", type=int, default=None,
                   help="with --refit: simulated steps (default the model's data length)")
    p.add_argument("--seed", type=int, default=0, help="with --refit: the first simulation's seed")
    p.add_argument("--runs", type=int, default=10,
                   help="with --refit: simulations (default 10; seeds SEED, SEED+1, …)")
    p.set_defaults(func=run)


def _refit(args) -> int:
    from ..checks import integer
    from ..model import load_model
    from ..report.refit import refit_check, refit_lines, refit_passes

    result = refit_check(load_model(args.refit), steps=args.steps, seed=args.seed,
                         noise=args.drive, runs=integer(args.runs, "--runs", 1))
    if args.json:
        from ..report.results import jsonable
        print(json.dumps(jsonable(result), indent=2))
    else:
        print("\n".join(refit_lines(result)))
    return 0 if refit_passes(result) else 1


def run(args) -> int:
    from ..symbolic.identities import check_identities

    if args.refit is not None:
        return _refit(args)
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
