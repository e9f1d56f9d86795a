"""The soak: a seeded random fault campaign over every command (test helper).

A *world* is built once: a user's folder with a small benchmark series, model files, a
trajectory, a sweep spec, a thesis, a folder of notes (one of its subfolders empty), a C export
and a report, and a warm kernel cache.  Case ``i`` of seed ``s`` draws everything from
``random.Random(f"{s}:{i}")`` (rerun one with ``SYMFALL_SOAK_CASE=i``): a copy of the world (the
sandbox), a command, and a fault:

* ``output``: the command's output is put onto a FIFO, a socket, a folder of the user's, an
  empty folder, a folder with an empty subfolder, a folder whose manifest is a folder, a symbolic
  link (to the thesis, to an input, to /dev/null, a loop, dangling), an input itself, a symfall
  folder of another kind, the installed package's own files;
* ``input``: an input file is corrupted (truncated, bytes flipped, emptied, a long line, binary
  garbage, a FIFO, a folder, a link to /dev/zero; a model file's number or key tampered with; a
  series' time step under- or overflowing, NaN rows, time going back, UTF-16);
* ``args``: numeric arguments drawn from good and bad values (0, −1, 1e9, 10³⁰, nan, …);
* ``none``: a plain run;
* ``signal``: the command runs as its own process and gets SIGINT at a random moment of its CPU
  time after the interpreter's start-up (to the process, or to its process group as a terminal's
  Ctrl-C does);
* ``cache``: the kernel cache entry is damaged (FIFO, link to /dev/zero, folder, loop, socket,
  truncation, flipped bits, a bad record) before a run as its own process, and the run after it
  must be silent;
* ``spec``: the campaign spec is a hostile one (:mod:`_soak_specs`: names that would collide as
  files, long, multi-line, HTML, bidirectional controls, ``$…$``; numbers beyond 64 bits,
  infinite, out of range, unitless; data paths missing or special; misspelt keys) for
  ``symfall campaign`` (``--dry-run`` mostly: the check is all that runs before anything is
  written), and a campaign that runs must give each run its row and each fitted run its own
  model file.

Most cases run ``symfall.cli.main`` in this process (a 30 s alarm catches a hang); ``signal``
and ``cache`` cases run ``python -m symfall`` (a 30 s timeout).  Every case checks: the status is
0, 2, 3 or 130; no traceback; a failure is the one ``symfall: error:`` line (``interrupted`` for
130); nothing in the sandbox outside what the command owns (its output, when it succeeded) is
lost or changed, and no temporary is left; the package's files are unchanged.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import random
import shutil
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from _soak_faults import (CAMPAIGN_REFUSES, DAMAGES, FILE_REFUSES, FOLDER_REFUSES, corrupt_input,
                          put_output)
from _soak_specs import hostile_spec, spec_text, valid_runs

ROOT = Path(__file__).resolve().parents[2]
#: A run longer than this is a hang (the quiet time of every case is under 10 s; a campaign
#: that runs, a local cluster started and its runs fitted, gets CAMPAIGN_HANG_S: 27 s were seen
#: on the shared 2-core machine under load).
HANG_S = 30.0
CAMPAIGN_HANG_S = 90.0


def hang_s(command_name: str) -> float:
    """How long a case of ``command_name`` may run before it is a hang."""
    return CAMPAIGN_HANG_S if command_name == "campaign" else HANG_S
FAST = ["--replicates", "99", "--stats-steps", "1000", "--stats-runs", "2", "--quiet",
        "--figures", "1"]


# --------------------------------------------------------------------------------------------
# The world
# --------------------------------------------------------------------------------------------
def _quiet_main(argv: list[str]) -> int:
    from symfall.cli import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def build_world(root: Path) -> Path:
    """The user's folder every case starts from (built once)."""
    from _sim_models import make_model

    w = root / "world"
    w.mkdir()
    p = lambda name: str(w / name)  # noqa: E731
    assert _quiet_main(["data", "benchmark", "-o", p("data.csv"), "--samples", "2000"]) == 0
    (w / "model.json").write_text(json.dumps(make_model("uniform"), indent=2) + "\n")
    assert _quiet_main(["fit", p("data.csv"), "-o", p("fit.json"), "--terms", "paper",
                        "--alpha", "0", "-q"]) == 0
    assert _quiet_main(["simulate", p("model.json"), "--steps", "2000", "--seed", "1", "-o",
                        p("traj.npy")]) == 0
    assert _quiet_main(["simulate", p("model.json"), "--steps", "300", "--seed", "2",
                        "--trajectories", "2", "-o", p("traj.csv")]) == 0
    assert _quiet_main(["codegen", p("model.json"), "-o", p("export")]) == 0
    assert _quiet_main(["report", "--data", p("data.csv"), "-o", p("rep"), *FAST]) == 0
    (w / "spec.toml").write_text(f'[defaults]\nmodel = "{w / "model.json"}"\nsteps = 1000\n'
                                 '[[grid]]\nfamily = "uniform"\nseed = { start = 0, count = 2 }\n')
    (w / "thesis.tex").write_text("\\chapter{Falling balls}\nMy thesis.\n")
    (w / "notes" / "empty").mkdir(parents=True)
    (w / "notes" / "ideas.md").write_text("- a ball\n")
    (w / "campaign.toml").write_text(spec_text(valid_runs(2)))
    assert _quiet_main(["campaign", p("campaign.toml"), "-o", p("campout"), "--workers", "1",
                        "--no-progress"]) in (0, 1)
    return w


