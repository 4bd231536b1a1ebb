"""The package's structure: no import cycle, every package imports only the layers below it, a short top level
and short modules (docs/ARCHITECTURE.md describes what this checks).

Every ``import`` of the package counts, wherever it sits: at the top, inside a function, under
``TYPE_CHECKING``, and a ``"dualmotor_cli.module"`` or ``"dualmotor_cli.module:function"`` string (an import
made by ``importlib`` later).  Two kinds of string are not imports: a logger's name and the module a
subprocess runs (``[python, "-m", "dualmotor_cli.cli"]``).
"""

from __future__ import annotations

import ast
import functools
import re
from collections.abc import Iterator
from pathlib import Path

PACKAGE = "dualmotor_cli"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

_MODULE_STRING = re.compile(rf"^{PACKAGE}(\.\w+)+(:\w+)?$")

#: The layers, bottom first: a unit (top-level module or package) imports only units of the layers below its own,
#: so units of one layer are independent of each other.  Inside a unit its modules may import each other
#: (without a cycle).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("constants", "reference", "util"),  # facts of the hardware; the thesis's numbers; plumbing
    ("config",),  # YAML composed with provenance, the one validator
    ("experiments",),  # the experiment registry (pure data)
    ("defaults",),  # every parameter's default, read from the base YAML
    ("rack", "control", "strategies", "trajectories", "scenarios"),  # the models (pure)
    ("sim",),  # the numba core
    ("analysis",),  # one run's time series: metrics, control setting, figure
    ("logs",),  # a rack's logs: raw logs, TwinCAT exports
    ("run",),  # one run end to end, its directory, a sweep's results log
    ("identify",),  # identification of the rack, replay
    ("chapter6", "plc"),  # the thesis's report; the live PLC link (ADS: push, record, the twin as a PLC)
    ("studies",),  # many runs: ensembles, sweeps, tuning, calibration, sensitivity, bench
    ("cli",),  # Typer only
)

#: Most modules the top level of the package may hold besides its packages (``__init__.py`` counted).
MAX_TOP_LEVEL_MODULES = 8
#: Longest module, in lines, unless its docstring says why it is one topic (contains "one topic").
MAX_LINES = 600
#: Modules that may be longer without saying so: one topic each by their name (chapter 3's trajectories, the
#: TwinCAT Scope View format).
LONG_BY_NATURE = {"trajectories", "logs.twincat"}


def modules(root: Path = ROOT) -> dict[str, tuple[Path, bool]]:
    """Every module of the package: dotted name without the package prefix -> (file, is a package)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


def _owner(name: str, mods: dict) -> str | None:
    """The module that ``name`` (dotted, without the package prefix) is or lies in."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def _is_subprocess_or_logger(node: ast.Constant, parent: ast.AST | None) -> bool:
    if isinstance(parent, ast.Call) and getattr(parent.func, "attr", getattr(parent.func, "id", "")) == "getLogger":
        return True
    if isinstance(parent, (ast.List, ast.Tuple)):
        i = parent.elts.index(node)
        before = parent.elts[i - 1] if i else None
        return isinstance(before, ast.Constant) and before.value == "-m"
    return False


_FUNCTIONS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)


def _walk(tree: ast.AST, expressions: bool = True):
    """Every node with its parent and whether a function encloses it (one pass; no parent map).

    Without ``expressions`` only statements are visited (an import is a statement, and no expression holds one).
    """
    stack: list[tuple[ast.AST, ast.AST | None, bool]] = [(tree, None, False)]
    while stack:
        node, parent, in_function = stack.pop()
        yield node, parent, in_function
        inner = in_function or isinstance(node, _FUNCTIONS)
        stack.extend(
            (child, node, inner)
            for child in ast.iter_child_nodes(node)
            if expressions or not isinstance(child, ast.expr)
        )


