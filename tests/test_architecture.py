"""The layering of docs/architecture.md holds: each module imports only those above it.

The table in docs/architecture.md lists the modules top-down; a module may
import (at module level or inside a function) only modules listed before it.
The test reads both the table and every ``from . import`` / ``from .x import``
statement of the package, so a new import that breaks the layering, or a
module missing from the table, fails here.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "biarticular"


def _table_order() -> list[str]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    return re.findall(r"^\| `(\w+)` \|", text, flags=re.MULTILINE)


def _package_imports(path: Path) -> set[str]:
    """The package modules ``path`` imports (relative imports, any depth)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:  # from .x import y
                found.add(node.module.split(".")[0])
            else:  # from . import x, y
                found.update(alias.name for alias in node.names)
    return found


def test_every_module_is_in_the_table():
    order = _table_order()
    modules = {p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")}
    assert modules - set(order) == set(), "modules missing from docs/architecture.md"
    assert set(order) - modules == set(), "docs/architecture.md lists modules that do not exist"


def test_modules_import_only_those_above_them():
    order = _table_order()
    rank = {name: i for i, name in enumerate(order)}
    wrong = []
    for name in order:
        for dep in sorted(_package_imports(PACKAGE / f"{name}.py")):
            if dep in rank and rank[dep] >= rank[name]:
                wrong.append(f"{name} imports {dep}, listed below it")
    assert wrong == []
