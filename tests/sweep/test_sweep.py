"""Tests of sweeps on Dask (symfall.sweep, symfall sweep): spec, keys, tasks, results, driver."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from _sim_models import make_model  # noqa: E402

import symfall.sweep as sw  # noqa: E402
from symfall.sweep.driver import _register  # noqa: E402
from symfall.sweep.rows import COLUMN_NAMES, dedupe  # noqa: E402
from symfall.sweep.task import STATS_CHUNK, kernel_loads  # noqa: E402
from symfall.cli import main  # noqa: E402
from symfall.mixtures.superposition import superposition_from_dict  # noqa: E402
from symfall.patterns.statistics import pattern_statistics  # noqa: E402
from symfall.patterns.fused import simulate  # noqa: E402
from symfall.simulation.setup import setup_from_model  # noqa: E402

DOCS = Path(__file__).resolve().parents[2] / "docs"
#: Columns that say when and where a row was made, not what it is.
VOLATILE = {"wall_s", "worker", "finished_at"}


# ---- fixtures ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A directory with model files (tests/_sim_models.py): uniform and triangular mixtures."""
    d = tmp_path_factory.mktemp("models")
    for family in ("uniform", "triangular"):
        (d / f"{family}.json").write_text(json.dumps(make_model(family)))
    (d / "model.json").write_text(json.dumps(make_model("uniform")))
    return d


def _spec(directory: Path, text: str, name: str = "sweep.toml") -> Path:
    path = directory / name
    path.write_text(text)
    return path


def _doc(**grid) -> dict:
    """A one-grid spec dict on model.json."""
    return {"grid": [{"model": "model.json", "family": "uniform", "seed": 1, "steps": 1000,
                      **grid}]}


def _keys(doc, base) -> list[str]:
    return [t.key for t in sw.parse_spec(doc, base).tasks]


@pytest.fixture(scope="module")
def client():
    """A local cluster of two single-threaded worker processes, shared by the tests below."""
    import distributed
    cluster = sw.local_cluster(2)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


# ---- the spec and the task keys -------------------------------------------------------------
def test_equivalent_spellings_share_a_key(models, tmp_path):
    shutil.copy(models / "triangular.json", tmp_path / "copy.json")
    a = {"grid": [{"model": "triangular.json", "family": "triangular", "seed": 3, "steps": 500,
                   "superposition": "rule-of-thumb", "epsilon": 1, "discretisation": "model"}]}
    b = {"task": [{"epsilon": 1.0, "steps": 500, "modes": "2.5,8", "supports": "1,4:7,9",
                   "superposition": "rule-of-thumb", "family": "triangular",
                   "discretisation": "paper", "seed": 3, "model": str(tmp_path / "copy.json")}]}
    assert _keys(a, models) == _keys(b, models)


@pytest.mark.parametrize("change", [
    {"seed": 2}, {"steps": 1001}, {"burn_in": 5}, {"family": "wigner"}, {"epsilon": 0.3},
    {"omega2": 0.06}, {"lam": 0.2}, {"c": 1.1}, {"d": 0.8}, {"v0": 3.0}, {"v1": 3.0},
    {"random_init": True}, {"threshold": "otsu"}, {"threshold": 4.0}, {"windows": 3},
    {"discretisation": "consistent"}, {"superposition": "rule-of-thumb"}, {"weight": 0.9},
    {"superposition": "model"},
])
def test_every_input_changes_the_key(models, change):
    assert _keys(_doc(**change), models) != _keys(_doc(), models)


def test_the_model_content_not_its_name_is_in_the_key(models, tmp_path):
    m = make_model("uniform")
    (tmp_path / "model.json").write_text(json.dumps(m))
    same = _keys(_doc(), tmp_path)
    m["params"]["lam"] = 0.11
    (tmp_path / "model.json").write_text(json.dumps(m))
    assert same == _keys(_doc(), models)
    assert _keys(_doc(), tmp_path) != same


