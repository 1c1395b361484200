"""ROS citizenship: default-QoS publishers reach every input, namespaces and remapping work,
nodes stand alone.

Every ROS test uses a private rclpy Context, shut down in ``finally``, and waits on
publisher/subscription counts or on messages, never on bare sleeps.
"""

import json
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.control.adaptive import AdaptiveController, model_parameters
from dualfuel_ros.control.egr_estimator import EgrEstimator
from dualfuel_ros.control.feedforward import FeedforwardController
from dualfuel_ros.model.coefficients import (CALIBRATION_FILES, DEFAULT_CALIBRATION,
                                             load_coefficients)
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.common import CYCLE_PUB_QOS
from dualfuel_ros.control import registry
from dualfuel_ros.ros.graph import NODES, create_node, spawn_node
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.run import traces_from_bag
from dualfuel_ros.resources import config_path

from graph_helpers import start, stop, wait_for, write_case

DEFAULT_QOS = 10   # rclpy's default: reliable, volatile, keep last 10
PAPER_PARAMS = str(config_path("params", "model_paper.yaml"))


@contextmanager
def ros_node(name="qos_probe"):
    """A node with its own context and executor; everything shut down at exit."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = exe = None
    try:
        node = Node(name, context=ctx)
        exe = SingleThreadedExecutor(context=ctx)
        exe.add_node(node)
        yield node, exe
    finally:
        if exe is not None:
            exe.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def spin_until(exe, predicate, timeout=30.0):
    return wait_for(predicate, timeout=timeout, spin=lambda: exe.spin_once(timeout_sec=0.02))


# -- the measurement behind the QoS choice (nodes/common.py, CycleSubscription) --------------

BEST_AVAILABLE_SUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.BEST_AVAILABLE)

PUBLISHER_SCRIPT = """
import sys, rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64
from dualfuel_ros.nodes.common import CYCLE_PUB_QOS
ctx = Context(); rclpy.init(context=ctx)
try:
    node = Node("best_available_publisher", context=ctx)
    exe = SingleThreadedExecutor(context=ctx)
    exe.add_node(node)
    pub = node.create_publisher(Float64, sys.argv[1], CYCLE_PUB_QOS if sys.argv[2] == "tl" else 10)
    for i in range(5):
        pub.publish(Float64(data=float(i)))
    while pub.get_subscription_count() == 0:
        exe.spin_once(timeout_sec=0.02)
    for i in range(5, 10):
        pub.publish(Float64(data=float(i)))
    sys.stdin.read()  # until the test closes stdin
finally:
    rclpy.try_shutdown(context=ctx)
