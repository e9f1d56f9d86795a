r"""Benchmarks (``symfall bench``): figures printed, never asserted.

Each benchmark is a function ``(options) -> BenchResult`` registered in :data:`BENCHMARKS`;
``symfall bench NAME`` runs one, ``symfall bench`` all of them.

``simulate`` (the simulator), in one run:

* ns per step of the ``python``, ``casadi`` and ``c`` backends of :func:`symfall.simulate`;
* ns per step of the pipeline a user would otherwise write with numpy and scipy: vectorised
  sampling of the mixture (``Superposition.sample``) then the IIR filter
  ``scipy.signal.lfilter`` of the AR(2) form of (newmain);
* for context, ns per step of the same pipeline with the leanest numpy sampler (one
  ``np.where`` between the parts' transforms), not a target;
* ns per step of a plain hand-written C loop of the same recursion and sampling
  (``symfall/simulation/csrc/bench_plain.c``), the reference the generated kernel is measured against;
* the first compile of the kernel (into an empty cache) and a cached load (sources regenerated,
  hash, ``dlopen``), in ms, each timed around ``load_kernel()`` in a fresh interpreter (so that
  nothing is cached in the process and the library is really mapped; a cached load includes the
  check of the cache entry, SHA-256 of the library against its record; the interpreter's start and
  imports are not counted);
* the wall time of M = 2 trajectories against M = 1 (the C loop runs trajectories in threads;
  on two free cores the ratio is about 1);
* M = 4 trajectories on one thread in one call (the C loop interleaves 4 independent
  recursions in one loop body, each with its own stream) against four calls of one.

Every timing is the best of ``repeat`` runs (wall clock, ``time.perf_counter``); the numbers of
the backends are checked against each other before they are reported.  Targets:
c ≤ 1.3 × plain C, ≥ 8 × faster than numpy + lfilter and than the fastest numpy pipeline timed,
first compile < 1 s, cached load < 50 ms, M = 4 on one thread ≤ 0.6 × four single runs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..temporaries import make_temp_dir, remove_temp_dir

__all__ = ["BenchResult", "BENCHMARKS", "bench_simulate", "demo_model", "interleaved_best",
           "load_note", "run_benchmarks"]


@dataclass(frozen=True)
class BenchResult:
    """A benchmark's figures: ``name``, ``figures`` (label → value), ``units`` (label → unit),
    ``notes`` (lines), ``targets`` (label → (comparison text, met))."""

    name: str
    figures: dict[str, float]
    units: dict[str, str]
    notes: tuple[str, ...] = ()
    targets: dict[str, tuple[str, bool]] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON form."""
        return {"name": self.name, "figures": self.figures, "units": self.units,
                "notes": list(self.notes),
                "targets": {k: {"target": t, "met": m} for k, (t, m) in self.targets.items()}}

    def format(self) -> str:
        """Human-readable lines."""
        lines = [f"== {self.name} =="]
        width = max(len(k) for k in self.figures)
        for k, v in self.figures.items():
            lines.append(f"  {k:<{width}}  {v:12.4g} {self.units.get(k, '')}")
        for k, (t, met) in self.targets.items():
            lines.append(f"  target {k}: {t}: {'met' if met else 'NOT met'}")
        lines.extend(f"  {n}" for n in self.notes)
        return "\n".join(lines)


def demo_model(family: str = "uniform") -> dict:
    """A model dict for benchmarks: ω² = 0.05, λ = 0.1, c = 1, d = 0.9 (a plausible fit, not
    measured), the paper's Example 2 moment-matched components with w = 0.9683, ε solved."""
    from .. import symbolic as sym
    from ..mixtures.superposition import superposition_from_dict
    from ..symbolic.epsilon import solve_epsilon
    from ..vocabulary import EXAMPLE2_TABLE, PAPER_WEIGHT

    keys = ("a", "mode", "b") if family == "triangular" else ("a", "b")
    comps = [dict(zip(keys, row)) for row in EXAMPLE2_TABLE[family]]
    omega2, lam, c, d = 0.05, 0.1, 1.0, 0.9
    mixture: dict[str, Any] = {"family": family, "weight": PAPER_WEIGHT, "components": comps}
    sp = superposition_from_dict(mixture)
    mean, var = float(sp.mean), float(sp.variance)
    k2 = float(sym.k2_expression(var, mean, c, d))
    mixture.update(mean=mean, variance=var, k2=k2,
                   epsilon=solve_epsilon(omega2, lam, k2).to_dict())
    return {"params": {"omega2": omega2, "lam": lam, "vbar": mean, "sigma2": var, "c": c,
                       "d": d, "k2": k2},
            "discretisation": "paper", "mixture": mixture}