def test_grid_expands_to_the_product_and_merges_duplicates(models):
    doc = {"defaults": {"model": "model.json", "steps": 200},
           "grid": [{"family": ["uniform", "wigner", "triangular"],
                     "superposition": ["moment-matched", "rule-of-thumb"],
                     "seed": {"start": 10, "count": 4}},
                    # supports apply to the rule of thumb only: the moment-matched half of this
                    # grid repeats one task per seed
                    {"family": "uniform", "superposition": ["moment-matched", "rule-of-thumb"],
                     "supports": ["1,4:7,9", "0,4:6,9"], "seed": 99},
                    {"family": "uniform", "epsilon": {"start": 0.1, "stop": 0.5, "num": 5},
                     "seed": 0}],
           "task": [{"family": "wigner", "seed": 10}]}  # = a grid task
    sweep = sw.parse_spec(doc, models)
    assert len(sweep.tasks) == 24 + 3 + 5
    assert sweep.duplicates == 1 + 1
    assert sorted({t.seed for t in sweep.tasks if t.superposition == "rule-of-thumb"}) == \
        [10, 11, 12, 13, 99]
    eps = sorted(dict(t.overrides)["epsilon"] for t in sweep.tasks if t.overrides)
    assert eps == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5], abs=1e-15)
    tri = [t for t in sweep.tasks if t.family == "triangular" and t.superposition == "rule-of-thumb"]
    assert {t.modes for t in tri} == {(2.5, 8.0)}  # Example 1's modes by default