"""


@pytest.mark.graph
@pytest.mark.parametrize("cross_process", [False, True], ids=["one_process", "two_processes"])
@pytest.mark.parametrize("publisher", ["tl", "default"])
@pytest.mark.parametrize("order", ["sub_first", "pub_first"])
def test_best_available_durability(publisher, order, cross_process):
    """DurabilityPolicy.BEST_AVAILABLE resolves once, at creation, from the publishers then
    discovered: it gets a transient-local publisher's history, but created before a volatile
    publisher it never matches it (the reason CycleSubscription exists)."""
    topic = f"/best_available_{publisher}_{order}_{int(cross_process)}"
    got, incompatible, proc, pnode = [], [], None, None
    with ros_node() as (node, exe):
        try:
            def subscribe():
                return node.create_subscription(
                    Float64, topic, lambda m: got.append(m.data), BEST_AVAILABLE_SUB,
                    event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible.append))
            sub = subscribe() if order == "sub_first" else None
            if cross_process:
                proc = subprocess.Popen([sys.executable, "-c", PUBLISHER_SCRIPT, topic, publisher],
                                        stdin=subprocess.PIPE, text=True)
            else:
                pnode = Node("best_available_publisher", context=node.context)
                pub = pnode.create_publisher(Float64, topic, CYCLE_PUB_QOS if publisher == "tl" else 10)
                for i in range(5):
                    pub.publish(Float64(data=float(i)))
            if sub is None:
                assert spin_until(exe, lambda: node.count_publishers(topic) > 0)
                sub = subscribe()
            assert spin_until(exe, lambda: sub.get_publisher_count() > 0 or incompatible)
            if publisher == "default" and order == "sub_first":
                assert incompatible and sub.get_publisher_count() == 0  # refused: never matched
                return
            if not cross_process:
                assert spin_until(exe, lambda: pub.get_subscription_count() > 0)
                for i in range(5, 10):
                    pub.publish(Float64(data=float(i)))
            # transient-local: the history as well; volatile: what was published after the match
            expected = [float(i) for i in range(0 if publisher == "tl" else 5, 10)]
            assert spin_until(exe, lambda: len(got) >= len(expected))
            assert got == expected
        finally:
            if proc is not None:  # ends when stdin closes; refused, it waits for a match: kill it
                proc.stdin.close()
                if order == "sub_first" and publisher == "default":
                    proc.kill()
                proc.wait(timeout=20)
            if pnode is not None:
                pnode.destroy_node()


# -- every input of every node accepts a default-QoS publisher in another process -------------

class Feeder:
    """Default-QoS publishers for a node's inputs, subscriptions to its outputs."""

    def __init__(self, node, exe, inputs, outputs, ns=""):
        self.node, self.exe = node, exe
        self.pubs = {t: node.create_publisher(Clock if t == T.CLOCK else Float64, T.resolve(t, ns),
                                              DEFAULT_QOS) for t in inputs}
        self.got = {t: [] for t in outputs}
        self.subs = [node.create_subscription(Float64, T.resolve(t, ns),
                                              lambda m, t=t: self.got[t].append(m.data), 100)
                     for t in outputs]

    def wait_connected(self, timeout=60.0):
        """Every input matched by the node under test, every output matched by us."""
        assert spin_until(self.exe, lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values())
                          and all(s.get_publisher_count() > 0 for s in self.subs), timeout), \
            {t: p.get_subscription_count() for t, p in self.pubs.items()}

    def publish(self, values: dict):
        for t, v in values.items():
            if t == T.CLOCK:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = int(v), int(round((v % 1) * 1e9))
                self.pubs[t].publish(msg)
            else:
                self.pubs[t].publish(Float64(data=float(v)))

    def wait_count(self, topic, n, timeout=30.0):
        assert spin_until(self.exe, lambda: len(self.got[topic]) >= n, timeout), (topic, self.got[topic])


FF_BASE = {T.CA50_REF: 8.0, T.SPEED: 1200.0, T.PHI_NG: 0.4, T.PHI_DI: 0.4, T.P_IVC: 3.0,
           T.T_IVC: 370.0, T.EGR_ESTIMATE: 0.25}
FF_STEPS = {T.CA50_REF: 10.0, T.SPEED: 1450.0, T.PHI_NG: 0.6, T.PHI_DI: 0.25, T.P_IVC: 4.0,
            T.T_IVC: 400.0, T.EGR_ESTIMATE: 0.4}
"""A base cycle, then one cycle per input with that input changed (cumulatively)."""


def cycle_sequence(base, steps):
    seq, x = [dict(base)], dict(base)
    for topic, value in steps.items():
        x = {**x, topic: value}
        seq.append(dict(x))
    return seq


def expected_feedforward(seq):
    law = FeedforwardController(load_coefficients(PAPER_PARAMS), SoiActuator(), soi_initial=-5.0)
    return [law.command(x[T.CA50_REF], x[T.SPEED], x[T.PHI_NG], x[T.PHI_DI], x[T.EGR_ESTIMATE],
                        x[T.P_IVC], x[T.T_IVC])[0] for x in seq]


