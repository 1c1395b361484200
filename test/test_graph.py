"""Integration tests through rclpy executors: the closed loop as a node graph (graph tier), and
the controllers' closed-loop behaviour on the same short case through the loop without DDS
(loop tier; bit for bit the graph, test_loop.py)."""

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from dualfuel_ros.cases import load_case
from dualfuel_ros.ros.graph import expected_topics, graph_nodes, run_graph
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.context import shared_context
from dualfuel_ros.ros.run import run_case, traces_from_bag
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.plant import PlantNode

from graph_helpers import write_case
from loop_helpers import run_case_loop


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    case = write_case(out / "short.yaml", duration=2.0, change_at=1.0)
    return out, run_case(case, out / "result")


@pytest.fixture(scope="module")
def short_loop(tmp_path_factory):
    out = tmp_path_factory.mktemp("loop")
    return run_case_loop(write_case(out / "short.yaml", duration=4.0, change_at=2.0))


@pytest.mark.loop
def test_each_controller_closes_the_loop_and_settles(short_loop):
    ad, ff = short_loop["adaptive"].metrics, short_loop["feedforward"].metrics
    for m in (ad, ff):
        assert m["cycles"] == 40 and m["fired_cycles"] == 38
    for cond in ad["conditions"]:
        sse = cond["steady_state_error"]
        assert -0.1 <= sse["min"] <= sse["max"] <= 0.1
        assert cond["settling_cycles"] is not None and cond["settling_cycles"] <= 8
    for cond in ff["conditions"]:
        sse = cond["steady_state_error"]
        assert -1.5 <= sse["min"] <= sse["max"] <= 1.5


@pytest.mark.graph
def test_bag_holds_one_message_per_cycle_with_increasing_stamps(short_run):
    out, results = short_run
    case = load_case(out / "result" / "short.yaml")
    assert (out / "result" / "fig7_short.png").read_bytes()[:4] == b"\x89PNG"
    for controller in ("adaptive", "feedforward"):
        assert results["runs"][controller]["late_soi"] == 0
        data = read_bag(out / "result" / "bag" / controller)
        cycles = results["runs"][controller]["cycles"]
        expected = expected_topics(graph_nodes(case, controller), controller)
        assert expected >= set(T.PER_CYCLE) - {T.COMBINED_SOI, T.COMBINED_OFFSET}
        for topic in map(T.resolve, expected):
            assert topic in data, f"{topic} missing from the {controller} bag"
            stamps = [s for s, _ in data[topic]]
            assert len(stamps) == cycles, f"{topic}: {len(stamps)} messages for {cycles} cycles"
            assert all(b > a for a, b in zip(stamps, stamps[1:])), f"{topic} stamps not increasing"
        clock = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in data[T.resolve(T.CLOCK)]]
        assert [s for s, _ in data[T.resolve(T.CA50)]] == clock  # sim-time stamps: cycle k at its /clock time
        assert len(data[T.resolve(T.CYLINDER_PRESSURE)][5][1].data) == 1429
        assert T.resolve(T.DIAGNOSTICS) in data


@pytest.mark.loop
def test_shadow_controller_computes_without_driving(short_loop):
    """(That the shadow controller publishes its SOI on its topic in the graph: the bag test
    above.)"""
    tr = short_loop["adaptive"].traces
    assert np.array_equal(tr["soi"], tr["soi_adaptive"])
    ff = tr["soi_feedforward"][3:]
    assert np.all(np.isfinite(ff)) and not np.array_equal(ff, tr["soi"][3:])
    # the shadow adaptive controller learns from the applied SOI and stays sane
    tr = short_loop["feedforward"].traces
    assert np.all(np.abs(tr["soi_adaptive"][3:] - tr["soi"][3:]) < 3.0)


