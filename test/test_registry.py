"""The controller registry: built-ins as entry points, validation, and a controller added without
touching the package running through cases, the loop, the graph's generic node and the report."""

import ast
import dataclasses
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest

from dualfuel_ros.cases import CONTROLLERS, CaseError, load_case, parse_case
from dualfuel_ros.control import builtin, registry
from dualfuel_ros.control.registry import Controller, Parameter, RegistryError, Trace
from dualfuel_ros.control.steps import ControllerStep
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.resources import config_path

ROOT = Path(__file__).resolve().parents[1]


class OffsetStep(ControllerStep):
    """A test law: SOI = soi_initial - gain * (last measured CA50 - reference), no state."""

    OUTPUT = "soi_offset_law"
    INPUTS = ("ca50_ref", "phi_ng", "phi_di", "ca50")
    LAGS = {"ca50": 1}

    def __init__(self, coeffs, actuator=None, soi_initial=-5.0, gain=0.5):
        super().__init__(coeffs, actuator, soi_initial)
        self.gain, self.last_error = gain, 0.0

    def compute(self, k, named):
        y = named.pop("ca50")
        x, _, hold = self.usable_inputs(k, named)
        if hold:
            return hold
        if y is not None and np.isfinite(y):
            self.last_error = y - x["ca50_ref"]
        soi, _ = self.actuator.apply(self.soi_initial - self.gain * self.last_error)
        return soi, "ok", "controlling"


LAW = Controller(name="offset_law", step=OffsetStep, description="test law",
                 traces=(Trace("error", "last_error"),),
                 parameters=(Parameter("gain", 0.5, "gain", 0.0, 2.0),), feedback=False)


@pytest.fixture
def law():
    registry.register(LAW)
    yield LAW
    registry.unregister(LAW.name)


@pytest.mark.unit
def test_the_built_ins_are_the_package_s_entry_points():
    eps = {ep.name: ep for ep in entry_points(group=registry.GROUP)
           if ep.dist.name.replace("-", "_") == "dualfuel_ros"}
    assert {n: ep.value for n, ep in eps.items()} == builtin.BUILTIN
    tree = ast.parse((ROOT / "setup.py").read_text())
    assert "builtin_controllers" in {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}
    assert registry.builtin_names() == CONTROLLERS == ("adaptive", "feedforward", "combined")
    assert registry.names()[:3] == CONTROLLERS
    for name in CONTROLLERS:
        c = registry.get(name)
        assert c.name == name and c.node_name == f"{name}_controller" and c.node
    assert registry.get("adaptive").needs == ("feedforward",)
    assert registry.get("adaptive").keywords(["adaptive", "feedforward"]) == {
        "fallback_to_feedforward": True}
    assert T.TYPES[T.ADAPTIVE_ALPHA] == "std_msgs/msg/Float64"


@pytest.mark.unit
@pytest.mark.parametrize("bad, message", [
    (dict(name="Bad-Name"), "lowercase"),
    (dict(traces=(Trace("x", "x", key="ca50"),)), "trace key 'ca50' is taken"),
    (dict(traces=(Trace("x", "x"), Trace("y", "y", key="offset_law_x"))), "is taken"),
    (dict(parameters=(Parameter("g", [1], "list"),)), "default must be"),
    (dict(name="adaptive"), "already registered"),
])
def test_invalid_descriptors_are_refused_with_one_line(bad, message):
    with pytest.raises(RegistryError, match=message):
        registry.register(dataclasses.replace(LAW, **bad))


@pytest.mark.unit
def test_entry_points_that_clash_or_do_not_give_a_descriptor(monkeypatch):
    monkeypatch.setattr(registry, "_entry_points",
                        lambda: {"adaptive": "my_package:CONTROLLER"})
    with pytest.raises(RegistryError, match="takes the name of the built-in"):
        registry.names()
    monkeypatch.setattr(registry, "_entry_points", lambda: {"thing": "dualfuel_ros.cases:Case"})
    with pytest.raises(RegistryError, match="not a dualfuel_ros.control.registry.Controller"):
        registry.get("thing")
    monkeypatch.setattr(registry, "_entry_points", lambda: {"gone": "no_such_module:X"})
    with pytest.raises(RegistryError, match="cannot load"):
        registry.get("gone")
    with pytest.raises(RegistryError, match="not registered"):
        registry.get("nothing")


@pytest.mark.unit
def test_a_case_names_only_registered_controllers(law):
    doc = {"name": "c", "duration": 1.0, "controllers": ["offset_law", "adaptive"],
           "calibration": {"offset_law": "table2"},
           "initial": {"speed": 1200, "p_im_gauge": 2, "t_im": 300, "phi_di": 0.4,
                       "phi_ng": 0.4, "egr": 0.25, "ca50_ref": 8}}
    case = parse_case(doc)
    assert case.calibration_of("offset_law") == "table2"
    assert case.calibration_of("adaptive") == "operating"
    with pytest.raises(CaseError, match="registered controllers"):
        parse_case({**doc, "controllers": ["nope"]})


