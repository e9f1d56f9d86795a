"""The soak: a seeded random fault campaign over every command.

200 cases in CI; ``SYMFALL_SOAK=10000`` for the long run (``SYMFALL_SOAK_SEED`` another seed,
``SYMFALL_SOAK_CASE=i`` case i alone, ``SYMFALL_SOAK_LOG=FILE`` progress and the summary there).
Asserted over all of them: no file lost or changed outside what a command owns, no traceback,
no hang over 30 s (90 s for a campaign that runs), every exit status 0, 2, 3 or 130 (1 too for
a campaign with runs that failed), a campaign's rows and model files one a run (the soak:
``_soak.py``, its faults ``_soak_faults.py`` and ``_soak_specs.py``, its runner and checks
``_soak_run.py``).
"""

from __future__ import annotations

import json
import os
import sys

import pytest

from _soak_run import campaign

CASES = int(os.environ.get("SYMFALL_SOAK", "200"))
SEED = int(os.environ.get("SYMFALL_SOAK_SEED", "22"))


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_soak(tmp_path):
    only = os.environ.get("SYMFALL_SOAK_CASE")
    log_path = os.environ.get("SYMFALL_SOAK_LOG")
    log = open(log_path, "a", encoding="utf-8") if log_path else None
    try:
        summary = campaign(tmp_path, SEED, CASES, None if only is None else int(only), log)
        if log is not None:
            print(summary.line(), file=log)
            print(json.dumps({"commands": summary.commands, "failures": summary.failures},
                             indent=1, default=str), file=log, flush=True)
    finally:
        if log is not None:
            log.close()
    assert summary.cases == (1 if only is not None else CASES)
    assert not summary.failures, (summary.line() + "\n" + json.dumps(summary.failures[:5],
                                                                      indent=1, default=str))
    if only is None and CASES >= 20:  # every command had its cases
        assert set(summary.commands) >= {"fit", "show", "match", "simulate", "codegen",
                                         "patterns", "data", "epsilon", "report", "sweep",
                                         "check", "bench", "campaign", "campaign-dry", "predict"}, \
            summary.commands
