"""The layering of docs/architecture.md holds: each module imports only those above it.

The table in docs/architecture.md lists the modules top-down; a module may
import (at module level or inside a function) only modules listed before it.
A package (a directory of ``biarticular/`` with an ``__init__.py``) is one
module of the table: the relative imports of its files are resolved to the
top-level module they reach (``from ..x import y`` inside it is ``x``), and
imports between files of the same package are free. The test reads both the
table and every ``from . import`` / ``from .x import`` statement (and any
absolute ``biarticular.x`` import) of every file, so a new import that breaks
the layering, or a module missing from the table, fails here.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "biarticular"

#: The one allowed kind of upward import: a lazy compatibility alias, imported
#: by a module-level ``__getattr__`` on first access. The command handlers
#: moved to the ``cli`` package (at the bottom of the table), and their old
#: names stay importable from where docs/api.md documented them.
#: (module, module it imports, name imported) -> why.
LAZY_ALIASES = {
    ("viz", "cli", "cli_view"): "viz.cli_view, the handler of `biarticular view`",
    ("reproduce", "cli", "cli_reproduce"): "reproduce.cli_reproduce, `biarticular reproduce`",
    ("reproduce", "cli", "cli_simulate"): "reproduce.cli_simulate, `biarticular simulate`",
}


def _table_order() -> list[str]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    return re.findall(r"^\| `(\w+)` \|", text, flags=re.MULTILINE)


def _modules() -> dict[str, list[Path]]:
    """Top-level module name -> its files: ``x.py``, or every ``.py`` of package ``x/``."""
    out = {p.stem: [p] for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")}
    for init in PACKAGE.glob("*/__init__.py"):
        out[init.parent.name] = sorted(init.parent.rglob("*.py"))
    return out


def _dotted_package(path: Path) -> list[str]:
    """The package a file's relative imports start from, e.g. ["biarticular", "viz"]."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return parts[:-1]  # x.py and x/__init__.py alike: the directory holding the file


def _imports(path: Path) -> list[tuple[str, str, str | None]]:
    """(top-level module, name imported, enclosing top-level function) for each import.

    The module is the first component below ``biarticular`` of the resolved
    import; for ``from . import x`` / ``from .. import x`` it is the name ``x``
    when that lands on ``biarticular`` itself. The function is the name of the
    module-level ``def`` the import sits in, or None at module level.
    """
    tree = ast.parse(path.read_text())
    package = _dotted_package(path)
    found = []

    def visit(node: ast.AST, function: str | None) -> None:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            else:
                target = (node.module or "").split(".")
            if target[:1] == ["biarticular"]:
                for alias in node.names:
                    full = target + [alias.name] if len(target) == 1 else target
                    found.append((full[1], alias.name, function))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                target = alias.name.split(".")
                if target[0] == "biarticular" and len(target) > 1:
                    found.append((target[1], alias.name, function))
        for child in ast.iter_child_nodes(node):
            inner = function
            if function is None and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                inner = child.name if node is tree else "<nested>"
            visit(child, inner)

    visit(tree, None)
    return found


def test_every_module_is_in_the_table():
    order = _table_order()
    modules = set(_modules())
    assert modules - set(order) == set(), "modules missing from docs/architecture.md"
    assert set(order) - modules == set(), "docs/architecture.md lists modules that do not exist"
    assert len(order) == len(set(order)), "docs/architecture.md lists a module twice"


def test_modules_import_only_those_above_them():
    order = _table_order()
    rank = {name: i for i, name in enumerate(order)}
    files = _modules()
    wrong = []
    for name in order:
        for path in files[name]:
            where = path.relative_to(ROOT)
            for dep, imported, function in _imports(path):
                if dep == name or dep not in rank or rank[dep] < rank[name]:
                    continue
                if (name, dep, imported) in LAZY_ALIASES and function == "__getattr__":
                    continue
                wrong.append(f"{where} imports {dep} ({imported}), listed below {name}")
    assert wrong == []


def test_lazy_aliases_are_lazy_and_resolve():
    """Each allowed upward import sits in a module-level ``__getattr__`` and works."""
    files = _modules()
    for (name, dep, imported), why in LAZY_ALIASES.items():
        sites = [
            function
            for path in files[name]
            for d, i, function in _imports(path)
            if (d, i) == (dep, imported)
        ]
        assert sites and all(f == "__getattr__" for f in sites), (
            f"{why}: must be imported only inside {name}'s module-level __getattr__, got {sites}"
        )
        module = importlib.import_module(f"biarticular.{name}")
        assert callable(getattr(module, imported)), why


def test_every_subpackage_is_shipped():
    """pyproject.toml lists the packages explicitly (urdf/ is mapped in): a
    subpackage missing there is absent from a non-editable install."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"])
    found = {"biarticular." + p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert found - listed == set(), "subpackages missing from pyproject.toml's packages"
