"""The import graph keeps the layers (docs/architecture.md, "Layers").

``schemas/`` is the bottom layer and imports nothing of the project's other packages;
``agents/`` and ``world/`` import only ``schemas/``, never each other nor ``tools/``;
``tools/`` sits on top and may import all three; no package imports ``tests/``.

Every module's imports are read with :mod:`ast`, so imports inside functions, under
``if TYPE_CHECKING:`` and ``importlib.import_module("...")`` calls with a literal name
count as much as those at the top of a file.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: package -> the project packages it may import (besides itself)
ALLOWED: dict[str, frozenset[str]] = {
    "schemas": frozenset(),
    "agents": frozenset({"schemas"}),
    "world": frozenset({"schemas"}),
    "tools": frozenset({"schemas", "agents", "world"}),
}
PROJECT = frozenset(ALLOWED) | {"tests"}

#: Violations that exist today, as (importing file, imported module): none. Never add one;
#: move the shared piece down a layer instead (as scenario files went to schemas/).
KNOWN_VIOLATIONS: frozenset[tuple[str, str]] = frozenset()


def imports_of(source: str, *, package: str = "") -> list[tuple[int, str]]:
    """``(line, dotted module name)`` of every import in ``source``, at any depth.

    ``package`` (e.g. ``"agents"``) resolves relative imports. ``from a.b import c``
    gives ``a.b``; ``importlib.import_module("a.b")`` and ``__import__("a.b")`` with a
    literal name give ``a.b``.
    """
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                base = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.append((node.lineno, name))
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            called = (
                func.attr
                if isinstance(func, ast.Attribute)
                else func.id
                if isinstance(func, ast.Name)
                else ""
            )
            first = node.args[0]
            if (
                called in ("import_module", "__import__")
                and isinstance(first, ast.Constant)
                and isinstance(first.value, str)
            ):
                found.append((node.lineno, first.value))
    return found


def project_modules() -> list[Path]:
    """Every ``.py`` file of the four packages, subpackages included."""
    return sorted(p for pkg in ALLOWED for p in (ROOT / pkg).rglob("*.py"))


def violations() -> list[tuple[str, int, str]]:
    """``(file, line, imported module)`` of every import against the layers."""
    bad = []
    for path in project_modules():
        rel = path.relative_to(ROOT)
        own = rel.parts[0]
        package = ".".join(rel.parent.parts)
        for line, name in imports_of(path.read_text(encoding="utf-8"), package=package):
            top = name.split(".")[0]
            if top in PROJECT and top != own and top not in ALLOWED[own]:
                bad.append((rel.as_posix(), line, name))
    return bad


def test_every_package_is_read():
    packages = {p.relative_to(ROOT).parts[0] for p in project_modules()}
    assert packages == set(ALLOWED)
    assert len(project_modules()) > 50


def test_no_import_runs_against_the_layers():
    new = [(f, line, m) for f, line, m in violations() if (f, m) not in KNOWN_VIOLATIONS]
    assert not new, (
        "imports against the layers (schemas < agents, world < tools; agents and world never "
        "import each other): "
        + "; ".join(f"{f}:{line} imports {m}" for f, line, m in new)
        + ". Move what both need down into schemas/ (or the caller up into tools/); "
        "do not add it to KNOWN_VIOLATIONS."
    )


def test_the_known_violations_still_exist():
    stale = KNOWN_VIOLATIONS - {(f, m) for f, _line, m in violations()}
    assert not stale, f"these imports are gone, delete them from KNOWN_VIOLATIONS: {sorted(stale)}"


@pytest.mark.parametrize(
    ("source", "package", "expected"),
    [
        ("import world.sim\n", "agents", "world.sim"),
        ("def f():\n    from world.sim import Sim\n", "agents", "world.sim"),
        (
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from tools import run\n",
            "world",
            "tools",
        ),
        ("import importlib\nimportlib.import_module('tools.plot')\n", "schemas", "tools.plot"),
        ("from . import gp\n", "agents", "agents"),
        ("from ..model import RunState\n", "tools.viewer.sub", "tools.viewer.model"),
    ],
)
def test_the_reader_finds_imports_at_any_depth(source, package, expected):
    assert expected in [name for _line, name in imports_of(source, package=package)]
