"""The campaign's report quotes the user's text as text: every payload in a run name, a
condition's name or value, the title, a file name or a run's error is escaped in campaign.md (no
raw HTML, no link, no markup any Markdown viewer would act on) and shown as it is in
campaign.html; bidirectional controls are shown escaped in both; a report at the spec's bounds
(every name and text as long as the check allows) is written in seconds (it hung on a
100 000-character condition)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from symfall.campaign.limits import MAX_NAME, MAX_TEXT
from symfall.campaign.report import report_files
from symfall.campaign.spec import parse_runs

PAYLOADS = ["<script>alert(1)</script>", "<img src=x onerror=alert(1)>",
            "[click](javascript:alert(1))", "![x](http://evil/x.png)", "a | b", "**bold** _em_",
            "`code`", "&lt;b&gt;", "\u202eevil\u202c", "\u2066iso\u2069", "<!-- x -->",
            "$x^{2$", "cost $3 and $4", "\\frac"]


def _spec(tmp_path: Path, payload: str, long: bool = False):
    points = []
    for i in range(2):
        (tmp_path / f"d{i}.csv").write_text(f"t,v\n0,1\n0.02,{i + 2}\n")
        name = (payload + "n" * MAX_NAME)[:MAX_NAME - 1] + str(i) if long else f"{payload}{i}"
        value = (payload + "x" * MAX_TEXT)[:MAX_TEXT - 1] + str(i) if long else f"{payload}{i}"
        points.append({"data": f"d{i}.csv", "name": name, f"c {payload}"[:MAX_NAME]: value,
                       "ball_mm": 2 + i})
    return parse_runs(points, {}, tmp_path, f"{payload}.toml", f"title {payload}")


def _rows(spec, statuses=("ok", "failed")):
    rows = []
    for i, r in enumerate(spec.runs):
        status = statuses[i]
        rows.append({"name": r.name, "data": r.data, "status": status, **dict(r.conditions),
                     "omega2": 0.1, "admissible": status == "ok", "noise_unit": "<u>px",
                     "error": None if status == "ok" else f"cannot read {r.data}: <x>"})
    return rows


def _raw_markup(md: str) -> list[str]:
    """What a Markdown viewer would act on in ``md`` outside the report's own markup: an
    unescaped < or &, a link or image of the payloads, a raw bidirectional control."""
    bad = [m.group(0) for m in re.finditer(r"(?<!\\)<[a-z!/]|(?<!\\)&[a-z#]", md)]
    bad += [m.group(0) for m in re.finditer(r"(?<!\\)\[[^\]]*(?<!\\)\]\((?!figures/)", md)]
    bad += [c for c in "\u202e\u202c\u2066\u2069" if c in md]
    return bad


@pytest.mark.parametrize("payload", PAYLOADS)
def test_every_payload_is_text_in_campaign_md_and_campaign_html(tmp_path, payload):
    spec = _spec(tmp_path, payload)
    files = report_files(spec, _rows(spec))
    md, page = files["campaign.md"].decode(), files["campaign.html"].decode()
    assert _raw_markup(md) == [], payload
    body = page.split("<body>", 1)[1]
    assert "<script" not in body and "onerror=" not in body.replace("onerror=alert", "") or \
        "&lt;img" in body
    assert not re.search(r"<a href=\"javascript", body) and "\u202e" not in page
    shown = payload.replace("\u202e", "\\u202e").replace("\u202c", "\\u202c") \
        .replace("\u2066", "\\u2066").replace("\u2069", "\\u2069")
    import html as _html

    assert _html.escape(shown, quote=False) in body, payload


def test_a_figure_draws_every_payload_as_its_text(tmp_path):
    """One condition whose values are the payloads (matplotlib reads ``$…$`` as math and
    fails on an unbalanced one): drawn, with the labels as text."""
    from symfall.campaign.figures import condition_figure

    rows = [{"status": "ok", "admissible": True, "omega2": 0.1 + i / 100, "cond": p}
            for i, p in enumerate(PAYLOADS)]
    assert condition_figure(rows, "cond").startswith(b"\x89PNG")
    named = [{**r, "$x^{2$": i} for i, r in enumerate(rows)]  # a condition named so
    assert condition_figure(named, "$x^{2$").startswith(b"\x89PNG")


@pytest.mark.timeout(120)
def test_a_report_at_the_specs_bounds_is_written_at_once(tmp_path):
    """Names of MAX_NAME and condition values of MAX_TEXT characters (the longest the check
    lets through), two varied conditions: the report and its figures, bounded (a 100 000-
    character condition hung the figures past 3 minutes)."""
    spec = _spec(tmp_path, "\u202e<b>$", long=True)
    files = report_files(spec, _rows(spec, ("ok", "ok")))
    assert len([f for f in files if f.startswith("figures/")]) == 2
    assert _raw_markup(files["campaign.md"].decode()) == []


def test_a_figure_that_cannot_be_drawn_is_said_in_the_report_not_raised(tmp_path, monkeypatch):
    import symfall.campaign.report as report

    def broken(rows, condition):
        raise RuntimeError("the canvas is gone")

    monkeypatch.setattr(report, "condition_figure", broken)
    spec = _spec(tmp_path, "p")
    files = report_files(spec, _rows(spec, ("ok", "ok")))
    md = files["campaign.md"].decode()
    assert not [f for f in files if f.startswith("figures/")]
    assert md.count("The figure was not drawn: RuntimeError: the canvas is gone.") == 2
