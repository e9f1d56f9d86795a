"""The ε solver to full precision against mpmath (docs/paper.md §3), and its exact admissibility.

The oracle is the printed cubic (2 − w − ελ)(w + ελ)ε − w²k² (w = ω², or ω²/2 for the consistent
discretisation), typed in here and solved by ``mpmath.polyroots`` at 50 digits from the exact
binary values of the inputs; the solver works from the derived polynomial, 8 times this cubic.
"""

import math
from fractions import Fraction

import mpmath
import pytest
from hypothesis import assume, example, given, settings, strategies as st

from symfall.cli import main
from symfall.symbolic import realroots
from symfall.symbolic.epsilon import polynomial_coefficients, solve_epsilon, spectral_radius

mpmath.mp.dps = 50


def _w(omega2, disc):
    return mpmath.mpf(omega2) if disc == "paper" else mpmath.mpf(omega2) / 2


def mp_roots(omega2, lam, k2, disc):
    """(real roots ascending, all roots) of the printed cubic at 50 digits."""
    with mpmath.workdps(80):
        w, lam, k2 = _w(omega2, disc), mpmath.mpf(lam), mpmath.mpf(k2)
        if lam == 0:
            r = w * k2 / (2 - w)
            return [r], [r]
        coeffs = [-w * w * k2, w * (2 - w), 2 * lam * (1 - w), -lam * lam]  # ascending
        roots = mpmath.polyroots(coeffs, maxsteps=500, extraprec=400, asc=True)
        # polish on the cubic itself (polyroots' accuracy is relative to the largest root)
        roots = [mpmath.findroot(lambda e: _horner(coeffs, e), r, verify=False) for r in roots]
        real = sorted(mpmath.re(r) for r in roots if abs(mpmath.im(r)) <= mpmath.mpf(10) ** -35 * abs(r))
        assert all(abs(_horner(coeffs, r)) <= mpmath.mpf(10) ** -45 * _horner([abs(c) for c in coeffs], abs(r))
                   for r in roots)  # the oracle's own check: 45 correct digits
        return [+r for r in real], [+r for r in roots]


def _horner(ascending, x):
    value = 0
    for c in reversed(ascending):
        value = value * x + c
    return value


def mp_admissible(eps, omega2, lam, disc):
    s = _w(omega2, disc) + eps * mpmath.mpf(lam)
    return bool(eps > 0 and 0 < s < 2)


def mp_spectral_radius(eps, omega2, lam, disc):
    a = 1 - _w(omega2, disc) - eps * mpmath.mpf(lam)
    phi1, phi2 = 2 * a / (1 + eps), -(1 - eps) / (1 + eps)
    disc_ = mpmath.sqrt(mpmath.mpc(phi1 * phi1 + 4 * phi2))
    return max(abs((phi1 + disc_) / 2), abs((phi1 - disc_) / 2))


def well_separated(roots, rel=1e-8):
    """No two roots (complex included) within ``rel`` of each other, and no complex root with a
    tiny imaginary part: the real-root count is then well posed in double precision."""
    for i, a in enumerate(roots):
        if 0 < abs(mpmath.im(a)) <= 1e-8 * abs(a):
            return False
        for b in roots[i + 1:]:
            if abs(a - b) <= rel * max(abs(a), abs(b)):
                return False
    return True


omega2s = st.one_of(st.floats(1e-12, 2 - 1e-12),
                    st.floats(-12, 0).map(lambda x: 10.0 ** x),          # log-uniform to 1e-12
                    st.floats(-12, 0).map(lambda x: 2 - 10.0 ** x))      # near 2
lams = st.one_of(st.just(0.0), st.just(1e-16), st.floats(1e-16, 10.0),
                 st.floats(-16, 1).map(lambda x: 10.0 ** x))
k2s = st.floats(-3, 3).map(lambda x: 10.0 ** x)
discs = st.sampled_from(["paper", "consistent"])


@settings(max_examples=400, deadline=None)
@given(omega2s, lams, k2s, discs)
@example(0.5, 1e-16, 1.3, "paper")
@example(0.5, 1e-15, 1.3, "paper")
@example(0.5, 1e-18, 1.3, "paper")
@example(2 - 1e-12, 0.0, 1.0, "paper")
@example(2 - 1e-12, 1e-16, 1.0, "paper")
@example(1e-12, 10.0, 1e-3, "paper")
@example(2 - 1e-12, 10.0, 1e3, "consistent")
def test_every_real_root_to_1e_12_and_admissibility_as_in_mpmath(omega2, lam, k2, disc):
    real, every = mp_roots(omega2, lam, k2, disc)
    assume(well_separated(every))
    sol = solve_epsilon(omega2, lam, k2, disc)
    assert len(sol.roots) == len(real), (sol.roots, real)
    for got, exact in zip(sol.roots, real):
        assert abs(got - exact) <= 1e-12 * abs(exact), (got, exact)
    expected = tuple(mp_admissible(r, omega2, lam, disc) for r in real)
    assert sol.admissible == expected
    rho = [mp_spectral_radius(r, omega2, lam, disc) for r in real]
    for i, ok in enumerate(expected):
        if ok:  # the reported ρ of an admissible root: its gap 1 − ρ to a relative 1e-7
            # (√ε-type sensitivity where the AR(2) roots turn complex: ~1e-8 from ε's rounding)
            gap = 1 - rho[i]
            assert abs((1 - sol.spectral_radius[i]) - gap) <= 1e-7 * gap + 4 * 2.0 ** -53
    admissible = [i for i, ok in enumerate(expected) if ok]
    if admissible:
        gaps = sorted((1 - rho[i] for i in admissible), reverse=True)
        assume(len(gaps) == 1 or gaps[1] < gaps[0] * (1 - 1e-9))  # no near-tie
        assert sol.selected_index == min(admissible, key=lambda i: rho[i])
    else:
        assert sol.selected is None


