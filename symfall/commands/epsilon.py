"""``symfall epsilon``: solve the ε equation (epsilonequation)."""

from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "epsilon", help="solve the ε equation",
        description="Every real root of the ε equation derived from the recursion, which are "
        "admissible (ε > 0 and a stationary recursion) and the selected one (the admissible root "
        "with the smallest spectral radius). Exit 3 when no root is admissible. With --kappa and "
        "--r, the generalised ε equation of the regime-switching noise (beyond the paper, "
        "docs/paper.md §7), a quartic in ε.",
    )
    p.add_argument("--omega2", type=float, required=True, help="ω² > 0, per step²")
    p.add_argument("--lam", type=float, required=True, help="λ >= 0, per step")
    p.add_argument("--k2", type=float, required=True, help="k² > 0 (dimensionless)")
    p.add_argument("--kappa", type=float, default=0.0, metavar="κ",
                   help="the regime chain's persistence κ = 1 − p − q (default 0: the paper's iid "
                        "noise)")
    p.add_argument("--r", type=float, default=0.0, metavar="R",
                   help="the persistent share r of var η, w(1 − w)(m_high − m_low)²/σ_η², in "
                        "[0, 1] (default 0)")
    p.add_argument("--discretisation", choices=("paper", "consistent"), default="paper",
                   help="soft-Lasso discretisation (default: paper, as printed)")
    p.add_argument("--json", action="store_true", help="print JSON with keys roots, admissible, "
                   "selected, spectral_radius, ...")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..symbolic.epsilon import solve_epsilon

    sol = solve_epsilon(args.omega2, args.lam, args.k2, args.discretisation, kappa=args.kappa,
                        r=args.r)
    if args.json:
        print(json.dumps(sol.to_dict(), indent=2))
    else:
        chain = f", κ = {sol.kappa:.10g}, r = {sol.r:.10g}" if sol.kappa or sol.r else ""
        print(f"ε equation ({sol.discretisation}): ω² = {sol.omega2:.10g}, λ = {sol.lam:.10g}, "
              f"k² = {sol.k2:.10g}{chain}")
        for i, (r, ok, rho, cond) in enumerate(zip(sol.roots, sol.admissible, sol.spectral_radius,
                                                   sol.conditions)):
            mark = "selected" if i == sol.selected_index else ("admissible" if ok else f"fails {cond}")
            print(f"  ε = {r:.12g}   spectral radius {rho:.6g}   {mark}")
        if not sol.roots:
            print("  no real root")
    sol.require_admissible()  # exit 3 with the reason when none is admissible
    return 0
