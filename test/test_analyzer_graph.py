"""The combustion analyzer in the node graph: an analyzer case through `dualfuel run`'s graph,
and the fallback to feedforward when the analyzer refuses every fired trace."""

import dataclasses

import numpy as np
import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.engine.pressure_sensor import grid_from_label
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.run import traces_from_bag
from dualfuel_ros.resources import config_path

from graph_helpers import run_case_graph

pytestmark = pytest.mark.graph


def shortened(case, duration=3.0, **fields):
    chs = tuple(dataclasses.replace(ch, at=duration / 2.0) for ch in case.changes)
    return dataclasses.replace(case, **{"duration": duration, "changes": chs, **fields})


@pytest.fixture(scope="module")
def analyzer_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("analyzer")
    # the Table 2 coefficients: with the default (operating) set the adaptive law's start-up
    # transient reaches into the first condition's steady-state window; 4 s, as in 3 s the
    # start-up's first cycles (+0.32, +0.24, +0.26 CAD true - reference with an analysis
    # biased +0.04 from its first fired cycle) still fall into that window
    case = shortened(load_case(config_path("cases", "analyzer", "case1.yaml")), duration=4.0,
                     calibration="table2")
    _, _, metrics = run_case_graph(case, out)   # dualfuel run's graph and metrics, no figure
    return out, metrics


def test_analyzer_case_records_the_measured_trace_and_an_analysed_ca50(analyzer_run):
    out, m = analyzer_run
    assert m["cycles"] == 40 and m["late_soi"] == 0
    data = read_bag(out / "bag" / "adaptive")
    for topic in map(T.resolve, (*T.PER_CYCLE, *T.ANALYZER_OUTPUTS)):
        assert len(data[topic]) == 40, f"{topic}: {len(data[topic])} messages for 40 cycles"
    trace = data[T.resolve(T.CYLINDER_PRESSURE_MEASURED)][5][1]
    angles = grid_from_label(trace.layout.dim[0].label)
    assert len(trace.data) == angles.size == trace.layout.dim[0].size
    assert abs(angles[1] - angles[0] - 0.2) < 1e-9 and angles[0] > -148.5 and angles[-1] < 137.0
    tr = traces_from_bag(out / "bag" / "adaptive")
    fired = np.isfinite(tr["ca50"])
    assert fired.sum() == 38 and np.all(np.isnan(tr["ca50_measured"][:2]))
    # the only CA50 measurement is the analyser's (the plant's CA50 sensor is silent)
    np.testing.assert_array_equal(tr["ca50_measured"][fired], tr["analysed_ca50"][fired])
    e = (tr["analysed_ca50"] - tr["ca50"])[fired]
    assert abs(e.mean()) <= 0.15 and np.sqrt(np.mean(e ** 2)) <= 0.26, e
    assert np.all(np.abs(tr["analysed_imep"][fired] - tr["imep"][fired]) < 0.05 * tr["imep"][fired])
    # the adaptive loop closed on it holds the true CA50 within 0.2 CAD
    for cond in m["conditions"]:
        sse = cond["steady_state_error"]
        assert -0.2 <= sse["min"] <= sse["max"] <= 0.2, sse
    xb = data[T.resolve(T.BURNED_FRACTION)]
    assert len(xb[0][1].data) == 0 and xb[10][1].data[0] == 0.0 and xb[10][1].data[-1] == 1.0


