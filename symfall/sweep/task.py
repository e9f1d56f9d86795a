r"""Running one task of a sweep (on a Dask worker, or in-process): simulate, summarise, a row.

A task simulates the recursion (newmain) with the C kernel and summarises the trajectory with
the C pattern statistics fused into the simulation (:mod:`symfall.patterns.fused`: the numbers
of :func:`symfall.patterns.statistics.pattern_statistics`, no trajectory written) into one flat row
(:data:`symfall.sweep.rows.COLUMNS`).  :func:`run_task` never raises: a task that fails is a
row with ``status = "failed"`` and its ``error``.  :func:`run_tasks` runs a bundle of tasks
(one Dask task, :func:`bundle_size`).

Units: time in steps (one sample); ω² per step², λ per step; ε, c, d, k² dimensionless;
velocities in the model's velocity unit; ``wall_s`` in seconds.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import os
import socket
import time
from typing import Any, Iterator, Sequence

import numpy as np

from ..checks import integer
from ..errors import InadmissibleError, SymfallError
from .rows import failed_row, ok_row, one_line
from .spec import Task
from .values import MAX_LAG

__all__ = ["DEFAULT_CHUNK", "STATS_CHUNK", "BUNDLE_STEPS", "warm_kernel", "kernel_loads",
           "kernel_error", "simulate_chunks", "worker_name", "run_task", "run_tasks",
           "bundle_size"]

#: Steps simulated at a time (bounds the memory of a task).
DEFAULT_CHUNK = 1 << 20
#: Samples at a time for statistics read from a file (kept for callers of the chunked reader;
#: a task's statistics are fused into its simulation and read cache-sized blocks in C).
STATS_CHUNK = 1 << 16

#: Steps of work a Dask task (a bundle of sweep tasks) aims at (:func:`bundle_size`).
BUNDLE_STEPS = 4_000_000


# --------------------------------------------------------------------------------------------
# The C kernel, once per process
# --------------------------------------------------------------------------------------------
_KERNEL: dict[str, Any] = {"kernel": None, "error": None, "loads": 0}
#: The modules every task uses, imported with the kernel so that a first task does not pay.
WARMED_MODULES = ("symfall.symbolic.epsilon", "symfall.patterns.statistics",
                  "symfall.patterns.fused")


def warm_kernel():
    """Load (compile on first use, else from the on-disk cache) the C kernel for this process.

    Also imports the modules a task uses, so that a worker's first task does not pay for them.
    Called once per worker by the sweep's worker plugin, and by :func:`run_task` if it has not
    run; :func:`kernel_loads` counts the loads (1 per process).  A missing compiler is recorded,
    not raised, so that the worker starts and its tasks fail with the reason.
    """
    if _KERNEL["kernel"] is None and _KERNEL["error"] is None:
        from ..compiling import CompilerUnavailable
        from ..simulation.kernel import load_kernel

        for module in WARMED_MODULES:  # imported before the first task
            importlib.import_module(module)

        _KERNEL["loads"] += 1
        try:
            _KERNEL["kernel"] = load_kernel()
        except CompilerUnavailable as exc:
            _KERNEL["error"] = exc.summary
    return _KERNEL["kernel"]


def kernel_loads() -> int:
    """How many times this process loaded the C kernel for sweeps (0 or 1)."""
    return int(_KERNEL["loads"])


def kernel_error() -> str | None:
    """Why this process has no C kernel (:attr:`CompilerUnavailable.summary`), or None."""
    return _KERNEL["error"]


def _kernel():
    """The C kernel of this process, or one error line saying why there is none."""
    kernel = warm_kernel()
    if kernel is None:
        raise SymfallError(f"no C kernel on this worker: {_KERNEL['error']}; sweeps need the C "
                           "backend")
    return kernel


# --------------------------------------------------------------------------------------------
# The recursion, in chunks
# --------------------------------------------------------------------------------------------
def simulate_chunks(setup, steps: int, seed: int, v0: float, v1: float, burn_in: int = 0,
                    random_init: bool = False, chunk: int = DEFAULT_CHUNK,
                    kernel=None) -> Iterator[np.ndarray]:
    r"""The velocities of ``symfall.simulate(model, steps, seed, backend="c", …)`` in chunks.

    Yields arrays of at most ``chunk`` velocities (the first: max(chunk, 2)) whose
    concatenation equals, bit for bit, the single-trajectory :func:`symfall.simulate` of the
    same setup and seed, so memory is O(chunk) whatever N.  Between chunks the last two
    velocities (v_{n−1}, v_n) are carried as the next chunk's initial values and the PCG64
    stream is advanced by the doubles the chunk used (three per draw V of the mixture: the
    stream contract of :meth:`symfall.mixtures.superposition.Superposition.sample`; two extra
    draws for ``random_init``).

    Parameters
    ----------
    setup : :class:`symfall.simulation.setup.SimulationSetup` (ε, ω², λ, v̄, k, mixture).
    steps : N ≥ 1; seed : int ≥ 0 (trajectory 0's stream PCG64(SeedSequence(seed, (0,)))).
    v0, v1 : initial values (velocity; ignored with ``random_init``); burn_in : dropped steps.
    """
    from ..simulation.kernel import states_of
    from ..simulation.streams import trajectory_generators

    steps = integer(steps, "steps", 1)
    chunk = integer(chunk, "chunk", 1)
    if setup.noise != "iid":  # the chain's part would restart at each chunk's first draw
        raise SymfallError(f"simulate_chunks draws the paper's iid noise only, not the "
                           f"{setup.noise!r} noise: use symfall.simulate (or stats=True)")
    kernel = kernel if kernel is not None else _kernel()
    gen = trajectory_generators(seed, 1)[0]
    prev, last = float(v0), float(v1)
    first, done = True, 0
    while done < steps:
        # the first chunk has two velocities at least: they are the next chunk's (v_{n-1}, v_n)
        n = min(max(chunk, 2) if first else chunk, steps - done)
        init = random_init and first
        skip = burn_in if first else 0
        block = kernel.run(setup.discretisation, setup.params, setup.family,
                           setup.mixture_vector, random_init=init, v0=prev, v1=last,
                           burn_in=skip, steps=n, states=states_of([gen]), trajectories=1,
                           nthreads=1)[0]
        gen.bit_generator.advance(3 * (n + skip + (2 if init else 0)))
        prev, last = (float(block[-2]), float(block[-1])) if n >= 2 else (last, float(block[-1]))
        first = False
        done += n
        yield block


# --------------------------------------------------------------------------------------------
# The setup of a task: k², ε and the AR(2) step
# --------------------------------------------------------------------------------------------
def _setup(task: Task):
    """(SimulationSetup, info, Superposition) of a task: k², ε (solved, or the override)."""
    return _setup_cached(task.discretisation, task.family, json.dumps(task.mixture, sort_keys=True),
                         tuple(sorted(task.model_params.items())), task.overrides)


def _solved_setup(disc: str, mixture: dict, omega2: float, lam: float, vbar: float,
                  sigma2: float, k2: float):
    """The setup with ε solved from (epsilonequation): the path of ``symfall match`` + simulate.

    The mixture object is written as ``symfall match`` writes it into a model file and read
    back by :func:`symfall.simulation.setup.setup_from_model`, which checks it (ε solves the
    equation, the recursion is stationary) as it checks a model file's.  For the
    regime-switching noise (``mixture["noise"] == "markov"``) ε solves the generalised equation
    of its κ and r (docs/paper.md §7).
    """
    from ..simulation.setup import setup_from_model
    from ..symbolic.epsilon import solve_epsilon

    kappa, r = _chain_kappa_r(mixture)
    sol = solve_epsilon(omega2, lam, k2, disc, kappa=kappa, r=r)
    sol.require_admissible()
    model = {"params": {"omega2": omega2, "lam": lam}, "discretisation": disc,
             "mixture": {**mixture, "mean": vbar, "variance": sigma2, "k2": k2,
                         "epsilon": sol.to_dict()}}
    return setup_from_model(model)


def _chain_kappa_r(mixture: dict) -> tuple[float, float]:
    """(κ, r) of the task's noise (:func:`symfall.simulation.setup.mixture_noise`): (0, 0) for
    the paper's iid draw."""
    from ..simulation.setup import mixture_noise

    return mixture_noise(mixture, float(mixture["weight"]))[1:]


def _override_setup(disc: str, family: str, mixture: dict, eps: float, omega2: float,
                    lam: float, vbar: float, k2: float):
    """The setup with a given ε: (φ1, φ2, ψ, μ) and ρ of the recursion (newmain) for that ε.

    Its variance then need not be σ² (docs/paper.md §3); ε ≤ 0 or ρ ≥ 1 is inadmissible.
    """
    from .. import symbolic as sym
    from ..simulation.setup import SimulationSetup, dwell_tables, mixture_noise
    from ..symbolic.epsilon import spectral_radius

    if not eps > 0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: ε must be > 0")
    coef = tuple(float(x) for x in sym.ar2_coefficients_function(disc)(
        eps, omega2, lam, vbar, math.sqrt(k2)))
    rho = spectral_radius(eps, omega2, lam, disc)
    if not all(math.isfinite(x) for x in coef) or not rho < 1.0:
        raise InadmissibleError(f"inadmissible ε = {eps:g}: the recursion is not stationary "
                                f"(spectral radius {rho:.6g} >= 1)")
    comps = []
    for comp in mixture["components"]:
        comps.append((float(comp["a"]), float(comp["b"]), float(comp.get("mode", math.nan))))
    weight = float(mixture["weight"])
    noise = mixture_noise(mixture, weight)
    tables = dwell_tables(mixture, weight) if noise[0] == "semi-markov" else None
    return SimulationSetup(disc, eps, omega2, lam, vbar, math.sqrt(k2), family, weight,
                           (comps[0], comps[1]), coef, rho, *noise, tables,
                           None if tables is None else dict(mixture["chain"]))


@functools.lru_cache(maxsize=256)
def _setup_cached(disc: str, family: str, mixture_json: str, model_params: tuple,
                  overrides: tuple):
    """(SimulationSetup, info, Superposition) of a task's inputs (hashable: the mixture's JSON).

    ``info`` holds v̄, σ_η², k² (newmainresult), ω², λ, c, d, ε, where ε came from and ρ.
    """
    from ..mixtures.superposition import superposition_from_dict
    from ..mixtures.objects import mixture_k2

    mixture = json.loads(mixture_json)
    sp = superposition_from_dict(mixture)
    params = {**dict(model_params), **dict(overrides)}
    if params.get("epsilon_held") is not None:
        return _held_setup(disc, family, mixture, sp, params)
    omega2, lam, c, d = (float(params[n]) for n in ("omega2", "lam", "c", "d"))
    vbar, sigma2, k2 = mixture_k2(sp, c, d)
    info = {"vbar": vbar, "sigma2": sigma2, "k2": k2, "omega2": omega2, "lam": lam, "c": c,
            "d": d}
    if "epsilon" not in params:
        setup = _solved_setup(disc, mixture, omega2, lam, vbar, sigma2, k2)
        info["epsilon_source"] = "solved"
    else:
        setup = _override_setup(disc, family, mixture, float(params["epsilon"]), omega2, lam,
                                vbar, k2)
        info["epsilon_source"] = "override"
    info["epsilon"] = setup.eps
    info["spectral_radius"] = setup.spectral_radius
    return setup, info, sp


def _held_setup(disc: str, family: str, mixture: dict, sp, params: dict):
    """The setup of a likelihood model's task: ε its own (or the task's ``epsilon``), ω² and λ
    its own or the task's, k² from the variance identity for the drive (c and d, which the
    likelihood does not identify, are refused as overrides)."""
    from ..symbolic.epsilon import k2_for_epsilon

    for name in ("c", "d"):
        if params.get(name) is not None:
            raise SymfallError(f"{name}: a model of the recursion's likelihood has no {name} "
                               "(the recursion does not identify c and d; vary omega2, lam or "
                               "epsilon)")
    omega2, lam = float(params["omega2"]), float(params["lam"])
    eps = float(params.get("epsilon", params["epsilon_held"]))
    kappa, r = _chain_kappa_r(mixture)
    k2 = k2_for_epsilon(eps, omega2, lam, disc, kappa=kappa, r=r)
    vbar, sigma2 = float(sp.mean), float(sp.variance)
    setup = _override_setup(disc, family, mixture, eps, omega2, lam, vbar, k2)
    info = {"vbar": vbar, "sigma2": sigma2, "k2": k2, "omega2": omega2, "lam": lam, "c": None,
            "d": None, "epsilon": setup.eps, "spectral_radius": setup.spectral_radius,
            "epsilon_source": "likelihood" if "epsilon" not in params else "override"}
    return setup, info, sp


# --------------------------------------------------------------------------------------------
# One task
# --------------------------------------------------------------------------------------------
def worker_name() -> str:
    """The Dask worker's address, or ``host:pid`` outside a worker."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError, AttributeError):
        return f"{socket.gethostname()}:{os.getpid()}"


def _initial_values(task: Task, setup) -> tuple[float, float]:
    """(v_0, v_1) of the task (velocity): given, or v̄; NaN when drawn (``random_init``)."""
    if task.random_init:
        return math.nan, math.nan
    v0 = setup.vbar if task.v0 is None else task.v0
    v1 = setup.vbar if task.v1 is None else task.v1
    return v0, v1


def _statistics(task: Task, setup, v0: float, v1: float, sp, chunk: int):
    """The pattern statistics of the task's trajectory (threshold per the task, W1 target
    ``sp``), fused into its simulation (:func:`symfall.patterns.fused.simulate_statistics`):
    kept in memory only when the statistics need its range and it has at most ``chunk``
    steps, else simulated again for each pass; no trajectory is written anywhere."""
    from ..patterns.fused import burst_readings, simulate_statistics
    from ..simulation.kernel import states_of
    from ..simulation.streams import observation_generators, trajectory_generators

    bursts = burst_readings(task.reading, observation_generators(task.seed, 1))
    if isinstance(task.threshold, str):
        thr = task.model_params["threshold"] if task.threshold == "model" else None
    else:
        thr = task.threshold
    _kernel()  # one error line when this worker has no compiler
    return simulate_statistics(setup, task.steps, states_of(trajectory_generators(task.seed, 1)),
                               v0, v1, task.burn_in, task.random_init, threshold=thr, target=sp,
                               windows=task.windows, max_lag=MAX_LAG,
                               threshold_rule=task.threshold if isinstance(task.threshold, str)
                               else "given", keep=chunk, bursts=bursts)


def run_task(task: Task, chunk: int = DEFAULT_CHUNK) -> dict:
    """Run one task; returns its row (:data:`COLUMNS`).  Never raises for the task's own errors.

    Simulates the recursion (newmain) with the C kernel and summarises it with the C pattern
    statistics fused into the simulation (:func:`symfall.patterns.fused.simulate_statistics`;
    threshold per the task; W1 target the task's mixture): the same numbers as
    :func:`symfall.patterns.statistics.pattern_statistics` of ``symfall.simulate``'s
    trajectory.  Memory is bounded: the W1 grid needs the trajectory's range first, so with
    N ≤ chunk the trajectory is kept in memory (8N bytes) for a second pass; a longer one is
    simulated again (same seed, same numbers) instead of being written to disk.  A failure of
    any stage gives a row with ``status = "failed"`` and ``error`` its one-line message.
    """
    t0 = time.perf_counter()
    worker = worker_name()
    try:
        setup, info, sp = _setup(task)
        v0, v1 = _initial_values(task, setup)
        stats = _statistics(task, setup, v0, v1, sp, chunk)
        return ok_row(task, info, v0, v1, stats.to_dict(), t0, worker)
    except Exception as exc:  # noqa: BLE001 - a task's failure is its row, the sweep goes on
        return failed_row(task, one_line(exc), time.perf_counter() - t0, worker)


def run_tasks(tasks: Sequence[Task], chunk: int = DEFAULT_CHUNK) -> list[dict]:
    """:func:`run_task` for each of ``tasks``, in order: one Dask task of a sweep."""
    return [run_task(t, chunk) for t in tasks]


def bundle_size(pending: Sequence[Task], nthreads: int, batch: int | None = None) -> int:
    """Tasks per Dask task: ``batch``, or about :data:`BUNDLE_STEPS` steps of work each.

    Dask costs a few milliseconds of scheduler and client time per task; a task of 10⁶ steps
    takes some 50 ms, so single tasks would spend a tenth of a core on bookkeeping.  Bundles of
    about 4·10⁶ steps make it a few percent, while there stay at least 8 bundles per worker
    thread for the balance at the end (and a single task per bundle for small sweeps).
    """
    if batch is not None:
        return integer(batch, "the batch size", 1)
    if not pending:
        return 1
    mean_steps = sum(t.steps + t.burn_in for t in pending) / len(pending)
    by_work = max(1, int(round(BUNDLE_STEPS / mean_steps)))
    by_balance = max(1, len(pending) // (8 * max(1, nthreads)))
    return min(by_work, by_balance)