@pytest.mark.graph
def test_in_process_and_multi_process_runs_give_identical_traces(tmp_path):
    case = load_case(write_case(tmp_path / "same.yaml", duration=1.5, change_at=0.8,
                                change={"egr": 0.35}, ramp=0.3, controllers=("adaptive",)))
    single = run_graph(case, "adaptive", tmp_path / "one")
    multi = run_graph(case, "adaptive", tmp_path / "many", processes=True, log_dir=tmp_path / "logs")
    a, b = traces_from_bag(single.bag), traces_from_bag(multi.bag)
    assert single.cycles == multi.cycles == 15
    np.testing.assert_array_equal(a["ca50"], b["ca50"])
    np.testing.assert_array_equal(a["soi"], b["soi"])
    assert (tmp_path / "logs" / "adaptive_plant.log").is_file()


@pytest.mark.graph
def test_single_threaded_executor_gives_the_same_trace(tmp_path):
    case = load_case(write_case(tmp_path / "st.yaml", duration=1.0, change_at=0.5, controllers=("feedforward",),
                                shadow=False))
    events = run_graph(case, "feedforward", tmp_path / "ev")
    single = run_graph(case, "feedforward", tmp_path / "st", executor="single")
    np.testing.assert_array_equal(traces_from_bag(events.bag)["ca50"], traces_from_bag(single.bag)["ca50"])


@pytest.mark.graph
@pytest.mark.serial  # paced by the wall clock: not beside another test
def test_realtime_mode_is_paced_by_the_wall_clock(tmp_path):
    case = load_case(write_case(tmp_path / "rt.yaml", duration=1.0, change_at=0.5, controllers=("feedforward",),
                                shadow=False))
    run = run_graph(case, "feedforward", tmp_path / "rt", realtime=True)
    assert run.cycles == 10
    assert run.wall_seconds >= 0.9  # ten 100-ms cycles at 1200 rpm
    tr = traces_from_bag(run.bag)
    assert np.all(np.isfinite(tr["ca50"][2:]))


class ConstantSoi(Node):
    """A user's own controller: answers every cycle's /engine/p_ivc with a constant SOI, using
    rclpy's default QoS (reliable, volatile, depth 10)."""

    def __init__(self, soi, **kwargs):
        super().__init__("my_controller", **kwargs)
        self.pub = self.create_publisher(Float64, T.SOI_CMD, 10)
        self.create_subscription(Float64, T.P_IVC, lambda _: self.pub.publish(Float64(data=soi)), 10)


@pytest.mark.graph
def test_foreign_controller_drives_the_plant():
    ctx = shared_context()
    ca50 = []
    nodes, exe = [], SingleThreadedExecutor(context=ctx)
    try:
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter("duration", value=1.0), Parameter("demand_source", value="parameters")])
        mine = ConstantSoi(-6.0, context=ctx)
        probe = Node("probe", context=ctx)
        probe.create_subscription(Float64, T.CA50, lambda m: ca50.append(m.data), 100)
        nodes = [plant, mine, probe]
        for n in nodes:
            exe.add_node(n)
        deadline = 200
        while plant.state != "finished" and deadline:
            exe.spin_once(timeout_sec=0.1)
            deadline -= 1
        for _ in range(20):
            exe.spin_once(timeout_sec=0.02)
        assert plant.state == "finished" and plant.book.late_soi == 0
        assert plant.engine.soi == {1: -6.0}
        assert len(ca50) == 10 and math.isnan(ca50[0]) and all(math.isfinite(v) for v in ca50[2:])
    finally:
        exe.shutdown()
        for n in nodes:
            n.destroy_node()


@pytest.mark.graph
def test_the_bench_node_plays_the_case_actually_run(tmp_path):
    """A case changed in code (here: shortened) is what the test bench plays, not its file."""
    import dataclasses
    case = load_case(write_case(tmp_path / "orig.yaml", duration=10.0, change_at=5.0, change={"ca50_ref": 9.0},
                                controllers=("adaptive",), shadow=False))
    short = dataclasses.replace(case, duration=1.0, changes=(dataclasses.replace(case.changes[0], at=0.5),))
    results = run_case(short, tmp_path / "out")
    tr = traces_from_bag(tmp_path / "out" / "bag" / "adaptive")
    assert results["runs"]["adaptive"]["cycles"] == 10
    assert tr["ca50_ref"][4] == 8.0 and tr["ca50_ref"][6] == 9.0
