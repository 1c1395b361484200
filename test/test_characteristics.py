"""The shared calibration API: the characteristics table, calibration events, their owner."""

import dataclasses
import json
import math

import numpy as np
import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.control import characteristics as C
from dualfuel_ros.sim.loop import run_loop

from graph_helpers import wait_for, write_case


@pytest.mark.unit
def test_table_has_the_reference_offset():
    c = C.CHARACTERISTICS["CA50_ref_offset"]
    assert (c.unit, c.lower, c.upper, c.default, c.owner) == ("CAD", -5.0, 5.0, 0.0, "test_bench")
    assert C.defaults()["CA50_ref_offset"] == 0.0


@pytest.mark.unit
@pytest.mark.parametrize("name, value, match", [
    ("CA50_ref_offset", 5.01, r"out of range \[-5, 5\] CAD"),
    ("CA50_ref_offset", -7, "out of range"),
    ("CA50_ref_offset", math.nan, "not finite"),
    ("CA50_ref_offset", math.inf, "not finite"),
    ("CA50_ref_offset", "2.0", "not a number"),
    ("CA50_ref_offset", True, "not a number"),
    ("c5", 1.0, "unknown characteristic 'c5'"),
    (None, 1.0, "unknown characteristic"),
])
def test_validate_refuses_with_one_line(name, value, match):
    with pytest.raises(ValueError, match=match) as err:
        C.validate(name, value)
    assert "\n" not in str(err.value)


@pytest.mark.unit
def test_validate_accepts_the_limits_and_not_writable_is_refused(monkeypatch):
    assert C.validate("CA50_ref_offset", -5) == -5.0 and C.validate("CA50_ref_offset", 5.0) == 5.0
    ro = C.Characteristic("RO", "-", 0.0, 1.0, 0.5, "read only", writable=False)
    monkeypatch.setitem(C.CHARACTERISTICS, "RO", ro)
    with pytest.raises(ValueError, match="not writable"):
        C.validate("RO", 0.5)


@pytest.mark.unit
@pytest.mark.parametrize("text", ["", "not json", "[1, 2]", '{"name": "CA50_ref_offset"}',
                                  '{"value": 1}', '{"name": "CA50_ref_offset", "value": 9}',
                                  '{"name": "CA50_ref_offset", "value": NaN}', "[" * 5000])
def test_parse_event_refuses_bad_events(text):
    with pytest.raises(ValueError):
        C.parse_event(text)


@pytest.mark.unit
def test_event_round_trip_and_state_applies_from_the_next_cycle():
    text = C.event_text("CA50_ref_offset", 2.0, "xcp")
    assert json.loads(text) == {"name": "CA50_ref_offset", "value": 2.0, "source": "xcp"}
    event = C.parse_event(text)
    state = C.CalibrationState(["CA50_ref_offset"])
    state.submit(event)
    assert state["CA50_ref_offset"] == 0.0  # pending until the next cycle
    assert state.apply() == [event] and state["CA50_ref_offset"] == 2.0
    assert state.apply() == []
    with pytest.raises(ValueError, match="unknown characteristic"):
        C.CalibrationState(["nope"])


@pytest.mark.loop
def test_loop_adds_the_offset_to_the_reference_from_the_next_cycle(tmp_path):
    case = load_case(write_case(tmp_path / "c.yaml", duration=3.0, change_at=2.9,
                                controllers=("adaptive",), shadow=False))
    case = dataclasses.replace(case, changes=())
    base = run_loop(case, "adaptive").traces
    t_write = base["time"][10] - 1e-3  # between cycle 9's and cycle 10's /clock
    run = run_loop(case, "adaptive", calibration=[(t_write, "CA50_ref_offset", 2.0)]).traces
    assert np.array_equal(run["ca50_ref"][:10], base["ca50_ref"][:10])
    assert np.allclose(run["ca50_ref"][10:], base["ca50_ref"][10:] + 2.0)
    # the engine's true CA50 follows the reference: 2 CAD later at the end of the run
    assert run["ca50"][-1] - base["ca50"][-1] == pytest.approx(2.0, abs=0.2)
    with pytest.raises(ValueError, match="out of range"):
        run_loop(case, "adaptive", calibration=[(1.0, "CA50_ref_offset", 6.0)])