BAD_SPECS = {
    "not toml": "[[grid]\nmodel = 1",
    "unknown table": "[run]\nsteps = 1",
    "unknown key": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\nfamily = "uniform"\nfamly = 2',
    "nothing to run": '[defaults]\nsteps = 100',
    "no seed": '[[grid]]\nmodel = "model.json"\nsteps = 100\nfamily = "uniform"',
    "no model file": '[[grid]]\nmodel = "nope.json"\nseed = 1\nsteps = 100\nfamily = "uniform"',
    "bad family": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\nfamily = ["uniform", "gauss"]',
    "empty list": '[[grid]]\nmodel = "model.json"\nseed = []\nsteps = 100\nfamily = "uniform"',
    "negative seed": '[[grid]]\nmodel = "model.json"\nseed = -1\nsteps = 100\nfamily = "uniform"',
    "too few steps": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 5\nfamily = "uniform"',
    "list in a task": '[[task]]\nmodel = "model.json"\nseed = [1, 2]\nsteps = 100\nfamily = "uniform"',
    "bad supports": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\nfamily = "uniform"\n'
                    'superposition = "rule-of-thumb"\nsupports = "4,1:7,9"',
    "mode outside support": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\n'
                            'family = "triangular"\nsuperposition = "rule-of-thumb"\nmodes = "1,2"',
    "v0 and random init": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\n'
                          'family = "uniform"\nv0 = 1.0\nrandom_init = true',
    "bad threshold": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 100\nfamily = "uniform"\n'
                     'threshold = "median"',
    "windows > steps": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = 20\nfamily = "uniform"\n'
                       'windows = 30',
    "string steps": '[[grid]]\nmodel = "model.json"\nseed = 1\nsteps = "100"\nfamily = "uniform"',
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_a_bad_spec_is_one_line_exit_2_and_nothing_written(models, tmp_path, capsys, name):
    shutil.copy(models / "model.json", tmp_path / "model.json")
    spec = _spec(tmp_path, BAD_SPECS[name])
    for out in ("r.csv", "r.parquet"):
        assert main(["sweep", str(spec), "-o", str(tmp_path / out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("symfall: error: ") and err.count("\n") == 1, err
        assert not (tmp_path / out).exists()


def test_a_bad_results_name_is_refused(models, tmp_path, capsys):
    spec = _spec(models, '[[task]]\nmodel = "model.json"\nseed = 1\nsteps = 100\nfamily = "uniform"',
                 "ok.toml")
    assert main(["sweep", str(spec), "-o", str(tmp_path / "r.txt")]) == 2
    assert "use a .parquet or .csv" in capsys.readouterr().err
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    assert main(["sweep", str(spec), "-o", str(tmp_path / "junk.csv")]) == 2
    assert "not a symfall sweep results file" in capsys.readouterr().err
    assert (tmp_path / "junk.csv").read_text() == "a,b\n1,2\n"


def test_without_dask_the_command_says_how_to_install_it(models, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    monkeypatch.setitem(sys.modules, "dask", None)
    spec = _spec(tmp_path, '[[task]]\nmodel = "x.json"\nseed = 1\nsteps = 100\nfamily = "uniform"')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "pip install 'symfall[distributed]'" in err and "pip install '.[distributed]'" in err
    assert not (tmp_path / "r.csv").exists()


def test_the_example_spec_is_valid(models, tmp_path):
    shutil.copy(DOCS / "sweep-example.toml", tmp_path / "sweep-example.toml")
    shutil.copy(models / "model.json", tmp_path / "model.json")
    sweep = sw.load_spec(tmp_path / "sweep-example.toml")
    assert len(sweep.tasks) == 60 + 5 + 3 and sweep.duplicates == 0


# ---- one task -------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(steps=st.integers(1, 300), chunk=st.integers(1, 64), burn_in=st.integers(0, 20),
       random_init=st.booleans(), seed=st.integers(0, 2**63))
def test_chunked_simulation_is_simulate_bit_for_bit(steps, chunk, burn_in, random_init, seed):
    model = make_model("triangular")
    setup = setup_from_model(model)
    v0, v1 = (None, None) if random_init else (1.5, 7.0)
    expected = simulate(model, steps=steps, seed=seed, burn_in=burn_in, v0=v0, v1=v1,
                        random_init=random_init)
    blocks = list(sw.simulate_chunks(setup, steps, seed, 1.5, 7.0, burn_in, random_init, chunk))
    assert all(b.size <= max(chunk, 2) for b in blocks)
    np.testing.assert_array_equal(np.concatenate(blocks), expected)


@pytest.mark.parametrize("chunk", [1 << 20, 997])  # the trajectory in memory; spilled to disk
def test_a_task_row_is_simulate_then_pattern_statistics(models, chunk):
    doc = {"task": [{"model": "triangular.json", "superposition": "model", "seed": 5,
                     "steps": 5000, "burn_in": 50, "windows": 4}]}
    (task,) = sw.parse_spec(doc, models).tasks
    row = sw.run_task(task, chunk=chunk)
    assert row["status"] == "ok", row["error"]
    model = make_model("triangular")
    v = simulate(model, steps=5000, seed=5, burn_in=50)
    stats = pattern_statistics(v, threshold=model["parts"]["threshold"], windows=4,
                               chunk=min(chunk, STATS_CHUNK),
                               target=superposition_from_dict(model["mixture"])).to_dict()
    for name in ("mean", "variance", "share_above", "excursions", "w1", "threshold",
                 "excursion_rate_per_1000_steps", "excursion_mean_duration_steps"):
        assert row[name] == stats[name], name
    assert [row[f"acf_{k}"] for k in range(1, 11)] == stats["acf"][1:]
    assert row["window_spread_mean"] == stats["window_spread"]["mean"]
    assert row["epsilon"] == model["mixture"]["epsilon"]["selected"]
    assert row["v0"] == row["v1"] == model["mixture"]["mean"]
    assert set(row) == set(COLUMN_NAMES)


def test_an_epsilon_override_replaces_the_solved_epsilon(models):
    doc = _doc(epsilon=0.3, steps=2000)
    (task,) = sw.parse_spec(doc, models).tasks
    row = sw.run_task(task)
    assert row["status"] == "ok", row["error"]
    assert row["epsilon"] == 0.3 and row["epsilon_source"] == "override"
    assert row["overrides"] == "epsilon"
    solved = sw.run_task(sw.parse_spec(_doc(steps=2000), models).tasks[0])
    assert solved["epsilon_source"] == "solved" and solved["epsilon"] != 0.3


@pytest.mark.parametrize("change, words", [
    ({"omega2": 3.0}, "no admissible ε"),
    ({"c": -5.0}, "k²"),
    ({"epsilon": 0.3, "omega2": 3.0}, "not stationary"),
])
def test_a_failing_task_is_a_row_with_its_error(models, change, words):
    (task,) = sw.parse_spec(_doc(**change), models).tasks
    row = sw.run_task(task)
    assert row["status"] == "failed" and words in row["error"]
    assert row["key"] == task.key and row["mean"] is None and row["seed"] == 1


# ---- the results stores ----------------------------------------------------------------------
def _rows(n: int, status: str = "ok") -> list[dict]:
    rows = []
    for i in range(n):
        r = {name: None for name in COLUMN_NAMES}
        r.update(key=f"k{i}", status=status, error=None if status == "ok" else "boom, \"quoted\"",
                 mean=1 / 3 + i, seed=i, random_init=bool(i % 2), model="m.json",
                 finished_at=f"2026-01-01T00:00:{i:02d}")
        rows.append(r)
    return rows


@pytest.mark.parametrize("name", ["r.csv", "r.parquet"])
def test_stores_round_trip_append_dedupe_and_compact(tmp_path, name):
    store = sw.open_store(tmp_path / name)
    assert store.rows() == [] and not (tmp_path / name).exists()
    store.append(_rows(3, "failed"))
    store.append(_rows(2))  # k0, k1 succeed on a rerun
    raw = store.read_raw()
    assert len(raw) == 5
    rows = sw.open_store(tmp_path / name).rows()
    assert [(r["key"], r["status"]) for r in rows] == [("k0", "ok"), ("k1", "ok"),
                                                       ("k2", "failed")]
    assert rows[1] == _rows(2)[1]  # every value back as written (floats exactly, None, bool)
    assert rows[2]["error"] == 'boom, "quoted"'
    store.compact(rows)
    assert store.read_raw() == rows


def test_a_partial_csv_line_is_ignored_and_cut_before_appending(tmp_path):
    store = sw.open_store(tmp_path / "r.csv")
    store.append(_rows(2))
    with open(tmp_path / "r.csv", "ab") as fh:
        fh.write(b"k9,ok,,m.j")  # a crash in the middle of a write
    assert [r["key"] for r in store.rows()] == ["k0", "k1"]
    store.append(_rows(3)[2:])
    assert [r["key"] for r in store.read_raw()] == ["k0", "k1", "k2"]


def test_dedupe_keeps_an_ok_row_over_later_failures():
    ok, = _rows(1)
    late = dict(_rows(1, "failed")[0], finished_at="2027-01-01")
    assert dedupe([ok, late]) == [ok]
    assert dedupe([late, ok]) == [ok]
    early = dict(late, finished_at="2025-01-01", error="early")
    assert dedupe([late, early]) == [late]


# ---- the Dask driver ------------------------------------------------------------------------
SMALL = """\
[defaults]
model = "{model}"
steps = 20000
[[grid]]
family = "uniform"
seed = {{ start = 0, count = {count} }}
"""


def test_a_sweep_resumes_without_redoing_finished_tasks(client, models, tmp_path):
    out = tmp_path / "r.csv"
    spec4 = _spec(tmp_path, SMALL.format(model=models / "model.json", count=4), "a.toml")
    first = sw.run_sweep(spec4, out, client=client, progress=False)
    assert (first.total, first.ran, first.skipped, first.failed) == (4, 4, 0, 0)
    before = out.read_bytes()
    again = sw.run_sweep(spec4, out, client=client, progress=False)
    assert (again.ran, again.skipped) == (0, 4) and out.read_bytes() == before
    spec6 = _spec(tmp_path, SMALL.format(model=models / "model.json", count=6), "b.toml")
    more = sw.run_sweep(spec6, out, client=client, progress=False)
    assert (more.ran, more.skipped) == (2, 4)
    rows = sw.read_results(out)
    assert len(rows) == len(sw.open_store(out).read_raw()) == 6
    for task in sw.load_spec(spec6).tasks[::5]:  # the same numbers as one task run here
        here = sw.run_task(task)
        stored = next(r for r in rows if r["key"] == task.key)
        # the trajectory is bit for bit the same; statistics that use np.dot (BLAS) may differ
        # in the last bits, as the workers run BLAS single-threaded (OMP_NUM_THREADS=1)
        assert {k: pytest.approx(v, rel=1e-12, abs=1e-300) if isinstance(v, float) else v
                for k, v in here.items() if k not in VOLATILE} == \
            {k: v for k, v in stored.items() if k not in VOLATILE}


def test_failed_tasks_are_recorded_and_run_again(client, models, tmp_path):
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=3)
                 + '[[task]]\nfamily = "uniform"\nseed = 0\nomega2 = 3.0\n')
    out = tmp_path / "r.parquet"
    res = sw.run_sweep(spec, out, client=client, progress=False)
    assert (res.total, res.ran, res.failed) == (4, 4, 1)
    (bad,) = [r for r in sw.read_results(out) if r["status"] != "ok"]
    assert "no admissible ε" in bad["error"] and bad["omega2"] == 3.0
    again = sw.run_sweep(spec, out, client=client, progress=False)
    assert (again.ran, again.skipped, again.failed) == (1, 3, 1)
    assert len(sw.open_store(out).read_raw()) == 4  # compacted: one row per task


def test_each_worker_loads_the_kernel_once(client, models, tmp_path):
    _register(client)
    assert set(client.run(kernel_loads).values()) == {1}  # the plugin, before any task
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=8))
    res = sw.run_sweep(spec, tmp_path / "r.csv", client=client, progress=False)
    assert res.failed == 0
    workers = {r["worker"] for r in res.rows.values()}
    assert workers <= set(client.run(os.getpid))
    assert set(client.run(kernel_loads).values()) == {1}  # not once per task


