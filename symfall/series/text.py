"""A table file's bytes as text: missing, empty, wide (UTF-16/32) and binary files refused; and
a user's text as a figure's label (:func:`literal_label`).

:func:`file_bytes` reads the file (noted as a command input, :func:`symfall.inputs.read_input`);
:func:`decoded_text` decodes it as UTF-8 (a byte-order mark dropped), else Latin-1, and refuses
UTF-16 or UTF-32 text (with how to save it as UTF-8) and binary data, each in one line.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import SymfallError
from ..inputs import read_input

__all__ = ["wide_text_encoding", "file_bytes", "decoded_text", "literal_label"]

_BINARY_PROBE = 8192


def wide_text_encoding(raw: bytes) -> str | None:
    """``"UTF-16"`` or ``"UTF-32"`` when ``raw`` starts like text in one of those encodings: a
    byte-order mark, or ASCII with a NUL byte after (or before) every character; else None."""
    if raw[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"):
        return "UTF-32"
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return "UTF-16"
    probe = raw[:_BINARY_PROBE]
    probe = probe[: len(probe) - len(probe) % 2]
    if len(probe) < 8:
        return None
    text_bytes = set(range(0x20, 0x7F)) | {0x09, 0x0A, 0x0D}
    for chars, nuls in ((probe[0::2], probe[1::2]), (probe[1::2], probe[0::2])):
        if not nuls.strip(b"\x00") and all(b in text_bytes for b in chars):
            return "UTF-16"
    return None


def file_bytes(p: Path, spath: str) -> bytes:
    """The file's bytes; refuses a missing, unreadable or empty file."""
    raw = read_input(p, "file", spath)  # (noted: an output may not replace it, symfall.io)
    if not raw or raw.isspace():  # (no copy of a large file, unlike raw.strip())
        raise SymfallError(f"{spath} is empty")
    return raw


def decoded_text(raw: bytes, spath: str) -> str:
    """The bytes as text (UTF-8, else Latin-1); refuses UTF-16/32 and binary data."""
    wide = wide_text_encoding(raw)
    if wide is not None:
        raise SymfallError(f"{spath} looks like {wide} text; save it as UTF-8 (for example "
                           "'CSV UTF-8' in a spreadsheet, or iconv -t UTF-8) and read that")
    if b"\x00" in raw[:_BINARY_PROBE]:
        raise SymfallError(f"{spath} is not a text table (binary data)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        pass
    try:
        text = raw.decode("latin-1")
    except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
        raise SymfallError(f"{spath} is not a text table (binary data)") from None
    printable = sum(ch.isprintable() or ch in "\r\n\t" for ch in text[:_BINARY_PROBE])
    if printable < 0.95 * min(len(text), _BINARY_PROBE):
        raise SymfallError(f"{spath} is not a text table (binary data)")
    return text


def literal_label(text) -> str:
    """A user's text (a column name, a group label, a unit, a file name) as a figure's label
    draws it literally: matplotlib reads ``$…$`` as math, and a label holding two ``$`` that do
    not make a formula (``$x^{2$``) fails the whole figure."""
    return str(text).replace("$", r"\$")
