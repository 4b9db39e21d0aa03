"""The package's shape: stage subpackages, no import cycle, layers that point one way."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "hyperseed_nb"
STAGES = (
    "field",
    "topology",
    "seeding",
    "tracing",
    "render",
    "widget",
    "io",
    "sources",
    "evaluate",
)


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        rel = p.relative_to(PKG.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = p
    return out


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """Package modules imported by one module (module level and function level)."""
    is_pkg = path.name == "__init__.py"
    base = name if is_pkg else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                mod = ".".join(parts + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        for t in targets:
            while t and t not in mods:
                t = t.rpartition(".")[0]
            if t and t != name and t.startswith("hyperseed_nb") and t != "hyperseed_nb":
                out.add(t)
    return out


@pytest.fixture(scope="module")
def graph():
    mods = _modules()
    # a package's own __init__ importing its children is not an edge between stages
    return {
        n: {t for t in _imports(n, p, mods) if not t.startswith(n + ".")} for n, p in mods.items()
    }


def test_no_import_cycle(graph):
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(n, stack):
        state[n] = 1
        for m in graph.get(n, ()):
            if state.get(m) == 1:
                cycle.extend(stack[stack.index(m) :] + [m])
                return True
            if state.get(m) is None and visit(m, stack + [m]):
                return True
        state[n] = 2
        return False

    for n in graph:
        if state.get(n) is None and visit(n, [n]):
            break
    assert not cycle, " -> ".join(cycle)


def test_stage_subpackages_and_file_sizes():
    for stage in STAGES:
        assert (PKG / stage / "__init__.py").exists(), stage
    long = {
        str(p.relative_to(PKG)): n
        for p in PKG.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 500
    }
    assert not long, f"files over 500 lines: {long}"


def test_tracer_knows_nothing_of_topology_or_seeding(graph):
    for name, deps in graph.items():
        if name.startswith("hyperseed_nb.tracing"):
            bad = {
                d for d in deps if d.startswith(("hyperseed_nb.topology", "hyperseed_nb.seeding"))
            }
            assert not bad, (name, bad)


def test_lower_stages_do_not_import_higher_ones(graph):
    # the pipeline offers each field's scene, so it sits above the meshes it asks for
    order = ["field", "topology", "tracing", "seeding", "render", "pipeline", "widget"]
    for name, deps in graph.items():
        own = name.split(".")[1] if "." in name else ""
        if own not in order:
            continue
        for d in deps:
            other = d.split(".")[1]
            if other in order:
                assert order.index(other) <= order.index(own), f"{name} imports {d}"


def test_l_n_is_read_from_attrs_in_one_place():
    reads = []
    pattern = re.compile(r"""attrs(\.get\(\s*["']l_n["']|\[\s*["']l_n["']\s*\](?!\s*=[^=]))""")
    for p in PKG.rglob("*.py"):
        for k, line in enumerate(p.read_text().splitlines(), 1):
            if pattern.search(line):
                reads.append(f"{p.relative_to(PKG)}:{k}")
    assert len(reads) == 1 and reads[0].startswith("field/context.py:"), reads
