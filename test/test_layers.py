"""The package's folders show the direction of its imports: no import runs upward.

The order below is the one README's Layout section states. Every ``import`` and ``from ...
import`` in every module (at module level and inside functions) is read from the AST; an
import of a module in a higher layer fails the test with the importing module named.
"""

import ast
from pathlib import Path

import pytest
from test_ecu_imports import imports_of

ROOT = Path(__file__).resolve().parents[1]

LAYERS = [  # top to bottom
    ("tools",),
    ("dualfuel_ros.cli",),
    ("dualfuel_ros.bench",),
    ("dualfuel_ros.studies",),
    ("dualfuel_ros.sweep",),
    ("dualfuel_ros.ros",),
    ("dualfuel_ros.mcd",),
    ("dualfuel_ros.nodes",),
    ("dualfuel_ros.sim",),
    ("dualfuel_ros.cases", "dualfuel_ros.plant_settings"),
    ("dualfuel_ros.control",),
    ("dualfuel_ros.model",),
    ("dualfuel_ros.engine",),
    ("dualfuel_ros",),  # resources, simtime, validation, interrupts, the package itself
]


def layer_of(module: str) -> int:
    """Index in LAYERS of the longest prefix that matches ``module``."""
    best, index = -1, len(LAYERS) - 1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, index = len(p), i
    return index


def modules() -> dict[str, Path]:
    """Every module of the package and of tools/, by dotted name."""
    out = {}
    for base in ("dualfuel_ros", "tools"):
        for f in sorted((ROOT / base).rglob("*.py")):
            parts = f.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def imported(module: str, path: Path) -> set[str]:
    """Names of the package's (and tools') modules or attributes that ``module`` imports."""
    names = imports_of(path.read_text(), module, is_package=path.name == "__init__.py")
    tools = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            tools |= {a.name for a in node.names if a.name.split(".")[0] == "tools"}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            tools |= {node.module} if node.module.split(".")[0] == "tools" else set()
    return names | tools


@pytest.mark.unit
def test_no_import_runs_upward():
    """Every import of every module goes to its own layer or a lower one."""
    mods = modules()
    assert {"dualfuel_ros.sim.loop", "dualfuel_ros.ros.graph", "tools.docs"} <= set(mods)
    bad = [f"{m} imports {t}" for m, p in mods.items() for t in sorted(imported(m, p))
           if layer_of(t) < layer_of(m)]
    assert not bad, "imports that run upward:\n" + "\n".join(bad)


@pytest.mark.unit
def test_the_check_sees_an_upward_import(tmp_path):
    """The checker itself: a control module importing the graph is reported."""
    f = tmp_path / "law.py"
    f.write_text("from dualfuel_ros.ros import graph\nfrom ..engine import geometry\n")
    found = imported("dualfuel_ros.control.law", f)
    assert found == {"dualfuel_ros.ros", "dualfuel_ros.ros.graph", "dualfuel_ros.engine",
                     "dualfuel_ros.engine.geometry"}
    assert layer_of("dualfuel_ros.ros") < layer_of("dualfuel_ros.control.law")
    assert layer_of("dualfuel_ros.engine.geometry") > layer_of("dualfuel_ros.control.law")


@pytest.mark.unit
def test_no_near_twin_module_names():
    """record/recording, sweep/sweeps, calibrate/calibration: one name per job."""
    stems = {}
    for m in modules():
        stems.setdefault(m.rsplit(".", 1)[-1], []).append(m)
    pairs = [("record", "recording"), ("sweep", "sweeps"), ("calibrate", "calibration")]
    assert not [p for p in pairs if p[0] in stems and p[1] in stems], stems