def _best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def interleaved_best(fns: dict[str, Callable[[], Any]], repeat: int):
    """({name: best wall time [s]}, {name: last output}) of ``repeat`` rounds, each running
    every function once in turn (so that a slow spell of a shared machine hits them all)."""
    best = {k: float("inf") for k in fns}
    outs: dict[str, Any] = {}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            outs[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best, outs


def _numpy_lfilter(model: dict, setup, steps: int, seed: int) -> np.ndarray:
    """The pipeline a user would write: vectorised sampling, then scipy.signal.lfilter."""
    from scipy.signal import lfilter, lfiltic

    from ..mixtures.superposition import superposition_from_dict
    from .streams import trajectory_generators

    phi1, phi2, psi, mu = setup.coefficients
    rng = trajectory_generators(seed, 1)[0]
    v = superposition_from_dict(model["mixture"]).sample(steps, rng)
    x = psi * (v - setup.vbar) + mu
    a = [1.0, -phi1, -phi2]
    zi = lfiltic([1.0], a, y=[setup.vbar, setup.vbar])
    return lfilter([1.0], a, x, zi=zi)[0]


_FRESH_LOAD = """\
import json, time
import symfall.simulation.kernel as ck
t0 = time.perf_counter()
kernel = ck.load_kernel()
print(json.dumps({"ms": (time.perf_counter() - t0) * 1e3, "compiled": kernel.info.compiled}))
"""


def _fresh_load(cache: Path) -> tuple[float, bool]:
    """(ms, compiled) of :func:`symfall.simulation.kernel.load_kernel` in a new Python process whose cache
    directory is ``cache``: with an empty directory a true cold compile (CasADi code generation,
    the compiler, the atomic move, ``dlopen``); with a filled one a cached load as a new session
    sees it (code generation, hash, ``dlopen`` of a library not yet mapped)."""
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    # its own session: a Ctrl-C reaches this process, which stops the child's whole group
    # (the child and its compiler) before the cache folder is removed, so nothing of theirs
    # outlives the benchmark in the cache or $TMPDIR
    proc = subprocess.Popen([sys.executable, "-c", _FRESH_LOAD], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=300)
    except BaseException:
        _stop_group(proc)
        raise
    if proc.returncode != 0:
        last = (stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the kernel could not be built in a fresh process: {last}")
    out = json.loads(stdout.strip().splitlines()[-1])
    return float(out["ms"]), bool(out["compiled"])


def _stop_group(proc: subprocess.Popen, grace_s: float = 0.3) -> None:
    """SIGINT to ``proc``'s process group (its finally blocks remove its build folder, the
    compiler removes its temporaries), SIGKILL to what is left after ``grace_s``."""
    import signal

    for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue
        try:  # the child is gone; its compiler may not be yet
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return


def _numpy_where_lfilter(model: dict, setup, steps: int, seed: int) -> np.ndarray:
    """The same pipeline with the leanest numpy sampler a user might write: one ``np.where``
    between the two parts' transforms (each evaluated on every draw) instead of the masked
    assignments of ``transform_uniforms``; the same stream contract and operations, so the
    same numbers."""
    from scipy.signal import lfilter, lfiltic

    from .streams import trajectory_generators

    phi1, phi2, psi, mu = setup.coefficients
    rng = trajectory_generators(seed, 1)[0]
    u = rng.random((steps, 3))
    u0, u1, u2 = u[:, 0], u[:, 1], u[:, 2]
    (a1, b1, m1), (a2, b2, m2) = setup.components
    with np.errstate(invalid="ignore"):  # the triangular branch not taken may be sqrt(< 0)
        if setup.family == "uniform":
            x1, x2 = a1 + (b1 - a1) * u1, a2 + (b2 - a2) * u1
        elif setup.family == "wigner":
            c = np.cos(2 * np.pi * u2)
            r = np.sqrt(u1)
            x1 = 0.5 * (a1 + b1) + 0.5 * (b1 - a1) * r * c
            x2 = 0.5 * (a2 + b2) + 0.5 * (b2 - a2) * r * c
        else:
            x1, x2 = (np.where(u1 < (m - a) / (b - a), a + np.sqrt(u1 * (b - a) * (m - a)),
                               b - np.sqrt((1 - u1) * (b - a) * (b - m)))
                      for a, b, m in ((a1, b1, m1), (a2, b2, m2)))
    v = np.where(u0 < setup.weight, x1, x2)
    x = psi * (v - setup.vbar) + mu
    a = [1.0, -phi1, -phi2]
    zi = lfiltic([1.0], a, y=[setup.vbar, setup.vbar])
    return lfilter([1.0], a, x, zi=zi)[0]


def _plain_kernel():
    from importlib import resources

    import ctypes

    from ..errors import SymfallError
    from ..compiling import CompilerUnavailable, compile_shared

    src = resources.files("symfall.simulation").joinpath("csrc", "bench_plain.c").read_text()
    try:
        path, _ = compile_shared({"bench_plain.c": src}, "bench_plain.c", "symfall-bench-plain",
                                 flags=("-std=gnu99", "-O3", "-ffp-contract=off",
                                        "-fno-math-errno", "-fPIC", "-shared"))
    except CompilerUnavailable as exc:
        raise SymfallError(f"cannot build the plain C loop of the simulate benchmark: {exc}") \
            from None
    lib = ctypes.CDLL(str(path))
    dp = ctypes.POINTER(ctypes.c_double)
    up = ctypes.POINTER(ctypes.c_uint64)
    lib.plain_run.restype = None
    lib.plain_run.argtypes = [dp, ctypes.c_int, dp, up, ctypes.c_int64, dp]
    return lib, dp, up


def _require_compiler() -> None:
    """The c backend and the plain C loop are half of this benchmark: without a working compiler
    it cannot run (one error line naming $CC, not a traceback or figures without them)."""
    from ..errors import SymfallError
    from ..compiling import CompilerUnavailable
    from .kernel import load_kernel

    try:
        load_kernel()
    except CompilerUnavailable as exc:
        cc = os.environ.get("CC", "").strip()
        which = f"$CC={cc!r}" if cc else "cc ($CC is unset)"
        raise SymfallError(f"the simulate benchmark needs a working C compiler for the c "
                           f"backend and the plain C loop; {which}: {exc}") from None


def _compile_figures(repeat: int, fig: dict, units: dict, notes: list) -> None:
    """The first compile + load and a cached load of the kernel (ms), each in a fresh
    interpreter with an empty / a filled cache directory."""
    from ..compiling import compiler_command

    tmp = make_temp_dir("bench-cache")
    try:
        colds = [_fresh_load(Path(tmp, f"cold{i}")) for i in range(max(1, min(3, repeat)))]
        warm_dir = Path(tmp, "cold0")
        warms = [_fresh_load(warm_dir) for _ in range(max(1, min(5, repeat)))]
    finally:
        remove_temp_dir(tmp)
    if not all(c for _, c in colds) or any(c for _, c in warms):
        raise RuntimeError("the compile benchmark did not compile into the empty caches, or "
                           "recompiled from a full one")
    fig["first compile + load"] = min(t for t, _ in colds)
    fig["cached load"] = min(t for t, _ in warms)
    units["first compile + load"] = units["cached load"] = "ms"
    notes.append(f"compile and cached load: load_kernel() timed inside a fresh interpreter (imports "
                 f"excluded) with an empty / a filled cache directory, best of {len(colds)} / "
                 f"{len(warms)}; compiler {compiler_command()}")


def _plain_run(setup, steps: int, seed: int) -> Callable[[], np.ndarray]:
    """The plain C loop of ``steps`` steps from trajectory 0's stream, a fresh output each run."""
    from .kernel import FAMILY_CODES, states_of
    from .streams import trajectory_generators

    lib, dp, up = _plain_kernel()
    coef = np.array(setup.coefficients)
    mix = np.array(setup.mixture_vector)
    st = states_of(trajectory_generators(seed, 1))[0].copy()

    def plain():  # a fresh output array each run, as simulate() returns one
        plain_out = np.empty(steps)
        lib.plain_run(coef.ctypes.data_as(dp), FAMILY_CODES[setup.family],
                      mix.ctypes.data_as(dp), st.ctypes.data_as(up), steps,
                      plain_out.ctypes.data_as(dp))
        return plain_out

    return plain


def _one_thread(setup, steps: int, seed: int, m: int, together: bool):
    """M trajectories on one thread: in one call (interleaved, ``SYMFALL_LANES`` at a time), or
    one call per trajectory (a list of M arrays: no copy into one array is timed)."""
    from .kernel import load_kernel, states_of
    from .streams import trajectory_generators

    kernel = load_kernel()
    st = states_of(trajectory_generators(seed, m))
    args = (setup.discretisation, setup.params, setup.family, setup.mixture_vector)
    kw = dict(random_init=False, v0=setup.vbar, v1=setup.vbar, burn_in=0, steps=steps,
              nthreads=1)
    if together:
        return kernel.run(*args, states=st, trajectories=m, **kw)
    return [kernel.run(*args, states=st[j:j + 1], trajectories=1, **kw)[0] for j in range(m)]


def _timed_runs(model, setup, steps: int, small: int, repeat: int, seed: int):
    """Best wall times (s) and outputs of every pipeline: python and casadi on ``small`` steps,
    then interleaved rounds of the fast ones on ``steps``."""
    from .backends import simulate_velocities

    t_py, v_py = _best(lambda: simulate_velocities(model, steps=small, seed=seed, backend="python"),
                       max(1, repeat // 2))
    t_ca, v_ca = _best(lambda: simulate_velocities(model, steps=small, seed=seed, backend="casadi"),
                       max(1, repeat // 2))
    plain = _plain_run(setup, steps, seed)
    # interleaved rounds, best of each: a load that comes and goes hits all pipelines alike
    best, outs = interleaved_best({
        "c": lambda: simulate_velocities(model, steps=steps, seed=seed, backend="c"),
        "numpy": lambda: _numpy_lfilter(model, setup, steps, seed),
        "numpy_where": lambda: _numpy_where_lfilter(model, setup, steps, seed),
        "plain": plain,
        "m1": lambda: simulate_velocities(model, steps=steps, seed=seed, trajectories=1),
        "m2": lambda: simulate_velocities(model, steps=steps, seed=seed, trajectories=2),
        "lanes4": lambda: _one_thread(setup, steps, seed, 4, together=True),
        "single4": lambda: _one_thread(setup, steps, seed, 4, together=False),
    }, repeat)
    best.update(python=t_py, casadi=t_ca)
    outs.update(python=v_py, casadi=v_ca)
    return best, outs


def _check_agreement(outs: dict, small: int) -> None:
    """The figures are only worth reporting if every pipeline computed the same trajectory."""
    v_c = outs["c"]
    np.testing.assert_allclose(outs["python"], v_c[:small], rtol=0, atol=1e-9)
    np.testing.assert_allclose(outs["casadi"], v_c[:small], rtol=0, atol=1e-9)
    np.testing.assert_allclose(outs["plain"], v_c, rtol=0, atol=1e-9)
    np.testing.assert_allclose(outs["numpy"], v_c, rtol=0, atol=1e-6)
    np.testing.assert_allclose(outs["numpy_where"], v_c, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(outs["lanes4"], np.vstack(outs["single4"]))
    np.testing.assert_array_equal(outs["lanes4"][0], v_c)


def _step_figures(best: dict, steps: int, small: int, fig: dict, units: dict) -> None:
    """ns per step of each pipeline, and the ratios between them (x)."""
    t_c, t_np, t_plain, t1, t2 = (best[k] for k in ("c", "numpy", "plain", "m1", "m2"))
    for label, t, n in (("python backend", best["python"], small),
                        ("casadi backend", best["casadi"], small),
                        ("c backend", t_c, steps), ("numpy + lfilter", t_np, steps),
                        ("numpy(where) + lfilter", best["numpy_where"], steps),
                        ("plain C loop", t_plain, steps)):
        fig[label] = t / n * 1e9
        units[label] = "ns/step"

    fig["wall M=2 / wall M=1"] = t2 / t1
    fig["throughput speedup M=2"] = 2 * t1 / t2
    units["wall M=2 / wall M=1"] = units["throughput speedup M=2"] = "x"
    fig["M=4 one thread, one call / four calls"] = best["lanes4"] / best["single4"]
    units["M=4 one thread, one call / four calls"] = "x"
    fig["c / plain C"] = t_c / t_plain
    fig["numpy+lfilter / c"] = t_np / t_c
    fig["numpy(where)+lfilter / c"] = best["numpy_where"] / t_c
    fig["fastest numpy pipeline / c"] = min(t_np, best["numpy_where"]) / t_c
    units["c / plain C"] = units["numpy+lfilter / c"] = units["numpy(where)+lfilter / c"] = "x"
    units["fastest numpy pipeline / c"] = "x"


def load_note() -> str:
    """The machine's cores and load average (os.getloadavg), one line for a benchmark's notes."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):
        load = "unknown"
    return (f"{cores} cores, load average {load} (1, 5, 15 min; timings are wall clock: a "
            f"shared machine slows them; rerun for stable figures)")


def _machine_notes(setup, steps: int, small: int, repeat: int) -> list[str]:
    """The run's size, the cores and the load average (the timings are wall clock)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    notes = [f"{steps} steps (python, casadi: {small}); best of {repeat}; {cores} cores; "
             f"family {setup.family}, discretisation {setup.discretisation}"]
    try:
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):
        load = "unknown"
    notes.append(f"load average {load} (timings are wall clock: a shared machine slows them; "
                 f"rerun for stable figures)")
    return notes


def _targets(fig: dict) -> dict[str, tuple[str, bool]]:
    """The simulator's targets (module doc) and whether each is met."""
    return {
        "c vs plain C": ("<= 1.3x", fig["c / plain C"] <= 1.3),
        "c vs numpy+lfilter": (">= 8x faster", fig["numpy+lfilter / c"] >= 8),
        "c vs the fastest numpy pipeline": (">= 8x faster", fig["fastest numpy pipeline / c"] >= 8),
        "M=4 interleaved on one thread": ("<= 0.6x four single runs",
                                          fig["M=4 one thread, one call / four calls"] <= 0.6),
        "first compile": ("< 1000 ms", fig["first compile + load"] < 1000),
        "cached load": ("< 50 ms", fig["cached load"] < 50),
        "M=2 uses both cores": ("speedup >= 1.6", fig["throughput speedup M=2"] >= 1.6),
    }


def bench_simulate(steps: int = 2_000_000, repeat: int = 9, model: Any = None,
                   seed: int = 1) -> BenchResult:
    """The simulator benchmark (module doc).  ``steps`` for the fast pipelines; the python and
    casadi backends run steps/10 (at least 10⁴, at most ``steps``)."""
    from .kernel import load_kernel
    from .setup import setup_from_model

    model = demo_model() if model is None else (model.to_dict() if hasattr(model, "to_dict")
                                                else model)
    setup = setup_from_model(model)
    _require_compiler()
    fig: dict[str, float] = {}
    units: dict[str, str] = {}
    notes: list[str] = []
    _compile_figures(repeat, fig, units, notes)
    load_kernel()  # the user's cache, for the runs below
    small = min(steps, max(10_000, steps // 10))  # (the c run it is compared with has steps)
    best, outs = _timed_runs(model, setup, steps, small, repeat, seed)
    _check_agreement(outs, small)
    _step_figures(best, steps, small, fig, units)
    notes.extend(_machine_notes(setup, steps, small, repeat))
    return BenchResult("simulate", fig, units, tuple(notes), _targets(fig))


#: name → benchmark function (keyword options: steps, repeat, model).
BENCHMARKS: dict[str, Callable[..., BenchResult]] = {"simulate": bench_simulate}


def run_benchmarks(names=None, **options) -> list[BenchResult]:
    """Run the named benchmarks (all when None), in registry order."""
    chosen = list(BENCHMARKS) if not names else list(names)
    return [BENCHMARKS[n](**options) for n in chosen]
