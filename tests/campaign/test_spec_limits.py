"""The whole spec is checked before any work: every field's type, range, unit, 64-bit limit,
finiteness and length, and every name that becomes a file, with one line (exit status 2,
nothing written) for what a run, the table or a file system could not hold; and what the check
lets through can always be recorded, tabled, reported and named on disk."""

from __future__ import annotations

import math
import re
import string
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symfall.campaign.folder import record_bytes
from symfall.campaign.labels import LABEL_MAX, file_label, figure_name
from symfall.campaign.limits import INT64_MAX, MAX_NAME, MAX_TEXT, SETTING_RANGES
from symfall.campaign.products import _model_files, csv_bytes, parquet_bytes, table_rows
from symfall.campaign.report import campaign_markdown
from symfall.campaign.spec import READ_KEYS, SETTINGS, parse_runs
from symfall.cli import main
from symfall.errors import SymfallError


@pytest.fixture
def base(tmp_path) -> Path:
    """Two tiny data files (the check reads a file's bytes, not its numbers)."""
    (tmp_path / "a.csv").write_text("t,v\n0,1\n0.02,2\n")
    (tmp_path / "b.csv").write_text("t,v\n0,1\n0.02,3\n")
    return tmp_path


def _refused(base: Path, point: dict, words: str = "") -> str:
    with pytest.raises(SymfallError) as info:
        parse_runs([{"data": "a.csv", **point}], {}, base, "spec")
    line = str(info.value)
    assert "\n" not in line and len(line) < 600 and words in line, line
    return line


#: Each field of a run with the values it refuses (the type, the range, the unit, 64 bits,
#: finiteness, the length), and a word the line says.
BAD_FIELDS = {
    "steps": [0, 999, 10**10 + 1, 2**64, 1.5, True, "1000", -1],
    "burst_steps": [999, 10**8 + 1, 2**70, 0.5, None.__class__.__name__],
    "burst_runs": [1, 10_001, 2**64, False],
    "replicates": [-1, 5, 19, 100_001, 2**63, 20.0],
    "seed": [-1, 2**63, 2**64, 10**30, 1e3, "7"],
    "family": ["gaussian", 3, ["uniform"], ""],
    "fps": [0, -1, math.inf, math.nan, 10**400, "50", True],
    "max_gap": [0, -2, math.nan, 10**400, "x", False],
    "scale": ["3 parsecs", "0.3", 0.3, "-1cm", "x" * (MAX_TEXT + 1), math.nan, 10**400],
    "trim": ["soon", -1, math.nan, math.inf, 10**400, True],
    "tracking_noise": [-0.3, math.nan, math.inf, 10**400, "loud", "-1px", "nan px", True,
                       "1" * (MAX_TEXT + 1)],
    "sign": ["up", 1, None.__class__.__name__],
    "delimiter": ["pipe", "||", 3.5, "", "x" * (MAX_TEXT + 1)],
    "time_col": ["", 0, -1, 10**7, 2**64, 1.5, True, "c" * (MAX_TEXT + 1)],
    "position_col": ["", 2**64, ["y"]],
    "group": [{}, 0],
    "drop_nonfinite": ["yes", 1, None.__class__.__name__],
    "resample": ["no", 0],
    "split_gaps": [1.0, "true"],
    "name": ["", "   ", 3, "x" * (MAX_NAME + 1), "a\nb", "tab\there", "nul\x00", "\x85",
             "\ud800"],
    "data": ["", 3, "nope.csv", "x" * (MAX_TEXT + 1), "a\x00b"],
    "a_condition": [math.nan, math.inf, -math.inf, 2**63, -2**63 - 1, 10**400, [1, 2], {},
                    "v" * (MAX_TEXT + 1), "\udcff"],
    "x" * (MAX_NAME + 1): [1],
    "bad\nname": [1],
    "": [1],
}


@pytest.mark.parametrize("field, value", [(k, v) for k, vs in BAD_FIELDS.items() for v in vs],
                         ids=lambda x: repr(x)[:30])
def test_every_field_of_a_run_refuses_what_cannot_be_run_tabled_or_named(base, field, value):
    if value == "NoneType":
        value = None
    point = {field: value} if field != "data" else {}
    if field == "data":
        with pytest.raises(SymfallError):
            parse_runs([{"data": value}], {}, base, "spec")
        return
    _refused(base, point)


