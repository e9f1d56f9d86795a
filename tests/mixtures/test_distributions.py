"""Tests of symfall.mixtures (families, superposition, sampling): the three families of Section 3.1 and their superpositions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate, stats

from symfall.mixtures.families import Triangular, Uniform, Wigner
from symfall.mixtures.sampling import transform_uniforms
from symfall.mixtures.superposition import Superposition, superposition_from_dict
from symfall.vocabulary import FAMILIES
from symfall.errors import SymfallError

N_MC = 100_000
SEED = 20260417

# Supports within a few orders of magnitude of the unit, and a point to evaluate.
_coord = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
_width = st.floats(1e-2, 50, allow_nan=False, allow_infinity=False)
_frac = st.floats(0, 1, allow_nan=False, allow_infinity=False)


def _scipy_twin(dist):
    """An independent implementation (scipy.stats) of the same distribution: the oracle."""
    if isinstance(dist, Uniform):
        return stats.uniform(loc=dist.a, scale=dist.b - dist.a)
    if isinstance(dist, Wigner):
        return stats.semicircular(loc=0.5 * (dist.a + dist.b), scale=0.5 * (dist.b - dist.a))
    return stats.triang(c=(dist.mode - dist.a) / (dist.b - dist.a), loc=dist.a, scale=dist.b - dist.a)


SINGLES = [Uniform(1.0, 4.0), Wigner(1.0, 4.0), Triangular(1.0, 2.5, 4.0),
           Wigner(5.2216, 8.7973), Triangular(0.6740, 0.9752, 4.4800)]
SUPERPOSITIONS = [
    Superposition(0.9683, Uniform(1, 4), Uniform(7, 9)),
    Superposition(0.9683, Wigner(1, 4), Wigner(7, 9)),
    Superposition(0.9683, Triangular(1, 2.5, 4), Triangular(7, 8, 9)),
    Superposition(0.6, Triangular(0.6740, 0.9752, 4.4800), Triangular(5.1118, 6.5112, 9.4053)),
]
ALL = SINGLES + SUPERPOSITIONS


def _ids(d):
    return repr(d)[:60]


def _support(d):
    if isinstance(d, Superposition):
        return min(d.first.a, d.second.a), max(d.first.b, d.second.b)
    return d.a, d.b


def _kinks(d):
    """Points where the pdf is not smooth (support ends, modes)."""
    parts = d.components if isinstance(d, Superposition) else (d,)
    pts = []
    for p in parts:
        pts += list(p.params)
    return np.array(pts)


# ------------------------------------------------------------------------------------------
# Closed forms as oracles
# ------------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(a=_coord, width=_width, t=st.floats(-0.5, 1.5))
def test_uniform_cdf_pdf_and_moments_match_closed_forms(a, width, t):
    b = a + width
    d = Uniform(a, b)
    v = a + t * width
    assert d.cdf(v) == pytest.approx(min(max((v - a) / (b - a), 0.0), 1.0), abs=1e-12)
    expected_pdf = 1.0 / (b - a) if a < v < b else 0.0
    assert d.pdf(v) == pytest.approx(expected_pdf, rel=1e-12)
    assert d.mean == pytest.approx((a + b) / 2, rel=1e-12, abs=1e-12)
    assert d.variance == pytest.approx((b - a) ** 2 / 12, rel=1e-12)
    assert d.quantile(min(max(t, 0.0), 1.0)) == pytest.approx(a + min(max(t, 0.0), 1.0) * width,
                                                              rel=1e-12, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(a=_coord, width=_width, t=st.floats(-0.5, 1.5))
def test_wigner_cdf_pdf_and_moments_match_closed_forms(a, width, t):
    b = a + width
    d = Wigner(a, b)
    v = a + t * width
    twin = _scipy_twin(d)
    assert d.cdf(v) == pytest.approx(twin.cdf(v), abs=1e-12)
    # the semicircle density 2/(πR²) √(R² − (v − centre)²), R = (b − a)/2
    # (compared off the edges, where √ amplifies the rounding of a + t·width without bound)
    r = 0.5 * (b - a)
    if abs(abs(v - 0.5 * (a + b)) - r) > 1e-3 * r:
        expected_pdf = 2 / (math.pi * r**2) * math.sqrt(max(r**2 - (v - 0.5 * (a + b)) ** 2, 0.0))
        assert d.pdf(v) == pytest.approx(expected_pdf, rel=1e-6, abs=1e-12 / r)
    assert d.mean == pytest.approx((a + b) / 2, rel=1e-12, abs=1e-12)
    assert d.variance == pytest.approx((b - a) ** 2 / 16, rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(a=_coord, width=_width, m=_frac, t=st.floats(-0.5, 1.5))
def test_triangular_cdf_and_moments_match_scipy(a, width, m, t):
    b = a + width
    c = a + m * width
    if not a <= c <= b:  # rounding at the ends
        c = min(max(c, a), b)
    d = Triangular(a, c, b)
    twin = _scipy_twin(d)
    v = a + t * width
    assert d.cdf(v) == pytest.approx(twin.cdf(v), abs=1e-9)
    assert d.mean == pytest.approx(twin.mean(), rel=1e-9, abs=1e-9)
    assert d.variance == pytest.approx(twin.var(), rel=1e-6)


@settings(max_examples=60, deadline=None)
@given(a=_coord, width=_width, m=_frac, w=st.floats(0.01, 0.99), shift=_coord)
def test_moments_equal_the_printed_formulas_in_exact_arithmetic(a, width, m, w, shift):
    """Triangular (a+b+c)/3, (a²+b²+c²−ab−ac−bc)/18 and the superposition's
    w(σ1²+m1²) + (1−w)(σ2²+m2²) − mean², evaluated exactly (fractions) as the oracle."""
    from fractions import Fraction as Fr

    b = a + width
    c = min(max(a + m * width, a), b)
    t1 = Triangular(a, c, b)
    t2 = Triangular(a + shift, c + shift, b + shift + 1.0)

    def exact(t):
        A, C, B = (Fr(x) for x in t.params)
        return (A + B + C) / 3, (A * A + B * B + C * C - A * B - A * C - B * C) / 18

    (m1, v1), (m2, v2) = exact(t1), exact(t2)
    assert t1.mean == pytest.approx(float(m1), rel=1e-14, abs=1e-13)
    assert t1.variance == pytest.approx(float(v1), rel=1e-12)
    s = Superposition(w, t1, t2)
    W = Fr(w)
    mean = W * m1 + (1 - W) * m2
    var = W * (v1 + m1 * m1) + (1 - W) * (v2 + m2 * m2) - mean * mean
    assert s.mean == pytest.approx(float(mean), rel=1e-13, abs=1e-12)
    assert s.variance == pytest.approx(float(var), rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(a=_coord, width=_width, u=st.lists(_frac, min_size=1, max_size=5))
def test_wigner_quantile_inverts_cdf_and_matches_scipy(a, width, u):
    d = Wigner(a, a + width)
    q = d.quantile(np.array(u))
    assert np.all((q >= d.a) & (q <= d.b))
    np.testing.assert_allclose(q, _scipy_twin(d).ppf(u), rtol=0, atol=1e-7 * width)
    np.testing.assert_allclose(d.cdf(q), u, atol=1e-12)


@pytest.mark.parametrize("d", SINGLES + SUPERPOSITIONS[2:], ids=_ids)
def test_quantile_inverts_cdf(d):
    u = np.linspace(0, 1, 101)
    np.testing.assert_allclose(d.cdf(d.quantile(u)), u, atol=1e-10)


@pytest.mark.parametrize("d", ALL, ids=_ids)
def test_moments_equal_quadrature_of_pdf(d):
    """The CasADi moment expressions agree with ∫ v f(v) dv and ∫ (v − m)² f(v) dv."""
    lo, hi = _support(d)
    pts = sorted(set(_kinks(d)))
    mass = integrate.quad(d.pdf, lo, hi, points=pts, limit=200)[0]
    mean = integrate.quad(lambda v: v * d.pdf(v), lo, hi, points=pts, limit=200)[0]
    var = integrate.quad(lambda v: (v - mean) ** 2 * d.pdf(v), lo, hi, points=pts, limit=200)[0]
    assert mass == pytest.approx(1.0, abs=1e-7)
    assert d.mean == pytest.approx(mean, rel=1e-7)
    assert d.variance == pytest.approx(var, rel=1e-6)


# ------------------------------------------------------------------------------------------
# cdf: monotone from 0 to 1, derivative = pdf
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("d", ALL, ids=_ids)
def test_cdf_is_monotone_from_zero_to_one(d):
    lo, hi = _support(d)
    v = np.linspace(lo - 1, hi + 1, 20001)
    f = d.cdf(v)
    assert np.all(np.diff(f) >= 0)
    assert d.cdf(lo) == 0.0 and d.cdf(lo - 1e-3) == 0.0
    assert d.cdf(hi) == pytest.approx(1.0, abs=1e-15) and d.cdf(hi + 1e-3) == 1.0
    assert np.all((f >= 0) & (f <= 1))


@pytest.mark.parametrize("d", ALL, ids=_ids)
def test_cdf_derivative_is_pdf(d):
    """Central differences of the cdf give the pdf (away from the kinks, where it is smooth)."""
    lo, hi = _support(d)
    v = np.linspace(lo, hi, 2003)[1:-1]
    h = 1e-6 * (hi - lo)
    far = np.min(np.abs(v[:, None] - _kinks(d)[None, :]), axis=1) > 1e-3 * (hi - lo)
    v = v[far]
    fd = (d.cdf(v + h) - d.cdf(v - h)) / (2 * h)
    # error of a central difference: h² f''/6 plus rounding ~1e-16/h, both tiny here.
    np.testing.assert_allclose(fd, d.pdf(v), rtol=1e-5, atol=1e-6 / (hi - lo))


def test_cdf_accepts_scalars_and_shaped_arrays():
    d = Wigner(1, 4)
    assert isinstance(d.cdf(2.0), float)
    out = d.cdf(np.full((3, 2), 2.5))
    assert out.shape == (3, 2) and np.all(out == 0.5)
    assert d.cdf(np.array([])).shape == (0,)


# ------------------------------------------------------------------------------------------
# Sampling: Kolmogorov–Smirnov and moments within their standard errors
# ------------------------------------------------------------------------------------------
def _central_moment4(d):
    lo, hi = _support(d)
    m = d.mean
    return integrate.quad(lambda v: (v - m) ** 4 * d.pdf(v), lo, hi,
                          points=sorted(set(_kinks(d))), limit=200)[0]


@pytest.mark.parametrize("d", ALL, ids=_ids)
def test_samples_pass_ks_and_reproduce_mean_and_variance(d):
    x = d.sample(N_MC, np.random.default_rng(SEED))
    assert x.shape == (N_MC,)
    lo, hi = _support(d)
    assert np.all((x >= lo) & (x <= hi))
    # KS against our own cdf: with a correct sampler the p-value is uniform on (0, 1); 1e-3 is a
    # 0.1 % false-alarm level (the seed is fixed, so the outcome is reproducible).
    assert stats.kstest(x, d.cdf).pvalue > 1e-3
    # Standard errors: mean sd/√n; sample variance √((μ4 − σ⁴)/n) (μ4 by quadrature of the pdf).
    # 4.5 standard errors: a two-sided false alarm of < 1e-5 per check under normality.
    n, sd = x.size, math.sqrt(d.variance)
    se_mean = sd / math.sqrt(n)
    se_var = math.sqrt((_central_moment4(d) - d.variance**2) / n)
    assert abs(x.mean() - d.mean) < 4.5 * se_mean
    assert abs(x.var() - d.variance) < 4.5 * se_var


def test_superposition_weight_is_the_share_of_the_first_part():
    s = SUPERPOSITIONS[0]
    x = s.sample(N_MC, np.random.default_rng(SEED))
    share = np.mean(x <= 4.0)
    # binomial standard error √(w(1 − w)/n)
    assert abs(share - s.weight) < 4.5 * math.sqrt(s.weight * (1 - s.weight) / N_MC)


# ------------------------------------------------------------------------------------------
# The stream contract (the C kernel reimplements it)
# ------------------------------------------------------------------------------------------
def _scalar_reference(family, p, u1, u2):
    """The documented expressions, one sample at a time with libm (math), as C would do it."""
    if family == "uniform":
        a, b = p
        return a + (b - a) * u1
    if family == "wigner":
        a, b = p
        return 0.5 * (a + b) + 0.5 * (b - a) * math.sqrt(u1) * math.cos(2 * math.pi * u2)
    a, mode, b = p
    if u1 < (mode - a) / (b - a):
        return a + math.sqrt(u1 * (b - a) * (mode - a))
    return b - math.sqrt((1 - u1) * (b - a) * (b - mode))


@pytest.mark.parametrize("s", SUPERPOSITIONS, ids=_ids)
def test_superposition_sample_follows_the_stream_contract(s):
    n = 2000
    x = s.sample(n, np.random.default_rng(7))
    u = np.random.default_rng(7).random((n, 3))
    np.testing.assert_array_equal(x, transform_uniforms(u, s.weight, s.family, s.components))
    ref = np.array([
        _scalar_reference(s.family, (s.first if u0 < s.weight else s.second).params, u1, u2)
        for u0, u1, u2 in u
    ])
    if s.family == "wigner":  # cos is not correctly rounded by every libm / numpy loop
        np.testing.assert_array_max_ulp(x, ref, maxulp=4)
    else:  # only +, −, ×, ÷, √: IEEE exact, bit for bit
        np.testing.assert_array_equal(x, ref)
    # the same generator continues where the 3n doubles ended
    rng = np.random.default_rng(7)
    s.sample(n, rng)
    assert rng.random() == np.random.default_rng(7).random(3 * n + 1)[-1]


@pytest.mark.parametrize("d", SINGLES, ids=_ids)
def test_single_family_sample_uses_two_uniforms_per_draw(d):
    n = 1000
    x = d.sample(n, np.random.default_rng(3))
    u = np.random.default_rng(3).random((n, 2))
    ref = np.array([_scalar_reference(d.family, d.params, u1, u2) for u1, u2 in u])
    if d.family == "wigner":
        np.testing.assert_array_max_ulp(x, ref, maxulp=4)
    else:
        np.testing.assert_array_equal(x, ref)


def test_same_seed_same_samples_and_integer_seed_accepted():
    s = SUPERPOSITIONS[1]
    np.testing.assert_array_equal(s.sample(100, 5), s.sample(100, np.random.default_rng(5)))
    assert not np.array_equal(s.sample(100, 5), s.sample(100, 6))
    assert s.sample(0, 1).shape == (0,)


def test_triangular_sampler_handles_modes_at_the_ends():
    for d in (Triangular(1, 1, 4), Triangular(1, 4, 4)):
        x = d.sample(N_MC, np.random.default_rng(SEED))
        assert np.all(np.isfinite(x)) and np.all((x >= 1) & (x <= 4))
        assert stats.kstest(x, d.cdf).pvalue > 1e-3


# ------------------------------------------------------------------------------------------
# Validation and the model file's mixture object
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("make, needle", [
    (lambda: Uniform(2, 1), "a < b"),
    (lambda: Wigner(1, 1), "a < b"),
    (lambda: Uniform(float("nan"), 1), "finite"),
    (lambda: Wigner(0, float("inf")), "finite"),
    (lambda: Triangular(0, 2, 1), "mode"),
    (lambda: Triangular(0, -0.1, 1), "mode"),
    (lambda: Uniform("0", 1), "number"),
    (lambda: Superposition(0.0, Uniform(0, 1), Uniform(2, 3)), "weight"),
    (lambda: Superposition(1.0, Uniform(0, 1), Uniform(2, 3)), "weight"),
    (lambda: Superposition(float("nan"), Uniform(0, 1), Uniform(2, 3)), "weight"),
    (lambda: Superposition(0.5, Uniform(0, 1), Wigner(2, 3)), "one family"),
])
def test_bad_parameters_raise_symfall_error(make, needle):
    with pytest.raises(SymfallError, match=needle):
        make()


@pytest.mark.parametrize("s", SUPERPOSITIONS, ids=_ids)
def test_mixture_dict_round_trip(s):
    d = s.to_dict()
    assert set(d) == {"family", "weight", "components"}
    assert d["family"] in FAMILIES and len(d["components"]) == 2
    keys = {"a", "b", "mode"} if s.family == "triangular" else {"a", "b"}
    assert all(set(c) == keys for c in d["components"])
    back = superposition_from_dict({**d, "mean": 1.0, "k2": 3.0})  # extra keys are ignored
    assert back == s


@pytest.mark.parametrize("bad, needle", [
    ({"family": "cauchy", "weight": 0.5, "components": [{"a": 0, "b": 1}] * 2}, "unknown"),
    ({"family": "uniform", "weight": 1.5, "components": [{"a": 0, "b": 1}] * 2}, "weight"),
    ({"family": "uniform", "weight": 0.5, "components": [{"a": 0, "b": 1}]}, "two"),
    ({"family": "uniform", "weight": 0.5, "components": [{"a": 1, "b": 0}, {"a": 0, "b": 1}]}, "a < b"),
    ({"family": "triangular", "weight": 0.5,
      "components": [{"a": 0, "b": 1}, {"a": 0, "b": 1, "mode": 0.5}]}, "mode"),
    ({"family": "triangular", "weight": 0.5,
      "components": [{"a": 0, "b": 1, "mode": 3}, {"a": 0, "b": 1, "mode": 0.5}]}, "mode"),
    ({"family": "wigner", "weight": 0.5, "components": [{"a": 0, "b": None}, {"a": 0, "b": 1}]}, "number"),
    ({"weight": 0.5, "components": []}, "family"),
    ([1, 2], "object"),
])
def test_superposition_from_dict_rejects_bad_mixtures(bad, needle):
    with pytest.raises(SymfallError, match=needle):
        superposition_from_dict(bad)


def test_transform_uniforms_rejects_bad_shapes():
    with pytest.raises(SymfallError, match="shape"):
        transform_uniforms(np.zeros((4, 2)), 0.5, "uniform", [Uniform(0, 1), Uniform(2, 3)])
    with pytest.raises(SymfallError, match="unknown"):
        transform_uniforms(np.zeros((4, 3)), 0.5, "gauss", [Uniform(0, 1), Uniform(2, 3)])
