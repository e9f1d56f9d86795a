"""Tests of symfall.mixtures.matching and ``symfall match`` (Examples 1 and 2 of the paper)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from symfall.cli import main
from symfall.mixtures.superposition import Superposition
from symfall.mixtures.families import Triangular, Uniform, Wigner
from symfall.symbolic.epsilon import solve_epsilon
from symfall.errors import SymfallError
from symfall.mixtures.matching import match_moments, rule_of_thumb, superposition_for_parts
from symfall.vocabulary import EXAMPLE2_PARTS
from symfall.symbolic.expressions import k2_expression

# ------------------------------------------------------------------------------------------
# The paper's Example 2 table (NOTES.md §5)
# ------------------------------------------------------------------------------------------
INPUTS = {1: (2.0431, 0.7461), 2: (7.0094, 0.7991)}
TABLE = [  # (family, part, printed row: (a, b) or (a, c, b))
    ("wigner", 1, (0.3155, 3.7706)),
    ("wigner", 2, (5.2216, 8.7973)),
    ("uniform", 1, (0.5470, 3.5392)),
    ("uniform", 2, (5.4610, 8.5577)),
    ("triangular", 1, (0.6740, 0.9752, 4.4800)),
    ("triangular", 2, (5.1118, 6.5112, 9.4053)),
]
HALF_ULP4 = 5e-5  # half a unit of the fourth decimal: the rounding error of every printed number


def _midpoint_of_row(row):
    """The paper's h: the midpoint of its printed triangular support (NOTES.md §5)."""
    return 0.5 * (row[0] + row[2])


def _solve(family, m, s2, h):
    return np.array(match_moments(family, m, s2, h).params)


@pytest.mark.parametrize("family, part, row", TABLE, ids=[f"{f}-{p}" for f, p, _ in TABLE])
def test_example2_row_from_printed_inputs_within_rounding(family, part, row):
    """From the printed (m, σ²) (and h), every entry is within the rounding of inputs and outputs.

    The printed inputs carry an error of up to 5e-5 each (h, the mean of two printed numbers, too),
    which moves an entry by at most Σ |∂entry/∂input| · 5e-5; the printed entry itself is rounded
    by another 5e-5.  The sensitivities are central differences of the solver.
    """
    m, s2 = INPUTS[part]
    h = _midpoint_of_row(row) if family == "triangular" else None
    got = _solve(family, m, s2, h)
    step = 1e-6
    sens = np.abs(_solve(family, m + step, s2, h) - _solve(family, m - step, s2, h)) / (2 * step)
    sens += np.abs(_solve(family, m, s2 + step, h) - _solve(family, m, s2 - step, h)) / (2 * step)
    if h is not None:
        sens += np.abs(_solve(family, m, s2, h + step) - _solve(family, m, s2, h - step)) / (2 * step)
    bound = HALF_ULP4 * (1 + sens)
    assert np.all(np.abs(got - np.array(row)) <= bound * (1 + 1e-9)), (got, row, bound)


@pytest.mark.parametrize("family, part, row", TABLE, ids=[f"{f}-{p}" for f, p, _ in TABLE])
def test_example2_row_reproduced_to_four_decimals(family, part, row):
    """Some inputs that print as the paper's (m, σ²) (and h) give the row exactly to 4 decimals.

    The paper solved from its unrounded sample moments; the printed ones are rounded to 4
    decimals, so the row must come out, to 4 decimals, of some (m, σ², h) within half a unit of
    the fourth decimal of the printed values (grid of 1e-5 over that box).
    """
    m0, s0 = INPUTS[part]
    grid = np.linspace(-HALF_ULP4, HALF_ULP4, 11)
    hs = [None] if family != "triangular" else [_midpoint_of_row(row) + g for g in grid]
    hits = [
        (m0 + dm, s0 + ds, h) for dm, ds, h in itertools.product(grid, grid, hs)
        if tuple(round(x, 4) for x in _solve(family, m0 + dm, s0 + ds, h)) == row
    ]
    assert hits, f"no input within the printed rounding reproduces {row}"


