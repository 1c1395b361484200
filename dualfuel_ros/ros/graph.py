"""Run one controller's run of a case through the ROS graph and record a bag.

The nodes run in one process (all nodes on one executor) or each in its own process
(``--processes``).

The graph: plant, egr_estimator, test_bench (and combustion_analyzer when the case has
ca50_source: analyzer), the controller that drives the injector and, when
the case asks for it, the other controller in shadow mode. The orchestrator adds a recorder and
a monitor that watches /diagnostics for the plant's "finished".

With a ``namespace`` the whole graph (nodes, recorder, monitor) runs under ``/<namespace>``:
in-process nodes are created with ``namespace=``, node processes get ``-r __ns:=/<namespace>``,
and every node gets ``-r /clock:=/<namespace>/clock`` so that two simulated clocks in one ROS
domain do not mix (:func:`dualfuel_ros.nodes.topics.resolve`). :func:`create_node` and
:func:`spawn_node` start one node under a namespace with extra remappings, e.g. a controller
under ``/cyl1`` reading the engine-wide speed: ``remaps=[("engine/speed", "/engine/speed")]``.

With ``cylinders`` N > 1 every controller node (and the combustion analyzer when it is the CA50
source) is started once per cylinder, from the same class or executable, in namespace
``<namespace>/cyl<i>`` (graph node name ``cyl<i>/<controller>``):
its per-cylinder topics resolve there, and remappings (:func:`cylinder_remaps`) point its
engine-wide inputs (:data:`~dualfuel_ros.nodes.topics.ENGINE_WIDE_INPUTS`) at the graph's root.
"""

from __future__ import annotations

import importlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.time_source import TimeSource

from dualfuel_ros import interrupts
from dualfuel_ros.cases import Case
from dualfuel_ros.control import registry
from dualfuel_ros.engine.description import load_engine
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.common import CycleGc, CycleSubscription
from dualfuel_ros.plant_settings import PlantSettings
from dualfuel_ros.ros.bag import BagRecorder
from dualfuel_ros.ros.context import shared_context
from dualfuel_ros.sim.loop import run_controllers

NODES = {
    "plant": ("dualfuel_ros.nodes.plant", "PlantNode"),
    "egr_estimator": ("dualfuel_ros.nodes.egr_estimator", "EgrEstimatorNode"),
    "test_bench": ("dualfuel_ros.nodes.test_bench", "EngineTestBenchNode"),
    "combustion_analyzer": ("dualfuel_ros.nodes.combustion_analyzer", "CombustionAnalyzerNode"),
}
"""The graph's nodes other than the controllers: name -> (module, class)."""

GENERIC_CONTROLLER = ("dualfuel_ros.nodes.controller", "ControllerNode")
"""The node of a controller without a dedicated one (``controller`` executable)."""


def controller_of(name: str) -> registry.Controller | None:
    """Return the descriptor of controller node ``name`` (``<controller>_controller``), or None."""
    base = base_name(name)
    if not base.endswith("_controller"):
        return None
    controller = base[: -len("_controller")]
    return registry.get(controller) if controller in registry.names() else None


def node_target(name: str) -> tuple[str, str, dict]:
    """Return (module, class, parameters it needs) of graph node ``name``.

    A controller runs in its dedicated node (descriptor ``node``) or in the generic one, which
    is told which controller it runs.
    """
    c = controller_of(name)
    if c is None:
        return (*NODES[base_name(name)], {})
    if c.node:
        module, cls = c.node.split(":")
        return module, cls, {}
    return (*GENERIC_CONTROLLER, {"controller": c.name})


EXECUTORS = ("events", "single")


class RunError(RuntimeError):
    """The graph could not complete the run (a node died, hung, or refused its parameters)."""


@dataclass
class GraphRun:
    """What one run of the graph gave: its bag, cycle count, wall time and the plant's last status.

    ``plant_status`` is the plant's last /diagnostics entry (state, cycles, timing figures).
    """

    controller: str
    bag: Path
    cycles: int
    wall_seconds: float
    plant_status: dict