def test_refused_traces_hand_the_injector_to_feedforward(tmp_path):
    """A transducer whose full scale lies below the fired peak pressure: every fired trace is
    saturated, the analyzer publishes NaN and warns, the adaptive controller falls back."""
    case = shortened(load_case(config_path("cases", "analyzer", "case1.yaml")), duration=2.0,
                     changes=(), plant={"sensors": {"default": "ideal",  # as the case file pins
                                                     "cylinder_pressure": {"full_scale": 160.0}}})
    assert case.calibration_of("feedforward") == "table2"   # the case file's (the paper's) set
    _, tr, m = run_case_graph(case, tmp_path)   # dualfuel run's graph and metrics, no figure
    fired = np.isfinite(tr["ca50"])
    assert fired.sum() == 18 and np.all(np.isnan(tr["ca50_measured"]))
    # open loop until the handover, then the feedforward's accuracy (+-1.5 CAD)
    assert np.all(np.abs(tr["ca50"] - tr["ca50_ref"])[-10:] < 1.5)
    # after feedback_loss_cycles (3) without CA50 the injector follows the feedforward SOI
    np.testing.assert_allclose(tr["soi"][-3:], tr["soi_feedforward"][-3:], atol=0.15)
    bag = read_bag(tmp_path / "bag" / "adaptive", {T.DIAGNOSTICS})
    diags = [s for _, m in bag[T.DIAGNOSTICS] for s in m.status]
    warn = 1  # diagnostic_msgs/DiagnosticStatus.WARN
    warns = [s.message for s in diags if s.name == "/combustion_analyzer"
             and (s.level[0] if isinstance(s.level, bytes) else s.level) == warn]
    assert any("saturated" in w and "no CA50" in w for w in warns), warns
    assert any("feedforward" in s.message for s in diags if s.name == "/adaptive_controller")
    assert m["late_soi"] == 0


def test_analyzer_inputs_accept_default_qos_publishers():
    """The analyzer as its own process, fed with rclpy-default-QoS publishers (a user's logger
    replaying traces): a motored cycle gives the TDC offset, the fired one the analysed CA50
    that the pure functions give."""
    import math

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

    from dualfuel_ros.control.analyzer import AnalyzerStep
    from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
    from graph_helpers import start, stop, wait_for

    engine = Engine(Demand(), EngineConfig(motored_cycles=1))
    cycles = [engine.run_cycle(-5.0) for _ in range(2)]
    angles = engine.pressure_sensor.angles
    (i0, o0), (i1, o1) = cycles
    step = AnalyzerStep(tdc_cycles=1)
    for k, (i, o) in enumerate(cycles):
        expected = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc,
                             i.t_ivc, i.speed, i.phi_di, i.phi_ng).result
    assert expected.valid
    proc = start(["combustion_analyzer", "--ros-args", "-p", "ca50_source:=analyzer",
                  "-p", "tdc_cycles:=1"])
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node("analyzer_feeder", context=ctx)
        exe = SingleThreadedExecutor(context=ctx)
        exe.add_node(node)
        scalars = {T.P_IVC: "p_ivc", T.T_IVC: "t_ivc", T.SPEED: "speed", T.PHI_DI: "phi_di",
                   T.PHI_NG: "phi_ng"}
        pubs = {t: node.create_publisher(Float64, T.resolve(t), 10) for t in scalars}
        pub_trace = node.create_publisher(Float64MultiArray, T.resolve(T.CYLINDER_PRESSURE_MEASURED), 10)
        got = []
        node.create_subscription(Float64, T.resolve(T.CA50_MEASURED), lambda m: got.append(m.data), 10)
        spin = lambda: exe.spin_once(timeout_sec=0.02)  # noqa: E731
        assert wait_for(lambda: all(p.get_subscription_count() for p in (*pubs.values(), pub_trace))
                        and node.count_publishers(T.resolve(T.CA50_MEASURED)) > 0, 60, spin=spin)
        for inputs, out in cycles:
            for t, name in scalars.items():
                pubs[t].publish(Float64(data=float(getattr(inputs, name))))
            arr = Float64MultiArray()
            arr.layout.dim = [MultiArrayDimension(label=engine.pressure_sensor.label,
                                                  size=angles.size, stride=angles.size)]
            arr.data = out.pressure_measured.tolist()
            pub_trace.publish(arr)
        assert wait_for(lambda: len(got) >= 2, 30, spin=spin), got
        assert math.isnan(got[0]) and got[1] == pytest.approx(expected.ca50, abs=1e-6)
        assert abs(got[1] - o1.ca50) < 0.15
    finally:
        rclpy.try_shutdown(context=ctx)
        stop(proc)