def test_example2_wigner_and_uniform_agree_with_the_closed_forms():
    for part, (m, s2) in INPUTS.items():
        s = math.sqrt(s2)
        w = match_moments("wigner", m, s2)
        u = match_moments("uniform", m, s2)
        assert (w.a, w.b) == pytest.approx((m - 2 * s, m + 2 * s), abs=1e-12)
        assert (u.a, u.b) == pytest.approx((m - math.sqrt(3) * s, m + math.sqrt(3) * s), abs=1e-12)


# ------------------------------------------------------------------------------------------
# Laws over random inputs
# ------------------------------------------------------------------------------------------
_m = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
_s2 = st.floats(1e-6, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=80, deadline=None)
@given(m=_m, s2=_s2)
def test_uniform_and_wigner_matching_equal_closed_forms(m, s2):
    """Uniform: half-width √(3σ²); Wigner: half-width 2σ (variances (b−a)²/12, (b−a)²/16)."""
    s = math.sqrt(s2)
    u = match_moments("uniform", m, s2)
    w = match_moments("wigner", m, s2)
    tol = 1e-10 * (abs(m) + s)
    assert u.a == pytest.approx(m - math.sqrt(3) * s, abs=tol)
    assert u.b == pytest.approx(m + math.sqrt(3) * s, abs=tol)
    assert w.a == pytest.approx(m - 2 * s, abs=tol)
    assert w.b == pytest.approx(m + 2 * s, abs=tol)


@settings(max_examples=80, deadline=None)
@given(m=_m, s2=_s2, t=st.floats(-1, 1))
def test_triangular_matching_keeps_moments_midpoint_and_mode(m, s2, t):
    s = math.sqrt(s2)
    h = m + t * s / math.sqrt(2)  # the feasible band |m − h| ≤ σ/√2
    d = match_moments("triangular", m, s2, h)
    scale = abs(m) + abs(h) + s
    assert d.a <= d.mode <= d.b
    assert 0.5 * (d.a + d.b) == pytest.approx(h, abs=1e-10 * scale)
    assert d.mean == pytest.approx(m, abs=1e-10 * scale)
    assert d.variance == pytest.approx(s2, rel=1e-8, abs=1e-10 * scale**2)


# ------------------------------------------------------------------------------------------
# Infeasible requests
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, needle", [
    (("uniform", 1.0, 0.0), "variance must be > 0"),
    (("wigner", 1.0, -2.0), "variance must be > 0"),
    (("uniform", float("nan"), 1.0), "mean must be a finite"),
    (("uniform", 1.0, float("inf")), "variance must be a finite"),
    (("gauss", 1.0, 1.0), "unknown distribution family"),
    (("triangular", 1.0, 1.0), "needs a midpoint"),
    (("triangular", 1.0, 1.0, 1.8), "mode would fall outside"),
    (("triangular", 1.0, 1.0, float("nan")), "midpoint must be a finite"),
    (("uniform", 1.0, 1.0, 1.0), "triangular family only"),
])
def test_infeasible_requests_name_the_failing_condition(args, needle):
    with pytest.raises(SymfallError, match=needle):
        match_moments(*args)


def test_mode_at_the_edge_of_the_feasible_band_is_accepted():
    s = 1.0
    d = match_moments("triangular", 0.0, s**2, s / math.sqrt(2))  # mode exactly at a
    assert d.mode == pytest.approx(d.a, abs=1e-7)
    assert d.a <= d.mode <= d.b


# ------------------------------------------------------------------------------------------
# Example 1 and a model's parts
# ------------------------------------------------------------------------------------------
def test_rule_of_thumb_is_example_1():
    t = rule_of_thumb("triangular")
    assert t == Superposition(0.9683, Triangular(1, 2.5, 4), Triangular(7, 8, 9))
    assert rule_of_thumb("wigner") == Superposition(0.9683, Wigner(1, 4), Wigner(7, 9))
    u = rule_of_thumb("uniform", supports=((0, 2), (5, 6)), weight=0.8)
    assert u == Superposition(0.8, Uniform(0, 2), Uniform(5, 6))
    assert rule_of_thumb("triangular", modes=(1.5, 8.5)).first.mode == 1.5
    with pytest.raises(SymfallError, match="triangular family only"):
        rule_of_thumb("uniform", modes=(2.5, 8))