def relocate(world: Path, sandbox: Path) -> None:
    """Copy the world into ``sandbox`` and point its sweep spec at the sandbox's model."""
    shutil.copytree(world, sandbox, symlinks=True)
    spec = sandbox / "spec.toml"
    spec.write_text(spec.read_text().replace(str(world), str(sandbox)))


# --------------------------------------------------------------------------------------------
# The commands: (inputs, the kind of output and its default name, argv)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    name: str
    inputs: tuple[str, ...]
    output: str | None  # "file:NAME", "folder:NAME", "inplace:INPUT" or None
    argv: Callable  # (sandbox path of each input and the output, rng) -> argv
    weight: float = 1.0
    quick: bool = True  # False: the plain run takes seconds (runs only as a signal case)


def _steps(rng: random.Random, small: int) -> str:
    return str(rng.choice([small, small, small, 1, 2, 10 * small]))


COMMANDS = [
    Command("fit", ("data.csv",), "file:m.json",
            lambda i, o, r: ["fit", i[0], "-o", o, "--terms", "paper", "--alpha",
                             r.choice(["0", "0.001", "path"]), "-q"], 0.6),
    Command("show", ("fit.json",), None,
            lambda i, o, r: ["show", i[0], *r.choice([[], ["--json"]])]),
    Command("match-model", ("fit.json",), "inplace:fit.json",
            lambda i, o, r: ["match", "--model", i[0], "--family",
                             r.choice(["uniform", "wigner", "triangular"])]),
    Command("match", (), None,
            lambda i, o, r: ["match", r.choice(["uniform", "wigner", "triangular"]), "--mean",
                             r.choice(["2", "5", "-1"]), "--var", r.choice(["1", "0.5", "0"])],
            0.5),
    Command("simulate", ("model.json",), "file:t.npy",
            lambda i, o, r: ["simulate", i[0], "--steps", _steps(r, 2000), "--seed",
                             str(r.randrange(100)), "-o", o, *r.choice([[], ["--trajectories",
                                                                        "2"]])], 1.5),
    Command("simulate-csv", ("model.json",), "file:t.csv",
            lambda i, o, r: ["simulate", i[0], "--steps", _steps(r, 500), "--seed", "3", "-o",
                             o]),
    Command("stats-only", ("model.json",), "file:s.json",
            lambda i, o, r: ["simulate", i[0], "--steps", _steps(r, 20000), "--stats-only",
                             "--seed", "4", "-o", o]),
    Command("codegen", ("model.json",), "folder:c",
            lambda i, o, r: ["codegen", i[0], "-o", o], 1.5),
    Command("patterns", ("traj.npy", "model.json"), "file:p.json",
            lambda i, o, r: ["patterns", i[0], "--model", i[1], "-o", o]),
    Command("patterns-csv", ("traj.csv",), "file:p.json",
            lambda i, o, r: ["patterns", i[0], "--json", "-o", o], 0.5),
    Command("data", (), "file:b.csv",
            lambda i, o, r: ["data", "benchmark", "-o", o, "--samples",
                             r.choice(["2000", "2000", "5", "0"]), "--seed",
                             r.choice(["1", "7", "-1"])]),
    Command("epsilon", (), None,
            lambda i, o, r: ["epsilon", "--omega2", r.choice(["0.05", "1e-300", "3", "nan"]),
                             "--lam", r.choice(["0.1", "0", "1e300", "-1"]), "--k2",
                             r.choice(["2", "105", "1e-12", "inf"])], 0.5),
    Command("report", ("data.csv",), "folder:r",
            lambda i, o, r: ["report", "--data", i[0], "-o", o, *FAST], 0.6, quick=False),
    Command("sweep", ("spec.toml",), "file:res.csv",
            lambda i, o, r: ["sweep", i[0], "-o", o, "--no-progress",
                             *r.choice([["--dry-run"], ["--dry-run"], ["--workers", "1"]])],
            0.5, quick=False),
    Command("check", (), None,
            lambda i, o, r: ["check", *r.choice([["--discretisation", "paper"], ["--json"]])],
            0.3, quick=False),
    Command("bench", (), None,
            lambda i, o, r: ["bench", "simulate", "--steps", r.choice(["20000", "5"]),
                             "--repeat", "1"], 0.3, quick=False),
    Command("campaign", ("campaign.toml", "data.csv"), "folder:camp",
            lambda i, o, r: ["campaign", i[0], "-o", o, "--workers", "1", "--no-progress"],
            0.5, quick=False),
    Command("campaign-dry", ("campaign.toml", "data.csv"), "folder:camp",
            lambda i, o, r: ["campaign", i[0], "-o", o, "--dry-run", "--no-progress"], 0.5),
    Command("predict", ("fit.json", "data.csv"), "file:f.npy",
            lambda i, o, r: ["predict", i[0], i[1], "--steps", r.choice(["1", "10", "0"]),
                             "-o", o, "-q"], 0.5),
]


