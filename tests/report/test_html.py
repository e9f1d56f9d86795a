"""``report.html``: one self-contained page beside ``report.md``, rendered in a real headless
Chromium; and the two figure legends a user trial found wrong."""

from __future__ import annotations

import io
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import _chromium
from symfall.report.html import inline_html, markdown_html, report_html
from symfall.report.pipeline import run_report

DATA = Path(__file__).resolve().parents[1] / "series" / "data"
needs_chromium = pytest.mark.skipif(
    _chromium.chromium() is None,
    reason="chromium not installed")

#: What the page is asked once loaded: its images, its text, anything that could load more.
_PROBE = """JSON.stringify({
  images: Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth,
                                                 i.naturalHeight, i.src.slice(0, 22)]),
  text: document.body.innerText,
  loaders: document.querySelectorAll('script,link,iframe,object,embed,video,audio').length,
  sections: Array.from(document.querySelectorAll('section')).map(s => s.id)})"""


@pytest.fixture(scope="module")
def drops_report(tmp_path_factory):
    """A small report on three drops (Figures 1, 3 and 12, with the statistics)."""
    out = tmp_path_factory.mktemp("html") / "rep"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_report(DATA / "drops-ms.csv", out_dir=out, replicates=99, stats_steps=1000,
                            stats_runs=2, progress=False, seed=3, figures={1, 3, 12},
                            read_options={"trim": "auto"})
    return out, result


# ---------------------------------------------------------------------------------------------
# The page itself
# ---------------------------------------------------------------------------------------------
def test_report_html_sits_beside_report_md_in_the_manifest(drops_report):
    out, result = drops_report
    page = (out / "report.html").read_text()
    manifest = json.loads((out / ".symfall-manifest.json").read_text())
    assert "report.html" in json.dumps(manifest) and "report.md" in json.dumps(manifest)
    md = (out / "report.md").read_text()
    for heading in re.findall(r"^## (.+)$", md, flags=re.M):  # every section, in order
        assert inline_html(heading) in page
    assert page.index("The model the data determine") < page.index("1. The paper's estimator")
    body = page[page.index("<body>"):]
    # the first screen: the title, then the headline, before how the file was read
    assert body.index("</h1>") < body.index("The model the data determine") < body.index(
        "Read:") < body.index("1. The paper's estimator")
    assert page.index("1. The paper's estimator") < page.index("9. Figures")
    assert result["data"]["read"].replace("'", "&#x27;") in page or result["data"]["read"] in page


def test_report_html_holds_everything_it_shows(drops_report):
    out, result = drops_report
    page = (out / "report.html").read_text()
    sources = re.findall(r'\b(?:src|href)="([^"]*)"', page)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources), sources
    assert not re.search(r"<(script|link|iframe|object|embed)\b|@import|url\(", page, re.I)
    assert len(sources) == len(result["figures"]) == 3
    import base64

    for uri, fname in zip(sources, result["figures"].values()):  # the figures' very bytes
        assert base64.b64decode(uri.split(",", 1)[1]) == (out / fname).read_bytes()


def test_markdown_is_rendered_escaped_with_sections_tables_lists_and_code():
    md = ("# Title\n\nA <b>tag</b> & `x < y`, **bold** and *em*.\n\n## 1. The fit\n\n"
          "### Noise model\n\nσ_m = 0.08 cm/s.\n\n| a | b |\n| --- | --- |\n| 1 | 2 \\| 3 |\n\n"
          "## 2. Next\n\n- one\n- two\n\n> quoted\n\n```sh\nsymfall report -o <DIR>\n```\n\n"
          "![Figure 9](figures/nine.png)\n")
    page = markdown_html(md)
    assert "A &lt;b&gt;tag&lt;/b&gt; &amp; <code>x &lt; y</code>" in page
    assert "<strong>bold</strong> and <em>em</em>" in page
    one = page.split('<section id="section-1" class="fit">')[1].split("</section>")[0]
    assert '<h3 id="noise-model">Noise model</h3>' in one and "σ_m = 0.08 cm/s." in one
    assert "<td>2 | 3</td>" in one  # the table, in section 1
    assert "symfall: section 1" in page
    assert "<ul>\n<li>one</li>\n<li>two</li>\n</ul>" in page
    assert "<blockquote><p>quoted</p></blockquote>" in page
    assert "<pre><code>symfall report -o &lt;DIR&gt;</code></pre>" in page
    assert "figures/nine.png was not drawn" in page and "<img" not in page


