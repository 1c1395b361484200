"""The executables as a user starts them: ros2-run style nodes with --ros-args, dualfuel echo and
dualfuel record in their own processes against a running graph."""

import signal
import subprocess

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.context import shared_context
from dualfuel_ros.nodes import topics as T

from graph_helpers import BIN, start, stop, wait_for

pytestmark = pytest.mark.graph

NODE_ARGS = {
    "plant": ["-p", "mode:=realtime", "-p", "speed:=1500.0"],
    "egr_estimator": ["-p", "egr_initial:=0.25"],
    "adaptive_controller": ["-p", "drive_injector:=false"],
    "feedforward_controller": ["--params-file", "config/params/model_paper.yaml"],
    "test_bench": ["-p", "case_file:=case3.yaml"],
    "combustion_analyzer": ["-p", "ca50_source:=analyzer"],
}


@pytest.fixture
def graph_node():
    ctx = shared_context()
    node = Node("test_observer", context=ctx)
    exe = SingleThreadedExecutor(context=ctx)
    exe.add_node(node)
    try:
        yield node, exe
    finally:
        exe.shutdown()
        node.destroy_node()


@pytest.mark.parametrize("name", sorted(NODE_ARGS))
def test_node_starts_alone_with_ros_args_and_stops_on_ctrl_c(name, graph_node):
    node, exe = graph_node
    proc = start([name, "--ros-args", "-p", "use_sim_time:=true", *NODE_ARGS[name]])
    try:
        up = wait_for(lambda: name in node.get_node_names() or proc.poll() is not None, timeout=30,
                      spin=lambda: exe.spin_once(timeout_sec=0.05))
        assert up and proc.poll() is None, stop(proc)[1]
    finally:
        rc, out = stop(proc, signal.SIGINT)
    assert rc == 0 and "Traceback" not in out, out


@pytest.mark.parametrize("args, message", [
    (["plant", "--ros-args", "-p", "speed:=99999.0"], "plant: error: Invalid parameter value (99999.0)"),
    (["plant", "--ros-args", "-p", "mode:=fast"], "plant: error: parameter mode='fast' must be one of"),
    (["adaptive_controller", "--ros-args", "-p", "c5:=fast"], "adaptive_controller: error: Trying to set parameter 'c5'"),
    (["test_bench", "--ros-args", "-p", "case_file:=nope.yaml"], "test_bench: error: case_file 'nope.yaml' not found"),
    (["combustion_analyzer", "--ros-args", "-p", "method:=magic"],
     "combustion_analyzer: error: parameter method='magic' must be one of"),
    (["plant", "--ros-args", "-p", "sensors.cylinder_pressure.resolution:=5.0"],
     "plant: error: Invalid parameter value (5.0)"),
])
def test_bad_parameters_are_refused_in_one_line(args, message):
    rc, out = _wait(start(args))
    assert rc == 2 and message in out and "Traceback" not in out, out