def run_feedforward(node, exe, ns="", remaps=(), how="executable", tmp_path=None):
    """Feed a feedforward controller (started ``how``) cycle by cycle; return its SOIs."""
    feeder = Feeder(node, exe, [], [T.FEEDFORWARD_SOI], ns)
    engine_wide = {src for src, _ in remaps}
    for t in [*FF_BASE, T.CLOCK]:  # the remapped inputs are published at the root, the others under ns
        feeder.pubs[t] = node.create_publisher(Clock if t == T.CLOCK else Float64,
                                               T.resolve(t, "" if t in engine_wide else ns), DEFAULT_QOS)
    diag = []
    node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, diag.append, 100)
    params = {"use_sim_time": True, "drive_injector": False}
    proc = ff = None
    try:
        if how == "executable":
            args = ["--ros-args", "--params-file", PAPER_PARAMS, "-p", "use_sim_time:=true",
                    "-p", "drive_injector:=false"]
            if ns:
                args += ["-r", f"__ns:=/{ns}", "-r", f"/clock:={T.resolve(T.CLOCK, ns)}"]
            for src, dst in remaps:
                args += ["-r", f"{src}:={dst}"]
            proc = start(["feedforward_controller", *args])
        else:
            coeffs = load_coefficients(PAPER_PARAMS)
            params.update({k: float(getattr(coeffs, k)) for k in
                           ("c1", "c2", "c3", "c4", "c5", "c6", "c8", "c9", "c10", "c11", "k_c", "x_r_mean")})
            if how == "spawn_node":
                log = open(tmp_path / "ff.log", "w")
                proc = spawn_node("feedforward_controller", log, params, ns, remaps)
            else:
                ff = create_node("feedforward_controller", node.context, params, ns, remaps)
                exe.add_node(ff)
        feeder.wait_connected()
        seq = cycle_sequence(FF_BASE, FF_STEPS)
        for k, x in enumerate(seq):
            feeder.publish({T.CLOCK: 100.0 + k, **x})
            feeder.wait_count(T.FEEDFORWARD_SOI, k + 1)
        # /clock reached the node: its diagnostics are stamped with our simulated time
        me = f"/{ns}/feedforward_controller" if ns else "/feedforward_controller"
        assert spin_until(exe, lambda: any(m.header.stamp.sec >= 100 and m.status[0].name == me
                                           for m in diag))
        return feeder.got[T.FEEDFORWARD_SOI], seq
    finally:
        if ff is not None:
            exe.remove_node(ff)
            ff.destroy_node()
        if proc is not None:
            stop(proc)


@pytest.mark.graph
def test_feedforward_alone_fed_by_default_qos_publishers_gives_eqn71():
    """The issue's acceptance test: a feedforward controller started alone with the paper's
    parameter file, fed by default-QoS publishers for each input plus /clock, publishes the
    Eqn 71 SOI; changing any one input changes the SOI."""
    with ros_node() as (node, exe):
        got, seq = run_feedforward(node, exe)
    expected = expected_feedforward(seq)
    assert got == pytest.approx(expected, abs=1e-9)
    assert all(abs(b - a) >= 0.1 for a, b in zip(expected, expected[1:])), expected


@pytest.mark.graph
@pytest.mark.parametrize("how", ["executable", "spawn_node", "create_node"])
def test_namespace_and_remapping_of_relative_names(how, tmp_path):
    """A controller under /cyl1 with the engine-wide speed remapped to the root, as a process
    (command line, graph.spawn_node) and in this process (graph.create_node)."""
    remaps = [(T.SPEED, "/" + T.SPEED)]
    with ros_node() as (node, exe):
        got, seq = run_feedforward(node, exe, ns="cyl1", remaps=remaps, how=how, tmp_path=tmp_path)
    assert got == pytest.approx(expected_feedforward(seq), abs=1e-9)


def node_process(executable, *args):
    return start([executable, "--ros-args", *args])


@pytest.mark.graph
def test_egr_estimator_inputs_accept_default_qos():
    inputs = (T.O2_AMBIENT, T.O2_INTAKE, T.O2_EXHAUST)
    base = {T.O2_AMBIENT: 0.232, T.O2_INTAKE: 0.20, T.O2_EXHAUST: 0.10}
    seq = cycle_sequence(base, {T.O2_AMBIENT: 0.225, T.O2_INTAKE: 0.19, T.O2_EXHAUST: 0.08})
    est = EgrEstimator(egr_initial=0.0, egr_max=0.9)
    expected = [est.update(x[T.O2_AMBIENT], x[T.O2_INTAKE], x[T.O2_EXHAUST])[0] for x in seq]
    assert all(b != a for a, b in zip(expected, expected[1:]))
    proc = node_process("egr_estimator")
    try:
        with ros_node() as (node, exe):
            feeder = Feeder(node, exe, inputs, [T.EGR_ESTIMATE])
            feeder.wait_connected()
            for k, x in enumerate(seq):
                feeder.publish(x)
                feeder.wait_count(T.EGR_ESTIMATE, k + 1)
            assert feeder.got[T.EGR_ESTIMATE] == pytest.approx(expected, abs=1e-12)
    finally:
        stop(proc)


