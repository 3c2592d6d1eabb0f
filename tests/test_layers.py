"""The layer contract (docs/architecture.md): every import of our own code points down the layers.

Each module of ``netsim``, ``power`` and ``optimise`` (and the timetable generator) belongs to
exactly one layer, looked up by its longest matching prefix in ``LAYERS``; a module that matches
no prefix fails the test, so new code has to choose its layer. Imports are read with ``ast``
(module level and inside functions alike), so a lazy import cannot hide an upward dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = ("netsim", "power", "optimise", "timetables")

# layer number, lowest first; the most specific (longest) prefix wins
LAYERS = {
    # 1 foundation: imports nothing else of ours
    "netsim": 1,                       # the package itself holds only __version__
    "netsim.foundation": 1,
    # 2 model and physics (train side and supply side, independent of each other)
    "netsim.vehicle": 2, "netsim.line": 2, "netsim.alignments": 2, "netsim.timetable": 2,
    "netsim.gtfs": 2, "netsim.physics": 2, "netsim.tps": 2, "netsim._tps_kernel": 2, "netsim.driving": 2,
    "netsim.planning": 2, "netsim.infrastructure": 2,
    "power": 2,
    # 3 simulation and optimisers (independent of each other)
    "netsim.simulation": 3, "netsim.supply": 3, "netsim.coupling": 3, "netsim.headway": 3,
    "netsim.network_supply": 3, "netsim.interlocking": 3, "netsim._coupled_kernel": 3,
    "optimise": 3,
    # 4 orchestration: the one place that wires planners, supplies and pricing
    "netsim.runner": 4, "netsim.plancache": 4, "netsim.studies": 4, "netsim.report": 4,
    "netsim.workflows": 4, "netsim.single_train": 4, "timetables": 4,
    "netsim.whatif": 4, "netsim.report_html": 4,
    # 5 the command line
    "netsim.cli": 5, "netsim.__main__": 5, "netsim.commands": 5,
}

# groups of one layer that must not import each other
SIBLINGS_APART = [
    ({"netsim.simulation", "netsim.supply", "netsim.coupling", "netsim.headway",
      "netsim.network_supply", "netsim.interlocking"}, {"optimise"}),
    ({"netsim.vehicle", "netsim.line", "netsim.alignments", "netsim.timetable", "netsim.gtfs",
      "netsim.physics", "netsim.tps", "netsim._tps_kernel", "netsim.driving", "netsim.planning",
      "netsim.infrastructure"}, {"power"}),
]

# the train kernel stays free of the simulation engine and of data-frame / plotting libraries
KERNEL = ("netsim.physics", "netsim.tps", "netsim._tps_kernel")
KERNEL_FORBIDDEN = ("simpy", "pandas", "matplotlib")


# prefixes that match only the module itself, not the modules below it
EXACT = {"netsim"}


def _prefix(module: str, table) -> str | None:
    best = None
    for p in table:
        if module == p or (p not in EXACT and module.startswith(p + ".")):
            if best is None or len(p) > len(best):
                best = p
    return best


def layer_of(module: str) -> int | None:
    p = _prefix(module, LAYERS)
    return None if p is None else LAYERS[p]


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(source: str, module: str) -> list[tuple[int, str]]:
    """(line, imported module) of every import in ``source`` (relative imports resolved)."""
    out = []
    pkg = module.split(".")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(pkg[: len(pkg) - node.level + (1 if module.endswith("__init__") else 0)])
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            out.append((node.lineno, name))
            # ``from netsim import foundation`` imports the sub-module netsim.foundation
            for a in node.names:
                out.append((node.lineno, f"{name}.{a.name}"))
    return out


def violations(source: str, module: str) -> list[str]:
    me = layer_of(module)
    bad = []
    if me is None:
        return [f"{module}: in no layer (add it to LAYERS in tests/test_layers.py and docs/architecture.md)"]
    for line, target in imports_of(source, module):
        top = target.split(".")[0]
        if top in KERNEL_FORBIDDEN and _prefix(module, KERNEL):
            bad.append(f"{module}:{line} imports {target}: the kernel never imports {top}")
        if top not in OURS:
            continue
        # ``from netsim import __version__`` names an attribute, not a module
        if target.startswith("netsim.__version__"):
            continue
        there = layer_of(target)
        if there is None:
            continue           # an attribute of a mapped package (from x import name)
        if there > me:
            bad.append(f"{module}:{line} imports {target} (layer {there}) from layer {me}")
        for a, b in SIBLINGS_APART:
            for src, dst in ((a, b), (b, a)):
                if _prefix(module, src) and _prefix(target, dst):
                    bad.append(f"{module}:{line} imports {target}: these parts of layer {me} stay apart")
    # ``from a.b import c`` is read as a.b and a.b.c: report each line once
    seen, once = set(), []
    for v in bad:
        key = (v.split(" imports ")[0], v.rsplit(":", 1)[-1] if "stay apart" in v else v.split(" (layer")[-1])
        if key not in seen:
            seen.add(key)
            once.append(v)
    return once


def our_modules():
    for pkg in ("netsim", "power", "optimise", "timetables"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield path


def test_every_import_points_down_the_layers():
    bad = []
    for path in our_modules():
        bad += violations(path.read_text(encoding="utf-8"), module_name(path))
    assert not bad, "layer contract broken:\n" + "\n".join(bad)


def test_modules_are_found():
    names = {module_name(p) for p in our_modules()}
    assert {"netsim.foundation.errors", "netsim.tps", "power.network", "netsim.simulation",
            "optimise.tariffs", "netsim.runner", "netsim.cli"} <= names


@pytest.mark.parametrize("module, source, expect", [
    # an upward import, at module level and hidden in a function
    ("netsim.simulation", "import optimise.profiles\n", "stay apart"),
    ("netsim.simulation", "from netsim.runner import RunConfig\n", "(layer 4) from layer 3"),
    ("netsim.tps", "def f():\n    from netsim.runner import run_timetable\n", "(layer 4) from layer 2"),
    ("power.network", "from netsim.simulation import DaySimulation\n", "(layer 3) from layer 2"),
    ("netsim.foundation.paths", "from netsim.line import load_line\n", "(layer 2) from layer 1"),
    ("netsim.foundation.paths", "from netsim import line\n", "(layer 2) from layer 1"),
    ("optimise.wess.network", "from netsim.coupling import NetworkSupply\n", "stay apart"),
    ("netsim.tps", "import power\n", "stay apart"),
    ("netsim.tps", "import simpy\n", "never imports simpy"),
    ("netsim.newthing", "import numpy\n", "in no layer"),
])
def test_the_checker_catches(module, source, expect):
    found = violations(source, module)
    assert any(expect in v for v in found), found


@pytest.mark.parametrize("module, source", [
    ("netsim.runner", "from netsim.simulation import DaySimulation\nimport optimise.pricing\n"),
    ("power.network", "from netsim.foundation.errors import ConvergenceError\n"),
    ("netsim.cli", "from netsim import __version__\n"),
])
def test_the_checker_allows(module, source):
    assert violations(source, module) == []
