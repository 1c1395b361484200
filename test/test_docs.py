"""docs/ describes the code as it is: generated tables current, every topic, case key and metric
documented, every link inside the repository resolving."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from dualfuel_ros import cases
from dualfuel_ros.engine.sensors import FAULT_TYPES
from dualfuel_ros.nodes import topics
from tools import docs
from dualfuel_ros.sim import metrics

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def read(name):
    return (DOCS / name).read_text()


def example_case():
    """The YAML document of the example in docs/case_files.md."""
    return yaml.safe_load(re.search(r"```yaml\n(.*?)```", read("case_files.md"), re.S).group(1))


def table_rows(text):
    """Cells of every Markdown table row of ``text`` (header and rule rows included)."""
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            for line in text.splitlines() if line.startswith("|")]


def test_generated_sections_are_current():
    assert docs.stale() == [], "run: python -m tools.docs"


def test_generated_tables_list_every_executable_and_parameter():
    text = read("executables.md")
    for name, target in docs.executables().items():
        assert f"### `{name}`" in text
        for row in docs.parameter_rows(docs.node_class(target)):
            assert f"| `{row['name']}` | {row['type']} |" in text, (name, row["name"])
    for cmd in ("run", "calibrate", "report", "bench", "echo", "record"):
        assert f"### `dualfuel {cmd}`" in text


def test_update_rewrites_a_stale_section_and_refuses_a_missing_one():
    text = read("case_files.md")
    stale = text.replace("| `speed` | rpm | 600 … 2400 |", "| `speed` | rpm | 600 … 9999 |")
    assert stale != text
    assert docs.update(stale, "case_files.md") == text
    with pytest.raises(ValueError, match="signals"):
        docs.update("no sections here", "case_files.md")


def test_every_topic_is_documented_with_its_type():
    documented = {}
    for cells in table_rows(read("topics.md")):
        m = re.fullmatch(r"`(/[^`]+)`", cells[0]) if len(cells) >= 2 else None
        if m:
            documented[m.group(1)] = cells[1].strip("`")
    expected = {"/" + name.lstrip("/"): msg for name, msg in topics.TYPES.items()}
    assert set(documented) == set(expected), set(documented) ^ set(expected)
    for name, msg in expected.items():
        assert documented[name] == msg, name


def test_cylinder_pressure_layout_is_the_plants():
    from dualfuel_ros.engine.plant import Engine
    theta = Engine().theta
    label = f"crank_angle: linspace({theta[0]:g}, {theta[-1]:g}, {theta.size}) CAD aTDC; bar"
    assert f"`{label}`" in read("topics.md")
    assert f"`size` and `stride` are {theta.size}" in read("topics.md")


def test_qos_as_documented():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from dualfuel_ros.nodes import common
    for qos in (common.CYCLE_PUB_QOS, common.CYCLE_SUB_QOS):
        assert qos.reliability == ReliabilityPolicy.RELIABLE
        assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert common.COMMAND_SUB_QOS.durability == DurabilityPolicy.VOLATILE
    assert common.VOLATILE_SUB_QOS.durability == DurabilityPolicy.VOLATILE
    text = read("topics.md")
    assert f"keep last {common.HISTORY_DEPTH}" in text
    assert f"keep last {common.COMMAND_SUB_QOS.depth}" in text


def test_every_case_key_is_documented():
    text = read("case_files.md")
    keys = [*cases.TOP_KEYS, *cases.CHANGE_KEYS, *cases.FAULT_KEYS, *cases.SIGNALS,
            *(f"plant.{k}" for k in cases.PLANT_KEYS), *cases.CONTROLLERS, *FAULT_TYPES,
            *(f"plant.sensors.<sensor>.{k}" for k in cases.SENSOR_KEYS), *cases.SENSOR_NAMES]
    missing = [k for k in keys if f"`{k}`" not in text]
    assert not missing, missing
    for k, (lo, hi) in cases.SENSOR_LIMITS.items():
        assert f"| `plant.sensors.<sensor>.{k}` | number | 0 | " in text


def test_case_file_example_is_valid_and_uses_every_key():
    doc = example_case()
    case = cases.parse_case(doc, "docs/case_files.md")
    assert set(doc) == cases.TOP_KEYS - {"cylinders", "cylinder_variation"}  # one cylinder
    assert set(doc["plant"]) == cases.PLANT_KEYS
    assert case.value("ca50_ref", 5.0) == 8.0 and case.value("ca50_ref", 5.1) == 10.0
    assert case.value("speed", 7.5) == pytest.approx(1350.0)


def test_six_cylinder_example_is_valid_and_every_variation_key_documented():
    from dualfuel_ros.engine.multicylinder import VARIATION
    text = read("case_files.md")
    six = yaml.safe_load(re.findall(r"```yaml\n(.*?)```", text, re.S)[1])
    case = cases.parse_case(six, "docs/case_files.md")
    assert case.cylinders == 6 and case.cylinder_variation == {"injector_timing": 1.0, "seed": 3}
    for key, (default, lo, hi, unit, _) in VARIATION.items():
        assert f"| `cylinder_variation.{key}` | number | {default:g} | {lo:g} … {hi:g}" in text, key


def test_case_sensor_limits_are_the_plant_parameters_ranges():
    """A case file the parser accepts must not be refused by the plant node at start."""
    from dualfuel_ros.nodes.plant import PlantNode
    rows = {r["name"]: r for r in docs.parameter_rows(PlantNode)}
    for sensor in cases.SENSOR_NAMES:
        for key, (lo, hi) in cases.SENSOR_LIMITS.items():
            assert rows[f"sensors.{sensor}.{key}"]["range"] == f"{lo:g} … {hi:g}"
    doc = example_case()
    doc["plant"]["sensors"] = {"ca50": {"noise": 2000.0}}
    with pytest.raises(cases.CaseError, match=r"plant\.sensors\.ca50\.noise=2000"):
        cases.parse_case(doc, "x.yaml")


def test_metric_definitions_match_the_code():
    text = read("metrics.md")
    assert f"±{metrics.SETTLING_BAND:g} CAD (`SETTLING_BAND`)" in text
    assert f"(`STEADY_WINDOW` = {metrics.STEADY_WINDOW} s" in text
    case = cases.parse_case(example_case(), "x.yaml")
    time = np.arange(120) * 0.1
    ca50 = np.where(np.arange(120) < 2, np.nan, 8.0 + np.exp(-time))
    ref = np.array([case.value("ca50_ref", t) for t in time])
    out = metrics.run_metrics(time, ca50, ref, np.full(120, -5.0), np.isfinite(ca50), case)
    keys = set(out) | {k for c in out["conditions"] for k in c} | {"min", "max", "mean"}
    missing = [k for k in keys if f'"{k}"' not in text]
    assert not missing, missing


LINK = re.compile(r"\]\(([^)\s]+)\)")


def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = heading.strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


@pytest.mark.parametrize("doc", ["README.md", *sorted(p.name for p in DOCS.glob("*.md"))])
def test_links_resolve(doc):
    path = ROOT / doc if doc == "README.md" else DOCS / doc
    for target in LINK.findall(path.read_text()):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        assert dest.exists(), f"{doc}: {target}"
        if anchor:
            headings = [slug(h) for h in re.findall(r"^#+ (.*)$", dest.read_text(), re.M)]
            assert anchor in headings, f"{doc}: {target}"


def test_readme_links_every_document():
    readme = (ROOT / "README.md").read_text()
    for p in DOCS.glob("*.md"):
        assert f"](docs/{p.name}" in readme, p.name
