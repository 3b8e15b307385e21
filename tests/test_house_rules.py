"""The rules of the house (DESIGN.md), checked on the source: who may import whom, no import circle,
small modules, one home for the shared vocabulary.

Imports are read with :mod:`ast` (module level and inside functions alike), so a rule cannot be
dodged by importing late.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("common", "dbc", "plant", "ecu", "rig")
MAX_LINES = 300
LONG_ALLOWED = {"plant/kernel.py"}  # the equations of motion in one numba kernel
RIG_TOP_ALLOWED = {"__init__.py", "__main__.py", "can_logger.py", "errors.py"}  # can_logger: the old `python -m`
# name; errors: the root of the one error hierarchy every subpackage raises from


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in (*PACKAGES, "benchmarks"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Project modules that ``name`` imports (``from a.b import c`` counts a.b.c if that is a module)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, base] if base else parent)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for t in targets:
            if t not in MODULES and f"{package}.{t}" in MODULES:  # a script importing its sibling by bare name
                t = f"{package}.{t}"
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _top(name: str) -> str:
    return name.split(".")[0]


def test_no_import_circle():
    """Depth-first search over the project's import graph; a back edge is a circle."""
    state: dict[str, int] = {}
    circles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(GRAPH[node]):
            if state.get(nxt) == 1:
                circles.append([*stack[stack.index(nxt):], nxt])
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for name in sorted(GRAPH):
        if name not in state:
            visit(name, [name])
    assert circles == []


@pytest.mark.parametrize(("importer", "forbidden"), [
    ("common", {"dbc", "plant", "ecu", "rig", "benchmarks"}),
    ("dbc", {"plant", "ecu", "rig", "benchmarks"}),
    ("plant", {"ecu", "rig", "benchmarks"}),
    ("ecu", {"plant", "rig", "benchmarks"}),
])
def test_layer_rules(importer, forbidden):
    bad = {(n, t) for n, targets in GRAPH.items() if _top(n) == importer for t in targets if _top(t) in forbidden}
    assert bad == set()


def test_ecu_never_imports_torch():
    pattern = re.compile(r"^\s*(import|from)\s+torch\b", re.M)
    assert [n for n, p in MODULES.items() if _top(n) in ("ecu", "dbc", "plant", "common")
            and pattern.search(p.read_text())] == []


def test_small_modules():
    long = {str(p.relative_to(ROOT)): n for p in MODULES.values()
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert set(long) <= LONG_ALLOWED, long


def test_rig_has_only_subpackages():
    top = {p.name for p in (ROOT / "rig").iterdir() if p.is_file() and p.suffix == ".py"}
    assert top <= RIG_TOP_ALLOWED


def test_corners_defined_once():
    definitions = [str(p.relative_to(ROOT)) for p in MODULES.values()
                   if re.search(r"^CORNERS\b[^=\n]*=", p.read_text(), re.M)
                   or '("fl", "fr", "rl", "rr")' in p.read_text()]
    assert definitions == ["dbc/vocabulary.py"]


def test_contract_numbers_not_restated():
    pattern = re.compile(r"655\.35|ESTIMATE_LIMIT_MPS = 4")
    assert [n for n, p in MODULES.items() if _top(n) in ("plant", "ecu", "rig") and pattern.search(p.read_text())] == []


def test_one_rms():
    """Root mean square is written once (common.stats.rms); everything else calls it."""
    pattern = re.compile(r"sqrt\(\s*np\.mean\(|np\.sqrt\(np\.mean")
    assert [n for n, p in MODULES.items() if pattern.search(p.read_text())] == ["common.stats"]


def test_channel_units_written_once():
    """A channel the bus carries takes its unit from the DBC; the plant lists only the others."""
    from dbc.contract import default_contract
    from plant.layout import CHANNELS, UNITS
    from plant.sim_result import channel_unit

    contract = default_contract()
    assert [n for n in UNITS if n in contract.signal_names] == []
    assert [c for c in CHANNELS if not channel_unit(c)] == [f"tyre_contact_{c}" for c in ("fl", "fr", "rl", "rr")]
    assert channel_unit("accel_z") == "m/s^2" and channel_unit("zs_dot_fl") == "m/s"
