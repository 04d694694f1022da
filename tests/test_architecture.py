"""Architecture rules of docs/architecture.md, checked on the source (AST) and the flat API.

- (a) no module uses another module's private names (``from x import _y``, a private module,
  ``obj._attr`` with ``_attr`` defined elsewhere), and a class's private members are used
  only inside that class (listed known exceptions, each with its owner);
- (b) nothing under ``aeroservo/`` but ``aeroservo/cli/`` imports ``aeroservo.cli``;
- (c) ``studies/`` and ``benchmarks/`` import no ``aeroservo.cli`` (listed known exception);
- (d) imports follow the layer table :data:`LAYERS` (the table drawn in docs/architecture.md);
  figures take only result types (classes) from the analyses;
- the flat API ``import aeroservo as asv``: its table resolves, ``__all__`` matches it, and
  ``import aeroservo`` imports none of the layers; every module has a correct ``__all__``;
- (e) no function in ``aeroservo/`` is longer than :data:`MAX_FUNCTION_LINES` (its body, not
  counting the docstring) unless its docstring says why (``Why long:``), listed exceptions
  aside;
- (f) no module but ``aeroservo/__init__.py`` imports the top package ``aeroservo`` (its flat
  API, ``__version__`` included: the version lives in :mod:`aeroservo.version`);
- (g) no two modules import each other, directly or round a longer loop (the module graph
  built from the AST, function-level imports included);
- (h) docs/architecture.md names every layer, every subpackage and every flat export of
  ``aeroservo.__all__``;
- (i) every file the package writes goes through ``fileio.atomic_write`` (or
  ``atomic_write_npz``): a writing call (``write_text``, ``savez``, ``to_netcdf``, ``savefig``,
  ``open(..., "w")``, ...) stands in a lambda or function handed to it (listed exceptions).

The imports inside functions count as much as the module-level ones.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "aeroservo"

_BASE = {"errors", "signals", "fileio", "version", "progress"}
_WING = {"config", "structure", "aero", "controllers", "coupled", "results"}
_ANALYSES = {*_WING, "lti", "linear", "aeroelastic", *_BASE}
#: Layer -> the layers its modules may import (besides themselves). A layer is a subpackage
#: (``aeroservo/lti/``) or a top-level module (``aeroservo/errors.py``); ``aeroservo`` is the
#: flat API of ``aeroservo/__init__.py``. Keep in step with docs/architecture.md.
LAYERS: dict[str, set[str]] = {
    "errors": set(),
    "version": set(),
    "progress": set(),
    "signals": {"errors"},
    "fileio": {"errors"},
    "config": set(_BASE),
    # the fits of marched responses read the damping ratio's one home (lti.tracking)
    "results": {*_BASE, "lti"},
    "recording": {*_BASE, "results"},
    "structure": {"config", *_BASE},
    "aero": {"config", *_BASE},
    # a controller file is stamped with the case it was designed for (a WingCase)
    "controllers": {*_BASE, "config"},
    "lti": set(_BASE),
    "coupled": {"config", "structure", "aero", "controllers", "results", *_BASE},
    # the cached numba kernels (of aero and lti), compiled ahead by ``aeroservo compile``
    "kernels": {"aero", "lti", *_BASE},
    "linear": {*_WING, "lti", *_BASE},
    "aeroelastic": {*_WING, "lti", "linear", *_BASE},
    # control design on state-space models only (never the simulator or the wing's models)
    "design": {"lti", "controllers", "config", "results", *_BASE},
    "figures": {"lti", "linear", "aeroelastic", "coupled", "results", *_BASE},
    # layers above the analyses (their owners refine these rows when they land)
    "workflows": {*_ANALYSES, "design"},
    "sweeps": {*_ANALYSES, "workflows"},
    # the nonlinear verification: the march, the linear models, close_loop; it fills the
    # report's data model (aeroservo.verify.report) and logs to a recorder it is given
    "verify": {*_ANALYSES, "design", "workflows", "report", "sweeps"},
    # the report renders a data model of its own: it imports no analysis
    "report": set(_BASE),
    # the end-to-end demo as one workflow (aeroservo/demo.py): above verify, sweeps, the
    # figures and the Rerun recorder it records the runs with
    "demo": {*_ANALYSES, "design", "workflows", "verify", "report", "sweeps", "figures"}
    | {"recording"},
    "aeroservo": {*_ANALYSES, "figures", "design", "workflows", "verify", "report", "sweeps"}
    | {"demo", "kernels"},
}
LAYERS["cli"] = set(LAYERS) - {"cli", "aeroservo"}

#: Layers whose imports of analyses must be result types (class names) only.
RESULT_TYPES_ONLY = {"figures": set(_BASE) | {"results"}}

#: ``(file, expression)`` reaches into a class's private members from outside the class, in
#: the class's own module (none left: PERF's staged linearisation removed the last three).
KNOWN_PRIVATE_REACHES: set[tuple[str, str]] = set()

#: Scripts outside the package that still import the CLI (none: keep it so).
KNOWN_SCRIPT_CLI_IMPORTS: set[str] = set()


#: Import cycles still there, each with its owner: sorted module lists of one strongly
#: connected component (none: the split of verify/runs.py broke verify/runs <-> verify/locus).
KNOWN_CYCLES: set[tuple[str, ...]] = set()

#: ``(file, function)`` that write a file directly, each with its reason (not a result file).
KNOWN_DIRECT_WRITES: dict[tuple[str, str], str] = {
    ("aeroservo/report/figures.py", "_png"): "savefig into an in-memory buffer (io.BytesIO)",
    ("aeroservo/verify/ladder.py", "gust_ladder_png"): "savefig into an in-memory buffer",
    ("aeroservo/verify/gust_loads.py", "gust_loads_png"): "savefig into an in-memory buffer",
    ("aeroservo/verify/ramp.py", "speed_ramp_png"): "savefig into an in-memory buffer",
    ("aeroservo/report/browser.py", "check_in_browser"): "a probe copy in a temporary folder",
}

#: Longest function body (lines after the docstring) without a reason in the docstring.
MAX_FUNCTION_LINES = 120
#: ``(file, function)`` over the limit, each with its owner, to be split when they land
#: (none left: SWEEP10 split ``flutter_sweep`` into the per-speed map and its rounds).
KNOWN_LONG_FUNCTIONS: set[tuple[str, str]] = set()


def _modules(folder: Path):
    for path in sorted(folder.rglob("*.py")):
        yield path, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "aeroservo"


def _is_package(module: str) -> bool:
    return (ROOT / Path(*module.split("."))).is_dir()


def _imported(tree: ast.Module, here: str):
    """``(line, module, names)`` of every aeroservo import; names are those of a from-import."""
    package = here if _is_package(here) else here.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "aeroservo":
                    yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, module] if module else base)
            if module.split(".")[0] != "aeroservo":
                continue
            names = tuple(alias.name for alias in node.names)
            if module == "aeroservo":
                # ``from aeroservo import signals`` imports a module; other names are the flat API
                for name in names:
                    if (PACKAGE / f"{name}.py").exists() or (PACKAGE / name).is_dir():
                        yield node.lineno, f"aeroservo.{name}", ()
                    else:
                        yield node.lineno, "aeroservo", (name,)
            else:
                yield node.lineno, module, names


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _defined_names(tree: ast.Module) -> set[str]:
    """Every name a module defines: functions, classes, assignments, attributes it sets."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.alias):
            names.add(node.asname or node.name.split(".")[0])
        elif isinstance(node, ast.Call) and len(node.args) >= 2:
            func, key = node.func, node.args[1]
            setter = (isinstance(func, ast.Name) and func.id == "setattr") or (
                isinstance(func, ast.Attribute) and func.attr == "__setattr__"
            )
            if setter and isinstance(key, ast.Constant) and isinstance(key.value, str):
                names.add(key.value)
    return names