def test_an_ensemble_has_the_mixture_mean_and_the_matched_variance(client, models, tmp_path):
    # ε solves (epsilonequation) so that the stationary variance is σ_η², the mixture's
    # variance; the mean is v̄.  The seeds give independent estimates: their spread gives the
    # tolerance (4 standard errors), plus the bias of a variance estimated from N correlated
    # samples, at most σ² τ / N with τ = (1 + ρ)/(1 − ρ) ≥ 1 + 2 Σ|acf| for spectral radius ρ.
    n_seeds, steps = 12, 100_000
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=n_seeds)
                 .replace("steps = 20000", f"steps = {steps}\nburn_in = 2000"))
    res = sw.run_sweep(spec, tmp_path / "r.csv", client=client, progress=False)
    rows = list(res.rows.values())
    assert len(rows) == n_seeds and res.failed == 0
    mean = np.array([r["mean"] for r in rows])
    var = np.array([r["variance"] for r in rows])
    vbar, sigma2, rho = rows[0]["vbar"], rows[0]["sigma2"], rows[0]["spectral_radius"]
    assert abs(mean.mean() - vbar) <= 4 * mean.std(ddof=1) / math.sqrt(n_seeds)
    bias = sigma2 * (1 + rho) / (1 - rho) / steps
    assert abs(var.mean() - sigma2) <= 4 * var.std(ddof=1) / math.sqrt(n_seeds) + bias


