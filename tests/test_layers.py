"""The package's import graph goes one way: from the CLI down to the closure maths.

Every import is counted, the lazy ones inside functions included (they are the ones that
used to hide the cycles: geometry <-> kinematics, simulation -> cli, campaign <-> experiments).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "parallel_ctc"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (absolute or relative, at any depth of the file)."""
    files = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in files else target for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "parallel_ctc":
                targets = [node.module]
            elif isinstance(node, ast.Import):  # `import parallel_ctc.robots`: a data package outside ROOT
                targets = [a.name for a in node.names if a.name in files]
            for t in targets:
                while t not in files and "." in t:  # parallel_ctc.cli.common.X -> the module
                    t = t.rsplit(".", 1)[0]
                if t in files and t != mod:
                    deps.add(t)
        graph[mod] = deps
    return graph


def _reachable(graph, start):
    seen, stack = set(), [start]
    while stack:
        for nxt in graph.get(stack.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return seen


GRAPH = import_graph()


def test_the_graph_is_read():
    # the reader sees relative, lazy and package imports (else the tests below prove nothing)
    assert "parallel_ctc.kinematics" in GRAPH["parallel_ctc.dynamics"]
    assert "parallel_ctc.cli.common" in GRAPH["parallel_ctc.cli.runs"]
    assert "parallel_ctc.cli.runs" in GRAPH["parallel_ctc.cli"]  # `from . import runs` inside build_parser
    assert "parallel_ctc.hotpath" in GRAPH["parallel_ctc.description.model"]  # a lazy import
    assert "parallel_ctc.geometry" in GRAPH["parallel_ctc.description.mobility"]  # two levels up (from ..)


def test_no_import_cycle():
    cycles = sorted({tuple(sorted((a, b))) for a in GRAPH for b in GRAPH[a] if a in _reachable(GRAPH, b)})
    assert cycles == [], f"modules importing each other (directly or through others): {cycles}"


def test_only_the_cli_imports_the_cli():
    offenders = {m: sorted(d for d in deps if d.startswith("parallel_ctc.cli")) for m, deps in GRAPH.items()
                 if not m.startswith("parallel_ctc.cli") and m != "parallel_ctc.__main__"}
    assert {m: d for m, d in offenders.items() if d} == {}


@pytest.mark.parametrize("low,high", [("parallel_ctc.geometry", "parallel_ctc.kinematics"),
                                      ("parallel_ctc.kinematics", "parallel_ctc.dynamics"),
                                      ("parallel_ctc.dynamics", "parallel_ctc.control"),
                                      ("parallel_ctc.control", "parallel_ctc.simulation"),
                                      ("parallel_ctc.simulation", "parallel_ctc.campaign")])
def test_lower_layers_do_not_reach_higher_ones(low, high):
    assert high not in _reachable(GRAPH, low)
    assert low in _reachable(GRAPH, high)


def test_every_subpackage_is_installed():
    # pyproject lists the packages by hand: one left out works in an editable install and is
    # missing from a wheel (CI installs the wheel)
    import tomllib

    listed = set(tomllib.loads((ROOT.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {_module_name(p.parent / "__init__.py") for p in ROOT.rglob("__init__.py")}
    assert found - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
