"""symfall.SoftLasso: scikit-learn's conventions (parameters read from FitOptions, fit returns
self, fitted attributes, not fitted before fit), the inputs in the command line's vocabulary
(arrays, pandas, a path, positions, trim, trackpy's mpp), the statsmodels-style results
(params_, conf_int(), summary() with intervals), seeded simulation, the figure and save()."""

from __future__ import annotations

import json
import math
import warnings
from html.parser import HTMLParser

import numpy as np
import pytest

import symfall
from symfall.errors import SymfallError

PAPER_TERMS = ["v", "ddv", "v*ddv", "ddv^2"]


def _series_helper(name: str):
    """A helper module of tests/series (its fixtures' generators), imported from there."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "series" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


# ---- scikit-learn's conventions ---------------------------------------------------------------
def test_fit_returns_self_and_sets_the_fitted_attributes(bench):
    t, v = bench
    est = symfall.SoftLasso()
    assert _quiet(est.fit, t, v) is est
    assert list(est.coef_) == PAPER_TERMS and est.coef_["ddv^2"] == 1.0
    params = est.params_
    keys = set(params.index) if hasattr(params, "index") else set(params)
    assert keys == {"vbar", "sigma2", "lam", "omega2", "c", "d", "k2", "epsilon"}
    assert isinstance(est.model_, symfall.Model)
    assert params.dtype == np.float64  # numbers, as statsmodels' params are
    for k in keys:  # NaN where the model has no value (c and d on the admissible boundary)
        want = est.model_.params[k]
        assert (math.isnan(params[k]) if want is None else params[k] == want), k
    assert est.tracking_noise_["method"] == "estimated" and est.intervals_["omega2"]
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
    est = symfall.SoftLasso(alpha=0.25, tracking_noise="0.3px", constraint="none")
    params = est.get_params()
    assert params["alpha"] == 0.25 and params["tracking_noise"] == "0.3px"
    assert params["terms"] == "paper"
    import inspect
    from symfall.learning.options import FitOptions
    sig = inspect.signature(symfall.SoftLasso)
    assert list(sig.parameters) == list(FitOptions.names())  # the defaults are written once
    assert all(sig.parameters[k].default == getattr(FitOptions(), k) for k in sig.parameters)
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
        est.fit(t, v)


# ---- inputs -------------------------------------------------------------------------------------
def test_arrays_dt_pandas_and_a_dataframe_give_the_same_fit(bench, fitted):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    want = fitted.coef_
    by_dt = _quiet(symfall.SoftLasso().fit, v, dt=dt, unit="cm/s")
    series = _quiet(symfall.SoftLasso().fit, pd.Series(t, name="time_ms"),  # names: labels,
                    pd.Series(v, name="v_cm_s"), unit="cm/s")  # never units
    frame = pd.DataFrame({"drop": 1, "t": t, "v [cm/s]": v})
    by_frame = _quiet(symfall.SoftLasso().fit, frame, time_col="t", velocity_col="v [cm/s]",
                      group_col="drop")
    default_frame = _quiet(symfall.SoftLasso().fit, frame)  # t and v chosen by default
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
    est = _quiet(symfall.SoftLasso().fit, frame, time_col="t", velocity_col="v",
                 group_col="drop")
    assert est.series_.groups == ("7", "8")
    assert est.model_.fit["rows"] == v.size - 4  # two trajectories, two rows lost in each
    with pytest.warns(UserWarning, match="taking column 'drop' as the group"):
        restarted = symfall.SoftLasso().fit(frame)
    assert restarted.coef_ == est.coef_


def test_positions_in_pixels_against_frames_give_the_velocity_in_cm_per_s(bench):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    y_px = -np.cumsum(v) * dt / 0.0125  # image y pointing up, one pixel 0.0125 cm
    frame = pd.DataFrame({"frame": np.arange(v.size), "y_px": y_px})
    est = _quiet(symfall.SoftLasso().fit, frame, time_col="frame", position_col="y_px",
                 scale="0.0125cm", fps=1 / dt)
    assert est.velocity_unit_ == "cm/s" and est.series_.sign == "flipped"
    # the central difference of the cumulated sum is the mean of two neighbouring velocities
    np.testing.assert_allclose(est.series_.v, 0.5 * (v[1:-1] + v[2:]), rtol=1e-9, atol=1e-9)
    with pytest.raises(SymfallError, match="no length unit"):
        symfall.SoftLasso().fit(t, y_px, position=True)


def test_a_tracker_file_of_positions_reads_as_the_same_dataframe(bench, tmp_path):
    import pandas as pd
    t, v = bench
    dt = float(np.median(np.diff(t)))
    y = np.cumsum(v) * dt / 0.0125
    path = tmp_path / "tracker.csv"
    rows = [f"{k},{float(a)!r}" for k, a in enumerate(y)]
    path.write_text("\n".join(["mass A", "frame,y", *rows]) + "\n")
    opts = dict(position_col="y", scale="0.0125cm", fps=1 / dt)
    from_file = _quiet(symfall.SoftLasso().fit, path, time_col="frame", **opts)
    frame = pd.DataFrame({"frame": np.arange(y.size), "y": y}).set_index("frame")
    from_frame = _quiet(symfall.SoftLasso().fit, frame, **opts)  # a named index is a column
    assert from_file.velocity_unit_ == from_frame.velocity_unit_ == "cm/s"
    np.testing.assert_allclose(from_file.series_.v, from_frame.series_.v, rtol=1e-12)
    assert from_file.coef_ == pytest.approx(from_frame.coef_, rel=1e-9)


def test_trim_drops_the_start_of_each_trajectory(bench):
    t, v = bench
    labels = np.repeat(["a", "b"], v.size // 2)
    tt = np.r_[t[: v.size // 2], t[: v.size // 2]]
    est = _quiet(symfall.SoftLasso().fit, tt, v, groups=labels, trim=1.0)
    dt = float(np.median(np.diff(t)))
    per_group = int(round(1.0 / dt))
    assert est.n_samples_ == v.size - 2 * per_group
    assert [g["dropped_samples"] for g in est.series_.input["trim"]["groups"]] == [per_group] * 2


def test_symfall_fit_takes_a_path_arrays_or_a_dataframe(bench, fitted, csv_file):
    t, v = bench
    dt = float(np.median(np.diff(t)))
    models = [_quiet(symfall.fit, t, v),
              _quiet(symfall.fit, v, dt=dt),
              _quiet(symfall.fit, csv_file),
              _quiet(symfall.fit, {"t": t, "v": v})]
    try:
        import pandas as pd
    except ImportError:  # the arrays, file and mapping cases still run
        pd = None
    if pd is not None:
        models.append(_quiet(symfall.fit, pd.DataFrame({"time": t, "velocity": v})))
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


def test_a_series_read_already_fits_as_it_was_read(fitted, csv_file):
    """symfall.fit(read_series(path)) is symfall.fit(path); trim still applies to it, and a
    reading option, which it cannot take any more, is refused in one line."""
    series = symfall.read_series(csv_file)
    m = _quiet(symfall.fit, series)
    got = [m.fit["coefficients"][k] for k in PAPER_TERMS]
    np.testing.assert_allclose(got, list(fitted.coef_.values()), rtol=1e-6)
    assert m.data["path"] == str(csv_file) and m.data["sha256"] == series.sha256
    trimmed = _quiet(symfall.SoftLasso(replicates=0).fit, series, trim=1.0)
    assert trimmed.n_samples_ == series.n - 50  # 1 s at dt = 0.02 s
    for bad in ({"fps": 50}, {"velocity_col": "v"}, {"dt": 0.02}, {"position": True}):
        with pytest.raises(SymfallError, match="read already"):
            symfall.SoftLasso().fit(series, **bad)


# ---- results ------------------------------------------------------------------------------------
def test_summary_is_a_table_of_the_terms_and_parameters(fitted):
    summary = fitted.summary()
    text = summary.as_text()
    assert str(summary) == text and summary._repr_html_() == summary.as_html()
    assert "&lt;" not in text
    assert text.splitlines()[0].strip() == "SoftLasso results"
    for term in fitted.coef_:
        assert any(line.split()[:1] == [term] for line in text.splitlines()), term
    for name in ("vbar", "omega2", "k2", "ω²", "λ", "cm/s", "(cm/s)²", "1/step²"):
        assert name in text
    assert "[0.025" in text and "Admissible:" in text
    assert max(len(line) for line in text.splitlines()) <= 80


class _Tables(HTMLParser):
    """The tables of an HTML text: each a list of rows of cell texts, with its caption."""

    def __init__(self):
        super().__init__()
        self.tables, self.captions, self._cell, self._in_caption = [], [], None, False

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            assert dict(attrs).get("class") == "simpletable"
            self.tables.append([])
            self.captions.append("")
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = ""
        elif tag == "caption":
            self._in_caption = True

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append(self._cell)
            self._cell = None
        elif tag == "caption":
            self._in_caption = False

    def handle_data(self, data):
        if self._in_caption:
            self.captions[-1] += data
        elif self._cell is not None:
            self._cell += data


def test_summary_as_html_is_tables_of_the_text_blocks_as_statsmodels_writes_them(fitted):
    summary = fitted.summary()
    page, text = summary.as_html(), summary.as_text()
    assert "<pre" not in page and summary._repr_html_() == page
    parsed = _Tables()
    parsed.feed(page)
    top, headline, *rest = parsed.tables
    assert len(rest) >= 2  # (the noise), the coefficients, the parameters
    assert ["Samples:", str(fitted.n_samples_)] == top[0][2:]
    assert parsed.captions[1].startswith("The model the data determine")
    assert headline[0] == ["quantity", "estimate", "95 % interval", "determined"]
    eps = next(row for row in headline if row[0] == "ε")
    lo, hi = fitted.intervals_["epsilon"]
    assert eps[2] == f"[{lo:.4g}, {hi:.4g}]"
    params = rest[-1]
    assert [row[0] for row in params[1:]] == list(fitted.params_.index)
    for row in params[1:]:  # the same numbers as the text table's row
        line = next(x for x in text.splitlines() if x.split()[:1] == [row[0]])
        assert line.split()[:3] == [c for c in row[:3] if c], row
    assert "Notes:" in page and "[1] The equation is normalised" in page


def test_summary_headline_is_the_one_symfall_show_prints(fitted):
    from symfall.model.headline import headline_rows

    text, show = fitted.summary().as_text(), fitted.model_.summary()
    rows = headline_rows(fitted.model_.to_dict())
    assert {"vbar", "epsilon", "s", "omega2", "k2", "noise_sigma"} <= {r.key for r in rows}
    for row in rows:  # each quantity, with its estimate and interval, in both
        for out in (text, show):
            line = next(x for x in out.splitlines() if x.split()[:1] == row.symbol.split()[:1]
                        and row.estimate in x)
            assert row.interval in line, (row, line)
    assert show.splitlines()[2].startswith("headline   The model the data determine")


def test_intervals_contain_the_estimates_are_seeded_and_read_as_statsmodels_does(bench):
    t, v = bench
    a = _quiet(symfall.SoftLasso(seed=3, replicates=60).fit, t, v, unit="cm/s")
    b = _quiet(symfall.SoftLasso(seed=3, replicates=60).fit, t, v, unit="cm/s")
    c = _quiet(symfall.SoftLasso(seed=4, replicates=60).fit, t, v, unit="cm/s")
    assert a.intervals_ == b.intervals_ == c.intervals_  # the likelihood's: no random draw
    paper = [m.model_.extra["estimators"]["paper"]["intervals"] for m in (a, b, c)]
    assert paper[0] == paper[1] and paper[0]["omega2"] != paper[2]["omega2"]  # a bootstrap
    for name in ("epsilon", "s", "lam", "phi1", "phi2", "sigma_u2"):
        lo, hi = a.intervals_[name]
        assert lo <= a.model_.params[name] <= hi, name
    ci = a.conf_int()
    if hasattr(ci, "loc"):
        assert list(ci.columns) == ["lower", "upper"]
        assert ci.loc["epsilon", "lower"] == pytest.approx(a.intervals_["epsilon"][0],
                                                           rel=1e-12)
        wide = a.conf_int(alpha=0.01)
        assert wide.loc["epsilon", "lower"] <= ci.loc["epsilon", "lower"]
    rows = {line.split()[0]: line.split() for line in str(a.summary()).splitlines() if line.strip()}
    assert rows["epsilon"][4:6] == [f"{x:.5g}" for x in a.intervals_["epsilon"]]
    with pytest.raises(SymfallError, match="alpha"):
        a.conf_int(alpha=2.0)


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
    from_file = _quiet(symfall.SoftLasso().fit, csv_file)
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


def test_trackpys_own_dataframe_and_names_fit_with_no_hand_editing():
    """tp.link's output (frame, x, y, particle, …: three drops tracked in one video) with
    trackpy's ``mpp`` (microns per pixel) and ``fps``: positions, frames and the three drops are
    found by themselves, the velocity in µm/s is the known one (the mean telescopes, 10 µm/s)."""
    import pandas as pd

    tv = _series_helper("_trackpy_video")
    df = pd.read_csv(tv.FILE, index_col=0)
    est = _quiet(symfall.SoftLasso(replicates=0).fit, df, mpp=tv.SCALE_CM * 1e4, fps=tv.FPS)
    assert est.series_.groups == ("0", "1", "2") and est.velocity_unit_ == "um/s"
    assert est.series_.input["position_column"] == "y"
    for seg, truth in zip(est.series_.segments(), tv.truth()):
        assert abs(np.mean(est.series_.v[seg]) - 1e4 * truth.mean()) < 10.0
    frame = est.velocity_frame()
    if hasattr(frame, "index"):
        assert list(frame.index.names) == ["group", "t"] and {"v", "position"} <= set(frame)
    with pytest.raises(SymfallError, match="--mpp .* or --scale .*not both"):
        symfall.SoftLasso().fit(df, mpp=1.0, scale="1um", fps=tv.FPS)
    with pytest.raises(SymfallError, match="unknown reading option 'tim_col'"):
        symfall.SoftLasso().fit(df, tim_col="frame")
