"""The chain's forward–backward in C (csrc/label_hmm.c) against the numpy reference, and the
reference taking over where no compiler works."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.series import label_hmm
from symfall.series.label_hmm import forward_backward

pytestmark = pytest.mark.skipif(label_hmm._c_library() is None, reason="no working C compiler")


def _emissions(t_len: int, seed: int) -> np.ndarray:
    """Log emissions with stretches where one label is all but impossible (e^-700): the scaled
    recursions' rescaling and floors are exercised, not only the easy middle."""
    rng = np.random.default_rng(seed)
    log_e = 3 * rng.normal(size=(2, t_len))
    if t_len > 400:
        log_e[:, 100:300] = [[0.0], [-700.0]]
        log_e[:, t_len - 300:t_len - 100] = [[-700.0], [0.0]]
    return log_e


@pytest.mark.parametrize("t_len", [2, 3, 64, 5000, 200_000])
@pytest.mark.parametrize("p, q", [(0.01, 0.03), (1e-9, 1e-9), (0.5, 0.7), (0.999, 0.2)])
def test_c_equals_the_numpy_reference(t_len, p, q):
    log_e = _emissions(t_len, seed=t_len)
    g_c, x_c, l_c = forward_backward(log_e, p, q)
    g_n, x_n, l_n = forward_backward(log_e, p, q, compiled=False)
    # both are the same recursions in doubles; the numpy one multiplies in another order (prefix
    # products): γ agrees to a few ulps per 1e5 steps.  ℓ is a sum of T per-sample maxima and T
    # logs, added in another order on each side: its rounding is about √T ulps of the sum of
    # the terms' sizes (a random walk of T roundings), four times that allowed
    np.testing.assert_allclose(g_c, g_n, rtol=0, atol=1e-13)
    np.testing.assert_allclose(x_c, x_n, rtol=1e-11, atol=1e-12)
    size = float(np.abs(log_e.max(axis=0)).sum()) + abs(l_n)
    assert abs(l_c - l_n) <= 4 * np.sqrt(t_len) * np.finfo(float).eps * size
    assert x_c.sum() == pytest.approx(t_len - 1, rel=1e-12)


def test_the_reference_takes_over_without_a_compiler(monkeypatch, tmp_path):
    log_e = _emissions(1000, seed=1)
    want = forward_backward(log_e, 0.02, 0.05, compiled=False)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # nothing cached to load
    label_hmm._c_library.cache_clear()
    try:
        assert label_hmm._c_library() is None
        got = forward_backward(log_e, 0.02, 0.05)
    finally:
        label_hmm._c_library.cache_clear()
    np.testing.assert_array_equal(got[0], want[0])
    assert got[2] == want[2]
