"""Bad input of every kind: one line on stderr, exit status 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from symfall.cli import main

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "mm-uniform.json"


def _one_error_line(capsys, words: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("symfall: error:") and words in err[0], err[0]


@pytest.mark.parametrize("argv", [
    ["simulate", str(MODEL), "--steps", "5", "-o", "{d}/adir.npy"],
    ["simulate", str(MODEL), "--steps", "5", "-o", "{d}/adir.csv"],
    ["patterns", "-o", "{d}/adir.json"],
    ["data", "benchmark", "-o", "{d}/adir.csv"],
])
def test_an_output_path_that_is_a_directory_is_refused(tmp_path, capsys, argv):
    for name in ("adir.npy", "adir.csv", "adir.json"):
        (tmp_path / name).mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main([a.format(d=tmp_path) for a in argv]) == 2
    _one_error_line(capsys, "is a directory")
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_a_model_file_with_a_5000_digit_number_is_refused(tmp_path, capsys):
    text = MODEL.read_text().replace('"omega2": ', '"omega2": ' + "9" * 5000 + ", \"x\": ", 1)
    p = tmp_path / "m.json"
    p.write_text(text)
    assert main(["show", str(p)]) == 2
    _one_error_line(capsys, "not a symfall model file")


def test_a_deeply_nested_model_file_is_refused(tmp_path, capsys):
    p = tmp_path / "m.json"
    p.write_text("[" * 100_000)
    assert main(["simulate", str(p), "--steps", "3"]) == 2
    _one_error_line(capsys, "not a symfall model file")


def test_more_memory_than_the_machine_has_is_refused(capsys, tmp_path):
    assert main(["simulate", str(MODEL), "--steps", "3000000000", "--trajectories", "1000",
                 "-o", str(tmp_path / "big.npy")]) == 2
    _one_error_line(capsys, "GiB of memory")
    assert list(tmp_path.iterdir()) == []


def test_velocities_whose_products_overflow_are_refused(tmp_path, capsys):
    t = np.arange(500) * 0.01
    v = 1e300 * (1 + 0.3 * np.sin(7 * t))
    p = tmp_path / "huge.csv"
    np.savetxt(p, np.c_[t, v], delimiter=",", header="t,v", comments="")
    assert main(["fit", str(p), "-o", str(tmp_path / "m.json"), "-q"]) == 2
    _one_error_line(capsys, "overflow")
    assert not (tmp_path / "m.json").exists()


def test_a_trajectory_too_wide_for_double_moments_is_refused(tmp_path, capsys):
    p = tmp_path / "t.npy"
    np.save(p, np.random.default_rng(0).uniform(-1, 1, 200) * 1e200)
    assert main(["patterns", str(p)]) == 2
    _one_error_line(capsys, "too wide")


def test_show_json_never_prints_nan(tmp_path, capsys):
    d = json.loads(MODEL.read_text())
    d["diagnostics"]["nan_figure"] = float("nan")
    p = tmp_path / "m.json"
    p.write_text(json.dumps(d))
    status = main(["show", "--json", str(p)])
    out = capsys.readouterr()
    if status == 0:
        json.loads(out.out, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))
    else:
        assert status == 2 and out.err.startswith("symfall: error:")


@pytest.mark.parametrize("grid, extra, words", [
    ('seed = { start = 0, count = 100000000000 }', [], "more than a sweep may hold"),
    ('seed = 1\nsteps = 99999999999999999', [], "more than a task may simulate"),
    ('seed = 1', ["--scheduler", "garbage"], "cannot connect to the scheduler"),
])
def test_sweep_refuses_oversized_specs_and_bad_addresses(tmp_path, capsys, grid, extra, words):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{MODEL}"\nsteps = 1000\n[[grid]]\n'
                    f'family = "uniform"\n{grid}\n')
    argv = ["sweep", str(spec), "-o", str(tmp_path / "r.csv"), *extra]
    if not extra:
        argv.append("--dry-run")
    assert main(argv) == 2
    _one_error_line(capsys, words)
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize("line, words", [
    ("epsilon = -0.3", "epsilon"), ("omega2 = -1.0", "omega2"), ("v0 = 1e308", "v0"),
    ("weight = 1.5", "weight"),
])
def test_sweep_refuses_impossible_values_with_the_spec(tmp_path, capsys, line, words):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[defaults]\nmodel = "{MODEL}"\nsteps = 1000\nseed = 1\n[[grid]]\n'
                    f'family = "uniform"\n{line}\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "r.csv"), "--dry-run"]) == 2
    _one_error_line(capsys, words)


TRACKER = ROOT / "tests" / "series" / "data" / "tracker-frame-y.csv"
DROPS_MS = ROOT / "tests" / "series" / "data" / "drops-ms.csv"


@pytest.mark.parametrize("data, extra, words", [
    (TRACKER, ["--position-col", "y", "--fps", "50", "--scale", "0.0125furlong"], "unknown length unit"),
    (TRACKER, ["--position-col", "y", "--fps", "50", "--scale", "0.0125"], "give the unit"),
    (TRACKER, ["--position-col", "y", "--fps", "0", "--scale", "1mm"], "--fps"),
    (TRACKER, ["--position-col", "y", "--fps", "-50", "--scale", "1mm"], "--fps"),
    (TRACKER, ["--position-col", "z", "--fps", "50", "--scale", "1mm"], "no position column 'z'"),
    (TRACKER, ["--position-col", "y", "--scale", "1mm"], "counts frames"),
    (TRACKER, ["--position-col", "y", "--fps", "50"], "no length unit is stated"),
    (TRACKER, ["--position-col", "y", "--velocity-col", "y", "--fps", "50"], "not both"),
    (DROPS_MS, ["--trim", "20"], "not shorter than group '1'"),
    (DROPS_MS, ["--trim", "soon"], "--trim takes auto or a number"),
    (DROPS_MS, ["--fps", "50"], "--fps says it counts frames"),
    (TRACKER.with_name("trackpy.csv"), ["--fps", "50"], "as a position does"),
    (TRACKER.with_name("trackpy.csv"), ["--fps", "50", "--scale", "0.0125cm"], "never positions"),
    (TRACKER.with_name("tracker-t-y.csv"), ["--scale", "0.0125cm"], "never positions"),
    (TRACKER.with_name("tracker-t-y.csv"), ["--position-col", "y", "--scale", "0.0125cm",
                                            "--fps", "50"], "not a whole number of frames"),
])
def test_bad_input_options_are_one_error_line(tmp_path, capsys, data, extra, words):
    out = tmp_path / "m.json"
    assert main(["fit", str(data), "-o", str(out), *extra]) == 2
    _one_error_line(capsys, words)
    assert not out.exists()


def test_report_refuses_positions_taken_for_a_velocity_under_scale(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["report", "--data", str(TRACKER.with_name("tracker-t-y.csv")), "--scale",
                 "0.0125cm", "-o", str(out)]) == 2
    _one_error_line(capsys, "never positions")
    assert not (out / "report.md").exists()


def test_a_group_column_of_another_name_is_suggested(tmp_path, capsys):
    p = tmp_path / "sphere.csv"
    p.write_text(DROPS_MS.read_text().replace("time_ms,v_cm_s,drop", "time_ms,v_cm_s,sphere"))
    assert main(["fit", str(p), "-o", str(tmp_path / "m.json")]) == 2
    _one_error_line(capsys, "pass --group sphere")
