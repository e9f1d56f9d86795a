"""``symfall simulate``: trajectories of the soft-Lasso recursion (newmain), or of a baseline.

``symfall simulate MODEL.json --steps N [--trajectories M] [--seed S] [--v0 A --v1 B]
[--random-init] [--burn-in K] [--backend python|casadi|c] [--discretisation paper|consistent]
[--model NAME [--param NAME=VALUE ...]] [-o OUT.npy|OUT.csv] [--stats-only [--json] [-o OUT.json]]``

Without ``-o`` the velocities are printed, one step a line (``%.17g``; M > 1: the M trajectories
of a step comma-separated).  ``-o`` writes ``.npy`` (shape (N,), or (M, N) with --trajectories)
or ``.csv`` (a header ``step,v`` or ``step,traj_0,…``, then one row a step, ``%.17g``),
atomically.  Trajectory j uses the stream PCG64(SeedSequence(S, spawn_key=(j,))); without --seed
a fresh seed is drawn.  ``--model`` picks a baseline (newton, stokes, lee, hard-lasso, quadric;
see ``symfall.simulation.baselines``) instead of the soft-Lasso recursion (``soft-lasso``, the default).

``--stats-only`` keeps no trajectory: the C loop feeds the pattern statistics as it simulates
(``symfall.simulate(..., stats=True)``; threshold the model's ``parts.threshold``, else Otsu's;
W1 target the model's mixture) and prints them as ``symfall patterns`` does (``--json``: the
JSON); ``-o OUT.json`` writes the JSON, atomically.  The bursts robust to tracking noise are
counted on the simulation read as the model's data were (its fitted tracking noise added from
each trajectory's reading stream, the band 2 σ_e, docs/paper.md §7), so they compare with the
report's and ``symfall patterns``'s numbers for the data; ``--as-simulated`` counts them on the
velocities as simulated.
"""

from __future__ import annotations

import argparse
import io
import sys

from ..errors import SymfallError

DESCRIPTION = __doc__

#: The number format of every text output of the simulator (round-trips a double exactly).
FLOAT_FORMAT = "%.17g"


def register(subparsers) -> None:
    """Add the ``simulate`` sub-command."""
    p = subparsers.add_parser(
        "simulate", help="simulate the soft-Lasso recursion (or a baseline model)",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model_file", metavar="MODEL.json", help="model file with a mixture")
    p.add_argument("--steps", "-n", type=int, required=True, metavar="N",
                   help="number of velocities N >= 1 (one per step = one sample)")
    p.add_argument("--trajectories", "-m", type=int, default=None, metavar="M",
                   help="number of independent trajectories M >= 1")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="seed (integer >= 0); default: fresh entropy")
    p.add_argument("--v0", type=float, default=None, metavar="A", help="initial value v_0")
    p.add_argument("--v1", type=float, default=None, metavar="B", help="initial value v_1")
    p.add_argument("--random-init", action="store_true",
                   help="draw v_0, v_1 from the mixture (each trajectory's stream, first)")
    p.add_argument("--burn-in", type=int, default=0, metavar="K",
                   help="steps simulated and dropped before the N returned (default 0)")
    p.add_argument("--backend", choices=("python", "casadi", "c"), default=None,
                   help="soft-lasso only: python (reference), casadi (VM) or c (generated C, "
                        "the default)")
    p.add_argument("--discretisation", choices=("paper", "consistent"), default=None,
                   help="soft-lasso only: overrides the model's (ε is solved again if needed)")
    p.add_argument("--model", dest="baseline", default="soft-lasso", metavar="NAME",
                   help="soft-lasso (default), newton, stokes, lee, hard-lasso (hysteresis) or "
                        "quadric")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="baselines: override a parameter (repeatable)")
    p.add_argument("-o", "--output", default=None, metavar="OUT",
                   help="write .npy or .csv instead of printing (.json with --stats-only)")
    p.add_argument("--stats-only", action="store_true",
                   help="soft-lasso only: the pattern statistics of the trajectories, computed "
                        "as they are simulated (none is kept)")
    p.add_argument("--json", action="store_true", help="with --stats-only: print JSON")
    p.add_argument("--as-simulated", action="store_true",
                   help="with --stats-only: count the robust bursts on the velocities as "
                        "simulated (default: read as the model's data were, its fitted "
                        "tracking noise added)")
    p.set_defaults(func=run)


def _load(path: str):
    from ..model import load_model

    return load_model(path)


