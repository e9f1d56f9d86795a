r"""The pattern statistics benchmark (``symfall bench statistics``): figures printed, never asserted.

In one run, each figure beside its baseline (interleaved rounds, best of ``repeat``, wall clock):

* the sweep task's statistics fused into the simulation
  (:func:`symfall.patterns.fused.simulate_statistics` with the arguments
  :func:`symfall.sweep.task.run_task` passes: the model's threshold, the mixture as the W1
  target on a grid fixed on its support, 9 windows, the robust bursts with the model's reading:
  one pass, nothing kept) against the bare simulation of the same steps by the same kernel
  (target ≤ 1.5×), and against the task as it was (the simulation, then the Python statistics
  in chunks of 2¹⁶ samples); beside it the same task with the robust bursts read through a
  velocity noise of 2 % of the velocity's sd (the cost of observation space: the noise's
  normals, drawn always, their logarithm taken only near the band), and without the bursts;
* the same without a W1 target (one pass, nothing kept);
* :func:`symfall.patterns.statistics.pattern_statistics` of an array, the C pass (target ≤ 15 ns
  per sample) against the Python reference accumulators (the statistics before the C pass),
  threshold given and W1 target as in a sweep.

The C and the Python statistics are checked to agree (1e-12 of the data's scale) before any
figure is reported.  Units: ns per step (sample), ratios ×.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..simulation.bench import interleaved_best

__all__ = ["bench_statistics"]


def _check(a, b) -> None:
    """The C and the Python statistics agree to 1e-12 of the data's scale."""
    scale = max(abs(b.mean), b.variance, 1.0)
    da, db = a.to_dict(), b.to_dict()
    for key in ("mean", "variance", "share_above", "excursions", "w1", "threshold"):
        if abs(da[key] - db[key]) > 1e-12 * scale:
            raise RuntimeError(f"the C and the Python statistics differ in {key}: "
                               f"{da[key]!r} against {db[key]!r}")
    if np.max(np.abs(np.subtract(da["acf"], db["acf"]))) > 1e-12:
        raise RuntimeError("the C and the Python statistics differ in the acf")


def _functions(model: dict, steps: int, seed: int) -> dict[str, Callable[[], Any]]:
    from ..mixtures.superposition import superposition_from_dict
    from ..simulation.kernel import load_kernel, states_of
    from ..simulation.setup import setup_from_model
    from ..simulation.streams import trajectory_generators
    from .fused import simulate_statistics
    from .statistics import pattern_statistics

    from .bursts import reading_noise
    from .fused import burst_readings
    from ..simulation.streams import observation_generators

    setup = setup_from_model(model)
    target = superposition_from_dict(setup.mixture_dict())
    as_run = burst_readings(reading_noise(model), observation_generators(seed, 1))
    sd = 0.02 * float(np.sqrt(setup.mixture_dict().get("variance") or 1.0))
    read = burst_readings({"observed": "velocity", "sigma": sd, "velocity_sd": sd},
                          observation_generators(seed, 1))
    parts = model.get("parts") if isinstance(model.get("parts"), dict) else {}
    thr = parts.get("threshold", setup.vbar)
    kernel = load_kernel()
    st = states_of(trajectory_generators(seed, 1))
    v = setup.vbar
    x = kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                   random_init=False, v0=v, v1=v, burn_in=0, steps=steps, states=st,
                   trajectories=1, nthreads=1)
    return {
        "bare": lambda: kernel.run(setup.discretisation, setup.params, setup.family,
                                   setup.mixture_vector, random_init=False, v0=v, v1=v,
                                   burn_in=0, steps=steps, states=st, trajectories=1,
                                   nthreads=1),
        "task": lambda: simulate_statistics(setup, steps, st, v, v, threshold=thr,
                                            target=target, windows=9, keep=1 << 20,
                                            threshold_rule="model", bursts=as_run),
        "task_read": lambda: simulate_statistics(setup, steps, st, v, v, threshold=thr,
                                                 target=target, windows=9, keep=1 << 20,
                                                 threshold_rule="model", bursts=read),
        "task_plain": lambda: simulate_statistics(setup, steps, st, v, v, threshold=thr,
                                                  target=target, windows=9, keep=1 << 20,
                                                  threshold_rule="model"),
        "task_before": lambda: pattern_statistics(
            kernel.run(setup.discretisation, setup.params, setup.family, setup.mixture_vector,
                       random_init=False, v0=v, v1=v, burn_in=0, steps=steps, states=st,
                       trajectories=1, nthreads=1),
            threshold=thr, target=target, windows=9, chunk=1 << 16, engine="python",
            threshold_rule="model"),
        "one_pass": lambda: simulate_statistics(setup, steps, st, v, v, threshold=thr,
                                                target=None, windows=9),
        "array_c": lambda: pattern_statistics(x, threshold=thr, target=target, engine="c"),
        "array_py": lambda: pattern_statistics(x, threshold=thr, target=target,
                                               engine="python"),
    }


def bench_statistics(steps: int = 1_000_000, repeat: int = 5, model: Any = None,
                     seed: int = 1):
    """The statistics benchmark (module doc): ``steps`` per trajectory (a sweep task's 10⁶ by
    default), best of ``repeat``; ``model`` a model with a mixture (default the demo model)."""
    from ..simulation.bench import BenchResult, demo_model, load_note

    model = demo_model() if model is None else (model.to_dict() if hasattr(model, "to_dict")
                                                else model)
    best, outs = interleaved_best(_functions(model, steps, seed), repeat)
    _check(outs["array_c"], outs["array_py"])
    _check(outs["task"], outs["array_py"])
    _check(outs["task"], outs["task_before"])
    ns = {k: t / steps * 1e9 for k, t in best.items()}
    fig = {"bare simulation (c kernel)": ns["bare"],
           "sweep task statistics, fused": ns["task"],
           "sweep task / bare simulation": best["task"] / best["bare"],
           "sweep task, bursts read with velocity noise (2 % sd)": ns["task_read"],
           "bursts read with noise / bare simulation": best["task_read"] / best["bare"],
           "sweep task without the robust bursts": ns["task_plain"],
           "sweep task before (simulate, then Python statistics in 2^16 chunks)":
               ns["task_before"],
           "sweep task before / now": best["task_before"] / best["task"],
           "fused, one pass (no W1)": ns["one_pass"],
           "one pass / bare simulation": best["one_pass"] / best["bare"],
           "pattern_statistics, C pass": ns["array_c"],
           "pattern_statistics, Python reference": ns["array_py"],
           "Python reference / C pass": best["array_py"] / best["array_c"]}
    units = {k: ("x" if "/" in k else "ns/sample") for k in fig}
    targets = {
        "sweep task with full statistics": ("<= 1.5x the bare simulation",
                                            fig["sweep task / bare simulation"] <= 1.5),
        "pattern_statistics on an array": ("<= 15 ns/sample",
                                           fig["pattern_statistics, C pass"] <= 15),
    }
    notes = (f"{steps} steps, one trajectory, best of {repeat}, interleaved rounds; "
             f"family {(model.get('mixture') or {}).get('family', '?')}; the C statistics checked against the Python "
             "reference before reporting", load_note())
    return BenchResult("statistics", fig, units, notes, targets)

