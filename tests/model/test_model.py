"""The model file symfall.model/1: round trip, extra keys, refusal of bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import lfilter

from symfall import load_model
from symfall.cli import main
from symfall.errors import SymfallError
from _fits import fit_series
from symfall.model import SCHEMA, Model, save_model
from symfall.series.arrays import series_from_arrays


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(0)
    v = 25.0 + lfilter([1.0], [1.0, -1.6, 0.8], rng.normal(size=2500))[500:]
    return fit_series(series_from_arrays(np.arange(v.size) * 0.01, v), alpha=0, terms="paper")


def test_the_fit_returns_what_the_file_stores(model, tmp_path):
    p = save_model(model, tmp_path / "m.json")
    on_disk = json.loads(p.read_text())
    assert on_disk == model.to_dict()
    again = load_model(p)
    assert again == model
    assert again.to_dict() == on_disk
    assert on_disk["schema"] == SCHEMA
    for key in ("data", "fit", "params", "parts", "diagnostics", "admissible", "reason",
                "discretisation", "symfall_version"):
        assert key in on_disk


def test_extra_keys_such_as_mixture_survive_a_load_and_save(model, tmp_path):
    mixture = {"family": "uniform", "source": "moment-matched", "weight": 0.9683,
               "components": [{"a": 0.547, "b": 3.5392}, {"a": 5.461, "b": 8.5577}]}
    m2 = model.with_extra(mixture=mixture, future_key=[1, 2])
    p = save_model(m2, tmp_path / "m.json")
    back = load_model(p)
    assert back.mixture == mixture and back.extra["future_key"] == [1, 2]
    save_model(back, tmp_path / "again.json")
    assert json.loads((tmp_path / "again.json").read_text()) == json.loads(p.read_text())
    assert model.mixture is None  # with_extra returned a copy


def _mutate(obj, path, value=None, delete=False):
    obj = json.loads(json.dumps(obj))
    node = obj
    for k in path[:-1]:
        node = node[k]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return obj


@pytest.mark.parametrize(
    "change, message",
    [
        ((("schema",), "symfall.model/0"), "schema is 'symfall.model/0'"),
        ((("schema",), None, True), "no 'schema' key"),
        ((("params",), None, True), "missing key 'params'"),
        ((("params", "omega2"), None, True), "missing key 'params.omega2'"),
        ((("fit", "coefficients", "ddv^2"), None, True), "missing coefficient 'ddv\\^2'"),
        ((("fit", "coefficients", "v"), "x"), "coefficient 'v' is not a finite number"),
        ((("admissible",), "yes"), "'admissible' is not true or false"),
        ((("diagnostics", "stationary"), 1), "'diagnostics.stationary' is not true or false"),
        ((("discretisation",), "other"), "discretisation 'other'"),
        ((("params", "omega2"), None), "admissible model without 'params.omega2'"),
        ((("mixture",), [1]), "'mixture' is not an object"),
    ],
)
def test_wrong_or_incomplete_model_files_are_refused_with_one_line(model, tmp_path, change, message):
    obj = _mutate(model.to_dict(), *change)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(obj))
    with pytest.raises(SymfallError, match=message) as info:
        load_model(p)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("content, message", [
    (None, "no such model file"),
    (b"", "is empty"),
    (b"{\"schema\": ", "invalid JSON at line 1"),
    (b"\xff\xfe\x00binary", "binary"),
    (b"[1, 2]", "not a JSON object"),
])
def test_missing_or_corrupt_files_are_refused(tmp_path, content, message):
    p = tmp_path / "m.json"
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(SymfallError, match=message):
        load_model(p)


def test_show_refuses_a_corrupt_file_with_one_line_and_exit_2(tmp_path, capsys):
    p = tmp_path / "m.json"
    p.write_text("{not json")
    assert main(["show", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error: ") and "invalid JSON" in err[0]


def test_save_refuses_an_invalid_model_and_writes_nothing(model, tmp_path):
    bad = _mutate(model.to_dict(), ("schema",), "nope")
    with pytest.raises(SymfallError):
        save_model(bad, tmp_path / "m.json")
    assert list(tmp_path.iterdir()) == []


def _with_mixture(model):
    from symfall.symbolic.epsilon import solve_epsilon

    omega2, lam = model.params["omega2"], model.params["lam"]
    sol = solve_epsilon(omega2, lam, 3.0, "paper")
    mixture = {"family": "triangular", "source": "moment-matched", "weight": 0.9683,
               "components": [{"a": 0.674, "b": 4.48, "mode": 0.9752},
                              {"a": 5.1118, "b": 9.4053, "mode": 6.5112}],
               "mean": 2.2, "variance": 1.5, "k2": 3.0, "epsilon": sol.to_dict()}
    return model.with_extra(mixture=mixture), sol


def test_show_prints_mixture_and_epsilon_when_present(model, tmp_path, capsys):
    m, sol = _with_mixture(model)
    p = save_model(m, tmp_path / "m.json")
    assert main(["show", str(p)]) == 0
    out = capsys.readouterr().out
    assert "mixture    triangular (moment-matched), w = 0.9683" in out
    assert f"epsilon    {sol.selected:.6g} (roots: " in out and "*" in out


@pytest.mark.parametrize("path, value, words", [
    (("mixture", "weight"), 5.0, "weight"),
    (("mixture", "family"), "cauchy", "family"),
])
def test_show_refuses_an_invalid_mixture_with_one_line(model, tmp_path, capsys, path, value,
                                                        words):
    m, _ = _with_mixture(model)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(_mutate(m.to_dict(), path, value)))
    assert main(["show", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:") and words in err[0]


def test_show_prints_an_inadmissible_epsilon_instead_of_refusing(model, tmp_path, capsys):
    """The one admissibility rule (docs/model-file.md): show never refuses a well-formed file."""
    m, _ = _with_mixture(model)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(_mutate(m.to_dict(), ("mixture", "epsilon", "selected"), -0.5)))
    assert main(["show", str(p)]) == 0
    captured = capsys.readouterr()
    assert "simulable  NO: inadmissible ε = -0.5: ε must be > 0" in captured.out
    assert captured.err == ""
    assert main(["simulate", str(p), "--steps", "5", "-o", str(tmp_path / "t.npy")]) == 3
    assert not (tmp_path / "t.npy").exists()


def test_model_is_frozen(model):
    with pytest.raises(AttributeError):
        model.admissible = False  # type: ignore[misc]
    assert isinstance(model, Model)


def _undetermined_line(text: str) -> str:
    return next(line for line in text.splitlines() if line.startswith("NOT DETERMINED"))


def test_not_determined_names_what_would_determine_it_not_what_was_given(model):
    """Estimated noise: the advice is a longer series or the measured noise level; a level that
    was given already is not advised again (only the longer series)."""
    d = model.to_dict()
    d.pop("estimators", None)
    d["intervals"] = {**(d.get("intervals") or {}), "omega2": [0.0, 1.0],
                      "undetermined": ["omega2", "k2"]}
    estimated = {**d, "tracking_noise": {"method": "estimated", "sigma": 0.05, "unit": "cm/s"}}
    given = {**d, "tracking_noise": {"method": "given", "sigma": 0.05, "unit": "cm/s"}}
    a = _undetermined_line(Model.from_dict(estimated).summary())
    b = _undetermined_line(Model.from_dict(given).summary())
    assert "ω², k²" in a and "--tracking-noise 0.3px" in a and "longer series" in a
    assert "--tracking-noise" not in b and "given already" in b and "longer series" in b