PARTS = {**EXAMPLE2_PARTS, "threshold": 5.0, "range1": [0.674, 4.48], "range2": [5.1118, 9.4053]}


def test_superposition_for_parts_matches_each_part():
    for family in ("uniform", "wigner", "triangular"):
        s = superposition_for_parts(family, PARTS)
        assert s.family == family and s.weight == PARTS["weight"]
        for part, comp in zip((1, 2), s.components):
            assert comp.mean == pytest.approx(PARTS[f"m{part}"], abs=1e-12)
            assert comp.variance == pytest.approx(PARTS[f"var{part}"], rel=1e-12)
        # the superposition's own moments by the law of total variance
        w, m1, m2 = s.weight, PARTS["m1"], PARTS["m2"]
        assert s.mean == pytest.approx(w * m1 + (1 - w) * m2, rel=1e-12)
        expected_var = (w * (PARTS["var1"] + m1**2) + (1 - w) * (PARTS["var2"] + m2**2)
                        - (w * m1 + (1 - w) * m2) ** 2)
        assert s.variance == pytest.approx(expected_var, rel=1e-12)
    t = superposition_for_parts("triangular", PARTS)
    assert 0.5 * (t.first.a + t.first.b) == pytest.approx(0.5 * (0.674 + 4.48), abs=1e-12)
    t2 = superposition_for_parts("triangular", PARTS, midpoints=(2.0, 7.0))
    assert 0.5 * (t2.second.a + t2.second.b) == pytest.approx(7.0, abs=1e-12)


def test_superposition_for_parts_reports_missing_keys_and_the_failing_part():
    with pytest.raises(SymfallError, match="var2"):
        superposition_for_parts("uniform", {k: v for k, v in PARTS.items() if k != "var2"})
    with pytest.raises(SymfallError, match="range1"):
        superposition_for_parts("triangular", {k: v for k, v in PARTS.items() if k != "range1"})
    with pytest.raises(SymfallError, match="part 2: the mode would fall outside"):
        superposition_for_parts("triangular", {**PARTS, "range2": [5.0, 14.0]})


# ------------------------------------------------------------------------------------------
# The command line: symfall match FAMILY --mean --var
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("family, part, row", TABLE, ids=[f"{f}-{p}" for f, p, _ in TABLE])
def test_cli_json_matches_api(capsys, family, part, row):
    m, s2 = INPUTS[part]
    argv = ["match", family, "--mean", str(m), "--var", str(s2), "--json"]
    if family == "triangular":
        argv += ["--midpoint", repr(_midpoint_of_row(row))]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    expected = match_moments(family, m, s2, _midpoint_of_row(row) if family == "triangular" else None)
    assert out == {"family": family, **expected.to_dict()}
    assert set(out) == ({"family", "a", "b", "mode"} if family == "triangular" else {"family", "a", "b"})


