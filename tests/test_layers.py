"""The house's one-way data flow, checked on the source: every import (function-level ones
included) goes from a layer to one below it, and no modules import each other in a circle."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "uavplan"

#: Each subpackage (or top-level module) and its layer: imports may only point to lower layers
#: (or within the same subpackage). The package root composes the API and may import anything.
LAYERS = {
    "version": 0, "errors": 0, "limits": 0.1, "workspace": 0.1, "files": 0.2, "scenarios": 0,
    "terrain": 1, "airspace": 2, "model": 3, "optimize": 3, "planning": 4, "experiment": 5,
    "export": 6, "viz": 6, "fleet": 6.5, "cli": 7,
}


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    rel = Path(*name.split("."))
    return (SRC.parent / rel.with_suffix(".py")).exists() or (SRC.parent / rel).is_dir()


def import_graph() -> dict[str, set[str]]:
    """Module → the uavplan modules it imports, anywhere in its body."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in SRC.rglob("*.py"):
        name = _module(path)
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target.startswith("uavplan"):
                    continue
                subs = [f"{target}.{a.name}" for a in node.names if _is_module(f"{target}.{a.name}")]
                graph[name].update(subs if len(subs) == len(node.names) else [target, *subs])
            elif isinstance(node, ast.Import):
                graph[name].update(a.name for a in node.names if a.name.startswith("uavplan"))
    return graph


def _layer_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_import_points_down():
    wrong = []
    for src, targets in import_graph().items():
        a = _layer_of(src)
        if a in ("", "__main__"):
            continue
        for dst in targets:
            b = _layer_of(dst)
            if b and b != a and LAYERS[b] >= LAYERS[a]:
                wrong.append(f"{src} -> {dst}")
    assert not wrong, "imports against the flow: " + ", ".join(sorted(wrong))


def test_every_subpackage_has_a_layer():
    assert {p.name if p.is_dir() else p.stem for p in SRC.iterdir()
            if not p.name.startswith("_") and (p.is_dir() or p.suffix == ".py")} <= set(LAYERS)


def test_no_module_circles():
    graph = import_graph()
    seen: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        seen[node] = 1
        stack.append(node)
        for nxt in graph.get(node, ()):
            if nxt == node.rsplit(".", 1)[0]:
                continue  # a submodule reading its own package's __init__ (already loaded)
            if seen.get(nxt) == 1:
                pytest.fail("import circle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            if nxt not in seen:
                visit(nxt)
        stack.pop()
        seen[node] = 2

    for module in sorted(graph):
        if module not in seen:
            visit(module)


def test_model_is_a_quarter_at_most():
    def lines(paths):
        return sum(len(p.read_text(encoding="utf-8").splitlines()) for p in paths)

    total = lines(SRC.rglob("*.py"))
    assert lines((SRC / "model").rglob("*.py")) <= 0.25 * total
