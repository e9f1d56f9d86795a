"""symfall.SoftLasso: scikit-learn's conventions (parameters, fit returns self, fitted attributes,
not fitted before fit), the inputs (arrays, pandas, a path, positions, trim), the statsmodels-style
summary with bootstrap intervals, seeded simulation, the figure and save()."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import symfall
from symfall.errors import SymfallError

PAPER_TERMS = ["v", "ddv", "v*ddv", "ddv^2"]


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


# ---- scikit-learn's conventions ---------------------------------------------------------------
def test_fit_returns_self_and_sets_the_fitted_attributes(bench):
    t, v = bench
    est = symfall.SoftLasso(terms="paper", alpha=0.0)
    assert _quiet(est.fit, v, t) is est
    assert list(est.coef_) == PAPER_TERMS and est.coef_["ddv^2"] == 1.0
    assert set(est.params_) == {"vbar", "sigma2", "lam", "omega2", "c", "d", "k2"}
    assert isinstance(est.model_, symfall.Model)
    assert est.params_ == {k: est.model_.params[k] for k in est.params_}
    assert est.parts_ == est.model_.parts and est.diagnostics_ == est.model_.diagnostics
    assert est.admissible_ is est.model_.admissible is True
    assert est.n_samples_ == v.size and est.series_.n == v.size
    assert est.params_["vbar"] == pytest.approx(v[1:-1].mean(), rel=1e-12)


def test_before_fit_every_result_is_a_not_fitted_error():
    est = symfall.SoftLasso()
    assert not hasattr(est, "coef_")
    with pytest.raises(symfall.NotFittedError, match="not fitted"):
        est.params_
    for call in (est.summary, lambda: est.simulate(10, seed=1), est.plot,
                 lambda: est.save("x.json")):
        with pytest.raises(symfall.NotFittedError):
            call()
    assert issubclass(symfall.NotFittedError, SymfallError)
    assert issubclass(symfall.NotFittedError, AttributeError)


def test_get_params_and_set_params_round_trip():
    est = symfall.SoftLasso(alpha=0.25, smooth="auto", trim="auto", constraint="soft-lasso")
    params = est.get_params()
    assert params["alpha"] == 0.25 and params["trim"] == "auto" and params["terms"] == "paper"
    assert symfall.SoftLasso(**params).get_params() == params
    other = symfall.SoftLasso()
    assert other.set_params(**params) is other and other.get_params() == params
    assert repr(est).startswith("SoftLasso(") and "alpha=0.25" in repr(est)
    assert "terms=" not in repr(est)  # defaults are not shown
    with pytest.raises(SymfallError, match="no parameter 'alpa'"):
        est.set_params(alpa=1)


def test_constructor_validates_nothing_and_fit_refuses_bad_parameters(bench):
    t, v = bench
    est = symfall.SoftLasso(terms="some")  # stored as given, as scikit-learn requires
    assert est.terms == "some"
    with pytest.raises(SymfallError, match="unknown term set"):
        est.fit(v, t)


# ---- inputs -------------------------------------------------------------------------------------
def test_arrays_dt_pandas_and_a_dataframe_give_the_same_fit(bench, fitted):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    want = fitted.coef_
    by_dt = _quiet(symfall.SoftLasso(alpha=0.0).fit, v, dt=dt)
    series = _quiet(symfall.SoftLasso(alpha=0.0).fit, pd.Series(v, name="v_cm_s"),  # names:
                    pd.Series(t, name="time_ms"), unit="cm/s")  # labels, never units
    frame = pd.DataFrame({"drop": 1, "t": t, "v [cm/s]": v})
    by_frame = _quiet(symfall.SoftLasso(alpha=0.0).fit, frame, t="t", v="v [cm/s]",
                      groups="drop")
    default_frame = _quiet(symfall.SoftLasso(alpha=0.0).fit, frame)  # t and v chosen by default
    for est in (by_dt, series, by_frame, default_frame):
        np.testing.assert_allclose(list(est.coef_.values()), list(want.values()), rtol=1e-6)
    assert series.velocity_unit_ == by_frame.velocity_unit_ == "cm/s"
    assert by_frame.series_.groups == ("1",)
    assert by_frame.model_.data["columns"]["velocity"] == "v [cm/s]"


@pytest.mark.filterwarnings("ignore:.*stationary")
def test_a_dataframe_of_drops_fits_each_drop_as_its_own_trajectory(bench):
    import pandas as pd
    t, v = bench
    half = v.size // 2
    frame = pd.DataFrame({"t": np.r_[t[:half], t[:half]], "v": v, "drop": np.repeat([7, 8], half)})
    est = _quiet(symfall.SoftLasso(alpha=0.0).fit, frame, t="t", v="v", groups="drop")
    assert est.series_.groups == ("7", "8")
    assert est.model_.fit["rows"] == v.size - 4  # two trajectories, two rows lost in each
    with pytest.warns(UserWarning, match="taking column 'drop' as the group"):
        restarted = symfall.SoftLasso(alpha=0.0).fit(frame)
    assert restarted.coef_ == est.coef_


def test_positions_in_pixels_against_frames_give_the_velocity_in_cm_per_s(bench):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    y_px = -np.cumsum(v) * dt / 0.0125  # image y pointing up, one pixel 0.0125 cm
    frame = pd.DataFrame({"frame": np.arange(v.size), "y_px": y_px})
    est = _quiet(symfall.SoftLasso(alpha=0.0).fit, frame, t="frame", v="y_px", position=True,
                 scale="0.0125cm", fps=1 / dt)
    assert est.velocity_unit_ == "cm/s" and est.series_.sign == "flipped"
    # the central difference of the cumulated sum is the mean of two neighbouring velocities
    np.testing.assert_allclose(est.series_.v, 0.5 * (v[1:-1] + v[2:]), rtol=1e-9, atol=1e-9)
    with pytest.raises(SymfallError, match="no length unit"):
        symfall.SoftLasso().fit(y_px, t, position=True)


def test_a_tracker_file_of_positions_reads_as_the_same_dataframe(bench, tmp_path):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    y = np.cumsum(v) * dt / 0.0125
    path = tmp_path / "tracker.csv"
    rows = [f"{k},{float(a)!r}" for k, a in enumerate(y)]
    path.write_text("\n".join(["mass A", "frame,y", *rows]) + "\n")
    opts = dict(v="y", position=True, scale="0.0125cm", fps=1 / dt)
    from_file = _quiet(symfall.SoftLasso(alpha=0.0).fit, path, t="frame", **opts)
    frame = pd.DataFrame({"frame": np.arange(y.size), "y": y}).set_index("frame")
    from_frame = _quiet(symfall.SoftLasso(alpha=0.0).fit, frame, **opts)  # a named index is a column
    assert from_file.velocity_unit_ == from_frame.velocity_unit_ == "cm/s"
    np.testing.assert_allclose(from_file.series_.v, from_frame.series_.v, rtol=1e-12)
    assert from_file.coef_ == pytest.approx(from_frame.coef_, rel=1e-9)


def test_trim_drops_the_start_of_each_trajectory(bench):
    t, v = bench
    labels = np.repeat(["a", "b"], v.size // 2)
    tt = np.r_[t[: v.size // 2], t[: v.size // 2]]
    est = _quiet(symfall.SoftLasso(alpha=0.0, trim=1.0).fit, v, tt, groups=labels)
    dt = float(np.median(np.diff(t)))
    per_group = int(round(1.0 / dt))
    assert est.n_samples_ == v.size - 2 * per_group
    assert [g["dropped_samples"] for g in est.series_.input["trim"]["groups"]] == [per_group] * 2


def test_symfall_fit_takes_a_path_arrays_or_a_dataframe(bench, fitted, csv_file):
    t, v = bench
    dt = float(np.median(np.diff(t)))
    models = [_quiet(symfall.fit, t, v, terms="paper", alpha=0.0),
              _quiet(symfall.fit, v, dt=dt, terms="paper", alpha=0.0),
              _quiet(symfall.fit, csv_file, terms="paper", alpha=0.0),
              _quiet(symfall.fit, {"t": t, "v": v}, terms="paper", alpha=0.0)]
    try:
        import pandas as pd
    except ImportError:  # the arrays, file and mapping cases still run
        pd = None
    if pd is not None:
        models.append(_quiet(symfall.fit, pd.DataFrame({"time": t, "velocity": v}),
                             terms="paper", alpha=0.0))
    for m in models:
        got = [m.fit["coefficients"][k] for k in PAPER_TERMS]
        np.testing.assert_allclose(got, list(fitted.coef_.values()), rtol=1e-6)
    assert models[2].data["path"] == str(csv_file)
    for bad in (None, 3.0, object(), np.zeros((4, 4))):
        with pytest.raises(SymfallError):
            symfall.fit(bad)
    with pytest.raises(SymfallError, match="give the time"):
        symfall.fit(v)
    with pytest.raises(SymfallError, match="name the columns"):
        symfall.fit(csv_file, v)


# ---- results ------------------------------------------------------------------------------------
def test_summary_is_a_table_of_the_terms_and_parameters(fitted):
    text = fitted.summary()
    assert text.splitlines()[0].strip() == "SoftLasso results"
    for term in fitted.coef_:
        assert any(line.split()[:1] == [term] for line in text.splitlines()), term
    for name in ("vbar", "omega2", "k2", "ω²", "λ", "cm/s", "(cm/s)²", "1/step²"):
        assert name in text
    assert "[0.025" in text and "Admissible:" in text
    assert max(len(line) for line in text.splitlines()) <= 80


def test_bootstrap_intervals_contain_the_estimates_and_are_seeded(fitted):
    a = fitted.intervals(replicates=60, seed=3)
    assert a == fitted.intervals(replicates=60, seed=3)
    assert a != fitted.intervals(replicates=60, seed=4)
    for name in ("beta6", "beta3", "beta1", "omega2", "c", "d"):
        row = a["rows"][name]
        assert row["lo"] <= row["estimate"] <= row["hi"], (name, row)
    assert a["rows"]["omega2"]["estimate"] == fitted.params_["omega2"]
    text = fitted.summary(ci=True, replicates=60, seed=3)
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line.strip()}
    assert rows["omega2"][4:6] == [f"{a['rows']['omega2'][k]:.5g}" for k in ("lo", "hi")]
    for term in ("v", "ddv", "v*ddv"):  # term, coef, β label, β, β's interval, s.e.
        beta, lo, hi = (float(x) for x in rows[term][3:6])
        assert lo <= beta <= hi, rows[term]
    assert "moving-block bootstrap" in text


def test_simulate_is_reproducible_with_the_seed(fitted):
    a = fitted.simulate(300, seed=5, backend="python")
    assert a.shape == (300,) and np.all(np.isfinite(a))
    np.testing.assert_array_equal(a, fitted.simulate(300, seed=5, backend="python"))
    assert not np.array_equal(a, fitted.simulate(300, seed=6, backend="python"))
    many = fitted.simulate(50, seed=5, trajectories=3, family="wigner", backend="python")
    assert many.shape == (3, 50)
    # the same numbers as matching the mixture by hand and calling symfall.simulate
    model = symfall.mixture_for_model(fitted.model_, "uniform")
    np.testing.assert_array_equal(a, symfall.simulate(model, steps=300, seed=5, backend="python"))
    rot = fitted.simulate(50, seed=5, superposition="rule-of-thumb", backend="python")
    assert fitted.matched("uniform", "rule-of-thumb").mixture["source"] == "rule-of-thumb"
    assert rot.shape == (50,)
    with pytest.raises(SymfallError, match="unknown superposition"):
        fitted.simulate(10, seed=1, superposition="by-eye")


def test_plot_returns_a_matplotlib_figure(fitted, monkeypatch):
    from matplotlib.figure import Figure

    fig = fitted.plot(steps=400, seed=1)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert fig.axes[1].get_lines()[0].get_xdata().size == 400

    def no_simulation(*args, **kwargs):
        raise SymfallError("no admissible epsilon")

    monkeypatch.setattr(fitted, "simulate", no_simulation)
    fallback = fitted.plot()  # the data and the fitted curve, saying why there is no simulation
    assert isinstance(fallback, Figure) and len(fallback.axes) == 2
    assert "no simulation: no admissible epsilon" in fallback.get_suptitle()


def test_save_writes_a_model_file_and_never_destroys_a_users_file(fitted, tmp_path, csv_file):
    out = tmp_path / "model.json"
    fitted.save(out)
    assert symfall.load_model(out).fit["coefficients"] == fitted.model_.fit["coefficients"]
    fitted.save(out)  # replacing a model file is fine
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    with pytest.raises(SymfallError, match="not a symfall model file"):
        fitted.save(notes)
    assert notes.read_text() == "my notes\n"
    fitted.save(notes, overwrite=True)
    assert json.loads(notes.read_text())["schema"] == "symfall.model/1"
    from_file = _quiet(symfall.SoftLasso(alpha=0.0).fit, csv_file)
    before = csv_file.read_bytes()
    with pytest.raises(SymfallError, match="input"):
        from_file.save(csv_file, overwrite=True)  # the data it was fitted to: as the CLI refuses
    assert csv_file.read_bytes() == before
    with pytest.raises(SymfallError, match="directory"):
        fitted.save(tmp_path)
    simulable = tmp_path / "with-mixture.json"
    fitted.save(simulable, family="wigner")
    loaded = symfall.load_model(simulable)
    assert loaded.mixture["family"] == "wigner"
    assert symfall.simulate(loaded, steps=5, seed=1, backend="python").shape == (5,)