@pytest.mark.parametrize("level", [0.3, 3, "0.3"])
def test_a_bare_level_as_the_tracking_noise_is_the_command_lines(base, level):
    """``tracking_noise = 0.3`` (or ``"0.3"``) is a level in the data's own unit, as
    ``symfall fit --tracking-noise 0.3`` and ``fit(..., tracking_noise=0.3)`` take it (one
    vocabulary); a negative or non-finite one is refused at the check."""
    from symfall.series.noise import parse_tracking_noise

    spec = parse_runs([{"data": "a.csv", "tracking_noise": level}], {}, base, "spec")
    run = spec.runs[0]
    assert run.tracking_noise == str(level)
    assert parse_tracking_noise(run.tracking_noise).value == float(level)


def test_max_gap_inf_is_taken_as_symfall_fit_takes_it(base):
    spec = parse_runs([{"data": "a.csv", "max_gap": math.inf}], {}, base, "spec")
    assert spec.runs[0].read_options()["max_gap"] == math.inf and len(spec.runs[0].key) == 64


@pytest.mark.parametrize("name, most", [("steps", None), ("seed", None), ("burst_runs", None)])
def test_the_settings_bounds_are_the_documented_ones(base, name, most):
    least, greatest = SETTING_RANGES[name]
    for ok in (least, greatest):
        if name == "burst_runs" or name == "seed" or ok <= 10**10:
            assert parse_runs([{"data": "a.csv", name: ok}], {}, base, "spec").runs[0] \
                .setting(name) == ok
    for bad in (least - 1, greatest + 1):
        _refused(base, {name: bad}, name)
    assert SETTING_RANGES["seed"][1] == INT64_MAX


def test_the_title_is_text_of_at_most_the_bound(base, tmp_path):
    (tmp_path / "t.toml").write_text(f'title = "{"t" * (MAX_TEXT + 1)}"\n[[run]]\n'
                                     'data = "a.csv"\n')
    assert main(["campaign", str(tmp_path / "t.toml"), "-o", str(tmp_path / "out"),
                 "--dry-run"]) == 2
    assert not (tmp_path / "out").exists()


