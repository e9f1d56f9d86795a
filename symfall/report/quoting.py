r"""Text quoted from a user's files and specs, as the reports show it: never markup, never hidden.

Markdown passes raw HTML through to whatever renders it, and a run name, a condition, a title, a
file name, a column header or a particle id is the user's text, not the report's markup.  So
every such text a report quotes goes through :func:`markdown_text`:

* each character Markdown reads as markup inline (``\`` ``\``` ``*`` ``[`` ``]`` ``<`` ``>``
  ``&`` ``|`` ``~``, and ``_`` where it is not inside a word) is backslash-escaped, which
  CommonMark and GitHub show as the character itself (``<script>`` stays text in any Markdown
  viewer, ``[x](javascript:…)`` is no link);
* each control character, bidirectional control (the right-to-left override U+202E, the
  isolates, the marks) and line separator is shown escaped (:func:`visible`: ``\u202e``,
  ``\n``), so no text reorders or hides the report around it.

:func:`symfall.report.html.markdown_html` reads the escapes back (the character itself, HTML-
escaped) and shows control characters escaped as well, so both outputs show the same text.
"""

from __future__ import annotations

import re

__all__ = ["MARKUP", "visible", "markdown_text", "unescape_markdown"]

#: The ASCII characters Markdown reads as inline markup, escaped in quoted text (``_`` only
#: where it could open or close emphasis: not between two letters or digits, as in ``v_cm_s``).
MARKUP = "\\`*_[]<>&|~"
_MARKUP = re.compile("[" + re.escape(MARKUP.replace("_", "")) + "]"
                     r"|(?<![^\W_])_|_(?![^\W_])")
#: Control characters (C0 but the newline, DEL, C1), the bidirectional controls and marks, the
#: line and paragraph separators, the byte-order mark.
_HIDDEN = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e"
                     "\u2066-\u2069\u2028\u2029\ufeff]")
_NAMED = {"\t": "\\t", "\r": "\\r", "\n": "\\n"}
_ESCAPED = re.compile(r"\\([!-/:-@\[-`{-~])")


def _shown(m: re.Match) -> str:
    c = m.group(0)
    return _NAMED.get(c) or f"\\u{ord(c):04x}"


def visible(text: str, newlines: bool = False) -> str:
    """``text`` with its control and bidirectional characters shown escaped (``\\u202e``,
    ``\\t``); newlines too unless ``newlines`` (a whole document keeps its lines)."""
    text = _HIDDEN.sub(_shown, str(text))
    return text if newlines else text.replace("\n", "\\n")


def markdown_text(text) -> str:
    """``text`` (a user's: a name, a condition, a path, a header) as Markdown that shows it as
    it is, on one line (module docstring)."""
    return visible(_MARKUP.sub(lambda m: "\\" + m.group(0), str(text)))


def unescape_markdown(text: str) -> str:
    """Markdown's backslash escapes of ASCII punctuation read back (``\\<`` → ``<``)."""
    return _ESCAPED.sub(r"\1", text)
