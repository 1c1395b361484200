"""The ECU side (control/, the combustion analyzer, the model and its calibration) knows the
engine only through its nominal data: no module it imports, directly or through another
package module, is one of the plant's physics modules."""

import ast
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "dualfuel_ros"

PLANT_PHYSICS = {f"dualfuel_ros.engine.{m}" for m in (
    "heat_transfer", "thermo", "cycle", "kernel", "gas_exchange", "plant", "multicylinder",
    "ignition", "heat_release", "airpath")}
"""The plant's physics (the first six are the project rule's list)."""

ECU_SIDE = sorted({*(PACKAGE / "control").glob("*.py"), *(PACKAGE / "model").glob("*.py"),
                   PACKAGE / "nodes" / "combustion_analyzer.py"})
"""The ECU's code: control laws, the analyzer's step and node, the model and its calibration."""


def imports_of(source: str, module: str, is_package: bool = False) -> set[str]:
    """Package modules that ``source`` (of module ``module``) imports, relative ones resolved.

    ``is_package``: the source is the package's ``__init__.py`` (``from .x`` is then inside it).
    """
    found = set()
    package = module if is_package else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}  # "from pkg import module"
    return {m for m in found if m.startswith("dualfuel_ros")}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    return ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)


def module_path(name: str) -> Path | None:
    base = ROOT.joinpath(*name.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p
    return None


def reachable(path: Path) -> dict[str, str]:
    """Every package module ``path`` imports transitively: module -> the module importing it."""
    seen, todo = {}, [(module_name(path), path)]
    while todo:
        name, p = todo.pop()
        for dep in imports_of(p.read_text(), name):
            dp = module_path(dep)
            if dp is not None and dep not in seen:
                seen[dep] = name
                todo.append((dep, dp))
    return seen


@pytest.mark.parametrize("path", ECU_SIDE, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_ecu_side_does_not_import_the_plants_physics(path):
    bad = {dep: by for dep, by in reachable(path).items() if dep in PLANT_PHYSICS}
    assert not bad, f"{path.relative_to(ROOT)} reaches the plant's physics: " + ", ".join(
        f"{dep} (imported by {by})" for dep, by in sorted(bad.items()))


def test_the_scan_finds_a_forbidden_import():
    """The scan can fail: direct, ``from package import module`` and relative imports."""
    for source in ("from dualfuel_ros.engine.heat_transfer import T_WALL",
                   "from dualfuel_ros.engine import thermo",
                   "import dualfuel_ros.engine.kernel",
                   "from ..engine.cycle import crank_grid"):
        assert imports_of(source, "dualfuel_ros.control.x") & PLANT_PHYSICS, source
    assert not imports_of("from dualfuel_ros.engine.geometry import TABLE1",
                          "dualfuel_ros.control.x") & PLANT_PHYSICS
    # the plant's own modules do reach them (the scan follows imports)
    assert set(reachable(PACKAGE / "engine" / "multicylinder.py")) & PLANT_PHYSICS
