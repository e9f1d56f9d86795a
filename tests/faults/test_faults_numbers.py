"""Fault tests: numbers that under- or overflow, long CSV lines, and
tampered model files are refused at the door with one line, exit status 2, nothing written.

Each test runs ``python -m symfall`` as a user would and checks the exit status, that stderr is
the one ``symfall: error:`` line (no traceback), and that every file that existed before is
byte-identical afterwards.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _sim_models import make_model

from symfall.model import load_model
from symfall.model.rules import NUMBER_RULES, POSITIVE, check_numbers
from symfall.errors import SymfallError


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def _symfall(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "symfall", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _refused(tmp_path: Path, *args, words=()) -> str:
    before = _snapshot(tmp_path)
    proc = _symfall(*args)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert _snapshot(tmp_path) == before
    return lines[0]


def _refused_here(tmp_path: Path, capsys, *args, words=()) -> str:
    """As :func:`_refused`, through ``symfall.cli.main`` in this process (faster)."""
    from symfall.cli import main

    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main([str(a) for a in args]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("symfall: error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert _snapshot(tmp_path) == before
    return lines[0]


def _series(path: Path, t, v) -> Path:
    path.write_text("t,v\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, v)))
    return path


@pytest.fixture(scope="module")
def velocity() -> np.ndarray:
    rng = np.random.default_rng(22)
    return 3 + np.sin(np.arange(3000) / 5) + 0.1 * rng.standard_normal(3000)


# --------------------------------------------------------------------------------------------
# 5. The fit's conversions per second, and the CSV field limit
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("t_of, words", [
    (lambda n: np.arange(n) * 1e-300, ["1e-300 s", "too small", "underflows"]),
    (lambda n: np.arange(n) * 1e-160, ["too small"]),  # was "cannot write: Out of range float"
    (lambda n: np.arange(n) * (1e308 / n), ["too large", "overflows"]),
    (lambda n: np.r_[-1.7e308, 1.7e308 - np.arange(n - 1)[::-1] * 1e294],
     ["too large for a float", "data row 2"]),
])
def test_fit_on_a_time_step_that_under_or_overflows(tmp_path, velocity, t_of, words):
    """The issue's ZeroDivisionError at ω²/dt² (dt = 1e-300) and OverflowError (times up to
    1e308); both the fit and the report refuse at the series' door."""
    data = _series(tmp_path / "d.csv", t_of(velocity.size), velocity)
    _refused(tmp_path, "fit", data, "-o", tmp_path / "m.json", words=words)
    _refused(tmp_path, "report", "--data", data, "-o", tmp_path / "rep", "--quiet",
             words=words[:1])


def test_the_api_refuses_the_same_time_steps(velocity):
    import symfall

    for dt in (1e-300, 1e300):
        with pytest.raises(SymfallError, match="time step"):
            symfall.fit(velocity, dt=dt)


def test_a_per_second_rate_that_is_not_finite_is_one_line():
    from symfall.series.resampling import per_second

    assert per_second(0.5, 0.02, 2, "omega2") == pytest.approx(1250.0)
    assert per_second(None, 0.02, 1, "lambda") is None
    with pytest.raises(SymfallError, match="omega2 = 1e\\+300 per step is not a finite number"):
        per_second(1e300, 1e-10, 2, "omega2")


@pytest.mark.parametrize("tail, words", [
    ("10," + "1" * 200_000 + "\n", ["NaN or infinite", "data row 501"]),
    ("10," + "x" * 200_000 + "\n", ["not numeric"]),
])
def test_a_line_longer_than_the_csv_field_limit(tmp_path, tail, words):
    """The issue's ``_csv.Error: field larger than field limit (131072)``."""
    data = tmp_path / "long.csv"
    data.write_text("t,v\n" + "".join(f"{i * 0.02:.2f},{3 + (i % 7) / 3:.6f}\n"
                                      for i in range(500)) + tail)
    _refused(tmp_path, "fit", data, "-o", tmp_path / "m.json", words=words)
    _refused(tmp_path, "patterns", data)


def test_a_long_header_field_is_read(tmp_path):
    data = tmp_path / "wide.csv"
    data.write_text("t,v," + "y" * 200_000 + "\n" + "".join(
        f"{i * 0.02:.2f},{3 + (i % 7) / 3 + 0.01 * math.sin(i):.6f},1\n" for i in range(500)))
    proc = _symfall("fit", data, "-o", tmp_path / "m.json", "--time-col", "t",
                    "--velocity-col", "v", "-q")
    assert proc.returncode in (0, 3) and "Traceback" not in proc.stderr, proc.stderr


def test_a_results_csv_with_a_field_past_the_limit_is_refused_by_line(tmp_path, model_file):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{model_file.name}"\nsteps = 1000\n'
                    '[[grid]]\nfamily = "uniform"\nseed = 0\n')
    from symfall.sweep.rows import COLUMN_NAMES

    results = tmp_path / "r.csv"
    results.write_text(",".join(COLUMN_NAMES) + "\n" + "x" * 200_000 + "\n")
    _refused(tmp_path, "sweep", spec, "-o", results, words=["r.csv line 2"])


# --------------------------------------------------------------------------------------------
# 6. Model files: parts and every other number the loader reads
# --------------------------------------------------------------------------------------------
def _tampered(tmp_path: Path, section: str, key: str, value) -> Path:
    obj = make_model("uniform")
    obj[section][key] = value
    path = tmp_path / "m.json"
    path.write_text(json.dumps(obj))  # (json writes NaN and Infinity as Python reads them)
    return path


