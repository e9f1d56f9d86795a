"""The Model in a notebook: a one-line repr, summary() = what `symfall show` prints, an escaped
HTML table; and the top-level API that dir(symfall) lists without importing it."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import symfall
from symfall.cli import main


def test_repr_is_one_short_line_with_terms_parameters_and_state(fitted):
    text = repr(fitted.model_)
    assert "\n" not in text and len(text) <= 200
    for part in ("v*ddv", "v̄ = ", "ω² = ", "λ = ", "admissible", "no mixture yet",
                 "source arrays"):
        assert part in text, part
    with_mixture = repr(fitted.matched("uniform"))
    assert "simulable (uniform, moment-matched)" in with_mixture


def test_summary_is_what_symfall_show_prints(fitted, tmp_path, capsys):
    path = tmp_path / "m.json"
    model = fitted.matched("wigner")
    symfall.save_model(model, path)
    capsys.readouterr()
    assert main(["show", str(path)]) == 0
    out = capsys.readouterr().out
    assert out == symfall.load_model(path).summary(str(path)) + "\n"
    assert "equation" in out and "mixture    wigner" in out


def test_repr_html_is_an_escaped_table(fitted):
    data = dict(fitted.model_.data, path="<script>alert('x')</script>&drop.csv")
    model = dataclasses.replace(fitted.model_, data=data)
    html = model._repr_html_()
    assert html.startswith("<table") and html.endswith("</table>")
    assert "<script>" not in html and "&lt;script&gt;" in html and "&amp;drop.csv" in html
    assert "<th" in html and "params" in html and "ω²" in html


def test_dir_lists_the_api_and_imports_nothing_heavy():
    names = set(dir(symfall))
    assert {"SoftLasso", "fit", "simulate", "read_series", "Model", "load_model", "save_model",
            "mixture_for_model", "NotFittedError", "SymfallError"} <= names
    code = ("import sys, symfall; names = dir(symfall); "
            "heavy = [m for m in ('numpy', 'casadi', 'symfall.notebook', 'matplotlib') "
            "if m in sys.modules]; assert 'SoftLasso' in names and not heavy, heavy")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
