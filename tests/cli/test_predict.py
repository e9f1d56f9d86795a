"""``symfall predict MODEL DATA --steps H``: the fitted model's forecast on the command line,
its table, its outputs, and each bad input as one line with exit status 2, nothing written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import symfall
from symfall.cli import main

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "fit.json"
DATA = ROOT / "symfall" / "data" / "benchmark.csv"


def _one_error_line(capsys, words: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("symfall: error:") and words in err[0], err[0]


def test_the_shipped_model_predicts_the_shipped_data(tmp_path, capsys):
    """The table has the 1-step and 10-step RMSE of the filter, the mean and the last value
    (the filter's below both at each horizon); -o .npy is (n, H), the API's forecasts, and
    .csv has one row a sample with the time, the velocity and h1 … hH."""
    out = tmp_path / "f.npy"
    assert main(["predict", str(MODEL), str(DATA), "--steps", "10", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    rows = {line[:26].strip(): [float(x) for x in line[26:].split()]
            for line in text.splitlines()[2:5]}
    assert set(rows) == {"symfall (Kalman filter)", "mean (model's vbar)", "last value"}
    for h in (0, 1):
        assert rows["symfall (Kalman filter)"][h] < min(rows["mean (model's vbar)"][h],
                                                        rows["last value"][h])
    pred = np.load(out)
    series = symfall.read_series(DATA)
    assert pred.shape == (series.n, 10)
    np.testing.assert_allclose(pred, symfall.forecast(symfall.load_model(MODEL), series, 10),
                               rtol=0, atol=1e-12)
    csv = tmp_path / "f.csv"
    assert main(["predict", str(MODEL), str(DATA), "--steps", "2", "-o", str(csv), "-q"]) == 0
    assert capsys.readouterr().out == ""
    lines = csv.read_text().splitlines()
    assert lines[0] == "t,v,h1,h2" and len(lines) == series.n + 1
    np.testing.assert_allclose([float(x) for x in lines[1].split(",")[2:]], pred[0, :2])


def test_the_noise_level_can_be_given_and_ignoring_it_forecasts_worse(capsys):
    """--tracking-noise: the model's own level given as a number is the default's table to
    rounding; none (the filter taking the noisy velocity for the motion) is worse at 1 step
    (measured 0.213 against 0.163 cm/s)."""
    def first_row(*extra):
        assert main(["predict", str(MODEL), str(DATA), "--steps", "2", *extra]) == 0
        row = capsys.readouterr().out.splitlines()[2]
        return [float(x) for x in row[26:].split()]

    sigma = json.loads(MODEL.read_text())["estimators"]["likelihood"]["values"]["noise_sigma"]
    default = first_row()
    assert first_row("--tracking-noise", f"{sigma!r}cm/s") == pytest.approx(default, rel=1e-9)
    assert first_row("--tracking-noise", "none")[0] > 1.2 * default[0]


def _positions_model(tmp_path) -> Path:
    """models/fit.json as if fitted on positions (its reading and its measurement)."""
    d = json.loads(MODEL.read_text())
    d["data"]["input"]["position_column"] = "y"
    d["estimators"]["likelihood"]["measurement"] = "position"
    p = tmp_path / "positions.json"
    p.write_text(json.dumps(d))
    return p


def _no_likelihood_model(tmp_path) -> Path:
    d = json.loads(MODEL.read_text())
    del d["estimators"]["likelihood"]
    p = tmp_path / "paper.json"
    p.write_text(json.dumps(d))
    return p


@pytest.mark.parametrize("case, words", [
    (["{model}", "{d}/missing.csv"], "no such file"),
    (["{d}/missing.json", "{data}"], "no such model file"),
    (["{model}", "{data}", "--bogus"], "unrecognized arguments"),
    (["{model}", "{data}", "--steps", "0"], "--steps must be >= 1"),
    (["{model}", "{data}", "--steps", "x"], "invalid int value"),
    (["{model}", "{data}", "-o", "{d}/out.txt"], "cannot tell the format"),
    (["{model}", "{data}", "-o", "{d}/nodir/out.npy"], "does not exist"),
    (["{model}", "{data}", "-o", "{data}"], "this command's input"),
    (["{model_csv}", "{data}", "-o", "{model_csv}"], "this command's input"),
    (["{paper}", "{data}"], "no likelihood fit"),
    (["{positions}", "{data}"], "fitted on positions, the data are velocities"),
    (["{model}", "{fast}"], "time step 0.01 s is not the model's 0.02 s"),
    (["{model}", "{data}", "--tracking-noise", "foo"], "--tracking-noise takes auto"),
    (["{model}", "{data}", "--tracking-noise", "0.3px"], "the noise is a velocity"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, case, words):
    work = tmp_path / "work"
    work.mkdir()
    data, model_csv = work / "data.csv", work / "model.csv"
    shutil.copy(DATA, data)
    shutil.copy(MODEL, model_csv)  # a model file named .csv: still an input, never replaced
    fast = work / "fast.csv"  # the benchmark's velocities at 100 frames/s
    v = symfall.read_series(DATA).v[:2000]
    fast.write_text("t,v\n" + "".join(f"{0.01 * i:.2f},{float(x)!r}\n" for i, x in enumerate(v)))
    names = {"model": MODEL, "data": data, "d": work, "model_csv": model_csv,
             "paper": _no_likelihood_model(tmp_path), "positions": _positions_model(tmp_path),
             "fast": fast}
    before = {p.name: p.read_bytes() for p in work.iterdir()}
    assert main(["predict", *(a.format(**names) for a in case)]) == 2
    _one_error_line(capsys, words)
    assert {p.name: p.read_bytes() for p in work.iterdir()} == before


def test_each_drop_is_forecast_from_its_own_start(tmp_path, capsys):
    """Two drops in one file (a group column, the velocity's unit unstated: the model's, with
    a warning): the CSV names each row's drop, and the second drop's forecasts are those of its
    samples alone (the filter restarted at its start)."""
    v = symfall.read_series(DATA).v[:1200]
    rows = [f"{0.02 * (i % 600):.2f},{'AB'[i // 600]},{float(x)!r}" for i, x in enumerate(v)]
    data = tmp_path / "drops.csv"
    data.write_text("t,drop,v\n" + "\n".join(rows) + "\n")
    out = tmp_path / "f.csv"
    assert main(["predict", str(MODEL), str(data), "--group", "drop", "--steps", "3", "-o",
                 str(out)]) == 0
    captured = capsys.readouterr()
    assert "1198 at 1, 1194 at 3" in captured.out  # 2 × (600 − h) origins with a target
    assert "velocity unit is not stated: taken as the model's cm/s" in captured.err
    lines = out.read_text().splitlines()
    assert lines[0] == "t,group,v,h1,h2,h3" and len(lines) == 1201
    assert lines[601].split(",")[:2] == ["0", "B"]
    second = np.array([[float(x) for x in line.split(",")[3:]] for line in lines[601:]])
    alone = symfall.forecast(symfall.load_model(MODEL), v[600:], 3)
    np.testing.assert_allclose(second, alone, rtol=1e-15, atol=0)
