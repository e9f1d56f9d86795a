"""The shipped synthetic benchmark series and ``symfall data benchmark``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symfall import __version__
from symfall.series import synthetic as bd
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.patterns.otsu import otsu_threshold

TARGETS = bd.calibration_targets()


@pytest.fixture(scope="module")
def shipped():
    return bd.load_benchmark()


def _header(path):
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    head = []
    for ln in lines:
        if not ln.startswith("#"):
            break
        head.append(ln)
    return head, lines[len(head)]


def _parts(v, thr):
    low, high = v[v <= thr], v[v > thr]
    return {"weight": low.size / v.size, "m1": low.mean(), "var1": low.var(),
            "m2": high.mean(), "var2": high.var()}


def _assert_within_targets(parts):
    for key, (target, tol, kind) in TARGETS.items():
        allowed = tol if kind == "abs" else tol * target
        assert abs(parts[key] - target) <= allowed, (key, parts[key], target)


def test_shipped_file_exists_and_is_the_default_path():
    path = bd.benchmark_path()
    assert path.is_file() and path.name == "benchmark.csv"


def test_shipped_header_says_synthetic_model_parameters_seed_and_version():
    head, columns = _header(bd.benchmark_path())
    text = "\n".join(head)
    assert head[0].startswith("#") and "SYNTHETIC" in head[0]
    assert bd.MODEL_NAME in text
    for name in bd.BenchmarkParameters().to_dict():
        assert f"{name}=" in text, name
    assert f"seed: {bd.BENCHMARK_SEED}" in text
    assert f"symfall version: {__version__}" in text
    assert "50 frames/s" in text and "cm/s" in text
    assert columns == "t,v"


def test_shipped_series_has_at_least_20000_uniform_samples_at_50_fps(shipped):
    t, v = shipped
    assert v.size == bd.DEFAULT_SAMPLES >= 20_000
    assert np.allclose(np.diff(t), 0.02, atol=1e-6)
    assert np.all(np.isfinite(v))


def test_default_command_reproduces_the_shipped_file_byte_for_byte(tmp_path, capsys):
    out = tmp_path / "bench.csv"
    assert main(["data", "benchmark", "-o", str(out)]) == 0
    assert out.read_bytes() == bd.benchmark_path().read_bytes()
    assert "SYNTHETIC" in capsys.readouterr().out


def test_generator_is_deterministic_and_the_seed_matters():
    a = bd.generate_benchmark(samples=2000, seed=7)
    b = bd.generate_benchmark(samples=2000, seed=7)
    c = bd.generate_benchmark(samples=2000, seed=8)
    assert np.array_equal(a.v, b.v)
    assert not np.allclose(a.v, c.v)


def test_seed_and_samples_options_are_recorded(tmp_path):
    out = tmp_path / "b.csv"
    assert main(["data", "benchmark", "-o", str(out), "--seed", "5", "--samples", "1234"]) == 0
    head, _ = _header(out)
    assert any("seed: 5; samples: 1234" in ln for ln in head)
    t, v = bd.load_benchmark(out)
    assert v.size == 1234
    assert np.array_equal(v, np.round(bd.generate_benchmark(1234, 5).v, 6))


def test_shipped_parts_match_the_paper_by_own_otsu(shipped):
    _, v = shipped
    thr = otsu_threshold(v)
    assert 4.0 < thr < 5.0  # the gap between the quiet baseline and the bursts
    _assert_within_targets(_parts(v, thr))


def test_shipped_parts_match_the_paper_through_the_fit():
    from symfall import fit

    model = fit(bd.benchmark_path(), replicates=0)  # the default fit (its parts: the noise out)
    parts = model.parts
    _assert_within_targets({k: parts[k] for k in TARGETS})


def _own_four_term_fit(v):
    """Plain least squares of −v''² on (v, v'', v v'') (β9 = 1, step-unit derivatives)."""
    ddv = v[2:] - 2 * v[1:-1] + v[:-2]
    dv = (v[2:] - v[:-2]) / 2
    vc = v[1:-1]
    (b_v, b_ddv, b_vddv), *_ = np.linalg.lstsq(np.column_stack([vc, ddv, vc * ddv]), -ddv**2,
                                                rcond=None)
    beta6, beta3, beta1 = b_vddv, -b_ddv, -b_v
    omega2 = beta6 / 2
    c_one_minus_d = (beta3 / beta6) * (2 * beta1 / (beta3 * beta6))
    lam = math.sqrt(np.mean(dv**2) / np.mean((vc - vc.mean()) ** 2))
    return omega2, lam, c_one_minus_d, beta3, beta6


def _admissible_roots(omega2, lam, k2):
    # (2 − ω² − ελ)(ω² + ελ)ε − ω⁴k² expanded in ε
    roots = np.roots([-lam**2, (2 - 2 * omega2) * lam, (2 - omega2) * omega2, -omega2**2 * k2])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return [e for e in real if e > 0 and 0 < omega2 + e * lam < 2]


def _mixture_moments(w, p1, p2):
    (m1, s1), (m2, s2) = p1, p2
    mean = w * m1 + (1 - w) * m2
    return mean, w * (s1 + m1**2) + (1 - w) * (s2 + m2**2) - mean**2


def test_own_four_term_fit_is_admissible_with_admissible_eps_for_all_six_mixtures(shipped):
    _, v = shipped
    omega2, lam, c1md, beta3, beta6 = _own_four_term_fit(v)
    assert omega2 > 0 and beta3 != 0 and beta6 != 0
    parts = _parts(v, otsu_threshold(v))
    w = parts["weight"]
    moment = _mixture_moments(w, (parts["m1"], parts["var1"]), (parts["m2"], parts["var2"]))
    # Example 1's rule of thumb: supports [1, 4], [7, 9], modes 2.5, 8 (closed-form moments)
    rules = {
        "uniform": ((2.5, 9 / 12), (8.0, 4 / 12)),
        "wigner": ((2.5, 9 / 16), (8.0, 4 / 16)),
        "triangular": ((7.5 / 3, (1 + 16 + 6.25 - 4 - 2.5 - 10) / 18),
                       (8.0, (49 + 81 + 64 - 63 - 56 - 72) / 18)),
    }
    mixtures = [moment] + [_mixture_moments(0.9683, *r) for r in rules.values()]
    for mean, var in mixtures:
        k2 = (var + 2 * mean * c1md) / var
        assert k2 > 0
        assert _admissible_roots(omega2, lam, k2), (mean, var, k2)


def test_real_fit_has_an_admissible_eps_for_each_family_and_source():
    from symfall.symbolic.epsilon import solve_epsilon
    from symfall import fit
    from symfall.mixtures.matching import rule_of_thumb, superposition_for_parts
    from symfall.symbolic.expressions import k2_expression

    # the plain four-term least squares, as _own_four_term_fit computes it
    model = fit(bd.benchmark_path(), constraint="none", tracking_noise="none", replicates=0,
                estimator="paper")
    assert model.admissible, model.reason
    p = model.params
    own = _own_four_term_fit(bd.load_benchmark()[1])
    assert p["omega2"] == pytest.approx(own[0], rel=1e-6)
    assert p["lam"] == pytest.approx(own[1], rel=1e-6)
    for family in ("uniform", "wigner", "triangular"):
        for mix in (superposition_for_parts(family, model.parts), rule_of_thumb(family)):
            k2 = float(k2_expression(mix.variance, mix.mean, p["c"], p["d"]))
            sol = solve_epsilon(p["omega2"], p["lam"], k2)  # raises when none is admissible
            assert sol.selected > 0 and 0 < p["omega2"] + sol.selected * p["lam"] < 2


def test_bad_samples_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "b.csv"
    assert main(["data", "benchmark", "-o", str(out), "--samples", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("symfall: error:")
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_negative_seed_and_missing_directory_are_refused(tmp_path, capsys):
    assert main(["data", "benchmark", "-o", str(tmp_path / "b.csv"), "--seed", "-1"]) == 2
    assert main(["data", "benchmark", "-o", str(tmp_path / "nodir" / "b.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("symfall: error:") for e in err)
    assert list(tmp_path.iterdir()) == []


def test_data_without_a_dataset_is_one_line_exit_2(capsys):
    assert main(["data"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_parameters_are_checked_at_the_door():
    with pytest.raises(SymfallError, match="U_fast"):
        bd.BenchmarkParameters(U_fast=1.0)
    with pytest.raises(SymfallError, match="tau_v"):
        bd.BenchmarkParameters(tau_v=0.0)
