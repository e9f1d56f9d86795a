"""The house rules of the stage layout, checked by walking the package with ``ast``.

1. A stage imports only from the stages before it: symbolic → series → model → learning →
   mixtures → simulation → patterns → report / sweep / notebook → commands and the command
   line; the foundation (errors, io, checks, vocabulary) comes before all of them.
2. No module over 500 lines, no function over 60 lines.
3. No module imports a ``_private`` name from another module.
"""

from __future__ import annotations

import ast
from pathlib import Path


PACKAGE = Path(__file__).resolve().parents[2] / "symfall"

#: Stage of each top-level part of the package, in the method's order.
STAGES = {
    "errors": 0, "io": 0, "folders": 0, "checks": 0, "vocabulary": 0,
    "symbolic": 1, "series": 2, "model": 3, "learning": 4, "mixtures": 5, "simulation": 6,
    "patterns": 7, "report": 8, "sweep": 8, "notebook": 8, "commands": 9, "cli": 9, "__main__": 9,
}
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _dotted(path: Path) -> list[str]:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imports(path: Path):
    """(line, absolute module, imported names) of every import of a symfall module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _dotted(path)
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            else:
                target = (node.module or "").split(".")
            if target and target[0] == "symfall":
                yield node.lineno, target, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "symfall":
                    yield node.lineno, a.name.split("."), []


def _stage(parts: list[str]) -> int | None:
    return STAGES.get(parts[1]) if len(parts) > 1 else None


def test_every_part_of_the_package_has_a_stage():
    tops = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in _modules()}
    assert tops - {"__init__"} <= set(STAGES), tops - set(STAGES)


def test_stages_import_only_from_stages_before_them():
    bad = []
    for path in _modules():
        me = _dotted(path)
        mine = _stage(me)
        if mine is None:
            continue  # the package's lazy __init__
        for line, target, names in _imports(path):
            theirs = _stage(target)
            if theirs is None:  # `from symfall import x` / `from .. import x`
                theirs = max((STAGES.get(n, 0) for n in names), default=0)
            same_part = len(target) > 1 and target[1] == me[1]
            if theirs > mine or (theirs == mine and not same_part and mine not in (0, 9)):
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports "
                           f"{'.'.join(target)}")
    assert not bad, "\n".join(bad)


def test_no_private_names_cross_modules():
    bad = []
    for path in _modules():
        for line, target, names in _imports(path):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {private} from "
                           f"{'.'.join(target)}")
    assert not bad, "\n".join(bad)


def test_modules_are_at_most_500_lines():
    long = {str(p.relative_to(PACKAGE.parent)): n for p in _modules()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, long


def test_functions_are_at_most_60_lines():
    long = {}
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long[f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.name}"] = n
    assert not long, long


def test_no_module_is_named_like_a_function_of_the_api():
    import symfall

    modules = {p.stem for p in PACKAGE.glob("*.py")} | {p.name for p in PACKAGE.iterdir()
                                                         if (p / "__init__.py").is_file()}
    functions = {n for n in symfall.__all__ if callable(getattr(symfall, n))}
    assert not modules & functions, modules & functions