@pytest.mark.loop
def test_a_registered_law_runs_in_the_loop_with_its_traces(law):
    case = load_case(config_path("cases", "case1.yaml"))
    case = dataclasses.replace(case, duration=2.0, changes=(), controllers=("offset_law",),
                               calibration="")
    tr = run_loop(case, "offset_law").traces
    assert np.array_equal(tr["soi"], tr["soi_offset_law"])
    assert np.isfinite(tr["offset_law_error"]).all() and np.isnan(tr["soi_adaptive"]).all()
    assert not np.all(tr["soi"] == tr["soi"][0])  # the law acts on the error
    other = run_loop(case, "offset_law", step_options={"offset_law": {"gain": 0.0}}).traces
    assert np.all(other["soi"] == -5.0)


@pytest.mark.graph
def test_the_graph_runs_it_in_the_generic_node(law, tmp_path):
    from dualfuel_ros.cases import materialise
    from dualfuel_ros.ros.graph import expected_topics, graph_nodes, node_parameters
    from dualfuel_ros.ros.run import traces_from_bag
    from dualfuel_ros.ros.graph import run_graph
    case = load_case(config_path("cases", "case1.yaml"))
    case = materialise(dataclasses.replace(case, duration=1.0, changes=(),
                                           controllers=("offset_law", "feedforward"),
                                           calibration=""), tmp_path)
    names = graph_nodes(case, "offset_law")
    assert names[-2:] == ["offset_law_controller", "feedforward_controller"]
    params = node_parameters(case, "offset_law", "offset_law_controller")
    assert params["controller"] == "offset_law" and params["drive_injector"] is True
    assert {"control/offset_law/soi", "control/offset_law/error"} <= expected_topics(
        names, "offset_law")
    assert T.is_per_cylinder("control/offset_law/soi") and not T.is_per_cylinder(T.CA50_REF)
    run_graph(case, "offset_law", tmp_path / "bag")
    graph = traces_from_bag(tmp_path / "bag")
    loop = run_loop(case, "offset_law").traces
    for key in ("soi", "soi_offset_law", "offset_law_error", "soi_feedforward", "ca50"):
        assert np.array_equal(graph[key], loop[key], equal_nan=True), key


@pytest.mark.loop
def test_the_report_judges_an_open_loop_law_on_its_mean(law):
    from dualfuel_ros.studies.report import _ours
    cond = {"steady_state_error": {"min": -0.2, "max": 0.4, "mean": 0.1}}
    assert _ours(cond, "offset_law", "steady_state_error") == 0.1
    assert _ours(cond, "adaptive", "steady_state_error") == [-0.2, 0.4]
    from dualfuel_ros.studies.report import OUTCOME_CHECKS, _no_target
    assert "offset_law" not in OUTCOME_CHECKS
    line, = _no_target("case1", 0, "offset_law", cond, None, None, None, [])
    assert line.startswith("- case1 condition 1 offset_law:") and "no target" in line


class EgrReader:
    """A step of the protocol alone (no ControllerStep): SOI from the EGR estimate it reads."""

    def __init__(self, coeffs, soi_initial=-5.0, **_):
        self.seen = float("nan")

    def inputs(self):
        return ("egr",), {}

    def step(self, k, named):
        self.seen = named["egr"]
        return -5.0 - round(10.0 * self.seen) / 10.0, "ok", "reading"


@pytest.mark.loop
def test_a_protocol_step_reads_the_previous_estimate_with_previous_cycle():
    """egr_estimate: previous_cycle for a plug-in step without ControllerStep: the run lags its
    egr by one cycle (cycle 0: the estimator's initial 0.0), as for the built-ins; a case with
    limits refuses it in one line (the limit supervisor is ControllerStep's)."""
    law = Controller(name="egr_reader", step=EgrReader, description="test law",
                     traces=(Trace("seen", "seen"),), feedback=False)
    registry.register(law)
    try:
        case = load_case(config_path("cases", "case1.yaml"))
        case = dataclasses.replace(case, duration=1.0, changes=(), controllers=("egr_reader",),
                                   calibration="")
        this = run_loop(case, "egr_reader").traces
        prev = run_loop(dataclasses.replace(case, egr_estimate="previous_cycle"),
                        "egr_reader").traces
        with pytest.raises(ValueError, match="EgrReader is not a ControllerStep: it has no limit"):
            run_loop(dataclasses.replace(case, limits={}), "egr_reader")
    finally:
        registry.unregister(law.name)
    assert np.array_equal(this["egr_reader_seen"], this["egr_estimate"])
    assert np.array_equal(prev["egr_reader_seen"], np.r_[0.0, prev["egr_estimate"][:-1]])
