"""The documentation site: the front page is short and its quick start is what CI runs, the API
reference is the docstrings' and covers the public API, and the site builds with warnings as
errors (its gallery executed) and every page of it loads in a headless Chromium with no
internal link broken."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
README = ROOT / "README.md"


def _module(name: str, path: Path):
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # (its dataclasses look their module up there)
        spec.loader.exec_module(module)
    return sys.modules[name]


def _chromium():
    return _module("_chromium", ROOT / "tests" / "report" / "_chromium.py")


def _shell_blocks(text: str) -> list[str]:
    return re.findall(r"```(?:sh|bash|shell)\n(.*?)```", text, flags=re.S)


# ---- the front page -----------------------------------------------------------------------
def test_readme_is_a_front_page_of_at_most_150_lines():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    first = text.split("\n## ", 1)[0]
    assert "soft Lasso" in first and "arXiv:2311.06254" in first
    for word in ("CasADi", "completing the square", "E ζ = 0"):  # no method in the first words
        assert word not in first, word


def test_readme_quick_start_is_the_main_job_then_the_tests_with_no_timings():
    text = README.read_text(encoding="utf-8")
    main_job, tests, *rest = _shell_blocks(text)
    assert main_job.splitlines() == ["python -m pip install .", "symfall report -o symfall-report"]
    assert tests.splitlines()[0] == "python -m pip install '.[test]'"
    assert all(line.startswith("python -m pytest") for line in tests.splitlines()[1:])
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert not re.search(r"\d\s?(s|min)\b|load \d|wall", quick), "timings in the quick start"
    assert not rest  # the docs build and the other commands are plain blocks, not CI's


def test_readme_shows_the_tracked_video_in_two_commands_and_a_five_line_notebook():
    text = README.read_text(encoding="utf-8")
    video = text.split("## Your own tracked video", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```\n(.*?)```", video, flags=re.S)[0].splitlines()
    assert [c.split()[:2] for c in commands] == [["symfall", "inspect"], ["symfall", "report"]]
    for option in ("--position-col", "--fps", "--scale"):
        assert option in commands[1], option
    assert "--mpp" in video
    snippet, = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(snippet.splitlines()) == 5 and "SoftLasso" in snippet


def test_every_link_of_the_readme_is_a_file_of_the_repository():
    text = README.read_text(encoding="utf-8")
    links = [u for u in re.findall(r"\]\(([^)]+)\)", text) if not re.match(r"[a-z]+:", u)]
    assert len(links) >= 10
    for link in links:
        assert (ROOT / urldefrag(link)[0]).exists(), link


def test_the_docs_build_command_is_in_the_readme_and_the_docs_extra():
    text = README.read_text(encoding="utf-8")
    assert "python -m pip install '.[docs]'" in text
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in text
    import tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    names = {re.split(r"[<>=\[ ]", d)[0] for d in extras["docs"]}
    assert {"sphinx", "pydata-sphinx-theme", "numpydoc", "sphinx-gallery", "myst-parser"} <= names
    test_names = {re.split(r"[<>=\[ ]", d)[0] for d in extras["test"]}
    assert names <= test_names  # CI installs only the test extra and builds the site


# ---- the API reference ----------------------------------------------------------------------
def test_the_api_reference_is_generated_for_every_public_name():
    api = _module("symfall_api", DOCS / "_ext" / "symfall_api.py")
    import symfall

    text = "\n".join(api.api_lines())
    for name in (n for n in symfall.__all__ if not n.startswith("_")):
        assert re.search(rf"^\.\. auto(class|function|data):: symfall\.{name}$", text, re.M), name
    assert ".. symfall-api::" in (DOCS / "api.rst").read_text()
    assert not (DOCS / "api.md").exists()  # one API page: the site's


# ---- the site, built and opened -------------------------------------------------------------
_PROBE = """JSON.stringify({
  links: [...document.querySelectorAll('a[href]')].map(a => a.href),
  ids: [...document.querySelectorAll('[id]')].map(e => e.id),
  images: [...document.images].map(i => [i.src, i.complete && i.naturalWidth > 0]),
  title: document.title,
  text: document.body.innerText.slice(0, 20000)})"""


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built from a copy of docs/ (sphinx-gallery writes beside its sources) with
    warnings as errors; the committed report beside it, as in the repository.  Sphinx and its
    extensions are in the test extra (as in the docs extra), so this never skips."""
    root = tmp_path_factory.mktemp("site")
    shutil.copytree(DOCS, root / "docs", ignore=shutil.ignore_patterns("_build", "gallery",
                                                                       "__pycache__"))
    shutil.copytree(ROOT / "reports" / "default", root / "reports" / "default")
    out = root / "html"
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html",
                          "-q", str(root / "docs"), str(out)], capture_output=True, text=True,
                         cwd=root, timeout=1200)
    assert run.returncode == 0, run.stderr[-4000:]
    return out


@pytest.mark.slow
def test_the_site_builds_with_its_gallery_executed(site):
    for page in ("index", "api", "getting-started", "own-data", "default-report",
                 "gallery/index", "gallery/plot_tracked_video", "gallery/plot_campaign",
                 "gallery/plot_export_c"):
        assert (site / f"{page}.html").is_file(), page
    images = {p.name for p in (site / "_images").glob("sphx_glr_*.png")}
    for example in ("tracked_video", "campaign", "export_c"):  # each drew its figures
        assert any(n.startswith(f"sphx_glr_plot_{example}_00") for n in images), example
    api = (site / "api.html").read_text()
    import symfall

    for name in (n for n in symfall.__all__ if not n.startswith("_")):
        assert f'id="symfall.{name}"' in api, name


@pytest.mark.slow
@pytest.mark.skipif(_chromium().chromium() is None, reason="chromium not installed")
def test_every_page_loads_in_chromium_with_no_internal_link_broken(site):
    pages = sorted(p for p in site.rglob("*.html") if "_static" not in p.parts)
    seen = _chromium().render_pages([p.as_uri() for p in pages], _PROBE)
    probes = {Path(unquote(urlparse(url).path)): json.loads(r.value) for url, r in seen.items()}
    broken = []
    for page, r in zip(pages, seen.values()):
        assert not r.failed, (page, r.failed)
        assert all(u.startswith(("file:", "data:")) for u in r.requests), (page, r.requests)
        probe = probes[page]
        assert probe["title"] and all(ok for _, ok in probe["images"]), page
        for link in probe["links"]:
            url, anchor = urldefrag(link)
            if not url.startswith("file:"):
                continue
            target = Path(unquote(urlparse(url).path))
            if not target.exists():
                broken.append(f"{page.relative_to(site)} → {link}")
            elif anchor and target in probes and anchor not in probes[target]["ids"]:
                broken.append(f"{page.relative_to(site)} → {link} (no such anchor)")
    assert not broken, "\n".join(broken)
    index = probes[site / "index.html"]["text"]
    assert "symfall" in index and "API reference" in index