def test_a_killed_worker_loses_and_duplicates_nothing(models, tmp_path):
    import distributed
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=14)
                 .replace("steps = 20000", "steps = 2000000"))
    out = tmp_path / "r.parquet"
    killed: dict = {}
    seen = []

    def kill_a_busy_worker(row, client):
        seen.append(row["key"])
        if killed or len(seen) < 3:
            return
        pids = client.run(os.getpid)
        busy = {w: keys for w, keys in client.processing().items() if keys}
        worker = sorted(busy)[0]
        killed.update(pid=pids[worker], keys=list(busy[worker]))
        os.kill(pids[worker], signal.SIGKILL)

    cluster = sw.local_cluster(2)
    try:
        with distributed.Client(cluster) as c:
            res = sw.run_sweep(spec, out, client=c, progress=False, flush_seconds=0.0,
                               batch=2, on_row=kill_a_busy_worker)
            after = set(c.run(os.getpid).values())
    finally:
        cluster.close()
    assert killed and killed["pid"] not in after  # a worker died with a task on it
    raw = sw.open_store(out).read_raw()
    keys = [r["key"] for r in raw]
    tasks = sw.load_spec(spec).tasks
    assert sorted(keys) == sorted(t.key for t in tasks)  # every task once, none twice
    assert all(r["status"] == "ok" for r in raw) and res.failed == 0