def test_only_the_reports_own_figures_are_embedded(tmp_path):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "a.png").write_bytes(b"\x89PNG fake")
    (tmp_path / "secret.png").write_bytes(b"\x89PNG outside")
    md = ("# T\n\n![A](figures/a.png)\n\n![B](https://example.org/b.png)\n\n"
          "![C](../secret.png)\n")
    page = report_html({"data": {"label": "x", "read": "x.csv: 3 samples"}}, md, tmp_path / "r")
    assert page.count("<img") == 0  # the folder given has no figures/: nothing embedded
    page = report_html({"data": {"label": "x", "read": "x.csv: 3 samples"}}, md, tmp_path)
    import base64

    assert re.findall(r'src="([^"]*)"', page) == [
        "data:image/png;base64," + base64.b64encode(b"\x89PNG fake").decode()]
    assert "B: https://example.org/b.png was not drawn" in page  # named, never fetched
    assert "C: ../secret.png was not drawn" in page  # nothing outside the report's folder
    assert '<p class="read"><strong>Read:</strong> x.csv: 3 samples</p>' in page


# ---------------------------------------------------------------------------------------------
# In a real browser
# ---------------------------------------------------------------------------------------------
@needs_chromium
def test_report_html_renders_in_headless_chromium(drops_report):
    out, result = drops_report
    url = (out / "report.html").resolve().as_uri()
    page = _chromium.render(url, _PROBE, width=1200, height=1600)
    seen = json.loads(page.value)
    # every figure loads, from the page itself
    assert len(seen["images"]) == len(result["figures"]) == 3
    for alt, complete, width, height, src in seen["images"]:
        assert complete and width > 300 and height > 200, alt
        assert src == "data:image/png;base64,"
    # nothing but the page and its inlined figures is requested, and nothing fails
    assert page.requests[0] == url
    assert all(u.startswith("data:") for u in page.requests[1:]), page.requests
    assert page.failed == [] and seen["loaders"] == 0
    # the read line, the tables and every section are there
    assert "Read: " + result["data"]["read"] in seen["text"]
    assert "section-1" in seen["sections"] and "section-9" in seen["sections"]
    # the screenshot is not blank: ink on a fair share of it, in several colours
    from matplotlib import image

    pixels = image.imread(io.BytesIO(page.screenshot))[..., :3]
    assert pixels.shape[:2] == (1600, 1200)
    ink = np.mean(np.any(pixels < 0.85, axis=-1))
    assert ink > 0.03, ink
    assert len(np.unique((pixels * 15).round().reshape(-1, 3), axis=0)) > 20


@needs_chromium
def test_the_figures_section_shows_every_figure_at_its_size_in_chromium(drops_report):
    from matplotlib import image

    out, result = drops_report
    page = _chromium.render((out / "report.html").resolve().as_uri(), """JSON.stringify(
        Array.from(document.getElementById('section-9').querySelectorAll('img'))
             .map(i => [i.alt, i.naturalWidth, i.naturalHeight]))""")
    want = [[f"Figure {k}", *image.imread(out / f).shape[1::-1]]
            for k, f in result["figures"].items()]
    assert json.loads(page.value) == want


@needs_chromium
def test_the_browser_checks_catch_a_broken_figure_and_an_external_resource(tmp_path):
    page = tmp_path / "bad.html"  # the negative control of the checks above
    page.write_text('<!DOCTYPE html><html><body><h1>x</h1><img alt="lost" src="gone.png">'
                    '<img alt="far" src="http://127.0.0.1:9/far.png"></body></html>')
    seen = _chromium.render(page.as_uri(), _PROBE)
    images = json.loads(seen.value)["images"]
    assert [w for _, _, w, _, _ in images] == [0, 0]  # neither loads
    assert any(u.startswith("http://127.0.0.1:9/") for u in seen.requests)
    assert seen.failed  # and the browser says so


# ---------------------------------------------------------------------------------------------
# The legends (Figures 1 and 12)
# ---------------------------------------------------------------------------------------------
def test_figure_one_names_each_drop_in_its_lower_panel():
    from symfall.learning.estimator import estimate
    from symfall.report.figures import figure_series
    from symfall.series.reading import read_series

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        series = read_series(DATA / "drops-ms.csv")
        model = estimate(series, replicates=0).model
    bottom = figure_series(series, model).axes[1]
    texts = [t.get_text() for t in bottom.get_legend().get_texts()]
    assert texts[:3] == ["drop 1", "drop 2", "drop 3"] and texts[3].startswith("split threshold")
    colours = [line.get_color() for line in bottom.get_lines()[:3]]
    assert len(set(colours)) == 3 and "#c0392b" not in colours  # red is the threshold's


def test_figure_twelve_draws_the_data_red_where_its_title_says_so(drops_report):
    from matplotlib.colors import to_hex

    from symfall.report.figures import figure_patterns

    _, result = drops_report
    pat = result["patterns"]
    fig = figure_patterns(pat["data"], pat["simulations"], "cm/s")
    title = fig._suptitle.get_text()
    assert "data's (red, dashed)" in title
    acf = fig.axes[6]
    lines = {line.get_label(): line for line in acf.get_lines()}
    assert to_hex(lines["data"].get_color()) == "#c0392b" and lines["data"].get_linestyle() == "--"
    others = [to_hex(line.get_color()) for k, line in lines.items() if k != "data"]
    assert len(others) == len(pat["simulations"]) and "#c0392b" not in others
    assert not any(c.startswith("#d6") or c == "#ff0000" for c in others)  # no other red