# --------------------------------------------------------------------------------------------
# A case
# --------------------------------------------------------------------------------------------
@dataclass
class Case:
    index: int
    command: Command
    fault: str
    detail: str = ""
    argv: list[str] = field(default_factory=list)
    owned: list[str] = field(default_factory=list)  # sandbox-relative paths the command owns
    must_refuse: bool = False  # an output fault that must end in exit status 2


#: The faults and their weights (per 110 cases).
FAULTS = {"output": 31, "input": 28, "args": 11, "none": 17, "signal": 9, "cache": 3,
          "spec": 11}


def _applies(command: Command, fault: str) -> bool:
    """Whether ``fault`` is drawn with ``command`` (a slow command only where it applies)."""
    if fault == "signal":
        return True
    if fault == "cache":
        return command.name in ("simulate", "stats-only", "patterns")
    if fault == "spec":
        return command.name.startswith("campaign")
    return command.quick or (fault == "output" and command.output is not None) or (
        fault == "input" and bool(command.inputs))


def fault_of(seed: int, index: int) -> str:
    """The fault of case ``index`` (the first draw of its random source; the first cases, one
    a command, take a signal where their draw does not apply to their command)."""
    fault = random.Random(f"{seed}:{index}").choices(list(FAULTS), list(FAULTS.values()))[0]
    if index < len(COMMANDS) and not _applies(COMMANDS[index], fault):
        return "signal"
    return fault