def graph_nodes(case: Case, controller: str) -> list[str]:
    """Names of the graph's nodes: one per controller (and analyzer) and cylinder.

    With N cylinders they are ``cyl<i>/<controller>`` and ``cyl<i>/combustion_analyzer``. The
    controllers are those of ``loop.run_controllers`` (the loop without DDS runs the same).
    """
    controllers = [registry.get(c).node_name for c in run_controllers(case, controller)]
    analyzer = ["combustion_analyzer"] if case.ca50_source == "analyzer" else []
    if case.cylinders > 1:
        controllers = [f"cyl{i}/{c}" for c in controllers for i in range(1, case.cylinders + 1)]
        analyzer = [f"cyl{i}/{a}" for a in analyzer for i in range(1, case.cylinders + 1)]
    return ["plant", *analyzer, "egr_estimator", "test_bench", *controllers]


def base_name(name: str) -> str:
    """Return the node (executable) name of graph node ``name`` without its cylinder part."""
    return name.rsplit("/", 1)[-1]


def node_placement(name: str, namespace: str = "") -> tuple[str, list]:
    """Return the namespace and ``(from, to)`` remappings of graph node ``name``.

    A root node runs in the graph's ``namespace``; ``cyl<i>/<node>`` in
    ``<namespace>/cyl<i>`` with :func:`cylinder_remaps`.
    """
    if "/" not in name:
        return namespace, []
    cyl = name.rsplit("/", 1)[0]
    return f"{namespace.strip('/')}/{cyl}".strip("/"), cylinder_remaps(namespace)


def cylinder_remaps(namespace: str = "") -> list[tuple[str, str]]:
    """Return the remappings of a cylinder's node: engine-wide inputs to the graph's root.

    The graph's clock stays the graph's (not ``/<namespace>/cyl<i>/clock``).

    >>> cylinder_remaps()[:2]
    [('/clock', '/clock'), ('control/ca50_ref', '/control/ca50_ref')]
    >>> cylinder_remaps("rig2")[:2]
    [('/clock', '/rig2/clock'), ('control/ca50_ref', '/rig2/control/ca50_ref')]
    """
    return [(T.CLOCK, T.resolve(T.CLOCK, namespace)),
            *((t, T.resolve(t, namespace)) for t in T.ENGINE_WIDE_INPUTS)]


def expected_topics(names: list[str], controller: str, cylinders: int = 1,
                    limits: bool = False) -> set[str]:
    """Return the per-cycle topics the graph of ``names`` publishes (what a complete bag holds).

    ``limits``: the controllers run the limit supervisor (the driving one publishes the bound).
    """
    out = {T.CLOCK, *T.PLANT_CYCLE_INPUTS, *T.PLANT_CYCLE_OUTPUTS, T.SOI_CMD}
    bases = {base_name(n) for n in names}
    if "egr_estimator" in bases:
        out.add(T.EGR_ESTIMATE)
    if "test_bench" in bases:
        out |= {T.CA50_REF, *T.DEMAND.values()}
    for c in filter(None, map(controller_of, bases)):
        out |= set(c.trace_topics().values())
    if "combustion_analyzer" in bases:
        out |= set(T.ANALYZER_OUTPUTS)
    if limits:
        out.add(T.CA50_LIMIT)
    return {T.in_cylinder(t, c, cylinders) for t in out if T.is_per_cylinder(t)
            for c in range(1, cylinders + 1)} | {t for t in out if not T.is_per_cylinder(t)}


def node_parameters(case: Case, controller: str, name: str, realtime: bool = False) -> dict:
    """ROS parameters of node ``name`` for this run."""
    params = {"use_sim_time": True}
    name = base_name(name)
    if name == "plant":
        params.update(PlantSettings.from_case(case).to_parameters())
        params.update(mode="realtime" if realtime else "lockstep", duration=case.duration,
                      demand_source="bench")
        if case.limits is not None:
            params.update({f"limits.{k}": float(v) for k, v in case.limits.items()})
        if case.egr_estimate == "previous_cycle":   # no SOI of the cycle waits for them
            params["o2_after_soi"] = True
    elif name == "combustion_analyzer":
        params["ca50_source"] = case.ca50_source
        params["engine"] = case.engine
    elif controller_of(name) is not None:
        params.update(controller_parameters(case, controller, name))
    elif name == "test_bench":
        params["case_file"] = str(Path(case.path).resolve())
    return params


