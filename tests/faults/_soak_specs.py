"""The soak's campaign specs (test helper; see :mod:`_soak`): a valid spec of the world, and
hostile ones drawn from a case's ``random.Random``: names that would collide as files (``a/b``
and ``a_b``, ``..`` and ``run``, ``Run`` and ``run``), long, empty, multi-line, in other
scripts, with HTML, bidirectional controls or ``$…$``; conditions and settings beyond 64 bits,
infinite or NaN, out of range, of the wrong type, unitless, 100 000 characters long; data paths
missing, a folder, a special file, too long; unknown and misspelt keys; and a spec that is a
valid one with one such value put in."""

from __future__ import annotations

import json
import math
import os
import random
from pathlib import Path

#: The settings that keep a soak campaign's run short (a few seconds on one worker).
SMALL = {"steps": 1000, "burst_steps": 1000, "burst_runs": 2, "replicates": 0}

NAMES = ["a/b", "a_b", "..", "run", ".", "Run", "RUN", "x" * 5000, "x" * 200, "y" * 201,
         "\u202eevil", "<script>alert(1)</script>", "ball 3 mm", "名前", "a\tb", "", "   ",
         "$x^{2$", "con", "-rf", "a\nb", "[x](javascript:alert(1))", "a~b", "a_b~0123456789",
         "\u0000", "é", "e\u0301"]
KEYS = ["c d", "c_d", "c/d", "fluid", "status", "condition_status", "name_", "x" * 300, "<b>",
        "\u202e", "position_column", "Fluid", "", "a\nb", "$k$"]
VALUES = [2**63, 2**63 - 1, 2**64, -2**63 - 1, 10**30, math.inf, -math.inf, math.nan, 1e308,
          "x" * 100_000, "x" * 1000, "x" * 1001, "<img src=x onerror=alert(1)>", True, 1.5, 0,
          "$x^{2$", "\u202eevil", "a | b", [1, 2], {"a": 1}, "1979-05-27T07:32:00Z", "",
          "\udcff"]
SETTINGS = {
    "steps": [1000, 999, 10**10 + 1, 2**64, 1.5, "1000", True, -1],
    "burst_steps": [1000, 10**8 + 1, 0], "burst_runs": [2, 1, 10_001, 2**70],
    "replicates": [0, 5, 20, 100_001, -1], "seed": [0, -1, 2**63 - 1, 2**63, 2**64, 7.0],
    "family": ["uniform", "wigner", "gaussian", 3],
    "tracking_noise": ["auto", "none", "0.3px", 0.3, "loud", "-1px", "0.3 parsecs"],
    "max_gap": [math.inf, math.nan, 0, -1, 1e9, 10**400], "fps": [50, 0, math.inf, 10**400],
    "scale": ["0.0125cm", "0.3", 0.3, "x"], "trim": ["auto", "soon", -1, 10**400, 2],
    "delimiter": ["comma", "pipe", "", ";"], "sign": ["auto", "up"],
    "time_col": ["t", "", 0, 10**7, "nope"], "drop_nonfinite": [True, "yes"],
    "resample": [False, 0], "split_gaps": [True, 1.0], "velocity_col": ["v", 2**64],
}
DATA = ["data.csv", "traj.csv", "no-such.csv", "notes", "thesis.tex", "nodir/x.csv",
        "x" * 5000 + ".csv", "fifo.csv", "../world/data.csv", ""]


def _toml(value) -> str:
    """``value`` as a TOML value (JSON's string escapes are TOML's; inf and nan as TOML's)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str) and value.endswith("Z") and value[:4].isdigit():
        return value  # a TOML date-time
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_toml(v)}" for k, v in value.items()) + " }"
    return json.dumps(value)


def _key(key: str) -> str:
    return json.dumps(key)


def spec_text(runs: list[dict], defaults: dict | None = None, title: str | None = None) -> str:
    """A campaign spec's TOML text."""
    lines = [] if title is None else [f"title = {_toml(title)}"]
    lines += ["[defaults]", *(f"{_key(k)} = {_toml(v)}" for k, v in
                              {**SMALL, **(defaults or {})}.items())]
    for run in runs:
        lines += ["", "[[run]]", *(f"{_key(k)} = {_toml(v)}" for k, v in run.items())]
    return "\n".join(lines) + "\n"


def valid_runs(n: int) -> list[dict]:
    """``n`` runs of the world's series that the check accepts (each its own seed)."""
    return [{"data": "data.csv", "name": f"r{i}", "seed": i, "ball_mm": 2 + i,
             "fluid": "CPyCl"} for i in range(n)]


def hostile_spec(rng: random.Random, sandbox: Path) -> str:
    """Write a hostile ``campaign.toml`` into ``sandbox`` (module docstring); what it holds."""
    runs = valid_runs(rng.randint(1, 3))
    what = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        run = rng.choice(runs)
        kind = rng.choice(["name", "name-pair", "condition", "setting", "data", "key"])
        if kind == "name":
            run["name"] = rng.choice(NAMES)
        elif kind == "name-pair" and len(runs) > 1:
            pair = rng.choice([("a/b", "a_b"), ("..", "run"), ("Run", "run"), ("c d", "c_d"),
                               ("x" * 150, "x" * 149 + "y"), ("a_b", "a_b~0123456789")])
            runs[0]["name"], runs[1]["name"] = pair
        elif kind == "condition":
            run[rng.choice(KEYS)] = rng.choice(VALUES)
        elif kind == "setting":
            key = rng.choice(sorted(SETTINGS))
            run[key] = rng.choice(SETTINGS[key])
        elif kind == "data":
            run["data"] = rng.choice(DATA)
            if run["data"] == "fifo.csv" and not (sandbox / "fifo.csv").exists():
                os.mkfifo(sandbox / "fifo.csv")
        else:
            run[rng.choice(["position_column", "stepz", "seeds", "Data"])] = 1
        what.append(kind)
    title = rng.choice([None, None, "<b>t</b>", "\u202et", "x" * 1001, "$t^{$"])
    text = spec_text(runs, title=title)
    if rng.random() < 0.1:
        text = text.encode("utf-8", "surrogatepass")[:rng.randrange(len(text))].decode(
            "utf-8", "replace")  # a spec cut short
        what.append("cut")
    (sandbox / "campaign.toml").write_bytes(text.encode("utf-8", "surrogatepass"))
    return "spec: " + ", ".join(what)