@settings(max_examples=200, deadline=None)
@given(omega2s, lams, k2s, discs)
def test_reported_rho_agrees_with_the_derived_ar2_form(omega2, lam, k2, disc):
    """ρ from the cancellation-free gap equals ρ of the derived (φ1, φ2), to 1e-7: where the
    AR(2) roots turn complex ρ depends on ε like √(ε − ε₀), and ε's rounding (1e-16) moves it by
    up to ~1e-8."""
    sol = solve_epsilon(omega2, lam, k2, disc)
    for r, ok, rho in zip(sol.roots, sol.admissible, sol.spectral_radius):
        if ok:
            assert rho == pytest.approx(spectral_radius(r, omega2, lam, disc), abs=1e-7)


def test_coefficients_are_the_derived_polynomial_rounded_once():
    """8 × the printed cubic, with 16ω² − 8ω⁴ = 8ω²(2 − ω²) free of cancellation near ω² = 2."""
    w = 2 - 2.0 ** -40
    c = polynomial_coefficients(w, 0.0, 1.0)
    assert c[1] == float(8 * Fraction(w) * (2 - Fraction(w)))
    assert c[2] == 0 and c[3] == 0


@pytest.mark.parametrize("lam", [0.0, 1e-300, 1e-18, 1e-17, 1e-16, 1e-15])
def test_small_lambda_selects_the_limit_root(lam):
    """λ → 0: the selected root tends to ω²k²/(2 − ω²) = 0.4333… (the linear ε equation)."""
    sol = solve_epsilon(0.5, lam, 1.3)
    assert sol.selected == pytest.approx(0.5 * 1.3 / 1.5, rel=1e-12)


def test_lambda_1e_16_exits_0(capsys):
    assert main(["epsilon", "--omega2", "0.5", "--lam", "1e-16", "--k2", "1.3"]) == 0
    out = capsys.readouterr().out
    assert "ε = 0.433333333333   spectral radius 0.628768   selected" in out
    assert main(["epsilon", "--omega2", "0.5", "--lam", "1e-18", "--k2", "1.3"]) == 0


def test_near_omega2_2_an_admissible_root_with_rho_rounding_to_1_is_selected():
    w = 2 - 1e-12
    sol = solve_epsilon(w, 0.0, 1.0)
    exact = Fraction(w) / (2 - Fraction(w))
    assert sol.selected == float(exact)  # the closed form, rounded once
    # ρ = 1 − 5e-25 rounds to 1; admissibility comes from ε > 0 and 0 < ω² < 2, not from ρ
    assert sol.admissible == (True,) and sol.spectral_radius[0] == 1.0
    assert 1 - mp_spectral_radius(mpmath.mpf(exact.numerator) / exact.denominator, w, 0.0,
                                  "paper") == pytest.approx(5e-25, rel=1e-6)


def test_small_negative_roots_are_not_merged():
    """Two roots of size ~1e-13 and ~5e-16 (ω² = 1e-12, λ = 10): all three are reported."""
    sol = solve_epsilon(1e-12, 10.0, 1e-3)
    assert len(sol.roots) == 3 and sol.roots[0] < 0 < sol.roots[1] < 1e-15


def test_realroots_brackets_and_compare():
    c = [Fraction(-6), Fraction(11), Fraction(-6), Fraction(1)]  # (x-1)(x-2)(x-3)
    brackets = realroots.real_root_brackets(c)
    roots = [b.lo if b.exact else realroots.shrink(c, b).lo for b in brackets]
    assert roots == pytest.approx([1, 2, 3], rel=1e-15)
    b = [realroots.shrink(c, x) for x in brackets]
    assert [realroots.compare_root(c, x, 2) for x in b] == [-1, 0, 1]
    assert realroots.real_root_brackets([Fraction(1), Fraction(0), Fraction(1)]) == []  # x² + 1
    assert math.isclose(realroots.shrink([Fraction(-2), 0, Fraction(1)],
                                         realroots.real_root_brackets([-2, 0, 1])[1]).hi,
                        math.sqrt(2), rel_tol=1e-15)
