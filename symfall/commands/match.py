"""``symfall match``: moment-matched velocity distributions, and a model file's mixture.

Two forms:

* ``symfall match FAMILY --mean M --var S [--midpoint H] [--json]`` prints the distribution of
  FAMILY (uniform, wigner, triangular) with mean M and variance S (Example 2 of the paper); the
  triangular family also needs H, the midpoint (a + b)/2 of its support ("keeping the geometrical
  center").
* ``symfall match --model MODEL.json --family FAMILY [--rule-of-thumb "1,4:7,9"] [--modes 2.5,8]
  [--discretisation paper|consistent]`` builds the two-part superposition from the model's
  ``parts`` (moment matched; or Example 1's fixed supports with ``--rule-of-thumb``), takes v̄ and
  σ_η² as its mean and variance, k² = (σ_η² + 2v̄c(1−d))/σ_η² with the fit's c and d, solves ε, and
  writes the ``mixture`` object (docs/model-file.md) into the model file, atomically.  No
  admissible ε: exit status 3 and the model file is left unchanged.

  ``--drive markov`` (beyond the paper, docs/paper.md §7): the noise's part follows a two-state Markov
  chain with the fit's persistence κ (``parts.chain.kappa``, or ``--kappa K``); the mixture gains
  ``noise`` and ``chain`` and ε solves the generalised ε equation γ(0) = σ_η² for κ and the
  persistent share r of σ_η².  ``--drive semi-markov``: the explicit-duration chain whose
  sojourns follow the fit's dwell laws (``parts.dwell``, written by ``symfall fit --chain
  semi-markov``); the weight is the chain's stationary share of the low part and ε solves
  γ(0) = σ_η² for the chain's autocovariance.  ``--drive memory``: the drive's regimes, the
  velocity's parts read back through the fitted recursion, their chain's persistence the
  likelihood's κ (written as ``noise`` "markov", docs/paper.md §10).  ``--drive iid`` (default) is the paper's model.
  ``--noise``, the option's old name, still works and warns (one release): "noise" is the
  tracking noise everywhere else.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..checks import number_list
from ..errors import SymfallError
from .arguments import add_drive_argument
from ..vocabulary import MATCH_DRIVES

DESCRIPTION = __doc__


def register(subparsers) -> None:
    """Add the ``match`` sub-command."""
    p = subparsers.add_parser(
        "match",
        help="moment-matched velocity distributions; a model's mixture and its ε",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("family", nargs="?", metavar="FAMILY",
                   help="uniform, wigner or triangular (or --family with --model)")
    p.add_argument("--mean", type=float, metavar="M", help="target mean m (velocity)")
    p.add_argument("--var", type=float, metavar="S", help="target variance σ² > 0 (velocity²)")
    p.add_argument("--midpoint", type=float, metavar="H",
                   help="triangular only: the support's midpoint h = (a + b)/2 (velocity)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--model", metavar="MODEL.json",
                   help="model file whose parts are matched; its mixture is written in place")
    p.add_argument("--family", dest="family_opt", metavar="FAMILY",
                   help="with --model: uniform, wigner or triangular")
    p.add_argument("--rule-of-thumb", nargs="?", const="1,4:7,9", default=None, metavar="SUPPORTS",
                   help='with --model: Example 1\'s fixed supports "a1,b1:a2,b2" instead of moment '
                        'matching (default "1,4:7,9")')
    p.add_argument("--modes", metavar="C1,C2",
                   help="with --rule-of-thumb, triangular: the two modes (default the supports' "
                        "midpoints, 2.5,8 for Example 1)")
    p.add_argument("--midpoints", metavar="H1,H2",
                   help="with --model, triangular, moment matched: the two supports' midpoints "
                        "(default the midpoints of the parts' observed ranges)")
    p.add_argument("--weight", type=float, metavar="W",
                   help="with --model: weight w of the first part (default the model's parts.weight)")
    p.add_argument("--discretisation", choices=("paper", "consistent"), default=None,
                   help="with --model: the soft-Lasso discretisation ε is solved for (default the "
                        "model's)")
    add_drive_argument(p, help="with --model: the drive's time structure: the paper's iid "
                       "draws (default), the regime-switching chain over the parts, the "
                       "explicit-duration chain of the fit's dwell laws, or (memory) the drive's "
                       "regimes read through the recursion, with the likelihood's κ (all three "
                       "beyond the paper; --noise is its deprecated old name)", choices=MATCH_DRIVES)
    p.add_argument("--kappa", type=float, metavar="K",
                   help="with --drive markov: the chain's persistence κ (default the fit's "
                        "parts.chain.kappa)")
    p.set_defaults(func=run)


def _supports(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """The two supports (a1, b1), (a2, b2) [velocity] of ``--rule-of-thumb "a1,b1:a2,b2"``."""
    halves = text.split(":")
    if len(halves) != 2:
        raise SymfallError(f'--rule-of-thumb needs two supports "a1,b1:a2,b2", got {text!r}')
    s1, s2 = (number_list(h, 2, "--rule-of-thumb support") for h in halves)
    return s1, s2


def run(args) -> int:
    """Run ``symfall match``; returns the exit status."""
    if args.model is not None:
        return _run_model(args)
    for flag, value in (("--family", args.family_opt), ("--rule-of-thumb", args.rule_of_thumb),
                        ("--modes", args.modes), ("--midpoints", args.midpoints),
                        ("--weight", args.weight), ("--discretisation", args.discretisation),
                        ("--drive", args.drive), ("--kappa", args.kappa)):
        if value is not None:
            raise SymfallError(f"{flag} needs --model")
    if args.family is None:
        raise SymfallError("give a FAMILY (uniform, wigner, triangular) with --mean and --var, "
                           "or --model MODEL.json --family FAMILY")
    if args.mean is None or args.var is None:
        raise SymfallError("give both --mean and --var")
    from ..mixtures.matching import match_moments

    dist = match_moments(args.family, args.mean, args.var, args.midpoint)
    result = {"family": dist.family, **dist.to_dict()}
    if args.json:
        print(json.dumps(result))
    else:
        names = [n for n in ("a", "mode", "b") if n in result]
        values = [result[n] for n in names]
        # 10 digits, or all 17 where 10 would print distinct parameters alike (|m| >> sigma)
        digits = 10 if len({f"{v:.10g}" for v in values}) == len(set(values)) else 17
        fields = ", ".join(f"{n} = {v:.{digits}g}" for n, v in zip(names, values))
        print(f"{dist.family}: {fields}  (mean {dist.mean:.10g}, variance {dist.variance:.10g})")
    return 0


# --------------------------------------------------------------------------------------------
# --model
# --------------------------------------------------------------------------------------------
def _run_model(args) -> int:
    from ..mixtures.matching import mixture_for_model
    from ..model import load_model, save_model

    if args.mean is not None or args.var is not None or args.midpoint is not None:
        raise SymfallError("--mean, --var and --midpoint do not apply with --model (the model's "
                           "parts give the moments; see --midpoints)")
    if args.family is not None and args.family_opt is not None and args.family != args.family_opt:
        raise SymfallError(f"two families given: {args.family} and {args.family_opt}")
    family = args.family_opt or args.family
    if family is None:
        raise SymfallError("--model needs --family (uniform, wigner, triangular)")
    if args.rule_of_thumb is not None:
        if args.midpoints is not None:
            raise SymfallError("--midpoints applies to moment matching, not --rule-of-thumb")
    elif args.modes is not None:
        raise SymfallError("--modes applies to --rule-of-thumb only")
    path = args.model
    model = load_model(path)
    updated = mixture_for_model(
        model, family,
        supports=_supports(args.rule_of_thumb) if args.rule_of_thumb is not None else None,
        modes=number_list(args.modes, 2, "--modes") if args.modes is not None else None,
        midpoints=number_list(args.midpoints, 2, "--midpoints") if args.midpoints is not None else None,
        weight=args.weight, discretisation=args.discretisation, where=str(path),
        noise=args.drive or "iid", kappa=args.kappa,
    )
    save_model(updated, path, replace_input=True)  # the mixture is written into the model file
    mixture = updated.mixture
    source, vbar, sigma2, k2 = mixture["source"], mixture["mean"], mixture["variance"], mixture["k2"]
    eps = mixture["epsilon"]["selected"]
    discretisation = updated.discretisation

    if args.json:
        print(json.dumps(mixture))
    else:
        comps = "; ".join(
            "(" + ", ".join(f"{v:.6g}" for v in comp.values()) + ")" for comp in mixture["components"]
        )
        print(f"{family} {source} mixture, w = {mixture['weight']:.6g}: {comps}")
        print(f"v̄ = {vbar:.6g}, σ_η² = {sigma2:.6g}, k² = {k2:.6g}, ε = {eps:.6g} "
              f"({discretisation} discretisation)")
        if mixture.get("noise") == "markov":
            chain = mixture["chain"]
            what = ("the drive's regimes (the likelihood's κ)" if args.drive == "memory"
                    else "regime-switching noise")
            print(f"{what}: κ = {chain['kappa']:.6g} (p = {chain['p']:.4g}, "
                  f"q = {chain['q']:.4g} per step), r = {chain['r']:.4g}")
        if mixture.get("noise") == "semi-markov":
            chain = mixture["chain"]
            print(f"semi-Markov noise: mean gap {chain['gaps'].get('mean', float('nan')):.4g}, "
                  f"mean burst {chain['bursts'].get('mean', float('nan')):.4g} steps, "
                  f"r = {chain['r']:.4g}")
        print(f"wrote mixture to {path}", file=sys.stderr)
    return 0