def _class_members(tree: ast.Module) -> dict[str, ast.ClassDef]:
    """Private member name -> the class of this module that defines it."""
    members = {}
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        for node in ast.walk(cls):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node in cls.body:
                name = node.name
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                name = node.attr
            elif isinstance(node, ast.AnnAssign) and node in cls.body:
                name = getattr(node.target, "id", "")
            else:
                continue
            if _is_private(name):
                members.setdefault(name, cls)
    return members


def _outside_attribute_uses(tree: ast.Module):
    """``obj._attr`` nodes where ``obj`` is not ``self``/``cls``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            yield node


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


# --------------------------------------------------------------------------- (a)
def test_no_module_uses_another_modules_private_names():
    problems = []
    for path, tree in _modules(PACKAGE):
        here = _module_name(path)
        defined = _defined_names(tree)
        for line, module, names in _imported(tree, here):
            if module != here and any(_is_private(p) for p in module.split(".")):
                problems.append(f"{_rel(path)}:{line} imports the private module {module}")
            for name in names:
                if module != here and _is_private(name):
                    problems.append(f"{_rel(path)}:{line} imports {module}.{name}")
        for node in _outside_attribute_uses(tree):
            if node.attr not in defined:
                problems.append(f"{_rel(path)}:{node.lineno} uses {ast.unparse(node)}")
    assert not problems, "private names used across modules:\n" + "\n".join(problems)


def test_private_members_are_used_inside_their_class():
    found, problems = set(), []
    for path, tree in _modules(PACKAGE):
        members = _class_members(tree)
        inside = {
            id(node): cls
            for cls in {id(c): c for c in members.values()}.values()
            for node in ast.walk(cls)
        }
        for node in _outside_attribute_uses(tree):
            owner = members.get(node.attr)
            if owner is None or inside.get(id(node)) is owner:
                continue
            key = (_rel(path), ast.unparse(node))
            if key in KNOWN_PRIVATE_REACHES:
                found.add(key)
            else:
                problems.append(
                    f"{key[0]}:{node.lineno} uses {key[1]} outside class {owner.name}; "
                    "make it a public method or property"
                )
    assert not problems, "\n".join(problems)
    stale = KNOWN_PRIVATE_REACHES - found
    assert not stale, f"fixed, so remove from KNOWN_PRIVATE_REACHES: {sorted(stale)}"


# --------------------------------------------------------------------------- (b), (c)
def test_only_the_cli_imports_the_cli():
    problems = [
        f"{_rel(path)}:{line} imports {module}"
        for path, tree in _modules(PACKAGE)
        if _layer(_module_name(path)) != "cli"
        for line, module, _ in _imported(tree, _module_name(path))
        if _layer(module) == "cli"
    ]
    assert not problems, "\n".join(problems)


def test_studies_and_benchmarks_do_not_import_the_cli():
    users, problems = set(), []
    for folder in ("studies", "benchmarks"):
        for path, tree in _modules(ROOT / folder):
            for line, module, _ in _imported(tree, "scripts"):
                if _layer(module) != "cli":
                    continue
                users.add(_rel(path))
                if _rel(path) not in KNOWN_SCRIPT_CLI_IMPORTS:
                    problems.append(f"{_rel(path)}:{line} imports {module}; use the library")
    assert not problems, "\n".join(problems)
    stale = KNOWN_SCRIPT_CLI_IMPORTS - users
    assert not stale, f"fixed, so remove from KNOWN_SCRIPT_CLI_IMPORTS: {sorted(stale)}"


# --------------------------------------------------------------------------- (d)
def test_every_layer_is_in_the_table():
    layers = {_layer(_module_name(path)) for path, _ in _modules(PACKAGE)}
    unknown = layers - set(LAYERS)
    assert not unknown, (
        f"new layers {sorted(unknown)}: add them to LAYERS here and to docs/architecture.md"
    )


def test_imports_follow_the_layer_table():
    problems = []
    for path, tree in _modules(PACKAGE):
        here = _module_name(path)
        layer = _layer(here)
        allowed = LAYERS.get(layer, set())
        for line, module, names in _imported(tree, here):
            target = _layer(module)
            if target == layer:
                continue
            if target not in allowed:
                problems.append(f"{_rel(path)}:{line} ({layer}) imports {module} ({target})")
            elif layer in RESULT_TYPES_ONLY and target not in RESULT_TYPES_ONLY[layer]:
                wrong = [n for n in names if not n[:1].isupper()] or ([] if names else [module])
                if wrong:
                    problems.append(
                        f"{_rel(path)}:{line} ({layer}) imports {wrong} from {module}: "
                        "result types (classes) only"
                    )
    assert not problems, "imports against docs/architecture.md:\n" + "\n".join(problems)


def test_the_layer_table_has_no_cycles():
    def visit(layer, path):
        for below in LAYERS[layer]:
            assert below not in path, f"cycle {' -> '.join([*path, below])}"
            visit(below, [*path, below])

    for layer in LAYERS:
        if layer != "cli":
            visit(layer, [layer])


# --------------------------------------------------------------------------- flat API, __all__
def _target_names(node: ast.Assign | ast.AnnAssign) -> list[str]:
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    return [getattr(t, "id", "") for t in targets]


def test_flat_api_table_matches_all_and_resolves():
    import aeroservo as asv

    assert set(asv.__all__) == {*asv._EXPORTS, *asv._MODULES, "__version__"}
    assert list(asv.__all__) == sorted(asv.__all__)
    for name in asv.__all__:
        assert getattr(asv, name) is not None, name
    for name, module in asv._EXPORTS.items():
        assert getattr(importlib.import_module(module), name) is getattr(asv, name)
    with pytest.raises(AttributeError):
        asv.no_such_name  # noqa: B018


def test_flat_api_type_checking_imports_are_the_table():
    """The ``if TYPE_CHECKING:`` imports that IDEs read name exactly the flat API's table."""
    import aeroservo as asv

    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    blocks = [
        node
        for node in tree.body
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING"
    ]
    assert len(blocks) == 1
    names = [
        alias.asname or alias.name
        for node in blocks[0].body
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    ]
    assert sorted(names) == sorted(asv.__all__)