def imports(module: str, mods: dict) -> Iterator[tuple[str, int, bool]]:
    """``(imported module, line, inside a function)`` for every internal import of ``module``."""
    path, is_pkg = mods[module]
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    # a module named in a string ("pkg.mod:func") needs the expressions walked; most files name none
    strings = f'"{PACKAGE}.' in text or f"'{PACKAGE}." in text
    here = [PACKAGE, *module.split(".")] if module else [PACKAGE]
    pkg = here if is_pkg else here[:-1]

    def target(dotted: str) -> str | None:
        if dotted != PACKAGE and not dotted.startswith(PACKAGE + "."):
            return None
        return _owner(dotted.removeprefix(PACKAGE).lstrip("."), mods)

    for node, parent, in_function in _walk(tree, expressions=strings):
        found: list[str | None] = []
        if isinstance(node, ast.Import):
            found = [target(a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = (
                ".".join(pkg[: len(pkg) - node.level + 1] + ([node.module] if node.module else []))
                if node.level
                else (node.module or "")
            )
            for a in node.names:
                sub = target(f"{base}.{a.name}")
                found.append(sub if sub is not None and sub.endswith(a.name) else target(base))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _MODULE_STRING.match(node.value):
            if not _is_subprocess_or_logger(node, parent):
                found = [target(node.value.partition(":")[0])]
        for t in found:
            if t is not None and t != module:
                yield t, node.lineno, in_function


def graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the modules it imports (all kinds of import counted)."""
    return {m: set(ts) for m, ts in _graph(root).items()}


@functools.lru_cache(maxsize=4)
def _graph(root: Path) -> dict[str, frozenset[str]]:
    # one walk of the package's files serves every check of a session (each took ~1 s on its own)
    mods = modules(root)
    return {m: frozenset(t for t, _, _ in imports(m, mods)) for m in mods}


def cycles(edges: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(tuple(sorted(comp)))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def import_statements(root: Path = ROOT) -> tuple[int, int]:
    """``(inside functions, all)``: the package's internal import statements (docs/ARCHITECTURE.md's counts)."""
    inside = total = 0
    for path, _ in modules(root).values():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node, _, in_function in _walk(tree, expressions=False):
            internal = (
                isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith(PACKAGE))
            ) or (isinstance(node, ast.Import) and any(a.name.startswith(PACKAGE) for a in node.names))
            if internal:
                total += 1
                inside += in_function
    return inside, total


def test_no_import_cycle():
    assert cycles(graph()) == []


def test_every_package_imports_only_the_layers_below_it():
    rank = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
    edges = graph()
    units = {m.split(".")[0] for m in edges if m}
    assert units == set(rank), "every top-level module and package has its layer"
    upward = [
        f"{m} -> {t}"
        for m, targets in sorted(edges.items())
        for t in sorted(targets)
        if m and (not t or (m.split(".")[0] != t.split(".")[0] and rank[t.split(".")[0]] >= rank[m.split(".")[0]]))
    ]
    assert upward == []


def test_the_log_sources_import_only_the_schema():
    """pvlib iotools style: one module per source, none imports another; the package's ``read_log`` dispatches."""
    edges = graph()
    for source in ("logs.rawlog", "logs.twincat", "logs.conversion"):
        assert {t for t in edges[source] if t.startswith("logs")} <= {"logs.schema"}, source


def test_the_top_level_is_short():
    top = sorted(p.name for p in ROOT.glob("*.py"))
    assert len(top) <= MAX_TOP_LEVEL_MODULES, top


def test_a_long_module_says_why_it_is_one_topic():
    long = []
    for name, (path, _) in modules().items():
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > MAX_LINES and name not in LONG_BY_NATURE:
            doc = ast.get_docstring(ast.parse(text)) or ""
            if "one topic" not in doc.lower():
                long.append(name)
    assert long == []


def test_the_check_sees_imports_in_functions_type_checking_and_strings(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from . import b\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .sub import c\n")
    (pkg / "sub" / "c.py").write_text('X = "dualmotor_cli.a:f"\n')
    (pkg / "d.py").write_text(
        'import logging\nlog = logging.getLogger("dualmotor_cli.a")\nCMD = ["-m", "dualmotor_cli.a"]\n'
    )
    edges = graph(pkg)
    assert edges["a"] == {"b"} and edges["b"] == {"sub.c"} and edges["sub.c"] == {"a"} and edges["d"] == set()
    assert cycles(edges) == [("a", "b", "sub.c")]