def controller_parameters(case: Case, controller: str, name: str) -> dict:
    """ROS parameters of controller node ``name`` in ``controller``'s run of ``case``.

    Which controller a generic node runs, whether it drives the injector, its calibration and
    the keywords its descriptor takes from the run's make-up (``Controller.keywords``).
    """
    c = controller_of(name)
    params = dict(node_target(name)[2])
    params["engine"] = case.engine  # the nominal geometry of the controller's model
    params["drive_injector"] = c.name == controller
    if case.calibration:
        params["calibration"] = case.calibration_of(c.name)
    if case.limits is not None:   # the shared limit supervisor, from the measured quantities
        params["limit_supervisor"] = True
        params["limit_source"] = case.ca50_source
        params.update({f"limits.{k}": float(v) for k, v in case.limits.items()})
    if case.egr_estimate != "this_cycle":
        params["egr_estimate"] = case.egr_estimate
    keywords = c.keywords(run_controllers(case, controller))
    undeclared = sorted(set(keywords) - {p.name for p in c.parameters}) if not c.node else []
    if undeclared:
        raise registry.RegistryError(f"controller {c.name!r}: run keyword {undeclared[0]!r} is "
                                     "not one of its parameters (the generic node would ignore "
                                     "it)")
    return {**params, **keywords}


def make_executor(kind: str, context: Context):
    """Return a new executor of ``kind`` (one of :data:`EXECUTORS`) in ``context``.

    ``events`` is rclpy's experimental EventsExecutor, ``single`` the SingleThreadedExecutor;
    another ``kind`` raises :class:`ValueError`.
    """
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor={kind!r} must be one of {', '.join(EXECUTORS)}")


HANG_TIMEOUT = 5.0
"""Seconds without a /diagnostics heartbeat (each node sends one a second) after which a node
in its own process counts as hung."""

STARTUP_TIMEOUT = 30.0
"""Seconds a node process may take to send its first heartbeat."""

UNHEARD_WHILE_RUNNING = 10.0
"""Seconds after the plant began to cycle by which every node must have sent its first heartbeat
(a node stopped before it sent one, while the others run)."""


class Monitor(Node):
    """Watches /diagnostics: the plant's status and every node's heartbeat."""

    def __init__(self, **kwargs):
        super().__init__("dualfuel_monitor", **kwargs)
        ns = self.get_namespace()
        self.prefix = "" if ns == "/" else ns  # the graph's nodes are /<ns>/<name>
        self.status: dict[str, dict] = {}
        self.heard: dict[str, float] = {}
        self.running_since: float | None = None
        self.done = Future()
        """Completed when the plant reports "finished" (the executor may spin until then)."""
        self.create_subscription(DiagnosticArray, T.DIAGNOSTICS, self._on, 100)

    def _on(self, msg):
        now = time.monotonic()
        for s in msg.status:
            self.heard[s.name] = now
            self.status[s.name] = {"level": s.level[0] if isinstance(s.level, bytes) else s.level,
                                   "message": s.message, **{kv.key: kv.value for kv in s.values}}
        if self.running_since is None and self.plant.get("state") in ("running", "finished"):
            self.running_since = now
        if self.finished() and not self.done.done():
            self.done.set_result(True)

    def silent(self, names, timeout: float, started: float,
               startup: float = STARTUP_TIMEOUT) -> list[str]:
        """Return the nodes (by name) not heard within ``timeout`` s.

        A node never heard counts once ``startup`` s have passed since ``started`` (monotonic
        time) or :data:`UNHEARD_WHILE_RUNNING` s since the plant began to cycle, whichever comes
        first.
        """
        now = time.monotonic()
        give_up = started + startup
        if self.running_since is not None:
            give_up = min(give_up, self.running_since + UNHEARD_WHILE_RUNNING)
        return [n for n in names
                if (now - self.heard[f"{self.prefix}/{n}"] > timeout
                    if f"{self.prefix}/{n}" in self.heard
                    else now > give_up)]

    @property
    def plant(self) -> dict:
        """The plant's last /diagnostics status (empty until it is heard)."""
        return self.status.get(f"{self.prefix}/plant", {})

    def finished(self) -> bool:
        """Return whether the plant has reported its state "finished"."""
        return self.plant.get("state") == "finished"