def draw_case(seed: int, index: int, sandbox: Path) -> Case:
    """Case ``index``: its command and fault, drawn and prepared in ``sandbox``."""
    rng = random.Random(f"{seed}:{index}")
    rng.choices(list(FAULTS), list(FAULTS.values()))  # (the draw fault_of reads)
    fault = fault_of(seed, index)
    pool = [c for c in COMMANDS if _applies(c, fault)]
    weights = [c.weight * (3 if fault == "spec" and c.quick else 1) for c in pool]
    command = rng.choices(pool, weights=weights)[0]
    if index < len(COMMANDS):  # the first cases: each command once
        command = COMMANDS[index]
    case = Case(index, command, fault)
    inputs = [str(sandbox / name) for name in command.inputs]
    out = _output_name(command, sandbox)
    if fault == "output" and command.output is not None and \
            not command.output.startswith("inplace"):
        out, case.detail = put_output(rng, sandbox, command, out)
        refuses = (CAMPAIGN_REFUSES if command.name.startswith("campaign") else FOLDER_REFUSES
                   if command.output.startswith("folder") else FILE_REFUSES)
        case.must_refuse = case.detail in refuses
    elif fault == "input" and command.inputs:
        case.detail = corrupt_input(rng, sandbox, command.inputs)
    elif fault == "cache":
        case.detail = rng.choice(DAMAGES)
    elif fault == "spec":
        case.detail = hostile_spec(rng, sandbox)
    case.argv = command.argv(inputs, out, rng)
    if fault == "args":
        case.detail = _bad_argument(rng, case.argv)
    case.owned = _owned(command, sandbox, out)
    return case


def _output_name(command: Command, sandbox: Path) -> str | None:
    if command.output is None:
        return None
    return str(sandbox / command.output.split(":", 1)[1])  # (inplace: the input itself)


def _owned(command: Command, sandbox: Path, out: str | None) -> list[str]:
    """What a successful run may change: its output (and the file or folder a link names)."""
    if out is None:
        return []
    real = Path(os.path.realpath(out))
    owned = {os.path.relpath(out, sandbox)}
    if real.is_relative_to(sandbox.resolve()):
        owned.add(os.path.relpath(real, sandbox.resolve()))
    return sorted(owned)


_BAD_NUMBERS = ["0", "-1", "1", "1e9", "1" + "0" * 30, "nan", "inf", "-0", "2.5", "x", ""]


def _bad_argument(rng: random.Random, argv: list[str]) -> str:
    """Replace one numeric argument of ``argv`` by a drawn value; what was done."""
    slots = [k for k in range(1, len(argv)) if argv[k - 1].startswith("--") and
             argv[k - 1] not in ("--model", "--data", "--family", "--alpha") and
             not argv[k].startswith("-") and not os.path.isabs(argv[k])]
    if not slots:
        return "no numeric argument"
    k = rng.choice(slots)
    argv[k] = rng.choice(_BAD_NUMBERS)
    return f"{argv[k - 1]} {argv[k]!r}"


# --------------------------------------------------------------------------------------------
# Snapshots: what the sandbox holds, entry by entry
# --------------------------------------------------------------------------------------------
def snapshot(root: Path) -> dict[str, tuple]:
    """relative path → (kind, content digest or link target) for every entry under ``root``."""
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            full = os.path.join(dirpath, name)
            st = os.lstat(full)
            rel = os.path.relpath(full, root)
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(full))
            elif stat.S_ISREG(st.st_mode):
                with open(full, "rb") as fh:
                    out[rel] = ("file", hashlib.sha1(fh.read()).hexdigest())
            else:
                out[rel] = (stat.S_IFMT(st.st_mode), None)
        dirnames[:] = [d for d in dirnames if not os.path.islink(os.path.join(dirpath, d))]
    return out


def changes(before: dict, after: dict, owned: list[str]) -> list[str]:
    """The entries lost, changed or added outside ``owned`` (and anything temporary left)."""
    def mine(rel: str) -> bool:
        return any(rel == o or rel.startswith(o.rstrip("/") + "/") for o in owned)

    bad = [f"lost {r}" for r in before if r not in after and not mine(r)]
    bad += [f"changed {r}" for r in before if r in after and before[r] != after[r]
            and not mine(r)]
    bad += [f"added {r}" for r in after if r not in before and not mine(r)]
    bad += [f"temporary left: {r}" for r in after if "symfall-tmp" in r and r not in before]
    return sorted(set(bad))