def test_a_spec_error_is_one_short_line_however_long_the_value(base, capsys):
    (base / "s.toml").write_text('[[run]]\ndata = "a.csv"\nnote = "' + "x" * 100_000 + '"\n')
    assert main(["campaign", str(base / "s.toml"), "-o", str(base / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 300 and "at most 1000" in err, err[:300]
    assert not (base / "out").exists()


# --------------------------------------------------------------------------------------------
# Names that become files
# --------------------------------------------------------------------------------------------
_SAFE = re.compile(r"[A-Za-z0-9._~-]+")


@settings(max_examples=500)
@given(st.text(min_size=1, max_size=300), st.text(min_size=1, max_size=300))
def test_a_file_label_is_safe_and_two_names_have_two_labels(a, b):
    for name in (a, b):
        label = file_label(name)
        assert _SAFE.fullmatch(label) and len(label) <= LABEL_MAX, (name, label)
        assert not label.startswith((".", "-")) and label not in (".", "..")
        assert label == file_label(name)  # stable: the name alone decides
    if a != b:
        assert file_label(a) != file_label(b), (a, b)


@pytest.mark.parametrize("names", [["a/b", "a_b"], ["..", "run"], ["a b", "a_b", "a/b", "a:b"],
                                   ["2027-01/ball3", "2027-01_ball3"], [".", "_"],
                                   ["x" * 150, "x" * 149 + "y"]])
def test_runs_named_alike_get_a_model_file_each(base, names):
    for i in range(len(names)):
        (base / f"d{i}.csv").write_text(f"t,v\n0,1\n0.02,{i + 2}\n")
    spec = parse_runs([{"data": f"d{i}.csv", "name": n} for i, n in enumerate(names)], {},
                      base, "spec")
    records = {r.key: {"row": {"status": "ok"}, "model": {"x": i}}
               for i, r in enumerate(spec.runs)}
    assert len(_model_files(spec, records)) == len(names)


@pytest.mark.parametrize("pair", [["Run", "run"], ["a_b", "A_B"]])
def test_names_one_case_insensitive_disk_would_merge_are_refused(base, pair):
    with pytest.raises(SymfallError, match="case-insensitive"):
        parse_runs([{"data": "a.csv", "name": pair[0]}, {"data": "b.csv", "name": pair[1]}],
                   {}, base, "spec")


def test_conditions_named_alike_get_a_figure_each(base):
    assert figure_name("c d") != figure_name("c_d") != figure_name("c/d")
    spec = parse_runs([{"data": "a.csv", "c d": 1, "c_d": 2}, {"data": "b.csv", "c d": 3,
                                                                "c_d": 4}], {}, base, "spec")
    rows = [{"name": r.name, "data": r.data, "status": "ok", **dict(r.conditions)}
            for r in spec.runs]
    _, varied = campaign_markdown(spec, rows)
    assert {figure_name(c) for c in varied} == {figure_name("c d"), figure_name("c_d")}


def test_a_condition_and_its_prefixed_column_are_refused(base):
    with pytest.raises(SymfallError, match="one column"):
        parse_runs([{"data": "a.csv", "status": "x", "condition_status": "y"}], {}, base, "s")


# --------------------------------------------------------------------------------------------
# What the check lets through can always be written
# --------------------------------------------------------------------------------------------
#: Values each key takes (mostly what the check lets through, near its bounds and of every
#: kind of text a user writes), beside any value at all.
_GOOD = {
    "steps": st.integers(1000, 10**10), "burst_steps": st.integers(1000, 10**8),
    "burst_runs": st.integers(2, 10_000), "replicates": st.sampled_from([0, 20, 100_000]),
    "seed": st.integers(0, 2**63 - 1), "family": st.sampled_from(["uniform", "wigner"]),
    "fps": st.floats(1e-300, 1e300), "max_gap": st.floats(1e-300, math.inf),
    "scale": st.sampled_from(["0.0125cm", "1 mm", "2.5e-4m"]),
    "trim": st.one_of(st.sampled_from(["auto", "none", "2s"]), st.floats(0, 1e300)),
    "tracking_noise": st.sampled_from(["auto", "none", "0.3px", "0.08cm/s"]),
    "sign": st.sampled_from(["auto", "keep", "flip"]),
    "delimiter": st.sampled_from(["comma", ";", "tab", "whitespace"]),
    "name": st.text(min_size=1, max_size=MAX_NAME), "ball_mm": st.integers(-2**63, 2**63 - 1),
    "fluid": st.text(max_size=MAX_TEXT), "when": st.floats(allow_nan=False,
                                                           allow_infinity=False),
    **{k: st.booleans() for k in ("drop_nonfinite", "resample", "split_gaps")},
    **{k: st.sampled_from(["t", "v", "2", "drop"]) for k in ("time_col", "position_col",
                                                             "group")},
}
_ANY = st.one_of(
    st.integers(), st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(), st.text(max_size=40), st.text(alphabet=string.printable, max_size=12),
    st.sampled_from(["x" * 1500, "\u202e evil", "<b>x</b>", "[a](javascript:x)"]), st.none(),
    st.lists(st.integers(), max_size=2))
_KEYS = st.sampled_from([*READ_KEYS, *SETTINGS, "name", "tracking_noise", "ball_mm", "fluid",
                         "when", "condition_fluid", "status", "c d", "c_d", "<i>", "\u202e"])


@st.composite
def _point(draw) -> dict:
    """A run's table: keys of every kind, each value mostly one the check takes (4 in 5)."""
    keys = draw(st.lists(_KEYS, max_size=5, unique=True))
    return {k: draw(_GOOD[k] if k in _GOOD and draw(st.integers(0, 4)) else _ANY)
            for k in keys}


@settings(max_examples=300, deadline=None)
@given(st.lists(_point(), min_size=1, max_size=3))
def test_a_spec_the_check_accepts_can_be_recorded_tabled_and_reported(tmp_path_factory, points):
    base = tmp_path_factory.mktemp("law")
    for i in range(3):
        (base / f"d{i}.csv").write_text(f"t,v\n0,1\n0.02,{i + 2}\n")
    points = [{**p, "data": f"d{i}.csv"} for i, p in enumerate(points)]
    try:
        spec = parse_runs(points, {}, base, "spec")
    except SymfallError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 1000
        return
    records = {}
    for r in spec.runs:
        row = {"status": "ok", "name": r.name, "key": r.key, "steps": r.setting("steps"),
               "seed": r.setting("seed"), "omega2": 0.1, "admissible": True}
        record_bytes(r.key, row, {"params": {}})
        records[r.key] = {"row": row, "model": {"x": 1}}
    rows, columns = table_rows(spec, records)
    parquet_bytes(rows, columns)
    csv_bytes(rows, columns)
    campaign_markdown(spec, rows)
    assert len(_model_files(spec, records)) == len(spec.runs)
