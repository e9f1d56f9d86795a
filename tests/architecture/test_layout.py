"""The house rules of the stage layout, checked by walking the package with ``ast``.

1. A stage imports only from the stages before it: symbolic → series → model → learning →
   mixtures → simulation → patterns → report / sweep / notebook → campaign → commands and the
   command line; the foundation (errors, ownership, inputs, temporaries, io, folders, checks, vocabulary) comes before
   all of them.
2. No module over 500 lines, no function over 60 lines.
3. No module imports a ``_private`` name from another module.
4. No re-exports: a name is imported from the module that defines it (a package's ``__init__``
   may gather its own modules' names), and no module keeps an import it does not use.
"""

from __future__ import annotations

import ast
from pathlib import Path


PACKAGE = Path(__file__).resolve().parents[2] / "symfall"

#: Stage of each top-level part of the package, in the method's order.
STAGES = {
    "errors": 0, "ownership": 0, "inputs": 0, "temporaries": 0, "io": 0, "folders": 0,
    "checks": 0, "vocabulary": 0, "compiling": 0,
    "symbolic": 1, "series": 2, "model": 3, "learning": 4, "mixtures": 5, "simulation": 6,
    "patterns": 7, "report": 8, "sweep": 8, "notebook": 8, "campaign": 8.5, "commands": 9,
    "cli": 9, "__main__": 9,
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


#: Module names that may appear in more than one stage because they play the same part there:
#: a stage's benchmark, and the sweep's and the campaign's parallel pieces (the campaign's
#: bursts and figures are the report's, for many runs).
SAME_PART = {"bench", "driver", "rows", "spec", "task", "progress", "bursts", "figures"}


def test_a_module_name_says_its_stage():
    """No module name is reused by another stage for something else: ``learning.estimator``
    beside ``notebook.estimator`` made a reader ask which one is meant.  The command modules
    are named by their sub-command and are not counted."""
    seen: dict[str, list[str]] = {}
    for path in _modules():
        rel = path.relative_to(PACKAGE)
        if path.name == "__init__.py" or rel.parts[0] == "commands":
            continue
        seen.setdefault(path.stem, []).append(str(rel))
    reused = {name: where for name, where in seen.items()
              if len(where) > 1 and name not in SAME_PART}
    assert not reused, reused


# --------------------------------------------------------------------------------------------
# No re-exports and no imports kept for others (a name is imported from where it is defined)
# --------------------------------------------------------------------------------------------
def _module_level(tree: ast.Module):
    """The statements run at import: the module's, and those inside its top-level if/try."""
    todo = list(tree.body)
    while todo:
        node = todo.pop(0)
        yield node
        if isinstance(node, ast.If):
            todo[:0] = [*node.body, *node.orelse]
        elif isinstance(node, ast.Try):
            todo[:0] = [*node.body, *node.orelse, *node.finalbody,
                        *(s for h in node.handlers for s in h.body)]


def _imported(tree: ast.Module) -> dict[str, int]:
    """Name → line of each name bound by a module-level import (``__future__`` aside)."""
    names = {}
    for node in _module_level(tree):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            names.update({(a.asname or a.name): node.lineno for a in node.names if a.name != "*"})
        elif isinstance(node, ast.Import):
            names.update({(a.asname or a.name.split(".")[0]): node.lineno for a in node.names})
    return names


def _defined(tree: ast.Module) -> set[str]:
    """The names a module defines at module level (functions, classes, assignments)."""
    names = set()
    for node in _module_level(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
    return names


def _exported(tree: ast.Module) -> set[str]:
    """The strings of ``__all__`` (``__all__ = [...]`` and ``__all__ += [...]``)."""
    names = set()
    for node in _module_level(tree):
        targets = (node.targets if isinstance(node, ast.Assign) else
                   [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            names |= {c.value for c in ast.walk(node.value)
                      if isinstance(c, ast.Constant) and isinstance(c.value, str)}
    return names


def _used(tree: ast.Module) -> set[str]:
    """The names a module reads (string annotations included), ``__all__`` aside."""
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and not isinstance(node.ctx, ast.Store):
            used.add(node.id)
        elif isinstance(node, (ast.arg, ast.AnnAssign, ast.FunctionDef, ast.AsyncFunctionDef)):
            notes = [getattr(node, "annotation", None), getattr(node, "returns", None)]
            for note in notes:
                if isinstance(note, ast.Constant) and isinstance(note.value, str):
                    used |= {n.id for n in ast.walk(ast.parse(note.value, mode="eval"))
                             if isinstance(n, ast.Name)}
    return used


#: Re-exports allowed for now, module → names (none left).  Each must still be one (a test says
#: so), so the table can only shrink.
PENDING: dict[str, set[str]] = {}


def _reexports() -> list[tuple[str, str, str]]:
    """(module path, name, complaint) of every re-export and every unused module-level import."""
    found = []
    for path in _modules():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        where = str(path.relative_to(PACKAGE.parent))
        imported = _imported(tree)
        if path.name == "__init__.py":
            package = _dotted(path)
            found += [(where, ".".join(target), f"{line} gathers names from {'.'.join(target)}")
                      for line, target, _ in _imports(path) if target[:len(package)] != package]
            keep = _used(tree) | _exported(tree) | {"__all__"}
        else:
            found += [(where, name, f"{imported[name]} re-exports {name}")
                      for name in sorted(_exported(tree) & set(imported))]
            keep = _used(tree)
        found += [(where, name, f"{line} imports {name}, never using it")
                  for name, line in sorted(imported.items()) if name not in keep]
    return found


def test_no_module_re_exports_or_imports_what_it_does_not_use():
    """No re-export-only modules, no imports kept for others.  Outside a package's ``__init__``
    (the package's front, which gathers names from its own modules only), a module's ``__all__``
    lists only what it defines, so each name has one home to import it from; and no module keeps
    a module-level import it never reads (a re-export, or ``subprocess`` kept so that tests can
    patch it there: tests patch the module that uses the name)."""
    bad = [f"{where}:{why}" for where, name, why in _reexports()
           if name not in PENDING.get(where, ())]
    assert not bad, "\n".join(bad)


def test_every_pending_re_export_is_still_one():
    left = {(where, name) for where, name, _ in _reexports()}
    stale = [f"{where}: {name}" for where, names in PENDING.items() for name in sorted(names)
             if (where, name) not in left]
    assert not stale, "fixed; remove from PENDING:\n" + "\n".join(stale)


def _import_graph() -> dict[str, set[str]]:
    """Module → the symfall modules it imports, at the top or inside a function alike (a late
    import is still an edge: it only hides a circle from the interpreter, not from a reader)."""
    modules = {".".join(_dotted(p)): p for p in _modules()}
    graph = {}
    for name, path in modules.items():
        edges = set()
        for _, target, names in _imports(path):
            base = ".".join(target)
            subs = {f"{base}.{n}" for n in names if f"{base}.{n}" in modules}
            edges |= subs
            if base in modules and (not names or len(subs) < len(names)):
                edges.add(base)
        # a module reaching its own package's front is not a circle of modules
        graph[name] = {e for e in edges if e != name and not name.startswith(e + ".")}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = counter[0]
                counter[0] += 1
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph.get(w, ())))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_the_circle_rule_finds_circles_and_nothing_else():
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []
    assert _circles({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}) == [["a", "b"], ["c", "d"]]


def test_no_import_circle():
    """No two modules import each other, directly or round a loop, even through an import
    inside a function: the shared piece lives in a module below both."""
    circles = _circles(_import_graph())
    assert not circles, "\n".join(" ↔ ".join(c) for c in circles)