@pytest.mark.graph
def test_adaptive_controller_inputs_accept_default_qos():
    """Cycle 1 needs the measured CA50 and the applied SOI of cycle 0 besides its own reference
    and operating point: its SOI is the adaptive law's after observing them."""
    inputs = (T.CA50_REF, T.SPEED, T.PHI_NG, T.PHI_DI, T.CA50_MEASURED, T.SOI_APPLIED)
    coeffs = load_coefficients(config_path("params", CALIBRATION_FILES[DEFAULT_CALIBRATION]))
    alpha0, beta0 = model_parameters(-5.0, 3.0, 350.0, 0.25, coeffs.x_r_mean, coeffs)
    law = AdaptiveController(coeffs, float(alpha0), float(beta0), SoiActuator(), "reference")
    x0 = {T.CA50_REF: 8.0, T.SPEED: 1200.0, T.PHI_NG: 0.4, T.PHI_DI: 0.4}
    x1 = {T.CA50_REF: 9.0, T.SPEED: 1300.0, T.PHI_NG: 0.5, T.PHI_DI: 0.35}
    y0, u0 = 11.0, -7.0
    expected = [law.command(x0[T.CA50_REF], x0[T.SPEED], x0[T.PHI_NG], x0[T.PHI_DI])[0]]
    alpha_before = law.alpha_bar
    law.observe(y0, u0)
    assert law.alpha_bar != alpha_before
    expected.append(law.command(x1[T.CA50_REF], x1[T.SPEED], x1[T.PHI_NG], x1[T.PHI_DI])[0])
    proc = node_process("adaptive_controller", "-p", "drive_injector:=false")
    try:
        with ros_node() as (node, exe):
            feeder = Feeder(node, exe, inputs, [T.ADAPTIVE_SOI, T.ADAPTIVE_ALPHA])
            feeder.wait_connected()
            feeder.publish(x0)
            feeder.wait_count(T.ADAPTIVE_SOI, 1)
            feeder.publish({**x1, T.CA50_MEASURED: y0, T.SOI_APPLIED: u0})
            feeder.wait_count(T.ADAPTIVE_SOI, 2)
            feeder.wait_count(T.ADAPTIVE_ALPHA, 2)
            assert feeder.got[T.ADAPTIVE_SOI] == pytest.approx(expected, abs=1e-9)
            assert feeder.got[T.ADAPTIVE_ALPHA][1] == pytest.approx(law.alpha_bar, abs=1e-12)
    finally:
        stop(proc)


@pytest.mark.graph
def test_plant_inputs_accept_default_qos():
    """The plant driven by default-QoS publishers of the six bench demands and the SOI command:
    its IVC outputs follow the demands, the applied SOI follows the command."""
    demands = [{"speed": 1200.0, "p_im": 3.0, "t_im": 300.0, "phi_di": 0.4, "phi_ng": 0.4, "egr": 0.25},
               {"speed": 1400.0, "p_im": 3.6, "t_im": 330.0, "phi_di": 0.3, "phi_ng": 0.5, "egr": 0.1}]
    socs = [-6.0, -9.0]
    proc = node_process("plant", "-p", "demand_source:=bench", "-p", "motored_cycles:=0")
    outputs = (T.SPEED, T.PHI_NG, T.PHI_DI, T.P_IVC, T.T_IVC, T.SOI_APPLIED)
    try:
        with ros_node() as (node, exe):
            feeder = Feeder(node, exe, [*T.DEMAND.values(), T.SOI_CMD], outputs)
            clocks = []
            node.create_subscription(Clock, T.CLOCK, clocks.append, 100)

            answered = []

            def on_ivc(_msg):  # answer every cycle's IVC state with that cycle's SOI
                feeder.publish({T.SOI_CMD: socs[len(answered)]})
                answered.append(True)
            node.create_subscription(Float64, T.resolve(T.P_IVC), on_ivc, 100)
            feeder.wait_connected()
            for k, d in enumerate(demands):
                assert spin_until(exe, lambda: len(clocks) > k)
                feeder.publish({T.DEMAND[name]: v for name, v in d.items()})
                feeder.wait_count(T.SOI_APPLIED, k + 1)
            got = feeder.got
            assert got[T.SPEED] == [d["speed"] for d in demands]
            assert got[T.PHI_NG] == [d["phi_ng"] for d in demands]
            assert got[T.PHI_DI] == [d["phi_di"] for d in demands]
            assert got[T.SOI_APPLIED] == pytest.approx(socs)
            assert got[T.P_IVC][1] > got[T.P_IVC][0] and got[T.T_IVC][1] > got[T.T_IVC][0]
    finally:
        stop(proc)


