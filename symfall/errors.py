"""The two exceptions that reach the command line.

Every user mistake (a bad file, a bad flag, a bad model file) raises :class:`SymfallError`; the
CLI catches it once and prints one line, ``symfall: error: …``, with exit status 2.  A request that
is well formed but has no admissible answer (no admissible ε, an inadmissible fit) raises
:class:`InadmissibleError`, printed the same way with exit status 3.
"""

from __future__ import annotations


class SymfallError(ValueError):
    """Bad input: printed as one line ``symfall: error: …``, exit status 2."""

    exit_status = 2


class InadmissibleError(SymfallError):
    """A well-formed request without an admissible result: one line, exit status 3."""

    exit_status = 3