def test_bad_parameter_files_are_refused_in_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    soi_min: [1, 2\n")
    rc, out = _wait(start(["feedforward_controller", "--ros-args", "--params-file", str(bad)]))
    assert rc == 2 and "cannot start" in out and str(bad) in out and "Traceback" not in out, out
    wrong = tmp_path / "range.yaml"
    wrong.write_text("/**:\n  ros__parameters:\n    soi_min: -99.0\n")
    rc, out = _wait(start(["feedforward_controller", "--ros-args", "--params-file", str(wrong)]))
    assert rc == 2 and "soi_min out of range" in out and "Traceback" not in out, out


def test_parameters_set_at_run_time_are_refused(graph_node):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    node, exe = graph_node
    proc = start(["feedforward_controller"])
    try:
        client = AsyncParameterClient(node, "feedforward_controller")
        assert client.wait_for_services(timeout_sec=30.0)
        # wait_for_services only sees the request reader; a request sent before the server's
        # response writer has matched this client can go unanswered (the DDS service race of
        # ros2/rclcpp#1152, ros2/rmw_cyclonedds#74): ask again, 5 s apart
        for _ in range(6):
            future = client.set_parameters([Parameter("soi_min", value=-20.0), Parameter("c5", value=-1.0)])
            exe.spin_until_future_complete(future, timeout_sec=5.0)
            if future.done():
                break
        results = future.result().results
        assert [r.successful for r in results] == [False, False]
        assert all("read-only" in r.reason for r in results), [r.reason for r in results]
    finally:
        stop(proc)


def _wait(proc, timeout=60):
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


class SoiResponder(Node):
    def __init__(self, **kwargs):
        super().__init__("responder", **kwargs)
        self.pub = self.create_publisher(Float64, T.SOI_CMD, 10)
        self.cycles = 0
        self.create_subscription(Float64, T.P_IVC, self._answer, 10)

    def _answer(self, _):
        self.cycles += 1
        self.pub.publish(Float64(data=-5.0))


def test_echo_prints_a_plant_topic(graph_node):
    node, exe = graph_node
    responder = SoiResponder(context=node.context)
    exe.add_node(responder)
    plant = start(["plant", "--ros-args", "-p", "mode:=realtime", "-p", "demand_source:=parameters"])
    echo = start(["dualfuel", "echo", "/engine/speed", "-n", "2", "--wait", "30"])
    try:
        wait_for(lambda: echo.poll() is not None, timeout=60, spin=lambda: exe.spin_once(timeout_sec=0.05))
        rc, out = _wait(echo)
    finally:
        stop(plant)
        exe.remove_node(responder)
        responder.destroy_node()
    assert rc == 0, out
    assert out.count("data: 1200.0\n---") == 2, out


def test_echo_reports_a_missing_topic():
    rc, out = _wait(start(["dualfuel", "echo", "/no/such/topic", "--wait", "0.5"]))
    assert rc == 2 and "topic /no/such/topic not found" in out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_record_from_another_process_until_ctrl_c(tmp_path, graph_node, sig):
    """As from a second terminal: record a running graph, Ctrl-C (or kill), and read the bag back."""
    node, exe = graph_node
    responder = SoiResponder(context=node.context)
    exe.add_node(responder)
    log = tmp_path / "record.log"
    plant = start(["plant", "--ros-args", "-p", "mode:=realtime", "-p", "demand_source:=parameters"])
    with log.open("w") as fh:
        rec = subprocess.Popen([str(BIN / "dualfuel"), "record", "-o", str(tmp_path / "recorded"), "--all"],
                               stdout=fh, stderr=subprocess.STDOUT)
    try:
        spin = lambda: exe.spin_once(timeout_sec=0.05)  # noqa: E731
        assert wait_for(lambda: "subscribed to /engine/ca50" in log.read_text(), timeout=60, spin=spin), \
            log.read_text()
        # the recorder's subscriptions are discovered separately from its log line: wait until
        # this process sees the one on the plant's CA50 (the recorder is its only subscriber)
        assert wait_for(lambda: node.count_subscribers(T.resolve(T.CA50)) >= 1, timeout=60,
                        spin=spin), log.read_text()
        # the plant cycles once it has discovered the responder: wait for 15 cycles (1.5 s at 1200 rpm)
        first = responder.cycles
        assert wait_for(lambda: responder.cycles >= first + 15, timeout=60, spin=spin), log.read_text()
        rec.send_signal(sig)
        rec.wait(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
        stop(plant)
        exe.remove_node(responder)
        responder.destroy_node()
    out = log.read_text()
    assert rec.returncode == 0 and "wrote" in out and "Traceback" not in out, out
    data = read_bag(tmp_path / "recorded")
    ca50 = data[T.resolve(T.CA50)]
    assert len(ca50) >= 5
    stamps = [s for s, _ in ca50]
    assert stamps == sorted(stamps)
    # stamps are simulated time at arrival (the latest /clock), as ros2 bag record stamps them
    clock = [s for s, _ in data[T.resolve(T.CLOCK)]]
    assert clock[0] <= stamps[0] and stamps[-1] <= clock[-1]
    assert stamps[-1] - stamps[0] >= 300_000_000
    assert abs(len(clock) - len(ca50)) <= 2
    assert T.resolve(T.CYLINDER_PRESSURE) in data and T.CLOCK in data


def test_record_refuses_an_existing_bag(tmp_path):
    (tmp_path / "b").mkdir()
    rc, out = _wait(start(["dualfuel", "record", "-o", str(tmp_path / "b"), "--all", "--duration", "1"]))
    assert rc == 2 and "already exists" in out
