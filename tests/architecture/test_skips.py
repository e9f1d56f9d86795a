"""What a test may skip for: only something outside Python's packages that the suite cannot
install (a C compiler, make, valgrind, root, an operating-system facility, the real drops kept
outside the repository), named in the reason.  A skip on one of symfall's own modules, or on a
package the test extra installs, hides a failure; and CI prints every skip's reason (``-rs``)."""

from __future__ import annotations

import ast
import re
import shlex
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TESTS = ROOT / "tests"

#: The external things a skip may wait for, each with the form its reason takes.
EXTERNAL = {
    "a C compiler": re.compile(r"^no (working )?C compiler$"),
    "make": re.compile(r"^make not installed$"),
    "valgrind": re.compile(r"^valgrind not installed$"),
    "Chromium": re.compile(r"^chromium not installed$"),
    "root": re.compile(r"needs root$"),
    "a user other than root (root reads every folder)": re.compile(r"^needs a user other than root$"),
    "the fork start method": re.compile(r"^no fork start method$"),
    "POSIX signals": re.compile(r"^POSIX signals$"),
    "the drops outside the repository": re.compile(r"^\.\./shared/data/[\w.-]+ absent$"),
    "a Chromium browser": re.compile(r"^no Chromium binary on this machine\b"),
}
_SKIPS = {"skip", "skipif", "importorskip", "xfail"}


def _declared() -> set[str]:
    """The import names of the packages pyproject.toml installs with the test extra."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    wanted = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    names = {re.match(r"[A-Za-z0-9_.-]+", w).group(0).lower() for w in wanted}
    aliases = {"dask": {"dask", "distributed"}, "pyyaml": {"yaml"}}  # dask[distributed]
    return {n for name in names for n in aliases.get(name, {name})} | {"symfall"}


def _skip_calls(tree: ast.AST):
    """(line, kind, call) of each pytest.skip / skipif / importorskip / xfail call."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in _SKIPS and "pytest" in ast.unparse(node.func):
            yield node.lineno, node.func.attr, node


def _reason(call: ast.Call) -> str | None:
    given = [k.value for k in call.keywords if k.arg in ("reason", "msg")]
    if call.func.attr == "skip" and call.args:
        given.append(call.args[0])
    if len(given) == 1 and isinstance(given[0], ast.Constant) and isinstance(given[0].value, str):
        return given[0].value
    return None


def skip_faults(source: str) -> list[str]:
    """What is wrong with each skip in a test module's ``source`` (nothing when all are fine)."""
    faults, declared = [], _declared()
    for line, kind, call in _skip_calls(ast.parse(source)):
        if kind == "xfail":
            faults.append(f"{line}: xfail (a test says what holds, or is not there)")
        elif kind == "importorskip":
            name = call.args[0].value if call.args and isinstance(call.args[0], ast.Constant) \
                else "?"
            if name.split(".")[0].lower() in declared:
                faults.append(f"{line}: importorskip({name!r}), which the test extra installs")
        elif kind == "skip" and isinstance(call.func.value, ast.Attribute):  # pytest.mark.skip
            faults.append(f"{line}: an unconditional skip")
        else:
            reason = _reason(call)
            condition = ast.unparse(call.args[0]) if kind == "skipif" and call.args else ""
            if reason is None or not any(p.search(reason) for p in EXTERNAL.values()):
                faults.append(f"{line}: the reason {reason!r} names no external tool")
            elif "symfall" in condition or "find_spec" in condition:
                faults.append(f"{line}: the condition {condition!r} looks at symfall itself")
    return faults


def test_the_rule_refuses_skips_on_our_own_code_and_installed_packages():
    bad = '''
import pytest
a = pytest.mark.skipif(not find_spec("symfall.fit"), reason="symfall.fit not available")
b = pytest.importorskip("pandas")
@pytest.mark.skip(reason="later")
def test_x(): pytest.skip("flaky")
'''
    good = '''
import pytest
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")
def test_y(): pytest.skip("creating a device node needs root")
'''
    assert len(skip_faults(bad)) == 4
    assert skip_faults(good) == []


def test_every_skip_names_a_missing_external_tool():
    bad = [f"{path.relative_to(ROOT)}:{fault}" for path in sorted(TESTS.rglob("*.py"))
           if path != Path(__file__).resolve()
           for fault in skip_faults(path.read_text(encoding="utf-8"))]
    assert not bad, "\n".join(bad)


def _readme_test_block() -> str:
    """The README's second fenced shell block: what .ci/run runs, exactly."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```(?:sh|bash|shell)\n(.*?)```", text, flags=re.S)[1]


def test_ci_runs_the_readme_test_block_and_prints_every_skip_reason():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'print(blocks[1])' in ci and 'bash -euo pipefail -c "$block"' in ci
    runs = [shlex.split(line) for line in _readme_test_block().splitlines()
            if "pytest" in line]
    assert runs, "the README's test block runs no pytest"
    for argv in runs:
        flags = [a for a in argv if a.startswith("-r")]
        assert any("s" in f[2:] for f in flags), " ".join(argv)
    options = [argv[argv.index("pytest") + 1:] for argv in runs]  # after `python -m pytest`
    marks = sorted(o[o.index("-m") + 1] for o in options if "-m" in o)
    assert marks in ([], ["not slow", "slow"]), marks  # every test runs in one of the steps