def remap_args(namespace: str = "", remaps=()) -> list[str]:
    """``-r`` arguments placing a node under ``namespace`` with the ``(from, to)`` remappings.

    A relative ``from`` is expanded in the node's namespace, as rcl does: under ``/cyl1``,
    ``("engine/speed", "/engine/speed")`` sends ``/cyl1/engine/speed`` to ``/engine/speed``.
    In a namespace, ``/clock`` is remapped to ``/<namespace>/clock`` as well.

    >>> remap_args("rig2", [("engine/speed", "/engine/speed")])
    ['-r', '__ns:=/rig2', '-r', '/clock:=/rig2/clock', '-r', 'engine/speed:=/engine/speed']
    """
    ns = namespace.strip("/")
    return (["-r", f"__ns:=/{ns}"] if ns else []) + _remap_rules(ns, remaps)


def _remap_rules(namespace: str, remaps) -> list[str]:
    """Return the ``-r`` arguments of :func:`remap_args` without the namespace.

    A ``/clock`` rule of ``remaps`` replaces the namespace's.
    """
    remaps = list(remaps)
    own_clock = any(src == T.CLOCK for src, _ in remaps)
    rules = [(T.CLOCK, T.resolve(T.CLOCK, namespace))] if namespace.strip("/") and not own_clock \
        else []
    return [arg for src, dst in (*rules, *remaps) for arg in ("-r", f"{src}:={dst}")]


def in_process_args(namespace: str = "", remaps=()) -> dict:
    """Return keyword arguments of ``rclpy.node.Node`` placing an in-process node.

    They place it as :func:`remap_args` places a node process: ``namespace=`` and the remappings
    as the node's own arguments.
    """
    rules = _remap_rules(namespace, remaps)
    return {"namespace": f"/{namespace.strip('/')}",
            "cli_args": ["--ros-args", *rules] if rules else None}


def _ros_args(params: dict, namespace: str = "", remaps=()) -> list[str]:
    args = ["--ros-args", *remap_args(namespace, remaps)]
    for k, v in params.items():
        text = (("true" if v else "false") if isinstance(v, bool)
                else repr(v) if isinstance(v, float) else str(v))
        if isinstance(v, str) and v[:1] in "[{":  # YAML/JSON text: a string, not a mapping
            text = "'" + v.replace("'", "''") + "'"
        args += ["-p", f"{k}:={text}"]
    return args