@pytest.mark.graph
def test_test_bench_clock_input_accepts_default_qos(tmp_path):
    case = write_case(tmp_path / "bench.yaml", duration=3.0, change_at=1.5, change={"ca50_ref": 9.5})
    proc = node_process("test_bench", "-p", f"case_file:={case}")
    try:
        with ros_node() as (node, exe):
            feeder = Feeder(node, exe, [T.CLOCK], [T.CA50_REF, T.DEMAND["speed"]])
            feeder.wait_connected()
            for k, t in enumerate((0.0, 2.0)):
                feeder.publish({T.CLOCK: t})
                feeder.wait_count(T.CA50_REF, k + 1)
            assert feeder.got[T.CA50_REF] == [8.0, 9.5]
    finally:
        stop(proc)


# -- two namespaced graphs in one domain ------------------------------------------------------

@pytest.mark.graph
def test_two_namespaced_runs_in_one_domain_are_independent(tmp_path):
    """Two `dualfuel run`s of one case at the same time under /rig_a (one executor) and /rig_b
    (a process per node) give the CA50 traces of a run alone (the loop's, bit for bit a graph
    alone: test_loop.py); neither bag holds a message of the other graph."""
    from loop_helpers import run_case_loop
    case = write_case(tmp_path / "ns.yaml", duration=1.5, change_at=0.8)
    alone = run_case_loop(case)
    runs = {"rig_a": start(["dualfuel", "run", str(case), "--out", str(tmp_path / "rig_a"),
                            "--namespace", "rig_a"]),
            "rig_b": start(["dualfuel", "run", str(case), "--out", str(tmp_path / "rig_b"),
                            "--namespace", "/rig_b", "--processes"])}
    for ns, p in runs.items():
        out = p.communicate(timeout=300)[0]
        assert p.returncode == 0, out
        assert json.loads((tmp_path / ns / "metrics.json").read_text())["namespace"] == f"/{ns}"
    for controller in ("adaptive", "feedforward"):
        ref = alone[controller].traces
        assert np.isfinite(ref["ca50"][2:]).all() and len(ref["ca50"]) > 10
        for ns in runs:
            bag = tmp_path / ns / "bag" / controller
            tr = traces_from_bag(bag, ns)
            np.testing.assert_array_equal(tr["ca50"], ref["ca50"])
            data = read_bag(bag)
            other = "rig_b" if ns == "rig_a" else "rig_a"
            assert all(t.startswith(f"/{ns}/") or t == T.DIAGNOSTICS for t in data), sorted(data)
            assert len(data[T.resolve(T.CA50, ns)]) == len(ref["ca50"])
            names = {s.name for _, m in data[T.DIAGNOSTICS] for s in m.status}
            assert names and all(n.startswith(f"/{ns}/") for n in names), names
            assert not any(other in t for t in data)


# -- layering -------------------------------------------------------------------------------

NODE_MODULES = sorted({m for m, _ in NODES.values()}
                      | {c.node.split(":")[0] for c in registry.controllers(registry.builtin_names())}
                      | {"dualfuel_ros.nodes.controller", "dualfuel_ros.nodes.controller_base",
                         "dualfuel_ros.nodes.common"})

LAYERING_SCRIPT = """
import importlib, sys
for module in sys.argv[1:]:
    importlib.import_module(module)
    bad = sorted(m for m in sys.modules if m.startswith(('dualfuel_ros.ros.', 'dualfuel_ros.sim.', 'dualfuel_ros.studies.', 'dualfuel_ros.sweep.', 'dualfuel_ros.bench.', 'dualfuel_ros.mcd.', 'tools.')))
    assert not bad, (module, bad)
"""


@pytest.mark.unit
def test_node_modules_do_not_import_the_upper_layers():
    """One fresh interpreter imports the node modules one after another and checks after each
    that no module of an upper layer (ros, sim, studies, sweep, bench, mcd, tools) is loaded yet:
    the first one that pulls one in is named."""
    assert len(NODE_MODULES) >= 8
    res = subprocess.run([sys.executable, "-c", LAYERING_SCRIPT, *NODE_MODULES],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


@pytest.mark.unit
def test_case_parsing_needs_no_ros():
    code = ("import sys\n"
            "sys.modules['rclpy'] = None  # any import of rclpy now fails\n"
            "from dualfuel_ros.cases import load_case\n"
            f"case = load_case({str(config_path('cases', 'case1.yaml'))!r})\n"
            "assert case.duration > 0 and case.controllers, case\n"
            "assert not [m for m, v in sys.modules.items() if v is not None\n"
            "            and m.startswith(('rclpy', 'dualfuel_ros.ros.', 'dualfuel_ros.sim.', 'dualfuel_ros.studies.', 'dualfuel_ros.sweep.', 'dualfuel_ros.bench.', 'dualfuel_ros.mcd.', 'tools.'))]\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
