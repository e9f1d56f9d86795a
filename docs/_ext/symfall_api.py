"""The ``symfall-api`` directive: the API reference of every name ``symfall.__all__`` lists.

Each name becomes an autodoc directive (``autoclass`` with its public members for a class,
``autofunction`` for a function, ``autodata`` otherwise), under the name a user types
(``symfall.fit``), so the reference is the docstrings' and covers the public API by
construction: a name added to ``symfall.__all__`` appears here without an edit.
"""

from __future__ import annotations

import inspect

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "data"


def api_lines() -> list[str]:
    """The reStructuredText of the reference: a section a name, in ``__all__``'s order."""
    import symfall

    lines: list[str] = []
    for name in symfall.__all__:
        if name.startswith("_"):
            continue
        obj = getattr(symfall, name)
        kind = _kind(obj)
        title = f"symfall.{name}"
        lines += [title, "-" * len(title), "",
                  f"*{kind}*, defined in ``{getattr(obj, '__module__', 'symfall')}``", ""]
        if kind == "class":
            lines += [f".. autoclass:: symfall.{name}", "   :members:",
                      "   :exclude-members: __init__, __new__", ""]
        elif kind == "function":
            lines += [f".. autofunction:: symfall.{name}", ""]
        else:
            lines += [f".. autodata:: symfall.{name}", "   :no-value:", ""]
    return lines


class SymfallAPI(SphinxDirective):
    """``.. symfall-api::``: the sections of :func:`api_lines`, parsed in place."""

    has_content = False

    def run(self):
        container = nodes.section()
        container.document = self.state.document
        source = self.get_source_info()[0]
        content = StringList(api_lines(), source=source)
        self.state.nested_parse(content, self.content_offset, container, match_titles=True)
        return container.children


def setup(app):
    app.add_directive("symfall-api", SymfallAPI)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