def _parse_params(items) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise SymfallError(f"--param needs NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise SymfallError(f"--param {name.strip()}: {value!r} is not a number") from None
    return out


def format_text(values) -> str:
    """Rows of ``%.17g`` numbers: one step a line, trajectories comma-separated."""
    import numpy as np

    arr = np.asarray(values, dtype=float)
    rows = arr[:, None] if arr.ndim == 1 else arr.T
    return "".join(",".join(FLOAT_FORMAT % x for x in row) + "\n" for row in rows.tolist())


def format_csv(values) -> str:
    """CSV: header ``step,v`` (or ``step,traj_0,…``), then ``n,%.17g…`` one row a step."""
    import numpy as np

    arr = np.asarray(values, dtype=float)
    rows = arr[:, None] if arr.ndim == 1 else arr.T
    header = "step,v" if arr.ndim == 1 else "step," + ",".join(
        f"traj_{j}" for j in range(arr.shape[0]))
    buf = io.StringIO()
    buf.write(header + "\n")
    for i, row in enumerate(rows.tolist()):
        buf.write(f"{i}," + ",".join(FLOAT_FORMAT % x for x in row) + "\n")
    return buf.getvalue()


def write_output(path: str, values) -> None:
    """Write ``values`` to ``path`` by its extension (.npy, .csv), atomically."""
    import numpy as np

    from ..io import atomic_write, atomic_write_text

    lower = path.lower()
    if lower.endswith(".npy"):
        arr = np.asarray(values, dtype=float)
        atomic_write(path, lambda fh: np.save(fh, arr))
    elif lower.endswith(".csv"):
        atomic_write_text(path, format_csv(values))
    else:
        raise SymfallError(f"cannot tell the format of {path}: use a .npy or .csv extension")


def check_caps(args, kept: bool = True) -> bool:
    """Refuse a ``--burn-in`` or ``--steps`` x ``--trajectories`` past
    :data:`symfall.sweep.MAX_STEPS` (the most steps a sweep task may simulate), one line;
    ``kept``: the trajectories are returned (the message gives their memory).  False when the
    counts are out of range (the simulator says what is wrong)."""
    from ..sweep.values import MAX_STEPS

    steps, burn_in = args.steps, args.burn_in
    m = 1 if args.trajectories is None else args.trajectories
    if steps < 1 or m < 1 or burn_in < 0:
        return False
    if burn_in > MAX_STEPS:
        raise SymfallError(f"--burn-in {burn_in} is more than one run may simulate "
                           f"({MAX_STEPS:.0e} steps, the sweep's cap); use a shorter burn-in")
    if steps * m > MAX_STEPS and not kept:
        raise SymfallError(f"--steps {steps} x --trajectories {m} = {steps * m:.3g} steps is "
                           f"more than one run may simulate ({MAX_STEPS:.0e} steps, the sweep's "
                           "cap); ask for fewer, or run several seeds")
    return True


def check_sizes(args) -> None:
    """Refuse, before anything runs, a request past the sweep's caps (one line).

    ``--burn-in`` and ``--steps`` x ``--trajectories`` may each be at most
    :data:`symfall.sweep.MAX_STEPS` (:func:`check_caps`), and the returned array (plus, for
    the Python backends and the baselines, one trajectory with its burn-in) must fit in this
    machine's memory.
    """
    from ..inputs import check_memory
    from ..sweep.values import MAX_STEPS

    if not check_caps(args):
        return
    steps, burn_in = args.steps, args.burn_in
    m = 1 if args.trajectories is None else args.trajectories
    if steps * m > MAX_STEPS:
        raise SymfallError(f"--steps {steps} x --trajectories {m} = {steps * m:.3g} steps "
                           f"({8 * steps * m / 2**30:.3g} GiB of memory) is more than one run may "
                           f"return ({MAX_STEPS:.0e} steps, the sweep's cap); ask for fewer, or "
                           "run several seeds")
    soft = args.baseline == "soft-lasso"
    # the C kernel writes straight into the result; the others hold a trajectory with its
    # burn-in (the Python backend as a list: about 32 bytes a step)
    per_step = 0 if soft and args.backend in (None, "c") else (
        32 if soft and args.backend == "python" else 8)
    what = f"{m} trajector{'y' if m == 1 else 'ies'} of {steps} steps"
    if per_step and burn_in:
        what += f" after a burn-in of {burn_in}"
    check_memory(8 * m * steps + per_step * (burn_in + steps), what)


def run_stats_only(args, model) -> int:
    """``symfall simulate --stats-only``: the statistics, printed or written as JSON."""
    import json

    from ..io import atomic_write_json
    from ..patterns.fused import simulate
    from .patterns import format_text as stats_text

    if args.baseline != "soft-lasso":
        raise SymfallError("--stats-only is for the soft-lasso model")
    if args.output is not None and not args.output.lower().endswith(".json"):
        raise SymfallError(f"--stats-only writes JSON: use a .json extension, not {args.output}")
    check_caps(args, kept=False)  # (no trajectory is kept: no memory to check)
    stats = simulate(model, steps=args.steps, seed=args.seed, backend=args.backend or "c",
                     v0=args.v0, v1=args.v1, burn_in=args.burn_in,
                     trajectories=args.trajectories, random_init=args.random_init,
                     discretisation=args.discretisation, stats=True,
                     observe=not args.as_simulated)
    d = stats.to_dict()
    if args.output is not None:
        atomic_write_json(args.output, d)
    print(json.dumps(d, indent=2) if args.json else stats_text(stats))
    return 0


def run(args) -> int:
    """Run ``symfall simulate``."""
    if args.stats_only:
        return run_stats_only(args, _load(args.model_file))
    if args.json or args.as_simulated:
        raise SymfallError(f"{'--json' if args.json else '--as-simulated'} is for --stats-only")
    out = args.output
    if out is not None and not out.lower().endswith((".npy", ".csv")):
        raise SymfallError(f"cannot tell the format of {out}: use a .npy or .csv extension")
    check_sizes(args)
    model = _load(args.model_file)
    common = dict(steps=args.steps, seed=args.seed, v0=args.v0, v1=args.v1,
                  burn_in=args.burn_in, trajectories=args.trajectories,
                  random_init=args.random_init)
    if args.baseline == "soft-lasso":
        if args.param:
            raise SymfallError("--param is for the baseline models (--model NAME)")
        from ..patterns.fused import simulate

        values = simulate(model, backend=args.backend or "c",
                          discretisation=args.discretisation, **common)
    else:
        if args.backend not in (None, "python"):
            raise SymfallError(f"the baseline models run in Python only, not --backend "
                               f"{args.backend}")
        if args.discretisation is not None:
            raise SymfallError("--discretisation is for the soft-lasso model")
        from ..simulation.baselines import simulate_baseline

        values = simulate_baseline(args.baseline, model, params=_parse_params(args.param),
                                   **common)
    if out is None:
        sys.stdout.write(format_text(values))
    else:
        write_output(out, values)
    return 0