@pytest.mark.graph
def test_bench_node_applies_an_event_from_the_next_clock_and_refuses_bad_ones(tmp_path):
    """Graph test: only the test bench node, driven by hand (/clock, events), one context."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, String

    from dualfuel_ros.nodes import topics as T
    from dualfuel_ros.nodes.common import CALIBRATION_QOS, CYCLE_PUB_QOS
    from dualfuel_ros.nodes.test_bench import EngineTestBenchNode
    from dualfuel_ros.ros.context import shared_context

    path = write_case(tmp_path / "b.yaml", duration=3.0, change_at=2.9)
    ctx = shared_context()
    exe = SingleThreadedExecutor(context=ctx)
    ns = "calib_test"
    bench = EngineTestBenchNode(context=ctx, namespace=ns, cli_args=[
        "--ros-args", "-r", f"/clock:=/{ns}/clock"],
        parameter_overrides=[Parameter("case_file", value=str(path))])
    probe = Node("probe", context=ctx, namespace=ns)
    refs, diags = [], []
    probe.create_subscription(Float64, T.CA50_REF, lambda m: refs.append(m.data), 100)
    probe.create_subscription(DiagnosticArray, T.DIAGNOSTICS,
                              lambda m: diags.extend(s for s in m.status
                                                     if s.name.endswith("/calibration")), 100)
    clock = probe.create_publisher(Clock, f"/{ns}/clock", CYCLE_PUB_QOS)
    events = probe.create_publisher(String, T.CALIBRATION, CALIBRATION_QOS)
    for n in (bench, probe):
        exe.add_node(n)
    spin = lambda: exe.spin_once(timeout_sec=0.02)  # noqa: E731
    try:
        def tick(k):
            clock.publish(Clock(clock=Time(sec=k // 10, nanosec=(k % 10) * 100_000_000)))
            assert wait_for(lambda: len(refs) == k + 1, spin=spin), refs

        assert wait_for(lambda: clock.get_subscription_count() > 0
                        and events.get_subscription_count() > 0, spin=spin)
        tick(0)
        events.publish(String(data=C.event_text("CA50_ref_offset", 2.0, "test")))
        assert wait_for(lambda: bench.calibration.state.pending, spin=spin)
        tick(1)
        assert refs == [8.0, 10.0]
        assert wait_for(lambda: diags, spin=spin)
        assert diags[-1].level == b"\x00" and "CA50_ref_offset = 2 CAD" in diags[-1].message
        assert "from cycle 1" in diags[-1].message
        for bad in (C.event_text("CA50_ref_offset", 7.5, "test"), "not json {",
                    '{"name": "no_such", "value": 1}', '{"name": "CA50_ref_offset", "value": null}'):
            n = len(diags)
            events.publish(String(data=bad))
            assert wait_for(lambda: len(diags) > n, spin=spin), bad
            assert diags[-1].level == b"\x01" and "refused" in diags[-1].message
        tick(2)
        assert refs[-1] == 10.0 and bench.calibration.rejected == 4
    finally:
        exe.shutdown()
        bench.destroy_node()
        probe.destroy_node()


@pytest.mark.graph
def test_a_run_applies_and_records_a_write_made_before_it_started(tmp_path):
    """Graph test: a transient-local event published before ``run_graph`` reaches the bench."""
    from rclpy.node import Node
    from std_msgs.msg import String

    from dualfuel_ros.nodes import topics as T
    from dualfuel_ros.nodes.common import CALIBRATION_QOS
    from dualfuel_ros.ros.graph import run_graph
    from dualfuel_ros.ros.bag import read_bag
    from dualfuel_ros.ros.context import shared_context

    case = load_case(write_case(tmp_path / "r.yaml", duration=1.0, change_at=0.9,
                                change={"ca50_ref": 8.0}, controllers=("feedforward",),
                                shadow=False))
    ns = "calib_run"
    writer = Node("writer", context=shared_context(), namespace=ns)
    try:
        pub = writer.create_publisher(String, T.CALIBRATION, CALIBRATION_QOS)
        pub.publish(String(data=C.event_text("CA50_ref_offset", -1.5, "test")))
        run = run_graph(case, "feedforward", tmp_path / "bag", namespace=ns)
    finally:
        writer.destroy_node()
    data = read_bag(run.bag, {f"/{ns}/ecu/calibration", f"/{ns}/control/ca50_ref"})
    assert [json.loads(m.data)["value"] for _, m in data[f"/{ns}/ecu/calibration"]] == [-1.5]
    refs = [m.data for _, m in data[f"/{ns}/control/ca50_ref"]]
    k = refs.index(6.5)  # the first cycle after the bench received it (0 in practice)
    assert len(refs) == run.cycles and refs == [8.0] * k + [6.5] * (run.cycles - k)
