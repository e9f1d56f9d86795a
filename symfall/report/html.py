r"""``report.html``: the report as one self-contained page, beside ``report.md``.

:func:`report_html` renders ``report.md``'s Markdown (the subset :mod:`symfall.report.markdown`
writes: headings, paragraphs, block quotes, bullet lists, tables, fenced code, images, ``**bold**``,
``*emphasis*``, ```code```, links) as HTML, section by section, with every figure inlined as a
``data:image/png;base64`` URI, the style sheet in the page, and no script, font, style sheet or
image fetched from anywhere: the page is the whole report, to mail, archive or open offline.
The read line (what was read from the data, :meth:`symfall.series.Series.describe`) is shown
after the headline, so that the first screen is the title and what the data determine.

Section 1, the fit, is rendered from ``report.md`` as it is written, whatever it holds: the noise
model of the fit (its own subsection, "The tracking noise") appears there as written; the
place is marked in the page (``<section id="section-1" class="fit">`` and the comment
``symfall: section 1``).
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from typing import Callable, Mapping

from .quoting import markdown_text, unescape_markdown, visible

__all__ = ["report_html", "html_page", "markdown_html", "inline_html"]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;
line-height:1.45;color:#1b1b1b;background:#fff;max-width:72em;margin:0 auto;padding:1.5em 2em}
h1{font-size:1.6em;border-bottom:2px solid #2c5d8f;padding-bottom:.3em}
h2{font-size:1.3em;margin-top:2em;border-bottom:1px solid #ccd;padding-bottom:.2em}
h3{font-size:1.1em;margin-top:1.5em}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}
th,td{border:1px solid #c8ccd4;padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#eef2f7}tr:nth-child(even) td{background:#fafbfd}
code{font-family:ui-monospace,"SFMono-Regular",Menlo,Consolas,monospace;font-size:.92em;
background:#f3f4f6;padding:0 .2em;border-radius:3px}
pre{background:#f3f4f6;padding:.7em 1em;overflow-x:auto;border-radius:4px}pre code{padding:0}
blockquote{margin:1em 0;padding:.5em 1em;border-left:4px solid #d08c2c;background:#fdf7ee}
figure{margin:1em 0 2em}figure img{max-width:100%;height:auto;border:1px solid #e3e5ea}
p.read{font-size:.9em;color:#3a3a3a;background:#f5f7fa;padding:.5em .8em;border-radius:4px}
"""


# --------------------------------------------------------------------------------------------
# Inline markup
# --------------------------------------------------------------------------------------------
#: A backslash-escaped ASCII punctuation character, or a code span (whichever comes first).
_VERBATIM = re.compile(r"\\([!-/:-@\[-`{-~])|`([^`]+)`")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_STRONG = re.compile(r"\*\*(\S(?:.*?\S)?)\*\*")
_EMPHASIS = re.compile(r"(?<![\w*])\*(\S(?:[^*\n]*?\S)?)\*(?![\w*])")


def inline_html(text: str) -> str:
    """One line or paragraph of Markdown as HTML: escaped, with backslash escapes (the character
    itself, as text), code spans (verbatim), links, ``**strong**`` and ``*emphasis*``; control
    and bidirectional characters shown escaped (:func:`symfall.report.quoting.visible`)."""
    codes: list[str] = []

    def keep(m: re.Match) -> str:
        codes.append(html.escape(m.group(1)) if m.group(1) is not None
                     else f"<code>{html.escape(m.group(2))}</code>")
        return f"\x00{len(codes) - 1}\x00"

    out = html.escape(_VERBATIM.sub(keep, visible(text, newlines=True)), quote=False)
    out = _LINK.sub(lambda m: f'<a href="{html.escape(m.group(2))}">{m.group(1)}</a>', out)
    out = _STRONG.sub(r"<strong>\1</strong>", out)
    out = _EMPHASIS.sub(r"<em>\1</em>", out)
    return re.sub("\x00(\\d+)\x00", lambda m: codes[int(m.group(1))], out)


# --------------------------------------------------------------------------------------------
# Blocks
# --------------------------------------------------------------------------------------------
_IMAGE = re.compile(r"^!\[((?:\\.|[^\]\\])*)\]\(([^)\s]+)\)$")
_HEADING = re.compile(r"^(#{1,6})\s+(.*)$")


def _slug(text: str) -> str:
    words = re.sub(r"[^\w\s-]", "", text.lower()).split()
    return "-".join(words)[:60] or "section"


def _cells(line: str) -> list[str]:
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", body)]


def _table(lines: list[str]) -> str:
    head, rows = _cells(lines[0]), [_cells(x) for x in lines[2:]]
    out = ["<table>", "<thead><tr>" + "".join(f"<th>{inline_html(c)}</th>" for c in head)
           + "</tr></thead>", "<tbody>"]
    out += ["<tr>" + "".join(f"<td>{inline_html(c)}</td>" for c in r) + "</tr>" for r in rows]
    return "\n".join(out + ["</tbody>", "</table>"])


def _is_table_start(lines: list[str], i: int) -> bool:
    return (lines[i].lstrip().startswith("|") and i + 1 < len(lines)
            and re.match(r"^\s*\|?\s*:?-{3,}", lines[i + 1]) is not None)