def test_the_command_on_a_local_cluster(models, tmp_path, capsys):
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=3)
                 + '[[task]]\nfamily = "uniform"\nseed = 0\nc = -5.0\n')
    out = tmp_path / "r.csv"
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "4/4 done" in err and "1 failed" in err and "tasks/s" in err
    assert "configuration" in err and "total" in err
    assert err.rstrip().splitlines()[-1].startswith("symfall: 1 of 4 tasks failed")
    assert main(["sweep", str(spec), "-o", str(out), "--dry-run"]) == 0
    assert "4 tasks: 3 done" in capsys.readouterr().out


def test_the_command_on_an_existing_scheduler(client, models, tmp_path, capsys):
    spec = _spec(tmp_path, SMALL.format(model=models / "model.json", count=2))
    out = tmp_path / "r.parquet"
    address = client.scheduler.address
    assert main(["sweep", str(spec), "-o", str(out), "--scheduler", address,
                 "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
    assert len(sw.read_results(out)) == 2
    assert main(["sweep", str(spec), "-o", str(out), "--scheduler", address,
                 "--workers", "2"]) == 2


def test_bundles_hold_about_four_million_steps_and_keep_the_workers_balanced(models):
    def tasks(n, steps):
        doc = {"grid": [{"model": "model.json", "family": "uniform", "steps": steps,
                         "seed": {"start": 0, "count": n}}]}
        return sw.parse_spec(doc, models).tasks

    assert sw.bundle_size(tasks(200, 10**6), nthreads=2) == 4
    assert sw.bundle_size(tasks(200, 10**6), nthreads=16) == 1  # 8 bundles per thread at least
    assert sw.bundle_size(tasks(400, 10**4), nthreads=2) == 25
    assert sw.bundle_size(tasks(20, 10**5), nthreads=2) == 1
    assert sw.bundle_size(tasks(20, 10**5), nthreads=2, batch=7) == 7
    rows = sw.run_tasks(tasks(3, 100))
    assert [r["seed"] for r in rows] == [0, 1, 2] and {r["status"] for r in rows} == {"ok"}


# ---- a model of the recursion's likelihood (the default fit) --------------------------------
@pytest.fixture(scope="module")
def likelihood_models(tmp_path_factory):
    """A directory with a likelihood model (the default fit of a series of the recursion) and
    its uniform mixture matched (``symfall match``)."""
    from _recursions import _generating_model

    d = tmp_path_factory.mktemp("likelihood")
    (d / "lik.json").write_text(json.dumps(_generating_model("iid").to_dict()))
    return d


def test_a_likelihood_models_task_holds_its_epsilon_and_simulates_as_simulate(likelihood_models):
    """The sweep simulates the model symfall fits by default: ε the likelihood's (held), k² its
    variance identity's, the row the same numbers as ``symfall.simulate`` of that model; an
    override of ω² keeps ε and takes k² from the identity at the new ω²; c and d, which the
    recursion does not identify, are refused as overrides in the task's row."""
    from symfall.model import load_model

    model = load_model(likelihood_models / "lik.json")
    doc = {"task": [{"model": "lik.json", "superposition": "model", "seed": 3, "steps": 4000}]}
    (task,) = sw.parse_spec(doc, likelihood_models).tasks
    row = sw.run_task(task)
    assert row["status"] == "ok", row["error"]
    assert row["epsilon"] == model.params["epsilon"] and row["epsilon_source"] == "likelihood"
    assert row["k2"] == pytest.approx(model.mixture["k2"], rel=1e-9)
    v = simulate(model, steps=4000, seed=3)
    assert row["mean"] == pytest.approx(float(np.mean(v)), rel=1e-12)
    moved = sw.run_task(sw.parse_spec({"task": [{**doc["task"][0], "omega2": 0.02}]},
                                      likelihood_models).tasks[0])
    assert moved["status"] == "ok" and moved["epsilon"] == model.params["epsilon"]
    assert moved["k2"] != pytest.approx(row["k2"], rel=1e-3)
    bad = sw.run_task(sw.parse_spec({"task": [{**doc["task"][0], "c": 1.0}]},
                                    likelihood_models).tasks[0])
    assert bad["status"] == "failed" and "does not identify c and d" in bad["error"]
