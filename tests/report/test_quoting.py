"""The report quotes the user's text as text: a payload in the data file's name or path, its
column headers (the group column, the velocity unit), the read line (metadata, particle ids) is
escaped in report.md (no raw HTML, no link, no markup a Markdown viewer would act on) and shown
as it is in report.html; bidirectional controls are shown escaped in both; a ``$…$`` in a group
id or a unit is drawn as text, not read as a formula (``$x^{2$`` failed Figure 1 and the whole
report with a traceback)."""

from __future__ import annotations

import copy
import html
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from symfall.report.html import inline_html, markdown_html, report_html
from symfall.report.markdown import report_markdown
from symfall.report.quoting import MARKUP, markdown_text, visible

ROOT = Path(__file__).resolve().parents[2]
PAYLOADS = ["<script>alert(1)</script>", "<img src=x onerror=alert(1)>",
            "[click](javascript:alert(1))", "![x](http://evil/x.png)", "a | b", "*em* **b**",
            "`code`", "&lt;b&gt;", "\u202eevil\u202c", "<!-- x -->", "x\n```\n<b>", "$x^{2$"]


@pytest.fixture(scope="module")
def committed() -> dict:
    return json.loads((ROOT / "reports" / "default" / "report.json").read_text())


def _with_payload(r: dict, payload: str) -> dict:
    r = copy.deepcopy(r)
    r["data"].update(label=f"file {payload}", synthetic=False, path=f"/data/{payload}.csv",
                     sha256="0" * 64, groups=[f"{payload}1", "b"], read=f"read {payload}",
                     columns={**r["data"]["columns"], "group": f"g {payload}"},
                     units={**r["data"]["units"], "velocity": f"{payload}/s"},
                     read_options={"group_col": f"g {payload}", "time_col": payload})
    return r


def _raw(md: str) -> list[str]:
    """What a Markdown viewer would act on in the user's text: an unescaped ``<`` or ``&``
    starting a tag or an entity, a link or image of the payloads, a raw bidirectional control,
    a line that closes the reproduce block early."""
    code = re.findall(r"```sh\n(.*?)\n```", md, re.S)
    prose = re.sub(r"```sh\n.*?\n```", "", md, flags=re.S)
    bad = [m.group(0) for m in re.finditer(r"(?<!\\)<[a-z!/]|(?<!\\)&[a-z#]", prose)]
    bad += [m.group(0) for m in re.finditer(r"(?<!\\)\[[^\]]*(?<!\\)\]\((?!figures/)", prose)]
    bad += [c for c in "\u202e\u202c" if c in md]
    bad += [f"code block of {len(c.splitlines())} lines" for c in code if "\n" in c]
    return bad


@pytest.mark.parametrize("payload", PAYLOADS)
def test_every_payload_is_text_in_report_md_and_report_html(committed, payload, tmp_path):
    r = _with_payload(committed, payload)
    md = report_markdown(r)
    assert _raw(md) == [], payload
    page = report_html(r, md, tmp_path)
    body = page.split("<body>", 1)[1]
    assert not re.search(r"<(script|img|a href=\"javascript)", body), payload
    assert "\u202e" not in page and visible(payload) in html.unescape(body), payload


@given(st.text(max_size=60))
def test_quoted_text_renders_back_to_itself(text):
    """The law the two outputs share: markdown_text(x) rendered by the page is x, its control
    characters shown escaped; and nothing of it is markup."""
    md = markdown_text(text)
    assert "\n" not in md
    assert html.unescape(inline_html(md)) == visible(text)
    assert all(md[m.start() - 1] == "\\" for m in re.finditer(r"[<>&\[\]`*|~]", md))


def test_the_markup_the_report_writes_itself_still_renders(committed):
    page = markdown_html(report_markdown(committed))
    assert "<table>" in page and "<strong>" in page and "<code>" in page
    assert set(MARKUP) >= set("<>&[]")


def test_a_formula_like_group_id_and_unit_are_drawn_as_text(tmp_path):
    """Figure 1 of a file whose group ids and velocity unit hold ``$…$``; and ``symfall inspect
    --plot`` of it."""
    from symfall.cli import main
    from symfall.report.figures import figure_series
    from symfall.series.reading import read_series

    rng = np.random.default_rng(3)
    lines = ["t,v [$x^{2$/s],drop"]
    for g, start in (("$x^{2$", 0.0), ("b$", 0.0)):
        for i, x in enumerate(3 + rng.normal(0, 0.3, 400)):
            lines.append(f"{start + 0.02 * i:.2f},{x:.4f},{g}")
    path = tmp_path / "d.csv"
    path.write_text("\n".join(lines) + "\n")
    series = read_series(path, group="drop")

    class Model:
        data = {"units": {"velocity": series.velocity_unit}}
        parts = {"threshold": 3.1}

    figure_series(series, Model()).savefig(tmp_path / "f.png")
    assert main(["-q", "inspect", str(path), "--group", "drop", "--plot",
                 str(tmp_path / "i.png")]) == 0