def create_node(name: str, context: Context, params: dict | None = None, namespace: str = "",
                remaps=()) -> Node:
    """Create node ``name`` (a key of :data:`NODES` or a controller's node name) in this process.

    It is placed under ``namespace``, with the ``(from, to)`` remappings and the parameters
    ``params``; a controller without a dedicated node runs in the generic one, named ``name``.
    """
    module, cls, extra = node_target(name)
    node_cls = getattr(importlib.import_module(module), cls)
    kwargs = {"node_name": name} if extra else {}
    params = {**extra, **(params or {})}
    return node_cls(context=context, **in_process_args(namespace, remaps), **kwargs,
                    parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def spawn_node(name: str, log, params: dict | None = None, namespace: str = "",
               remaps=()) -> subprocess.Popen:
    """Start node ``name`` (a key of :data:`NODES` or a controller's node name) in its own process.

    It is placed under ``namespace``, with the ``(from, to)`` remappings and the parameters
    ``params``; its output goes to ``log`` (a file). A controller without a dedicated node runs
    in the generic ``controller`` executable, renamed ``name`` (``-r __node:=name``).

    The process has its own session: a Ctrl-C in the terminal reaches the orchestrator, which
    then stops the nodes in order (and does not mistake their exit for a crash).
    """
    module, _, extra = node_target(name)
    args = _ros_args({**extra, **(params or {})}, namespace, remaps)
    if extra:
        args[1:1] = ["-r", f"__node:={name}"]
    return subprocess.Popen([sys.executable, "-m", module, *args],
                            stdout=log, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True)


def run_graph(case: Case, controller: str, bag: Path, processes: bool = False,
              realtime: bool = False, executor: str = "events", progress=None,
              timeout: float | None = None, log_dir: Path | None = None, record: bool = True,
              namespace: str = "", xcp=None) -> GraphRun:
    """Run ``case`` with ``controller`` driving the injector; record everything to ``bag``.

    Parameters
    ----------
    case : Case
        The case to run.
    controller : str
        A registered controller (``control.registry``): the one whose SOI drives the injector.
    bag : Path
        Where the recorder writes the run.
    processes : bool
        Every node in its own process; each node's output goes to
        ``log_dir/<controller>_<node>.log``.
    realtime : bool
        The plant paced by the wall clock instead of lockstep.
    executor : str
        One of :data:`EXECUTORS` (see :func:`make_executor`).
    progress : callable, optional
        Called as ``progress(cycles_done, plant_status)`` about every 0.5 s and at the end.
    timeout : float, optional
        Wall seconds after which the run fails (default 120 s, plus twice the case's duration
        in real time).
    log_dir : Path, optional
        Folder of the node logs with ``processes`` (default: the bag's folder).
    record : bool
        ``False``: no recorder, for measuring the graph alone.
    namespace : str
        The graph runs (and is recorded) under ``/<namespace>``.
    xcp : dualfuel_ros.mcd.xcp.XcpTcpServer, optional
        An XCP slave to connect to the graph: its node (``nodes.xcp_slave``) runs in this
        process, whatever ``processes`` says, created before the graph's nodes.

    Returns
    -------
    GraphRun
        The bag, the number of cycles, the wall time and the plant's last status.

    Raises
    ------
    RunError
        A node died, hung or refused its parameters, the run timed out, or the bag is incomplete.
    """
    names = graph_nodes(case, controller)
    timeout = timeout if timeout is not None else \
        120.0 + (case.duration * 2.0 if realtime else 0.0)
    ctx = shared_context()
    nodes, children, exe, recorder, monitor = [], {}, None, None, None
    t0 = time.perf_counter()
    try:
        ns_args = in_process_args(namespace)
        monitor = Monitor(context=ctx, **ns_args)
        clock_source = TimeSource(node=monitor)
        exe = make_executor(executor, ctx)
        exe.add_node(monitor)
        if record:
            types = T.graph_types(case.cylinders, run_controllers(case, controller))
            recorder = BagRecorder(bag, align_cycles=True, known_types=types, context=ctx,
                                   per_cycle=set(types) - {T.DIAGNOSTICS, T.CALIBRATION},
                                   **ns_args)
            exe.add_node(recorder)
        if xcp is not None:
            from dualfuel_ros.nodes.xcp_slave import XcpSlaveNode
            node = XcpSlaveNode(xcp, context=ctx, **ns_args)
            nodes.append(node)
            exe.add_node(node)
        # in this process, inputs on the same topic share one subscription (CycleSubscription)
        CycleSubscription.shared = {}
        for name in names:
            params = node_parameters(case, controller, name, realtime)
            node_ns, remaps = node_placement(name, namespace)
            if processes:
                logs = Path(log_dir) if log_dir else Path(bag).parent
                logs.mkdir(parents=True, exist_ok=True)
                log = open(logs / f"{controller}_{name.replace('/', '_')}.log", "w")
                children[name] = (spawn_node(base_name(name), log, params, node_ns, remaps), log)
            else:
                # one /clock subscription for every node of this process (the monitor's
                # TimeSource), not one delivery of each /clock message per node
                node = create_node(base_name(name), ctx, {**params, "use_sim_time": False},
                                   node_ns, remaps)
                clock_source.attach_clock(node.get_clock())
                nodes.append(node)
                exe.add_node(node)
        CycleSubscription.shared = None
        clock_source.ros_time_is_active = bool(nodes)  # their clocks follow /clock from now on
        plant = next((n for n in nodes if n.get_name() == "plant"), None)
        if plant is not None:   # in one process the plant collects garbage for every node
            CycleGc.take(plant)
        last, spawned = 0.0, time.monotonic()
        last_fired = load_engine(case.engine).order_for(case.cylinders)[-1]
        ca50_topic = T.resolve(T.in_cylinder(T.CA50, last_fired, case.cylinders), namespace)
        while not monitor.finished():
            # the executor's own loop runs every callback of these 50 ms (no Python layer of
            # ours per message), then the children, progress and timeout are checked
            interrupts.spin_until(exe, monitor.done, 0.05)
            _check_children(children, monitor, spawned)
            elapsed = time.perf_counter() - t0
            if progress and elapsed - last >= 0.5:
                last = elapsed
                done = recorder.counts.get(ca50_topic, 0) if recorder else \
                    int(monitor.plant.get("cycles", 0))
                progress(done, monitor.plant)
            if elapsed > timeout:
                stuck = monitor.plant.get("message", "no status from the plant")
                raise RunError(f"run did not finish within {timeout:.0f} s (plant: {stuck})")
        cycles = int(monitor.plant.get("cycles", 0))
        if recorder is not None:
            _drain(exe, recorder, cycles, {T.resolve(t, namespace) for t in
                                           expected_topics(names, controller, case.cylinders,
                                                           case.limits is not None)},
                   check=lambda: _check_children(children, monitor, spawned))
        if progress:
            progress(cycles, monitor.plant)
        return GraphRun(controller, Path(bag), cycles, time.perf_counter() - t0,
                        dict(monitor.plant))
    finally:
        CycleSubscription.shared = None
        for node in nodes:
            CycleGc.release(node)
        _stop_children(children)
        if exe is not None:
            exe.shutdown()
        for node in nodes:
            node.destroy_node()
        if monitor is not None:
            monitor.destroy_node()
        if recorder is not None:
            recorder.close()
            recorder.destroy_node()


def _check_children(children: dict, monitor: Monitor, spawned: float) -> None:
    """Raise a :class:`RunError` naming a node process that exited or stopped its heartbeats."""
    for name, (proc, log) in children.items():
        if proc.poll() is not None:
            log.flush()
            err = Path(log.name).read_text().strip().splitlines()
            raise RunError(f"node {name} exited with status {proc.returncode} during the run"
                           + (f": {err[-1]}" if err else "") + f" (log: {log.name})")
    hung = monitor.silent(children, HANG_TIMEOUT, spawned)
    if hung:
        raise RunError(f"node {hung[0]} stopped responding: no /diagnostics heartbeat for "
                       f"{HANG_TIMEOUT:g} s (log: {children[hung[0]][1].name})")


def _drain(exe, recorder: BagRecorder, cycles: int, topics: set[str], wait: float = 15.0,
           check=None):
    """Spin until the recorder holds ``cycles`` messages of every expected per-cycle topic.

    The publishers are transient-local, so a writer the recorder matched late still delivers its
    whole history: wait for it (the nodes are still running), and fail rather than leave an
    incomplete bag. ``check`` (if given) is called on every pass, to stop at a dead node at once.
    """
    deadline = time.monotonic() + wait
    while True:
        short = sorted(t for t in topics if recorder.counts.get(t, 0) < cycles)
        if not short:
            return
        if time.monotonic() > deadline:
            counts = ", ".join(f"{t} {recorder.counts.get(t, 0)}" for t in short)
            raise RunError(f"the recorder did not receive all {cycles} cycles within {wait:g} s: "
                           f"{counts}")
        interrupts.spin_until(exe, Future(), 0.02)
        if check is not None:
            check()


def _stop_children(children: dict, grace: float = 5.0):
    """SIGINT every child, wait ``grace`` s, then kill what is left; close their logs."""
    for proc, _ in children.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for proc, log in children.values():
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