def test_import_aeroservo_imports_no_layer():
    code = (
        "import sys, aeroservo; "
        "print(sorted(m for m in sys.modules if m.startswith('aeroservo.') or m == 'numpy'))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]", out.stdout


def test_every_module_has_a_correct_all():
    problems = []
    for path, tree in _modules(PACKAGE):
        name = _module_name(path)
        literal = [
            node
            for node in tree.body
            if isinstance(node, ast.Assign | ast.AnnAssign) and "__all__" in _target_names(node)
        ]
        if not literal:
            problems.append(f"{_rel(path)} has no __all__")
            continue
        if name.endswith("__main__"):
            continue  # running it is the point; nothing to export
        module = importlib.import_module(name)
        missing = [n for n in module.__all__ if not hasattr(module, n)]
        if missing:
            problems.append(f"{_rel(path)}: __all__ names {missing} that do not exist")
    assert not problems, "\n".join(problems)


# --------------------------------------------------------------------------- (e)
def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of a function after its docstring (signature and docstring not counted)."""
    body = node.body
    if ast.get_docstring(node) is not None and len(body) > 1:
        body = body[1:]
    return node.end_lineno - body[0].lineno + 1


def test_no_function_is_long_without_a_reason():
    found, problems = set(), []
    for path, tree in _modules(PACKAGE):
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            lines = _body_lines(node)
            if lines <= MAX_FUNCTION_LINES or "Why long:" in (ast.get_docstring(node) or ""):
                continue
            key = (_rel(path), node.name)
            if key in KNOWN_LONG_FUNCTIONS:
                found.add(key)
            else:
                problems.append(
                    f"{key[0]}:{node.lineno} {node.name} has {lines} lines (> "
                    f"{MAX_FUNCTION_LINES}): split it, or say 'Why long:' in its docstring"
                )
    assert not problems, "\n".join(problems)
    stale = KNOWN_LONG_FUNCTIONS - found
    assert not stale, f"fixed, so remove from KNOWN_LONG_FUNCTIONS: {sorted(stale)}"


# --------------------------------------------------------------------------- (f)
def test_no_module_imports_the_top_package():
    """Only ``aeroservo/__init__.py`` is the flat API; a layer importing it imports upward."""
    problems = [
        f"{_rel(path)}:{line} imports {'aeroservo.' + names[0] if names else 'aeroservo'} "
        "from the top package; import it from its layer (the version: aeroservo.version)"
        for path, tree in _modules(PACKAGE)
        if _module_name(path) != "aeroservo"
        for line, module, names in _imported(tree, _module_name(path))
        if module == "aeroservo"
    ]
    assert not problems, "\n".join(problems)


# --------------------------------------------------------------------------- (g)
def _module_exists(module: str) -> bool:
    path = ROOT / Path(*module.split("."))
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


def _module_graph() -> dict[str, dict[str, int]]:
    """Module -> {imported module: first line}, every import statement (functions too).

    ``from pkg import sub`` with ``sub`` a module is an arrow to ``pkg.sub``; any other
    from-import is an arrow to the module named (a package: its ``__init__``). The parent
    packages Python imports on the way are not arrows (every submodule would otherwise close
    a loop with its package's ``__init__``).
    """
    graph: dict[str, dict[str, int]] = {}
    for path, tree in _modules(PACKAGE):
        here = _module_name(path)
        arrows = graph.setdefault(here, {})
        for line, module, names in _imported(tree, here):
            targets = [f"{module}.{n}" for n in names if _module_exists(f"{module}.{n}")]
            if len(targets) < len(names) or not names:
                targets.append(module)
            for target in targets:
                if target != here and _module_exists(target):
                    arrows.setdefault(target, line)
    return graph


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph.get(node, {}):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_cycle_finder_finds_a_planted_loop():
    graph = {"a": {"b": 1}, "b": {"c": 2}, "c": {"a": 3}, "d": {"a": 4}, "e": {}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_no_import_cycle_between_modules():
    graph = _module_graph()
    assert len(graph) > 100  # the graph holds the whole package
    found, problems = set(), []
    for component in _cycles(graph):
        if tuple(component) in KNOWN_CYCLES:
            found.add(tuple(component))
            continue
        members = set(component)
        arrows = [
            f"{a} -> {b} (line {line})"
            for a in component
            for b, line in graph[a].items()
            if b in members
        ]
        problems.append(f"cycle {sorted(component)}: " + "; ".join(arrows))
    assert not problems, "import cycles (function-level imports count):\n" + "\n".join(problems)
    stale = KNOWN_CYCLES - found
    assert not stale, f"broken, so remove from KNOWN_CYCLES: {sorted(stale)}"


# --------------------------------------------------------------------------- (h)
def _architecture_doc() -> str:
    return (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")


def test_architecture_doc_names_every_layer_and_subpackage():
    doc = _architecture_doc()
    subpackages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    modules = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert subpackages <= set(LAYERS) and modules <= set(LAYERS)
    missing = sorted(name for name in set(LAYERS) | subpackages if f"`{name}`" not in doc)
    assert not missing, f"docs/architecture.md does not name the layers {missing} (as `name`)"
    table = [line for line in doc.splitlines() if line.startswith("| `")]
    rows = {name for line in table for name in _backticked(line.split("|")[1])}
    assert set(LAYERS) <= rows, (
        f"docs/architecture.md's layer table has no row for {sorted(set(LAYERS) - rows)}"
    )


def _backticked(text: str) -> set[str]:
    parts = text.split("`")
    return {parts[k] for k in range(1, len(parts), 2)}


def test_architecture_doc_names_every_flat_export():
    import aeroservo as asv

    named = _backticked(_architecture_doc())
    missing = sorted(set(asv.__all__) - named)
    assert not missing, f"docs/architecture.md's Python API table lacks {missing}"


# --------------------------------------------------------------------------- (i)
_WRITING_METHODS = {"write_text", "write_bytes", "to_netcdf", "savez", "savez_compressed"}
_WRITING_METHODS |= {"savefig", "dump", "to_csv", "to_parquet", "to_zarr"}


def _handed_to_atomic_write(tree: ast.Module) -> tuple[set[str], set[int]]:
    """Function names and lambdas passed as the writer of ``atomic_write(path, writer)`` (and
    the functions such a lambda calls)."""
    names: set[str] = set()
    lambdas: set[int] = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call) or len(node.args) < 2:
            continue
        func = node.func
        if getattr(func, "id", getattr(func, "attr", "")) not in (
            "atomic_write",
            "atomic_write_npz",
        ):
            continue
        writer = node.args[1]
        if isinstance(writer, ast.Name):
            names.add(writer.id)
        elif isinstance(writer, ast.Lambda):
            lambdas.add(id(writer))
            names |= {
                sub.func.id
                for sub in ast.walk(writer.body)
                if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Name)
            }
    return names, lambdas


def _is_writing_call(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    func = node.func
    if isinstance(func, ast.Attribute):
        return func.attr in _WRITING_METHODS
    if isinstance(func, ast.Name) and func.id == "open" and len(node.args) >= 2:
        mode = node.args[1]
        return isinstance(mode, ast.Constant) and bool(set(str(mode.value)) & set("wax+"))
    return False


def test_every_file_is_written_atomically():
    found, problems = set(), []
    for path, tree in _modules(PACKAGE):
        if path == PACKAGE / "fileio.py":
            continue  # the one home of the atomic write itself
        parents = {id(c): n for n in ast.walk(tree) for c in ast.iter_child_nodes(n)}
        names, lambdas = _handed_to_atomic_write(tree)
        for node in filter(_is_writing_call, ast.walk(tree)):
            up, ok, where = parents.get(id(node)), False, "<module>"
            while up is not None:
                if isinstance(up, ast.Lambda):
                    ok, where = id(up) in lambdas, "<lambda>"
                    break
                if isinstance(up, ast.FunctionDef | ast.AsyncFunctionDef):
                    ok, where = up.name in names, up.name
                    break
                up = parents.get(id(up))
            key = (_rel(path), where)
            if ok:
                continue
            if key in KNOWN_DIRECT_WRITES:
                found.add(key)
            else:
                problems.append(
                    f"{key[0]}:{node.lineno} {ast.unparse(node.func)} in {where}: write through "
                    "aeroservo.fileio.atomic_write(path, writer)"
                )
    assert not problems, "\n".join(problems)
    stale = set(KNOWN_DIRECT_WRITES) - found
    assert not stale, f"fixed, so remove from KNOWN_DIRECT_WRITES: {sorted(stale)}"