def test_cli_text_output(capsys):
    assert main(["match", "wigner", "--mean", "2.0431", "--var", "0.7461"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("wigner: a = 0.31555") and "b = 3.77064" in out


@pytest.mark.parametrize("argv, needle", [
    (["match", "uniform", "--mean", "1", "--var", "0"], "variance must be > 0"),
    (["match", "uniform", "--mean", "1", "--var", "-1"], "variance must be > 0"),
    (["match", "cauchy", "--mean", "1", "--var", "1"], "unknown distribution family"),
    (["match", "triangular", "--mean", "1", "--var", "1"], "needs a midpoint"),
    (["match", "triangular", "--mean", "1", "--var", "1", "--midpoint", "5"], "mode would fall outside"),
    (["match", "uniform", "--mean", "nan", "--var", "1"], "finite"),
    (["match", "uniform", "--mean", "x", "--var", "1"], "invalid float"),
    (["match", "uniform", "--var", "1"], "--mean and --var"),
    (["match", "--mean", "1", "--var", "1"], "FAMILY"),
    (["match", "uniform", "--mean", "1", "--var", "1", "--rule-of-thumb"], "needs --model"),
])
def test_cli_bad_inputs_exit_2_with_one_line(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("symfall: error: ")
    assert needle in err


# ------------------------------------------------------------------------------------------
# The command line: symfall match --model
# ------------------------------------------------------------------------------------------
def _model(**params):
    """A small model file valid per docs/model-file.md, with parameters that admit ε."""
    p = {"vbar": 2.2, "sigma2": 1.5, "lam": 0.1, "omega2": 0.05, "c": 1.0, "d": 0.5}
    p.update(params)
    p["k2"] = (p["sigma2"] + 2 * p["vbar"] * p["c"] * (1 - p["d"])) / p["sigma2"]
    return {
        "schema": "symfall.model/1",
        "symfall_version": "0.0.test",
        "data": {"path": "synthetic.csv", "sha256": "0" * 64, "n": 1000, "dt": 0.01,
                 "units": {"time": "s", "velocity": "cm/s"}, "resampled": False, "sign": "keep",
                 "groups": [], "smooth": None},
        "fit": {"alpha": 0.01, "alpha_rule": None, "normalization": "beta9=1",
                "terms": ["v", "ddv", "v*ddv", "ddv^2"], "support": ["v", "ddv", "v*ddv", "ddv^2"],
                # β9 = 1, β6 = 2ω²β9, β3 = cβ6, β1 = (1 − d)β3β6/(2β9) for the defaults below
                "coefficients": {"v": -0.0025, "dv": 0.0, "ddv": -0.1, "v*dv": 0.0, "v*ddv": 0.1,
                                 "dv*ddv": 0.0, "v^2": 0.0, "dv^2": 0.0, "ddv^2": 1.0},
                "residual": 0.0, "standardize": False, "debias": False,
                "path": None},
        "params": p,
        "parts": dict(PARTS),
        "diagnostics": {"stationary": True},
        "admissible": True,
        "reason": None,
        "discretisation": "paper",
    }


@pytest.fixture
def model_path(tmp_path):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(_model(), indent=2))
    return path


@pytest.mark.parametrize("family", ["uniform", "wigner", "triangular"])
def test_cli_model_round_trip_writes_mixture_with_epsilon(capsys, model_path, family):
    before = json.loads(model_path.read_text())
    assert main(["match", "--model", str(model_path), "--family", family]) == 0
    after = json.loads(model_path.read_text())
    mix = after["mixture"]
    assert {k: v for k, v in after.items() if k != "mixture"} == before  # nothing else changed
    assert mix["family"] == family and mix["source"] == "moment-matched"
    assert mix["weight"] == PARTS["weight"] and len(mix["components"]) == 2
    s = superposition_for_parts(family, PARTS)
    assert mix["components"] == [c.to_dict() for c in s.components]
    assert mix["mean"] == pytest.approx(s.mean, rel=1e-15)
    assert mix["variance"] == pytest.approx(s.variance, rel=1e-15)
    p = before["params"]
    k2 = k2_expression(s.variance, s.mean, p["c"], p["d"])
    assert mix["k2"] == pytest.approx(k2, rel=1e-15)
    sol = solve_epsilon(p["omega2"], p["lam"], k2, "paper")
    eps = mix["epsilon"]
    for key in ("roots", "admissible", "spectral_radius", "selected", "selected_index",
                "discretisation", "omega2", "lam", "k2"):
        assert key in eps
    assert eps["selected"] == pytest.approx(sol.selected, rel=1e-12)
    # ε solves (epsilonequation) (2 − ω² − ελ)(ω² + ελ)ε = ω⁴k² with this mixture's k²
    e, w2, lam = eps["selected"], p["omega2"], p["lam"]
    assert (2 - w2 - e * lam) * (w2 + e * lam) * e == pytest.approx(w2**2 * k2, rel=1e-9)
    # and the written mixture reloads
    from symfall.mixtures.superposition import superposition_from_dict
    assert superposition_from_dict(mix) == s


def test_cli_model_rule_of_thumb_and_consistent_discretisation(capsys, model_path):
    argv = ["match", "--model", str(model_path), "--family", "triangular", "--rule-of-thumb",
            "--discretisation", "consistent", "--json"]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    after = json.loads(model_path.read_text())
    assert after["discretisation"] == "consistent"
    mix = after["mixture"]
    assert printed == mix
    assert mix["source"] == "rule-of-thumb" and mix["epsilon"]["discretisation"] == "consistent"
    assert mix["components"] == [{"a": 1.0, "mode": 2.5, "b": 4.0}, {"a": 7.0, "mode": 8.0, "b": 9.0}]
    assert main(["match", "--model", str(model_path), "--family", "uniform",
                 "--rule-of-thumb", "0,3:6,8"]) == 0
    mix = json.loads(model_path.read_text())["mixture"]
    assert mix["components"] == [{"a": 0.0, "b": 3.0}, {"a": 6.0, "b": 8.0}]


@pytest.mark.parametrize("params, needle", [
    ({"c": 5000.0, "d": 0.0}, "no admissible ε"),  # k² ≈ 1.5e4: the cubic has no root with ε > 0
    # the fit's own k² = (10 − 4)/10 > 0, but the mixture's (σ_η² ≈ 1.5, v̄ ≈ 2.2) is < 0
    ({"vbar": 1.0, "sigma2": 10.0, "c": -2.0, "d": 0.0}, "k²"),
])
def test_cli_model_without_admissible_epsilon_exits_3_and_leaves_file(capsys, tmp_path, params, needle):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(_model(**params), indent=2))
    original = path.read_bytes()
    assert main(["match", "--model", str(path), "--family", "uniform"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("symfall: error: ") and needle in err
    assert path.read_bytes() == original
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json"]  # no temporary left


def _broken(tmp_path, content):
    path = tmp_path / "model.json"
    path.write_text(content)
    return path


_U = ["--family", "uniform"]
BAD_MODELS = [  # (id, file content or None for a missing file, extra arguments, expected message)
    ("missing", None, _U, "no such model file"),
    ("corrupt", "{not json", _U, "invalid JSON"),
    ("not-object", "[1, 2]", _U, "not a JSON object"),
    ("schema", json.dumps({**_model(), "schema": "other"}), _U, "expected 'symfall.model/1'"),
    ("params", json.dumps({**_model(), "params": {"omega2": 0.05}}), _U, "missing key 'params.vbar'"),
    ("no-parts", json.dumps({k: v for k, v in _model().items() if k != "parts"}), _U, "missing key 'parts'"),
    ("nan", json.dumps(_model(omega2=float("nan")), allow_nan=True), _U, "finite"),
    ("family", json.dumps(_model()), ["--family", "gauss"], "unknown distribution family"),
    ("no-family", json.dumps(_model()), [], "needs --family"),
    ("mean", json.dumps(_model()), [*_U, "--mean", "1"], "do not apply"),
    ("supports", json.dumps(_model()), [*_U, "--rule-of-thumb", "1,4"], "two supports"),
    ("modes", json.dumps(_model()), [*_U, "--modes", "1,2"], "--rule-of-thumb only"),
    ("midpoints", json.dumps(_model()), ["--family", "triangular", "--midpoints", "2.5,20"],
     "mode would fall"),
    ("weight", json.dumps({**_model(), "parts": {**PARTS, "weight": 1.2}}), ["--family", "wigner"],
     "weight"),
]


@pytest.mark.parametrize("content, extra, needle", [b[1:] for b in BAD_MODELS],
                         ids=[b[0] for b in BAD_MODELS])
def test_cli_model_bad_inputs_exit_2_and_leave_file(capsys, tmp_path, content, extra, needle):
    path = tmp_path / "model.json"
    if content is not None:
        path.write_text(content)
    argv = ["match", "--model", str(path), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("symfall: error: ") and needle in err, err
    if content is not None:
        assert path.read_text() == content
    assert len(list(tmp_path.iterdir())) == (0 if content is None else 1)


def test_cli_model_not_admissible_exits_3(capsys, tmp_path):
    path = tmp_path / "model.json"
    path.write_text(json.dumps({**_model(), "admissible": False, "reason": "β9 = 0"}))
    assert main(["match", "--model", str(path), "--family", "uniform"]) == 3
    assert "β9 = 0" in capsys.readouterr().err
