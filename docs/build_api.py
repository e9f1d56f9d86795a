"""Write docs/api.md, the API reference, from the docstrings of symfall's public API.

The public API is what ``symfall.__all__`` lists (``dir(symfall)``; ``symfall.SoftLasso``
among them).  For each name: its kind, where it lives, its signature and its docstring; for a
class, also its public methods and properties.  Run it after changing a docstring:

    python docs/build_api.py            # writes docs/api.md
    python docs/build_api.py --check    # exit status 1 when docs/api.md is not up to date

The tests (tests/docs/test_docs.py) check that docs/api.md is what this script writes.
"""

from __future__ import annotations

import argparse
import inspect
import re
import sys
from pathlib import Path

API_PATH = Path(__file__).resolve().parent / "api.md"

_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")


def _signature(obj) -> str:
    """``(a, b=1, *, c=None)``, without memory addresses (the same text on every machine)."""
    try:
        text = str(inspect.signature(obj))
    except (TypeError, ValueError):
        return "(…)"
    return _ADDRESS.sub("", text)


def _doc(obj) -> list[str]:
    """The docstring as a fenced text block (numpydoc's underlined section titles would
    otherwise become Markdown headings)."""
    doc = inspect.getdoc(obj)
    if not doc:
        return ["*(no docstring)*", ""]
    return ["```text", *doc.splitlines(), "```", ""]


def _public_members(cls) -> list[tuple[str, object]]:
    """A class's own public methods and properties (not inherited from ``object``), by name."""
    out = []
    for name, member in sorted(vars(cls).items()):
        if name.startswith("_") and name not in ("__call__",):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if isinstance(member, property) or inspect.isfunction(member):
            out.append((name, member))
    return out


def _entry(name: str, obj) -> list[str]:
    """One API name's section."""
    where = getattr(obj, "__module__", None) or "symfall"
    if inspect.isclass(obj):
        lines = [f"## `symfall.{name}`", "", f"class `{where}.{obj.__qualname__}"
                 f"{_signature(obj)}`", "", *_doc(obj)]
        for member_name, member in _public_members(obj):
            if isinstance(member, property):
                lines += [f"### `{name}.{member_name}` (property)", "", *_doc(member)]
            else:
                lines += [f"### `{name}.{member_name}{_signature(member)}`", "", *_doc(member)]
        return lines
    if callable(obj):
        return [f"## `symfall.{name}{_signature(obj)}`", "", f"function in `{where}`", "",
                *_doc(obj)]
    return [f"## `symfall.{name}`", "", f"`{obj!r}`", ""]


def render() -> str:
    """The text of docs/api.md."""
    import symfall

    names = [n for n in symfall.__all__ if not n.startswith("_")]
    lines = ["# symfall API reference", "",
             "Generated from the docstrings by `python docs/build_api.py` (do not edit by hand; "
             "the tests check that it is up to date). The public API is `symfall.__all__`: "
             "`import symfall`, then `symfall.NAME`. Units and the paper's equation labels are "
             "those of the docstrings; docs/paper.md is the reading of the paper they cite, "
             "docs/interpretation.md what the numbers mean.", "",
             "Contents: " + ", ".join(f"`{n}`" for n in names), ""]
    for name in names:
        lines += _entry(name, getattr(symfall, name))
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="write docs/api.md from the docstrings")
    parser.add_argument("--check", action="store_true",
                        help="only check that docs/api.md is up to date (exit status 1 if not)")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = API_PATH.read_text(encoding="utf-8") if API_PATH.is_file() else ""
        if current != text:
            print("docs/api.md is out of date: run python docs/build_api.py", file=sys.stderr)
            return 1
        return 0
    API_PATH.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