def _image(alt: str, src: str, image_uri: Callable[[str], str | None]) -> str:
    uri, alt = image_uri(src), visible(unescape_markdown(alt))
    if uri is None:
        return f'<p class="missing">[{html.escape(alt)}: {html.escape(src)} was not drawn]</p>'
    return f'<figure><img src="{uri}" alt="{html.escape(alt)}"></figure>'


def _block(lines: list[str], i: int, image_uri) -> tuple[str, int]:
    """The HTML of the block that starts at line ``i``, and the line after it."""
    line = lines[i]
    if line.startswith("```"):
        end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), len(lines))
        code = html.escape(visible("\n".join(lines[i + 1:end]), newlines=True))
        return f"<pre><code>{code}</code></pre>", end + 1
    m = _HEADING.match(line)
    if m:
        level, text = len(m.group(1)), m.group(2).strip()
        return f'<h{level} id="{_slug(text)}">{inline_html(text)}</h{level}>', i + 1
    m = _IMAGE.match(line.strip())
    if m:
        return _image(m.group(1), m.group(2), image_uri), i + 1
    if _is_table_start(lines, i):
        end = i + 2
        while end < len(lines) and lines[end].lstrip().startswith("|"):
            end += 1
        return _table(lines[i:end]), end
    for marker, tag in (("> ", "blockquote"), ("- ", "ul"), ("* ", "ul")):
        if line.startswith(marker):
            end = i
            while end < len(lines) and lines[end].startswith(marker):
                end += 1
            items = [x[len(marker):] for x in lines[i:end]]
            if tag == "blockquote":
                return f"<blockquote><p>{inline_html(' '.join(items))}</p></blockquote>", end
            return "<ul>\n" + "\n".join(f"<li>{inline_html(x)}</li>" for x in items) \
                + "\n</ul>", end
    end = i
    while end < len(lines) and lines[end].strip() and not _starts_block(lines, end):
        end += 1
    return f"<p>{inline_html(' '.join(x.strip() for x in lines[i:max(end, i + 1)]))}</p>", \
        max(end, i + 1)


def _starts_block(lines: list[str], i: int) -> bool:
    line = lines[i]
    return bool(line.startswith(("```", "#", "> ", "- ", "* ")) or _IMAGE.match(line.strip())
                or _is_table_start(lines, i))


def markdown_html(text: str, image_uri: Callable[[str], str | None] = lambda src: None) -> str:
    """The body HTML of ``text`` (:mod:`symfall.report.markdown`'s subset), each ``##``
    section in its own ``<section>`` (section N with ``id="section-N"``); ``image_uri`` maps
    an image's path to the URI to embed (None: not drawn, said in the page)."""
    lines, out, i, open_section = text.splitlines(), [], 0, False
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        if lines[i].startswith("## "):
            if open_section:
                out.append("</section>")
            out.append(_section_open(lines[i][3:].strip()))
            open_section = True
        block, i = _block(lines, i, image_uri)
        out.append(block)
    if open_section:
        out.append("</section>")
    return "\n".join(out)


def _section_open(title: str) -> str:
    m = re.match(r"(\d+)\.", title)
    if not m:
        return f'<section id="{_slug(title)}">'
    number = m.group(1)
    if number == "1":  # the fit, and the noise model of the fit when report.md has it
        return ('<!-- symfall: section 1, the fit (and its noise model): rendered from '
                'report.md as written -->\n<section id="section-1" class="fit">')
    return f'<section id="section-{number}">'


# --------------------------------------------------------------------------------------------
# The page
# --------------------------------------------------------------------------------------------
def _png_uri(folder: Path) -> Callable[[str], str | None]:
    """Figure path (relative to the report folder) → its bytes as a data URI (None if absent)."""
    def uri(src: str) -> str | None:
        if re.match(r"^[a-z][a-z0-9+.-]*:", src, re.IGNORECASE) or ".." in Path(src).parts:
            return None  # only the report's own figures are embedded, nothing is fetched
        path = folder / src
        if not path.is_file():
            return None
        kind = "svg+xml" if path.suffix.lower() == ".svg" else "png"
        return f"data:image/{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")
    return uri


def report_html(result: Mapping, markdown: str, folder: str | Path) -> str:
    """The whole ``report.html``: ``markdown`` (``report.md``) rendered, the figures of
    ``folder`` (the report's folder, holding ``figures/``) inlined, the read line of
    ``result`` (``report.json``'s content) after the headline, before section 1 (under the
    title when there is no section 1); no external resource."""
    body = markdown_html(markdown, _png_uri(Path(folder)))
    read = (result.get("data") or {}).get("read")
    if read and f"Read: {markdown_text(read)}" not in markdown:  # after the headline
        line = f'<p class="read"><strong>Read:</strong> {html.escape(visible(read))}</p>'
        marker = "<!-- symfall: section 1"
        body = (body.replace(marker, line + "\n" + marker, 1) if marker in body else
                body.replace("</h1>", "</h1>\n" + line, 1))
    title = (result.get("data") or {}).get("label") or "symfall report"
    return html_page(f"symfall report: {title}", body)


def html_page(title: str, body: str) -> str:
    """A whole self-contained page: ``body`` (HTML) under the report's style sheet, ``title``
    (text) its title; nothing fetched from anywhere."""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(visible(title))}</title>\n<style>{_CSS}</style>\n</head>\n"
            "<body>\n"
            f"{body}\n</body>\n</html>\n")