@pytest.mark.parametrize("section, key, value, words", [
    ("parts", "var1", 1e300, ["parts.var1", "1e+300"]),  # was a mixture on ±1.7e150, exit 0
    ("parts", "var2", 0.0, ["parts.var2", "positive"]),
    ("parts", "m2", -7.0, ["parts.threshold", "between the part means"]),
    ("parts", "weight", -0.2, ["parts.weight", "(0, 1)"]),
    ("parts", "weight", 1.0, ["parts.weight", "(0, 1)"]),
    ("parts", "m1", math.nan, ["parts.m1", "not a finite number"]),
    ("parts", "threshold", "4.5", ["parts.threshold", "not a finite number"]),
    ("parts", "threshold", math.inf, ["parts.threshold", "not a finite number"]),
    ("parts", "threshold", 1.0, ["parts.threshold", "between the part means"]),
    ("parts", "m1", -50.0, ["parts.m1", "outside its part's range"]),
    ("parts", "range2", [9.0, 5.0], ["parts.range2", "min <= max"]),
    ("fit", "alpha_max", math.inf, ["fit.alpha_max"]),
    ("fit", "alpha", -1.0, ["fit.alpha", ">= 0"]),
    ("params", "lam_per_s", math.inf, ["params.lam_per_s"]),
    ("params", "omega2_per_s2", math.nan, ["params.omega2_per_s2"]),
    ("data", "dt", 0.0, ["data.dt", "positive"]),
    ("data", "n", 10 ** 400, ["data.n"]),
    ("diagnostics", "mean_ddv", math.inf, ["diagnostics.mean_ddv"]),
    ("data", "smooth", -1.0, ["data.smooth", "[window, order]"]),  # found by the soak
])
@pytest.mark.parametrize("command", ["show", "simulate", "match", "codegen"])
def test_a_tampered_model_number_is_refused_by_every_command(tmp_path, capsys, section, key,
                                                             value, words, command):
    """The issue's cases: parts.var1 = 1e300, a negative m2 or weight, a NaN m1, a string
    threshold passed; an infinite threshold, alpha_max or lam_per_s failed only at the write,
    as "cannot write model.json: Out of range float values"."""
    path = _tampered(tmp_path, section, key, value)
    args = {"show": ["show", path], "simulate": ["simulate", path, "--steps", "10"],
            "match": ["match", "--model", path, "--family", "uniform"],
            "codegen": ["codegen", path, "-o", tmp_path / "c"]}[command]
    line = _refused_here(tmp_path, capsys, *args, words=[str(path), *words])
    assert "cannot write" not in line
    assert not (tmp_path / "c").exists()


def test_show_on_a_diagnostics_figure_that_is_not_what_symfall_writes(tmp_path, capsys):
    """A key the loader leaves to its reader (found by the soak: a traceback from show)."""
    obj = make_model("uniform")
    obj["diagnostics"]["tests"] = [1, 2]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(obj))
    _refused_here(tmp_path, capsys, "show", path, words=[str(path), "cannot be shown"])


@pytest.mark.parametrize("extra, words", [
    (["--steps", "1" + "0" * 30], ["--steps", "1e+10 steps"]),
    (["--steps", "100", "--burn-in", "1" + "0" * 30], ["--burn-in"]),
    (["--steps", "100000", "--trajectories", "1000000"], ["--trajectories"]),
])
def test_simulate_stats_only_has_the_caps_of_simulate(tmp_path, capsys, model_file, extra,
                                                      words):
    """Found by the soak: --steps 1e30 --stats-only ended in a numpy traceback, and a burn-in
    of 1e30 would have run for ever."""
    _refused_here(tmp_path, capsys, "simulate", model_file, "--stats-only", "--seed", "1",
                  *extra, "-o", tmp_path / "s.json", words=words)


def test_the_statistics_api_refuses_a_count_past_the_loop(model_file):
    import symfall

    with pytest.raises(SymfallError, match="2\\^53"):
        symfall.simulate(json.loads(model_file.read_text()), steps=10 ** 30, seed=1, stats=True)


def test_an_untouched_model_file_passes_every_rule(tmp_path):
    obj = make_model("uniform")
    path = tmp_path / "m.json"
    path.write_text(json.dumps(obj))
    assert load_model(path).parts["weight"] == obj["parts"]["weight"]


def test_a_new_key_is_one_line_of_the_rule_table():
    """How another engineer adds ``tracking_noise`` or ``intervals``: one entry each."""
    rules = dict(NUMBER_RULES, **{"tracking_noise.sigma": POSITIVE})
    obj = make_model("uniform")
    check_numbers(obj, "m.json", rules)  # absent: no rule applies
    obj["tracking_noise"] = {"sigma": -1.0}
    with pytest.raises(SymfallError, match="'tracking_noise.sigma' is -1.0, not a positive"):
        check_numbers(obj, "m.json", rules)
    obj = make_model("uniform")
    obj["params"]["betas"] = {"beta9": 1.0, "beta6": "x"}  # a "*" rule reaches every key
    with pytest.raises(SymfallError, match="params.betas.beta6"):
        check_numbers(obj, "m.json")


def test_fit_refuses_a_split_that_leaves_a_single_valued_part(tmp_path):
    """A part of one value has no variance: refused at the door, not as a model file symfall
    itself could not write back."""
    v = np.where(np.arange(2000) % 10 == 0, 9.0, 3 + 0.01 * np.sin(np.arange(2000)))
    data = _series(tmp_path / "two.csv", np.arange(2000) * 0.02, v)
    _refused(tmp_path, "fit", data, "-o", tmp_path / "m.json", words=["one value"])
